//! The coordinator/worker protocol on plain OS threads: each worker owns a crossbeam-channel
//! mailbox; all workers answer on one reply channel to the coordinator, which is the thread that
//! calls [`ForkJoin::scatter_gather`].

use crate::{
    Batch, Done, Failure, ForkJoin, Gathered, ShareFn, WorkFn, execute, gather, message_id,
};
use crossbeam_channel::{Receiver, RecvTimeoutError, Sender, unbounded};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

#[cfg(test)]
mod test;

struct Work<T, S> {
    batch: Batch<T>,
    shared: S,
    sent_at: Instant,
    msg: u64,
}

pub struct ChannelPool<T, S, E, R = ()> {
    mailboxes: Vec<Sender<Work<T, S>>>,
    replies: Receiver<Done<T, E, R>>,
    threads: Vec<JoinHandle<()>>,
    share: ShareFn<S>,
    /// Phases run so far, for message ids.
    phases: u64,
}

/// How often the coordinator, while waiting, checks that the workers it waits on are alive.
const LIVENESS_CHECK: Duration = Duration::from_millis(200);

impl<T: Send + 'static, S: Send + 'static, E: Send + 'static, R: Send + 'static>
    ChannelPool<T, S, E, R>
{
    /// Starts `workers` threads (at least one).
    pub fn new(
        workers: usize,
        work: WorkFn<T, S, E, R>,
        share: ShareFn<S>,
    ) -> std::io::Result<Self> {
        let (reply_tx, replies) = unbounded();
        let mut mailboxes = Vec::new();
        let mut threads = Vec::new();
        for index in 0..workers.max(1) {
            let (tx, rx) = unbounded::<Work<T, S>>();
            let (reply_tx, work) = (reply_tx.clone(), work.clone());
            threads.push(
                std::thread::Builder::new()
                    .name(format!("sph2d-worker-{index}"))
                    .spawn(move || {
                        for msg in rx {
                            let done =
                                execute(index, &work, msg.batch, msg.shared, msg.sent_at, msg.msg);
                            if reply_tx.send(done).is_err() {
                                break;
                            }
                        }
                    })?,
            );
            mailboxes.push(tx);
        }
        Ok(Self {
            mailboxes,
            replies,
            threads,
            share,
            phases: 0,
        })
    }
}

impl<T: Send + 'static, S: Send + 'static, E: Send + 'static, R: Send + 'static>
    ForkJoin<T, S, E, R> for ChannelPool<T, S, E, R>
{
    fn workers(&self) -> usize {
        self.mailboxes.len()
    }

    fn scatter_gather(
        &mut self,
        batches: Vec<Batch<T>>,
        shared: S,
    ) -> Result<Gathered<T, R>, Failure<E>> {
        let k = self.mailboxes.len();
        let expected = batches.len();
        let mut outstanding = vec![0usize; k];
        self.phases += 1;
        for batch in batches {
            let worker = batch.index % k;
            let msg = message_id(self.phases, batch.index);
            tracing::info!(msg, kind = "send", worker);
            let work = Work {
                batch,
                shared: (self.share)(&shared),
                sent_at: Instant::now(),
                msg,
            };
            self.mailboxes[worker]
                .send(work)
                .map_err(|_| Failure::Lost {
                    worker,
                    detail: "its mailbox is closed".into(),
                })?;
            outstanding[worker] += 1;
        }
        drop(shared);
        let mut answers = Vec::with_capacity(expected);
        while answers.len() < expected {
            match self.replies.recv_timeout(LIVENESS_CHECK) {
                Ok(done) => {
                    outstanding[done.report.worker] -= 1;
                    answers.push(done.received());
                }
                Err(RecvTimeoutError::Timeout) => {
                    // A worker thread that ended with work outstanding will never answer.
                    if let Some(worker) =
                        (0..k).find(|&w| outstanding[w] > 0 && self.threads[w].is_finished())
                    {
                        return Err(Failure::Lost {
                            worker,
                            detail: "its thread ended with work outstanding".into(),
                        });
                    }
                }
                Err(RecvTimeoutError::Disconnected) => {
                    let worker = (0..k).find(|&w| outstanding[w] > 0).unwrap_or(0);
                    return Err(Failure::Lost {
                        worker,
                        detail: "every worker thread has ended".into(),
                    });
                }
            }
        }
        gather(answers)
    }
}

impl<T, S, E, R> Drop for ChannelPool<T, S, E, R> {
    /// Closes every mailbox, which ends the workers' loops, and joins every thread.
    fn drop(&mut self) {
        self.mailboxes.clear();
        for thread in self.threads.drain(..) {
            let _ = thread.join();
        }
    }
}
