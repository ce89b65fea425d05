//! The mesh over MPI: one peer per rank, point-to-point messages between ranks.
//!
//! Rank 0 is the caller's: it holds peer 0 itself and runs it inside [`Mesh::recv`], between
//! looking for messages from the other ranks. Every other rank runs [`serve`], which waits for a
//! peer (its seed comes from rank 0, so the ranks cannot disagree on what they run), hands it
//! each message and sends on what it sends: to the peer's rank, or to rank 0 for a report.
//!
//! Three rules keep it from hanging:
//! - every send is non-blocking, and while a rank waits for its sends to complete it receives
//!   whatever arrives (two ranks sending each other a large message at once would otherwise
//!   both wait in a rendezvous that neither receives);
//! - a handler never waits (the [`Peer`] contract), so a rank is always back at its receive loop;
//! - messages carry the generation of the mesh that sent them: a mesh started afresh (the
//!   domains redrawn, the next bench case) ignores anything still in flight from the last one,
//!   since MPI orders messages only between one pair of ranks.
//!
//! Messages are serialized with postcard. Without MPI initialised (a run not started by
//! `mpirun`), the mesh is one rank that never calls MPI.

use super::host::Host;
use super::{Mesh, Outbox, Peer, Silence, deliver};
use mpi::point_to_point::{Destination, MatchedReceiveVec, Source};
use mpi::topology::{Communicator, SimpleCommunicator};
use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};
use std::collections::VecDeque;
use std::sync::Mutex;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

#[derive(Serialize, Deserialize)]
enum Envelope<S, M, R> {
    /// Rank 0 to a rank: run the peer this seed makes, from now on in `generation`.
    Start {
        generation: u64,
        seed: S,
    },
    /// Drop the peer of `generation` (a later one stays).
    Stop {
        generation: u64,
    },
    Message {
        generation: u64,
        message: M,
    },
    /// A peer to rank 0.
    Report {
        generation: u64,
        report: R,
    },
    /// Rank 0 to a rank: the job is over; answer [`Envelope::Bye`] and return from [`serve`].
    Shutdown,
    Bye,
}

/// Each mesh rank 0 starts is a new generation.
static GENERATION: AtomicU64 = AtomicU64::new(0);

/// Ranks in the job: 1 when MPI was not initialised.
pub fn ranks() -> usize {
    if mpi::environment::is_initialized() {
        SimpleCommunicator::world().size() as usize
    } else {
        1
    }
}

/// This process's rank: 0 when MPI was not initialised.
pub fn rank() -> usize {
    if mpi::environment::is_initialized() {
        SimpleCommunicator::world().rank() as usize
    } else {
        0
    }
}

/// Why a mesh over MPI could not start or go on.
#[derive(Debug, thiserror::Error)]
pub enum MpiMeshError {
    #[error("{peers} peers need {peers} MPI ranks, one each, but the job has {ranks}")]
    Ranks { peers: usize, ranks: usize },
    #[error("a message could not be encoded")]
    Encode(#[source] postcard::Error),
    #[error("a message from rank {rank} could not be decoded")]
    Decode {
        rank: usize,
        #[source]
        source: postcard::Error,
    },
}

type Bytes = Vec<u8>;

/// Sends every `(rank, bytes)` and waits until all are delivered, keeping what arrives
/// meanwhile in `arrived`.
fn flush(outgoing: &[(usize, Bytes)], arrived: &mut VecDeque<(usize, Bytes)>) {
    if outgoing.is_empty() {
        return;
    }
    let world = SimpleCommunicator::world();
    mpi::request::scope(|scope| {
        let mut pending: Vec<_> = outgoing
            .iter()
            .map(|(to, bytes)| {
                world
                    .process_at_rank(*to as i32)
                    .immediate_send(scope, &bytes[..])
            })
            .collect();
        while !pending.is_empty() {
            pending = pending.into_iter().filter_map(|r| r.test().err()).collect();
            if !poll(&world, arrived) {
                std::thread::yield_now();
            }
        }
    });
}

/// Receives one message if one has arrived.
fn poll(world: &SimpleCommunicator, arrived: &mut VecDeque<(usize, Bytes)>) -> bool {
    match world.any_process().immediate_matched_probe() {
        Some(probed) => {
            let (bytes, status) = probed.matched_receive_vec::<u8>();
            arrived.push_back((status.source_rank() as usize, bytes));
            true
        }
        None => false,
    }
}

/// How a rank waits for its next message: spinning first (a step's messages come within
/// microseconds of each other), yielding the core to other ranks; then sleeping, briefly while
/// a step may still be under way, longer once the rank has been idle a while (rank 0 writing
/// outputs, or measuring another backend).
struct Backoff(Option<Instant>);

impl Backoff {
    const SPIN: Duration = Duration::from_millis(2);
    const NAP: Duration = Duration::from_millis(100);

