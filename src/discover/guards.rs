//! The rules a selected set must pass before it is named: the interval rule (its 95 %
//! interval must exclude the baseline value), the replay guard (its replays must not steer
//! worse than the baseline's, DISCOVERY.md step 8) and the equations' consistency (see
//! [`consistency`]).

use super::analysis::{self, Problem};
use super::estimate;
use super::rng::Rng;
use super::{Context, Current, SetFit, bias, consistency, output_error};
use crate::data::Measured;
use crate::data::compare::compare;
use crate::model::Ship;
use serde_json::{Map, Value, json};

/// The interval rule (not in DISCOVERY.md): an effect in `kept` whose 95 % interval holds its
/// baseline value in every parameter is dropped and the rest refitted (`fitted`, as
/// [`Context::refit`] returns it). The selection saw it, but the data do not tell its size from
/// no change (on the KVLCC2 model's N'_v × 1.3, an N'_rrr × 0.81 with the interval 0.45 … 1.31
/// next to a split N'_v + N'_r). One at a time, the least clear first, because a confusable partner left in the
/// fit widens the other's interval. The intervals are those the report gives
/// ([`analysis::interval_offsets`], each offset × `interval_scale`); `exempt` effects are not
/// judged; at most `max_drops` are dropped. Returns what was dropped, for the report.
pub(super) fn drop_unclear(
    ctx: &Context,
    kept: &mut Vec<usize>,
    exempt: &[usize],
    fitted: &mut SetFit,
    max_drops: usize,
    interval_scale: f64,
) -> Vec<Value> {
    let (cands, base_vals, opt) = (ctx.cands, &ctx.base_vals, ctx.opt);
    let mut dropped = Vec::new();
    while !kept.is_empty() && dropped.len() < max_drops {
        let SetFit { vals, z, jac, .. } = &*fitted;
        let offsets: Vec<(f64, f64)> =
            analysis::interval_offsets(jac, z, &ctx.starts, ctx.block, opt.seed, opt.ci_resamples)
                .into_iter()
                .map(|(lo, hi)| (interval_scale * lo, interval_scale * hi))
                .collect();
        let widths: Vec<usize> = kept.iter().map(|&i| cands[i].params.len()).collect();
        if offsets.len() != widths.iter().sum::<usize>() {
            break;
        }
        let first_column = |k: usize| widths[..k].iter().sum::<usize>();
        let clearance = |k: usize| {
            let i = kept[k];
            let cols = &offsets[first_column(k)..first_column(k) + widths[k]];
            cols.iter()
                .enumerate()
                .map(|(j, &(to_lo, to_hi))| baseline_clearance(vals[i][j], base_vals[i][j], to_lo, to_hi))
                .fold(0.0, f64::max)
        };
        let unclear = (0..kept.len())
            .filter(|&k| !exempt.contains(&kept[k]))
            .map(|k| (k, clearance(k)))
            .filter(|(_, c)| *c <= 1.0)
            .min_by(|a, b| a.1.total_cmp(&b.1));
        let Some((k, _)) = unclear else { break };
        let (i, c0) = (kept[k], first_column(k));
        let named = |x: &[f64]| -> Map<String, Value> {
            cands[i].params.iter().zip(x).map(|(p, v)| (p.name.to_string(), json!(v))).collect()
        };
        let ci: Map<String, Value> = cands[i]
            .params
            .iter()
            .zip(vals[i].iter().zip(&offsets[c0..]))
            .map(|(p, (v, (lo, hi)))| (p.name.to_string(), json!([v + lo, v + hi])))
            .collect();
        dropped.push(
            json!({"effect": cands[i].key, "values": named(&vals[i]), "baseline": named(&base_vals[i]), "ci95": ci}),
        );
        kept.remove(k);
        *fitted = ctx.refit(kept);
    }
    dropped
}

/// How clearly a fitted value θ̂ is away from its baseline θ₀, given its 95 % interval
/// θ̂ + `to_lo` … θ̂ + `to_hi`: |θ̂ − θ₀| over the interval's half on θ₀'s side. Above 1 the
/// interval excludes θ₀.
pub(super) fn baseline_clearance(value: f64, baseline: f64, to_lo: f64, to_hi: f64) -> f64 {
    let half = if baseline < value { -to_lo } else { to_hi };
    if half > 0.0 { (value - baseline).abs() / half } else { f64::INFINITY }
}

