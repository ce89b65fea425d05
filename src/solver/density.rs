use super::{ParticleFault, Phase, Snapshot, StepContext, World, check_finite};
use crate::lanes::{for_each_chunk, sum_lanes};
use crate::particle::Particle;
use wide::f32x8;

/// Phase (a): density by summation, Müller et al. 2003 eq. (3) (the seed report's eq. (2)),
/// `ρ_i = Σ_j m_j W_poly6(r_i − r_j)` over fluid and boundary neighbours (the boundary
/// particles are a lattice of the same mass, so a particle at a wall sees a full kernel),
/// then pressure from the Tait equation of state. Candidates are taken eight at a time
/// ([`crate::lanes`]).
pub(super) fn density_pressure(
    out: &mut [Particle],
    mine: &[Particle],
    snapshot: &Snapshot,
    world: &World,
    ctx: StepContext,
) -> Result<(), ParticleFault> {
    let boundary = &world.boundary;
    let kernel = &world.poly6;
    let mass_norm = world.particle_mass_kg * kernel.norm();
    for (slot, me) in out.iter_mut().zip(mine) {
        let p = me.position_m;
        let (px, py) = (f32x8::splat(p.x), f32x8::splat(p.y));
        let mut sum = f32x8::ZERO;
        let mut add = |x: f32x8, y: f32x8| {
            let (dx, dy) = (px - x, py - y);
            sum += kernel.shape_r2_lanes(dx * dx + dy * dy);
        };
        let (fluid, walls) = (&snapshot.columns, &boundary.columns);
        snapshot.grid.for_each_candidate_range(p, |range| {
            for_each_chunk(range, |first, valid| {
                add(
                    fluid.x_m.load_coordinate(first, valid),
                    fluid.y_m.load_coordinate(first, valid),
                )
            })
        });
        boundary.grid.for_each_candidate_range(p, |range| {
            for_each_chunk(range, |first, valid| {
                add(
                    walls.x_m.load_coordinate(first, valid),
                    walls.y_m.load_coordinate(first, valid),
                )
            })
        });
        let mut density = mass_norm * sum_lanes(sum);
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
