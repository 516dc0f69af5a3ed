//! The ship file as written in TOML: a serde mirror of the file, nothing derived.
//!
//! Every table rejects unknown fields, so a misspelt key is an error rather than a silently
//! ignored default. Units are in the field names (`_m`, `_kn`, `_deg`, `_degps`, `_kw`, `_rpm`,
//! `_t`, `_m2`); a `_prime` suffix marks a non-dimensional quantity as defined in MODEL.md §1.
//! [`Ship::load`](super::ship::Ship::load) turns this into the validated model.

use serde::{Deserialize, Serialize};

/// A whole ship file.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ShipFile {
    pub ship: ShipSection,
    pub hull: HullSection,
    pub resistance: ResistanceSection,
    pub propeller: PropellerSection,
    #[serde(default)]
    pub engine: Option<EngineSection>,
    pub rudder: RudderSection,
    #[serde(default)]
    pub fin: Option<FinSection>,
    #[serde(default)]
    pub roll: Option<RollSection>,
    #[serde(default)]
    pub windage: Option<WindageSection>,
    pub approach: ApproachSection,
    #[serde(default)]
    pub numerics: NumericsSection,
    #[serde(default)]
    pub effects: EffectsSection,
}

impl ShipFile {
    /// The file's top-level tables, as `ShipFile`'s fields (the test
    /// `sections_are_the_ship_files_fields` holds the two together). A misspelt section is named
    /// as such before the schema is read: `[hullx]` with `[hull.added_mass]` below it used to be
    /// reported as a missing `hull.lpp_m`.
    pub const SECTIONS: &'static [&'static str] = &[
        "ship",
        "hull",
        "resistance",
        "propeller",
        "engine",
        "rudder",
        "fin",
        "roll",
        "windage",
        "approach",
        "numerics",
        "effects",
    ];
}

/// Which equations of motion the ship uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Formulation {
    /// The thesis' Kijima-type model, origin at G, lumped added-mass terms (MODEL.md §3–8).
    Thesis,
    /// The MMG standard method, origin at midship (MODEL.md §9).
    Mmg,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ShipSection {
    pub name: String,
    /// Loading condition and where the data come from, free text.
    #[serde(default)]
    pub condition: String,
    pub form: Formulation,
    /// Model scale λ (full scale = 1). IMO criteria use L/V at full scale (MODEL.md §12).
    #[serde(default = "one")]
    pub scale: f64,
    /// Water density [kg/m³], 1025 by default (MODEL.md §1).
    #[serde(default = "rho_default")]
    pub rho_kgpm3: f64,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct HullSection {
    /// Length between perpendiculars L \[m\].
    pub lpp_m: f64,
    /// Length over all \[m\]; used by the wind model.
    #[serde(default)]
    pub loa_m: Option<f64>,
    pub beam_m: f64,
    pub draft_fore_m: f64,
    pub draft_aft_m: f64,
    /// Depth to the weather deck \[m\]; only checked against the draft and KG.
    #[serde(default)]
    pub depth_m: Option<f64>,
    /// Displacement mass \[t\]. Exactly one of `displacement_t` and `volume_m3`.
    #[serde(default)]
    pub displacement_t: Option<f64>,
    /// Displaced volume ∇ \[m³\].
    #[serde(default)]
    pub volume_m3: Option<f64>,
    /// Longitudinal centre of gravity x_G \[m\], positive forward of midship.
    pub lcg_m: f64,
    /// Yaw radius of gyration as a fraction of L (MODEL.md §4, default 0.25).
    #[serde(default = "k_zz_default")]
    pub k_zz: f64,
    /// Explicit added masses (MMG sets give them); otherwise Söding/Clarke (MODEL.md §4).
    #[serde(default)]
    pub added_mass: Option<AddedMassSection>,
    pub derivatives: DerivativesSection,
    /// Named calibration factors per derivative (`n_v = 1.2`, `y_vvv = -1`), MODEL.md §7, §10.
    #[serde(default)]
    pub corrections: CorrectionsSection,
}

#[derive(Debug, Clone, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct AddedMassSection {
    pub m_x_prime: Option<f64>,
    pub m_y_prime: Option<f64>,
    /// Added yaw inertia J'_z = J_z/(½ρL⁴d).
    pub j_z_prime: Option<f64>,
}

