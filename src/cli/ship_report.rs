//! `helmsman ship`: the validated ship with every derived quantity (issue: the 4-DOF core).

use crate::model::approach::{Approach, solve_approach};
use crate::model::file::Formulation;
use crate::model::plausibility::{Warning, stability_index, warnings};
use crate::model::ship::{DerivativeInfo, Ship};
use crate::units::{mps_to_kn, rps_to_rpm};
use serde::Serialize;

/// Everything `helmsman ship` prints, as one serialisable value.
#[derive(Debug, Serialize)]
pub struct ShipReport {
    pub name: String,
    pub condition: String,
    pub form: Formulation,
    pub scale: f64,
    pub lpp_m: f64,
    pub beam_m: f64,
    pub draft_m: f64,
    pub trim_m: f64,
    pub volume_m3: f64,
    pub mass_t: f64,
    pub c_b: f64,
    pub m_prime: f64,
    pub m_x_prime: f64,
    pub m_y_prime: f64,
    /// Added yaw inertia i'_zz = i_zz/(½ρL⁴d).
    pub i_zz_added_prime: f64,
    pub x_g_m: f64,
    pub roll: Option<RollReport>,
    pub derivatives: Vec<DerivativeInfo>,
    pub resistance_x0_prime: f64,
    pub wetted_surface_m2: Option<f64>,
    pub w_p0: f64,
    pub t_p0: f64,
    pub t_r: f64,
    pub gamma: f64,
    /// (1 − w_R0)/(1 − w_P0).
    pub wake_ratio: f64,
    pub a_h: f64,
    pub x_h_prime: f64,
    pub stability_index: f64,
    pub approach: ApproachReport,
    pub effects: Vec<&'static str>,
    pub warnings: Vec<Warning>,
}

#[derive(Debug, Serialize)]
pub struct RollReport {
    pub kg_m: Option<f64>,
    pub gm_m: Option<f64>,
    /// I_44 + a_44 \[kg m²\], c_44 \[N m/rad\], b_44 \[N m s/rad\], z_H \[m\].
    pub inertia_kgm2: f64,
    pub c44_nmprad: f64,
    pub b44_nmsprad: f64,
    pub z_h_m: f64,
    pub natural_period_s: f64,
}

#[derive(Debug, Serialize)]
pub struct ApproachReport {
    pub speed_kn: f64,
    pub rpm: f64,
    pub c_tp: f64,
    pub c_q: f64,
    pub residual_x_n: f64,
    pub power_kw: Option<f64>,
    pub error: Option<String>,
}

pub fn report(ship: &Ship, speed_mps: Option<f64>) -> ShipReport {
    let q_l2 = ship.half_rho_l_d() * ship.l;
    let approach = match solve_approach(ship, speed_mps) {
        Ok(Approach { speed_mps, n_rps, c_tp, c_q, residual_x_n, power_w }) => ApproachReport {
            speed_kn: mps_to_kn(speed_mps),
            rpm: rps_to_rpm(n_rps),
            c_tp,
            c_q,
            residual_x_n,
            power_kw: power_w.is_finite().then_some(power_w / 1e3),
            error: None,
        },
        Err(e) => ApproachReport {
            speed_kn: mps_to_kn(speed_mps.unwrap_or(ship.approach.speed_mps)),
            rpm: f64::NAN,
            c_tp: f64::NAN,
            c_q: f64::NAN,
            residual_x_n: f64::NAN,
            power_kw: None,
            error: Some(e.0),
        },
    };
    let mut warns = warnings(ship);
    if (approach.c_tp - 1.0).abs() > 0.3 {
        warns.push(Warning {
            key: "thrust_factor",
            message: format!("C_tP = {:.3} differs from 1 by more than 0.3: the propeller or wake data are probably wrong (MODEL.md §5.1)", approach.c_tp),
        });
    }
    let p = &ship.propeller;
    ShipReport {
        name: ship.name.clone(),
        condition: ship.condition.clone(),
        form: ship.form,
        scale: ship.scale,
        lpp_m: ship.l,
        beam_m: ship.b,
        draft_m: ship.d,
        trim_m: ship.d_aft - ship.d_fore,
        volume_m3: ship.volume_m3,
        mass_t: ship.mass_kg / 1e3,
        c_b: ship.c_b,
        m_prime: ship.m_prime(),
        m_x_prime: ship.m_x / q_l2,
        m_y_prime: ship.m_y / q_l2,
        i_zz_added_prime: ship.j_z / (q_l2 * ship.l * ship.l),
        x_g_m: ship.x_g,
        roll: ship.roll.map(|r| RollReport {
            kg_m: ship.kg_m,
            gm_m: ship.gm_m,
            inertia_kgm2: r.inertia,
            c44_nmprad: r.c44,
            b44_nmsprad: r.b44,
            z_h_m: r.z_h_m,
            natural_period_s: 2.0 * std::f64::consts::PI * (r.inertia / r.c44).sqrt(),
        }),
        derivatives: ship.derivative_info.clone(),
        resistance_x0_prime: ship.resistance.x0_prime(speed_mps.unwrap_or(ship.approach.speed_mps)),
        wetted_surface_m2: ship.wetted_surface_m2,
        w_p0: p.w_p0,
        t_p0: p.t_p0,
        t_r: 1.0 - ship.rudder.one_minus_t_r,
        gamma: ship.rudder.gamma,
        wake_ratio: (1.0 - ship.rudder.w_r0) / (1.0 - p.w_p0),
        a_h: ship.rudder.a_h,
        x_h_prime: ship.rudder.x_h_prime,
        stability_index: stability_index(ship),
        approach,
        effects: ship.effects.active.clone(),
        warnings: warns,
    }
}

