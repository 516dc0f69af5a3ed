//! What `discover` shows: the text summary and the `--report DIR` plots (the residual against the
//! fingerprint of each named effect; measured, baseline and improved traces).

use super::Discovery;
use super::library::CHANNELS;
use crate::data::Measured;
use crate::data::compare::compare;
use crate::data::plot::time_series_svg;
use crate::io::atomic::write_atomic;
use crate::model::Ship;
use anyhow::{Context as _, Result, anyhow};
use serde_json::{Value, json};
use std::fmt::Write as _;
use std::path::Path;

fn f(v: &Value) -> String {
    v.as_f64().map_or("—".into(), |x| format!("{x:.3}"))
}

/// A fitted value to four significant digits (a yaw moment n0 of 0.00049 would print as 0.000).
fn sig(v: &Value) -> String {
    match v.as_f64() {
        Some(x) if x != 0.0 && x.abs() < 0.01 => format!("{x:.3e}"),
        Some(x) => format!("{x:.4}"),
        None => "—".into(),
    }
}

/// The human-readable summary, in the order a reader asks: where the gaps are, what the audit
/// says can be told apart, what was set aside and why, what is named, what is left, and the RMS
/// before and after.
pub fn to_text(d: &Discovery) -> String {
    let r = &d.report;
    let mut s = String::new();
    header_and_gaps(&mut s, r);
    audit_lines(&mut s, r);
    selection_notes(&mut s, r);
    named_lines(&mut s, d, r);
    not_named_lines(&mut s, d);
    unexplained_lines(&mut s, r);
    steering_screen_text(&mut s, &r["steering_screen"]);
    rms_tables(&mut s, r);
    s
}

/// The runs, and the gaps of the baseline (whitened residual per run and equation).
fn header_and_gaps(s: &mut String, r: &Value) {
    let _ = writeln!(
        s,
        "discover: {} — {} run(s), {} held out",
        r["ship"].as_str().unwrap_or(""),
        r["runs"].as_array().map_or(0, |a| a.len()),
        r["holdout_runs"].as_array().map_or(0, |a| a.len())
    );
    let _ = writeln!(s, "gaps (whitened residual of the baseline):");
    for g in r["gaps"].as_array().into_iter().flatten() {
        let _ = writeln!(
            s,
            "  {} {}: whitened RMS {}, mean {} (regime: {})",
            g["run"].as_str().unwrap_or(""),
            g["channel"].as_str().unwrap_or(""),
            f(&g["whitened_rms"]),
            f(&g["mean"]),
            g["regime"].as_str().unwrap_or("")
        );
    }
}

/// The identifiability audit: the condition number and the confusion sets.
fn audit_lines(s: &mut String, r: &Value) {
    let sets = r["audit"]["confusion_sets"].as_array().cloned().unwrap_or_default();
    let _ = writeln!(
        s,
        "identifiability audit: condition number {}, {} confusion set(s)",
        f(&r["audit"]["condition_number"]),
        sets.len()
    );
    for c in &sets {
        let _ = writeln!(
            s,
            "  |cos| > 0.9: {}",
            c.as_array().into_iter().flatten().filter_map(|x| x.as_str()).collect::<Vec<_>>().join(", ")
        );
    }
}

