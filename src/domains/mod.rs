//! Workers that own their part of the tank: domain decomposition over a mesh of actors.
//!
//! The grid's columns are cut into one slab per domain ([`partition`]), balanced by fluid
//! particles. A domain keeps its particles between steps and runs the step's
//! [program](crate::program) on them, segment by segment as the coordinator says:
//!
//! 1. at a step's start it builds its local set: its last step's results, those its neighbours
//!    sent (their particles now in its slab, and those in the columns just outside it, its
//!    *halo*), and any the coordinator forwarded from farther away; sorts them, in one pass,
//!    into a [window](crate::grid::Grid::window) of the grid (its slab and one column each
//!    side), by cell and within a cell by id, leaving out what moved out of the window;
//! 2. runs each pass on its own particles, row band by row band, and sends each neighbour the
//!    published fields of its particles in that neighbour's halo column; the next pass waits
//!    until both neighbours' values are in;
//! 3. after the step's last pass, which moves the particles, sends each neighbour the particles
//!    it now needs (by their new column), and any that moved farther to the coordinator;
//! 4. reports each segment's partial [reduction](crate::program::Reduction); the coordinator
//!    combines the K of them (exact, so in any order) for the program's decision and the time
//!    step. It does no O(n) work.
//!
//! The series' measurements are [tallies](crate::diagnostics::Tally) each domain makes of its
//! own particles, and the coordinator gathers particles only when an output asks for them. A
//! redraw of the slabs is a message on the live mesh: each domain sends the particles it owns to
//! the domains that hold them on the new slabs.
//!
//! A domain holds its particles in two buffers that trade roles every pass (the sort's source
//! and destination, a pass's input and output), so the run holds each particle about twice,
//! with its columns, and allocates nothing per step once the buffers have grown. Every domain
//! sees each of its particles' cell rows exactly as the whole grid does (same particles, same
//! order), so the neighbour sums, and with them the results, are bit for bit those of every
//! other backend (`docs/determinism.md`).
//!
//! The protocol ([`protocol`]) is a state machine ([`peer::Domain`], an
//! [`actors::mesh::Peer`]): it never waits in a handler, so it runs on any mesh runtime, threads
//! with crossbeam-channel mailboxes, actix actors holding each other's addresses, or MPI ranks.
//! The coordinator ([`coordinator::Domains`]) is the [`crate::engine::Engine`].

mod coordinator;
#[cfg(feature = "mpi")]
pub mod mpi;
pub mod partition;
mod peer;
pub mod protocol;
mod trace;

#[cfg(test)]
mod test;

pub use crate::backend::DomainConfig;
pub use coordinator::{Deadline, Domains, REBALANCE_CHECK_STEPS, REBALANCE_IMBALANCE};
pub use peer::{Domain, DomainSeed};
pub use trace::TraceSpan;

use crate::grid::Grid;
use crate::particle::Particle;

#[derive(Debug, thiserror::Error)]
pub enum DomainsError {
    #[error(transparent)]
    Partition(#[from] partition::TooManyDomains),
    #[error("cannot start the domains")]
    Start(#[source] std::io::Error),
    #[cfg(feature = "mpi")]
    #[error("cannot start the domains over MPI")]
    Mpi(#[source] actors::mesh::mpi_mesh::MpiMeshError),
    #[error("{NO_MPI}")]
    NoMpi,
}

impl DomainsError {
    /// Domains asked for that cannot be (bad input: exit status 2), rather than a start that
    /// failed.
    pub fn is_refusal(&self) -> bool {
        match self {
            DomainsError::Partition(_) | DomainsError::NoMpi => true,
            #[cfg(feature = "mpi")]
            DomainsError::Mpi(e) => matches!(e, actors::mesh::mpi_mesh::MpiMeshError::Ranks { .. }),
            DomainsError::Start(_) => false,
        }
    }
}

/// What a build without the `mpi` feature says to `--backend mpi`.
pub const NO_MPI: &str = "this sph2d was built without MPI: --backend mpi needs `cargo build --release --features mpi` (with OpenMPI and clang installed: `apt-get install libopenmpi-dev openmpi-bin clang libclang-dev`), then `mpirun -np K target/release/sph2d run --backend mpi`; docs/mpi.md says more";

/// How many of `particles` are in each column of the whole grid `grid`: what the slabs balance.
fn per_column<'a>(grid: &Grid, particles: impl IntoIterator<Item = &'a Particle>) -> Vec<usize> {
    let mut counts = vec![0; grid.all_columns()];
    for p in particles {
        counts[grid.global_coords(p.position_m).0] += 1;
    }
    counts
}
