// reverse_spiral.rhai — the reverse spiral test (Bech), as IMO MSC/Circ.1053 describes it:
// instead of holding rudder angles, a rate-of-turn autopilot holds commanded rates
// of turn, and the mean rudder angle needed for each is measured. It gives the spiral curve of
// an unstable ship inside its loop too, where the direct spiral cannot go.
//
// Each commanded rate of turn is held by a PI controller on the rate error
//     δ = kp e' + ki ∫ e' dt',  e' = (r_c − r) L/U0 [deg],  t' = t U0/L,
// limited to the steering gear's maximum (the integral stops growing while the rudder is at the
// limit), for at least `hold`, then until the point it gives is steady, or at most `max_hold`.
// The point is the mean actual rudder and rate of turn over the last 20 % of the hold
// (measures::reverse_spiral averages them from the record between the marks "rate <deg/s>" that
// start each rate); it is steady when the mean rudder of the two halves of that tail differ by at
// most 0.1° (or 1 %), and their r' = r L/U0 by at most 0.002 per L/U0 between them: the
// measure's own test, so a point the script settles is a point the measure keeps. (The script
// keeps block means of 1/50 of `hold`, not every sample, and asks for 80 % of the measure's
// tolerances to allow for the blocks.) A fixed hold of 25 L/U0 is not enough after the hard-over
// rates: the speed lost there comes back slowly, and the Aida's 0.63 deg/s read 29.2° of rudder
// against 8.2° to port. The script logs each point's mean rudder.
//
// Parameters (--param K=V):
//   rates      commanded rates of turn [deg/s], comma-separated, from starboard (+) to port (−);
//              "" (default) = the non-dimensional rates r' = r L/U0 = 0.3, 0.25, 0.2, 0.15, 0.1,
//              0.05, 0.02, 0 and their negatives (0.3 is about a hard-over turn), converted with U0/L
//   hold       minimum hold of each rate [s]; 0 (default) = 25 L/U0
//   max_hold   maximum hold of each rate [s]; 0 (default) = 4 × hold
//   kp         proportional gain [deg of rudder per deg of r' error], default 4
//   ki         integral gain [deg of rudder per deg of r' error and unit of t'], default 2

const rates_text = param("rates", "");
const hold = param("hold", 0.0);
const max_hold = param("max_hold", 0.0);
const kp = param("kp", 4.0);
const ki = param("ki", 2.0);

if hold < 0.0 || max_hold < 0.0 { throw `hold and max_hold must not be negative, not ${hold} and ${max_hold}`; }
if max_hold > 0.0 && max_hold < hold { throw `max_hold (${max_hold} s) must not be less than hold (${hold} s)`; }
if kp <= 0.0 || ki < 0.0 { throw "kp must be positive and ki not negative"; }
const KNOT = 1852.0 / 3600.0;
const DEG = 0.017453292519943295;   // rad per degree
// The measure's steadiness test (measures::spiral::STEADY_RUDDER_DEG, STEADY_RUDDER_RELATIVE,
// STEADY_RATE_ND_PER_L_PER_U, STEADY_FRACTION).
const STEADY_RUDDER_DEG = 0.1;
const STEADY_RUDDER_RELATIVE = 0.01;
const STEADY_RATE_ND_PER_L_PER_U = 0.002;
const STEADY_FRACTION = 0.2;
const BLOCKS_PER_HOLD = 50;
const BLOCK_TOLERANCE = 0.8;    // of the measure's tolerances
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

// Whether two mean rudder angles a and b [deg] (of the tail's halves) agree within 0.1° or 1 %.
fn rudder_agrees(a, b) {
    let relative = STEADY_RUDDER_RELATIVE * abs(0.5 * (a + b));
    abs(b - a) <= BLOCK_TOLERANCE * if STEADY_RUDDER_DEG > relative { STEADY_RUDDER_DEG } else { relative }
}

