//! All the measures a record shows, as one flat map with the names of MODEL.md §11 in snake case
//! with units (`advance_m`, `advance_L`, `overshoots_deg`, `residual_rate_degps`, ...): what
//! `helmsman run --json` prints and what the snapshots keep.
//!
//! The kind of manoeuvre is read from the rudder orders, not from the script: an order reversed
//! or returned to midship before the ship has turned is a rapid rudder action (the heel test);
//! orders of one magnitude alternating in sign make a zig-zag, however many; one order held (and
//! perhaps returned to midship) a turn; three or more different held orders a spiral. The one
//! exception is the reverse spiral, a rate autopilot whose orders say nothing (a rate beyond the
//! ship holds the rudder at its stop like a turn): its marks ("rate <deg/s>") tell it. Only that
//! kind's measures are reported, so a spiral does not show a meaningless "overshoot".

use super::rapid::is_rapid_action;
use super::spiral::{branch_gap, direct_spiral, is_reverse_spiral_mark, reverse_spiral};
use super::{has_roll, pullouts, rapid_rudder, spiral_loop, turning, turns, zigzag};
use crate::sim::Record;
use serde_json::{Map, Value};

/// Every key [`summary`] can give (a targets file names measures by these; the snapshot test
/// `every_standard_script_on_two_ships_matches_its_snapshot` checks that every key a standard
/// script's run gives is listed).
pub const MEASURE_KEYS: &[&str] = &[
    // turning
    "advance_L",
    "advance_m",
    "execute_time_s",
    "first_inward_heel_deg",
    "rudder_deg",
    "side",
    "steady_diameter_L",
    "steady_diameter_m",
    "steady_drift_deg",
    "steady_heel_deg",
    "steady_rate_degps",
    "steady_speed_mps",
    "steady_speed_ratio",
    "tactical_diameter_L",
    "tactical_diameter_m",
    "time_180_s",
    "time_90_s",
    "transfer_L",
    "transfer_m",
    "residual_rate_degps",
    "residual_rates_degps",
    "residual_rate_settled",
    "residual_rates_settled",
    // every turn of a record with more than one (a pull-out test's two sides), in order
    "sides",
    "rudders_deg",
    "execute_times_s",
    "advances_m",
    "advances_L",
    "transfers_m",
    "transfers_L",
    "tactical_diameters_m",
    "tactical_diameters_L",
    "times_90_s",
    "times_180_s",
    "steady_diameters_m",
    "steady_diameters_L",
    "steady_speeds_mps",
    "steady_speed_ratios",
    "steady_drifts_deg",
    "steady_rates_degps",
    "first_inward_heels_deg",
    "steady_heels_deg",
    // zig-zag
    "check_angles_deg",
    "first_side",
    "initial_turning_L",
    "initial_turning_m",
    "overshoot_times_s",
    "overshoots_deg",
    "unfinished_overshoot_deg",
    "period_s",
    "time_to_10deg_s",
    "time_to_second_execute_s",
    // rapid rudder action
    "order_times_s",
    "max_outward_heel_deg",
    "max_heading_change_deg",
    // spiral
    "spiral_rudder_deg",
    "spiral_rate_degps",
    "spiral_loop_width_deg",
    "spiral_points_at_rudder_stop",
    "spiral_points_unsteady",
    "spiral_loop_height_degps",
    "spiral_gap_rudder_deg",
    "spiral_gap_degps",
    // every record
    "max_heel_deg",
    "manoeuvre",
];

/// The kind of manoeuvre a record's rudder orders describe.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    RapidRudder,
    Zigzag,
    Turning,
    Spiral,
    ReverseSpiral,
    Other,
}

impl Kind {
    pub fn as_str(self) -> &'static str {
        match self {
            Kind::RapidRudder => "rapid_rudder",
            Kind::Zigzag => "zigzag",
            Kind::Turning => "turning",
            Kind::Spiral => "spiral",
            Kind::ReverseSpiral => "reverse_spiral",
            Kind::Other => "other",
        }
    }
}

