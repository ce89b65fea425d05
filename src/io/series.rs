//! `series.csv`: one row per output time, flushed as it is written, so that whatever stops a run
//! keeps the rows up to the last finished step.

use crate::diagnostics::Diagnostics;
use serde::{Deserialize, Serialize};
use std::io::Write;
use std::path::Path;

/// One row; the field names are the columns, in order. The first seven are the documented
/// interface; the rest are extras.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SeriesRow {
    pub step: u64,
    pub time_s: f64,
    pub dt_s: f32,
    pub front_x_m: f32,
    pub kinetic_energy_j: f64,
    pub max_density_error: f32,
    pub mean_density_error: f32,
    pub max_speed_m_s: f32,
    pub momentum_x_kg_m_s: f64,
    pub momentum_y_kg_m_s: f64,
    pub outside_particles: usize,
    pub wall_contacts: u64,
    /// DFSPH's iterations in the row's step (0 under WCSPH).
    pub density_iterations: u32,
    pub divergence_iterations: u32,
}

impl SeriesRow {
    /// The row of a step of `dt_s` that ended at `step` and `time_s`, with the measurements `d`
    /// and its solves' `(density, divergence)` iterations.
    pub fn new(
        step: u64,
        time_s: f64,
        dt_s: f32,
        d: &Diagnostics,
        (density_iterations, divergence_iterations): (u32, u32),
    ) -> Self {
        Self {
            step,
            time_s,
            dt_s,
            front_x_m: d.front_x_m,
            kinetic_energy_j: d.kinetic_energy_j,
            max_density_error: d.max_density_error,
            mean_density_error: d.mean_density_error,
            max_speed_m_s: d.max_speed_m_s,
            momentum_x_kg_m_s: d.momentum_kg_m_s.x,
            momentum_y_kg_m_s: d.momentum_kg_m_s.y,
            outside_particles: d.outside,
            wall_contacts: d.wall_contacts,
            density_iterations,
            divergence_iterations,
        }
    }
}

/// The header line [`SeriesWriter`] writes.
pub fn header() -> String {
    let mut w = csv::Writer::from_writer(Vec::new());
    let _ = w.serialize(SeriesRow::new(0, 0.0, 0.0, &Diagnostics::default(), (0, 0)));
    let bytes = w.into_inner().unwrap_or_default();
    let text = String::from_utf8_lossy(&bytes);
    text.lines().next().unwrap_or_default().to_string()
}

#[derive(Debug, thiserror::Error)]
pub enum SeriesError {
    #[error(transparent)]
    Io(#[from] std::io::Error),
    #[error("it is not an sph2d series.csv of this version")]
    Format(#[from] csv::Error),
    #[error("line {line} holds a value that is not a finite number, which no run writes")]
    NotFinite { line: usize },
    #[error(
        "it holds {held} rows up to the checkpoint's step {step}, where the run wrote {expected}: rows are missing (deleted, cut or edited); restore it, or {}",
        match whole {
            Some(path) => format!("resume from {}, whose rows it still holds", path.display()),
            None => "start the run again: no checkpoint of it is older than the rows lost".into(),
        }
    )]
    Missing {
        held: u64,
        expected: u64,
        step: u64,
        /// The newest of the run's older checkpoints whose rows the series still holds.
        whole: Option<std::path::PathBuf>,
    },
}

/// The longest series.csv read: a run writes a few hundred rows of a few hundred bytes.
const SERIES_BYTES: u64 = 64 << 20;

/// Reads every row of a series (a file longer than [`SERIES_BYTES`] is refused).
pub fn read(path: &Path) -> Result<Vec<SeriesRow>, SeriesError> {
    let mut bytes = super::read_bounded(path, SERIES_BYTES)?;
    // A last line without its newline is a row cut short (a full disk, a kill mid-write): not a
    // row, and not kept.
    let whole = bytes.iter().rposition(|&b| b == b'\n').map_or(0, |i| i + 1);
    bytes.truncate(whole);
    let mut reader = csv::Reader::from_reader(bytes.as_slice());
    if reader.headers()?.iter().collect::<Vec<_>>().join(",") != header() {
        return Err(SeriesError::Io(std::io::Error::other(
            "it is not an sph2d series.csv of this version (its columns differ)",
        )));
    }
    let headers = reader.headers()?.clone();
    let mut rows = Vec::new();
    for (i, record) in reader.records().enumerate() {
        let record = record?;
        if super::holds_non_finite(record.iter()) {
            return Err(SeriesError::NotFinite { line: i + 2 });
        }
        rows.push(record.deserialize(Some(&headers))?);
    }
    Ok(rows)
}

