//! A step as a program of phases, written once and run by every engine (see `README.md` here).
//!
//! A [`Program`] is a list of [`Stage`]s: a [`Pass`] runs one phase of [`crate::solver`] on
//! every particle, reading its neighbours' values from the previous pass and writing each
//! particle's own; it names the fields it [publishes](Fields) (what the next pass reads from
//! neighbours) and what it [reduces](Reduce) (an exact, order-free partial per worker, combined
//! into one [`Reduction`]). A [`Stage::Loop`] repeats its passes between a minimum and a maximum
//! number of iterations until its [`Until`] holds on the iteration's reduction.
//!
//! Engines do not interpret the program: they run [segments](Program::segment), the passes from
//! a [`Cursor`] up to the next point where a global decision is taken (the end of a loop's
//! iteration, or of the step), and return the combined reduction; [`Program::next`] takes the
//! decision. So every engine runs the same passes in the same order and decides on the same bits.

mod fields;
mod reduction;
#[cfg(test)]
mod test;

pub use fields::Fields;
pub use reduction::{Reduce, Reduction};

use crate::solver::wall_pass::WallPressure;
use crate::solver::{Phase, Solve, Solver, SolverKind, World};
use serde::{Deserialize, Serialize};

/// One neighbour pass: what it reads of its neighbours, what it publishes to them, what it
/// tallies.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct Pass {
    pub phase: Phase,
    pub reads: Fields,
    pub publishes: Fields,
    pub reduce: Reduce,
}

impl Pass {
    /// Whether it runs over the wall particles rather than the fluid.
    pub fn over_walls(&self) -> bool {
        self.phase == Phase::WallPressure
    }
}

/// When a loop has converged, decided on its iteration's [`Reduction`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum Until {
    /// Never: the loop runs its maximum.
    Never,
    /// The reduction's mean error is at most `mean`, and its largest at most `largest` where
    /// one is given.
    ErrorAtMost { mean: f64, largest: Option<f32> },
}

impl Until {
    /// The mean error alone at most `mean`.
    pub fn mean_error_at_most(mean: f64) -> Self {
        Until::ErrorAtMost {
            mean,
            largest: None,
        }
    }

    pub fn holds(self, r: &Reduction) -> bool {
        match self {
            Until::Never => false,
            Until::ErrorAtMost { mean, largest } => {
                r.mean_error() <= mean && largest.is_none_or(|largest| r.error_max <= largest)
            }
        }
    }
}

#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Stage {
    Pass(Pass),
    /// `body` once per iteration, at least `min` and at most `max` times, until `until` holds.
    Loop {
        body: Vec<Pass>,
        min: u32,
        max: u32,
        until: Until,
    },
}

/// Where in a step a segment starts: a stage and, inside a loop, its iteration.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Cursor {
    pub stage: u32,
    pub iteration: u32,
}

impl Cursor {
    /// The start of a step: engines sort (or migrate) before its first pass.
    pub const START: Cursor = Cursor {
        stage: 0,
        iteration: 0,
    };

    pub fn is_start(self) -> bool {
        self == Self::START
    }
}

/// What follows a segment.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Next {
    Segment(Cursor),
    EndOfStep,
}

/// Why a list of stages is not a program.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum InvalidProgram {
    #[error("a program needs at least one pass")]
    Empty,
    #[error("only the last pass of a step may move the particles (stage {0})")]
    MotionNotLast(usize),
    #[error("the last pass of a step must move the particles")]
    NoMotion,
    #[error("loop at stage {0}: needs a body and 1 <= min <= max")]
    Loop(usize),
    #[error(
        "stage {stage}: {phase} reads of its neighbours what no earlier pass published ({missing:?})"
    )]
    Unpublished {
        stage: usize,
        phase: Phase,
        missing: Fields,
    },
}

/// The stages of a step, checked (see the module's docs).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Program {
    stages: Vec<Stage>,
}

impl Program {
    /// Checks that `stages` end with the one pass that moves the particles, that every loop
    /// can run, and that every pass reads of its neighbours only what they hold
    /// ([`Program::check_reads`]).
    pub fn new(stages: Vec<Stage>) -> Result<Self, InvalidProgram> {
        let last = stages.len().checked_sub(1).ok_or(InvalidProgram::Empty)?;
        for (i, stage) in stages.iter().enumerate() {
            let passes: &[Pass] = match stage {
                Stage::Pass(p) => std::slice::from_ref(p),
                Stage::Loop { body, min, max, .. } => {
                    if body.is_empty() || *min == 0 || min > max {
                        return Err(InvalidProgram::Loop(i));
                    }
                    body
                }
            };
            for p in passes {
                let final_pass = i == last && matches!(stage, Stage::Pass(_));
                if p.publishes.contains(Fields::MOTION) != final_pass {
                    return Err(if final_pass {
                        InvalidProgram::NoMotion
                    } else {
                        InvalidProgram::MotionNotLast(i)
                    });
                }
            }
        }
        Self::check_reads(&stages)?;
        Ok(Self { stages })
    }

