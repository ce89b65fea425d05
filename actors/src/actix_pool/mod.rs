//! The coordinator/worker protocol on actix: a `Coordinator` actor on the system arbiter and one
//! `Worker` actor on an `Arbiter` (a thread with its own event loop) each.
//!
//! Two ways to give each worker a thread, both measured in REPORT.md:
//! - [`Placement::Arbiters`]: one `Arbiter` (a thread with its own event loop) per worker, each
//!   with its own mailbox, so batch `i` goes to worker `i mod K`;
//! - [`Placement::SyncArbiter`]: one `SyncArbiter` of K threads serving one shared mailbox:
//!   whichever thread is free takes the next batch, so placement is the scheduler's.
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

struct Worker<T, S, E, R> {
    index: usize,
    work: WorkFn<T, S, E, R>,
}

impl<T: Send + 'static, S: Send + 'static, E: Send + 'static, R: Send + 'static> Actor
    for Worker<T, S, E, R>
{
    type Context = Context<Self>;
}

struct Work<T, S, E, R> {
    batch: Batch<T>,
    shared: S,
    sent_at: Instant,
    msg: u64,
    answer: PhantomData<fn() -> (E, R)>,
}

impl<T: Send + 'static, S: Send + 'static, E: Send + 'static, R: Send + 'static> Message
    for Work<T, S, E, R>
{
    type Result = Done<T, E, R>;
}

impl<T, S, E, R> Work<T, S, E, R> {
    /// Runs this message's batch as worker `index`: what both kinds of worker actor do.
    fn run(self, index: usize, work: &WorkFn<T, S, E, R>) -> MessageResult<Self>
    where
        Self: Message<Result = Done<T, E, R>>,
    {
        MessageResult(execute(
            index,
            work,
            self.batch,
            self.shared,
            self.sent_at,
            self.msg,
        ))
    }
}

impl<T: Send + 'static, S: Send + 'static, E: Send + 'static, R: Send + 'static>
    Handler<Work<T, S, E, R>> for Worker<T, S, E, R>
{
    type Result = MessageResult<Work<T, S, E, R>>;

    fn handle(&mut self, msg: Work<T, S, E, R>, _: &mut Self::Context) -> Self::Result {
        msg.run(self.index, &self.work)
    }
}

/// A worker on a `SyncArbiter` thread; its index is the order in which its thread started.
struct SyncWorker<T, S, E, R> {
    index: usize,
    work: WorkFn<T, S, E, R>,
    /// Held while the thread runs (see [`ActixPool::drop`]).
    _alive: std::sync::Arc<()>,
}

impl<T: Send + 'static, S: Send + 'static, E: Send + 'static, R: Send + 'static> Actor
    for SyncWorker<T, S, E, R>
{
    type Context = SyncContext<Self>;
}

impl<T: Send + 'static, S: Send + 'static, E: Send + 'static, R: Send + 'static>
    Handler<Work<T, S, E, R>> for SyncWorker<T, S, E, R>
{
    type Result = MessageResult<Work<T, S, E, R>>;

    fn handle(&mut self, msg: Work<T, S, E, R>, _: &mut Self::Context) -> Self::Result {
        msg.run(self.index, &self.work)
    }
}

/// Where the coordinator's messages go.
enum Workers<T: Send + 'static, S: Send + 'static, E: Send + 'static, R: Send + 'static> {
    Arbiters(Vec<Addr<Worker<T, S, E, R>>>),
    Sync(Addr<SyncWorker<T, S, E, R>>),
}

/// How the actix pool gives its workers threads.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Placement {
    /// One arbiter per worker; batch `i` to worker `i mod K`.
    Arbiters,
    /// One `SyncArbiter` of K threads and one shared mailbox.
    SyncArbiter,
}

type Reply<T, E, R> =
    std::pin::Pin<Box<dyn std::future::Future<Output = Result<Done<T, E, R>, MailboxError>>>>;

impl<T: Send + 'static, S: Send + 'static, E: Send + 'static, R: Send + 'static>
    Workers<T, S, E, R>
{
    fn send(&self, worker: usize, work: Work<T, S, E, R>) -> Reply<T, E, R> {
        match self {
            Workers::Arbiters(addrs) => Box::pin(addrs[worker].send(work)),
            Workers::Sync(addr) => Box::pin(addr.send(work)),
        }
    }
}

struct Coordinator<T: Send + 'static, S: Send + 'static, E: Send + 'static, R: Send + 'static> {
    workers: Workers<T, S, E, R>,
    count: usize,
    share: ShareFn<S>,
    /// Phases run so far, for message ids.
    phases: u64,
}

impl<T: Send + 'static, S: Send + 'static, E: Send + 'static, R: Send + 'static> Actor
    for Coordinator<T, S, E, R>
{
    type Context = Context<Self>;
}

struct Scatter<T, S, E, R> {
    batches: Vec<Batch<T>>,
    shared: S,
    answer: PhantomData<fn() -> (E, R)>,
}

impl<T: Send + 'static, S: Send + 'static, E: Send + 'static, R: Send + 'static> Message
    for Scatter<T, S, E, R>
{
    type Result = Result<Gathered<T, R>, Failure<E>>;
}

