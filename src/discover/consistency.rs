//! Cross-equation consistency of a named effect (a departure from DISCOVERY.md, which has no
//! such step).
//!
//! A library effect acts on the four equations (surge, sway, yaw, roll) in a fixed proportion:
//! a rudder-lift scale changes X_R, Y_R, N_R and K_R by the same factor, a rudder offset moves
//! them together. Fitted on each equation's residual alone, its one parameter must come out the
//! same in all of them, to within the noise. A force outside the library that the effect stands
//! in for does not do that: the test-only roll-rate yaw moment is a pure N, which a smaller
//! rudder lift explains in N (−0.17 on the Otello) while Y and K ask for no change at all.
//!
//! The per-equation estimates are compared after taking off what the estimator does by itself:
//! the same estimates on the fitted ship's own noise-free replays of the fit runs (`bias::simulated_runs`),
//! whose smoother bias differs between the equations for a fast effect (a 2 s steering delay
//! reads 5.5 s in X and 1.9 s in K). The statistic is the χ² of the corrected estimates about
//! their weighted mean, each equation's variance from a block bootstrap of the measured runs'
//! residual (the stability selection's blocks): the residuals' correlation in time differs
//! between the equations and is not AR(1) in the heel (lag 1 about 0 there, yet slow errors).
//!
//! A rejected effect is dropped and the rest refitted; the selection is not run again without
//! it. Tried (fifth session, full protocol): running it again from the baseline cleaned the
//! KVLCC2 N'_v × 1.3 fits of their extra N'_rrr but still found N'_v with a compensating N'_r
//! (a pair the consistency check cannot test), and on the Otello outside-the-library case it let
//! N'_r and N'_v absorb the pure roll-rate yaw moment in 5 of 5 seeds (nothing named: 0.8 → 0).
//! A contradiction between the equations is evidence of something outside the library, and a
//! second selection hands that residual to the next most flexible effects.
//!
//! Not tested: effects with more than one parameter, and effects with confusable partners — those
//! are named as their confusion set ("one or more of these"), and a set member that alone
//! contradicts the equations is what two members present together look like (the KVLCC2's rudder
//! offset with a yaw moment).

use serde::Serialize;

/// The largest χ² per degree of freedom of a consistent effect: far beyond the noise (p ≈ 1e-6
/// for 3 degrees of freedom is χ²/3 ≈ 10). A choice, not from DISCOVERY.md: the replays take off
/// the estimator's bias only to first order, so the test only catches a clear contradiction. In
/// the full protocol (255 discoveries) the 46 checks of a true effect give at most 8.5 (the
/// KVLCC2's rudder lift × 0.7, one seed), the wrong effects at least 14.2 (the roll-rate yaw
/// moment read as rudder lift; the rudder lift compensating a wrong KVLCC2 N'_v): a thin margin.
pub const CHI2_PER_DOF_MAX: f64 = 10.0;

/// One equation's estimate of the effect's parameter change from the baseline.
#[derive(Debug, Clone, Serialize)]
pub struct ChannelEstimate {
    /// 0 surge, 1 sway, 2 yaw, 3 roll.
    pub channel: usize,
    /// From the measured runs, and from the fitted ship's replays of them.
    pub data: f64,
    pub replays: f64,
    /// Standard deviation of `data` over the bootstrap resamples.
    pub sd: f64,
}

#[derive(Debug, Clone, Serialize)]
pub struct Check {
    pub effect: String,
    pub chi2: f64,
    pub dof: usize,
    pub per_channel: Vec<ChannelEstimate>,
}

impl Check {
    /// Consistent: χ²/dof within [`CHI2_PER_DOF_MAX`] (always, with one informative equation).
    pub fn passes(&self) -> bool {
        self.dof == 0 || self.chi2 <= CHI2_PER_DOF_MAX * self.dof as f64
    }
}

/// Per equation, the least-squares change `g·(z + g d)/g·g` over the samples `rows` of a
/// one-parameter effect with whitened fingerprint `g` (interleaved X, Y, N, K per sample), from
/// the residual `z` at the fit plus what its fitted change `d` explains; `None` where g is zero.
pub fn channel_estimates(g: &[f64], z: &[f64], d: f64, rows: &[usize]) -> [Option<f64>; 4] {
    std::array::from_fn(|c| {
        let (mut gg, mut gy) = (0.0, 0.0);
        for &r in rows {
            let k = r * 4 + c;
            gg += g[k] * g[k];
            gy += g[k] * (z[k] + g[k] * d);
        }
        (gg > 0.0).then(|| gy / gg)
    })
}

