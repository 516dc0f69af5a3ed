//! The simulation worker: it owns the running [`Simulation`], paces it against the clock, and
//! streams what the record gained as [`SimMsg`]s; the UI sends it [`Command`]s.
//!
//! The worker talks to the world only through a [`Link`] (commands in, messages out, a clock), so
//! one and the same loop runs on its own thread in the workbench ([`spawn`], the real clock) and
//! on the caller's thread in tests ([`super::headless`], a virtual clock and no threads).

use super::catalog::Source;
use crate::cli::run_cmd::RunSettings;
use crate::data::compare::{Comparison, compare_replayed, replay_config};
use crate::data::{Format, Measured, RudderOrders, ShipLimits, import, interpolate};
use crate::model::Ship;
use crate::model::approach::{Approach, solve_approach};
use crate::model::engine::Engine;
use crate::script::{RecordedInputs, ScriptError, ScriptHelmsman};
use crate::sim::{
    Context, End, Event, Events, FixedRudder, HelmError, Helmsman, Observation, OrderChange, Orders, Record, RunConfig,
    Sample, Simulation,
};
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::path::PathBuf;
use std::sync::mpsc::{self, Receiver, RecvTimeoutError, Sender, TryRecvError};
use std::thread::JoinHandle;
use std::time::Instant;

/// How fast simulated time runs against the wall clock.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum TimeFactor {
    X1,
    X10,
    #[default]
    X100,
    /// As fast as the machine goes.
    Max,
}

impl TimeFactor {
    pub const ALL: [TimeFactor; 4] = [TimeFactor::X1, TimeFactor::X10, TimeFactor::X100, TimeFactor::Max];

    /// Simulated seconds per wall-clock second (infinite for `Max`).
    pub fn ratio(self) -> f64 {
        match self {
            TimeFactor::X1 => 1.0,
            TimeFactor::X10 => 10.0,
            TimeFactor::X100 => 100.0,
            TimeFactor::Max => f64::INFINITY,
        }
    }

    pub fn label(self) -> &'static str {
        match self {
            TimeFactor::X1 => "1×",
            TimeFactor::X10 => "10×",
            TimeFactor::X100 => "100×",
            TimeFactor::Max => "max",
        }
    }

    pub fn next(self) -> TimeFactor {
        let i = Self::ALL.iter().position(|f| *f == self).unwrap_or(0);
        Self::ALL[(i + 1) % Self::ALL.len()]
    }
}

/// Who steers a run.
#[derive(Debug, Clone, PartialEq)]
pub enum HelmSpec {
    /// A Rhai script with its parameter overrides.
    Script { source: Source, params: Vec<(String, String)> },
    /// A person at the keyboard: these orders until the UI sends others.
    Manual { rudder_rad: f64, n_rps: Option<f64> },
    /// The replay of a measured run: its rudder and propeller speed drive the ship open loop
    /// from its initial state, as `helmsman compare` does.
    Replay(MeasuredSource),
}

/// A measured file and how to read it.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct MeasuredSource {
    pub path: PathBuf,
    /// `csv`, `marin` or the path of a format file (as `--format` of `helmsman compare`).
    pub format: String,
}

impl MeasuredSource {
    /// The file with the format its first line suggests (`marin` or `csv`).
    pub fn detect(path: PathBuf) -> MeasuredSource {
        let format = crate::cli::data_cmd::detect_format(&path).to_string();
        MeasuredSource { path, format }
    }
}

/// What a replay shows besides the simulated run: the measurement, and once the replay has
/// ended, its comparison with the simulation.
#[derive(Debug, Clone)]
pub struct ReplayData {
    /// The measured file's name.
    pub file: String,
    /// The measurement as a record (midship positions, the rudder orders found in it), drawn
    /// over the simulated run.
    pub measured: Record,
    /// What the import repaired or noted, for the log.
    pub notes: Vec<String>,
}

/// Everything a run is made from.
#[derive(Debug, Clone)]
pub struct RunSpec {
    /// Tags every message of this run, so that messages of a replaced run are told apart.
    pub id: u64,
    pub ship: Source,
    /// `--set KEY=VALUE` overrides of the ship file.
    pub ship_overrides: Vec<(String, String)>,
    pub helm: HelmSpec,
    /// Approach speed, duration, steps, recorded inputs (as `helmsman run`).
    pub settings: RunSettings,
    pub playing: bool,
    pub factor: TimeFactor,
}

