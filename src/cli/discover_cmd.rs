//! `helmsman synth`, `helmsman discover` and `helmsman calibrate` (DISCOVERY.md, issue 6).

use super::run_cmd::{RunSettings, read_script, run_script};
use super::{ShipArgs, load_ship, parse_pairs};
use crate::discover::synth::{self, NoiseLevel};
use crate::io::atomic::write_atomic;
use anyhow::{Context as _, Result, anyhow};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// `helmsman synth --ship FILE --script FILE [--param K=V]... [--set K=V]... [--speed KN]
/// [--noise none|nominal|high] [--seed N] --out FILE.csv`
#[derive(clap::Args, Debug)]
pub struct SynthArgs {
    /// Ship file (TOML); switch effects on with --set, e.g. --set effects.wind.speed_mps=12
    #[arg(long)]
    pub ship: PathBuf,
    /// Rhai script: a file, or a standard script (zigzag.rhai, turning.rhai, ...)
    #[arg(long)]
    pub script: PathBuf,
    #[command(flatten)]
    pub settings: RunSettings,
    #[command(flatten)]
    pub ship_args: ShipArgs,
    /// Sensor noise: none, nominal (DISCOVERY.md's standard deviations) or high (3×)
    #[arg(long, default_value = "nominal")]
    pub noise: String,
    /// Seed of the noise
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Output CSV (t_s,x_m,y_m,heading_deg,roll_deg,rudder_deg,rpm,yaw_rate_degps,roll_rate_degps)
    #[arg(long)]
    pub out: PathBuf,
    /// Replace an existing --out file
    #[arg(long)]
    pub force: bool,
}

pub fn synth_main(a: SynthArgs) -> Result<ExitCode> {
    let level = NoiseLevel::parse(&a.noise).map_err(|e| anyhow!(e))?;
    let ship = load_ship(&a.ship, &a.ship_args)?;
    let (name, source) = read_script(&a.script)?;
    let params = parse_pairs("--param", &a.settings.param)?;
    let rec = run_script(&ship, &name, &source, &a.settings, &params)?;
    if rec.end.reason == crate::sim::EndReason::ScriptError {
        return Err(anyhow!("{}", rec.end.message));
    }
    let data = synth::synthesize(&rec, level, a.seed);
    let mut comment = vec![synth::ship_comment(&ship.name, ship.l)];
    comment.push(format!(
        "script = \"{name}\", params = [{}], set = [{}], noise = {}, seed = {}, end = {} at {:.1} s",
        params.iter().map(|(k, v)| format!("{k}={v}")).collect::<Vec<_>>().join(" "),
        a.ship_args.set.join(" "),
        a.noise,
        a.seed,
        rec.end.reason.as_str(),
        rec.end.t_s
    ));
    let text = synth::to_csv(&comment, &data.noisy);
    write_atomic(&a.out, text.as_bytes(), a.force).with_context(|| format!("writing {}", a.out.display()))?;
    outln!("{} samples ({:.1} s) written to {}", data.noisy.len(), rec.end.t_s, a.out.display())?;
    Ok(ExitCode::SUCCESS)
}

