//! The simulation loop: a [`Helmsman`] gives orders every control step, the orders are held while
//! fixed-step RK4 integrates the equations of motion (MODEL.md §12), and every output sample goes
//! into a [`Record`].

pub mod actuator;
pub mod record;

use crate::model::approach::{Approach, ApproachError, check_approach_speed, solve_approach};
use crate::model::dynamics::{Controls, ForceBreakdown, Inputs, MassMatrix, State, evaluate, forces};
use crate::model::effects::hydrodynamic_rudder;
use crate::model::file::Formulation;
use crate::model::math;
use crate::model::rudder::RudderAngle;
use crate::model::ship::Ship;
use actuator::{Actuator, Series};
pub use record::{End, EndReason, Event, OrderChange, Record, Sample};

/// What the helmsman sees at one control step, SI. Positions are of the midship point, relative
/// to its position at the start.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Snapshot {
    pub t: f64,
    pub x: f64,
    pub y: f64,
    /// Heading \[rad\], unwrapped; and its change since the start.
    pub psi: f64,
    pub heading_change: f64,
    pub u: f64,
    pub v: f64,
    pub r: f64,
    pub p: f64,
    pub phi: f64,
    pub speed: f64,
    pub beta: f64,
    pub delta: f64,
    pub delta_c: f64,
    pub n: f64,
    pub n_c: f64,
    pub power: f64,
}

/// The current snapshot and the one a control step earlier (for crossing times).
#[derive(Debug, Clone, Copy)]
pub struct Observation {
    pub now: Snapshot,
    pub prev: Option<Snapshot>,
}

/// Constant facts of a run a helmsman may use.
#[derive(Debug, Clone, Copy)]
pub struct Context<'a> {
    pub ship: &'a Ship,
    pub approach: &'a Approach,
    pub dt_s: f64,
    pub control_dt_s: f64,
}

/// Orders for the coming control step.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Orders {
    /// Ordered rudder angle δ_c \[rad\] (+ starboard); clamped to ±δ_max by the steering gear.
    pub rudder_rad: f64,
    /// Ordered propeller speed n_c [rev/s]; `None` keeps the current order.
    pub n_rps: Option<f64>,
    /// Apply from this instant \[s\] instead of now. An instant inside the last control step
    /// re-integrates that step, so executes do not depend on the control step.
    pub at_s: Option<f64>,
    /// End the run (`script_stop`) with this reason.
    pub stop: Option<String>,
}

/// Marks and log lines a helmsman emits.
#[derive(Debug, Clone, Default)]
pub struct Events {
    pub marks: Vec<Event>,
    pub logs: Vec<Event>,
}

/// A control law failure: the run ends with `script_error` and this message.
#[derive(Debug, Clone, PartialEq)]
pub struct HelmError(pub String);

/// The control law called every control step.
pub trait Helmsman {
    /// Called once before the first step.
    fn init(&mut self, _ctx: &Context, _obs: &Observation, _events: &mut Events) -> Result<(), HelmError> {
        Ok(())
    }
    /// Orders for the control step starting at `obs.now.t`.
    fn step(&mut self, ctx: &Context, obs: &Observation, events: &mut Events) -> Result<Orders, HelmError>;
}

/// A fixed rudder order from t = 0 (a turning circle without pull-out), for tests and benches.
#[derive(Debug, Clone, Copy)]
pub struct FixedRudder(pub f64);

impl Helmsman for FixedRudder {
    fn step(&mut self, _ctx: &Context, _obs: &Observation, _ev: &mut Events) -> Result<Orders, HelmError> {
        Ok(Orders { rudder_rad: self.0, ..Orders::default() })
    }
}

/// The actuators at one instant: the actual rudder and the hydrodynamic inputs.
#[derive(Debug, Clone, Copy)]
struct Instant {
    t: f64,
    /// Actual rudder angle \[rad\] (the steering gear's or the prescribed one).
    rudder_rad: f64,
    inputs: Inputs,
}

impl Instant {
    /// No instant: matches no time and no rudder angle.
    const NONE: Instant = Instant {
        t: f64::NAN,
        rudder_rad: f64::NAN,
        inputs: Inputs {
            controls: Controls { delta_rad: f64::NAN, n_rps: f64::NAN, c_tp: f64::NAN, c_q: f64::NAN },
            rudder: RudderAngle { rad: f64::NAN, sin: f64::NAN, cos: f64::NAN, c_r: f64::NAN },
        },
    };
}