/// What the UI tells the worker.
#[derive(Debug, Clone)]
pub enum Command {
    /// Drop the current run and start this one.
    Start(Box<RunSpec>),
    Play,
    Pause,
    /// Pause, then advance one control step.
    Step,
    Factor(TimeFactor),
    /// New orders of the manual helm (ignored when a script steers).
    Manual {
        rudder_rad: f64,
        n_rps: Option<f64>,
    },
    Shutdown,
}

/// Facts of a run the view shows beside the record, SI.
#[derive(Debug, Clone)]
pub struct RunInfo {
    pub ship: String,
    pub condition: String,
    /// The ship file's name (built-in name or path).
    pub ship_source: String,
    pub l_m: f64,
    pub b_m: f64,
    pub scale: f64,
    pub u0_mps: f64,
    pub n0_rps: f64,
    pub max_rudder_rad: f64,
    /// The ship has a roll model (`[roll]`): without one the heel is 0 by construction, no measure.
    pub has_roll: bool,
    pub dt_s: f64,
    pub control_dt_s: f64,
    pub duration_s: f64,
    pub engine: Option<Engine>,
    /// The `power_limit` effect's scale on the load limit (1 without it).
    pub power_limit_scale: f64,
    /// The script's name, `None` under manual helm.
    pub script: Option<String>,
    /// The parameters the script read, with their values.
    pub params: Vec<(String, String)>,
    /// The measured file a replay plays.
    pub replay_of: Option<String>,
}

/// What failed before a run could start.
#[derive(Debug, Clone, PartialEq)]
pub enum RunError {
    Ship(String),
    Script(ScriptError),
    /// The measured file of a replay could not be read or replayed.
    Measured(String),
    Other(String),
}

impl RunError {
    /// The title of the error view.
    pub fn title(&self) -> &'static str {
        match self {
            RunError::Ship(_) => "Ship file error",
            RunError::Script(_) => "Script error",
            RunError::Measured(_) => "Measured data error",
            RunError::Other(_) => "Cannot run",
        }
    }

    /// What the user can do about it without leaving the workbench (the script file is
    /// watched; ship and measured files are not).
    pub fn hint(&self) -> &'static str {
        match self {
            RunError::Script(_) => SCRIPT_ERROR_HINT,
            RunError::Ship(_) => "The workbench keeps running: pick another ship (s), or fix the file and restart (r).",
            RunError::Measured(_) => {
                "The workbench keeps running: pick a ship that matches the record (s), or quit (q) and give another file."
            }
            RunError::Other(_) => {
                "The workbench keeps running: change the ship (s) or the parameters (p), and restart (r)."
            }
        }
    }
}

/// What to do about a script error (the script file is watched and re-run when saved).
pub const SCRIPT_ERROR_HINT: &str = "The workbench keeps running: fix the script and save, or pick another (o).";

impl std::fmt::Display for RunError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            RunError::Ship(m) | RunError::Measured(m) | RunError::Other(m) => f.write_str(m),
            RunError::Script(e) => write!(f, "{e}"),
        }
    }
}

/// What the record gained since the last message. Samples from `from` on replace the view's
/// (a control step re-integrated for an order given `at` an earlier instant rewrites the last
/// sample); marks and log lines are appended; the orders, when they changed, are all sent.
#[derive(Debug, Clone, Default)]
pub struct Delta {
    pub from: usize,
    pub samples: Vec<Sample>,
    pub marks: Vec<Event>,
    pub logs: Vec<Event>,
    pub orders: Option<Vec<OrderChange>>,
    pub slip_clamped: bool,
    /// Set once: the run has ended.
    pub end: Option<End>,
}

impl Delta {
    /// Applies the delta to a copy of the record.
    pub fn apply(self, rec: &mut Record) {
        rec.samples.truncate(self.from);
        rec.samples.extend(self.samples);
        rec.marks.extend(self.marks);
        rec.logs.extend(self.logs);
        if let Some(o) = self.orders {
            rec.orders = o;
        }
        rec.slip_clamped |= self.slip_clamped;
        if let Some(e) = self.end {
            rec.end = e;
        }
    }
}

