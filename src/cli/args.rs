use crate::backend::{BackendKind, SnapshotMode};
use crate::scenario::ScenarioKind;
use clap::{Args, Parser, Subcommand};
use std::path::PathBuf;

/// A headless 2D fluid simulator (SPH: weakly compressible, or divergence-free with `--solver dfsph`).
///
/// With no command, runs the main job: the dam break at about 10,000 fluid particles to
/// t = 1 s on the domain actors (channels-domains), with a progress bar and a summary.
#[derive(Debug, Parser)]
#[command(name = "sph2d", version, about, long_about)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Option<Command>,
}

/// A negative number is an option's value (refused by its range, named), not another option.
#[derive(Debug, Subcommand)]
pub enum Command {
    /// Run a scenario and report on it.
    #[command(allow_negative_numbers = true)]
    Run(RunArgs),
    /// Continue a run from a checkpoint, bit for bit, with the same outputs.
    #[command(allow_negative_numbers = true)]
    Resume(ResumeArgs),
    /// Draw one saved state or checkpoint as PNG.
    #[command(allow_negative_numbers = true)]
    Render(RenderArgs),
    /// List the scenario presets.
    Scenarios,
    /// Print a complete, commented config file for a scenario (for `run --config`).
    Config(ConfigArgs),
    /// Plot a dam-break run's front position against the experiments, as SVG.
    PlotFront(PlotFrontArgs),
    /// Plot a run's wall pressure sensors (its sensors.csv) against Lobovský's, as SVG.
    PlotPressure(PlotPressureArgs),
    /// Plot several runs' first-impact peaks against their resolution H/dx, as SVG.
    #[command(allow_negative_numbers = true)]
    PlotPeaks(PlotPeaksArgs),
    /// Measure steps/s of backends, particle counts, workers, batches and snapshot modes.
    #[command(allow_negative_numbers = true)]
    Bench(BenchArgs),
}

impl Default for Command {
    fn default() -> Self {
        Command::Run(RunArgs::default())
    }
}

#[derive(Debug, Args, Clone, Default)]
pub struct SolverArgs {
    /// The pressure solver: wcsph (weakly compressible, dt from the sound speed) or dfsph
    /// (divergence-free, two implicit solves a step, dt from the spacing) [default: wcsph].
    #[arg(long, value_enum)]
    pub solver: Option<crate::solver::SolverKind>,

    /// DFSPH: the density solve iterates until the mean predicted compression, as a fraction of
    /// the rest density, is at most this [default: 0.0005].
    #[arg(long, value_name = "FRACTION")]
    pub density_tolerance: Option<f64>,

    /// DFSPH: the density solve also iterates until the largest predicted compression is at most
    /// this, or off (the mean alone: the runs before this option, and the seed's) [default:
    /// 0.005].
    #[arg(long, value_name = "FRACTION|off")]
    pub density_max_error: Option<crate::config::OrOff>,

    /// DFSPH: the divergence solve iterates until dt·mean(max(Dρ/Dt, 0))/ρ0 is at most this
    /// [default: 0.001].
    #[arg(long, value_name = "FRACTION")]
    pub divergence_tolerance: Option<f64>,

    /// DFSPH: the share of the last step's pressure the density solve starts from, in [0, 1]:
    /// all of it halves the iterations, half (SPlisHSPlasH's) keeps the pressure at a wall
    /// quieter [default: 1; lobovsky: 0.5].
    #[arg(long, value_name = "FRACTION")]
    pub density_warm_start: Option<f64>,

    /// DFSPH: what bounds the step beside the CFL condition: iterations (SPlisHSPlasH's "CFL -
    /// iterations": the last step × 0.9 after a density solve of over 10 iterations, × 1.1 after
    /// one under 5, from √(tolerance·spacing/g)) or cfl (the CFL condition alone, at most 5 ms:
    /// the runs before this option, and the seed's) [default: iterations].
    #[arg(long, value_enum)]
    pub step_control: Option<crate::solver::timestep::StepControl>,
}

