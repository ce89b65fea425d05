use super::*;
use crate::particle::Particle;
use crate::scenario::{self, Resolution, ScenarioKind};
use crate::solver::StepScratch;

fn pass(phase: Phase, publishes: Fields, reduce: Reduce) -> Pass {
    Pass {
        phase,
        reads: Fields::AT_START,
        publishes,
        reduce,
    }
}

fn density() -> Pass {
    pass(Phase::DensityPressure, Fields::DENSITY, Reduce::Compression)
}

fn motion() -> Pass {
    pass(Phase::ForcesIntegration, Fields::MOTION, Reduce::Motion)
}

/// A reduction whose mean error is `mean`.
fn mean_error(mean: f64) -> Reduction {
    let mut r = Reduction {
        count: 1,
        ..Reduction::default()
    };
    r.error_sum.add(mean);
    r
}

#[test]
fn the_wcsph_step_is_one_segment_of_its_two_passes() {
    let p = Program::wcsph();
    let passes = p.segment(Cursor::START);
    assert_eq!(
        passes.iter().map(|p| p.phase).collect::<Vec<_>>(),
        [Phase::DensityPressure, Phase::ForcesIntegration]
    );
    assert_eq!(passes[0].publishes, Fields::DENSITY.union(Fields::PRESSURE));
    assert_eq!(
        p.next(Cursor::START, &Reduction::default()),
        Next::EndOfStep
    );
    assert_eq!(p.final_reduce(), Reduce::Motion);
}

#[test]
fn a_loop_runs_at_least_its_minimum_at_most_its_maximum_and_stops_once_converged() {
    let program = Program::new(vec![
        Stage::Pass(density()),
        Stage::Loop {
            body: vec![density(), density()],
            min: 2,
            max: 4,
            until: Until::mean_error_at_most(0.1),
        },
        Stage::Pass(motion()),
    ])
    .unwrap();
    // The first segment runs up to the end of the loop's first iteration.
    assert_eq!(program.segment(Cursor::START).len(), 3);
    // Iterations run, starting from the step's start, for each sequence of errors.
    let iterations = |errors: &[f64]| {
        let mut at = Cursor::START;
        let mut ran = 0;
        for &e in errors {
            ran += 1;
            match program.next(at, &mean_error(e)) {
                Next::Segment(next) if next.stage == 1 => {
                    assert_eq!(next.iteration, ran);
                    assert_eq!(program.segment(next).len(), 2, "the body again");
                    at = next;
                }
                Next::Segment(next) => {
                    assert_eq!(
                        next,
                        Cursor {
                            stage: 2,
                            iteration: 0
                        }
                    );
                    assert_eq!(program.segment(next), [motion()]);
                    assert_eq!(program.next(next, &mean_error(e)), Next::EndOfStep);
                    return ran;
                }
                Next::EndOfStep => panic!("the motion pass comes after the loop"),
            }
        }
        panic!("still looping after {errors:?}")
    };
    assert_eq!(iterations(&[0.0, 0.0]), 2, "converged at once: the minimum");
    assert_eq!(iterations(&[1.0, 1.0, 0.05]), 3, "converged in the third");
    assert_eq!(iterations(&[1.0, 1.0, 1.0, 1.0]), 4, "never: the maximum");
}

#[test]
fn a_bound_on_the_largest_error_holds_only_with_the_mean_s() {
    let until = Until::ErrorAtMost {
        mean: 0.1,
        largest: Some(0.5),
    };
    let with_largest = |mean, largest| Reduction {
        error_max: largest,
        ..mean_error(mean)
    };
    assert!(until.holds(&with_largest(0.05, 0.4)));
    assert!(
        !until.holds(&with_largest(0.05, 0.6)),
        "a large error the mean hides"
    );
    assert!(!until.holds(&with_largest(0.2, 0.4)));
    assert!(Until::mean_error_at_most(0.1).holds(&with_largest(0.05, 0.6)));
    // Merged in any order to the same largest error.
    let (a, b) = (with_largest(0.0, 0.3), with_largest(0.0, 0.6));
    let (mut a_then_b, mut b_then_a) = (a.clone(), b.clone());
    a_then_b.merge(&b);
    b_then_a.merge(&a);
    assert_eq!(a_then_b.error_max, 0.6);
    assert_eq!(b_then_a.error_max, 0.6);
}

#[test]
fn programs_that_engines_cannot_run_are_refused() {
    assert_eq!(Program::new(vec![]), Err(InvalidProgram::Empty));
    assert_eq!(
        Program::new(vec![Stage::Pass(density())]),
        Err(InvalidProgram::NoMotion)
    );
    assert_eq!(
        Program::new(vec![Stage::Pass(motion()), Stage::Pass(motion())]),
        Err(InvalidProgram::MotionNotLast(0))
    );
    for (min, max) in [(0, 3), (3, 2)] {
        let looped = Program::new(vec![
            Stage::Loop {
                body: vec![density()],
                min,
                max,
                until: Until::Never,
            },
            Stage::Pass(motion()),
        ]);
        assert_eq!(looped, Err(InvalidProgram::Loop(0)), "{min}..{max}");
    }
    let moving_loop = Program::new(vec![
        Stage::Loop {
            body: vec![motion()],
            min: 1,
            max: 1,
            until: Until::Never,
        },
        Stage::Pass(motion()),
    ]);
    assert_eq!(moving_loop, Err(InvalidProgram::MotionNotLast(0)));
}

