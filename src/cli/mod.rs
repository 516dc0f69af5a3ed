//! The command-line shell: parses arguments, loads files, calls the core, prints.

pub mod ship_report;

use crate::model::Ship;
use crate::units::kn_to_mps;
use anyhow::{anyhow, bail, Result};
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
}

/// Entry point of the binary: errors are printed to stderr with exit code 2.
pub fn main() -> ExitCode {
    let cli = Cli::parse();
    match dispatch(cli) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("helmsman: {e:#}");
            ExitCode::from(2)
        }
    }
}

fn dispatch(cli: Cli) -> Result<ExitCode> {
    match cli.command {
        None => bail!("no command given; see `helmsman --help`"),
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
    pairs
        .iter()
        .map(|p| {
            p.split_once('=')
                .map(|(k, v)| (k.trim().to_string(), v.trim().to_string()))
                .filter(|(k, _)| !k.is_empty())
                .ok_or_else(|| anyhow!("{flag} {p}: expected KEY=VALUE"))
        })
        .collect()
}

/// Loads and validates a ship file with the `--set` overrides.
pub fn load_ship(path: &Path, args: &ShipArgs) -> Result<Ship> {
    let overrides = parse_pairs("--set", &args.set)?;
    Ship::load(path, &overrides).map_err(|e| anyhow!(e))
}
