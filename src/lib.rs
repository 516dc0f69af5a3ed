//! helmsman — a terminal workbench for ship manoeuvring.
//!
//! Architecture (a functional core and an imperative shell). The core knows nothing of the
//! terminal or of Rhai:
//! - [`model`]: the 4-DOF physics of MODEL.md — ship files, force components, equations of motion.
//! - [`sim`]: the fixed-step integrator, the [`sim::Helmsman`] control-law trait and the run record.
//! - [`measures`]: IMO manoeuvre measures as pure functions of a record (MODEL.md §11).
//! - [`units`]: the unit conversions at the edges (SI inside).
//!
//! Around it:
//! - [`script`]: manoeuvres as sandboxed Rhai scripts, each a [`sim::Helmsman`].
//! - [`data`]: measured runs — import, replay against a ship and comparison, plots.
//! - [`discover`]: naming, adding and fitting the missing effect (DISCOVERY.md), and calibration
//!   to trial tables.
//! - [`io`]: atomic file writes and the run record as CSV.
//! - [`cli`]: the command-line shell; it is the only part that prints.
//! - [`tui`]: the terminal workbench (state, update, pure render; the simulation on its own thread).
//!
//! The docs are written for the people who carry the code on, and read with
//! `cargo doc --document-private-items`; their links to private items are meant.
#![allow(rustdoc::private_intra_doc_links)]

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
