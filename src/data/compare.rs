//! Replay of a measured run and its comparison with the measurement.
//!
//! The replay drives the ship with the measured rudder and propeller speed, open loop
//! ([`RunConfig::prescribed_rudder`], [`RunConfig::prescribed_rps`]), from the measured initial
//! state. The comparison gives, per channel, the RMS, bias and maximum of simulation minus
//! measurement; the time windows where the two disagree most, each labelled with its regime; and
//! the measures of both records side by side, computed by the same functions with the same rudder
//! orders.

use super::{
    Measured, RecordMeasures, RudderOrders, apply_orders, initial_fit_samples, initial_slope, interpolate,
    quadratic_slope_sigma,
};
use crate::model::Ship;
use crate::model::file::Formulation;
use crate::sim::actuator::Series;
use crate::sim::{FixedRudder, InitialState, Record, RunConfig, run};
use serde::Serialize;
use std::collections::BTreeMap;

/// The compared channels.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Quantity {
    Heading,
    YawRate,
    Drift,
    Roll,
    Speed,
    Track,
}

impl Quantity {
    pub const ALL: [Quantity; 6] =
        [Quantity::Heading, Quantity::YawRate, Quantity::Drift, Quantity::Roll, Quantity::Speed, Quantity::Track];

    pub fn key(self) -> &'static str {
        match self {
            Quantity::Heading => "heading",
            Quantity::YawRate => "yaw_rate",
            Quantity::Drift => "drift",
            Quantity::Roll => "roll",
            Quantity::Speed => "speed",
            Quantity::Track => "track",
        }
    }

    pub fn label(self) -> &'static str {
        match self {
            Quantity::Heading => "heading ψ",
            Quantity::YawRate => "yaw rate r",
            Quantity::Drift => "drift β",
            Quantity::Roll => "heel φ",
            Quantity::Speed => "speed U",
            Quantity::Track => "track (distance between positions)",
        }
    }

    pub fn unit(self) -> &'static str {
        match self {
            Quantity::Heading | Quantity::Drift | Quantity::Roll => "deg",
            Quantity::YawRate => "deg/s",
            Quantity::Speed => "kn",
            Quantity::Track => "m",
        }
    }

    /// Integrated quantities: their error accumulates, so a window is judged by the error it adds.
    fn accumulates(self) -> bool {
        matches!(self, Quantity::Heading | Quantity::Track)
    }
}

/// Measured and simulated values at the measured sample times (display units: deg, deg/s, kn, m).
#[derive(Debug, Clone, Default)]
pub struct Aligned {
    pub t: Vec<f64>,
    /// Per quantity (in [`Quantity::ALL`] order, the track as the north position): measured, simulated.
    pub measured: Vec<Vec<f64>>,
    pub simulated: Vec<Vec<f64>>,
    /// Positions north/east \[m\].
    pub track_measured: Vec<(f64, f64)>,
    pub track_simulated: Vec<(f64, f64)>,
    /// Simulation minus measurement per quantity (the track: the distance).
    pub error: Vec<Vec<f64>>,
    /// Position error vectors (north, east) \[m\].
    pub track_error: Vec<(f64, f64)>,
}

/// Simulation-minus-measurement statistics of one channel.
#[derive(Debug, Clone, Serialize)]
pub struct ChannelStats {
    pub channel: Quantity,
    pub unit: &'static str,
    pub rms: f64,
    /// Mean error (for the track, the mean distance).
    pub bias: f64,
    /// Largest |error| and where.
    pub max_abs: f64,
    pub t_max_s: f64,
    /// The RMS error the start state's uncertainty alone gives (see [`START_FLOOR_SIGMAS`]):
    /// errors of this size say nothing about the model. `None` when the file's velocities are
    /// measured (no position fit to be uncertain about).
    pub start_floor: Option<f64>,
}

/// The regime of a stretch of the measured run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Regime {
    Straight,
    RudderMoving,
    HighDrift,
    HighHeel,
    SteadyTurn,
    /// Turning with the rudder held but the rate of turn still changing (a zig-zag's swing).
    UnsteadyTurn,
}

impl Regime {
    pub fn label(self) -> &'static str {
        match self {
            Regime::Straight => "straight",
            Regime::RudderMoving => "rudder moving",
            Regime::HighDrift => "high drift",
            Regime::HighHeel => "high heel",
            Regime::SteadyTurn => "steady turn",
            Regime::UnsteadyTurn => "unsteady turn",
        }
    }
}

