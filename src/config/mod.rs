//! `--config FILE.toml`: a run described in a file. Every key is optional; the command line
//! overrides the file, and the file overrides the scenario's preset.
//!
//! Errors name the file, the line, the key and what is allowed: unknown keys and wrong types are
//! caught by the parser (`deny_unknown_fields`), ranges by [`parse`], which knows
//! each value's position through `toml::Spanned`.

use crate::backend::{BackendKind, SnapshotMode};
use crate::scenario::{Block, Geometry, Physics, ScenarioKind};
use glam::Vec2;
use std::path::{Path, PathBuf};

mod file;
pub mod limits;
mod parse;
mod template;

pub use file::{
    BackendSection, BlockSpec, Config, GeometrySection, OutputSection, PhysicsSection,
    ScenarioSection, SensorEntry, SolverSection,
};

pub use parse::parse;
pub use template::template;

/// A setting that may be switched off: a number, or the word `off` (on the command line and,
/// as a string, in a file).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum OrOff {
    Off,
    Value(f64),
}

impl std::str::FromStr for OrOff {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s {
            "off" => Ok(OrOff::Off),
            _ => s
                .parse()
                .map(OrOff::Value)
                .map_err(|_| format!("expected a number or off, not {s:?}")),
        }
    }
}

impl<'de> serde::Deserialize<'de> for OrOff {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        #[derive(serde::Deserialize)]
        #[serde(untagged)]
        enum Raw {
            Number(f64),
            Word(String),
        }
        match Raw::deserialize(d)? {
            Raw::Number(x) => Ok(OrOff::Value(x)),
            Raw::Word(w) => w.parse().map_err(serde::de::Error::custom),
        }
    }
}

impl OrOff {
    /// The value checked against `limit` (`None`: off), or why it is out of range.
    pub fn check_f32(self, limit: limits::Limit) -> Result<Option<f32>, limits::OutOfRange> {
        match self {
            OrOff::Off => Ok(None),
            OrOff::Value(x) => limit.check_f32(x).map(Some),
        }
    }
}

/// The output paths a config file names, each with the line that names it.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct OutputPaths {
    pub out: Option<Located<PathBuf>>,
    pub save_state: Option<Located<PathBuf>>,
    pub trace: Option<Located<PathBuf>>,
    pub frames: Option<Located<PathBuf>>,
    pub gif: Option<Located<PathBuf>>,
    pub vtk: Option<Located<PathBuf>>,
    pub csv_particles: Option<Located<PathBuf>>,
}

/// A value from a config file and where it stands there.
#[derive(Clone, Debug, PartialEq)]
pub struct Located<T> {
    pub value: T,
    pub key: &'static str,
    pub line: usize,
}

/// A config error: `file:line: key: what` in one line (`file: what` for the whole file, line 0).
#[derive(Debug, thiserror::Error, PartialEq)]
#[error("{file}{}: {what}", at_line(*.line))]
pub struct ConfigError {
    pub file: String,
    pub line: usize,
    pub what: String,
}

/// `:line`, or nothing for an error of the whole file (line 0: it could not be read).
fn at_line(line: usize) -> String {
    if line == 0 {
        String::new()
    } else {
        format!(":{line}")
    }
}

/// An error found later (building the scenario, opening an output) about a value that came from
/// a config file: names the file and the value's line.
#[derive(Debug, thiserror::Error)]
#[error("{file}:{line}: {key}")]
pub struct FromConfig<E: std::error::Error + 'static> {
    pub file: String,
    pub line: usize,
    pub key: &'static str,
    #[source]
    pub source: E,
}

