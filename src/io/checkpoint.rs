//! Checkpoints: everything needed to continue a run bit for bit.
//!
//! Format version 1, little-endian: magic `SPH2DCK\0`; version (u32); header length (u32); the
//! header, JSON (the run's specification and its output schedule); steps (u64); simulated time in
//! s (f64); the last dt in s (f32); particle count (u64); the particles **in the snapshot's
//! order** (the order fixes the order of every neighbour sum, so it is part of the state), as
//! `state` records; and a CRC-32 of everything before it. A truncated, corrupt or foreign file
//! fails one of these checks and is refused whole.

use super::state::{RECORD_BYTES, decode, encode};
use crate::particle::Particle;
use std::io::Write;
use std::path::{Path, PathBuf};

pub const MAGIC: [u8; 8] = *b"SPH2DCK\0";
pub const VERSION: u32 = 1;
/// Checkpoints kept in `OUT/checkpoints/`; older ones are removed.
pub const KEEP: usize = 3;

/// A checkpoint's content: a header `H` and the simulation's state.
#[derive(Clone, Debug, PartialEq)]
pub struct Checkpoint<H> {
    pub header: H,
    pub steps: u64,
    pub time_s: f64,
    pub last_dt_s: f32,
    /// In the snapshot's order.
    pub particles: Vec<Particle>,
}

#[derive(Debug, thiserror::Error)]
pub enum CheckpointError {
    #[error("cannot read {0}: {1}")]
    Io(String, std::io::Error),
    #[error("{0} is not an sph2d checkpoint")]
    NotACheckpoint(String),
    #[error("{0} has checkpoint format version {1}; this sph2d reads version {VERSION}")]
    Version(String, u32),
    #[error("{0} is truncated or corrupt ({1})")]
    Corrupt(String, &'static str),
}

/// Writes a checkpoint atomically.
pub fn write<H: serde::Serialize>(path: &Path, c: &Checkpoint<H>) -> std::io::Result<()> {
    let header = serde_json::to_vec(&c.header).map_err(std::io::Error::other)?;
    let mut bytes = Vec::with_capacity(64 + header.len() + c.particles.len() * RECORD_BYTES);
    bytes.extend_from_slice(&MAGIC);
    bytes.extend_from_slice(&VERSION.to_le_bytes());
    bytes.extend_from_slice(&(header.len() as u32).to_le_bytes());
    bytes.extend_from_slice(&header);
    bytes.extend_from_slice(&c.steps.to_le_bytes());
    bytes.extend_from_slice(&c.time_s.to_le_bytes());
    bytes.extend_from_slice(&c.last_dt_s.to_le_bytes());
    bytes.extend_from_slice(&(c.particles.len() as u64).to_le_bytes());
    for p in &c.particles {
        bytes.extend_from_slice(&encode(p));
    }
    let crc = crc32fast::hash(&bytes);
    bytes.extend_from_slice(&crc.to_le_bytes());
    super::write_atomically(path, |out| out.write_all(&bytes))
}

/// Reads a checkpoint, refusing anything that is not exactly a whole version-1 checkpoint.
pub fn read<H: serde::de::DeserializeOwned>(path: &Path) -> Result<Checkpoint<H>, CheckpointError> {
    let name = path.display().to_string();
    let bytes = std::fs::read(path).map_err(|e| CheckpointError::Io(name.clone(), e))?;
    if bytes.len() < 16 || bytes[..8] != MAGIC {
        return Err(CheckpointError::NotACheckpoint(name));
    }
    let u32_at = |at: usize| u32::from_le_bytes(bytes[at..at + 4].try_into().unwrap());
    let version = u32_at(8);
    if version != VERSION {
        return Err(CheckpointError::Version(name, version));
    }
    let corrupt = |what| CheckpointError::Corrupt(name.clone(), what);
    let (body, crc) = bytes.split_at(bytes.len() - 4);
    if crc32fast::hash(body) != u32::from_le_bytes(crc.try_into().unwrap()) {
        return Err(corrupt("checksum mismatch"));
    }
    let header_len = u32_at(12) as usize;
    let fixed = 16 + header_len;
    if body.len() < fixed + 28 {
        return Err(corrupt("too short"));
    }
    let header: H = serde_json::from_slice(&body[16..fixed]).map_err(|_| corrupt("bad header"))?;
    let at = |o: usize, n: usize| &body[fixed + o..fixed + o + n];
    let steps = u64::from_le_bytes(at(0, 8).try_into().unwrap());
    let time_s = f64::from_le_bytes(at(8, 8).try_into().unwrap());
    let last_dt_s = f32::from_le_bytes(at(16, 4).try_into().unwrap());
    let count = u64::from_le_bytes(at(20, 8).try_into().unwrap());
    let records = &body[fixed + 28..];
    if records.len() as u64 != count.saturating_mul(RECORD_BYTES as u64) {
        return Err(corrupt("particle count does not match the data"));
    }
    Ok(Checkpoint {
        header,
        steps,
        time_s,
        last_dt_s,
        particles: records.chunks_exact(RECORD_BYTES).map(decode).collect(),
    })
}

/// `DIR/checkpoint_STEP.ckpt`.
pub fn path_for(dir: &Path, steps: u64) -> PathBuf {
    dir.join(format!("checkpoint_{steps:010}.ckpt"))
}

/// Removes all but the newest [`KEEP`] checkpoints in `dir`.
pub fn prune(dir: &Path) -> std::io::Result<()> {
    let mut found: Vec<PathBuf> = std::fs::read_dir(dir)?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            p.file_name()
                .and_then(|n| n.to_str())
                .is_some_and(|n| n.starts_with("checkpoint_") && n.ends_with(".ckpt"))
        })
        .collect();
    found.sort();
    let excess = found.len().saturating_sub(KEEP);
    for old in &found[..excess] {
        std::fs::remove_file(old)?;
    }
    Ok(())
}
