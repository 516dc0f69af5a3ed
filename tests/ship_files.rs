//! The ship files in `ships/` and the bad-ship fixtures in `tests/bad_ships/`.
//!
//! (a) every `ships/*.toml` (top level only: `ships/trials/` holds non-ship files) loads and
//!     validates; (b) quantities derived from them agree with the literature (DATA.md §1–2,
//!     MODEL.md §4); (c) each fixture in `tests/bad_ships/` — a copy of [`BASE`] (or, for the MMG
//!     form's data, [`BASE_MMG`]) with one defect — is rejected with an error naming the file, the
//!     line and the field or problem.

use helmsman::model::Ship;
use helmsman::model::approach::solve_approach;
use std::path::{Path, PathBuf};

fn manifest_path(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(rel)
}

/// `*.toml` files directly in `dir`, sorted; subfolders are not searched.
fn toml_files(dir: &Path) -> Vec<PathBuf> {
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .unwrap_or_else(|e| panic!("cannot read {}: {e}", dir.display()))
        .map(|entry| entry.expect("directory entry").path())
        .filter(|p| p.is_file() && p.extension().is_some_and(|x| x == "toml"))
        .collect();
    files.sort();
    files
}

fn load(rel: &str) -> Ship {
    let path = manifest_path(rel);
    Ship::load(&path, &[]).unwrap_or_else(|e| panic!("{e}"))
}

/// m'_y = m_y / (½ ρ L² d).
fn m_y_prime(s: &Ship) -> f64 {
    s.m_y / (0.5 * s.rho * s.l * s.l * s.d)
}

// ---------------------------------------------------------------------------------------------
// (a) every ship file loads

#[test]
fn every_ship_file_loads_and_validates() {
    let files = toml_files(&manifest_path("ships"));
    let names: Vec<String> = files.iter().map(|p| p.file_name().unwrap().to_string_lossy().into_owned()).collect();
    for expected in [
        "otello_ballast.toml",
        "aida_ballast.toml",
        "aida_loaded.toml",
        "faust.toml",
        "esso_osaka.toml",
        "kvlcc2_model.toml",
    ] {
        assert!(names.iter().any(|n| n == expected), "ships/{expected} is missing (found {names:?})");
    }
    let errors: Vec<String> = files.iter().filter_map(|p| Ship::load(p, &[]).err().map(|e| e.to_string())).collect();
    assert!(errors.is_empty(), "ship files that do not load:\n{}", errors.join("\n"));
}

#[test]
fn every_ship_file_has_an_approach_condition() {
    let mut errors = Vec::new();
    for path in toml_files(&manifest_path("ships")) {
        let ship = match Ship::load(&path, &[]) {
            Ok(s) => s,
            Err(_) => continue, // reported by every_ship_file_loads_and_validates
        };
        match solve_approach(&ship, None) {
            Ok(a) if a.n_rps.is_finite() && a.n_rps > 0.0 && a.c_tp.is_finite() && a.c_tp > 0.0 => {
                println!(
                    "{}: U0 {:.3} m/s, n {:.2} rpm, C_tP {:.4}, P_D {:.0} kW",
                    path.display(),
                    a.speed_mps,
                    a.n_rps * 60.0,
                    a.c_tp,
                    a.power_w / 1e3
                )
            }
            Ok(a) => errors.push(format!("{}: implausible approach {a:?}", path.display())),
            Err(e) => errors.push(format!("{}: {e}", path.display())),
        }
    }
    assert!(errors.is_empty(), "approach conditions that do not solve:\n{}", errors.join("\n"));
}

/// Beyond what the propeller can give, the approach has no solution, at any speed: every ship
/// with an engine fails with a clear message, from just above its top speed to absurd speeds
/// (300 kn once came back as "0 rpm", the B-series cubic giving thrust again at huge J).
#[test]
fn an_approach_speed_beyond_the_propeller_is_an_error() {
    for file in ["ships/otello_ballast.toml", "ships/aida_ballast.toml", "ships/faust.toml"] {
        let ship = load(file);
        for kn in [60.0, 230.0, 300.0, 1000.0] {
            let u = kn * 1852.0 / 3600.0;
            match solve_approach(&ship, Some(u)) {
                Err(e) => assert!(
                    e.to_string().contains("no propeller speed holds") || e.to_string().contains("beyond the engine"),
                    "{file} {kn} kn: {e}"
                ),
                Ok(a) => panic!("{file} at {kn} kn: an approach {a:?}"),
            }
        }
    }
}

