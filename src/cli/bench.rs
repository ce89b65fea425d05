//! `sph2d bench`: sweeps configurations in interleaved order, prints a table and a per-phase
//! breakdown, writes a CSV and an SVG plot.

use super::inert::{self, Use};
use super::{BenchArgs, CliError};
use crate::backend::BackendKind;
use crate::bench::{self, Measurement, Row, us_per_step};
use crate::io::ownership;
use crate::io::paths::Claim;
use crate::kernel::KernelKind;
use crate::runner::RunError;
use crate::scenario::{self, DensityDiffusion, Resolution, ScenarioKind};
use crate::solver::SolverKind;
use indicatif::{ProgressBar, ProgressStyle};
use std::fmt::Write as _;

/// How long a measurement runs when neither --steps nor --seconds is given.
const DEFAULT_SECONDS: f64 = 0.5;

fn check(name: &str, ok: bool, what: &str) -> Result<(), CliError> {
    if ok {
        Ok(())
    } else {
        Err(CliError::Invalid(format!("{name} {what}")))
    }
}

pub fn bench(args: &BenchArgs) -> Result<(), CliError> {
    let budget = check_sweep(args)?;
    let kind = ScenarioKind::DamBreak;
    let build = |n: u64, model: Model| {
        scenario::build(kind, Resolution::Particles(n), physics_of(args, model))
            .map_err(crate::runner::RunError::from)
    };
    let solvers = models(args);
    // Each measurement builds its setup afresh and hands the particles to its simulation: the
    // process then holds no other copy, and its peak memory is the configuration's own.
    let sizes: Vec<usize> = args
        .particles
        .iter()
        .map(|&n| {
            let model = (
                SolverKind::Wcsph,
                DensityDiffusion::None,
                KernelKind::Muller,
            );
            Ok(build(n, model)?.fluid_particles())
        })
        .collect::<Result<_, RunError>>()?;
    let or_none = |v: &[usize]| -> Vec<Option<usize>> {
        match v.is_empty() {
            true => vec![None],
            false => v.iter().map(|&x| Some(x)).collect(),
        }
    };
    let configs = bench::configurations(
        &args.backends,
        &args.workers,
        &or_none(&args.batches),
        &args.snapshot,
        &or_none(&args.domains),
    );
    let total = (args.repeat * solvers.len() * sizes.len() * configs.len()) as u64;
    let bar = progress_bar(total, args.quiet);
    let cells = sizes.len() * configs.len();
    let mut results: Vec<Vec<Measurement>> = vec![Vec::new(); solvers.len() * cells];
    // Interleaved: A B C … A B C …, so a noisy machine's drift hits every configuration alike.
    for _ in 0..args.repeat {
        for (k, &solver) in solvers.iter().enumerate() {
            for (s, &asked) in args.particles.iter().enumerate() {
                for (c, config) in configs.iter().enumerate() {
                    bar.set_message(format!(
                        "{} {} ×{} {} particles",
                        model_name(solver),
                        config.kind.name(),
                        config.workers(),
                        sizes[s]
                    ));
                    let setup = build(asked, solver)?;
                    setup
                        .memory
                        .check(config.memory_cost())
                        .map_err(crate::runner::RunError::from)?;
                    let m = bench::measure(setup, config, args.warmup, budget)?;
                    results[k * cells + s * configs.len() + c].push(m);
                    bar.inc(1);
                }
            }
        }
    }
    bar.finish_and_clear();
    let rows: Vec<Row> = results
        .into_iter()
        .enumerate()
        .map(|(i, ms)| {
            let (k, s, c) = (i / cells, i % cells / configs.len(), i % configs.len());
            row(args, solvers[k], configs[c], sizes[s], ms)
        })
        .collect();
    report(args, &rows)
}

/// The sweep's table and breakdown, its CSV and its plot.
fn report(args: &BenchArgs, rows: &[Row]) -> Result<(), CliError> {
    if !args.quiet {
        say!("{}", table(rows));
        say!("{}", breakdown(rows));
    }
    if let Some(path) = &args.csv {
        bench::write_csv(path, rows).map_err(|source| RunError::Write {
            path: path.clone(),
            source,
        })?;
    }
    if let Some(path) = &args.plot {
        crate::plot::plot_bench(rows, path)?;
    }
    Ok(())
}

/// Refuses a sweep that could not run or whose options would change nothing, and a `--csv` or
/// `--plot` that is another run's file, before anything is measured; the sweep's budget.
fn check_sweep(args: &BenchArgs) -> Result<bench::StepBudget, CliError> {
    check_counts(args)?;
    let seconds = args.seconds.unwrap_or(DEFAULT_SECONDS);
    check(
        "--seconds",
        seconds > 0.0 && seconds.is_finite(),
        "must be a positive number of seconds",
    )?;
    refuse_inert(args)?;
    let budget = match args.steps {
        Some(n) => bench::StepBudget::Steps(n),
        None => bench::StepBudget::Seconds(seconds),
    };
    check("--repeat", args.repeat > 0, "must be at least 1")?;
    let outputs: Vec<Claim> = [("--csv", &args.csv), ("--plot", &args.plot)]
        .into_iter()
        .filter_map(|(role, path)| Some(Claim::file(role, path.as_ref()?)))
        .collect();
    ownership::check_files(&outputs)?;
    check("--solvers", !args.solvers.is_empty(), "must name a solver")?;
    check(
        "--density-diffusions",
        !args.density_diffusions.is_empty(),
        "must name a diffusion",
    )?;
    check("--kernels", !args.kernels.is_empty(), "must name a kernel")?;
    Ok(budget)
}

