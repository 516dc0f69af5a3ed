//! The two output-error screens of [`super::discover`]: the heel screen, which may name a heel
//! effect the inverse dynamics cannot resolve, and the steering screen, which only reports what
//! the replays would take where the sway or yaw equation is left unexplained.

use super::analysis::{self, INCLUSION_MIN};
use super::guards::{baseline_clearance, steering_rms};
use super::library::{CHANNELS, Candidate};
use super::replay::floors_of;
use super::residual::residual_gap;
use super::{Context, Current, bias, channel_of, output_error, separating_manoeuvre};
use crate::data::Measured;
use crate::model::Ship;
use serde_json::{Map, Value, json};

/// What the heel screen did.
pub(super) struct HeelScreen {
    /// The effect it named, if any, with its replay ΔBIC.
    pub named: Vec<(usize, f64)>,
    /// The bias correction of the screened value.
    pub correction: Option<Value>,
    /// Each heel effect screened.
    pub effects: Vec<Value>,
    /// The equation left unexplained for which the screen did not run.
    pub skipped_for_unexplained: Option<&'static str>,
}

/// Output-error screen of the heel effects the inverse dynamics cannot resolve (see
/// [`output_error::HEEL_EFFECTS`]): each one not named is refitted on the replays from the ship
/// with what is named; the best one whose replay ΔBIC and inclusion pass the selection's
/// thresholds is named too. Its interval is the refinement's Gauss–Newton one on the
/// effective sample count (`Refinement::covariance_on_n_eff`).
///
/// Not when the inverse dynamics leave the sway or yaw equation unexplained: the replays then
/// miss the turn, and so the heel it drives, and a heel effect would be fitted to that miss
/// (the protocol's out-of-library roll-rate yaw moment on the Otello, seed 2, had roll damping
/// × 2.66 named, with the yaw equation's whitened RMS at 1.66; in the cases with a real heel
/// effect nothing is left unexplained).
pub(super) fn heel_screen(ctx: &Context, cur: &mut Current) -> HeelScreen {
    let (base, cands, opt) = (ctx.base, ctx.cands, ctx.opt);
    let mut out =
        HeelScreen { named: Vec::new(), correction: None, effects: Vec::new(), skipped_for_unexplained: None };
    if opt.output_error_screen_iterations == 0 || base.roll.is_none() {
        return out;
    }
    let thin = analysis::thinning(ctx.h, ctx.dt_grid);
    let rho = analysis::ar1(&cur.fit.z, &ctx.starts);
    // The sway and yaw equations (CHANNELS: X, Y, N, K).
    out.skipped_for_unexplained = [1, 2]
        .into_iter()
        .find(|&c| residual_gap(&channel_of(&cur.fit.z, c), rho, thin).is_some())
        .map(|c| CHANNELS[c]);
    if out.skipped_for_unexplained.is_some() {
        return out;
    }
    let mut best: Option<(usize, output_error::Screened)> = None;
    for (i, c) in cands.iter().enumerate() {
        if !output_error::HEEL_EFFECTS.contains(&c.key.as_str()) || cur.kept.contains(&i) {
            continue;
        }
        let Some(sc) = output_error::screen(
            &cur.fit.ship,
            c,
            &ctx.replay_runs,
            opt.output_error_screen_iterations,
            opt.selection_resamples,
            opt.seed,
        ) else {
            continue;
        };
        out.effects.push(json!({
            "effect": c.key,
            "values": sc.refinement.values[0],
            "delta_bic": sc.refinement.delta_bic(),
            "inclusion": sc.inclusion,
            "cost_before": sc.refinement.cost_before,
            "cost_after": sc.refinement.cost_after,
            "n_eff": sc.refinement.n_eff,
        }));
        let passes = sc.refinement.delta_bic() > analysis::DELTA_BIC_MIN && sc.inclusion >= INCLUSION_MIN;
        if passes && best.as_ref().is_none_or(|(_, b)| sc.refinement.delta_bic() > b.refinement.delta_bic()) {
            best = Some((i, sc));
        }
    }
    let Some((i, sc)) = best else { return out };
    let np = cands[i].params.len();
    let mut values = sc.refinement.values[0].clone();
    let cov = sc.refinement.covariance_on_n_eff();
    let mut half: Vec<Option<f64>> = (0..np).map(|j| output_error::half_width_95(cov.as_ref(), j)).collect();
    // The screen's estimator is biased on noisy runs, as the inverse dynamics' is: on the
    // fitted ship's own replays with fresh noise, screened from the same ship, the
    // Aida's roll damping comes out 0.07 above the value it was replayed with (12 m/s
    // wind, seed 5, where × 1.10 was named on a ship without it), the Otello's × 1.3
    // 0.045–0.057 above. The correction of `bias` is applied to the value the screen
    // names, its interval widened for the replicates' mean, and the interval rule judges
    // the corrected value.
    let mut clear = true;
    if opt.bias_correction && opt.bias_replicates > 0 {
        let replayed = cands[i].apply(&cur.fit.ship, &values);
        let iterations = opt.output_error_screen_iterations;
        let refitted = bias::simulated_runs(&replayed, base, ctx.fit).and_then(|sim| {
            bias::refit_mean(&sim, &ctx.noise_models, opt.bias_replicates, opt.seed, |runs| {
                let runs = floors_of(base, runs, ctx.h);
                output_error::screen(&cur.fit.ship, &cands[i], &runs, iterations, 0, opt.seed)
                    .map(|x| x.refinement.values)
            })
        });
        if let Some(r) = refitted {
            let fixed = bias::corrected(&values, &r[0], &cands[i].bounds());
            let widen = bias::interval_scale(opt.bias_replicates);
            half = half.iter().map(|w| w.map(|w| w * widen)).collect();
            clear = (0..np).any(|j| {
                let w = half[j].unwrap_or(0.0);
                baseline_clearance(fixed[j], ctx.base_vals[i][j], -w, w) > 1.0
            });
            out.correction = Some(json!({
                "effect": ctx.keys[i], "screened": values, "refitted_on_own_replays": r[0],
                "corrected": fixed, "replicates": opt.bias_replicates, "clear_of_baseline": clear,
            }));
            values = fixed;
        }
    }
    if clear {
        let widths_before: usize = cur.kept.iter().map(|&k| cands[k].params.len()).sum();
        cur.oe_half_widths.resize(widths_before, None);
        cur.oe_half_widths.extend(half);
        cur.fit.vals[i] = values;
        cands[i].apply_in_place(&mut cur.fit.ship, base, &cur.fit.vals[i]);
        cur.fit.z = ctx.pb.whitened(&cur.fit.ship);
        cur.inclusion[i] = sc.inclusion;
        cur.set_inclusion[i] = sc.inclusion;
        cur.kept.push(i);
        out.named.push((i, sc.refinement.delta_bic()));
    }
    out
}

