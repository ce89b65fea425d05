//! Smoothing kernels behind one interface, [`Kernel`], one file each.
//!
//! Every kernel is built from its *support radius* `support_m` (zero at and beyond it; the
//! smoothing length `h` is half of it) and precomputes its normalisation once, so the neighbour
//! loops only multiply. Every operator of a step asks the run's one kernel: the density sum its
//! `W`, the continuity equation, the diffusion, the pressure force, DFSPH and the sensors its
//! `∇W`, the viscous term its Laplacian. The neighbour loops are generic over `K: Kernel`
//! (monomorphised: no dispatch in the hot loop); [`Kernels`] holds the run's kernel, and
//! [`with_kernel!`] calls a generic pass with it.
//!
//! - [`WendlandC2`] and [`CubicSpline`]: one kernel for every operator, as the engineering codes
//!   (DualSPHysics, TrixiParticles.jl) write them.
//! - [`Muller`]: the seed's set of Müller et al. 2003, three kernels in one (poly6 for `W`,
//!   spiky for `∇W`, the viscosity kernel's Laplacian): its gradient is not `W`'s, so it alone
//!   needs the lattice normalisation of the pressure gradient.
//!
//! Adding a kernel is one file implementing [`Kernel`] and one registration: a variant of
//! [`KernelKind`] and of [`Kernels`] (and its arm in [`with_kernel!`]).

mod cubic_spline;
mod muller;
mod poly6;
mod spiky;
mod viscosity;
mod wendland_c2;

pub use cubic_spline::CubicSpline;
pub use muller::Muller;
pub use poly6::Poly6;
pub use spiky::Spiky;
pub use viscosity::Viscosity;
pub use wendland_c2::WendlandC2;

use wide::f32x8;

/// A smoothing kernel, as the neighbour sums use it.
pub trait Kernel: Copy + Send + Sync {
    fn support_m(&self) -> f32;

    /// `W = norm · shape`: the density sum adds shapes and multiplies once.
    fn norm(&self) -> f32;

    /// `W / norm` for eight squared distances (0 at and beyond the support).
    fn shape_r2_lanes(&self, r2_m2: f32x8) -> f32x8;

    /// `(dW/dr)/r` in 1/m⁴ for eight distances (0 at and beyond the support), so that
    /// `∇_i W_ij = grad_over_r · (r_i − r_j)`. Lanes at `r = 0` are the caller's to mask.
    fn grad_over_r_lanes(&self, r_m: f32x8) -> f32x8;

    /// The weight `L_ij ≥ 0` of the viscous Laplacian, `∇²v_i ≈ Σ_j V_j (v_j − v_i) L_ij`, for
    /// eight pairs at distances `r` (`r²` beside). By default the form of Morris, Fox & Zhu 1997,
    /// "Modeling low Reynolds number incompressible flows using SPH", J. Comput. Phys. 136,
    /// eq. (8), written with the kernel's own gradient: `L = −2 (dW/dr)/r · r²/(r² + η²)`,
    /// `η² = 0.01 h²`.
    #[inline(always)]
    fn laplacian_lanes(&self, r_m: f32x8, r2_m2: f32x8) -> f32x8 {
        let h = 0.5 * self.support_m();
        let eta_sq = f32x8::splat(0.01 * h * h);
        f32x8::splat(-2.0) * self.grad_over_r_lanes(r_m) * r2_m2 / (r2_m2 + eta_sq)
    }

    /// The gradient Antuono's renormalised density gradient sums, as `scale · shape · r_ij`:
    /// the shape for eight squared distances (0 beyond the support). By default `∇W` itself.
    #[inline(always)]
    fn renormalisation_gradient_shape_lanes(&self, r2_m2: f32x8) -> f32x8 {
        self.grad_over_r_lanes(r2_m2.sqrt())
    }

    /// The constant of [`Kernel::renormalisation_gradient_shape_lanes`].
    fn renormalisation_gradient_scale(&self) -> f32 {
        1.0
    }

    /// Whether the pressure gradient is divided by its sum over the rest lattice: only for a
    /// gradient that is not `W`'s own ([`Muller`]).
    fn lattice_normalised_gradient(&self) -> bool {
        false
    }

    /// `W` in 1/m² for a squared distance in m².
    fn value_r2(&self, r2_m2: f32) -> f32;

