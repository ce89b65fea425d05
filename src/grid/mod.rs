//! Neighbour search in O(n): a uniform grid of square cells, one support radius wide.
//!
//! Every step the particles are reordered by cell with a counting sort, and within a cell by a key
//! (the particle's id), so that a cell's particles are contiguous, neighbours sit close in memory,
//! and the order depends on nothing but which particles are in which cell. Cells are numbered row
//! by row, so the three cells of one row of a 3×3 query are one contiguous index range: a query is
//! three slices, visited in a fixed order, which keeps every neighbour sum deterministic.
//!
//! A grid can be a *window* of another: a band of its columns, with the same cells (a point's cell
//! is computed in the whole grid, then shifted), so a domain that holds the particles of its band
//! and of the columns beside it sees every cell row of its own particles exactly as the whole grid
//! does, and its neighbour sums come out bit for bit the same.
//!
//! Positions outside the grid's box are clamped into its edge cells. Clamping moves a point by at
//! most whole cells towards the box and never separates two points by more cells than before, so
//! two particles closer than one cell still land in adjacent cells: a query returns a superset of
//! the true neighbours, and the distance test in the caller keeps it exact.

use glam::Vec2;
use std::ops::Range;

#[cfg(test)]
mod test;

#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Grid {
    origin_m: Vec2,
    inv_cell_m: f32,
    /// Columns of this grid, from column `first_column` of the whole grid of `all_columns`.
    columns: usize,
    first_column: usize,
    all_columns: usize,
    rows: usize,
    /// `cell_start[c]..cell_start[c + 1]` are the sorted indices of cell `c`'s particles.
    cell_start: Vec<u32>,
    /// Scratch: each particle's cell, kept between sorts.
    cell_of: Vec<u32>,
}

/// Cells a grid may have: below `u32::MAX`, the sentinel of an item left out.
pub const MAX_CELLS: usize = u32::MAX as usize;

impl Grid {
    /// A grid covering the box `min_m..max_m` with cells `cell_m` wide (at least one cell).
    ///
    /// Cells are indexed in 32 bits, `u32::MAX` marking an item outside a window: a grid of
    /// [`MAX_CELLS`] or more is a caller's error (a setup refuses it first).
    pub fn new(min_m: Vec2, max_m: Vec2, cell_m: f32) -> Self {
        let extent = (max_m - min_m).max(Vec2::ZERO);
        let columns = ((extent.x / cell_m).ceil() as usize).max(1);
        let rows = ((extent.y / cell_m).ceil() as usize).max(1);
        assert!(
            columns.saturating_mul(rows) < MAX_CELLS,
            "a grid of {columns} x {rows} cells: more than 32-bit cell indices reach"
        );
        Self {
            origin_m: min_m,
            inv_cell_m: 1.0 / cell_m,
            columns,
            first_column: 0,
            all_columns: columns,
            rows,
            cell_start: vec![0; columns * rows + 1],
            cell_of: Vec::new(),
        }
    }

    pub fn cell_count(&self) -> usize {
        self.columns * self.rows
    }

    /// The columns `first..first + columns` of this (whole) grid, with the same cells.
    pub fn window(&self, first: usize, columns: usize) -> Self {
        let columns = columns.clamp(1, self.all_columns - first.min(self.all_columns - 1));
        Self {
            columns,
            first_column: first,
            cell_start: vec![0; columns * self.rows + 1],
            cell_of: Vec::new(),
            ..self.clone_shape()
        }
    }

    fn clone_shape(&self) -> Self {
        Self {
            origin_m: self.origin_m,
            inv_cell_m: self.inv_cell_m,
            columns: self.columns,
            first_column: self.first_column,
            all_columns: self.all_columns,
            rows: self.rows,
            cell_start: Vec::new(),
            cell_of: Vec::new(),
        }
    }

    /// Columns of the whole grid this one is a window of.
    pub fn all_columns(&self) -> usize {
        self.all_columns
    }

    pub fn rows(&self) -> usize {
        self.rows
    }

    /// The whole grid's column and row of the cell holding `p`, clamped into the whole grid.
    #[inline(always)]
    pub fn global_coords(&self, p: Vec2) -> (usize, usize) {
        let c = (p - self.origin_m) * self.inv_cell_m;
        // `as usize` saturates: negative and NaN give 0, +∞ gives usize::MAX.
        let x = (c.x.max(0.0) as usize).min(self.all_columns - 1);
        let y = (c.y.max(0.0) as usize).min(self.rows - 1);
        (x, y)
    }

