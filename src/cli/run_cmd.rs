//! Headless manoeuvres: `helmsman run`, `helmsman imo`, `helmsman sweep` (issue: Rhai scripts).

use super::{ShipArgs, load_ship, parse_pairs};
use crate::io::atomic::write_atomic;
use crate::io::record_csv;
use crate::measures::summary::summary;
use crate::measures::{CriteriaBuilder, Criterion, turning, zigzag};
use crate::model::Ship;
use crate::script::{RecordedInputs, ScriptHelmsman, standard_script};
use crate::sim::{EndReason, MAX_SAMPLES, Record, RunConfig, default_step_for, run};
use crate::units::{kn_to_mps, rpm_to_rps};
use anyhow::{Context as _, Result, anyhow, bail};
use rayon::prelude::*;
use serde_json::{Value, json};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// Settings of one simulated run shared by `run`, `sweep` and the workbench.
#[allow(rustdoc::broken_intra_doc_links)] // clap help text: "[kn]" is a unit, not a link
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
/// The shortest the default duration is cut to, in L/U0, to keep within [`MAX_SAMPLES`]: a turn
/// with its pull-out and a 20°/20° zig-zag take less (a choice). A step so short that even this
/// would record more is refused, as an explicit `--duration` would be (`--dt 1e-9` ran for
/// 0.002 s otherwise).
pub const MIN_BACKSTOP_L_PER_U: f64 = 100.0;

impl RunSettings {
    /// The simulation settings for `ship`. The default duration, [`BACKSTOP_L_PER_U`] L/U0, is
    /// only a backstop: the standard scripts stop themselves.
    pub fn run_config(&self, ship: &Ship) -> RunConfig {
        let speed_mps = self.speed.map(kn_to_mps);
        RunConfig {
            duration_s: self.duration.unwrap_or_else(|| self.backstop(ship).0),
            dt_s: self.dt,
            control_dt_s: self.control_dt,
            speed_mps,
            rps: self.rpm.map(rpm_to_rps),
            ..RunConfig::default()
        }
    }

    /// The approach speed [m/s] these settings run at.
    fn u0(&self, ship: &Ship) -> f64 {
        self.speed.map_or(ship.approach.speed_mps, kn_to_mps)
    }

    /// The integration step asked for \[s\] and where it comes from: `--dt`, the ship file's, or
    /// the default (as [`RunConfig`] chooses it).
    fn integration_step(&self, ship: &Ship) -> (f64, &'static str) {
        match (self.dt, ship.dt_s) {
            (Some(dt), _) => (dt, "(--dt)"),
            (None, Some(dt)) => (dt, "(the ship file's numerics.dt_s)"),
            (None, None) => (default_step_for(ship, self.u0(ship)), "(the default for this ship at this speed)"),
        }
    }

    /// The default duration \[s\] and whether it is shorter than [`BACKSTOP_L_PER_U`] L/U0: the
    /// backstop records at most [`MAX_SAMPLES`] control steps, down to [`MIN_BACKSTOP_L_PER_U`].
    /// A fine step is a routine check of convergence (`--dt 0.01` on the Otello asked for
    /// 3.4·10⁶ samples over the 1600 L/U0 and was refused), and a script normally stops long
    /// before the backstop; an explicit `--duration` that asks for more is still refused.
    pub fn backstop(&self, ship: &Ship) -> (f64, bool) {
        let l_per_u = ship.l / self.u0(ship);
        let full = BACKSTOP_L_PER_U * l_per_u;
        let dt = self.integration_step(ship).0;
        let control = self.control_dt.or(ship.control_dt_s).unwrap_or(dt).max(dt);
        if !(control.is_finite() && control > 0.0) {
            // A step the run refuses anyway: the step's error, not the duration's, is reported.
            return (full, false);
        }
        // Just under the limit, so that rounding cannot tip the count over it.
        let most = MAX_SAMPLES * control * (1.0 - 1e-9);
        if full > most && most >= MIN_BACKSTOP_L_PER_U * l_per_u { (most, true) } else { (full, false) }
    }

