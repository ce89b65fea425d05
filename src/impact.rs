//! What an engineer reads of a wall-pressure trace at an impact: the first impact's peak, its
//! time, its rise, its impulse and the noise after it, from readings sampled at a fixed rate
//! (so that a figure does not depend on the time step), in the dimensionless units of the
//! references, `T = t √(g/H)` and `p* = p / (ρ0 g H)`.

use crate::io::sensors::Sampler;
use std::path::Path;

/// The window of the first impact on the lobovsky preset's wall, in `T`: Lobovský's S1 peaks at
/// 2.45, and TrixiParticles.jl's H/400 traces of every sensor peak inside it.
pub const FIRST_IMPACT_T_STAR: (f64, f64) = (2.0, 4.0);
/// The window the noise after the impact is read over, in `T`.
pub const AFTER_IMPACT_T_STAR: (f64, f64) = (4.0, 7.0);
/// The half width of the running mean the noise is measured against, in `T`.
const NOISE_HALF_WINDOW_T_STAR: f64 = 0.05;
/// The share of the peak the rise starts from.
const RISE_FROM: f64 = 0.1;

/// `(T, p*)` of one reading.
pub type Trace = Vec<(f64, f64)>;

/// One reading's figures.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Figures {
    /// The first impact's largest `p*`, and its `T`.
    pub peak: f64,
    pub peak_t_star: f64,
    /// From the last sample below 10% of the peak before it to the peak, in `T`.
    pub rise_t_star: f64,
    /// `∫ p* dT` over the first impact's window.
    pub impulse: f64,
    /// The RMS of `p*` about its running mean (±0.05 in `T`) after the impact: the trace's
    /// acoustic noise.
    pub noise: f64,
}

/// `trace` (in time order) sampled every `1 / rate_per_t_star` in `T`, interpolated between its
/// points.
pub fn sample(trace: &[(f64, f64)], rate_per_t_star: f64) -> Trace {
    let mut sampler = Sampler::new(rate_per_t_star);
    let mut out = Vec::new();
    for &(t, p) in trace {
        sampler.push(t, &[p], |t, v| out.push((t, v[0])));
    }
    out
}

/// The figures of a sampled trace (`None` if it holds no sample in the first impact's window).
pub fn figures(samples: &[(f64, f64)]) -> Option<Figures> {
    let within = |(a, b): (f64, f64)| samples.iter().filter(move |s| s.0 >= a && s.0 <= b);
    let &(peak_t_star, peak) = within(FIRST_IMPACT_T_STAR).max_by(|a, b| a.1.total_cmp(&b.1))?;
    let rise_start = within((FIRST_IMPACT_T_STAR.0, peak_t_star))
        .rfind(|s| s.1 < RISE_FROM * peak)
        .map_or(FIRST_IMPACT_T_STAR.0, |s| s.0);
    let impact: Vec<&(f64, f64)> = within(FIRST_IMPACT_T_STAR).collect();
    let impulse = impact
        .windows(2)
        .map(|w| 0.5 * (w[0].1 + w[1].1) * (w[1].0 - w[0].0))
        .sum();
    let after: Vec<&(f64, f64)> = within(AFTER_IMPACT_T_STAR).collect();
    let mut squares = 0.0;
    for &&(t, p) in &after {
        let around = within((t - NOISE_HALF_WINDOW_T_STAR, t + NOISE_HALF_WINDOW_T_STAR));
        let (sum, n) = around.fold((0.0, 0usize), |(s, n), q| (s + q.1, n + 1));
        squares += (p - sum / n as f64).powi(2);
    }
    Some(Figures {
        peak,
        peak_t_star,
        rise_t_star: peak_t_star - rise_start,
        impulse,
        noise: (squares / after.len().max(1) as f64).sqrt(),
    })
}

/// A reference run's traces: `t_star` then one column a probe (`P1`, `P2`, ... for the sensors
/// `S1`, `S2`, ...), `#` lines are comments; as TrixiParticles.jl's runs in
/// `../shared/peers/trixi-lobovsky/` are written.
#[derive(Clone, Debug, PartialEq)]
pub struct Reference {
    pub names: Vec<String>,
    /// Per probe, `(T, p*)`.
    pub traces: Vec<Trace>,
    /// Its rows' spacing in `T`, the rate it sampled at.
    pub interval_t_star: f64,
}

