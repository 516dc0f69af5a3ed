//! Measured manoeuvres: import of trials and free-running model tests ([`mod@import`]), the record the
//! data themselves show (measured by the same functions as a simulation, [`crate::measures`]),
//! replay against a ship and comparison ([`compare`]), and SVG plots ([`plot`]).
//!
//! Conventions are those of MODEL.md §1 after import: SI, ψ clockwise from north and unwrapped,
//! δ > 0 starboard rudder, φ > 0 starboard side down, positions of the midship point relative to
//! the first sample, time from 0.
//!
//! The rudder *orders* of a measured run are rarely recorded; the measures need them (they find
//! the executes in δ_c). [`Measured::orders`] rebuilds them from the measured rudder and, in a
//! zig-zag, from the test's own rule (the counter-rudder is ordered when the heading has changed
//! by the check angle), and says for each order where it came from.

pub mod compare;
pub mod import;
pub mod plot;
pub mod synth_header;

pub use import::{Channel, DataError, Format, ShipLimits, import, import_text};

use crate::sim::record::{End, EndReason, OrderChange, Record, Sample};
use serde::Serialize;

/// The manoeuvre a record is, when the file or format says (or the rudder shows it).
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Manoeuvre {
    /// A turning circle (possibly with pull-out) with `rudder_deg` of rudder.
    Turning { rudder_deg: f64 },
    /// A `rudder_deg`/`heading_deg` zig-zag.
    Zigzag { rudder_deg: f64, heading_deg: f64 },
}

/// Something the import changed or rebuilt, and how.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Repair {
    /// A stable key: `rudder_sign_flipped`, `time_rebuilt`, `time_rebased`, `blank_rows_skipped`,
    /// `heading_unwrapped`, `resampled`, `lat_lon_to_local`, `antenna_to_midship`,
    /// `positions_relative_to_start`.
    pub kind: String,
    pub detail: String,
}

impl Repair {
    pub fn new(kind: &str, detail: impl Into<String>) -> Repair {
        Repair { kind: kind.to_string(), detail: detail.into() }
    }
}

/// A channel as found in the file, in the file's unit (after sign and offset).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ChannelInfo {
    pub channel: String,
    /// Header name or 1-based position.
    pub column: String,
    pub unit: String,
    pub min: f64,
    pub max: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub note: Option<String>,
}

/// The measured channels, SI, one value per sample.
#[derive(Debug, Clone, Default)]
pub struct Traces {
    /// Time from the first sample \[s\].
    pub t: Vec<f64>,
    /// Midship point north and east of its first position \[m\].
    pub x: Vec<f64>,
    pub y: Vec<f64>,
    /// Heading \[rad\], unwrapped.
    pub psi: Vec<f64>,
    /// Heel \[rad\].
    pub phi: Vec<f64>,
    /// Rudder angle \[rad\], + starboard.
    pub delta: Vec<f64>,
    /// Propeller speed [rev/s].
    pub n: Vec<f64>,
    /// Velocity over ground of the midship point in body axes [m/s] (surge, sway to starboard).
    pub u: Vec<f64>,
    pub v: Vec<f64>,
    /// Yaw and roll rates [rad/s].
    pub r: Vec<f64>,
    pub p: Vec<f64>,
    /// Recorded rudder order \[rad\], when the file has one.
    pub delta_order: Option<Vec<f64>>,
    /// Wind speed [m/s] and direction \[rad\], when recorded (not replayed).
    pub wind: Option<(Vec<f64>, Vec<f64>)>,
}

impl Traces {
    pub fn len(&self) -> usize {
        self.t.len()
    }

    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }

    /// Total speed over ground [m/s].
    pub fn speed(&self, i: usize) -> f64 {
        self.u[i].hypot(self.v[i])
    }

    /// Drift angle β = −asin(v/U) \[rad\] (MODEL.md §1).
    pub fn drift(&self, i: usize) -> f64 {
        let s = self.speed(i);
        if s > 0.0 { -(self.v[i] / s).clamp(-1.0, 1.0).asin() } else { 0.0 }
    }

    /// The traces linearly interpolated on a uniform grid of step `dt` (the recorded order held).
    pub fn resampled(&self, dt: f64) -> Traces {
        let end = self.t[self.t.len() - 1];
        let m = (end / dt + 1e-9).floor() as usize + 1;
        let grid: Vec<f64> = (0..m).map(|i| i as f64 * dt).collect();
        let lin = |v: &Vec<f64>| grid.iter().map(|&tq| interpolate(&self.t, v, tq)).collect::<Vec<f64>>();
        let hold = |v: &Vec<f64>| {
            grid.iter()
                .map(|&tq| v[self.t.partition_point(|&s| s <= tq + 1e-12).saturating_sub(1)])
                .collect::<Vec<f64>>()
        };
        Traces {
            x: lin(&self.x),
            y: lin(&self.y),
            psi: lin(&self.psi),
            phi: lin(&self.phi),
            delta: lin(&self.delta),
            n: lin(&self.n),
            u: lin(&self.u),
            v: lin(&self.v),
            r: lin(&self.r),
            p: lin(&self.p),
            delta_order: self.delta_order.as_ref().map(hold),
            wind: self.wind.as_ref().map(|(s, d)| (lin(s), lin(d))),
            t: grid,
        }
    }
}

