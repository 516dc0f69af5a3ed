//! The state map a script's `step(s)` and `init(s)` receive, in the user's units.
//!
//! The map is built once and passed to the script as a shared value; every control step the host
//! overwrites its values in place (no allocation), in the map's own key order.

use crate::sim::{Context, Snapshot};
use crate::units::{deg, mps_to_kn, rps_to_rpm};
use rhai::{Dynamic, Map};

/// The channels that change along a run, with their units (the names are a contract).
pub const CHANNELS: [(&str, &str); 17] = [
    ("t", "s"),
    ("heading", "deg, unwrapped"),
    ("heading_change", "deg since the start"),
    ("yaw_rate", "deg/s"),
    ("roll", "deg, + starboard side down"),
    ("roll_rate", "deg/s"),
    ("speed", "kn"),
    ("u", "m/s"),
    ("v", "m/s"),
    ("drift", "deg"),
    ("rudder", "deg, actual, + starboard"),
    ("rudder_order", "deg"),
    ("rpm", "rev/min, actual"),
    ("rpm_order", "rev/min"),
    ("power", "kW, delivered (NaN without a torque curve)"),
    ("x", "m north of the start"),
    ("y", "m east of the start"),
];

/// The ship's and the run's constants in the same map.
pub const CONSTANTS: [(&str, &str); 7] = [
    ("L", "m, length between perpendiculars"),
    ("B", "m, beam"),
    ("approach_speed", "kn"),
    ("approach_rpm", "rev/min"),
    ("max_rudder", "deg, the steering gear's limit"),
    ("dt", "s, integration step"),
    ("control_dt", "s, control step (the interval between calls of step)"),
];

const N: usize = CHANNELS.len() + CONSTANTS.len();

/// The value of a changing channel in user units; `None` for an unknown name.
pub fn channel(s: &Snapshot, name: &str) -> Option<f64> {
    Some(match name {
        "t" => s.t,
        "heading" => deg(s.psi),
        "heading_change" => deg(s.heading_change),
        "yaw_rate" => deg(s.r),
        "roll" => deg(s.phi),
        "roll_rate" => deg(s.p),
        "speed" => mps_to_kn(s.speed),
        "u" => s.u,
        "v" => s.v,
        "drift" => deg(s.beta),
        "rudder" => deg(s.delta),
        "rudder_order" => deg(s.delta_c),
        "rpm" => rps_to_rpm(s.n),
        "rpm_order" => rps_to_rpm(s.n_c),
        "power" => s.power / 1000.0,
        "x" => s.x,
        "y" => s.y,
        _ => return None,
    })
}

/// The names of the changing channels, for error messages.
pub fn channel_names() -> String {
    CHANNELS.iter().map(|c| c.0).collect::<Vec<_>>().join(", ")
}

fn values(ctx: &Context, s: &Snapshot) -> [f64; N] {
    let mut v = [0.0; N];
    for (i, (name, _)) in CHANNELS.iter().enumerate() {
        v[i] = channel(s, name).unwrap_or(f64::NAN);
    }
    let k = CHANNELS.len();
    v[k] = ctx.ship.l;
    v[k + 1] = ctx.ship.b;
    v[k + 2] = mps_to_kn(ctx.approach.speed_mps);
    v[k + 3] = rps_to_rpm(ctx.approach.n_rps);
    v[k + 4] = deg(ctx.ship.rudder.max_rad);
    v[k + 5] = ctx.dt_s;
    v[k + 6] = ctx.control_dt_s;
    v
}

fn name(i: usize) -> &'static str {
    if i < CHANNELS.len() { CHANNELS[i].0 } else { CONSTANTS[i - CHANNELS.len()].0 }
}

/// The state map handed to the script, reused from step to step.
pub struct StateMap {
    /// A shared `Map`: the script reads it through a clone of the handle.
    shared: Dynamic,
    /// For the k-th entry of the map in its key order, the index into [`values`].
    order: [usize; N],
}

impl StateMap {
    pub fn new() -> Self {
        let map = Self::fresh_map();
        let mut order = [0; N];
        for (k, key) in map.keys().enumerate() {
            order[k] = (0..N).find(|&i| name(i) == key.as_str()).expect("a key of the table");
        }
        StateMap { shared: Dynamic::from_map(map).into_shared(), order }
    }

    fn fresh_map() -> Map {
        (0..N).map(|i| (name(i).into(), Dynamic::from_float(0.0))).collect()
    }

    /// Writes the current state into the map and returns a handle to pass to the script.
    pub fn update(&mut self, ctx: &Context, s: &Snapshot) -> Dynamic {
        let vals = values(ctx, s);
        if !self.write(&vals) {
            // The script changed the map it was given (added or removed keys, or assigned another
            // value to its parameter): start again from a clean map so the key order holds.
            self.shared = Dynamic::from_map(Self::fresh_map()).into_shared();
            self.write(&vals);
        }
        self.shared.clone()
    }

    /// Writes the values in the map's key order; false if the map is not the one built here.
    fn write(&mut self, vals: &[f64; N]) -> bool {
        let Some(mut map) = self.shared.write_lock::<Map>() else { return false };
        let intact = map.len() == N && map.keys().zip(self.order.iter()).all(|(k, &i)| k.as_str() == name(i));
        if intact {
            for (v, &i) in map.values_mut().zip(self.order.iter()) {
                *v = Dynamic::from_float(vals[i]);
            }
        }
        intact
    }
}

impl Default for StateMap {
    fn default() -> Self {
        Self::new()
    }
}
