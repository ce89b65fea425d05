use super::partition::Partition;
use super::protocol::{Halo, Migrants, Report, Side, ToDomain};
use super::{Domain, DomainSeed, per_column};
use crate::program::{Cursor, Program};
use crate::scenario::{self, Resolution, ScenarioKind};
use actors::mesh::{Outbox, Peer};
use std::sync::Arc;

/// The right one of two domains of a small dam break, as started.
fn right_domain() -> Domain {
    let setup = scenario::build(
        ScenarioKind::DamBreak,
        Resolution::Particles(400),
        ScenarioKind::DamBreak.physics(),
    )
    .unwrap();
    let world = Arc::clone(&setup.world);
    let grid = &world.boundary.grid;
    let partition = Arc::new(Partition::balanced(&per_column(grid, &setup.particles), 2).unwrap());
    let local = setup
        .particles
        .iter()
        .filter(|p| {
            partition
                .recipients(grid.global_coords(p.position_m).0)
                .any(|d| d == 1)
        })
        .copied()
        .collect();
    Domain::from(DomainSeed::new(
        1,
        partition,
        world,
        Arc::new(Program::wcsph()),
        local,
    ))
}

/// What the domain reports to the coordinator after `message`.
fn reports(domain: &mut Domain, message: ToDomain) -> Vec<Report> {
    let mut out = Outbox::default();
    domain.handle(message, &mut out);
    out.to_caller
}

fn failure(reports: &[Report]) -> String {
    match reports {
        [Report::Failed { failure, .. }] => failure.to_string(),
        _ => panic!("expected one failure"),
    }
}

fn run(step: u64) -> ToDomain {
    ToDomain::Run {
        step,
        dt_s: 1e-5,
        at: Cursor::START,
        far: Vec::new(),
        trace: false,
    }
}

#[test]
fn halo_values_of_another_step_or_publish_are_refused_naming_the_neighbour() {
    for (step, publish) in [(7, 0), (0, 1)] {
        let mut domain = right_domain();
        // Its first pass runs at once (its halo is its own, from the start), then it waits.
        assert!(reports(&mut domain, run(0)).is_empty());
        let stale = ToDomain::Halo(
            Side::Left,
            Halo {
                step,
                publish,
                ids: Vec::new(),
                values: Vec::new(),
            },
        );
        let message = failure(&reports(&mut domain, stale));
        assert!(
            message.contains("worker 0")
                && message.contains(&format!("step {step} publish {publish}")),
            "{message}"
        );
    }
}

#[test]
fn migrants_of_another_step_are_refused() {
    let mut domain = right_domain();
    let _ = reports(
        &mut domain,
        ToDomain::Exchange(
            Side::Left,
            Migrants {
                after_step: Some(3),
                particles: Vec::new(),
            },
        ),
    );
    let message = failure(&reports(&mut domain, run(9)));
    assert!(
        message.contains("of step 3, not of the step before 9"),
        "{message}"
    );
}