    /// Each pass reads only fields that the step's start holds or an earlier pass published
    /// and no later publish replaced: WCSPH's and DFSPH's pressures share one column, so a
    /// publish of either takes the other's place. A loop's body runs its first iteration on
    /// what came before it, so it is checked once, in order.
    fn check_reads(stages: &[Stage]) -> Result<(), InvalidProgram> {
        let mut held = Fields::AT_START;
        for (stage, passes) in stages.iter().enumerate().map(|(i, s)| {
            (
                i,
                match s {
                    Stage::Pass(p) => std::slice::from_ref(p),
                    Stage::Loop { body, .. } => body.as_slice(),
                },
            )
        }) {
            for pass in passes {
                let missing = pass.reads.without(held);
                if missing != Fields::NONE {
                    return Err(InvalidProgram::Unpublished {
                        stage,
                        phase: pass.phase,
                        missing,
                    });
                }
                held = held.after(pass.publishes);
            }
        }
        Ok(())
    }

    /// Weakly compressible SPH: density and pressure, then forces and integration.
    pub fn wcsph() -> Self {
        Self::wcsph_with(false, false)
    }

    /// Weakly compressible SPH with Antuono's diffusion: the renormalised density gradient the
    /// diffusion reads of the neighbours, then [`Program::wcsph`]'s passes.
    pub fn wcsph_with_density_gradient() -> Self {
        Self::wcsph_with(true, false)
    }

    /// Weakly compressible SPH: with `density_gradient`, Antuono's gradient pass first; with
    /// `wall_pass`, Adami's pass over the walls between the density and the forces.
    pub fn wcsph_with(density_gradient: bool, wall_pass: bool) -> Self {
        let pass = |phase, reads, publishes, reduce| {
            Stage::Pass(Pass {
                phase,
                reads,
                publishes,
                reduce,
            })
        };
        let mut stages = Vec::new();
        let mut density_reads = Fields::MOTION;
        if density_gradient {
            stages.push(pass(
                Phase::DensityGradient,
                Fields::MOTION,
                Fields::DENSITY_GRADIENT,
                Reduce::Nothing,
            ));
            density_reads = density_reads.union(Fields::DENSITY_GRADIENT);
        }
        stages.push(pass(
            Phase::DensityPressure,
            density_reads,
            Fields::DENSITY.union(Fields::PRESSURE),
            Reduce::Nothing,
        ));
        let mut forces_reads = Fields::MOTION.union(Fields::PRESSURE);
        if wall_pass {
            stages.push(pass(
                Phase::WallPressure,
                Fields::MOTION.union(Fields::PRESSURE),
                Fields::WALL,
                Reduce::Nothing,
            ));
            forces_reads = forces_reads.union(Fields::WALL);
        }
        stages.push(pass(
            Phase::ForcesIntegration,
            forces_reads,
            Fields::MOTION,
            Reduce::Motion,
        ));
        Self::new(stages).expect("a valid program")
    }

    /// The step of `world`'s solver, density model and walls.
    pub fn for_world(world: &World) -> Self {
        match world.solver.kind {
            SolverKind::Wcsph => Self::wcsph_with(
                world.density_model.needs_density_gradient(),
                world.wall_pressure == WallPressure::Adami,
            ),
            SolverKind::Dfsph => Self::dfsph(&world.solver),
        }
    }

