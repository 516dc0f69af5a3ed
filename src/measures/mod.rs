//! Manoeuvre measures computed from a run record (MODEL.md §11; IMO MSC.137(76), MSC/Circ.1053).
//!
//! Every measure is a pure function of a [`Record`]: it does not know which script produced the
//! run. All positions are of the midship point, as recorded. Everything is SI inside; degrees
//! appear only in output fields whose names end in `_deg` or `_degps`, and lengths divided by
//! L only in fields ending in `_L`.
//!
//! Conventions (MODEL.md §1): ψ clockwise from north, δ > 0 starboard rudder (turns to starboard,
//! r > 0), φ > 0 starboard side down. Measures that depend on the side of a manoeuvre are given
//! *in the sense of the manoeuvre* (positive in a normal turn to either side) and say so.
//!
//! Functions return `None` (or an empty list) for empty or short records instead of panicking.

pub mod imo;
pub mod rapid;
pub mod spiral;
pub mod summary;
pub mod turning;
pub mod zigzag;

pub use imo::{CriteriaBuilder, Criterion, length_over_speed_full_scale_s};
pub use rapid::{RapidRudderMeasures, rapid_rudder};
pub use spiral::{
    Loop, SpiralCurve, SpiralPoint, direct_spiral, reverse_spiral, spiral_loop, spiral_points,
    spiral_points_between_marks,
};
pub use turning::{PulloutMeasures, TurningMeasures, pullout, pullouts, through_water, turning, turns};
pub use zigzag::{ZigzagMeasures, zigzag};

use crate::sim::record::{Record, Sample};
use serde::Serialize;

/// The side of a manoeuvre, from the sign of the rudder order (δ > 0 starboard, MODEL.md §1).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Side {
    Starboard,
    Port,
}

impl Side {
    /// The side of a non-zero order; `None` for zero or non-finite.
    pub fn of(value: f64) -> Option<Side> {
        if value > 0.0 {
            Some(Side::Starboard)
        } else if value < 0.0 {
            Some(Side::Port)
        } else {
            None
        }
    }

    /// +1 for starboard, −1 for port: multiplies a signed quantity into the sense of the turn.
    pub fn sign(self) -> f64 {
        match self {
            Side::Starboard => 1.0,
            Side::Port => -1.0,
        }
    }
}

/// Whether the run blew up (end reason `non_finite`, MODEL.md §12): its last samples are the
/// divergence, not the ship's motion (the Otello with a yaw moment of 10³⁰ "turned" with an
/// advance of −0.00 L and a heel of 10¹⁶⁷ degrees, which `imo` passed), so no measure is taken
/// from it.
pub(crate) fn diverged(rec: &Record) -> bool {
    rec.end.reason == crate::sim::EndReason::NonFinite
}

/// Whether the record shows any roll: some sample heels or rolls. A ship without a roll model
/// (no `[roll]`) and measured data without a roll channel record φ = p = 0 throughout; their heel
/// measures are absent (`None`), not a measured 0° (the Esso Osaka's autopilot run printed
/// `max_heel_deg 0.0000`). A record with roll but none in it at all (a straight run of a
/// symmetric ship) has no heel to measure either.
pub fn has_roll(rec: &Record) -> bool {
    rec.samples.iter().any(|s| s.phi != 0.0 || s.p != 0.0)
}

/// Smallest rudder order \[rad\] that counts as "non-zero" or as a change of order.
///
/// Scripted orders are exact steps, so any small tolerance separates them; a replayed record may
/// carry the measured rudder as its order, with noise. The tolerance is therefore 5 % of the
/// largest order magnitude in the record (0.5° in a 10°/10° zig-zag), and at least 1e-6 rad.
pub(crate) fn order_tolerance(samples: &[Sample]) -> f64 {
    const FRACTION_OF_MAX_ORDER: f64 = 0.05;
    const FLOOR_RAD: f64 = 1e-6;
    let max = samples.iter().map(|s| s.delta_c.abs()).filter(|a| a.is_finite()).fold(0.0, f64::max);
    (FRACTION_OF_MAX_ORDER * max).max(FLOOR_RAD)
}

