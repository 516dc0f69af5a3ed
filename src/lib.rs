//! helmsman — a terminal workbench for ship manoeuvring.
//!
//! Architecture (a functional core and an imperative shell):
//! - [`model`]: the 4-DOF physics of MODEL.md — ship files, force components, equations of motion.
//! - [`sim`]: the fixed-step integrator, the [`sim::Helmsman`] control-law trait and the run record.
//! - [`measures`]: IMO manoeuvre measures as pure functions of a record (MODEL.md §11).
//! - [`cli`]: the command-line shell; it is the only part that prints.
//! - [`tui`]: the terminal workbench (state, update, pure render; the simulation on its own thread).

pub mod cli;
pub mod data;
pub mod discover;
pub mod io;
pub mod measures;
pub mod model;
pub mod script;
pub mod sim;
pub mod tui;
pub mod units;