// ---------------------------------------------------------------------------------------------
// (b) derived checks against the literature

#[test]
fn esso_osaka_block_coefficient_and_sway_added_mass() {
    let s = load("ships/esso_osaka.toml");
    // DATA.md §2, MODEL.md §4: C_B = 0.8325 from 319,400 t (nominal 0.83); Clarke m'_y = 0.2498.
    assert!((s.c_b - 0.8325).abs() <= 1e-4, "C_B = {}", s.c_b);
    assert!((m_y_prime(&s) - 0.2498).abs() <= 5e-5, "m'_y = {}", m_y_prime(&s));
    // The lumped benchmark terms are taken as written, not re-derived (MODEL.md §3).
    assert_eq!(s.derivatives.x_vr, 0.183616);
    assert_eq!(s.derivatives.y_r, 0.082145);
    assert!(s.derivative_info.iter().all(|d| d.source == "explicit" && d.correction == 1.0));
    // MODEL.md §6: the capped Kijima defaults, stated explicitly in the file.
    assert_eq!((s.rudder.a_h, s.rudder.x_h_prime), (0.82, -0.45));
    assert!(s.engine.is_none() && s.roll.is_none());
}

#[test]
fn otello_block_coefficient() {
    let s = load("ships/otello_ballast.toml");
    // 26,536 t at L 190.5, B 32.26, mean draft 7.9 m: C_B ≈ 0.533 (design 0.56 at 9.5 m).
    assert!((s.c_b - 0.533).abs() <= 5e-4, "C_B = {}", s.c_b);
    assert!((s.d - 7.9).abs() < 1e-12);
    assert_eq!(s.kg_m, Some(14.16)); // KM 17.5 − GM 3.34
}

#[test]
fn pctc_files_use_lee_kijima_and_only_the_y_vvv_flip() {
    for rel in ["ships/otello_ballast.toml", "ships/aida_ballast.toml", "ships/aida_loaded.toml", "ships/faust.toml"] {
        let s = load(rel);
        for d in &s.derivative_info {
            let expected_source = match d.name {
                "y_r" | "n_r" => "kijima",
                "x_vv" | "x_rr" | "x_vvvv" => "zero (thesis eq. 12)",
                _ => "lee",
            };
            assert_eq!(d.source, expected_source, "{rel}: {}", d.name);
            // Only the sign flip of Y'_vvv; the thesis' N'_v × 3.2 must not be used (MODEL.md §7).
            let expected_correction = if d.name == "y_vvv" { -1.0 } else { 1.0 };
            assert_eq!(d.correction, expected_correction, "{rel}: correction of {}", d.name);
        }
        assert!(s.derivatives.y_vvv < 0.0, "{rel}: Y'_vvv must have the sign of Y'_v after the flip");
        // X'_vr + m'_y = 0.60 m'_y (X'_vr = −0.40 m'_y, DATA.md §1).
        assert!((s.derivatives.x_vr - 0.60 * m_y_prime(&s)).abs() < 1e-12, "{rel}: x_vr");
        assert_eq!((s.rudder.a_h, s.rudder.x_h_prime), (0.25, -1.5), "{rel}");
        assert!(s.roll.is_some() && s.windage.is_some() && s.engine.is_some(), "{rel}");
        // No 30 % lift calibration in ship data (Faust's is a calibration, not data).
        assert_eq!(s.file.rudder.cl_scale, 1.0, "{rel}");
        assert!(s.effects.active.is_empty(), "{rel}: no effects in a ship file");
    }
}

// ---------------------------------------------------------------------------------------------
// (c) bad ships

/// The small valid ship every fixture in `tests/bad_ships/` is a copy of (each fixture adds one
/// comment line on top, so its line numbers are BASE's plus one).
const BASE: &str = r#"[ship]
name = "Small test ship"
form = "thesis"

[hull]
lpp_m = 190.5
beam_m = 32.26
draft_fore_m = 7.9
draft_aft_m = 7.9
displacement_t = 26536.0
lcg_m = -4.7

[hull.derivatives]
source = "lee"
y_r = "kijima"
n_r = "kijima"

[resistance]
c_t = 2.2e-3

[propeller]
open_water = "b_series"
blades = 5
diameter_m = 6.6
pitch_ratio = 1.0174
area_ratio = 0.70

[rudder]
kind = "conventional"
area_m2 = 34.1
height_m = 6.73

