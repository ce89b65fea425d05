//! What a run reports about its particles at each output time.

use crate::particle::Particle;
use crate::solver::World;
use glam::DVec2;

/// Whole-system measurements of one state, in SI units.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Diagnostics {
    /// Largest x of any fluid particle, from the tank's left wall (the dam-break front).
    pub front_x_m: f32,
    pub kinetic_energy_j: f64,
    /// Largest compression `max(ρ/ρ0 − 1, 0)`. Weakly compressible SPH controls compression;
    /// the density deficit of free-surface particles (a truncated kernel, at zero pressure) is
    /// not an error of the solver and is not counted (Ihmsen et al. 2014 §3 measure it so too).
    pub max_density_error: f32,
    /// Mean of the same compression over all fluid particles.
    pub mean_density_error: f32,
    pub max_speed_m_s: f32,
    pub momentum_kg_m_s: DVec2,
    /// Fluid particles outside the tank: must stay 0.
    pub outside: usize,
    /// Wall contact guard corrections so far, summed over particles.
    pub wall_contacts: u64,
}

impl Diagnostics {
    pub fn measure(particles: &[Particle], world: &World) -> Self {
        let rho0 = world.rest_density_kg_m3();
        let m = world.particle_mass_kg as f64;
        let mut d = Diagnostics {
            front_x_m: f32::NEG_INFINITY,
            kinetic_energy_j: 0.0,
            max_density_error: 0.0,
            mean_density_error: 0.0,
            max_speed_m_s: 0.0,
            momentum_kg_m_s: DVec2::ZERO,
            outside: 0,
            wall_contacts: 0,
        };
        let mut error_sum = 0.0f64;
        for p in particles {
            let v = p.velocity_m_s.as_dvec2();
            d.front_x_m = d.front_x_m.max(p.position_m.x);
            d.kinetic_energy_j += 0.5 * m * v.length_squared();
            d.momentum_kg_m_s += m * v;
            d.max_speed_m_s = d.max_speed_m_s.max(p.velocity_m_s.length());
            let error = (p.density_kg_m3 / rho0 - 1.0).max(0.0);
            d.max_density_error = d.max_density_error.max(error);
            error_sum += error as f64;
            d.wall_contacts += p.wall_contacts as u64;
            if !world.boundary.contains(p.position_m) {
                d.outside += 1;
            }
        }
        if !particles.is_empty() {
            d.mean_density_error = (error_sum / particles.len() as f64) as f32;
        }
        d
    }
}
