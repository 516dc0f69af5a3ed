//! The 4-DOF core against published numbers (DATA.md), symmetry, conservation, convergence and
//! limiting cases. Expected values come from DATA.md and the literature, never from this code.

use helmsman::measures::{TurningMeasures, turning, zigzag};
use helmsman::model::Ship;
use helmsman::sim::{
    Context, EndReason, Events, FixedRudder, HelmError, Helmsman, Observation, Orders, Record, RunConfig, run,
};
use std::path::Path;

fn ship(path: &str, sets: &[(&str, &str)]) -> Ship {
    let sets: Vec<(String, String)> = sets.iter().map(|(k, v)| (k.to_string(), v.to_string())).collect();
    Ship::load(Path::new(path), &sets).unwrap_or_else(|e| panic!("{e}"))
}

fn turn(ship: &Ship, rudder_deg: f64, cfg: RunConfig) -> (Record, TurningMeasures) {
    let rec = run(ship, &mut FixedRudder(rudder_deg.to_radians()), &cfg).expect("approach");
    let m = turning(&rec).expect("a turn");
    (rec, m)
}

fn assert_rel(what: &str, got: f64, want: f64, tol: f64) {
    assert!(((got - want) / want).abs() <= tol, "{what}: got {got:.5}, want {want} ± {:.2} %", tol * 100.0);
}

/// KVLCC2 model, MMG 2015 set, 35° at 15.8 °/s from t = 0, u0 = 1.179 m/s, 0.03 s (DATA.md §3).
/// The issue asks for 1 %; the tests hold 0.3 % so that a regression shows long before that.
fn kvlcc2_turn(sets: &[(&str, &str)], rudder_deg: f64) -> TurningMeasures {
    let s = ship("ships/kvlcc2_model.toml", sets);
    let cfg = RunConfig { duration_s: 120.0, speed_mps: Some(1.179), dt_s: Some(0.03), ..Default::default() };
    turn(&s, rudder_deg, cfg).1
}

const MARIN_RPM: [(&str, &str); 3] =
    [("approach.rpm", "618.66"), ("approach.solve", "none"), ("resistance.r0_prime", "0.01546")];

#[test]
fn kvlcc2_starboard_turn_at_marin_rpm_matches_reference() {
    let m = kvlcc2_turn(&MARIN_RPM, 35.0);
    assert_rel("advance", m.advance_L.unwrap(), 3.303, 0.003);
    assert_rel("transfer", m.transfer_L.unwrap(), 1.446, 0.003);
    assert_rel("tactical diameter", m.tactical_diameter_L.unwrap(), 3.342, 0.003);
}

#[test]
fn kvlcc2_port_turn_at_marin_rpm_matches_reference() {
    let m = kvlcc2_turn(&MARIN_RPM, -35.0);
    assert_rel("advance", m.advance_L.unwrap(), 3.326, 0.003);
    assert_rel("transfer", m.transfer_L.unwrap(), 1.453, 0.003);
    assert_rel("tactical diameter", m.tactical_diameter_L.unwrap(), 3.341, 0.003);
}

#[test]
fn kvlcc2_rpm_solved_for_captive_resistance_matches_reference() {
    let s = ship("ships/kvlcc2_model.toml", &[]);
    let a = helmsman::model::approach::solve_approach(&s, Some(1.179)).unwrap();
    assert_rel("n", a.n_rps, 11.852, 0.001);
    let m = kvlcc2_turn(&[], 35.0);
    assert_rel("advance", m.advance_L.unwrap(), 3.079, 0.003);
    assert_rel("transfer", m.transfer_L.unwrap(), 1.331, 0.003);
    assert_rel("tactical diameter", m.tactical_diameter_L.unwrap(), 3.118, 0.003);
}

