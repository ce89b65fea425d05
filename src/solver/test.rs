//! The snapshot's columns against its particles: the phases read only the columns, so a column
//! out of step with the particles would be a wrong neighbour sum that no other test pinpoints.
use super::{Phase, Snapshot, StepContext, run_phase};
use crate::scenario::{self, Resolution, ScenarioKind};

fn assert_columns_match(snapshot: &Snapshot) {
    let c = &snapshot.columns;
    let n = snapshot.particles.len();
    for (i, p) in snapshot.particles.iter().enumerate() {
        let first = |column: &super::Column| column.load(i).to_array()[0];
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
            run_phase(phase, &mut out, 0, &snapshot, world, ctx, &mut |_| {}).unwrap();
            snapshot.particles = out;
            if phase == Phase::DensityPressure {
                snapshot.refresh_pressure(crate::solver::Solve::Density);
                assert_columns_match(&snapshot);
            }
        }
    }
}
