//! Headless manoeuvres: `helmsman run`, `helmsman imo`, `helmsman sweep` (issue: Rhai scripts).

use super::{ShipArgs, load_ship, parse_pairs};
use crate::io::atomic::write_atomic;
use crate::io::record_csv;
use crate::measures::summary::summary;
use crate::measures::{CriteriaBuilder, Criterion, turning, zigzag};
use crate::model::Ship;
use crate::script::{RecordedInputs, ScriptHelmsman, standard_script};
use crate::sim::{EndReason, Record, RunConfig, run};
use crate::units::{kn_to_mps, rpm_to_rps};
use anyhow::{Context as _, Result, anyhow, bail};
use rayon::prelude::*;
use serde_json::{Value, json};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Settings of one simulated run shared by `run`, `sweep` and the workbench.
#[derive(clap::Args, Debug, Clone, Default)]
pub struct RunSettings {
    /// Script parameter override (repeatable)
    #[arg(long = "param", value_name = "K=V")]
    pub param: Vec<String>,
    /// Approach speed [kn] (default: the ship file's)
    #[arg(long, allow_negative_numbers = true)]
    pub speed: Option<f64>,
    /// Initial propeller order [rpm] (default: the approach rpm)
    #[arg(long, allow_negative_numbers = true)]
    pub rpm: Option<f64>,
    /// Longest run [s] (default: 1600 L/U0; scripts normally stop themselves)
    #[arg(long, allow_negative_numbers = true)]
    pub duration: Option<f64>,
    /// Integration step [s] (default ≈ 0.005 L/U0)
    #[arg(long, allow_negative_numbers = true)]
    pub dt: Option<f64>,
    /// Control step [s] (default: the integration step)
    #[arg(long = "control-dt", allow_negative_numbers = true)]
    pub control_dt: Option<f64>,
    /// Recorded channels for the script's input(channel), CSV with a t_s column
    #[arg(long)]
    pub input: Option<PathBuf>,
}

/// The default duration of a run in L/U0: long enough for the standard scripts' longest, the
/// spirals (21 steps of at most 60 L/U0, 15 rates of at most 100 L/U0); 400 L/U0 cut the Esso's
/// direct spiral and every reverse spiral short.
pub const BACKSTOP_L_PER_U: f64 = 1600.0;

impl RunSettings {
    /// The simulation settings for `ship`. The default duration, [`BACKSTOP_L_PER_U`] L/U0, is
    /// only a backstop: the standard scripts stop themselves.
    pub fn run_config(&self, ship: &Ship) -> RunConfig {
        let speed_mps = self.speed.map(kn_to_mps);
        let u0 = speed_mps.unwrap_or(ship.approach.speed_mps);
        RunConfig {
            duration_s: self.duration.unwrap_or(BACKSTOP_L_PER_U * ship.l / u0),
            dt_s: self.dt,
            control_dt_s: self.control_dt,
            speed_mps,
            rps: self.rpm.map(rpm_to_rps),
            ..RunConfig::default()
        }
    }
}

#[derive(clap::Args, Debug)]
pub struct RunArgs {
    /// Ship file (TOML)
    #[arg(long)]
    pub ship: PathBuf,
    /// Rhai script: a file, or the name of a standard script (zigzag.rhai, turning.rhai, ...)
    #[arg(long)]
    pub script: PathBuf,
    #[command(flatten)]
    pub settings: RunSettings,
    #[command(flatten)]
    pub ship_args: ShipArgs,
    /// Write the run record as CSV (units in the header), atomically
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Replace an existing --out file
    #[arg(long)]
    pub force: bool,
    /// Print the run (end, events, log, measures) as JSON
    #[arg(long)]
    pub json: bool,
}

/// A script's name and text: a file if it exists, else a standard script compiled into the binary.
pub fn read_script(path: &Path) -> Result<(String, String)> {
    if path.exists() {
        let text = std::fs::read_to_string(path).with_context(|| format!("cannot read script {}", path.display()))?;
        return Ok((path.display().to_string(), text));
    }
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    match standard_script(&name) {
        Some(src) => Ok((name, src.to_string())),
        None => bail!("{}: no such script file, and no standard script of that name", path.display()),
    }
}

