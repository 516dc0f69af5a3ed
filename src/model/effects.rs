//! The extra effects of MODEL.md §10: optional, named, off unless the ship file has their table.
//!
//! Effects that are forces of their own (wind, roll coupling, yaw moment, the test-only roll-rate
//! yaw moment) are pure functions here. The others modify a component and act where it is
//! computed: `rudder_lift` scales F_N, `rudder_offset` and `steering_delay` change the rudder
//! angle the hydrodynamics see, `roll_lever` scales z_H, `roll_damping` scales b_44,
//! `power_limit` scales P_lim, and `current` enters the kinematics (the equations of motion are
//! written in velocities through the water, which is exact for a uniform steady current).

use super::forces::{Forces, angle_of};
use crate::units::RHO_AIR_KGPM3;
use std::f64::consts::FRAC_PI_2;

/// Effect keys as in the ship file (`[effects.KEY]`) and in `discover`.
pub const EFFECT_KEYS: [&str; 11] = [
    "wind",
    "current",
    "roll_coupling",
    "rudder_lift",
    "rudder_offset",
    "steering_delay",
    "yaw_moment",
    "roll_lever",
    "roll_damping",
    "power_limit",
    "test_roll_rate_yaw",
];

/// Names of the effects that carry a force of their own, in the order of [`EffectForces`].
pub const FORCE_EFFECT_NAMES: [&str; 4] = ["wind", "roll_coupling", "yaw_moment", "test_roll_rate_yaw"];

/// The effects of a ship, SI, with "no effect" values where a table is absent.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Effects {
    /// True wind speed [m/s] and the direction it comes from [rad].
    pub wind: Option<(f64, f64)>,
    /// Current velocity over ground, earth-fixed (north, east) [m/s].
    pub current_ne_mps: (f64, f64),
    /// ΔY'_H and ΔN'_H per radian of heel.
    pub roll_coupling: Option<(f64, f64)>,
    pub rudder_lift_scale: f64,
    pub rudder_offset_rad: f64,
    pub steering_delay_s: f64,
    /// Constant N'.
    pub yaw_moment_n0: f64,
    pub roll_lever_scale: f64,
    pub roll_damping_scale: f64,
    pub power_limit_scale: f64,
    /// N' per p' = pL/U (test only, outside the discovery library).
    pub test_roll_rate_yaw_np: f64,
    /// Keys of the effects whose tables are present.
    pub active: Vec<&'static str>,
}

impl Effects {
    pub fn none() -> Self {
        Effects {
            rudder_lift_scale: 1.0,
            roll_lever_scale: 1.0,
            roll_damping_scale: 1.0,
            power_limit_scale: 1.0,
            ..Default::default()
        }
    }
}

/// The rudder angle the hydrodynamics see at time `t` [rad]: the actual rudder δ(t − s) of the
/// `steering_delay` effect plus the `rudder_offset` (MODEL.md §10). The one place both effects
/// act, for the simulation and for the discovery residuals alike.
#[inline]
pub fn hydrodynamic_rudder(e: &Effects, t: f64, actual_rudder_at: impl Fn(f64) -> f64) -> f64 {
    actual_rudder_at(t - e.steering_delay_s) + e.rudder_offset_rad
}

/// Forces of the force-bearing effects at one instant, in the order of [`FORCE_EFFECT_NAMES`].
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize)]
pub struct EffectForces {
    pub wind: Forces,
    pub roll_coupling: Forces,
    pub yaw_moment: Forces,
    pub test_roll_rate_yaw: Forces,
}

impl EffectForces {
    pub fn total(&self) -> Forces {
        self.wind + self.roll_coupling + self.yaw_moment + self.test_roll_rate_yaw
    }
    pub fn as_array(&self) -> [Forces; 4] {
        [self.wind, self.roll_coupling, self.yaw_moment, self.test_roll_rate_yaw]
    }
}

/// Windage of the ship above the waterline (DATA.md §1) and Blendermann's coefficients.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Windage {
    /// Lateral projected area A_L [m²].
    pub lateral_area_m2: f64,
    /// Frontal projected area A_F [m²].
    pub frontal_area_m2: f64,
    /// Centroid of A_L ahead of midship s_L [m].
    pub centroid_x_m: f64,
    /// Height of that centroid above the waterline s_H [m].
    pub centroid_height_m: f64,
    /// Length over all L_oa [m].
    pub loa_m: f64,
    pub c_dt: f64,
    pub c_dl_af_bow: f64,
    pub c_dl_af_stern: f64,
    pub delta_b: f64,
    pub kappa: f64,
}

