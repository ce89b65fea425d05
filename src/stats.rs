//! Per-stage timing counters, kept apart from the physics: the driver adds to them, the CLI and
//! the bench read them.

use crate::backend::PhaseTiming;
use std::time::Duration;

/// Time spent in one phase over a run.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PhaseCounters {
    /// From handing the phase to the backend until all of it is back, gather copy included.
    pub wall: Duration,
    /// Sum over steps of the busiest worker's time in the phase function: the critical path.
    pub busy_max: Duration,
    /// Sum of every worker's time in the phase function.
    pub busy_total: Duration,
    /// Copying gathered batches into the next snapshot.
    pub gather: Duration,
    pub messages: u64,
    pub message_bytes: u64,
    /// Per worker: time in the phase function.
    pub busy_per_worker: Vec<Duration>,
}

impl PhaseCounters {
    pub fn add(&mut self, wall: Duration, timing: &PhaseTiming) {
        self.wall += wall;
        self.busy_max += timing.busy.iter().copied().max().unwrap_or_default();
        self.busy_total += timing.busy.iter().sum::<Duration>();
        self.gather += timing.gather;
        self.messages += timing.messages as u64;
        self.message_bytes += timing.message_bytes as u64;
        if self.busy_per_worker.len() < timing.busy.len() {
            self.busy_per_worker
                .resize(timing.busy.len(), Duration::ZERO);
        }
        for (total, t) in self.busy_per_worker.iter_mut().zip(&timing.busy) {
            *total += *t;
        }
    }

    /// Time in this phase not spent computing on the critical path: messaging, waking threads,
    /// waiting for the slowest batch's peers, gathering.
    pub fn overhead(&self) -> Duration {
        self.wall.saturating_sub(self.busy_max)
    }
}

/// Counters for a whole run.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct StageCounters {
    pub steps: u64,
    /// Choosing dt and reordering particles into the grid.
    pub grid: Duration,
    pub density: PhaseCounters,
    pub forces: PhaseCounters,
    /// Times a snapshot had to be copied because a worker still held it (0 when the protocol
    /// releases every share before answering).
    pub snapshot_clones: u64,
}
