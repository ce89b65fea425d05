//! Checkpoints: everything needed to continue a run bit for bit.
//!
//! Format version 7, little-endian: magic `SPH2DCK\0`; version (u32); header length (u32); the
//! header, JSON (the run's specification and its output schedule); steps (u64); simulated time in
//! s (f64); the last dt in s (f32); the wall contact guard's corrections so far (u64); the step
//! control's bound on the next step in s (f32, infinite where none); particle count (u64); the particles in the snapshot's order
//! (what the outputs saw; cells order their particles by id, so any order continues to the same
//! bits), as `state` records; and a CRC-32 of everything before it. A truncated, corrupt or foreign file
//! fails one of these checks and is refused whole.

use super::state::{RECORD_BYTES, decode, encode};
use crate::particle::Particle;
use std::io::{Read, Write};
use std::path::{Path, PathBuf};

pub const MAGIC: [u8; 8] = *b"SPH2DCK\0";
/// Version 2: the header names its run (`run_id`) and the scenario's flow speed scales with
/// its gravity. Version 4: a sensor reads its face's mean pressure, so a run resumed from an
/// older checkpoint would continue its `sensors.csv` by another definition. Version 5: a sensor
/// reads the load on the wall particles behind its face, for the same reason. Version 6: the
/// wall contacts are the run's total, not a count in every particle record. Version 7: DFSPH's
/// step control keeps a bound on the next step.
pub const VERSION: u32 = 7;
/// Checkpoints kept in `OUT/checkpoints/`; older ones are removed.
pub const KEEP: usize = 3;

/// A checkpoint's content: a header `H` and the simulation's state.
#[derive(Clone, Debug, PartialEq)]
pub struct Checkpoint<H> {
    pub header: H,
    pub clock: Clock,
    /// In the snapshot's order.
    pub particles: Vec<Particle>,
}

/// Where a run's clock stands: what a checkpoint keeps beside the particles, and what a
/// simulation restores from it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Clock {
    pub steps: u64,
    pub time_s: f64,
    pub last_dt_s: f32,
    /// The wall contact guard's corrections from the run's start.
    pub wall_contacts: u64,
    /// The step control's bound on the next step, in s (infinite where there is none).
    pub dt_bound_s: f32,
}

