//! The files of a run: planned, checked, and only then opened.
//!
//! [`Outputs::open`] runs every check that can refuse a run before it touches a file: no two
//! inputs or outputs name the same file; every folder is a folder; `--out` is not in use by a
//! live run (a lock on the folder, released by the kernel however the holder ends) and holds no
//! other run's files; a resume does not cut a finished run short; every file can be written.
//! Only then does it delete what `--overwrite` says to, create `series.csv` and write `run.json`.
//! Folders it created are removed again if a check fails, so refused input leaves nothing behind.

mod opening;
mod writing;

use super::existing::{
    CHECKPOINT_FILES, CSV_PARTICLES, Existing, FRAMES, Patterns, VTK, check_no_links, files_like,
    is_checkpoint_of, matches, resumes_whole,
};
use super::{CheckpointHeader, OutputSpec, RunError, RunSpec};
use crate::backend::BackendConfig;
use crate::diagnostics::Diagnostics;
use crate::io::checkpoint::{self, Checkpoint};
use crate::io::ownership;
use crate::io::particles::{self, Collection};
use crate::io::paths::Claim;
use crate::io::run_info::{RunInfo, RunStatus, RunSummary};
use crate::io::sensors::{self, SensorWriter};
use crate::io::series::{SeriesRow, SeriesWriter};
use crate::render::{self, GifWriter};
use crate::scenario::Setup;
use crate::sim::Simulation;
use std::path::{Path, PathBuf};

/// The names a run writes in its `--out` folder.
pub use crate::io::ownership::RUN_JSON;
pub const SERIES_CSV: &str = "series.csv";
pub const CHECKPOINTS: &str = "checkpoints";
pub const SENSORS_CSV: &str = "sensors.csv";
pub const SENSORS_SAMPLED_CSV: &str = "sensors_sampled.csv";

/// How outputs are opened: for a new run or a resumed one, and what may be replaced.
pub struct Opening<'a> {
    pub run_id: String,
    /// A resume: the checkpoint, and the step and time it continues from.
    pub resumed: Option<(&'a Path, u64, f64)>,
    /// `--overwrite`: delete another run's files in `--out` first (a new run), or rewrite a
    /// finished run from an earlier checkpoint (a resume).
    pub overwrite: bool,
    /// Files this invocation reads (the config, the checkpoint), which no output may replace.
    pub inputs: &'a [(&'static str, PathBuf)],
    /// A resume: what the checkpoint says of the run's outputs before it.
    pub earlier: Option<Earlier<'a>>,
}

/// What a resumed run's row files held when its checkpoint was written.
pub struct Earlier<'a> {
    /// The folder the run wrote them in (a resume may be given another).
    pub out: Option<&'a Path>,
    /// The rows of series.csv up to the checkpoint, if the checkpoint counted them.
    pub series_rows: Option<u64>,
    /// The files the run's earlier part wrote at its end (its GIF and trace).
    pub files: &'a [PathBuf],
}

pub(super) struct Outputs {
    dir: Option<PathBuf>,
    series: Option<SeriesWriter>,
    /// Every step's sensor readings, where the run has sensors.
    sensors: Option<SensorWriter>,
    /// The step of the series' last row, kept or written.
    last_row_step: Option<u64>,
    /// The rows the series holds, kept or written.
    series_rows: u64,
    info: RunInfo,
    gif: Option<GifTarget>,
    checkpoints: Option<PathBuf>,
    /// Old checkpoints that could not be removed, each warned of once.
    unpruned: std::collections::HashSet<PathBuf>,
    /// Holds the locks of `--out` and the folder outputs while the run lives.
    _locks: Vec<std::fs::File>,
}

/// The GIF is created with its first frame, which fixes its size.
enum GifTarget {
    Pending(PathBuf),
    Open(GifWriter),
}

/// Folders this invocation created, removed again if a later check fails, so bad input leaves
/// nothing behind.
struct Created(Vec<PathBuf>);

impl Created {
    fn dir(&mut self, path: &Path) -> Result<(), RunError> {
        if path.is_dir() {
            return Ok(());
        }
        // A file where a folder of the path must be (`--out afile/sub`): said as such, where
        // creating it said only "File exists".
        if path.exists() {
            return Err(unwritable(path, "it is a file, not a folder"));
        }
        // Create (and remember) each missing level, so that all of them can be undone.
        if let Some(parent) = path.parent().filter(|p| !p.as_os_str().is_empty()) {
            self.dir(parent)?;
        }
        std::fs::create_dir(path).map_err(|source| RunError::Unwritable {
            path: path.to_owned(),
            source,
        })?;
        self.0.push(path.to_owned());
        Ok(())
    }