/// Lee et al. 2003 at C_B 0.8325, SR 0.2493 against the thesis' Esso Osaka estimate column
/// (DATA.md §2): 0.2 % or half a unit of the last printed digit.
#[test]
fn lee_formulas_reproduce_the_thesis_esso_osaka_column() {
    let want: [(&str, f64, f64); 11] = [
        ("x_vr", 0.1874, 0.00005),
        ("y_v", -0.3453, 0.00005),
        ("y_vvv", 1.7446, 0.00005),
        ("y_vvr", 0.2881, 0.00005),
        ("y_vrr", 0.5047, 0.00005),
        ("y_rrr", -9.3991e-4, 0.000000005),
        ("n_v", -0.1247, 0.00005),
        ("n_vvv", 0.0384, 0.00005),
        ("n_vvr", -0.1919, 0.00005),
        ("n_vrr", 0.0832, 0.00005),
        ("n_rrr", -0.0015, 0.00005),
    ];
    let mut sets: Vec<(&str, &str)> =
        vec![("hull.derivatives.stern_shape_sr", "0.2493"), ("hull.derivatives.x_vr_over_my", "-0.25")];
    let keys: Vec<String> = want.iter().map(|(n, _, _)| format!("hull.derivatives.{n}")).collect();
    sets.extend(keys.iter().map(|k| (k.as_str(), "\"lee\"")));
    let s = ship("ships/esso_osaka.toml", &sets);
    assert_rel("C_B", s.c_b, 0.8325, 0.0002);
    let m_y_prime = s.m_y / (s.half_rho_l_d() * s.l);
    assert!((m_y_prime - 0.2498).abs() < 0.00005, "m'_y = {m_y_prime}");
    for (name, value, half_unit) in want {
        let info = s.derivative_info.iter().find(|d| d.name == name).unwrap();
        assert_eq!(info.source, "lee", "{name}");
        let tol = (0.002 * value.abs()).max(half_unit);
        assert!((info.value - value).abs() <= tol, "{name}: {} vs {value}", info.value);
    }
}

/// A thesis-form ship with C_R = 1 and no effects is symmetric: a port turn mirrors a starboard
/// turn, measures equal and heel opposite.
#[test]
fn otello_port_turn_mirrors_starboard_turn() {
    let s = ship("ships/otello_ballast.toml", &[("rudder.c_r_asymmetry", "0")]);
    let cfg = RunConfig { duration_s: 400.0, ..Default::default() };
    let (rs, ms) = turn(&s, 15.0, cfg.clone());
    let (rp, mp) = turn(&s, -15.0, cfg);
    for (what, a, b) in [
        ("advance", ms.advance_m, mp.advance_m),
        ("transfer", ms.transfer_m, mp.transfer_m),
        ("tactical diameter", ms.tactical_diameter_m, mp.tactical_diameter_m),
    ] {
        let (a, b) = (a.unwrap(), b.unwrap());
        assert!(((a - b) / a).abs() < 1e-9, "{what}: {a} vs {b}");
    }
    assert_eq!(rs.samples.len(), rp.samples.len());
    for (a, b) in rs.samples.iter().zip(&rp.samples) {
        let scale = 1e-9 * (1.0 + a.phi.abs().max(1e-3));
        assert!((a.phi + b.phi).abs() <= scale, "heel not opposite at t = {}: {} vs {}", a.t, a.phi, b.phi);
        assert!((a.y + b.y).abs() <= 1e-9 * (1.0 + a.y.abs()), "track not mirrored at t = {}", a.t);
    }
    // In a starboard turn the rudder force first heels the ship inwards (to starboard).
    assert!(ms.first_inward_heel_deg.unwrap() > 0.0);
}

/// The approach condition is an equilibrium: a straight run holds its speed.
#[test]
fn straight_run_holds_the_approach_speed() {
    for path in ["ships/otello_ballast.toml", "ships/esso_osaka.toml", "ships/kvlcc2_model.toml", "ships/faust.toml"] {
        let s = ship(path, &[]);
        let rec = run(&s, &mut FixedRudder(0.0), &RunConfig { duration_s: 600.0, ..Default::default() }).unwrap();
        let u0 = rec.approach_speed_mps;
        for smp in &rec.samples {
            assert!(((smp.speed - u0) / u0).abs() < 1e-6, "{path}: U = {} at t = {}", smp.speed, smp.t);
            assert!(smp.psi == 0.0 && smp.phi == 0.0);
        }
        assert_eq!(rec.end.reason, EndReason::Duration);
    }
}