/// A stretch of time where simulation and measurement disagree most.
#[derive(Debug, Clone, Serialize)]
pub struct Window {
    pub t_start_s: f64,
    pub t_end_s: f64,
    pub regime: Regime,
    /// Fraction of the window's samples in that regime.
    pub regime_share: f64,
    /// Mean over the channels of the window's disagreement relative to that channel's mean over
    /// all windows (1 = typical).
    pub score: f64,
    /// The channel that disagrees most (relative to its typical disagreement) in the window.
    pub worst_channel: Quantity,
    /// RMS of simulation minus measurement in the window, per channel (channel units).
    pub rms: BTreeMap<Quantity, f64>,
}

/// One measure of the data and of the simulation.
#[derive(Debug, Clone, Serialize)]
pub struct MeasurePair {
    pub measure: String,
    pub unit: &'static str,
    pub measured: Option<f64>,
    pub simulated: Option<f64>,
    pub difference: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub note: Option<String>,
}

/// The replay's settings and end.
#[derive(Debug, Clone, Serialize)]
pub struct ReplayInfo {
    pub duration_s: f64,
    pub dt_s: f64,
    pub end_reason: String,
    pub end_t_s: f64,
    pub end_message: String,
    pub initial_u_mps: f64,
    pub initial_v_mps: f64,
    pub initial_r_degps: f64,
    pub initial_phi_deg: f64,
    pub initial_psi_deg: f64,
    pub initial_rudder_deg: f64,
    pub initial_rpm: f64,
    /// Standard error of the start's sway velocity fitted from positions [m/s].
    pub initial_v_sigma_mps: Option<f64>,
}

/// The whole comparison.
#[derive(Debug, Clone, Serialize)]
pub struct Comparison {
    pub ship: String,
    pub measured: Measured,
    pub orders: RudderOrders,
    pub replay: ReplayInfo,
    /// Width of the disagreement windows \[s\]: L/U0.
    pub window_s: f64,
    pub channels: Vec<ChannelStats>,
    pub windows: Vec<Window>,
    pub measures: Vec<MeasurePair>,
    pub measures_measured: RecordMeasures,
    pub measures_simulated: RecordMeasures,
    /// The drift error against r/U (see [`DriftAgainstRate`]); `None` on a run that hardly turns.
    pub drift_against_rate: Option<DriftAgainstRate>,
    #[serde(skip)]
    pub measured_record: Record,
    /// The replay, its velocities, speed and drift moved to the midship point, where the
    /// measurement has them ([`Record::velocities_at_midship`]).
    #[serde(skip)]
    pub simulated_record: Record,
    #[serde(skip)]
    pub aligned: Aligned,
}

/// The stretch over which velocities differentiated from positions are fitted at the start: the
/// time to run this many ship lengths (a choice: long enough to average the fixes' noise, short
/// enough that a quadratic follows the start of a manoeuvre).
pub const INITIAL_FIT_L: f64 = 0.5;

/// The measured velocity (u, v) of the midship point over ground at the first sample [m/s].
/// Velocities that the import differentiated from positions are taken from a quadratic fit over
/// the first [`INITIAL_FIT_L`] ship lengths of track instead of the first sample's difference:
/// with a GPS's 0.4 m noise at 10 Hz that difference is off by metres per second.
pub fn initial_velocity(ship: &Ship, m: &Measured) -> (f64, f64) {
    let tr = &m.traces;
    if !(m.velocity_from_positions && tr.len() > 2) {
        return (tr.u[0], tr.v[0]);
    }
    let window = initial_fit_window_s(ship, m);
    let (vx, vy) = (initial_slope(&tr.t, &tr.x, window), initial_slope(&tr.t, &tr.y, window));
    let (s, c) = tr.psi[0].sin_cos();
    (vx * c + vy * s, -vx * s + vy * c)
}

/// The time the record takes to run [`INITIAL_FIT_L`] ship lengths from its first position
/// (its whole span if it runs less) \[s\]: the window of the initial velocity fit.
fn initial_fit_window_s(ship: &Ship, m: &Measured) -> f64 {
    let tr = &m.traces;
    let start = |(x, y): (&f64, &f64)| (x - tr.x[0]).hypot(y - tr.y[0]) >= INITIAL_FIT_L * ship.l;
    let travelled = tr.x.iter().zip(&tr.y).position(start);
    travelled.map_or(tr.t[tr.len() - 1] - tr.t[0], |k| tr.t[k] - tr.t[0])
}

