//! State estimation from measured motion: a local cubic regression with a tricube kernel of known
//! half-width (a smoothing filter of known bandwidth, DISCOVERY.md step 2 — not finite
//! differences of raw data), giving value, first and second derivative of positions, heading and
//! roll; from them u, v, r, p, φ over ground at the body origin and their derivatives.
//!
//! The rudder and propeller speed are smoothed with the same kernel, so that the force model sees
//! inputs filtered like the states: the inverse-dynamics residual is then, to first order, the
//! same filter applied to the true residual (the argument of weak-form identification), and the
//! filter's own bias largely cancels.
//!
//! Where a run records the yaw rate (a rate-of-turn indicator: the MARIN files, `synth`'s output),
//! r and ṙ come from it, not from the heading differentiated once and twice. A rate sensor's
//! noise is white and small where the heading's is partly correlated, and one differentiation
//! fewer amplifies it far less: on the protocol's Otello runs (heading noise 0.25°, rate noise
//! 0.02 °/s) the errors of r and ṙ fall about tenfold (test
//! `the_yaw_rate_and_its_slope_come_from_the_recorded_yaw_rate`), and the yaw equation's residual
//! noise threefold (sixteenth session). The
//! rate, less its bias ([`unbiased_rate`]: a rate sensor's bias would enter the forces as a
//! false yaw rate), is integrated and smoothed with the very kernel the heading would be, so
//! that r and ṙ are filtered exactly as the velocities and their slopes are.
//!
//! The roll rate is not used so, on purpose. Taking p and ṗ from it (the same way, measured in
//! the sixteenth session's full protocol) made ṗ's noise 5–18 times smaller, and the heel
//! equation then showed the KVLCC2 model's misfit of filtering in it (its hull and rudder forces
//! come smoothed over the yaw's half-width, its heel over a fifth of a roll period) as signal:
//! Y'_v × 1.04–1.05 was named beside the truth in two cases, roll lever × 1.15 in 3 seeds of 5
//! instead of 5, and no roll-damping case was gained.

use crate::data::Measured;
use crate::model::Ship;
use crate::model::file::Formulation;

/// Value, first and second derivative of a local cubic fit at every sample.
pub fn local_cubic(t: &[f64], y: &[f64], half_width_s: f64) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let n = t.len();
    let (mut f0, mut f1, mut f2) = (vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    let mut lo = 0usize;
    let mut hi = 0usize;
    for i in 0..n {
        while lo < n && t[lo] < t[i] - half_width_s {
            lo += 1;
        }
        while hi < n && t[hi] <= t[i] + half_width_s {
            hi += 1;
        }
        // Widen a window cut by the ends to keep at least the full width's sample count where
        // possible (an asymmetric fit at the edges).
        let (mut a, mut b) = (lo, hi);
        let want = (hi - lo).max(8);
        while b - a < want && (a > 0 || b < n) {
            a = a.saturating_sub(1);
            if b - a < want && b < n {
                b += 1;
            }
        }
        let reach = (t[b - 1] - t[i]).abs().max((t[i] - t[a]).abs());
        let h = half_width_s.max(reach) * 1.01;
        let mut ata = [[0.0f64; 4]; 4];
        let mut atb = [0.0f64; 4];
        for j in a..b {
            let tau = t[j] - t[i];
            let z = (tau / h).abs();
            let w = if z < 1.0 { (1.0 - z * z * z).powi(3) } else { 0.0 };
            if w == 0.0 {
                continue;
            }
            let s = tau / half_width_s;
            let phi = [1.0, s, s * s, s * s * s];
            for r in 0..4 {
                atb[r] += w * phi[r] * y[j];
                for c in 0..4 {
                    ata[r][c] += w * phi[r] * phi[c];
                }
            }
        }
        let m = nalgebra::Matrix4::from_fn(|r, c| ata[r][c]);
        let rhs = nalgebra::Vector4::from_fn(|r, _| atb[r]);
        let sol = m.lu().solve(&rhs).unwrap_or_else(|| nalgebra::Vector4::new(y[i], 0.0, 0.0, 0.0));
        f0[i] = sol[0];
        f1[i] = sol[1] / half_width_s;
        f2[i] = 2.0 * sol[2] / (half_width_s * half_width_s);
    }
    (f0, f1, f2)
}

