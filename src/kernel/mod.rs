//! Smoothing kernels of Müller, Charypar & Gross 2003, "Particle-based fluid simulation for
//! interactive applications" (SCA 2003), in their 2D normalisations.
//!
//! Every kernel is built from the *support radius* `support_m` (the paper's `h`): it is zero at
//! and beyond that distance. One file per kernel; each precomputes its normalisation once, so the
//! neighbour loops only multiply.

mod poly6;
mod spiky;
mod viscosity;

pub use poly6::Poly6;
pub use spiky::Spiky;
pub use viscosity::Viscosity;

#[cfg(test)]
mod test;