#[derive(Debug, thiserror::Error)]
pub enum CheckpointError {
    #[error("cannot read {0}")]
    Io(String, #[source] std::io::Error),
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
    let clock = &c.clock;
    bytes.extend_from_slice(&clock.steps.to_le_bytes());
    bytes.extend_from_slice(&clock.time_s.to_le_bytes());
    bytes.extend_from_slice(&clock.last_dt_s.to_le_bytes());
    bytes.extend_from_slice(&clock.wall_contacts.to_le_bytes());
    bytes.extend_from_slice(&clock.dt_bound_s.to_le_bytes());
    bytes.extend_from_slice(&(c.particles.len() as u64).to_le_bytes());
    for p in &c.particles {
        bytes.extend_from_slice(&encode(p));
    }
    let crc = crc32fast::hash(&bytes);
    bytes.extend_from_slice(&crc.to_le_bytes());
    super::write_atomically(path, |out| out.write_all(&bytes))
}

/// Bytes after the header: steps, time, last dt, wall contacts, the step's bound, particle count.
const STATE_BYTES: usize = 8 + 8 + 4 + 8 + 4 + 8;

/// An open checkpoint whose magic, version and header have been read, and nothing more: the
/// sizes it declares are checked against the file's length before anything else is read, so a
/// device or a huge file that is not a checkpoint is refused after 16 bytes.
struct Opened {
    name: String,
    /// The rest of the file, read no further than the sizes declared allow.
    reader: std::io::Take<std::io::BufReader<std::fs::File>>,
    /// The file's length (it is a regular file).
    length: u64,
    /// Everything read so far, for the CRC.
    read: Vec<u8>,
    header_len: usize,
}

fn open(path: &Path) -> Result<Opened, CheckpointError> {
    let name = path.display().to_string();
    let io = |e| CheckpointError::Io(name.clone(), e);
    let file = super::open_regular(path).map_err(io)?;
    let length = file.metadata().map_err(io)?.len();
    let mut reader = std::io::BufReader::new(file).take(16);
    let mut head = Vec::with_capacity(16);
    reader.read_to_end(&mut head).map_err(io)?;
    if head.len() < 16 || head[..8] != MAGIC {
        return Err(CheckpointError::NotACheckpoint(name));
    }
    let version = u32::from_le_bytes(head[8..12].try_into().unwrap());
    if version != VERSION {
        return Err(CheckpointError::Version(name, version));
    }
    let header_len = u32::from_le_bytes(head[12..16].try_into().unwrap()) as usize;
    if length < (16 + header_len + STATE_BYTES + 4) as u64 {
        return Err(CheckpointError::Corrupt(name, "too short"));
    }
    let mut reader = reader.into_inner().take(header_len as u64);
    head.reserve(header_len);
    reader.read_to_end(&mut head).map_err(io)?;
    if head.len() != 16 + header_len {
        return Err(CheckpointError::Corrupt(name, "too short"));
    }
    Ok(Opened {
        name,
        reader,
        length,
        read: head,
        header_len,
    })
}

impl Opened {
    fn header<H: serde::de::DeserializeOwned>(&self) -> Result<H, CheckpointError> {
        serde_json::from_slice(&self.read[16..16 + self.header_len])
            .map_err(|_| CheckpointError::Corrupt(self.name.clone(), "bad header"))
    }
}

/// Reads only a checkpoint's header (its CRC is not checked): what [`prune`] needs to tell
/// whose checkpoint a file is.
pub fn read_header<H: serde::de::DeserializeOwned>(path: &Path) -> Result<H, CheckpointError> {
    open(path)?.header()
}

/// Reads a checkpoint, refusing anything that is not exactly a whole checkpoint of [`VERSION`].
pub fn read<H: serde::de::DeserializeOwned>(path: &Path) -> Result<Checkpoint<H>, CheckpointError> {
    let Opened {
        name,
        reader,
        length,
        read: mut bytes,
        header_len,
    } = open(path)?;
    let io = |e| CheckpointError::Io(name.clone(), e);
    let corrupt = |what| CheckpointError::Corrupt(name.clone(), what);
    let fixed = 16 + header_len;
    let mut reader = reader.into_inner().take(STATE_BYTES as u64);
    reader.read_to_end(&mut bytes).map_err(io)?;
    if bytes.len() != fixed + STATE_BYTES {
        return Err(corrupt("too short"));
    }
    let at = |o: usize, n: usize| bytes[fixed + o..fixed + o + n].to_vec();
    let steps = u64::from_le_bytes(at(0, 8).try_into().unwrap());
    let time_s = f64::from_le_bytes(at(8, 8).try_into().unwrap());
    let last_dt_s = f32::from_le_bytes(at(16, 4).try_into().unwrap());
    let wall_contacts = u64::from_le_bytes(at(20, 8).try_into().unwrap());
    let dt_bound_s = f32::from_le_bytes(at(28, 4).try_into().unwrap());
    let count = u64::from_le_bytes(at(32, 8).try_into().unwrap());
    let rest = count
        .checked_mul(RECORD_BYTES as u64)
        .and_then(|r| r.checked_add(4))
        .ok_or_else(|| corrupt("particle count does not match the data"))?;
    let total = (fixed + STATE_BYTES) as u64 + rest;
    if length != total {
        return Err(corrupt("particle count does not match the data"));
    }
    // One byte more than declared, to tell a padded stream from an exact one.
    let mut reader = reader.into_inner().take(rest + 1);
    reader.read_to_end(&mut bytes).map_err(io)?;
    if bytes.len() as u64 != total {
        return Err(corrupt("particle count does not match the data"));
    }
    let (body, crc) = bytes.split_at(bytes.len() - 4);
    if crc32fast::hash(body) != u32::from_le_bytes(crc.try_into().unwrap()) {
        return Err(corrupt("checksum mismatch"));
    }
    let header: H = serde_json::from_slice(&body[16..fixed]).map_err(|_| corrupt("bad header"))?;
    // Every reader (resume, render) takes the clock as a run writes it.
    let clock_ok = time_s.is_finite()
        && time_s >= 0.0
        && last_dt_s.is_finite()
        && last_dt_s >= 0.0
        && dt_bound_s > 0.0;
    if !clock_ok {
        return Err(corrupt("its time is not a finite, non-negative number"));
    }
    Ok(Checkpoint {
        header,
        clock: Clock {
            steps,
            time_s,
            last_dt_s,
            wall_contacts,
            dt_bound_s,
        },
        particles: body[fixed + STATE_BYTES..]
            .chunks_exact(RECORD_BYTES)
            .map(decode)
            .collect(),
    })
}

/// The digits a checkpoint's step is padded to.
pub const STEP_DIGITS: usize = 10;

/// `DIR/checkpoint_STEP.ckpt`.
pub fn path_for(dir: &Path, steps: u64) -> PathBuf {
    dir.join(format!("checkpoint_{steps:0STEP_DIGITS$}.ckpt"))
}

/// The checkpoints in `dir`, oldest first, with their steps.
pub fn list(dir: &Path) -> std::io::Result<Vec<(u64, PathBuf)>> {
    let mut found: Vec<(u64, PathBuf)> = std::fs::read_dir(dir)?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter_map(|p| {
            let name = p.file_name()?.to_str()?;
            let steps = name.strip_prefix("checkpoint_")?.strip_suffix(".ckpt")?;
            Some((steps.parse().ok()?, p))
        })
        .collect();
    found.sort();
    Ok(found)
}

/// Removes all but the newest [`KEEP`] of the checkpoints in `dir` up to step `steps` that
/// `mine` says belong to this run. Checkpoints of later steps (left by an earlier stretch of the
/// same run, which a resume will reach and replace) and anything not this run's stay. Returns
/// what it could not remove, with why (a file already gone is removed).
pub fn prune(
    dir: &Path,
    steps: u64,
    mine: impl Fn(&Path) -> bool,
) -> Vec<(PathBuf, std::io::Error)> {
    let ours: Vec<PathBuf> = match list(dir) {
        Ok(all) => all
            .into_iter()
            .filter(|(s, p)| *s <= steps && mine(p))
            .map(|(_, p)| p)
            .collect(),
        Err(e) => return vec![(dir.to_owned(), e)],
    };
    let excess = ours.len().saturating_sub(KEEP);
    ours[..excess]
        .iter()
        .filter_map(|old| match std::fs::remove_file(old) {
            Ok(()) => None,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => None,
            Err(e) => Some((old.clone(), e)),
        })
        .collect()
}

#[cfg(test)]
mod test {
    use super::*;

