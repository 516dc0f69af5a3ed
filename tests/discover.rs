//! Discovery (DISCOVERY.md "How it is tested"): the fixed smoke set — one large case per effect on
//! the Otello (seed 1), two null cases, one confusable pair, the out-of-library case and the thesis
//! case — and the bad-input cases of the issue, each with a clear message.
//!
//! Each case synthesises the standard manoeuvre set (10°/10° zig-zags to both sides, a 20°/20°
//! zig-zag to starboard, 20° turning circles with pull-outs to both sides; the port turn is held
//! out), imports it as measured data and runs discovery from the unmodified ship file.
//! Cases marked `#[ignore]` are known misses of this implementation (see the reason); run them
//! with `cargo test --release --test discover -- --ignored`.

use helmsman::data::Measured;
use helmsman::discover::protocol::{case_runs, find_case, synthetic_trial};
use helmsman::discover::synth::NoiseLevel;
use helmsman::discover::{Discovery, Options, discover};
use helmsman::model::Ship;
use std::path::Path;
use std::process::Command;

const OTELLO: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/ships/otello_ballast.toml");
const KVLCC2: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/ships/kvlcc2_model.toml");

fn ship(overrides: &[(&str, &str)]) -> Ship {
    let ov: Vec<(String, String)> = overrides.iter().map(|(k, v)| (k.to_string(), v.to_string())).collect();
    Ship::load(Path::new(OTELLO), &ov).unwrap_or_else(|e| panic!("{e}"))
}

/// One synthetic trial as measured data.
fn trial(truth: &Ship, base: &Ship, script: &str, params: &[(&str, &str)], seed: u64, name: &str) -> Measured {
    synthetic_trial(NoiseLevel::Nominal, truth, base, script, params, seed, name).unwrap_or_else(|e| panic!("{e}"))
}

/// The standard manoeuvre set: (fit runs, held-out runs).
fn standard_set(truth: &Ship, base: &Ship, seed: u64, turns: bool) -> (Vec<Measured>, Vec<Measured>) {
    let mut fit = vec![
        trial(truth, base, "zigzag.rhai", &[("rudder", "10")], seed, "zz10s"),
        trial(truth, base, "zigzag.rhai", &[("rudder", "10"), ("first", "port")], seed + 100, "zz10p"),
        trial(truth, base, "zigzag.rhai", &[("rudder", "20")], seed + 200, "zz20s"),
    ];
    let mut hold = Vec::new();
    if turns {
        let tc = |side: &str, s: u64, n: &str| {
            trial(
                truth,
                base,
                "turning.rhai",
                &[("rudder", "20"), ("side", side), ("until_heading", "360"), ("pullout", "true")],
                s,
                n,
            )
        };
        fit.push(tc("starboard", seed + 300, "tc20s"));
        hold.push(tc("port", seed + 400, "tc20p"));
    }
    (fit, hold)
}

fn run_case(truth_set: &[(&str, &str)], base_set: &[(&str, &str)], turns: bool) -> Discovery {
    let base = ship(base_set);
    let mut all: Vec<(&str, &str)> = base_set.to_vec();
    all.extend_from_slice(truth_set);
    let truth = ship(&all);
    let (fit, hold) = standard_set(&truth, &base, 1, turns);
    let opt = Options { resimulate: false, ..Options::default() };
    let d = discover(&base, &fit, &hold, &opt).unwrap_or_else(|e| panic!("{e}"));
    eprintln!(
        "truth {truth_set:?}: named {:?}",
        d.named
            .iter()
            .map(|n| (n.effect.clone(), n.params.clone(), n.inclusion, n.delta_bic, n.confusion_set.clone()))
            .collect::<Vec<_>>()
    );
    d
}

/// The pass rules "named" and "fitted" (large sizes: within 10 %), and honest confusion sets.
fn assert_named(d: &Discovery, effect: &str, param: &str, truth: f64) {
    assert_named_within(d, effect, param, truth, 0.1);
}

/// [`assert_named`] with the fitted value within `tol` of the truth, relative (0.25 for the
/// small sizes).
fn assert_named_within(d: &Discovery, effect: &str, param: &str, truth: f64, tol: f64) {
    let first = d.named.first().unwrap_or_else(|| panic!("nothing named; expected {effect}"));
    assert!(
        first.effect == effect || first.confusion_set.iter().any(|e| e == effect),
        "first named {} (set {:?}), expected {effect}",
        first.effect,
        first.confusion_set
    );
    for n in &d.named[1..] {
        assert!(
            n.inclusion < 0.8 || first.confusion_set.contains(&n.effect),
            "also named {} with inclusion {}",
            n.effect,
            n.inclusion
        );
    }
    if first.effect == effect {
        let v = first.params[param].as_f64().expect("a fitted value");
        assert!((v - truth).abs() <= tol * truth.abs(), "{effect}.{param} = {v}, truth {truth}");
    }
    honest_sets(d);
}

fn honest_sets(d: &Discovery) {
    let a = &d.report["audit"];
    let keys: Vec<String> = a["effects"].as_array().unwrap().iter().map(|v| v.as_str().unwrap().to_string()).collect();
    for n in &d.named {
        assert!(n.confusion_set.len() <= 3, "confusion set {:?} has more than 3 members", n.confusion_set);
        let i = keys.iter().position(|k| *k == n.effect).unwrap();
        for m in &n.confusion_set[1..] {
            let j = keys.iter().position(|k| k == m).unwrap();
            assert!(a["cos"][i][j].as_f64().unwrap() > 0.9, "{} and {m} in one set with |cos| ≤ 0.9", n.effect);
        }
    }
}

#[test]
fn large_wind() {
    let d = run_case(&[("effects.wind.speed_mps", "12"), ("effects.wind.from_deg", "45")], &[], true);
    assert_named(&d, "wind", "speed_mps", 12.0);
    let from = d.named[0].params["from_deg"].as_f64().unwrap();
    assert!((from - 45.0).abs() < 4.5, "from {from}°");
}

#[test]
fn large_current() {
    let d = run_case(&[("effects.current.speed_mps", "0.5"), ("effects.current.towards_deg", "90")], &[], true);
    assert_named(&d, "current", "speed_mps", 0.5);
}

/// The truth is N'_φ alone; Y'_φ, which the data do not pay for, is held at its baseline 0 (with
/// both free the effect earned less ΔBIC than N'_v and was named in 4 of the protocol's 5 seeds).
#[test]
fn large_roll_coupling() {
    let d = run_case(&[("effects.roll_coupling.n_phi", "0.02")], &[], true);
    assert_named(&d, "roll_coupling", "n_phi", 0.02);
    assert_eq!(d.named[0].held, ["y_phi"]);
    assert_eq!(d.named[0].params["y_phi"].as_f64(), Some(0.0));
    assert!(!d.named[0].ci95.contains_key("y_phi"), "a held parameter has no interval");
    assert!(helmsman::discover::report::to_text(&d).contains("held at the baseline: roll_coupling y_phi = 0"));
}

/// The smoother's own residual, taken off before the selection, is what lets the roll coupling be
/// told from N'_v. n_phi = 0.02 at the Otello's ≈2° heel is ΔN' ≈ 8e-4; with r and ṙ from the
/// recorded yaw rate the yaw equation resolves it, but the local cubic's own residual (its slope
/// and curvature kernels are not its value kernel) is nearly half of that equation's residual
/// RMS, and N'_v × 0.97 explained the sum better than the roll coupling: it was named in 5 of 5
/// of the protocol's seeds. With the offset (the baseline's residual on its own noise-free replays) the roll
/// coupling is named in 4 of 5 (before the sixteenth session, from the heading alone, nothing
/// reached ΔBIC 10).
#[test]
fn the_smoother_offset_tells_a_roll_coupling_from_n_v() {
    let base = ship(&[]);
    let truth = ship(&[("effects.roll_coupling.n_phi", "0.02")]);
    let (fit, hold) = standard_set(&truth, &base, 1, true);
    let opt = Options { resimulate: false, smoother_offset: false, ..Options::default() };
    let d = discover(&base, &fit, &hold, &opt).unwrap_or_else(|e| panic!("{e}"));
    let names: Vec<&str> = d.named.iter().map(|n| n.effect.as_str()).collect();
    assert_eq!(names.first(), Some(&"hull.corrections.n_v"), "without the offset: {names:?}");
}

