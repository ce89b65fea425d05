use super::{ParticleFault, Phase, Snapshot, StepContext, World, check_finite};
use crate::particle::Particle;
use glam::Vec2;

/// Phase (b): forces, then one symplectic Euler step (`v += a dt`, then `x += v dt`).
///
/// - Pressure: the symmetric form of Monaghan 1992, "Smoothed particle hydrodynamics",
///   Annu. Rev. Astron. Astrophys. 30, §3 (the symmetric momentum equation),`a_i = −Σ_j m_j (p_i/ρ_i² + p_j/ρ_j²) ∇W_ij`
///   with Müller's spiky gradient (Müller et al. 2003 eq. (21)). The pair terms are equal and
///   opposite, so momentum is conserved pair by pair. The sum is divided by the gradient's
///   lattice normalisation ([`World::pressure_gradient_normalisation`]), one constant.
/// - Viscosity: Müller et al. 2003 eq. (14), `f_i = μ Σ_j m_j (v_j − v_i)/ρ_j ∇²W_ij`,
///   `a_i = f_i / ρ_i`, with the viscosity kernel's Laplacian; also antisymmetric in (i, j).
/// - Walls: boundary particles take the velocity of the wall (zero: no slip) and a pressure
///   extrapolated from the fluid particle with the hydrostatic term of Adami, Hu & Adams 2012,
///   "A generalized wall boundary condition for SPH", J. Comput. Phys. 231, eq. (27), taken for
///   the one interacting pair: `p_b = p_i + ρ_i g·(r_b − r_i)` (clamped at zero like the fluid),
///   and the fluid particle's density (mirroring).
/// - Gravity.
/// - After the step, the wall contact guard ([`Boundary::contact`]).
pub(super) fn forces_integration(
    out: &mut [Particle],
    mine: &[Particle],
    snapshot: &Snapshot,
    world: &World,
    ctx: StepContext,
) -> Result<(), ParticleFault> {
    let fluid = &snapshot.particles;
    let boundary = &world.boundary;
    let support_sq = world.support_m * world.support_m;
    let mass = world.particle_mass_kg;
    let mu = world.rest_density_kg_m3() * world.kinematic_viscosity_m2_s;
    let g = world.gravity_m_s2;
    for (slot, me) in out.iter_mut().zip(mine) {
        let p = me.position_m;
        let v = me.velocity_m_s;
        let rho = me.density_kg_m3;
        let p_over_rho2 = me.pressure_pa / (rho * rho);
        // Σ (p_i/ρ_i² + p_j/ρ_j²) ∇W and Σ (v_j − v_i)/ρ_j ∇²W, both without the mass.
        let mut pressure_sum = Vec2::ZERO;
        let mut viscous_sum = Vec2::ZERO;
        snapshot.grid.for_each_candidate_range(p, |range| {
            for q in &fluid[range] {
                let d = p - q.position_m;
                let r2 = d.length_squared();
                if r2 < support_sq && r2 > 0.0 {
                    let r = r2.sqrt();
                    let grad = (world.spiky.gradient_magnitude(r) / r) * d;
                    let q_over_rho2 = q.pressure_pa / (q.density_kg_m3 * q.density_kg_m3);
                    pressure_sum += (p_over_rho2 + q_over_rho2) * grad;
                    viscous_sum +=
                        (q.velocity_m_s - v) * (world.viscosity.laplacian(r) / q.density_kg_m3);
                }
            }
        });
        boundary.grid.for_each_candidate_range(p, |range| {
            for &b in &boundary.positions_m[range] {
                let d = p - b;
                let r2 = d.length_squared();
                if r2 < support_sq && r2 > 0.0 {
                    let r = r2.sqrt();
                    let grad = (world.spiky.gradient_magnitude(r) / r) * d;
                    let wall_pressure = (me.pressure_pa + rho * g.dot(b - p)).max(0.0);
                    pressure_sum += (p_over_rho2 + wall_pressure / (rho * rho)) * grad;
                    viscous_sum -= v * (world.viscosity.laplacian(r) / rho);
                }
            }
        });
        let mut acceleration = g - (mass * world.pressure_gradient_normalisation) * pressure_sum
            + (mu * mass / rho) * viscous_sum;
        if let Some(fault) = &world.fault {
            fault.apply(Phase::ForcesIntegration, ctx, me.id, &mut acceleration.x);
        }
        let velocity = v + acceleration * ctx.dt_s;
        let (position, velocity, contact) = boundary.contact(p + velocity * ctx.dt_s, velocity);
        *slot = Particle {
            position_m: position,
            velocity_m_s: velocity,
            acceleration_m_s2: acceleration,
            wall_contacts: me.wall_contacts + contact as u32,
            ..*me
        };
        check_finite(slot, Phase::ForcesIntegration)?;
    }
    Ok(())
}
