//! The mesh on actix: an actor per peer, peer `d` on `Arbiter` `d mod threads` (a thread with its
//! own event loop, which serves all its actors), each holding its peers' addresses, so a peer's
//! message goes straight to the other's mailbox. The caller is outside the actor system: it sends
//! with `Addr::do_send` and hears reports on a channel.

use super::{Mesh, Outbox, Peer, Silence, deliver};
use actix::prelude::*;
use crossbeam_channel::{Receiver, RecvTimeoutError, Sender, unbounded};
use std::thread::JoinHandle;
use std::time::Duration;

struct PeerActor<P: Peer> {
    peer: P,
    peers: Vec<Addr<PeerActor<P>>>,
    reports: Sender<P::Report>,
}

impl<P: Peer> Actor for PeerActor<P> {
    type Context = Context<Self>;
}

enum Envelope<P: Peer> {
    /// The addresses of every peer, sent once before any message.
    Wire(Vec<Addr<PeerActor<P>>>),
    Message(P::Message),
}

impl<P: Peer> Message for Envelope<P> {
    type Result = ();
}

impl<P: Peer> Handler<Envelope<P>> for PeerActor<P> {
    type Result = ();

    fn handle(&mut self, envelope: Envelope<P>, ctx: &mut Self::Context) {
        match envelope {
            Envelope::Wire(peers) => self.peers = peers,
            Envelope::Message(message) => {
                let mut out = Outbox::default();
                let alive = deliver(&mut self.peer, message, &mut out);
                for (to, m) in out.to_peers {
                    self.peers[to].do_send(Envelope::Message(m));
                }
                for r in out.to_caller {
                    let _ = self.reports.send(r);
                }
                if !alive {
                    ctx.stop();
                }
            }
        }
    }
}

pub struct ActixMesh<P: Peer> {
    addresses: Vec<Addr<PeerActor<P>>>,
    reports: Receiver<P::Report>,
    system: System,
    thread: Option<JoinHandle<()>>,
}

impl<P: Peer> ActixMesh<P> {
    /// Starts an actix system on its own thread with `threads` arbiters (at most one per peer).
    pub fn new(peers: Vec<P>, threads: usize) -> std::io::Result<Self> {
        let t = threads.clamp(1, peers.len().max(1));
        let (report_tx, reports) = unbounded();
        let (addresses, system, thread) =
            crate::actix_system::spawn("sph2d-actix-mesh", t, move |arbiters| {
                let addresses: Vec<Addr<PeerActor<P>>> = peers
                    .into_iter()
                    .enumerate()
                    .map(|(d, peer)| {
                        let reports = report_tx.clone();
                        PeerActor::start_in_arbiter(&arbiters[d % t].handle(), move |_| PeerActor {
                            peer,
                            peers: Vec::new(),
                            reports,
                        })
                    })
                    .collect();
                for a in &addresses {
                    a.do_send(Envelope::Wire(addresses.clone()));
                }
                addresses
            })?;
        Ok(Self {
            addresses,
            reports,
            system,
            thread: Some(thread),
        })
    }
}

impl<P: Peer> Mesh<P::Message, P::Report> for ActixMesh<P> {
    fn peers(&self) -> usize {
        self.addresses.len()
    }

    fn send(&self, peer: usize, message: P::Message) -> Result<(), Silence> {
        let address = &self.addresses[peer];
        if !address.connected() {
            return Err(Silence::Lost {
                peer,
                detail: "its actor has stopped".into(),
            });
        }
        address.do_send(Envelope::Message(message));
        Ok(())
    }

    fn recv(&self, timeout: Duration) -> Result<P::Report, Silence> {
        match self.reports.recv_timeout(timeout) {
            Ok(report) => Ok(report),
            Err(RecvTimeoutError::Timeout) => {
                match self.addresses.iter().position(|a| !a.connected()) {
                    Some(peer) => Err(Silence::Lost {
                        peer,
                        detail: "its actor has stopped".into(),
                    }),
                    None => Err(Silence::Timeout),
                }
            }
            Err(RecvTimeoutError::Disconnected) => Err(Silence::Lost {
                peer: 0,
                detail: "every peer has stopped".into(),
            }),
        }
    }
}

impl<P: Peer> Drop for ActixMesh<P> {
    /// Stops the system, then every arbiter, and joins all their threads.
    fn drop(&mut self) {
        self.system.stop();
        if let Some(thread) = self.thread.take() {
            let _ = thread.join();
        }
    }
}