/// A plain Rust 10°/10° zig-zag for the convergence test (the Rhai one lives in scripts/).
struct ZigZag {
    rudder: f64,
    side: f64,
}

impl Helmsman for ZigZag {
    fn step(&mut self, _c: &Context, obs: &Observation, _e: &mut Events) -> Result<Orders, HelmError> {
        let hc = obs.now.heading_change;
        if self.side * hc >= self.rudder {
            self.side = -self.side;
        }
        Ok(Orders { rudder_rad: self.side * self.rudder, ..Default::default() })
    }
}

/// The rudder held at 0 until `t_exec`, then ordered to `rudder` at that exact instant (an order
/// with `at_s`, as a script's `#{ rudder: …, at: t }`), however coarse the control step.
struct ExecuteAt {
    t_exec: f64,
    rudder: f64,
}

impl Helmsman for ExecuteAt {
    fn step(&mut self, c: &Context, obs: &Observation, _e: &mut Events) -> Result<Orders, HelmError> {
        let t = obs.now.t;
        if t >= self.t_exec {
            return Ok(Orders { rudder_rad: self.rudder, ..Default::default() });
        }
        let at_s = (t + c.control_dt_s > self.t_exec).then_some(self.t_exec);
        Ok(Orders { rudder_rad: if at_s.is_some() { self.rudder } else { 0.0 }, at_s, ..Default::default() })
    }
}

/// MODEL.md §11 measures a turn "from the rudder execute": with the order given at 50.05 s, the
/// advance, transfer and times are the same at a 0.1 s and a 2 s control step (the samples fall
/// at 50.1 and 52 s). Taken from the first sample after the execute, as they were, the advance
/// at 2 s came out 2.9 % short and time_90 1.9 % short.
#[test]
fn turning_measures_start_at_the_execute_not_at_the_next_sample() {
    let s = ship("ships/otello_ballast.toml", &[]);
    let measure = |control_dt: f64| {
        let cfg = RunConfig { duration_s: 400.0, control_dt_s: Some(control_dt), ..Default::default() };
        let rec = run(&s, &mut ExecuteAt { t_exec: 50.05, rudder: 35f64.to_radians() }, &cfg).unwrap();
        turning(&rec).expect("a turn")
    };
    let (fine, coarse) = (measure(0.1), measure(2.0));
    assert_eq!(coarse.execute_time_s, 50.05);
    for (what, a, b) in [
        ("advance", fine.advance_m.unwrap(), coarse.advance_m.unwrap()),
        ("transfer", fine.transfer_m.unwrap(), coarse.transfer_m.unwrap()),
        ("tactical diameter", fine.tactical_diameter_m.unwrap(), coarse.tactical_diameter_m.unwrap()),
        ("time to 90°", fine.time_90_s.unwrap(), coarse.time_90_s.unwrap()),
    ] {
        assert!(((a - b) / a).abs() < 2e-4, "{what}: {a} at 0.1 s, {b} at 2 s");
    }
}