/// Linear interpolation of (t, v) at `tq`, held outside the span.
pub fn interpolate(t: &[f64], v: &[f64], tq: f64) -> f64 {
    let n = t.len();
    if n == 0 {
        return f64::NAN;
    }
    if tq <= t[0] {
        return v[0];
    }
    if tq >= t[n - 1] {
        return v[n - 1];
    }
    let i = t.partition_point(|&s| s <= tq) - 1;
    let f = (tq - t[i]) / (t[i + 1] - t[i]);
    v[i] + f * (v[i + 1] - v[i])
}

/// The normal equations (XᵀX, Xᵀv) of the least-squares quadratic v ≈ c₀ + c₁ s + c₂ s² through
/// the samples, s = (t − `at`)/span (time scaled by the span for conditioning), and the span.
fn quadratic_normal_equations(t: &[f64], v: &[f64], at: f64) -> (nalgebra::Matrix3<f64>, nalgebra::Vector3<f64>, f64) {
    let scale = (t[t.len() - 1] - t[0]).max(f64::MIN_POSITIVE);
    let mut ata = nalgebra::Matrix3::<f64>::zeros();
    let mut atb = nalgebra::Vector3::<f64>::zeros();
    for (ti, vi) in t.iter().zip(v) {
        let s = (ti - at) / scale;
        let row = nalgebra::Vector3::new(1.0, s, s * s);
        ata += row * row.transpose();
        atb += row * *vi;
    }
    (ata, atb, scale)
}

/// The slope at `at` of the least-squares quadratic through the samples (`t`, `v`); `None` for
/// fewer than three samples or a singular fit.
pub fn quadratic_slope(t: &[f64], v: &[f64], at: f64) -> Option<f64> {
    if t.len() < 3 {
        return None;
    }
    let (ata, atb, scale) = quadratic_normal_equations(t, v, at);
    ata.lu().solve(&atb).map(|c| c[1] / scale)
}

/// The standard error of [`quadratic_slope`]: the residual variance, inflated by (1 + ρ)/(1 − ρ)
/// for its lag-1 autocorrelation ρ (a GPS's error wanders), times the slope's element of
/// (XᵀX)⁻¹. `None` for fewer than four samples or a singular fit.
pub fn quadratic_slope_sigma(t: &[f64], v: &[f64], at: f64) -> Option<f64> {
    let n = t.len();
    if n < 4 {
        return None;
    }
    let (ata, atb, scale) = quadratic_normal_equations(t, v, at);
    let inv = ata.try_inverse()?;
    let c = inv * atb;
    let e: Vec<f64> = t
        .iter()
        .zip(v)
        .map(|(ti, vi)| {
            let s = (ti - at) / scale;
            vi - (c[0] + c[1] * s + c[2] * s * s)
        })
        .collect();
    let c0: f64 = e.iter().map(|x| x * x).sum();
    let rho = if c0 > 0.0 { (e.windows(2).map(|w| w[0] * w[1]).sum::<f64>() / c0).clamp(0.0, 0.95) } else { 0.0 };
    let var = c0 / (n as f64 - 3.0);
    let sigma = (var * (1.0 + rho) / (1.0 - rho) * inv[(1, 1)]).sqrt() / scale;
    sigma.is_finite().then_some(sigma)
}

/// How many samples from the start the initial fit takes: those up to `t[0] + window`, at least
/// the first 5.
pub fn initial_fit_samples(t: &[f64], window: f64) -> usize {
    t.partition_point(|&s| s <= t[0] + window).max(5).min(t.len())
}

