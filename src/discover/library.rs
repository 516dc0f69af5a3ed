//! The library of candidate effects (MODEL.md §10 and the named derivative corrections of §7),
//! how each changes a ship, and the inverse-dynamics residual of a ship along an estimated run.
//!
//! An effect is applied by cloning the [`Ship`] and changing its parameter (the `effects` fields
//! or a derivative), so the model's own force function stays the one source of physics. The
//! residual is written in accelerations (u̇, v̇, ṙ, ṗ: the measured minus what the model's force
//! function and equations of motion give in the same state); it is M⁻¹ times the force residual of
//! DISCOVERY.md, channel by channel, and is labelled X, Y, N, K after the equation it comes from.

use super::estimate::Estimate;
use crate::model::Ship;
use crate::model::approach::thrust_factor;
use crate::model::dynamics::{Controls, MassMatrix, State, forces, state_derivative};
use crate::model::effects::{TrueWind, hydrodynamic_rudder};
use crate::model::hull::{DERIVATIVE_NAMES, HullDerivatives};

/// The residual channels.
pub const CHANNELS: [&str; 4] = ["X", "Y", "N", "K"];

/// Effect keys of the library (MODEL.md §10 without `test_roll_rate_yaw`, which the library must
/// not contain, and without `power_limit`, which needs no force term when n is measured: see
/// [`NOT_IDENTIFIABLE`]). `rudder_roll_lever`, not in MODEL.md §10, is not in it either: on the
/// MARIN runs it helps the zig-zags' heel and harms the held-out turn's (README), and the
/// protocol has no case for it. Derivative corrections are added per ship as `hull.corrections.NAME`.
pub const EFFECT_KEYS: [&str; 9] = [
    "wind",
    "current",
    "roll_coupling",
    "rudder_lift",
    "rudder_offset",
    "steering_delay",
    "yaw_moment",
    "roll_lever",
    "roll_damping",
];

/// Effects that the inverse dynamics cannot see, with the reason.
pub const NOT_IDENTIFIABLE: [(&str, &str); 1] = [(
    "power_limit",
    "acts only through the engine governor on the propeller speed, and the measured propeller speed is an input here: a power limit shows as a drop in the measured rpm, not as a force residual",
)];

/// One parameter of a candidate, in the units the fit works in.
#[derive(Debug, Clone, serde::Serialize)]
pub struct ParamSpec {
    pub name: &'static str,
    /// Finite-difference step of the fingerprint.
    pub step: f64,
    pub lo: f64,
    pub hi: f64,
}

/// A candidate effect: its key, its parameters and their values in the baseline ship.
#[derive(Debug, Clone)]
pub struct Candidate {
    pub key: String,
    /// The parameters the fit moves.
    pub params: Vec<ParamSpec>,
    pub base: Vec<f64>,
    /// Parameters of the effect held at their baseline value (name, value), because the data do
    /// not pay for them ([`Candidate::keeping`]); empty for most candidates.
    pub held: Vec<(&'static str, f64)>,
    /// Index into the derivatives for `hull.corrections.NAME`.
    derivative: Option<usize>,
}

fn p(name: &'static str, step: f64, lo: f64, hi: f64) -> ParamSpec {
    ParamSpec { name, step, lo, hi }
}

/// Derivative corrections considered: every derivative the ship uses with a non-zero estimate.
pub fn correction_names(ship: &Ship) -> Vec<&'static str> {
    ship.derivative_info.iter().filter(|d| d.estimate != 0.0 && d.value != 0.0).map(|d| d.name).collect()
}

