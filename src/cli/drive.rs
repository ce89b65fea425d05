//! A run driven to its end at the command line: the progress bar, the signals that stop it,
//! the summary it prints, and the exit status its ending maps to.

use super::CliError;
use super::signals::{signal_name, stop_signal, watch_signals};
use crate::backend::BackendKind;
use crate::io::run_info::RunSummary;
use crate::runner::{Ending, Runner};
use crate::solver::Phase;
use indicatif::{ProgressBar, ProgressStyle};
use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};

/// [`drive_to_end`], then the run's record, its threads joined.
pub(super) fn drive(
    mut runner: Runner,
    quiet: bool,
) -> (Result<(), CliError>, crate::runner::Finished) {
    let result = drive_to_end(&mut runner, quiet);
    (result, runner.into_finished())
}

/// Runs to the end with a progress bar; reports, and maps the ending to an exit status.
fn drive_to_end(runner: &mut Runner, quiet: bool) -> Result<(), CliError> {
    for warning in crate::sensor::Sensor::coarse_faces(&runner.sim.world().sensors) {
        eprintln!("sph2d: warning: {warning}");
    }
    watch_signals();
    let bar = progress_bar(quiet);
    let start = Instant::now();
    let first_step = runner.sim.steps();
    let mut last_draw = Instant::now();
    let stop = || match stop_signal().load(Ordering::SeqCst) {
        0 => None,
        n => Some(signal_name(n as i32)),
    };
    let (ending, summary) = runner.run(&stop, &mut |sim, fraction| {
        if last_draw.elapsed() > Duration::from_millis(100) {
            last_draw = Instant::now();
            bar.set_position((fraction * 1000.0) as u64);
            let rate = (sim.steps() - first_step) as f64 / start.elapsed().as_secs_f64();
            bar.set_message(format!("t = {:.4} s, {rate:.0} steps/s", sim.time_s()));
        }
    })?;
    bar.finish_and_clear();
    if summary.density_error_exceeded {
        // Each solver's own cause: WCSPH's compression follows its sound speed, DFSPH's its
        // solve's tolerance and time step.
        let cause = match runner.sim.world().solver.kind {
            crate::solver::SolverKind::Wcsph => {
                "far more than weakly compressible SPH allows (a time step too large, or too \
                 small a sound speed)"
            }
            crate::solver::SolverKind::Dfsph => {
                "far more than the density solve's tolerance allows (its solves ran out of \
                 iterations: a time step too large for them)"
            }
        };
        eprintln!(
            "sph2d: warning: the largest density error, {:.1}%, passed the bound of {:.0}%: the \
             fluid was compressed {cause}; the results are not physical",
            100.0 * summary.max_density_error,
            100.0 * summary.density_error_bound
        );
    }
    match ending {
        Ending::Failed(e) => Err(CliError::Step(e)),
        Ending::Stalled(e) => Err(CliError::Stalled(e)),
        Ending::Interrupted(name) => Err(CliError::Interrupted {
            name,
            number: stop_signal().load(Ordering::SeqCst) as i32,
        }),
        Ending::Finished => {
            if !quiet {
                print_summary(runner, &summary);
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
    let layout = b.layout(sim.world().boundary.grid.all_columns());
    let count =
        |n: usize, one: &str, many: &str| format!("{n} {}", if n == 1 { one } else { many });
    let pieces = match (b.kind, layout.domains, layout.batches) {
        (BackendKind::Mpi, Some(d), _) => format!("{}, a domain each", count(d, "rank", "ranks")),
        (_, Some(d), _) => count(d, "domain", "domains"),
        (_, _, batches) => format!(
            "{}, {:?} snapshot",
            count(batches.unwrap_or(1), "batch", "batches"),
            b.snapshot
        ),
    };
    sayln!(
        "{} on {} ({}, {pieces}): {} fluid + {} boundary particles",
        runner.spec.scenario.name(),
        b.kind.name(),
        count(layout.threads, "worker", "workers"),
        sim.fluid_particles(),
        sim.world().boundary.positions_m.len()
    );
    sayln!(
        "{} steps to t = {:.4} s in {:.2} s wall: {:.1} steps/s, {:.3e} particle-steps/s",
        s.steps,
        s.simulated_time_s,
        s.wall_time_s,
        s.steps_per_s,
        s.particle_steps_per_s
    );
    sayln!(
        "largest density error {:.2}%, particles outside the tank: {}",
        100.0 * s.max_density_error,
        s.outside_particles
    );
    if !s.sensor_peaks.is_empty() {
        let scales = crate::io::sensors::Scales::of(&runner.spec.physics, &runner.spec.geometry);
        let peaks: Vec<String> = s
            .sensor_peaks
            .iter()
            .map(|p| {
                format!(
                    "{} {:.0} Pa ({:.2} ρ0gH) at T = {:.2}",
                    p.name,
                    p.pressure_pa,
                    p.pressure_pa / scales.pressure_pa,
                    p.time_s * scales.per_s
                )
            })
            .collect();
        sayln!("sensor peaks: {}", peaks.join(", "));
    }
    print_time_per_step(runner);
}

/// Where a step's time went: the coordinator's and the domains' on the domain backends, each
/// pass's under DFSPH, the density and force phases' otherwise.
fn print_time_per_step(runner: &Runner) {
    let (b, sim) = (&runner.backend, &runner.sim);
    let c = sim.counters();
    let per_step = |d: std::time::Duration| d.as_secs_f64() * 1e6 / c.steps.max(1) as f64;
    if b.kind.is_domains() {
        sayln!(
            "per step: coordinator {:.1} µs; the domains' step {:.1} µs ({:.1} µs computing on the critical path, {:.1} µs overhead)",
            per_step(c.coordinator),
            per_step(c.domain_steps.wall),
            per_step(c.domain_steps.busy_max),
            per_step(c.domain_steps.overhead()),
        );
        if let Some(domains) = runner.sim.domains() {
            let times = crate::report::count(domains.rebalances, "time", "times");
            sayln!("slabs redrawn {times} for balance");
        }
        let busy: Vec<f64> = c
            .domain_steps
            .workers
            .iter()
            .map(|w| w.busy.as_secs_f64())
            .collect();
        let mean = busy.iter().sum::<f64>() / busy.len().max(1) as f64;
        let busiest = busy.iter().copied().fold(0.0, f64::max);
        if mean > 0.0 {
            sayln!(
                "the domains' computing over the run: busiest {busiest:.2} s, mean {mean:.2} s ({:.2}× the mean)",
                busiest / mean
            );
        }
        return;
    }
    if c.passes
        .iter()
        .any(|(p, _)| !matches!(p, Phase::DensityPressure | Phase::ForcesIntegration))
    {
        // A program with other passes (DFSPH): each pass's wall time per step.
        let passes: Vec<String> = c
            .passes
            .iter()
            .map(|(phase, t)| format!("{phase} {:.1} µs", per_step(t.wall)))
            .collect();
        sayln!(
            "per step: sort {:.1} µs; {}",
            per_step(c.sort),
            passes.join("; ")
        );
        return;
    }
    let (density, forces) = (
        c.phase(Phase::DensityPressure),
        c.phase(Phase::ForcesIntegration),
    );
    sayln!(
        "per step: sort {:.1} µs; density {:.1} µs ({:.1} µs computing on the critical path, {:.1} µs overhead); forces {:.1} µs ({:.1} µs computing, {:.1} µs overhead)",
        per_step(c.sort),
        per_step(density.wall),
        per_step(density.busy_max),
        per_step(density.overhead()),
        per_step(forces.wall),
        per_step(forces.busy_max),
        per_step(forces.overhead()),
    );
}
