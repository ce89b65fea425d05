//! Scenario presets: a tank, blocks of water at rest, and the physics to run them with.
//!
//! A scenario's geometry is given in metres. The resolution (`--particles` or `--spacing`) picks
//! the lattice spacing Δx; everything else derives from it: the kernel support, the particle mass,
//! the number of wall layers, the sound speed and with it the time step.

mod build;
mod dam_break;
mod drop;
mod hydrostatic;
pub mod lobovsky;
pub mod memory;

pub use build::build_checked;

use crate::kernel::KernelKind;
use crate::particle::Particle;
use crate::sensor::SensorSpec;
use crate::solver::World;
use crate::solver::viscosity::ViscosityModel;
use crate::solver::wall_pass::WallPressure;
use glam::Vec2;
use serde::{Deserialize, Serialize};

pub use crate::solver::WallSlip;

crate::choice::choice! {
    /// The presets `sph2d run --scenario` knows.
    pub enum ScenarioKind {
        /// The collapse of a water column (Martin & Moyce 1952; Koshizuka & Oka 1996).
        DamBreak = "dam-break",
        /// A tank of water at rest, for the hydrostatic pressure test.
        Hydrostatic = "hydrostatic",
        /// A block of water falling into a pool.
        Drop = "drop",
        /// The dam break of Lobovský et al. 2014, with pressure sensors on the impact wall.
        Lobovsky = "lobovsky",
    }
}

impl ScenarioKind {
    /// Every preset, in the order `sph2d scenarios` lists them.
    pub const ALL: [ScenarioKind; 4] = [
        ScenarioKind::DamBreak,
        ScenarioKind::Hydrostatic,
        ScenarioKind::Drop,
        ScenarioKind::Lobovsky,
    ];

    /// The physics this preset runs with by default under WCSPH: [`Self::physics_for`].
    pub fn physics(self) -> Physics {
        self.physics_for(crate::solver::SolverKind::Wcsph)
    }

    /// The physics this preset runs with by default under `solver`.
    ///
    /// Both solvers run the engineering formulation ([`Physics::default`]): Wendland's kernel and
    /// Monaghan's viscosity. DFSPH keeps its own walls (the wall pass is WCSPH's) and sums its
    /// density, so it runs a preset without WCSPH's diffusion; its step is steered by its
    /// density solve's iterations ([`crate::solver::timestep::StepControl::Iterations`]), which
    /// is what lets it run Monaghan's small viscosity: under the CFL step alone the column's
    /// first 5 ms steps ran its solves out of iterations (docs/bench/dfsph-step-control.txt).
    /// Lobovský's tank has free-slip walls: its front runs 1.01 m along the floor, and a
    /// viscosity's drag there would bring it to the wall late; WCSPH's density diffusion
    /// (Fourtakas's), without which its wall pressure is noise (REPORT §5.8); DFSPH's density
    /// solve starts from half the last step's pressure, as SPlisHSPlasH's does: all of it makes
    /// the wall pressure noisier ([`crate::solver::dfsph::density_warm_start`]).
    pub fn physics_for(self, solver: crate::solver::SolverKind) -> Physics {
        let mut physics = Physics::default();
        physics.solver.kind = solver;
        if self == ScenarioKind::Lobovsky {
            physics.walls = WallSlip::FreeSlip;
            physics.density_diffusion = DensityDiffusion::Fourtakas;
            physics.solver.density_warm_start = 0.5;
        }
        if solver == crate::solver::SolverKind::Dfsph {
            physics.wall_pressure = WallPressure::PerPair;
            physics.density_diffusion = DensityDiffusion::None;
            physics.solver.step_control = crate::solver::timestep::StepControl::Iterations;
        }
        physics
    }

    pub fn geometry(self) -> Geometry {
        match self {
            ScenarioKind::DamBreak => dam_break::geometry(),
            ScenarioKind::Hydrostatic => hydrostatic::geometry(),
            ScenarioKind::Drop => drop::geometry(),
            ScenarioKind::Lobovsky => lobovsky::geometry(lobovsky::WATER_HEIGHT_M),
        }
    }
}

