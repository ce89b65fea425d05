//! The phases of the SPH step that every backend runs: weakly compressible SPH's two,
//! (a) density and pressure, (b) forces and integration, with Antuono's diffusion a density
//! gradient pass before them; and divergence-free SPH's ([`dfsph`]), whose solves iterate two
//! of them.
//!
//! A phase is a function of (the batch to write, a read-only [`Snapshot`] of all particles with
//! its grid, the immutable [`World`]) to the new values of that batch. A particle's result reads
//! only the snapshot and its neighbour sums run in the grid's fixed order, so any split into
//! batches, on any thread, gives bitwise-identical results. There is one implementation of each
//! phase; backends only decide who computes which batch.

mod density;
pub mod dfsph;
pub mod eos;
mod forces;
pub mod near;
mod pairs;
pub mod scratch;
mod snapshot;
pub mod viscosity;
mod wall_load;
pub mod wall_pass;

pub mod timestep;

#[cfg(test)]
mod test;

use crate::boundary::Boundary;
use crate::exact_sum::ExactSum;
use crate::kernel::{Kernel, Kernels};
use crate::particle::Particle;
use glam::Vec2;

pub use dfsph::Solve;
pub use eos::Tait;
pub use scratch::{SolveConstants, StepScratch, StepScratchSlots};
pub use snapshot::{Columns, Snapshot};
pub use wall_load::add_sensor_loads;

/// One neighbour pass of a step.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Phase {
    /// WCSPH (a): density by summation and pressure from the equation of state.
    DensityPressure,
    /// WCSPH (b): pressure, viscosity and gravity forces, then one symplectic Euler step.
    ForcesIntegration,
    /// DFSPH: density by summation, the divergence solve's warm start.
    DensityDivergence,
    /// DFSPH: the pressure acceleration of a solve's current pressure.
    PressureAcceleration(Solve),
    /// DFSPH: one Jacobi update of a solve's pressure, tallying its residual.
    PressureUpdate(Solve),
    /// DFSPH: the divergence solve's velocity correction.
    DivergenceCorrection,
    /// DFSPH: viscosity and gravity, the predicted velocity.
    NonPressure,
    /// DFSPH: the density solve's warm start.
    DensityWarmStart,
    /// DFSPH: the density solve's pressure acceleration, then the positions.
    PressureIntegration,
    /// WCSPH with Antuono's diffusion: the renormalised density gradient the diffusion reads.
    DensityGradient,
    /// Over the wall particles: Adami's pressure and no-slip velocity ([`wall_pass`]).
    WallPressure,
}

impl Phase {
    /// Whether the phase writes its particles' step scratch ([`StepScratch`]) for the step's
    /// later passes: a program with one keeps a slot per particle.
    pub fn writes_step_scratch(self) -> bool {
        matches!(
            self,
            Phase::DensityGradient | Phase::DensityDivergence | Phase::DensityWarmStart
        )
    }

    /// The phase's name, as the counters, traces and failures give it.
    pub fn name(self) -> &'static str {
        match self {
            Phase::DensityPressure => "density+pressure",
            Phase::ForcesIntegration => "forces+integration",
            Phase::DensityDivergence => "density+divergence",
            Phase::PressureAcceleration(Solve::Divergence) => "divergence acceleration",
            Phase::PressureAcceleration(Solve::Density) => "density acceleration",
            Phase::PressureUpdate(Solve::Divergence) => "divergence update",
            Phase::PressureUpdate(Solve::Density) => "density update",
            Phase::DivergenceCorrection => "divergence correction",
            Phase::NonPressure => "viscosity+gravity",
            Phase::DensityWarmStart => "density warm start",
            Phase::PressureIntegration => "pressure+integration",
            Phase::DensityGradient => "density gradient",
            Phase::WallPressure => "wall pressure",
        }
    }
}

