//! Rudder forces: the thesis' Kijima-type rudder (MODEL.md §6; Kijima et al. 1990) and the MMG
//! rudder (§9; Yasukawa & Yoshimura 2015).

use super::forces::Forces;
use super::math;

/// Normal-force model of the rudder.
#[derive(Debug, Clone)]
pub enum RudderModel {
    /// Fujii: C_N = 6.13 Λ/(Λ + 2.25) sin α_R; `slope` = 6.13 Λ/(Λ + 2.25).
    Fujii { slope: f64 },
    /// C_N = C_L cos α_R + C_D sin α_R from a table in α ≥ 0 (antisymmetric C_L, even C_D).
    Flap(FlapTable),
    /// MMG: F_N = ½ρ A_R U_R² f_α sin α_R.
    Mmg(MmgRudder),
}

/// A flap rudder's lift and drag table in α ≥ 0, prepared for lookup: each node carries its
/// values and the slopes to the next node, and equally spaced nodes (the usual 5° table) are
/// found by one multiplication instead of a search.
#[derive(Debug, Clone)]
pub struct FlapTable {
    nodes: Vec<FlapNode>,
    /// 1/Δα [1/rad] when the nodes are equally spaced.
    inv_step: Option<f64>,
}

#[derive(Debug, Clone, Copy)]
struct FlapNode {
    alpha_rad: f64,
    /// C_L (times the lift scale) and C_D at the node.
    c_l: f64,
    c_d: f64,
    /// dC_L/dα and dC_D/dα [1/rad] up to the next node; 0 at the last (held beyond it).
    c_l_slope: f64,
    c_d_slope: f64,
}

impl FlapTable {
    /// `alpha_rad` from 0 and increasing, `c_l` and `c_d` of equal length (the ship file's
    /// validation guarantees both); `cl_scale` multiplies the lift.
    pub fn new(alpha_rad: &[f64], c_l: &[f64], c_d: &[f64], cl_scale: f64) -> Self {
        let n = alpha_rad.len();
        let nodes: Vec<FlapNode> = (0..n)
            .map(|i| {
                let (c_l_slope, c_d_slope) = if i + 1 < n {
                    let h = alpha_rad[i + 1] - alpha_rad[i];
                    (cl_scale * (c_l[i + 1] - c_l[i]) / h, (c_d[i + 1] - c_d[i]) / h)
                } else {
                    (0.0, 0.0)
                };
                FlapNode { alpha_rad: alpha_rad[i], c_l: cl_scale * c_l[i], c_d: c_d[i], c_l_slope, c_d_slope }
            })
            .collect();
        let step = if n >= 2 { alpha_rad[1] - alpha_rad[0] } else { 0.0 };
        let uniform = step > 0.0 && alpha_rad.windows(2).all(|w| ((w[1] - w[0]) - step).abs() <= 1e-9 * step);
        FlapTable { nodes, inv_step: uniform.then(|| 1.0 / step) }
    }

    /// (C_L, C_D) at |α| = `a` ≥ 0 \[rad\], interpolated linearly, held beyond the last node.
    #[inline]
    pub fn coefficients(&self, a: f64) -> (f64, f64) {
        let node = &self.nodes[self.node_below(a)];
        let t = a - node.alpha_rad;
        (node.c_l + t * node.c_l_slope, node.c_d + t * node.c_d_slope)
    }

    /// Index of the last node at or below `a` (0 below the first node or for NaN, which then
    /// propagates through `t`).
    #[inline]
    fn node_below(&self, a: f64) -> usize {
        let last = self.nodes.len() - 1;
        match self.inv_step {
            Some(inv) => {
                // The product can round across a node; one comparison each way puts it right.
                let mut i = ((a * inv) as usize).min(last);
                if i < last && a >= self.nodes[i + 1].alpha_rad {
                    i += 1;
                } else if i > 0 && a < self.nodes[i].alpha_rad {
                    i -= 1;
                }
                i
            }
            None => self.nodes.partition_point(|nd| nd.alpha_rad <= a).saturating_sub(1),
        }
    }
}

