use helmsman::model::Ship;
use helmsman::sim::*;
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let sets: Vec<(String,String)> = args[2..].iter().map(|a| { let (k,v)=a.split_once('=').unwrap(); (k.to_string(), v.to_string())}).collect();
    let ship = Ship::load(std::path::Path::new(&args[1]), &sets).unwrap();
    for side in [1.0f64, -1.0] {
        let cfg = RunConfig { duration_s: std::env::var("DUR").map(|v| v.parse().unwrap()).unwrap_or(200.0), speed_mps: std::env::var("U0").ok().map(|v| v.parse().unwrap()), ..Default::default() };
        let rec = run(&ship, &mut FixedRudder(side * 35f64.to_radians()), &cfg).unwrap();
        let l = ship.l;
        let mut ad = None; let mut dt = None;
        for w in rec.samples.windows(2) {
            let (a, b) = (&w[0], &w[1]);
            for (lvl, out) in [(90f64, &mut ad), (180f64, &mut dt)] {
                let lv = lvl.to_radians() * side;
                if out.is_none() && (a.psi - lv) * (b.psi - lv) <= 0.0 && a.psi != b.psi {
                    let f = (lv - a.psi) / (b.psi - a.psi);
                    *out = Some((a.x + f * (b.x - a.x), a.y + f * (b.y - a.y)));
                }
            }
        }
        let (adx, ady) = ad.unwrap(); let (_, dty) = dt.unwrap();
        println!("side {side}: n={:.4} rps AD {:.4} TR {:.4} DT {:.4} end {:?} dt {}", rec.approach_rps, adx / l, side * ady / l, side * dty / l, rec.end.reason, rec.dt_s);
    }
}
