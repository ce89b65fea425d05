//! Pictures, files for other tools, configs and checkpoints, as a user meets them.
mod common;

use common::{ok, sph2d};
use std::path::Path;

fn files(dir: &Path, ext: &str) -> Vec<std::path::PathBuf> {
    let mut v: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == ext))
        .collect();
    v.sort();
    v
}

#[test]
fn frames_gif_vtk_and_particle_csv() {
    let d = tempfile::tempdir().unwrap();
    let p = |name: &str| d.path().join(name).to_str().unwrap().to_string();
    ok(&[
        "run",
        "--particles",
        "300",
        "--until",
        "0.02",
        "--every",
        "0.005",
        "-q",
        "--backend",
        "seq",
        "--frames",
        &p("frames"),
        "--gif",
        &p("run.gif"),
        "--vtk",
        &p("vtk"),
        "--csv-particles",
        &p("csv"),
        "--color",
        "pressure",
    ]);
    // t = 0, 0.005, 0.01, 0.015 and 0.02 (give or take the last step).
    let frames = files(&d.path().join("frames"), "png");
    assert!((4..=6).contains(&frames.len()), "{frames:?}");
    for f in &frames {
        assert_eq!(&std::fs::read(f).unwrap()[..8], b"\x89PNG\r\n\x1a\n");
    }
    assert_eq!(
        &std::fs::read(d.path().join("run.gif")).unwrap()[..6],
        b"GIF89a"
    );
    let vtps = files(&d.path().join("vtk"), "vtp");
    assert_eq!(vtps.len(), frames.len());
    let pvd = std::fs::read_to_string(d.path().join("vtk/particles.pvd")).unwrap();
    for v in &vtps {
        assert!(pvd.contains(v.file_name().unwrap().to_str().unwrap()));
    }
    let vtp = std::fs::read_to_string(&vtps[1]).unwrap();
    for field in [
        "velocity_m_s",
        "density_kg_m3",
        "pressure_pa",
        "NumberOfPoints",
    ] {
        assert!(vtp.contains(field), "{field}");
    }
    let csvs = files(&d.path().join("csv"), "csv");
    assert_eq!(csvs.len(), frames.len());
    let text = std::fs::read_to_string(&csvs[0]).unwrap();
    assert!(text.starts_with("id,x_m,y_m,vx_m_s,vy_m_s,density_kg_m3,pressure_pa\n"));
    let rows = text.lines().count() - 1;
    assert!(rows > 250, "{rows} particles");
}

#[test]
fn render_draws_a_saved_state_and_refuses_a_mismatched_one() {
    let d = tempfile::tempdir().unwrap();
    let state = d.path().join("s.state");
    let png = d.path().join("s.png");
    ok(&[
        "run",
        "--particles",
        "300",
        "--steps",
        "20",
        "-q",
        "--save-state",
        state.to_str().unwrap(),
    ]);
    ok(&[
        "render",
        state.to_str().unwrap(),
        "-o",
        png.to_str().unwrap(),
        "--particles",
        "300",
    ]);
    assert_eq!(&std::fs::read(&png).unwrap()[..4], b"\x89PNG");
    let o = sph2d(&[
        "render",
        state.to_str().unwrap(),
        "-o",
        d.path().join("x.png").to_str().unwrap(),
    ]);
    assert_eq!(
        o.status.code(),
        Some(2),
        "10,000 particles expected, 300 found"
    );
    assert!(!d.path().join("x.png").exists());
}

