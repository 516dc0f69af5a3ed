//! The full test protocol of DISCOVERY.md: both ships, both sizes, five seeds, null and pair
//! cases, the out-of-library and thesis cases, with the pass rates. Run it with
//! `cargo run --release --example discover_protocol -- --out report.json` (a few minutes on two
//! cores); `tests/discover.rs` runs the fixed smoke subset.

use super::synth::{self, NoiseLevel};
use super::{Discovery, Options, discover};
use crate::cli::run_cmd::{RunSettings, read_script, run_script};
use crate::data::{Format, Measured, ShipLimits, import::import_text};
use crate::model::Ship;
use serde_json::{Value, json};
use std::path::Path;

/// One case: the ship, what the truth adds (`--set` pairs) and what is checked.
#[derive(Debug, Clone)]
pub struct Case {
    pub ship_file: String,
    pub label: String,
    pub truth: Vec<(String, String)>,
    pub base: Vec<(String, String)>,
    /// (effect, parameter, true value) checked by the named/fitted rules; None for null and
    /// out-of-library cases.
    pub expect: Vec<(String, String, f64)>,
    pub size: &'static str,
    pub kind: &'static str,
    /// Use the turning circles (false where the truth's turns run away).
    pub turns: bool,
}

/// The protocol's noise (DISCOVERY.md: "nominal").
const NOMINAL: NoiseLevel = NoiseLevel::Nominal;

/// One synthetic trial as measured data: `script` with `params` run by `truth`, written with
/// the sensor noise of `noise` (seeded) as `synth` writes it, and imported for `base` under the
/// run name `name`.
pub fn synthetic_trial(
    noise: NoiseLevel,
    truth: &Ship,
    base: &Ship,
    script: &str,
    params: &[(&str, &str)],
    seed: u64,
    name: &str,
) -> Result<Measured, String> {
    let (n, src) = read_script(Path::new(script)).map_err(|e| e.to_string())?;
    let p: Vec<(String, String)> = params.iter().map(|(k, v)| (k.to_string(), v.to_string())).collect();
    let rec = run_script(truth, &n, &src, &RunSettings::default(), &p).map_err(|e| e.to_string())?;
    let data = synth::synthesize(&rec, noise, seed);
    let text = synth::to_csv(&[synth::ship_comment(&truth.name, truth.l)], &data.noisy);
    import_text(name, &text, &Format::builtin("csv").expect("csv"), &ShipLimits::of(base)).map_err(|e| e.to_string())
}

/// The standard manoeuvre set of DISCOVERY.md (the port turn held out).
///
/// Measured in the seventh session and not adopted: the port turn fitted too. `named` fell
/// from 0.81 to 0.78: the Otello's N'_v × 1.1 went from 4 to 0 of 5 seeds, and the
/// out-of-library case went from 4 to 2 of 5 seeds with nothing named. The KVLCC2's rudder
/// offset + yaw moment pair was still named as one set, fitted in 0 of 5 seeds.
pub fn standard_set(
    truth: &Ship,
    base: &Ship,
    seed: u64,
    turns: bool,
) -> Result<(Vec<Measured>, Vec<Measured>), String> {
    let run = |script: &str, params: &[(&str, &str)], seed: u64, name: &str| {
        synthetic_trial(NOMINAL, truth, base, script, params, seed, name)
    };
    let mut fit = vec![
        run("zigzag.rhai", &[("rudder", "10")], seed, "zz10s")?,
        run("zigzag.rhai", &[("rudder", "10"), ("first", "port")], seed + 100, "zz10p")?,
        run("zigzag.rhai", &[("rudder", "20")], seed + 200, "zz20s")?,
    ];
    let mut hold = Vec::new();
    if turns {
        let tc = |side: &str, s: u64, n: &str| {
            run(
                "turning.rhai",
                &[("rudder", "20"), ("side", side), ("until_heading", "360"), ("pullout", "true")],
                s,
                n,
            )
        };
        fit.push(tc("starboard", seed + 300, "tc20s")?);
        hold.push(tc("port", seed + 400, "tc20p")?);
    }
    Ok((fit, hold))
}

fn load(file: &str, ov: &[(String, String)]) -> Result<Ship, String> {
    crate::cli::load_ship(
        Path::new(file),
        &crate::cli::ShipArgs { set: ov.iter().map(|(k, v)| format!("{k}={v}")).collect() },
    )
    .map_err(|e| e.to_string())
}

