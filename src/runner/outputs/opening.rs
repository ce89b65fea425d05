//! Opening a run's files: every check that can refuse the run, in order, and only then the
//! deletions `--overwrite` asks for and the writers (see the module above).

use super::*;

/// The run's outputs, opened; the folders it created are in `created`, for the caller to remove
/// if this fails.
pub(super) fn open(
    spec: &RunSpec,
    setup: &Setup,
    backend: &BackendConfig,
    opening: &Opening,
    created: &mut Created,
) -> Result<Outputs, RunError> {
    let o = &spec.outputs;
    let (checkpoints, locks) = claim_folders(o, opening, created)?;
    let clear = match &o.out {
        Some(dir) => claim_out(dir, spec, opening)?,
        None => None,
    };
    if let Some((checkpoint, ..)) = opening.resumed {
        check_header(o, opening, checkpoint, setup, backend, spec)?;
    }
    // A new run's picture and particle folders hold no earlier run's files, which its own
    // would mix with (a collection listing some of them): refused, or cleared by
    // --overwrite. A resume continues its own.
    let folder_outputs: [(&'static str, Option<&PathBuf>, Patterns); 3] = [
        ("--frames", o.frames.as_ref(), FRAMES),
        ("--vtk", o.vtk.as_ref(), VTK),
        ("--csv-particles", o.csv_particles.as_ref(), CSV_PARTICLES),
    ];
    let earlier_files = match opening.resumed {
        None => earlier_outputs(&folder_outputs, opening.overwrite)?,
        Some(_) => Vec::new(),
    };
    let files = files_written(o, setup, &checkpoints)?;
    // A resumed series is read (and checked) before anything is written: from the run's own
    // folder, or resumed into another, from the one it ran in; it must hold every row the
    // checkpoint counted, or the run would go on with a hole.
    let series_path = o.out.as_ref().map(|d| d.join(SERIES_CSV));
    let resumed_rows = match (&series_path, opening.resumed, &clear) {
        (Some(path), Some((_, steps, _)), None) => Some(resumed_series(path, steps, opening)?),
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
        (Some(path), Some((_, steps, _)), None) => {
            resumed_sensors(path, &sensor_names, steps, opening)?
        }
        _ => None,
    };

    // Every check has passed: from here on, files change.
    let earlier = Cleared {
        out: clear.as_ref().zip(o.out.as_deref()),
        files: &earlier_files,
        opening,
    };
    clear_earlier(earlier, files, &checkpoints, &folder_outputs)?;
    let last_row_step = resumed_rows
        .as_ref()
        .and_then(|rows| rows.last())
        .map(|r| r.step);
    let series_rows = resumed_rows.as_ref().map_or(0, |rows| rows.len() as u64);
    let series = series_path
        .as_ref()
        .map(|path| series_writer(path, resumed_rows))
        .transpose()?;
    let sensors = sensors_path
        .as_ref()
        .map(|path| sensor_writer(path, o, setup, &sensor_names, sensors_kept))
        .transpose()?;
    let outputs = Outputs {
        dir: o.out.clone(),
        series,
        sensors,
        last_row_step,
        series_rows,
        info: RunInfo::new(opening.run_id.clone(), setup, backend, spec.fixed_dt_s),
        gif: o.gif.clone().map(GifTarget::Pending),
        checkpoints,
        unpruned: Default::default(),
        _locks: locks,
    };
    outputs.write_info()?;
    Ok(outputs)
}

/// What a run replaces of an earlier one: the files of `--out` that `--overwrite` clears, and
/// the earlier run's pictures and particle files in the folders it writes.
struct Cleared<'a> {
    out: Option<(&'a Existing, &'a Path)>,
    files: &'a [PathBuf],
    opening: &'a Opening<'a>,
}

