//! Open-water curves K_T(J), K_Q(J) (MODEL.md §5.2).
//!
//! The Wageningen B-series polynomials (Oosterveld & van Oossanen 1975, Rn = 2·10⁶; tables in
//! DATA.md §4) are collapsed once, when the ship is loaded, into cubics in J for the fixed
//! propeller, so a force evaluation costs two Horner evaluations.

/// An open-water curve of a fixed propeller.
#[derive(Debug, Clone, PartialEq)]
pub enum OpenWater {
    /// K_T and K_Q as cubics in J, lowest power first (B-series collapsed, or MMG quadratic),
    /// each continued along its tangent beyond its zero ([`Tail`]).
    Polynomial { kt: Cubic, kq: Option<Cubic>, kt_tail: Tail, kq_tail: Tail },
    /// A table of (J, K_T, K_Q), J increasing, interpolated monotonically (Fritsch–Carlson).
    Table { j: Vec<f64>, kt: Vec<f64>, kq: Option<Vec<f64>>, kt_slopes: Vec<f64>, kq_slopes: Option<Vec<f64>> },
}

impl OpenWater {
    /// The B-series curve collapsed for blade number `z`, pitch ratio `pd`, area ratio `ae`.
    pub fn b_series(z: f64, pd: f64, ae: f64) -> Self {
        OpenWater::polynomial(collapse(&KT_TERMS, z, pd, ae), Some(collapse(&KQ_TERMS, z, pd, ae)))
    }

    /// The quadratic curves of the MMG method, K = k0 + k1 J + k2 J².
    pub fn quadratic(kt: [f64; 3], kq: Option<[f64; 3]>) -> Self {
        let cubic = |[a, b, c]: [f64; 3]| [a, b, c, 0.0];
        OpenWater::polynomial(cubic(kt), kq.map(cubic))
    }

    fn polynomial(kt: Cubic, kq: Option<Cubic>) -> Self {
        let kq_tail = kq.as_ref().map_or(Tail::NONE, Tail::at_zero_of);
        OpenWater::Polynomial { kt_tail: Tail::at_zero_of(&kt), kt, kq, kq_tail }
    }

    /// A tabulated curve; slopes for monotone cubic Hermite interpolation computed once.
    pub fn table(j: Vec<f64>, kt: Vec<f64>, kq: Option<Vec<f64>>) -> Self {
        let kt_slopes = monotone_slopes(&j, &kt);
        let kq_slopes = kq.as_ref().map(|q| monotone_slopes(&j, q));
        OpenWater::Table { j, kt, kq, kt_slopes, kq_slopes }
    }

    /// Thrust coefficient K_T at advance ratio J.
    #[inline]
    pub fn kt(&self, j: f64) -> f64 {
        match self {
            OpenWater::Polynomial { kt, kt_tail, .. } => kt_tail.or_curve(kt, j),
            OpenWater::Table { j: js, kt, kt_slopes, .. } => hermite(js, kt, kt_slopes, j),
        }
    }

    /// Torque coefficient K_Q at J, if the curve has one.
    #[inline]
    pub fn kq(&self, j: f64) -> Option<f64> {
        match self {
            OpenWater::Polynomial { kq, kq_tail, .. } => kq.as_ref().map(|c| kq_tail.or_curve(c, j)),
            OpenWater::Table { j: js, kq, kq_slopes, .. } => match (kq, kq_slopes) {
                (Some(q), Some(s)) => Some(hermite(js, q, s, j)),
                _ => None,
            },
        }
    }

    pub fn has_torque(&self) -> bool {
        match self {
            OpenWater::Polynomial { kq, .. } => kq.is_some(),
            OpenWater::Table { kq, .. } => kq.is_some(),
        }
    }
}

/// Coefficients of J⁰..J³: a fixed-size array, so Horner's scheme unrolls.
pub type Cubic = [f64; 4];

/// The continuation of a polynomial curve beyond its zero (the zero-thrust or zero-torque
/// advance ratio J_0) along its tangent there.
///
/// Why: the polynomials are fitted to the ahead quadrant, J from 0 to about J_0. Past it the
/// B-series cubic turns up again (on the Otello's propeller K_T is positive once more above
/// J ≈ 4.5), and since J = V_A/(nD), ρ n² D⁴ K_T(J) grows like 1/n as the propeller slows at
/// speed: a ship ordered to 5 rpm was pushed to 27 kn. Along the tangent the thrust is a drag
/// ρ n D³ K_T'(J_0) V_A (to first order a windmilling propeller's) that falls to zero with n.
/// The MMG quadratic changes too (its −k₂ J² drag is replaced), but only beyond J_0 (0.82 on
/// the KVLCC2, against 0.4–0.5 in manoeuvres).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tail {
    /// J_0, where the curve first falls through zero; infinite when it does not in (0, 3].
    pub j0: f64,
    /// The curve's value at J_0 (zero to the bisection's precision).
    pub value: f64,
    /// The curve's slope dK/dJ at J_0.
    pub slope: f64,
}

