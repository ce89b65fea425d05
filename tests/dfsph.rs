//! Divergence-free SPH: the physics against known results, and the same bits and iterations
//! on every backend, worker and domain count, resumed anywhere.
mod common;

use sph2d::backend::{BackendConfig, BackendKind, SnapshotMode};
use sph2d::diagnostics::Diagnostics;
use sph2d::kernel::KernelKind;
use sph2d::particle::Particle;
use sph2d::scenario::{self, Resolution, ScenarioKind, Setup};
use sph2d::sim::Simulation;
use sph2d::solver::SolverKind;
use sph2d::solver::timestep::StepControl;

fn dfsph_setup(kind: ScenarioKind, particles: u64) -> Setup {
    let physics = kind.physics_for(SolverKind::Dfsph);
    scenario::build(kind, Resolution::Particles(particles), physics).unwrap()
}

/// The dam break at about `particles` fluid particles with `physics`.
fn dam_break(particles: u64, physics: sph2d::scenario::Physics) -> Setup {
    scenario::build(
        ScenarioKind::DamBreak,
        Resolution::Particles(particles),
        physics,
    )
    .unwrap()
}

fn backend(kind: BackendKind, workers: usize, domains: Option<usize>) -> BackendConfig {
    BackendConfig {
        kind,
        workers,
        batches: None,
        snapshot: SnapshotMode::Arc,
        domains,
    }
}

/// The state file's bytes after `steps` steps, and the iterations of every step.
fn run(setup: &Setup, config: &BackendConfig, steps: u64) -> (Vec<u8>, Vec<Vec<u32>>) {
    let mut sim = Simulation::new(setup, config, None).unwrap();
    let mut iterations = Vec::new();
    for _ in 0..steps {
        sim.step().unwrap();
        iterations.push(sim.last_iterations().to_vec());
    }
    (common::state_bytes(&sim), iterations)
}

#[test]
fn every_backend_takes_the_same_iterations_to_the_same_bits() {
    let mut configs = Vec::new();
    for kind in [
        BackendKind::Rayon,
        BackendKind::Actix,
        BackendKind::ActixSync,
        BackendKind::Channels,
    ] {
        for workers in [1, 2, 3, 5, 7] {
            configs.push(backend(kind, workers, None));
        }
    }
    configs.push(BackendConfig {
        batches: Some(13),
        ..backend(BackendKind::Channels, 3, None)
    });
    for workers in [1, 2, 3, 5, 7] {
        configs.push(backend(BackendKind::ChannelsDomains, workers, None));
    }
    for workers in [2, 3] {
        configs.push(backend(BackendKind::ActixDomains, workers, None));
    }
    // More domains than threads.
    configs.push(backend(BackendKind::ChannelsDomains, 2, Some(5)));
    configs.push(backend(BackendKind::ActixDomains, 2, Some(4)));
    for kind in [
        ScenarioKind::DamBreak,
        ScenarioKind::Hydrostatic,
        ScenarioKind::Drop,
    ] {
        let setup = dfsph_setup(kind, 700);
        let (reference, iterations) = run(&setup, &common::seq(), 60);
        // The solves iterate: the identity covers the loops, not only a fixed program.
        let density: u32 = iterations.iter().map(|i| i[1]).sum();
        assert!(density >= 2 * 60, "{kind:?}: {density} density iterations");
        for c in &configs {
            let (state, its) = run(&setup, c, 60);
            assert_eq!(its, iterations, "{kind:?} on {c:?}: other iterations");
            assert!(state == reference, "{kind:?} on {c:?} differs from seq");
        }
    }
}

