//! The workbench's state and its update: events in (keys, resizes, simulation progress, results
//! of the shell's work), state changed, effects out (commands for the worker, files to write, an
//! editor to open). No I/O, no clock: a test drives it with keys and reads its fields.

use super::catalog::{Catalog, Source};
use super::charts::ChartKind;
use super::keys::{self, Action};
use super::sim_thread::{
    Command, Delta, HelmSpec, MeasuredSource, ReplayData, RunError, RunInfo, RunSpec, SimMsg, TimeFactor,
};
use super::theme::Theme;
use crate::cli::run_cmd::RunSettings;
use crate::data::compare::Comparison;
use crate::measures::spiral::{BranchGap, SpiralCurve, branch_gap, direct_spiral, reverse_spiral};
use crate::measures::summary::{self, Kind};
use crate::measures::{
    CriteriaBuilder, Criterion, Loop, PulloutMeasures, RapidRudderMeasures, SpiralPoint, TurningMeasures,
    ZigzagMeasures, pullouts, rapid_rudder, spiral_loop, turning, zigzag,
};
use crate::sim::{EndReason, Record};
use crate::units::{rad, rpm_to_rps, rps_to_rpm};
use crossterm::event::{KeyCode, KeyEvent, KeyEventKind, KeyModifiers};
use std::path::PathBuf;

/// Smallest terminal the workbench draws in (an `ssh host helmsman` default window).
pub const MIN_COLS: u16 = 80;
pub const MIN_ROWS: u16 = 24;

/// How chart lines are drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum MarkerKind {
    /// Braille dots: 2×4 per cell, the finest.
    #[default]
    Braille,
    /// Half blocks: 1×2 per cell, for fonts without Braille.
    Halfblock,
}

impl MarkerKind {
    pub fn marker(self) -> ratatui::symbols::Marker {
        match self {
            MarkerKind::Braille => ratatui::symbols::Marker::Braille,
            MarkerKind::Halfblock => ratatui::symbols::Marker::HalfBlock,
        }
    }
}

/// Who steers the next run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum HelmMode {
    Script,
    Manual,
    /// The measured file's rudder and rpm ([`App::measured`]), replayed over its measurement.
    Replay,
}

/// A popup over the view.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Overlay {
    None,
    Help,
    Ships { selected: usize },
    Scripts { selected: usize },
    Measured { selected: usize },
}

/// Where the keys go besides the main view.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Focus {
    Main,
    /// The parameter list of the side panel; `editing` holds the value being typed.
    Params {
        selected: usize,
        editing: Option<String>,
    },
}

/// The small layout shows one of these below the track.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Lower {
    Chart(ChartKind),
    Log,
}

impl Lower {
    const ALL: [Lower; 5] = [
        Lower::Chart(ChartKind::Heading),
        Lower::Chart(ChartKind::Roll),
        Lower::Chart(ChartKind::Rpm),
        Lower::Chart(ChartKind::Speed),
        Lower::Log,
    ];
    fn shift(self, by: isize) -> Lower {
        let n = Self::ALL.len() as isize;
        let i = Self::ALL.iter().position(|l| *l == self).unwrap_or(0) as isize;
        Self::ALL[(i + by).rem_euclid(n) as usize]
    }
}

/// The orders of the manual helm in display units.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ManualOrders {
    /// Rudder order \[deg\], + starboard.
    pub rudder_deg: f64,
    /// Propeller order \[rpm\]; `None`: the approach rpm.
    pub rpm: Option<f64>,
}

/// The IMO criteria of a standard manoeuvre (MSC.137(76)).
#[derive(Debug, Clone, PartialEq)]
pub struct Verdict {
    pub manoeuvre: &'static str,
    pub criteria: Vec<Criterion>,
}

impl Verdict {
    pub fn pass(&self) -> bool {
        self.criteria.iter().all(|c| c.pass)
    }
}