#[test]
fn a_config_file_sets_the_run_and_options_override_it() {
    let d = tempfile::tempdir().unwrap();
    let config = d.path().join("c.toml");
    let out = d.path().join("out");
    let template = sph2d(&["config", "--scenario", "drop"]);
    assert!(template.status.success());
    let text = String::from_utf8(template.stdout)
        .unwrap()
        .replace("particles = 10000", "particles = 300");
    std::fs::write(&config, text).unwrap();
    ok(&[
        "run",
        "--config",
        config.to_str().unwrap(),
        "--steps",
        "5",
        "-q",
        "--backend",
        "seq",
        "--out",
        out.to_str().unwrap(),
    ]);
    let info: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("run.json")).unwrap()).unwrap();
    assert_eq!(info["scenario"], "drop");
    assert_eq!(
        info["backend"], "seq",
        "the option overrides the file's actix"
    );
    assert!(info["fluid_particles"].as_u64().unwrap() < 400);
    // A bad file: one line naming the file, the line and the key; status 2.
    std::fs::write(&config, "[physics]\nviscosity_alpha = -1\n").unwrap();
    let o = sph2d(&["run", "--config", config.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        err.contains("c.toml:2") && err.contains("physics.viscosity_alpha"),
        "{err}"
    );
    // A resolution the machine cannot hold is refused with the file's line too.
    std::fs::write(
        &config,
        "[scenario]\nname = \"dam-break\"\nparticles = 2000000000\n",
    )
    .unwrap();
    let o = sph2d(&["run", "--config", config.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2));
    assert!(err.contains("c.toml:3") && err.contains("MiB"), "{err}");
    // And one whose grid would pass 32-bit cell indices.
    std::fs::write(
        &config,
        "[scenario]\nname = \"dam-break\"\nparticles = 100000000000\n",
    )
    .unwrap();
    let o = sph2d(&["run", "--config", config.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2));
    assert!(err.contains("c.toml:3") && err.contains("32-bit"), "{err}");
    let o = sph2d(&["scenarios"]);
    let list = String::from_utf8_lossy(&o.stdout);
    assert!(list.contains("dam-break") && list.contains("hydrostatic") && list.contains("drop"));
}

#[test]
fn a_resumed_run_ends_bit_for_bit_like_an_uninterrupted_one() {
    let d = tempfile::tempdir().unwrap();
    let p = |name: &str| d.path().join(name).to_str().unwrap().to_string();
    let common = ["run", "--particles", "500", "--steps", "300", "-q"];
    ok(&[
        &common[..],
        &[
            "--backend",
            "seq",
            "--out",
            &p("a"),
            "--save-state",
            &p("a.state"),
        ],
    ]
    .concat());
    // The same run with checkpoints (about every 40 steps), on another backend.
    ok(&[
        &common[..],
        &[
            "--backend",
            "actix",
            "--workers",
            "2",
            "--out",
            &p("b"),
            "--checkpoint-every",
            "0.002",
        ],
    ]
    .concat());
    let checkpoints = files(&d.path().join("b/checkpoints"), "ckpt");
    assert_eq!(
        checkpoints.len(),
        3,
        "the last three are kept: {checkpoints:?}"
    );
    // Resume from the oldest kept one, into a copy of the run's folder, with another backend and
    // worker count.
    let copy = d.path().join("c");
    std::fs::create_dir(&copy).unwrap();
    for file in ["series.csv", "run.json"] {
        std::fs::copy(d.path().join("b").join(file), copy.join(file)).unwrap();
    }
    ok(&[
        "resume",
        checkpoints[0].to_str().unwrap(),
        "--backend",
        "channels",
        "--workers",
        "3",
        "--out",
        &p("c"),
        "--save-state",
        &p("c.state"),
        // The copied run had finished: redoing its end is a rewrite, and must be asked for.
        "--overwrite",
        "-q",
    ]);
    assert!(std::fs::read(p("a.state")).unwrap() == std::fs::read(p("c.state")).unwrap());
    // And the resumed series, cut at the checkpoint and continued, is the uninterrupted one.
    assert_eq!(
        std::fs::read_to_string(d.path().join("a/series.csv")).unwrap(),
        std::fs::read_to_string(copy.join("series.csv")).unwrap()
    );
}

