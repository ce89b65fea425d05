//! The `sph2d` command: parses, checks, reports. The library does the work.

/// `print!` to stdout that ignores a closed stdout (`sph2d bench | head -1`): what was to be
/// read is not there to read, and the command's work and exit status stand.
macro_rules! say {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = write!(std::io::stdout().lock(), $($arg)*);
    }};
}

/// `println!` that ignores a closed stdout, as [`say!`].
macro_rules! sayln {
    ($($arg:tt)*) => {{
        use std::io::Write as _;
        let _ = writeln!(std::io::stdout().lock(), $($arg)*);
    }};
}

mod args;
mod bench;
mod drive;
mod inert;
mod render;
mod run;
mod signals;

pub use args::{
    BackendArgs, BenchArgs, Cli, Command, ConfigArgs, PlotFrontArgs, PlotPeaksArgs,
    PlotPressureArgs, RenderArgs, ResumeArgs, RunArgs,
};

use crate::config::{ConfigError, FromConfig};
use crate::io::ownership;
use crate::io::paths::Claim;
use crate::runner::RunError;
use clap::Parser;
use std::process::ExitCode;

/// How a command failed, which decides the exit status: 2 for bad input (nothing was changed),
/// 1 for a run that failed, 128 + the signal's number for an interrupted one.
#[derive(Debug, thiserror::Error)]
pub enum CliError {
    /// An option's value is out of range.
    #[error("{0}")]
    Invalid(String),
    #[error(transparent)]
    OutOfRange(#[from] crate::config::limits::OutOfRange),
    #[error(transparent)]
    Config(#[from] ConfigError),
    #[error(transparent)]
    Run(Box<RunError>),
    /// A run's error about a value that a config file gave.
    #[error(transparent)]
    RunFromConfig(Box<FromConfig<RunError>>),
    #[error(transparent)]
    Refused(#[from] crate::io::ownership::Refusal),
    #[error(transparent)]
    State(#[from] crate::io::state::StateError),
    #[error(transparent)]
    Checkpoint(#[from] crate::io::checkpoint::CheckpointError),
    #[error(transparent)]
    Plot(#[from] crate::plot::PlotError),
    #[error(transparent)]
    Bench(#[from] crate::bench::BenchError),
    #[error("the run stopped")]
    Step(#[source] crate::sim::StepError),
    #[error(transparent)]
    Stalled(crate::runner::ClockStalled),
    /// SIGINT, SIGTERM or SIGHUP: after writing what the run produced.
    #[error("interrupted by {name}")]
    Interrupted { name: String, number: i32 },
}

impl From<RunError> for CliError {
    fn from(e: RunError) -> Self {
        CliError::Run(Box::new(e))
    }
}

impl From<FromConfig<RunError>> for CliError {
    fn from(e: FromConfig<RunError>) -> Self {
        CliError::RunFromConfig(Box::new(e))
    }
}

impl CliError {
    pub fn exit_status(&self) -> u8 {
        match self {
            CliError::Bench(crate::bench::BenchError::Start { source, .. })
                if source.is_refusal() =>
            {
                2
            }
            CliError::Run(e) if !e.is_refusal() => 1,
            CliError::RunFromConfig(e) if !e.source.is_refusal() => 1,
            CliError::Plot(crate::plot::PlotError::Draw { .. })
            | CliError::Bench(_)
            | CliError::Step(_)
            | CliError::Stalled(_) => 1,
            CliError::Interrupted { number, .. } => (128 + number) as u8,
            _ => 2,
        }
    }
}

pub fn main() -> ExitCode {
    // Under `mpirun`, rank 0 runs the command line and the other ranks serve its domains.
    #[cfg(feature = "mpi")]
    if let Some(job) = actors::mesh::mpi_mesh::join() {
        return crate::domains::mpi::run_rank(job, command_line);
    }
    ExitCode::from(command_line())
}

/// Parses the command line, runs the command, and reports how it went: the exit status.
fn command_line() -> u8 {
    let cli = match Cli::try_parse() {
        Ok(cli) => cli,
        // Returned, not exited: under MPI, rank 0 still has to end the job.
        Err(e) if e.use_stderr() => {
            // Bad input is one line, as every other refusal: clap's first, without its usage
            // and tips.
            let text = e.to_string();
            let message: Vec<&str> = text
                .lines()
                .take_while(|l| !l.trim().is_empty())
                .map(str::trim)
                .collect();
            eprintln!(
                "sph2d: error: {} (--help lists the options)",
                message.join(" ").trim_start_matches("error: ")
            );
            return 2;
        }
        // --help and --version.
        Err(e) => {
            let _ = e.print();
            return 0;
        }
    };
    let result = match cli.command.unwrap_or_default() {
        Command::Run(args) => run::run(&args),
        Command::Resume(args) => run::resume(&args),
        Command::Render(args) => render::render(&args),
        Command::Scenarios => {
            render::scenarios();
            Ok(())
        }
        Command::Config(args) => {
            say!("{}", crate::config::template(args.scenario));
            Ok(())
        }
        Command::PlotFront(args) => plot_front(&args),
        Command::PlotPressure(args) => plot_pressure(&args),
        Command::PlotPeaks(args) => plot_peaks(&args),
        Command::Bench(args) => bench::bench(&args),
    };
    match result {
        Ok(()) => 0,
        Err(e @ CliError::Interrupted { .. }) => {
            eprintln!("sph2d: {e}; the output written so far is kept");
            e.exit_status()
        }
        Err(e) => {
            eprintln!("sph2d: error: {}", crate::report::chain(&e));
            e.exit_status()
        }
    }
}

/// `sph2d plot-front`: the runs' files are inputs, which the SVG may not replace.
fn plot_front(args: &PlotFrontArgs) -> Result<(), CliError> {
    let mut claims: Vec<Claim> = args
        .run_dirs
        .iter()
        .flat_map(|run| {
            [
                Claim::input("a run's run.json", &run.join(crate::runner::RUN_JSON)),
                Claim::input("a run's series.csv", &run.join(crate::runner::SERIES_CSV)),
            ]
        })
        .collect();
    claims.push(Claim::file("-o", &args.output));
    ownership::check_files(&claims)?;
    Ok(crate::plot::plot_front(&args.run_dirs, &args.output)?)
}

/// `sph2d plot-pressure`: the run's sensors.csv and the reference are inputs, which the SVG
/// may not replace. Prints each reading's figures ([`crate::impact`]).
fn plot_pressure(args: &PlotPressureArgs) -> Result<(), CliError> {
    let run = &args.run_dir;
    let mut claims = vec![
        Claim::input(
            "the run's sensors.csv",
            &run.join(crate::runner::SENSORS_CSV),
        ),
        Claim::file("-o", &args.output),
    ];
    if let Some(r) = &args.reference {
        claims.push(Claim::input("--reference", r));
    }
    ownership::check_files(&claims)?;
    let sample_hz = run::option_f64(
        "--sample-hz",
        args.sample_hz,
        crate::config::limits::SAMPLE_HZ,
    )?;
    let reference = args
        .reference
        .as_deref()
        .map(crate::plot::read_reference)
        .transpose()?;
    let f = crate::plot::plot_pressure(run, &args.output, reference.as_ref(), sample_hz)?;
    for line in pressure_table(&f, sample_hz) {
        sayln!("{line}");
    }
    Ok(())
}

/// `sph2d plot-peaks`: the runs' files and the references are inputs, which the SVG may not
/// replace. Prints each run's peaks.
fn plot_peaks(args: &PlotPeaksArgs) -> Result<(), CliError> {
    let mut claims: Vec<Claim> = args
        .run_dirs
        .iter()
        .flat_map(|run| {
            [
                Claim::input("a run's run.json", &run.join(crate::runner::RUN_JSON)),
                Claim::input("a run's sensors.csv", &run.join(crate::runner::SENSORS_CSV)),
            ]
        })
        .collect();
    claims.extend(
        args.reference
            .iter()
            .map(|r| Claim::input("--reference", r)),
    );
    claims.push(Claim::file("-o", &args.output));
    ownership::check_files(&claims)?;
    if !(args.every.is_finite() && args.every > 0.0 && args.every <= 1.0) {
        return Err(CliError::Invalid(format!(
            "--every is {}, where it is an interval in T = t √(g/H), in (0, 1]",
            args.every
        )));
    }
    let references = args
        .reference
        .iter()
        .map(|path| {
            let name = path.file_stem().unwrap_or(path.as_os_str());
            Ok((
                name.to_string_lossy().into_owned(),
                crate::plot::read_reference(path)?,
            ))
        })
        .collect::<Result<Vec<_>, CliError>>()?;
    let runs = crate::plot::run_peaks(&args.run_dirs, 1.0 / args.every)?;
    crate::plot::plot_peaks(&runs, &references, &args.output)?;
    sayln!(
        "first impact's peaks (T = 2–4), p/(ρ0 g H), sampled every {} in T:",
        args.every
    );
    for r in &runs {
        let peaks: Vec<String> = r.peaks.iter().map(|(n, p)| format!("{n} {p:.2}")).collect();
        sayln!(
            "{} ({}, H/dx = {:.0}): {}",
            r.run.display(),
            r.solver,
            r.h_over_dx,
            peaks.join(", ")
        );
    }
    Ok(())
}

/// The lines `plot-pressure` prints: each reading's first impact (T 2–4), and the reference's.
fn pressure_table(f: &crate::plot::PressureFigures, sample_hz: f64) -> Vec<String> {
    let mut lines = vec![format!(
        "first impact (T = 2–4), p/(ρ0 g H), sampled at {sample_hz} Hz: peak at T, rise in T, impulse ∫p dT; noise after it (T = 4–7, RMS)"
    )];
    let figures = |g: &crate::impact::Figures| {
        format!(
            "peak {:.2} at {:.3}, rise {:.3}, impulse {:.3}, noise {:.3}",
            g.peak, g.peak_t_star, g.rise_t_star, g.impulse, g.noise
        )
    };
    for r in &f.readings {
        let mut line = format!("{:<10} ", r.name);
        line += &r
            .sampled
            .as_ref()
            .map_or("no samples in T = 2–4".into(), figures);
        if let (Some((g, rms)), Some(dt)) = (&r.at_reference_rate, f.reference_interval_t_star) {
            line += &format!("; every {dt:.3} in T: peak {:.2}", g.peak);
            if let Some(rms) = rms {
                line += &format!(", RMS from the reference (T = 2–7) {rms:.3}");
            }
        }
        let sensor = r.name.strip_suffix("_probe").unwrap_or(&r.name);
        if let Some((median, low, high)) = crate::plot::lobovsky_band(sensor) {
            line += &format!("; Lobovský {median} ({low}–{high})");
        }
        lines.push(line);
    }
    for (name, g) in &f.reference {
        lines.push(format!("{:<10} {} (the reference)", name, figures(g)));
    }
    lines
}
