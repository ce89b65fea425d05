//! Pressure sensors on the tank's walls: what an engineer reads of a dam break, the load on the
//! wall.
//!
//! A sensor is a face of `face_m` on one wall, centred `at_m` along it. It reads what a
//! transducer of that face reads, the mean normal load over it, in Pa: the pressure forces the
//! fluid puts on the wall particles behind the face, each the reaction of a pair term of the
//! step's pressure acceleration (`solver::wall_pressure_forces`), so it holds whatever
//! wall model the solver has. A wall particle stands for its spacing along the wall, and
//! counts with the share of that segment the face covers; a dry face reads 0, a face the water
//! covers in part that part's share. Interpolating the fluid's pressure at the wall (Shepard's
//! sum, TrixiParticles.jl's `interpolate_line`) reads high a model whose walls push with a
//! particle's own pressure once (DFSPH's, after Akinci et al. 2012): the layer by the wall
//! carries twice the pressure to hold the load. The load reads a tank at rest as `ρ0 g h` under
//! either solver (REPORT §5.8).
//!
//! A sensor may also carry a **probe**, what the engineering codes read (TrixiParticles.jl's
//! `interpolate_line`, DualSPHysics' MeasureTool): the fluid's pressure at points evenly across
//! the face on the wall's line, each a Shepard-normalised kernel sum over the fluid particles,
//! `p(x) = Σ_f V_f max(p_f, 0) W(x − x_f, 2h) / Σ_f V_f W(x − x_f, 2h)`, with the smoothing length
//! doubled and negative pressure clipped, as TrixiParticles' dam-break validation reads its
//! probes; a point no fluid reaches reads 0. The probe's reading is the mean over its points.
//! TrixiParticles also counts a point dry where the walls' kernel-weighted mass exceeds the
//! fluid's (`cut_off_bnd`); on the wall line that holds at a corner even under water (S1 of the
//! `lobovsky` preset, half a spacing above the floor, read 0 at every step), and the clipping
//! already keeps a passing film's reading near 0, so no such test is made (REPORT §5.8).
//!
//! Each wall particle's term and each probe point's sums are summed exactly ([`ExactSum`]): a
//! domain sums its own fluid particles' terms, the coordinator merges the parts, and every
//! backend reads the same bits.

#[cfg(test)]
mod test;

use crate::exact_sum::ExactSum;
use glam::Vec2;
use serde::{Deserialize, Serialize};

/// At most this many sensors: their sums travel in every step's reduction.
pub const MAX_SENSORS: usize = 8;
/// At most this many points a probe: their sums travel in the reduction too.
pub const MAX_PROBE_POINTS: usize = 16;
/// A probe's points unless told otherwise: TrixiParticles.jl's dam-break validation's 10.
pub const DEFAULT_PROBE_POINTS: u32 = 10;

crate::choice::choice! {
    /// A wall of the tank.
    pub enum Wall {
        Left = "left",
        Right = "right",
        Floor = "floor",
        Roof = "roof",
    }
}

impl Wall {
    /// The wall's length in a tank of `tank_m`: a side wall's height, or the floor's width.
    fn length_m(self, tank_m: Vec2) -> f32 {
        match self {
            Wall::Left | Wall::Right => tank_m.y,
            Wall::Floor | Wall::Roof => tank_m.x,
        }
    }

    /// The point `along_m` along the wall: up from the floor on a side wall, right from the
    /// left wall on the floor and the roof.
    fn point(self, tank_m: Vec2, along_m: f32) -> Vec2 {
        match self {
            Wall::Left => Vec2::new(0.0, along_m),
            Wall::Right => Vec2::new(tank_m.x, along_m),
            Wall::Floor => Vec2::new(along_m, 0.0),
            Wall::Roof => Vec2::new(along_m, tank_m.y),
        }
    }
}

/// A sensor as a scenario or a config describes it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SensorSpec {
    /// The name its columns in `sensors.csv` carry.
    pub name: String,
    pub wall: Wall,
    /// The face's centre, along the wall (see [`Wall::point`]), in m.
    pub at_m: f32,
    /// The face's size along the wall, in m.
    pub face_m: f32,
    /// The points its probe averages across the face; 0 for no probe (a file from before
    /// probes, whose sensors.csv has no probe columns).
    #[serde(default)]
    pub probe_points: u32,
}

/// A face spans at least this many spacings of 32-bit positions where it sits, so that its
/// length from its two rounded ends is within 1/256 of the length asked for (narrower, both ends
/// round to one point: a face of length 0).
const FACE_MIN_SPACINGS: f32 = 256.0;