    fn undo(&self) {
        for dir in self.0.iter().rev() {
            let _ = std::fs::remove_dir(dir);
        }
    }
}

fn unwritable(path: &Path, message: &str) -> RunError {
    RunError::Unwritable {
        path: path.to_owned(),
        source: std::io::Error::other(message.to_string()),
    }
}

fn check_writable(path: &Path) -> Result<(), RunError> {
    crate::io::check_writable(path).map_err(|source| RunError::Unwritable {
        path: path.to_owned(),
        source,
    })
}

/// Every input's and output's claim on a file, for [`crate::io::paths::check`].
fn claims(o: &OutputSpec, inputs: &[(&'static str, PathBuf)]) -> Vec<Claim> {
    let mut claims: Vec<Claim> = inputs
        .iter()
        .map(|(role, path)| Claim::input(*role, path))
        .collect();
    if let Some(dir) = &o.out {
        claims.push(Claim::folder("--out", dir));
        claims.push(Claim::file("--out's run.json", &dir.join(RUN_JSON)));
        claims.push(Claim::file("--out's series.csv", &dir.join(SERIES_CSV)));
        claims.push(Claim::file("--out's sensors.csv", &dir.join(SENSORS_CSV)));
        claims.push(Claim::file(
            "--out's sensors_sampled.csv",
            &dir.join(SENSORS_SAMPLED_CSV),
        ));
        claims.push(Claim::folder("--out's checkpoints", &dir.join(CHECKPOINTS)));
        claims.push(Claim::pattern(
            "--out's checkpoints",
            &dir.join(CHECKPOINTS),
            CHECKPOINT_FILES[0].0,
            CHECKPOINT_FILES[0].1,
        ));
    }
    for (role, path) in [
        ("--save-state", &o.save_state),
        ("--trace", &o.trace),
        ("--gif", &o.gif),
    ] {
        if let Some(path) = path {
            claims.push(Claim::file(role, path));
        }
    }
    if let Some(dir) = &o.frames {
        claims.push(Claim::folder("--frames", dir));
        claims.push(Claim::pattern("--frames", dir, FRAMES[0].0, FRAMES[0].1));
    }
    if let Some(dir) = &o.vtk {
        claims.push(Claim::folder("--vtk", dir));
        claims.push(Claim::pattern("--vtk", dir, VTK[0].0, VTK[0].1));
        claims.push(Claim::file(
            "--vtk's collection",
            &dir.join("particles.pvd"),
        ));
    }
    if let Some(dir) = &o.csv_particles {
        claims.push(Claim::folder("--csv-particles", dir));
        claims.push(Claim::pattern(
            "--csv-particles",
            dir,
            CSV_PARTICLES[0].0,
            CSV_PARTICLES[0].1,
        ));
    }
    claims
}

/// Removes what a killed run left of these outputs' temporary files: beside each file, and
/// in each folder output (`--out`'s checkpoints among them).
fn remove_temporaries(
    files: &[PathBuf],
    checkpoints: &Option<PathBuf>,
    folders: &[(&'static str, Option<&PathBuf>, Patterns)],
) -> Result<Vec<PathBuf>, RunError> {
    let failed = |path: &Path| {
        let path = path.to_owned();
        move |source| RunError::Write { path, source }
    };
    let mut removed = Vec::new();
    for file in files {
        let name = file.file_name().map(|n| n.to_string_lossy().into_owned());
        let folder = crate::io::folder_of(file);
        removed.extend(
            crate::io::remove_temporaries(folder, |of| Some(of) == name.as_deref())
                .map_err(failed(folder))?,
        );
    }
    if let Some(dir) = checkpoints {
        removed.extend(
            crate::io::remove_temporaries(dir, |of| matches(of, CHECKPOINT_FILES))
                .map_err(failed(dir))?,
        );
    }
    for (_, dir, patterns) in folders {
        if let Some(dir) = dir {
            removed.extend(
                crate::io::remove_temporaries(dir, |of| matches(of, patterns))
                    .map_err(failed(dir))?,
            );
        }
    }
    Ok(removed)
}

impl Outputs {
    /// Checks and opens every output of `spec`.
    pub(super) fn open(
        spec: &RunSpec,
        setup: &Setup,
        backend: &BackendConfig,
        opening: &Opening,
    ) -> Result<Self, RunError> {
        let mut created = Created(Vec::new());
        let result = opening::open(spec, setup, backend, opening, &mut created);
        if result.is_err() {
            created.undo();
        }
        result
    }
}

/// The last step's `(density, divergence)` iterations: DFSPH's two loops, divergence first;
/// none under WCSPH.
pub fn solve_iterations(sim: &Simulation) -> (u32, u32) {
    match sim.last_iterations() {
        [divergence, density] => (*density, *divergence),
        _ => (0, 0),
    }
}
