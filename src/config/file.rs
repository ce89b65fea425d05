//! The TOML file's shape: its sections and keys as the parser reads them, each value with its
//! position (`toml::Spanned`) for the errors; [`super::parse`] checks their ranges.

use crate::backend::{BackendKind, SnapshotMode};
use crate::scenario::ScenarioKind;
use serde::Deserialize;
use std::path::PathBuf;
use toml::Spanned;

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Config {
    #[serde(default)]
    pub scenario: ScenarioSection,
    #[serde(default)]
    pub geometry: GeometrySection,
    #[serde(default)]
    pub physics: PhysicsSection,
    #[serde(default)]
    pub solver: SolverSection,
    #[serde(default)]
    pub backend: BackendSection,
    #[serde(default)]
    pub output: OutputSection,
    /// `[[sensors]]`: the pressure sensors, replacing the preset's (`sensors = []`: none).
    pub sensors: Option<Spanned<Vec<SensorEntry>>>,
}

/// One `[[sensors]]` table: see [`crate::sensor::SensorSpec`].
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensorEntry {
    pub name: String,
    pub wall: crate::sensor::Wall,
    pub at_m: f64,
    pub face_m: f64,
    /// The points its probe averages (0: no probe).
    #[serde(default = "default_probe_points")]
    pub probe_points: u32,
}

fn default_probe_points() -> u32 {
    crate::sensor::DEFAULT_PROBE_POINTS
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScenarioSection {
    pub name: Option<ScenarioKind>,
    pub particles: Option<Spanned<i64>>,
    pub spacing_m: Option<Spanned<f64>>,
    pub until_s: Option<Spanned<f64>>,
    pub steps: Option<Spanned<i64>>,
    pub dt_s: Option<Spanned<f64>>,
}

/// Overrides of the preset's tank and water blocks.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GeometrySection {
    pub tank_width_m: Option<Spanned<f64>>,
    pub tank_height_m: Option<Spanned<f64>>,
    /// Water blocks, each `{ min_m = [x, y], max_m = [x, y] }`.
    pub blocks: Option<Spanned<Vec<BlockSpec>>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BlockSpec {
    /// `[x, y]`; read as a list so that a corner of one or three numbers is refused by name.
    pub min_m: Spanned<Vec<f64>>,
    pub max_m: Spanned<Vec<f64>>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PhysicsSection {
    pub rest_density_kg_m3: Option<Spanned<f64>>,
    pub gravity_m_s2: Option<Spanned<f64>>,
    pub sound_speed_factor: Option<Spanned<f64>>,
    pub viscosity_alpha: Option<Spanned<f64>>,
    pub support_factor: Option<Spanned<f64>>,
    pub cfl_factor: Option<Spanned<f64>>,
    pub walls: Option<crate::scenario::WallSlip>,
    pub density_diffusion: Option<crate::scenario::DensityDiffusion>,
    pub diffusion_delta: Option<Spanned<f64>>,
    pub kernel: Option<crate::kernel::KernelKind>,
    pub viscosity: Option<crate::solver::viscosity::ViscosityModel>,
    pub wall_pressure: Option<crate::solver::wall_pass::WallPressure>,
    pub wall_contact: Option<crate::boundary::WallContact>,
}

/// The pressure solver and its settings (`[solver]`).
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SolverSection {
    pub kind: Option<crate::solver::SolverKind>,
    pub density_tolerance: Option<Spanned<f64>>,
    pub density_max_error: Option<Spanned<super::OrOff>>,
    pub divergence_tolerance: Option<Spanned<f64>>,
    pub cfl_factor: Option<Spanned<f64>>,
    pub density_warm_start: Option<Spanned<f64>>,
    pub step_control: Option<crate::solver::timestep::StepControl>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BackendSection {
    pub kind: Option<BackendKind>,
    pub workers: Option<Spanned<i64>>,
    pub batches: Option<Spanned<i64>>,
    pub snapshot: Option<SnapshotMode>,
    pub domains: Option<Spanned<i64>>,
    pub stall_after_s: Option<Spanned<f64>>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OutputSection {
    pub out: Option<Spanned<PathBuf>>,
    pub save_state: Option<Spanned<PathBuf>>,
    pub trace: Option<Spanned<PathBuf>>,
    pub frames: Option<Spanned<PathBuf>>,
    pub every_s: Option<Spanned<f64>>,
    pub color: Option<crate::render::ColorBy>,
    pub gif: Option<Spanned<PathBuf>>,
    pub vtk: Option<Spanned<PathBuf>>,
    pub csv_particles: Option<Spanned<PathBuf>>,
    pub checkpoint_every_s: Option<Spanned<f64>>,
    pub sample_hz: Option<Spanned<f64>>,
}
