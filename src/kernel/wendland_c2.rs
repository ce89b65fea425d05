use super::Kernel;
use std::f32::consts::PI;
use wide::f32x8;

/// Wendland's C2 kernel in 2D (Wendland 1995, "Piecewise polynomial, positive definite and
/// compactly supported radial functions of minimal degree", Adv. Comput. Math. 4; free of the
/// pairing instability at any neighbour number, Dehnen & Aly 2012, MNRAS 425, Table 1), as
/// DualSPHysics and TrixiParticles.jl write it: `W = 7/(4π h²) (1 − q/2)⁴ (2q + 1)`, `q = r/h`,
/// support `2h`. With the support `s = 2h` and `u = r/s`: `W = 7/(π s²) (1 − u)⁴ (1 + 4u)`,
/// `dW/dr = −140/(π s³) u (1 − u)³`, so `(dW/dr)/r = −140/(π s⁴) (1 − u)³`, finite at `r = 0`.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct WendlandC2 {
    support_m: f32,
    inverse_support_per_m: f32,
    norm: f32,
    gradient_norm: f32,
}

impl WendlandC2 {
    pub fn new(support_m: f32) -> Self {
        Self {
            support_m,
            inverse_support_per_m: 1.0 / support_m,
            norm: 7.0 / (PI * support_m * support_m),
            gradient_norm: -140.0 / (PI * support_m.powi(4)),
        }
    }
}

impl Kernel for WendlandC2 {
    fn support_m(&self) -> f32 {
        self.support_m
    }

    fn norm(&self) -> f32 {
        self.norm
    }

    #[inline(always)]
    fn shape_r2_lanes(&self, r2_m2: f32x8) -> f32x8 {
        let u = r2_m2.sqrt() * f32x8::splat(self.inverse_support_per_m);
        let a = (f32x8::ONE - u).fast_max(f32x8::ZERO);
        let a2 = a * a;
        a2 * a2 * (f32x8::ONE + f32x8::splat(4.0) * u)
    }

    #[inline(always)]
    fn grad_over_r_lanes(&self, r_m: f32x8) -> f32x8 {
        let a = (f32x8::ONE - r_m * f32x8::splat(self.inverse_support_per_m)).fast_max(f32x8::ZERO);
        f32x8::splat(self.gradient_norm) * a * a * a
    }

    fn value_r2(&self, r2_m2: f32) -> f32 {
        let u = r2_m2.sqrt() * self.inverse_support_per_m;
        let a = (1.0 - u).max(0.0);
        self.norm * a.powi(4) * (1.0 + 4.0 * u)
    }

    fn grad_over_r(&self, r_m: f32) -> f32 {
        let a = (1.0 - r_m * self.inverse_support_per_m).max(0.0);
        self.gradient_norm * a * a * a
    }
}
