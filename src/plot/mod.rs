//! Figures as SVG: a dam-break run's front against the experiments, in their dimensionless
//! units, a run's wall pressure sensors against Lobovský's, and a bench sweep's throughput and
//! speed-up.

mod peaks;

pub use peaks::{RunPeaks, plot_peaks, run_peaks};

use crate::bench::Row;
use crate::io::run_info::RunInfo;
use plotters::prelude::*;
use std::path::{Path, PathBuf};

const EXPERIMENTS: &str = include_str!("../../data/dam_break_front.csv");

/// One point of `data/dam_break_front.csv`.
#[derive(serde::Deserialize)]
struct ExperimentPoint {
    source: String,
    #[serde(rename = "T")]
    t: f64,
    #[serde(rename = "Z")]
    z: f64,
}

/// `(T, Z)` points of one experiment's series in `data/dam_break_front.csv`.
fn experiment(source: &str) -> Vec<(f64, f64)> {
    csv::ReaderBuilder::new()
        .comment(Some(b'#'))
        .from_reader(EXPERIMENTS.as_bytes())
        .deserialize::<ExperimentPoint>()
        .filter_map(Result::ok)
        .filter(|p| p.source == source)
        .map(|p| (p.t, p.z))
        .collect()
}

/// Why a figure could not be made.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    #[error("cannot read {path}")]
    RunInfo {
        path: PathBuf,
        #[source]
        source: crate::io::run_info::RunInfoError,
    },
    #[error("cannot read {path}")]
    Series {
        path: PathBuf,
        #[source]
        source: crate::io::series::SeriesError,
    },
    #[error(
        "{path} is a run of the {scenario} scenario; plot-front draws a dam-break run's front against the dam-break experiments"
    )]
    NotADamBreak { path: PathBuf, scenario: String },
    #[error("cannot read {path}")]
    Sensors {
        path: PathBuf,
        #[source]
        source: crate::io::sensors::SensorsError,
    },
    #[error("cannot read the reference {path}")]
    Reference {
        path: PathBuf,
        #[source]
        source: crate::impact::ReferenceError,
    },
    #[error("{path} has no sensor's columns")]
    NoSensors { path: PathBuf },
    #[error("cannot draw {path}")]
    Draw {
        path: PathBuf,
        #[source]
        source: Box<dyn std::error::Error>,
    },
}

/// `(T, Z)` of a run: `t √(2g/L)` against `x_front / L`.
fn simulated(run_dir: &Path) -> Result<Vec<(f64, f64)>, PlotError> {
    let path = run_dir.join("run.json");
    let info = RunInfo::read(&path).map_err(|source| PlotError::RunInfo {
        path: path.clone(),
        source,
    })?;
    let dam_break = crate::scenario::ScenarioKind::DamBreak.name();
    if info.scenario != dam_break {
        return Err(PlotError::NotADamBreak {
            path,
            scenario: info.scenario,
        });
    }
    let (l, g) = (info.column_width_m as f64, info.gravity_m_s2 as f64);
    let path = run_dir.join("series.csv");
    let rows =
        crate::io::series::read(&path).map_err(|source| PlotError::Series { path, source })?;
    Ok(rows
        .iter()
        .map(|r| (r.time_s * (2.0 * g / l).sqrt(), r.front_x_m as f64 / l))
        .collect())
}