impl Tail {
    const NONE: Tail = Tail { j0: f64::INFINITY, value: 0.0, slope: 0.0 };
    /// Advance ratios searched for the zero, and the step of the scan before bisection.
    const J_SEARCH_MAX: f64 = 3.0;
    const J_SCAN_STEP: f64 = 0.01;

    /// The tangent at the first zero of `c` on (0, 3] where it falls from positive.
    fn at_zero_of(c: &Cubic) -> Tail {
        let steps = (Self::J_SEARCH_MAX / Self::J_SCAN_STEP) as usize;
        let Some(k) = (1..=steps).find(|&k| horner(c, k as f64 * Self::J_SCAN_STEP) <= 0.0) else {
            return Tail::NONE;
        };
        let (mut lo, mut hi) = ((k - 1) as f64 * Self::J_SCAN_STEP, k as f64 * Self::J_SCAN_STEP);
        if horner(c, lo) <= 0.0 {
            return Tail::NONE; // not positive at J = 0: not an ahead-quadrant curve
        }
        for _ in 0..60 {
            let mid = 0.5 * (lo + hi);
            if horner(c, mid) > 0.0 { lo = mid } else { hi = mid }
        }
        let j0 = 0.5 * (lo + hi);
        Tail { j0, value: horner(c, j0), slope: (3.0 * c[3] * j0 + 2.0 * c[2]) * j0 + c[1] }
    }

    /// The curve `c` at J, or its tangent beyond J_0.
    #[inline]
    fn or_curve(&self, c: &Cubic, j: f64) -> f64 {
        if j > self.j0 { self.value + self.slope * (j - self.j0) } else { horner(c, j) }
    }
}

/// Σ C J^s (P/D)^t (A_E/A_0)^u Z^v as a polynomial in J.
fn collapse(terms: &[(f64, i32, i32, i32, i32)], z: f64, pd: f64, ae: f64) -> Cubic {
    let mut c = [0.0; 4];
    for &(coef, s, t, u, v) in terms {
        c[s as usize] += coef * pd.powi(t) * ae.powi(u) * z.powi(v);
    }
    c
}

#[inline]
fn horner(c: &Cubic, x: f64) -> f64 {
    ((c[3] * x + c[2]) * x + c[1]) * x + c[0]
}

/// Fritsch–Carlson slopes: the interpolant keeps the data's monotonicity (no overshoot of K_T).
fn monotone_slopes(x: &[f64], y: &[f64]) -> Vec<f64> {
    let n = x.len();
    if n < 2 {
        return vec![0.0; n];
    }
    let d: Vec<f64> = (0..n - 1).map(|i| (y[i + 1] - y[i]) / (x[i + 1] - x[i])).collect();
    let mut m = vec![0.0; n];
    m[0] = d[0];
    m[n - 1] = d[n - 2];
    for i in 1..n - 1 {
        m[i] = if d[i - 1] * d[i] <= 0.0 { 0.0 } else { (d[i - 1] + d[i]) / 2.0 };
    }
    for i in 0..n - 1 {
        if d[i] == 0.0 {
            m[i] = 0.0;
            m[i + 1] = 0.0;
            continue;
        }
        let a = m[i] / d[i];
        let b = m[i + 1] / d[i];
        let h = a * a + b * b;
        if h > 9.0 {
            let tau = 3.0 / h.sqrt();
            m[i] = tau * a * d[i];
            m[i + 1] = tau * b * d[i];
        }
    }
    m
}

/// Cubic Hermite interpolation; linear extrapolation with the end slopes outside the table.
fn hermite(x: &[f64], y: &[f64], m: &[f64], xq: f64) -> f64 {
    let n = x.len();
    if xq.is_nan() {
        return f64::NAN;
    }
    if xq <= x[0] {
        return y[0] + m[0] * (xq - x[0]);
    }
    if xq >= x[n - 1] {
        return y[n - 1] + m[n - 1] * (xq - x[n - 1]);
    }
    let i = x.partition_point(|&xi| xi <= xq) - 1;
    let h = x[i + 1] - x[i];
    let t = (xq - x[i]) / h;
    let (t2, t3) = (t * t, t * t * t);
    (2.0 * t3 - 3.0 * t2 + 1.0) * y[i]
        + (t3 - 2.0 * t2 + t) * h * m[i]
        + (-2.0 * t3 + 3.0 * t2) * y[i + 1]
        + (t3 - t2) * h * m[i + 1]
}