    /// Checks what [`RunConfig::check_steps`] lets through unsaid: a control step shorter than
    /// the integration step. A control step is a whole number of integration steps (the
    /// integration step is shortened to fit it), so a shorter one was silently lengthened to the
    /// integration step (`--control-dt 0.033 --dt 0.1` ran at 0.1 s).
    pub fn check_control_step(&self, ship: &Ship) -> Result<()> {
        let (dt, dt_source) = self.integration_step(ship);
        let (control, source) = match (self.control_dt, ship.control_dt_s) {
            (Some(c), _) => (c, "(--control-dt)"),
            (None, Some(c)) => (c, "(the ship file's numerics.control_dt_s)"),
            (None, None) => return Ok(()),
        };
        if dt.is_finite() && dt > 0.0 && control.is_finite() && control < dt {
            bail!(
                "the control step {control} s {source} is shorter than the integration step {dt} s {dt_source}: a control step is a whole number of integration steps, so it must be at least the integration step (give a shorter --dt, or a longer --control-dt)"
            );
        }
        Ok(())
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
    run_script_advising(ship, script_name, source, s, params, None)
}

/// The core's advice on a record of too many samples, for a command with `--dt` and `--duration`.
const SAMPLE_ADVICE: &str = ": take a longer step or a shorter --duration";
/// The same for `imo`, which has neither option (it told the user to take them).
const IMO_SAMPLE_ADVICE: &str = ": imo takes no --dt or --duration, and at this --speed its manoeuvres are too long to record (take a higher --speed)";

/// [`run_script`], with `sample_advice` in place of [`SAMPLE_ADVICE`] for a command that does not
/// have the options it names.
fn run_script_advising(
    ship: &Ship,
    script_name: &str,
    source: &str,
    s: &RunSettings,
    params: &[(String, String)],
    sample_advice: Option<&str>,
) -> Result<Record> {
    let inputs = match &s.input {
        Some(p) => {
            let text = std::fs::read_to_string(p).with_context(|| format!("cannot read --input {}", p.display()))?;
            Some(RecordedInputs::from_csv(&text).map_err(|e| anyhow!("{}: {e}", p.display()))?)
        }
        None => None,
    };
    let cfg = s.run_config(ship);
    cfg.check_steps(ship, cfg.speed_mps.unwrap_or(ship.approach.speed_mps)).map_err(|e| {
        match (sample_advice, e.strip_suffix(SAMPLE_ADVICE)) {
            (Some(advice), Some(what)) => anyhow!("{what}{advice}"),
            _ => anyhow!("{e}"),
        }
    })?;
    s.check_control_step(ship)?;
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
        "rpm_capped": rec.rpm_capped.as_ref().map(|e| json!({"t_s": e.t_s, "text": e.label})),
    })
}

/// A measure with `decimals` decimals, or more where that would show fewer than two significant
/// digits (a residual rate of 0.0047 °/s read `0.00`, a 0.001° check angle `0.00`); below 10⁻⁶
/// in exponent form. Never `-0.00`: a value that is zero prints as zero.
pub fn fmt_measure(f: f64, decimals: usize) -> String {
    if !f.is_finite() {
        return f.to_string();
    }
    if f == 0.0 {
        return format!("{:.decimals$}", 0.0);
    }
    let mut magnitude = f.abs().log10().floor();
    // 0.000999999 is 0.0010 to two digits, not 0.00100.
    if (f.abs() / 10f64.powf(magnitude - 1.0)).round() >= 100.0 {
        magnitude += 1.0;
    }
    if magnitude < -6.0 {
        return format!("{f:.1e}");
    }
    // Two significant digits: 0.0047 (magnitude −3) needs four decimals.
    let needed = (1.0 - magnitude).max(0.0) as usize;
    format!("{f:.*}", decimals.max(needed))
}

