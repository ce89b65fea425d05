//! The snapshot's columns against its particles: the phases read only the columns, so a column
//! out of step with the particles would be a wrong neighbour sum that no other test pinpoints.
use super::{Phase, Snapshot, StepContext, run_phase};
use crate::scenario::{self, Resolution, ScenarioKind};

fn assert_columns_match(snapshot: &Snapshot) {
    let c = &snapshot.columns;
    let n = snapshot.particles.len();
    for (i, p) in snapshot.particles.iter().enumerate() {
        let first = |column: &crate::lanes::Column| column.load(i).to_array()[0];
        assert_eq!(first(&c.x_m), p.position_m.x, "x of particle {i}");
        assert_eq!(first(&c.y_m), p.position_m.y, "y of particle {i}");
        assert_eq!(first(&c.vx_m_s), p.velocity_m_s.x, "vx of particle {i}");
        assert_eq!(first(&c.vy_m_s), p.velocity_m_s.y, "vy of particle {i}");
        let rho = p.density_kg_m3;
        assert_eq!(
            first(&c.pressure_over_density_sq),
            p.pressure_pa / (rho * rho)
        );
        assert_eq!(first(&c.specific_volume_m3_kg), 1.0 / rho);
    }
    // The padding lies out of reach of every kernel.
    assert!(c.x_m.load(n - 1).to_array()[1] > 1e9);
}

#[test]
fn the_columns_follow_the_particles_through_a_sort_and_both_phases() {
    let kind = ScenarioKind::DamBreak;
    let setup = scenario::build(kind, Resolution::Particles(500), kind.physics()).unwrap();
    let world = &setup.world;
    let mut snapshot = Snapshot::new(setup.particles.clone(), world.boundary.grid.clone());
    let mut scratch = Vec::new();
    for step in 0..30 {
        let mut visited = 0usize;
        snapshot.sort(&mut scratch, |_| visited += 1);
        assert_eq!(
            visited,
            snapshot.particles.len(),
            "the sort visits every particle once"
        );
        let ctx = StepContext { step, dt_s: 1e-4 };
        for phase in [Phase::DensityPressure, Phase::ForcesIntegration] {
            let mut out = snapshot.particles.clone();
            let mut tally = super::PhaseTally::default();
            run_phase(phase, &mut out, 0, &snapshot, world, ctx, &mut tally).unwrap();
            snapshot.particles = out;
            if phase == Phase::DensityPressure {
                snapshot.refresh_pressure(crate::solver::Solve::Density);
                assert_columns_match(&snapshot);
                // The forces read the walls' values from the pass between the two.
                let walls = 0..world.boundary.positions_m.len();
                crate::solver::wall_pass::wall_pass(walls, &mut snapshot, world);
            }
        }
    }
}

/// A checkpoint or run.json written before the density warm start was an option holds no share:
/// it ran from half, and resumes so; a file without a solver at all is WCSPH's defaults.
#[test]
fn a_solver_written_before_the_warm_start_option_reads_as_half() {
    let old = r#"{"kind":"dfsph","density_tolerance":0.0005,"divergence_tolerance":0.001,"cfl_factor":0.4}"#;
    let solver: super::Solver = serde_json::from_str(old).unwrap();
    assert_eq!(solver.density_warm_start, 0.5);
    assert_eq!(super::Solver::default().density_warm_start, 1.0);
    let written = serde_json::to_string(&super::Solver::default()).unwrap();
    let back: super::Solver = serde_json::from_str(&written).unwrap();
    assert_eq!(back, super::Solver::default());
}

