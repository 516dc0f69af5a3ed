//! The residual's gaps and what is left unexplained (DISCOVERY.md steps 3 and 8): where the
//! whitened residual is not noise (channel, time windows, regime), and, after the fit, which
//! equation still is, with the simple signal its residual follows.

use super::analysis;
use super::bias;
use super::estimate::Estimate;
use super::library::CHANNELS;
use super::{Context, Current, channel_of, rms};
use crate::model::Ship;
use serde_json::{Value, json};

/// A whitened residual channel that is not noise (DISCOVERY.md step 3, "Detect").
pub(super) struct ResidualGap {
    whitened_rms: f64,
    mean: f64,
    /// Ljung–Box Q and its p-value, when the channel is long enough for the test.
    ljung_box: Option<(f64, f64)>,
    /// The statistics beyond their thresholds: whitened RMS, mean, Ljung–Box.
    by: [bool; 3],
    standard_error: f64,
}

impl ResidualGap {
    const STATISTICS: [&'static str; 3] = ["whitened RMS", "mean", "Ljung–Box"];
}

/// The channel `z` as a gap, if it is one: its whitened RMS above 1.2, its mean beyond three
/// standard errors (on the effective sample count with lag-one autocorrelation `rho`), or not
/// white by Ljung–Box (samples `thin` apart, 10 lags, p < 0.01). `None` for noise and for a
/// channel without residual (all zero).
pub(super) fn residual_gap(z: &[f64], rho: f64, thin: usize) -> Option<ResidualGap> {
    if z.iter().all(|v| *v == 0.0) {
        return None;
    }
    let ljung_box = analysis::ljung_box(z, thin, 10);
    let mean = z.iter().sum::<f64>() / z.len() as f64;
    let se = 1.0 / analysis::n_eff(z.len(), rho).sqrt();
    let whitened_rms = rms(z);
    let by = [whitened_rms > 1.2, mean.abs() > 3.0 * se, ljung_box.is_some_and(|(_, p)| p < 0.01)];
    by.contains(&true).then_some(ResidualGap { whitened_rms, mean, ljung_box, by, standard_error: se })
}

/// What the estimator leaves in a channel of a residual where nothing is missing: the gap
/// statistics of the fitted ship's own replays with fresh noise (mean over the replicates).
#[derive(Debug, Clone, Copy)]
struct GapReference {
    whitened_rms: f64,
    mean: f64,
    /// Ljung–Box Q (0 where the channel is too short for the test).
    ljung_box_q: f64,
}

impl GapReference {
    /// The statistics [RMS², mean, Q] of channel `z`, whose means over replicates make a reference.
    fn statistics(z: &[f64], thin: usize) -> [f64; 3] {
        let mean = z.iter().sum::<f64>() / z.len().max(1) as f64;
        let q = analysis::ljung_box(z, thin, 10).map_or(0.0, |(q, _)| q);
        [rms(z).powi(2), mean, q]
    }

