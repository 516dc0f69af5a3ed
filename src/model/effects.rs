//! The extra effects of MODEL.md §10: optional, named, off unless the ship file has their table.
//!
//! Effects that are forces of their own (wind, roll coupling, yaw moment, the test-only roll-rate
//! yaw moment) are pure functions here. The others modify a component and act where it is
//! computed: `rudder_lift` scales F_N, `rudder_offset` and `steering_delay` change the rudder
//! angle the hydrodynamics see, `roll_lever` scales z_H, `roll_damping` scales b_44,
//! `power_limit` scales P_lim, and `current` enters the kinematics (the equations of motion are
//! written in velocities through the water, which is exact for a uniform steady current).
//!
//! `rudder_roll_lever` is not in MODEL.md §10: it scales the lever of the rudder's lateral force
//! alone in K (z_R = scale × z_H, on top of `roll_lever`). MODEL.md §3 puts every lateral force
//! at half draft, but a rudder's centre of pressure is near its own mid-span, low at the stern,
//! and 4-DOF MMG models carry it as a lever z_R of its own. On the KVLCC2 (draft 21.0 m and
//! rudder 15.8 m high from DATA.md §3 at λ = 45.714, KG 18.6 m its assumption) the rudder's
//! centre is some 8.4 m above the keel against half draft's 10.5 m, z_R ≈ 1.26 z_H: an estimate
//! that takes the rudder's lower edge at the keel, which no source here gives. Off by default
//! (scale 1); the MARIN zig-zags ask for a larger z_R (their inward heel after each rudder
//! order is about three times the model's) and the held-out turn does not (README).

use super::forces::{Forces, angle_of};
use crate::units::RHO_AIR_KGPM3;
use std::f64::consts::FRAC_PI_2;

/// Effect keys as in the ship file (`[effects.KEY]`) and in `discover`.
pub const EFFECT_KEYS: [&str; 12] = [
    "wind",
    "current",
    "roll_coupling",
    "rudder_lift",
    "rudder_offset",
    "steering_delay",
    "yaw_moment",
    "roll_lever",
    "rudder_roll_lever",
    "roll_damping",
    "power_limit",
    "test_roll_rate_yaw",
];

/// Names of the effects that carry a force of their own, in the order of [`EffectForces`].
pub const FORCE_EFFECT_NAMES: [&str; 4] = ["wind", "roll_coupling", "yaw_moment", "test_roll_rate_yaw"];

/// The effects of a ship, SI, with "no effect" values where a table is absent.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Effects {
    /// The true wind.
    pub wind: Option<TrueWind>,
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
    /// Multiplies the rudder force's lever in K on top of `roll_lever_scale`.
    pub rudder_roll_lever_scale: f64,
    pub roll_damping_scale: f64,
    pub power_limit_scale: f64,
    /// N' per p' = pL/U (test only, outside the discovery library).
    pub test_roll_rate_yaw_np: f64,
    /// Keys of the effects whose tables are present.
    pub active: Vec<&'static str>,
}

/// The true wind of the `wind` effect: its speed and the direction it comes from, with the air's
/// velocity over ground derived once (the fields are private so the three always agree).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrueWind {
    speed_mps: f64,
    from_rad: f64,
    /// The air's velocity over ground, earth-fixed (north, east) [m/s].
    air_ne_mps: (f64, f64),
}

impl TrueWind {
    /// Wind of `speed_mps` [m/s] coming from `from_rad` [rad, 0 = from the north, + clockwise].
    pub fn new(speed_mps: f64, from_rad: f64) -> Self {
        let (s, c) = from_rad.sin_cos();
        TrueWind { speed_mps, from_rad, air_ne_mps: (-speed_mps * c, -speed_mps * s) }
    }

    pub fn speed_mps(&self) -> f64 {
        self.speed_mps
    }

    pub fn from_rad(&self) -> f64 {
        self.from_rad
    }

    /// The apparent wind in body axes [m/s]: the air's velocity relative to a ship moving over
    /// ground at (`u_g`, `v_g`) (body axes) with heading ψ given as (sin ψ, cos ψ).
    #[inline]
    pub fn apparent_body(&self, heading: (f64, f64), u_g: f64, v_g: f64) -> (f64, f64) {
        let (sn, cs) = heading;
        let (an, ae) = self.air_ne_mps;
        (an * cs + ae * sn - u_g, ae * cs - an * sn - v_g)
    }
}

impl Effects {
    pub fn none() -> Self {
        Effects {
            rudder_lift_scale: 1.0,
            roll_lever_scale: 1.0,
            rudder_roll_lever_scale: 1.0,
            roll_damping_scale: 1.0,
            power_limit_scale: 1.0,
            ..Default::default()
        }
    }
}

/// The rudder angle the hydrodynamics see at time `t` \[rad\]: the actual rudder δ(t − s) of the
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
    /// Lateral projected area A_L \[m²\].
    pub lateral_area_m2: f64,
    /// Frontal projected area A_F \[m²\].
    pub frontal_area_m2: f64,
    /// Centroid of A_L ahead of midship s_L \[m\].
    pub centroid_x_m: f64,
    /// Height of that centroid above the waterline s_H \[m\].
    pub centroid_height_m: f64,
    /// Length over all L_oa \[m\].
    pub loa_m: f64,
    pub c_dt: f64,
    pub c_dl_af_bow: f64,
    pub c_dl_af_stern: f64,
    pub delta_b: f64,
    pub kappa: f64,
}