#[test]
fn large_rudder_lift() {
    let d = run_case(&[("effects.rudder_lift.scale", "0.7")], &[], true);
    assert_named(&d, "rudder_lift", "scale", 0.7);
    // A weaker rudder shows where the rudder acts most: in the yaw moment, whose whitened RMS
    // stands out of the noise (1.64 against the unchanged ship's 0.84), and only there is every
    // zig-zag a gap.
    let rms: std::collections::HashMap<String, f64> = whitened_rms_before(&d).into_iter().collect();
    assert!(rms["N"] > 1.4 && rms["X"] < 1.2, "{rms:?}");
    let gaps = d.report["gaps"].as_array().expect("the gaps");
    let zigzags_with_an_n_gap =
        gaps.iter().filter(|g| g["channel"] == "N" && g["run"].as_str().is_some_and(|r| r.contains("zz"))).count();
    assert_eq!(zigzags_with_an_n_gap, 3, "{gaps:?}");
    assert!(gaps.iter().all(|g| g["channel"] != "X"), "{gaps:?}");
}

#[test]
fn large_rudder_offset() {
    let d = run_case(&[("effects.rudder_offset.deg", "1.5")], &[], true);
    assert_named(&d, "rudder_offset", "deg", 1.5);
}

/// The inverse dynamics alone fit the delay ≈ 2.3 s (the smoother's bias, see below); the bias
/// correction by simulation puts it back within 10 %.
#[test]
fn large_steering_delay() {
    let d = run_case(&[("effects.steering_delay.s", "2")], &[], true);
    assert_named(&d, "steering_delay", "s", 2.0);
}

/// On clean data the inverse dynamics see the rudder through the ±11 s smoother and fit the 2 s
/// delay ≈ 19 % long. Both corrections put it back within 5 %: the bias correction by
/// simulation (on by default), and the output-error refinement (asked for), which is judged
/// significant.
#[test]
fn the_smoother_bias_is_removed_on_clean_data() {
    let base = ship(&[]);
    let truth = ship(&[("effects.steering_delay.s", "2")]);
    let clean = |params: &[(&str, &str)], name: &str| {
        synthetic_trial(NoiseLevel::None, &truth, &base, "zigzag.rhai", params, 1, name)
            .unwrap_or_else(|e| panic!("{e}"))
    };
    let fit = vec![
        clean(&[("rudder", "10")], "zz10s"),
        clean(&[("rudder", "10"), ("first", "port")], "zz10p"),
        clean(&[("rudder", "20")], "zz20s"),
    ];
    let delay = |iterations: usize, bias_correction: bool| {
        let opt =
            Options { resimulate: false, output_error_iterations: iterations, bias_correction, ..Options::default() };
        let d = discover(&base, &fit, &[], &opt).unwrap_or_else(|e| panic!("{e}"));
        assert_eq!(d.named.first().map(|n| n.effect.as_str()), Some("steering_delay"));
        (d.named[0].params["s"].as_f64().unwrap(), d.report["output_error"].clone())
    };
    let (id, none_report) = delay(0, false);
    assert!(none_report.is_null(), "no refinement unless asked");
    assert!(id > 2.2, "the inverse dynamics alone are biased long: {id} s");
    let (corrected, _) = delay(0, true);
    assert!((corrected - 2.0).abs() <= 0.05 * 2.0, "bias-corrected delay {corrected} s");
    let (oe, report) = delay(6, false);
    assert_eq!(report["accepted"], true, "{report}");
    assert!(report["cost_after"].as_f64().unwrap() < 0.1 * report["cost_before"].as_f64().unwrap(), "{report}");
    assert!((oe - 2.0).abs() <= 0.05 * 2.0, "refined delay {oe} s");
}

#[test]
fn large_steering_delay_is_named_first() {
    let d = run_case(&[("effects.steering_delay.s", "2")], &[], true);
    assert_eq!(d.named.first().map(|n| n.effect.as_str()), Some("steering_delay"));
    let v = d.named[0].params["s"].as_f64().unwrap();
    assert!((v - 2.0).abs() <= 0.25 * 2.0, "delay {v} s (25 % rule)");
}

#[test]
fn large_yaw_moment() {
    let d = run_case(&[("effects.yaw_moment.n0", "0.002")], &[], true);
    assert_named(&d, "yaw_moment", "n0", 0.002);
}

#[test]
fn large_roll_lever() {
    let d = run_case(&[("effects.roll_lever.scale", "1.5")], &[], true);
    assert_named(&d, "roll_lever", "scale", 1.5);
}

#[test]
fn large_roll_damping() {
    // Named by the output-error screen on the heel: the inverse dynamics alone do not resolve
    // it (ΔBIC < 10; see output_error::HEEL_EFFECTS).
    let d = run_case(&[("effects.roll_damping.scale", "2")], &[], true);
    assert_named(&d, "roll_damping", "scale", 2.0);
    let ci = d.named[0].ci95["scale"].as_array().expect("an interval").clone();
    let (lo, hi) = (ci[0].as_f64().unwrap(), ci[1].as_f64().unwrap());
    assert!(lo <= 2.0 && 2.0 <= hi && hi - lo < 2.0, "95 % interval [{lo}, {hi}] for a scale of 2");
}

/// The small size (× 1.3) is named too: the heel screen counts its evidence on the effective
/// samples of the heel error the refined ship leaves, about 1,500 on these runs (thinned to one
/// per two smoother half-widths, as the steering channels are, 84: replay ΔBIC 2.8, unnamed).
#[test]
fn small_roll_damping_is_named_by_the_heel_screen() {
    let d = run_case(&[("effects.roll_damping.scale", "1.3")], &[], true);
    assert_named_within(&d, "roll_damping", "scale", 1.3, 0.25);
    let ci = d.named[0].ci95["scale"].as_array().expect("an interval").clone();
    let (lo, hi) = (ci[0].as_f64().unwrap(), ci[1].as_f64().unwrap());
    assert!(lo <= 1.3 && 1.3 <= hi && lo > 1.0, "95 % interval [{lo}, {hi}] for a scale of 1.3");
}

/// The heel screen's value is corrected for its estimator's bias, measured on the fitted ship's
/// own noisy replays, and then judged by the interval rule. In the protocol's Aida case with a
/// 12 m/s wind, seed 5, the wind is named right and the screen took roll damping × 1.10 from
/// the heel's replays (ΔBIC 15.6, inclusion 0.86); the same screen on the ship's own replays
/// with × 1.10 finds 1.17, so the corrected value is 1.03 and no change is inside its interval.
#[test]
fn the_heel_screen_names_nothing_its_bias_accounts_for() {
    let case = find_case("ships/aida_ballast.toml", "wind", "large").expect("the protocol case");
    let runs = case_runs(&case, 5).expect("the runs");
    let d = discover(&runs.base, &runs.fit, &runs.hold, &Options { seed: 5, resimulate: false, ..Options::default() })
        .expect("discovery");
    let names: Vec<&str> = d.named.iter().map(|n| n.effect.as_str()).collect();
    assert_eq!(names, ["wind"], "named {names:?}");
    let c = &d.report["output_error_screen"]["bias_correction"];
    assert_eq!(c["effect"], "roll_damping", "{c}");
    assert_eq!(c["clear_of_baseline"], false, "{c}");
    let (screened, corrected) = (c["screened"][0].as_f64().unwrap(), c["corrected"][0].as_f64().unwrap());
    assert!(screened > 1.05 && (corrected - 1.0).abs() < 0.05, "{c}");
    let text = helmsman::discover::report::to_text(&d);
    assert!(text.contains("not named (the heel screen's value, corrected for its bias"), "{text}");
}

#[test]
fn large_n_v_correction() {
    let d = run_case(&[("hull.corrections.n_v", "1.3")], &[], true);
    assert_named(&d, "hull.corrections.n_v", "factor", 1.3);
}

