//! The `sph2d` command as a user meets it: outputs, bad input, Ctrl-C.
mod common;

use common::sph2d;
use std::path::Path;
use std::process::Command;

fn files_in(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    names
}

#[test]
fn a_run_writes_run_json_and_a_series_of_at_least_200_rows() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let state = dir.path().join("final.state");
    let o = sph2d(&[
        "run",
        "--particles",
        "400",
        "--until",
        "0.05",
        "--backend",
        "channels",
        "--workers",
        "2",
        "--out",
        out.to_str().unwrap(),
        "--save-state",
        state.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let summary = String::from_utf8_lossy(&o.stdout);
    assert!(
        summary.contains("steps/s") && summary.contains("outside the tank: 0"),
        "{summary}"
    );
    let info: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("run.json")).unwrap()).unwrap();
    for key in [
        "column_width_m",
        "spacing_m",
        "smoothing_length_m",
        "sound_speed_m_s",
        "rest_density_kg_m3",
        "gravity_m_s2",
        "fluid_particles",
        "boundary_particles",
        "backend",
        "workers",
    ] {
        assert!(!info[key].is_null(), "run.json lacks {key}");
    }
    assert_eq!(info["scenario"], "dam-break");
    assert_eq!(info["column_width_m"].as_f64().unwrap() as f32, 0.146);
    assert_eq!(info["summary"]["outside_particles"], 0);
    let series = std::fs::read_to_string(out.join("series.csv")).unwrap();
    let mut lines = series.lines();
    assert!(lines.next().unwrap().starts_with(
        "step,time_s,dt_s,front_x_m,kinetic_energy_j,max_density_error,mean_density_error"
    ));
    assert!(lines.count() >= 200);
    let saved = sph2d::io::state::read(&state).unwrap();
    assert_eq!(
        saved.particles.len() as u64,
        info["fluid_particles"].as_u64().unwrap()
    );
}

