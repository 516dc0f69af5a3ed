//! `helmsman import` and `helmsman compare`: measured data in, its channels, repairs and measures
//! out; replayed against a ship, the differences, the disagreement windows and SVG plots.

use super::{ShipArgs, load_ship};
use crate::data::compare::{Comparison, compare};
use crate::data::{Format, Measured, RecordMeasures, RudderOrders, ShipLimits, import, plot};
use crate::io::atomic::write_atomic;
use crate::io::record_csv;
use anyhow::{Context as _, Result, anyhow, bail};
use serde::Serialize;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// `helmsman import --format F FILE [--json]`
#[allow(rustdoc::broken_intra_doc_links)] // clap help text: "[:UNIT]" is syntax, not a link
#[derive(clap::Args, Debug)]
pub struct ImportArgs {
    /// Data format: `marin` (SIMMAN free-running), `csv` (header names with units, e.g. t_s,
    /// heading_deg) or a format file (TOML, see formats/)
    #[arg(long)]
    pub format: String,
    /// Measured data file
    pub file: PathBuf,
    /// Print the report as JSON
    #[arg(long)]
    pub json: bool,
    /// Map a channel to a column: CHANNEL=COLUMN[:UNIT[:SIGN[:OFFSET]]] (repeatable)
    #[arg(long = "map", value_name = "CHANNEL=COLUMN")]
    pub map: Vec<String>,
    /// Ship file: its length for the measures in L and its maximum rudder angle for validation
    #[arg(long)]
    pub ship: Option<PathBuf>,
    #[command(flatten)]
    pub ship_args: ShipArgs,
}

/// `helmsman compare --ship FILE --measured FILE [--format F] [--json] [--out DIR]`
#[allow(rustdoc::broken_intra_doc_links)] // clap help text: "[:UNIT]" is syntax, not a link
#[derive(clap::Args, Debug)]
pub struct CompareArgs {
    /// Ship file (TOML)
    #[arg(long)]
    pub ship: PathBuf,
    /// Measured data file
    #[arg(long)]
    pub measured: PathBuf,
    /// Data format (default: `marin` for a file whose first line starts with "MARIN", else `csv`)
    #[arg(long)]
    pub format: Option<String>,
    /// Print the report as JSON
    #[arg(long)]
    pub json: bool,
    /// Write the plots (SVG), the report (comparison.json) and both records (CSV) into DIR
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Replace files that already exist in DIR
    #[arg(long)]
    pub force: bool,
    /// Map a channel to a column: CHANNEL=COLUMN[:UNIT[:SIGN[:OFFSET]]] (repeatable)
    #[arg(long = "map", value_name = "CHANNEL=COLUMN")]
    pub map: Vec<String>,
    #[command(flatten)]
    pub ship_args: ShipArgs,
}

/// What `import` reports.
#[derive(Debug, Serialize)]
pub struct ImportReport<'a> {
    #[serde(flatten)]
    pub measured: &'a Measured,
    pub t_start_s: f64,
    pub t_end_s: f64,
    pub rate_hz: f64,
    pub orders: &'a RudderOrders,
    pub measures: RecordMeasures,
}

fn resolve_format(spec: &str, maps: &[String]) -> Result<Format> {
    let mut f = Format::resolve(spec).map_err(|e| anyhow!(e))?;
    f.apply_maps(maps).map_err(|e| anyhow!(e))?;
    Ok(f)
}

/// Guesses the format of a file: `marin` if its first line starts with "MARIN", else `csv`.
pub fn detect_format(path: &Path) -> &'static str {
    let first = std::fs::read(path)
        .ok()
        .map(|b| String::from_utf8_lossy(&b[..b.len().min(200)]).into_owned())
        .unwrap_or_default();
    // A byte-order mark is no content (the import strips it too).
    if first.trim_start_matches('\u{feff}').trim_start().starts_with("MARIN") { "marin" } else { "csv" }
}