#[test]
fn large_y_vvv_sign() {
    // Y'_vvv × −1 relative to the ship file (whose correction is −1): +1. The 20° turns of that
    // ship run away (MODEL.md §7), so the case uses the three zig-zags only.
    let d = run_case(&[("hull.corrections.y_vvv", "1")], &[], false);
    assert_named(&d, "hull.corrections.y_vvv", "factor", 1.0);
}

/// The whitened residual's RMS of each channel, before any effect is added.
fn whitened_rms_before(d: &Discovery) -> Vec<(String, f64)> {
    let rows = d.report["residual"].as_array().expect("the residual table");
    rows.iter()
        .map(|r| (r["channel"].as_str().unwrap().to_string(), r["whitened_rms_before"].as_f64().unwrap()))
        .collect()
}

/// On the unchanged ship the whitened residual is noise of unit variance, so no channel of any
/// run is a gap. With the measured floor replayed as the noise (before the thirteenth session)
/// every channel's RMS was 2.0–2.8 and every channel of every run was listed.
#[test]
fn null_unchanged_ship() {
    let d = run_case(&[], &[], true);
    assert!(d.named.len() <= 1, "named {:?}", d.named.iter().map(|n| &n.effect).collect::<Vec<_>>());
    for (channel, rms) in whitened_rms_before(&d) {
        assert!((0.7..1.2).contains(&rms), "{channel}: whitened RMS {rms}");
    }
    let gaps = d.report["gaps"].as_array().expect("the gaps");
    assert!(gaps.len() <= 1, "{gaps:?}");
}

#[test]
fn null_added_mass_and_inertia_perturbed() {
    // ±5 % in parameters outside the library: added masses and yaw inertia (k_zz).
    let d = run_case(
        &[
            ("hull.added_mass.m_x_prime", "0.012347"),
            ("hull.added_mass.m_y_prime", "0.148787"),
            ("hull.k_zz", "0.2625"),
        ],
        &[],
        true,
    );
    assert!(d.named.len() <= 1, "named {:?}", d.named.iter().map(|n| &n.effect).collect::<Vec<_>>());
    // What they leave is reported, in the form an inertia error has.
    let un = d.report["unexplained"].as_array().unwrap();
    let yaw = un.iter().find(|u| u["channel"] == "N").unwrap_or_else(|| panic!("nothing left in N: {un:?}"));
    assert_eq!(yaw["term"]["signature"], "yaw acceleration ṙ", "{yaw}");
    assert!(yaw["term"]["reading"].as_str().is_some_and(|r| r.contains("inertia")), "{yaw}");
}

/// The inertia rival. Added masses and k_zz 5 % off (the null case above) leave in the yaw
/// equation a residual along its measured acceleration, which effects of the library can
/// partly imitate: without the rival, a 0.17 s steering delay and a rudder lift × 0.98 are
/// named from the sharp yaw equation the recorded yaw rate gives. With it the selection stops
/// at the first step where the acceleration explains the residual as well as the best effect,
/// says so, and names nothing.
#[test]
fn an_inertia_error_is_not_taken_by_a_library_effect() {
    let base = ship(&[]);
    let truth = ship(&[
        ("hull.added_mass.m_x_prime", "0.012347"),
        ("hull.added_mass.m_y_prime", "0.148787"),
        ("hull.k_zz", "0.2625"),
    ]);
    let (fit, hold) = standard_set(&truth, &base, 1, true);
    let run = |inertia_rival: bool| {
        let opt = Options { resimulate: false, inertia_rival, ..Options::default() };
        discover(&base, &fit, &hold, &opt).unwrap_or_else(|e| panic!("{e}"))
    };
    let names = |d: &Discovery| d.named.iter().map(|n| n.effect.clone()).collect::<Vec<_>>();
    let d = run(true);
    assert!(d.named.is_empty(), "named {:?}", names(&d));
    let rival = &d.report["inertia_rival"];
    assert!(
        rival["delta_bic"].as_f64().expect("the rival stopped the selection")
            >= rival["best_delta_bic"].as_f64().unwrap(),
        "{rival}"
    );
    let text = helmsman::discover::report::to_text(&d);
    assert!(text.contains("selection stopped: the best next effect, "), "{text}");
    let without = run(false);
    eprintln!("without the rival: {:?}", without.named.iter().map(|n| (&n.effect, &n.params)).collect::<Vec<_>>());
    assert!(!without.named.is_empty(), "without the rival nothing is named either");
}

/// Noise-free data of the unchanged ship (`synth --noise none`, as when planning a trial): what
/// is left is the smoother's own bias, far above a noise floor of nothing, and the inverse
/// dynamics selected a 0.65 s steering delay (ΔBIC 11). Its replays steered worse; the replay
/// guard's output-error refit brought it back to 0.003 s (95 % −0.27 … 0.18 s), and that
/// "rescue" was named. A refit that only returns to the baseline must rescue nothing. With the
/// zig-zags to both sides the rescue came back at 0.0034 s, cleared of 0 by its output-error
/// interval alone (the replays match almost exactly), while the report gave −0.09 … 0.10 s:
/// the rescue is judged by the interval the report gives.
#[test]
fn noise_free_data_of_the_unchanged_ship_name_nothing() {
    let scratch = scratch();
    let synth = |ship: &str, name: &str, first: &str| {
        let f = scratch.path().join(name);
        let f = f.to_str().unwrap().to_string();
        let (ok, err) = helmsman(&[
            "synth",
            "--ship",
            ship,
            "--script",
            "zigzag.rhai",
            "--param",
            &format!("first={first}"),
            "--noise",
            "none",
            "--out",
            &f,
            "--force",
        ]);
        assert!(ok, "{err}");
        f
    };
    let both_sides = [synth(OTELLO, "clean_otello_s.csv", "starboard"), synth(OTELLO, "clean_otello_p.csv", "port")];
    let cases = [
        (OTELLO, vec![both_sides[0].clone()]),
        (KVLCC2, vec![synth(KVLCC2, "clean_kvlcc2.csv", "starboard")]),
        (OTELLO, both_sides.to_vec()),
    ];
    for (ship, files) in cases {
        let mut args = vec!["discover", "--ship", ship, "--json"];
        for f in &files {
            args.extend(["--measured", f.as_str()]);
        }
        let out = Command::new(env!("CARGO_BIN_EXE_helmsman")).args(&args).output().expect("discover");
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        let d: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
        assert_eq!(d["named"].as_array().map(Vec::len), Some(0), "{ship}: named {}", d["named"]);
    }
}

/// The discovery of a protocol case at a seed, with the protocol's options (no re-simulation of
/// the improved ship's measures, which these tests do not look at).
fn discover_protocol_case(ship_file: &str, label: &str, size: &str, seed: u64) -> helmsman::discover::Discovery {
    let r = protocol_runs(ship_file, label, size, seed);
    let opt = Options { seed, resimulate: false, ..Options::default() };
    discover(&r.base, &r.fit, &r.hold, &opt).unwrap_or_else(|e| panic!("{e}"))
}

/// A case of the full protocol (`discover::protocol`) at one seed, its runs as the protocol makes
/// them.
fn protocol_runs(ship_file: &str, label: &str, size: &str, seed: u64) -> helmsman::discover::protocol::CaseRuns {
    use helmsman::discover::protocol::{case_runs, find_case};
    find_case(ship_file, label, size).and_then(|c| case_runs(&c, seed)).unwrap_or_else(|e| panic!("{e}"))
}

