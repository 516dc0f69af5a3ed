//! Regression snapshots of every standard script on two ships (issue: Rhai scripts), with the
//! invariants that a snapshot must never be accepted without: zig-zag overshoots positive and
//! executes alternating, a starboard turn turning and heeling inwards first, spiral points
//! monotone outside the loop, and the KVLCC2 turn against the published numbers.
//!
//! Snapshots keep the measures and the record decimated to one row per 10 s, rounded to five
//! significant digits: stable across machines, yet a 0.1 % change shows.

use helmsman::measures::summary::{MEASURE_KEYS, summary};
use helmsman::measures::{spiral_loop, spiral_points, turning, zigzag};
use helmsman::model::Ship;
use helmsman::script::{RecordedInputs, ScriptHelmsman, standard_scripts};
use helmsman::sim::{EndReason, Record, RunConfig, run};
use serde_json::Value;
use std::fmt::Write;
use std::path::Path;

const SHIPS: [&str; 2] = ["otello_ballast", "kvlcc2_model"];

fn ship(name: &str) -> Ship {
    Ship::load(&Path::new("ships").join(format!("{name}.toml")), &[]).unwrap_or_else(|e| panic!("{e}"))
}

fn run_script(ship: &Ship, script: &str, params: &[(&str, &str)]) -> Record {
    let (_, src) = standard_scripts().iter().find(|(n, _)| *n == script).expect("standard script");
    let params: Vec<(String, String)> = params.iter().map(|(k, v)| (k.to_string(), v.to_string())).collect();
    let inputs = (script == "sequence.rhai").then(|| {
        let mut i =
            RecordedInputs::from_csv(&std::fs::read_to_string("tests/fixtures/rudder_sequence.csv").unwrap()).unwrap();
        // The recording is in full-scale seconds; a model plays it Froude-scaled.
        let k = ship.scale.sqrt();
        i.t.iter_mut().for_each(|t| *t /= k);
        i
    });
    let mut helm = ScriptHelmsman::compile(script, src, &params, inputs).unwrap_or_else(|e| panic!("{e}"));
    let cfg = RunConfig { duration_s: 400.0 * ship.l / ship.approach.speed_mps, ..Default::default() };
    run(ship, &mut helm, &cfg).expect("approach")
}

/// Five significant digits; tiny values (< 1e-9 of the scale) print as 0.
fn sig5(v: f64) -> String {
    if !v.is_finite() {
        return format!("{v}");
    }
    if v.abs() < 1e-9 {
        return "0".into();
    }
    format!("{:.*e}", 4, v)
}

fn round_json(v: &Value) -> String {
    match v {
        Value::Number(n) => n.as_f64().map(sig5).unwrap_or_else(|| n.to_string()),
        Value::Array(a) => format!("[{}]", a.iter().map(round_json).collect::<Vec<_>>().join(", ")),
        other => other.to_string(),
    }
}

fn snapshot_text(rec: &Record) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "end: {} at {} s ({})", rec.end.reason, sig5(rec.end.t_s), rec.end.message);
    for (k, v) in summary(rec) {
        let _ = writeln!(s, "{k} = {}", round_json(&v));
    }
    let _ = writeln!(
        s,
        "marks: {}",
        rec.marks.iter().map(|m| format!("{}@{}", m.label, sig5(m.t_s))).collect::<Vec<_>>().join(", ")
    );
    let _ = writeln!(s, "t_s x_m y_m heading_deg roll_deg speed_mps drift_deg rudder_deg rpm");
    let mut next = 0.0;
    for smp in &rec.samples {
        if smp.t + 1e-9 >= next {
            let row = [
                smp.t,
                smp.x,
                smp.y,
                smp.psi.to_degrees(),
                smp.phi.to_degrees(),
                smp.speed,
                smp.beta.to_degrees(),
                smp.delta.to_degrees(),
                smp.n * 60.0,
            ];
            let _ = writeln!(s, "{}", row.iter().map(|v| sig5(*v)).collect::<Vec<_>>().join(" "));
            next += 10.0;
        }
    }
    s
}

/// Parameters that make each script's run representative and not too long.
fn params_for(script: &str) -> Vec<(&'static str, &'static str)> {
    match script {
        "turning.rhai" => vec![("rudder", "35"), ("until_heading", "540"), ("pullout", "true")],
        "spiral.rhai" => vec![("steps", "15,5,0,-5,-15")],
        "reverse_spiral.rhai" => vec![("rates", "0.3,0,-0.3")],
        _ => vec![],
    }
}

#[test]
fn every_standard_script_on_two_ships_matches_its_snapshot() {
    for ship_name in SHIPS {
        let s = ship(ship_name);
        for (script, _) in standard_scripts() {
            let rec = run_script(&s, script, &params_for(script));
            assert_ne!(rec.end.reason, EndReason::ScriptError, "{ship_name} {script}: {}", rec.end.message);
            // The list that target files are checked against knows every key a run gives.
            for key in summary(&rec).keys() {
                assert!(MEASURE_KEYS.contains(&key.as_str()), "{ship_name} {script}: `{key}` is not in MEASURE_KEYS");
            }
            let name = format!("{}__{}", ship_name, script.trim_end_matches(".rhai"));
            insta::with_settings!({ snapshot_path => "../snapshots", prepend_module_to_snapshot => false, omit_expression => true }, {
                insta::assert_snapshot!(name, snapshot_text(&rec));
            });
        }
    }
}

