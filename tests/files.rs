//! A user's files are safe: a run owns its folder, nothing refused or resumed damages an earlier
//! run, colliding outputs are refused before anything runs, and run.json says how a run ended.
mod common;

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

#[test]
fn no_output_lands_in_another_runs_folder_finished_or_running() {
    let d = tempfile::tempdir().unwrap();
    let fin = d.path().join("fin");
    ok(&[
        &SMALL[..],
        &["20", "--out", s(&fin), "--checkpoint-every", "0.001"],
    ]
    .concat());
    let last = checkpoints(&fin).pop().unwrap();
    let into = |name: &str| fin.join(name).to_str().unwrap().to_string();
    let before = contents(d.path());
    for (option, path) in [
        ("--save-state", into("series.csv")),
        ("--trace", into("run.json")),
        ("--save-state", s(&last).to_string()),
        ("--gif", into("new/a.gif")),
        ("--vtk", into("checkpoints")),
        ("--frames", into("")),
        ("--out", into("inner")),
    ] {
        let err = refused(
            &[&SMALL[..], &["5", option, &path]].concat(),
            "the folder of another run",
        );
        assert!(err.contains(s(&fin)), "{err}");
        assert_eq!(
            contents(d.path()),
            before,
            "{option} {path} changed nothing"
        );
    }
    // A folder whose lock a running sph2d holds (before it has written its run.json).
    let live = d.path().join("live");
    std::fs::create_dir(&live).unwrap();
    let lock = std::fs::File::open(&live).unwrap();
    lock.try_lock().unwrap();
    let state = live.join("x.state");
    refused(
        &[&SMALL[..], &["5", "--save-state", s(&state)]].concat(),
        "the folder of another run",
    );
    assert!(!state.exists());
    drop(lock);
    // Its own --out is a run's folder to write into.
    ok(&[
        &SMALL[..],
        &["5", "--out", s(&live), "--save-state", s(&state)],
    ]
    .concat());
}

#[test]
fn overwrite_never_follows_a_link_out_of_the_folder() {
    let d = tempfile::tempdir().unwrap();
    let a = d.path().join("a");
    ok(&[
        &SMALL[..],
        &["20", "--out", s(&a), "--checkpoint-every", "0.001"],
    ]
    .concat());
    let c = d.path().join("c");
    std::fs::create_dir(&c).unwrap();
    std::os::unix::fs::symlink(a.join("checkpoints"), c.join("checkpoints")).unwrap();
    let before = contents(&a);
    for extra in [&["--overwrite"][..], &[]] {
        let args = [
            &SMALL[..],
            &["20", "--out", s(&c), "--checkpoint-every", "0.001"],
            extra,
        ]
        .concat();
        refused(&args, "is a symbolic link");
        assert_eq!(contents(&a), before, "a's checkpoints are a's");
    }
}

#[test]
fn a_resume_to_a_new_target_leaves_no_hole_and_no_second_row() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("o");
    // Fewer steps than series rows: an uninterrupted run has a row at every step.
    ok(&[
        &SMALL[..],
        &["60", "--out", s(&out), "--checkpoint-every", "0.0005"],
    ]
    .concat());
    assert_eq!(series_steps(&out), (0..=60).collect::<Vec<_>>());
    let middle = checkpoints(&out)[0].clone();
    assert!((1..55).contains(&step_of(&middle)), "{middle:?}");
    ok(&["resume", s(&middle), "-q", "--steps", "100"]);
    assert_eq!(series_steps(&out), (0..=100).collect::<Vec<_>>());
    // Step 0, resumed into the run's own series, is not written twice.
    let zero = d.path().join("z");
    ok(&[
        &SMALL[..],
        &["30", "--out", s(&zero), "--checkpoint-every", "1"],
    ]
    .concat());
    let first = checkpoints(&zero)[0].clone();
    assert_eq!(step_of(&first), 0);
    for _ in 0..2 {
        ok(&["resume", s(&first), "-q", "--steps", "40", "--overwrite"]);
        assert_eq!(series_steps(&zero), (0..=40).collect::<Vec<_>>());
    }
}