/// The slope at `t[0]` of a least-squares quadratic through the [`initial_fit_samples`] up to
/// `t[0] + window`: the derivative at the start of a noisy record, whose one-sided difference
/// there is as noisy as two samples.
pub fn initial_slope(t: &[f64], y: &[f64], window: f64) -> f64 {
    let k = initial_fit_samples(t, window);
    quadratic_slope(&t[..k], &y[..k], t[0])
        .unwrap_or_else(|| if t.len() > 1 { (y[1] - y[0]) / (t[1] - t[0]) } else { 0.0 })
}

/// An imported measured run.
#[derive(Debug, Clone, Default, Serialize)]
pub struct Measured {
    /// The measured file as given.
    pub file: String,
    /// The format's name.
    pub format: String,
    /// The file's title line (MARIN), if any.
    pub title: Option<String>,
    /// The manoeuvre the file or format declares.
    pub manoeuvre: Option<Manoeuvre>,
    /// The record starts at the first rudder order (the execute).
    pub starts_at_order: bool,
    /// Ship length for measures in L, when known.
    pub lpp_m: Option<f64>,
    /// Data rows read.
    pub rows: usize,
    /// Sample interval \[s\] (the median step before any resampling).
    pub dt_s: f64,
    pub channels: Vec<ChannelInfo>,
    pub repairs: Vec<Repair>,
    pub notes: Vec<String>,
    /// The velocities u, v are central differences of the positions (the file has no velocity
    /// columns): at the first sample one noisy difference, so a replay starts from a fit over
    /// the first stretch instead (see `compare::initial_state`).
    pub velocity_from_positions: bool,
    /// The file has a roll column; without one the heel and roll rate are zeros standing in for
    /// a heel not measured (accepted only without a ship or for a ship without a roll model).
    pub roll_measured: bool,
    /// The file has a yaw-rate column: `traces.r` is a rate sensor's signal, not the heading's
    /// derivative (the state estimator then takes r and ṙ from it, see `discover::estimate`).
    pub yaw_rate_measured: bool,
    #[serde(skip)]
    pub traces: Traces,
}

/// One rudder order of a measured run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RudderOrder {
    /// Time of the order \[s\]: a sample time, or for a zig-zag counter order the interpolated
    /// instant the heading passed the check angle.
    pub t_s: f64,
    /// First sample at or after the order (where δ_c shows it).
    pub index: usize,
    /// Ordered rudder \[deg\], + starboard.
    pub rudder_deg: f64,
    /// Where it came from: "recorded", "recorded; timed at the check angle", "file start",
    /// "rudder movement", "zig-zag rule".
    pub source: String,
    /// For a zig-zag counter order: time from the order to the rudder's movement \[s\].
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rudder_lag_s: Option<f64>,
}

/// The rudder orders of a measured run and the δ_c they give each sample.
#[derive(Debug, Clone, Serialize)]
pub struct RudderOrders {
    /// Order before the first \[deg\].
    pub initial_deg: f64,
    pub orders: Vec<RudderOrder>,
    /// The manoeuvre they were rebuilt as.
    pub manoeuvre: Option<Manoeuvre>,
    pub notes: Vec<String>,
    /// δ_c per sample \[rad\].
    #[serde(skip)]
    pub delta_c: Vec<f64>,
}

impl RudderOrders {
    /// The orders as a record's order log (exact times; the measures read check angles there),
    /// with the propeller speed `n_at(t)` [rev/s].
    pub fn changes(&self, n_at: impl Fn(f64) -> f64) -> Vec<OrderChange> {
        let mut out = Vec::new();
        if self.orders.first().is_none_or(|o| o.t_s > 0.0) {
            out.push(OrderChange { t_s: 0.0, rudder_rad: self.initial_deg.to_radians(), n_rps: n_at(0.0) });
        }
        out.extend(self.orders.iter().map(|o| OrderChange {
            t_s: o.t_s,
            rudder_rad: o.rudder_deg.to_radians(),
            n_rps: n_at(o.t_s),
        }));
        out
    }

    /// The order in force at time `t` \[rad\].
    pub fn at(&self, t: f64) -> f64 {
        self.orders
            .iter()
            .take_while(|o| o.t_s <= t + 1e-9)
            .last()
            .map_or(self.initial_deg, |o| o.rudder_deg)
            .to_radians()
    }
}

/// A departure of the measured rudder from one hold to the next.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Move {
    /// Last sample still at the previous hold.
    start: usize,
    /// The value held after the move \[rad\].
    target: f64,
}

