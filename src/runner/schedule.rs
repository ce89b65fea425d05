//! Where a run's output schedule stands, and the solves' iteration tally: what a checkpoint
//! carries so that a resumed run writes its outputs when an uninterrupted one would.

use super::{SERIES_ROWS, SpecError};
use crate::io::particles::Collection;
use serde::{Deserialize, Serialize};

/// Where the output schedule stands: part of a checkpoint, so a resumed run writes its outputs
/// at the same times an uninterrupted one would.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Schedule {
    /// Next series row, as a fraction of the run.
    pub next_row: f64,
    pub next_output_s: f64,
    pub next_checkpoint_s: f64,
    pub vtk: Collection,
    pub max_density_error: f32,
    /// The solves' iterations over the run so far (absent from checkpoints of runs before
    /// them).
    #[serde(default)]
    pub iterations: IterationTally,
    /// Each sensor's largest reading so far, in the world's order.
    #[serde(default)]
    pub sensor_peaks: Vec<crate::io::run_info::SensorPeak>,
    /// The rows series.csv holds up to here (absent from checkpoints before they were
    /// counted, whose series is then taken as it is).
    #[serde(default)]
    pub series_rows: Option<u64>,
}

/// How many steps that ran a solve's maximum iterations a run names on stderr.
pub(super) const MAXED_STEPS_SAID: u64 = 10;

/// DFSPH's iterations over a run: sums and maxima per solve, and the steps that ran a solve's
/// maximum.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct IterationTally {
    pub steps: u64,
    pub density_sum: u64,
    pub divergence_sum: u64,
    pub density_max: u32,
    pub divergence_max: u32,
    pub maxed_steps: u64,
}

impl Schedule {
    /// Refuses what no run writes: a next row outside the run, a next output or checkpoint
    /// time, or a largest error, negative or not a number (a CRC protects a file from damage,
    /// not from an edit); more sensor peaks than readings (a sensor's load and its probe's).
    pub(super) fn check(&self, readings: usize) -> Result<(), SpecError> {
        let bad = |what: &str, value: f64| SpecError::Schedule(format!("{what} = {value}"));
        let interval = 1.0 / SERIES_ROWS as f64;
        if !(self.next_row > 0.0 && self.next_row <= 1.0 + interval) {
            return Err(bad("next_row", self.next_row));
        }
        for (what, next_s) in [
            ("next_output_s", self.next_output_s),
            ("next_checkpoint_s", self.next_checkpoint_s),
        ] {
            if next_s.is_nan() || next_s < 0.0 {
                return Err(bad(what, next_s));
            }
        }
        let error = self.max_density_error as f64;
        if !(error.is_finite() && error >= 0.0) {
            return Err(bad("max_density_error", error));
        }
        if self.sensor_peaks.len() > readings {
            return Err(SpecError::Schedule(format!(
                "{} sensor peaks for {readings} readings",
                self.sensor_peaks.len()
            )));
        }
        Ok(())
    }

    /// The series' next row after one at `fraction` of the run: the start of the next of
    /// [`SERIES_ROWS`] equal parts.
    pub(super) fn row_after(fraction: f64) -> f64 {
        let interval = 1.0 / SERIES_ROWS as f64;
        (fraction / interval).floor() * interval + interval
    }
}

impl IterationTally {
    pub(super) fn add(&mut self, (density, divergence): (u32, u32), maxed: bool) {
        self.steps += 1;
        self.density_sum += density as u64;
        self.divergence_sum += divergence as u64;
        self.density_max = self.density_max.max(density);
        self.divergence_max = self.divergence_max.max(divergence);
        self.maxed_steps += maxed as u64;
    }

    pub(super) fn mean(sum: u64, steps: u64) -> f64 {
        if steps == 0 {
            0.0
        } else {
            sum as f64 / steps as f64
        }
    }
}
