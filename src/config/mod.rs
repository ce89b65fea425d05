//! `--config FILE.toml`: a run described in a file. Every key is optional; the command line
//! overrides the file, and the file overrides the scenario's preset.
//!
//! Errors name the file, the line, the key and what is allowed: unknown keys and wrong types are
//! caught by the parser (`deny_unknown_fields`), ranges by [`parse`], which knows
//! each value's position through `toml::Spanned`.

use crate::backend::{BackendKind, SnapshotMode};
use crate::scenario::{Block, Geometry, Physics, ScenarioKind};
use glam::Vec2;
use serde::Deserialize;
use std::ops::RangeInclusive;
use std::path::{Path, PathBuf};
use toml::Spanned;

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Config {
    #[serde(default)]
    pub scenario: ScenarioSection,
    #[serde(default)]
    pub geometry: GeometrySection,
    #[serde(default)]
    pub physics: PhysicsSection,
    #[serde(default)]
    pub backend: BackendSection,
    #[serde(default)]
    pub output: OutputSection,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScenarioSection {
    pub name: Option<ScenarioKind>,
    pub particles: Option<Spanned<i64>>,
    pub spacing_m: Option<Spanned<f64>>,
    pub until_s: Option<Spanned<f64>>,
    pub steps: Option<Spanned<i64>>,
    pub dt_s: Option<Spanned<f64>>,
}

/// Overrides of the preset's tank and water blocks.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GeometrySection {
    pub tank_width_m: Option<Spanned<f64>>,
    pub tank_height_m: Option<Spanned<f64>>,
    /// Water blocks, each `{ min_m = [x, y], max_m = [x, y] }`.
    pub blocks: Option<Spanned<Vec<BlockSpec>>>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BlockSpec {
    pub min_m: [f64; 2],
    pub max_m: [f64; 2],
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PhysicsSection {
    pub rest_density_kg_m3: Option<Spanned<f64>>,
    pub gravity_m_s2: Option<Spanned<f64>>,
    pub sound_speed_factor: Option<Spanned<f64>>,
    pub viscosity_alpha: Option<Spanned<f64>>,
    pub support_factor: Option<Spanned<f64>>,
    pub cfl_factor: Option<Spanned<f64>>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BackendSection {
    pub kind: Option<BackendKind>,
    pub workers: Option<Spanned<i64>>,
    pub batches: Option<Spanned<i64>>,
    pub snapshot: Option<SnapshotMode>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OutputSection {
    pub out: Option<PathBuf>,
    pub save_state: Option<PathBuf>,
    pub trace: Option<PathBuf>,
    pub frames: Option<PathBuf>,
    pub every_s: Option<Spanned<f64>>,
    pub color: Option<crate::render::ColorBy>,
    pub gif: Option<PathBuf>,
    pub vtk: Option<PathBuf>,
    pub csv_particles: Option<PathBuf>,
    pub checkpoint_every_s: Option<Spanned<f64>>,
}

/// A config error: `file:line: key: what` in one line.
#[derive(Debug, thiserror::Error, PartialEq)]
#[error("{file}:{line}: {what}")]
pub struct ConfigError {
    pub file: String,
    pub line: usize,
    pub what: String,
}

/// The validated overrides a config file makes.
#[derive(Debug, Default)]
pub struct Settings {
    /// The file, and the line of its `particles` or `spacing_m`, to name in a resolution error
    /// found only when the scenario is built (one that would not fit in memory).
    pub resolution_at: Option<(String, usize)>,
    pub scenario: Option<ScenarioKind>,
    pub particles: Option<u64>,
    pub spacing_m: Option<f64>,
    pub until_s: Option<f64>,
    pub steps: Option<u64>,
    pub dt_s: Option<f64>,
    pub tank_m: (Option<f64>, Option<f64>),
    pub blocks: Option<Vec<Block>>,
    pub physics: PhysicsOverrides,
    pub backend: Option<BackendKind>,
    pub workers: Option<usize>,
    pub batches: Option<usize>,
    pub snapshot: Option<SnapshotMode>,
    pub output: OutputSection,
}

#[derive(Debug, Default, Clone, Copy)]
pub struct PhysicsOverrides {
    pub rest_density_kg_m3: Option<f32>,
    pub gravity_m_s2: Option<f32>,
    pub sound_speed_factor: Option<f32>,
    pub viscosity_alpha: Option<f32>,
    pub support_factor: Option<f32>,
    pub cfl_factor: Option<f32>,
}

impl PhysicsOverrides {
    pub fn apply(&self, p: Physics) -> Physics {
        Physics {
            rest_density_kg_m3: self.rest_density_kg_m3.unwrap_or(p.rest_density_kg_m3),
            gravity_m_s2: self.gravity_m_s2.unwrap_or(p.gravity_m_s2),
            sound_speed_factor: self.sound_speed_factor.unwrap_or(p.sound_speed_factor),
            viscosity_alpha: self.viscosity_alpha.unwrap_or(p.viscosity_alpha),
            support_factor: self.support_factor.unwrap_or(p.support_factor),
            cfl_factor: self.cfl_factor.unwrap_or(p.cfl_factor),
        }
    }
}

impl Settings {
    /// The preset's geometry with this file's overrides; checks that every block is in the tank.
    pub fn geometry(&self, preset: Geometry) -> Result<Geometry, String> {
        let tank_m = Vec2::new(
            self.tank_m.0.map_or(preset.tank_m.x, |w| w as f32),
            self.tank_m.1.map_or(preset.tank_m.y, |h| h as f32),
        );
        let blocks = self.blocks.clone().unwrap_or(preset.blocks.clone());
        for (i, b) in blocks.iter().enumerate() {
            let inside = b.min_m.cmpge(Vec2::ZERO).all() && b.max_m.cmple(tank_m).all();
            if !inside || !b.min_m.cmplt(b.max_m).all() {
                return Err(format!(
                    "block {} ({:?}..{:?} m) must be a non-empty box inside the tank 0..{:?} m",
                    i + 1,
                    b.min_m.to_array(),
                    b.max_m.to_array(),
                    tank_m.to_array()
                ));
            }
        }
        Ok(Geometry {
            tank_m,
            blocks,
            ..preset
        })
    }
}

/// Reads and validates `path`.
pub fn load(path: &Path) -> Result<Settings, ConfigError> {
    let file = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| ConfigError {
        file: file.clone(),
        line: 0,
        what: format!("cannot read: {e}"),
    })?;
    parse(&text, &file)
}

/// Parses and validates config `text` (named `file` in errors). Never panics.
pub fn parse(text: &str, file: &str) -> Result<Settings, ConfigError> {
    let line_of = |offset: usize| text[..offset.min(text.len())].matches('\n').count() + 1;
    let config: Config = toml::from_str(text).map_err(|e| ConfigError {
        file: file.to_string(),
        line: e.span().map_or(0, |s| line_of(s.start)),
        what: e.message().to_string(),
    })?;
    let err = |span: std::ops::Range<usize>, what: String| ConfigError {
        file: file.to_string(),
        line: line_of(span.start),
        what,
    };
    let float =
        |key: &str, v: &Option<Spanned<f64>>, range: RangeInclusive<f64>, open_low: bool| match v {
            None => Ok(None),
            Some(s) => {
                let x = *s.get_ref();
                let low_ok = if open_low {
                    x > *range.start()
                } else {
                    x >= *range.start()
                };
                if low_ok && x <= *range.end() && x.is_finite() {
                    Ok(Some(x))
                } else {
                    let low = if open_low { "(" } else { "[" };
                    Err(err(
                        s.span(),
                        format!(
                            "{key} = {x} is out of range; allowed: {low}{}, {}]",
                            range.start(),
                            range.end()
                        ),
                    ))
                }
            }
        };
    let int = |key: &str, v: &Option<Spanned<i64>>, range: RangeInclusive<i64>| match v {
        None => Ok(None),
        Some(s) if range.contains(s.get_ref()) => Ok(Some(*s.get_ref() as u64)),
        Some(s) => Err(err(
            s.span(),
            format!(
                "{key} = {} is out of range; allowed: {}..={}",
                s.get_ref(),
                range.start(),
                range.end()
            ),
        )),
    };
    let sc = &config.scenario;
    let ph = &config.physics;
    let f32_of = |x: Option<f64>| x.map(|v| v as f32);
    let physics = PhysicsOverrides {
        rest_density_kg_m3: f32_of(float(
            "physics.rest_density_kg_m3",
            &ph.rest_density_kg_m3,
            1.0..=1e5,
            false,
        )?),
        gravity_m_s2: f32_of(float(
            "physics.gravity_m_s2",
            &ph.gravity_m_s2,
            0.0..=1000.0,
            false,
        )?),
        sound_speed_factor: f32_of(float(
            "physics.sound_speed_factor",
            &ph.sound_speed_factor,
            1.0..=1000.0,
            false,
        )?),
        viscosity_alpha: f32_of(float(
            "physics.viscosity_alpha",
            &ph.viscosity_alpha,
            0.0..=10.0,
            false,
        )?),
        support_factor: f32_of(float(
            "physics.support_factor",
            &ph.support_factor,
            1.5..=6.0,
            false,
        )?),
        cfl_factor: f32_of(float(
            "physics.cfl_factor",
            &ph.cfl_factor,
            0.0..=1.0,
            true,
        )?),
    };
    let geo = &config.geometry;
    let blocks = geo.blocks.as_ref().map(|b| {
        b.get_ref()
            .iter()
            .map(|s| Block {
                min_m: Vec2::new(s.min_m[0] as f32, s.min_m[1] as f32),
                max_m: Vec2::new(s.max_m[0] as f32, s.max_m[1] as f32),
            })
            .collect::<Vec<_>>()
    });
    if let Some(b) = geo.blocks.as_ref().filter(|b| b.get_ref().is_empty()) {
        return Err(err(
            b.span(),
            "geometry.blocks needs at least one block".into(),
        ));
    }
    let resolution_span = sc
        .spacing_m
        .as_ref()
        .map(|s| s.span())
        .or(sc.particles.as_ref().map(|p| p.span()));
    let settings = Settings {
        resolution_at: resolution_span.map(|span| (file.to_string(), line_of(span.start))),
        scenario: sc.name,
        particles: int("scenario.particles", &sc.particles, 1..=i64::MAX)?,
        spacing_m: float("scenario.spacing_m", &sc.spacing_m, 0.0..=10.0, true)?,
        until_s: float("scenario.until_s", &sc.until_s, 0.0..=1e6, true)?,
        steps: int("scenario.steps", &sc.steps, 1..=i64::MAX)?,
        dt_s: float("scenario.dt_s", &sc.dt_s, 0.0..=1.0, true)?,
        tank_m: (
            float("geometry.tank_width_m", &geo.tank_width_m, 0.0..=1e3, true)?,
            float(
                "geometry.tank_height_m",
                &geo.tank_height_m,
                0.0..=1e3,
                true,
            )?,
        ),
        blocks,
        physics,
        backend: config.backend.kind,
        workers: int("backend.workers", &config.backend.workers, 1..=1024)?.map(|w| w as usize),
        batches: int(
            "backend.batches",
            &config.backend.batches,
            1..=crate::backend::MAX_BATCHES as i64,
        )?
        .map(|b| b as usize),
        snapshot: config.backend.snapshot,
        output: config.output,
    };
    let _ = float("output.every_s", &settings.output.every_s, 0.0..=1e6, true)?;
    let _ = float(
        "output.checkpoint_every_s",
        &settings.output.checkpoint_every_s,
        0.0..=1e6,
        true,
    )?;
    if let Some(b) = &geo.blocks {
        let preset = settings
            .scenario
            .unwrap_or(ScenarioKind::DamBreak)
            .geometry();
        settings
            .geometry(preset)
            .map_err(|what| err(b.span(), format!("geometry.blocks: {what}")))?;
    }
    Ok(settings)
}

/// A complete, commented config for `kind`, to start from (`sph2d config --scenario NAME`).
pub fn template(kind: ScenarioKind) -> String {
    let g = kind.geometry();
    let p = kind.physics();
    let blocks: Vec<String> = g
        .blocks
        .iter()
        .map(|b| {
            format!(
                "  {{ min_m = [{}, {}], max_m = [{}, {}] }},",
                b.min_m.x, b.min_m.y, b.max_m.x, b.max_m.y
            )
        })
        .collect();
    format!(
        r#"# sph2d run configuration ({name}). Every key is optional: a missing key keeps the
# preset's value, and options on the command line override this file.

[scenario]
name = "{name}"            # dam-break | hydrostatic | drop
particles = 10000          # approximate fluid particle count, >= 1
# spacing_m = 0.002        # or the particle spacing in metres, > 0 (instead of particles)
until_s = {until}              # simulated time in s, > 0
# steps = 1000             # or a number of steps (instead of until_s)
# dt_s = 1e-5              # a fixed time step in s, in (0, 1]; default: adaptive

[geometry]
tank_width_m = {tw}       # inner width, in (0, 1000]
tank_height_m = {th}      # inner height, in (0, 1000]
blocks = [                 # water at rest, each inside the tank
{blocks}
]

[physics]
rest_density_kg_m3 = {rho}   # rho0, in [1, 1e5]
gravity_m_s2 = {g}           # in [0, 1000]
sound_speed_factor = {c}      # c0 / expected flow speed, in [1, 1000]; >= 10 keeps density within 1%
viscosity_alpha = {a}        # nu = alpha h c0 / 8, in [0, 10]
support_factor = {h}         # kernel support / spacing, in [1.5, 6]
cfl_factor = {cfl}           # CFL number, in (0, 1]

[backend]
kind = "actix"             # seq | rayon | actix | channels
workers = 2                # in [1, 1024]
# batches = 2              # batches per phase, in [1, 65536]; default: one per worker
snapshot = "arc"           # arc | copy

[output]
# out = "out"                    # run.json and series.csv
# save_state = "final.state"     # the exact final state
# trace = "trace.json"           # a Chrome trace
# frames = "frames"              # PNG frames ...
# every_s = 0.01                 # ... every this much simulated time, > 0
# color = "speed"                # speed | pressure | density
# gif = "run.gif"                # an animated GIF of the frames
# vtk = "vtk"                    # ParaView files, with a .pvd collection
# csv_particles = "particles"    # per-particle CSV files
# checkpoint_every_s = 0.1       # checkpoints into OUT/checkpoints, > 0
"#,
        name = kind.name(),
        until = g.default_until_s,
        tw = g.tank_m.x,
        th = g.tank_m.y,
        blocks = blocks.join("\n"),
        rho = p.rest_density_kg_m3,
        g = p.gravity_m_s2,
        c = p.sound_speed_factor,
        a = p.viscosity_alpha,
        h = p.support_factor,
        cfl = p.cfl_factor,
    )
}

#[cfg(test)]
mod test;