/// Antuono's renormalised gradient is exact on a linear density field: in the bulk, by the
/// walls, and at the free surface where the kernel is cut in half; and the columns the density
/// pass reads hold it.
#[test]
fn the_renormalised_density_gradient_is_exact_on_a_linear_field_up_to_the_free_surface() {
    let kind = ScenarioKind::Hydrostatic;
    let setup = scenario::build(kind, Resolution::Particles(800), kind.physics()).unwrap();
    let world = &setup.world;
    let gradient = glam::Vec2::new(3.0, -20.0);
    let mut particles = setup.particles.clone();
    for p in &mut particles {
        p.density_kg_m3 = 1000.0 + gradient.dot(p.position_m);
    }
    let (mut snapshot, out) = density_gradients(particles, world);
    let top = out.iter().map(|p| p.position_m.y).fold(0.0, f32::max);
    let mut surface = 0;
    for (i, p) in out.iter().enumerate() {
        let found = snapshot.scratch.get(i).density_gradient_kg_m4();
        assert!(
            (found - gradient).length() < 1e-3 * gradient.length(),
            "particle at {}: {found} against {gradient}",
            p.position_m
        );
        surface += usize::from(p.position_m.y == top);
    }
    assert!(surface > 10, "the top row is the free surface");
    snapshot.particles = out;
    snapshot.refresh_density_gradient();
    let c = &snapshot.columns;
    for i in 0..snapshot.particles.len() {
        let g = snapshot.scratch.get(i).density_gradient_kg_m4();
        assert_eq!(c.density_gradient_x_kg_m4.load(i).to_array()[0], g.x);
        assert_eq!(c.density_gradient_y_kg_m4.load(i).to_array()[0], g.y);
    }
}

/// Where the renormalisation matrix is singular (a particle alone, or neighbours along one
/// line) the gradient is zero, never the inverse of nothing.
#[test]
fn the_density_gradient_of_a_lone_particle_or_a_line_is_zero() {
    let kind = ScenarioKind::Hydrostatic;
    let setup = scenario::build(kind, Resolution::Particles(800), kind.physics()).unwrap();
    let world = &setup.world;
    let spacing = world.spacing_m;
    let at = |x: f32, y: f32, density_kg_m3: f32, id: u32| crate::particle::Particle {
        position_m: glam::Vec2::new(x, y),
        density_kg_m3,
        id,
        ..Default::default()
    };
    // One particle alone in the middle of the tank, three in a row near its top.
    let particles = vec![
        at(0.1, 0.1, 1000.0, 0),
        at(0.05, 0.18, 1000.0, 1),
        at(0.05 + spacing, 0.18, 1001.0, 2),
        at(0.05 + 2.0 * spacing, 0.18, 1002.0, 3),
    ];
    let (snapshot, out) = density_gradients(particles, world);
    for (i, p) in out.iter().enumerate() {
        assert_eq!(
            snapshot.scratch.get(i).density_gradient_kg_m4(),
            glam::Vec2::ZERO,
            "particle {}",
            p.id
        );
    }
}

/// The snapshot of `particles` in the grid's order, and the density gradient pass's results.
fn density_gradients(
    particles: Vec<crate::particle::Particle>,
    world: &super::World,
) -> (Snapshot, Vec<crate::particle::Particle>) {
    one_pass(Phase::DensityGradient, particles, world, 1e-4)
}

/// The snapshot of `particles` in the grid's order, and `phase`'s results over a step `dt_s`.
fn one_pass(
    phase: Phase,
    particles: Vec<crate::particle::Particle>,
    world: &super::World,
    dt_s: f32,
) -> (Snapshot, Vec<crate::particle::Particle>) {
    let mut snapshot = Snapshot::new(particles, world.boundary.grid.clone());
    snapshot.keep_step_scratch(phase.writes_step_scratch());
    snapshot.sort(&mut Vec::new(), |_| {});
    let mut out = snapshot.particles.clone();
    let ctx = StepContext { step: 0, dt_s };
    let mut tally = super::PhaseTally::default();
    run_phase(phase, &mut out, 0, &snapshot, world, ctx, &mut tally).unwrap();
    (snapshot, out)
}

