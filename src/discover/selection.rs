//! Forward selection and stability selection (DISCOVERY.md step 6): which effects of the
//! library the inverse-dynamics residual asks for, judged by ΔBIC on the effective sample count
//! and confirmed by a block bootstrap; before it, the smoother's own residual and the parameters
//! of a separable effect the data do not pay for.

use super::analysis::{self, Problem};
use super::bias;
use super::estimate::{Estimate, estimate};
use super::library::{CHANNELS, Candidate, Propulsion};
use super::rng::Rng;
use super::{Context, SetFit};
use crate::data::Measured;
use crate::model::Ship;
use serde_json::{Value, json};

/// Relative change of each equation's residual sum of squares from `before` to `after` (stacked
/// X, Y, N, K per sample): −0.8 is 80 % less. Zero for an equation without residual (the heel
/// without a roll model). A selection step is judged on all four together, so an effect can win
/// on one equation while it makes another worse; this shows it.
fn channel_change(before: &[f64], after: &[f64]) -> [f64; 4] {
    let per_channel = |v: &[f64]| {
        let mut a = [0.0; 4];
        for (i, x) in v.iter().enumerate() {
            a[i % 4] += x * x;
        }
        a
    };
    let (b, a) = (per_channel(before), per_channel(after));
    std::array::from_fn(|c| if b[c] > 0.0 { a[c] / b[c] - 1.0 } else { 0.0 })
}

/// The smoother's own residual on the fit runs, whitened: the inverse-dynamics residual of the
/// baseline on its own noise-free replays of the runs (their inputs and initial states), through
/// the same estimator. An exact estimator would leave zero there. The local cubic does not: its
/// slope and curvature kernels are not its value kernel, so where the motion changes quickly
/// (the rudder swings of a zig-zag) the accelerations and the forces of the smoothed states
/// disagree by a residual that has nothing to do with the ship. With r and ṙ from a recorded
/// yaw rate that residual is a large part of what the yaw equation shows: on the Otello's large
/// roll coupling (seed 1) it is 2.1e-5 of the yaw residual's 4.7e-5 RMS, a steering delay
/// explains 70 % of its sway part, and N'_v (27 % of the residual, against the truth's 23 %)
/// stood in for the roll coupling; taken off, the truth explains 35 % and N'_v 33 %. The fit
/// runs' replays differ from the measured motion by what the missing effect does, so this
/// takes off the smoother's residual of a nearby motion: exact for no effect, first-order
/// otherwise. Empty (no offset) if a replay fails or ends before its run.
pub(super) fn smoother_offset(
    base: &Ship,
    prop: Propulsion,
    fit: &[Measured],
    ests: &[Estimate],
    h: f64,
    sigma: [f64; 4],
) -> Vec<f64> {
    let Some(runs) = bias::simulated_runs(base, base, fit) else { return Vec::new() };
    let mut out = Vec::with_capacity(ests.iter().map(|e| e.len() * 4).sum());
    for (m, e) in runs.iter().zip(ests) {
        let sim = estimate(base, m, h);
        // The replay's grid is the simulation's output step; the run's may be another (MARIN's
        // records): the replay's residual is interpolated linearly onto the run's times.
        let covers = |t: &[f64]| {
            let tol = 0.5 * analysis::grid_step(std::slice::from_ref(&sim)).max(1e-9);
            sim.len() > 1 && sim.t[0] <= t[0] + tol && t[t.len() - 1] <= sim.t[sim.len() - 1] + tol
        };
        if e.is_empty() || !covers(&e.t) {
            return Vec::new();
        }
        let z = Problem { ests: std::slice::from_ref(&sim), prop, sigma }.whitened(base);
        let mut j = 0;
        for &t in &e.t {
            while j + 2 < sim.len() && sim.t[j + 1] < t {
                j += 1;
            }
            let w = ((t - sim.t[j]) / (sim.t[j + 1] - sim.t[j])).clamp(0.0, 1.0);
            // The heel equation's is left: its smoother is a fraction of a roll period wide,
            // and a heel effect (roll damping × 2) changes the roll motion, and with it that
            // smoother's residual, far more than the replay can stand in for.
            for c in 0..3 {
                out.push((1.0 - w) * z[j * 4 + c] + w * z[(j + 1) * 4 + c]);
            }
            out.push(0.0);
        }
    }
    out
}

