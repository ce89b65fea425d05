//! The mesh on plain threads: a crossbeam-channel mailbox per peer, one report channel.

use super::{Mesh, Outbox, Peer, Silence, deliver};
use crossbeam_channel::{Receiver, RecvTimeoutError, Sender, unbounded};
use std::thread::JoinHandle;
use std::time::Duration;

enum Envelope<M> {
    Message(M),
    Stop,
}

pub struct ChannelMesh<M, R> {
    mailboxes: Vec<Sender<Envelope<M>>>,
    reports: Receiver<R>,
    threads: Vec<JoinHandle<()>>,
}

impl<M: Send + 'static, R: Send + 'static> ChannelMesh<M, R> {
    /// Starts one thread per peer.
    pub fn new<P: Peer<Message = M, Report = R>>(peers: Vec<P>) -> std::io::Result<Self> {
        let (report_tx, reports) = unbounded();
        let (senders, receivers): (Vec<_>, Vec<_>) =
            (0..peers.len()).map(|_| unbounded::<Envelope<M>>()).unzip();
        let mut threads = Vec::with_capacity(peers.len());
        for (index, (mut peer, inbox)) in peers.into_iter().zip(receivers).enumerate() {
            let (others, report_tx) = (senders.clone(), report_tx.clone());
            threads.push(
                std::thread::Builder::new()
                    .name(format!("sph2d-peer-{index}"))
                    .spawn(move || {
                        let mut out = Outbox::default();
                        for envelope in inbox {
                            let Envelope::Message(message) = envelope else {
                                break;
                            };
                            let alive = deliver(&mut peer, message, &mut out);
                            for (to, m) in out.to_peers.drain(..) {
                                let _ = others[to].send(Envelope::Message(m));
                            }
                            for r in out.to_caller.drain(..) {
                                let _ = report_tx.send(r);
                            }
                            if !alive {
                                break;
                            }
                        }
                    })?,
            );
        }
        Ok(Self {
            mailboxes: senders,
            reports,
            threads,
        })
    }
}

impl<M: Send + 'static, R: Send + 'static> Mesh<M, R> for ChannelMesh<M, R> {
    fn peers(&self) -> usize {
        self.mailboxes.len()
    }

    fn send(&self, peer: usize, message: M) -> Result<(), Silence> {
        if self.threads[peer].is_finished() {
            return Err(Silence::Lost {
                peer,
                detail: "its thread has ended".into(),
            });
        }
        self.mailboxes[peer]
            .send(Envelope::Message(message))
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
    /// Tells every peer to stop, and joins every thread.
    fn drop(&mut self) {
        for mailbox in &self.mailboxes {
            let _ = mailbox.send(Envelope::Stop);
        }
        for thread in self.threads.drain(..) {
            let _ = thread.join();
        }
    }
}
