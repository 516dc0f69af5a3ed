//! A standard script's per-step work as instruction counts (steady under machine load, unlike
//! the wall clock of `cargo bench --bench script_step`; for comparing two versions of the code):
//!
//!     cargo build --release --example script_instructions
//!     valgrind --tool=callgrind target/release/examples/script_instructions autopilot 0        # the fixed cost
//!     valgrind --tool=callgrind target/release/examples/script_instructions autopilot 100000   # + 100 000 steps
//!
//! The difference over 100 000 is the instructions per step, in the bench's common step.

use helmsman::model::Ship;
use helmsman::model::approach::solve_approach;
use helmsman::script::{RecordedInputs, ScriptHelmsman, standard_script};
use helmsman::sim::{Context, Events, Helmsman, Observation, Snapshot};
use std::collections::BTreeMap;
use std::hint::black_box;
use std::path::Path;

fn main() {
    let mut args = std::env::args().skip(1);
    let name = args.next().unwrap_or_else(|| "zigzag".into());
    let steps: usize = args.next().and_then(|s| s.parse().ok()).unwrap_or(0);
    let ship = Ship::load(Path::new("ships/kvlcc2_model.toml"), &[]).expect("the KVLCC2 model ship file");
    let approach = solve_approach(&ship, None).expect("an approach condition");
    let ctx = Context { ship: &ship, approach: &approach, dt_s: 0.03, control_dt_s: 0.03 };
    // The same state as the bench's common step: no execute, no phase change.
    let snap = |t: f64, hc_deg: f64| Snapshot {
        t,
        psi: hc_deg.to_radians(),
        heading_change: hc_deg.to_radians(),
        u: approach.speed_mps,
        speed: approach.speed_mps,
        r: 0.01,
        delta: 0.1,
        delta_c: 10f64.to_radians(),
        n: approach.n_rps,
        n_c: approach.n_rps,
        ..Snapshot::default()
    };
    let inputs = (name == "sequence").then(|| {
        let mut channels = BTreeMap::new();
        channels.insert("rudder_deg".to_string(), (0..1000).map(|i| (i as f64 * 0.1).sin() * 10.0).collect());
        RecordedInputs { t: (0..1000).map(|i| i as f64 * 0.1).collect(), channels }
    });
    // A standard script by name, or a script file by path (to compare variants).
    let src = match standard_script(&name) {
        Some(s) => s.to_string(),
        None => std::fs::read_to_string(&name).expect("a standard script's name or a script file"),
    };
    let mut helm = ScriptHelmsman::compile(&format!("{name}.rhai"), &src, &[], inputs).expect("it compiles");
    let mut events = Events::default();
    helm.init(&ctx, &Observation { now: snap(0.0, 0.0), prev: None }, &mut events).expect("init runs");
    let obs = Observation { now: snap(5.03, 5.1), prev: Some(snap(5.0, 5.0)) };
    for _ in 0..steps {
        let o = helm.step(&ctx, black_box(&obs), &mut events).expect("a step");
        events.marks.clear();
        events.logs.clear();
        black_box(o.rudder_rad);
    }
}
