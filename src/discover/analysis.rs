//! The numerical core of discovery: whitening, gap detection, fingerprints, the identifiability
//! audit, greedy forward selection by ΔBIC on the effective sample size, stability selection and
//! confidence intervals by block bootstrap, and the bounded Levenberg–Marquardt fit re-linearised
//! at every iteration. Everything is counted (iterations, resamples) and seeded; reductions run in
//! a fixed order.

use super::estimate::Estimate;
use super::library::{CHANNELS, Candidate, ParamSpec, Propulsion, residual};
use super::rng::Rng;
use crate::model::Ship;
use nalgebra::{DMatrix, DVector};

/// The runs of one analysis: estimates on their grids and the thrust factors.
pub struct Problem<'a> {
    pub ests: &'a [Estimate],
    pub prop: Propulsion,
    /// Noise standard deviation of each residual channel (the whitening).
    pub sigma: [f64; 4],
}

impl Problem<'_> {
    /// Number of grid samples over all runs.
    pub fn samples(&self) -> usize {
        self.ests.iter().map(|e| e.len()).sum()
    }

    /// The whitened residual of `ship`, stacked sample by sample (4 channels each), runs in order.
    pub fn whitened(&self, ship: &Ship) -> Vec<f64> {
        let mut out = Vec::with_capacity(self.samples() * 4);
        for e in self.ests {
            for row in residual(ship, self.prop, e) {
                for c in 0..4 {
                    out.push(if self.sigma[c] > 0.0 { row[c] / self.sigma[c] } else { 0.0 });
                }
            }
        }
        out
    }

    /// (run, first row) of every run in the stacked vector, in samples.
    pub fn run_starts(&self) -> Vec<(usize, usize)> {
        let mut s = 0;
        self.ests
            .iter()
            .map(|e| {
                let r = (s, e.len());
                s += e.len();
                r
            })
            .collect()
    }
}

/// Lag-1 autocorrelation of the stacked residual along time, pooled over channels and runs.
pub fn ar1(z: &[f64], starts: &[(usize, usize)]) -> f64 {
    let (mut num, mut den) = (0.0, 0.0);
    for &(s, n) in starts {
        for c in 0..4 {
            for i in 0..n {
                let a = z[(s + i) * 4 + c];
                den += a * a;
                if i + 1 < n {
                    num += a * z[(s + i + 1) * 4 + c];
                }
            }
        }
    }
    if den > 0.0 { (num / den).clamp(0.0, 0.999) } else { 0.0 }
}

/// Effective sample size n (1 − ρ)/(1 + ρ) of an AR(1) residual (DISCOVERY.md step 6).
pub fn n_eff(n: usize, rho: f64) -> f64 {
    (n as f64 * (1.0 - rho) / (1.0 + rho)).max(2.0)
}

/// Fingerprints of the candidates at `ship`: one whitened column per parameter,
/// G = −∂z/∂p (the residual a unit of the parameter would explain), by forward differences.
pub fn fingerprints(
    pb: &Problem,
    ship: &Ship,
    cands: &[Candidate],
    values: &[Vec<f64>],
    z0: &[f64],
) -> Vec<Vec<Vec<f64>>> {
    use rayon::prelude::*;
    cands
        .par_iter()
        .zip(values.par_iter())
        .map(|(c, v)| {
            (0..c.params.len())
                .map(|j| {
                    let mut vv = v.clone();
                    let mut h = c.params[j].step;
                    if vv[j] + h > c.params[j].hi {
                        h = -h;
                    }
                    vv[j] += h;
                    let s = c.apply(ship, &vv);
                    let z1 = pb.whitened(&s);
                    z0.iter().zip(&z1).map(|(a, b)| (a - b) / h).collect()
                })
                .collect()
        })
        .collect()
}

/// |cos| between two columns.
pub fn abs_cos(a: &[f64], b: &[f64]) -> f64 {
    let (mut ab, mut aa, mut bb) = (0.0, 0.0, 0.0);
    for (x, y) in a.iter().zip(b) {
        ab += x * y;
        aa += x * x;
        bb += y * y;
    }
    if aa > 0.0 && bb > 0.0 { (ab / (aa * bb).sqrt()).abs() } else { 0.0 }
}

