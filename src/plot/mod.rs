//! Figures as SVG: a dam-break run's front against the experiments, in their dimensionless
//! units, a run's wall pressure sensors against Lobovský's, and a bench sweep's throughput and
//! speed-up.

mod peaks;
mod pressure;

pub use peaks::{RunPeaks, plot_peaks, run_peaks};
pub use pressure::{PressureFigures, ReadingFigures, lobovsky_band, plot_pressure, read_reference};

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

/// A line of the bench plots: a backend and, for the snapshot backends, its snapshot mode.
type BenchSeries = (crate::backend::BackendKind, crate::backend::SnapshotMode);

/// Each series' colour in both figures (a colour-blind-safe palette).
fn bench_colour((kind, snapshot): BenchSeries) -> RGBColor {
    use crate::backend::{BackendKind, SnapshotMode};
    match (kind, snapshot) {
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
    }
}

fn bench_label((kind, snapshot): BenchSeries) -> String {
    use crate::backend::{BackendKind, SnapshotMode};
    match (kind, snapshot) {
        (BackendKind::Seq | BackendKind::Rayon, _) | (_, SnapshotMode::Arc) => {
            kind.name().to_string()
        }
        (_, SnapshotMode::Copy) => format!("{} (copy)", kind.name()),
    }
}

/// What both bench figures draw from: the rows, their series in order of appearance, the
/// largest worker and particle counts.
struct BenchRows<'a> {
    rows: &'a [Row],
    series: Vec<BenchSeries>,
    max_workers: usize,
    max_particles: usize,
}

impl BenchRows<'_> {
    /// The rows at the default batch count (a `--batches` sweep is not drawn).
    fn drawn(&self) -> impl Iterator<Item = &Row> {
        self.rows.iter().filter(|r| r.config.batches.is_none())
    }
}

type Area<'a> = DrawingArea<SVGBackend<'a>, plotters::coord::Shift>;

/// Two figures side by side: steps/s against particle count (log axes, one line per backend at
/// its largest worker count), and speed-up over `seq` against workers at the largest count.
pub fn plot_bench(rows: &[Row], path: &Path) -> Result<(), PlotError> {
    let mut series: Vec<BenchSeries> = Vec::new();
    for r in rows {
        let key = (r.config.kind, r.config.snapshot);
        if !series.contains(&key) {
            series.push(key);
        }
    }
    let bench = BenchRows {
        rows,
        series,
        max_workers: rows.iter().map(|r| r.config.workers()).max().unwrap_or(1),
        max_particles: rows.iter().map(|r| r.particles).max().unwrap_or(1),
    };
    let draw = || -> Result<(), Box<dyn std::error::Error>> {
        let root = SVGBackend::new(path, (1200, 520)).into_drawing_area();
        root.fill(&WHITE)?;
        let (left, right) = root.split_horizontally(600);
        throughput_figure(&left, &bench)?;
        speed_up_figure(&right, &bench)?;
        root.present()?;
        Ok(())
    };
    draw().map_err(|source| PlotError::Draw {
        path: path.to_owned(),
        source,
    })
}

/// Steps/s against particle count, log axes: each backend at its largest worker count.
fn throughput_figure(area: &Area, bench: &BenchRows) -> Result<(), Box<dyn std::error::Error>> {
    use crate::backend::BackendKind;
    let (xs, ys): (Vec<f64>, Vec<f64>) = bench
        .rows
        .iter()
        .map(|r| (r.particles as f64, r.stats().0))
        .unzip();
    let bounds = |v: &[f64]| {
        let lo = v.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = v.iter().copied().fold(0.0, f64::max);
        (lo * 0.7)..(hi * 1.4)
    };
    let max_workers = bench.max_workers;
    let mut chart = ChartBuilder::on(area)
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
    for &key in &bench.series {
        let points: Vec<(f64, f64)> = bench
            .drawn()
            .filter(|r| (r.config.kind, r.config.snapshot) == key)
            .filter(|r| key.0 == BackendKind::Seq || r.config.workers() == max_workers)
            .map(|r| (r.particles as f64, r.stats().0))
            .collect();
        line_with_markers(&mut chart, points, bench_colour(key), bench_label(key))?;
    }
    legend(&mut chart, SeriesLabelPosition::UpperRight)?;
    Ok(())
}

/// Speed-up over `seq` against workers, at the largest particle count, beside the ideal.
fn speed_up_figure(area: &Area, bench: &BenchRows) -> Result<(), Box<dyn std::error::Error>> {
    use crate::backend::BackendKind;
    let (max_workers, max_particles) = (bench.max_workers, bench.max_particles);
    let seq = bench
        .rows
        .iter()
        .find(|r| r.config.kind == BackendKind::Seq && r.particles == max_particles)
        .map(|r| r.stats().0);
    let mut chart = ChartBuilder::on(area)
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
        for &key in bench.series.iter().filter(|s| s.0 != BackendKind::Seq) {
            let points: Vec<(f64, f64)> = bench
                .drawn()
                .filter(|r| {
                    (r.config.kind, r.config.snapshot) == key && r.particles == max_particles
                })
                .map(|r| (r.config.workers() as f64, r.stats().0 / seq))
                .collect();
            line_with_markers(&mut chart, points, bench_colour(key), bench_label(key))?;
        }
    }
    legend(&mut chart, SeriesLabelPosition::UpperLeft)?;
    Ok(())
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
