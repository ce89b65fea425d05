//! The throughput study's instrument: timed steps of one configuration, with the run's stage
//! counters and peak memory, and the sweep's aggregation over repeats.

use crate::backend::{BackendConfig, BackendKind, SnapshotMode};
use crate::scenario::Setup;
use crate::sim::Simulation;
use crate::solver::Phase;
use crate::stats::{StageCounters, WorkerCounters};
use std::path::Path;
use std::time::{Duration, Instant};

/// One timed measurement of one configuration.
#[derive(Clone, Debug)]
pub struct Measurement {
    /// What ran: threads, batches or domains.
    pub layout: crate::backend::Layout,
    pub steps: u64,
    pub steps_per_s: f64,
    /// Simulated seconds per wall-clock second over the timed steps: what compares solvers
    /// whose steps differ in length.
    pub simulated_s_per_s: f64,
    /// Counters of the timed steps only (the warm-up is excluded).
    pub counters: StageCounters,
    /// The process's peak resident memory while this configuration ran (Linux; else `None`).
    pub peak_rss_bytes: Option<u64>,
}

/// How many steps a measurement times.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum StepBudget {
    Steps(u64),
    /// As many steps as take about this long at the warm-up's pace (at least 3).
    Seconds(f64),
}

/// Why a measurement failed.
#[derive(Debug, thiserror::Error)]
pub enum BenchError {
    #[error("cannot start the {backend} backend")]
    Start {
        backend: &'static str,
        #[source]
        source: crate::sim::StartError,
    },
    #[error("{backend}: the run stopped")]
    Step {
        backend: &'static str,
        #[source]
        source: crate::sim::StepError,
    },
}

/// Runs `warmup` steps, then times the budget's steps of `setup` on `config`. The simulation
/// takes the setup's particles, so that the peak memory is of one copy.
pub fn measure(
    mut setup: Setup,
    config: &BackendConfig,
    warmup: u64,
    budget: StepBudget,
) -> Result<Measurement, BenchError> {
    reset_peak_rss();
    let backend = config.kind.name();
    let particles = std::mem::take(&mut setup.particles);
    let mut sim = Simulation::start(&setup, config, None, particles)
        .map_err(|source| BenchError::Start { backend, source })?;
    let step_error = |source| BenchError::Step { backend, source };
    let start = Instant::now();
    for _ in 0..warmup.max(1) {
        sim.step().map_err(step_error)?;
    }
    let per_step = start.elapsed().as_secs_f64() / warmup.max(1) as f64;
    let steps = match budget {
        StepBudget::Steps(n) => n,
        StepBudget::Seconds(s) => ((s / per_step.max(1e-9)).ceil() as u64).max(3),
    };
    sim.reset_counters();
    let (start, start_time_s) = (Instant::now(), sim.time_s());
    for _ in 0..steps {
        sim.step().map_err(step_error)?;
    }
    let seconds = start.elapsed().as_secs_f64();
    let simulated_s = sim.time_s() - start_time_s;
    let counters = sim.counters().clone();
    let peak_rss_bytes = peak_rss_bytes();
    drop(sim);
    Ok(Measurement {
        layout: config.layout(setup.world.boundary.grid.all_columns()),
        steps,
        steps_per_s: steps as f64 / seconds.max(1e-12),
        simulated_s_per_s: simulated_s / seconds.max(1e-12),
        counters,
        peak_rss_bytes,
    })
}

/// The configurations a sweep measures: every combination, without the ones that mean the same
/// (`seq` has one worker, one batch and no snapshot mode; `rayon` does not copy).
pub fn configurations(
    backends: &[BackendKind],
    workers: &[usize],
    batches: &[Option<usize>],
    snapshots: &[SnapshotMode],
    domains: &[Option<usize>],
) -> Vec<BackendConfig> {
    let mut out: Vec<BackendConfig> = Vec::new();
    for &kind in backends {
        for &w in workers {
            for &b in batches {
                for (&snapshot, &d) in snapshots
                    .iter()
                    .flat_map(|s| domains.iter().map(move |d| (s, d)))
                {
                    let config = match kind {
                        // One per job: its ranks are its workers and its domains.
                        BackendKind::Mpi => BackendConfig {
                            kind,
                            workers: crate::backend::mpi_ranks(),
                            batches: None,
                            snapshot: SnapshotMode::Arc,
                            domains: None,
                        },
                        k if k.is_domains() => BackendConfig {
                            kind,
                            workers: w,
                            batches: None,
                            snapshot: SnapshotMode::Arc,
                            domains: d,
                        },
                        BackendKind::Seq => BackendConfig {
                            kind,
                            workers: 1,
                            batches: None,
                            snapshot: SnapshotMode::Arc,
                            domains: None,
                        },
                        BackendKind::Rayon => BackendConfig {
                            kind,
                            workers: w,
                            batches: b,
                            snapshot: SnapshotMode::Arc,
                            domains: None,
                        },
                        _ => BackendConfig {
                            kind,
                            workers: w,
                            batches: b,
                            snapshot,
                            domains: None,
                        },
                    };
                    if !out.contains(&config) {
                        out.push(config);
                    }
                }
            }
        }
    }
    out
}