    fn wait(&mut self) {
        let idle = self.0.get_or_insert_with(Instant::now).elapsed();
        if idle < Self::SPIN {
            std::thread::yield_now();
        } else if idle < Self::NAP {
            std::thread::sleep(Duration::from_micros(50));
        } else {
            std::thread::sleep(Duration::from_millis(1));
        }
    }
}

fn encode<T: Serialize>(value: &T) -> Result<Bytes, MpiMeshError> {
    postcard::to_stdvec(value).map_err(MpiMeshError::Encode)
}

fn decode<T: DeserializeOwned>(rank: usize, bytes: &[u8]) -> Result<T, MpiMeshError> {
    postcard::from_bytes(bytes).map_err(|source| MpiMeshError::Decode { rank, source })
}

/// Rank 0's side: peer 0, hosted here, and what arrived from the other ranks.
struct Local<P: Peer> {
    host: Host<P>,
    arrived: VecDeque<(usize, Bytes)>,
}

/// A started mesh over MPI, as rank 0 sees it. Peer `d` runs on rank `d`; peer 0 here.
pub struct MpiMesh<P: Peer> {
    generation: u64,
    peers: usize,
    local: Mutex<Local<P>>,
}

impl<P> MpiMesh<P>
where
    P: Peer,
    P::Message: Serialize + DeserializeOwned,
    P::Report: Serialize + DeserializeOwned,
{
    /// Starts the peer each of `seeds` makes on the rank of its index; there must be one seed
    /// per rank.
    pub fn new<S: Serialize>(seeds: Vec<S>) -> Result<Self, MpiMeshError>
    where
        P: From<S>,
    {
        let ranks = ranks();
        if seeds.len() != ranks {
            return Err(MpiMeshError::Ranks {
                peers: seeds.len(),
                ranks,
            });
        }
        let generation = GENERATION.fetch_add(1, Ordering::Relaxed);
        let mut seeds = seeds.into_iter();
        // Peer 0 is hosted here; the others start on their ranks.
        let mut hosted: Vec<Option<P>> = (0..ranks).map(|_| None).collect();
        hosted[0] = seeds.next().map(P::from);
        let mut outgoing = Vec::with_capacity(ranks - 1);
        for (index, seed) in seeds.enumerate() {
            let start = Envelope::<S, (), ()>::Start { generation, seed };
            outgoing.push((index + 1, encode(&start)?));
        }
        let mut arrived = VecDeque::new();
        flush(&outgoing, &mut arrived);
        Ok(Self {
            generation,
            peers: ranks,
            local: Mutex::new(Local {
                host: Host::new(hosted),
                arrived,
            }),
        })
    }

    fn envelope(&self, message: P::Message) -> Result<Bytes, MpiMeshError> {
        encode(&Envelope::<(), _, ()>::Message {
            generation: self.generation,
            message,
        })
    }

    /// Runs the next message queued for peer 0, if any, and sends on what it sends.
    fn run_local(&self, local: &mut Local<P>) -> Result<bool, Silence> {
        let mut outgoing = Vec::new();
        let ran = local.host.run_next(|to, message| {
            outgoing.push((to, self.envelope(message).map_err(lost(0))?));
            Ok(())
        })?;
        flush(&outgoing, &mut local.arrived);
        Ok(ran)
    }

    /// Sorts one message from another rank into peer 0's inbox or the reports.
    fn sort(&self, local: &mut Local<P>, rank: usize, bytes: &[u8]) -> Result<(), Silence> {
        match decode::<Envelope<(), P::Message, P::Report>>(rank, bytes).map_err(lost(rank))? {
            Envelope::Message {
                generation,
                message,
            } if generation == self.generation => local.host.post(0, message),
            Envelope::Report { generation, report } if generation == self.generation => {
                local.host.reports.push_back(report)
            }
            // From a mesh that has ended, or not for rank 0.
            _ => {}
        }
        Ok(())
    }
}

fn lost(rank: usize) -> impl Fn(MpiMeshError) -> Silence {
    move |e| Silence::Lost {
        peer: rank,
        detail: e.to_string(),
    }
}

impl<P> Mesh<P::Message, P::Report> for MpiMesh<P>
where
    P: Peer,
    P::Message: Serialize + DeserializeOwned,
    P::Report: Serialize + DeserializeOwned,
{
    fn peers(&self) -> usize {
        self.peers
    }

    fn send(&self, peer: usize, message: P::Message) -> Result<(), Silence> {
        let mut local = self.local.lock().unwrap_or_else(|e| e.into_inner());
        if local.host.hosts(peer) {
            local.host.post(peer, message);
            return Ok(());
        }
        let bytes = self.envelope(message).map_err(lost(peer))?;
        flush(&[(peer, bytes)], &mut local.arrived);
        Ok(())
    }

    fn recv(&self, timeout: Duration) -> Result<P::Report, Silence> {
        let deadline = Instant::now() + timeout;
        let mut backoff = Backoff(None);
        let mut local = self.local.lock().unwrap_or_else(|e| e.into_inner());
        loop {
            if let Some(report) = local.host.reports.pop_front() {
                return Ok(report);
            }
            if self.run_local(&mut local)? {
                continue;
            }
            if let Some((rank, bytes)) = local.arrived.pop_front() {
                self.sort(&mut local, rank, &bytes)?;
                continue;
            }
            if self.peers > 1 && poll(&SimpleCommunicator::world(), &mut local.arrived) {
                backoff = Backoff(None);
                continue;
            }
            if Instant::now() >= deadline {
                return Err(Silence::Timeout);
            }
            backoff.wait();
        }
    }
}

impl<P: Peer> Drop for MpiMesh<P> {
    /// Tells the other ranks to drop this mesh's peers (a newer mesh's stay).
    fn drop(&mut self) {
        if self.peers < 2 {
            return;
        }
        let stop = Envelope::<(), (), ()>::Stop {
            generation: self.generation,
        };
        if let Ok(bytes) = encode(&stop) {
            let outgoing: Vec<_> = (1..self.peers).map(|r| (r, bytes.clone())).collect();
            let mut local = self.local.lock().unwrap_or_else(|e| e.into_inner());
            flush(&outgoing, &mut local.arrived);
        }
    }
}

/// MPI for the life of this process, once `mpirun` started it: see [`join`].
pub struct Job {
    universe: mpi::environment::Universe,
}

/// Initialises MPI when this process is a rank of a job `mpirun` (or another launcher that sets
/// the PMI or PMIx variables) started; `None` for a process started on its own.
pub fn join() -> Option<Job> {
    let launched = ["OMPI_COMM_WORLD_SIZE", "PMIX_RANK", "PMI_SIZE"]
        .iter()
        .any(|v| std::env::var_os(v).is_some());
    if !launched {
        return None;
    }
    // Serialized: the caller may step the mesh from another thread than main's, one at a time.
    let (universe, _) = mpi::initialize_with_threading(mpi::Threading::Serialized)?;
    Some(Job { universe })
}

/// How long rank 0 waits for the other ranks to say goodbye before it aborts the job.
const GOODBYE: Duration = Duration::from_secs(10);

impl Job {
    pub fn rank(&self) -> usize {
        self.universe.world().rank() as usize
    }

