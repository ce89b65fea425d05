//! Divergence-free SPH (DFSPH): Bender & Koschier 2015, "Divergence-free smoothed particle
//! hydrodynamics", SCA '15, and 2017, "Divergence-free SPH for incompressible and viscous
//! fluids", IEEE TVCG 23(3) (BK17), in the matrix-free form SPlisHSPlasH implements: each solve
//! is a relaxed, projected Jacobi iteration on the pressure, two neighbour passes per iteration
//! (the pressure acceleration, then the pressure update with its residual).
//!
//! The step ([`crate::program::Program::dfsph`]): summation density and the divergence solve's
//! warm start; the divergence solve (BK17 Algorithm 2) and its velocity correction; viscosity and
//! gravity; the density solve's source and warm start; the density solve (BK17 Algorithm 3);
//! the pressure acceleration of its result, and the positions.
//!
//! Notation, SI units: `V = m/ρ0` the rest volume of every fluid and wall particle (the walls are
//! the fluid's lattice continued, with the fluid's mass, so a particle at rest by a wall sees a
//! full kernel; Akinci's volumes from the walls' own number density, `1/Σ_k W_bk`, would give
//! the layer facing the water more than its lattice share, its wall neighbours being on one
//! side only), `∇W_ij` the gradient of the run's kernel (every operator's), `π_i = p_i/ρ_i²`.
//! The pressure acceleration is the symmetric form
//! `a_i = −m Σ_j (π_i + π_j) ∇W_ij − m Σ_b π_i ∇W_ib` (Monaghan 1992 §3; for Müller's set
//! divided, as WCSPH's, by its gradient's lattice normalisation, 1 for a consistent kernel;
//! walls after Akinci et al. 2012, "Versatile rigid-fluid coupling for incompressible SPH",
//! ACM TOG 31(4), eq. (10): the wall mirrors the particle's own pressure). Its divergence,
//! `Σ_j V (a_i − a_j)·∇W_ij + Σ_b V a_i·∇W_ib`, is the density change it causes (BK17 eq. (12)),
//! and its derivative in `p_i` is `−ρ0 S_i/ρ_i²` (times the normalisation) with
//! `S_i = |Σ_j V ∇W_ij + Σ_b V ∇W_ib|² + Σ_j |V ∇W_ij|²`, the denominator of BK17's factor
//! α_i (eq. (11)). Every particle's result reads the previous pass only, in the grid's fixed
//! order, so every split computes the same bits; the residuals are tallied exactly
//! ([`Reduction::error_sum`]), so every engine takes the same iterations.

use super::pairs::{self, Pairs, splat};
use super::viscosity::{ViscosityModel, ViscousSums};
use super::{
    Mine, ParticleFault, Phase, PhaseTally, Snapshot, SolveConstants, StepContext, StepScratch,
    WallSlip, World,
};
use crate::kernel::Kernel;
use crate::lanes::{Column, sum_lanes};
use crate::particle::Particle;
use glam::Vec2;
use wide::f32x8;

/// Which pressure a solve iterates.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub enum Solve {
    /// The divergence solve: its pressure makes the velocity field divergence-free.
    Divergence,
    /// The density solve: its pressure brings the predicted density back to ρ0.
    Density,
}

impl Solve {
    /// The solve's pressure of `p`, in Pa.
    fn pressure_pa(self, p: &Particle) -> f32 {
        match self {
            Solve::Divergence => p.divergence_pressure_pa,
            Solve::Density => p.pressure_pa,
        }
    }

    fn set_pressure_pa(self, p: &mut Particle, value: f32) {
        match self {
            Solve::Divergence => p.divergence_pressure_pa = value,
            Solve::Density => p.pressure_pa = value,
        }
    }
}

/// The Jacobi relaxation ω (SPlisHSPlasH's 0.5).
pub const RELAXATION: f32 = 0.5;
/// The share of the last step's divergence pressure the divergence solve starts from: half, as
/// SPlisHSPlasH does. All of it left a tank at rest with its pressure 3.5% of ρ0 g H low: a
/// uniform offset leaves the bulk's residual unchanged, the mean tolerance does not see it, and
/// a full warm start carries it from step to step (`docs/bench/dfsph-warm-start.txt`).
pub const DIVERGENCE_WARM_START: f32 = 0.5;
/// Fewer neighbours than this (fluid and wall, in 2D) and a particle is left out of the
/// divergence solve: its velocity divergence is not resolved (SPlisHSPlasH's rule in 2D).
pub const MIN_NEIGHBOURS: u32 = 7;
/// Below this `S_i` (in 1/m²) a particle has no neighbours to push and keeps its pressure.
const S_MIN: f32 = 1e-9;
/// The divergence solve's source of a particle left out of it (a source is never negative).
const LEFT_OUT: f32 = -1.0;