#[derive(Debug, Args, Clone, Default)]
pub struct RunArgs {
    /// WCSPH's density: none (summation), molteni (the continuity equation with Molteni &
    /// Colagrossi's diffusion, δ = physics.diffusion_delta, 0.1), fourtakas (the same less the
    /// hydrostatic part) or antuono (less the part along the renormalised density gradient, one
    /// more neighbour pass a step) [default: none].
    #[arg(long, value_enum)]
    pub density_diffusion: Option<crate::scenario::DensityDiffusion>,

    /// The smoothing kernel every operator uses: muller (Müller et al. 2003's three, poly6 for
    /// density, spiky for forces, the viscosity kernel's Laplacian: the seed's), wendland-c2 or
    /// cubic-spline (one kernel for W, ∇W and the viscous Laplacian, as DualSPHysics and
    /// TrixiParticles.jl write them); each brings its own support (`sph2d config` lists
    /// them) unless physics.support_factor is given [default: wendland-c2].
    #[arg(long, value_enum)]
    pub kernel: Option<crate::kernel::KernelKind>,

    /// The fluid's viscosity: laplacian (ν = α h c0/8 on every pair and against the walls:
    /// the seed's) or artificial (Monaghan's Π on approaching fluid pairs, as the δ-SPH codes;
    /// water's ν against no-slip walls, none against free-slip ones; α 0.01 unless
    /// physics.viscosity_alpha is given) [default: artificial].
    #[arg(long, value_enum)]
    pub viscosity: Option<crate::solver::viscosity::ViscosityModel>,

    /// How the walls' pressure is found: per-pair (each fluid–wall pair mirrors the fluid
    /// particle's pressure with the hydrostatic term: the seed's) or adami (a pass over the wall
    /// particles gives each one pressure from its fluid neighbours and, for no slip, a velocity:
    /// Adami, Hu & Adams 2012 eq. (27); WCSPH) [default: adami; DFSPH keeps its own walls].
    #[arg(long, value_enum)]
    pub wall_pressure: Option<crate::solver::wall_pass::WallPressure>,

    /// Where the wall contact guard puts a particle whose step would take it past a wall: hold
    /// (where it was across that wall before the step) or surface (on the wall's surface: the
    /// seed's) [default: hold].
    #[arg(long, value_enum)]
    pub wall_contact: Option<crate::boundary::WallContact>,

    /// A TOML file describing the run (`sph2d config` prints one); options override it.
    #[arg(long, value_name = "FILE.toml")]
    pub config: Option<PathBuf>,

    /// The scenario preset [default: dam-break].
    #[arg(long, value_enum)]
    pub scenario: Option<ScenarioKind>,

    /// Approximate number of fluid particles [default: 10000].
    #[arg(long, conflicts_with = "spacing", value_parser = at_least_one)]
    pub particles: Option<u64>,

    /// Particle spacing in metres, instead of --particles (adjusted to divide the
    /// scenario's base length, the dam's column width L = 0.146 m).
    #[arg(long, value_name = "METRES")]
    pub spacing: Option<f64>,

    /// lobovsky: the water depth H in metres, every length of the tank and its sensors scaled
    /// by H / 0.3 m (0.6 is Buchner's tank) [default: 0.3].
    #[arg(long, value_name = "METRES")]
    pub water_height: Option<f64>,

    /// Simulated time to run, in seconds [default: the scenario's, 1 s].
    #[arg(long, value_name = "SECONDS", conflicts_with = "steps")]
    pub until: Option<f64>,

    /// Number of time steps to run, instead of --until.
    #[arg(long, value_parser = steps_parser())]
    pub steps: Option<u64>,

    /// A fixed time step in seconds, instead of the adaptive CFL/force/viscous step.
    #[arg(long, value_name = "SECONDS")]
    pub dt: Option<f64>,

    #[command(flatten)]
    pub solver: SolverArgs,

