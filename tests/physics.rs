//! The physics against known results: hydrostatic pressure, the dam-break front, conservation.
mod common;

use glam::Vec2;
use sph2d::boundary::Boundary;
use sph2d::kernel::KernelKind;
use sph2d::scenario::DensityDiffusion;
use sph2d::scenario::{Resolution, ScenarioKind};
use sph2d::sim::Simulation;
use sph2d::solver::SolverKind;

#[test]
fn a_tank_at_rest_has_hydrostatic_pressure() {
    // The default formulation: Wendland's kernel, Monaghan's viscosity, Adami's wall pass.
    hydrostatic_pressure_with(Default::default());
}

#[test]
fn a_tank_at_rest_has_hydrostatic_pressure_with_the_seeds_formulation() {
    hydrostatic_pressure_with(common::seed_hydrostatic());
}

#[test]
fn a_tank_at_rest_has_hydrostatic_pressure_with_each_consistent_kernel() {
    // No lattice constant: the kernel's own gradient holds the water's weight.
    for kernel in [KernelKind::WendlandC2, KernelKind::CubicSpline] {
        hydrostatic_pressure_with(sph2d::config::PhysicsOverrides {
            kernel: Some(kernel),
            ..common::seed_hydrostatic()
        });
    }
}

#[test]
fn a_tank_at_rest_has_hydrostatic_pressure_with_molteni_diffusion() {
    // With the wall pass, Molteni's term holds the floor's pressure; with the seed's per-pair
    // wall it left it 7.6% low (measured): one-sided at the wall, it pulled the densest water
    // towards the bulk's density. (With summation density and the per-pair wall, Wendland's
    // kernel and Monaghan's viscosity do not hold the tank: its 99th percentile speed reached
    // 1.8 m/s, measured.)
    hydrostatic_pressure_with(sph2d::config::PhysicsOverrides {
        density_diffusion: Some(DensityDiffusion::Molteni),
        ..Default::default()
    });
}

#[test]
fn a_tank_at_rest_has_hydrostatic_pressure_with_fourtakas_diffusion() {
    // Fourtakas's removes the hydrostatic part of Molteni's, with either wall.
    for formulation in [Default::default(), common::seed_hydrostatic()] {
        hydrostatic_pressure_with(sph2d::config::PhysicsOverrides {
            density_diffusion: Some(DensityDiffusion::Fourtakas),
            ..formulation
        });
    }
}

#[test]
fn a_tank_at_rest_has_hydrostatic_pressure_with_antuonos_diffusion() {
    // Antuono's term leaves the density difference along the measured gradient alone: the
    // hydrostatic one, without being told g.
    for formulation in [Default::default(), common::seed_hydrostatic()] {
        hydrostatic_pressure_with(sph2d::config::PhysicsOverrides {
            density_diffusion: Some(DensityDiffusion::Antuono),
            ..formulation
        });
    }
}

/// The probes' tolerance at rest: the floor's averages the half of its doubled kernel above the
/// floor, whose weight lies about a spacing up, so it reads low by about a spacing's depth
/// (0.94–1.02 of ρ0 g (H − y) measured over the kernels and diffusions at 45 particles deep).
const PROBE_TOLERANCE: Option<f64> = Some(0.07);

