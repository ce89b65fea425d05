//! A message-passing fork-join runtime: the Rust counterpart of Pony's `fork_join` library.
//!
//! A coordinator splits the work into [`Batch`]es and sends each worker a message that carries
//! its batch **by value** (an owned `Vec`, moved: Pony's `iso`) and a shared, read-only input
//! `S` (typically a struct of `Arc`s: Pony's `val`, shared for the price of a reference count).
//! The workers run one work function on their batch and send it back; the coordinator gathers
//! every reply before it returns. Nothing here knows about the work itself.
//!
//! Two runtimes speak the same protocol, so the framework's own cost shows as their difference:
//! - [`ActixPool`]: a `Coordinator` actor and one `Worker` actor per `Arbiter` (thread), on actix;
//! - [`ChannelPool`]: the same roles on plain OS threads with crossbeam-channel mailboxes.
//!
//! See `README.md` in this crate for the protocol, the ownership rules and shutdown.

#![forbid(unsafe_code)]

mod actix_pool;
mod actix_system;
mod channel_pool;
pub mod mesh;
mod unwind;

pub use actix_pool::{ActixPool, Placement};
pub use channel_pool::ChannelPool;
/// Runs a closure, turning a panic into its message: for callers that run work on threads of
/// their own (a rayon pool) and want the same answer as the actors give.
pub use unwind::catch as catch_panic;

use std::sync::Arc;
use std::time::{Duration, Instant};

/// A contiguous piece of the work: `items` stand for `first..first + items.len()` of the whole.
#[derive(Debug, Clone, PartialEq)]
pub struct Batch<T> {
    /// Position of this batch among the phase's batches; batch `i` goes to worker `i mod K`.
    pub index: usize,
    pub first: usize,
    pub items: Vec<T>,
}

/// What a worker runs on each batch, given the shared input; what it returns (`R`, a tally of
/// the batch say) comes back beside the batch.
pub type WorkFn<T, S, E, R = ()> = Arc<dyn Fn(&S, &mut Batch<T>) -> Result<R, E> + Send + Sync>;

/// How the coordinator hands the shared input to each worker: a reference-count increment for
/// `Arc`s, or a deep copy to reproduce a runtime that cannot share.
pub type ShareFn<S> = Arc<dyn Fn(&S) -> S + Send + Sync>;

/// What one worker did with one batch.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WorkReport {
    pub worker: usize,
    pub batch: usize,
    /// Time inside the work function.
    pub busy: Duration,
    /// From the coordinator sending the message to the worker starting on it.
    pub queued: Duration,
    /// From the worker finishing to the coordinator having the reply.
    pub reply: Duration,
}

/// The batches of one phase, back in index order, with a report per batch.
#[derive(Debug)]
pub struct Gathered<T, R = ()> {
    pub batches: Vec<Batch<T>>,
    pub reports: Vec<WorkReport>,
    /// What the work function returned for each batch, in the same order.
    pub results: Vec<R>,
}

/// Why a phase did not complete. Always names the worker.
#[derive(Debug, thiserror::Error, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum Failure<E> {
    #[error("worker {worker} failed on batch {batch}: {error}")]
    Failed {
        worker: usize,
        batch: usize,
        error: E,
    },
    #[error("worker {worker} panicked on batch {batch}: {message}")]
    Panicked {
        worker: usize,
        batch: usize,
        message: String,
    },
    #[error("worker {worker} stopped answering: {detail}")]
    Lost { worker: usize, detail: String },
}

impl<E> Failure<E> {
    /// The worker the failure names.
    pub fn worker(&self) -> usize {
        match self {
            Failure::Failed { worker, .. }
            | Failure::Panicked { worker, .. }
            | Failure::Lost { worker, .. } => *worker,
        }
    }
}

/// A runtime that scatters batches to its workers and gathers them back.
pub trait ForkJoin<T, S, E, R = ()>: Send {
    fn workers(&self) -> usize;

    /// Sends every batch with its share of `shared`, waits for all of them, and returns them in
    /// index order. On failure, the failure of the lowest batch index is returned.
    fn scatter_gather(
        &mut self,
        batches: Vec<Batch<T>>,
        shared: S,
    ) -> Result<Gathered<T, R>, Failure<E>>;
}

/// One worker's answer for one batch.
struct Done<T, E, R> {
    /// The message id (see [`message_id`]), for tracing.
    msg: u64,
    batch: Batch<T>,
    outcome: Result<R, Outcome<E>>,
    report: WorkReport,
    finished_at: Instant,
    /// When the coordinator had this answer: stamped by it as each one arrives, so a worker that
    /// finishes early is not charged the time the coordinator then waits for a slower one.
    received_at: Instant,
}

enum Outcome<E> {
    Failed(E),
    Panicked(String),
}

/// Runs the work function on one batch inside a worker: catches a panic, times the work, and
/// drops the worker's share of the input *before* the reply is sent, so that by the time the
/// coordinator has gathered every reply it holds the only reference again.
fn execute<T, S, E, R>(
    worker: usize,
    work: &WorkFn<T, S, E, R>,
    mut batch: Batch<T>,
    shared: S,
    sent_at: Instant,
    msg: u64,
) -> Done<T, E, R> {
    let _span = tracing::info_span!("work", worker, batch = batch.index).entered();
    tracing::info!(msg, kind = "receive");
    let started = Instant::now();
    let outcome = unwind::catch(|| work(&shared, &mut batch)).map_or_else(
        |message| Err(Outcome::Panicked(message)),
        |result| result.map_err(Outcome::Failed),
    );
    drop(shared);
    tracing::info!(msg, kind = "reply");
    let finished_at = Instant::now();
    Done {
        msg,
        report: WorkReport {
            worker,
            batch: batch.index,
            busy: finished_at - started,
            queued: started - sent_at,
            reply: Duration::ZERO,
        },
        batch,
        outcome,
        finished_at,
        received_at: finished_at,
    }
}

impl<T, E, R> Done<T, E, R> {
    /// Stamps the answer's arrival at the coordinator.
    fn received(mut self) -> Self {
        self.received_at = Instant::now();
        self
    }
}

/// A message's id for traces: the pool's phase counter and the batch index. A send and its
/// receive, a reply and its gathering carry the same id, so a trace can draw the arrow between.
fn message_id(phase: u64, batch: usize) -> u64 {
    (phase << 20) | (batch as u64 & 0xF_FFFF)
}

/// Puts the answers of one phase back in batch order, or returns the lowest batch's failure.
fn gather<T, E, R>(mut answers: Vec<Done<T, E, R>>) -> Result<Gathered<T, R>, Failure<E>> {
    answers.sort_by_key(|d| d.batch.index);
    for done in &answers {
        tracing::info!(msg = done.msg, kind = "gathered");
    }
    let mut batches = Vec::with_capacity(answers.len());
    let mut reports = Vec::with_capacity(answers.len());
    let mut results = Vec::with_capacity(answers.len());
    for done in answers {
        let (worker, batch) = (done.report.worker, done.batch.index);
        match done.outcome {
            Ok(result) => results.push(result),
            Err(Outcome::Failed(error)) => {
                return Err(Failure::Failed {
                    worker,
                    batch,
                    error,
                });
            }
            Err(Outcome::Panicked(message)) => {
                return Err(Failure::Panicked {
                    worker,
                    batch,
                    message,
                });
            }
        }
        reports.push(WorkReport {
            reply: done.received_at.saturating_duration_since(done.finished_at),
            ..done.report
        });
        batches.push(done.batch);
    }
    Ok(Gathered {
        batches,
        reports,
        results,
    })
}

#[cfg(test)]
mod test;
