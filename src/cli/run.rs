//! `sph2d run` and `resume`: turn options (and a config file) into a
//! [`RunSpec`], drive a [`Runner`] with a progress bar, and report.

use super::drive::drive;
use super::inert::{self, Use};
use super::{BackendArgs, CliError, ResumeArgs, RunArgs};
use crate::backend::{BackendConfig, BackendKind, SnapshotMode};
use crate::config::limits::{self, Limit};
use crate::config::{FromConfig, Located, Settings};
use crate::io::paths;
use crate::render::ColorBy;
use crate::runner::{OutputSpec, ResumeChanges, RunError, RunSpec, Runner, Target};
use crate::scenario::{Resolution, ScenarioKind, SetupError};
use std::path::{Path, PathBuf};
use std::time::Duration;

/// The main job's resolution.
pub const DEFAULT_PARTICLES: u64 = 10_000;
/// Simulated time between frames and particle files, unless --every says otherwise.
pub const DEFAULT_EVERY_S: f64 = 0.01;

/// An option's value against the config key's range, as the type the solver uses.
pub(super) fn option_f32(option: &'static str, value: f64, limit: Limit) -> Result<f32, CliError> {
    Ok(limit.for_option(option).check_f32(value)?)
}

pub(super) fn option_f64(option: &'static str, value: f64, limit: Limit) -> Result<f64, CliError> {
    Ok(limit.for_option(option).check(value)?)
}

fn target(steps: Option<u64>, until: Option<f64>) -> Result<Option<Target>, CliError> {
    Ok(match (steps, until) {
        (Some(0), _) => return Err(CliError::Invalid("--steps must be at least 1".into())),
        (Some(n), _) => Some(Target::Steps(n)),
        (None, Some(t)) => Some(Target::Until(option_f64("--until", t, limits::UNTIL)?)),
        (None, None) => None,
    })
}

/// How long the domains' coordinator waits for a silent domain, when told.
fn stall_after(args: &BackendArgs, file: &Settings) -> Result<Option<Duration>, CliError> {
    let seconds = match args.stall_after {
        Some(s) => Some(option_f64("--stall-after", s, limits::STALL_AFTER)?),
        None => file.stall_after_s,
    };
    Ok(seconds.map(Duration::from_secs_f64))
}

/// Gives the domains' coordinator its deadline, if one was set and the backend has domains.
fn set_stall(runner: &mut Runner, stall: Option<Duration>) {
    if let (Some(floor), Some(domains)) = (stall, runner.sim.domains_mut()) {
        domains.deadline.floor = floor;
    }
}

fn backend(args: &BackendArgs, file: &Settings) -> Result<BackendConfig, CliError> {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let workers = args.workers.or(file.workers).unwrap_or(cores);
    if !(1..=1024).contains(&workers) {
        return Err(CliError::Invalid(format!(
            "--workers must be between 1 and 1024, got {workers}"
        )));
    }
    let batches = args.batches.or(file.batches);
    if let Some(b) = batches.filter(|b| !(1..=crate::backend::MAX_BATCHES).contains(b)) {
        return Err(CliError::Invalid(format!(
            "--batches must be between 1 and {}, got {b}",
            crate::backend::MAX_BATCHES
        )));
    }
    let domains = args.domains.or(file.domains);
    if domains == Some(0) {
        return Err(CliError::Invalid("--domains must be at least 1".into()));
    }
    let kind = args
        .backend
        .or(file.backend)
        .unwrap_or(BackendKind::DEFAULT);
    let snapshot = args.snapshot.or(file.snapshot).unwrap_or(SnapshotMode::Arc);
    refuse_inert(args, file, kind)?;
    let ranks = crate::backend::mpi_ranks();
    if let Some(d) = domains.filter(|&d| kind == BackendKind::Mpi && d != ranks) {
        return Err(CliError::Invalid(format!(
            "--backend mpi runs one domain per MPI rank, and this job has {ranks}, not the {d} --domains asks for: start {d} ranks with `mpirun -np {d}` instead"
        )));
    }
    Ok(BackendConfig {
        kind,
        workers,
        batches,
        snapshot,
        domains,
    })
}