/// `x` as a message writes a length: in decimals, or with an exponent where they would run long.
fn metres(x: f32) -> String {
    if x == 0.0 || !x.is_finite() || (1e-4..1e4).contains(&x.abs()) {
        x.to_string()
    } else {
        format!("{x:e}")
    }
}

/// The distance from `x_m` (finite, positive) to the next larger `f32`.
fn position_spacing_m(x_m: f32) -> f32 {
    f32::from_bits(x_m.to_bits() + 1) - x_m
}

impl SensorSpec {
    /// Checks the sensors of a tank `tank_m`: names fit for a CSV header and distinct, each face
    /// on its wall, at most [`MAX_SENSORS`].
    pub fn check_all(sensors: &[SensorSpec], tank_m: Vec2) -> Result<(), String> {
        if sensors.len() > MAX_SENSORS {
            return Err(format!(
                "{} sensors given, at most {MAX_SENSORS} are allowed",
                sensors.len()
            ));
        }
        for (i, s) in sensors.iter().enumerate() {
            let valid_name = !s.name.is_empty()
                && s.name.len() <= 32
                && s.name
                    .chars()
                    .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-');
            if !valid_name {
                // A long name is counted, not echoed: the message stays one short line.
                let characters = s.name.chars().count();
                let name = if characters > 32 {
                    format!("({characters} characters)")
                } else {
                    format!("{:?}", s.name)
                };
                return Err(format!(
                    "sensor {}: its name {name} must be 1 to 32 letters, digits, '_' or '-'",
                    i + 1,
                ));
            }
            if sensors[..i].iter().any(|t| t.name == s.name) {
                return Err(format!("sensor {:?} is named twice", s.name));
            }
            let length = s.wall.length_m(tank_m);
            let half = 0.5 * s.face_m;
            let fits = s.face_m > 0.0
                && s.face_m.is_finite()
                && s.at_m.is_finite()
                && s.at_m - half >= 0.0
                && s.at_m + half <= length;
            if !fits {
                return Err(format!(
                    "sensor {:?}: its face ({} m around {} m) must be a positive size within the {} wall, 0..{length} m",
                    s.name,
                    metres(s.face_m),
                    metres(s.at_m),
                    s.wall.name()
                ));
            }
            if s.probe_points as usize > MAX_PROBE_POINTS {
                return Err(format!(
                    "sensor {:?}: its probe has {} points, at most {MAX_PROBE_POINTS} are allowed",
                    s.name, s.probe_points
                ));
            }
            let least_m = FACE_MIN_SPACINGS * position_spacing_m(s.at_m.abs() + half);
            if s.face_m < least_m {
                return Err(format!(
                    "sensor {:?}: its face ({} m) is finer than 32-bit positions resolve at {} m: at least {least_m:.1e} m",
                    s.name,
                    metres(s.face_m),
                    metres(s.at_m)
                ));
            }
        }
        Ok(())
    }
}

/// A sensor placed in a world: its face, and the wall particles' segments along its wall.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Sensor {
    pub name: String,
    wall: Wall,
    /// The face's ends, along the wall, in m.
    face_start_m: f32,
    face_end_m: f32,
    /// The length of wall one wall particle stands for.
    segment_m: f32,
    /// The wall's line across it (`x` of a side wall, `y` of the floor or the roof), and its
    /// length: the wall particles beyond the corners belong to the other wall.
    line_m: f32,
    length_m: f32,
    /// The box of the fluid particles whose kernels reach a wall particle under the face or a
    /// point of its probe.
    low_m: Vec2,
    high_m: Vec2,
    /// Its probe's points, on the wall's line across the face: none without a probe.
    #[serde(default)]
    probe_m: Vec<Vec2>,
}

/// `W(r, 2h)`, a probe's kernel: the run's kernel with its smoothing length doubled, which a 2D
/// kernel `W(r, h) = f(r/h)/h²` gives as `W(r/2, h)/4`.
#[inline]
pub fn probe_weight_per_m2<K: crate::kernel::Kernel>(kernel: &K, r2_m2: f32) -> f32 {
    0.25 * kernel.value_r2(0.25 * r2_m2)
}

