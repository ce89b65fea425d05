//! The domains over MPI: what each rank of `mpirun -np K sph2d ...` runs.
//!
//! Rank 0 runs the command line as any sph2d does: it parses the options and the config, and
//! writes every output. Its `--backend mpi` starts a [`MpiMesh`](actors::mesh::MpiMesh) that sends
//! each other rank the seed of its domain (the physics, the partition, its window of the grid and
//! its particles), so the ranks cannot disagree on the run; the other ranks only [serve] domains
//! until rank 0 says the job is over.

use super::{Domain, DomainSeed};
use actors::mesh::mpi_mesh::{Job, serve};
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::process::ExitCode;

/// Runs this rank's part of the job: `rank0` (the command line) on rank 0, domains elsewhere.
/// Rank 0 ends the job when `rank0` returns or panics; a rank that cannot go on aborts it.
pub fn run_rank(job: Job, rank0: impl FnOnce() -> u8) -> ExitCode {
    let rank = job.rank();
    if rank != 0 {
        match catch_unwind(serve::<Domain, DomainSeed>) {
            Ok(Ok(())) => return ExitCode::SUCCESS,
            Ok(Err(e)) => {
                eprintln!("sph2d: error: rank {rank}: {}", crate::report::chain(&e));
                job.abort(1)
            }
            // The panic hook has said where.
            Err(_) => job.abort(101),
        }
    }
    let code = catch_unwind(AssertUnwindSafe(rank0)).unwrap_or(101);
    job.finish(code)
}
