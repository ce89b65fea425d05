//! A run with its outputs: the loop `sph2d run` and `sph2d resume` drive. The command line
//! parses and reports; this module checks the plan, opens the outputs, steps the simulation,
//! writes rows, pictures, particle files and checkpoints on schedule, and resumes from a
//! checkpoint bit for bit.

mod checks;
mod error;
mod existing;
mod outputs;
mod schedule;
mod spec;

use checks::check_particles;
pub use error::RunError;
pub use outputs::{
    CHECKPOINTS, Earlier, Opening, RUN_JSON, SENSORS_CSV, SENSORS_SAMPLED_CSV, SERIES_CSV,
};
use schedule::MAXED_STEPS_SAID;
pub use schedule::{IterationTally, Schedule};
pub use spec::{OutputSpec, RunSpec, SpecError, Target};

use crate::backend::BackendConfig;
use crate::diagnostics::Diagnostics;
use crate::io::checkpoint::{self, Checkpoint};
use crate::io::run_info::{DENSITY_ERROR_BOUND, RunStatus, RunSummary};
use crate::scenario::Setup;
use crate::sim::Simulation;
use outputs::Outputs;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Rows a run writes to series.csv, at least.
pub const SERIES_ROWS: u64 = 400;

/// What a checkpoint's header holds: the run, its schedule, and facts of the world it was made
/// with, checked on resume so a checkpoint is never loaded into a different scenario.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CheckpointHeader {
    /// The run's id (its run.json's), so its checkpoints are told from another run's.
    pub run_id: String,
    pub spec: RunSpec,
    pub schedule: Schedule,
    pub fluid_particles: usize,
    pub spacing_m: f32,
    pub particle_mass_kg: f32,
}

/// How a run ended.
#[derive(Debug)]
pub enum Ending {
    Finished,
    /// Asked to stop (by the signal named).
    Interrupted(String),
    /// A phase failed: the error names the step, phase, worker and particle.
    Failed(crate::sim::StepError),
    /// A step did not move the clock: it would never reach its target.
    Stalled(ClockStalled),
}

/// A step whose dt, added to the time, leaves it as it was.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error(
    "step {step}: its time step, {dt_s:e} s, no longer advances the clock at t = {time_s} s (a particle moves far faster than the water can), so the run would never reach its target"
)]
pub struct ClockStalled {
    pub step: u64,
    pub dt_s: f32,
    pub time_s: f64,
}

/// What `sph2d resume` may change.
#[derive(Clone, Debug, Default)]
pub struct ResumeChanges {
    pub target: Option<Target>,
    pub out: Option<PathBuf>,
    pub save_state: Option<PathBuf>,
    /// A GIF and a trace of the resumed part: the run's own are one process's and are not
    /// continued (the resume says so when the run had them and none is given).
    pub gif: Option<PathBuf>,
    pub trace: Option<PathBuf>,
    /// Rewrite a finished run from the checkpoint (or clear another run's files in `out`).
    pub overwrite: bool,
}

pub struct Runner {
    pub spec: RunSpec,
    /// The run's world; its particles have gone to `sim` (this `particles` is empty).
    pub setup: Setup,
    pub backend: BackendConfig,
    pub sim: Simulation,
    outputs: Outputs,
    schedule: Schedule,
    run_id: String,
}

/// What is left of a run once its steps and threads are done: its run.json and the lock on its
/// folder, for an output finished after them (the trace) to record that it failed.
pub struct Finished(Outputs);

impl Finished {
    pub fn record_failure(&mut self, error: String) -> Result<(), RunError> {
        self.0.record_failure(error)
    }
}

impl Runner {
    /// Ends the simulation (its threads are joined) and keeps the run's record.
    pub fn into_finished(self) -> Finished {
        let Runner { outputs, .. } = self;
        Finished(outputs)
    }
}

/// A started simulation, or why its backend's threads could not start.
fn started(
    sim: Result<Simulation, crate::sim::StartError>,
    backend: &BackendConfig,
) -> Result<Simulation, RunError> {
    sim.map_err(|e| match e {
        crate::sim::StartError::Threads(source)
        | crate::sim::StartError::Domains(crate::domains::DomainsError::Start(source)) => {
            RunError::Start {
                backend: backend.kind.name(),
                source,
            }
        }
        crate::sim::StartError::Domains(refused) => RunError::Domains(refused),
    })
}

