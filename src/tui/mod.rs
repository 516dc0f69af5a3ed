//! The terminal workbench (issue 4): live track, heading, roll, rpm and speed charts, driven by
//! scripts or by hand, usable over SSH.
//!
//! The Elm architecture: [`app::App`] is the state, [`app::Event`]s update it, [`ui::render`]
//! draws it as a pure function. The simulation runs on its own thread ([`sim_thread`]) and
//! streams what the record gained; a second thread reads the terminal. Both send [`app::Event`]s
//! to this module's loop, the only owner of the state and the only part that does I/O: it draws
//! at most [`FRAME`] apart and only when something changed, carries out the app's effects (save,
//! edit), and watches the script file.
//!
//! The terminal is always restored: on quitting, on an error, on a panic (a hook restores it
//! before the message is printed), and on SIGTERM, SIGHUP, SIGINT and SIGQUIT from outside (a
//! thread turns them into an event, and the workbench quits as on `q`, exiting 128 + the
//! signal's number). Ctrl-C is a key in raw mode and quits.

pub mod app;
pub mod catalog;
pub mod charts;
pub mod headless;
pub mod keys;
pub mod sim_thread;
pub mod svg;
pub mod theme;
pub mod track;
pub mod ui;

use crate::cli::run_cmd::RunSettings;
use crate::cli::{ShipArgs, parse_pairs};
use crate::io::atomic::write_atomic;
use crate::io::record_csv;
use anyhow::{Context as _, Result, anyhow, bail};
use app::{App, AppConfig, Effect, Event, HelmMode, MarkerKind};
use catalog::{Catalog, Source};
use crossterm::event::{self as cevent, Event as CEvent};
use crossterm::terminal::{
    Clear, ClearType, EnterAlternateScreen, LeaveAlternateScreen, disable_raw_mode, enable_raw_mode,
};
use crossterm::{cursor, execute};
use ratatui::Terminal;
use ratatui::backend::CrosstermBackend;
use sim_thread::{MeasuredSource, SimHandle, TimeFactor};
use std::io::{IsTerminal, Stdout};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::mpsc::{self, RecvTimeoutError, Sender};
use std::sync::{Arc, Condvar, Mutex, OnceLock};
use std::thread::ThreadId;
use std::time::{Duration, Instant, SystemTime};

/// Shortest interval between two frames: at most 20 redraws a second.
pub const FRAME: Duration = Duration::from_millis(50);
/// How often the script file is checked for changes.
pub const WATCH_INTERVAL: Duration = Duration::from_millis(500);
/// With this variable set, the key `!` panics on the UI thread: the end-to-end test checks that
/// a panic restores the terminal. Not for anything else.
#[doc(hidden)]
pub const TEST_PANIC_ENV: &str = "HELMSMAN_TUI_TEST_PANIC";

/// The ship of the MARIN free-running KVLCC2 records (DATA.md §3).
const MARIN_SHIP: &str = "kvlcc2_marin.toml";

/// How long the input thread waits for a key before it looks whether it should pause.
const INPUT_POLL: Duration = Duration::from_millis(250);

/// The time factor on the command line.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, clap::ValueEnum)]
pub enum FactorArg {
    #[value(name = "1")]
    X1,
    #[value(name = "10")]
    X10,
    #[default]
    #[value(name = "100")]
    X100,
    Max,
}

impl From<FactorArg> for TimeFactor {
    fn from(f: FactorArg) -> TimeFactor {
        match f {
            FactorArg::X1 => TimeFactor::X1,
            FactorArg::X10 => TimeFactor::X10,
            FactorArg::X100 => TimeFactor::X100,
            FactorArg::Max => TimeFactor::Max,
        }
    }
}

