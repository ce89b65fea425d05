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

/// Every backend that runs in this process (MPI's has its own tests, under mpirun).
const IN_PROCESS: [BackendKind; 7] = [
    BackendKind::Seq,
    BackendKind::Rayon,
    BackendKind::Actix,
    BackendKind::ActixSync,
    BackendKind::Channels,
    BackendKind::ChannelsDomains,
    BackendKind::ActixDomains,
];

#[test]
fn a_panicking_worker_stops_the_run_with_its_name() {
    for kind in IN_PROCESS {
        if kind == BackendKind::Seq {
            continue; // the sequential backend has no worker to catch a panic for
        }
        fault_stops_the_run(kind, FaultKind::Panic, Phase::ForcesIntegration);
    }
}

#[test]
fn a_non_finite_value_stops_the_run_with_its_particle() {
    for kind in IN_PROCESS {
        fault_stops_the_run(kind, FaultKind::NotANumber, Phase::DensityPressure);
        fault_stops_the_run(kind, FaultKind::NotANumber, Phase::ForcesIntegration);
    }
}

#[test]
fn a_density_below_zero_stops_the_run_with_its_particle() {
    // Finite, so no finiteness test catches it; the run must not go on to divide by it.
    for kind in IN_PROCESS {
        fault_stops_the_run(kind, FaultKind::Negated, Phase::DensityPressure);
    }
}

/// The saved final state of `steps` steps of 1000 particles of `kind` with `kernel` (its own
/// support) and `solver`.
fn kernel_state(
    kernel: sph2d::kernel::KernelKind,
    solver: sph2d::solver::SolverKind,
    config: &BackendConfig,
    steps: u64,
) -> Vec<u8> {
    let overrides = sph2d::config::PhysicsOverrides {
        kernel: Some(kernel),
        ..Default::default()
    };
    formulation_state(ScenarioKind::DamBreak, overrides, solver, config, steps).0
}

/// The saved final state and every step's sensor readings of `steps` steps of 1000 particles
/// of `kind` with `overrides` and `solver`.
fn formulation_state(
    kind: ScenarioKind,
    overrides: sph2d::config::PhysicsOverrides,
    solver: sph2d::solver::SolverKind,
    config: &BackendConfig,
    steps: u64,
) -> (Vec<u8>, Vec<f64>) {
    let physics = overrides.apply(kind.physics_for(solver));
    let setup = sph2d::scenario::build(kind, sph2d::scenario::Resolution::Particles(1000), physics)
        .unwrap();
    let mut sim = Simulation::new(&setup, config, None).unwrap();
    let mut readings = Vec::new();
    for _ in 0..steps {
        sim.step().unwrap();
        readings.extend(sim.sensor_readings_pa());
    }
    (common::state_bytes(&sim), readings)
}

/// The engines every formulation is checked on beside the sequential one.
fn every_engine() -> Vec<BackendConfig> {
    let mut configs = vec![
        config(BackendKind::Rayon, 3, Some(13), SnapshotMode::Arc),
        config(BackendKind::Actix, 2, Some(5), SnapshotMode::Copy),
        config(BackendKind::Channels, 3, None, SnapshotMode::Arc),
    ];
    for kind in [BackendKind::ChannelsDomains, BackendKind::ActixDomains] {
        configs.push(config(kind, 3, None, SnapshotMode::Arc));
    }
    // More domains than threads.
    configs.push(BackendConfig {
        domains: Some(5),
        ..config(BackendKind::ChannelsDomains, 2, None, SnapshotMode::Arc)
    });
    configs
}

#[test]
fn the_engineering_formulation_gives_the_same_bits_and_sensor_readings_on_every_engine() {
    use sph2d::solver::{SolverKind, viscosity::ViscosityModel, wall_pass::WallPressure};
    // WCSPH with Adami's wall pass in Lobovský's tank (free slip, and sensors that read the
    // wall pass's pressures) and in the dam break (no slip: the wall pass's velocities);
    // DFSPH, which keeps its own walls, with Monaghan's viscosity in both.
    let cases = [
        (
            ScenarioKind::Lobovsky,
            SolverKind::Wcsph,
            WallPressure::Adami,
        ),
        (
            ScenarioKind::DamBreak,
            SolverKind::Wcsph,
            WallPressure::Adami,
        ),
        (
            ScenarioKind::Lobovsky,
            SolverKind::Dfsph,
            WallPressure::PerPair,
        ),
        (
            ScenarioKind::DamBreak,
            SolverKind::Dfsph,
            WallPressure::PerPair,
        ),
    ];
    for (kind, solver, wall_pressure) in cases {
        let overrides = || sph2d::config::PhysicsOverrides {
            kernel: Some(sph2d::kernel::KernelKind::WendlandC2),
            viscosity: Some(ViscosityModel::Artificial),
            wall_pressure: Some(wall_pressure),
            ..Default::default()
        };
        // Lobovský's front reaches the sensors at about 0.42 s: WCSPH's step 3204 at 1000
        // particles, DFSPH's in fewer.
        let steps = match (kind, solver) {
            (ScenarioKind::Lobovsky, SolverKind::Wcsph) => 3400,
            (ScenarioKind::Lobovsky, SolverKind::Dfsph) => 500,
            _ => 150,
        };
        let state = |c: &BackendConfig| formulation_state(kind, overrides(), solver, c, steps);
        let reference = state(&common::seq());
        if kind == ScenarioKind::Lobovsky {
            assert!(
                reference.1.iter().any(|&p| p > 0.0),
                "{solver}: the sensors read nothing in {steps} steps"
            );
        }
        for c in every_engine() {
            assert!(
                state(&c) == reference,
                "{kind:?} {solver}: {c:?} differs from the sequential backend"
            );
        }
    }
}

