//! The full discovery test protocol of DISCOVERY.md (both ships, both sizes, five seeds, null,
//! pair, out-of-library and thesis cases), writing a JSON report with the pass rates:
//!
//!     cargo run --release --example discover_protocol -- --out report.json [--seeds 5] [--only TEXT]
//!
//! Budgets are counts and seeds; cases run in parallel, results are kept in a fixed order.

use helmsman::discover::protocol::{cases, pooled_coverage, rate_means, rates, run_case, thesis_case};
use rayon::prelude::*;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let get = |flag: &str| args.iter().position(|a| a == flag).and_then(|i| args.get(i + 1)).cloned();
    let out = get("--out").unwrap_or_else(|| "discover_protocol.json".into());
    let seeds: u64 = get("--seeds").and_then(|s| s.parse().ok()).unwrap_or(5);
    let root = env!("CARGO_MANIFEST_DIR");
    let mut all = Vec::new();
    for ship in ["ships/otello_ballast.toml", "ships/kvlcc2_model.toml"] {
        all.extend(cases(&format!("{root}/{ship}")).unwrap_or_else(|e| panic!("{e}")));
    }
    // Wind on a second ship with windage.
    all.extend(
        cases(&format!("{root}/ships/aida_ballast.toml"))
            .unwrap_or_else(|e| panic!("{e}"))
            .into_iter()
            .filter(|c| c.label == "wind"),
    );
    all.push(thesis_case(&format!("{root}/ships/otello_ballast.toml")));
    // `--only TEXT`: the cases whose ship, label or size contains TEXT (to look at one case).
    if let Some(only) = get("--only") {
        all.retain(|c| format!("{} {} {}", c.ship_file, c.label, c.size).contains(&only));
    }
    let jobs: Vec<(usize, u64)> = (0..all.len()).flat_map(|i| (1..=seeds).map(move |s| (i, s))).collect();
    eprintln!("{} cases × {seeds} seeds = {} discoveries", all.len(), jobs.len());
    let results: Vec<serde_json::Value> = jobs.par_iter().map(|&(i, s)| run_case(&all[i], s, true)).collect();
    let rates = rates(&results);
    let report = serde_json::json!({
        "seeds": seeds,
        "rate_means": rate_means(&rates),
        "rates": rates,
        "interval_coverage_pooled": pooled_coverage(&results),
        "results": results,
    });
    std::fs::write(&out, serde_json::to_string_pretty(&report).expect("json")).unwrap_or_else(|e| panic!("{out}: {e}"));
    eprintln!("report written to {out}");
}