/// One configuration's results over all repeats.
pub struct Row {
    pub solver: crate::solver::SolverKind,
    /// WCSPH's density diffusion (`none` under DFSPH).
    pub diffusion: crate::scenario::DensityDiffusion,
    pub kernel: crate::kernel::KernelKind,
    pub viscosity: crate::solver::viscosity::ViscosityModel,
    pub wall_pressure: crate::solver::wall_pass::WallPressure,
    pub config: BackendConfig,
    pub particles: usize,
    pub steps: u64,
    pub steps_per_s: Vec<f64>,
    /// The measurement with the median steps/s: its counters describe the row.
    pub median: Measurement,
    pub peak_rss_bytes: Option<u64>,
}

impl Row {
    /// The row's solver, diffusion and kernel.
    pub fn model(
        &self,
    ) -> (
        crate::solver::SolverKind,
        crate::scenario::DensityDiffusion,
        crate::kernel::KernelKind,
    ) {
        (self.solver, self.diffusion, self.kernel)
    }

    pub fn stats(&self) -> (f64, f64, f64) {
        median_min_max(&self.steps_per_s)
    }

    /// The row as `--csv` writes it.
    pub fn record(&self) -> CsvRecord {
        let c = &self.median.counters;
        let steps = c.steps;
        let per_step = |x: f64| x / steps.max(1) as f64;
        let us = |d: Duration| us_per_step(d, steps);
        let (median, min, max) = self.stats();
        let workers = c.per_worker();
        // Per worker, every part of the step, joined by `;` (one CSV field for any worker count).
        let per_worker = |f: &dyn Fn(&WorkerCounters) -> f64| {
            workers
                .iter()
                .map(|w| format!("{:.1}", per_step(f(w))))
                .collect::<Vec<_>>()
                .join(";")
        };
        let micros = |d: Duration| d.as_secs_f64() * 1e6;
        let [
            sort,
            density,
            density_compute,
            density_gather,
            forces,
            forces_compute,
            forces_gather,
            coordinator,
            domain_step,
            domain_step_compute,
        ] = stages(c).map(us);
        CsvRecord {
            backend: self.config.kind.name(),
            snapshot: self.config.snapshot.name(),
            workers: self.median.layout.threads,
            batches: self.median.layout.batches,
            domains: self.median.layout.domains,
            particles: self.particles,
            steps: self.steps,
            steps_per_s_median: median,
            steps_per_s_min: min,
            steps_per_s_max: max,
            particle_steps_per_s_median: median * self.particles as f64,
            peak_rss_bytes: self.peak_rss_bytes,
            sort_us: sort,
            density_us: density,
            density_compute_us: density_compute,
            density_gather_us: density_gather,
            forces_us: forces,
            forces_compute_us: forces_compute,
            forces_gather_us: forces_gather,
            coordinator_us: coordinator,
            domain_step_us: domain_step,
            domain_step_compute_us: domain_step_compute,
            overhead_us: us(c.overhead()),
            messages_per_step: per_step(c.messages() as f64),
            message_bytes_per_step: per_step(c.bytes() as f64),
            worker_busy_us: per_worker(&|w| micros(w.busy)),
            worker_idle_us: per_worker(&|w| micros(w.idle)),
            worker_in_transit_us: per_worker(&|w| micros(w.in_transit)),
            worker_messages_per_step: per_worker(&|w| w.messages as f64),
            worker_bytes_per_step: per_worker(&|w| w.bytes as f64),
            solver: self.solver.name(),
            density_diffusion: self.diffusion.name(),
            kernel: self.kernel.name(),
            viscosity: self.viscosity.name(),
            wall_pressure: self.wall_pressure.name(),
            simulated_s_per_s_median: self.median.simulated_s_per_s,
        }
    }
}