/// `helmsman tui` (and `helmsman` without a command).
#[derive(clap::Args, Debug, Default, Clone)]
pub struct TuiArgs {
    /// Ship file (TOML) or the name of a built-in ship [default: otello_ballast.toml]
    #[arg(long)]
    pub ship: Option<PathBuf>,
    /// Rhai script file or the name of a standard script [default: zigzag.rhai]
    #[arg(long)]
    pub script: Option<PathBuf>,
    #[command(flatten)]
    pub settings: RunSettings,
    #[command(flatten)]
    pub ship_args: ShipArgs,
    /// How chart lines are drawn: braille, or halfblock for fonts without Braille
    #[arg(long, value_enum, default_value_t = MarkerKind::Braille)]
    pub marker: MarkerKind,
    /// Time factor of the first run: 1, 10, 100 or max
    #[arg(long, value_enum, default_value_t = FactorArg::X100)]
    pub factor: FactorArg,
    /// Start paused (space plays)
    #[arg(long)]
    pub paused: bool,
    /// Replay this measured file (its rudder and rpm, open loop) over its measurement, as
    /// `helmsman compare` does; MARIN files get the built-in kvlcc2_marin ship unless --ship
    /// names another
    #[arg(long)]
    pub measured: Option<PathBuf>,
    /// Format of the measured file: csv, marin or a format file [default: marin if its first
    /// line says MARIN, else csv]
    #[arg(long, requires = "measured")]
    pub format: Option<String>,
}

/// The app's starting point from the arguments and the working directory.
pub fn configure(args: &TuiArgs, dir: &Path) -> Result<(Catalog, AppConfig)> {
    let mut catalog = Catalog::discover(dir);
    let mut cfg = AppConfig::default_for(&catalog);
    if let Some(s) = &args.ship {
        cfg.ship = catalog
            .find_or_add_ship(s)
            .ok_or_else(|| anyhow!("{}: no such ship file, and no built-in ship of that name", s.display()))?;
    }
    if let Some(s) = &args.script {
        cfg.script = catalog
            .find_or_add_script(s)
            .ok_or_else(|| anyhow!("{}: no such script file, and no standard script of that name", s.display()))?;
    }
    cfg.ship_overrides = parse_pairs("--set", &args.ship_args.set)?;
    cfg.params = parse_pairs("--param", &args.settings.param)?;
    cfg.settings = args.settings.clone();
    cfg.marker = args.marker;
    cfg.theme = theme::Theme::from_env();
    cfg.factor = args.factor.into();
    cfg.autoplay = !args.paused;
    if let Some(path) = &args.measured {
        catalog.find_or_add_measured(path).ok_or_else(|| anyhow!("{}: no such measured file", path.display()))?;
        let mut source = MeasuredSource::detect(path.clone());
        if let Some(f) = &args.format {
            source.format.clone_from(f);
        }
        if args.ship.is_none() && source.format == "marin" {
            cfg.ship = catalog.embedded_ship(MARIN_SHIP).unwrap_or(cfg.ship);
        }
        cfg.measured = Some(source);
    }
    Ok((catalog, cfg))
}

/// Runs the workbench until the user quits.
pub fn tui_main(args: TuiArgs) -> Result<ExitCode> {
    let (catalog, mut cfg) = configure(&args, Path::new("."))?;
    if !std::io::stdin().is_terminal() || !std::io::stdout().is_terminal() {
        bail!(
            "the workbench needs a terminal; without one, run a manoeuvre with `helmsman run --ship SHIP --script SCRIPT`"
        );
    }
    if let Ok(size) = crossterm::terminal::size() {
        cfg.size = size;
    }
    let app = App::new(catalog, cfg);
    let (guard, mut term) = TermGuard::enter().context("cannot set up the terminal")?;
    let result = event_loop(app, &mut term, &guard);
    drop(term);
    drop(guard);
    result.map(|signal| match signal {
        // The shell's convention for a process ended by a signal.
        Some(s) => ExitCode::from(u8::try_from(128 + s).unwrap_or(u8::MAX)),
        None => ExitCode::SUCCESS,
    })
}

/// The signals that end the workbench from outside, each turned into [`Event::Signal`].
const QUIT_SIGNALS: [i32; 4] = [
    signal_hook::consts::SIGTERM,
    signal_hook::consts::SIGHUP,
    signal_hook::consts::SIGINT,
    signal_hook::consts::SIGQUIT,
];

/// The thread that waits for [`QUIT_SIGNALS`]; closed when dropped.
struct SignalThread {
    handle: signal_hook::iterator::Handle,
}