#[test]
fn zigzag_overshoots_are_positive_and_executes_alternate() {
    for ship_name in SHIPS {
        for first in ["starboard", "port"] {
            let rec = run_script(&ship(ship_name), "zigzag.rhai", &[("first", first)]);
            let z = zigzag(&rec).expect("a zig-zag");
            assert!(z.overshoots_deg.len() >= 2, "{ship_name} {first}: {:?}", z.overshoots_deg);
            assert!(z.overshoots_deg.iter().all(|o| *o > 0.0), "{ship_name} {first}: {:?}", z.overshoots_deg);
            let signs: Vec<f64> = rec.orders.iter().map(|o| o.rudder_rad.signum()).filter(|s| *s != 0.0).collect();
            assert!(signs.windows(2).all(|w| w[0] == -w[1]), "{ship_name} {first}: executes do not alternate");
            assert_eq!(signs[0], if first == "starboard" { 1.0 } else { -1.0 });
        }
    }
}

#[test]
fn a_starboard_turn_turns_to_starboard_and_heels_inwards_first() {
    for ship_name in SHIPS {
        let rec = run_script(&ship(ship_name), "turning.rhai", &[("rudder", "35"), ("side", "starboard")]);
        let hold: Vec<_> =
            rec.samples.iter().filter(|s| s.t > 30.0 / ship(ship_name).scale.sqrt() && s.delta_c > 0.0).collect();
        assert!(!hold.is_empty() && hold.iter().all(|s| s.r > 0.0), "{ship_name}: r > 0 in the held turn");
        let first_heel = rec.samples.iter().find(|s| s.phi.abs() > 1e-4).expect("heels");
        assert!(first_heel.phi > 0.0, "{ship_name}: the first heel is inwards (to starboard)");
        let m = turning(&rec).unwrap();
        assert!(m.steady_heel_deg.unwrap() > 0.0, "{ship_name}: steady heel is outwards");
    }
}

#[test]
fn spiral_points_are_monotone_outside_the_loop() {
    let rec = run_script(&ship("kvlcc2_model"), "spiral.rhai", &[]);
    let pts = spiral_points(&rec);
    assert!(pts.len() >= 10, "{} points", pts.len());
    let lp = spiral_loop(&pts);
    let half = lp.map_or(0.0, |l| l.width_deg / 2.0 + l.centre_deg.abs()) + 1e-9;
    let mut outside: Vec<_> = pts.iter().filter(|p| p.rudder_deg.abs() > half).collect();
    outside.sort_by(|a, b| a.rudder_deg.total_cmp(&b.rudder_deg));
    assert!(outside.len() >= 6);
    for w in outside.windows(2) {
        if w[1].rudder_deg > w[0].rudder_deg {
            assert!(w[1].rate_degps > w[0].rate_degps, "rate of turn not monotone: {:?} then {:?}", w[0], w[1]);
        }
    }
}

/// The KVLCC2 snapshot's measures against the published numbers (DATA.md §3, n solved for
/// R'_0 = 0.022): a snapshot cannot be accepted with wrong physics.
#[test]
fn kvlcc2_turning_script_matches_the_published_turn() {
    let rec = run_script(&ship("kvlcc2_model"), "turning.rhai", &params_for("turning.rhai"));
    let m = turning(&rec).unwrap();
    for (what, got, want) in [
        ("advance", m.advance_L, 3.079),
        ("transfer", m.transfer_L, 1.331),
        ("tactical diameter", m.tactical_diameter_L, 3.118),
    ] {
        let got = got.unwrap();
        assert!(((got - want) / want).abs() < 0.01, "{what}: {got} vs {want}");
    }
}

/// DATA.md §3: with γ_R = 0.395/0.640 the KVLCC2 set has an instability loop on one side only —
/// after a port turn the pull-out settles at 0.17–0.19 °/s (full scale), after a starboard turn
/// it decays to zero.
#[test]
fn kvlcc2_pullout_is_unstable_to_port_only() {
    let s = ship("kvlcc2_model");
    let full_scale = |r: f64| r / s.scale.sqrt();
    for (side, lo, hi) in [("starboard", -0.01, 0.01), ("port", -0.19, -0.17)] {
        let rec = run_script(&s, "turning.rhai", &[("side", side), ("pullout", "true"), ("pullout_time", "600")]);
        let p = helmsman::measures::pullout(&rec).expect("a pull-out");
        let r = full_scale(p.residual_rate_degps);
        assert!(r >= lo && r <= hi, "{side}: residual rate {r:.4} °/s full scale, expected [{lo}, {hi}]");
    }
}