/// Standard deviation of each equation's estimate over `resamples` (rows of the data).
pub fn bootstrap_sd(g: &[f64], z: &[f64], d: f64, resamples: &[Vec<usize>]) -> [f64; 4] {
    let draws: Vec<[Option<f64>; 4]> = resamples.iter().map(|rows| channel_estimates(g, z, d, rows)).collect();
    std::array::from_fn(|c| {
        let v: Vec<f64> = draws.iter().filter_map(|e| e[c]).collect();
        if v.len() < 2 {
            return f64::NAN;
        }
        let mean = v.iter().sum::<f64>() / v.len() as f64;
        (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (v.len() - 1) as f64).sqrt()
    })
}

/// The χ² of `data − replays` about its weighted mean over the equations both have and whose
/// standard deviation `sd` is known and positive.
pub fn check(effect: &str, data: &[Option<f64>; 4], replays: &[Option<f64>; 4], sd: &[f64; 4]) -> Check {
    let per_channel: Vec<ChannelEstimate> = (0..4)
        .filter_map(|c| match (data[c], replays[c]) {
            (Some(a), Some(b)) if sd[c] > 0.0 => Some(ChannelEstimate { channel: c, data: a, replays: b, sd: sd[c] }),
            _ => None,
        })
        .collect();
    let w = |e: &ChannelEstimate| 1.0 / (e.sd * e.sd);
    let sw: f64 = per_channel.iter().map(w).sum();
    let mean = per_channel.iter().map(|e| w(e) * (e.data - e.replays)).sum::<f64>() / sw;
    let chi2 = per_channel.iter().map(|e| w(e) * (e.data - e.replays - mean).powi(2)).sum();
    Check { effect: effect.to_string(), chi2, dof: per_channel.len().saturating_sub(1), per_channel }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_scale_in_every_equation_is_consistent_and_a_lone_yaw_moment_is_not() {
        // g: the same fingerprint shape in each equation; z at the fit leaves nothing.
        let g: Vec<f64> = (0..400).map(|k| ((k / 4) as f64 * 0.1).sin() * [0.2, 1.0, 3.0, 1.5][k % 4]).collect();
        let z = vec![0.0; 400];
        let all: Vec<usize> = (0..100).collect();
        let est = channel_estimates(&g, &z, -0.3, &all);
        for e in est {
            assert!((e.unwrap() + 0.3).abs() < 1e-12);
        }
        let sd = [0.02; 4];
        let same = check("rudder_lift", &est, &est, &sd);
        assert_eq!(same.dof, 3);
        assert!(same.chi2 < 1e-12 && same.passes());
        // The data want the change in yaw only: the others say 0.
        let z_yaw: Vec<f64> = (0..400).map(|k| if k % 4 == 2 { 0.0 } else { 0.3 * g[k] }).collect();
        let yaw_only = channel_estimates(&g, &z_yaw, -0.3, &all);
        assert!(yaw_only[1].unwrap().abs() < 1e-12 && (yaw_only[2].unwrap() + 0.3).abs() < 1e-12);
        let c = check("rudder_lift", &yaw_only, &est, &sd);
        assert!(!c.passes(), "χ² {} on {} dof", c.chi2, c.dof);
        // One informative equation cannot contradict itself; an unknown spread leaves it out.
        let one = [None, None, Some(0.1), Some(0.5)];
        assert!(check("yaw_moment", &one, &one, &[0.1, 0.1, 0.1, f64::NAN]).passes());
    }

    #[test]
    fn the_bootstrap_spread_follows_the_noise() {
        // A fingerprint of ones and a residual of ±1 noise: each estimate is a mean of n values.
        let n = 400;
        let g = vec![1.0; n * 4];
        let mut state = 12345u64;
        let z: Vec<f64> = (0..n * 4)
            .map(|_| {
                state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                if state >> 63 == 0 { 1.0 } else { -1.0 }
            })
            .collect();
        let mut rng = crate::discover::rng::Rng::stream(7, 0);
        let resamples: Vec<Vec<usize>> =
            (0..200).map(|_| crate::discover::analysis::block_resample(&[(0, n)], 1, &mut rng)).collect();
        for sd in bootstrap_sd(&g, &z, 0.0, &resamples) {
            let want = 1.0 / (n as f64).sqrt();
            assert!((sd / want - 1.0).abs() < 0.25, "sd {sd} vs {want}");
        }
    }
}