/// Where a run records the yaw rate (`synth` writes it, with 0.02 °/s of noise), the state
/// estimator takes r and ṙ from it, not from the heading differentiated once and twice. On a
/// noisy Otello zig-zag that leaves r and ṙ with under a fifth of the error, against the same run
/// without noise; a bias of the rate sensor is taken off; the heel and roll rate still come from
/// the heel (see `discover::estimate` for why).
#[test]
fn the_yaw_rate_and_its_slope_come_from_the_recorded_yaw_rate() {
    use helmsman::discover::estimate::{default_half_width, estimate};
    let otello = ship(&[]);
    let params = [("rudder", "10")];
    let noisy = trial(&otello, &otello, "zigzag.rhai", &params, 1000, "zz");
    let clean = synthetic_trial(NoiseLevel::None, &otello, &otello, "zigzag.rhai", &params, 1000, "zz").unwrap();
    assert!(noisy.yaw_rate_measured);
    let h = default_half_width(&otello, noisy.traces.u[0].hypot(noisy.traces.v[0]));
    let heading_only = |m: &Measured| {
        let mut m = m.clone();
        m.yaw_rate_measured = false;
        m
    };
    // Each way against itself on the noise-free run: the error is the noise's alone.
    let (truth_rate, with_rate) = (estimate(&otello, &clean, h), estimate(&otello, &noisy, h));
    let (truth_heading, without) =
        (estimate(&otello, &heading_only(&clean), h), estimate(&otello, &heading_only(&noisy), h));
    let rms_error =
        |a: &[f64], b: &[f64]| (a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum::<f64>() / a.len() as f64).sqrt();
    for (name, a, b, c, d) in [
        ("r", &with_rate.r, &truth_rate.r, &without.r, &truth_heading.r),
        ("ṙ", &with_rate.dr, &truth_rate.dr, &without.dr, &truth_heading.dr),
    ] {
        let (from_rate, from_heading) = (rms_error(a, b), rms_error(c, d));
        eprintln!("{name}: error {from_rate:.2e} from the yaw rate, {from_heading:.2e} from the heading");
        assert!(from_rate < 0.2 * from_heading, "{name}: {from_rate:.2e} against {from_heading:.2e}");
    }
    assert_eq!((&with_rate.p, &with_rate.dp), (&without.p, &without.dp));
    // A bias of 0.5 °/s changes the estimates only in their last digits.
    let mut biased = noisy.clone();
    biased.traces.r.iter_mut().for_each(|r| *r += 0.5f64.to_radians());
    let b = estimate(&otello, &biased, h);
    assert!(rms_error(&b.r, &with_rate.r) < 1e-12 && rms_error(&b.dr, &with_rate.dr) < 1e-12);
}

/// Every protocol case builds its ships and runs (a case whose truth sets a key its baseline
/// also sets, the thesis case, failed once `--set` refused keys given twice; only the full
/// protocol showed it).
#[test]
fn every_protocol_case_builds_its_ships() {
    use helmsman::discover::protocol::{case_ships, cases, find_case};
    for ship in ["otello_ballast", "kvlcc2_model", "aida_ballast"] {
        let file = format!("{}/ships/{ship}.toml", env!("CARGO_MANIFEST_DIR"));
        for case in cases(&file).unwrap_or_else(|e| panic!("{e}")) {
            case_ships(&case).unwrap_or_else(|e| panic!("{ship} {} {}: {e}", case.label, case.size));
        }
    }
    let (base, truth) = case_ships(&find_case(OTELLO, "thesis", "-").unwrap()).unwrap_or_else(|e| panic!("{e}"));
    assert!(truth.derivatives.y_vvv.signum() == -base.derivatives.y_vvv.signum(), "the truth flips Y'_vvv");
}

/// The runs as a trial without a rate gyro records them: the yaw-rate column dropped, so the
/// state estimator differentiates the heading (how every run was read before the sixteenth
/// session, and how a trial whose log has no rate of turn still is).
fn without_rate_gyro(mut r: helmsman::discover::protocol::CaseRuns) -> helmsman::discover::protocol::CaseRuns {
    for m in r.fit.iter_mut().chain(r.hold.iter_mut()) {
        m.yaw_rate_measured = false;
    }
    r
}

/// The protocol's small rudder offset on the KVLCC2 model (0.5°, seed 1). With the recorded yaw
/// rate the selection names it itself (ΔBIC about 110) and the look is not needed. From the
/// heading alone it is below the selection's ΔBIC threshold through its smoother, found by the
/// steady-bias look through the wider one and fitted within 25 % (the small-size rule); without
/// the look, nothing is named.
#[test]
fn small_rudder_offset_is_found_by_the_steady_bias_look() {
    let with_gyro = protocol_runs(KVLCC2, "rudder_offset", "small", 1);
    let heading_only = without_rate_gyro(protocol_runs(KVLCC2, "rudder_offset", "small", 1));
    let run = |r: &helmsman::discover::protocol::CaseRuns, look: bool| {
        let opt = Options { seed: 1, resimulate: false, steady_bias_look: look, ..Options::default() };
        discover(&r.base, &r.fit, &r.hold, &opt).unwrap_or_else(|e| panic!("{e}"))
    };
    let names = |d: &Discovery| d.named.iter().map(|n| n.effect.clone()).collect::<Vec<_>>();

    let g = run(&with_gyro, true);
    assert_eq!(names(&g), ["rudder_offset"]);
    assert!(g.report["steady_bias_look"].is_null(), "the look ran: {}", g.report["steady_bias_look"]);
    assert!(g.named[0].delta_bic > 50.0, "ΔBIC {}", g.named[0].delta_bic);

    let d = run(&heading_only, true);
    assert_eq!(names(&d), ["rudder_offset"]);
    let deg = d.named[0].params["deg"].as_f64().expect("a value");
    assert!((deg - 0.5).abs() <= 0.25 * 0.5, "offset {deg}°");
    assert!(d.report["steady_bias_look"]["named"] == "rudder_offset", "{}", d.report["steady_bias_look"]);
    honest_sets(&d);
    let without = run(&heading_only, false);
    assert!(without.named.is_empty(), "named without the look: {:?}", names(&without));
}

/// The interval rule. In the protocol's KVLCC2 N'_v × 1.3 case, seed 3, the selection keeps
/// N'_v, N'_r and N'_rrr. Bias-corrected, N'_r comes out at 1.015 (interval 0.986 … 1.042) and
/// N'_rrr at 0.98 (0.80 … 1.16): each interval holds its baseline value, and neither may be
/// named. (The rule has dropped other effects in other cases since it was written: an
/// N'_rrr of 0.90 in the large case before the sixteenth session's yaw-rate estimator, N'_r and
/// a roll coupling after it, before the seventeenth session's smoother offset.)
#[test]
fn an_effect_whose_interval_holds_no_change_is_not_named() {
    let d = discover_protocol_case(KVLCC2, "hull.corrections.n_v", "large", 3);
    let dropped = d.report["rejected_by_interval"].as_array().expect("the rule's list");
    for effect in ["hull.corrections.n_r", "hull.corrections.n_rrr"] {
        assert!(dropped.iter().any(|x| x["effect"] == effect), "{effect} not dropped: {dropped:?}");
    }
    for x in dropped {
        let holds = x["baseline"].as_object().unwrap().iter().all(|(k, b)| {
            let ci = &x["ci95"][k];
            ci[0].as_f64().unwrap() <= b.as_f64().unwrap() && b.as_f64().unwrap() <= ci[1].as_f64().unwrap()
        });
        assert!(holds, "dropped although an interval excludes its baseline: {x}");
    }
    let text = helmsman::discover::report::to_text(&d);
    assert!(
        text.contains("not named: hull.corrections.n_r — stable in the selection, but its 95 % interval holds the baseline value (factor "),
        "{text}"
    );
    let names: Vec<&str> = d.named.iter().map(|n| n.effect.as_str()).collect();
    assert_eq!(names, ["hull.corrections.n_v"]);
    let ci = &d.named[0].ci95["factor"];
    assert!(!(ci[0].as_f64().unwrap() <= 1.0 && 1.0 <= ci[1].as_f64().unwrap()), "N'_v named with {ci}");
    honest_sets(&d);
}