/// `z` less `offset` (none if empty).
pub(super) fn less(z: &[f64], offset: &[f64]) -> Vec<f64> {
    if offset.is_empty() { z.to_vec() } else { z.iter().zip(offset).map(|(a, b)| a - b).collect() }
}

/// Holds at their baseline value the parameters of a separable effect ([`Candidate::separable`])
/// that the data do not pay for: each non-empty subset of the effect's parameter columns in
/// `g` is fitted alone to the baseline residual `z` (runs laid out as `starts`) as the
/// selection's first step would, and where a subset earns a larger ΔBIC than all of them, and
/// enough to be selected, the candidate keeps only that subset (its columns in `g` too).
/// Returns what was held, with the two ΔBICs. Where the effect earns too little to be selected,
/// which of its parameters the noise favours says nothing, and both stay free (on the MARIN
/// runs the roll coupling earns ΔBIC 1.1 with Y'_φ alone, −1.4 with both).
///
/// BIC charges ln n_eff for each parameter (about 7 on the protocol's runs), so an effect
/// of two coefficients of which the data hold one loses that much against a one-coefficient
/// rival. On the Otello with N'_φ = 0.02 and Y'_φ = 0 the roll coupling with both earned ΔBIC
/// 92.5 against N'_v's 91.4 (|cos| 0.89), and the resamples split 0.6 / 0.4 between them: no
/// name. With N'_φ alone, 99.4, inclusion 0.9 (twenty-second session). The choice is made once,
/// at the baseline; derivative corrections are one coefficient each already.
pub(super) fn hold_unpaid_parameters(
    cands: &mut [Candidate],
    g: &mut [Vec<Vec<f64>>],
    z: &[f64],
    starts: &[(usize, usize)],
) -> Vec<Value> {
    let rows: Vec<usize> = (0..z.len() / 4).collect();
    let (_, rss0, _) = analysis::lstsq(&[], z, &rows);
    let gain = |cols: &[&Vec<f64>]| analysis::step_delta_bic(cols, z, &rows, starts, rss0, cols.len()).0;
    let mut held = Vec::new();
    for (c, gc) in cands.iter_mut().zip(g.iter_mut()) {
        let p = c.params.len();
        if !c.separable() || p < 2 || gc.iter().all(|col| col.iter().all(|x| *x == 0.0)) {
            continue;
        }
        let subsets = (1..1usize << p).map(|m| (0..p).filter(|j| m >> j & 1 == 1).collect::<Vec<_>>());
        let scored: Vec<(Vec<usize>, f64)> = subsets
            .map(|keep| {
                let d = gain(&keep.iter().map(|&j| &gc[j]).collect::<Vec<_>>());
                (keep, d)
            })
            .collect();
        // The last mask is every parameter.
        let full = scored.last().map_or(f64::NAN, |s| s.1);
        let Some((keep, d)) = scored.iter().filter(|s| s.1.is_finite()).max_by(|a, b| a.1.total_cmp(&b.1)) else {
            continue;
        };
        if keep.len() < p && *d > full && *d > analysis::DELTA_BIC_MIN {
            let reduced = c.keeping(keep);
            held.push(json!({
                "effect": c.key,
                "held": reduced.held.iter().map(|(n, v)| json!({"param": n, "value": v})).collect::<Vec<_>>(),
                "delta_bic_all": full,
                "delta_bic_kept": d,
            }));
            *gc = keep.iter().map(|&j| gc[j].clone()).collect();
            *c = reduced;
        }
    }
    held
}

/// What the forward selection chose and the fit it ended at.
pub(super) struct Selection {
    /// The candidates selected, in order.
    pub sel: Vec<usize>,
    /// Each one's ΔBIC at its step.
    pub delta_bic: Vec<f64>,
    /// Each one's change of every equation's residual sum of squares at its step.
    pub change: Vec<[f64; 4]>,
    /// Every candidate's ΔBIC at the first step (NaN where it was not tried).
    pub first_step: Vec<f64>,
    /// The inertia rival that stopped the selection, for the report.
    pub inertia_rival: Option<Value>,
    /// The fit of the selected effects, and the fingerprints there.
    pub fit: SetFit,
    pub g: Vec<Vec<Vec<f64>>>,
}