/// KT: (C, s, t, u, v) — K = Σ C·J^s·(P/D)^t·(A_E/A_0)^u·Z^v (39 terms).
pub(crate) const KT_TERMS: [(f64, i32, i32, i32, i32); 39] = [
    (0.00880496, 0, 0, 0, 0),
    (-0.204554, 1, 0, 0, 0),
    (0.166351, 0, 1, 0, 0),
    (0.158114, 0, 2, 0, 0),
    (-0.147581, 2, 0, 1, 0),
    (-0.481497, 1, 1, 1, 0),
    (0.415437, 0, 2, 1, 0),
    (0.0144043, 0, 0, 0, 1),
    (-0.0530054, 2, 0, 0, 1),
    (0.0143481, 0, 1, 0, 1),
    (0.0606826, 1, 1, 0, 1),
    (-0.0125894, 0, 0, 1, 1),
    (0.0109689, 1, 0, 1, 1),
    (-0.133698, 0, 3, 0, 0),
    (0.00638407, 0, 6, 0, 0),
    (-0.00132718, 2, 6, 0, 0),
    (0.168496, 3, 0, 1, 0),
    (-0.0507214, 0, 0, 2, 0),
    (0.0854559, 2, 0, 2, 0),
    (-0.0504475, 3, 0, 2, 0),
    (0.010465, 1, 6, 2, 0),
    (-0.00648272, 2, 6, 2, 0),
    (-0.00841728, 0, 3, 0, 1),
    (0.0168424, 1, 3, 0, 1),
    (-0.00102296, 3, 3, 0, 1),
    (-0.0317791, 0, 3, 1, 1),
    (0.018604, 1, 0, 2, 1),
    (-0.00410798, 0, 2, 2, 1),
    (-0.000606848, 0, 0, 0, 2),
    (-0.0049819, 1, 0, 0, 2),
    (0.0025983, 2, 0, 0, 2),
    (-0.000560528, 3, 0, 0, 2),
    (-0.00163652, 1, 2, 0, 2),
    (-0.000328787, 1, 6, 0, 2),
    (0.000116502, 2, 6, 0, 2),
    (0.000690904, 0, 0, 1, 2),
    (0.00421749, 0, 3, 1, 2),
    (5.65229e-05, 3, 6, 1, 2),
    (-0.00146564, 0, 3, 2, 2),
];

/// KQ: (C, s, t, u, v) — K = Σ C·J^s·(P/D)^t·(A_E/A_0)^u·Z^v (47 terms).
pub(crate) const KQ_TERMS: [(f64, i32, i32, i32, i32); 47] = [
    (0.00379368, 0, 0, 0, 0),
    (0.00886523, 2, 0, 0, 0),
    (-0.032241, 1, 1, 0, 0),
    (0.00344778, 0, 2, 0, 0),
    (-0.0408811, 0, 1, 1, 0),
    (-0.108009, 1, 1, 1, 0),
    (-0.0885381, 2, 1, 1, 0),
    (0.188561, 0, 2, 1, 0),
    (-0.00370871, 1, 0, 0, 1),
    (0.00513696, 0, 1, 0, 1),
    (0.0209449, 1, 1, 0, 1),
    (0.00474319, 2, 1, 0, 1),
    (-0.00723408, 2, 0, 1, 1),
    (0.00438388, 1, 1, 1, 1),
    (-0.0269403, 0, 2, 1, 1),
    (0.0558082, 3, 0, 1, 0),
    (0.0161886, 0, 3, 1, 0),
    (0.00318086, 1, 3, 1, 0),
    (0.015896, 0, 0, 2, 0),
    (0.0471729, 1, 0, 2, 0),
    (0.0196283, 3, 0, 2, 0),
    (-0.0502782, 0, 1, 2, 0),
    (-0.030055, 3, 1, 2, 0),
    (0.0417122, 2, 2, 2, 0),
    (-0.0397722, 0, 3, 2, 0),
    (-0.00350024, 0, 6, 2, 0),
    (-0.0106854, 3, 0, 0, 1),
    (0.00110903, 3, 3, 0, 1),
    (-0.000313912, 0, 6, 0, 1),
    (0.0035985, 3, 0, 1, 1),
    (-0.00142121, 0, 6, 1, 1),
    (-0.00383637, 1, 0, 2, 1),
    (0.0126803, 0, 2, 2, 1),
    (-0.00318278, 2, 3, 2, 1),
    (0.00334268, 0, 6, 2, 1),
    (-0.00183491, 1, 1, 0, 2),
    (0.000112451, 3, 2, 0, 2),
    (-2.97228e-05, 3, 6, 0, 2),
    (0.000269551, 1, 0, 1, 2),
    (0.00083265, 2, 0, 1, 2),
    (0.00155334, 0, 2, 1, 2),
    (0.000302683, 0, 6, 1, 2),
    (-0.0001843, 0, 0, 2, 2),
    (-0.000425399, 0, 3, 2, 2),
    (8.69243e-05, 3, 3, 2, 2),
    (-0.0004659, 0, 6, 2, 2),
    (5.54194e-05, 1, 6, 2, 2),
];