/// Deletes what `earlier` names, and the partial files a killed run left of `files` (this
/// run's outputs) and of the earlier part's GIF and trace, naming each one removed.
fn clear_earlier(
    earlier: Cleared,
    files: Vec<PathBuf>,
    checkpoints: &Option<PathBuf>,
    folder_outputs: &[(&'static str, Option<&PathBuf>, Patterns)],
) -> Result<(), RunError> {
    if let Some((existing, dir)) = earlier.out {
        existing.delete(dir)?;
    }
    for file in earlier.files {
        std::fs::remove_file(file).map_err(|source| RunError::Write {
            path: file.clone(),
            source,
        })?;
    }
    // A killed process leaves its half-written files beside their names: those of every
    // output this run writes, and of the earlier part's GIF and trace, which a resume
    // without --gif or --trace does not write again.
    let mut temporaries_of = files;
    temporaries_of.extend(
        earlier
            .opening
            .earlier
            .as_ref()
            .map_or(&[][..], |e| e.files)
            .iter()
            .cloned(),
    );
    for removed in remove_temporaries(&temporaries_of, checkpoints, folder_outputs)? {
        use std::io::Write as _;
        let _ = writeln!(
            std::io::stderr(),
            "sph2d: note: removed {}, a partial file a killed run left",
            removed.display()
        );
    }
    Ok(())
}

/// series.csv, continued from `resumed` (the rows kept) or new.
fn series_writer(path: &Path, resumed: Option<Vec<SeriesRow>>) -> Result<SeriesWriter, RunError> {
    match resumed {
        Some(rows) => SeriesWriter::rewrite(path, &rows),
        None => SeriesWriter::create(path),
    }
    .map_err(|source| RunError::Write {
        path: path.to_owned(),
        source,
    })
}

/// sensors.csv (and the sampled file beside it), continued from the bytes `kept` or new.
fn sensor_writer(
    path: &Path,
    o: &OutputSpec,
    setup: &Setup,
    names: &[String],
    kept: Option<(PathBuf, u64)>,
) -> Result<SensorWriter, RunError> {
    SensorWriter::resume(
        &sensors::SensorFiles {
            path: path.to_owned(),
            sampled: path.with_file_name(SENSORS_SAMPLED_CSV),
            sample_hz: o.sample_hz(),
        },
        names,
        sensors::Scales::of(&setup.physics, &setup.geometry),
        kept,
    )
    .map_err(|source| RunError::Write {
        path: path.to_owned(),
        source,
    })
}

/// Checks that no output replaces an input or another run's file and that every folder is one;
/// creates the folders and locks those the run writes into, which are its alone while it lives.
/// The checkpoints' folder, where the run writes checkpoints.
fn claim_folders(
    o: &OutputSpec,
    opening: &Opening,
    created: &mut Created,
) -> Result<(Option<PathBuf>, Vec<std::fs::File>), RunError> {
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
    let locks = ownership::lock_all(
        [&o.out, &o.frames, &o.vtk, &o.csv_particles]
            .into_iter()
            .flatten()
            .map(PathBuf::as_path),
    )?;
    Ok((checkpoints, locks))
}

/// What `--out` already holds, if `--overwrite` is to clear it: refused where it is another
/// run's (without `--overwrite`), where a resume's checkpoint and the run's record disagree, or
/// where a resume would cut a finished run short.
fn claim_out(dir: &Path, spec: &RunSpec, opening: &Opening) -> Result<Option<Existing>, RunError> {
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
    if !ours {
        if !opening.overwrite {
            return Err(RunError::ForeignRun {
                dir: dir.to_owned(),
                found: existing.describe(),
            });
        }
        return Ok(Some(existing));
    }
    if let (Some((checkpoint, ..)), Some(info)) = (opening.resumed, &existing.info)
        && let (RunStatus::Finished, Some(end)) = (info.status, &info.summary)
        && spec.target.reached_at(end.steps, end.simulated_time_s)
        && !opening.overwrite
    {
        return Err(RunError::WouldShorten {
            dir: dir.to_owned(),
            checkpoint: checkpoint.to_owned(),
            steps: end.steps,
            time_s: end.simulated_time_s,
        });
    }
    Ok(None)
}

/// An earlier run's pictures and particle files in a new run's folders: refused, unless
/// `--overwrite` says to delete them (they are returned).
fn earlier_outputs(
    folder_outputs: &[(&'static str, Option<&PathBuf>, Patterns)],
    overwrite: bool,
) -> Result<Vec<PathBuf>, RunError> {
    let mut earlier_files = Vec::new();
    for &(role, dir, patterns) in folder_outputs {
        let found = dir.map(|d| files_like(d, patterns)).unwrap_or_default();
        if let (Some(dir), Some(first)) = (dir, found.first())
            && !overwrite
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
    Ok(earlier_files)
}

/// The files the run writes, each checked writable, as is every folder it writes new files in.
fn files_written(
    o: &OutputSpec,
    setup: &Setup,
    checkpoints: &Option<PathBuf>,
) -> Result<Vec<PathBuf>, RunError> {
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
    for dir in [checkpoints, &o.frames, &o.vtk, &o.csv_particles]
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
    Ok(files)
}

/// Where a resumed run's rows file `name` is read from: the run's own (`own`), or, resumed
/// into a new folder, the one the run wrote.
fn row_source(name: &str, own: &Path, opening: &Opening) -> Option<PathBuf> {
    if own.exists() {
        return Some(own.to_owned());
    }
    opening
        .earlier
        .as_ref()
        .and_then(|e| e.out)
        .map(|d| d.join(name))
        .filter(|p| p.exists())
}

/// The series' rows up to the checkpoint's step, refused unless they are every row the
/// checkpoint counted (saying which older checkpoint still resumes whole).
fn resumed_series(path: &Path, steps: u64, opening: &Opening) -> Result<Vec<SeriesRow>, RunError> {
    let source = row_source(SERIES_CSV, path, opening);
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
    if let Some(expected) = opening.earlier.as_ref().and_then(|e| e.series_rows)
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
            path: source.unwrap_or_else(|| path.to_owned()),
        });
    }
    Ok(rows)
}

/// The sensors file to continue and the bytes of it to keep (up to the checkpoint's step);
/// refused where its rows up to there are not all in it.
fn resumed_sensors(
    path: &Path,
    names: &[String],
    steps: u64,
    opening: &Opening,
) -> Result<Option<(PathBuf, u64)>, RunError> {
    match row_source(SENSORS_CSV, path, opening) {
        Some(source) => Ok(SensorWriter::kept_bytes(&source, names, steps)
            .map_err(|e| RunError::BadSensors {
                path: source.clone(),
                source: e,
            })?
            .map(|keep| (source, keep))),
        // A row a step: a checkpoint past step 0 had rows.
        None if steps > 0 => Err(RunError::BadSensors {
            path: path.to_owned(),
            source: sensors::SensorsError::Missing { step: steps },
        }),
        None => Ok(None),
    }
}

/// Refuses a resume whose checkpoint's header and its run's run.json describe different physics:
/// a header edited (its CRC made good again) to switch the solver or add sensors. The record is
/// the run's own folder's, or, resumed into another, the folder the run wrote; none (a run
/// without `--out`, or a folder since cleared) is nothing to compare with.
fn check_header(
    o: &OutputSpec,
    opening: &Opening,
    checkpoint: &Path,
    setup: &Setup,
    backend: &BackendConfig,
    spec: &RunSpec,
) -> Result<(), RunError> {
    let earlier = opening.earlier.as_ref().and_then(|e| e.out);
    let Some(info) = [o.out.as_deref(), earlier]
        .into_iter()
        .flatten()
        .map(|dir| dir.join(RUN_JSON))
        .find(|path| RunInfo::read(path).is_ok_and(|i| i.run_id == opening.run_id))
    else {
        return Ok(());
    };
    let expected = RunInfo::new(opening.run_id.clone(), setup, backend, spec.fixed_dt_s);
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