/// The standard error [m/s] of the start's sway velocity when it is fitted from positions
/// ([`initial_velocity`], over the same samples), `None` when the file gives velocities: each
/// coordinate's [`quadratic_slope_sigma`], turned into the body's sway.
pub fn initial_sway_sigma(ship: &Ship, m: &Measured) -> Option<f64> {
    let tr = &m.traces;
    if !(m.velocity_from_positions && tr.len() > 2) {
        return None;
    }
    let k = initial_fit_samples(&tr.t, initial_fit_window_s(ship, m));
    let t0 = tr.t[0];
    let sx = quadratic_slope_sigma(&tr.t[..k], &tr.x[..k], t0)?;
    let sy = quadratic_slope_sigma(&tr.t[..k], &tr.y[..k], t0)?;
    let (s, c) = tr.psi[0].sin_cos();
    Some((s * s * sx * sx + c * c * sy * sy).sqrt())
}

/// The start state's sway velocity is moved by this many standard errors either way for the
/// start floor (one: the floor is the error a typical start error gives).
pub const START_FLOOR_SIGMAS: f64 = 1.0;

/// Per channel (in [`Quantity::ALL`] order), the RMS error that the start's sway velocity alone
/// gives: the replays from v ± σ_v against `nominal`, the replay from v. On a noise-free Otello
/// zig-zag the replay matches to 0.5° of heading; with trial-like position noise (0.2 % L), the
/// fitted start v is off by about 0.1 m/s and the same ship's replay misses by 1.4–4.5°,
/// as much as a wrong model would.
fn start_floor(ship: &Ship, m: &Measured, nominal: &Aligned, sigma_v: f64) -> Option<Vec<f64>> {
    let cfg = replay_config(ship, m).ok()?;
    let init = cfg.initial?;
    let mut sum_sq = vec![0.0; Quantity::ALL.len()];
    for sign in [1.0, -1.0] {
        let mut c = cfg.clone();
        c.initial = Some(crate::sim::InitialState { v: init.v + sign * START_FLOOR_SIGMAS * sigma_v, ..init });
        let mut sim = run(ship, &mut FixedRudder(0.0), &c).ok()?;
        sim.velocities_at_midship();
        let a = align(m, &sim);
        for (q, total) in sum_sq.iter_mut().enumerate() {
            // The track's error is a distance: the floor is how far apart the two tracks run.
            let d: Vec<f64> = if Quantity::ALL[q] == Quantity::Track {
                a.track_error.iter().zip(&nominal.track_error).map(|(p, o)| (p.0 - o.0).hypot(p.1 - o.1)).collect()
            } else {
                a.error[q].iter().zip(&nominal.error[q]).map(|(p, o)| p - o).collect()
            };
            *total += if d.is_empty() { 0.0 } else { d.iter().map(|v| v * v).sum::<f64>() / d.len() as f64 };
        }
    }
    Some(sum_sq.iter().map(|v| (v / 2.0).sqrt()).collect())
}

/// How far a run's speed at its start may lie from the ship's approach speed U0 before the run
/// is taken to be of another ship or at another scale (a choice). A trial at half its service
/// speed is ordinary; one at 2.5 U0 is not the ship's, and below 0.25 U0 the forward-speed
/// model's own limit (0.2 U0, MODEL.md §12) is a few per cent of speed loss away. Froude-scaled
/// model tests differ by √λ, 4.5 to 10 for λ = 20 to 100, well outside these bounds.
pub const RUN_SPEED_RATIO_RANGE: (f64, f64) = (0.25, 2.5);

/// Refuses a run whose speed at the start is not a speed of this ship: a record at full scale
/// replayed with a model-scale ship file (or the reverse) otherwise runs, ends at once on
/// `low_speed`, and gives discovery "effects" that are the scale factor. The message names
/// the ratio and, when it is near √λ of the ship file's scale, the scale mix-up.
pub fn check_run_speed(ship: &Ship, m: &Measured) -> Result<(), String> {
    let (u, v) = initial_velocity(ship, m);
    let (speed, u0) = (u.hypot(v), ship.approach.speed_mps);
    let ratio = speed / u0;
    let (low, high) = RUN_SPEED_RATIO_RANGE;
    if !ratio.is_finite() || (low..=high).contains(&ratio) {
        return Ok(());
    }
    let kn = crate::units::mps_to_kn;
    let mut msg = format!(
        "the run starts at {speed:.3} m/s ({:.1} kn), {ratio:.2} × the approach speed of {} ({u0:.3} m/s, {:.1} kn); \
         a run of this ship starts between {low} and {high} × it",
        kn(speed),
        ship.name,
        kn(u0)
    );
    let root_scale = ship.scale.sqrt();
    if ship.scale > 1.0 && (ratio / root_scale - 1.0).abs() < 0.1 {
        msg += &format!(
            ". It is √λ = {root_scale:.2} of the ship file's scale λ = {}: the record is at full scale and the \
             ship file at model scale — use a full-scale ship file (Froude scaling keeps the non-dimensional model)",
            ship.scale
        );
        return Err(msg);
    } else if ratio < low {
        msg += &format!(
            ". If the record is a Froude-scaled model test of this ship, its scale is about λ = {:.1} (1/ratio²): \
             use a ship file at the record's scale",
            1.0 / (ratio * ratio)
        );
    } else {
        msg += ". The record is of a faster ship, or at another scale";
    }
    msg += "; if the trial really was at this speed, set it with --set approach.speed_kn=…";
    Err(msg)
}