pub fn import_main(args: ImportArgs) -> Result<ExitCode> {
    let format = resolve_format(&args.format, &args.map)?;
    let limits = match &args.ship {
        Some(p) => ShipLimits::of(&load_ship(p, &args.ship_args)?),
        None if !args.ship_args.set.is_empty() => bail!("--set needs --ship"),
        None => ShipLimits::default(),
    };
    let m = import(&args.file, &format, &limits).map_err(|e| anyhow!(e))?;
    let orders = m.orders();
    let rec = m.record(&orders);
    let report = ImportReport {
        measured: &m,
        t_start_s: 0.0,
        t_end_s: m.span_s(),
        rate_hz: 1.0 / m.dt_s,
        orders: &orders,
        measures: RecordMeasures::of(&rec),
    };
    if args.json {
        outln!("{}", serde_json::to_string_pretty(&report)?)?;
    } else {
        out!("{}", import_text(&report))?;
    }
    Ok(ExitCode::SUCCESS)
}

fn opt(v: Option<f64>, digits: usize) -> String {
    v.map_or("—".into(), |v| format!("{v:.digits$}"))
}

fn import_text(r: &ImportReport) -> String {
    let m = r.measured;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{} — format {}{}",
        m.file,
        m.format,
        m.title.as_ref().map(|t| format!(": \"{t}\"")).unwrap_or_default()
    );
    let _ =
        writeln!(s, "{} rows; time 0–{:.2} s, Δt {} s ({:.3} Hz)", m.rows, r.t_end_s, round_sig(m.dt_s, 6), r.rate_hz);
    if let Some(l) = m.lpp_m {
        let _ = writeln!(s, "L = {l} m");
    }
    let _ = writeln!(s, "channels:");
    for c in &m.channels {
        let _ = writeln!(
            s,
            "  {:<14} column {:<18} {:<6} {:>12.4} … {:<12.4}{}",
            c.channel,
            c.column,
            c.unit,
            c.min,
            c.max,
            c.note.as_ref().map(|n| format!(" ({n})")).unwrap_or_default()
        );
    }
    if !m.repairs.is_empty() {
        let _ = writeln!(s, "repairs:");
        for rp in &m.repairs {
            let _ = writeln!(s, "  - {}", rp.detail);
        }
    }
    if !m.notes.is_empty() {
        let _ = writeln!(s, "notes:");
        for n in &m.notes {
            let _ = writeln!(s, "  - {n}");
        }
    }
    s.push_str(&orders_text(r.orders));
    s.push_str(&measures_text(&r.measures, "measures of the data (the simulation's measure functions)"));
    s
}

fn orders_text(o: &RudderOrders) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "rudder orders (initial {:+.1}°):", o.initial_deg);
    for k in &o.orders {
        let lag = k.rudder_lag_s.map(|l| format!("; the rudder moved {l:+.2} s later")).unwrap_or_default();
        let _ = writeln!(s, "  t {:>8.2} s  {:+6.1}°  {}{}", k.t_s, k.rudder_deg, k.source, lag);
    }
    for n in &o.notes {
        let _ = writeln!(s, "  - {n}");
    }
    s
}

fn measures_text(m: &RecordMeasures, heading: &str) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "{heading}:");
    if let Some(z) = &m.zigzag {
        let mut ov: Vec<String> = z.overshoots_deg.iter().map(|o| format!("{o:.2}°")).collect();
        if let Some(u) = z.unfinished_overshoot_deg {
            ov.push(format!("{u:.2}° (unfinished: the record ends first)"));
        }
        let _ = writeln!(
            s,
            "  zig-zag {:.0}°, {:?} first: overshoots {}; initial turning {}; time to 2nd execute {} s",
            z.rudder_deg,
            z.first_side,
            if ov.is_empty() { "none".into() } else { ov.join(", ") },
            z.initial_turning_L.map_or_else(|| format!("{} m", opt(z.initial_turning_m, 0)), |l| format!("{l:.3} L")),
            opt(z.time_to_second_execute_s, 1)
        );
    }
    if let Some(t) = &m.turning {
        // In L when the ship length is known, else in metres.
        let len = |l: Option<f64>, m: Option<f64>| match l {
            Some(l) => format!("{l:.3} L"),
            None => format!("{} m", opt(m, 0)),
        };
        let _ = writeln!(
            s,
            "  turning {:+.0}° ({:?}): advance {}, transfer {}, tactical diameter {}; steady: diameter {}, V/V0 {}, drift {}°, rate {} °/s, outward heel {}°; max heel {}°",
            t.rudder_deg,
            t.side,
            len(t.advance_L, t.advance_m),
            len(t.transfer_L, t.transfer_m),
            len(t.tactical_diameter_L, t.tactical_diameter_m),
            len(t.steady_diameter_L, t.steady_diameter_m),
            opt(t.steady_speed_ratio, 3),
            opt(t.steady_drift_deg, 1),
            opt(t.steady_rate_degps, 3),
            opt(t.steady_heel_deg, 2),
            opt(t.max_heel_deg, 2)
        );
    }
    for p in &m.pullouts {
        let _ = writeln!(
            s,
            "  pull-out after the {:?} turn at {:.1} s: residual rate {:+.3} °/s ({:+.3} °/s in the turn's sense)",
            p.side, p.return_time_s, p.residual_rate_degps, p.residual_rate_in_turn_sense_degps
        );
    }
    if m.zigzag.is_none() && m.turning.is_none() && m.pullouts.is_empty() {
        let _ = writeln!(s, "  none (no rudder execute with a turn to 90° or a counter order)");
    }
    s
}

