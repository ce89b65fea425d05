//! What a pass tallies of the particles it wrote: maxima and exact sums, so that any split of
//! the particles merges, in any order, to the same bits.

use crate::exact_sum::ExactSum;
use crate::particle::Particle;
use crate::sensor::SensorSums;
use crate::solver::World;
use crate::solver::wall_pass::WallColumns;
use serde::{Deserialize, Serialize};

/// What a pass tallies of the particles it wrote.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Reduce {
    Nothing,
    /// The largest speed² and acceleration²: the next time step's limits.
    Motion,
    /// The sum of the compression `max(ρ/ρ0 − 1, 0)`, and the count: its mean.
    Compression,
    /// A solve's residual, which no particle field holds: the phase tallies it as it computes
    /// ([`crate::solver::run_phase`]), as exact sums.
    Residual,
}

impl Reduce {
    /// Adds the particles a pass `read` and `written` to `into`. The motion pass also tallies
    /// the sensors, from what it read: the pressure the step applied, where it was applied
    /// (the walls' from `walls`, the wall pass's values, if it ran).
    #[inline]
    pub fn add(
        self,
        read: &[Particle],
        written: &[Particle],
        walls: &WallColumns,
        world: &World,
        into: &mut Reduction,
    ) {
        match self {
            Reduce::Nothing | Reduce::Residual => {}
            Reduce::Motion => {
                if !world.sensors.is_empty() {
                    let sums = into.sensors.get_or_insert_with(Default::default);
                    crate::solver::add_sensor_loads(sums, read, walls, world);
                }
                for p in written {
                    into.speed2_max = into.speed2_max.max(p.velocity_m_s.length_squared());
                    into.acceleration2_max = into
                        .acceleration2_max
                        .max(p.acceleration_m_s2.length_squared());
                }
            }
            Reduce::Compression => {
                let rho0 = world.rest_density_kg_m3();
                for p in written {
                    into.error_sum
                        .add((p.density_kg_m3 / rho0 - 1.0).max(0.0) as f64);
                }
                into.count += written.len() as u64;
            }
        }
    }
}

/// The combined tallies of a segment: maxima and exact sums, so any split of the particles
/// merges, in any order, to the same bits.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Reduction {
    pub speed2_max: f32,
    pub acceleration2_max: f32,
    pub error_sum: ExactSum,
    pub count: u64,
    /// The largest error tallied (a solve's residual): a maximum, so order-free.
    pub error_max: f32,
    /// The wall contact guard's corrections ([`crate::boundary::Boundary::contact`]).
    pub wall_contacts: u64,
    /// The motion pass's sensor sums (the world's sensors, in order): none in a world without
    /// sensors, so that its reductions stay a few words.
    pub sensors: Option<Box<SensorSums>>,
}

impl Reduction {
    /// Adds what a phase tallied as it computed (its residuals, its wall contacts).
    pub fn add_tally(&mut self, tally: &crate::solver::PhaseTally) {
        self.error_sum.merge(tally.residual_sum);
        self.count += tally.residual_count;
        self.error_max = self.error_max.max(tally.residual_max);
        self.wall_contacts += tally.wall_contacts;
    }

    pub fn merge(&mut self, other: &Reduction) {
        self.speed2_max = self.speed2_max.max(other.speed2_max);
        self.acceleration2_max = self.acceleration2_max.max(other.acceleration2_max);
        self.error_sum.merge(other.error_sum);
        self.count += other.count;
        self.error_max = self.error_max.max(other.error_max);
        self.wall_contacts += other.wall_contacts;
        if let Some(other) = &other.sensors {
            self.sensors
                .get_or_insert_with(Default::default)
                .merge(other);
        }
    }

    /// The mean of the summed error (0 over no particles).
    pub fn mean_error(&self) -> f64 {
        if self.count == 0 {
            0.0
        } else {
            self.error_sum.value() / self.count as f64
        }
    }

    /// The largest speed and acceleration, for the time step.
    pub fn maxima(&self) -> (f32, f32) {
        (self.speed2_max.sqrt(), self.acceleration2_max.sqrt())
    }
}