/// Run settings; `None` takes the ship file's or MODEL.md §12's default.
#[derive(Debug, Clone, Default)]
pub struct RunConfig {
    pub duration_s: f64,
    pub dt_s: Option<f64>,
    pub control_dt_s: Option<f64>,
    /// Approach speed [m/s].
    pub speed_mps: Option<f64>,
    /// Initial propeller order [rev/s] (default: the approach value).
    pub rps: Option<f64>,
    /// Record every k-th control step (default 1).
    pub sample_every: Option<usize>,
    /// Initial state override (replays start from measured values).
    pub initial: Option<InitialState>,
    /// Measured rudder \[rad\] and propeller speed [rev/s] against time: they replace the steering
    /// gear and the governor (open-loop replay). The helmsman's orders for them are then ignored.
    pub prescribed_rudder: Option<Series>,
    pub prescribed_rps: Option<Series>,
}

/// Initial velocities and heading of a run that does not start at the approach condition.
#[derive(Debug, Clone, Copy, Default)]
pub struct InitialState {
    pub u: f64,
    pub v: f64,
    pub r: f64,
    pub p: f64,
    pub phi: f64,
    pub psi: f64,
    pub delta: f64,
}

/// Default integration step ≈ 0.005 L/U0 rounded to one significant digit (MODEL.md §12):
/// 0.1 s for the Otello at 17 kn, 0.03 s for the 7 m KVLCC2 model.
pub fn default_step_s(l: f64, u0: f64) -> f64 {
    round_step(0.005 * l / u0)
}

/// Default integration steps per natural roll period: the roll, not L/U0, limits the step when
/// the ship goes slowly (a choice; at approach speed every ship here has 0.005 L/U0 shorter:
/// the Otello's 0.1 s against T_φ/50 = 0.35 s, the KVLCC2 model's 0.03 s against 0.058 s).
pub const DEFAULT_STEPS_PER_ROLL_PERIOD: f64 = 50.0;
/// Fewest integration steps per natural roll period a run may take: RK4 on the roll oscillator
/// is stable up to ω Δt ≈ 2.8, i.e. 2.2 steps a period, and accurate to a fraction of a per cent
/// of amplitude per period at 10 (a choice; at 0.2 kn the Otello's 0.005 L/U0 is 9.3 s against
/// its 17.5 s roll period, and a zig-zag "capsized" at 75° of heel).
pub const MIN_STEPS_PER_ROLL_PERIOD: f64 = 10.0;

/// The default integration step of `ship` at approach speed `u0` [m/s]: [`default_step_s`],
/// or a fiftieth of the natural roll period when that is shorter, rounded the same way.
pub fn default_step_for(ship: &Ship, u0: f64) -> f64 {
    let roll = ship.roll.map_or(f64::INFINITY, |r| r.natural_period_s() / DEFAULT_STEPS_PER_ROLL_PERIOD);
    round_step((0.005 * ship.l / u0).min(roll))
}

/// A step rounded to one significant digit (at least 0.1 ms).
fn round_step(raw: f64) -> f64 {
    // Work in powers of ten by division so that 0.3 comes out as 0.3, not 0.30000000000000004.
    let k = raw.log10().floor();
    let step = if k < 0.0 {
        let scale = 10f64.powi(-k as i32);
        (raw * scale).round() / scale
    } else {
        let scale = 10f64.powi(k as i32);
        (raw / scale).round() * scale
    };
    step.max(1e-4)
}

/// Longest integration step, as a fraction of L/U0 (ten times MODEL.md §12's default): beyond it
/// RK4 no longer follows the yaw response (a choice; §12's convergence is shown at 0.005).
pub const MAX_STEP_L_PER_U: f64 = 0.05;
/// Longest control step, as a fraction of L/U0 (a choice: the helmsman acts at least four times
/// while the ship runs its length).
pub const MAX_CONTROL_STEP_L_PER_U: f64 = 0.25;
/// Highest rpm order for a ship file without an `[engine]` (which would give the limit), as a
/// multiple of the approach rpm (a choice: speed goes roughly with rpm, and at three times the
/// approach speed the hull derivatives, fitted near it, mean nothing; 10⁵ rpm drove the Esso
/// Osaka to 19,590 kn).
pub const MAX_RPM_WITHOUT_ENGINE: f64 = 3.0;

/// The error for an rpm order `n_rps` beyond [`MAX_RPM_WITHOUT_ENGINE`] × the approach's
/// `approach_rps` on a ship file without an `[engine]`; `None` when within it or when the
/// engine limits it.
pub fn engineless_rpm_error(ship: &Ship, n_rps: f64, approach_rps: f64) -> Option<String> {
    (ship.engine.is_none() && n_rps > MAX_RPM_WITHOUT_ENGINE * approach_rps).then(|| {
        format!(
            "the rpm order {:.1} is more than {MAX_RPM_WITHOUT_ENGINE} × the approach rpm {:.1}: this ship file has no [engine] to limit it, and the model does not hold so far from its approach condition",
            n_rps * 60.0,
            approach_rps * 60.0
        )
    })
}

