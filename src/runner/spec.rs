//! What a run is asked to do: its scenario, physics, resolution, target and outputs, checked
//! in one place before anything is built or written.

use super::RunError;
use crate::config::limits::{self, OutOfRange};
use crate::render::ColorBy;
use crate::scenario::{self, Geometry, Physics, Resolution, ScenarioKind, Setup};
use crate::sim::Simulation;
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

/// When a run ends.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum Target {
    Until(f64),
    Steps(u64),
}

impl Target {
    pub fn reached(self, sim: &Simulation) -> bool {
        self.reached_at(sim.steps(), sim.time_s())
    }

    /// Whether a run at `steps` and `time_s` has reached the target.
    pub fn reached_at(self, steps: u64, time_s: f64) -> bool {
        match self {
            Target::Until(t) => time_s >= t,
            Target::Steps(n) => steps >= n,
        }
    }

    /// Progress from 0 to 1.
    pub fn fraction(self, sim: &Simulation) -> f64 {
        match self {
            Target::Until(t) => sim.time_s() / t,
            Target::Steps(n) => sim.steps() as f64 / n as f64,
        }
        .min(1.0)
    }
}

/// The files a run writes.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct OutputSpec {
    /// run.json, series.csv, and checkpoints/.
    pub out: Option<PathBuf>,
    pub save_state: Option<PathBuf>,
    /// PNG frames every `every_s`.
    pub frames: Option<PathBuf>,
    pub color: ColorBy,
    /// An animated GIF of the frames (of this invocation; not continued by a resume).
    pub gif: Option<PathBuf>,
    /// A Chrome trace of this invocation (written by the command line; not continued either).
    pub trace: Option<PathBuf>,
    pub vtk: Option<PathBuf>,
    pub csv_particles: Option<PathBuf>,
    /// Simulated time between frames and particle files.
    pub every_s: f64,
    /// Simulated time between checkpoints.
    pub checkpoint_every_s: Option<f64>,
    /// The rate of sensors_sampled.csv, in Hz (`None`: Lobovský's 20 kHz; a file from before
    /// the sampler has none).
    #[serde(default)]
    pub sample_hz: Option<f64>,
}

impl OutputSpec {
    /// The rate of sensors_sampled.csv.
    pub fn sample_hz(&self) -> f64 {
        self.sample_hz
            .unwrap_or(crate::io::sensors::DEFAULT_SAMPLE_HZ)
    }
}

/// Everything that defines a run: what a checkpoint carries to continue it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunSpec {
    pub scenario: ScenarioKind,
    pub geometry: Geometry,
    pub physics: Physics,
    pub resolution: Resolution,
    pub target: Target,
    pub fixed_dt_s: Option<f32>,
    pub outputs: OutputSpec,
}

/// A run description that is out of range: from a config the parser already refused it, so
/// this is what a damaged (or hand-made) checkpoint's header meets.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum SpecError {
    #[error(transparent)]
    OutOfRange(#[from] OutOfRange),
    #[error("geometry: {0}")]
    Geometry(String),
    #[error("{0} must be at least 1")]
    Zero(&'static str),
    #[error(
        "density diffusion is a term of WCSPH's continuity equation; DFSPH's density is summed: use --density-diffusion none with --solver dfsph"
    )]
    DiffusionNeedsWcsph,
    #[error(
        "Adami's wall pass is WCSPH's wall; DFSPH's walls are boundary volumes with its own pressures: use --wall-pressure per-pair with --solver dfsph"
    )]
    WallPassNeedsWcsph,
    #[error(
        "a fixed time step of {dt_s} s takes {steps:.3e} steps to reach {until_s} s, more than {max:e}",
        max = limits::MAX_STEPS
    )]
    TooManySteps { dt_s: f32, until_s: f64, steps: f64 },
    #[error("its output schedule holds what no run writes: {0}")]
    Schedule(String),
}