/// The sign of an order with a dead band: +1, −1, or 0 inside ±`tol`.
pub(crate) fn order_sign(delta_c: f64, tol: f64) -> i8 {
    if delta_c > tol {
        1
    } else if delta_c < -tol {
        -1
    } else {
        0
    }
}

/// Linear interpolation a + f (b − a).
pub(crate) fn lerp(a: f64, b: f64, f: f64) -> f64 {
    a + f * (b - a)
}

/// A point of the record interpolated between two samples.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Crossing {
    /// Index of the sample at or after the crossing (the crossing lies in (index−1, index]).
    pub index: usize,
    /// Fraction of the interval (index−1, index] at which the crossing lies (1 at the sample).
    pub fraction: f64,
    pub t: f64,
    pub x: f64,
    pub y: f64,
}

/// The first point at or after `from` where `value(sample)` reaches `level` from below,
/// interpolated linearly between the samples around it. `None` if it never does.
pub(crate) fn first_crossing(
    samples: &[Sample],
    from: usize,
    to: usize,
    level: f64,
    value: impl Fn(&Sample) -> f64,
) -> Option<Crossing> {
    let to = to.min(samples.len());
    let first = samples.get(from)?;
    if value(first) >= level {
        return Some(Crossing { index: from, fraction: 1.0, t: first.t, x: first.x, y: first.y });
    }
    (from + 1..to).find_map(|i| {
        let (a, b) = (&samples[i - 1], &samples[i]);
        let (va, vb) = (value(a), value(b));
        if vb >= level && va < level {
            let f = if vb > va { (level - va) / (vb - va) } else { 1.0 };
            Some(Crossing { index: i, fraction: f, t: lerp(a.t, b.t, f), x: lerp(a.x, b.x, f), y: lerp(a.y, b.y, f) })
        } else {
            None
        }
    })
}

/// The exact time of the order change first seen at sample `i`, and the sample fraction there:
/// from the record's order log when the change fell between samples (an order given `at` an
/// interpolated crossing), else the sample itself.
pub(crate) fn execute_instant(rec: &Record, i: usize) -> Crossing {
    let s = &rec.samples;
    let at_sample = Crossing { index: i, fraction: 1.0, t: s[i].t, x: s[i].x, y: s[i].y };
    if i == 0 {
        return at_sample;
    }
    let (a, b) = (&s[i - 1], &s[i]);
    match rec.rudder_order_time_between(a.t, b.t) {
        Some(t) if b.t > a.t => {
            let f = (t - a.t) / (b.t - a.t);
            Crossing { index: i, fraction: f, t, x: lerp(a.x, b.x, f), y: lerp(a.y, b.y, f) }
        }
        _ => at_sample,
    }
}

/// A sample's heading at a crossing, interpolated.
pub(crate) fn psi_at(samples: &[Sample], c: &Crossing) -> f64 {
    if c.index == 0 {
        return samples[0].psi;
    }
    lerp(samples[c.index - 1].psi, samples[c.index].psi, c.fraction)
}

/// Mean of the finite values; `None` if there are none.
pub(crate) fn mean(values: impl Iterator<Item = f64>) -> Option<f64> {
    let (sum, n) = values.filter(|v| v.is_finite()).fold((0.0, 0usize), |(s, n), v| (s + v, n + 1));
    (n > 0).then(|| sum / n as f64)
}

/// The last `fraction` of a slice (at least one element when the slice is not empty).
pub(crate) fn tail(samples: &[Sample], fraction: f64) -> &[Sample] {
    let n = samples.len();
    let k = ((n as f64 * fraction).ceil() as usize).clamp(n.min(1), n);
    &samples[n - k..]
}