impl SignalThread {
    fn spawn(tx: Sender<Event>) -> std::io::Result<SignalThread> {
        let mut signals = signal_hook::iterator::Signals::new(QUIT_SIGNALS)?;
        let handle = signals.handle();
        std::thread::Builder::new().name("helmsman-signals".into()).spawn(move || {
            if let Some(s) = signals.forever().next() {
                let _ = tx.send(Event::Signal(s));
            }
        })?;
        Ok(SignalThread { handle })
    }
}

impl Drop for SignalThread {
    fn drop(&mut self) {
        self.handle.close();
    }
}

type Term = Terminal<CrosstermBackend<Stdout>>;

static UI_THREAD: OnceLock<ThreadId> = OnceLock::new();

/// Raw mode and the alternate screen while it lives; restores the terminal when dropped.
struct TermGuard;

impl TermGuard {
    fn enter() -> std::io::Result<(TermGuard, Term)> {
        install_panic_hook();
        enable_raw_mode()?;
        let guard = TermGuard;
        execute!(std::io::stdout(), EnterAlternateScreen, cursor::Hide)?;
        let term = Terminal::new(CrosstermBackend::new(std::io::stdout()))?;
        Ok((guard, term))
    }

    /// Gives the terminal back for a while (to an editor).
    fn suspend(&self) {
        restore_terminal();
    }

    /// Takes the terminal back; the next frame is drawn in full. (A fresh `Terminal` rather than
    /// `Terminal::clear`, which asks the terminal for the cursor position: a round trip over SSH.)
    fn resume(&self, term: &mut Term) -> std::io::Result<()> {
        enable_raw_mode()?;
        execute!(std::io::stdout(), EnterAlternateScreen, cursor::Hide, Clear(ClearType::All))?;
        *term = Terminal::new(CrosstermBackend::new(std::io::stdout()))?;
        Ok(())
    }
}

impl Drop for TermGuard {
    fn drop(&mut self) {
        restore_terminal();
    }
}

fn restore_terminal() {
    let _ = disable_raw_mode();
    let _ = execute!(std::io::stdout(), LeaveAlternateScreen, cursor::Show);
}

/// A panic on the UI thread restores the terminal before the message is printed. A panic on
/// the simulation thread is caught there and shown as the run's failure; printing it would
/// scribble over the screen, so the hook keeps quiet for other threads.
fn install_panic_hook() {
    let _ = UI_THREAD.set(std::thread::current().id());
    let previous = std::panic::take_hook();
    std::panic::set_hook(Box::new(move |info| {
        if UI_THREAD.get() == Some(&std::thread::current().id()) {
            restore_terminal();
            previous(info);
        }
    }));
}

/// The thread that reads the terminal, which can be paused while an editor runs.
struct InputThread {
    state: Arc<(Mutex<InputState>, Condvar)>,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum InputState {
    Running,
    PauseRequested,
    Paused,
    Quit,
}

impl InputThread {
    fn spawn(tx: Sender<Event>) -> std::io::Result<InputThread> {
        let state = Arc::new((Mutex::new(InputState::Running), Condvar::new()));
        let st = Arc::clone(&state);
        std::thread::Builder::new().name("helmsman-input".into()).spawn(move || input_loop(&st, &tx))?;
        Ok(InputThread { state })
    }

    fn set(&self, s: InputState) {
        let (m, cv) = &*self.state;
        if let Ok(mut g) = m.lock() {
            *g = s;
            cv.notify_all();
        }
    }

    /// Stops reading keys; returns once the thread is not reading.
    fn pause(&self) {
        self.set(InputState::PauseRequested);
        let (m, cv) = &*self.state;
        if let Ok(mut g) = m.lock() {
            while *g == InputState::PauseRequested {
                g = match cv.wait(g) {
                    Ok(g) => g,
                    Err(_) => return,
                };
            }
        }
    }

