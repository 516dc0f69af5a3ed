//! A second look for a steady bias, through a wider smoother.
//!
//! A rudder offset or a constant yaw moment changes the forces by about the same amount all
//! along a run, so its fingerprint is the same seen through any smoother; the noise of the
//! accelerations the smoother gives falls steeply with its half-width (about as h^−2.5 for the
//! yaw acceleration of a local cubic: the variance of a local-polynomial estimate of the ν-th
//! derivative goes as 1/(n h^(2ν+1)) for n samples at a fixed rate; Fan and Gijbels, *Local
//! Polynomial Modelling and Its Applications*, 1996, §3.2). The selection's half-width is a
//! compromise set by the fast effects (a steering delay, the rudder lift), whose fingerprints a
//! wider smoother distorts: at 0.7 L/U0 instead of 0.5 for every effect, the protocol named a
//! steering delay that was not there in 145 of 255 runs (seventh session; `named` fell from 0.79
//! to 0.33).
//! So the steady biases get a second look at [`HALF_WIDTH_FACTOR`] times the half-width, with
//! the effects already named held at their values. One is named when its ΔBIC and its
//! stability inclusion (its confusion set's, as in the selection) pass the selection's own
//! thresholds; its value is the one fitted there. The resamples choose among the whole library,
//! not just the steady biases: otherwise a steady bias takes what another effect leaves. On the
//! Otello's N'_v × 1.1 (seed 2) the selection finds N'_v but cannot keep it (set inclusion
//! 0.74); a rudder offset restricted to the steady biases was then named at 0.49° with
//! inclusion 1.0, and against the whole library its inclusion is 0.
//!
//! Where it matters: runs without a yaw-rate record, whose r and ṙ come from the heading. There
//! the KVLCC2 model's 0.5° rudder offset (the protocol's small size) has a first-step ΔBIC of 6.9
//! at 0.5 L/U0 and 25.7 at 0.7 L/U0 (seed 1). With the recorded yaw rate (sixteenth session) the
//! selection finds it itself, at ΔBIC about 110, and the look has nothing left to do in the
//! protocol (test `small_rudder_offset_is_found_by_the_steady_bias_look`).
//!
//! Measured and not adopted: the same look for the steering delay. The wider smoother's residual
//! was taken less the fitted ship's own noise-free replays seen through that smoother, which
//! removes the smoother's own delay. That removed the spurious delay (ΔBIC −7.1 on the KVLCC2
//! null case, −7.0 on the Otello's 12 m/s wind). It also removed the KVLCC2's real 0.1 s delay
//! (the small size): ΔBIC −5.8, 1.1 and −6.1 in seeds 1, 3 and 4. So the ΔBIC of 21–41 that the
//! uncorrected wider look gave that delay was mostly the smoother's own.

use super::analysis::{self, DELTA_BIC_MIN, INCLUSION_MIN, Problem};
use super::estimate::{Estimate, estimate};
use super::library::{Candidate, Propulsion};
use super::rng::Rng;
use super::{Context, Current, Options, check_run, noise_sigma};
use crate::data::Measured;
use crate::model::Ship;
use serde_json::{Value, json};

/// The effects looked at: biases that are steady along a run.
pub const STEADY_BIASES: [&str; 2] = ["rudder_offset", "yaw_moment"];

/// The look's smoother half-width over the selection's. Not a knife edge: with 1.6 every case
/// of the protocol passes and fails as with 1.4 (seventh session).
pub const HALF_WIDTH_FACTOR: f64 = 1.4;

/// A steady bias the look names.
#[derive(Debug, Clone)]
pub struct Found {
    /// Index of the candidate.
    pub effect: usize,
    /// Its values, fitted through the wider smoother with the named effects held.
    pub values: Vec<f64>,
    pub delta_bic: f64,
    /// Inclusion of its confusion set over the look's resamples.
    pub inclusion: f64,
}

