//! The exact state of every fluid particle, bit for bit, so that two runs compare with `cmp`.
//!
//! Format version 3, little-endian throughout:
//!
//! | bytes | field |
//! |---|---|
//! | 8 | magic `SPH2DST\0` |
//! | 4 | format version, u32 = 3 |
//! | 8 | particle count, u64 |
//! | 8 | steps taken, u64 |
//! | 8 | simulated time in s, f64 |
//! | 40 × count | particles in id order: id u32; position x, y (m); velocity x, y (m/s); acceleration x, y (m/s²); density (kg/m³); pressure (Pa); divergence pressure (Pa): f32 each |
//!
//! Version 3 dropped version 2's count of wall contacts per particle (the run counts them
//! as a total, in its checkpoints and `series.csv`).

use crate::particle::Particle;
use glam::Vec2;
use std::io::{Read, Write};
use std::path::Path;

pub const MAGIC: [u8; 8] = *b"SPH2DST\0";
pub const VERSION: u32 = 3;
const HEADER_BYTES: usize = 8 + 4 + 8 + 8 + 8;
/// Bytes of one particle record.
pub const RECORD_BYTES: usize = 4 + 9 * 4;

/// One particle's record: id; position, velocity, acceleration, density, pressure, divergence
/// pressure.
pub fn encode(p: &Particle) -> [u8; RECORD_BYTES] {
    let mut out = [0u8; RECORD_BYTES];
    out[..4].copy_from_slice(&p.id.to_le_bytes());
    for (k, v) in p.values().iter().enumerate() {
        out[4 + 4 * k..8 + 4 * k].copy_from_slice(&v.to_le_bytes());
    }
    out
}

/// The inverse of [`encode`], for a slice of exactly [`RECORD_BYTES`].
pub fn decode(r: &[u8]) -> Particle {
    let u32_at = |at: usize| u32::from_le_bytes([r[at], r[at + 1], r[at + 2], r[at + 3]]);
    let f = |k: usize| f32::from_bits(u32_at(4 + 4 * k));
    Particle {
        id: u32_at(0),
        position_m: Vec2::new(f(0), f(1)),
        velocity_m_s: Vec2::new(f(2), f(3)),
        acceleration_m_s2: Vec2::new(f(4), f(5)),
        density_kg_m3: f(6),
        pressure_pa: f(7),
        divergence_pressure_pa: f(8),
    }
}

/// A saved state.
#[derive(Clone, Debug, PartialEq)]
pub struct SavedState {
    pub steps: u64,
    pub time_s: f64,
    /// In id order.
    pub particles: Vec<Particle>,
}

#[derive(Debug, thiserror::Error)]
pub enum StateError {
    #[error("cannot read {path}")]
    Io {
        path: String,
        #[source]
        source: std::io::Error,
    },
    #[error(
        "{path} is not an sph2d state file (it does not begin as one, or ends before its header does)"
    )]
    NotAState { path: String },
    #[error("{path} has format version {found}; this sph2d reads version {VERSION}")]
    Version { path: String, found: u32 },
    #[error("{path} gives its time as {time_s} s, which no run writes")]
    Time { path: String, time_s: f64 },
    #[error(
        "{path} is truncated or padded: {found} bytes, {expected} expected for {count} particles"
    )]
    Length {
        path: String,
        found: u64,
        expected: u64,
        count: u64,
    },
    #[error("{path} declares {count} particles, more than any file can hold")]
    Count { path: String, count: u64 },
}

/// Writes `particles` (in id order) atomically to `path`.
pub fn write(path: &Path, steps: u64, time_s: f64, particles: &[Particle]) -> std::io::Result<()> {
    super::write_atomically(path, |out| {
        out.write_all(&MAGIC)?;
        out.write_all(&VERSION.to_le_bytes())?;
        out.write_all(&(particles.len() as u64).to_le_bytes())?;
        out.write_all(&steps.to_le_bytes())?;
        out.write_all(&time_s.to_le_bytes())?;
        for p in particles {
            out.write_all(&encode(p))?;
        }
        Ok(())
    })
}

/// Reads a state file, refusing anything that is not exactly a state of [`VERSION`]. The header is
/// read first and the size it declares checked against the file's length (and reading stops
/// past it), so a device or a huge file that is not a state is refused after its first bytes.
pub fn read(path: &Path) -> Result<SavedState, StateError> {
    let name = path.display().to_string();
    let io = |source| StateError::Io {
        path: name.clone(),
        source,
    };
    let file = super::open_regular(path).map_err(io)?;
    let length = file.metadata().map_err(io)?.len();
    let mut reader = std::io::BufReader::new(file).take(HEADER_BYTES as u64);
    let mut bytes = Vec::with_capacity(HEADER_BYTES);
    reader.read_to_end(&mut bytes).map_err(io)?;
    if bytes.len() < HEADER_BYTES || bytes[..8] != MAGIC {
        return Err(StateError::NotAState { path: name });
    }
    let u32_at = |b: &[u8], at: usize| u32::from_le_bytes(b[at..at + 4].try_into().unwrap());
    let u64_at = |b: &[u8], at: usize| u64::from_le_bytes(b[at..at + 8].try_into().unwrap());
    let version = u32_at(&bytes, 8);
    if version != VERSION {
        return Err(StateError::Version {
            path: name,
            found: version,
        });
    }
    let count = u64_at(&bytes, 12);
    let expected = count
        .checked_mul(RECORD_BYTES as u64)
        .and_then(|b| b.checked_add(HEADER_BYTES as u64));
    let Some(expected) = expected else {
        return Err(StateError::Count { path: name, count });
    };
    let length_error = |found: u64| StateError::Length {
        path: name.clone(),
        found,
        expected,
        count,
    };
    if length != expected {
        return Err(length_error(length));
    }
    // One byte more than declared, to tell a padded stream from an exact one.
    let mut reader = reader.into_inner().take(expected - HEADER_BYTES as u64 + 1);
    reader.read_to_end(&mut bytes).map_err(io)?;
    if bytes.len() as u64 != expected {
        return Err(length_error(bytes.len() as u64));
    }
    let particles = bytes[HEADER_BYTES..]
        .chunks_exact(RECORD_BYTES)
        .map(decode)
        .collect();
    let time_s = f64::from_le_bytes(bytes[28..36].try_into().unwrap());
    if !(time_s.is_finite() && time_s >= 0.0) {
        return Err(StateError::Time { path: name, time_s });
    }
    Ok(SavedState {
        steps: u64_at(&bytes, 20),
        time_s,
        particles,
    })
}