#[derive(Debug, thiserror::Error)]
pub enum ReferenceError {
    #[error(transparent)]
    Io(#[from] std::io::Error),
    #[error("its first column is {found:?}, where a reference's is t_star")]
    Columns { found: String },
    #[error("line {line} is not a row of numbers")]
    Row { line: usize },
    #[error("it has fewer than two rows")]
    Short,
}

/// The longest reference read.
const REFERENCE_BYTES: u64 = 64 << 20;

impl Reference {
    pub fn read(path: &Path) -> Result<Self, ReferenceError> {
        let bytes = crate::io::read_bounded(path, REFERENCE_BYTES)?;
        let text = String::from_utf8_lossy(&bytes);
        let mut lines = text
            .lines()
            .enumerate()
            .filter(|(_, l)| !l.starts_with('#') && !l.trim().is_empty());
        let head: Vec<&str> = lines
            .next()
            .map(|l| l.1)
            .unwrap_or_default()
            .split(',')
            .collect();
        if head[0].trim() != "t_star" {
            return Err(ReferenceError::Columns {
                found: head[0].to_string(),
            });
        }
        let probes: Vec<(usize, String)> = head
            .iter()
            .enumerate()
            .filter_map(|(i, c)| Some((i, c.trim().strip_prefix('P')?.parse::<u32>().ok()?)))
            .map(|(i, k)| (i, format!("S{k}")))
            .collect();
        let mut traces = vec![Trace::new(); probes.len()];
        for (number, line) in lines {
            let values: Option<Vec<f64>> = line.split(',').map(|v| v.trim().parse().ok()).collect();
            let values = values
                .filter(|v| v.len() == head.len() && v.iter().all(|x| x.is_finite()))
                .ok_or(ReferenceError::Row { line: number + 1 })?;
            for (trace, (i, _)) in traces.iter_mut().zip(&probes) {
                trace.push((values[0], values[*i]));
            }
        }
        let first = traces
            .first()
            .filter(|t| t.len() >= 2)
            .ok_or(ReferenceError::Short)?;
        Ok(Self {
            names: probes.into_iter().map(|(_, name)| name).collect(),
            interval_t_star: first[1].0 - first[0].0,
            traces,
        })
    }

    /// The trace of sensor `name`, if the reference has its probe.
    pub fn trace(&self, name: &str) -> Option<&Trace> {
        let i = self.names.iter().position(|n| n == name)?;
        Some(&self.traces[i])
    }
}

/// The RMS difference of `trace` from `reference` over `window`, at the reference's times
/// (the trace interpolated there); `None` where they do not overlap.
pub fn rms_difference(
    trace: &[(f64, f64)],
    reference: &[(f64, f64)],
    window: (f64, f64),
) -> Option<f64> {
    let mut squares = 0.0;
    let mut n = 0usize;
    for &(t, p) in reference
        .iter()
        .filter(|r| r.0 >= window.0 && r.0 <= window.1)
    {
        let after = trace.partition_point(|s| s.0 < t);
        if after == 0 || after == trace.len() {
            continue;
        }
        let (a, b) = (trace[after - 1], trace[after]);
        let value = a.1 + (t - a.0) / (b.0 - a.0) * (b.1 - a.1);
        squares += (value - p).powi(2);
        n += 1;
    }
    (n > 0).then(|| (squares / n as f64).sqrt())
}

#[cfg(test)]
mod test {
    use super::*;

    #[test]
    fn a_triangular_impact_has_its_peak_rise_and_impulse() {
        // 0 until T = 2.4, up to 3 at T = 2.5, down to 1 at 2.7, then 1 with a ±0.2 ripple.
        let trace: Trace = (0..=7000)
            .map(|i| i as f64 * 1e-3)
            .map(|t| {
                let p = if t < 2.4 {
                    0.0
                } else if t < 2.5 {
                    30.0 * (t - 2.4)
                } else if t < 2.7 {
                    3.0 - 10.0 * (t - 2.5)
                } else {
                    1.0 + if t > 4.0 {
                        0.2 * (200.0 * t).sin()
                    } else {
                        0.0
                    }
                };
                (t, p)
            })
            .collect();
        let f = figures(&sample(&trace, 100.0)).unwrap();
        assert!(
            (f.peak - 3.0).abs() < 1e-9 && (f.peak_t_star - 2.5).abs() < 1e-9,
            "{f:?}"
        );
        // The last sample below 0.3 is T = 2.40's (2.41's is 0.3): the rise is 0.1 at this rate.
        assert!((f.rise_t_star - 0.1).abs() < 1e-9, "{f:?}");
        // 0.15 + 0.4 + 1.3 (1 from 2.7 to 4) = 1.85.
        assert!((f.impulse - 1.85).abs() < 1e-3, "{f:?}");
        // A sine of amplitude 0.2 has an RMS of 0.141.
        assert!((f.noise - 0.2 / 2f64.sqrt()).abs() < 0.02, "{f:?}");
    }

    #[test]
    fn a_reference_is_read_with_its_probes_named_as_the_sensors() {
        let d = tempfile::tempdir().unwrap();
        let path = d.path().join("ref.csv");
        std::fs::write(
            &path,
            "# a comment\nt_star,P1,P2,front\n0,0,0,2\n0.01,1.5,0.5,2.1\n",
        )
        .unwrap();
        let r = Reference::read(&path).unwrap();
        assert_eq!(r.names, ["S1", "S2"]);
        assert_eq!(r.trace("S2").unwrap(), &vec![(0.0, 0.0), (0.01, 0.5)]);
        assert!((r.interval_t_star - 0.01).abs() < 1e-15);
        std::fs::write(&path, "t_star,P1\n0,0\n0.01,inf\n").unwrap();
        let e = Reference::read(&path).unwrap_err();
        assert_eq!(e.to_string(), "line 3 is not a row of numbers");
        let same = rms_difference(r.trace("S1").unwrap(), r.trace("S1").unwrap(), (0.0, 1.0));
        assert_eq!(same, Some(0.0));
    }
}
