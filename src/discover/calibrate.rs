//! `calibrate`: fit at most three bounded, named corrections (derivative factors, the rudder-lift
//! scale, ...) so that simulated measures match a table of trial results, as the thesis did by
//! hand (DATA.md §1). Nelder–Mead on the tolerance-weighted squared misfit, a fixed number of
//! iterations; the parameters are mapped into their bounds, so every evaluated ship is inside them.

use crate::cli::run_cmd::{RunSettings, read_script, run_script};
use crate::measures::summary::summary;
use crate::model::Ship;
use crate::model::plausibility::warnings;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use serde_json::{Value, json};
use std::path::Path;

/// The targets file (e.g. `ships/trials/otello.toml`).
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Targets {
    /// The file it was read from, for messages (set by [`load_targets`]).
    #[serde(skip)]
    pub file: String,
    /// What the trials are (free text).
    #[serde(default)]
    pub description: Option<String>,
    /// Bounds of the free parameters by name (default: [`default_bounds`]).
    #[serde(default)]
    pub bounds: std::collections::BTreeMap<String, [f64; 2]>,
    pub manoeuvre: Vec<TrialManoeuvre>,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct TrialManoeuvre {
    pub name: String,
    /// Script file or standard script name.
    pub script: String,
    #[serde(default)]
    pub params: std::collections::BTreeMap<String, toml::Value>,
    /// Approach speed \[kn\].
    pub speed_kn: f64,
    /// "fit" or "validate".
    #[serde(rename = "use")]
    pub role: String,
    pub target: Vec<Target>,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Target {
    /// A measure key of `helmsman run --json` (`advance_L`, `overshoots_deg[0]`, ...).
    pub measure: String,
    pub value: f64,
    pub tolerance: f64,
    /// The lines of its fields in the targets file, for messages (set by [`load_targets`]).
    #[serde(skip)]
    pub lines: FieldLines,
}

/// The 1-based lines of a target's fields in its targets file (0: not known).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct FieldLines {
    pub measure: usize,
    pub value: usize,
    pub tolerance: usize,
}

/// The targets file again, read for where each field stands: serde's structs above drop the
/// positions, and a message that says "line 21, field `value`" is one the user can act on.
#[derive(Deserialize)]
struct SpannedTargets {
    #[serde(default)]
    bounds: std::collections::BTreeMap<String, toml::Spanned<toml::Value>>,
    #[serde(default)]
    manoeuvre: Vec<SpannedManoeuvre>,
}

#[derive(Deserialize)]
struct SpannedManoeuvre {
    speed_kn: toml::Spanned<toml::Value>,
    #[serde(default)]
    target: Vec<SpannedTarget>,
}

#[derive(Deserialize)]
struct SpannedTarget {
    measure: toml::Spanned<toml::Value>,
    value: toml::Spanned<toml::Value>,
    tolerance: toml::Spanned<toml::Value>,
}

/// The 1-based line of byte offset `at` in `text`.
fn line_of(text: &str, at: usize) -> usize {
    text.get(..at).map_or(0, |t| t.matches('\n').count() + 1)
}

/// `file:line` (or `file` where the line is not known).
fn at_line(file: &str, line: usize) -> String {
    if line == 0 { file.to_string() } else { format!("{file}:{line}") }
}

/// At most this many free parameters (the contract).
pub const MAX_FREE: usize = 3;
/// A free parameter within this fraction of its range from a bound is reported at the bound: the
/// simplex stops short of a bound it presses against (n_r at 0.508 of [0.5, 2] on the Otello).
pub const AT_BOUND_FRACTION: f64 = 0.01;
/// Nelder–Mead iterations.
pub const ITERATIONS: usize = 80;

/// Default bounds of a free parameter: derivative factors and scales within [0.5, 2].
pub fn default_bounds(name: &str) -> [f64; 2] {
    if name.starts_with("effects.rudder_offset") {
        [-3.0, 3.0]
    } else if name.starts_with("effects.yaw_moment") {
        [-0.005, 0.005]
    } else {
        [0.5, 2.0]
    }
}

/// Reads a targets file and checks what can be checked without running: roles, trial values
/// and tolerances (finite, tolerances positive: a NaN target weighs nothing and fitted to
/// "misfit 0.000 → 0.000"), speeds, bounds and measure names, each error naming the file, the
/// line and the field.
pub fn load_targets(path: &Path) -> Result<Targets, String> {
    let file = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|e| format!("{file}: cannot read the targets file: {e}"))?;
    let mut t: Targets = toml::from_str(&text).map_err(|e| format!("{file}: {}", e.message().trim()))?;
    let spans: SpannedTargets = toml::from_str(&text).map_err(|e| format!("{file}: {}", e.message().trim()))?;
    t.file = file.clone();
    for (name, b) in &t.bounds {
        let line = spans.bounds.get(name).map_or(0, |v| line_of(&text, v.span().start));
        check_bounds(b).map_err(|why| format!("{}: bounds.\"{name}\" {why}", at_line(&file, line)))?;
    }
    for (m, sm) in t.manoeuvre.iter_mut().zip(&spans.manoeuvre) {
        for (tg, st) in m.target.iter_mut().zip(&sm.target) {
            tg.lines = FieldLines {
                measure: line_of(&text, st.measure.span().start),
                value: line_of(&text, st.value.span().start),
                tolerance: line_of(&text, st.tolerance.span().start),
            };
        }
        let speed_line = line_of(&text, sm.speed_kn.span().start);
        check_manoeuvre(m, &file, speed_line)?;
    }
    if !t.manoeuvre.iter().any(|m| m.role == "fit") {
        return Err(format!("{file}: no manoeuvre has use = \"fit\""));
    }
    Ok(t)
}