/// `helmsman discover --ship FILE --measured FILE [--measured FILE]... [--format F]
/// [--holdout FILE]... [--effects NAME,...] [--set K=V]... [--seed N] [--out NEW_SHIP.toml]
/// [--report DIR] [--json]`
#[derive(clap::Args, Debug)]
pub struct DiscoverArgs {
    /// Ship file (TOML): the baseline model
    #[arg(long)]
    pub ship: PathBuf,
    /// Measured run used in the fit (repeatable)
    #[arg(long, required = true)]
    pub measured: Vec<PathBuf>,
    /// Data format of the measured files (default: `marin` for a file whose first line starts
    /// with "MARIN", else `csv`)
    #[arg(long)]
    pub format: Option<String>,
    /// Measured run held out of the fit, for validation (repeatable)
    #[arg(long)]
    pub holdout: Vec<PathBuf>,
    /// Restrict the library: effect keys of MODEL.md §10 or hull.corrections.NAME, comma-separated
    #[arg(long, value_delimiter = ',')]
    pub effects: Option<Vec<String>>,
    #[command(flatten)]
    pub ship_args: ShipArgs,
    /// Seed of the bootstrap resamples and the noise propagation
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Refine the named effects by output error: at most N Levenberg–Marquardt iterations on
    /// the open-loop replays' heading and heel, kept only if significantly better (for clean
    /// data such as tank tests; on noisy trials it fits the rudder noise); 0 = off
    #[arg(long, value_name = "N", default_value_t = 0)]
    pub output_error: usize,
    /// Screen the effects that act on the heel alone (roll damping, roll lever) by output
    /// error on the replays' heel: at most N Levenberg–Marquardt iterations each; 0 turns the
    /// screen off
    #[arg(long, value_name = "N", default_value_t = crate::discover::Options::default().output_error_screen_iterations)]
    pub output_error_screen: usize,
    /// Where the inverse dynamics leave the sway or yaw equation unexplained, refit each
    /// steering effect alone on the replays' heading and yaw rate and report the one they favour,
    /// with its evidence and its held-out replays (never named): at most N Levenberg–Marquardt
    /// iterations each; 0 turns the screen off
    #[arg(long, value_name = "N", default_value_t = crate::discover::Options::default().steering_screen_iterations)]
    pub steering_screen: usize,
    /// Skip the second look for a steady bias (rudder offset, constant yaw moment) through a
    /// wider smoother, which runs when the selection names neither
    #[arg(long)]
    pub no_steady_look: bool,
    /// Let the selection go on where an equation's measured acceleration (a mass, added-mass or
    /// inertia error, outside the library) explains the residual as well as the best next effect
    #[arg(long)]
    pub no_inertia_rival: bool,
    /// Let the selection judge the residual with the smoother's own in it (by default the
    /// baseline's residual on its noise-free replays of the fit runs is taken off first)
    #[arg(long)]
    pub no_smoother_offset: bool,
    /// Write the ship with the named effects added (never the input file)
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Write plots (SVG) and the report (discovery.json) into DIR
    #[arg(long, value_name = "DIR")]
    pub report: Option<PathBuf>,
    /// Replace existing output files
    #[arg(long)]
    pub force: bool,
    /// Print the report as one JSON object
    #[arg(long)]
    pub json: bool,
}

/// Who a measured run is of: the ship its file names (a `synth` comment line, a MARIN title),
/// and whether its length is known (a `synth` header, or the format's `lpp_m`).
pub struct RunShip {
    pub name: Option<String>,
    pub length_known: bool,
}

/// The ship a measured file is of, after checking that its length, when the file gives one, is
/// `ship`'s (to 2 %): a run of another ship replays as nonsense (an Otello zig-zag on the 7 m
/// KVLCC2 model capsizes at once).
pub fn ship_of_run(ship: &crate::model::Ship, file: &Path, m: &crate::data::Measured) -> Result<RunShip> {
    let head =
        std::fs::read(file).map(|b| String::from_utf8_lossy(&b[..b.len().min(600)]).into_owned()).unwrap_or_default();
    let who = crate::data::synth_header::ship_named_in(&head).or_else(|| {
        m.title.as_ref().and_then(|t| ["KVLCC2", "KCS", "5415"].iter().find(|n| t.contains(*n)).map(|n| n.to_string()))
    });
    // The format's L (a MARIN record's) is checked by `compare` and `discover` themselves, after
    // the speed check that names a full-scale/model-scale mix-up.
    let length = crate::data::synth_header::lpp_named_in(&head);
    if let Some(l) = length
        && (l - ship.l).abs() > crate::data::compare::RUN_LENGTH_TOLERANCE * ship.l
    {
        anyhow::bail!(
            "{}: the run is of {} with L = {l} m, not of {} (L = {} m): runs of different ships cannot be replayed or discovered with one ship",
            file.display(),
            who.as_deref().unwrap_or("another ship"),
            ship.name,
            ship.l
        );
    }
    Ok(RunShip { name: who, length_known: length.or(m.lpp_m).is_some() })
}

/// Imports measured runs for `ship`, refusing files of another ship: by length where the file
/// gives one, by name among the runs whose length is unknown (two names of one ship, a `synth`
/// file's "KVLCC2 (MARIN free-running, full scale)" and the MARIN title's "KVLCC2", are not a
/// mix when the lengths agree).
pub fn import_runs(
    ship: &crate::model::Ship,
    files: &[PathBuf],
    format: Option<&str>,
) -> Result<Vec<crate::data::Measured>> {
    use crate::data::{Format, ShipLimits, import};
    let limits = ShipLimits::of(ship);
    let mut out = Vec::new();
    let mut named: Vec<(String, String)> = Vec::new();
    for f in files {
        let spec = format.map(str::to_string).unwrap_or_else(|| super::data_cmd::detect_format(f).to_string());
        let fmt = Format::resolve(&spec).map_err(|e| anyhow!(e))?;
        let m = import(f, &fmt, &limits).map_err(|e| anyhow!(e))?;
        let of = ship_of_run(ship, f, &m)?;
        if let (Some(w), false) = (of.name, of.length_known) {
            if let Some((g, first)) = named.iter().find(|(n, _)| *n != w) {
                anyhow::bail!(
                    "runs of different ships mixed: {} is of {w}, but {first} is of {g}; discover one ship at a time",
                    f.display()
                );
            }
            named.push((w, f.display().to_string()));
        }
        crate::data::compare::check_run_speed(ship, &m).map_err(|e| anyhow!("{}: {e}", f.display()))?;
        out.push(m);
    }
    Ok(out)
}

