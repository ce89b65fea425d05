//! `sph2d render` (a saved state or a checkpoint as PNG) and `sph2d scenarios`.

use super::CliError;
use super::RenderArgs;
use super::run::{DEFAULT_PARTICLES, option_f32};
use crate::config::limits;
use crate::io::ownership;
use crate::io::paths::Claim;
use crate::runner::RunError;
use crate::scenario::{Resolution, ScenarioKind};

pub fn render(args: &RenderArgs) -> Result<(), CliError> {
    ownership::check_files(&[
        Claim::input("the state", &args.state),
        Claim::file("-o", &args.output),
    ])?;
    let checkpoint = crate::io::checkpoint::read::<crate::runner::CheckpointHeader>(&args.state);
    let (setup, particles, time_s) = match checkpoint {
        Ok(c) => (c.header.spec.build()?, c.particles, c.clock.time_s),
        Err(crate::io::checkpoint::CheckpointError::NotACheckpoint(_)) => {
            let state = crate::io::state::read(&args.state)?;
            let kind = args.scenario.unwrap_or(ScenarioKind::DamBreak);
            let resolution = match (args.particles, args.spacing) {
                (_, Some(s)) => Resolution::Spacing(option_f32("--spacing", s, limits::SPACING)?),
                (n, None) => Resolution::Particles(n.unwrap_or(DEFAULT_PARTICLES)),
            };
            let setup =
                crate::scenario::build(kind, resolution, kind.physics()).map_err(RunError::from)?;
            if setup.particles.len() != state.particles.len() {
                return Err(CliError::Invalid(format!(
                    "{} holds {} particles, but {} at this resolution has {}: pass the run's --scenario and --particles or --spacing",
                    args.state.display(),
                    state.particles.len(),
                    kind.name(),
                    setup.particles.len()
                )));
            }
            (setup, state.particles, state.time_s)
        }
        Err(e) => return Err(e.into()),
    };
    let picture = crate::render::draw(&particles, &setup.world, time_s, args.color);
    crate::render::write_png(&picture, &args.output).map_err(|source| {
        RunError::Write {
            path: args.output.clone(),
            source,
        }
        .into()
    })
}

pub fn scenarios() {
    for kind in ScenarioKind::ALL {
        let g = kind.geometry();
        let what = match kind {
            ScenarioKind::DamBreak => {
                "a water column L = 0.146 m wide and 2L high collapses in a closed tank 4L × 3L (Martin & Moyce 1952; Koshizuka & Oka 1996)"
            }
            ScenarioKind::Hydrostatic => {
                "water 0.1 m deep at rest in a tank 0.2 m wide: the pressure must be ρ0 g (H − y)"
            }
            ScenarioKind::Drop => "a 0.1 m block of water falls from 0.2 m into a pool 0.1 m deep",
            ScenarioKind::Lobovsky => {
                "a column H = 0.3 m deep and 2H long hits the far wall of a tank 1.61 m × 0.6 m, sensors S1-S4 on it (Lobovský et al. 2014; --water-height scales it)"
            }
        };
        sayln!(
            "{:<12} {what}\n{:<12} tank {} m × {} m, {} block(s), runs to t = {} s by default",
            kind.name(),
            "",
            g.tank_m.x,
            g.tank_m.y,
            g.blocks.len(),
            g.default_until_s
        );
    }
}