/// The largest [`replay_steering_cost`] a named set may have: twice the baseline's mean square
/// (about 40 % more RMS) — a choice, not from DISCOVERY.md. Not less: an open-loop replay of a
/// noisy run wanders with the rudder noise, so even the right effect at the right size moves
/// the cost by ±50 % when the effect is small (the protocol's 5 m/s wind on the Otello: 1.2 to
/// 1.5) — the guard can only catch a set that clearly steers worse (on the MARIN runs, Y'_r ×
/// 0.36 from the inverse dynamics: 5.1).
pub const REPLAY_STEERING_COST_MAX: f64 = 2.0;

/// Levenberg–Marquardt iterations of the output-error refit the replay guard tries before it
/// drops an effect.
pub const REPLAY_RESCUE_ITERATIONS: usize = 6;

/// Heading and yaw-rate RMS of `ship`'s replays of `runs` (trimmed as in [`super::resimulate`]), per
/// run; `None` if a replay cannot be set up. A replay that ends early (a ship that runs away,
/// as the measured one may have done) counts over the part it ran.
pub(super) fn steering_rms(ship: &Ship, runs: &[(Measured, [f64; 7])]) -> Option<Vec<[f64; 2]>> {
    runs.iter()
        .map(|(m, fl)| {
            let c = compare(ship, &estimate::trimmed(m, fl[6])).ok()?;
            let rms = |key: &str| c.channels.iter().find(|ch| ch.channel.key() == key).map(|ch| ch.rms);
            Some([rms("heading")?, rms("yaw_rate")?])
        })
        .collect()
}

/// How much worse a ship steers than the baseline in replays: the geometric mean over runs and
/// the two channels (heading, yaw rate) of (RMS / baseline RMS)², 1 for the baseline itself.
/// Each run and channel weighs alike whatever its units and size, and a ratio and its inverse
/// cancel: an open-loop zig-zag replay is so sensitive to the rudder noise that the truth's own
/// replay of one run can stray 2.8 times as far as the baseline's (the protocol's KVLCC2 with a
/// 2 s steering delay, seed 1, 10°/10° to starboard) while it is closer on all the others, and
/// an arithmetic mean would let that one run decide.
pub fn replay_steering_cost(base: &[[f64; 2]], ship: &[[f64; 2]]) -> f64 {
    let logs: Vec<f64> = base
        .iter()
        .zip(ship)
        .flat_map(|(b, s)| (0..2).map(move |k| if b[k] > 0.0 { 2.0 * (s[k] / b[k]).ln() } else { 0.0 }))
        .collect();
    (logs.iter().sum::<f64>() / logs.len().max(1) as f64).exp()
}

/// What the replay guard did.
pub(super) struct ReplayGuard {
    /// The effects dropped, each with the set's replay steering cost when it was.
    pub rejected: Vec<(String, f64)>,
    /// The set's cost before and after an output-error refit rescued it.
    pub rescued: Option<(f64, f64)>,
    /// The replay steering cost of the set let through (none if nothing was kept).
    pub kept_cost: Option<f64>,
}

