//! Generalised force of one component in body axes: X surge \[N\], Y sway \[N\], N yaw [N·m] about
//! the body origin (midship for N as in MODEL.md §3), K roll [N·m].

use super::math;
use std::ops::{Add, AddAssign};

#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct Forces {
    pub x: f64,
    pub y: f64,
    pub n: f64,
    pub k: f64,
}

impl Forces {
    pub const ZERO: Forces = Forces { x: 0.0, y: 0.0, n: 0.0, k: 0.0 };

    pub fn is_finite(&self) -> bool {
        self.x.is_finite() && self.y.is_finite() && self.n.is_finite() && self.k.is_finite()
    }

    pub fn as_array(&self) -> [f64; 4] {
        [self.x, self.y, self.n, self.k]
    }
}

/// atan2(y, x) \[rad\]. In the right half-plane as atan(y/x), which is the same angle at half the
/// cost of libm's atan2; the drift and wind angles of a ship under way are nearly always there.
#[inline]
pub fn angle_of(y: f64, x: f64) -> f64 {
    if x > 0.0 { math::atan(y / x) } else { math::atan2(y, x) }
}

impl Add for Forces {
    type Output = Forces;
    #[inline]
    fn add(self, o: Forces) -> Forces {
        Forces { x: self.x + o.x, y: self.y + o.y, n: self.n + o.n, k: self.k + o.k }
    }
}

impl AddAssign for Forces {
    #[inline]
    fn add_assign(&mut self, o: Forces) {
        *self = *self + o;
    }
}