/// Refuses an option that would change nothing for `kind`, and notes the same from a config
/// file (a file may serve several backends).
fn refuse_inert(args: &BackendArgs, file: &Settings, kind: BackendKind) -> Result<(), CliError> {
    // An option that would change nothing for the chosen backend is refused, not ignored.
    const BATCH_BACKENDS: &str = "the batch backends (seq, rayon, actix, actix-sync, channels)";
    const DOMAIN_CUT: &str = "the domains own their particles; use --domains to cut their work";
    inert::refuse(
        &[
            Use::new(
                "--batches",
                args.batches.is_some(),
                !kind.is_domains(),
                BATCH_BACKENDS,
            )
            .instead(DOMAIN_CUT),
            Use::new(
                "--snapshot copy",
                args.snapshot == Some(SnapshotMode::Copy),
                !kind.is_domains(),
                BATCH_BACKENDS,
            )
            .instead(DOMAIN_CUT),
            Use::new(
                "--domains",
                args.domains.is_some(),
                kind.is_domains(),
                DOMAIN_BACKENDS,
            )
            .instead(if kind == BackendKind::Seq {
                "leave it out"
            } else {
                "use --batches to cut its phases"
            }),
            // seq is one worker: saying so is no contradiction.
            Use::new(
                "--workers",
                args.workers.is_some(),
                kind != BackendKind::Seq || args.workers == Some(1),
                "the parallel backends (seq is one thread)",
            ),
            Use::new(
                "--stall-after",
                args.stall_after.is_some(),
                kind.is_domains(),
                "the domain backends (channels-domains, actix-domains, mpi), whose coordinator waits on its domains",
            ),
        ],
        kind.name(),
    )?;
    // The same from a config file is said, not refused.
    let inert_in_file = if kind.is_domains() {
        (args.batches.is_none() && file.batches.is_some())
            .then_some("backend.batches")
            .or(
                (args.snapshot.is_none() && file.snapshot == Some(SnapshotMode::Copy))
                    .then_some("backend.snapshot = \"copy\""),
            )
    } else {
        (args.domains.is_none() && file.domains.is_some()).then_some("backend.domains")
    };
    if let Some(key) = inert_in_file {
        eprintln!(
            "sph2d: note: {}: {key} does nothing on {}, and is not used",
            file.file,
            kind.name()
        );
    }
    Ok(())
}

/// A path as the run stores it: absolute, so that a resume started from another folder writes
/// where the run wrote.
fn absolute(path: &Path) -> PathBuf {
    std::path::absolute(path).unwrap_or_else(|_| path.to_owned())
}

/// An output path: the option's, else the config file's (remembered with its line, so that an
/// error about it names the file and the line).
fn output(
    option: &Option<PathBuf>,
    file: &Option<Located<PathBuf>>,
    from_file: &mut Vec<Located<PathBuf>>,
) -> Option<PathBuf> {
    match (option, file) {
        (Some(path), _) => Some(absolute(path)),
        (None, Some(located)) => {
            let path = absolute(&located.value);
            from_file.push(Located {
                value: path.clone(),
                ..located.clone()
            });
            Some(path)
        }
        (None, None) => None,
    }
}

/// The run the options describe: options first, then the config file, then the preset; with
/// the output paths that came from the file.
fn spec(args: &RunArgs, file: &Settings) -> Result<(RunSpec, Vec<Located<PathBuf>>), CliError> {
    let scenario = args
        .scenario
        .or(file.scenario)
        .unwrap_or(ScenarioKind::DamBreak);
    let resolution = resolution(args, file)?;
    let geometry = geometry(args, file, scenario)?;
    let default_until = geometry.default_until_s;
    let fixed_dt_s = match args.dt {
        Some(dt) => Some(option_f32("--dt", dt, limits::DT)?),
        None => file.dt_s.map(|dt| dt as f32),
    };
    let (outputs, from_file) = outputs(args, file)?;
    let physics = physics(args, file, scenario)?;
    let spec = RunSpec {
        scenario,
        physics,
        geometry,
        resolution,
        target: target(args.steps, args.until)?
            .or(file.steps.map(Target::Steps))
            .or(file.until_s.map(Target::Until))
            .unwrap_or(Target::Until(default_until)),
        fixed_dt_s,
        outputs,
    };
    Ok((spec, from_file))
}