/// Bounds of a free parameter must be finite with the lower below the upper.
fn check_bounds(b: &[f64; 2]) -> Result<(), String> {
    if b.iter().all(|v| v.is_finite()) && b[0] < b[1] {
        Ok(())
    } else {
        Err(format!("must be two finite numbers [lower, upper] with lower < upper, not [{}, {}]", b[0], b[1]))
    }
}

/// One manoeuvre of a targets file: its role, speed and every target's value, tolerance and
/// measure name.
fn check_manoeuvre(m: &TrialManoeuvre, file: &str, speed_line: usize) -> Result<(), String> {
    if m.role != "fit" && m.role != "validate" {
        return Err(format!("{file}: manoeuvre {}: use must be \"fit\" or \"validate\", not \"{}\"", m.name, m.role));
    }
    if !(m.speed_kn.is_finite() && m.speed_kn > 0.0) {
        return Err(format!(
            "{}: manoeuvre {}: field `speed_kn` must be a positive, finite speed in knots, not {}",
            at_line(file, speed_line),
            m.name,
            m.speed_kn
        ));
    }
    for t in &m.target {
        let here = |line: usize, what: String| {
            format!("{}: manoeuvre {}: target `{}`: {what}", at_line(file, line), m.name, t.measure)
        };
        if !t.value.is_finite() {
            return Err(here(t.lines.value, format!("field `value` must be a finite number, not {}", t.value)));
        }
        if !(t.tolerance.is_finite() && t.tolerance > 0.0) {
            return Err(here(
                t.lines.tolerance,
                format!("field `tolerance` must be a positive, finite number, not {}", t.tolerance),
            ));
        }
        check_measure_key(&t.measure).map_err(|why| {
            format!("{}: manoeuvre {}: measure `{}` {why}", at_line(file, t.lines.measure), m.name, t.measure)
        })?;
    }
    Ok(())
}

/// A target's measure key must be one [`summary`] gives (a misspelt one would only ever be
/// "missing" and weigh as a miss in the fit), with `[i]` only on the list-valued ones.
fn check_measure_key(key: &str) -> Result<(), String> {
    use crate::measures::summary::MEASURE_KEYS;
    let (name, index) = match key.split_once('[') {
        Some((n, rest)) => (n, Some(rest)),
        None => (key, None),
    };
    if !MEASURE_KEYS.contains(&name) {
        let stem: String = name.chars().take(4).collect();
        let near: Vec<&str> = MEASURE_KEYS
            .iter()
            .copied()
            .filter(|k| k.split('_').next() == name.split('_').next() || k.starts_with(&stem))
            .collect();
        let hint = if near.is_empty() { String::new() } else { format!(" (did you mean {}?)", near.join(", ")) };
        return Err(format!(
            "is not a measure that a run gives{hint}; the measures are those of `helmsman run --json`"
        ));
    }
    if let Some(rest) = index
        && !(rest.ends_with(']') && rest.trim_end_matches(']').parse::<usize>().is_ok())
    {
        return Err("has a bad index: write name[i] with i = 0, 1, ...".into());
    }
    Ok(())
}