/// [`fmt_measure`] with the sign always shown (`+0.0047`); zero unsigned.
fn fmt_signed(f: f64, decimals: usize) -> String {
    let text = fmt_measure(f, decimals);
    if f > 0.0 { format!("+{text}") } else { text }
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
        // Without a roll model the heel is 0 by construction, no measure ("max_heel_deg 0.0000");
        // the summary leaves out the heel of a record without roll, this the ship's own.
        if ship.roll.is_none() && k.contains("heel") {
            continue;
        }
        let v = match v {
            // Counts as counts, measures to four decimals (lists to two), or more where that
            // would show fewer than two significant digits.
            Value::Number(n) if n.is_u64() || n.is_i64() => n.to_string(),
            Value::Number(n) => n.as_f64().map_or(n.to_string(), |f| fmt_measure(f, 4)),
            Value::Array(a) => {
                a.iter().map(|x| x.as_f64().map_or(x.to_string(), |f| fmt_measure(f, 2))).collect::<Vec<_>>().join(", ")
            }
            other => other.to_string(),
        };
        let _ = writeln!(s, "  {k:<26} {v}");
    }
    if ship.roll.is_none() {
        let _ = writeln!(s, "  {:<26} — (no roll model: the ship file has no [roll])", "heel");
    }
    if let Some(capped) = &rec.rpm_capped {
        let _ = writeln!(s, "  note: at {:.1} s the {}", capped.t_s, capped.label);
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
        outln!("{}", serde_json::to_string_pretty(&run_json(&ship, &name, &params, &rec))?)?;
    } else {
        out!("{}", human_summary(&ship, &name, &rec))?;
        if let Some(out) = &a.out {
            outln!("record written to {}", out.display())?;
        }
        let (backstop_s, shortened) = a.settings.backstop(&ship);
        if rec.end.reason == EndReason::Duration && a.settings.duration.is_none() && shortened {
            outln!(
                "  note: the run reached the default duration, shortened to {backstop_s:.1} s (less than {BACKSTOP_L_PER_U} L/U0) to record at most {MAX_SAMPLES:.0e} samples at this control step"
            )?;
        }
    }
    Ok(if rec.end.reason == crate::sim::EndReason::ScriptError {
        eprintln!("{}", rec.end.message);
        ExitCode::from(1)
    } else {
        ExitCode::SUCCESS
    })
}

