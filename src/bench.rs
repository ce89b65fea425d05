//! The throughput study's instrument: timed steps of one configuration, with the run's stage
//! counters and peak memory, and the sweep's aggregation over repeats.

use crate::backend::{BackendConfig, BackendKind, SnapshotMode};
use crate::scenario::Setup;
use crate::sim::Simulation;
use crate::stats::StageCounters;
use std::time::Instant;

/// One timed measurement of one configuration.
#[derive(Clone, Debug)]
pub struct Measurement {
    pub steps: u64,
    pub steps_per_s: f64,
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

/// Runs `warmup` steps, then times the budget's steps of `setup` on `config`.
pub fn measure(
    setup: &Setup,
    config: &BackendConfig,
    warmup: u64,
    budget: StepBudget,
) -> Result<Measurement, String> {
    reset_peak_rss();
    let mut sim = Simulation::new(setup, config, None).map_err(|e| e.to_string())?;
    let start = Instant::now();
    for _ in 0..warmup.max(1) {
        sim.step().map_err(|e| e.to_string())?;
    }
    let per_step = start.elapsed().as_secs_f64() / warmup.max(1) as f64;
    let steps = match budget {
        StepBudget::Steps(n) => n,
        StepBudget::Seconds(s) => ((s / per_step.max(1e-9)).ceil() as u64).max(3),
    };
    sim.reset_counters();
    let start = Instant::now();
    for _ in 0..steps {
        sim.step().map_err(|e| e.to_string())?;
    }
    let seconds = start.elapsed().as_secs_f64();
    let counters = sim.counters().clone();
    let peak_rss_bytes = peak_rss_bytes();
    drop(sim);
    Ok(Measurement {
        steps,
        steps_per_s: steps as f64 / seconds.max(1e-12),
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
) -> Vec<BackendConfig> {
    let mut out: Vec<BackendConfig> = Vec::new();
    for &kind in backends {
        for &w in workers {
            for &b in batches {
                for &snapshot in snapshots {
                    let config = match kind {
                        BackendKind::Seq => BackendConfig {
                            kind,
                            workers: 1,
                            batches: None,
                            snapshot: SnapshotMode::Arc,
                        },
                        BackendKind::Rayon => BackendConfig {
                            kind,
                            workers: w,
                            batches: b,
                            snapshot: SnapshotMode::Arc,
                        },
                        _ => BackendConfig {
                            kind,
                            workers: w,
                            batches: b,
                            snapshot,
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

/// Resets the kernel's peak-RSS mark for this process (`VmHWM`; Linux ≥ 4.0).
fn reset_peak_rss() {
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