/// A length in ship lengths, `None` unless L is positive and finite.
pub(crate) fn per_l(length_m: f64, rec: &Record) -> Option<f64> {
    (rec.lpp_m.is_finite() && rec.lpp_m > 0.0 && length_m.is_finite()).then(|| length_m / rec.lpp_m)
}

/// Hand-built records for the measures' tests.
#[cfg(test)]
pub(crate) mod testing {
    use crate::sim::record::{End, EndReason, Record, Sample};

    /// A sample with the kinematic fields given and everything else zero.
    pub fn sample(t: f64, x: f64, y: f64, psi: f64, speed: f64, r: f64, delta_c: f64) -> Sample {
        Sample {
            t,
            x,
            y,
            psi,
            u: speed,
            v: 0.0,
            r,
            p: 0.0,
            phi: 0.0,
            speed,
            beta: 0.0,
            delta: delta_c,
            delta_c,
            n: 0.0,
            n_c: 0.0,
            thrust: 0.0,
            power: 0.0,
            forces: Default::default(),
        }
    }

    /// A record of the given samples for a ship of length `lpp_m` approaching at `u0`.
    pub fn record(samples: Vec<Sample>, lpp_m: f64, u0: f64) -> Record {
        let t_end = samples.last().map_or(0.0, |s| s.t);
        Record {
            ship: "synthetic".into(),
            lpp_m,
            approach_speed_mps: u0,
            approach_rps: 0.0,
            scale: 1.0,
            dt_s: 0.1,
            control_dt_s: 0.1,
            samples,
            origin_x_m: 0.0,
            max_rudder_rad: f64::INFINITY,
            marks: Vec::new(),
            logs: Vec::new(),
            orders: Vec::new(),
            end: End { reason: EndReason::Duration, t_s: t_end, message: String::new() },
            slip_clamped: false,
            rpm_capped: None,
        }
    }

    /// Integrate the midship track at constant speed for a given heading and order history,
    /// with the midpoint rule (exact enough for tests at small steps).
    pub fn track(
        dt: f64,
        n: usize,
        speed: f64,
        psi: impl Fn(f64) -> f64,
        r: impl Fn(f64) -> f64,
        delta_c: impl Fn(f64) -> f64,
    ) -> Vec<Sample> {
        let (mut x, mut y) = (0.0, 0.0);
        let mut out = Vec::with_capacity(n);
        for i in 0..n {
            let t = i as f64 * dt;
            if i > 0 {
                let mid = psi(t - 0.5 * dt);
                x += speed * mid.cos() * dt;
                y += speed * mid.sin() * dt;
            }
            out.push(sample(t, x, y, psi(t), speed, r(t), delta_c(t)));
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::testing::sample;
    use super::*;

    #[test]
    fn crossing_is_interpolated_between_samples() {
        let s: Vec<Sample> =
            (0..5).map(|i| sample(i as f64, 10.0 * i as f64, 0.0, 0.1 * i as f64, 1.0, 0.0, 0.0)).collect();
        let c = first_crossing(&s, 0, s.len(), 0.25, |s| s.psi).expect("crosses");
        assert_eq!(c.index, 3);
        assert!((c.t - 2.5).abs() < 1e-12 && (c.x - 25.0).abs() < 1e-9);
        assert!(first_crossing(&s, 0, s.len(), 1.0, |s| s.psi).is_none());
        assert!(first_crossing(&[], 0, 0, 0.0, |s| s.psi).is_none());
    }

    #[test]
    fn tail_keeps_at_least_one_sample() {
        let s: Vec<Sample> = (0..3).map(|i| sample(i as f64, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0)).collect();
        assert_eq!(tail(&s, 0.1).len(), 1);
        assert_eq!(tail(&s, 0.5).len(), 2);
        assert!(tail(&[], 0.1).is_empty());
    }
}
