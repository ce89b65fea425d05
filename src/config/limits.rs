//! The allowed range of every number that describes a run, in one place: a config file, the
//! command line and a checkpoint's header are all checked against these.
//!
//! A value is checked *after* conversion to the type the solver uses (most are `f32`), so a
//! positive `1e-300` that rounds to 0 is refused rather than accepted as a time step that never
//! advances the clock.

/// The range of one setting, named by its config key.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Limit {
    pub key: &'static str,
    pub min: f64,
    pub max: f64,
    /// Whether `min` itself is excluded.
    pub open_min: bool,
}

/// A value out of its range: `key = value is out of range; allowed: (min, max]`.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{key} = {value:?} is out of range; allowed: {allowed}{converted}")]
pub struct OutOfRange {
    pub key: &'static str,
    pub value: f64,
    pub allowed: String,
    /// Said when the value was in range before its conversion to f32.
    pub converted: String,
}

impl Limit {
    const fn new(key: &'static str, min: f64, max: f64, open_min: bool) -> Self {
        Self {
            key,
            min,
            max,
            open_min,
        }
    }

    fn contains(&self, x: f64) -> bool {
        let low = if self.open_min {
            x > self.min
        } else {
            x >= self.min
        };
        low && x <= self.max && x.is_finite()
    }

    fn refuse(&self, value: f64, converted: String) -> OutOfRange {
        OutOfRange {
            key: self.key,
            value,
            allowed: format!(
                "{}{}, {}]",
                if self.open_min { "(" } else { "[" },
                self.min,
                self.max
            ),
            converted,
        }
    }

    /// `x` as an `f64` setting.
    pub fn check(&self, x: f64) -> Result<f64, OutOfRange> {
        if self.contains(x) {
            Ok(x)
        } else {
            Err(self.refuse(x, String::new()))
        }
    }

    /// The same range for a command-line option.
    pub fn for_option(self, option: &'static str) -> Self {
        Self {
            key: option,
            ..self
        }
    }

    /// Whether the `f32` `x` is in the range of the bounds as `f32`s: a bound written as the
    /// limit says (0.01) converts to the very `f32` the bound does.
    fn contains_f32(&self, x: f32) -> bool {
        let (min, max) = (self.min as f32, self.max as f32);
        let low = if self.open_min { x > min } else { x >= min };
        low && x <= max && x.is_finite()
    }

    /// `x` as the `f32` the solver holds: the range applies to the converted value.
    pub fn check_f32(&self, x: f64) -> Result<f32, OutOfRange> {
        let converted = x as f32;
        if self.contains_f32(converted) {
            Ok(converted)
        } else if self.contains(x) {
            Err(self.refuse(
                x,
                format!(" (the solver's 32-bit float makes it {converted:?})"),
            ))
        } else {
            Err(self.refuse(x, String::new()))
        }
    }
}

