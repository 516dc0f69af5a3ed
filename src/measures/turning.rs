//! Turning circle and pull-out measures (MODEL.md §11; IMO MSC.137(76), MSC/Circ.1053 §4.2).
//!
//! Advance and transfer at 90° heading change and the tactical diameter at 180°, of the midship
//! point from the rudder execute, in the axes of the approach heading (the heading at the
//! execute); the steady turn from a circle fit of the midship track through the water; heel; and
//! the residual rate of turn after the rudder is returned to midship (pull-out).
//!
//! Over ground or through the water: advance, transfer and tactical diameter are taken from the
//! recorded track, which is over ground, as a sea trial measures them (IMO MSC.137(76) asks for
//! the trial in deep, unrestricted water without current, where the two are the same; in a
//! current they include its drift). The steady turning diameter is the circle through the water:
//! in a uniform current the ground track of a steady turn is a trochoid, not a circle (the Otello
//! at 0.5 m/s fitted 4.31 L against its 3.50 L in still water at the same speed and rate), so the
//! current's drift is taken out of the track before the fit ([`through_water`]).

use super::{
    Side, execute_instant, first_crossing, has_roll, lerp, mean, order_sign, order_tolerance, per_l, psi_at, tail,
};
use crate::sim::record::{Record, Sample};
use serde::Serialize;
use std::f64::consts::{FRAC_PI_2, PI, TAU};

/// The turning measures of a record (MODEL.md §11). Lengths from the execute position of the
/// midship point; times from the execute. `None` where the record does not reach the point.
#[allow(non_snake_case)]
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TurningMeasures {
    /// Side of the turn, from the sign of the rudder order at the execute.
    pub side: Side,
    /// Rudder order at the execute \[deg\], signed (δ > 0 starboard).
    pub rudder_deg: f64,
    /// Record time of the execute \[s\].
    pub execute_time_s: f64,
    /// Advance: distance along the approach heading at 90° heading change \[m\] and \[L\].
    pub advance_m: Option<f64>,
    pub advance_L: Option<f64>,
    /// Transfer: distance across the approach heading, toward the turn, at 90° \[m\] and \[L\].
    pub transfer_m: Option<f64>,
    pub transfer_L: Option<f64>,
    /// Tactical diameter: distance across the approach heading at 180° \[m\] and \[L\].
    pub tactical_diameter_m: Option<f64>,
    pub tactical_diameter_L: Option<f64>,
    /// Times from the execute to 90° and 180° heading change \[s\].
    pub time_90_s: Option<f64>,
    pub time_180_s: Option<f64>,
    /// Steady turning diameter from a least-squares circle fit of the steady track through the
    /// water ([`through_water`]) \[m\] and \[L\]; `None` where the fit is not that of the turn
    /// (off 2V/r by more than [`MAX_FIT_TO_KINEMATIC`]).
    pub steady_diameter_m: Option<f64>,
    pub steady_diameter_L: Option<f64>,
    /// Mean speed in the steady turn [m/s] and its ratio to the approach speed V/V0.
    pub steady_speed_mps: Option<f64>,
    pub steady_speed_ratio: Option<f64>,
    /// Mean drift angle in the steady turn, in the sense of the turn (positive: bow inside) \[deg\].
    pub steady_drift_deg: Option<f64>,
    /// Mean rate of turn in the steady turn, in the sense of the turn [deg/s].
    pub steady_rate_degps: Option<f64>,
    /// First peak of inward heel (toward the turn side), before 90° heading change \[deg\], > 0.
    pub first_inward_heel_deg: Option<f64>,
    /// Mean outward heel in the steady turn (positive: heeled away from the turn) \[deg\].
    pub steady_heel_deg: Option<f64>,
    /// Largest |heel| from the execute to the end of the record (a pull-out included) \[deg\].
    /// The heel measures are `None` for a record without roll ([`super::has_roll`]).
    pub max_heel_deg: Option<f64>,
}

/// The pull-out after one turn (MODEL.md §11): the rudder order returned to midship.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PulloutMeasures {
    /// Side of the turn before the return.
    pub side: Side,
    /// Record time at which the order returned to midship \[s\].
    pub return_time_s: f64,
    /// Length of the pull-out segment analysed (to the next order or the end) \[s\].
    pub duration_s: f64,
    /// Rate of turn at the return [deg/s], signed (r > 0 to starboard).
    pub rate_at_return_degps: f64,
    /// Residual rate of turn: mean over the last 10 % of the pull-out segment [deg/s], signed.
    /// Not decaying to zero means the ship is dynamically (straight-line) unstable.
    pub residual_rate_degps: f64,
    /// The residual rate in the sense of the preceding turn [deg/s] (positive: still turning
    /// the same way).
    pub residual_rate_in_turn_sense_degps: f64,
    /// The residual rate is settled: it is near zero (at most [`NEAR_ZERO_FRACTION`] of the rate
    /// at the return), or it had stopped changing (the means over the segment's last 10 % and
    /// over as long a window a tenth or [`SETTLE_CHECK_L_PER_U`] earlier, whichever is longer,
    /// differ by at most [`SETTLED_FRACTION`] of it). Not settled, the
    /// "residual" rate is a decay still under way, not a sign of instability: the 7 m KVLCC2
    /// model shows 0.17 °/s after the default 20 L/U0, falling to 0.001 °/s by 100 L/U0 (its
    /// port pull-out, −1.0 °/s, is settled: the set is unstable to port). Hold it longer.
    pub settled: bool,
}

