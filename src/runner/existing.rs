//! What an output folder already holds: an earlier run's files, told from a user's by their
//! exact names, and from another run's by the run id their headers carry.

use super::outputs::{CHECKPOINTS, RUN_JSON, SENSORS_CSV, SENSORS_SAMPLED_CSV, SERIES_CSV};
use super::{CheckpointHeader, RunError};
use crate::io::checkpoint;
use crate::io::run_info::RunInfo;
use std::path::{Path, PathBuf};

/// What a run's `--out` folder already holds of sph2d's files.
pub(super) struct Existing {
    pub(super) info: Option<RunInfo>,
    series: bool,
    sensors: bool,
    checkpoints: Vec<PathBuf>,
}

impl Existing {
    pub(super) fn read(dir: &Path) -> Result<Self, RunError> {
        let info_path = dir.join(RUN_JSON);
        let info = if info_path.exists() {
            Some(
                RunInfo::read(&info_path).map_err(|source| RunError::UnknownRunInfo {
                    path: info_path,
                    source,
                })?,
            )
        } else {
            None
        };
        let ckpt = dir.join(CHECKPOINTS);
        let checkpoints = if ckpt.is_dir() {
            checkpoint::list(&ckpt)
                .map_err(|source| RunError::Unwritable {
                    path: ckpt.clone(),
                    source,
                })?
                .into_iter()
                .map(|(_, p)| p)
                .collect()
        } else {
            Vec::new()
        };
        Ok(Self {
            info,
            series: dir.join(SERIES_CSV).exists(),
            sensors: dir.join(SENSORS_CSV).exists() || dir.join(SENSORS_SAMPLED_CSV).exists(),
            checkpoints,
        })
    }

    pub(super) fn describe(&self) -> String {
        let mut found = Vec::new();
        if let Some(info) = &self.info {
            found.push(format!(
                "run.json of a {} run {}",
                info.scenario, info.run_id
            ));
        }
        if self.series {
            found.push("series.csv".to_string());
        }
        if self.sensors {
            found.push("sensors.csv or sensors_sampled.csv".to_string());
        }
        if !self.checkpoints.is_empty() {
            let n = self.checkpoints.len() as u64;
            found.push(crate::report::count(n, "checkpoint", "checkpoints"));
        }
        found.join(", ")
    }

    pub(super) fn is_empty(&self) -> bool {
        self.info.is_none() && !self.series && !self.sensors && self.checkpoints.is_empty()
    }

    /// Whether the run files here are run `run_id`'s (its run.json, or a series without one
    /// is not), and the first checkpoint among them that is not, with why.
    pub(super) fn of_run(&self, run_id: &str) -> (bool, Option<(PathBuf, String)>) {
        let ours = match &self.info {
            Some(info) => info.run_id == run_id,
            None => !self.series,
        };
        let stray = self.checkpoints.iter().find_map(|p| {
            match checkpoint::read_header::<CheckpointHeader>(p) {
                Ok(h) if h.run_id == run_id => None,
                Ok(h) => Some((p.clone(), format!("it is another run's ({})", h.run_id))),
                Err(e) => Some((
                    p.clone(),
                    format!("it cannot be read: {}", crate::report::chain(&e)),
                )),
            }
        });
        (ours, stray)
    }

    pub(super) fn delete(&self, dir: &Path) -> Result<(), RunError> {
        let mut files = self.checkpoints.clone();
        if self.info.is_some() {
            files.push(dir.join(RUN_JSON));
        }
        if self.series {
            files.push(dir.join(SERIES_CSV));
        }
        if self.sensors {
            // What exists of the two (a run killed before its first row leaves both).
            files.extend(
                [SENSORS_CSV, SENSORS_SAMPLED_CSV]
                    .map(|name| dir.join(name))
                    .into_iter()
                    .filter(|p| p.exists()),
            );
        }
        for file in files {
            std::fs::remove_file(&file).map_err(|source| RunError::Unwritable {
                path: file.clone(),
                source,
            })?;
        }
        Ok(())
    }
}