/// The neighbour sums of one particle: see the module's notation.
struct Sums {
    /// `Σ_j V ∇W_ij + Σ_b V ∇W_ib`, 1/m.
    gradient: Vec2,
    /// `Σ_j |V ∇W_ij|²`, 1/m².
    gradient_sq: f32,
    /// `Σ_j V (v_i − v_j)·∇W_ij + Σ_b V v_i·∇W_ib` (walls at rest): `(Dρ/Dt)/ρ0`, 1/s.
    velocity_divergence: f32,
    /// Fluid and wall neighbours inside the support.
    neighbours: u32,
    /// Summation density, kg/m³.
    density_kg_m3: f32,
    /// `Σ_b ∇W_ib`, 1/m.
    walls_gradient_per_m: Vec2,
}

impl Sums {
    /// The denominator `S_i` of the factor α_i.
    fn s(&self) -> f32 {
        self.gradient.length_squared() + self.gradient_sq
    }
}

/// The neighbour sums of `me`, and in the same pass over the candidates the summation density
/// (the sum [`super::density::summed_density_kg_m3`] takes, in its order, so the same bits).
#[inline(always)]
fn sums<K: Kernel>(
    me: &Particle,
    index: usize,
    snapshot: &Snapshot,
    kernel: &K,
    world: &World,
) -> Sums {
    let volume = world.particle_mass_kg / world.rest_density_kg_m3();
    let fluid = &snapshot.columns;
    let (p, v) = (me.position_m, me.velocity_m_s);
    let at = splat(p);
    let (vx, vy) = splat(v);
    let [mut gx, mut gy, mut g2, mut div_v, mut count] = [f32x8::ZERO; 5];
    let mut density = f32x8::ZERO;
    let one = f32x8::ONE;
    let notes = pairs::fluid_recording(snapshot, kernel, p, |first, x, y| {
        let pair = Pairs::new(kernel, at, x, y);
        density += kernel.shape_r2_lanes(pair.r2);
        let (wx, wy) = (pair.grad_over_r * pair.dx, pair.grad_over_r * pair.dy);
        gx += wx;
        gy += wy;
        g2 += wx * wx + wy * wy;
        count += pair.masked(one);
        let dvx = pair.masked(vx - fluid.vx_m_s.load(first));
        let dvy = pair.masked(vy - fluid.vy_m_s.load(first));
        div_v += dvx * wx + dvy * wy;
    });
    let [mut bx, mut by, mut bcount] = [f32x8::ZERO; 3];
    pairs::walls_recording((world, snapshot), kernel, (index, p), notes, |_, x, y| {
        let pair = Pairs::new(kernel, at, x, y);
        density += kernel.shape_r2_lanes(pair.r2);
        bx += pair.grad_over_r * pair.dx;
        by += pair.grad_over_r * pair.dy;
        bcount += pair.masked(one);
    });
    let (fluid_gradient, walls_gradient) = (
        Vec2::new(sum_lanes(gx), sum_lanes(gy)),
        Vec2::new(sum_lanes(bx), sum_lanes(by)),
    );
    Sums {
        gradient: volume * (fluid_gradient + walls_gradient),
        gradient_sq: volume * volume * sum_lanes(g2),
        velocity_divergence: volume * (sum_lanes(div_v) + v.dot(walls_gradient)),
        neighbours: (sum_lanes(count) + sum_lanes(bcount)) as u32,
        walls_gradient_per_m: walls_gradient,
        density_kg_m3: world.particle_mass_kg * kernel.norm() * sum_lanes(density),
    }
}

