//! A resume of a run with sensors: its sensors file cut at the checkpoint, refused where rows are
//! missing or another run's.

use super::*;

/// A run `r` in `dir` on seq with checkpoints: its folder and its checkpoints, oldest first.
fn checkpointed_run(dir: &Path) -> (std::path::PathBuf, Vec<std::path::PathBuf>) {
    run(
        dir,
        "r",
        &["--backend", "seq"],
        &["--checkpoint-every", "0.002"],
    );
    let folder = dir.join("r");
    let mut checkpoints: Vec<_> = std::fs::read_dir(folder.join("checkpoints"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    checkpoints.sort();
    (folder, checkpoints)
}

#[test]
fn a_resume_refuses_a_sensors_file_that_is_not_its_own_and_changes_nothing() {
    let d = tempfile::tempdir().unwrap();
    let (folder, checkpoints) = checkpointed_run(d.path());
    std::fs::write(
        folder.join("sensors.csv"),
        "step,time_s,t_star,other_pa,other_star\n",
    )
    .unwrap();
    let before: Vec<Vec<u8>> = ["series.csv", "sensors.csv", "run.json"]
        .iter()
        .map(|f| std::fs::read(folder.join(f)).unwrap())
        .collect();
    let o = common::sph2d(&[
        "resume",
        checkpoints[0].to_str().unwrap(),
        "--overwrite",
        "-q",
    ]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("sensors.csv") && err.contains("columns") && err.lines().count() == 1,
        "{err}"
    );
    let after: Vec<Vec<u8>> = ["series.csv", "sensors.csv", "run.json"]
        .iter()
        .map(|f| std::fs::read(folder.join(f)).unwrap())
        .collect();
    assert!(before == after, "a refused resume changed the run's files");
}

/// A resume kept what rows a sensors file had up to its checkpoint and wrote on after them:
/// a file cut short (or with rows taken out) before the checkpoint's step came out with a
/// gap, silently.
#[test]
fn a_resume_refuses_a_sensors_file_with_rows_missing_before_its_checkpoint() {
    let d = tempfile::tempdir().unwrap();
    let (folder, checkpoints) = checkpointed_run(d.path());
    let full = std::fs::read_to_string(folder.join("sensors.csv")).unwrap();
    let lines: Vec<&str> = full.lines().collect();
    let short = lines[..6].join("\n") + "\n";
    let holed = [&lines[..3], &lines[4..]].concat().join("\n") + "\n";
    for (file, needle) in [(short, "ends at step 5"), (holed, "from step 2 to step 4")] {
        std::fs::write(folder.join("sensors.csv"), &file).unwrap();
        let first = checkpoints[0].to_str().unwrap();
        let o = common::sph2d(&["resume", first, "--steps", "200", "-q"]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{err}");
        assert!(
            err.contains("sensors.csv") && err.contains(needle) && err.lines().count() == 1,
            "{err}"
        );
        assert_eq!(
            std::fs::read_to_string(folder.join("sensors.csv")).unwrap(),
            file
        );
    }
}

/// The run's series.csv rows up to and including `step`, as text lines after the header.
fn series_rows_to(folder: &Path, step: u64) -> Vec<String> {
    std::fs::read_to_string(folder.join("series.csv"))
        .unwrap()
        .lines()
        .skip(1)
        .filter(|l| l.split(',').next().unwrap().parse::<u64>().unwrap() <= step)
        .map(String::from)
        .collect()
}

/// The step a checkpoint's file name gives.
fn step_of(checkpoint: &Path) -> u64 {
    let name = checkpoint.file_stem().unwrap().to_str().unwrap();
    name.trim_start_matches("checkpoint_").parse().unwrap()
}

/// A resume went on after whatever series.csv held (deleted, cut, a row taken out): the file
/// then jumped at the checkpoint, silently; a deleted sensors.csv began again at it. Refused,
/// with every file as it was.
#[test]
fn a_resume_refuses_row_files_with_rows_missing_before_its_checkpoint() {
    let d = tempfile::tempdir().unwrap();
    let (folder, checkpoints) = checkpointed_run(d.path());
    let newest = checkpoints.last().unwrap().clone();
    let series = std::fs::read_to_string(folder.join("series.csv")).unwrap();
    let lines: Vec<&str> = series.lines().collect();
    assert!(lines.len() > 4, "{series}");
    let cut = lines[..3].join("\n") + "\n";
    let holed = [&lines[..2], &lines[3..]].concat().join("\n") + "\n";
    for (name, file) in [
        ("cut", Some(cut)),
        ("holed", Some(holed)),
        ("deleted", None),
    ] {
        match &file {
            Some(text) => std::fs::write(folder.join("series.csv"), text).unwrap(),
            None => std::fs::remove_file(folder.join("series.csv")).unwrap(),
        }
        let o = common::sph2d(&["resume", newest.to_str().unwrap(), "--steps", "200", "-q"]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{name}: {err}");
        assert!(
            err.contains("series.csv")
                && err.contains("rows are missing")
                && err.lines().count() == 1,
            "{name}: {err}"
        );
        match &file {
            Some(text) => assert_eq!(
                &std::fs::read_to_string(folder.join("series.csv")).unwrap(),
                text,
                "{name}"
            ),
            None => assert!(!folder.join("series.csv").exists(), "{name}"),
        }
    }
    // Rows lost after an older checkpoint's: the refusal names the one that resumes whole.
    assert!(checkpoints.len() >= 2, "{checkpoints:?}");
    let older = &checkpoints[checkpoints.len() - 2];
    std::fs::write(folder.join("series.csv"), &series).unwrap();
    let kept = [lines[0].to_string()]
        .into_iter()
        .chain(series_rows_to(&folder, step_of(older)))
        .collect::<Vec<_>>()
        .join("\n")
        + "\n";
    std::fs::write(folder.join("series.csv"), &kept).unwrap();
    let o = common::sph2d(&["resume", newest.to_str().unwrap(), "--steps", "200", "-q"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains(&format!(
            "resume from {}, whose rows it still holds",
            older.display()
        )),
        "{err}"
    );
    std::fs::write(folder.join("series.csv"), &series).unwrap();
    std::fs::remove_file(folder.join("sensors.csv")).unwrap();
    let o = common::sph2d(&["resume", newest.to_str().unwrap(), "--steps", "200", "-q"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("sensors.csv") && err.contains("missing"),
        "{err}"
    );
    assert!(!folder.join("sensors.csv").exists());
}

/// Resumed into a new, empty --out, a run's series.csv and sensors.csv began at the checkpoint:
/// now they carry the rows before it, from the folder the run wrote them in. A series row cut
/// short (a full disk) is dropped, not a reason to refuse.
#[test]
fn a_resume_into_another_folder_carries_the_rows_before_its_checkpoint() {
    let d = tempfile::tempdir().unwrap();
    let (folder, checkpoints) = checkpointed_run(d.path());
    let checkpoint = &checkpoints[checkpoints.len() - 2];
    let step = step_of(checkpoint);
    let mut series = std::fs::OpenOptions::new()
        .append(true)
        .open(folder.join("series.csv"))
        .unwrap();
    std::io::Write::write_all(&mut series, b"999,0.1").unwrap();
    let elsewhere = d.path().join("elsewhere");
    ok(&[
        "resume",
        checkpoint.to_str().unwrap(),
        "--steps",
        "200",
        "--out",
        elsewhere.to_str().unwrap(),
        "-q",
    ]);
    assert_eq!(
        series_rows_to(&elsewhere, step),
        series_rows_to(&folder, step),
        "the series before the checkpoint"
    );
    assert!(series_rows_to(&elsewhere, u64::MAX).len() > series_rows_to(&folder, step).len());
    let sensors = |f: &Path| std::fs::read_to_string(f.join("sensors.csv")).unwrap();
    let (theirs, ours) = (sensors(&folder), sensors(&elsewhere));
    let before: Vec<&str> = theirs.lines().take(step as usize + 1).collect();
    assert_eq!(
        ours.lines().take(step as usize + 1).collect::<Vec<_>>(),
        before
    );
    assert_eq!(
        ours.lines().count(),
        201,
        "header and a row a step to step 200"
    );
}