/// The library for `ship`, optionally restricted to `only` (effect keys or `hull.corrections.NAME`).
/// Returns the candidates and the keys left out with the reason.
pub fn library(ship: &Ship, only: Option<&[String]>) -> (Vec<Candidate>, Vec<(String, String)>) {
    let mut out = Vec::new();
    let mut left_out = Vec::new();
    let e = &ship.effects;
    let time_scale = ship.scale.max(1.0).sqrt();
    let want = |k: &str| only.is_none_or(|o| o.iter().any(|x| x == k));
    for key in EFFECT_KEYS {
        if !want(key) {
            continue;
        }
        let cand = match key {
            "wind" => {
                if ship.windage.is_none() {
                    left_out.push((key.to_string(), "the ship file has no [windage] data".to_string()));
                    continue;
                }
                let (sp, from) = e.wind.map_or((0.0, 0.0), |w| (w.speed_mps(), w.from_rad()));
                Candidate {
                    key: key.into(),
                    params: vec![p("north_mps", 0.5, -40.0, 40.0), p("east_mps", 0.5, -40.0, 40.0)],
                    base: vec![sp * from.cos(), sp * from.sin()],
                    held: Vec::new(),
                    derivative: None,
                }
            }
            "current" => {
                let u_scale = 1.0 / time_scale;
                Candidate {
                    key: key.into(),
                    params: vec![
                        p("north_mps", 0.02 * u_scale, -3.0 * u_scale, 3.0 * u_scale),
                        p("east_mps", 0.02 * u_scale, -3.0 * u_scale, 3.0 * u_scale),
                    ],
                    base: vec![e.current_ne_mps.0, e.current_ne_mps.1],
                    held: Vec::new(),
                    derivative: None,
                }
            }
            "roll_coupling" | "roll_lever" | "roll_damping" if ship.roll.is_none() => {
                left_out.push((key.to_string(), "the ship has no roll (no [roll] section)".to_string()));
                continue;
            }
            "roll_coupling" => {
                let (y, n) = e.roll_coupling.unwrap_or((0.0, 0.0));
                Candidate {
                    key: key.into(),
                    params: vec![p("y_phi", 0.002, -0.5, 0.5), p("n_phi", 0.002, -0.5, 0.5)],
                    base: vec![y, n],
                    held: Vec::new(),
                    derivative: None,
                }
            }
            "rudder_lift" => Candidate {
                key: key.into(),
                params: vec![p("scale", 0.02, 0.1, 3.0)],
                base: vec![e.rudder_lift_scale],
                held: Vec::new(),
                derivative: None,
            },
            "rudder_offset" => Candidate {
                key: key.into(),
                params: vec![p("deg", 0.1, -10.0, 10.0)],
                base: vec![e.rudder_offset_rad.to_degrees()],
                held: Vec::new(),
                derivative: None,
            },
            "steering_delay" => Candidate {
                key: key.into(),
                params: vec![p("s", 0.2 / time_scale, 0.0, 15.0 / time_scale)],
                base: vec![e.steering_delay_s],
                held: Vec::new(),
                derivative: None,
            },
            "yaw_moment" => Candidate {
                key: key.into(),
                params: vec![p("n0", 1e-4, -0.05, 0.05)],
                base: vec![e.yaw_moment_n0],
                held: Vec::new(),
                derivative: None,
            },
            "roll_lever" => Candidate {
                key: key.into(),
                params: vec![p("scale", 0.02, 0.1, 5.0)],
                base: vec![e.roll_lever_scale],
                held: Vec::new(),
                derivative: None,
            },
            "roll_damping" => Candidate {
                key: key.into(),
                params: vec![p("scale", 0.02, 0.1, 10.0)],
                base: vec![e.roll_damping_scale],
                held: Vec::new(),
                derivative: None,
            },
            _ => unreachable!(),
        };
        out.push(cand);
    }
    for (k, reason) in NOT_IDENTIFIABLE {
        if only.is_some_and(|o| o.iter().any(|x| x == k)) {
            left_out.push((k.to_string(), reason.to_string()));
        }
    }
    for name in correction_names(ship) {
        let key = format!("hull.corrections.{name}");
        if !want(&key) {
            continue;
        }
        let idx = DERIVATIVE_NAMES.iter().position(|n| *n == name).expect("a known derivative");
        let info = ship.derivative_info.iter().find(|d| d.name == name).expect("listed");
        out.push(Candidate {
            key,
            params: vec![p("factor", 0.02, -3.0, 5.0)],
            base: vec![info.correction],
            held: Vec::new(),
            derivative: Some(idx),
        });
    }
    (out, left_out)
}

