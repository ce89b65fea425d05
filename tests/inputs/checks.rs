//! Inputs refused with the file, line or option that gave them: configs, checkpoints' physics, row
//! files and numbers past what any run writes.

use super::*;

#[test]
fn a_vanishing_gravity_is_refused_rather_than_stepping_past_any_target() {
    let d = tempfile::tempdir().unwrap();
    let config = d.path().join("g.toml");
    // 10⁻³⁰ m/s² used to give one step of 3.7·10¹¹ s, and exit 0.
    std::fs::write(&config, "[physics]\ngravity_m_s2 = 1e-30\n").unwrap();
    refused(
        &["run", "--config", config.to_str().unwrap(), "-q"],
        "g.toml:2: physics.gravity_m_s2",
    );
}

#[test]
fn a_config_value_that_does_nothing_for_the_backend_is_said() {
    let d = tempfile::tempdir().unwrap();
    let config = d.path().join("b.toml");
    std::fs::write(
        &config,
        "[backend]\nkind = \"channels-domains\"\nbatches = 4\n",
    )
    .unwrap();
    let err = short_run_with(&config);
    assert!(
        err.contains("backend.batches does nothing on channels-domains"),
        "{err}"
    );
}

/// A two-step run of 300 particles with `config`, which must succeed: its standard error.
fn short_run_with(config: &std::path::Path) -> String {
    let o = sph2d(&[
        "run",
        "--config",
        config.to_str().unwrap(),
        "--particles",
        "300",
        "--steps",
        "2",
        "-q",
    ]);
    let err = String::from_utf8_lossy(&o.stderr).to_string();
    assert!(o.status.success(), "{err}");
    err
}

#[test]
fn a_config_solver_value_that_does_nothing_under_wcsph_is_said() {
    // DFSPH's settings in a WCSPH run's file were taken in silence, where the same options on
    // the command line are refused; the printed config leaves them commented out.
    let d = tempfile::tempdir().unwrap();
    let config = d.path().join("s.toml");
    std::fs::write(
        &config,
        "[solver]\nkind = \"wcsph\"\nstep_control = \"iterations\"\ndensity_warm_start = 0.5\n",
    )
    .unwrap();
    let err = short_run_with(&config);
    for key in ["solver.step_control", "solver.density_warm_start"] {
        assert!(
            err.contains(&format!("{key} does nothing under wcsph")),
            "{err}"
        );
    }
    // Under DFSPH they are used, and the printed template says nothing of them.
    std::fs::write(
        &config,
        "[solver]\nkind = \"dfsph\"\nstep_control = \"cfl\"\n",
    )
    .unwrap();
    assert!(!short_run_with(&config).contains("does nothing"));
    let template = d.path().join("t.toml");
    let o = sph2d(&["config", "--scenario", "lobovsky"]);
    std::fs::write(&template, &o.stdout).unwrap();
    assert!(
        !short_run_with(&template).contains("does nothing"),
        "the printed config"
    );
}

