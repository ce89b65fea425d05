use super::{ParticleFault, Phase, Snapshot, StepContext, World, check_finite};
use crate::particle::Particle;

/// Phase (a): density by summation, Müller et al. 2003 eq. (3) (the seed report's eq. (2)),
/// `ρ_i = Σ_j m_j W_poly6(r_i − r_j)` over fluid and boundary neighbours (the boundary
/// particles are a lattice of the same mass, so a particle at a wall sees a full kernel),
/// then pressure from the Tait equation of state.
pub(super) fn density_pressure(
    out: &mut [Particle],
    mine: &[Particle],
    snapshot: &Snapshot,
    world: &World,
    ctx: StepContext,
) -> Result<(), ParticleFault> {
    let fluid = &snapshot.particles;
    let boundary = &world.boundary;
    let kernel = &world.poly6;
    let mass_norm = world.particle_mass_kg * kernel.norm();
    for (slot, me) in out.iter_mut().zip(mine) {
        let p = me.position_m;
        let mut sum = 0.0f32;
        snapshot.grid.for_each_candidate_range(p, |range| {
            for q in &fluid[range] {
                sum += kernel.shape_r2((p - q.position_m).length_squared());
            }
        });
        boundary.grid.for_each_candidate_range(p, |range| {
            for &b in &boundary.positions_m[range] {
                sum += kernel.shape_r2((p - b).length_squared());
            }
        });
        let mut density = mass_norm * sum;
        if let Some(fault) = &world.fault {
            fault.apply(Phase::DensityPressure, ctx, me.id, &mut density);
        }
        *slot = Particle {
            density_kg_m3: density,
            pressure_pa: world.eos.pressure_pa(density),
            ..*me
        };
        check_finite(slot, Phase::DensityPressure)?;
    }
    Ok(())
}
