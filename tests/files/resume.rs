//! Resumes and the folders a run writes, as a user meets them: no output lands in another run's
//! folder, a resume continues its own.

use super::*;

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