    fn write_one(dir: &Path, steps: u64, run: &str) -> PathBuf {
        let path = path_for(dir, steps);
        let c = Checkpoint {
            header: run.to_string(),
            clock: Clock {
                steps,
                time_s: steps as f64,
                last_dt_s: 1.0,
                wall_contacts: steps,
                dt_bound_s: f32::INFINITY,
            },
            particles: vec![Particle::default(); 3],
        };
        write(&path, &c).unwrap();
        path
    }

    #[test]
    fn a_checkpoint_removed_by_hand_does_not_fail_the_pruning() {
        // Removed between the listing and the pruning (by hand, or by another tool): it failed
        // the run that wrote a new checkpoint, naming the new one's path.
        let dir = tempfile::tempdir().unwrap();
        let mine: Vec<PathBuf> = (1..=KEEP as u64 + 2)
            .map(|s| write_one(dir.path(), s, "mine"))
            .collect();
        let gone = mine[0].clone();
        let failed = prune(dir.path(), KEEP as u64 + 2, |p| {
            if p == gone {
                std::fs::remove_file(p).unwrap();
            }
            true
        });
        assert!(failed.is_empty(), "{failed:?}");
        assert!(!mine[1].exists(), "the other old one is pruned");
        assert!(mine[2..].iter().all(|p| p.exists()));
    }

    #[test]
    fn pruning_deletes_only_this_runs_older_checkpoints() {
        let dir = tempfile::tempdir().unwrap();
        let theirs = write_one(dir.path(), 900, "theirs");
        let later = write_one(dir.path(), 700, "mine");
        let mine: Vec<PathBuf> = (1..=5).map(|s| write_one(dir.path(), s, "mine")).collect();
        let failed = prune(dir.path(), 5, |p| {
            read_header::<String>(p).is_ok_and(|h| h == "mine")
        });
        assert!(failed.is_empty(), "{failed:?}");
        let left: Vec<PathBuf> = list(dir.path())
            .unwrap()
            .into_iter()
            .map(|(_, p)| p)
            .collect();
        // The newest three of mine up to step 5; a later one of mine (a resume will reach it)
        // and another run's stay.
        assert_eq!(left, [&mine[2..], &[later, theirs]].concat());
    }

    #[test]
    fn a_checkpoint_of_another_version_is_refused_naming_both() {
        let dir = tempfile::tempdir().unwrap();
        let path = write_one(dir.path(), 1, "mine");
        let mut bytes = std::fs::read(&path).unwrap();
        // Version 6 had no bound of the step control; version 7 keeps one.
        bytes[8..12].copy_from_slice(&6u32.to_le_bytes());
        std::fs::write(&path, &bytes).unwrap();
        let refused = read::<String>(&path).unwrap_err();
        assert!(matches!(refused, CheckpointError::Version(_, 6)));
        assert!(
            refused
                .to_string()
                .ends_with("version 6; this sph2d reads version 7"),
            "{refused}"
        );
    }

    #[test]
    fn a_header_is_read_without_the_rest() {
        let dir = tempfile::tempdir().unwrap();
        let path = write_one(dir.path(), 1, "mine");
        let mut bytes = std::fs::read(&path).unwrap();
        bytes.truncate(bytes.len() - 10);
        std::fs::write(&path, &bytes).unwrap();
        assert_eq!(read_header::<String>(&path).unwrap(), "mine");
        assert!(matches!(
            read::<String>(&path),
            Err(CheckpointError::Corrupt(..))
        ));
    }
}