/// A measured run whose length L is known (from its format: the MARIN records' 320 m) must be
/// of a ship of that length, to 2 %: the MARIN KVLCC2's 15.5 kn zig-zag passes the Otello's
/// speed check, and used to be replayed and compared on the Otello without a word. Checked after
/// [`check_run_speed`], which names a full-scale/model-scale mix-up.
pub fn check_run_length(ship: &Ship, m: &Measured) -> Result<(), String> {
    match m.lpp_m {
        Some(l) if (l - ship.l).abs() > RUN_LENGTH_TOLERANCE * ship.l => Err(format!(
            "the run is of a ship with L = {l} m, but {} has L = {} m: a run of another ship cannot be replayed with this one",
            ship.name, ship.l
        )),
        _ => Ok(()),
    }
}

/// How far a run's known length may differ from the ship's (relative).
pub const RUN_LENGTH_TOLERANCE: f64 = 0.02;

/// The measured initial state in the ship's body origin (at G in the thesis form: v_G = v + x_G r).
pub fn initial_state(ship: &Ship, m: &Measured) -> InitialState {
    let tr = &m.traces;
    let (u, v) = initial_velocity(ship, m);
    let v_origin = match ship.form {
        Formulation::Thesis => v + ship.x_g * tr.r[0],
        Formulation::Mmg => v,
    };
    InitialState { u, v: v_origin, r: tr.r[0], p: tr.p[0], phi: tr.phi[0], psi: tr.psi[0], delta: tr.delta[0] }
}

/// The run settings of a replay: the measured rudder and propeller speed as inputs, open loop,
/// from the measured initial state, for the measured duration. The workbench steps a
/// [`crate::sim::Simulation`] with them (any helmsman: the prescribed inputs override its orders);
/// [`replay`] runs them at once.
pub fn replay_config(ship: &Ship, m: &Measured) -> Result<RunConfig, String> {
    let tr = &m.traces;
    if tr.len() < 2 {
        return Err("a replay needs at least two samples".into());
    }
    check_run_speed(ship, m)?;
    check_run_length(ship, m)?;
    let rudder = Series::new(tr.t.clone(), tr.delta.clone())?;
    let rps = Series::new(tr.t.clone(), tr.n.clone())?;
    let (u, v) = initial_velocity(ship, m);
    Ok(RunConfig {
        duration_s: m.span_s(),
        speed_mps: Some(u.hypot(v)).filter(|s| *s > 0.0),
        initial: Some(initial_state(ship, m)),
        prescribed_rudder: Some(rudder),
        prescribed_rps: Some(rps),
        ..Default::default()
    })
}

/// The measured run as a record with its rudder `orders`, measured by the same functions as a
/// simulation; a record whose file gives no length takes the ship's.
pub fn measured_record(ship: &Ship, m: &Measured, orders: &RudderOrders) -> Record {
    let mut rec = m.record(orders);
    if rec.lpp_m <= 0.0 {
        rec.lpp_m = ship.l;
    }
    rec
}

/// Simulates the measured run with the settings of [`replay_config`].
pub fn replay(ship: &Ship, m: &Measured) -> Result<Record, String> {
    let cfg = replay_config(ship, m)?;
    run(ship, &mut FixedRudder(0.0), &cfg).map_err(|e| format!("the replay has no approach condition: {e}"))
}

/// Replays `m` with `ship` and compares.
pub fn compare(ship: &Ship, m: &Measured) -> Result<Comparison, String> {
    Ok(compare_replayed(ship, m, replay(ship, m)?))
}