/// The ships of a case: the baseline (its `base` settings) and the truth (the baseline with the
/// `truth` settings on top).
pub fn case_ships(case: &Case) -> Result<(Ship, Ship), String> {
    let base = load(&case.ship_file, &case.base)?;
    // A truth setting replaces the baseline's of the same key (the thesis case undoes the file's
    // Y'_vvv flip in its baseline and puts it back in its truth); a key is set once.
    let mut layered: Vec<(String, String)> =
        case.base.iter().filter(|(k, _)| !case.truth.iter().any(|(t, _)| t == k)).cloned().collect();
    layered.extend(case.truth.iter().cloned());
    let truth = load(&case.ship_file, &layered)?;
    Ok((base, truth))
}

/// A case's ships and its standard manoeuvre set at one seed, as the protocol runs them.
pub struct CaseRuns {
    pub base: Ship,
    pub truth: Ship,
    pub fit: Vec<Measured>,
    pub hold: Vec<Measured>,
}

/// The ships and the runs of `case` at `seed`: the trials are seeded from `seed × 1000`, the
/// discovery's own resamples from `seed` (see [`run_case`]).
pub fn case_runs(case: &Case, seed: u64) -> Result<CaseRuns, String> {
    let (base, truth) = case_ships(case)?;
    let (fit, hold) = standard_set(&truth, &base, seed * 1000, case.turns)?;
    Ok(CaseRuns { base, truth, fit, hold })
}

/// The case `label` of size `size` for `ship_file` (`thesis` for [`thesis_case`]); the error
/// lists the cases there are.
pub fn find_case(ship_file: &str, label: &str, size: &str) -> Result<Case, String> {
    if label == "thesis" {
        return Ok(thesis_case(ship_file));
    }
    let all = cases(ship_file)?;
    let labels: Vec<String> = all.iter().map(|c| format!("{} {}", c.label, c.size)).collect();
    all.into_iter().find(|c| c.label == label && (c.size == size || c.size == "-")).ok_or_else(|| {
        format!("no case `{label} {size}` for {ship_file}; the cases are (LABEL SIZE): {}, thesis -", labels.join(", "))
    })
}

