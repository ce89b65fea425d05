//! Peers that the caller's own thread runs, inside [`Mesh::recv`](super::Mesh::recv), between
//! looking for what the other threads or ranks send.
//!
//! A mesh whose caller only waited would add a thread to every step's hand-offs: the caller
//! sends each peer its message, then sleeps until the reports come back, and on a machine with
//! as many cores as peers that extra thread's wake-ups are on the critical path. Hosting some
//! peers on the caller's thread removes them: its messages to those peers are function calls,
//! their reports never cross a thread, and the transport needs no more threads than cores.

use super::{Outbox, Peer, Silence, deliver};
use std::collections::VecDeque;

pub(super) struct Host<P: Peer> {
    /// By peer index: the peers hosted here (`None` elsewhere, or once one has panicked).
    peers: Vec<Option<P>>,
    hosted: Vec<bool>,
    /// Messages for hosted peers, in the order they came.
    inbox: VecDeque<(usize, P::Message)>,
    /// Reports waiting for the caller.
    pub reports: VecDeque<P::Report>,
    out: Outbox<P::Message, P::Report>,
}

impl<P: Peer> Host<P> {
    /// Hosts the peers that `peers` (indexed by peer) holds.
    pub fn new(peers: Vec<Option<P>>) -> Self {
        Self {
            hosted: peers.iter().map(Option::is_some).collect(),
            peers,
            inbox: VecDeque::new(),
            reports: VecDeque::new(),
            out: Outbox::default(),
        }
    }

    pub fn hosts(&self, peer: usize) -> bool {
        self.hosted.get(peer).copied().unwrap_or(false)
    }

    /// Queues a message for hosted peer `peer`.
    pub fn post(&mut self, peer: usize, message: P::Message) {
        self.inbox.push_back((peer, message));
    }

    /// Runs the next queued message, if there is one: what its peer sends to hosted peers is
    /// queued here, its reports kept for the caller, and messages for the others handed to
    /// `elsewhere`. Returns whether it ran one.
    pub fn run_next(
        &mut self,
        mut elsewhere: impl FnMut(usize, P::Message) -> Result<(), Silence>,
    ) -> Result<bool, Silence> {
        let Some((to, message)) = self.inbox.pop_front() else {
            return Ok(false);
        };
        // A peer that panicked takes no more messages.
        let Some(peer) = self.peers[to].as_mut() else {
            return Ok(true);
        };
        if !deliver(peer, message, &mut self.out) {
            self.peers[to] = None;
        }
        for (next, message) in self.out.to_peers.drain(..) {
            if self.hosted[next] {
                self.inbox.push_back((next, message));
            } else {
                elsewhere(next, message)?;
            }
        }
        self.reports.extend(self.out.to_caller.drain(..));
        Ok(true)
    }
}
