//! Optional fixed fin aft, in the rudder's inflow (MODEL.md §6a; thesis eq. 39–48).

use super::forces::Forces;
use super::math;
use std::f64::consts::PI;

#[derive(Debug, Clone, Copy)]
pub struct Fin {
    /// Area A_F \[m²\].
    pub area_m2: f64,
    /// Longitudinal position x'_F (fraction of L, + forward).
    pub x_prime: f64,
    /// Effective aspect ratio AR_F = 2 h_F²/A_F (hull-mounted: twice the geometric one).
    pub aspect_ratio: f64,
    /// Oswald efficiency e (0.85).
    pub efficiency: f64,
    /// Wetted sides counted in C_D0 (2 for a plate, the thesis counts 1).
    pub friction_sides: f64,
}

/// Fin force at drift β \[rad\], r', speed U [m/s] and rudder inflow factor (U_R/U)².
/// Lift across the flow with the sign of α_F = γ β_F, drag along it (MODEL.md §6a).
#[inline]
pub fn fin_force(
    fin: &Fin,
    gamma: f64,
    beta: f64,
    r_prime: f64,
    u_total: f64,
    u_r2_ratio: f64,
    rho: f64,
    l: f64,
    d: f64,
    nu: f64,
) -> Forces {
    let beta_f = beta - fin.x_prime * r_prime;
    let alpha_f = gamma * beta_f;
    let c_l_section = 2.0 * PI * alpha_f;
    let c_l = c_l_section / (1.0 + 2.0 / (fin.efficiency * fin.aspect_ratio));
    let rn = (u_total * l / nu).max(1e3);
    let c_d0 = fin.friction_sides * 0.075 / (rn.log10() - 2.0).powi(2);
    let c_d = c_d0 + c_l * c_l / (PI * fin.efficiency * fin.aspect_ratio);
    let scale = fin.area_m2 / (l * d) * u_r2_ratio;
    let (lift, drag) = (scale * c_l, scale * c_d);
    let (sb, cb) = math::sin_cos(beta_f);
    let x = lift * sb - drag * cb;
    let y = lift * cb + drag * sb;
    let q = 0.5 * rho * l * d * u_total * u_total;
    Forces { x: x * q, y: y * q, n: fin.x_prime * y * q * l, k: 0.0 }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fin_opposes_sway_and_only_drags_straight_ahead() {
        let fin = Fin { area_m2: 10.0, x_prime: -0.48, aspect_ratio: 1.25, efficiency: 0.85, friction_sides: 2.0 };
        let straight = fin_force(&fin, 0.5, 0.0, 0.0, 8.0, 1.0, 1025.0, 190.5, 7.9, 1.19e-6);
        assert!(straight.x < 0.0 && straight.y == 0.0);
        // β > 0: the ship moves to port; the fin pushes to starboard.
        let drifting = fin_force(&fin, 0.5, 0.1, 0.0, 8.0, 1.0, 1025.0, 190.5, 7.9, 1.19e-6);
        assert!(drifting.y > 0.0 && drifting.n < 0.0);
    }
}