#[test]
fn every_backend_writes_the_same_series() {
    let dir = tempfile::tempdir().unwrap();
    let mut series = Vec::new();
    for backend in [
        "seq",
        "rayon",
        "actix",
        "actix-sync",
        "channels",
        "channels-domains",
        "actix-domains",
    ] {
        let out = dir.path().join(backend);
        // seq is one thread: --workers would change nothing there, and is refused.
        let workers: &[&str] = if backend == "seq" {
            &[]
        } else {
            &["--workers", "3"]
        };
        let o = sph2d(
            &[
                &[
                    "run",
                    "--particles",
                    "500",
                    "--steps",
                    "120",
                    "--backend",
                    backend,
                    "-q",
                    "--out",
                    out.to_str().unwrap(),
                ][..],
                workers,
            ]
            .concat(),
        );
        assert!(
            o.status.success(),
            "{backend}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        series.push((backend, std::fs::read(out.join("series.csv")).unwrap()));
    }
    for (backend, s) in &series[1..] {
        assert!(
            *s == series[0].1,
            "{backend}'s series.csv differs from seq's"
        );
    }
}

#[test]
fn bad_input_is_refused_with_one_line_and_status_2() {
    let dir = tempfile::tempdir().unwrap();
    let missing = dir.path().join("no/such/folder/state.bin");
    let file = dir.path().join("a-file");
    std::fs::write(&file, "x").unwrap();
    let under_file = file.join("out");
    let cases: Vec<Vec<&str>> = vec![
        vec!["run", "--particles", "0"],
        vec!["run", "--particles", "1000000000000"],
        vec!["run", "--until", "-1"],
        vec!["run", "--until", "0"],
        vec!["run", "--steps", "0"],
        vec!["run", "--dt", "-0.001"],
        vec!["run", "--spacing", "0"],
        vec!["run", "--workers", "0"],
        vec!["run", "--batches", "0"],
        vec!["run", "--batches", "100000000"],
        vec!["run", "--backend", "channels-domains", "--domains", "0"],
        vec![
            "run",
            "--backend",
            "channels-domains",
            "--domains",
            "100000",
        ],
        vec!["run", "--scenario", "tsunami"],
        vec!["run", "--save-state", missing.to_str().unwrap()],
        vec!["run", "--out", under_file.to_str().unwrap()],
        // The parser's own refusals.
        vec!["run", "--particles", "many"],
        vec!["run", "--no-such-option"],
        vec!["resume"],
    ];
    // A build without MPI refuses its backend (tests/inputs/ checks the message).
    #[cfg(not(feature = "mpi"))]
    let cases = [cases, vec![vec!["run", "--backend", "mpi"]]].concat();
    for args in cases {
        let o = sph2d(&args);
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {stderr}");
        assert!(!stderr.contains("panicked"), "{args:?}: {stderr}");
        assert!(
            stderr.to_lowercase().contains("error"),
            "{args:?}: {stderr}"
        );
        assert_eq!(stderr.trim_end().lines().count(), 1, "{args:?}: {stderr}");
    }
    // Nothing was left behind.
    assert_eq!(files_in(dir.path()), vec!["a-file".to_string()]);
}

/// SIGINT, SIGTERM and SIGHUP each stop the run after a step: series.csv keeps its rows,
/// run.json says the run was interrupted and by what, the trace is valid JSON, and the exit
/// status is 128 + the signal's number.
#[test]
fn a_signal_keeps_the_series_records_the_ending_and_exits_128_plus_its_number() {
    for (signal, status) in [("INT", 130), ("TERM", 143), ("HUP", 129)] {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("out");
        let trace = dir.path().join("trace.json");
        let mut child = Command::new(env!("CARGO_BIN_EXE_sph2d"))
            .args([
                "run",
                "--particles",
                "500",
                "--until",
                "10",
                "-q",
                "--out",
                out.to_str().unwrap(),
                "--trace",
                trace.to_str().unwrap(),
            ])
            .spawn()
            .unwrap();
        // Wait until the run has written some rows, then interrupt it.
        let series = out.join("series.csv");
        let deadline = std::time::Instant::now() + std::time::Duration::from_secs(30);
        while std::fs::read_to_string(&series).map_or(0, |s| s.lines().count()) < 3 {
            assert!(
                std::time::Instant::now() < deadline,
                "the run wrote no rows"
            );
            std::thread::sleep(std::time::Duration::from_millis(50));
        }
        let pid = child.id().to_string();
        assert!(
            Command::new("kill")
                .args([&format!("-{signal}"), &pid])
                .status()
                .unwrap()
                .success()
        );
        let code = child.wait().unwrap();
        assert_eq!(code.code(), Some(status), "SIG{signal}");
        let rows = std::fs::read_to_string(&series).unwrap();
        assert!(rows.lines().count() >= 3);
        assert!(rows.ends_with('\n'), "the last row is whole");
        let info: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("run.json")).unwrap()).unwrap();
        assert_eq!(info["status"], "interrupted", "SIG{signal}");
        assert_eq!(info["error"], format!("SIG{signal}"));
        let events: Vec<serde_json::Value> =
            serde_json::from_str(&std::fs::read_to_string(&trace).unwrap())
                .expect("the trace is valid JSON");
        assert!(!events.is_empty());
    }
}

