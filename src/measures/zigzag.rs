//! Zig-zag measures (MODEL.md §11; IMO MSC.137(76) §4.2.2, MSC/Circ.1053 §3.3).
//!
//! The executes are the rudder orders: the first non-zero order, then every reversal of its
//! sign. The k-th overshoot angle is the heading excursion, after execute k+1 (the k-th counter
//! rudder), beyond the heading deviation at which that execute happened (the *check angle*,
//! measured from the record rather than assumed to be the nominal x°). The initial turning
//! distance is the track run by the midship point from the first execute to 10° heading change.

use super::{Crossing, Side, execute_instant, first_crossing, order_sign, order_tolerance, per_l, psi_at};
use crate::sim::record::{Record, Sample};
use serde::Serialize;

/// Heading change that ends the initial turning phase (IMO MSC.137(76) §5.3.2: 10°).
const INITIAL_TURNING_HEADING_RAD: f64 = 10.0 * std::f64::consts::PI / 180.0;

/// The zig-zag measures of a record (MODEL.md §11). Times are record times unless named as
/// intervals; angles in degrees.
#[allow(non_snake_case)]
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ZigzagMeasures {
    /// Side of the first rudder order.
    pub first_side: Side,
    /// Largest rudder order magnitude from the first execute on \[deg\] (the x of an x/y zig-zag).
    pub rudder_deg: f64,
    /// Record times of the executes 1..n \[s\].
    pub execute_times_s: Vec<f64>,
    /// Check angle of each counter-rudder execute 2..n: the heading deviation from the initial
    /// heading, toward the previous rudder side, at which the execute happened \[deg\].
    pub check_angles_deg: Vec<f64>,
    /// Overshoot angles 1..m \[deg\], ≥ 0; only completed ones (the heading turned back).
    pub overshoots_deg: Vec<f64>,
    /// Record times of the heading extrema that define the overshoots \[s\].
    pub overshoot_times_s: Vec<f64>,
    /// The overshoot after the last execute when the record ends before the heading turns back:
    /// the excursion beyond the check angle so far \[deg\], a lower bound. Not in
    /// `overshoots_deg`, so no criterion uses it.
    pub unfinished_overshoot_deg: Option<f64>,
    /// Time from the 1st to the 3rd execute (one rudder cycle) \[s\].
    pub period_s: Option<f64>,
    /// Time from the 1st to the 2nd execute \[s\].
    pub time_to_second_execute_s: Option<f64>,
    /// Track distance of the midship point from the 1st execute to 10° heading change \[m\], \[L\].
    pub initial_turning_m: Option<f64>,
    pub initial_turning_L: Option<f64>,
    /// Time from the 1st execute to 10° heading change \[s\].
    pub time_to_10deg_s: Option<f64>,
    /// The first peak of inward heel (toward the first rudder side) after the first execute:
    /// the largest heel of the first stretch heeled that way \[deg\], > 0. The rudder force heels
    /// the ship inward before the turn heels it outward; the thesis' rapid rudder trials (DATA.md
    /// §1, Aida) check the rudder force by this peak.
    pub first_inward_heel_deg: Option<f64>,
}

/// Indices of the executes: the first sample with a non-zero order, then each sample where the
/// order takes the sign opposite to the last non-zero one (dead band: 5 % of the largest order).
pub fn execute_indices(samples: &[Sample]) -> Vec<usize> {
    let tol = order_tolerance(samples);
    let mut last = 0i8;
    let mut out = Vec::new();
    for (i, s) in samples.iter().enumerate() {
        let sign = order_sign(s.delta_c, tol);
        if sign != 0 && sign != last {
            out.push(i);
            last = sign;
        }
    }
    out
}

