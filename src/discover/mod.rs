//! Finding, naming and adding missing physics (DISCOVERY.md): measured runs in, the named effects
//! with fitted parameters, confidence intervals, the identifiability audit and the gap before and
//! after out.
//!
//! - [`synth`]: the truth generator (a simulated trial with sensor noise).
//! - [`estimate`]: states and derivatives from the measured motion (a smoother of known bandwidth).
//! - [`library`]: the candidate effects and the inverse-dynamics residual.
//! - [`analysis`]: noise whitening, gaps, fingerprints, the audit, selection, fit, bootstrap.
//! - [`steady`]: a second look for a steady bias (rudder offset, yaw moment) through a wider
//!   smoother.
//! - [`calibrate`]: fitting named corrections to a table of trial results.

pub mod analysis;
pub mod bias;
pub mod calibrate;
pub mod consistency;
pub mod estimate;
pub mod library;
pub mod noise;
pub mod output_error;
pub mod protocol;
pub mod report;
pub mod rng;
pub mod steady;
pub mod synth;

use crate::data::Measured;
use crate::data::compare::{Comparison, compare};
use crate::model::Ship;
use analysis::{INCLUSION_MIN, Problem};
use estimate::{Estimate, estimate};
use library::{CHANNELS, Candidate, Propulsion, library};
use rng::Rng;
use serde_json::{Map, Value, json};

/// Budgets of one discovery: counts and a seed, never seconds.
#[derive(Debug, Clone)]
pub struct Options {
    /// Restrict the library to these keys (effect keys or `hull.corrections.NAME`).
    pub effects: Option<Vec<String>>,
    pub seed: u64,
    /// Most effects named.
    pub max_effects: usize,
    /// Resamples of the stability selection.
    pub selection_resamples: usize,
    /// Resamples of the confidence intervals.
    pub ci_resamples: usize,
    /// Levenberg–Marquardt iterations per fit.
    pub lm_iterations: usize,
    /// Levenberg–Marquardt iterations of the output-error refinement (0, the default: none).
    /// Off by default: it removes the smoother's bias on clean data (a 2 s steering delay
    /// fitted at 2.37 s is refined to 2.02 s), but an open-loop replay of runs with sensor
    /// noise carries the rudder noise into the heading, and on the protocol's nominal noise
    /// it helps as often as it hurts (see `output_error`).
    pub output_error_iterations: usize,
    /// Levenberg–Marquardt iterations of the output-error screen of the heel effects
    /// (`output_error::HEEL_EFFECTS`, see [`output_error::screen`]); 0 turns the screen off.
    pub output_error_screen_iterations: usize,
    /// Levenberg–Marquardt iterations of the steering screen, which reports (and never names)
    /// the steering effect the replays favour where the inverse dynamics leave the sway or yaw
    /// equation unexplained (see [`output_error::steering_screen`]); 0 turns it off, and so does
    /// `resimulate = false`.
    pub steering_screen_iterations: usize,
    /// Take the estimator's bias off the inverse-dynamics values (see [`bias`]).
    pub bias_correction: bool,
    /// Noisy replicates of the fitted ship's replays the bias is measured on, at most 64 (0: one
    /// replay without noise, which measures the smoother's bias alone).
    pub bias_replicates: usize,
    /// Look again for a steady bias through a wider smoother (see [`steady`]).
    pub steady_bias_look: bool,
    /// Take the smoother's own residual off the inverse-dynamics residual (see
    /// [`smoother_offset`]).
    pub smoother_offset: bool,
    /// Stop the selection where an equation's measured acceleration (an inertia error) explains
    /// the residual as well as the best next effect (the inertia rival, see [`discover`]).
    pub inertia_rival: bool,
    /// Monte-Carlo replicates of the noise propagation (the whitening).
    pub noise_replicates: usize,
    /// Smoother half-width [s]; default 0.5 L/U0 ([`estimate::default_half_width`]).
    pub half_width_s: Option<f64>,
    /// Compute the re-simulations and measures, and the steering screen, which only reports
    /// (off in the protocol's inner loops and in the tests that judge only what is named).
    pub resimulate: bool,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            effects: None,
            seed: 1,
            max_effects: 4,
            selection_resamples: 50,
            ci_resamples: 200,
            lm_iterations: 20,
            output_error_iterations: 0,
            output_error_screen_iterations: 4,
            steering_screen_iterations: 4,
            bias_correction: true,
            bias_replicates: BIAS_REPLICATES,
            steady_bias_look: true,
            smoother_offset: true,
            inertia_rival: true,
            noise_replicates: 2,
            half_width_s: None,
            resimulate: true,
        }
    }
}

/// One named effect.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Named {
    pub effect: String,
    /// The §10 parameter names with fitted values (and the held ones' values).
    pub params: Map<String, Value>,
    /// The fitted parameters' 95 % intervals.
    pub ci95: Map<String, Value>,
    /// Parameters held at their baseline value because the data did not pay for them
    /// ([`hold_unpaid_parameters`]); omitted when empty.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub held: Vec<String>,
    /// Fraction of the stability-selection resamples that select this effect.
    pub inclusion: f64,
    /// Fraction that select any member of its confusion set (what the 80 % rule is applied to).
    pub set_inclusion: f64,
    pub delta_bic: f64,
    pub confusion_set: Vec<String>,
    pub separating_manoeuvre: Option<String>,
    pub sentence: String,
    /// Internal parameter values (the fit's units).
    #[serde(skip)]
    pub values: Vec<f64>,
}

/// A selected effect not named because its fit ended on a bound of its range: the data want
/// more of it (or other than it) than the effect can give, so it has not been identified.
#[derive(Debug, Clone, serde::Serialize)]
pub struct AtBound {
    pub effect: String,
    /// The §10 parameter names with the values the fit ended at.
    #[serde(serialize_with = "pairs_as_map")]
    pub params: Vec<(String, f64)>,
    pub inclusion: f64,
}

fn pairs_as_map<S: serde::Serializer>(pairs: &[(String, f64)], s: S) -> Result<S::Ok, S::Error> {
    s.collect_map(pairs.iter().map(|(k, v)| (k, v)))
}

/// The result of `discover`.
#[derive(Debug, Clone)]
pub struct Discovery {
    pub report: Value,
    pub named: Vec<Named>,
    pub improved: Ship,
    /// The named effects as ship-file settings (dotted key, value): a caller writes the ship
    /// file's own text with them set ([`crate::model::ship::edit_ship_text`]), keeping its
    /// comments.
    pub overrides: Vec<(String, String)>,
    /// The candidates that passed ΔBIC in the full data but not the stability selection.
    pub rejected: Vec<(String, f64)>,
    /// The candidates selected whose fit ended on a bound of the effect's range.
    pub at_bound: Vec<AtBound>,
    /// Grid times of each fit run, the baseline's whitened residual (stacked, 4 per sample) and
    /// what each named effect explains of it (fingerprint × fitted change), for the plots.
    pub grid_t: Vec<Vec<f64>>,
    pub z_base: Vec<f64>,
    pub explained: Vec<(String, Vec<f64>)>,
}

/// Shortest run accepted, in L/U0 beyond the smoother's two half-widths.
pub const MIN_RUN_L_OVER_U: f64 = 3.0;
/// The rudder must move by at least this much [deg] for a run to show a manoeuvre.
pub const MIN_RUDDER_RANGE_DEG: f64 = 2.0;

/// The separating manoeuvre of a confusion set (DISCOVERY.md step 5).
pub fn separating_manoeuvre(set: &[String]) -> Option<String> {
    if set.len() < 2 {
        return None;
    }
    let has = |k: &str| set.iter().any(|s| s == k || (k == "hull" && s.starts_with("hull.corrections.")));
    let text = if has("rudder_offset") && has("yaw_moment") {
        "turning circles to both sides: a rudder bias scales with the rudder's inflow and a constant yaw moment with U², and the neutral helm differs between the sides"
    } else if has("wind") && has("current") {
        "a straight run on two opposite headings: a current drifts the track over ground without a force on the hull, a wind pushes and yaws it"
    } else if has("roll_coupling") && has("hull") {
        "heel variation: the same turn at two speeds or two loading conditions (heel ∝ U² and ∝ 1/GM), so the heel-induced yaw moment separates from the yaw-rate derivative"
    } else if has("roll_coupling") && (has("roll_lever") || has("roll_damping")) {
        "a roll decay or a rapid-rudder (pulse) run: the roll response separates damping and lever from heel-induced forces"
    } else if has("rudder_lift") && has("hull") {
        "zig-zags at two rudder angles (10°/10° and 20°/20°) and a turning circle: the rudder force scales with δ, the hull's with the drift and rate of turn it causes"
    } else if (has("hull.corrections.n_v") && has("hull.corrections.n_r"))
        || (has("hull.corrections.y_v") && has("hull.corrections.y_r"))
    {
        "turning circles at two rudder angles (10° and 35°): in a steady turn N'_v v' + N'_r r' (and Y'_v v' + Y'_r r') is one number, so a change of the v-derivative is taken up by the r-derivative in the ratio v'/r', and that ratio falls as the rudder angle grows"
    } else if has("steering_delay") {
        "a rapid-rudder (pulse) manoeuvre, recorded with the rudder order: a delay shifts the response against the measured rudder"
    } else if has("yaw_moment") || has("rudder_offset") {
        "turning circles and pull-outs to both sides: a bias shows as an asymmetry between the sides"
    } else {
        "manoeuvres that excite them differently: turning circles to both sides and zig-zags at two amplitudes, at two speeds"
    };
    Some(text.to_string())
}

/// Relative change of each equation's residual sum of squares from `before` to `after` (stacked
/// X, Y, N, K per sample): −0.8 is 80 % less. Zero for an equation without residual (the heel
/// without a roll model). A selection step is judged on all four together, so an effect can win
/// on one equation while it makes another worse; this shows it.
fn channel_change(before: &[f64], after: &[f64]) -> [f64; 4] {
    let per_channel = |v: &[f64]| {
        let mut a = [0.0; 4];
        for (i, x) in v.iter().enumerate() {
            a[i % 4] += x * x;
        }
        a
    };
    let (b, a) = (per_channel(before), per_channel(after));
    std::array::from_fn(|c| if b[c] > 0.0 { a[c] / b[c] - 1.0 } else { 0.0 })
}

/// Equation `c` (0..4: X, Y, N, K) of a residual stacked per sample.
fn channel_of(z: &[f64], c: usize) -> Vec<f64> {
    z.iter().skip(c).step_by(4).copied().collect()
}

/// A whitened residual channel that is not noise (DISCOVERY.md step 3, "Detect").
struct ResidualGap {
    whitened_rms: f64,
    mean: f64,
    /// Ljung–Box Q and its p-value, when the channel is long enough for the test.
    ljung_box: Option<(f64, f64)>,
    /// The statistics beyond their thresholds: whitened RMS, mean, Ljung–Box.
    by: [bool; 3],
    standard_error: f64,
}

impl ResidualGap {
    const STATISTICS: [&'static str; 3] = ["whitened RMS", "mean", "Ljung–Box"];
}

/// The channel `z` as a gap, if it is one: its whitened RMS above 1.2, its mean beyond three
/// standard errors (on the effective sample count with lag-one autocorrelation `rho`), or not
/// white by Ljung–Box (samples `thin` apart, 10 lags, p < 0.01). `None` for noise and for a
/// channel without residual (all zero).
fn residual_gap(z: &[f64], rho: f64, thin: usize) -> Option<ResidualGap> {
    if z.iter().all(|v| *v == 0.0) {
        return None;
    }
    let ljung_box = analysis::ljung_box(z, thin, 10);
    let mean = z.iter().sum::<f64>() / z.len() as f64;
    let se = 1.0 / analysis::n_eff(z.len(), rho).sqrt();
    let whitened_rms = rms(z);
    let by = [whitened_rms > 1.2, mean.abs() > 3.0 * se, ljung_box.is_some_and(|(_, p)| p < 0.01)];
    by.contains(&true).then_some(ResidualGap { whitened_rms, mean, ljung_box, by, standard_error: se })
}

/// What the estimator leaves in a channel of a residual where nothing is missing: the gap
/// statistics of the fitted ship's own replays with fresh noise (mean over the replicates).
#[derive(Debug, Clone, Copy)]
struct GapReference {
    whitened_rms: f64,
    mean: f64,
    /// Ljung–Box Q (0 where the channel is too short for the test).
    ljung_box_q: f64,
}

impl GapReference {
    /// The statistics [RMS², mean, Q] of channel `z`, whose means over replicates make a reference.
    fn statistics(z: &[f64], thin: usize) -> [f64; 3] {
        let mean = z.iter().sum::<f64>() / z.len().max(1) as f64;
        let q = analysis::ljung_box(z, thin, 10).map_or(0.0, |(q, _)| q);
        [rms(z).powi(2), mean, q]
    }