/// The resolution: `--spacing` or `--particles`, else the file's, else the default count.
fn resolution(args: &RunArgs, file: &Settings) -> Result<Resolution, CliError> {
    Ok(match (args.particles, args.spacing) {
        (_, Some(s)) => Resolution::Spacing(option_f32("--spacing", s, limits::SPACING)?),
        (Some(n), None) => Resolution::Particles(n),
        (None, None) => match (file.particles, file.spacing_m) {
            (_, Some(s)) => Resolution::Spacing(s as f32),
            (Some(n), None) => Resolution::Particles(n),
            (None, None) => Resolution::Particles(DEFAULT_PARTICLES),
        },
    })
}

/// The scenario's tank and water (lobovsky's scaled by `--water-height`), with the file's
/// `[geometry]` over it.
fn geometry(
    args: &RunArgs,
    file: &Settings,
    scenario: ScenarioKind,
) -> Result<crate::scenario::Geometry, CliError> {
    let preset = match (args.water_height, scenario) {
        (None, _) => scenario.geometry(),
        (Some(h), ScenarioKind::Lobovsky) => crate::scenario::lobovsky::geometry(option_f32(
            "--water-height",
            h,
            limits::WATER_HEIGHT,
        )?),
        (Some(_), other) => {
            return Err(CliError::Invalid(format!(
                "--water-height scales the lobovsky tank; the {} scenario's water is set by a config's [geometry] blocks",
                other.name()
            )));
        }
    };
    Ok(file.geometry(preset)?)
}

/// The outputs, options over the file's, with the paths that came from the file.
fn outputs(
    args: &RunArgs,
    file: &Settings,
) -> Result<(OutputSpec, Vec<Located<PathBuf>>), CliError> {
    let every_s = match args.every {
        Some(e) => option_f64("--every", e, limits::EVERY)?,
        None => file.every_s.unwrap_or(DEFAULT_EVERY_S),
    };
    let checkpoint_every_s = match args.checkpoint_every {
        Some(c) => Some(option_f64(
            "--checkpoint-every",
            c,
            limits::CHECKPOINT_EVERY,
        )?),
        None => file.checkpoint_every_s,
    };
    let sample_hz = match args.sample_hz {
        Some(hz) => Some(option_f64("--sample-hz", hz, limits::SAMPLE_HZ)?),
        None => file.sample_hz,
    };
    let o = &file.output;
    let mut from_file = Vec::new();
    let outputs = OutputSpec {
        out: output(&args.out, &o.out, &mut from_file),
        save_state: output(&args.save_state, &o.save_state, &mut from_file),
        frames: output(&args.frames, &o.frames, &mut from_file),
        color: args.color.or(file.color).unwrap_or(ColorBy::Speed),
        gif: output(&args.gif, &o.gif, &mut from_file),
        trace: output(&args.trace, &o.trace, &mut from_file),
        vtk: output(&args.vtk, &o.vtk, &mut from_file),
        csv_particles: output(&args.csv_particles, &o.csv_particles, &mut from_file),
        every_s,
        checkpoint_every_s,
        sample_hz,
    };
    Ok((outputs, from_file))
}

