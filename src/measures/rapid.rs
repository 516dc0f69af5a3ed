//! Rapid rudder actions: the heel test of the thesis' Aida trials (DATA.md §1). The rudder is
//! put over as fast as the steering gear allows and reversed, or returned to midship, before
//! the ship has turned. What such a record shows is the heel: the rudder force heels the ship
//! inward first, then the beginning turn heels it outward. Its orders alternate in sign like a
//! zig-zag's, but a zig-zag reverses at a check angle of heading and a rapid action does not,
//! so zig-zag measures ("overshoot" of a 0.1° check angle) would be meaningless for it.

use super::zigzag::first_inward_lobe_peak;
use super::{Side, execute_instant, order_sign, order_tolerance, psi_at};
use crate::sim::record::{Record, Sample};
use serde::Serialize;

/// The measures of a rapid rudder action. Angles in degrees, heel and heading in the sense of
/// the first rudder side.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RapidRudderMeasures {
    /// Side of the first rudder order.
    pub first_side: Side,
    /// Largest rudder order magnitude from the first order on \[deg\].
    pub rudder_deg: f64,
    /// Record times of the orders, from the first non-zero one \[s\].
    pub order_times_s: Vec<f64>,
    /// The first peak of inward heel (toward the first rudder side) \[deg\], > 0: the rudder
    /// force's heel, by which the thesis checks the rudder force.
    pub first_inward_heel_deg: Option<f64>,
    /// The largest outward heel after the first order \[deg\], > 0: the turn's heel.
    pub max_outward_heel_deg: Option<f64>,
    /// The largest heading change from the first order on, toward the first rudder side \[deg\].
    pub max_heading_change_deg: f64,
}

/// Indices of the samples where the rudder order changes, from the first non-zero order on
/// (dead band: 5 % of the largest order, as for the executes).
fn order_changes(samples: &[Sample]) -> Vec<usize> {
    let tol = order_tolerance(samples);
    let mut out = Vec::new();
    let mut last: Option<i8> = None;
    for (i, s) in samples.iter().enumerate() {
        let sign = order_sign(s.delta_c, tol);
        match last {
            None if sign != 0 => {
                out.push(i);
                last = Some(sign);
            }
            Some(l) if sign != l => {
                out.push(i);
                last = Some(sign);
            }
            _ => {}
        }
    }
    out
}

/// Whether the record's first two rudder orders are a rapid action: the second comes before the
/// rudder has rested at the first for as long as it took to get there. A zig-zag holds the
/// rudder until the heading reaches the check angle — even the very small zig-zag (5°/1°) holds
/// it about three travel times after arrival — while a rapid action reverses or returns it on
/// arrival. (A heading threshold does not separate them: a 35° action reversed on arrival has
/// turned the Aida 3.9°, more than the very small zig-zag's 1° check.)
pub fn is_rapid_action(rec: &Record) -> bool {
    let s = &rec.samples;
    let changes = order_changes(s);
    let [first, second, ..] = changes[..] else { return false };
    let tol = order_tolerance(s);
    let ordered = s[first].delta_c;
    let t0 = execute_instant(rec, first).t;
    let t1 = execute_instant(rec, second).t;
    match s[first..second].iter().find(|p| (p.delta - ordered).abs() <= tol) {
        // Reversed before the rudder got there.
        None => true,
        Some(arrived) => t1 - arrived.t <= arrived.t - t0,
    }
}