/// Two particles of a thin film that the wall guard lays almost on top of each other exchange
/// density by the diffusion at a bounded rate: one step narrows their difference and never
/// reverses it, however close they are (the spiky gradient's `(dW/dr)/r` grows as `1/r`; a pair
/// 62 µm apart on the impact wall of a 90,000-particle Lobovský run once tripled a density in
/// two steps).
#[test]
fn density_diffusion_between_two_close_particles_narrows_their_difference_and_never_reverses_it() {
    let kind = ScenarioKind::Hydrostatic;
    let mut physics = kind.physics();
    physics.density_diffusion = crate::scenario::DensityDiffusion::Molteni;
    let setup = scenario::build(kind, Resolution::Particles(4000), physics).unwrap();
    let world = &setup.world;
    let dt_s = world.dt_for(0.0, 0.0);
    let h = world.smoothing_length_m();
    let (light, dense) = (400.0f32, 950.0f32);
    let mut last_change = f32::INFINITY;
    for r_over_h in [0.5f32, 0.4, 0.3, 0.2, 0.1, 1e-2, 1e-3, 1e-4] {
        // At rest, in the middle of the tank, walls and other water out of reach.
        let at = |x: f32, density_kg_m3: f32, id: u32| crate::particle::Particle {
            position_m: glam::Vec2::new(x, 0.15),
            density_kg_m3,
            id,
            ..Default::default()
        };
        let particles = vec![at(0.1, light, 0), at(0.1 + r_over_h * h, dense, 1)];
        let (_, out) = one_pass(Phase::DensityPressure, particles, world, dt_s);
        let density = |id: u32| out.iter().find(|p| p.id == id).unwrap().density_kg_m3;
        let (a, b) = (density(0), density(1));
        assert!(
            light <= a && a <= b && b <= dense,
            "at r = {r_over_h} h: {light} and {dense} kg/m³ became {a} and {b}"
        );
        // Closer than η the exchange slows down, as the kernel's weight of the pair does.
        if r_over_h < 0.1 {
            assert!(a - light <= last_change, "at r = {r_over_h} h: {a}");
        }
        last_change = a - light;
    }
}