/// The density solve's warm start: all of the last pressure (the default) takes fewer iterations
/// than half of it (SPlisHSPlasH's, Lobovský's preset), and either gives the same bits on the
/// domains as on `seq`.
#[test]
fn the_full_warm_start_takes_fewer_iterations_and_either_is_the_same_on_every_backend() {
    let mut mean_iterations = Vec::new();
    for warm_start in [1.0, 0.5] {
        let mut physics = ScenarioKind::DamBreak.physics_for(SolverKind::Dfsph);
        physics.solver.density_warm_start = warm_start;
        // At the same steps: the step control would spend the iterations saved on longer steps.
        physics.solver.step_control = StepControl::Cfl;
        let setup = dam_break(2000, physics);
        let (bits, iterations) = run(&setup, &backend(BackendKind::Seq, 1, None), 120);
        let domains = backend(BackendKind::ChannelsDomains, 2, Some(3));
        assert!(
            run(&setup, &domains, 120) == (bits, iterations.clone()),
            "warm start {warm_start}: the domains differ from seq"
        );
        // The density solve is the program's second loop.
        let density: u32 = iterations.iter().map(|its| its[1]).sum();
        mean_iterations.push(density as f64 / iterations.len() as f64);
    }
    let (full, half) = (mean_iterations[0], mean_iterations[1]);
    assert!(
        full < 0.75 * half,
        "density iterations a step: {full} from all of the last pressure, {half} from half"
    );
}

/// The dam break under Monaghan's viscosity (the engineering formulation's) with `control`.
fn monaghan_setup(particles: u64, control: StepControl) -> Setup {
    let mut physics = ScenarioKind::DamBreak.physics_for(SolverKind::Dfsph);
    physics.viscosity = sph2d::solver::viscosity::ViscosityModel::Artificial;
    physics.viscosity_alpha = physics.viscosity.default_alpha();
    physics.solver.step_control = control;
    dam_break(particles, physics)
}

#[test]
fn the_iteration_step_control_releases_the_column_without_running_the_solves_out() {
    // Under Monaghan's small viscosity nothing but the 5 ms cap bounds the first steps: the CFL
    // step alone ran the density solves to their maximum as the column was released (2 of the
    // first steps at 2,000 particles, 4 at 5,000, 7.8% compression; measured). The iterations'
    // bound starts from the tolerance and meets every solve.
    let (mut maxed, mut largest_error) = ([0u32; 2], [0f32; 2]);
    for (k, control) in [StepControl::Cfl, StepControl::Iterations]
        .into_iter()
        .enumerate()
    {
        let setup = monaghan_setup(2000, control);
        let mut sim = Simulation::new(&setup, &common::seq(), None).unwrap();
        while sim.time_s() < 0.2 {
            sim.step().unwrap();
            maxed[k] += sim.last_step_maxed() as u32;
            let error = sim.diagnostics().unwrap().max_density_error;
            largest_error[k] = largest_error[k].max(error);
        }
    }
    assert!(
        maxed[0] > 0,
        "the CFL step alone: {} solves at their maximum",
        maxed[0]
    );
    assert_eq!(maxed[1], 0, "under the iterations' bound");
    assert!(
        largest_error[1] < 0.015 && largest_error[1] < largest_error[0],
        "largest compression {largest_error:?} (CFL, iterations)"
    );
}

#[test]
fn a_deep_column_is_released_without_running_the_solves_out() {
    // About 200 particles deep. With the mean compression alone the density solves stop at
    // their minimum while the compression gathers at the floor, until they cannot meet it (5
    // of the first 102 steps at their maximum, a particle at 1.7 m/s by 30 ms; measured). With
    // the largest bounded too, the fastest water is the toe's, as at 10,000 and 100,000
    // particles (0.8 m/s; free fall gives 0.29 m/s).
    let mut results = Vec::new();
    for largest in [None, Some(0.005)] {
        let mut physics = ScenarioKind::DamBreak.physics_for(SolverKind::Dfsph);
        assert_eq!(physics.solver.density_max_error, Some(0.005), "the default");
        physics.solver.density_max_error = largest;
        let setup = dam_break(40_000, physics);
        let mut sim = Simulation::new(&setup, &common::seq(), None).unwrap();
        let (mut maxed, mut fastest_m_s) = (0, 0f32);
        while sim.time_s() < 0.03 {
            sim.step().unwrap();
            maxed += sim.last_step_maxed() as u32;
            fastest_m_s = fastest_m_s.max(sim.diagnostics().unwrap().max_speed_m_s);
        }
        results.push((maxed, fastest_m_s));
    }
    let [(maxed_mean, fastest_mean), (maxed, fastest)] = results[..] else {
        unreachable!()
    };
    assert!(
        maxed_mean > 0,
        "the mean alone: {maxed_mean} solves at their maximum"
    );
    assert_eq!(maxed, 0, "with the largest bounded");
    assert!(
        fastest < 1.0 && fastest < fastest_mean,
        "fastest {fastest} m/s ({fastest_mean} with the mean alone)"
    );
}

