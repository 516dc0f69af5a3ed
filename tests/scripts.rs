use helmsman::model::ship::Ship;
use helmsman::script::{standard_script, ScriptHelmsman};
use helmsman::sim::{run, RunConfig};
use std::path::Path;

fn kvlcc2() -> Ship {
    Ship::load(Path::new("ships/kvlcc2_model.toml"), &[]).expect("the KVLCC2 model loads")
}

#[test]
fn explore() {
    let ship = kvlcc2();
    let mut h = ScriptHelmsman::compile("zigzag.rhai", standard_script("zigzag").unwrap(), &[], None).unwrap();
    let rec = run(&ship, &mut h, &RunConfig { duration_s: 300.0, ..Default::default() }).unwrap();
    println!("{:?}", rec.end);
    println!("{:?}", rec.marks);
    println!("{:?}", helmsman::measures::zigzag(&rec));
}

#[test]
#[ignore]
fn profile_loop() {
    use helmsman::sim::{Context, Events, Helmsman, Observation, Snapshot};
    let ship = kvlcc2();
    let approach = helmsman::model::approach::solve_approach(&ship, None).unwrap();
    let ctx = Context { ship: &ship, approach: &approach, dt_s: 0.03, control_dt_s: 0.03 };
    let name = std::env::var("SCRIPT").unwrap_or("zigzag".into());
    let src = match std::env::var("SCRIPT_FILE") { Ok(f) => std::fs::read_to_string(f).unwrap(), Err(_) => standard_script(&name).unwrap().to_string() };
    let mut h = ScriptHelmsman::compile(&name, &src, &[], None).unwrap();
    let snap = |t: f64, hc: f64| Snapshot { t, psi: hc.to_radians(), heading_change: hc.to_radians(), u: 1.1, speed: 1.1, delta_c: 0.17, ..Snapshot::default() };
    let mut ev = Events::default();
    h.init(&ctx, &Observation { now: snap(0.0, 0.0), prev: None }, &mut ev).unwrap();
    let obs = Observation { now: snap(5.03, 5.1), prev: Some(snap(5.0, 5.0)) };
    let n = 2_000_000;
    let t0 = std::time::Instant::now();
    for _ in 0..n {
        std::hint::black_box(h.step(&ctx, &obs, &mut ev).unwrap());
    }
    println!("{} ns/step", t0.elapsed().as_nanos() as f64 / n as f64);
}