/// |cos| between two effects: the largest over their parameter columns.
pub fn effect_cos(a: &[Vec<f64>], b: &[Vec<f64>]) -> f64 {
    let mut m: f64 = 0.0;
    for x in a {
        for y in b {
            m = m.max(abs_cos(x, y));
        }
    }
    m
}

/// Pairs with |cos| above this form a confusion set (DISCOVERY.md step 5).
pub const CONFUSION_COS: f64 = 0.9;
/// An effect is added only if its ΔBIC exceeds this (DISCOVERY.md step 6).
pub const DELTA_BIC_MIN: f64 = 10.0;

/// ΔBIC of a fit that lowers the residual sum of squares from `rss_before` to `rss_after` with
/// `params` more parameters, on `n_eff` effective samples (DISCOVERY.md step 6):
/// n_eff ln(RSS_before / RSS_after) − p ln n_eff. The selection, the output-error refinement and
/// screen all judge by it.
pub fn delta_bic(n_eff: f64, rss_before: f64, rss_after: f64, params: usize) -> f64 {
    n_eff * (rss_before / rss_after.max(1e-300)).ln() - params as f64 * n_eff.ln()
}

/// One forward step's ΔBIC: `cols` (the columns already in the model, then the `added` new
/// ones) fitted to `z` over the samples `rows`, against the residual sum of squares
/// `rss_before` of the model without the new columns, on the effective sample count of the
/// fit's residual (runs laid out as `starts`). Returns it with that fit's RSS and residual.
pub fn step_delta_bic(
    cols: &[&Vec<f64>],
    z: &[f64],
    rows: &[usize],
    starts: &[(usize, usize)],
    rss_before: f64,
    added: usize,
) -> (f64, f64, Vec<f64>) {
    let (_, rss, res) = lstsq(cols, z, rows);
    (delta_bic(n_eff(rows.len() * 4, ar1(&res, starts)), rss_before, rss, added), rss, res)
}

/// JᵀJ of the columns `jac` over the samples `rows` (all samples when `None`).
pub fn gram(jac: &[Vec<f64>], rows: Option<&[usize]>) -> DMatrix<f64> {
    let p = jac.len();
    DMatrix::from_fn(p, p, |a, b| match rows {
        Some(rows) => rows.iter().map(|&i| jac[a][i] * jac[b][i]).sum(),
        None => jac[a].iter().zip(&jac[b]).map(|(x, y)| x * y).sum(),
    })
}
/// Effects kept must be selected in at least this share of the bootstrap resamples.
pub const INCLUSION_MIN: f64 = 0.8;
/// A confusion set has at most this many members.
pub const CONFUSION_SET_MAX: usize = 3;

/// The identifiability audit of the whitened fingerprints.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Audit {
    pub effects: Vec<String>,
    /// |cos| between effects (the largest over their parameter columns).
    pub cos: Vec<Vec<f64>>,
    /// Variance inflation factor of each parameter column (capped at 1e6).
    pub vif: Vec<(String, f64)>,
    /// Condition number of the unit-normalised fingerprint matrix.
    pub condition_number: f64,
    /// Groups of effects linked by |cos| > 0.9 (connected components).
    pub confusion_sets: Vec<Vec<String>>,
    /// Effects whose fingerprint is zero along these runs (nothing to identify them by).
    pub invisible: Vec<String>,
}

