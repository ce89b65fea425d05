//! An order-free sum of `f64` terms: what every reduction across batches, domains and ranks
//! adds with, so that any split merges to the same bits.

use serde::{Deserialize, Serialize};

/// A sum of `f64` terms whose result does not depend on their order: each term is rounded once
/// to a multiple of 2⁻⁸⁰ and the integers add exactly, in 192 bits, so no partial sum can
/// overflow (it would take 2⁶⁴ terms). Partial sums over any split of the particles (the
/// domains' slabs) then combine to the bits of one pass over all of them, which a
/// floating-point sum cannot promise. A term past the range (|term| ≥ 2⁴⁷ ≈ 1.4·10¹⁴, or not
/// finite) marks the sum out of range, whichever sum it went into: the mark survives every
/// merge, so a diverging run reads ±∞ (NaN for a NaN term) the same way on every engine, where a
/// saturated integer would have depended on the order of the terms. The resolution (8·10⁻²⁵ per
/// term) covers every energy, momentum and density error a run reports.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct ExactSum {
    /// The low 128 bits of the sum in units of 2⁻⁸⁰, two's complement with `high`.
    low: u128,
    high: i64,
    /// Terms past the range: bit 0 a positive one, bit 1 a negative one, bit 2 a NaN.
    out_of_range: u8,
}

impl ExactSum {
    const SCALE: f64 = (1u128 << 80) as f64;
    const TWO_64: f64 = 18446744073709551616.0;
    const INV_2_64: f64 = 1.0 / 18446744073709551616.0;
    const TWO_127: f64 = 170141183460469231731687303715884105728.0;

    pub fn add(&mut self, term: f64) {
        // `(term * SCALE) as i128` (rounding toward zero), in two 64-bit halves of the
        // magnitude, which convert in hardware where `as i128` is a slow library call. Both are
        // exact: `high` is the scaled magnitude's bits above 2⁶⁴, `low` the rest.
        let magnitude = (term * Self::SCALE).abs();
        if term.is_nan() {
            self.out_of_range |= 4;
            return;
        }
        if magnitude >= Self::TWO_127 {
            self.out_of_range |= if term < 0.0 { 2 } else { 1 };
            return;
        }
        let high = (magnitude * Self::INV_2_64).floor();
        let low = magnitude - high * Self::TWO_64;
        let fixed = ((high as u64 as i128) << 64) + low as u64 as i128;
        self.add_fixed(if term < 0.0 { -fixed } else { fixed });
    }

    /// [`ExactSum::add`] of an `f32` term, the same bits: its value in units of 2⁻⁸⁰ is its
    /// significand shifted by its exponent, rounded toward zero as `add` rounds, with no
    /// conversion through `f64` (the residuals every iteration of a pressure solve tallies).
    #[inline]
    pub fn add_f32(&mut self, term: f32) {
        let bits = term.to_bits();
        let biased = (bits >> 23) & 0xff;
        // |term| ≥ 2⁴⁷ (biased exponent 127 + 47), or not finite: past the range.
        if biased >= 174 {
            return self.add(term as f64);
        }
        let fraction = (bits & 0x7f_ffff) as i128;
        // A subnormal's significand has no implicit bit and the exponent of the smallest normal.
        let (significand, biased) = match biased {
            0 => (fraction, 1),
            _ => (fraction | 0x80_0000, biased),
        };
        // term = significand · 2^(biased − 150), so in units of 2⁻⁸⁰ it is
        // significand · 2^(biased − 70).
        let fixed = match biased {
            70.. => significand << (biased - 70),
            _ => significand >> (70 - biased),
        };
        self.add_fixed(if bits >> 31 == 1 { -fixed } else { fixed });
    }

    /// Adds `x` units of 2⁻⁸⁰, sign-extended to 192 bits.
    fn add_fixed(&mut self, x: i128) {
        let (low, carry) = self.low.overflowing_add(x as u128);
        self.low = low;
        self.high = self.high + (x >> 127) as i64 + carry as i64;
    }

    pub fn merge(&mut self, other: ExactSum) {
        let (low, carry) = self.low.overflowing_add(other.low);
        self.low = low;
        self.high = self.high + other.high + carry as i64;
        self.out_of_range |= other.out_of_range;
    }

    pub fn value(self) -> f64 {
        match self.out_of_range {
            0 => {}
            1 => return f64::INFINITY,
            2 => return f64::NEG_INFINITY,
            _ => return f64::NAN,
        }
        // In i128 when the high word is the low word's sign extended (the sums a run makes),
        // exactly as before; beyond, high · 2¹²⁸ + low, in units of 2⁻⁸⁰.
        let within = self.low as i128;
        if self.high == (within >> 127) as i64 {
            within as f64 / Self::SCALE
        } else {
            (self.high as f64 * Self::TWO_64 * Self::TWO_64 + self.low as f64) / Self::SCALE
        }
    }
}