    fn from_mean_statistics([ms, mean, q]: [f64; 3]) -> Self {
        GapReference { whitened_rms: ms.max(0.0).sqrt(), mean, ljung_box_q: q }
    }
}

/// A gap must exceed what the estimator leaves on the fitted ship's own noisy replays by these
/// factors (RMS, Ljung–Box Q) or, for the mean, by three standard errors besides: DISCOVERY.md's
/// "~1.2" applied to the excess over the replays as well as to the whitened RMS itself, and for
/// Q the ratio the signature terms use for their shares ([`SIGNATURE_SHARE_RATIO_MIN`]).
const GAP_REFERENCE_RMS_RATIO: f64 = 1.2;

const GAP_REFERENCE_Q_RATIO: f64 = 2.0;

/// [`residual_gap`] judged against `reference`: each statistic that makes the gap must also
/// exceed the reference's, so a channel is a gap only where it holds more than the estimator
/// leaves in it with nothing missing (`None`: the absolute thresholds alone). Returns the gap and
/// the statistics that make it.
fn residual_gap_beyond(
    z: &[f64],
    rho: f64,
    thin: usize,
    reference: Option<&GapReference>,
) -> Option<(ResidualGap, Vec<&'static str>)> {
    let mut gap = residual_gap(z, rho, thin)?;
    if let Some(r) = reference {
        let [by_rms, by_mean, by_lb] = &mut gap.by;
        *by_rms &= gap.whitened_rms > GAP_REFERENCE_RMS_RATIO * r.whitened_rms;
        *by_mean &= (gap.mean - r.mean).abs() > 3.0 * gap.standard_error;
        *by_lb &= gap.ljung_box.is_some_and(|(q, _)| q > GAP_REFERENCE_Q_RATIO * r.ljung_box_q);
    }
    let by: Vec<&'static str> =
        ResidualGap::STATISTICS.into_iter().zip(gap.by).filter_map(|(n, b)| b.then_some(n)).collect();
    (!by.is_empty()).then_some((gap, by))
}

/// Regime of grid sample `i` of a run (DISCOVERY.md step 3).
fn regime(ship: &Ship, e: &Estimate, i: usize) -> &'static str {
    let u = e.u[i].hypot(e.v[i]).max(1e-6);
    let beta = (-e.v[i] / u).clamp(-1.0, 1.0).asin().to_degrees().abs();
    let heel = e.phi[i].to_degrees().abs();
    let rudder = e.delta[i].to_degrees().abs();
    let r_prime = (e.r[i] * ship.l / u).abs();
    // Scores against the thresholds of each regime (assumptions: 8° drift, 2° heel, 20° rudder,
    // r' 0.4 are the "high" ends of the IMO manoeuvres).
    let scores = [
        (beta / 8.0, "high drift"),
        (heel / 2.0, "high heel"),
        (rudder / 20.0, "large rudder"),
        (r_prime / 0.4, "high rate of turn"),
    ];
    let best = scores.iter().fold((0.0, "straight"), |a, b| if b.0 > a.0 { *b } else { a });
    if best.0 >= 1.0 {
        best.1
    } else if rudder < 2.0 && r_prime < 0.05 {
        "straight"
    } else {
        "moderate turn"
    }
}

/// The gaps of one run: per channel, windows of L/U0 where the whitened residual's RMS exceeds
/// 1.2 or its mean exceeds three standard errors.
pub(super) fn gaps(ship: &Ship, run: &str, e: &Estimate, z: &[f64], rho: f64) -> Vec<Value> {
    let n = e.len();
    if n == 0 {
        return Vec::new();
    }
    let dt = if n > 1 { e.t[1] - e.t[0] } else { 1.0 };
    let u0 = e.u[0].hypot(e.v[0]).max(1e-3);
    let w = ((ship.l / u0 / dt).round() as usize).clamp(4, n.max(4));
    let thin = analysis::thinning(e.half_width_s, dt);
    let mut out = Vec::new();
    for c in 0..4 {
        let series: Vec<f64> = (0..n).map(|i| z[i * 4 + c]).collect();
        if series.iter().all(|v| *v == 0.0) {
            continue;
        }
        let whitened_rms = rms(&series);
        let mean = series.iter().sum::<f64>() / n as f64;
        let se = 1.0 / analysis::n_eff(n, rho).sqrt();
        let lb = analysis::ljung_box(&series, thin, 10);
        let mut windows = Vec::new();
        let mut i = 0;
        while i < n {
            let j = (i + w).min(n);
            let seg = &series[i..j];
            let wr = rms(seg);
            let wm = seg.iter().sum::<f64>() / seg.len() as f64;
            let wse = 1.0 / analysis::n_eff(seg.len(), rho).sqrt();
            if wr > 1.2 || wm.abs() > 3.0 * wse {
                // Regime: the most common among the window's samples.
                let mut counts: Vec<(&str, usize)> = Vec::new();
                for k in i..j {
                    let r = regime(ship, e, k);
                    match counts.iter_mut().find(|x| x.0 == r) {
                        Some(x) => x.1 += 1,
                        None => counts.push((r, 1)),
                    }
                }
                let reg = counts.iter().max_by_key(|x| x.1).map_or("straight", |x| x.0);
                match windows.last_mut() {
                    Some(Value::Object(last)) if last["regime"] == reg && (last["t_end_s"].as_f64().unwrap_or(0.0) - e.t[i]).abs() < 1.5 * dt => {
                        last.insert("t_end_s".into(), json!(e.t[j - 1]));
                        let prev = last["whitened_rms"].as_f64().unwrap_or(0.0);
                        last.insert("whitened_rms".into(), json!(prev.max(wr)));
                    }
                    _ => windows.push(json!({"t_start_s": e.t[i], "t_end_s": e.t[j - 1], "regime": reg, "whitened_rms": wr, "mean": wm})),
                }
            }
            i = j;
        }
        let gap = whitened_rms > 1.2 || mean.abs() > 3.0 * se || lb.is_some_and(|(_, p)| p < 0.01);
        if gap {
            out.push(json!({
                "run": run,
                "channel": CHANNELS[c],
                "whitened_rms": whitened_rms,
                "mean": mean,
                "standard_error": se,
                "ljung_box_q": lb.map(|(q, _)| q),
                "ljung_box_p": lb.map(|(_, p)| p),
                "windows": windows,
                "regime": windows.iter().filter_map(|w| w["regime"].as_str()).next().unwrap_or("whole run"),
            }));
        }
    }
    out
}

