//! Engine load limit and governor (MODEL.md §5.3).

/// Engine data and governor settings, SI.
#[derive(Debug, Clone)]
pub struct Engine {
    /// Maximum continuous rating P_MCR \[W\].
    pub mcr_w: f64,
    /// Propeller speed at MCR [rev/s].
    pub mcr_rps: f64,
    /// P_lim/P_MCR against ν = n/n_MCR; `None` = the default curve of §5.3.
    pub load_limit: Option<Vec<[f64; 2]>>,
    /// Governor time constant T_gov \[s\].
    pub governor_time_s: f64,
    /// Governor rate limit ṅ_max [rev/s²].
    pub max_rate_rps2: f64,
}

/// Highest ν = n/n_MCR the engine may run at (§5.3).
pub const NU_MAX: f64 = 1.05;

/// Default load limit P_lim/P_MCR at ν (MODEL.md §5.3, *assumption*: continuous, piecewise power
/// laws through (0.6, 0.36), (0.96, 0.96), (1, 1)).
pub fn default_load_limit_ratio(nu: f64) -> f64 {
    if nu >= 1.0 {
        1.0
    } else if nu >= 0.96 {
        nu
    } else if nu >= 0.6 {
        // MODEL.md prints the exponent as 2.087; ln(0.36/0.96)/ln(0.6/0.96) = 2.08686… is that
        // value unrounded, and makes the curve continuous at ν = 0.6 as MODEL.md says it is.
        0.96 * (nu / 0.96).powf((0.36f64 / 0.96).ln() / (0.6f64 / 0.96).ln())
    } else {
        0.36 * (nu / 0.6).max(0.0).powf(1.45)
    }
}

impl Engine {
    /// Power limit P_lim(n) \[W\] at propeller speed `n_rps`, times the `power_limit` effect's scale.
    pub fn load_limit_w(&self, n_rps: f64, scale: f64) -> f64 {
        let nu = n_rps / self.mcr_rps;
        let ratio = match &self.load_limit {
            None => default_load_limit_ratio(nu),
            Some(points) => interpolate_points(points, nu),
        };
        ratio * self.mcr_w * scale
    }

    /// Highest propeller speed the engine allows [rev/s].
    pub fn max_rps(&self) -> f64 {
        NU_MAX * self.mcr_rps
    }

    /// The governor's target n_target: n_c if the power demand there is inside the limit, else the
    /// largest n ≤ n_c with P_D(n) ≤ P_lim(n), by bisection on `power_w(n)` (§5.3). `limit_w` is
    /// P_lim(n) with the `power_limit` scale, [`Engine::load_limit_w`] or a memo of it.
    pub fn governor_target(&self, n_c_rps: f64, power_w: impl Fn(f64) -> f64, limit_w: impl Fn(f64) -> f64) -> f64 {
        let n_c = n_c_rps.min(self.max_rps());
        let excess = |n: f64| power_w(n) - limit_w(n);
        if !(excess(n_c) > 0.0) {
            return n_c;
        }
        let (mut lo, mut hi) = (0.0, n_c);
        for _ in 0..60 {
            let mid = 0.5 * (lo + hi);
            if excess(mid) > 0.0 { hi = mid } else { lo = mid }
        }
        lo
    }
}

/// Linear interpolation in `[[x, y], ...]` (x increasing), held constant outside.
fn interpolate_points(points: &[[f64; 2]], x: f64) -> f64 {
    let n = points.len();
    if x.is_nan() {
        return f64::NAN;
    }
    if x <= points[0][0] {
        return points[0][1];
    }
    if x >= points[n - 1][0] {
        return points[n - 1][1];
    }
    let i = points.partition_point(|p| p[0] <= x) - 1;
    let [x0, y0] = points[i];
    let [x1, y1] = points[i + 1];
    y0 + (y1 - y0) * (x - x0) / (x1 - x0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_curve_is_continuous_and_monotone() {
        for edge in [0.6, 0.96, 1.0] {
            let (a, b) = (default_load_limit_ratio(edge - 1e-9), default_load_limit_ratio(edge + 1e-9));
            assert!((a - b).abs() < 1e-7, "jump at ν = {edge}: {a} vs {b}");
        }
        let mut last = 0.0;
        for i in 1..=105 {
            let v = default_load_limit_ratio(i as f64 / 100.0);
            assert!(v >= last);
            last = v;
        }
        assert_eq!(default_load_limit_ratio(1.03), 1.0);
    }

    #[test]
    fn governor_lowers_n_until_inside_the_limit() {
        let e =
            Engine { mcr_w: 10e6, mcr_rps: 1.75, load_limit: None, governor_time_s: 10.0, max_rate_rps2: 1.0 / 60.0 };
        // A propeller curve demanding 12 MW at MCR speed: the limit cuts n.
        let demand = |n: f64| 12e6 * (n / 1.75).powi(3);
        let n = e.governor_target(1.75, demand, |n| e.load_limit_w(n, 1.0));
        assert!(n < 1.75);
        assert!((demand(n) - e.load_limit_w(n, 1.0)).abs() < 1.0);
        // A light propeller: the order stands.
        assert_eq!(e.governor_target(1.7, |n| 5e6 * (n / 1.75).powi(3), |n| e.load_limit_w(n, 1.0)), 1.7);
    }
}
