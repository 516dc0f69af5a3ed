//! The measured channels' noise (DISCOVERY.md step 3, "whiten each residual channel by its
//! noise level"): each channel's noise model, fitted to its high-frequency floor (raw −
//! smoothed, see [`noise`]), and the inverse-dynamics residual's noise level in each equation,
//! by Monte Carlo through the estimator.

use super::estimate::{self, Estimate, estimate};
use super::library::{self, Propulsion};
use super::noise;
use super::rms;
use super::rng::Rng;
use crate::data::Measured;
use crate::model::Ship;

/// The measured channels' noise as [`noise_sigma`] finds it.
pub(crate) struct SensorNoise {
    /// Noise standard deviation of each residual channel (X, Y, N, K): the whitening.
    pub sigma: [f64; 4],
    /// RMS of each run's floor (raw − smoothed) in the measured channels x, y, heading, heel,
    /// rudder and propeller speed, in this order.
    pub floors: Vec<[f64; 6]>,
    /// Each run's noise model of those channels and of the yaw rate ([`SENSOR_CHANNELS`]; a
    /// run that does not record it has none there).
    pub models: Vec<[noise::NoiseModel; SENSOR_CHANNELS]>,
}

/// The channels with a noise model: x, y, heading, heel, rudder, propeller speed and yaw rate, in
/// this order.
pub(crate) const SENSOR_CHANNELS: usize = 7;

/// Adds fresh noise drawn from `models` (the channels of [`SENSOR_CHANNELS`]) to `traces`.
pub(crate) fn add_sensor_noise(
    traces: &mut crate::data::Traces,
    models: &[noise::NoiseModel; SENSOR_CHANNELS],
    rng: &mut Rng,
) {
    let len = traces.len();
    let t = traces;
    let series = [&mut t.x, &mut t.y, &mut t.psi, &mut t.phi, &mut t.delta, &mut t.n, &mut t.r];
    for (series, model) in series.into_iter().zip(models) {
        for (v, n) in series.iter_mut().zip(model.sample(rng, len)) {
            *v += n;
        }
    }
}

/// Noise standard deviations of the residual channels, by Monte Carlo: each measured channel's
/// noise is modelled from its high-frequency floor (raw − smoothed; see [`noise`]), drawn afresh,
/// added to the smoothed signals and the residual recomputed. Also returns each run's floors and
/// noise models.
pub(super) fn noise_sigma(
    ship: &Ship,
    prop: Propulsion,
    runs: &[Measured],
    ests: &[Estimate],
    h: f64,
    replicates: usize,
    seed: u64,
) -> SensorNoise {
    let mut acc = [0.0; 4];
    let mut count = 0usize;
    let mut floors = Vec::new();
    let mut all_models = Vec::new();
    let rudder_models = rudder_noise(ship, runs, ests, h);
    for (ri, (m, e)) in runs.iter().zip(ests).enumerate() {
        let tr = &m.traces;
        let sf = &e.smooth_full;
        let (nsm, _, _) = estimate::local_cubic(&tr.t, &tr.n, h);
        let dt = sample_interval(&tr.t);
        let h_roll = estimate::roll_half_width(ship, h);
        // The recorded yaw rate, smoothed; a yaw rate not recorded (the heading's derivative) is
        // left as it is and gets no noise.
        let rsm = if m.yaw_rate_measured { estimate::local_cubic(&tr.t, &tr.r, h).0 } else { tr.r.clone() };
        // Per channel: the raw series, its smoothed series, and the smoother's half-width.
        let channels: [(&[f64], &[f64], f64); SENSOR_CHANNELS] = [
            (&tr.x, &sf.x, h),
            (&tr.y, &sf.y, h),
            (&tr.psi, &sf.psi, h),
            (&tr.phi, &sf.phi, h_roll),
            (&tr.delta, &e.delta_full, h),
            (&tr.n, &nsm, h),
            (&tr.r, &rsm, h),
        ];
        let floor = channels.map(|(raw, sm, _)| raw.iter().zip(sm).map(|(a, b)| a - b).collect::<Vec<_>>());
        floors.push(std::array::from_fn(|k| rms(&floor[k])));
        let models: [noise::NoiseModel; SENSOR_CHANNELS] = std::array::from_fn(|k| {
            if k == RUDDER_CHANNEL {
                return rudder_models[ri];
            }
            let hw = channels[k].2;
            let m = (hw / dt) as usize;
            noise::NoiseModel::fit(
                &noise::clean_segments(&floor[k], m, None, MIN_STRETCH_HALF_WIDTHS * m.max(1)),
                dt,
                hw,
            )
        });
        all_models.push(models);
        let mut clean = m.clone();
        clean.traces.x = sf.x.clone();
        clean.traces.y = sf.y.clone();
        clean.traces.psi = sf.psi.clone();
        clean.traces.phi = sf.phi.clone();
        clean.traces.delta = e.delta_full.clone();
        clean.traces.n = nsm.clone();
        clean.traces.r = rsm;
        let e_clean = estimate(ship, &clean, h);
        let r_clean = library::residual(ship, prop, &e_clean);
        for rep in 0..replicates {
            let mut rng = Rng::stream(seed ^ 0x5EED, (ri * 16 + rep) as u64);
            let mut noisy = clean.clone();
            add_sensor_noise(&mut noisy.traces, &models, &mut rng);
            let e_n = estimate(ship, &noisy, h);
            let r_n = library::residual(ship, prop, &e_n);
            for (a, b) in r_n.iter().zip(&r_clean) {
                for c in 0..4 {
                    acc[c] += (a[c] - b[c]).powi(2);
                }
                count += 1;
            }
        }
    }
    let mut sigma = acc.map(|s| if count > 0 { (s / count as f64).sqrt() } else { 0.0 });
    // A channel without noise (roll off) keeps a tiny floor so that whitening stays finite.
    let max = sigma.iter().copied().fold(0.0, f64::max);
    for s in sigma.iter_mut() {
        if *s < 1e-9 * max.max(1e-30) {
            *s = if ship.roll.is_some() { max.max(1e-12) } else { 0.0 };
        }
    }
    SensorNoise { sigma, floors, models: all_models }
}