/// One run from its settings: compiles the script, runs, returns the record.
pub fn run_script(
    ship: &Ship,
    script_name: &str,
    source: &str,
    s: &RunSettings,
    params: &[(String, String)],
) -> Result<Record> {
    let inputs = match &s.input {
        Some(p) => {
            let text = std::fs::read_to_string(p).with_context(|| format!("cannot read --input {}", p.display()))?;
            Some(RecordedInputs::from_csv(&text).map_err(|e| anyhow!("{}: {e}", p.display()))?)
        }
        None => None,
    };
    let cfg = s.run_config(ship);
    cfg.check_steps(ship, cfg.speed_mps.unwrap_or(ship.approach.speed_mps)).map_err(|e| anyhow!("{e}"))?;
    let mut helm = ScriptHelmsman::compile(script_name, source, params, inputs).map_err(|e| anyhow!("{e}"))?;
    run(ship, &mut helm, &cfg).map_err(|e| anyhow!("{}: {e}", ship.name))
}

/// The JSON object of `helmsman run --json`.
pub fn run_json(ship: &Ship, script: &str, params: &[(String, String)], rec: &Record) -> Value {
    json!({
        "ship": ship.name,
        "script": script,
        "params": params.iter().map(|(k, v)| (k.clone(), Value::String(v.clone()))).collect::<serde_json::Map<_, _>>(),
        "end": { "reason": rec.end.reason.as_str(), "t_s": rec.end.t_s, "message": rec.end.message },
        "events": rec.marks.iter().map(|e| json!({"t_s": e.t_s, "label": e.label})).collect::<Vec<_>>(),
        "log": rec.logs.iter().map(|e| json!({"t_s": e.t_s, "text": e.label})).collect::<Vec<_>>(),
        "measures": summary(rec),
        "slip_clamped": rec.slip_clamped,
    })
}

fn human_summary(ship: &Ship, script: &str, rec: &Record) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    // A script error's source line and caret go to stderr only, where the error is printed.
    let message = if rec.end.reason == crate::sim::EndReason::ScriptError {
        rec.end.message.lines().next().unwrap_or_default()
    } else {
        rec.end.message.as_str()
    };
    let _ = writeln!(s, "{} — {}: ended `{}` at {:.1} s {message}", ship.name, script, rec.end.reason, rec.end.t_s);
    for (k, v) in summary(rec) {
        let v = match v {
            // Counts as counts, measures to four decimals.
            Value::Number(n) if n.is_u64() || n.is_i64() => n.to_string(),
            Value::Number(n) => n.as_f64().map_or(n.to_string(), |f| format!("{f:.4}")),
            Value::Array(a) => {
                a.iter().map(|x| x.as_f64().map_or(x.to_string(), |f| format!("{f:.2}"))).collect::<Vec<_>>().join(", ")
            }
            other => other.to_string(),
        };
        let _ = writeln!(s, "  {k:<26} {v}");
    }
    if rec.slip_clamped {
        let _ = writeln!(s, "  note: the propeller slip clamp s ∈ [0, 0.95] was active (MODEL.md §6)");
    }
    s
}

pub fn run_main(a: RunArgs) -> Result<ExitCode> {
    let ship = load_ship(&a.ship, &a.ship_args)?;
    let (name, source) = read_script(&a.script)?;
    let params = parse_pairs("--param", &a.settings.param)?;
    let rec = run_script(&ship, &name, &source, &a.settings, &params)?;
    if let Some(out) = &a.out {
        write_atomic(out, record_csv::to_csv(&rec).as_bytes(), a.force)
            .with_context(|| format!("writing {}", out.display()))?;
    }
    if a.json {
        println!("{}", serde_json::to_string_pretty(&run_json(&ship, &name, &params, &rec))?);
    } else {
        print!("{}", human_summary(&ship, &name, &rec));
        if let Some(out) = &a.out {
            println!("record written to {}", out.display());
        }
    }
    Ok(if rec.end.reason == crate::sim::EndReason::ScriptError {
        eprintln!("{}", rec.end.message);
        ExitCode::from(1)
    } else {
        ExitCode::SUCCESS
    })
}

#[derive(clap::Args, Debug)]
pub struct ImoArgs {
    /// Ship file (TOML)
    #[arg(long)]
    pub ship: PathBuf,
    /// Test speed [kn] (default: the ship file's approach speed)
    #[arg(long)]
    pub speed: Option<f64>,
    #[command(flatten)]
    pub ship_args: ShipArgs,
    /// Print the criteria and every manoeuvre's measures as JSON
    #[arg(long)]
    pub json: bool,
}