/// The measures of a record so far (MODEL.md §11): what the side panel shows. Only the measures
/// of the record's kind of manoeuvre are there, as `helmsman run` reports them
/// ([`summary::summary`]): a spiral has no zig-zag "overshoot", a pull-out none either.
#[derive(Debug, Clone, PartialEq)]
pub struct Measures {
    /// The kind of manoeuvre the rudder orders so far describe ([`summary::kind`]).
    pub kind: Kind,
    /// A zig-zag's measures, once it has an overshoot.
    pub zigzag: Option<ZigzagMeasures>,
    /// A turning circle's (or pull-out's) measures, once it has an advance.
    pub turning: Option<TurningMeasures>,
    /// A turn's pull-outs.
    pub pullouts: Vec<PulloutMeasures>,
    /// A rapid rudder action's heel measures.
    pub rapid: Option<RapidRudderMeasures>,
    /// A spiral's steady points (direct spiral; for [`Kind::ReverseSpiral`] a reverse spiral's,
    /// between its marks), once there are three.
    pub spiral: Vec<SpiralPoint>,
    /// The spiral's instability loop, when it has one.
    pub spiral_loop: Option<Loop>,
    /// Without a loop width: where the branches meet at one step turning opposite ways.
    pub spiral_gap: Option<BranchGap>,
    /// Reverse-spiral intervals left out because the rudder sat at its stop.
    pub spiral_points_at_rudder_stop: usize,
    /// Spiral attempts left out because they were still changing (held too short).
    pub spiral_points_unsteady: usize,
    pub verdict: Option<Verdict>,
    /// Largest heel \[deg\]; NaN for a run that blew up.
    pub max_heel_deg: f64,
}

impl Default for Measures {
    fn default() -> Measures {
        Measures {
            kind: Kind::Other,
            zigzag: None,
            turning: None,
            pullouts: Vec::new(),
            rapid: None,
            spiral: Vec::new(),
            spiral_loop: None,
            spiral_gap: None,
            spiral_points_at_rudder_stop: 0,
            spiral_points_unsteady: 0,
            verdict: None,
            max_heel_deg: 0.0,
        }
    }
}

/// Tolerance on the rudder angle and the check angle for a zig-zag or a turn to count as the
/// IMO standard one \[deg\].
const STANDARD_TOLERANCE_DEG: f64 = 0.5;

impl Measures {
    /// The measures of a record, as `measures::summary` finds them (the same classification and
    /// the same filters).
    pub fn of(rec: &Record) -> Measures {
        let kind = summary::kind(rec);
        let z = (kind == Kind::Zigzag)
            .then(|| zigzag(rec))
            .flatten()
            .filter(|z| !z.overshoots_deg.is_empty() || z.unfinished_overshoot_deg.is_some());
        let t = (kind == Kind::Turning).then(|| turning(rec)).flatten().filter(|t| t.advance_m.is_some());
        let near = |a: f64, b: f64| (a - b).abs() <= STANDARD_TOLERANCE_DEG;
        let b = CriteriaBuilder::for_record(rec);
        let verdict = if let Some(z) = &z {
            let checks_ok = |x: f64| z.check_angles_deg.iter().all(|c| near(*c, x));
            if near(z.rudder_deg, 10.0) && checks_ok(10.0) {
                Some(Verdict { manoeuvre: "10°/10° zig-zag", criteria: b.zigzag10(z).build() })
            } else if near(z.rudder_deg, 20.0) && checks_ok(20.0) {
                Some(Verdict { manoeuvre: "20°/20° zig-zag", criteria: b.zigzag20(z).build() })
            } else {
                None
            }
        } else if let Some(t) = &t {
            near(t.rudder_deg.abs(), 35.0)
                .then(|| Verdict { manoeuvre: "35° turning circle", criteria: b.turning(t).build() })
        } else {
            None
        };
        // A direct spiral holds orders; a reverse one holds commanded rates between marks.
        // Fewer than three points are no spiral curve.
        let SpiralCurve { points: mut spiral, at_rudder_stop, unsteady } = match kind {
            Kind::Spiral => direct_spiral(rec),
            Kind::ReverseSpiral => reverse_spiral(rec),
            _ => SpiralCurve::default(),
        };
        if spiral.len() < 3 {
            spiral.clear();
        }
        let spiral_loop = spiral_loop(&spiral);
        Measures {
            kind,
            verdict: verdict.filter(|v| !v.criteria.is_empty()),
            zigzag: z,
            turning: t,
            pullouts: if kind == Kind::Turning { pullouts(rec) } else { Vec::new() },
            rapid: (kind == Kind::RapidRudder).then(|| rapid_rudder(rec)).flatten(),
            spiral_gap: if spiral_loop.is_none() { branch_gap(&spiral) } else { None },
            spiral_loop,
            spiral,
            spiral_points_at_rudder_stop: at_rudder_stop,
            spiral_points_unsteady: unsteady,
            // A run that blew up has no measures, its heel included (NaN: not shown).
            max_heel_deg: if crate::measures::diverged(rec) {
                f64::NAN
            } else {
                rec.samples.iter().map(|s| s.phi.abs()).fold(0.0, f64::max).to_degrees()
            },
        }
    }
}