pub const REST_DENSITY: Limit = Limit::new("physics.rest_density_kg_m3", 1.0, 1e5, false);
/// At least 0.01 m/s² (a thousandth of the Earth's; a small moon's): the sound speed scales
/// with √g (the flow it must outrun is gravity-driven), and with a vanishing g the time step
/// grows without bound, one step passing any target (10⁻³⁰ gave one step to 10¹¹ s).
pub const GRAVITY: Limit = Limit::new("physics.gravity_m_s2", 0.01, 1000.0, false);
pub const SOUND_SPEED_FACTOR: Limit = Limit::new("physics.sound_speed_factor", 1.0, 1000.0, false);
pub const VISCOSITY_ALPHA: Limit = Limit::new("physics.viscosity_alpha", 0.0, 10.0, false);
pub const SUPPORT_FACTOR: Limit = Limit::new("physics.support_factor", 1.5, 6.0, false);
pub const CFL_FACTOR: Limit = Limit::new("physics.cfl_factor", 0.0, 1.0, true);
pub const DENSITY_TOLERANCE: Limit = Limit::new("solver.density_tolerance", 0.0, 0.1, true);
pub const DENSITY_MAX_ERROR: Limit = Limit::new("solver.density_max_error", 0.0, 1.0, true);
pub const DIVERGENCE_TOLERANCE: Limit = Limit::new("solver.divergence_tolerance", 0.0, 1.0, true);
pub const SOLVER_CFL_FACTOR: Limit = Limit::new("solver.cfl_factor", 0.0, 1.0, true);
pub const DENSITY_WARM_START: Limit = Limit::new("solver.density_warm_start", 0.0, 1.0, false);
pub const SPACING: Limit = Limit::new("scenario.spacing_m", 0.0, 10.0, true);
pub const UNTIL: Limit = Limit::new("scenario.until_s", 0.0, 1e6, true);
pub const DT: Limit = Limit::new("scenario.dt_s", 0.0, 1.0, true);
pub const TANK_WIDTH: Limit = Limit::new("geometry.tank_width_m", 0.0, 1e3, true);
/// At most 0.3: the diffusion is explicit, stable while `δ h c0 dt/h²` stays small; the dam
/// break at 3,000 particles runs to 0.5 s at 0.3 with each diffusion, and blows up at 0.5 with
/// Antuono's, at 0.7 and 1 with Molteni's (`docs/bench/diffusion-delta.txt`). The literature's
/// δ is 0.1.
pub const DIFFUSION_DELTA: Limit = Limit::new("physics.diffusion_delta", 0.0, 0.3, false);
/// `--water-height` of the lobovsky tank (its tank is 5.37 H long).
pub const WATER_HEIGHT: Limit = Limit::new("--water-height", 0.0, 100.0, true);
pub const TANK_HEIGHT: Limit = Limit::new("geometry.tank_height_m", 0.0, 1e3, true);
pub const EVERY: Limit = Limit::new("output.every_s", 0.0, 1e6, true);
pub const STALL_AFTER: Limit = Limit::new("backend.stall_after_s", 0.0, 86_400.0, true);
pub const CHECKPOINT_EVERY: Limit = Limit::new("output.checkpoint_every_s", 0.0, 1e6, true);
/// The sampler's rate: up to 100 MHz, faster than any step a run takes.
pub const SAMPLE_HZ: Limit = Limit::new("output.sample_hz", 0.0, 1e8, true);

/// The most steps a fixed time step may take to reach `until_s`: more is a run that would not
/// end in any useful time (and, past 2^53, one whose clock stops advancing).
pub const MAX_STEPS: f64 = MOST_STEPS as f64;

/// The most steps a run may be asked for, by `--steps` or `scenario.steps`.
pub const MOST_STEPS: u64 = 1_000_000_000_000;

#[cfg(test)]
mod test {
    use super::*;

    #[test]
    fn a_positive_value_that_rounds_to_zero_in_f32_is_refused() {
        assert!(DT.check(1e-300).is_ok(), "as an f64 it is positive");
        let e = DT.check_f32(1e-300).unwrap_err();
        assert!(e.to_string().contains("32-bit float makes it 0.0"), "{e}");
        assert_eq!(DT.check_f32(1e-3), Ok(1e-3f32));
        assert!(GRAVITY.check_f32(f64::NAN).is_err());
        assert!(CFL_FACTOR.check_f32(0.0).is_err(), "open at 0");
        assert!(VISCOSITY_ALPHA.check_f32(0.0).is_ok(), "closed at 0");
    }

    /// 0.01, the least gravity allowed, is 0.0099999998 as an f32: it was refused as out of
    /// [0.01, 1000], "the solver's 32-bit float makes it 0.01".
    #[test]
    fn a_bound_written_as_it_is_documented_is_allowed() {
        assert_eq!(GRAVITY.check_f32(0.01), Ok(0.01f32));
        assert_eq!(GRAVITY.check_f32(1000.0), Ok(1000.0f32));
        assert!(GRAVITY.check_f32(0.0099).is_err());
        assert_eq!(SUPPORT_FACTOR.check_f32(1.5), Ok(1.5f32));
    }
}