/// The counts of the sweep's axes, each in its range.
fn check_counts(args: &BenchArgs) -> Result<(), CliError> {
    check(
        "--workers",
        args.workers.iter().all(|w| (1..=1024).contains(w)),
        "must be 1 to 1024",
    )?;
    check(
        "--batches",
        args.batches
            .iter()
            .all(|b| (1..=crate::backend::MAX_BATCHES).contains(b)),
        "must all be between 1 and 65536",
    )?;
    check("--steps", args.steps != Some(0), "must be at least 1")?;
    check(
        "--domains",
        args.domains.iter().all(|&d| d > 0),
        "must all be at least 1",
    )
}

/// Refuses an option that no configuration of the sweep would use.
fn refuse_inert(args: &BenchArgs) -> Result<(), CliError> {
    let has = |f: fn(BackendKind) -> bool| args.backends.iter().any(|&k| f(k));
    let batched = |k: BackendKind| !k.is_domains() && k != BackendKind::Seq;
    let actors = |k: BackendKind| {
        matches!(
            k,
            BackendKind::Actix | BackendKind::ActixSync | BackendKind::Channels
        )
    };
    let domains = |k: BackendKind| k.is_domains() && k != BackendKind::Mpi;
    inert::refuse(
        &[
            Use::new(
                "--seconds",
                args.seconds.is_some(),
                args.steps.is_none(),
                "a measurement whose --steps is not given",
            ),
            Use::new(
                "--domains",
                !args.domains.is_empty(),
                has(domains),
                "channels-domains and actix-domains (mpi runs one domain per rank)",
            )
            .instead("add one of them to --backends, or leave it out"),
            Use::new(
                "--batches",
                !args.batches.is_empty(),
                has(batched),
                "rayon, actix, actix-sync and channels",
            )
            .instead("add one of them to --backends, or leave it out"),
            Use::new(
                "--snapshot",
                !args.snapshot.is_empty() && args.snapshot != [crate::backend::SnapshotMode::Arc],
                has(actors),
                "the actor backends (actix, actix-sync, channels)",
            )
            .instead("add one of them to --backends, or leave it out"),
            Use::new(
                "--wall-pressure",
                args.wall_pressure.is_some(),
                args.solvers.contains(&SolverKind::Wcsph),
                "WCSPH (DFSPH keeps its own walls)",
            )
            .instead("add wcsph to --solvers, or leave it out"),
        ],
        "this sweep",
    )?;
    Ok(())
}

/// A model's physics as `run`'s command line gives it: a kernel brings its own support, a
/// viscosity its α, and what is not named is the solver's default; the wall pass is WCSPH's.
fn physics_of(args: &BenchArgs, (solver, diffusion, kernel): Model) -> scenario::Physics {
    crate::config::PhysicsOverrides {
        kernel: Some(kernel),
        viscosity: args.viscosity,
        wall_pressure: args.wall_pressure.filter(|_| solver == SolverKind::Wcsph),
        density_diffusion: Some(diffusion),
        solver: crate::config::SolverOverrides {
            kind: Some(solver),
            ..Default::default()
        },
        ..Default::default()
    }
    .for_scenario(ScenarioKind::DamBreak)
}

/// Every kernel with every solver and diffusion, DFSPH once a kernel (its density is summed).
fn models(args: &BenchArgs) -> Vec<Model> {
    let mut models: Vec<Model> = Vec::new();
    for &kernel in &args.kernels {
        for &solver in &args.solvers {
            for &diffusion in &args.density_diffusions {
                let model = match solver {
                    SolverKind::Dfsph => (solver, DensityDiffusion::None, kernel),
                    SolverKind::Wcsph => (solver, diffusion, kernel),
                };
                if !models.contains(&model) {
                    models.push(model);
                }
            }
        }
    }
    models
}

fn progress_bar(total: u64, quiet: bool) -> ProgressBar {
    let bar = match quiet {
        true => ProgressBar::hidden(),
        false => ProgressBar::new(total),
    };
    if let Ok(style) =
        ProgressStyle::with_template("{elapsed_precise} [{wide_bar}] {pos}/{len} {msg}")
    {
        bar.set_style(style.progress_chars("=> "));
    }
    bar
}

