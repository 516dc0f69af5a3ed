//! The state map a script's `step(s)` and `init(s)` receive, in the user's units.
//!
//! The map is built once and passed to the script as a shared, read-only value; every control
//! step the host overwrites its values in place (no allocation), in the map's own key order.

use crate::sim::{Context, Snapshot};
use crate::units::{deg, mps_to_kn, rps_to_rpm};
use rhai::{Dynamic, FLOAT, Map};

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

/// The changing channels' values in user units, in the order of [`CHANNELS`].
fn channel_values(s: &Snapshot) -> [f64; CHANNELS.len()] {
    [
        s.t,
        deg(s.psi),
        deg(s.heading_change),
        deg(s.r),
        deg(s.phi),
        deg(s.p),
        mps_to_kn(s.speed),
        s.u,
        s.v,
        deg(s.beta),
        deg(s.delta),
        deg(s.delta_c),
        rps_to_rpm(s.n),
        rps_to_rpm(s.n_c),
        s.power / 1000.0,
        s.x,
        s.y,
    ]
}

/// The value of a changing channel in user units; `None` for an unknown name.
pub fn channel(s: &Snapshot, name: &str) -> Option<f64> {
    let i = CHANNELS.iter().position(|c| c.0 == name)?;
    Some(channel_values(s)[i])
}

/// The names of the changing channels, for error messages.
pub fn channel_names() -> String {
    CHANNELS.iter().map(|c| c.0).collect::<Vec<_>>().join(", ")
}

fn values(ctx: &Context, s: &Snapshot) -> [f64; N] {
    let mut v = [0.0; N];
    let k = CHANNELS.len();
    v[..k].copy_from_slice(&channel_values(s));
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
///
/// The map is a shared value marked read-only (a constant for the script): `s.heading = 0`,
/// `s.remove("t")` or `s = 5` are errors, and a copy (`let t = s;`, `this.s = s`) is the
/// script's own. So the host can overwrite the values in place, in the map's key order.
///
/// It may hold only the fields a script can read ([`StateMap::with_fields`]): writing the map
/// is a third of the cost of a call that does little, and a smaller map is searched faster.
pub struct StateMap {
    /// A shared, read-only `Map`: the script reads it through a clone of the handle.
    shared: Dynamic,
    /// The fields in the map, as indices into the array of `values`, in the map's key order.
    order: Vec<usize>,
}

impl StateMap {
    /// The map with every channel and constant.
    pub fn new() -> Self {
        Self::with_fields(None)
    }

    /// The map with the named fields only (names that are no field are left out, so reading
    /// them is the same error as in the whole map), or with all of them for `None`.
    pub fn with_fields(fields: Option<&[String]>) -> Self {
        let included: Vec<usize> =
            (0..N).filter(|&i| fields.is_none_or(|f| f.iter().any(|name_read| name_read == name(i)))).collect();
        let map = Self::fresh_map(&included);
        let order =
            map.keys().map(|key| (0..N).find(|&i| name(i) == key.as_str()).expect("a key of the table")).collect();
        StateMap { shared: Self::share(map), order }
    }

    fn fresh_map(included: &[usize]) -> Map {
        included.iter().map(|&i| (name(i).into(), Dynamic::from_float(0.0))).collect()
    }

    fn share(map: Map) -> Dynamic {
        Dynamic::from_map(map).into_read_only().into_shared().into_read_only()
    }

    /// Writes the current state into the map and returns a handle to pass to the script.
    pub fn update(&mut self, ctx: &Context, s: &Snapshot) -> Dynamic {
        let vals = values(ctx, s);
        if !self.write(&vals) {
            // Not reachable through the script (the map is read-only to it); kept as a guard so
            // a wrong key order can never put a value under another channel's name.
            self.shared = Self::share(Self::fresh_map(&self.order));
            self.write(&vals);
        }
        self.shared.clone()
    }

    /// A handle to the map as last written (to run a call again).
    pub fn handle(&self) -> Dynamic {
        self.shared.clone()
    }

    /// Writes the values in the map's key order; false if the map is not the one built here.
    fn write(&mut self, vals: &[f64; N]) -> bool {
        let Some(mut map) = self.shared.write_lock::<Map>() else { return false };
        if map.len() != self.order.len() {
            return false;
        }
        for (v, &i) in map.values_mut().zip(self.order.iter()) {
            if let Some(mut f) = v.write_lock::<FLOAT>() {
                *f = vals[i];
                continue;
            }
            *v = Dynamic::from_float(vals[i]);
        }
        true
    }
}

impl Default for StateMap {
    fn default() -> Self {
        Self::new()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn channels_in_user_units() {
        let s =
            Snapshot { t: 2.0, psi: 1.0, r: 0.1, speed: 1852.0 / 3600.0, n: 1.5, power: 2500.0, ..Snapshot::default() };
        assert_eq!(channel(&s, "t"), Some(2.0));
        assert!((channel(&s, "heading").unwrap() - 57.29577951308232).abs() < 1e-12);
        assert!((channel(&s, "yaw_rate").unwrap() - 5.729577951308232).abs() < 1e-12);
        assert!((channel(&s, "speed").unwrap() - 1.0).abs() < 1e-12);
        assert_eq!(channel(&s, "rpm"), Some(90.0));
        assert_eq!(channel(&s, "power"), Some(2.5));
        assert_eq!(channel(&s, "L"), None, "constants are not channels");
        assert_eq!(channel(&s, "nope"), None);
    }
}
