//! What a step's passes compute of a particle for the step's later passes to read, and where
//! it is kept: beside the snapshot's particles, one slot each, in the snapshot's order.

use glam::Vec2;
use std::sync::Arc;
use std::sync::atomic::{AtomicU32, Ordering};

/// What a pass computes of a particle once a step for the step's later passes to read: DFSPH's
/// [`SolveConstants`], or under WCSPH with Antuono's diffusion the renormalised density
/// gradient. Not saved, as the next step recomputes it before any pass reads it. A run has one
/// program, so the two share these 16 bytes, held beside the particles ([`StepScratchSlots`])
/// and only by a run whose program computes them: a field of every particle would grow each
/// particle, snapshot and message of every other run by values it never uses.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StepScratch([f32; 4]);

impl StepScratch {
    /// Whether `other` holds the same bits (a test without a branch per value).
    #[inline(always)]
    pub fn same_bits(self, other: StepScratch) -> bool {
        self.0.map(f32::to_bits) == other.0.map(f32::to_bits)
    }

    #[inline(always)]
    pub fn solve(c: SolveConstants) -> Self {
        let g = c.walls_gradient_per_m;
        Self([c.factor_per_m2, c.source, g.x, g.y])
    }

    /// DFSPH's constants, as [`StepScratch::solve`] stored them.
    #[inline(always)]
    pub fn solve_constants(self) -> SolveConstants {
        let [factor_per_m2, source, gx, gy] = self.0;
        SolveConstants {
            factor_per_m2,
            source,
            walls_gradient_per_m: Vec2::new(gx, gy),
        }
    }

    #[inline(always)]
    pub fn density_gradient(gradient_kg_m4: Vec2) -> Self {
        Self([0.0, 0.0, gradient_kg_m4.x, gradient_kg_m4.y])
    }

    /// The density gradient, in kg/m⁴, as [`StepScratch::density_gradient`] stored it.
    #[inline(always)]
    pub fn density_gradient_kg_m4(self) -> Vec2 {
        Vec2::new(self.0[2], self.0[3])
    }
}

/// What a pressure solve's iterations read of a particle and do not change, computed once a step
/// (see [`crate::solver::dfsph`]).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SolveConstants {
    /// The denominator `S_i` of the factor α_i, in 1/m², from the step's positions.
    pub factor_per_m2: f32,
    /// The part of the solve's residual its pressure does not move: `max(Dρ_i/Dt, 0)/ρ0` (1/s)
    /// for the divergence solve, negative where the particle is left out of it; `ρ_i/ρ0 + dt
    /// (Dρ_i/Dt)/ρ0` for the density solve.
    pub source: f32,
    /// `Σ_b ∇W_ib` over the wall neighbours, in 1/m (times `V` it is the walls' part of the
    /// gradient sum), from the step's positions.
    pub walls_gradient_per_m: Vec2,
}

/// One [`StepScratch`] per particle of a snapshot, in its order; none where the run's program
/// computes none ([`StepScratchSlots::new`]). A pass writes the slots of the particles it
/// writes, and only those, so each slot has one writer a pass whichever worker holds the
/// snapshot; a later pass reads it after the engine's hand-off between passes (a channel, a
/// join) has ordered the write before it. Relaxed atomics are then plain loads and stores, and
/// every backend reads the same bits. Shared, not copied, when a snapshot is cloned (the
/// `copy` mode's copies write into the one set of slots the next pass reads).
#[derive(Clone, Debug, Default)]
pub struct StepScratchSlots {
    enabled: bool,
    slots: Arc<[[AtomicU32; 4]]>,
}

impl StepScratchSlots {
    /// Slots for a run whose program computes step scratch (`enabled`), or none.
    pub fn new(enabled: bool) -> Self {
        Self {
            enabled,
            slots: Arc::new([]),
        }
    }

    /// Bytes per particle of a run that keeps them.
    pub const BYTES_PER_PARTICLE: usize = std::mem::size_of::<StepScratch>();

    /// One slot per particle of `n`, their values undefined until the step's passes write them
    /// (a step's start: the particles have been reordered, so no slot's value is kept).
    pub fn resize(&mut self, n: usize) {
        if self.enabled && self.slots.len() != n {
            self.slots = (0..n).map(|_| Default::default()).collect();
        }
    }

    /// Particle `i`'s scratch (zero in a run that keeps none).
    #[inline(always)]
    pub fn get(&self, i: usize) -> StepScratch {
        match self.slots.get(i) {
            Some(slot) => StepScratch(
                slot.each_ref()
                    .map(|v| f32::from_bits(v.load(Ordering::Relaxed))),
            ),
            None => StepScratch::default(),
        }
    }

    /// Writes particle `i`'s scratch (nothing in a run that keeps none).
    #[inline(always)]
    pub fn set(&self, i: usize, scratch: StepScratch) {
        if let Some(slot) = self.slots.get(i) {
            for (v, x) in slot.iter().zip(scratch.0) {
                v.store(x.to_bits(), Ordering::Relaxed);
            }
        }
    }
}

#[cfg(test)]
mod test {
    use super::*;

    #[test]
    fn slots_hold_what_was_written_and_a_run_without_them_reads_zero() {
        let value = StepScratch::density_gradient(Vec2::new(-2.5, 7.0));
        let mut none = StepScratchSlots::new(false);
        none.resize(10);
        none.set(3, value);
        assert_eq!(
            none.get(3),
            StepScratch::default(),
            "no slots, nothing kept"
        );
        let mut slots = StepScratchSlots::new(true);
        slots.resize(10);
        slots.set(3, value);
        assert_eq!(slots.get(3), value);
        assert_eq!(slots.get(4), StepScratch::default());
        // A copy of the snapshot writes into the slots the next pass reads.
        let copy = slots.clone();
        copy.set(4, value);
        assert_eq!(slots.get(4), value);
        // Bits, not values: a negative zero and a NaN's payload come back as written.
        let odd = StepScratch([-0.0, f32::from_bits(0x7fc0_0001), 1e-45, f32::MAX]);
        slots.set(9, odd);
        assert_eq!(slots.get(9).0.map(f32::to_bits), odd.0.map(f32::to_bits));
    }
}
