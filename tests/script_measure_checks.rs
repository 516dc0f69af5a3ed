//! The standard scripts refuse what they cannot run, the script contract's signatures and
//! marks, and the measures' classification of the record and their frame (through the water,
//! over ground, without roll).

use helmsman::measures::summary::{Kind, kind, summary};
use helmsman::measures::{turning, turns};
use helmsman::model::Ship;
use helmsman::script::{ScriptHelmsman, standard_script};
use helmsman::sim::{EndReason, Record, RunConfig, run};
use serde_json::Value;
use std::path::Path;

fn ship(name: &str, overrides: &[(&str, &str)]) -> Ship {
    let overrides: Vec<(String, String)> = overrides.iter().map(|(k, v)| (k.to_string(), v.to_string())).collect();
    Ship::load(Path::new(&format!("ships/{name}.toml")), &overrides).unwrap_or_else(|e| panic!("{name}: {e}"))
}

fn kv(pairs: &[(&str, &str)]) -> Vec<(String, String)> {
    pairs.iter().map(|(k, v)| (k.to_string(), v.to_string())).collect()
}

fn run_std(s: &Ship, name: &str, params: &[(&str, &str)], duration_s: f64) -> Record {
    let src = standard_script(name).unwrap_or_else(|| panic!("no standard script {name}"));
    let mut h = ScriptHelmsman::compile(name, src, &kv(params), None).unwrap_or_else(|e| panic!("{name}: {e}"));
    run(s, &mut h, &RunConfig { duration_s, ..Default::default() }).expect("an approach")
}

fn run_src(s: &Ship, src: &str, duration_s: f64) -> Record {
    let mut h = ScriptHelmsman::compile("t.rhai", src, &[], None).unwrap_or_else(|e| panic!("{e}"));
    run(s, &mut h, &RunConfig { duration_s, ..Default::default() }).expect("an approach")
}

fn number(m: &serde_json::Map<String, Value>, key: &str) -> f64 {
    m.get(key).and_then(Value::as_f64).unwrap_or_else(|| panic!("no number `{key}` in {m:?}"))
}

// ---- the rudder stop --------------------------------------------------------------------------

/// The README: the standard scripts refuse "a rudder angle beyond the ship's stop". The Otello's
/// steering gear stops at 35° (its ship file); 50° can never be reached (the rapid rudder action
/// waited for it until the 34 247 s backstop) or held (the turn and the pull-out ran at 35° and
/// reported it as the test asked for; the autopilot's limit was silently the stop).
#[test]
fn a_rudder_beyond_the_ships_stop_is_refused_at_the_start() {
    let otello = ship("otello_ballast", &[]);
    assert!((otello.rudder.max_rad.to_degrees() - 35.0).abs() < 1e-9);
    for (script, key) in [
        ("rapid_rudder.rhai", "rudder"),
        ("turning.rhai", "rudder"),
        ("pullout.rhai", "rudder"),
        ("autopilot.rhai", "rudder_limit"),
    ] {
        let rec = run_std(&otello, script, &[(key, "50")], 40_000.0);
        assert_eq!(rec.end.reason, EndReason::ScriptError, "{script}: {:?}", rec.end);
        assert_eq!(rec.end.t_s, 0.0, "{script}: refused at the start, not after the run");
        let m = &rec.end.message;
        assert!(m.starts_with(&format!("{script}:")) && m.contains("beyond the ship's maximum 35"), "{script}: {m}");
        let place: Vec<&str> = m.split(':').take(3).collect();
        assert!(
            place[1].parse::<usize>().is_ok() && place[2].parse::<usize>().is_ok(),
            "{script}: line and column: {m}"
        );
    }
    // At the stop itself, the IMO turning circle's 35°, they run (a short piece of each).
    for (script, params) in [
        ("rapid_rudder.rhai", vec![("rudder", "35"), ("settle", "5")]),
        ("turning.rhai", vec![("rudder", "35"), ("until_heading", "20")]),
        ("pullout.rhai", vec![("rudder", "35"), ("turn", "20"), ("hold", "5"), ("sides", "starboard")]),
        ("autopilot.rhai", vec![("rudder_limit", "35"), ("hold", "20")]),
    ] {
        let rec = run_std(&otello, script, &params, 2000.0);
        assert_eq!(rec.end.reason, EndReason::ScriptStop, "{script}: {:?}", rec.end);
    }
}