#[allow(rustdoc::broken_intra_doc_links)] // clap help text: "[kn]" is a unit, not a link
#[derive(clap::Args, Debug)]
pub struct ImoArgs {
    /// Ship file (TOML)
    #[arg(long)]
    pub ship: PathBuf,
    /// Test speed [kn] (default: the ship file's approach speed)
    #[arg(long, allow_negative_numbers = true)]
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
            let params: Vec<(String, String)> = params
                .iter()
                .map(|(k, v)| {
                    // MSC.137(76) turns at 35° or the largest angle the ship's rudder allows.
                    let stop_deg = ship.rudder.max_rad.to_degrees();
                    let v = if *k == "rudder" && *script == "turning.rhai" && stop_deg < 35.0 {
                        format!("{stop_deg}")
                    } else {
                        v.to_string()
                    };
                    (k.to_string(), v)
                })
                .collect();
            let src = standard_script(script).expect("standard script");
            (*name, run_script_advising(&ship, script, src, &settings, &params, Some(IMO_SAMPLE_ADVICE)))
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
        outln!(
            "{}",
            serde_json::to_string_pretty(
                &json!({ "ship": ship.name, "l_over_v_s": l_over_v, "criteria": table, "manoeuvres": manoeuvres, "pass": all_pass,
                    "not_simulated": [{ "test": "stopping", "reason": STOPPING_NOT_SIMULATED }] })
            )?
        )?;
    } else {
        outln!("{} — IMO MSC.137(76), L/V = {:.1} s at full scale", ship.name, l_over_v.unwrap_or(f64::NAN))?;
        // A number right-aligned in 7 and its unit in 3 (`deg`): "15.70 deg" overflowed a
        // 6-wide limit column into the verdict.
        outln!("{:<22} {:<28} {:>7}     {:>7}     {}", "manoeuvre", "criterion", "value", "limit", "verdict")?;
        for (m, c, end) in &criteria {
            let (value, verdict) = if c.value.is_finite() {
                (format!("{:.2}", c.value), if c.pass { "pass".to_string() } else { "FAIL".to_string() })
            } else {
                ("—".to_string(), format!("FAIL: not measured, {}", not_measured(*end)))
            };
            let limit = format!("{:.2}", c.limit);
            outln!("{m:<22} {:<28} {value:>7} {:<3} {limit:>7} {:<3} {verdict}", c.name, c.unit, c.unit)?;
        }
        // The stopping criterion is not among them (see the last line), so "all" says of what.
        outln!(
            "{}",
            if all_pass {
                "all criteria simulated are met (stopping is not simulated, see below)"
            } else {
                "some criteria are NOT met"
            }
        )?;
        outln!("pull-outs (MSC/Circ.1053, not a criterion): residual rate of turn with the rudder back at midship")?;
        for (name, rec) in results.iter().filter(|(n, _)| n.starts_with("turning")) {
            if let Ok(rec) = rec {
                outln!("{name:<22} {}", pullout_text(rec))?;
            }
        }
        outln!("stopping (MSC.137(76) §5.4, track reach ≤ 15 L): {STOPPING_NOT_SIMULATED}")?;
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
        "residual {} °/s ({} °/s in the turn's sense), {verdict}",
        fmt_signed(p.residual_rate_degps, 3),
        fmt_signed(p.residual_rate_in_turn_sense_degps, 3)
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
    /// Worker threads (default: all cores; at most one per core and one per point)
    #[arg(long, allow_negative_numbers = true)]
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

/// Most points a sweep may have.
pub const MAX_SWEEP_POINTS: usize = 10_000;

/// A parameter value for a message or a table: as written when moderate, else in exponent form
/// (a point at 1e300 was named by its 301 digits).
pub fn compact(v: f64) -> String {
    if v == 0.0 || (1e-4..1e6).contains(&v.abs()) { format!("{}", v + 0.0) } else { format!("{v:.6e}") }
}

/// A parameter value as the script reads it: exact (it round-trips), in exponent form only for
/// magnitudes whose decimal form would run to hundreds of digits.
fn param_text(v: f64) -> String {
    if v == 0.0 || (1e-15..1e15).contains(&v.abs()) { format!("{}", v + 0.0) } else { format!("{v:e}") }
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
            // `inf` and `nan` read as numbers: a range to infinity had no points and passed.
            let num = |s: &str| {
                s.trim()
                    .parse::<f64>()
                    .ok()
                    .filter(|x| x.is_finite())
                    .ok_or_else(|| anyhow!("--param {k}={v}: `{s}` is not a finite number"))
            };
            let (from, to, step) = (num(parts[0])?, num(parts[1])?, num(parts[2])?);
            let steps = (to - from) / step;
            if step == 0.0 || !(steps >= 0.0) {
                bail!("--param {k}={v}: STEP must be non-zero and lead from FROM to TO");
            }
            // Counted in floating point: a step of 1e-300 overflowed the integer count to zero
            // points.
            let n = (steps + 1e-9).floor() + 1.0;
            if !(n <= MAX_SWEEP_POINTS as f64) {
                bail!("--param {k}={v}: {n:.3e} points is too many (at most {MAX_SWEEP_POINTS})");
            }
            range = Some((k.clone(), (0..n as usize).map(|i| from + i as f64 * step).collect::<Vec<_>>()));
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
    // One worker per core and per point at most: `--jobs 100000` started 13,500 threads, which
    // took minutes to end after the table was printed.
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let jobs = match a.jobs {
        Some(0) => bail!("--jobs 0: a sweep needs at least one worker thread"),
        Some(j) => j.min(cores),
        None => cores,
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(jobs.min(values.len()).max(1))
        .stack_size(crate::script::limits::SCRIPT_STACK_BYTES)
        .build()?;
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
                params.push((key.clone(), param_text(v)));
                let r = run_script(&ship, &name, &source, &a.settings, &params);
                bar.inc(1);
                (v, r)
            })
            .collect()
    });
    bar.finish_and_clear();
    let mut rows = Vec::new();
    for (i, (v, rec)) in results.iter().enumerate() {
        let rec = rec.as_ref().map_err(|e| anyhow!("{key} = {}: {e}", compact(*v)))?;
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
        outln!("{}", serde_json::to_string_pretty(&table)?)?;
    } else {
        out!("{}", table_text(&key, &rows, ship.roll.is_some()))?;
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

/// The measures a sweep's table shows: those of the points' kind of manoeuvre (a zig-zag's
/// overshoots, a turn's advance and tactical diameter; a zig-zag's rows showed "—" under
/// advance and lost their third overshoot), or all the main ones when the points are of several
/// kinds or of none of these. The JSON has every measure.
fn sweep_columns(rows: &[Value]) -> Vec<&'static str> {
    let kinds: Vec<&str> = rows.iter().filter_map(|r| r["measures"]["manoeuvre"].as_str()).collect();
    let all_of = |k: &str| !kinds.is_empty() && kinds.iter().all(|x| *x == k);
    if all_of("zigzag") {
        vec!["overshoots_deg", "initial_turning_L", "max_heel_deg"]
    } else if all_of("turning") {
        vec!["advance_L", "transfer_L", "tactical_diameter_L", "residual_rate_degps", "max_heel_deg"]
    } else {
        vec![
            "advance_L",
            "tactical_diameter_L",
            "overshoots_deg",
            "initial_turning_L",
            "residual_rate_degps",
            "max_heel_deg",
        ]
    }
}

