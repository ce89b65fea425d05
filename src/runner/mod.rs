//! A run with its outputs: the loop `sph2d run` and `sph2d resume` drive. The command line
//! parses and reports; this module checks the plan, opens the outputs, steps the simulation,
//! writes rows, pictures, particle files and checkpoints on schedule, and resumes from a
//! checkpoint bit for bit.

mod outputs;

use crate::backend::BackendConfig;
use crate::diagnostics::Diagnostics;
use crate::io::checkpoint::{self, Checkpoint};
use crate::io::particles::Collection;
use crate::io::run_info::RunSummary;
use crate::render::ColorBy;
use crate::scenario::{self, Geometry, Physics, Resolution, ScenarioKind, Setup};
use crate::sim::Simulation;
use outputs::Outputs;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

/// Rows a run writes to series.csv, at least.
pub const SERIES_ROWS: u64 = 400;

/// When a run ends.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum Target {
    Until(f64),
    Steps(u64),
}

impl Target {
    pub fn reached(self, sim: &Simulation) -> bool {
        match self {
            Target::Until(t) => sim.time_s() >= t,
            Target::Steps(n) => sim.steps() >= n,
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
    pub vtk: Option<PathBuf>,
    pub csv_particles: Option<PathBuf>,
    /// Simulated time between frames and particle files.
    pub every_s: f64,
    /// Simulated time between checkpoints.
    pub checkpoint_every_s: Option<f64>,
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

impl RunSpec {
    pub fn build(&self) -> Result<Setup, RunError> {
        scenario::build_with(
            self.scenario,
            self.geometry.clone(),
            self.resolution,
            self.physics,
        )
        .map_err(|e| RunError::Usage(e.to_string()))
    }
}

/// Where the output schedule stands: part of a checkpoint, so a resumed run writes its outputs
/// at the same times an uninterrupted one would.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Schedule {
    /// Next series row, as a fraction of the run.
    pub next_row: f64,
    pub next_output_s: f64,
    pub next_checkpoint_s: f64,
    pub vtk: Collection,
    pub max_density_error: f32,
}

/// What a checkpoint's header holds: the run, its schedule, and facts of the world it was made
/// with, checked on resume so a checkpoint is never loaded into a different scenario.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CheckpointHeader {
    pub spec: RunSpec,
    pub schedule: Schedule,
    pub fluid_particles: usize,
    pub spacing_m: f32,
    pub particle_mass_kg: f32,
}

#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// Bad input; nothing was written.
    #[error("{0}")]
    Usage(String),
    /// The run failed; what it wrote so far is kept.
    #[error("{0}")]
    Failed(String),
}

/// How a run ended.
#[derive(Debug)]
pub enum Ending {
    Finished,
    Interrupted,
    /// A phase failed: the error names the step, phase, worker and particle.
    Failed(crate::sim::StepError),
}

/// What `sph2d resume` may change.
#[derive(Clone, Debug, Default)]
pub struct ResumeChanges {
    pub target: Option<Target>,
    pub out: Option<PathBuf>,
    pub save_state: Option<PathBuf>,
}

pub struct Runner {
    pub spec: RunSpec,
    pub setup: Setup,
    pub backend: BackendConfig,
    pub sim: Simulation,
    outputs: Outputs,
    schedule: Schedule,
}

/// A started simulation, or why its backend's threads could not start.
fn started(
    sim: std::io::Result<Simulation>,
    backend: &BackendConfig,
) -> Result<Simulation, RunError> {
    sim.map_err(|e| {
        RunError::Failed(format!(
            "cannot start the {} backend: {e}",
            backend.kind.name()
        ))
    })
}

impl Runner {
    /// Checks `spec`, opens its outputs and starts the backend.
    pub fn new(spec: RunSpec, backend: BackendConfig) -> Result<Self, RunError> {
        let setup = spec.build()?;
        let outputs = Outputs::open(&spec, &setup, &backend, None)?;
        let sim = started(Simulation::new(&setup, &backend, spec.fixed_dt_s), &backend)?;
        Ok(Self {
            spec,
            setup,
            backend,
            sim,
            outputs,
            schedule: Schedule::default(),
        })
    }

