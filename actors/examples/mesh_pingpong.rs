//! The round trip of one message between two peers of a mesh, on each transport, for message
//! sizes from 16 bytes to 1 MiB: what a neighbour exchange costs before any work is done.
//!
//! ```sh
//! cargo run --release -p actors --example mesh_pingpong                 # threads and actix
//! cargo build --release -p actors --features mpi --example mesh_pingpong
//! mpirun -np 2 target/release/examples/mesh_pingpong                      # and MPI ranks
//! ```
//!
//! Peer 0 sends a buffer to peer 1, which sends it back, `ROUNDS` times; the caller times the
//! whole and reports the median of `REPEATS` such runs per size, in µs per round trip. The
//! buffer is of particle-sized records (ten `f32`s). The in-process meshes move it (a pointer);
//! MPI serializes and copies it, as it would between machines.

use actors::mesh::{ActixMesh, ChannelMesh, Mesh, Outbox, Peer};
use serde::{Deserialize, Serialize};
use std::time::{Duration, Instant};

/// Message sizes in bytes (rounded up to whole records).
const SIZES: [usize; 6] = [40, 1 << 10, 16 << 10, 64 << 10, 256 << 10, 1 << 20];
const REPEATS: usize = 5;

/// The payload's unit: ten `f32`s, the size and shape of a particle (what the domains send).
type Record = [f32; 10];
const RECORD: usize = std::mem::size_of::<Record>();

/// How many round trips a timed run of `size` bytes makes: enough for tens of milliseconds.
fn rounds(size: usize) -> u32 {
    (20_000_000 / (size + 20_000)).clamp(20, 2_000) as u32
}

#[derive(Serialize, Deserialize)]
enum Ball {
    /// From the caller to peer 0: play this many rounds with a buffer of this size.
    Serve { rounds: u32, size: usize },
    Hit {
        rounds_left: u32,
        bytes: Vec<Record>,
    },
}

/// What MPI sends a rank to start its player.
#[derive(Serialize, Deserialize)]
struct Seat(usize);

impl From<Seat> for Player {
    fn from(seat: Seat) -> Self {
        Player(seat.0)
    }
}

/// A peer: bounces every `Hit` to the other; peer 0 reports when the rounds are played.
struct Player(usize);

impl Peer for Player {
    type Message = Ball;
    type Report = Result<(), String>;

    fn handle(&mut self, ball: Ball, out: &mut Outbox<Ball, Self::Report>) {
        match ball {
            Ball::Serve { rounds, size } => out.send(
                1,
                Ball::Hit {
                    rounds_left: rounds,
                    bytes: vec![[0.5; 10]; size.div_ceil(RECORD)],
                },
            ),
            Ball::Hit { rounds_left, bytes } if self.0 == 1 => {
                out.send(0, Ball::Hit { rounds_left, bytes })
            }
            Ball::Hit { rounds_left: 1, .. } => out.report(Ok(())),
            Ball::Hit { rounds_left, bytes } => out.send(
                1,
                Ball::Hit {
                    rounds_left: rounds_left - 1,
                    bytes,
                },
            ),
        }
    }

    fn panicked(&self, message: String) -> Self::Report {
        Err(message)
    }
}

/// µs per round trip for each of [`SIZES`]: the median of [`REPEATS`] timed runs.
fn measure(mesh: &dyn Mesh<Ball, Result<(), String>>) -> Vec<f64> {
    SIZES
        .iter()
        .map(|&size| {
            let mut runs: Vec<f64> = (0..=REPEATS)
                .map(|_| {
                    let rounds = rounds(size);
                    let start = Instant::now();
                    mesh.send(0, Ball::Serve { rounds, size }).unwrap();
                    mesh.recv(Duration::from_secs(60)).unwrap().unwrap();
                    start.elapsed().as_secs_f64() * 1e6 / rounds as f64
                })
                .skip(1) // a warm-up
                .collect();
            runs.sort_by(f64::total_cmp);
            runs[runs.len() / 2]
        })
        .collect()
}

fn players() -> Vec<Player> {
    vec![Player(0), Player(1)]
}

fn main() {
    #[cfg(feature = "mpi")]
    let job = actors::mesh::mpi_mesh::join();
    #[cfg(feature = "mpi")]
    if let Some(job) = &job
        && job.rank() != 0
    {
        actors::mesh::mpi_mesh::serve::<Player, Seat>().unwrap();
        return;
    }
    print!("{:<22}", "µs per round trip");
    for size in SIZES {
        print!("{:>10}", format!("{} B", size));
    }
    println!();
    let row = |name: &str, times: Vec<f64>| {
        print!("{name:<22}");
        for t in times {
            print!("{t:>10.1}");
        }
        println!();
    };
    row(
        "threads (channels)",
        measure(&ChannelMesh::new(players(), 2).unwrap()),
    );
    row("actix", measure(&ActixMesh::new(players(), 2).unwrap()));
    #[cfg(feature = "mpi")]
    if let Some(job) = job {
        if actors::mesh::mpi_mesh::ranks() == 2 {
            let mesh = actors::mesh::MpiMesh::<Player>::new(vec![Seat(0), Seat(1)]).unwrap();
            row("MPI ranks", measure(&mesh));
        }
        let _ = job.finish(0);
    }
}