/// The rapid rudder measures of a record; `None` when it has no rudder order.
pub fn rapid_rudder(rec: &Record) -> Option<RapidRudderMeasures> {
    if super::diverged(rec) {
        return None;
    }
    let s = &rec.samples;
    let changes = order_changes(s);
    let &first = changes.first()?;
    let side = Side::of(s[first].delta_c)?;
    let sign = side.sign();
    let after = &s[first..];
    let psi0 = psi_at(s, &execute_instant(rec, first));
    let outward = after.iter().map(|p| -sign * p.phi).fold(f64::NEG_INFINITY, f64::max);
    Some(RapidRudderMeasures {
        first_side: side,
        rudder_deg: after.iter().map(|p| p.delta_c.abs()).filter(|a| a.is_finite()).fold(0.0, f64::max).to_degrees(),
        order_times_s: changes.iter().map(|&i| execute_instant(rec, i).t).collect(),
        first_inward_heel_deg: first_inward_lobe_peak(after, sign).map(f64::to_degrees),
        max_outward_heel_deg: (outward > 0.0).then(|| outward.to_degrees()),
        max_heading_change_deg: after.iter().map(|p| sign * (p.psi - psi0)).fold(0.0, f64::max).to_degrees(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::measures::testing::{record, sample};

    /// A record with the given (t, ψ [deg], φ [deg], δ_c [deg]) samples; the rudder follows
    /// the order at 2.5 °/s.
    fn rec(points: &[(f64, f64, f64, f64)]) -> Record {
        let mut delta = 0.0f64;
        let mut t_last = points[0].0;
        let samples = points
            .iter()
            .map(|&(t, psi, phi, dc)| {
                let step = 2.5 * (t - t_last);
                delta += (dc - delta).clamp(-step, step);
                t_last = t;
                let mut s = sample(t, 10.0 * t, 0.0, psi.to_radians(), 10.0, 0.0, dc.to_radians());
                s.phi = phi.to_radians();
                s.delta = delta.to_radians();
                s
            })
            .collect();
        record(samples, 100.0, 10.0)
    }

    #[test]
    fn reversed_on_arrival_is_a_rapid_action_and_held_to_a_check_angle_is_not() {
        // Starboard 10°, reversed when the rudder gets there (4 s at 2.5 °/s), midship when it
        // gets to −10° (8 s later); heel inward 0.3°, then outward 0.8°.
        let rapid = rec(&[
            (0.0, 0.0, 0.0, 10.0),
            (2.0, 0.05, 0.2, 10.0),
            (4.0, 0.1, 0.3, -10.0),
            (8.0, 0.3, 0.1, -10.0),
            (12.0, 0.6, -0.5, 0.0),
            (14.0, 0.7, -0.8, 0.0),
            (16.0, 0.65, -0.4, 0.0),
        ]);
        assert!(is_rapid_action(&rapid));
        let m = rapid_rudder(&rapid).unwrap();
        assert_eq!(m.first_side, Side::Starboard);
        assert!((m.rudder_deg - 10.0).abs() < 1e-9);
        assert_eq!(m.order_times_s, vec![0.0, 4.0, 12.0]);
        assert!((m.first_inward_heel_deg.unwrap() - 0.3).abs() < 1e-9);
        assert!((m.max_outward_heel_deg.unwrap() - 0.8).abs() < 1e-9);
        assert!((m.max_heading_change_deg - 0.7).abs() < 1e-9);
        // A very small zig-zag: 5° (there after 2 s), held until 1° of heading at 8 s.
        let zigzag: Vec<_> =
            (0..=12).map(|t| (t as f64, t as f64 / 8.0, 0.0, if t < 8 { 5.0 } else { -5.0 })).collect();
        assert!(!is_rapid_action(&rec(&zigzag)));
        // The same order reversed 2 s after arrival, as soon as it took to get there: rapid.
        let quick: Vec<_> = (0..=8).map(|t| (t as f64, 0.0, 0.0, if t < 4 { 5.0 } else { -5.0 })).collect();
        assert!(is_rapid_action(&rec(&quick)));
        // One order only: no action to judge.
        assert!(!is_rapid_action(&rec(&[(0.0, 0.0, 0.0, 35.0), (10.0, 5.0, -1.0, 35.0)])));
    }

    #[test]
    fn a_port_action_is_measured_in_its_own_sense() {
        let port =
            rec(&[(0.0, 0.0, 0.0, -10.0), (4.0, -0.1, -0.3, 10.0), (8.0, -0.6, 0.8, 0.0), (10.0, -0.7, 0.5, 0.0)]);
        let m = rapid_rudder(&port).unwrap();
        assert_eq!(m.first_side, Side::Port);
        assert!((m.first_inward_heel_deg.unwrap() - 0.3).abs() < 1e-9);
        assert!((m.max_outward_heel_deg.unwrap() - 0.8).abs() < 1e-9);
        assert!((m.max_heading_change_deg - 0.7).abs() < 1e-9);
    }
}
