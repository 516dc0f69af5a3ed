//! The script step's benchmark case, shared by `benches/script_step.rs` (wall clock) and
//! `examples/script_instructions.rs` (instruction counts), so both measure the same work.

use helmsman::model::Ship;
use helmsman::model::approach::{Approach, solve_approach};
use helmsman::script::RecordedInputs;
use helmsman::sim::{Observation, Snapshot};
use std::collections::BTreeMap;
use std::path::Path;

/// The KVLCC2 model (0.03 s steps) at its approach condition.
pub fn ship_and_approach() -> (Ship, Approach) {
    let ship = Ship::load(Path::new("ships/kvlcc2_model.toml"), &[]).expect("the KVLCC2 model ship file");
    let approach = solve_approach(&ship, None).expect("an approach condition");
    (ship, approach)
}

/// A state in a gentle turn at time `t` with heading change `hc_deg`.
fn snapshot(a: &Approach, t: f64, hc_deg: f64) -> Snapshot {
    Snapshot {
        t,
        psi: hc_deg.to_radians(),
        heading_change: hc_deg.to_radians(),
        u: a.speed_mps,
        speed: a.speed_mps,
        r: 0.01,
        delta: 0.1,
        delta_c: 10f64.to_radians(),
        n: a.n_rps,
        n_c: a.n_rps,
        ..Snapshot::default()
    }
}

/// What `init` sees: the start.
pub fn first_observation(a: &Approach) -> Observation {
    Observation { now: snapshot(a, 0.0, 0.0), prev: None }
}

/// The common step: no execute, no phase change.
pub fn common_observation(a: &Approach) -> Observation {
    Observation { now: snapshot(a, 5.03, 5.1), prev: Some(snapshot(a, 5.0, 5.0)) }
}

/// A recorded rudder for `sequence.rhai`.
pub fn recording() -> RecordedInputs {
    let mut channels = BTreeMap::new();
    channels.insert("rudder_deg".to_string(), (0..1000).map(|i| (i as f64 * 0.1).sin() * 10.0).collect());
    RecordedInputs { t: (0..1000).map(|i| i as f64 * 0.1).collect(), channels }
}
