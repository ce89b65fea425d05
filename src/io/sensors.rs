//! `sensors.csv`: every step's sensor readings, one row per step (an impact peak lasts a few
//! milliseconds, tens of steps, so the series' rows would miss it). Columns `step,time_s,t_star`
//! (`t √(g/H)`), then per sensor `NAME_pa` and `NAME_star` (`p/(ρ0 g H)`); `H` is the scenario's
//! water height ([`crate::scenario::Geometry::water_height_m`]). Each row is flushed as it is
//! written, so whatever stops a run keeps the rows of its finished steps.
//!
//! `sensors_sampled.csv` holds the same readings at fixed sample times `k / rate` (Lobovský's
//! acquisition rate unless told otherwise), each interpolated linearly between the steps around
//! it, so that a peak read from it does not depend on the time step: columns `time_s,t_star`, then
//! the same per reading. It is a function of sensors.csv's rows alone, so a resume writes it anew
//! from the rows it keeps and continues it to the same bytes.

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

/// Lobovský et al. 2014's acquisition rate (§2.3: 20 kHz), the sampler's unless told otherwise.
pub const DEFAULT_SAMPLE_HZ: f64 = 20_000.0;

/// Readings at the sample times `k / rate_hz`, each interpolated linearly between the two
/// readings around it; from the first reading's time on.
#[derive(Clone, Debug)]
pub struct Sampler {
    rate_hz: f64,
    /// The next sample's `k`.
    next: u64,
    last: Option<(f64, Vec<f64>)>,
}

impl Sampler {
    pub fn new(rate_hz: f64) -> Self {
        Self {
            rate_hz,
            next: 0,
            last: None,
        }
    }

    /// Takes the readings at `time_s` (after those before), and calls `sample(t, readings)` for
    /// each sample time since the last.
    pub fn push(&mut self, time_s: f64, readings: &[f64], mut sample: impl FnMut(f64, &[f64])) {
        let at = |k: u64| k as f64 / self.rate_hz;
        let mut values = vec![0.0; readings.len()];
        match &self.last {
            None => {
                self.next = (time_s * self.rate_hz).ceil() as u64;
                if at(self.next) <= time_s {
                    sample(at(self.next), readings);
                    self.next += 1;
                }
            }
            Some((t0, r0)) => {
                while at(self.next) <= time_s {
                    let t = at(self.next);
                    let f = (t - t0) / (time_s - t0);
                    for ((v, a), b) in values.iter_mut().zip(r0).zip(readings) {
                        *v = a + f * (b - a);
                    }
                    sample(t, &values);
                    self.next += 1;
                }
            }
        }
        self.last = Some((time_s, readings.to_vec()));
    }
}

/// The header of sensors_sampled.csv for readings `names`.
fn sampled_header(names: &[String]) -> String {
    header(names)
        .strip_prefix("step,")
        .unwrap_or_default()
        .to_string()
}

/// `,p,p*` for each reading of `pressures_pa`, after `start`.
fn write_row(line: &mut String, start: std::fmt::Arguments, pressures_pa: &[f64], scale_pa: f64) {
    use std::fmt::Write as _;
    line.clear();
    let _ = line.write_fmt(start);
    for p in pressures_pa {
        let _ = write!(line, ",{p},{}", p / scale_pa);
    }
    line.push('\n');
}

/// sensors_sampled.csv as it is written: the file and its sampler.
struct SampledWriter {
    out: std::io::BufWriter<std::fs::File>,
    sampler: Sampler,
    line: String,
}

impl SampledWriter {
    fn create(path: &Path, names: &[String], rate_hz: f64) -> std::io::Result<Self> {
        let mut file = std::fs::File::create(path)?;
        writeln!(file, "{}", sampled_header(names))?;
        Ok(Self {
            out: std::io::BufWriter::new(file),
            sampler: Sampler::new(rate_hz),
            line: String::new(),
        })
    }

    fn push(&mut self, time_s: f64, pressures_pa: &[f64], scales: Scales) -> std::io::Result<()> {
        let (out, line) = (&mut self.out, &mut self.line);
        let mut result = Ok(());
        self.sampler.push(time_s, pressures_pa, |t, values| {
            if result.is_ok() {
                let start = format_args!("{t},{}", t * scales.per_s);
                write_row(line, start, values, scales.pressure_pa);
                result = out.write_all(line.as_bytes());
            }
        });
        result
    }
}