pub fn audit(cands: &[Candidate], g: &[Vec<Vec<f64>>]) -> Audit {
    let k = cands.len();
    let norm = |c: &Vec<f64>| c.iter().map(|x| x * x).sum::<f64>().sqrt();
    let invisible: Vec<String> =
        (0..k).filter(|&i| g[i].iter().all(|c| norm(c) < 1e-12)).map(|i| cands[i].key.clone()).collect();
    let cos: Vec<Vec<f64>> =
        (0..k).map(|i| (0..k).map(|j| if i == j { 1.0 } else { effect_cos(&g[i], &g[j]) }).collect()).collect();
    // Columns, unit-normalised.
    let mut names = Vec::new();
    let mut cols: Vec<Vec<f64>> = Vec::new();
    for (i, c) in cands.iter().enumerate() {
        for (j, p) in c.params.iter().enumerate() {
            let n = norm(&g[i][j]);
            if n > 1e-12 {
                names.push(format!("{}.{}", c.key, p.name));
                cols.push(g[i][j].iter().map(|x| x / n).collect());
            }
        }
    }
    let m = cols.len();
    let mut gram = DMatrix::<f64>::zeros(m, m);
    for a in 0..m {
        for b in a..m {
            let v: f64 = cols[a].iter().zip(&cols[b]).map(|(x, y)| x * y).sum();
            gram[(a, b)] = v;
            gram[(b, a)] = v;
        }
    }
    let eig = gram.clone().symmetric_eigen();
    let (mx, mn) = eig.eigenvalues.iter().fold((0.0f64, f64::INFINITY), |(a, b), &e| (a.max(e), b.min(e.max(0.0))));
    let condition_number = if mn > 0.0 { (mx / mn).sqrt().min(1e12) } else { 1e12 };
    let inv = gram.clone().try_inverse();
    let vif = names
        .iter()
        .enumerate()
        .map(|(a, n)| (n.clone(), inv.as_ref().map_or(1e6, |iv| iv[(a, a)].clamp(1.0, 1e6))))
        .collect();
    // Confusion sets: connected components of the |cos| > 0.9 graph, visible effects only.
    let mut comp = vec![usize::MAX; k];
    let mut sets = Vec::new();
    for i in 0..k {
        if comp[i] != usize::MAX || invisible.contains(&cands[i].key) {
            continue;
        }
        let mut stack = vec![i];
        let mut members = Vec::new();
        comp[i] = i;
        while let Some(a) = stack.pop() {
            members.push(a);
            for b in 0..k {
                if comp[b] == usize::MAX && !invisible.contains(&cands[b].key) && cos[a][b] > CONFUSION_COS {
                    comp[b] = i;
                    stack.push(b);
                }
            }
        }
        if members.len() > 1 {
            members.sort();
            sets.push(members.iter().map(|&m| cands[m].key.clone()).collect());
        }
    }
    Audit {
        effects: cands.iter().map(|c| c.key.clone()).collect(),
        cos,
        vif,
        condition_number,
        confusion_sets: sets,
        invisible,
    }
}

/// The confusion set of effect `e`: itself and at most two others with |cos| > 0.9, strongest first.
pub fn confusion_set(e: usize, cos: &[Vec<f64>], keys: &[String]) -> Vec<String> {
    let mut others: Vec<(usize, f64)> =
        (0..keys.len()).filter(|&j| j != e && cos[e][j] > CONFUSION_COS).map(|j| (j, cos[e][j])).collect();
    others.sort_by(|a, b| b.1.total_cmp(&a.1).then(a.0.cmp(&b.0)));
    let mut out = vec![keys[e].clone()];
    out.extend(others.iter().take(CONFUSION_SET_MAX - 1).map(|(j, _)| keys[*j].clone()));
    out
}

