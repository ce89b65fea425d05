//! Who owns a folder, and the checks every command makes before it writes.
//!
//! A folder that holds a run (a run.json of this sph2d, or the lock a running sph2d holds on
//! it) is that run's: no other invocation writes or replaces a file anywhere inside it. Every
//! command that writes (`run`, `resume`, `render`, `plot-front`, `plot-pressure`, `bench`)
//! states its files as [`Claim`]s and passes them through [`check`] before it opens one, so a
//! new command cannot forget the rule. A run locks every folder it writes into ([`lock`]), so
//! two runs given one folder cannot both write there.

use super::paths::{self, Claim, Collision, Name};
use std::path::{Path, PathBuf};

/// The name of a run's record in its folder: what makes the folder a run's.
pub const RUN_JSON: &str = "run.json";

/// Why an invocation may not write what it claims.
#[derive(Debug, thiserror::Error)]
pub enum Refusal {
    #[error(transparent)]
    Collision(#[from] Collision),
    #[error(
        "{role} {path} is inside {run}, the folder of another run, whose files are that run's alone; write it elsewhere"
    )]
    InsideRun {
        role: String,
        path: PathBuf,
        run: PathBuf,
    },
    #[error("cannot write {path}")]
    Unwritable {
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    #[error(
        "{dir} is in use by a running sph2d (its lock is held); wait for it to end or choose another folder"
    )]
    InUse { dir: PathBuf },
}

impl Refusal {
    /// The file or folder refused.
    pub fn path(&self) -> Option<&Path> {
        match self {
            Refusal::Collision(_) => None,
            Refusal::InsideRun { path, .. } | Refusal::Unwritable { path, .. } => Some(path),
            Refusal::InUse { dir } => Some(dir),
        }
    }
}

/// Whether `dir` holds a run: a run.json of this sph2d, or the lock a running sph2d holds.
/// The probe takes a shared lock, which only a run's exclusive lock refuses: two invocations
/// probing the same folder (every one probes `/tmp` when it writes there) do not see each
/// other as runs.
fn holds_run(dir: &Path) -> bool {
    let info = dir.join(RUN_JSON);
    if info.is_file() && super::run_info::RunInfo::read(&info).is_ok() {
        return true;
    }
    std::fs::File::open(dir)
        .is_ok_and(|f| matches!(f.try_lock_shared(), Err(std::fs::TryLockError::WouldBlock)))
}

/// The folder at or above `start` that holds another run, looking no higher than `own` (this
/// invocation's run folder, whose files are its own, and above which its own claim looks).
fn run_folder_above(start: &Path, own: Option<&Path>) -> Option<PathBuf> {
    paths::canonical(start)
        .ancestors()
        .take_while(|dir| Some(*dir) != own)
        .find(|dir| holds_run(dir))
        .map(Path::to_path_buf)
}

/// Refuses claims that name one file twice, and any output that lands inside another run's
/// folder. `own_run` is this invocation's run folder (`--out`): what it writes there is its own.
pub fn check(claims: &[Claim], own_run: Option<&Path>) -> Result<(), Refusal> {
    paths::check(claims)?;
    let own = own_run.map(paths::canonical);
    for claim in claims.iter().filter(|c| !c.input) {
        // Where the output lands: a folder output is itself the place; the run's own folder is
        // checked from its parent up, since what is inside it is its own.
        let (start, own) = match &claim.name {
            Name::Folder(name) if Some(claim.folder.join(name)) == own => {
                (claim.folder.clone(), None)
            }
            Name::Folder(name) => (claim.folder.join(name), own.as_deref()),
            Name::File(_) | Name::Pattern { .. } => (claim.folder.clone(), own.as_deref()),
        };
        if let Some(run) = run_folder_above(&start, own) {
            return Err(Refusal::InsideRun {
                role: claim.role.clone(),
                path: claim.path.clone(),
                run,
            });
        }
    }
    Ok(())
}

/// [`check`] for a command that writes files only, into folders that exist: each output file
/// must also be creatable, tried before anything is computed.
pub fn check_files(claims: &[Claim]) -> Result<(), Refusal> {
    check(claims, None)?;
    for claim in claims.iter().filter(|c| !c.input) {
        if let Name::File(_) = claim.name {
            super::check_writable(&claim.path).map_err(|source| Refusal::Unwritable {
                path: claim.path.clone(),
                source,
            })?;
        }
    }
    Ok(())
}

/// Takes a folder's lock: an advisory lock on the folder itself, which the kernel releases when
/// the process ends however it ends, so a killed run leaves nothing stuck.
pub fn lock(dir: &Path) -> Result<std::fs::File, Refusal> {
    let folder = std::fs::File::open(dir).map_err(|source| Refusal::Unwritable {
        path: dir.to_owned(),
        source,
    })?;
    match folder.try_lock() {
        Ok(()) => Ok(folder),
        Err(std::fs::TryLockError::WouldBlock) => Err(Refusal::InUse {
            dir: dir.to_owned(),
        }),
        Err(std::fs::TryLockError::Error(source)) => Err(Refusal::Unwritable {
            path: dir.to_owned(),
            source,
        }),
    }
}

/// Locks each folder once (two outputs may share one: a second lock of it by the same process
/// would refuse the first), in the order given.
pub fn lock_all<'a>(
    dirs: impl IntoIterator<Item = &'a Path>,
) -> Result<Vec<std::fs::File>, Refusal> {
    let mut seen = std::collections::BTreeSet::new();
    let mut locks = Vec::new();
    for dir in dirs {
        if seen.insert(paths::canonical(dir)) {
            locks.push(lock(dir)?);
        }
    }
    Ok(locks)
}
