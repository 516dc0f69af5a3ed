//! Hull forces (MODEL.md §7) and the derivative estimates they use (Lee et al. 2003,
//! Kijima et al. 1990).
//!
//! Derivatives are in the v-form (per v' = v/U, r' = rL/U). In the thesis form `x_vr` and `y_r`
//! hold the lumped (X'_vr + m'_y) and (Y'_r − m'_x), as the ITTC Esso Osaka set lists them; in the
//! MMG form (§9) they are the pure derivatives.

use super::forces::Forces;

/// The 16 hull derivatives, in the fixed order of [`DERIVATIVE_NAMES`].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct HullDerivatives {
    pub x_vv: f64,
    pub x_vr: f64,
    pub x_rr: f64,
    pub x_vvvv: f64,
    pub y_v: f64,
    pub y_r: f64,
    pub y_vvv: f64,
    pub y_vvr: f64,
    pub y_vrr: f64,
    pub y_rrr: f64,
    pub n_v: f64,
    pub n_r: f64,
    pub n_vvv: f64,
    pub n_vvr: f64,
    pub n_vrr: f64,
    pub n_rrr: f64,
}

/// Ship-file names of the derivatives (the keys of `[hull.derivatives]` and `[hull.corrections]`).
pub const DERIVATIVE_NAMES: [&str; 16] = [
    "x_vv", "x_vr", "x_rr", "x_vvvv", "y_v", "y_r", "y_vvv", "y_vvr", "y_vrr", "y_rrr", "n_v", "n_r", "n_vvv", "n_vvr",
    "n_vrr", "n_rrr",
];

impl HullDerivatives {
    pub fn as_array(&self) -> [f64; 16] {
        [
            self.x_vv,
            self.x_vr,
            self.x_rr,
            self.x_vvvv,
            self.y_v,
            self.y_r,
            self.y_vvv,
            self.y_vvr,
            self.y_vrr,
            self.y_rrr,
            self.n_v,
            self.n_r,
            self.n_vvv,
            self.n_vvr,
            self.n_vrr,
            self.n_rrr,
        ]
    }

    pub fn from_array(a: [f64; 16]) -> Self {
        let [x_vv, x_vr, x_rr, x_vvvv, y_v, y_r, y_vvv, y_vvr, y_vrr, y_rrr, n_v, n_r, n_vvv, n_vvr, n_vrr, n_rrr] = a;
        Self { x_vv, x_vr, x_rr, x_vvvv, y_v, y_r, y_vvv, y_vvr, y_vrr, y_rrr, n_v, n_r, n_vvv, n_vvr, n_vrr, n_rrr }
    }
}

/// Non-dimensional hull forces (X'_H, Y'_H, N'_H) of MODEL.md §7 at v' and r'.
/// `x0_prime` is the straight-ahead resistance X'_0 (or R'_0), entering with a minus sign.
#[inline]
pub fn hull_force_prime(d: &HullDerivatives, x0_prime: f64, v: f64, r: f64) -> (f64, f64, f64) {
    let (v2, r2) = (v * v, r * r);
    let x = -x0_prime + d.x_vv * v2 + d.x_vr * v * r + d.x_rr * r2 + d.x_vvvv * v2 * v2;
    let y = d.y_v * v + d.y_r * r + d.y_vvv * v2 * v + d.y_vvr * v2 * r + d.y_vrr * v * r2 + d.y_rrr * r2 * r;
    let n = d.n_v * v + d.n_r * r + d.n_vvv * v2 * v + d.n_vvr * v2 * r + d.n_vrr * v * r2 + d.n_rrr * r2 * r;
    (x, y, n)
}

/// Dimensional hull force [N, N·m] from the prime forces at speed U:
/// X = ½ρLdU² X', N = ½ρL²dU² N' (MODEL.md §1). K is set by the roll module.
#[inline]
pub fn hull_force(
    d: &HullDerivatives,
    x0_prime: f64,
    v_prime: f64,
    r_prime: f64,
    half_rho_l_d_u2: f64,
    l: f64,
) -> Forces {
    let (x, y, n) = hull_force_prime(d, x0_prime, v_prime, r_prime);
    Forces { x: x * half_rho_l_d_u2, y: y * half_rho_l_d_u2, n: n * half_rho_l_d_u2 * l, k: 0.0 }
}

/// Hull form numbers the estimates need.
#[derive(Debug, Clone, Copy)]
pub struct HullForm {
    /// Block coefficient at the actual loading condition.
    pub c_b: f64,
    /// Mean draft / L.
    pub d_over_l: f64,
    /// B / L.
    pub b_over_l: f64,
    /// Mean draft / B.
    pub d_over_b: f64,
    /// Non-dimensional trim τ' = (d_a − d_f)/d.
    pub trim_prime: f64,
    /// Non-dimensional mass m' = m/(½ρL²d).
    pub m_prime: f64,
    /// Non-dimensional sway added mass m'_y.
    pub m_y_prime: f64,
}