/// The validated overrides a config file makes.
#[derive(Debug, Default)]
pub struct Settings {
    /// The file's name, for errors found later.
    pub file: String,
    /// The line of `particles` or `spacing_m`, to name in a resolution error found only when
    /// the scenario is built (one that would not fit in memory).
    pub resolution_line: Option<(&'static str, usize)>,
    /// The line of the geometry's first override, to name when the scenario's preset blocks do
    /// not fit the resized tank.
    pub geometry_line: Option<(&'static str, usize)>,
    /// The line of `[[sensors]]`, to name when a sensor is not on its wall.
    pub sensors_line: Option<usize>,
    pub scenario: Option<ScenarioKind>,
    pub particles: Option<u64>,
    pub spacing_m: Option<f64>,
    pub until_s: Option<f64>,
    pub steps: Option<u64>,
    pub dt_s: Option<f64>,
    pub tank_m: (Option<f64>, Option<f64>),
    pub blocks: Option<Vec<Block>>,
    pub sensors: Option<Vec<crate::sensor::SensorSpec>>,
    pub physics: PhysicsOverrides,
    pub backend: Option<BackendKind>,
    pub workers: Option<usize>,
    pub batches: Option<usize>,
    pub snapshot: Option<SnapshotMode>,
    pub domains: Option<usize>,
    pub stall_after_s: Option<f64>,
    pub output: OutputPaths,
    pub every_s: Option<f64>,
    pub checkpoint_every_s: Option<f64>,
    pub sample_hz: Option<f64>,
    pub color: Option<crate::render::ColorBy>,
}

#[derive(Debug, Default, Clone, Copy)]
pub struct PhysicsOverrides {
    pub rest_density_kg_m3: Option<f32>,
    pub gravity_m_s2: Option<f32>,
    pub sound_speed_factor: Option<f32>,
    pub viscosity_alpha: Option<f32>,
    pub support_factor: Option<f32>,
    pub cfl_factor: Option<f32>,
    pub walls: Option<crate::scenario::WallSlip>,
    pub density_diffusion: Option<crate::scenario::DensityDiffusion>,
    pub diffusion_delta: Option<f32>,
    pub kernel: Option<crate::kernel::KernelKind>,
    pub viscosity: Option<crate::solver::viscosity::ViscosityModel>,
    pub wall_pressure: Option<crate::solver::wall_pass::WallPressure>,
    pub wall_contact: Option<crate::boundary::WallContact>,
    pub solver: SolverOverrides,
}

/// Overrides of the solver's defaults, from `[solver]` or the command line.
#[derive(Debug, Default, Clone, Copy)]
pub struct SolverOverrides {
    pub kind: Option<crate::solver::SolverKind>,
    pub density_tolerance: Option<f32>,
    /// `Some(None)`: the largest error switched off.
    pub density_max_error: Option<Option<f32>>,
    pub divergence_tolerance: Option<f32>,
    pub cfl_factor: Option<f32>,
    pub density_warm_start: Option<f32>,
    pub step_control: Option<crate::solver::timestep::StepControl>,
}

impl SolverOverrides {
    pub fn apply(&self, s: crate::solver::Solver) -> crate::solver::Solver {
        crate::solver::Solver {
            kind: self.kind.unwrap_or(s.kind),
            density_tolerance: self.density_tolerance.unwrap_or(s.density_tolerance),
            density_max_error: self.density_max_error.unwrap_or(s.density_max_error),
            divergence_tolerance: self.divergence_tolerance.unwrap_or(s.divergence_tolerance),
            cfl_factor: self.cfl_factor.unwrap_or(s.cfl_factor),
            density_warm_start: self.density_warm_start.unwrap_or(s.density_warm_start),
            step_control: self.step_control.unwrap_or(s.step_control),
        }
    }

    /// These overrides, each replaced by `first`'s where it has one.
    pub fn or(self, first: SolverOverrides) -> SolverOverrides {
        SolverOverrides {
            kind: first.kind.or(self.kind),
            density_tolerance: first.density_tolerance.or(self.density_tolerance),
            density_max_error: first.density_max_error.or(self.density_max_error),
            divergence_tolerance: first.divergence_tolerance.or(self.divergence_tolerance),
            cfl_factor: first.cfl_factor.or(self.cfl_factor),
            density_warm_start: first.density_warm_start.or(self.density_warm_start),
            step_control: first.step_control.or(self.step_control),
        }
    }
}

impl PhysicsOverrides {
    /// `kind`'s physics for the solver these overrides name (WCSPH if none:
    /// [`ScenarioKind::physics_for`]), with the overrides applied: the one place a run, a
    /// resume's check and a benchmark take their physics from.
    pub fn for_scenario(&self, kind: ScenarioKind) -> Physics {
        self.apply(kind.physics_for(self.solver.kind.unwrap_or_default()))
    }

    pub fn apply(&self, p: Physics) -> Physics {
        Physics {
            solver: self.solver.apply(p.solver),
            rest_density_kg_m3: self.rest_density_kg_m3.unwrap_or(p.rest_density_kg_m3),
            gravity_m_s2: self.gravity_m_s2.unwrap_or(p.gravity_m_s2),
            sound_speed_factor: self.sound_speed_factor.unwrap_or(p.sound_speed_factor),
            // Another viscosity model than the preset's brings its own α unless one is given.
            viscosity_alpha: self.viscosity_alpha.unwrap_or(match self.viscosity {
                Some(model) if model != p.viscosity => model.default_alpha(),
                _ => p.viscosity_alpha,
            }),
            viscosity: self.viscosity.unwrap_or(p.viscosity),
            wall_pressure: self.wall_pressure.unwrap_or(p.wall_pressure),
            wall_contact: self.wall_contact.unwrap_or(p.wall_contact),
            // Another kernel than the preset's brings its own support unless one is given.
            support_factor: self.support_factor.unwrap_or(match self.kernel {
                Some(kernel) if kernel != p.kernel => kernel.default_support_factor(),
                _ => p.support_factor,
            }),
            kernel: self.kernel.unwrap_or(p.kernel),
            cfl_factor: self.cfl_factor.unwrap_or(p.cfl_factor),
            walls: self.walls.unwrap_or(p.walls),
            density_diffusion: self.density_diffusion.unwrap_or(p.density_diffusion),
            diffusion_delta: self.diffusion_delta.unwrap_or(p.diffusion_delta),
        }
    }
}

impl Settings {
    /// The preset's geometry with this file's overrides; checks that every block is in the tank
    /// and names the file's line when one is not.
    pub fn geometry(&self, preset: Geometry) -> Result<Geometry, ConfigError> {
        let tank_m = Vec2::new(
            self.tank_m.0.map_or(preset.tank_m.x, |w| w as f32),
            self.tank_m.1.map_or(preset.tank_m.y, |h| h as f32),
        );
        let sensors = self.sensors.clone().unwrap_or(preset.sensors.clone());
        let mut geometry = Geometry {
            tank_m,
            blocks: self.blocks.clone().unwrap_or(preset.blocks.clone()),
            sensors,
            ..preset
        };
        if let Some(line) = self.sensors_line {
            crate::sensor::SensorSpec::check_all(&geometry.sensors, geometry.tank_m).map_err(
                |what| ConfigError {
                    file: self.file.clone(),
                    line,
                    what: format!("sensors: {what}"),
                },
            )?;
        }
        check_blocks(&geometry).map_err(|what| {
            let (key, line) = self.geometry_line.unwrap_or(("geometry", 0));
            ConfigError {
                file: self.file.clone(),
                line,
                what: format!("{key}: {what}"),
            }
        })?;
        if self.blocks.is_some() {
            // The file's water, not the preset's, sets the spacing and the sound speed.
            geometry.fit_lengths_to_blocks();
        }
        Ok(geometry)
    }
}

/// Every block must be a non-empty box inside the tank.
pub fn check_blocks(g: &Geometry) -> Result<(), String> {
    for (i, b) in g.blocks.iter().enumerate() {
        let inside = b.min_m.cmpge(Vec2::ZERO).all() && b.max_m.cmple(g.tank_m).all();
        if !inside || !b.min_m.cmplt(b.max_m).all() {
            let which = if g.blocks.len() == 1 {
                "the water block".to_string()
            } else {
                format!("block {}", i + 1)
            };
            return Err(format!(
                "{which} ({:?}..{:?} m) must be a non-empty box inside the tank 0..{:?} m",
                b.min_m.to_array(),
                b.max_m.to_array(),
                g.tank_m.to_array()
            ));
        }
    }
    if g.blocks.is_empty() {
        return Err("needs at least one block of water".into());
    }
    // Each block is filled on its own lattice: where two overlap, particles lie on each other.
    for (i, a) in g.blocks.iter().enumerate() {
        for (j, b) in g.blocks.iter().enumerate().skip(i + 1) {
            if a.min_m.max(b.min_m).cmplt(a.max_m.min(b.max_m)).all() {
                return Err(format!(
                    "blocks {} ({:?}..{:?} m) and {} ({:?}..{:?} m) overlap: their particles would lie on top of each other; make them disjoint (touching is fine)",
                    i + 1,
                    a.min_m.to_array(),
                    a.max_m.to_array(),
                    j + 1,
                    b.min_m.to_array(),
                    b.max_m.to_array()
                ));
            }
        }
    }
    crate::sensor::SensorSpec::check_all(&g.sensors, g.tank_m)
}

/// The longest config read: a config is a page of text.
const CONFIG_BYTES: u64 = 1 << 20;

/// Reads and validates `path`.
pub fn load(path: &Path) -> Result<Settings, ConfigError> {
    let file = path.display().to_string();
    let cannot = |e: std::io::Error| ConfigError {
        file: file.clone(),
        line: 0,
        what: format!("cannot read: {e}"),
    };
    let bytes = crate::io::read_bounded(path, CONFIG_BYTES).map_err(cannot)?;
    let text = String::from_utf8(bytes)
        .map_err(|_| cannot(std::io::Error::other("it is not UTF-8 text")))?;
    parse(&text, &file)
}

#[cfg(test)]
mod test;