/// A measure by key from `helmsman run --json`'s measures, `name[i]` indexing arrays.
pub fn measure_value(measures: &serde_json::Map<String, Value>, key: &str) -> Option<f64> {
    if let Some((name, rest)) = key.split_once('[') {
        let i: usize = rest.trim_end_matches(']').parse().ok()?;
        measures.get(name)?.as_array()?.get(i)?.as_f64()
    } else {
        measures.get(key)?.as_f64()
    }
}

/// The run of manoeuvre `m` with `ship`.
fn run_manoeuvre(ship: &Ship, m: &TrialManoeuvre) -> Result<crate::sim::Record, String> {
    let (name, src) = read_script(Path::new(&m.script)).map_err(|e| e.to_string())?;
    let params: Vec<(String, String)> = m
        .params
        .iter()
        .map(|(k, v)| {
            (
                k.clone(),
                match v {
                    toml::Value::String(s) => s.clone(),
                    other => other.to_string(),
                },
            )
        })
        .collect();
    let settings = RunSettings { speed: Some(m.speed_kn), ..Default::default() };
    run_script(ship, &name, &src, &settings, &params).map_err(|e| e.to_string())
}

/// The simulated value of every target of `m` for `ship` (None where the measure is missing).
fn simulate(ship: &Ship, m: &TrialManoeuvre) -> Result<Vec<Option<f64>>, String> {
    let ms = summary(&run_manoeuvre(ship, m)?);
    Ok(m.target.iter().map(|t| measure_value(&ms, &t.measure)).collect())
}

/// The numeric measures a run gives, for a message: `name` for a number, `name[0..n-1]` for a
/// list of n numbers.
pub fn given_measures(ms: &serde_json::Map<String, Value>) -> Vec<String> {
    ms.iter()
        .filter_map(|(k, v)| match v {
            Value::Number(_) => Some(k.clone()),
            Value::Array(a) if a.iter().any(Value::is_number) => {
                Some(if a.len() == 1 { format!("{k}[0]") } else { format!("{k}[0..{}]", a.len() - 1) })
            }
            _ => None,
        })
        .collect()
}

/// The base ship's value of every target, manoeuvre by manoeuvre (in the file's order). A target
/// whose measure the base ship's run does not give (`overshoots_deg[5]` of a zig-zag with three
/// overshoots, `overshoots_deg[0]` of a turn) is refused with its line and what the run gives:
/// left in, it only ever counted as missing, and the fit ran on against a measure that cannot
/// exist. A run that fails is refused too.
pub fn baseline(base: &Ship, targets: &Targets) -> Result<Vec<Vec<f64>>, String> {
    let runs: Vec<Result<crate::sim::Record, String>> =
        targets.manoeuvre.par_iter().map(|m| run_manoeuvre(base, m)).collect();
    let file = &targets.file;
    targets
        .manoeuvre
        .iter()
        .zip(runs)
        .map(|(m, run)| {
            let rec = run.map_err(|e| format!("{file}: manoeuvre {}: the baseline run fails: {e}", m.name))?;
            if rec.end.reason == crate::sim::EndReason::ScriptError {
                return Err(format!(
                    "{file}: manoeuvre {}: the baseline run ends in a script error: {}",
                    m.name,
                    rec.end.message.lines().next().unwrap_or_default()
                ));
            }
            let ms = summary(&rec);
            m.target
                .iter()
                .map(|t| {
                    measure_value(&ms, &t.measure).ok_or_else(|| {
                        let gives = given_measures(&ms);
                        format!(
                            "{}: manoeuvre {}: measure `{}` is not one this manoeuvre gives: the baseline run ({}, {}, ended `{}` at {:.1} s) gives {}",
                            at_line(file, t.lines.measure),
                            m.name,
                            t.measure,
                            m.script,
                            ms.get("manoeuvre").and_then(Value::as_str).unwrap_or("no manoeuvre"),
                            rec.end.reason,
                            rec.end.t_s,
                            if gives.is_empty() { "no measure".to_string() } else { gives.join(", ") }
                        )
                    })
                })
                .collect()
        })
        .collect()
}

/// Added to the misfit per plausibility warning the candidate ship raises.
pub const WARNING_PENALTY: f64 = 1e4;

/// Missing measures (e.g. a turn that never reaches 180°) count as this many tolerances off.
const MISSING_PENALTY: f64 = 10.0;