/// The newest checkpoint of run `run_id` before step `steps`, beside the series `series`, whose
/// rows the series still holds whole (`rows`, read of it up to `steps`: as many up to the
/// checkpoint's step as it counted).
pub(super) fn resumes_whole(
    series: &Path,
    rows: &[crate::io::series::SeriesRow],
    steps: u64,
    run_id: &str,
) -> Option<PathBuf> {
    let dir = series.parent()?.join(CHECKPOINTS);
    let older = checkpoint::list(&dir).ok()?;
    older.into_iter().rev().find_map(|(step, path)| {
        let header = checkpoint::read_header::<CheckpointHeader>(&path).ok()?;
        let counted = header.schedule.series_rows?;
        let held = rows.iter().filter(|r| r.step <= step).count() as u64;
        (step < steps && header.run_id == run_id && held == counted).then_some(path)
    })
}

/// Whether the checkpoint at `path` was written by run `run_id`.
pub(super) fn is_checkpoint_of(path: &Path, run_id: &str) -> bool {
    checkpoint::read_header::<CheckpointHeader>(path).is_ok_and(|h| h.run_id == run_id)
}

/// The files a folder output writes, as `(prefix, suffix, digits)` of their names: the step
/// between them, zero-padded to `digits` (0: the name is `prefix` + `suffix` itself).
pub(super) type Patterns = &'static [(&'static str, &'static str, usize)];
pub(super) const CHECKPOINT_FILES: Patterns = &[("checkpoint_", ".ckpt", checkpoint::STEP_DIGITS)];
const NUMBERED: usize = crate::io::particles::STEP_DIGITS;
pub(super) const FRAMES: Patterns = &[("frame_", ".png", NUMBERED)];
pub(super) const VTK: Patterns = &[("particles_", ".vtp", NUMBERED), ("particles.pvd", "", 0)];
pub(super) const CSV_PARTICLES: Patterns = &[("particles_", ".csv", NUMBERED)];

/// Whether `name` is one a run writes by `patterns` (so `--overwrite` may delete it, and a new
/// run's would mix with it): exactly, not a user's `frame_holiday.png` or `frame_0000000001.png`.
pub(super) fn matches(name: &str, patterns: Patterns) -> bool {
    patterns.iter().any(|&(prefix, suffix, digits)| {
        let Some(step) = name
            .strip_prefix(prefix)
            .and_then(|rest| rest.strip_suffix(suffix))
        else {
            return false;
        };
        let padded = step.len() == digits || (step.len() > digits && !step.starts_with('0'));
        (digits == 0 && step.is_empty())
            || (digits > 0 && padded && step.bytes().all(|b| b.is_ascii_digit()))
    })
}

/// The files in `dir` that an output writing `patterns` would write or mix with.
pub(super) fn files_like(dir: &Path, patterns: Patterns) -> Vec<PathBuf> {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return Vec::new();
    };
    let mut found: Vec<PathBuf> = entries
        .flatten()
        .filter(|e| matches(&e.file_name().to_string_lossy(), patterns))
        .map(|e| e.path())
        .collect();
    found.sort();
    found
}

/// Refuses a `--out` whose run files are symbolic links: the run replaces and deletes them, and
/// through a link it would do so in another folder (another run's checkpoints).
pub(super) fn check_no_links(dir: &Path) -> Result<(), RunError> {
    for name in [
        RUN_JSON,
        SERIES_CSV,
        SENSORS_CSV,
        SENSORS_SAMPLED_CSV,
        CHECKPOINTS,
    ] {
        let path = dir.join(name);
        if path
            .symlink_metadata()
            .is_ok_and(|m| m.file_type().is_symlink())
        {
            return Err(RunError::LinkInOut { path });
        }
    }
    Ok(())
}
