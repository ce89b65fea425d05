use super::build::lattice_density_sum;
use super::*;
use crate::boundary::Boundary;

#[test]
fn the_resolution_sets_the_particle_count() {
    for n in [400u64, 2_278, 10_000] {
        let setup = build(
            ScenarioKind::DamBreak,
            Resolution::Particles(n),
            Physics::default(),
        )
        .unwrap();
        assert_eq!(setup.fluid_particles(), setup.particles.len());
        let got = setup.particles.len() as f64;
        assert!((got / n as f64 - 1.0).abs() < 0.1, "asked {n}, got {got}");
        // The spacing divides the column width exactly.
        let divisions = dam_break::COLUMN_WIDTH_M / setup.world.spacing_m;
        assert!((divisions - divisions.round()).abs() < 1e-3);
    }
}

#[test]
fn bad_resolutions_are_refused() {
    let physics = Physics::default();
    assert!(build(ScenarioKind::DamBreak, Resolution::Particles(0), physics).is_err());
    for s in [0.0, -1.0, f32::NAN, f32::INFINITY] {
        assert!(
            build(ScenarioKind::DamBreak, Resolution::Spacing(s), physics).is_err(),
            "{s}"
        );
    }
    let err = build(
        ScenarioKind::DamBreak,
        Resolution::Particles(u64::MAX / 2),
        physics,
    )
    .unwrap_err();
    // Its spacing, 0.07 nm, is refused first: finer than 32-bit kernel sums hold.
    assert!(
        matches!(
            err,
            SetupError::TooLarge { .. }
                | SetupError::TooManyCells { .. }
                | SetupError::Resolution(_)
        ),
        "{err}"
    );
}

#[test]
fn the_lattice_mass_gives_rest_density() {
    let setup = build(
        ScenarioKind::Hydrostatic,
        Resolution::Particles(1000),
        Physics::default(),
    )
    .unwrap();
    let w = &setup.world;
    let sum = lattice_density_sum(&w.kernel, w.support_m, w.spacing_m);
    assert!((w.particle_mass_kg * sum / 1000.0 - 1.0).abs() < 1e-6);
    // And the mass is close to ρ0 Δx², the lattice's area per particle.
    let naive = 1000.0 * w.spacing_m * w.spacing_m;
    assert!((w.particle_mass_kg / naive - 1.0).abs() < 0.05);
}

#[test]
fn the_walls_are_deep_enough_for_the_kernel() {
    let setup = build(
        ScenarioKind::DamBreak,
        Resolution::Particles(2000),
        Physics::default(),
    )
    .unwrap();
    let w = &setup.world;
    assert_eq!(
        w.boundary.positions_m.len(),
        Boundary::count(setup.geometry.tank_m, w.spacing_m, 3)
    );
    let deepest = w
        .boundary
        .positions_m
        .iter()
        .map(|p| -p.y)
        .fold(f32::MIN, f32::max);
    assert!(
        deepest + 0.5 * w.spacing_m >= w.support_m,
        "layers reach one support below the floor"
    );
}

#[test]
fn the_gradient_normalisation_is_the_lattice_consistency_sum() {
    let muller = Physics {
        kernel: crate::kernel::KernelKind::Muller,
        support_factor: crate::kernel::KernelKind::Muller.default_support_factor(),
        ..Physics::default()
    };
    let setup = build(ScenarioKind::DamBreak, Resolution::Particles(1000), muller).unwrap();
    let w = &setup.world;
    // Spiky at 2.6 Δx on a square lattice: the discrete gradient is about 6% weak.
    assert!((1.0 / w.pressure_gradient_normalisation - 0.942).abs() < 0.01);
    // A wider support needs less correction.
    let wide = Physics {
        support_factor: 4.0,
        ..muller
    };
    let setup = build(ScenarioKind::DamBreak, Resolution::Particles(1000), wide).unwrap();
    assert!((1.0 / setup.world.pressure_gradient_normalisation - 0.985).abs() < 0.01);
}