/// A rudder move is a departure from the held value by more than this fraction of the rudder's
/// range (the measures' order dead band is also 5 %, [`crate::measures`])…
const MOVE_FRACTION: f64 = 0.05;
/// …and by at least this much \[deg\] (noise of a rudder-angle transmitter, assumption).
const MIN_MOVE_DEG: f64 = 0.5;
/// The rudder holds when it stays within a quarter of the move threshold…
const SETTLE_FRACTION: f64 = 0.25;
/// …or within this many standard deviations of the running mean's scatter, when that is more
/// (a choice; see [`Measured::rudder_moves`])…
const SETTLE_NOISE_SIGMAS: f64 = 5.0;
/// …and a move is at least this many times the hold's scatter (a choice).
const MOVE_OVER_SETTLE: f64 = 2.0;
/// …for this long \[s\] (a steering gear at 2.3 °/s moves 2.3° in it).
const HOLD_S: f64 = 1.0;
/// In a file that starts at the first order, the rudder must begin to move within this time \[s\]
/// (DATA.md §3: 4–6 s in the MARIN files; observed 3.8–7.2 s).
const FIRST_ORDER_MAX_DELAY_S: f64 = 10.0;
/// A zig-zag counter order rebuilt from the heading may precede the rudder's movement by at most
/// this much \[s\] (steering-gear reaction; observed 0.3–1.6 s in the MARIN zig-zags)…
const MAX_ORDER_LAG_S: f64 = 10.0;
/// …and follow it by at most this much \[s\] (the quantised heading passes the check angle late:
/// 0.1° of resolution at 0.5 °/s).
const MAX_ORDER_LEAD_S: f64 = 2.0;
/// Zig-zag moves have magnitudes within this fraction of the first.
const ZIGZAG_MAGNITUDE_SPREAD: f64 = 0.25;

impl Measured {
    /// Duration of the record \[s\].
    pub fn span_s(&self) -> f64 {
        self.traces.t.last().copied().unwrap_or(0.0)
    }