#[derive(Debug, Clone, Copy)]
pub struct MmgRudder {
    /// ε = (1 − w_R)/(1 − w_P).
    pub epsilon: f64,
    pub kappa: f64,
    pub l_r_prime: f64,
    pub gamma_r_plus: f64,
    pub gamma_r_minus: f64,
    pub f_alpha: f64,
}

#[derive(Debug, Clone)]
pub struct Rudder {
    pub model: RudderModel,
    /// Area A_R \[m²\].
    pub area_m2: f64,
    /// Height (span) h_R \[m\].
    pub height_m: f64,
    /// η = D/h_R, the share of the rudder height in the propeller slipstream.
    pub eta: f64,
    /// |δ| ≤ δ_max \[rad\].
    pub max_rad: f64,
    /// Steering gear rate δ̇_max [rad/s].
    pub rate_radps: f64,
    /// Steering gear time constant T_δ \[s\] (0 = rate-limited ramp).
    pub time_constant_s: f64,
    pub a_h: f64,
    pub x_h_prime: f64,
    pub x_r_prime: f64,
    /// 1 − t_R.
    pub one_minus_t_r: f64,
    /// Thesis flow straightening γ.
    pub gamma: f64,
    /// Thesis k_x (slipstream contraction).
    pub k_x: f64,
    /// Thesis wake at the rudder in straight motion w_R0.
    pub w_r0: f64,
    /// Propeller-rotation asymmetry a in C_R = 1 − a tanh(δ/1°).
    pub c_r_asymmetry: f64,
}

/// Inflow the rudder sees, from the hull motion and the propeller.
#[derive(Debug, Clone, Copy)]
pub struct RudderInflow {
    /// Total speed U [m/s].
    pub u_total: f64,
    /// Surge speed u [m/s].
    pub u: f64,
    /// Drift angle β \[rad\].
    pub beta: f64,
    /// r' = rL/U.
    pub r_prime: f64,
    /// Propeller speed [rev/s] and pitch \[m\].
    pub n_rps: f64,
    pub pitch_m: f64,
    /// Propeller's effective wake w_P and straight-ahead w_P0.
    pub w_p: f64,
    pub w_p0: f64,
    /// Propeller J_P and K_T (MMG slipstream).
    pub j_p: f64,
    pub k_t: f64,
}

#[derive(Debug, Clone, Copy, Default)]
pub struct RudderOutput {
    /// Effective inflow angle α_R \[rad\].
    pub alpha_r: f64,
    /// Normal force F_N \[N\].
    pub f_n: f64,
    /// (U_R/U)², the inflow-speed factor the fin shares.
    pub u_r2_ratio: f64,
    /// Whether the thesis slip ratio was clamped to [0, 0.95] (§6 guard).
    pub slip_clamped: bool,
}

/// The rudder angle δ with the terms that depend on δ alone, computed once per instant and
/// shared by the evaluations at that instant.
#[derive(Debug, Clone, Copy)]
pub struct RudderAngle {
    /// Hydrodynamic rudder angle δ \[rad\].
    pub rad: f64,
    /// sin δ and cos δ.
    pub sin: f64,
    pub cos: f64,
    /// Propeller-rotation factor C_R(δ) of the thesis rudders (1 for the MMG rudder).
    pub c_r: f64,
}

impl RudderAngle {
    pub fn new(rd: &Rudder, delta: f64) -> Self {
        let (sin, cos) = math::sin_cos(delta);
        let c_r = match rd.model {
            RudderModel::Mmg(_) => 1.0,
            _ => propeller_rotation_factor(rd.c_r_asymmetry, delta),
        };
        RudderAngle { rad: delta, sin, cos, c_r }
    }
}

/// C_R = 1 − a tanh(δ/1°): 0.935 to starboard, 1.065 to port, continuous (MODEL.md §6).
#[inline]
pub fn propeller_rotation_factor(a: f64, delta_rad: f64) -> f64 {
    1.0 - a * tanh(delta_rad / 1f64.to_radians())
}

