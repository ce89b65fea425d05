//! `sph2d bench` writes the documented CSV columns and an SVG, and refuses bad lists.
use std::process::Command;

#[test]
fn a_small_sweep_writes_the_csv_and_the_plot() {
    let dir = tempfile::tempdir().unwrap();
    let (csv, svg) = (dir.path().join("b.csv"), dir.path().join("b.svg"));
    let o = Command::new(env!("CARGO_BIN_EXE_sph2d"))
        .args([
            "bench",
            "--backends",
            "seq,rayon,channels",
            "--particles",
            "100,300",
            "--workers",
            "1,2",
            "--snapshot",
            "arc,copy",
            "--steps",
            "3",
            "--warmup",
            "1",
            "--repeat",
            "2",
            "-q",
            "--csv",
            csv.to_str().unwrap(),
            "--plot",
            svg.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    for column in [
        "backend",
        "snapshot",
        "workers",
        "batches",
        "particles",
        "steps",
        "steps_per_s_median",
        "steps_per_s_min",
        "steps_per_s_max",
        "particle_steps_per_s_median",
        "peak_rss_bytes",
    ] {
        assert!(header.contains(&column), "no column {column}");
    }
    // seq once, rayon ×2 worker counts, channels ×2 worker counts ×2 snapshot modes; per count.
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 2 * (1 + 2 + 4));
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    for r in &rows {
        let (median, min, max): (f64, f64, f64) = (
            r[col("steps_per_s_median")].parse().unwrap(),
            r[col("steps_per_s_min")].parse().unwrap(),
            r[col("steps_per_s_max")].parse().unwrap(),
        );
        assert!(min <= median && median <= max && min > 0.0, "{r:?}");
    }
    // Copy mode moves a whole snapshot per message; arc mode only the batches.
    let bytes = |backend: &str, snapshot: &str, workers: &str, particles: &str| -> f64 {
        let r = rows
            .iter()
            .find(|r| r[0] == backend && r[1] == snapshot && r[2] == workers && r[4] == particles)
            .unwrap();
        r[col("message_bytes_per_step")].parse().unwrap()
    };
    let particles = rows[rows.len() - 1][4];
    assert!(bytes("channels", "copy", "2", particles) > bytes("channels", "arc", "2", particles));
    let svg_text = std::fs::read_to_string(&svg).unwrap();
    assert!(svg_text.starts_with("<svg") && svg_text.contains("speed-up"));
}

#[test]
fn a_sweep_of_both_solvers_gives_each_its_rows_and_its_simulated_time() {
    let (text, header) = small_sweep(&[
        "--solvers",
        "wcsph,dfsph",
        "--backends",
        "seq,channels-domains",
        "--workers",
        "2",
    ]);
    let col = |name: &str| header.iter().position(|h| h == name).unwrap();
    let rows: Vec<Vec<&str>> = text
        .lines()
        .skip(1)
        .map(|l| l.split(',').collect())
        .collect();
    assert_eq!(rows.len(), 4, "{text}");
    let simulated = |solver: &str| -> Vec<f64> {
        rows.iter()
            .filter(|r| r[col("solver")] == solver)
            .map(|r| r[col("simulated_s_per_s_median")].parse().unwrap())
            .collect()
    };
    let (wcsph, dfsph) = (simulated("wcsph"), simulated("dfsph"));
    assert_eq!((wcsph.len(), dfsph.len()), (2, 2));
    assert!(wcsph.iter().chain(&dfsph).all(|&s| s > 0.0));
}

#[test]
fn bad_lists_are_refused() {
    for args in [
        vec!["bench", "--particles", "0"],
        vec!["bench", "--workers", "0"],
        vec!["bench", "--batches", "100000000"],
        vec!["bench", "--backends", "seq,gpu"],
        vec!["bench", "--steps", "0"],
    ] {
        let o = Command::new(env!("CARGO_BIN_EXE_sph2d"))
            .args(&args)
            .output()
            .unwrap();
        assert_eq!(o.status.code(), Some(2), "{args:?}");
    }
}

#[test]
fn a_sweep_of_density_diffusions_measures_wcsph_with_each_and_dfsph_once() {
    let (text, header) = small_sweep(&[
        "--solvers",
        "wcsph,dfsph",
        "--density-diffusions",
        "none,fourtakas",
        "--backends",
        "seq",
    ]);
    let col = |name: &str| header.iter().position(|h| h == name).unwrap();
    let mut models: Vec<(String, String)> = text
        .lines()
        .skip(1)
        .map(|l| {
            let r: Vec<&str> = l.split(',').collect();
            (r[col("solver")].into(), r[col("density_diffusion")].into())
        })
        .collect();
    models.sort();
    let expected: Vec<(String, String)> =
        [("dfsph", "none"), ("wcsph", "fourtakas"), ("wcsph", "none")]
            .iter()
            .map(|(a, b)| (a.to_string(), b.to_string()))
            .collect();
    assert_eq!(models, expected);
}

/// `sph2d bench` at 300 particles, 3 timed steps, one repeat, with `args`: its CSV's text and
/// header.
fn small_sweep(args: &[&str]) -> (String, Vec<String>) {
    let dir = tempfile::tempdir().unwrap();
    let csv = dir.path().join("sweep.csv");
    let o = Command::new(env!("CARGO_BIN_EXE_sph2d"))
        .arg("bench")
        .args(args)
        .args([
            "--particles",
            "300",
            "--steps",
            "3",
            "--warmup",
            "1",
            "--repeat",
            "1",
            "-q",
        ])
        .arg("--csv")
        .arg(&csv)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = std::fs::read_to_string(&csv).unwrap();
    let header = text
        .lines()
        .next()
        .unwrap()
        .split(',')
        .map(String::from)
        .collect();
    (text, header)
}

#[test]
fn bench_options_that_would_change_nothing_are_refused() {
    // `--steps 3 --seconds 5` measured 3 steps; `--domains 5` over seq and rayon measured
    // neither with domains: both taken in silence.
    for (args, message) in [
        (
            vec!["bench", "--steps", "3", "--seconds", "5"],
            "--seconds applies to a measurement whose --steps is not given",
        ),
        (
            vec!["bench", "--backends", "seq,rayon", "--domains", "5"],
            "--domains applies to channels-domains and actix-domains",
        ),
        (
            vec![
                "bench",
                "--backends",
                "seq,channels-domains",
                "--batches",
                "4",
            ],
            "--batches applies to rayon",
        ),
        (
            vec!["bench", "--backends", "seq,rayon", "--snapshot", "copy"],
            "--snapshot applies to the actor backends",
        ),
    ] {
        let o = Command::new(env!("CARGO_BIN_EXE_sph2d"))
            .args(&args)
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(message), "{args:?}: {err}");
    }
}