/// One configuration's row: its repeats' rates, and the repeat nearest their median.
fn row(
    args: &BenchArgs,
    model: Model,
    config: crate::backend::BackendConfig,
    particles: usize,
    ms: Vec<Measurement>,
) -> Row {
    let steps_per_s: Vec<f64> = ms.iter().map(|m| m.steps_per_s).collect();
    let (median, _, _) = bench::median_min_max(&steps_per_s);
    let closest = ms
        .iter()
        .min_by(|a, b| {
            (a.steps_per_s - median)
                .abs()
                .total_cmp(&(b.steps_per_s - median).abs())
        })
        .cloned()
        .expect("at least one repeat");
    let physics = physics_of(args, model);
    Row {
        solver: model.0,
        diffusion: model.1,
        kernel: model.2,
        viscosity: physics.viscosity,
        wall_pressure: physics.wall_pressure,
        config,
        particles,
        steps: closest.steps,
        peak_rss_bytes: ms.iter().filter_map(|m| m.peak_rss_bytes).max(),
        steps_per_s,
        median: closest,
    }
}

/// A solver, for WCSPH its density diffusion, and the kernel.
type Model = (SolverKind, DensityDiffusion, KernelKind);

/// `wcsph`, `wcsph+fourtakas`, `dfsph`; with another kernel than the default (Wendland's),
/// `dfsph/muller`.
fn model_name((solver, diffusion, kernel): Model) -> String {
    let mut name = match diffusion {
        DensityDiffusion::None => solver.name().to_string(),
        d => format!("{}+{}", solver.name(), d.name()),
    };
    if kernel != crate::scenario::Physics::default().kernel {
        name = format!("{name}/{}", kernel.name());
    }
    name
}

/// The median steps/s of `seq` with the same model and particles.
fn sequential(rows: &[Row], model: Model, particles: usize) -> Option<f64> {
    rows.iter()
        .find(|r| {
            r.config.kind == BackendKind::Seq && r.model() == model && r.particles == particles
        })
        .map(|r| r.stats().0)
}

fn table(rows: &[Row]) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{:<15} {:<16} {:<5} {:>7} {:>7} {:>9} {:>11} {:>19} {:>14} {:>8} {:>9} {:>11} {:>9}",
        "solver",
        "backend",
        "snap",
        "workers",
        "pieces",
        "particles",
        "steps/s",
        "(min – max)",
        "particle-st/s",
        "vs seq",
        "peak MiB",
        "overhead µs",
        "sim s/s"
    );
    for r in rows {
        let (median, min, max) = r.stats();
        let c = &r.median.counters;
        let overhead = us_per_step(c.overhead(), c.steps);
        let speedup = sequential(rows, r.model(), r.particles)
            .map_or("".into(), |seq| format!("{:.2}×", median / seq));
        let _ = writeln!(
            s,
            "{:<15} {:<16} {:<5} {:>7} {:>7} {:>9} {:>11.1} {:>19} {:>14.3e} {:>8} {:>9} {:>11.1} {:>9.2e}",
            model_name(r.model()),
            r.config.kind.name(),
            r.config.snapshot.name(),
            r.median.layout.threads,
            r.median.layout.batches.map_or_else(
                || format!("{}d", r.median.layout.domains.unwrap_or(1)),
                |b| b.to_string()
            ),
            r.particles,
            median,
            format!("({min:.1} – {max:.1})"),
            median * r.particles as f64,
            speedup,
            r.peak_rss_bytes
                .map_or("-".into(), |b| format!("{:.1}", b as f64 / 1048576.0)),
            overhead,
            r.median.simulated_s_per_s
        );
    }
    s
}

fn breakdown(rows: &[Row]) -> String {
    let mut s = String::from(
        "\nwhere a step goes (µs per step, median repeat; compute = busiest worker):\n",
    );
    let _ = writeln!(
        s,
        "{:<16} {:<5} {:>7} {:>9} {:>8} {:>9} {:>9} {:>8} {:>9} {:>9} {:>8} {:>8} {:>9} {:>9}  per worker: busy/idle (of it in transit) µs, msgs, KiB per step",
        "backend",
        "snap",
        "workers",
        "particles",
        "sort",
        "dens",
        "compute",
        "gather",
        "forces",
        "compute",
        "gather",
        "coord",
        "domains",
        "compute"
    );
    for r in rows {
        let c = &r.median.counters;
        let n = c.steps;
        let workers: Vec<String> = c
            .per_worker()
            .iter()
            .map(|w| {
                format!(
                    "{:.0}/{:.0} ({:.0}), {:.0}, {:.0}",
                    us_per_step(w.busy, n),
                    us_per_step(w.idle, n),
                    us_per_step(w.in_transit, n),
                    w.messages as f64 / n.max(1) as f64,
                    w.bytes as f64 / 1024.0 / n.max(1) as f64
                )
            })
            .collect();
        let _ = writeln!(
            s,
            "{:<16} {:<5} {:>7} {:>9} {}  {}",
            r.config.kind.name(),
            r.config.snapshot.name(),
            r.config.workers(),
            r.particles,
            bench::stages(c)
                .iter()
                .zip([8, 9, 9, 8, 9, 9, 8, 8, 9, 9])
                .map(|(d, width)| format!("{:>width$.1}", us_per_step(*d, n)))
                .collect::<Vec<_>>()
                .join(" "),
            workers.join(" | ")
        );
    }
    s
}
