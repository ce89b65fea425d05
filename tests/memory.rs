//! The memory estimate a run is checked against is what it allocates, and a run that would not
//! fit (in the machine, or under `ulimit -v`) is refused with the estimate and the limit.
use std::path::Path;
use std::process::Command;

/// Runs sph2d for two steps, saving its state and writing run.json into `o`, and returns its peak
/// resident memory in bytes and its run.json.
fn peak_rss(dir: &Path, args: &[&str]) -> (f64, serde_json::Value) {
    let out = dir.join("o");
    let _ = std::fs::remove_dir_all(&out);
    let mut all = vec!["--steps", "2", "--save-state", "s.state", "--out", "o"];
    all.extend(args);
    let peak = peak_rss_of(dir, &all);
    let info =
        serde_json::from_str(&std::fs::read_to_string(out.join("run.json")).unwrap()).unwrap();
    (peak, info)
}

/// Runs `sph2d run -q args` to completion in `dir` and returns its peak resident memory in bytes.
fn peak_rss_of(dir: &Path, args: &[&str]) -> f64 {
    let mut command = Command::new(env!("CARGO_BIN_EXE_sph2d"));
    command.current_dir(dir).args(["run", "-q"]).args(args);
    let (status, peak) = status_and_peak(command);
    assert_eq!(status, 0, "{args:?} failed");
    peak
}

/// Runs `command` to its end: its wait status and peak resident memory in bytes.
fn status_and_peak(mut command: Command) -> (i32, f64) {
    // Reaped by wait4 below, which std's Child cannot do, and which reports its peak memory.
    #[allow(clippy::zombie_processes)]
    let child = command.spawn().unwrap();
    let mut status = 0;
    // SAFETY: an all-zero rusage is a valid value for wait4 to overwrite.
    let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
    // SAFETY: waits for our own child, writing into the two locals.
    let pid = unsafe { libc::wait4(child.id() as i32, &mut status, 0, &mut usage) };
    assert_eq!(pid, child.id() as i32);
    (status, usage.ru_maxrss as f64 * 1024.0)
}

#[test]
fn the_estimate_matches_the_measured_peak() {
    let d = tempfile::tempdir().unwrap();
    std::fs::write(
        d.path().join("big.toml"),
        // 3.2M cells: under the 4M a grid may have whatever its particles (a larger tank of
        // so little water is refused for its grid, `tests/inputs/checks.rs`).
        "[geometry]\ntank_width_m = 55.0\ntank_height_m = 55.0\n[scenario]\nparticles = 300\n",
    )
    .unwrap();
    // What the process takes whatever it runs: the binary, its libraries, its threads.
    let (baseline, _) = peak_rss(d.path(), &["--particles", "300", "--backend", "seq"]);
    let cases: [&[&str]; 6] = [
        // Dominated by the grid's cells, then by the particles, on each kind of backend (the
        // domains' peak is at the end, where --save-state gathers every particle).
        &["--config", "big.toml", "--backend", "seq"],
        &["--particles", "200000", "--backend", "seq"],
        &[
            "--particles",
            "200000",
            "--backend",
            "actix",
            "--workers",
            "2",
        ],
        &[
            "--particles",
            "200000",
            "--backend",
            "channels",
            "--workers",
            "2",
            "--snapshot",
            "copy",
        ],
        &[
            "--particles",
            "200000",
            "--backend",
            "channels-domains",
            "--workers",
            "2",
        ],
        // DFSPH's step scratch, beside the particles.
        &[
            "--particles",
            "200000",
            "--backend",
            "seq",
            "--solver",
            "dfsph",
        ],
    ];
    for args in cases {
        let (peak, info) = peak_rss(d.path(), args);
        let estimate = info["memory_estimate_bytes"].as_f64().unwrap();
        let used = peak - baseline;
        assert!(estimate > 20e6, "{args:?}: a case large enough to measure");
        assert!(
            used <= 1.1 * estimate && estimate <= 1.5 * used,
            "{args:?}: estimated {:.1} MiB, allocated {:.1} MiB",
            estimate / 1048576.0,
            used / 1048576.0
        );
    }
}

#[test]
fn a_run_that_would_not_fit_is_refused_with_the_estimate_and_the_limit() {
    let d = tempfile::tempdir().unwrap();
    // A 1000 m tank of 30 cm deep water: few particles, but 4×10⁹ grid cells, some 48 GB: its
    // grid is refused before the memory is even estimated, naming the tank.
    std::fs::write(
        d.path().join("huge.toml"),
        "[geometry]\ntank_width_m = 1000.0\ntank_height_m = 1000.0\n[scenario]\nspacing_m = 0.006\n",
    )
    .unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_sph2d"))
        .current_dir(d.path())
        .args(["run", "--config", "huge.toml", "--steps", "1", "-q"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.starts_with("sph2d: error: huge.toml:3: geometry.tank_height_m")
            && err.contains("cells for")
            && err.contains("covers the whole tank"),
        "{err}"
    );
    // Under an address-space limit of 1 GiB, 7 million particles (about 1.1 GB) are refused
    // with the estimate and the limit, where the allocator used to abort with a backtrace.
    let o = Command::new("sh")
        .current_dir(d.path())
        .arg("-c")
        .arg(format!(
            "ulimit -v 1048576 && exec {} run --particles 7000000 --steps 1 -q --backend seq",
            env!("CARGO_BIN_EXE_sph2d")
        ))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("ulimit -v") && err.contains("MiB"), "{err}");
}