/// An axis-aligned rectangle of water, `min_m..max_m`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Block {
    pub min_m: Vec2,
    pub max_m: Vec2,
}

impl Block {
    fn area_m2(&self) -> f32 {
        let e = self.max_m - self.min_m;
        e.x * e.y
    }
}

/// What a preset fixes: the tank, the water, and the speed the flow can reach.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Geometry {
    /// The length the spacing divides exactly (the dam break's column width L).
    pub base_length_m: f32,
    /// The tank's inner width and height; its inner bottom-left corner is the origin.
    pub tank_m: Vec2,
    pub blocks: Vec<Block>,
    /// The fastest flow expected is `speed_factor √(g speed_height_m)`: a gravity wave or a
    /// free fall, so it scales with the configured gravity. It sets the sound speed (see
    /// [`Physics::sound_speed_factor`]).
    pub speed_factor: f32,
    pub speed_height_m: f32,
    /// Simulated time a run covers unless `--until` or `--steps` says otherwise.
    pub default_until_s: f64,
    /// Pressure sensors on the walls (absent from the files of runs before them: none).
    #[serde(default)]
    pub sensors: Vec<SensorSpec>,
}

impl Geometry {
    /// Sets the lengths a preset derives from its water to those of the blocks now: what the
    /// spacing divides, the first block's shorter side (each preset's column width, depth or
    /// pool depth), and the height the fastest flow falls from, the highest block's top (each
    /// preset's). The blocks must be non-empty boxes ([`crate::config::check_blocks`]).
    pub fn fit_lengths_to_blocks(&mut self) {
        let first = self.blocks[0].max_m - self.blocks[0].min_m;
        self.base_length_m = first.min_element();
        self.speed_height_m = self.blocks.iter().map(|b| b.max_m.y).fold(0.0, f32::max);
    }

    /// The fastest flow expected under gravity `gravity_m_s2`.
    pub fn expected_speed_m_s(&self, gravity_m_s2: f32) -> f32 {
        self.speed_factor * (gravity_m_s2 * self.speed_height_m).sqrt()
    }

    /// `H`, the height of the tallest block of water: the scale of the sensors' `t√(g/H)`
    /// and `p/(ρ0 g H)`.
    pub fn water_height_m(&self) -> f32 {
        self.blocks
            .iter()
            .map(|b| b.max_m.y - b.min_m.y)
            .fold(0.0, f32::max)
    }
}

/// The physical model's parameters (SI units).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Physics {
    pub rest_density_kg_m3: f32,
    pub gravity_m_s2: f32,
    /// `c0` as a multiple of the scenario's expected speed; at least 10 keeps density within ~1%.
    pub sound_speed_factor: f32,
    /// The dimensionless viscosity α of the model [`Physics::viscosity`]: Monaghan's `Π_ij`
    /// (0.01 by default, as Marrone et al. 2011), or the Laplacian's `ν = α h c0 / 8`, the 2D
    /// equivalence of Monaghan's α (Monaghan 2005, "Smoothed particle hydrodynamics",
    /// Rep. Prog. Phys. 68, §4.4; 0.1 by default, the seed's).
    pub viscosity_alpha: f32,
    /// Kernel support radius as a multiple of the spacing: each kernel's
    /// [`KernelKind::default_support_factor`] unless told otherwise.
    pub support_factor: f32,
    /// The kernel every operator uses (absent from the files of runs before it was a choice:
    /// Müller's).
    #[serde(default)]
    pub kernel: KernelKind,
    /// How the fluid's viscosity is modelled (absent from the files of runs before it was a
    /// choice: the Laplacian).
    #[serde(default)]
    pub viscosity: ViscosityModel,
    /// How the walls' pressure is found (absent from the files of runs before it was a
    /// choice: per pair).
    #[serde(default)]
    pub wall_pressure: WallPressure,
    /// Where the wall contact guard puts a particle past a wall (absent from the files of runs
    /// before it was a choice: on the surface).
    #[serde(default)]
    pub wall_contact: crate::boundary::WallContact,
    /// Whether the viscosity acts between the fluid and the walls (absent from the files of
    /// runs before it was a choice: no-slip).
    #[serde(default)]
    pub walls: WallSlip,
    /// WCSPH's density diffusion (absent from runs before it was a choice: none).
    #[serde(default)]
    pub density_diffusion: DensityDiffusion,
    /// The diffusion's δ.
    #[serde(default = "default_diffusion_delta")]
    pub diffusion_delta: f32,
    pub cfl_factor: f32,
    /// The pressure solver (absent from the files of runs before it was a choice: WCSPH).
    #[serde(default)]
    pub solver: crate::solver::Solver,
}