    #[command(flatten)]
    pub backend: BackendArgs,

    /// Write run.json, series.csv (and checkpoints/) into this folder (created if missing). A
    /// folder that holds another run's files, or one a running sph2d is writing, is refused.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,

    /// Write the final state of every particle, bit for bit, to this file.
    #[arg(long, value_name = "FILE")]
    pub save_state: Option<PathBuf>,

    /// Write a Chrome trace-event file (Perfetto, chrome://tracing): a track per actor, a
    /// span per phase per step; on the batch backends an arrow per message, on the domain
    /// backends none (their halo messages are not traced). Meant for short runs.
    #[arg(long, value_name = "FILE.json")]
    pub trace: Option<PathBuf>,

    /// Write PNG frames into this folder, every --every seconds of simulated time.
    #[arg(long, value_name = "DIR")]
    pub frames: Option<PathBuf>,

    /// Simulated time between frames, VTK and CSV particle files [default: 0.01].
    #[arg(long, value_name = "SECONDS")]
    pub every: Option<f64>,

    /// What the frames' colours show [default: speed].
    #[arg(long, value_enum)]
    pub color: Option<crate::render::ColorBy>,

    /// Write an animated GIF of the frames.
    #[arg(long, value_name = "FILE.gif")]
    pub gif: Option<PathBuf>,

    /// Write VTK files for ParaView (one .vtp per output time and a .pvd collection).
    #[arg(long, value_name = "DIR")]
    pub vtk: Option<PathBuf>,

    /// Write the particles as CSV (one file per output time), for pandas.
    #[arg(long, value_name = "DIR")]
    pub csv_particles: Option<PathBuf>,

    /// Write a checkpoint into OUT/checkpoints every this much simulated time (needs --out).
    #[arg(long, value_name = "SECONDS")]
    pub checkpoint_every: Option<f64>,

    /// The rate of OUT/sensors_sampled.csv, the sensors' readings at fixed times, each
    /// interpolated between the steps around it [default: 20000, Lobovský's acquisition rate].
    #[arg(long, value_name = "HZ")]
    pub sample_hz: Option<f64>,

    /// Let the run take an --out folder that holds another run's files: they are deleted
    /// first (run.json, series.csv, its checkpoints). Without it such a folder is refused.
    #[arg(long)]
    pub overwrite: bool,

    /// No progress bar and no summary.
    #[arg(long, short)]
    pub quiet: bool,
}

/// Who computes, and how: shared by `run` and `resume`.
#[derive(Debug, Args, Clone, Default)]
pub struct BackendArgs {
    /// Who computes [default: channels-domains]: seq, rayon, actix, actix-sync and channels cut each phase
    /// into batches of one shared snapshot; channels-domains and actix-domains keep a slab of
    /// the tank per worker; mpi keeps one per rank of `mpirun -np K sph2d ...`.
    #[arg(long, value_enum)]
    pub backend: Option<BackendKind>,

    /// Worker threads (actors) for the parallel backends [default: the cores].
    #[arg(long)]
    pub workers: Option<usize>,

    /// Batches per phase for the parallel backends [default: one per worker].
    #[arg(long)]
    pub batches: Option<usize>,

    /// How actor workers get the snapshot: shared by `Arc`, or a deep copy each
    /// (the seed report's Pony approach, for measuring its cost) [default: arc].
    #[arg(long, value_enum)]
    pub snapshot: Option<SnapshotMode>,

    /// Domain actors for the domain backends, each a slab of grid columns, spread over the
    /// --workers threads: from one per worker up to one per column of cells [default: one per
    /// worker, at most one per column].
    #[arg(long)]
    pub domains: Option<usize>,

    /// On the domain backends, how long the coordinator waits for a domain that gives no answer
    /// before the run fails naming it: at least this, or 100 times the mean step so far if that
    /// is longer [default: 30].
    #[arg(long, value_name = "SECONDS")]
    pub stall_after: Option<f64>,
}

