//! Criterion benches: the phase functions alone, and whole steps per backend, so a regression
//! in the kernels shows apart from one in the messaging.
//!
//! `cargo bench --bench step` (all), or e.g. `cargo bench --bench step -- 'step/seq'`.

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use sph2d::backend::{BackendConfig, BackendKind, SnapshotMode};
use sph2d::scenario::{self, Resolution, ScenarioKind};
use sph2d::sim::Simulation;
use sph2d::solver::{Phase, Snapshot, StepContext};
use std::time::Duration;

/// A dam break warmed up for 400 steps, so the column is collapsing and the particles are off
/// their lattice: on the lattice every neighbour test repeats the same pattern, which flatters any
/// code that branches on it.
fn warm(particles: u64, config: &BackendConfig) -> Simulation {
    let kind = ScenarioKind::DamBreak;
    let setup = scenario::build(kind, Resolution::Particles(particles), kind.physics()).unwrap();
    let mut sim = Simulation::new(&setup, config, None).unwrap();
    for _ in 0..400 {
        sim.step().unwrap();
    }
    sim
}

fn config(kind: BackendKind, workers: usize, snapshot: SnapshotMode) -> BackendConfig {
    BackendConfig {
        kind,
        workers,
        batches: None,
        snapshot,
        domains: None,
    }
}

fn steps(c: &mut Criterion) {
    let mut group = c.benchmark_group("step");
    group
        .sample_size(10)
        .measurement_time(Duration::from_secs(4))
        .warm_up_time(Duration::from_secs(1));
    let backends = [
        ("seq", config(BackendKind::Seq, 1, SnapshotMode::Arc)),
        ("rayon-2", config(BackendKind::Rayon, 2, SnapshotMode::Arc)),
        ("actix-2", config(BackendKind::Actix, 2, SnapshotMode::Arc)),
        (
            "channels-2",
            config(BackendKind::Channels, 2, SnapshotMode::Arc),
        ),
        (
            "actix-2-copy",
            config(BackendKind::Actix, 2, SnapshotMode::Copy),
        ),
    ];
    for particles in [400u64, 1_000, 10_000, 100_000] {
        for (name, cfg) in &backends {
            let mut sim = warm(particles, cfg);
            group.throughput(Throughput::Elements(sim.fluid_particles() as u64));
            group.bench_function(BenchmarkId::new(*name, particles), |b| {
                b.iter(|| sim.step().unwrap())
            });
        }
    }
    group.finish();
}

/// The two phase functions alone, on one thread, against a snapshot of a warmed-up dam break.
fn phases(c: &mut Criterion) {
    let mut group = c.benchmark_group("phase");
    group
        .sample_size(10)
        .measurement_time(Duration::from_secs(3))
        .warm_up_time(Duration::from_secs(1));
    for particles in [1_000u64, 10_000, 100_000] {
        let sim = warm(particles, &config(BackendKind::Seq, 1, SnapshotMode::Arc));
        let world = sim.world();
        let mut grid = world.boundary.grid.clone();
        let mut sorted = Vec::new();
        grid.sort(
            &[sim.particles().unwrap()],
            |p| p.position_m,
            |p| p.id,
            |_, _| {},
            &mut sorted,
        );
        let snapshot = Snapshot::new(sorted, grid);
        let ctx = StepContext {
            step: 400,
            dt_s: sim.last_dt_s(),
        };
        let mut out = snapshot.particles.clone();
        group.throughput(Throughput::Elements(out.len() as u64));
        for (name, phase) in [
            ("density", Phase::DensityPressure),
            ("forces", Phase::ForcesIntegration),
        ] {
            group.bench_function(BenchmarkId::new(name, particles), |b| {
                b.iter(|| {
                    let mut tally = sph2d::solver::PhaseTally::default();
                    sph2d::solver::run_phase(phase, &mut out, 0, &snapshot, world, ctx, &mut tally)
                        .unwrap()
                })
            });
        }
    }
    group.finish();
}

