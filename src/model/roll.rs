//! Roll (MODEL.md §3–4): lateral forces act at half draft, z_H = KG − d/2 below G, and the hull
//! restores and damps: (I_44 + a_44) ṗ = K − b_44 p − c_44 φ.

use super::forces::Forces;

#[derive(Debug, Clone, Copy)]
pub struct Roll {
    /// Height of G above the point where lateral forces act, z_H = KG − d/2 \[m\].
    pub z_h_m: f64,
    /// Restoring c_44 = m g GM [N·m/rad].
    pub c44: f64,
    /// Damping b_44 = 2ζ√(c_44 (I_44 + a_44)) [N·m·s/rad].
    pub b44: f64,
    /// Roll inertia with added inertia I_44 + a_44 [kg·m²].
    pub inertia: f64,
    /// Capsize angle that ends a run \[rad\].
    pub capsize_rad: f64,
}

impl Roll {
    /// Undamped natural roll period T_φ = 2π √((I_44 + a_44)/c_44) \[s\] (MODEL.md §6b): the
    /// time scale the integration step must resolve besides L/U0.
    pub fn natural_period_s(&self) -> f64 {
        std::f64::consts::TAU * (self.inertia / self.c44).sqrt()
    }
}

/// Heeling moment of a lateral force Y acting z_H below G: K = −z_H Y (thesis eq. 50–51).
/// A force to port (Y < 0) below G heels the ship to starboard (K > 0).
#[inline]
pub fn heeling_moment(z_h_m: f64, y_n: f64) -> f64 {
    -z_h_m * y_n
}

/// Hydrostatic restoring and damping moment −b_44 p − c_44 φ [N·m].
#[inline]
pub fn restoring_moment(roll: &Roll, damping_scale: f64, p: f64, phi: f64) -> Forces {
    Forces { k: -roll.b44 * damping_scale * p - roll.c44 * phi, ..Forces::ZERO }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn natural_period_of_a_unit_oscillator() {
        let r = Roll { z_h_m: 0.0, c44: 4.0, b44: 0.0, inertia: 1.0, capsize_rad: 1.0 };
        assert!((r.natural_period_s() - std::f64::consts::PI).abs() < 1e-12);
    }

    #[test]
    fn rudder_force_to_port_heels_to_starboard() {
        assert!(heeling_moment(10.0, -1e5) > 0.0);
    }
}
