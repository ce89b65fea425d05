//! `series.csv`: one row per output time, flushed as it is written, so that whatever stops a run
//! keeps the rows up to the last finished step.

use crate::diagnostics::Diagnostics;
use std::io::Write;
use std::path::Path;

/// The columns, in order. The first seven are the documented interface; the rest are extras.
pub const HEADER: &str = "step,time_s,dt_s,front_x_m,kinetic_energy_j,max_density_error,mean_density_error,max_speed_m_s,momentum_x_kg_m_s,momentum_y_kg_m_s,outside_particles,wall_contacts";

pub struct SeriesWriter {
    out: std::io::BufWriter<std::fs::File>,
}

impl SeriesWriter {
    pub fn create(path: &Path) -> std::io::Result<Self> {
        let mut out = std::io::BufWriter::new(std::fs::File::create(path)?);
        writeln!(out, "{HEADER}")?;
        out.flush()?;
        Ok(Self { out })
    }

    /// Opens an existing series to continue it after step `steps`: rows of later steps (written
    /// after the checkpoint by a run that then stopped) are dropped first.
    pub fn resume(path: &Path, steps: u64) -> std::io::Result<Self> {
        let text = std::fs::read_to_string(path)?;
        let mut lines = text.lines();
        if lines.next() != Some(HEADER) {
            return Err(std::io::Error::other(format!(
                "{} is not an sph2d series.csv of this version",
                path.display()
            )));
        }
        let kept: Vec<&str> = lines
            .take_while(|l| l.split(',').next().and_then(|s| s.parse::<u64>().ok()) <= Some(steps))
            .collect();
        super::write_atomically(path, |out| {
            writeln!(out, "{HEADER}")?;
            kept.iter().try_for_each(|l| writeln!(out, "{l}"))
        })?;
        let file = std::fs::OpenOptions::new().append(true).open(path)?;
        Ok(Self {
            out: std::io::BufWriter::new(file),
        })
    }

    pub fn row(
        &mut self,
        step: u64,
        time_s: f64,
        dt_s: f32,
        d: &Diagnostics,
    ) -> std::io::Result<()> {
        writeln!(
            self.out,
            "{step},{time_s},{dt_s},{},{},{},{},{},{},{},{},{}",
            d.front_x_m,
            d.kinetic_energy_j,
            d.max_density_error,
            d.mean_density_error,
            d.max_speed_m_s,
            d.momentum_kg_m_s.x,
            d.momentum_kg_m_s.y,
            d.outside,
            d.wall_contacts
        )?;
        self.out.flush()
    }
}