// ---- the kind of manoeuvre --------------------------------------------------------------------

/// A zig-zag is a zig-zag at any number of executes: 70 executes gave `manoeuvre "other"` and
/// no overshoots. Every execute but the first reverses a swing that then overshoots, so n
/// executes give n − 1 overshoots (zigzag.rhai's header: the default 4 give three).
#[test]
fn a_zigzag_of_many_executes_is_a_zigzag() {
    let kvlcc2 = ship("kvlcc2_model", &[]);
    let rec = run_std(&kvlcc2, "zigzag.rhai", &[("executes", "70")], 20_000.0);
    assert_eq!(rec.end.reason, EndReason::ScriptStop, "{:?}", rec.end);
    assert_eq!(kind(&rec), Kind::Zigzag);
    let m = summary(&rec);
    assert_eq!(m["manoeuvre"], "zigzag");
    assert_eq!(m["execute_times_s"].as_array().map(Vec::len), Some(70), "{m:?}");
    let overshoots = m["overshoots_deg"].as_array().expect("overshoots");
    assert_eq!(overshoots.len(), 69);
    assert!(overshoots.iter().all(|o| o.as_f64().is_some_and(|o| o > 0.0)), "{overshoots:?}");
}

/// A reverse spiral is a reverse spiral: a commanded rate beyond the ship (5 °/s on the 7 m
/// KVLCC2 is r' = r L/U0 = 0.52, against about 0.3 hard over: reverse_spiral.rhai's header) holds
/// the rudder at its stop, which the orders alone cannot tell from a turning circle (it was
/// reported as one, with an advance and a tactical diameter). The point is at the stop, and said
/// so; a default reverse spiral was `manoeuvre "other"`.
#[test]
fn a_reverse_spiral_is_classified_as_one_even_at_the_rudder_stop() {
    let kvlcc2 = ship("kvlcc2_model", &[]);
    let rec = run_std(&kvlcc2, "reverse_spiral.rhai", &[("rates", "5")], 5000.0);
    assert_eq!(rec.end.reason, EndReason::ScriptStop, "{:?}", rec.end);
    let m = summary(&rec);
    assert_eq!(m["manoeuvre"], "reverse_spiral", "{m:?}");
    assert_eq!(m.get("spiral_points_at_rudder_stop").and_then(Value::as_u64), Some(1), "{m:?}");
    for key in ["advance_L", "tactical_diameter_L", "steady_diameter_L", "overshoots_deg"] {
        assert!(!m.contains_key(key), "a reverse spiral has no `{key}`: {m:?}");
    }
    // Rates the ship can turn at give the spiral's points, one per rate, in the sense asked.
    let rec = run_std(&kvlcc2, "reverse_spiral.rhai", &[("rates", "0.3,0,-0.3")], 5000.0);
    let m = summary(&rec);
    assert_eq!(m["manoeuvre"], "reverse_spiral", "{m:?}");
    let rates: Vec<f64> = m["spiral_rate_degps"].as_array().expect("points").iter().filter_map(Value::as_f64).collect();
    assert_eq!(rates.len(), 3, "{m:?}");
    assert!(rates[0] > 0.25 && rates[1].abs() < 0.05 && rates[2] < -0.25, "{rates:?}");
}

// ---- turns, over ground and through the water -------------------------------------------------

