//! The workbench without a terminal, threads or a wall clock: the simulation worker runs on the
//! caller's thread under a virtual clock, and a list of [`Input`]s plays the person at the
//! keyboard. Tests drive the [`App`] with it and read its state; the same worker code runs on the
//! worker thread in the real workbench.
//!
//! ```
//! use helmsman::tui::{app::{App, AppConfig}, catalog::Catalog, headless::{drive, Input}};
//! let catalog = Catalog::embedded();
//! let mut app = App::new(catalog.clone(), AppConfig::default_for(&catalog));
//! drive(&mut app, vec![Input::keys("4"), Input::Idle]).unwrap(); // as fast as possible, to the end
//! assert!(app.run.as_ref().unwrap().ended);
//! ```

use super::app::{App, Effect, Event};
use super::keys;
use super::sim_thread::{Command, Link, Recv, SimMsg, worker};
use std::collections::VecDeque;

/// One step of a scenario.
pub enum Input {
    /// Keys in the notation of [`keys::parse`], pressed one after the other.
    Keys(String),
    /// Any other event.
    Event(Event),
    /// Let the simulation run (in virtual time) until the condition holds.
    Until(Box<dyn Fn(&App) -> bool>),
    /// Let the simulation run until it waits for a command (paused, or the run ended).
    Idle,
    /// Stop here, whatever the simulation is doing.
    Stop,
}

impl Input {
    pub fn keys(k: &str) -> Input {
        Input::Keys(k.to_string())
    }
    pub fn until(f: impl Fn(&App) -> bool + 'static) -> Input {
        Input::Until(Box::new(f))
    }
}

/// What a scenario left besides the app's state.
#[derive(Debug, Default)]
pub struct Report {
    /// Effects for the shell (save, edit, copy): not carried out here.
    pub effects: Vec<Effect>,
    /// Virtual seconds that passed.
    pub wall_s: f64,
}

/// Control steps between two looks at the inputs at `max` speed (the real worker looks every
/// 20 ms of compute).
const SLICE_STEPS: usize = 50;

struct HeadlessLink<'a> {
    app: &'a mut App,
    inputs: VecDeque<Input>,
    pending: VecDeque<Command>,
    clock: f64,
    report: Report,
    error: Option<String>,
    closed: bool,
}

impl HeadlessLink<'_> {
    fn flush(&mut self) {
        for e in self.app.take_effects() {
            match e {
                Effect::Sim(c) => self.pending.push_back(c),
                other => self.report.effects.push(other),
            }
        }
    }

    fn wait_until(&mut self, deadline: f64) -> Recv {
        self.clock = self.clock.max(deadline);
        Recv::Timeout
    }
}

impl Link for HeadlessLink<'_> {
    fn send(&mut self, msg: SimMsg) -> bool {
        self.app.update(Event::Sim(msg));
        self.flush();
        true
    }

    fn recv(&mut self, deadline: Option<f64>) -> Recv {
        loop {
            if self.closed || self.app.quit {
                return Recv::Closed;
            }
            if let Some(c) = self.pending.pop_front() {
                return Recv::Cmd(c);
            }
            let Some(input) = self.inputs.front() else {
                // Nothing more to do: run on to the next wait, then stop.
                return match deadline {
                    Some(d) => self.wait_until(d),
                    None => Recv::Closed,
                };
            };
            match input {
                Input::Keys(k) => {
                    let k = k.clone();
                    self.inputs.pop_front();
                    match keys::parse(&k) {
                        Ok(keys) => {
                            for key in keys {
                                self.app.update(Event::Key(key));
                                self.flush();
                            }
                        }
                        Err(e) => {
                            self.error = Some(e);
                            self.closed = true;
                        }
                    }
                }
                Input::Event(_) => {
                    if let Some(Input::Event(ev)) = self.inputs.pop_front() {
                        self.app.update(ev);
                        self.flush();
                    }
                }
                Input::Until(cond) => {
                    if cond(self.app) {
                        self.inputs.pop_front();
                    } else if let Some(d) = deadline {
                        return self.wait_until(d);
                    } else {
                        self.error = Some(format!(
                            "an `until` condition was never met: the simulation waits (t = {:.2} s, ended: {})",
                            self.app.time(),
                            self.app.run.as_ref().is_some_and(|r| r.ended)
                        ));
                        self.closed = true;
                    }
                }
                Input::Idle => match deadline {
                    None => {
                        self.inputs.pop_front();
                    }
                    Some(d) => return self.wait_until(d),
                },
                Input::Stop => {
                    self.closed = true;
                }
            }
        }
    }

    fn now(&self) -> f64 {
        self.clock
    }

    fn max_slice_steps(&self) -> usize {
        SLICE_STEPS
    }
}

/// Plays the inputs against the app, the worker running on this thread in virtual time, and
/// returns when they are used up and the simulation waits (or at [`Input::Stop`], or when the
/// app quits). One call is one session: the simulation does not outlive it.
pub fn drive(app: &mut App, inputs: Vec<Input>) -> Result<Report, String> {
    let mut link = HeadlessLink {
        app,
        inputs: inputs.into(),
        pending: VecDeque::new(),
        clock: 0.0,
        report: Report::default(),
        error: None,
        closed: false,
    };
    link.flush();
    worker(&mut link);
    link.report.wall_s = link.clock;
    match link.error {
        Some(e) => Err(e),
        None => Ok(link.report),
    }
}
