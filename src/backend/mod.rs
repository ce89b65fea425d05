//! Who computes which batch. Every backend calls the one phase function,
//! [`crate::solver::run_phase`]; they differ only in how batches reach threads.

mod actor;
mod rayon_pool;
mod sequential;

pub use actor::ActorBackend;
pub use rayon_pool::RayonBackend;
pub use sequential::SequentialBackend;

use crate::particle::Particle;
use crate::program::{Reduce, Reduction};
use crate::solver::{Columns, ParticleFault, Phase, Snapshot, Solve, StepContext, World};
pub use crate::stats::PhaseTiming;
use serde::Serialize;
use std::sync::Arc;

crate::choice::choice! {
    /// The backends `--backend` names.
    pub enum BackendKind {
        /// One thread, one batch.
        Seq = "seq",
        /// rayon's `par_chunks_mut` in a pool of `--workers` threads: the OpenMP `parallel for`.
        Rayon = "rayon",
        /// A coordinator actor and `--workers` worker actors on actix, one `Arbiter` each.
        Actix = "actix",
        /// The same on an actix `SyncArbiter`: `--workers` threads serving one shared mailbox.
        ActixSync = "actix-sync",
        /// The same coordinator/worker protocol on OS threads with crossbeam-channel mailboxes.
        Channels = "channels",
        /// Workers that own a slab of the tank each, exchanging halos and migrants with their
        /// neighbours: on threads with crossbeam-channel mailboxes.
        ChannelsDomains = "channels-domains",
        /// The same domains as actix actors, one per `Arbiter` (the caller's thread is arbiter 0),
        /// holding each other's addresses.
        ActixDomains = "actix-domains",
        /// The same domains over MPI, one per rank (`mpirun -np K`); needs a build with
        /// `--features mpi`.
        Mpi = "mpi",
    }
}

impl BackendKind {
    /// What `run` computes on unless told: the domain actors on threads, the fastest of the
    /// actor backends where measured, and faster than `seq` on the main job (REPORT §5.2 has the
    /// figures). The design-card backend is `actix`.
    pub const DEFAULT: BackendKind = BackendKind::ChannelsDomains;

    /// Whether the workers own their part of the tank (see [`crate::domains`]).
    pub fn is_domains(self) -> bool {
        matches!(
            self,
            BackendKind::ChannelsDomains | BackendKind::ActixDomains | BackendKind::Mpi
        )
    }
}

crate::choice::choice! {
    /// How the actor backends hand the snapshot to each worker.
    #[derive(Default)]
    pub enum SnapshotMode {
        /// One immutable snapshot shared by reference count (Pony's `val`).
        #[default]
        Arc = "arc",
        /// A deep copy of the whole particle array per worker per phase, as the report's Pony
        /// version had to make.
        Copy = "copy",
    }
}

/// The most batches a phase may be cut into: each costs a message and an allocation, and
/// more batches than this only add overhead.
pub const MAX_BATCHES: usize = 65_536;

/// How a backend is set up, as the command line and the config file say it: either engine's
/// settings ([`BackendConfig::engine`] tells which apply).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub struct BackendConfig {
    pub kind: BackendKind,
    pub workers: usize,
    /// Batches per phase; `None` is one per worker.
    pub batches: Option<usize>,
    pub snapshot: SnapshotMode,
    /// Domain actors of the domain backends, spread over the workers' threads; `None` is one
    /// per worker.
    pub domains: Option<usize>,
}

/// A batch backend: who computes the batches of one shared snapshot.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct BatchConfig {
    pub kind: BackendKind,
    pub workers: usize,
    pub batches: usize,
    pub snapshot: SnapshotMode,
}

/// A domain backend: `domains` slabs on `workers` threads (over MPI one rank each) of a mesh
/// of `kind`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct DomainConfig {
    pub kind: BackendKind,
    pub workers: usize,
    /// As asked; `None` is one per worker, as many as the grid has columns for.
    pub domains: Option<usize>,
}

impl DomainConfig {
    /// The domains for a grid of `columns` columns: as asked (more than the columns is refused
    /// by name when the slabs are cut), or one per worker up to one per column.
    pub fn domains_for(&self, columns: usize) -> usize {
        self.domains
            .unwrap_or_else(|| self.workers.min(columns))
            .max(1)
    }
}

/// How a backend's work is laid out on a given grid ([`BackendConfig::layout`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Layout {
    pub threads: usize,
    pub batches: Option<usize>,
    pub domains: Option<usize>,
}

/// Which engine a backend runs on, with its settings.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EngineConfig {
    Batches(BatchConfig),
    Domains(DomainConfig),
}

impl BackendConfig {
    /// The engine this backend runs on, with the settings that apply to it.
    pub fn engine(&self) -> EngineConfig {
        let workers = self.workers();
        match self.kind {
            BackendKind::Mpi => EngineConfig::Domains(DomainConfig {
                kind: self.kind,
                workers,
                domains: Some(workers),
            }),
            k if k.is_domains() => EngineConfig::Domains(DomainConfig {
                kind: k,
                workers,
                domains: self.domains,
            }),
            kind => EngineConfig::Batches(BatchConfig {
                kind,
                workers,
                batches: match kind {
                    BackendKind::Seq => 1,
                    _ => self.batches.unwrap_or(workers).max(1),
                },
                snapshot: self.snapshot,
            }),
        }
    }