/// The cases of the protocol for `ship_file` (with `windage`: wind cases too).
pub fn cases(ship_file: &str) -> Result<Vec<Case>, String> {
    let ship = load(ship_file, &[])?;
    let ts = ship.scale.max(1.0).sqrt();
    let s = |k: &str, v: f64| (k.to_string(), format!("{v}"));
    let mut out = Vec::new();
    let mut add = |label: &str,
                   truth: Vec<(String, String)>,
                   expect: Vec<(&str, &str, f64)>,
                   size: &'static str,
                   kind: &'static str,
                   turns: bool| {
        out.push(Case {
            ship_file: ship_file.to_string(),
            label: label.to_string(),
            truth,
            base: Vec::new(),
            expect: expect.into_iter().map(|(a, b, c)| (a.to_string(), b.to_string(), c)).collect(),
            size,
            kind,
            turns,
        });
    };
    for (size, w, c, nphi, lift, off, delay, n0, lever, damp, nv) in [
        ("large", 12.0, 0.5, 0.02, 0.7, 1.5, 2.0, 0.002, 1.5, 2.0, 1.3),
        ("small", 5.0, 0.2, 0.007, 0.9, 0.5, 0.7, 0.0007, 1.15, 1.3, 1.1),
    ] {
        if ship.windage.is_some() {
            add(
                "wind",
                vec![s("effects.wind.speed_mps", w), s("effects.wind.from_deg", 45.0)],
                vec![("wind", "speed_mps", w)],
                size,
                "effect",
                true,
            );
        }
        let cur = c / ts;
        add(
            "current",
            vec![s("effects.current.speed_mps", cur), s("effects.current.towards_deg", 90.0)],
            vec![("current", "speed_mps", cur)],
            size,
            "effect",
            true,
        );
        if ship.roll.is_some() {
            add(
                "roll_coupling",
                vec![s("effects.roll_coupling.n_phi", nphi)],
                vec![("roll_coupling", "n_phi", nphi)],
                size,
                "effect",
                true,
            );
            add(
                "roll_lever",
                vec![s("effects.roll_lever.scale", lever)],
                vec![("roll_lever", "scale", lever)],
                size,
                "effect",
                true,
            );
            add(
                "roll_damping",
                vec![s("effects.roll_damping.scale", damp)],
                vec![("roll_damping", "scale", damp)],
                size,
                "effect",
                true,
            );
        }
        add(
            "rudder_lift",
            vec![s("effects.rudder_lift.scale", lift)],
            vec![("rudder_lift", "scale", lift)],
            size,
            "effect",
            true,
        );
        add(
            "rudder_offset",
            vec![s("effects.rudder_offset.deg", off)],
            vec![("rudder_offset", "deg", off)],
            size,
            "effect",
            true,
        );
        add(
            "steering_delay",
            vec![s("effects.steering_delay.s", delay / ts)],
            vec![("steering_delay", "s", delay / ts)],
            size,
            "effect",
            true,
        );
        add("yaw_moment", vec![s("effects.yaw_moment.n0", n0)], vec![("yaw_moment", "n0", n0)], size, "effect", true);
        add(
            "hull.corrections.n_v",
            vec![s("hull.corrections.n_v", nv)],
            vec![("hull.corrections.n_v", "factor", nv)],
            size,
            "effect",
            true,
        );
        if size == "large" {
            let c0 = ship.derivative_info.iter().find(|d| d.name == "y_vvv").map_or(1.0, |d| d.correction);
            add(
                "hull.corrections.y_vvv",
                vec![s("hull.corrections.y_vvv", -c0)],
                vec![("hull.corrections.y_vvv", "factor", -c0)],
                size,
                "effect",
                false,
            );
        }
    }
    add("null", Vec::new(), Vec::new(), "-", "null", true);
    let mx = ship.m_x / (ship.half_rho_l_d() * ship.l);
    let my = ship.m_y / (ship.half_rho_l_d() * ship.l);
    let kzz = ship.file.hull.k_zz;
    add(
        "null_perturbed",
        vec![
            s("hull.added_mass.m_x_prime", mx * 1.05),
            s("hull.added_mass.m_y_prime", my * 0.95),
            s("hull.k_zz", kzz * 1.05),
        ],
        Vec::new(),
        "-",
        "null",
        true,
    );
    add(
        "pair rudder_offset + yaw_moment",
        vec![s("effects.rudder_offset.deg", 1.0), s("effects.yaw_moment.n0", 0.001)],
        vec![("rudder_offset", "deg", 1.0), ("yaw_moment", "n0", 0.001)],
        "-",
        "pair",
        true,
    );
    if ship.roll.is_some() {
        add("outside_library", vec![s("effects.test_roll_rate_yaw.n_p", 0.1)], Vec::new(), "-", "outside", true);
    }
    Ok(out)
}

/// The thesis case: data from the Otello with Y'_vvv × −1 and rudder lift 1.3, the loop started
/// from the raw Lee estimate.
pub fn thesis_case(otello_file: &str) -> Case {
    Case {
        ship_file: otello_file.to_string(),
        label: "thesis".into(),
        truth: vec![("hull.corrections.y_vvv".into(), "-1".into()), ("effects.rudder_lift.scale".into(), "1.3".into())],
        base: vec![("hull.corrections.y_vvv".into(), "1".into())],
        expect: vec![
            ("hull.corrections.y_vvv".into(), "factor".into(), -1.0),
            ("rudder_lift".into(), "scale".into(), 1.3),
        ],
        size: "large",
        kind: "thesis",
        turns: false,
    }
}

