use glam::Vec2;
use std::f32::consts::PI;
use wide::f32x8;

/// The spiky kernel, Müller et al. 2003 eq. (21), normalised in 2D:
/// `W(r) = 10 / (π h⁵) · (h − r)³` for `r < h`.
///
/// Its gradient does not vanish as `r → 0`, so close particles keep repelling; that is why the
/// paper uses it for the pressure force.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Spiky {
    support_m: f32,
    norm: f32,
}

impl Spiky {
    pub fn new(support_m: f32) -> Self {
        Self {
            support_m,
            norm: 10.0 / (PI * support_m.powi(5)),
        }
    }

    /// `W` in 1/m² at distance `r` in m.
    pub fn value(&self, r_m: f32) -> f32 {
        if r_m < self.support_m {
            let d = self.support_m - r_m;
            self.norm * d * d * d
        } else {
            0.0
        }
    }

    /// `dW/dr = −30 / (π h⁵) · (h − r)²`, in 1/m³: the gradient is this times `r̂`.
    #[inline(always)]
    pub fn gradient_magnitude(&self, r_m: f32) -> f32 {
        if r_m < self.support_m {
            let d = self.support_m - r_m;
            -3.0 * self.norm * d * d
        } else {
            0.0
        }
    }

    /// [`Spiky::gradient_magnitude`] for eight distances at once, without a branch.
    #[inline(always)]
    pub fn gradient_magnitude_lanes(&self, r_m: f32x8) -> f32x8 {
        let d = (f32x8::splat(self.support_m) - r_m).fast_max(f32x8::ZERO);
        f32x8::splat(-3.0 * self.norm) * d * d
    }

    /// `∇W` for the vector `r` from the neighbour to the particle; zero at `r = 0`, where the
    /// direction is undefined.
    pub fn gradient(&self, r_m: Vec2) -> Vec2 {
        let r = r_m.length();
        if r > 0.0 {
            self.gradient_magnitude(r) / r * r_m
        } else {
            Vec2::ZERO
        }
    }
}
