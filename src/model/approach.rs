//! The approach condition (MODEL.md §8): the ship runs straight and steady at U0 before a
//! manoeuvre. Either the file gives n at U0 and the thrust factor C_tP is solved so that X = 0, or
//! C_tP is fixed and n is solved from X = 0. The condition is solved in calm water: effects act
//! on the operating point the ship file describes (an engine order does not know the weather).

use super::dynamics::{Controls, State, forces};
use super::file::ApproachSolve;
use super::ship::Ship;
use crate::units::{mps_to_kn, rps_to_rpm};
use std::fmt;

/// A solved approach condition.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Approach {
    /// Approach speed U0 [m/s].
    pub speed_mps: f64,
    /// Propeller speed n [rev/s].
    pub n_rps: f64,
    /// Thrust factor C_tP and torque factor C_Q.
    pub c_tp: f64,
    pub c_q: f64,
    /// Surge force left at the approach state \[N\] (0 to rounding unless the rpm is taken as given).
    pub residual_x_n: f64,
    /// Delivered power at the approach \[W\] (NaN without K_Q).
    pub power_w: f64,
}

/// Why no approach condition exists.
#[derive(Debug, Clone, PartialEq)]
pub struct ApproachError(pub String);

impl fmt::Display for ApproachError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for ApproachError {}

/// Surge force and delivered power, straight ahead at `u` with propeller speed `n`, no effects.
fn straight_surge_force(ship: &Ship, u: f64, n_rps: f64, c_tp: f64, c_q: f64) -> (f64, f64) {
    let s = State { u, ..State::default() };
    let f = forces(ship, &s, &Controls { delta_rad: 0.0, n_rps, c_tp, c_q });
    (f.hull.x + f.propeller.x + f.rudder.x + f.fin.x, f.power_w)
}

/// The ship's thrust factor C_tP (MODEL.md §5.1, §8): solved at the file's (U0, n) pair when the
/// file says so, else the file's `thrust_factor` or 1.
pub fn thrust_factor(ship: &Ship) -> Result<f64, ApproachError> {
    let a = ship.approach;
    match (a.solve, a.rps) {
        (ApproachSolve::ThrustFactor, Some(n)) => {
            // X is linear in C_tP: X_rest + C_tP X_P(1) = 0, solved exactly.
            let (x_without, _) = straight_surge_force(ship, a.speed_mps, 0.0, 1.0, 1.0);
            let (x_with, _) = straight_surge_force(ship, a.speed_mps, n, 1.0, 1.0);
            let x_p1 = x_with - x_without;
            if !(x_p1 > 0.0) {
                return Err(ApproachError(format!(
                    "no thrust factor holds {:.2} kn at {:.1} rpm: the propeller gives no thrust there (K_T ≤ 0)",
                    mps_to_kn(a.speed_mps),
                    rps_to_rpm(n)
                )));
            }
            Ok(-x_without / x_p1)
        }
        _ => Ok(ship.thrust_factor.unwrap_or(1.0)),
    }
}

/// An approach speed must be positive and finite; the message gives it in knots, as it is set.
pub fn check_approach_speed(u0_mps: f64) -> Result<(), ApproachError> {
    if u0_mps.is_finite() && u0_mps > 0.0 {
        Ok(())
    } else {
        Err(ApproachError(format!(
            "the approach speed must be positive, got {:.2} kn ({u0_mps} m/s)",
            mps_to_kn(u0_mps)
        )))
    }
}

/// The approach condition at `speed_mps` (default: the ship file's approach speed).
pub fn solve_approach(ship: &Ship, speed_mps: Option<f64>) -> Result<Approach, ApproachError> {
    let spec = ship.approach;
    let u0 = speed_mps.unwrap_or(spec.speed_mps);
    check_approach_speed(u0)?;
    let c_tp = thrust_factor(ship)?;
    let c_q = ship.torque_factor.unwrap_or(c_tp);
    let same_speed = (u0 - spec.speed_mps).abs() <= 1e-9 * spec.speed_mps;
    let n = match (spec.solve, spec.rps) {
        (ApproachSolve::ThrustFactor | ApproachSolve::None, Some(n)) if same_speed => n,
        _ => solve_rps(ship, u0, c_tp, c_q)?,
    };
    let (residual_x_n, power_w) = straight_surge_force(ship, u0, n, c_tp, c_q);
    if let Some(e) = &ship.engine {
        let limit = e.load_limit_w(n, ship.effects.power_limit_scale);
        if n > e.max_rps() * (1.0 + 1e-9) || power_w > limit * (1.0 + 1e-9) {
            return Err(ApproachError(format!(
                "{:.2} kn is beyond the engine: it needs {:.1} rpm and {:.0} kW, the limit there is {:.0} kW (max {:.1} rpm)",
                mps_to_kn(u0),
                rps_to_rpm(n),
                power_w / 1e3,
                limit / 1e3,
                rps_to_rpm(e.max_rps())
            )));
        }
    }
    Ok(Approach { speed_mps: u0, n_rps: n, c_tp, c_q, residual_x_n, power_w })
}

/// n with X(U0, n) = 0 by bisection on a bracket [0, n_max]; X rises with n (K_T falls with J).
fn solve_rps(ship: &Ship, u0: f64, c_tp: f64, c_q: f64) -> Result<f64, ApproachError> {
    let x = |n: f64| straight_surge_force(ship, u0, n, c_tp, c_q).0;
    let n_hi = match &ship.engine {
        Some(e) => e.max_rps(),
        // Without an engine, a slip of 0.95 bounds any sensible operating point.
        None => u0 * (1.0 - ship.propeller.w_p0) / (0.05 * ship.propeller.pitch_m),
    };
    if !(x(n_hi) > 0.0) {
        return Err(ApproachError(format!(
            "no propeller speed holds {:.2} kn: even at {:.1} rpm the resistance exceeds the thrust",
            mps_to_kn(u0),
            rps_to_rpm(n_hi)
        )));
    }
    let (mut lo, mut hi) = (0.0, n_hi);
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            break;
        }
        if x(mid) > 0.0 { hi = mid } else { lo = mid }
    }
    // Take the end whose |X| is smaller: a straight run then holds its speed to rounding.
    let n = if x(lo).abs() <= x(hi).abs() { lo } else { hi };
    // The bisection assumes X rising through zero on the bracket; if X(0) is not a resistance
    // (negative), or the end is not a root, say so rather than return a speed that is none.
    let resistance = -x(0.0);
    if !(resistance > 0.0 && x(n).abs() <= 1e-6 * resistance) {
        return Err(ApproachError(format!(
            "no propeller speed holds {:.2} kn: the surge force does not pass through zero between 0 and {:.1} rpm (X = {:.4e} N at {:.1} rpm)",
            mps_to_kn(u0),
            rps_to_rpm(n_hi),
            x(n),
            rps_to_rpm(n)
        )));
    }
    Ok(n)
}