    /// Rank 0, at the end of the job: tells every other rank to return from [`serve`] and waits
    /// until each has, receiving whatever they still send (a rank may be waiting for rank 0 to
    /// take a message before it can read the news), then gives the exit status for `main` to
    /// return. A rank that does not answer in [`GOODBYE`] is ended with the whole job
    /// (`MPI_Abort`). A failed job (`code` not 0) ends with `MPI_Abort(code)` instead of
    /// finalizing: a rank that exits non-zero after `MPI_Finalize` can leave Open MPI's `mpirun`
    /// waiting for ever on ranks that have all exited (open-mpi/ompi#3380); after an abort it
    /// returns `code`.
    pub fn finish(self, code: u8) -> std::process::ExitCode {
        self.say_goodbye();
        if code == 0 {
            std::process::ExitCode::SUCCESS
        } else {
            self.abort(i32::from(code))
        }
    }

    fn say_goodbye(&self) {
        let ranks = ranks();
        if ranks < 2 {
            return;
        }
        let Ok(bytes) = encode(&Envelope::<(), (), ()>::Shutdown) else {
            return;
        };
        let outgoing: Vec<_> = (1..ranks).map(|r| (r, bytes.clone())).collect();
        let mut arrived = VecDeque::new();
        flush(&outgoing, &mut arrived);
        let world = self.universe.world();
        let deadline = Instant::now() + GOODBYE;
        let mut gone = vec![false; ranks];
        gone[0] = true;
        let mut backoff = Backoff(None);
        while !gone.iter().all(|g| *g) {
            while let Some((rank, bytes)) = arrived.pop_front() {
                if let Ok(Envelope::<(), (), ()>::Bye) = decode(rank, &bytes) {
                    gone[rank] = true;
                }
            }
            if Instant::now() >= deadline {
                world.abort(1);
            }
            if !poll(&world, &mut arrived) {
                backoff.wait();
            }
        }
    }