/// What the worker tells the UI.
#[derive(Debug, Clone)]
pub enum SimMsg {
    /// The run is set up: its facts and the record so far (the first sample).
    Started {
        id: u64,
        info: Box<RunInfo>,
        record: Box<Record>,
        /// The measurement of a replay.
        replay: Option<Box<ReplayData>>,
    },
    Progress {
        id: u64,
        delta: Delta,
    },
    /// A replay has ended: simulation against measurement (`helmsman compare`'s numbers).
    Compared {
        id: u64,
        comparison: Box<Comparison>,
    },
    /// The run could not start (or the worker failed: then `RunError::Other`).
    Failed {
        id: u64,
        error: RunError,
    },
}

/// One answer of [`Link::recv`].
#[derive(Debug, Clone)]
pub enum Recv {
    Cmd(Command),
    /// The deadline passed without a command.
    Timeout,
    /// Nobody will send commands again: the worker returns.
    Closed,
}

/// The worker's connection to the UI.
pub trait Link {
    /// Delivers a message; false if nobody listens any more.
    fn send(&mut self, msg: SimMsg) -> bool;
    /// The next command, waiting until `deadline` (seconds of [`Link::now`]); `None` waits for
    /// ever. A deadline in the past only looks.
    fn recv(&mut self, deadline: Option<f64>) -> Recv;
    /// Seconds since some start, on the link's clock.
    fn now(&self) -> f64;
    /// At most this many control steps between two looks at the commands.
    fn max_slice_steps(&self) -> usize {
        100_000
    }
}

/// When playing at a finite time factor, the worker wakes at most this often \[s\]: 50 batches a
/// second, more than the view's 20 redraws.
pub const MIN_WAKE_S: f64 = 0.02;
/// At `max` speed, the compute time between two looks at the commands and two messages \[s\].
pub const SLICE_S: f64 = 0.02;
/// Samples sent again in every delta: a re-integrated control step rewrites at most the last
/// sample before it (see `Simulation::control_step`); two leave a margin.
const RESEND: usize = 2;

/// The helmsman of a run: a script or the person at the keyboard.
enum Helm {
    Script(Box<ScriptHelmsman>),
    Manual(ManualHelm),
    /// Any orders: the replay's prescribed inputs override them.
    Replay(FixedRudder),
}

/// The manual helm: gives the orders the UI last sent.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ManualHelm {
    pub rudder_rad: f64,
    pub n_rps: Option<f64>,
}

impl Helmsman for ManualHelm {
    fn step(&mut self, _ctx: &Context, _obs: &Observation, _ev: &mut Events) -> Result<Orders, HelmError> {
        Ok(Orders { rudder_rad: self.rudder_rad, n_rps: self.n_rps, ..Orders::default() })
    }
}

impl Helmsman for Helm {
    fn init(&mut self, ctx: &Context, obs: &Observation, events: &mut Events) -> Result<(), HelmError> {
        match self {
            Helm::Script(h) => h.init(ctx, obs, events),
            Helm::Manual(h) => h.init(ctx, obs, events),
            Helm::Replay(h) => h.init(ctx, obs, events),
        }
    }
    fn step(&mut self, ctx: &Context, obs: &Observation, events: &mut Events) -> Result<Orders, HelmError> {
        match self {
            Helm::Script(h) => h.step(ctx, obs, events),
            Helm::Manual(h) => h.step(ctx, obs, events),
            Helm::Replay(h) => h.step(ctx, obs, events),
        }
    }
}

struct Prepared {
    ship: Ship,
    approach: Approach,
    cfg: RunConfig,
    helm: Helm,
    script: Option<String>,
    params: Vec<(String, String)>,
    measured: Option<Measured>,
}