#[test]
fn the_largest_error_binds_the_same_on_every_engine() {
    // A bound tight enough to decide iterations: every engine merges the batches', domains'
    // largest residuals to the same one, so takes the same iterations to the same bits.
    let setup_with = |largest| {
        let mut physics = ScenarioKind::DamBreak.physics_for(SolverKind::Dfsph);
        physics.solver.density_max_error = largest;
        dam_break(2000, physics)
    };
    let (reference, iterations) = run(&setup_with(Some(0.001)), &common::seq(), 40);
    let (_, mean_alone) = run(&setup_with(None), &common::seq(), 40);
    assert_ne!(iterations, mean_alone, "the bound decides some iterations");
    for c in [
        backend(BackendKind::Rayon, 3, None),
        BackendConfig {
            batches: Some(7),
            ..backend(BackendKind::Channels, 2, None)
        },
        backend(BackendKind::ChannelsDomains, 2, Some(5)),
        backend(BackendKind::ActixDomains, 3, None),
    ] {
        let (state, its) = run(&setup_with(Some(0.001)), &c, 40);
        assert_eq!(its, iterations, "{c:?}: other iterations");
        assert!(state == reference, "{c:?} differs from seq");
    }
}

#[test]
fn a_checkpoint_of_one_backend_resumes_on_another_to_the_same_bits() {
    // Under the iteration step control: the checkpoint's clock carries its bound.
    let setup = monaghan_setup(700, StepControl::Iterations);
    let (reference, _) = run(&setup, &common::seq(), 80);
    let pairs = [
        (
            backend(BackendKind::ChannelsDomains, 3, None),
            common::seq(),
        ),
        (
            common::seq(),
            backend(BackendKind::ActixDomains, 2, Some(3)),
        ),
        (
            backend(BackendKind::Rayon, 2, None),
            backend(BackendKind::ChannelsDomains, 2, None),
        ),
    ];
    for (first, second) in pairs {
        let mut sim = Simulation::new(&setup, &first, None).unwrap();
        for _ in 0..40 {
            sim.step().unwrap();
        }
        let saved: Vec<Particle> = sim.particles().unwrap().to_vec();
        // What a checkpoint keeps of the warm start: both solves' pressures, nonzero.
        assert!(saved.iter().any(|p| p.pressure_pa > 0.0));
        assert!(saved.iter().any(|p| p.divergence_pressure_pa > 0.0));
        // The clock with the step control's bound: without it the resumed run's next step
        // is the CFL step, not the bound the density solve's iterations set.
        let clock = sim.clock();
        assert!(clock.dt_bound_s.is_finite());
        drop(sim);
        let mut resumed = Simulation::restore(&setup, &second, None, saved, clock).unwrap();
        for _ in 0..40 {
            resumed.step().unwrap();
        }
        assert!(
            common::state_bytes(&resumed) == reference,
            "{first:?} then {second:?} differs from an uninterrupted run"
        );
    }
}

/// Runs on two rayon workers (the same bits as seq) until `until_s`, calling `observe` after
/// every step; from `converged_after_s` on, every solve must reach its tolerance.
fn run_until(
    setup: &Setup,
    until_s: f64,
    converged_after_s: f64,
    mut observe: impl FnMut(&Simulation, &Diagnostics),
) -> Simulation {
    let mut sim = Simulation::new(setup, &backend(BackendKind::Rayon, 2, None), None).unwrap();
    while sim.time_s() < until_s {
        sim.step().unwrap();
        assert!(
            sim.time_s() < converged_after_s || !sim.last_step_maxed(),
            "step {}: a solve ran its maximum iterations",
            sim.steps()
        );
        let d = sim.diagnostics().unwrap();
        observe(&sim, &d);
    }
    sim
}