/// Lee et al. 2003 estimates (MODEL.md §7) for the derivatives Lee gives. `None` where Lee's
/// formula could not be recovered from the thesis (Y'_r, N'_r) — take those from Kijima.
/// The X derivatives other than X'_vr are zero in the PCTC form (thesis eq. 12).
pub fn lee_estimate(name: &str, f: &HullForm, sr: f64, x_vr_over_my: f64) -> Option<f64> {
    let dl = f.d_over_l;
    let x = f.c_b * f.b_over_l;
    Some(match name {
        "x_vv" | "x_rr" | "x_vvvv" => 0.0,
        // Lumped X'_vr + m'_y with X'_vr = ratio · m'_y.
        "x_vr" => (1.0 + x_vr_over_my) * f.m_y_prime,
        "y_v" => -(0.145 + 2.25 * dl + 0.2 * sr),
        "n_v" => -(0.222 - 0.1 * sr) + 0.00484 / dl,
        "y_vvv" => (1.281 * dl + 0.031) / dl,
        "y_rrr" => (0.029 * x - 0.004) / dl,
        "y_vvr" => (0.628 * x - 0.066) / dl,
        "y_vrr" => (0.4 * dl + 0.007) / dl,
        "n_vvv" => (0.188 * dl - 0.01) / dl,
        "n_rrr" => (0.014 * x - 0.002) / dl,
        "n_vvr" => (0.178 * x - 0.037) / dl,
        "n_vrr" => (0.158 * dl - 0.005) / dl,
        _ => return None,
    })
}

/// Kijima et al. 1990 linear derivatives, β-form converted to v-form, with the trim corrections
/// of DATA.md §5. `None` for the nonlinear terms: Kijima's are of the β|β| type and must not be
/// mapped onto the cubic ones (MODEL.md §7).
pub fn kijima_estimate(name: &str, f: &HullForm) -> Option<f64> {
    let k = 2.0 * f.d_over_l;
    let x = f.c_b * f.b_over_l;
    let tau = f.trim_prime;
    let e = f.d_over_b * (1.0 - f.c_b); // d(1 − C_B)/B
    Some(match name {
        "y_v" => -(std::f64::consts::FRAC_PI_2 * k + 1.4 * x) * (1.0 + (25.0 * x - 2.25) * tau),
        // Lumped Y'_r − m'_x = m' − 1.5 x (…): Kijima's Y'_r includes (m' + m'_x).
        "y_r" => f.m_prime - 1.5 * x * (1.0 + (571.0 * e * e - 81.0 * e + 2.1) * tau),
        "n_v" => -k * (1.0 - tau),
        "n_r" => (-0.54 * k + k * k) * (1.0 + (34.0 * x - 3.4) * tau),
        _ => return None,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Esso Osaka at C_B 0.8325 (DATA.md §2): L 325, B 53, d 21.73, ∇ from 319,400 t.
    fn esso() -> HullForm {
        let (l, b, d) = (325.0, 53.0, 21.73);
        let vol = 319_400.0 / 1.025;
        let c_b = vol / (l * b * d);
        let m_prime = vol / (0.5 * l * l * d);
        let m_y_prime = std::f64::consts::PI * d / l * (1.0 + 0.16 * c_b * b / d - 5.1 * (b / l).powi(2));
        HullForm { c_b, d_over_l: d / l, b_over_l: b / l, d_over_b: d / b, trim_prime: 0.0, m_prime, m_y_prime }
    }

    #[test]
    fn kijima_linear_terms_match_data_md() {
        let f = esso();
        let want = [("y_v", -0.400), ("y_r", 0.068), ("n_v", -0.134), ("n_r", -0.054)];
        for (name, v) in want {
            let got = kijima_estimate(name, &f).unwrap();
            assert!((got - v).abs() <= 0.0005 + 1e-12, "{name}: {got} vs {v}");
        }
        assert!(kijima_estimate("y_vvv", &f).is_none());
    }

    #[test]
    fn hull_force_is_odd_in_sway_and_yaw() {
        let d = HullDerivatives {
            y_v: -0.3,
            y_r: 0.08,
            y_vvv: -1.0,
            n_v: -0.14,
            n_r: -0.05,
            n_vvr: -0.3,
            x_vv: -0.04,
            x_vr: 0.18,
            ..Default::default()
        };
        let (xa, ya, na) = hull_force_prime(&d, 0.02, 0.1, 0.3);
        let (xb, yb, nb) = hull_force_prime(&d, 0.02, -0.1, -0.3);
        assert_eq!(xa, xb);
        assert_eq!(ya, -yb);
        assert_eq!(na, -nb);
    }
}
