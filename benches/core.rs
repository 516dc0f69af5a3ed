//! Core speed (issue: the 4-DOF core): one force evaluation with every component, and a 1000 s
//! Otello manoeuvre at the default steps with the full record and the measures.
//! Targets on one core in release: ≤ 100 ns and ≤ 5 ms.

use criterion::{Criterion, criterion_group, criterion_main};
use helmsman::measures::{turning, zigzag};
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

fn bench(c: &mut Criterion) {
    // The wind effect on, so the evaluation includes every component the Otello has.
    let ship = Ship::load(
        Path::new("ships/otello_ballast.toml"),
        &[("effects.wind.speed_mps".into(), "7".into()), ("effects.wind.from_deg".into(), "45".into())],
    )
    .unwrap();
    let a = solve_approach(&ship, None).unwrap();
    let mm = MassMatrix::new(&ship);
    let state = State { u: a.speed_mps * 0.9, v: -0.8, r: 0.004, p: 0.001, phi: 0.02, psi: 0.3, ..State::default() };
    let controls = Controls { delta_rad: 0.15, n_rps: a.n_rps, c_tp: a.c_tp, c_q: a.c_q };
    c.bench_function("force evaluation (all components + derivative)", |b| {
        // `evaluate` is forces() and state_derivative() of one state, as the integrator calls them;
        // the δ-only rudder terms (`Inputs`) are computed in every iteration too.
        b.iter(|| {
            let inputs = Inputs::new(black_box(&ship), *black_box(&controls));
            evaluate(black_box(&ship), &mm, black_box(&state), &inputs)
        })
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