/// A uniform current only adds its velocity to the kinematics (README, MODEL.md §1): the motion
/// through the water, and so the steady turning circle through the water, is the still-water one.
/// The steady diameter is that circle (4.31 L fitted to the trochoid over ground, against 3.50 L
/// in still water); it agrees with 2V/r of the same turn. Advance, transfer and tactical diameter
/// are over ground: a current towards the east across a turn from a northerly approach leaves
/// the advance (north) as it is and adds its drift c·t₉₀ to the transfer (east).
#[test]
fn the_steady_turning_diameter_is_the_circle_through_the_water() {
    let params = [("rudder", "35"), ("until_heading", "540")];
    let still = turning(&run_std(&ship("otello_ballast", &[]), "turning.rhai", &params, 5000.0)).expect("a turn");
    let c = 0.5;
    let current =
        ship("otello_ballast", &[("effects.current.speed_mps", "0.5"), ("effects.current.towards_deg", "90")]);
    let drifted = turning(&run_std(&current, "turning.rhai", &params, 5000.0)).expect("a turn");
    let (d0, d1) = (still.steady_diameter_m.unwrap(), drifted.steady_diameter_m.expect("a steady diameter"));
    assert!(((d1 - d0) / d0).abs() < 0.002, "steady diameter {d1:.1} m in the current, {d0:.1} m in still water");
    let kinematic = 2.0 * drifted.steady_speed_mps.unwrap() / drifted.steady_rate_degps.unwrap().to_radians();
    assert!(((d1 - kinematic) / kinematic).abs() < 0.01, "{d1:.1} m against 2V/r = {kinematic:.1} m");
    // Over ground.
    let (a0, a1) = (still.advance_m.unwrap(), drifted.advance_m.unwrap());
    assert!((a1 - a0).abs() < 0.01, "advance {a1} vs {a0}");
    let expected_transfer = still.transfer_m.unwrap() + c * still.time_90_s.unwrap();
    assert!((drifted.transfer_m.unwrap() - expected_transfer).abs() < 0.1, "{drifted:?}");
    assert!((drifted.time_90_s.unwrap() - still.time_90_s.unwrap()).abs() < 1e-6);
}

/// pullout.rhai returns the rudder at the interpolated instant of 360° (`at:`); the pull-out's
/// return time is that instant, not the sample after it.
#[test]
fn a_pullout_returns_at_the_ordered_instant() {
    let rec = run_std(&ship("otello_ballast", &[]), "pullout.rhai", &[("sides", "starboard")], 5000.0);
    let back = rec.orders.iter().find(|o| o.rudder_rad == 0.0 && o.t_s > 0.0).expect("the return order").t_s;
    let pull = &helmsman::measures::pullouts(&rec)[0];
    assert_eq!(pull.return_time_s, back);
    let after = rec.samples.iter().find(|p| p.t >= back).expect("a sample after the return");
    assert!(after.t > back, "the return falls between samples ({back} s), so the test can fail");
    let end = rec.samples.last().unwrap().t;
    assert!((pull.duration_s - (end - back)).abs() < 1e-9, "{pull:?}");
}

/// zigzag.rhai and vszz.rhai with `pullout` end with the rudder at midship; "the residual rate of
/// turn is the pull-out measure", so the summary gives it, as for a turn (it gave none).
#[test]
fn a_zigzag_ended_with_a_pullout_gives_its_residual_rate() {
    let otello = ship("otello_ballast", &[]);
    for script in ["zigzag.rhai", "vszz.rhai"] {
        let rec = run_std(&otello, script, &[("pullout", "true")], 5000.0);
        assert_eq!(rec.end.reason, EndReason::ScriptStop, "{script}: {:?}", rec.end);
        let m = summary(&rec);
        assert_eq!(m["manoeuvre"], "zigzag", "{script}");
        let pulls = helmsman::measures::pullouts(&rec);
        assert_eq!(pulls.len(), 1, "{script}: {pulls:?}");
        assert_eq!(number(&m, "residual_rate_degps"), pulls[0].residual_rate_degps, "{script}");
        assert_eq!(m["residual_rate_settled"], pulls[0].settled, "{script}");
        // Without the pull-out there is none.
        let plain = summary(&run_std(&otello, script, &[], 5000.0));
        assert!(!plain.contains_key("residual_rate_degps"), "{script}: {plain:?}");
    }
}

