//! A domain's borders: which columns its neighbours hold, the halo it receives of their
//! border columns and the migrants that cross into it, applied before a pass reads them, and
//! the reports of what went wrong there.

use super::Domain;
use crate::backend::BackendError;
use crate::domains::protocol::{Halo, Migrants, Report, Side};
use crate::particle::Particle;
use crate::program::Fields;
use crate::solver::Phase;
use crate::solver::wall_pass::WALL_VALUES;
use std::ops::Range;

impl Domain {
    pub(super) fn has(&self, side: Side) -> bool {
        match side {
            Side::Left => self.index > 0,
            Side::Right => self.index + 1 < self.partition.domains(),
        }
    }

    pub(super) fn neighbour(&self, side: Side) -> usize {
        match side {
            Side::Left => self.index - 1,
            Side::Right => self.index + 1,
        }
    }

    /// The local index ranges of the particles in whole-grid columns `columns`, row by row.
    pub(super) fn bands(&self, columns: Range<usize>) -> Vec<Range<usize>> {
        (0..self.snapshot.grid.rows())
            .map(|row| self.snapshot.grid.band(row, columns.clone()))
            .filter(|r| !r.is_empty())
            .collect()
    }

    /// The snapshot's particles in whole-grid columns `columns`, row by row.
    pub(super) fn particles_in(
        &self,
        columns: Range<usize>,
    ) -> impl Iterator<Item = Particle> + '_ {
        self.bands(columns)
            .into_iter()
            .flat_map(|band| &self.snapshot.particles[band])
            .copied()
    }

    /// The particles this domain computed last (its owned bands of `results`).
    pub(super) fn owned_results(&self) -> impl Iterator<Item = &Particle> {
        self.bands(self.columns.clone())
            .into_iter()
            .flat_map(|band| &self.results[band])
    }

    /// The whole-grid column just outside the slab on `side` (which must have a neighbour).
    pub(super) fn halo_column(&self, side: Side) -> usize {
        match side {
            Side::Left => self.columns.start - 1,
            Side::Right => self.columns.end,
        }
    }

    /// The slab's own column on `side`: a neighbour's halo.
    pub(super) fn border_column(&self, side: Side) -> usize {
        match side {
            Side::Left => self.columns.start,
            Side::Right => self.columns.end - 1,
        }
    }

    pub(super) fn failed(&self, phase: Phase, error: crate::solver::ParticleFault) -> Report {
        Report::Failed {
            phase,
            failure: BackendError::Failed {
                worker: self.index,
                batch: self.index,
                error,
            },
        }
    }

    /// A neighbour's message that is not the one the protocol expects.
    pub(super) fn lost(&self, phase: Phase, side: Side, what: &str) -> Report {
        Report::Failed {
            phase,
            failure: BackendError::Lost {
                worker: self.neighbour(side),
                detail: format!("domain {}: {what}", self.index),
            },
        }
    }

    /// Whether the migrants of the step before are in from every neighbour there is.
    pub(super) fn migrants_in(&self) -> bool {
        Side::BOTH
            .into_iter()
            .all(|s| !self.has(s) || self.exchange[s as usize].is_some())
    }

    /// The local set of step `step`: the owned particles of the last step's results that stay
    /// in the window (the slab and its halo columns), then what came in, sorted in one pass
    /// straight into the last snapshot's buffer.
    pub(super) fn sort(&mut self, step: u64, far: &[Particle]) -> Result<(), Report> {
        for side in Side::BOTH {
            if let Some(Migrants {
                after_step: Some(after),
                ..
            }) = &self.exchange[side as usize]
                && after + 1 != step
            {
                return Err(self.lost(
                    Phase::DensityPressure,
                    side,
                    &format!("its migrants are of step {after}, not of the step before {step}"),
                ));
            }
        }
        let owned = self.bands(self.columns.clone());
        let sources: Vec<&[Particle]> = owned
            .into_iter()
            .map(|band| &self.results[band])
            .chain(
                self.exchange
                    .iter()
                    .flatten()
                    .map(|m| m.particles.as_slice()),
            )
            .chain([far])
            .collect();
        self.snapshot.sort_from(&sources, |_| {});
        self.exchange = [None, None];
        Ok(())
    }

    /// Whether the halo values of the next publish are in from every neighbour there is
    /// (which publish they are is checked as they are applied).
    pub(super) fn halo_in(&self) -> bool {
        Side::BOTH
            .into_iter()
            .all(|s| !self.has(s) || self.halos[s as usize].front().is_some())
    }

    /// Writes the neighbours' values of publish `publish` of `fields` into the halo.
    pub(super) fn apply_halo(
        &mut self,
        phase: Phase,
        publish: u32,
        fields: Fields,
    ) -> Result<(), Report> {
        let width = fields.scalars();
        for side in Side::BOTH {
            if !self.has(side) {
                continue;
            }
            let Some(halo) = self.halos[side as usize].pop_front() else {
                continue;
            };
            if halo.step != self.step || halo.publish != publish {
                return Err(self.lost(
                    phase,
                    side,
                    &format!(
                        "its halo values are of step {} publish {}, not of step {} publish {publish}",
                        halo.step, halo.publish, self.step
                    ),
                ));
            }
            let column = self.halo_column(side);
            if fields == Fields::WALL {
                self.apply_wall_halo(phase, side, column, halo)?;
                continue;
            }
            let halo_indices: Vec<usize> = self
                .bands(column..column + 1)
                .into_iter()
                .flatten()
                .collect();
            if halo_indices.len() != halo.ids.len() || halo.values.len() != width * halo.ids.len() {
                return Err(self.lost(phase, side, "its halo values do not match its halo"));
            }
            for ((i, id), values) in halo_indices
                .into_iter()
                .zip(halo.ids)
                .zip(halo.values.chunks_exact(width.max(1)))
            {
                let p = &mut self.snapshot.particles[i];
                if p.id != id {
                    return Err(self.lost(phase, side, "its halo values are for other particles"));
                }
                let mut scratch = self.snapshot.scratch.get(i);
                fields.set(p, &mut scratch, values);
                self.snapshot.scratch.set(i, scratch);
            }
        }
        fields.refresh(&mut self.snapshot);
        Ok(())
    }

    /// Writes a neighbour's wall values into the wall particles of halo column `column`.
    pub(super) fn apply_wall_halo(
        &mut self,
        phase: Phase,
        side: Side,
        column: usize,
        halo: Halo,
    ) -> Result<(), Report> {
        let indices: Vec<usize> = self.wall_indices(column..column + 1).collect();
        if indices.len() != halo.ids.len()
            || halo.values.len() != WALL_VALUES * indices.len()
            || indices
                .iter()
                .zip(&halo.ids)
                .any(|(&w, &id)| w != id as usize)
        {
            return Err(self.lost(phase, side, "its wall values do not match its halo's walls"));
        }
        let mut walls = std::mem::take(&mut self.snapshot.walls);
        walls.ensure(self.world.boundary.positions_m.len());
        for (w, values) in indices
            .into_iter()
            .zip(halo.values.chunks_exact(WALL_VALUES))
        {
            walls.set(w, values.try_into().expect("chunks of WALL_VALUES"));
        }
        self.snapshot.walls = walls;
        Ok(())
    }
}