/// The most distinct orders a rapid rudder action, a turn or a direct spiral gives: a control
/// law that changes its order at almost every step is neither test (a zig-zag is recognised at
/// any number of executes).
const MAX_TEST_ORDERS: usize = 60;

/// Classifies a record by its rudder orders (exact order log, or the sampled orders), and a
/// reverse spiral by its marks.
pub fn kind(rec: &Record) -> Kind {
    if rec.marks.iter().any(|m| is_reverse_spiral_mark(&m.label)) {
        return Kind::ReverseSpiral;
    }
    let mut seq: Vec<f64> = if rec.orders.is_empty() {
        rec.samples.iter().map(|s| s.delta_c).collect()
    } else {
        rec.orders.iter().map(|o| o.rudder_rad).collect()
    };
    seq.dedup();
    let tol = 1e-6 + 0.05 * seq.iter().fold(0.0f64, |m, o| m.max(o.abs()));
    let is_zero = |o: &f64| o.abs() <= tol;
    let first = seq.iter().position(|o| !is_zero(o));
    let Some(first) = first else { return Kind::Other };
    let seq = &seq[first..];
    let few = seq.len() <= MAX_TEST_ORDERS;
    // Reversed or returned to midship before the ship turned: the heel test, whatever follows.
    if few && seq.len() >= 2 && (is_zero(&seq[1]) || seq[0].signum() == -seq[1].signum()) && is_rapid_action(rec) {
        return Kind::RapidRudder;
    }
    let same_size = |a: f64, b: f64| (a.abs() - b.abs()).abs() <= tol;
    let body = if seq.len() > 1 && is_zero(&seq[seq.len() - 1]) { &seq[..seq.len() - 1] } else { seq };
    if body.len() >= 2 && body.windows(2).all(|w| w[0].signum() == -w[1].signum() && same_size(w[0], w[1])) {
        return Kind::Zigzag;
    }
    if !few {
        return Kind::Other;
    }
    let turns: Vec<f64> = seq.iter().copied().filter(|o| !is_zero(o)).collect();
    let with_pullouts = seq.iter().enumerate().all(|(i, o)| (i % 2 == 1) == is_zero(o));
    if with_pullouts && turns.windows(2).all(|w| same_size(w[0], w[1])) {
        return Kind::Turning;
    }
    let mut distinct = seq.to_vec();
    distinct.sort_by(f64::total_cmp);
    distinct.dedup_by(|a, b| (*a - *b).abs() <= tol);
    if distinct.len() >= 3 { Kind::Spiral } else { Kind::Other }
}

fn merge(out: &mut Map<String, Value>, v: Value) {
    if let Value::Object(m) = v {
        out.extend(m.into_iter().filter(|(_, v)| !v.is_null()));
    }
}