/// Least squares of `z` on the columns `cols` over the rows `rows` (sample indices; each sample
/// has 4 rows). Returns the coefficients and the residual sum of squares and the residual.
pub fn lstsq(cols: &[&Vec<f64>], z: &[f64], rows: &[usize]) -> (Vec<f64>, f64, Vec<f64>) {
    let k = cols.len();
    let mut ata = DMatrix::<f64>::zeros(k, k);
    let mut atb = DVector::<f64>::zeros(k);
    for &s in rows {
        for c in 0..4 {
            let i = s * 4 + c;
            for a in 0..k {
                let ga = cols[a][i];
                if ga == 0.0 {
                    continue;
                }
                atb[a] += ga * z[i];
                for b in a..k {
                    ata[(a, b)] += ga * cols[b][i];
                }
            }
        }
    }
    for a in 0..k {
        for b in 0..a {
            ata[(a, b)] = ata[(b, a)];
        }
    }
    // Tiny ridge for numerically dependent columns (relative to the diagonal).
    for a in 0..k {
        ata[(a, a)] *= 1.0 + 1e-10;
        ata[(a, a)] += 1e-300;
    }
    let beta = ata
        .clone()
        .cholesky()
        .map(|c| c.solve(&atb))
        .unwrap_or_else(|| ata.clone().svd(true, true).solve(&atb, 1e-12).unwrap_or(DVector::zeros(k)));
    let mut res = Vec::with_capacity(rows.len() * 4);
    let mut rss = 0.0;
    for &s in rows {
        for c in 0..4 {
            let i = s * 4 + c;
            let mut v = z[i];
            for a in 0..k {
                v -= beta[a] * cols[a][i];
            }
            rss += v * v;
            res.push(v);
        }
    }
    (beta.iter().copied().collect(), rss, res)
}

/// AR(1) coefficient of a residual laid out as `lstsq` returns it, over contiguous row blocks.
fn ar1_rows(res: &[f64], rows: &[usize]) -> f64 {
    let (mut num, mut den) = (0.0, 0.0);
    for w in 0..rows.len() {
        for c in 0..4 {
            let a = res[w * 4 + c];
            den += a * a;
            if w + 1 < rows.len() && rows[w + 1] == rows[w] + 1 {
                num += a * res[(w + 1) * 4 + c];
            }
        }
    }
    if den > 0.0 { (num / den).clamp(0.0, 0.999) } else { 0.0 }
}

/// One step of greedy forward selection.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Step {
    pub effect: String,
    pub delta_bic: f64,
    pub n_eff: f64,
    pub rss_before: f64,
    pub rss_after: f64,
}

/// Greedy forward selection on the linear whitened problem z ≈ Σ G_e θ_e over `rows`, at most
/// `max_effects`. Returns the selected candidate indices and the steps.
pub fn greedy(
    g: &[Vec<Vec<f64>>],
    z: &[f64],
    rows: &[usize],
    allowed: &[bool],
    max_effects: usize,
) -> (Vec<usize>, Vec<Step>, Vec<f64>) {
    let mut sel: Vec<usize> = Vec::new();
    let mut steps = Vec::new();
    let rss0: f64 = rows.iter().flat_map(|&s| (0..4).map(move |c| s * 4 + c)).map(|i| z[i] * z[i]).sum();
    let mut rss_cur = rss0;
    // ΔBIC of each candidate at the first step, for the report.
    let mut first_bic = vec![f64::NAN; g.len()];
    let n = rows.len() * 4;
    for round in 0..max_effects {
        let mut best: Option<(usize, f64, f64, f64)> = None;
        for e in 0..g.len() {
            if !allowed[e] || sel.contains(&e) || g[e].iter().all(|c| c.iter().all(|x| *x == 0.0)) {
                continue;
            }
            let cols: Vec<&Vec<f64>> = sel.iter().flat_map(|&s| g[s].iter()).chain(g[e].iter()).collect();
            let (_, rss, res) = lstsq(&cols, z, rows);
            let rho = ar1_rows(&res, rows);
            let ne = n_eff(n, rho);
            let dbic = delta_bic(ne, rss_cur, rss, g[e].len());
            if round == 0 {
                first_bic[e] = dbic;
            }
            if best.is_none_or(|b| dbic > b.1) {
                best = Some((e, dbic, ne, rss));
            }
        }
        match best {
            Some((e, dbic, ne, rss)) if dbic > DELTA_BIC_MIN => {
                steps.push(Step {
                    effect: String::new(),
                    delta_bic: dbic,
                    n_eff: ne,
                    rss_before: rss_cur,
                    rss_after: rss,
                });
                sel.push(e);
                rss_cur = rss;
            }
            _ => break,
        }
    }
    (sel, steps, first_bic)
}

/// The analysis grid's step \[s\] of the estimates (1 s if no run has two samples).
pub fn grid_step(ests: &[Estimate]) -> f64 {
    ests.iter().find(|e| e.len() > 1).map_or(1.0, |e| e.t[1] - e.t[0])
}

