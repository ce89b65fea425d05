//! The read-only side of a phase: the particles as the last pass left them, in the grid's
//! order, and the columns of what neighbour sums read of them.

#[cfg(doc)]
use super::World;
use super::near::NearRows;
use super::{Solve, StepScratchSlots, wall_pass};
use crate::grid::Grid;
use crate::lanes::Column;
use crate::particle::Particle;

/// The particles as they were at the start of a phase, sorted by the grid's cells.
#[derive(Clone, Debug)]
pub struct Snapshot {
    pub particles: Vec<Particle>,
    pub grid: Grid,
    /// The fields neighbour sums read, copied out of `particles` by the driver
    /// ([`Snapshot::sort`], [`Snapshot::refresh_pressure`]).
    pub columns: Columns,
    /// The wall particles' values of the last wall pass ([`wall_pass`]; empty without one).
    pub walls: wall_pass::WallColumns,
    /// The particles' step scratch, in their order (none unless [`Snapshot::keep_step_scratch`]).
    pub scratch: StepScratchSlots,
    /// Which chunks of each particle's candidates hold its neighbours, for the present positions.
    pub near: NearRows,
}

/// The fields of the snapshot's particles that neighbour sums read, one [`Column`] each
/// (structure of arrays), so that eight candidates load as one vector.
#[derive(Clone, Debug, Default)]
pub struct Columns {
    pub x_m: Column,
    pub y_m: Column,
    pub vx_m_s: Column,
    pub vy_m_s: Column,
    /// `p/ρ²` in Pa·m⁶/kg², the term of the symmetric momentum equation.
    pub pressure_over_density_sq: Column,
    /// `1/ρ` in m³/kg.
    pub specific_volume_m3_kg: Column,
    /// The pressure acceleration of DFSPH's iterations, in m/s².
    pub ax_m_s2: Column,
    pub ay_m_s2: Column,
    /// The density at the start of the step (the continuity equation's neighbours').
    pub density_kg_m3: Column,
    /// Antuono's renormalised density gradient, in kg/m⁴.
    pub density_gradient_x_kg_m4: Column,
    pub density_gradient_y_kg_m4: Column,
}

impl Columns {
    /// Bytes per particle: of the eleven columns a run fills at most nine, the seven every run
    /// fills and either DFSPH's accelerations or Antuono's density gradient.
    pub const BYTES_PER_PARTICLE: usize = 9 * std::mem::size_of::<f32>();

    /// Makes room in the position, velocity and density columns for `n` particles.
    fn resize_motion(&mut self, n: usize) {
        for column in [
            &mut self.x_m,
            &mut self.y_m,
            &mut self.vx_m_s,
            &mut self.vy_m_s,
            &mut self.density_kg_m3,
        ] {
            column.resize(n);
        }
    }

    /// Writes particle `i`'s position, velocity and density: what a step's first pass reads
    /// of its neighbours.
    #[inline(always)]
    fn set_motion(&mut self, i: usize, p: &Particle) {
        self.x_m.set(i, p.position_m.x);
        self.y_m.set(i, p.position_m.y);
        self.vx_m_s.set(i, p.velocity_m_s.x);
        self.vy_m_s.set(i, p.velocity_m_s.y);
        self.density_kg_m3.set(i, p.density_kg_m3);
    }
}

impl Snapshot {
    /// A snapshot of `particles`, which must be in `grid`'s order.
    pub fn new(particles: Vec<Particle>, grid: Grid) -> Self {
        let mut snapshot = Self {
            particles,
            grid,
            columns: Columns::default(),
            walls: wall_pass::WallColumns::default(),
            scratch: StepScratchSlots::default(),
            near: NearRows::default(),
        };
        snapshot.refresh_motion();
        snapshot.refresh_pressure(Solve::Density);
        snapshot
    }

    /// Keeps a step scratch slot for every particle from the next sort on: for a run whose
    /// program computes step scratch ([`World::uses_step_scratch`]).
    pub fn keep_step_scratch(&mut self, keep: bool) {
        self.scratch = StepScratchSlots::new(keep);
        self.scratch.resize(self.particles.len());
    }

    /// Reorders the particles by the grid's cells, and within a cell by id (through `scratch`,
    /// which gets the old order's buffer), filling the position and velocity columns. `visit`
    /// sees every particle once, for facts gathered on the way. The order depends only on which
    /// particle is in which cell, never on the order before.
    pub fn sort(&mut self, scratch: &mut Vec<Particle>, visit: impl FnMut(&Particle)) {
        let old = std::mem::replace(&mut self.particles, std::mem::take(scratch));
        self.sort_from(&[&old], visit);
        *scratch = old;
    }

    /// Replaces the particles with those of `sources` that lie in the grid's columns (all of them
    /// in a whole grid; a window leaves out the rest), sorted as [`Snapshot::sort`] does, in the
    /// particles' own buffer.
    pub fn sort_from(&mut self, sources: &[&[Particle]], mut visit: impl FnMut(&Particle)) {
        let columns = &mut self.columns;
        columns.resize_motion(sources.iter().map(|s| s.len()).sum());
        self.grid.sort(
            sources,
            |p| {
                visit(p);
                p.position_m
            },
            |p| p.id,
            |i, p| columns.set_motion(i, p),
            &mut self.particles,
        );
        columns.resize_motion(self.particles.len());
        self.scratch.resize(self.particles.len());
        self.near.resize(self.particles.len());
    }

    /// Copies positions, velocities and densities into the columns.
    pub fn refresh_motion(&mut self) {
        self.near.resize(self.particles.len());
        self.refresh_velocity();
    }

    /// [`Snapshot::refresh_motion`] after a pass that left the particles where they were (a
    /// velocity's correction): the neighbours noted for their positions stand.
    pub fn refresh_velocity(&mut self) {
        self.columns.resize_motion(self.particles.len());
        for (i, p) in self.particles.iter().enumerate() {
            self.columns.set_motion(i, p);
        }
    }

    /// Copies the pressure terms of `solve`'s pressure (WCSPH's is the density's) into the
    /// columns: after a pass that wrote them, whose results the particles now hold.
    pub fn refresh_pressure(&mut self, solve: Solve) {
        let (particles, c) = (&self.particles, &mut self.columns);
        c.pressure_over_density_sq.fill(particles.iter().map(|p| {
            let pressure = match solve {
                Solve::Density => p.pressure_pa,
                Solve::Divergence => p.divergence_pressure_pa,
            };
            pressure / (p.density_kg_m3 * p.density_kg_m3)
        }));
        c.specific_volume_m3_kg
            .fill(particles.iter().map(|p| 1.0 / p.density_kg_m3));
    }

    /// Copies the density gradients into the columns.
    pub fn refresh_density_gradient(&mut self) {
        let (slots, c) = (&self.scratch, &mut self.columns);
        let n = self.particles.len();
        let gradient = |i: usize| slots.get(i).density_gradient_kg_m4();
        c.density_gradient_x_kg_m4
            .fill((0..n).map(|i| gradient(i).x));
        c.density_gradient_y_kg_m4
            .fill((0..n).map(|i| gradient(i).y));
    }

    /// Copies the accelerations into the columns.
    pub fn refresh_acceleration(&mut self) {
        let (particles, c) = (&self.particles, &mut self.columns);
        c.ax_m_s2
            .fill(particles.iter().map(|p| p.acceleration_m_s2.x));
        c.ay_m_s2
            .fill(particles.iter().map(|p| p.acceleration_m_s2.y));
    }
}