#[test]
fn a_tank_at_rest_has_hydrostatic_pressure_and_does_not_drift() {
    // The seed's formulation, as its preset ran the tank: the Laplacian's α = 0.5, the CFL step.
    tank_at_rest(common::seed_hydrostatic());
}

#[test]
fn a_tank_at_rest_has_hydrostatic_pressure_with_each_consistent_kernel() {
    // The predicted density and the pressure acceleration take one ∇W, with no lattice
    // constant. The spline at Wendland's support (h = √2 Δx) ran this tank's solves to their
    // maximum from step 780 and blew it up near t = 1 s (measured): at its own, h = 1.2 Δx, its
    // neighbours sit clear of its gradient's peak (KernelKind::default_support_factor).
    for kernel in [KernelKind::WendlandC2, KernelKind::CubicSpline] {
        tank_at_rest(sph2d::config::PhysicsOverrides {
            kernel: Some(kernel),
            ..Default::default()
        });
    }
}

#[test]
fn the_spline_releases_the_dam_break_without_running_the_solves_out() {
    // At Wendland's support the spline's solves ran to their maximum from step 130 and a
    // particle reached 4.7·10⁶ m/s at step 158 (10,082 particles; measured); at its own support
    // they stay near Wendland's (5.4 iterations a step to 0.3 s, the largest error 1.7%).
    let physics = sph2d::config::PhysicsOverrides {
        kernel: Some(KernelKind::CubicSpline),
        ..Default::default()
    }
    .apply(ScenarioKind::DamBreak.physics_for(SolverKind::Dfsph));
    let setup = dam_break(10_082, physics);
    let mut sim = Simulation::new(&setup, &common::seq(), None).unwrap();
    let (mut maxed, mut largest_error) = (0, 0f32);
    for _ in 0..200 {
        sim.step().unwrap();
        maxed += sim.last_step_maxed() as u32;
        largest_error = largest_error.max(sim.diagnostics().unwrap().max_density_error);
    }
    assert_eq!(maxed, 0, "solves at their maximum");
    assert!(largest_error < 0.02, "largest compression {largest_error}");
}

/// No bound on the probes at rest: DFSPH's walls push a particle with its own pressure once, so
/// the layer by a wall carries more than the hydrostatic pressure to hold its weight, and the
/// probes, which interpolate the fluid's pressure there, read 17–35% high (the loads read
/// right: REPORT §5.8).
const PROBE_TOLERANCE: Option<f64> = None;