impl RunSpec {
    /// Checks every number against [`limits`], as a config file is checked.
    pub fn validate(&self) -> Result<(), SpecError> {
        let f32s = |limit: limits::Limit, x: f32| limit.check_f32(x as f64).map(drop);
        let p = &self.physics;
        f32s(limits::REST_DENSITY, p.rest_density_kg_m3)?;
        f32s(limits::GRAVITY, p.gravity_m_s2)?;
        f32s(limits::SOUND_SPEED_FACTOR, p.sound_speed_factor)?;
        f32s(limits::VISCOSITY_ALPHA, p.viscosity_alpha)?;
        f32s(limits::SUPPORT_FACTOR, p.support_factor)?;
        f32s(limits::CFL_FACTOR, p.cfl_factor)?;
        f32s(limits::DIFFUSION_DELTA, p.diffusion_delta)?;
        if p.density_diffusion != crate::scenario::DensityDiffusion::None
            && p.solver.kind == crate::solver::SolverKind::Dfsph
        {
            return Err(SpecError::DiffusionNeedsWcsph);
        }
        if p.wall_pressure == crate::solver::wall_pass::WallPressure::Adami
            && p.solver.kind == crate::solver::SolverKind::Dfsph
        {
            return Err(SpecError::WallPassNeedsWcsph);
        }
        f32s(limits::DENSITY_TOLERANCE, p.solver.density_tolerance)?;
        if let Some(largest) = p.solver.density_max_error {
            f32s(limits::DENSITY_MAX_ERROR, largest)?;
        }
        f32s(limits::DIVERGENCE_TOLERANCE, p.solver.divergence_tolerance)?;
        f32s(limits::SOLVER_CFL_FACTOR, p.solver.cfl_factor)?;
        f32s(limits::DENSITY_WARM_START, p.solver.density_warm_start)?;
        let g = &self.geometry;
        f32s(limits::TANK_WIDTH, g.tank_m.x)?;
        f32s(limits::TANK_HEIGHT, g.tank_m.y)?;
        crate::config::check_blocks(g).map_err(SpecError::Geometry)?;
        let scale_ok = [g.base_length_m, g.speed_factor, g.speed_height_m]
            .iter()
            .all(|x| *x > 0.0 && x.is_finite());
        if !(scale_ok && g.default_until_s > 0.0 && g.default_until_s.is_finite()) {
            return Err(SpecError::Geometry(
                "its length, speed and time scales must be positive".into(),
            ));
        }
        match self.resolution {
            Resolution::Particles(0) => return Err(SpecError::Zero("scenario.particles")),
            Resolution::Particles(_) => {}
            Resolution::Spacing(s) => f32s(limits::SPACING, s)?,
        }
        match self.target {
            Target::Steps(0) => return Err(SpecError::Zero("scenario.steps")),
            Target::Steps(_) => {}
            Target::Until(t) => drop(limits::UNTIL.check(t)?),
        }
        if let Some(dt) = self.fixed_dt_s {
            f32s(limits::DT, dt)?;
            if let Target::Until(until_s) = self.target {
                let steps = until_s / dt as f64;
                if steps > limits::MAX_STEPS {
                    return Err(SpecError::TooManySteps {
                        dt_s: dt,
                        until_s,
                        steps,
                    });
                }
            }
        }
        limits::EVERY.check(self.outputs.every_s)?;
        if let Some(hz) = self.outputs.sample_hz {
            limits::SAMPLE_HZ.check(hz)?;
        }
        if let Some(c) = self.outputs.checkpoint_every_s {
            limits::CHECKPOINT_EVERY.check(c)?;
        }
        Ok(())
    }

    pub fn build(&self) -> Result<Setup, RunError> {
        self.build_for(scenario::memory::BackendCost::default())
    }

    /// The setup, refused before its particles are allocated if a backend that costs
    /// `backend` could not hold it.
    pub fn build_for(&self, backend: scenario::memory::BackendCost) -> Result<Setup, RunError> {
        self.validate()?;
        Ok(scenario::build_checked(
            self.scenario,
            self.geometry.clone(),
            self.resolution,
            self.physics,
            backend,
        )?)
    }
}