/// The sensors' share of a step: the lobovsky tank's four sensors tallied over its particles,
/// beside a whole step of it, in one run, at the first impact (T = 2.5), when the most water
/// loads their faces.
fn sensors(c: &mut Criterion) {
    let mut group = c.benchmark_group("sensors");
    group
        .sample_size(20)
        .measurement_time(Duration::from_secs(4))
        .warm_up_time(Duration::from_secs(1));
    let kind = ScenarioKind::Lobovsky;
    let setup = scenario::build(kind, Resolution::Particles(10_000), kind.physics()).unwrap();
    let seq = config(BackendKind::Seq, 1, SnapshotMode::Arc);
    let mut sim = Simulation::new(&setup, &seq, None).unwrap();
    let impact_s = 2.5 * (0.3f64 / 9.81).sqrt();
    while sim.time_s() < impact_s {
        sim.step().unwrap();
    }
    let particles = sim.particles().unwrap().to_vec();
    let world = sim.world().clone();
    group.bench_function("tally-4-sensors-10k", |b| {
        b.iter(|| {
            let mut sums = sph2d::sensor::SensorSums::default();
            // No wall pass's values: under the preset's Adami walls the loads are not tallied,
            // so this measures the probes and the box test (`probes` below measures both).
            let walls = Default::default();
            sph2d::solver::add_sensor_loads(
                &mut sums,
                std::hint::black_box(&particles),
                &walls,
                &world,
            );
            sums
        })
    });
    group.bench_function("step-10k", |b| b.iter(|| sim.step().unwrap()));
    group.finish();
}

/// The probes' share of a step at 100,352 particles: four sensors on the wall behind the
/// lobovsky column (wet from the start, so every face has water), tallied with probes of 10
/// points and without, beside a whole step; the wall pass's values from the same particles.
fn probes(c: &mut Criterion) {
    let mut group = c.benchmark_group("probes");
    group
        .sample_size(10)
        .measurement_time(Duration::from_secs(6))
        .warm_up_time(Duration::from_secs(1));
    let kind = ScenarioKind::Lobovsky;
    let with = |probe_points: u32| {
        let mut geometry = kind.geometry();
        geometry.sensors = [0.003f32, 0.015, 0.03, 0.08]
            .iter()
            .enumerate()
            .map(|(i, &at_m)| sph2d::sensor::SensorSpec {
                name: format!("L{i}"),
                wall: sph2d::sensor::Wall::Left,
                at_m,
                face_m: 0.0045,
                probe_points,
            })
            .collect();
        scenario::build_with(
            kind,
            geometry,
            Resolution::Particles(100_352),
            kind.physics(),
        )
        .unwrap()
    };
    let (probes, loads) = (with(10), with(0));
    let seq = config(BackendKind::Seq, 1, SnapshotMode::Arc);
    let mut sim = Simulation::new(&probes, &seq, None).unwrap();
    for _ in 0..20 {
        sim.step().unwrap();
    }
    let particles = sim.particles().unwrap().to_vec();
    let mut snapshot = Snapshot::new(particles.clone(), probes.world.boundary.grid.clone());
    snapshot.sort(&mut Vec::new(), |_| {});
    snapshot.refresh_pressure(sph2d::solver::Solve::Density);
    let walls = 0..probes.world.boundary.positions_m.len();
    sph2d::solver::wall_pass::wall_pass(walls, &mut snapshot, &probes.world);
    for (name, world) in [
        ("tally-probes", &probes.world),
        ("tally-loads", &loads.world),
    ] {
        group.bench_function(BenchmarkId::new(name, 100_352), |b| {
            b.iter(|| {
                let mut sums = sph2d::sensor::SensorSums::default();
                let read = std::hint::black_box(&particles);
                sph2d::solver::add_sensor_loads(&mut sums, read, &snapshot.walls, world);
                sums
            })
        });
    }
    group.bench_function(BenchmarkId::new("step", 100_352), |b| {
        b.iter(|| sim.step().unwrap())
    });
    group.finish();
}

criterion_group!(benches, phases, steps, sensors, probes);
criterion_main!(benches);