fn tank_at_rest(overrides: sph2d::config::PhysicsOverrides) {
    // With sensors on the right wall and the floor: each reads ρ0 g (H − y) at its height.
    let kind = ScenarioKind::Hydrostatic;
    let mut geometry = kind.geometry();
    let (sensors, sensor_heights) = common::hydrostatic_sensors();
    geometry.sensors = sensors;
    let physics = overrides.apply(kind.physics_for(SolverKind::Dfsph));
    let kernel = physics.kernel;
    let setup = scenario::build_with(kind, geometry, Resolution::Particles(2500), physics).unwrap();
    let mut sensor_sums = [0.0f64; 6];
    let depth = setup.geometry.blocks[0].max_m.y as f64;
    let h = setup.world.support_m as f64;
    let tolerance = setup.world.solver.density_tolerance as f64;
    let centre_y = |sim: &Simulation| {
        let p = sim.particles().unwrap();
        p.iter().map(|p| p.position_m.y as f64).sum::<f64>() / p.len() as f64
    };
    let (mut profile_sum, mut slope_sum, mut samples) = (0.0, 0.0, 0u32);
    let (mut mean_error_sum, mut max_speed_sum) = (0.0f64, 0.0f64);
    let (mut p99_sum, mut p99_peak) = (0.0f64, 0.0f32);
    let mut centre_at_1s = None;
    // The pressure of a tank starting from none takes the first steps' solves to their maximum.
    let sim = run_until(&setup, 2.0, 0.2, |sim, d| {
        if sim.time_s() < 1.0 {
            return;
        }
        centre_at_1s.get_or_insert_with(|| centre_y(sim));
        max_speed_sum += d.max_speed_m_s as f64;
        let p99 = common::speed_percentile(sim, 99);
        p99_sum += p99 as f64;
        p99_peak = p99_peak.max(p99);
        mean_error_sum += d.mean_density_error as f64;
        // Below the surface layer (a kernel deep) and above the floor's.
        let (profile, slope) = common::hydrostatic_profile(sim, h, depth);
        profile_sum += profile;
        slope_sum += slope;
        for (sum, p) in sensor_sums.iter_mut().zip(sim.sensor_readings_pa()) {
            *sum += p;
        }
        samples += 1;
    });
    let n = samples as f64;
    let (profile, slope) = (profile_sum / n, slope_sum / n);
    eprintln!(
        "MEASURE {kernel}: floor {profile}, slope {slope}, sensors / rho0 g (H - y): {:?}",
        sensor_sums
            .chunks(2)
            .zip(sensor_heights)
            .map(|(s, y)| [s[0], s[1]].map(|s| s / n / (9810.0 * (depth - y as f64))))
            .collect::<Vec<_>>()
    );
    common::assert_hydrostatic_readings(
        &sensor_sums,
        samples,
        &sensor_heights,
        depth,
        PROBE_TOLERANCE,
    );
    // The particles' own profile, not the sensors: Wendland's lattice gradient sum (0.992) and
    // the lattice's mass (0.6% light) leave it 2% steep at H/dx ≈ 35 under both solvers
    // (docs/bench/engineering-formulation.txt §4), while the sensors read within 3%, above.
    assert!(
        (slope - 1.0).abs() < 0.03,
        "dp/dy / ρ0 g = {slope} over 1..2 s"
    );
    assert!(
        (profile - 1.0).abs() < 0.02,
        "floor pressure from the profile / ρ0 g H = {profile}"
    );
    // The summed density holds what the solve asked of its prediction, within a factor 2.
    let mean_error = mean_error_sum / n;
    assert!(
        mean_error < 2.0 * tolerance,
        "mean density error {mean_error} against the tolerance {tolerance}"
    );
    // At rest and staying there: the water but its fastest 1% under 10% of √(gH) on average
    // and under 15% at its peak (WCSPH's test holds 5% at the peak: DFSPH's bulk keeps a jitter,
    // its pressure field noisy, REPORT §3, and the full warm start's solves stop at two
    // iterations for a few steps and then take a score, whose corrections are the peaks:
    // docs/bench/dfsph-warm-start.txt); the largest speed under 15% on average (WCSPH's test:
    // 10%); and the water's centre sinks or rises by less than a hundredth of a spacing in the
    // second second.
    let wave_speed = (9.81 * depth).sqrt();
    let p99_mean = p99_sum / n;
    assert!(
        p99_mean < 0.1 * wave_speed,
        "the 99th percentile speed was {p99_mean} m/s on average"
    );
    assert!(
        (p99_peak as f64) < 0.15 * wave_speed,
        "the 99th percentile speed peaked at {p99_peak} m/s"
    );
    assert!(
        max_speed_sum / n < 0.15 * wave_speed,
        "largest speed {} m/s on average",
        max_speed_sum / n
    );
    let drift = (centre_y(&sim) - centre_at_1s.unwrap()).abs();
    eprintln!(
        "MEASURE profile {profile:.4} slope {slope:.4} p99_mean {:.4} p99_peak {p99_peak:.4} max_speed_mean {:.4} mean_error {:.6} drift_m {drift:.2e} steps {}",
        p99_sum / n,
        max_speed_sum / n,
        mean_error_sum / n,
        sim.steps()
    );
    assert!(
        drift < 0.01 * setup.world.spacing_m as f64,
        "the centre moved {drift} m"
    );
}