/// Replay guard (DISCOVERY.md step 8, validation by replay). The inverse-dynamics residual
/// weighs the four equations by their noise; a replay shows what the ship then does. A set
/// whose replays of the fit runs steer worse than the baseline's (heading and yaw rate, see
/// [`replay_steering_cost`]) has not carried over to the motion: its last-selected effect is
/// dropped and the rest refitted, until the set steers no worse or is empty.
///
/// Before an effect is dropped, its values are refitted by output error (the inverse
/// dynamics' values can be biased by the smoother: a 0.3 s steering delay of the KVLCC2
/// model comes out at 0.4–0.46 s); the refitted set is kept if it then steers better than
/// the baseline.
pub(super) fn replay_guard(ctx: &Context, cur: &mut Current) -> ReplayGuard {
    let (base, pb, opt) = (ctx.base, &ctx.pb, ctx.opt);
    let runs = &ctx.replay_runs;
    let mut guard = ReplayGuard { rejected: Vec::new(), rescued: None, kept_cost: None };
    let Some(base_rms) = steering_rms(base, runs) else { return guard };
    let cost_of = |ship: &Ship| steering_rms(ship, runs).map_or(f64::INFINITY, |r| replay_steering_cost(&base_rms, &r));
    while let Some(&last) = cur.kept.last() {
        let cost = cost_of(&cur.fit.ship);
        guard.kept_cost = Some(cost);
        if cost <= REPLAY_STEERING_COST_MAX {
            break;
        }
        let (set, x0) = ctx.kept_set(cur);
        if let Some(r) = output_error::refine(base, &set, &x0, runs, REPLAY_RESCUE_ITERATIONS) {
            let refitted = analysis::ship_with(base, &set, &r.values);
            let cost_refitted = cost_of(&refitted);
            // A refit that steers better only by going back to the baseline has rescued
            // nothing: every effect must stay clear of its baseline value in some parameter
            // by the interval the report will give it (the interval rule, for the values the
            // rescue gives): the block bootstrap's about the refitted values widened by the
            // output-error one, as `name_effects` widens it. On a noise-free Otello zig-zag a
            // 0.65 s steering delay came back as 0.003 s, 95 % −0.27 … 0.18 s, and was named; on
            // the noise-free zig-zags to both sides the output-error interval alone (the replays
            // match almost exactly) cleared 0.0034 s, which the report gave as −0.09 … 0.10 s.
            let z_refitted = pb.whitened(&refitted);
            let boot = analysis::interval_offsets(
                &cur.fit.jac,
                &z_refitted,
                &ctx.starts,
                ctx.block,
                opt.seed,
                opt.ci_resamples,
            );
            let clear_of_baseline = |k: usize, i: usize| {
                let first: usize = set[..k].iter().map(|c| c.params.len()).sum();
                (0..ctx.cands[i].params.len()).any(|j| {
                    let w = output_error::half_width_95(r.covariance.as_ref(), first + j).unwrap_or(0.0);
                    let (to_lo, to_hi) = boot.get(first + j).copied().unwrap_or((0.0, 0.0));
                    baseline_clearance(r.values[k][j], ctx.base_vals[i][j], to_lo.min(-w), to_hi.max(w)) > 1.0
                })
            };
            let all_clear = cur.kept.iter().enumerate().all(|(k, &i)| clear_of_baseline(k, i));
            if cost_refitted <= 1.0 && all_clear {
                for (k, &i) in cur.kept.iter().enumerate() {
                    cur.fit.vals[i] = r.values[k].clone();
                }
                cur.fit.ship = refitted;
                cur.fit.z = pb.whitened(&cur.fit.ship);
                cur.oe_half_widths = (0..set.iter().map(|c| c.params.len()).sum())
                    .map(|j| output_error::half_width_95(r.covariance.as_ref(), j))
                    .collect();
                guard.rescued = Some((cost, cost_refitted));
                guard.kept_cost = Some(cost_refitted);
                break;
            }
        }
        guard.rejected.push((ctx.keys[last].clone(), cost));
        cur.kept.pop();
        cur.fit = ctx.refit(&cur.kept);
    }
    guard
}

