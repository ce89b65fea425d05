//! The first impact's peaks of several runs against their resolution `H/Δx`, one panel per
//! sensor, beside the reference runs' peaks and Lobovský's band: whether a peak converges.

use super::pressure::read_sensors;
use super::{PlotError, legend, lobovsky_band};
use crate::impact::{self, Reference};
use crate::io::run_info::RunInfo;
use plotters::prelude::*;
use std::path::{Path, PathBuf};

/// One run's peaks: its solver, `H/Δx`, and each reading's first-impact peak.
pub struct RunPeaks {
    pub run: PathBuf,
    pub solver: String,
    pub h_over_dx: f64,
    pub peaks: Vec<(String, f64)>,
}

/// Each run's peaks, sampled every `1 / rate_per_t_star` in `T` ([`impact::figures`]).
pub fn run_peaks(run_dirs: &[PathBuf], rate_per_t_star: f64) -> Result<Vec<RunPeaks>, PlotError> {
    run_dirs
        .iter()
        .map(|dir| {
            let path = dir.join(crate::runner::RUN_JSON);
            let info = RunInfo::read(&path).map_err(|source| PlotError::RunInfo {
                path: path.clone(),
                source,
            })?;
            let sensors = read_sensors(dir)?;
            // √(g/H) per second gives the water height H the readings are scaled by.
            let h_m = info.gravity_m_s2 as f64 / (sensors.per_s * sensors.per_s);
            let peaks = sensors
                .names
                .iter()
                .enumerate()
                .filter_map(|(k, name)| {
                    let trace: impact::Trace = sensors.rows.iter().map(|r| (r.0, r.1[k])).collect();
                    let f = impact::figures(&impact::sample(&trace, rate_per_t_star))?;
                    Some((name.clone(), f.peak))
                })
                .collect();
            Ok(RunPeaks {
                run: dir.clone(),
                solver: info.solver.kind.name().to_string(),
                h_over_dx: h_m / info.spacing_m as f64,
                peaks,
            })
        })
        .collect()
}

const COLOURS: [RGBColor; 6] = [BLUE, RED, GREEN, MAGENTA, CYAN, BLACK];

/// The sensors the runs read (a panel each) and the lines drawn in every panel: each solver's
/// load and probe, in the order the runs first give them.
fn sensors_and_lines(runs: &[RunPeaks]) -> (Vec<String>, Vec<(String, String)>) {
    let mut sensors: Vec<String> = Vec::new();
    for r in runs {
        for (name, _) in &r.peaks {
            if !name.ends_with("_probe") && !sensors.contains(name) {
                sensors.push(name.clone());
            }
        }
    }
    let mut lines: Vec<(String, String)> = Vec::new();
    for r in runs {
        for (name, _) in &r.peaks {
            let kind = if name.ends_with("_probe") {
                "probe"
            } else {
                "load"
            };
            let line = (r.solver.clone(), kind.to_string());
            if !lines.contains(&line) {
                lines.push(line);
            }
        }
    }
    (sensors, lines)
}

/// Each reference's first-impact peak per sensor.
fn reference_peaks(references: &[(String, Reference)]) -> Vec<(String, Vec<(String, f64)>)> {
    references
        .iter()
        .map(|(label, r)| {
            let peaks = r
                .names
                .iter()
                .zip(&r.traces)
                .filter_map(|(n, t)| Some((n.clone(), impact::figures(t)?.peak)))
                .collect();
            (label.clone(), peaks)
        })
        .collect()
}

/// What every sensor's panel draws from: the runs, their lines (solver, reading), the
/// references' peaks, the x axis's range of `H/Δx`.
struct PeakFigure<'a> {
    runs: &'a [RunPeaks],
    lines: &'a [(String, String)],
    reference_peaks: &'a [(String, Vec<(String, f64)>)],
    x_range: (f64, f64),
}