    fn resume(&self) {
        self.set(InputState::Running);
    }
}

impl Drop for InputThread {
    fn drop(&mut self) {
        self.set(InputState::Quit);
    }
}

fn input_loop(state: &(Mutex<InputState>, Condvar), tx: &Sender<Event>) {
    let (m, cv) = state;
    loop {
        {
            let Ok(mut g) = m.lock() else { return };
            loop {
                match *g {
                    InputState::Running => break,
                    InputState::Quit => return,
                    InputState::PauseRequested => {
                        *g = InputState::Paused;
                        cv.notify_all();
                    }
                    InputState::Paused => {}
                }
                g = match cv.wait(g) {
                    Ok(g) => g,
                    Err(_) => return,
                };
            }
        }
        let ev = match cevent::poll(INPUT_POLL) {
            Ok(false) => continue,
            Ok(true) => match cevent::read() {
                Ok(CEvent::Key(k)) => Event::Key(k),
                Ok(CEvent::Resize(w, h)) => Event::Resize(w, h),
                Ok(_) => continue,
                Err(_) => Event::InputClosed,
            },
            Err(_) => Event::InputClosed,
        };
        let closed = matches!(ev, Event::InputClosed);
        if tx.send(ev).is_err() || closed {
            return;
        }
    }
}

/// Notices when the script file being run changes on disk.
#[derive(Default)]
struct Watcher {
    path: Option<PathBuf>,
    mtime: Option<SystemTime>,
    last_check: Option<Instant>,
}

impl Watcher {
    fn mtime(p: &Path) -> Option<SystemTime> {
        std::fs::metadata(p).and_then(|m| m.modified()).ok()
    }