fn hydrostatic_pressure_with(overrides: sph2d::config::PhysicsOverrides) {
    // At 22 particles of depth the pressure-free surface layer (one kernel deep) still shifts
    // the profile by ~10%; at 45 it is within a few percent.
    // Sensors on the right wall and the floor: each reads ρ0 g (H − y) at its height.
    let kind = ScenarioKind::Hydrostatic;
    let mut geometry = kind.geometry();
    let (sensors, sensor_heights) = common::hydrostatic_sensors();
    geometry.sensors = sensors;
    let physics = overrides.for_scenario(kind);
    let setup =
        sph2d::scenario::build_with(kind, geometry, Resolution::Particles(4000), physics).unwrap();
    let depth = setup.geometry.blocks[0].max_m.y as f64;
    let mut sensor_sums = [0.0f64; 6];
    let rho_g = 1000.0f64 * 9.81;
    let dx = setup.world.spacing_m;
    let h = setup.world.support_m as f64;
    // Time-average over 0.5..1.0 s, after settling, two measures of the pressure at the floor:
    // the bulk's profile (a kernel away from the floor and the surface) extrapolated to y = 0,
    // and the bottom row itself, which the wall condition perturbs.
    // The largest speed is one particle's (a surface particle in a top corner), so it is averaged
    // over the same window, and its peak bounded separately; the 99th percentile of the speeds,
    // the water but its fastest 1%, must stay at rest throughout.
    let (mut profile_sum, mut row_sum, mut slope_sum, mut samples) = (0.0, 0.0, 0.0, 0u32);
    let (mut max_speed_sum, mut max_speed_peak, mut p99_peak) = (0.0f64, 0.0f32, 0.0f32);
    let sim = common::run_until(&setup, 1.0, |sim, d| {
        if sim.time_s() < 0.5 {
            return;
        }
        max_speed_sum += d.max_speed_m_s as f64;
        max_speed_peak = max_speed_peak.max(d.max_speed_m_s);
        p99_peak = p99_peak.max(common::speed_percentile(sim, 99));
        let (profile, slope) = common::hydrostatic_profile(sim, h, depth);
        for (sum, p) in sensor_sums.iter_mut().zip(sim.sensor_readings_pa()) {
            *sum += p;
        }
        profile_sum += profile;
        slope_sum += slope;
        let bottom: Vec<_> = sim
            .particles()
            .unwrap()
            .iter()
            .filter(|p| p.position_m.y < dx)
            .collect();
        row_sum += bottom
            .iter()
            .map(|p| p.pressure_pa as f64 / (rho_g * (depth - p.position_m.y as f64)))
            .sum::<f64>()
            / bottom.len() as f64;
        samples += 1;
    });
    let n = samples as f64;
    let (profile, row, slope) = (profile_sum / n, row_sum / n, slope_sum / n);
    common::assert_hydrostatic_readings(
        &sensor_sums,
        samples,
        &sensor_heights,
        depth,
        PROBE_TOLERANCE,
    );
    assert!(
        (profile - 1.0).abs() < 0.05,
        "floor pressure from the profile / ρ0 g H = {profile}"
    );
    assert!((slope - 1.0).abs() < 0.05, "dp/dy / ρ0 g = {slope}");
    assert!(
        (row - 1.0).abs() < 0.1,
        "bottom row pressure / ρ0 g (H − y) = {row}"
    );
    let d = sph2d::diagnostics::Diagnostics::measure(sim.particles().unwrap(), sim.world());
    let wave_speed = (9.81 * depth).sqrt();
    assert!(
        max_speed_sum / n < 0.1 * wave_speed,
        "largest speed {} m/s on average, against √(gH) = {wave_speed} m/s",
        max_speed_sum / n
    );
    assert!(
        (max_speed_peak as f64) < 0.3 * wave_speed,
        "largest speed peaked at {max_speed_peak} m/s, against √(gH) = {wave_speed} m/s"
    );
    // Monaghan's α = 0.01 damps the sloshing of the release from the lattice ten times more
    // slowly than the seed's α = 0.1 on every pair: its 99th percentile peaked at 5.6% (summed)
    // and 7.8% (Molteni) of √(gH) over 0.5–1 s, measured, against under 5% for the seed's.
    let at_rest = match physics.viscosity {
        sph2d::solver::viscosity::ViscosityModel::Artificial => 0.1,
        sph2d::solver::viscosity::ViscosityModel::Laplacian => 0.05,
    };
    assert!(
        (p99_peak as f64) < at_rest * wave_speed,
        "the 99th percentile speed peaked at {p99_peak} m/s, against √(gH) = {wave_speed} m/s"
    );
    assert_eq!(d.outside, 0);
    // The wall guard is a rare correction, not what holds the water.
    let particle_steps = sim.steps() * sim.particles().unwrap().len() as u64;
    assert!(
        (d.wall_contacts as f64) < 2e-3 * particle_steps as f64,
        "{} wall contacts in {particle_steps} particle-steps",
        d.wall_contacts
    );
}

#[test]
fn the_dam_break_front_leads_the_experiment_and_stays_physical() {
    dam_break_front(Default::default(), Front::Leads);
}

#[test]
fn the_dam_break_front_leads_the_experiment_with_density_diffusion() {
    for diffusion in [DensityDiffusion::Fourtakas, DensityDiffusion::Antuono] {
        let overrides = sph2d::config::PhysicsOverrides {
            density_diffusion: Some(diffusion),
            ..Default::default()
        };
        dam_break_front(overrides, Front::Leads);
    }
}

#[test]
fn the_seeds_dam_break_front_follows_the_experiment_by_its_friction() {
    for diffusion in [
        DensityDiffusion::None,
        DensityDiffusion::Fourtakas,
        DensityDiffusion::Antuono,
    ] {
        let overrides = sph2d::config::PhysicsOverrides {
            density_diffusion: Some(diffusion),
            ..common::seed_formulation()
        };
        dam_break_front(overrides, Front::Follows);
    }
}