/// `Σ_j V (u_i − u_j)·∇W_ij + Σ_b V u_i·∇W_ib` for the vector field `u` whose own value is
/// `own` and whose neighbours' are the snapshot's columns `(xs, ys)`, with the walls' gradient
/// of the step ([`SolveConstants`]): the sum [`sums`] makes of the velocities, in its order, so
/// the same bits.
#[inline(always)]
fn divergence<K: Kernel>(
    (me, index): (&Particle, usize),
    own: Vec2,
    walls_gradient_per_m: Vec2,
    (xs, ys): (&Column, &Column),
    snapshot: &Snapshot,
    kernel: &K,
    world: &World,
) -> f32 {
    let volume = world.particle_mass_kg / world.rest_density_kg_m3();
    let p = me.position_m;
    let at = splat(p);
    let (ux, uy) = splat(own);
    let mut div = f32x8::ZERO;
    pairs::fluid_near(snapshot, index, p, |first, x, y| {
        let pair = Pairs::new(kernel, at, x, y);
        let (wx, wy) = (pair.grad_over_r * pair.dx, pair.grad_over_r * pair.dy);
        let dux = pair.masked(ux - xs.load(first));
        let duy = pair.masked(uy - ys.load(first));
        div += dux * wx + duy * wy;
    });
    volume * (sum_lanes(div) + own.dot(walls_gradient_per_m))
}

/// `(Dρ_i/Dt)/ρ0` in 1/s, from the velocities in the snapshot's columns.
#[inline(always)]
fn velocity_divergence<K: Kernel>(
    me: (&Particle, usize),
    walls_gradient_per_m: Vec2,
    snapshot: &Snapshot,
    kernel: &K,
    world: &World,
) -> f32 {
    let c = &snapshot.columns;
    divergence(
        me,
        me.0.velocity_m_s,
        walls_gradient_per_m,
        (&c.vx_m_s, &c.vy_m_s),
        snapshot,
        kernel,
        world,
    )
}

/// The divergence of the pressure accelerations in the snapshot's columns (the last pass that
/// published them), in 1/s²: the one sum of a solve's update that its iterations change (the
/// others are in [`SolveConstants`]).
#[inline(always)]
fn acceleration_divergence<K: Kernel>(
    me: (&Particle, usize),
    walls_gradient_per_m: Vec2,
    snapshot: &Snapshot,
    kernel: &K,
    world: &World,
) -> f32 {
    let c = &snapshot.columns;
    divergence(
        me,
        me.0.acceleration_m_s2,
        walls_gradient_per_m,
        (&c.ax_m_s2, &c.ay_m_s2),
        snapshot,
        kernel,
        world,
    )
}

/// The pressure acceleration of `me` with its own `π_i = pressure_pa/ρ_i²` and the neighbours'
/// in the snapshot's `pressure_over_density_sq` column.
#[inline(always)]
fn pressure_acceleration<K: Kernel>(
    (me, index): (&Particle, usize),
    pressure_pa: f32,
    walls_gradient_per_m: Vec2,
    snapshot: &Snapshot,
    kernel: &K,
    world: &World,
) -> Vec2 {
    let fluid = &snapshot.columns;
    let p = me.position_m;
    let at = splat(p);
    let pi = pressure_pa / (me.density_kg_m3 * me.density_kg_m3);
    let pi_lanes = f32x8::splat(pi);
    let [mut sx, mut sy] = [f32x8::ZERO; 2];
    pairs::fluid_near(snapshot, index, p, |first, x, y| {
        let pair = Pairs::new(kernel, at, x, y);
        let term =
            pair.masked((pi_lanes + fluid.pressure_over_density_sq.load(first)) * pair.grad_over_r);
        sx += term * pair.dx;
        sy += term * pair.dy;
    });
    let fluid_sum = Vec2::new(sum_lanes(sx), sum_lanes(sy));
    let walls_sum = pi * walls_gradient_per_m;
    -(world.particle_mass_kg * world.pressure_gradient_normalisation) * (fluid_sum + walls_sum)
}