/// The pull-out test turns to both sides (pullout.rhai); the measures of each turn are there,
/// in order, beside the first turn's (only the starboard turn's were). Each turn's side and
/// rudder are the script's orders, its execute the script's mark, and its steady diameter the
/// 2V/r of its own steady turn.
#[test]
fn a_pullout_test_gives_the_measures_of_both_turns() {
    let rec = run_std(&ship("kvlcc2_model", &[]), "pullout.rhai", &[], 5000.0);
    assert_eq!(rec.end.reason, EndReason::ScriptStop, "{:?}", rec.end);
    let m = summary(&rec);
    assert_eq!(m["manoeuvre"], "turning");
    assert_eq!(m["sides"], serde_json::json!(["starboard", "port"]), "{m:?}");
    assert_eq!(m["rudders_deg"], serde_json::json!([20.0, -20.0]), "{m:?}");
    let port_mark = rec.marks.iter().find(|e| e.label == "execute port").expect("the port execute's mark").t_s;
    let executes: Vec<f64> = m["execute_times_s"].as_array().unwrap().iter().filter_map(Value::as_f64).collect();
    assert_eq!(executes.len(), 2);
    assert!((executes[1] - port_mark).abs() <= rec.control_dt_s + 1e-9, "{executes:?} vs the mark at {port_mark}");
    for key in ["advances_L", "transfers_L", "tactical_diameters_L", "steady_diameters_L", "residual_rates_degps"] {
        let v = m[key].as_array().unwrap_or_else(|| panic!("no `{key}`: {m:?}"));
        assert!(v.len() == 2 && v.iter().all(|x| x.as_f64().is_some_and(f64::is_finite)), "{key}: {v:?}");
    }
    // The first turn's single values are the first of each list.
    assert_eq!(m["advances_L"][0], m["advance_L"]);
    let all = turns(&rec);
    assert_eq!(all.len(), 2);
    for t in &all {
        let kinematic = 2.0 * t.steady_speed_mps.unwrap() / t.steady_rate_degps.unwrap().to_radians();
        assert!(t.steady_rate_degps.unwrap() > 0.0, "in the sense of the turn: {t:?}");
        assert!(((t.steady_diameter_m.unwrap() - kinematic) / kinematic).abs() < 0.02, "{t:?}");
    }
    // A single turn has no lists.
    let one = summary(&run_std(&ship("kvlcc2_model", &[]), "pullout.rhai", &[("sides", "port")], 5000.0));
    assert!(!one.contains_key("sides") && !one.contains_key("advances_L"), "{one:?}");
}

/// A ship without a roll model (the Esso Osaka has no `[roll]`) has no heel: its heel measures
/// are absent, not 0° (max_heel_deg printed 0.0000). A ship with one shows them.
#[test]
fn a_ship_without_roll_has_no_heel_measures() {
    let esso = ship("esso_osaka", &[]);
    assert!(esso.roll.is_none());
    let rec = run_std(&esso, "turning.rhai", &[("until_heading", "400")], 5000.0);
    assert_eq!(rec.end.reason, EndReason::ScriptStop, "{:?}", rec.end);
    let m = summary(&rec);
    assert!(m.contains_key("advance_L"), "{m:?}");
    for key in ["max_heel_deg", "steady_heel_deg", "first_inward_heel_deg"] {
        assert!(!m.contains_key(key), "`{key}` without roll: {m:?}");
    }
    let t = turning(&rec).expect("a turn");
    assert_eq!((t.max_heel_deg, t.steady_heel_deg, t.first_inward_heel_deg), (None, None, None));
    let auto = summary(&run_std(&esso, "autopilot.rhai", &[], 5000.0));
    assert!(!auto.contains_key("max_heel_deg"), "{auto:?}");
    // The Otello heels outward in a steady turn.
    let otello = summary(&run_std(&ship("otello_ballast", &[]), "turning.rhai", &[("until_heading", "400")], 5000.0));
    assert!(number(&otello, "max_heel_deg") > 0.0 && number(&otello, "steady_heel_deg") > 0.0, "{otello:?}");
}

// ---- the script contract ----------------------------------------------------------------------