#[test]
fn a_tank_too_large_for_its_grid_is_refused() {
    // 100 particles in a 1 km tank: few particles, but ~10¹¹ grid cells.
    let mut geometry = ScenarioKind::DamBreak.geometry();
    geometry.tank_m = Vec2::splat(1000.0);
    let err = build_with(
        ScenarioKind::DamBreak,
        geometry,
        Resolution::Particles(100_000),
        Physics::default(),
    )
    .unwrap_err();
    assert!(matches!(err, SetupError::TooManyCells { .. }), "{err}");
}

#[test]
fn a_tank_whose_grid_would_outgrow_its_water_is_refused_before_it_is_allocated() {
    // The config template's column in a 1000 m tank, 300 particles asked: about 10⁹ cells,
    // which took 27 s and 11.7 GB for one step (2026-12-22).
    let mut geometry = ScenarioKind::DamBreak.geometry();
    geometry.tank_m = Vec2::splat(1000.0);
    let start = std::time::Instant::now();
    let err = build_with(
        ScenarioKind::DamBreak,
        geometry.clone(),
        Resolution::Particles(300),
        Physics::default(),
    )
    .unwrap_err();
    let SetupError::SparseGrid { cells, .. } = err else {
        panic!("{err}")
    };
    assert!(cells > 100_000_000, "{cells}");
    assert!(start.elapsed() < std::time::Duration::from_secs(1));
    // A 10 m pond in it at 5 cm is refused too, and runs at the spacing the refusal names.
    geometry.blocks[0].max_m = Vec2::splat(10.0);
    geometry.base_length_m = 10.0;
    let at = |spacing_m: f32| {
        build_with(
            ScenarioKind::DamBreak,
            geometry.clone(),
            Resolution::Spacing(spacing_m),
            Physics::default(),
        )
    };
    let Err(SetupError::SparseGrid {
        spacing_to_fit_m, ..
    }) = at(0.05)
    else {
        panic!("a 10 m pond at 5 cm in a 1 km tank was not refused")
    };
    let fits = at(spacing_to_fit_m as f32 * 1.01).unwrap();
    assert!(fits.world.boundary.grid.cell_count() as f64 <= super::SPARSE_GRID_CELLS);
}

#[test]
fn the_sound_speed_scales_with_the_square_root_of_gravity() {
    for kind in ScenarioKind::ALL {
        let c0 = |g: f32| {
            let physics = Physics {
                gravity_m_s2: g,
                ..kind.physics()
            };
            build(kind, Resolution::Particles(300), physics)
                .unwrap()
                .world
                .eos
                .sound_speed_m_s
        };
        let ratio = c0(4.0 * 9.81) / c0(9.81);
        assert!((ratio - 2.0).abs() < 1e-5, "{kind:?}: c0 ×{ratio} for 4 g");
    }
}

#[test]
fn the_lobovsky_tank_and_its_sensors_are_the_papers_and_scale_with_the_water_height() {
    let g = ScenarioKind::Lobovsky.geometry();
    assert_eq!(g.tank_m, Vec2::new(1.61, 0.6));
    assert_eq!(g.blocks.len(), 1);
    assert_eq!(
        (g.blocks[0].min_m, g.blocks[0].max_m),
        (Vec2::ZERO, Vec2::new(0.6, 0.3))
    );
    assert_eq!(g.water_height_m(), 0.3);
    // T = t √(g/H) = 7 by default.
    assert!((g.default_until_s * (9.81f64 / 0.3).sqrt() - 7.0).abs() < 1e-6);
    let sensors: Vec<(&str, f32)> = g
        .sensors
        .iter()
        .map(|s| (s.name.as_str(), s.at_m))
        .collect();
    assert_eq!(
        sensors,
        [("S1", 0.003), ("S2", 0.015), ("S3", 0.03), ("S4", 0.08)]
    );
    assert!(
        g.sensors
            .iter()
            .all(|s| s.wall == crate::sensor::Wall::Right)
    );
    // The impact wall stands 1.01 m from the column.
    assert!((g.tank_m.x - g.blocks[0].max_m.x - 1.01).abs() < 1e-6);
    // At H = 0.6 m every length doubles.
    let big = super::lobovsky::geometry(0.6);
    assert!((big.tank_m - 2.0 * g.tank_m).length() < 1e-6);
    assert!((big.sensors[3].at_m - 0.16).abs() < 1e-6);
    // The default resolution resolves H with about 70 spacings.
    let setup = build(
        ScenarioKind::Lobovsky,
        Resolution::Particles(10_000),
        Physics::default(),
    )
    .unwrap();
    let per_height = 0.3 / setup.world.spacing_m;
    assert!((per_height - 71.0).abs() < 1e-3, "{per_height}");
    assert_eq!(setup.world.sensors.len(), 4);
}