fn misfit(ship: &Ship, ms: &[&TrialManoeuvre]) -> f64 {
    let sims: Vec<Result<Vec<Option<f64>>, String>> = ms.par_iter().map(|m| simulate(ship, m)).collect();
    let mut s = 0.0;
    for (m, r) in ms.iter().zip(sims) {
        match r {
            Ok(v) => {
                for (t, x) in m.target.iter().zip(v) {
                    let z = x.map_or(MISSING_PENALTY, |x| (x - t.value) / t.tolerance);
                    s += z * z;
                }
            }
            Err(_) => s += MISSING_PENALTY * MISSING_PENALTY * m.target.len() as f64,
        }
    }
    s
}

/// The ship with the free parameters set (as `--set` overrides of its file).
pub fn with_values(base: &Ship, free: &[String], x: &[f64]) -> Result<Ship, String> {
    let text = toml::to_string(&base.file).map_err(|e| e.to_string())?;
    let ov: Vec<(String, String)> = free.iter().zip(x).map(|(k, v)| (k.clone(), format!("{v}"))).collect();
    Ship::from_toml(&base.name, &text, &ov).map_err(|e| e.to_string())
}

/// The effect parameters `--free` accepts besides the correction factors `hull.corrections.NAME`
/// (those [`current_value`] knows; the others are conditions, such as a wind, not corrections).
pub const FREE_EFFECTS: [&str; 6] = [
    "effects.rudder_lift.scale",
    "effects.roll_lever.scale",
    "effects.rudder_roll_lever.scale",
    "effects.roll_damping.scale",
    "effects.rudder_offset.deg",
    "effects.yaw_moment.n0",
];

/// Every name `--free` accepts for `base`: a correction factor of each derivative the ship has
/// (a factor on a zero derivative changes nothing), and the [`FREE_EFFECTS`].
pub fn freeable(base: &Ship) -> Vec<String> {
    base.derivative_info
        .iter()
        .filter(|d| d.estimate != 0.0)
        .map(|d| format!("hull.corrections.{}", d.name))
        .chain(FREE_EFFECTS.iter().map(|s| s.to_string()))
        .collect()
}

/// `--free`: one to [`MAX_FREE`] names, none twice (two copies fitted to contradictory values),
/// each one [`freeable`] (`hull.lpp_m` failed only in the first candidate ship, with a message
/// about the beam).
pub fn check_free(base: &Ship, free: &[String]) -> Result<(), String> {
    if free.is_empty() || free.len() > MAX_FREE {
        return Err(format!("--free: give one to {MAX_FREE} parameters, got {}", free.len()));
    }
    for (i, f) in free.iter().enumerate() {
        if free[..i].contains(f) {
            return Err(format!("--free {}: {f} is given twice; give each parameter once", free.join(",")));
        }
    }
    let can = freeable(base);
    if let Some(bad) = free.iter().find(|f| !can.contains(f)) {
        let (corrections, effects): (Vec<&String>, Vec<&String>) =
            can.iter().partition(|c| c.starts_with("hull.corrections."));
        let names: Vec<&str> = corrections.iter().filter_map(|c| c.strip_prefix("hull.corrections.")).collect();
        return Err(format!(
            "--free {bad}: not a parameter calibrate can free; it frees correction factors hull.corrections.NAME \
             (NAME one of {}) and effect parameters ({})",
            names.join(", "),
            effects.iter().map(|e| e.as_str()).collect::<Vec<_>>().join(", ")
        ));
    }
    Ok(())
}

/// The current value of a free parameter in the ship (1 for an absent factor or scale).
fn current_value(base: &Ship, name: &str) -> f64 {
    if let Some(d) = name.strip_prefix("hull.corrections.") {
        return base.derivative_info.iter().find(|i| i.name == d).map_or(1.0, |i| i.correction);
    }
    let e = &base.effects;
    match name {
        "effects.rudder_lift.scale" => e.rudder_lift_scale,
        "effects.roll_lever.scale" => e.roll_lever_scale,
        "effects.rudder_roll_lever.scale" => e.rudder_roll_lever_scale,
        "effects.roll_damping.scale" => e.roll_damping_scale,
        "effects.rudder_offset.deg" => e.rudder_offset_rad.to_degrees(),
        "effects.yaw_moment.n0" => e.yaw_moment_n0,
        _ => 1.0,
    }
}

/// Result of a calibration.
pub struct Calibration {
    pub ship: Ship,
    pub values: Vec<f64>,
    pub report: Value,
}

