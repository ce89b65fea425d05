//! The files of a run: planned, checked, and only then opened.
//!
//! [`Outputs::open`] runs every check that can refuse a run before it touches a file: no two
//! inputs or outputs name the same file; every folder is a folder; `--out` is not in use by a
//! live run (a lock on the folder, released by the kernel however the holder ends) and holds no
//! other run's files; a resume does not cut a finished run short; every file can be written.
//! Only then does it delete what `--overwrite` says to, create `series.csv` and write `run.json`.
//! Folders it created are removed again if a check fails, so refused input leaves nothing behind.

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
        let result = Self::open_inner(spec, setup, backend, opening, &mut created);
        if result.is_err() {
            created.undo();
        }
        result
    }

    fn open_inner(
        spec: &RunSpec,
        setup: &Setup,
        backend: &BackendConfig,
        opening: &Opening,
        created: &mut Created,
    ) -> Result<Self, RunError> {
        let o = &spec.outputs;
        // A link is named as such before it is followed into the folder it leads to.
        if let Some(dir) = &o.out {
            check_no_links(dir)?;
        }
        ownership::check(&claims(o, opening.inputs), o.out.as_deref())?;
        if o.checkpoint_every_s.is_some() && o.out.is_none() {
            return Err(RunError::CheckpointsNeedOut);
        }
        let checkpoints = o
            .out
            .as_ref()
            .filter(|_| o.checkpoint_every_s.is_some())
            .map(|dir| dir.join(CHECKPOINTS));
        let folders: Vec<&PathBuf> = [&o.out, &checkpoints, &o.frames, &o.vtk, &o.csv_particles]
            .into_iter()
            .flatten()
            .collect();
        for dir in &folders {
            if dir.exists() && !dir.is_dir() {
                return Err(unwritable(dir, "it is not a folder"));
            }
        }
        for dir in &folders {
            created.dir(dir)?;
        }
        // Every folder the run writes into is its alone while it lives.
        let locks = ownership::lock_all(
            [&o.out, &o.frames, &o.vtk, &o.csv_particles]
                .into_iter()
                .flatten()
                .map(PathBuf::as_path),
        )?;
        let mut clear = None;
        if let Some(dir) = &o.out {
            let existing = Existing::read(dir)?;
            let ours = match opening.resumed {
                None => existing.is_empty(),
                Some(_) => match existing.of_run(&opening.run_id) {
                    // The run's own folder with a file that is not its: name the file, since
                    // `--overwrite` would delete the run's series with it.
                    (true, Some((path, why))) => {
                        return Err(RunError::StrayCheckpoint { path, why });
                    }
                    (ours, stray) => ours && stray.is_none(),
                },
            };
            if let (true, Some((checkpoint, ..)), Some(_)) = (ours, opening.resumed, &existing.info)
            {
                check_header(dir, checkpoint, &opening.run_id, setup, backend, spec)?;
            }
            if !ours {
                if !opening.overwrite {
                    return Err(RunError::ForeignRun {
                        dir: dir.clone(),
                        found: existing.describe(),
                    });
                }
                clear = Some(existing);
            } else if let (Some((checkpoint, ..)), Some(info)) = (opening.resumed, &existing.info)
                && let (RunStatus::Finished, Some(end)) = (info.status, &info.summary)
                && spec.target.reached_at(end.steps, end.simulated_time_s)
                && !opening.overwrite
            {
                return Err(RunError::WouldShorten {
                    dir: dir.clone(),
                    checkpoint: checkpoint.to_owned(),
                    steps: end.steps,
                    time_s: end.simulated_time_s,
                });
            }
        }
        // A new run's picture and particle folders hold no earlier run's files, which its own
        // would mix with (a collection listing some of them): refused, or cleared by
        // --overwrite. A resume continues its own.
        let folder_outputs: [(&'static str, Option<&PathBuf>, Patterns); 3] = [
            ("--frames", o.frames.as_ref(), FRAMES),
            ("--vtk", o.vtk.as_ref(), VTK),
            ("--csv-particles", o.csv_particles.as_ref(), CSV_PARTICLES),
        ];
        let mut earlier_files = Vec::new();
        if opening.resumed.is_none() {
            for (role, dir, patterns) in folder_outputs {
                let found = dir.map(|d| files_like(d, patterns)).unwrap_or_default();
                if let (Some(dir), Some(first)) = (dir, found.first())
                    && !opening.overwrite
                {
                    return Err(RunError::EarlierOutputs {
                        role,
                        dir: dir.clone(),
                        count: found.len(),
                        first: first.clone(),
                    });
                }
                earlier_files.extend(found);
            }
        }
        let mut files: Vec<PathBuf> = [&o.save_state, &o.trace, &o.gif]
            .into_iter()
            .flatten()
            .cloned()
            .collect();
        if let Some(dir) = &o.out {
            files.push(dir.join(RUN_JSON));
            files.push(dir.join(SERIES_CSV));
            if !setup.world.sensors.is_empty() {
                files.push(dir.join(SENSORS_CSV));
                files.push(dir.join(SENSORS_SAMPLED_CSV));
            }
        }
        for dir in [&checkpoints, &o.frames, &o.vtk, &o.csv_particles]
            .into_iter()
            .flatten()
        {
            // Any name the run will write there: a new file in the folder.
            check_writable(&dir.join(".sph2d-probe"))
                .map_err(|_| unwritable(dir, "cannot create files in it"))?;
        }
        for file in &files {
            check_writable(file)?;
        }
        // A resumed series is read (and checked) before anything is written: from the run's
        // own folder, or resumed into another, from the one it ran in; it must hold every row
        // the checkpoint counted, or the run would go on with a hole.
        let earlier = opening.earlier.as_ref();
        let series_path = o.out.as_ref().map(|d| d.join(SERIES_CSV));
        let row_source = |name: &str, own: &Path| -> Option<PathBuf> {
            if own.exists() {
                return Some(own.to_owned());
            }
            earlier
                .and_then(|e| e.out)
                .map(|d| d.join(name))
                .filter(|p| p.exists())
        };
        let resumed_rows = match (&series_path, opening.resumed, &clear) {
            (Some(path), Some((_, steps, _)), None) => {
                let source = row_source(SERIES_CSV, path);
                let rows = match &source {
                    Some(source) => crate::io::series::read(source)
                        .map_err(|e| RunError::BadSeries {
                            path: source.clone(),
                            source: e,
                        })?
                        .into_iter()
                        .filter(|r| r.step <= steps)
                        .collect::<Vec<_>>(),
                    None => Vec::new(),
                };
                if let Some(expected) = earlier.and_then(|e| e.series_rows)
                    && rows.len() as u64 != expected
                {
                    return Err(RunError::BadSeries {
                        source: crate::io::series::SeriesError::Missing {
                            held: rows.len() as u64,
                            expected,
                            step: steps,
                            whole: source
                                .as_deref()
                                .and_then(|s| resumes_whole(s, &rows, steps, &opening.run_id)),
                        },
                        path: source.unwrap_or_else(|| path.clone()),
                    });
                }
                Some(rows)
            }
            _ => None,
        };
        // So is a resumed sensors file, which is then cut where the checkpoint stands.
        let sensor_names: Vec<String> = crate::sensor::Sensor::reading_names(&setup.world.sensors);
        let sensors_path = o
            .out
            .as_ref()
            .filter(|_| !sensor_names.is_empty())
            .map(|d| d.join(SENSORS_CSV));
        let sensors_kept = match (&sensors_path, opening.resumed, &clear) {
            (Some(path), Some((_, steps, _)), None) => match row_source(SENSORS_CSV, path) {
                Some(source) => SensorWriter::kept_bytes(&source, &sensor_names, steps)
                    .map_err(|e| RunError::BadSensors {
                        path: source.clone(),
                        source: e,
                    })?
                    .map(|keep| (source, keep)),
                // A row a step: a checkpoint past step 0 had rows.
                None if steps > 0 => {
                    return Err(RunError::BadSensors {
                        path: path.clone(),
                        source: sensors::SensorsError::Missing { step: steps },
                    });
                }
                None => None,
            },
            _ => None,
        };

        // Every check has passed: from here on, files change.
        if let (Some(existing), Some(dir)) = (&clear, &o.out) {
            existing.delete(dir)?;
        }
        for file in &earlier_files {
            std::fs::remove_file(file).map_err(|source| RunError::Write {
                path: file.clone(),
                source,
            })?;
        }
        // A killed process leaves its half-written files beside their names: those of every
        // output this run writes, and of the earlier part's GIF and trace, which a resume
        // without --gif or --trace does not write again.
        let earlier_files = earlier.map_or(&[][..], |e| e.files);
        let mut temporaries_of = files.clone();
        temporaries_of.extend(earlier_files.iter().cloned());
        for removed in remove_temporaries(&temporaries_of, &checkpoints, &folder_outputs)? {
            use std::io::Write as _;
            let _ = writeln!(
                std::io::stderr(),
                "sph2d: note: removed {}, a partial file a killed run left",
                removed.display()
            );
        }
        let info = RunInfo::new(opening.run_id.clone(), setup, backend, spec.fixed_dt_s);
        let last_row_step = resumed_rows
            .as_ref()
            .and_then(|rows| rows.last())
            .map(|r| r.step);
        let series_rows = resumed_rows.as_ref().map_or(0, |rows| rows.len() as u64);
        let series = match &series_path {
            None => None,
            Some(path) => Some(
                match resumed_rows {
                    Some(rows) => SeriesWriter::rewrite(path, &rows),
                    None => SeriesWriter::create(path),
                }
                .map_err(|source| RunError::Write {
                    path: path.clone(),
                    source,
                })?,
            ),
        };
        let sensors = match &sensors_path {
            Some(path) => Some(
                SensorWriter::resume(
                    &sensors::SensorFiles {
                        path: path.clone(),
                        sampled: path.with_file_name(SENSORS_SAMPLED_CSV),
                        sample_hz: o.sample_hz(),
                    },
                    &sensor_names,
                    sensors::Scales::of(&setup.physics, &setup.geometry),
                    sensors_kept,
                )
                .map_err(|source| RunError::Write {
                    path: path.clone(),
                    source,
                })?,
            ),
            None => None,
        };
        let outputs = Self {
            dir: o.out.clone(),
            series,
            sensors,
            last_row_step,
            series_rows,
            info,
            gif: o.gif.clone().map(GifTarget::Pending),
            checkpoints,
            unpruned: Default::default(),
            _locks: locks,
        };
        outputs.write_info()?;
        Ok(outputs)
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

/// Refuses a resume whose checkpoint's header and its run's run.json in `dir` describe different
/// physics: a header edited (its CRC made good again) to switch the solver or add sensors.
fn check_header(
    dir: &Path,
    checkpoint: &Path,
    run_id: &str,
    setup: &Setup,
    backend: &BackendConfig,
    spec: &RunSpec,
) -> Result<(), RunError> {
    let info = dir.join(RUN_JSON);
    let expected = RunInfo::new(run_id.to_owned(), setup, backend, spec.fixed_dt_s);
    match RunInfo::physics_mismatch(&info, &expected) {
        Ok(None) => Ok(()),
        Ok(Some(m)) => Err(RunError::HeaderMismatch {
            checkpoint: checkpoint.to_owned(),
            info,
            key: m.key,
            written: m.written,
            expected: m.expected,
        }),
        Err(source) => Err(RunError::UnknownRunInfo { path: info, source }),
    }
}