#[test]
fn a_stray_checkpoint_is_named_and_nothing_suggests_deleting_the_run() {
    let d = tempfile::tempdir().unwrap();
    let (a, b) = (d.path().join("a"), d.path().join("b"));
    for dir in [&a, &b] {
        ok(&[
            &SMALL[..],
            &["40", "--out", s(dir), "--checkpoint-every", "0.001"],
        ]
        .concat());
    }
    let own = checkpoints(&a)[0].clone();
    let foreign = a.join("checkpoints/checkpoint_0000000001.ckpt");
    let unreadable = a.join("checkpoints/checkpoint_0000000002.ckpt");
    std::fs::copy(checkpoints(&b)[0].clone(), &foreign).unwrap();
    // An unreadable one may be the run's own, damaged: not called another run's.
    for (stray, why) in [
        (&foreign, "but it is another run's"),
        (&unreadable, "but it cannot be read"),
    ] {
        if stray == &unreadable {
            std::fs::remove_file(&foreign).unwrap();
            std::fs::write(&unreadable, b"half a checkpoint").unwrap();
        }
        let before = contents(d.path());
        for extra in [&[][..], &["--overwrite"]] {
            let args = [&["resume", s(&own), "-q", "--steps", "50"][..], extra].concat();
            let err = refused(&args, "lies among the resumed run's checkpoints");
            assert!(err.contains(s(stray)) && err.contains(why), "{err}");
            assert!(!err.contains("--overwrite"), "{err}");
            assert_eq!(contents(d.path()), before, "{extra:?} changed nothing");
        }
    }
}

#[test]
fn a_moved_run_is_not_recreated_where_it_was() {
    let d = tempfile::tempdir().unwrap();
    let (was, now) = (d.path().join("was"), d.path().join("now"));
    ok(&[
        &SMALL[..],
        &["40", "--out", s(&was), "--checkpoint-every", "0.001"],
    ]
    .concat());
    std::fs::rename(&was, &now).unwrap();
    let checkpoint = checkpoints(&now)[0].clone();
    let err = refused(
        &["resume", s(&checkpoint), "-q", "--steps", "50"],
        "no longer exists",
    );
    assert!(err.contains(s(&was)) && err.contains("--out"), "{err}");
    assert!(!was.exists(), "the old folder was not recreated");
    ok(&[
        "resume",
        s(&checkpoint),
        "-q",
        "--steps",
        "50",
        "--out",
        s(&now),
    ]);
    assert_eq!(run_json(&now)["summary"]["steps"], 50);
    assert_eq!(series_steps(&now), (0..=50).collect::<Vec<_>>());
}

#[test]
fn a_target_at_or_behind_the_checkpoint_is_refused_even_with_overwrite() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("o");
    ok(&[
        &SMALL[..],
        &["40", "--out", s(&out), "--checkpoint-every", "0.001"],
    ]
    .concat());
    let checkpoint = checkpoints(&out)[1].clone();
    let step = step_of(&checkpoint);
    let before = contents(d.path());
    for target in [step - 1, step] {
        let target = target.to_string();
        refused(
            &[
                "resume",
                s(&checkpoint),
                "-q",
                "--steps",
                &target,
                "--overwrite",
            ],
            "at or past the target",
        );
        assert_eq!(contents(d.path()), before);
    }
}

#[test]
fn a_run_whose_clock_stops_ends_failed_instead_of_stepping_forever() {
    use sph2d::backend::BackendKind;
    use sph2d::runner::{Ending, Target};
    use sph2d::solver::{FaultInjection, FaultKind, Phase};
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("o");
    let mut runner = small_runner(&out, Target::Until(0.5), BackendKind::Seq, 1);
    // One particle's acceleration becomes 10³⁰ m/s², finite: its speed makes dt vanish.
    runner.sim.inject_fault(FaultInjection {
        step: 3,
        phase: Phase::ForcesIntegration,
        particle_id: 7,
        kind: FaultKind::Huge,
    });
    let (ending, _) = runner.run(&|| None, &mut |_, _| {}).unwrap();
    let Ending::Stalled(stalled) = ending else {
        panic!("{ending:?}")
    };
    assert_eq!(stalled.step, 4, "the step after the runaway: {stalled}");
    let info = run_json(&out);
    assert_eq!(info["status"], "failed");
    let error = info["error"].as_str().unwrap();
    assert!(error.contains("no longer advances the clock"), "{error}");
}

