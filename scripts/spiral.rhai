// spiral.rhai — the direct spiral test (Dieudonné), as IMO MSC/Circ.1053 describes it: the
// steady rate of turn against the rudder angle, and the instability loop.
//
// The rudder is set to each angle of `steps` in turn — from one side through midship to the
// other, then (with `back`) back again, which shows the loop of an unstable ship — and each angle
// is held until the rate of turn is steady: at least `min_hold`, then until the rate of turn has
// changed by less than `tolerance` (as a non-dimensional rate r' = r L/U0, in rad) over the last
// 2 L/U0, or at most `max_hold`. The steady point of each step is the mean rate over the last
// 20 % of its hold (measures::spiral_points works from the record's constant-order segments);
// the script also marks each step ("rudder <deg>") and logs the rate of turn at its end.
//
// Parameters (--param K=V):
//   steps      rudder angles [deg], comma-separated, default "15,10,5,2,1,0,-1,-2,-5,-10,-15"
//   back       then run the steps back to the first one, default true
//   min_hold   minimum hold of each step [s]; 0 (default) = 15 L/U0
//   max_hold   maximum hold of each step [s]; 0 (default) = 60 L/U0
//   tolerance  steadiness as a change of r' over 2 L/U0 [rad], default 0.002

const steps_text = param("steps", "15,10,5,2,1,0,-1,-2,-5,-10,-15");
const back = param("back", true);
const min_hold = param("min_hold", 0.0);
const max_hold = param("max_hold", 0.0);
const tolerance = param("tolerance", 0.002);

const KNOT = 1852.0 / 3600.0;
const DEG = 0.017453292519943295;   // rad per degree
let steps = [];
for text in steps_text.split(",") {
    let item = text;
    item.trim();
    steps.push(parse_float(item));
}
if steps.is_empty() { throw "steps must list at least one rudder angle"; }
if back {
    let n = steps.len();
    for i in 1..n { steps.push(steps[n - 1 - i]); }
}
if min_hold < 0.0 || max_hold < 0.0 || tolerance <= 0.0 { throw "min_hold and max_hold must not be negative, tolerance must be positive"; }
if max_hold > 0.0 && min_hold > max_hold { throw `min_hold ${min_hold} s is longer than max_hold ${max_hold} s`; }

fn round3(x) { (x * 1000.0).round() / 1000.0 }

// The manoeuvre's state: top-level variables that init sets and step updates.
let k = 0;           // current step
let order = 0.0;     // steps[k]
let start = 0.0;     // start of its hold
let ref_t = 0.0;     // start of the steadiness window
let ref_r = 0.0;     // rate of turn there
let hold_min = 0.0;  // min_hold, max_hold, the window [s] and the tolerance as a change of r [deg/s]
let hold_max = 0.0;
let window = 0.0;
let tol = 0.0;

fn init(s) {
    for st in steps {
        if st.abs() > s.max_rudder { throw `step ${st}° is beyond the ship's maximum rudder ${s.max_rudder}°: the spiral would hold another angle than it reports`; }
    }
    let lu = s.L / (s.approach_speed * KNOT);            // L/U0 [s]
    hold_min = if min_hold > 0.0 { min_hold } else { 15.0 * lu };
    hold_max = max(if max_hold > 0.0 { max_hold } else { 60.0 * lu }, hold_min);
    window = 2.0 * lu;
    tol = tolerance / lu / DEG;
    k = 0;
    order = steps[0];
    start = 0.0;
    ref_t = 0.0;
    ref_r = 0.0;
    mark(`rudder ${order}`);
}

fn step(s) {
    // Every 2 L/U0: is the rate of turn steady (changed less than the tolerance over the window)?
    if s.t - ref_t < window {
        return order;
    }
    let r = s.yaw_rate;
    let steady = r - ref_r < tol && ref_r - r < tol;
    ref_t = s.t;
    ref_r = r;
    let held = s.t - start;
    if (steady && held >= hold_min) || held >= hold_max {
        log(`rudder ${order}°: rate of turn ${round3(r)} deg/s after ${held.round()} s${if steady { "" } else { " (not steady)" }}`);
        k += 1;
        if k >= steps.len() {
            stop("spiral complete");
            return ();
        }
        order = steps[k];
        start = s.t;
        mark(`rudder ${order}`);
    }
    order
}
