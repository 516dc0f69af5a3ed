// reverse_spiral.rhai — the reverse spiral test (Bech), as IMO MSC/Circ.1053 describes it:
// instead of holding rudder angles, a rate-of-turn autopilot holds commanded rates
// of turn, and the mean rudder angle needed for each is measured. It gives the spiral curve of
// an unstable ship inside its loop too, where the direct spiral cannot go.
//
// Each commanded rate of turn is held for `hold` seconds by a PI controller on the rate error
//     δ = kp e' + ki ∫ e' dt',  e' = (r_c − r) L/U0 [deg],  t' = t U0/L,
// limited to the steering gear's maximum (the integral stops growing while the rudder is at the
// limit). Each rate starts with a mark ("rate <deg/s>"), so measures::spiral_points_between_marks
// averages the actual rudder and the rate over the last 20 % of each interval; the script also
// logs its own mean rudder over the last 20 % of each hold.
//
// Parameters (--param K=V):
//   rates  commanded rates of turn [deg/s], comma-separated, from starboard (+) to port (−);
//          "" (default) = the non-dimensional rates r' = r L/U0 = 0.3, 0.25, 0.2, 0.15, 0.1,
//          0.05, 0.02, 0 and their negatives (0.3 is about a hard-over turn), converted with U0/L
//   hold   hold of each rate [s]; 0 (default) = 25 L/U0
//   kp     proportional gain [deg of rudder per deg of r' error], default 4
//   ki     integral gain [deg of rudder per deg of r' error and unit of t'], default 2

const rates_text = param("rates", "");
const hold = param("hold", 0.0);
const kp = param("kp", 4.0);
const ki = param("ki", 2.0);

if hold < 0.0 { throw `hold must not be negative, not ${hold}`; }
if kp <= 0.0 || ki < 0.0 { throw "kp must be positive and ki not negative"; }
const KNOT = 1852.0 / 3600.0;
const DEG = 0.017453292519943295;   // rad per degree
const DEFAULT_RATES_ND = [0.3, 0.25, 0.2, 0.15, 0.1, 0.05, 0.02, 0.0,
                          -0.02, -0.05, -0.1, -0.15, -0.2, -0.25, -0.3];
let given_rates = [];
if rates_text != "" {
    for text in rates_text.split(",") {
        let item = text;
        item.trim();
        given_rates.push(parse_float(item));
    }
}

fn round3(x) { (x * 1000.0).round() / 1000.0 }

// The manoeuvre's state: top-level variables that init sets and step updates (the ones step
// reads every time come last: a name is looked up from the most recent variable back).
let rates = [];      // commanded rates [deg/s]
let hold_s = 0.0;    // hold of each rate [s]
let k = 0;           // current rate
let start = 0.0;     // start of its hold
let sum = 0.0;       // rudder sum over the last 20 %
let count = 0;
let kp_lu = 0.0;     // kp L/U0 [deg of rudder per deg/s of rate error]
let ki_step = 0.0;   // ki L/U0 times the control step in t' (= ki × the control step [s])
let integral = 0.0;  // ki ∫ e' dt' [deg of rudder]
let limit = 0.0;     // the steering gear's maximum [deg]
let rate = 0.0;      // rates[k]
let average_from = 0.0;  // start of the last 20 % of the hold

fn init(s) {
    let lu = s.L / (s.approach_speed * KNOT);            // L/U0 [s]
    kp_lu = kp * lu;
    ki_step = ki * s.control_dt;
    limit = s.max_rudder;
    rates = given_rates;
    if given_rates.is_empty() {
        for r in DEFAULT_RATES_ND { rates.push(r / lu / DEG); }   // r' [rad] → r [deg/s]
    }
    hold_s = if hold > 0.0 { hold } else { 25.0 * lu };
    k = 0;
    rate = rates[0];
    start = 0.0;
    average_from = 0.8 * hold_s;
    integral = 0.0;
    sum = 0.0;
    count = 0;
    mark(`rate ${round3(rate)}`);
}

fn step(s) {
    if s.t >= average_from {
        if s.t - start >= hold_s {
            let mean = if count > 0 { sum / count } else { s.rudder };
            log(`rate ${round3(rate)} deg/s: mean rudder ${round3(mean)}° (rate of turn ${round3(s.yaw_rate)} deg/s)`);
            k += 1;
            if k >= rates.len() {
                stop("reverse spiral complete");
                return ();
            }
            rate = rates[k];
            start = s.t;
            average_from = s.t + 0.8 * hold_s;
            sum = 0.0;
            count = 0;
            mark(`rate ${round3(rate)}`);
        } else {
            sum += s.rudder;
            count += 1;
        }
    }
    // The PI rate autopilot, non-dimensional: e' = e L/U0 with e the rate error [deg/s].
    let e = rate - s.yaw_rate;
    let order = kp_lu * e + integral;
    if order > limit {
        limit
    } else if order < -limit {
        -limit
    } else {
        integral += ki_step * e;
        order
    }
}