/// Summation density (as WCSPH's, [`super::density::summed_density_kg_m3`]) and the divergence
/// solve's warm start: [`DIVERGENCE_WARM_START`] times the last step's divergence pressure where
/// the velocity field compresses, 0 elsewhere; and the solves' factor `S_i` and the divergence
/// solve's source.
pub(super) fn density_divergence<K: Kernel>(
    out: &mut [Particle],
    mine: Mine,
    snapshot: &Snapshot,
    kernel: &K,
    world: &World,
    ctx: StepContext,
) -> Result<(), ParticleFault> {
    let phase = Phase::DensityDivergence;
    pairs::each(out, mine, &snapshot.scratch, phase, |me, index, scratch| {
        let sums = sums(me, index, snapshot, kernel, world);
        let mut density = sums.density_kg_m3;
        if let Some(fault) = &world.fault {
            fault.apply(phase, ctx, me.id, &mut density);
        }
        let resolved = sums.neighbours >= MIN_NEIGHBOURS;
        let compresses = sums.velocity_divergence > 0.0 && resolved;
        *scratch = StepScratch::solve(SolveConstants {
            factor_per_m2: sums.s(),
            source: if resolved {
                sums.velocity_divergence.max(0.0)
            } else {
                LEFT_OUT
            },
            walls_gradient_per_m: sums.walls_gradient_per_m,
        });
        Particle {
            density_kg_m3: density,
            divergence_pressure_pa: if compresses {
                DIVERGENCE_WARM_START * me.divergence_pressure_pa
            } else {
                0.0
            },
            ..*me
        }
    })
}

/// The pressure acceleration of `solve`'s pressure, into `acceleration_m_s2` (BK17 Algorithm
/// 2/3, line 7), for the next pass to take its divergence.
pub(super) fn acceleration<K: Kernel>(
    solve: Solve,
    out: &mut [Particle],
    mine: Mine,
    snapshot: &Snapshot,
    kernel: &K,
    world: &World,
) -> Result<(), ParticleFault> {
    pairs::each(
        out,
        mine,
        &snapshot.scratch,
        Phase::PressureAcceleration(solve),
        |me, index, scratch| Particle {
            acceleration_m_s2: pressure_acceleration(
                (me, index),
                solve.pressure_pa(me),
                scratch.solve_constants().walls_gradient_per_m,
                snapshot,
                kernel,
                world,
            ),
            ..*me
        },
    )
}

/// One relaxed, projected Jacobi update of `solve`'s pressure:
/// `p_i ← max(p_i + ω e_i/(∂e_i/∂p_i), 0)`, with `e_i` the residual left by the current
/// pressures:
/// - divergence: `e_i = max(Dρ_i/Dt, 0)/ρ0 + dt ∇·a_i` (1/s), tallied as `dt max(e_i, 0)`; a
///   particle with fewer than [`MIN_NEIGHBOURS`] has no divergence pressure and no residual;
/// - density: `e_i = ρ_i/ρ0 + dt (Dρ_i/Dt)/ρ0 + dt² ∇·a_i − 1`, the predicted compression,
///   tallied as `max(e_i, 0)`.
///
/// Both tallies are fractions of ρ0, handed to `tally` particle by particle (the engines sum
/// them exactly, with their count). Only `∇·a_i` is summed here; the rest of `e_i` and its slope
/// were computed once, before the solve ([`SolveConstants`]).
// The phase's arguments, with the kernel and the residual's tally.
#[allow(clippy::too_many_arguments)]
pub(super) fn update<K: Kernel>(
    solve: Solve,
    out: &mut [Particle],
    mine: Mine,
    snapshot: &Snapshot,
    kernel: &K,
    world: &World,
    ctx: StepContext,
    tally: &mut PhaseTally,
) -> Result<(), ParticleFault> {
    // The pressure acceleration carries the lattice normalisation, and so its derivative.
    let rho0 = world.rest_density_kg_m3();
    let rho0_normalised = rho0 * world.pressure_gradient_normalisation;
    let dt = ctx.dt_s;
    pairs::each(
        out,
        mine,
        &snapshot.scratch,
        Phase::PressureUpdate(solve),
        |me, index, scratch| {
            let SolveConstants {
                factor_per_m2: s,
                source,
                walls_gradient_per_m: walls,
            } = scratch.solve_constants();
            let rho = me.density_kg_m3;
            let pressure = solve.pressure_pa(me);
            // Newton's step on the residual `e` whose slope in p_i is `−slope`.
            let step = |e: f32, slope: f32| {
                if s > S_MIN {
                    (pressure + RELAXATION * e / slope).max(0.0)
                } else {
                    pressure
                }
            };
            let (next, error) = if solve == Solve::Divergence && source < 0.0 {
                (0.0, 0.0)
            } else {
                // One call of the sum for both solves, so that it is inlined once.
                let divergence =
                    acceleration_divergence((me, index), walls, snapshot, kernel, world);
                match solve {
                    Solve::Divergence => {
                        let e = source + dt * divergence;
                        let slope = dt * rho0_normalised * s / (rho * rho);
                        (step(e, slope), dt * e.max(0.0))
                    }
                    Solve::Density => {
                        let e = source + dt * dt * divergence - 1.0;
                        let slope = dt * dt * rho0_normalised * s / (rho * rho);
                        (step(e, slope), e.max(0.0))
                    }
                }
            };
            tally.add_residual(error);
            let mut written = *me;
            solve.set_pressure_pa(&mut written, next);
            written
        },
    )
}