/// The measures of the record's kind of manoeuvre, plus the pull-outs and the largest heel.
pub fn summary(rec: &Record) -> Map<String, Value> {
    let mut out = Map::new();
    let k = kind(rec);
    match k {
        Kind::RapidRudder => {
            if let Some(m) = rapid_rudder(rec) {
                merge(&mut out, serde_json::to_value(m).unwrap_or(Value::Null));
            }
        }
        Kind::Zigzag => {
            if let Some(z) = zigzag(rec) {
                merge(&mut out, serde_json::to_value(z).unwrap_or(Value::Null));
            }
        }
        Kind::Turning => {
            if let Some(t) = turning(rec) {
                merge(&mut out, serde_json::to_value(t).unwrap_or(Value::Null));
            }
        }
        Kind::Other => {}
        Kind::Spiral | Kind::ReverseSpiral => {
            // A reverse spiral holds commanded rates between marks; a direct one holds orders.
            let curve = if k == Kind::Spiral { direct_spiral(rec) } else { reverse_spiral(rec) };
            if curve.at_rudder_stop > 0 {
                out.insert("spiral_points_at_rudder_stop".into(), curve.at_rudder_stop.into());
            }
            if curve.unsteady > 0 {
                out.insert("spiral_points_unsteady".into(), curve.unsteady.into());
            }
            let points = curve.points;
            if points.len() < 3 {
                return finish(rec, k, out);
            }
            if let Some(l) = spiral_loop(&points) {
                out.insert("spiral_loop_width_deg".into(), l.width_deg.into());
                out.insert("spiral_loop_height_degps".into(), l.height_degps.into());
            } else if let Some(g) = branch_gap(&points) {
                out.insert("spiral_gap_rudder_deg".into(), g.rudder_deg.into());
                out.insert("spiral_gap_degps".into(), g.gap_degps.into());
            }
            out.insert("spiral_rudder_deg".into(), points.iter().map(|p| p.rudder_deg).collect::<Vec<_>>().into());
            out.insert("spiral_rate_degps".into(), points.iter().map(|p| p.rate_degps).collect::<Vec<_>>().into());
        }
    }
    if k == Kind::Turning {
        every_turn(rec, &mut out);
    }
    let pulls = pullouts(rec);
    // A turning circle, or a zig-zag ended with a pull-out (zigzag.rhai and vszz.rhai with
    // `pullout`): the order returns to midship only there.
    if matches!(k, Kind::Turning | Kind::Zigzag) {
        if let Some(p) = pulls.first() {
            out.insert("residual_rate_degps".into(), p.residual_rate_degps.into());
            out.insert("residual_rate_settled".into(), p.settled.into());
        }
        if pulls.len() > 1 {
            out.insert(
                "residual_rates_degps".into(),
                pulls.iter().map(|p| p.residual_rate_degps).collect::<Vec<_>>().into(),
            );
            out.insert("residual_rates_settled".into(), pulls.iter().map(|p| p.settled).collect::<Vec<_>>().into());
        }
    }
    finish(rec, k, out)
}

/// A turning measure's key (as [`fn@turning`] gives it for the first turn) and the key of the list
/// of it for every turn.
const PER_TURN_KEYS: [(&str, &str); 19] = [
    ("side", "sides"),
    ("rudder_deg", "rudders_deg"),
    ("execute_time_s", "execute_times_s"),
    ("advance_m", "advances_m"),
    ("advance_L", "advances_L"),
    ("transfer_m", "transfers_m"),
    ("transfer_L", "transfers_L"),
    ("tactical_diameter_m", "tactical_diameters_m"),
    ("tactical_diameter_L", "tactical_diameters_L"),
    ("time_90_s", "times_90_s"),
    ("time_180_s", "times_180_s"),
    ("steady_diameter_m", "steady_diameters_m"),
    ("steady_diameter_L", "steady_diameters_L"),
    ("steady_speed_mps", "steady_speeds_mps"),
    ("steady_speed_ratio", "steady_speed_ratios"),
    ("steady_drift_deg", "steady_drifts_deg"),
    ("steady_rate_degps", "steady_rates_degps"),
    ("first_inward_heel_deg", "first_inward_heels_deg"),
    ("steady_heel_deg", "steady_heels_deg"),
];

/// A record with more than one turn (the pull-out test's turn to each side) lists every turn's
/// measures ([`turns`]), in order, beside the first turn's (`advances_L` beside `advance_L`, as
/// `residual_rates_degps` beside `residual_rate_degps`); a measure a turn does not reach is
/// `null` in its list, and a list no turn reaches is left out.
fn every_turn(rec: &Record, out: &mut Map<String, Value>) {
    let all = turns(rec);
    if all.len() < 2 {
        return;
    }
    let maps: Vec<Value> = all.iter().map(|t| serde_json::to_value(t).unwrap_or(Value::Null)).collect();
    for (one, list) in PER_TURN_KEYS {
        let values: Vec<Value> = maps.iter().map(|m| m.get(one).cloned().unwrap_or(Value::Null)).collect();
        if values.iter().any(|v| !v.is_null()) {
            out.insert(list.into(), values.into());
        }
    }
}