    /// The holds of the measured rudder and the moves between them.
    ///
    /// A noisy rudder is looked at through its running mean over [`HOLD_S`], and the thresholds
    /// allow for that mean's scatter; the held values are medians of the raw samples. At 0.2° of
    /// noise a KVLCC2 model zig-zag (33 samples a second) never held within the plain thresholds,
    /// and came out as "port first" at 0 s where it was to starboard at 10.6 s; at 0.6° the
    /// Otello's ramps read as holds. A record without sample noise (simulated, or quantised) is
    /// read as it is.
    fn rudder_moves(&self) -> (f64, f64, Vec<Move>) {
        let (t, raw) = (&self.traces.t, &self.traces.delta);
        let n = raw.len();
        let (lo, hi) = raw.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| (a.min(v), b.max(v)));
        let noise = import::sample_noise(raw);
        let smoothed;
        let (d, scatter): (&[f64], f64) = if noise > 0.0 {
            smoothed = running_mean(t, raw, HOLD_S);
            // The running mean's own scatter at the scale of a hold, from its second differences
            // a hold apart: what slow (correlated) noise leaves, which the mean does not average
            // down. Holds dominate a record, so a ramp's few do not raise the median.
            let k = ((HOLD_S / self.dt_s.max(1e-9)).round() as usize).max(1);
            let d2: Vec<f64> = (k..n.saturating_sub(k))
                .map(|i| (smoothed[i + k] - 2.0 * smoothed[i] + smoothed[i - k]).abs())
                .collect();
            let scatter = if d2.is_empty() { 0.0 } else { 1.4826 * median(&d2) / 6f64.sqrt() };
            (&smoothed, scatter)
        } else {
            (raw, 0.0)
        };
        let base = (MOVE_FRACTION * (hi - lo)).max(MIN_MOVE_DEG.to_radians());
        let settle = (SETTLE_FRACTION * base).max(SETTLE_NOISE_SIGMAS * scatter);
        let tol = base.max(MOVE_OVER_SETTLE * settle);
        let first_window = window_end(t, 0);
        // The rudder before the first order: the first window's median when it holds there; the
        // first sample when it is already moving (a record that starts at the execute: the median
        // of a ramp from 0° reads as a rudder held at 1°).
        let held = median(&raw[..=first_window]);
        let mut reference = if d[..=first_window].iter().all(|&x| (x - held).abs() <= settle) { held } else { raw[0] };
        let initial = reference;
        let mut moves = Vec::new();
        let mut held_from = Vec::new();
        let mut cur = 0;
        while let Some(dep) = (cur..n).find(|&i| (d[i] - reference).abs() > tol) {
            let mut start = dep;
            while start > cur && (d[start] - reference).abs() > settle {
                start -= 1;
            }
            let arrival = (dep..n).find_map(|a| {
                let e = window_end(t, a);
                let full = t[e] - t[a] >= HOLD_S - 1e-9;
                (full && d[a..=e].iter().all(|&x| (x - d[a]).abs() <= settle)).then_some((a, e))
            });
            match arrival {
                Some((a, e)) => {
                    let target = if noise > 0.0 {
                        median(&raw[a..=e])
                    } else {
                        raw[a..=e].iter().sum::<f64>() / (e - a + 1) as f64
                    };
                    moves.push(Move { start, target });
                    held_from.push(a);
                    reference = target;
                    cur = a.max(dep);
                }
                None => {
                    moves.push(Move { start, target: raw[n - 1] });
                    held_from.push(n - 1);
                    break;
                }
            }
        }
        // A noisy rudder's held value is the median over the whole hold, up to the next move:
        // over its first second alone slow noise moved a 10° hold to 9.4°, an order of 9°.
        if noise > 0.0 {
            for k in 0..moves.len() {
                let end = moves.get(k + 1).map_or(n, |m| m.start + 1).max(held_from[k] + 1);
                moves[k].target = median(&raw[held_from[k]..end]);
            }
        }
        (initial, tol, moves)
    }

    /// The rudder orders (see the module documentation): recorded ones when the file has them,
    /// otherwise rebuilt from the measured rudder.
    pub fn orders(&self) -> RudderOrders {
        let tr = &self.traces;
        if let Some(rec) = &tr.delta_order {
            return self.recorded_orders(rec);
        }
        let (initial, tol, moves) = self.rudder_moves();
        let mut notes = Vec::new();
        let nominal = match &self.manoeuvre {
            Some(Manoeuvre::Turning { rudder_deg }) | Some(Manoeuvre::Zigzag { rudder_deg, .. }) => {
                Some(rudder_deg.to_radians())
            }
            None => None,
        };
        let value = |target: f64| -> f64 {
            if target.abs() < tol {
                0.0
            } else if let Some(x) = nominal {
                x.copysign(target)
            } else {
                target.to_degrees().round().to_radians()
            }
        };
        let initial_deg = if initial.abs() < tol { 0.0 } else { initial.to_degrees().round() };
        if initial_deg == 0.0 && initial != 0.0 {
            notes.push(format!(
                "the rudder holds {:+.2}° before the first order: taken as midship (order 0°)",
                initial.to_degrees()
            ));
        }
        // The zig-zag part: alternating non-zero moves of one magnitude.
        let mut zz = 0;
        while zz < moves.len() {
            let m = moves[zz].target;
            let ok = value(m) != 0.0
                && (zz == 0 || m.signum() != moves[zz - 1].target.signum())
                && (m.abs() - moves[0].target.abs()).abs() <= ZIGZAG_MAGNITUDE_SPREAD * moves[0].target.abs();
            if !ok {
                break;
            }
            zz += 1;
        }
        // A zig-zag's orders are of one magnitude: the median held angle, rounded, for all of them
        // (rounded one by one, a noisy zig-zag's held angles gave orders of 9°, 10° and 11°,
        // which the measures do not read as one zig-zag).
        let zz_magnitude = (nominal.is_none() && zz >= 2).then(|| {
            let held: Vec<f64> = moves[..zz].iter().map(|m| m.target.abs()).collect();
            median(&held).to_degrees().round().to_radians()
        });
        let zz_value = |target: f64| match zz_magnitude {
            Some(x) if value(target) != 0.0 => x.copysign(target),
            _ => value(target),
        };
        let manoeuvre = match &self.manoeuvre {
            Some(m) => Some(m.clone()),
            None if zz >= 2 => {
                let x = zz_value(moves[0].target).abs().to_degrees();
                Some(Manoeuvre::Zigzag { rudder_deg: x, heading_deg: x })
            }
            None => moves
                .first()
                .filter(|m| value(m.target) != 0.0)
                .map(|m| Manoeuvre::Turning { rudder_deg: value(m.target).abs().to_degrees() }),
        };
        let mut orders: Vec<RudderOrder> = Vec::new();
        let mut rest = 0;
        match &manoeuvre {
            Some(Manoeuvre::Zigzag { heading_deg, .. }) if zz >= 2 => {
                orders = self.zigzag_rule_orders(&moves[..zz], *heading_deg, &zz_value, &mut notes);
                rest = zz;
            }
            _ => {
                if let Some(first) = moves.first() {
                    let delay = tr.t[first.start];
                    if self.starts_at_order && value(first.target) != 0.0 && delay <= FIRST_ORDER_MAX_DELAY_S {
                        orders.push(order_at(&tr.t, 0, value(first.target), "file start"));
                        notes.push(format!("the file starts at the first order (the execute); the rudder starts to move {delay:.2} s later"));
                        rest = 1;
                    } else if self.starts_at_order {
                        notes.push(format!(
                            "the format says the file starts at the first order, but the rudder starts to move only after {delay:.1} s (more than {FIRST_ORDER_MAX_DELAY_S} s): the order is put at the movement"
                        ));
                    }
                }
            }
        }
        for mv in &moves[rest..] {
            let v = value(mv.target);
            if orders.last().map_or(initial_deg.to_radians(), |o| o.rudder_deg.to_radians()) != v {
                orders.push(order_at(&tr.t, mv.start, v, "rudder movement"));
            }
        }
        if nominal.is_some() {
            notes
                .push("order magnitudes are the file's nominal rudder angle, with the sign the rudder moved to".into());
        } else {
            notes.push("order magnitudes are the held rudder angles rounded to whole degrees".into());
        }
        let mut out = RudderOrders { initial_deg, orders, manoeuvre, notes, delta_c: Vec::new() };
        out.delta_c = tr.t.iter().map(|&t| out.at(t)).collect();
        out
    }

    /// The orders of a zig-zag's alternating rudder `moves`: the first where the rudder starts
    /// to move, each later one where the heading passes `heading_deg` from the first order's
    /// heading (the zig-zag rule, interpolated), or at the rudder's movement when the heading
    /// does not pass it within [`MAX_ORDER_LAG_S`] before or [`MAX_ORDER_LEAD_S`] after it.
    /// `value` is a move's order \[rad\].
    fn zigzag_rule_orders(
        &self,
        moves: &[Move],
        heading_deg: f64,
        value: &dyn Fn(f64) -> f64,
        notes: &mut Vec<String>,
    ) -> Vec<RudderOrder> {
        let tr = &self.traces;
        let n = tr.len();
        let mut orders: Vec<RudderOrder> = Vec::new();
        let first = moves[0];
        let i1 = first.start;
        orders.push(order_at(&tr.t, i1, value(first.target), "rudder movement"));
        if self.starts_at_order {
            notes.push(format!(
                    "zig-zag: the first order is put where the rudder starts to move (t = {:.2} s), not at the file start: the heading there is the reference of the overshoots (DATA.md §3's overshoots are reproduced so; from the file start they differ by up to 0.15°)",
                    tr.t[i1]
                ));
        }
        let check = heading_deg.to_radians();
        let psi_ref = tr.psi[i1];
        let mut side = value(first.target).signum();
        let mut from = i1;
        for mv in &moves[1..] {
            // The first sample at or beyond the check angle, and the interpolated instant.
            let dev = |i: usize| side * (tr.psi[i] - psi_ref);
            let rule = (from + 1..n)
                .find(|&i| dev(i) >= check)
                .map(|i| (i, self.check_angle_crossing(i, side, psi_ref, check).unwrap_or(tr.t[i])));
            let t_move = tr.t[mv.start];
            match rule {
                Some((i, t_cross)) if t_cross >= t_move - MAX_ORDER_LAG_S && t_cross <= t_move + MAX_ORDER_LEAD_S => {
                    orders.push(RudderOrder {
                        t_s: t_cross,
                        index: i,
                        rudder_deg: value(mv.target).to_degrees(),
                        source: "zig-zag rule".into(),
                        rudder_lag_s: Some(t_move - t_cross),
                    });
                    from = i;
                }
                _ => {
                    notes.push(format!(
                            "zig-zag: at t = {t_move:.2} s the rudder reversed without the heading passing {heading_deg}° from the first order's heading within {MAX_ORDER_LAG_S} s before or {MAX_ORDER_LEAD_S} s after: the order is put at the rudder's movement"
                        ));
                    orders.push(order_at(&tr.t, mv.start, value(mv.target), "rudder movement"));
                    from = mv.start;
                }
            }
            side = -side;
        }
        orders
    }

    /// The orders of a record that has them: each change of the recorded order.
    fn recorded_orders(&self, rec: &[f64]) -> RudderOrders {
        let tr = &self.traces;
        let mut orders = Vec::new();
        for i in 0..tr.len() {
            let changed = if i == 0 { rec[0] != 0.0 } else { rec[i] != rec[i - 1] };
            if changed {
                orders.push(RudderOrder {
                    t_s: tr.t[i],
                    index: i,
                    rudder_deg: rec[i].to_degrees(),
                    source: "recorded".into(),
                    rudder_lag_s: None,
                });
            }
        }
        let mut notes = vec!["rudder orders as recorded".into()];
        self.time_recorded_counter_orders(&mut orders, &mut notes);
        RudderOrders { initial_deg: 0.0, orders, manoeuvre: self.manoeuvre.clone(), notes, delta_c: rec.to_vec() }
    }

    /// The instant, interpolated, at which the heading deviation from `psi_ref` toward `side`
    /// reaches `check` \[rad\] between sample `i − 1` and sample `i`; `None` if it does not
    /// cross there.
    fn check_angle_crossing(&self, i: usize, side: f64, psi_ref: f64, check: f64) -> Option<f64> {
        let tr = &self.traces;
        let dev = |k: usize| side * (tr.psi[k] - psi_ref);
        let (a, b) = (dev(i.checked_sub(1)?), dev(i));
        (a < check && check <= b).then(|| tr.t[i - 1] + (check - a) / (b - a) * (tr.t[i] - tr.t[i - 1]))
    }

    /// A recorded order is known only to lie between the sample before the one that shows it and
    /// that one. In a zig-zag the counter orders are given when the heading reaches the check
    /// angle, so where that crossing lies in the interval it is the order's instant (the source
    /// says so). The overshoots are measured beyond the heading at the execute: an Otello
    /// 10°/10° zig-zag whose orders were recorded at 1 Hz gave 4.89°, 7.33° and 6.72° at the
    /// sample times, against 5.32°, 7.70° and 7.14°.
    ///
    /// The check angle is the manoeuvre's when the file or format names one, else that of an x/x
    /// zig-zag when the orders alternate with one magnitude.
    fn time_recorded_counter_orders(&self, orders: &mut [RudderOrder], notes: &mut Vec<String>) {
        let tr = &self.traces;
        let mut executes: Vec<usize> = Vec::new();
        for (k, o) in orders.iter().enumerate() {
            let last = executes.last().map(|&e| orders[e].rudder_deg.signum());
            if o.rudder_deg != 0.0 && last != Some(o.rudder_deg.signum()) {
                executes.push(k);
            }
        }
        let (Some(&first), true) = (executes.first(), executes.len() >= 2) else { return };
        let magnitude = orders[first].rudder_deg.abs();
        let check_deg = match &self.manoeuvre {
            Some(Manoeuvre::Zigzag { heading_deg, .. }) => *heading_deg,
            Some(Manoeuvre::Turning { .. }) => return,
            None if executes
                .iter()
                .all(|&k| (orders[k].rudder_deg.abs() - magnitude).abs() <= ZIGZAG_MAGNITUDE_SPREAD * magnitude) =>
            {
                magnitude
            }
            None => return,
        };
        let (check, psi_ref) = (check_deg.to_radians(), tr.psi[orders[first].index]);
        let mut timed = 0;
        for w in executes.windows(2) {
            let (side, o) = (orders[w[0]].rudder_deg.signum(), &mut orders[w[1]]);
            if let Some(t) = self.check_angle_crossing(o.index, side, psi_ref, check) {
                o.t_s = t;
                o.source = "recorded; timed at the check angle".into();
                timed += 1;
            }
        }
        if timed > 0 {
            notes.push(format!(
                "zig-zag: {timed} of the {} recorded counter orders timed where the heading reached the {check_deg}° check angle, between the sample that records the order and the one before",
                executes.len() - 1
            ));
        }
    }

    /// The record the data show, with the rudder orders `orders` as δ_c, for the measures.
    pub fn record(&self, orders: &RudderOrders) -> Record {
        let tr = &self.traces;
        let samples: Vec<Sample> = (0..tr.len())
            .map(|i| Sample {
                t: tr.t[i],
                x: tr.x[i],
                y: tr.y[i],
                psi: tr.psi[i],
                u: tr.u[i],
                v: tr.v[i],
                r: tr.r[i],
                p: tr.p[i],
                phi: tr.phi[i],
                speed: tr.speed(i),
                beta: tr.drift(i),
                delta: tr.delta[i],
                delta_c: orders.delta_c.get(i).copied().unwrap_or(0.0),
                n: tr.n[i],
                n_c: tr.n[i],
                thrust: 0.0,
                power: 0.0,
                forces: Default::default(),
            })
            .collect();
        let t_end = self.span_s();
        Record {
            ship: self.title.clone().unwrap_or_else(|| format!("measured: {}", self.file)),
            lpp_m: self.lpp_m.unwrap_or(0.0),
            approach_speed_mps: if tr.is_empty() { 0.0 } else { tr.speed(0) },
            approach_rps: tr.n.first().copied().unwrap_or(0.0),
            scale: 1.0,
            dt_s: self.dt_s,
            control_dt_s: self.dt_s,
            samples,
            origin_x_m: 0.0,
            max_rudder_rad: f64::INFINITY,
            marks: Vec::new(),
            logs: Vec::new(),
            orders: orders.changes(|t| interpolate(&tr.t, &tr.n, t)),
            end: End { reason: EndReason::Duration, t_s: t_end, message: "end of the measured record".into() },
            slip_clamped: false,
            rpm_capped: None,
        }
    }
}

