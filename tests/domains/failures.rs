//! A domain that fails, falls silent or cannot send its particles: the run fails, naming it, within
//! the deadline.

use super::*;

#[test]
fn a_domain_that_stops_answering_fails_the_run_within_the_deadline_naming_it() {
    use sph2d::solver::{FaultInjection, FaultKind, Phase};
    let setup = common::setup(ScenarioKind::DamBreak, 800);
    for kind in [BackendKind::ChannelsDomains, BackendKind::ActixDomains] {
        let mut sim = Simulation::new(&setup, &domains(kind, 3), None).unwrap();
        let domains = sim.domains_mut().unwrap();
        domains.deadline.floor = Duration::from_millis(300);
        sim.inject_fault(FaultInjection {
            step: 4,
            phase: Phase::DensityPressure,
            particle_id: 0,
            kind: FaultKind::Silent { domain: 1 },
        });
        let start = Instant::now();
        let err = (0..10)
            .find_map(|_| sim.step().err())
            .expect("the silent domain stops the run");
        assert!(
            start.elapsed() < Duration::from_secs(3),
            "{kind:?} took {:?}",
            start.elapsed()
        );
        let message = sph2d::report::chain(&err);
        assert_eq!(err.step, 4, "{message}");
        for part in [
            "step 4",
            "worker 1",
            "domain 1 gave no answer",
            "density+pressure",
        ] {
            assert!(
                message.contains(part),
                "{kind:?}: {part:?} missing from {message}"
            );
        }
        drop(sim); // and every thread is joined
    }
}

#[test]
fn a_silent_domain_is_named_by_its_domain_when_threads_host_several() {
    use sph2d::solver::{FaultInjection, FaultKind, Phase};
    let setup = common::setup(ScenarioKind::DamBreak, 800);
    for kind in [BackendKind::ChannelsDomains, BackendKind::ActixDomains] {
        // Five domains on two threads: domain 3 lives on thread 1.
        let mut sim = Simulation::new(&setup, &domains_on(kind, 2, 5), None).unwrap();
        sim.domains_mut().unwrap().deadline.floor = Duration::from_millis(300);
        sim.inject_fault(FaultInjection {
            step: 4,
            phase: Phase::DensityPressure,
            particle_id: 0,
            kind: FaultKind::Silent { domain: 3 },
        });
        let err = (0..10)
            .find_map(|_| sim.step().err())
            .expect("the silent domain stops the run");
        let message = sph2d::report::chain(&err);
        assert!(
            message.contains("domain 3 gave no answer") && !message.contains("domain 1 gave"),
            "{kind:?}: {message}"
        );
        drop(sim);
    }
}

#[test]
fn a_gather_that_fails_fails_the_run_and_leaves_the_checkpoints_before_it() {
    use sph2d::runner::{OutputSpec, RunError, RunSpec, Runner, Target};
    use sph2d::scenario::Resolution;
    use sph2d::solver::{FaultInjection, FaultKind, Phase};
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("o");
    let kind = ScenarioKind::DamBreak;
    let spec = RunSpec {
        scenario: kind,
        geometry: kind.geometry(),
        physics: kind.physics(),
        resolution: Resolution::Particles(300),
        target: Target::Steps(600),
        fixed_dt_s: None,
        outputs: OutputSpec {
            out: Some(out.clone()),
            every_s: 0.01,
            checkpoint_every_s: Some(0.002),
            ..OutputSpec::default()
        },
    };
    let mut runner =
        Runner::new(spec, domains(BackendKind::ChannelsDomains, 2), &[], false).unwrap();
    runner.sim.inject_fault(FaultInjection {
        step: 300,
        phase: Phase::ForcesIntegration,
        particle_id: 0,
        kind: FaultKind::FailGather { domain: 1 },
    });
    let particles = runner.sim.fluid_particles();
    let checkpoints = |dir: &std::path::Path| -> Vec<std::path::PathBuf> {
        let mut all: Vec<_> = std::fs::read_dir(dir.join("checkpoints"))
            .unwrap()
            .map(|e| e.unwrap().path())
            .collect();
        all.sort();
        all
    };
    let result = runner.run(&|| None, &mut |_, _| {});
    // A failure of the run, not a refusal of bad input: the command line exits 1 on it.
    let error = match result {
        Err(e @ RunError::Step(_)) if !e.is_refusal() => sph2d::report::chain(&e),
        other => panic!("the run went on: {:?}", other.map(|(e, _)| e)),
    };
    assert!(
        error.contains("worker 1") && error.contains("could not be gathered"),
        "{error}"
    );
    let saved = checkpoints(&out);
    assert!(
        !saved.is_empty(),
        "the checkpoints before the failure are kept"
    );
    for path in &saved {
        let c = sph2d::io::checkpoint::read::<sph2d::runner::CheckpointHeader>(path).unwrap();
        assert!(
            c.clock.steps < 300 && c.particles.len() == particles,
            "{path:?}: {} steps",
            c.clock.steps
        );
    }
    let info: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("run.json")).unwrap()).unwrap();
    assert_eq!(info["status"], "failed");
}