[approach]
speed_kn = 17.3
"#;

/// The small valid MMG-form ship (the KVLCC2 model's set of DATA.md §3, comments dropped) the
/// fixtures of the MMG rudder, wake and quadratic K_T data are copies of (one comment line on
/// top, as for [`BASE`]).
const BASE_MMG: &str = r#"[ship]
name = "Small MMG test ship"
form = "mmg"

[hull]
lpp_m = 7.00
beam_m = 1.27
draft_fore_m = 0.46
draft_aft_m = 0.46
volume_m3 = 3.27
lcg_m = 0.25

[hull.added_mass]
m_x_prime = 0.022
m_y_prime = 0.223
j_z_prime = 0.011

[hull.derivatives]
x_vv = -0.040
x_vr = 0.002
x_rr = 0.011
x_vvvv = 0.771
y_v = -0.315
y_r = 0.083
y_vvv = -1.607
y_vvr = 0.379
y_vrr = -0.391
y_rrr = 0.008
n_v = -0.137
n_r = -0.049
n_vvv = -0.030
n_vvr = -0.294
n_vrr = 0.055
n_rrr = -0.013

[resistance]
r0_prime = 0.022

[propeller]
diameter_m = 0.216
pitch_ratio = 0.721
open_water = "quadratic"
kt_coeffs = [0.2931, -0.2753, -0.1385]
wake_fraction = 0.40
thrust_deduction = 0.220
x_p_prime = -0.48

[propeller.mmg_wake]
c1 = 2.0
c2_plus = 1.6
c2_minus = 1.1

[rudder]
kind = "mmg"
area_m2 = 0.0539
height_m = 0.345
rate_degps = 15.8
a_h = 0.312
x_h_prime = -0.464
t_r = 0.387

[rudder.mmg]
epsilon = 1.09
kappa = 0.50
l_r_prime = -0.710
gamma_r_plus = 0.640
gamma_r_minus = 0.395
f_alpha = 2.747

[approach]
speed_kn = 2.2918
"#;

#[test]
fn base_fixture_is_valid() {
    Ship::from_toml("BASE", BASE, &[]).unwrap_or_else(|e| panic!("{e}"));
    Ship::from_toml("BASE_MMG", BASE_MMG, &[]).unwrap_or_else(|e| panic!("{e}"));
}

/// `fixture => line, "substring of the message";` — one line per fixture.
macro_rules! bad_ships {
    ($($name:ident => $line:expr, $needle:expr;)*) => {
        const BAD_SHIPS: &[(&str, usize, &str)] = &[$((stringify!($name), $line, $needle)),*];
    };
}