/// Whether an `at` instant lies in `window` (the last control step, re-integrated, and the
/// next), up to rounding: the script layer and the core judge it alike.
pub fn within_order_window(at_s: f64, window: (f64, f64)) -> bool {
    let (from, to) = window;
    let slack = 1e-9 * (to - from).max(1.0);
    (from - slack..=to + slack).contains(&at_s)
}
/// Most samples a run may record (a choice: about 1 GB of record at 472 bytes a sample).
pub const MAX_SAMPLES: f64 = 2.0e6;

impl RunConfig {
    /// The integration step asked for and the control step \[s\]: this config's, else the ship
    /// file's, else MODEL.md §12's default at approach speed `u0`; the control step at least the
    /// integration step.
    fn steps(&self, ship: &Ship, u0: f64) -> (f64, f64) {
        let dt = self.dt_s.or(ship.dt_s).unwrap_or_else(|| default_step_for(ship, u0));
        (dt, self.control_dt_s.or(ship.control_dt_s).unwrap_or(dt).max(dt))
    }

    /// Checks the duration, the steps and the initial rpm order against the ship at approach
    /// speed `u0` [m/s] before a run: a zero step would never end, a tiny one would ask for
    /// terabytes of record, a NaN or huge one would integrate nonsense, and so would a NaN or
    /// astern rpm (the model is a forward-speed model). The message names the setting and its
    /// limit.
    pub fn check_steps(&self, ship: &Ship, u0: f64) -> Result<(), String> {
        check_approach_speed(u0).map_err(|e| e.to_string())?;
        let l_per_u = ship.l / u0;
        let (dt, control) = self.steps(ship, u0);
        let finite_positive = |name: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(format!("{name} must be a positive number of seconds, not {v}"))
            }
        };
        finite_positive("the duration", self.duration_s)?;
        finite_positive("the integration step (dt)", dt)?;
        finite_positive("the control step (control-dt)", control)?;
        let max_dt = MAX_STEP_L_PER_U * l_per_u;
        if dt > max_dt {
            return Err(format!(
                "the integration step (dt) {dt} s is longer than {MAX_STEP_L_PER_U} L/U0 = {max_dt:.3} s for this ship at this speed: RK4 would not follow the yaw response (the default is {} s)",
                default_step_for(ship, u0)
            ));
        }
        if let Some(roll) = &ship.roll {
            let period = roll.natural_period_s();
            let max_dt = period / MIN_STEPS_PER_ROLL_PERIOD;
            if dt > max_dt {
                return Err(format!(
                    "the integration step (dt) {dt} s is longer than a {MIN_STEPS_PER_ROLL_PERIOD}th of the natural roll period T_φ = {period:.3} s: RK4 would not follow the roll (the default is {} s)",
                    default_step_for(ship, u0)
                ));
            }
        }
        if let Some(rps) = self.rps {
            if !(rps.is_finite() && rps >= 0.0) {
                return Err(format!("the rpm order must be a finite, non-negative number, not {}", rps * 60.0));
            }
            // An rpm the engine cannot give is no setting (a script's order beyond it is capped
            // and logged, see `apply_orders`: a recorded rpm replayed may touch the limit).
            if let Some(e) = &ship.engine
                && rps > e.max_rps() * (1.0 + 1e-9)
            {
                return Err(format!(
                    "the rpm order {:.2} is above what the engine gives, {:.2} rpm ({} × MCR, MODEL.md §5.3)",
                    rps * 60.0,
                    e.max_rps() * 60.0,
                    crate::model::engine::NU_MAX
                ));
            }
            // Without an engine to limit it, the bound of a script's order.
            if ship.engine.is_none()
                && let Ok(a) = solve_approach(ship, Some(u0))
                && let Some(e) = engineless_rpm_error(ship, rps, a.n_rps)
            {
                return Err(e);
            }
        }
        let max_control = MAX_CONTROL_STEP_L_PER_U * l_per_u;
        if control > max_control {
            return Err(format!(
                "the control step (control-dt) {control} s is longer than {MAX_CONTROL_STEP_L_PER_U} L/U0 = {max_control:.3} s for this ship at this speed"
            ));
        }
        let samples = self.duration_s / control;
        if samples > MAX_SAMPLES {
            return Err(format!(
                "{} s at a control step of {control} s would record {samples:.3e} samples, more than {MAX_SAMPLES:.0e}: take a longer step or a shorter --duration",
                self.duration_s
            ));
        }
        Ok(())
    }
}

