//! sph2d: a headless 2D fluid simulator (weakly compressible SPH, or divergence-free SPH with
//! implicit pressure solves) whose one step runs, bit for bit the same, on a sequential loop,
//! rayon, a coordinator with worker actors (actix, or plain threads with channels), or domain
//! actors that own slabs of the tank and exchange halos (on threads, on actix, or one per MPI
//! rank across machines, behind the `mpi` feature).
//!
//! Layout, one concept per module: [`kernel`] (smoothing kernels), [`grid`] (neighbour search),
//! [`solver`] (the phases), [`program`] (a step as a program of phases), [`boundary`] (walls),
//! [`scenario`] (presets), [`sensor`] (wall pressure sensors), [`backend`] (who computes which batch), [`engine`] (who runs a
//! program: a shared snapshot, or the [`domains`]), [`sim`] (the step driver), [`diagnostics`] (with [`exact_sum`], the order-free sum every reduction adds with),
//! [`stats`] (timing counters), [`io`] (files), [`report`] (an error and its causes on one
//! line), [`cli`] (the `sph2d` command).

pub mod backend;
pub mod bench;
pub mod boundary;
pub mod buffer;
mod choice;
pub mod cli;
pub mod config;
pub mod diagnostics;
pub mod domains;
pub mod engine;
pub mod exact_sum;
pub mod grid;
pub mod impact;
pub mod io;
pub mod kernel;
pub mod lanes;
pub mod particle;
pub mod plot;
pub mod program;
pub mod render;
pub mod report;
pub mod runner;
pub mod scenario;
pub mod sensor;
pub mod sim;
pub mod solver;
pub mod stats;

pub use particle::Particle;