impl Default for Physics {
    fn default() -> Self {
        Self {
            rest_density_kg_m3: 1000.0,
            gravity_m_s2: 9.81,
            sound_speed_factor: 10.0,
            viscosity_alpha: ViscosityModel::Artificial.default_alpha(),
            support_factor: KernelKind::WendlandC2.default_support_factor(),
            kernel: KernelKind::WendlandC2,
            viscosity: ViscosityModel::Artificial,
            wall_pressure: WallPressure::Adami,
            wall_contact: crate::boundary::WallContact::Hold,
            walls: WallSlip::NoSlip,
            density_diffusion: DensityDiffusion::None,
            diffusion_delta: default_diffusion_delta(),
            cfl_factor: 0.25,
            solver: crate::solver::Solver::default(),
        }
    }
}

fn default_diffusion_delta() -> f32 {
    0.1
}

crate::choice::choice! {
    /// WCSPH's density: summation, or the continuity equation with a diffusive term.
    #[derive(Default)]
    pub enum DensityDiffusion {
        /// Summation density (Müller et al. 2003 eq. (3)), no diffusion.
        #[default]
        None = "none",
        /// The continuity equation, `Dρ_i/Dt = Σ_j m (v_i − v_j)·∇W_ij + D_i`, with the diffusive
        /// term of Molteni & Colagrossi 2009, "A simple procedure to improve the pressure
        /// evaluation in hydrodynamic context using the SPH", Comput. Phys. Commun. 180, eq. (9):
        /// `D_i = 2 δ h c0 Σ_j (ρ_j − ρ_i) (r_ji·∇_i W_ij)/|r_ij|² V_j`, fluid pairs only, with
        /// `|r_ij|²` at least `0.04 h²` (`solver::density`).
        Molteni = "molteni",
        /// Molteni's term less the hydrostatic density difference, `ρ_j − ρ_i − ρ0 g·r_ji/c0²`
        /// (Fourtakas et al. 2019, "Local uniform stencil (LUST) boundary condition for arbitrary
        /// 3-D boundaries in parallel smoothed particle hydrodynamics (SPH) models", Comput. Fluids
        /// 190, eq. (12), linearised): at rest the term vanishes, where Molteni's pulls the density
        /// near the floor towards the bulk's.
        Fourtakas = "fourtakas",
        /// Molteni's term less the pair's density difference along the mean of its two particles'
        /// renormalised gradients (Antuono et al. 2010, "Free-surface flows solved by means of SPH
        /// schemes with numerical diffusive terms", Comput. Phys. Commun. 181, the δ-SPH scheme, as
        /// Antuono, Colagrossi & Marrone 2012, Comput. Phys. Commun. 183, write it out):
        /// `D_i = 2 δ h c0 Σ_j (ρ_j − ρ_i − ½(⟨∇ρ⟩_i + ⟨∇ρ⟩_j)·r_ji)(r_ji·∇_i W_ij)/|r_ij|² V_j`,
        /// `⟨∇ρ⟩_i = L_i Σ_j (ρ_j − ρ_i) ∇_i W_ij V_j`, `L_i = (Σ_j r_ji ⊗ ∇_i W_ij V_j)⁻¹`, fluid
        /// pairs only (the gradient's kernel and volumes as the density gradient pass takes them).
        /// The term vanishes on any linear density field, the hydrostatic one without being told g,
        /// at the cost of one more neighbour pass a step.
        Antuono = "antuono",
    }
}