#[test]
fn a_pass_that_reads_what_no_earlier_pass_published_is_refused() {
    let reading = |phase, reads, publishes| Pass {
        phase,
        reads,
        publishes,
        reduce: Reduce::Nothing,
    };
    let forces = |reads| Pass { reads, ..motion() };
    // The forces read the wall pass's values: without the pass there are none.
    let wall_values = Fields::MOTION.union(Fields::PRESSURE).union(Fields::WALL);
    let density = reading(
        Phase::DensityPressure,
        Fields::MOTION,
        Fields::DENSITY.union(Fields::PRESSURE),
    );
    assert_eq!(
        Program::new(vec![Stage::Pass(density), Stage::Pass(forces(wall_values))]),
        Err(InvalidProgram::Unpublished {
            stage: 1,
            phase: Phase::ForcesIntegration,
            missing: Fields::WALL,
        })
    );
    // Nor are the pressures there at a step's start.
    assert_eq!(
        Program::new(vec![Stage::Pass(forces(Fields::PRESSURE))]),
        Err(InvalidProgram::Unpublished {
            stage: 0,
            phase: Phase::ForcesIntegration,
            missing: Fields::PRESSURE,
        })
    );
    // The divergence solve's pressure takes the column the density's pressure had.
    let divergence = reading(
        Phase::PressureUpdate(Solve::Divergence),
        Fields::AT_START,
        Fields::DIVERGENCE_PRESSURE,
    );
    assert_eq!(
        Program::new(vec![
            Stage::Pass(density),
            Stage::Pass(divergence),
            Stage::Pass(forces(Fields::PRESSURE)),
        ]),
        Err(InvalidProgram::Unpublished {
            stage: 2,
            phase: Phase::ForcesIntegration,
            missing: Fields::PRESSURE,
        })
    );
    // Every program the solvers run passes the check (they are built with it).
    for (gradient, walls) in [(false, false), (true, false), (false, true), (true, true)] {
        let program = Program::wcsph_with(gradient, walls);
        let phases: Vec<Phase> = program
            .segment(Cursor::START)
            .iter()
            .map(|p| p.phase)
            .collect();
        assert_eq!(phases.contains(&Phase::WallPressure), walls, "{phases:?}");
    }
    let _ = Program::dfsph(&Solver::default());
}

#[test]
fn reductions_merge_to_the_same_bits_however_the_particles_are_split() {
    let setup = scenario::build(
        ScenarioKind::DamBreak,
        Resolution::Particles(500),
        ScenarioKind::DamBreak.physics(),
    )
    .unwrap();
    let mut particles = setup.particles.clone();
    for (i, p) in particles.iter_mut().enumerate() {
        let s = (i as f32 * 0.37).sin();
        p.velocity_m_s = glam::Vec2::new(s, 1.0 - s);
        p.acceleration_m_s2 = glam::Vec2::new(9.0 * s, -3.0);
        p.density_kg_m3 = setup.world.rest_density_kg_m3() * (1.0 + 0.01 * s);
    }
    let reduce = |parts: &[&[Particle]]| {
        let mut total = Reduction::default();
        for part in parts {
            let mut r = Reduction::default();
            Reduce::Motion.add(part, part, &Default::default(), &setup.world, &mut r);
            Reduce::Compression.add(part, part, &Default::default(), &setup.world, &mut r);
            total.merge(&r);
        }
        total
    };
    let whole = reduce(&[&particles]);
    let (a, b) = particles.split_at(173);
    let (b, c) = b.split_at(41);
    assert_eq!(reduce(&[c, a, b]), whole);
    assert_eq!(reduce(&[b, c, a]), whole);
    assert_eq!(whole.count, particles.len() as u64);
    assert!(whole.mean_error() > 0.0 && whole.mean_error() < 0.01);
    assert!(whole.speed2_max > 0.0 && whole.acceleration2_max > 81.0);
}

#[test]
fn published_fields_travel_as_values_and_back() {
    let fields = Fields::DENSITY.union(Fields::PRESSURE);
    assert_eq!(fields.scalars(), 2);
    assert_eq!(Fields::MOTION.scalars(), 0);
    let p = Particle {
        density_kg_m3: 1001.5,
        pressure_pa: 37.25,
        ..Particle::default()
    };
    let gradient = StepScratch::density_gradient(glam::Vec2::new(-3.5, 9.75));
    let mut values = Vec::new();
    fields.values(&p, &gradient, &mut values);
    Fields::PRESSURE.values(&p, &gradient, &mut values);
    Fields::DENSITY_GRADIENT.values(&p, &gradient, &mut values);
    assert_eq!(values, [1001.5, 37.25, 37.25, -3.5, 9.75]);
    let (mut q, mut q_scratch) = (Particle::default(), StepScratch::default());
    fields.set(&mut q, &mut q_scratch, &values[..2]);
    assert_eq!((q.density_kg_m3, q.pressure_pa), (1001.5, 37.25));
    assert_eq!(q_scratch, StepScratch::default());
    let (mut r, mut r_scratch) = (Particle::default(), StepScratch::default());
    Fields::PRESSURE.set(&mut r, &mut r_scratch, &[5.0]);
    assert_eq!((r.density_kg_m3, r.pressure_pa), (0.0, 5.0));
    Fields::DENSITY_GRADIENT.set(&mut r, &mut r_scratch, &values[3..]);
    assert_eq!(
        r_scratch, gradient,
        "the gradient travels in the step scratch"
    );
}