/// The inertia rivals: each of the surge, sway and yaw equations' measured acceleration,
/// whitened, the direction an error of that equation's mass, added mass or inertia leaves in
/// its residual (F = m a). An effect that explains its main equation no better than that is
/// not named: the library does not hold the inertias, and would take their error in their
/// place (the null case with the added masses and k_zz 5 % off named a steering delay and a
/// rudder lift before this).
fn inertia_rivals(pb: &Problem) -> Vec<Vec<f64>> {
    (0..3)
        .map(|c| {
            let mut col = vec![0.0; pb.samples() * 4];
            let mut s = 0;
            for e in pb.ests {
                for i in 0..e.len() {
                    let a = [e.du[i], e.dv[i], e.dr[i]][c];
                    col[s * 4 + c] = if pb.sigma[c] > 0.0 { a / pb.sigma[c] } else { 0.0 };
                    s += 1;
                }
            }
            col
        })
        .collect()
}

/// Greedy forward selection (DISCOVERY.md steps 6–8), each addition followed by the nonlinear
/// fit of all selected effects and new fingerprints at the fitted ship. `g0` are the
/// fingerprints at the baseline; the steps are judged on the residual less `offset`, the
/// smoother's own ([`smoother_offset`]). The selection stops where no effect earns ΔBIC > 10,
/// or where the best one explains its main equation no better than that equation's inertia
/// rival ([`inertia_rivals`]).
pub(super) fn forward(ctx: &Context, g0: &[Vec<Vec<f64>>], offset: &[f64]) -> Selection {
    let (pb, base, cands, opt) = (&ctx.pb, ctx.base, ctx.cands, ctx.opt);
    let (starts, all_rows, keys) = (&ctx.starts, &ctx.all_rows, &ctx.keys);
    let mut sel: Vec<usize> = Vec::new();
    let mut fit = SetFit { vals: ctx.base_vals.clone(), ship: base.clone(), z: ctx.z_base.to_vec(), jac: Vec::new() };
    let mut g_cur = g0.to_vec();
    let mut dbic: Vec<f64> = Vec::new();
    let mut sel_change: Vec<[f64; 4]> = Vec::new();
    let mut first_bic = Vec::new();
    let rivals = inertia_rivals(pb);
    let mut inertia_rival: Option<Value> = None;
    for round in 0..opt.max_effects {
        let z_sel = less(&fit.z, offset);
        // Linearised at the current fit: the residual `fit.z` plus what the selected effects now
        // explain is what the baseline leaves; test adding each remaining effect.
        let allowed: Vec<bool> = (0..cands.len()).map(|i| !sel.contains(&i)).collect();
        let mut best: Option<(usize, f64, [f64; 4])> = None;
        let cols_sel: Vec<&Vec<f64>> = sel.iter().flat_map(|&s| g_cur[s].iter()).collect();
        let (_, rss_sel, res_sel) = analysis::lstsq(&cols_sel, &z_sel, all_rows);
        let mut bics = vec![f64::NAN; cands.len()];
        for e in 0..cands.len() {
            if !allowed[e] || g_cur[e].iter().all(|c| c.iter().all(|x| *x == 0.0)) {
                continue;
            }
            let cols: Vec<&Vec<f64>> = cols_sel.iter().copied().chain(g_cur[e].iter()).collect();
            let (d, _, res) = analysis::step_delta_bic(&cols, &z_sel, all_rows, starts, rss_sel, g_cur[e].len());
            bics[e] = d;
            if d.is_finite() && best.as_ref().is_none_or(|b| d > b.1) {
                best = Some((e, d, channel_change(&res_sel, &res)));
            }
        }
        if round == 0 {
            first_bic = bics.clone();
        }
        let Some((e, d, change)) = best.filter(|b| b.1 > analysis::DELTA_BIC_MIN) else { break };
        // The rival in the equation the effect improves most (relative RSS change); none for an
        // effect whose main equation is the heel's (the roll inertia is no rival to a heel effect
        // whose fingerprint the sway and yaw equations barely see).
        let main_channel = (0..4).min_by(|&a, &b| change[a].total_cmp(&change[b])).unwrap();
        // The effect must beat it on the residual with and without the smoother's offset: the
        // offset is the smoother's residual of the baseline's replays, not of the measured
        // motion, and an inertia error lies along the very acceleration the smoother's residual
        // follows.
        if opt.inertia_rival && main_channel < 3 {
            // ΔBIC of the selected columns plus `extra` over the selected ones (RSS `rss0`) on `z`.
            let gain = |z: &[f64], rss0: f64, extra: &[&Vec<f64>]| {
                let cols: Vec<&Vec<f64>> = cols_sel.iter().copied().chain(extra.iter().copied()).collect();
                analysis::step_delta_bic(&cols, z, all_rows, starts, rss0, extra.len()).0
            };
            let rival = &[&rivals[main_channel]];
            // On the offset residual the effect's ΔBIC is the `d` it won with.
            let mut duels = vec![(gain(&z_sel, rss_sel, rival), d)];
            if !offset.is_empty() {
                let (_, rss0, _) = analysis::lstsq(&cols_sel, &fit.z, all_rows);
                let effect: Vec<&Vec<f64>> = g_cur[e].iter().collect();
                duels.push((gain(&fit.z, rss0, rival), gain(&fit.z, rss0, &effect)));
            }
            if let Some((rival, effect)) = duels.into_iter().find(|(rival, effect)| rival >= effect) {
                inertia_rival = Some(json!({
                    "step": round, "channel": CHANNELS[main_channel], "delta_bic": rival,
                    "best_effect": keys[e], "best_delta_bic": effect,
                }));
                break;
            }
        }
        sel.push(e);
        dbic.push(d);
        sel_change.push(change);
        let set: Vec<&Candidate> = sel.iter().map(|&i| &cands[i]).collect();
        let x0: Vec<Vec<f64>> = sel.iter().map(|&i| fit.vals[i].clone()).collect();
        let (x, z, j) = analysis::lm_fit(pb, base, &set, &x0, opt.lm_iterations);
        for (k, &i) in sel.iter().enumerate() {
            fit.vals[i] = x[k].clone();
        }
        fit.ship = base.clone();
        for &i in &sel {
            cands[i].apply_in_place(&mut fit.ship, base, &fit.vals[i]);
        }
        fit.z = z;
        fit.jac = j;
        g_cur = analysis::fingerprints(pb, &fit.ship, cands, &fit.vals, &fit.z);
    }
    Selection { sel, delta_bic: dbic, change: sel_change, first_step: first_bic, inertia_rival, fit, g: g_cur }
}