/// The bootstrap block, in grid samples of step `dt_grid`: 10 s at full scale, Froude-scaled
/// to the ship's `scale`, at least two samples.
pub fn bootstrap_block(ship: &Ship, dt_grid: f64) -> usize {
    ((10.0 * ship.scale.max(1.0).sqrt().recip() / dt_grid).round() as usize).max(2)
}

/// Block bootstrap rows: `count` blocks of `block` consecutive samples drawn within runs,
/// as many samples as the original.
pub fn block_resample(starts: &[(usize, usize)], block: usize, rng: &mut Rng) -> Vec<usize> {
    let total: usize = starts.iter().map(|s| s.1).sum();
    let mut blocks: Vec<(usize, usize)> = Vec::new();
    for &(s, n) in starts {
        let mut i = 0;
        while i < n {
            let len = block.min(n - i);
            blocks.push((s + i, len));
            i += block;
        }
    }
    let mut rows = Vec::with_capacity(total);
    while rows.len() < total && !blocks.is_empty() {
        let (s, len) = blocks[rng.below(blocks.len())];
        rows.extend(s..s + len);
    }
    rows.truncate(total);
    rows
}

/// The 95 % intervals of a fit's parameters about their values, by a block bootstrap of the
/// linearised fit at the solution: `jac` are its Jacobian columns, `z` its whitened residual. For
/// each column, (lo, hi) offsets from the fitted value: minus the 97.5 % and 2.5 % quantiles of
/// the resampled shift, taken about its median (a basic bootstrap, symmetric about θ̂ when the
/// shift's distribution is). Resample b uses the stream (`seed`, 5000 + b), as every interval of
/// a discovery does, so that two calls on the same fit agree.
pub fn interval_offsets(
    jac: &[Vec<f64>],
    z: &[f64],
    starts: &[(usize, usize)],
    block: usize,
    seed: u64,
    resamples: usize,
) -> Vec<(f64, f64)> {
    if jac.is_empty() || resamples == 0 {
        return vec![(0.0, 0.0); jac.len()];
    }
    let cols: Vec<&Vec<f64>> = jac.iter().collect();
    let mut shifts: Vec<Vec<f64>> = vec![Vec::with_capacity(resamples); jac.len()];
    for b in 0..resamples {
        let rows = block_resample(starts, block, &mut Rng::stream(seed, 5000 + b as u64));
        let (d, _, _) = lstsq(&cols, z, &rows);
        for (k, v) in d.iter().enumerate() {
            shifts[k].push(*v);
        }
    }
    shifts
        .iter_mut()
        .map(|d| {
            d.sort_by(f64::total_cmp);
            let q = |p: f64| d[((p * (d.len() - 1) as f64).round() as usize).min(d.len() - 1)];
            (q(0.5) - q(0.975), q(0.5) - q(0.025))
        })
        .collect()
}

/// Bounded Levenberg–Marquardt on the whitened residual, the Jacobian re-computed (finite
/// differences) at every iteration. `set` are the candidates fitted, `x0` their starting values.
/// Returns the values, the final whitened residual and the Jacobian columns at the solution.
pub fn lm_fit(
    pb: &Problem,
    base: &Ship,
    set: &[&Candidate],
    x0: &[Vec<f64>],
    iterations: usize,
) -> (Vec<Vec<f64>>, Vec<f64>, Vec<Vec<f64>>) {
    let specs: Vec<_> = set.iter().flat_map(|c| c.params.iter().cloned()).collect();
    let residual = |x: &[f64]| Some(pb.whitened(&ship_with(base, set, &unflatten(set, x))));
    let fit = levenberg_marquardt(&residual, &x0.concat(), &specs, iterations).unwrap_or_else(|| Fit {
        x: x0.concat(),
        residual: residual(&x0.concat()).unwrap_or_default(),
        jacobian: Vec::new(),
    });
    (unflatten(set, &fit.x), fit.residual, fit.jacobian)
}