/// A residual rate this small against the rate at the return counts as zero (a choice).
pub const NEAR_ZERO_FRACTION: f64 = 0.02;
/// The largest change of the residual between the last two tenths of a pull-out, as a fraction
/// of itself, for it to count as settled (a choice; an exponential decay with the time constant
/// of the KVLCC2's starboard pull-out changes by 13 % there).
pub const SETTLED_FRACTION: f64 = 0.05;
/// The settling check compares the residual with the rate at least this many L/U0 before it (a
/// choice: the tenth before the last of the default 20 L/U0 hold). A shorter hold cannot show a
/// settled rate: after a 5 s hold the Otello's 0.57 °/s, still decaying to 0.0006 °/s, read as
/// settled because its last two half-seconds agreed.
pub const SETTLE_CHECK_L_PER_U: f64 = 2.0;

/// Index of the rudder execute (MODEL.md §11): the first sample whose order departs from the
/// initial one, or sample 0 if the order at t = 0 is already non-zero (the KVLCC2 reference
/// runs, DATA.md §3, measure from t = 0 with the rudder ordered at t = 0).
pub fn execute_index(samples: &[Sample]) -> Option<usize> {
    let first = samples.first()?;
    let tol = order_tolerance(samples);
    if order_sign(first.delta_c, tol) != 0 {
        return Some(0);
    }
    samples.iter().position(|s| (s.delta_c - first.delta_c).abs() > tol)
}

/// End (exclusive) of the hold that starts at `exec`: the first later sample whose order is no
/// longer on the turn side (returned to midship or reversed).
fn hold_end(samples: &[Sample], exec: usize, side: Side, tol: f64) -> usize {
    let s = side.sign() as i8;
    (exec..samples.len()).find(|&i| order_sign(samples[i].delta_c, tol) != s).unwrap_or(samples.len())
}

/// The turning measures of a record (MODEL.md §11, IMO MSC.137(76) §5.3.1).
///
/// `None` if the record is empty or has no rudder execute. The steady turn is the part of the
/// hold after 360° heading change if at least [`MIN_STEADY_ARC_DEG`] of it lie there, else the
/// last 180° of the hold; with less than 180° the steady values are `None`. The steady diameter
/// is also `None` where the circle fit disagrees with 2V/r of the same samples by more than a
/// factor [`MAX_FIT_TO_KINEMATIC`] (see [`checked_diameter`]).
pub fn turning(rec: &Record) -> Option<TurningMeasures> {
    if super::diverged(rec) {
        return None;
    }
    turn_from(rec, execute_index(&rec.samples)?)
}

/// The turning measures of every turn in the record, in order: the first as [`turning`] finds
/// it, then each later hold to one side that follows a return to midship or a reversal (a
/// pull-out test's turn to the other side). Each turn's measures are from its own execute, its
/// largest heel to the end of the record.
pub fn turns(rec: &Record) -> Vec<TurningMeasures> {
    if super::diverged(rec) {
        return Vec::new();
    }
    let s = rec.samples.as_slice();
    let tol = order_tolerance(s);
    let mut out = Vec::new();
    let mut next = execute_index(s);
    while let Some(exec) = next {
        let Some(m) = turn_from(rec, exec) else { break };
        let end = hold_end(s, exec, m.side, tol);
        out.push(m);
        next = (end..s.len()).find(|&i| order_sign(s[i].delta_c, tol) != 0);
    }
    out
}

