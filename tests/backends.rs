//! Every backend computes the same thing, bit for bit, whatever the worker and batch counts;
//! and a failing worker stops the run with an error that names it.
mod common;

use sph2d::backend::{BackendConfig, BackendKind, SnapshotMode};
use sph2d::scenario::ScenarioKind;
use sph2d::sim::Simulation;
use sph2d::solver::{FaultInjection, FaultKind, Phase};
use std::time::{Duration, Instant};

const STEPS: u64 = 200;

/// The saved final state of a 200-step dam break, as the bytes `--save-state` writes.
fn final_state(config: &BackendConfig) -> (Vec<u8>, u64) {
    let setup = common::setup(ScenarioKind::DamBreak, 1000);
    let mut sim = Simulation::new(&setup, config, None).unwrap();
    for _ in 0..STEPS {
        sim.step().unwrap();
    }
    (common::state_bytes(&sim), sim.counters().snapshot_clones)
}

fn config(
    kind: BackendKind,
    workers: usize,
    batches: Option<usize>,
    snapshot: SnapshotMode,
) -> BackendConfig {
    BackendConfig {
        kind,
        workers,
        batches,
        snapshot,
        domains: None,
    }
}

#[test]
fn every_backend_worker_and_batch_count_gives_the_same_bits() {
    let (reference, _) = final_state(&common::seq());
    let n = common::setup(ScenarioKind::DamBreak, 1000).particles.len();
    let mut configs = Vec::new();
    for kind in [
        BackendKind::Rayon,
        BackendKind::Actix,
        BackendKind::ActixSync,
        BackendKind::Channels,
    ] {
        for workers in [1, 2, 3, 7] {
            // One batch per worker, and batch counts that do not divide the particle count.
            for batches in [None, Some(5), Some(13)] {
                configs.push(config(kind, workers, batches, SnapshotMode::Arc));
            }
        }
        if kind != BackendKind::Rayon {
            for workers in [2, 3] {
                configs.push(config(kind, workers, Some(7), SnapshotMode::Copy));
            }
        }
    }
    // The domain backends have no batches: one slab per worker.
    for kind in [BackendKind::ChannelsDomains, BackendKind::ActixDomains] {
        for workers in [1, 2, 3, 5, 7] {
            configs.push(config(kind, workers, None, SnapshotMode::Arc));
        }
    }
    assert_ne!(n % 13, 0);
    assert_ne!(n % 7, 0);
    for c in configs {
        let (state, clones) = final_state(&c);
        assert!(
            state == reference,
            "{c:?} differs from the sequential backend"
        );
        assert_eq!(
            clones, 0,
            "{c:?} had to copy a snapshot a worker still held"
        );
    }
}

fn fault_stops_the_run(kind: BackendKind, fault: FaultKind, phase: Phase) {
    let setup = common::setup(ScenarioKind::DamBreak, 1000);
    let target = setup.particles[setup.particles.len() / 2].id;
    let mut sim =
        Simulation::new(&setup, &config(kind, 3, Some(6), SnapshotMode::Arc), None).unwrap();
    sim.inject_fault(FaultInjection {
        step: 5,
        phase,
        particle_id: target,
        kind: fault,
    });
    let start = Instant::now();
    let err = (0..20)
        .find_map(|_| sim.step().err())
        .expect("the fault stops the run");
    assert!(
        // Bounded, not timed: a stuck backend would never return; a noisy VM can take seconds.
        start.elapsed() < Duration::from_secs(20),
        "took {:?}",
        start.elapsed()
    );
    let message = sph2d::report::chain(&err);
    assert_eq!(err.step, 5, "{message}");
    assert_eq!(err.phase, phase, "{message}");
    assert!(message.contains(&format!("particle {target}")), "{message}");
    assert!(
        message.contains("step 5") && message.contains(&phase.to_string()),
        "{message}"
    );
    assert!(message.contains("worker "), "{message}");
    drop(sim); // and every worker thread is joined (tests/threads.rs counts them)
}

#[test]
fn a_panicking_worker_stops_the_run_with_its_name() {
    for kind in [
        BackendKind::Seq,
        BackendKind::Rayon,
        BackendKind::Actix,
        BackendKind::ActixSync,
        BackendKind::Channels,
        BackendKind::ChannelsDomains,
        BackendKind::ActixDomains,
    ] {
        if kind == BackendKind::Seq {
            continue; // the sequential backend has no worker to catch a panic for
        }
        fault_stops_the_run(kind, FaultKind::Panic, Phase::ForcesIntegration);
    }
}

#[test]
fn a_non_finite_value_stops_the_run_with_its_particle() {
    for kind in [
        BackendKind::Seq,
        BackendKind::Rayon,
        BackendKind::Actix,
        BackendKind::ActixSync,
        BackendKind::Channels,
        BackendKind::ChannelsDomains,
        BackendKind::ActixDomains,
    ] {
        fault_stops_the_run(kind, FaultKind::NotANumber, Phase::DensityPressure);
        fault_stops_the_run(kind, FaultKind::NotANumber, Phase::ForcesIntegration);
    }
}