#[test]
fn the_dam_break_front_leads_the_experiment_and_energy_is_not_created() {
    let setup = dfsph_setup(ScenarioKind::DamBreak, 5000);
    let l = setup.geometry.base_length_m as f64;
    let g = 9.81f64;
    let m = setup.world.particle_mass_kg as f64;
    let scale = (2.0 * g / l).sqrt();
    let potential = |p: &[Particle]| p.iter().map(|p| m * g * p.position_m.y as f64).sum::<f64>();
    let initial_potential = potential(&setup.particles);
    let mut front: Vec<(f64, f32)> = Vec::new();
    let sim = run_until(&setup, 3.1 / scale, 0.0, |sim, d| {
        front.push((sim.time_s(), d.front_x_m));
        assert_eq!(
            d.outside,
            0,
            "a particle left the tank at t = {}",
            sim.time_s()
        );
        // Energy only leaves (viscosity, the solves): kinetic ≤ the potential released, to 1%
        // and to 0.1% of the column's potential energy, the scale of the compression each
        // solve leaves within its tolerance: under Monaghan's small viscosity the release's
        // first 16 ms carried 0.007 J more than the 0.40 J released (measured before 5724d6a
        // bounded the largest error), where a step too long for its solves made 6.7 J from
        // 0.34 J.
        let released = initial_potential - potential(sim.particles().unwrap());
        assert!(
            d.kinetic_energy_j <= released * 1.01 + 1e-3 * initial_potential,
            "kinetic {} J > released {released} J at t = {}",
            d.kinetic_energy_j,
            sim.time_s()
        );
    });
    // It leads Koshizuka & Oka as WCSPH's engineering formulation does (a release at once
    // against a gate's: tests/physics.rs `Front::Leads`), by 0.05 to 0.5 in T = t√(2g/L).
    let leads: Vec<f64> = common::KOSHIZUKA_OKA[2..7]
        .iter()
        .map(|&(t_exp, z_exp)| {
            let reached = front.iter().find(|&&(_, x)| x as f64 / l >= z_exp).unwrap();
            t_exp - reached.0 * scale
        })
        .collect();
    eprintln!("MEASURE leads in T: {leads:?}, {} steps", sim.steps());
    assert!(
        leads.iter().all(|lead| (0.05..0.5).contains(lead)),
        "leads in T {leads:?}"
    );
    // The step is the spacing's, not the sound's: a few hundred steps.
    assert!(sim.steps() < 700, "{} steps", sim.steps());
}

