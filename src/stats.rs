//! Per-stage timing counters, kept apart from the physics: the driver adds to them, the CLI and
//! the bench read them.

use std::time::Duration;

/// One worker's share of one phase, or of a phase over a run.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct WorkerCounters {
    /// Inside the phase function.
    pub busy: Duration,
    /// The phase's wall time minus `busy`: waiting for work, for its message, for the others.
    pub idle: Duration,
    pub messages: u64,
    pub bytes: u64,
    /// Its messages' time in transit (part of `idle`).
    pub in_transit: Duration,
}

/// Time one phase took, as the coordinator saw it.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PhaseTiming {
    /// Per worker; `idle` is left for [`PhaseCounters::add`] to fill in.
    pub workers: Vec<WorkerCounters>,
    /// Copying the gathered batches into the next snapshot.
    pub gather: Duration,
}

/// Time spent in one phase over a run.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PhaseCounters {
    /// From handing the phase to the backend until all of it is back, gather copy included.
    pub wall: Duration,
    /// Sum over steps of the busiest worker's time in the phase function: the critical path.
    pub busy_max: Duration,
    /// Copying gathered batches into the next snapshot.
    pub gather: Duration,
    pub workers: Vec<WorkerCounters>,
}

impl PhaseCounters {
    pub fn add(&mut self, wall: Duration, timing: &PhaseTiming) {
        self.wall += wall;
        self.busy_max += timing
            .workers
            .iter()
            .map(|w| w.busy)
            .max()
            .unwrap_or_default();
        self.gather += timing.gather;
        if self.workers.len() < timing.workers.len() {
            self.workers
                .resize(timing.workers.len(), WorkerCounters::default());
        }
        for (total, w) in self.workers.iter_mut().zip(&timing.workers) {
            total.busy += w.busy;
            total.idle += wall.saturating_sub(w.busy);
            total.messages += w.messages;
            total.bytes += w.bytes;
            total.in_transit += w.in_transit;
        }
    }

    /// Time in this phase not spent computing on the critical path: messaging, waking threads,
    /// waiting for the slowest batch's peers, gathering.
    pub fn overhead(&self) -> Duration {
        self.wall.saturating_sub(self.busy_max)
    }

    pub fn messages(&self) -> u64 {
        self.workers.iter().map(|w| w.messages).sum()
    }

    pub fn bytes(&self) -> u64 {
        self.workers.iter().map(|w| w.bytes).sum()
    }
}

/// Counters for a whole run.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct StageCounters {
    pub steps: u64,
    /// Reordering the particles into the grid's cells, and finding the largest speed and
    /// acceleration for the time step in the same pass.
    pub grid: Duration,
    pub density: PhaseCounters,
    pub forces: PhaseCounters,
    /// Times a snapshot had to be copied because a worker still held it (0 when the protocol
    /// releases every share before answering).
    pub snapshot_clones: u64,
}
