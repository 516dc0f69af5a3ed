//! Discovery speed (issue: discovery): `discover` on three runs with the whole library (the
//! Otello's 10°/10° zig-zags to both sides and its 20°/20° zig-zag, nominal noise, a 12 m/s wind
//! hidden in the data) — target ≤ 10 s on this machine's two cores — and `synth` of one
//! 10°/10° zig-zag, which should take milliseconds.

use criterion::{Criterion, criterion_group, criterion_main};
use helmsman::discover::protocol::synthetic_trial;
use helmsman::discover::synth::NoiseLevel;
use helmsman::discover::{Options, discover};
use helmsman::model::Ship;
use std::hint::black_box;
use std::path::Path;

fn bench(c: &mut Criterion) {
    let base = Ship::load(Path::new("ships/otello_ballast.toml"), &[]).unwrap();
    let truth = Ship::load(
        Path::new("ships/otello_ballast.toml"),
        &[("effects.wind.speed_mps".into(), "12".into()), ("effects.wind.from_deg".into(), "45".into())],
    )
    .unwrap();
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/scripts/zigzag.rhai");
    let trial = |params: &[(&str, &str)], seed: u64, name: &str| {
        synthetic_trial(NoiseLevel::Nominal, &truth, &base, script, params, seed, name).unwrap()
    };
    let mut g = c.benchmark_group("discovery");
    g.sample_size(10);
    g.bench_function("synth: one 10°/10° Otello zig-zag with nominal noise, imported", |b| {
        b.iter(|| black_box(trial(&[("rudder", "10")], 1, "zz10s")))
    });
    let fit = vec![
        trial(&[("rudder", "10")], 1, "zz10s"),
        trial(&[("rudder", "10"), ("first", "port")], 2, "zz10p"),
        trial(&[("rudder", "20")], 3, "zz20s"),
    ];
    g.bench_function("discover: 3 runs, whole library, with replays", |b| {
        b.iter(|| black_box(discover(&base, &fit, &[], &Options::default()).unwrap().named.len()))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
