//! The core's benchmark case, shared by `benches/core.rs` (wall clock) and
//! `examples/core_instructions.rs` (instruction counts), so both measure the same work.

use helmsman::model::Ship;
use helmsman::model::approach::solve_approach;
use helmsman::model::dynamics::{Controls, MassMatrix, State};
use helmsman::sim::{Context, Events, HelmError, Helmsman, Observation, Orders};
use std::path::Path;

/// A 10°/10° zig-zag in Rust: the rudder reverses when the heading change reaches 10° on its side.
pub struct ZigZag(pub f64);

impl Helmsman for ZigZag {
    fn step(&mut self, _c: &Context, o: &Observation, _e: &mut Events) -> Result<Orders, HelmError> {
        if self.0 * o.now.heading_change >= 10f64.to_radians() {
            self.0 = -self.0;
        }
        Ok(Orders { rudder_rad: self.0 * 10f64.to_radians(), ..Default::default() })
    }
}

/// One evaluation's inputs: the Otello with a 7 m/s wind from 45° (so every component it has is
/// evaluated), its mass matrix, a state in a turn, and the controls at the approach condition.
pub fn evaluation_case() -> (Ship, MassMatrix, State, Controls) {
    let ship = Ship::load(
        Path::new("ships/otello_ballast.toml"),
        &[("effects.wind.speed_mps".into(), "7".into()), ("effects.wind.from_deg".into(), "45".into())],
    )
    .unwrap();
    let a = solve_approach(&ship, None).unwrap();
    let mm = MassMatrix::new(&ship);
    let state = State { u: a.speed_mps * 0.9, v: -0.8, r: 0.004, p: 0.001, phi: 0.02, psi: 0.3, ..State::default() };
    let controls = Controls { delta_rad: 0.15, n_rps: a.n_rps, c_tp: a.c_tp, c_q: a.c_q };
    (ship, mm, state, controls)
}
