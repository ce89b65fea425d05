//! `run.json`: what was run, every physical parameter with its unit in its key.

use crate::backend::BackendConfig;
use crate::scenario::Setup;
use serde::Serialize;
use std::path::Path;

#[derive(Clone, Debug, Serialize)]
pub struct RunInfo {
    pub scenario: &'static str,
    /// The dam break's column width L (the scenario's base length for the others).
    pub column_width_m: f32,
    pub tank_width_m: f32,
    pub tank_height_m: f32,
    pub spacing_m: f32,
    pub support_radius_m: f32,
    pub smoothing_length_m: f32,
    pub particle_mass_kg: f32,
    pub sound_speed_m_s: f32,
    pub rest_density_kg_m3: f32,
    pub gravity_m_s2: f32,
    pub kinematic_viscosity_m2_s: f32,
    pub viscosity_alpha: f32,
    pub fluid_particles: usize,
    pub boundary_particles: usize,
    pub backend: &'static str,
    pub workers: usize,
    pub batches: usize,
    pub snapshot: crate::backend::SnapshotMode,
    pub fixed_dt_s: Option<f32>,
    /// Filled in when the run ends.
    pub summary: Option<RunSummary>,
}

#[derive(Clone, Debug, Serialize)]
pub struct RunSummary {
    pub steps: u64,
    pub simulated_time_s: f64,
    pub wall_time_s: f64,
    pub steps_per_s: f64,
    pub particle_steps_per_s: f64,
    pub max_density_error: f32,
    pub outside_particles: usize,
    pub interrupted: bool,
}

impl RunInfo {
    pub fn new(setup: &Setup, backend: &BackendConfig, fixed_dt_s: Option<f32>) -> Self {
        let w = &setup.world;
        Self {
            scenario: setup.kind.name(),
            column_width_m: setup.geometry.base_length_m,
            tank_width_m: setup.geometry.tank_m.x,
            tank_height_m: setup.geometry.tank_m.y,
            spacing_m: w.spacing_m,
            support_radius_m: w.support_m,
            smoothing_length_m: w.smoothing_length_m(),
            particle_mass_kg: w.particle_mass_kg,
            sound_speed_m_s: w.eos.sound_speed_m_s,
            rest_density_kg_m3: w.rest_density_kg_m3(),
            gravity_m_s2: setup.physics.gravity_m_s2,
            kinematic_viscosity_m2_s: w.kinematic_viscosity_m2_s,
            viscosity_alpha: setup.physics.viscosity_alpha,
            fluid_particles: setup.particles.len(),
            boundary_particles: w.boundary.positions_m.len(),
            backend: backend.kind.name(),
            workers: backend.workers(),
            batches: backend.batches(),
            snapshot: backend.snapshot,
            fixed_dt_s,
            summary: None,
        }
    }

    pub fn write(&self, path: &Path) -> std::io::Result<()> {
        super::write_atomically(path, |out| {
            serde_json::to_writer_pretty(&mut *out, self)?;
            std::io::Write::write_all(out, b"\n")
        })
    }
}
