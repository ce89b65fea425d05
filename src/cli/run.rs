//! `sph2d run`, `resume`, `render` and `scenarios`: turn options (and a config file) into a
//! [`RunSpec`], drive a [`Runner`] with a progress bar, and report.

use super::{BackendArgs, CliError, RenderArgs, ResumeArgs, RunArgs};
use crate::backend::{BackendConfig, BackendKind, SnapshotMode};
use crate::config::Settings;
use crate::io::run_info::RunSummary;
use crate::render::ColorBy;
use crate::runner::{Ending, OutputSpec, ResumeChanges, RunError, RunSpec, Runner, Target};
use crate::scenario::{Resolution, ScenarioKind};
use indicatif::{ProgressBar, ProgressStyle};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// The main job's resolution.
pub const DEFAULT_PARTICLES: u64 = 10_000;
/// Simulated time between frames and particle files, unless --every says otherwise.
pub const DEFAULT_EVERY_S: f64 = 0.01;

static INTERRUPTED: AtomicBool = AtomicBool::new(false);

impl From<RunError> for CliError {
    fn from(e: RunError) -> Self {
        match e {
            RunError::Usage(m) => CliError::Usage(m),
            RunError::Failed(m) => CliError::Failed(m),
        }
    }
}

fn positive(name: &str, value: f64, unit: &str) -> Result<f64, CliError> {
    if value > 0.0 && value.is_finite() {
        Ok(value)
    } else {
        Err(CliError::Usage(format!(
            "{name} must be a positive number of {unit}, got {value}"
        )))
    }
}

fn target(steps: Option<u64>, until: Option<f64>) -> Result<Option<Target>, CliError> {
    Ok(match (steps, until) {
        (Some(0), _) => return Err(CliError::Usage("--steps must be at least 1".into())),
        (Some(n), _) => Some(Target::Steps(n)),
        (None, Some(t)) => Some(Target::Until(positive("--until", t, "seconds")?)),
        (None, None) => None,
    })
}

fn backend(args: &BackendArgs, file: &Settings) -> Result<BackendConfig, CliError> {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let workers = args.workers.or(file.workers).unwrap_or(cores);
    if !(1..=1024).contains(&workers) {
        return Err(CliError::Usage(format!(
            "--workers must be between 1 and 1024, got {workers}"
        )));
    }
    let batches = args.batches.or(file.batches);
    if let Some(b) = batches.filter(|b| !(1..=crate::backend::MAX_BATCHES).contains(b)) {
        return Err(CliError::Usage(format!(
            "--batches must be between 1 and {}, got {b}",
            crate::backend::MAX_BATCHES
        )));
    }
    Ok(BackendConfig {
        kind: args.backend.or(file.backend).unwrap_or(BackendKind::Actix),
        workers,
        batches,
        snapshot: args.snapshot.or(file.snapshot).unwrap_or(SnapshotMode::Arc),
    })
}

/// The run the options describe: options first, then the config file, then the preset.
fn spec(args: &RunArgs, file: &Settings) -> Result<RunSpec, CliError> {
    let scenario = args
        .scenario
        .or(file.scenario)
        .unwrap_or(ScenarioKind::DamBreak);
    let resolution = match (args.particles, args.spacing) {
        (_, Some(s)) => Resolution::Spacing(positive("--spacing", s, "metres")? as f32),
        (Some(n), None) => Resolution::Particles(n),
        (None, None) => match (file.particles, file.spacing_m) {
            (_, Some(s)) => Resolution::Spacing(s as f32),
            (Some(n), None) => Resolution::Particles(n),
            (None, None) => Resolution::Particles(DEFAULT_PARTICLES),
        },
    };
    let geometry = file
        .geometry(scenario.geometry())
        .map_err(CliError::Usage)?;
    let default_until = geometry.default_until_s;
    let fixed_dt_s = match args.dt {
        Some(dt) => Some(positive("--dt", dt, "seconds")? as f32),
        None => file.dt_s.map(|dt| dt as f32),
    };
    let every_s = match args.every {
        Some(e) => positive("--every", e, "seconds")?,
        None => file
            .output
            .every_s
            .as_ref()
            .map_or(DEFAULT_EVERY_S, |e| *e.get_ref()),
    };
    let checkpoint_every_s = match args.checkpoint_every {
        Some(c) => Some(positive("--checkpoint-every", c, "seconds")?),
        None => file
            .output
            .checkpoint_every_s
            .as_ref()
            .map(|c| *c.get_ref()),
    };
    let o = &file.output;
    Ok(RunSpec {
        scenario,
        physics: file.physics.apply(scenario.physics()),
        geometry,
        resolution,
        target: target(args.steps, args.until)?
            .or(file.steps.map(Target::Steps))
            .or(file.until_s.map(Target::Until))
            .unwrap_or(Target::Until(default_until)),
        fixed_dt_s,
        outputs: OutputSpec {
            out: args.out.clone().or(o.out.clone()),
            save_state: args.save_state.clone().or(o.save_state.clone()),
            frames: args.frames.clone().or(o.frames.clone()),
            color: args.color.or(o.color).unwrap_or(ColorBy::Speed),
            gif: args.gif.clone().or(o.gif.clone()),
            vtk: args.vtk.clone().or(o.vtk.clone()),
            csv_particles: args.csv_particles.clone().or(o.csv_particles.clone()),
            every_s,
            checkpoint_every_s,
        },
    })
}

