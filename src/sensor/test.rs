use super::*;
use crate::particle::Particle;
use crate::scenario::{self, Resolution, ScenarioKind};
use crate::solver::{SolverKind, World};

fn tank() -> Vec2 {
    Vec2::new(1.0, 0.5)
}

fn spec(wall: Wall, at_m: f32) -> SensorSpec {
    SensorSpec {
        name: "S".into(),
        wall,
        at_m,
        face_m: 0.01,
        probe_points: 0,
    }
}

/// The hydrostatic tank (0.2 m square, water 0.1 m deep) on a 5 mm lattice, with `sensors`,
/// `solver` and gravity `g`; its water at rest with pressure `pressure(y)` and the density of it.
fn tank_of(
    sensors: &[SensorSpec],
    solver: SolverKind,
    g: f32,
    pressure: impl Fn(f32) -> f32,
) -> (World, Vec<Particle>) {
    let kind = ScenarioKind::Hydrostatic;
    let mut geometry = kind.geometry();
    geometry.sensors = sensors.to_vec();
    let physics = kind.physics_for(solver);
    let mut setup =
        scenario::build_with(kind, geometry, Resolution::Spacing(0.005), physics).unwrap();
    // The sound speed stays the tank's (it scales with √g: none at g = 0).
    std::sync::Arc::make_mut(&mut setup.world).gravity_m_s2 = Vec2::new(0.0, -g);
    let eos = setup.world.eos;
    let water = setup
        .particles
        .iter()
        .map(|p| Particle {
            density_kg_m3: eos.rest_density_kg_m3,
            pressure_pa: pressure(p.position_m.y),
            ..*p
        })
        .collect();
    (std::sync::Arc::unwrap_or_clone(setup.world), water)
}

/// The wall particles' values a step's wall pass gives them from `water` (none without one).
fn walls_of(world: &World, water: &[Particle]) -> crate::solver::wall_pass::WallColumns {
    use crate::solver::wall_pass::{WallPressure, wall_pass};
    let mut snapshot = crate::solver::Snapshot::new(water.to_vec(), world.boundary.grid.clone());
    snapshot.sort(&mut Vec::new(), |_| {});
    snapshot.refresh_pressure(crate::solver::Solve::Density);
    if world.wall_pressure == WallPressure::Adami {
        wall_pass(0..world.boundary.positions_m.len(), &mut snapshot, world);
    }
    snapshot.walls
}

fn readings(world: &World, water: &[Particle]) -> Vec<f64> {
    let mut sums = SensorSums::default();
    crate::solver::add_sensor_loads(&mut sums, water, &walls_of(world, water), world);
    sums.readings_pa(&world.sensors)
}

#[test]
fn a_wet_face_reads_the_load_of_a_hydrostatic_pressure_and_a_dry_one_reads_zero() {
    let g = 9.81;
    let specs = [
        spec(Wall::Right, 0.05),
        spec(Wall::Left, 0.02),
        spec(Wall::Floor, 0.1),
        spec(Wall::Right, 0.15),
        spec(Wall::Roof, 0.1),
    ];
    let (mut world, water) = tank_of(&specs, SolverKind::Wcsph, g, |y| 1000.0 * g * (0.1 - y));
    use crate::solver::wall_pass::WallPressure;
    for wall_pressure in [WallPressure::Adami, WallPressure::PerPair] {
        world.wall_pressure = wall_pressure;
        let read = readings(&world, &water);
        // Both wall models continue the fluid's gradient into the wall, so each wall particle
        // carries the hydrostatic load of its segment: at 20 spacings of depth the discrete
        // load reads 2.0% low by the mirror, 2.5–3.0% by the wall pass, whose walls take the
        // density of their pressure (measured; within 1.1% at 35 spacings, tests/physics.rs).
        for (k, depth) in [(0, 0.05), (1, 0.08), (2, 0.1)] {
            let expected = 1000.0 * g as f64 * depth;
            assert!(
                (read[k] / expected - 1.0).abs() < 0.035,
                "{wall_pressure:?} {:?}: {} against {expected}",
                specs[k],
                read[k]
            );
        }
        // Above the water, and on the roof: dry.
        assert_eq!(read[3], 0.0);
        assert_eq!(read[4], 0.0);
    }
}

