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
