//! Per-stage timing counters, kept apart from the physics: the driver adds to them, the CLI and
//! the bench read them.

use crate::solver::Phase;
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
    /// Segments of the step's program run ([`crate::program::Program::segment`]): one a step
    /// without loops, one more for each loop iteration.
    pub segments: u64,
    /// The shared snapshot's sort into the grid's cells, at the start of each step.
    pub sort: Duration,
    /// The shared snapshot's passes over the run, by phase, in the order they first ran.
    pub passes: Vec<(Phase, PhaseCounters)>,
    /// The domains' coordinator's own work: sending, combining the reports, routing far
    /// particles.
    pub coordinator: Duration,
    /// The domains' steps (sort, passes, halo exchanges, migration) as the coordinator waited
    /// for them, with each domain's share.
    pub domain_steps: PhaseCounters,
    /// Times a snapshot had to be copied because a worker still held it (0 when the protocol
    /// releases every share before answering).
    pub snapshot_clones: u64,
}

impl StageCounters {
    /// The counters of `phase`'s passes (empty if none ran).
    pub fn phase(&self, phase: Phase) -> PhaseCounters {
        self.passes
            .iter()
            .find(|(p, _)| *p == phase)
            .map(|(_, c)| c.clone())
            .unwrap_or_default()
    }

    pub fn phase_mut(&mut self, phase: Phase) -> &mut PhaseCounters {
        let at = match self.passes.iter().position(|(p, _)| *p == phase) {
            Some(at) => at,
            None => {
                self.passes.push((phase, PhaseCounters::default()));
                self.passes.len() - 1
            }
        };
        &mut self.passes[at].1
    }

    /// Every timed part: each phase's passes and the domains' steps.
    fn parts(&self) -> impl Iterator<Item = &PhaseCounters> {
        self.passes
            .iter()
            .map(|(_, c)| c)
            .chain([&self.domain_steps])
    }

    /// Time not spent computing on the critical path, over every part.
    pub fn overhead(&self) -> Duration {
        self.parts().map(PhaseCounters::overhead).sum()
    }

    pub fn messages(&self) -> u64 {
        self.parts().map(PhaseCounters::messages).sum()
    }

    pub fn bytes(&self) -> u64 {
        self.parts().map(PhaseCounters::bytes).sum()
    }

    /// Each worker's counters summed over every part.
    pub fn per_worker(&self) -> Vec<WorkerCounters> {
        let mut total: Vec<WorkerCounters> = Vec::new();
        for part in self.parts() {
            if total.len() < part.workers.len() {
                total.resize(part.workers.len(), WorkerCounters::default());
            }
            for (t, w) in total.iter_mut().zip(&part.workers) {
                t.busy += w.busy;
                t.idle += w.idle;
                t.messages += w.messages;
                t.bytes += w.bytes;
                t.in_transit += w.in_transit;
            }
        }
        total
    }
}