#[test]
fn the_load_is_the_solvers_wall_model_dfsphs_pushing_once_with_the_particles_pressure() {
    // Without gravity and at one pressure, WCSPH's walls mirror it and carry it whole;
    // DFSPH's push a particle with its own pressure once (the variational term of a density
    // summed over the walls), so the same field loads them half: its layer by a wall carries
    // twice the pressure to hold a load, and the load, not that layer, is what a wall feels.
    // Wendland's kernel has no lattice constant: its discrete gradient is 0.8% weak on the
    // lattice and the lattice's mass 0.6% light (`scenario::lattice_gradient_sum`), so the
    // load m² Σ (π_f + π_b) ∇W reads 2% low; the wall pass's walls also take the density of
    // their pressure, 0.5% more at this pressure (measured; 6% at 5 kPa, 4% above ρ0).
    use crate::solver::wall_pass::WallPressure;
    let p0 = 500.0;
    let specs = [spec(Wall::Right, 0.05), spec(Wall::Floor, 0.07)];
    for (solver, wall_pressure, share, within) in [
        (SolverKind::Wcsph, WallPressure::PerPair, 1.0, 0.025),
        (SolverKind::Wcsph, WallPressure::Adami, 1.0, 0.03),
        (SolverKind::Dfsph, WallPressure::PerPair, 0.5, 0.025),
    ] {
        let (mut world, water) = tank_of(&specs, solver, 0.0, |_| p0);
        world.wall_pressure = wall_pressure;
        for reading in readings(&world, &water) {
            assert!(
                (reading / (share * p0 as f64) - 1.0).abs() < within,
                "{solver:?} {wall_pressure:?}: {reading}"
            );
        }
    }
}

#[test]
fn a_face_the_water_covers_in_part_reads_its_share() {
    let p0 = 5000.0;
    // The water's top row is at 0.0975 m: the face 0.095..0.105 m has its lower half beside it.
    let specs = [spec(Wall::Right, 0.05), spec(Wall::Right, 0.1)];
    let (world, water) = tank_of(&specs, SolverKind::Wcsph, 0.0, |_| p0);
    let read = readings(&world, &water);
    let share = read[1] / read[0];
    assert!(share > 0.35 && share < 0.65, "{share}");
}

#[test]
fn sums_merged_from_any_split_give_the_same_bits() {
    let g = 9.81;
    let specs: Vec<SensorSpec> = [0.01, 0.05, 0.08]
        .iter()
        .map(|&h| spec(Wall::Right, h))
        .collect();
    for solver in [SolverKind::Wcsph, SolverKind::Dfsph] {
        let (world, water) = tank_of(&specs, solver, g, |y| {
            1000.0 * g * (0.1 - y) + 37.0 * (y * 1e3).sin()
        });
        let walls = walls_of(&world, &water);
        let sum_of = |parts: &[&[Particle]]| {
            let mut total = SensorSums::default();
            for part in parts.iter().rev() {
                let mut s = SensorSums::default();
                crate::solver::add_sensor_loads(&mut s, part, &walls, &world);
                total.merge(&s);
            }
            total
        };
        let whole = sum_of(&[&water]);
        let (a, rest) = water.split_at(333);
        let (b, c) = rest.split_at(17);
        assert_eq!(sum_of(&[a, b, c]), whole);
        assert!(whole.readings_pa(&world.sensors).iter().all(|p| *p > 0.0));
    }
}