/// The measures of the turn whose execute is first seen at sample `exec`. They are taken from
/// the execute itself, interpolated between the samples around it when the order fell between
/// them (an order given `at` an instant, or a coarse control step): from the sample after it the
/// advance of a turn ordered 1.95 s before a 2 s sample came out 2.9 % short.
fn turn_from(rec: &Record, exec: usize) -> Option<TurningMeasures> {
    let s = rec.samples.as_slice();
    let e = &s[exec];
    let tol = order_tolerance(s);
    let side = Side::of(f64::from(order_sign(e.delta_c, tol)))?;
    let sign = side.sign();
    let end = hold_end(s, exec, side, tol);
    let hold = &s[exec..end];
    let at = execute_instant(rec, exec);
    let psi0 = psi_at(s, &at);

    let turned = |p: &Sample| sign * (p.psi - psi0);
    let (ch, sh) = (psi0.cos(), psi0.sin());
    // Along and across (toward the turn) the approach heading, from the execute position.
    let along = |x: f64, y: f64| (x - at.x) * ch + (y - at.y) * sh;
    let across = |x: f64, y: f64| sign * (-(x - at.x) * sh + (y - at.y) * ch);

    let c90 = first_crossing(hold, 0, hold.len(), FRAC_PI_2, turned);
    let c180 = first_crossing(hold, 0, hold.len(), PI, turned);
    let advance_m = c90.map(|c| along(c.x, c.y));
    let transfer_m = c90.map(|c| across(c.x, c.y));
    let tactical_m = c180.map(|c| across(c.x, c.y));

    let steady = steady_part(hold, turned);
    let steady_speed_mps = steady.and_then(|p| mean(p.iter().map(|q| q.speed)));
    let steady_rate = steady.and_then(|p| mean(p.iter().map(|q| sign * q.r)));
    let fitted_m =
        steady.map(|p| through_water(p, rec.origin_x_m)).and_then(|p| circle_fit_points(&p)).map(|c| 2.0 * c.radius);
    let steady_diameter_m = checked_diameter(fitted_m, steady_speed_mps, steady_rate);
    let v0 = if rec.approach_speed_mps > 0.0 { rec.approach_speed_mps } else { e.speed };
    let heel_window = &hold[..c90.map_or(hold.len(), |c| c.index + 1)];
    // Without roll there is no heel to measure (not a heel of 0°).
    let roll = has_roll(rec);

    Some(TurningMeasures {
        side,
        rudder_deg: e.delta_c.to_degrees(),
        execute_time_s: at.t,
        advance_m,
        advance_L: advance_m.and_then(|m| per_l(m, rec)),
        transfer_m,
        transfer_L: transfer_m.and_then(|m| per_l(m, rec)),
        tactical_diameter_m: tactical_m,
        tactical_diameter_L: tactical_m.and_then(|m| per_l(m, rec)),
        time_90_s: c90.map(|c| c.t - at.t),
        time_180_s: c180.map(|c| c.t - at.t),
        steady_diameter_m,
        steady_diameter_L: steady_diameter_m.and_then(|m| per_l(m, rec)),
        steady_speed_mps,
        steady_speed_ratio: steady_speed_mps.filter(|_| v0 > 0.0).map(|v| v / v0),
        steady_drift_deg: steady.and_then(|p| mean(p.iter().map(|q| sign * q.beta))).map(f64::to_degrees),
        steady_rate_degps: steady_rate.map(f64::to_degrees),
        first_inward_heel_deg: first_inward_heel(heel_window, sign).map(f64::to_degrees).filter(|_| roll),
        steady_heel_deg: steady
            .filter(|_| roll)
            .and_then(|p| mean(p.iter().map(|q| -sign * q.phi)))
            .map(f64::to_degrees),
        max_heel_deg: s[exec..]
            .iter()
            .map(|q| q.phi.abs())
            .filter(|a| a.is_finite() && roll)
            .reduce(f64::max)
            .map(f64::to_degrees),
    })
}

/// The least heading change of the steady part taken after 360° \[deg\] (a choice). A pull-out
/// returns the rudder at 360°, so the hold runs a few samples past it: a circle fitted to that
/// sliver of a measured track gave the Otello a "steady diameter" of 0.010 L against the 4.6 L
/// of its rate and speed. Less than this after 360°, the last 180° of the hold are taken instead.
pub const MIN_STEADY_ARC_DEG: f64 = 90.0;
/// The fewest samples a steady part may have (a choice: a circle through a handful of noisy
/// positions says nothing; a 90° arc sampled at 1 Hz has hundreds).
pub const MIN_STEADY_SAMPLES: usize = 10;
/// The largest factor between the fitted steady diameter and 2V/r of the same samples (a choice:
/// they agree to 1 % on the simulated turns, in a current too, since the circle is fitted through
/// the water).
pub const MAX_FIT_TO_KINEMATIC: f64 = 1.5;

/// The steady part of a held turn: after 360° heading change if it turns [`MIN_STEADY_ARC_DEG`]
/// beyond, else the last 180° of the hold; `None` under 180° or with fewer than
/// [`MIN_STEADY_SAMPLES`] samples.
fn steady_part(hold: &[Sample], turned: impl Fn(&Sample) -> f64 + Copy) -> Option<&[Sample]> {
    let last = turned(hold.last()?);
    let level = if last >= TAU + MIN_STEADY_ARC_DEG.to_radians() {
        TAU
    } else if last >= PI {
        last - PI
    } else {
        return None;
    };
    let start = first_crossing(hold, 0, hold.len(), level, turned)?.index;
    let part = &hold[start..];
    (part.len() >= MIN_STEADY_SAMPLES).then_some(part)
}