/// The IMO standard set (MSC.137(76)): manoeuvre name, script, parameters.
pub const IMO_SET: [(&str, &str, &[(&str, &str)]); 6] = [
    (
        "turning_35_starboard",
        "turning.rhai",
        &[("rudder", "35"), ("side", "starboard"), ("until_heading", "540"), ("pullout", "true")],
    ),
    (
        "turning_35_port",
        "turning.rhai",
        &[("rudder", "35"), ("side", "port"), ("until_heading", "540"), ("pullout", "true")],
    ),
    ("zigzag_10_starboard", "zigzag.rhai", &[("rudder", "10"), ("first", "starboard")]),
    ("zigzag_10_port", "zigzag.rhai", &[("rudder", "10"), ("first", "port")]),
    ("zigzag_20_starboard", "zigzag.rhai", &[("rudder", "20"), ("first", "starboard")]),
    ("zigzag_20_port", "zigzag.rhai", &[("rudder", "20"), ("first", "port")]),
];

pub fn imo_main(a: ImoArgs) -> Result<ExitCode> {
    let ship = load_ship(&a.ship, &a.ship_args)?;
    let settings = RunSettings { speed: a.speed, ..Default::default() };
    let results: Vec<(&str, Result<Record>)> = IMO_SET
        .par_iter()
        .map(|(name, script, params)| {
            let params: Vec<(String, String)> = params.iter().map(|(k, v)| (k.to_string(), v.to_string())).collect();
            let src = standard_script(script).expect("standard script");
            (*name, run_script(&ship, script, src, &settings, &params))
        })
        .collect();
    let mut manoeuvres = serde_json::Map::new();
    let mut criteria: Vec<(String, Criterion, Option<&str>)> = Vec::new();
    for (name, rec) in &results {
        let rec = rec.as_ref().map_err(|e| anyhow!("{name}: {e}"))?;
        // Every criterion of the set, a missing one as not measured (a failure): a turn that
        // ran away before 90° must not leave "all criteria met".
        let b = CriteriaBuilder::for_record(rec).requiring_all();
        let built = if name.starts_with("turning") {
            b.turning_of(turning(rec).as_ref())
        } else if name.starts_with("zigzag_10") {
            b.zigzag10_of(zigzag(rec).as_ref())
        } else {
            b.zigzag20_of(zigzag(rec).as_ref())
        };
        let end = if rec.end.reason == EndReason::ScriptStop { None } else { Some(rec.end.reason.as_str()) };
        criteria.extend(built.build().into_iter().map(|c| (name.to_string(), c, end)));
        manoeuvres.insert(name.to_string(), json!({ "end": rec.end.reason.as_str(), "measures": summary(rec) }));
    }
    let all_pass = criteria.iter().all(|(_, c, _)| c.pass);
    let l_over_v =
        results.first().and_then(|(_, r)| r.as_ref().ok()).map(|r| CriteriaBuilder::for_record(r).l_over_v_s());
    if a.json {
        let table: Vec<Value> = criteria
            .iter()
            .map(|(m, c, end)| {
                let value = if c.value.is_finite() { json!(c.value) } else { Value::Null };
                let mut o = json!({"manoeuvre": m, "criterion": c.name, "value": value, "limit": c.limit, "unit": c.unit, "pass": c.pass});
                if !c.value.is_finite() {
                    o["not_measured"] = json!(not_measured(*end));
                }
                o
            })
            .collect();
        println!(
            "{}",
            serde_json::to_string_pretty(
                &json!({ "ship": ship.name, "l_over_v_s": l_over_v, "criteria": table, "manoeuvres": manoeuvres, "pass": all_pass,
                    "not_simulated": [{ "test": "stopping", "reason": STOPPING_NOT_SIMULATED }] })
            )?
        );
    } else {
        println!("{} — IMO MSC.137(76), L/V = {:.1} s at full scale", ship.name, l_over_v.unwrap_or(f64::NAN));
        println!("{:<22} {:<28} {:>9} {:>9}  ", "manoeuvre", "criterion", "value", "limit");
        for (m, c, end) in &criteria {
            let (value, verdict) = if c.value.is_finite() {
                (format!("{:.2}", c.value), if c.pass { "pass".to_string() } else { "FAIL".to_string() })
            } else {
                ("—".to_string(), format!("FAIL: not measured, {}", not_measured(*end)))
            };
            println!("{:<22} {:<28} {:>7} {:<2}{:>6.2} {:<2} {verdict}", m, c.name, value, c.unit, c.limit, c.unit);
        }
        println!("{}", if all_pass { "all criteria met" } else { "some criteria are NOT met" });
        println!("pull-outs (MSC/Circ.1053, not a criterion): residual rate of turn with the rudder back at midship");
        for (name, rec) in results.iter().filter(|(n, _)| n.starts_with("turning")) {
            if let Ok(rec) = rec {
                println!("{name:<22} {}", pullout_text(rec));
            }
        }
        println!("stopping (MSC.137(76) §5.4, track reach ≤ 15 L): {STOPPING_NOT_SIMULATED}");
    }
    Ok(ExitCode::SUCCESS)
}

