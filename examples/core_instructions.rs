//! The core's work as instruction counts, which do not drift with the machine's load as wall
//! clock does (the criterion figures of `cargo bench --bench core` are the speed; this is for
//! comparing two versions of the code):
//!
//!     cargo build --release --example core_instructions
//!     valgrind --tool=callgrind target/release/examples/core_instructions setup   # the fixed cost
//!     valgrind --tool=callgrind target/release/examples/core_instructions eval    # + 100 000 evaluations
//!     valgrind --tool=callgrind target/release/examples/core_instructions run     # + five 1000 s runs
//!
//! (eval − setup)/100 000 is the instructions per force evaluation as the bench times it
//! (the Otello with wind, δ-only terms included); (run − setup)/5 those per 1000 s zig-zag.

#[path = "../benches/common/core_case.rs"]
mod core_case;

use core_case::{ZigZag, evaluation_case};
use helmsman::model::Ship;
use helmsman::model::dynamics::{Inputs, evaluate};
use helmsman::sim::{RunConfig, run};
use std::hint::black_box;
use std::path::Path;

fn main() {
    let which = std::env::args().nth(1).unwrap_or_default();
    let (ship, mm, state, controls) = evaluation_case();
    if which == "setup" {
        return;
    }
    if which == "eval" {
        for _ in 0..100_000 {
            let inputs = Inputs::new(black_box(&ship), *black_box(&controls));
            black_box(evaluate(black_box(&ship), &mm, black_box(&state), &inputs));
        }
    } else {
        let plain = Ship::load(Path::new("ships/otello_ballast.toml"), &[]).unwrap();
        let cfg = RunConfig { duration_s: 1000.0, ..Default::default() };
        for _ in 0..5 {
            let rec = run(&plain, &mut ZigZag(1.0), &cfg).unwrap();
            black_box((helmsman::measures::zigzag(&rec), helmsman::measures::turning(&rec), rec.samples.len()));
        }
    }
}
