//! The equations of motion: sum of force components and the state derivative
//! (MODEL.md §3 for the thesis form, §9 for the MMG form; roll as §3–4 in both).

use super::effects::{EffectForces, roll_coupling_force, test_roll_rate_yaw_force, wind_force, yaw_moment_force};
use super::file::Formulation;
use super::fin::fin_force;
use super::forces::{Forces, angle_of};
use super::hull::hull_force;
use super::math;
use super::propeller::{propeller_force, wake_fraction};
use super::roll::{heeling_moment, restoring_moment};
use super::rudder::{RudderAngle, RudderInflow, rudder_force};
use super::ship::Ship;
use crate::units::NU_M2PS;

/// The integrated state. Velocities are through the water, in body axes at the body origin
/// (G in the thesis form, midship in the MMG form); positions are of that origin, earth-fixed.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct State {
    /// Surge u [m/s].
    pub u: f64,
    /// Sway v [m/s], + to starboard.
    pub v: f64,
    /// Yaw rate r [rad/s], + turning to starboard.
    pub r: f64,
    /// Roll rate p [rad/s].
    pub p: f64,
    /// Heel φ \[rad\], + starboard down.
    pub phi: f64,
    /// Heading ψ \[rad\] from north, clockwise, unwrapped.
    pub psi: f64,
    /// North x0 \[m\] and east y0 \[m\] of the body origin.
    pub x0: f64,
    pub y0: f64,
}

impl State {
    pub const LEN: usize = 8;

    pub fn to_array(&self) -> [f64; 8] {
        [self.u, self.v, self.r, self.p, self.phi, self.psi, self.x0, self.y0]
    }

    pub fn from_array(a: [f64; 8]) -> Self {
        let [u, v, r, p, phi, psi, x0, y0] = a;
        State { u, v, r, p, phi, psi, x0, y0 }
    }

    pub fn is_finite(&self) -> bool {
        self.to_array().iter().all(|x| x.is_finite())
    }

    /// Total speed through the water U [m/s].
    pub fn speed(&self) -> f64 {
        // Plain sqrt: speeds never approach overflow, and hypot costs several times more.
        (self.u * self.u + self.v * self.v).sqrt()
    }

    /// Drift angle β = atan2(−v, u) \[rad\] (= −asin(v/U) for u > 0).
    pub fn drift(&self) -> f64 {
        angle_of(-self.v, self.u)
    }
}

/// Every force component and the propulsion outputs at one instant.
#[derive(Debug, Clone, Copy, Default, serde::Serialize)]
pub struct ForceBreakdown {
    pub hull: Forces,
    pub propeller: Forces,
    pub rudder: Forces,
    pub fin: Forces,
    /// Hydrostatic restoring and damping in roll.
    pub roll: Forces,
    pub effects: EffectForces,
    /// Propeller thrust T \[N\], delivered power P_D \[W\] (NaN without K_Q).
    pub thrust_n: f64,
    pub power_w: f64,
    /// Effective rudder inflow angle α_R \[rad\].
    pub alpha_r: f64,
    /// Speed U [m/s] and drift angle β \[rad\] of the state, which the components were given
    /// (kept so that a record sample need not compute them again).
    pub speed_mps: f64,
    pub drift_rad: f64,
    /// The thesis slip-ratio clamp was active.
    pub slip_clamped: bool,
}

impl ForceBreakdown {
    pub fn total(&self) -> Forces {
        self.hull + self.propeller + self.rudder + self.fin + self.roll + self.effects.total()
    }
}

/// Constants of the equations of motion, computed once per ship.
#[derive(Debug, Clone, Copy)]
pub struct MassMatrix {
    /// 1/(m + m_x).
    inv_surge: f64,
    /// Inverse of the sway–yaw block [[m + m_y, x_G m], [x_G m, I_z + J_z]] (MMG; thesis diagonal).
    inv_sway_yaw: [[f64; 2]; 2],
    /// 1/(I_44 + a_44), 0 when roll is off.
    inv_roll: f64,
}

impl MassMatrix {
    pub fn new(ship: &Ship) -> Self {
        let m = ship.mass_kg;
        let inv_roll = ship.roll.map_or(0.0, |r| 1.0 / r.inertia);
        match ship.form {
            Formulation::Thesis => MassMatrix {
                inv_surge: 1.0 / (m + ship.m_x),
                inv_sway_yaw: [[1.0 / (m + ship.m_y), 0.0], [0.0, 1.0 / (ship.i_zz + ship.j_z)]],
                inv_roll,
            },
            Formulation::Mmg => {
                let a = m + ship.m_y;
                let b = ship.x_g * m;
                let d = ship.i_zz + ship.x_g * ship.x_g * m + ship.j_z;
                let det = a * d - b * b;
                MassMatrix {
                    inv_surge: 1.0 / (m + ship.m_x),
                    inv_sway_yaw: [[d / det, -b / det], [-b / det, a / det]],
                    inv_roll,
                }
            }
        }
    }
}