pub struct SeriesWriter {
    path: std::path::PathBuf,
    /// A resume's rows up to its checkpoint, which replace the file at the first new row (or a
    /// sync): a resume that fails before it leaves the earlier rows, and those after the
    /// checkpoint, where they were.
    before: Option<Vec<SeriesRow>>,
    out: Option<csv::Writer<std::fs::File>>,
}

impl SeriesWriter {
    pub fn create(path: &Path) -> std::io::Result<Self> {
        let mut out = std::io::BufWriter::new(std::fs::File::create(path)?);
        writeln!(out, "{}", header())?;
        out.flush()?;
        Ok(Self {
            path: path.to_owned(),
            before: None,
            out: Some(Self::append(path)?),
        })
    }

    fn append(path: &Path) -> std::io::Result<csv::Writer<std::fs::File>> {
        let file = std::fs::OpenOptions::new().append(true).open(path)?;
        Ok(csv::WriterBuilder::new()
            .has_headers(false)
            .from_writer(file))
    }

    /// Replaces the series with `rows` (those up to a checkpoint's step, when a run resumes)
    /// and continues it: at its first row.
    pub fn rewrite(path: &Path, rows: &[SeriesRow]) -> std::io::Result<Self> {
        Ok(Self {
            path: path.to_owned(),
            before: Some(rows.to_vec()),
            out: None,
        })
    }

    /// The writer, the rows before it written first.
    fn out(&mut self) -> std::io::Result<&mut csv::Writer<std::fs::File>> {
        if let Some(rows) = self.before.take() {
            super::write_atomically(&self.path, |out| {
                let mut w = csv::Writer::from_writer(out);
                if rows.is_empty() {
                    w.write_record(header().split(','))?;
                }
                rows.iter().try_for_each(|r| w.serialize(r))?;
                w.flush()
            })?;
        }
        if self.out.is_none() {
            self.out = Some(Self::append(&self.path)?);
        }
        Ok(self.out.as_mut().expect("opened above"))
    }

    pub fn row(&mut self, row: &SeriesRow) -> std::io::Result<()> {
        let out = self.out()?;
        out.serialize(row)?;
        out.flush()
    }

    /// Puts the rows written so far on the disk: a checkpoint that counts them follows.
    pub fn sync(&mut self) -> std::io::Result<()> {
        let out = self.out()?;
        out.flush()?;
        out.get_ref().sync_data()
    }
}

#[cfg(test)]
mod test {
    use super::*;

    #[test]
    fn a_resume_replaces_the_series_at_its_first_row_not_before() {
        let d = tempfile::tempdir().unwrap();
        let path = d.path().join("series.csv");
        let row = |step: u64| SeriesRow {
            step,
            time_s: step as f64,
            dt_s: 1.0,
            front_x_m: 0.0,
            kinetic_energy_j: 0.0,
            max_density_error: 0.0,
            mean_density_error: 0.0,
            max_speed_m_s: 0.0,
            momentum_x_kg_m_s: 0.0,
            momentum_y_kg_m_s: 0.0,
            outside_particles: 0,
            wall_contacts: 0,
            density_iterations: 0,
            divergence_iterations: 0,
        };
        let mut w = SeriesWriter::create(&path).unwrap();
        for step in 0..=4 {
            w.row(&row(step)).unwrap();
        }
        drop(w);
        let whole = std::fs::read(&path).unwrap();
        let before: Vec<SeriesRow> = read(&path).unwrap()[..3].to_vec();
        let mut w = SeriesWriter::rewrite(&path, &before).unwrap();
        assert_eq!(
            std::fs::read(&path).unwrap(),
            whole,
            "untouched until a row"
        );
        w.row(&row(3)).unwrap();
        let steps: Vec<u64> = read(&path).unwrap().iter().map(|r| r.step).collect();
        assert_eq!(steps, [0, 1, 2, 3]);
    }
}