pub struct SensorWriter {
    files: SensorFiles,
    out: std::io::BufWriter<std::fs::File>,
    /// Written from the first row on (a resume's, after its cut).
    sampled: Option<SampledWriter>,
    names: Vec<String>,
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

/// Where a run's sensor files go: sensors.csv, sensors_sampled.csv and its rate.
#[derive(Clone, Debug)]
pub struct SensorFiles {
    pub path: std::path::PathBuf,
    pub sampled: std::path::PathBuf,
    pub sample_hz: f64,
}

impl SensorWriter {
    /// New files for readings `names`.
    pub fn create(files: &SensorFiles, names: &[String], scales: Scales) -> std::io::Result<Self> {
        let mut file = std::fs::File::create(&files.path)?;
        writeln!(file, "{}", header(names))?;
        let mut writer = Self::open(file, files, names, scales)?;
        writer.sampled = Some(SampledWriter::create(
            &files.sampled,
            names,
            files.sample_hz,
        )?);
        Ok(writer)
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
        files: &SensorFiles,
        names: &[String],
        scales: Scales,
        kept: Option<(std::path::PathBuf, u64)>,
    ) -> std::io::Result<Self> {
        let Some((source, keep)) = kept else {
            return Self::create(files, names, scales);
        };
        let path = &files.path;
        if source != *path {
            let mut from = std::io::Read::take(super::open_regular(&source)?, keep);
            super::write_atomically(path, |out| std::io::copy(&mut from, out).map(drop))?;
        }
        let file = std::fs::OpenOptions::new().write(true).open(path)?;
        let mut writer = Self::open(file, files, names, scales)?;
        writer.cut_to = Some(keep);
        Ok(writer)
    }

    /// Makes a resume's cut, once, before anything is written after it, and writes the sampled
    /// file anew from the rows kept.
    fn cut_if_due(&mut self) -> std::io::Result<()> {
        let Some(keep) = self.cut_to.take() else {
            return Ok(());
        };
        self.out.flush()?;
        let file = self.out.get_mut();
        file.set_len(keep)?;
        file.seek(std::io::SeekFrom::End(0))?;
        let files = &self.files;
        let sampled = self.sampled.insert(SampledWriter::create(
            &files.sampled,
            &self.names,
            files.sample_hz,
        )?);
        let mut reader = std::io::BufReader::new(super::open_regular(&files.path)?);
        let mut line = String::new();
        reader.read_line(&mut line)?;
        let mut values = Vec::with_capacity(self.names.len());
        loop {
            line.clear();
            if reader.read_line(&mut line)? == 0 {
                break;
            }
            // `step,time_s,t_star`, then `p,p*` per reading: kept_bytes checked the rows.
            let fields: Vec<&str> = line.trim_end().split(',').collect();
            let number = |s: &str| {
                s.parse::<f64>()
                    .map_err(|e| std::io::Error::new(std::io::ErrorKind::InvalidData, e))
            };
            let time_s = number(fields.get(1).copied().unwrap_or_default())?;
            values.clear();
            for p in fields.iter().skip(3).step_by(2) {
                values.push(number(p)?);
            }
            sampled.push(time_s, &values, self.scales)?;
        }
        Ok(())
    }

    fn open(
        mut file: std::fs::File,
        files: &SensorFiles,
        names: &[String],
        scales: Scales,
    ) -> std::io::Result<Self> {
        file.seek(std::io::SeekFrom::End(0))?;
        Ok(Self {
            files: files.clone(),
            out: std::io::BufWriter::new(file),
            sampled: None,
            names: names.to_vec(),
            scales,
            line: String::new(),
            cut_to: None,
        })
    }

    /// The row of step `step`, ended at `time_s`, with readings `pressures_pa`, and the samples
    /// since the last.
    pub fn row(&mut self, step: u64, time_s: f64, pressures_pa: &[f64]) -> std::io::Result<()> {
        let start = format_args!("{step},{time_s},{}", time_s * self.scales.per_s);
        write_row(&mut self.line, start, pressures_pa, self.scales.pressure_pa);
        self.cut_if_due()?;
        self.out.write_all(self.line.as_bytes())?;
        self.out.flush()?;
        if let Some(sampled) = &mut self.sampled {
            sampled.push(time_s, pressures_pa, self.scales)?;
            sampled.out.flush()?;
        }
        Ok(())
    }