/// The zig-zag's initial heading, initial turning and times start at the first execute itself too.
#[test]
fn zigzag_measures_start_at_the_first_execute() {
    let s = ship("ships/otello_ballast.toml", &[]);
    struct Late(ExecuteAt, ZigZag);
    impl Helmsman for Late {
        fn step(&mut self, c: &Context, o: &Observation, e: &mut Events) -> Result<Orders, HelmError> {
            if o.now.t < self.0.t_exec { self.0.step(c, o, e) } else { self.1.step(c, o, e) }
        }
    }
    let measure = |control_dt: f64| {
        let cfg = RunConfig { duration_s: 400.0, control_dt_s: Some(control_dt), ..Default::default() };
        let rudder = 10f64.to_radians();
        let mut helm = Late(ExecuteAt { t_exec: 50.05, rudder }, ZigZag { rudder, side: 1.0 });
        zigzag(&run(&s, &mut helm, &cfg).unwrap()).expect("a zig-zag")
    };
    let (fine, coarse) = (measure(0.1), measure(1.0));
    assert_eq!(coarse.execute_times_s[0], 50.05);
    let (a, b) = (fine.initial_turning_m.unwrap(), coarse.initial_turning_m.unwrap());
    assert!(((a - b) / a).abs() < 1e-3, "initial turning {a} m at 0.1 s, {b} m at 1 s");
    let (a, b) = (fine.time_to_10deg_s.unwrap(), coarse.time_to_10deg_s.unwrap());
    assert!((a - b).abs() < 0.05, "time to 10°: {a} s at 0.1 s, {b} s at 1 s");
    // The time to the 2nd execute is that of the executes it reports.
    let t = &coarse.execute_times_s;
    assert!((coarse.time_to_second_execute_s.unwrap() - (t[1] - t[0])).abs() < 1e-9);
}

/// MODEL.md §12 holds the orders over each step. A propeller without an engine takes an rpm order
/// at once; the first RK4 stage of the step after the order used to see the old speed, which made
/// that step first order: u 10 s after a step from 11.9 to 5 rps on the KVLCC2 model changed by
/// 5.2e-5, 2.6e-5, 1.3e-5 m/s as the step halved. Held over the step, the order leaves only
/// RK4's error, which on so slow a response is at rounding.
#[test]
fn an_rpm_step_keeps_the_integrator_fourth_order() {
    struct RpmStep;
    impl Helmsman for RpmStep {
        fn step(&mut self, _c: &Context, o: &Observation, _e: &mut Events) -> Result<Orders, HelmError> {
            Ok(Orders { n_rps: (o.now.t >= 20.0 - 1e-9).then_some(5.0), ..Default::default() })
        }
    }
    let s = ship("ships/kvlcc2_model.toml", &[]);
    let u_at_30 = |dt: f64| {
        let cfg = RunConfig { duration_s: 30.0, dt_s: Some(dt), control_dt_s: Some(0.06), ..Default::default() };
        let rec = run(&s, &mut RpmStep, &cfg).unwrap();
        assert_eq!(rec.end.reason, EndReason::Duration, "{:?}", rec.end);
        let last = rec.samples.last().unwrap();
        assert!((last.t - 30.0).abs() < 1e-9 && (last.n - 5.0).abs() < 1e-12, "{last:?}");
        last.u
    };
    let (a, b, c) = (u_at_30(0.06), u_at_30(0.03), u_at_30(0.015));
    assert!((a - b).abs() < 1e-9 && (b - c).abs() < 1e-9, "u(30 s) {a}, {b}, {c} m/s at steps of 0.06, 0.03, 0.015 s");
}

/// With the propeller ordered to stop, the governor runs n down and the ship slows: the thrust
/// never exceeds the approach thrust and the speed never grows (the B-series cubic beyond its
/// zero-thrust advance ratio had pushed the Otello to 97 kn).
#[test]
fn a_propeller_ordered_to_stop_slows_the_ship() {
    // Ships with an engine (the governor follows the order) and without one (the propeller
    // takes the order at once; it used to keep the approach rpm, ignoring `--rpm`).
    for file in
        ["ships/otello_ballast.toml", "ships/aida_loaded.toml", "ships/esso_osaka.toml", "ships/kvlcc2_model.toml"]
    {
        let s = ship(file, &[]);
        let cfg = RunConfig { duration_s: 200.0 * s.l / s.approach.speed_mps, rps: Some(0.0), ..Default::default() };
        let rec = run(&s, &mut FixedRudder(0.0), &cfg).expect("approach");
        let first = rec.samples[0];
        for w in rec.samples.windows(2) {
            assert!(
                w[1].speed <= w[0].speed + 1e-9,
                "{file}: speeds up at {} s: {} → {}",
                w[1].t,
                w[0].speed,
                w[1].speed
            );
            assert!(w[1].thrust <= first.thrust, "{file}: thrust {} N at {} s", w[1].thrust, w[1].t);
        }
        let last = rec.last().expect("samples");
        assert!(last.speed < 0.5 * first.speed, "{file}: {} of {} m/s left", last.speed, first.speed);
    }
}

