//! Script speed (issue: Rhai scripts): the per-step cost of a standard script, and whole runs
//! driven by `zigzag.rhai`. Targets on one core in release: ≤ 1 µs per step; a 1000 s Otello
//! 10°/10° zig-zag with the full record ≤ 15 ms.

use criterion::{Criterion, criterion_group, criterion_main};
use helmsman::model::Ship;
use helmsman::model::approach::solve_approach;
use helmsman::script::{RecordedInputs, ScriptHelmsman, standard_script, standard_scripts};
use helmsman::sim::{Context, Events, Helmsman, Observation, RunConfig, Snapshot, run};
use std::collections::BTreeMap;
use std::hint::black_box;
use std::path::Path;

fn params(kv: &[(&str, &str)]) -> Vec<(String, String)> {
    kv.iter().map(|(k, v)| (k.to_string(), v.to_string())).collect()
}

fn bench(c: &mut Criterion) {
    let ship = Ship::load(Path::new("ships/kvlcc2_model.toml"), &[]).unwrap();
    let approach = solve_approach(&ship, None).unwrap();
    let ctx = Context { ship: &ship, approach: &approach, dt_s: 0.03, control_dt_s: 0.03 };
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

    // A recording for sequence.rhai.
    let mut channels = BTreeMap::new();
    channels.insert("rudder_deg".to_string(), (0..1000).map(|i| (i as f64 * 0.1).sin() * 10.0).collect());
    let inputs = RecordedInputs { t: (0..1000).map(|i| i as f64 * 0.1).collect(), channels };

    for (name, src) in standard_scripts() {
        let inp = (*name == "sequence.rhai").then(|| inputs.clone());
        let mut helm = ScriptHelmsman::compile(name, src, &[], inp).unwrap();
        let mut events = Events::default();
        let first = Observation { now: snap(0.0, 0.0), prev: None };
        helm.init(&ctx, &first, &mut events).unwrap();
        // The common step: no execute, no phase change.
        let obs = Observation { now: snap(5.03, 5.1), prev: Some(snap(5.0, 5.0)) };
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
