//! What every neighbour sum shares: the candidates of a particle eight at a time, the geometry
//! of eight pairs, and the loop that writes a batch's particles.

use super::near::RowNotes;
use super::scratch::{StepScratch, StepScratchSlots};
use super::{Mine, ParticleFault, Phase, Snapshot, World, check_written};
use crate::grid::Grid;
use crate::kernel::Kernel;
use crate::lanes::{Column, LANES, for_each_chunk};
use crate::particle::Particle;
use glam::Vec2;
use wide::f32x8;

/// Calls `visit(first, x, y)` for each chunk of eight candidates of `p` in `grid`, whose
/// coordinates are the columns `xs`, `ys` (the lanes past a cell range moved out of reach), in
/// the grid's fixed order.
#[inline(always)]
fn chunks(
    grid: &Grid,
    columns: (&Column, &Column),
    p: Vec2,
    mut visit: impl FnMut(usize, f32x8, f32x8),
) {
    for range in grid.candidate_ranges(p) {
        chunks_of(range, columns, &mut visit);
    }
}

/// Calls `visit(first, x, y)` for each chunk of eight of the candidates `range`.
#[inline(always)]
fn chunks_of(
    range: std::ops::Range<usize>,
    (xs, ys): (&Column, &Column),
    visit: &mut impl FnMut(usize, f32x8, f32x8),
) {
    for_each_chunk(range, |first, valid| {
        let (x, y) = match valid {
            None => (xs.load(first), ys.load(first)),
            Some(valid) => (
                xs.load_coordinate(first, valid),
                ys.load_coordinate(first, valid),
            ),
        };
        visit(first, x, y)
    })
}

/// The fluid candidates of `p` in the snapshot: `visit(first, x, y)` per chunk of eight.
#[inline(always)]
pub(super) fn fluid(snapshot: &Snapshot, p: Vec2, visit: impl FnMut(usize, f32x8, f32x8)) {
    let c = &snapshot.columns;
    chunks(&snapshot.grid, (&c.x_m, &c.y_m), p, visit);
}

/// Every chunk of `p`'s candidates, as [`chunks`] visits them, noting of each row (its place
/// in the query) the first and the last chunk with a true neighbour within `support_sq`.
#[inline(always)]
fn chunks_noting(
    grid: &Grid,
    (xs, ys): (&Column, &Column),
    p: Vec2,
    support_sq: f32x8,
    mut note: impl FnMut(usize, std::ops::Range<usize>, Option<(usize, usize)>),
    mut visit: impl FnMut(usize, f32x8, f32x8),
) {
    let at = splat(p);
    for (row, range) in grid.candidate_ranges(p).into_iter().enumerate() {
        let (row_start, mut near) = (range.start, None);
        chunks_of(range.clone(), (xs, ys), &mut |first, x, y| {
            if near_lanes(at, x, y, support_sq).any() {
                let k = (first - row_start) / LANES;
                near = Some((near.map_or(k, |(first_near, _)| first_near), k));
            }
            visit(first, x, y)
        });
        note(row, range, near);
    }
}

/// [`fluid`], noting which chunks of each row hold neighbours within `kernel`'s support: for
/// the step's later passes ([`fluid_near`]), once [`walls_recording`] has added the walls'.
#[inline(always)]
pub(super) fn fluid_recording<K: Kernel>(
    snapshot: &Snapshot,
    kernel: &K,
    p: Vec2,
    visit: impl FnMut(usize, f32x8, f32x8),
) -> RowNotes {
    let c = &snapshot.columns;
    let mut notes = RowNotes::default();
    let support_sq = f32x8::splat(kernel.support_m() * kernel.support_m());
    let note = |row, range, near| notes.note(row, range, near);
    chunks_noting(&snapshot.grid, (&c.x_m, &c.y_m), p, support_sq, note, visit);
    notes
}

/// [`walls`], noting whether a wall particle lies within `kernel`'s support, then keeping
/// `notes` (of [`fluid_recording`]) as the snapshot's particle `index`'s for the step's later
/// passes ([`fluid_near`], [`walls_near`]).
#[inline(always)]
pub(super) fn walls_recording<K: Kernel>(
    (world, snapshot): (&World, &Snapshot),
    kernel: &K,
    (index, p): (usize, Vec2),
    mut notes: RowNotes,
    visit: impl FnMut(usize, f32x8, f32x8),
) {
    let b = &world.boundary;
    let support_sq = f32x8::splat(kernel.support_m() * kernel.support_m());
    let mut any = false;
    let note = |_, _, near: Option<_>| any |= near.is_some();
    chunks_noting(
        &b.grid,
        (&b.columns.x_m, &b.columns.y_m),
        p,
        support_sq,
        note,
        visit,
    );
    notes.note_walls(any);
    snapshot.near.set(index, notes);
}