pub fn run(args: &RunArgs) -> Result<(), CliError> {
    let file = match &args.config {
        Some(path) => crate::config::load(path).map_err(|e| CliError::Usage(e.to_string()))?,
        None => Settings::default(),
    };
    let spec = spec(args, &file)?;
    let backend = backend(&args.backend, &file)?;
    let trace_path = args.trace.clone().or(file.output.trace.clone());
    if let Some(path) = &trace_path {
        crate::io::check_writable(path)
            .map_err(|e| CliError::Usage(format!("cannot write {}: {e}", path.display())))?;
    }
    let from_file = args.particles.is_none() && args.spacing.is_none();
    let runner = Runner::new(spec, backend).map_err(|e| match (e, &file.resolution_at) {
        (RunError::Usage(m), Some((name, line))) if from_file => {
            CliError::Usage(format!("{name}:{line}: scenario resolution: {m}"))
        }
        (e, _) => e.into(),
    })?;
    let trace =
        match &trace_path {
            Some(path) => Some(crate::io::trace::Trace::start(path).map_err(|e| {
                CliError::Failed(format!("cannot trace to {}: {e}", path.display()))
            })?),
            None => None,
        };
    let result = drive(runner, args.quiet);
    if let (Some(trace), Some(path)) = (trace, &trace_path) {
        trace
            .finish()
            .map_err(|e| CliError::Failed(format!("cannot write {}: {e}", path.display())))?;
    }
    result
}

pub fn resume(args: &ResumeArgs) -> Result<(), CliError> {
    let backend = backend(&args.backend, &Settings::default())?;
    let changes = ResumeChanges {
        target: target(args.steps, args.until)?,
        out: args.out.clone(),
        save_state: args.save_state.clone(),
    };
    drive(
        Runner::resume(&args.checkpoint, backend, changes)?,
        args.quiet,
    )
}

/// Runs to the end with a progress bar; reports, and maps the ending to an exit status.
/// The runner (and with it every worker thread) is dropped before this returns.
fn drive(mut runner: Runner, quiet: bool) -> Result<(), CliError> {
    // A second handler cannot be installed in the same process; the first one serves.
    let _ = ctrlc::set_handler(|| INTERRUPTED.store(true, Ordering::SeqCst));
    let bar = progress_bar(quiet);
    let start = Instant::now();
    let first_step = runner.sim.steps();
    let mut last_draw = Instant::now();
    let (ending, summary) = runner.run(&INTERRUPTED, &mut |sim, fraction| {
        if last_draw.elapsed() > Duration::from_millis(100) {
            last_draw = Instant::now();
            bar.set_position((fraction * 1000.0) as u64);
            let rate = (sim.steps() - first_step) as f64 / start.elapsed().as_secs_f64();
            bar.set_message(format!("t = {:.4} s, {rate:.0} steps/s", sim.time_s()));
        }
    })?;
    bar.finish_and_clear();
    match ending {
        Ending::Failed(e) => Err(CliError::Failed(format!("the run stopped at {e}"))),
        Ending::Interrupted => Err(CliError::Interrupted),
        Ending::Finished => {
            if !quiet {
                print_summary(&runner, &summary);
            }
            Ok(())
        }
    }
}

fn progress_bar(quiet: bool) -> ProgressBar {
    if quiet {
        return ProgressBar::hidden();
    }
    let bar = ProgressBar::new(1000);
    if let Ok(style) =
        ProgressStyle::with_template("{spinner} {elapsed_precise} [{wide_bar}] {msg} (ETA {eta})")
    {
        bar.set_style(style.progress_chars("=> "));
    }
    bar
}