pub fn discover_main(a: DiscoverArgs) -> Result<ExitCode> {
    use crate::discover::{Options, discover};
    let ship = load_ship(&a.ship, &a.ship_args)?;
    if let Some(out) = &a.out
        && out.canonicalize().ok().is_some_and(|o| a.ship.canonicalize().ok().is_some_and(|s| s == o))
    {
        anyhow::bail!(
            "--out {} is the input ship file; discovery never overwrites it — choose another name",
            out.display()
        );
    }
    // Refuse existing outputs before any work, so that nothing is half written: the ship file and
    // the report are written only after the discovery, and the report's file names depend on it.
    if !a.force {
        if let Some(out) = &a.out
            && out.exists()
        {
            anyhow::bail!("--out {} already exists; not replacing it (use --force)", out.display());
        }
        if let Some(dir) = &a.report
            && let Ok(mut entries) = std::fs::read_dir(dir)
            && let Some(Ok(first)) = entries.next()
        {
            anyhow::bail!(
                "--report {} already holds files ({} …); not writing into it (use --force, or an empty or new directory)",
                dir.display(),
                first.file_name().to_string_lossy()
            );
        }
    }
    let all: Vec<PathBuf> = a.measured.iter().chain(&a.holdout).cloned().collect();
    let runs = import_runs(&ship, &all, a.format.as_deref())?;
    let (fit, hold) = runs.split_at(a.measured.len());
    let opt = Options {
        effects: a.effects.clone(),
        seed: a.seed,
        output_error_iterations: a.output_error,
        output_error_screen_iterations: a.output_error_screen,
        steering_screen_iterations: a.steering_screen,
        steady_bias_look: !a.no_steady_look,
        inertia_rival: !a.no_inertia_rival,
        smoother_offset: !a.no_smoother_offset,
        ..Options::default()
    };
    let d = discover(&ship, fit, hold, &opt).map_err(|e| anyhow!(e))?;
    if let Some(out) = &a.out {
        let text = format!(
            "# {} with the effects named by `helmsman discover` from {}.\n# Named: {}\n{}",
            ship.name,
            a.measured.iter().map(|p| p.display().to_string()).collect::<Vec<_>>().join(", "),
            if d.named.is_empty() {
                "none".to_string()
            } else {
                d.named.iter().map(|n| n.sentence.clone()).collect::<Vec<_>>().join("; ")
            },
            super::changed_ship_text(&a.ship, &a.ship_args, &d.overrides)?
        );
        write_atomic(out, text.as_bytes(), a.force).with_context(|| format!("writing {}", out.display()))?;
    }
    if let Some(dir) = &a.report {
        crate::discover::report::write_report(dir, &ship, &d, fit, a.force)?;
    }
    if a.json {
        outln!("{}", serde_json::to_string_pretty(&d.report)?)?;
    } else {
        out!("{}", crate::discover::report::to_text(&d))?;
    }
    Ok(ExitCode::SUCCESS)
}

/// `helmsman calibrate --ship FILE --targets FILE.toml --free NAME[,NAME...] [--out NEW_SHIP.toml] [--json]`
#[derive(clap::Args, Debug)]
pub struct CalibrateArgs {
    /// Ship file (TOML)
    #[arg(long)]
    pub ship: PathBuf,
    /// Trial targets (TOML): manoeuvres, measures with trial values and tolerances, fit/validate
    #[arg(long)]
    pub targets: PathBuf,
    /// One to three free parameters by ship-file key, each once: correction factors
    /// hull.corrections.NAME or effects.rudder_lift.scale, effects.roll_lever.scale,
    /// effects.rudder_roll_lever.scale, effects.roll_damping.scale, effects.rudder_offset.deg,
    /// effects.yaw_moment.n0
    #[arg(long, value_delimiter = ',', required = true)]
    pub free: Vec<String>,
    #[command(flatten)]
    pub ship_args: ShipArgs,
    /// Write the calibrated ship (never the input file); checked before the fit
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Replace an existing --out file
    #[arg(long)]
    pub force: bool,
    /// Print the report (free parameters, misfits, every target before and after) as JSON
    #[arg(long)]
    pub json: bool,
}