#[test]
fn picture_and_particle_folders_hold_one_runs_files() {
    let d = tempfile::tempdir().unwrap();
    let p = |name: &str| d.path().join(name).to_str().unwrap().to_string();
    let outputs = |steps: &str| -> Vec<String> {
        [
            &SMALL[..],
            &[
                steps,
                "--every",
                "0.0002",
                "--frames",
                &p("f"),
                "--vtk",
                &p("v"),
                "--csv-particles",
                &p("c"),
            ],
        ]
        .concat()
        .iter()
        .map(|a| a.to_string())
        .collect()
    };
    let args = |v: &[String]| v.iter().map(String::clone).collect::<Vec<_>>();
    let first = args(&outputs("20"));
    ok(&first.iter().map(String::as_str).collect::<Vec<_>>());
    let before = contents(d.path());
    assert!(before.len() > 10, "frames, VTK and CSV files were written");
    // A second, shorter run into the same folders: refused, so no collection lists files of two
    // runs; with --overwrite the earlier files go first.
    let second = args(&outputs("5"));
    let second: Vec<&str> = second.iter().map(String::as_str).collect();
    let err = refused(&second, "files of an earlier run's --frames");
    assert!(err.contains("--overwrite"), "{err}");
    assert_eq!(contents(d.path()), before);
    ok(&[&second[..], &["--overwrite"]].concat());
    let pvd = std::fs::read_to_string(d.path().join("v/particles.pvd")).unwrap();
    let vtp: Vec<PathBuf> = std::fs::read_dir(d.path().join("v"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "vtp"))
        .collect();
    assert_eq!(pvd.matches("<DataSet").count(), vtp.len(), "{pvd}");
    for f in &vtp {
        assert!(
            pvd.contains(f.file_name().unwrap().to_str().unwrap()),
            "{f:?}"
        );
    }
}

#[test]
fn temporaries_a_killed_run_left_are_removed_by_the_next_run_of_those_outputs() {
    let d = tempfile::tempdir().unwrap();
    let (vtk, trace) = (d.path().join("v"), d.path().join("t.json"));
    std::fs::create_dir(&vtk).unwrap();
    // What a SIGKILL leaves: temporaries named for the outputs they were to become.
    let stale = [
        d.path().join(".t.json.a1b2c3.sph2d-tmp"),
        vtk.join(".particles_00000003.vtp.x9y8z7.sph2d-tmp"),
        vtk.join(".particles.pvd.q1w2e3.sph2d-tmp"),
    ];
    // And files that are not sph2d's temporaries of these outputs.
    let kept = [
        d.path().join(".tmpAbC123"),
        d.path().join(".other.json.a1b2c3.sph2d-tmp"),
        vtk.join("notes.txt"),
    ];
    for f in stale.iter().chain(&kept) {
        std::fs::write(f, b"x").unwrap();
    }
    ok(&[&SMALL[..], &["5", "--vtk", s(&vtk), "--trace", s(&trace)]].concat());
    for f in &stale {
        assert!(!f.exists(), "{f:?} removed");
    }
    for f in &kept {
        assert!(f.exists(), "{f:?} kept");
    }
    assert!(trace.is_file() && vtk.join("particles.pvd").is_file());
}

#[test]
fn another_invocations_probe_of_a_folder_is_not_a_run() {
    // Each invocation probes the folders above its outputs for a running sph2d's lock, with a
    // shared lock of its own, held for a moment. Another's probe at that moment (a shared
    // lock, as here, held for the whole run) is not a run: probes used to take the lock
    // exclusively and see each other.
    let d = tempfile::tempdir().unwrap();
    let probe = std::fs::File::open(d.path()).unwrap();
    probe.try_lock_shared().unwrap();
    let out = d.path().join("run");
    ok(&[&SMALL[..], &["2", "--out", s(&out)]].concat());
    drop(probe);
}

