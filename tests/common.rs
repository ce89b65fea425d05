//! Helpers shared by the integration tests.
#![allow(dead_code)]

use sph2d::backend::{BackendConfig, BackendKind, SnapshotMode};
use sph2d::diagnostics::Diagnostics;
use sph2d::scenario::{self, Resolution, ScenarioKind, Setup};
use sph2d::sim::Simulation;
use std::path::Path;
use std::process::{Command, Output};

/// Runs the `sph2d` binary in `cwd`.
pub fn sph2d_in(cwd: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_sph2d"))
        .current_dir(cwd)
        .args(args)
        .output()
        .unwrap()
}

/// Runs the `sph2d` binary in `cwd` with files limited to `kb` kilobytes (`ulimit -f`, SIGXFSZ
/// ignored): a write past it fails as on a full disk.
pub fn sph2d_with_file_limit(cwd: &Path, kb: u32, args: &[&str]) -> Output {
    // POSIX sh's `ulimit -f` counts 512-byte blocks; "$@" passes the arguments unquoted.
    let script = format!("trap '' XFSZ; ulimit -f {}; exec \"$@\"", 2 * kb);
    Command::new("sh")
        .args(["-c", &script, "sh", env!("CARGO_BIN_EXE_sph2d")])
        .args(args)
        .current_dir(cwd)
        .output()
        .unwrap()
}