impl<T: Send + 'static, S: Send + 'static, E: Send + 'static, R: Send + 'static>
    Handler<Scatter<T, S, E, R>> for Coordinator<T, S, E, R>
{
    type Result = ResponseFuture<Result<Gathered<T, R>, Failure<E>>>;

    fn handle(&mut self, msg: Scatter<T, S, E, R>, _: &mut Self::Context) -> Self::Result {
        let k = self.count;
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
            requests.push((worker, self.workers.send(worker, work)));
        }
        drop(msg.shared);
        Box::pin(async move {
            // Awaited together, so each answer is stamped as it arrives, not when the answers
            // before it in batch order are in.
            let answers = futures::future::join_all(requests.into_iter().map(
                |(worker, request)| async move {
                    request
                        .await
                        .map(Done::received)
                        .map_err(|e| Failure::Lost {
                            worker,
                            detail: e.to_string(),
                        })
                },
            ))
            .await;
            gather(answers.into_iter().collect::<Result<Vec<_>, _>>()?)
        })
    }
}

pub struct ActixPool<
    T: Send + 'static,
    S: Send + 'static,
    E: Send + 'static,
    R: Send + 'static = (),
> {
    coordinator: Addr<Coordinator<T, S, E, R>>,
    system: System,
    thread: Option<JoinHandle<()>>,
    workers: usize,
    /// A `SyncArbiter` does not hand out its threads' join handles; each of its workers holds a
    /// clone of this token until its thread ends, so the count tells when they all have.
    sync_threads: Option<std::sync::Arc<()>>,
}

impl<T: Send + 'static, S: Send + 'static, E: Send + 'static, R: Send + 'static>
    ActixPool<T, S, E, R>
{
    /// Starts an actix system on its own thread with `workers` arbiters (at least one).
    pub fn new(
        workers: usize,
        work: WorkFn<T, S, E, R>,
        share: ShareFn<S>,
    ) -> std::io::Result<Self> {
        Self::with_placement(workers, work, share, Placement::Arbiters)
    }

    /// Starts an actix system with `workers` worker threads placed as `placement` says.
    pub fn with_placement(
        workers: usize,
        work: WorkFn<T, S, E, R>,
        share: ShareFn<S>,
        placement: Placement,
    ) -> std::io::Result<Self> {
        let workers = workers.max(1);
        let sync_threads = (placement == Placement::SyncArbiter).then(|| std::sync::Arc::new(()));
        let alive = sync_threads.clone().unwrap_or_default();
        let arbiters = match placement {
            Placement::Arbiters => workers,
            Placement::SyncArbiter => 0,
        };
        let (coordinator, system, thread) =
            crate::actix_system::spawn("sph2d-actix", arbiters, move |arbiters| {
                let targets = match placement {
                    Placement::Arbiters => Workers::Arbiters(
                        arbiters
                            .iter()
                            .enumerate()
                            .map(|(index, arbiter)| {
                                let work = work.clone();
                                Worker::start_in_arbiter(&arbiter.handle(), move |_| Worker {
                                    index,
                                    work,
                                })
                            })
                            .collect(),
                    ),
                    Placement::SyncArbiter => {
                        let next = std::sync::atomic::AtomicUsize::new(0);
                        Workers::Sync(SyncArbiter::start(workers, move || SyncWorker {
                            index: next.fetch_add(1, std::sync::atomic::Ordering::Relaxed),
                            work: work.clone(),
                            _alive: alive.clone(),
                        }))
                    }
                };
                Coordinator {
                    workers: targets,
                    count: workers,
                    share,
                    phases: 0,
                }
                .start()
            })?;
        Ok(Self {
            coordinator,
            system,
            thread: Some(thread),
            workers,
            sync_threads,
        })
    }
}

impl<T: Send + 'static, S: Send + 'static, E: Send + 'static, R: Send + 'static>
    ForkJoin<T, S, E, R> for ActixPool<T, S, E, R>
{
    fn workers(&self) -> usize {
        self.workers
    }

    fn scatter_gather(
        &mut self,
        batches: Vec<Batch<T>>,
        shared: S,
    ) -> Result<Gathered<T, R>, Failure<E>> {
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

impl<T: Send + 'static, S: Send + 'static, E: Send + 'static, R: Send + 'static> Drop
    for ActixPool<T, S, E, R>
{
    /// Stops the system, then every arbiter, and joins all their threads. (A `SyncArbiter`'s
    /// threads end when the system stops and their mailbox closes.)
    fn drop(&mut self) {
        self.system.stop();
        if let Some(thread) = self.thread.take() {
            let _ = thread.join();
        }
        if let Some(alive) = &self.sync_threads {
            // The coordinator (and its address of the SyncArbiter) went with the system; the
            // sync threads see their mailbox close and end. Wait for that, boundedly.
            let deadline = Instant::now() + std::time::Duration::from_secs(2);
            while std::sync::Arc::strong_count(alive) > 1 && Instant::now() < deadline {
                std::thread::sleep(std::time::Duration::from_millis(1));
            }
        }
    }
}