pub fn calibrate_main(a: CalibrateArgs) -> Result<ExitCode> {
    use crate::discover::calibrate::{calibrate, load_targets};
    let ship = load_ship(&a.ship, &a.ship_args)?;
    if let Some(out) = &a.out
        && out.canonicalize().ok().is_some_and(|o| a.ship.canonicalize().ok().is_some_and(|s| s == o))
    {
        anyhow::bail!(
            "--out {} is the input ship file; calibrate never overwrites it — choose another name",
            out.display()
        );
    }
    // Refuse an existing output before the fit (as discover does): found only at the end, it
    // threw the fit away.
    if let Some(out) = &a.out
        && !a.force
        && out.exists()
    {
        anyhow::bail!("--out {} already exists; not replacing it (use --force)", out.display());
    }
    let targets = load_targets(&a.targets).map_err(|e| anyhow!(e))?;
    let c = calibrate(&ship, &targets, &a.free).map_err(|e| anyhow!(e))?;
    if let Some(out) = &a.out {
        let changes: Vec<String> = a.free.iter().zip(&c.values).map(|(k, v)| format!("{k} = {v:.4}")).collect();
        let settings: Vec<(String, String)> =
            a.free.iter().zip(&c.values).map(|(k, v)| (k.clone(), format!("{v}"))).collect();
        let text = format!(
            "# {} calibrated by `helmsman calibrate --targets {} --free {}`:\n# {}\n# (fit and validation closeness: run the same command with --json)\n{}",
            ship.name,
            a.targets.display(),
            a.free.join(","),
            changes.join(", "),
            super::changed_ship_text(&a.ship, &a.ship_args, &settings)?
        );
        write_atomic(out, text.as_bytes(), a.force).with_context(|| format!("writing {}", out.display()))?;
    }
    if a.json {
        outln!("{}", serde_json::to_string_pretty(&c.report)?)?;
    } else {
        let r = &c.report;
        outln!(
            "calibrate {}: misfit {:.3} → {:.3}",
            ship.name,
            r["misfit_before"].as_f64().unwrap_or(0.0),
            r["misfit_after"].as_f64().unwrap_or(0.0)
        )?;
        for f in r["free"].as_array().into_iter().flatten() {
            let bound = match (f["at_bound"].as_bool(), f["bounds"].as_array()) {
                (Some(true), Some(b)) => format!(
                    "  at its bound ({} … {}): the targets push it there",
                    b[0].as_f64().unwrap_or(f64::NAN),
                    b[1].as_f64().unwrap_or(f64::NAN)
                ),
                _ => String::new(),
            };
            outln!(
                "  {} {:.4} → {:.4}{bound}",
                f["name"].as_str().unwrap_or(""),
                f["before"].as_f64().unwrap_or(0.0),
                f["after"].as_f64().unwrap_or(0.0)
            )?;
        }
        for part in ["fit", "validation"] {
            let (mut within, mut all) = (0, 0);
            for m in r[part].as_array().into_iter().flatten() {
                for t in m["targets"].as_array().into_iter().flatten() {
                    let ok = t["within_tolerance"].as_bool().unwrap_or(false);
                    (within, all) = (within + usize::from(ok), all + 1);
                    outln!(
                        "  {part:<10} {:<14} {:<22} trial {:>7.3}  baseline {:>7}  calibrated {:>7}  (±{}) {}",
                        m["manoeuvre"].as_str().unwrap_or(""),
                        t["measure"].as_str().unwrap_or(""),
                        t["trial"].as_f64().unwrap_or(0.0),
                        t["baseline"].as_f64().map_or("—".into(), |v| format!("{v:.3}")),
                        t["calibrated"].as_f64().map_or("—".into(), |v| format!("{v:.3}")),
                        t["tolerance"],
                        if ok { "within" } else { "OUTSIDE" }
                    )?;
                }
            }
            outln!("  {part}: {within} of {all} targets within tolerance")?;
        }
        let w = r["plausibility_warnings"].as_array().map_or(0, |a| a.len());
        outln!(
            "  MODEL.md §7 plausibility warnings: {}",
            if w == 0 { "none".to_string() } else { r["plausibility_warnings"].to_string() }
        )?;
    }
    Ok(ExitCode::SUCCESS)
}
