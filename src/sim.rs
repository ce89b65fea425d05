//! The driver: one step is the step's [program](crate::program), run segment by segment on an
//! [engine](crate::engine) (the shared snapshot of a batch backend, or the domains), with every
//! decision (the time step, a loop's convergence) taken here on the engine's combined,
//! order-free reduction.

use crate::backend::{BackendConfig, BackendError, EngineConfig};
use crate::diagnostics::Diagnostics;
use crate::domains::Domains;
use crate::engine::{Engine, Failure, SharedSnapshot};
use crate::particle::Particle;
use crate::program::{Cursor, Next, Program, Reduction};
use crate::scenario::Setup;
use crate::solver::dfsph::Solve;
use crate::solver::timestep::StepControl;
use crate::solver::{FaultInjection, Phase, SolverKind, StepContext, World};
use crate::stats::StageCounters;
use std::sync::Arc;

#[derive(Debug, thiserror::Error, PartialEq)]
#[error("step {step}, phase {phase}{}", .rank.map_or(String::new(), |r| format!(" (MPI rank {r})")))]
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
    program: Program,
    engine: Box<dyn Engine>,
    fixed_dt_s: Option<f32>,
    /// The simulated time the run ends at: the step that would pass it is cut to it.
    end_s: Option<f64>,
    /// The last step's final reduction (the particles now): what the next dt is chosen from.
    reduction: Reduction,
    /// The wall contact guard's corrections from the run's start, summed over every segment.
    wall_contacts: u64,
    time_s: f64,
    steps: u64,
    last_dt_s: f32,
    counters: StageCounters,
    /// The program's loops: their stage and their maximum iterations.
    loops: Vec<(usize, u32)>,
    /// The iterations each loop took in the last step.
    iterations: Vec<u32>,
    /// Which of the loops is the density solve (DFSPH), whose iterations steer the step.
    density_loop: Option<usize>,
    /// The bound the solver's step control sets on the next step ([`StepControl`]); infinite
    /// where it sets none.
    dt_bound_s: f32,
}

pub use crate::io::checkpoint::Clock;

/// Why a simulation could not start.
#[derive(Debug, thiserror::Error)]
pub enum StartError {
    #[error("cannot start the backend's threads")]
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
    /// holds them once). Every engine sorts them into the grid at once, so [`Self::particles`]
    /// is in the grid's order from the start, whichever backend computes.
    pub fn start(
        setup: &Setup,
        config: &BackendConfig,
        fixed_dt_s: Option<f32>,
        particles: Vec<Particle>,
    ) -> Result<Self, StartError> {
        let program = Program::for_world(&setup.world);
        Self::with_program(setup, config, fixed_dt_s, particles, program)
    }

    /// Starts as [`Self::start`] does, each step running `program`: for tests of the engines.
    #[doc(hidden)]
    pub fn with_program(
        setup: &Setup,
        config: &BackendConfig,
        fixed_dt_s: Option<f32>,
        particles: Vec<Particle>,
        program: Program,
    ) -> Result<Self, StartError> {
        let world = Arc::clone(&setup.world);
        let fluid_particles = particles.len();
        let loops: Vec<(usize, u32)> = program.loops().collect();
        let density_loop = program.loop_solving(Solve::Density);
        // What the last step would have left: the particles as they are (no wall pass yet).
        let mut reduction = Reduction::default();
        program.final_reduce().add(
            &particles,
            &particles,
            &Default::default(),
            &world,
            &mut reduction,
        );
        let engine: Box<dyn Engine> = match config.engine() {
            EngineConfig::Domains(domains) => Box::new(Domains::start(
                particles,
                world.clone(),
                Arc::new(program.clone()),
                &domains,
            )?),
            EngineConfig::Batches(batches) => Box::new(SharedSnapshot::new(
                batches.start()?,
                world.clone(),
                &program,
                particles,
            )),
        };
        Ok(Self {
            fluid_particles,
            program,
            engine,
            fixed_dt_s,
            end_s: None,
            reduction,
            wall_contacts: 0,
            time_s: 0.0,
            steps: 0,
            last_dt_s: 0.0,
            counters: StageCounters::default(),
            iterations: vec![0; loops.len()],
            loops,
            density_loop,
            dt_bound_s: Self::step_control(&world).first_bound_s(
                world.solver.density_tolerance,
                world.spacing_m,
                world.gravity_m_s2.length(),
            ),
            world,
        })
    }