#[test]
fn no_command_writes_into_another_runs_folder() {
    // render, plot-front, plot-pressure and bench went through their own checks, which left
    // out the run folders: a run's series.csv could become an SVG.
    let d = tempfile::tempdir().unwrap();
    let (run, state) = (d.path().join("v"), d.path().join("s.state"));
    ok(&[
        &SMALL[..],
        &[
            "20",
            "--out",
            s(&run),
            "--checkpoint-every",
            "0.001",
            "--save-state",
            s(&state),
        ],
    ]
    .concat());
    let last = checkpoints(&run).pop().unwrap();
    let into = |name: &str| run.join(name).to_str().unwrap().to_string();
    let (series, json, nested) = (into("series.csv"), into("run.json"), into("new/b.svg"));
    // A folder a running sph2d holds the lock of, before it has written its run.json.
    let live = d.path().join("live");
    std::fs::create_dir(&live).unwrap();
    let lock = std::fs::File::open(&live).unwrap();
    lock.try_lock().unwrap();
    let in_live = live.join("x.svg").to_str().unwrap().to_string();
    let before = contents(d.path());
    let bench = [
        "bench",
        "--particles",
        "300",
        "--backends",
        "seq",
        "--steps",
        "1",
    ];
    let cases: Vec<Vec<&str>> = vec![
        vec!["render", s(&state), "-o", s(&last)],
        vec!["render", s(&state), "-o", &in_live],
        vec!["plot-front", s(&run), "-o", s(&last)],
        vec!["plot-front", s(&run), "-o", &in_live],
        vec!["plot-pressure", s(&run), "-o", &series],
        vec!["plot-peaks", s(&run), "-o", &in_live],
        [&bench[..], &["--csv", &json]].concat(),
        [&bench[..], &["--plot", &nested]].concat(),
        [&bench[..], &["--csv", &in_live]].concat(),
    ];
    for args in cases {
        refused(&args, "the folder of another run");
        assert_eq!(contents(d.path()), before, "{args:?} changed nothing");
    }
    drop(lock);
}

#[test]
fn a_resume_keeps_the_first_parts_gif_and_trace_unless_told_to_replace_them() {
    let d = tempfile::tempdir().unwrap();
    let (out, gif, trace) = (
        d.path().join("o"),
        d.path().join("a.gif"),
        d.path().join("t.json"),
    );
    let run = [
        "--out",
        s(&out),
        "--checkpoint-every",
        "0.001",
        "--gif",
        s(&gif),
        "--every",
        "0.0005",
    ];
    ok(&[&SMALL[..], &["20"], &run[..], &["--trace", s(&trace)]].concat());
    let first = checkpoints(&out)[0].clone();
    let before = contents(d.path());
    for (option, path) in [("--gif", &gif), ("--trace", &trace)] {
        // The run's own paths, given as another spelling of the same file.
        let same = d.path().join("o/../").join(path.file_name().unwrap());
        let err = refused(
            &["resume", s(&first), "-q", "--steps", "30", option, s(&same)],
            "the part of the run before the checkpoint",
        );
        assert!(err.contains("--overwrite"), "{err}");
        assert_eq!(contents(d.path()), before, "{option} changed nothing");
    }
    let other = d.path().join("b.gif");
    ok(&[
        "resume",
        s(&first),
        "-q",
        "--steps",
        "30",
        "--gif",
        s(&other),
    ]);
    assert_eq!(
        std::fs::read(&gif).unwrap(),
        before[&gif],
        "the first part's GIF"
    );
    assert!(other.is_file());
    let first = checkpoints(&out)[0].clone();
    let args = ["resume", s(&first), "-q", "--steps", "40", "--gif", s(&gif)];
    ok(&[&args[..], &["--overwrite"]].concat());
    assert_ne!(
        std::fs::read(&gif).unwrap(),
        before[&gif],
        "replaced as asked"
    );
}