/// The divergence solve's velocity correction, `v_i += dt a_i` with its final pressure.
pub(super) fn divergence_correction<K: Kernel>(
    out: &mut [Particle],
    mine: Mine,
    snapshot: &Snapshot,
    kernel: &K,
    world: &World,
    ctx: StepContext,
) -> Result<(), ParticleFault> {
    pairs::each(
        out,
        mine,
        &snapshot.scratch,
        Phase::DivergenceCorrection,
        |me, index, scratch| {
            let walls = scratch.solve_constants().walls_gradient_per_m;
            let a = pressure_acceleration(
                (me, index),
                me.divergence_pressure_pa,
                walls,
                snapshot,
                kernel,
                world,
            );
            Particle {
                velocity_m_s: me.velocity_m_s + a * ctx.dt_s,
                ..*me
            }
        },
    )
}

/// Viscosity (the run's model, as WCSPH's forces take it, [`super::viscosity`]; walls at rest: no
/// slip, or none with the walls: free slip) and gravity, then the predicted velocity `v* = v + dt
/// a` (BK17 Algorithm 1, line 7).
pub(super) fn non_pressure<K: Kernel>(
    out: &mut [Particle],
    mine: Mine,
    snapshot: &Snapshot,
    kernel: &K,
    world: &World,
    ctx: StepContext,
) -> Result<(), ParticleFault> {
    match world.viscosity_model {
        ViscosityModel::Laplacian => {
            non_pressure_with::<K, false>(out, mine, snapshot, kernel, world, ctx)
        }
        ViscosityModel::Artificial => {
            non_pressure_with::<K, true>(out, mine, snapshot, kernel, world, ctx)
        }
    }
}

/// [`non_pressure`] with the fluid pairs' viscosity Monaghan's `Π_ij` where `ARTIFICIAL`, as
/// WCSPH's forces take it.
#[inline(always)]
fn non_pressure_with<K: Kernel, const ARTIFICIAL: bool>(
    out: &mut [Particle],
    mine: Mine,
    snapshot: &Snapshot,
    kernel: &K,
    world: &World,
    ctx: StepContext,
) -> Result<(), ParticleFault> {
    let fluid = &snapshot.columns;
    let artificial = world.artificial_viscosity_m2_s;
    let mu = world.rest_density_kg_m3() * world.kinematic_viscosity_m2_s;
    let phase = Phase::NonPressure;
    pairs::each(out, mine, &snapshot.scratch, phase, |me, index, _| {
        let (p, v) = (me.position_m, me.velocity_m_s);
        let at = splat(p);
        let (vx, vy) = splat(v);
        let mut walls_sum = f32x8::ZERO;
        let mut sums = ViscousSums::default();
        // The mirror's normal sums: Σ ∇²W over the wall particles that mirror x, and y.
        let [mut across_x_sum, mut across_y_sum] = [f32x8::ZERO; 2];
        let rho = me.density_kg_m3;
        pairs::fluid_near(snapshot, index, p, |first, x, y| {
            let pair = Pairs::new(kernel, at, x, y);
            let volume_j = fluid.specific_volume_m3_kg.load(first);
            let v_j = (fluid.vx_m_s.load(first), fluid.vy_m_s.load(first));
            sums.add::<K, ARTIFICIAL>(kernel, artificial, &pair, (vx, vy), v_j, rho, volume_j);
        });
        let (sx, sy) = sums.laplacian;
        let (artificial_x, artificial_y) = sums.artificial;
        match world.walls {
            WallSlip::NoSlip => pairs::walls_near((world, snapshot), index, p, |_, x, y| {
                let pair = Pairs::new(kernel, at, x, y);
                walls_sum += pair.masked(kernel.laplacian_lanes(pair.r, pair.r2));
            }),
            WallSlip::Mirror => pairs::walls_near((world, snapshot), index, p, |_, x, y| {
                let pair = Pairs::new(kernel, at, x, y);
                let w = pair.masked(kernel.laplacian_lanes(pair.r, pair.r2));
                let (across_x, across_y) = pairs::mirrored(world, x, y);
                across_x_sum += across_x.select(w, f32x8::ZERO);
                across_y_sum += across_y.select(w, f32x8::ZERO);
            }),
            WallSlip::FreeSlip => {}
        }
        // v_i − v_b: v_i (no slip), 2 (v_i·n) n (the mirror), nothing (free slip).
        let walls_term = match world.walls {
            WallSlip::NoSlip => v * (sum_lanes(walls_sum) / rho),
            WallSlip::Mirror => {
                2.0 * v * Vec2::new(sum_lanes(across_x_sum), sum_lanes(across_y_sum)) / rho
            }
            WallSlip::FreeSlip => Vec2::ZERO,
        };
        let viscous = Vec2::new(sum_lanes(sx), sum_lanes(sy)) - walls_term;
        let mut a = world.gravity_m_s2 + (mu * world.particle_mass_kg / rho) * viscous;
        if ARTIFICIAL {
            a -= world.particle_mass_kg
                * Vec2::new(sum_lanes(artificial_x), sum_lanes(artificial_y));
        }
        Particle {
            velocity_m_s: v + a * ctx.dt_s,
            ..*me
        }
    })
}