impl Sensor {
    /// `spec` on the walls of a tank `tank_m` whose wall particles lie on a lattice of
    /// `spacing_m` ([`crate::boundary::Boundary::tank`]), with kernels of support `support_m`.
    pub fn place(spec: &SensorSpec, tank_m: Vec2, support_m: f32, spacing_m: f32) -> Self {
        let length_m = spec.wall.length_m(tank_m);
        let (_, segment_m) = crate::boundary::along_wall(length_m, spacing_m);
        let (face_start_m, face_end_m) =
            (spec.at_m - 0.5 * spec.face_m, spec.at_m + 0.5 * spec.face_m);
        // Evenly from one end of the face to the other (its centre, for one point).
        let probe_m: Vec<Vec2> = (0..spec.probe_points)
            .map(|k| match spec.probe_points {
                1 => spec.at_m,
                n => face_start_m + spec.face_m * k as f32 / (n - 1) as f32,
            })
            .map(|along_m| spec.wall.point(tank_m, along_m))
            .collect();
        // A probe's kernel reaches twice as far as the step's.
        let across_m = if probe_m.is_empty() {
            support_m
        } else {
            2.0 * support_m
        };
        let reach = across_m + segment_m;
        let (a, b) = (
            spec.wall.point(tank_m, face_start_m - reach),
            spec.wall.point(tank_m, face_end_m + reach),
        );
        let (line_m, across) = match spec.wall {
            Wall::Left | Wall::Right => (a.x, Vec2::new(across_m, 0.0)),
            Wall::Floor | Wall::Roof => (a.y, Vec2::new(0.0, across_m)),
        };
        Self {
            name: spec.name.clone(),
            wall: spec.wall,
            face_start_m,
            face_end_m,
            segment_m,
            line_m,
            length_m,
            low_m: a.min(b) - across,
            high_m: a.max(b) + across,
            probe_m,
        }
    }

    pub fn has_probe(&self) -> bool {
        !self.probe_m.is_empty()
    }

    /// The names of the readings of `sensors`, in the order of their columns: each sensor's
    /// load (its name), then its probe's (`NAME_probe`) where it has one.
    pub fn reading_names(sensors: &[Sensor]) -> Vec<String> {
        let mut names = Vec::new();
        for s in sensors {
            names.push(s.name.clone());
            if !s.probe_m.is_empty() {
                names.push(format!("{}_probe", s.name));
            }
        }
        names
    }

    /// The normal load on the face of a force `force` on the wall particle at `b`, in N/m: its
    /// outward component times the share of its segment the face covers (0 off the wall).
    #[inline]
    fn load_n_per_m(&self, b: Vec2, force: Vec2) -> f64 {
        let (beyond, along, outward) = match self.wall {
            Wall::Left => (b.x < self.line_m, b.y, -force.x),
            Wall::Right => (b.x > self.line_m, b.y, force.x),
            Wall::Floor => (b.y < self.line_m, b.x, -force.y),
            Wall::Roof => (b.y > self.line_m, b.x, force.y),
        };
        let half = 0.5 * self.segment_m;
        let covered = (along + half).min(self.face_end_m) - (along - half).max(self.face_start_m);
        if !beyond || along <= 0.0 || along >= self.length_m || covered <= 0.0 {
            return 0.0;
        }
        outward as f64 * (covered / self.segment_m) as f64
    }

    /// The box around every fluid position that can load a face of `sensors` (none without
    /// sensors).
    pub fn reach_of(sensors: &[Sensor]) -> Option<(Vec2, Vec2)> {
        sensors
            .iter()
            .map(|s| (s.low_m, s.high_m))
            .reduce(|(a, b), (c, d)| (a.min(c), b.max(d)))
    }

    fn face_m(&self) -> f64 {
        (self.face_end_m - self.face_start_m) as f64
    }

    /// The wall particles (their indices along the wall) this face lies on.
    fn segments(&self) -> std::ops::RangeInclusive<i64> {
        let index = |along_m: f32| (along_m / self.segment_m).floor() as i64;
        index(self.face_start_m)..=index(self.face_end_m.next_down())
    }

    /// A warning for each face narrower than its wall's particle spacing (it reads its share of
    /// the one or two particles under it, not a load of its own width), and for each two such
    /// faces on the same particles, which read the same.
    pub fn coarse_faces(sensors: &[Sensor]) -> Vec<String> {
        let narrow: Vec<&Sensor> = sensors
            .iter()
            .filter(|s| s.face_m() < s.segment_m as f64)
            .collect();
        let mut warnings: Vec<String> = narrow
            .iter()
            .map(|s| {
                format!(
                    "sensor {:?}: its face ({} m) is narrower than the wall particles' spacing ({} m): it reads its share of the particle under it",
                    s.name,
                    metres(s.face_end_m - s.face_start_m),
                    metres(s.segment_m)
                )
            })
            .collect();
        for (i, a) in narrow.iter().enumerate() {
            for b in &narrow[i + 1..] {
                if a.wall == b.wall && a.segments() == b.segments() {
                    warnings.push(format!(
                        "sensors {:?} and {:?} lie on the same wall particles: they read the same",
                        a.name, b.name
                    ));
                }
            }
        }
        warnings
    }
}