    /// Ends the whole job now, every rank, with `code`.
    pub fn abort(&self, code: i32) -> ! {
        self.universe.world().abort(code)
    }
}

/// A rank other than 0: runs the peers rank 0 starts here, until rank 0 says the job is over.
pub fn serve<P, S>() -> Result<(), MpiMeshError>
where
    P: Peer + From<S>,
    S: DeserializeOwned,
    P::Message: Serialize + DeserializeOwned,
    P::Report: Serialize + DeserializeOwned,
{
    let world = SimpleCommunicator::world();
    // The peer of the current generation; `None` inside once it panicked.
    let mut current: Option<(u64, Option<P>)> = None;
    let mut arrived = VecDeque::new();
    let mut out = Outbox::default();
    let mut backoff = Backoff(None);
    loop {
        let Some((rank, bytes)) = arrived.pop_front() else {
            if !poll(&world, &mut arrived) {
                backoff.wait();
            }
            continue;
        };
        backoff = Backoff(None);
        match decode::<Envelope<S, P::Message, P::Report>>(rank, &bytes)? {
            Envelope::Start { generation, seed } => current = Some((generation, Some(seed.into()))),
            Envelope::Stop { generation } => {
                if current.as_ref().is_some_and(|(g, _)| *g == generation) {
                    current = None;
                }
            }
            Envelope::Message {
                generation,
                message,
            } => {
                let Some((g, slot)) = current.as_mut() else {
                    continue;
                };
                let Some(peer) = slot.as_mut().filter(|_| *g == generation) else {
                    continue;
                };
                if !deliver(peer, message, &mut out) {
                    *slot = None;
                }
                let mut outgoing = Vec::new();
                for (to, message) in out.to_peers.drain(..) {
                    let envelope = Envelope::<(), _, ()>::Message {
                        generation,
                        message,
                    };
                    outgoing.push((to, encode(&envelope)?));
                }
                for report in out.to_caller.drain(..) {
                    let envelope = Envelope::<(), (), _>::Report { generation, report };
                    outgoing.push((0, encode(&envelope)?));
                }
                flush(&outgoing, &mut arrived);
            }
            Envelope::Report { .. } | Envelope::Bye => {}
            Envelope::Shutdown => {
                flush(&[(0, encode(&Envelope::<(), (), ()>::Bye)?)], &mut arrived);
                return Ok(());
            }
        }
    }
}
