//! `--trace` writes a Chrome trace: a track per actor, a span per phase per step per batch,
//! and a flow (an arrow) for every message, both ways.
mod common;

use std::collections::HashMap;
use std::process::Command;

#[test]
fn the_trace_has_actor_tracks_phase_spans_and_message_flows() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("trace.json");
    let (steps, workers, batches) = (4, 2, 3);
    let o = Command::new(env!("CARGO_BIN_EXE_sph2d"))
        .args([
            "run",
            "--particles",
            "500",
            "--steps",
            &steps.to_string(),
            "--backend",
            "channels",
        ])
        .args([
            "--workers",
            &workers.to_string(),
            "--batches",
            &batches.to_string(),
            "-q",
        ])
        .args(["--trace", path.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let events: Vec<serde_json::Value> =
        serde_json::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    let names: Vec<&str> = events
        .iter()
        .filter(|e| e["ph"] == "M")
        .filter_map(|e| e["args"]["name"].as_str())
        .collect();
    for w in 0..workers {
        assert!(
            names.contains(&format!("sph2d-worker-{w}").as_str()),
            "{names:?}"
        );
    }
    let count = |name: &str, ph: &str| {
        events
            .iter()
            .filter(|e| e["name"] == name && e["ph"] == ph)
            .count()
    };
    assert_eq!(count("density+pressure", "B"), steps * batches);
    assert_eq!(count("forces+integration", "B"), steps * batches);
    assert_eq!(count("step", "B"), steps);
    // Every message has its arrow out and back: 2 phases × batches × steps messages.
    let messages = 2 * batches * steps;
    let mut flows: HashMap<u64, Vec<&str>> = HashMap::new();
    for e in events.iter().filter(|e| e["cat"] == "message") {
        flows
            .entry(e["id"].as_u64().unwrap())
            .or_default()
            .push(e["ph"].as_str().unwrap());
    }
    assert_eq!(flows.len(), 2 * messages);
    assert!(
        flows
            .values()
            .all(|phases| phases.contains(&"s") && phases.contains(&"f"))
    );
}

#[test]
fn the_domains_have_a_track_each_with_the_passes_of_every_step() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("trace.json");
    common::ok(&[
        "run",
        "-q",
        "--particles",
        "500",
        "--steps",
        "6",
        "--backend",
        "channels-domains",
        "--workers",
        "2",
        "--domains",
        "3",
        "--trace",
        path.to_str().unwrap(),
    ]);
    common::assert_domain_tracks(&path, 3, 6, &common::WCSPH_PASSES);
}

/// A trace that cannot be written (here a file-size limit, as a full disk would) is said in one
/// line naming the file and its cause, not a panic of the recorder's thread, and leaves no
/// temporary file; the run's own outputs are whole.
#[test]
fn a_trace_that_cannot_be_written_is_named_with_its_cause() {
    let dir = tempfile::tempdir().unwrap();
    // 50 KB takes the series but not the trace.
    let line = common::run_failing_to_write(
        dir.path(),
        50,
        &[
            "--particles",
            "300",
            "--steps",
            "100",
            "--trace",
            "t.json",
            "--out",
            "o",
        ],
    );
    assert!(
        line.starts_with("sph2d: error: cannot write ")
            && line.contains("t.json")
            && line.contains("os error 27"),
        "{line}"
    );
    assert_eq!(
        common::names_in(dir.path()),
        ["o"],
        "only the run's folder is left"
    );
    let info: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("o/run.json")).unwrap())
            .unwrap();
    assert_eq!(info["summary"]["steps"], 100);
    // The run's steps are whole, but not all it was asked to write: run.json says so.
    assert_eq!(info["status"], "failed", "{info}");
    assert!(
        info["error"].as_str().is_some_and(|e| e.contains("t.json")),
        "{info}"
    );
}
