//! The domains' phases for `--trace`.

use crate::solver::Phase;
use serde::{Deserialize, Serialize};
use std::time::Instant;

/// One pass of one domain, for `--trace`: on the wall clock, which every process of a machine
/// shares, so that a domain on another MPI rank can be drawn beside rank 0's threads
/// ([`crate::io::trace`] turns each into a slice on the domain's own track).
#[derive(Clone, Copy, Debug, Serialize, Deserialize)]
pub struct TraceSpan {
    pub phase: Phase,
    pub start_unix_us: u64,
    pub duration_us: u64,
}

impl TraceSpan {
    pub(super) fn since(phase: Phase, start: Instant) -> Self {
        let duration = start.elapsed();
        let now = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .unwrap_or_default();
        Self {
            phase,
            start_unix_us: now.saturating_sub(duration).as_micros() as u64,
            duration_us: duration.as_micros() as u64,
        }
    }

    /// Hands the span to the trace recorder, as an event of domain `domain`.
    pub(super) fn emit(self, domain: usize) {
        tracing::info!(
            domain,
            phase = %self.phase,
            start_unix_us = self.start_unix_us,
            duration_us = self.duration_us,
            "domain span"
        );
    }
}