/// The fitted steady diameter \[m\] if it agrees within a factor [`MAX_FIT_TO_KINEMATIC`] with
/// the kinematic one, 2V/r from the mean speed and rate of turn (in the turn's sense) of the same
/// samples: a steady turn's track radius is V/r, so a fit far from it fitted noise, not the turn.
/// Without a positive speed and rate to check against, the fit stands.
pub fn checked_diameter(fitted_m: Option<f64>, speed_mps: Option<f64>, rate_radps: Option<f64>) -> Option<f64> {
    let fitted = fitted_m?;
    match (speed_mps, rate_radps) {
        (Some(v), Some(r)) if v > 0.0 && r.abs() > 0.0 => {
            let ratio = fitted / (2.0 * v / r.abs());
            (1.0 / MAX_FIT_TO_KINEMATIC..=MAX_FIT_TO_KINEMATIC).contains(&ratio).then_some(fitted)
        }
        _ => Some(fitted),
    }
}

/// The largest change of the velocity's direction between two samples \[rad\] over which the
/// displacement through the water is integrated (a choice: a coarser record cannot show it).
const MAX_TURN_PER_SAMPLE_RAD: f64 = 0.5;

/// The midship track of `part` through the water (north, east) \[m\]: the recorded track, which
/// is over ground, less the drift of a uniform current.
///
/// A uniform current adds its velocity c to the kinematics and changes nothing else (MODEL.md §1,
/// Fossen's Property 8.1): the position over ground is p(t) = p₀ + W(t) + c t, with W the
/// displacement of the velocities through the water (u, v at midship, turned by ψ). W is
/// integrated from the samples (the trapezoid rule, corrected by tan h / h for the velocity's
/// turn 2h between them, which makes it exact in a steady turn), and c is the least-squares
/// slope of p − W against t, so that noise in the positions averages out. The result is
/// p − c (t − t̄). Where the velocities are over ground (measured data), W is the track itself
/// and c is zero. A part with a non-finite value, or sampled too coarsely to integrate
/// ([`MAX_TURN_PER_SAMPLE_RAD`]), is left over ground.
pub fn through_water(part: &[Sample], origin_x_m: f64) -> Vec<(f64, f64)> {
    let ground: Vec<(f64, f64)> = part.iter().map(|s| (s.x, s.y)).collect();
    let water_velocity = |s: &Sample| {
        let v = s.v - origin_x_m * s.r;
        let (sin, cos) = s.psi.sin_cos();
        (s.u * cos - v * sin, s.u * sin + v * cos)
    };
    let finite = |s: &Sample| [s.t, s.x, s.y, s.psi, s.u, s.v, s.r].iter().all(|x| x.is_finite());
    if part.len() < 3 || !part.iter().all(finite) {
        return ground;
    }
    // W at each sample, from the first.
    let mut w = Vec::with_capacity(part.len());
    w.push((0.0, 0.0));
    for pair in part.windows(2) {
        let (a, b) = (water_velocity(&pair[0]), water_velocity(&pair[1]));
        let turn = (a.0 * b.1 - a.1 * b.0).atan2(a.0 * b.0 + a.1 * b.1);
        if turn.abs() > MAX_TURN_PER_SAMPLE_RAD {
            return ground;
        }
        let h = 0.5 * turn;
        let factor = if h.abs() > 1e-9 { h.tan() / h } else { 1.0 };
        let dt = pair[1].t - pair[0].t;
        let last = w[w.len() - 1];
        w.push((last.0 + factor * 0.5 * (a.0 + b.0) * dt, last.1 + factor * 0.5 * (a.1 + b.1) * dt));
    }
    let n = part.len() as f64;
    let t_mean = part.iter().map(|s| s.t).sum::<f64>() / n;
    let drift: Vec<(f64, f64)> = ground.iter().zip(&w).map(|(p, q)| (p.0 - q.0, p.1 - q.1)).collect();
    let (e_x, e_y) = (drift.iter().map(|d| d.0).sum::<f64>() / n, drift.iter().map(|d| d.1).sum::<f64>() / n);
    let (mut stt, mut stx, mut sty) = (0.0, 0.0, 0.0);
    for (s, d) in part.iter().zip(&drift) {
        let dt = s.t - t_mean;
        stt += dt * dt;
        stx += dt * (d.0 - e_x);
        sty += dt * (d.1 - e_y);
    }
    if stt <= 0.0 {
        return ground;
    }
    let c = (stx / stt, sty / stt);
    part.iter().zip(&ground).map(|(s, p)| (p.0 - c.0 * (s.t - t_mean), p.1 - c.1 * (s.t - t_mean))).collect()
}

/// A fitted circle: centre (north, east) and radius \[m\].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Circle {
    pub x: f64,
    pub y: f64,
    pub radius: f64,
}

