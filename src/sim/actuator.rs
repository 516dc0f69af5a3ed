//! Actuators as exact piecewise functions of time (MODEL.md §2, §5.3): the steering gear and the
//! governor both follow ẋ = clamp((x_target − x)/T, ±ẋ_max). With T = 0 this is a rate-limited
//! ramp; it is evaluated in closed form, never integrated as a stiff or discontinuous ODE.

/// x(t) of a rate-limited first-order lag started at `x0` towards `target`, `t` ≥ 0 after start.
/// `time_constant` T ≥ 0, `max_rate` > 0 (infinite: a step to the target).
#[inline]
pub fn rate_limited_lag(x0: f64, target: f64, time_constant: f64, max_rate: f64, t: f64) -> f64 {
    let e0 = target - x0;
    let a = e0.abs();
    if a == 0.0 || t <= 0.0 {
        return if t <= 0.0 { x0 } else { target };
    }
    if !max_rate.is_finite() {
        return if time_constant > 0.0 { target - e0 * (-t / time_constant).exp() } else { target };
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
    target - sign * e_start_exp * (-(t - t_linear_end) / time_constant).exp()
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
        let i = if t >= self.segments[last].t0 { last } else { self.segments.partition_point(|s| s.t0 <= t).saturating_sub(1) };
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
        assert!(rate_limited_lag(0.0, 10.0, t_c, rate, 100.0) < 10.0);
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