/// Compares `m` with `sim`, its replay by `ship` (made by [`replay`] or stepped with the
/// settings of [`replay_config`]; a replay that ended early is compared over its span).
pub fn compare_replayed(ship: &Ship, m: &Measured, mut sim: Record) -> Comparison {
    let orders = m.orders();
    let measured_record = measured_record(ship, m, &orders);
    apply_orders(&mut sim, &orders);
    // Compared at midship, where the import puts the measured velocities: at G (the thesis
    // form's body origin) a noise-free Otello turn would show a drift "error" of x_G r/U, 0.7°.
    sim.velocities_at_midship();
    let aligned = align(m, &sim);
    let drift_against_rate = drift_against_rate(m, &aligned, ship.l);
    let tr = &m.traces;
    let (u, v) = initial_velocity(ship, m);
    let u0 = if u.hypot(v) > 0.0 { u.hypot(v) } else { sim.approach_speed_mps };
    let window_s = ship.l / u0;
    let mut channels = statistics(&aligned);
    let sigma_v = initial_sway_sigma(ship, m);
    if let Some(floor) = sigma_v.and_then(|sv| start_floor(ship, m, &aligned, sv)) {
        for (ch, f) in channels.iter_mut().zip(floor) {
            ch.start_floor = Some(f);
        }
    }
    let regimes = regimes(ship, m, aligned.t.len());
    let windows = disagreement_windows(&aligned, &regimes, window_s);
    let mm = RecordMeasures::of(&measured_record);
    let ms = RecordMeasures::of(&sim);
    let measures = side_by_side(&mm, &ms);
    let init = initial_state(ship, m);
    let replay = ReplayInfo {
        duration_s: m.span_s(),
        dt_s: sim.dt_s,
        end_reason: sim.end.reason.as_str().to_string(),
        end_t_s: sim.end.t_s,
        end_message: sim.end.message.clone(),
        initial_u_mps: init.u,
        initial_v_mps: init.v,
        initial_r_degps: init.r.to_degrees(),
        initial_phi_deg: init.phi.to_degrees(),
        initial_psi_deg: init.psi.to_degrees(),
        initial_rudder_deg: init.delta.to_degrees(),
        initial_rpm: tr.n[0] * 60.0,
        initial_v_sigma_mps: sigma_v,
    };
    Comparison {
        ship: ship.name.clone(),
        measured: m.clone(),
        orders,
        replay,
        window_s,
        channels,
        windows,
        measures,
        measures_measured: mm,
        measures_simulated: ms,
        drift_against_rate,
        measured_record,
        simulated_record: sim,
        aligned,
    }
}

/// The drift error (simulation − measurement) fitted by least squares as c + x r/U over the
/// samples, with the measured r and U.
///
/// Why: a measurement whose positions are of a point x forward of midship, taken as midship's,
/// has the drift β_midship − x r/U (small angles), so an unknown reference point leaves exactly
/// this slope in the drift error, and a misaligned heading or a cross current a constant. So
/// does a sway-force error proportional to r (a wrong Y'_r), but that one also changes the
/// heading and the yaw rate, which a reference point does not: the check names a candidate to
/// try (a format file's `[antenna]`), not a cause.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct DriftAgainstRate {
    /// The slope x \[m\]: the position reference, forward of midship, that would leave it.
    pub reference_x_m: f64,
    /// The constant c \[deg\].
    pub constant_deg: f64,
    /// RMS of the drift error, and of what the fit leaves \[deg\].
    pub rms_deg: f64,
    pub rms_after_deg: f64,
}

impl DriftAgainstRate {
    /// The fit takes away at least a fifth of a drift error of at least 0.1° (a choice: the
    /// threshold for saying so in the text report; the JSON always has the fit).
    pub fn explains_much(&self) -> bool {
        self.rms_deg >= 0.1 && self.rms_after_deg <= 0.8 * self.rms_deg
    }

    /// The slope is no position reference worth naming: under a thousandth of the ship's length
    /// `lpp_m` (it printed as "0.0 m aft of midship"), so the fit is the constant alone.
    pub fn is_constant(&self, lpp_m: f64) -> bool {
        self.reference_x_m.abs() < 1e-3 * lpp_m
    }
}

/// The run turns too little for the slope when r L/U spreads by less than this (a choice: r' =
/// L/R, so a turning radius of 100 L; straight runs leave the slope to noise).
const MIN_RATE_SPREAD_R_PRIME: f64 = 0.01;

