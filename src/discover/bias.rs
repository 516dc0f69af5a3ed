//! Correction of the inverse-dynamics fit for the smoother's bias, by simulation (indirect
//! inference).
//!
//! The residual sees the states through a smoother whose kernel for the accelerations is not the
//! one for the values and the rudder, so a fast effect comes out biased: a 2 s steering delay
//! of the Otello is fitted at 2.2–2.4 s on clean and on noisy data alike. That bias belongs to the
//! estimator, not to the data, so it can be measured: the fitted ship replays the fit runs
//! (their measured rudder and rpm), the replays are written and read as measured data without
//! noise, and the same estimator is fitted to them from the fitted values. The shift it finds
//! there, θ_sim − θ̂, is the estimator's bias near θ̂; the corrected value is θ̂ − (θ_sim − θ̂).
//! To first order in the bias this removes it; the noise of θ̂ is unchanged. (Indirect
//! inference: Gouriéroux, Monfort and Renault, J. Applied Econometrics 8, 1993; here with one
//! noise-free simulation, the first-order bias correction of an estimator by its own
//! simulated bias.)

use super::synth::{self, NoiseLevel};
use crate::data::compare::replay;
use crate::data::{Format, Measured, ShipLimits, import::import_text};
use crate::model::Ship;

/// The fit runs as `ship` replays them, as noise-free measured data read for `base` the way
/// `synth` output is read; `None` if a replay fails.
pub fn simulated_runs(ship: &Ship, base: &Ship, fit: &[Measured]) -> Option<Vec<Measured>> {
    let csv = Format::builtin("csv")?;
    let limits = ShipLimits::of(base);
    fit.iter()
        .map(|m| {
            let rec = replay(ship, m).ok()?;
            let data = synth::synthesize(&rec, NoiseLevel::None, 0);
            let text = synth::to_csv(&[synth::ship_comment(&ship.name, ship.l)], &data.clean);
            import_text(&m.file, &text, &csv, &limits).ok()
        })
        .collect()
}

/// θ̂ − (θ_sim − θ̂), each value clamped to its range `[lo, hi]`.
pub fn corrected(fitted: &[f64], refitted: &[f64], bounds: &[(f64, f64)]) -> Vec<f64> {
    fitted.iter().zip(refitted).zip(bounds).map(|((f, r), (lo, hi))| (2.0 * f - r).clamp(*lo, *hi)).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn removes_the_shift_the_estimator_makes() {
        // Fitted 2.3 where the estimator adds 0.3: the refit of data made at 2.3 gives 2.6.
        assert!((corrected(&[2.3], &[2.6], &[(0.0, 15.0)])[0] - 2.0).abs() < 1e-12);
        // No shift, no change; never outside the range.
        assert_eq!(corrected(&[1.0, -0.5], &[1.0, -0.5], &[(0.0, 2.0), (-1.0, 1.0)]), vec![1.0, -0.5]);
        assert_eq!(corrected(&[0.1], &[0.5], &[(0.0, 2.0)]), vec![0.0]);
    }
}