/// Where a hull derivative comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum DerivativeSource {
    /// Lee et al. 2003 regression as far as recoverable (MODEL.md §7).
    Lee,
    /// Kijima et al. 1990, linear terms only, β-form converted to v-form (MODEL.md §7, DATA.md §5).
    Kijima,
    /// A value written in the ship file.
    Explicit,
}

/// One derivative entry: a number (explicit) or the name of an estimation source.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize, Serialize)]
#[serde(untagged, expecting = "a number, or one of \"lee\", \"kijima\", \"explicit\"")]
pub enum DerivativeSpec {
    Value(f64),
    Source(DerivativeSource),
}

/// Hull derivatives in the v-form of MODEL.md §7. In the thesis form `x_vr` and `y_r` are the
/// lumped (X'_vr + m'_y) and (Y'_r − m'_x), exactly as the ITTC Esso Osaka set lists them; in the
/// MMG form they are the pure derivatives.
#[derive(Debug, Clone, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct DerivativesSection {
    /// Source for every derivative not listed (default: explicit, i.e. all must be given).
    #[serde(default)]
    pub source: Option<DerivativeSource>,
    /// Lee's stern-shape parameter SR (default 0; 0.2493 reproduces the thesis' Esso column).
    #[serde(default)]
    pub stern_shape_sr: f64,
    /// X'_vr as a fraction of m'_y for the Lee estimate (−0.25 tankers … −0.40 container ships).
    #[serde(default)]
    pub x_vr_over_my: Option<f64>,
    pub x_vv: Option<DerivativeSpec>,
    pub x_vr: Option<DerivativeSpec>,
    pub x_rr: Option<DerivativeSpec>,
    pub x_vvvv: Option<DerivativeSpec>,
    pub y_v: Option<DerivativeSpec>,
    pub y_r: Option<DerivativeSpec>,
    pub y_vvv: Option<DerivativeSpec>,
    pub y_vvr: Option<DerivativeSpec>,
    pub y_vrr: Option<DerivativeSpec>,
    pub y_rrr: Option<DerivativeSpec>,
    pub n_v: Option<DerivativeSpec>,
    pub n_r: Option<DerivativeSpec>,
    pub n_vvv: Option<DerivativeSpec>,
    pub n_vvr: Option<DerivativeSpec>,
    pub n_vrr: Option<DerivativeSpec>,
    pub n_rrr: Option<DerivativeSpec>,
}

/// Multiplicative corrections, one optional factor per derivative (1 = none, −1 = sign flip).
#[derive(Debug, Clone, Default, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct CorrectionsSection {
    pub x_vv: Option<f64>,
    pub x_vr: Option<f64>,
    pub x_rr: Option<f64>,
    pub x_vvvv: Option<f64>,
    pub y_v: Option<f64>,
    pub y_r: Option<f64>,
    pub y_vvv: Option<f64>,
    pub y_vvr: Option<f64>,
    pub y_vrr: Option<f64>,
    pub y_rrr: Option<f64>,
    pub n_v: Option<f64>,
    pub n_r: Option<f64>,
    pub n_vvv: Option<f64>,
    pub n_vvr: Option<f64>,
    pub n_vrr: Option<f64>,
    pub n_rrr: Option<f64>,
}

/// Straight-ahead resistance: exactly one of `c_t`, `c_t_table`, `r0_prime`.
#[derive(Debug, Clone, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ResistanceSection {
    /// Total resistance coefficient C_T on the wetted surface S (thesis form).
    pub c_t: Option<f64>,
    /// C_T against speed, interpolated linearly, held constant outside.
    pub c_t_table: Option<CtTable>,
    /// Wetted surface S \[m²\]; default Denny–Mumford S = 1.7 L d + ∇/d (DATA.md §1).
    pub wetted_surface_m2: Option<f64>,
    /// Non-dimensional resistance R'_0 = X_0/(½ρLdU²) (MMG form, or directly X'_0).
    pub r0_prime: Option<f64>,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct CtTable {
    pub speed_kn: Vec<f64>,
    pub c_t: Vec<f64>,
}