/// The run on screen.
#[derive(Debug, Clone)]
pub struct RunView {
    pub id: u64,
    pub info: RunInfo,
    pub record: Record,
    pub ended: bool,
    /// The measures of the record as it was at `measured` (samples, marks, order changes).
    pub measures: Measures,
    measured: (usize, usize, usize),
}

/// The measures are recomputed when the record has grown by this fraction since they were
/// last (or has new marks or orders, or has ended): cheap for a long run, whose measures cost
/// milliseconds (8 ms at 60 000 samples), and at most a few samples late for a short one.
const REMEASURE_GROWTH: usize = 200;

impl RunView {
    pub fn new(id: u64, info: RunInfo, record: Record) -> RunView {
        let mut r = RunView { id, info, record, ended: false, measures: Measures::default(), measured: (0, 0, 0) };
        r.remeasure();
        r
    }

    fn remeasure(&mut self) {
        self.measures = Measures::of(&self.record);
        if !self.info.has_roll {
            // No roll model: no heel to show ("max heel 0.0°" was shown for the Esso Osaka).
            self.measures.max_heel_deg = f64::NAN;
        }
        self.measured = (self.record.samples.len(), self.record.marks.len(), self.record.orders.len());
    }

    /// Recomputes the measures if they are out of date by the rule of [`REMEASURE_GROWTH`].
    fn update_measures(&mut self) {
        let (n, marks, orders) = self.measured;
        let r = &self.record;
        let grown = r.samples.len().abs_diff(n) >= (n / REMEASURE_GROWTH).max(1);
        if self.ended || grown || r.marks.len() != marks || r.orders.len() != orders {
            self.remeasure();
        }
    }

    pub fn time(&self) -> f64 {
        self.record.samples.last().map_or(0.0, |s| s.t)
    }

    /// The script error that ended the run, if it did.
    pub fn script_error(&self) -> Option<&str> {
        (self.ended && self.record.end.reason == EndReason::ScriptError).then_some(self.record.end.message.as_str())
    }
}

/// The measurement of the replay on screen and, once the replay has ended, the comparison.
#[derive(Debug, Clone)]
pub struct ReplayView {
    pub file: String,
    /// Drawn over the simulated run on the track and every chart.
    pub measured: Record,
    /// The measures of the measurement, shown beside the simulation's.
    pub measures: Measures,
    /// What the import repaired or noted.
    pub notes: Vec<String>,
    /// Simulation against measurement, as `helmsman compare` reports it: per-channel
    /// statistics, the disagreement windows (shaded on the charts) and the measures side by side.
    pub comparison: Option<Box<Comparison>>,
}

impl ReplayView {
    fn new(d: ReplayData) -> ReplayView {
        ReplayView {
            measures: Measures::of(&d.measured),
            file: d.file,
            measured: d.measured,
            notes: d.notes,
            comparison: None,
        }
    }

    /// The disagreement windows \[s\], once known.
    pub fn windows(&self) -> Vec<(f64, f64)> {
        self.comparison.as_ref().map_or_else(Vec::new, |c| c.windows.iter().map(|w| (w.t_start_s, w.t_end_s)).collect())
    }
}

/// A run kept for comparison.
#[derive(Debug, Clone)]
pub struct Pinned {
    pub label: String,
    pub info: RunInfo,
    pub record: Record,
    pub measures: Measures,
}

/// What the update asks the shell to do.
#[derive(Debug, Clone)]
pub enum Effect {
    Sim(Command),
    /// Write the current run's record as CSV and its charts as SVG, new files in the working
    /// directory; answer with [`Event::Saved`].
    Save,
    /// Copy a built-in script into the working directory to edit it; answer with
    /// [`Event::ScriptCopied`].
    CopyScript {
        name: String,
        text: String,
    },
    /// Open the file in `$VISUAL`/`$EDITOR`; answer with [`Event::EditorDone`].
    Edit(PathBuf),
}