#[test]
fn a_domain_run_holds_each_particle_about_twice() {
    // Each domain keeps its particles in two buffers that trade roles, with their columns,
    // neighbour notes and cell indices, and its window's cells. A run whose outputs gather nothing (the series
    // comes from the domains' tallies) stays near that; a domain used to hold a particle up to
    // five times.
    let held = 2 * std::mem::size_of::<sph2d::particle::Particle>()
        + sph2d::solver::Columns::BYTES_PER_PARTICLE
        + sph2d::solver::near::NearRows::BYTES_PER_PARTICLE
        + 4;
    let d = tempfile::tempdir().unwrap();
    let baseline = peak_rss_of(d.path(), &["--particles", "300", "--steps", "2"]);
    let n = 200_000.0;
    for backend in ["channels-domains", "actix-domains"] {
        let peak = peak_rss_of(
            d.path(),
            &[
                "--particles",
                "200000",
                "--steps",
                "20",
                "--backend",
                backend,
                "--workers",
                "2",
                "--out",
                backend,
            ],
        );
        let per_particle = (peak - baseline) / n;
        let held = held as f64;
        assert!(
            (0.9 * held..1.25 * held).contains(&per_particle),
            "{backend}: {per_particle:.0} bytes per particle, {held} held"
        );
    }
}

#[test]
fn a_run_too_large_for_its_backend_is_refused_before_its_particles_are_built() {
    // 10,000,000 particles: their 160 bytes each fit under the limit, the domains' 80 more do
    // not. The refusal must come before the particles (40 bytes each, 400 MB) are allocated.
    let limit_kib = 2 * 1024 * 1024 + 70 * 1024 * 4;
    let mut command = Command::new("sh");
    command
        .args([
            "-c",
            &format!(
                "ulimit -v {limit_kib} && exec {} run -q --particles 10000000 --backend channels-domains --workers 2",
                env!("CARGO_BIN_EXE_sph2d")
            ),
        ])
        .stderr(std::process::Stdio::null());
    let (status, peak) = status_and_peak(command);
    assert!(
        libc::WIFEXITED(status) && libc::WEXITSTATUS(status) == 2,
        "{status}"
    );
    let peak_mib = peak / 1048576.0;
    assert!(
        peak_mib < 100.0,
        "peak {peak_mib:.0} MiB before the refusal"
    );
}

#[test]
fn a_grid_past_32_bit_cell_indices_is_refused_for_the_tank() {
    let d = tempfile::tempdir().unwrap();
    // A 1000 m tank at a 5 mm spacing: 6·10⁹ cells, past what a u32 cell index reaches.
    std::fs::write(
        d.path().join("huge.toml"),
        "[geometry]\ntank_width_m = 1000.0\ntank_height_m = 1000.0\n[scenario]\nspacing_m = 0.005\n",
    )
    .unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_sph2d"))
        .current_dir(d.path())
        .args(["run", "--config", "huge.toml", "--steps", "1", "-q"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.starts_with("sph2d: error: huge.toml:3: geometry.tank_height_m")
            && err.contains("32-bit cell indices")
            && err.contains("covers the whole tank"),
        "{err}"
    );
}

#[test]
fn a_trace_is_finished_without_holding_it_in_memory() {
    // The trace's last pass adds the message arrows: it used to parse the whole recording into
    // memory, about 14 times its size. Now it streams: the peak stays far below the file.
    let d = tempfile::tempdir().unwrap();
    let trace = d.path().join("t.json");
    let mut command = Command::new(env!("CARGO_BIN_EXE_sph2d"));
    command.current_dir(d.path()).args([
        "run",
        "-q",
        "--particles",
        "2000",
        "--steps",
        "3000",
        "--backend",
        "channels",
        "--workers",
        "2",
        "--trace",
        "t.json",
    ]);
    let (status, peak) = status_and_peak(command);
    assert_eq!(status, 0);
    let size = std::fs::metadata(&trace).unwrap().len() as f64;
    assert!(size > 10e6, "a trace of {:.1} MB", size / 1e6);
    assert!(
        peak < 0.75 * size,
        "peak {:.1} MB for a trace of {:.1} MB",
        peak / 1e6,
        size / 1e6
    );
}