/// Wind force and moments (MODEL.md §10, Blendermann 1994 as in Fossen's Handbook §10.1).
/// `u_g`, `v_g`: ship velocity over ground in body axes [m/s]; `psi` heading [rad];
/// `g_above_waterline_m` = d − KG (negative when G is above the waterline).
pub fn wind_force(
    w: &Windage,
    speed_mps: f64,
    from_rad: f64,
    psi: f64,
    u_g: f64,
    v_g: f64,
    g_above_waterline_m: f64,
) -> Forces {
    let (s_rel, c_rel) = (from_rad - psi).sin_cos();
    let u_a = -speed_mps * c_rel - u_g;
    let v_a = -speed_mps * s_rel - v_g;
    let q = 0.5 * RHO_AIR_KGPM3 * (u_a * u_a + v_a * v_a);
    if q == 0.0 {
        return Forces::ZERO;
    }
    // Angle of attack γ_A = atan2(−v_a, −u_a); its sine and cosine straight from the velocity.
    let gamma = angle_of(-v_a, -u_a);
    let v_abs = (u_a * u_a + v_a * v_a).sqrt();
    let (s_g, c_g) = (-v_a / v_abs, -u_a / v_abs);
    let c_dl_af = if gamma.abs() <= FRAC_PI_2 { w.c_dl_af_bow } else { w.c_dl_af_stern };
    let c_dl = c_dl_af * w.frontal_area_m2 / w.lateral_area_m2;
    let s2 = 2.0 * s_g * c_g; // sin 2γ_A
    let denom = 1.0 - 0.5 * w.delta_b * (1.0 - c_dl / w.c_dt) * s2 * s2;
    let x = -q * w.frontal_area_m2 * c_dl_af * c_g / denom;
    let y = -q * w.lateral_area_m2 * w.c_dt * s_g / denom;
    let n = y * w.loa_m * (w.centroid_x_m / w.loa_m - 0.18 * (gamma.abs() - FRAC_PI_2));
    let k = y * (w.kappa * w.centroid_height_m + g_above_waterline_m);
    Forces { x, y, n, k }
}

/// Heel-induced hydrodynamic force: ΔY' = y_φ φ, ΔN' = n_φ φ; its K acts at half draft.
#[inline]
pub fn roll_coupling_force(y_phi: f64, n_phi: f64, phi: f64, half_rho_l_d_u2: f64, l: f64, z_h_m: f64) -> Forces {
    let y = y_phi * phi * half_rho_l_d_u2;
    Forces { x: 0.0, y, n: n_phi * phi * half_rho_l_d_u2 * l, k: -z_h_m * y }
}

/// Constant yaw moment N' = n0 (single-screw side force, asymmetric flow).
#[inline]
pub fn yaw_moment_force(n0: f64, half_rho_l_d_u2: f64, l: f64) -> Forces {
    Forces { n: n0 * half_rho_l_d_u2 * l, ..Forces::ZERO }
}

/// Test-only yaw moment N' = n_p p', p' = pL/U.
#[inline]
pub fn test_roll_rate_yaw_force(n_p: f64, p: f64, u_total: f64, half_rho_l_d_u2: f64, l: f64) -> Forces {
    if u_total <= 0.0 {
        return Forces::ZERO;
    }
    Forces { n: n_p * p * l / u_total * half_rho_l_d_u2 * l, ..Forces::ZERO }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pctc() -> Windage {
        Windage {
            lateral_area_m2: 5400.0,
            frontal_area_m2: 870.0,
            centroid_x_m: 0.0,
            centroid_height_m: 13.6,
            loa_m: 199.0,
            c_dt: 0.95,
            c_dl_af_bow: 0.55,
            c_dl_af_stern: 0.60,
            delta_b: 0.8,
            kappa: 1.2,
        }
    }

    #[test]
    fn head_wind_only_resists() {
        let f = wind_force(&pctc(), 10.0, 0.0, 0.0, 0.0, 0.0, -9.0);
        assert!(f.x < 0.0);
        assert!(f.y.abs() < 1e-9 && f.n.abs() < 1e-6);
        // ½ ρ_a V² A_F C_Dl,AF at γ_A = 0, D = 1.
        assert!((f.x + 0.5 * 1.225 * 100.0 * 870.0 * 0.55).abs() < 1e-6);
    }

    #[test]
    fn beam_wind_from_starboard_pushes_to_port_and_heels_to_port() {
        let f = wind_force(&pctc(), 10.0, 90f64.to_radians(), 0.0, 0.0, 0.0, -9.0);
        assert!(f.y < 0.0);
        assert!(f.k < 0.0, "heel to leeward (port), K = {}", f.k);
        let mirrored = wind_force(&pctc(), 10.0, -90f64.to_radians(), 0.0, 0.0, 0.0, -9.0);
        assert!((f.y + mirrored.y).abs() < 1e-6 && (f.n + mirrored.n).abs() < 1e-3);
    }
}