/// What happens to the workbench.
#[derive(Debug, Clone)]
pub enum Event {
    Key(KeyEvent),
    Resize(u16, u16),
    Sim(SimMsg),
    /// The files written for [`Effect::Save`], or why not.
    Saved(Result<Vec<PathBuf>, String>),
    ScriptCopied(Result<PathBuf, String>),
    EditorDone(Result<(), String>),
    /// The script file on disk changed (saved from the editor): re-run.
    ScriptChanged(PathBuf),
    /// The terminal's input is gone.
    InputClosed,
    /// A signal from outside (SIGTERM, SIGHUP, SIGINT, SIGQUIT): quit, restoring the terminal.
    Signal(i32),
}

/// How the workbench starts.
#[derive(Debug, Clone)]
pub struct AppConfig {
    pub ship: usize,
    pub script: usize,
    pub ship_overrides: Vec<(String, String)>,
    pub params: Vec<(String, String)>,
    pub settings: RunSettings,
    pub marker: MarkerKind,
    pub theme: Theme,
    pub factor: TimeFactor,
    /// Start the first run playing.
    pub autoplay: bool,
    pub size: (u16, u16),
    /// Replay this measured file instead of running the script.
    pub measured: Option<MeasuredSource>,
}

impl AppConfig {
    /// The embedded default (the Otello in ballast, a 10°/10° zig-zag) at 100×, playing.
    pub fn default_for(catalog: &Catalog) -> AppConfig {
        AppConfig {
            ship: catalog.embedded_ship(crate::cli::DEFAULT_SHIP).unwrap_or(0),
            script: catalog.embedded_script(crate::cli::DEFAULT_SCRIPT).unwrap_or(0),
            ship_overrides: Vec::new(),
            params: Vec::new(),
            settings: RunSettings::default(),
            marker: MarkerKind::Braille,
            theme: Theme::default(),
            factor: TimeFactor::X100,
            autoplay: true,
            size: (MIN_COLS, MIN_ROWS),
            measured: None,
        }
    }
}

/// The whole state of the workbench.
#[derive(Debug, Clone)]
pub struct App {
    pub catalog: Catalog,
    pub ship: usize,
    pub script: usize,
    pub ship_overrides: Vec<(String, String)>,
    /// Parameter overrides of the current script.
    pub params: Vec<(String, String)>,
    pub settings: RunSettings,
    pub helm: HelmMode,
    pub manual: ManualOrders,
    pub run: Option<RunView>,
    /// The id of the run asked for last; messages of other runs are stale.
    pub run_id: u64,
    /// Why the current run could not start.
    pub failure: Option<RunError>,
    /// The error view was closed (Esc).
    pub error_hidden: bool,
    pub pinned: Option<Pinned>,
    /// The measured file replayed under [`HelmMode::Replay`].
    pub measured: Option<MeasuredSource>,
    /// The measurement and comparison of the replay on screen.
    pub replay: Option<ReplayView>,
    pub playing: bool,
    pub factor: TimeFactor,
    pub overlay: Overlay,
    pub focus: Focus,
    pub lower: Lower,
    /// A one-line message in the hint bar, until the next key.
    pub status: Option<String>,
    pub marker: MarkerKind,
    pub theme: Theme,
    pub size: (u16, u16),
    pub quit: bool,
    autoplay: bool,
    effects: Vec<Effect>,
    dirty: bool,
}

impl App {
    /// A workbench that asks for its first run (an [`Effect::Sim`] `Start`).
    pub fn new(catalog: Catalog, cfg: AppConfig) -> App {
        let mut app = App {
            ship: cfg.ship.min(catalog.ships.len().saturating_sub(1)),
            script: cfg.script.min(catalog.scripts.len().saturating_sub(1)),
            catalog,
            ship_overrides: cfg.ship_overrides,
            params: cfg.params,
            settings: cfg.settings,
            helm: if cfg.measured.is_some() { HelmMode::Replay } else { HelmMode::Script },
            measured: cfg.measured,
            replay: None,
            manual: ManualOrders::default(),
            run: None,
            run_id: 0,
            failure: None,
            error_hidden: false,
            pinned: None,
            playing: false,
            factor: cfg.factor,
            overlay: Overlay::None,
            focus: Focus::Main,
            lower: Lower::Chart(ChartKind::Heading),
            status: None,
            marker: cfg.marker,
            theme: cfg.theme,
            size: cfg.size,
            quit: false,
            autoplay: cfg.autoplay,
            effects: Vec::new(),
            dirty: true,
        };
        app.start_run();
        app
    }