/// `step` and `init` receive the state map: defined without a parameter they are refused like
/// one with two (they ran, without the map), with the script's name, line and column.
#[test]
fn step_and_init_without_the_state_parameter_are_refused() {
    let compile = |src: &str| ScriptHelmsman::compile("t.rhai", src, &[], None);
    let e = compile("let a = 1;\nfn step() { 0.0 }").unwrap_err();
    assert_eq!((e.line, e.column), (Some(2), Some(1)), "{e}");
    assert!(e.to_string().starts_with("t.rhai:2:1: `fn step` must take one parameter"), "{e}");
    let e = compile("fn init() { }\nfn step(s) { 0.0 }").unwrap_err();
    assert!(e.to_string().starts_with("t.rhai:1:1: `fn init` must take one parameter"), "{e}");
    let e = compile("fn step(s) { 0.0 }\n  fn init(a, b) { }").unwrap_err();
    assert!(e.to_string().starts_with("t.rhai:2:3: `fn init` must take one parameter"), "{e}");
    assert!(compile("fn init(s) { }\nfn step(s) { 0.0 }").is_ok());
}

/// A UTF-8 byte-order mark, as some editors write one, is no part of the script (it was a
/// syntax error, "Unexpected '\u{feff}'"); positions are counted without it.
#[test]
fn a_leading_byte_order_mark_is_dropped() {
    let kvlcc2 = ship("kvlcc2_model", &[]);
    let rec = run_src(&kvlcc2, "\u{feff}// a script\nfn step(s) { 5.0 }", 1.0);
    assert_eq!(rec.end.reason, EndReason::Duration, "{:?}", rec.end);
    assert!((rec.samples.last().unwrap().delta_c.to_degrees() - 5.0).abs() < 1e-9);
    let e = ScriptHelmsman::compile("t.rhai", "\u{feff}let a = ;\nfn step(s) { 0.0 }", &[], None).unwrap_err();
    assert_eq!((e.line, e.column), (Some(1), Some(9)), "{e}");
    let src = standard_script("zigzag.rhai").unwrap();
    assert!(ScriptHelmsman::compile("zigzag.rhai", &format!("\u{feff}{src}"), &[], None).is_ok());
}

/// A mark is an event of the run: at a time from its start to the end of the next control step,
/// the latest an `at` may name (a mark at 10⁹ s put events far beyond a 1 s record). A time
/// before the start, beyond that, or not finite stops the run at the call; a time in the past
/// of the run (a crossing in the last step) stands.
#[test]
fn a_mark_outside_the_run_is_an_error_at_the_call() {
    let kvlcc2 = ship("kvlcc2_model", &[]);
    for t in ["1e9", "-1.0", "s.t + 2.0 * s.control_dt", "1.0 / 0.0"] {
        let rec = run_src(&kvlcc2, &format!("fn step(s) {{\n  if s.t > 0.5 {{ mark(\"x\", {t}); }}\n  0.0\n}}"), 1.1);
        assert_eq!(rec.end.reason, EndReason::ScriptError, "{t}: {:?}", rec.end);
        assert!(rec.end.message.starts_with("t.rhai:2:18: mark(label, t)"), "{t}: {}", rec.end.message);
        assert!(rec.marks.is_empty(), "{t}: {:?}", rec.marks);
    }
    let src = "fn step(s) {\n  if s.t > 0.5 && s.t < 0.52 { mark(\"back\", 0.0); mark(\"next\", s.t + s.control_dt); }\n  0.0\n}";
    let rec = run_src(&kvlcc2, src, 1.1);
    assert_eq!(rec.end.reason, EndReason::Duration, "{:?}", rec.end);
    assert_eq!(rec.marks.len(), 2);
    assert!(rec.marks.iter().all(|m| m.t_s >= 0.0 && m.t_s <= rec.end.t_s), "{:?}", rec.marks);
    // In init, and at the top level before the run (only t = 0 there).
    let rec = run_src(&kvlcc2, "fn init(s) {\n  mark(\"x\", 5.0);\n}\nfn step(s) { 0.0 }", 1.0);
    assert!(rec.end.message.starts_with("t.rhai:2:3: mark(label, t)"), "{:?}", rec.end);
    let e = ScriptHelmsman::compile("t.rhai", "mark(\"x\", 5.0);\nfn step(s) { 0.0 }", &[], None).unwrap_err();
    assert!(e.to_string().starts_with("t.rhai:1:1: mark(label, 5"), "{e}");
    assert!(ScriptHelmsman::compile("t.rhai", "mark(\"x\", 0.0);\nfn step(s) { 0.0 }", &[], None).is_ok());
}
