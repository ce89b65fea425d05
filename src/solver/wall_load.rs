//! The pressure force the fluid puts on the wall particles, by each solver's own wall model:
//! what a sensor reads ([`crate::sensor`]).

use super::forces::adami_wall_pressure;
use super::pairs::{self, Pairs, splat};
use super::wall_pass::{WallColumns, WallPressure};
use super::{SolverKind, World};
use crate::kernel::Kernel;
use crate::particle::Particle;
use crate::sensor::{Sensor, SensorSums};
use glam::Vec2;
use wide::f32x8;

/// Calls `visit(x, y, fx, fy)` for each chunk of eight wall candidates of `p`: their positions
/// and the pressure force `p` puts on each, in N per metre of depth (0 on a lane outside its
/// support). Each is the reaction of a pair term of `p`'s pressure acceleration, so the walls
/// carry what the step applied: WCSPH's `m² (π_i + p_b/ρ_i²) ∇W_ib` with Adami's `p_b`
/// ([`super::forces`]), DFSPH's `m² π_i ∇W_ib` with both solves' pressures, each of which
/// pushed the particle this step ([`super::dfsph`]); times the gradient's normalisation.
#[inline]
fn wall_pressure_forces<K: Kernel>(
    kernel: &K,
    world: &World,
    walls: &WallColumns,
    p: &Particle,
    mut visit: impl FnMut(f32x8, f32x8, f32x8, f32x8),
) {
    let at = splat(p.position_m);
    let rho = p.density_kg_m3;
    let rho_lanes = f32x8::splat(rho);
    let p_lanes = f32x8::splat(p.pressure_pa);
    let g = splat(world.gravity_m_s2);
    let mass = world.particle_mass_kg;
    let scale = f32x8::splat(mass * mass * world.pressure_gradient_normalisation);
    // WCSPH's wall mirrors the particle's pressure with Adami's hydrostatic term, or holds the
    // wall pass's pressure; DFSPH's pushes with the particle's own pressure alone.
    let own_pa = applied_pressure_pa(world, p);
    let wall = match (world.solver.kind, world.wall_pressure) {
        (SolverKind::Wcsph, WallPressure::PerPair) => Wall::PerPair,
        (SolverKind::Wcsph, WallPressure::Adami) => Wall::Pass,
        (SolverKind::Dfsph, _) => Wall::None,
    };
    if matches!(wall, Wall::Pass) && walls.pressure_over_density_sq.is_empty() {
        // Before the first wall pass (a run's start) the walls hold no pressure yet.
        return;
    }
    let own = f32x8::splat(own_pa / (rho * rho));
    pairs::walls(world, p.position_m, |first, x, y| {
        let pair = Pairs::new(kernel, at, x, y);
        let coefficient = match wall {
            Wall::PerPair => {
                own + adami_wall_pressure(p_lanes, rho_lanes, g, &pair) / (rho_lanes * rho_lanes)
            }
            Wall::Pass => own + walls.pressure_over_density_sq.load(first),
            Wall::None => own,
        };
        // The force on b is −m times b's share of a_i: m² c (∇W/r) (r_i − r_b).
        let force = pair.masked(coefficient * pair.grad_over_r) * scale;
        visit(x, y, force * pair.dx, force * pair.dy);
    });
}

/// The pressure the step applied to `p`: WCSPH's, or the sum of DFSPH's two solves, each of
/// which pushed it.
#[inline]
fn applied_pressure_pa(world: &World, p: &Particle) -> f32 {
    match world.solver.kind {
        SolverKind::Wcsph => p.pressure_pa,
        SolverKind::Dfsph => p.pressure_pa + p.divergence_pressure_pa,
    }
}

/// Which wall pressure a pair term holds.
#[derive(Clone, Copy)]
enum Wall {
    PerPair,
    Pass,
    None,
}

/// Adds the loads `particles` put on the faces of `world`'s sensors, and their terms of its
/// probes' sums, to `sums`, with the pressures and positions they hold (and `walls`, the wall
/// pass's values, if it ran).
pub fn add_sensor_loads(
    sums: &mut SensorSums,
    particles: &[Particle],
    walls: &WallColumns,
    world: &World,
) {
    let sensors = &world.sensors;
    // Most particles are out of every sensor's reach: one test against the box around all of
    // them passes them over.
    let Some((low, high)) = Sensor::reach_of(sensors) else {
        return;
    };
    let probes = sensors.iter().any(Sensor::has_probe);
    for p in particles {
        let x = p.position_m;
        if x.cmplt(low).any() || x.cmpgt(high).any() {
            continue;
        }
        crate::with_kernel!(&world.kernel, |kernel| {
            if probes {
                sums.add_to_probes(
                    kernel,
                    sensors,
                    x,
                    world.particle_mass_kg / p.density_kg_m3,
                    p.pressure_pa,
                );
            }
            wall_pressure_forces(kernel, world, walls, p, |bx, by, fx, fy| {
                let (bx, by, fx, fy) = (bx.to_array(), by.to_array(), fx.to_array(), fy.to_array());
                for k in 0..bx.len() {
                    let force = Vec2::new(fx[k], fy[k]);
                    if force != Vec2::ZERO {
                        sums.add_load(sensors, Vec2::new(bx[k], by[k]), force);
                    }
                }
            });
        });
    }
}