/// Open-water curve kind (MODEL.md §5.2).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum OpenWaterKind {
    BSeries,
    Quadratic,
    Table,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct PropellerSection {
    pub diameter_m: f64,
    /// Pitch ratio P/D at 0.7 R.
    pub pitch_ratio: f64,
    #[serde(default)]
    pub blades: Option<u32>,
    /// Expanded blade area ratio A_E/A_0 (B-series only).
    #[serde(default)]
    pub area_ratio: Option<f64>,
    pub open_water: OpenWaterKind,
    /// K_T = k0 + k1 J + k2 J² (quadratic).
    #[serde(default)]
    pub kt_coeffs: Option<[f64; 3]>,
    /// K_Q = q0 + q1 J + q2 J² (quadratic; optional, power is then unknown).
    #[serde(default)]
    pub kq_coeffs: Option<[f64; 3]>,
    /// Tabulated curve, J increasing.
    #[serde(default)]
    pub table: Option<OpenWaterTable>,
    /// Wake fraction w_P0 in straight motion (default 0.5 C_B − 0.05, MODEL.md §5.1).
    #[serde(default)]
    pub wake_fraction: Option<f64>,
    /// Thrust deduction t_P0 (default 0.6 w_P0).
    #[serde(default)]
    pub thrust_deduction: Option<f64>,
    /// Longitudinal position x'_P of the propeller (default −0.5; MMG KVLCC2 −0.48).
    #[serde(default = "x_p_default")]
    pub x_p_prime: f64,
    /// Thesis wake decay constant in w_P = w_P0 exp(−c β_P²) (default 4.0).
    #[serde(default = "wake_decay_default")]
    pub wake_decay: f64,
    /// MMG wake model 1 − w_P = (1 − w_P0)[1 + (1 − e^(−C_1|β_P|))(C_2 − 1)].
    #[serde(default)]
    pub mmg_wake: Option<MmgWake>,
    /// Torque factor C_Q; default = C_tP so thrust and torque stay consistent (MODEL.md §5.1).
    #[serde(default)]
    pub torque_factor: Option<f64>,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct MmgWake {
    pub c1: f64,
    /// C_2 for β_P > 0.
    pub c2_plus: f64,
    /// C_2 for β_P < 0.
    pub c2_minus: f64,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct OpenWaterTable {
    pub j: Vec<f64>,
    pub kt: Vec<f64>,
    #[serde(default)]
    pub kq: Option<Vec<f64>>,
}

/// Engine and governor (MODEL.md §5.3). Absent: constant rpm, no load limit.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct EngineSection {
    pub mcr_kw: f64,
    pub mcr_rpm: f64,
    /// Load limit P_lim/P_MCR against ν = n/n_MCR as `[[ν, ratio], ...]`; default curve of §5.3.
    #[serde(default)]
    pub load_limit: Option<Vec<[f64; 2]>>,
    #[serde(default = "t_gov_default")]
    pub governor_time_s: f64,
    #[serde(default = "n_rate_default")]
    pub max_rate_rpmps: f64,
}

/// Rudder type.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum RudderKind {
    /// Fujii's normal-force formula.
    Conventional,
    /// Lift and drag from a table (`lift_table`, default DATA.md §6).
    Flap,
    /// MMG: F_N = ½ρ A_R U_R² f_α sin α_R.
    Mmg,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RudderSection {
    pub kind: RudderKind,
    pub area_m2: f64,
    pub height_m: f64,
    #[serde(default = "max_rudder_default")]
    pub max_deg: f64,
    /// Steering gear rate limit δ̇_max (default 2.32 °/s, IMO).
    #[serde(default = "rudder_rate_default")]
    pub rate_degps: f64,
    /// Steering gear time constant T_δ (0 = pure rate limit).
    #[serde(default)]
    pub time_constant_s: f64,
    /// Rudder–hull interaction a_H (default Kijima fit of MODEL.md §6).
    #[serde(default)]
    pub a_h: Option<f64>,
    /// Lever of the hull-induced force x'_H (default Kijima fit).
    #[serde(default)]
    pub x_h_prime: Option<f64>,
    #[serde(default = "x_r_default")]
    pub x_r_prime: f64,
    /// Rudder drag deduction t_R (default 1 − (0.28 C_B + 0.55)).
    #[serde(default)]
    pub t_r: Option<f64>,
    /// Flow-straightening γ (thesis; default from C_B B/L).
    #[serde(default)]
    pub gamma: Option<f64>,
    #[serde(default = "k_x_default")]
    pub k_x: f64,
    /// Propeller-rotation asymmetry: C_R = 1 − a tanh(δ/1°) (default 0.065, MODEL.md §6).
    #[serde(default = "c_r_default")]
    pub c_r_asymmetry: f64,
    /// Factor on the flap rudder's C_L (ship data; not the `rudder_lift` effect).
    #[serde(default = "one")]
    pub cl_scale: f64,
    #[serde(default)]
    pub lift_table: Option<LiftTable>,
    /// MMG rudder parameters (kind = "mmg").
    #[serde(default)]
    pub mmg: Option<MmgRudder>,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct LiftTable {
    pub alpha_deg: Vec<f64>,
    pub c_l: Vec<f64>,
    pub c_d: Vec<f64>,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct MmgRudder {
    pub epsilon: f64,
    pub kappa: f64,
    pub l_r_prime: f64,
    /// γ_R for β_R > 0.
    pub gamma_r_plus: f64,
    /// γ_R for β_R < 0.
    pub gamma_r_minus: f64,
    pub f_alpha: f64,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct FinSection {
    pub area_m2: f64,
    pub span_m: f64,
    pub x_prime: f64,
    #[serde(default = "fin_e_default")]
    pub efficiency: f64,
    /// Sides wetted for skin friction C_D0 (2 for a plate; the thesis counts 1).
    #[serde(default = "two")]
    pub friction_sides: f64,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RollSection {
    /// Height of G above the keel \[m\].
    pub kg_m: f64,
    pub gm_m: f64,
    /// Roll radius of gyration as a fraction of B (default 0.45).
    #[serde(default = "k_xx_default")]
    pub k_xx: f64,
    /// a_44 / I_44 (default 0.2, *assumption*).
    #[serde(default = "a44_default")]
    pub a44_ratio: f64,
    /// Natural roll period T_φ \[s\]; when given, I_44 + a_44 = c_44 (T_φ/2π)².
    #[serde(default)]
    pub period_s: Option<f64>,
    /// Roll damping ratio ζ (default 0.045).
    #[serde(default = "zeta_default")]
    pub damping_ratio: f64,
    #[serde(default = "capsize_default")]
    pub capsize_deg: f64,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct WindageSection {
    pub lateral_area_m2: f64,
    pub frontal_area_m2: f64,
    /// Centroid of A_L ahead of midship s_L \[m\].
    #[serde(default)]
    pub centroid_x_m: f64,
    /// Height of the centroid of A_L above the waterline s_H \[m\].
    pub centroid_height_m: f64,
    #[serde(default = "cdt_default")]
    pub c_dt: f64,
    #[serde(default = "cdl_bow_default")]
    pub c_dl_af_bow: f64,
    #[serde(default = "cdl_stern_default")]
    pub c_dl_af_stern: f64,
    #[serde(default = "delta_b_default")]
    pub delta_b: f64,
    #[serde(default = "kappa_wind_default")]
    pub kappa: f64,
}

/// How the approach condition is found (MODEL.md §8).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ApproachSolve {
    /// `rpm` given at `speed_kn`: C_tP is solved so that X = 0.
    ThrustFactor,
    /// C_tP = 1 (or `thrust_factor`), n solved from X = 0.
    Rpm,
    /// Take `rpm` as given (MMG data sets); the residual surge force is reported.
    None,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ApproachSection {
    pub speed_kn: f64,
    #[serde(default)]
    pub rpm: Option<f64>,
    #[serde(default)]
    pub solve: Option<ApproachSolve>,
    /// Explicit C_tP for `solve = "rpm"` (default 1).
    #[serde(default)]
    pub thrust_factor: Option<f64>,
}

#[derive(Debug, Clone, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct NumericsSection {
    /// Integration step \[s\]; default ≈ 0.005 L/U0 to one significant digit (MODEL.md §12).
    pub dt_s: Option<f64>,
    /// Control step \[s\]; default = integration step.
    pub control_dt_s: Option<f64>,
}

/// The extra effects of MODEL.md §10, each off unless its table is present.
#[derive(Debug, Clone, Default, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct EffectsSection {
    pub wind: Option<WindEffect>,
    pub current: Option<CurrentEffect>,
    pub roll_coupling: Option<RollCouplingEffect>,
    pub rudder_lift: Option<ScaleEffect>,
    pub rudder_offset: Option<RudderOffsetEffect>,
    pub steering_delay: Option<SteeringDelayEffect>,
    pub yaw_moment: Option<YawMomentEffect>,
    pub roll_lever: Option<ScaleEffect>,
    /// Not in MODEL.md §10: see [`crate::model::effects`].
    pub rudder_roll_lever: Option<ScaleEffect>,
    pub roll_damping: Option<ScaleEffect>,
    pub power_limit: Option<ScaleEffect>,
    pub test_roll_rate_yaw: Option<TestRollRateYawEffect>,
}

#[derive(Debug, Clone, Default, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct WindEffect {
    #[serde(default)]
    pub speed_mps: f64,
    /// True wind direction it comes from, earth-fixed \[deg\].
    #[serde(default)]
    pub from_deg: f64,
}

#[derive(Debug, Clone, Default, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct CurrentEffect {
    #[serde(default)]
    pub speed_mps: f64,
    /// Direction the current sets towards, earth-fixed \[deg\].
    #[serde(default)]
    pub towards_deg: f64,
}

#[derive(Debug, Clone, Default, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RollCouplingEffect {
    /// ΔY'_H per radian of heel.
    #[serde(default)]
    pub y_phi: f64,
    /// ΔN'_H per radian of heel.
    #[serde(default)]
    pub n_phi: f64,
}

#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ScaleEffect {
    #[serde(default = "one")]
    pub scale: f64,
}