impl std::fmt::Display for Phase {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

crate::choice::choice! {
    /// Which pressure solver a run uses.
    #[derive(Default)]
    pub enum SolverKind {
        /// Weakly compressible SPH: pressure from the Tait equation of state, dt from the sound
        /// speed.
        #[default]
        Wcsph = "wcsph",
        /// Divergence-free SPH: two implicit pressure solves a step, dt from the particle spacing.
        Dfsph = "dfsph",
    }
}

impl SolverKind {
    pub const ALL: [SolverKind; 2] = [SolverKind::Wcsph, SolverKind::Dfsph];
}

/// The pressure solver and, for DFSPH, its tolerances (fractions of ρ0) and time step.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default)]
pub struct Solver {
    pub kind: SolverKind,
    /// The density solve stops when the mean predicted compression, `mean(max(ρ*/ρ0 − 1, 0))`,
    /// is at most this,
    pub density_tolerance: f32,
    /// and the largest, `max(ρ*/ρ0 − 1)`, at most this (`None`: the mean alone). The mean over
    /// a column thins out with its depth while the compression gathers at the floor, so the
    /// mean alone lets a deep column from rest take steps its solve cannot meet. Absent from the
    /// files of runs before it was an option, which the mean alone stopped: so they resume as
    /// they ran.
    #[serde(default)]
    pub density_max_error: Option<f32>,
    /// The divergence solve stops when `dt mean(max(Dρ/Dt, 0))/ρ0` is at most this.
    pub divergence_tolerance: f32,
    /// DFSPH's CFL number on the spacing: `dt = λ Δx / |v|max`.
    pub cfl_factor: f32,
    /// The share of the last step's pressure the density solve starts from, in [0, 1]
    /// ([`dfsph::density_warm_start`]). Absent from the files of runs before it was an option,
    /// which started from half: so they resume as they ran.
    #[serde(default = "Solver::half_warm_start")]
    pub density_warm_start: f32,
    /// What bounds DFSPH's step beside the CFL condition. Absent from the files of runs before
    /// it was an option, which the CFL condition alone bounded: so they resume as they ran.
    #[serde(default = "timestep::StepControl::default")]
    pub step_control: timestep::StepControl,
}

impl Solver {
    /// Iterations of the density solve: at least, at most.
    pub const DENSITY_ITERATIONS: (u32, u32) = (2, 100);
    /// Iterations of the divergence solve: at least, at most.
    pub const DIVERGENCE_ITERATIONS: (u32, u32) = (1, 100);
    /// DFSPH's longest time step, in s.
    pub const DT_MAX_S: f32 = 5e-3;

    fn half_warm_start() -> f32 {
        0.5
    }
}

impl Default for Solver {
    fn default() -> Self {
        Self {
            kind: SolverKind::Wcsph,
            density_tolerance: 0.0005,
            density_max_error: Some(0.005),
            divergence_tolerance: 0.001,
            cfl_factor: 0.4,
            density_warm_start: 1.0,
            step_control: timestep::StepControl::Cfl,
        }
    }
}

/// WCSPH's density: by summation, or integrated with the continuity equation and a diffusive
/// term ([`crate::scenario::DensityDiffusion`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum DensityModel {
    #[default]
    Summation,
    /// The continuity equation with Molteni & Colagrossi's diffusion, coefficient `δ h c0`,
    /// less the density difference a pair's `correction` expects.
    Diffusive {
        diffusion_m2_s: f32,
        correction: DiffusionCorrection,
    },
}

impl DensityModel {
    /// Whether the step needs [`Phase::DensityGradient`] before the density.
    pub fn needs_density_gradient(&self) -> bool {
        matches!(
            self,
            DensityModel::Diffusive {
                correction: DiffusionCorrection::Renormalised,
                ..
            }
        )
    }
}

