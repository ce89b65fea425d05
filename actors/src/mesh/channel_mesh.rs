//! The mesh on plain threads: peers spread over a number of threads, a crossbeam-channel mailbox
//! per thread (a message names its peer), one report channel. Peer `d` runs on thread
//! `d mod threads`; since a peer never waits inside a handler, one thread serves many.

use super::{Mesh, Outbox, Peer, Silence, deliver};
use crossbeam_channel::{Receiver, RecvTimeoutError, Sender, unbounded};
use std::thread::JoinHandle;
use std::time::Duration;

enum Envelope<M> {
    /// A message for the peer of this index.
    Message(usize, M),
    Stop,
}

pub struct ChannelMesh<M, R> {
    mailboxes: Vec<Sender<Envelope<M>>>,
    peers: usize,
    reports: Receiver<R>,
    threads: Vec<JoinHandle<()>>,
}

impl<M: Send + 'static, R: Send + 'static> ChannelMesh<M, R> {
    /// Starts `threads` threads (at most one per peer) for `peers`.
    pub fn new<P: Peer<Message = M, Report = R>>(
        peers: Vec<P>,
        threads: usize,
    ) -> std::io::Result<Self> {
        let count = peers.len();
        let t = threads.clamp(1, count.max(1));
        let (report_tx, reports) = unbounded();
        let (senders, receivers): (Vec<_>, Vec<_>) =
            (0..t).map(|_| unbounded::<Envelope<M>>()).unzip();
        // Thread `i` holds peers i, i + t, i + 2t, …: peer d is its (d / t)-th.
        let mut served: Vec<Vec<Option<P>>> = (0..t).map(|_| Vec::new()).collect();
        for (d, peer) in peers.into_iter().enumerate() {
            served[d % t].push(Some(peer));
        }
        let mut handles = Vec::with_capacity(t);
        for (index, (mut mine, inbox)) in served.into_iter().zip(receivers).enumerate() {
            let (others, report_tx) = (senders.clone(), report_tx.clone());
            handles.push(
                std::thread::Builder::new()
                    .name(format!("sph2d-mesh-{index}"))
                    .spawn(move || {
                        let mut out = Outbox::default();
                        for envelope in inbox {
                            let Envelope::Message(to, message) = envelope else {
                                break;
                            };
                            // A peer that panicked takes no more messages.
                            let Some(peer) = mine[to / t].as_mut() else {
                                continue;
                            };
                            if !deliver(peer, message, &mut out) {
                                mine[to / t] = None;
                            }
                            for (next, m) in out.to_peers.drain(..) {
                                let _ = others[next % t].send(Envelope::Message(next, m));
                            }
                            for r in out.to_caller.drain(..) {
                                let _ = report_tx.send(r);
                            }
                        }
                    })?,
            );
        }
        Ok(Self {
            mailboxes: senders,
            peers: count,
            reports,
            threads: handles,
        })
    }
}

impl<M: Send + 'static, R: Send + 'static> Mesh<M, R> for ChannelMesh<M, R> {
    fn peers(&self) -> usize {
        self.peers
    }

    fn send(&self, peer: usize, message: M) -> Result<(), Silence> {
        let t = peer % self.mailboxes.len();
        if self.threads[t].is_finished() {
            return Err(Silence::Lost {
                peer,
                detail: "its thread has ended".into(),
            });
        }
        self.mailboxes[t]
            .send(Envelope::Message(peer, message))
            .map_err(|_| Silence::Lost {
                peer,
                detail: "its mailbox is closed".into(),
            })
    }

    fn recv(&self, timeout: Duration) -> Result<R, Silence> {
        match self.reports.recv_timeout(timeout) {
            Ok(report) => Ok(report),
            Err(RecvTimeoutError::Timeout) => {
                match self.threads.iter().position(|t| t.is_finished()) {
                    Some(peer) => Err(Silence::Lost {
                        peer,
                        detail: "its thread has ended".into(),
                    }),
                    None => Err(Silence::Timeout),
                }
            }
            Err(RecvTimeoutError::Disconnected) => Err(Silence::Lost {
                peer: 0,
                detail: "every peer thread has ended".into(),
            }),
        }
    }
}

impl<M, R> Drop for ChannelMesh<M, R> {
    /// Tells every thread to stop, and joins it.
    fn drop(&mut self) {
        for mailbox in &self.mailboxes {
            let _ = mailbox.send(Envelope::Stop);
        }
        for thread in self.threads.drain(..) {
            let _ = thread.join();
        }
    }
}
