//! `run.json`: what was run, every physical parameter with its unit in its key, and how the run
//! ended. Rewritten atomically when the run starts and when it ends.

use crate::backend::{BackendConfig, SnapshotMode};
use crate::scenario::Setup;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The largest density error a run may reach before its summary warns that the result is not
/// weakly compressible any more (the Tait model is meant for about 1%).
pub const DENSITY_ERROR_BOUND: f32 = 0.1;

/// The longest run.json read: what sph2d writes is a few kilobytes.
const RUN_INFO_BYTES: u64 = 1 << 20;

/// What a run.json takes on disk at least (a finished lobovsky run's record is about 2.6 kB):
/// room for the run's last record where the disk has none left.
pub const RUN_INFO_RESERVE: usize = 16 << 10;

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunInfo {
    /// Names this run; its checkpoints carry it, so a folder's files are known to be one run's.
    pub run_id: String,
    pub scenario: String,
    /// The dam break's column width L (the scenario's base length for the others).
    pub column_width_m: f32,
    pub tank_width_m: f32,
    pub tank_height_m: f32,
    pub spacing_m: f32,
    pub support_radius_m: f32,
    pub smoothing_length_m: f32,
    /// The kernel every operator used (absent from runs before it was a choice: Müller's).
    #[serde(default)]
    pub kernel: crate::kernel::KernelKind,
    pub particle_mass_kg: f32,
    pub sound_speed_m_s: f32,
    pub rest_density_kg_m3: f32,
    pub gravity_m_s2: f32,
    pub kinematic_viscosity_m2_s: f32,
    pub viscosity_alpha: f32,
    /// The viscosity model (absent from runs before it was a choice: the Laplacian).
    #[serde(default)]
    pub viscosity: crate::solver::viscosity::ViscosityModel,
    /// How the walls' pressure was found (absent from runs before it was a choice: per pair).
    #[serde(default)]
    pub wall_pressure: crate::solver::wall_pass::WallPressure,
    /// Where the wall contact guard put a particle past a wall (absent from runs before it was
    /// a choice: on the surface).
    #[serde(default)]
    pub wall_contact: crate::boundary::WallContact,
    /// The walls' condition on the viscosity (absent from runs before it was a choice).
    #[serde(default)]
    pub walls: crate::scenario::WallSlip,
    /// WCSPH's density diffusion and its δ (absent from runs before it was a choice).
    #[serde(default)]
    pub density_diffusion: crate::scenario::DensityDiffusion,
    #[serde(default)]
    pub diffusion_delta: f32,
    /// The pressure solver and its tolerances.
    pub solver: crate::solver::Solver,
    pub fluid_particles: usize,
    pub boundary_particles: usize,
    /// The sensors' readings, as sensors.csv names their columns.
    #[serde(default)]
    pub sensors: Vec<String>,
    pub backend: String,
    /// Threads that computed (on the domain backends no more than the domains).
    pub workers: usize,
    /// Batches per phase of a batch backend.
    pub batches: Option<usize>,
    /// Domains of a domain backend.
    #[serde(default)]
    pub domains: Option<usize>,
    pub snapshot: SnapshotMode,
    pub fixed_dt_s: Option<f32>,
    /// What the run was estimated to allocate (`scenario::memory`), checked before it started.
    pub memory_estimate_bytes: u64,
    /// `running` until the run ends.
    pub status: RunStatus,
    /// Why it failed, or the signal that interrupted it.
    pub error: Option<String>,
    /// Filled in when the run ends.
    pub summary: Option<RunSummary>,
}

/// How a run ended (or that it has not).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum RunStatus {
    /// Started and not ended: still running, or killed without a chance to say so.
    Running,
    Finished,
    /// Stopped by a signal (SIGINT, SIGTERM, SIGHUP); what it wrote is kept.
    Interrupted,
    /// Stopped by an error, named in `error`.
    Failed,
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunSummary {
    pub steps: u64,
    pub simulated_time_s: f64,
    pub wall_time_s: f64,
    pub steps_per_s: f64,
    pub particle_steps_per_s: f64,
    pub max_density_error: f32,
    /// [`DENSITY_ERROR_BOUND`], and whether `max_density_error` passed it.
    pub density_error_bound: f32,
    pub density_error_exceeded: bool,
    pub outside_particles: usize,
    pub solver: crate::solver::SolverKind,
    /// DFSPH's iterations per step over the run (0 under WCSPH).
    pub mean_density_iterations: f64,
    pub max_density_iterations: u32,
    pub mean_divergence_iterations: f64,
    pub max_divergence_iterations: u32,
    /// Steps in which a solve ran its maximum iterations.
    pub steps_at_max_iterations: u64,
    /// Each sensor's largest reading over the run (absent from runs before sensors).
    #[serde(default)]
    pub sensor_peaks: Vec<SensorPeak>,
}

/// A sensor's largest reading and when it came.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SensorPeak {
    pub name: String,
    pub pressure_pa: f64,
    pub time_s: f64,
}

