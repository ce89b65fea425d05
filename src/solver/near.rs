//! Which chunks of a particle's candidate rows hold its neighbours, found once a step and kept
//! for the step's later passes while the positions stand.
//!
//! A 3×3 query visits each of its cell rows eight candidates at a time ([`crate::lanes`]); many
//! of those chunks hold no neighbour at all, and they lie at the rows' ends (a row is three
//! cells in x order; the support's circle reaches into the outer two). A pass that scans every
//! candidate ([`super::pairs::fluid_recording`]: the step's density passes, which need the
//! particle's own lane too) notes for each row the index range from the first chunk with a
//! neighbour to the last, and whether any wall particle is in reach
//! ([`super::pairs::walls_recording`]); the step's later passes visit only those ranges, without
//! a query of the grid ([`super::pairs::fluid_near`],
//! [`super::pairs::walls_near`]). Their terms are masked to the true neighbours, so a chunk
//! left out would have added ±0 to each lane, and `x + ±0 = x` for a lane sum that starts at +0
//! (never −0: an exact cancellation rounds to +0): the bits are those of the full scan. The
//! chunks kept keep their place in the row, so their lanes hold the same candidates.
//!
//! Each particle's note is stamped with the positions it was found for ([`NearRows::invalidate`]
//! at every sort and every refresh of the positions); a note of other positions is not read,
//! and the pass scans every candidate instead.

use std::ops::Range;
use std::sync::Arc;
use std::sync::atomic::{AtomicU32, Ordering};

/// Rows a 3×3 query visits at most.
const ROWS: usize = 3;
/// The flag that says no wall particle is within the support.
const NO_WALLS: u8 = 1;
/// The flag that says a row was too long to note: the particle's passes scan every candidate.
const UNNOTED: u8 = 2;

/// The candidates of one particle that hold its neighbours: of each row of its query, the index
/// range from the first chunk with a neighbour to the last (its start and its length, at most
/// 255); and whether any wall particle is in reach.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RowNotes {
    starts: [u32; ROWS],
    lengths: [u8; ROWS],
    flags: u8,
}

impl RowNotes {
    /// Notes row `row` (its place in the query's order), the candidates `range`, whose chunks
    /// `first..=last` of eight from its start are the first and the last with a neighbour
    /// (`None`: no neighbour).
    pub fn note(&mut self, row: usize, range: Range<usize>, near: Option<(usize, usize)>) {
        let kept = match near {
            Some((first, last)) => {
                let start = range.start + first * crate::lanes::LANES;
                start..(range.start + (last + 1) * crate::lanes::LANES).min(range.end)
            }
            None => range.start..range.start,
        };
        match (u32::try_from(kept.start), u8::try_from(kept.len())) {
            (Ok(start), Ok(length)) => {
                self.starts[row] = start;
                self.lengths[row] = length;
            }
            _ => self.flags |= UNNOTED,
        }
    }

    /// Notes whether a wall particle is within the support.
    pub fn note_walls(&mut self, in_reach: bool) {
        self.flags = (self.flags & !NO_WALLS) | if in_reach { 0 } else { NO_WALLS };
    }

    /// Whether a wall particle may be within the support (unless noted otherwise).
    #[inline(always)]
    pub fn walls_in_reach(self) -> bool {
        self.flags & NO_WALLS == 0
    }

    /// The candidates of each row to visit, if every row could be noted. A chunk keeps its
    /// place in its row (a range starts at a chunk of the full row), so its lanes.
    #[inline(always)]
    pub fn rows(self) -> Option<[Range<usize>; ROWS]> {
        (self.flags & UNNOTED == 0).then(|| {
            std::array::from_fn(|row| {
                let start = self.starts[row] as usize;
                start..start + self.lengths[row] as usize
            })
        })
    }

    fn words(self) -> [u32; 4] {
        let [a, b, c] = self.lengths;
        let packed = u32::from_le_bytes([a, b, c, self.flags]);
        [self.starts[0], self.starts[1], self.starts[2], packed]
    }

    fn from_words([s0, s1, s2, packed]: [u32; 4]) -> Self {
        let [a, b, c, flags] = packed.to_le_bytes();
        Self {
            starts: [s0, s1, s2],
            lengths: [a, b, c],
            flags,
        }
    }
}