/// [`DriftAgainstRate`] of an alignment, or `None` for a run without enough turning.
fn drift_against_rate(m: &Measured, a: &Aligned, lpp_m: f64) -> Option<DriftAgainstRate> {
    let tr = &m.traces;
    let drift = Quantity::ALL.iter().position(|q| *q == Quantity::Drift)?;
    let rows: Vec<(f64, f64)> = (0..a.t.len())
        .filter(|&i| tr.speed(i) > 0.0)
        .map(|i| (tr.r[i] / tr.speed(i), a.error[drift][i].to_radians()))
        .collect();
    let n = rows.len() as f64;
    if rows.len() < 3 {
        return None;
    }
    let mean_x = rows.iter().map(|r| r.0).sum::<f64>() / n;
    let mean_y = rows.iter().map(|r| r.1).sum::<f64>() / n;
    let sxx = rows.iter().map(|r| (r.0 - mean_x).powi(2)).sum::<f64>();
    let sxy = rows.iter().map(|r| (r.0 - mean_x) * (r.1 - mean_y)).sum::<f64>();
    if (sxx / n).sqrt() * lpp_m < MIN_RATE_SPREAD_R_PRIME {
        return None;
    }
    let slope = sxy / sxx;
    let constant = mean_y - slope * mean_x;
    let rms = |f: &dyn Fn(&(f64, f64)) -> f64| (rows.iter().map(|r| f(r).powi(2)).sum::<f64>() / n).sqrt().to_degrees();
    Some(DriftAgainstRate {
        reference_x_m: slope,
        constant_deg: constant.to_degrees(),
        rms_deg: rms(&|r| r.1),
        rms_after_deg: rms(&|r| r.1 - constant - slope * r.0),
    })
}

/// Both runs at the measured times within the simulated span.
fn align(m: &Measured, sim: &Record) -> Aligned {
    let tr = &m.traces;
    let st: Vec<f64> = sim.samples.iter().map(|s| s.t).collect();
    let field = |f: fn(&crate::sim::Sample) -> f64| sim.samples.iter().map(f).collect::<Vec<f64>>();
    let (spsi, sr, sbeta, sphi, sspeed, sx, sy) = (
        field(|s| s.psi),
        field(|s| s.r),
        field(|s| s.beta),
        field(|s| s.phi),
        field(|s| s.speed),
        field(|s| s.x),
        field(|s| s.y),
    );
    let t_end = st.last().copied().unwrap_or(0.0);
    let k = tr.t.partition_point(|&t| t <= t_end + 1e-9);
    let mut a = Aligned {
        t: tr.t[..k].to_vec(),
        measured: (0..6).map(|_| Vec::with_capacity(k)).collect(),
        simulated: (0..6).map(|_| Vec::with_capacity(k)).collect(),
        ..Default::default()
    };
    let kn = crate::units::mps_to_kn;
    for i in 0..k {
        let t = tr.t[i];
        let at = |v: &Vec<f64>| interpolate(&st, v, t);
        let meas = [
            tr.psi[i].to_degrees(),
            tr.r[i].to_degrees(),
            tr.drift(i).to_degrees(),
            tr.phi[i].to_degrees(),
            kn(tr.speed(i)),
            tr.x[i],
        ];
        let (px, py) = (at(&sx), at(&sy));
        let simv = [
            at(&spsi).to_degrees(),
            at(&sr).to_degrees(),
            at(&sbeta).to_degrees(),
            at(&sphi).to_degrees(),
            kn(at(&sspeed)),
            px,
        ];
        for q in 0..6 {
            a.measured[q].push(meas[q]);
            a.simulated[q].push(simv[q]);
        }
        a.track_measured.push((tr.x[i], tr.y[i]));
        a.track_simulated.push((px, py));
        a.track_error.push((px - tr.x[i], py - tr.y[i]));
    }
    a.error = (0..6)
        .map(|q| {
            if Quantity::ALL[q] == Quantity::Track {
                a.track_error.iter().map(|(e, f)| e.hypot(*f)).collect()
            } else {
                a.simulated[q].iter().zip(&a.measured[q]).map(|(s, m)| s - m).collect()
            }
        })
        .collect();
    a
}

fn statistics(a: &Aligned) -> Vec<ChannelStats> {
    Quantity::ALL
        .iter()
        .enumerate()
        .map(|(q, &c)| {
            let e = &a.error[q];
            let n = e.len().max(1) as f64;
            let (imax, max_abs) = e
                .iter()
                .enumerate()
                .fold((0, 0.0f64), |(bi, bv), (i, v)| if v.abs() > bv { (i, v.abs()) } else { (bi, bv) });
            ChannelStats {
                channel: c,
                unit: c.unit(),
                rms: (e.iter().map(|v| v * v).sum::<f64>() / n).sqrt(),
                bias: e.iter().sum::<f64>() / n,
                max_abs,
                t_max_s: a.t.get(imax).copied().unwrap_or(0.0),
                start_floor: None,
            }
        })
        .collect()
}

