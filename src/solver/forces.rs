use super::pairs::{self, Pairs, splat};
use super::viscosity::{ViscosityModel, ViscousSums};
use super::wall_pass::{WallColumns, WallPressure};
use super::{Mine, ParticleFault, Phase, PhaseTally, Snapshot, StepContext, WallSlip, World};
use crate::kernel::Kernel;
use crate::lanes::sum_lanes;
use crate::particle::Particle;
use glam::Vec2;
use wide::f32x8;

/// Phase (b): forces, then one symplectic Euler step (`v += a dt`, then `x += v dt`).
///
/// - Pressure: the symmetric form of Monaghan 1992, "Smoothed particle hydrodynamics",
///   Annu. Rev. Astron. Astrophys. 30, §3 (the symmetric momentum equation),
///   `a_i = −Σ_j m_j (p_i/ρ_i² + p_j/ρ_j²) ∇W_ij` with the run's kernel's gradient. The pair
///   terms are equal and opposite, so momentum is conserved pair by pair. For Müller's set,
///   whose gradient is not its `W`'s, the sum is divided by the gradient's lattice
///   normalisation ([`World::pressure_gradient_normalisation`]; 1 for the others).
/// - Viscosity ([`super::viscosity`]): the Laplacian of Morris, Fox & Zhu 1997 with
///   `ν = α h c0/8`, `a_i = ν Σ_j m_j (v_j − v_i)/ρ_j L_ij` (Müller et al. 2003 eq. (14) in
///   form); or between fluid particles Monaghan's `Π_ij`, `a_i = −Σ_j m Π_ij ∇W_ij`; both
///   antisymmetric in (i, j).
/// - Walls ([`WallSlip`]): against no-slip walls the same Laplacian towards the wall's
///   velocity; mirrored ghost velocities (free slip); or no viscous term (free slip). Their
///   pressure ([`WallPressure`]): the wall pass's, one per wall particle with its own density
///   and no-slip velocity (Adami, Hu & Adams 2012, "A generalized wall boundary condition for
///   SPH", J. Comput. Phys. 231, eq. (27); [`super::wall_pass`]); or per pair, the fluid
///   particle's extrapolated with the same paper's hydrostatic term,
///   `p_b = p_i + ρ_i g·(r_b − r_i)` (clamped at zero like the fluid), with its density.
/// - Gravity.
/// - After the step, the wall contact guard ([`Boundary::contact`]).
///
/// Candidates are taken eight at a time ([`crate::lanes`]).
pub(super) fn forces_integration<K: Kernel>(
    out: &mut [Particle],
    mine: Mine,
    snapshot: &Snapshot,
    kernel: &K,
    world: &World,
    ctx: StepContext,
    tally: &mut PhaseTally,
) -> Result<(), ParticleFault> {
    let adami = world.wall_pressure == WallPressure::Adami;
    match (world.viscosity_model, adami) {
        (ViscosityModel::Laplacian, false) => {
            forces_with::<K, false, false>(out, mine, snapshot, kernel, world, ctx, tally)
        }
        (ViscosityModel::Artificial, false) => {
            forces_with::<K, true, false>(out, mine, snapshot, kernel, world, ctx, tally)
        }
        (ViscosityModel::Laplacian, true) => {
            forces_with::<K, false, true>(out, mine, snapshot, kernel, world, ctx, tally)
        }
        (ViscosityModel::Artificial, true) => {
            forces_with::<K, true, true>(out, mine, snapshot, kernel, world, ctx, tally)
        }
    }
}

