use std::f32::consts::PI;
use wide::f32x8;

/// The viscosity kernel of Müller et al. 2003 (eq. (22) in 3D), rebuilt for 2D.
///
/// The paper designs it so that its Laplacian is positive and linear, `∇²W = C (h − r)`, with
/// `W(h) = 0` and `W'(h) = 0`. Solving `W'' + W'/r = C (h − r)` in 2D under those conditions gives
///
/// `W(r) = C [h r²/4 − r³/9 − 5h³/36 − (h³/6) ln(r/h)]`, and `∫ W dA = 1` fixes `C = 40 / (π h⁵)`.
///
/// Like the 3D original, `W` has an integrable singularity at `r = 0`; only the Laplacian is used
/// by the viscosity force.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Viscosity {
    support_m: f32,
    norm: f32,
}

impl Viscosity {
    pub fn new(support_m: f32) -> Self {
        Self {
            support_m,
            norm: 40.0 / (PI * support_m.powi(5)),
        }
    }

    /// `W` in 1/m² at distance `r > 0` in m.
    pub fn value(&self, r_m: f32) -> f32 {
        let h = self.support_m;
        if r_m >= h {
            return 0.0;
        }
        let h3 = h * h * h;
        self.norm
            * (h * r_m * r_m / 4.0
                - r_m.powi(3) / 9.0
                - 5.0 * h3 / 36.0
                - h3 / 6.0 * (r_m / h).ln())
    }

    /// `∇²W = 40 / (π h⁵) · (h − r)`, in 1/m⁴.
    #[inline(always)]
    pub fn laplacian(&self, r_m: f32) -> f32 {
        if r_m < self.support_m {
            self.norm * (self.support_m - r_m)
        } else {
            0.0
        }
    }

    /// [`Viscosity::laplacian`] for eight distances at once, without a branch.
    #[inline(always)]
    pub fn laplacian_lanes(&self, r_m: f32x8) -> f32x8 {
        f32x8::splat(self.norm) * (f32x8::splat(self.support_m) - r_m).fast_max(f32x8::ZERO)
    }
}