/// Runs one case at one seed and judges it by the pass rules.
pub fn run_case(case: &Case, seed: u64, resimulate: bool) -> Value {
    let result = (|| -> Result<(Discovery, Value), String> {
        let CaseRuns { base, truth, fit, hold } = case_runs(case, seed)?;
        let opt = Options { seed, resimulate, ..Options::default() };
        let d = discover(&base, &fit, &hold, &opt)?;
        let tol = if case.size == "small" { 0.25 } else { 0.10 };
        let first = d.named.first();
        let mut checks = serde_json::Map::new();
        match case.kind {
            "effect" | "thesis" | "pair" => {
                let mut named_ok = true;
                let mut fitted_ok = true;
                let mut covered = true;
                let mut truth_valued = true;
                for (e, p, v) in &case.expect {
                    let n = d.named.iter().find(|n| &n.effect == e);
                    let in_set = d.named.iter().any(|n| n.confusion_set.contains(e));
                    if case.kind == "effect" {
                        named_ok &= first.is_some_and(|f| &f.effect == e || f.confusion_set.contains(e));
                    } else {
                        named_ok &= n.is_some() || in_set;
                    }
                    match n.and_then(|n| n.params.get(p).and_then(|x| x.as_f64()).map(|x| (n, x))) {
                        Some((n, x)) => {
                            fitted_ok &= (x - v).abs() <= tol * v.abs();
                            let ci = n
                                .ci95
                                .get(p)
                                .and_then(|c| c.as_array())
                                .map(|a| (a[0].as_f64().unwrap_or(0.0), a[1].as_f64().unwrap_or(0.0)));
                            covered &= ci.is_some_and(|(a, b)| a <= *v && *v <= b);
                        }
                        None => {
                            fitted_ok = false;
                            covered = false;
                            truth_valued = false;
                        }
                    }
                }
                // No effect outside the truth's confusion set named with inclusion ≥ 0.8.
                let truth_keys: Vec<&String> = case.expect.iter().map(|x| &x.0).collect();
                let extra = d.named.iter().any(|n| {
                    n.inclusion >= 0.8
                        && !truth_keys.contains(&&n.effect)
                        && !d
                            .named
                            .iter()
                            .filter(|m| truth_keys.contains(&&m.effect))
                            .any(|m| m.confusion_set.contains(&n.effect))
                        && !n.confusion_set.iter().any(|c| truth_keys.contains(&c))
                });
                checks.insert("named".into(), json!(named_ok && !extra));
                checks.insert("fitted".into(), json!(fitted_ok));
                checks.insert("ci_covers".into(), json!(covered));
                // Not a verdict (see `pooled_coverage`): whether every truth effect has a value.
                checks.insert("coverage_detail".into(), json!({"truth_named": truth_valued}));
            }
            "null" => {
                checks.insert("null".into(), json!(d.named.len() <= 1));
            }
            "outside" => {
                let un = d.report["unexplained"].as_array().cloned().unwrap_or_default();
                checks.insert("nothing_named".into(), json!(d.named.iter().all(|n| n.inclusion < 0.8)));
                checks.insert(
                    "unexplained_reported".into(),
                    json!(un.iter().any(|u| u["channel"] == "N" || u["channel"] == "K")),
                );
            }
            _ => {}
        }
        // Honest confusion sets.
        let a = &d.report["audit"];
        let keys: Vec<String> = a["effects"]
            .as_array()
            .map(|v| v.iter().filter_map(|x| x.as_str().map(str::to_string)).collect())
            .unwrap_or_default();
        let honest = d.named.iter().all(|n| {
            n.confusion_set.len() <= 3
                && keys.iter().position(|k| *k == n.effect).is_some_and(|i| {
                    n.confusion_set[1..].iter().all(|m| {
                        keys.iter().position(|k| k == m).is_some_and(|j| a["cos"][i][j].as_f64().unwrap_or(0.0) > 0.9)
                    })
                })
        });
        checks.insert("honest_sets".into(), json!(honest));
        if resimulate && matches!(case.kind, "effect" | "thesis") {
            let truth_rms = super::replay_rms(&base, &truth, &fit, &opt)?;
            let gap = gap_rule(&d.report, &truth_rms);
            checks.insert("gap".into(), json!(gap.pass));
            checks.insert("visible_in_replay".into(), json!(gap.visible));
            checks.insert("gap_detail".into(), gap.detail);
        }
        Ok((d, Value::Object(checks)))
    })();
    match result {
        Ok((d, checks)) => json!({
            "ship": case.ship_file, "case": case.label, "size": case.size, "kind": case.kind, "seed": seed,
            "named": d.named.iter().map(|n| json!({"effect": n.effect, "params": n.params, "ci95": n.ci95, "inclusion": n.inclusion, "delta_bic": n.delta_bic, "confusion_set": n.confusion_set, "held": n.held})).collect::<Vec<_>>(),
            "checks": checks,
            "rejected_by_replay": d.report["rejected_by_replay"],
            "refitted_by_replay": d.report.get("refitted_by_replay"),
            "replay_guard": d.report["replay_guard"],
            "rejected_by_consistency": d.report["rejected_by_consistency"],
            "rejected_by_interval": d.report["rejected_by_interval"],
            "channel_consistency": d.report["channel_consistency"],
            "unexplained": d.report["unexplained"].as_array().into_iter().flatten().map(|u| json!({"channel": u["channel"], "whitened_rms": u["whitened_rms"], "signature": u["signature"], "term": u["term"]})).collect::<Vec<_>>(),
            "inertia_rival": d.report["inertia_rival"],
            // What the steering screen favoured (it names nothing): the best, without its replays.
            "steering_screen_best": d.report["steering_screen"]["best"].as_object().map(|b| json!({"effect": b["effect"], "params": b["params"], "delta_bic": b["delta_bic"], "n_eff": b["n_eff"]})),
        }),
        Err(e) => {
            json!({"ship": case.ship_file, "case": case.label, "size": case.size, "kind": case.kind, "seed": seed, "error": e})
        }
    }
}