    /// The whole grid's index of the cell holding `p`: the order of cells in every window.
    pub fn global_cell(&self, p: Vec2) -> u32 {
        let (x, y) = self.global_coords(p);
        (y * self.all_columns + x) as u32
    }

    /// Column and row of the cell holding `p` in this grid, clamped into it.
    #[inline(always)]
    fn coords(&self, p: Vec2) -> (usize, usize) {
        let (x, y) = self.global_coords(p);
        let x = x.saturating_sub(self.first_column).min(self.columns - 1);
        (x, y)
    }

    /// The index range of the particles in row `row`, whole-grid columns `columns` (inside this
    /// window), after a sort.
    pub fn band(&self, row: usize, columns: Range<usize>) -> Range<usize> {
        let at = |c: usize| self.cell_start[row * self.columns + c - self.first_column] as usize;
        at(columns.start)..at(columns.end)
    }

    /// Writes the items of `src` (one or more runs, read in order) that lie in this grid's
    /// columns into `dst`, ordered by cell and within a cell by `key`, and records where each cell
    /// starts. An item in another column of the whole grid is left out, so a window keeps only
    /// its own columns (a whole grid keeps everything: it clamps outside positions into its edge
    /// cells). `position` is called once per item, in order, and `placed(index, item)` once per
    /// kept item with its index in `dst`, in `dst`'s order, so a caller can gather other per-item
    /// facts, or fill other arrays in the new order.
    pub fn sort<T: Copy>(
        &mut self,
        src: &[&[T]],
        mut position: impl FnMut(&T) -> Vec2,
        key: impl Fn(&T) -> u32,
        mut placed: impl FnMut(usize, &T),
        dst: &mut Vec<T>,
    ) {
        const LEFT_OUT: u32 = u32::MAX;
        self.cell_of.clear();
        crate::buffer::make_room(&mut self.cell_of, src.iter().map(|run| run.len()).sum());
        self.cell_start.iter_mut().for_each(|s| *s = 0);
        for run in src {
            for item in *run {
                let (x, y) = self.global_coords(position(item));
                match x.checked_sub(self.first_column) {
                    Some(x) if x < self.columns => {
                        let cell = y * self.columns + x;
                        self.cell_of.push(cell as u32);
                        self.cell_start[cell + 1] += 1;
                    }
                    _ => self.cell_of.push(LEFT_OUT),
                }
            }
        }
        // `cell_start[c + 1]` becomes where cell `c` starts, and serves as its write cursor: once
        // its items are in, it is where the cell ends, which is where `c + 1` starts.
        let mut kept = 0;
        for count in &mut self.cell_start[1..] {
            (*count, kept) = (kept, kept + *count);
        }
        dst.clear();
        let kept = kept as usize;
        crate::buffer::make_room(dst, kept);
        let spare = dst.spare_capacity_mut();
        let mut cells = self.cell_of.as_slice();
        for run in src {
            let (these, rest) = cells.split_at(run.len());
            cells = rest;
            for (item, &cell) in run.iter().zip(these) {
                if cell == LEFT_OUT {
                    continue;
                }
                let slot = &mut self.cell_start[cell as usize + 1];
                spare[*slot as usize].write(*item);
                *slot += 1;
            }
        }
        // SAFETY: the cursors partition 0..kept, so every element up to kept was written (each
        // cell index fits its u32, as `new` asserts, so no item went to another cell's slot).
        unsafe { dst.set_len(kept) };
        // A cell holds a handful of items, mostly in order already (the last step's): an
        // insertion sort puts them in key order at about one comparison each, and `placed` sees
        // them while they are in cache.
        for c in 0..self.cell_count() {
            let range = self.cell_start[c] as usize..self.cell_start[c + 1] as usize;
            let cell = &mut dst[range.clone()];
            for i in 1..cell.len() {
                let mut j = i;
                while j > 0 && key(&cell[j - 1]) > key(&cell[j]) {
                    cell.swap(j - 1, j);
                    j -= 1;
                }
            }
            for (i, item) in range.zip(cell.iter()) {
                placed(i, item);
            }
        }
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

    /// The ranges [`Grid::for_each_candidate_range`] visits, in its order, as three (the rows
    /// past the grid's edge empty).
    #[inline(always)]
    pub fn candidate_ranges(&self, p: Vec2) -> [Range<usize>; 3] {
        let mut ranges = [0..0, 0..0, 0..0];
        let mut row = 0;
        self.for_each_candidate_range(p, |range| {
            ranges[row] = range;
            row += 1;
        });
        ranges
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
