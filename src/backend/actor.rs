use super::{
    Backend, BackendError, BackendKind, BatchConfig, PhaseJob, PhaseTiming, SnapshotMode,
    batch_range,
};
use crate::particle::Particle;
use crate::program::Reduction;
use crate::solver::{Columns, ParticleFault, Snapshot};
use crate::stats::WorkerCounters;
use actors::{ActixPool, Batch, ChannelPool, ForkJoin, Placement, ShareFn, WorkFn};
use std::sync::Arc;
use std::time::Instant;

/// The coordinator side of the actor backends. It keeps the batches between phases (their
/// allocations are reused: a steady-state step allocates nothing per particle), moves them to the
/// workers each phase, and copies what comes back into the buffer of the next snapshot.
pub struct ActorBackend {
    pool: Box<dyn ForkJoin<Particle, PhaseJob, ParticleFault, Reduction>>,
    batches: Vec<Batch<Particle>>,
    count: usize,
    snapshot: SnapshotMode,
}

impl ActorBackend {
    pub fn new(config: &BatchConfig) -> std::io::Result<Self> {
        // Each worker tallies its batch while it is in cache; the tallies come back beside it.
        let work: WorkFn<Particle, PhaseJob, ParticleFault, Reduction> =
            Arc::new(|job: &PhaseJob, batch: &mut Batch<Particle>| {
                job.run(&mut batch.items, batch.first)
            });
        let share: ShareFn<PhaseJob> = match config.snapshot {
            SnapshotMode::Arc => Arc::new(PhaseJob::clone),
            SnapshotMode::Copy => Arc::new(|job: &PhaseJob| PhaseJob {
                snapshot: Arc::new(Snapshot::clone(&job.snapshot)),
                ..job.clone()
            }),
        };
        let workers = config.workers;
        let pool: Box<dyn ForkJoin<Particle, PhaseJob, ParticleFault, Reduction>> =
            match config.kind {
                BackendKind::Channels => Box::new(ChannelPool::new(workers, work, share)?),
                BackendKind::ActixSync => Box::new(ActixPool::with_placement(
                    workers,
                    work,
                    share,
                    Placement::SyncArbiter,
                )?),
                _ => Box::new(ActixPool::new(workers, work, share)?),
            };
        Ok(Self {
            pool,
            batches: Vec::new(),
            count: config.batches,
            snapshot: config.snapshot,
        })
    }

    /// The batches for `n` particles, reusing the previous ones' allocations.
    fn take_batches(&mut self, n: usize) -> Vec<Batch<Particle>> {
        let mut batches = std::mem::take(&mut self.batches);
        batches.resize_with(self.count, || Batch {
            index: 0,
            first: 0,
            items: Vec::new(),
        });
        for (index, batch) in batches.iter_mut().enumerate() {
            let range = batch_range(n, self.count, index);
            batch.index = index;
            batch.first = range.start;
            // Workers overwrite every item; the length only changes when `n` does.
            batch.items.resize(range.len(), Particle::default());
        }
        batches
    }
}

impl Backend for ActorBackend {
    fn run_phase(
        &mut self,
        job: PhaseJob,
        out: &mut Vec<Particle>,
    ) -> Result<(PhaseTiming, Reduction), BackendError> {
        let n = job.snapshot.particles.len();
        let batches = self.take_batches(n);
        let gathered = self.pool.scatter_gather(batches, job)?;
        let start = Instant::now();
        out.resize(n, Particle::default());
        for batch in &gathered.batches {
            out[batch.first..batch.first + batch.items.len()].copy_from_slice(&batch.items);
        }
        let mut reduction = Reduction::default();
        for part in &gathered.results {
            reduction.merge(part);
        }
        let gather = start.elapsed();
        // Out: the batch, the shared handle (and in copy mode the snapshot); back: the batch.
        let item = std::mem::size_of::<Particle>() as u64;
        let snapshot_item = item + Columns::BYTES_PER_PARTICLE as u64;
        let shared = std::mem::size_of::<PhaseJob>() as u64
            + match self.snapshot {
                SnapshotMode::Arc => 0,
                SnapshotMode::Copy => n as u64 * snapshot_item,
            };
        let mut workers = vec![WorkerCounters::default(); self.pool.workers()];
        for (report, batch) in gathered.reports.iter().zip(&gathered.batches) {
            let w = &mut workers[report.worker];
            w.busy += report.busy;
            w.in_transit += report.queued + report.reply;
            w.messages += 2;
            w.bytes += 2 * batch.items.len() as u64 * item + shared;
        }
        self.batches = gathered.batches;
        Ok((PhaseTiming { workers, gather }, reduction))
    }
}