    /// The effects asked for since the last call.
    pub fn take_effects(&mut self) -> Vec<Effect> {
        std::mem::take(&mut self.effects)
    }

    /// Whether the screen is out of date.
    pub fn dirty(&self) -> bool {
        self.dirty
    }

    pub fn mark_drawn(&mut self) {
        self.dirty = false;
    }

    /// Simulated time of the run on screen \[s\].
    pub fn time(&self) -> f64 {
        self.run.as_ref().map_or(0.0, RunView::time)
    }

    pub fn ship_source(&self) -> Option<&Source> {
        self.catalog.ships.get(self.ship).map(|e| &e.source)
    }

    pub fn script_source(&self) -> Option<&Source> {
        self.catalog.scripts.get(self.script).map(|e| &e.source)
    }

    /// The parameters to show and edit: those the script read (with their values), else the
    /// overrides.
    pub fn param_list(&self) -> Vec<(String, String)> {
        let read = self.run.as_ref().map(|r| r.info.params.clone()).unwrap_or_default();
        let mut list = if read.is_empty() { self.params.clone() } else { read };
        for (k, v) in &self.params {
            match list.iter_mut().find(|(n, _)| n == k) {
                Some(e) => e.1.clone_from(v),
                None => list.push((k.clone(), v.clone())),
            }
        }
        list
    }

    /// The error the view shows, a failed start or a script error that ended the run: its
    /// title, text and what the user can do about it.
    pub fn error_text(&self) -> Option<(String, String, &'static str)> {
        if let Some(e) = &self.failure {
            return Some((e.title().to_string(), e.to_string(), e.hint()));
        }
        let script_error = self.run.as_ref().and_then(|r| r.script_error());
        script_error.map(|m| ("Script error".to_string(), m.to_string(), super::sim_thread::SCRIPT_ERROR_HINT))
    }

    pub fn shows_error(&self) -> bool {
        !self.error_hidden && self.error_text().is_some()
    }

    pub fn update(&mut self, ev: Event) {
        match ev {
            Event::Key(k) => {
                // Key releases and repeats reported by some terminals are not presses.
                if k.kind == KeyEventKind::Release {
                    return;
                }
                self.dirty = true;
                self.key(k);
            }
            Event::Resize(w, h) => {
                self.size = (w, h);
                self.dirty = true;
            }
            Event::Sim(m) => self.sim(m),
            Event::Saved(r) => {
                self.status = Some(match r {
                    Ok(paths) => format!(
                        "saved {}",
                        paths.iter().map(|p| p.display().to_string()).collect::<Vec<_>>().join(", ")
                    ),
                    Err(e) => format!("not saved: {e}"),
                });
                self.dirty = true;
            }
            Event::ScriptCopied(r) => {
                match r {
                    Ok(path) => {
                        if let Some(i) = self.catalog.find_or_add_script(&path) {
                            self.script = i;
                        }
                        self.status = Some(format!("editing a copy of the built-in script: {}", path.display()));
                        self.effects.push(Effect::Edit(path));
                        self.start_run();
                    }
                    Err(e) => self.status = Some(format!("cannot copy the script: {e}")),
                }
                self.dirty = true;
            }
            Event::EditorDone(r) => {
                if let Err(e) = r {
                    self.status = Some(e);
                }
                self.dirty = true;
            }
            Event::ScriptChanged(path) => {
                if self.helm == HelmMode::Script && self.script_source().and_then(Source::path) == Some(path.as_path())
                {
                    self.status = Some(format!("{} changed: re-run", path.display()));
                    self.start_run();
                }
            }
            Event::InputClosed | Event::Signal(_) => self.quit = true,
        }
    }