#[derive(Debug, thiserror::Error)]
pub enum RunInfoError {
    #[error(transparent)]
    Io(#[from] std::io::Error),
    #[error("it is not an sph2d run.json of this version")]
    Format(#[from] serde_json::Error),
    #[error("its {key} is {value}, which no run writes (a length, density or gravity is positive)")]
    Value { key: &'static str, value: f32 },
}

/// A physics key in which a run.json and a checkpoint's run differ.
#[derive(Clone, Debug, PartialEq)]
pub struct PhysicsMismatch {
    pub key: String,
    /// The value in run.json, and the checkpoint's, as JSON.
    pub written: String,
    pub expected: String,
}

impl RunInfo {
    pub fn new(
        run_id: String,
        setup: &Setup,
        backend: &BackendConfig,
        fixed_dt_s: Option<f32>,
    ) -> Self {
        let w = &setup.world;
        let layout = backend.layout(w.boundary.grid.all_columns());
        Self {
            run_id,
            scenario: setup.kind.name().into(),
            column_width_m: setup.geometry.base_length_m,
            tank_width_m: setup.geometry.tank_m.x,
            tank_height_m: setup.geometry.tank_m.y,
            spacing_m: w.spacing_m,
            support_radius_m: w.support_m,
            smoothing_length_m: w.smoothing_length_m(),
            kernel: w.kernel.kind(),
            particle_mass_kg: w.particle_mass_kg,
            sound_speed_m_s: w.eos.sound_speed_m_s,
            rest_density_kg_m3: w.rest_density_kg_m3(),
            gravity_m_s2: setup.physics.gravity_m_s2,
            kinematic_viscosity_m2_s: w.kinematic_viscosity_m2_s,
            viscosity_alpha: setup.physics.viscosity_alpha,
            viscosity: setup.physics.viscosity,
            wall_pressure: setup.physics.wall_pressure,
            wall_contact: setup.physics.wall_contact,
            walls: setup.physics.walls,
            density_diffusion: setup.physics.density_diffusion,
            diffusion_delta: setup.physics.diffusion_delta,
            solver: setup.physics.solver,
            fluid_particles: setup.fluid_particles(),
            boundary_particles: w.boundary.positions_m.len(),
            sensors: crate::sensor::Sensor::reading_names(&w.sensors),
            backend: backend.kind.name().into(),
            workers: layout.threads,
            batches: layout.batches,
            domains: layout.domains,
            snapshot: backend.snapshot,
            fixed_dt_s,
            memory_estimate_bytes: setup.memory.bytes(backend.memory_cost()) as u64,
            status: RunStatus::Running,
            error: None,
            summary: None,
        }
    }

    /// Reads a run.json, refusing values no run writes: every reader (plot-front's scales,
    /// resume's checks) then takes its lengths and gravity as positive.
    pub fn read(path: &Path) -> Result<Self, RunInfoError> {
        let info: Self = serde_json::from_slice(&super::read_bounded(path, RUN_INFO_BYTES)?)?;
        for (key, value) in [
            ("column_width_m", info.column_width_m),
            ("tank_width_m", info.tank_width_m),
            ("tank_height_m", info.tank_height_m),
            ("spacing_m", info.spacing_m),
            ("gravity_m_s2", info.gravity_m_s2),
            ("rest_density_kg_m3", info.rest_density_kg_m3),
        ] {
            if !(value > 0.0 && value.is_finite()) {
                return Err(RunInfoError::Value { key, value });
            }
        }
        Ok(info)
    }

    /// The first key of the run.json at `path` that describes the physics (everything but the
    /// backend, the status and the figures) in which it and `expected` differ, with both
    /// values. Keys the file lacks (an older version's run.json) are not compared.
    pub fn physics_mismatch(
        path: &Path,
        expected: &RunInfo,
    ) -> Result<Option<PhysicsMismatch>, RunInfoError> {
        const NOT_PHYSICS: [&str; 10] = [
            "run_id",
            "backend",
            "workers",
            "batches",
            "domains",
            "snapshot",
            "memory_estimate_bytes",
            "status",
            "error",
            "summary",
        ];
        let written: serde_json::Map<String, serde_json::Value> =
            serde_json::from_slice(&super::read_bounded(path, RUN_INFO_BYTES)?)?;
        // Through text, as run.json is: an f32 compares as the digits it is written with.
        let serde_json::Value::Object(expected) =
            serde_json::from_str(&serde_json::to_string(expected)?)?
        else {
            unreachable!("a RunInfo serialises to an object");
        };
        Ok(expected.into_iter().find_map(|(key, value)| {
            let found = written.get(&key)?;
            (!NOT_PHYSICS.contains(&key.as_str()) && *found != value).then(|| PhysicsMismatch {
                key,
                written: found.to_string(),
                expected: value.to_string(),
            })
        }))
    }

    /// Writes the record, padded with spaces (JSON's whitespace) to at least
    /// [`RUN_INFO_RESERVE`] bytes, beside `path` and renamed over it. Where that fails (a full
    /// disk), it is written over the file in place: the padding made its blocks enough for a
    /// later record, so a run that filled its disk can still say that it failed, and why.
    pub fn write(&self, path: &Path) -> std::io::Result<()> {
        let mut text = serde_json::to_vec_pretty(self)?;
        text.push(b'\n');
        let padded = text.len().max(RUN_INFO_RESERVE);
        text.resize(padded, b' ');
        let atomic = super::write_atomically(path, |out| std::io::Write::write_all(out, &text));
        match atomic {
            Ok(()) => Ok(()),
            Err(e)
                if std::fs::metadata(path)
                    .is_ok_and(|m| m.is_file() && m.len() >= padded as u64) =>
            {
                let mut file = std::fs::OpenOptions::new().write(true).open(path)?;
                std::io::Write::write_all(&mut file, &text)
                    .and_then(|()| file.set_len(padded as u64))
                    .and_then(|()| file.sync_data())
                    .map_err(|_| e)
            }
            Err(e) => Err(e),
        }
    }
}

/// A new run's id: the time it started and its process, unique on one machine.
pub fn new_run_id() -> String {
    let now = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap_or_default();
    format!(
        "{}.{:09}-{}",
        now.as_secs(),
        now.subsec_nanos(),
        std::process::id()
    )
}