/// Why the set has no stopping test: the model is a forward-speed one.
pub const STOPPING_NOT_SIMULATED: &str = "not simulated — a crash-astern stop needs the propeller's astern \
     thrust and torque (negative rpm), which the model does not have (MODEL.md §5)";

/// A turn's pull-out for the text table: the residual rate and what it says, or why there is none.
fn pullout_text(rec: &Record) -> String {
    use crate::measures::turning::NEAR_ZERO_FRACTION;
    let Some(p) = crate::measures::pullout(rec) else {
        return format!("no pull-out: the run ended `{}` before the rudder returned to midship", rec.end.reason);
    };
    let verdict = if !p.settled {
        "not settled: still decaying at the end of the hold (hold it longer)"
    } else if p.residual_rate_degps.abs() <= NEAR_ZERO_FRACTION * p.rate_at_return_degps.abs() {
        "decays to zero: stable"
    } else {
        "settled, not zero: the ship keeps turning (dynamically unstable)"
    };
    format!(
        "residual {:+.3} °/s ({:+.3} °/s in the turn's sense), {verdict}",
        p.residual_rate_degps, p.residual_rate_in_turn_sense_degps
    )
}

/// Why an IMO criterion has no value: the run's end, when it ended other than by the script.
fn not_measured(end: Option<&str>) -> String {
    match end {
        Some(reason) => format!("the run ended `{reason}` before the measure"),
        None => "the run did not reach the measure".into(),
    }
}

#[derive(clap::Args, Debug)]
pub struct SweepArgs {
    /// Ship file (TOML)
    #[arg(long)]
    pub ship: PathBuf,
    /// Rhai script: a file, or the name of a standard script (zigzag.rhai, turning.rhai, ...)
    #[arg(long)]
    pub script: PathBuf,
    #[command(flatten)]
    pub settings: RunSettings,
    #[command(flatten)]
    pub ship_args: ShipArgs,
    /// Worker threads (default: all cores)
    #[arg(long)]
    pub jobs: Option<usize>,
    /// Write one record CSV per point and the table as summary.json into this new directory
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Write into an existing --out directory (its points of an earlier sweep are replaced)
    #[arg(long)]
    pub force: bool,
    /// Print the table as JSON: per point the parameter, the end, the measures, a failed run's error
    #[arg(long)]
    pub json: bool,
}

/// Splits `--param` values into fixed ones and the one range `NAME=FROM:TO:STEP`.
pub fn split_sweep(params: &[(String, String)]) -> Result<(Vec<(String, String)>, String, Vec<f64>)> {
    let mut fixed = Vec::new();
    let mut range = None;
    for (k, v) in params {
        let parts: Vec<&str> = v.split(':').collect();
        if parts.len() == 3 {
            if range.is_some() {
                bail!("--param {k}={v}: only one parameter can be swept");
            }
            let num = |s: &str| s.trim().parse::<f64>().map_err(|_| anyhow!("--param {k}={v}: `{s}` is not a number"));
            let (from, to, step) = (num(parts[0])?, num(parts[1])?, num(parts[2])?);
            if !(step.is_finite() && step != 0.0) || (to - from) / step < 0.0 {
                bail!("--param {k}={v}: STEP must be non-zero and lead from FROM to TO");
            }
            let n = ((to - from) / step + 1e-9).floor() as usize + 1;
            if n > 10_000 {
                bail!("--param {k}={v}: {n} points is too many (at most 10000)");
            }
            range = Some((k.clone(), (0..n).map(|i| from + i as f64 * step).collect::<Vec<_>>()));
        } else {
            fixed.push((k.clone(), v.clone()));
        }
    }
    let (name, values) = range.ok_or_else(|| anyhow!("sweep needs one --param NAME=FROM:TO:STEP"))?;
    Ok((fixed, name, values))
}