/// The hydrodynamic inputs of one evaluation besides the state.
#[derive(Debug, Clone, Copy)]
pub struct Controls {
    /// Rudder angle the hydrodynamics see \[rad\] (actual, with offset and delay applied).
    pub delta_rad: f64,
    /// Propeller speed n [rev/s].
    pub n_rps: f64,
    /// Thrust factor C_tP and torque factor C_Q (§5.1).
    pub c_tp: f64,
    pub c_q: f64,
}

/// The controls of one instant with the rudder terms that depend on δ alone (sin δ, cos δ, C_R),
/// so that evaluations at the same instant (RK4 stages) share them.
#[derive(Debug, Clone, Copy)]
pub struct Inputs {
    pub controls: Controls,
    pub rudder: RudderAngle,
}

impl Inputs {
    pub fn new(ship: &Ship, controls: Controls) -> Self {
        Inputs { controls, rudder: RudderAngle::new(&ship.rudder, controls.delta_rad) }
    }
}

/// All forces on the ship in state `s` (MODEL.md §3, §5–7, §9, §10).
pub fn forces(ship: &Ship, s: &State, c: &Controls) -> ForceBreakdown {
    forces_with_heading(ship, s, &Inputs::new(ship, *c), None)
}

/// Forces and state derivative of one evaluation (what the integrator needs), sharing sin ψ and
/// cos ψ between the kinematics and the wind. Inlined, so that a caller that keeps only the
/// derivative (an RK4 stage) does not build the breakdown.
#[inline(always)]
pub fn evaluate(ship: &Ship, mm: &MassMatrix, s: &State, inputs: &Inputs) -> (ForceBreakdown, State) {
    let heading = math::sin_cos(s.psi);
    // Built in place: the breakdown is written once, straight into the result.
    let mut out = (forces_with_heading(ship, s, inputs, Some(heading)), State::default());
    out.1 = derivative_with_heading(ship, mm, s, &out.0.total(), heading);
    out
}

/// [`forces`] with (sin ψ, cos ψ) given, or computed here when a component needs them.
/// Inlined so that the breakdown is built where it is used: an RK4 stage keeps only the total.
#[inline(always)]
fn forces_with_heading(ship: &Ship, s: &State, inputs: &Inputs, heading: Option<(f64, f64)>) -> ForceBreakdown {
    let c = &inputs.controls;
    let u_total = s.speed();
    let beta = s.drift();
    let (v_prime, r_prime) = if u_total > 0.0 { (s.v / u_total, s.r * ship.l / u_total) } else { (0.0, 0.0) };
    let q = ship.half_rho_l_d() * u_total * u_total;
    let eff = &ship.effects;

    let mut hull = hull_force(&ship.derivatives, ship.resistance.x0_prime(u_total), v_prime, r_prime, q, ship.l);

    let prop = &ship.propeller;
    let w_p = wake_fraction(prop, beta - prop.x_p_prime * r_prime);
    let p_out = propeller_force(prop, ship.rho, s.u, c.n_rps, w_p, c.c_tp, c.c_q);
    let propeller = Forces { x: p_out.x_p_n, ..Forces::ZERO };

    let inflow = RudderInflow {
        u_total,
        u: s.u,
        beta,
        r_prime,
        n_rps: c.n_rps,
        pitch_m: prop.pitch_m,
        w_p,
        w_p0: prop.w_p0,
        j_p: p_out.j_p,
        k_t: p_out.k_t,
    };
    let (mut rudder, r_out) =
        rudder_force(&ship.rudder, &inflow, &inputs.rudder, eff.rudder_lift_scale, ship.rho, ship.l);

    let mut fin = match &ship.fin {
        Some(f) => {
            fin_force(f, ship.rudder.gamma, beta, r_prime, u_total, r_out.u_r2_ratio, ship.rho, ship.l, ship.d, NU_M2PS)
        }
        None => Forces::ZERO,
    };

    let mut effects = EffectForces::default();
    let mut roll = Forces::ZERO;
    if let Some(rl) = &ship.roll {
        let z_h = rl.z_h_m * eff.roll_lever_scale;
        // The MMG Y_H lacks the lumped −m_x u r; it is put back for the heel (MODEL.md §9).
        let y_hull_for_heel = match ship.form {
            Formulation::Thesis => hull.y,
            Formulation::Mmg => hull.y - ship.m_x * s.u * s.r,
        };
        hull.k = heeling_moment(z_h, y_hull_for_heel);
        rudder.k = heeling_moment(z_h * eff.rudder_roll_lever_scale, rudder.y);
        fin.k = heeling_moment(z_h, fin.y);
        roll = restoring_moment(rl, eff.roll_damping_scale, s.p, s.phi);
        if let Some((y_phi, n_phi)) = eff.roll_coupling {
            effects.roll_coupling = roll_coupling_force(y_phi, n_phi, s.phi, q, ship.l, z_h);
        }
        if eff.test_roll_rate_yaw_np != 0.0 {
            effects.test_roll_rate_yaw = test_roll_rate_yaw_force(eff.test_roll_rate_yaw_np, s.p, u_total, q, ship.l);
        }
    }
    if let (Some(wind), Some(w)) = (&eff.wind, &ship.windage) {
        let heading = heading.unwrap_or_else(|| math::sin_cos(s.psi));
        let (u_g, v_g) = over_ground_body(s, heading, eff.current_ne_mps);
        let (u_a, v_a) = wind.apparent_body(heading, u_g, v_g);
        let g_above_wl = ship.d - ship.kg_m.unwrap_or(ship.d);
        effects.wind = wind_force(w, u_a, v_a, g_above_wl);
    }
    if eff.yaw_moment_n0 != 0.0 {
        effects.yaw_moment = yaw_moment_force(eff.yaw_moment_n0, q, ship.l);
    }

    ForceBreakdown {
        hull,
        propeller,
        rudder,
        fin,
        roll,
        effects,
        thrust_n: p_out.thrust_n,
        power_w: p_out.power_w,
        alpha_r: r_out.alpha_r,
        speed_mps: u_total,
        drift_rad: beta,
        slip_clamped: r_out.slip_clamped,
    }
}