/// Signals a left-over residual may follow (its "signature"): v', r', p' (non-dimensional), φ, δ,
/// ṙ, ṗ and a constant, one value per sample of the runs in `e_all`.
fn signature_series(e_all: &[Estimate], l: f64) -> [(&'static str, Vec<f64>); 8] {
    let mut out = [
        ("sway v", Vec::new()),
        ("yaw rate r", Vec::new()),
        ("roll rate p", Vec::new()),
        ("heel φ", Vec::new()),
        ("rudder δ", Vec::new()),
        ("yaw acceleration ṙ", Vec::new()),
        ("roll acceleration ṗ", Vec::new()),
        ("constant", Vec::new()),
    ];
    for e in e_all {
        for i in 0..e.len() {
            let u = e.u[i].hypot(e.v[i]).max(1e-6);
            let vals = [e.v[i] / u, e.r[i] * l / u, e.p[i] * l / u, e.phi[i], e.delta[i], e.dr[i], e.dp[i], 1.0];
            for (k, v) in vals.iter().enumerate() {
                out[k].1.push(*v);
            }
        }
    }
    out
}

/// The physical form a term of equation `channel` in `signature` has, where the pair has an
/// obvious one: what it looks like, not what it is (the KVLCC2 model's roll-rate yaw moment
/// leaves a yaw residual that follows the yaw acceleration, the form of an inertia error, because
/// its roll rate peaks where the yaw accelerates).
fn term_reading(channel: &str, signature: &str) -> Option<&'static str> {
    Some(match (channel, signature) {
        ("X" | "Y" | "N", "yaw acceleration ṙ") => "the form of an error of a mass, an added mass or the yaw inertia",
        ("K", "roll acceleration ṗ") => "the form of an error of the roll inertia",
        ("N", "roll rate p") => "the form of a yaw moment of the roll rate (N_p, not in the library)",
        ("K", "yaw rate r") => {
            "the form of a heel moment of the yaw rate (the turn's lateral forces acting at other heights than the one lever z_H)"
        }
        ("Y" | "N", "heel φ") => "the form of roll_coupling",
        ("Y" | "N" | "K", "rudder δ") => "the form of rudder_lift",
        ("Y" | "N", "constant") => "the form of rudder_offset or yaw_moment",
        _ => return None,
    })
}