#[cfg(test)]
mod tests {
    use super::*;

    /// Past the zero-thrust advance ratio the curve follows its tangent, so that the thrust at a
    /// fixed speed of advance, n² K_T(V_A/(nD)), falls to zero with n instead of growing like
    /// 1/n along the cubic (the Otello's propeller: Z 5, P/D 1.0174, A_E/A_0 0.70).
    #[test]
    fn beyond_zero_thrust_the_curve_is_its_tangent_and_thrust_falls_with_n() {
        let ow = OpenWater::b_series(5.0, 1.0174, 0.70);
        let OpenWater::Polynomial { kt, kt_tail, kq_tail, .. } = &ow else { panic!("a polynomial") };
        assert!((1.05..1.15).contains(&kt_tail.j0) && horner(kt, kt_tail.j0).abs() < 1e-12, "{kt_tail:?}");
        assert!(kq_tail.j0 > kt_tail.j0, "torque vanishes after thrust: {kq_tail:?} {kt_tail:?}");
        // Continuous at J_0, below it the cubic itself, beyond it a straight line.
        let j0 = kt_tail.j0;
        assert!((ow.kt(j0 + 1e-9) - ow.kt(j0 - 1e-9)).abs() < 1e-8);
        assert_eq!(ow.kt(0.5), horner(kt, 0.5));
        assert!((ow.kt(5.0) - kt_tail.slope * (5.0 - j0)).abs() < 1e-12 && ow.kt(5.0) < 0.0);
        // Thrust ∝ n² K_T(V_A/(nD)) at V_A/D = 1 rev: a drag whose size falls with n.
        let thrust = |n: f64| n * n * ow.kt(1.0 / n);
        let drags: Vec<f64> = [0.5, 0.2, 0.1, 0.01, 0.001].iter().map(|&n| -thrust(n)).collect();
        assert!(drags.iter().all(|d| *d > 0.0) && drags.windows(2).all(|w| w[1] < w[0]), "{drags:?}");
        // A curve that never falls to zero on (0, 3] is left alone.
        assert_eq!(OpenWater::quadratic([0.3, 0.0, 0.0], None).kt(10.0), 0.3);
    }

    /// DATA.md §4 check values (Oosterveld & van Oossanen 1975).
    #[test]
    fn b_series_check_values() {
        let b4 = OpenWater::b_series(4.0, 1.0, 0.70);
        assert!((b4.kt(0.5) - 0.27103).abs() < 5e-6, "B4-70 K_T {}", b4.kt(0.5));
        assert!((b4.kq(0.5).unwrap() - 0.043433).abs() < 5e-7, "B4-70 K_Q {}", b4.kq(0.5).unwrap());
        let b5 = OpenWater::b_series(5.0, 1.2, 0.75);
        assert!((b5.kt(0.7) - 0.29615).abs() < 5e-6, "B5-75 K_T {}", b5.kt(0.7));
        assert!((b5.kq(0.7).unwrap() - 0.056537).abs() < 5e-7, "B5-75 K_Q {}", b5.kq(0.7).unwrap());
    }

    #[test]
    fn table_interpolation_is_exact_at_nodes_and_monotone_between() {
        let j = vec![0.0, 0.3, 0.6, 0.9];
        let kt = vec![0.32, 0.245, 0.137, 0.006];
        let ow = OpenWater::table(j.clone(), kt.clone(), None);
        for (a, b) in j.iter().zip(&kt) {
            assert!((ow.kt(*a) - b).abs() < 1e-12);
        }
        let mut last = f64::INFINITY;
        for i in 0..=90 {
            let v = ow.kt(i as f64 * 0.01);
            assert!(v <= last + 1e-15, "not monotone at J = {}", i as f64 * 0.01);
            last = v;
        }
        assert!(ow.kq(0.1).is_none());
    }
}