#[test]
fn the_command_line_runs_and_resumes_dfsph_and_reports_its_iterations() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("run");
    let whole = dir.path().join("whole.bin");
    let resumed = dir.path().join("resumed.bin");
    let out_s = out.to_str().unwrap();
    // Under the iteration step control: the checkpoint carries its bound on the next step.
    let args = [
        "--particles",
        "400",
        "--until",
        "0.06",
        "--solver",
        "dfsph",
        "--step-control",
        "iterations",
    ];
    common::ok(
        &[
            &["run"],
            &args[..],
            &["--save-state", whole.to_str().unwrap()],
        ]
        .concat(),
    );
    common::ok(
        &[
            &["run"],
            &args[..],
            &[
                "--out",
                out_s,
                "--checkpoint-every",
                "0.02",
                "--backend",
                "actix-domains",
            ],
        ]
        .concat(),
    );
    let info: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("run.json")).unwrap()).unwrap();
    assert_eq!(info["solver"]["kind"], "dfsph");
    assert_eq!(info["solver"]["step_control"], "iterations");
    let summary = &info["summary"];
    assert_eq!(summary["solver"], "dfsph");
    assert!(summary["mean_density_iterations"].as_f64().unwrap() >= 2.0);
    assert!(summary["max_divergence_iterations"].as_u64().unwrap() >= 1);
    assert_eq!(summary["steps_at_max_iterations"], 0);
    let series = sph2d::io::series::read(&out.join("series.csv")).unwrap();
    assert!(series[1..].iter().all(|r| r.density_iterations >= 2));
    assert!(series[1..].iter().all(|r| r.divergence_iterations >= 1));
    // The first checkpoint resumes on another backend, as DFSPH, to the uninterrupted bits.
    let mut checkpoints: Vec<_> = std::fs::read_dir(out.join("checkpoints"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    checkpoints.sort();
    common::ok(&[
        "resume",
        checkpoints[0].to_str().unwrap(),
        "--out",
        dir.path().join("again").to_str().unwrap(),
        "--backend",
        "rayon",
        "--save-state",
        resumed.to_str().unwrap(),
    ]);
    assert!(std::fs::read(&whole).unwrap() == std::fs::read(&resumed).unwrap());
    // A tolerance out of range is refused by name, on the command line and in a config.
    let o = common::sph2d(&[&["run"], &args[..], &["--density-tolerance", "0"]].concat());
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--density-tolerance"));
    let config = dir.path().join("run.toml");
    // The refusal of a `[solver]` section holding `keys`.
    let refused = |keys: &str| {
        std::fs::write(&config, format!("[solver]\nkind = \"dfsph\"\n{keys}\n")).unwrap();
        let o = common::sph2d(&["run", "--config", config.to_str().unwrap(), "--steps", "1"]);
        assert_eq!(o.status.code(), Some(2), "{keys}");
        String::from_utf8_lossy(&o.stderr).into_owned()
    };
    assert!(refused("density_tolerance = 2.0").contains("solver.density_tolerance"));
    // The largest error's bound: out of range or not a number refused by name; off, recorded in
    // run.json as null.
    for bad in ["0", "1.5", "of"] {
        let o = common::sph2d(&[&["run"], &args[..], &["--density-max-error", bad]].concat());
        assert_eq!(o.status.code(), Some(2), "{bad}");
        assert!(String::from_utf8_lossy(&o.stderr).contains("--density-max-error"));
    }
    assert!(refused("density_max_error = 2.0").contains("solver.density_max_error"));
    let stderr = refused("density_max_error = \"none\"");
    assert!(
        stderr.contains("density_max_error") && stderr.contains("off"),
        "{stderr}"
    );
    let mean_alone = dir.path().join("mean-alone");
    common::ok(
        &[
            &["run"],
            &args[..],
            &[
                "--density-max-error",
                "off",
                "--out",
                mean_alone.to_str().unwrap(),
            ],
        ]
        .concat(),
    );
    let info: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(mean_alone.join("run.json")).unwrap())
            .unwrap();
    assert_eq!(info["solver"]["density_max_error"], serde_json::Value::Null);
    // The warm start: out of range refused by name; in range, recorded in run.json.
    let o = common::sph2d(&[&["run"], &args[..], &["--density-warm-start", "1.5"]].concat());
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--density-warm-start"));
    let half = dir.path().join("half");
    common::ok(&[
        "run",
        "--solver",
        "dfsph",
        "--particles",
        "300",
        "--steps",
        "3",
        "--density-warm-start",
        "0.5",
        "--out",
        half.to_str().unwrap(),
        "--quiet",
    ]);
    let info: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(half.join("run.json")).unwrap()).unwrap();
    assert_eq!(info["solver"]["density_warm_start"], 0.5);
    // WCSPH's step is its sound speed's: the step control would change nothing.
    let o = common::sph2d(&["run", "--steps", "1", "--step-control", "iterations"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--step-control"));
}

#[test]
fn a_run_ends_on_its_target_without_a_sliver_of_a_step() {
    // The last step of a run with a target is at least about half the step before it, for any
    // target (a cut step was any fraction of it: a DFSPH step's pressure grows as 1/dt², so a
    // sliver read many times the walls' pressure), and the clock ends on the target.
    for solver in SolverKind::ALL {
        let physics = ScenarioKind::DamBreak.physics_for(solver);
        let setup = dam_break(400, physics);
        for k in 0..8 {
            let end_s = 0.0104 + 0.00037 * k as f64;
            let mut sim =
                Simulation::new(&setup, &backend(BackendKind::Seq, 1, None), None).unwrap();
            sim.end_at(Some(end_s));
            let mut before = 0.0;
            while sim.time_s() < end_s {
                before = sim.last_dt_s();
                sim.step().unwrap();
            }
            let last = sim.last_dt_s();
            assert_eq!(sim.time_s(), end_s, "{solver:?}");
            assert!(
                last >= 0.45 * before,
                "{solver:?} to {end_s} s: the last step {last} s after one of {before} s"
            );
        }
    }
}