#[test]
fn every_kernel_gives_the_same_bits_on_every_backend_with_both_solvers() {
    use sph2d::kernel::KernelKind;
    use sph2d::solver::SolverKind;
    for kernel in [KernelKind::WendlandC2, KernelKind::CubicSpline] {
        for solver in SolverKind::ALL {
            let reference = kernel_state(kernel, solver, &common::seq(), 60);
            for c in every_engine() {
                assert!(
                    kernel_state(kernel, solver, &c, 60) == reference,
                    "{kernel} {solver}: {c:?} differs from the sequential backend"
                );
            }
        }
    }
}

/// FNV-1a, 64 bits: a fingerprint of a file's bytes.
fn fingerprint(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325, |h, &b| {
        (h ^ b as u64).wrapping_mul(0x0100_0000_01b3)
    })
}

#[test]
fn the_seeds_options_compute_its_bits_as_before_the_kernel_became_a_choice() {
    // The fingerprints of state files written by the build before kernels were a choice
    // (f80eb0c), when the seed's formulation was the default: its options reproduce it. The
    // files as state format 3 writes them (its version, and the records less version 2's
    // wall-contact count: the particles' bytes are those of f80eb0c, checked with its files).
    let d = tempfile::tempdir().unwrap();
    let state = d.path().join("s.state");
    let out = d.path().join("o");
    let s = |p: &std::path::Path| p.to_str().unwrap().to_string();
    let base = [
        "run",
        "--particles",
        "2000",
        "--backend",
        "seq",
        "--quiet",
        "--kernel",
        "muller",
        "--viscosity",
        "laplacian",
        "--wall-contact",
        "surface",
    ];
    for (extra, expected) in [
        (
            vec!["--steps", "400", "--wall-pressure", "per-pair"],
            0x5af5_12bf_710d_8c0b_u64,
        ),
        (
            vec![
                "--steps",
                "300",
                "--solver",
                "dfsph",
                "--step-control",
                "cfl",
                "--density-max-error",
                "off",
            ],
            0x680f_37f6_c15d_f91f,
        ),
        (
            vec![
                "--steps",
                "300",
                "--density-diffusion",
                "antuono",
                "--wall-pressure",
                "per-pair",
            ],
            0xbc46_47ad_d0a2_25e6,
        ),
        (
            vec![
                "--steps",
                "400",
                "--scenario",
                "lobovsky",
                "--wall-pressure",
                "per-pair",
                "--out",
                &s(&out),
            ],
            0x4a74_90c9_8b82_5c12,
        ),
    ] {
        let _ = std::fs::remove_dir_all(&out);
        common::ok(&[&base[..], &extra, &["--save-state", &s(&state)]].concat());
        let got = fingerprint(&std::fs::read(&state).unwrap());
        assert_eq!(got, expected, "{extra:?}: {got:#x}");
    }
    // The seed's sensors read the load alone: its columns of the file, as they were written.
    let text = std::fs::read_to_string(out.join("sensors.csv")).unwrap();
    let header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
    let mut loads = String::new();
    for line in text.lines() {
        let kept: Vec<&str> = line
            .split(',')
            .zip(&header)
            .filter(|(_, column)| !column.contains("_probe_"))
            .map(|(value, _)| value)
            .collect();
        loads += &(kept.join(",") + "\n");
    }
    assert!(header.len() > 3 + 8, "the preset's probes are written too");
    let sensors = fingerprint(loads.as_bytes());
    assert_eq!(
        sensors, 0x8404_3548_541a_5460,
        "lobovsky's sensors.csv: {sensors:#x}"
    );
}

#[test]
fn a_run_with_another_formulation_resumes_with_it_bit_for_bit_on_another_backend() {
    let kernel = ["--kernel", "wendland-c2"];
    let adami = [
        "--kernel",
        "wendland-c2",
        "--viscosity",
        "artificial",
        "--wall-pressure",
        "adami",
    ];
    let surface = ["--wall-contact", "surface"];
    for (formulation, key, value) in [
        (&kernel[..], "kernel", "wendland-c2"),
        (&adami[..], "wall_pressure", "adami"),
        (&surface[..], "wall_contact", "surface"),
    ] {
        resumes_bit_for_bit(formulation, key, value);
    }
}

/// A run with `formulation` (which its run.json gives as `key` = `value`) cut at a checkpoint
/// and resumed on the domains ends with the bits of the whole run on one thread.
fn resumes_bit_for_bit(formulation: &[&str], key: &str, value: &str) {
    let d = tempfile::tempdir().unwrap();
    let p = |name: &str| d.path().join(name).to_str().unwrap().to_string();
    let run = ["run", "--particles", "500", "--quiet", "--backend", "seq"];
    let whole = ["--steps", "120", "--save-state", &p("whole.state")];
    common::ok(&[&run[..], formulation, &whole].concat());
    let parts = ["--out", &p("o"), "--checkpoint-every", "0.0005"];
    common::ok(&[&run[..], formulation, &parts, &["--steps", "60"]].concat());
    let info: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.path().join("o/run.json")).unwrap())
            .unwrap();
    assert_eq!(info[key], value);
    let mut checkpoints: Vec<_> = std::fs::read_dir(d.path().join("o/checkpoints"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    checkpoints.sort();
    let last = checkpoints.pop().unwrap();
    common::ok(&[
        "resume",
        last.to_str().unwrap(),
        "--steps",
        "120",
        "--backend",
        "channels-domains",
        "--workers",
        "3",
        "--quiet",
        "--save-state",
        &p("resumed.state"),
    ]);
    assert!(
        std::fs::read(p("resumed.state")).unwrap() == std::fs::read(p("whole.state")).unwrap(),
        "{formulation:?}: the resumed run differs from the whole one"
    );
}
