//! `sensors.csv`: every step's sensor readings, one row per step (an impact peak lasts a few
//! milliseconds, tens of steps, so the series' rows would miss it). Columns `step,time_s,t_star`
//! (`t √(g/H)`), then per sensor `NAME_pa` and `NAME_star` (`p/(ρ0 g H)`); `H` is the scenario's
//! water height ([`crate::scenario::Geometry::water_height_m`]). Each row is flushed as it is
//! written, so whatever stops a run keeps the rows of its finished steps.

use std::io::{BufRead, Seek, Write};
use std::path::Path;

/// The header line for sensors `names`.
pub fn header(names: &[String]) -> String {
    let mut columns = vec!["step".to_string(), "time_s".into(), "t_star".into()];
    for name in names {
        columns.push(format!("{name}_pa"));
        columns.push(format!("{name}_star"));
    }
    columns.join(",")
}

/// What scales a row's dimensionless columns.
#[derive(Clone, Copy, Debug)]
pub struct Scales {
    /// `√(g/H)`, 1/s.
    pub per_s: f64,
    /// `ρ0 g H`, Pa.
    pub pressure_pa: f64,
}

impl Scales {
    /// The scales of a run of `physics` in `geometry`, `H` its water height.
    pub fn of(physics: &crate::scenario::Physics, geometry: &crate::scenario::Geometry) -> Self {
        let g = physics.gravity_m_s2 as f64;
        let h = geometry.water_height_m() as f64;
        Self {
            per_s: (g / h).sqrt(),
            pressure_pa: physics.rest_density_kg_m3 as f64 * g * h,
        }
    }
}

pub struct SensorWriter {
    out: std::io::BufWriter<std::fs::File>,
    scales: Scales,
    line: String,
    /// A resume's cut of the file at its checkpoint's row, made at the first new row (or a
    /// sync): a resume that fails before it leaves the rows after the checkpoint.
    cut_to: Option<u64>,
}

#[derive(Debug, thiserror::Error)]
pub enum SensorsError {
    #[error(transparent)]
    Io(#[from] std::io::Error),
    #[error("it is not the sensors.csv of this run (its columns are not {expected})")]
    Columns { expected: String },
    #[error("line {line} is not a row of sensor readings")]
    Row { line: usize },
    #[error("line {line} holds a value that is not a finite number, which no run writes")]
    NotFinite { line: usize },
    #[error("its rows jump from step {after} to step {next}: rows are missing")]
    Gap { after: u64, next: u64 },
    #[error("it ends at step {last}, before the checkpoint's step {step}: rows are missing")]
    Short { last: u64, step: u64 },
    #[error(
        "it is missing, where the run wrote a row for each of its first {step} steps; restore it to resume this run"
    )]
    Missing { step: u64 },
}

impl SensorWriter {
    /// A new file for sensors `names`.
    pub fn create(path: &Path, names: &[String], scales: Scales) -> std::io::Result<Self> {
        let mut file = std::fs::File::create(path)?;
        writeln!(file, "{}", header(names))?;
        Self::open(file, scales)
    }

    /// How many bytes of a resumed run's file to keep: its header and its rows up to step
    /// `step` (those the checkpoint's state has reached), read line by line whatever its length,
    /// without changing it; `None` for a file that does not exist (a run from before sensors,
    /// or one removed), which the resume creates. The kept rows must be one a step and reach
    /// `step`: the resume writes on from the next, so a missing row would be a gap.
    pub fn kept_bytes(
        path: &Path,
        names: &[String],
        step: u64,
    ) -> Result<Option<u64>, SensorsError> {
        if !path.exists() {
            return Ok(None);
        }
        let expected = header(names);
        let mut reader = std::io::BufReader::new(super::open_regular(path)?);
        let mut line = String::new();
        reader.read_line(&mut line)?;
        if line.trim_end() != expected {
            return Err(SensorsError::Columns { expected });
        }
        let mut keep = line.len() as u64;
        let mut number = 1;
        let mut last = None;
        loop {
            line.clear();
            if reader.read_line(&mut line)? == 0 {
                break;
            }
            number += 1;
            let row_step: u64 = line
                .split(',')
                .next()
                .and_then(|s| s.parse().ok())
                .filter(|_| line.ends_with('\n'))
                .ok_or(SensorsError::Row { line: number })?;
            if row_step > step {
                break;
            }
            if let Some(after) = last.filter(|&after: &u64| row_step != after + 1) {
                return Err(SensorsError::Gap {
                    after,
                    next: row_step,
                });
            }
            last = Some(row_step);
            keep += line.len() as u64;
        }
        match last {
            Some(last) if last < step => Err(SensorsError::Short { last, step }),
            _ => Ok(Some(keep)),
        }
    }

