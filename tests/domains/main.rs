//! The domain backends: the same bits as every other backend on every scenario, however many
//! domains, across checkpoints; and the limits they refuse by name.
#[path = "../common.rs"]
mod common;
mod failures;

use sph2d::backend::{BackendConfig, BackendKind, SnapshotMode};
use sph2d::scenario::ScenarioKind;
use sph2d::sim::Simulation;
use std::process::Command;
use std::time::{Duration, Instant};

/// The particles' saved records, in their order: compared as bytes, so that −0.0 and +0.0 (equal
/// as floats) or two NaNs (never equal) are told apart as the state files tell them.
fn bytes(particles: &[sph2d::Particle]) -> Vec<u8> {
    particles
        .iter()
        .flat_map(sph2d::io::state::encode)
        .collect()
}

fn final_state(kind: ScenarioKind, config: &BackendConfig, steps: u64) -> Vec<u8> {
    state_after(&common::setup(kind, 1500), config, steps)
}

/// The particles' records after `steps` steps of `setup` on `config`.
fn state_after(setup: &sph2d::scenario::Setup, config: &BackendConfig, steps: u64) -> Vec<u8> {
    let mut sim = Simulation::new(setup, config, None).unwrap();
    for _ in 0..steps {
        sim.step().unwrap();
    }
    records(&sim)
}

fn domains(kind: BackendKind, workers: usize) -> BackendConfig {
    BackendConfig {
        kind,
        workers,
        batches: None,
        snapshot: SnapshotMode::Arc,
        domains: None,
    }
}

#[test]
fn every_scenario_gives_the_same_bits_on_any_number_of_domains() {
    for scenario in [
        ScenarioKind::DamBreak,
        ScenarioKind::Hydrostatic,
        ScenarioKind::Drop,
    ] {
        let reference = final_state(scenario, &common::seq(), 300);
        for kind in [BackendKind::ChannelsDomains, BackendKind::ActixDomains] {
            for workers in [2, 3, 5, 7] {
                let got = final_state(scenario, &domains(kind, workers), 300);
                assert!(
                    got == reference,
                    "{scenario:?} on {kind:?} with {workers} domains differs from seq"
                );
            }
        }
    }
}

#[test]
fn a_domain_per_column_and_empty_domains_still_agree() {
    // The hydrostatic tank at 60 particles has few columns: as many domains as columns of cells
    // beside the water (one column each), and domains over air only.
    let setup = common::setup(ScenarioKind::Hydrostatic, 60);
    let columns = setup.world.boundary.grid.all_columns();
    let mut reference = Simulation::new(&setup, &common::seq(), None).unwrap();
    let mut narrow = Simulation::new(
        &setup,
        &domains(BackendKind::ChannelsDomains, columns),
        None,
    )
    .unwrap();
    for _ in 0..200 {
        reference.step().unwrap();
        narrow.step().unwrap();
    }
    assert!(records(&narrow) == records(&reference));
    // One more domain than columns, asked for, is refused by name.
    let too_many = Simulation::new(
        &setup,
        &domains_on(BackendKind::ChannelsDomains, 2, columns + 1),
        None,
    );
    let e = too_many.err().expect("refused").to_string();
    assert!(e.contains(&format!("at most {columns} domains")), "{e}");
    // More workers than columns, with the domains left to their default, run a domain a column
    // (a small tank on a many-core machine is not refused).
    let many_cores = Simulation::new(
        &setup,
        &domains(BackendKind::ChannelsDomains, columns + 3),
        None,
    )
    .unwrap();
    assert_eq!(many_cores.domains().unwrap().partition().domains(), columns);
}

#[test]
fn a_checkpoint_of_the_domains_resumes_on_any_backend_to_the_same_bits() {
    resumes_on_any_backend_to_the_same_bits(&[]);
    // Antuono's gradient is not in the checkpoint: the step that resumes computes it first.
    resumes_on_any_backend_to_the_same_bits(&["--density-diffusion", "antuono"]);
}

