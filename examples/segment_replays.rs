//! An experiment, not a feature: the replay evidence for a ship change when the replays are
//! restarted every SEGMENT_S seconds from the smoothed measured state (multiple shooting), instead
//! of one open-loop replay per run. An open-loop replay of a course-unstable ship is one slow
//! wander (the MARIN zig-zags: 2.5–3.3 effective samples), so its ΔBIC can hardly exceed 10
//! whatever the change; restarted segments are closer to independent.
//!
//!     cargo run --release --example segment_replays -- SHIP SEGMENT_S SETS RUN...
//!     cargo run --release --example segment_replays -- --case SHIP LABEL SIZE SEED SEGMENT_S SETS
//!     cargo run --release --example segment_replays -- ships/kvlcc2_marin.toml 60 \
//!         hull.corrections.y_v=1.1 ../shared/data/kvlcc2-marin/MARIN_FREE_KVLCC2_zz_10_m.dat
//!
//! SETS: `KEY=VALUE[,KEY=VALUE]...` applied to the ship for the changed replays, several such
//! changes separated by `;`. Runs in the MARIN format, or a protocol case's fit runs at a seed
//! (`--case`, as `examples/discover_case.rs` takes them). Prints, per run, the heading RMS of the
//! segments' replays with the ship and with the change, and over all runs the ΔBIC n_eff
//! ln(cost_ship/cost_changed) − ln n_eff of the heading errors scaled by the ship's RMS per run,
//! n_eff from the lag-1 autocorrelation of the errors thinned to one sample per two smoother
//! half-widths, within segments.
//!
//! What it showed on the MARIN zig-zags (sixteenth session, 60 s segments: 7 + 9 segments, 32
//! effective samples): no library change reaches ΔBIC 10 on the segments either. The best is Y'_r ×
//! 0.2–0.36 (ΔBIC 6.4–7.3, the inverse dynamics' choice: a local, short-horizon improvement), which
//! makes the whole-run replays far worse (`helmsman compare`'s heading RMS at × 0.36: zz_10 7.7° →
//! 16.8°, zz_20 3.3° → 12.8°, held-out tc_35 8.1° → 17.0°). Y'_v × 1.1, which improves every
//! whole-run replay (7.7° → 7.3°, 3.3° → 2.6°, held out 8.1° → 6.6°), makes the segments worse
//! (ΔBIC −6.7): its gain is in the long wander, not in the ship's response. Rudder offset 0.4°:
//! −0.4; rudder lift × 1.1: 4.1; N'_r × 0.9: 3.0. What is local and what is global disagree: a
//! misfit of the model's form, not a missing library effect.
//!
//! On the protocol's Otello roll coupling (`--case ships/otello_ballast.toml roll_coupling large 1
//! 60 'effects.roll_coupling.n_phi=0.02'`) the truth's n_φ = 0.02 gives ΔBIC −3.5 on 60 s segments
//! and 1.8 on 200 s ones, no better than N'_r, N'_v or rudder lift changed by 3 %: the effect is a
//! slow accumulation over the steady turn, which restarting the replays takes away with the rudder
//! noise's wander. Multiple shooting does not make it nameable either.

use helmsman::data::Measured;
use helmsman::data::compare::{Quantity, compare};
use helmsman::data::import::{Format, ShipLimits, import};
use helmsman::discover::analysis;
use helmsman::discover::estimate::{default_half_width, estimate, smoothed_measured, trimmed};
use helmsman::discover::protocol::{case_runs, find_case};
use helmsman::model::Ship;
use std::path::Path;

/// The first `n` samples of `m`.
fn truncated(m: &Measured, n: usize) -> Measured {
    let mut out = m.clone();
    let o = &mut out.traces;
    for v in [
        &mut o.t,
        &mut o.x,
        &mut o.y,
        &mut o.psi,
        &mut o.phi,
        &mut o.delta,
        &mut o.n,
        &mut o.u,
        &mut o.v,
        &mut o.r,
        &mut o.p,
    ] {
        v.truncate(n);
    }
    if let Some(d) = o.delta_order.as_mut() {
        d.truncate(n);
    }
    if let Some((a, b)) = o.wind.as_mut() {
        a.truncate(n);
        b.truncate(n);
    }
    out.rows = o.t.len();
    out
}

