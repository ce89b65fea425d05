//! Which chunks of a particle's candidate rows hold its neighbours, found once a step and kept
//! for the step's later passes while the positions stand.
//!
//! A 3×3 query visits each of its cell rows eight candidates at a time ([`crate::lanes`]); many
//! of those chunks hold no neighbour at all, and they lie at the rows' ends (a row is three
//! cells in x order; the support's circle reaches into the outer two). A pass that scans every
//! candidate ([`super::pairs::fluid_recording`]: the step's density passes, which need the
//! particle's own lane too) notes for each row the chunks from the first with a neighbour to
//! the last, and whether any wall particle is in reach ([`super::pairs::walls_recording`]); the
//! step's later passes visit only those ([`super::pairs::fluid_near`],
//! [`super::pairs::walls_near`]). Their terms are masked to the true neighbours, so a chunk
//! left out would have added ±0 to each lane, and `x + ±0 = x` for a lane sum that starts at +0
//! (never −0: an exact cancellation rounds to +0): the bits are those of the full scan. The
//! chunks kept keep their place in the row, so their lanes hold the same candidates.
//!
//! Each particle's note is stamped with the positions it was found for ([`NearRows::invalidate`]
//! at every sort and every refresh of the positions); a note of other positions is not read,
//! and the pass scans every candidate instead.

use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};

/// Rows a 3×3 query visits at most.
const ROWS: usize = 3;
/// A row's note that keeps the whole row: one whose counts do not fit in four bits.
const WHOLE_ROW: u32 = 0xff;
/// The bit past the rows' that says no wall particle is within the support.
const NO_WALLS: u32 = 1 << (8 * ROWS);

/// The chunks of one particle's candidate rows that hold its neighbours: per row, the chunks
/// before the first with a neighbour (four bits) and the chunks from it to the last (four
/// bits), or [`WHOLE_ROW`]; and whether any wall particle does ([`NO_WALLS`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RowNotes(u32);

impl RowNotes {
    /// Notes row `row` (its place in the query's order), whose chunks `first..=last` are the
    /// first and the last with a neighbour (`None`: no neighbour).
    pub fn note(&mut self, row: usize, near: Option<(usize, usize)>) {
        debug_assert!(row < ROWS);
        let code = match near {
            None => 0,
            Some((first, last)) if first < 15 && last - first < 15 => {
                (first as u32) << 4 | (last - first + 1) as u32
            }
            Some(_) => WHOLE_ROW,
        };
        self.0 = (self.0 & !(0xff << (8 * row))) | code << (8 * row);
    }

    /// Notes whether a wall particle is within the support.
    pub fn note_walls(&mut self, in_reach: bool) {
        self.0 = (self.0 & !NO_WALLS) | if in_reach { 0 } else { NO_WALLS };
    }

    /// Whether a wall particle may be within the support (unless noted otherwise).
    #[inline(always)]
    pub fn walls_in_reach(self) -> bool {
        self.0 & NO_WALLS == 0
    }

    /// The chunks of row `row` to visit, of a row of `chunks`: those from the first with a
    /// neighbour to the last, as a range of chunk indices.
    #[inline(always)]
    pub fn chunks(self, row: usize, chunks: usize) -> std::ops::Range<usize> {
        let code = (self.0 >> (8 * row)) & 0xff;
        if code == WHOLE_ROW {
            return 0..chunks;
        }
        let first = (code >> 4) as usize;
        let kept = (code & 0xf) as usize;
        first.min(chunks)..(first + kept).min(chunks)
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
    notes: Arc<[AtomicU64]>,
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
    pub const BYTES_PER_PARTICLE: usize = std::mem::size_of::<AtomicU64>();

    /// A note per particle of `n`, none of them read until written anew.
    pub fn resize(&mut self, n: usize) {
        if self.notes.len() != n {
            self.notes = (0..n).map(|_| AtomicU64::new(0)).collect();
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
                    .for_each(|n| n.store(0, Ordering::Relaxed));
                1
            }
            next => next,
        };
    }

    /// Particle `i`'s notes, if they were found for the present positions.
    #[inline(always)]
    pub fn get(&self, i: usize) -> Option<RowNotes> {
        let v = self.notes.get(i)?.load(Ordering::Relaxed);
        ((v >> 32) as u32 == self.stamp).then_some(RowNotes(v as u32))
    }

    /// Writes particle `i`'s notes for the present positions.
    #[inline(always)]
    pub fn set(&self, i: usize, notes: RowNotes) {
        if let Some(slot) = self.notes.get(i) {
            slot.store(
                (self.stamp as u64) << 32 | notes.0 as u64,
                Ordering::Relaxed,
            );
        }
    }
}

#[cfg(test)]
mod test {
    use super::*;

    #[test]
    fn a_note_gives_back_its_rows_and_keeps_a_row_it_cannot_hold_whole() {
        let mut notes = RowNotes::default();
        notes.note(0, Some((1, 2)));
        notes.note(1, None);
        notes.note(2, Some((3, 30)));
        assert_eq!(notes.chunks(0, 4), 1..3);
        assert_eq!(notes.chunks(1, 3), 0..0);
        assert_eq!(
            notes.chunks(2, 40),
            0..40,
            "more than four bits: the whole row"
        );
        // Rewriting a row replaces it alone.
        notes.note(0, Some((0, 3)));
        assert_eq!(notes.chunks(0, 4), 0..4);
        assert_eq!(notes.chunks(2, 40), 0..40);
        assert!(notes.walls_in_reach(), "unless noted otherwise");
        notes.note_walls(false);
        assert!(!notes.walls_in_reach());
        notes.note(2, None);
        assert!(
            !notes.walls_in_reach(),
            "the rows leave the walls' note alone"
        );
        assert_eq!(notes.chunks(0, 4), 0..4);
        notes.note_walls(true);
        assert!(notes.walls_in_reach());
    }

    #[test]
    fn notes_are_read_only_for_the_positions_they_were_found_for() {
        let mut rows = NearRows::default();
        rows.resize(3);
        assert_eq!(rows.get(1), None, "nothing written yet");
        let mut notes = RowNotes::default();
        notes.note(0, Some((1, 1)));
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