#[test]
fn a_particle_spacing_too_fine_for_32_bit_kernels_is_refused_before_the_run() {
    // A 1 µm column of 500 particles: a 31 nm spacing, whose poly6 normalisation 4/(π h⁸)
    // overflows to infinity; the run used to start and fail at step 0 with a NaN density
    // (exit 1), its output folder written. Wendland's 1/h⁴ holds there, and underflows in a
    // 1 nm column (the same NaN at step 0, measured).
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("r");
    let out = out.to_str().unwrap();
    let column = |height: &'static str, kernel: &'static str| {
        let run = ["run", "--scenario", "lobovsky", "--water-height", height];
        [
            &run[..],
            &["--kernel", kernel, "--particles", "500", "--steps", "3"],
            &["-q", "--out", out],
        ]
        .concat()
    };
    for (height, kernel) in [
        ("1e-6", "muller"),
        ("1e-9", "wendland-c2"),
        ("1e-9", "cubic-spline"),
    ] {
        refused(&column(height, kernel), "too fine for 32-bit");
        assert!(!std::path::Path::new(out).exists());
    }
    // A tank of 1e-30 m: its spacing rounds to zero, and the grid said it would have
    // 18446744073709551615 cells.
    let tiny = d.path().join("tiny.toml");
    std::fs::write(
        &tiny,
        "[scenario]\nname = \"hydrostatic\"\nparticles = 300\n[geometry]\ntank_width_m = 1e-30\ntank_height_m = 1e-30\nblocks = [ { min_m = [0, 0], max_m = [1e-30, 1e-30] } ]\n",
    )
    .unwrap();
    refused(
        &[
            "run",
            "--config",
            tiny.to_str().unwrap(),
            "--steps",
            "2",
            "-q",
        ],
        "tiny.toml:3: scenario.particles: the particle spacing (0e0 m) is too fine for 32-bit",
    );
    // A millimetre column of as many particles runs.
    let o = sph2d(&column("0.001", "muller"));
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

#[test]
fn a_configs_own_water_sets_the_spacing_and_the_sound_speed() {
    // The lattice's spacing divided the preset's column width (0.146 m) whatever the config's
    // blocks: a 500 m × 1000 m column asked for 500 particles got 94 million at 7.3 cm, and set
    // up for minutes; its sound speed was the preset column's.
    let d = tempfile::tempdir().unwrap();
    let config = d.path().join("tall.toml");
    std::fs::write(
        &config,
        "[geometry]\ntank_width_m = 1000\ntank_height_m = 1000\nblocks = [{ min_m = [0, 0], max_m = [500, 1000] }]\n",
    )
    .unwrap();
    let out = d.path().join("r");
    let start = Instant::now();
    let o = sph2d(&[
        "run",
        "--config",
        config.to_str().unwrap(),
        "--particles",
        "500",
        "--steps",
        "2",
        "-q",
        "--backend",
        "seq",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(
        start.elapsed() < Duration::from_secs(10),
        "{:?}",
        start.elapsed()
    );
    let info: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("run.json")).unwrap()).unwrap();
    let particles = info["fluid_particles"].as_u64().unwrap();
    assert!((250..=1000).contains(&particles), "{particles} particles");
    // c0 = 10 · 2 √(g H), H the column's 1000 m.
    let c0 = info["sound_speed_m_s"].as_f64().unwrap();
    let expected = 10.0 * 2.0 * (9.81f64 * 1000.0).sqrt();
    assert!((c0 / expected - 1.0).abs() < 1e-5, "c0 {c0} m/s");
}

#[test]
fn a_row_file_holding_an_infinite_or_nan_value_is_refused_naming_its_line() {
    // One `inf` in a sensors.csv column made plot-pressure's axis infinite, and it spun at
    // 100% CPU forever; series.csv's was drawn as a missing curve.
    let d = tempfile::tempdir().unwrap();
    let path = |name: &str| d.path().join(name).to_str().unwrap().to_string();
    let lobovsky = ["--scenario", "lobovsky"];
    short_run(&path("tank"), &lobovsky);
    short_run(&path("dam"), &[]);
    let spoil = |file: &str, column: usize, value: &str| {
        let file = d.path().join(file);
        let text = std::fs::read_to_string(&file).unwrap();
        let mut lines: Vec<String> = text.lines().map(String::from).collect();
        let mut fields: Vec<&str> = lines[3].split(',').collect();
        fields[column] = value;
        lines[3] = fields.join(",");
        std::fs::write(&file, lines.join("\n") + "\n").unwrap();
        text
    };
    let svg = path("p.svg");
    // t_star, S1_star; front_x_m, time_s.
    for (file, column, command) in [
        ("tank/sensors.csv", 2, "plot-pressure"),
        ("tank/sensors.csv", 4, "plot-pressure"),
        ("dam/series.csv", 3, "plot-front"),
        ("dam/series.csv", 1, "plot-front"),
    ] {
        for value in ["inf", "-inf", "NaN"] {
            let run = path(file.split('/').next().unwrap());
            let kept = spoil(file, column, value);
            refused(
                &[command, &run, "-o", &svg],
                "line 4 holds a value that is not a finite",
            );
            std::fs::write(d.path().join(file), kept).unwrap();
        }
    }
    assert!(!d.path().join("p.svg").exists(), "nothing drawn");
}

/// [`SHORT_RUN`] with a config of `text` in `dir`: it runs when `accepted`, else it is refused
/// with `needle` in its one line.
fn config_runs_or_is_refused(dir: &std::path::Path, text: &str, accepted: bool, needle: &str) {
    let config = dir.join("case.toml");
    std::fs::write(&config, text).unwrap();
    let args = [&SHORT_RUN[..], &["--config", config.to_str().unwrap()]].concat();
    if accepted {
        common::ok(&args);
    } else {
        refused(&args, needle);
    }
}

#[test]
fn a_diffusion_delta_past_what_is_stable_is_refused() {
    // δ = 1 was inside the documented range and blew up every diffusive run (density errors of
    // 600-4700%); the range is now what runs with every diffusion (Antuono's blew up at 0.5).
    let d = tempfile::tempdir().unwrap();
    for (delta, accepted) in [("1", false), ("0.5", false), ("0.3", true)] {
        let text =
            format!("[physics]\ndensity_diffusion = \"molteni\"\ndiffusion_delta = {delta}\n");
        config_runs_or_is_refused(d.path(), &text, accepted, ":3: physics.diffusion_delta");
    }
}

#[test]
fn adamis_wall_pass_with_dfsph_is_refused_naming_the_option() {
    // DFSPH's walls are boundary volumes pushed with its own pressures: the wall pass would
    // change nothing it computes, so it is not taken in silence.
    refused(
        &[
            &SHORT_RUN[..],
            &["--solver", "dfsph", "--wall-pressure", "adami"],
        ]
        .concat(),
        "--wall-pressure per-pair with --solver dfsph",
    );
    common::ok(&[&SHORT_RUN[..], &["--wall-pressure", "adami"]].concat());
}

#[test]
fn a_tank_far_larger_than_its_water_is_refused_at_once_naming_its_grid() {
    // The config template's column in a 1000 m × 1000 m tank: one step took 27 s and 11.7 GB
    // (about 10⁹ grid cells), now a refusal before anything is allocated.
    let d = tempfile::tempdir().unwrap();
    let template = sph2d(&["config"]);
    let text = String::from_utf8(template.stdout).unwrap();
    let big: String = text
        .lines()
        .map(|l| {
            if l.starts_with("tank_width_m") {
                "tank_width_m = 1000".to_string()
            } else if l.starts_with("tank_height_m") {
                "tank_height_m = 1000".to_string()
            } else {
                l.to_string()
            }
        })
        .collect::<Vec<_>>()
        .join("\n");
    let config = d.path().join("big.toml");
    std::fs::write(&config, big).unwrap();
    refused(
        &[
            "run",
            "--config",
            config.to_str().unwrap(),
            "--particles",
            "300",
            "--steps",
            "1",
            "-q",
        ],
        "cells for",
    );
}

#[test]
fn overlapping_water_blocks_are_refused_naming_both() {
    // Two identical blocks put every particle on another (a DFSPH run then failed at step 12).
    let d = tempfile::tempdir().unwrap();
    for (blocks, accepted) in [
        (
            "[{ min_m = [0, 0], max_m = [0.1, 0.2] }, { min_m = [0, 0], max_m = [0.1, 0.2] }]",
            false,
        ),
        (
            "[{ min_m = [0, 0], max_m = [0.1, 0.2] }, { min_m = [0.05, 0.1], max_m = [0.2, 0.3] }]",
            false,
        ),
        (
            "[{ min_m = [0, 0], max_m = [0.1, 0.2] }, { min_m = [0.1, 0], max_m = [0.2, 0.1] }]",
            true,
        ),
    ] {
        let text = format!("[geometry]\nblocks = {blocks}\n");
        let needle = "blocks 1 ([0.0, 0.0]..[0.1, 0.2] m) and 2";
        config_runs_or_is_refused(d.path(), &text, accepted, needle);
    }
}

#[test]
fn options_that_would_change_nothing_are_refused_naming_where_they_apply() {
    // Each was taken in silence: a WCSPH run's solve tolerances, seq's workers and stall
    // timeout, the picture interval and colour of a run that draws nothing.
    for (extra, message) in [
        (
            &["--density-tolerance", "0.001"][..],
            "--density-tolerance applies to DFSPH",
        ),
        (
            &["--divergence-tolerance", "0.01"],
            "--divergence-tolerance applies to DFSPH",
        ),
        (
            &["--density-warm-start", "0.5"],
            "--density-warm-start applies to DFSPH",
        ),
        (
            &["--backend", "seq", "--stall-after", "5"],
            "--stall-after applies to the domain backends",
        ),
        (
            &["--backend", "seq", "--workers", "2"],
            "--workers applies to the parallel backends",
        ),
        (&["--every", "0.001"], "--every applies to the frames"),
        (
            &["--color", "pressure"],
            "--color applies to the frames and the GIF",
        ),
    ] {
        refused(&[&SHORT_RUN[..], extra].concat(), message);
    }
    // Where they apply they are taken.
    let d = tempfile::tempdir().unwrap();
    let frames = d.path().join("f");
    for extra in [
        &["--solver", "dfsph", "--density-tolerance", "0.001"][..],
        &["--backend", "channels-domains", "--stall-after", "5"],
        &["--backend", "rayon", "--workers", "2"],
        &[
            "--frames",
            frames.to_str().unwrap(),
            "--every",
            "0.001",
            "--color",
            "pressure",
        ],
    ] {
        common::ok(&[&SHORT_RUN[..], extra].concat());
    }
}

#[test]
fn a_run_ends_on_its_target_time_not_past_it() {
    // A fixed 1 s step ran a run asked to stop at 0.3 s to t = 1 s; DFSPH's adaptive steps
    // passed --until 0.5 by 3.7 ms. The last step is cut to the target.
    let d = tempfile::tempdir().unwrap();
    for (name, extra, until) in [
        ("fixed", &["--dt", "1", "--until", "0.3"][..], 0.3),
        ("dfsph", &["--solver", "dfsph", "--until", "0.05"], 0.05),
        ("wcsph", &["--until", "0.0123"], 0.0123),
    ] {
        let out = d.path().join(name);
        let o = sph2d(
            &[
                &[
                    "run",
                    "--particles",
                    "300",
                    "-q",
                    "--out",
                    out.to_str().unwrap(),
                ][..],
                extra,
            ]
            .concat(),
        );
        assert!(
            o.status.success(),
            "{name}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        let info: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(out.join("run.json")).unwrap()).unwrap();
        assert_eq!(
            info["summary"]["simulated_time_s"].as_f64(),
            Some(until),
            "{name}"
        );
        let series = std::fs::read_to_string(out.join("series.csv")).unwrap();
        let last: Vec<&str> = series.lines().last().unwrap().split(',').collect();
        assert_eq!(last[1].parse::<f64>().unwrap(), until, "{name}: {series}");
    }
}

#[test]
fn a_run_that_diverges_fails_at_its_checkpoint_rather_than_write_one_its_resume_refuses() {
    // A fixed 5 ms step blows the dam break up; its checkpoints held particles its own resume
    // refused (a density of 32 tonnes per cubic metre).
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("o");
    let o = sph2d(&[
        "run",
        "--particles",
        "300",
        "--dt",
        "0.005",
        "--until",
        "0.5",
        "--checkpoint-every",
        "0.05",
        "--backend",
        "seq",
        "-q",
        "--out",
        out.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains("the run has diverged") && err.contains("particle"),
        "{err}"
    );
    for checkpoint in std::fs::read_dir(out.join("checkpoints")).unwrap() {
        let path = checkpoint.unwrap().path();
        common::ok(&["resume", path.to_str().unwrap(), "--steps", "5", "-q"]);
    }
}

#[test]
fn a_run_json_with_a_length_or_gravity_no_run_writes_is_refused_by_its_readers() {
    // plot-front drew a run.json with column_width_m 0 or -1 or gravity 0: the curve silently
    // missing.
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("r");
    short_run(out.to_str().unwrap(), &[]);
    let original = std::fs::read_to_string(out.join("run.json")).unwrap();
    let mut info: serde_json::Value = serde_json::from_str(&original).unwrap();
    let svg = d.path().join("f.svg");
    for (key, value) in [
        ("column_width_m", 0.0),
        ("column_width_m", -1.0),
        ("gravity_m_s2", 0.0),
    ] {
        let kept = info[key].clone();
        info[key] = serde_json::json!(value);
        std::fs::write(out.join("run.json"), info.to_string()).unwrap();
        refused(
            &[
                "plot-front",
                out.to_str().unwrap(),
                "-o",
                svg.to_str().unwrap(),
            ],
            &format!("its {key} is {value}"),
        );
        assert!(!svg.exists());
        info[key] = kept;
    }
}

#[test]
fn a_state_file_whose_time_no_run_writes_is_refused() {
    // render drew "t = NaN s" from a state file's (or a checkpoint's) clock.
    let d = tempfile::tempdir().unwrap();
    let state = d.path().join("s.state");
    let png = d.path().join("f.png");
    for time_s in [f64::NAN, -1.0, f64::INFINITY] {
        sph2d::io::state::write(&state, 3, time_s, &[]).unwrap();
        refused(
            &[
                "render",
                state.to_str().unwrap(),
                "-o",
                png.to_str().unwrap(),
            ],
            "gives its time as",
        );
        assert!(!png.exists());
    }
}

#[test]
fn an_output_folder_under_a_file_is_refused_naming_the_file() {
    // `--out afile/sub` said only "File exists (os error 17)".
    let d = tempfile::tempdir().unwrap();
    let file = d.path().join("afile");
    std::fs::write(&file, b"mine").unwrap();
    for option in ["--out", "--frames", "--vtk", "--csv-particles"] {
        let sub = file.join("sub");
        refused(
            &[&SHORT_RUN[..], &[option, sub.to_str().unwrap()]].concat(),
            &format!("{}: it is a file, not a folder", file.display()),
        );
        assert_eq!(std::fs::read(&file).unwrap(), b"mine");
    }
}

#[test]
fn a_command_lines_numbers_are_refused_by_the_option_that_takes_them() {
    // A negative value was taken for another option ("unexpected argument '-1'"); a zero
    // count was refused naming the config key `scenario.particles`; a step count past any
    // useful run was taken (a config refuses it).
    refused(
        &[
            "run",
            "--solver",
            "dfsph",
            "--density-tolerance",
            "-1",
            "-q",
        ],
        "--density-tolerance = -1.0 is out of range",
    );
    refused(
        &["run", "--gravity", "-9.81", "-q"],
        "unexpected argument '--gravity'",
    );
    refused(
        &["run", "--particles", "0", "-q"],
        "'--particles <PARTICLES>': must be at least 1",
    );
    refused(&["bench", "--particles", "400,0"], "must be at least 1");
    refused(
        &["run", "--steps", "18446744073709551615", "-q"],
        "is not in 1..=1000000000000",
    );
    // A config that cannot be read is named without a line: it has none.
    refused(
        &["run", "--config", "/nonexistent/a.toml", "-q"],
        "/nonexistent/a.toml: cannot read",
    );
}