    fn from_mean_statistics([ms, mean, q]: [f64; 3]) -> Self {
        GapReference { whitened_rms: ms.max(0.0).sqrt(), mean, ljung_box_q: q }
    }
}

/// A gap must exceed what the estimator leaves on the fitted ship's own noisy replays by these
/// factors (RMS, Ljung–Box Q) or, for the mean, by three standard errors besides: DISCOVERY.md's
/// "~1.2" applied to the excess over the replays as well as to the whitened RMS itself, and for
/// Q the ratio the signature terms use for their shares ([`SIGNATURE_SHARE_RATIO_MIN`]).
const GAP_REFERENCE_RMS_RATIO: f64 = 1.2;
const GAP_REFERENCE_Q_RATIO: f64 = 2.0;

/// [`residual_gap`] judged against `reference`: each statistic that makes the gap must also
/// exceed the reference's, so a channel is a gap only where it holds more than the estimator
/// leaves in it with nothing missing (`None`: the absolute thresholds alone). Returns the gap and
/// the statistics that make it.
fn residual_gap_beyond(
    z: &[f64],
    rho: f64,
    thin: usize,
    reference: Option<&GapReference>,
) -> Option<(ResidualGap, Vec<&'static str>)> {
    let mut gap = residual_gap(z, rho, thin)?;
    if let Some(r) = reference {
        let [by_rms, by_mean, by_lb] = &mut gap.by;
        *by_rms &= gap.whitened_rms > GAP_REFERENCE_RMS_RATIO * r.whitened_rms;
        *by_mean &= (gap.mean - r.mean).abs() > 3.0 * gap.standard_error;
        *by_lb &= gap.ljung_box.is_some_and(|(q, _)| q > GAP_REFERENCE_Q_RATIO * r.ljung_box_q);
    }
    let by: Vec<&'static str> =
        ResidualGap::STATISTICS.into_iter().zip(gap.by).filter_map(|(n, b)| b.then_some(n)).collect();
    (!by.is_empty()).then_some((gap, by))
}

fn rms(v: &[f64]) -> f64 {
    if v.is_empty() { 0.0 } else { (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt() }
}

/// Validates a run for discovery: long enough, with a manoeuvre in it.
pub fn check_run(ship: &Ship, m: &Measured, half_width_s: f64) -> Result<(), String> {
    let tr = &m.traces;
    let u0 = estimate::typical_speed(m).max(0.05);
    let need = 2.0 * half_width_s + MIN_RUN_L_OVER_U * ship.l / u0;
    if tr.len() < 20 || m.span_s() < need {
        return Err(format!(
            "{}: the run is too short to estimate anything: {:.1} s with {} samples; discovery needs at least {:.0} s ({} L/U0 beyond the smoother's two half-widths of {:.1} s) and 20 samples",
            m.file,
            m.span_s(),
            tr.len(),
            need,
            MIN_RUN_L_OVER_U,
            half_width_s
        ));
    }
    let (lo, hi) = tr.delta.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &d| (a.min(d), b.max(d)));
    if (hi - lo).to_degrees() < MIN_RUDDER_RANGE_DEG {
        return Err(format!(
            "{}: the measured file does not cover a manoeuvre of the ship: the rudder stays within {:.2}° (it must move by at least {MIN_RUDDER_RANGE_DEG}°); a straight run alone cannot show the ship's manoeuvring forces",
            m.file,
            (hi - lo).to_degrees()
        ));
    }
    if tr.n.iter().any(|n| !(*n > 0.0)) {
        return Err(format!(
            "{}: the propeller speed is not positive throughout; discovery needs a running propeller (the model is a forward-speed model)",
            m.file
        ));
    }
    if let Some(l) = m.lpp_m
        && (l - ship.l).abs() > crate::data::compare::RUN_LENGTH_TOLERANCE * ship.l
    {
        return Err(format!(
            "{}: the run is of a ship with L = {l} m, but {} has L = {} m: runs of different ships cannot be discovered together",
            m.file, ship.name, ship.l
        ));
    }
    Ok(())
}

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

/// The smoother's own residual on the fit runs, whitened: the inverse-dynamics residual of the
/// baseline on its own noise-free replays of the runs (their inputs and initial states), through
/// the same estimator. An exact estimator would leave zero there. The local cubic does not: its
/// slope and curvature kernels are not its value kernel, so where the motion changes quickly
/// (the rudder swings of a zig-zag) the accelerations and the forces of the smoothed states
/// disagree by a residual that has nothing to do with the ship. With r and ṙ from a recorded
/// yaw rate that residual is a large part of what the yaw equation shows: on the Otello's large
/// roll coupling (seed 1) it is 2.1e-5 of the yaw residual's 4.7e-5 RMS, a steering delay
/// explains 70 % of its sway part, and N'_v (27 % of the residual, against the truth's 23 %)
/// stood in for the roll coupling; taken off, the truth explains 35 % and N'_v 33 %. The fit
/// runs' replays differ from the measured motion by what the missing effect does, so this
/// takes off the smoother's residual of a nearby motion: exact for no effect, first-order
/// otherwise. Empty (no offset) if a replay fails or ends before its run.
fn smoother_offset(
    base: &Ship,
    prop: Propulsion,
    fit: &[Measured],
    ests: &[Estimate],
    h: f64,
    sigma: [f64; 4],
) -> Vec<f64> {
    let Some(runs) = bias::simulated_runs(base, base, fit) else { return Vec::new() };
    let mut out = Vec::with_capacity(ests.iter().map(|e| e.len() * 4).sum());
    for (m, e) in runs.iter().zip(ests) {
        let sim = estimate(base, m, h);
        // The replay's grid is the simulation's output step; the run's may be another (MARIN's
        // records): the replay's residual is interpolated linearly onto the run's times.
        let covers = |t: &[f64]| {
            let tol = 0.5 * analysis::grid_step(std::slice::from_ref(&sim)).max(1e-9);
            sim.len() > 1 && sim.t[0] <= t[0] + tol && t[t.len() - 1] <= sim.t[sim.len() - 1] + tol
        };
        if e.is_empty() || !covers(&e.t) {
            return Vec::new();
        }
        let z = Problem { ests: std::slice::from_ref(&sim), prop, sigma }.whitened(base);
        let mut j = 0;
        for &t in &e.t {
            while j + 2 < sim.len() && sim.t[j + 1] < t {
                j += 1;
            }
            let w = ((t - sim.t[j]) / (sim.t[j + 1] - sim.t[j])).clamp(0.0, 1.0);
            // The heel equation's is left: its smoother is a fraction of a roll period wide,
            // and a heel effect (roll damping × 2) changes the roll motion, and with it that
            // smoother's residual, far more than the replay can stand in for.
            for c in 0..3 {
                out.push((1.0 - w) * z[j * 4 + c] + w * z[(j + 1) * 4 + c]);
            }
            out.push(0.0);
        }
    }
    out
}

/// `z` less `offset` (none if empty).
fn less(z: &[f64], offset: &[f64]) -> Vec<f64> {
    if offset.is_empty() { z.to_vec() } else { z.iter().zip(offset).map(|(a, b)| a - b).collect() }
}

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
fn noise_sigma(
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

/// Mean sample interval of a record [s].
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

/// Regime of grid sample `i` of a run (DISCOVERY.md step 3).
fn regime(ship: &Ship, e: &Estimate, i: usize) -> &'static str {
    let u = e.u[i].hypot(e.v[i]).max(1e-6);
    let beta = (-e.v[i] / u).clamp(-1.0, 1.0).asin().to_degrees().abs();
    let heel = e.phi[i].to_degrees().abs();
    let rudder = e.delta[i].to_degrees().abs();
    let r_prime = (e.r[i] * ship.l / u).abs();
    // Scores against the thresholds of each regime (assumptions: 8° drift, 2° heel, 20° rudder,
    // r' 0.4 are the "high" ends of the IMO manoeuvres).
    let scores = [
        (beta / 8.0, "high drift"),
        (heel / 2.0, "high heel"),
        (rudder / 20.0, "large rudder"),
        (r_prime / 0.4, "high rate of turn"),
    ];
    let best = scores.iter().fold((0.0, "straight"), |a, b| if b.0 > a.0 { *b } else { a });
    if best.0 >= 1.0 {
        best.1
    } else if rudder < 2.0 && r_prime < 0.05 {
        "straight"
    } else {
        "moderate turn"
    }
}

/// The gaps of one run: per channel, windows of L/U0 where the whitened residual's RMS exceeds
/// 1.2 or its mean exceeds three standard errors.
fn gaps(ship: &Ship, run: &str, e: &Estimate, z: &[f64], rho: f64) -> Vec<Value> {
    let n = e.len();
    if n == 0 {
        return Vec::new();
    }
    let dt = if n > 1 { e.t[1] - e.t[0] } else { 1.0 };
    let u0 = e.u[0].hypot(e.v[0]).max(1e-3);
    let w = ((ship.l / u0 / dt).round() as usize).clamp(4, n.max(4));
    let thin = analysis::thinning(e.half_width_s, dt);
    let mut out = Vec::new();
    for c in 0..4 {
        let series: Vec<f64> = (0..n).map(|i| z[i * 4 + c]).collect();
        if series.iter().all(|v| *v == 0.0) {
            continue;
        }
        let whitened_rms = rms(&series);
        let mean = series.iter().sum::<f64>() / n as f64;
        let se = 1.0 / analysis::n_eff(n, rho).sqrt();
        let lb = analysis::ljung_box(&series, thin, 10);
        let mut windows = Vec::new();
        let mut i = 0;
        while i < n {
            let j = (i + w).min(n);
            let seg = &series[i..j];
            let wr = rms(seg);
            let wm = seg.iter().sum::<f64>() / seg.len() as f64;
            let wse = 1.0 / analysis::n_eff(seg.len(), rho).sqrt();
            if wr > 1.2 || wm.abs() > 3.0 * wse {
                // Regime: the most common among the window's samples.
                let mut counts: Vec<(&str, usize)> = Vec::new();
                for k in i..j {
                    let r = regime(ship, e, k);
                    match counts.iter_mut().find(|x| x.0 == r) {
                        Some(x) => x.1 += 1,
                        None => counts.push((r, 1)),
                    }
                }
                let reg = counts.iter().max_by_key(|x| x.1).map_or("straight", |x| x.0);
                match windows.last_mut() {
                    Some(Value::Object(last)) if last["regime"] == reg && (last["t_end_s"].as_f64().unwrap_or(0.0) - e.t[i]).abs() < 1.5 * dt => {
                        last.insert("t_end_s".into(), json!(e.t[j - 1]));
                        let prev = last["whitened_rms"].as_f64().unwrap_or(0.0);
                        last.insert("whitened_rms".into(), json!(prev.max(wr)));
                    }
                    _ => windows.push(json!({"t_start_s": e.t[i], "t_end_s": e.t[j - 1], "regime": reg, "whitened_rms": wr, "mean": wm})),
                }
            }
            i = j;
        }
        let gap = whitened_rms > 1.2 || mean.abs() > 3.0 * se || lb.is_some_and(|(_, p)| p < 0.01);
        if gap {
            out.push(json!({
                "run": run,
                "channel": CHANNELS[c],
                "whitened_rms": whitened_rms,
                "mean": mean,
                "standard_error": se,
                "ljung_box_q": lb.map(|(q, _)| q),
                "ljung_box_p": lb.map(|(_, p)| p),
                "windows": windows,
                "regime": windows.iter().filter_map(|w| w["regime"].as_str()).next().unwrap_or("whole run"),
            }));
        }
    }
    out
}

/// Signals a left-over residual may follow (its "signature"): v', r', p' (non-dimensional), φ, δ,
/// ṙ, ṗ and a constant, one value per sample of the runs in `e_all`.
fn signature_series(e_all: &[Estimate], l: f64) -> [(&'static str, Vec<f64>); 8] {
    let mut out = [
        ("sway v", Vec::new()),
        ("yaw rate r", Vec::new()),
        ("roll rate p", Vec::new()),
        ("heel φ", Vec::new()),
        ("rudder δ", Vec::new()),
        ("yaw acceleration ṙ", Vec::new()),
        ("roll acceleration ṗ", Vec::new()),
        ("constant", Vec::new()),
    ];
    for e in e_all {
        for i in 0..e.len() {
            let u = e.u[i].hypot(e.v[i]).max(1e-6);
            let vals = [e.v[i] / u, e.r[i] * l / u, e.p[i] * l / u, e.phi[i], e.delta[i], e.dr[i], e.dp[i], 1.0];
            for (k, v) in vals.iter().enumerate() {
                out[k].1.push(*v);
            }
        }
    }
    out
}

/// The physical form a term of equation `channel` in `signature` has, where the pair has an
/// obvious one: what it looks like, not what it is (the KVLCC2 model's roll-rate yaw moment
/// leaves a yaw residual that follows the yaw acceleration, the form of an inertia error, because
/// its roll rate peaks where the yaw accelerates).
fn term_reading(channel: &str, signature: &str) -> Option<&'static str> {
    Some(match (channel, signature) {
        ("X" | "Y" | "N", "yaw acceleration ṙ") => "the form of an error of a mass, an added mass or the yaw inertia",
        ("K", "roll acceleration ṗ") => "the form of an error of the roll inertia",
        ("N", "roll rate p") => "the form of a yaw moment of the roll rate (N_p, not in the library)",
        ("K", "yaw rate r") => {
            "the form of a heel moment of the yaw rate (the turn's lateral forces acting at other heights than the one lever z_H)"
        }
        ("Y" | "N", "heel φ") => "the form of roll_coupling",
        ("Y" | "N" | "K", "rudder δ") => "the form of rudder_lift",
        ("Y" | "N", "constant") => "the form of rudder_offset or yaw_moment",
        _ => return None,
    })
}

/// The signature channel `c` of the whitened residual `z` (all channels interleaved) follows
/// most closely, by |cos|.
fn signature(series: &[(&'static str, Vec<f64>)], z: &[f64], c: usize) -> (String, f64) {
    let channel = channel_of(z, c);
    let mut best = ("", 0.0);
    for (n, v) in series {
        let cs = analysis::abs_cos(&channel, v);
        if cs > best.1 {
            best = (n, cs);
        }
    }
    (best.0.to_string(), best.1)
}

/// What each signature of `series` explains as a term of equation `c` alone, fitted to the
/// residual `z` (all channels interleaved, runs as `starts`): its ΔBIC, judged as the
/// selection judges an effect (the sum of squares over the four equations, on the effective
/// sample count of the residual it leaves), and the share of that sum of squares it takes, as
/// `[ΔBIC, share]` per signature, flattened.
fn signature_delta_bics(
    series: &[(&'static str, Vec<f64>)],
    z: &[f64],
    c: usize,
    starts: &[(usize, usize)],
) -> Vec<f64> {
    let rss0: f64 = z.iter().map(|x| x * x).sum();
    series
        .iter()
        .flat_map(|(_, v)| {
            let (gz, gg) =
                v.iter().enumerate().fold((0.0, 0.0), |(gz, gg), (i, g)| (gz + g * z[i * 4 + c], gg + g * g));
            if gg <= 0.0 || rss0 <= 0.0 {
                return [f64::NEG_INFINITY, 0.0];
            }
            let b = gz / gg;
            let mut res = z.to_vec();
            for (i, g) in v.iter().enumerate() {
                res[i * 4 + c] -= b * g;
            }
            let n_eff = analysis::n_eff(z.len(), analysis::ar1(&res, starts));
            [analysis::delta_bic(n_eff, rss0, rss0 - b * gz, 1), b * gz / rss0]
        })
        .collect()
}

/// Each equation's signature terms ([`signature_delta_bics`]) in the whitened residual `z` of
/// runs laid out as `starts`: `[equation][2 × signature]` ΔBIC, `[equation][2 × signature + 1]`
/// share.
fn signature_terms(series: &[(&'static str, Vec<f64>)], z: &[f64], starts: &[(usize, usize)]) -> Vec<Vec<f64>> {
    (0..4).map(|c| signature_delta_bics(series, z, c, starts)).collect()
}

/// Holds at their baseline value the parameters of a separable effect ([`Candidate::separable`])
/// that the data do not pay for: each non-empty subset of the effect's parameter columns in
/// `g` is fitted alone to the baseline residual `z` (runs laid out as `starts`) as the
/// selection's first step would, and where a subset earns a larger ΔBIC than all of them, and
/// enough to be selected, the candidate keeps only that subset (its columns in `g` too).
/// Returns what was held, with the two ΔBICs. Where the effect earns too little to be selected,
/// which of its parameters the noise favours says nothing, and both stay free (on the MARIN
/// runs the roll coupling earns ΔBIC 1.1 with Y'_φ alone, −1.4 with both).
///
/// BIC charges ln n_eff for each parameter (about 7 on the protocol's runs), so an effect
/// of two coefficients of which the data hold one loses that much against a one-coefficient
/// rival. On the Otello with N'_φ = 0.02 and Y'_φ = 0 the roll coupling with both earned ΔBIC
/// 92.5 against N'_v's 91.4 (|cos| 0.89), and the resamples split 0.6 / 0.4 between them: no
/// name. With N'_φ alone, 99.4, inclusion 0.9 (twenty-second session). The choice is made once,
/// at the baseline; derivative corrections are one coefficient each already.
fn hold_unpaid_parameters(
    cands: &mut [Candidate],
    g: &mut [Vec<Vec<f64>>],
    z: &[f64],
    starts: &[(usize, usize)],
) -> Vec<Value> {
    let rows: Vec<usize> = (0..z.len() / 4).collect();
    let (_, rss0, _) = analysis::lstsq(&[], z, &rows);
    let gain = |cols: &[&Vec<f64>]| analysis::step_delta_bic(cols, z, &rows, starts, rss0, cols.len()).0;
    let mut held = Vec::new();
    for (c, gc) in cands.iter_mut().zip(g.iter_mut()) {
        let p = c.params.len();
        if !c.separable() || p < 2 || gc.iter().all(|col| col.iter().all(|x| *x == 0.0)) {
            continue;
        }
        let subsets = (1..1usize << p).map(|m| (0..p).filter(|j| m >> j & 1 == 1).collect::<Vec<_>>());
        let scored: Vec<(Vec<usize>, f64)> = subsets
            .map(|keep| {
                let d = gain(&keep.iter().map(|&j| &gc[j]).collect::<Vec<_>>());
                (keep, d)
            })
            .collect();
        // The last mask is every parameter.
        let full = scored.last().map_or(f64::NAN, |s| s.1);
        let Some((keep, d)) = scored.iter().filter(|s| s.1.is_finite()).max_by(|a, b| a.1.total_cmp(&b.1)) else {
            continue;
        };
        if keep.len() < p && *d > full && *d > analysis::DELTA_BIC_MIN {
            let reduced = c.keeping(keep);
            held.push(json!({
                "effect": c.key,
                "held": reduced.held.iter().map(|(n, v)| json!({"param": n, "value": v})).collect::<Vec<_>>(),
                "delta_bic_all": full,
                "delta_bic_kept": d,
            }));
            *gc = keep.iter().map(|&j| gc[j].clone()).collect();
            *c = reduced;
        }
    }
    held
}

/// Runs discovery on `fit` runs (validated on `holdout`) starting from `base`.
pub fn discover(base: &Ship, fit: &[Measured], holdout: &[Measured], opt: &Options) -> Result<Discovery, String> {
    if fit.is_empty() {
        return Err("discovery needs at least one measured run".into());
    }
    let u0 = estimate::typical_speed(&fit[0]).max(0.05);
    let h = opt.half_width_s.unwrap_or_else(|| estimate::default_half_width(base, u0));
    let all: Vec<&Measured> = fit.iter().chain(holdout).collect();
    for (k, m) in all.iter().enumerate() {
        check_run(base, m, h)?;
        if let Some(first) = all[..k].iter().find(|o| same_record(o, m)) {
            let role = |r: &Measured| if fit.iter().any(|f| std::ptr::eq(f, r)) { "fit" } else { "held-out" };
            return Err(format!(
                "{} ({} run) and {} ({} run) hold the same record: a run given twice is no new evidence, and a held-out run must not be one the fit saw",
                first.file,
                role(first),
                m.file,
                role(m)
            ));
        }
    }
    let prop = Propulsion::of(base)?;
    let ests: Vec<Estimate> = fit.iter().map(|m| estimate(base, m, h)).collect();
    let SensorNoise { sigma, floors, models: noise_models } =
        noise_sigma(base, prop, fit, &ests, h, opt.noise_replicates, opt.seed);
    let pb = Problem { ests: &ests, prop, sigma };
    let starts = pb.run_starts();
    let all_rows: Vec<usize> = (0..pb.samples()).collect();
    let z_base = pb.whitened(base);
    if !z_base.iter().all(|v| v.is_finite()) {
        return Err("the baseline model gives non-finite forces along the measured runs (is the measured speed far outside the ship's range?)".into());
    }
    let rho_base = analysis::ar1(&z_base, &starts);

    // Gaps of the baseline.
    let run_name = |m: &Measured| m.file.clone();
    let mut gap_list = Vec::new();
    for (k, (m, e)) in fit.iter().zip(&ests).enumerate() {
        let (s, n) = starts[k];
        gap_list.extend(gaps(base, &run_name(m), e, &z_base[s * 4..(s + n) * 4], rho_base));
    }

    // Library and the audit at the baseline.
    let (mut cands, left_out) = library(base, opt.effects.as_deref());
    if let Some(only) = &opt.effects {
        for k in only {
            if !cands.iter().any(|c| &c.key == k) && !left_out.iter().any(|(l, _)| l == k) {
                return Err(format!(
                    "--effects {k}: not in the library (the keys are {} and hull.corrections.NAME for the ship's derivatives; test_roll_rate_yaw is deliberately not in it)",
                    library::EFFECT_KEYS.join(", ")
                ));
            }
        }
    }
    // The selection judges the residual less the smoother's own (see [`smoother_offset`]); the
    // fits do not (the estimator's bias of the values is taken off by the bias correction).
    let offset = if opt.smoother_offset { smoother_offset(base, prop, fit, &ests, h, sigma) } else { Vec::new() };
    let mut g0 =
        analysis::fingerprints(&pb, base, &cands, &cands.iter().map(|c| c.base.clone()).collect::<Vec<_>>(), &z_base);
    let held_report = hold_unpaid_parameters(&mut cands, &mut g0, &less(&z_base, &offset), &starts);
    let base_vals: Vec<Vec<f64>> = cands.iter().map(|c| c.base.clone()).collect();
    let from_base = FromBase { pb: &pb, base, cands: &cands, base_vals: &base_vals, z_base: &z_base, opt };
    let aud = analysis::audit(&cands, &g0);
    let keys: Vec<String> = cands.iter().map(|c| c.key.clone()).collect();

    // Forward selection, each addition followed by the nonlinear fit of all selected effects and
    // new fingerprints at the fitted ship (DISCOVERY.md steps 6–8).
    let mut sel: Vec<usize> = Vec::new();
    let mut vals = base_vals.clone();
    let mut ship_cur = base.clone();
    let mut z_cur = z_base.clone();
    let mut g_cur = g0.clone();
    let mut dbic: Vec<f64> = Vec::new();
    // Each selected effect's change of every equation's residual sum of squares at its step.
    let mut sel_change: Vec<[f64; 4]> = Vec::new();
    let mut first_bic = Vec::new();
    let mut jac_final: Vec<Vec<f64>> = Vec::new();
    // The inertia rivals: each of the surge, sway and yaw equations' measured acceleration,
    // whitened, the direction an error of that equation's mass, added mass or inertia leaves in
    // its residual (F = m a). An effect that explains its main equation no better than that is
    // not named: the library does not hold the inertias, and would take their error in their
    // place (the null case with the added masses and k_zz 5 % off named a steering delay and a
    // rudder lift before this).
    let rivals: Vec<Vec<f64>> = (0..3)
        .map(|c| {
            let mut col = vec![0.0; pb.samples() * 4];
            let mut s = 0;
            for e in &ests {
                for i in 0..e.len() {
                    let a = [e.du[i], e.dv[i], e.dr[i]][c];
                    col[s * 4 + c] = if sigma[c] > 0.0 { a / sigma[c] } else { 0.0 };
                    s += 1;
                }
            }
            col
        })
        .collect();
    let mut inertia_rival: Option<Value> = None;
    for round in 0..opt.max_effects {
        let z_sel = less(&z_cur, &offset);
        // Linearised at the current fit: the residual z_cur plus what the selected effects now
        // explain is what the baseline leaves; test adding each remaining effect.
        let allowed: Vec<bool> = (0..cands.len()).map(|i| !sel.contains(&i)).collect();
        let mut best: Option<(usize, f64, [f64; 4])> = None;
        let cols_sel: Vec<&Vec<f64>> = sel.iter().flat_map(|&s| g_cur[s].iter()).collect();
        let (_, rss_sel, res_sel) = analysis::lstsq(&cols_sel, &z_sel, &all_rows);
        let mut bics = vec![f64::NAN; cands.len()];
        for e in 0..cands.len() {
            if !allowed[e] || g_cur[e].iter().all(|c| c.iter().all(|x| *x == 0.0)) {
                continue;
            }
            let cols: Vec<&Vec<f64>> = cols_sel.iter().copied().chain(g_cur[e].iter()).collect();
            let (d, _, res) = analysis::step_delta_bic(&cols, &z_sel, &all_rows, &starts, rss_sel, g_cur[e].len());
            bics[e] = d;
            if d.is_finite() && best.as_ref().is_none_or(|b| d > b.1) {
                best = Some((e, d, channel_change(&res_sel, &res)));
            }
        }
        if round == 0 {
            first_bic = bics.clone();
        }
        let Some((e, d, change)) = best.filter(|b| b.1 > analysis::DELTA_BIC_MIN) else { break };
        // The rival in the equation the effect improves most (relative RSS change); none for an
        // effect whose main equation is the heel's (the roll inertia is no rival to a heel effect
        // whose fingerprint the sway and yaw equations barely see).
        let main_channel = (0..4).min_by(|&a, &b| change[a].total_cmp(&change[b])).unwrap();
        // The effect must beat it on the residual with and without the smoother's offset: the
        // offset is the smoother's residual of the baseline's replays, not of the measured
        // motion, and an inertia error lies along the very acceleration the smoother's residual
        // follows.
        if opt.inertia_rival && main_channel < 3 {
            // ΔBIC of the selected columns plus `extra` over the selected ones (RSS `rss0`) on `z`.
            let gain = |z: &[f64], rss0: f64, extra: &[&Vec<f64>]| {
                let cols: Vec<&Vec<f64>> = cols_sel.iter().copied().chain(extra.iter().copied()).collect();
                analysis::step_delta_bic(&cols, z, &all_rows, &starts, rss0, extra.len()).0
            };
            let rival = &[&rivals[main_channel]];
            // On the offset residual the effect's ΔBIC is the `d` it won with.
            let mut duels = vec![(gain(&z_sel, rss_sel, rival), d)];
            if !offset.is_empty() {
                let (_, rss0, _) = analysis::lstsq(&cols_sel, &z_cur, &all_rows);
                let effect: Vec<&Vec<f64>> = g_cur[e].iter().collect();
                duels.push((gain(&z_cur, rss0, rival), gain(&z_cur, rss0, &effect)));
            }
            if let Some((rival, effect)) = duels.into_iter().find(|(rival, effect)| rival >= effect) {
                inertia_rival = Some(json!({
                    "step": round, "channel": CHANNELS[main_channel], "delta_bic": rival,
                    "best_effect": keys[e], "best_delta_bic": effect,
                }));
                break;
            }
        }
        sel.push(e);
        dbic.push(d);
        sel_change.push(change);
        let set: Vec<&Candidate> = sel.iter().map(|&i| &cands[i]).collect();
        let x0: Vec<Vec<f64>> = sel.iter().map(|&i| vals[i].clone()).collect();
        let (x, z, j) = analysis::lm_fit(&pb, base, &set, &x0, opt.lm_iterations);
        for (k, &i) in sel.iter().enumerate() {
            vals[i] = x[k].clone();
        }
        ship_cur = base.clone();
        for &i in &sel {
            cands[i].apply_in_place(&mut ship_cur, base, &vals[i]);
        }
        z_cur = z;
        jac_final = j;
        g_cur = analysis::fingerprints(&pb, &ship_cur, &cands, &vals, &z_cur);
    }

    // Stability selection: block bootstrap of the problem linearised at the fit (the baseline
    // residual reconstructed as z_fit + G_sel (θ̂ − θ_base)), greedy selection in every resample.
    let dt_grid = analysis::grid_step(&ests);
    let block = analysis::bootstrap_block(base, dt_grid);
    let mut z_lin = less(&z_cur, &offset);
    for &i in &sel {
        for (j, col) in g_cur[i].iter().enumerate() {
            let d = vals[i][j] - base_vals[i][j];
            for (zz, g) in z_lin.iter_mut().zip(col) {
                *zz += g * d;
            }
        }
    }
    let mut counts = vec![0usize; cands.len()];
    let allowed = vec![true; cands.len()];
    let mut resampled_sets: Vec<Vec<usize>> = Vec::with_capacity(opt.selection_resamples);
    for b in 0..opt.selection_resamples {
        let mut rng = Rng::stream(opt.seed, 1000 + b as u64);
        let rows = analysis::block_resample(&starts, block, &mut rng);
        let (s, _, _) = analysis::greedy(&g_cur, &z_lin, &rows, &allowed, opt.max_effects);
        for &i in &s {
            counts[i] += 1;
        }
        resampled_sets.push(s);
    }
    let mut inclusion: Vec<f64> = counts.iter().map(|&c| c as f64 / opt.selection_resamples.max(1) as f64).collect();
    // The inclusion of an effect's confusion set: the fraction of resamples that select any of
    // its members. Between confusable effects the resamples choose one or the other, so each
    // alone can stay below the threshold while the set is selected every time; the data then
    // say that an effect of the set is there, not which (the set is what is reported).
    let set_members: Vec<Vec<usize>> = (0..cands.len())
        .map(|i| {
            analysis::confusion_set(i, &aud.cos, &keys)
                .iter()
                .filter_map(|k| keys.iter().position(|x| x == k))
                .collect()
        })
        .collect();
    let mut set_inclusion: Vec<f64> = set_members
        .iter()
        .map(|m| {
            let hits = resampled_sets.iter().filter(|s| s.iter().any(|i| m.contains(i))).count();
            hits as f64 / opt.selection_resamples.max(1) as f64
        })
        .collect();

    // Keep the selected effects that are stable; refit if some were dropped.
    // An effect whose fit ends on a bound of its range (e.g. a steering delay of 0 s, a factor
    // at its limit) has not been identified: the data want something the effect cannot give.
    let at_bound = |i: usize| cands[i].at_bound(&vals[i]);
    let mut kept: Vec<usize> =
        sel.iter().copied().filter(|&i| set_inclusion[i] >= INCLUSION_MIN && !at_bound(i)).collect();
    // Two reasons, reported apart: "unstable" for a selection the resamples do not repeat, "at a
    // bound" for one they repeat but whose fit the range stops (the MARIN roll coupling, selected
    // in every resample, was reported "unstable, inclusion 1.00").
    let rejected: Vec<(String, f64)> =
        sel.iter().filter(|&&i| set_inclusion[i] < INCLUSION_MIN).map(|&i| (keys[i].clone(), inclusion[i])).collect();
    let at_bound_fits: Vec<AtBound> = sel
        .iter()
        .filter(|&&i| at_bound(i))
        .map(|&i| AtBound { effect: keys[i].clone(), params: cands[i].physical(&vals[i]), inclusion: inclusion[i] })
        .collect();
    let rejected_at_bound: Vec<&str> = at_bound_fits.iter().map(|b| b.effect.as_str()).collect();
    if kept.len() != sel.len() {
        (vals, ship_cur, z_cur, jac_final) = from_base.refit(&kept);
    }

    // An effect whose 95 % interval holds its baseline value in every parameter is not named (see
    // [`drop_unclear`]). The rule judges the values the estimator's bias has been taken off, so
    // with the bias correction it is applied there, one effect at a time; without it, here, and
    // again whenever the consistency check has changed the set. (Judged on the uncorrected
    // values, the KVLCC2 model's N'_v × 1.1, selected with N'_r, was dropped in three seeds of
    // five as N'_v 0.96–0.99 next to N'_r about 0.88, the noise's tilt along the pair's
    // steady-turn direction, and the N'_r left alone was named in its place.)
    let interval_rule = |kept: &mut Vec<usize>, exempt: &[usize], fitted: &mut Fitted| {
        drop_unclear(&from_base, block, kept, exempt, fitted, usize::MAX, 1.0)
    };
    let mut rejected_by_interval = Vec::new();
    if !opt.bias_correction {
        let mut fitted = (vals, ship_cur, z_cur, jac_final);
        rejected_by_interval = interval_rule(&mut kept, &[], &mut fitted);
        (vals, ship_cur, z_cur, jac_final) = fitted;
    }

    // A second look for a steady bias through a wider smoother (see `steady`), before the
    // replay guard, which then judges it as the last effect named.
    let mut steady_named: Option<(usize, f64)> = None;
    let (found, steady_report) = if opt.steady_bias_look {
        steady::look(base, prop, &ship_cur, fit, h, opt, &cands, &kept, &vals, &set_members)
    } else {
        (None, Value::Null)
    };
    if let Some(f) = found {
        vals[f.effect] = f.values;
        cands[f.effect].apply_in_place(&mut ship_cur, base, &vals[f.effect]);
        inclusion[f.effect] = f.inclusion;
        set_inclusion[f.effect] = f.inclusion;
        kept.push(f.effect);
        steady_named = Some((f.effect, f.delta_bic));
        // The residual and the Jacobian at the values now held (no iteration: the look's value
        // is kept), for the intervals.
        let set: Vec<&Candidate> = kept.iter().map(|&i| &cands[i]).collect();
        let x0: Vec<Vec<f64>> = kept.iter().map(|&i| vals[i].clone()).collect();
        let (_, z, j) = analysis::lm_fit(&pb, base, &set, &x0, 0);
        (z_cur, jac_final) = (z, j);
    }

    // Replay guard (DISCOVERY.md step 8, validation by replay). The inverse-dynamics residual
    // weighs the four equations by their noise; a replay shows what the ship then does. A set
    // whose replays of the fit runs steer worse than the baseline's (heading and yaw rate, see
    // [`replay_steering_cost`]) has not carried over to the motion: its last-selected effect is
    // dropped and the rest refitted, until the set steers no worse or is empty.
    //
    // Before an effect is dropped, its values are refitted by output error (the inverse
    // dynamics' values can be biased by the smoother: a 0.3 s steering delay of the KVLCC2
    // model comes out at 0.4–0.46 s); the refitted set is kept if it then steers better than
    // the baseline.
    let replay_runs = floors_of(base, fit, h);
    let mut rejected_by_replay: Vec<(String, f64)> = Vec::new();
    let mut rescued_by_replay: Option<(f64, f64)> = None;
    // The replay steering cost of the set the guard let through (none if nothing was selected).
    let mut kept_steering_cost: Option<f64> = None;
    let mut oe_half_widths: Vec<Option<f64>> = Vec::new();
    if let Some(base_rms) = steering_rms(base, &replay_runs) {
        let cost_of = |ship: &Ship| {
            steering_rms(ship, &replay_runs).map_or(f64::INFINITY, |r| replay_steering_cost(&base_rms, &r))
        };
        while let Some(&last) = kept.last() {
            let cost = cost_of(&ship_cur);
            kept_steering_cost = Some(cost);
            if cost <= REPLAY_STEERING_COST_MAX {
                break;
            }
            let set: Vec<&Candidate> = kept.iter().map(|&i| &cands[i]).collect();
            let x0: Vec<Vec<f64>> = kept.iter().map(|&i| vals[i].clone()).collect();
            if let Some(r) = output_error::refine(base, &set, &x0, &replay_runs, REPLAY_RESCUE_ITERATIONS) {
                let refitted = analysis::ship_with(base, &set, &r.values);
                let cost_refitted = cost_of(&refitted);
                // A refit that steers better only by going back to the baseline has rescued
                // nothing: every effect must stay clear of its baseline value in some parameter
                // by the interval the report will give it (the interval rule, for the values the
                // rescue gives): the block bootstrap's about the refitted values widened by the
                // output-error one, as below. On a noise-free Otello zig-zag a 0.65 s steering
                // delay came back as 0.003 s, 95 % −0.27 … 0.18 s, and was named; on the
                // noise-free zig-zags to both sides the output-error interval alone (the replays
                // match almost exactly) cleared 0.0034 s, which the report gave as −0.09 … 0.10 s.
                let z_refitted = pb.whitened(&refitted);
                let boot =
                    analysis::interval_offsets(&jac_final, &z_refitted, &starts, block, opt.seed, opt.ci_resamples);
                let clear_of_baseline = |k: usize, i: usize| {
                    let first: usize = set[..k].iter().map(|c| c.params.len()).sum();
                    (0..cands[i].params.len()).any(|j| {
                        let w = r.covariance.as_ref().map_or(0.0, |c| 1.96 * c[(first + j, first + j)].max(0.0).sqrt());
                        let (to_lo, to_hi) = boot.get(first + j).copied().unwrap_or((0.0, 0.0));
                        baseline_clearance(r.values[k][j], base_vals[i][j], to_lo.min(-w), to_hi.max(w)) > 1.0
                    })
                };
                let all_clear = kept.iter().enumerate().all(|(k, &i)| clear_of_baseline(k, i));
                if cost_refitted <= 1.0 && all_clear {
                    for (k, &i) in kept.iter().enumerate() {
                        vals[i] = r.values[k].clone();
                    }
                    ship_cur = refitted;
                    z_cur = pb.whitened(&ship_cur);
                    oe_half_widths = (0..set.iter().map(|c| c.params.len()).sum())
                        .map(|j| r.covariance.as_ref().map(|c| 1.96 * c[(j, j)].max(0.0).sqrt()))
                        .collect();
                    rescued_by_replay = Some((cost, cost_refitted));
                    kept_steering_cost = Some(cost_refitted);
                    break;
                }
            }
            rejected_by_replay.push((keys[last].clone(), cost));
            kept.pop();
            (vals, ship_cur, z_cur, jac_final) = from_base.refit(&kept);
        }
    }

    // Cross-equation consistency (see `consistency`): each kept one-parameter effect without a
    // confusable partner is fitted on each equation alone, against the same on the fitted ship's
    // noise-free replays. An effect the equations contradict stands in for something outside the
    // library: it is dropped and the rest refitted.
    // The state estimates of simulated runs (replays), if every run is long enough to give some.
    let estimates_of = |runs: &[Measured]| -> Option<Vec<Estimate>> {
        let ests: Vec<Estimate> = runs.iter().map(|m| estimate(base, m, h)).collect();
        ests.iter().all(|x| x.len() > 2).then_some(ests)
    };
    let mut consistency_checks = Vec::new();
    if rescued_by_replay.is_none() && !kept.is_empty() {
        let replay_ests = bias::simulated_runs(&ship_cur, base, fit).and_then(|runs| estimates_of(&runs));
        if let Some(ests_sim) = &replay_ests {
            let pb_sim = Problem { ests: ests_sim, prop, sigma };
            let z_sim = pb_sim.whitened(&ship_cur);
            // The confidence intervals' block resamples (the same streams, 5000 + b), one set for
            // every effect checked.
            let resamples: Vec<Vec<usize>> = (0..opt.selection_resamples)
                .map(|b| analysis::block_resample(&starts, block, &mut Rng::stream(opt.seed, 5000 + b as u64)))
                .collect();
            let all_rows_sim: Vec<usize> = (0..pb_sim.samples()).collect();
            let alone = |i: usize| set_members[i].iter().all(|&m| m == i);
            for &i in kept.iter().filter(|&&i| cands[i].params.len() == 1 && alone(i)) {
                let fingerprint = |p: &Problem, z: &[f64]| {
                    let (c, v) = (std::slice::from_ref(&cands[i]), std::slice::from_ref(&vals[i]));
                    analysis::fingerprints(p, &ship_cur, c, v, z).remove(0).remove(0)
                };
                let d = vals[i][0] - base_vals[i][0];
                let (g, g_sim) = (fingerprint(&pb, &z_cur), fingerprint(&pb_sim, &z_sim));
                let data = consistency::channel_estimates(&g, &z_cur, d, &all_rows);
                let replays = consistency::channel_estimates(&g_sim, &z_sim, d, &all_rows_sim);
                let sd = consistency::bootstrap_sd(&g, &z_cur, d, &resamples);
                consistency_checks.push(consistency::check(&keys[i], &data, &replays, &sd));
            }
        }
    }
    let rejected_by_consistency: Vec<&consistency::Check> = consistency_checks.iter().filter(|c| !c.passes()).collect();
    if !rejected_by_consistency.is_empty() {
        kept.retain(|&i| !rejected_by_consistency.iter().any(|c| c.effect == keys[i]));
        let mut fitted = from_base.refit(&kept);
        // Without the rejected effect, another may no longer be told from no change (on the
        // KVLCC2 model's N'_v × 1.3, an N'_rrr next to the rejected rudder lift). The steady
        // look's effect is judged by its own, wider smoother.
        if !opt.bias_correction {
            let exempt: Vec<usize> = steady_named.iter().map(|s| s.0).collect();
            rejected_by_interval.extend(interval_rule(&mut kept, &exempt, &mut fitted));
        }
        (vals, ship_cur, z_cur, jac_final) = fitted;
    }

    // The estimator's bias of the inverse-dynamics values, measured on the fitted ship's own
    // replays of the fit runs, each with fresh noise of the measured runs' noise models, and taken
    // off (see `bias`); an effect the corrected values no longer tell from its baseline is then
    // dropped by the interval rule and the rest refitted and corrected again.
    let mut bias_report = Vec::new();
    // The corrected values carry the replicates' noise too (see `bias::interval_scale`).
    let mut bias_corrected: Vec<usize> = Vec::new();
    let widen = bias::interval_scale(opt.bias_replicates);
    let exempt: Vec<usize> = steady_named.iter().map(|s| s.0).collect();
    // Whether the values now held are corrected ones (a drop refits them from the baseline).
    let mut corrected = false;
    if opt.bias_correction && rescued_by_replay.is_none() {
        // Each pass corrects the set and drops at most one effect, so this ends.
        for _ in 0..=kept.len() {
            if kept.is_empty() {
                break;
            }
            let Some(sim_runs) = bias::simulated_runs(&ship_cur, base, fit) else { break };
            let set: Vec<&Candidate> = kept.iter().map(|&i| &cands[i]).collect();
            let x0: Vec<Vec<f64>> = kept.iter().map(|&i| vals[i].clone()).collect();
            let Some(x_sim) = bias::refit_mean(&sim_runs, &noise_models, opt.bias_replicates, opt.seed, |runs| {
                let ests = estimates_of(runs)?;
                Some(analysis::lm_fit(&Problem { ests: &ests, prop, sigma }, base, &set, &x0, BIAS_LM_ITERATIONS).0)
            }) else {
                break;
            };
            ship_cur = base.clone();
            bias_report.clear();
            corrected = true;
            for (k, &i) in kept.iter().enumerate() {
                let fixed = bias::corrected(&vals[i], &x_sim[k], &cands[i].bounds());
                bias_report.push(json!({"effect": keys[i], "fitted": vals[i], "refitted_on_own_replays": x_sim[k], "replicates": opt.bias_replicates, "corrected": fixed}));
                vals[i] = fixed;
                cands[i].apply_in_place(&mut ship_cur, base, &vals[i]);
            }
            z_cur = pb.whitened(&ship_cur);
            let mut fitted = (vals, ship_cur, z_cur, jac_final);
            let dropped = drop_unclear(&from_base, block, &mut kept, &exempt, &mut fitted, 1, widen);
            (vals, ship_cur, z_cur, jac_final) = fitted;
            if dropped.is_empty() {
                bias_corrected.clone_from(&kept);
                break;
            }
            rejected_by_interval.extend(dropped);
            corrected = false;
        }
    }
    // The correction could not be made (a replay or a refit failed) on a set the rescue has not
    // judged: the rule on the values as fitted.
    if opt.bias_correction && !corrected && rescued_by_replay.is_none() && !kept.is_empty() {
        let mut fitted = (vals, ship_cur, z_cur, jac_final);
        rejected_by_interval.extend(interval_rule(&mut kept, &exempt, &mut fitted));
        (vals, ship_cur, z_cur, jac_final) = fitted;
    }

    // Output-error refinement of what was kept (see `output_error`): kept only if the replays
    // of the fit runs match better.
    let id_vals = vals.clone();
    let mut oe_report = Value::Null;
    if opt.output_error_iterations > 0 && !kept.is_empty() && rescued_by_replay.is_none() {
        let set: Vec<&Candidate> = kept.iter().map(|&i| &cands[i]).collect();
        let x0: Vec<Vec<f64>> = kept.iter().map(|&i| vals[i].clone()).collect();
        if let Some(r) = output_error::refine(base, &set, &x0, &replay_runs, opt.output_error_iterations) {
            let accepted = r.significant;
            if accepted {
                ship_cur = base.clone();
                for (k, &i) in kept.iter().enumerate() {
                    vals[i] = r.values[k].clone();
                    cands[i].apply_in_place(&mut ship_cur, base, &vals[i]);
                }
                z_cur = pb.whitened(&ship_cur);
                oe_half_widths = (0..set.iter().map(|c| c.params.len()).sum())
                    .map(|j| r.covariance.as_ref().map(|c| 1.96 * c[(j, j)].max(0.0).sqrt()))
                    .collect();
            }
            oe_report = json!({
                "channels": output_error::CHANNELS.iter().map(|q| q.key()).collect::<Vec<_>>(),
                "iterations": opt.output_error_iterations,
                "cost_before": r.cost_before,
                "cost_after": r.cost_after,
                "n_eff": r.n_eff,
                "accepted": accepted,
                "inverse_dynamics_values": kept.iter().map(|&i| json!({"effect": keys[i], "values": id_vals[i]})).collect::<Vec<_>>(),
            });
        }
    }

    // Output-error screen of the heel effects the inverse dynamics cannot resolve (see
    // `output_error::HEEL_EFFECTS`): each one not named is refitted on the replays from the ship
    // with what is named; the best one whose replay ΔBIC and inclusion pass the selection's
    // thresholds is named too. Its interval is the refinement's Gauss–Newton one on the
    // effective sample count (`Refinement::covariance_on_n_eff`).
    //
    // Not when the inverse dynamics leave the sway or yaw equation unexplained: the replays then
    // miss the turn, and so the heel it drives, and a heel effect would be fitted to that miss
    // (the protocol's out-of-library roll-rate yaw moment on the Otello, seed 2, had roll damping
    // × 2.66 named, with the yaw equation's whitened RMS at 1.66; in the cases with a real heel
    // effect nothing is left unexplained).
    let mut oe_named: Vec<(usize, f64)> = Vec::new();
    let mut screen_correction: Option<Value> = None;
    let mut screen_report = Vec::new();
    let thin = analysis::thinning(h, dt_grid);
    let screen_on = opt.output_error_screen_iterations > 0 && base.roll.is_some();
    let steering_gap = if screen_on {
        let rho = analysis::ar1(&z_cur, &starts);
        // The sway and yaw equations (CHANNELS: X, Y, N, K).
        [1, 2].into_iter().find(|&c| residual_gap(&channel_of(&z_cur, c), rho, thin).is_some()).map(|c| CHANNELS[c])
    } else {
        None
    };
    if screen_on && steering_gap.is_none() {
        let mut best: Option<(usize, output_error::Screened)> = None;
        for (i, c) in cands.iter().enumerate() {
            if !output_error::HEEL_EFFECTS.contains(&c.key.as_str()) || kept.contains(&i) {
                continue;
            }
            let Some(sc) = output_error::screen(
                &ship_cur,
                c,
                &replay_runs,
                opt.output_error_screen_iterations,
                opt.selection_resamples,
                opt.seed,
            ) else {
                continue;
            };
            screen_report.push(json!({
                "effect": c.key,
                "values": sc.refinement.values[0],
                "delta_bic": sc.refinement.delta_bic(),
                "inclusion": sc.inclusion,
                "cost_before": sc.refinement.cost_before,
                "cost_after": sc.refinement.cost_after,
                "n_eff": sc.refinement.n_eff,
            }));
            let passes = sc.refinement.delta_bic() > analysis::DELTA_BIC_MIN && sc.inclusion >= INCLUSION_MIN;
            if passes && best.as_ref().is_none_or(|(_, b)| sc.refinement.delta_bic() > b.refinement.delta_bic()) {
                best = Some((i, sc));
            }
        }
        if let Some((i, sc)) = best {
            let np = cands[i].params.len();
            let mut values = sc.refinement.values[0].clone();
            let cov = sc.refinement.covariance_on_n_eff();
            let mut half: Vec<Option<f64>> =
                (0..np).map(|j| cov.as_ref().map(|c| 1.96 * c[(j, j)].max(0.0).sqrt())).collect();
            // The screen's estimator is biased on noisy runs, as the inverse dynamics' is: on the
            // fitted ship's own replays with fresh noise, screened from the same ship, the
            // Aida's roll damping comes out 0.07 above the value it was replayed with (12 m/s
            // wind, seed 5, where × 1.10 was named on a ship without it), the Otello's × 1.3
            // 0.045–0.057 above. The correction of `bias` is applied to the value the screen
            // names, its interval widened for the replicates' mean, and the interval rule judges
            // the corrected value.
            let mut clear = true;
            if opt.bias_correction && opt.bias_replicates > 0 {
                let replayed = cands[i].apply(&ship_cur, &values);
                let iterations = opt.output_error_screen_iterations;
                let refitted = bias::simulated_runs(&replayed, base, fit).and_then(|sim| {
                    bias::refit_mean(&sim, &noise_models, opt.bias_replicates, opt.seed, |runs| {
                        let runs = floors_of(base, runs, h);
                        output_error::screen(&ship_cur, &cands[i], &runs, iterations, 0, opt.seed)
                            .map(|x| x.refinement.values)
                    })
                });
                if let Some(r) = refitted {
                    let fixed = bias::corrected(&values, &r[0], &cands[i].bounds());
                    half = half.iter().map(|w| w.map(|w| w * widen)).collect();
                    clear = (0..np).any(|j| {
                        let w = half[j].unwrap_or(0.0);
                        baseline_clearance(fixed[j], base_vals[i][j], -w, w) > 1.0
                    });
                    screen_correction = Some(json!({
                        "effect": keys[i], "screened": values, "refitted_on_own_replays": r[0],
                        "corrected": fixed, "replicates": opt.bias_replicates, "clear_of_baseline": clear,
                    }));
                    values = fixed;
                }
            }
            if clear {
                let widths_before: usize = kept.iter().map(|&k| cands[k].params.len()).sum();
                oe_half_widths.resize(widths_before, None);
                oe_half_widths.extend(half);
                vals[i] = values;
                cands[i].apply_in_place(&mut ship_cur, base, &vals[i]);
                z_cur = pb.whitened(&ship_cur);
                inclusion[i] = sc.inclusion;
                set_inclusion[i] = sc.inclusion;
                kept.push(i);
                oe_named.push((i, sc.refinement.delta_bic()));
            }
        }
    }

    // Confidence intervals: block bootstrap of the linearised fit at the solution.
    let offsets = analysis::interval_offsets(&jac_final, &z_cur, &starts, block, opt.seed, opt.ci_resamples);
    let mut named = Vec::new();
    let mut col = 0;
    for (rank, &i) in kept.iter().enumerate() {
        let c = &cands[i];
        let np = c.params.len();
        let mut lo_hi = Vec::new();
        let scale = if bias_corrected.contains(&i) { widen } else { 1.0 };
        for j in 0..np {
            let (to_lo, to_hi) = offsets.get(col + j).map_or((0.0, 0.0), |&(lo, hi)| (scale * lo, scale * hi));
            let (mut lo, mut hi) = (vals[i][j] + to_lo, vals[i][j] + to_hi);
            // After an output-error refinement the interval also covers the refinement's own
            // (autocorrelation-inflated) Gauss–Newton interval: the bootstrap saw only the
            // inverse-dynamics estimator.
            if let Some(Some(w)) = oe_half_widths.get(col + j) {
                lo = lo.min(vals[i][j] - w);
                hi = hi.max(vals[i][j] + w);
            }
            lo_hi.push((lo, hi));
        }
        col += np;
        let phys = c.physical(&vals[i]);
        // Intervals in physical units: map the corners (componentwise for wind and current).
        let mut ci = Map::new();
        if c.key == "wind" || c.key == "current" {
            let mut speeds = Vec::new();
            let mut dirs = Vec::new();
            for a in [lo_hi[0].0, lo_hi[0].1] {
                for b in [lo_hi[1].0, lo_hi[1].1] {
                    let p = c.physical(&[a, b]);
                    speeds.push(p[0].1);
                    dirs.push(p[1].1);
                }
            }
            let dir0 = phys[1].1;
            let dev: Vec<f64> = dirs.iter().map(|d| ((d - dir0 + 540.0).rem_euclid(360.0)) - 180.0).collect();
            ci.insert(
                phys[0].0.clone(),
                json!([
                    speeds.iter().copied().fold(f64::INFINITY, f64::min),
                    speeds.iter().copied().fold(0.0, f64::max)
                ]),
            );
            ci.insert(
                phys[1].0.clone(),
                json!([dir0 + dev.iter().copied().fold(0.0, f64::min), dir0 + dev.iter().copied().fold(0.0, f64::max)]),
            );
        } else {
            for (j, p) in c.params.iter().enumerate() {
                ci.insert(p.name.to_string(), json!([lo_hi[j].0, lo_hi[j].1]));
            }
        }
        let params: Map<String, Value> = phys.iter().map(|(n, v)| (n.clone(), json!(v))).collect();
        let set = analysis::confusion_set(i, &aud.cos, &keys);
        let sentence = format!(
            "{}: {}",
            c.key,
            phys.iter()
                .map(|(n, v)| {
                    let r = ci
                        .get(n)
                        .and_then(|x| x.as_array())
                        .map(|a| (a[0].as_f64().unwrap_or(0.0), a[1].as_f64().unwrap_or(0.0)));
                    match r {
                        Some((a, b)) => format!("{n} = {v:.4} (95 % {a:.4} … {b:.4})"),
                        None if c.held.iter().any(|(h, _)| h == n) => format!("{n} = {v:.4} (held)"),
                        None => format!("{n} = {v:.4}"),
                    }
                })
                .collect::<Vec<_>>()
                .join(", ")
        );
        let pos = sel.iter().position(|&s| s == i).unwrap_or(rank);
        let delta_bic = match oe_named.iter().chain(&steady_named).find(|(k, _)| *k == i) {
            Some((_, d)) => *d,
            None => dbic.get(pos).copied().unwrap_or(f64::NAN),
        };
        named.push(Named {
            effect: c.key.clone(),
            params,
            ci95: ci,
            inclusion: inclusion[i],
            set_inclusion: set_inclusion[i],
            delta_bic,
            separating_manoeuvre: separating_manoeuvre(&set),
            confusion_set: set,
            sentence,
            held: c.held.iter().map(|(n, _)| n.to_string()).collect(),
            values: vals[i].clone(),
        });
    }

    // What is left.
    let rho_after = analysis::ar1(&z_cur, &starts);
    let series = signature_series(&ests, base.l);
    // A residual can hold a direction the fitted set does not explain without a whitened RMS
    // above 1.2: the KVLCC2 model's out-of-library roll-rate yaw moment, which lives in the
    // manoeuvres' transients, left the yaw equation at 0.85. So each equation's residual is also
    // fitted with each simple signature as a term of that equation alone; a term that earns more
    // than the selection's ΔBIC threshold and takes at least [`SIGNATURE_SHARE_RATIO_MIN`] times
    // the share of the residual it takes on the fitted ship's own replays of the runs with fresh
    // noise of the runs' noise models (the bias replicates' noise streams; without replicates,
    // the noise-free replays) leaves an unexplained residual. The replicates are the reference
    // because the estimator leaves signatures of its own: the heel equation's residual follows
    // the estimated roll acceleration (ΔBIC 60–100 in every protocol case, the noise of ṗ, a
    // second derivative of the heel, with the roll inertia), by 1.1–1.3 times its share on the
    // replicates, and that is no evidence of a missing effect. Neither residual has the smoother
    // offset taken off: both hold the smoother's own residual, each of its own motion.
    let data_terms = signature_terms(&series, &z_cur, &starts);
    // The same replicates give each equation's gap statistics where nothing is missing (see
    // [`residual_gap_beyond`]), appended to its terms. Judged by the absolute thresholds alone,
    // 46 of the protocol's 210 effect runs listed an equation left without a term where the truth
    // was named and fitted; against the replicates, 37 (nineteenth session). Most of those left
    // are the KVLCC2 model's heel equation at 1.20–1.31 where its replicates give 1.00–1.02: the
    // data's noise against the noise model estimated from them, which no replay can reproduce.
    let n_terms = 2 * series.len();
    let null_terms = bias::simulated_runs(&ship_cur, base, fit).and_then(|runs| {
        bias::refit_mean(&runs, &noise_models, opt.bias_replicates, opt.seed, |runs| {
            let e = estimates_of(runs)?;
            let p = Problem { ests: &e, prop, sigma };
            let z = p.whitened(&ship_cur);
            let mut t = signature_terms(&signature_series(&e, base.l), &z, &p.run_starts());
            for (c, terms) in t.iter_mut().enumerate() {
                terms.extend(GapReference::statistics(&channel_of(&z, c), thin));
            }
            Some(t)
        })
    });
    let gap_reference: Option<Vec<GapReference>> = null_terms.as_ref().map(|null| {
        null.iter().map(|t| GapReference::from_mean_statistics([t[n_terms], t[n_terms + 1], t[n_terms + 2]])).collect()
    });
    let mut unexplained = Vec::new();
    let mut residual_rms = Vec::new();
    for c in 0..4 {
        let (before, after) = (channel_of(&z_base, c), channel_of(&z_cur, c));
        residual_rms.push(
            json!({"channel": CHANNELS[c], "whitened_rms_before": rms(&before), "whitened_rms_after": rms(&after)}),
        );
        let reference = gap_reference.as_ref().map(|r| &r[c]);
        let gap = residual_gap_beyond(&after, rho_after, thin, reference);
        // The signature whose term earns the most beyond the replicates' (none without them).
        let term = null_terms.as_ref().and_then(|null| {
            (0..series.len())
                .map(|k| (k, data_terms[c][2 * k], data_terms[c][2 * k + 1], null[c][2 * k + 1]))
                .filter(|&(_, d, share, share_null)| {
                    d > analysis::DELTA_BIC_MIN && share > SIGNATURE_SHARE_RATIO_MIN * share_null
                })
                .max_by(|a, b| (a.2 - a.3).total_cmp(&(b.2 - b.3)))
        });
        if gap.is_some() || term.is_some() {
            let (wr, mean, lb, by) = match gap {
                Some((ResidualGap { whitened_rms, mean, ljung_box, .. }, by)) => (whitened_rms, mean, ljung_box, by),
                None => (rms(&after), after.iter().sum::<f64>() / after.len().max(1) as f64, None, Vec::new()),
            };
            let (sig, cs) = signature(&series, &z_cur, c);
            let mut windows = Vec::new();
            for (k, (m, e)) in fit.iter().zip(&ests).enumerate() {
                let (s, n) = starts[k];
                for g in gaps(base, &run_name(m), e, &z_cur[s * 4..(s + n) * 4], rho_after) {
                    if g["channel"] == CHANNELS[c] {
                        windows.push(json!({"run": g["run"], "windows": g["windows"]}));
                    }
                }
            }
            unexplained.push(json!({
                "channel": CHANNELS[c],
                "whitened_rms": wr,
                "mean": mean,
                "ljung_box_q": lb.map(|(q, _)| q),
                "ljung_box_p": lb.map(|(_, p)| p),
                "gap_by": by,
                "on_own_replays": reference.map(|r| json!({
                    "whitened_rms": r.whitened_rms, "mean": r.mean, "ljung_box_q": r.ljung_box_q,
                })),
                "signature": signature_text(&sig, cs),
                "follows": sig,
                "follows_cos": cs,
                "term": term.map(|(k, d, share, share_null)| json!({
                    "signature": series[k].0, "delta_bic": d, "share": share, "share_on_own_replays": share_null,
                    "reading": term_reading(CHANNELS[c], series[k].0),
                })),
                "windows": windows,
            }));
        }
    }

    // Steering screen, report only (see `output_error::steering_screen`): where the sway or yaw
    // equation is left unexplained, what each steering effect alone would take to make the
    // replays steer like the runs, and how much evidence the runs hold for the best of them.
    let holdout_runs = std::cell::OnceCell::new();
    let holdout_runs = || holdout_runs.get_or_init(|| floors_of(base, holdout, h));
    let steering_equation = unexplained.iter().filter_map(|u| u["channel"].as_str()).find(|c| ["Y", "N"].contains(c));
    let steering_report = match steering_equation {
        Some(eq) if opt.resimulate && opt.steering_screen_iterations > 0 => steering_screen_report(
            &ship_cur,
            &cands,
            &kept,
            eq,
            &replay_runs,
            holdout_runs(),
            opt.steering_screen_iterations,
        ),
        _ => Value::Null,
    };

    // The improved ship as a file.
    let mut overrides: Vec<(String, String)> = Vec::new();
    for n in &named {
        let c = cands.iter().find(|c| c.key == n.effect).expect("named from the library");
        overrides.extend(c.overrides(&n.values));
    }
    let base_text = toml::to_string(&base.file).map_err(|e| format!("cannot serialise the ship: {e}"))?;
    Ship::from_toml(&base.name, &base_text, &overrides)
        .map_err(|e| format!("the improved ship does not validate: {e}"))?;
    // The improved ship for the re-simulation: the fitted values exactly (the file round-trip
    // may clamp, e.g. a steering delay at 0).
    let improved = ship_cur.clone();

    let mut report = Map::new();
    report.insert("ship".into(), json!(base.name));
    report.insert("runs".into(), json!(fit.iter().map(run_name).collect::<Vec<_>>()));
    report.insert("holdout_runs".into(), json!(holdout.iter().map(run_name).collect::<Vec<_>>()));
    report.insert(
        "estimation".into(),
        json!({
            "smoother": "local cubic regression, tricube kernel",
            "half_width_s": h,
            "grid_step_s": dt_grid,
            "samples": pb.samples(),
            "residual_units": "accelerations u̇ [m/s²], v̇ [m/s²], ṙ [rad/s²], ṗ [rad/s²] (labelled X, Y, N, K)",
            "noise_sigma": CHANNELS.iter().zip(sigma).map(|(c, s)| (c.to_string(), json!(s))).collect::<Map<_, _>>(),
            "raw_noise_floor": fit.iter().zip(&floors).map(|(m, f)| json!({"run": run_name(m), "x_m": f[0], "y_m": f[1], "heading_deg": f[2].to_degrees(), "roll_deg": f[3].to_degrees(), "rudder_deg": f[4].to_degrees(), "rpm": f[5] * 60.0})).collect::<Vec<_>>(),
            "ar1_baseline": rho_base,
            "ar1_after": rho_after,
            "n_eff_baseline": analysis::n_eff(pb.samples() * 4, rho_base),
        }),
    );
    report.insert("library".into(), json!(keys));
    report.insert(
        "left_out".into(),
        json!(left_out.iter().map(|(k, r)| json!({"effect": k, "reason": r})).collect::<Vec<_>>()),
    );
    report.insert("gaps".into(), json!(gap_list));
    report.insert("audit".into(), serde_json::to_value(&aud).unwrap_or(Value::Null));
    report.insert("held_parameters".into(), json!(held_report));
    report.insert(
        "first_step_delta_bic".into(),
        json!(
            keys.iter()
                .zip(&first_bic)
                .filter(|(_, b)| b.is_finite())
                .map(|(k, b)| json!({"effect": k, "delta_bic": b}))
                .collect::<Vec<_>>()
        ),
    );
    report.insert(
        "selected".into(),
        json!(
            sel.iter()
                .zip(dbic.iter().zip(&sel_change))
                .map(|(&i, (d, change))| {
                    let change: Map<String, Value> =
                        CHANNELS.iter().zip(change).map(|(c, v)| (c.to_string(), json!(v))).collect();
                    json!({"effect": keys[i], "delta_bic": d, "inclusion": inclusion[i], "set_inclusion": set_inclusion[i], "channel_rss_change": change})
                })
                .collect::<Vec<_>>()
        ),
    );
    report.insert("inertia_rival".into(), inertia_rival.clone().unwrap_or(Value::Null));
    // Whether the selection judged the residual less the smoother's own (false when it is off,
    // or when a replay failed or gave another grid than the run's).
    report.insert("smoother_offset".into(), json!(!offset.is_empty()));
    report.insert("rejected_at_bound".into(), json!(rejected_at_bound));
    report.insert("at_bound_fits".into(), json!(at_bound_fits));
    report.insert("rejected_by_interval".into(), json!(rejected_by_interval));
    report.insert(
        "replay_guard".into(),
        json!({"replay_steering_cost": kept_steering_cost, "limit": REPLAY_STEERING_COST_MAX}),
    );
    report.insert(
        "rejected_by_replay".into(),
        json!(
            rejected_by_replay
                .iter()
                .map(|(k, c)| json!({"effect": k, "replay_steering_cost": c, "limit": REPLAY_STEERING_COST_MAX}))
                .collect::<Vec<_>>()
        ),
    );
    report.insert("output_error".into(), oe_report);
    report.insert("bias_correction".into(), json!(bias_report));
    report.insert("steady_bias_look".into(), steady_report);
    report.insert(
        "output_error_screen".into(),
        json!({
            "effects": screen_report,
            "named": oe_named.iter().map(|(i, _)| keys[*i].clone()).collect::<Vec<_>>(),
            "bias_correction": screen_correction,
            "skipped_for_unexplained": steering_gap,
        }),
    );
    report.insert("steering_screen".into(), steering_report);
    if let Some((before, after)) = rescued_by_replay {
        report.insert(
            "refitted_by_replay".into(),
            json!({"effects": kept.iter().map(|&i| keys[i].clone()).collect::<Vec<_>>(), "replay_steering_cost_before": before, "replay_steering_cost_after": after}),
        );
    }
    report.insert(
        "rejected_by_stability".into(),
        json!(rejected.iter().map(|(k, p)| json!({"effect": k, "inclusion": p})).collect::<Vec<_>>()),
    );
    report.insert(
        "inclusion".into(),
        json!(
            keys.iter()
                .zip(&inclusion)
                .filter(|(_, p)| **p > 0.0)
                .map(|(k, p)| (k.clone(), json!(p)))
                .collect::<Map<_, _>>()
        ),
    );
    report.insert("named".into(), serde_json::to_value(&named).unwrap_or(Value::Null));
    report.insert("channel_consistency".into(), serde_json::to_value(&consistency_checks).unwrap_or(Value::Null));
    report.insert(
        "rejected_by_consistency".into(),
        json!(
            rejected_by_consistency
                .iter()
                .map(|c| json!({"effect": c.effect, "chi2": c.chi2, "dof": c.dof, "limit_per_dof": consistency::CHI2_PER_DOF_MAX}))
                .collect::<Vec<_>>()
        ),
    );
    report.insert("unexplained".into(), json!(unexplained));
    report.insert("residual".into(), json!(residual_rms));
    report.insert(
        "budgets".into(),
        json!({"seed": opt.seed, "max_effects": opt.max_effects, "selection_resamples": opt.selection_resamples, "ci_resamples": opt.ci_resamples, "lm_iterations": opt.lm_iterations, "output_error_iterations": opt.output_error_iterations, "output_error_screen_iterations": opt.output_error_screen_iterations, "steering_screen_iterations": opt.steering_screen_iterations, "noise_replicates": opt.noise_replicates, "block_samples": block}),
    );
    if opt.resimulate {
        let fit_part = resimulate(base, &improved, &replay_runs);
        for (k, v) in fit_part {
            report.insert(k, v);
        }
        let hold_part = resimulate(base, &improved, holdout_runs());
        report.insert("holdout".into(), Value::Object(hold_part));
    }
    let explained = kept
        .iter()
        .map(|&i| {
            let mut v = vec![0.0; z_base.len()];
            for (j, col) in g0[i].iter().enumerate() {
                let d = vals[i][j] - base_vals[i][j];
                for (a, g) in v.iter_mut().zip(col) {
                    *a += g * d;
                }
            }
            (keys[i].clone(), v)
        })
        .collect();
    let grid_t = ests.iter().map(|e| e.t.clone()).collect();
    Ok(Discovery {
        report: Value::Object(report),
        named,
        improved,
        overrides,
        rejected,
        at_bound: at_bound_fits,
        grid_t,
        z_base,
        explained,
    })
}

/// A signature's term leaves an unexplained residual only if it takes this many times the share
/// of the residual's sum of squares it takes on the fitted ship's own noisy replays.
const SIGNATURE_SHARE_RATIO_MIN: f64 = 2.0;

/// Below this |cos| with the closest of the simple signatures a residual follows none of them.
const SIGNATURE_COS_MIN: f64 = 0.5;

/// What a residual left unexplained looks like: the simple signature it follows, or none when
/// even the closest is nearly orthogonal to it ("follows roll acceleration ṗ (|cos| 0.03)" said
/// nothing).
fn signature_text(sig: &str, cos: f64) -> String {
    if cos >= SIGNATURE_COS_MIN {
        format!("follows {sig} (|cos| {cos:.2})")
    } else {
        format!("follows no simple signature (closest {sig}, |cos| {cos:.2})")
    }
}

/// Whether two measured runs are the same record (the same samples of time, track, heading and
/// rudder), whatever their files are called.
fn same_record(a: &Measured, b: &Measured) -> bool {
    let (x, y) = (&a.traces, &b.traces);
    x.t == y.t && x.x == y.x && x.y == y.y && x.psi == y.psi && x.delta == y.delta
}

/// The interval rule (not in DISCOVERY.md): an effect in `kept` whose 95 % interval holds its
/// baseline value in every parameter is dropped and the rest refitted (`fitted`: the values of
/// every candidate, the fitted ship, its whitened residual and Jacobian, as [`FromBase::refit`]
/// returns them). The selection saw it, but the data do not tell its size from no change (on
/// the KVLCC2 model's N'_v × 1.3, an N'_rrr × 0.81 with the interval 0.45 … 1.31 next to a split
/// N'_v + N'_r). One at a time, the least clear first, because a confusable partner left in the
/// fit widens the other's interval. The intervals are those the report gives
/// ([`analysis::interval_offsets`], each offset × `interval_scale`); `exempt` effects are not
/// judged; at most `max_drops` are dropped. Returns what was dropped, for the report.
fn drop_unclear(
    from_base: &FromBase,
    block: usize,
    kept: &mut Vec<usize>,
    exempt: &[usize],
    fitted: &mut Fitted,
    max_drops: usize,
    interval_scale: f64,
) -> Vec<Value> {
    let FromBase { pb, cands, base_vals, opt, .. } = *from_base;
    let starts = pb.run_starts();
    let mut dropped = Vec::new();
    while !kept.is_empty() && dropped.len() < max_drops {
        let (vals, _, z, jac) = &*fitted;
        let offsets: Vec<(f64, f64)> = analysis::interval_offsets(jac, z, &starts, block, opt.seed, opt.ci_resamples)
            .into_iter()
            .map(|(lo, hi)| (interval_scale * lo, interval_scale * hi))
            .collect();
        let widths: Vec<usize> = kept.iter().map(|&i| cands[i].params.len()).collect();
        if offsets.len() != widths.iter().sum::<usize>() {
            break;
        }
        let first_column = |k: usize| widths[..k].iter().sum::<usize>();
        let clearance = |k: usize| {
            let i = kept[k];
            let cols = &offsets[first_column(k)..first_column(k) + widths[k]];
            cols.iter()
                .enumerate()
                .map(|(j, &(to_lo, to_hi))| baseline_clearance(vals[i][j], base_vals[i][j], to_lo, to_hi))
                .fold(0.0, f64::max)
        };
        let unclear = (0..kept.len())
            .filter(|&k| !exempt.contains(&kept[k]))
            .map(|k| (k, clearance(k)))
            .filter(|(_, c)| *c <= 1.0)
            .min_by(|a, b| a.1.total_cmp(&b.1));
        let Some((k, _)) = unclear else { break };
        let (i, c0) = (kept[k], first_column(k));
        let named = |x: &[f64]| -> Map<String, Value> {
            cands[i].params.iter().zip(x).map(|(p, v)| (p.name.to_string(), json!(v))).collect()
        };
        let ci: Map<String, Value> = cands[i]
            .params
            .iter()
            .zip(vals[i].iter().zip(&offsets[c0..]))
            .map(|(p, (v, (lo, hi)))| (p.name.to_string(), json!([v + lo, v + hi])))
            .collect();
        dropped.push(
            json!({"effect": cands[i].key, "values": named(&vals[i]), "baseline": named(&base_vals[i]), "ci95": ci}),
        );
        kept.remove(k);
        *fitted = from_base.refit(kept);
    }
    dropped
}

/// How clearly a fitted value θ̂ is away from its baseline θ₀, given its 95 % interval
/// θ̂ + `to_lo` … θ̂ + `to_hi`: |θ̂ − θ₀| over the interval's half on θ₀'s side. Above 1 the
/// interval excludes θ₀.
fn baseline_clearance(value: f64, baseline: f64, to_lo: f64, to_hi: f64) -> f64 {
    let half = if baseline < value { -to_lo } else { to_hi };
    if half > 0.0 { (value - baseline).abs() / half } else { f64::INFINITY }
}

/// A fit of the library's effects: the values of every candidate, the fitted ship, its whitened
/// residual and the Jacobian columns at the fit.
type Fitted = (Vec<Vec<f64>>, Ship, Vec<f64>, Vec<Vec<f64>>);

/// What a refit from the baseline needs: the inverse-dynamics problem, the baseline ship, the
/// library with its baseline values, the baseline's residual, and the options.
struct FromBase<'a> {
    pb: &'a Problem<'a>,
    base: &'a Ship,
    cands: &'a [Candidate],
    base_vals: &'a [Vec<f64>],
    z_base: &'a [f64],
    opt: &'a Options,
}

impl FromBase<'_> {
    /// The effects `kept` fitted anew from their baseline values by the inverse dynamics (the
    /// baseline's values for the others; no Jacobian, and `z_base`, when nothing is kept).
    fn refit(&self, kept: &[usize]) -> Fitted {
        let mut vals = self.base_vals.to_vec();
        let mut ship = self.base.clone();
        if kept.is_empty() {
            return (vals, ship, self.z_base.to_vec(), Vec::new());
        }
        let set: Vec<&Candidate> = kept.iter().map(|&i| &self.cands[i]).collect();
        let x0: Vec<Vec<f64>> = kept.iter().map(|&i| self.base_vals[i].clone()).collect();
        let (x, z, j) = analysis::lm_fit(self.pb, self.base, &set, &x0, self.opt.lm_iterations);
        for (k, &i) in kept.iter().enumerate() {
            vals[i] = x[k].clone();
            self.cands[i].apply_in_place(&mut ship, self.base, &vals[i]);
        }
        (vals, ship, z, j)
    }
}

/// Noisy replicates the estimator's bias is measured on by default (see [`bias`]): a count, so
/// that the result never depends on the machine; the correction's own noise is then a third of
/// the estimate's spread (1/√8).
pub const BIAS_REPLICATES: usize = 8;

/// Levenberg–Marquardt iterations of each bias replicate's refit: it starts at the fitted
/// values, which the estimator's bias moves by a few per cent, so a few iterations converge.
pub const BIAS_LM_ITERATIONS: usize = 5;

/// The largest [`replay_steering_cost`] a named set may have: twice the baseline's mean square
/// (about 40 % more RMS) — a choice, not from DISCOVERY.md. Not less: an open-loop replay of a noisy run wanders with the rudder
/// noise, so even the right effect at the right size moves the cost by ±50 % when the effect is
/// small (the protocol's 5 m/s wind on the Otello: 1.2 to 1.5) — the guard can only catch a set
/// that clearly steers worse (on the MARIN runs, Y'_r × 0.36 from the inverse dynamics: 5.1).
pub const REPLAY_STEERING_COST_MAX: f64 = 2.0;

/// Levenberg–Marquardt iterations of the output-error refit the replay guard tries before it
/// drops an effect.
pub const REPLAY_RESCUE_ITERATIONS: usize = 6;

/// Heading and yaw-rate RMS of `ship`'s replays of `runs` (trimmed as in [`resimulate`]), per
/// run; `None` if a replay cannot be set up. A replay that ends early (a ship that runs away,
/// as the measured one may have done) counts over the part it ran.
fn steering_rms(ship: &Ship, runs: &[(Measured, [f64; 7])]) -> Option<Vec<[f64; 2]>> {
    runs.iter()
        .map(|(m, fl)| {
            let c = compare(ship, &estimate::trimmed(m, fl[6])).ok()?;
            let rms = |key: &str| c.channels.iter().find(|ch| ch.channel.key() == key).map(|ch| ch.rms);
            Some([rms("heading")?, rms("yaw_rate")?])
        })
        .collect()
}

/// The steering screen's report: each steering candidate not named
/// ([`output_error::is_steering_effect`]) refitted alone on the fit runs' replays from `ship` (the
/// baseline with what is named), ranked by replay ΔBIC, and the best one's replays of the
/// held-out runs beside `ship`'s. `equation` is the one left unexplained.
fn steering_screen_report(
    ship: &Ship,
    cands: &[Candidate],
    kept: &[usize],
    equation: &str,
    fit_runs: &[(Measured, [f64; 7])],
    holdout_runs: &[(Measured, [f64; 7])],
    iterations: usize,
) -> Value {
    let picked: Vec<&Candidate> = cands
        .iter()
        .enumerate()
        .filter(|(i, c)| !kept.contains(i) && output_error::is_steering_effect(&c.key))
        .map(|(_, c)| c)
        .collect();
    let fits = output_error::steering_screen(ship, &picked, fit_runs, iterations);
    let mut rows: Vec<(&Candidate, output_error::Refinement)> =
        picked.into_iter().zip(fits).filter_map(|(c, r)| r.map(|r| (c, r))).collect();
    // Stable: equal ΔBICs keep the library's order.
    rows.sort_by(|a, b| b.1.delta_bic().total_cmp(&a.1.delta_bic()));
    let params = |c: &Candidate, r: &output_error::Refinement| -> Map<String, Value> {
        c.physical(&r.values[0]).into_iter().map(|(k, v)| (k, json!(v))).collect()
    };
    let row = |c: &Candidate, r: &output_error::Refinement| -> Map<String, Value> {
        let mut m = Map::new();
        m.insert("effect".into(), json!(c.key));
        m.insert("params".into(), Value::Object(params(c, r)));
        m.insert("delta_bic".into(), json!(r.delta_bic()));
        m.insert("cost_ratio".into(), json!(r.cost_after / r.cost_before));
        m.insert("n_eff".into(), json!(r.n_eff));
        m
    };
    let effects: Vec<Value> = rows.iter().map(|(c, r)| Value::Object(row(c, r))).collect();
    let best = rows.first().filter(|(_, r)| r.cost_after < r.cost_before).map(|(c, r)| {
        let with = analysis::ship_with(ship, &[*c], &r.values);
        let holdout: Vec<Value> = match (steering_rms(ship, holdout_runs), steering_rms(&with, holdout_runs)) {
            (Some(before), Some(after)) => holdout_runs
                .iter()
                .zip(before.iter().zip(&after))
                .map(|((m, _), (b, a))| json!({"run": m.file, "heading_deg": [b[0], a[0]], "yaw_rate_degps": [b[1], a[1]]}))
                .collect(),
            _ => Vec::new(),
        };
        let mut b = row(c, r);
        b.insert("holdout".into(), json!(holdout));
        Value::Object(b)
    });
    // Two the replays barely tell apart (ΔBIC within 2, "not worth more than a bare mention",
    // Kass & Raftery 1995): the manoeuvre that would.
    let rival = match rows.as_slice() {
        [(a, ra), (b, rb), ..] if ra.delta_bic() - rb.delta_bic() < 2.0 => {
            separating_manoeuvre(&[a.key.clone(), b.key.clone()])
                .map(|m| json!({"effects": [a.key, b.key], "separating_manoeuvre": m}))
        }
        _ => None,
    };
    json!({
        "for_unexplained": equation,
        "close_rival": rival,
        "channels": output_error::STEERING_CHANNELS.iter().map(|q| q.key()).collect::<Vec<_>>(),
        "names": false,
        "effects": effects,
        "best": best,
    })
}

/// How much worse a ship steers than the baseline in replays: the geometric mean over runs and
/// the two channels (heading, yaw rate) of (RMS / baseline RMS)², 1 for the baseline itself.
/// Each run and channel weighs alike whatever its units and size, and a ratio and its inverse
/// cancel: an open-loop zig-zag replay is so sensitive to the rudder noise that the truth's own
/// replay of one run can stray 2.8 times as far as the baseline's (the protocol's KVLCC2 with a
/// 2 s steering delay, seed 1, 10°/10° to starboard) while it is closer on all the others, and
/// an arithmetic mean would let that one run decide.
pub fn replay_steering_cost(base: &[[f64; 2]], ship: &[[f64; 2]]) -> f64 {
    let logs: Vec<f64> = base
        .iter()
        .zip(ship)
        .flat_map(|(b, s)| (0..2).map(move |k| if b[k] > 0.0 { 2.0 * (s[k] / b[k]).ln() } else { 0.0 }))
        .collect();
    (logs.iter().sum::<f64>() / logs.len().max(1) as f64).exp()
}

/// The runs as the replays see them (velocities and rates smoothed, see
/// [`estimate::smoothed_measured`]) and the noise floors of the compared channels (deg, deg/s,
/// deg, deg, kn, m): raw − smoothed for the measured heading, heel and track; for the estimated
/// rate, drift and speed the spread of the estimate when the floor is added once more.
fn floors_of(ship: &Ship, runs: &[Measured], h: f64) -> Vec<(Measured, [f64; 7])> {
    runs.iter()
        .map(|m| {
            let e = estimate(ship, m, h);
            let sf = &e.smooth_full;
            let tr = &m.traces;
            let n = tr.len();
            let mut noisy = m.clone();
            let shift = n / 3;
            for i in 0..n {
                let j = (i + shift) % n;
                noisy.traces.x[i] += tr.x[j] - sf.x[j];
                noisy.traces.y[i] += tr.y[j] - sf.y[j];
                noisy.traces.psi[i] += tr.psi[j] - sf.psi[j];
            }
            let e2 = estimate(ship, &noisy, h);
            let s2 = &e2.smooth_full;
            let d = |f: &dyn Fn(usize) -> f64| rms(&(0..n).map(f).collect::<Vec<_>>());
            let floors = [
                d(&|i| (tr.psi[i] - sf.psi[i]).to_degrees()),
                d(&|i| (s2.r[i] - sf.r[i]).to_degrees()),
                d(&|i| (s2.beta[i] - sf.beta[i]).to_degrees()),
                d(&|i| (tr.phi[i] - sf.phi[i]).to_degrees()),
                d(&|i| crate::units::mps_to_kn(s2.speed[i] - sf.speed[i])),
                d(&|i| (tr.x[i] - sf.x[i]).hypot(tr.y[i] - sf.y[i])),
                h,
            ];
            (estimate::smoothed_measured(m, &e), floors)
        })
        .collect()
}

/// The RMS per run and channel of the replays of `runs` by `ship`, set up as [`discover`] sets
/// up its own (the same smoothing, start and channels as `rms_after`). The test protocol
/// replays with the truth: the floor an open-loop replay of these noisy runs can reach, which
/// holds the input noise (rudder, rpm) and the initial-state error besides the output noise.
pub fn replay_rms(base: &Ship, ship: &Ship, runs: &[Measured], opt: &Options) -> Result<Value, String> {
    let first = runs.first().ok_or("no runs")?;
    let u0 = estimate::typical_speed(first).max(0.05);
    let h = opt.half_width_s.unwrap_or_else(|| estimate::default_half_width(base, u0));
    let mut r = resimulate(base, ship, &floors_of(base, runs, h));
    Ok(r.remove("rms_after").unwrap_or(Value::Null))
}

/// Replays every run with the baseline and the improved ship: RMS before/after, the noise
/// floor, the gap closed, and the measures (data, baseline, improved).
pub fn resimulate(base: &Ship, improved: &Ship, runs: &[(Measured, [f64; 7])]) -> Map<String, Value> {
    let mut before = Map::new();
    let mut after = Map::new();
    let mut noise = Map::new();
    let mut closed = Map::new();
    let mut measures = Map::new();
    let mut errors = Vec::new();
    for (m, fl) in runs {
        let name = m.file.clone();
        // RMS from the replay started one half-width in (an interior state estimate; the one
        // at the first sample is one-sided and an unstable ship amplifies its error); the
        // measures from the whole run (they need the first execute).
        let h = fl[6];
        let mt = estimate::trimmed(m, h);
        let (cb, ci): (Result<Comparison, String>, Result<Comparison, String>) =
            (compare(base, &mt), compare(improved, &mt));
        let (wb, wi) = (compare(base, m), compare(improved, m));
        match (cb, ci) {
            (Ok(b), Ok(i)) => {
                let (mut rb, mut ra, mut rn, mut rg) = (Map::new(), Map::new(), Map::new(), Map::new());
                for (k, (sb, si)) in b.channels.iter().zip(&i.channels).enumerate() {
                    let key = format!("{}_{}", sb.channel.key(), sb.unit.replace('/', "p"));
                    rb.insert(key.clone(), json!(sb.rms));
                    ra.insert(key.clone(), json!(si.rms));
                    rn.insert(key.clone(), json!(fl[k]));
                    rg.insert(key, if sb.rms > 0.0 { json!(1.0 - si.rms / sb.rms) } else { Value::Null });
                }
                before.insert(name.clone(), Value::Object(rb));
                after.insert(name.clone(), Value::Object(ra));
                noise.insert(name.clone(), Value::Object(rn));
                closed.insert(name.clone(), Value::Object(rg));
                let (bm, im) = (
                    wb.as_ref().map(|c| c.measures.clone()).unwrap_or_default(),
                    wi.as_ref().map(|c| c.measures.clone()).unwrap_or_default(),
                );
                let ms: Vec<Value> = bm
                    .iter()
                    .map(|p| {
                        let imp = im.iter().find(|q| q.measure == p.measure).and_then(|q| q.simulated);
                        json!({"measure": p.measure, "unit": p.unit, "data": p.measured, "baseline": p.simulated, "improved": imp})
                    })
                    .collect();
                measures.insert(name, json!(ms));
                if b.replay.end_reason != "duration" || i.replay.end_reason != "duration" {
                    errors.push(json!({"run": m.file, "baseline_end": b.replay.end_reason, "improved_end": i.replay.end_reason}));
                }
            }
            (b, i) => errors.push(json!({"run": m.file, "baseline": b.err(), "improved": i.err()})),
        }
    }
    // Replay validation (DISCOVERY.md step 8): did heading or yaw-rate RMS grow anywhere?
    let mut grew = Vec::new();
    for (run, ch) in &before {
        for k in ["heading_deg", "yaw_rate_degps"] {
            if let (Some(b), Some(a)) = (ch[k].as_f64(), after.get(run).and_then(|x| x[k].as_f64()))
                && a > b
            {
                grew.push(json!({"run": run, "channel": k, "rms_before": b, "rms_after": a}));
            }
        }
    }
    let mut out = Map::new();
    out.insert("replay_validation".into(), json!({"heading_or_yaw_rate_rms_grew": !grew.is_empty(), "where": grew}));
    out.insert("rms_before".into(), Value::Object(before));
    out.insert("rms_after".into(), Value::Object(after));
    out.insert("noise_rms".into(), Value::Object(noise));
    out.insert("gap_closed".into(), Value::Object(closed));
    out.insert("measures".into(), Value::Object(measures));
    if !errors.is_empty() {
        out.insert("replay_notes".into(), json!(errors));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A channel is a gap only where it holds more than the estimator leaves on the fitted ship's
    /// own replays: white noise at 1.3 is a gap against a reference of 1.0, not against one of
    /// 1.15; a mean of 0.3 is one against a reference mean of 0, not against one of 0.3.
    #[test]
    fn a_gap_must_exceed_what_the_estimator_leaves_on_its_own_replays() {
        let mut rng = Rng::new(7);
        let white: Vec<f64> = (0..4000).map(|_| rng.normal()).collect();
        let reference = |whitened_rms: f64, mean: f64| GapReference { whitened_rms, mean, ljung_box_q: 10.0 };
        let loud: Vec<f64> = white.iter().map(|x| 1.3 * x).collect();
        let (_, by) = residual_gap_beyond(&loud, 0.0, 1, None).expect("a gap by the absolute rule");
        assert_eq!(by, ["whitened RMS"]);
        assert!(residual_gap_beyond(&loud, 0.0, 1, Some(&reference(1.0, 0.0))).is_some());
        assert!(residual_gap_beyond(&loud, 0.0, 1, Some(&reference(1.15, 0.0))).is_none());
        let biased: Vec<f64> = white.iter().map(|x| x + 0.3).collect();
        let (_, by) = residual_gap_beyond(&biased, 0.0, 1, Some(&reference(1.0, 0.0))).expect("a biased channel");
        assert_eq!(by, ["mean"]);
        assert!(residual_gap_beyond(&biased, 0.0, 1, Some(&reference(1.0, 0.3))).is_none());
        assert!(residual_gap_beyond(&white, 0.0, 1, None).is_none(), "white unit noise is no gap");
    }

    #[test]
    fn a_baseline_value_inside_the_interval_is_not_cleared() {
        // θ̂ = 0.8 with the interval 0.45 … 1.30: the baseline 1 lies inside, 0.4 of the way to 1.30.
        let c = baseline_clearance(0.8, 1.0, -0.35, 0.5);
        assert!((c - 0.4).abs() < 1e-12 && c <= 1.0, "{c}");
        // The same interval about 1.16 (1.11 … 1.20) excludes 1: cleared on the low side.
        let c = baseline_clearance(1.16, 1.0, -0.05, 0.04);
        assert!((c - 3.2).abs() < 1e-12, "{c}");
        // An additive effect at 0 (its baseline): never cleared; a degenerate interval always is.
        assert_eq!(baseline_clearance(0.0, 0.0, -0.1, 0.1), 0.0);
        assert_eq!(baseline_clearance(0.3, 0.0, 0.0, 0.0), f64::INFINITY);
    }

    /// A signature put into one equation's residual is found there, as a share of the pooled sum
    /// of squares; noise and the other equations give it nothing.
    #[test]
    fn a_signature_term_is_found_in_its_own_equation_only() {
        let n = 2000;
        let mut rng = Rng::stream(7, 0);
        let wave: Vec<f64> = (0..n).map(|i| (i as f64 * 0.05).sin()).collect();
        let series = [("wave", wave.clone()), ("constant", vec![1.0; n])];
        // Unit white noise in all four equations, plus 0.5 × the wave in the yaw equation.
        let mut z: Vec<f64> = (0..4 * n).map(|_| rng.normal()).collect();
        for (i, w) in wave.iter().enumerate() {
            z[i * 4 + 2] += 0.5 * w;
        }
        let starts = [(0, n)];
        let yaw = signature_delta_bics(&series, &z, 2, &starts);
        // The wave's mean square is 1/2: 0.125 of the 4.125 per sample the four equations hold.
        assert!(yaw[0] > 100.0 && (yaw[1] - 0.125 / 4.125).abs() < 0.005, "{yaw:?}");
        // A constant, and the wave in the sway equation, explain only noise: below the threshold.
        let sway = signature_delta_bics(&series, &z, 1, &starts);
        for d in [yaw[2], sway[0], sway[2]] {
            assert!(d < analysis::DELTA_BIC_MIN, "{yaw:?} {sway:?}");
        }
    }

    #[test]
    fn replay_steering_cost_weighs_runs_and_channels_alike() {
        let base = [[2.0, 0.05], [8.0, 0.2]];
        assert_eq!(replay_steering_cost(&base, &base), 1.0);
        // The first run's heading RMS doubled: (4 · 1 · 1 · 1)^(1/4), whatever the units.
        assert!((replay_steering_cost(&base, &[[4.0, 0.05], [8.0, 0.2]]) - 2f64.sqrt()).abs() < 1e-12);
        assert!((replay_steering_cost(&base, &[[2.0, 0.05], [8.0, 0.4]]) - 2f64.sqrt()).abs() < 1e-12);
        // One run twice as far, another half as far: even.
        assert!((replay_steering_cost(&base, &[[4.0, 0.05], [4.0, 0.2]]) - 1.0).abs() < 1e-12);
        // Better everywhere: below 1.
        assert!(replay_steering_cost(&base, &[[1.0, 0.025], [4.0, 0.1]]) < 1.0);
    }

    /// The manoeuvre named for a linear-derivative pair rests on the drift-to-rate ratio v'/r'
    /// of a steady turn changing with the rudder angle; on the KVLCC2 model it does, by more
    /// than a fifth between 10° and 35° (0.52 against 0.38 as measured).
    #[test]
    fn steady_turn_drift_to_rate_ratio_falls_with_the_rudder_angle() {
        let ship = Ship::load(std::path::Path::new("ships/kvlcc2_model.toml"), &[]).expect("the KVLCC2 model");
        let ratio = |deg: f64| {
            // Three circles at model scale (one takes about 130 s at 10°).
            let cfg = crate::sim::RunConfig { duration_s: 400.0, ..Default::default() };
            let rec = crate::sim::run(&ship, &mut crate::sim::FixedRudder(deg.to_radians()), &cfg).expect("a turn");
            let s = rec.samples.last().expect("samples");
            (s.v / s.speed) / (s.r * ship.l / s.speed)
        };
        let (small, large) = (ratio(10.0), ratio(35.0));
        assert!(small < 0.0 && large < 0.0, "v' and r' of opposite signs: {small}, {large}");
        assert!(small.abs() > 1.2 * large.abs(), "v'/r' at 10°: {small}, at 35°: {large}");
        let pair = ["hull.corrections.n_v".to_string(), "hull.corrections.n_r".to_string()];
        assert!(separating_manoeuvre(&pair).expect("a pair has one").contains("two rudder angles"));
    }

    /// The roll coupling with only N'_φ free: Y'_φ stays at its baseline value on the ship, and
    /// the report lists both coefficients, as a two-parameter fit would.
    #[test]
    fn a_held_parameter_keeps_its_baseline_value() {
        let ship = Ship::load(
            std::path::Path::new("ships/otello_ballast.toml"),
            &[("effects.roll_coupling.y_phi".into(), "0.003".into())],
        )
        .expect("the Otello");
        let (cands, _) = library(&ship, Some(&["roll_coupling".to_string()]));
        let both = &cands[0];
        assert!(both.separable() && both.held.is_empty());
        let n_only = both.keeping(&[1]);
        assert_eq!(n_only.params.iter().map(|p| p.name).collect::<Vec<_>>(), ["n_phi"]);
        assert_eq!(n_only.held, [("y_phi", 0.003)]);
        let fitted = n_only.apply(&ship, &[0.02]);
        assert_eq!(fitted.effects.roll_coupling, Some((0.003, 0.02)));
        assert_eq!(n_only.physical(&[0.02]), [("y_phi".to_string(), 0.003), ("n_phi".to_string(), 0.02)]);
    }

    /// A separable effect keeps the subset of its columns that earns the most ΔBIC: with a
    /// residual made of one column and noise, that one (the other held); with a residual of both,
    /// both; with too little of it to be selected, both. An effect whose parameters are one
    /// vector (the current) is never split.
    #[test]
    fn the_data_choose_which_parameters_of_a_separable_effect_to_fit() {
        let ship = Ship::load(std::path::Path::new("ships/otello_ballast.toml"), &[]).expect("the Otello");
        let only = ["roll_coupling".to_string(), "current".to_string()];
        let (cands, _) = library(&ship, Some(&only));
        let samples = 3000;
        let mut rng = Rng::new(11);
        let mut column = || (0..samples * 4).map(|_| rng.normal()).collect::<Vec<f64>>();
        let (y_col, n_col, north, east) = (column(), column(), column(), column());
        let noise = column();
        let residual = |a: f64, b: f64| -> Vec<f64> {
            (0..samples * 4).map(|i| a * y_col[i] + b * n_col[i] + 0.5 * north[i] + noise[i]).collect()
        };
        let starts = [(0, samples)];
        let columns = |key: &str| -> Vec<Vec<f64>> {
            if key == "roll_coupling" { vec![y_col.clone(), n_col.clone()] } else { vec![north.clone(), east.clone()] }
        };
        let setup = || {
            let c = cands.clone();
            let g: Vec<Vec<Vec<f64>>> = c.iter().map(|c| columns(&c.key)).collect();
            (c, g)
        };

        let (mut c, mut g) = setup();
        let held = hold_unpaid_parameters(&mut c, &mut g, &residual(0.0, 0.3), &starts);
        let rc = c.iter().position(|c| c.key == "roll_coupling").expect("in the library");
        assert_eq!(c[rc].params.iter().map(|p| p.name).collect::<Vec<_>>(), ["n_phi"]);
        assert_eq!(g[rc], std::slice::from_ref(&n_col));
        assert_eq!(held.len(), 1, "{held:?}");
        assert!(held[0]["delta_bic_kept"].as_f64() > held[0]["delta_bic_all"].as_f64(), "{held:?}");
        let cur = c.iter().position(|c| c.key == "current").expect("in the library");
        assert_eq!(c[cur].params.len(), 2, "the current's east component carries nothing, but is kept");

        let (mut c, mut g) = setup();
        assert!(hold_unpaid_parameters(&mut c, &mut g, &residual(0.3, 0.3), &starts).is_empty());
        assert_eq!(c[rc].params.len(), 2);

        // An effect too weak to be selected at all keeps both.
        let (mut c, mut g) = setup();
        assert!(hold_unpaid_parameters(&mut c, &mut g, &residual(0.0, 0.01), &starts).is_empty());
        assert_eq!(c[rc].params.len(), 2);
    }
}
