//! A config's text to [`Settings`]: its TOML parsed, each value's range checked where it stands,
//! so that an error names the file, the line and the key.

use super::file::{BlockSpec, Config, GeometrySection, OutputSection};
use super::limits::{self, Limit};
use super::{ConfigError, Located, OutputPaths, PhysicsOverrides, Settings, SolverOverrides};
use crate::scenario::Block;
use glam::Vec2;
use std::ops::{Range, RangeInclusive};
use std::path::PathBuf;
use toml::Spanned;

/// Parses and validates config `text` (named `file` in errors). Never panics.
pub fn parse(text: &str, file: &str) -> Result<Settings, ConfigError> {
    let source = Source { text, file };
    let config = source.document()?;
    let sc = &config.scenario;
    // Two keys that say the same thing in two ways: the later one is refused.
    source.exclusive(
        ("scenario.particles", ispan(&sc.particles)),
        ("scenario.spacing_m", span(&sc.spacing_m)),
    )?;
    source.exclusive(
        ("scenario.until_s", span(&sc.until_s)),
        ("scenario.steps", ispan(&sc.steps)),
    )?;
    let physics = source.physics(&config)?;
    let geo = &config.geometry;
    let blocks = source.blocks(geo)?;
    let o = &config.output;
    source.check_paths(o)?;
    let (single, float) = (|l, v| source.single(l, v), |l, v| source.float(l, v));
    let settings = Settings {
        file: file.to_string(),
        resolution_line: source.resolution_line(&config),
        geometry_line: source.geometry_line(geo),
        sensors_line: config
            .sensors
            .as_ref()
            .map(|s| source.line_of(s.span().start)),
        scenario: sc.name,
        particles: source.int("scenario.particles", &sc.particles, 1..=i64::MAX)?,
        spacing_m: single(limits::SPACING, &sc.spacing_m)?.map(f64::from),
        until_s: float(limits::UNTIL, &sc.until_s)?,
        steps: source.int("scenario.steps", &sc.steps, 1..=limits::MOST_STEPS as i64)?,
        dt_s: single(limits::DT, &sc.dt_s)?.map(f64::from),
        tank_m: (
            single(limits::TANK_WIDTH, &geo.tank_width_m)?.map(f64::from),
            single(limits::TANK_HEIGHT, &geo.tank_height_m)?.map(f64::from),
        ),
        blocks,
        sensors: sensors(&config),
        physics,
        backend: config.backend.kind,
        workers: source
            .int("backend.workers", &config.backend.workers, 1..=1024)?
            .map(|w| w as usize),
        batches: source
            .int(
                "backend.batches",
                &config.backend.batches,
                1..=crate::backend::MAX_BATCHES as i64,
            )?
            .map(|b| b as usize),
        snapshot: config.backend.snapshot,
        domains: source
            .int("backend.domains", &config.backend.domains, 1..=1_000_000)?
            .map(|d| d as usize),
        stall_after_s: float(limits::STALL_AFTER, &config.backend.stall_after_s)?,
        output: source.output_paths(o),
        every_s: float(limits::EVERY, &o.every_s)?,
        checkpoint_every_s: float(limits::CHECKPOINT_EVERY, &o.checkpoint_every_s)?,
        sample_hz: float(limits::SAMPLE_HZ, &o.sample_hz)?,
        color: o.color,
    };
    // The blocks and sensors must fit the tank, the preset's too when only the tank is resized.
    // A file that names no scenario is checked against the one the command line picks, when
    // the run is described (`Settings::geometry`, which names the line too).
    if let Some(kind) = settings.scenario
        && (settings.geometry_line.is_some() || settings.sensors_line.is_some())
    {
        settings.geometry(kind.geometry())?;
    }
    Ok(settings)
}

fn span(v: &Option<Spanned<f64>>) -> Option<Range<usize>> {
    v.as_ref().map(|s| s.span())
}

fn ispan(v: &Option<Spanned<i64>>) -> Option<Range<usize>> {
    v.as_ref().map(|s| s.span())
}

/// The sensors a file lists, as the scenario takes them.
fn sensors(config: &Config) -> Option<Vec<crate::sensor::SensorSpec>> {
    config.sensors.as_ref().map(|list| {
        list.get_ref()
            .iter()
            .map(|e| crate::sensor::SensorSpec {
                name: e.name.clone(),
                wall: e.wall,
                at_m: e.at_m as f32,
                face_m: e.face_m as f32,
                probe_points: e.probe_points,
            })
            .collect()
    })
}

/// A config's text and its name, which every error carries with the line of its span.
struct Source<'a> {
    text: &'a str,
    file: &'a str,
}