/// Nelder–Mead in the unbounded coordinates y, x = lo + (hi − lo)(1 + sin y)/2.
pub fn calibrate(base: &Ship, targets: &Targets, free: &[String]) -> Result<Calibration, String> {
    check_free(base, free)?;
    let bounds: Vec<[f64; 2]> =
        free.iter().map(|f| targets.bounds.get(f).copied().unwrap_or_else(|| default_bounds(f))).collect();
    // Every name must be settable: try it.
    let x0: Vec<f64> = free.iter().zip(&bounds).map(|(f, b)| current_value(base, f).clamp(b[0], b[1])).collect();
    with_values(base, free, &x0).map_err(|e| format!("--free {}: {e}", free.join(",")))?;
    let to_x = |y: &[f64]| -> Vec<f64> {
        y.iter().zip(&bounds).map(|(y, b)| b[0] + (b[1] - b[0]) * 0.5 * (1.0 + y.sin())).collect()
    };
    let to_y = |x: &[f64]| -> Vec<f64> {
        x.iter().zip(&bounds).map(|(x, b)| (2.0 * (x - b[0]) / (b[1] - b[0]) - 1.0).clamp(-1.0, 1.0).asin()).collect()
    };
    let before = baseline(base, targets)?;
    let fit: Vec<&TrialManoeuvre> = targets.manoeuvre.iter().filter(|m| m.role == "fit").collect();
    // MODEL.md §7's plausibility warnings are constraints: a ship that raises one is not accepted
    // (a penalty far above any misfit the targets can give).
    let f = |y: &[f64]| -> f64 {
        with_values(base, free, &to_x(y)).map_or(f64::INFINITY, |s| {
            let w = warnings(&s).len() as f64;
            misfit(&s, &fit) + WARNING_PENALTY * w
        })
    };
    let n = free.len();
    let mut simplex: Vec<Vec<f64>> = vec![to_y(&x0)];
    for i in 0..n {
        let mut y = simplex[0].clone();
        y[i] += 0.3;
        simplex.push(y);
    }
    let mut fv: Vec<f64> = simplex.iter().map(|y| f(y)).collect();
    let f_start = fv[0];
    for _ in 0..ITERATIONS {
        let mut idx: Vec<usize> = (0..=n).collect();
        idx.sort_by(|&a, &b| fv[a].total_cmp(&fv[b]));
        simplex = idx.iter().map(|&i| simplex[i].clone()).collect();
        fv = idx.iter().map(|&i| fv[i]).collect();
        let centroid: Vec<f64> = (0..n).map(|j| simplex[..n].iter().map(|y| y[j]).sum::<f64>() / n as f64).collect();
        let along = |t: f64| -> Vec<f64> { (0..n).map(|j| centroid[j] + t * (simplex[n][j] - centroid[j])).collect() };
        let yr = along(-1.0);
        let fr = f(&yr);
        if fr < fv[0] {
            let ye = along(-2.0);
            let fe = f(&ye);
            if fe < fr { (simplex[n], fv[n]) = (ye, fe) } else { (simplex[n], fv[n]) = (yr, fr) }
        } else if fr < fv[n - 1] {
            (simplex[n], fv[n]) = (yr, fr);
        } else {
            let yc = if fr < fv[n] { along(-0.5) } else { along(0.5) };
            let fc = f(&yc);
            if fc < fv[n].min(fr) {
                (simplex[n], fv[n]) = (yc, fc);
            } else {
                for i in 1..=n {
                    simplex[i] = (0..n).map(|j| simplex[0][j] + 0.5 * (simplex[i][j] - simplex[0][j])).collect();
                    fv[i] = f(&simplex[i]);
                }
            }
        }
    }
    let best = (0..=n).min_by(|&a, &b| fv[a].total_cmp(&fv[b])).unwrap_or(0);
    let x = to_x(&simplex[best]);
    let ship = with_values(base, free, &x)?;
    let table = |role: &str, s: &Ship| -> Vec<Value> {
        targets
            .manoeuvre
            .iter()
            .zip(&before)
            .filter(|(m, _)| m.role == role)
            .map(|(m, before)| {
                let sim = simulate(s, m).unwrap_or_else(|_| vec![None; m.target.len()]);
                json!({
                    "manoeuvre": m.name,
                    "speed_kn": m.speed_kn,
                    "targets": m.target.iter().zip(sim.iter().zip(before.iter())).map(|(t, (a, b))| json!({
                        "measure": t.measure, "trial": t.value, "tolerance": t.tolerance,
                        "baseline": b, "calibrated": a,
                        "within_tolerance": a.is_some_and(|a| (a - t.value).abs() <= t.tolerance),
                    })).collect::<Vec<_>>(),
                })
            })
            .collect()
    };
    let w = warnings(&ship);
    let report = json!({
        "ship": base.name,
        "free": free.iter().zip(&x).zip(&x0).zip(&bounds).map(|(((k, v), v0), b)| json!({"name": k, "before": v0, "after": v, "bounds": b, "at_bound": (v - b[0]).abs() < AT_BOUND_FRACTION * (b[1] - b[0]) || (b[1] - v).abs() < AT_BOUND_FRACTION * (b[1] - b[0])})).collect::<Vec<_>>(),
        "misfit_before": f_start,
        "misfit_after": fv[best],
        "iterations": ITERATIONS,
        "fit": table("fit", &ship),
        "validation": table("validate", &ship),
        "plausibility_warnings": w,
    });
    Ok(Calibration { ship, values: x, report })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_misspelt_or_badly_indexed_measure_is_refused_with_its_line() {
        let dir = std::env::temp_dir().join(format!("helmsman-calibrate-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let good = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/ships/trials/otello.toml")).unwrap();
        let path = dir.join("targets.toml");
        std::fs::write(&path, &good).unwrap();
        assert!(load_targets(&path).is_ok(), "the shipped targets file is valid");
        for (from, to, want) in [
            (
                "\"advance_L\"",
                "\"advance_X\"",
                "measure `advance_X` is not a measure that a run gives (did you mean advance_L",
            ),
            ("\"overshoots_deg[1]\"", "\"overshoots_deg[x]\"", "measure `overshoots_deg[x]` has a bad index"),
        ] {
            let line = good.lines().position(|l| l.contains(from)).expect("in the file") + 1;
            std::fs::write(&path, good.replacen(from, to, 1)).unwrap();
            let e = load_targets(&path).expect_err(to);
            assert!(e.contains(&format!("targets.toml:{line}: ")) && e.contains(want), "{e}");
        }
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn a_non_finite_value_or_a_bad_tolerance_is_refused_with_its_line_and_field() {
        let dir = std::env::temp_dir().join(format!("helmsman-calibrate-nan-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let good = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/ships/trials/otello.toml")).unwrap();
        let path = dir.join("targets.toml");
        // The second target with advance_L is the port turn's (line of its own, not the first's).
        let port = good.lines().collect::<Vec<_>>().iter().rposition(|l| l.contains("\"advance_L\"")).unwrap() + 1;
        let port_text = {
            let mut lines: Vec<String> = good.lines().map(str::to_string).collect();
            lines[port - 1] = lines[port - 1].replace("value = 3.0", "value = inf");
            lines.join("\n")
        };
        for (text, want) in [
            (good.replacen("value = 8.5", "value = nan", 1), "field `value` must be a finite number, not NaN"),
            (good.replacen("tolerance = 1.0", "tolerance = 0.0", 1), "field `tolerance` must be a positive"),
            (good.replacen("tolerance = 1.0", "tolerance = nan", 1), "field `tolerance` must be a positive"),
            (good.replacen("speed_kn = 17.3", "speed_kn = nan", 1), "field `speed_kn`"),
            (port_text, "field `value` must be a finite number, not inf"),
        ] {
            let line = text.lines().position(|l| l.contains("nan") || l.contains("inf") || l.contains("= 0.0 }"));
            std::fs::write(&path, &text).unwrap();
            let e = load_targets(&path).expect_err(want);
            let line = line.expect("a changed line") + 1;
            assert!(e.contains(&format!("targets.toml:{line}: ")) && e.contains(want), "{e}");
        }
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn a_free_parameter_given_twice_or_not_freeable_is_refused() {
        let ship =
            Ship::load(Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/ships/otello_ballast.toml")), &[]).unwrap();
        let names = |v: &[&str]| v.iter().map(|s| s.to_string()).collect::<Vec<_>>();
        assert!(check_free(&ship, &names(&["hull.corrections.n_v", "effects.rudder_lift.scale"])).is_ok());
        let e = check_free(&ship, &names(&["hull.corrections.n_v", "hull.corrections.n_v"])).unwrap_err();
        assert!(e.contains("given twice"), "{e}");
        let e = check_free(&ship, &names(&["hull.lpp_m"])).unwrap_err();
        assert!(
            e.contains("not a parameter calibrate can free") && e.contains("n_r") && e.contains("yaw_moment"),
            "{e}"
        );
        // The Otello's X'_vv is zero (thesis eq. 12): a factor on it would change nothing.
        assert!(check_free(&ship, &names(&["hull.corrections.x_vv"])).is_err());
        assert!(check_free(&ship, &[]).is_err());
    }
}
