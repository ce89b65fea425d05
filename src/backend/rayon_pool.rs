use super::{Backend, BackendError, PhaseJob, PhaseTiming, batch_range};
use crate::particle::Particle;
use crate::program::Reduction;
use crate::stats::WorkerCounters;
use rayon::prelude::*;
use std::time::Instant;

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
    ) -> Result<(PhaseTiming, Reduction), BackendError> {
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
        let done = self.pool.install(|| {
            pieces
                .into_par_iter()
                .map(|(index, piece)| {
                    let start = Instant::now();
                    let worker = rayon::current_thread_index().unwrap_or(0);
                    let first = batch_range(n, count, index).start;
                    // Caught here, not on the caller, so the error can name the worker.
                    match actors::catch_panic(|| job.run(piece, first)) {
                        Ok(Ok(reduction)) => Ok((worker, start.elapsed(), reduction)),
                        Ok(Err(error)) => Err(BackendError::Failed {
                            worker,
                            batch: index,
                            error,
                        }),
                        Err(message) => Err(BackendError::Panicked {
                            worker,
                            batch: index,
                            message,
                        }),
                    }
                })
                .collect::<Result<Vec<_>, _>>()
        })?;
        let mut timings = vec![WorkerCounters::default(); workers];
        let mut reduction = Reduction::default();
        for (worker, time, part) in done {
            timings[worker.min(workers - 1)].busy += time;
            reduction.merge(&part);
        }
        let timing = PhaseTiming {
            workers: timings,
            ..PhaseTiming::default()
        };
        Ok((timing, reduction))
    }
}