/// The part of a pair's density difference the diffusion leaves alone: `G·r_ji`.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum DiffusionCorrection {
    /// A fixed gradient `G`, in kg/m⁴: the hydrostatic `ρ0 g/c0²` (Fourtakas's), zero for
    /// Molteni's own term.
    Fixed(Vec2),
    /// The mean of the pair's renormalised density gradients, `G = (⟨∇ρ⟩_i + ⟨∇ρ⟩_j)/2`
    /// (Antuono's), computed by the pass before.
    Renormalised,
}

/// What a phase needs to know about the step it belongs to.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct StepContext {
    pub step: u64,
    pub dt_s: f32,
}

/// A particle whose new values are not finite, or a fault injected on purpose.
#[derive(Clone, Debug, PartialEq, thiserror::Error, serde::Serialize, serde::Deserialize)]
#[error("particle {particle_id}: {what}")]
pub struct ParticleFault {
    pub particle_id: u32,
    pub what: String,
}

crate::choice::choice! {
    /// The walls' condition on the viscosity.
    #[derive(Default)]
    pub enum WallSlip {
        /// The walls hold the fluid next to them at rest through the viscosity (its wall term).
        #[default]
        NoSlip = "no-slip",
        /// The viscosity acts between fluid particles only: the walls push (pressure) but do not
        /// drag. The artificial viscosity `ν = α h c0 / 8` is thousands of times water's; against a
        /// wall it is a friction the flow does not have, whose boundary layer `√(ν t)` grows to
        /// centimetres where water's stays below a particle spacing. Marrone et al. 2011, "δ-SPH
        /// model for simulating violent impact flows", CMAME 200, §5, run their dam breaks so.
        FreeSlip = "free-slip",
        /// Free slip by mirrored ghost velocities (Colagrossi & Landrini 2003, "Numerical
        /// simulation of interfacial flows by smoothed particle hydrodynamics", J. Comput. Phys.
        /// 191, §2.3; Libersky et al. 1993): a wall particle moves as the fluid particle's mirror
        /// image in the wall, the tangential velocity kept and the normal one reversed, so the
        /// viscosity damps motion into and out of the wall (twice the no-slip term, normal part
        /// only) and never drags along it. Wall particles beyond a corner mirror both components.
        Mirror = "mirror",
    }
}

/// Everything the phases read and nothing writes during a run.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct World {
    /// Initial lattice spacing Δx.
    pub spacing_m: f32,
    /// Kernel support radius; the smoothing length `h` is half of it.
    pub support_m: f32,
    /// Mass of every fluid and boundary particle.
    pub particle_mass_kg: f32,
    pub eos: Tait,
    pub gravity_m_s2: Vec2,
    /// Kinematic viscosity ν of the Laplacian term; the dynamic viscosity in Müller's eq. (14)
    /// is `μ = ρ0 ν`. With Monaghan's term, water's, against no-slip walls only.
    pub kinematic_viscosity_m2_s: f32,
    /// How the fluid pairs' viscosity is modelled ([`viscosity`]).
    pub viscosity_model: viscosity::ViscosityModel,
    /// Monaghan's `α c0 h`, in m²/s (0 for the Laplacian model).
    pub artificial_viscosity_m2_s: f32,
    /// How the viscosity acts between the fluid and the walls.
    pub walls: WallSlip,
    /// How the walls' pressure is found: per pair, or by a pass over the walls.
    pub wall_pressure: wall_pass::WallPressure,
    /// Where the wall contact guard puts a particle past a wall's surface.
    pub wall_contact: crate::boundary::WallContact,
    /// How WCSPH computes density.
    pub density_model: DensityModel,
    /// The one kernel every operator takes its `W`, `∇W` and Laplacian from.
    pub kernel: Kernels,
    /// Divides the discrete pressure gradient so it is exact on the initial lattice, for a
    /// kernel whose gradient is not its `W`'s (Müller's; see `scenario::lattice_gradient_sum`);
    /// 1 for the others.
    pub pressure_gradient_normalisation: f32,
    pub boundary: Boundary,
    pub time_step: timestep::TimeStepRule,
    pub solver: Solver,
    /// The pressure sensors on the walls, read every step.
    pub sensors: Vec<crate::sensor::Sensor>,
    /// A test-only fault; see [`FaultInjection`].
    #[doc(hidden)]
    pub fault: Option<FaultInjection>,
}

