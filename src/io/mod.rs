//! Files a run writes: the time series (CSV), the run's parameters (JSON), the exact final state
//! (binary). Files that are written whole are written atomically: into a temporary file in the
//! same folder, synced, then renamed, so a failed or interrupted write never leaves half a file.

pub mod checkpoint;
pub mod ownership;
pub mod particles;
pub mod paths;
pub mod run_info;
pub mod sensors;
pub mod series;
pub mod state;
pub mod trace;

use std::io::Write;
use std::path::{Path, PathBuf};

/// The folder a file at `path` goes into (`.` for a bare file name).
pub fn folder_of(path: &Path) -> &Path {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    }
}

/// Opens `path` for reading if it is a regular file: a folder cannot be read, a FIFO would block
/// the open until something writes to it, and a device such as `/dev/zero` never ends.
pub fn open_regular(path: &Path) -> std::io::Result<std::fs::File> {
    let meta = std::fs::metadata(path)?;
    if meta.is_dir() {
        return Err(std::io::Error::other("it is a folder"));
    }
    if !meta.is_file() {
        return Err(std::io::Error::other(
            "it is not a regular file (a FIFO, socket or device)",
        ));
    }
    std::fs::File::open(path)
}

/// Whether a row of an sph2d CSV file holds a number that is not finite (`inf`, `NaN`): every
/// value a run writes is finite, and a reader that took one would draw or continue nonsense
/// (an infinite axis never finishes its ticks).
pub fn holds_non_finite<'a>(fields: impl IntoIterator<Item = &'a str>) -> bool {
    fields
        .into_iter()
        .any(|v| v.trim().parse::<f64>().is_ok_and(|x| !x.is_finite()))
}

/// Reads the regular file at `path` whole, refusing one longer than `limit_bytes` after reading
/// no more than one byte past it.
pub fn read_bounded(path: &Path, limit_bytes: u64) -> std::io::Result<Vec<u8>> {
    use std::io::Read;
    let mut bytes = Vec::new();
    open_regular(path)?
        .take(limit_bytes + 1)
        .read_to_end(&mut bytes)?;
    if bytes.len() as u64 > limit_bytes {
        return Err(std::io::Error::other(format!(
            "it is longer than {limit_bytes} bytes, more than such a file holds"
        )));
    }
    Ok(bytes)
}

/// How every temporary file sph2d writes ends: `.NAME.RANDOM.sph2d-tmp` beside the file `NAME`
/// it becomes, so a later run can tell the ones a killed run left of its own outputs.
const TEMPORARY_SUFFIX: &str = ".sph2d-tmp";

/// A temporary file beside `path`, for [`publish`] to rename into place.
pub fn temporary_beside(path: &Path) -> std::io::Result<tempfile::NamedTempFile> {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let temp = tempfile::Builder::new()
        .prefix(&format!(".{name}."))
        .suffix(TEMPORARY_SUFFIX)
        .tempfile_in(folder_of(path))?;
    if let Ok(mut live) = live_temporaries().lock() {
        live.insert(temp.path().to_owned());
    }
    Ok(temp)
}

/// The temporary files this process has made and not yet published, for
/// [`remove_live_temporaries`]. One dropped unpublished (tempfile removes it) stays listed: its
/// name ends in [`TEMPORARY_SUFFIX`], so removing it again can only miss.
fn live_temporaries() -> &'static std::sync::Mutex<std::collections::BTreeSet<PathBuf>> {
    static LIVE: std::sync::OnceLock<std::sync::Mutex<std::collections::BTreeSet<PathBuf>>> =
        std::sync::OnceLock::new();
    LIVE.get_or_init(Default::default)
}

/// Removes every temporary file this process is writing: for a process about to end without
/// unwinding (a second signal). Waits at most a tenth of a second for another thread to let go
/// of the list.
pub fn remove_live_temporaries() -> Vec<PathBuf> {
    let deadline = std::time::Instant::now() + std::time::Duration::from_millis(100);
    loop {
        match live_temporaries().try_lock() {
            Ok(live) => {
                return live
                    .iter()
                    .filter(|path| std::fs::remove_file(path).is_ok())
                    .cloned()
                    .collect();
            }
            Err(std::sync::TryLockError::Poisoned(_)) => return Vec::new(),
            Err(std::sync::TryLockError::WouldBlock) if std::time::Instant::now() < deadline => {
                std::thread::sleep(std::time::Duration::from_millis(1));
            }
            Err(std::sync::TryLockError::WouldBlock) => return Vec::new(),
        }
    }
}

/// Whether this process has written how its run ended into run.json (read by the second
/// signal's words, which must not say it still says running).
pub fn run_recorded() -> &'static std::sync::atomic::AtomicBool {
    static RECORDED: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);
    &RECORDED
}

/// Removes from `dir` the temporary files of outputs whose names `target` accepts, left by a
/// run that was killed before it could rename or remove them. Other files are never touched.
pub fn remove_temporaries(
    dir: &Path,
    target: impl Fn(&str) -> bool,
) -> std::io::Result<Vec<PathBuf>> {
    let mut removed = Vec::new();
    let Ok(entries) = std::fs::read_dir(dir) else {
        return Ok(removed);
    };
    for entry in entries {
        let entry = entry?;
        let name = entry.file_name().to_string_lossy().into_owned();
        let of = name
            .strip_prefix('.')
            .and_then(|n| n.strip_suffix(TEMPORARY_SUFFIX))
            .and_then(|n| n.rsplit_once('.'))
            .map(|(of, _random)| of);
        if of.is_some_and(&target) && entry.file_type()?.is_file() {
            std::fs::remove_file(entry.path())?;
            removed.push(entry.path());
        }
    }
    Ok(removed)
}

/// Makes a finished temporary file an ordinary file (a temporary file is private, 0600), syncs
/// it, renames it to `path` and syncs the folder.
pub fn publish(temp: tempfile::NamedTempFile, path: &Path) -> std::io::Result<()> {
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        temp.as_file()
            .set_permissions(std::fs::Permissions::from_mode(0o644))?;
    }
    temp.as_file().sync_all()?;
    let name = temp.path().to_owned();
    temp.persist(path).map_err(|e| e.error)?;
    if let Ok(mut live) = live_temporaries().lock() {
        live.remove(&name);
    }
    // The rename is the folder's change: synced too, so a crash after this (a pruning of older
    // checkpoints, say) cannot leave the folder without the new file.
    std::fs::File::open(folder_of(path))?.sync_all()
}

/// Writes a file whole and atomically with `write`.
pub fn write_atomically(
    path: &Path,
    write: impl FnOnce(&mut std::io::BufWriter<&mut std::fs::File>) -> std::io::Result<()>,
) -> std::io::Result<()> {
    let mut temp = temporary_beside(path)?;
    {
        let mut out = std::io::BufWriter::new(temp.as_file_mut());
        write(&mut out)?;
        out.flush()?;
    }
    publish(temp, path)
}

/// Fails unless a file could be created at `path`'s name (the folder exists and is writable, and
/// the path is not a folder), without leaving anything behind. The error is the file system's own,
/// about `path`'s folder, without the name of the probe it made there.
pub fn check_writable(path: &Path) -> std::io::Result<()> {
    if path.is_dir() {
        return Err(std::io::Error::other("it is a folder"));
    }
    // Every output is written beside its path and renamed over it, so what must be writable is
    // the folder, even where the file exists (a writable file in a read-only folder is not).
    static PROBES: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    let n = PROBES.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let probe = folder_of(path).join(format!(".sph2d-probe-{}-{n}", std::process::id()));
    std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(&probe)?;
    std::fs::remove_file(&probe)
}