    /// Continues a resumed run's file, cut to the first `keep` bytes of `source` that
    /// [`SensorWriter::kept_bytes`] found (copied there from another folder's file), or
    /// created, where there was none.
    pub fn resume(
        path: &Path,
        names: &[String],
        scales: Scales,
        kept: Option<(std::path::PathBuf, u64)>,
    ) -> std::io::Result<Self> {
        let Some((source, keep)) = kept else {
            return Self::create(path, names, scales);
        };
        if source != path {
            let mut from = std::io::Read::take(super::open_regular(&source)?, keep);
            super::write_atomically(path, |out| std::io::copy(&mut from, out).map(drop))?;
        }
        let file = std::fs::OpenOptions::new().write(true).open(path)?;
        let mut writer = Self::open(file, scales)?;
        writer.cut_to = Some(keep);
        Ok(writer)
    }

    /// Makes a resume's cut, once, before anything is written after it.
    fn cut_if_due(&mut self) -> std::io::Result<()> {
        if let Some(keep) = self.cut_to.take() {
            self.out.flush()?;
            let file = self.out.get_mut();
            file.set_len(keep)?;
            file.seek(std::io::SeekFrom::End(0))?;
        }
        Ok(())
    }

    fn open(mut file: std::fs::File, scales: Scales) -> std::io::Result<Self> {
        file.seek(std::io::SeekFrom::End(0))?;
        Ok(Self {
            out: std::io::BufWriter::new(file),
            scales,
            line: String::new(),
            cut_to: None,
        })
    }

    /// The row of step `step`, ended at `time_s`, with readings `pressures_pa`.
    pub fn row(&mut self, step: u64, time_s: f64, pressures_pa: &[f64]) -> std::io::Result<()> {
        use std::fmt::Write as _;
        let line = &mut self.line;
        line.clear();
        let _ = write!(line, "{step},{time_s},{}", time_s * self.scales.per_s);
        for p in pressures_pa {
            let _ = write!(line, ",{p},{}", p / self.scales.pressure_pa);
        }
        line.push('\n');
        self.cut_if_due()?;
        self.out.write_all(self.line.as_bytes())?;
        self.out.flush()
    }

    /// Puts the rows written so far on the disk: a checkpoint that counts them follows.
    pub fn sync(&mut self) -> std::io::Result<()> {
        self.cut_if_due()?;
        self.out.flush()?;
        self.out.get_ref().sync_data()
    }
}

/// Reads a sensors.csv whole (at most `limit_bytes`): the sensor names, and per row the time
/// `t_star` and each sensor's `p/(ρ0 g H)`.
pub fn read_star(path: &Path, limit_bytes: u64) -> Result<Sensors, SensorsError> {
    let bytes = super::read_bounded(path, limit_bytes)?;
    let text = String::from_utf8_lossy(&bytes);
    let mut lines = text.lines();
    let head: Vec<&str> = lines.next().unwrap_or_default().split(',').collect();
    let names: Vec<String> = head
        .iter()
        .skip(3)
        .step_by(2)
        .filter_map(|c| c.strip_suffix("_pa"))
        .map(str::to_string)
        .collect();
    if head.len() < 3
        || head[..3] != ["step", "time_s", "t_star"]
        || head.len() != 3 + 2 * names.len()
    {
        return Err(SensorsError::Columns {
            expected: "step,time_s,t_star, then NAME_pa,NAME_star per sensor".into(),
        });
    }
    let mut rows = Vec::new();
    for (i, line) in lines.enumerate() {
        if super::holds_non_finite(line.split(',')) {
            return Err(SensorsError::NotFinite { line: i + 2 });
        }
        let values: Option<Vec<f64>> = line.split(',').map(|v| v.parse().ok()).collect();
        match values {
            Some(v) if v.len() == head.len() => {
                rows.push((v[2], v[4..].iter().step_by(2).copied().collect()));
            }
            _ => return Err(SensorsError::Row { line: i + 2 }),
        }
    }
    Ok(Sensors { names, rows })
}

/// A sensors.csv as [`read_star`] reads it.
#[derive(Clone, Debug, PartialEq)]
pub struct Sensors {
    pub names: Vec<String>,
    /// `(t_star, [p_star per sensor])`.
    pub rows: Vec<(f64, Vec<f64>)>,
}

#[cfg(test)]
mod test {
    use super::*;

    #[test]
    fn a_resume_cuts_the_file_at_its_first_row_not_before() {
        let d = tempfile::tempdir().unwrap();
        let path = d.path().join("sensors.csv");
        let names = vec!["S1".to_string()];
        let scales = Scales {
            per_s: 1.0,
            pressure_pa: 1.0,
        };
        let mut w = SensorWriter::create(&path, &names, scales).unwrap();
        for step in 1..=4 {
            w.row(step, step as f64, &[10.0 * step as f64]).unwrap();
        }
        drop(w);
        let whole = std::fs::read(&path).unwrap();
        let keep = SensorWriter::kept_bytes(&path, &names, 2).unwrap().unwrap();
        // Opened to resume from step 2: rows 3 and 4 stay until the resumed run writes.
        let mut w =
            SensorWriter::resume(&path, &names, scales, Some((path.clone(), keep))).unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), whole);
        w.row(3, 3.0, &[31.0]).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        let steps: Vec<&str> = text.lines().skip(1).map(|l| &l[..1]).collect();
        assert_eq!(steps, ["1", "2", "3"], "{text}");
        assert!(text.contains(",31,"), "{text}");
    }
}
