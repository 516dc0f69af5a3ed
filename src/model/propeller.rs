//! Propeller thrust and torque (MODEL.md §5.1, §5.3; MMG wake of §9).

use super::math;
use super::open_water::OpenWater;
use std::f64::consts::PI;

/// How the effective wake changes with the propeller's inflow angle β_P.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum WakeModel {
    /// Thesis: w_P = w_P0 exp(−c β_P²), c = 4.0.
    Thesis { decay: f64 },
    /// MMG: 1 − w_P = (1 − w_P0)[1 + (1 − e^(−C_1|β_P|))(C_2 − 1)], C_2 by the sign of β_P.
    Mmg { c1: f64, c2_plus: f64, c2_minus: f64 },
}

#[derive(Debug, Clone)]
pub struct Propeller {
    /// Diameter D \[m\].
    pub diameter_m: f64,
    /// Pitch P = (P/D) D \[m\].
    pub pitch_m: f64,
    pub open_water: OpenWater,
    /// Wake fraction in straight motion w_P0.
    pub w_p0: f64,
    /// Thrust deduction t_P0.
    pub t_p0: f64,
    /// Longitudinal position x'_P (fraction of L, + forward).
    pub x_p_prime: f64,
    pub wake: WakeModel,
}

/// What the propeller does at one instant.
#[derive(Debug, Clone, Copy, Default)]
pub struct PropellerOutput {
    /// Effective wake fraction w_P.
    pub w_p: f64,
    /// Advance ratio J_P.
    pub j_p: f64,
    /// Open-water thrust coefficient K_T(J_P).
    pub k_t: f64,
    /// Propeller thrust T = C_tP ρ n² D⁴ K_T \[N\] (before thrust deduction).
    pub thrust_n: f64,
    /// Surge force on the ship X_P = (1 − t_P0) T \[N\].
    pub x_p_n: f64,
    /// Delivered power P_D = 2π n Q \[W\]; NaN when the curve has no K_Q.
    pub power_w: f64,
}

/// Effective wake fraction w_P at inflow angle β_P = β − x'_P r' \[rad\].
#[inline]
pub fn wake_fraction(p: &Propeller, beta_p: f64) -> f64 {
    match p.wake {
        WakeModel::Thesis { decay } => p.w_p0 * math::exp(-decay * beta_p * beta_p),
        WakeModel::Mmg { c1, c2_plus, c2_minus } => {
            let c2 = if beta_p > 0.0 { c2_plus } else { c2_minus };
            1.0 - (1.0 - p.w_p0) * (1.0 + (1.0 - math::exp(-c1 * beta_p.abs())) * (c2 - 1.0))
        }
    }
}

/// Thrust, surge force and delivered power at surge speed `u_mps` (= U cos β), propeller speed
/// `n_rps`, effective wake `w_p`, thrust factor C_tP and torque factor C_Q.
#[inline]
pub fn propeller_force(
    p: &Propeller,
    rho: f64,
    u_mps: f64,
    n_rps: f64,
    w_p: f64,
    c_tp: f64,
    c_q: f64,
) -> PropellerOutput {
    if n_rps <= 1e-9 {
        return PropellerOutput { w_p, ..Default::default() };
    }
    let d = p.diameter_m;
    let j_p = u_mps * (1.0 - w_p) / (n_rps * d);
    let k_t = p.open_water.kt(j_p);
    let n2d4 = rho * n_rps * n_rps * d.powi(4);
    let thrust_n = c_tp * n2d4 * k_t;
    let power_w = match p.open_water.kq(j_p) {
        Some(k_q) => 2.0 * PI * n_rps * c_q * n2d4 * d * k_q,
        None => f64::NAN,
    };
    PropellerOutput { w_p, j_p, k_t, thrust_n, x_p_n: (1.0 - p.t_p0) * thrust_n, power_w }
}
