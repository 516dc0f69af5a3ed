// vszz.rhai — the very small zig-zag: a 5° rudder reversed at 1° of heading change. It is the
// IMO zig-zag procedure (MSC.137(76), MSC/Circ.1053) with small angles, a course-keeping
// manoeuvre: it shows how the ship answers small rudder near midship, where an unstable ship's
// loop lies, and gives the data to fit a linear (Nomoto) response.
//
// The procedure is that of zigzag.rhai: rudder to `first` side at t = 0 (execute 1); each time
// the heading has changed by `check` to the rudder side, the rudder is reversed at the exact
// crossing time (crossing() and `at:`), marked "execute N"; after the last execute the run ends
// when the heading comes back through the check angle (or, with `pullout`, the rudder returns to
// midship and is held for `pullout_time`).
//
// Parameters (--param K=V):
//   rudder        rudder angle [deg], default 5
//   check         heading check angle [deg], default 1
//   first         side of the first rudder order: "starboard" (default) or "port"
//   executes      number of executes, the first included, default 10
//   pullout       end with the rudder at midship, default false
//   pullout_time  hold after a pull-out [s]; 0 (default) = 20 L/U0

const rudder = param("rudder", 5.0);
const check = param("check", 1.0);
const first = param("first", "starboard");
const executes = param("executes", 10);
const pullout = param("pullout", false);
const pullout_time = param("pullout_time", 0.0);

if rudder <= 0.0 { throw `rudder must be a positive angle in degrees, not ${rudder}`; }
if check <= 0.0 || check > 90.0 { throw `check must be a heading change in (0, 90] degrees, not ${check}`; }
if type_of(executes) != "i64" || executes < 1 { throw `executes must be a whole number, at least 1, not ${executes}`; }
if pullout_time < 0.0 { throw `pullout_time must not be negative, not ${pullout_time}`; }
const KNOT = 1852.0 / 3600.0;
let first_side = if first == "starboard" { 1.0 } else if first == "port" { -1.0 } else {
    throw `first must be "starboard" or "port", not "${first}"`;
};

// The manoeuvre's state: top-level variables that init sets and step updates (reading them is
// cheaper than fields of `this`, and a run's init starts them afresh).
let side = 0.0;      // side of the rudder order: +1 starboard, -1 port; 0 in the pull-out
let level = 0.0;     // the next execute comes when side × heading change reaches this
let n = 0;           // executes given
let end_t = 0.0;     // end of the pull-out hold

fn init(s) {
    if rudder > s.max_rudder { throw `rudder ${rudder}° is beyond the ship's maximum ${s.max_rudder}°: the zig-zag would not be the one asked for`; }
    side = first_side;
    level = check;
    n = 1;
    end_t = 0.0;
    mark("execute 1");
}

fn step(s) {
    // Until the heading passes the check angle on the rudder side, hold the rudder.
    if side * s.heading_change < level {
        return side * rudder;
    }
    if side == 0.0 {
        // The pull-out: midship until the end of the hold.
        if s.t >= end_t { stop("very small zig-zag and pull-out complete"); }
        return 0.0;
    }
    // The check angle was crossed in the last control step: the exact time.
    let tc = crossing("heading_change", side * check) ?? s.t;
    if n < executes {
        n += 1;
        side = -side;
        mark(`execute ${n}`, tc);
        return #{ rudder: side * rudder, at: tc };
    }
    if !pullout {
        stop(`very small zig-zag complete: ${executes} executes`);
        return ();
    }
    side = 0.0;
    level = -1.0;    // never reached at midship: every step comes here
    end_t = tc + if pullout_time > 0.0 { pullout_time } else { 20.0 * s.L / (s.approach_speed * KNOT) };
    mark("pullout", tc);
    #{ rudder: 0.0, at: tc }
}