/// Estimated states of one run on its analysis grid (every `stride`-th sample, the ends trimmed
/// by one half-width). Velocities are over ground, at the ship's body origin (G in the thesis
/// form, midship in the MMG form), in body axes.
#[derive(Debug, Clone, Default)]
pub struct Estimate {
    pub t: Vec<f64>,
    pub u: Vec<f64>,
    pub v: Vec<f64>,
    pub r: Vec<f64>,
    pub p: Vec<f64>,
    pub phi: Vec<f64>,
    /// The heel smoothed like the yaw (half-width `half_width_s`, not [`roll_half_width`]): what
    /// the surge, sway and yaw equations see of it (a heel-induced yaw moment is then filtered
    /// like the yaw acceleration it is compared with).
    pub phi_yaw: Vec<f64>,
    pub psi: Vec<f64>,
    pub du: Vec<f64>,
    pub dv: Vec<f64>,
    pub dr: Vec<f64>,
    pub dp: Vec<f64>,
    /// Smoothed rudder \[rad\] and propeller speed [rev/s] on the grid.
    pub delta: Vec<f64>,
    pub n: Vec<f64>,
    /// The rudder smoothed like the heel (half-width [`roll_half_width`]) on the grid: the heel
    /// equation's input, filtered like its response (see [`estimate`]).
    pub delta_roll: Vec<f64>,
    /// The smoothed rudder at every sample (for delayed rudder angles), and the same smoothed
    /// like the heel.
    pub delta_t_full: Vec<f64>,
    pub delta_full: Vec<f64>,
    /// The smoothed rudder's rate at every sample [rad/s] (where it is held, its noise floor).
    pub delta_rate_full: Vec<f64>,
    pub delta_roll_full: Vec<f64>,
    /// Half-width of the smoother \[s\].
    pub half_width_s: f64,
    /// Smoothed midship track, heading, heel, speed and drift at every sample (noise floors).
    pub smooth_full: SmoothFull,
}

/// Smoothed channels at every sample, for the noise floor (raw − smoothed).
#[derive(Debug, Clone, Default)]
pub struct SmoothFull {
    pub t: Vec<f64>,
    pub x: Vec<f64>,
    pub y: Vec<f64>,
    pub psi: Vec<f64>,
    pub phi: Vec<f64>,
    pub r: Vec<f64>,
    pub speed: Vec<f64>,
    pub beta: Vec<f64>,
    /// Midship velocity over ground in body axes and the rates.
    pub u_m: Vec<f64>,
    pub v_m: Vec<f64>,
    pub p: Vec<f64>,
    pub n: Vec<f64>,
}

impl Estimate {
    pub fn len(&self) -> usize {
        self.t.len()
    }
    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }
    /// The smoothed rudder at time `t` (held outside the run).
    pub fn delta_at(&self, t: f64) -> f64 {
        crate::data::interpolate(&self.delta_t_full, &self.delta_full, t)
    }
    /// The rudder smoothed like the heel at time `t` (held outside the run).
    pub fn delta_roll_at(&self, t: f64) -> f64 {
        crate::data::interpolate(&self.delta_t_full, &self.delta_roll_full, t)
    }
}

/// Default smoother half-width of positions, heading, rudder and propeller speed: half the ship
/// length's travel time L/U0 (11 s for the Otello at 17 kn; 3 s for the 7 m KVLCC2 model) —
/// short against the manoeuvre's time scale (a zig-zag half period is several L/U0), long against
/// the sensor noise's correlation time. The heel is smoothed with at most 0.2 T_φ (see
/// [`roll_half_width`]). Wider is not better overall: at 0.7 the protocol named a steering
/// delay that was not there in 145 of 255 runs (the values' kernel and the accelerations' differ
/// more); only the steady biases get a wider look ([`super::steady`]).
pub const HALF_WIDTH_PER_L_OVER_U: f64 = 0.5;
/// At most this fraction of the natural roll period T_φ, so the roll motion survives the smoother.
pub const HALF_WIDTH_PER_ROLL_PERIOD: f64 = 0.2;

