//! Correction of the inverse-dynamics fit for the estimator's bias, by simulation (indirect
//! inference).
//!
//! The fitted values are biased for two reasons that belong to the estimator, not to the data:
//! - the residual sees the states through a smoother whose kernel for the accelerations is not
//!   the one for the values and the rudder, so a fast effect comes out biased: a 2 s steering
//!   delay of the Otello is fitted at 2.2–2.4 s on clean and on noisy data alike;
//! - the states are estimated from noisy positions and heading, so the regressors of the fit
//!   carry noise (errors in the variables). Along a direction the data barely resolve this bias
//!   is large and has the same sign in every seed: the KVLCC2 model's N'_v × 1.3, fitted
//!   together with N'_r, comes out at (1.165, 0.842) in four seeds of five, where noise-free data
//!   give (1.300, 1.000).
//!
//! Both can be measured: the fitted ship replays the fit runs (their measured rudder and rpm),
//! the replays are written and read as measured data, fresh noise drawn from each run's own noise
//! model (fitted to its floor, see `noise`) is added in a fixed number of seeded replicates, and
//! the same estimator is fitted to each from the fitted values. The mean shift it finds there,
//! θ_sim − θ̂, is the estimator's bias near θ̂; the corrected value is θ̂ − (θ_sim − θ̂). To first
//! order in the bias this removes it; the correction adds the replicates' spread over their
//! count to the variance of θ̂, and the intervals are widened for it ([`interval_scale`]). (Indirect inference: Gouriéroux, Monfort and Renault,
//! J. Applied Econometrics 8, 1993; here the first-order bias correction of an estimator by its
//! own simulated bias.) Without replicates the replays are refitted noise-free, which measures
//! the smoother's part alone (moving the KVLCC2 pair by 0.007).

use super::analysis::lm_fit;
use super::guards::drop_unclear;
use super::noise::NoiseModel;
use super::rng::Rng;
use super::synth::{self, NoiseLevel};
use super::{BIAS_LM_ITERATIONS, Context, Current, SENSOR_CHANNELS, add_sensor_noise};
use crate::data::compare::replay;
use crate::data::{Format, Measured, ShipLimits, import::import_text};
use crate::model::Ship;
use serde_json::{Value, json};

/// The fit runs as `ship` replays them, as noise-free measured data read for `base` the way
/// `synth` output is read; `None` if a replay fails.
pub fn simulated_runs(ship: &Ship, base: &Ship, fit: &[Measured]) -> Option<Vec<Measured>> {
    let csv = Format::builtin("csv")?;
    let limits = ShipLimits::of(base);
    fit.iter()
        .map(|m| {
            let rec = replay(ship, m).ok()?;
            let data = synth::synthesize(&rec, NoiseLevel::None, 0);
            let text = synth::to_csv(&[synth::ship_comment(&ship.name, ship.l)], &data.clean);
            import_text(&m.file, &text, &csv, &limits).ok()
        })
        .collect()
}

/// The mean, over `replicates` copies of `runs` each with fresh noise drawn from the runs' noise
/// `models` (seeded streams), of what `refit` finds on them; with no replicates, what it finds on
/// `runs` as they are (noise-free: the smoother's bias alone). `None` if a refit fails.
pub fn refit_mean(
    runs: &[Measured],
    models: &[[NoiseModel; SENSOR_CHANNELS]],
    replicates: usize,
    seed: u64,
    refit: impl Fn(&[Measured]) -> Option<Vec<Vec<f64>>> + Sync,
) -> Option<Vec<Vec<f64>>> {
    use rayon::prelude::*;
    if replicates == 0 {
        return refit(runs);
    }
    assert!(replicates <= STREAMS_PER_RUN, "at most {STREAMS_PER_RUN} bias replicates (each run's noise streams)");
    // The replicates in parallel, each on its own noise streams; summed in their order, so the
    // mean does not depend on the threads.
    let fits: Vec<Option<Vec<Vec<f64>>>> = (0..replicates)
        .into_par_iter()
        .map(|rep| {
            let noisy: Vec<Measured> = runs
                .iter()
                .zip(models)
                .enumerate()
                .map(|(ri, (m, model))| {
                    let mut m = m.clone();
                    add_sensor_noise(
                        &mut m.traces,
                        model,
                        &mut Rng::stream(seed ^ BIAS_STREAM, (ri * STREAMS_PER_RUN + rep) as u64),
                    );
                    m
                })
                .collect();
            refit(&noisy)
        })
        .collect();
    let mut sum: Option<Vec<Vec<f64>>> = None;
    for x in fits {
        let x = x?;
        match &mut sum {
            None => sum = Some(x),
            Some(s) => s.iter_mut().flatten().zip(x.iter().flatten()).for_each(|(a, b)| *a += b),
        }
    }
    let mut mean = sum?;
    mean.iter_mut().flatten().for_each(|v| *v /= replicates as f64);
    Some(mean)
}

