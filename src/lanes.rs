//! Neighbour sums eight candidates at a time.
//!
//! A 3×3 query finds about three candidates for every true neighbour, in an order the branch
//! predictor cannot learn once the fluid moves: a scalar loop that branches on `r < H` loses most
//! of its time to mispredictions. Here every candidate of a cell row runs through the same
//! straight-line arithmetic in [`f32x8`] lanes, and a mask keeps the true neighbours.
//!
//! Determinism: a candidate's lane is its offset from the start of its cell row, a fact of the
//! snapshot, and the lanes are added up in one fixed tree (`sum_lanes`). So a particle's sums
//! still depend only on the snapshot, never on the batch it is computed in. Only correctly
//! rounded operations (add, mul, div, sqrt, compare, and max of finite values) are used, never a
//! fused multiply-add, so the bits are the same whether the eight lanes run as one AVX register or
//! two SSE2 ones (checked: the state files of both builds are identical).

use std::ops::Range;
use wide::f32x8;

pub const LANES: usize = 8;

/// Where unused lanes put their candidate: so far away that no kernel reaches it, yet finite, so
/// no lane computes `∞ − ∞`.
const FAR_M: f32 = 1.0e15;

/// One field of every particle, in the snapshot's order, followed by [`LANES`] padding entries, so
/// that the eight values from any particle's index load as one vector.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Column(Vec<f32>);

impl Column {
    /// A column of `values`; the padding lies out of reach when the values are coordinates.
    pub fn new(values: impl IntoIterator<Item = f32>) -> Self {
        let mut column = Self::default();
        column.fill(values);
        column
    }

    /// Replaces the values, keeping the allocation.
    pub fn fill(&mut self, values: impl IntoIterator<Item = f32>) {
        let values = values.into_iter();
        self.0.clear();
        crate::buffer::make_room(&mut self.0, values.size_hint().0 + LANES);
        self.0.extend(values);
        self.0.extend([FAR_M; LANES]);
    }

    /// Makes room for `n` values (their contents are to be [`Column::set`]), then the padding.
    pub fn resize(&mut self, n: usize) {
        crate::buffer::make_room(&mut self.0, n + LANES);
        self.0.resize(n + LANES, FAR_M);
        self.0[n..].fill(FAR_M);
    }

    #[inline(always)]
    pub fn set(&mut self, index: usize, value: f32) {
        self.0[index] = value;
    }

    #[inline(always)]
    pub fn get(&self, index: usize) -> f32 {
        self.0[index]
    }

    /// How many values it holds (without the padding).
    pub fn len(&self) -> usize {
        self.0.len().saturating_sub(LANES)
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The eight values from `first`, which must be an index of the column's values.
    #[inline(always)]
    pub(crate) fn load(&self, first: usize) -> f32x8 {
        let lanes: [f32; LANES] = self.0[first..first + LANES].try_into().unwrap();
        f32x8::new(lanes)
    }

    /// The eight coordinates from `first`, with the lanes not `valid` moved out of reach.
    #[inline(always)]
    pub(crate) fn load_coordinate(&self, first: usize, valid: f32x8) -> f32x8 {
        valid.select(self.load(first), f32x8::splat(FAR_M))
    }
}

/// Calls `visit(first, valid)` for the chunks `first..first + 8` that cover `range`: `valid`
/// is `None` for a chunk inside it, and for the last chunk, where some lanes lie past its end
/// (they hold the next cells' particles, or padding), the mask of those that do not. A full
/// chunk needs no mask: its loads are used as they are.
#[inline(always)]
pub(crate) fn for_each_chunk(range: Range<usize>, mut visit: impl FnMut(usize, Option<f32x8>)) {
    const LANE: f32x8 = f32x8::new([0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0]);
    let mut first = range.start;
    // One call of `visit`, so that a caller's sum is inlined once.
    while first < range.end {
        let valid = (first + LANES > range.end)
            .then(|| LANE.simd_lt(f32x8::splat((range.end - first) as f32)));
        visit(first, valid);
        first += LANES;
    }
}

/// The lanes' sum, always in the same order: ((0+1)+(2+3)) + ((4+5)+(6+7)).
#[inline(always)]
pub(crate) fn sum_lanes(v: f32x8) -> f32 {
    let a = v.to_array();
    ((a[0] + a[1]) + (a[2] + a[3])) + ((a[4] + a[5]) + (a[6] + a[7]))
}

#[cfg(test)]
mod test {
    use super::*;

    #[test]
    fn chunks_cover_a_range_once_and_mask_what_lies_past_it() {
        for (start, end) in [(0, 0), (3, 3), (0, 1), (5, 13), (2, 10), (7, 31)] {
            let mut seen = Vec::new();
            for_each_chunk(start..end, |first, valid| {
                let valid = valid.unwrap_or(f32x8::splat(f32::from_bits(u32::MAX)));
                for (k, &v) in valid.to_array().iter().enumerate() {
                    // A mask lane is all ones (a NaN pattern) or all zeros.
                    if v.to_bits() == u32::MAX {
                        seen.push(first + k);
                    } else {
                        assert_eq!(v.to_bits(), 0);
                    }
                }
            });
            assert_eq!(seen, (start..end).collect::<Vec<_>>());
        }
    }

    #[test]
    fn a_column_loads_eight_values_and_moves_masked_coordinates_out_of_reach() {
        let column = Column::new((0..10).map(|i| i as f32));
        assert_eq!(
            column.load(2).to_array(),
            [2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0]
        );
        // The last value's load reaches into the padding without running off the end.
        assert_eq!(column.load(9).to_array()[0], 9.0);
        assert_eq!(column.load(9).to_array()[1], FAR_M);
        let mut masked = None;
        for_each_chunk(8..10, |first, valid| {
            masked = Some(column.load_coordinate(first, valid.unwrap()).to_array())
        });
        assert_eq!(
            masked.unwrap(),
            [8.0, 9.0, FAR_M, FAR_M, FAR_M, FAR_M, FAR_M, FAR_M]
        );
    }

    #[test]
    fn lanes_add_up_in_one_fixed_order() {
        // Values whose sum depends on the order of addition in f32.
        let v = [1.0e8, 1.0, -1.0e8, 1.0, 3.0, 0.5, 0.25, 1.0e-3];
        let expected = ((v[0] + v[1]) + (v[2] + v[3])) + ((v[4] + v[5]) + (v[6] + v[7]));
        assert_eq!(sum_lanes(f32x8::new(v)).to_bits(), expected.to_bits());
    }
}