/// Runs a manoeuvre. Fails only when there is no approach condition.
pub fn run(ship: &Ship, helm: &mut dyn Helmsman, cfg: &RunConfig) -> Result<Record, ApproachError> {
    let approach = solve_approach(ship, cfg.speed_mps)?;
    Ok(Simulation::new(ship, approach, cfg).run(helm))
}

/// State of a running simulation. Public so that a UI can drive it one control step at a time.
pub struct Simulation<'a> {
    ship: &'a Ship,
    approach: Approach,
    mass: MassMatrix,
    dt: f64,
    control_dt: f64,
    duration: f64,
    sample_every: usize,
    t: f64,
    state: State,
    rudder: Actuator,
    rpm: Actuator,
    prescribed_rudder: Option<Series>,
    prescribed_rps: Option<Series>,
    n_c: f64,
    /// (n, P_lim(n)) at the last order the governor saw: the limit there is asked every control
    /// step and changes only with the order.
    limit_at_order: (f64, f64),
    psi0: f64,
    /// Forces at (t, state): the first RK4 stage of the next step and the sample's forces.
    current: (ForceBreakdown, State),
    /// The actuators at the end of the last RK4 step (see [`Simulation::now`]).
    last_instant: Instant,
    /// (t, state, record length) at the start of the last control step, for `at`. The forces
    /// there are evaluated again when needed (rarely), rather than copied every step.
    last_start: Option<(f64, State, usize)>,
    /// What the helmsman sees: the snapshot at the current (t, state), computed once per control
    /// step, and the one a control step earlier.
    obs: Observation,
    steps: usize,
    record: Record,
    ended: bool,
}

impl<'a> Simulation<'a> {
    pub fn new(ship: &'a Ship, approach: Approach, cfg: &RunConfig) -> Self {
        let (dt_req, control_dt) = cfg.steps(ship, approach.speed_mps);
        let substeps = ((control_dt / dt_req).round() as usize).max(1);
        let dt = control_dt / substeps as f64;
        let init = cfg.initial.unwrap_or(InitialState { u: approach.speed_mps, ..Default::default() });
        let origin_offset = match ship.form {
            Formulation::Thesis => ship.x_g,
            Formulation::Mmg => 0.0,
        };
        let state = State {
            u: init.u,
            v: init.v,
            r: init.r,
            p: init.p,
            phi: init.phi,
            psi: init.psi,
            x0: origin_offset * init.psi.cos(),
            y0: origin_offset * init.psi.sin(),
        };
        let rudder = Actuator::new(init.delta, ship.rudder.time_constant_s, ship.rudder.rate_radps);
        let n_c = cfg.rps.unwrap_or(approach.n_rps);
        let rpm = match &ship.engine {
            Some(e) => Actuator::new(approach.n_rps, e.governor_time_s, e.max_rate_rps2),
            // Without an engine the propeller takes its order at once, the initial one too.
            None => {
                let mut a = Actuator::new(approach.n_rps, 0.0, f64::INFINITY);
                a.order(0.0, n_c);
                a
            }
        };
        let record = Record {
            ship: ship.name.clone(),
            lpp_m: ship.l,
            approach_speed_mps: approach.speed_mps,
            approach_rps: approach.n_rps,
            scale: ship.scale,
            dt_s: dt,
            control_dt_s: control_dt,
            // Room for the whole run up to a cap: the duration is often only a backstop.
            samples: Vec::with_capacity(((cfg.duration_s / control_dt).min(1.0e5) as usize) + 2),
            origin_x_m: origin_offset,
            max_rudder_rad: ship.rudder.max_rad,
            marks: Vec::new(),
            logs: Vec::new(),
            orders: Vec::new(),
            end: End { reason: EndReason::Duration, t_s: 0.0, message: String::new() },
            slip_clamped: false,
            rpm_capped: None,
        };
        let mut sim = Simulation {
            ship,
            approach,
            mass: MassMatrix::new(ship),
            dt,
            control_dt,
            duration: cfg.duration_s,
            sample_every: cfg.sample_every.unwrap_or(1).max(1),
            t: 0.0,
            state,
            rudder,
            rpm,
            prescribed_rudder: cfg.prescribed_rudder.clone(),
            prescribed_rps: cfg.prescribed_rps.clone(),
            n_c,
            limit_at_order: (f64::NAN, f64::NAN),
            psi0: init.psi,
            current: (ForceBreakdown::default(), State::default()),
            last_instant: Instant::NONE,
            last_start: None,
            obs: Observation { now: Snapshot::default(), prev: None },
            steps: 0,
            record,
            ended: false,
        };
        sim.current = evaluate(ship, &sim.mass, &state, &sim.now().inputs);
        sim.obs.now = sim.snapshot();
        sim.push_sample();
        sim
    }

