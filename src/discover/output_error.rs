//! Output-error refinement and screen (DISCOVERY.md step 8, "a nonlinear and then an
//! output-error fit").
//!
//! The inverse-dynamics fit sees the states through a smoother, and the smoother biases what it
//! sees of fast effects: a steering delay of 2 s fitted on a rudder smoothed over ±11 s comes out
//! at 2.3 s. The refinement ([`refine`]) starts from that fit and moves the named effects'
//! parameters so that the open-loop replays of the fit runs match the measured heading and heel,
//! each run's channel scaled alike. It names nothing: it only refines what the selection kept,
//! and the refined values replace the inverse-dynamics ones only where the replays match
//! significantly better ([`Refinement::significant`]).
//!
//! The screen ([`screen`]) is where output error does name: for the effects that act on the
//! heel alone ([`HEEL_EFFECTS`]), which the inverse dynamics see only through a twice
//! differentiated heel, it fits each on the replays' heel and reports the replay ΔBIC and a
//! bootstrap inclusion, judged by the selection's own thresholds.
//!
//! The steering screen ([`steering_screen`]) names nothing: where the inverse dynamics leave
//! the sway or yaw equation unexplained, it says which steering effect the replays would take and
//! how much evidence the runs hold for it.
//!
//! The refinement and the heel screen compare only the measured channels (heading and heel): the
//! rates, drift and speed of a measured run are themselves smoothed estimates and would bring the
//! smoother's bias back.
//!
//! Measured and not adopted (fifth session; `examples/discover_case.rs` shows the numbers):
//! - Screening the roll coupling on heading and heel against its rivals: on the Otello's
//!   n_φ = 0.02 (seed 1) its replay ΔBIC is 18 while a rudder offset, a yaw moment and N'_v,
//!   none of them present, reach 20; at seed 2 it is 3.3. The replays' heading cannot tell a
//!   heel-proportional yaw moment from the rest of the yaw balance at trial-like noise.
//! - A steering screen on the heading, for every effect, gated on the replay heading missing
//!   by more than ten times its noise floor (the synthetic cases looked at stay below 9×, the
//!   MARIN zig-zags reach 358× and 173×): there a rudder offset of 0.67° cuts the scaled
//!   heading cost to 18 %, but the replay error is one slow wander (effective samples 2.5–3.3
//!   before and after), its replay ΔBIC is 3.3, and the held-out tc_35 heading RMS grows from
//!   8.1° to 8.8° with it (the yaw rate's falls from 0.034 to 0.026 °/s). Nothing to name.
//! - Naming from the steering screen (twentieth session): on the MARIN zig-zags, heading and
//!   yaw rate, a rudder offset alone reaches ΔBIC 4.9 (0.72°), a constant yaw moment 4.4, and a
//!   rudder offset with a rudder lift together 4.7 (0.70°, × 1.054) on 7.2 effective samples;
//!   the pair would cut the held-out tc_35 heading RMS by about a third (`compare` with 0.4° and
//!   × 1.05–1.08: 8.1° → 4.9–5.3°), the offset alone makes it grow. Below ΔBIC 10 either way, and
//!   where the screen does pass 10 (the out-of-library case, see [`steering_screen`]) the truth
//!   is outside the library.
//! - Counting the steering screen's samples as the heel screen does, on the integrated
//!   autocorrelation of the refined error (twenty-first session, Otello): the roll coupling
//!   × 0.02, seed 1, would rise from ΔBIC 23 to 51 (n_φ 0.0195) and the out-of-library case's
//!   rudder lift fall from 10.3–10.4 to 8.7–9.0, but its seed 2 would then take a roll coupling
//!   (y_φ 0.11, n_φ −0.0005) at 11.6. The heading's error is a wander either way, and the
//!   screen still names nothing.
//! - Cross-run consistency of a heel-screened effect (the same value in every run): the
//!   Otello outside-the-library seed whose heel screen names roll damping × 2.66 has per-run
//!   values 3.3, 4.0, 3.0, 1.5 (± 1.7, 2.0, 1.2, 0.5), χ²/dof 1.0 — no contradiction to catch.