/// `sph2d resume`: continue a run from a checkpoint, with the same outputs.
#[derive(Debug, Args, Clone)]
pub struct ResumeArgs {
    /// A checkpoint written by `--checkpoint-every`.
    pub checkpoint: PathBuf,

    /// Run until this simulated time instead of the original target.
    #[arg(long, value_name = "SECONDS", conflicts_with = "steps")]
    pub until: Option<f64>,

    /// Run until this many steps in all instead of the original target.
    #[arg(long, value_parser = steps_parser())]
    pub steps: Option<u64>,

    #[command(flatten)]
    pub backend: BackendArgs,

    /// Write run.json and series.csv here instead of the original folder.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,

    /// Write the final state here.
    #[arg(long, value_name = "FILE")]
    pub save_state: Option<PathBuf>,

    /// An animated GIF of the resumed part (a GIF is one process's: the run's earlier one is
    /// not continued, and its path is refused without --overwrite).
    #[arg(long, value_name = "FILE.gif")]
    pub gif: Option<PathBuf>,

    /// A Chrome trace of the resumed part (a trace is one process's, as a GIF is).
    #[arg(long, value_name = "FILE.json")]
    pub trace: Option<PathBuf>,

    /// Let the resume rewrite a run that already finished at or past the target (series.csv
    /// is cut back to the checkpoint, the final state and run.json are replaced), take an
    /// --out folder that holds another run's files, or replace the earlier part's --gif or
    /// --trace with the resumed part's. Without it all three are refused.
    #[arg(long)]
    pub overwrite: bool,

    /// No progress bar and no summary.
    #[arg(long, short)]
    pub quiet: bool,
}

/// `sph2d render`: one picture of a saved state or checkpoint.
#[derive(Debug, Args, Clone)]
pub struct RenderArgs {
    /// A state file (`--save-state`) or a checkpoint.
    pub state: PathBuf,

    /// The PNG to write.
    #[arg(long, short, value_name = "FILE.png")]
    pub output: PathBuf,

    /// For a state file: the scenario it was run with [default: dam-break].
    #[arg(long, value_enum)]
    pub scenario: Option<ScenarioKind>,

    /// For a state file: its --particles [default: 10000].
    #[arg(long, conflicts_with = "spacing", value_parser = at_least_one)]
    pub particles: Option<u64>,

    /// For a state file: its --spacing.
    #[arg(long, value_name = "METRES")]
    pub spacing: Option<f64>,

    /// What the colours show.
    #[arg(long, value_enum, default_value_t)]
    pub color: crate::render::ColorBy,
}

/// `sph2d config`: print a complete, commented configuration file.
#[derive(Debug, Args, Clone)]
pub struct ConfigArgs {
    #[arg(long, value_enum, default_value_t = ScenarioKind::DamBreak)]
    pub scenario: ScenarioKind,
}

#[derive(Debug, Args, Clone)]
pub struct PlotFrontArgs {
    /// Folders written by `sph2d run --scenario dam-break --out DIR`: one line each, named by
    /// its folder when there are several (to compare resolutions or wall conditions).
    #[arg(required = true, num_args = 1..)]
    pub run_dirs: Vec<PathBuf>,

    /// The SVG file to write.
    #[arg(long, short, value_name = "FILE.svg")]
    pub output: PathBuf,
}

#[derive(Debug, Args, Clone)]
pub struct PlotPressureArgs {
    /// A folder written by `sph2d run --out DIR` of a scenario with sensors (lobovsky).
    pub run_dir: PathBuf,

    /// The SVG file to write.
    #[arg(long, short, value_name = "FILE.svg")]
    pub output: PathBuf,

    /// A reference run's traces to draw and compare against: a CSV of `t_star` and a column
    /// `P1`, `P2`, ... of `p/(ρ0 g H)` for the sensors S1, S2, ... (TrixiParticles.jl's in
    /// shared/peers/trixi-lobovsky/); its figures are read at its own rate as well.
    #[arg(long, value_name = "FILE.csv")]
    pub reference: Option<PathBuf>,