/// What the rules set aside before naming (the replay guard, the interval rule), the parameters
/// held at the baseline, and why the selection stopped when an inertia error was the better
/// explanation.
fn selection_notes(s: &mut String, r: &Value) {
    for x in r["rejected_by_replay"].as_array().into_iter().flatten() {
        let _ = writeln!(
            s,
            "not named: {} — selected from the inverse dynamics, but the fit runs' replays then steer worse (heading and yaw-rate cost {} × the baseline's, limit {}){}",
            x["effect"].as_str().unwrap_or(""),
            f(&x["replay_steering_cost"]),
            f(&x["limit"]),
            selection_change(r, &x["effect"])
        );
    }
    for x in r["rejected_by_interval"].as_array().into_iter().flatten() {
        let ci = x["ci95"].as_object().into_iter().flatten();
        let spans: Vec<String> =
            ci.map(|(p, c)| format!("{p} {} … {}, baseline {}", f(&c[0]), f(&c[1]), f(&x["baseline"][p]))).collect();
        let _ = writeln!(
            s,
            "not named: {} — stable in the selection, but its 95 % interval holds the baseline value ({})",
            x["effect"].as_str().unwrap_or(""),
            spans.join("; ")
        );
    }
    for h in r["held_parameters"].as_array().into_iter().flatten() {
        let held: Vec<String> = h["held"]
            .as_array()
            .into_iter()
            .flatten()
            .map(|p| format!("{} = {}", p["param"].as_str().unwrap_or(""), f(&p["value"])))
            .collect();
        let _ = writeln!(
            s,
            "held at the baseline: {} {} — the data do not pay for it (first-step ΔBIC {} with it free, {} without)",
            h["effect"].as_str().unwrap_or(""),
            held.join(", "),
            f(&h["delta_bic_all"]),
            f(&h["delta_bic_kept"])
        );
    }
    let rival = &r["inertia_rival"];
    if !rival.is_null() {
        let _ = writeln!(
            s,
            "selection stopped: the best next effect, {} (ΔBIC {}), explains the {} equation no better than its measured acceleration does (ΔBIC {}) — an error of a mass, added mass or inertia, which the library does not hold",
            rival["best_effect"].as_str().unwrap_or(""),
            f(&rival["best_delta_bic"]),
            rival["channel"].as_str().unwrap_or(""),
            f(&rival["delta_bic"])
        );
    }
}

/// The named effects with their evidence, or that none is named.
fn named_lines(s: &mut String, d: &Discovery, r: &Value) {
    if d.named.is_empty() {
        let _ =
            writeln!(s, "named: none (no effect reaches ΔBIC > 10 and 80 % inclusion, and steers no worse in replays)");
    }
    for n in &d.named {
        let _ = writeln!(s, "named: {}", n.sentence);
        let _ = writeln!(
            s,
            "       ΔBIC {:.1}, inclusion {:.2} (of its confusion set {:.2}), confusion set [{}]",
            n.delta_bic,
            n.inclusion,
            n.set_inclusion,
            n.confusion_set.join(", ")
        );
        if let Some(m) = &n.separating_manoeuvre {
            let _ = writeln!(s, "       separate them with: {m}");
        }
        let screened = r["output_error_screen"]["named"].as_array().is_some_and(|a| a.iter().any(|e| *e == n.effect));
        if screened {
            let _ =
                writeln!(s, "       found by the output-error screen on the replays' heel (ΔBIC and inclusion there)");
            let c = &r["output_error_screen"]["bias_correction"];
            if c["effect"] == n.effect.as_str() {
                let _ = writeln!(
                    s,
                    "       screened at {}, {} on its own noisy replays: corrected for that bias",
                    sig(&c["screened"][0]),
                    sig(&c["refitted_on_own_replays"][0])
                );
            }
        }
        let look = &r["steady_bias_look"];
        if look["named"] == n.effect.as_str() {
            let _ = writeln!(
                s,
                "       found by the steady-bias look through a smoother of half-width {:.2} s (ΔBIC and inclusion there)",
                look["half_width_s"].as_f64().unwrap_or(f64::NAN)
            );
        }
        let list = |v: &Value| v.as_array().into_iter().flatten().map(f).collect::<Vec<_>>().join(", ");
        for b in r["bias_correction"].as_array().into_iter().flatten().filter(|b| b["effect"] == n.effect) {
            let replays = match b["replicates"].as_u64() {
                Some(0) | None => "its own noise-free replays".to_string(),
                Some(k) => format!("its own replays with fresh noise (mean of {k})"),
            };
            let _ = writeln!(
                s,
                "       estimator bias taken off (fit units): inverse dynamics {}, their refit of {replays} {}, corrected {}",
                list(&b["fitted"]),
                list(&b["refitted_on_own_replays"]),
                list(&b["corrected"])
            );
        }
    }
}