/// A channel is affected by the effect when the baseline's replay error exceeds the floor by
/// this factor; elsewhere the effect does not show and there is no gap to close.
pub const AFFECTED_FACTOR: f64 = 1.25;
/// The compared channels of the gap rule (keys of `rms_before`).
const GAP_CHANNELS: [&str; 6] = ["heading_deg", "yaw_rate_degps", "drift_deg", "roll_deg", "speed_kn", "track_m"];

/// The gap rule: (RMS_after − floor)/(RMS_before − floor) ≤ 0.5 on every affected channel of
/// every run, and at least one affected channel.
///
/// The floor is the larger of DISCOVERY.md's noise-only RMS and the RMS of the truth's own
/// replay of the same runs. The departure is deliberate: an open-loop replay carries the
/// rudder and rpm noise and the initial-state error through the dynamics, so on a zig-zag the
/// truth itself stays ~1° of heading from the data against a 0.23° output noise (Aida, 12 m/s
/// wind, 10°/10° to port: before 2.05°, truth 1.19°) and would fail the rule as written.
pub fn gap_rule(report: &Value, truth_rms: &Value) -> GapRule {
    let mut detail = serde_json::Map::new();
    let (mut affected, mut ok) = (0, 0);
    if let Some(b) = report["rms_before"].as_object() {
        for (run, ch) in b {
            for k in GAP_CHANNELS {
                let get = |v: &Value| v[run.as_str()][k].as_f64();
                let (Some(bf), Some(af), Some(nf)) =
                    (ch[k].as_f64(), get(&report["rms_after"]), get(&report["noise_rms"]))
                else {
                    continue;
                };
                let tf = get(truth_rms).unwrap_or(0.0);
                let floor = nf.max(tf);
                let ratio = (bf > AFFECTED_FACTOR * floor).then(|| (af - floor) / (bf - floor));
                if let Some(r) = ratio {
                    affected += 1;
                    ok += usize::from(r <= 0.5);
                }
                detail.insert(format!("{run} {k}"), json!([bf, af, nf, tf, ratio]));
            }
        }
    }
    GapRule { pass: affected > 0 && ok == affected, visible: affected > 0, detail: Value::Object(detail) }
}

/// The gap rule's verdict on one discovery.
#[derive(Debug, Clone)]
pub struct GapRule {
    pub pass: bool,
    /// Whether the effect shows in the open-loop replay at all: some channel of some run where
    /// the baseline misses the data by more than [`AFFECTED_FACTOR`] × the floor. Not a pass
    /// rule but a diagnosis, reported as a rate beside them: an effect that does not show there
    /// (the KVLCC2 model's roll damping × 2: its baseline replays the roll as well as the truth
    /// does, 0.100° against 0.0995°, over a 0.07° noise floor) is named only if the
    /// inverse-dynamics residuals see it (a steady heel offset does, a change of roll transients
    /// this small does not).
    pub visible: bool,
    /// Per run and channel, [before, after, noise, truth, ratio or null].
    pub detail: Value,
}

/// Pass rates per (ship, kind, size, case) and check.
pub fn rates(results: &[Value]) -> Value {
    let mut groups: std::collections::BTreeMap<String, (usize, std::collections::BTreeMap<String, usize>)> =
        Default::default();
    for r in results {
        let key = format!(
            "{} | {} | {} | {}",
            r["ship"].as_str().unwrap_or(""),
            r["kind"].as_str().unwrap_or(""),
            r["size"].as_str().unwrap_or(""),
            r["case"].as_str().unwrap_or("")
        );
        let g = groups.entry(key).or_default();
        g.0 += 1;
        if let Some(c) = r["checks"].as_object() {
            // Only the verdicts (details such as `gap_detail` are not rates).
            for (k, pass) in c.iter().filter_map(|(k, v)| v.as_bool().map(|b| (k, b))) {
                *g.1.entry(k.clone()).or_default() += usize::from(pass);
            }
        }
    }
    let mut out = serde_json::Map::new();
    for (k, (n, c)) in groups {
        out.insert(k, json!({"seeds": n, "rates": c.iter().map(|(k, v)| (k.clone(), json!(*v as f64 / n as f64))).collect::<serde_json::Map<_, _>>()}));
    }
    Value::Object(out)
}