use super::analysis::{self, DELTA_BIC_MIN, Fit, delta_bic, gram, levenberg_marquardt, n_eff, ship_with, unflatten};
use super::estimate::trimmed;
use super::library::{self, Candidate};
use super::{Context, Current};
use crate::data::Measured;
use crate::data::compare::{Quantity, compare};
use crate::model::Ship;
use nalgebra::DMatrix;
use serde_json::{Value, json};

/// The compared channels: measured directly, not estimated (see the module's note).
pub const CHANNELS: [Quantity; 2] = [Quantity::Heading, Quantity::Roll];

/// The result of the refinement.
#[derive(Debug, Clone)]
pub struct Refinement {
    /// Refined values, one vector per candidate.
    pub values: Vec<Vec<f64>>,
    /// Σ (scaled replay error)² at the start and at the refined values (each run's channel
    /// scaled by its start RMS: the start costs the number of samples).
    pub cost_before: f64,
    pub cost_after: f64,
    /// Covariance of the refined values from the Gauss–Newton curvature, its residual variance
    /// inflated by (1 + ρ)/(1 − ρ) for the lag-1 autocorrelation ρ of the replay error (a
    /// replay's error is one slow wander, not independent samples); `None` if singular.
    pub covariance: Option<DMatrix<f64>>,
    /// Effective sample count of the replay error: at the start, thinned ([`effective_samples`]),
    /// or, for the heel screen, at the refined values ([`integrated_effective_samples`]).
    pub n_eff: f64,
    /// The refinement is kept: n_eff ln(cost_before / cost_after) > p ln(n_eff), the BIC rule
    /// of the selection on the effective sample count. An open-loop replay carries the rudder
    /// noise into the heading, so on noisy runs a small gain is noise being fitted.
    pub significant: bool,
    /// The scaled replay error at the start (measured − simulated), all series stacked, the
    /// length of each series, and the Jacobian columns (d simulated / d value) at the refined
    /// values: what [`screen`] resamples.
    start_residual: Vec<f64>,
    series_lengths: Vec<usize>,
    jacobian: Vec<Vec<f64>>,
    thin: usize,
}

impl Refinement {
    /// Covariance of the values on the effective sample count: (cost_after / n_eff) (JᵀJ)⁻¹,
    /// the curvature of the replay cost with its residual variance counted over n_eff
    /// independent samples, consistent with [`Refinement::delta_bic`] (a change that raises
    /// the cost by n_eff·χ² is χ standard deviations). `None` if singular.
    pub fn covariance_on_n_eff(&self) -> Option<DMatrix<f64>> {
        if self.jacobian.is_empty() || self.n_eff <= 0.0 {
            return None;
        }
        gram(&self.jacobian, None).try_inverse().map(|inv| inv * (self.cost_after / self.n_eff))
    }

    /// n_eff ln(cost_before / cost_after) − p ln(n_eff): the selection's ΔBIC on the replays.
    pub fn delta_bic(&self) -> f64 {
        delta_bic(self.n_eff, self.cost_before, self.cost_after, self.jacobian.len())
    }
}

/// The replay errors (simulated − measured) of `ship` per run and channel of `channels`;
/// `None` if a replay ends before its run does.
fn replay_errors(ship: &Ship, runs: &[(Measured, [f64; 7])], channels: &[Quantity]) -> Option<Vec<Vec<f64>>> {
    let mut out = Vec::new();
    for (m, floors) in runs {
        let c = compare(ship, &trimmed(m, floors[6])).ok()?;
        if c.replay.end_reason != "duration" {
            return None;
        }
        for &q in channels {
            let k = Quantity::ALL.iter().position(|a| *a == q).expect("a compared channel");
            out.push(c.aligned.error[k].clone());
        }
    }
    Some(out)
}

