//! A user's files are safe: a run owns its folder, nothing refused or resumed damages an earlier
//! run, colliding outputs are refused before anything runs, and run.json says how a run ended.
#[path = "../common.rs"]
mod common;
mod resume;

use common::{ok, sph2d, sph2d_in};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

/// Exit status 2 with `needle` in the one-line message.
fn refused(args: &[&str], needle: &str) -> String {
    let o = sph2d(args);
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
    assert!(err.contains(needle), "{args:?}: {err}");
    assert_eq!(err.trim_end().lines().count(), 1, "{args:?}: {err}");
    err
}

/// Every file below `dir` with its bytes.
fn contents(dir: &Path) -> BTreeMap<PathBuf, Vec<u8>> {
    let mut out = BTreeMap::new();
    let mut stack = vec![dir.to_owned()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                out.insert(p.clone(), Vec::new());
                stack.push(p);
            } else {
                out.insert(p.clone(), std::fs::read(&p).unwrap());
            }
        }
    }
    out
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn checkpoints(dir: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir.join("checkpoints"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    v.sort();
    v
}

fn run_json(dir: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("run.json")).unwrap()).unwrap()
}

const SMALL: [&str; 7] = [
    "run",
    "--particles",
    "300",
    "--backend",
    "seq",
    "-q",
    "--steps",
];

#[test]
fn a_folder_with_another_runs_files_is_refused_unless_overwrite_clears_them() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("o");
    // The earlier run: longer, with checkpoints of high step numbers.
    ok(&[
        &SMALL[..],
        &[
            "200",
            "--out",
            s(&out),
            "--checkpoint-every",
            "0.002",
            "--scenario",
            "drop",
        ],
    ]
    .concat());
    let before = contents(d.path());
    let err = refused(
        &[&SMALL[..], &["40", "--out", s(&out)]].concat(),
        "holds another run's files",
    );
    assert!(err.contains("--overwrite"), "{err}");
    assert_eq!(contents(d.path()), before, "a refused run changes nothing");

    // With --overwrite the old run's files go first, and the new run's own checkpoints are the
    // ones kept (before, the old ones' higher step numbers made the pruning delete the new).
    ok(&[
        &SMALL[..],
        &[
            "40",
            "--out",
            s(&out),
            "--checkpoint-every",
            "0.0005",
            "--overwrite",
        ],
    ]
    .concat());
    let kept = checkpoints(&out);
    assert_eq!(kept.len(), 3, "{kept:?}");
    let id = run_json(&out)["run_id"].as_str().unwrap().to_string();
    for c in &kept {
        let h: sph2d::runner::CheckpointHeader = sph2d::io::checkpoint::read_header(c).unwrap();
        assert_eq!(h.run_id, id, "{c:?} is the new run's");
        assert_eq!(h.spec.scenario, sph2d::scenario::ScenarioKind::DamBreak);
    }
    assert_eq!(run_json(&out)["scenario"], "dam-break");
}

#[test]
fn overwrite_deletes_only_the_names_a_run_writes() {
    // A frames folder with an earlier run's frame and a user's pictures whose names begin and
    // end like a frame's: --overwrite used to delete every `frame_*.png`.
    let d = tempfile::tempdir().unwrap();
    let frames = d.path().join("pics");
    ok(&[&SMALL[..], &["3", "--frames", s(&frames)]].concat());
    let users = ["frame_holiday.png", "frame_0000000001.png", "frame_12.png"];
    for name in users {
        std::fs::write(frames.join(name), b"a user's picture").unwrap();
    }
    ok(&[&SMALL[..], &["3", "--frames", s(&frames), "--overwrite"]].concat());
    for name in users {
        assert_eq!(
            std::fs::read(frames.join(name)).unwrap(),
            b"a user's picture",
            "{name}"
        );
    }
    assert!(frames.join("frame_00000000.png").is_file());
}

#[test]
fn a_folder_in_use_by_a_live_run_is_refused_and_a_killed_run_leaves_no_lock() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("o");
    let mut live = Command::new(env!("CARGO_BIN_EXE_sph2d"))
        .args(["run", "--particles", "500", "--until", "50", "-q"])
        .args(["--out", s(&out)])
        .spawn()
        .unwrap();
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(30);
    while std::fs::read_to_string(out.join("series.csv")).map_or(0, |t| t.lines().count()) < 2 {
        assert!(
            std::time::Instant::now() < deadline,
            "the live run wrote no rows"
        );
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    // Even --overwrite does not take a folder a live run is writing.
    refused(
        &[&SMALL[..], &["10", "--out", s(&out), "--overwrite"]].concat(),
        "in use by a running sph2d",
    );
    live.kill().unwrap();
    live.wait().unwrap();
    // Killed without a chance to clean up: its lock went with it.
    let info = run_json(&out);
    assert_eq!(info["status"], "running", "it could not say how it ended");
    ok(&[&SMALL[..], &["10", "--out", s(&out), "--overwrite"]].concat());
    assert_eq!(run_json(&out)["status"], "finished");
}

