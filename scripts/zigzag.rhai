// zigzag.rhai — the x°/y° zig-zag test (Kempf), as IMO MSC.137(76) and MSC/Circ.1053 §3.3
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

let rudder = param("rudder", 10.0);
let check = param("check", rudder);
let first = param("first", "starboard");
let executes = param("executes", 4);
let pullout = param("pullout", false);
let pullout_time = param("pullout_time", 0.0);

if rudder <= 0.0 { throw `rudder must be a positive angle in degrees, not ${rudder}`; }
if check <= 0.0 { throw `check must be a positive heading change in degrees, not ${check}`; }
if executes < 1 { throw `executes must be at least 1, not ${executes}`; }
if pullout_time < 0.0 { throw `pullout_time must not be negative, not ${pullout_time}`; }
const KNOT = 1852.0 / 3600.0;
let first_side = if first == "starboard" { 1.0 } else if first == "port" { -1.0 } else {
    throw `first must be "starboard" or "port", not "${first}"`;
};

fn init(s) {
    this.side = first_side;     // side of the current rudder order: +1 starboard, -1 port
    this.n = 1;                 // executes given
    this.phase = "zigzag";      // then "pullout"
    this.end_t = 0.0;
    mark("execute 1");
}

fn step(s) {
    if this.phase == "pullout" {
        if s.t >= this.end_t { stop("zig-zag and pull-out complete"); }
        return 0.0;
    }
    // The heading swings toward the rudder side until it passes the check angle on that side.
    let tc = crossing("heading_change", this.side * check);
    if tc == () {
        return this.side * rudder;
    }
    if this.n < executes {
        this.n += 1;
        this.side = -this.side;
        mark(`execute ${this.n}`, tc);
        return #{ rudder: this.side * rudder, at: tc };
    }
    if !pullout {
        stop(`zig-zag complete: ${executes} executes`);
        return ();
    }
    let hold = if pullout_time > 0.0 { pullout_time } else { 20.0 * s.L / (s.approach_speed * KNOT) };
    this.phase = "pullout";
    this.end_t = tc + hold;
    mark("pullout", tc);
    #{ rudder: 0.0, at: tc }
}