impl PeakFigure<'_> {
    /// `sensor`'s panel: Lobovský's band, the references' peaks, a line per solver and reading.
    fn panel(
        &self,
        area: &DrawingArea<SVGBackend<'_>, plotters::coord::Shift>,
        sensor: &str,
    ) -> Result<(), Box<dyn std::error::Error>> {
        let (runs, lines, reference_peaks) = (self.runs, self.lines, self.reference_peaks);
        let (low, high) = self.x_range;
        let probe = format!("{sensor}_probe");
        let band = lobovsky_band(sensor);
        let of =
            |r: &RunPeaks, name: &str| r.peaks.iter().find(|(n, _)| n == name).map(|(_, p)| *p);
        let top = runs
            .iter()
            .flat_map(|r| [of(r, sensor), of(r, &probe)])
            .flatten()
            .chain(band.map(|b| b.2))
            .chain(
                reference_peaks
                    .iter()
                    .flat_map(|(_, p)| p.iter().filter(|(n, _)| n == sensor).map(|(_, v)| *v)),
            )
            .fold(0.5, f64::max)
            * 1.15;
        let mut chart = ChartBuilder::on(area)
            .caption(
                format!("sensor {sensor}: first impact's peak"),
                ("sans-serif", 18),
            )
            .margin(10)
            .x_label_area_size(36)
            .y_label_area_size(52)
            .build_cartesian_2d((low..high).log_scale(), 0.0..top)?;
        chart
            .configure_mesh()
            .x_desc("H / Δx")
            .y_desc("p / (ρ0 g H)")
            .draw()?;
        if let Some((median, p2_5, p97_5)) = band {
            chart
                .draw_series(std::iter::once(Rectangle::new(
                    [(low, p2_5), (high, p97_5)],
                    RED.mix(0.15).filled(),
                )))?
                .label(format!("Lobovský et al. 2014: {median} (2.5–97.5%)"))
                .legend(|(x, y)| {
                    Rectangle::new([(x, y - 5), (x + 20, y + 5)], RED.mix(0.15).filled())
                });
        }
        for (i, (label, peaks)) in reference_peaks.iter().enumerate() {
            let Some((_, value)) = peaks.iter().find(|(n, _)| n == sensor) else {
                continue;
            };
            let colour = COLOURS[(i + 3) % COLOURS.len()];
            chart
                .draw_series(DashedLineSeries::new(
                    [(low, *value), (high, *value)],
                    6,
                    4,
                    colour.stroke_width(2),
                ))?
                .label(format!("{label}: {value:.2}"))
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(2))
                });
        }
        for (i, (solver, kind)) in lines.iter().enumerate() {
            let name = if kind == "probe" { &probe } else { sensor };
            let points: Vec<(f64, f64)> = runs
                .iter()
                .filter(|r| &r.solver == solver)
                .filter_map(|r| Some((r.h_over_dx, of(r, name)?)))
                .collect();
            if points.is_empty() {
                continue;
            }
            let colour = COLOURS[i % COLOURS.len()];
            let label = format!("sph2d {solver}, {kind}");
            super::line_with_markers(&mut chart, points, colour, label)?;
        }
        legend(&mut chart, SeriesLabelPosition::UpperRight)?;
        Ok(())
    }
}

/// Draws `runs`' peaks against `H/Δx` into `output`, a panel per sensor: a line for each solver
/// and reading (load, probe), the `references`' peaks (named) as dashed lines, Lobovský's band.
pub fn plot_peaks(
    runs: &[RunPeaks],
    references: &[(String, Reference)],
    output: &Path,
) -> Result<(), PlotError> {
    let (sensors, lines) = sensors_and_lines(runs);
    let reference_peaks = reference_peaks(references);
    let resolutions = runs.iter().map(|r| r.h_over_dx);
    let low = resolutions.clone().fold(f64::INFINITY, f64::min).max(1.0) / 1.5;
    let high = resolutions.fold(0.0, f64::max).max(low * 2.0) * 1.5;
    let draw = || -> Result<(), Box<dyn std::error::Error>> {
        let n = sensors.len().max(1);
        let root = SVGBackend::new(output, (800, 260 * n as u32)).into_drawing_area();
        root.fill(&WHITE)?;
        let figure = PeakFigure {
            runs,
            lines: &lines,
            reference_peaks: &reference_peaks,
            x_range: (low, high),
        };
        for (sensor, area) in sensors.iter().zip(root.split_evenly((n, 1))) {
            figure.panel(&area, sensor)?;
        }
        root.present()?;
        Ok(())
    };
    draw().map_err(|source| PlotError::Draw {
        path: output.to_owned(),
        source,
    })
}