#[test]
fn a_damaged_or_foreign_checkpoint_is_refused() {
    use sph2d::io::checkpoint;
    use sph2d::runner::CheckpointHeader;
    let d = tempfile::tempdir().unwrap();
    let out = d.path().join("out");
    ok(&[
        "run",
        "--particles",
        "300",
        "--steps",
        "30",
        "-q",
        "--backend",
        "seq",
        "--out",
        out.to_str().unwrap(),
        "--checkpoint-every",
        "0.0005",
    ]);
    let good = files(&out.join("checkpoints"), "ckpt").pop().unwrap();
    let bytes = std::fs::read(&good).unwrap();
    let bad = d.path().join("bad.ckpt");
    let refused = |content: &[u8], needle: &str| {
        std::fs::write(&bad, content).unwrap();
        let o = sph2d(&["resume", bad.to_str().unwrap(), "-q"]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{needle}: {err}");
        assert!(err.contains(needle), "{needle}: {err}");
    };
    refused(&bytes[..bytes.len() / 2], "truncated or corrupt");
    let mut flipped = bytes.clone();
    flipped[bytes.len() - 100] ^= 0x40;
    refused(&flipped, "truncated or corrupt");
    let mut version = bytes.clone();
    version[8] = 9;
    refused(&version, "version 9");
    refused(b"hello, I am not a checkpoint", "not an sph2d checkpoint");
    // A well-formed checkpoint whose header names another scenario than its particles.
    let mut c: checkpoint::Checkpoint<CheckpointHeader> = checkpoint::read(&good).unwrap();
    c.header.spec.scenario = sph2d::scenario::ScenarioKind::Hydrostatic;
    c.header.spec.geometry = sph2d::scenario::ScenarioKind::Hydrostatic.geometry();
    checkpoint::write(&bad, &c).unwrap();
    let o = sph2d(&["resume", bad.to_str().unwrap(), "-q"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("another scenario"));
}

#[test]
fn a_tall_tank_draws_within_a_bounded_picture() {
    let d = tempfile::tempdir().unwrap();
    // 200 times taller than wide: the picture's height used to overflow a GIF's 16-bit side.
    std::fs::write(
        d.path().join("tall.toml"),
        "[scenario]\nname = \"hydrostatic\"\nparticles = 200\n[geometry]\ntank_width_m = 0.1\ntank_height_m = 20.0\nblocks = [ { min_m = [0, 0], max_m = [0.1, 0.1] } ]\n",
    )
    .unwrap();
    let p = |name: &str| d.path().join(name).to_str().unwrap().to_string();
    let o = sph2d(&[
        "run",
        "--config",
        &p("tall.toml"),
        "--steps",
        "3",
        "-q",
        "--gif",
        &p("a.gif"),
        "--frames",
        &p("frames"),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let frame = files(&d.path().join("frames"), "png").remove(0);
    let (width, height) = image_size(&frame);
    assert!(
        height <= sph2d::render::MAX_HEIGHT_PX && width < 1000,
        "{width} x {height}"
    );
    assert!(height > 1000, "the tank fills the height: {height}");
    assert!(d.path().join("a.gif").is_file());
}

/// A PNG's width and height, from its IHDR chunk.
fn image_size(png: &Path) -> (u32, u32) {
    let bytes = std::fs::read(png).unwrap();
    let be = |at: usize| u32::from_be_bytes(bytes[at..at + 4].try_into().unwrap());
    (be(16), be(20))
}

#[test]
fn a_resume_says_its_gif_and_trace_are_not_continued_and_records_new_ones() {
    let d = tempfile::tempdir().unwrap();
    let p = |name: &str| d.path().join(name).to_str().unwrap().to_string();
    ok(&[
        "run",
        "--particles",
        "300",
        "--steps",
        "20",
        "-q",
        "--backend",
        "seq",
        "--out",
        &p("o"),
        "--checkpoint-every",
        "0.0005",
        "--gif",
        &p("a.gif"),
        "--trace",
        &p("a.json"),
        "--every",
        "0.0005",
    ]);
    let checkpoint = files(&d.path().join("o/checkpoints"), "ckpt").remove(0);
    let checkpoint = checkpoint.to_str().unwrap();
    let o = sph2d(&["resume", checkpoint, "-q", "--steps", "30"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let err = String::from_utf8_lossy(&o.stderr);
    for option in ["--gif", "--trace"] {
        assert!(err.contains(&format!("the run's {option}")), "{err}");
    }
    let checkpoint = files(&d.path().join("o/checkpoints"), "ckpt").remove(0);
    let checkpoint = checkpoint.to_str().unwrap();
    let o = sph2d(&[
        "resume",
        checkpoint,
        "-q",
        "--steps",
        "40",
        "--gif",
        &p("b.gif"),
        "--trace",
        &p("b.json"),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stderr).is_empty());
    assert_eq!(&std::fs::read(p("b.gif")).unwrap()[..3], b"GIF");
    let trace: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(p("b.json")).unwrap()).unwrap();
    assert!(trace.as_array().is_some_and(|events| !events.is_empty()));
}

/// A checkpoint that cannot be written (a file-size limit, as a full disk would) fails the run
/// naming the checkpoint and its cause, on stderr and in run.json.
#[test]
fn a_checkpoint_that_cannot_be_written_fails_the_run_by_name() {
    let dir = tempfile::tempdir().unwrap();
    let line = common::run_failing_to_write(
        dir.path(),
        50,
        &[
            "--particles",
            "2000",
            "--until",
            "0.05",
            "--checkpoint-every",
            "0.01",
            "--out",
            "o",
        ],
    );
    assert!(
        line.contains("cannot write ")
            && line.contains("checkpoint_0000000000.ckpt")
            && line.contains("os error 27"),
        "{line}"
    );
    let info: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("o/run.json")).unwrap())
            .unwrap();
    assert_eq!(info["status"], "failed");
    let left = std::fs::read_dir(dir.path().join("o/checkpoints"))
        .unwrap()
        .count();
    assert_eq!(left, 0, "the failed checkpoint's temporary file is removed");
    assert!(
        info["error"]
            .as_str()
            .is_some_and(|e| e.contains("checkpoint_0000000000.ckpt") && e.contains("os error 27")),
        "{info}"
    );
}

/// A GIF that cannot be finished (a file-size limit, as a full disk would) fails the run in one
/// line naming the GIF and the file system's error once, and run.json says so; no temporary is
/// left.
#[test]
fn a_gif_that_cannot_be_written_fails_the_run_by_name() {
    let dir = tempfile::tempdir().unwrap();
    let line = common::run_failing_to_write(
        dir.path(),
        30,
        &[
            "--particles",
            "300",
            "--steps",
            "100",
            "--gif",
            "g.gif",
            "--out",
            "o",
        ],
    );
    assert!(
        line.starts_with("sph2d: error: cannot write ")
            && line.ends_with("g.gif: File too large (os error 27)")
            && line.matches("os error 27").count() == 1,
        "{line}"
    );
    let info: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("o/run.json")).unwrap())
            .unwrap();
    assert_eq!(info["status"], "failed", "{info}");
    assert_eq!(
        common::names_in(dir.path()),
        ["o"],
        "only the run's folder is left"
    );
}

/// A small file system of its own, unmounted when dropped; `None` where this process may not
/// mount one (not root), where the test below says so and checks nothing.
struct SmallDisk(tempfile::TempDir);

impl SmallDisk {
    fn mount(bytes: u64) -> Option<Self> {
        let dir = tempfile::tempdir().unwrap();
        let mounted = std::process::Command::new("mount")
            .args(["-t", "tmpfs", "-o", &format!("size={bytes}"), "tmpfs"])
            .arg(dir.path())
            .stderr(std::process::Stdio::null())
            .status()
            .is_ok_and(|s| s.success());
        mounted.then_some(Self(dir))
    }
}

impl Drop for SmallDisk {
    fn drop(&mut self) {
        let _ = std::process::Command::new("umount")
            .arg(self.0.path())
            .status();
    }
}

#[test]
fn a_run_that_fills_its_disk_says_so_in_its_run_json() {
    // run.json stayed "running": its last record needed blocks the full disk no longer had.
    let Some(disk) = SmallDisk::mount(256 << 10) else {
        eprintln!("not checked: this process may not mount a small file system");
        return;
    };
    let out = disk.0.path().join("v");
    let o = sph2d(&[
        "run",
        "--scenario",
        "lobovsky",
        "--particles",
        "2000",
        "--until",
        "0.6",
        "-q",
        "--out",
        out.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("No space left on device"), "{err}");
    let info: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("run.json")).unwrap()).unwrap();
    assert_eq!(info["status"], "failed", "{info}");
    let why = info["error"].as_str().unwrap();
    assert!(why.contains("No space left on device"), "{why}");
}