/// Least-squares circle through the midship track (Kåsa 1976): minimises
/// Σ (x² + y² + D x + E y + F)², on coordinates centred on their mean for conditioning. `None` for fewer than three
/// points or a (near) straight track.
pub fn circle_fit(samples: &[Sample]) -> Option<Circle> {
    let pts: Vec<(f64, f64)> = samples.iter().map(|s| (s.x, s.y)).collect();
    circle_fit_points(&pts)
}

/// [`circle_fit`] of points (north, east) \[m\]; non-finite points are left out.
pub fn circle_fit_points(points: &[(f64, f64)]) -> Option<Circle> {
    let pts: Vec<(f64, f64)> = points.iter().copied().filter(|p| p.0.is_finite() && p.1.is_finite()).collect();
    if pts.len() < 3 {
        return None;
    }
    let n = pts.len() as f64;
    let (mx, my) = (pts.iter().map(|p| p.0).sum::<f64>() / n, pts.iter().map(|p| p.1).sum::<f64>() / n);
    let (mut suu, mut svv, mut suv, mut suz, mut svz, mut sz) = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
    for &(x, y) in &pts {
        let (u, v) = (x - mx, y - my);
        let z = u * u + v * v;
        suu += u * u;
        svv += v * v;
        suv += u * v;
        suz += u * z;
        svz += v * z;
        sz += z;
    }
    // With centred data Σu = Σv = 0: F = −Σz/n and a 2×2 system for D, E.
    let det = suu * svv - suv * suv;
    if det.is_nan() || det.abs() <= 1e-12 * (suu * svv).max(f64::MIN_POSITIVE) {
        return None;
    }
    let d = (-suz * svv + svz * suv) / det;
    let e = (-svz * suu + suz * suv) / det;
    let f = -sz / n;
    let r2 = 0.25 * (d * d + e * e) - f;
    (r2 > 0.0 && r2.is_finite()).then(|| Circle { x: mx - 0.5 * d, y: my - 0.5 * e, radius: r2.sqrt() })
}

/// The first peak of inward heel (sign·φ > 0) in the window \[rad\]: its maximum, `None` if the
/// ship never heels inward there.
fn first_inward_heel(window: &[Sample], sign: f64) -> Option<f64> {
    window.iter().map(|s| sign * s.phi).filter(|h| h.is_finite()).reduce(f64::max).filter(|&h| h > 0.0)
}

/// Every pull-out in the record (MODEL.md §11, "each side"): each segment where the rudder order
/// is at midship after having been held to one side, up to the next order or the end.
pub fn pullouts(rec: &Record) -> Vec<PulloutMeasures> {
    if super::diverged(rec) {
        return Vec::new();
    }
    const LAST_FRACTION: f64 = 0.1;
    const MIN_SAMPLES: usize = 2;
    let s = rec.samples.as_slice();
    let tol = order_tolerance(s);
    let mut out = Vec::new();
    let mut i = 1;
    while i < s.len() {
        let before = order_sign(s[i - 1].delta_c, tol);
        if before != 0 && order_sign(s[i].delta_c, tol) == 0 {
            let end = (i..s.len()).find(|&j| order_sign(s[j].delta_c, tol) != 0).unwrap_or(s.len());
            let seg = &s[i..end];
            if let Some(side) = Side::of(f64::from(before))
                && seg.len() >= MIN_SAMPLES
                && let Some(res) = mean(tail(seg, LAST_FRACTION).iter().map(|q| q.r))
            {
                // The rate as long before as the ship needs to show a change, for the settling
                // check: the tenth before the last, or SETTLE_CHECK_L_PER_U earlier if that is
                // longer; none when the hold is too short to tell.
                let last = tail(seg, LAST_FRACTION);
                let (t_end, t_last) = (seg[seg.len() - 1].t, last[0].t);
                let gap = (t_end - t_last).max(SETTLE_CHECK_L_PER_U * rec.lpp_m / rec.approach_speed_mps);
                let previous = (t_last - gap >= seg[0].t)
                    .then(|| mean(seg.iter().filter(|q| q.t >= t_last - gap && q.t <= t_end - gap).map(|q| q.r)))
                    .flatten();
                // The return itself, between the samples around it when the order fell between
                // them (as a turn's execute).
                let back = execute_instant(rec, i);
                let rate_at_return = lerp(s[i - 1].r, s[i].r, back.fraction);
                let settled = res.abs() <= NEAR_ZERO_FRACTION * rate_at_return.abs()
                    || previous.is_some_and(|p| (res - p).abs() <= SETTLED_FRACTION * res.abs());
                out.push(PulloutMeasures {
                    side,
                    return_time_s: back.t,
                    duration_s: seg[seg.len() - 1].t - back.t,
                    rate_at_return_degps: rate_at_return.to_degrees(),
                    residual_rate_degps: res.to_degrees(),
                    residual_rate_in_turn_sense_degps: (side.sign() * res).to_degrees(),
                    settled,
                });
            }
            i = end;
        } else {
            i += 1;
        }
    }
    out
}

