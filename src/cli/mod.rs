//! The command-line shell: parses arguments, loads files, calls the core, prints.

/// `print!` that returns the write's error (as [`StdoutError`]) instead of panicking on it.
macro_rules! out {
    ($($arg:tt)*) => {
        $crate::cli::write_stdout(format_args!($($arg)*))
    };
}

/// `println!` that returns the write's error (as [`StdoutError`]) instead of panicking on it.
macro_rules! outln {
    () => {
        $crate::cli::write_stdout(format_args!("\n"))
    };
    ($($arg:tt)*) => {
        $crate::cli::write_stdout(format_args!("{}\n", format_args!($($arg)*)))
    };
}

pub mod data_cmd;
pub mod discover_cmd;
pub mod run_cmd;
pub mod ship_report;

use crate::model::Ship;
use crate::model::ship::ShipError;
use crate::units::kn_to_mps;
use anyhow::{Context as _, Result, anyhow, bail};
use clap::{Parser, Subcommand};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

#[derive(Parser, Debug)]
#[command(name = "helmsman", version, about = "A terminal workbench for ship manoeuvring (4-DOF MMG / Kijima model)")]
pub struct Cli {
    #[command(subcommand)]
    pub command: Option<Command>,
}

/// `--set KEY=VALUE` overrides shared by every command that takes a ship.
#[derive(clap::Args, Debug, Clone, Default)]
pub struct ShipArgs {
    /// Override any ship-file field by its dotted TOML path (repeatable), e.g. effects.wind.speed_mps=7
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
}

#[allow(rustdoc::broken_intra_doc_links)] // clap help text: "[kn]" is a unit, not a link
#[derive(Subcommand, Debug)]
pub enum Command {
    /// Print the validated ship with every derived quantity and the plausibility warnings.
    Ship {
        /// Ship file (TOML)
        file: PathBuf,
        /// Approach speed [kn] (default: the ship file's)
        #[arg(long, allow_negative_numbers = true)]
        speed: Option<f64>,
        /// Print the report as JSON
        #[arg(long)]
        json: bool,
        #[command(flatten)]
        ship_args: ShipArgs,
    },
    /// The terminal workbench (also what `helmsman` without a command starts).
    Tui(crate::tui::TuiArgs),
    /// Run a manoeuvre script headless: summary, --json measures, --out record CSV.
    Run(run_cmd::RunArgs),
    /// The IMO standard manoeuvres and the MSC.137(76) criteria table.
    Imo(run_cmd::ImoArgs),
    /// A parameter study in parallel: --param NAME=FROM:TO:STEP.
    Sweep(run_cmd::SweepArgs),
    /// Import measured data: channels, repairs, and the measures the data show.
    Import(data_cmd::ImportArgs),
    /// Replay measured data with a ship and compare: errors, disagreement windows, measures, plots.
    Compare(data_cmd::CompareArgs),
    /// The truth generator: a simulated manoeuvre written as measured data, with sensor noise.
    Synth(discover_cmd::SynthArgs),
    /// Name the effects missing from a ship's model from measured runs, fit them, show the gap shrink.
    Discover(discover_cmd::DiscoverArgs),
    /// Fit at most three bounded named corrections so simulated measures match trial results.
    Calibrate(discover_cmd::CalibrateArgs),
}

/// Entry point of the binary: errors are printed to stderr with exit code 2.
pub fn main() -> ExitCode {
    // `imo`, `calibrate` and `discover` run scripts on rayon's workers.
    let _ = rayon::ThreadPoolBuilder::new().stack_size(crate::script::limits::SCRIPT_STACK_BYTES).build_global();
    let cli = Cli::parse();
    let workbench = match &cli.command {
        Some(Command::Tui(_)) => true,
        None => opens_the_workbench(),
        Some(_) => false,
    };
    if !workbench {
        restore_default_sigpipe();
    }
    // What is still buffered goes out before the exit, so that its error is reported too.
    match dispatch(cli).and_then(|code| flush_stdout().map(|()| code)) {
        Ok(code) => code,
        Err(e) => match e.downcast_ref::<StdoutError>() {
            // The reader has gone (SIGPIPE ignored by whoever started us): end quietly, as the
            // default SIGPIPE action would.
            Some(StdoutError(io)) if io.kind() == std::io::ErrorKind::BrokenPipe => ExitCode::from(141),
            // A full disk or a closed descriptor: one line, not the command's context around it.
            Some(s) => {
                eprintln!("helmsman: {s}");
                ExitCode::from(2)
            }
            None => {
                eprintln!("helmsman: {e:#}");
                ExitCode::from(2)
            }
        },
    }
}

/// A failed write to stdout (`helmsman run … > /dev/full`): `println!` would panic on it.
#[derive(Debug)]
pub struct StdoutError(pub std::io::Error);