/// What the look sees on the fit runs, from `ship` (the baseline with the `kept` effects at
/// `vals`); the selection's smoother half-width is `h`. `set_members[i]` are the members of
/// candidate `i`'s confusion set (indices into `cands`). Returns what it names, if anything,
/// and its report.
pub fn look(
    base: &Ship,
    prop: Propulsion,
    ship: &Ship,
    fit: &[Measured],
    h: f64,
    opt: &Options,
    cands: &[Candidate],
    kept: &[usize],
    vals: &[Vec<f64>],
    set_members: &[Vec<usize>],
) -> (Option<Found>, Value) {
    let steady: Vec<usize> = (0..cands.len()).filter(|&i| STEADY_BIASES.contains(&cands[i].key.as_str())).collect();
    if steady.is_empty() || kept.iter().any(|i| steady.contains(i)) {
        return (None, Value::Null);
    }
    let hw = HALF_WIDTH_FACTOR * h;
    if let Some(e) = fit.iter().find_map(|m| check_run(base, m, hw).err()) {
        return (None, json!({"half_width_s": hw, "skipped": e}));
    }
    let ests: Vec<Estimate> = fit.iter().map(|m| estimate(base, m, hw)).collect();
    let sigma = noise_sigma(base, prop, fit, &ests, hw, opt.noise_replicates, opt.seed).sigma;
    let pb = Problem { ests: &ests, prop, sigma };
    let starts = pb.run_starts();
    let rows: Vec<usize> = (0..pb.samples()).collect();

    // The named effects, the steady biases and the rest of the library, in that order.
    let rest: Vec<usize> = (0..cands.len()).filter(|i| !kept.contains(i) && !steady.contains(i)).collect();
    let sub: Vec<usize> = kept.iter().chain(&steady).chain(&rest).copied().collect();
    let sub_cands: Vec<Candidate> = sub.iter().map(|&i| cands[i].clone()).collect();
    let sub_vals: Vec<Vec<f64>> = sub.iter().map(|&i| vals[i].clone()).collect();
    let z = pb.whitened(ship);
    if !z.iter().all(|v| v.is_finite()) {
        return (None, Value::Null);
    }
    let g = analysis::fingerprints(&pb, ship, &sub_cands, &sub_vals, &z);

    // One forward step: each steady bias added to the named effects' columns.
    let cols_kept: Vec<&Vec<f64>> = (0..kept.len()).flat_map(|k| g[k].iter()).collect();
    let (_, rss_kept, _) = analysis::lstsq(&cols_kept, &z, &rows);
    let mut best: Option<(usize, f64)> = None;
    let mut candidates = Vec::new();
    for k in kept.len()..kept.len() + steady.len() {
        let cols: Vec<&Vec<f64>> = cols_kept.iter().copied().chain(g[k].iter()).collect();
        let d = analysis::step_delta_bic(&cols, &z, &rows, &starts, rss_kept, g[k].len()).0;
        candidates.push(json!({"effect": sub_cands[k].key, "delta_bic": d}));
        if d.is_finite() && best.is_none_or(|b| d > b.1) {
            best = Some((k, d));
        }
    }
    let mut report = json!({"half_width_s": hw, "delta_bic": candidates});
    let Some((k, d)) = best.filter(|b| b.1 > DELTA_BIC_MIN) else { return (None, report) };

    // Stability: the selection's block bootstrap, on the problem linearised at `ship` (the
    // baseline's residual reconstructed as z + G_kept (θ − θ_base)), greedy over the whole
    // library: a steady bias that only stands in for another effect (the N'_v that the
    // selection found but could not keep) loses the resamples to it.
    let mut z_lin = z.clone();
    for (kk, &i) in kept.iter().enumerate() {
        for (j, col) in g[kk].iter().enumerate() {
            let dv = vals[i][j] - cands[i].base[j];
            for (zz, gg) in z_lin.iter_mut().zip(col) {
                *zz += gg * dv;
            }
        }
    }
    let block = analysis::bootstrap_block(base, analysis::grid_step(&ests));
    let members: Vec<usize> =
        set_members[sub[k]].iter().filter_map(|m| sub.iter().position(|s| s == m)).chain([k]).collect();
    let allowed = vec![true; sub.len()];
    let mut hits = 0usize;
    for b in 0..opt.selection_resamples {
        let mut rng = Rng::stream(opt.seed, 7000 + b as u64);
        let resampled = analysis::block_resample(&starts, block, &mut rng);
        let (s, _, _) = analysis::greedy(&g, &z_lin, &resampled, &allowed, opt.max_effects);
        if s.iter().any(|i| members.contains(i)) {
            hits += 1;
        }
    }
    let inclusion = hits as f64 / opt.selection_resamples.max(1) as f64;
    report["inclusion"] = json!(inclusion);
    if inclusion < INCLUSION_MIN {
        return (None, report);
    }

    // Its value, fitted through the wide smoother with the named effects held.
    let c = &sub_cands[k];
    let (x, _, _) = analysis::lm_fit(&pb, ship, &[c], std::slice::from_ref(&sub_vals[k]), opt.lm_iterations);
    let values = x.into_iter().next().unwrap_or_default();
    report["values"] = json!(values);
    if c.at_bound(&values) {
        report["rejected_at_bound"] = json!(true);
        return (None, report);
    }
    report["named"] = json!(c.key);
    (Some(Found { effect: sub[k], values, delta_bic: d, inclusion }), report)
}

/// The look as a stage of [`super::discover`]: what it names joins the named set at the value
/// the look fitted (no iteration), and the residual and Jacobian are recomputed there for the
/// intervals. Returns the effect with its ΔBIC, and the look's report.
pub(super) fn add_to(ctx: &Context, cur: &mut Current) -> (Option<(usize, f64)>, Value) {
    let (found, report) = look(
        ctx.base,
        ctx.pb.prop,
        &cur.fit.ship,
        ctx.fit,
        ctx.h,
        ctx.opt,
        ctx.cands,
        &cur.kept,
        &cur.fit.vals,
        &ctx.set_members,
    );
    let Some(f) = found else { return (None, report) };
    cur.fit.vals[f.effect] = f.values;
    ctx.cands[f.effect].apply_in_place(&mut cur.fit.ship, ctx.base, &cur.fit.vals[f.effect]);
    cur.inclusion[f.effect] = f.inclusion;
    cur.set_inclusion[f.effect] = f.inclusion;
    cur.kept.push(f.effect);
    let (set, x0) = ctx.kept_set(cur);
    let (_, z, j) = analysis::lm_fit(&ctx.pb, ctx.base, &set, &x0, 0);
    (cur.fit.z, cur.fit.jac) = (z, j);
    (Some((f.effect, f.delta_bic)), report)
}