/// How fine to resolve the water.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum Resolution {
    /// About this many fluid particles.
    Particles(u64),
    /// This lattice spacing in metres (adjusted to divide the scenario's base length).
    Spacing(f32),
}

/// A scenario ready to run: its world and its particles at rest.
#[derive(Clone, Debug)]
pub struct Setup {
    pub kind: ScenarioKind,
    pub geometry: Geometry,
    pub physics: Physics,
    /// Shared with the simulation that runs it, rather than copied: its walls and their grid
    /// are held once.
    pub world: std::sync::Arc<World>,
    pub particles: Vec<Particle>,
    /// What a run of it will allocate (see [`memory::Estimate::bytes`]).
    pub memory: memory::Estimate,
}

impl Setup {
    /// How many fluid particles it has, also once a simulation has taken them (the estimate
    /// counts them exactly, from the same blocks the particles are laid out in).
    pub fn fluid_particles(&self) -> usize {
        self.memory.fluid_particles as usize
    }
}

#[derive(Debug, thiserror::Error, PartialEq)]
pub enum SetupError {
    #[error("{0}")]
    Resolution(String),
    #[error(
        "{particles} particles and {cells} grid cells need about {needed_mib} MiB, but {limit} allows {available_mib} MiB; {}",
        if *grid_costs_more {
            "most of it is the neighbour grid, which covers the whole tank, not only the water: use a smaller tank or a larger --spacing"
        } else {
            "use fewer --particles, a larger --spacing or a smaller tank"
        }
    )]
    TooLarge {
        particles: u64,
        cells: u64,
        needed_mib: u64,
        available_mib: u64,
        /// Which limit: the memory available, the cgroup's limit, or the address-space limit.
        limit: &'static str,
        /// Whether the grid's cells cost more than the fluid particles: the tank is the cause.
        grid_costs_more: bool,
    },
    #[error(
        "the neighbour grid would have {cells} cells, more than its 32-bit cell indices reach (4,294,967,295): it covers the whole tank in cells of the kernel's support, so use a smaller tank, a larger --spacing or fewer --particles"
    )]
    TooManyCells { cells: u64 },
    #[error(
        "the neighbour grid would have {cells} cells for {particles} particles: it covers the whole tank in cells of the kernel's support, so a run's time and memory would grow with the tank, not the water (which fills {water_percent:.2e}% of it); use a smaller tank, or particles at least {spacing_to_fit_m:.3e} m apart"
    )]
    SparseGrid {
        cells: u64,
        particles: u64,
        water_percent: f64,
        /// The spacing at which the grid has at most [`SPARSE_GRID_CELLS`] cells.
        spacing_to_fit_m: f64,
    },
}

/// A grid of up to this many cells is always allowed (16 MiB of cell starts, a millisecond to
/// clear); a larger one at most [`CELLS_PER_PARTICLE`] per particle, fluid and wall. The
/// presets have about one cell per particle.
pub const SPARSE_GRID_CELLS: f64 = (1u64 << 22) as f64;
pub const CELLS_PER_PARTICLE: f64 = 16.0;

/// Builds `kind` at `resolution`.
pub fn build(
    kind: ScenarioKind,
    resolution: Resolution,
    physics: Physics,
) -> Result<Setup, SetupError> {
    build_with(kind, kind.geometry(), resolution, physics)
}

/// Builds `kind` with its geometry replaced by `geometry` (from a config file).
pub fn build_with(
    kind: ScenarioKind,
    geometry: Geometry,
    resolution: Resolution,
    physics: Physics,
) -> Result<Setup, SetupError> {
    build_checked(
        kind,
        geometry,
        resolution,
        physics,
        memory::BackendCost::default(),
    )
}

#[cfg(test)]
mod test;