/// tanh x = sign(x) (1 − e^(−2|x|))/(1 + e^(−2|x|)): one exp, half the cost of libm's tanh, and
/// odd by construction (port mirrors starboard exactly).
#[inline]
fn tanh(x: f64) -> f64 {
    let e = math::exp(-2.0 * x.abs());
    ((1.0 - e) / (1.0 + e)).copysign(x)
}

/// Thesis slipstream factor g(s) = η κ [2 − (2 − κ)s] s/(1 − s)² (MODEL.md §6).
#[inline]
pub fn slipstream_g(eta: f64, kappa: f64, s: f64) -> f64 {
    eta * kappa * (2.0 - (2.0 - kappa) * s) * s / ((1.0 - s) * (1.0 - s))
}

/// Normal-force coefficient C_N(α_R) of the thesis rudders.
#[inline]
pub fn normal_force_coefficient(model: &RudderModel, alpha: f64) -> f64 {
    match model {
        RudderModel::Fujii { slope } => slope * math::sin(alpha),
        RudderModel::Flap(table) => {
            let (cl, cd) = table.coefficients(alpha.abs());
            let (sa, ca) = math::sin_cos(alpha);
            cl * alpha.signum() * ca + cd * sa
        }
        RudderModel::Mmg(m) => m.f_alpha * math::sin(alpha),
    }
}

/// Rudder force (X_R, Y_R, N_R about midship) at hydrodynamic rudder angle `delta`.
/// `lift_scale` is the `rudder_lift` effect (MODEL.md §10); `rho`, `l` water density and L.
#[inline]
pub fn rudder_force(
    rd: &Rudder,
    flow: &RudderInflow,
    delta: &RudderAngle,
    lift_scale: f64,
    rho: f64,
    l: f64,
) -> (Forces, RudderOutput) {
    let (f_n, out) = match &rd.model {
        RudderModel::Mmg(m) => mmg_normal_force(rd, m, flow, delta.rad, rho, l),
        model => thesis_normal_force(rd, model, flow, delta.rad, delta.c_r, rho),
    };
    let f_n = f_n * lift_scale;
    let (s, c) = (delta.sin, delta.cos);
    let forces = Forces {
        x: -rd.one_minus_t_r * f_n * s,
        y: -(1.0 + rd.a_h) * f_n * c,
        n: -(rd.x_r_prime + rd.a_h * rd.x_h_prime) * l * f_n * c,
        k: 0.0,
    };
    (forces, RudderOutput { f_n, ..out })
}

/// F_N = ½ ρ A_R U² C_N(α_R) U'_R² (MODEL.md §6); `c_r` = C_R(δ).
fn thesis_normal_force(
    rd: &Rudder,
    model: &RudderModel,
    f: &RudderInflow,
    delta: f64,
    c_r: f64,
    rho: f64,
) -> (f64, RudderOutput) {
    let beta_r = f.beta - 2.0 * rd.x_r_prime * f.r_prime;
    let alpha_r = delta - rd.gamma * beta_r;
    let w_r = if f.w_p0 > 0.0 { rd.w_r0 * f.w_p / f.w_p0 } else { rd.w_r0 };
    let (s, slip_clamped) = if f.n_rps > 1e-9 {
        let s_raw = 1.0 - (1.0 - f.w_p) * f.u / (f.n_rps * f.pitch_m);
        (s_raw.clamp(0.0, 0.95), !(0.0..=0.95).contains(&s_raw))
    } else {
        (0.0, false)
    };
    let eta = rd.eta;
    let kappa = rd.k_x * (1.0 - f.w_p) / (1.0 - w_r);
    let u_r2_ratio = (1.0 - w_r).powi(2) * (1.0 + c_r * slipstream_g(eta, kappa, s));
    let f_n = 0.5 * rho * rd.area_m2 * f.u_total * f.u_total * normal_force_coefficient(model, alpha_r) * u_r2_ratio;
    (f_n, RudderOutput { alpha_r, f_n, u_r2_ratio, slip_clamped })
}