/// The effects selected but not named: unstable under resampling, or fitted to a bound.
fn not_named_lines(s: &mut String, d: &Discovery) {
    for (k, p) in &d.rejected {
        let _ = writeln!(s, "not named (unstable): {k}, inclusion {p:.2}");
    }
    for b in &d.at_bound {
        let values = b.params.iter().map(|(n, v)| format!("{n} = {}", f(&json!(v)))).collect::<Vec<_>>().join(", ");
        let _ = writeln!(
            s,
            "not named (its fit ended at a bound of its range, so it is not identified): {}, {values}, inclusion {:.2}",
            b.effect, b.inclusion
        );
    }
}

/// What is left unexplained, and the heel screen's notes.
fn unexplained_lines(s: &mut String, r: &Value) {
    for u in r["unexplained"].as_array().into_iter().flatten() {
        let term = &u["term"];
        let term = if term.is_null() {
            String::new()
        } else {
            let reading = term["reading"].as_str().map(|r| format!(" — {r}")).unwrap_or_default();
            format!(
                "; as a term of this equation alone, {} earns ΔBIC {} and takes {} of the residual ({} on the fitted ship's own noisy replays){reading}",
                term["signature"].as_str().unwrap_or(""),
                f(&term["delta_bic"]),
                f(&term["share"]),
                f(&term["share_on_own_replays"])
            )
        };
        let own = &u["on_own_replays"]["whitened_rms"];
        let own =
            if own.is_null() { String::new() } else { format!(" ({} on the fitted ship's own noisy replays)", f(own)) };
        let _ = writeln!(
            s,
            "unexplained: {} whitened RMS {}{own}, {}{term}",
            u["channel"].as_str().unwrap_or(""),
            f(&u["whitened_rms"]),
            u["signature"].as_str().unwrap_or("")
        );
    }
    let c = &r["output_error_screen"]["bias_correction"];
    if c["clear_of_baseline"] == false {
        let _ = writeln!(
            s,
            "not named (the heel screen's value, corrected for its bias, holds no change within its interval): {} screened at {}, {} on its own noisy replays, corrected {}",
            c["effect"].as_str().unwrap_or(""),
            sig(&c["screened"][0]),
            sig(&c["refitted_on_own_replays"][0]),
            sig(&c["corrected"][0])
        );
    }
    if let Some(ch) = r["output_error_screen"]["skipped_for_unexplained"].as_str() {
        let _ = writeln!(
            s,
            "heel effects not screened on the replays: the {ch} equation is left unexplained, so the replays miss the turn that drives the heel"
        );
    }
}

/// Per run and channel, the RMS before and after, the noise floor and the gap closed, then the
/// measures; the fit runs first, then the held-out ones.
fn rms_tables(s: &mut String, r: &Value) {
    let table = |s: &mut String, part: &Value, label: &str| {
        if let Some(b) = part["rms_before"].as_object() {
            for (run, ch) in b {
                let _ = writeln!(s, "{label} {run}: RMS before → after (noise) gap closed");
                for (k, v) in ch.as_object().into_iter().flatten() {
                    let a = &part["rms_after"][run][k];
                    let n = &part["noise_rms"][run][k];
                    let g = gap_closed_text(v.as_f64(), n.as_f64(), &part["gap_closed"][run][k]);
                    let _ = writeln!(s, "  {k:<18} {} → {} ({}) {g}", f(v), f(a), f(n));
                }
                measures_table(s, &part["measures"][run]);
            }
        }
    };
    table(s, r, "fit");
    table(s, &r["holdout"], "holdout");
}