/// Velocity over ground in body axes [m/s]: through-water velocity plus the current
/// (`heading` = (sin ψ, cos ψ)).
#[inline]
pub fn over_ground_body(s: &State, heading: (f64, f64), current_ne: (f64, f64)) -> (f64, f64) {
    let (sn, cs) = heading;
    let (cn, ce) = current_ne;
    (s.u + cn * cs + ce * sn, s.v - cn * sn + ce * cs)
}

/// Time derivative of the state under total force `f` (MODEL.md §2, §3, §9).
#[inline]
pub fn state_derivative(ship: &Ship, mm: &MassMatrix, s: &State, f: &Forces) -> State {
    derivative_with_heading(ship, mm, s, f, math::sin_cos(s.psi))
}

/// [`state_derivative`] with `heading` = (sin ψ, cos ψ) given.
#[inline]
fn derivative_with_heading(ship: &Ship, mm: &MassMatrix, s: &State, f: &Forces, heading: (f64, f64)) -> State {
    let m = ship.mass_kg;
    let (u_dot, v_dot, r_dot) = match ship.form {
        Formulation::Thesis => {
            // (m + m_x) u̇ − m v r = X; (m + m_y) v̇ + m u r = Y; (I_zz + i_zz) ṙ = N − x_G Y.
            let u_dot = (f.x + m * s.v * s.r) * mm.inv_surge;
            let v_dot = (f.y - m * s.u * s.r) * mm.inv_sway_yaw[0][0];
            let r_dot = (f.n - ship.x_g * f.y) * mm.inv_sway_yaw[1][1];
            (u_dot, v_dot, r_dot)
        }
        Formulation::Mmg => {
            let u_dot = (f.x + (m + ship.m_y) * s.v * s.r + ship.x_g * m * s.r * s.r) * mm.inv_surge;
            let rhs_y = f.y - (m + ship.m_x) * s.u * s.r;
            let rhs_n = f.n - ship.x_g * m * s.u * s.r;
            let a = &mm.inv_sway_yaw;
            (u_dot, a[0][0] * rhs_y + a[0][1] * rhs_n, a[1][0] * rhs_y + a[1][1] * rhs_n)
        }
    };
    let p_dot = f.k * mm.inv_roll;
    let (u_g, v_g) = (s.u, s.v);
    let (sn, cs) = heading;
    let (cn, ce) = ship.effects.current_ne_mps;
    State {
        u: u_dot,
        v: v_dot,
        r: r_dot,
        p: p_dot,
        phi: if ship.roll.is_some() { s.p } else { 0.0 },
        psi: s.r,
        x0: u_g * cs - v_g * sn + cn,
        y0: u_g * sn + v_g * cs + ce,
    }
}