/// MMG rudder normal force (MODEL.md §9).
fn mmg_normal_force(
    rd: &Rudder,
    m: &MmgRudder,
    f: &RudderInflow,
    delta: f64,
    rho: f64,
    _l: f64,
) -> (f64, RudderOutput) {
    let eta = rd.eta;
    let slip = if f.j_p > 1e-9 {
        let root = (1.0 + 8.0 * f.k_t / (std::f64::consts::PI * f.j_p * f.j_p)).sqrt();
        eta * (1.0 + m.kappa * (root - 1.0)).powi(2) + (1.0 - eta)
    } else {
        1.0
    };
    let u_r = m.epsilon * f.u * (1.0 - f.w_p) * slip.max(0.0).sqrt();
    let beta_r = f.beta - m.l_r_prime * f.r_prime;
    let gamma_r = if beta_r < 0.0 { m.gamma_r_minus } else { m.gamma_r_plus };
    let v_r = f.u_total * gamma_r * beta_r;
    let u_r2 = u_r * u_r + v_r * v_r;
    let alpha_r = delta - math::atan2(v_r, u_r);
    let f_n = 0.5 * rho * rd.area_m2 * u_r2 * m.f_alpha * math::sin(alpha_r);
    let u_r2_ratio = if f.u_total > 0.0 { u_r2 / (f.u_total * f.u_total) } else { 0.0 };
    (f_n, RudderOutput { alpha_r, f_n, u_r2_ratio, slip_clamped: false })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rotation_factor_matches_model_md() {
        assert!((propeller_rotation_factor(0.065, 10f64.to_radians()) - 0.935).abs() < 1e-6);
        assert!((propeller_rotation_factor(0.065, -10f64.to_radians()) - 1.065).abs() < 1e-6);
        assert_eq!(propeller_rotation_factor(0.065, 0.0), 1.0);
    }

    const C_L: [f64; 10] = [0.0, 0.33, 0.66, 0.97, 1.26, 1.52, 1.74, 1.90, 1.95, 1.75];
    const C_D: [f64; 10] = [0.012, 0.03, 0.08, 0.16, 0.27, 0.41, 0.57, 0.75, 0.95, 1.15];

    /// The equally spaced lookup and the search give the same interpolation, at the nodes, between
    /// them, at the ends and beyond (held), for the 5° table in radians.
    #[test]
    fn flap_lookup_interpolates_the_table() {
        let rad: Vec<f64> = (0..10).map(|i| (5.0 * i as f64).to_radians()).collect();
        let uniform = FlapTable::new(&rad, &C_L, &C_D, 1.3);
        let searched = FlapTable { inv_step: None, ..uniform.clone() };
        assert!(uniform.inv_step.is_some());
        for k in 0..=1000 {
            let a = k as f64 * 0.001;
            let (u, s) = (uniform.coefficients(a), searched.coefficients(a));
            assert!((u.0 - s.0).abs() < 1e-15 && (u.1 - s.1).abs() < 1e-15, "α = {a}: {u:?} vs {s:?}");
        }
        for (i, &a) in rad.iter().enumerate() {
            let (cl, cd) = uniform.coefficients(a);
            assert!((cl - 1.3 * C_L[i]).abs() < 1e-14 && (cd - C_D[i]).abs() < 1e-14, "node {i}");
        }
        let mid = uniform.coefficients(0.5 * (rad[2] + rad[3]));
        assert!((mid.0 - 1.3 * 0.815).abs() < 1e-12 && (mid.1 - 0.12).abs() < 1e-12);
        assert_eq!(uniform.coefficients(1.2), (1.3 * 1.75, 1.15));
        assert!(uniform.coefficients(f64::NAN).0.is_nan());
    }

    #[test]
    fn flap_coefficient_is_odd_in_alpha() {
        let deg: Vec<f64> = (0..10).map(|i| (5 * i) as f64).collect();
        let rad: Vec<f64> = deg.iter().map(|d| d.to_radians()).collect();
        let m = RudderModel::Flap(FlapTable::new(&rad, &C_L, &C_D, 1.0));
        for a in [3.0f64, 12.0, 27.0, 44.0] {
            let (p, n) = (normal_force_coefficient(&m, a.to_radians()), normal_force_coefficient(&m, -a.to_radians()));
            assert!((p + n).abs() < 1e-12, "C_N not odd at {a}°");
            assert!(p > 0.0);
        }
    }
}