/// The estimator's bias includes what the sensor noise does to it. In the protocol's KVLCC2
/// N'_v × 1.3 case, seed 3, the selection adds N'_r to N'_v, and the pair, fitted through states
/// estimated from noisy measurements (errors in the variables), tilts along the direction the
/// two barely tell apart: N'_v 1.243 and N'_r 0.934 uncorrected, 1.236 and 0.926 with the bias
/// measured on noise-free replays (the smoother's alone). Measured on the replays with fresh
/// noise of the runs' own noise models, the correction takes the pair back to about (1.3, 1.0);
/// N'_r's interval then holds its baseline, the interval rule drops it, and N'_v is named alone,
/// within a tenth of the change (stricter than the protocol's 10 % of the value, which the
/// baseline itself nearly passes at × 1.1) and inside its interval. (Seed 1 showed this until
/// the sixteenth session's yaw-rate estimator, which no longer selects N'_r there.)
#[test]
fn the_noise_part_of_the_estimator_bias_is_taken_off() {
    let d = discover_protocol_case(KVLCC2, "hull.corrections.n_v", "large", 3);
    n_v_is_named_alone(&d, 1.3, "hull.corrections.n_r");

    let r = protocol_runs(KVLCC2, "hull.corrections.n_v", "large", 3);
    let opt = Options { seed: 3, resimulate: false, bias_replicates: 0, ..Options::default() };
    let smoother_only = discover(&r.base, &r.fit, &r.hold, &opt).unwrap_or_else(|e| panic!("{e}"));
    let value = |effect: &str| {
        smoother_only.named.iter().find(|n| n.effect == effect).map(|n| n.params["factor"].as_f64().unwrap())
    };
    let (n_v, n_r) = (value("hull.corrections.n_v"), value("hull.corrections.n_r"));
    assert!(
        n_v.is_some_and(|f| f < 1.27) && n_r.is_some_and(|f| f < 0.96),
        "smoother bias only: N'_v {n_v:?}, N'_r {n_r:?}"
    );
}

/// The interval rule judges the bias-corrected values. In the protocol's KVLCC2 N'_v × 1.1
/// case, seed 3, the selection keeps N'_r beside N'_v. Uncorrected, the pair comes out at N'_v
/// 1.06 and N'_r 0.95 (interval 0.93 … 0.98), the noise's tilt along the direction the two
/// barely tell apart, and judged so both would be named; corrected, N'_r is 1.02 (0.99 … 1.04)
/// and is dropped, and N'_v is named alone at 1.10. (Before the seventeenth session's smoother
/// offset this test watched the smoother's own steering delay on the Otello's wind case, which
/// the selection no longer takes.)
#[test]
fn the_interval_rule_judges_the_corrected_values() {
    let d = discover_protocol_case(KVLCC2, "hull.corrections.n_v", "small", 3);
    n_v_is_named_alone(&d, 1.1, "hull.corrections.n_r");

    let r = protocol_runs(KVLCC2, "hull.corrections.n_v", "small", 3);
    let opt = Options { seed: 3, resimulate: false, bias_correction: false, ..Options::default() };
    let raw = discover(&r.base, &r.fit, &r.hold, &opt).unwrap_or_else(|e| panic!("{e}"));
    let n_r = raw.named.iter().find(|n| n.effect == "hull.corrections.n_r").expect("uncorrected, N'_r is named");
    let ci = &n_r.ci95["factor"];
    assert!(ci[1].as_f64().unwrap() < 1.0, "uncorrected N'_r interval {ci}");
}

fn n_v_is_named_alone(d: &Discovery, truth: f64, dropped_effect: &str) {
    let names: Vec<&str> = d.named.iter().map(|n| n.effect.as_str()).collect();
    assert_eq!(names, ["hull.corrections.n_v"]);
    let f = d.named[0].params["factor"].as_f64().unwrap();
    assert!((f - truth).abs() <= 0.1 * (truth - 1.0), "N'_v factor {f}");
    let ci = &d.named[0].ci95["factor"];
    assert!(ci[0].as_f64().unwrap() <= truth && truth <= ci[1].as_f64().unwrap(), "interval {ci}");
    let dropped = d.report["rejected_by_interval"].as_array().expect("the rule's list");
    assert!(dropped.iter().any(|x| x["effect"] == dropped_effect), "{dropped:?}");
    honest_sets(d);
}

/// The look does not hand another effect's residual to a steady bias. In the protocol's
/// Otello N'_v × 1.1 case, seed 2, from the heading alone (without the yaw rate, the selection
/// names N'_v there), the selection finds N'_v but its set's inclusion stays under 0.8, so it is
/// not kept. Through the wider smoother a rudder offset then has ΔBIC 35. When the look's
/// resamples could choose only among the steady biases, it was named (0.49°, inclusion 1.0).
/// With the whole library in them, N'_v takes them.
#[test]
fn the_steady_bias_look_does_not_stand_in_for_another_effect() {
    let r = without_rate_gyro(protocol_runs(OTELLO, "hull.corrections.n_v", "small", 2));
    let d = discover(&r.base, &r.fit, &r.hold, &Options { seed: 2, resimulate: false, ..Options::default() })
        .unwrap_or_else(|e| panic!("{e}"));
    let look = &d.report["steady_bias_look"];
    assert!(look["delta_bic"][0]["delta_bic"].as_f64().expect("the look ran") > 10.0, "{look}");
    assert!(look["inclusion"].as_f64().expect("resampled") < 0.8, "{look}");
    assert!(!d.named.iter().any(|n| n.effect == "rudder_offset" || n.effect == "yaw_moment"), "{look}");
}

#[test]
fn confusable_pair_is_reported_as_a_set() {
    // N'_r is confusable with N'_v (|cos| > 0.9 along these runs): the named set must say so.
    let d = run_case(&[("hull.corrections.n_r", "1.2")], &[], true);
    let first = d.named.first().expect("something named");
    assert!(first.confusion_set.iter().any(|e| e == "hull.corrections.n_r"), "set {:?}", first.confusion_set);
    assert!(first.confusion_set.len() >= 2, "a confusable truth named alone: {:?}", first.confusion_set);
    assert!(first.separating_manoeuvre.is_some());
    honest_sets(&d);
}

#[test]
fn outside_the_library() {
    let d = run_case(&[("effects.test_roll_rate_yaw.n_p", "0.1")], &[], true);
    assert!(
        d.named.iter().all(|n| n.inclusion < 0.8),
        "named {:?}",
        d.named.iter().map(|n| &n.effect).collect::<Vec<_>>()
    );
    // The yaw equation alone wanted a smaller rudder lift; the sway and heel equations refused it.
    let rejected = d.report["rejected_by_consistency"].as_array().unwrap();
    assert!(rejected.iter().any(|r| r["effect"] == "rudder_lift"), "rejected by consistency: {rejected:?}");
    let un = d.report["unexplained"].as_array().unwrap();
    assert!(un.iter().any(|u| u["channel"] == "N"), "no unexplained N residual: {un:?}");
}

#[test]
fn outside_the_library_leaves_an_unexplained_residual() {
    let truth = ship(&[("effects.test_roll_rate_yaw.n_p", "0.1")]);
    let base = ship(&[]);
    let (fit, hold) = standard_set(&truth, &base, 1, true);
    // With the re-simulations, which the steering screen is part of.
    let d = discover(&base, &fit, &hold, &Options::default()).unwrap_or_else(|e| panic!("{e}"));
    let un = d.report["unexplained"].as_array().unwrap();
    let n = un.iter().find(|u| u["channel"] == "N").expect("an unexplained N residual");
    assert!(n["whitened_rms"].as_f64().unwrap() > 1.2);
    assert!(!d.named.iter().any(|n| n.effect == "test_roll_rate_yaw"));
    // The steering screen runs for what is left, refits every steering effect of the library on
    // the replays and names none of them. (The replays take a rudder lift × 0.95 at ΔBIC 10.3:
    // what makes up for the missing yaw moment, not what is missing.)
    let sc = &d.report["steering_screen"];
    assert!(["Y", "N"].contains(&sc["for_unexplained"].as_str().expect("the screen ran")), "{sc}");
    let screened: Vec<&str> = sc["effects"].as_array().unwrap().iter().filter_map(|e| e["effect"].as_str()).collect();
    for k in ["rudder_offset", "yaw_moment", "rudder_lift", "hull.corrections.n_r"] {
        assert!(screened.contains(&k), "{k} not screened: {screened:?}");
    }
    assert!(!screened.iter().any(|k| ["roll_damping", "roll_lever"].contains(k)), "{screened:?}");
    assert!(d.named.iter().all(|n| !screened.contains(&n.effect.as_str()) || n.inclusion < 0.8));
}

