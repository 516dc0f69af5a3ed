//! The record of a run: one sample per output interval, the events and the end reason.

use crate::model::dynamics::ForceBreakdown;
use crate::model::forces::angle_of;
use serde::Serialize;

/// Why a run ended (MODEL.md §12; the strings are a contract).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum EndReason {
    Duration,
    ScriptStop,
    LowSpeed,
    DriftOutOfRange,
    Capsize,
    NonFinite,
    ScriptError,
}

impl EndReason {
    pub fn as_str(&self) -> &'static str {
        match self {
            EndReason::Duration => "duration",
            EndReason::ScriptStop => "script_stop",
            EndReason::LowSpeed => "low_speed",
            EndReason::DriftOutOfRange => "drift_out_of_range",
            EndReason::Capsize => "capsize",
            EndReason::NonFinite => "non_finite",
            EndReason::ScriptError => "script_error",
        }
    }
}

impl std::fmt::Display for EndReason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

/// How and when a run ended.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct End {
    pub reason: EndReason,
    pub t_s: f64,
    /// Human explanation (the script's stop reason, the error, the range left).
    pub message: String,
}

/// An event in the record: a script's `mark`, or a `log` line.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Event {
    pub t_s: f64,
    pub label: String,
}

/// A change of the rudder or propeller order at its exact instant (an order given with `at`
/// falls between samples; measures read the exact execute times from here).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct OrderChange {
    pub t_s: f64,
    /// Ordered rudder δ_c \[rad\] and propeller speed n_c [rev/s] from `t_s` on.
    pub rudder_rad: f64,
    pub n_rps: f64,
}

/// One output sample, SI. Positions are of the midship point (MODEL.md §2).
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Sample {
    pub t: f64,
    /// Midship point, north and east of the start \[m\].
    pub x: f64,
    pub y: f64,
    /// Heading ψ \[rad\], unwrapped.
    pub psi: f64,
    /// Velocities through the water at the body origin [m/s], rates [rad/s].
    pub u: f64,
    pub v: f64,
    pub r: f64,
    pub p: f64,
    pub phi: f64,
    /// Total speed U [m/s] and drift β \[rad\].
    pub speed: f64,
    pub beta: f64,
    /// Actual and ordered rudder angle \[rad\].
    pub delta: f64,
    pub delta_c: f64,
    /// Actual and ordered propeller speed [rev/s].
    pub n: f64,
    pub n_c: f64,
    /// Propeller thrust \[N\] and delivered power \[W\].
    pub thrust: f64,
    pub power: f64,
    /// Force components at this sample.
    pub forces: ForceBreakdown,
}

impl Sample {
    /// The sample with its sway velocity, speed and drift moved from a body origin `origin_x_m`
    /// forward of midship to the midship point: v_midship = v − x_o r (rigid body). Measured
    /// data are at midship (the import moves them there), so this is what they compare with.
    pub fn at_midship(&self, origin_x_m: f64) -> Sample {
        if origin_x_m == 0.0 {
            return *self;
        }
        let v = self.v - origin_x_m * self.r;
        Sample { v, speed: self.u.hypot(v), beta: angle_of(-v, self.u), ..*self }
    }
}

/// The whole run.
#[derive(Debug, Clone, Serialize)]
pub struct Record {
    pub ship: String,
    /// L \[m\], approach speed U0 [m/s] and propeller speed [rev/s], model scale λ.
    pub lpp_m: f64,
    pub approach_speed_mps: f64,
    pub approach_rps: f64,
    pub scale: f64,
    pub dt_s: f64,
    pub control_dt_s: f64,
    pub samples: Vec<Sample>,
    /// The body origin the samples' velocities are of, forward of midship \[m\]: x_G in the
    /// thesis form (MODEL.md §3), 0 in the MMG form and for measured records (midship).
    pub origin_x_m: f64,
    /// The ship's largest rudder angle \[rad\]; infinite when unknown (a measured record).
    pub max_rudder_rad: f64,
    pub marks: Vec<Event>,
    pub logs: Vec<Event>,
    /// Every change of the orders, at its exact time.
    pub orders: Vec<OrderChange>,
    pub end: End,
    /// The thesis slip clamp s ∈ [0, 0.95] was active at some sample (MODEL.md §6 guard).
    pub slip_clamped: bool,
    /// The first rpm order of the helmsman that the engine's limit capped (also in `logs`).
    pub rpm_capped: Option<Event>,
}

impl Record {
    pub fn last(&self) -> Option<&Sample> {
        self.samples.last()
    }

    /// Moves every sample's velocities to the midship point ([`Sample::at_midship`]).
    pub fn velocities_at_midship(&mut self) {
        for s in &mut self.samples {
            *s = s.at_midship(self.origin_x_m);
        }
        self.origin_x_m = 0.0;
    }

    /// The exact time of a rudder-order change recorded in (t_before, t_after], if any.
    pub fn rudder_order_time_between(&self, t_before: f64, t_after: f64) -> Option<f64> {
        let mut prev = self.orders.iter().rev().find(|o| o.t_s <= t_before).map(|o| o.rudder_rad);
        for o in self.orders.iter().filter(|o| o.t_s > t_before && o.t_s <= t_after) {
            if prev != Some(o.rudder_rad) {
                return Some(o.t_s);
            }
            prev = Some(o.rudder_rad);
        }
        None
    }
}