/// A rudder moving faster than this fraction of the steering gear's rate is "moving".
const RUDDER_MOVING_FRACTION: f64 = 0.25;
/// Drift beyond which the hull's cross-flow terms dominate (the MMG cubic terms; a choice) \[deg\].
const HIGH_DRIFT_DEG: f64 = 10.0;
/// Heel beyond which heel-dependent forces matter (a choice) \[deg\].
const HIGH_HEEL_DEG: f64 = 5.0;
/// Below this non-dimensional rate of turn r' = rL/U the ship goes straight (turning diameter
/// above 40 L).
const STRAIGHT_R_PRIME: f64 = 0.05;
/// A turn is steady when r changes by less than this fraction over L/U.
const STEADY_CHANGE: f64 = 0.2;
/// Number of windows reported.
const WINDOWS: usize = 3;

/// The regime of each measured sample (the first `k`).
fn regimes(ship: &Ship, m: &Measured, k: usize) -> Vec<Regime> {
    let tr = &m.traces;
    let ddelta = super::import::central_difference(&tr.t, &tr.delta);
    let half = 0.5 * ship.l / tr.speed(0).max(1e-6);
    (0..k)
        .map(|i| {
            let u = tr.speed(i).max(1e-6);
            let r_prime = tr.r[i] * ship.l / u;
            if ddelta[i].abs() >= RUDDER_MOVING_FRACTION * ship.rudder.rate_radps {
                Regime::RudderMoving
            } else if tr.phi[i].abs() >= HIGH_HEEL_DEG.to_radians() {
                Regime::HighHeel
            } else if tr.drift(i).abs() >= HIGH_DRIFT_DEG.to_radians() {
                Regime::HighDrift
            } else if r_prime.abs() < STRAIGHT_R_PRIME {
                Regime::Straight
            } else {
                let r_at = |t: f64| interpolate(&tr.t, &tr.r, t);
                let change = (r_at(tr.t[i] + half) - r_at(tr.t[i] - half)).abs();
                if change < STEADY_CHANGE * tr.r[i].abs() { Regime::SteadyTurn } else { Regime::UnsteadyTurn }
            }
        })
        .collect()
}

/// The windows of width `w` \[s\] (stepped by w/4) where the channels disagree most, relative to
/// their typical disagreement; the best [`WINDOWS`] that do not overlap.
fn disagreement_windows(a: &Aligned, regimes: &[Regime], w: f64) -> Vec<Window> {
    let n = a.t.len();
    if n < 4 || !(w > 0.0) {
        return Vec::new();
    }
    let span = a.t[n - 1];
    let w = w.min(span / 2.0).max(a.t[1] - a.t[0]);
    let mut spans = Vec::new();
    let mut ts = 0.0;
    while ts + w <= span + 1e-9 {
        let i0 = a.t.partition_point(|&t| t < ts - 1e-9);
        let i1 = a.t.partition_point(|&t| t < ts + w - 1e-9);
        if i1 > i0 + 1 {
            spans.push((i0, i1));
        }
        ts += w / 4.0;
    }
    let rms = |v: &mut dyn Iterator<Item = f64>| {
        let (s, k) = v.fold((0.0, 0usize), |(s, k), x| (s + x * x, k + 1));
        (s / k.max(1) as f64).sqrt()
    };
    // Disagreement of each channel in each window.
    let dis: Vec<Vec<f64>> = spans
        .iter()
        .map(|&(i0, i1)| {
            Quantity::ALL
                .iter()
                .enumerate()
                .map(|(q, c)| match c {
                    Quantity::Track => {
                        let (e0, f0) = a.track_error[i0];
                        rms(&mut a.track_error[i0..i1].iter().map(|(e, f)| (e - e0).hypot(f - f0)))
                    }
                    c if c.accumulates() => {
                        let e0 = a.error[q][i0];
                        rms(&mut a.error[q][i0..i1].iter().map(|e| e - e0))
                    }
                    _ => rms(&mut a.error[q][i0..i1].iter().copied()),
                })
                .collect()
        })
        .collect();
    let typical: Vec<f64> = (0..6).map(|q| dis.iter().map(|d| d[q]).sum::<f64>() / dis.len() as f64).collect();
    let used: Vec<usize> = (0..6).filter(|&q| typical[q] > 1e-12).collect();
    if used.is_empty() {
        return Vec::new();
    }
    let mut scored: Vec<(f64, usize, usize)> = dis
        .iter()
        .enumerate()
        .map(|(k, d)| {
            let rel: Vec<(f64, usize)> = used.iter().map(|&q| (d[q] / typical[q], q)).collect();
            let score = rel.iter().map(|r| r.0).sum::<f64>() / rel.len() as f64;
            let worst = rel.iter().fold((f64::NEG_INFINITY, 0), |b, r| if r.0 > b.0 { *r } else { b }).1;
            (score, k, worst)
        })
        .collect();
    scored.sort_by(|x, y| y.0.total_cmp(&x.0));
    let mut out: Vec<Window> = Vec::new();
    for (score, k, worst) in scored {
        if out.len() == WINDOWS {
            break;
        }
        let (i0, i1) = spans[k];
        let (t0, t1) = (a.t[i0], a.t[i1 - 1]);
        if out.iter().any(|o| t0 < o.t_end_s && o.t_start_s < t1) {
            continue;
        }
        let mut counts: Vec<(Regime, usize)> = Vec::new();
        for r in &regimes[i0..i1] {
            match counts.iter_mut().find(|c| c.0 == *r) {
                Some(c) => c.1 += 1,
                None => counts.push((*r, 1)),
            }
        }
        let (regime, cnt) = counts.iter().copied().max_by_key(|c| c.1).unwrap_or((Regime::Straight, 0));
        out.push(Window {
            t_start_s: t0,
            t_end_s: t1,
            regime,
            regime_share: cnt as f64 / (i1 - i0) as f64,
            score,
            worst_channel: Quantity::ALL[worst],
            rms: Quantity::ALL
                .iter()
                .enumerate()
                .map(|(q, &c)| (c, rms(&mut a.error[q][i0..i1].iter().copied())))
                .collect(),
        });
    }
    out.sort_by(|x, y| x.t_start_s.total_cmp(&y.t_start_s));
    out
}

