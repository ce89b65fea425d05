//! The driver: one step is a grid rebuild, then phase (a), then phase (b), each handed to the
//! backend against an immutable snapshot, which the driver then rebuilds in place; or, on the
//! domain backends, one step of the domains, which keep the particles themselves.

use crate::backend::{Backend, BackendConfig, BackendError, PhaseJob};
use crate::diagnostics::Diagnostics;
use crate::domains::Domains;
use crate::particle::Particle;
use crate::scenario::Setup;
use crate::solver::{FaultInjection, Phase, Snapshot, StepContext, World};
use crate::stats::StageCounters;
use std::sync::Arc;
use std::time::Instant;

#[derive(Debug, thiserror::Error, PartialEq)]
#[error("step {step}, phase {phase}: {source}{}", .rank.map_or(String::new(), |r| format!(" (MPI rank {r})")))]
pub struct StepError {
    pub step: u64,
    pub phase: Phase,
    #[source]
    pub source: BackendError,
    /// Over MPI, the rank of the worker the failure names (worker d runs on rank d).
    pub rank: Option<usize>,
}

pub struct Simulation {
    world: Arc<World>,
    fluid_particles: usize,
    engine: Engine,
    fixed_dt_s: Option<f32>,
    time_s: f64,
    steps: u64,
    last_dt_s: f32,
    counters: StageCounters,
}

/// Who computes the steps.
enum Engine {
    Shared(Shared),
    /// Domains that keep their particles; `view` is the particles gathered for the outputs since
    /// the last step, if one asked.
    Domains {
        domains: Box<Domains>,
        view: std::cell::OnceCell<Vec<Particle>>,
    },
}

/// A backend that computes batches of one shared snapshot, and the snapshot.
struct Shared {
    backend: Box<dyn Backend>,
    /// The particles, sorted into the grid; rebuilt in place after each phase.
    snapshot: Arc<Snapshot>,
    /// The buffer the next snapshot is written into; swapped with the snapshot's after a phase.
    scratch: Vec<Particle>,
}

impl Shared {
    /// The snapshot, for writing: every share handed out in the last phase has been dropped, so
    /// this is the same allocation; were one still held, it would be copied (and counted).
    fn snapshot_mut(&mut self, counters: &mut StageCounters) -> &mut Snapshot {
        if Arc::get_mut(&mut self.snapshot).is_none() {
            counters.snapshot_clones += 1;
        }
        Arc::make_mut(&mut self.snapshot)
    }
}

