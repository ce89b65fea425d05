//! Per-particle snapshots for other tools: VTK XML PolyData (`.vtp`) with a `.pvd` collection of
//! the output times for ParaView, and plain CSV for pandas.

use crate::particle::Particle;
use std::io::Write;
use std::path::{Path, PathBuf};
use vtkio::model::{
    Attribute, Attributes, ByteOrder, DataSet, IOBuffer, PolyDataPiece, Version, VertexNumbers, Vtk,
};

/// Writes `particles` as a VTK PolyData file of vertices with velocity, density, pressure, id.
pub fn write_vtp(path: &Path, particles: &[Particle]) -> std::io::Result<()> {
    let n = particles.len() as u64;
    let points: Vec<f32> = particles
        .iter()
        .flat_map(|p| [p.position_m.x, p.position_m.y, 0.0])
        .collect();
    let velocity: Vec<f32> = particles
        .iter()
        .flat_map(|p| [p.velocity_m_s.x, p.velocity_m_s.y, 0.0])
        .collect();
    let scalar = |name: &str, f: &dyn Fn(&Particle) -> f32| {
        Attribute::scalars(name, 1).with_data(particles.iter().map(f).collect::<Vec<f32>>())
    };
    let piece = PolyDataPiece {
        points: IOBuffer::from(points),
        verts: Some(VertexNumbers::XML {
            connectivity: (0..n).collect(),
            offsets: (1..=n).collect(),
        }),
        lines: None,
        polys: None,
        strips: None,
        data: Attributes {
            point: vec![
                Attribute::vectors("velocity_m_s").with_data(velocity),
                scalar("density_kg_m3", &|p| p.density_kg_m3),
                scalar("pressure_pa", &|p| p.pressure_pa),
                Attribute::scalars("id", 1)
                    .with_data(particles.iter().map(|p| p.id).collect::<Vec<u32>>()),
            ],
            cell: Vec::new(),
        },
    };
    let vtk = Vtk {
        version: Version::new((1, 0)),
        title: "sph2d particles".into(),
        byte_order: ByteOrder::LittleEndian,
        data: DataSet::inline(piece),
        file_path: None,
    };
    let mut xml = Vec::new();
    vtk.write_xml(&mut xml).map_err(std::io::Error::other)?;
    super::write_atomically(path, |out| out.write_all(&xml))
}

/// A ParaView collection (`.pvd`): which file holds which simulated time. Rewritten whole after
/// every new file, so it is valid however the run ends.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Collection {
    pub entries: Vec<(f64, String)>,
}

impl Collection {
    pub fn add(&mut self, path: &Path, time_s: f64, file_name: String) -> std::io::Result<()> {
        self.entries.push((time_s, file_name));
        super::write_atomically(path, |out| {
            writeln!(out, r#"<?xml version="1.0"?>"#)?;
            writeln!(
                out,
                r#"<VTKFile type="Collection" version="0.1" byte_order="LittleEndian">"#
            )?;
            writeln!(out, "  <Collection>")?;
            for (t, file) in &self.entries {
                writeln!(
                    out,
                    r#"    <DataSet timestep="{t}" part="0" file="{file}"/>"#
                )?;
            }
            writeln!(out, "  </Collection>")?;
            writeln!(out, "</VTKFile>")
        })
    }
}

/// One row of a per-particle CSV file; the field names are the columns.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ParticleRow {
    pub id: u32,
    pub x_m: f32,
    pub y_m: f32,
    pub vx_m_s: f32,
    pub vy_m_s: f32,
    pub density_kg_m3: f32,
    pub pressure_pa: f32,
}

impl From<&Particle> for ParticleRow {
    fn from(p: &Particle) -> Self {
        Self {
            id: p.id,
            x_m: p.position_m.x,
            y_m: p.position_m.y,
            vx_m_s: p.velocity_m_s.x,
            vy_m_s: p.velocity_m_s.y,
            density_kg_m3: p.density_kg_m3,
            pressure_pa: p.pressure_pa,
        }
    }
}

/// Writes `particles` (in id order) as CSV.
pub fn write_csv(path: &Path, particles: &[Particle]) -> std::io::Result<()> {
    super::write_atomically(path, |out| {
        let mut w = csv::Writer::from_writer(out);
        particles
            .iter()
            .try_for_each(|p| w.serialize(ParticleRow::from(p)))?;
        w.flush()
    })
}

/// The digits a numbered file's step is padded to.
pub const STEP_DIGITS: usize = 8;

/// `DIR/NAME_STEP.EXT`, numbered by step so files sort in time order.
pub fn numbered(dir: &Path, name: &str, step: u64, ext: &str) -> PathBuf {
    dir.join(format!("{name}_{step:0STEP_DIGITS$}.{ext}"))
}
