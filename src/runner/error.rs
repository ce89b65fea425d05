//! Why a run was refused or failed: one error type for every command that runs, resumes or
//! checks a run, each variant naming the file or value it is about.

use super::SpecError;
use crate::io::checkpoint::CheckpointError;
use crate::scenario::SetupError;
use std::path::{Path, PathBuf};

/// Why a run was refused (before any file changed) or failed.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    #[error(transparent)]
    Setup(#[from] SetupError),
    #[error(transparent)]
    Spec(#[from] SpecError),
    #[error(transparent)]
    Checkpoint(#[from] CheckpointError),
    #[error("the run described in {path} is invalid")]
    InvalidCheckpoint {
        path: PathBuf,
        #[source]
        source: SpecError,
    },
    #[error(
        "{path} was made for another scenario or resolution than this sph2d builds from it ({particles} particles, spacing {spacing_m} m); refusing to load it"
    )]
    Mismatch {
        path: PathBuf,
        particles: usize,
        spacing_m: f32,
    },
    /// An output another run owns, or two outputs on one file.
    #[error(transparent)]
    Refused(#[from] crate::io::ownership::Refusal),
    /// Domains that cannot be cut or started as asked (too many, no MPI).
    #[error(transparent)]
    Domains(crate::domains::DomainsError),
    /// The engine failed while an output asked for the particles: nothing is written from it.
    #[error(transparent)]
    Step(#[from] crate::sim::StepError),
    #[error("--checkpoint-every needs --out DIR: checkpoints go into DIR/checkpoints")]
    CheckpointsNeedOut,
    /// An output that cannot be written, found before the run starts.
    #[error("cannot write {path}")]
    Unwritable {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error(
        "{dir} holds another run's files ({found}); choose a new folder, or pass --overwrite to delete them first"
    )]
    ForeignRun { dir: PathBuf, found: String },
    #[error(
        "{path} is a symbolic link, and a run replaces and deletes its run.json, series.csv and checkpoints: through the link it would do so in another folder; remove the link or choose another --out"
    )]
    LinkInOut { path: PathBuf },
    #[error("{path} is not a run.json of this sph2d, so {} is not a run's folder to write into", .path.parent().unwrap_or(Path::new(".")).display())]
    UnknownRunInfo {
        path: PathBuf,
        #[source]
        source: crate::io::run_info::RunInfoError,
    },
    #[error(
        "the run in {dir} finished at step {steps} (t = {time_s} s), and resuming {checkpoint} to that target or an earlier one would cut it short; give a later --until or --steps, or pass --overwrite to rewrite it from the checkpoint"
    )]
    WouldShorten {
        dir: PathBuf,
        checkpoint: PathBuf,
        steps: u64,
        time_s: f64,
    },
    #[error(
        "{checkpoint} is at step {steps} (t = {time_s} s), at or past the target: give a later --until or --steps"
    )]
    TargetReached {
        checkpoint: PathBuf,
        steps: u64,
        time_s: f64,
    },
    #[error(
        "the run of {checkpoint} wrote into {out}, which no longer exists; if its folder was moved, continue it where it is now with --out DIR (the folder that holds its checkpoints folder)"
    )]
    RunMoved { checkpoint: PathBuf, out: PathBuf },
    #[error(
        "{path} lies among the resumed run's checkpoints, but {why}; move it out of that folder and resume again"
    )]
    StrayCheckpoint { path: PathBuf, why: String },
    #[error(
        "{checkpoint}'s header does not describe the run its run.json records: {key} is {expected} in the checkpoint, {written} in {info}; one of the two was edited, so the checkpoint is not resumed"
    )]
    HeaderMismatch {
        checkpoint: PathBuf,
        info: PathBuf,
        key: String,
        written: String,
        expected: String,
    },
    #[error(
        "{dir} holds {} of an earlier run's {role} (the first {first}); a new run's would mix with them: choose a new folder, or pass --overwrite to delete them first",
        crate::report::count(*count as u64, "file", "files")
    )]
    EarlierOutputs {
        role: &'static str,
        dir: PathBuf,
        count: usize,
        first: PathBuf,
    },
    #[error(
        "{option} {path} holds the part of the run before the checkpoint, which the resumed part's would replace; give another path, or pass --overwrite to replace it"
    )]
    EarlierPart { option: &'static str, path: PathBuf },
    #[error("{path} holds particle {id} with {why}; refusing to load it")]
    BadParticle { path: PathBuf, id: u32, why: String },
    #[error(
        "at step {step} particle {id} has {why}, which no resume would load: the run has diverged (a checkpoint is not written)"
    )]
    Diverged { step: u64, id: u32, why: String },
    #[error("cannot continue {path}")]
    BadSeries {
        path: PathBuf,
        #[source]
        source: crate::io::series::SeriesError,
    },
    #[error("cannot continue {path}")]
    BadSensors {
        path: PathBuf,
        #[source]
        source: crate::io::sensors::SensorsError,
    },
    /// The run failed: its threads could not start.
    #[error("cannot start the {backend} backend")]
    Start {
        backend: &'static str,
        #[source]
        source: std::io::Error,
    },
    /// The run failed: an output could not be written while it ran.
    #[error("cannot write {path}")]
    Write {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
}

impl RunError {
    /// Bad input (exit status 2, nothing changed), rather than a run that failed (1).
    pub fn is_refusal(&self) -> bool {
        match self {
            RunError::Domains(e) => e.is_refusal(),
            _ => !matches!(
                self,
                RunError::Start { .. }
                    | RunError::Write { .. }
                    | RunError::Step(_)
                    | RunError::Diverged { .. }
            ),
        }
    }

    /// The file or folder the error is about, if one.
    pub fn path(&self) -> Option<&Path> {
        match self {
            RunError::Unwritable { path, .. }
            | RunError::Write { path, .. }
            | RunError::BadSeries { path, .. }
            | RunError::BadSensors { path, .. }
            | RunError::UnknownRunInfo { path, .. }
            | RunError::LinkInOut { path }
            | RunError::EarlierPart { path, .. }
            | RunError::StrayCheckpoint { path, .. }
            | RunError::BadParticle { path, .. } => Some(path),
            RunError::TargetReached { checkpoint, .. }
            | RunError::RunMoved { checkpoint, .. }
            | RunError::HeaderMismatch { checkpoint, .. } => Some(checkpoint),
            RunError::ForeignRun { dir, .. }
            | RunError::EarlierOutputs { dir, .. }
            | RunError::WouldShorten { dir, .. } => Some(dir),
            RunError::Refused(refusal) => refusal.path(),
            _ => None,
        }
    }
}
