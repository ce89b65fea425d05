use super::{Backend, BackendError, PhaseJob, PhaseTiming};
use crate::particle::Particle;
use crate::program::Reduction;
use crate::stats::WorkerCounters;
use std::time::Instant;

/// One thread, one batch: the reference every other backend must match bit for bit.
pub struct SequentialBackend;

impl Backend for SequentialBackend {
    fn run_phase(
        &mut self,
        job: PhaseJob,
        out: &mut Vec<Particle>,
    ) -> Result<(PhaseTiming, Reduction), BackendError> {
        out.resize(job.snapshot.particles.len(), Particle::default());
        let start = Instant::now();
        let reduction = job.run(out, 0).map_err(|error| BackendError::Failed {
            worker: 0,
            batch: 0,
            error,
        })?;
        let timing = PhaseTiming {
            workers: vec![WorkerCounters {
                busy: start.elapsed(),
                ..WorkerCounters::default()
            }],
            ..PhaseTiming::default()
        };
        Ok((timing, reduction))
    }
}
