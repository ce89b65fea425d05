//! No thread outlives the run. Alone in its test binary, so no other test's threads interfere.
mod common;

use sph2d::backend::{BackendConfig, BackendKind, SnapshotMode};
use sph2d::scenario::ScenarioKind;
use sph2d::sim::Simulation;

fn threads() -> usize {
    let status = std::fs::read_to_string("/proc/self/status").unwrap();
    let line = status.lines().find(|l| l.starts_with("Threads:")).unwrap();
    line.split_whitespace().nth(1).unwrap().parse().unwrap()
}

#[test]
fn every_worker_thread_is_joined_when_the_run_ends() {
    let setup = common::setup(ScenarioKind::DamBreak, 400);
    let before = threads();
    for kind in [
        BackendKind::Rayon,
        BackendKind::Actix,
        BackendKind::ActixSync,
        BackendKind::Channels,
        BackendKind::ChannelsDomains,
        BackendKind::ActixDomains,
    ] {
        let config = BackendConfig {
            kind,
            workers: 4,
            batches: None,
            snapshot: SnapshotMode::Arc,
            domains: None,
        };
        let mut sim = Simulation::new(&setup, &config, None).unwrap();
        sim.step().unwrap();
        // The domain meshes run on the caller's thread and three of their own.
        let own = if kind.is_domains() { 3 } else { 4 };
        assert!(
            threads() >= before + own,
            "{kind:?} runs on its own threads"
        );
        drop(sim);
        // rayon's pool joins its threads asynchronously after the last reference goes.
        let deadline = std::time::Instant::now() + std::time::Duration::from_secs(2);
        while threads() > before && std::time::Instant::now() < deadline {
            std::thread::sleep(std::time::Duration::from_millis(10));
        }
        assert_eq!(threads(), before, "{kind:?} left threads behind");
    }
}
