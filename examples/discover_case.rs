//! One case of the discovery protocol at one seed, printing the whole discovery report (the
//! candidates' ΔBIC, inclusions, checks) as JSON — to look inside a case the protocol fails:
//!
//!     cargo run --release --example discover_case -- SHIP LABEL SIZE SEED
//!     cargo run --release --example discover_case -- ships/otello_ballast.toml roll_coupling large 1
//!
//! An optional fifth argument sets the smoother half-width [s] instead of the default 0.5 L/U0
//! (how the seventh session compared half-widths).

use helmsman::discover::protocol::{case_ships, cases, standard_set, thesis_case};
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
    let case = if label == "thesis" {
        thesis_case(ship)
    } else {
        let all = cases(ship).unwrap_or_else(|e| {
            eprintln!("{e}");
            std::process::exit(2);
        });
        let labels: Vec<String> = all.iter().map(|c| format!("{} {}", c.label, c.size)).collect();
        all.into_iter().find(|c| &c.label == label && (c.size == size || c.size == "-")).unwrap_or_else(|| {
            eprintln!(
                "no case `{label} {size}` for {ship}; the cases are (LABEL SIZE): {}, thesis -",
                labels.join(", ")
            );
            std::process::exit(2);
        })
    };
    let (base, truth) = case_ships(&case).unwrap_or_else(|e| {
        eprintln!("{e}");
        std::process::exit(2);
    });
    let (fit, hold) = standard_set(&truth, &base, seed * 1000, case.turns).expect("the trials run");
    let d = discover(
        &base,
        &fit,
        &hold,
        &Options { seed, resimulate: false, half_width_s: half_width, ..Options::default() },
    )
    .expect("discovery");
    println!("{}", serde_json::to_string_pretty(&d.report).expect("json"));
}
