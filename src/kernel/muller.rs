use super::{Kernel, Poly6, Spiky, Viscosity};
use wide::f32x8;

/// Müller et al. 2003's set as one kernel: `W` is poly6 (eq. (20)), `∇W` the spiky kernel's
/// (eq. (21)), the viscous Laplacian the viscosity kernel's (eq. (22), rebuilt for 2D), and
/// Antuono's renormalised gradient poly6's own. The seed's formulation, kept bit for bit.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Muller {
    pub poly6: Poly6,
    pub spiky: Spiky,
    pub viscosity: Viscosity,
    support_m: f32,
}

impl Muller {
    pub fn new(support_m: f32) -> Self {
        Self {
            poly6: Poly6::new(support_m),
            spiky: Spiky::new(support_m),
            viscosity: Viscosity::new(support_m),
            support_m,
        }
    }
}

impl Kernel for Muller {
    fn support_m(&self) -> f32 {
        self.support_m
    }

    fn norm(&self) -> f32 {
        self.poly6.norm()
    }

    #[inline(always)]
    fn shape_r2_lanes(&self, r2_m2: f32x8) -> f32x8 {
        self.poly6.shape_r2_lanes(r2_m2)
    }

    #[inline(always)]
    fn grad_over_r_lanes(&self, r_m: f32x8) -> f32x8 {
        self.spiky.gradient_magnitude_lanes(r_m) / r_m
    }

    #[inline(always)]
    fn laplacian_lanes(&self, r_m: f32x8, _r2_m2: f32x8) -> f32x8 {
        self.viscosity.laplacian_lanes(r_m)
    }

    /// Poly6's gradient, `−6 · norm · (h² − r²)² · r`: no square root.
    #[inline(always)]
    fn renormalisation_gradient_shape_lanes(&self, r2_m2: f32x8) -> f32x8 {
        self.poly6.gradient_shape_r2_lanes(r2_m2)
    }

    fn renormalisation_gradient_scale(&self) -> f32 {
        -6.0 * self.poly6.norm()
    }

    fn lattice_normalised_gradient(&self) -> bool {
        true
    }

    fn value_r2(&self, r2_m2: f32) -> f32 {
        self.poly6.value_r2(r2_m2)
    }

    fn grad_over_r(&self, r_m: f32) -> f32 {
        self.spiky.gradient_magnitude(r_m) / r_m
    }
}
