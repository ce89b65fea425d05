//! Helpers shared by the integration tests.
#![allow(dead_code)]

use sph2d::backend::{BackendConfig, BackendKind, SnapshotMode};
use sph2d::diagnostics::Diagnostics;
use sph2d::scenario::{self, Resolution, ScenarioKind, Setup};
use sph2d::sim::Simulation;
use std::path::Path;
use std::process::{Command, Output};

/// Runs the `sph2d` binary in `cwd`.
pub fn sph2d_in(cwd: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_sph2d"))
        .current_dir(cwd)
        .args(args)
        .output()
        .unwrap()
}

/// Runs the `sph2d` binary.
pub fn sph2d(args: &[&str]) -> Output {
    sph2d_in(Path::new("."), args)
}

/// Runs the `sph2d` binary, which must succeed.
pub fn ok(args: &[&str]) {
    let o = sph2d(args);
    assert!(
        o.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
}

pub fn setup(kind: ScenarioKind, particles: u64) -> Setup {
    scenario::build(kind, Resolution::Particles(particles), kind.physics()).unwrap()
}

pub fn seq() -> BackendConfig {
    BackendConfig {
        kind: BackendKind::Seq,
        workers: 1,
        batches: None,
        snapshot: SnapshotMode::Arc,
        domains: None,
    }
}

/// Runs until `until_s`, calling `observe` after every step.
pub fn run_until(
    setup: &Setup,
    until_s: f64,
    mut observe: impl FnMut(&Simulation, &Diagnostics),
) -> Simulation {
    let mut sim = Simulation::new(setup, &seq(), None).unwrap();
    while sim.time_s() < until_s {
        sim.step().unwrap();
        let d = Diagnostics::measure(sim.particles(), sim.world());
        observe(&sim, &d);
    }
    sim
}