/// One row of `sph2d bench --csv`: a configuration's median steps/s with its spread, and the
/// breakdown of the median repeat (µs per step; per-worker fields list the workers, `;`-joined).
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct CsvRecord {
    pub backend: &'static str,
    pub snapshot: &'static str,
    /// Threads that computed (on the domain backends no more than the domains).
    pub workers: usize,
    pub batches: Option<usize>,
    pub domains: Option<usize>,
    pub particles: usize,
    pub steps: u64,
    pub steps_per_s_median: f64,
    pub steps_per_s_min: f64,
    pub steps_per_s_max: f64,
    pub particle_steps_per_s_median: f64,
    pub peak_rss_bytes: Option<u64>,
    /// The shared snapshot's sort (grid_us before the step became a program).
    pub sort_us: f64,
    pub density_us: f64,
    pub density_compute_us: f64,
    pub density_gather_us: f64,
    pub forces_us: f64,
    pub forces_compute_us: f64,
    pub forces_gather_us: f64,
    /// The domains' coordinator's own work.
    pub coordinator_us: f64,
    /// The domains' steps as the coordinator waited for them, and the busiest domain's compute.
    pub domain_step_us: f64,
    pub domain_step_compute_us: f64,
    pub overhead_us: f64,
    pub messages_per_step: f64,
    pub message_bytes_per_step: f64,
    pub worker_busy_us: String,
    pub worker_idle_us: String,
    pub worker_in_transit_us: String,
    pub worker_messages_per_step: String,
    pub worker_bytes_per_step: String,
    pub solver: &'static str,
    pub density_diffusion: &'static str,
    pub kernel: &'static str,
    pub viscosity: &'static str,
    pub wall_pressure: &'static str,
    /// Simulated seconds per second, of the median measurement.
    pub simulated_s_per_s_median: f64,
}

/// Writes one [`CsvRecord`] per row, atomically.
pub fn write_csv(path: &Path, rows: &[Row]) -> std::io::Result<()> {
    crate::io::write_atomically(path, |out| {
        let mut writer = csv::Writer::from_writer(out);
        for row in rows {
            writer.serialize(row.record())?;
        }
        writer.flush()
    })
}

/// `d` per step, in µs.
pub fn us_per_step(d: Duration, steps: u64) -> f64 {
    d.as_secs_f64() * 1e6 / steps.max(1) as f64
}

/// The stages of a step, as the CSV and the breakdown list them: the shared snapshot's sort;
/// density wall, compute, gather (with Antuono's gradient pass before it and Adami's wall pass
/// after it, which the shared snapshot runs on the calling thread); forces wall, compute,
/// gather; the domains' coordinator, their step's wall and compute (the busiest domain).
pub fn stages(c: &StageCounters) -> [Duration; 10] {
    let (density, gradient, walls, forces) = (
        c.phase(Phase::DensityPressure),
        c.phase(Phase::DensityGradient),
        c.phase(Phase::WallPressure),
        c.phase(Phase::ForcesIntegration),
    );
    [
        c.sort,
        density.wall + gradient.wall + walls.wall,
        density.busy_max + gradient.busy_max,
        density.gather + gradient.gather,
        forces.wall,
        forces.busy_max,
        forces.gather,
        c.coordinator,
        c.domain_steps.wall,
        c.domain_steps.busy_max,
    ]
}

/// Median, smallest and largest of some values (at least one).
pub fn median_min_max(values: &[f64]) -> (f64, f64, f64) {
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    let n = v.len();
    let median = if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    };
    (median, v[0], v[n - 1])
}

/// Resets the kernel's peak-RSS mark for this process (`VmHWM`; Linux ≥ 4.0), after handing
/// the memory the allocator kept from earlier measurements back to the system: otherwise the
/// next configuration's peak would count it.
fn reset_peak_rss() {
    #[cfg(all(target_os = "linux", target_env = "gnu"))]
    // SAFETY: malloc_trim only releases free memory of glibc's heaps; it takes no pointers.
    unsafe {
        libc::malloc_trim(0);
    }
    let _ = std::fs::write("/proc/self/clear_refs", "5");
}

fn peak_rss_bytes() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kib * 1024)
}

#[cfg(test)]
mod test {
    use super::*;

    #[test]
    fn configurations_drop_the_meaningless_combinations() {
        let all = configurations(
            &[BackendKind::Seq, BackendKind::Rayon, BackendKind::Actix],
            &[1, 2],
            &[None],
            &[SnapshotMode::Arc, SnapshotMode::Copy],
            &[None],
        );
        // seq once, rayon per worker count, actix per worker count and snapshot mode.
        assert_eq!(all.len(), 1 + 2 + 4);
    }

    #[test]
    fn the_median_of_an_even_count_is_the_mean_of_the_middle_two() {
        assert_eq!(median_min_max(&[3.0, 1.0, 2.0]), (2.0, 1.0, 3.0));
        assert_eq!(median_min_max(&[4.0, 1.0, 2.0, 3.0]), (2.5, 1.0, 4.0));
    }
}
