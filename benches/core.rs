//! Core speed (issue: the 4-DOF core): one force evaluation with every component, and a 1000 s
//! Otello manoeuvre at the default steps with the full record and the measures.
//! Targets on one core in release: ≤ 100 ns and ≤ 5 ms.

#[path = "common/core_case.rs"]
mod core_case;

use core_case::{ZigZag, evaluation_case};
use criterion::{Criterion, criterion_group, criterion_main};
use helmsman::measures::{turning, zigzag};
use helmsman::model::Ship;
use helmsman::model::dynamics::{Inputs, evaluate};
use helmsman::sim::{RunConfig, run};
use std::hint::black_box;
use std::path::Path;

fn bench(c: &mut Criterion) {
    let (ship, mm, state, controls) = evaluation_case();
    c.bench_function("force evaluation (all components + derivative)", |b| {
        // `evaluate` is forces() and state_derivative() of one state, as the integrator calls them;
        // the δ-only rudder terms (`Inputs`) are computed in every iteration too.
        b.iter(|| {
            let inputs = Inputs::new(black_box(&ship), *black_box(&controls));
            evaluate(black_box(&ship), &mm, black_box(&state), &inputs)
        })
    });
    let shared = Inputs::new(&ship, controls);
    c.bench_function("force evaluation, delta-only terms shared (as an RK4 stage)", |b| {
        b.iter(|| evaluate(black_box(&ship), &mm, black_box(&state), black_box(&shared)))
    });
    let plain = Ship::load(Path::new("ships/otello_ballast.toml"), &[]).unwrap();
    let cfg = RunConfig { duration_s: 1000.0, ..Default::default() };
    c.bench_function("1000 s Otello 10/10 zig-zag, full record + measures", |b| {
        b.iter(|| {
            let rec = run(&plain, &mut ZigZag(1.0), &cfg).unwrap();
            black_box((zigzag(&rec), turning(&rec), rec.samples.len()))
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
