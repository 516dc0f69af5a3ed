//! The data of the time charts, in display units, decimated to the width drawn and with
//! autoscaled axes: a pure function of the record, shared by the terminal view and the SVG.

use super::sim_thread::RunInfo;
use super::theme::Series;
use crate::sim::{Record, Sample};
use crate::units::{deg, mps_to_kn, rps_to_rpm};

/// The four time charts.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ChartKind {
    /// Heading change with rudder angle and rudder order [deg].
    Heading,
    /// Roll angle [deg].
    Roll,
    /// Propeller speed with delivered power and the load limit [% of MCR] (rpm without engine
    /// data).
    Rpm,
    /// Speed \[kn\] and drift angle [deg].
    Speed,
}

impl ChartKind {
    pub const ALL: [ChartKind; 4] = [ChartKind::Heading, ChartKind::Roll, ChartKind::Rpm, ChartKind::Speed];

    pub fn title(self) -> &'static str {
        match self {
            ChartKind::Heading => "Heading",
            ChartKind::Roll => "Roll",
            ChartKind::Rpm => "RPM",
            ChartKind::Speed => "Speed",
        }
    }

    /// Smallest span of the y axis, so that a quiet signal is not blown up to fill the chart.
    fn min_span(self) -> f64 {
        match self {
            ChartKind::Heading => 4.0,
            ChartKind::Roll => 2.0,
            ChartKind::Rpm => 10.0,
            ChartKind::Speed => 4.0,
        }
    }
}

/// One line of a chart.
#[derive(Debug, Clone, PartialEq)]
pub struct ChartLine {
    /// Legend text with the current value, e.g. `rudder -10.0°`.
    pub label: String,
    pub series: Series,
    pub points: Vec<(f64, f64)>,
}

/// An axis: bounds and tick labels (the unit in the last label).
#[derive(Debug, Clone, PartialEq)]
pub struct AxisData {
    pub lo: f64,
    pub hi: f64,
    pub labels: Vec<String>,
}

/// A chart ready to draw.
#[derive(Debug, Clone, PartialEq)]
pub struct ChartData {
    pub kind: ChartKind,
    /// The y unit, for the SVG's axis description.
    pub unit: &'static str,
    pub x: AxisData,
    pub y: AxisData,
    pub lines: Vec<ChartLine>,
    /// Time spans to shade \[s\]: where a replay disagrees most with its measurement.
    pub bands: Vec<(f64, f64)>,
}

/// A run to chart: its record and facts.
#[derive(Debug, Clone, Copy)]
pub struct RunRef<'a> {
    pub record: &'a Record,
    pub info: &'a RunInfo,
}

/// The measurement a replay is drawn over, and where the two disagree most.
#[derive(Debug, Clone, Copy)]
pub struct MeasuredRef<'a> {
    pub record: &'a Record,
    /// The disagreement windows \[s\] (empty until the replay has ended).
    pub windows: &'a [(f64, f64)],
}

/// Whether a chart line has a measured counterpart worth drawing: the motions, and the
/// propeller speed (a replay's input, drawn to show that it is followed). The rudder is the
/// replay's input too; its measured line would hide under the simulated one.
fn measured_too(s: Series) -> bool {
    matches!(s, Series::Heading | Series::Roll | Series::Rpm | Series::Speed | Series::Drift)
}

type Channel = fn(&Sample, &Record, &RunInfo) -> f64;
/// The legend text from the last sample.
type Legend = fn(&Sample) -> String;