/// Why a simulation could not start.
#[derive(Debug, thiserror::Error)]
pub enum StartError {
    #[error("cannot start the backend's threads: {0}")]
    Threads(#[from] std::io::Error),
    #[error(transparent)]
    Domains(#[from] crate::domains::DomainsError),
}

impl StartError {
    /// Asked for what cannot be (bad input: exit status 2), rather than a start that failed.
    pub fn is_refusal(&self) -> bool {
        matches!(self, StartError::Domains(e) if e.is_refusal())
    }
}

impl Simulation {
    /// Starts `config`'s backend on a copy of `setup`'s particles; `fixed_dt_s` overrides the
    /// adaptive step.
    pub fn new(
        setup: &Setup,
        config: &BackendConfig,
        fixed_dt_s: Option<f32>,
    ) -> Result<Self, StartError> {
        Self::start(setup, config, fixed_dt_s, setup.particles.clone())
    }

    /// Starts `config`'s backend on `particles` (a setup's own, handed over so that the run
    /// holds them once). Every backend sorts them into the grid at once, so [`Self::particles`]
    /// is in the grid's order from the start, whichever backend computes.
    pub fn start(
        setup: &Setup,
        config: &BackendConfig,
        fixed_dt_s: Option<f32>,
        particles: Vec<Particle>,
    ) -> Result<Self, StartError> {
        let world = Arc::new(setup.world.clone());
        let fluid_particles = particles.len();
        let engine = if config.kind.is_domains() {
            Engine::Domains {
                domains: Box::new(Domains::start(particles, world.clone(), config)?),
                view: std::cell::OnceCell::new(),
            }
        } else {
            let backend = config.start()?;
            let mut snapshot = Snapshot::new(particles, world.boundary.grid.clone());
            let mut scratch = Vec::new();
            snapshot.sort(&mut scratch, |_| {});
            Engine::Shared(Shared {
                backend,
                snapshot: Arc::new(snapshot),
                scratch,
            })
        };
        Ok(Self {
            world,
            fluid_particles,
            engine,
            fixed_dt_s,
            time_s: 0.0,
            steps: 0,
            last_dt_s: 0.0,
            counters: StageCounters::default(),
        })
    }

    /// Continues from a checkpoint: `particles` in their snapshot order, as saved.
    pub fn restore(
        setup: &Setup,
        config: &BackendConfig,
        fixed_dt_s: Option<f32>,
        particles: Vec<Particle>,
        (steps, time_s, last_dt_s): (u64, f64, f32),
    ) -> Result<Self, StartError> {
        let mut sim = Self::start(setup, config, fixed_dt_s, particles)?;
        sim.steps = steps;
        sim.time_s = time_s;
        sim.last_dt_s = last_dt_s;
        Ok(sim)
    }

    /// Advances one time step.
    pub fn step(&mut self) -> Result<(), StepError> {
        if let Engine::Domains { domains, view } = &mut self.engine {
            let start = Instant::now();
            let (v, a) = domains.maxima();
            let dt_s = self
                .fixed_dt_s
                .unwrap_or_else(|| self.world.time_step.dt_for(v, a));
            let _step = tracing::info_span!("step", step = self.steps).entered();
            let done = domains
                .step(self.steps, dt_s)
                .map_err(|(phase, source)| domains_failed(domains, self.steps, phase, source))?;
            *view = std::cell::OnceCell::new();
            // The coordinator's serial work stands where the grid rebuild does on the other
            // backends; one phase covers the rest of the step: sort, both phases, exchanges.
            self.counters.grid += done.serial;
            let timing = crate::stats::PhaseTiming {
                workers: done.workers,
                gather: std::time::Duration::ZERO,
            };
            self.counters
                .density
                .add(start.elapsed().saturating_sub(done.serial), &timing);
            self.advanced(dt_s);
            return Ok(());
        }
        let Engine::Shared(shared) = &mut self.engine else {
            unreachable!("the domains returned above");
        };
        let _step = tracing::info_span!("step", step = self.steps).entered();
        let grid_span = tracing::info_span!("grid+dt").entered();
        let start = Instant::now();
        // One pass over memory: the sort reads every particle, and the largest speed and
        // acceleration for the time step are gathered on the way.
        let (mut v2_max, mut a2_max) = (0.0f32, 0.0f32);
        let mut scratch = std::mem::take(&mut shared.scratch);
        shared
            .snapshot_mut(&mut self.counters)
            .sort(&mut scratch, |p| {
                v2_max = v2_max.max(p.velocity_m_s.length_squared());
                a2_max = a2_max.max(p.acceleration_m_s2.length_squared());
            });
        shared.scratch = scratch;
        let dt_s = self
            .fixed_dt_s
            .unwrap_or_else(|| self.world.time_step.dt_for(v2_max.sqrt(), a2_max.sqrt()));
        self.counters.grid += start.elapsed();
        drop(grid_span);

        let ctx = StepContext {
            step: self.steps,
            dt_s,
        };
        for phase in [Phase::DensityPressure, Phase::ForcesIntegration] {
            let _phase = tracing::info_span!("scatter+gather", phase = %phase).entered();
            let start = Instant::now();
            let job = PhaseJob {
                phase,
                ctx,
                snapshot: Arc::clone(&shared.snapshot),
                world: Arc::clone(&self.world),
            };
            let timing = shared
                .backend
                .run_phase(job, &mut shared.scratch)
                .map_err(|source| StepError {
                    step: self.steps,
                    phase,
                    source,
                    rank: None,
                })?;
            let mut next = std::mem::take(&mut shared.scratch);
            let snapshot = shared.snapshot_mut(&mut self.counters);
            std::mem::swap(&mut snapshot.particles, &mut next);
            if phase == Phase::DensityPressure {
                snapshot.refresh_pressure();
            }
            shared.scratch = next;
            let counters = match phase {
                Phase::DensityPressure => &mut self.counters.density,
                Phase::ForcesIntegration => &mut self.counters.forces,
            };
            counters.add(start.elapsed(), &timing);
        }
        self.advanced(dt_s);
        Ok(())
    }

    /// The clock after a step of `dt_s`.
    fn advanced(&mut self, dt_s: f32) {
        self.time_s += dt_s as f64;
        self.last_dt_s = dt_s;
        self.steps += 1;
        self.counters.steps += 1;
    }

    /// The fluid particles, in the grid's order: by the cell each was last sorted into, then by
    /// id. The domains are asked for them only when this is called, once per step at most.
    pub fn particles(&self) -> &[Particle] {
        match &self.engine {
            Engine::Domains { domains, view } => view.get_or_init(|| {
                domains.gather().unwrap_or_else(|e| {
                    tracing::error!("cannot gather the domains' particles: {e}");
                    Vec::new()
                })
            }),
            Engine::Shared(shared) => &shared.snapshot.particles,
        }
    }

    /// How many fluid particles there are, without asking the domains for them.
    pub fn fluid_particles(&self) -> usize {
        self.fluid_particles
    }

    /// The series' measurements of the particles now: the domains tally their own (the same
    /// bits as measuring them gathered), the other backends measure their snapshot.
    pub fn diagnostics(&self) -> Result<Diagnostics, StepError> {
        match &self.engine {
            Engine::Domains { domains, view } => match view.get() {
                Some(particles) => Ok(Diagnostics::measure(particles, &self.world)),
                None => domains.measure().map_err(|source| {
                    domains_failed(domains, self.steps, Phase::ForcesIntegration, source)
                }),
            },
            Engine::Shared(shared) => Ok(Diagnostics::measure(
                &shared.snapshot.particles,
                &self.world,
            )),
        }
    }

    /// The fluid particles ordered by id: the same order whatever the grid did.
    pub fn particles_by_id(&self) -> Vec<Particle> {
        let mut by_id = self.particles().to_vec();
        by_id.sort_unstable_by_key(|p| p.id);
        by_id
    }

    pub fn world(&self) -> &World {
        &self.world
    }

    pub fn time_s(&self) -> f64 {
        self.time_s
    }

    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// The last step's dt (0 before the first step).
    pub fn last_dt_s(&self) -> f32 {
        self.last_dt_s
    }

    pub fn counters(&self) -> &StageCounters {
        &self.counters
    }

    /// Starts the counters afresh, after a warm-up.
    pub fn reset_counters(&mut self) {
        self.counters = StageCounters::default();
    }

    /// The domain backends' coordinator, if this backend is one.
    pub fn domains(&self) -> Option<&Domains> {
        match &self.engine {
            Engine::Domains { domains, .. } => Some(domains),
            Engine::Shared(_) => None,
        }
    }

    /// The domain backends' coordinator, for studies and tests (rebalancing on or off).
    pub fn domains_mut(&mut self) -> Option<&mut Domains> {
        match &mut self.engine {
            Engine::Domains { domains, .. } => Some(domains),
            Engine::Shared(_) => None,
        }
    }

    /// Test-only: makes a phase fail on purpose. The command line never calls this.
    #[doc(hidden)]
    pub fn inject_fault(&mut self, fault: FaultInjection) {
        Arc::make_mut(&mut self.world).fault = Some(fault);
        if let Engine::Domains { domains, .. } = &mut self.engine {
            domains.inject_fault(fault);
        }
    }
}

/// A failure of the domains in `phase` of `step`, naming the MPI rank when there are ranks.
fn domains_failed(domains: &Domains, step: u64, phase: Phase, source: BackendError) -> StepError {
    StepError {
        step,
        phase,
        rank: (domains.kind() == crate::backend::BackendKind::Mpi).then(|| source.worker()),
        source,
    }
}