/// The zig-zag measures of a record (MODEL.md §11). `None` if the record has no rudder order.
pub fn zigzag(rec: &Record) -> Option<ZigzagMeasures> {
    if super::diverged(rec) {
        return None;
    }
    let s = rec.samples.as_slice();
    let ex = execute_indices(s);
    let first = *ex.first()?;
    let tol = order_tolerance(s);
    let first_side = Side::of(f64::from(order_sign(s[first].delta_c, tol)))?;
    // The first execute itself, between the samples around it when the order fell between them:
    // the initial heading, and the start of the initial turning and of the times.
    let e1 = execute_instant(rec, first);
    let psi0 = psi_at(s, &e1);
    let dev = |p: &Sample| p.psi - psi0;

    let mut check_angles = Vec::new();
    let mut overshoots = Vec::new();
    let mut overshoot_times = Vec::new();
    let mut unfinished = None;
    let mut complete = true;
    for (k, &i) in ex.iter().enumerate().skip(1) {
        // The heading has been swinging to the side of the previous order.
        let toward = -f64::from(order_sign(s[i].delta_c, tol));
        let check = toward * (psi_at(s, &execute_instant(rec, i)) - psi0);
        check_angles.push(check.to_degrees());
        let end = ex.get(k + 1).copied().unwrap_or(s.len());
        match peak(&s[i..end], |p| toward * dev(p)) {
            // The record ends while the heading is still swinging out: a lower bound only.
            Some((_, v, true)) if complete && end == s.len() => {
                unfinished = Some((v - check).to_degrees());
                complete = false;
            }
            Some((t, v, _)) if complete => {
                overshoots.push((v - check).to_degrees());
                overshoot_times.push(t);
            }
            _ => complete = false,
        }
    }

    // The initial turning is the first swing's: from the first execute to that swing's peak
    // (after the counter order). A zig-zag whose first swing stays below 10° has none; a later
    // swing to the same side is no initial turning (a 5.9° zig-zag reached 10° after its fourth
    // execute).
    let side = first_side.sign();
    let first_swing_end = match ex.get(1) {
        Some(&i2) => {
            let end = ex.get(2).copied().unwrap_or(s.len());
            (i2..end).max_by(|&a, &b| (side * dev(&s[a])).total_cmp(&(side * dev(&s[b])))).map_or(end, |k| k + 1)
        }
        None => s.len(),
    };
    let c10 = first_crossing(s, first, first_swing_end, INITIAL_TURNING_HEADING_RAD, |p| side * dev(p));
    let initial_turning_m = c10.map(|c| track_length(s, &e1, c.index, c.fraction));
    let time = |k: usize| ex.get(k).map(|&i| execute_instant(rec, i).t - e1.t);

    Some(ZigzagMeasures {
        first_side,
        rudder_deg: s[first..]
            .iter()
            .map(|p| p.delta_c.abs())
            .filter(|a| a.is_finite())
            .fold(0.0, f64::max)
            .to_degrees(),
        execute_times_s: ex.iter().map(|&i| execute_instant(rec, i).t).collect(),
        check_angles_deg: check_angles,
        overshoots_deg: overshoots,
        overshoot_times_s: overshoot_times,
        unfinished_overshoot_deg: unfinished,
        period_s: time(2),
        time_to_second_execute_s: time(1),
        initial_turning_m,
        initial_turning_L: initial_turning_m.and_then(|m| per_l(m, rec)),
        time_to_10deg_s: c10.map(|c| c.t - e1.t),
        first_inward_heel_deg: first_inward_lobe_peak(&s[first..], side).map(f64::to_degrees),
    })
}

/// The largest side·φ of the first stretch with side·φ > 0 \[rad\]; `None` if the ship never heels
/// that way.
pub(crate) fn first_inward_lobe_peak(s: &[Sample], side: f64) -> Option<f64> {
    let start = s.iter().position(|p| side * p.phi > 0.0)?;
    s[start..].iter().map(|p| side * p.phi).take_while(|h| *h > 0.0).reduce(f64::max)
}

/// The maximum of `value` over the window, refined by the parabola through the largest sample
/// and its neighbours: (time, value, whether the maximum is the window's last sample).
fn peak(window: &[Sample], value: impl Fn(&Sample) -> f64) -> Option<(f64, f64, bool)> {
    let vals: Vec<f64> = window.iter().map(&value).collect();
    let (i, &vmax) = vals.iter().enumerate().filter(|(_, v)| v.is_finite()).max_by(|a, b| a.1.total_cmp(b.1))?;
    let at_end = i + 1 == window.len();
    if i == 0 || at_end {
        return Some((window[i].t, vmax, at_end));
    }
    let refined = parabola_vertex((window[i - 1].t, vals[i - 1]), (window[i].t, vmax), (window[i + 1].t, vals[i + 1]));
    Some(refined.map_or((window[i].t, vmax, false), |(t, v)| (t, v, false)))
}

/// The vertex of the parabola through three points with t0 < t1 < t2, if it is a maximum lying
/// within [t0, t2]; `None` otherwise (then the middle sample stands).
fn parabola_vertex(p0: (f64, f64), p1: (f64, f64), p2: (f64, f64)) -> Option<(f64, f64)> {
    let (d1, d2) = (p1.0 - p0.0, p2.0 - p1.0);
    if !(d1 > 0.0 && d2 > 0.0) {
        return None;
    }
    let (s1, s2) = ((p1.1 - p0.1) / d1, (p2.1 - p1.1) / d2);
    let a = (s2 - s1) / (d1 + d2);
    let b = (s1 * d2 + s2 * d1) / (d1 + d2);
    if a.is_nan() || a >= 0.0 {
        return None;
    }
    let tau = -b / (2.0 * a);
    (tau >= -d1 && tau <= d2).then(|| (p1.0 + tau, p1.1 - b * b / (4.0 * a)))
}