/// The files `compare --out DIR` writes.
fn out_files(c: &Comparison) -> Result<Vec<(String, Vec<u8>)>> {
    let mut files: Vec<(String, Vec<u8>)> =
        plot::comparison_plots(c).map_err(|e| anyhow!(e))?.into_iter().map(|(n, s)| (n, s.into_bytes())).collect();
    files.push(("comparison.json".into(), serde_json::to_string_pretty(c)?.into_bytes()));
    files.push(("measured.csv".into(), record_csv::measured_to_csv(&c.measured_record).into_bytes()));
    files.push(("simulated.csv".into(), record_csv::to_csv(&c.simulated_record).into_bytes()));
    Ok(files)
}

/// Writes every file into `dir` (created if missing); refuses, before writing anything, if one of
/// them exists and `force` is not given.
fn write_out(dir: &Path, files: &[(String, Vec<u8>)], force: bool) -> Result<Vec<PathBuf>> {
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    if !force {
        let existing: Vec<String> =
            files.iter().filter(|(n, _)| dir.join(n).exists()).map(|(n, _)| n.clone()).collect();
        if !existing.is_empty() {
            bail!("{}: {} already exist(s); not replacing (use --force)", dir.display(), existing.join(", "));
        }
    }
    let mut written = Vec::new();
    for (name, bytes) in files {
        let p = dir.join(name);
        write_atomic(&p, bytes, force).with_context(|| format!("cannot write {}", p.display()))?;
        written.push(p);
    }
    Ok(written)
}

pub fn compare_main(args: CompareArgs) -> Result<ExitCode> {
    let ship = load_ship(&args.ship, &args.ship_args)?;
    let spec = args.format.clone().unwrap_or_else(|| detect_format(&args.measured).to_string());
    let format = resolve_format(&spec, &args.map)?;
    let m = import(&args.measured, &format, &ShipLimits::of(&ship)).map_err(|e| anyhow!(e))?;
    super::discover_cmd::ship_of_run(&ship, &args.measured, &m)?;
    crate::data::compare::check_run_speed(&ship, &m).map_err(|e| anyhow!("{}: {e}", args.measured.display()))?;
    let c = compare(&ship, &m).map_err(|e| anyhow!("{}: {e}", args.ship.display()))?;
    let written = match &args.out {
        Some(dir) => write_out(dir, &out_files(&c)?, args.force)?,
        None => Vec::new(),
    };
    if args.json {
        outln!("{}", serde_json::to_string_pretty(&c)?)?;
    } else {
        out!("{}", compare_text(&c))?;
        for p in &written {
            outln!("wrote {}", p.display())?;
        }
    }
    Ok(ExitCode::SUCCESS)
}