/// The scale of each run's channel: its replay-error RMS at the start, at least its noise
/// floor. Each run and channel then weighs alike: an open-loop replay's heading wanders with
/// the rudder noise far beyond the heading's sensor noise, and scaled by the sensor noise alone
/// one zig-zag's heading would outweigh everything else.
fn scales(start: &[Vec<f64>], runs: &[(Measured, [f64; 7])], channels: &[Quantity]) -> Vec<f64> {
    start
        .iter()
        .enumerate()
        .map(|(i, e)| {
            let (run, q) = (i / channels.len(), channels[i % channels.len()]);
            let k = Quantity::ALL.iter().position(|a| *a == q).expect("a compared channel");
            let rms = (e.iter().map(|v| v * v).sum::<f64>() / e.len().max(1) as f64).sqrt();
            rms.max(runs[run].1[k]).max(1e-9)
        })
        .collect()
}

/// Measured − simulated over the scales, all runs and channels in one vector.
fn scaled(errors: &[Vec<f64>], scales: &[f64]) -> Vec<f64> {
    errors.iter().zip(scales).flat_map(|(e, s)| e.iter().map(move |v| -v / s)).collect()
}

/// Refines the values `x0` of the candidates `set` on the runs (as [`super::resimulate`] sees
/// them: smoothed, with their floors and the smoother half-width in `[6]`), in at most
/// `iterations` Levenberg–Marquardt iterations. `None` if the replays cannot be evaluated at
/// `x0`.
pub fn refine(
    base: &Ship,
    set: &[&Candidate],
    x0: &[Vec<f64>],
    runs: &[(Measured, [f64; 7])],
    iterations: usize,
) -> Option<Refinement> {
    refine_on(base, set, x0, runs, iterations, &CHANNELS, SampleCount::ThinnedStart)
}

/// How a refinement counts its effective samples, which weigh its replay ΔBIC and interval.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum SampleCount {
    /// The start's replay error thinned to nearly independent samples, then its lag-1
    /// autocorrelation ([`effective_samples`]): for the heading and yaw rate, whose replay error
    /// is one slow wander of the rudder noise that the white sensor noise would hide.
    ThinnedStart,
    /// The refined replay error's integrated autocorrelation time
    /// ([`integrated_effective_samples`]): for the heel, whose replay error is mostly the
    /// sensor noise's (see [`HEEL_EFFECTS`]).
    IntegratedFitted,
}

/// [`refine`] comparing the replays' `channels` (a subset of [`CHANNELS`]).
fn refine_on(
    base: &Ship,
    set: &[&Candidate],
    x0: &[Vec<f64>],
    runs: &[(Measured, [f64; 7])],
    iterations: usize,
    channels: &[Quantity],
    samples: SampleCount,
) -> Option<Refinement> {
    let specs: Vec<_> = set.iter().flat_map(|c| c.params.iter().cloned()).collect();
    let start = x0.concat();
    let errors_at = |x: &[f64]| replay_errors(&ship_with(base, set, &unflatten(set, x)), runs, channels);
    let first = errors_at(&start)?;
    let s = scales(&first, runs, channels);
    let residual = |x: &[f64]| errors_at(x).map(|e| scaled(&e, &s));
    let cost = |z: &[f64]| z.iter().map(|v| v * v).sum::<f64>();
    let cost_before = cost(&scaled(&first, &s));
    let Fit { x, residual: z, jacobian } = levenberg_marquardt(&residual, &start, &specs, iterations)?;
    let cost_after = cost(&z);
    let ne = match samples {
        SampleCount::ThinnedStart => effective_samples(&scaled(&first, &s), &first, thin(runs)),
        SampleCount::IntegratedFitted => integrated_effective_samples(&z, &first),
    };
    let significant = cost_after < cost_before && delta_bic(ne, cost_before, cost_after, start.len()) > 0.0;
    Some(Refinement {
        values: unflatten(set, &x),
        cost_before,
        cost_after,
        covariance: covariance(&z, &first, &jacobian),
        n_eff: ne,
        significant,
        start_residual: scaled(&first, &s),
        series_lengths: first.iter().map(|e| e.len()).collect(),
        jacobian,
        thin: thin(runs),
    })
}