/// The factor on a corrected value's interval half-widths: √(1 + 1/R) with R replicates. The
/// correction θ̂ − (θ̄_sim − θ̂) carries the noise of the replicates' mean θ̄_sim, whose variance is
/// that of θ̂ over R (each replicate is the same estimator on data of the same noise), to first
/// order in the bias' slope. Noise-free replays (R = 0) add nothing.
pub fn interval_scale(replicates: usize) -> f64 {
    if replicates == 0 { 1.0 } else { (1.0 + 1.0 / replicates as f64).sqrt() }
}

/// Seed offset of the bias replicates' noise streams (apart from the whitening's).
const BIAS_STREAM: u64 = 0xB1A5;

/// Noise streams set aside for each run, one per replicate: run `ri`, replicate `rep` draws
/// stream `ri · STREAMS_PER_RUN + rep`, so no two draw the same one.
const STREAMS_PER_RUN: usize = 64;

/// θ̂ − (θ_sim − θ̂), each value clamped to its range `[lo, hi]`.
pub fn corrected(fitted: &[f64], refitted: &[f64], bounds: &[(f64, f64)]) -> Vec<f64> {
    fitted.iter().zip(refitted).zip(bounds).map(|((f, r), (lo, hi))| (2.0 * f - r).clamp(*lo, *hi)).collect()
}

/// What the bias correction did in [`super::discover`].
#[derive(Debug, Default)]
pub(super) struct Correction {
    /// Per effect corrected: the fitted value, the mean refit on the own replays, the corrected.
    pub report: Vec<Value>,
    /// The effects whose values are corrected ones (their intervals are widened for the
    /// replicates' mean, [`interval_scale`]).
    pub corrected: Vec<usize>,
    /// What the interval rule dropped on the way.
    pub dropped: Vec<Value>,
}