/// A pass after the step's density pass visits only the chunks that pass noted
/// ([`super::near`]) and computes the bits of one that scans every candidate: each later phase
/// of both solvers, with each kernel and under each wall model, on a dam break in motion.
#[test]
fn the_passes_after_the_density_pass_leave_out_chunks_without_neighbours_and_keep_the_bits() {
    use crate::kernel::KernelKind;
    use crate::scenario::WallSlip;
    use crate::solver::{SolverKind, pairs};
    let kind = ScenarioKind::DamBreak;
    let mut cases = Vec::new();
    for solver in [SolverKind::Wcsph, SolverKind::Dfsph] {
        for kernel in [
            KernelKind::WendlandC2,
            KernelKind::CubicSpline,
            KernelKind::Muller,
        ] {
            cases.push((solver, kernel, WallSlip::NoSlip));
        }
        cases.push((solver, KernelKind::WendlandC2, WallSlip::Mirror));
    }
    for (solver, kernel, walls) in cases {
        let mut physics = kind.physics_for(solver);
        physics.kernel = kernel;
        physics.support_factor = kernel.default_support_factor();
        physics.walls = walls;
        let setup = scenario::build(kind, Resolution::Particles(1500), physics).unwrap();
        let config = crate::backend::BackendConfig {
            kind: crate::backend::BackendKind::Seq,
            workers: 1,
            batches: None,
            snapshot: crate::backend::SnapshotMode::Arc,
            domains: None,
        };
        let mut sim = crate::sim::Simulation::new(&setup, &config, None).unwrap();
        // Into the collapse, the front along the floor: particles at walls and free surfaces.
        for _ in 0..60 {
            sim.step().unwrap();
        }
        let world = sim.world();
        let ctx = StepContext {
            step: sim.steps(),
            dt_s: sim.last_dt_s(),
        };
        let mut snapshot = Snapshot::new(
            sim.particles().unwrap().to_vec(),
            world.boundary.grid.clone(),
        );
        snapshot.keep_step_scratch(true);
        snapshot.sort(&mut Vec::new(), |_| {});
        snapshot.refresh_acceleration();
        let run = |phase, snapshot: &Snapshot| {
            let mut out = snapshot.particles.clone();
            let mut tally = super::PhaseTally::default();
            run_phase(phase, &mut out, 0, snapshot, world, ctx, &mut tally).unwrap();
            (out, tally)
        };
        let (first, later): (Phase, &[Phase]) = match solver {
            SolverKind::Wcsph => (Phase::DensityPressure, &[Phase::ForcesIntegration]),
            SolverKind::Dfsph => (
                Phase::DensityDivergence,
                &[
                    Phase::PressureAcceleration(super::Solve::Divergence),
                    Phase::PressureUpdate(super::Solve::Divergence),
                    Phase::DivergenceCorrection,
                    Phase::NonPressure,
                    Phase::DensityWarmStart,
                    Phase::PressureAcceleration(super::Solve::Density),
                    Phase::PressureUpdate(super::Solve::Density),
                    Phase::PressureIntegration,
                ],
            ),
        };
        // The density pass notes every particle's chunks.
        snapshot.particles = run(first, &snapshot).0;
        snapshot.refresh_pressure(super::Solve::Density);
        let wall_particles = 0..world.boundary.positions_m.len();
        super::wall_pass::wall_pass(wall_particles, &mut snapshot, world);
        let n = snapshot.particles.len();
        assert!((0..n).all(|i| snapshot.near.get(i).is_some()), "{solver:?}");
        // A copy whose notes are not those of its positions scans every candidate.
        let mut full = snapshot.clone();
        full.near.invalidate();
        for &phase in later {
            let ((noted, noted_tally), (scanned, scanned_tally)) =
                (run(phase, &snapshot), run(phase, &full));
            let bits = |ps: &[crate::particle::Particle]| -> Vec<u32> {
                ps.iter()
                    .flat_map(|p| p.values().map(f32::to_bits))
                    .collect()
            };
            let case = format!("{solver:?} {kernel:?} {walls:?} {phase}");
            assert!(bits(&noted) == bits(&scanned), "{case}");
            assert_eq!(
                noted_tally.residual_sum, scanned_tally.residual_sum,
                "{case}"
            );
        }
        // And the notes leave chunks out.
        let mut chunks = [0usize; 2];
        for (i, p) in snapshot.particles.iter().enumerate() {
            pairs::fluid_near(&snapshot, i, p.position_m, |_, _, _| chunks[0] += 1);
            pairs::fluid(&snapshot, p.position_m, |_, _, _| chunks[1] += 1);
        }
        assert!(
            (chunks[0] as f64) < 0.85 * chunks[1] as f64,
            "{solver:?} {kernel:?}: {chunks:?}"
        );
    }
}

#[test]
fn a_written_batch_fails_with_its_first_unsound_particle() {
    use crate::particle::Particle;
    let sound = |id| Particle {
        density_kg_m3: 1000.0,
        id,
        ..Particle::default()
    };
    let mut batch: Vec<Particle> = (0..20).map(sound).collect();
    assert!(super::check_written(&batch, Phase::NonPressure).is_ok());
    batch[13].velocity_m_s.y = f32::INFINITY;
    batch[7].pressure_pa = f32::NAN;
    batch[17].density_kg_m3 = 0.0;
    let fault = super::check_written(&batch, Phase::NonPressure).unwrap_err();
    assert_eq!(fault.particle_id, 7, "the first in the batch's order");
    assert!(fault.what.contains("non-finite"), "{}", fault.what);
    batch[7].pressure_pa = 0.0;
    batch[13].velocity_m_s.y = 0.0;
    let fault = super::check_written(&batch, Phase::NonPressure).unwrap_err();
    assert_eq!(fault.particle_id, 17);
    assert!(fault.what.contains("not positive"), "{}", fault.what);
    // The id's bits are not a value: an id whose bits read as NaN is sound.
    batch[17].density_kg_m3 = 1000.0;
    batch[3].id = u32::MAX;
    assert!(super::check_written(&batch, Phase::NonPressure).is_ok());
}