/// The first pull-out of the record (see [`pullouts`]); `None` if the rudder never returns to
/// midship after a turn.
pub fn pullout(rec: &Record) -> Option<PulloutMeasures> {
    pullouts(rec).into_iter().next()
}

#[cfg(test)]
mod tests {
    use super::super::testing::{record, sample};
    use super::*;

    const R: f64 = 500.0;
    const U: f64 = 5.0;
    const L: f64 = 100.0;

    /// A straight run on heading `psi0` for `t0` seconds, then an exact circle of radius R to
    /// `side` starting instantly at the execute, turning `turn` radians, at speed U. Drift β,
    /// heel φ(t from execute) given.
    fn circle_record(psi0: f64, side: f64, t0: f64, turn: f64, beta: f64, phi: impl Fn(f64) -> f64) -> Record {
        let dt = 0.25;
        let rate = U / R;
        let n = ((t0 + turn / rate) / dt).round() as usize + 1;
        let (x_e, y_e) = (U * t0 * psi0.cos(), U * t0 * psi0.sin());
        let samples = (0..n)
            .map(|i| {
                let t = i as f64 * dt;
                let mut s = if t < t0 {
                    sample(t, U * t * psi0.cos(), U * t * psi0.sin(), psi0, U, 0.0, 0.0)
                } else {
                    let th = rate * (t - t0);
                    // Along a, across c (toward the turn), rotated into north/east.
                    let (a, c) = (R * th.sin(), side * R * (1.0 - th.cos()));
                    let x = x_e + a * psi0.cos() - c * psi0.sin();
                    let y = y_e + a * psi0.sin() + c * psi0.cos();
                    let mut s = sample(t, x, y, psi0 + side * th, U, side * rate, side * 35f64.to_radians());
                    s.beta = side * beta;
                    s.phi = side * phi(t - t0);
                    s
                };
                if t < t0 {
                    s.delta_c = 0.0;
                }
                s
            })
            .collect();
        record(samples, L, U)
    }

    /// Inward to 2° at 10 s, outward to −4° by 30 s, then −4° (in the sense of the turn).
    fn heel(t: f64) -> f64 {
        let d = if t < 10.0 {
            0.2 * t
        } else if t < 30.0 {
            2.0 - 0.3 * (t - 10.0)
        } else {
            -4.0
        };
        d.to_radians()
    }

    fn close(a: Option<f64>, b: f64, tol: f64) -> bool {
        a.is_some_and(|a| (a - b).abs() <= tol)
    }

    #[test]
    fn exact_circle_gives_advance_transfer_tactical_of_radius() {
        for (psi0, side) in [(0.0, 1.0), (0.0, -1.0), (30f64.to_radians(), -1.0), (-2.0, 1.0)] {
            let rec = circle_record(psi0, side, 20.0, 3.0 * TAU, 0.1, heel);
            let m = turning(&rec).expect("a turn");
            assert_eq!(m.side, if side > 0.0 { Side::Starboard } else { Side::Port });
            assert!((m.execute_time_s - 20.0).abs() < 1e-9, "execute {}", m.execute_time_s);
            // Linear interpolation of a chord: error ≤ R (1 − cos(dθ/2)) ≈ R dθ²/8 ≈ 4e-4 m.
            let tol = 1e-3;
            assert!(close(m.advance_m, R, tol), "{psi0} {side} advance {:?}", m.advance_m);
            assert!(close(m.transfer_m, R, tol), "transfer {:?}", m.transfer_m);
            assert!(close(m.tactical_diameter_m, 2.0 * R, tol), "tactical {:?}", m.tactical_diameter_m);
            assert!(close(m.advance_L, R / L, 1e-5) && close(m.tactical_diameter_L, 2.0 * R / L, 1e-5));
            let quarter = FRAC_PI_2 * R / U;
            assert!(close(m.time_90_s, quarter, 1e-6) && close(m.time_180_s, 2.0 * quarter, 1e-6));
            assert!(close(m.steady_diameter_m, 2.0 * R, 1e-6), "steady {:?}", m.steady_diameter_m);
            assert!(close(m.steady_speed_ratio, 1.0, 1e-12));
            assert!(close(m.steady_drift_deg, 0.1f64.to_degrees(), 1e-9));
            assert!(close(m.steady_rate_degps, (U / R).to_degrees(), 1e-9));
            assert!(close(m.first_inward_heel_deg, 2.0, 1e-9), "inward {:?}", m.first_inward_heel_deg);
            assert!(close(m.steady_heel_deg, 4.0, 1e-9), "steady heel {:?}", m.steady_heel_deg);
            assert!(close(m.max_heel_deg, 4.0, 1e-9));
        }
    }