    /// Divergence-free SPH ([`crate::solver::dfsph`]): density and the divergence solve's warm
    /// start; the divergence solve; its correction, viscosity and gravity, the density solve's
    /// warm start; the density solve; its pressure and the positions. Each solve's iteration is
    /// two passes and one reduction of its residual.
    pub fn dfsph(solver: &Solver) -> Self {
        let pass = |phase, reads, publishes, reduce| Pass {
            phase,
            reads,
            publishes,
            reduce,
        };
        let solve = |solve: Solve, published, (min, max), until| Stage::Loop {
            body: vec![
                pass(
                    Phase::PressureAcceleration(solve),
                    published,
                    Fields::ACCELERATION,
                    Reduce::Nothing,
                ),
                pass(
                    Phase::PressureUpdate(solve),
                    Fields::ACCELERATION,
                    published,
                    Reduce::Residual,
                ),
            ],
            min,
            max,
            until,
        };
        Self::new(vec![
            Stage::Pass(pass(
                Phase::DensityDivergence,
                Fields::MOTION,
                Fields::DENSITY.union(Fields::DIVERGENCE_PRESSURE),
                Reduce::Nothing,
            )),
            solve(
                Solve::Divergence,
                Fields::DIVERGENCE_PRESSURE,
                Solver::DIVERGENCE_ITERATIONS,
                Until::mean_error_at_most(solver.divergence_tolerance as f64),
            ),
            Stage::Pass(pass(
                Phase::DivergenceCorrection,
                Fields::DIVERGENCE_PRESSURE,
                Fields::VELOCITY,
                Reduce::Nothing,
            )),
            Stage::Pass(pass(
                Phase::NonPressure,
                Fields::VELOCITY.union(Fields::DENSITY),
                Fields::VELOCITY,
                Reduce::Nothing,
            )),
            Stage::Pass(pass(
                Phase::DensityWarmStart,
                Fields::VELOCITY,
                Fields::PRESSURE,
                Reduce::Nothing,
            )),
            solve(
                Solve::Density,
                Fields::PRESSURE,
                Solver::DENSITY_ITERATIONS,
                Until::ErrorAtMost {
                    mean: solver.density_tolerance as f64,
                    largest: solver.density_max_error,
                },
            ),
            Stage::Pass(pass(
                Phase::PressureIntegration,
                Fields::PRESSURE,
                Fields::MOTION,
                Reduce::Motion,
            )),
        ])
        .expect("a valid program")
    }

    /// Whether a pass writes step scratch, so that the engines keep a slot per particle for it.
    pub fn keeps_step_scratch(&self) -> bool {
        self.stages.iter().any(|stage| {
            let passes: &[Pass] = match stage {
                Stage::Pass(p) => std::slice::from_ref(p),
                Stage::Loop { body, .. } => body,
            };
            passes.iter().any(|p| p.phase.writes_step_scratch())
        })
    }

    /// The program's loops, in order: each one's stage index and maximum iterations.
    pub fn loops(&self) -> impl Iterator<Item = (usize, u32)> + '_ {
        self.stages.iter().enumerate().filter_map(|(i, s)| match s {
            Stage::Loop { max, .. } => Some((i, *max)),
            Stage::Pass(_) => None,
        })
    }

    /// Which of [`Self::loops`] (its place in their order) iterates the pressure solve
    /// `solve`, if any.
    pub fn loop_solving(&self, solve: crate::solver::dfsph::Solve) -> Option<usize> {
        self.stages
            .iter()
            .filter_map(|s| match s {
                Stage::Loop { body, .. } => Some(body),
                Stage::Pass(_) => None,
            })
            .position(|body| {
                body.iter()
                    .any(|p| p.phase == Phase::PressureAcceleration(solve))
            })
    }

    /// The loop whose iteration the segment from `at` ends with, if any: its stage index.
    pub fn loop_ending(&self, at: Cursor) -> Option<usize> {
        self.stages[at.stage as usize..]
            .iter()
            .position(|s| matches!(s, Stage::Loop { .. }))
            .map(|i| i + at.stage as usize)
    }

    pub fn stages(&self) -> &[Stage] {
        &self.stages
    }

    /// The passes from `at` up to the next decision: to the end of the first loop iteration on
    /// the way, or of the step.
    pub fn segment(&self, at: Cursor) -> Vec<Pass> {
        let mut passes = Vec::new();
        for stage in &self.stages[at.stage as usize..] {
            match stage {
                Stage::Pass(p) => passes.push(*p),
                Stage::Loop { body, .. } => {
                    passes.extend_from_slice(body);
                    break;
                }
            }
        }
        passes
    }

    /// The decision after the segment from `at`, on its combined reduction.
    pub fn next(&self, at: Cursor, reduction: &Reduction) -> Next {
        let Some(stage) = self.loop_ending(at) else {
            return Next::EndOfStep;
        };
        let Stage::Loop {
            min, max, until, ..
        } = &self.stages[stage]
        else {
            unreachable!("found as a loop")
        };
        // The iteration that just ran: `at`'s own when the segment began in this loop.
        let iteration = if at.stage as usize == stage {
            at.iteration
        } else {
            0
        };
        let done = iteration + 1;
        let again = done < *min || (done < *max && !until.holds(reduction));
        Next::Segment(Cursor {
            stage: if again { stage } else { stage + 1 } as u32,
            iteration: if again { done } else { 0 },
        })
    }

    /// The reduction the step's last pass makes: what the next step is decided on (its dt).
    pub fn final_reduce(&self) -> Reduce {
        match self.stages.last() {
            Some(Stage::Pass(p)) => p.reduce,
            _ => Reduce::Nothing,
        }
    }
}