/// Loads the ship, compiles the script, settles the run settings (as `helmsman run` does).
fn prepare(spec: &RunSpec) -> Result<Prepared, RunError> {
    let ship = match &spec.ship {
        Source::Embedded { name, text } => Ship::from_toml(name, text, &spec.ship_overrides),
        Source::File(p) => Ship::load(p, &spec.ship_overrides),
    }
    .map_err(|e| RunError::Ship(e.to_string()))?;
    let s = &spec.settings;
    let (helm, script, params) = match &spec.helm {
        HelmSpec::Replay(source) => return prepare_replay(ship, source),
        HelmSpec::Script { source, params } => {
            let (name, text) = match source {
                Source::Embedded { name, text } => (name.to_string(), text.to_string()),
                Source::File(p) => {
                    let text = std::fs::read_to_string(p)
                        .map_err(|e| RunError::Other(format!("cannot read script {}: {e}", p.display())))?;
                    (p.display().to_string(), text)
                }
            };
            let inputs = match &s.input {
                Some(p) => {
                    let text = std::fs::read_to_string(p)
                        .map_err(|e| RunError::Other(format!("cannot read --input {}: {e}", p.display())))?;
                    Some(
                        RecordedInputs::from_csv(&text)
                            .map_err(|e| RunError::Other(format!("{}: {e}", p.display())))?,
                    )
                }
                None => None,
            };
            let h = ScriptHelmsman::compile(&name, &text, params, inputs).map_err(RunError::Script)?;
            let read = h.params().to_vec();
            (Helm::Script(Box::new(h)), Some(name), read)
        }
        HelmSpec::Manual { rudder_rad, n_rps } => {
            (Helm::Manual(ManualHelm { rudder_rad: *rudder_rad, n_rps: *n_rps }), None, Vec::new())
        }
    };
    s.check_control_step(&ship).map_err(|e| RunError::Other(format!("{e:#}")))?;
    let cfg = s.run_config(&ship);
    let approach = solve_approach(&ship, cfg.speed_mps).map_err(|e| RunError::Other(format!("{}: {e}", ship.name)))?;
    cfg.check_steps(&ship, approach.speed_mps).map_err(RunError::Other)?;
    Ok(Prepared { ship, approach, cfg, helm, script, params, measured: None })
}

/// Imports the measured file (checked against the ship, as `helmsman compare` does) and sets
/// up its replay.
fn prepare_replay(ship: Ship, source: &MeasuredSource) -> Result<Prepared, RunError> {
    let format = Format::resolve(&source.format).map_err(|e| RunError::Measured(e.to_string()))?;
    let m = import(&source.path, &format, &ShipLimits::of(&ship)).map_err(|e| RunError::Measured(e.to_string()))?;
    let cfg = replay_config(&ship, &m).map_err(|e| RunError::Measured(format!("{}: {e}", m.file)))?;
    let approach = solve_approach(&ship, cfg.speed_mps)
        .map_err(|e| RunError::Other(format!("{}: the replay has no approach condition: {e}", ship.name)))?;
    let helm = Helm::Replay(FixedRudder(0.0));
    Ok(Prepared { ship, approach, cfg, helm, script: None, params: Vec::new(), measured: Some(m) })
}

/// Keeps track of what the UI has of the record.
struct Outbox {
    samples: usize,
    marks: usize,
    logs: usize,
    orders: Vec<OrderChange>,
    slip: bool,
    end_sent: bool,
}

impl Outbox {
    fn new(rec: &Record) -> Outbox {
        Outbox {
            samples: rec.samples.len(),
            marks: rec.marks.len(),
            logs: rec.logs.len(),
            orders: rec.orders.clone(),
            slip: rec.slip_clamped,
            end_sent: false,
        }
    }

    /// What changed, or `None` if nothing did.
    fn delta(&mut self, rec: &Record, ended: bool) -> Option<Delta> {
        let changed = rec.samples.len() != self.samples
            || rec.marks.len() != self.marks
            || rec.logs.len() != self.logs
            || rec.orders != self.orders
            || rec.slip_clamped != self.slip
            || (ended && !self.end_sent);
        if !changed {
            return None;
        }
        let from = self.samples.saturating_sub(RESEND).min(rec.samples.len());
        let d = Delta {
            from,
            samples: rec.samples[from..].to_vec(),
            marks: rec.marks[self.marks.min(rec.marks.len())..].to_vec(),
            logs: rec.logs[self.logs.min(rec.logs.len())..].to_vec(),
            orders: (rec.orders != self.orders).then(|| rec.orders.clone()),
            slip_clamped: rec.slip_clamped,
            end: (ended && !self.end_sent).then(|| rec.end.clone()),
        };
        self.samples = rec.samples.len();
        self.marks = rec.marks.len();
        self.logs = rec.logs.len();
        self.orders.clone_from(&rec.orders);
        self.slip = rec.slip_clamped;
        self.end_sent |= ended;
        Some(d)
    }
}

/// Sim time against wall time at a time factor, from the instant of the last (re)start.
#[derive(Debug, Clone, Copy)]
struct Pace {
    wall0: f64,
    sim0: f64,
    ratio: f64,
}