/// One sensor's exact sum: the normal load on its face, in N per metre of depth.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SensorSum {
    load_n_per_m: ExactSum,
}

impl SensorSum {
    /// The reading in Pa of `sensor`, whose sum this is: the face's mean load.
    pub fn reading_pa(&self, sensor: &Sensor) -> f64 {
        self.load_n_per_m.value() / sensor.face_m()
    }

    fn merge(&mut self, other: &SensorSum) {
        self.load_n_per_m.merge(other.load_n_per_m);
    }
}

/// One probe point's exact sums over the fluid particles, `Σ V W` and `Σ V max(p, 0) W`, `W`
/// the probe's kernel.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
struct ProbeSum {
    volume_weight: ExactSum,
    pressure_volume_weight_pa: ExactSum,
}

impl ProbeSum {
    /// The pressure at the point: 0 where no fluid reaches it.
    fn pressure_pa(&self) -> f64 {
        let shepard = self.volume_weight.value();
        if shepard > 0.0 {
            self.pressure_volume_weight_pa.value() / shepard
        } else {
            0.0
        }
    }

    fn merge(&mut self, other: &ProbeSum) {
        self.volume_weight.merge(other.volume_weight);
        self.pressure_volume_weight_pa
            .merge(other.pressure_volume_weight_pa);
    }
}

/// The sums of every sensor of a world, in its order; merged in any order to the same bits.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SensorSums {
    loads: [SensorSum; MAX_SENSORS],
    probes: [[ProbeSum; MAX_PROBE_POINTS]; MAX_SENSORS],
}

impl SensorSums {
    /// Adds the load of a force `force`, in N/m, on the wall particle at `b` to each of
    /// `sensors` whose face it is behind.
    #[inline]
    pub fn add_load(&mut self, sensors: &[Sensor], b: Vec2, force: Vec2) {
        for (sum, sensor) in self.loads.iter_mut().zip(sensors) {
            let load = sensor.load_n_per_m(b, force);
            if load != 0.0 {
                sum.load_n_per_m.add(load);
            }
        }
    }

    /// Adds a fluid particle at `x` of volume `volume_m2` and pressure `pressure_pa` to the
    /// points of each probe of `sensors` its probe kernel reaches.
    #[inline]
    pub fn add_to_probes<K: crate::kernel::Kernel>(
        &mut self,
        kernel: &K,
        sensors: &[Sensor],
        x: Vec2,
        volume_m2: f32,
        pressure_pa: f32,
    ) {
        let reach2 = 4.0 * kernel.support_m() * kernel.support_m();
        for (sums, sensor) in self.probes.iter_mut().zip(sensors) {
            for (sum, point) in sums.iter_mut().zip(&sensor.probe_m) {
                let r2 = (x - *point).length_squared();
                if r2 >= reach2 {
                    continue;
                }
                let w = probe_weight_per_m2(kernel, r2);
                sum.volume_weight.add((volume_m2 * w) as f64);
                sum.pressure_volume_weight_pa
                    .add((pressure_pa.max(0.0) * volume_m2 * w) as f64);
            }
        }
    }

    pub fn merge(&mut self, other: &SensorSums) {
        for (a, b) in self.loads.iter_mut().zip(&other.loads) {
            a.merge(b);
        }
        for (a, b) in self.probes.iter_mut().zip(&other.probes) {
            for (a, b) in a.iter_mut().zip(b) {
                a.merge(b);
            }
        }
    }

    /// The readings of `sensors`, whose sums these are, in Pa, in the order of
    /// [`Sensor::reading_names`]: each load, then its probe's mean where it has one.
    pub fn readings_pa(&self, sensors: &[Sensor]) -> Vec<f64> {
        let mut readings = Vec::new();
        for ((load, probe), sensor) in self.loads.iter().zip(&self.probes).zip(sensors) {
            readings.push(load.reading_pa(sensor));
            let points = sensor.probe_m.len();
            if points > 0 {
                let total: f64 = probe[..points].iter().map(ProbeSum::pressure_pa).sum();
                readings.push(total / points as f64);
            }
        }
        readings
    }
}