/// MODEL.md §6 clamps the thesis rudder's slip ratio to [0, 0.95] "and reports" it. While the
/// governor runs the Otello's propeller down at speed the slip goes negative; the report must not
/// depend on whether a sample falls then (it was collected at the samples only).
#[test]
fn the_slip_clamp_is_reported_between_samples_too() {
    let s = ship("ships/otello_ballast.toml", &[]);
    let clamped = |rps: Option<f64>, sample_every: usize| {
        let cfg = RunConfig { duration_s: 300.0, rps, sample_every: Some(sample_every), ..Default::default() };
        run(&s, &mut FixedRudder(0.0), &cfg).expect("approach").slip_clamped
    };
    assert!(!clamped(None, 1), "the approach condition is inside the clamp");
    assert!(clamped(Some(0.0), 1));
    assert!(clamped(Some(0.0), 1_000_000), "with the first sample only");
}

/// At 0.2 kn the Otello's 0.005 L/U0 is 9.3 s, past RK4's stability on its 17.5 s roll period:
/// a 10° turn "capsized" at 75° of heel after 162 s. The default step now resolves the roll too,
/// and the heel of so slow a turn is nothing.
#[test]
fn a_very_slow_turn_neither_capsizes_nor_heels() {
    let s = ship("ships/otello_ballast.toml", &[]);
    let cfg = RunConfig { duration_s: 3000.0, speed_mps: Some(0.2 * 1852.0 / 3600.0), ..Default::default() };
    let rec = run(&s, &mut FixedRudder(10f64.to_radians()), &cfg).expect("approach");
    assert_eq!(rec.end.reason, EndReason::Duration, "{:?}", rec.end);
    let max_heel = rec.samples.iter().map(|p| p.phi.abs()).fold(0.0, f64::max).to_degrees();
    assert!(max_heel < 0.01, "max heel {max_heel}° at 0.2 kn");
    assert!(rec.dt_s <= s.roll.unwrap().natural_period_s() / 50.0 + 1e-12, "dt {}", rec.dt_s);
}

fn zigzag_measures(s: &Ship, dt: f64, control_dt: f64) -> (TurningMeasures, Vec<f64>) {
    let cfg = RunConfig { duration_s: 400.0, dt_s: Some(dt), control_dt_s: Some(control_dt), ..Default::default() };
    let (_, tm) = turn(s, 35.0, cfg.clone());
    let rec = run(s, &mut ZigZag { rudder: 10f64.to_radians(), side: 1.0 }, &cfg).unwrap();
    (tm, zigzag(&rec).unwrap().overshoots_deg)
}

/// MODEL.md §12: with the control step fixed, halving the integration step changes the measures by
/// < 0.01 %; halving both by < 0.5 %.
#[test]
fn measures_converge_in_the_time_step() {
    let s = ship("ships/otello_ballast.toml", &[]);
    let (t1, z1) = zigzag_measures(&s, 0.1, 0.1);
    let (t2, z2) = zigzag_measures(&s, 0.05, 0.1);
    let (t3, z3) = zigzag_measures(&s, 0.05, 0.05);
    let rel = |a: f64, b: f64| ((a - b) / a).abs();
    for (a, b, c, what) in [
        (t1.advance_m.unwrap(), t2.advance_m.unwrap(), t3.advance_m.unwrap(), "advance"),
        (
            t1.tactical_diameter_m.unwrap(),
            t2.tactical_diameter_m.unwrap(),
            t3.tactical_diameter_m.unwrap(),
            "tactical diameter",
        ),
    ] {
        assert!(rel(a, b) < 1e-4, "{what}: dt halved changes {a} → {b}");
        assert!(rel(a, c) < 5e-3, "{what}: both halved changes {a} → {c}");
    }
    assert!(z1.len() >= 2 && z1.len() == z2.len());
    for i in 0..2 {
        assert!(rel(z1[i], z2[i]) < 1e-4, "overshoot {i}: {} → {}", z1[i], z2[i]);
        assert!(rel(z1[i], z3[i]) < 5e-3, "overshoot {i}: {} → {}", z1[i], z3[i]);
    }
}