impl Pace {
    fn new(now: f64, sim_t: f64, f: TimeFactor) -> Pace {
        Pace { wall0: now, sim0: sim_t, ratio: f.ratio() }
    }
    /// The simulated time that should have been reached at wall time `now`.
    fn target(&self, now: f64) -> f64 {
        if self.ratio.is_infinite() { f64::INFINITY } else { self.sim0 + self.ratio * (now - self.wall0) }
    }
    /// The wall time at which simulated time `t` is due.
    fn due(&self, t: f64) -> f64 {
        if self.ratio.is_infinite() { self.wall0 } else { self.wall0 + (t - self.sim0) / self.ratio }
    }
}

enum Next {
    /// Start this run.
    Run(Box<RunSpec>),
    /// The run is over (or failed): wait for a command.
    Idle,
    Quit,
}

/// A replay's record carries the measured rudder as its order, so that its measures see the
/// measurement's executes (as [`crate::data::apply_orders`] does for `helmsman compare`; the
/// comparison at the end brings the record exactly to the CLI's).
struct MeasuredOrders {
    orders: RudderOrders,
    changes: Vec<OrderChange>,
}

impl MeasuredOrders {
    fn of(m: &Measured) -> MeasuredOrders {
        let orders = m.orders();
        let changes = orders.changes(|t| interpolate(&m.traces.t, &m.traces.n, t));
        MeasuredOrders { orders, changes }
    }

    fn relabel(&self, samples: &mut [Sample]) {
        for s in samples {
            s.delta_c = self.orders.at(s.t);
        }
    }
}

/// The worker loop: waits for a `Start`, runs, streams, obeys. Returns on `Shutdown` or when the
/// link closes. A panic inside a run is caught and reported as that run's failure.
pub fn worker<L: Link>(link: &mut L) {
    let mut next: Option<RunSpec> = None;
    loop {
        let spec = match next.take() {
            Some(s) => s,
            None => match link.recv(None) {
                Recv::Cmd(Command::Start(s)) => *s,
                Recv::Cmd(Command::Shutdown) | Recv::Closed => return,
                Recv::Cmd(_) | Recv::Timeout => continue,
            },
        };
        let id = spec.id;
        match catch_unwind(AssertUnwindSafe(|| run_one(spec, link))) {
            Ok(Next::Run(s)) => next = Some(*s),
            Ok(Next::Idle) => {}
            Ok(Next::Quit) => return,
            Err(panic) => {
                let what = panic
                    .downcast_ref::<&str>()
                    .map(|s| s.to_string())
                    .or_else(|| panic.downcast_ref::<String>().cloned())
                    .unwrap_or_else(|| "unknown panic".to_string());
                let error = RunError::Other(format!("internal error in the simulation (a bug): {what}"));
                if !link.send(SimMsg::Failed { id, error }) {
                    return;
                }
            }
        }
    }
}