#[derive(Debug, Clone, Default, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RudderOffsetEffect {
    #[serde(default)]
    pub deg: f64,
}

#[derive(Debug, Clone, Default, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct SteeringDelayEffect {
    #[serde(default)]
    pub s: f64,
}

#[derive(Debug, Clone, Default, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct YawMomentEffect {
    #[serde(default)]
    pub n0: f64,
}

#[derive(Debug, Clone, Default, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct TestRollRateYawEffect {
    #[serde(default)]
    pub n_p: f64,
}

fn one() -> f64 {
    1.0
}
fn two() -> f64 {
    2.0
}
fn rho_default() -> f64 {
    1025.0
}
fn k_zz_default() -> f64 {
    0.25
}
fn k_xx_default() -> f64 {
    0.45
}
fn a44_default() -> f64 {
    0.2
}
fn zeta_default() -> f64 {
    0.045
}
fn capsize_default() -> f64 {
    40.0
}
fn x_p_default() -> f64 {
    -0.5
}
fn wake_decay_default() -> f64 {
    4.0
}
fn t_gov_default() -> f64 {
    10.0
}
fn n_rate_default() -> f64 {
    1.0
}
fn max_rudder_default() -> f64 {
    35.0
}
fn rudder_rate_default() -> f64 {
    2.32
}
fn x_r_default() -> f64 {
    -0.5
}
fn k_x_default() -> f64 {
    0.6
}
fn c_r_default() -> f64 {
    0.065
}
fn fin_e_default() -> f64 {
    0.85
}
fn cdt_default() -> f64 {
    0.95
}
fn cdl_bow_default() -> f64 {
    0.55
}
fn cdl_stern_default() -> f64 {
    0.60
}
fn delta_b_default() -> f64 {
    0.80
}
fn kappa_wind_default() -> f64 {
    1.2
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sections_are_the_ship_files_fields() {
        // serde lists the fields it expects when it meets an unknown one.
        let e = toml::from_str::<ShipFile>("[no_such_section]\nx = 1\n").expect_err("an unknown section");
        let msg = e.message().to_string();
        let expected: Vec<&str> = msg.split('`').skip(3).step_by(2).collect();
        assert_eq!(expected, ShipFile::SECTIONS, "{msg}");
    }
}