/// Draws the fronts of the runs in `run_dirs` beside the experiments into `output`: one run is
/// "sph2d", several are named by their folders.
pub fn plot_front(run_dirs: &[PathBuf], output: &Path) -> Result<(), PlotError> {
    let runs = run_dirs
        .iter()
        .map(|dir| {
            let name = match run_dirs {
                [_] => "sph2d".to_string(),
                _ => dir
                    .file_name()
                    .unwrap_or(dir.as_os_str())
                    .to_string_lossy()
                    .into_owned(),
            };
            Ok((name, simulated(dir)?))
        })
        .collect::<Result<Vec<_>, PlotError>>()?;
    let ko = experiment("ko");
    let mm = experiment("mm");
    let draw = || -> Result<(), Box<dyn std::error::Error>> {
        let root = SVGBackend::new(output, (800, 560)).into_drawing_area();
        root.fill(&WHITE)?;
        let mut chart = ChartBuilder::on(&root)
            .caption("Dam break: surge front", ("sans-serif", 22))
            .margin(16)
            .x_label_area_size(44)
            .y_label_area_size(52)
            .build_cartesian_2d(0.0..3.5f64, 0.8..4.2f64)?;
        chart
            .configure_mesh()
            .x_desc("T = t √(2g/L)")
            .y_desc("Z = x_front / L")
            .draw()?;
        for (i, (name, ours)) in runs.iter().enumerate() {
            let colour = if runs.len() == 1 {
                BLUE.to_rgba()
            } else {
                Palette99::pick(i).to_rgba()
            };
            chart
                .draw_series(LineSeries::new(
                    ours.iter().copied().filter(|(t, _)| *t <= 3.5),
                    colour.stroke_width(2),
                ))?
                .label(name.as_str())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(2))
                });
        }
        chart
            .draw_series(ko.iter().map(|&p| Circle::new(p, 5, RED.filled())))?
            .label("Koshizuka & Oka 1996 (experiment)")
            .legend(|(x, y)| Circle::new((x + 10, y), 5, RED.filled()));
        chart
            .draw_series(
                mm.iter()
                    .filter(|(t, _)| *t <= 3.5)
                    .map(|&p| TriangleMarker::new(p, 6, BLACK.filled())),
            )?
            .label("Martin & Moyce 1952, n² = 2 (experiment)")
            .legend(|(x, y)| TriangleMarker::new((x + 10, y), 6, BLACK.filled()));
        legend(&mut chart, SeriesLabelPosition::UpperLeft)?;
        root.present()?;
        Ok(())
    };
    draw().map_err(|source| PlotError::Draw {
        path: output.to_owned(),
        source,
    })
}