/// One [`RowNotes`] per particle of a snapshot, in its order, each with the stamp of the
/// positions it was found for. A pass writes the notes of the particles it writes, and only
/// those, so each has one writer a pass; a later pass reads it after the engine's hand-off
/// between passes has ordered the write before it (as [`super::StepScratchSlots`]). Shared, not
/// copied, when a snapshot is cloned.
#[derive(Clone, Debug)]
pub struct NearRows {
    /// The positions' stamp: never 0, which no note carries until written.
    stamp: u32,
    notes: Arc<[[AtomicU32; 5]]>,
}

impl Default for NearRows {
    fn default() -> Self {
        Self {
            stamp: 1,
            notes: Arc::new([]),
        }
    }
}

impl NearRows {
    /// Bytes per particle.
    pub const BYTES_PER_PARTICLE: usize = std::mem::size_of::<[AtomicU32; 5]>();

    /// A note per particle of `n`, none of them read until written anew.
    pub fn resize(&mut self, n: usize) {
        if self.notes.len() != n {
            self.notes = (0..n).map(|_| Default::default()).collect();
        }
        self.invalidate();
    }

    /// The positions have changed: no note written before is read again.
    pub fn invalidate(&mut self) {
        self.stamp = match self.stamp.wrapping_add(1) {
            0 => {
                // The stamps begin again: no note of an earlier round may match one.
                self.notes
                    .iter()
                    .for_each(|n| n[0].store(0, Ordering::Relaxed));
                1
            }
            next => next,
        };
    }

    /// Particle `i`'s notes, if they were found for the present positions.
    #[inline(always)]
    pub fn get(&self, i: usize) -> Option<RowNotes> {
        let slot = self.notes.get(i)?;
        (slot[0].load(Ordering::Relaxed) == self.stamp).then(|| {
            RowNotes::from_words(std::array::from_fn(|k| slot[k + 1].load(Ordering::Relaxed)))
        })
    }

    /// Writes particle `i`'s notes for the present positions.
    #[inline(always)]
    pub fn set(&self, i: usize, notes: RowNotes) {
        if let Some(slot) = self.notes.get(i) {
            for (word, value) in slot[1..].iter().zip(notes.words()) {
                word.store(value, Ordering::Relaxed);
            }
            slot[0].store(self.stamp, Ordering::Relaxed);
        }
    }
}

#[cfg(test)]
mod test {
    use super::*;

    #[test]
    fn a_note_gives_back_its_rows_and_a_row_it_cannot_hold_leaves_the_particle_unnoted() {
        let mut notes = RowNotes::default();
        notes.note(0, 100..127, Some((1, 2)));
        notes.note(1, 300..310, None);
        notes.note(2, 500..540, Some((0, 4)));
        assert_eq!(notes.rows(), Some([108..124, 300..300, 500..540]));
        // A row short of three (the grid's edge) visits nothing.
        let mut edge = RowNotes::default();
        edge.note(0, 7..20, Some((0, 1)));
        assert_eq!(edge.rows(), Some([7..20, 0..0, 0..0]));
        assert!(notes.walls_in_reach(), "unless noted otherwise");
        notes.note_walls(false);
        assert!(!notes.walls_in_reach());
        notes.note(2, 500..540, Some((1, 1)));
        assert!(
            !notes.walls_in_reach(),
            "the rows leave the walls' note alone"
        );
        assert_eq!(notes.rows(), Some([108..124, 300..300, 508..516]));
        notes.note_walls(true);
        assert!(notes.walls_in_reach());
        // Over 255 candidates kept in a row: the particle scans every candidate.
        notes.note(1, 0..400, Some((0, 40)));
        assert_eq!(notes.rows(), None);
        assert_eq!(RowNotes::from_words(notes.words()), notes);
    }

    #[test]
    fn notes_are_read_only_for_the_positions_they_were_found_for() {
        let mut rows = NearRows::default();
        rows.resize(3);
        assert_eq!(rows.get(1), None, "nothing written yet");
        let mut notes = RowNotes::default();
        notes.note(0, 8..30, Some((1, 1)));
        rows.set(1, notes);
        assert_eq!(rows.get(1), Some(notes));
        let copy = rows.clone();
        assert_eq!(copy.get(1), Some(notes), "a clone shares them");
        rows.invalidate();
        assert_eq!(rows.get(1), None, "the positions moved");
        assert_eq!(rows.get(7), None, "no such particle");
        // The stamp never comes back to 0, the stamp of a slot never written.
        rows.set(2, notes);
        rows.stamp = u32::MAX;
        rows.set(0, notes);
        rows.invalidate();
        assert_eq!(rows.stamp, 1);
        rows.stamp = 3;
        assert_eq!(rows.get(2), None, "a note of an earlier round of stamps");
    }
}
