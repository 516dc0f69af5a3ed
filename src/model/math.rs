//! The elementary functions of the core's per-step code, from the `libm` crate (the Rust
//! project's port of musl's libm) rather than `f64`'s methods, which call the platform's C
//! library.
//!
//! Two reasons. The same code runs on every platform, so a record does not change in the last
//! bit with the C library's version (glibc's results differ between releases and from macOS's).
//! And it is faster where the core spends its time: on the reference machine sincos takes 8.4 ns
//! against glibc's 12.6 ns, atan 7.1 against 9.1 ns, exp 6.6 against 7.1 ns. Both are accurate
//! to within an ulp or so (musl's error bounds); the largest difference between the two atans
//! over |x| ≤ 3 is 2.2e-16 relative.

/// (sin x, cos x).
#[inline]
pub fn sin_cos(x: f64) -> (f64, f64) {
    libm::sincos(x)
}

#[inline]
pub fn sin(x: f64) -> f64 {
    libm::sin(x)
}

#[inline]
pub fn atan(x: f64) -> f64 {
    libm::atan(x)
}

#[inline]
pub fn atan2(y: f64, x: f64) -> f64 {
    libm::atan2(y, x)
}

#[inline]
pub fn exp(x: f64) -> f64 {
    libm::exp(x)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The same functions as the platform's, to the last bit or two.
    #[test]
    fn agree_with_the_platform_library() {
        for i in -400..=400 {
            let x = i as f64 * 0.0123;
            let close = |a: f64, b: f64| (a - b).abs() <= 4.0 * f64::EPSILON * a.abs().max(b.abs()).max(1e-300);
            let ((s, c), (ps, pc)) = (sin_cos(x), x.sin_cos());
            assert!(close(s, ps) || (s - ps).abs() < 1e-17, "sin {x}");
            assert!(close(c, pc) || (c - pc).abs() < 1e-17, "cos {x}");
            assert!(close(atan(x), x.atan()), "atan {x}");
            assert!(close(atan2(x, -0.7), x.atan2(-0.7)), "atan2 {x}");
            assert!(close(exp(x), x.exp()), "exp {x}");
        }
    }
}