/// [`fluid`] for the snapshot's particle `index` at `p`, visiting of each row only the chunks
/// that hold its neighbours where the step's density pass noted them, without a query of the
/// grid ([`super::near`]; the same bits: every term of a chunk left out is masked to ±0). Only
/// for sums whose terms are masked to the true neighbours: not the particle's own lane.
#[inline(always)]
pub(super) fn fluid_near(
    snapshot: &Snapshot,
    index: usize,
    p: Vec2,
    mut visit: impl FnMut(usize, f32x8, f32x8),
) {
    let c = &snapshot.columns;
    // Either way three ranges, so that the sum is inlined once.
    let rows = match snapshot.near.get(index).and_then(RowNotes::rows) {
        Some(rows) => rows,
        None => snapshot.grid.candidate_ranges(p),
    };
    for range in rows {
        chunks_of(range, (&c.x_m, &c.y_m), &mut visit);
    }
}

/// The wall candidates of `p`: `visit(first, x, y)` per chunk of eight.
#[inline(always)]
pub(super) fn walls(world: &World, p: Vec2, visit: impl FnMut(usize, f32x8, f32x8)) {
    let b = &world.boundary;
    chunks(&b.grid, (&b.columns.x_m, &b.columns.y_m), p, visit);
}

/// [`walls`] for the snapshot's particle `index` at `p`: none where the step's density pass
/// noted that no wall particle is in reach (the same bits, as [`fluid_near`]'s).
#[inline(always)]
pub(super) fn walls_near(
    (world, snapshot): (&World, &Snapshot),
    index: usize,
    p: Vec2,
    visit: impl FnMut(usize, f32x8, f32x8),
) {
    if snapshot.near.get(index).is_none_or(|n| n.walls_in_reach()) {
        walls(world, p, visit);
    }
}

/// Which velocity components a wall particle at `(x, y)` mirrors: x beyond the side walls,
/// y beyond the floor or the lid (both beyond a corner).
#[inline(always)]
pub(super) fn mirrored(world: &World, x: f32x8, y: f32x8) -> (f32x8, f32x8) {
    let tank = world.boundary.tank_m;
    (
        x.simd_lt(f32x8::ZERO) | x.simd_gt(f32x8::splat(tank.x)),
        y.simd_lt(f32x8::ZERO) | y.simd_gt(f32x8::splat(tank.y)),
    )
}

/// The geometry of eight pairs `(i, j)`: the offsets `r_i − r_j`, the distance, the true
/// neighbours (inside the support, not the particle itself), and the kernel's `(dW/dr)/r`, zero
/// where not `near`.
pub(super) struct Pairs {
    pub dx: f32x8,
    pub dy: f32x8,
    pub near: f32x8,
    pub r2: f32x8,
    pub r: f32x8,
    pub grad_over_r: f32x8,
}

impl Pairs {
    #[inline(always)]
    pub fn new<K: Kernel>(kernel: &K, (px, py): (f32x8, f32x8), x: f32x8, y: f32x8) -> Self {
        let support = kernel.support_m();
        let support_sq = f32x8::splat(support * support);
        let (dx, dy) = (px - x, py - y);
        let r2 = dx * dx + dy * dy;
        let near = within(r2, support_sq);
        let r = r2.sqrt();
        let grad_over_r = near.select(kernel.grad_over_r_lanes(r), f32x8::ZERO);
        Self {
            dx,
            dy,
            near,
            r2,
            r,
            grad_over_r,
        }
    }

    /// `value` where a true neighbour, 0 elsewhere.
    #[inline(always)]
    pub fn masked(&self, value: f32x8) -> f32x8 {
        self.near.select(value, f32x8::ZERO)
    }
}

/// The lanes of true neighbours: inside the support, not the particle itself.
#[inline(always)]
fn within(r2: f32x8, support_sq: f32x8) -> f32x8 {
    r2.simd_lt(support_sq) & r2.simd_gt(f32x8::ZERO)
}

/// [`Pairs::near`] of eight candidates at `(x, y)` of the particle at `(px, py)`, by the same
/// arithmetic.
#[inline(always)]
fn near_lanes((px, py): (f32x8, f32x8), x: f32x8, y: f32x8, support_sq: f32x8) -> f32x8 {
    let (dx, dy) = (px - x, py - y);
    within(dx * dx + dy * dy, support_sq)
}

/// `p` in eight lanes each way.
#[inline(always)]
pub(super) fn splat(p: Vec2) -> (f32x8, f32x8) {
    (f32x8::splat(p.x), f32x8::splat(p.y))
}

/// Writes `compute(me, index, scratch)` into each particle's slot of `out`, the particles
/// `first..first + out.len()` of the snapshot (`index` its place there), then fails with the
/// first whose values are not finite ([`check_written`]). `scratch` is the particle's step scratch as the step's earlier
/// passes left it ([`StepScratchSlots`]); what `compute` leaves in it is kept for the later ones.
#[inline(always)]
pub(super) fn each(
    out: &mut [Particle],
    (mine, first): Mine,
    slots: &StepScratchSlots,
    phase: Phase,
    mut compute: impl FnMut(&Particle, usize, &mut StepScratch) -> Particle,
) -> Result<(), ParticleFault> {
    for (k, (slot, me)) in out.iter_mut().zip(mine).enumerate() {
        let kept = slots.get(first + k);
        let mut scratch = kept;
        *slot = compute(me, first + k, &mut scratch);
        if !scratch.same_bits(kept) {
            slots.set(first + k, scratch);
        }
    }
    check_written(out, phase)
}