/// Two figures side by side: steps/s against particle count (log axes, one line per backend at
/// its largest worker count), and speed-up over `seq` against workers at the largest count.
pub fn plot_bench(rows: &[Row], path: &Path) -> Result<(), PlotError> {
    use crate::backend::{BackendKind, SnapshotMode};
    let colour = |kind: BackendKind, snapshot: SnapshotMode| match (kind, snapshot) {
        (BackendKind::Seq, _) => BLACK,
        (BackendKind::Rayon, _) => RGBColor(0, 114, 178),
        (BackendKind::Actix, SnapshotMode::Arc) => RGBColor(213, 94, 0),
        (BackendKind::Actix, SnapshotMode::Copy) => RGBColor(230, 159, 0),
        (BackendKind::ActixSync, SnapshotMode::Arc) => RGBColor(204, 121, 167),
        (BackendKind::ActixSync, SnapshotMode::Copy) => RGBColor(240, 228, 66),
        (BackendKind::Channels, SnapshotMode::Arc) => RGBColor(0, 158, 115),
        (BackendKind::Channels, SnapshotMode::Copy) => RGBColor(86, 180, 233),
        (BackendKind::ChannelsDomains, _) => RGBColor(0, 90, 60),
        (BackendKind::ActixDomains, _) => RGBColor(140, 50, 0),
        (BackendKind::Mpi, _) => RGBColor(90, 60, 160),
    };
    let label = |kind: BackendKind, snapshot: SnapshotMode| match (kind, snapshot) {
        (BackendKind::Seq | BackendKind::Rayon, _) | (_, SnapshotMode::Arc) => {
            kind.name().to_string()
        }
        (_, SnapshotMode::Copy) => format!("{} (copy)", kind.name()),
    };
    let mut series: Vec<(BackendKind, SnapshotMode)> = Vec::new();
    for r in rows {
        let key = (r.config.kind, r.config.snapshot);
        if !series.contains(&key) {
            series.push(key);
        }
    }
    let max_workers = rows.iter().map(|r| r.config.workers()).max().unwrap_or(1);
    let max_particles = rows.iter().map(|r| r.particles).max().unwrap_or(1);
    let default_batches = |r: &&Row| r.config.batches.is_none();
    let draw = || -> Result<(), Box<dyn std::error::Error>> {
        let root = SVGBackend::new(path, (1200, 520)).into_drawing_area();
        root.fill(&WHITE)?;
        let (left, right) = root.split_horizontally(600);
        let (xs, ys): (Vec<f64>, Vec<f64>) = rows
            .iter()
            .map(|r| (r.particles as f64, r.stats().0))
            .unzip();
        let bounds = |v: &[f64]| {
            let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
            let hi = v.iter().copied().fold(0.0, f64::max);
            (lo * 0.7)..(hi * 1.4)
        };
        let mut chart = ChartBuilder::on(&left)
            .caption(
                format!("Dam break: steps/s ({max_workers} workers)"),
                ("sans-serif", 20),
            )
            .margin(14)
            .x_label_area_size(40)
            .y_label_area_size(60)
            .build_cartesian_2d(bounds(&xs).log_scale(), bounds(&ys).log_scale())?;
        chart
            .configure_mesh()
            .x_desc("fluid particles")
            .y_desc("steps/s (median)")
            .draw()?;
        for &(kind, snapshot) in &series {
            let c = colour(kind, snapshot);
            let points: Vec<(f64, f64)> = rows
                .iter()
                .filter(default_batches)
                .filter(|r| r.config.kind == kind && r.config.snapshot == snapshot)
                .filter(|r| kind == BackendKind::Seq || r.config.workers() == max_workers)
                .map(|r| (r.particles as f64, r.stats().0))
                .collect();
            line_with_markers(&mut chart, points, c, label(kind, snapshot))?;
        }
        legend(&mut chart, SeriesLabelPosition::UpperRight)?;

        let seq = rows
            .iter()
            .find(|r| r.config.kind == BackendKind::Seq && r.particles == max_particles)
            .map(|r| r.stats().0);
        let mut chart = ChartBuilder::on(&right)
            .caption(
                format!("Speed-up over seq, {max_particles} particles"),
                ("sans-serif", 20),
            )
            .margin(14)
            .x_label_area_size(40)
            .y_label_area_size(50)
            .build_cartesian_2d(
                0.5..(max_workers as f64 + 0.5),
                0.0..(max_workers as f64 * 1.1),
            )?;
        chart
            .configure_mesh()
            .x_desc("workers")
            .y_desc("speed-up")
            .draw()?;
        chart
            .draw_series(LineSeries::new(
                vec![(1.0, 1.0), (max_workers as f64, max_workers as f64)],
                BLACK.mix(0.3),
            ))?
            .label("ideal")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK.mix(0.3)));
        if let Some(seq) = seq {
            for &(kind, snapshot) in series.iter().filter(|s| s.0 != BackendKind::Seq) {
                let c = colour(kind, snapshot);
                let points: Vec<(f64, f64)> = rows
                    .iter()
                    .filter(default_batches)
                    .filter(|r| {
                        r.config.kind == kind
                            && r.config.snapshot == snapshot
                            && r.particles == max_particles
                    })
                    .map(|r| (r.config.workers() as f64, r.stats().0 / seq))
                    .collect();
                line_with_markers(&mut chart, points, c, label(kind, snapshot))?;
            }
        }
        legend(&mut chart, SeriesLabelPosition::UpperLeft)?;
        root.present()?;
        Ok(())
    };
    draw().map_err(|source| PlotError::Draw {
        path: path.to_owned(),
        source,
    })
}