/// The report as text for a terminal.
pub fn to_text(r: &ShipReport) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    let _ = writeln!(s, "{} — {}", r.name, r.condition);
    let _ = writeln!(s, "form {:?}, scale 1:{}", r.form, r.scale);
    let _ = writeln!(
        s,
        "L {:.2} m  B {:.2} m  d {:.3} m  trim {:+.2} m  ∇ {} m³  m {} t  C_B {:.4}",
        r.lpp_m,
        r.beam_m,
        r.draft_m,
        r.trim_m,
        significant(r.volume_m3, 5),
        significant(r.mass_t, 5),
        r.c_b
    );
    let _ = writeln!(
        s,
        "m' {:.4}  m'_x {:.5}  m'_y {:.4}  i'_zz {:.5}  x_G {:+.2} m",
        r.m_prime, r.m_x_prime, r.m_y_prime, r.i_zz_added_prime, r.x_g_m
    );
    match &r.roll {
        Some(roll) => {
            let _ = writeln!(
                s,
                "roll: KG {} m  GM {} m  I_44+a_44 {:.4e} kg m²  c_44 {:.4e} N m/rad  b_44 {:.4e} N m s/rad  z_H {:.2} m  T_φ {:.1} s",
                opt(roll.kg_m),
                opt(roll.gm_m),
                roll.inertia_kgm2,
                roll.c44_nmprad,
                roll.b44_nmsprad,
                roll.z_h_m,
                roll.natural_period_s
            );
        }
        None => {
            let _ = writeln!(s, "roll: off (no [roll] section)");
        }
    }
    let _ = writeln!(s, "hull derivatives (v-form):");
    for d in &r.derivatives {
        let corr = if d.correction == 1.0 {
            String::new()
        } else {
            format!("  × {} (correction) = {:.6}", d.correction, d.value)
        };
        let _ = writeln!(s, "  {:<7} {:>12.6}  {}{}", d.name, d.estimate, d.source, corr);
    }
    let _ = writeln!(s, "X'_0 {:.6}  S {} m²", r.resistance_x0_prime, opt(r.wetted_surface_m2));
    let _ = writeln!(
        s,
        "w_P0 {:.4}  t_P0 {:.4}  t_R {:.4}  γ {:.4}  (1−w_R0)/(1−w_P0) {:.4}  a_H {:.4}  x'_H {:.4}",
        r.w_p0, r.t_p0, r.t_r, r.gamma, r.wake_ratio, r.a_h, r.x_h_prime
    );
    let _ = writeln!(s, "stability index Y'_v N'_r − N'_v (Y'_r − m') = {:.5}", r.stability_index);
    let a = &r.approach;
    match &a.error {
        None => {
            let _ = writeln!(
                s,
                "approach {:.2} kn: {:.2} rpm, C_tP {:.4}, C_Q {:.4}, residual X {:.3e} N{}",
                a.speed_kn,
                a.rpm,
                a.c_tp,
                a.c_q,
                a.residual_x_n,
                a.power_kw.map(|p| format!(", P_D {p:.0} kW")).unwrap_or_default()
            );
        }
        Some(e) => {
            let _ = writeln!(s, "approach {:.2} kn: NO SOLUTION — {e}", a.speed_kn);
        }
    }
    if !r.effects.is_empty() {
        let _ = writeln!(s, "effects on: {}", r.effects.join(", "));
    }
    for w in &r.warnings {
        let _ = writeln!(s, "warning [{}]: {}", w.key, w.message);
    }
    s
}

fn opt(v: Option<f64>) -> String {
    v.map_or_else(|| "—".to_string(), |x| format!("{x:.2}"))
}

/// `x` with `digits` significant digits and no exponent (a 7 m model's 3.2700 m³, a PCTC's
/// 31,095 m³ alike; one decimal was 3.3 m³ for the model).
fn significant(x: f64, digits: usize) -> String {
    if x == 0.0 || !x.is_finite() {
        return format!("{x}");
    }
    let decimals = (digits as i32 - 1 - x.abs().log10().floor() as i32).max(0) as usize;
    format!("{x:.decimals$}")
}
