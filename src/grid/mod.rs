//! Neighbour search in O(n): a uniform grid of square cells, one support radius wide.
//!
//! Every step the particles are reordered by cell with a stable counting sort, so that a cell's
//! particles are contiguous and neighbours sit close in memory. Cells are numbered row by row, so
//! the three cells of one row of a 3×3 query are one contiguous index range: a query is three
//! slices, visited in a fixed order, which keeps every neighbour sum deterministic.
//!
//! Positions outside the grid's box are clamped into its edge cells. Clamping moves a point by at
//! most whole cells towards the box and never separates two points by more cells than before, so
//! two particles closer than one cell still land in adjacent cells: a query returns a superset of
//! the true neighbours, and the distance test in the caller keeps it exact.

use glam::Vec2;
use std::ops::Range;

#[cfg(test)]
mod test;

#[derive(Clone, Debug, PartialEq)]
pub struct Grid {
    origin_m: Vec2,
    inv_cell_m: f32,
    columns: usize,
    rows: usize,
    /// `cell_start[c]..cell_start[c + 1]` are the sorted indices of cell `c`'s particles.
    cell_start: Vec<u32>,
    /// Scratch: each particle's cell, and a write cursor per cell, kept between sorts.
    cell_of: Vec<u32>,
    cursor: Vec<u32>,
}

impl Grid {
    /// A grid covering the box `min_m..max_m` with cells `cell_m` wide (at least one cell).
    pub fn new(min_m: Vec2, max_m: Vec2, cell_m: f32) -> Self {
        let extent = (max_m - min_m).max(Vec2::ZERO);
        let columns = ((extent.x / cell_m).ceil() as usize).max(1);
        let rows = ((extent.y / cell_m).ceil() as usize).max(1);
        Self {
            origin_m: min_m,
            inv_cell_m: 1.0 / cell_m,
            columns,
            rows,
            cell_start: vec![0; columns * rows + 1],
            cell_of: Vec::new(),
            cursor: Vec::new(),
        }
    }

    pub fn cell_count(&self) -> usize {
        self.columns * self.rows
    }

    /// Column and row of the cell holding `p`, clamped into the grid.
    #[inline(always)]
    fn coords(&self, p: Vec2) -> (usize, usize) {
        let c = (p - self.origin_m) * self.inv_cell_m;
        // `as usize` saturates: negative and NaN give 0, +∞ gives usize::MAX.
        let x = (c.x.max(0.0) as usize).min(self.columns - 1);
        let y = (c.y.max(0.0) as usize).min(self.rows - 1);
        (x, y)
    }

    /// Writes `src` into `dst` ordered by cell, keeping the input order within a cell (stable),
    /// and records where each cell starts. `position` is called once per item, in order, and
    /// `placed(index, item)` once per item with its index in `dst`, so a caller can gather other
    /// per-item facts, or fill other arrays in the new order, in the same passes over memory.
    pub fn sort<T: Copy>(
        &mut self,
        src: &[T],
        mut position: impl FnMut(&T) -> Vec2,
        mut placed: impl FnMut(usize, &T),
        dst: &mut Vec<T>,
    ) {
        self.cell_of.clear();
        self.cell_start.iter_mut().for_each(|s| *s = 0);
        for item in src {
            let (x, y) = self.coords(position(item));
            let cell = y * self.columns + x;
            self.cell_of.push(cell as u32);
            self.cell_start[cell + 1] += 1;
        }
        for c in 0..self.cell_count() {
            self.cell_start[c + 1] += self.cell_start[c];
        }
        dst.clear();
        dst.reserve(src.len());
        // Fill in place through a cursor per cell; every slot is written exactly once.
        let mut cursor = std::mem::take(&mut self.cursor);
        cursor.clear();
        cursor.extend_from_slice(&self.cell_start[..self.cell_count()]);
        let spare = dst.spare_capacity_mut();
        for (item, &cell) in src.iter().zip(&self.cell_of) {
            let slot = &mut cursor[cell as usize];
            spare[*slot as usize].write(*item);
            placed(*slot as usize, item);
            *slot += 1;
        }
        // SAFETY: the cursors partition 0..src.len(), so every element up to len was written.
        unsafe { dst.set_len(src.len()) };
        self.cursor = cursor;
    }

    /// Calls `visit` with the index ranges of the 3×3 cells around `p`, one range per row,
    /// bottom row first: the fixed order of every neighbour sum.
    #[inline(always)]
    pub fn for_each_candidate_range(&self, p: Vec2, mut visit: impl FnMut(Range<usize>)) {
        let (cx, cy) = self.coords(p);
        let x0 = cx.saturating_sub(1);
        let x1 = (cx + 1).min(self.columns - 1);
        for y in cy.saturating_sub(1)..=(cy + 1).min(self.rows - 1) {
            let row = y * self.columns;
            let start = self.cell_start[row + x0] as usize;
            let end = self.cell_start[row + x1 + 1] as usize;
            visit(start..end);
        }
    }

    /// Indices `j` of `positions` (sorted by this grid) with `|p − positions[j]| < radius_m`, in
    /// query order. For tests and tools; the phases run the same query eight candidates at a time.
    pub fn neighbours(&self, p: Vec2, positions: &[Vec2], radius_m: f32) -> Vec<usize> {
        let r2 = radius_m * radius_m;
        let mut found = Vec::new();
        self.for_each_candidate_range(p, |range| {
            found.extend(range.filter(|&j| (positions[j] - p).length_squared() < r2));
        });
        found
    }
}