/// The signature channel `c` of the whitened residual `z` (all channels interleaved) follows
/// most closely, by |cos|.
fn signature(series: &[(&'static str, Vec<f64>)], z: &[f64], c: usize) -> (String, f64) {
    let channel = channel_of(z, c);
    let mut best = ("", 0.0);
    for (n, v) in series {
        let cs = analysis::abs_cos(&channel, v);
        if cs > best.1 {
            best = (n, cs);
        }
    }
    (best.0.to_string(), best.1)
}

/// What each signature of `series` explains as a term of equation `c` alone, fitted to the
/// residual `z` (all channels interleaved, runs as `starts`): its ΔBIC, judged as the
/// selection judges an effect (the sum of squares over the four equations, on the effective
/// sample count of the residual it leaves), and the share of that sum of squares it takes, as
/// `[ΔBIC, share]` per signature, flattened.
fn signature_delta_bics(
    series: &[(&'static str, Vec<f64>)],
    z: &[f64],
    c: usize,
    starts: &[(usize, usize)],
) -> Vec<f64> {
    let rss0: f64 = z.iter().map(|x| x * x).sum();
    series
        .iter()
        .flat_map(|(_, v)| {
            let (gz, gg) =
                v.iter().enumerate().fold((0.0, 0.0), |(gz, gg), (i, g)| (gz + g * z[i * 4 + c], gg + g * g));
            if gg <= 0.0 || rss0 <= 0.0 {
                return [f64::NEG_INFINITY, 0.0];
            }
            let b = gz / gg;
            let mut res = z.to_vec();
            for (i, g) in v.iter().enumerate() {
                res[i * 4 + c] -= b * g;
            }
            let n_eff = analysis::n_eff(z.len(), analysis::ar1(&res, starts));
            [analysis::delta_bic(n_eff, rss0, rss0 - b * gz, 1), b * gz / rss0]
        })
        .collect()
}

/// Each equation's signature terms ([`signature_delta_bics`]) in the whitened residual `z` of
/// runs laid out as `starts`: `[equation][2 × signature]` ΔBIC, `[equation][2 × signature + 1]`
/// share.
fn signature_terms(series: &[(&'static str, Vec<f64>)], z: &[f64], starts: &[(usize, usize)]) -> Vec<Vec<f64>> {
    (0..4).map(|c| signature_delta_bics(series, z, c, starts)).collect()
}

/// A signature's term leaves an unexplained residual only if it takes this many times the share
/// of the residual's sum of squares it takes on the fitted ship's own noisy replays.
const SIGNATURE_SHARE_RATIO_MIN: f64 = 2.0;

/// Below this |cos| with the closest of the simple signatures a residual follows none of them.
const SIGNATURE_COS_MIN: f64 = 0.5;

/// What a residual left unexplained looks like: the simple signature it follows, or none when
/// even the closest is nearly orthogonal to it ("follows roll acceleration ṗ (|cos| 0.03)" said
/// nothing).
fn signature_text(sig: &str, cos: f64) -> String {
    if cos >= SIGNATURE_COS_MIN {
        format!("follows {sig} (|cos| {cos:.2})")
    } else {
        format!("follows no simple signature (closest {sig}, |cos| {cos:.2})")
    }
}

/// What the named set leaves, per equation: the whitened RMS before and after, and the
/// equations left unexplained with their signature and time windows.
pub(super) struct Left {
    pub unexplained: Vec<Value>,
    pub residual_rms: Vec<Value>,
    /// The lag-one autocorrelation of the residual left.
    pub rho_after: f64,
}

/// The unexplained residual (DISCOVERY.md step 8: "what is left is reported as an unexplained
/// residual with its channel and time signature").
///
/// A residual can hold a direction the fitted set does not explain without a whitened RMS
/// above 1.2: the KVLCC2 model's out-of-library roll-rate yaw moment, which lives in the
/// manoeuvres' transients, left the yaw equation at 0.85. So each equation's residual is also
/// fitted with each simple signature as a term of that equation alone; a term that earns more
/// than the selection's ΔBIC threshold and takes at least [`SIGNATURE_SHARE_RATIO_MIN`] times
/// the share of the residual it takes on the fitted ship's own replays of the runs with fresh
/// noise of the runs' noise models (the bias replicates' noise streams; without replicates,
/// the noise-free replays) leaves an unexplained residual. The replicates are the reference
/// because the estimator leaves signatures of its own: the heel equation's residual follows
/// the estimated roll acceleration (ΔBIC 60–100 in every protocol case, the noise of ṗ, a
/// second derivative of the heel, with the roll inertia), by 1.1–1.3 times its share on the
/// replicates, and that is no evidence of a missing effect. Neither residual has the smoother
/// offset taken off: both hold the smoother's own residual, each of its own motion.
///
/// The same replicates give each equation's gap statistics where nothing is missing (see
/// [`residual_gap_beyond`]), appended to its terms. Judged by the absolute thresholds alone,
/// 46 of the protocol's 210 effect runs listed an equation left without a term where the truth
/// was named and fitted; against the replicates, 37 (nineteenth session). Most of those left
/// are the KVLCC2 model's heel equation at 1.20–1.31 where its replicates give 1.00–1.02: the
/// data's noise against the noise model estimated from them, which no replay can reproduce.
pub(super) fn what_is_left(ctx: &Context, cur: &Current) -> Left {
    let (base, opt, starts) = (ctx.base, ctx.opt, &ctx.starts);
    let (ship, z_cur) = (&cur.fit.ship, &cur.fit.z);
    let thin = analysis::thinning(ctx.h, ctx.dt_grid);
    let rho_after = analysis::ar1(z_cur, starts);
    let series = signature_series(ctx.pb.ests, base.l);
    let data_terms = signature_terms(&series, z_cur, starts);
    let n_terms = 2 * series.len();
    let null_terms = bias::simulated_runs(ship, base, ctx.fit).and_then(|runs| {
        bias::refit_mean(&runs, &ctx.noise_models, opt.bias_replicates, opt.seed, |runs| {
            let e = ctx.estimates_of(runs)?;
            let p = ctx.problem_on(&e);
            let z = p.whitened(ship);
            let mut t = signature_terms(&signature_series(&e, base.l), &z, &p.run_starts());
            for (c, terms) in t.iter_mut().enumerate() {
                terms.extend(GapReference::statistics(&channel_of(&z, c), thin));
            }
            Some(t)
        })
    });
    let gap_reference: Option<Vec<GapReference>> = null_terms.as_ref().map(|null| {
        null.iter().map(|t| GapReference::from_mean_statistics([t[n_terms], t[n_terms + 1], t[n_terms + 2]])).collect()
    });
    let mut unexplained = Vec::new();
    let mut residual_rms = Vec::new();
    for c in 0..4 {
        let (before, after) = (channel_of(ctx.z_base, c), channel_of(z_cur, c));
        residual_rms.push(
            json!({"channel": CHANNELS[c], "whitened_rms_before": rms(&before), "whitened_rms_after": rms(&after)}),
        );
        let reference = gap_reference.as_ref().map(|r| &r[c]);
        let gap = residual_gap_beyond(&after, rho_after, thin, reference);
        // The signature whose term earns the most beyond the replicates' (none without them).
        let term = null_terms.as_ref().and_then(|null| {
            (0..series.len())
                .map(|k| (k, data_terms[c][2 * k], data_terms[c][2 * k + 1], null[c][2 * k + 1]))
                .filter(|&(_, d, share, share_null)| {
                    d > analysis::DELTA_BIC_MIN && share > SIGNATURE_SHARE_RATIO_MIN * share_null
                })
                .max_by(|a, b| (a.2 - a.3).total_cmp(&(b.2 - b.3)))
        });
        if gap.is_none() && term.is_none() {
            continue;
        }
        let (wr, mean, lb, by) = match gap {
            Some((ResidualGap { whitened_rms, mean, ljung_box, .. }, by)) => (whitened_rms, mean, ljung_box, by),
            None => (rms(&after), after.iter().sum::<f64>() / after.len().max(1) as f64, None, Vec::new()),
        };
        let (sig, cs) = signature(&series, z_cur, c);
        let mut windows = Vec::new();
        for (k, (m, e)) in ctx.fit.iter().zip(ctx.pb.ests).enumerate() {
            let (s, n) = starts[k];
            for g in gaps(base, &m.file, e, &z_cur[s * 4..(s + n) * 4], rho_after) {
                if g["channel"] == CHANNELS[c] {
                    windows.push(json!({"run": g["run"], "windows": g["windows"]}));
                }
            }
        }
        unexplained.push(json!({
            "channel": CHANNELS[c],
            "whitened_rms": wr,
            "mean": mean,
            "ljung_box_q": lb.map(|(q, _)| q),
            "ljung_box_p": lb.map(|(_, p)| p),
            "gap_by": by,
            "on_own_replays": reference.map(|r| json!({
                "whitened_rms": r.whitened_rms, "mean": r.mean, "ljung_box_q": r.ljung_box_q,
            })),
            "signature": signature_text(&sig, cs),
            "follows": sig,
            "follows_cos": cs,
            "term": term.map(|(k, d, share, share_null)| json!({
                "signature": series[k].0, "delta_bic": d, "share": share, "share_on_own_replays": share_null,
                "reading": term_reading(CHANNELS[c], series[k].0),
            })),
            "windows": windows,
        }));
    }
    Left { unexplained, residual_rms, rho_after }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::discover::rng::Rng;

    /// A channel is a gap only where it holds more than the estimator leaves on the fitted ship's
    /// own replays: white noise at 1.3 is a gap against a reference of 1.0, not against one of
    /// 1.15; a mean of 0.3 is one against a reference mean of 0, not against one of 0.3.
    #[test]
    fn a_gap_must_exceed_what_the_estimator_leaves_on_its_own_replays() {
        let mut rng = Rng::new(7);
        let white: Vec<f64> = (0..4000).map(|_| rng.normal()).collect();
        let reference = |whitened_rms: f64, mean: f64| GapReference { whitened_rms, mean, ljung_box_q: 10.0 };
        let loud: Vec<f64> = white.iter().map(|x| 1.3 * x).collect();
        let (_, by) = residual_gap_beyond(&loud, 0.0, 1, None).expect("a gap by the absolute rule");
        assert_eq!(by, ["whitened RMS"]);
        assert!(residual_gap_beyond(&loud, 0.0, 1, Some(&reference(1.0, 0.0))).is_some());
        assert!(residual_gap_beyond(&loud, 0.0, 1, Some(&reference(1.15, 0.0))).is_none());
        let biased: Vec<f64> = white.iter().map(|x| x + 0.3).collect();
        let (_, by) = residual_gap_beyond(&biased, 0.0, 1, Some(&reference(1.0, 0.0))).expect("a biased channel");
        assert_eq!(by, ["mean"]);
        assert!(residual_gap_beyond(&biased, 0.0, 1, Some(&reference(1.0, 0.3))).is_none());
        assert!(residual_gap_beyond(&white, 0.0, 1, None).is_none(), "white unit noise is no gap");
    }

    /// A signature put into one equation's residual is found there, as a share of the pooled sum
    /// of squares; noise and the other equations give it nothing.
    #[test]
    fn a_signature_term_is_found_in_its_own_equation_only() {
        let n = 2000;
        let mut rng = Rng::stream(7, 0);
        let wave: Vec<f64> = (0..n).map(|i| (i as f64 * 0.05).sin()).collect();
        let series = [("wave", wave.clone()), ("constant", vec![1.0; n])];
        // Unit white noise in all four equations, plus 0.5 × the wave in the yaw equation.
        let mut z: Vec<f64> = (0..4 * n).map(|_| rng.normal()).collect();
        for (i, w) in wave.iter().enumerate() {
            z[i * 4 + 2] += 0.5 * w;
        }
        let starts = [(0, n)];
        let yaw = signature_delta_bics(&series, &z, 2, &starts);
        // The wave's mean square is 1/2: 0.125 of the 4.125 per sample the four equations hold.
        assert!(yaw[0] > 100.0 && (yaw[1] - 0.125 / 4.125).abs() < 0.005, "{yaw:?}");
        // A constant, and the wave in the sway equation, explain only noise: below the threshold.
        let sway = signature_delta_bics(&series, &z, 1, &starts);
        for d in [yaw[2], sway[0], sway[2]] {
            assert!(d < analysis::DELTA_BIC_MIN, "{yaw:?} {sway:?}");
        }
    }
}