    pub fn context(&self) -> Context<'_> {
        Context { ship: self.ship, approach: &self.approach, dt_s: self.dt, control_dt_s: self.control_dt }
    }

    pub fn record(&self) -> &Record {
        &self.record
    }

    pub fn is_ended(&self) -> bool {
        self.ended
    }

    pub fn time(&self) -> f64 {
        self.t
    }

    /// Runs to the end and returns the record.
    pub fn run(mut self, helm: &mut dyn Helmsman) -> Record {
        if self.init(helm) {
            while self.control_step(helm) {}
        }
        self.finish()
    }

    /// Calls the helmsman's `init`; false if the run ended.
    pub fn init(&mut self, helm: &mut dyn Helmsman) -> bool {
        let obs = self.observation();
        let mut events = Events::default();
        let ctx = Context { ship: self.ship, approach: &self.approach, dt_s: self.dt, control_dt_s: self.control_dt };
        let result = helm.init(&ctx, &obs, &mut events);
        self.take_events(events);
        if let Err(HelmError(m)) = result {
            self.end(EndReason::ScriptError, m);
        }
        !self.ended
    }

    /// Takes the record, closing it at the current time if it has not ended.
    pub fn finish(mut self) -> Record {
        if !self.ended {
            self.end(EndReason::Duration, String::new());
        }
        self.record
    }

    /// One control step: ask the helmsman, apply the orders, integrate. False once ended.
    pub fn control_step(&mut self, helm: &mut dyn Helmsman) -> bool {
        if self.ended {
            return false;
        }
        if self.t >= self.duration - 1e-9 * self.control_dt {
            self.end(EndReason::Duration, String::new());
            return false;
        }
        let mut events = Events::default();
        let ctx = Context { ship: self.ship, approach: &self.approach, dt_s: self.dt, control_dt_s: self.control_dt };
        let result = helm.step(&ctx, &self.obs, &mut events);
        self.take_events(events);
        let orders = match result {
            Ok(o) => o,
            Err(HelmError(m)) => {
                self.end(EndReason::ScriptError, m);
                return false;
            }
        };
        if !orders.rudder_rad.is_finite() {
            self.end(
                EndReason::ScriptError,
                format!("the rudder order is not a finite number ({})", orders.rudder_rad),
            );
            return false;
        }
        if let Some(n) = orders.n_rps
            && !(n.is_finite() && n >= 0.0)
        {
            self.end(
                EndReason::ScriptError,
                format!("the rpm order must be a finite, non-negative number ({})", n * 60.0),
            );
            return false;
        }
        if let Some(e) = orders.n_rps.and_then(|n| engineless_rpm_error(self.ship, n, self.approach.n_rps)) {
            self.end(EndReason::ScriptError, e);
            return false;
        }
        if let Some(reason) = orders.stop.clone() {
            self.end(EndReason::ScriptStop, reason);
            return false;
        }
        self.obs.prev = Some(self.obs.now);
        let t_now = self.t;
        // `at` may lie in the last control step (which is then re-integrated) or in the next
        // one; beyond, up to rounding, it is an error rather than silently clamped (`at: 50`
        // returned at t = 0 used to execute at 0.1 s).
        let earliest = self.last_start.as_ref().map_or(t_now, |s| s.0);
        let latest = t_now + self.control_dt;
        let at = orders.at_s.filter(|a| a.is_finite());
        if let Some(a) = at
            && !within_order_window(a, (earliest, latest))
        {
            self.end(
                EndReason::ScriptError,
                format!(
                    "`at: {a}` lies outside the control steps an order can be placed in at t = {t_now} s: [{earliest}, {latest}] s (the last step, re-integrated, and the next)"
                ),
            );
            return false;
        }
        let at = at.map(|a| a.clamp(earliest, latest));
        match at {
            Some(a) if a < t_now => {
                // Re-integrate the last control step from its start with the order applied at `a`.
                let (t0, s0, len) = self.last_start.take().expect("clamped to the last start");
                self.t = t0;
                self.state = s0;
                self.record.samples.truncate(len);
                self.rudder.truncate_after(t0);
                self.rpm.truncate_after(t0);
                // The actuators up to t0 are as they were, so these are the forces it had there.
                self.refresh_current();
                self.record.orders.retain(|o| o.t_s <= t0);
                if !self.integrate_to(a) {
                    return false;
                }
                self.apply_orders(&orders, a);
                if !self.integrate_to(t_now) {
                    return false;
                }
                self.sample_if_due();
                // What the script sees next as its previous observation is now as re-integrated
                // (`crossing` interpolates from it): it still showed the order before `at`.
                self.obs.prev = Some(self.snapshot());
                // The step about to be integrated is the next order's "last step", as in the
                // other branches: without this an `at` in it was refused as outside the window.
                self.last_start = Some((self.t, self.state, self.record.samples.len()));
            }
            Some(a) if a > t_now => {
                self.last_start = Some((self.t, self.state, self.record.samples.len()));
                if !self.integrate_to(a) {
                    return false;
                }
                self.apply_orders(&orders, a);
            }
            _ => {
                self.last_start = Some((self.t, self.state, self.record.samples.len()));
                self.apply_orders(&orders, t_now);
            }
        }
        self.governor_update();
        // Control steps are all of one length: counting them keeps the times free of the
        // rounding a running sum would gather (the `at` splits fall inside a step).
        let t_end = ((self.steps + 1) as f64 * self.control_dt).min(self.duration.max(t_now));
        let t_end = if (self.duration - t_end).abs() < 1e-9 * self.control_dt { self.duration } else { t_end };
        if !self.integrate_to(t_end) {
            return false;
        }
        self.steps += 1;
        self.sample_if_due();
        true
    }

    fn sample_if_due(&mut self) {
        if self.steps.is_multiple_of(self.sample_every) {
            self.push_sample();
        }
    }

    fn apply_orders(&mut self, o: &Orders, t: f64) {
        let max = self.ship.rudder.max_rad;
        self.rudder.order(t, o.rudder_rad.clamp(-max, max));
        if let Some(n) = o.n_rps {
            self.n_c = match &self.ship.engine {
                Some(e) if n > e.max_rps() => {
                    // Capped, as an engine telegraph is at full ahead, and said once in the log
                    // (the record's rpm order column shows the capped value).
                    if self.record.rpm_capped.is_none() {
                        let event = Event {
                            t_s: t,
                            label: format!(
                                "rpm order {:.2} capped at the engine's limit {:.2} rpm ({} × MCR)",
                                n * 60.0,
                                e.max_rps() * 60.0,
                                crate::model::engine::NU_MAX
                            ),
                        };
                        self.record.logs.push(event.clone());
                        self.record.rpm_capped = Some(event);
                    }
                    e.max_rps()
                }
                _ => n,
            };
            if self.ship.engine.is_none() && self.rpm.target() != self.n_c {
                // The propeller takes the order at once, from t: the forces cached at t for the
                // next step's first RK4 stage had the old speed.
                debug_assert_eq!(t, self.t, "orders are applied at the current time");
                self.rpm.order(t, self.n_c);
                self.refresh_current();
            }
        }
        let change = OrderChange { t_s: t, rudder_rad: self.rudder.target(), n_rps: self.n_c };
        if self.record.orders.last().is_none_or(|o| o.rudder_rad != change.rudder_rad || o.n_rps != change.n_rps) {
            self.record.orders.push(change);
        }
        // The order is in force from t: a sample taken at that instant shows it.
        if let Some(last) = self.record.samples.last_mut().filter(|s| s.t == t && self.prescribed_rudder.is_none()) {
            last.delta_c = self.rudder.target();
            last.n_c = self.n_c;
        }
    }

    /// Actual rudder angle at `t`: the steering gear's, or the prescribed one.
    #[inline]
    fn rudder_at(&self, t: f64) -> f64 {
        match &self.prescribed_rudder {
            Some(s) => s.at(t),
            None => self.rudder.at(t),
        }
    }

    /// Actual propeller speed at `t`: the governor's, or the prescribed one.
    #[inline]
    fn rps_at(&self, t: f64) -> f64 {
        match &self.prescribed_rps {
            Some(s) => s.at(t),
            None => self.rpm.at(t),
        }
    }

    /// The governor's target, once per control step (MODEL.md §5.3).
    fn governor_update(&mut self) {
        if self.prescribed_rps.is_some() {
            return;
        }
        let Some(engine) = &self.ship.engine else { return };
        let now = self.now().inputs.controls;
        let (delta, n_now) = (now.delta_rad, now.n_rps);
        let (ship, state, c_tp, c_q) = (self.ship, self.state, self.approach.c_tp, self.approach.c_q);
        // At the current propeller speed the power is already known from the last evaluation.
        let p_now = self.current.0.power_w;
        let power = |n: f64| {
            if n == n_now {
                p_now
            } else {
                forces(ship, &state, &Controls { delta_rad: delta, n_rps: n, c_tp, c_q }).power_w
            }
        };
        let scale = ship.effects.power_limit_scale;
        let order = self.n_c.min(engine.max_rps());
        if self.limit_at_order.0 != order {
            self.limit_at_order = (order, engine.load_limit_w(order, scale));
        }
        let (n_memo, limit_memo) = self.limit_at_order;
        let limit = |n: f64| if n == n_memo { limit_memo } else { engine.load_limit_w(n, scale) };
        let target = engine.governor_target(self.n_c, power, limit);
        self.rpm.order(self.t, target);
    }

    /// Integrates from `self.t` to `t_end` in RK4 steps of at most `dt`. False if the run ended.
    fn integrate_to(&mut self, t_end: f64) -> bool {
        while self.t < t_end - 1e-12 * self.control_dt.max(1.0) {
            let h = (t_end - self.t).min(self.dt);
            let h = if t_end - (self.t + h) < 1e-9 * self.dt { t_end - self.t } else { h };
            self.rk4_step(h);
            if let Some((reason, msg)) = self.range_check() {
                self.obs.now = self.snapshot();
                self.push_sample();
                self.end(reason, msg);
                return false;
            }
        }
        self.t = t_end;
        self.obs.now = self.snapshot();
        true
    }

    fn rk4_step(&mut self, h: f64) {
        let t = self.t;
        // The actuators depend on time only: the two stages at t + h/2 share their controls, and
        // so do the last stage and the new current state at t + h.
        let mid = self.instant_at(t + 0.5 * h, &self.now());
        let end = self.instant_at(t + h, &mid);
        let (c_mid, c_end) = (&mid.inputs, &end.inputs);
        let y = self.state.to_array();
        let k1 = self.current.1.to_array();
        let k2 = self.derivative(&State::from_array(axpy(&y, 0.5 * h, &k1)), c_mid).to_array();
        let k3 = self.derivative(&State::from_array(axpy(&y, 0.5 * h, &k2)), c_mid).to_array();
        let k4 = self.derivative(&State::from_array(axpy(&y, h, &k3)), c_end).to_array();
        let mut next = [0.0; State::LEN];
        for i in 0..State::LEN {
            next[i] = y[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
        self.state = State::from_array(next);
        self.t = t + h;
        self.current = evaluate(self.ship, &self.mass, &self.state, c_end);
        // Every step's end, not only the sampled ones (MODEL.md §6: clamp and report).
        self.record.slip_clamped |= self.current.0.slip_clamped;
        self.last_instant = end;
    }

    /// The actuators at time `t` (exact functions of time) and the hydrodynamic inputs they give.
    /// The δ-only rudder terms are taken from `near` when the angle is the same (a rudder at
    /// rest), which saves a sincos and an exp per instant.
    #[inline]
    fn instant_at(&self, t: f64, near: &Instant) -> Instant {
        let rudder_rad = self.rudder_at(t);
        // Without a steering delay the hydrodynamics ask for the rudder at t itself (t − 0 = t),
        // which is already known.
        let delta =
            hydrodynamic_rudder(&self.ship.effects, t, |tau| if tau == t { rudder_rad } else { self.rudder_at(tau) });
        let controls =
            Controls { delta_rad: delta, n_rps: self.rps_at(t), c_tp: self.approach.c_tp, c_q: self.approach.c_q };
        let inputs = if near.inputs.controls.delta_rad == delta {
            Inputs { controls, rudder: near.inputs.rudder }
        } else {
            Inputs::new(self.ship, controls)
        };
        Instant { t, rudder_rad, inputs }
    }

    /// The actuators at the current time: those of the last RK4 step's end when it is now (the
    /// usual case; orders given since then change the actuators only after now), else computed.
    #[inline]
    fn now(&self) -> Instant {
        if self.last_instant.t == self.t { self.last_instant } else { self.instant_at(self.t, &self.last_instant) }
    }

    /// Forgets the cached actuators and evaluates the forces at the current time and state anew
    /// (after the state or an actuator's history changed at this instant).
    fn refresh_current(&mut self) {
        self.last_instant = Instant::NONE;
        self.current = evaluate(self.ship, &self.mass, &self.state, &self.now().inputs);
    }

    /// State derivative of an RK4 stage: the force breakdown is not kept.
    #[inline]
    fn derivative(&self, s: &State, c: &Inputs) -> State {
        evaluate(self.ship, &self.mass, s, c).1
    }

    fn range_check(&self) -> Option<(EndReason, String)> {
        let s = &self.state;
        if !s.is_finite() || !self.current.1.is_finite() {
            return Some((EndReason::NonFinite, format!("the state is no longer finite at t = {:.2} s", self.t)));
        }
        let u0 = self.approach.speed_mps;
        // Checked every integration step, so without sqrt and atan2: U < 0.2 U0 ⇔ U² < 0.04 U0²,
        // and |β| > 45° ⇔ u < |v| for β = atan2(−v, u).
        if s.u * s.u + s.v * s.v < 0.04 * u0 * u0 {
            return Some((
                EndReason::LowSpeed,
                format!("U = {:.2} m/s fell below 0.2 U0 (a forward-speed model)", s.speed()),
            ));
        }
        if s.u < s.v.abs() {
            return Some((
                EndReason::DriftOutOfRange,
                format!("drift angle {:.1}° is beyond the hull model's ±45°", s.drift().to_degrees()),
            ));
        }
        if let Some(r) = &self.ship.roll
            && s.phi.abs() > r.capsize_rad
        {
            return Some((
                EndReason::Capsize,
                format!("heel {:.1}° exceeds the capsize angle {:.1}°", s.phi.to_degrees(), r.capsize_rad.to_degrees()),
            ));
        }
        None
    }

    fn midship(&self, s: &State) -> (f64, f64) {
        match self.ship.form {
            Formulation::Thesis => {
                let (sn, cs) = math::sin_cos(s.psi);
                (s.x0 - self.ship.x_g * cs, s.y0 - self.ship.x_g * sn)
            }
            Formulation::Mmg => (s.x0, s.y0),
        }
    }

    fn snapshot(&self) -> Snapshot {
        let s = &self.state;
        let (x, y) = self.midship(s);
        let f = &self.current.0;
        let now = self.now();
        Snapshot {
            t: self.t,
            x,
            y,
            psi: s.psi,
            heading_change: s.psi - self.psi0,
            u: s.u,
            v: s.v,
            r: s.r,
            p: s.p,
            phi: s.phi,
            speed: f.speed_mps,
            beta: f.drift_rad,
            delta: now.rudder_rad,
            delta_c: if self.prescribed_rudder.is_some() { now.rudder_rad } else { self.rudder.target() },
            n: now.inputs.controls.n_rps,
            n_c: self.n_c,
            power: f.power_w,
        }
    }

    pub fn observation(&self) -> Observation {
        self.obs
    }

    fn push_sample(&mut self) {
        let sn = &self.obs.now;
        let f = &self.current.0;
        self.record.slip_clamped |= f.slip_clamped;
        self.record.samples.push(Sample {
            t: sn.t,
            x: sn.x,
            y: sn.y,
            psi: sn.psi,
            u: sn.u,
            v: sn.v,
            r: sn.r,
            p: sn.p,
            phi: sn.phi,
            speed: sn.speed,
            beta: sn.beta,
            delta: sn.delta,
            delta_c: sn.delta_c,
            n: sn.n,
            n_c: sn.n_c,
            thrust: f.thrust_n,
            power: f.power_w,
            forces: *f,
        });
    }

    fn take_events(&mut self, ev: Events) {
        self.record.marks.extend(ev.marks);
        self.record.logs.extend(ev.logs);
    }

    fn end(&mut self, reason: EndReason, message: String) {
        self.ended = true;
        self.record.end = End { reason, t_s: self.t, message };
    }
}

#[inline]
fn axpy(y: &[f64; State::LEN], a: f64, k: &[f64; State::LEN]) -> [f64; State::LEN] {
    let mut out = [0.0; State::LEN];
    for i in 0..State::LEN {
        out[i] = y[i] + a * k[i];
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_step_is_model_md_s_examples() {
        assert_eq!(default_step_s(190.5, 17.3 * 1852.0 / 3600.0), 0.1);
        assert_eq!(default_step_s(7.0, 1.179), 0.03);
        assert_eq!(default_step_s(325.0, 10.0 * 1852.0 / 3600.0), 0.3);
    }

    #[test]
    fn the_default_step_resolves_the_roll_when_the_ship_goes_slowly() {
        let otello = Ship::load(std::path::Path::new("ships/otello_ballast.toml"), &[]).unwrap();
        let kn = 1852.0 / 3600.0;
        // At approach speed 0.005 L/U0 is the shorter: unchanged.
        assert_eq!(default_step_for(&otello, 17.3 * kn), 0.1);
        // At 0.2 kn T_φ/50 = 17.46/50 = 0.35 s against 9.3 s.
        assert_eq!(default_step_for(&otello, 0.2 * kn), 0.3);
        let kvlcc2 = Ship::load(std::path::Path::new("ships/kvlcc2_model.toml"), &[]).unwrap();
        assert_eq!(default_step_for(&kvlcc2, 1.179), 0.03);
    }
}