impl World {
    pub fn rest_density_kg_m3(&self) -> f32 {
        self.eos.rest_density_kg_m3
    }

    pub fn smoothing_length_m(&self) -> f32 {
        0.5 * self.support_m
    }

    /// The next step for a largest speed and acceleration, by the solver's rule.
    pub fn dt_for(&self, v_max_m_s: f32, a_max_m_s2: f32) -> f32 {
        match self.solver.kind {
            SolverKind::Wcsph => self.time_step.dt_for(v_max_m_s, a_max_m_s2),
            SolverKind::Dfsph => self.time_step.incompressible_dt_for(
                self.spacing_m,
                self.solver.cfl_factor,
                Solver::DT_MAX_S,
                v_max_m_s,
                a_max_m_s2,
            ),
        }
    }
}

/// A fault injected on purpose, to test that backends stop cleanly. Set only from tests through
/// [`crate::sim::Simulation::inject_fault`]; nothing on the command line reaches it.
#[doc(hidden)]
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct FaultInjection {
    pub step: u64,
    pub phase: Phase,
    pub particle_id: u32,
    pub kind: FaultKind,
}

#[doc(hidden)]
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum FaultKind {
    Panic,
    NotANumber,
    /// A finite value far too large (10³⁰): a particle that runs away without ceasing to be a
    /// number.
    Huge,
    /// A finite value of the opposite sign: a density below zero, as a particle that diverged
    /// under the continuity equation reaches.
    Negated,
    /// On the domain backends: domain `domain` stops answering from step `step` on.
    Silent {
        domain: usize,
    },
    /// On the domain backends: domain `domain` fails to send its particles from step `step` on.
    FailGather {
        domain: usize,
    },
}

impl FaultInjection {
    /// Applies the fault if it is due for this particle: panics, or poisons `value`.
    fn apply(&self, phase: Phase, ctx: StepContext, particle_id: u32, value: &mut f32) {
        if self.step == ctx.step && self.phase == phase && self.particle_id == particle_id {
            match self.kind {
                FaultKind::Panic => panic!("injected fault in particle {particle_id}"),
                FaultKind::NotANumber => *value = f32::NAN,
                FaultKind::Huge => *value = 1e30,
                FaultKind::Negated => *value = -*value,
                FaultKind::Silent { .. } | FaultKind::FailGather { .. } => {}
            }
        }
    }
}

/// Runs `phase` for the particles `first..first + out.len()` of `snapshot`, writing every field of
/// `out`; what no particle field holds (a solve's residual, the wall contact guard's
/// corrections) the phase adds to `tally`. The one phase function that every backend calls.
pub fn run_phase(
    phase: Phase,
    out: &mut [Particle],
    first: usize,
    snapshot: &Snapshot,
    world: &World,
    ctx: StepContext,
    tally: &mut PhaseTally,
) -> Result<(), ParticleFault> {
    let mine = (&snapshot.particles[first..first + out.len()], first);
    crate::with_kernel!(&world.kernel, |kernel| {
        phase_with(kernel, phase, out, mine, snapshot, world, ctx, tally)
    })
}

/// What a phase tallies as it computes, which no particle field holds: a solve's residual
/// (exact sums and the largest, so that any split of the particles merges to the same bits) and
/// the wall contact guard's corrections. The engines merge it into the pass's reduction.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PhaseTally {
    pub residual_sum: ExactSum,
    pub residual_count: u64,
    /// The largest residual (a residual is never negative, so 0 over none).
    pub residual_max: f32,
    pub wall_contacts: u64,
}