bad_ships! {
    syntax_error                      => 3,  "invalid basic string";
    duplicate_key                     => 9,  "duplicate key";
    unknown_field                     => 8,  "unknown field `bream_m`";
    unknown_section                   => 37, "field `wind`: unknown section `wind`, expected one of `ship`";
    unknown_effect                    => 37, "unknown field `squat`";
    wrong_type                        => 7,  "field `hull.lpp_m`: invalid type: string \"190.5\", expected f64";
    negative_blades                   => 24, "field `propeller.blades`: invalid value: integer `-5`, expected u32";
    missing_field                     => 6,  "missing field `beam_m`";
    missing_section                   => 1,  "missing field `approach`";
    roll_without_kg                   => 37, "missing field `kg_m`";
    unknown_form                      => 4,  "field `ship.form`: unknown variant `thesys`";
    block_coefficient_above_one       => 11, "`hull.displacement_t`: gives a block coefficient C_B = 1.2057";
    negative_length                   => 7,  "`hull.lpp_m`: must be a positive number";
    negative_draft                    => 10, "`hull.draft_aft_m`: must be a positive number";
    beam_not_less_than_length         => 8,  "`hull.beam_m`: beam 232.26 m is not less than the length";
    draft_above_depth                 => 13, "`hull.depth_m`: the draft (7.90 m) must be less than the depth";
    loa_shorter_than_lpp              => 8,  "`hull.loa_m`: length over all 180 m is shorter than L";
    lcg_far_from_midship              => 12, "`hull.lcg_m`: x_G = -47 m lies more than 0.2 L";
    both_displacement_and_volume      => 12, "`hull.volume_m3`: give either displacement_t or volume_m3, not both";
    no_displacement                   => 6,  "`hull`: missing the displacement";
    negative_gm                       => 39, "`roll.gm_m`: GM must be positive";
    density_out_of_range              => 5,  "`ship.rho_kgpm3`: must lie in [950, 1100], got 1";
    misspelt_section                  => 6,  "field `hullx`: unknown section `hullx`";
    k_xx_out_of_range                 => 40, "`roll.k_xx`: must lie in [0.2, 0.6]";
    empty_lift_table                  => 37, "`rudder.lift_table`: is empty";
    lift_table_length_mismatch        => 37, "`rudder.lift_table`: alpha_deg, c_l and c_d must have equal lengths (5, 4, 5)";
    lift_table_short_of_max_rudder    => 37, "`rudder.lift_table`: alpha_deg must reach at least the maximum rudder angle";
    b_series_blades_out_of_range      => 24, "`propeller.blades`: the B-series is valid for 2 to 7 blades, got 9";
    b_series_area_ratio_out_of_range  => 27, "`propeller.area_ratio`: the B-series is valid for 0.30";
    b_series_pitch_ratio_out_of_range => 26, "`propeller.pitch_ratio`: the B-series is valid for 0.5";
    b_series_without_blades           => 22, "`propeller.blades`: the B-series needs the number of blades";
    unknown_derivative_source         => 15, "unknown variant `lea`";
    unknown_derivative_spec           => 16, "kijma";
    lee_for_y_r                       => 16, "`hull.derivatives.y_r`: Lee et al. 2003 give no recoverable formula";
    kijima_for_cubic_term             => 18, "`hull.derivatives.y_vvv`: Kijima et al. 1990 give y_vvv only in β|β| form";
    explicit_derivative_missing       => 14, "`hull.derivatives.x_vv`: missing";
    correction_out_of_range           => 20, "`hull.corrections.y_vvv`: a correction factor must be finite and within ±10";
    resistance_two_kinds              => 19, "`resistance`: give exactly one of c_t, c_t_table and r0_prime";
    negative_rudder_rate              => 33, "`rudder.rate_degps`: must be a positive number";
    zero_rudder_area                  => 31, "`rudder.area_m2`: must be a positive number";
    mmg_rudder_in_thesis_form         => 30, "`rudder.kind`: the MMG rudder goes with form = \"mmg\"";
    engine_without_torque             => 23, "`propeller.open_water`: an engine load limit needs K_Q";
    thrust_factor_without_rpm         => 36, "`approach.solve`: needs approach.rpm";
    negative_approach_speed           => 35, "`approach.speed_kn`: must be a positive number";
    wind_without_windage              => 37, "`effects.wind`: the wind effect needs the ship's [windage] data";
    windage_without_loa               => 6,  "`hull.loa_m`: the wind model needs the length over all";
    power_limit_without_engine        => 37, "`effects.power_limit`: needs the [engine] section";
    rudder_roll_lever_without_roll    => 37, "`effects.rudder_roll_lever`: needs the [roll] section";
    control_step_shorter_than_dt      => 39, "`numerics.control_dt_s`: control step 0.05 s is shorter than the integration step";
    nan_value                         => 8,  "`hull.beam_m`: must be a finite number";
    rudder_asymmetry_out_of_range     => 30, "`rudder.c_r_asymmetry`: must lie in [0, 0.5], got 1.2";
    mmg_f_alpha_zero                  => 69, "`rudder.mmg.f_alpha`: the rudder's lift slope f_α must lie in (0, 10.11]";
    mmg_epsilon_zero                  => 64, "`rudder.mmg.epsilon`: ε = (1 − w_R)/(1 − w_P) must lie in (0, 3]";
    mmg_kappa_negative                => 65, "`rudder.mmg.kappa`: κ must lie in [0, 2]";
    mmg_gamma_r_negative              => 67, "`rudder.mmg.gamma_r_plus`: the flow-straightening coefficient γ_R must lie in (0, 1.5]";
    mmg_wake_c1_negative              => 50, "`propeller.mmg_wake.c1`: C_1 must not be negative";
    mmg_wake_fraction_negative        => 51, "`propeller.mmg_wake.c2_plus`: C_2 = 2 gives a wake fraction w_P = -0.152";
    kt_rising_with_j                  => 44, "`propeller.kt_coeffs`: K_T = 0.2931 + (0.2753) J + (0.1385) J² rises with J at J = 0";
    kt_never_zero                     => 44, "`propeller.kt_coeffs`: K_T = 0.2931 + (-0.2753) J + (0.1385) J² never falls to zero";
    kt_table_rising                   => 24, "`propeller.table`: K_T must fall with J while it is positive";
    kg_above_depth                    => 39, "`roll.kg_m`: KG = 140 m puts G at or above the weather deck (hull.depth_m = 34.5 m)";
    propeller_larger_than_draft       => 25, "`propeller.diameter_m`: a propeller of D = 60 m is larger than the draft at the stern";
}

