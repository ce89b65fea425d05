use super::{Engine, Failure};
use crate::backend::{Backend, PhaseJob};
use crate::diagnostics::Diagnostics;
use crate::particle::Particle;
use crate::program::{Cursor, Program, Reduction};
use crate::solver::{FaultInjection, Snapshot, StepContext, World};
use crate::stats::StageCounters;
use std::sync::Arc;
use std::time::Instant;

/// A batch backend over one shared snapshot: each pass hands the backend the snapshot, and the
/// pass's results, written into a scratch buffer, become the next snapshot (its published
/// fields' columns refreshed). The snapshot is re-sorted at the start of each step.
pub struct SharedSnapshot {
    backend: Box<dyn Backend>,
    world: Arc<World>,
    /// The particles, sorted into the grid.
    snapshot: Arc<Snapshot>,
    /// The buffer the next snapshot is written into; swapped with the snapshot's after a pass.
    scratch: Vec<Particle>,
}

impl SharedSnapshot {
    /// Sorts `particles` into the world's grid at once, so that [`Engine::particles`] is in the
    /// grid's order from the start; with a step scratch slot for each where `program` keeps one.
    pub fn new(
        backend: Box<dyn Backend>,
        world: Arc<World>,
        program: &Program,
        particles: Vec<Particle>,
    ) -> Self {
        let mut snapshot = Snapshot::new(particles, world.boundary.grid.clone());
        snapshot.keep_step_scratch(program.keeps_step_scratch());
        let mut scratch = Vec::new();
        snapshot.sort(&mut scratch, |_| {});
        Self {
            backend,
            world,
            snapshot: Arc::new(snapshot),
            scratch,
        }
    }

    /// The snapshot, for writing: every share handed out in the last pass has been dropped, so
    /// this is the same allocation; were one still held, it would be copied (and counted).
    fn snapshot_mut(&mut self, counters: &mut StageCounters) -> &mut Snapshot {
        if Arc::get_mut(&mut self.snapshot).is_none() {
            counters.snapshot_clones += 1;
        }
        Arc::make_mut(&mut self.snapshot)
    }
}

impl Engine for SharedSnapshot {
    fn run_segment(
        &mut self,
        program: &Program,
        at: Cursor,
        ctx: StepContext,
        counters: &mut StageCounters,
    ) -> Result<Reduction, Failure> {
        if at.is_start() {
            let _span = tracing::info_span!("sort").entered();
            let start = Instant::now();
            let mut scratch = std::mem::take(&mut self.scratch);
            self.snapshot_mut(counters).sort(&mut scratch, |_| {});
            self.scratch = scratch;
            counters.sort += start.elapsed();
        }
        let mut reduction = Reduction::default();
        for pass in program.segment(at) {
            let _span = tracing::info_span!("scatter+gather", phase = %pass.phase).entered();
            let start = Instant::now();
            if pass.over_walls() {
                // Every wall particle, here: its sum reads the snapshot alone.
                let world = Arc::clone(&self.world);
                let walls = 0..world.boundary.positions_m.len();
                crate::solver::wall_pass::wall_pass(walls, self.snapshot_mut(counters), &world);
                counters
                    .phase_mut(pass.phase)
                    .add(start.elapsed(), &Default::default());
                continue;
            }
            let job = PhaseJob {
                phase: pass.phase,
                reduce: pass.reduce,
                ctx,
                snapshot: Arc::clone(&self.snapshot),
                world: Arc::clone(&self.world),
            };
            let (timing, part) = self
                .backend
                .run_phase(job, &mut self.scratch)
                .map_err(|source| Failure::new(pass.phase, source))?;
            reduction.merge(&part);
            let mut next = std::mem::take(&mut self.scratch);
            let snapshot = self.snapshot_mut(counters);
            std::mem::swap(&mut snapshot.particles, &mut next);
            // The derived columns of what the pass published; motion's are the next step's sort.
            pass.publishes.refresh(snapshot);
            self.scratch = next;
            counters.phase_mut(pass.phase).add(start.elapsed(), &timing);
        }
        Ok(reduction)
    }

    fn particles(&self) -> Result<&[Particle], Failure> {
        Ok(&self.snapshot.particles)
    }

    fn measure(&self) -> Result<Diagnostics, Failure> {
        Ok(Diagnostics::measure(&self.snapshot.particles, &self.world))
    }

    fn inject_fault(&mut self, fault: FaultInjection) {
        Arc::make_mut(&mut self.world).fault = Some(fault);
    }

    fn as_any(&self) -> &dyn std::any::Any {
        self
    }

    fn as_any_mut(&mut self) -> &mut dyn std::any::Any {
        self
    }
}
