//! What a run reports about its particles at each output time.

pub use crate::exact_sum::ExactSum;
use crate::particle::Particle;
use crate::solver::World;
use glam::DVec2;
use serde::{Deserialize, Serialize};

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
    /// The wall contact guard's corrections so far: a count of the run's, not of the particles'
    /// state, so 0 here and the run's total from [`crate::sim::Simulation::diagnostics`].
    pub wall_contacts: u64,
}

impl Diagnostics {
    pub fn measure(particles: &[Particle], world: &World) -> Self {
        let mut tally = Tally::default();
        for p in particles {
            tally.add(p, world);
        }
        tally.finish()
    }
}

/// The [`Diagnostics`] of some of the particles, to be merged with the rest's: what a domain
/// sends the coordinator instead of its particles. Merging in any order gives the same bits.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Tally {
    particles: u64,
    front_x_m: f32,
    kinetic_energy_j: ExactSum,
    momentum_kg_m_s: [ExactSum; 2],
    max_density_error: f32,
    density_error_sum: ExactSum,
    max_speed_m_s: f32,
    outside: u64,
}

impl Default for Tally {
    fn default() -> Self {
        Self {
            particles: 0,
            front_x_m: f32::NEG_INFINITY,
            kinetic_energy_j: ExactSum::default(),
            momentum_kg_m_s: [ExactSum::default(); 2],
            max_density_error: 0.0,
            density_error_sum: ExactSum::default(),
            max_speed_m_s: 0.0,
            outside: 0,
        }
    }
}

impl Tally {
    pub fn add(&mut self, p: &Particle, world: &World) {
        let m = world.particle_mass_kg as f64;
        let v = p.velocity_m_s.as_dvec2();
        self.particles += 1;
        self.front_x_m = self.front_x_m.max(p.position_m.x);
        self.kinetic_energy_j.add(0.5 * m * v.length_squared());
        self.momentum_kg_m_s[0].add(m * v.x);
        self.momentum_kg_m_s[1].add(m * v.y);
        self.max_speed_m_s = self.max_speed_m_s.max(p.velocity_m_s.length());
        let error = (p.density_kg_m3 / world.rest_density_kg_m3() - 1.0).max(0.0);
        self.max_density_error = self.max_density_error.max(error);
        self.density_error_sum.add(error as f64);
        if !world.boundary.contains(p.position_m) {
            self.outside += 1;
        }
    }

    pub fn merge(&mut self, other: &Tally) {
        self.particles += other.particles;
        self.front_x_m = self.front_x_m.max(other.front_x_m);
        self.kinetic_energy_j.merge(other.kinetic_energy_j);
        for (a, b) in self.momentum_kg_m_s.iter_mut().zip(other.momentum_kg_m_s) {
            a.merge(b);
        }
        self.max_speed_m_s = self.max_speed_m_s.max(other.max_speed_m_s);
        self.max_density_error = self.max_density_error.max(other.max_density_error);
        self.density_error_sum.merge(other.density_error_sum);
        self.outside += other.outside;
    }

    pub fn finish(&self) -> Diagnostics {
        let mean_density_error = if self.particles > 0 {
            (self.density_error_sum.value() / self.particles as f64) as f32
        } else {
            0.0
        };
        Diagnostics {
            front_x_m: self.front_x_m,
            kinetic_energy_j: self.kinetic_energy_j.value(),
            max_density_error: self.max_density_error,
            mean_density_error,
            max_speed_m_s: self.max_speed_m_s,
            momentum_kg_m_s: DVec2::new(
                self.momentum_kg_m_s[0].value(),
                self.momentum_kg_m_s[1].value(),
            ),
            outside: self.outside as usize,
            wall_contacts: 0,
        }
    }
}