#[test]
fn a_resume_writes_where_the_run_wrote_wherever_it_is_started() {
    let d = tempfile::tempdir().unwrap();
    let project = d.path().join("proj");
    let elsewhere = d.path().join("elsewhere");
    std::fs::create_dir_all(&project).unwrap();
    std::fs::create_dir_all(&elsewhere).unwrap();
    std::fs::write(elsewhere.join("final.state"), b"someone else's file").unwrap();
    let o = sph2d_in(
        &project,
        &[
            &SMALL[..],
            &[
                "60",
                "--out",
                "o",
                "--save-state",
                "final.state",
                "--checkpoint-every",
                "0.001",
            ],
        ]
        .concat(),
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let finished = std::fs::read(project.join("final.state")).unwrap();
    std::fs::remove_file(project.join("final.state")).unwrap();
    let first = checkpoints(&project.join("o"))[0].clone();
    let relative = Path::new("../proj/o/checkpoints").join(first.file_name().unwrap());
    let o = sph2d_in(&elsewhere, &["resume", s(&relative), "-q", "--overwrite"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(
        std::fs::read(elsewhere.join("final.state")).unwrap(),
        b"someone else's file"
    );
    assert!(
        !elsewhere.join("o").exists(),
        "nothing was created elsewhere"
    );
    assert_eq!(
        std::fs::read(project.join("final.state")).unwrap(),
        finished,
        "the run's own state file, bit for bit"
    );
}

#[test]
fn a_resume_does_not_cut_a_finished_run_short_unless_asked() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("o");
    let state = d.path().join("f.state");
    ok(&[
        &SMALL[..],
        &[
            "60",
            "--out",
            s(&out),
            "--save-state",
            s(&state),
            "--checkpoint-every",
            "0.001",
        ],
    ]
    .concat());
    let early = checkpoints(&out)[0].clone();
    let before = contents(d.path());
    for target in [&[][..], &["--steps", "60"][..]] {
        let err = refused(
            &[&["resume", s(&early), "-q"][..], target].concat(),
            "would cut it short",
        );
        assert!(err.contains("--overwrite"), "{err}");
        assert_eq!(contents(d.path()), before, "{target:?} changed nothing");
    }
    // A later target extends the run; --overwrite rewrites it from the checkpoint.
    ok(&["resume", s(&early), "-q", "--steps", "70"]);
    assert_eq!(run_json(&out)["summary"]["steps"], 70);
    let early = checkpoints(&out)[0].clone();
    let step: u64 = early.file_stem().unwrap().to_str().unwrap()["checkpoint_".len()..]
        .parse()
        .unwrap();
    assert!(step < 69);
    let shorter = (step + 1).to_string();
    refused(
        &["resume", s(&early), "-q", "--steps", &shorter],
        "would cut it short",
    );
    ok(&[
        "resume",
        s(&early),
        "-q",
        "--steps",
        &shorter,
        "--overwrite",
    ]);
    assert_eq!(run_json(&out)["summary"]["steps"], step + 1);
}

#[test]
fn outputs_that_name_the_same_file_are_refused_before_anything_runs() {
    let d = tempfile::tempdir().unwrap();
    let p = |name: &str| d.path().join(name).to_str().unwrap().to_string();
    let state = p("s.state");
    ok(&[&SMALL[..], &["5", "--save-state", &state]].concat());
    std::fs::create_dir(p("run")).unwrap();
    ok(&[&SMALL[..], &["5", "--out", &p("run"), "--overwrite"]].concat());
    std::fs::write(p("c.toml"), "[scenario]\nparticles = 300\n").unwrap();
    let before = contents(d.path());
    let small = |rest: &[&str]| -> Vec<String> {
        SMALL.iter().chain(rest).map(|a| a.to_string()).collect()
    };
    let plain = |all: &[&str]| -> Vec<String> { all.iter().map(|a| a.to_string()).collect() };
    let cases: Vec<Vec<String>> = vec![
        small(&["5", "--out", &p("d"), "--save-state", &p("d/series.csv")]),
        small(&["5", "--save-state", &p("x"), "--trace", &p("x")]),
        small(&["5", "--frames", &p("f"), "--save-state", &p("f")]),
        small(&[
            "5",
            "--frames",
            &p("f"),
            "--gif",
            &p("f/frame_00000000.png"),
        ]),
        small(&["5", "--config", &p("c.toml"), "--save-state", &p("c.toml")]),
        small(&["5", "--vtk", &p("v"), "--trace", &p("v/particles.pvd")]),
        plain(&["render", &state, "-o", &state]),
        plain(&["plot-front", &p("run"), "-o", &p("run/run.json")]),
        plain(&["bench", "--steps", "1", "--csv", &p("b"), "--plot", &p("b")]),
        plain(&[
            "bench",
            "--steps",
            "1",
            "--csv",
            &p("b"),
            "--plot",
            &p("./b"),
        ]),
    ];
    for args in cases {
        let args: Vec<&str> = args.iter().map(String::as_str).collect();
        refused(&args, "name the same file");
        assert_eq!(contents(d.path()), before, "{args:?} changed nothing");
    }
}

#[test]
fn paths_inside_new_output_folders_are_accepted() {
    let d = tempfile::tempdir().unwrap();
    let p = |name: &str| d.path().join(name).to_str().unwrap().to_string();
    ok(&[
        &SMALL[..],
        &[
            "20",
            "--out",
            &p("new"),
            "--save-state",
            &p("new/f.state"),
            "--trace",
            &p("new/t.json"),
            "--frames",
            &p("fr"),
            "--gif",
            &p("fr/a.gif"),
            "--every",
            "0.0005",
        ],
    ]
    .concat());
    for f in ["new/f.state", "new/t.json", "new/run.json", "fr/a.gif"] {
        assert!(d.path().join(f).is_file(), "{f}");
    }
}

#[test]
fn a_refused_run_leaves_every_file_as_it_was_and_names_the_path_that_failed() {
    // No ".tmp" in this folder's name, so a temporary file's name in a message shows.
    let d = tempfile::Builder::new().prefix("sph2d").tempdir().unwrap();
    let out = d.path().join("o");
    ok(&[&SMALL[..], &["20", "--out", s(&out)]].concat());
    // An unusable checkpoints folder: a file in its place.
    std::fs::write(out.join("checkpoints"), b"not a folder").unwrap();
    let before = contents(d.path());
    let err = refused(
        &[
            &SMALL[..],
            &[
                "20",
                "--out",
                s(&out),
                "--overwrite",
                "--checkpoint-every",
                "0.001",
            ],
        ]
        .concat(),
        &format!(
            "cannot write {}: it is not a folder",
            s(&out.join("checkpoints"))
        ),
    );
    assert!(!err.contains(".tmp"), "{err}");
    assert_eq!(contents(d.path()), before);
    // A state file in a folder that does not exist: the message names the file, no temporary.
    let missing = d.path().join("nowhere/f.state");
    let err = refused(
        &[&SMALL[..], &["5", "--save-state", s(&missing)]].concat(),
        &format!("cannot write {}", s(&missing)),
    );
    assert!(!err.contains(".tmp"), "{err}");
    assert!(!d.path().join("nowhere").exists());
}

/// A 300-particle dam break to `target`, writing into `out`, on `backend` with `workers`.
fn small_runner(
    out: &Path,
    target: sph2d::runner::Target,
    backend: sph2d::backend::BackendKind,
    workers: usize,
) -> sph2d::runner::Runner {
    use sph2d::backend::{BackendConfig, SnapshotMode};
    use sph2d::runner::{OutputSpec, RunSpec, Runner};
    use sph2d::scenario::{Resolution, ScenarioKind};
    let kind = ScenarioKind::DamBreak;
    let spec = RunSpec {
        scenario: kind,
        geometry: kind.geometry(),
        physics: kind.physics(),
        resolution: Resolution::Particles(300),
        target,
        fixed_dt_s: None,
        outputs: OutputSpec {
            out: Some(out.to_owned()),
            every_s: 0.01,
            ..OutputSpec::default()
        },
    };
    let backend = BackendConfig {
        kind: backend,
        workers,
        batches: None,
        snapshot: SnapshotMode::Arc,
        domains: None,
    };
    Runner::new(spec, backend, &[], false).unwrap()
}

#[test]
fn run_json_says_how_the_run_ended() {
    use sph2d::backend::BackendKind;
    use sph2d::runner::{Ending, Target};
    use sph2d::solver::{FaultInjection, FaultKind, Phase};
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("o");
    let mut runner = small_runner(&out, Target::Steps(20), BackendKind::Channels, 2);
    let target = runner.sim.particles().unwrap()[7].id;
    runner.sim.inject_fault(FaultInjection {
        step: 3,
        phase: Phase::ForcesIntegration,
        particle_id: target,
        kind: FaultKind::NotANumber,
    });
    let (ending, _) = runner.run(&|| None, &mut |_, _| {}).unwrap();
    assert!(matches!(ending, Ending::Failed(_)), "{ending:?}");
    let info = run_json(&out);
    assert_eq!(info["status"], "failed");
    let error = info["error"].as_str().unwrap();
    assert!(
        error.contains("step 3") && error.contains(&format!("particle {target}")),
        "{error}"
    );
    drop(runner);
    ok(&[&SMALL[..], &["5", "--out", s(&out), "--overwrite"]].concat());
    assert_eq!(run_json(&out)["status"], "finished");
    assert!(run_json(&out)["error"].is_null());
}

/// The step of each of `dir`'s series rows, in order.
fn series_steps(dir: &Path) -> Vec<u64> {
    let text = std::fs::read_to_string(dir.join("series.csv")).unwrap();
    text.lines()
        .skip(1)
        .map(|l| l.split(',').next().unwrap().parse().unwrap())
        .collect()
}

fn step_of(checkpoint: &Path) -> u64 {
    checkpoint.file_stem().unwrap().to_str().unwrap()["checkpoint_".len()..]
        .parse()
        .unwrap()
}