/// The steering screen's lines: the effect the replays favour, with its evidence and its
/// held-out replays, and the runners-up. Nothing when the screen did not run.
fn steering_screen_text(s: &mut String, sc: &Value) {
    if sc.is_null() {
        return;
    }
    let eq = sc["for_unexplained"].as_str().unwrap_or("");
    let params = |e: &Value| {
        let p: Vec<String> =
            e["params"].as_object().into_iter().flatten().map(|(k, v)| format!("{k} = {}", sig(v))).collect();
        p.join(", ")
    };
    let Some(best) = sc["best"].as_object() else {
        let _ = writeln!(
            s,
            "steering screen (the {eq} equation is left unexplained): no steering effect makes the replays steer closer to the runs"
        );
        return;
    };
    let _ = writeln!(
        s,
        "steering screen (the {eq} equation is left unexplained): refitted alone on the replays' heading and yaw rate, {} {} takes their cost × {}, ΔBIC {} on {} effective samples. Not named: no library effect has the form of what is left, so this is what a replay fit would take to make up for it, not what is missing",
        best["effect"].as_str().unwrap_or(""),
        params(&sc["best"]),
        f(&best["cost_ratio"]),
        f(&best["delta_bic"]),
        f(&best["n_eff"]),
    );
    for h in best["holdout"].as_array().into_iter().flatten() {
        let _ = writeln!(
            s,
            "  held out {}: heading RMS {} → {} deg, yaw rate {} → {} deg/s",
            h["run"].as_str().unwrap_or(""),
            f(&h["heading_deg"][0]),
            f(&h["heading_deg"][1]),
            f(&h["yaw_rate_degps"][0]),
            f(&h["yaw_rate_degps"][1]),
        );
    }
    let next: Vec<String> = sc["effects"]
        .as_array()
        .into_iter()
        .flatten()
        .skip(1)
        .take(3)
        .map(|e| format!("{} {} (ΔBIC {})", e["effect"].as_str().unwrap_or(""), params(e), f(&e["delta_bic"])))
        .collect();
    if !next.is_empty() {
        let _ = writeln!(s, "  next: {}", next.join("; "));
    }
    if let Some(m) = sc["close_rival"]["separating_manoeuvre"].as_str() {
        let pair: Vec<&str> =
            sc["close_rival"]["effects"].as_array().into_iter().flatten().filter_map(|e| e.as_str()).collect();
        let _ = writeln!(
            s,
            "  {} and {} are barely told apart; to separate them: {m}",
            pair.first().unwrap_or(&""),
            pair.get(1).unwrap_or(&"")
        );
    }
}

/// A channel whose RMS before is within this many times its noise had no gap to close: its
/// "gap closed" (1 − after/before of the excess) is the ratio of two noise figures (−3.5 for
/// 0.000 → 0.001 on noise-free data).
const NO_GAP_NOISE_FACTOR: f64 = 2.0;

/// The "gap closed" column: the value, or "within noise" when there was no gap.
fn gap_closed_text(before: Option<f64>, noise: Option<f64>, closed: &Value) -> String {
    match (before, noise) {
        (Some(b), Some(n)) if b <= NO_GAP_NOISE_FACTOR * n => "— (within noise)".into(),
        _ => closed.as_f64().map_or("—".into(), |g| format!("{g:.3}")),
    }
}

/// The run's IMO measures: measured, baseline and improved (DISCOVERY.md, "What the user sees").
///
/// The name column is as wide as its longest name, so that a long one ("pull-out residual rate
/// (port) [deg/s]") does not push its row's numbers out of their columns.
fn measures_table(s: &mut String, measures: &Value) {
    let Some(rows) = measures.as_array().filter(|r| !r.is_empty()) else { return };
    let cell = |v: &Value| v.as_f64().map_or("—".to_string(), |x| format!("{x:.3}"));
    let names: Vec<String> = rows
        .iter()
        .map(|m| format!("{} [{}]", m["measure"].as_str().unwrap_or(""), m["unit"].as_str().unwrap_or("")))
        .collect();
    let w = names.iter().map(|n| n.chars().count()).max().unwrap_or(0).max(24);
    let _ = writeln!(s, "  {:<w$} {:>10} {:>10} {:>10}", "measure", "measured", "baseline", "improved");
    for (m, name) in rows.iter().zip(&names) {
        let _ = writeln!(
            s,
            "  {name:<w$} {:>10} {:>10} {:>10}",
            cell(&m["data"]),
            cell(&m["baseline"]),
            cell(&m["improved"])
        );
    }
}

