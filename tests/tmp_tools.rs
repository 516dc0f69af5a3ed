use helmsman::model::Ship;
use helmsman::script::{standard_script, ScriptHelmsman, RecordedInputs};
use helmsman::sim::{run, RunConfig, Record};
use std::path::Path;
fn kvlcc2() -> Ship { Ship::load(Path::new("ships/kvlcc2_model.toml"), &[]).unwrap() }
fn long(d: f64) -> RunConfig { RunConfig { duration_s: d, ..Default::default() } }
fn run_std(name: &str, params: &[(&str, &str)], cfg: RunConfig) -> Record {
    let p: Vec<(String, String)> = params.iter().map(|(k, v)| (k.to_string(), v.to_string())).collect();
    let mut h = ScriptHelmsman::compile(name, standard_script(name).unwrap(), &p, None).unwrap();
    run(&kvlcc2(), &mut h, &cfg).unwrap()
}
#[test]
#[ignore]
fn profile_loop() {
    use helmsman::sim::{Context, Events, Helmsman, Observation, Snapshot};
    let ship = kvlcc2();
    let approach = helmsman::model::approach::solve_approach(&ship, None).unwrap();
    let ctx = Context { ship: &ship, approach: &approach, dt_s: 0.03, control_dt_s: 0.03 };
    let name = std::env::var("SCRIPT").unwrap_or("zigzag".into());
    let src = match std::env::var("SCRIPT_FILE") {
        Ok(f) => std::fs::read_to_string(f).unwrap(),
        Err(_) => standard_script(&name).unwrap().to_string(),
    };
    let mut ch = std::collections::BTreeMap::new();
    ch.insert("rudder".to_string(), vec![0.0, 10.0]);
    let inp = Some(RecordedInputs { t: vec![0.0, 100.0], channels: ch });
    let mut h = ScriptHelmsman::compile(&name, &src, &[], inp).unwrap();
    let snap = |t: f64, hc: f64| Snapshot {
        t,
        psi: hc.to_radians(),
        heading_change: hc.to_radians(),
        u: 1.1,
        speed: 1.1,
        delta_c: 0.17,
        ..Snapshot::default()
    };
    let mut ev = Events::default();
    h.init(&ctx, &Observation { now: snap(0.0, 0.0), prev: None }, &mut ev).unwrap();
    let obs = Observation { now: snap(5.03, 5.1), prev: Some(snap(5.0, 5.0)) };
    let n = 200_000;
    let mut best = f64::INFINITY;
    for _ in 0..15 {
        let t0 = std::time::Instant::now();
        for _ in 0..n {
            std::hint::black_box(h.step(&ctx, &obs, &mut ev).unwrap());
        }
        best = best.min(t0.elapsed().as_nanos() as f64 / n as f64);
    }
    println!("{best:.0} ns/step (best of 15)");
}

/// Prints a standard script's marks, logs and end (SCRIPT=name, PARAMS=k=v,k=v).
#[test]
#[ignore]
fn show_run() {
    let name = std::env::var("SCRIPT").unwrap_or("zigzag".into());
    let params = std::env::var("PARAMS").unwrap_or_default();
    let p: Vec<(&str, &str)> =
        params.split(',').filter(|x| !x.is_empty()).map(|kv| kv.split_once('=').unwrap()).collect();
    let rec = run_std(&name, &p, long(20000.0));
    for m in &rec.marks {
        println!("mark {:9.2} {}", m.t_s, m.label);
    }
    for l in &rec.logs {
        println!("log  {:9.2} {}", l.t_s, l.label);
    }
    println!("{:?}", rec.end);
}