fn print_summary(runner: &Runner, s: &RunSummary) {
    let (b, sim) = (&runner.backend, &runner.sim);
    println!(
        "{} on {} ({} workers, {} batches, {:?} snapshot): {} fluid + {} boundary particles",
        runner.spec.scenario.name(),
        b.kind.name(),
        b.workers(),
        b.batches(),
        b.snapshot,
        sim.particles().len(),
        sim.world().boundary.positions_m.len()
    );
    println!(
        "{} steps to t = {:.4} s in {:.2} s wall: {:.1} steps/s, {:.3e} particle-steps/s",
        s.steps, s.simulated_time_s, s.wall_time_s, s.steps_per_s, s.particle_steps_per_s
    );
    println!(
        "largest density error {:.2}%, particles outside the tank: {}",
        100.0 * s.max_density_error,
        s.outside_particles
    );
    let c = sim.counters();
    let per_step = |d: std::time::Duration| d.as_secs_f64() * 1e6 / c.steps.max(1) as f64;
    println!(
        "per step: grid and dt {:.1} µs; density {:.1} µs ({:.1} µs computing on the critical path, {:.1} µs overhead); forces {:.1} µs ({:.1} µs computing, {:.1} µs overhead)",
        per_step(c.grid),
        per_step(c.density.wall),
        per_step(c.density.busy_max),
        per_step(c.density.overhead()),
        per_step(c.forces.wall),
        per_step(c.forces.busy_max),
        per_step(c.forces.overhead()),
    );
}

pub fn render(args: &RenderArgs) -> Result<(), CliError> {
    crate::io::check_writable(&args.output)
        .map_err(|e| CliError::Usage(format!("cannot write {}: {e}", args.output.display())))?;
    let checkpoint = crate::io::checkpoint::read::<crate::runner::CheckpointHeader>(&args.state);
    let (setup, particles, time_s) = match checkpoint {
        Ok(c) => (c.header.spec.build()?, c.particles, c.time_s),
        Err(crate::io::checkpoint::CheckpointError::NotACheckpoint(_)) => {
            let state =
                crate::io::state::read(&args.state).map_err(|e| CliError::Usage(e.to_string()))?;
            let kind = args.scenario.unwrap_or(ScenarioKind::DamBreak);
            let resolution = match (args.particles, args.spacing) {
                (_, Some(s)) => Resolution::Spacing(positive("--spacing", s, "metres")? as f32),
                (n, None) => Resolution::Particles(n.unwrap_or(DEFAULT_PARTICLES)),
            };
            let setup = crate::scenario::build(kind, resolution, kind.physics())
                .map_err(|e| CliError::Usage(e.to_string()))?;
            if setup.particles.len() != state.particles.len() {
                return Err(CliError::Usage(format!(
                    "{} holds {} particles, but {} at this resolution has {}: pass the run's --scenario and --particles or --spacing",
                    args.state.display(),
                    state.particles.len(),
                    kind.name(),
                    setup.particles.len()
                )));
            }
            (setup, state.particles, state.time_s)
        }
        Err(e) => return Err(CliError::Usage(e.to_string())),
    };
    let picture = crate::render::draw(&particles, &setup.world, time_s, args.color);
    crate::render::write_png(&picture, &args.output)
        .map_err(|e| CliError::Failed(format!("cannot write {}: {e}", args.output.display())))
}

pub fn scenarios() {
    for kind in [
        ScenarioKind::DamBreak,
        ScenarioKind::Hydrostatic,
        ScenarioKind::Drop,
    ] {
        let g = kind.geometry();
        let what = match kind {
            ScenarioKind::DamBreak => {
                "a water column L = 0.146 m wide and 2L high collapses in a closed tank 4L × 3L (Martin & Moyce 1952; Koshizuka & Oka 1996)"
            }
            ScenarioKind::Hydrostatic => {
                "water 0.1 m deep at rest in a tank 0.2 m wide: the pressure must be ρ0 g (H − y)"
            }
            ScenarioKind::Drop => "a 0.1 m block of water falls from 0.2 m into a pool 0.1 m deep",
        };
        println!(
            "{:<12} {what}\n{:<12} tank {} m × {} m, {} block(s), runs to t = {} s by default",
            kind.name(),
            "",
            g.tank_m.x,
            g.tank_m.y,
            g.blocks.len(),
            g.default_until_s
        );
    }
}
