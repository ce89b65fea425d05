//! Inputs that used to hang, exhaust memory or run to a meaningless end are refused, or said.
mod checks;
#[path = "../common.rs"]
mod common;

use common::sph2d;
use std::time::{Duration, Instant};

/// A quiet run of 5 steps of 200 particles, before its outputs.
const SHORT_RUN: [&str; 6] = ["run", "--particles", "200", "--steps", "5", "-q"];

/// Runs [`SHORT_RUN`] into `out` with `extra` options; it must succeed.
fn short_run(out: &str, extra: &[&str]) {
    let o = sph2d(&[&SHORT_RUN[..], &["--out", out], extra].concat());
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

/// Exit status 2 within a few seconds, with `needle` in its one-line message.
fn refused(args: &[&str], needle: &str) {
    let start = Instant::now();
    let o = sph2d(args);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
    assert!(err.contains(needle), "{args:?}: {err}");
    assert!(
        start.elapsed() < Duration::from_secs(10),
        "{args:?} took {:?}",
        start.elapsed()
    );
}

#[test]
fn a_time_step_that_rounds_to_zero_or_never_arrives_is_refused() {
    refused(
        &["run", "--dt", "1e-300", "-q"],
        "32-bit float makes it 0.0",
    );
    refused(
        &["run", "--dt", "1e-40", "--until", "1", "-q"],
        "steps to reach 1 s",
    );
    let d = tempfile::tempdir().unwrap();
    let config = d.path().join("dt.toml");
    std::fs::write(&config, "[scenario]\n\ndt_s = 1e-300\n").unwrap();
    refused(
        &["run", "--config", config.to_str().unwrap(), "-q"],
        "dt.toml:3: scenario.dt_s",
    );
}

#[test]
fn a_device_or_a_huge_file_is_refused_after_its_first_bytes() {
    let d = tempfile::tempdir().unwrap();
    let png = d.path().join("x.png");
    refused(
        &["render", "/dev/zero", "-o", png.to_str().unwrap()],
        "not a regular file",
    );
    refused(&["resume", "/dev/zero", "-q"], "not a regular file");
    // A state header that declares more particles than the file holds.
    let state = d.path().join("big.state");
    let mut bytes = b"SPH2DST\0".to_vec();
    bytes.extend_from_slice(&sph2d::io::state::VERSION.to_le_bytes());
    bytes.extend_from_slice(&(u64::MAX / 64).to_le_bytes());
    bytes.extend_from_slice(&[0; 16]);
    std::fs::write(&state, bytes).unwrap();
    refused(
        &[
            "render",
            state.to_str().unwrap(),
            "-o",
            png.to_str().unwrap(),
        ],
        "truncated or padded",
    );
}

/// The first checkpoint of a 20-step run written into `dir/o`.
fn a_checkpoint(
    dir: &std::path::Path,
) -> sph2d::io::checkpoint::Checkpoint<sph2d::runner::CheckpointHeader> {
    let out = dir.join("o");
    let o = sph2d(&[
        "run",
        "--particles",
        "300",
        "--steps",
        "20",
        "-q",
        "--backend",
        "seq",
        "--out",
        out.to_str().unwrap(),
        "--checkpoint-every",
        "0.001",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let first = std::fs::read_dir(out.join("checkpoints"))
        .unwrap()
        .next()
        .unwrap()
        .unwrap()
        .path();
    sph2d::io::checkpoint::read(&first).unwrap()
}

#[test]
fn a_checkpoint_whose_run_is_out_of_range_is_refused_like_a_config() {
    use sph2d::io::checkpoint::{self, Checkpoint};
    use sph2d::runner::CheckpointHeader;
    let d = tempfile::tempdir().unwrap();
    let saved = a_checkpoint(d.path());
    let bad = d.path().join("bad.ckpt");
    type Edit = fn(&mut Checkpoint<CheckpointHeader>);
    let cases: [(Edit, &str); 6] = [
        (
            |c| c.header.spec.physics.cfl_factor = 0.0,
            "physics.cfl_factor",
        ),
        (|c| c.header.spec.fixed_dt_s = Some(0.0), "scenario.dt_s"),
        (|c| c.clock.time_s = f64::NAN, "its time"),
        (
            |c| c.header.spec.geometry.tank_m.x = 0.0,
            "geometry.tank_width_m",
        ),
        (
            |c| c.header.spec.physics.viscosity_alpha = -1.0,
            "physics.viscosity_alpha",
        ),
        (|c| c.header.spec.outputs.every_s = 0.0, "output.every_s"),
    ];
    for (edit, needle) in cases {
        let mut c = saved.clone();
        edit(&mut c);
        checkpoint::write(&bad, &c).unwrap();
        refused(&["resume", bad.to_str().unwrap(), "-q"], needle);
    }
    // render read the same checkpoint's clock unchecked and drew "t = NaN s".
    let mut c = saved.clone();
    c.clock.time_s = f64::NAN;
    checkpoint::write(&bad, &c).unwrap();
    let png = d.path().join("f.png");
    refused(
        &["render", bad.to_str().unwrap(), "-o", png.to_str().unwrap()],
        "its time",
    );
    assert!(!png.exists());
}

#[test]
fn a_run_past_the_density_error_bound_says_so() {
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("o");
    let o = sph2d(&[
        "run",
        "--particles",
        "300",
        "--dt",
        "1",
        "--steps",
        "30",
        "-q",
        "--backend",
        "seq",
        "--out",
        out.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("passed the bound of 10%"), "{err}");
    assert!(err.contains("sound speed"), "WCSPH's cause: {err}");
    // DFSPH has no sound speed: its warning names its own cause.
    let o = sph2d(&[
        "run",
        "--particles",
        "300",
        "--solver",
        "dfsph",
        "--dt",
        "0.01",
        "--steps",
        "30",
        "-q",
        "--backend",
        "seq",
    ]);
    let dfsph = String::from_utf8_lossy(&o.stderr);
    assert!(dfsph.contains("passed the bound of 10%"), "{dfsph}");
    assert!(
        dfsph.contains("density solve") && !dfsph.contains("sound speed"),
        "{dfsph}"
    );
    let info: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("run.json")).unwrap()).unwrap();
    assert_eq!(info["summary"]["density_error_exceeded"], true);
    assert_eq!(info["summary"]["density_error_bound"], 0.1);
    // And a sane run does not.
    let o = sph2d(&[
        "run",
        "--particles",
        "300",
        "--steps",
        "30",
        "--backend",
        "seq",
    ]);
    assert!(!String::from_utf8_lossy(&o.stderr).contains("bound"));
}

#[test]
fn an_output_path_from_a_config_is_named_by_its_line() {
    let d = tempfile::tempdir().unwrap();
    let config = d.path().join("o.toml");
    std::fs::write(
        &config,
        "[scenario]\nparticles = 300\nsteps = 3\n\n[output]\nsave_state = \"/nonexistent/x.state\"\n",
    )
    .unwrap();
    refused(
        &["run", "--config", config.to_str().unwrap(), "-q"],
        "o.toml:6: output.save_state: cannot write /nonexistent/x.state",
    );
}

#[test]
#[cfg(not(feature = "mpi"))]
fn the_mpi_backend_in_a_build_without_mpi_says_how_to_build_it() {
    for command in [
        &["run", "--backend", "mpi", "--steps", "1"][..],
        &[
            "bench",
            "--backends",
            "mpi",
            "--particles",
            "400",
            "--seconds",
            "0.1",
        ][..],
    ] {
        refused(command, "--features mpi");
    }
}

#[test]
fn a_deadline_for_silent_domains_must_be_positive_and_finite() {
    for bad in ["0", "inf", "1e9"] {
        refused(
            &["run", "--stall-after", bad, "--steps", "1", "-q"],
            "--stall-after = ",
        );
    }
    let d = tempfile::tempdir().unwrap();
    let config = d.path().join("stall.toml");
    std::fs::write(&config, "[backend]\nstall_after_s = 0\n").unwrap();
    refused(
        &["run", "--config", config.to_str().unwrap(), "-q"],
        "stall.toml:2: backend.stall_after_s",
    );
    // A valid one is taken on a domain backend (elsewhere it is refused: it would change
    // nothing).
    let o = sph2d(&[
        "run",
        "--stall-after",
        "5",
        "--backend",
        "channels-domains",
        "--particles",
        "200",
        "--steps",
        "3",
        "-q",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

#[test]
fn an_option_that_does_nothing_for_the_chosen_backend_is_refused() {
    refused(
        &[
            "run",
            "--backend",
            "channels-domains",
            "--batches",
            "3",
            "--steps",
            "1",
            "-q",
        ],
        "--batches applies to the batch backends",
    );
    refused(
        &[
            "run",
            "--backend",
            "actix-domains",
            "--snapshot",
            "copy",
            "--steps",
            "1",
            "-q",
        ],
        "--snapshot copy applies to the batch backends",
    );
    refused(
        &[
            "run",
            "--backend",
            "rayon",
            "--domains",
            "2",
            "--steps",
            "1",
            "-q",
        ],
        "--domains applies to the domain backends",
    );
    // The default backend is a domain backend: --batches alone is refused too.
    refused(
        &["run", "--batches", "2", "--steps", "1", "-q"],
        "not to channels-domains",
    );
}

#[test]
fn plot_front_refuses_a_run_that_is_not_a_dam_break_and_names_several_runs_by_their_folders() {
    let d = tempfile::tempdir().unwrap();
    let path = |name: &str| d.path().join(name).to_str().unwrap().to_string();
    let ok = |args: &[&str]| {
        let o = sph2d(args);
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    };
    let run = |name: &str, extra: &[&str]| short_run(&path(name), extra);
    run("tank", &["--scenario", "hydrostatic"]);
    run("coarse-run", &[]);
    run("walls-mirrored", &[]);
    let front = |runs: &[&str], svg: &str| -> Vec<String> {
        let mut args = vec!["plot-front".to_string()];
        args.extend(runs.iter().map(|r| path(r)));
        args.extend(["-o".to_string(), svg.to_string()]);
        args
    };
    fn strs(args: &[String]) -> Vec<&str> {
        args.iter().map(String::as_str).collect()
    }
    let svg = path("front.svg");
    refused(
        &strs(&front(&["tank"], &svg)),
        "a run of the hydrostatic scenario",
    );
    refused(
        &strs(&front(&["coarse-run", "tank"], &svg)),
        "tank/run.json is a run of the hydrostatic scenario",
    );
    assert!(!d.path().join("front.svg").exists(), "nothing drawn");
    ok(&strs(&front(&["coarse-run"], &svg)));
    assert!(std::fs::read_to_string(&svg).unwrap().contains("sph2d"));
    ok(&strs(&front(&["coarse-run", "walls-mirrored"], &svg)));
    let drawn = std::fs::read_to_string(&svg).unwrap();
    for name in ["coarse-run", "walls-mirrored", "Koshizuka"] {
        assert!(drawn.contains(name), "{name} is not in the legend");
    }
}

#[test]
fn a_device_a_fifo_or_a_huge_file_is_refused_as_any_input_without_reading_it() {
    let d = tempfile::tempdir().unwrap();
    let path = |name: &str| d.path().join(name).to_str().unwrap().to_string();
    let fifo = path("fifo");
    let made = std::process::Command::new("mkfifo").arg(&fifo).status();
    assert!(made.unwrap().success());
    let png = path("x.png");
    for input in ["/dev/zero", fifo.as_str()] {
        refused(&["run", "--config", input, "-q"], "not a regular file");
        refused(&["render", input, "-o", &png], "not a regular file");
        refused(&["resume", input, "-q"], "not a regular file");
    }
    let big = path("big.toml");
    std::fs::write(&big, vec![b'#'; 2 << 20]).unwrap();
    refused(&["run", "--config", &big, "-q"], "longer than");
    // A run folder whose files lead to a device or a FIFO.
    let run = path("run");
    short_run(&run, &[]);
    for name in ["series.csv", "run.json"] {
        let file = d.path().join("run").join(name);
        let kept = std::fs::read(&file).unwrap();
        for target in ["/dev/zero", fifo.as_str()] {
            std::fs::remove_file(&file).unwrap();
            std::os::unix::fs::symlink(target, &file).unwrap();
            refused(
                &["plot-front", &run, "-o", &path("f.svg")],
                "not a regular file",
            );
        }
        std::fs::remove_file(&file).unwrap();
        std::fs::write(&file, kept).unwrap();
    }
    assert!(!d.path().join("f.svg").exists());
}

#[test]
fn an_output_whose_folder_cannot_take_a_new_file_is_refused_before_the_run() {
    // /proc/self/comm can be opened for writing, but nothing can be created beside it, and
    // every output is written beside its path and renamed over it.
    let o = sph2d(&[&SHORT_RUN[..], &["--save-state", "/proc/self/comm"]].concat());
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("cannot write /proc/self/comm"), "{err}");
}

#[test]
fn a_checkpoint_with_a_particle_no_run_writes_is_refused() {
    use sph2d::io::checkpoint;
    let d = tempfile::tempdir().unwrap();
    let saved = a_checkpoint(d.path());
    let bad = d.path().join("bad.ckpt");
    type Edit = fn(&mut sph2d::particle::Particle);
    // A CRC-valid checkpoint with a pressure of 10³⁰ resumed into a "finished" DFSPH run of
    // 5,425% density error.
    let cases: [(Edit, &str); 9] = [
        (|p| p.velocity_m_s.x = 1e30, "speed 1.000e30 m/s"),
        (
            |p| p.pressure_pa = f32::NAN,
            "a value that is not a finite number",
        ),
        (|p| p.density_kg_m3 = -1.0, "density -1 kg/m³"),
        (|p| p.position_m.y = 1e6, "position ["),
        (
            |p| p.divergence_pressure_pa = -5.0,
            "divergence pressure -5 Pa",
        ),
        (|p| p.pressure_pa = 1e30, "pressure 1.0000e30 Pa, more than"),
        (
            |p| p.divergence_pressure_pa = 1e30,
            "divergence pressure 1.0000e30 Pa",
        ),
        (|p| p.pressure_pa = -3.0, "pressure -3 Pa, negative"),
        (
            |p| p.density_kg_m3 = 5000.0,
            "density 5.0000e3 kg/m³, more than",
        ),
    ];
    for (edit, needle) in cases {
        let mut c = saved.clone();
        let id = c.particles[17].id;
        edit(&mut c.particles[17]);
        checkpoint::write(&bad, &c).unwrap();
        refused(
            &[
                "resume",
                bad.to_str().unwrap(),
                "-q",
                "--out",
                d.path().join("r").to_str().unwrap(),
            ],
            &format!("holds particle {id} with {needle}"),
        );
    }
    assert!(!d.path().join("r").exists());
}

#[test]
fn a_checkpoint_whose_schedule_no_run_writes_is_refused() {
    // CRC-valid header edits were taken: a negative next row, a negative output time.
    use sph2d::io::checkpoint;
    let d = tempfile::tempdir().unwrap();
    let saved = a_checkpoint(d.path());
    let bad = d.path().join("bad.ckpt");
    type Edit = fn(&mut sph2d::runner::Schedule);
    let cases: [(Edit, &str); 4] = [
        (|s| s.next_row = -0.5, "next_row = -0.5"),
        (|s| s.next_row = 7.0, "next_row = 7"),
        (|s| s.next_checkpoint_s = -1.0, "next_checkpoint_s = -1"),
        (|s| s.max_density_error = -1.0, "max_density_error = -1"),
    ];
    for (edit, needle) in cases {
        let mut c = saved.clone();
        edit(&mut c.header.schedule);
        checkpoint::write(&bad, &c).unwrap();
        let out = d.path().join("r");
        refused(
            &[
                "resume",
                bad.to_str().unwrap(),
                "-q",
                "--out",
                out.to_str().unwrap(),
            ],
            &format!("its output schedule holds what no run writes: {needle}"),
        );
        assert!(!out.exists());
    }
}

#[test]
fn a_checkpoint_header_edited_away_from_its_runs_record_is_refused() {
    // A CRC-valid header with the solver switched, or sensors added to a dam break, resumed.
    use sph2d::io::checkpoint;
    use sph2d::runner::CheckpointHeader;
    let d = tempfile::tempdir().unwrap();
    let saved = a_checkpoint(d.path());
    let out = d.path().join("o");
    let first = checkpoint::list(&out.join("checkpoints")).unwrap()[0]
        .1
        .clone();
    let before: Vec<Vec<u8>> = ["run.json", "series.csv"]
        .iter()
        .map(|f| std::fs::read(out.join(f)).unwrap())
        .collect();
    type Edit = fn(&mut CheckpointHeader);
    let cases: [(Edit, &str); 2] = [
        (
            |h| {
                h.spec.physics.solver.kind = sph2d::solver::SolverKind::Dfsph;
                h.spec.physics.wall_pressure = sph2d::solver::wall_pass::WallPressure::PerPair;
            },
            "\"kind\":\"dfsph\",\"step_control\":\"cfl\"} in the checkpoint",
        ),
        (
            |h| {
                h.spec.geometry.sensors.push(sph2d::sensor::SensorSpec {
                    name: "X".into(),
                    wall: sph2d::sensor::Wall::Right,
                    at_m: 0.01,
                    face_m: 0.01,
                    probe_points: 0,
                })
            },
            "sensors is [\"X\"] in the checkpoint, [] in",
        ),
    ];
    for (edit, needle) in cases {
        let mut c = saved.clone();
        edit(&mut c.header);
        checkpoint::write(&first, &c).unwrap();
        // Into the run's own folder, and into a new one: the run's record is the same.
        let elsewhere = d.path().join("elsewhere");
        for extra in [&[][..], &["--out", elsewhere.to_str().unwrap()][..]] {
            let mut args = vec!["resume", first.to_str().unwrap(), "-q", "--steps", "40"];
            args.extend_from_slice(extra);
            let o = sph2d(&args);
            let message = String::from_utf8_lossy(&o.stderr);
            assert_eq!(o.status.code(), Some(2), "{message}");
            assert!(
                message.contains("header does not describe the run its run.json records")
                    && message.contains(needle),
                "{message}"
            );
            assert!(!elsewhere.exists(), "a refused resume left {elsewhere:?}");
        }
    }
    for (f, bytes) in ["run.json", "series.csv"].iter().zip(&before) {
        assert_eq!(&std::fs::read(out.join(f)).unwrap(), bytes, "{f} touched");
    }
    // Unedited, the same checkpoint resumes.
    checkpoint::write(&first, &saved).unwrap();
    let o = sph2d(&["resume", first.to_str().unwrap(), "-q", "--steps", "40"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}