    fn sim(&mut self, m: SimMsg) {
        match m {
            SimMsg::Started { id, info, record, replay } if id == self.run_id => {
                self.run = Some(RunView::new(id, *info, *record));
                self.replay = replay.map(|d| ReplayView::new(*d));
                self.dirty = true;
            }
            SimMsg::Compared { id, comparison } if id == self.run_id => {
                if let Some(r) = &mut self.replay {
                    let worst = comparison.windows.first().map(|w| {
                        format!(
                            "; they disagree most at {:.0}–{:.0} s ({}, {})",
                            w.t_start_s,
                            w.t_end_s,
                            w.regime.label(),
                            w.worst_channel.key()
                        )
                    });
                    self.status = Some(format!("replay compared with {}{}", r.file, worst.unwrap_or_default()));
                    // The record exactly as `helmsman compare` measures it.
                    if let Some(run) = &mut self.run {
                        run.record = comparison.simulated_record.clone();
                        run.remeasure();
                    }
                    r.comparison = Some(comparison);
                }
                self.dirty = true;
            }
            SimMsg::Progress { id, delta } if id == self.run_id => self.progress(delta),
            SimMsg::Failed { id, error } if id == self.run_id => {
                self.failure = Some(error);
                self.error_hidden = false;
                self.playing = false;
                self.run = None;
                self.dirty = true;
            }
            _ => {} // a message of a run that has been replaced
        }
    }

    fn progress(&mut self, delta: Delta) {
        let Some(run) = &mut self.run else { return };
        let ended = delta.end.is_some();
        delta.apply(&mut run.record);
        run.ended |= ended;
        run.update_measures();
        if ended {
            self.playing = false;
            if run.record.end.reason == EndReason::ScriptError {
                self.error_hidden = false;
            }
        }
        self.dirty = true;
    }

    /// Asks the worker for a new run from the current choices.
    pub fn start_run(&mut self) {
        self.run_id += 1;
        self.run = None;
        self.replay = None;
        self.failure = None;
        self.error_hidden = false;
        let helm = match self.helm {
            HelmMode::Script => HelmSpec::Script {
                source: self.script_source().cloned().unwrap_or(Source::Embedded { name: "none", text: "" }),
                params: self.params.clone(),
            },
            HelmMode::Manual => {
                HelmSpec::Manual { rudder_rad: rad(self.manual.rudder_deg), n_rps: self.manual.rpm.map(rpm_to_rps) }
            }
            HelmMode::Replay => match &self.measured {
                Some(m) => HelmSpec::Replay(m.clone()),
                None => {
                    self.helm = HelmMode::Script;
                    return self.start_run();
                }
            },
        };
        let spec = RunSpec {
            id: self.run_id,
            ship: self.ship_source().cloned().unwrap_or(Source::Embedded { name: "none", text: "" }),
            ship_overrides: self.ship_overrides.clone(),
            helm,
            settings: self.settings.clone(),
            playing: self.autoplay,
            factor: self.factor,
        };
        self.playing = self.autoplay;
        self.effects.push(Effect::Sim(Command::Start(Box::new(spec))));
        self.dirty = true;
    }

