//! Unit conversions at the edges. Everything inside the core is SI (m, s, rad, kg, N, W, rev/s);
//! degrees, knots and rpm appear only in files, the CLI, the TUI and scripts (MODEL.md §1).

/// One international knot in m/s.
pub const KNOT_MPS: f64 = 1852.0 / 3600.0;
/// Standard gravity [m/s²] (MODEL.md §1).
pub const G_MPS2: f64 = 9.81;
/// Kinematic viscosity of sea water [m²/s] (MODEL.md §1).
pub const NU_M2PS: f64 = 1.19e-6;
/// Air density [kg/m³] for the wind model (MODEL.md §10).
pub const RHO_AIR_KGPM3: f64 = 1.225;

pub fn kn_to_mps(kn: f64) -> f64 {
    kn * KNOT_MPS
}
pub fn mps_to_kn(mps: f64) -> f64 {
    mps / KNOT_MPS
}
pub fn deg(rad: f64) -> f64 {
    rad.to_degrees()
}
pub fn rad(deg: f64) -> f64 {
    deg.to_radians()
}
/// Revolutions per minute to revolutions per second.
pub fn rpm_to_rps(rpm: f64) -> f64 {
    rpm / 60.0
}
pub fn rps_to_rpm(rps: f64) -> f64 {
    rps * 60.0
}
