//! The wall pressure sensors through the command line: `sensors.csv` is the same bytes on every
//! backend, and a resume cuts it at the checkpoint and continues it as an uninterrupted run.
#[path = "../common.rs"]
mod common;
mod resume;

use common::ok;
use std::path::Path;

/// A lobovsky run whose sensors are one on the impact wall (dry for these few steps) and two on
/// the wall behind the column (wet from the start); with probes of 10 points (the default), 4,
/// and none.
const SENSORS: &str = r#"
[[sensors]]
name = "impact"
wall = "right"
at_m = 0.003
face_m = 0.0045

[[sensors]]
name = "back_low"
wall = "left"
at_m = 0.02
face_m = 0.01
probe_points = 4

[[sensors]]
name = "back_high"
wall = "left"
at_m = 0.2
face_m = 0.01
probe_points = 0
"#;

fn run(dir: &Path, name: &str, backend: &[&str], extra: &[&str]) -> Vec<u8> {
    let config = dir.join("sensors.toml");
    std::fs::write(&config, SENSORS).unwrap();
    let out = dir.join(name);
    let args = [
        &[
            "run",
            "--scenario",
            "lobovsky",
            "--particles",
            "800",
            "--steps",
            "120",
            "--config",
            config.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "-q",
        ][..],
        backend,
        extra,
    ]
    .concat();
    ok(&args);
    std::fs::read(out.join("sensors.csv")).unwrap()
}

#[test]
fn the_sensors_file_is_the_same_bytes_on_every_backend() {
    let d = tempfile::tempdir().unwrap();
    let seq = run(d.path(), "seq", &["--backend", "seq"], &[]);
    let text = String::from_utf8(seq.clone()).unwrap();
    let mut lines = text.lines();
    assert_eq!(
        lines.next().unwrap(),
        "step,time_s,t_star,impact_pa,impact_star,impact_probe_pa,impact_probe_star,back_low_pa,back_low_star,back_low_probe_pa,back_low_probe_star,back_high_pa,back_high_star"
    );
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    assert_eq!(rows.len(), 120, "a row per step");
    assert!(rows.iter().enumerate().all(|(i, r)| r[0] == (i + 1) as f64));
    let last = rows.last().unwrap();
    // The impact wall is dry and reads 0, its probe too; the back wall reads the column's
    // pressure, deeper more, its probe as its load within the start's acoustic transient (the
    // level is the hydrostatic test's to check).
    assert_eq!((last[3], last[5]), (0.0, 0.0));
    let (low, low_probe, high) = (last[7], last[9], last[11]);
    assert!(high > 0.0 && low > 2.0 * high, "{low} {high}");
    assert!((low_probe / low - 1.0).abs() < 0.3, "{low_probe} {low}");
    for (name, backend) in [
        ("rayon", &["--backend", "rayon", "--workers", "2"][..]),
        ("actix", &["--backend", "actix", "--workers", "3"]),
        (
            "channels",
            &["--backend", "channels", "--workers", "2", "--batches", "5"],
        ),
        (
            "domains2",
            &["--backend", "channels-domains", "--workers", "2"],
        ),
        (
            "domains7",
            &[
                "--backend",
                "actix-domains",
                "--workers",
                "2",
                "--domains",
                "7",
            ],
        ),
    ] {
        assert!(
            run(d.path(), name, backend, &[]) == seq,
            "{name} differs from seq"
        );
    }
    // The preset's density is the continuity equation's (with Fourtakas's diffusion), which
    // reads the neighbours' densities of the step's start; summation density is as alike.
    let summation = ["--density-diffusion", "none"];
    let preset = seq.clone();
    let seq = run(d.path(), "diffusion-seq", &["--backend", "seq"], &summation);
    assert!(seq != preset, "the diffusion changed nothing");
    for (name, backend) in [
        (
            "diffusion-rayon",
            &["--backend", "rayon", "--workers", "2"][..],
        ),
        (
            "diffusion-domains",
            &[
                "--backend",
                "channels-domains",
                "--workers",
                "2",
                "--domains",
                "5",
            ],
        ),
    ] {
        assert!(
            run(d.path(), name, backend, &summation) == seq,
            "{name} differs from seq"
        );
    }
    // DFSPH's sensors read its density solve's pressure, as alike on every backend.
    // (the preset's diffusion is WCSPH's: DFSPH runs the preset without it)
    let dfsph = ["--solver", "dfsph"];
    let seq = run(d.path(), "dfsph-seq", &["--backend", "seq"], &dfsph);
    assert!(seq != run(d.path(), "wcsph", &["--backend", "seq"], &[]));
    let domains = [
        "--backend",
        "channels-domains",
        "--workers",
        "2",
        "--domains",
        "3",
    ];
    assert!(run(d.path(), "dfsph-domains", &domains, &dfsph) == seq);
}