fn compare_text(c: &Comparison) -> String {
    let mut s = String::new();
    let m = &c.measured;
    let _ = writeln!(s, "{} (format {}) replayed with {}", m.file, m.format, c.ship);
    let r = &c.replay;
    let _ = writeln!(
        s,
        "replay: measured rudder and rpm open loop, {:.1} s at Δt {} s, from u {:.3} m/s, v {:+.3} m/s, r {:+.4} °/s, ψ {:.2}°, φ {:+.2}°, δ {:+.2}°, {:.1} rpm; ended: {} at {:.1} s{}",
        r.duration_s,
        round_sig(r.dt_s, 6),
        r.initial_u_mps,
        r.initial_v_mps,
        r.initial_r_degps,
        r.initial_psi_deg,
        r.initial_phi_deg,
        r.initial_rudder_deg,
        r.initial_rpm,
        r.end_reason,
        r.end_t_s,
        if r.end_message.is_empty() { String::new() } else { format!(" ({})", r.end_message) }
    );
    for rp in &m.repairs {
        let _ = writeln!(s, "  repair: {}", rp.detail);
    }
    let _ = writeln!(s, "simulation − measurement:");
    let _ = writeln!(
        s,
        "  {:<10} {:>6} {:>11} {:>11} {:>11} {:>9} {:>11}",
        "channel", "unit", "RMS", "bias", "max |err|", "at [s]", "start floor"
    );
    for ch in &c.channels {
        let floor = ch.start_floor.map_or("—".to_string(), |f| format!("{f:.4}"));
        let _ = writeln!(
            s,
            "  {:<10} {:>6} {:>11.4} {:>+11.4} {:>11.4} {:>9.1} {:>11}",
            ch.channel.key(),
            ch.unit,
            ch.rms,
            ch.bias,
            ch.max_abs,
            ch.t_max_s,
            floor
        );
    }
    if let Some(sv) = r.initial_v_sigma_mps {
        let _ = writeln!(
            s,
            "  start floor: the RMS error the start's sway velocity alone gives (v {:+.3} ± {sv:.3} m/s, fitted from the \
             first {} L of positions): errors of that size say nothing about the model",
            r.initial_v_mps,
            crate::data::compare::INITIAL_FIT_L
        );
    }
    if let Some(d) = c.drift_against_rate.filter(|d| d.explains_much() && d.is_constant(c.measured_record.lpp_m)) {
        let _ = writeln!(
            s,
            "  drift against r/U: the error is a constant {:+.3}° (RMS {:.3}° → {:.3}°), not a slope in r/U: a bias of the drift itself",
            d.constant_deg, d.rms_deg, d.rms_after_deg,
        );
    } else if let Some(d) = c.drift_against_rate.filter(|d| d.explains_much()) {
        let place = if d.reference_x_m >= 0.0 { "forward of" } else { "aft of" };
        let _ = writeln!(
            s,
            "  drift against r/U: the error is {:+.3}° + r/U × {:+.1} m (RMS {:.3}° → {:.3}°): the slope a position \
             reference {:.1} m {place} midship would leave, or a sway force error ∝ r (which would also move the heading)",
            d.constant_deg,
            d.reference_x_m,
            d.rms_deg,
            d.rms_after_deg,
            d.reference_x_m.abs(),
        );
    }
    let _ = writeln!(s, "where they disagree most (windows of L/U0 = {:.1} s):", c.window_s);
    for w in &c.windows {
        let rms: Vec<String> = w.rms.iter().map(|(q, v)| format!("{} {:.3}", q.key(), v)).collect();
        let _ = writeln!(
            s,
            "  {:>8.1}–{:<8.1} s  {:<13} ({:.0} %)  score {:.2}, worst {}; RMS {}",
            w.t_start_s,
            w.t_end_s,
            w.regime.label(),
            100.0 * w.regime_share,
            w.score,
            w.worst_channel.key(),
            rms.join(", ")
        );
    }
    let _ = writeln!(s, "measures (same functions, same rudder orders):");
    let _ =
        writeln!(s, "  {:<34} {:>6} {:>10} {:>10} {:>10}", "measure", "unit", "measured", "simulated", "sim − meas");
    for p in &c.measures {
        let _ = writeln!(
            s,
            "  {:<34} {:>6} {:>10} {:>10} {:>10}{}",
            p.measure,
            p.unit,
            opt(p.measured, 3),
            opt(p.simulated, 3),
            p.difference.map_or("—".into(), |d| format!("{d:+.3}")),
            p.note.as_ref().map(|n| format!("  ({n})")).unwrap_or_default()
        );
    }
    s.push_str(&orders_text(&c.orders));
    s
}

/// `x` to `digits` significant digits, for printing a step read off a file's time column
/// (0.09999999999999432 s is 0.1 s).
fn round_sig(x: f64, digits: i32) -> f64 {
    if x == 0.0 || !x.is_finite() {
        return x;
    }
    let scale = 10f64.powi(digits - 1 - x.abs().log10().floor() as i32);
    (x * scale).round() / scale
}