/// Track length of the midship point from the point `from` (a fraction of the way from the
/// sample before `from.index` to it) to the point `fraction` of the way from sample `to − 1` to
/// `to` \[m\].
fn track_length(s: &[Sample], from: &Crossing, to: usize, fraction: f64) -> f64 {
    let chord = |i: usize| (s[i].x - s[i - 1].x).hypot(s[i].y - s[i - 1].y);
    let i = from.index;
    if to < i || (to == i && fraction <= from.fraction) {
        return 0.0;
    }
    if to == i {
        return (fraction - from.fraction) * chord(i);
    }
    let start = if i > 0 { (1.0 - from.fraction) * chord(i) } else { 0.0 };
    let whole: f64 = (i + 1..to).map(chord).sum();
    start + whole + fraction * chord(to)
}

#[cfg(test)]
mod tests {
    use super::super::testing::{record, track};
    use super::*;
    use std::f64::consts::PI;

    const U: f64 = 8.0;
    const L: f64 = 150.0;
    const DT: f64 = 0.05;
    const T1: f64 = 10.0;
    const OMEGA: f64 = 2.0 * PI / 100.0;
    const PSI0: f64 = 0.3;
    /// Amplitudes of the successive heading half-waves \[deg\].
    const AMP: [f64; 4] = [15.0, 25.0, 18.0, 20.0];

    /// Heading deviation: half-sine waves of amplitudes AMP from T1, first to `side`.
    fn deviation(t: f64, side: f64) -> f64 {
        let ph = OMEGA * (t - T1);
        if ph <= 0.0 {
            return 0.0;
        }
        let k = ((ph / PI) as usize).min(AMP.len() - 1);
        side * AMP[k].to_radians() * ph.sin()
    }

    /// A 10°/10° zig-zag record up to phase `end_phase`, with the orders given by a helmsman that
    /// reverses the rudder when the heading deviation passes ±10°.
    fn zigzag_record(side: f64, end_phase: f64) -> Record {
        let n = ((T1 + end_phase / OMEGA) / DT) as usize + 1;
        let mut s = track(DT, n, U, |t| PSI0 + deviation(t, side), |_| 0.0, |_| 0.0);
        let check = 10f64.to_radians();
        let mut order = 0.0;
        for p in &mut s {
            let dev = side * (p.psi - PSI0);
            if p.t >= T1 && order == 0.0 {
                order = side * check;
            } else if order * side > 0.0 && dev >= check || order * side < 0.0 && dev <= -check {
                order = -order;
            }
            p.delta_c = order;
        }
        record(s, L, U)
    }

    #[test]
    fn overshoots_of_known_half_waves() {
        for side in [1.0, -1.0] {
            let m = zigzag(&zigzag_record(side, 4.0 * PI)).expect("a zig-zag");
            assert_eq!(m.first_side, if side > 0.0 { Side::Starboard } else { Side::Port });
            assert_eq!(m.execute_times_s.len(), 5, "{:?}", m.execute_times_s);
            assert!((m.execute_times_s[0] - T1).abs() < DT);
            assert!((m.rudder_deg - 10.0).abs() < 1e-9);
            assert_eq!(m.overshoots_deg.len(), 4, "{:?}", m.overshoots_deg);
            // The helmsman reverses at the first sample past 10°: at most one step of the
            // fastest heading rate (25° · ω · dt ≈ 0.08°) late.
            for c in &m.check_angles_deg {
                assert!(*c >= 10.0 && *c < 10.1, "check {c}");
            }
            for (k, amp) in AMP.iter().enumerate() {
                let exact = amp - m.check_angles_deg[k];
                assert!((m.overshoots_deg[k] - exact).abs() < 1e-4, "overshoot {k}: {:?}", m.overshoots_deg);
                assert!((m.overshoots_deg[k] - (amp - 10.0)).abs() < 0.1);
                let t_peak = T1 + (k as f64 + 0.5) * PI / OMEGA;
                assert!((m.overshoot_times_s[k] - t_peak).abs() < 0.01, "time {k}: {:?}", m.overshoot_times_s);
            }
            let t2 = (10.0 / AMP[0]).asin() / OMEGA;
            let t3 = (PI + (10.0 / AMP[1]).asin()) / OMEGA;
            assert!(m.time_to_second_execute_s.is_some_and(|t| t >= t2 - 1e-9 && t < t2 + DT));
            assert!(m.period_s.is_some_and(|t| t >= t3 - 1e-9 && t < t3 + DT), "{:?}", m.period_s);
            // 10° heading change comes with the 2nd execute here; track run at constant speed.
            assert!(m.time_to_10deg_s.is_some_and(|t| (t - t2).abs() < 1e-3), "{:?}", m.time_to_10deg_s);
            assert!(m.initial_turning_m.is_some_and(|d| (d - U * t2).abs() < 0.01), "{:?}", m.initial_turning_m);
            assert!(m.initial_turning_L.is_some_and(|d| (d - U * t2 / L).abs() < 1e-4));
        }
    }