/// One labelled series: a line through `points` (sorted by x) with a dot at each.
fn line_with_markers<'a, DB, CT>(
    chart: &mut ChartContext<'a, DB, CT>,
    mut points: Vec<(f64, f64)>,
    colour: RGBColor,
    label: String,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>>
where
    DB: DrawingBackend + 'a,
    CT: plotters::coord::CoordTranslate<From = (f64, f64)>,
{
    points.sort_by(|a, b| a.0.total_cmp(&b.0));
    chart
        .draw_series(LineSeries::new(points.clone(), colour.stroke_width(2)))?
        .label(label)
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(2)));
    chart.draw_series(
        points
            .into_iter()
            .map(|p| Circle::new(p, 3, colour.filled())),
    )?;
    Ok(())
}

/// The legend of a chart's labelled series, boxed on white.
fn legend<'a, DB, CT>(
    chart: &mut ChartContext<'a, DB, CT>,
    position: SeriesLabelPosition,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>>
where
    DB: DrawingBackend + 'a,
    CT: plotters::coord::CoordTranslate,
{
    chart
        .configure_series_labels()
        .position(position)
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()?;
    Ok(())
}

const LOBOVSKY_PEAKS: &str = include_str!("../../data/lobovsky_peaks.csv");
/// The window around a peak's time the experiment's band is drawn over.
const FIRST_PEAK_WINDOW: f64 = 0.10;

/// One row of `data/lobovsky_peaks.csv`.
#[derive(serde::Deserialize)]
struct Peak {
    sensor: String,
    median: f64,
    p2_5: f64,
    p97_5: f64,
    peak_t_star: Option<f64>,
}

fn lobovsky_peaks() -> Vec<Peak> {
    csv::ReaderBuilder::new()
        .comment(Some(b'#'))
        .from_reader(LOBOVSKY_PEAKS.as_bytes())
        .deserialize::<Peak>()
        .filter_map(Result::ok)
        .collect()
}

/// A trace is drawn through at most twice this many points: the least and the largest
/// reading of each of this many equal runs of rows, so no peak is lost and the file stays small.
const PLOTTED_BUCKETS: usize = 1500;

/// `(T, p*)` through `trace`, as the least and largest reading of each of `buckets` equal runs
/// of points, in time order.
fn envelope(trace: &[(f64, f64)], buckets: usize) -> Vec<(f64, f64)> {
    let per = trace.len().div_ceil(buckets.max(1)).max(1);
    let mut out = Vec::with_capacity(2 * buckets);
    for run in trace.chunks(per) {
        let low = run.iter().min_by(|a, b| a.1.total_cmp(&b.1));
        let high = run.iter().max_by(|a, b| a.1.total_cmp(&b.1));
        if let (Some(&low), Some(&high)) = (low, high) {
            let (first, second) = if low.0 <= high.0 {
                (low, high)
            } else {
                (high, low)
            };
            out.push(first);
            if second != first {
                out.push(second);
            }
        }
    }
    out
}

/// The longest sensors.csv read: a row per step, about 200 bytes for four sensors with probes.
const SENSORS_BYTES: u64 = 1 << 30;

/// The sensors.csv of the run in `run_dir`, which must have a sensor.
fn read_sensors(run_dir: &Path) -> Result<crate::io::sensors::Sensors, PlotError> {
    let path = run_dir.join("sensors.csv");
    let sensors = crate::io::sensors::read_star(&path, SENSORS_BYTES).map_err(|source| {
        PlotError::Sensors {
            path: path.clone(),
            source,
        }
    })?;
    if sensors.names.is_empty() {
        return Err(PlotError::NoSensors { path });
    }
    Ok(sensors)
}

/// One reading of a sensor, as `plot-pressure` reads it.
pub struct ReadingFigures {
    /// The reading's name (`S1`, `S1_probe`).
    pub name: String,
    /// Sampled at `sample_hz`.
    pub sampled: Option<crate::impact::Figures>,
    /// Sampled at the reference's rate, and its RMS difference from the reference's trace over
    /// the first impact and after it (T 2–7).
    pub at_reference_rate: Option<(crate::impact::Figures, Option<f64>)>,
}