/// Runs `sph2d run ARGS --quiet` in `cwd` under a file-size limit of `kb` kilobytes, which must
/// fail it with status 1 and one line on stderr, no panic: that line.
pub fn run_failing_to_write(cwd: &Path, kb: u32, args: &[&str]) -> String {
    let o = sph2d_with_file_limit(cwd, kb, &[&["run"], args, &["--quiet"]].concat());
    let stderr = String::from_utf8_lossy(&o.stderr).into_owned();
    assert_eq!(o.status.code(), Some(1), "{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    assert_eq!(stderr.lines().count(), 1, "{stderr}");
    stderr.trim_end().to_string()
}

/// The names in folder `dir`, sorted.
pub fn names_in(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    names
}

/// Runs the `sph2d` binary.
pub fn sph2d(args: &[&str]) -> Output {
    sph2d_in(Path::new("."), args)
}

/// Runs the `sph2d` binary, which must succeed.
pub fn ok(args: &[&str]) {
    let o = sph2d(args);
    assert!(
        o.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
}

pub fn setup(kind: ScenarioKind, particles: u64) -> Setup {
    scenario::build(kind, Resolution::Particles(particles), kind.physics()).unwrap()
}

pub fn seq() -> BackendConfig {
    BackendConfig {
        kind: BackendKind::Seq,
        workers: 1,
        batches: None,
        snapshot: SnapshotMode::Arc,
        domains: None,
    }
}

/// Runs until `until_s`, calling `observe` after every step.
pub fn run_until(
    setup: &Setup,
    until_s: f64,
    mut observe: impl FnMut(&Simulation, &Diagnostics),
) -> Simulation {
    let mut sim = Simulation::new(setup, &seq(), None).unwrap();
    while sim.time_s() < until_s {
        sim.step().unwrap();
        let d = sim.diagnostics().unwrap();
        observe(&sim, &d);
    }
    sim
}

/// A slice on a `domain D` track: (domain, phase name, start µs, duration µs).
pub type DomainSlice = (u64, String, u64, u64);

/// The slices on each `domain D` track of a `--trace` file, and the tracks' names.
pub fn domain_slices(trace: &Path) -> (Vec<DomainSlice>, Vec<String>) {
    let events: Vec<serde_json::Value> =
        serde_json::from_str(&std::fs::read_to_string(trace).unwrap()).unwrap();
    let names = events
        .iter()
        .filter(|e| e["ph"] == "M")
        .filter_map(|e| e["args"]["name"].as_str().map(String::from))
        .collect();
    let slices = events
        .iter()
        .filter(|e| e["cat"] == "domain" && e["ph"] == "X")
        .map(|e| {
            (
                e["tid"].as_u64().unwrap() - 1_000_000,
                e["name"].as_str().unwrap().to_string(),
                e["ts"].as_u64().unwrap(),
                e["dur"].as_u64().unwrap(),
            )
        })
        .collect();
    (slices, names)
}

/// The seed's formulation: Müller's kernels, the Laplacian viscosity, the per-pair wall, the
/// contact guard that puts a particle on the wall's surface.
pub fn seed_formulation() -> sph2d::config::PhysicsOverrides {
    sph2d::config::PhysicsOverrides {
        kernel: Some(sph2d::kernel::KernelKind::Muller),
        viscosity: Some(sph2d::solver::viscosity::ViscosityModel::Laplacian),
        wall_pressure: Some(sph2d::solver::wall_pass::WallPressure::PerPair),
        wall_contact: Some(sph2d::boundary::WallContact::Surface),
        // DFSPH's step by the CFL condition alone (WCSPH's step has no control).
        solver: sph2d::config::SolverOverrides {
            step_control: Some(sph2d::solver::timestep::StepControl::Cfl),
            ..Default::default()
        },
        ..Default::default()
    }
}

/// [`seed_formulation`] with the hydrostatic tank's α = 0.5 of the seed's preset.
pub fn seed_hydrostatic() -> sph2d::config::PhysicsOverrides {
    sph2d::config::PhysicsOverrides {
        viscosity_alpha: Some(0.5),
        ..seed_formulation()
    }
}

/// The passes of a default WCSPH step, as a trace names them.
pub const WCSPH_PASSES: [&str; 3] = ["density+pressure", "wall pressure", "forces+integration"];

/// Asserts that a traced run of `steps` steps on `domains` domains has a track per domain with
/// the passes of every step on it (`passes`, the step's order), one after another.
pub fn assert_domain_tracks(trace: &Path, domains: u64, steps: usize, passes: &[&str]) {
    let (slices, names) = domain_slices(trace);
    for d in 0..domains {
        assert!(names.contains(&format!("domain {d}")), "{names:?}");
        let mine: Vec<_> = slices.iter().filter(|s| s.0 == d).collect();
        assert_eq!(mine.len(), passes.len() * steps, "domain {d}: {mine:?}");
        for step in mine.chunks(passes.len()) {
            for (slice, pass) in step.iter().zip(passes) {
                assert_eq!(slice.1, *pass, "{step:?}");
            }
            for pair in step.windows(2) {
                assert!(pair[0].2 + pair[0].3 <= pair[1].2 + 1, "{pair:?}");
            }
        }
    }
}

/// Least-squares line `p = a + b y` through `(y, p)` points: returns `(a, b)`.
pub fn fit_line(points: &[(f64, f64)]) -> (f64, f64) {
    let n = points.len() as f64;
    let (sx, sy) = points
        .iter()
        .fold((0.0, 0.0), |(sx, sy), &(x, y)| (sx + x, sy + y));
    let (sxx, sxy) = points
        .iter()
        .fold((0.0, 0.0), |(a, b), &(x, y)| (a + x * x, b + x * y));
    let slope = (n * sxy - sx * sy) / (n * sxx - sx * sx);
    ((sy - slope * sx) / n, slope)
}

/// Koshizuka & Oka 1996: front Z = x/L at T = t √(2g/L).
pub const KOSHIZUKA_OKA: [(f64, f64); 8] = [
    (0.381, 1.111),
    (0.769, 1.252),
    (1.153, 1.505),
    (1.537, 1.892),
    (1.935, 2.241),
    (2.323, 2.615),
    (2.719, 3.003),
    (3.096, 3.624),
];

/// The bytes `--save-state` would write of `sim` now.
pub fn state_bytes(sim: &Simulation) -> Vec<u8> {
    let file = tempfile::NamedTempFile::new().unwrap();
    sph2d::io::state::write(
        file.path(),
        sim.steps(),
        sim.time_s(),
        &sim.particles_by_id().unwrap(),
    )
    .unwrap();
    std::fs::read(file.path()).unwrap()
}

/// The `percentile`th percentile of the fluid particles' speeds, in m/s.
pub fn speed_percentile(sim: &Simulation, percentile: usize) -> f32 {
    let mut speeds: Vec<f32> = sim
        .particles()
        .unwrap()
        .iter()
        .map(|p| p.velocity_m_s.length())
        .collect();
    speeds.sort_by(f32::total_cmp);
    speeds[speeds.len() * percentile / 100]
}

/// A tank at rest's pressure profile, fitted over the bulk (a kernel `h` away from the floor
/// and from the surface at `depth`): the pressure at the floor / ρ0 g H, and −dp/dy / ρ0 g.
pub fn hydrostatic_profile(sim: &Simulation, h: f64, depth: f64) -> (f64, f64) {
    let rho_g = sim.world().rest_density_kg_m3() as f64 * 9.81;
    let bulk: Vec<(f64, f64)> = sim
        .particles()
        .unwrap()
        .iter()
        .map(|p| (p.position_m.y as f64, p.pressure_pa as f64))
        .filter(|&(y, _)| y > h && y < depth - h)
        .collect();
    let (p0, slope) = fit_line(&bulk);
    (p0 / (rho_g * depth), -slope / rho_g)
}

/// Sensors of the hydrostatic tank, 5 mm faces with probes of 10 points: on the right wall at 2
/// and 5 cm, and on the floor at 0.1 m; and the height of each (0 on the floor). Their readings
/// are 6: each sensor's load, then its probe's.
pub fn hydrostatic_sensors() -> (Vec<sph2d::sensor::SensorSpec>, [f32; 3]) {
    use sph2d::sensor::{SensorSpec, Wall};
    let heights = [0.02f32, 0.05, 0.0];
    let specs = heights
        .iter()
        .enumerate()
        .map(|(i, &y)| SensorSpec {
            name: format!("S{i}"),
            wall: if y > 0.0 { Wall::Right } else { Wall::Floor },
            at_m: if y > 0.0 { y } else { 0.1 },
            face_m: 0.005,
            probe_points: 10,
        })
        .collect();
    (specs, heights)
}

/// Asserts that each sensor's mean load reading, `sums[2k] / samples`, is `ρ0 g (H − y)` at its
/// height within 3%, and its probe's, `sums[2k + 1] / samples`, within `probe_tolerance` (if
/// given).
pub fn assert_hydrostatic_readings(
    sums: &[f64],
    samples: u32,
    heights: &[f32],
    depth_m: f64,
    probe_tolerance: Option<f64>,
) {
    assert_eq!(sums.len(), 2 * heights.len(), "a load and a probe a sensor");
    for (pair, &y) in sums.chunks(2).zip(heights) {
        let expected = 1000.0 * 9.81 * (depth_m - y as f64);
        let probe = probe_tolerance.map(|t| ("probe", pair[1], t));
        for (what, sum, tolerance) in std::iter::once(("load", pair[0], 0.03)).chain(probe) {
            let mean = sum / samples as f64;
            assert!(
                (mean / expected - 1.0).abs() < tolerance,
                "the sensor at {y} m: its {what} reads {mean} Pa on average, against ρ0 g (H − y) = {expected} Pa"
            );
        }
    }
}