/// Effects that act on the heel alone. The inverse dynamics see them through the roll
/// acceleration ṗ, the heel differentiated twice, whose noise at trial-like heel noise (0.1°)
/// is ten times what doubling the Otello's roll damping changes (b_44 p/I_44 ≈ 4e-5 rad/s²
/// against ≈ 4e-4); a replay compares the heel itself, where the same change is 1.5 times the
/// noise. So these are screened by output error on the heel (see [`screen`]), their evidence
/// counted on the effective samples of the heel error the refined ship leaves (its integrated
/// autocorrelation time): that error is the sensor noise's, about 1.5 s long, not a wander.
/// Thinned to one sample per two smoother half-widths, as the steering channels are, the
/// Otello's three runs gave 84 samples where their heel error holds 1,100–1,600, and roll
/// damping × 1.3, fitted at 1.32–1.35, stayed at replay ΔBIC 0.1–3.0 and unnamed
/// (twenty-first session; × 1.3 is then named at ΔBIC 72–126 in five seeds of five, while the null cases' best heel
/// effect stays below ΔBIC 5 and inclusion 0.2). That count made one false name in the
/// protocol's 255 runs: beside the Aida's 12 m/s wind, seed 5, named right, roll damping × 1.10
/// (ΔBIC 15.6, inclusion 0.86) on a 2.3 % cut of the heel's replay cost. It was neither the
/// wind's error (refitted on the heel beside it, roll damping still gained ΔBIC 17.2) nor
/// chance: the screen's estimator is biased on noisy runs (the replay carries the rudder and
/// rpm noise and the start's error through the roll dynamics, which roll damping changes), and
/// on the ship's own noisy replays with × 1.10 it finds 1.17. So the value it names is
/// corrected for that bias and judged by the interval rule (see `discover`), which drops the
/// Aida's 1.03. (Counting the samples of the score, error times fingerprint, instead of the
/// error alone raised the case to 20.5.) The roll
/// coupling is not: its n_φ is a yaw moment, seen in the replays' heading, and there the
/// rudder noise's wander let it absorb the protocol's ±5 % added-mass perturbation (named in
/// 3 of 10 null seeds when screened on heading and heel).
pub const HEEL_EFFECTS: [&str; 2] = ["roll_damping", "roll_lever"];

/// The replay channel the heel effects are screened on: the heel alone (the heading's replay
/// error is the rudder noise's wander, and would only dilute the evidence).
const SCREEN_CHANNELS: [Quantity; 1] = [Quantity::Roll];

/// One candidate screened by output error: its refinement from the current ship (whose
/// [`Refinement::delta_bic`] is the replay ΔBIC), and the fraction of block-bootstrap resamples
/// of the linearised problem in which that ΔBIC exceeds the selection's threshold (the
/// counterpart of the selection's inclusion).
#[derive(Debug, Clone)]
pub struct Screened {
    pub refinement: Refinement,
    pub inclusion: f64,
}

/// Screens `cand` by output error on `runs` from `ship` (the baseline with what is already
/// named): a refinement from the candidate's values in `ship` in at most `iterations`
/// Levenberg–Marquardt iterations, its ΔBIC, and its inclusion over `resamples` block
/// resamples (blocks of two smoother half-widths, as the effective sample count assumes),
/// seeded. `None` if the replays cannot be evaluated.
pub fn screen(
    ship: &Ship,
    cand: &Candidate,
    runs: &[(Measured, [f64; 7])],
    iterations: usize,
    resamples: usize,
    seed: u64,
) -> Option<Screened> {
    let r = refine_on(
        ship,
        &[cand],
        std::slice::from_ref(&cand.base),
        runs,
        iterations,
        &SCREEN_CHANNELS,
        SampleCount::IntegratedFitted,
    )?;
    let mut starts = Vec::new();
    let mut at = 0;
    for &n in &r.series_lengths {
        starts.push((at, n));
        at += n;
    }
    let p = r.jacobian.len();
    let mut hits = 0usize;
    for b in 0..resamples {
        let mut rng = super::rng::Rng::stream(seed, 9000 + b as u64);
        let rows = super::analysis::block_resample(&starts, r.thin.max(1), &mut rng);
        let z = &r.start_residual;
        let jtz = nalgebra::DVector::from_fn(p, |a, _| rows.iter().map(|&i| r.jacobian[a][i] * z[i]).sum::<f64>());
        let rss0: f64 = rows.iter().map(|&i| z[i] * z[i]).sum();
        let Some(inv) = gram(&r.jacobian, Some(&rows)).try_inverse() else { continue };
        let gain = (jtz.transpose() * inv * &jtz)[(0, 0)].clamp(0.0, rss0 * (1.0 - 1e-12));
        if delta_bic(r.n_eff, rss0, rss0 - gain, p) > DELTA_BIC_MIN {
            hits += 1;
        }
    }
    let inclusion = if resamples > 0 { hits as f64 / resamples as f64 } else { 0.0 };
    Some(Screened { refinement: r, inclusion })
}

