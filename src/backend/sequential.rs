use super::{Backend, BackendError, PhaseJob, PhaseTiming};
use crate::particle::Particle;
use crate::stats::WorkerCounters;
use std::time::Instant;

/// One thread, one batch: the reference every other backend must match bit for bit.
pub struct SequentialBackend;

impl Backend for SequentialBackend {
    fn run_phase(
        &mut self,
        job: PhaseJob,
        out: &mut Vec<Particle>,
    ) -> Result<PhaseTiming, BackendError> {
        out.resize(job.snapshot.particles.len(), Particle::default());
        let start = Instant::now();
        job.run(out, 0).map_err(|error| BackendError::Failed {
            worker: 0,
            batch: 0,
            error,
        })?;
        Ok(PhaseTiming {
            workers: vec![WorkerCounters {
                busy: start.elapsed(),
                ..WorkerCounters::default()
            }],
            ..PhaseTiming::default()
        })
    }
}
