//! The particle fields a pass publishes to its neighbours, and how each reaches them: as
//! scalar values in a domain's halo, and as the snapshot's columns.

use crate::particle::Particle;
use crate::solver::{Solve, StepScratch};
use glam::Vec2;
use serde::{Deserialize, Serialize};

/// A scalar field: its flag, how to read it of a particle and its step scratch, how to write it.
type Scalar = (
    Fields,
    fn(&Particle, &StepScratch) -> f32,
    fn(&mut Particle, &mut StepScratch, f32),
);

/// A set of particle fields a pass writes that the next pass reads from neighbours.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Fields(u8);

impl Fields {
    pub const NONE: Fields = Fields(0);
    pub const DENSITY: Fields = Fields(1);
    pub const PRESSURE: Fields = Fields(2);
    /// Position, velocity and acceleration: the particles move. Only the last pass of a step may
    /// publish it; engines then re-sort (the shared snapshot) or migrate (the domains).
    pub const MOTION: Fields = Fields(4);
    /// DFSPH's divergence pressure.
    pub const DIVERGENCE_PRESSURE: Fields = Fields(8);
    /// The velocity alone, the particles where they are (DFSPH's corrections).
    pub const VELOCITY: Fields = Fields(16);
    /// The acceleration alone (DFSPH's pressure acceleration).
    pub const ACCELERATION: Fields = Fields(32);
    /// Antuono's renormalised density gradient (in the particle's step scratch, which DFSPH's
    /// program, the scratch's other user, never publishes).
    pub const DENSITY_GRADIENT: Fields = Fields(64);
    /// The wall particles' values of a wall pass ([`crate::solver::wall_pass`]): not a particle
    /// field, so not among the scalars; the domains send it as wall values.
    pub const WALL: Fields = Fields(128);
    /// What neighbours hold at a step's start, before any pass: the positions, velocities and
    /// start-of-step densities the sort (or migration) put in the columns.
    pub const AT_START: Fields = Fields(Fields::MOTION.0 | Fields::VELOCITY.0);

    /// The scalar fields, in the order [`Fields::values`] lists them.
    const SCALARS: [Scalar; 9] = [
        (
            Fields::DENSITY,
            |p, _| p.density_kg_m3,
            |p, _, v| p.density_kg_m3 = v,
        ),
        (
            Fields::PRESSURE,
            |p, _| p.pressure_pa,
            |p, _, v| p.pressure_pa = v,
        ),
        (
            Fields::DIVERGENCE_PRESSURE,
            |p, _| p.divergence_pressure_pa,
            |p, _, v| p.divergence_pressure_pa = v,
        ),
        (
            Fields::VELOCITY,
            |p, _| p.velocity_m_s.x,
            |p, _, v| p.velocity_m_s.x = v,
        ),
        (
            Fields::VELOCITY,
            |p, _| p.velocity_m_s.y,
            |p, _, v| p.velocity_m_s.y = v,
        ),
        (
            Fields::ACCELERATION,
            |p, _| p.acceleration_m_s2.x,
            |p, _, v| p.acceleration_m_s2.x = v,
        ),
        (
            Fields::ACCELERATION,
            |p, _| p.acceleration_m_s2.y,
            |p, _, v| p.acceleration_m_s2.y = v,
        ),
        (
            Fields::DENSITY_GRADIENT,
            |_, s| s.density_gradient_kg_m4().x,
            |_, s, v| {
                let g = s.density_gradient_kg_m4();
                *s = StepScratch::density_gradient(Vec2::new(v, g.y));
            },
        ),
        (
            Fields::DENSITY_GRADIENT,
            |_, s| s.density_gradient_kg_m4().y,
            |_, s, v| {
                let g = s.density_gradient_kg_m4();
                *s = StepScratch::density_gradient(Vec2::new(g.x, v));
            },
        ),
    ];

    /// What neighbours hold once `published` is: the pressure column holds one solve's
    /// pressure at a time ([`Fields::refresh`]).
    pub(super) const fn after(self, published: Fields) -> Fields {
        let replaced = if published.contains(Fields::DIVERGENCE_PRESSURE) {
            Fields::PRESSURE.0
        } else if published.intersects(Fields(Fields::DENSITY.0 | Fields::PRESSURE.0)) {
            Fields::DIVERGENCE_PRESSURE.0
        } else {
            0
        };
        Fields((self.0 & !replaced) | published.0)
    }

    /// These fields less `other`'s.
    pub const fn without(self, other: Fields) -> Fields {
        Fields(self.0 & !other.0)
    }

    pub const fn union(self, other: Fields) -> Fields {
        Fields(self.0 | other.0)
    }

    pub const fn contains(self, other: Fields) -> bool {
        self.0 & other.0 == other.0
    }

    pub const fn intersects(self, other: Fields) -> bool {
        self.0 & other.0 != 0
    }

    /// How many scalar values one particle of these fields takes (motion is not sent as values).
    pub fn scalars(self) -> usize {
        Self::SCALARS
            .iter()
            .filter(|(f, _, _)| self.contains(*f))
            .count()
    }

    /// Appends the values of these scalar fields of `p` and its step scratch to `out`.
    pub fn values(self, p: &Particle, scratch: &StepScratch, out: &mut Vec<f32>) {
        for (f, get, _) in Self::SCALARS {
            if self.contains(f) {
                out.push(get(p, scratch));
            }
        }
    }

    /// Writes `values` (as [`Fields::values`] listed them) into `p` and its step scratch.
    pub fn set(self, p: &mut Particle, scratch: &mut StepScratch, values: &[f32]) {
        let mut next = values.iter();
        for (f, _, set) in Self::SCALARS {
            if self.contains(f)
                && let Some(&v) = next.next()
            {
                set(p, scratch, v);
            }
        }
    }
}

impl Fields {
    /// Refreshes the snapshot's columns that derive from these fields, once a pass's results,
    /// holding them, are the snapshot's particles.
    pub fn refresh(self, snapshot: &mut crate::solver::Snapshot) {
        if self.contains(Fields::DIVERGENCE_PRESSURE) {
            snapshot.refresh_pressure(Solve::Divergence);
        } else if self.intersects(Fields::DENSITY.union(Fields::PRESSURE)) {
            snapshot.refresh_pressure(Solve::Density);
        }
        if self.contains(Fields::VELOCITY) {
            snapshot.refresh_velocity();
        }
        if self.contains(Fields::ACCELERATION) {
            snapshot.refresh_acceleration();
        }
        if self.contains(Fields::DENSITY_GRADIENT) {
            snapshot.refresh_density_gradient();
        }
    }
}
