//! Who runs a step's [program](crate::program): an [`Engine`] runs its segments and answers for
//! the particles. Two implement it: [`SharedSnapshot`], for every batch backend (a pass's results
//! become the next snapshot), and the domains ([`crate::domains::Domains`], on any mesh: each
//! domain runs the passes on its own slab and sends its neighbours the published fields of its
//! halo). Neither knows any phase: adding a phase or a solver touches neither.

mod shared;

pub use shared::SharedSnapshot;

use crate::backend::BackendError;
use crate::diagnostics::Diagnostics;
use crate::particle::Particle;
use crate::program::{Cursor, Program, Reduction};
use crate::solver::{FaultInjection, Phase, StepContext};
use crate::stats::StageCounters;

/// Why a segment, a gather or a measurement failed: the phase it was in, the failure naming
/// the worker, and over MPI that worker's rank.
#[derive(Debug, PartialEq)]
pub struct Failure {
    pub phase: Phase,
    pub source: BackendError,
    pub rank: Option<usize>,
}

impl Failure {
    pub fn new(phase: Phase, source: BackendError) -> Self {
        Self {
            phase,
            source,
            rank: None,
        }
    }
}

pub trait Engine {
    /// Runs `program`'s passes from `at` up to its next decision ([`Program::segment`]) with
    /// `ctx`, adding their time to `counters`, and returns their combined reduction. A segment
    /// at [`Cursor::START`] begins a step: the particles are sorted into the grid first.
    fn run_segment(
        &mut self,
        program: &Program,
        at: Cursor,
        ctx: StepContext,
        counters: &mut StageCounters,
    ) -> Result<Reduction, Failure>;

    /// The fluid particles, in the grid's order: by the cell each was last sorted into, then by
    /// id.
    fn particles(&self) -> Result<&[Particle], Failure>;

    /// The series' measurements of the particles now.
    fn measure(&self) -> Result<Diagnostics, Failure>;

    /// Test-only: makes a phase fail on purpose.
    fn inject_fault(&mut self, fault: FaultInjection);

    /// The engine itself, for studies and tests that tune one kind (the domains' rebalancing).
    fn as_any(&self) -> &dyn std::any::Any;

    fn as_any_mut(&mut self) -> &mut dyn std::any::Any;
}