    /// Continues from a checkpoint: `particles` in their snapshot order, as saved.
    pub fn restore(
        setup: &Setup,
        config: &BackendConfig,
        fixed_dt_s: Option<f32>,
        particles: Vec<Particle>,
        clock: Clock,
    ) -> Result<Self, StartError> {
        let mut sim = Self::start(setup, config, fixed_dt_s, particles)?;
        sim.wall_contacts = clock.wall_contacts;
        sim.steps = clock.steps;
        sim.time_s = clock.time_s;
        sim.last_dt_s = clock.last_dt_s;
        sim.dt_bound_s = clock.dt_bound_s;
        Ok(sim)
    }

    /// The clock now, as a checkpoint keeps it.
    pub fn clock(&self) -> Clock {
        Clock {
            steps: self.steps,
            time_s: self.time_s,
            last_dt_s: self.last_dt_s,
            wall_contacts: self.wall_contacts,
            dt_bound_s: self.dt_bound_s,
        }
    }

    /// The step control a world's solver runs: WCSPH's step is the CFL condition's alone.
    fn step_control(world: &World) -> StepControl {
        match world.solver.kind {
            SolverKind::Wcsph => StepControl::Cfl,
            SolverKind::Dfsph => world.solver.step_control,
        }
    }

    /// Advances one time step: the program's segments on the engine, each decision taken here
    /// on the combined reduction.
    pub fn step(&mut self) -> Result<(), StepError> {
        let _step = tracing::info_span!("step", step = self.steps).entered();
        let (v, a) = self.reduction.maxima();
        let mut dt_s = self
            .fixed_dt_s
            .unwrap_or_else(|| self.world.dt_for(v, a).min(self.dt_bound_s));
        let full_dt_s = dt_s;
        // The last step ends on the target, not past it (a fixed 1 s step went from 0 to 1 s
        // of a run asked to stop at 0.3 s); the clock is set to the target exactly, so that no
        // sliver of a step follows from rounding dt to f32.
        let mut end = None;
        if let Some(end_s) = self.end_s.filter(|&end_s| end_s > self.time_s) {
            let left_s = end_s - self.time_s;
            if self.time_s + dt_s as f64 >= end_s {
                dt_s = (left_s as f32).max(f32::MIN_POSITIVE);
                end = Some(end_s);
            } else if self.fixed_dt_s.is_none() && left_s < 2.0 * dt_s as f64 {
                // Nor is the last step a sliver of the one the run chose: with the target less
                // than two steps away, the two left share it. A DFSPH step's pressure removes the
                // compression left from earlier steps within the step, as 1/dt²: a last step a
                // fifth as long read 20 times the pressure at the walls' sensors.
                dt_s = (0.5 * left_s) as f32;
            }
        }
        let ctx = StepContext {
            step: self.steps,
            dt_s,
        };
        let mut at = Cursor::START;
        self.iterations.fill(0);
        loop {
            let reduction = self
                .engine
                .run_segment(&self.program, at, ctx, &mut self.counters)
                .map_err(|f| self.failed(f))?;
            self.counters.segments += 1;
            self.wall_contacts += reduction.wall_contacts;
            if let Some(stage) = self.program.loop_ending(at)
                && let Some(k) = self.loops.iter().position(|(s, _)| *s == stage)
            {
                self.iterations[k] += 1;
            }
            match self.program.next(at, &reduction) {
                Next::Segment(next) => at = next,
                Next::EndOfStep => {
                    self.reduction = reduction;
                    break;
                }
            }
        }
        self.advanced(dt_s);
        // From the step as chosen, not as cut to the run's end: a resume past the end goes on as
        // a longer run would have.
        if let Some(k) = self.density_loop {
            self.dt_bound_s =
                Self::step_control(&self.world).next_bound_s(full_dt_s, self.iterations[k]);
        }
        if let Some(end) = end {
            self.time_s = end;
        }
        Ok(())
    }

