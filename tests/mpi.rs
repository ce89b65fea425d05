//! `--backend mpi` under `mpirun`: the same bits as `seq` for 1 to 4 ranks on every scenario
//! (rebalancing on), checkpoints crossing between MPI and the single-process backends, and a
//! rank that fails or is killed ending the whole job. Needs OpenMPI's `mpirun` on the PATH and a
//! build with `--features mpi` (`.ci/run` installs and builds both).
#![cfg(feature = "mpi")]
mod common;

use sph2d::backend::{BackendConfig, BackendKind, SnapshotMode};
use sph2d::scenario::ScenarioKind;
use sph2d::sim::Simulation;
use sph2d::solver::{FaultInjection, FaultKind, Phase};
use std::path::Path;
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

/// `mpirun -np ranks program args...`, as root and with more ranks than cores if need be.
fn mpirun(ranks: usize, program: &Path, args: &[&str]) -> Command {
    let mut command = Command::new("mpirun");
    command
        .args(["--allow-run-as-root", "--oversubscribe", "-np"])
        .arg(ranks.to_string())
        .arg(program)
        .args(args);
    command
}

/// What a failing job printed, and its status where `mpirun` gave one: `None` where `mpirun`
/// was still waiting `within` after every rank it started had exited, and was killed. Open MPI's
/// launcher can miss the exits of ranks that abort at about the same time
/// (open-mpi/ompi-release#101, open-mpi/ompi#3380): the job has ended, every rank of it, and
/// only the launcher's status is lost. Panics if a rank is still running then.
fn failed_job(mut command: Command, within: Duration) -> (Option<i32>, String) {
    let mut child = command
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut stderr = child.stderr.take().unwrap();
    let reader = std::thread::spawn(move || {
        let mut text = String::new();
        std::io::Read::read_to_string(&mut stderr, &mut text).unwrap();
        text
    });
    let deadline = Instant::now() + within;
    let status = loop {
        if let Some(status) = child.try_wait().unwrap() {
            break status.code();
        }
        if Instant::now() >= deadline {
            let ranks = children_states(child.id());
            child.kill().unwrap();
            child.wait().unwrap();
            assert!(
                ranks.iter().all(|state| state == "Z"),
                "ranks still running after {within:?}: {ranks:?}"
            );
            eprintln!("mpirun outlived its ranks, which had all exited; killed");
            break None;
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    (status, reader.join().unwrap())
}

/// The states (`/proc/PID/stat`'s third field: `Z` for an exited process not yet reaped) of
/// the processes whose parent is `parent`.
fn children_states(parent: u32) -> Vec<String> {
    let Ok(entries) = std::fs::read_dir("/proc") else {
        return Vec::new();
    };
    entries
        .filter_map(|e| {
            let stat = std::fs::read_to_string(e.ok()?.path().join("stat")).ok()?;
            // After the command's name, which is in parentheses and may hold spaces.
            let fields: Vec<&str> = stat[stat.rfind(')')? + 2..].split(' ').collect();
            (fields.get(1)?.parse::<u32>().ok()? == parent).then(|| fields[0].to_string())
        })
        .collect()
}

fn sph2d_mpi(ranks: usize, args: &[&str]) -> Output {
    let o = mpirun(ranks, Path::new(env!("CARGO_BIN_EXE_sph2d")), args)
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "mpirun -np {ranks} sph2d {args:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    o
}

#[test]
fn every_rank_count_gives_seqs_bits_on_every_scenario() {
    let d = tempfile::tempdir().unwrap();
    let p = |name: &str| d.path().join(name).to_str().unwrap().to_string();
    for scenario in ["dam-break", "hydrostatic", "drop"] {
        let run = ["run", "-q", "--scenario", scenario, "--particles", "1500"];
        let run = [&run[..], &["--steps", "300"]].concat();
        common::ok(&[&run[..], &["--backend", "seq", "--save-state", &p("seq")]].concat());
        for ranks in 1..=4 {
            let state = p(&format!("{scenario}-{ranks}"));
            sph2d_mpi(
                ranks,
                &[&run[..], &["--backend", "mpi", "--save-state", &state]].concat(),
            );
            assert!(
                std::fs::read(&state).unwrap() == std::fs::read(p("seq")).unwrap(),
                "{scenario} on {ranks} ranks differs from seq"
            );
        }
    }
}

#[test]
fn dfsph_on_every_rank_count_gives_seqs_bits_and_iterations() {
    let d = tempfile::tempdir().unwrap();
    let p = |name: &str| d.path().join(name).to_str().unwrap().to_string();
    let series = |dir: &str| std::fs::read_to_string(Path::new(dir).join("series.csv")).unwrap();
    for scenario in ["dam-break", "hydrostatic", "drop"] {
        let run = ["run", "-q", "--scenario", scenario, "--particles", "900"];
        let run = [&run[..], &["--steps", "60", "--solver", "dfsph"]].concat();
        let seq_out = p(&format!("{scenario}-seq-out"));
        common::ok(
            &[
                &run[..],
                &[
                    "--backend",
                    "seq",
                    "--save-state",
                    &p("seq"),
                    "--out",
                    &seq_out,
                ],
            ]
            .concat(),
        );
        for ranks in 1..=4 {
            let state = p(&format!("{scenario}-{ranks}"));
            let out = p(&format!("{scenario}-{ranks}-out"));
            sph2d_mpi(
                ranks,
                &[
                    &run[..],
                    &["--backend", "mpi", "--save-state", &state, "--out", &out],
                ]
                .concat(),
            );
            assert!(
                std::fs::read(&state).unwrap() == std::fs::read(p("seq")).unwrap(),
                "DFSPH {scenario} on {ranks} ranks differs from seq"
            );
            // The series, with each row's iterations, is the same file.
            assert_eq!(
                series(&out),
                series(&seq_out),
                "{scenario} on {ranks} ranks"
            );
        }
    }
}

#[test]
fn rebalanced_ranks_give_seqs_bits() {
    let d = tempfile::tempdir().unwrap();
    let p = |name: &str| d.path().join(name).to_str().unwrap().to_string();
    // The column spreads along the floor: the slabs drawn for it at rest go out of balance
    // (by 3,000 steps with Wendland's wider columns).
    let run = ["run", "--particles", "1200", "--steps", "3000"];
    common::ok(
        &[
            &run[..],
            &["-q", "--backend", "seq", "--save-state", &p("seq")],
        ]
        .concat(),
    );
    let o = sph2d_mpi(
        3,
        &[&run[..], &["--backend", "mpi", "--save-state", &p("mpi")]].concat(),
    );
    let stdout = String::from_utf8_lossy(&o.stdout);
    let redrawn: u64 = stdout
        .lines()
        .find_map(|l| l.strip_prefix("slabs redrawn "))
        .and_then(|l| l.split(' ').next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("no rebalancing count in {stdout}"));
    assert!(redrawn > 0, "{stdout}");
    assert!(std::fs::read(p("mpi")).unwrap() == std::fs::read(p("seq")).unwrap());
}

fn checkpoints(dir: &Path) -> Vec<String> {
    let mut found: Vec<String> = std::fs::read_dir(dir.join("checkpoints"))
        .map(|entries| {
            entries
                .map(|e| e.unwrap().path().to_str().unwrap().to_string())
                .filter(|p| p.ends_with(".ckpt"))
                .collect()
        })
        .unwrap_or_default();
    found.sort();
    found
}

#[test]
fn checkpoints_cross_between_mpi_and_the_other_backends() {
    let d = tempfile::tempdir().unwrap();
    let p = |name: &str| d.path().join(name).to_str().unwrap().to_string();
    let run = ["run", "-q", "--particles", "800", "--steps", "240"];
    common::ok(&[&run[..], &["--backend", "seq", "--save-state", &p("seq")]].concat());
    let every = ["--checkpoint-every", "0.005"];
    // Written by seq, resumed on 3 ranks; written on 2 ranks, resumed by seq and by 4 ranks.
    common::ok(
        &[
            &run[..],
            &every[..],
            &["--backend", "seq", "--out", &p("a")],
        ]
        .concat(),
    );
    sph2d_mpi(
        2,
        &[
            &run[..],
            &every[..],
            &["--backend", "mpi", "--out", &p("b")],
        ]
        .concat(),
    );
    let from_seq = checkpoints(&d.path().join("a"));
    let from_mpi = checkpoints(&d.path().join("b"));
    assert!(!from_seq.is_empty() && !from_mpi.is_empty());
    let resume = |checkpoint: &str, out: &str, ranks: Option<usize>| {
        let state = p(&format!("{out}.state"));
        let args = [
            "resume",
            checkpoint,
            "-q",
            "--out",
            &p(out),
            "--save-state",
            &state,
            "--backend",
        ];
        match ranks {
            Some(k) => drop(sph2d_mpi(k, &[&args[..], &["mpi"]].concat())),
            None => common::ok(&[&args[..], &["seq"]].concat()),
        }
        assert!(
            std::fs::read(&state).unwrap() == std::fs::read(p("seq")).unwrap(),
            "{checkpoint} resumed on {ranks:?} ranks"
        );
    };
    resume(&from_seq[0], "seq-on-3", Some(3));
    resume(&from_mpi[0], "mpi-on-seq", None);
    resume(&from_mpi[0], "mpi-on-4", Some(4));
}

/// Set in the environment of this test binary when `mpirun` starts it as the ranks of
/// [`a_rank_that_fails_stops_the_job`]: the fault's kind.
const FAULT_JOB: &str = "SPH2D_TEST_MPI_FAULT";

/// The ranks' part of the fault test: domains over 3 ranks, a fault in the last domain's
/// particle at step 5; rank 0 prints the error and aborts the job with 1.
fn fault_job(kind: FaultKind) -> ! {
    let job = actors::mesh::mpi_mesh::join().expect("started by mpirun");
    let code = sph2d::domains::mpi::run_rank(job, || {
        let setup = common::setup(ScenarioKind::DamBreak, 1500);
        // The rightmost particle: in the last slab, on the last rank.
        let target = setup
            .particles
            .iter()
            .max_by(|a, b| a.position_m.x.total_cmp(&b.position_m.x))
            .unwrap()
            .id;
        let config = BackendConfig {
            kind: BackendKind::Mpi,
            workers: 1,
            batches: None,
            snapshot: SnapshotMode::Arc,
            domains: None,
        };
        let mut sim = Simulation::new(&setup, &config, None).unwrap();
        sim.inject_fault(FaultInjection {
            step: 5,
            phase: Phase::ForcesIntegration,
            particle_id: target,
            kind,
        });
        match (0..20).find_map(|_| sim.step().err()) {
            Some(e) => eprintln!("FAULT target {target}: {}", sph2d::report::chain(&e)),
            None => eprintln!("NO FAULT"),
        }
        1
    });
    // Rank 0 ran the closure, failed and aborted the job; the other ranks served and were told to
    // stop.
    std::process::exit(if code == std::process::ExitCode::SUCCESS {
        0
    } else {
        1
    })
}

#[test]
fn a_rank_that_fails_stops_the_job() {
    if let Ok(kind) = std::env::var(FAULT_JOB) {
        fault_job(if kind == "panic" {
            FaultKind::Panic
        } else {
            FaultKind::NotANumber
        });
    }
    for kind in ["panic", "nan"] {
        let mut job = mpirun(
            3,
            &std::env::current_exe().unwrap(),
            &["--exact", "a_rank_that_fails_stops_the_job", "--nocapture"],
        );
        job.env(FAULT_JOB, kind);
        // Every rank ends within 20 s (`failed_job` panics if one is still running).
        let (status, stderr) = failed_job(job, Duration::from_secs(20));
        assert!(status != Some(0), "{kind}: {stderr}");
        let line = stderr
            .lines()
            .find(|l| l.starts_with("FAULT target "))
            .unwrap_or_else(|| panic!("{kind}: no fault reported: {stderr}"));
        let target = line["FAULT target ".len()..].split(':').next().unwrap();
        for part in [
            "step 5",
            "forces+integration",
            "worker 2",
            "(MPI rank 2)",
            &format!("particle {target}"),
        ] {
            assert!(line.contains(part), "{kind}: {part:?} missing from {line}");
        }
    }
}

/// The pid of the process whose environment says it is `rank` and whose command line names
/// `marker`.
fn rank_pid(rank: usize, marker: &str) -> Option<u32> {
    let wanted = format!("OMPI_COMM_WORLD_RANK={rank}");
    std::fs::read_dir("/proc").ok()?.find_map(|e| {
        let path = e.ok()?.path();
        let pid: u32 = path.file_name()?.to_str()?.parse().ok()?;
        let cmdline = std::fs::read(path.join("cmdline")).ok()?;
        let environ = std::fs::read(path.join("environ")).ok()?;
        let has = |bytes: &[u8], s: &str| bytes.split(|b| *b == 0).any(|w| w == s.as_bytes());
        (has(&cmdline, marker) && has(&environ, &wanted)).then_some(pid)
    })
}

#[test]
fn a_rank_killed_from_outside_ends_the_job_and_the_last_checkpoint_resumes() {
    let d = tempfile::tempdir().unwrap();
    let p = |name: &str| d.path().join(name).to_str().unwrap().to_string();
    let out = p("killed");
    let run = ["run", "-q", "--particles", "3000", "--steps", "20000"];
    let mut job = mpirun(2, Path::new(env!("CARGO_BIN_EXE_sph2d")), &run)
        .args([
            "--backend",
            "mpi",
            "--checkpoint-every",
            "0.002",
            "--out",
            &out,
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Wait for a checkpoint or two, then kill rank 1.
    let deadline = Instant::now() + Duration::from_secs(60);
    while checkpoints(Path::new(&out)).len() < 2 && Instant::now() < deadline {
        std::thread::sleep(Duration::from_millis(50));
    }
    let pid = rank_pid(1, &out).expect("rank 1 runs");
    let killed = Instant::now();
    Command::new("kill")
        .args(["-KILL", &pid.to_string()])
        .status()
        .unwrap();
    let status = loop {
        if let Some(status) = job.try_wait().unwrap() {
            break status;
        }
        assert!(
            killed.elapsed() < Duration::from_secs(20),
            "the job goes on without rank 1"
        );
        std::thread::sleep(Duration::from_millis(50));
    };
    assert!(!status.success());
    // The last complete checkpoint resumes, to the bits of an uninterrupted run 20 steps on.
    let last = checkpoints(Path::new(&out)).pop().unwrap();
    let step: u64 = last
        .rsplit_once("checkpoint_")
        .and_then(|(_, s)| s.strip_suffix(".ckpt"))
        .and_then(|s| s.parse().ok())
        .unwrap();
    let target = (step + 20).to_string();
    let resumed = p("resumed.state");
    common::ok(&[
        "resume",
        &last,
        "-q",
        "--backend",
        "seq",
        "--steps",
        &target,
        "--out",
        &p("resumed"),
        "--save-state",
        &resumed,
    ]);
    common::ok(&[
        "run",
        "-q",
        "--particles",
        "3000",
        "--steps",
        &target,
        "--backend",
        "seq",
        "--save-state",
        &p("straight.state"),
    ]);
    assert!(std::fs::read(&resumed).unwrap() == std::fs::read(p("straight.state")).unwrap());
}

#[test]
fn the_trace_has_a_track_per_rank() {
    let d = tempfile::tempdir().unwrap();
    let path = d.path().join("trace.json");
    let trace = path.to_str().unwrap();
    sph2d_mpi(
        3,
        &[
            "run",
            "-q",
            "--particles",
            "500",
            "--steps",
            "6",
            "--backend",
            "mpi",
            "--trace",
            trace,
        ],
    );
    common::assert_domain_tracks(&path, 3, 6, &common::WCSPH_PASSES);
}

/// A job whose command fails on rank 0 (here an output folder that cannot be made) ends, every
/// rank, with the command's exit status: 2 for bad input, as without `mpirun` (rank 0 aborts the
/// job with it, `actors::mesh::mpi_mesh::Job::finish`), and says why on one line of its own.
#[test]
fn a_failed_command_under_mpirun_ends_the_job_with_its_status() {
    for ranks in [1, 3] {
        let mut job = mpirun(ranks, Path::new(env!("CARGO_BIN_EXE_sph2d")), &[]);
        job.args(["run", "-q", "--backend", "mpi", "--particles", "800"])
            .args(["--steps", "5", "--out", "/proc/sph2d-cannot-make-this"]);
        let (status, stderr) = failed_job(job, Duration::from_secs(20));
        // The status is the command's wherever the launcher gave one.
        assert!(
            matches!(status, Some(2) | None),
            "{ranks} ranks: {status:?}: {stderr}"
        );
        assert!(
            stderr
                .lines()
                .any(|l| l.starts_with("sph2d: error: ") && l.contains("/proc/sph2d-cannot")),
            "{ranks} ranks: {stderr}"
        );
    }
}

#[test]
fn without_mpirun_the_mpi_backend_is_one_rank() {
    let d = tempfile::tempdir().unwrap();
    let p = |name: &str| d.path().join(name).to_str().unwrap().to_string();
    let run = [
        "run",
        "-q",
        "--particles",
        "800",
        "--steps",
        "100",
        "--save-state",
    ];
    common::ok(&[&run[..], &[&p("seq"), "--backend", "seq"]].concat());
    common::ok(&[&run[..], &[&p("mpi"), "--backend", "mpi"]].concat());
    assert!(std::fs::read(p("mpi")).unwrap() == std::fs::read(p("seq")).unwrap());
    let o = common::sph2d(&["run", "--backend", "mpi", "--domains", "2", "--steps", "1"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("mpirun -np 2"));
}

#[test]
fn the_sensors_file_over_mpi_is_seqs() {
    let d = tempfile::tempdir().unwrap();
    let p = |name: &str| d.path().join(name).to_str().unwrap().to_string();
    // The wall behind the column is wet from the start: its readings are non-zero sums. The
    // preset integrates the density with Fourtakas's diffusion, whose neighbour densities
    // cross the ranks in the halos: the state files show it as the sensors do.
    let config = p("sensors.toml");
    std::fs::write(
        &config,
        "[[sensors]]\nname = \"back\"\nwall = \"left\"\nat_m = 0.02\nface_m = 0.01\n",
    )
    .unwrap();
    let run = [
        "run",
        "-q",
        "--scenario",
        "lobovsky",
        "--particles",
        "800",
        "--steps",
        "100",
        "--config",
        &config,
    ];
    runs_on_seq_and_mpi_to_the_same_state(d.path(), &run, |folder, ranks| {
        assert!(
            std::fs::read(d.path().join(folder).join("sensors.csv")).unwrap()
                == std::fs::read(d.path().join("seq/sensors.csv")).unwrap(),
            "{ranks} ranks: sensors"
        );
    });
}

/// Mirrored walls (each wall particle's side read from the shared frame) over MPI: seq's state.
#[test]
fn mirrored_walls_over_mpi_give_seqs_state() {
    let d = tempfile::tempdir().unwrap();
    let config = d.path().join("mirror.toml");
    std::fs::write(&config, "[physics]\nwalls = \"mirror\"\n").unwrap();
    dam_break_on_seq_and_mpi(d.path(), &["--config", config.to_str().unwrap()]);
}

/// Antuono's diffusion reads the neighbours' density gradients of the pass before: across the
/// ranks they travel in the halos, and the state is seq's.
#[test]
fn antuonos_diffusion_over_mpi_gives_seqs_state() {
    let d = tempfile::tempdir().unwrap();
    dam_break_on_seq_and_mpi(d.path(), &["--density-diffusion", "antuono"]);
}

/// 150 steps of the 800-particle dam break with `options`, on seq and on 2 and 3 ranks.
fn dam_break_on_seq_and_mpi(dir: &Path, options: &[&str]) {
    let run = [
        &["run", "-q", "--particles", "800", "--steps", "150"][..],
        options,
    ]
    .concat();
    runs_on_seq_and_mpi_to_the_same_state(dir, &run, |_, _| {});
}

/// Runs `run` in `dir` on `seq` (into `seq/`, state `seq.state`) and on 2 and 3 ranks (into
/// `mpiN/`, state `mpiN.state`): the state files must be seq's bytes; `also` checks more of
/// each rank count's folder (named relative to `dir`).
fn runs_on_seq_and_mpi_to_the_same_state(dir: &Path, run: &[&str], also: impl Fn(&str, usize)) {
    let p = |name: &str| dir.join(name).to_str().unwrap().to_string();
    let seq_state = p("seq.state");
    let seq = [
        "--backend",
        "seq",
        "--out",
        &p("seq"),
        "--save-state",
        &seq_state,
    ];
    common::ok(&[run, &seq[..]].concat());
    for ranks in [2, 3] {
        let folder = format!("mpi{ranks}");
        let (out, state) = (p(&folder), p(&format!("{folder}.state")));
        let mpi = ["--backend", "mpi", "--out", &out, "--save-state", &state];
        sph2d_mpi(ranks, &[run, &mpi[..]].concat());
        assert!(
            std::fs::read(&state).unwrap() == std::fs::read(&seq_state).unwrap(),
            "{ranks} ranks: state"
        );
        also(&folder, ranks);
    }
}
