use crate::backend::{BackendKind, SnapshotMode};
use crate::scenario::ScenarioKind;
use clap::{Args, Parser, Subcommand};
use std::path::PathBuf;

/// A headless 2D fluid simulator (weakly compressible SPH).
///
/// With no command, runs the main job: the dam break at about 10,000 fluid particles to
/// t = 1 s on the actix actor backend, with a progress bar and a summary.
#[derive(Debug, Parser)]
#[command(name = "sph2d", version, about, long_about)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Option<Command>,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Run a scenario and report on it.
    Run(RunArgs),
    /// Plot a dam-break run's front position against the experiments, as SVG.
    PlotFront(PlotFrontArgs),
    /// Measure steps/s of backends, particle counts, workers, batches and snapshot modes.
    Bench(BenchArgs),
}

impl Default for Command {
    fn default() -> Self {
        Command::Run(RunArgs::default())
    }
}

#[derive(Debug, Args, Clone)]
pub struct RunArgs {
    /// The scenario preset.
    #[arg(long, value_enum, default_value_t = ScenarioKind::DamBreak)]
    pub scenario: ScenarioKind,

    /// Approximate number of fluid particles [default: 10000].
    #[arg(long, conflicts_with = "spacing")]
    pub particles: Option<u64>,

    /// Particle spacing in metres, instead of --particles (adjusted to divide the
    /// scenario's base length, the dam's column width L = 0.146 m).
    #[arg(long, value_name = "METRES")]
    pub spacing: Option<f64>,

    /// Simulated time to run, in seconds [default: the scenario's, 1 s].
    #[arg(long, value_name = "SECONDS", conflicts_with = "steps")]
    pub until: Option<f64>,

    /// Number of time steps to run, instead of --until.
    #[arg(long)]
    pub steps: Option<u64>,

    /// A fixed time step in seconds, instead of the adaptive CFL/force/viscous step.
    #[arg(long, value_name = "SECONDS")]
    pub dt: Option<f64>,

    /// Who computes the batches.
    #[arg(long, value_enum, default_value_t = BackendKind::Actix)]
    pub backend: BackendKind,

    /// Worker threads (actors) for the parallel backends [default: the cores].
    #[arg(long)]
    pub workers: Option<usize>,

    /// Batches per phase for the parallel backends [default: one per worker].
    #[arg(long)]
    pub batches: Option<usize>,

    /// How actor workers get the snapshot: shared by `Arc`, or a deep copy each
    /// (the seed report's Pony approach, for measuring its cost).
    #[arg(long, value_enum, default_value_t = SnapshotMode::Arc)]
    pub snapshot: SnapshotMode,

    /// Write run.json and series.csv into this folder (created if missing).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,

    /// Write the final state of every particle, bit for bit, to this file.
    #[arg(long, value_name = "FILE")]
    pub save_state: Option<PathBuf>,

    /// Write a Chrome trace-event file (Perfetto, chrome://tracing): a track per actor, a
    /// span per phase per step, an arrow per message. Meant for short runs.
    #[arg(long, value_name = "FILE.json")]
    pub trace: Option<PathBuf>,

    /// No progress bar and no summary.
    #[arg(long, short)]
    pub quiet: bool,
}

impl Default for RunArgs {
    fn default() -> Self {
        Self {
            scenario: ScenarioKind::DamBreak,
            particles: None,
            spacing: None,
            until: None,
            steps: None,
            dt: None,
            backend: BackendKind::Actix,
            workers: None,
            batches: None,
            snapshot: SnapshotMode::Arc,
            out: None,
            save_state: None,
            trace: None,
            quiet: false,
        }
    }
}

#[derive(Debug, Args, Clone)]
pub struct PlotFrontArgs {
    /// A folder written by `sph2d run --scenario dam-break --out DIR`.
    pub run_dir: PathBuf,

    /// The SVG file to write.
    #[arg(long, short, value_name = "FILE.svg")]
    pub output: PathBuf,
}

/// `sph2d bench`: every combination of the lists, on the dam break, repeated in interleaved order.
#[derive(Debug, Args, Clone)]
pub struct BenchArgs {
    /// Backends to measure (comma-separated).
    #[arg(
        long,
        value_enum,
        value_delimiter = ',',
        default_value = "seq,rayon,actix,channels"
    )]
    pub backends: Vec<BackendKind>,

    /// Fluid particle counts (comma-separated).
    #[arg(long, value_delimiter = ',', default_value = "400,10000")]
    pub particles: Vec<u64>,

    /// Worker counts for the parallel backends (comma-separated).
    #[arg(long, value_delimiter = ',', default_value = "1,2")]
    pub workers: Vec<usize>,

    /// Batch counts per phase (comma-separated) [default: one per worker].
    #[arg(long, value_delimiter = ',')]
    pub batches: Vec<usize>,

    /// Snapshot modes for the actor backends (comma-separated).
    #[arg(long, value_enum, value_delimiter = ',', default_value = "arc")]
    pub snapshot: Vec<SnapshotMode>,

    /// Timed steps per measurement [default: as many as --seconds takes].
    #[arg(long)]
    pub steps: Option<u64>,

    /// Time each measurement for about this long, when --steps is not given.
    #[arg(long, default_value_t = 0.5, value_name = "SECONDS")]
    pub seconds: f64,

    /// Untimed steps before each measurement.
    #[arg(long, default_value_t = 10)]
    pub warmup: u64,

    /// Measurements per configuration, taken in interleaved order.
    #[arg(long, default_value_t = 3)]
    pub repeat: usize,

    /// Write one row per configuration to this CSV file.
    #[arg(long, value_name = "FILE.csv")]
    pub csv: Option<PathBuf>,

    /// Plot steps/s against particles and speed-up against workers to this SVG file.
    #[arg(long, value_name = "FILE.svg")]
    pub plot: Option<PathBuf>,

    /// No progress bar and no tables.
    #[arg(long, short)]
    pub quiet: bool,
}