/// Wind force and moments (MODEL.md §10, Blendermann 1994 as in Fossen's Handbook §10.1).
/// `u_a`, `v_a`: the apparent wind, the air's velocity relative to the ship, in body axes [m/s]
/// (see [`TrueWind::apparent_body`]); `g_above_waterline_m` = d − KG (negative when G is above
/// the waterline).
pub fn wind_force(w: &Windage, u_a: f64, v_a: f64, g_above_waterline_m: f64) -> Forces {
    let v2 = u_a * u_a + v_a * v_a;
    if v2 == 0.0 {
        return Forces::ZERO;
    }
    // Angle of attack γ_A = atan2(−v_a, −u_a); its sine and cosine are −v_a/V and −u_a/V.
    let gamma = angle_of(-v_a, -u_a);
    let v_abs = v2.sqrt();
    let c_dl_af = if gamma.abs() <= FRAC_PI_2 { w.c_dl_af_bow } else { w.c_dl_af_stern };
    let c_dl = c_dl_af * w.frontal_area_m2 / w.lateral_area_m2;
    let s2 = 2.0 * u_a * v_a / v2; // sin 2γ_A
    let denom = 1.0 - 0.5 * w.delta_b * (1.0 - c_dl / w.c_dt) * s2 * s2;
    // −q A C cos γ_A / D with q = ½ ρ_a V² and cos γ_A = −u_a/V, so ½ ρ_a A C u_a V / D (and so Y).
    let half_rho_v_over_d = 0.5 * RHO_AIR_KGPM3 * v_abs / denom;
    let x = half_rho_v_over_d * w.frontal_area_m2 * c_dl_af * u_a;
    let y = half_rho_v_over_d * w.lateral_area_m2 * w.c_dt * v_a;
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

    /// The wind force on the PCTC at rest with heading `psi` [rad], G 9 m above the waterline.
    fn wind_at(speed: f64, from: f64, psi: f64) -> Forces {
        let (u_a, v_a) = TrueWind::new(speed, from).apparent_body(psi.sin_cos(), 0.0, 0.0);
        wind_force(&pctc(), u_a, v_a, -9.0)
    }

    /// The apparent wind depends only on the wind relative to the heading and on the ship's own
    /// motion: a wind from 30° on a ship heading 0 is one from 100° on a ship heading 70°.
    #[test]
    fn apparent_wind_is_relative_to_heading_and_motion() {
        let a = TrueWind::new(12.0, 30f64.to_radians()).apparent_body(0f64.sin_cos(), 5.0, 0.5);
        let b = TrueWind::new(12.0, 100f64.to_radians()).apparent_body(70f64.to_radians().sin_cos(), 5.0, 0.5);
        assert!((a.0 - b.0).abs() < 1e-12 && (a.1 - b.1).abs() < 1e-12);
        // Head wind on a ship making 5 m/s: 17 m/s from ahead.
        let h = TrueWind::new(12.0, 0.0).apparent_body(0f64.sin_cos(), 5.0, 0.0);
        assert!((h.0 + 17.0).abs() < 1e-12 && h.1.abs() < 1e-12);
    }

    /// The rewritten formula equals Blendermann's as MODEL.md writes it (q, γ_A, cos γ_A, D) at
    /// every angle of attack.
    #[test]
    fn matches_blendermann_written_out() {
        let w = pctc();
        for i in 0..36 {
            let gamma = (i as f64 * 10.0 - 175.0).to_radians();
            let v = 15.0;
            let (u_a, v_a) = (-v * gamma.cos(), -v * gamma.sin());
            let f = wind_force(&w, u_a, v_a, -9.0);
            let q = 0.5 * RHO_AIR_KGPM3 * v * v;
            let c_dl_af = if gamma.abs() <= FRAC_PI_2 { w.c_dl_af_bow } else { w.c_dl_af_stern };
            let c_dl = c_dl_af * w.frontal_area_m2 / w.lateral_area_m2;
            let d = 1.0 - 0.5 * w.delta_b * (1.0 - c_dl / w.c_dt) * (2.0 * gamma).sin().powi(2);
            let x = -q * w.frontal_area_m2 * c_dl_af * gamma.cos() / d;
            let y = -q * w.lateral_area_m2 * w.c_dt * gamma.sin() / d;
            let n = y * (w.centroid_x_m - 0.18 * (gamma.abs() - FRAC_PI_2) * w.loa_m);
            let tol = 1e-9 * q * w.lateral_area_m2;
            assert!((f.x - x).abs() < tol && (f.y - y).abs() < tol, "at γ = {}°", gamma.to_degrees());
            assert!((f.n - n).abs() < tol * w.loa_m, "N at γ = {}°", gamma.to_degrees());
        }
    }

    #[test]
    fn head_wind_only_resists() {
        let f = wind_at(10.0, 0.0, 0.0);
        assert!(f.x < 0.0);
        assert!(f.y.abs() < 1e-9 && f.n.abs() < 1e-6);
        // ½ ρ_a V² A_F C_Dl,AF at γ_A = 0, D = 1.
        assert!((f.x + 0.5 * 1.225 * 100.0 * 870.0 * 0.55).abs() < 1e-6);
    }

    #[test]
    fn beam_wind_from_starboard_pushes_to_port_and_heels_to_port() {
        let f = wind_at(10.0, 90f64.to_radians(), 0.0);
        assert!(f.y < 0.0);
        assert!(f.k < 0.0, "heel to leeward (port), K = {}", f.k);
        let mirrored = wind_at(10.0, -90f64.to_radians(), 0.0);
        assert!((f.y + mirrored.y).abs() < 1e-6 && (f.n + mirrored.n).abs() < 1e-3);
    }
}