/// Index of the first sample at least [`HOLD_S`] after sample `a` (the last sample if the record
/// ends first; at least the next one).
fn window_end(t: &[f64], a: usize) -> usize {
    let n = t.len();
    let e = t.partition_point(|&s| s < t[a] + HOLD_S - 1e-9).min(n - 1);
    e.max((a + 1).min(n - 1))
}

/// The mean of `v` over the samples within ±`width`/2 of each sample (running sums).
fn running_mean(t: &[f64], v: &[f64], width: f64) -> Vec<f64> {
    let mut sums = Vec::with_capacity(v.len() + 1);
    sums.push(0.0);
    for &x in v {
        sums.push(sums.last().copied().unwrap_or(0.0) + x);
    }
    (0..v.len())
        .map(|i| {
            let a = t.partition_point(|&s| s < t[i] - 0.5 * width - 1e-9);
            let b = t.partition_point(|&s| s <= t[i] + 0.5 * width + 1e-9);
            (sums[b] - sums[a]) / (b - a) as f64
        })
        .collect()
}

fn median(v: &[f64]) -> f64 {
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    s[s.len() / 2]
}

/// Sets a record's δ_c to the orders (a replay's record carries the measured rudder as its order;
/// the measures must see the same executes as the measured record's).
pub fn apply_orders(rec: &mut Record, orders: &RudderOrders) {
    for s in &mut rec.samples {
        s.delta_c = orders.at(s.t);
    }
    let (t, n): (Vec<f64>, Vec<f64>) = rec.samples.iter().map(|s| (s.t, s.n)).unzip();
    rec.orders = orders.changes(|tq| interpolate(&t, &n, tq));
}