/// The replay channels of the steering screen: the heading and yaw rate the replay guard
/// judges ([`super::replay_steering_cost`]). The yaw rate of a measured run is a smoothed
/// estimate, but a replay that misses the turn misses it by far more than the smoother's bias,
/// and the rate's error wanders less slowly than the heading's (the MARIN zig-zags: 7.2 effective
/// samples on both against 2.5 on the heading alone).
pub const STEERING_CHANNELS: [Quantity; 2] = [Quantity::Heading, Quantity::YawRate];

/// The derivative corrections the steering screen refits: the linear sway and yaw derivatives
/// (the nonlinear ones act only where the linear ones already do, and each refit costs replays).
const STEERING_CORRECTIONS: [&str; 4] =
    ["hull.corrections.y_v", "hull.corrections.y_r", "hull.corrections.n_v", "hull.corrections.n_r"];

/// Whether the steering screen refits `key`: the library's effects ([`library::EFFECT_KEYS`])
/// but those on the heel alone ([`HEEL_EFFECTS`]), and [`STEERING_CORRECTIONS`].
pub fn is_steering_effect(key: &str) -> bool {
    (library::EFFECT_KEYS.contains(&key) && !HEEL_EFFECTS.contains(&key)) || STEERING_CORRECTIONS.contains(&key)
}

/// Refits each candidate alone, from its value in `ship`, on the replays' heading and yaw rate
/// ([`STEERING_CHANNELS`]) of `runs`, in at most `iterations` Levenberg–Marquardt iterations:
/// what each would take to make the fit runs' replays steer like the measurement, with its
/// replay ΔBIC ([`Refinement::delta_bic`]) on the replay error's effective sample count. In the
/// candidates' order, `None` where a replay cannot be evaluated.
///
/// It runs where the inverse dynamics leave the sway or yaw equation unexplained, and it names
/// nothing: there no library effect has the residual's form, so what a replay fit takes is a
/// compensation for what is missing, not an identification of it. On the Otello with the
/// out-of-library roll-rate yaw moment (the protocol's case, seeds 1 and 2) the replays take a
/// rudder lift × 0.95 at replay ΔBIC 10.3 and 10.4 on 58 effective samples: named, it would break
/// the out-of-library rule. It tells the user which steering correction the replays favour and
/// how much evidence the runs hold for it (the MARIN zig-zags: a rudder offset of 0.72°, replay
/// cost × 0.39, ΔBIC 4.9 on 7.2 effective samples).
pub fn steering_screen(
    ship: &Ship,
    cands: &[&Candidate],
    runs: &[(Measured, [f64; 7])],
    iterations: usize,
) -> Vec<Option<Refinement>> {
    use rayon::prelude::*;
    cands
        .par_iter()
        .map(|c| {
            let x0 = std::slice::from_ref(&c.base);
            refine_on(ship, &[*c], x0, runs, iterations, &STEERING_CHANNELS, SampleCount::ThinnedStart)
        })
        .collect()
}