/// Index of the rudder among the measured channels of [`noise_sigma`].
const RUDDER_CHANNEL: usize = 4;

/// The rudder counts as held where its smoothed rate is below this fraction of the steering
/// gear's rate (a choice: a ramp moves at the full rate; the noise moves the smoothed rate of the
/// protocol's 0.2° by a few thousandths of it).
const HELD_RUDDER_RATE_FRACTION: f64 = 0.05;

/// Shortest stretch of a floor fitted by the noise model, in smoother half-widths (a choice: the
/// autocovariance is taken up to one half-width of lag).
const MIN_STRETCH_HALF_WIDTHS: usize = 4;

/// Mean sample interval of a record \[s\].
fn sample_interval(t: &[f64]) -> f64 {
    if t.len() > 1 { (t[t.len() - 1] - t[0]) / (t.len() - 1) as f64 } else { 1.0 }
}

/// The rudder's noise model for each run. The rudder is one instrument through all the runs,
/// and a zig-zag may hold it nowhere for a whole smoother window, so the model is fitted to the
/// held stretches (moving at less than [`HELD_RUDDER_RATE_FRACTION`] of the steering gear's
/// rate; its ramps' kinks are signal, see [`noise::clean_segments`]) of every run sampled at the
/// same interval.
/// Runs without such a stretch anywhere fall back to their whole floor, which overstates the
/// noise (the smoother's bias at the kinks counts as noise), the cautious side.
fn rudder_noise(ship: &Ship, runs: &[Measured], ests: &[Estimate], h: f64) -> Vec<noise::NoiseModel> {
    let floors: Vec<Vec<f64>> = runs
        .iter()
        .zip(ests)
        .map(|(m, e)| m.traces.delta.iter().zip(&e.delta_full).map(|(a, b)| a - b).collect())
        .collect();
    let held: Vec<Vec<bool>> = ests
        .iter()
        .map(|e| {
            e.delta_rate_full.iter().map(|r| r.abs() < HELD_RUDDER_RATE_FRACTION * ship.rudder.rate_radps).collect()
        })
        .collect();
    let dts: Vec<f64> = runs.iter().map(|m| sample_interval(&m.traces.t)).collect();
    (0..runs.len())
        .map(|ri| {
            let m = (h / dts[ri]) as usize;
            let same_interval = |k: &usize| (dts[*k] - dts[ri]).abs() <= 1e-6 * dts[ri];
            let held_stretches: Vec<&[f64]> = (0..runs.len())
                .filter(same_interval)
                .flat_map(|k| noise::clean_segments(&floors[k], m, Some(&held[k]), MIN_STRETCH_HALF_WIDTHS * m.max(1)))
                .collect();
            if held_stretches.is_empty() {
                noise::NoiseModel::fit(
                    &noise::clean_segments(&floors[ri], m, None, MIN_STRETCH_HALF_WIDTHS * m.max(1)),
                    dts[ri],
                    h,
                )
            } else {
                noise::NoiseModel::fit(&held_stretches, dts[ri], h)
            }
        })
        .collect()
}