    #[test]
    fn order_at_t0_executes_at_t0_and_partial_turn_has_no_tactical() {
        // Turn only 120°: advance and transfer exist, tactical diameter and steady values do not.
        let rec = circle_record(0.0, 1.0, 0.0, 120f64.to_radians(), 0.0, |_| 0.0);
        let m = turning(&rec).expect("a turn");
        assert_eq!(m.execute_time_s, 0.0);
        assert!(close(m.advance_m, R, 1e-3));
        assert_eq!(m.tactical_diameter_m, None);
        assert_eq!(m.steady_diameter_m, None);
        assert_eq!(m.first_inward_heel_deg, None);
    }

    #[test]
    fn steady_part_uses_last_half_turn_below_360() {
        // Turn 300°: the steady part is 120°..300°, still the exact circle.
        let rec = circle_record(0.0, -1.0, 5.0, 300f64.to_radians(), 0.0, |_| 0.0);
        let m = turning(&rec).expect("a turn");
        assert!(close(m.steady_diameter_m, 2.0 * R, 1e-6));
    }

    /// Deterministic noise in ±`amplitude`, different for each `i`.
    fn noise(i: usize, amplitude: f64) -> f64 {
        let h = (i as f64 * 12.9898).sin() * 43_758.545_3;
        2.0 * amplitude * (h - h.floor() - 0.5)
    }

    #[test]
    fn a_turn_held_just_past_360_fits_the_last_half_turn_not_the_sliver() {
        // A pull-out returns the rudder at 360°: 1° of noisy track lies after it. Fitted alone,
        // that sliver is no circle of radius R (the Otello's measured pull-out read 0.010 L).
        let mut rec = circle_record(0.0, 1.0, 10.0, TAU + 1f64.to_radians(), 0.0, |_| 0.0);
        for (i, s) in rec.samples.iter_mut().enumerate() {
            s.x += noise(i, 0.5);
            s.y += noise(i + 7919, 0.5);
        }
        let sliver: Vec<Sample> = rec.samples.iter().filter(|s| s.psi >= TAU).cloned().collect();
        assert!(sliver.len() < MIN_STEADY_SAMPLES, "{} samples after 360°", sliver.len());
        let garbage = circle_fit(&sliver).map(|c| 2.0 * c.radius);
        assert!(!close(garbage, 2.0 * R, 0.2 * R), "the sliver alone fits {garbage:?}");
        let m = turning(&rec).expect("a turn");
        assert!(close(m.steady_diameter_m, 2.0 * R, 0.01 * R), "steady {:?}", m.steady_diameter_m);
        assert!(close(m.steady_rate_degps, (U / R).to_degrees(), 1e-9));
    }

    #[test]
    fn a_fitted_diameter_far_from_2v_over_r_is_refused() {
        // The track is a circle of diameter 2R, but the recorded speed says 2V/r = 6R: one of
        // them is wrong, and no steady diameter is given. Within the factor the fit stands.
        let mut rec = circle_record(0.0, -1.0, 5.0, 3.0 * TAU, 0.0, |_| 0.0);
        rec.samples.iter_mut().for_each(|s| s.speed *= 3.0);
        assert_eq!(turning(&rec).expect("a turn").steady_diameter_m, None);
        assert_eq!(checked_diameter(Some(1000.0), Some(5.0), Some(0.011)), Some(1000.0));
        assert_eq!(checked_diameter(Some(1000.0), Some(5.0), Some(0.03)), None);
        assert_eq!(checked_diameter(Some(1000.0), None, Some(0.03)), Some(1000.0));
    }

    /// In a uniform current c the ground track of a steady turn is the circle plus c t, a
    /// trochoid; the velocities through the water are those of the circle. The steady diameter
    /// is the circle's, 2R (a fit of the ground track is not), and advance and transfer are
    /// over ground: the circle's plus the drift from the execute to 90°.
    #[test]
    fn the_steady_diameter_is_fitted_through_the_water() {
        let (cx, cy) = (0.3, -0.4);
        let mut rec = circle_record(0.0, 1.0, 10.0, 3.0 * TAU, 0.0, |_| 0.0);
        for s in &mut rec.samples {
            s.x += cx * s.t;
            s.y += cy * s.t;
        }
        let ground = circle_fit(&rec.samples[1000..]).map(|c| 2.0 * c.radius);
        assert!(!close(ground, 2.0 * R, 0.01 * R), "the trochoid fits {ground:?}");
        let m = turning(&rec).expect("a turn");
        assert!(close(m.steady_diameter_m, 2.0 * R, 1e-6), "steady {:?}", m.steady_diameter_m);
        let t90 = m.time_90_s.unwrap();
        assert!(close(m.advance_m, R + cx * t90, 1e-3), "{:?}", m.advance_m);
        assert!(close(m.transfer_m, R + cy * t90, 1e-3), "{:?}", m.transfer_m);
        // Noise in the positions averages out of the current's estimate.
        for (i, s) in rec.samples.iter_mut().enumerate() {
            s.x += noise(i, 0.5);
            s.y += noise(i + 7919, 0.5);
        }
        let m = turning(&rec).expect("a turn");
        assert!(close(m.steady_diameter_m, 2.0 * R, 0.002 * R), "noisy: {:?}", m.steady_diameter_m);
    }