/// Where the dam break's front stands against Koshizuka & Oka's experiment.
#[derive(Clone, Copy, Debug)]
enum Front {
    /// Within 10% of its Z at each of its times: the seed's, whose viscosity drags the water
    /// along the walls as friction (REPORT §3).
    Follows,
    /// Reaching each of its Z earlier in T = t√(2g/L), as a release at once does (an
    /// experiment's gate takes time to open: K&O's own computation leads their measurement by
    /// 0.20–0.29 in Z; docs/bench/engineering-formulation.txt measures a lead of 0.15–0.35 in T
    /// at 5,000–20,000 particles): by 0.05 to 0.5 at this resolution.
    Leads,
}

fn dam_break_front(overrides: sph2d::config::PhysicsOverrides, expected: Front) {
    let kind = ScenarioKind::DamBreak;
    let physics = overrides.for_scenario(kind);
    let setup = sph2d::scenario::build(kind, Resolution::Particles(1000), physics).unwrap();
    let l = setup.geometry.base_length_m as f64;
    let g = 9.81f64;
    let dx = setup.world.spacing_m;
    let ritter = 2.0 * (g * 2.0 * l).sqrt();
    let scale = (2.0 * g / l).sqrt();
    let mut front: Vec<(f64, f32)> = Vec::new();
    let mut worst_density_error = 0.0f32;
    let sim = common::run_until(&setup, 2.9 / scale, |sim, d| {
        front.push((sim.time_s(), d.front_x_m));
        worst_density_error = worst_density_error.max(d.max_density_error);
        assert_eq!(
            d.outside,
            0,
            "a particle left the tank at t = {}",
            sim.time_s()
        );
    });
    assert!(
        worst_density_error < 0.03,
        "density error {worst_density_error}"
    );
    // The front only advances (a particle's width of jitter aside).
    let mut furthest = f32::MIN;
    for &(t, x) in &front {
        assert!(x > furthest - 0.5 * dx, "front went back to {x} at t = {t}");
        furthest = furthest.max(x);
    }
    // Its speed, over windows of 0.01 s, stays under the Ritter limit 2√(gH).
    let mut i = 0;
    while i < front.len() {
        let j = (i..front.len())
            .find(|&j| front[j].0 - front[i].0 >= 0.01)
            .unwrap_or(front.len() - 1);
        if j > i {
            let speed = (front[j].1 - front[i].1) as f64 / (front[j].0 - front[i].0);
            assert!(
                speed < 1.05 * ritter,
                "front speed {speed} m/s at t = {}",
                front[i].0
            );
        }
        i = j.max(i + 1);
    }
    for &(t_exp, z_exp) in &common::KOSHIZUKA_OKA[2..7] {
        match expected {
            Front::Follows => {
                let k = front.iter().position(|&(t, _)| t >= t_exp / scale).unwrap();
                let z = front[k].1 as f64 / l;
                assert!(
                    (z / z_exp - 1.0).abs() < 0.1,
                    "{overrides:?}: at T = {t_exp}: Z = {z}, experiment {z_exp}"
                );
            }
            Front::Leads => {
                let reached = front.iter().find(|&&(_, x)| x as f64 / l >= z_exp).unwrap();
                let lead = t_exp - reached.0 * scale;
                assert!(
                    (0.05..0.5).contains(&lead),
                    "{overrides:?}: Z = {z_exp} at T = {}, the experiment's {t_exp}",
                    reached.0 * scale
                );
            }
        }
    }
    assert!(sim.steps() > 100);
}

#[test]
fn without_gravity_or_walls_momentum_is_conserved() {
    let mut setup = common::setup(ScenarioKind::DamBreak, 400);
    let world = std::sync::Arc::make_mut(&mut setup.world);
    world.gravity_m_s2 = Vec2::ZERO;
    world.boundary = Boundary::open(world.boundary.grid.clone());
    // A stirred, squeezed block: pressure and viscosity both act.
    for (i, p) in setup.particles.iter_mut().enumerate() {
        let phase = i as f32 * 0.7;
        p.velocity_m_s = Vec2::new(phase.sin(), (1.3 * phase).cos()) * 0.5;
        p.position_m *= 0.97;
    }
    let momentum = |sim: &Simulation| {
        sim.particles()
            .unwrap()
            .iter()
            .fold(glam::DVec2::ZERO, |m, p| m + p.velocity_m_s.as_dvec2())
    };
    let mut sim = Simulation::new(&setup, &common::seq(), None).unwrap();
    let before = momentum(&sim);
    let scale: f64 = sim
        .particles()
        .unwrap()
        .iter()
        .map(|p| p.velocity_m_s.length() as f64)
        .sum();
    for _ in 0..200 {
        sim.step().unwrap();
    }
    let after = momentum(&sim);
    let drift = (after - before).length() / scale;
    assert!(drift < 1e-5, "momentum drifted by {drift} of Σ|v|");
    // The forces were not trivially zero: the particles did accelerate.
    let max_acc = sim
        .particles()
        .unwrap()
        .iter()
        .map(|p| p.acceleration_m_s2.length())
        .fold(0.0, f32::max);
    assert!(max_acc > 1.0, "largest acceleration {max_acc} m/s²");
}

