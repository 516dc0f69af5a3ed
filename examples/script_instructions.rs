//! A standard script's per-step work as instruction counts (steady under machine load, unlike
//! the wall clock of `cargo bench --bench script_step`; for comparing two versions of the code):
//!
//!     cargo build --release --example script_instructions
//!     valgrind --tool=callgrind target/release/examples/script_instructions autopilot 0        # the fixed cost
//!     valgrind --tool=callgrind target/release/examples/script_instructions autopilot 100000   # + 100 000 steps
//!
//! The difference over 100 000 is the instructions per step, in the bench's common step.

#[path = "../benches/common/script_case.rs"]
mod script_case;

use helmsman::script::{ScriptHelmsman, standard_script};
use helmsman::sim::{Context, Events, Helmsman};
use script_case::{common_observation, first_observation, recording, ship_and_approach};
use std::hint::black_box;

fn main() {
    let mut args = std::env::args().skip(1);
    let name = args.next().unwrap_or_else(|| "zigzag".into());
    let steps: usize = args.next().and_then(|s| s.parse().ok()).unwrap_or(0);
    let (ship, approach) = ship_and_approach();
    let ctx = Context { ship: &ship, approach: &approach, dt_s: 0.03, control_dt_s: 0.03 };
    let inputs = (name == "sequence").then(recording);
    // A standard script by name, or a script file by path (to compare variants).
    let src = match standard_script(&name) {
        Some(s) => s.to_string(),
        None => std::fs::read_to_string(&name).expect("a standard script's name or a script file"),
    };
    let mut helm = ScriptHelmsman::compile(&format!("{name}.rhai"), &src, &[], inputs).expect("it compiles");
    let mut events = Events::default();
    helm.init(&ctx, &first_observation(&approach), &mut events).expect("init runs");
    let obs = common_observation(&approach);
    for _ in 0..steps {
        let o = helm.step(&ctx, black_box(&obs), &mut events).expect("a step");
        events.marks.clear();
        events.logs.clear();
        black_box(o.rudder_rad);
    }
}