    /// The file, if it changed since the last look (looked at no more often than
    /// [`WATCH_INTERVAL`], or at once with `now`).
    fn changed(&mut self, current: Option<&Path>, force: bool) -> Option<PathBuf> {
        if self.path.as_deref() != current {
            self.path = current.map(Path::to_path_buf);
            self.mtime = current.and_then(Self::mtime);
            self.last_check = Some(Instant::now());
            return None;
        }
        let p = self.path.clone()?;
        if !force && self.last_check.is_some_and(|t| t.elapsed() < WATCH_INTERVAL) {
            return None;
        }
        self.last_check = Some(Instant::now());
        let m = Self::mtime(&p);
        if m.is_some() && m != self.mtime {
            self.mtime = m;
            return Some(p);
        }
        None
    }
}

fn watched_script(app: &App) -> Option<&Path> {
    if app.helm == HelmMode::Script { app.script_source().and_then(Source::path) } else { None }
}

/// Runs until the user quits; `Some(signal)` if a signal ended it.
fn event_loop(mut app: App, term: &mut Term, guard: &TermGuard) -> Result<Option<i32>> {
    let (tx, rx) = mpsc::channel::<Event>();
    let _signals = SignalThread::spawn(tx.clone()).context("cannot watch for signals")?;
    let mut signal = None;
    let input = InputThread::spawn(tx.clone()).context("cannot start the input thread")?;
    let sim_tx = tx.clone();
    let sim =
        sim_thread::spawn(move |m| sim_tx.send(Event::Sim(m)).is_ok()).context("cannot start the simulation thread")?;
    let mut watcher = Watcher::default();
    let mut last_draw: Option<Instant> = None;
    let panic_key = std::env::var_os(TEST_PANIC_ENV).is_some();
    loop {
        let mut edited = false;
        for e in app.take_effects() {
            edited |= matches!(e, Effect::Edit(_));
            let reply = carry_out(e, &app, &sim, term, guard, &input)?;
            if let Some(ev) = reply {
                app.update(ev);
            }
        }
        if app.quit {
            return Ok(signal);
        }
        // Right after the editor, look at the file at once: it was probably saved.
        if let Some(p) = watcher.changed(watched_script(&app), edited) {
            app.update(Event::ScriptChanged(p));
            continue;
        }
        let now = Instant::now();
        let due = last_draw.map_or(now, |t| t + FRAME);
        if app.dirty() && now >= due {
            term.draw(|f| ui::render(&app, f))?;
            app.mark_drawn();
            last_draw = Some(now);
        }
        let timeout = if app.dirty() {
            due.saturating_duration_since(Instant::now()).max(Duration::from_millis(1))
        } else {
            WATCH_INTERVAL
        };
        match rx.recv_timeout(timeout) {
            Ok(ev) => {
                if panic_key && matches!(&ev, Event::Key(k) if k.code == cevent::KeyCode::Char('!')) {
                    panic!("a test panic ({TEST_PANIC_ENV} is set)");
                }
                // Whatever else has arrived goes into the same frame.
                for ev in std::iter::once(ev).chain(std::iter::from_fn(|| rx.try_recv().ok())) {
                    if let Event::Signal(s) = ev {
                        signal = Some(s);
                    }
                    app.update(ev);
                }
            }
            Err(RecvTimeoutError::Timeout) => {}
            Err(RecvTimeoutError::Disconnected) => return Ok(signal),
        }
    }
}

/// Does what the app asked; returns the event that answers it, if any.
fn carry_out(
    e: Effect,
    app: &App,
    sim: &SimHandle,
    term: &mut Term,
    guard: &TermGuard,
    input: &InputThread,
) -> Result<Option<Event>> {
    Ok(match e {
        Effect::Sim(c) => {
            if !sim.send(c) {
                bail!("the simulation thread has stopped");
            }
            None
        }
        Effect::Save => Some(Event::Saved(save(app, Path::new(".")))),
        Effect::CopyScript { name, text } => {
            let path = PathBuf::from(&name);
            let r = if path.exists() {
                Ok(path)
            } else {
                write_atomic(&path, text.as_bytes(), false).map(|()| path).map_err(|e| format!("{name}: {e}"))
            };
            Some(Event::ScriptCopied(r))
        }
        Effect::Edit(path) => {
            input.pause();
            guard.suspend();
            let r = run_editor(&path);
            let resumed = guard.resume(term);
            input.resume();
            resumed.context("cannot take the terminal back from the editor")?;
            Some(Event::EditorDone(r))
        }
    })
}

/// `$VISUAL`, else `$EDITOR`, else `vi`, on the file; waits for it.
fn run_editor(path: &Path) -> std::result::Result<(), String> {
    let editor = std::env::var("VISUAL")
        .ok()
        .filter(|s| !s.trim().is_empty())
        .or_else(|| std::env::var("EDITOR").ok().filter(|s| !s.trim().is_empty()))
        .unwrap_or_else(|| "vi".into());
    let mut parts = editor.split_whitespace();
    let program = parts.next().unwrap_or("vi");
    match std::process::Command::new(program).args(parts).arg(path).status() {
        Ok(s) if s.success() => Ok(()),
        Ok(s) => Err(format!("{editor} exited with {s}")),
        Err(e) => Err(format!("cannot start the editor `{editor}`: {e} (set $EDITOR)")),
    }
}

/// Writes the record as CSV and the charts as SVG into `dir`, under new names
/// `SHIP_SCRIPT_NNN.csv/.svg`; returns the paths.
pub fn save(app: &App, dir: &Path) -> std::result::Result<Vec<PathBuf>, String> {
    let run = app.run.as_ref().ok_or("nothing to save yet")?;
    let ship = app.ship_source().map(Source::stem).unwrap_or_else(|| "ship".into());
    let helm = match app.helm {
        HelmMode::Manual => "manual".to_string(),
        HelmMode::Script => app.script_source().map(Source::stem).unwrap_or_else(|| "run".into()),
        HelmMode::Replay => match &app.measured {
            Some(m) => format!("replay_{}", m.path.file_stem().map_or("data".into(), |s| s.to_string_lossy())),
            None => "replay".into(),
        },
    };
    let csv = record_csv::to_csv(&run.record);
    let svg = svg::charts_svg(run, app.pinned.as_ref(), app.replay.as_ref())?;
    for n in 1..1000 {
        let base = dir.join(format!("{ship}_{helm}_{n:03}"));
        let (c, s) = (base.with_extension("csv"), base.with_extension("svg"));
        if c.exists() || s.exists() {
            continue;
        }
        match write_atomic(&c, csv.as_bytes(), false) {
            Ok(()) => {}
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => continue,
            Err(e) => return Err(format!("{}: {e}", c.display())),
        }
        write_atomic(&s, svg.as_bytes(), false).map_err(|e| format!("{}: {e}", s.display()))?;
        return Ok(vec![c, s]);
    }
    Err("999 saved runs of this ship and script already: move some away".into())
}
