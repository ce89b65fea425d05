//! What every neighbour sum shares: the candidates of a particle eight at a time, the geometry
//! of eight pairs, and the loop that writes a batch's particles.

use super::scratch::{StepScratch, StepScratchSlots};
use super::{Mine, ParticleFault, Phase, Snapshot, World, check_finite};
use crate::grid::Grid;
use crate::kernel::Kernel;
use crate::lanes::{Column, for_each_chunk};
use crate::particle::Particle;
use glam::Vec2;
use wide::f32x8;

/// Calls `visit(first, x, y)` for each chunk of eight candidates of `p` in `grid`, whose
/// coordinates are the columns `xs`, `ys` (the lanes past a cell range moved out of reach), in
/// the grid's fixed order.
#[inline(always)]
fn chunks(
    grid: &Grid,
    xs: &Column,
    ys: &Column,
    p: Vec2,
    mut visit: impl FnMut(usize, f32x8, f32x8),
) {
    grid.for_each_candidate_range(p, |range| {
        for_each_chunk(range, |first, valid| {
            visit(
                first,
                xs.load_coordinate(first, valid),
                ys.load_coordinate(first, valid),
            )
        })
    });
}

/// The fluid candidates of `p` in the snapshot: `visit(first, x, y)` per chunk of eight.
#[inline(always)]
pub(super) fn fluid(snapshot: &Snapshot, p: Vec2, visit: impl FnMut(usize, f32x8, f32x8)) {
    let c = &snapshot.columns;
    chunks(&snapshot.grid, &c.x_m, &c.y_m, p, visit);
}

/// The wall candidates of `p`: `visit(first, x, y)` per chunk of eight.
#[inline(always)]
pub(super) fn walls(world: &World, p: Vec2, visit: impl FnMut(usize, f32x8, f32x8)) {
    let b = &world.boundary;
    chunks(&b.grid, &b.columns.x_m, &b.columns.y_m, p, visit);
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
        let near = r2.simd_lt(support_sq) & r2.simd_gt(f32x8::ZERO);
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

/// `p` in eight lanes each way.
#[inline(always)]
pub(super) fn splat(p: Vec2) -> (f32x8, f32x8) {
    (f32x8::splat(p.x), f32x8::splat(p.y))
}

/// Writes `compute(me, scratch)` into each particle's slot of `out`, the particles
/// `first..first + out.len()` of the snapshot, failing at the first whose values are not
/// finite. `scratch` is the particle's step scratch as the step's earlier passes left it
/// ([`StepScratchSlots`]); what `compute` leaves in it is kept for the later ones.
#[inline(always)]
pub(super) fn each(
    out: &mut [Particle],
    (mine, first): Mine,
    slots: &StepScratchSlots,
    phase: Phase,
    mut compute: impl FnMut(&Particle, &mut StepScratch) -> Particle,
) -> Result<(), ParticleFault> {
    for (k, (slot, me)) in out.iter_mut().zip(mine).enumerate() {
        let kept = slots.get(first + k);
        let mut scratch = kept;
        let written = compute(me, &mut scratch);
        check_finite(&written, phase)?;
        *slot = written;
        if scratch != kept {
            slots.set(first + k, scratch);
        }
    }
    Ok(())
}
