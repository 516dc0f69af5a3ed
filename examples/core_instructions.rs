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

use helmsman::model::Ship;
use helmsman::model::approach::solve_approach;
use helmsman::model::dynamics::{Controls, Inputs, MassMatrix, State, evaluate};
use helmsman::sim::{Context, Events, HelmError, Helmsman, Observation, Orders, RunConfig, run};
use std::hint::black_box;
use std::path::Path;
struct ZigZag(f64);
impl Helmsman for ZigZag {
    fn step(&mut self, _c: &Context, o: &Observation, _e: &mut Events) -> Result<Orders, HelmError> {
        if self.0 * o.now.heading_change >= 10f64.to_radians() {
            self.0 = -self.0;
        }
        Ok(Orders { rudder_rad: self.0 * 10f64.to_radians(), ..Default::default() })
    }
}
fn main() {
    let which = std::env::args().nth(1).unwrap_or_default();
    let ship = Ship::load(
        Path::new("ships/otello_ballast.toml"),
        &[("effects.wind.speed_mps".into(), "7".into()), ("effects.wind.from_deg".into(), "45".into())],
    )
    .unwrap();
    let a = solve_approach(&ship, None).unwrap();
    let mm = MassMatrix::new(&ship);
    let state = State { u: a.speed_mps * 0.9, v: -0.8, r: 0.004, p: 0.001, phi: 0.02, psi: 0.3, ..State::default() };
    let controls = Controls { delta_rad: 0.15, n_rps: a.n_rps, c_tp: a.c_tp, c_q: a.c_q };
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