    /// `(dW/dr)/r` in 1/m⁴ at a distance `r > 0`.
    fn grad_over_r(&self, r_m: f32) -> f32;
}

crate::choice::choice! {
    /// Which kernel a run uses (`--kernel`, `[physics] kernel`).
    #[derive(Default)]
    pub enum KernelKind {
        /// Müller et al. 2003's three kernels (poly6 density, spiky gradient, viscosity Laplacian):
        /// the seed's.
        #[default]
        Muller = "muller",
        /// Wendland's C2 kernel (Wendland 1995; Dehnen & Aly 2012) for every operator.
        WendlandC2 = "wendland-c2",
        /// Monaghan's cubic spline (Monaghan 1992) for every operator.
        CubicSpline = "cubic-spline",
    }
}

impl KernelKind {
    pub const ALL: [KernelKind; 3] = [
        KernelKind::Muller,
        KernelKind::WendlandC2,
        KernelKind::CubicSpline,
    ];

    /// The support radius over the spacing a run takes unless told otherwise. Müller's: 2.6
    /// (a smoothing length of 1.3 Δx). Wendland's: `h = √2 Δx`, a support of 2.83 Δx,
    /// DualSPHysics' default in 2D (`coefh = 1`, `h = coefh √(2 Δx²)`). The spline's: `h = 1.2 Δx`
    /// (Price 2012, J. Comput. Phys. 231, §2.1.6), a support of 2.4 Δx: its gradient peaks at
    /// `q = 2/3`, and a neighbour closer than that is pushed less the closer it comes (the
    /// pairing instability, which Wendland's kernels are free of: Dehnen & Aly 2012). At `h = √2 Δx`
    /// the nearest neighbours sit at `q = 0.71`, 6% from the peak, and DFSPH's solves blew up
    /// under compression; at `h = 1.2 Δx` they sit at `q = 0.83`.
    pub fn default_support_factor(self) -> f32 {
        match self {
            KernelKind::Muller => 2.6,
            KernelKind::WendlandC2 => 2.0 * std::f32::consts::SQRT_2,
            KernelKind::CubicSpline => 2.4,
        }
    }

    /// The kernel of this kind with support `support_m`.
    pub fn build(self, support_m: f32) -> Kernels {
        match self {
            KernelKind::Muller => Kernels::Muller(Muller::new(support_m)),
            KernelKind::WendlandC2 => Kernels::WendlandC2(WendlandC2::new(support_m)),
            KernelKind::CubicSpline => Kernels::CubicSpline(CubicSpline::new(support_m)),
        }
    }
}

/// A run's kernel, built.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum Kernels {
    Muller(Muller),
    WendlandC2(WendlandC2),
    CubicSpline(CubicSpline),
}

/// Evaluates `$body` with `$k` bound to the kernel `$kernels` holds, as its own type: a generic
/// pass is compiled once per kernel and chosen here, once per pass.
#[macro_export]
macro_rules! with_kernel {
    ($kernels:expr, |$k:ident| $body:expr) => {
        match $kernels {
            $crate::kernel::Kernels::Muller($k) => $body,
            $crate::kernel::Kernels::WendlandC2($k) => $body,
            $crate::kernel::Kernels::CubicSpline($k) => $body,
        }
    };
}

impl Kernels {
    pub fn kind(&self) -> KernelKind {
        match self {
            Kernels::Muller(_) => KernelKind::Muller,
            Kernels::WendlandC2(_) => KernelKind::WendlandC2,
            Kernels::CubicSpline(_) => KernelKind::CubicSpline,
        }
    }

    /// `W` in 1/m² for a squared distance in m².
    pub fn value_r2(&self, r2_m2: f32) -> f32 {
        with_kernel!(self, |k| k.value_r2(r2_m2))
    }

    /// `(dW/dr)/r` in 1/m⁴ at a distance `r > 0`.
    pub fn grad_over_r(&self, r_m: f32) -> f32 {
        with_kernel!(self, |k| k.grad_over_r(r_m))
    }

    /// `W`'s normalisation.
    pub fn norm(&self) -> f32 {
        with_kernel!(self, |k| k.norm())
    }

    pub fn lattice_normalised_gradient(&self) -> bool {
        with_kernel!(self, |k| k.lattice_normalised_gradient())
    }
}

#[cfg(test)]
mod test;