/// What `plot-pressure` measured: each reading's figures, and the reference's for each sensor.
pub struct PressureFigures {
    pub readings: Vec<ReadingFigures>,
    pub reference: Vec<(String, crate::impact::Figures)>,
    pub reference_interval_t_star: Option<f64>,
}

/// Draws each sensor of the run in `run_dir` (its sensors.csv), `p/(ρ0 g H)` against
/// `T = t √(g/H)`, one panel per sensor (its load, and its probe where it has one), with
/// Lobovský's first-peak statistics where the sensor is one of theirs (S1–S4, over ±0.1 of the
/// peak's time where the data has it, else over the first impact's T = 2–4) and `reference`'s
/// trace of it; and measures each reading's figures, sampled at `sample_hz`
/// ([`crate::impact`]).
pub fn plot_pressure(
    run_dir: &Path,
    output: &Path,
    reference: Option<&crate::impact::Reference>,
    sample_hz: f64,
) -> Result<PressureFigures, PlotError> {
    use crate::impact::{self, FIRST_IMPACT_T_STAR};
    let sensors = read_sensors(run_dir)?;
    let traces: Vec<impact::Trace> = (0..sensors.names.len())
        .map(|k| sensors.rows.iter().map(|r| (r.0, r.1[k])).collect())
        .collect();
    let rate_per_t_star = sample_hz / sensors.per_s;
    let readings = sensors
        .names
        .iter()
        .zip(&traces)
        .map(|(name, trace)| {
            let sensor = name.strip_suffix("_probe").unwrap_or(name);
            let at_reference_rate = reference.and_then(|r| {
                let f = impact::figures(&impact::sample(trace, 1.0 / r.interval_t_star))?;
                let rms = r
                    .trace(sensor)
                    .and_then(|t| impact::rms_difference(trace, t, (2.0, 7.0)));
                Some((f, rms))
            });
            ReadingFigures {
                name: name.clone(),
                sampled: impact::figures(&impact::sample(trace, rate_per_t_star)),
                at_reference_rate,
            }
        })
        .collect();
    let reference_figures = reference.map_or(Vec::new(), |r| {
        r.names
            .iter()
            .zip(&r.traces)
            .filter_map(|(n, t)| Some((n.clone(), impact::figures(t)?)))
            .collect()
    });
    let panels: Vec<&String> = sensors
        .names
        .iter()
        .filter(|n| !n.ends_with("_probe"))
        .collect();
    let peaks = lobovsky_peaks();
    let t_max = sensors.rows.last().map_or(1.0, |r| r.0).max(0.1);
    let draw = || -> Result<(), Box<dyn std::error::Error>> {
        let n = panels.len();
        let root = SVGBackend::new(output, (900, 240 * n as u32)).into_drawing_area();
        root.fill(&WHITE)?;
        for (name, area) in panels.iter().zip(root.split_evenly((n, 1))) {
            let peak = peaks.iter().find(|p| &p.sensor == *name);
            let of = |reading: &str| {
                let k = sensors.names.iter().position(|n| n == reading)?;
                Some(envelope(&traces[k], PLOTTED_BUCKETS))
            };
            let load = of(name).unwrap_or_default();
            let probe = of(&format!("{name}_probe"));
            let other = reference.and_then(|r| r.trace(name));
            let top = load
                .iter()
                .chain(probe.iter().flatten())
                .chain(other.into_iter().flatten())
                .map(|p| p.1)
                .chain(peak.map(|p| p.p97_5))
                .fold(0.5, f64::max)
                * 1.1;
            let mut chart = ChartBuilder::on(&area)
                .caption(format!("sensor {name}"), ("sans-serif", 18))
                .margin(10)
                .x_label_area_size(36)
                .y_label_area_size(52)
                .build_cartesian_2d(0.0..t_max, 0.0..top)?;
            chart
                .configure_mesh()
                .x_desc("T = t √(g/H)")
                .y_desc("p / (ρ0 g H)")
                .draw()?;
            chart
                .draw_series(LineSeries::new(load, BLUE.mix(0.6).stroke_width(1)))?
                .label("sph2d, load on the wall")
                .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLUE.stroke_width(2)));
            if let Some(probe) = probe {
                chart
                    .draw_series(LineSeries::new(probe, GREEN.stroke_width(1)))?
                    .label("sph2d, probe")
                    .legend(|(x, y)| {
                        PathElement::new(vec![(x, y), (x + 20, y)], GREEN.stroke_width(2))
                    });
            }
            if let Some(other) = other {
                chart
                    .draw_series(LineSeries::new(
                        other.iter().copied(),
                        BLACK.stroke_width(1),
                    ))?
                    .label("reference")
                    .legend(|(x, y)| {
                        PathElement::new(vec![(x, y), (x + 20, y)], BLACK.stroke_width(2))
                    });
            }
            if let Some(p) = peak {
                let (t0, t1) = match p.peak_t_star {
                    Some(t) => (t - FIRST_PEAK_WINDOW, t + FIRST_PEAK_WINDOW),
                    None => FIRST_IMPACT_T_STAR,
                };
                chart
                    .draw_series(std::iter::once(Rectangle::new(
                        [(t0, p.p2_5), (t1, p.p97_5)],
                        RED.mix(0.25).filled(),
                    )))?
                    .label("Lobovský et al. 2014, first peak: 2.5–97.5%")
                    .legend(|(x, y)| {
                        Rectangle::new([(x, y - 5), (x + 20, y + 5)], RED.mix(0.25).filled())
                    });
                chart
                    .draw_series(LineSeries::new(
                        [(t0, p.median), (t1, p.median)],
                        RED.stroke_width(3),
                    ))?
                    .label("median")
                    .legend(|(x, y)| {
                        PathElement::new(vec![(x, y), (x + 20, y)], RED.stroke_width(3))
                    });
            }
            legend(&mut chart, SeriesLabelPosition::UpperRight)?;
        }
        root.present()?;
        Ok(())
    };
    draw().map_err(|source| PlotError::Draw {
        path: output.to_owned(),
        source,
    })?;
    Ok(PressureFigures {
        readings,
        reference: reference_figures,
        reference_interval_t_star: reference.map(|r| r.interval_t_star),
    })
}