/// The measures of data and simulation side by side.
pub fn side_by_side(m: &RecordMeasures, s: &RecordMeasures) -> Vec<MeasurePair> {
    let mut out = Vec::new();
    let mut pair = |name: String, unit: &'static str, a: Option<f64>, b: Option<f64>, note: Option<String>| {
        out.push(MeasurePair {
            measure: name,
            unit,
            measured: a,
            simulated: b,
            difference: a.zip(b).map(|(a, b)| b - a),
            note,
        });
    };
    if let Some(zm) = &m.zigzag {
        let zs = s.zigzag.as_ref();
        // Completed overshoots, then the unfinished one (a lower bound: the record ends first).
        let list = |z: &crate::measures::ZigzagMeasures| {
            let mut v: Vec<(f64, bool)> = z.overshoots_deg.iter().map(|o| (*o, false)).collect();
            v.extend(z.unfinished_overshoot_deg.map(|u| (u, true)));
            v
        };
        let lm = list(zm);
        let ls = zs.map(list).unwrap_or_default();
        for k in 0..lm.len().max(ls.len()) {
            let (a, b) = (lm.get(k), ls.get(k));
            let unfinished = a.is_some_and(|x| x.1) || b.is_some_and(|x| x.1);
            pair(
                format!("overshoot {}", k + 1),
                "deg",
                a.map(|x| x.0),
                b.map(|x| x.0),
                unfinished.then(|| {
                    "unfinished: the record ends while the heading still swings out (a lower bound)".to_string()
                }),
            );
        }
        pair("initial turning".into(), "L", zm.initial_turning_L, zs.and_then(|z| z.initial_turning_L), None);
        pair(
            "time to 2nd execute".into(),
            "s",
            zm.time_to_second_execute_s,
            zs.and_then(|z| z.time_to_second_execute_s),
            None,
        );
    }
    if let Some(tm) = &m.turning {
        let ts = s.turning.as_ref();
        let f = |g: fn(&crate::measures::TurningMeasures) -> Option<f64>| (g(tm), ts.and_then(g));
        for (name, unit, (a, b)) in [
            ("advance", "L", f(|t| t.advance_L)),
            ("transfer", "L", f(|t| t.transfer_L)),
            ("tactical diameter", "L", f(|t| t.tactical_diameter_L)),
            ("steady turning diameter", "L", f(|t| t.steady_diameter_L)),
            ("steady speed V/V0", "-", f(|t| t.steady_speed_ratio)),
            ("steady drift", "deg", f(|t| t.steady_drift_deg)),
            ("steady rate of turn", "deg/s", f(|t| t.steady_rate_degps)),
            ("steady heel (outward)", "deg", f(|t| t.steady_heel_deg)),
            ("max heel", "deg", f(|t| t.max_heel_deg)),
        ] {
            pair(name.into(), unit, a, b, None);
        }
    }
    for (k, pm) in m.pullouts.iter().enumerate() {
        let ps = s.pullouts.get(k);
        pair(
            format!("pull-out residual rate ({:?})", pm.side).to_lowercase(),
            "deg/s",
            Some(pm.residual_rate_degps),
            ps.map(|p| p.residual_rate_degps),
            None,
        );
    }
    out
}