#[test]
fn a_live_run_holds_the_lock_of_every_folder_it_writes_into() {
    // Two runs started at once with the same --frames, --vtk or --csv-particles folder mixed
    // their files: only --out was locked.
    let d = tempfile::tempdir().unwrap();
    let folders = ["f", "v", "c", "o"].map(|n| d.path().join(n));
    let mut live = Command::new(env!("CARGO_BIN_EXE_sph2d"))
        .args([
            "run",
            "--particles",
            "300",
            "--until",
            "50",
            "-q",
            "--every",
            "0.001",
        ])
        .args(["--frames", s(&folders[0]), "--vtk", s(&folders[1])])
        .args(["--csv-particles", s(&folders[2]), "--out", s(&folders[3])])
        .spawn()
        .unwrap();
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(30);
    while std::fs::read_dir(&folders[2]).map_or(0, |e| e.count()) < 2 {
        assert!(
            std::time::Instant::now() < deadline,
            "the live run wrote no files"
        );
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    let locked: Vec<bool> = folders
        .iter()
        .map(|f| {
            let folder = std::fs::File::open(f).unwrap();
            matches!(folder.try_lock(), Err(std::fs::TryLockError::WouldBlock))
        })
        .collect();
    // A second run given one of its folders is refused, --overwrite or not.
    let second = [
        &SMALL[..],
        &["5", "--overwrite", "--frames", s(&folders[0])],
    ]
    .concat();
    let o = sph2d(&second);
    live.kill().unwrap();
    live.wait().unwrap();
    assert_eq!(locked, [true; 4], "--frames, --vtk, --csv-particles, --out");
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("the folder of another run"), "{err}");
    // Two outputs sharing one folder lock it once.
    let shared = d.path().join("shared");
    ok(&[
        &SMALL[..],
        &[
            "5",
            "--every",
            "0.001",
            "--frames",
            s(&shared),
            "--vtk",
            s(&shared),
        ],
    ]
    .concat());
}

#[test]
fn a_resume_removes_the_earlier_parts_temporaries_naming_them() {
    // A SIGKILLed run's half-written GIF and trace (448 KB and 2.3 MB seen) stayed when its
    // resume was not given --gif and --trace again.
    let d = tempfile::tempdir().unwrap();
    let (run, gif, trace) = (
        d.path().join("r"),
        d.path().join("anim.gif"),
        d.path().join("t.json"),
    );
    ok(&[
        &SMALL[..],
        &[
            "20",
            "--out",
            s(&run),
            "--checkpoint-every",
            "0.001",
            "--gif",
            s(&gif),
            "--trace",
            s(&trace),
        ],
    ]
    .concat());
    let stale = [
        d.path().join(".anim.gif.k1l2m3.sph2d-tmp"),
        d.path().join(".t.json.n4o5p6.sph2d-tmp"),
    ];
    let kept = d.path().join(".other.gif.k1l2m3.sph2d-tmp");
    for f in stale.iter().chain([&kept]) {
        std::fs::write(f, b"x").unwrap();
    }
    let checkpoint = checkpoints(&run).pop().unwrap();
    let o = common::sph2d(&["resume", s(&checkpoint), "--steps", "30", "-q"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    for f in &stale {
        assert!(!f.exists(), "{f:?} left");
        assert!(err.contains(&format!("removed {}", f.display())), "{err}");
    }
    assert!(kept.exists(), "another file's temporary is not the run's");
}

#[test]
fn a_configs_output_under_a_file_is_refused_naming_its_line_and_key() {
    // `out = "/dev/null/o"` said only "cannot write /dev/null: it is a file, not a folder".
    let d = tempfile::tempdir().unwrap();
    let file = d.path().join("afile");
    std::fs::write(&file, b"a user's file").unwrap();
    for (key, line) in [("out", 5), ("frames", 5), ("vtk", 5), ("csv_particles", 5)] {
        let config = d.path().join("c.toml");
        std::fs::write(
            &config,
            format!(
                "[scenario]\nname = \"dam-break\"\nparticles = 300\n[output]\n{key} = \"{}\"\n",
                file.join("sub").display()
            ),
        )
        .unwrap();
        let err = refused(
            &["run", "--config", s(&config), "--steps", "2", "-q"],
            "it is a file, not a folder",
        );
        assert!(
            err.contains(&format!("c.toml:{line}: output.{key}")),
            "{key}: {err}"
        );
    }
    assert_eq!(std::fs::read(&file).unwrap(), b"a user's file");
}