fn heading_change(s: &Sample, r: &Record, _: &RunInfo) -> f64 {
    deg(s.psi - r.samples.first().map_or(0.0, |f| f.psi))
}
fn rudder(s: &Sample, _: &Record, _: &RunInfo) -> f64 {
    deg(s.delta)
}
fn rudder_order(s: &Sample, _: &Record, _: &RunInfo) -> f64 {
    deg(s.delta_c)
}
fn roll(s: &Sample, _: &Record, _: &RunInfo) -> f64 {
    deg(s.phi)
}
fn speed_kn(s: &Sample, _: &Record, _: &RunInfo) -> f64 {
    mps_to_kn(s.speed)
}
fn drift(s: &Sample, _: &Record, _: &RunInfo) -> f64 {
    deg(s.beta)
}
fn rpm(s: &Sample, _: &Record, _: &RunInfo) -> f64 {
    rps_to_rpm(s.n)
}
/// n / n_MCR [%].
fn rpm_pct(s: &Sample, _: &Record, i: &RunInfo) -> f64 {
    i.engine.as_ref().map_or(f64::NAN, |e| 100.0 * s.n / e.mcr_rps)
}
/// P_D / P_MCR [%].
fn power_pct(s: &Sample, _: &Record, i: &RunInfo) -> f64 {
    i.engine.as_ref().map_or(f64::NAN, |e| 100.0 * s.power / e.mcr_w)
}
/// P_lim(n) / P_MCR [%].
fn limit_pct(s: &Sample, _: &Record, i: &RunInfo) -> f64 {
    i.engine.as_ref().map_or(f64::NAN, |e| 100.0 * e.load_limit_w(s.n, i.power_limit_scale) / e.mcr_w)
}

/// The lines of a chart: (channel, series, legend from the last sample).
fn channels(kind: ChartKind, info: &RunInfo) -> Vec<(Channel, Series, Legend)> {
    match kind {
        ChartKind::Heading => vec![
            (heading_change as Channel, Series::Heading, |_| String::new()),
            (rudder, Series::Rudder, |s| format!("rudder {}°", fixed(deg(s.delta), 1))),
            (rudder_order, Series::RudderOrder, |s| format!("order {}°", fixed(deg(s.delta_c), 1))),
        ],
        ChartKind::Roll => vec![(roll as Channel, Series::Roll, |s| format!("roll {}°", fixed(deg(s.phi), 2)))],
        ChartKind::Rpm if info.engine.is_some() => vec![
            (rpm_pct as Channel, Series::Rpm, |s| format!("n {} rpm", fixed(rps_to_rpm(s.n), 1))),
            (power_pct, Series::Power, |s| {
                if s.power.is_finite() { format!("P_D {} kW", fixed(s.power / 1000.0, 0)) } else { "P_D n/a".into() }
            }),
            (limit_pct, Series::LoadLimit, |_| "limit".into()),
        ],
        ChartKind::Rpm => vec![(rpm as Channel, Series::Rpm, |s| format!("n {} rpm", fixed(rps_to_rpm(s.n), 1)))],
        ChartKind::Speed => vec![
            (speed_kn as Channel, Series::Speed, |s| format!("U {} kn", fixed(mps_to_kn(s.speed), 2))),
            (drift, Series::Drift, |s| format!("drift {}°", fixed(deg(s.beta), 1))),
        ],
    }
}

fn unit(kind: ChartKind, info: &RunInfo) -> &'static str {
    match kind {
        ChartKind::Heading | ChartKind::Roll => "°",
        ChartKind::Rpm if info.engine.is_some() => "% MCR",
        ChartKind::Rpm => "rpm",
        ChartKind::Speed => "kn, °",
    }
}