/// Samples between two nearly independent ones ([`analysis::thinning`]) on the first run's grid.
fn thin(runs: &[(Measured, [f64; 7])]) -> usize {
    runs.first()
        .map(|(m, fl)| {
            let tr = &m.traces;
            let dt = if tr.len() > 1 { (tr.t[tr.len() - 1] - tr.t[0]) / (tr.len() - 1) as f64 } else { 1.0 };
            analysis::thinning(fl[6], dt)
        })
        .unwrap_or(1)
}

/// Effective sample count of the stacked series `z` (lengths as in `parts`): each series thinned
/// to every `thin`-th sample, then n (1 − ρ)/(1 + ρ) for the lag-1 autocorrelation ρ of the
/// thinned series. Thinning first keeps the white part of the sensor noise from hiding the slow
/// wander that decides how far a parameter is determined.
fn effective_samples(z: &[f64], parts: &[Vec<f64>], thin: usize) -> f64 {
    let (rho, n) = lag1(z, parts, thin);
    n_eff(n, rho)
}

/// Effective sample count of the stacked series `z` (lengths as in `parts`) from its integrated
/// autocorrelation time: n / (1 + 2 Σ ρ_k), the autocorrelations pooled over the series and
/// summed while consecutive pairs ρ_{2m} + ρ_{2m+1} stay positive (Geyer's initial positive
/// sequence, 1992).
fn integrated_effective_samples(z: &[f64], parts: &[Vec<f64>]) -> f64 {
    let n: usize = parts.iter().map(|p| p.len()).sum();
    let max_lag = parts.iter().map(|p| p.len()).min().unwrap_or(0) / 4;
    let autocov = |k: usize| {
        let mut at = 0;
        let mut sum = 0.0;
        for p in parts {
            let seg = &z[at..at + p.len()];
            sum += seg.iter().zip(&seg[k..]).map(|(a, b)| a * b).sum::<f64>();
            at += p.len();
        }
        sum
    };
    let c0 = autocov(0).max(1e-300);
    let mut tau = 1.0;
    let mut m = 0;
    while 2 * m + 2 <= max_lag {
        let pair = if m == 0 { autocov(1) / c0 } else { (autocov(2 * m) + autocov(2 * m + 1)) / c0 };
        if pair <= 0.0 {
            break;
        }
        tau += 2.0 * pair;
        m += 1;
    }
    n_eff((n as f64 / tau) as usize, 0.0)
}

/// The lag-1 autocorrelation, within each series, of the stacked series `z` (lengths as in
/// `parts`) thinned to every `thin`-th sample, and the number of samples kept.
fn lag1(z: &[f64], parts: &[Vec<f64>], thin: usize) -> (f64, usize) {
    let (mut num, mut den, mut n, mut at) = (0.0, 0.0, 0, 0);
    for p in parts {
        let seg: Vec<f64> = z[at..at + p.len()].iter().step_by(thin).copied().collect();
        num += seg.windows(2).map(|w| w[0] * w[1]).sum::<f64>();
        den += seg.iter().map(|v| v * v).sum::<f64>();
        n += seg.len();
        at += p.len();
    }
    ((num / den.max(1e-300)).clamp(0.0, 0.999), n)
}

/// s² (JᵀJ)⁻¹ (1 + ρ)/(1 − ρ), with s² = RSS/(n − p) and ρ the lag-1 autocorrelation of `z`
/// within its series (lengths as in `parts`).
fn covariance(z: &[f64], parts: &[Vec<f64>], jac: &[Vec<f64>]) -> Option<DMatrix<f64>> {
    let (n, p) = (z.len(), jac.len());
    if p == 0 || n <= p + 2 {
        return None;
    }
    let jtj = gram(jac, None);
    let rss: f64 = z.iter().map(|v| v * v).sum();
    let (rho, _) = lag1(z, parts, 1);
    let s2 = rss / (n - p) as f64 * (1.0 + rho) / (1.0 - rho);
    jtj.try_inverse().map(|inv| inv * s2)
}

/// The 95 % half-width 1.96 σ of parameter `j` from a covariance matrix (none without one).
pub(super) fn half_width_95(covariance: Option<&DMatrix<f64>>, j: usize) -> Option<f64> {
    covariance.map(|c| 1.96 * c[(j, j)].max(0.0).sqrt())
}