    /// The rate the figures sample the readings at, interpolating between steps.
    #[arg(long, value_name = "HZ", default_value_t = crate::io::sensors::DEFAULT_SAMPLE_HZ)]
    pub sample_hz: f64,
}

#[derive(Debug, Args, Clone)]
pub struct PlotPeaksArgs {
    /// Folders written by `sph2d run --out DIR` of a scenario with sensors, at several
    /// resolutions (and solvers): a point each, a line per solver and reading.
    #[arg(required = true, num_args = 1..)]
    pub run_dirs: Vec<PathBuf>,

    /// The SVG file to write.
    #[arg(long, short, value_name = "FILE.svg")]
    pub output: PathBuf,

    /// Reference runs (as `plot-pressure --reference`): each sensor's peak drawn as a line,
    /// named by the file's name.
    #[arg(long, value_name = "FILE.csv")]
    pub reference: Vec<PathBuf>,

    /// The interval the readings are sampled at, in T = t √(g/H) (the references' 0.01).
    #[arg(long, value_name = "T", default_value_t = 0.01)]
    pub every: f64,
}

/// `sph2d bench`: every combination of the lists, on the dam break, repeated in interleaved order.
#[derive(Debug, Args, Clone)]
pub struct BenchArgs {
    /// Backends to measure (comma-separated); the default includes `run`'s default backend.
    #[arg(
        long,
        value_enum,
        value_delimiter = ',',
        default_value = "seq,rayon,actix,channels,channels-domains"
    )]
    pub backends: Vec<BackendKind>,

    /// Pressure solvers to compare (each with its default tolerances).
    #[arg(long, value_enum, value_delimiter = ',', default_value = "wcsph")]
    pub solvers: Vec<crate::solver::SolverKind>,

    /// WCSPH's density diffusions to compare (DFSPH runs without).
    #[arg(long, value_enum, value_delimiter = ',', default_value = "none")]
    pub density_diffusions: Vec<crate::scenario::DensityDiffusion>,

    /// Kernels to compare (each with its default support).
    #[arg(long, value_enum, value_delimiter = ',', default_value = "wendland-c2")]
    pub kernels: Vec<crate::kernel::KernelKind>,

    /// The viscosity of every measurement (as `run --viscosity`, with its α) [default:
    /// artificial, as `run`'s].
    #[arg(long, value_enum)]
    pub viscosity: Option<crate::solver::viscosity::ViscosityModel>,

    /// WCSPH's wall pressure in every measurement (as `run --wall-pressure`; DFSPH keeps its
    /// own walls) [default: adami].
    #[arg(long, value_enum)]
    pub wall_pressure: Option<crate::solver::wall_pass::WallPressure>,

    /// Fluid particle counts (comma-separated).
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "400,10000",
        value_parser = at_least_one
    )]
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

    /// Domain counts for the domain backends (comma-separated) [default: one per worker].
    #[arg(long, value_delimiter = ',')]
    pub domains: Vec<usize>,

    /// Timed steps per measurement [default: as many as --seconds takes].
    #[arg(long, value_parser = steps_parser())]
    pub steps: Option<u64>,

    /// Time each measurement for about this long, when --steps is not given [default: 0.5].
    #[arg(long, value_name = "SECONDS")]
    pub seconds: Option<f64>,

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

/// A step count: at least one, at most [`crate::config::limits::MOST_STEPS`] (a config's
/// `scenario.steps` has the same range).
fn steps_parser() -> clap::builder::RangedU64ValueParser {
    clap::value_parser!(u64).range(1..=crate::config::limits::MOST_STEPS)
}

/// A count of at least one.
fn at_least_one(text: &str) -> Result<u64, String> {
    match text.parse::<u64>() {
        Ok(0) => Err("must be at least 1".into()),
        Ok(n) => Ok(n),
        Err(e) => Err(e.to_string()),
    }
}