/// Writes the plots and discovery.json into `dir`.
pub fn write_report(dir: &Path, base: &Ship, d: &Discovery, fit: &[Measured], force: bool) -> Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    let put = |name: &str, text: &str| {
        write_atomic(&dir.join(name), text.as_bytes(), force)
            .with_context(|| format!("writing {}", dir.join(name).display()))
    };
    put("discovery.json", &serde_json::to_string_pretty(&d.report)?)?;
    // Residual against the fingerprint of each named effect, per run and channel.
    let mut s0 = 0;
    for (k, t) in d.grid_t.iter().enumerate() {
        let n = t.len();
        for (effect, ex) in &d.explained {
            for c in 0..4 {
                let res: Vec<f64> = (0..n).map(|i| d.z_base[(s0 + i) * 4 + c]).collect();
                let fp: Vec<f64> = (0..n).map(|i| ex[(s0 + i) * 4 + c]).collect();
                if fp.iter().all(|v| v.abs() < 1e-12) {
                    continue;
                }
                let svg = time_series_svg(
                    &format!(
                        "run {}: {} residual (black) and the {effect} fingerprint × fit (red)",
                        k + 1,
                        CHANNELS[c]
                    ),
                    "whitened residual",
                    t,
                    &res,
                    &fp,
                    &[],
                )
                .map_err(|e| anyhow!(e))?;
                put(&format!("run{}_{}_{}.svg", k + 1, effect.replace('.', "_"), CHANNELS[c]), &svg)?;
            }
        }
        s0 += n;
    }
    // Measured against baseline and improved.
    for (k, m) in fit.iter().enumerate() {
        for (label, ship) in [("baseline", base), ("improved", &d.improved)] {
            let c = compare(ship, m).map_err(|e| anyhow!(e))?;
            for (q, stats) in c.channels.iter().enumerate() {
                let svg = time_series_svg(
                    &format!("run {}: {} measured (black), {label} (red)", k + 1, stats.channel.label()),
                    stats.unit,
                    &c.aligned.t,
                    &c.aligned.measured[q],
                    &c.aligned.simulated[q],
                    &[],
                )
                .map_err(|e| anyhow!(e))?;
                put(&format!("run{}_{}_{}.svg", k + 1, stats.channel.key(), label), &svg)?;
            }
        }
    }
    Ok(())
}

/// "; at its selection step the equations' residual sums of squares changed by X −1 %, …" for
/// a selected effect (empty if the report has no such entry): where an effect wins, and where
/// it makes the fit worse.
fn selection_change(r: &Value, effect: &Value) -> String {
    let Some(change) = r["selected"]
        .as_array()
        .into_iter()
        .flatten()
        .find(|x| x["effect"] == *effect)
        .and_then(|x| x["channel_rss_change"].as_object())
    else {
        return String::new();
    };
    let parts: Vec<String> = crate::discover::library::CHANNELS
        .iter()
        .filter_map(|c| change.get(*c).and_then(Value::as_f64).map(|v| format!("{c} {:+.0} %", 100.0 * v)))
        .collect();
    format!("; at its selection step the equations' residual sums of squares changed by {}", parts.join(", "))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every row's numbers stand in the header's columns, the longest name's too.
    #[test]
    fn measures_table_columns_hold_a_long_name() {
        let rows = json!([
            {"measure": "advance", "unit": "L", "data": 3.122, "baseline": 3.369, "improved": 3.2},
            {"measure": "pull-out residual rate (port)", "unit": "deg/s", "data": -0.035, "baseline": -0.117, "improved": null},
        ]);
        let mut s = String::new();
        measures_table(&mut s, &rows);
        let lines: Vec<&str> = s.lines().collect();
        assert_eq!(lines.len(), 3, "{s}");
        let end_of = |l: &str, word: &str| l.find(word).map(|i| l[..i + word.len()].chars().count());
        let improved_end = end_of(lines[0], "improved").expect("header");
        for l in &lines[1..] {
            assert_eq!(l.chars().count(), improved_end, "{s}");
        }
        assert!(lines[2].ends_with("—") && lines[2].contains("-0.117"), "{s}");
    }
}