/// The reference traces in `path` ([`crate::impact::Reference`]).
pub fn read_reference(path: &Path) -> Result<crate::impact::Reference, PlotError> {
    crate::impact::Reference::read(path).map_err(|source| PlotError::Reference {
        path: path.to_owned(),
        source,
    })
}

/// Lobovský's band of sensor `name`, as `(median, 2.5%, 97.5%)`.
pub fn lobovsky_band(name: &str) -> Option<(f64, f64, f64)> {
    lobovsky_peaks()
        .into_iter()
        .find(|p| p.sensor == name)
        .map(|p| (p.median, p.p2_5, p.p97_5))
}

#[cfg(test)]
mod test {
    #[test]
    fn the_envelope_keeps_every_peak_and_at_most_two_points_a_bucket() {
        let rows: Vec<(f64, f64)> = (0..10_000)
            .map(|i| {
                (
                    i as f64 * 1e-3,
                    if i == 4321 { 9.0 } else { (i as f64).sin() },
                )
            })
            .collect();
        let e = super::envelope(&rows, 100);
        assert!(e.len() <= 200, "{}", e.len());
        assert!(e.contains(&(4.321, 9.0)));
        assert!(e.windows(2).all(|w| w[0].0 <= w[1].0), "in time order");
        let lowest = rows.iter().map(|r| r.1).fold(f64::INFINITY, f64::min);
        assert!(e.iter().any(|p| p.1 == lowest));
    }
}