/// The density solve's warm start: the solver's `density_warm_start` times the last step's
/// pressure where the predicted density `ρ_i/ρ0 + dt (Dρ_i/Dt)/ρ0` exceeds 1, 0 elsewhere; that
/// prediction is the solve's source.
///
/// All of it by default (SPlisHSPlasH takes half, so each step rebuilds half the hydrostatic
/// pressure, a dozen iterations of a deep column): half the iterations, the tank's pressure
/// within 2%, but the solve stops at its minimum for a few steps and then takes a score, and
/// those steps' corrections are noise in the pressure at a wall; Lobovský's preset, run for that
/// pressure, takes half (`docs/bench/dfsph-warm-start.txt`). The pressure is in Pa, so the warm
/// start does not depend on dt.
pub(super) fn density_warm_start<K: Kernel>(
    out: &mut [Particle],
    mine: Mine,
    snapshot: &Snapshot,
    kernel: &K,
    world: &World,
    ctx: StepContext,
) -> Result<(), ParticleFault> {
    let rho0 = world.rest_density_kg_m3();
    let warm_start = world.solver.density_warm_start;
    pairs::each(
        out,
        mine,
        &snapshot.scratch,
        Phase::DensityWarmStart,
        |me, index, scratch| {
            let constants = scratch.solve_constants();
            let walls = constants.walls_gradient_per_m;
            let predicted = me.density_kg_m3 / rho0
                + ctx.dt_s * velocity_divergence((me, index), walls, snapshot, kernel, world);
            *scratch = StepScratch::solve(SolveConstants {
                source: predicted,
                ..constants
            });
            Particle {
                pressure_pa: if predicted > 1.0 {
                    warm_start * me.pressure_pa
                } else {
                    0.0
                },
                ..*me
            }
        },
    )
}

/// The density solve's pressure acceleration, then the step: `v += dt a`, `x += dt v`, and the
/// wall contact guard. `acceleration_m_s2` keeps the pressure's and gravity's acceleration, for
/// the next step's force limit.
pub(super) fn pressure_integration<K: Kernel>(
    out: &mut [Particle],
    mine: Mine,
    snapshot: &Snapshot,
    kernel: &K,
    world: &World,
    ctx: StepContext,
    tally: &mut PhaseTally,
) -> Result<(), ParticleFault> {
    let phase = Phase::PressureIntegration;
    pairs::each(out, mine, &snapshot.scratch, phase, |me, index, scratch| {
        let walls = scratch.solve_constants().walls_gradient_per_m;
        let pressure = me.pressure_pa;
        let mut a = pressure_acceleration((me, index), pressure, walls, snapshot, kernel, world);
        if let Some(fault) = &world.fault {
            fault.apply(phase, ctx, me.id, &mut a.x);
        }
        super::forces::integrate(me, a, a + world.gravity_m_s2, world, ctx.dt_s, tally)
    })
}