/// A config that gives a preset's own blocks changes nothing: fitting the lengths to them
/// gives each preset's spacing base and speed height.
#[test]
fn every_presets_lengths_are_those_of_its_blocks() {
    for kind in ScenarioKind::ALL {
        let preset = kind.geometry();
        let mut fitted = preset.clone();
        fitted.fit_lengths_to_blocks();
        assert_eq!(fitted, preset, "{}", kind.name());
    }
    let mut tall = ScenarioKind::DamBreak.geometry();
    tall.blocks = vec![Block {
        min_m: Vec2::new(0.0, 0.0),
        max_m: Vec2::new(0.2, 0.4),
    }];
    tall.fit_lengths_to_blocks();
    assert_eq!((tall.base_length_m, tall.speed_height_m), (0.2, 0.4));
}

#[test]
fn every_preset_runs_the_engineering_formulation_and_dfsph_its_own_walls_and_step_control() {
    use crate::solver::SolverKind;
    use crate::solver::viscosity::ViscosityModel;
    use crate::solver::wall_pass::WallPressure;
    let wendland = crate::kernel::KernelKind::WendlandC2;
    for kind in ScenarioKind::ALL {
        let w = kind.physics_for(SolverKind::Wcsph);
        assert_eq!(
            (w.kernel, w.viscosity, w.wall_pressure, w.viscosity_alpha),
            (
                wendland,
                ViscosityModel::Artificial,
                WallPressure::Adami,
                0.01
            ),
            "{kind:?}"
        );
        assert_eq!(w.support_factor, wendland.default_support_factor());
        let d = kind.physics_for(SolverKind::Dfsph);
        // The contact guard never places a particle on the wall line, under either solver.
        let hold = crate::boundary::WallContact::Hold;
        assert_eq!((w.wall_contact, d.wall_contact), (hold, hold), "{kind:?}");
        assert_eq!(
            (
                d.kernel,
                d.viscosity,
                d.viscosity_alpha,
                d.wall_pressure,
                d.density_diffusion,
                d.solver.step_control
            ),
            (
                wendland,
                ViscosityModel::Artificial,
                0.01,
                WallPressure::PerPair,
                DensityDiffusion::None,
                crate::solver::timestep::StepControl::Iterations
            ),
            "{kind:?}"
        );
        // The command line's overrides pick the preset of the solver they name.
        let dfsph = crate::config::PhysicsOverrides {
            solver: crate::config::SolverOverrides {
                kind: Some(SolverKind::Dfsph),
                ..Default::default()
            },
            ..Default::default()
        };
        assert_eq!(dfsph.for_scenario(kind), d);
    }
}

#[test]
fn the_estimate_counts_the_step_scratch_of_the_programs_that_keep_one() {
    use crate::program::Program;
    use crate::solver::SolverKind;
    for solver in SolverKind::ALL {
        for diffusion in [
            DensityDiffusion::None,
            DensityDiffusion::Molteni,
            DensityDiffusion::Fourtakas,
            DensityDiffusion::Antuono,
        ] {
            let kind = ScenarioKind::DamBreak;
            let mut physics = kind.physics_for(solver);
            physics.density_diffusion = diffusion;
            let setup = build(kind, Resolution::Particles(300), physics).unwrap();
            let keeps = Program::for_world(&setup.world).keeps_step_scratch();
            assert_eq!(
                setup.memory.step_scratch, keeps,
                "{solver:?}, {diffusion:?}"
            );
            assert_eq!(
                keeps,
                solver == SolverKind::Dfsph || diffusion == DensityDiffusion::Antuono
            );
        }
    }
}