/// One line per point: the parameter, the end and the main measures ("—" where a point does not
/// give one, and for the heel of a ship without a roll model), and under a failed point its
/// error. The parameter and end columns are as wide as their longest entry (`script_error` ran
/// into the parameter).
fn table_text(key: &str, rows: &[Value], has_roll: bool) -> String {
    use std::fmt::Write;
    let cols = sweep_columns(rows);
    let value_text = |r: &Value| {
        let v = r[key].as_f64().unwrap_or(f64::NAN);
        if v == 0.0 || (1e-3..1e6).contains(&v.abs()) { format!("{:.3}", v + 0.0) } else { format!("{v:.3e}") }
    };
    let key_w = rows.iter().map(|r| value_text(r).chars().count()).chain([key.chars().count(), 10]).max().unwrap_or(10);
    let end_w = rows.iter().map(|r| r["end"].as_str().unwrap_or("").len()).chain([12]).max().unwrap_or(12);
    let mut s = String::new();
    let _ = write!(s, "{key:>key_w$}  {:>end_w$}", "end");
    for &c in &cols {
        let _ = write!(s, " {c:>20}");
    }
    s.push('\n');
    for r in rows {
        let _ = write!(s, "{:>key_w$}  {:>end_w$}", value_text(r), r["end"].as_str().unwrap_or(""));
        for &c in &cols {
            let v = &r["measures"][c];
            let text = match v {
                _ if c.contains("heel") && !has_roll => "—".into(),
                Value::Array(a) => a
                    .iter()
                    .take(3)
                    .map(|x| fmt_measure(x.as_f64().unwrap_or(f64::NAN), 2))
                    .collect::<Vec<_>>()
                    .join("/"),
                Value::Number(n) => fmt_measure(n.as_f64().unwrap_or(f64::NAN), 3),
                _ => "—".into(),
            };
            let _ = write!(s, " {text:>20}");
        }
        s.push('\n');
        if let Some(why) = r["error"].as_str().or_else(|| r["end_message"].as_str()).filter(|w| !w.is_empty()) {
            let _ = writeln!(s, "{:>key_w$} {why}", "↳");
        }
    }
    s
}