impl Candidate {
    /// Each parameter's range (lo, hi).
    pub fn bounds(&self) -> Vec<(f64, f64)> {
        self.params.iter().map(|p| (p.lo, p.hi)).collect()
    }

    /// Whether each of the effect's parameters is a force term of its own, so that the effect
    /// with only some of them is a model in its own right: the roll coupling's Y'_φ and N'_φ
    /// (MODEL.md §10) are two coefficients, as two derivative corrections are. The wind's and the
    /// current's two parameters are the components of one vector, and neither alone is a model.
    pub fn separable(&self) -> bool {
        self.key == "roll_coupling"
    }

    /// This effect with only the parameters `keep` (indices into `params`) free, the others held
    /// at their baseline values.
    pub fn keeping(&self, keep: &[usize]) -> Candidate {
        let mut c = self.clone();
        c.params = keep.iter().map(|&j| self.params[j].clone()).collect();
        c.base = keep.iter().map(|&j| self.base[j]).collect();
        c.held
            .extend((0..self.params.len()).filter(|j| !keep.contains(j)).map(|j| (self.params[j].name, self.base[j])));
        c
    }

    /// The value of the parameter `name`: from `values` (in the order of `params`) when it is
    /// free, its held value otherwise.
    fn value(&self, values: &[f64], name: &str) -> f64 {
        match self.params.iter().position(|p| p.name == name) {
            Some(j) => values[j],
            None => self.held.iter().find(|(n, _)| *n == name).map_or(0.0, |(_, v)| *v),
        }
    }

    /// A value at a bound of its range: the fit ended there, so the effect is not identified
    /// (the data want something it cannot give: a steering delay of 0 s, a factor at its limit).
    pub fn at_bound(&self, values: &[f64]) -> bool {
        self.params.iter().zip(values).any(|(p, v)| {
            let tol = 1e-4 * (p.hi - p.lo);
            (v - p.lo).abs() < tol || (p.hi - v).abs() < tol
        })
    }

    /// The ship with this effect's parameters set to `values`.
    pub fn apply(&self, ship: &Ship, values: &[f64]) -> Ship {
        let mut s = ship.clone();
        self.apply_in_place(&mut s, ship, values);
        s
    }

    /// Sets this effect's parameters in `s` (a clone of `base_ship`, possibly changed by others).
    pub fn apply_in_place(&self, s: &mut Ship, base_ship: &Ship, values: &[f64]) {
        let e = &mut s.effects;
        match self.key.as_str() {
            "wind" => {
                let (n, east) = (values[0], values[1]);
                let sp = n.hypot(east);
                e.wind = Some(TrueWind::new(sp, east.atan2(n)));
            }
            "current" => e.current_ne_mps = (values[0], values[1]),
            "roll_coupling" => e.roll_coupling = Some((self.value(values, "y_phi"), self.value(values, "n_phi"))),
            "rudder_lift" => e.rudder_lift_scale = values[0],
            "rudder_offset" => e.rudder_offset_rad = values[0].to_radians(),
            "steering_delay" => e.steering_delay_s = values[0].max(0.0),
            "yaw_moment" => e.yaw_moment_n0 = values[0],
            "roll_lever" => e.roll_lever_scale = values[0],
            "roll_damping" => e.roll_damping_scale = values[0],
            _ => {
                let idx = self.derivative.expect("a correction");
                let info = &base_ship.derivative_info
                    [base_ship.derivative_info.iter().position(|d| d.name == DERIVATIVE_NAMES[idx]).expect("listed")];
                let mut a = s.derivatives.as_array();
                a[idx] = info.estimate * values[0];
                s.derivatives = HullDerivatives::from_array(a);
            }
        }
    }

    /// The §10 parameter names and values of the fit (physical units), held ones included.
    pub fn physical(&self, values: &[f64]) -> Vec<(String, f64)> {
        match self.key.as_str() {
            "roll_coupling" => ["y_phi", "n_phi"].iter().map(|&n| (n.to_string(), self.value(values, n))).collect(),
            "wind" => {
                let sp = values[0].hypot(values[1]);
                vec![
                    ("speed_mps".into(), sp),
                    ("from_deg".into(), values[1].atan2(values[0]).to_degrees().rem_euclid(360.0)),
                ]
            }
            "current" => {
                let sp = values[0].hypot(values[1]);
                vec![
                    ("speed_mps".into(), sp),
                    ("towards_deg".into(), values[1].atan2(values[0]).to_degrees().rem_euclid(360.0)),
                ]
            }
            _ => self.params.iter().zip(values).map(|(p, v)| (p.name.to_string(), *v)).collect(),
        }
    }