/// Stops the propeller and holds hard rudder: the ship slows below 0.2 U0.
struct StopEngine;

impl Helmsman for StopEngine {
    fn step(&mut self, _c: &Context, _o: &Observation, _e: &mut Events) -> Result<Orders, HelmError> {
        Ok(Orders { rudder_rad: 35f64.to_radians(), n_rps: Some(0.0), ..Default::default() })
    }
}

/// Orders a fixed rpm straight ahead.
struct OrderRpm(f64);

impl Helmsman for OrderRpm {
    fn step(&mut self, _c: &Context, _o: &Observation, _e: &mut Events) -> Result<Orders, HelmError> {
        Ok(Orders { rudder_rad: 0.0, n_rps: Some(self.0), ..Default::default() })
    }
}

/// A ship file without `[engine]` has no rpm limit of its own: an order beyond 3 × the approach
/// rpm ends the run as a script error naming the limit (10⁵ rpm drove the Esso Osaka to
/// 19,590 kn), while 2 × is followed at once.
#[test]
fn an_rpm_order_far_beyond_the_approach_is_refused_without_an_engine() {
    let esso = ship("ships/esso_osaka.toml", &[]);
    let n0 = 51.0 / 60.0;
    let rec = run(&esso, &mut OrderRpm(1e5 / 60.0), &RunConfig { duration_s: 100.0, ..Default::default() }).unwrap();
    assert_eq!(rec.end.reason, EndReason::ScriptError, "{:?}", rec.end);
    assert!(rec.end.message.contains("3 × the approach rpm 51.0"), "{}", rec.end.message);
    let rec = run(&esso, &mut OrderRpm(2.0 * n0), &RunConfig { duration_s: 100.0, ..Default::default() }).unwrap();
    assert_eq!(rec.end.reason, EndReason::Duration, "{:?}", rec.end);
    assert!((rec.last().unwrap().n - 2.0 * n0).abs() < 1e-12 && rec.last().unwrap().speed > rec.samples[0].speed);
}

#[test]
fn each_end_reason_triggers() {
    let kv = ship("ships/kvlcc2_model.toml", &[]);
    let rec = run(&kv, &mut StopEngine, &RunConfig { duration_s: 2000.0, ..Default::default() }).unwrap();
    assert_eq!(rec.end.reason, EndReason::LowSpeed, "{}", rec.end.message);

    let capsizing = ship("ships/otello_ballast.toml", &[("roll.capsize_deg", "1.0")]);
    let rec =
        run(&capsizing, &mut FixedRudder(35f64.to_radians()), &RunConfig { duration_s: 600.0, ..Default::default() })
            .unwrap();
    assert_eq!(rec.end.reason, EndReason::Capsize, "{}", rec.end.message);
    assert!(rec.end.message.contains("capsize"));

    let blowing_up = ship("ships/otello_ballast.toml", &[("hull.derivatives.n_r", "1e300")]);
    let rec =
        run(&blowing_up, &mut FixedRudder(10f64.to_radians()), &RunConfig { duration_s: 600.0, ..Default::default() })
            .unwrap();
    assert_eq!(rec.end.reason, EndReason::NonFinite, "{}", rec.end.message);

    let rec = run(&kv, &mut FixedRudder(0.0), &RunConfig { duration_s: 5.0, ..Default::default() }).unwrap();
    assert_eq!(rec.end.reason, EndReason::Duration);
    assert!((rec.end.t_s - 5.0).abs() < 1e-9);
}

