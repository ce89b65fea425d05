use super::{Block, Geometry};
use crate::sensor::{SensorSpec, Wall};
use glam::Vec2;

/// The water depth of Lobovský et al. 2014's shallower case, "Experimental investigation of
/// dynamic pressure loads during dam break", J. Fluids Struct. 48, 407–434 (§2: a column
/// 600 mm long and H = 300 mm deep at one end of a tank 1610 mm long and 600 mm high).
pub const WATER_HEIGHT_M: f32 = 0.3;
/// Their sensors' heights above the floor on the impact wall at H = 300 mm (S1–S4).
pub const SENSOR_HEIGHTS_M: [f32; 4] = [0.003, 0.015, 0.03, 0.08];
/// A sensor's face: TrixiParticles.jl's 9 mm for Buchner's tank at H = 600 mm, scaled. At the
/// default resolution the kernel's support (2.6 spacings, 11 mm) is wider, so the reading is the
/// kernel's average over about that much wall either way.
pub const SENSOR_FACE_M: f32 = 0.0045;
/// The run's default length, `T = t √(g/H) = 7`: past the first impact (T ≈ 2.45 at S1) and the
/// run-up's fall back onto the wall.
pub const DEFAULT_T_STAR: f64 = 7.0;

/// The tank at water depth `h_m`, every length scaled by `h_m / 0.3 m`: at H = 0.6 m it is the
/// tank of Buchner 2002 that TrixiParticles.jl and PySPH use for their wall pressure.
pub fn geometry(h_m: f32) -> Geometry {
    let scale = h_m / WATER_HEIGHT_M;
    Geometry {
        base_length_m: h_m,
        tank_m: Vec2::new(1.61, 0.6) * scale,
        blocks: vec![Block {
            min_m: Vec2::ZERO,
            max_m: Vec2::new(0.6, 0.3) * scale,
        }],
        // The shallow-water (Ritter 1892) front speed 2√(gH) bounds the flow.
        speed_factor: 2.0,
        speed_height_m: h_m,
        sensors: SENSOR_HEIGHTS_M
            .iter()
            .enumerate()
            .map(|(i, height)| SensorSpec {
                name: format!("S{}", i + 1),
                wall: Wall::Right,
                at_m: height * scale,
                face_m: SENSOR_FACE_M * scale,
                probe_points: crate::sensor::DEFAULT_PROBE_POINTS,
            })
            .collect(),
        default_until_s: DEFAULT_T_STAR * (h_m as f64 / 9.81).sqrt(),
    }
}