impl Runner {
    /// Checks `spec`, starts the backend and opens the outputs. `inputs` are the files this
    /// invocation reads (a config), which no output may name; `overwrite` lets the run clear
    /// another run's files out of its `--out` folder.
    pub fn new(
        spec: RunSpec,
        backend: BackendConfig,
        inputs: &[(&'static str, PathBuf)],
        overwrite: bool,
    ) -> Result<Self, RunError> {
        let mut setup = spec.build_for(backend.memory_cost())?;
        // The simulation takes the particles: the run holds them once.
        let particles = std::mem::take(&mut setup.particles);
        let sim = started(
            Simulation::start(&setup, &backend, spec.fixed_dt_s, particles),
            &backend,
        )?;
        let opening = Opening {
            run_id: crate::io::run_info::new_run_id(),
            resumed: None,
            earlier: None,
            overwrite,
            inputs,
        };
        let outputs = Outputs::open(&spec, &setup, &backend, &opening)?;
        Ok(Self {
            spec,
            setup,
            backend,
            sim,
            outputs,
            schedule: Schedule::default(),
            run_id: opening.run_id,
        })
    }

    /// Continues the run saved in `path`, on `backend`, with `changes`. The checkpoint's output
    /// paths are absolute, so the run writes where it wrote before, wherever this is started.
    pub fn resume(
        path: &Path,
        backend: BackendConfig,
        changes: ResumeChanges,
    ) -> Result<Self, RunError> {
        let (saved, mut setup) = checked_checkpoint(path, &backend)?;
        let Checkpoint {
            header,
            clock,
            particles,
        } = saved;
        let (steps, time_s) = (clock.steps, clock.time_s);
        let mut spec = header.spec;
        let earlier_out = spec.outputs.out.clone();
        let earlier_files: Vec<PathBuf> = [&spec.outputs.gif, &spec.outputs.trace]
            .into_iter()
            .flatten()
            .cloned()
            .collect();
        let (out_given, overwrite) = (changes.out.is_some(), changes.overwrite);
        let notes = apply_changes(&mut spec, changes)?;
        if spec.target.reached_at(steps, time_s) {
            return Err(RunError::TargetReached {
                checkpoint: path.to_owned(),
                steps,
                time_s,
            });
        }
        // The checkpoint names its run's folder absolutely: a folder moved since is not
        // recreated where it was.
        if let (false, Some(out)) = (out_given, &spec.outputs.out)
            && !out.exists()
        {
            return Err(RunError::RunMoved {
                checkpoint: path.to_owned(),
                out: out.clone(),
            });
        }
        // The checkpoint's particles replace the setup's, which are not kept.
        setup.particles = Vec::new();
        let restored = Simulation::restore(&setup, &backend, spec.fixed_dt_s, particles, clock);
        let sim = started(restored, &backend)?;
        let inputs = [("the checkpoint", path.to_owned())];
        let opening = Opening {
            run_id: header.run_id,
            resumed: Some((path, steps, time_s)),
            earlier: Some(Earlier {
                out: earlier_out.as_deref(),
                series_rows: header.schedule.series_rows,
                files: &earlier_files,
            }),
            overwrite,
            inputs: &inputs,
        };
        let outputs = Outputs::open(&spec, &setup, &backend, &opening)?;
        for note in notes {
            use std::io::Write as _;
            let _ = writeln!(std::io::stderr(), "{note}");
        }
        // Rows fall at fixed fractions of the target, which a resume may have moved: the next
        // is the one after the checkpoint on the new target (the stored one on the same).
        let mut schedule = header.schedule;
        schedule.next_row = Schedule::row_after(spec.target.fraction(&sim));
        Ok(Self {
            spec,
            setup,
            backend,
            sim,
            outputs,
            schedule,
            run_id: opening.run_id,
        })
    }

    /// Steps until the target, `stop` or a failure, and records in run.json how the run ended.
    /// `stop` is asked before every step: `Some(reason)` ends the run as interrupted.
    pub fn run(
        &mut self,
        stop: &dyn Fn() -> Option<String>,
        progress: &mut dyn FnMut(&Simulation, f64),
    ) -> Result<(Ending, RunSummary), RunError> {
        let result = self.run_inner(stop, progress);
        if let Err(e) = &result {
            // Best effort: the run already failed on an output, this may fail too.
            let _ =
                self.outputs
                    .finish(RunStatus::Failed, Some(crate::report::chain(e)), None, None);
        }
        result
    }

    fn run_inner(
        &mut self,
        stop: &dyn Fn() -> Option<String>,
        progress: &mut dyn FnMut(&Simulation, f64),
    ) -> Result<(Ending, RunSummary), RunError> {
        let start = Instant::now();
        let start_steps = self.sim.steps();
        let target = self.spec.target;
        self.sim.end_at(match target {
            Target::Until(t) => Some(t),
            Target::Steps(_) => None,
        });
        let (mut last, measured) = match self.sim.diagnostics() {
            Ok(d) => (d, None),
            Err(e) => (Diagnostics::default(), Some(Ending::Failed(e))),
        };
        // A resume from step 0 into its own series has that row already.
        if measured.is_none() && self.sim.steps() == 0 && !self.outputs.has_row(0) {
            self.outputs.row(&self.sim, &last)?;
            self.schedule.max_density_error = last.max_density_error;
            self.schedule.next_row = Schedule::row_after(0.0);
        }
        self.on_schedule()?;
        let ending = if let Some(failed) = measured {
            failed
        } else {
            loop {
                if target.reached(&self.sim) {
                    break Ending::Finished;
                }
                if let Some(reason) = stop() {
                    break Ending::Interrupted(reason);
                }
                let before_s = self.sim.time_s();
                if let Err(e) = self.sim.step() {
                    break Ending::Failed(e);
                }
                if self.sim.time_s() == before_s {
                    break Ending::Stalled(ClockStalled {
                        step: self.sim.steps() - 1,
                        dt_s: self.sim.last_dt_s(),
                        time_s: before_s,
                    });
                }
                let fraction = target.fraction(&self.sim);
                if let Some(ending) = self.after_step(fraction, &mut last)? {
                    break ending;
                }
                progress(&self.sim, fraction);
            }
        };
        let summary = self.summary(start.elapsed().as_secs_f64(), start_steps, &last);
        if let (Ending::Finished, Some(path)) = (&ending, &self.spec.outputs.save_state) {
            crate::io::state::write(
                path,
                self.sim.steps(),
                self.sim.time_s(),
                &self.sim.particles_by_id()?,
            )
            .map_err(|source| RunError::Write {
                path: path.clone(),
                source,
            })?;
        }
        let (status, error) = match &ending {
            Ending::Finished => (RunStatus::Finished, None),
            Ending::Interrupted(reason) => (RunStatus::Interrupted, Some(reason.clone())),
            Ending::Failed(e) => (
                RunStatus::Failed,
                Some(format!("the run stopped at {}", crate::report::chain(e))),
            ),
            Ending::Stalled(e) => (RunStatus::Failed, Some(e.to_string())),
        };
        self.outputs.finish(
            status,
            error,
            Some(summary.clone()),
            self.spec.outputs.gif.as_deref(),
        )?;
        Ok((ending, summary))
    }

    /// What follows a step: its sensors' row and peaks, its solves' iterations, the series' row
    /// when one is due (at `fraction` of the target), checkpoints and outputs on schedule. A
    /// failure to measure the particles ends the run.
    fn after_step(
        &mut self,
        fraction: f64,
        last: &mut Diagnostics,
    ) -> Result<Option<Ending>, RunError> {
        self.outputs.sensors_row(&self.sim)?;
        self.record_sensor_peaks();
        let maxed = self.sim.last_step_maxed();
        self.schedule
            .iterations
            .add(outputs::solve_iterations(&self.sim), maxed);
        // The first few such steps are named; all are counted in run.json.
        if maxed && self.schedule.iterations.maxed_steps <= MAXED_STEPS_SAID {
            use std::io::Write as _;
            let (density, divergence) = outputs::solve_iterations(&self.sim);
            let more = if self.schedule.iterations.maxed_steps == MAXED_STEPS_SAID {
                "; further such steps are counted in run.json, not named"
            } else {
                ""
            };
            let _ = writeln!(
                std::io::stderr(),
                "step {}: a pressure solve ran its maximum iterations (density {density}, divergence {divergence}) without reaching its tolerance{more}",
                self.sim.steps()
            );
        }
        if fraction >= self.schedule.next_row || self.spec.target.reached(&self.sim) {
            self.schedule.next_row = Schedule::row_after(fraction);
            *last = match self.sim.diagnostics() {
                Ok(d) => d,
                Err(e) => return Ok(Some(Ending::Failed(e))),
            };
            self.outputs.row(&self.sim, last)?;
            self.schedule.max_density_error =
                self.schedule.max_density_error.max(last.max_density_error);
        }
        self.on_schedule()?;
        Ok(None)
    }

    /// The run's figures after `wall_s` seconds from step `start_steps`, `last` its last
    /// measurement.
    fn summary(&self, wall_s: f64, start_steps: u64, last: &Diagnostics) -> RunSummary {
        let steps_per_s = (self.sim.steps() - start_steps) as f64 / wall_s.max(1e-9);
        let iterations = &self.schedule.iterations;
        RunSummary {
            steps: self.sim.steps(),
            simulated_time_s: self.sim.time_s(),
            wall_time_s: wall_s,
            steps_per_s,
            particle_steps_per_s: steps_per_s * self.sim.fluid_particles() as f64,
            max_density_error: self.schedule.max_density_error,
            density_error_bound: DENSITY_ERROR_BOUND,
            density_error_exceeded: self.schedule.max_density_error > DENSITY_ERROR_BOUND,
            outside_particles: last.outside,
            solver: self.spec.physics.solver.kind,
            mean_density_iterations: IterationTally::mean(iterations.density_sum, iterations.steps),
            max_density_iterations: iterations.density_max,
            mean_divergence_iterations: IterationTally::mean(
                iterations.divergence_sum,
                iterations.steps,
            ),
            max_divergence_iterations: iterations.divergence_max,
            steps_at_max_iterations: iterations.maxed_steps,
            sensor_peaks: self.schedule.sensor_peaks.clone(),
        }
    }

    /// Keeps each sensor's largest reading, with its time (the first, if two are equal).
    fn record_sensor_peaks(&mut self) {
        let readings = self.sim.sensor_readings_pa();
        let peaks = &mut self.schedule.sensor_peaks;
        if peaks.len() != readings.len() {
            *peaks = crate::sensor::Sensor::reading_names(&self.sim.world().sensors)
                .into_iter()
                .map(|name| crate::io::run_info::SensorPeak {
                    name,
                    ..Default::default()
                })
                .collect();
        }
        for (peak, p) in peaks.iter_mut().zip(readings) {
            if p > peak.pressure_pa {
                peak.pressure_pa = p;
                peak.time_s = self.sim.time_s();
            }
        }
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
            self.schedule.series_rows = self.outputs.series_rows();
            // What its resume would refuse, the run does not save: it fails here, naming the
            // particle, rather than leaving a checkpoint that cannot be continued.
            check_particles(self.sim.particles()?, &self.setup).map_err(|(id, why)| {
                RunError::Diverged {
                    step: self.sim.steps(),
                    id,
                    why,
                }
            })?;
            let header = CheckpointHeader {
                run_id: self.run_id.clone(),
                spec: self.spec.clone(),
                schedule: self.schedule.clone(),
                fluid_particles: self.sim.fluid_particles(),
                spacing_m: self.setup.world.spacing_m,
                particle_mass_kg: self.setup.world.particle_mass_kg,
            };
            self.outputs.checkpoint(&self.sim, header)?;
        }
        Ok(())
    }
}

/// The checkpoint at `path`, refused unless its run description, schedule and particles are
/// what a run writes and its setup (built again from it) has the same particles and lattice;
/// that setup.
fn checked_checkpoint(
    path: &Path,
    backend: &BackendConfig,
) -> Result<(Checkpoint<CheckpointHeader>, Setup), RunError> {
    let saved: Checkpoint<CheckpointHeader> = checkpoint::read(path)?;
    let header = &saved.header;
    let invalid = |source| RunError::InvalidCheckpoint {
        path: path.to_owned(),
        source,
    };
    header.spec.validate().map_err(invalid)?;
    // A peak for each reading: each sensor's load, and its probe's where it has one.
    let readings = header
        .spec
        .geometry
        .sensors
        .iter()
        .map(|s| 1 + usize::from(s.probe_points > 0))
        .sum();
    header.schedule.check(readings).map_err(invalid)?;
    let setup = header.spec.build_for(backend.memory_cost())?;
    let w = &setup.world;
    let mut ids: Vec<u32> = saved.particles.iter().map(|p| p.id).collect();
    ids.sort_unstable();
    if setup.particles.len() != header.fluid_particles
        || saved.particles.len() != header.fluid_particles
        || ids.iter().enumerate().any(|(i, &id)| id as usize != i)
        || w.spacing_m.to_bits() != header.spacing_m.to_bits()
        || w.particle_mass_kg.to_bits() != header.particle_mass_kg.to_bits()
    {
        return Err(RunError::Mismatch {
            path: path.to_owned(),
            particles: header.fluid_particles,
            spacing_m: header.spacing_m,
        });
    }
    check_particles(&saved.particles, &setup).map_err(|(id, why)| RunError::BadParticle {
        path: path.to_owned(),
        id,
        why,
    })?;
    Ok((saved, setup))
}

/// Applies what the resume's command line changes to the run's `spec`: its target and outputs.
/// Refuses a `--gif` or `--trace` that would replace the first part's; the notes to print for
/// those the resume does not continue, once it is sure to run.
fn apply_changes(spec: &mut RunSpec, changes: ResumeChanges) -> Result<Vec<String>, RunError> {
    if let Some(target) = changes.target {
        spec.target = target;
    }
    if changes.out.is_some() {
        spec.outputs.out = changes.out;
    }
    if changes.save_state.is_some() {
        spec.outputs.save_state = changes.save_state;
    }
    let mut notes = Vec::new();
    for (option, earlier, given) in [
        ("--gif", &spec.outputs.gif, &changes.gif),
        ("--trace", &spec.outputs.trace, &changes.trace),
    ] {
        match (earlier, given) {
            // The first part's file would be replaced by the resumed part's alone.
            (Some(earlier), Some(given))
                if !changes.overwrite
                    && given.exists()
                    && crate::io::paths::canonical(earlier) == crate::io::paths::canonical(given) =>
            {
                return Err(RunError::EarlierPart {
                    option,
                    path: given.clone(),
                });
            }
            (Some(earlier), None) => notes.push(format!(
                "sph2d: note: the run's {option} {} covered the process that wrote it and is not continued; pass {option} FILE to resume to record this part",
                earlier.display()
            )),
            _ => {}
        }
    }
    spec.outputs.gif = changes.gif;
    spec.outputs.trace = changes.trace;
    spec.validate()?;
    Ok(notes)
}

#[cfg(test)]
mod test {
    use super::*;

    #[test]
    fn an_unwritable_output_keeps_the_file_systems_error_as_its_source() {
        let e = RunError::Unwritable {
            path: PathBuf::from("/x/y"),
            source: std::io::Error::from_raw_os_error(13),
        };
        let source = std::error::Error::source(&e).expect("the cause is kept");
        let io = source.downcast_ref::<std::io::Error>().unwrap();
        assert_eq!(io.kind(), std::io::ErrorKind::PermissionDenied);
        assert!(e.is_refusal());
        // The message names the path, the cause follows once in the reported chain.
        let cause = io.to_string();
        assert!(!e.to_string().contains(&cause), "{e}");
        let line = crate::report::chain(&e);
        assert_eq!(line, format!("cannot write /x/y: {cause}"));
    }
}
