use super::{Backend, BackendError, PhaseJob, PhaseTiming, batch_range};
use crate::particle::Particle;
use rayon::prelude::*;
use std::time::{Duration, Instant};

/// The OpenMP `parallel for` analogue: the batches of `out` as rayon tasks in a pool of its own.
pub struct RayonBackend {
    pool: rayon::ThreadPool,
    batches: usize,
}

impl RayonBackend {
    pub fn new(workers: usize, batches: usize) -> std::io::Result<Self> {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(workers)
            .thread_name(|i| format!("sph2d-rayon-{i}"))
            .build()
            .map_err(std::io::Error::other)?;
        Ok(Self { pool, batches })
    }
}

impl Backend for RayonBackend {
    fn run_phase(
        &mut self,
        job: PhaseJob,
        out: &mut Vec<Particle>,
    ) -> Result<PhaseTiming, BackendError> {
        let n = job.snapshot.particles.len();
        out.resize(n, Particle::default());
        let count = self.batches;
        let workers = self.pool.current_num_threads();
        // Cut `out` into the same batches the actor backends use.
        let mut pieces = Vec::with_capacity(count);
        let mut rest: &mut [Particle] = out;
        for index in 0..count {
            let (piece, tail) = rest.split_at_mut(batch_range(n, count, index).len());
            pieces.push((index, piece));
            rest = tail;
        }
        let outcome = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            self.pool.install(|| {
                pieces
                    .into_par_iter()
                    .map(|(index, piece)| {
                        let start = Instant::now();
                        let worker = rayon::current_thread_index().unwrap_or(0);
                        job.run(piece, batch_range(n, count, index).start)
                            .map(|()| (worker, start.elapsed()))
                            .map_err(|fault| BackendError::Fault {
                                worker,
                                batch: index,
                                fault,
                            })
                    })
                    .collect::<Result<Vec<_>, _>>()
            })
        }));
        let done = match outcome {
            Ok(result) => result?,
            Err(payload) => {
                let message = payload
                    .downcast_ref::<&str>()
                    .map(|s| s.to_string())
                    .or_else(|| payload.downcast_ref::<String>().cloned())
                    .unwrap_or_default();
                // rayon re-raises a task's panic on the caller without saying which task.
                return Err(BackendError::Panic {
                    worker: usize::MAX,
                    batch: usize::MAX,
                    message,
                });
            }
        };
        let mut busy = vec![Duration::ZERO; workers];
        for (worker, time) in done {
            busy[worker.min(workers - 1)] += time;
        }
        Ok(PhaseTiming {
            busy,
            ..PhaseTiming::default()
        })
    }
}
