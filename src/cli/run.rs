//! `sph2d run`: check every input first, then run with a progress bar, writing as it goes.

use super::{CliError, RunArgs};
use crate::backend::BackendConfig;
use crate::diagnostics::Diagnostics;
use crate::io::run_info::{RunInfo, RunSummary};
use crate::io::series::SeriesWriter;
use crate::scenario::{self, Resolution, Setup};
use crate::sim::Simulation;
use indicatif::{ProgressBar, ProgressStyle};
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// The main job's resolution.
pub const DEFAULT_PARTICLES: u64 = 10_000;
/// Rows a run writes to series.csv, at least.
const SERIES_ROWS: u64 = 400;

static INTERRUPTED: AtomicBool = AtomicBool::new(false);

/// When a run ends.
#[derive(Clone, Copy, Debug)]
enum Target {
    Until(f64),
    Steps(u64),
}

impl Target {
    fn reached(self, sim: &Simulation) -> bool {
        match self {
            Target::Until(t) => sim.time_s() >= t,
            Target::Steps(n) => sim.steps() >= n,
        }
    }

    /// Progress from 0 to 1.
    fn fraction(self, sim: &Simulation) -> f64 {
        match self {
            Target::Until(t) => sim.time_s() / t,
            Target::Steps(n) => sim.steps() as f64 / n as f64,
        }
        .min(1.0)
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

/// Everything `run` needs, checked.
struct Plan {
    setup: Setup,
    backend: BackendConfig,
    target: Target,
    fixed_dt_s: Option<f32>,
}

fn plan(args: &RunArgs) -> Result<Plan, CliError> {
    let resolution = match (args.particles, args.spacing) {
        (_, Some(s)) => Resolution::Spacing(positive("--spacing", s, "metres")? as f32),
        (Some(n), None) => Resolution::Particles(n),
        (None, None) => Resolution::Particles(DEFAULT_PARTICLES),
    };
    let setup = scenario::build(args.scenario, resolution, args.scenario.physics())
        .map_err(|e| CliError::Usage(e.to_string()))?;
    let target = match (args.steps, args.until) {
        (Some(0), _) => return Err(CliError::Usage("--steps must be at least 1".into())),
        (Some(n), _) => Target::Steps(n),
        (None, Some(t)) => Target::Until(positive("--until", t, "seconds")?),
        (None, None) => Target::Until(setup.geometry.default_until_s),
    };
    let fixed_dt_s = args
        .dt
        .map(|dt| positive("--dt", dt, "seconds").map(|dt| dt as f32))
        .transpose()?;
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let workers = args.workers.unwrap_or(cores);
    if !(1..=1024).contains(&workers) {
        return Err(CliError::Usage(format!(
            "--workers must be between 1 and 1024, got {workers}"
        )));
    }
    if args.batches == Some(0) {
        return Err(CliError::Usage("--batches must be at least 1".into()));
    }
    Ok(Plan {
        setup,
        backend: BackendConfig {
            kind: args.backend,
            workers,
            batches: args.batches,
            snapshot: args.snapshot,
        },
        target,
        fixed_dt_s,
    })
}

/// The output files, opened before the run starts.
struct Outputs {
    dir: Option<PathBuf>,
    series: Option<SeriesWriter>,
    info: RunInfo,
}

impl Outputs {
    fn open(args: &RunArgs, plan: &Plan) -> Result<Self, CliError> {
        for path in args.save_state.iter().chain(&args.trace) {
            crate::io::check_writable(path)
                .map_err(|e| CliError::Usage(format!("cannot write {}: {e}", path.display())))?;
        }
        let info = RunInfo::new(&plan.setup, &plan.backend, plan.fixed_dt_s);
        let Some(dir) = args.out.clone() else {
            return Ok(Self {
                dir: None,
                series: None,
                info,
            });
        };
        let unwritable =
            |e: std::io::Error| CliError::Usage(format!("cannot write to {}: {e}", dir.display()));
        std::fs::create_dir_all(&dir).map_err(unwritable)?;
        let series = SeriesWriter::create(&dir.join("series.csv")).map_err(unwritable)?;
        if let Err(e) = info.write(&dir.join("run.json")) {
            let _ = std::fs::remove_file(dir.join("series.csv"));
            return Err(unwritable(e));
        }
        Ok(Self {
            dir: Some(dir),
            series: Some(series),
            info,
        })
    }

    fn row(&mut self, sim: &Simulation) -> Result<Diagnostics, CliError> {
        let d = Diagnostics::measure(sim.particles(), sim.world());
        if let Some(series) = &mut self.series {
            series
                .row(sim.steps(), sim.time_s(), sim.last_dt_s(), &d)
                .map_err(|e| CliError::Failed(format!("cannot write series.csv: {e}")))?;
        }
        Ok(d)
    }

    fn finish(&mut self, summary: RunSummary) -> Result<(), CliError> {
        self.info.summary = Some(summary);
        if let Some(dir) = &self.dir {
            self.info
                .write(&dir.join("run.json"))
                .map_err(|e| CliError::Failed(format!("cannot write run.json: {e}")))?;
        }
        Ok(())
    }
}

pub fn run(args: &RunArgs) -> Result<(), CliError> {
    let plan = plan(args)?;
    let mut outputs = Outputs::open(args, &plan)?;
    let trace =
        match &args.trace {
            Some(path) => Some(crate::io::trace::Trace::start(path).map_err(|e| {
                CliError::Failed(format!("cannot trace to {}: {e}", path.display()))
            })?),
            None => None,
        };
    let mut sim = Simulation::new(&plan.setup, &plan.backend, plan.fixed_dt_s).map_err(|e| {
        CliError::Failed(format!(
            "cannot start the {} backend: {e}",
            plan.backend.kind.name()
        ))
    })?;
    // A second handler cannot be installed in the same process; the first one serves.
    let _ = ctrlc::set_handler(|| INTERRUPTED.store(true, Ordering::SeqCst));

    let bar = progress_bar(args.quiet);
    let start = Instant::now();
    let mut max_density_error = 0.0f32;
    let mut next_row = 0.0f64;
    let row_interval = 1.0 / SERIES_ROWS as f64;
    let mut last_draw = Instant::now();
    let mut last_row = outputs.row(&sim)?;
    let mut interrupted = false;
    let mut failure = None;
    while !plan.target.reached(&sim) {
        if INTERRUPTED.load(Ordering::SeqCst) {
            interrupted = true;
            break;
        }
        if let Err(e) = sim.step() {
            failure = Some(e);
            break;
        }
        let fraction = plan.target.fraction(&sim);
        if fraction >= next_row || plan.target.reached(&sim) {
            next_row = (fraction / row_interval).floor() * row_interval + row_interval;
            last_row = outputs.row(&sim)?;
            max_density_error = max_density_error.max(last_row.max_density_error);
        }
        if last_draw.elapsed() > Duration::from_millis(100) {
            last_draw = Instant::now();
            bar.set_position((fraction * 1000.0) as u64);
            let rate = sim.steps() as f64 / start.elapsed().as_secs_f64();
            bar.set_message(format!("t = {:.4} s, {rate:.0} steps/s", sim.time_s()));
        }
    }
    bar.finish_and_clear();
    let wall = start.elapsed().as_secs_f64();
    let steps_per_s = sim.steps() as f64 / wall.max(1e-9);
    let summary = RunSummary {
        steps: sim.steps(),
        simulated_time_s: sim.time_s(),
        wall_time_s: wall,
        steps_per_s,
        particle_steps_per_s: steps_per_s * sim.particles().len() as f64,
        max_density_error,
        outside_particles: last_row.outside,
        interrupted,
    };
    outputs.finish(summary.clone())?;
    let result = finish_run(args, &plan, &sim, &summary, failure, interrupted);
    drop(sim); // joins the workers, so every span is closed before the trace is written
    if let (Some(trace), Some(path)) = (trace, &args.trace) {
        trace
            .finish()
            .map_err(|e| CliError::Failed(format!("cannot write {}: {e}", path.display())))?;
    }
    result
}

/// Reports how the run ended and writes the final state of one that completed.
fn finish_run(
    args: &RunArgs,
    plan: &Plan,
    sim: &Simulation,
    summary: &RunSummary,
    failure: Option<crate::sim::StepError>,
    interrupted: bool,
) -> Result<(), CliError> {
    if let Some(e) = failure {
        return Err(CliError::Failed(format!("the run stopped at {e}")));
    }
    if interrupted {
        return Err(CliError::Interrupted);
    }
    if let Some(path) = &args.save_state {
        crate::io::state::write(path, sim.steps(), sim.time_s(), &sim.particles_by_id())
            .map_err(|e| CliError::Failed(format!("cannot write {}: {e}", path.display())))?;
    }
    if !args.quiet {
        print_summary(plan, sim, summary);
    }
    Ok(())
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

fn print_summary(plan: &Plan, sim: &Simulation, s: &RunSummary) {
    let b = &plan.backend;
    println!(
        "{} on {} ({} workers, {} batches, {:?} snapshot): {} fluid + {} boundary particles",
        plan.setup.kind.name(),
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