/// Heading errors [deg] of each segment's replay with `ship`.
fn segment_errors(ship: &Ship, segments: &[Measured]) -> Vec<Vec<f64>> {
    let k = Quantity::ALL.iter().position(|q| *q == Quantity::Heading).unwrap();
    segments
        .iter()
        .map(|s| compare(ship, s).map(|c| c.aligned.error[k].clone()).unwrap_or_else(|e| panic!("{e}")))
        .collect()
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let (ship_path, base_overrides, ship, runs, segment_s, sets) = match args.as_slice() {
        [flag, ship_path, label, size, seed, segment_s, sets] if flag == "--case" => {
            let case = find_case(ship_path, label, size).unwrap_or_else(|e| panic!("{e}"));
            let runs = case_runs(&case, seed.parse().expect("SEED is a number")).unwrap_or_else(|e| panic!("{e}"));
            (ship_path.clone(), case.base.clone(), runs.base, runs.fit, segment_s, sets)
        }
        [ship_path, segment_s, sets, files @ ..] => {
            let ship = Ship::load(Path::new(ship_path), &[]).unwrap_or_else(|e| panic!("{e}"));
            let limits = ShipLimits::of(&ship);
            let runs = files
                .iter()
                .map(|f| import(Path::new(f), &Format::marin(), &limits).unwrap_or_else(|e| panic!("{e}")))
                .collect();
            (ship_path.clone(), Vec::new(), ship, runs, segment_s, sets)
        }
        _ => {
            eprintln!(
                "usage: segment_replays SHIP SEGMENT_S SETS RUN...\n       segment_replays --case SHIP LABEL SIZE SEED SEGMENT_S SETS"
            );
            std::process::exit(2);
        }
    };
    let segment_s: f64 = segment_s.parse().expect("SEGMENT_S is a number");
    for set in sets.split(';') {
        let mut overrides = base_overrides.clone();
        overrides.extend(set.split(',').map(|kv| {
            let (k, v) = kv.split_once('=').expect("KEY=VALUE");
            (k.to_string(), v.to_string())
        }));
        let changed = Ship::load(Path::new(&ship_path), &overrides).unwrap_or_else(|e| panic!("{e}"));
        println!("{set}: {}", evidence(&ship, &changed, &runs, segment_s));
    }
}

/// The segments' replay evidence for `changed` against `ship` on `runs`.
fn evidence(ship: &Ship, changed: &Ship, runs: &[Measured], segment_s: f64) -> String {
    let (mut cost0, mut cost1, mut num, mut den, mut kept) = (0.0, 0.0, 0.0, 0.0, 0usize);
    let mut per_run = Vec::new();
    for m in runs {
        let u0 = m.traces.u[0].hypot(m.traces.v[0]);
        let h = default_half_width(ship, u0);
        let sm = smoothed_measured(m, &estimate(ship, m, h));
        let dt = (m.traces.t[m.traces.len() - 1] - m.traces.t[0]) / (m.traces.len() - 1) as f64;
        let per_segment = (segment_s / dt).round() as usize;
        let thin = ((2.0 * h / dt).round() as usize).max(1);
        let end = m.traces.t[m.traces.len() - 1] - h;
        let mut segments = Vec::new();
        let mut t0 = h;
        while t0 + segment_s <= end {
            segments.push(truncated(&trimmed(&sm, t0), per_segment));
            t0 += segment_s;
        }
        let (e0, e1) = (segment_errors(ship, &segments), segment_errors(changed, &segments));
        let rms = |e: &[Vec<f64>]| {
            let (s, n) = e.iter().flatten().fold((0.0, 0usize), |(s, n), v| (s + v * v, n + 1));
            (s / n.max(1) as f64).sqrt()
        };
        let scale = rms(&e0).max(1e-9);
        per_run.push(format!("{}×{:.3}°→{:.3}°", segments.len(), rms(&e0), rms(&e1)));
        for (a, b) in e0.iter().zip(&e1) {
            cost0 += a.iter().map(|v| (v / scale).powi(2)).sum::<f64>();
            cost1 += b.iter().map(|v| (v / scale).powi(2)).sum::<f64>();
            let thinned: Vec<f64> = a.iter().step_by(thin).map(|v| v / scale).collect();
            num += thinned.windows(2).map(|w| w[0] * w[1]).sum::<f64>();
            den += thinned.iter().map(|v| v * v).sum::<f64>();
            kept += thinned.len();
        }
    }
    let rho = (num / den.max(1e-300)).clamp(0.0, 0.999);
    let n_eff = analysis::n_eff(kept, rho);
    let delta_bic = analysis::delta_bic(n_eff, cost0, cost1, 1);
    format!(
        "{} | cost {cost0:.1} → {cost1:.1}, lag-1 {rho:.3}, n_eff {n_eff:.1}, ΔBIC {delta_bic:.1}",
        per_run.join(" ")
    )
}