    #[test]
    fn circle_fit_recovers_offset_circle() {
        let pts: Vec<Sample> = (0..50)
            .map(|i| {
                let a = 0.05 * i as f64;
                sample(0.0, 1000.0 + 30.0 * a.cos(), -400.0 + 30.0 * a.sin(), 0.0, 0.0, 0.0, 0.0)
            })
            .collect();
        let c = circle_fit(&pts).expect("a circle");
        assert!((c.x - 1000.0).abs() < 1e-6 && (c.y + 400.0).abs() < 1e-6 && (c.radius - 30.0).abs() < 1e-6);
        let line: Vec<Sample> = (0..10).map(|i| sample(0.0, i as f64, 2.0 * i as f64, 0.0, 0.0, 0.0, 0.0)).collect();
        assert!(circle_fit(&line).is_none());
    }

    #[test]
    fn no_execute_or_empty_record_gives_none() {
        assert!(turning(&record(Vec::new(), L, U)).is_none());
        let straight: Vec<Sample> = (0..10).map(|i| sample(i as f64, U * i as f64, 0.0, 0.0, U, 0.0, 0.0)).collect();
        assert!(turning(&record(straight, L, U)).is_none());
        assert!(pullout(&record(Vec::new(), L, U)).is_none());
    }

    /// Turn held 100 s at rate r0, then rudder to midship: r decays to `residual` with τ = 30 s.
    fn pullout_record(side: f64, residual: f64) -> Record {
        let r0 = side * 0.01;
        let samples = (0..4000)
            .map(|i| {
                let t = 0.1 * i as f64;
                if t < 100.0 {
                    sample(t, 0.0, 0.0, r0 * t, U, r0, side * 0.35)
                } else {
                    let r = residual + (r0 - residual) * (-(t - 100.0) / 30.0).exp();
                    sample(t, 0.0, 0.0, 0.0, U, r, 0.0)
                }
            })
            .collect();
        record(samples, L, U)
    }

    #[test]
    fn pullout_residual_rate_is_the_settled_rate() {
        // Stable: decays to zero (e^{-9} of 0.57°/s left at the end ≈ 7e-5 °/s).
        let stable = pullout(&pullout_record(1.0, 0.0)).expect("a pull-out");
        assert_eq!(stable.side, Side::Starboard);
        assert!((stable.return_time_s - 100.0).abs() < 1e-9);
        assert!(stable.residual_rate_degps.abs() < 2e-4, "{}", stable.residual_rate_degps);
        assert!((stable.rate_at_return_degps - 0.01f64.to_degrees()).abs() < 1e-3);
        // Unstable to port: settles at −0.003 rad/s, still turning to port.
        let unstable = pullout(&pullout_record(-1.0, -0.003)).expect("a pull-out");
        assert_eq!(unstable.side, Side::Port);
        assert!((unstable.residual_rate_degps - (-0.003f64).to_degrees()).abs() < 2e-3);
        assert!(unstable.residual_rate_in_turn_sense_degps > 0.15);
    }

    #[test]
    fn a_residual_rate_still_decaying_is_not_settled() {
        // Both records above have settled (9 τ into the pull-out; the first near zero, the second
        // at its −0.003 rad/s). Cut after 1 τ, the stable one is still decaying from a rate far
        // from zero: its "residual" is no residual.
        assert!(pullout(&pullout_record(1.0, 0.0)).expect("a pull-out").settled);
        assert!(pullout(&pullout_record(-1.0, -0.003)).expect("a pull-out").settled);
        let mut early = pullout_record(1.0, 0.0);
        early.samples.retain(|s| s.t <= 130.0);
        let p = pullout(&early).expect("a pull-out");
        assert!(!p.settled, "{p:?}");
        assert!(p.residual_rate_degps > 0.1, "one τ in, about a third of 0.57 °/s is left: {p:?}");
        // Cut 5 s (a sixth of τ, a quarter of L/U) in, the last two tenths of the hold agree to
        // 2 %, but the hold is too short to show a settled rate.
        let mut short = pullout_record(-1.0, -0.003);
        short.samples.retain(|s| s.t <= 105.0);
        let p = pullout(&short).expect("a pull-out");
        assert!(!p.settled, "{p:?}");
    }

    #[test]
    fn pullouts_found_on_each_side() {
        let mut s = pullout_record(1.0, 0.0).samples;
        let t_off = s.last().map_or(0.0, |q| q.t) + 0.1;
        s.extend(pullout_record(-1.0, 0.0).samples.into_iter().map(|mut q| {
            q.t += t_off;
            q
        }));
        let all = pullouts(&record(s, L, U));
        assert_eq!(all.iter().map(|p| p.side).collect::<Vec<_>>(), vec![Side::Starboard, Side::Port]);
    }
}
