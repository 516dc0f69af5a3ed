use helmsman::model::Ship;
use helmsman::sim::*;
fn main() {
    let ship = Ship::load(std::path::Path::new("ships/otello_ballast.toml"), &[]).unwrap();
    let cfg = RunConfig { duration_s: 1000.0, ..Default::default() };
    let rec = run(&ship, &mut FixedRudder(0.17), &cfg).unwrap();
    println!("{}", rec.samples.len());
}
