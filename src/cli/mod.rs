//! The command-line shell: parses arguments, loads files, calls the core, prints.

pub mod data_cmd;
pub mod discover_cmd;
pub mod run_cmd;
pub mod ship_report;

use crate::model::Ship;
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

#[derive(Subcommand, Debug)]
pub enum Command {
    /// Print the validated ship with every derived quantity and the plausibility warnings.
    Ship {
        /// Ship file (TOML)
        file: PathBuf,
        /// Approach speed [kn] (default: the ship file's)
        #[arg(long)]
        speed: Option<f64>,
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
    let cli = Cli::parse();
    let workbench = match &cli.command {
        Some(Command::Tui(_)) => true,
        None => opens_the_workbench(),
        Some(_) => false,
    };
    if !workbench {
        restore_default_sigpipe();
    }
    match dispatch(cli) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("helmsman: {e:#}");
            ExitCode::from(2)
        }
    }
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
                println!("{}", serde_json::to_string_pretty(&report)?);
            } else {
                print!("{}", ship_report::to_text(&report));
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
    if let Some((n, text)) = embedded_ship(path) {
        return Ship::from_toml(n, text, &overrides).map_err(|e| anyhow!(e));
    }
    Ship::load(path, &overrides).map_err(|e| anyhow!(e))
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
