use super::pairs::{self, splat};
use super::{ParticleFault, Phase, Snapshot, StepContext, World};
use crate::lanes::sum_lanes;
use crate::particle::Particle;
use glam::Vec2;
use wide::f32x8;

/// Phase (a): density by summation, then pressure from the Tait equation of state.
pub(super) fn density_pressure(
    out: &mut [Particle],
    mine: &[Particle],
    snapshot: &Snapshot,
    world: &World,
    ctx: StepContext,
) -> Result<(), ParticleFault> {
    pairs::each(out, mine, Phase::DensityPressure, |me| {
        let mut density = summed_density_kg_m3(me.position_m, snapshot, world);
        if let Some(fault) = &world.fault {
            fault.apply(Phase::DensityPressure, ctx, me.id, &mut density);
        }
        Particle {
            density_kg_m3: density,
            pressure_pa: world.eos.pressure_pa(density),
            ..*me
        }
    })
}

/// Density by summation at `p`, Müller et al. 2003 eq. (3) (the seed report's eq. (2)),
/// `ρ_i = Σ_j m_j W_poly6(r_i − r_j)` over fluid and boundary neighbours (the boundary
/// particles are a lattice of the same mass, so a particle at a wall sees a full kernel).
/// Candidates are taken eight at a time ([`crate::lanes`]), in the grid's fixed order.
#[inline(always)]
pub(super) fn summed_density_kg_m3(p: Vec2, snapshot: &Snapshot, world: &World) -> f32 {
    let kernel = &world.poly6;
    let mass_norm = world.particle_mass_kg * kernel.norm();
    let (px, py) = splat(p);
    let mut sum = f32x8::ZERO;
    let mut add = |_, x: f32x8, y: f32x8| {
        let (dx, dy) = (px - x, py - y);
        sum += kernel.shape_r2_lanes(dx * dx + dy * dy);
    };
    pairs::fluid(snapshot, p, &mut add);
    pairs::walls(world, p, &mut add);
    mass_norm * sum_lanes(sum)
}