/// The guide's bench synopsis shows the defaults `sph2d bench --help` states.
#[test]
fn readme_states_the_bench_defaults() {
    // Every `--option value` of the guide's synopsis whose value is not a placeholder (N, B,...,
    // FILE.csv) is that option's default in --help.
    let readme = std::fs::read_to_string("docs/guide.md").unwrap();
    let start = readme
        .find("sph2d bench [--backends ")
        .expect("the guide has the bench synopsis");
    let synopsis = &readme[start..start + readme[start..].find("```").unwrap()];
    let help = String::from_utf8(sph2d(&["bench", "--help"]).stdout).unwrap();
    let default_of = |option: &str| -> Option<String> {
        let at = help.find(&format!("      --{option} <"))?;
        let section = &help[at..];
        let end = section[1..]
            .find("\n      --")
            .map_or(section.len(), |e| e + 1);
        let section = &section[..end];
        let d = section.find("[default: ")? + "[default: ".len();
        Some(section[d..d + section[d..].find(']')?].to_string())
    };
    let mut checked = 0;
    for group in synopsis.split('[').skip(1) {
        for alternative in group.split(']').next().unwrap().split(" | ") {
            let Some((option, value)) = alternative.trim().split_once(' ') else {
                continue;
            };
            let option = option.trim_start_matches("--");
            let placeholder = value
                .chars()
                .all(|c| c.is_ascii_uppercase() || ",.".contains(c))
                || value.starts_with("FILE");
            if placeholder {
                continue;
            }
            let stated = default_of(option);
            assert_eq!(
                stated.as_deref(),
                Some(value),
                "the guide's synopsis says --{option} {value}; --help says {stated:?}"
            );
            checked += 1;
        }
    }
    assert!(checked >= 7, "{checked} options checked in {synopsis}");
}

#[test]
fn a_closed_stdout_is_no_panic() {
    // `sph2d run ... | true`: the reader is gone before the summary is written.
    for args in [
        &["run", "--particles", "200", "--steps", "20"][..],
        &[
            "bench",
            "--backends",
            "seq",
            "--particles",
            "200",
            "--steps",
            "3",
            "--warmup",
            "1",
            "--repeat",
            "1",
        ][..],
    ] {
        let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_sph2d"))
            .args(args)
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        drop(child.stdout.take());
        let o = child.wait_with_output().unwrap();
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert!(o.status.success(), "{args:?}: {:?} {stderr}", o.status);
        assert!(!stderr.contains("panicked"), "{args:?}: {stderr}");
    }
}

/// A second signal ends the run at once, with 128 + its number and a word on what was lost.
/// The first is acknowledged at once on stderr; the second is sent after that line, since two
/// signals pending together are delivered as one.
#[test]
fn a_second_signal_says_what_it_cost_and_exits_128_plus_its_number() {
    use std::io::BufRead;
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    // Steps of many milliseconds: the second signal arrives within the step the first stops after.
    let mut child = Command::new(env!("CARGO_BIN_EXE_sph2d"))
        .args([
            "run",
            "--particles",
            "100000",
            "--until",
            "10",
            "-q",
            "--backend",
            "seq",
        ])
        .args(["--out", out.to_str().unwrap()])
        .args(["--gif", dir.path().join("run.gif").to_str().unwrap()])
        .args(["--trace", dir.path().join("t.json").to_str().unwrap()])
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let series = out.join("series.csv");
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(60);
    while std::fs::read_to_string(&series).map_or(0, |s| s.lines().count()) < 2 {
        assert!(std::time::Instant::now() < deadline, "the run wrote no row");
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    let pid = child.id().to_string();
    let interrupt = || {
        assert!(
            Command::new("kill")
                .args(["-INT", &pid])
                .status()
                .unwrap()
                .success()
        )
    };
    interrupt();
    let mut stderr = std::io::BufReader::new(child.stderr.take().unwrap());
    let mut err = String::new();
    while !err.contains("a second signal stops at once") {
        assert_ne!(stderr.read_line(&mut err).unwrap(), 0, "{err}");
    }
    interrupt();
    std::io::Read::read_to_string(&mut stderr, &mut err).unwrap();
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(130), "{err}");
    assert!(err.contains("a second signal: stopped at once"), "{err}");
    // The GIF's and the trace's temporary files were being written: they are removed.
    for folder in [dir.path(), out.as_path()] {
        let left: Vec<String> = std::fs::read_dir(folder)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .filter(|name| name.ends_with(".sph2d-tmp"))
            .collect();
        assert!(left.is_empty(), "left in {}: {left:?}", folder.display());
    }
}