impl PhaseTally {
    /// Adds one particle's residual.
    pub fn add_residual(&mut self, error: f32) {
        self.residual_sum.add_f32(error);
        self.residual_count += 1;
        self.residual_max = self.residual_max.max(error);
    }
}

/// A batch's particles as the snapshot holds them, and the index of the first.
type Mine<'a> = (&'a [Particle], usize);

/// [`run_phase`] with the run's kernel as its own type.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn phase_with<K: Kernel>(
    kernel: &K,
    phase: Phase,
    out: &mut [Particle],
    mine: Mine,
    snapshot: &Snapshot,
    world: &World,
    ctx: StepContext,
    tally: &mut PhaseTally,
) -> Result<(), ParticleFault> {
    match phase {
        Phase::DensityPressure => {
            density::density_pressure(out, mine, snapshot, kernel, world, ctx)
        }
        Phase::ForcesIntegration => {
            forces::forces_integration(out, mine, snapshot, kernel, world, ctx, tally)
        }
        Phase::DensityDivergence => {
            dfsph::density_divergence(out, mine, snapshot, kernel, world, ctx)
        }
        Phase::PressureAcceleration(solve) => {
            dfsph::acceleration(solve, out, mine, snapshot, kernel, world)
        }
        Phase::PressureUpdate(solve) => {
            dfsph::update(solve, out, mine, snapshot, kernel, world, ctx, tally)
        }
        Phase::DivergenceCorrection => {
            dfsph::divergence_correction(out, mine, snapshot, kernel, world, ctx)
        }
        Phase::NonPressure => dfsph::non_pressure(out, mine, snapshot, kernel, world, ctx),
        Phase::DensityWarmStart => {
            dfsph::density_warm_start(out, mine, snapshot, kernel, world, ctx)
        }
        Phase::PressureIntegration => {
            dfsph::pressure_integration(out, mine, snapshot, kernel, world, ctx, tally)
        }
        Phase::DensityGradient => density::density_gradient(out, mine, snapshot, kernel, world),
        Phase::WallPressure => unreachable!("the wall pass runs over the walls (wall_pass)"),
    }
}

/// The fault of the first particle of `written` (a pass's batch, in its order) whose values are
/// not all finite, or whose density is not positive (a particle that has diverged: no equation
/// of state holds there, and the run would otherwise limp on until its time step collapses).
/// Checked once the batch is written, with no branch per particle or value (`0 v` is ±0 for a
/// finite `v`, NaN otherwise): a branch per particle inside the pass's loop cost more than a
/// trivial pass's copy (`docs/bench/pass-overhead.txt`). The message is built out of line.
#[inline(always)]
fn check_written(written: &[Particle], phase: Phase) -> Result<(), ParticleFault> {
    let sound = |p: &Particle| {
        let residue = p.values().iter().fold(0.0f32, |sum, v| sum + v * 0.0);
        residue == 0.0 && p.density_kg_m3 > 0.0
    };
    if written.iter().fold(true, |all, p| all & sound(p)) {
        Ok(())
    } else {
        let first = written
            .iter()
            .find(|p| !sound(p))
            .expect("an unsound particle");
        Err(not_finite(first, phase))
    }
}

#[cold]
#[inline(never)]
fn not_finite(p: &Particle, phase: Phase) -> ParticleFault {
    let finite = p.values().iter().all(|v| v.is_finite());
    let what = match finite {
        true => "a density that is not positive",
        false => "a non-finite value",
    };
    ParticleFault {
        particle_id: p.id,
        what: format!(
            "{what} after {phase}: position {} m, velocity {} m/s, density {} kg/m³, pressure {} Pa, divergence pressure {} Pa",
            p.position_m, p.velocity_m_s, p.density_kg_m3, p.pressure_pa, p.divergence_pressure_pa
        ),
    }
}