#[test]
fn a_resume_cuts_the_sensors_file_at_its_checkpoint_and_continues_it() {
    let d = tempfile::tempdir().unwrap();
    let whole = run(d.path(), "whole", &["--backend", "seq"], &[]);
    run(
        d.path(),
        "parts",
        &["--backend", "seq"],
        &["--checkpoint-every", "0.002"],
    );
    let mut checkpoints: Vec<_> = std::fs::read_dir(d.path().join("parts/checkpoints"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    checkpoints.sort();
    let first = &checkpoints[0];
    ok(&[
        "resume",
        first.to_str().unwrap(),
        "--backend",
        "channels-domains",
        "--workers",
        "2",
        "--overwrite",
        "-q",
    ]);
    assert!(std::fs::read(d.path().join("parts/sensors.csv")).unwrap() == whole);
    // The sampled file, written anew from the rows kept, continues to the same bytes.
    let sampled =
        |run: &str| std::fs::read(d.path().join(run).join("sensors_sampled.csv")).unwrap();
    assert!(sampled("parts") == sampled("whole"));
    assert!(
        sampled("whole").len() > 1000,
        "120 steps of ~0.1 ms are samples at 20 kHz"
    );
    // The summary's peaks continue across the resume: the uninterrupted run's.
    let peaks = |run: &str| {
        let text = std::fs::read_to_string(d.path().join(run).join("run.json")).unwrap();
        let json: serde_json::Value = serde_json::from_str(&text).unwrap();
        json["summary"]["sensor_peaks"].clone()
    };
    let whole_peaks = peaks("whole");
    // A peak a reading: each load, and each probe.
    let names: Vec<&str> = whole_peaks
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p["name"].as_str().unwrap())
        .collect();
    assert_eq!(
        names,
        [
            "impact",
            "impact_probe",
            "back_low",
            "back_low_probe",
            "back_high"
        ]
    );
    assert!(whole_peaks[3]["pressure_pa"].as_f64().unwrap() > 0.0);
    assert_eq!(peaks("parts"), whole_peaks);
}

#[test]
fn the_summary_names_each_sensors_peak() {
    let d = tempfile::tempdir().unwrap();
    let o = common::sph2d_in(
        d.path(),
        &[
            "run",
            "--scenario",
            "lobovsky",
            "--particles",
            "500",
            "--steps",
            "20",
            "--backend",
            "seq",
        ],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let out = String::from_utf8_lossy(&o.stdout);
    let line = out
        .lines()
        .find(|l| l.starts_with("sensor peaks: "))
        .unwrap_or_default();
    for name in ["S1 ", "S2 ", "S3 ", "S4 ", "S1_probe ", "S4_probe "] {
        assert!(line.contains(name), "{out}");
    }
}

#[test]
fn density_diffusion_with_dfsph_is_refused_as_bad_input() {
    let d = tempfile::tempdir().unwrap();
    let o = common::sph2d_in(
        d.path(),
        &[
            "run",
            "--solver",
            "dfsph",
            "--density-diffusion",
            "molteni",
            "--steps",
            "1",
            "--out",
            "o",
        ],
    );
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("--density-diffusion none with --solver dfsph"),
        "{err}"
    );
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(!d.path().join("o").exists());
}

#[test]
fn water_height_scales_the_lobovsky_tank_and_is_refused_elsewhere() {
    let d = tempfile::tempdir().unwrap();
    let o = common::sph2d_in(
        d.path(),
        &[
            "run",
            "--scenario",
            "lobovsky",
            "--water-height",
            "0.6",
            "--particles",
            "600",
            "--steps",
            "2",
            "--out",
            "big",
            "-q",
        ],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let info: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.path().join("big/run.json")).unwrap())
            .unwrap();
    let width = info["tank_width_m"].as_f64().unwrap();
    assert!((width - 3.22).abs() < 1e-4, "{width}");
    for args in [
        &["run", "--water-height", "0.6", "--steps", "1", "--out", "o"][..],
        &[
            "run",
            "--scenario",
            "lobovsky",
            "--water-height",
            "0",
            "--steps",
            "1",
            "--out",
            "o",
        ],
    ] {
        let o = common::sph2d_in(d.path(), args);
        assert_eq!(o.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(
            err.contains("--water-height") && err.lines().count() == 1,
            "{err}"
        );
        assert!(!d.path().join("o").exists());
    }
}

#[test]
fn plot_pressure_reads_each_reading_against_a_reference_and_refuses_a_bad_one() {
    let d = tempfile::tempdir().unwrap();
    let run = d.path().join("tank");
    let s = |p: &Path| p.to_str().unwrap().to_string();
    ok(&[
        "run",
        "--scenario",
        "lobovsky",
        "--particles",
        "500",
        "--until",
        "0.5",
        "--backend",
        "seq",
        "--out",
        &s(&run),
        "-q",
    ]);
    // A reference of S1 alone: a triangle of 3 at T = 2.45, every 0.01 in T.
    let reference = d.path().join("reference.csv");
    let mut text = String::from("# made up\nt_star,P1,front_x_over_H\n");
    for i in 0..=700 {
        let t = i as f64 * 0.01;
        let p = (3.0 - 30.0 * (t - 2.45).abs()).max(0.0);
        text += &format!("{t},{p},2\n");
    }
    std::fs::write(&reference, text).unwrap();
    let svg = d.path().join("p.svg");
    let plot = || {
        common::sph2d_in(
            d.path(),
            &[
                "plot-pressure",
                &s(&run),
                "-o",
                &s(&svg),
                "--reference",
                &s(&reference),
            ],
        )
    };
    let o = plot();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let out = String::from_utf8_lossy(&o.stdout);
    let line = |start: &str| {
        out.lines()
            .find(|l| l.starts_with(start))
            .unwrap_or_else(|| panic!("no {start:?} in {out}"))
            .to_string()
    };
    // The run reaches T = 2.86: its first impact is read, at 20 kHz and at the reference's rate.
    for reading in ["S1 ", "S1_probe ", "S4 "] {
        let l = line(reading);
        assert!(
            l.contains(" peak ") && l.contains("every 0.010 in T: peak"),
            "{l}"
        );
    }
    assert!(line("S1 ").contains("RMS from the reference"), "{out}");
    assert!(
        !line("S2 ").contains("RMS"),
        "the reference has no P2: {out}"
    );
    assert!(
        out.contains("S1         peak 3.00 at 2.450") && out.contains("(the reference)"),
        "{out}"
    );
    let drawn = std::fs::read_to_string(&svg).unwrap();
    assert!(drawn.contains("reference") && drawn.contains("probe"));
    // plot-peaks: the run's peaks at its H/dx beside the reference's, named by its file.
    let peaks_svg = d.path().join("peaks.svg");
    let peaks = |every: &str| {
        common::sph2d_in(
            d.path(),
            &[
                "plot-peaks",
                &s(&run),
                "-o",
                &s(&peaks_svg),
                "--reference",
                &s(&reference),
                "--every",
                every,
            ],
        )
    };
    let o = peaks("0.01");
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(
        out.contains("(wcsph, H/dx = ") && out.contains(": S1 "),
        "{out}"
    );
    let drawn = std::fs::read_to_string(&peaks_svg).unwrap();
    assert!(drawn.contains("reference: 3.00") && drawn.contains("sph2d wcsph, probe"));
    let o = peaks("0");
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--every is 0"));
    // A reference with a row of text is refused, naming its line, and draws nothing.
    std::fs::remove_file(&svg).unwrap();
    std::fs::write(&reference, "t_star,P1\n0,0\n0.01,x\n").unwrap();
    let o = plot();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("reference.csv") && err.contains("line 3") && err.lines().count() == 1,
        "{err}"
    );
    assert!(!svg.exists());
}