/// On the KVLCC2 model, whose heel in a 20° turn is a quarter of a degree, the out-of-library
/// yaw moment lives in the manoeuvres' transients: the yaw equation's whitened RMS stays below
/// the 1.2 of a gap (0.85 at seed 1), and before the eighteenth session nothing was reported
/// unexplained in any seed. Fitted as a term of the yaw equation alone, a simple signature (the
/// yaw acceleration) takes ten times the share of the residual it takes on the fitted ship's
/// own noisy replays. The heel equation's residual follows the estimated roll acceleration
/// nearly as much there as in the data (the noise of a second derivative of the heel), and is
/// not reported.
#[test]
fn outside_the_library_on_the_kvlcc2_model_is_reported_unexplained() {
    let d = discover_protocol_case(KVLCC2, "outside_library", "-", 1);
    assert!(
        d.named.iter().all(|n| n.inclusion < 0.8),
        "named {:?}",
        d.named.iter().map(|n| &n.effect).collect::<Vec<_>>()
    );
    let un = d.report["unexplained"].as_array().unwrap();
    let n = un.iter().find(|u| u["channel"] == "N").unwrap_or_else(|| panic!("no unexplained N residual: {un:?}"));
    let t = &n["term"];
    let (share, share_own) = (t["share"].as_f64().unwrap(), t["share_on_own_replays"].as_f64().unwrap());
    assert!(t["delta_bic"].as_f64().unwrap() > 10.0 && share > 5.0 * share_own, "{n}");
    assert!(!un.iter().any(|u| u["channel"] == "K"), "the heel equation's own signature reported: {un:?}");
    let text = helmsman::discover::report::to_text(&d);
    assert!(text.contains("unexplained: N") && text.contains("on the fitted ship's own noisy replays"), "{text}");
}

/// The heel screen is not run when the yaw equation is left unexplained. In the protocol's
/// out-of-library case on the Otello, seed 2, the replays of the baseline miss the turns the
/// roll-rate yaw moment makes, and so the heel they drive; screened on those replays, roll
/// damping × 2.66 was named. The case where roll damping is the truth still names it (test
/// `large_roll_damping`).
#[test]
fn the_heel_screen_does_not_fit_a_heel_effect_to_a_missed_turn() {
    let d = discover_protocol_case(OTELLO, "outside_library", "-", 2);
    let screen = &d.report["output_error_screen"];
    assert_eq!(screen["skipped_for_unexplained"], "N", "{screen}");
    assert!(d.named.is_empty(), "named {:?}", d.named.iter().map(|n| &n.effect).collect::<Vec<_>>());
    let text = helmsman::discover::report::to_text(&d);
    assert!(text.contains("heel effects not screened on the replays: the N equation"), "{text}");
}

#[test]
fn thesis_as_truth() {
    // Data from otello_ballast with Y'_vvv × −1 and rudder lift 1.3; the loop starts from the raw
    // Lee estimate (no flip, no lift scale). Zig-zags only: the raw ship's turns run away.
    let d = run_case(
        &[("hull.corrections.y_vvv", "-1"), ("effects.rudder_lift.scale", "1.3")],
        &[("hull.corrections.y_vvv", "1")],
        false,
    );
    let get = |e: &str, p: &str| d.named.iter().find(|n| n.effect == e).and_then(|n| n.params[p].as_f64());
    let y = get("hull.corrections.y_vvv", "factor").expect("y_vvv named");
    let l = get("rudder_lift", "scale").expect("rudder_lift named");
    assert!((y + 1.0).abs() <= 0.1, "y_vvv factor {y}");
    assert!((l - 1.3).abs() <= 0.13, "rudder lift {l}");
}

// ---------------------------------------------------------------------------------------------
// Real data (DISCOVERY.md): the MARIN KVLCC2 runs, zz_10 and zz_20 fitted, tc_35 held out.

/// `discover --json` on the MARIN runs: the report.
/// The MARIN discovery's report, run once for the tests that read it.
fn marin_discovery() -> &'static serde_json::Value {
    static REPORT: std::sync::OnceLock<serde_json::Value> = std::sync::OnceLock::new();
    REPORT.get_or_init(run_marin_discovery)
}

fn run_marin_discovery() -> serde_json::Value {
    let data = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data/kvlcc2-marin");
    let run = |n: &str| data.join(format!("MARIN_FREE_KVLCC2_{n}_m.dat")).to_string_lossy().into_owned();
    let ship = concat!(env!("CARGO_MANIFEST_DIR"), "/ships/kvlcc2_marin.toml");
    let (zz10, zz20, tc35) = (run("zz_10"), run("zz_20"), run("tc_35"));
    let out = Command::new(env!("CARGO_BIN_EXE_helmsman"))
        .args(["discover", "--ship", ship, "--measured", &zz10, "--measured", &zz20, "--holdout", &tc35, "--json"])
        .output()
        .expect("run helmsman");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).expect("one JSON object")
}

/// The report's data column holds the measures the data show, as `helmsman compare` prints them
/// (and DATA.md §3 publishes: steady drift 19.6°, V/V0 0.367). MARIN records their velocities and
/// yaw rate, so these are the measurement, not the smoother's estimate from the positions (which
/// the file prints to 10 m beyond 1000 m): from those the held-out turn's steady drift read 21.6°.
#[test]
fn real_data_measures_are_the_records_own() {
    let d = marin_discovery();
    let tc35 = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data/kvlcc2-marin/MARIN_FREE_KVLCC2_tc_35_m.dat");
    let ship = concat!(env!("CARGO_MANIFEST_DIR"), "/ships/kvlcc2_marin.toml");
    let out = Command::new(env!("CARGO_BIN_EXE_helmsman"))
        .args(["compare", "--ship", ship, "--measured", tc35.to_str().unwrap(), "--json"])
        .output()
        .expect("run helmsman");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let compared: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    let (_, rows) = d["holdout"]["measures"].as_object().and_then(|m| m.iter().next()).expect("the held-out run");
    let data_of =
        |name: &str| rows.as_array().unwrap().iter().find(|r| r["measure"] == name).map(|r| r["data"].clone());
    let mut checked = 0;
    for p in compared["measures"].as_array().expect("compare's measures") {
        let name = p["measure"].as_str().unwrap();
        assert_eq!(data_of(name), Some(p["measured"].clone()), "{name}");
        checked += 1;
    }
    assert!(checked >= 8, "{checked} measures");
    let drift = data_of("steady drift").and_then(|v| v.as_f64()).expect("steady drift");
    assert!((drift - 19.6).abs() < 0.5, "steady drift {drift}° against DATA.md's 19.6°");
}