pub fn sweep_main(a: SweepArgs) -> Result<ExitCode> {
    let ship = load_ship(&a.ship, &a.ship_args)?;
    let (name, source) = read_script(&a.script)?;
    let pairs = parse_pairs("--param", &a.settings.param)?;
    let (fixed, key, values) = split_sweep(&pairs)?;
    if let Some(dir) = &a.out {
        if dir.exists() && !a.force {
            bail!("{} exists; not writing into it (choose a new directory, or pass --force)", dir.display());
        }
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    }
    let pool = rayon::ThreadPoolBuilder::new().num_threads(a.jobs.unwrap_or(0)).build()?;
    let bar = if std::io::IsTerminal::is_terminal(&std::io::stderr()) && !a.json {
        indicatif::ProgressBar::new(values.len() as u64)
    } else {
        indicatif::ProgressBar::hidden()
    };
    let results: Vec<(f64, Result<Record>)> = pool.install(|| {
        values
            .par_iter()
            .map(|&v| {
                let mut params = fixed.clone();
                params.push((key.clone(), format!("{v}")));
                let r = run_script(&ship, &name, &source, &a.settings, &params);
                bar.inc(1);
                (v, r)
            })
            .collect()
    });
    bar.finish_and_clear();
    let mut rows = Vec::new();
    for (i, (v, rec)) in results.iter().enumerate() {
        let rec = rec.as_ref().map_err(|e| anyhow!("{key} = {v}: {e}"))?;
        if let Some(dir) = &a.out {
            let p = dir.join(format!("point_{i:04}.csv"));
            write_atomic(&p, record_csv::to_csv(rec).as_bytes(), a.force)?;
        }
        rows.push(point_row(&key, *v, rec));
    }
    let table = json!({ "ship": ship.name, "script": name, "param": key, "points": rows });
    if let Some(dir) = &a.out {
        write_atomic(&dir.join("summary.json"), serde_json::to_string_pretty(&table)?.as_bytes(), a.force)?;
        remove_stale_points(dir, results.len())?;
    }
    if a.json {
        println!("{}", serde_json::to_string_pretty(&table)?);
    } else {
        print_table(&key, &rows);
    }
    Ok(ExitCode::SUCCESS)
}

/// Removes the `point_NNNN.csv` files of an earlier, longer sweep into the same directory (only
/// reachable with --force): left behind, a 2-point sweep over a 4-point one would leave points 2
/// and 3 beside a summary that does not list them.
fn remove_stale_points(dir: &Path, written: usize) -> Result<()> {
    let stale = |name: &str| {
        name.strip_prefix("point_")
            .and_then(|r| r.strip_suffix(".csv"))
            .filter(|n| n.len() == 4)
            .and_then(|n| n.parse::<usize>().ok())
            .is_some_and(|i| i >= written)
    };
    for entry in std::fs::read_dir(dir).with_context(|| format!("reading {}", dir.display()))? {
        let path = entry?.path();
        if path.file_name().and_then(|n| n.to_str()).is_some_and(stale) {
            std::fs::remove_file(&path).with_context(|| format!("removing the stale {}", path.display()))?;
            eprintln!("removed {} (a point of an earlier sweep)", path.display());
        }
    }
    Ok(())
}

/// One point of a sweep as JSON: the parameter, the end and the measures; a failed run (a script
/// error) has its error instead of measures (it gave `max_heel_deg 0.000` and no reason), and a
/// run that ended otherwise than by its script keeps the end's message.
pub fn point_row(key: &str, v: f64, rec: &Record) -> Value {
    let mut row = json!({ key: v, "end": rec.end.reason.as_str() });
    match rec.end.reason {
        EndReason::ScriptError => {
            // The first line: the source line and caret that follow belong to a terminal.
            row["error"] = json!(rec.end.message.lines().next().unwrap_or_default());
            row["measures"] = json!({});
        }
        EndReason::ScriptStop => row["measures"] = Value::Object(summary(rec)),
        _ => {
            row["end_message"] = json!(rec.end.message);
            row["measures"] = Value::Object(summary(rec));
        }
    }
    row
}

/// One line per point: the parameter, the end and the main measures ("—" where a point does not
/// give one), and under a failed point its error.
fn print_table(key: &str, rows: &[Value]) {
    let cols = [
        "advance_L",
        "tactical_diameter_L",
        "overshoots_deg",
        "initial_turning_L",
        "residual_rate_degps",
        "max_heel_deg",
    ];
    print!("{key:>10} {:>12}", "end");
    for c in cols {
        print!(" {c:>20}");
    }
    println!();
    for r in rows {
        print!("{:>10.3} {:>12}", r[key].as_f64().unwrap_or(f64::NAN), r["end"].as_str().unwrap_or(""));
        for c in cols {
            let v = &r["measures"][c];
            let text = match v {
                Value::Array(a) => a
                    .iter()
                    .take(2)
                    .map(|x| format!("{:.2}", x.as_f64().unwrap_or(f64::NAN)))
                    .collect::<Vec<_>>()
                    .join("/"),
                Value::Number(n) => format!("{:.3}", n.as_f64().unwrap_or(f64::NAN)),
                _ => "—".into(),
            };
            print!(" {text:>20}");
        }
        println!();
        if let Some(why) = r["error"].as_str().or_else(|| r["end_message"].as_str()).filter(|w| !w.is_empty()) {
            println!("{:>10} {why}", "↳");
        }
    }
}