/// The steering screen's report: each steering candidate not named
/// ([`output_error::is_steering_effect`]) refitted alone on the fit runs' replays from `ship` (the
/// baseline with what is named), ranked by replay ΔBIC, and the best one's replays of the
/// held-out runs beside `ship`'s. `equation` is the one left unexplained.
pub(super) fn steering_screen_report(
    ship: &Ship,
    cands: &[Candidate],
    kept: &[usize],
    equation: &str,
    fit_runs: &[(Measured, [f64; 7])],
    holdout_runs: &[(Measured, [f64; 7])],
    iterations: usize,
) -> Value {
    let picked: Vec<&Candidate> = cands
        .iter()
        .enumerate()
        .filter(|(i, c)| !kept.contains(i) && output_error::is_steering_effect(&c.key))
        .map(|(_, c)| c)
        .collect();
    let fits = output_error::steering_screen(ship, &picked, fit_runs, iterations);
    let mut rows: Vec<(&Candidate, output_error::Refinement)> =
        picked.into_iter().zip(fits).filter_map(|(c, r)| r.map(|r| (c, r))).collect();
    // Stable: equal ΔBICs keep the library's order.
    rows.sort_by(|a, b| b.1.delta_bic().total_cmp(&a.1.delta_bic()));
    let params = |c: &Candidate, r: &output_error::Refinement| -> Map<String, Value> {
        c.physical(&r.values[0]).into_iter().map(|(k, v)| (k, json!(v))).collect()
    };
    let row = |c: &Candidate, r: &output_error::Refinement| -> Map<String, Value> {
        let mut m = Map::new();
        m.insert("effect".into(), json!(c.key));
        m.insert("params".into(), Value::Object(params(c, r)));
        m.insert("delta_bic".into(), json!(r.delta_bic()));
        m.insert("cost_ratio".into(), json!(r.cost_after / r.cost_before));
        m.insert("n_eff".into(), json!(r.n_eff));
        m
    };
    let effects: Vec<Value> = rows.iter().map(|(c, r)| Value::Object(row(c, r))).collect();
    let best = rows.first().filter(|(_, r)| r.cost_after < r.cost_before).map(|(c, r)| {
        let with = analysis::ship_with(ship, &[*c], &r.values);
        let holdout: Vec<Value> = match (steering_rms(ship, holdout_runs), steering_rms(&with, holdout_runs)) {
            (Some(before), Some(after)) => holdout_runs
                .iter()
                .zip(before.iter().zip(&after))
                .map(|((m, _), (b, a))| json!({"run": m.file, "heading_deg": [b[0], a[0]], "yaw_rate_degps": [b[1], a[1]]}))
                .collect(),
            _ => Vec::new(),
        };
        let mut b = row(c, r);
        b.insert("holdout".into(), json!(holdout));
        Value::Object(b)
    });
    // Two the replays barely tell apart (ΔBIC within 2, "not worth more than a bare mention",
    // Kass & Raftery 1995): the manoeuvre that would.
    let rival = match rows.as_slice() {
        [(a, ra), (b, rb), ..] if ra.delta_bic() - rb.delta_bic() < 2.0 => {
            separating_manoeuvre(&[a.key.clone(), b.key.clone()])
                .map(|m| json!({"effects": [a.key, b.key], "separating_manoeuvre": m}))
        }
        _ => None,
    };
    json!({
        "for_unexplained": equation,
        "close_rival": rival,
        "channels": output_error::STEERING_CHANNELS.iter().map(|q| q.key()).collect::<Vec<_>>(),
        "names": false,
        "effects": effects,
        "best": best,
    })
}
