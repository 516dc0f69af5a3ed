//! One case of the discovery protocol at one seed, printing the whole discovery report (the
//! candidates' ΔBIC, inclusions, checks) as JSON — to look inside a case the protocol fails:
//!
//!     cargo run --release --example discover_case -- SHIP LABEL SIZE SEED
//!     cargo run --release --example discover_case -- ships/otello_ballast.toml roll_coupling large 1
//!
//! An optional fifth argument sets the smoother half-width [s] instead of the default 0.5 L/U0
//! (how the seventh session compared half-widths).

use helmsman::discover::protocol::{case_runs, find_case};
use helmsman::discover::{Options, discover};

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let (ship, label, size, seed, half_width) = match args.as_slice() {
        [ship, label, size, seed] => (ship, label, size, seed, None),
        [ship, label, size, seed, h] => {
            (ship, label, size, seed, Some(h.parse::<f64>().expect("HALF_WIDTH_S is a number")))
        }
        _ => {
            eprintln!("usage: discover_case SHIP LABEL SIZE SEED [HALF_WIDTH_S]");
            std::process::exit(2);
        }
    };
    let seed: u64 = seed.parse().expect("SEED is a number");
    let runs = find_case(ship, label, size).and_then(|case| case_runs(&case, seed)).unwrap_or_else(|e| {
        eprintln!("{e}");
        std::process::exit(2);
    });
    let d = discover(
        &runs.base,
        &runs.fit,
        &runs.hold,
        &Options { seed, resimulate: false, half_width_s: half_width, ..Options::default() },
    )
    .expect("discovery");
    println!("{}", serde_json::to_string_pretty(&d.report).expect("json"));
}