    /// Ends the run's clock at `end_s`: the step that would pass it is cut to reach it.
    pub fn end_at(&mut self, end_s: Option<f64>) {
        self.end_s = end_s;
    }

    /// The iterations each of the program's loops took in the last step, in the program's
    /// order (DFSPH: the divergence solve's, then the density solve's; none for WCSPH).
    pub fn last_iterations(&self) -> &[u32] {
        &self.iterations
    }

    /// Whether the last step's loops ran their maximum iterations.
    pub fn last_step_maxed(&self) -> bool {
        self.loops
            .iter()
            .zip(&self.iterations)
            .any(|((_, max), n)| n >= max)
    }

    /// The engine's failure in this step.
    fn failed(&self, failure: Failure) -> StepError {
        StepError {
            step: self.steps,
            phase: failure.phase,
            source: failure.source,
            rank: failure.rank,
        }
    }

    /// The clock after a step of `dt_s`.
    fn advanced(&mut self, dt_s: f32) {
        self.time_s += dt_s as f64;
        self.last_dt_s = dt_s;
        self.steps += 1;
        self.counters.steps += 1;
    }

    /// The fluid particles, in the grid's order: by the cell each was last sorted into, then by
    /// id. The domains are asked for them only when this is called, once per step at most; a
    /// gather that fails is the run's failure.
    pub fn particles(&self) -> Result<&[Particle], StepError> {
        self.engine.particles().map_err(|f| self.failed(f))
    }

    /// The sensors' readings of the last step, in Pa, in the world's order: the pressure the
    /// step applied, merged exactly from every domain's or batch's part.
    pub fn sensor_readings_pa(&self) -> Vec<f64> {
        let none = crate::sensor::SensorSums::default();
        let sums = self.reduction.sensors.as_deref().unwrap_or(&none);
        sums.readings_pa(&self.world.sensors)
    }

    /// How many fluid particles there are, without asking the domains for them.
    pub fn fluid_particles(&self) -> usize {
        self.fluid_particles
    }

    /// The series' measurements of the particles now: the domains tally their own (the same
    /// bits as measuring them gathered), the other backends measure their snapshot.
    pub fn diagnostics(&self) -> Result<Diagnostics, StepError> {
        let measured = self.engine.measure().map_err(|f| self.failed(f))?;
        Ok(Diagnostics {
            wall_contacts: self.wall_contacts,
            ..measured
        })
    }

    /// The fluid particles ordered by id: the same order whatever the grid did.
    pub fn particles_by_id(&self) -> Result<Vec<Particle>, StepError> {
        let mut by_id = self.particles()?.to_vec();
        by_id.sort_unstable_by_key(|p| p.id);
        Ok(by_id)
    }

    pub fn world(&self) -> &World {
        &self.world
    }

    pub fn time_s(&self) -> f64 {
        self.time_s
    }

    /// The wall contact guard's corrections from the run's start.
    pub fn wall_contacts(&self) -> u64 {
        self.wall_contacts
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
        self.engine.as_any().downcast_ref()
    }

    /// The domain backends' coordinator, for studies and tests (rebalancing on or off).
    pub fn domains_mut(&mut self) -> Option<&mut Domains> {
        self.engine.as_any_mut().downcast_mut()
    }

    /// Test-only: makes a phase fail on purpose. The command line never calls this.
    #[doc(hidden)]
    pub fn inject_fault(&mut self, fault: FaultInjection) {
        self.engine.inject_fault(fault);
    }
}