#[test]
fn bad_ships_are_rejected_with_file_line_and_field() {
    let dir = manifest_path("tests/bad_ships");
    let mut failures = Vec::new();
    for &(name, line, needle) in BAD_SHIPS {
        let file = format!("{name}.toml");
        let path = dir.join(&file);
        let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        assert!(text.starts_with("# Bad ship: "), "{file}: a fixture starts with a comment naming its defect");
        match Ship::load(&path, &[]) {
            Ok(_) => failures.push(format!("{file}: accepted, expected line {line}: {needle}")),
            Err(e) => {
                let msg = e.to_string();
                let located = format!("{file}:{line}:");
                if !msg.contains(&located) || !msg.contains(needle) {
                    failures.push(format!("{file}: expected `{located}` and `{needle}`, got\n    {msg}"));
                }
                assert_eq!(e.line, Some(line), "{msg}");
            }
        }
    }
    assert!(
        failures.is_empty(),
        "{} of {} bad ships not rejected as expected:\n{}",
        failures.len(),
        BAD_SHIPS.len(),
        failures.join("\n")
    );
    assert!(BAD_SHIPS.len() >= 15);
}

#[test]
fn every_bad_ship_fixture_is_in_the_table() {
    let on_disk: Vec<String> = toml_files(&manifest_path("tests/bad_ships"))
        .iter()
        .map(|p| p.file_stem().unwrap().to_string_lossy().into_owned())
        .collect();
    let orphans: Vec<&String> = on_disk.iter().filter(|n| !BAD_SHIPS.iter().any(|(t, _, _)| t == n)).collect();
    assert!(orphans.is_empty(), "fixtures without a table entry: {orphans:?}");
    for (name, _, _) in BAD_SHIPS {
        assert!(on_disk.iter().any(|n| n == name), "table entry without a fixture: {name}");
    }
}

/// A `--set` value of the wrong type names the field and the argument that set it.
#[test]
fn a_set_of_the_wrong_type_names_the_field_and_the_argument() {
    let path = manifest_path("ships/otello_ballast.toml");
    let e = Ship::load(&path, &[("hull.lpp_m".into(), "abc".into())]).expect_err("a string for a length");
    let msg = e.to_string();
    assert_eq!(e.field, "hull.lpp_m", "{msg}");
    assert!(msg.contains("--set hull.lpp_m=abc") && msg.contains("expected f64"), "{msg}");
}

/// The MMG rudder, wake and K_T data are range-checked through `--set` too, each error naming the
/// field and the argument (all of these ran a 35° turn to the backstop or a wrong manoeuvre).
#[test]
fn impossible_mmg_data_set_on_the_command_line_are_refused() {
    let path = manifest_path("ships/kvlcc2_model.toml");
    for (key, value) in [
        ("rudder.mmg.f_alpha", "0"),
        ("rudder.mmg.f_alpha", "-2.7"),
        ("rudder.mmg.epsilon", "0"),
        ("rudder.mmg.kappa", "-1"),
        ("rudder.mmg.gamma_r_plus", "-0.6"),
        ("rudder.mmg.gamma_r_minus", "0"),
        ("propeller.mmg_wake.c1", "-2"),
        ("propeller.mmg_wake.c2_minus", "-5"),
        ("propeller.kt_coeffs", "[0.2931, 0.2753, 0.1385]"),
    ] {
        let e = Ship::load(&path, &[(key.into(), value.into())]).expect_err(&format!("{key}={value}"));
        let msg = e.to_string();
        assert_eq!(e.field, key, "{msg}");
        assert!(msg.contains(&format!("(set by --set {key}={value})")), "{msg}");
    }
    // The published set's own values and their neighbours stay accepted.
    for (key, value) in
        [("rudder.mmg.f_alpha", "2.747"), ("propeller.mmg_wake.c2_plus", "1.7"), ("rudder.mmg.kappa", "0")]
    {
        Ship::load(&path, &[(key.into(), value.into())]).unwrap_or_else(|e| panic!("{key}={value}: {e}"));
    }
}