/// `base` with the candidates `set` applied at `values` (one vector per candidate).
pub fn ship_with(base: &Ship, set: &[&Candidate], values: &[Vec<f64>]) -> Ship {
    let mut s = base.clone();
    for (c, v) in set.iter().zip(values) {
        c.apply_in_place(&mut s, base, v);
    }
    s
}

/// The flat parameter vector of `set` split per candidate.
pub fn unflatten(set: &[&Candidate], flat: &[f64]) -> Vec<Vec<f64>> {
    let mut out = Vec::with_capacity(set.len());
    let mut i = 0;
    for c in set {
        out.push(flat[i..i + c.params.len()].to_vec());
        i += c.params.len();
    }
    out
}

/// A least-squares solution: the parameters, the residual there and the Jacobian columns
/// (∂ model / ∂ θ_j, i.e. − ∂ residual / ∂ θ_j).
#[derive(Debug, Clone)]
pub struct Fit {
    pub x: Vec<f64>,
    pub residual: Vec<f64>,
    pub jacobian: Vec<Vec<f64>>,
}

/// Bounded Levenberg–Marquardt on a residual function (`None`: the model cannot be evaluated
/// there, e.g. a replay that diverged), from `x0`, with forward differences of the specs' steps
/// (columns in parallel, reduced in a fixed order) and at most `iterations` iterations. `None`
/// if the residual cannot be evaluated at `x0`.
pub fn levenberg_marquardt(
    residual: &(dyn Fn(&[f64]) -> Option<Vec<f64>> + Sync),
    x0: &[f64],
    specs: &[ParamSpec],
    iterations: usize,
) -> Option<Fit> {
    use rayon::prelude::*;
    let k = x0.len();
    let mut x = x0.to_vec();
    let mut z = residual(&x)?;
    let mut rss: f64 = z.iter().map(|v| v * v).sum();
    let mut lambda = 1e-3;
    let jac = |x: &[f64], z: &[f64]| -> Vec<Vec<f64>> {
        (0..k)
            .into_par_iter()
            .map(|j| {
                let mut xx = x.to_vec();
                let mut h = specs[j].step * 0.5;
                if xx[j] + h > specs[j].hi {
                    h = -h;
                }
                xx[j] += h;
                match residual(&xx) {
                    Some(z1) if z1.len() == z.len() => z.iter().zip(&z1).map(|(a, b)| (a - b) / h).collect(),
                    _ => vec![0.0; z.len()],
                }
            })
            .collect()
    };
    let mut j = jac(&x, &z);
    for _ in 0..iterations {
        let mut jtj = DMatrix::<f64>::zeros(k, k);
        let mut jtz = DVector::<f64>::zeros(k);
        for a in 0..k {
            jtz[a] = j[a].iter().zip(&z).map(|(p, q)| p * q).sum();
            for b in a..k {
                let v: f64 = j[a].iter().zip(&j[b]).map(|(p, q)| p * q).sum();
                jtj[(a, b)] = v;
                jtj[(b, a)] = v;
            }
        }
        let mut improved = false;
        for _ in 0..8 {
            let mut m = jtj.clone();
            for a in 0..k {
                m[(a, a)] += lambda * jtj[(a, a)].max(1e-12);
            }
            let Some(step) = m.cholesky().map(|c| c.solve(&jtz)) else {
                lambda *= 10.0;
                continue;
            };
            // z ≈ J Δθ: the model gains J Δθ, so θ moves by +step.
            let xn: Vec<f64> = (0..k).map(|a| (x[a] + step[a]).clamp(specs[a].lo, specs[a].hi)).collect();
            let Some(zn) = residual(&xn).filter(|zn| zn.len() == z.len()) else {
                lambda *= 10.0;
                continue;
            };
            let rn: f64 = zn.iter().map(|v| v * v).sum();
            if rn.is_finite() && rn < rss {
                let rel = (rss - rn) / rss.max(1e-300);
                x = xn;
                z = zn;
                rss = rn;
                lambda = (lambda * 0.3).max(1e-9);
                improved = rel > 1e-7;
                break;
            }
            lambda *= 10.0;
        }
        if !improved {
            break;
        }
        j = jac(&x, &z);
    }
    Some(Fit { x, residual: z, jacobian: j })
}