/// The physics: the options over the file's, over the scenario's preset.
fn physics(
    args: &RunArgs,
    file: &Settings,
    scenario: ScenarioKind,
) -> Result<crate::scenario::Physics, CliError> {
    let solver = crate::config::SolverOverrides {
        kind: args.solver.solver,
        density_tolerance: args
            .solver
            .density_tolerance
            .map(|t| option_f32("--density-tolerance", t, limits::DENSITY_TOLERANCE))
            .transpose()?,
        density_max_error: args
            .solver
            .density_max_error
            .map(|m| {
                m.check_f32(limits::DENSITY_MAX_ERROR.for_option("--density-max-error"))
                    .map_err(CliError::from)
            })
            .transpose()?,
        divergence_tolerance: args
            .solver
            .divergence_tolerance
            .map(|t| option_f32("--divergence-tolerance", t, limits::DIVERGENCE_TOLERANCE))
            .transpose()?,
        cfl_factor: None,
        density_warm_start: args
            .solver
            .density_warm_start
            .map(|w| option_f32("--density-warm-start", w, limits::DENSITY_WARM_START))
            .transpose()?,
        step_control: args.solver.step_control,
    };
    let mut physics = file.physics;
    physics.solver = physics.solver.or(solver);
    physics.density_diffusion = args.density_diffusion.or(physics.density_diffusion);
    physics.kernel = args.kernel.or(physics.kernel);
    physics.viscosity = args.viscosity.or(physics.viscosity);
    physics.wall_pressure = args.wall_pressure.or(physics.wall_pressure);
    physics.wall_contact = args.wall_contact.or(physics.wall_contact);
    // A preset's diffusion and wall pass are WCSPH's: asked for by name with DFSPH, they are
    // refused (`RunSpec::validate`).
    let physics = physics.for_scenario(scenario);
    Ok(physics)
}

/// A run's refusal about a value from the config file, located there.
fn located(
    e: RunError,
    file: &Settings,
    args: &RunArgs,
    from_file: &[Located<PathBuf>],
) -> CliError {
    let at = |key: &'static str, line: usize, source: RunError| {
        FromConfig {
            file: file.file.clone(),
            line,
            key,
            source,
        }
        .into()
    };
    let resolution_from_file = args.particles.is_none() && args.spacing.is_none();
    // A setup too large for memory: blame the tank when its grid cells cost more than the
    // particles, else the resolution.
    if let RunError::Setup(setup) = &e {
        let cells_dominate = matches!(
            setup,
            SetupError::TooLarge {
                grid_costs_more: true,
                ..
            } | SetupError::TooManyCells { .. }
                | SetupError::SparseGrid { .. }
        );
        let line = match (cells_dominate, file.geometry_line, file.resolution_line) {
            (true, Some(geometry), _) => Some(geometry),
            (_, _, Some(resolution)) if resolution_from_file => Some(resolution),
            _ => None,
        };
        if let Some((key, line)) = line {
            return at(key, line, e);
        }
    }
    // The output whose path is the longest prefix of the failing path, or lies under it (a
    // folder above the output could not be made: `out = "/dev/null/o"`).
    let failing = e.path().map(paths::canonical);
    let origin = failing.and_then(|failing| {
        from_file
            .iter()
            .filter(|l| {
                let output = paths::canonical(&l.value);
                failing.starts_with(&output) || output.starts_with(&failing)
            })
            .max_by_key(|l| l.value.as_os_str().len())
    });
    match origin {
        Some(l) => at(l.key, l.line, e),
        None => e.into(),
    }
}

/// The backend's options name the backends they apply to; these, the solver and the outputs.
const DOMAIN_BACKENDS: &str = "the domain backends (channels-domains, actix-domains, mpi)";