/// Adds what every record has: the largest heel (not of a run that blew up, nor of one without
/// roll, [`has_roll`]) and the kind of manoeuvre.
fn finish(rec: &Record, k: Kind, mut out: Map<String, Value>) -> Map<String, Value> {
    if !super::diverged(rec) && has_roll(rec) {
        let max_heel = rec.samples.iter().map(|s| s.phi.abs()).fold(0.0, f64::max).to_degrees();
        out.insert("max_heel_deg".into(), max_heel.into());
    }
    out.insert("manoeuvre".into(), k.as_str().into());
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::measures::testing::{record, sample};
    use crate::sim::OrderChange;

    fn with_orders(orders: &[f64]) -> Record {
        let mut rec = record(vec![sample(0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0)], 100.0, 1.0);
        rec.orders =
            orders.iter().enumerate().map(|(i, &o)| OrderChange { t_s: i as f64, rudder_rad: o, n_rps: 1.0 }).collect();
        rec
    }

    #[test]
    fn the_orders_tell_the_kind_of_manoeuvre() {
        assert_eq!(kind(&with_orders(&[0.17, -0.17, 0.17, -0.17])), Kind::Zigzag);
        assert_eq!(kind(&with_orders(&[0.17, -0.17, 0.17, 0.0])), Kind::Zigzag);
        assert_eq!(kind(&with_orders(&[0.6])), Kind::Turning);
        assert_eq!(kind(&with_orders(&[0.6, 0.0])), Kind::Turning);
        assert_eq!(kind(&with_orders(&[0.35, 0.0, -0.35, 0.0])), Kind::Turning, "pull-outs both sides");
        assert_eq!(kind(&with_orders(&[0.26, 0.09, 0.0, -0.09, -0.26])), Kind::Spiral);
        assert_eq!(kind(&with_orders(&[])), Kind::Other);
        let pid: Vec<f64> = (0..200).map(|i| 0.01 * (i as f64).sin()).collect();
        assert_eq!(kind(&with_orders(&pid)), Kind::Other);
    }

    /// Orders of one magnitude alternating in sign are a zig-zag however many there are (70
    /// executes were "other"), with or without a last return to midship.
    #[test]
    fn a_zigzag_of_any_length_is_a_zigzag() {
        let long: Vec<f64> = (0..70).map(|i| if i % 2 == 0 { 0.17 } else { -0.17 }).collect();
        assert_eq!(kind(&with_orders(&long)), Kind::Zigzag);
        let mut with_pullout = long.clone();
        with_pullout.push(0.0);
        assert_eq!(kind(&with_orders(&with_pullout)), Kind::Zigzag);
        // One order of another size among them is no zig-zag.
        let mut broken = long;
        broken[40] = -0.3;
        assert_eq!(kind(&with_orders(&broken)), Kind::Other);
    }

    /// A record with a reverse spiral's marks is one, whatever its orders: one held at the stop
    /// (a rate beyond the ship) looks like a turn.
    #[test]
    fn the_reverse_spirals_marks_tell_it() {
        let mut rec = with_orders(&[0.61]);
        assert_eq!(kind(&rec), Kind::Turning);
        rec.marks = vec![crate::sim::record::Event { t_s: 0.0, label: "rate 5.0".into() }];
        assert_eq!(kind(&rec), Kind::ReverseSpiral);
        assert_eq!(summary(&rec)["manoeuvre"], "reverse_spiral");
    }

    /// No heel is measured without roll: a record whose heel and roll rate are zero throughout
    /// has no `max_heel_deg`.
    #[test]
    fn no_max_heel_without_roll() {
        let mut rec = with_orders(&[0.6]);
        assert!(!summary(&rec).contains_key("max_heel_deg"));
        rec.samples[0].phi = 0.01;
        assert!((summary(&rec)["max_heel_deg"].as_f64().unwrap() - 0.01f64.to_degrees()).abs() < 1e-12);
    }
}