impl Source<'_> {
    fn line_of(&self, offset: usize) -> usize {
        self.text[..offset.min(self.text.len())]
            .matches('\n')
            .count()
            + 1
    }

    fn err(&self, span: Range<usize>, what: String) -> ConfigError {
        ConfigError {
            file: self.file.to_string(),
            line: self.line_of(span.start),
            what,
        }
    }

    fn toml_error(&self, e: &toml::de::Error, key: String) -> ConfigError {
        ConfigError {
            file: self.file.to_string(),
            line: e.span().map_or(0, |s| self.line_of(s.start)),
            what: if key.is_empty() || key == "." {
                e.message().to_string()
            } else {
                format!("{key}: {}", e.message())
            },
        }
    }

    /// The TOML, and the sections it must be: an error names the key it is about.
    fn document(&self) -> Result<Config, ConfigError> {
        let document = toml::Deserializer::parse(self.text).map_err(|e| {
            // The parser names no key for a duplicate; its span is the key's text.
            let key = match e.span() {
                Some(span) if e.message().starts_with("duplicate key") => {
                    self.text.get(span).unwrap_or_default().trim().to_string()
                }
                _ => String::new(),
            };
            self.toml_error(&e, key)
        })?;
        // The path to the value a type error is about: `physics.gravity_m_s2: invalid type: …`.
        serde_path_to_error::deserialize(document).map_err(|e| {
            // `Spanned` values add a private segment to the path: not part of the key.
            let key = e
                .path()
                .to_string()
                .replace(".$__serde_spanned_private_value", "");
            self.toml_error(e.inner(), key)
        })
    }

    fn float(&self, limit: Limit, v: &Option<Spanned<f64>>) -> Result<Option<f64>, ConfigError> {
        match v {
            None => Ok(None),
            Some(s) => limit
                .check(*s.get_ref())
                .map(Some)
                .map_err(|e| self.err(s.span(), e.to_string())),
        }
    }

    fn single(&self, limit: Limit, v: &Option<Spanned<f64>>) -> Result<Option<f32>, ConfigError> {
        match v {
            None => Ok(None),
            Some(s) => limit
                .check_f32(*s.get_ref())
                .map(Some)
                .map_err(|e| self.err(s.span(), e.to_string())),
        }
    }

    fn int(
        &self,
        key: &str,
        v: &Option<Spanned<i64>>,
        range: RangeInclusive<i64>,
    ) -> Result<Option<u64>, ConfigError> {
        match v {
            None => Ok(None),
            Some(s) if range.contains(s.get_ref()) => Ok(Some(*s.get_ref() as u64)),
            Some(s) => Err(self.err(
                s.span(),
                format!(
                    "{key} = {} is out of range; allowed: {}..={}",
                    s.get_ref(),
                    range.start(),
                    range.end()
                ),
            )),
        }
    }

    /// Refuses the later of two keys that say the same thing in two ways.
    fn exclusive(
        &self,
        a: (&str, Option<Range<usize>>),
        b: (&str, Option<Range<usize>>),
    ) -> Result<(), ConfigError> {
        match (a.1, b.1) {
            (Some(x), Some(y)) => {
                let later = if x.start > y.start { x } else { y };
                Err(self.err(
                    later,
                    format!("{} and {} cannot both be given: choose one", a.0, b.0),
                ))
            }
            _ => Ok(()),
        }
    }

    fn physics(&self, config: &Config) -> Result<PhysicsOverrides, ConfigError> {
        let single = |l, v| self.single(l, v);
        let (ph, solver) = (&config.physics, &config.solver);
        Ok(PhysicsOverrides {
            rest_density_kg_m3: single(limits::REST_DENSITY, &ph.rest_density_kg_m3)?,
            gravity_m_s2: single(limits::GRAVITY, &ph.gravity_m_s2)?,
            sound_speed_factor: single(limits::SOUND_SPEED_FACTOR, &ph.sound_speed_factor)?,
            viscosity_alpha: single(limits::VISCOSITY_ALPHA, &ph.viscosity_alpha)?,
            support_factor: single(limits::SUPPORT_FACTOR, &ph.support_factor)?,
            cfl_factor: single(limits::CFL_FACTOR, &ph.cfl_factor)?,
            walls: ph.walls,
            density_diffusion: ph.density_diffusion,
            diffusion_delta: single(limits::DIFFUSION_DELTA, &ph.diffusion_delta)?,
            kernel: ph.kernel,
            viscosity: ph.viscosity,
            wall_pressure: ph.wall_pressure,
            wall_contact: ph.wall_contact,
            solver: SolverOverrides {
                kind: solver.kind,
                density_tolerance: single(limits::DENSITY_TOLERANCE, &solver.density_tolerance)?,
                density_max_error: match &solver.density_max_error {
                    None => None,
                    Some(s) => Some(
                        s.get_ref()
                            .check_f32(limits::DENSITY_MAX_ERROR)
                            .map_err(|e| self.err(s.span(), e.to_string()))?,
                    ),
                },
                divergence_tolerance: single(
                    limits::DIVERGENCE_TOLERANCE,
                    &solver.divergence_tolerance,
                )?,
                cfl_factor: single(limits::SOLVER_CFL_FACTOR, &solver.cfl_factor)?,
                density_warm_start: single(limits::DENSITY_WARM_START, &solver.density_warm_start)?,
                step_control: solver.step_control,
            },
        })
    }

    fn corner(&self, i: usize, name: &str, c: &Spanned<Vec<f64>>) -> Result<Vec2, ConfigError> {
        match c.get_ref().as_slice() {
            &[x, y] => {
                let (x, y) = (x as f32, y as f32);
                if x.is_finite() && y.is_finite() {
                    Ok(Vec2::new(x, y))
                } else {
                    Err(self.err(
                        c.span(),
                        format!("geometry.blocks[{i}].{name} must be finite"),
                    ))
                }
            }
            other => Err(self.err(
                c.span(),
                format!(
                    "geometry.blocks[{i}].{name} is a corner [x, y] of two numbers in metres, got {}",
                    other.len()
                ),
            )),
        }
    }

    fn blocks(&self, geo: &GeometrySection) -> Result<Option<Vec<Block>>, ConfigError> {
        let block = |(i, s): (usize, &BlockSpec)| {
            Ok(Block {
                min_m: self.corner(i, "min_m", &s.min_m)?,
                max_m: self.corner(i, "max_m", &s.max_m)?,
            })
        };
        geo.blocks
            .as_ref()
            .map(|b| b.get_ref().iter().enumerate().map(block).collect())
            .transpose()
    }

    /// The key and line of the geometry's last key (the blocks' if given), which a geometry
    /// error names.
    fn geometry_line(&self, geo: &GeometrySection) -> Option<(&'static str, usize)> {
        [
            ("geometry.tank_width_m", span(&geo.tank_width_m)),
            ("geometry.tank_height_m", span(&geo.tank_height_m)),
            ("geometry.blocks", geo.blocks.as_ref().map(|b| b.span())),
        ]
        .into_iter()
        .filter_map(|(key, s)| Some((key, s?)))
        .max_by_key(|(key, s)| (*key == "geometry.blocks", s.start))
        .map(|(key, s)| (key, self.line_of(s.start)))
    }

    /// The key and line of the resolution, which a resolution error names.
    fn resolution_line(&self, config: &Config) -> Option<(&'static str, usize)> {
        let sc = &config.scenario;
        [
            ("scenario.spacing_m", span(&sc.spacing_m)),
            ("scenario.particles", ispan(&sc.particles)),
        ]
        .into_iter()
        .find_map(|(key, s)| Some((key, self.line_of(s?.start))))
    }

    /// Refuses an empty path, which names no file: here, not found out after the run.
    fn check_paths(&self, o: &OutputSection) -> Result<(), ConfigError> {
        for (key, v) in [
            ("output.out", &o.out),
            ("output.save_state", &o.save_state),
            ("output.trace", &o.trace),
            ("output.frames", &o.frames),
            ("output.gif", &o.gif),
            ("output.vtk", &o.vtk),
            ("output.csv_particles", &o.csv_particles),
        ] {
            if let Some(s) = v.as_ref().filter(|s| s.get_ref().as_os_str().is_empty()) {
                return Err(self.err(
                    s.span(),
                    format!("{key} is empty; give a path, or leave the key out"),
                ));
            }
        }
        Ok(())
    }

    fn output_paths(&self, o: &OutputSection) -> OutputPaths {
        let path = |key: &'static str, v: &Option<Spanned<PathBuf>>| {
            v.as_ref().map(|s| Located {
                value: s.get_ref().clone(),
                key,
                line: self.line_of(s.span().start),
            })
        };
        OutputPaths {
            out: path("output.out", &o.out),
            save_state: path("output.save_state", &o.save_state),
            trace: path("output.trace", &o.trace),
            frames: path("output.frames", &o.frames),
            gif: path("output.gif", &o.gif),
            vtk: path("output.vtk", &o.vtk),
            csv_particles: path("output.csv_particles", &o.csv_particles),
        }
    }
}