/// The estimator's bias of the inverse-dynamics values, measured on the fitted ship's own
/// replays of the fit runs, each with fresh noise of the measured runs' noise models, and taken
/// off; an effect the corrected values no longer tell from its baseline is then dropped by the
/// interval rule ([`drop_unclear`], `exempt` not judged) and the rest refitted and corrected
/// again. Where the correction cannot be made (a replay or a refit fails), the interval rule
/// judges the values as fitted.
pub(super) fn correct(ctx: &Context, cur: &mut Current, exempt: &[usize]) -> Correction {
    let (base, opt) = (ctx.base, ctx.opt);
    let mut out = Correction::default();
    let widen = interval_scale(opt.bias_replicates);
    // Whether the values now held are corrected ones (a drop refits them from the baseline).
    let mut holds_corrected = false;
    // Each pass corrects the set and drops at most one effect, so this ends.
    for _ in 0..=cur.kept.len() {
        if cur.kept.is_empty() {
            break;
        }
        let Some(sim_runs) = simulated_runs(&cur.fit.ship, base, ctx.fit) else { break };
        let (set, x0) = ctx.kept_set(cur);
        let Some(x_sim) = refit_mean(&sim_runs, &ctx.noise_models, opt.bias_replicates, opt.seed, |runs| {
            let ests = ctx.estimates_of(runs)?;
            let pb = ctx.problem_on(&ests);
            Some(lm_fit(&pb, base, &set, &x0, BIAS_LM_ITERATIONS).0)
        }) else {
            break;
        };
        cur.fit.ship = base.clone();
        out.report.clear();
        holds_corrected = true;
        for (k, &i) in cur.kept.iter().enumerate() {
            let c = &ctx.cands[i];
            let fixed = corrected(&cur.fit.vals[i], &x_sim[k], &c.bounds());
            out.report.push(json!({"effect": ctx.keys[i], "fitted": cur.fit.vals[i], "refitted_on_own_replays": x_sim[k], "replicates": opt.bias_replicates, "corrected": fixed}));
            cur.fit.vals[i] = fixed;
            c.apply_in_place(&mut cur.fit.ship, base, &cur.fit.vals[i]);
        }
        cur.fit.z = ctx.pb.whitened(&cur.fit.ship);
        let dropped = drop_unclear(ctx, &mut cur.kept, exempt, &mut cur.fit, 1, widen);
        if dropped.is_empty() {
            out.corrected.clone_from(&cur.kept);
            break;
        }
        out.dropped.extend(dropped);
        holds_corrected = false;
    }
    if !holds_corrected && !cur.kept.is_empty() {
        out.dropped.extend(drop_unclear(ctx, &mut cur.kept, exempt, &mut cur.fit, usize::MAX, 1.0));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(x: &[f64]) -> Measured {
        let mut m = Measured::default();
        m.traces.t = (0..x.len()).map(|i| i as f64).collect();
        m.traces.x = x.to_vec();
        for c in [
            &mut m.traces.y,
            &mut m.traces.psi,
            &mut m.traces.phi,
            &mut m.traces.delta,
            &mut m.traces.n,
            &mut m.traces.r,
        ] {
            *c = vec![0.0; x.len()];
        }
        m
    }

    /// The "estimator" of these tests: the mean of the runs' x samples.
    fn mean_x(runs: &[Measured]) -> Option<Vec<Vec<f64>>> {
        let xs: Vec<f64> = runs.iter().flat_map(|m| m.traces.x.iter().copied()).collect();
        Some(vec![vec![xs.iter().sum::<f64>() / xs.len() as f64]])
    }

    #[test]
    fn refits_noisy_replicates_and_averages_them() {
        let runs = vec![run(&[1.0; 400]), run(&[3.0; 400])];
        let quiet = [NoiseModel::NONE; SENSOR_CHANNELS];
        let mut noisy = quiet;
        noisy[0] = NoiseModel { white_var: 1.0, ar_var: 0.0, ar_coef: 0.0 };
        // No replicates: the runs as they are; noise-free models: every replicate the same.
        assert_eq!(refit_mean(&runs, &[noisy, noisy], 0, 1, mean_x), Some(vec![vec![2.0]]));
        assert_eq!(refit_mean(&runs, &[quiet, quiet], 3, 1, mean_x), Some(vec![vec![2.0]]));
        // With noise: each replicate moves, their mean by about 1/√(800 · 4) = 0.018, seeded.
        let once = refit_mean(&runs, &[noisy, noisy], 1, 1, mean_x).unwrap()[0][0];
        let four = refit_mean(&runs, &[noisy, noisy], 4, 1, mean_x).unwrap()[0][0];
        assert!(once != 2.0 && (four - 2.0).abs() < 0.08, "{once} {four}");
        assert_eq!(refit_mean(&runs, &[noisy, noisy], 4, 1, mean_x).unwrap()[0][0], four);
        assert_ne!(refit_mean(&runs, &[noisy, noisy], 4, 2, mean_x).unwrap()[0][0], four);
        // A failed refit fails the mean.
        assert_eq!(refit_mean(&runs, &[noisy, noisy], 2, 1, |_| None), None);
    }

    #[test]
    fn widens_intervals_by_the_replicates_share_of_the_variance() {
        assert_eq!(interval_scale(0), 1.0);
        assert!((interval_scale(1) - 2f64.sqrt()).abs() < 1e-15);
        assert!((interval_scale(8) - 1.125f64.sqrt()).abs() < 1e-15);
        assert!(interval_scale(1000) > 1.0 && interval_scale(1000) < 1.001);
    }

    #[test]
    fn removes_the_shift_the_estimator_makes() {
        // Fitted 2.3 where the estimator adds 0.3: the refit of data made at 2.3 gives 2.6.
        assert!((corrected(&[2.3], &[2.6], &[(0.0, 15.0)])[0] - 2.0).abs() < 1e-12);
        // No shift, no change; never outside the range.
        assert_eq!(corrected(&[1.0, -0.5], &[1.0, -0.5], &[(0.0, 2.0), (-1.0, 1.0)]), vec![1.0, -0.5]);
        assert_eq!(corrected(&[0.1], &[0.5], &[(0.0, 2.0)]), vec![0.0]);
    }
}
