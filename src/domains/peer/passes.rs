//! A domain's passes over its own particles: a neighbour pass, the wall pass and the motion
//! pass, each sending the neighbours what their next pass reads.

use super::{Domain, Running};
use crate::domains::protocol::{Halo, Migrants, Report, Side, ToDomain};
use crate::particle::Particle;
use crate::program::{Fields, Pass, Reduction};
use crate::solver::wall_pass::WALL_VALUES;
use crate::solver::{Phase, StepContext};
use actors::mesh::Outbox;
use std::ops::Range;

impl Domain {
    /// Runs `phase` on the owned particles, band by band, writing each one's result at its own
    /// index of `out` (sized to the local set; the halo's entries are left as they were), and
    /// hands each band's input and results to `done` while they are in cache.
    pub(super) fn run(
        &self,
        phase: Phase,
        ctx: StepContext,
        out: &mut Vec<Particle>,
        reduction: &mut Reduction,
        mut done: impl FnMut(&[Particle], &[Particle], &mut Reduction),
    ) -> Result<(), Report> {
        out.resize(self.snapshot.particles.len(), Particle::default());
        for band in self.bands(self.columns.clone()) {
            let first = band.start;
            let mut tally = crate::solver::PhaseTally::default();
            crate::solver::run_phase(
                phase,
                &mut out[band.clone()],
                first,
                &self.snapshot,
                &self.world,
                ctx,
                &mut tally,
            )
            .map_err(|error| self.failed(phase, error))?;
            reduction.add_tally(&tally);
            done(
                &self.snapshot.particles[band.clone()],
                &out[band],
                reduction,
            );
        }
        Ok(())
    }

    /// A pass whose results the next pass reads: they become the snapshot, beside the halo as
    /// it was, and the published fields of the border columns go to the neighbours.
    pub(super) fn pass(
        &mut self,
        pass: Pass,
        running: &mut Running,
        out: &mut Outbox<ToDomain, Report>,
    ) -> Result<(), Report> {
        let mut next = std::mem::take(&mut self.results);
        let (world, walls) = (&self.world, &self.snapshot.walls);
        self.run(
            pass.phase,
            running.ctx,
            &mut next,
            &mut running.reduction,
            |read, band, reduction| pass.reduce.add(read, band, walls, world, reduction),
        )?;
        for side in Side::BOTH {
            if self.has(side) {
                let c = self.halo_column(side);
                for band in self.bands(c..c + 1) {
                    next[band.clone()].copy_from_slice(&self.snapshot.particles[band]);
                }
            }
        }
        std::mem::swap(&mut self.snapshot.particles, &mut next);
        self.results = next;
        if pass.publishes == Fields::NONE {
            return Ok(());
        }
        let publish = self.published;
        self.published += 1;
        let width = pass.publishes.scalars();
        for side in Side::BOTH {
            if !self.has(side) {
                continue;
            }
            let column = self.border_column(side);
            let indices: Vec<usize> = self
                .bands(column..column + 1)
                .into_iter()
                .flatten()
                .collect();
            let mut halo = Halo {
                step: self.step,
                publish,
                ids: Vec::with_capacity(indices.len()),
                values: Vec::with_capacity(indices.len() * width),
            };
            for i in indices {
                let p = &self.snapshot.particles[i];
                halo.ids.push(p.id);
                let scratch = self.snapshot.scratch.get(i);
                pass.publishes.values(p, &scratch, &mut halo.values);
            }
            self.counters.messages += 1;
            self.counters.bytes += (halo.ids.len() * (4 + 4 * width)) as u64;
            out.send(self.neighbour(side), ToDomain::Halo(side.opposite(), halo));
        }
        self.awaiting = Some((publish, pass.publishes));
        Ok(())
    }

    /// The wall indices of the boundary's particles in whole-grid columns `columns`, row by row.
    pub(super) fn wall_indices(&self, columns: Range<usize>) -> impl Iterator<Item = usize> + '_ {
        let grid = &self.world.boundary.grid;
        (0..grid.rows()).flat_map(move |row| grid.band(row, columns.clone()))
    }

    /// The wall pass: the wall particles in this slab's columns, from the fluid it holds (its
    /// own and its halo's, which reach every fluid neighbour of those walls); the values of
    /// those in the border columns go to the neighbours, for their halos.
    pub(super) fn wall_pass(&mut self, out: &mut Outbox<ToDomain, Report>) {
        let owned: Vec<usize> = self.wall_indices(self.columns.clone()).collect();
        crate::solver::wall_pass::wall_pass(owned, &mut self.snapshot, &self.world);
        let publish = self.published;
        self.published += 1;
        for side in Side::BOTH {
            if !self.has(side) {
                continue;
            }
            let column = self.border_column(side);
            let indices: Vec<usize> = self.wall_indices(column..column + 1).collect();
            let mut halo = Halo {
                step: self.step,
                publish,
                ids: Vec::with_capacity(indices.len()),
                values: Vec::with_capacity(indices.len() * WALL_VALUES),
            };
            for w in indices {
                halo.ids.push(w as u32);
                halo.values.extend(self.snapshot.walls.values(w));
            }
            self.counters.messages += 1;
            self.counters.bytes += (halo.ids.len() * (4 + 4 * WALL_VALUES)) as u64;
            out.send(self.neighbour(side), ToDomain::Halo(side.opposite(), halo));
        }
        self.awaiting = Some((publish, Fields::WALL));
    }

    /// The step's last pass, which moves the particles: its results stay in `results`, and each
    /// particle goes to every domain that needs it next step, by its new column.
    pub(super) fn motion_pass(
        &mut self,
        pass: Pass,
        running: &mut Running,
        out: &mut Outbox<ToDomain, Report>,
    ) -> Result<(), Report> {
        let mut results = std::mem::take(&mut self.results);
        let (grid, walls) = (&self.snapshot.grid, &self.snapshot.walls);
        // Most stay well inside the slab, needed here only.
        let inside = self.columns.start + 1..self.columns.end.saturating_sub(1);
        let mut sends: [Vec<Particle>; 2] = [Vec::new(), Vec::new()];
        let (world, partition, index) = (&self.world, &self.partition, self.index);
        let ctx = running.ctx;
        let Running { reduction, far, .. } = running;
        let outcome = self.run(
            pass.phase,
            ctx,
            &mut results,
            reduction,
            |read, band, reduction| {
                pass.reduce.add(read, band, walls, world, reduction);
                for p in band {
                    let column = grid.global_coords(p.position_m).0;
                    if inside.contains(&column) {
                        continue;
                    }
                    // Kept here or not, the next step's sort decides again by the same column: it
                    // keeps what lies in the window, the columns `recipients` names this domain for.
                    for d in partition.recipients(column) {
                        match d {
                            d if d == index => {}
                            d if d + 1 == index => sends[Side::Left as usize].push(*p),
                            d if d == index + 1 => sends[Side::Right as usize].push(*p),
                            d => far.push((d, *p)),
                        }
                    }
                }
            },
        );
        self.results = results;
        outcome?;
        for side in Side::BOTH {
            if self.has(side) {
                let particles = std::mem::take(&mut sends[side as usize]);
                self.counters.messages += 1;
                self.counters.bytes += (particles.len() * std::mem::size_of::<Particle>()) as u64;
                out.send(
                    self.neighbour(side),
                    ToDomain::Exchange(
                        side.opposite(),
                        Migrants {
                            after_step: Some(self.step),
                            particles,
                        },
                    ),
                );
            }
        }
        Ok(())
    }
}
