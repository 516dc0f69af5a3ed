// zigzag.rhai — the x°/y° zig-zag test (Kempf), as IMO MSC.137(76) and MSC/Circ.1053
// describe it.
//
// From a steady straight approach, the rudder is put over to `first` side at t = 0 (execute 1).
// When the heading has changed by `check` degrees to that side the rudder is reversed to the
// same angle on the other side (execute 2); when the heading has changed by `check` to the other
// side it is reversed again (execute 3); and so on. Each execute is given at the exact time the
// heading crossed the check angle (interpolated with crossing() and applied with `at:`), so the
// measures do not depend on the control step, and marked "execute N" in the record.
//
// After the last execute the swing is left to reverse — the last overshoot completes — and the
// run ends when the heading comes back through the check angle, i.e. where execute N+1 would be.
// With `pullout` the rudder is then returned to midship instead and held for `pullout_time`
// before the run stops (the residual rate of turn is the pull-out measure).
//
// Parameters (--param K=V):
//   rudder        rudder angle x [deg], default 10
//   check         heading check angle y [deg], default = rudder
//   first         side of the first rudder order: "starboard" (default) or "port"
//   executes      number of executes, the first included, default 4 (three overshoots)
//   pullout       end with the rudder at midship, default false
//   pullout_time  hold after a pull-out [s]; 0 (default) = 20 L/U0

const rudder = param("rudder", 10.0);
const check = param("check", rudder);
const first = param("first", "starboard");
const executes = param("executes", 4);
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
        if s.t >= end_t { stop("zig-zag and pull-out complete"); }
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
        stop(`zig-zag complete: ${executes} executes`);
        return ();
    }
    side = 0.0;
    level = -1.0;    // never reached at midship: every step comes here
    end_t = tc + if pullout_time > 0.0 { pullout_time } else { 20.0 * s.L / (s.approach_speed * KNOT) };
    mark("pullout", tc);
    #{ rudder: 0.0, at: tc }
}