#[test]
fn sensors_off_their_wall_or_named_twice_are_refused() {
    let ok = spec(Wall::Right, 0.1);
    assert!(SensorSpec::check_all(std::slice::from_ref(&ok), tank()).is_ok());
    let off = spec(Wall::Right, 0.499);
    assert!(
        SensorSpec::check_all(&[off], tank())
            .unwrap_err()
            .contains("within the right wall")
    );
    let twice = SensorSpec::check_all(&[ok.clone(), ok.clone()], tank()).unwrap_err();
    assert!(twice.contains("named twice"), "{twice}");
    let bad_name = SensorSpec {
        name: "a,b".into(),
        ..ok.clone()
    };
    assert!(SensorSpec::check_all(&[bad_name], tank()).is_err());
    let many = vec![ok; MAX_SENSORS + 1];
    assert!(
        SensorSpec::check_all(&many, tank())
            .unwrap_err()
            .contains("at most")
    );
}

/// A face narrower than 32-bit positions resolve where it sits has ends that round to one
/// point: its length was 0 and every reading NaN (0/0) in sensors.csv.
#[test]
fn a_face_too_small_to_resolve_at_its_place_is_refused_and_a_resolvable_one_reads() {
    let at_m = 0.1;
    let spacing = at_m * f32::EPSILON;
    for face_m in [1e-44, spacing, 100.0 * spacing] {
        let tiny = SensorSpec {
            face_m,
            ..spec(Wall::Right, at_m)
        };
        let error = SensorSpec::check_all(&[tiny], tank()).unwrap_err();
        assert!(error.contains("resolve"), "{error}");
        assert!(error.lines().count() == 1, "{error}");
    }
    // A micrometre, under the water of the hydrostatic tank: the load of the segment it is in.
    let small = SensorSpec {
        face_m: 1e-6,
        ..spec(Wall::Right, 0.05)
    };
    SensorSpec::check_all(std::slice::from_ref(&small), tank()).unwrap();
    let (world, water) = tank_of(&[small], SolverKind::Wcsph, 9.81, |_| 1000.0);
    let reading = readings(&world, &water)[0];
    assert!(reading.is_finite() && reading > 0.0, "{reading}");
}

/// A name too long to be one is quoted by its length, not echoed whole.
#[test]
fn a_long_sensor_name_is_refused_without_echoing_it() {
    let long = SensorSpec {
        name: "a".repeat(5000),
        ..spec(Wall::Right, 0.1)
    };
    let error = SensorSpec::check_all(&[long], tank()).unwrap_err();
    assert!(error.len() < 200, "{error}");
    assert!(error.contains("5000"), "{error}");
}

#[test]
fn faces_narrower_than_the_spacing_are_warned_of_and_two_on_one_particle_read_the_same() {
    // A 5 mm lattice: faces of 1 mm on the right wall, two on the same particle (the one
    // around y = 0.0525 m) and one on another; a 10 mm face has none of it.
    let narrow = |name: &str, at_m: f32| SensorSpec {
        name: name.into(),
        wall: Wall::Right,
        at_m,
        face_m: 0.001,
        probe_points: 0,
    };
    let specs = [
        narrow("A", 0.052),
        narrow("B", 0.053),
        narrow("C", 0.03),
        spec(Wall::Right, 0.07),
    ];
    let (world, water) = tank_of(&specs, SolverKind::Wcsph, 9.81, |y| {
        1000.0 * 9.81 * (0.1 - y)
    });
    let warnings = Sensor::coarse_faces(&world.sensors);
    assert_eq!(warnings.len(), 4, "{warnings:#?}");
    for name in ["A", "B", "C"] {
        assert!(
            warnings
                .iter()
                .any(|w| w.starts_with(&format!("sensor \"{name}\": its face")))
        );
    }
    assert!(warnings[3].contains("\"A\" and \"B\" lie on the same wall particles"));
    let read = readings(&world, &water);
    assert_eq!(read[0], read[1], "the same particle, the same reading");
    assert_ne!(read[0], read[2]);
}