/// Whatever is named must not make the ship steer worse: on the held-out turn the heading and
/// yaw-rate RMS do not grow, and on the fit runs the named set's replays steer no worse than the
/// replay guard allows. (Before the guard, Y'_r × 0.36 was named from the inverse dynamics and
/// the held-out heading RMS grew from 7.1° to 16°.)
#[test]
fn real_data_names_nothing_that_steers_worse() {
    let d = marin_discovery();
    // MARIN's sample times are not the replays' output step: the smoother offset is interpolated.
    assert_eq!(d["smoother_offset"], true, "no smoother offset on the MARIN runs");
    let ratios = |part: &serde_json::Value| -> Vec<f64> {
        let mut out = Vec::new();
        for (run, before) in part["rms_before"].as_object().expect("rms_before per run") {
            for k in ["heading_deg", "yaw_rate_degps"] {
                let (b, a) = (before[k].as_f64().unwrap(), part["rms_after"][run][k].as_f64().unwrap());
                eprintln!("{run} {k}: RMS {b} before, {a} after");
                out.push(a / b);
            }
        }
        out
    };
    let held_out = ratios(&d["holdout"]);
    assert!(!held_out.is_empty() && held_out.iter().all(|r| *r <= 1.0 + 1e-9), "held-out RMS grew: {held_out:?}");
    let fit = ratios(d);
    let cost = fit.iter().map(|r| r * r).sum::<f64>() / fit.len() as f64;
    assert!(cost <= 2.0, "the named set steers worse in the fit runs' replays: cost {cost}");
    for r in d["rejected_by_replay"].as_array().unwrap() {
        assert!(r["replay_steering_cost"].as_f64().unwrap() > 2.0, "{r}");
    }
    // A selection every resample repeats is not "unstable" (the roll coupling here was reported
    // so, at inclusion 1.00): a fit that ends on a bound is reported as that, with its values.
    for r in d["rejected_by_stability"].as_array().unwrap() {
        assert!(r["inclusion"].as_f64().unwrap() < 0.8, "{r}");
    }
    let at_bound = d["rejected_at_bound"].as_array().unwrap();
    let fits = d["at_bound_fits"].as_array().unwrap();
    assert_eq!(fits.len(), at_bound.len());
    for f in fits {
        assert!(at_bound.contains(&f["effect"]) && !f["params"].as_object().unwrap().is_empty(), "{f}");
    }
    // Why the inverse dynamics' best steers worse: Y'_r wins its selection step on the heel
    // equation, where the ship file's assumed roll data miss MARIN's heel, through the heel
    // lever z_H Y_H, while it makes the sway equation, its own, much worse.
    let selected = d["selected"].as_array().unwrap();
    let y_r = selected.iter().find(|s| s["effect"] == "hull.corrections.y_r").expect("Y'_r selected");
    let change = |c: &str| y_r["channel_rss_change"][c].as_f64().unwrap();
    assert!(change("K") < -0.5 && change("Y") > 0.5, "{}", y_r["channel_rss_change"]);
    // What it stands in for is reported as left: a heel moment proportional to the yaw rate, as
    // a term of the heel equation alone, takes most of the residual (0.70), where on the
    // baseline's own noisy replays it takes next to nothing.
    let heel =
        d["unexplained"].as_array().unwrap().iter().find(|u| u["channel"] == "K").expect("the heel equation left");
    let t = &heel["term"];
    assert_eq!(t["signature"], "yaw rate r", "{heel}");
    assert!(t["reading"].as_str().is_some_and(|r| r.contains("heel moment of the yaw rate")), "{heel}");
    assert!(t["share"].as_f64().unwrap() > 0.5 && t["share_on_own_replays"].as_f64().unwrap() < 0.05, "{heel}");
}

/// Where the inverse dynamics leave the sway or yaw equation unexplained, the steering screen
/// says which steering effect the replays favour and how much evidence the runs hold for it, and
/// names nothing. On the MARIN zig-zags it favours a rudder bias (or its confusable twin, a
/// constant yaw moment), which cuts the fit runs' replay cost, on too few effective samples of
/// one slow wander for ΔBIC 10.
#[test]
fn real_data_steering_screen_reports_what_the_replays_favour_without_naming() {
    let d = marin_discovery();
    let sc = &d["steering_screen"];
    let unexplained: Vec<&str> =
        d["unexplained"].as_array().unwrap().iter().filter_map(|u| u["channel"].as_str()).collect();
    let eq = sc["for_unexplained"].as_str().expect("the screen ran");
    assert!(["Y", "N"].contains(&eq) && unexplained.contains(&eq), "{eq} not among {unexplained:?}");
    assert_eq!(sc["names"], false);
    assert!(d["named"].as_array().unwrap().is_empty(), "the screen named: {}", d["named"]);
    let effects = sc["effects"].as_array().unwrap();
    assert!(effects.len() >= 5, "{effects:?}");
    let dbic: Vec<f64> = effects.iter().map(|e| e["delta_bic"].as_f64().unwrap()).collect();
    assert!(dbic.windows(2).all(|w| w[0] >= w[1]), "not ranked: {dbic:?}");
    let best = &sc["best"];
    assert!(["rudder_offset", "yaw_moment"].contains(&best["effect"].as_str().unwrap()), "{best}");
    let (ratio, db, n_eff) =
        (best["cost_ratio"].as_f64().unwrap(), best["delta_bic"].as_f64().unwrap(), best["n_eff"].as_f64().unwrap());
    assert!(ratio < 0.6 && db < 10.0 && n_eff > 1.0 && n_eff < 30.0, "{best}");
    // BIC on the effective sample count: n ln(before/after) − p ln n.
    assert!((db - (n_eff * (1.0 / ratio).ln() - n_eff.ln())).abs() < 1e-6, "{best}");
    let held = best["holdout"].as_array().unwrap();
    assert_eq!(held.len(), 1, "{best}");
    for k in ["heading_deg", "yaw_rate_degps"] {
        let pair = held[0][k].as_array().unwrap();
        assert!(pair.iter().all(|v| v.as_f64().is_some_and(|x| x > 0.0)), "{k}: {pair:?}");
    }
    // The two are the audit's confusion pair, barely told apart here: the manoeuvre is given.
    assert!(sc["close_rival"]["separating_manoeuvre"].as_str().is_some_and(|m| m.contains("both sides")), "{sc}");
}

#[test]
#[ignore = "known miss of the real-data rule: no library effect is named with ΔBIC > 10 that also steers better (the inverse dynamics' best, Y'_r, at ΔBIC 137 (103 from the heading alone, 15.9 before the thirteenth session's noise model), is rejected by the replay guard: replay steering cost 21.4 (20.5, 4.3); the inverse dynamics do not select a rudder offset; the steering screen's best, a rudder offset of 0.72° refitted on the replays' heading and yaw rate, cuts their cost to 0.39 but on 7.2 effective samples that is ΔBIC 4.9, and the held-out turn's heading RMS grows with it, 7.15° → 7.48°, while its yaw rate's falls, 0.031 → 0.022 °/s)"]
fn real_data_names_an_effect_that_shrinks_the_held_out_gap() {
    let d = marin_discovery();
    let named = d["named"].as_array().unwrap();
    assert!(named.iter().any(|n| n["delta_bic"].as_f64().unwrap() > 10.0), "nothing named with ΔBIC > 10");
    let h = &d["holdout"];
    for (run, before) in h["rms_before"].as_object().unwrap() {
        let (b, a) = (before["heading_deg"].as_f64().unwrap(), h["rms_after"][run]["heading_deg"].as_f64().unwrap());
        assert!(a <= 0.8 * b, "{run}: held-out heading RMS {b} → {a}, the goal is a 20 % drop");
    }
}

// ---------------------------------------------------------------------------------------------
// Bad input, through the command line.

fn helmsman(args: &[&str]) -> (bool, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_helmsman")).args(args).output().expect("run helmsman");
    (out.status.success(), String::from_utf8_lossy(&out.stderr).into_owned())
}

/// A directory of the test's own, removed when the test ends, however it ends.
fn scratch() -> tempfile::TempDir {
    tempfile::Builder::new().prefix("helmsman-discover-").tempdir().expect("temp dir")
}

#[test]
fn synth_writes_what_import_reads_and_refuses_to_overwrite() {
    let scratch = scratch();
    let out = scratch.path().join("zz.csv");
    let o = out.to_str().unwrap();
    let (ok, err) =
        helmsman(&["synth", "--ship", OTELLO, "--script", "zigzag.rhai", "--seed", "3", "--out", o, "--force"]);
    assert!(ok, "{err}");
    let text = std::fs::read_to_string(&out).unwrap();
    assert!(text.contains("t_s,x_m,y_m,heading_deg,roll_deg,rudder_deg,rpm,yaw_rate_degps,roll_rate_degps"));
    let (ok, err) = helmsman(&["synth", "--ship", OTELLO, "--script", "zigzag.rhai", "--out", o]);
    assert!(!ok && err.contains("exists"), "{err}");
    let (ok, err) = helmsman(&["import", "--format", "csv", o]);
    assert!(ok, "{err}");
    // Deterministic: the same seed gives the same file.
    let again = scratch.path().join("zz2.csv");
    helmsman(&[
        "synth",
        "--ship",
        OTELLO,
        "--script",
        "zigzag.rhai",
        "--seed",
        "3",
        "--out",
        again.to_str().unwrap(),
        "--force",
    ]);
    assert_eq!(std::fs::read_to_string(&again).unwrap(), text);
}

#[test]
fn bad_input_run_too_short() {
    let f = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/fixtures/discover/too_short.csv");
    let (ok, err) = helmsman(&["discover", "--ship", OTELLO, "--measured", f]);
    assert!(!ok && err.contains("too short to estimate anything"), "{err}");
}