// The means of the two halves of the last 20 % of the equal blocks whose means are `blocks`,
// split as the measure splits its samples.
fn tail_halves(blocks) {
    let n = blocks.len();
    let k = (STEADY_FRACTION * n).ceiling().to_int();
    let a = 0.0;
    let b = 0.0;
    for i in (n - k)..(n - k + k / 2) { a += blocks[i]; }
    for i in (n - k + k / 2)..n { b += blocks[i]; }
    [a / (k / 2), b / (k - k / 2)]
}

// The manoeuvre's state: top-level variables that init sets and step updates (the ones step
// reads every time come last: a name is looked up from the most recent variable back).
let rates = [];      // commanded rates [deg/s]
let hold_s = 0.0;    // minimum hold of each rate [s]
let max_hold_s = 0.0;
let lu_s = 0.0;      // L/U0 [s]
let k = 0;           // current rate
let kp_lu = 0.0;     // kp L/U0 [deg of rudder per deg/s of rate error]
let ki_step = 0.0;   // ki L/U0 times the control step in t' (= ki × the control step [s])
let integral = 0.0;  // ki ∫ e' dt' [deg of rudder]
let limit = 0.0;     // the steering gear's maximum [deg]
let rate = 0.0;      // rates[k]
let start = 0.0;     // start of its hold
let block_s = 0.0;   // the blocks' length, hold / 50 [s]
let rudder_blocks = [];   // block means of the rudder [deg] and the rate [deg/s] of this hold
let rate_blocks = [];
let block_start = 0.0;
let rudder_sum = 0.0;     // sums over the current block
let rate_sum = 0.0;
let count = 0;

fn init(s) {
    let lu = s.L / (s.approach_speed * KNOT);            // L/U0 [s]
    kp_lu = kp * lu;
    ki_step = ki * s.control_dt;
    limit = s.max_rudder;
    lu_s = lu;
    rates = given_rates;
    if given_rates.is_empty() {
        for r in DEFAULT_RATES_ND { rates.push(r / lu / DEG); }   // r' [rad] → r [deg/s]
    }
    hold_s = if hold > 0.0 { hold } else { 25.0 * lu };
    max_hold_s = if max_hold > 0.0 { max_hold } else { 4.0 * hold_s };
    k = 0;
    rate = rates[0];
    start = 0.0;
    integral = 0.0;
    block_s = hold_s / BLOCKS_PER_HOLD;
    block_start = 0.0;
    rudder_blocks = [];
    rate_blocks = [];
    rudder_sum = 0.0;
    rate_sum = 0.0;
    count = 0;
    mark(`rate ${round3(rate)}`);
}

fn step(s) {
    rudder_sum += s.rudder;
    rate_sum += s.yaw_rate;
    count += 1;
    if s.t - block_start >= block_s {
        rudder_blocks.push(rudder_sum / count);
        rate_blocks.push(rate_sum / count);
        block_start = s.t;
        rudder_sum = 0.0;
        rate_sum = 0.0;
        count = 0;
    }
    let held = s.t - start;
    if held >= hold_s {
        let steady = false;
        let mean = s.rudder;
        if rudder_blocks.len() >= 10 {
            let d = tail_halves(rudder_blocks);
            let r = tail_halves(rate_blocks);
            mean = 0.5 * (d[0] + d[1]);
            // The halves' centres are half the tail apart: 0.1 of the hold, in L/U0.
            let apart_lu = 0.1 * held / lu_s;
            steady = rudder_agrees(d[0], d[1])
                && abs(r[1] - r[0]) * lu_s * DEG <= BLOCK_TOLERANCE * STEADY_RATE_ND_PER_L_PER_U * apart_lu;
        }
        if steady || held >= max_hold_s {
            let how = if steady { "" } else { " (not steady)" };
            log(`rate ${round3(rate)} deg/s: mean rudder ${round3(mean)}° (rate of turn ${round3(s.yaw_rate)} deg/s)${how}`);
            k += 1;
            if k >= rates.len() {
                stop("reverse spiral complete");
                return ();
            }
            rate = rates[k];
            start = s.t;
            block_start = s.t;
            rudder_blocks = [];
            rate_blocks = [];
            rudder_sum = 0.0;
            rate_sum = 0.0;
            count = 0;
            mark(`rate ${round3(rate)}`);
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