impl std::fmt::Display for StdoutError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "writing stdout: {}", self.0)
    }
}

impl std::error::Error for StdoutError {}

/// Writes to stdout (what [`out!`] and [`outln!`] call), returning the error as [`StdoutError`].
pub fn write_stdout(args: std::fmt::Arguments<'_>) -> Result<()> {
    use std::io::Write;
    std::io::stdout().lock().write_fmt(args).map_err(|e| anyhow::Error::new(StdoutError(e)))
}

/// Flushes stdout (a last line without a newline is still buffered), returning its error.
fn flush_stdout() -> Result<()> {
    use std::io::Write;
    std::io::stdout().flush().map_err(|e| anyhow::Error::new(StdoutError(e)))
}

/// `helmsman` without a command opens the workbench on a terminal; in a pipe or a batch job it
/// runs the same default manoeuvre headless.
fn opens_the_workbench() -> bool {
    use std::io::IsTerminal;
    std::io::stdin().is_terminal() && std::io::stdout().is_terminal()
}

/// Rust ignores SIGPIPE, so printing into a closed pipe (`helmsman run ... | head`) is an error
/// that `println!` turns into a panic. A headless command should end quietly instead, as `cat`
/// does: put back the default action, which ends the process when the reader has gone. Not in
/// the workbench: its signal handling (SIGTERM, SIGHUP) writes to a self-pipe that may be
/// closed while it shuts down, and it prints to the terminal only.
fn restore_default_sigpipe() {
    #[cfg(unix)]
    // SAFETY: setting a signal's disposition to its default at start-up, before any other
    // thread exists, has no preconditions.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}

fn dispatch(cli: Cli) -> Result<ExitCode> {
    match cli.command {
        None => {
            if opens_the_workbench() {
                crate::tui::tui_main(crate::tui::TuiArgs::default())
            } else {
                // Not on a terminal (a pipe, a batch job): the same default manoeuvre, headless.
                default_run()
            }
        }
        Some(Command::Tui(a)) => crate::tui::tui_main(a),
        Some(Command::Run(a)) => run_cmd::run_main(a),
        Some(Command::Imo(a)) => run_cmd::imo_main(a),
        Some(Command::Sweep(a)) => run_cmd::sweep_main(a),
        Some(Command::Import(a)) => data_cmd::import_main(a),
        Some(Command::Compare(a)) => data_cmd::compare_main(a),
        Some(Command::Synth(a)) => discover_cmd::synth_main(a),
        Some(Command::Discover(a)) => discover_cmd::discover_main(a),
        Some(Command::Calibrate(a)) => discover_cmd::calibrate_main(a),
        Some(Command::Ship { file, speed, json, ship_args }) => {
            let ship = load_ship(&file, &ship_args)?;
            let report = ship_report::report(&ship, speed.map(kn_to_mps));
            if json {
                outln!("{}", serde_json::to_string_pretty(&report)?)?;
            } else {
                out!("{}", ship_report::to_text(&report))?;
            }
            Ok(if report.approach.error.is_some() { ExitCode::from(1) } else { ExitCode::SUCCESS })
        }
    }
}

/// Splits `KEY=VALUE` pairs.
pub fn parse_pairs(flag: &str, pairs: &[String]) -> Result<Vec<(String, String)>> {
    let mut out: Vec<(String, String)> = Vec::with_capacity(pairs.len());
    for p in pairs {
        let (k, v) = p
            .split_once('=')
            .map(|(k, v)| (k.trim().to_string(), v.trim().to_string()))
            .filter(|(k, _)| !k.is_empty())
            .ok_or_else(|| anyhow!("{flag} {p}: expected KEY=VALUE"))?;
        // Given twice, one of the two values would be dropped without a word.
        if let Some((_, first)) = out.iter().find(|(seen, _)| *seen == k) {
            bail!("{flag} {k} is given twice ({k}={first} and {k}={v}); give it once");
        }
        out.push((k, v));
    }
    Ok(out)
}

/// The ship files compiled into the binary, so helmsman runs from any directory.
pub const STANDARD_SHIPS: [(&str, &str); 7] = [
    ("otello_ballast.toml", include_str!("../../ships/otello_ballast.toml")),
    ("aida_ballast.toml", include_str!("../../ships/aida_ballast.toml")),
    ("aida_loaded.toml", include_str!("../../ships/aida_loaded.toml")),
    ("faust.toml", include_str!("../../ships/faust.toml")),
    ("esso_osaka.toml", include_str!("../../ships/esso_osaka.toml")),
    ("kvlcc2_model.toml", include_str!("../../ships/kvlcc2_model.toml")),
    ("kvlcc2_marin.toml", include_str!("../../ships/kvlcc2_marin.toml")),
];

/// The embedded default: the Otello in ballast.
pub const DEFAULT_SHIP: &str = "otello_ballast.toml";
/// The embedded default manoeuvre: a 10°/10° zig-zag.
pub const DEFAULT_SCRIPT: &str = "zigzag.rhai";

/// Loads and validates a ship file with the `--set` overrides: a file if it exists, else a ship
/// compiled into the binary of that file name.
pub fn load_ship(path: &Path, args: &ShipArgs) -> Result<Ship> {
    let overrides = parse_pairs("--set", &args.set)?;
    let embedded = embedded_ship(path);
    let load = |overrides: &[(String, String)]| match embedded {
        Some((n, text)) => Ship::from_toml(n, text, overrides),
        None => Ship::load(path, overrides),
    };
    load(&overrides).map_err(|e| {
        let text = ship_source_text(path).ok();
        anyhow!(blame_set(e, text.as_deref(), &overrides, load))
    })
}

/// A ship error after `--set` overrides, with the `--set KEY=VALUE` that caused it named (the
/// first whose addition makes the ship fail to load) and, for a field the override left missing
/// from its table, the field's dotted path: "missing field `kg_m`" did not say `roll.kg_m`, nor
/// that `--set roll.gm_m=2` had created the table without it.
fn blame_set(
    mut e: ShipError,
    text: Option<&str>,
    overrides: &[(String, String)],
    load: impl Fn(&[(String, String)]) -> Result<Ship, ShipError>,
) -> ShipError {
    // Named already, or no override to blame: the file alone fails.
    if overrides.is_empty() || e.message.contains("(set by --set ") || load(&[]).is_err() {
        return e;
    }
    let Some(k) = (1..=overrides.len()).find(|&k| load(&overrides[..k]).is_err()) else { return e };
    let (key, value) = &overrides[k - 1];
    if let Some(message) = e.message.strip_prefix("after --set: ") {
        e.message = message.to_string();
    }
    if e.field.is_empty()
        && let Some(missing) = e.message.strip_prefix("missing field `").and_then(|m| m.strip_suffix('`'))
        && let Some(table) = table_missing(text, &overrides[..k], key, missing)
    {
        e.field = format!("{table}.{missing}");
        e.message = format!("missing (the table `{table}` has no `{missing}`)");
    }
    e.message.push_str(&format!(" (after --set {key}={value})"));
    e
}

/// The table on the way to `key` (innermost first) that, with `overrides` applied to the ship
/// file `text`, lacks the field `missing`: where serde found it missing.
fn table_missing(text: Option<&str>, overrides: &[(String, String)], key: &str, missing: &str) -> Option<String> {
    let mut root: toml::Table = toml::from_str(text?).ok()?;
    for (k, v) in overrides {
        crate::model::ship::apply_override(&mut root, k, v).ok()?;
    }
    let parts: Vec<&str> = key.split('.').collect();
    (1..parts.len()).rev().map(|n| &parts[..n]).find_map(|path| {
        let mut t = &root;
        for p in path {
            t = t.get(*p)?.as_table()?;
        }
        (!t.contains_key(missing)).then(|| path.join("."))
    })
}

/// The embedded standard ship (name, text) that `path` names when no such file exists.
fn embedded_ship(path: &Path) -> Option<(&'static str, &'static str)> {
    if path.exists() {
        return None;
    }
    let name = path.file_name()?.to_string_lossy();
    STANDARD_SHIPS.iter().find(|(n, _)| *n == name).copied()
}

/// The text of the ship file `path` names (the file, or the embedded standard ship of that
/// name), for writing a changed copy that keeps its comments.
pub fn ship_source_text(path: &Path) -> Result<String> {
    match embedded_ship(path) {
        Some((_, text)) => Ok(text.to_string()),
        None => std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display())),
    }
}

/// The ship file `path` with the command's `--set` overrides and then `changes` written into its
/// own text (comments kept), checked to load as a ship.
pub fn changed_ship_text(path: &Path, args: &ShipArgs, changes: &[(String, String)]) -> Result<String> {
    let mut all = parse_pairs("--set", &args.set)?;
    all.extend_from_slice(changes);
    let text = crate::model::ship::edit_ship_text(&ship_source_text(path)?, &all)
        .map_err(|e| anyhow!("{}: {e}", path.display()))?;
    Ship::from_toml(&path.display().to_string(), &text, &[])
        .map_err(|e| anyhow!("the changed ship does not validate: {e}"))?;
    Ok(text)
}

/// `helmsman` without a command and without a terminal: the embedded default manoeuvre, headless.
fn default_run() -> Result<ExitCode> {
    run_cmd::run_main(run_cmd::RunArgs {
        ship: PathBuf::from(DEFAULT_SHIP),
        script: PathBuf::from(DEFAULT_SCRIPT),
        settings: Default::default(),
        ship_args: ShipArgs::default(),
        out: None,
        force: false,
        json: false,
    })
}