fn run_one<L: Link>(spec: RunSpec, link: &mut L) -> Next {
    let id = spec.id;
    let p = match prepare(&spec) {
        Ok(p) => p,
        Err(error) => return if link.send(SimMsg::Failed { id, error }) { Next::Idle } else { Next::Quit },
    };
    let Prepared { ship, approach, cfg, mut helm, script, params, measured } = p;
    let mut sim = Simulation::new(&ship, approach, &cfg);
    let ok = sim.init(&mut helm);
    let rec = sim.record();
    let info = RunInfo::of(&spec, &ship, &cfg, rec, script, params, measured.as_ref());
    let replay = measured.as_ref().map(|m| Box::new(ReplayData::of(m)));
    let measured_orders = measured.as_ref().map(MeasuredOrders::of);
    let mut out = Outbox::new(rec);
    let mut first = Box::new(rec.clone());
    if let Some(o) = &measured_orders {
        o.relabel(&mut first.samples);
        first.orders.clone_from(&o.changes);
    }
    if !link.send(SimMsg::Started { id, info: Box::new(info), record: first, replay }) {
        return Next::Quit;
    }
    // A replay is compared with its measurement once, when it has ended.
    let mut to_compare = measured;
    let mut playing = spec.playing && ok;
    let mut factor = spec.factor;
    let control_dt = sim.record().control_dt_s;
    let mut pace = Pace::new(link.now(), sim.time(), factor);
    let mut flush = |sim: &Simulation, link: &mut L| -> bool {
        match out.delta(sim.record(), sim.is_ended()) {
            Some(mut delta) => {
                if let Some(o) = &measured_orders {
                    o.relabel(&mut delta.samples);
                    delta.orders = None;
                }
                link.send(SimMsg::Progress { id, delta })
            }
            None => true,
        }
    };
    if !ok && !flush(&sim, link) {
        return Next::Quit;
    }
    loop {
        if sim.is_ended()
            && let Some(m) = to_compare.take()
        {
            let comparison = Box::new(compare_replayed(&ship, &m, sim.record().clone()));
            if !link.send(SimMsg::Compared { id, comparison }) {
                return Next::Quit;
            }
        }
        let deadline = if playing && !sim.is_ended() {
            let now = link.now();
            Some(if factor == TimeFactor::Max { now } else { pace.due(sim.time() + control_dt).max(now + MIN_WAKE_S) })
        } else {
            None
        };
        match link.recv(deadline) {
            Recv::Closed => return Next::Quit,
            Recv::Timeout => {}
            Recv::Cmd(c) => {
                match c {
                    Command::Start(s) => return Next::Run(s),
                    Command::Shutdown => return Next::Quit,
                    Command::Play => {
                        if !playing {
                            playing = true;
                            pace = Pace::new(link.now(), sim.time(), factor);
                        }
                    }
                    Command::Pause => playing = false,
                    Command::Step => {
                        playing = false;
                        sim.control_step(&mut helm);
                        if !flush(&sim, link) {
                            return Next::Quit;
                        }
                    }
                    Command::Factor(f) => {
                        factor = f;
                        pace = Pace::new(link.now(), sim.time(), f);
                    }
                    Command::Manual { rudder_rad, n_rps } => {
                        if let Helm::Manual(m) = &mut helm {
                            m.rudder_rad = rudder_rad;
                            m.n_rps = n_rps;
                        }
                    }
                }
                // Look for more commands before stepping on.
                continue;
            }
        }
        if !playing || sim.is_ended() {
            continue;
        }
        play_slice(&mut sim, &mut helm, link, &pace, control_dt);
        if sim.is_ended() {
            playing = false;
        }
        if !flush(&sim, link) {
            return Next::Quit;
        }
    }
}

/// Steps the simulation on to where the pace says it should be now, in one slice: at most
/// [`Link::max_slice_steps`] control steps and about [`SLICE_S`] of wall clock, so that the
/// commands are looked at again soon even at `max`.
fn play_slice<L: Link>(sim: &mut Simulation, helm: &mut Helm, link: &L, pace: &Pace, control_dt: f64) {
    let start = link.now();
    let target = pace.target(start);
    let max_steps = link.max_slice_steps();
    let mut n = 0usize;
    while n < max_steps && sim.time() + 0.5 * control_dt <= target {
        if !sim.control_step(helm) {
            break;
        }
        n += 1;
        if n.is_multiple_of(64) && link.now() - start > SLICE_S {
            break;
        }
    }
}

impl RunInfo {
    /// The facts of a run about to start: its ship, its settings as settled (`rec` holds the
    /// approach and the steps), its script with the parameters read, the file it replays.
    fn of(
        spec: &RunSpec,
        ship: &Ship,
        cfg: &RunConfig,
        rec: &Record,
        script: Option<String>,
        params: Vec<(String, String)>,
        measured: Option<&Measured>,
    ) -> RunInfo {
        RunInfo {
            ship: ship.name.clone(),
            condition: ship.condition.clone(),
            ship_source: spec.ship.name(),
            l_m: ship.l,
            b_m: ship.b,
            scale: ship.scale,
            u0_mps: rec.approach_speed_mps,
            n0_rps: rec.approach_rps,
            max_rudder_rad: ship.rudder.max_rad,
            has_roll: ship.roll.is_some(),
            dt_s: rec.dt_s,
            control_dt_s: rec.control_dt_s,
            duration_s: cfg.duration_s,
            engine: ship.engine.clone(),
            power_limit_scale: ship.effects.power_limit_scale,
            script,
            params,
            replay_of: measured.map(|m| m.file.clone()),
        }
    }
}

