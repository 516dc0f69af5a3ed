//! Mass, added mass and inertia (MODEL.md §4; Söding 1982, Clarke 1983).

use std::f64::consts::PI;

/// Surge added mass m_x = 2.7 ρ ∇^(5/3) / L² \[kg\] (Söding 1982).
pub fn surge_added_mass_soding(rho: f64, volume_m3: f64, l: f64) -> f64 {
    2.7 * rho * volume_m3.powf(5.0 / 3.0) / (l * l)
}

/// Sway added mass m_y = (π/2) ρ L d² [1 + 0.16 C_B B/d − 5.1 (B/L)²] \[kg\] (Clarke 1983).
pub fn sway_added_mass_clarke(rho: f64, l: f64, b: f64, d: f64, c_b: f64) -> f64 {
    PI / 2.0 * rho * l * d * d * (1.0 + 0.16 * c_b * b / d - 5.1 * (b / l).powi(2))
}

/// Added yaw inertia i_zz = (π/24) ρ L³ d² [1 + 0.2 C_B B/d − 4 B/L] [kg m²] (Clarke 1983).
pub fn yaw_added_inertia_clarke(rho: f64, l: f64, b: f64, d: f64, c_b: f64) -> f64 {
    PI / 24.0 * rho * l.powi(3) * d * d * (1.0 + 0.2 * c_b * b / d - 4.0 * b / l)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// MODEL.md §4 check: Esso Osaka at C_B = 0.8325 gives m'_y = 0.2498.
    #[test]
    fn esso_osaka_sway_added_mass() {
        let (l, b, d) = (325.0, 53.0, 21.73);
        let c_b = 319_400.0 / 1.025 / (l * b * d);
        let m_y = sway_added_mass_clarke(1025.0, l, b, d, c_b);
        let prime = m_y / (0.5 * 1025.0 * l * l * d);
        assert!((prime - 0.2498).abs() < 0.00005, "m'_y = {prime}");
    }
}
