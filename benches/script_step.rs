//! Script speed (issue: Rhai scripts): the per-step cost of a standard script, and whole runs
//! driven by `zigzag.rhai`. Targets on one core in release: ≤ 1 µs per step; a 1000 s Otello
//! 10°/10° zig-zag with the full record ≤ 15 ms.

#[path = "common/script_case.rs"]
mod script_case;

use criterion::{Criterion, criterion_group, criterion_main};
use helmsman::model::Ship;
use helmsman::script::{ScriptHelmsman, standard_script, standard_scripts};
use helmsman::sim::{Context, Events, Helmsman, RunConfig, run};
use script_case::{common_observation, first_observation, recording, ship_and_approach};
use std::hint::black_box;
use std::path::Path;

fn params(kv: &[(&str, &str)]) -> Vec<(String, String)> {
    kv.iter().map(|(k, v)| (k.to_string(), v.to_string())).collect()
}

fn bench(c: &mut Criterion) {
    let (ship, approach) = ship_and_approach();
    let ctx = Context { ship: &ship, approach: &approach, dt_s: 0.03, control_dt_s: 0.03 };
    let inputs = recording();

    for (name, src) in standard_scripts() {
        let inp = (*name == "sequence.rhai").then(|| inputs.clone());
        let mut helm = ScriptHelmsman::compile(name, src, &[], inp).unwrap();
        let mut events = Events::default();
        helm.init(&ctx, &first_observation(&approach), &mut events).unwrap();
        let obs = common_observation(&approach);
        c.bench_function(&format!("{name}: one step"), |b| {
            b.iter(|| {
                let o = helm.step(&ctx, black_box(&obs), &mut events).unwrap();
                events.marks.clear();
                events.logs.clear();
                black_box(o.rudder_rad)
            })
        });
    }

    let cfg = RunConfig { duration_s: 600.0, ..Default::default() };
    let src = standard_script("zigzag").unwrap();
    let p = params(&[("executes", "1000")]);
    c.bench_function("600 s KVLCC2 model 10/10 zig-zag by zigzag.rhai, full record", |b| {
        b.iter(|| {
            let mut helm = ScriptHelmsman::compile("zigzag.rhai", src, &p, None).unwrap();
            let rec = run(&ship, &mut helm, &cfg).unwrap();
            black_box(rec.samples.len())
        })
    });
    if let Ok(otello) = Ship::load(Path::new("ships/otello_ballast.toml"), &[]) {
        let cfg = RunConfig { duration_s: 1000.0, ..Default::default() };
        c.bench_function("1000 s Otello 10/10 zig-zag by zigzag.rhai, full record", |b| {
            b.iter(|| {
                let mut helm = ScriptHelmsman::compile("zigzag.rhai", src, &p, None).unwrap();
                let rec = run(&otello, &mut helm, &cfg).unwrap();
                black_box(rec.samples.len())
            })
        });
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