    /// The ship-file overrides (`--set` pairs) that add this effect with `values`.
    pub fn overrides(&self, values: &[f64]) -> Vec<(String, String)> {
        let phys = self.physical(values);
        match self.key.as_str() {
            k if k.starts_with("hull.corrections.") => vec![(k.to_string(), format!("{}", values[0]))],
            k => phys.iter().map(|(n, v)| (format!("effects.{k}.{n}"), format!("{v}"))).collect(),
        }
    }
}

/// What the residual needs besides the ship: the thrust and torque factors of the propeller.
#[derive(Debug, Clone, Copy)]
pub struct Propulsion {
    pub c_tp: f64,
    pub c_q: f64,
}

impl Propulsion {
    pub fn of(ship: &Ship) -> Result<Propulsion, String> {
        let c_tp = thrust_factor(ship).map_err(|e| e.to_string())?;
        Ok(Propulsion { c_tp, c_q: ship.torque_factor.unwrap_or(c_tp) })
    }
}

/// The acceleration residual [u̇, v̇, ṙ, ṗ] (measured − model) of `ship` along `est`, one row per
/// grid sample. The estimated velocities are over ground; the ship's current (if any) is taken
/// off to give velocities through the water, and its rudder offset and steering delay are applied
/// to the measured rudder, exactly as the simulation applies them.
pub fn residual(ship: &Ship, prop: Propulsion, est: &Estimate) -> Vec<[f64; 4]> {
    let mm = MassMatrix::new(ship);
    let (cn, ce) = ship.effects.current_ne_mps;
    let roll_on = ship.roll.is_some();
    (0..est.len())
        .map(|i| {
            let (sn, cs) = est.psi[i].sin_cos();
            let cb_u = cn * cs + ce * sn;
            let cb_v = -cn * sn + ce * cs;
            let r = est.r[i];
            let s = State {
                u: est.u[i] - cb_u,
                v: est.v[i] - cb_v,
                r,
                p: if roll_on { est.p[i] } else { 0.0 },
                phi: if roll_on { est.phi[i] } else { 0.0 },
                psi: est.psi[i],
                x0: 0.0,
                y0: 0.0,
            };
            let delta = hydrodynamic_rudder(&ship.effects, est.t[i], |t| {
                if t == est.t[i] { est.delta[i] } else { est.delta_at(t) }
            });
            let c = Controls { delta_rad: delta, n_rps: est.n[i], c_tp: prop.c_tp, c_q: prop.c_q };
            // Surge, sway and yaw with the heel smoothed like the yaw (Estimate::phi_yaw).
            let s_yaw = State { phi: if roll_on { est.phi_yaw[i] } else { 0.0 }, ..s };
            let f = forces(ship, &s_yaw, &c).total();
            let d = state_derivative(ship, &mm, &s_yaw, &f);
            let du_w = est.du[i] - r * cb_v;
            let dv_w = est.dv[i] + r * cb_u;
            // The heel equation with the heel and the rudder smoothed like the heel
            // (Estimate::delta_roll).
            let dp_model = if !roll_on {
                0.0
            } else {
                let delta_roll = hydrodynamic_rudder(&ship.effects, est.t[i], |t| {
                    if t == est.t[i] { est.delta_roll[i] } else { est.delta_roll_at(t) }
                });
                if delta_roll == delta && s_yaw.phi == s.phi {
                    d.p
                } else {
                    let f = forces(ship, &s, &Controls { delta_rad: delta_roll, ..c }).total();
                    state_derivative(ship, &mm, &s, &f).p
                }
            };
            [du_w - d.u, dv_w - d.v, est.dr[i] - d.r, if roll_on { est.dp[i] - dp_model } else { 0.0 }]
        })
        .collect()
}