/// Stability selection (DISCOVERY.md step 6): block bootstrap of the problem linearised at the
/// selection's fit (the baseline residual, less `offset`, reconstructed as
/// z_fit + G_sel (θ̂ − θ_base)), greedy selection in every resample. Returns each candidate's
/// inclusion, the fraction of resamples that select it, and its confusion set's, the fraction
/// that select any of its members: between confusable effects the resamples choose one or the
/// other, so each alone can stay below the threshold while the set is selected every time; the
/// data then say that an effect of the set is there, not which (the set is what is reported).
pub(super) fn stability(ctx: &Context, s: &Selection, offset: &[f64]) -> (Vec<f64>, Vec<f64>) {
    let (cands, opt) = (ctx.cands, ctx.opt);
    let mut z_lin = less(&s.fit.z, offset);
    for &i in &s.sel {
        for (j, col) in s.g[i].iter().enumerate() {
            let d = s.fit.vals[i][j] - ctx.base_vals[i][j];
            for (zz, g) in z_lin.iter_mut().zip(col) {
                *zz += g * d;
            }
        }
    }
    let mut counts = vec![0usize; cands.len()];
    let allowed = vec![true; cands.len()];
    let mut resampled_sets: Vec<Vec<usize>> = Vec::with_capacity(opt.selection_resamples);
    for b in 0..opt.selection_resamples {
        let mut rng = Rng::stream(opt.seed, 1000 + b as u64);
        let rows = analysis::block_resample(&ctx.starts, ctx.block, &mut rng);
        let (sel, _, _) = analysis::greedy(&s.g, &z_lin, &rows, &allowed, opt.max_effects);
        for &i in &sel {
            counts[i] += 1;
        }
        resampled_sets.push(sel);
    }
    let inclusion: Vec<f64> = counts.iter().map(|&c| c as f64 / opt.selection_resamples.max(1) as f64).collect();
    let set_inclusion: Vec<f64> = ctx
        .set_members
        .iter()
        .map(|m| {
            let hits = resampled_sets.iter().filter(|s| s.iter().any(|i| m.contains(i))).count();
            hits as f64 / opt.selection_resamples.max(1) as f64
        })
        .collect();
    (inclusion, set_inclusion)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::discover::library::library;

    /// The roll coupling with only N'_φ free: Y'_φ stays at its baseline value on the ship, and
    /// the report lists both coefficients, as a two-parameter fit would.
    #[test]
    fn a_held_parameter_keeps_its_baseline_value() {
        let ship = Ship::load(
            std::path::Path::new("ships/otello_ballast.toml"),
            &[("effects.roll_coupling.y_phi".into(), "0.003".into())],
        )
        .expect("the Otello");
        let (cands, _) = library(&ship, Some(&["roll_coupling".to_string()]));
        let both = &cands[0];
        assert!(both.separable() && both.held.is_empty());
        let n_only = both.keeping(&[1]);
        assert_eq!(n_only.params.iter().map(|p| p.name).collect::<Vec<_>>(), ["n_phi"]);
        assert_eq!(n_only.held, [("y_phi", 0.003)]);
        let fitted = n_only.apply(&ship, &[0.02]);
        assert_eq!(fitted.effects.roll_coupling, Some((0.003, 0.02)));
        assert_eq!(n_only.physical(&[0.02]), [("y_phi".to_string(), 0.003), ("n_phi".to_string(), 0.02)]);
    }

    /// A separable effect keeps the subset of its columns that earns the most ΔBIC: with a
    /// residual made of one column and noise, that one (the other held); with a residual of both,
    /// both; with too little of it to be selected, both. An effect whose parameters are one
    /// vector (the current) is never split.
    #[test]
    fn the_data_choose_which_parameters_of_a_separable_effect_to_fit() {
        let ship = Ship::load(std::path::Path::new("ships/otello_ballast.toml"), &[]).expect("the Otello");
        let only = ["roll_coupling".to_string(), "current".to_string()];
        let (cands, _) = library(&ship, Some(&only));
        let samples = 3000;
        let mut rng = Rng::new(11);
        let mut column = || (0..samples * 4).map(|_| rng.normal()).collect::<Vec<f64>>();
        let (y_col, n_col, north, east) = (column(), column(), column(), column());
        let noise = column();
        let residual = |a: f64, b: f64| -> Vec<f64> {
            (0..samples * 4).map(|i| a * y_col[i] + b * n_col[i] + 0.5 * north[i] + noise[i]).collect()
        };
        let starts = [(0, samples)];
        let columns = |key: &str| -> Vec<Vec<f64>> {
            if key == "roll_coupling" { vec![y_col.clone(), n_col.clone()] } else { vec![north.clone(), east.clone()] }
        };
        let setup = || {
            let c = cands.clone();
            let g: Vec<Vec<Vec<f64>>> = c.iter().map(|c| columns(&c.key)).collect();
            (c, g)
        };

        let (mut c, mut g) = setup();
        let held = hold_unpaid_parameters(&mut c, &mut g, &residual(0.0, 0.3), &starts);
        let rc = c.iter().position(|c| c.key == "roll_coupling").expect("in the library");
        assert_eq!(c[rc].params.iter().map(|p| p.name).collect::<Vec<_>>(), ["n_phi"]);
        assert_eq!(g[rc], std::slice::from_ref(&n_col));
        assert_eq!(held.len(), 1, "{held:?}");
        assert!(held[0]["delta_bic_kept"].as_f64() > held[0]["delta_bic_all"].as_f64(), "{held:?}");
        let cur = c.iter().position(|c| c.key == "current").expect("in the library");
        assert_eq!(c[cur].params.len(), 2, "the current's east component carries nothing, but is kept");

        let (mut c, mut g) = setup();
        assert!(hold_unpaid_parameters(&mut c, &mut g, &residual(0.3, 0.3), &starts).is_empty());
        assert_eq!(c[rc].params.len(), 2);

        // An effect too weak to be selected at all keeps both.
        let (mut c, mut g) = setup();
        assert!(hold_unpaid_parameters(&mut c, &mut g, &residual(0.0, 0.01), &starts).is_empty());
        assert_eq!(c[rc].params.len(), 2);
    }
}