/// The measures a record shows: turning (when it turns to 90°), zig-zag (when it has a counter
/// order) and every pull-out.
#[derive(Debug, Clone, Serialize)]
pub struct RecordMeasures {
    pub turning: Option<crate::measures::TurningMeasures>,
    pub zigzag: Option<crate::measures::ZigzagMeasures>,
    pub pullouts: Vec<crate::measures::PulloutMeasures>,
}

impl RecordMeasures {
    /// The measures of the kind of manoeuvre the record's orders describe
    /// ([`crate::measures::summary::kind`], as `run` classifies): a zig-zag has no advance and a
    /// turn no overshoots, and a spiral or a rapid rudder action neither (a spiral's first step
    /// used to be compared as a turning circle). A record of no recognised kind keeps both.
    pub fn of(rec: &Record) -> RecordMeasures {
        use crate::measures::summary::{Kind, kind};
        let k = kind(rec);
        let turning = matches!(k, Kind::Turning | Kind::Other)
            .then(|| crate::measures::turning(rec).filter(|t| t.advance_m.is_some()))
            .flatten();
        let zigzag = matches!(k, Kind::Zigzag | Kind::Other)
            .then(|| crate::measures::zigzag(rec).filter(|z| z.execute_times_s.len() >= 2))
            .flatten();
        let pullouts =
            if matches!(k, Kind::Turning | Kind::Other) { crate::measures::pullouts(rec) } else { Vec::new() };
        RecordMeasures { turning, zigzag, pullouts }
    }
}

/// An order of `v` \[rad\] at sample `i` of times `t`, found by `source`.
fn order_at(t: &[f64], i: usize, v: f64, source: &str) -> RudderOrder {
    RudderOrder { t_s: t[i], index: i, rudder_deg: v.to_degrees(), source: source.to_string(), rudder_lag_s: None }
}
