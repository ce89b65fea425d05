use super::*;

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
    assert!(
        matches!(
            err,
            SetupError::TooLarge { .. } | SetupError::TooManyCells { .. }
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
    let sum = lattice_density_sum(&w.poly6, w.support_m, w.spacing_m);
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
    let setup = build(
        ScenarioKind::DamBreak,
        Resolution::Particles(1000),
        Physics::default(),
    )
    .unwrap();
    let w = &setup.world;
    // Spiky at 2.6 Δx on a square lattice: the discrete gradient is about 6% weak.
    assert!((1.0 / w.pressure_gradient_normalisation - 0.942).abs() < 0.01);
    // A wider support needs less correction.
    let wide = Physics {
        support_factor: 4.0,
        ..Physics::default()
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
fn the_sound_speed_scales_with_the_square_root_of_gravity() {
    for kind in [
        ScenarioKind::DamBreak,
        ScenarioKind::Hydrostatic,
        ScenarioKind::Drop,
    ] {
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