/// Cross-equation consistency (see `consistency`): each kept one-parameter effect without a
/// confusable partner is fitted on each equation alone, against the same on the fitted ship's
/// noise-free replays. An effect the equations contradict stands in for something outside the
/// library: it is dropped and the rest refitted. Returns the checks made, and what the interval
/// rule then dropped (`exempt` not judged; only without the bias correction, which applies the
/// rule itself).
pub(super) fn cross_equation_consistency(
    ctx: &Context,
    cur: &mut Current,
    exempt: &[usize],
) -> (Vec<consistency::Check>, Vec<Value>) {
    let (base, cands, opt) = (ctx.base, ctx.cands, ctx.opt);
    let mut checks = Vec::new();
    if !cur.kept.is_empty() {
        let replay_ests = bias::simulated_runs(&cur.fit.ship, base, ctx.fit).and_then(|runs| ctx.estimates_of(&runs));
        if let Some(ests_sim) = &replay_ests {
            let pb_sim = ctx.problem_on(ests_sim);
            let z_sim = pb_sim.whitened(&cur.fit.ship);
            // The confidence intervals' block resamples (the same streams, 5000 + b), one set for
            // every effect checked.
            let resamples: Vec<Vec<usize>> = (0..opt.selection_resamples)
                .map(|b| analysis::block_resample(&ctx.starts, ctx.block, &mut Rng::stream(opt.seed, 5000 + b as u64)))
                .collect();
            let all_rows_sim: Vec<usize> = (0..pb_sim.samples()).collect();
            let alone = |i: usize| ctx.set_members[i].iter().all(|&m| m == i);
            for &i in cur.kept.iter().filter(|&&i| cands[i].params.len() == 1 && alone(i)) {
                let fingerprint = |p: &Problem, z: &[f64]| {
                    let (c, v) = (std::slice::from_ref(&cands[i]), std::slice::from_ref(&cur.fit.vals[i]));
                    analysis::fingerprints(p, &cur.fit.ship, c, v, z).remove(0).remove(0)
                };
                let d = cur.fit.vals[i][0] - ctx.base_vals[i][0];
                let (g, g_sim) = (fingerprint(&ctx.pb, &cur.fit.z), fingerprint(&pb_sim, &z_sim));
                let data = consistency::channel_estimates(&g, &cur.fit.z, d, &ctx.all_rows);
                let replays = consistency::channel_estimates(&g_sim, &z_sim, d, &all_rows_sim);
                let sd = consistency::bootstrap_sd(&g, &cur.fit.z, d, &resamples);
                checks.push(consistency::check(&ctx.keys[i], &data, &replays, &sd));
            }
        }
    }
    let mut dropped = Vec::new();
    let contradicted: Vec<&str> = checks.iter().filter(|c| !c.passes()).map(|c| c.effect.as_str()).collect();
    if !contradicted.is_empty() {
        cur.kept.retain(|&i| !contradicted.contains(&ctx.keys[i].as_str()));
        cur.fit = ctx.refit(&cur.kept);
        // Without the rejected effect, another may no longer be told from no change (on the
        // KVLCC2 model's N'_v × 1.3, an N'_rrr next to the rejected rudder lift).
        if !opt.bias_correction {
            dropped = drop_unclear(ctx, &mut cur.kept, exempt, &mut cur.fit, usize::MAX, 1.0);
        }
    }
    (checks, dropped)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_baseline_value_inside_the_interval_is_not_cleared() {
        // θ̂ = 0.8 with the interval 0.45 … 1.30: the baseline 1 lies inside, 0.4 of the way to 1.30.
        let c = baseline_clearance(0.8, 1.0, -0.35, 0.5);
        assert!((c - 0.4).abs() < 1e-12 && c <= 1.0, "{c}");
        // The same interval about 1.16 (1.11 … 1.20) excludes 1: cleared on the low side.
        let c = baseline_clearance(1.16, 1.0, -0.05, 0.04);
        assert!((c - 3.2).abs() < 1e-12, "{c}");
        // An additive effect at 0 (its baseline): never cleared; a degenerate interval always is.
        assert_eq!(baseline_clearance(0.0, 0.0, -0.1, 0.1), 0.0);
        assert_eq!(baseline_clearance(0.3, 0.0, 0.0, 0.0), f64::INFINITY);
    }

    #[test]
    fn replay_steering_cost_weighs_runs_and_channels_alike() {
        let base = [[2.0, 0.05], [8.0, 0.2]];
        assert_eq!(replay_steering_cost(&base, &base), 1.0);
        // The first run's heading RMS doubled: (4 · 1 · 1 · 1)^(1/4), whatever the units.
        assert!((replay_steering_cost(&base, &[[4.0, 0.05], [8.0, 0.2]]) - 2f64.sqrt()).abs() < 1e-12);
        assert!((replay_steering_cost(&base, &[[2.0, 0.05], [8.0, 0.4]]) - 2f64.sqrt()).abs() < 1e-12);
        // One run twice as far, another half as far: even.
        assert!((replay_steering_cost(&base, &[[4.0, 0.05], [4.0, 0.2]]) - 1.0).abs() < 1e-12);
        // Better everywhere: below 1.
        assert!(replay_steering_cost(&base, &[[1.0, 0.025], [4.0, 0.1]]) < 1.0);
    }
}