/// Refuses the run's options that its solver or outputs would not use ([`inert`]); the same
/// from a config file is said, not refused (as the backend's: [`refuse_inert`]).
fn refuse_inert_run_options(
    args: &RunArgs,
    spec: &RunSpec,
    file: &Settings,
) -> Result<(), CliError> {
    const DFSPH: &str = "DFSPH's solves (--solver dfsph)";
    let dfsph = spec.physics.solver.kind == crate::solver::SolverKind::Dfsph;
    let o = &spec.outputs;
    let pictures = o.frames.is_some() || o.gif.is_some();
    let files = pictures || o.vtk.is_some() || o.csv_particles.is_some();
    let s = &args.solver;
    inert::refuse(
        &[
            Use::new(
                "--density-tolerance",
                s.density_tolerance.is_some(),
                dfsph,
                DFSPH,
            ),
            Use::new(
                "--density-max-error",
                s.density_max_error.is_some(),
                dfsph,
                DFSPH,
            ),
            Use::new(
                "--divergence-tolerance",
                s.divergence_tolerance.is_some(),
                dfsph,
                DFSPH,
            ),
            Use::new(
                "--density-warm-start",
                s.density_warm_start.is_some(),
                dfsph,
                DFSPH,
            ),
            Use::new("--step-control", s.step_control.is_some(), dfsph, DFSPH),
        ],
        spec.physics.solver.kind.name(),
    )?;
    let f = &file.physics.solver;
    let dfsph_keys = [
        ("solver.density_tolerance", f.density_tolerance.is_some()),
        ("solver.density_max_error", f.density_max_error.is_some()),
        (
            "solver.divergence_tolerance",
            f.divergence_tolerance.is_some(),
        ),
        ("solver.cfl_factor", f.cfl_factor.is_some()),
        ("solver.density_warm_start", f.density_warm_start.is_some()),
        ("solver.step_control", f.step_control.is_some()),
    ];
    for (key, _) in dfsph_keys.iter().filter(|(_, given)| !dfsph && *given) {
        eprintln!(
            "sph2d: note: {}: {key} does nothing under {}, and is not used",
            file.file,
            spec.physics.solver.kind.name()
        );
    }
    inert::refuse(
        &[
            Use::new(
                "--every",
                args.every.is_some(),
                files,
                "the frames, the GIF, the VTK and CSV particle files (--frames, --gif, --vtk, --csv-particles)",
            ),
            Use::new(
                "--color",
                args.color.is_some(),
                pictures,
                "the frames and the GIF (--frames, --gif)",
            ),
            Use::new(
                "--sample-hz",
                args.sample_hz.is_some(),
                o.out.is_some() && !spec.geometry.sensors.is_empty(),
                "OUT/sensors_sampled.csv, which a run with sensors and --out writes",
            ),
        ],
        "a run that writes none of them",
    )
}

pub fn run(args: &RunArgs) -> Result<(), CliError> {
    let file = match &args.config {
        Some(path) => crate::config::load(path)?,
        None => Settings::default(),
    };
    let (spec, from_file) = spec(args, &file)?;
    let backend = backend(&args.backend, &file)?;
    refuse_inert_run_options(args, &spec, &file)?;
    let inputs: Vec<(&'static str, PathBuf)> = args
        .config
        .iter()
        .map(|c| ("--config", c.clone()))
        .collect();
    let trace_path = spec.outputs.trace.clone();
    let stall = stall_after(&args.backend, &file)?;
    let mut runner = Runner::new(spec, backend, &inputs, args.overwrite)
        .map_err(|e| located(e, &file, args, &from_file))?;
    set_stall(&mut runner, stall);
    traced(trace_path, || drive(runner, args.quiet))
}

pub fn resume(args: &ResumeArgs) -> Result<(), CliError> {
    let backend = backend(&args.backend, &Settings::default())?;
    let changes = ResumeChanges {
        target: target(args.steps, args.until)?,
        out: args.out.as_deref().map(absolute),
        save_state: args.save_state.as_deref().map(absolute),
        gif: args.gif.as_deref().map(absolute),
        trace: args.trace.as_deref().map(absolute),
        overwrite: args.overwrite,
    };
    let stall = stall_after(&args.backend, &Settings::default())?;
    let mut runner = Runner::resume(&args.checkpoint, backend, changes)?;
    set_stall(&mut runner, stall);
    let trace_path = runner.spec.outputs.trace.clone();
    traced(trace_path, || drive(runner, args.quiet))
}

/// Runs `drive` with a trace recorded into `path`, if one. A trace that cannot be written
/// fails a run that had not failed, in run.json too.
fn traced(
    path: Option<PathBuf>,
    drive: impl FnOnce() -> (Result<(), CliError>, crate::runner::Finished),
) -> Result<(), CliError> {
    let written = |path: &PathBuf| {
        let path = path.clone();
        move |source| RunError::Write { path, source }
    };
    let trace = match &path {
        Some(path) => Some(crate::io::trace::Trace::start(path).map_err(written(path))?),
        None => None,
    };
    let (result, mut finished) = drive();
    if let (Some(trace), Some(path)) = (trace, &path)
        && let Err(e) = trace.finish().map_err(written(path))
    {
        result?;
        finished.record_failure(crate::report::chain(&e))?;
        return Err(e.into());
    }
    result
}
