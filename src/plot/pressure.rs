//! The wall pressure of a run's sensors against Lobovský's bands and a reference trace.

use super::*;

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
pub(super) fn read_sensors(run_dir: &Path) -> Result<crate::io::sensors::Sensors, PlotError> {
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
    use crate::impact;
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
            let of = |reading: &str| {
                let k = sensors.names.iter().position(|n| n == reading)?;
                Some(envelope(&traces[k], PLOTTED_BUCKETS))
            };
            let panel = Panel {
                load: of(name).unwrap_or_default(),
                probe: of(&format!("{name}_probe")),
                reference: reference.and_then(|r| r.trace(name)),
                peak: peaks.iter().find(|p| &p.sensor == *name),
            };
            panel.draw(&area, name, t_max)?;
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

/// One sensor's panel: its load and probe, the reference's trace, Lobovský's first peak.
struct Panel<'a> {
    load: Vec<(f64, f64)>,
    probe: Option<Vec<(f64, f64)>>,
    reference: Option<&'a crate::impact::Trace>,
    peak: Option<&'a Peak>,
}

impl Panel<'_> {
    fn draw(
        self,
        area: &DrawingArea<SVGBackend<'_>, plotters::coord::Shift>,
        name: &str,
        t_max: f64,
    ) -> Result<(), Box<dyn std::error::Error>> {
        let Panel {
            load,
            probe,
            reference,
            peak,
        } = self;
        let top = load
            .iter()
            .chain(probe.iter().flatten())
            .chain(reference.into_iter().flatten())
            .map(|p| p.1)
            .chain(peak.map(|p| p.p97_5))
            .fold(0.5, f64::max)
            * 1.1;
        let mut chart = ChartBuilder::on(area)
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
        let line = |colour: RGBColor, width: u32| {
            move |(x, y): (i32, i32)| {
                PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(width))
            }
        };
        chart
            .draw_series(LineSeries::new(load, BLUE.mix(0.6).stroke_width(1)))?
            .label("sph2d, load on the wall")
            .legend(line(BLUE, 2));
        if let Some(probe) = probe {
            chart
                .draw_series(LineSeries::new(probe, GREEN.stroke_width(1)))?
                .label("sph2d, probe")
                .legend(line(GREEN, 2));
        }
        if let Some(other) = reference {
            chart
                .draw_series(LineSeries::new(
                    other.iter().copied(),
                    BLACK.stroke_width(1),
                ))?
                .label("reference")
                .legend(line(BLACK, 2));
        }
        if let Some(p) = peak {
            let (t0, t1) = match p.peak_t_star {
                Some(t) => (t - FIRST_PEAK_WINDOW, t + FIRST_PEAK_WINDOW),
                None => crate::impact::FIRST_IMPACT_T_STAR,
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
                .legend(line(RED, 3));
        }
        legend(&mut chart, SeriesLabelPosition::UpperRight)?;
        Ok(())
    }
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