/// The mean over the cases of each pass rate in `rates` (as [`rates`] returns them): one
/// number per rule, each case weighted alike, whatever its seed count. This is the summary the
/// session notes quote.
pub fn rate_means(rates: &Value) -> Value {
    let mut sums: std::collections::BTreeMap<String, (f64, usize)> = Default::default();
    for case in rates.as_object().into_iter().flatten().map(|(_, c)| c) {
        for (rule, r) in case["rates"].as_object().into_iter().flatten() {
            if let Some(r) = r.as_f64() {
                let e = sums.entry(rule.clone()).or_default();
                *e = (e.0 + r, e.1 + 1);
            }
        }
    }
    sums.into_iter().map(|(k, (sum, n))| (k, json!({"mean": sum / n as f64, "cases": n}))).collect()
}

/// The interval rule pooled over the cases: the share of the runs in which every truth effect is
/// named (with a value) whose 95 % intervals cover the truth. With five seeds a case's own
/// `ci_covers` rate can only be 0.8 or 1, so it cannot show whether the intervals cover in 90–98 %
/// of the runs, as DISCOVERY.md's rule asks; pooled, the runs are enough to tell.
pub fn pooled_coverage(results: &[Value]) -> Value {
    let named: Vec<&Value> =
        results.iter().filter(|r| r["checks"]["coverage_detail"]["truth_named"] == json!(true)).collect();
    let covered = named.iter().filter(|r| r["checks"]["ci_covers"] == json!(true)).count();
    let rate = if named.is_empty() { Value::Null } else { json!(covered as f64 / named.len() as f64) };
    json!({"runs_with_the_truth_named": named.len(), "truth_inside_the_intervals": covered, "rate": rate})
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rate_means_weigh_each_case_alike() {
        let rates = json!({
            "a": {"seeds": 5, "rates": {"named": 1.0, "fitted": 0.4}},
            "b": {"seeds": 10, "rates": {"named": 0.5}},
        });
        let m = rate_means(&rates);
        assert_eq!(m["named"]["mean"], 0.75);
        assert_eq!(m["named"]["cases"], 2);
        assert_eq!(m["fitted"]["mean"], 0.4);
        assert_eq!(m["fitted"]["cases"], 1);
    }

    #[test]
    fn pooled_coverage_counts_only_the_runs_that_name_the_truth() {
        let run = |named: bool, covers: bool| json!({"checks": {"ci_covers": covers, "coverage_detail": {"truth_named": named}}});
        let results = [run(true, true), run(true, false), run(true, true), run(false, false), json!({"checks": {}})];
        let p = pooled_coverage(&results);
        assert_eq!(p["runs_with_the_truth_named"], 3);
        assert_eq!(p["truth_inside_the_intervals"], 2);
        assert!((p["rate"].as_f64().unwrap() - 2.0 / 3.0).abs() < 1e-12);
        assert!(pooled_coverage(&[]).get("rate").is_some_and(Value::is_null));
    }

    #[test]
    fn an_effect_is_visible_in_the_replay_where_the_gap_rule_finds_an_affected_channel() {
        // [before, after, noise, truth, ratio]: the ratio is null where before ≤ 1.25 × floor.
        let report = json!({
            "rms_before": {"zz": {"heading_deg": 0.30, "roll_deg": 0.11}},
            "rms_after": {"zz": {"heading_deg": 0.21, "roll_deg": 0.10}},
            "noise_rms": {"zz": {"heading_deg": 0.20, "roll_deg": 0.07}},
        });
        let truth = json!({"zz": {"heading_deg": 0.21, "roll_deg": 0.10}});
        let gap = gap_rule(&report, &truth);
        assert!(gap.pass && gap.visible, "{}", gap.detail);
        let hidden = json!({
            "rms_before": {"zz": {"heading_deg": 0.24, "roll_deg": 0.11}},
            "rms_after": {"zz": {"heading_deg": 0.24, "roll_deg": 0.11}},
            "noise_rms": {"zz": {"heading_deg": 0.20, "roll_deg": 0.07}},
        });
        let gap = gap_rule(&hidden, &truth);
        assert!(!gap.pass && !gap.visible, "{}", gap.detail);
        assert!(!gap_rule(&json!({}), &truth).visible);
    }
}