/// The chart of a run (with the pinned run in grey, and the measurement of a replay with its
/// disagreement windows), for a plot `columns` cells wide: at most a few points per column are
/// kept, the extremes of each among them.
pub fn chart(
    kind: ChartKind,
    run: RunRef,
    pinned: Option<RunRef>,
    measured: Option<MeasuredRef>,
    columns: usize,
) -> ChartData {
    let t_end = |r: &Record| r.samples.last().map_or(0.0, |s| s.t);
    let t_max = t_end(run.record)
        .max(pinned.map_or(0.0, |p| t_end(p.record)))
        .max(measured.map_or(0.0, |m| t_end(m.record)))
        .max(1.0);
    let x = nice_axis(0.0, t_max, 1.0, true, " s");
    let buckets = (2 * columns).max(8);
    let mut lines = Vec::new();
    if let Some(p) = pinned {
        // The first line of each chart of the pinned run, in the same units.
        if let Some((f, _, _)) = channels(kind, p.info).first() {
            let pts = decimate(p.record.samples.iter().map(|s| (s.t, f(s, p.record, p.info))), x.lo, x.hi, buckets);
            lines.push(ChartLine { label: "pinned".into(), series: Series::Pinned, points: pts });
        }
    }
    if let Some(m) = measured {
        // Drawn under the simulated lines, in the units of the run's (the same ship's).
        for (f, series, legend) in channels(kind, run.info).into_iter().filter(|c| measured_too(c.1)) {
            let pts = decimate(m.record.samples.iter().map(|s| (s.t, f(s, m.record, run.info))), x.lo, x.hi, buckets);
            let label = match (series, m.record.samples.last()) {
                (Series::Heading, Some(s)) => format!("meas. Δψ {}°", fixed(heading_change(s, m.record, run.info), 1)),
                (_, Some(s)) => format!("meas. {}", legend(s)),
                (_, None) => "measured".into(),
            };
            lines.push(ChartLine { label, series: Series::Measured, points: pts });
        }
    }
    let last = run.record.samples.last();
    for (i, (f, series, legend)) in channels(kind, run.info).into_iter().enumerate() {
        let pts = match (series, &run.info.engine, lines.iter().find(|l: &&ChartLine| l.series == Series::Rpm)) {
            // P_lim(n) rises with n: its extremes are those of n, so it is taken at the points
            // kept of the n line (the load limit's curve costs a power per point).
            (Series::LoadLimit, Some(e), Some(rpm)) => rpm
                .points
                .iter()
                .map(|&(t, pct)| {
                    (t, 100.0 * e.load_limit_w(pct / 100.0 * e.mcr_rps, run.info.power_limit_scale) / e.mcr_w)
                })
                .collect(),
            _ => decimate(run.record.samples.iter().map(|s| (s.t, f(s, run.record, run.info))), x.lo, x.hi, buckets),
        };
        let label = match (kind, i, last) {
            (ChartKind::Heading, 0, Some(s)) => format!("Δψ {}°", fixed(heading_change(s, run.record, run.info), 1)),
            (_, _, Some(s)) => legend(s),
            (_, _, None) => String::new(),
        };
        lines.push(ChartLine { label, series, points: pts });
    }
    let (lo, hi) = lines
        .iter()
        .flat_map(|l| l.points.iter().map(|p| p.1))
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)));
    let u = unit(kind, run.info);
    let y = nice_axis(lo, hi, kind.min_span(), false, if u == "°" { "°" } else { "" });
    let bands = measured.map_or_else(Vec::new, |m| m.windows.to_vec());
    ChartData { kind, unit: u, x, y, lines, bands }
}

/// `v` with `decimals` decimals, without the minus of a value that rounds to zero.
pub fn fixed(v: f64, decimals: usize) -> String {
    let s = format!("{v:.decimals$}");
    match s.strip_prefix('-') {
        Some(rest) if rest.chars().all(|c| c == '0' || c == '.') => rest.to_string(),
        _ => s,
    }
}

/// At most two points per bucket of x — the lowest and the highest, in time order — and the
/// last point; non-finite values are left out.
pub fn decimate(points: impl Iterator<Item = (f64, f64)>, lo: f64, hi: f64, buckets: usize) -> Vec<(f64, f64)> {
    let per_unit = buckets as f64 / (hi - lo).max(f64::MIN_POSITIVE);
    let mut out = Vec::with_capacity(2 * buckets + 1);
    struct Bucket {
        index: i64,
        min: (f64, f64),
        max: (f64, f64),
        last: (f64, f64),
    }
    let mut current: Option<Bucket> = None;
    let emit = |out: &mut Vec<(f64, f64)>, min: (f64, f64), max: (f64, f64)| {
        let (a, b) = if min.0 <= max.0 { (min, max) } else { (max, min) };
        out.push(a);
        if b != a {
            out.push(b);
        }
    };
    for p in points.filter(|p| p.0.is_finite() && p.1.is_finite()) {
        // Truncation is the floor here: x ≥ lo.
        let b = ((p.0 - lo) * per_unit) as i64;
        match &mut current {
            Some(c) if c.index == b => {
                if p.1 < c.min.1 {
                    c.min = p;
                }
                if p.1 > c.max.1 {
                    c.max = p;
                }
                c.last = p;
            }
            _ => {
                if let Some(c) = &current {
                    emit(&mut out, c.min, c.max);
                }
                current = Some(Bucket { index: b, min: p, max: p, last: p });
            }
        }
    }
    if let Some(c) = current {
        emit(&mut out, c.min, c.max);
        if out.last() != Some(&c.last) {
            out.push(c.last);
        }
    }
    out
}

