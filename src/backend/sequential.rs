use super::{Backend, BackendError, PhaseJob, PhaseTiming, WorkerTiming};
use crate::particle::Particle;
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
        job.run(out, 0).map_err(|fault| BackendError::Fault {
            worker: 0,
            batch: 0,
            fault,
        })?;
        Ok(PhaseTiming {
            workers: vec![WorkerTiming {
                busy: start.elapsed(),
                ..WorkerTiming::default()
            }],
            ..PhaseTiming::default()
        })
    }
}