    /// What runs on a grid of `columns` columns: the threads that compute (the domain backends
    /// start no more than they have domains), and the batches or the domains.
    pub fn layout(&self, columns: usize) -> Layout {
        match self.engine() {
            EngineConfig::Batches(b) => Layout {
                threads: b.workers,
                batches: Some(b.batches),
                domains: None,
            },
            EngineConfig::Domains(d) => {
                let domains = d.domains_for(columns);
                Layout {
                    threads: d.workers.min(domains),
                    batches: None,
                    domains: Some(domains),
                }
            }
        }
    }

    /// Threads (over MPI: ranks, one thread each).
    pub fn workers(&self) -> usize {
        match self.kind {
            BackendKind::Seq => 1,
            BackendKind::Mpi => mpi_ranks(),
            _ => self.workers.max(1),
        }
    }

    /// What this backend adds to a run's memory (`scenario::memory`): the actor backends keep
    /// the batches between phases (a particle each), and in copy mode every worker holds a deep
    /// copy of the particles and their columns.
    pub fn memory_cost(&self) -> crate::scenario::memory::BackendCost {
        let particle = std::mem::size_of::<Particle>() as f64;
        let copied = particle + Columns::BYTES_PER_PARTICLE as f64;
        let bytes_per_particle = match (self.kind, self.snapshot) {
            (BackendKind::Seq | BackendKind::Rayon, _) => 0.0,
            // The domains' two buffers and columns stand for the snapshot and the scratch; an
            // output's gather adds the coordinator's copy of every particle, and the messages
            // that carried them, whose memory the allocator keeps for the domains' threads.
            (k, _) if k.is_domains() => 2.0 * particle,
            (_, SnapshotMode::Arc) => particle,
            (_, SnapshotMode::Copy) => particle + self.workers() as f64 * copied,
        };
        crate::scenario::memory::BackendCost {
            bytes_per_particle,
            threads: self.workers(),
        }
    }
}

impl BatchConfig {
    /// Starts the backend's threads.
    pub fn start(&self) -> std::io::Result<Box<dyn Backend>> {
        Ok(match self.kind {
            BackendKind::Seq => Box::new(SequentialBackend),
            BackendKind::Rayon => Box::new(RayonBackend::new(self.workers, self.batches)?),
            _ => Box::new(ActorBackend::new(self)?),
        })
    }
}

/// Ranks in this MPI job: 1 without `mpirun`, or in a build without the `mpi` feature.
pub fn mpi_ranks() -> usize {
    #[cfg(feature = "mpi")]
    return actors::mesh::mpi_mesh::ranks();
    #[cfg(not(feature = "mpi"))]
    1
}

/// Everything one phase reads: the message's shared part.
#[derive(Clone, Debug)]
pub struct PhaseJob {
    pub phase: Phase,
    /// What the pass tallies of the particles it writes.
    pub reduce: Reduce,
    pub ctx: StepContext,
    pub snapshot: Arc<Snapshot>,
    pub world: Arc<World>,
}

impl PhaseJob {
    /// Runs the phase on `out`, the particles `first..first + out.len()`, and tallies them
    /// while they are in cache.
    pub fn run(&self, out: &mut [Particle], first: usize) -> Result<Reduction, ParticleFault> {
        let step = self.ctx.step;
        // Span names are static: one arm per phase, named as `Phase::name` names it.
        let _span = match self.phase {
            Phase::DensityPressure => tracing::info_span!("density+pressure", step, first),
            Phase::ForcesIntegration => tracing::info_span!("forces+integration", step, first),
            Phase::DensityDivergence => tracing::info_span!("density+divergence", step, first),
            Phase::PressureAcceleration(Solve::Divergence) => {
                tracing::info_span!("divergence acceleration", step, first)
            }
            Phase::PressureAcceleration(Solve::Density) => {
                tracing::info_span!("density acceleration", step, first)
            }
            Phase::PressureUpdate(Solve::Divergence) => {
                tracing::info_span!("divergence update", step, first)
            }
            Phase::PressureUpdate(Solve::Density) => {
                tracing::info_span!("density update", step, first)
            }
            Phase::DivergenceCorrection => {
                tracing::info_span!("divergence correction", step, first)
            }
            Phase::NonPressure => tracing::info_span!("viscosity+gravity", step, first),
            Phase::DensityWarmStart => tracing::info_span!("density warm start", step, first),
            Phase::PressureIntegration => {
                tracing::info_span!("pressure+integration", step, first)
            }
            Phase::DensityGradient => tracing::info_span!("density gradient", step, first),
            Phase::WallPressure => tracing::info_span!("wall pressure", step, first),
        }
        .entered();
        let mut tally = crate::solver::PhaseTally::default();
        crate::solver::run_phase(
            self.phase,
            out,
            first,
            &self.snapshot,
            &self.world,
            self.ctx,
            &mut tally,
        )?;
        let mut reduction = Reduction::default();
        reduction.add_tally(&tally);
        let read = &self.snapshot.particles[first..first + out.len()];
        self.reduce
            .add(read, out, &self.snapshot.walls, &self.world, &mut reduction);
        Ok(reduction)
    }
}

/// Why a phase failed, naming the worker (and the batch): the actor runtime's own failure,
/// which the rayon and sequential backends report in the same terms.
pub type BackendError = actors::Failure<ParticleFault>;

pub trait Backend: Send {
    /// Runs `job` for every particle of its snapshot, writing all of `out` (resized to fit), and
    /// returns the batches' tallies merged.
    fn run_phase(
        &mut self,
        job: PhaseJob,
        out: &mut Vec<Particle>,
    ) -> Result<(PhaseTiming, Reduction), BackendError>;
}

/// `first..end` of batch `index` when `n` items are cut into `count` batches.
pub fn batch_range(n: usize, count: usize, index: usize) -> std::ops::Range<usize> {
    index * n / count..(index + 1) * n / count
}