/// [`forces_integration`] with the fluid pairs' viscosity Monaghan's `Π_ij` where `ARTIFICIAL`,
/// the Laplacian of `ν` elsewhere ([`super::viscosity`]); with the wall particles' values of
/// the wall pass where `ADAMI` ([`super::wall_pass`]), each pair's mirror elsewhere.
#[inline(always)]
fn forces_with<K: Kernel, const ARTIFICIAL: bool, const ADAMI: bool>(
    out: &mut [Particle],
    mine: Mine,
    snapshot: &Snapshot,
    kernel: &K,
    world: &World,
    ctx: StepContext,
    tally: &mut PhaseTally,
) -> Result<(), ParticleFault> {
    let fluid = &snapshot.columns;
    let artificial = world.artificial_viscosity_m2_s;
    let mass = world.particle_mass_kg;
    let mu = world.rest_density_kg_m3() * world.kinematic_viscosity_m2_s;
    let g = world.gravity_m_s2;
    pairs::each(
        out,
        mine,
        &snapshot.scratch,
        Phase::ForcesIntegration,
        |me, index, _| {
            let p = me.position_m;
            let v = me.velocity_m_s;
            let rho = me.density_kg_m3;
            let at = splat(p);
            let (vx, vy) = splat(v);
            let p_over_rho2 = f32x8::splat(me.pressure_pa / (rho * rho));
            // Σ (p_i/ρ_i² + p_j/ρ_j²) ∇W and Σ (v_j − v_i)/ρ_j ∇²W, both without the mass.
            let [mut pressure_x, mut pressure_y] = [f32x8::ZERO; 2];
            let mut sums = ViscousSums::default();
            pairs::fluid_near(snapshot, index, p, |first, x, y| {
                let pair = Pairs::new(kernel, at, x, y);
                let pressure = pair.masked(
                    (p_over_rho2 + fluid.pressure_over_density_sq.load(first)) * pair.grad_over_r,
                );
                pressure_x += pressure * pair.dx;
                pressure_y += pressure * pair.dy;
                let volume_j = fluid.specific_volume_m3_kg.load(first);
                let v_j = (fluid.vx_m_s.load(first), fluid.vy_m_s.load(first));
                sums.add::<K, ARTIFICIAL>(kernel, artificial, &pair, (vx, vy), v_j, rho, volume_j);
            });
            let (mut viscous_x, mut viscous_y) = sums.laplacian;
            let (artificial_x, artificial_y) = sums.artificial;
            let (rho_lanes, p_lanes) = (f32x8::splat(rho), f32x8::splat(me.pressure_pa));
            let (gx, gy) = splat(g);
            let wall = &snapshot.walls;
            pairs::walls_near((world, snapshot), index, p, |first, x, y| {
                let pair = Pairs::new(kernel, at, x, y);
                let wall_term = if ADAMI {
                    wall.pressure_over_density_sq.load(first)
                } else {
                    let p_wall = adami_wall_pressure(p_lanes, rho_lanes, (gx, gy), &pair);
                    p_wall / (rho_lanes * rho_lanes)
                };
                let pressure = pair.masked((p_over_rho2 + wall_term) * pair.grad_over_r);
                pressure_x += pressure * pair.dx;
                pressure_y += pressure * pair.dy;
                let (dvx, dvy) = wall_viscous_lanes::<K, ADAMI>(
                    kernel,
                    world,
                    wall,
                    (first, x, y),
                    &pair,
                    (vx, vy),
                    rho_lanes,
                );
                viscous_x += dvx;
                viscous_y += dvy;
            });
            let pressure_sum = Vec2::new(sum_lanes(pressure_x), sum_lanes(pressure_y));
            let viscous_sum = Vec2::new(sum_lanes(viscous_x), sum_lanes(viscous_y));
            let mut acceleration = g
                - (mass * world.pressure_gradient_normalisation) * pressure_sum
                + (mu * mass / rho) * viscous_sum;
            if ARTIFICIAL {
                acceleration -= mass * Vec2::new(sum_lanes(artificial_x), sum_lanes(artificial_y));
            }
            if let Some(fault) = &world.fault {
                fault.apply(Phase::ForcesIntegration, ctx, me.id, &mut acceleration.x);
            }
            integrate(me, acceleration, acceleration, world, ctx.dt_s, tally)
        },
    )
}

/// One symplectic Euler step of `me` under `acceleration` (`v += a dt`, then `x += v dt`),
/// then the wall contact guard ([`crate::boundary::Boundary::contact`]), counted in `tally`;
/// `stored` is the acceleration the particle keeps for the next step's time step.
#[inline(always)]
pub(super) fn integrate(
    me: &Particle,
    acceleration: Vec2,
    stored: Vec2,
    world: &World,
    dt_s: f32,
    tally: &mut PhaseTally,
) -> Particle {
    let velocity = me.velocity_m_s + acceleration * dt_s;
    let (position, velocity, contact) = world.boundary.contact(
        world.wall_contact,
        me.position_m,
        me.position_m + velocity * dt_s,
        velocity,
    );
    tally.wall_contacts += contact as u64;
    Particle {
        position_m: position,
        velocity_m_s: velocity,
        acceleration_m_s2: stored,
        ..*me
    }
}

/// Eight wall pairs' share of the viscous sum `Σ (v_b − v_i)/ρ_b ∇²W`, as [`WallSlip`] says:
/// towards the wall pass's no-slip velocity with its density where `ADAMI`, towards rest, or
/// the mirrored normal velocity (twice the normal components), or none (free slip).
#[inline(always)]
fn wall_viscous_lanes<K: Kernel, const ADAMI: bool>(
    kernel: &K,
    world: &World,
    wall: &WallColumns,
    (first, x, y): (usize, f32x8, f32x8),
    pair: &Pairs,
    (vx, vy): (f32x8, f32x8),
    rho_lanes: f32x8,
) -> (f32x8, f32x8) {
    match world.walls {
        WallSlip::NoSlip if ADAMI => {
            let viscous = pair.masked(
                kernel.laplacian_lanes(pair.r, pair.r2) * wall.specific_volume_m3_kg.load(first),
            );
            (
                (wall.vx_m_s.load(first) - vx) * viscous,
                (wall.vy_m_s.load(first) - vy) * viscous,
            )
        }
        WallSlip::NoSlip => {
            let viscous = pair.masked(kernel.laplacian_lanes(pair.r, pair.r2) / rho_lanes);
            (-(vx * viscous), -(vy * viscous))
        }
        WallSlip::Mirror => {
            // v_b − v_i = −2 (v_i·n) n: the normal components, twice.
            let two = f32x8::splat(2.0);
            let viscous = pair.masked(kernel.laplacian_lanes(pair.r, pair.r2) / rho_lanes);
            let (across_x, across_y) = pairs::mirrored(world, x, y);
            (
                -(across_x.select(vx * viscous, f32x8::ZERO) * two),
                -(across_y.select(vy * viscous, f32x8::ZERO) * two),
            )
        }
        WallSlip::FreeSlip => (f32x8::ZERO, f32x8::ZERO),
    }
}

/// Adami's wall pressure of eight pairs of a fluid particle (pressure `p_i`, density `ρ_i`) and
/// wall particles: `p_b = p_i + ρ_i g·(r_b − r_i)`, clamped at zero like the fluid's.
#[inline(always)]
pub(super) fn adami_wall_pressure(
    p_i: f32x8,
    rho_i: f32x8,
    (gx, gy): (f32x8, f32x8),
    pair: &Pairs,
) -> f32x8 {
    // r_b − r_i = −(dx, dy).
    (p_i - rho_i * (gx * pair.dx + gy * pair.dy)).fast_max(f32x8::ZERO)
}