/// A step of 1, 2 or 5 × 10^k near `raw`.
pub fn nice_step(raw: f64) -> f64 {
    if !(raw.is_finite() && raw > 0.0) {
        return 1.0;
    }
    let p = 10f64.powf(raw.log10().floor());
    let m = raw / p;
    let f = if m <= 1.0 {
        1.0
    } else if m <= 2.0 {
        2.0
    } else if m <= 5.0 {
        5.0
    } else {
        10.0
    };
    f * p
}

/// Bounds rounded outward to a nice step, at least `min_span` wide, with three labels (the
/// last carrying `unit`). `from_zero` keeps the lower bound (a time axis).
pub fn nice_axis(lo: f64, hi: f64, min_span: f64, from_zero: bool, unit: &str) -> AxisData {
    let (mut lo, mut hi) = if lo.is_finite() && hi.is_finite() && lo <= hi { (lo, hi) } else { (0.0, 0.0) };
    if hi - lo < min_span {
        let mid = 0.5 * (lo + hi);
        if from_zero {
            hi = lo + min_span;
        } else {
            lo = mid - 0.5 * min_span;
            hi = mid + 0.5 * min_span;
        }
    }
    let step = nice_step((hi - lo) / 4.0);
    if !from_zero {
        lo = (lo / step).floor() * step;
    }
    hi = (hi / step).ceil() * step;
    let mid = 0.5 * (lo + hi);
    // One decimal more than the step needs (the middle of an odd number of steps), trimmed.
    let decimals = if step >= 1.0 { 1 } else { 1 + (-step.log10().floor()) as usize };
    AxisData { lo, hi, labels: vec![tick(lo, decimals), tick(mid, decimals), format!("{}{unit}", tick(hi, decimals))] }
}

/// A tick label: `decimals` at most, trailing zeros and a lone minus of zero dropped.
fn tick(v: f64, decimals: usize) -> String {
    let mut s = format!("{v:.decimals$}");
    if s.contains('.') {
        while s.ends_with('0') {
            s.pop();
        }
        if s.ends_with('.') {
            s.pop();
        }
    }
    if s == "-0" { "0".to_string() } else { s }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nice_axes() {
        let a = nice_axis(-11.3, 12.8, 4.0, false, "°");
        assert_eq!((a.lo, a.hi), (-20.0, 20.0));
        assert_eq!(a.labels, vec!["-20", "0", "20°"]);
        let t = nice_axis(0.0, 512.3, 1.0, true, " s");
        assert_eq!((t.lo, t.hi), (0.0, 600.0));
        assert_eq!(t.labels, vec!["0", "300", "600 s"]);
        let q = nice_axis(0.0, 0.0, 2.0, false, "°");
        assert_eq!((q.lo, q.hi), (-1.0, 1.0));
        assert_eq!(q.labels, vec!["-1", "0", "1°"]);
        assert_eq!(nice_step(0.7), 1.0);
        assert_eq!(nice_step(2.5), 5.0);
    }

    #[test]
    fn decimation_keeps_the_extremes() {
        let pts: Vec<(f64, f64)> =
            (0..1000).map(|i| (i as f64, if i == 537 { 99.0 } else { (i % 7) as f64 })).collect();
        let d = decimate(pts.iter().copied(), 0.0, 1000.0, 20);
        assert!(d.len() <= 2 * 20 + 1);
        assert!(d.contains(&(537.0, 99.0)));
        assert_eq!(d.last(), Some(&(999.0, 999.0 % 7.0)));
        assert!(d.windows(2).all(|w| w[0].0 <= w[1].0), "in time order");
        assert!(decimate([(0.0, f64::NAN)].into_iter(), 0.0, 1.0, 4).is_empty());
    }
}
