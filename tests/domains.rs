//! The domain backends: the same bits as every other backend on every scenario, however many
//! domains, across checkpoints; and the limits they refuse by name.
mod common;

use sph2d::backend::{BackendConfig, BackendKind, SnapshotMode};
use sph2d::scenario::ScenarioKind;
use sph2d::sim::Simulation;
use std::process::Command;

fn final_state(kind: ScenarioKind, config: &BackendConfig, steps: u64) -> Vec<sph2d::Particle> {
    let setup = common::setup(kind, 1500);
    let mut sim = Simulation::new(&setup, config, None).unwrap();
    for _ in 0..steps {
        sim.step().unwrap();
    }
    sim.particles_by_id().unwrap()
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
    assert!(narrow.particles_by_id().unwrap() == reference.particles_by_id().unwrap());
    // One more domain than columns is refused by name.
    let too_many = Simulation::new(
        &setup,
        &domains(BackendKind::ChannelsDomains, columns + 1),
        None,
    );
    let e = too_many.err().expect("refused").to_string();
    assert!(e.contains(&format!("at most {columns} domains")), "{e}");
}

#[test]
fn a_checkpoint_of_the_domains_resumes_on_any_backend_to_the_same_bits() {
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
    let common = ["run", "--particles", "800", "--steps", "240", "-q"];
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
    // The column spreads out along the floor: the slabs drawn for it at rest go out of balance.
    for _ in 0..1500 {
        reference.step().unwrap();
        on.step().unwrap();
        off.step().unwrap();
    }
    assert!(
        on.domains_mut().unwrap().rebalances > 0,
        "the slabs were redrawn"
    );
    assert_eq!(off.domains_mut().unwrap().rebalances, 0);
    let expected = reference.particles_by_id().unwrap();
    assert!(
        on.particles_by_id().unwrap() == expected,
        "rebalanced run differs"
    );
    assert!(
        off.particles_by_id().unwrap() == expected,
        "unbalanced run differs"
    );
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
        "800",
        "--steps",
        "150",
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
    // The busiest of three is at least the mean, and no domain did all the work.
    assert!((1.0..3.0).contains(&ratio), "{line}");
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
                    sim.particles().unwrap() == seq.particles().unwrap(),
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