    fn key(&mut self, k: KeyEvent) {
        if keys::is_ctrl_c(&k) {
            self.quit = true;
            return;
        }
        self.status = None;
        if let Focus::Params { selected, editing: Some(text) } = &mut self.focus {
            let sel = *selected;
            match k.code {
                KeyCode::Enter => {
                    let value = text.trim().to_string();
                    self.focus = Focus::Params { selected: sel, editing: None };
                    if let Some((name, _)) = self.param_list().get(sel) {
                        match self.params.iter_mut().find(|(n, _)| n == name) {
                            Some(e) => e.1 = value,
                            None => self.params.push((name.clone(), value)),
                        }
                        self.start_run();
                    }
                }
                KeyCode::Esc => self.focus = Focus::Params { selected: sel, editing: None },
                KeyCode::Backspace => {
                    text.pop();
                }
                KeyCode::Char('u') if k.modifiers.contains(KeyModifiers::CONTROL) => text.clear(),
                KeyCode::Char(c) if !k.modifiers.contains(KeyModifiers::CONTROL) => text.push(c),
                _ => {}
            }
            return;
        }
        match self.overlay.clone() {
            Overlay::Help => {
                self.overlay = Overlay::None;
                if matches!(k.code, KeyCode::Esc | KeyCode::Enter | KeyCode::Char('?')) {
                    return;
                }
            }
            Overlay::Ships { selected } | Overlay::Scripts { selected } | Overlay::Measured { selected } => {
                let n = match self.overlay {
                    Overlay::Ships { .. } => self.catalog.ships.len(),
                    Overlay::Scripts { .. } => self.catalog.scripts.len(),
                    _ => self.catalog.measured.len(),
                };
                let sel = match k.code {
                    KeyCode::Esc | KeyCode::Char('q') => {
                        self.overlay = Overlay::None;
                        return;
                    }
                    KeyCode::Enter => {
                        match std::mem::replace(&mut self.overlay, Overlay::None) {
                            Overlay::Ships { .. } => self.ship = selected,
                            Overlay::Scripts { .. } => {
                                if self.script != selected {
                                    self.params.clear();
                                }
                                self.script = selected;
                                self.helm = HelmMode::Script;
                            }
                            _ => {
                                let Some(path) = self.catalog.measured.get(selected) else { return };
                                self.measured = Some(MeasuredSource::detect(path.clone()));
                                self.helm = HelmMode::Replay;
                            }
                        }
                        self.start_run();
                        return;
                    }
                    other => move_selection(selected, n, other),
                };
                self.overlay = match self.overlay {
                    Overlay::Ships { .. } => Overlay::Ships { selected: sel },
                    Overlay::Scripts { .. } => Overlay::Scripts { selected: sel },
                    _ => Overlay::Measured { selected: sel },
                };
                return;
            }
            Overlay::None => {}
        }
        if let Focus::Params { selected, editing: None } = self.focus {
            let list = self.param_list();
            match k.code {
                KeyCode::Esc | KeyCode::Char('p') => {
                    self.focus = Focus::Main;
                    return;
                }
                KeyCode::Enter => {
                    if let Some((_, v)) = list.get(selected) {
                        self.focus = Focus::Params { selected, editing: Some(v.clone()) };
                    }
                    return;
                }
                KeyCode::Up | KeyCode::Down | KeyCode::PageUp | KeyCode::PageDown | KeyCode::Home | KeyCode::End => {
                    self.focus =
                        Focus::Params { selected: move_selection(selected, list.len(), k.code), editing: None };
                    return;
                }
                _ => {}
            }
        }
        if let Some(a) = keys::action(&k) {
            self.act(a);
        }
    }

    fn act(&mut self, a: Action) {
        let active = self.run.as_ref().is_some_and(|r| !r.ended);
        match a {
            Action::Quit => self.quit = true,
            Action::Help => self.overlay = Overlay::Help,
            Action::PlayPause => {
                if !active {
                    self.start_run_playing();
                } else if self.playing {
                    self.playing = false;
                    self.effects.push(Effect::Sim(Command::Pause));
                } else {
                    self.playing = true;
                    self.effects.push(Effect::Sim(Command::Play));
                }
            }
            Action::Step => {
                if active {
                    self.playing = false;
                    self.effects.push(Effect::Sim(Command::Step));
                } else {
                    self.status = Some("the run has ended: r restarts it".into());
                }
            }
            Action::Restart => self.start_run_playing(),
            Action::Factor(f) => self.set_factor(f),
            Action::CycleFactor => self.set_factor(self.factor.next()),
            Action::NextChart => self.lower = self.lower.shift(1),
            Action::PrevChart => self.lower = self.lower.shift(-1),
            Action::PickShip => self.overlay = Overlay::Ships { selected: self.ship },
            Action::PickScript => self.overlay = Overlay::Scripts { selected: self.script },
            Action::Params => {
                if self.helm == HelmMode::Manual {
                    self.status = Some("the manual helm has no parameters (m: back to the script)".into());
                } else if self.helm == HelmMode::Replay {
                    self.status = Some("a replay has no parameters: the measurement gives the orders".into());
                } else if self.param_list().is_empty() {
                    self.status = Some("this script reads no parameters".into());
                } else {
                    self.focus = Focus::Params { selected: 0, editing: None };
                }
            }
            Action::EditScript => match self.script_source().cloned() {
                Some(Source::File(p)) => self.effects.push(Effect::Edit(p)),
                Some(Source::Embedded { name, text }) => {
                    self.effects.push(Effect::CopyScript { name: name.to_string(), text: text.to_string() })
                }
                None => {}
            },
            Action::PickMeasured => {
                if self.catalog.measured.is_empty() {
                    self.status =
                        Some("no measured files here (*.csv, *.dat, data/): start with --measured FILE".into());
                } else {
                    let current =
                        self.measured.as_ref().and_then(|m| self.catalog.measured.iter().position(|p| p == &m.path));
                    self.overlay = Overlay::Measured { selected: current.unwrap_or(0) };
                }
            }
            Action::Manual => {
                if self.helm == HelmMode::Manual {
                    self.helm = HelmMode::Script;
                    self.status = Some("the script steers again".into());
                } else {
                    self.helm = HelmMode::Manual;
                    self.manual = ManualOrders::default();
                    // A person steers in real time.
                    self.factor = TimeFactor::X1;
                    self.status = Some("manual helm: ← → rudder, ↓ midships, + - rpm".into());
                }
                self.start_run_playing();
            }
            Action::Rudder(d) => self.steer(|m, max| m.rudder_deg = (m.rudder_deg + f64::from(d)).clamp(-max, max)),
            Action::Midships => self.steer(|m, _| m.rudder_deg = 0.0),
            Action::Rpm(dir) => {
                let Some(run) = &self.run else { return };
                let n0 = rps_to_rpm(run.info.n0_rps);
                let step = (0.05 * n0).round().max(1.0);
                let max = run.info.engine.as_ref().map_or(f64::INFINITY, |e| rps_to_rpm(e.max_rps()));
                self.steer(|m, _| m.rpm = Some((m.rpm.unwrap_or(n0) + f64::from(dir) * step).clamp(0.0, max)));
            }
            Action::Pin => {
                if self.pinned.take().is_some() {
                    self.status = Some("unpinned".into());
                } else if let Some(r) = self.run.as_ref().filter(|r| r.record.samples.len() > 1) {
                    let label = run_label(r, &self.params);
                    self.status = Some(format!("pinned {label}: the next run is drawn over it"));
                    self.pinned = Some(Pinned {
                        label,
                        info: r.info.clone(),
                        record: r.record.clone(),
                        measures: r.measures.clone(),
                    });
                } else {
                    self.status = Some("nothing to pin yet".into());
                }
            }
            Action::Save => {
                if self.run.as_ref().is_some_and(|r| !r.record.samples.is_empty()) {
                    self.effects.push(Effect::Save);
                } else {
                    self.status = Some("nothing to save yet".into());
                }
            }
            Action::Dismiss => {
                if self.shows_error() {
                    self.error_hidden = true;
                }
                if self.focus != Focus::Main {
                    self.focus = Focus::Main;
                }
            }
        }
    }