    #[test]
    fn the_first_inward_heel_is_the_peak_of_the_first_lobe() {
        // Heel to the rudder side peaking at 0.5°, then outward 2°, then inward again at 3°:
        // the first inward peak is the first lobe's 0.5°, not the later 3°.
        let heel = |t: f64| {
            let ph = (t - T1) / 20.0;
            if ph <= 0.0 {
                0.0
            } else if ph < 1.0 {
                0.5 * (PI * ph).sin()
            } else if ph < 2.0 {
                -2.0 * (PI * (ph - 1.0)).sin()
            } else {
                3.0 * (PI * (ph - 2.0)).sin()
            }
        };
        for side in [1.0, -1.0] {
            let mut rec = zigzag_record(side, 2.0 * PI);
            for p in &mut rec.samples {
                p.phi = side * heel(p.t).to_radians();
            }
            let m = zigzag(&rec).expect("a zig-zag");
            assert!(m.first_inward_heel_deg.is_some_and(|h| (h - 0.5).abs() < 1e-3), "{:?}", m.first_inward_heel_deg);
        }
    }

    #[test]
    fn initial_turning_is_of_the_first_swing_only() {
        // A 6°/6° zig-zag whose first swing peaks at 8°: its heading never changes 10° before
        // the swing back, so there is no initial turning, although the third half-wave (12°,
        // to the same side) passes 10°.
        let amp: [f64; 3] = [8.0, 9.0, 12.0];
        let dev_of = |t: f64| {
            let ph = OMEGA * (t - T1);
            if ph <= 0.0 { 0.0 } else { amp[((ph / PI) as usize).min(2)].to_radians() * ph.sin() }
        };
        let n = ((T1 + 3.0 * PI / OMEGA) / DT) as usize;
        let mut s = track(DT, n, U, |t| PSI0 + dev_of(t), |_| 0.0, |_| 0.0);
        let check = 6f64.to_radians();
        let mut order = 0.0;
        for p in &mut s {
            let dev = p.psi - PSI0;
            if p.t >= T1 && order == 0.0 {
                order = check;
            } else if order > 0.0 && dev >= check || order < 0.0 && dev <= -check {
                order = -order;
            }
            p.delta_c = order;
        }
        let m = zigzag(&record(s, L, U)).expect("a zig-zag");
        assert!(m.execute_times_s.len() >= 3, "{:?}", m.execute_times_s);
        assert_eq!(m.initial_turning_m, None, "time {:?}", m.time_to_10deg_s);
        assert_eq!(m.time_to_10deg_s, None);
    }

    #[test]
    fn unfinished_overshoot_is_kept_apart() {
        // Ends before the 4th extremum (at phase 3.5π): only three overshoots are complete; the
        // 4th so far is 20° sin(3.4π) beyond its check angle.
        let m = zigzag(&zigzag_record(1.0, 3.4 * PI)).expect("a zig-zag");
        assert_eq!(m.execute_times_s.len(), 5);
        assert_eq!(m.overshoots_deg.len(), 3, "{:?}", m.overshoots_deg);
        assert_eq!(m.check_angles_deg.len(), 4);
        let so_far = -AMP[3] * (3.4 * PI).sin() - m.check_angles_deg[3];
        assert!(
            m.unfinished_overshoot_deg.is_some_and(|u| (u - so_far).abs() < 0.05),
            "{:?}",
            m.unfinished_overshoot_deg
        );
        let full = zigzag(&zigzag_record(1.0, 4.0 * PI)).expect("a zig-zag");
        assert_eq!(full.unfinished_overshoot_deg, None);
    }

    #[test]
    fn no_order_or_empty_record_gives_none() {
        assert!(zigzag(&record(Vec::new(), L, U)).is_none());
        let straight = track(DT, 100, U, |_| 0.0, |_| 0.0, |_| 0.0);
        assert!(zigzag(&record(straight, L, U)).is_none());
    }

    #[test]
    fn parabola_vertex_of_exact_parabola() {
        let f = |t: f64| 3.0 - 2.0 * (t - 1.3) * (t - 1.3);
        let v = parabola_vertex((1.0, f(1.0)), (1.5, f(1.5)), (2.5, f(2.5))).expect("a maximum");
        assert!((v.0 - 1.3).abs() < 1e-12 && (v.1 - 3.0).abs() < 1e-12);
        assert!(parabola_vertex((0.0, 0.0), (1.0, 1.0), (2.0, 3.0)).is_none());
    }
}