#[cfg(test)]
mod test {
    use super::*;

    #[test]
    fn an_exact_sum_does_not_depend_on_the_order_of_its_terms() {
        let terms: Vec<f64> = (1..2000)
            .map(|i| (i as f64).sin() * 10f64.powi(i % 9 - 4))
            .collect();
        let sum = |it: &mut dyn Iterator<Item = &f64>| {
            let mut s = ExactSum::default();
            it.for_each(|&t| s.add(t));
            s
        };
        let forward = sum(&mut terms.iter());
        let mut halves = sum(&mut terms[1000..].iter());
        halves.merge(sum(&mut terms[..1000].iter()));
        assert_eq!(forward, sum(&mut terms.iter().rev()));
        // Each term is its value in units of 2⁻⁸⁰, rounded toward zero, as `as i128` rounds.
        for term in terms
            .iter()
            .chain(&[1.5, -1.5, 3.0e-20, -3.0e-20, 1.0e10, -7.25e13])
        {
            let mut one = ExactSum::default();
            one.add(*term);
            let fixed = (term * ExactSum::SCALE) as i128;
            assert_eq!(
                (one.low, one.high),
                (fixed as u128, (fixed >> 127) as i64),
                "{term}"
            );
            assert_eq!(one.value(), fixed as f64 / ExactSum::SCALE, "{term}");
        }
        assert_eq!(forward, halves);
        // Past the range a term marks the sum, in any order and split.
        for huge in [2.0e14, 1.0e30, f64::INFINITY] {
            let (mut up, mut down) = (ExactSum::default(), ExactSum::default());
            up.add(huge);
            down.add(-huge);
            assert_eq!(
                (up.value(), down.value()),
                (f64::INFINITY, f64::NEG_INFINITY)
            );
            up.add(-1.0);
            assert_eq!(up.value(), f64::INFINITY, "{huge}, and a finite term");
            up.merge(down);
            assert!(up.value().is_nan(), "{huge}: both signs");
        }
        // And it is the sum: within rounding of the floating-point one.
        let float: f64 = terms.iter().sum();
        assert!((forward.value() - float).abs() <= 1e-12 * float.abs().max(1.0));
    }

    #[test]
    fn an_f32_term_adds_the_bits_of_its_f64() {
        let mut terms: Vec<f32> = vec![
            0.0,
            -0.0,
            1.0,
            -1.0,
            f32::MIN_POSITIVE,
            1.0e-45,
            -1.0e-45,
            2.0f32.powi(-80),
            2.0f32.powi(-81) * 3.0,
            1.4e14,
            -1.4e14,
            2.0f32.powi(47),
            -2.0f32.powi(47),
            f32::MAX,
            f32::INFINITY,
            f32::NEG_INFINITY,
            f32::NAN,
        ];
        // Every binade the range holds, with odd significands, both signs.
        for e in -150..60 {
            for m in [1.0f32, 1.5, 1.999_999_9, 1.234_567] {
                let t = m * 2.0f32.powi(e);
                terms.extend([t, -t]);
            }
        }
        for term in terms {
            let (mut wide, mut narrow) = (ExactSum::default(), ExactSum::default());
            wide.add(0.75);
            narrow.add(0.75);
            wide.add(term as f64);
            narrow.add_f32(term);
            assert_eq!(narrow, wide, "{term:e}");
        }
    }

    #[test]
    fn sums_near_the_range_merge_to_the_same_value_in_any_order() {
        // A saturating i128 took `(big + big) + (−big)` to its maximum and `big + (big − big)`
        // to `big`: the order decided. Here every order is exact.
        let big = 1.2e14;
        let sum = |terms: &[f64]| {
            let mut s = ExactSum::default();
            terms.iter().for_each(|&t| s.add(t));
            s
        };
        let mut one = sum(&[big, big]);
        one.merge(sum(&[-big]));
        let mut other = sum(&[big]);
        other.merge(sum(&[big, -big]));
        assert_eq!(one, other);
        assert_eq!(one.value(), sum(&[big]).value());
        // Negative sums past 2¹²⁷ units and back, exactly.
        let many = sum(&[-big, -big, -big, big, big]);
        assert_eq!(many.value(), -sum(&[big]).value());
        // A NaN term marks every sum it is merged into.
        let mut poisoned = sum(&[1.0]);
        poisoned.merge(sum(&[f64::NAN]));
        assert!(poisoned.value().is_nan());
    }
}
