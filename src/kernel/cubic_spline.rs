use super::Kernel;
use std::f32::consts::PI;
use wide::f32x8;

/// The cubic spline of Monaghan 1992, "Smoothed particle hydrodynamics", Annu. Rev. Astron.
/// Astrophys. 30, eq. (2.6) (Monaghan & Lattanzio 1985), in 2D: with `q = r/h`, support `2h`,
/// `σ = 10/(7π h²)`, `W = σ (1 − 3q²/2 + 3q³/4)` for `q < 1`, `σ (2 − q)³/4` for `1 ≤ q < 2`.
/// `dW/dq = σ (−3q + 9q²/4)`, then `−3σ (2 − q)²/4`, so `(dW/dr)/r = σ (−3 + 9q/4)/h²` (finite at
/// `r = 0`), then `−3σ (2 − q)²/(4 h² q)`.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct CubicSpline {
    support_m: f32,
    inverse_h_per_m: f32,
    norm: f32,
}

impl CubicSpline {
    pub fn new(support_m: f32) -> Self {
        let h = 0.5 * support_m;
        Self {
            support_m,
            inverse_h_per_m: 1.0 / h,
            norm: 10.0 / (7.0 * PI * h * h),
        }
    }

    /// `(dW/dr)/r / σ · h²` for eight `q`s: the inner and outer pieces, selected.
    #[inline(always)]
    fn grad_shape_lanes(&self, q: f32x8) -> f32x8 {
        let inner = f32x8::splat(-3.0) + f32x8::splat(2.25) * q;
        let b = (f32x8::splat(2.0) - q).fast_max(f32x8::ZERO);
        let outer = f32x8::splat(-0.75) * b * b / q;
        q.simd_lt(f32x8::ONE).select(inner, outer)
    }
}

impl Kernel for CubicSpline {
    fn support_m(&self) -> f32 {
        self.support_m
    }

    fn norm(&self) -> f32 {
        self.norm
    }

    #[inline(always)]
    fn shape_r2_lanes(&self, r2_m2: f32x8) -> f32x8 {
        let q = r2_m2.sqrt() * f32x8::splat(self.inverse_h_per_m);
        let inner = f32x8::ONE - f32x8::splat(1.5) * q * q + f32x8::splat(0.75) * q * q * q;
        let b = (f32x8::splat(2.0) - q).fast_max(f32x8::ZERO);
        let outer = f32x8::splat(0.25) * b * b * b;
        q.simd_lt(f32x8::ONE).select(inner, outer)
    }

    #[inline(always)]
    fn grad_over_r_lanes(&self, r_m: f32x8) -> f32x8 {
        let q = r_m * f32x8::splat(self.inverse_h_per_m);
        let scale = self.norm * self.inverse_h_per_m * self.inverse_h_per_m;
        f32x8::splat(scale) * self.grad_shape_lanes(q)
    }

    fn value_r2(&self, r2_m2: f32) -> f32 {
        let q = r2_m2.sqrt() * self.inverse_h_per_m;
        let shape = if q < 1.0 {
            1.0 - 1.5 * q * q + 0.75 * q * q * q
        } else {
            0.25 * (2.0 - q).max(0.0).powi(3)
        };
        self.norm * shape
    }

    fn grad_over_r(&self, r_m: f32) -> f32 {
        let q = r_m * self.inverse_h_per_m;
        let shape = if q < 1.0 {
            -3.0 + 2.25 * q
        } else {
            -0.75 * (2.0 - q).max(0.0).powi(2) / q
        };
        self.norm * self.inverse_h_per_m * self.inverse_h_per_m * shape
    }
}
