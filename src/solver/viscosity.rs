//! The viscous models, each written once for both solvers ([`super::forces`] and
//! [`super::dfsph`]'s non-pressure pass).
//!
//! - [`ViscosityModel::Laplacian`]: the kinematic viscosity `ν = α h c0/8` as a Laplacian of the
//!   velocity on every pair, fluid and wall (the kernel's [`Kernel::laplacian_lanes`]), the walls
//!   by [`super::WallSlip`]. The seed's model; against the walls it is a friction thousands of
//!   times water's.
//! - [`ViscosityModel::Artificial`]: Monaghan's artificial viscosity between fluid particles,
//!   on approaching pairs only, as the δ-SPH codes write it; against no-slip walls the laminar
//!   term (the same Laplacian) with water's viscosity, [`WATER_KINEMATIC_VISCOSITY_M2_S`];
//!   against free-slip walls nothing.

use super::pairs::Pairs;
use crate::kernel::Kernel;
use wide::f32x8;

/// Water's kinematic viscosity at 20 °C, m²/s.
pub const WATER_KINEMATIC_VISCOSITY_M2_S: f32 = 1.0e-6;

crate::choice::choice! {
    /// How the fluid's viscosity is modelled (`--viscosity`, `[physics] viscosity`).
    #[derive(Default)]
    pub enum ViscosityModel {
        /// `ν = α h c0/8` on every pair (Müller et al. 2003 eq. (14), Monaghan 2005's 2D
        /// equivalence of α): the seed's.
        #[default]
        Laplacian = "laplacian",
        /// Monaghan's `Π_ij` on approaching fluid pairs (Monaghan 1992 eq. (4.2)); water's own
        /// viscosity against no-slip walls.
        Artificial = "artificial",
    }
}

impl ViscosityModel {
    /// The α a run takes unless told otherwise: the seed's 0.1, and for Monaghan's term 0.01,
    /// the δ-SPH dam breaks' (Marrone et al. 2011, "δ-SPH model for simulating violent impact
    /// flows", CMAME 200; TrixiParticles.jl's Lobovský runs).
    pub fn default_alpha(self) -> f32 {
        match self {
            ViscosityModel::Laplacian => 0.1,
            ViscosityModel::Artificial => 0.01,
        }
    }
}

/// The viscous sums over a particle's fluid pairs, without the mass and the coefficients.
#[derive(Clone, Copy, Default)]
pub(super) struct ViscousSums {
    /// The Laplacian's `Σ_j V_j (v_j − v_i) L_ij`, x and y.
    pub laplacian: (f32x8, f32x8),
    /// Monaghan's `Σ_j Π_ij ∇_i W_ij`, x and y.
    pub artificial: (f32x8, f32x8),
}

impl ViscousSums {
    /// Adds eight fluid pairs of particle `i` (velocity `v_i`, density `ρ_i`) with neighbours of
    /// velocities `v_j` and specific volumes `V_j`: Monaghan's term where `ARTIFICIAL`
    /// (`coefficient` its `α c0 h`), the Laplacian's elsewhere. Both solvers' one viscous term.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    pub fn add<K: Kernel, const ARTIFICIAL: bool>(
        &mut self,
        kernel: &K,
        coefficient: f32,
        pair: &Pairs,
        (vx, vy): (f32x8, f32x8),
        (vjx, vjy): (f32x8, f32x8),
        rho_i: f32,
        volume_j: f32x8,
    ) {
        if ARTIFICIAL {
            let pi = monaghan_pi(
                kernel,
                coefficient,
                pair,
                (vx - vjx, vy - vjy),
                rho_i,
                volume_j,
            );
            let term = pair.masked(pi * pair.grad_over_r);
            self.artificial.0 += term * pair.dx;
            self.artificial.1 += term * pair.dy;
        } else {
            let w = pair.masked(kernel.laplacian_lanes(pair.r, pair.r2) * volume_j);
            self.laplacian.0 += (vjx - vx) * w;
            self.laplacian.1 += (vjy - vy) * w;
        }
    }
}

/// Monaghan's artificial viscosity of eight fluid pairs, `Π_ij` (Monaghan 1992, "Smoothed particle
/// hydrodynamics", Annu. Rev. Astron. Astrophys. 30, eq. (4.2), without its `β` term, as
/// Marrone et al. 2011 and TrixiParticles.jl take it):
/// `Π_ij = −α c0 h (v_ij·r_ij)/((r_ij² + 0.01 h²) ρ̄_ij)` where `v_ij·r_ij < 0` (the pair
/// approaches), 0 where it recedes; `ρ̄_ij = (ρ_i + ρ_j)/2`. It enters the momentum equation as
/// a pressure term does, `a_i = −Σ_j m Π_ij ∇_i W_ij`: symmetric, so momentum is conserved.
/// `coefficient` is `α c0 h`, `(dvx, dvy)` the velocities `v_i − v_j`, `specific_volume_j`
/// the neighbours' `1/ρ_j`.
#[inline(always)]
pub(super) fn monaghan_pi<K: Kernel>(
    kernel: &K,
    coefficient: f32,
    pair: &Pairs,
    (dvx, dvy): (f32x8, f32x8),
    rho_i: f32,
    specific_volume_j: f32x8,
) -> f32x8 {
    let h = 0.5 * kernel.support_m();
    let approach = dvx * pair.dx + dvy * pair.dy;
    // 1/ρ̄ = 2/(ρ_i + ρ_j) = 2 V_j/(ρ_i V_j + 1), one division.
    let inverse_mean_density = f32x8::splat(2.0) * specific_volume_j
        / (f32x8::splat(rho_i) * specific_volume_j + f32x8::ONE);
    let pi = f32x8::splat(-coefficient) * approach * inverse_mean_density
        / (pair.r2 + f32x8::splat(0.01 * h * h));
    approach.simd_lt(f32x8::ZERO).select(pi, f32x8::ZERO)
}