/// The default half-width for `ship` at speed `u0`: 0.5 L/U0.
pub fn default_half_width(ship: &Ship, u0: f64) -> f64 {
    HALF_WIDTH_PER_L_OVER_U * ship.l / u0.max(1e-3)
}

/// The heel's half-width: `h`, at most 0.2 T_φ, so the roll motion survives the smoother.
pub fn roll_half_width(ship: &Ship, h: f64) -> f64 {
    match &ship.roll {
        Some(r) if r.c44 > 0.0 => {
            h.min(HALF_WIDTH_PER_ROLL_PERIOD * std::f64::consts::TAU * (r.inertia / r.c44).sqrt())
        }
        _ => h,
    }
}

/// A robust speed of a run [m/s]: the median over-ground speed of its samples.
pub fn typical_speed(m: &Measured) -> f64 {
    let tr = &m.traces;
    let mut s: Vec<f64> = (0..tr.len()).map(|i| tr.speed(i)).filter(|v| v.is_finite()).collect();
    if s.is_empty() {
        return 0.0;
    }
    s.sort_by(f64::total_cmp);
    s[s.len() / 2]
}

/// Analysis grid step as a fraction of the half-width.
pub const GRID_PER_HALF_WIDTH: f64 = 0.1;

/// Estimates the states of a measured run for `ship`, with smoother half-width `half_width_s`.
pub fn estimate(ship: &Ship, m: &Measured, half_width_s: f64) -> Estimate {
    let tr = &m.traces;
    let t = &tr.t;
    let (x, dx, ddx) = local_cubic(t, &tr.x, half_width_s);
    let (y, dy, ddy) = local_cubic(t, &tr.y, half_width_s);
    let (psi, r_heading, dr_heading) = local_cubic(t, &tr.psi, half_width_s);
    let h_roll = roll_half_width(ship, half_width_s);
    let (phi, p, dp) = local_cubic(t, &tr.phi, h_roll);
    let phi_yaw = if h_roll < half_width_s { local_cubic(t, &tr.phi, half_width_s).0 } else { phi.clone() };
    // The yaw rate and its slope from a rate sensor where the run has one: its signal, less its
    // bias, integrated and smoothed like the heading (see the module's note).
    let (r, dr) = if m.yaw_rate_measured {
        let (_, slope, curvature) = local_cubic(t, &integrated(t, &unbiased_rate(&tr.r, &r_heading)), half_width_s);
        (slope, curvature)
    } else {
        (r_heading, dr_heading)
    };
    let (delta, delta_rate, _) = local_cubic(t, &tr.delta, half_width_s);
    // The heel answers the rudder's heeling moment within a roll period: smoothed over the
    // yaw's half-width, the rudder would reach the heel equation late and spread, and that
    // mismatch (not noise) would swamp the damping and coupling terms in its residual.
    let delta_roll = if h_roll < half_width_s { local_cubic(t, &tr.delta, h_roll).0 } else { delta.clone() };
    let (n, _, _) = local_cubic(t, &tr.n, half_width_s);
    let n_grid = n.clone();
    let x_o = match ship.form {
        Formulation::Thesis => ship.x_g,
        Formulation::Mmg => 0.0,
    };
    let len = t.len();
    let dt = if len > 1 { t[len - 1] / (len - 1) as f64 } else { 1.0 };
    let stride = ((GRID_PER_HALF_WIDTH * half_width_s / dt).round() as usize).max(1);
    let mut e = Estimate { half_width_s, ..Default::default() };
    let mut sf = SmoothFull {
        t: t.clone(),
        x: x.clone(),
        y: y.clone(),
        psi: psi.clone(),
        phi: phi.clone(),
        r: r.clone(),
        ..Default::default()
    };
    for i in 0..len {
        let (s, c) = psi[i].sin_cos();
        let um = dx[i] * c + dy[i] * s;
        let vm = -dx[i] * s + dy[i] * c;
        let speed = um.hypot(vm);
        sf.speed.push(speed);
        sf.u_m.push(um);
        sf.v_m.push(vm);
        sf.p.push(p[i]);
        sf.beta.push(if speed > 0.0 { -(vm / speed).clamp(-1.0, 1.0).asin() } else { 0.0 });
        if t[i] < t[0] + half_width_s || t[i] > t[len - 1] - half_width_s || i % stride != 0 {
            continue;
        }
        let dum = ddx[i] * c + ddy[i] * s + r[i] * vm;
        let dvm = -ddx[i] * s + ddy[i] * c - r[i] * um;
        e.t.push(t[i]);
        e.u.push(um);
        e.v.push(vm + x_o * r[i]);
        e.r.push(r[i]);
        e.p.push(p[i]);
        e.phi.push(phi[i]);
        e.phi_yaw.push(phi_yaw[i]);
        e.psi.push(psi[i]);
        e.du.push(dum);
        e.dv.push(dvm + x_o * dr[i]);
        e.dr.push(dr[i]);
        e.dp.push(dp[i]);
        e.delta.push(delta[i]);
        e.delta_roll.push(delta_roll[i]);
        e.n.push(n_grid[i]);
    }
    sf.n = n.clone();
    e.delta_t_full = t.clone();
    e.delta_full = delta;
    e.delta_rate_full = delta_rate;
    e.delta_roll_full = delta_roll;
    e.smooth_full = sf;
    e
}