    fn start_run_playing(&mut self) {
        let keep = self.autoplay;
        self.autoplay = true;
        self.start_run();
        self.autoplay = keep;
    }

    fn set_factor(&mut self, f: TimeFactor) {
        self.factor = f;
        self.effects.push(Effect::Sim(Command::Factor(f)));
    }

    /// Changes the manual orders (clamped to the steering gear's limit) and sends them.
    fn steer(&mut self, change: impl FnOnce(&mut ManualOrders, f64)) {
        if self.helm != HelmMode::Manual {
            self.status = Some("steering needs the manual helm: press m".into());
            return;
        }
        let max = self.run.as_ref().map_or(35.0, |r| r.info.max_rudder_rad.to_degrees());
        change(&mut self.manual, max);
        self.effects.push(Effect::Sim(Command::Manual {
            rudder_rad: rad(self.manual.rudder_deg),
            n_rps: self.manual.rpm.map(rpm_to_rps),
        }));
    }
}

/// A run's name for the pinned legend: ship, script and the parameters set.
pub fn run_label(r: &RunView, overrides: &[(String, String)]) -> String {
    let helm = r.info.script.clone().unwrap_or_else(|| "manual".into());
    if let Some(file) = &r.info.replay_of {
        return format!("{} · replay of {file}", r.info.ship);
    }
    let params: Vec<String> = overrides.iter().map(|(k, v)| format!("{k}={v}")).collect();
    if params.is_empty() {
        format!("{} · {helm}", r.info.ship)
    } else {
        format!("{} · {helm} {}", r.info.ship, params.join(" "))
    }
}

fn move_selection(sel: usize, n: usize, code: KeyCode) -> usize {
    if n == 0 {
        return 0;
    }
    let page = 10;
    match code {
        KeyCode::Up => sel.saturating_sub(1),
        KeyCode::Down => (sel + 1).min(n - 1),
        KeyCode::PageUp => sel.saturating_sub(page),
        KeyCode::PageDown => (sel + page).min(n - 1),
        KeyCode::Home => 0,
        KeyCode::End => n - 1,
        _ => sel.min(n - 1),
    }
}