/// The unmodified PCTC (Lee's positive Y'_vvv kept) runs away in a 15° turn, as the thesis
/// reports: the run must end with a clear reason, not a silent nonsense result.
#[test]
fn unmodified_pctc_turn_ends_with_a_clear_reason() {
    let s = ship("ships/otello_ballast.toml", &[("hull.corrections.y_vvv", "1.0")]);
    let rec =
        run(&s, &mut FixedRudder(15f64.to_radians()), &RunConfig { duration_s: 1500.0, ..Default::default() }).unwrap();
    assert_eq!(rec.end.reason, EndReason::DriftOutOfRange, "ended {:?}: {}", rec.end.reason, rec.end.message);
    assert!(rec.end.message.contains("drift"));
}

/// MODEL.md §6: Esso Osaka, 35° starboard turn at 10 kn with the capped defaults a_H = 0.82,
/// x'_H = −0.45 gives advance / tactical diameter 3.23 / 3.29 L; KVLCC2's a_H = 0.312,
/// x'_H = −0.464 would give 3.66 / 3.66 L (to half a unit of the printed digit).
#[test]
fn esso_osaka_turn_depends_on_the_rudder_hull_interaction_as_model_md_says() {
    let cfg = RunConfig { duration_s: 1500.0, ..Default::default() };
    for (sets, ad, dt) in
        [(vec![], 3.23, 3.29), (vec![("rudder.a_h", "0.312"), ("rudder.x_h_prime", "-0.464")], 3.66, 3.66)]
    {
        let s = ship("ships/esso_osaka.toml", &sets);
        let (_, m) = turn(&s, 35.0, cfg.clone());
        assert!((m.advance_L.unwrap() - ad).abs() <= 0.005, "{sets:?}: advance {:.4} L vs {ad}", m.advance_L.unwrap());
        assert!(
            (m.tactical_diameter_L.unwrap() - dt).abs() <= 0.005,
            "{sets:?}: tactical diameter {:.4} L vs {dt}",
            m.tactical_diameter_L.unwrap()
        );
    }
}

/// The rudder's own roll lever (`effects.rudder_roll_lever`) moves the rudder's heeling moment
/// alone: K_R doubles with the scale, the hull's and fin's K stay, and, with no heel-induced
/// force in the model, the track and heading are those of the ship without it, bit for bit.
/// A lower rudder force heels the ship further inwards at first and less outwards in the turn.
#[test]
fn the_rudders_roll_lever_moves_the_heel_alone() {
    let cfg = RunConfig { duration_s: 300.0, ..Default::default() };
    let plain = ship("ships/otello_ballast.toml", &[]);
    let low = ship("ships/otello_ballast.toml", &[("effects.rudder_roll_lever.scale", "2.0")]);
    let (ra, ma) = turn(&plain, 20.0, cfg.clone());
    let (rb, mb) = turn(&low, 20.0, cfg);
    assert_eq!(ra.samples.len(), rb.samples.len());
    let mut heel_differs = false;
    for (a, b) in ra.samples.iter().zip(&rb.samples) {
        assert_eq!((a.x, a.y, a.psi, a.u, a.v, a.r), (b.x, b.y, b.psi, b.u, b.v, b.r), "t = {}", a.t);
        assert_eq!((a.forces.hull.y, a.forces.rudder.y), (b.forces.hull.y, b.forces.rudder.y), "t = {}", a.t);
        assert_eq!(a.forces.hull.k, b.forces.hull.k, "hull K at t = {}", a.t);
        assert_eq!(a.forces.fin.k, b.forces.fin.k, "fin K at t = {}", a.t);
        let want = 2.0 * a.forces.rudder.k;
        assert!((b.forces.rudder.k - want).abs() <= 1e-12 * want.abs(), "rudder K at t = {}", a.t);
        heel_differs |= a.phi != b.phi;
    }
    assert!(heel_differs);
    let (inward_a, inward_b) = (ma.first_inward_heel_deg.unwrap(), mb.first_inward_heel_deg.unwrap());
    assert!(inward_b > inward_a && inward_a > 0.0, "first inward heel {inward_a}° → {inward_b}°");
    let (out_a, out_b) = (ma.steady_heel_deg.unwrap(), mb.steady_heel_deg.unwrap());
    assert!(out_b.abs() < out_a.abs(), "steady outward heel {out_a}° → {out_b}°");
}