    /// Continues the run saved in `path`, on `backend`, with `changes`.
    pub fn resume(
        path: &Path,
        backend: BackendConfig,
        changes: ResumeChanges,
    ) -> Result<Self, RunError> {
        let saved: Checkpoint<CheckpointHeader> =
            checkpoint::read(path).map_err(|e| RunError::Usage(e.to_string()))?;
        let header = saved.header;
        let mut spec = header.spec;
        let setup = spec.build()?;
        let w = &setup.world;
        if setup.particles.len() != header.fluid_particles
            || saved.particles.len() != header.fluid_particles
            || w.spacing_m.to_bits() != header.spacing_m.to_bits()
            || w.particle_mass_kg.to_bits() != header.particle_mass_kg.to_bits()
        {
            return Err(RunError::Usage(format!(
                "{} was made for another scenario or resolution than this sph2d builds from it ({} particles, spacing {} m); refusing to load it",
                path.display(),
                header.fluid_particles,
                header.spacing_m
            )));
        }
        if let Some(target) = changes.target {
            spec.target = target;
        }
        if changes.out.is_some() {
            spec.outputs.out = changes.out;
        }
        if changes.save_state.is_some() {
            spec.outputs.save_state = changes.save_state;
        }
        spec.outputs.gif = None;
        let outputs = Outputs::open(&spec, &setup, &backend, Some(saved.steps))?;
        let restored = Simulation::restore(
            &setup,
            &backend,
            spec.fixed_dt_s,
            saved.particles,
            (saved.steps, saved.time_s, saved.last_dt_s),
        );
        let sim = started(restored, &backend)?;
        Ok(Self {
            spec,
            setup,
            backend,
            sim,
            outputs,
            schedule: header.schedule,
        })
    }

    /// Steps until the target, `stop` or a failure; `progress` is called after every step.
    pub fn run(
        &mut self,
        stop: &AtomicBool,
        progress: &mut dyn FnMut(&Simulation, f64),
    ) -> Result<(Ending, RunSummary), RunError> {
        let start = Instant::now();
        let start_steps = self.sim.steps();
        let target = self.spec.target;
        let row_interval = 1.0 / SERIES_ROWS as f64;
        if self.sim.steps() == 0 {
            let d = self.outputs.row(&self.sim)?;
            self.schedule.max_density_error = d.max_density_error;
            self.schedule.next_row = row_interval;
        }
        let mut last = Diagnostics::measure(self.sim.particles(), self.sim.world());
        self.on_schedule()?;
        let ending = loop {
            if target.reached(&self.sim) {
                break Ending::Finished;
            }
            if stop.load(Ordering::SeqCst) {
                break Ending::Interrupted;
            }
            if let Err(e) = self.sim.step() {
                break Ending::Failed(e);
            }
            let fraction = target.fraction(&self.sim);
            if fraction >= self.schedule.next_row || target.reached(&self.sim) {
                self.schedule.next_row =
                    (fraction / row_interval).floor() * row_interval + row_interval;
                last = self.outputs.row(&self.sim)?;
                self.schedule.max_density_error =
                    self.schedule.max_density_error.max(last.max_density_error);
            }
            self.on_schedule()?;
            progress(&self.sim, fraction);
        };
        let wall = start.elapsed().as_secs_f64();
        let steps_per_s = (self.sim.steps() - start_steps) as f64 / wall.max(1e-9);
        let summary = RunSummary {
            steps: self.sim.steps(),
            simulated_time_s: self.sim.time_s(),
            wall_time_s: wall,
            steps_per_s,
            particle_steps_per_s: steps_per_s * self.sim.particles().len() as f64,
            max_density_error: self.schedule.max_density_error,
            outside_particles: last.outside,
            interrupted: matches!(ending, Ending::Interrupted),
        };
        self.outputs.finish(&summary)?;
        if let (Ending::Finished, Some(path)) = (&ending, &self.spec.outputs.save_state) {
            crate::io::state::write(
                path,
                self.sim.steps(),
                self.sim.time_s(),
                &self.sim.particles_by_id(),
            )
            .map_err(|e| RunError::Failed(format!("cannot write {}: {e}", path.display())))?;
        }
        Ok((ending, summary))
    }

    /// Writes the pictures, particle files and checkpoints that are due.
    fn on_schedule(&mut self) -> Result<(), RunError> {
        let t = self.sim.time_s();
        let every = self.spec.outputs.every_s;
        if t >= self.schedule.next_output_s {
            self.outputs
                .snapshot(&self.sim, &self.spec.outputs, &mut self.schedule.vtk)?;
            self.schedule.next_output_s = ((t / every).floor() + 1.0) * every;
        }
        if let Some(interval) = self.spec.outputs.checkpoint_every_s
            && t >= self.schedule.next_checkpoint_s
        {
            self.schedule.next_checkpoint_s = ((t / interval).floor() + 1.0) * interval;
            let header = CheckpointHeader {
                spec: self.spec.clone(),
                schedule: self.schedule.clone(),
                fluid_particles: self.setup.particles.len(),
                spacing_m: self.setup.world.spacing_m,
                particle_mass_kg: self.setup.world.particle_mass_kg,
            };
            self.outputs.checkpoint(&self.sim, header)?;
        }
        Ok(())
    }
}