    /// Puts the rows written so far on the disk: a checkpoint that counts them follows.
    pub fn sync(&mut self) -> std::io::Result<()> {
        self.cut_if_due()?;
        self.out.flush()?;
        self.out.get_ref().sync_data()?;
        match &mut self.sampled {
            Some(sampled) => sampled.out.flush(),
            None => Ok(()),
        }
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
    let mut per_s = None;
    for (i, line) in lines.enumerate() {
        if super::holds_non_finite(line.split(',')) {
            return Err(SensorsError::NotFinite { line: i + 2 });
        }
        let values: Option<Vec<f64>> = line.split(',').map(|v| v.parse().ok()).collect();
        match values {
            Some(v) if v.len() == head.len() => {
                if v[1] > 0.0 {
                    per_s = Some(v[2] / v[1]);
                }
                rows.push((v[2], v[4..].iter().step_by(2).copied().collect()));
            }
            _ => return Err(SensorsError::Row { line: i + 2 }),
        }
    }
    Ok(Sensors {
        names,
        rows,
        per_s: per_s.unwrap_or(1.0),
    })
}

/// A sensors.csv as [`read_star`] reads it.
#[derive(Clone, Debug, PartialEq)]
pub struct Sensors {
    pub names: Vec<String>,
    /// `(t_star, [p_star per sensor])`.
    pub rows: Vec<(f64, Vec<f64>)>,
    /// `√(g/H)`, `T` per second (1 for a file of no row past t = 0).
    pub per_s: f64,
}

#[cfg(test)]
mod test {
    use super::*;

    fn files(dir: &Path) -> SensorFiles {
        SensorFiles {
            path: dir.join("sensors.csv"),
            sampled: dir.join("sensors_sampled.csv"),
            sample_hz: 2.0,
        }
    }

    #[test]
    fn a_resume_cuts_the_file_at_its_first_row_not_before_and_samples_on_to_the_same_bytes() {
        let d = tempfile::tempdir().unwrap();
        let files = files(d.path());
        let path = files.path.clone();
        let names = vec!["S1".to_string()];
        let scales = Scales {
            per_s: 1.0,
            pressure_pa: 1.0,
        };
        let mut w = SensorWriter::create(&files, &names, scales).unwrap();
        for step in 1..=4 {
            w.row(step, step as f64, &[10.0 * step as f64]).unwrap();
        }
        drop(w);
        let whole = std::fs::read(&path).unwrap();
        let sampled = std::fs::read_to_string(&files.sampled).unwrap();
        let keep = SensorWriter::kept_bytes(&path, &names, 2).unwrap().unwrap();
        // Opened to resume from step 2: rows 3 and 4, and their samples, stay until the
        // resumed run writes.
        let mut w =
            SensorWriter::resume(&files, &names, scales, Some((path.clone(), keep))).unwrap();
        assert_eq!(std::fs::read(&path).unwrap(), whole);
        assert_eq!(std::fs::read_to_string(&files.sampled).unwrap(), sampled);
        w.row(3, 3.0, &[30.0]).unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        let steps: Vec<&str> = text.lines().skip(1).map(|l| &l[..1]).collect();
        assert_eq!(steps, ["1", "2", "3"], "{text}");
        w.row(4, 4.0, &[40.0]).unwrap();
        drop(w);
        assert_eq!(std::fs::read(&path).unwrap(), whole);
        assert_eq!(std::fs::read_to_string(&files.sampled).unwrap(), sampled);
    }

    #[test]
    fn samples_interpolate_between_the_steps_around_them_from_the_first_reading_on() {
        let mut sampler = Sampler::new(4.0);
        let mut samples = Vec::new();
        // Readings at 0.1 s and 0.6 s, then 0.75 s: samples every 0.25 s from 0.25 s.
        for (t, p) in [(0.1, 0.0), (0.6, 10.0), (0.75, 40.0)] {
            sampler.push(t, &[p, -p], |t, v| samples.push((t, v.to_vec())));
        }
        let expected = [(0.25, 3.0), (0.5, 8.0), (0.75, 40.0)];
        assert_eq!(samples.len(), expected.len(), "{samples:?}");
        for ((t, v), (te, pe)) in samples.iter().zip(expected) {
            assert_eq!(*t, te);
            assert!(
                (v[0] - pe).abs() < 1e-12 && (v[1] + pe).abs() < 1e-12,
                "{t}: {v:?}"
            );
        }
        // A reading on a sample time is that sample.
        let mut sampler = Sampler::new(4.0);
        let mut first = None;
        sampler.push(0.5, &[7.0], |t, v| first = Some((t, v[0])));
        assert_eq!(first, Some((0.5, 7.0)));
    }
}