/// A run with `options` checkpointed on the domains, resumed on three backends: seq's bytes.
fn resumes_on_any_backend_to_the_same_bits(options: &[&str]) {
    let d = tempfile::tempdir().unwrap();
    let p = |name: &str| d.path().join(name).to_str().unwrap().to_string();
    let sph2d = |args: &[&str]| {
        let o = Command::new(env!("CARGO_BIN_EXE_sph2d"))
            .args(args)
            .output()
            .unwrap();
        assert!(
            o.status.success(),
            "{args:?}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
    };
    let common = [
        &["run", "--particles", "800", "--steps", "240", "-q"][..],
        options,
    ]
    .concat();
    sph2d(
        &[
            &common[..],
            &["--backend", "seq", "--save-state", &p("seq.state")],
        ]
        .concat(),
    );
    sph2d(
        &[
            &common[..],
            &[
                "--backend",
                "channels-domains",
                "--workers",
                "3",
                "--out",
                &p("o"),
                "--checkpoint-every",
                "0.005",
            ],
        ]
        .concat(),
    );
    let mut checkpoints: Vec<_> = std::fs::read_dir(d.path().join("o/checkpoints"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    checkpoints.sort();
    for (backend, workers) in [("seq", "1"), ("actix-domains", "2"), ("rayon", "2")] {
        let out = p(&format!("r-{backend}"));
        let state = p(&format!("{backend}.state"));
        sph2d(&[
            "resume",
            checkpoints[0].to_str().unwrap(),
            "-q",
            "--backend",
            backend,
            "--workers",
            workers,
            "--out",
            &out,
            "--save-state",
            &state,
        ]);
        assert!(
            std::fs::read(&state).unwrap() == std::fs::read(p("seq.state")).unwrap(),
            "resumed on {backend}"
        );
    }
}

#[test]
fn rebalancing_moves_the_slabs_and_changes_no_bit() {
    let setup = common::setup(ScenarioKind::DamBreak, 1200);
    let mut reference = Simulation::new(&setup, &common::seq(), None).unwrap();
    let config = domains(BackendKind::ChannelsDomains, 3);
    let mut on = Simulation::new(&setup, &config, None).unwrap();
    let mut off = Simulation::new(&setup, &config, None).unwrap();
    off.domains_mut().unwrap().rebalancing = false;
    // The column spreads out along the floor: the slabs drawn for it at rest go out of balance
    // (by 3,000 steps: Wendland's wider columns redraw later than Müller's at 1,500).
    for _ in 0..3000 {
        reference.step().unwrap();
        on.step().unwrap();
        off.step().unwrap();
    }
    assert!(
        on.domains_mut().unwrap().rebalances > 0,
        "the slabs were redrawn"
    );
    assert_eq!(off.domains_mut().unwrap().rebalances, 0);
    let expected = records(&reference);
    assert!(records(&on) == expected, "rebalanced run differs");
    assert!(records(&off) == expected, "unbalanced run differs");
}

#[test]
fn a_domain_run_reports_how_evenly_the_domains_computed() {
    let o = common::sph2d(&[
        "run",
        "--backend",
        "channels-domains",
        "--workers",
        "2",
        "--domains",
        "3",
        "--particles",
        "3000",
        "--steps",
        "600",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let stdout = String::from_utf8_lossy(&o.stdout);
    let line = stdout
        .lines()
        .find(|l| l.starts_with("the domains' computing over the run: busiest "))
        .unwrap_or_else(|| panic!("no balance line in {stdout}"));
    let ratio: f64 = line
        .rsplit_once('(')
        .and_then(|(_, r)| r.strip_suffix("× the mean)"))
        .and_then(|r| r.parse().ok())
        .unwrap_or_else(|| panic!("{line}"));
    // "busiest B s, mean M s (R× the mean)": R is B/M as printed (to the rounding of the
    // figures), and the busiest of three is at least the mean.
    let seconds = |label: &str| -> f64 {
        let at = line.find(label).unwrap_or_else(|| panic!("{line}")) + label.len();
        line[at..].split(' ').next().unwrap().parse().unwrap()
    };
    let (busiest, mean) = (seconds("busiest "), seconds("mean "));
    assert!(mean > 0.0 && busiest >= mean, "{line}");
    let rounding = 0.005 / mean * (1.0 + busiest / mean) + 0.005;
    assert!(
        (busiest / mean - ratio).abs() <= rounding && ratio >= 1.0,
        "{line}: {busiest} / {mean} = {}",
        busiest / mean
    );
}

#[test]
fn the_domains_tallies_and_gathers_match_the_whole_snapshot_from_the_first_step_on() {
    // The series' measurements come from tallies the domains make of their own particles, and
    // the outputs from their particles gathered row by row: both must have seq's bits, before
    // the first step (every backend gives the particles in the grid's order from the start) and
    // after, with slabs of any width.
    let setup = common::setup(ScenarioKind::DamBreak, 1500);
    let mut seq = Simulation::new(&setup, &common::seq(), None).unwrap();
    let mut runs: Vec<Simulation> = [2, 3, 7]
        .into_iter()
        .map(|w| Simulation::new(&setup, &domains(BackendKind::ChannelsDomains, w), None).unwrap())
        .collect();
    for step in 0..120 {
        if step % 40 == 0 {
            let expected = seq.diagnostics().unwrap();
            assert!(expected.kinetic_energy_j > 0.0 || step == 0);
            for sim in &runs {
                assert_eq!(sim.diagnostics().unwrap(), expected, "step {step}");
                assert!(
                    bytes(sim.particles().unwrap()) == bytes(seq.particles().unwrap()),
                    "step {step}"
                );
                // Measured on the gathered particles: the same bits as the tally.
                assert_eq!(sim.diagnostics().unwrap(), expected, "step {step}");
            }
        }
        seq.step().unwrap();
        for sim in &mut runs {
            sim.step().unwrap();
        }
    }
}

fn domains_on(kind: BackendKind, workers: usize, domains: usize) -> BackendConfig {
    BackendConfig {
        domains: Some(domains),
        ..self::domains(kind, workers)
    }
}

#[test]
fn more_domains_than_threads_give_the_same_bits() {
    let setup = common::setup(ScenarioKind::DamBreak, 1500);
    let columns = setup.world.boundary.grid.all_columns();
    let reference = final_state(ScenarioKind::DamBreak, &common::seq(), 200);
    for kind in [BackendKind::ChannelsDomains, BackendKind::ActixDomains] {
        for domains in [5, columns] {
            let got = final_state(ScenarioKind::DamBreak, &domains_on(kind, 2, domains), 200);
            assert!(
                got == reference,
                "{kind:?}: {domains} domains on 2 threads differ"
            );
        }
    }
}

/// Every particle's saved record, in id order: the bytes `--save-state` writes.
fn records(sim: &Simulation) -> Vec<u8> {
    bytes(&sim.particles_by_id().unwrap())
}

#[test]
fn a_long_run_with_heavy_slab_crossing_gives_the_same_bytes_redrawn_on_the_live_mesh() {
    // 2,400 steps of the dam break: the front runs across the tank and particles cross every
    // slab boundary many times; the slabs are redrawn as the column spreads.
    let setup = common::setup(ScenarioKind::DamBreak, 600);
    let mut reference = Simulation::new(&setup, &common::seq(), None).unwrap();
    let mut runs: Vec<(String, Simulation)> = [
        (BackendKind::ChannelsDomains, 2),
        (BackendKind::ChannelsDomains, 3),
        (BackendKind::ChannelsDomains, 7),
        (BackendKind::ActixDomains, 3),
    ]
    .into_iter()
    .map(|(kind, d)| {
        let sim = Simulation::new(&setup, &domains_on(kind, 2, d), None).unwrap();
        (format!("{kind:?} on {d} domains"), sim)
    })
    .collect();
    let front = |sim: &Simulation| sim.diagnostics().unwrap().front_x_m;
    let start_front = front(&reference);
    let mut first_slabs: Vec<_> = runs
        .iter()
        .map(|(_, s)| s.domains().unwrap().partition().clone())
        .collect();
    for _ in 0..2400 {
        reference.step().unwrap();
        for (_, sim) in &mut runs {
            sim.step().unwrap();
        }
    }
    let width = setup.world.boundary.grid.all_columns() as f32;
    assert!(
        front(&reference) > 2.0 * start_front,
        "the front moved: {} -> {} m (of {width} columns)",
        start_front,
        front(&reference)
    );
    let expected = records(&reference);
    for ((name, sim), first) in runs.iter().zip(&mut first_slabs) {
        let domains = sim.domains().unwrap();
        assert!(domains.rebalances > 0, "{name}: never redrawn");
        assert_ne!(domains.partition(), first, "{name}: the slabs moved");
        assert!(records(sim) == expected, "{name} differs from seq");
    }
}

#[test]
fn rebalancing_on_actix_domains_changes_no_bit() {
    let setup = common::setup(ScenarioKind::DamBreak, 1200);
    let mut reference = Simulation::new(&setup, &common::seq(), None).unwrap();
    let mut on = Simulation::new(&setup, &domains(BackendKind::ActixDomains, 3), None).unwrap();
    for _ in 0..3000 {
        reference.step().unwrap();
        on.step().unwrap();
    }
    assert!(
        on.domains().unwrap().rebalances > 0,
        "the slabs were redrawn"
    );
    assert!(
        records(&on) == records(&reference),
        "rebalanced run differs"
    );
}

#[test]
fn a_looping_program_runs_the_same_iterations_and_bits_on_every_engine() {
    use sph2d::program::{Fields, Pass, Program, Reduce, Stage, Until};
    use sph2d::solver::Phase;
    // The density pass repeated: it reads only positions, so the loop changes no bit of the
    // step, but each iteration is a halo refresh and a global reduction on the domains.
    let density = Pass {
        phase: Phase::DensityPressure,
        reads: Fields::MOTION,
        publishes: Fields::DENSITY.union(Fields::PRESSURE),
        reduce: Reduce::Compression,
    };
    let setup = common::setup(ScenarioKind::DamBreak, 1000);
    // The world's own step after its density pass: the wall pass and the forces.
    let after_density = Program::for_world(&setup.world).stages()[1..].to_vec();
    let program = |until| {
        let looped = Stage::Loop {
            body: vec![density, density],
            min: 2,
            max: 4,
            until,
        };
        Program::new([vec![looped], after_density.clone()].concat()).unwrap()
    };
    let wcsph = {
        let mut sim = Simulation::new(&setup, &common::seq(), None).unwrap();
        for _ in 0..50 {
            sim.step().unwrap();
        }
        records(&sim)
    };
    for (until, iterations) in [(Until::Never, 4), (Until::mean_error_at_most(1.0), 2)] {
        for config in [
            common::seq(),
            domains(BackendKind::Rayon, 2),
            domains(BackendKind::ChannelsDomains, 3),
            domains_on(BackendKind::ActixDomains, 2, 5),
        ] {
            let mut sim = Simulation::with_program(
                &setup,
                &config,
                None,
                setup.particles.clone(),
                program(until),
            )
            .unwrap();
            for _ in 0..50 {
                sim.step().unwrap();
            }
            assert_eq!(
                sim.counters().segments,
                50 * (iterations + 1),
                "{config:?} {until:?}"
            );
            assert!(records(&sim) == wcsph, "{config:?} {until:?}");
        }
    }
}

#[test]
fn run_json_and_the_summary_say_how_many_threads_and_domains_ran() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("o");
    let o = common::sph2d(&[
        "run",
        "--backend",
        "channels-domains",
        "--workers",
        "3",
        "--domains",
        "2",
        "--particles",
        "300",
        "--steps",
        "5",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(
        stdout.contains("channels-domains (2 workers, 2 domains)"),
        "{stdout}"
    );
    let info: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("run.json")).unwrap()).unwrap();
    assert_eq!(
        info["workers"], 2,
        "3 asked, but no more threads than domains start"
    );
    assert_eq!(info["domains"], 2);
    assert!(info["batches"].is_null(), "{}", info["batches"]);
}

/// Mirrored walls read each wall particle's side from the shared frame: the same bits on every
/// engine, both solvers.
#[test]
fn mirrored_walls_give_the_same_bits_on_every_backend() {
    use sph2d::solver::SolverKind;
    for (solver, steps) in [(SolverKind::Wcsph, 200), (SolverKind::Dfsph, 40)] {
        let kind = ScenarioKind::DamBreak;
        let physics = sph2d::scenario::Physics {
            walls: sph2d::scenario::WallSlip::Mirror,
            ..kind.physics_for(solver)
        };
        let setup =
            sph2d::scenario::build(kind, sph2d::scenario::Resolution::Particles(1500), physics)
                .unwrap();
        let reference = state_after(&setup, &common::seq(), steps);
        every_engine_ends_on(&reference, &setup, steps, &format!("{solver:?}"));
    }
}

/// Asserts that `steps` steps of `setup` end on `reference`'s bytes on a batch backend of each
/// kind and on the domains (2 and 5 of them, threads and actors).
fn every_engine_ends_on(reference: &[u8], setup: &sph2d::scenario::Setup, steps: u64, what: &str) {
    for config in [
        domains(BackendKind::Rayon, 3),
        domains(BackendKind::Actix, 2),
        domains(BackendKind::ActixSync, 2),
        domains(BackendKind::Channels, 3),
        domains(BackendKind::ChannelsDomains, 2),
        domains_on(BackendKind::ChannelsDomains, 2, 5),
        domains(BackendKind::ActixDomains, 3),
    ] {
        assert!(
            state_after(setup, &config, steps) == reference,
            "{what} on {config:?}"
        );
    }
}

/// Antuono's diffusion adds a pass whose density gradients the density pass reads of the
/// neighbours (the halos carry them on the domains): the same bits on every engine, and not
/// those of Molteni's term without the gradient, nor of Fourtakas's fixed one.
#[test]
fn antuonos_diffusion_gives_the_same_bits_on_every_backend() {
    use sph2d::scenario::DensityDiffusion;
    let kind = ScenarioKind::DamBreak;
    let with = |density_diffusion| {
        let physics = sph2d::scenario::Physics {
            density_diffusion,
            ..kind.physics()
        };
        sph2d::scenario::build(kind, sph2d::scenario::Resolution::Particles(1500), physics).unwrap()
    };
    let steps = 200;
    let setup = with(DensityDiffusion::Antuono);
    let reference = state_after(&setup, &common::seq(), steps);
    for other in [DensityDiffusion::Molteni, DensityDiffusion::Fourtakas] {
        assert!(state_after(&with(other), &common::seq(), steps) != reference);
    }
    every_engine_ends_on(&reference, &setup, steps, "Antuono's diffusion");
}