/// Samples between two nearly independent ones of a residual on a grid of step `dt_s`: two
/// smoother half-widths (the width of the states' own smoothing), at least one.
pub fn thinning(half_width_s: f64, dt_s: f64) -> usize {
    ((2.0 * half_width_s / dt_s).round() as usize).max(1)
}

/// Ljung–Box statistic on the residual thinned to every `thin`-th sample (the smoother makes
/// neighbouring samples dependent by construction), `lags` lags; returns (Q, approx. p-value),
/// or `None` when the thinned series is too short for the test (fewer than `lags` + 5 samples)
/// or constant: untested, which is no evidence of whiteness either way.
pub fn ljung_box(series: &[f64], thin: usize, lags: usize) -> Option<(f64, f64)> {
    let x: Vec<f64> = series.iter().step_by(thin.max(1)).copied().collect();
    let n = x.len();
    if n < lags + 5 {
        return None;
    }
    let mean = x.iter().sum::<f64>() / n as f64;
    let d: Vec<f64> = x.iter().map(|v| v - mean).collect();
    let c0: f64 = d.iter().map(|v| v * v).sum();
    if c0 <= 0.0 {
        return None;
    }
    let mut q = 0.0;
    for k in 1..=lags {
        let ck: f64 = (0..n - k).map(|i| d[i] * d[i + k]).sum();
        let rk = ck / c0;
        q += rk * rk / (n - k) as f64;
    }
    q *= n as f64 * (n as f64 + 2.0);
    Some((q, chi2_sf(q, lags as f64)))
}

/// Upper tail of χ²_k by the Wilson–Hilferty approximation.
pub fn chi2_sf(q: f64, k: f64) -> f64 {
    let z = ((q / k).cbrt() - (1.0 - 2.0 / (9.0 * k))) / (2.0 / (9.0 * k)).sqrt();
    0.5 * erfc(z / std::f64::consts::SQRT_2)
}

/// Complementary error function (Numerical Recipes' erfcc, |error| < 1.2e-7).
pub fn erfc(x: f64) -> f64 {
    let z = x.abs();
    let t = 1.0 / (1.0 + 0.5 * z);
    let r = t
        * (-z * z - 1.26551223
            + t * (1.00002368
                + t * (0.37409196
                    + t * (0.09678418
                        + t * (-0.18628806
                            + t * (0.27886807
                                + t * (-1.13520398 + t * (1.48851587 + t * (-0.82215223 + t * 0.17087277)))))))))
            .exp();
    if x >= 0.0 { r } else { 2.0 - r }
}

/// Channel name of residual row `c`.
pub fn channel(c: usize) -> &'static str {
    CHANNELS[c]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The bootstrap interval of a mean of independent unit-variance noise (one parameter, a
    /// column of ones over all four channels, blocks of one sample) is the textbook one:
    /// ±1.96/√N about the estimate, symmetric.
    #[test]
    fn interval_offsets_of_a_mean_match_the_normal_interval() {
        let samples = 2000;
        let mut rng = Rng::new(7);
        let z: Vec<f64> = (0..samples * 4).map(|_| rng.normal()).collect();
        let ones = vec![1.0; samples * 4];
        let offsets = interval_offsets(&[ones], &z, &[(0, samples)], 1, 3, 400);
        let (to_lo, to_hi) = offsets[0];
        let half = 1.96 / ((samples * 4) as f64).sqrt();
        assert!(to_lo < 0.0 && to_hi > 0.0, "{offsets:?}");
        for w in [-to_lo, to_hi] {
            assert!((w / half - 1.0).abs() < 0.15, "half-width {w} against {half}");
        }
        // No columns, no intervals; no resamples, zero widths.
        assert!(interval_offsets(&[], &z, &[(0, samples)], 1, 3, 400).is_empty());
        assert_eq!(interval_offsets(&[vec![1.0; samples * 4]], &z, &[(0, samples)], 1, 3, 0), vec![(0.0, 0.0)]);
    }
}