/// A rate sensor's signal less its bias: the mean, over the run, of its difference from the
/// slope of the angle it is the rate of. The angle has no bias that grows (a heading offset
/// differentiates away), and over a run the noise of its slope averages out: on the protocol's
/// runs the mean heading slope is known to a few 1e-4 °/s.
fn unbiased_rate(rate: &[f64], angle_slope: &[f64]) -> Vec<f64> {
    let n = rate.len().min(angle_slope.len()).max(1) as f64;
    let bias = rate.iter().zip(angle_slope).map(|(a, b)| a - b).sum::<f64>() / n;
    rate.iter().map(|x| x - bias).collect()
}

/// The running integral of `rate` over `t` (trapezoidal, from 0 at the first sample).
fn integrated(t: &[f64], rate: &[f64]) -> Vec<f64> {
    let mut out = Vec::with_capacity(rate.len());
    let mut sum = 0.0;
    for i in 0..rate.len() {
        if i > 0 {
            sum += 0.5 * (rate[i] + rate[i - 1]) * (t[i] - t[i - 1]);
        }
        out.push(sum);
    }
    out
}

/// The measured run with its velocities and rates replaced by the smoothed estimates (positions,
/// heading, heel, rudder and propeller speed as measured): what a replay starts from and is
/// compared with, so that one noisy first sample does not set the replay's initial state.
pub fn smoothed_measured(m: &Measured, e: &Estimate) -> Measured {
    let mut out = m.clone();
    let sf = &e.smooth_full;
    out.traces.u = sf.u_m.clone();
    out.traces.v = sf.v_m.clone();
    out.traces.r = sf.r.clone();
    out.traces.p = sf.p.clone();
    out.velocity_from_positions = false;
    out
}

/// The run from its first sample at or after `t0` on (times from 0, positions from the new first
/// sample): a replay started where the smoothed state is an interior, unbiased estimate.
pub fn trimmed(m: &Measured, t0: f64) -> Measured {
    let tr = &m.traces;
    let k = tr.t.partition_point(|&t| t < t0).min(tr.len().saturating_sub(2));
    let mut out = m.clone();
    let cut = |v: &Vec<f64>| v[k..].to_vec();
    let o = &mut out.traces;
    let (ts, xs, ys) = (tr.t[k], tr.x[k], tr.y[k]);
    o.t = tr.t[k..].iter().map(|t| t - ts).collect();
    o.x = tr.x[k..].iter().map(|x| x - xs).collect();
    o.y = tr.y[k..].iter().map(|y| y - ys).collect();
    o.psi = cut(&tr.psi);
    o.phi = cut(&tr.phi);
    o.delta = cut(&tr.delta);
    o.n = cut(&tr.n);
    o.u = cut(&tr.u);
    o.v = cut(&tr.v);
    o.r = cut(&tr.r);
    o.p = cut(&tr.p);
    o.delta_order = tr.delta_order.as_ref().map(|d| d[k..].to_vec());
    o.wind = tr.wind.as_ref().map(|(a, b)| (a[k..].to_vec(), b[k..].to_vec()));
    out.rows = o.t.len();
    out
}