#[test]
fn bad_input_no_manoeuvre() {
    let f = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/fixtures/discover/straight.csv");
    let (ok, err) = helmsman(&["discover", "--ship", OTELLO, "--measured", f]);
    assert!(!ok && err.contains("does not cover a manoeuvre"), "{err}");
}

#[test]
fn bad_input_different_ships_mixed() {
    let scratch = scratch();
    let a = scratch.path().join("otello.csv");
    let b = scratch.path().join("kvlcc2.csv");
    helmsman(&["synth", "--ship", OTELLO, "--script", "zigzag.rhai", "--out", a.to_str().unwrap(), "--force"]);
    helmsman(&["synth", "--ship", KVLCC2, "--script", "zigzag.rhai", "--out", b.to_str().unwrap(), "--force"]);
    let (ok, err) =
        helmsman(&["discover", "--ship", OTELLO, "--measured", a.to_str().unwrap(), "--measured", b.to_str().unwrap()]);
    assert!(!ok && err.contains("different ships"), "{err}");
}

/// The same record twice, as two fit runs or as a fit and a held-out run (under another name
/// too), is refused: it used to count as independent evidence, and to "validate" on fit data.
#[test]
fn bad_input_the_same_record_twice() {
    let scratch = scratch();
    let a = scratch.path().join("twice.csv");
    let a = a.to_str().unwrap();
    helmsman(&["synth", "--ship", OTELLO, "--script", "zigzag.rhai", "--out", a, "--force"]);
    let copy = scratch.path().join("twice_copy.csv");
    std::fs::copy(a, &copy).unwrap();
    let copy = copy.to_str().unwrap();
    for args in [
        vec!["discover", "--ship", OTELLO, "--measured", a, "--measured", a],
        vec!["discover", "--ship", OTELLO, "--measured", a, "--holdout", copy],
    ] {
        let (ok, err) = helmsman(&args);
        assert!(!ok && err.contains("hold the same record"), "{err}");
    }
}

/// The text report shows each run's IMO measures (measured, baseline, improved; DISCOVERY.md
/// "What the user sees"), and a channel with no gap to close says so instead of a "gap closed"
/// that is the ratio of two noise figures (−3.5 on noise-free data).
#[test]
fn the_text_report_shows_the_measures_and_no_gap_within_the_noise() {
    let scratch = scratch();
    let f = scratch.path().join("text_report.csv");
    let f = f.to_str().unwrap();
    let (ok, err) =
        helmsman(&["synth", "--ship", OTELLO, "--script", "zigzag.rhai", "--noise", "none", "--out", f, "--force"]);
    assert!(ok, "{err}");
    let out = Command::new(env!("CARGO_BIN_EXE_helmsman"))
        .args(["discover", "--ship", OTELLO, "--measured", f])
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let header =
        text.lines().position(|l| l.trim_start().starts_with("measure ") && l.contains("baseline")).expect(&text);
    let overshoot = text.lines().nth(header + 1).unwrap_or_default();
    assert!(
        overshoot.trim_start().starts_with("overshoot 1 [deg]") && overshoot.split_whitespace().count() == 6,
        "{text}"
    );
    assert!(text.contains("heading_deg") && text.contains("— (within noise)"), "{text}");
}

/// A full-scale record with the model-scale ship file: refused before any estimation (it used
/// to be "explained" by hull corrections that were the scale factor).
#[test]
fn bad_input_record_at_another_scale() {
    let zz10 = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/data/kvlcc2-marin/MARIN_FREE_KVLCC2_zz_10_m.dat");
    let (ok, err) = helmsman(&["discover", "--ship", KVLCC2, "--measured", zz10.to_str().unwrap()]);
    assert!(!ok && err.contains("MARIN_FREE_KVLCC2_zz_10_m.dat") && err.contains("full scale"), "{err}");
}

#[test]
fn discover_never_overwrites_the_input_ship() {
    let scratch = scratch();
    let a = scratch.path().join("zz_out.csv");
    helmsman(&["synth", "--ship", OTELLO, "--script", "zigzag.rhai", "--out", a.to_str().unwrap(), "--force"]);
    let (ok, err) =
        helmsman(&["discover", "--ship", OTELLO, "--measured", a.to_str().unwrap(), "--out", OTELLO, "--force"]);
    assert!(!ok && err.contains("never overwrites"), "{err}");
}

#[test]
fn discover_refuses_existing_outputs_before_writing_anything() {
    let scratch = scratch();
    // --out new, --report a directory that already holds a file: nothing may be written (the
    // ship file used to be written before the report failed).
    let a = scratch.path().join("zz_partial.csv");
    helmsman(&["synth", "--ship", OTELLO, "--script", "zigzag.rhai", "--out", a.to_str().unwrap(), "--force"]);
    let dir = scratch.path().join("partial_report");
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("discovery.json"), "{}").unwrap();
    let new_ship = scratch.path().join("partial_new.toml");
    let _ = std::fs::remove_file(&new_ship);
    let args = ["discover", "--ship", OTELLO, "--measured", a.to_str().unwrap(), "--out", new_ship.to_str().unwrap()];
    let (ok, err) = helmsman(&[&args[..], &["--report", dir.to_str().unwrap()]].concat());
    assert!(!ok && err.contains("already holds files") && err.contains("--force"), "{err}");
    assert!(!new_ship.exists(), "the ship file was written although the report was refused");
    assert_eq!(std::fs::read_to_string(dir.join("discovery.json")).unwrap(), "{}");
    // An existing --out is refused the same way, before the work.
    std::fs::write(&new_ship, "# mine").unwrap();
    let (ok, err) = helmsman(&args);
    assert!(!ok && err.contains("already exists"), "{err}");
    assert_eq!(std::fs::read_to_string(&new_ship).unwrap(), "# mine");
}

#[test]
fn written_ship_files_keep_the_sources_and_assumption_comments() {
    let scratch = scratch();
    // The ship files discover and calibrate write are the input's text with the changes set in
    // place: every `# assumption` line of the Otello file survives, and the new file loads with
    // the change.
    let original = std::fs::read_to_string(OTELLO).unwrap();
    let comments: Vec<&str> = original.lines().filter(|l| l.contains("assumption")).collect();
    assert!(comments.len() >= 3, "the Otello file marks its assumptions");
    let data = scratch.path().join("offset_for_out.csv");
    let (ok, err) = helmsman(&[
        "synth",
        "--ship",
        OTELLO,
        "--script",
        "zigzag.rhai",
        "--set",
        "effects.rudder_offset.deg=1.5",
        "--seed",
        "1",
        "--out",
        data.to_str().unwrap(),
        "--force",
    ]);
    assert!(ok, "{err}");
    let discovered = scratch.path().join("discovered.toml");
    let calibrated = scratch.path().join("calibrated.toml");
    let targets = concat!(env!("CARGO_MANIFEST_DIR"), "/ships/trials/otello.toml");
    for (args, out) in [
        (vec!["discover", "--ship", OTELLO, "--measured", data.to_str().unwrap()], &discovered),
        (vec!["calibrate", "--ship", OTELLO, "--targets", targets, "--free", "effects.rudder_lift.scale"], &calibrated),
    ] {
        let mut args = args.clone();
        args.extend(["--out", out.to_str().unwrap(), "--force"]);
        let (ok, err) = helmsman(&args);
        assert!(ok, "{args:?}: {err}");
        let text = std::fs::read_to_string(out).unwrap();
        for c in &comments {
            assert!(text.contains(c.trim()), "{}: lost `{c}`", out.display());
        }
        Ship::load(out, &[]).unwrap_or_else(|e| panic!("{e}"));
    }
    let d = Ship::load(&discovered, &[]).unwrap();
    assert!(d.effects.rudder_offset_rad.abs() > 0.0, "the named offset is in the file");
    let text = std::fs::read_to_string(&calibrated).unwrap();
    assert!(text.contains("[effects.rudder_lift]") || text.contains("rudder_lift"), "{text}");
}

#[test]
fn calibrated_otello_raises_no_plausibility_warning() {
    let s = Ship::load(Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/ships/otello_ballast_calibrated.toml")), &[])
        .unwrap();
    assert!(helmsman::model::plausibility::warnings(&s).is_empty());
}