#[test]
fn particles_at_a_wall_see_a_full_kernel() {
    // After the first density phase, particles next to walls have rest density like the bulk:
    // the wall layers complete their kernel support.
    let setup = common::setup(ScenarioKind::Hydrostatic, 1000);
    let mut sim = Simulation::new(&setup, &common::seq(), Some(1e-7)).unwrap();
    sim.step().unwrap();
    let top = setup.geometry.blocks[0].max_m.y - setup.world.support_m;
    for p in sim
        .particles()
        .unwrap()
        .iter()
        .filter(|p| p.position_m.y < top)
    {
        let error = (p.density_kg_m3 / 1000.0 - 1.0).abs();
        assert!(
            error < 0.01,
            "density {} at {}",
            p.density_kg_m3,
            p.position_m
        );
    }
}

#[test]
fn free_slip_walls_do_not_drag_the_front_and_the_seeds_no_slip_walls_do() {
    // Lobovský's tank at a coarse resolution to t = 0.2 s (T = 1.14): the front runs along the
    // floor, behind the shallow-water bound 2√(gH) t of Ritter 1892. The seed's viscosity acts
    // against no-slip walls as friction and holds it back; water's own viscosity, the default's
    // at no-slip walls, does not (within 2%, at a front of 0.32 m).
    let front = |walls, formulation: sph2d::config::PhysicsOverrides| {
        let kind = ScenarioKind::Lobovsky;
        let physics = sph2d::scenario::Physics {
            walls,
            ..formulation.for_scenario(kind)
        };
        let setup = sph2d::scenario::build(kind, Resolution::Particles(1500), physics).unwrap();
        let mut last = 0.0;
        common::run_until(&setup, 0.2, |_, d| last = d.front_x_m);
        last - 0.6
    };
    use sph2d::scenario::WallSlip;
    let ritter = 2.0 * (9.81f32 * 0.3).sqrt() * 0.2;
    let seed = common::seed_formulation();
    let (free, no_slip) = (
        front(WallSlip::FreeSlip, seed),
        front(WallSlip::NoSlip, seed),
    );
    assert!(
        free > 1.1 * no_slip,
        "seed: free slip {free} m, no slip {no_slip} m"
    );
    assert!(free < ritter, "seed: free slip {free} m, Ritter {ritter} m");
    let default = Default::default();
    let (free, no_slip) = (
        front(WallSlip::FreeSlip, default),
        front(WallSlip::NoSlip, default),
    );
    assert!(
        (no_slip / free - 1.0).abs() < 0.02,
        "free slip {free} m, no slip {no_slip} m"
    );
    assert!(free < ritter, "free slip {free} m, Ritter {ritter} m");
}

/// Issue 21's count at t = 0.25 s of the dam break (2,000 particles): fluid particles within two
/// spacings of the left wall and more than three above the free surface beside it (the 98th
/// percentile of y over x = 4–8 spacings), with their mean vertical speed and the surface's.
fn clinging(walls: sph2d::scenario::WallSlip, solver: SolverKind) -> (usize, f32, f32) {
    let overrides = sph2d::config::PhysicsOverrides {
        walls: Some(walls),
        ..Default::default()
    };
    clinging_with(overrides, solver, 2000)
}

