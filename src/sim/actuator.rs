//! Actuators as exact piecewise functions of time (MODEL.md §2, §5.3): the steering gear and the
//! governor both follow ẋ = clamp((x_target − x)/T, ±ẋ_max). With T = 0 this is a rate-limited
//! ramp; it is evaluated in closed form, never integrated as a stiff or discontinuous ODE.

use crate::model::math;

/// x(t) of a rate-limited first-order lag started at `x0` towards `target`, `t` ≥ 0 after start.
/// `time_constant` T ≥ 0, `max_rate` > 0 (infinite: a step to the target).
///
/// A step (T = 0, no rate limit) is at its target from its start, t = 0 included: the order is
/// in force from the instant it is given, so an RK4 step that starts there evaluates its first
/// stage with it, as the other three. At the old value that stage made the step first order in
/// time (MODEL.md §12 holds the orders over the step). Every other actuator is continuous.
#[inline]
pub fn rate_limited_lag(x0: f64, target: f64, time_constant: f64, max_rate: f64, t: f64) -> f64 {
    let e0 = target - x0;
    let a = e0.abs();
    if a == 0.0 || t < 0.0 {
        return x0;
    }
    if !max_rate.is_finite() {
        return if time_constant > 0.0 { target - e0 * math::exp(-t / time_constant) } else { target };
    }
    let sign = e0.signum();
    // Below |e| = T ẋ_max the lag is linear (exponential); above, the rate limit holds.
    let threshold = time_constant * max_rate;
    let (t_linear_end, e_start_exp) = if a > threshold { ((a - threshold) / max_rate, threshold) } else { (0.0, a) };
    if t <= t_linear_end {
        return x0 + sign * max_rate * t;
    }
    if time_constant <= 0.0 {
        return target;
    }
    target - sign * e_start_exp * math::exp(-(t - t_linear_end) / time_constant)
}

/// One piece of an actuator's history: from `t0` it moves from `x0` towards `target`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Segment {
    pub t0: f64,
    pub x0: f64,
    pub target: f64,
}

/// An actuator's whole history, so that the value at any earlier time is exact
/// (the steering-delay effect reads δ(t − s)).
#[derive(Debug, Clone)]
pub struct Actuator {
    pub time_constant: f64,
    pub max_rate: f64,
    segments: Vec<Segment>,
}

impl Actuator {
    pub fn new(x0: f64, time_constant: f64, max_rate: f64) -> Self {
        Actuator { time_constant, max_rate, segments: vec![Segment { t0: f64::NEG_INFINITY, x0, target: x0 }] }
    }

    /// Value at time `t` (before the first order: the initial value).
    #[inline]
    pub fn at(&self, t: f64) -> f64 {
        let last = self.segments.len() - 1;
        let i = if t >= self.segments[last].t0 {
            last
        } else {
            self.segments.partition_point(|s| s.t0 <= t).saturating_sub(1)
        };
        let s = &self.segments[i];
        if s.t0 == f64::NEG_INFINITY {
            return s.x0;
        }
        rate_limited_lag(s.x0, s.target, self.time_constant, self.max_rate, t - s.t0)
    }

    /// The current target.
    pub fn target(&self) -> f64 {
        self.segments[self.segments.len() - 1].target
    }

    /// Orders `target` from time `t` (≥ every earlier order's time); a repeated order is a no-op.
    pub fn order(&mut self, t: f64, target: f64) {
        if target == self.target() {
            return;
        }
        let x0 = self.at(t);
        self.segments.push(Segment { t0: t, x0, target });
    }

    /// Forgets every order given after time `t` (for re-integrating from an earlier instant).
    pub fn truncate_after(&mut self, t: f64) {
        while self.segments.len() > 1 && self.segments[self.segments.len() - 1].t0 > t {
            self.segments.pop();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pure_ramp_reaches_the_order_at_the_rate() {
        let r = 2.32f64.to_radians();
        let target = 35f64.to_radians();
        assert!((rate_limited_lag(0.0, target, 0.0, r, 5.0) - 5.0 * r).abs() < 1e-15);
        assert_eq!(rate_limited_lag(0.0, target, 0.0, r, 100.0), target);
    }

    #[test]
    fn lag_is_continuous_where_rate_limit_ends() {
        let (t_c, rate) = (2.0, 1.0);
        let t1 = (10.0 - t_c * rate) / rate;
        let a = rate_limited_lag(0.0, 10.0, t_c, rate, t1 - 1e-9);
        let b = rate_limited_lag(0.0, 10.0, t_c, rate, t1 + 1e-9);
        assert!((a - b).abs() < 1e-8);
        let late = rate_limited_lag(0.0, 10.0, t_c, rate, t1 + 3.0 * t_c);
        assert!((10.0 - late - 2.0 * (-3f64).exp()).abs() < 1e-12, "exponential approach after the ramp");
    }

    #[test]
    fn actuator_history_is_exact_after_new_orders() {
        let mut a = Actuator::new(0.0, 0.0, 1.0);
        a.order(0.0, 10.0);
        a.order(4.0, -10.0);
        assert_eq!(a.at(-1.0), 0.0);
        assert_eq!(a.at(2.0), 2.0);
        assert_eq!(a.at(6.0), 2.0);
        assert_eq!(a.at(30.0), -10.0);
        a.truncate_after(3.0);
        assert_eq!(a.at(6.0), 6.0);
    }
}

/// A measured input channel prescribed as a function of time (a replay drives the rudder and the
/// propeller with the recorded values, open loop): linear interpolation, held outside the span.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    t: Vec<f64>,
    x: Vec<f64>,
}

impl Series {
    /// A series from increasing times and values of equal length (at least one point).
    pub fn new(t: Vec<f64>, x: Vec<f64>) -> Result<Series, String> {
        if t.is_empty() || t.len() != x.len() {
            return Err(format!(
                "a prescribed input needs equal, non-zero numbers of times and values ({} and {})",
                t.len(),
                x.len()
            ));
        }
        if t.windows(2).any(|w| !(w[1] > w[0])) {
            return Err("a prescribed input's times must increase".into());
        }
        if t.iter().chain(&x).any(|v| !v.is_finite()) {
            return Err("a prescribed input must be finite".into());
        }
        Ok(Series { t, x })
    }

    #[inline]
    pub fn at(&self, tq: f64) -> f64 {
        let n = self.t.len();
        if !(tq > self.t[0]) {
            return self.x[0];
        }
        if tq >= self.t[n - 1] {
            return self.x[n - 1];
        }
        let i = self.t.partition_point(|&v| v <= tq) - 1;
        let f = (tq - self.t[i]) / (self.t[i + 1] - self.t[i]);
        self.x[i] + f * (self.x[i + 1] - self.x[i])
    }
}