/// The output-error refinement of what the inverse dynamics named, as a stage of
/// [`super::discover`]: at most `output_error_iterations` iterations on the fit runs' replays,
/// kept only if the replays match significantly better. Returns its report (null when it did
/// not run).
pub(super) fn refine_named(ctx: &Context, cur: &mut Current) -> Value {
    let iterations = ctx.opt.output_error_iterations;
    if iterations == 0 || cur.kept.is_empty() {
        return Value::Null;
    }
    let id_vals = cur.fit.vals.clone();
    let (set, x0) = ctx.kept_set(cur);
    let Some(r) = refine(ctx.base, &set, &x0, &ctx.replay_runs, iterations) else { return Value::Null };
    let accepted = r.significant;
    if accepted {
        cur.fit.ship = ctx.base.clone();
        for (k, &i) in cur.kept.iter().enumerate() {
            cur.fit.vals[i] = r.values[k].clone();
            ctx.cands[i].apply_in_place(&mut cur.fit.ship, ctx.base, &cur.fit.vals[i]);
        }
        cur.fit.z = ctx.pb.whitened(&cur.fit.ship);
        cur.oe_half_widths =
            (0..set.iter().map(|c| c.params.len()).sum()).map(|j| half_width_95(r.covariance.as_ref(), j)).collect();
    }
    json!({
        "channels": CHANNELS.iter().map(|q| q.key()).collect::<Vec<_>>(),
        "iterations": iterations,
        "cost_before": r.cost_before,
        "cost_after": r.cost_after,
        "n_eff": r.n_eff,
        "accepted": accepted,
        "inverse_dynamics_values": cur.kept.iter().map(|&i| json!({"effect": ctx.keys[i], "values": id_vals[i]})).collect::<Vec<_>>(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The integrated autocorrelation time's sample count: n for white noise, n (1 − ρ)/(1 + ρ)
    /// for an AR(1) series of coefficient ρ (the estimate's own scatter is about 9 % here), each
    /// within 15 % over 20,000 samples in two series.
    #[test]
    fn the_integrated_sample_count_follows_the_correlation_time() {
        let mut rng = super::super::rng::Rng::new(7);
        let white: Vec<f64> = (0..20_000).map(|_| rng.normal()).collect();
        let parts = vec![vec![0.0; 10_000]; 2];
        let n_white = integrated_effective_samples(&white, &parts);
        assert!((n_white / 20_000.0 - 1.0).abs() < 0.15, "white: {n_white}");
        let rho: f64 = 0.9;
        let mut ar = Vec::with_capacity(20_000);
        for _ in 0..2 {
            // Each series starts from the stationary distribution.
            let mut x = rng.normal() / (1.0 - rho * rho).sqrt();
            for _ in 0..10_000 {
                ar.push(x);
                x = rho * x + rng.normal();
            }
        }
        let want = 20_000.0 * (1.0 - rho) / (1.0 + rho);
        let n_ar = integrated_effective_samples(&ar, &parts);
        assert!((n_ar / want - 1.0).abs() < 0.15, "AR(1) 0.9: {n_ar}, want {want}");
    }

    /// The steering screen takes the library's effects on the sway and yaw balance and the linear
    /// derivatives, not the heel-only effects, nonlinear derivatives, or the test-only effect.
    #[test]
    fn the_steering_screen_takes_the_sway_and_yaw_effects() {
        for k in ["wind", "current", "roll_coupling", "rudder_lift", "rudder_offset", "steering_delay", "yaw_moment"] {
            assert!(is_steering_effect(k), "{k}");
        }
        for k in STEERING_CORRECTIONS {
            assert!(is_steering_effect(k), "{k}");
        }
        for k in HEEL_EFFECTS.iter().copied().chain([
            "hull.corrections.y_vvv",
            "hull.corrections.x_vv",
            "test_roll_rate_yaw",
            "power_limit",
        ]) {
            assert!(!is_steering_effect(k), "{k}");
        }
    }
}
