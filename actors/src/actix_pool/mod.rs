//! The coordinator/worker protocol on actix: a `Coordinator` actor on the system arbiter and one
//! `Worker` actor on an `Arbiter` (a thread with its own event loop) each.
//!
//! Arbiters rather than a `SyncArbiter`: a `SyncArbiter` serves all its actors from one shared
//! queue, so a message cannot be addressed to worker `i`, and batch-to-worker placement (which the
//! per-worker counters report) would be up to the scheduler.
//!
//! The caller's thread is outside the actor system: it sends the coordinator one `Scatter`
//! message per phase and blocks on the answer.

use crate::{
    Batch, Done, Failure, ForkJoin, Gathered, ShareFn, WorkFn, execute, gather, message_id,
};
use actix::prelude::*;
use std::marker::PhantomData;
use std::thread::JoinHandle;
use std::time::Instant;

#[cfg(test)]
mod test;

struct Worker<T, S, E> {
    index: usize,
    work: WorkFn<T, S, E>,
}

impl<T: Send + 'static, S: Send + 'static, E: Send + 'static> Actor for Worker<T, S, E> {
    type Context = Context<Self>;
}

struct Work<T, S, E> {
    batch: Batch<T>,
    shared: S,
    sent_at: Instant,
    msg: u64,
    answer: PhantomData<fn() -> E>,
}

impl<T: Send + 'static, S: Send + 'static, E: Send + 'static> Message for Work<T, S, E> {
    type Result = Done<T, E>;
}

impl<T: Send + 'static, S: Send + 'static, E: Send + 'static> Handler<Work<T, S, E>>
    for Worker<T, S, E>
{
    type Result = MessageResult<Work<T, S, E>>;

    fn handle(&mut self, msg: Work<T, S, E>, _: &mut Self::Context) -> Self::Result {
        MessageResult(execute(
            self.index,
            &self.work,
            msg.batch,
            msg.shared,
            msg.sent_at,
            msg.msg,
        ))
    }
}

struct Coordinator<T: Send + 'static, S: Send + 'static, E: Send + 'static> {
    workers: Vec<Addr<Worker<T, S, E>>>,
    share: ShareFn<S>,
    /// Phases run so far, for message ids.
    phases: u64,
}

impl<T: Send + 'static, S: Send + 'static, E: Send + 'static> Actor for Coordinator<T, S, E> {
    type Context = Context<Self>;
}

struct Scatter<T, S, E> {
    batches: Vec<Batch<T>>,
    shared: S,
    answer: PhantomData<fn() -> E>,
}

impl<T: Send + 'static, S: Send + 'static, E: Send + 'static> Message for Scatter<T, S, E> {
    type Result = Result<Gathered<T>, Failure<E>>;
}

impl<T: Send + 'static, S: Send + 'static, E: Send + 'static> Handler<Scatter<T, S, E>>
    for Coordinator<T, S, E>
{
    type Result = ResponseFuture<Result<Gathered<T>, Failure<E>>>;

    fn handle(&mut self, msg: Scatter<T, S, E>, _: &mut Self::Context) -> Self::Result {
        let k = self.workers.len();
        self.phases += 1;
        let mut requests = Vec::with_capacity(msg.batches.len());
        for batch in msg.batches {
            let worker = batch.index % k;
            let id = message_id(self.phases, batch.index);
            tracing::info!(msg = id, kind = "send", worker);
            let work = Work {
                batch,
                shared: (self.share)(&msg.shared),
                sent_at: Instant::now(),
                msg: id,
                answer: PhantomData,
            };
            requests.push((worker, self.workers[worker].send(work)));
        }
        drop(msg.shared);
        Box::pin(async move {
            let mut answers = Vec::with_capacity(requests.len());
            for (worker, request) in requests {
                answers.push(request.await.map_err(|e| Failure::Lost {
                    worker,
                    detail: e.to_string(),
                })?);
            }
            gather(answers)
        })
    }
}

pub struct ActixPool<T: Send + 'static, S: Send + 'static, E: Send + 'static> {
    coordinator: Addr<Coordinator<T, S, E>>,
    system: System,
    thread: Option<JoinHandle<()>>,
    workers: usize,
}

impl<T: Send + 'static, S: Send + 'static, E: Send + 'static> ActixPool<T, S, E> {
    /// Starts an actix system on its own thread with `workers` arbiters (at least one).
    pub fn new(workers: usize, work: WorkFn<T, S, E>, share: ShareFn<S>) -> std::io::Result<Self> {
        let workers = workers.max(1);
        let (tx, rx) = std::sync::mpsc::channel();
        let thread = std::thread::Builder::new()
            .name("sph2d-actix".into())
            .spawn(move || {
                let system = System::new();
                let arbiters: Vec<Arbiter> = (0..workers).map(|_| Arbiter::new()).collect();
                let coordinator = system.block_on(async {
                    let addrs = arbiters
                        .iter()
                        .enumerate()
                        .map(|(index, arbiter)| {
                            let work = work.clone();
                            Worker::start_in_arbiter(&arbiter.handle(), move |_| Worker {
                                index,
                                work,
                            })
                        })
                        .collect();
                    Coordinator {
                        workers: addrs,
                        share,
                        phases: 0,
                    }
                    .start()
                });
                let _ = tx.send((coordinator, System::current()));
                let _ = system.run();
                for arbiter in &arbiters {
                    arbiter.stop();
                }
                for arbiter in arbiters {
                    let _ = arbiter.join();
                }
            })?;
        let (coordinator, system) = rx
            .recv()
            .map_err(|_| std::io::Error::other("the actix system thread did not start"))?;
        Ok(Self {
            coordinator,
            system,
            thread: Some(thread),
            workers,
        })
    }
}

impl<T: Send + 'static, S: Send + 'static, E: Send + 'static> ForkJoin<T, S, E>
    for ActixPool<T, S, E>
{
    fn workers(&self) -> usize {
        self.workers
    }

    fn scatter_gather(
        &mut self,
        batches: Vec<Batch<T>>,
        shared: S,
    ) -> Result<Gathered<T>, Failure<E>> {
        let scatter = Scatter {
            batches,
            shared,
            answer: PhantomData,
        };
        futures::executor::block_on(self.coordinator.send(scatter)).map_err(|e| Failure::Lost {
            worker: 0,
            detail: format!("the coordinator: {e}"),
        })?
    }
}

impl<T: Send + 'static, S: Send + 'static, E: Send + 'static> Drop for ActixPool<T, S, E> {
    /// Stops the system, then every arbiter, and joins all their threads.
    fn drop(&mut self) {
        self.system.stop();
        if let Some(thread) = self.thread.take() {
            let _ = thread.join();
        }
    }
}