impl ReplayData {
    /// The measurement of a replay as the view draws it, with what its import repaired or noted.
    fn of(m: &Measured) -> ReplayData {
        let mut notes: Vec<String> = m.repairs.iter().map(|r| format!("repaired: {}", r.detail)).collect();
        notes.extend(m.notes.iter().cloned());
        ReplayData { file: m.file.clone(), measured: m.record(&m.orders()), notes }
    }
}

/// The link of the worker thread: channels and the real clock.
struct ThreadLink<F> {
    rx: Receiver<Command>,
    deliver: F,
    t0: Instant,
}

impl<F: FnMut(SimMsg) -> bool> Link for ThreadLink<F> {
    fn send(&mut self, msg: SimMsg) -> bool {
        (self.deliver)(msg)
    }

    fn recv(&mut self, deadline: Option<f64>) -> Recv {
        let got = match deadline {
            None => self.rx.recv().map_err(|_| RecvTimeoutError::Disconnected),
            Some(d) => {
                let wait = d - self.now();
                if wait > 0.0 {
                    self.rx.recv_timeout(std::time::Duration::from_secs_f64(wait))
                } else {
                    self.rx.try_recv().map_err(|e| match e {
                        TryRecvError::Empty => RecvTimeoutError::Timeout,
                        TryRecvError::Disconnected => RecvTimeoutError::Disconnected,
                    })
                }
            }
        };
        match got {
            Ok(c) => Recv::Cmd(c),
            Err(RecvTimeoutError::Timeout) => Recv::Timeout,
            Err(RecvTimeoutError::Disconnected) => Recv::Closed,
        }
    }

    fn now(&self) -> f64 {
        self.t0.elapsed().as_secs_f64()
    }
}

/// The running worker thread.
pub struct SimHandle {
    tx: Sender<Command>,
    join: Option<JoinHandle<()>>,
}

impl SimHandle {
    /// Sends a command; false if the worker has gone.
    pub fn send(&self, c: Command) -> bool {
        self.tx.send(c).is_ok()
    }
}

impl Drop for SimHandle {
    fn drop(&mut self) {
        let _ = self.tx.send(Command::Shutdown);
        if let Some(j) = self.join.take() {
            let _ = j.join();
        }
    }
}

/// Starts the worker on its own thread; `deliver` hands each message to the UI (false: the UI
/// has gone, the worker stops).
pub fn spawn(deliver: impl FnMut(SimMsg) -> bool + Send + 'static) -> std::io::Result<SimHandle> {
    let (tx, rx) = mpsc::channel();
    let join = std::thread::Builder::new()
        .name("helmsman-sim".into())
        .stack_size(crate::script::limits::SCRIPT_STACK_BYTES)
        .spawn(move || {
            let mut link = ThreadLink { rx, deliver, t0: Instant::now() };
            worker(&mut link);
        })?;
    Ok(SimHandle { tx, join: Some(join) })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn factors_cycle_and_pace() {
        assert_eq!(TimeFactor::Max.next(), TimeFactor::X1);
        let p = Pace::new(10.0, 5.0, TimeFactor::X10);
        assert_eq!(p.target(11.0), 15.0);
        assert_eq!(p.due(25.0), 12.0);
        assert!(Pace::new(0.0, 0.0, TimeFactor::Max).target(0.0).is_infinite());
    }

    /// The workbench refuses a control step shorter than the integration step, as `helmsman run`
    /// does, instead of running at the integration step unasked.
    #[test]
    fn a_control_step_shorter_than_the_integration_step_is_refused() {
        let ship = crate::cli::STANDARD_SHIPS[0];
        let spec = |control_dt: Option<f64>| RunSpec {
            id: 1,
            ship: Source::Embedded { name: ship.0, text: ship.1 },
            ship_overrides: Vec::new(),
            helm: HelmSpec::Manual { rudder_rad: 0.0, n_rps: None },
            settings: RunSettings { dt: Some(0.1), control_dt, ..Default::default() },
            playing: false,
            factor: TimeFactor::X1,
        };
        assert!(prepare(&spec(Some(0.2))).is_ok());
        match prepare(&spec(Some(0.033))) {
            Err(RunError::Other(m)) => assert!(m.contains("control"), "{m}"),
            Err(other) => panic!("another error: {other:?}"),
            Ok(_) => panic!("a 0.033 s control step under a 0.1 s integration step ran"),
        }
    }
}