/// [`clinging`] with `overrides` of the dam break's physics, at `particles`.
fn clinging_with(
    overrides: sph2d::config::PhysicsOverrides,
    solver: SolverKind,
    particles: u64,
) -> (usize, f32, f32) {
    let kind = ScenarioKind::DamBreak;
    let physics = overrides.apply(kind.physics_for(solver));
    let setup = sph2d::scenario::build(kind, Resolution::Particles(particles), physics).unwrap();
    let dx = setup.world.spacing_m;
    let sim = common::run_until(&setup, 0.25, |_, _| {});
    let particles = sim.particles().unwrap();
    let mut beside: Vec<_> = particles
        .iter()
        .filter(|p| (4.0 * dx..=8.0 * dx).contains(&p.position_m.x))
        .collect();
    beside.sort_by(|a, b| a.position_m.y.total_cmp(&b.position_m.y));
    let top = &beside[(0.98 * (beside.len() - 1) as f32) as usize..];
    let surface_y = top[0].position_m.y;
    let surface_vy = top.iter().map(|p| p.velocity_m_s.y).sum::<f32>() / top.len() as f32;
    let stuck: Vec<_> = particles
        .iter()
        .filter(|p| p.position_m.x < 2.0 * dx && p.position_m.y > surface_y + 3.0 * dx)
        .collect();
    let stuck_vy = stuck.iter().map(|p| p.velocity_m_s.y).sum::<f32>() / stuck.len().max(1) as f32;
    (stuck.len(), stuck_vy, surface_vy)
}

#[test]
fn water_falls_from_mirrored_walls_and_clings_to_the_seeds_no_slip_ones() {
    use sph2d::scenario::WallSlip;
    for solver in SolverKind::ALL {
        let (count, vy, surface_vy) = clinging(WallSlip::Mirror, solver);
        assert!(
            count <= 3,
            "{solver:?}: {count} particles cling to the wall"
        );
        assert!(
            count == 0 || vy <= 0.5 * surface_vy,
            "{solver:?}: they fall at {vy} m/s, the surface at {surface_vy} m/s"
        );
    }
    // The count sees what the seed's viscosity does against no-slip walls (REPORT §3).
    let seed = sph2d::config::PhysicsOverrides {
        walls: Some(WallSlip::NoSlip),
        ..common::seed_formulation()
    };
    let (count, _, _) = clinging_with(seed, SolverKind::Wcsph, 2000);
    assert!(count > 10, "the seed's no slip: {count}");
}

#[test]
fn water_falls_from_no_slip_walls_with_wendlands_kernel_and_monaghans_viscosity() {
    // The engineering formulation: α = 0.01 between approaching fluid pairs, water's own ν
    // against the (no-slip) walls, where the seed's α = 0.1 on every pair glued water to them.
    use sph2d::kernel::KernelKind;
    use sph2d::solver::viscosity::ViscosityModel;
    let overrides = sph2d::config::PhysicsOverrides {
        kernel: Some(KernelKind::WendlandC2),
        viscosity: Some(ViscosityModel::Artificial),
        ..Default::default()
    };
    let adami = sph2d::config::PhysicsOverrides {
        wall_pressure: Some(sph2d::solver::wall_pass::WallPressure::Adami),
        ..overrides
    };
    for (name, overrides, solver) in [
        ("per-pair", overrides, SolverKind::Wcsph),
        ("per-pair", overrides, SolverKind::Dfsph),
        ("adami", adami, SolverKind::Wcsph),
    ] {
        let (count, vy, surface_vy) = clinging_with(overrides, solver, 2000);
        assert!(
            count <= 3,
            "{solver} {name}: {count} particles cling to the wall"
        );
        assert!(
            count == 0 || vy <= 0.5 * surface_vy,
            "{solver} {name}: they fall at {vy} m/s, the surface at {surface_vy} m/s"
        );
    }
}

/// A measurement, not a check (docs/bench/engineering-formulation.txt): the clinging count at
/// the engineering issue's resolution, 10,082 particles, for the seed's formulation and the
/// engineering one, both solvers. `cargo test --release --test physics -- --ignored --nocapture`.
#[test]
#[ignore]
fn measure_clinging_at_10082_particles() {
    use sph2d::kernel::KernelKind;
    use sph2d::solver::viscosity::ViscosityModel;
    let engineering = sph2d::config::PhysicsOverrides {
        kernel: Some(KernelKind::WendlandC2),
        viscosity: Some(ViscosityModel::Artificial),
        ..Default::default()
    };
    let adami = sph2d::config::PhysicsOverrides {
        wall_pressure: Some(sph2d::solver::wall_pass::WallPressure::Adami),
        ..engineering
    };
    for (name, overrides, solvers) in [
        ("seed", common::seed_formulation(), &SolverKind::ALL[..]),
        ("engineering", engineering, &SolverKind::ALL[..]),
        ("engineering+adami", adami, &[SolverKind::Wcsph][..]),
    ] {
        for &solver in solvers {
            let (count, vy, surface_vy) = clinging_with(overrides, solver, 10_000);
            println!(
                "MEASURE {name} {solver}: {count} clinging, falling at {vy:.3} m/s, surface {surface_vy:.3} m/s"
            );
        }
    }
}
