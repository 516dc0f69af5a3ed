//! The validated ship: a ship file turned into the model, derived quantities computed once.
//!
//! Loading follows ripgrep's "raw, then validated" shape: TOML text → [`ShipFile`] (serde, unknown
//! fields rejected) → optional `--set` overrides → [`Ship`] with every check of the data done
//! here, each error naming the file, line and field.

use super::effects::{Effects, TrueWind, Windage};
use super::engine::Engine;
use super::file::*;
use super::fin::Fin;
use super::hull::{DERIVATIVE_NAMES, HullDerivatives, HullForm, kijima_estimate, lee_estimate};
use super::mass;
use super::open_water::OpenWater;
use super::propeller::{Propeller, WakeModel};
use super::roll::Roll;
use super::rudder::{FlapTable, MmgRudder, Rudder, RudderModel};
use crate::units::{G_MPS2, kn_to_mps, rad, rpm_to_rps};
use std::fmt;
use std::path::Path;

/// A ship-file problem, located in the file.
#[derive(Debug, Clone, PartialEq)]
pub struct ShipError {
    /// File name as given (or `<memory>`).
    pub file: String,
    /// 1-based line and column, when the field could be found in the text.
    pub line: Option<usize>,
    pub column: Option<usize>,
    /// Dotted field path, e.g. `hull.beam_m`.
    pub field: String,
    pub message: String,
}

impl fmt::Display for ShipError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match (self.line, self.column) {
            (Some(l), Some(c)) => write!(f, "{}:{}:{}: ", self.file, l, c)?,
            (Some(l), None) => write!(f, "{}:{}: ", self.file, l)?,
            _ => write!(f, "{}: ", self.file)?,
        }
        if self.field.is_empty() {
            write!(f, "{}", self.message)
        } else {
            write!(f, "field `{}`: {}", self.field, self.message)
        }
    }
}

impl std::error::Error for ShipError {}

/// Where a hull derivative in use came from.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct DerivativeInfo {
    pub name: &'static str,
    /// "explicit", "lee", "kijima", or "zero (thesis eq. 12)".
    pub source: &'static str,
    /// The value before correction.
    pub estimate: f64,
    /// The correction factor applied (1 = none).
    pub correction: f64,
    /// The value in use = estimate × correction.
    pub value: f64,
}

/// Straight-ahead resistance X'_0 (thesis C_T S/(L d), or MMG R'_0).
#[derive(Debug, Clone)]
pub enum Resistance {
    /// X'_0 constant.
    Constant(f64),
    /// C_T(U) tabulated against speed [m/s], times S/(L d).
    Table { speed_mps: Vec<f64>, c_t: Vec<f64>, s_over_ld: f64 },
}

impl Resistance {
    /// X'_0 at speed U [m/s].
    #[inline]
    pub fn x0_prime(&self, u_total: f64) -> f64 {
        match self {
            Resistance::Constant(x0) => *x0,
            Resistance::Table { speed_mps, c_t, s_over_ld } => {
                let n = speed_mps.len();
                let ct = if u_total.is_nan() {
                    f64::NAN
                } else if u_total <= speed_mps[0] {
                    c_t[0]
                } else if u_total >= speed_mps[n - 1] {
                    c_t[n - 1]
                } else {
                    let i = speed_mps.partition_point(|&s| s <= u_total) - 1;
                    c_t[i] + (c_t[i + 1] - c_t[i]) * (u_total - speed_mps[i]) / (speed_mps[i + 1] - speed_mps[i])
                };
                ct * s_over_ld
            }
        }
    }
}

/// The approach condition of the ship file (MODEL.md §8).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ApproachSpec {
    /// Default approach speed U0 [m/s].
    pub speed_mps: f64,
    /// Propeller speed given for U0 [rev/s].
    pub rps: Option<f64>,
    pub solve: ApproachSolve,
}

/// The validated ship model, SI throughout.
#[derive(Debug, Clone)]
pub struct Ship {
    pub name: String,
    pub condition: String,
    pub form: Formulation,
    /// Model scale λ (1 = full scale).
    pub scale: f64,
    /// Water density ρ [kg/m³].
    pub rho: f64,
    /// Length between perpendiculars L \[m\].
    pub l: f64,
    pub b: f64,
    /// Mean draft d \[m\].
    pub d: f64,
    pub d_fore: f64,
    pub d_aft: f64,
    pub loa: Option<f64>,
    pub depth: Option<f64>,
    /// Displaced volume ∇ \[m³\] and mass m = ρ∇ \[kg\].
    pub volume_m3: f64,
    pub mass_kg: f64,
    /// Block coefficient from the displacement at the mean draft.
    pub c_b: f64,
    /// x_G \[m\], + forward of midship.
    pub x_g: f64,
    /// Surge and sway added masses m_x, m_y \[kg\].
    pub m_x: f64,
    pub m_y: f64,
    /// Yaw moment of inertia about G, I_zz = m (k_zz L)² [kg m²], and the added i_zz (J_z).
    pub i_zz: f64,
    pub j_z: f64,
    /// Derivatives in use (after corrections) and their provenance.
    pub derivatives: HullDerivatives,
    pub derivative_info: Vec<DerivativeInfo>,
    pub resistance: Resistance,
    /// Wetted surface S \[m²\] when C_T is used.
    pub wetted_surface_m2: Option<f64>,
    pub propeller: Propeller,
    /// Torque factor C_Q if set explicitly (default: C_tP).
    pub torque_factor: Option<f64>,
    pub engine: Option<Engine>,
    pub rudder: Rudder,
    pub fin: Option<Fin>,
    /// Roll model; `None` = roll off.
    pub roll: Option<Roll>,
    pub kg_m: Option<f64>,
    pub gm_m: Option<f64>,
    pub windage: Option<Windage>,
    pub effects: Effects,
    pub approach: ApproachSpec,
    /// Explicit C_tP for `solve = "rpm"`.
    pub thrust_factor: Option<f64>,
    /// Step overrides \[s\].
    pub dt_s: Option<f64>,
    pub control_dt_s: Option<f64>,
    /// The (possibly overridden) file, kept so a modified ship can be written back.
    pub file: ShipFile,
}

impl Ship {
    /// ½ρLd, the scale of X' and Y' per U².
    #[inline]
    pub fn half_rho_l_d(&self) -> f64 {
        0.5 * self.rho * self.l * self.d
    }

    /// Non-dimensional mass m' = m/(½ρL²d).
    pub fn m_prime(&self) -> f64 {
        self.mass_kg / (self.half_rho_l_d() * self.l)
    }

    /// Loads a ship file from disk, with `--set KEY=VALUE` overrides.
    pub fn load(path: &Path, overrides: &[(String, String)]) -> Result<Ship, ShipError> {
        let name = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| ShipError {
            file: name.clone(),
            line: None,
            column: None,
            field: String::new(),
            message: format!("cannot read the ship file: {e}"),
        })?;
        Ship::from_toml(&name, &text, overrides)
    }

    /// Parses and validates ship-file text; `file` names it in errors.
    pub fn from_toml(file: &str, text: &str, overrides: &[(String, String)]) -> Result<Ship, ShipError> {
        let located = Locator { file, text, overrides };
        // Syntax and schema errors carry toml's own position.
        let table: toml::Table = toml::from_str(text).map_err(|e| located.toml_error(&e))?;
        if let Some(path) = first_non_finite(&table, "") {
            return Err(located.at(&path, "must be a finite number (TOML's nan and inf are not ship data)"));
        }
        located.check_sections(&table)?;
        let parsed: ShipFile = toml::from_str(text).map_err(|e| located.toml_error(&e))?;
        let raw = if overrides.is_empty() {
            parsed
        } else {
            let mut table = table;
            for (key, value) in overrides {
                apply_override(&mut table, key, value).map_err(|m| located.at(key, m))?;
            }
            if let Some(path) = first_non_finite(&table, "") {
                return Err(located.at(&path, "must be a finite number"));
            }
            located.check_sections(&table)?;
            ShipFile::deserialize_table(table).map_err(|(e, text)| {
                // The key at fault, found in the text the overridden table was read from; named
                // with its --set argument when an override set it.
                let key = e.span().and_then(|sp| key_on_line(&text, line_col(&text, sp.start).0));
                match key {
                    Some(k) => located.at(&k, format!("after --set: {}", e.message().trim())),
                    None => ShipError {
                        file: file.to_string(),
                        line: None,
                        column: None,
                        field: String::new(),
                        message: format!("after --set: {}", e.message().trim()),
                    },
                }
            })?
        };
        build(raw, &located)
    }
}

impl ShipFile {
    /// The table read as a ship file; on an error, also the text it was read from (where the
    /// error's span points).
    fn deserialize_table(table: toml::Table) -> Result<ShipFile, (toml::de::Error, String)> {
        let text = toml::to_string(&table).expect("a TOML table serialises");
        toml::from_str(&text).map_err(|e| (e, text))
    }
}

/// The ship-file text with each dotted `key = value` of `overrides` set in place, as `--set`
/// would set it, everything else as written: the sources and `# assumption` comments a ship file
/// must keep survive into a file that `discover --out` or `calibrate --out` writes (serialising
/// the parsed file dropped them). A missing table is added as `[a.b]` at the end.
pub fn edit_ship_text(text: &str, overrides: &[(String, String)]) -> Result<String, String> {
    let mut doc: toml_edit::DocumentMut = text.parse().map_err(|e| format!("the ship file does not parse: {e}"))?;
    for (key, value) in overrides {
        let parts: Vec<&str> = key.split('.').collect();
        if parts.iter().any(|p| p.is_empty()) {
            return Err(format!("{key}: empty key segment"));
        }
        let new_value: toml_edit::Value = value.parse().unwrap_or_else(|_| toml_edit::Value::from(value.as_str()));
        let mut item = doc.as_item_mut();
        for (depth, p) in parts[..parts.len() - 1].iter().enumerate() {
            let table = item
                .as_table_like_mut()
                .ok_or_else(|| format!("{key}: `{}` is not a table", parts[..depth].join(".")))?;
            if table.get(p).is_none() {
                let mut t = toml_edit::Table::new();
                // Only the innermost new table gets a header: `[effects.rudder_offset]`.
                t.set_implicit(depth + 2 < parts.len());
                table.insert(p, toml_edit::Item::Table(t));
            }
            item = table.get_mut(p).expect("just ensured");
        }
        let last = parts[parts.len() - 1];
        let table = item
            .as_table_like_mut()
            .ok_or_else(|| format!("{key}: `{}` is not a table", parts[..parts.len() - 1].join(".")))?;
        match table.get_mut(last).and_then(|i| i.as_value_mut()) {
            // Keep the key's comment and spacing: replace the value, keep its decor.
            Some(v) => {
                let decor = v.decor().clone();
                *v = new_value;
                *v.decor_mut() = decor;
            }
            None => {
                table.insert(last, toml_edit::Item::Value(new_value));
            }
        }
    }
    Ok(doc.to_string())
}

/// Sets a dotted key in a TOML table, creating tables on the way. The value is parsed as TOML
/// (number, boolean, string, array); anything that does not parse is taken as a bare string.
pub fn apply_override(table: &mut toml::Table, key: &str, value: &str) -> Result<(), String> {
    let parts: Vec<&str> = key.split('.').collect();
    if parts.iter().any(|p| p.is_empty()) {
        return Err(format!("--set {key}: empty key segment"));
    }
    let parsed: toml::Value = match toml::from_str::<toml::Table>(&format!("v = {value}")) {
        Ok(mut t) => t.remove("v").expect("just parsed"),
        Err(_) => toml::Value::String(value.to_string()),
    };
    let mut cur = table;
    for p in &parts[..parts.len() - 1] {
        let entry = cur.entry(p.to_string()).or_insert_with(|| toml::Value::Table(toml::Table::new()));
        cur = entry.as_table_mut().ok_or_else(|| format!("--set {key}: `{p}` is not a table"))?;
    }
    cur.insert(parts[parts.len() - 1].to_string(), parsed);
    Ok(())
}

/// Dotted path of the first NaN or infinite float in a TOML tree.
fn first_non_finite(table: &toml::Table, prefix: &str) -> Option<String> {
    fn walk(v: &toml::Value, path: String) -> Option<String> {
        match v {
            toml::Value::Float(f) if !f.is_finite() => Some(path),
            toml::Value::Table(t) => first_non_finite(t, &path),
            toml::Value::Array(a) => a.iter().find_map(|x| walk(x, path.clone())),
            _ => None,
        }
    }
    table.iter().find_map(|(k, v)| walk(v, if prefix.is_empty() { k.clone() } else { format!("{prefix}.{k}") }))
}

/// Finds fields in the ship-file text so that errors can name their line.
struct Locator<'a> {
    file: &'a str,
    text: &'a str,
    overrides: &'a [(String, String)],
}

impl Locator<'_> {
    /// `v` if it is a positive finite number, else an error at `field`.
    fn positive(&self, field: &str, v: f64) -> Result<f64, ShipError> {
        if v.is_finite() && v > 0.0 {
            Ok(v)
        } else {
            Err(self.at(field, format!("must be a positive number, got {v}")))
        }
    }

    /// `v` if it lies in [lo, hi], else an error at `field`.
    fn in_range(&self, field: &str, v: f64, lo: f64, hi: f64) -> Result<f64, ShipError> {
        if v.is_finite() && v >= lo && v <= hi {
            Ok(v)
        } else {
            Err(self.at(field, format!("must lie in [{lo}, {hi}], got {v}")))
        }
    }

    fn toml_error(&self, e: &toml::de::Error) -> ShipError {
        let (line, column) = match e.span() {
            Some(span) => {
                let (l, c) = line_col(self.text, span.start);
                (Some(l), Some(c))
            }
            None => (None, None),
        };
        let field = e
            .span()
            .and_then(|s| self.text.get(s.clone()))
            .map(|s| s.trim().to_string())
            .filter(|s| !s.is_empty() && s.len() < 60 && !s.contains('\n'))
            .unwrap_or_default();
        let message = e.message().trim().to_string();
        let message = if field.is_empty() { message } else { format!("{message} (at `{field}`)") };
        // The key whose value is wrong, when the error points into a `key = value` line.
        let key = line.and_then(|l| key_on_line(self.text, l)).unwrap_or_default();
        ShipError { file: self.file.to_string(), line, column, field: key, message }
    }

    /// An error about dotted field `field`.
    /// An error for a top-level key that is no section of a ship file, at its line or with the
    /// `--set` argument that made it.
    fn check_sections(&self, table: &toml::Table) -> Result<(), ShipError> {
        let Some(unknown) = table.keys().find(|k| !ShipFile::SECTIONS.contains(&k.as_str())) else { return Ok(()) };
        let set = self.overrides.iter().rev().find(|(k, _)| k == unknown || k.starts_with(&format!("{unknown}.")));
        let field = set.map_or(unknown.as_str(), |(k, _)| k.as_str());
        Err(self
            .at(field, format!("unknown section `{unknown}`, expected one of `{}`", ShipFile::SECTIONS.join("`, `"))))
    }

    fn at(&self, field: &str, message: impl Into<String>) -> ShipError {
        let mut message = message.into();
        let (line, column) = if let Some((_, v)) =
            self.overrides.iter().rev().find(|(k, _)| k == field || field.starts_with(&format!("{k}.")))
        {
            message.push_str(&format!(" (set by --set {field}={v})"));
            (None, None)
        } else {
            match find_key(self.text, field) {
                Some((l, c)) => (Some(l), Some(c)),
                None => (None, None),
            }
        };
        ShipError { file: self.file.to_string(), line, column, field: field.to_string(), message }
    }
}

fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let col = before.rfind('\n').map_or(before.len(), |i| before.len() - i - 1) + 1;
    (line, col)
}

/// Line and column of a dotted key: a `key = …` line under its `[table]` header, or the header
/// itself for a table path. Good enough for ship files, which use plain keys and headers.
fn find_key(text: &str, dotted: &str) -> Option<(usize, usize)> {
    let mut best_table_line = None;
    for k in defined_keys(text) {
        if k.dotted == dotted {
            return Some((k.line, k.column));
        }
        if k.is_table && dotted.starts_with(&format!("{}.", k.dotted)) {
            best_table_line = Some((k.line, 1));
        }
    }
    best_table_line
}

/// The dotted key a `key = …` on 1-based `line` defines, if any (for a parse error's field).
fn key_on_line(text: &str, line: usize) -> Option<String> {
    defined_keys(text).into_iter().find(|k| k.line == line && !k.is_table).map(|k| k.dotted)
}

/// A table header or a key defined in ship-file text, with where.
struct DefinedKey {
    dotted: String,
    line: usize,
    column: usize,
    is_table: bool,
}

/// Every `[table]` header and `key = …` of the text, in order, with its dotted path. The lines
/// of a multi-line array value are skipped (they are not headers).
fn defined_keys(text: &str) -> Vec<DefinedKey> {
    let mut out = Vec::new();
    let mut table: Vec<String> = Vec::new();
    // Depth of an open multi-line array value: its lines are not table headers.
    let mut depth: i32 = 0;
    for (i, raw) in text.lines().enumerate() {
        let line = raw.split('#').next().unwrap_or("").trim();
        let opens = line.matches('[').count() as i32 - line.matches(']').count() as i32;
        if depth > 0 {
            depth += opens;
            continue;
        }
        if !line.starts_with('[') && line.contains('=') {
            depth = opens.max(0);
        }
        if line.starts_with('[') {
            let name = line.trim_matches(|c| c == '[' || c == ']').trim();
            table = name.split('.').map(|s| s.trim().to_string()).collect();
            out.push(DefinedKey {
                dotted: table.join("."),
                line: i + 1,
                column: raw.find('[').unwrap_or(0) + 1,
                is_table: true,
            });
            continue;
        }
        if let Some((key, _)) = line.split_once('=') {
            let mut path = table.clone();
            path.extend(key.trim().split('.').map(|s| s.trim().trim_matches('"').to_string()));
            let column = raw.find(key.trim()).unwrap_or(0) + 1;
            out.push(DefinedKey { dotted: path.join("."), line: i + 1, column, is_table: false });
        }
    }
    out
}

fn build(f: ShipFile, at: &Locator) -> Result<Ship, ShipError> {
    let s = &f.ship;
    let scale = at.positive("ship.scale", s.scale)?;
    // Fresh water to the densest sea water, with room (a choice: 1.0 was read as a C_B of 547).
    let rho = at.in_range("ship.rho_kgpm3", s.rho_kgpm3, 950.0, 1100.0)?;
    let h = &f.hull;
    let l = at.positive("hull.lpp_m", h.lpp_m)?;
    let b = at.positive("hull.beam_m", h.beam_m)?;
    let d_fore = at.positive("hull.draft_fore_m", h.draft_fore_m)?;
    let d_aft = at.positive("hull.draft_aft_m", h.draft_aft_m)?;
    let d = 0.5 * (d_fore + d_aft);
    if let Some(depth) = h.depth_m {
        at.positive("hull.depth_m", depth)?;
        if d_fore.max(d_aft) >= depth {
            return Err(at.at(
                "hull.depth_m",
                format!("the draft ({:.2} m) must be less than the depth ({depth} m)", d_fore.max(d_aft)),
            ));
        }
    }
    if let Some(loa) = h.loa_m
        && at.positive("hull.loa_m", loa)? < l
    {
        return Err(at.at("hull.loa_m", format!("length over all {loa} m is shorter than L = {l} m")));
    }
    if b >= l {
        return Err(at.at("hull.beam_m", format!("beam {b} m is not less than the length {l} m")));
    }
    let volume = match (h.displacement_t, h.volume_m3) {
        (Some(t), None) => at.positive("hull.displacement_t", t)? * 1000.0 / rho,
        (None, Some(v)) => at.positive("hull.volume_m3", v)?,
        (Some(_), Some(_)) => return Err(at.at("hull.volume_m3", "give either displacement_t or volume_m3, not both")),
        (None, None) => return Err(at.at("hull", "missing the displacement: give displacement_t or volume_m3")),
    };
    let c_b = volume / (l * b * d);
    if !(0.3..=1.0).contains(&c_b) {
        return Err(at.at(
            if h.displacement_t.is_some() { "hull.displacement_t" } else { "hull.volume_m3" },
            format!("gives a block coefficient C_B = {c_b:.4} (∇/(L B d)); it must lie in [0.3, 1]"),
        ));
    }
    let x_g = h.lcg_m;
    if !x_g.is_finite() || x_g.abs() > 0.2 * l {
        return Err(at.at("hull.lcg_m", format!("x_G = {x_g} m lies more than 0.2 L from midship")));
    }
    let k_zz = at.in_range("hull.k_zz", h.k_zz, 0.1, 0.5)?;
    let mass_kg = rho * volume;
    let half_rho_l_d = 0.5 * rho * l * d;
    let am = h.added_mass.clone().unwrap_or_default();
    let m_x = match am.m_x_prime {
        Some(v) => at.in_range("hull.added_mass.m_x_prime", v, 0.0, 1.0)? * half_rho_l_d * l,
        None => mass::surge_added_mass_soding(rho, volume, l),
    };
    let m_y = match am.m_y_prime {
        Some(v) => at.in_range("hull.added_mass.m_y_prime", v, 0.0, 2.0)? * half_rho_l_d * l,
        None => mass::sway_added_mass_clarke(rho, l, b, d, c_b),
    };
    let j_z = match am.j_z_prime {
        Some(v) => at.in_range("hull.added_mass.j_z_prime", v, 0.0, 1.0)? * half_rho_l_d * l.powi(3),
        None => mass::yaw_added_inertia_clarke(rho, l, b, d, c_b),
    };
    let i_zz = mass_kg * (k_zz * l).powi(2);

    let form = HullForm {
        c_b,
        d_over_l: d / l,
        b_over_l: b / l,
        d_over_b: d / b,
        trim_prime: (d_aft - d_fore) / d,
        m_prime: mass_kg / (half_rho_l_d * l),
        m_y_prime: m_y / (half_rho_l_d * l),
    };
    let (derivatives, derivative_info) = derivatives(&f, &form, at)?;

    let (resistance, s_area) = resistance(&f, l, d, volume, at)?;

    let propeller = propeller(&f, c_b, at)?;
    let torque_factor = f.propeller.torque_factor.map(|v| at.positive("propeller.torque_factor", v)).transpose()?;
    let engine = engine(&f, at)?;
    if engine.is_some() && !propeller.open_water.has_torque() {
        return Err(at.at("propeller.open_water", "an engine load limit needs K_Q: give kq_coeffs or table.kq"));
    }
    let rudder = rudder(&f, c_b, b / l, &propeller, at)?;
    let fin = fin(&f, at)?;

    let (roll, kg_m, gm_m) = roll(&f, mass_kg, b, d, at)?;

    let windage = windage(&f, at)?;
    let effects = effects(&f, windage.is_some(), roll.is_some(), engine.is_some(), at)?;

    let a = &f.approach;
    let speed_mps = kn_to_mps(at.positive("approach.speed_kn", a.speed_kn)?);
    let rps = a.rpm.map(|v| at.positive("approach.rpm", v).map(rpm_to_rps)).transpose()?;
    let solve = match (a.solve, rps) {
        (Some(ApproachSolve::ThrustFactor | ApproachSolve::None), None) => {
            return Err(at.at("approach.solve", "needs approach.rpm, the propeller speed at the approach speed"));
        }
        (Some(sv), _) => sv,
        (None, Some(_)) => ApproachSolve::ThrustFactor,
        (None, None) => ApproachSolve::Rpm,
    };
    let thrust_factor = a.thrust_factor.map(|v| at.positive("approach.thrust_factor", v)).transpose()?;
    let n = &f.numerics;
    let dt_s = n.dt_s.map(|v| at.positive("numerics.dt_s", v)).transpose()?;
    let control_dt_s = n.control_dt_s.map(|v| at.positive("numerics.control_dt_s", v)).transpose()?;
    if let (Some(dt), Some(cdt)) = (dt_s, control_dt_s)
        && cdt < dt * (1.0 - 1e-9)
    {
        return Err(
            at.at("numerics.control_dt_s", format!("control step {cdt} s is shorter than the integration step {dt} s"))
        );
    }

    Ok(Ship {
        name: f.ship.name.clone(),
        condition: f.ship.condition.clone(),
        form: f.ship.form,
        scale,
        rho,
        l,
        b,
        d,
        d_fore,
        d_aft,
        loa: h.loa_m,
        depth: h.depth_m,
        volume_m3: volume,
        mass_kg,
        c_b,
        x_g,
        m_x,
        m_y,
        i_zz,
        j_z,
        derivatives,
        derivative_info,
        resistance,
        wetted_surface_m2: f.resistance.r0_prime.is_none().then_some(s_area),
        propeller,
        torque_factor,
        engine,
        rudder,
        fin,
        roll,
        kg_m,
        gm_m,
        windage,
        effects,
        approach: ApproachSpec { speed_mps, rps, solve },
        thrust_factor,
        dt_s,
        control_dt_s,
        file: f,
    })
}

/// The straight-ahead resistance (X'_0 of MODEL.md §7, R'_0 of §9): a constant C_T on the
/// wetted surface (given, or estimated as 1.7 L d + ∇/d), a table of C_T over speed, or R'_0.
/// Also returns the wetted surface \[m²\].
fn resistance(f: &ShipFile, l: f64, d: f64, volume: f64, at: &Locator) -> Result<(Resistance, f64), ShipError> {
    let r = &f.resistance;
    let wetted = r.wetted_surface_m2.map(|sv| at.positive("resistance.wetted_surface_m2", sv)).transpose()?;
    let s_area = wetted.unwrap_or(1.7 * l * d + volume / d);
    let resistance = match (r.c_t, &r.c_t_table, r.r0_prime) {
        (Some(ct), None, None) => Resistance::Constant(at.positive("resistance.c_t", ct)? * s_area / (l * d)),
        (None, Some(t), None) => {
            if t.speed_kn.is_empty() || t.speed_kn.len() != t.c_t.len() {
                return Err(at.at("resistance.c_t_table", "speed_kn and c_t must be non-empty and of equal length"));
            }
            if t.speed_kn.windows(2).any(|w| w[1] <= w[0]) {
                return Err(at.at("resistance.c_t_table", "speed_kn must increase"));
            }
            for &c in &t.c_t {
                at.positive("resistance.c_t_table", c)?;
            }
            Resistance::Table {
                speed_mps: t.speed_kn.iter().map(|&k| kn_to_mps(k)).collect(),
                c_t: t.c_t.clone(),
                s_over_ld: s_area / (l * d),
            }
        }
        (None, None, Some(r0)) => Resistance::Constant(at.positive("resistance.r0_prime", r0)?),
        _ => return Err(at.at("resistance", "give exactly one of c_t, c_t_table and r0_prime")),
    };
    Ok((resistance, s_area))
}

/// The engine and its load limit (MODEL.md §5.3), if the ship file gives one.
fn engine(f: &ShipFile, at: &Locator) -> Result<Option<Engine>, ShipError> {
    Ok(match &f.engine {
        None => None,
        Some(e) => {
            if let Some(points) = &e.load_limit
                && (points.len() < 2
                    || points.windows(2).any(|w| w[1][0] <= w[0][0])
                    || points.iter().any(|p| !(p[1] > 0.0 && p[0] > 0.0)))
            {
                return Err(
                    at.at("engine.load_limit", "needs at least two [ν, P/P_MCR] points with ν increasing and P > 0")
                );
            }
            Some(Engine {
                mcr_w: at.positive("engine.mcr_kw", e.mcr_kw)? * 1000.0,
                mcr_rps: rpm_to_rps(at.positive("engine.mcr_rpm", e.mcr_rpm)?),
                load_limit: e.load_limit.clone(),
                governor_time_s: at.positive("engine.governor_time_s", e.governor_time_s)?,
                max_rate_rps2: rpm_to_rps(at.positive("engine.max_rate_rpmps", e.max_rate_rpmps)?),
            })
        }
    })
}

/// The optional fixed fin (MODEL.md §6a).
fn fin(f: &ShipFile, at: &Locator) -> Result<Option<Fin>, ShipError> {
    Ok(match &f.fin {
        None => None,
        Some(fin) => {
            let area = at.positive("fin.area_m2", fin.area_m2)?;
            let span = at.positive("fin.span_m", fin.span_m)?;
            Some(Fin {
                area_m2: area,
                x_prime: at.in_range("fin.x_prime", fin.x_prime, -0.6, 0.6)?,
                aspect_ratio: 2.0 * span * span / area,
                efficiency: at.in_range("fin.efficiency", fin.efficiency, 0.1, 1.0)?,
                friction_sides: at.in_range("fin.friction_sides", fin.friction_sides, 1.0, 2.0)?,
            })
        }
    })
}

/// The roll model (MODEL.md §3–4: z_H, c_44, b_44 and the roll inertia), if the ship file gives
/// one, with KG and GM \[m\].
#[allow(clippy::type_complexity)]
fn roll(
    f: &ShipFile,
    mass_kg: f64,
    b: f64,
    d: f64,
    at: &Locator,
) -> Result<(Option<Roll>, Option<f64>, Option<f64>), ShipError> {
    Ok(match &f.roll {
        None => (None, None, None),
        Some(rs) => {
            let kg = at.positive("roll.kg_m", rs.kg_m)?;
            // An error, not a warning: G of a ship lies inside its hull, below the weather deck
            // (the Aida class: KG 14.2–14.8 m on a 34.5 m depth, DATA.md §1). KG 140 m on that
            // depth was accepted and heeled the Otello 31° in a turn (z_H = KG − d/2, MODEL.md §3).
            if let Some(depth) = f.hull.depth_m
                && kg >= depth
            {
                return Err(at.at(
                    "roll.kg_m",
                    format!(
                        "KG = {kg} m puts G at or above the weather deck (hull.depth_m = {depth} m): a ship's centre of gravity lies inside its hull"
                    ),
                ));
            }
            if !(rs.gm_m.is_finite() && rs.gm_m > 0.0) {
                return Err(at.at(
                    "roll.gm_m",
                    format!("GM must be positive (an unstable ship cannot be simulated upright), got {}", rs.gm_m),
                ));
            }
            let c44 = mass_kg * G_MPS2 * rs.gm_m;
            let k_xx = at.in_range("roll.k_xx", rs.k_xx, 0.2, 0.6)?;
            let i44 = mass_kg * (k_xx * b).powi(2);
            let inertia = match rs.period_s {
                Some(t) => c44 * (at.positive("roll.period_s", t)? / (2.0 * std::f64::consts::PI)).powi(2),
                None => i44 * (1.0 + at.in_range("roll.a44_ratio", rs.a44_ratio, 0.0, 2.0)?),
            };
            let zeta = at.in_range("roll.damping_ratio", rs.damping_ratio, 0.0, 1.0)?;
            let capsize = at.in_range("roll.capsize_deg", rs.capsize_deg, 1.0, 90.0)?;
            let roll = Roll {
                z_h_m: kg - d / 2.0,
                c44,
                b44: 2.0 * zeta * (c44 * inertia).sqrt(),
                inertia,
                capsize_rad: rad(capsize),
            };
            (Some(roll), Some(kg), Some(rs.gm_m))
        }
    })
}

/// The windage the wind effect acts on (MODEL.md §10), if the ship file gives it.
fn windage(f: &ShipFile, at: &Locator) -> Result<Option<Windage>, ShipError> {
    Ok(match &f.windage {
        None => None,
        Some(w) => Some(Windage {
            lateral_area_m2: at.positive("windage.lateral_area_m2", w.lateral_area_m2)?,
            frontal_area_m2: at.positive("windage.frontal_area_m2", w.frontal_area_m2)?,
            centroid_x_m: w.centroid_x_m,
            centroid_height_m: {
                if !(w.centroid_height_m >= 0.0) {
                    return Err(at.at(
                        "windage.centroid_height_m",
                        "the centroid of the lateral area lies above the waterline: must not be negative",
                    ));
                }
                w.centroid_height_m
            },
            loa_m: f.hull.loa_m.ok_or_else(|| at.at("hull.loa_m", "the wind model needs the length over all"))?,
            c_dt: at.positive("windage.c_dt", w.c_dt)?,
            c_dl_af_bow: at.positive("windage.c_dl_af_bow", w.c_dl_af_bow)?,
            c_dl_af_stern: at.positive("windage.c_dl_af_stern", w.c_dl_af_stern)?,
            delta_b: at.in_range("windage.delta_b", w.delta_b, 0.0, 1.0)?,
            kappa: at.positive("windage.kappa", w.kappa)?,
        }),
    })
}

fn derivatives(
    f: &ShipFile,
    form: &HullForm,
    at: &Locator,
) -> Result<(HullDerivatives, Vec<DerivativeInfo>), ShipError> {
    let ds = &f.hull.derivatives;
    let cs = &f.hull.corrections;
    let specs = [
        ds.x_vv, ds.x_vr, ds.x_rr, ds.x_vvvv, ds.y_v, ds.y_r, ds.y_vvv, ds.y_vvr, ds.y_vrr, ds.y_rrr, ds.n_v, ds.n_r,
        ds.n_vvv, ds.n_vvr, ds.n_vrr, ds.n_rrr,
    ];
    let corrections = [
        cs.x_vv, cs.x_vr, cs.x_rr, cs.x_vvvv, cs.y_v, cs.y_r, cs.y_vvv, cs.y_vvr, cs.y_vrr, cs.y_rrr, cs.n_v, cs.n_r,
        cs.n_vvv, cs.n_vvr, cs.n_vrr, cs.n_rrr,
    ];
    let default = ds.source.unwrap_or(DerivativeSource::Explicit);
    let mut values = [0.0; 16];
    let mut info = Vec::with_capacity(16);
    for (i, name) in DERIVATIVE_NAMES.iter().enumerate() {
        let field = format!("hull.derivatives.{name}");
        let spec = specs[i].unwrap_or(DerivativeSpec::Source(default));
        let (source, estimate): (&'static str, f64) = match spec {
            DerivativeSpec::Value(v) => {
                if !v.is_finite() {
                    return Err(at.at(&field, "must be a finite number"));
                }
                ("explicit", v)
            }
            DerivativeSpec::Source(DerivativeSource::Explicit) => {
                return Err(at.at(
                    &field,
                    "missing: give a value, or a source (\"lee\", \"kijima\") here or in hull.derivatives.source",
                ));
            }
            DerivativeSpec::Source(src) if f.ship.form == Formulation::Mmg => {
                return Err(at.at(&field, format!("the MMG form needs explicit pure derivatives; the {src:?} estimate is of the thesis form (MODEL.md §9)")));
            }
            DerivativeSpec::Source(DerivativeSource::Lee) => {
                let ratio = ds.x_vr_over_my.unwrap_or(-0.40);
                match lee_estimate(name, form, ds.stern_shape_sr, ratio) {
                    Some(v) if matches!(*name, "x_vv" | "x_rr" | "x_vvvv") => ("zero (thesis eq. 12)", v),
                    Some(v) => ("lee", v),
                    None => {
                        return Err(at.at(&field, format!("Lee et al. 2003 give no recoverable formula for {name} (MODEL.md §7): use \"kijima\" or a value")));
                    }
                }
            }
            DerivativeSpec::Source(DerivativeSource::Kijima) => match kijima_estimate(name, form) {
                Some(v) => ("kijima", v),
                None => {
                    return Err(at.at(&field, format!("Kijima et al. 1990 give {name} only in β|β| form, which must not be mapped onto the cubic terms (MODEL.md §7)")));
                }
            },
        };
        let correction = corrections[i].unwrap_or(1.0);
        if !correction.is_finite() || correction.abs() > 10.0 {
            return Err(at.at(
                &format!("hull.corrections.{name}"),
                format!("a correction factor must be finite and within ±10, got {correction}"),
            ));
        }
        values[i] = estimate * correction;
        info.push(DerivativeInfo { name, source, estimate, correction, value: values[i] });
    }
    Ok((HullDerivatives::from_array(values), info))
}

fn propeller(f: &ShipFile, c_b: f64, at: &Locator) -> Result<Propeller, ShipError> {
    let p = &f.propeller;
    let dia = p.diameter_m;
    if !(dia.is_finite() && dia > 0.0) {
        return Err(at.at("propeller.diameter_m", format!("must be a positive number, got {dia}")));
    }
    if !(p.pitch_ratio.is_finite() && p.pitch_ratio > 0.0) {
        return Err(at.at("propeller.pitch_ratio", format!("must be a positive number, got {}", p.pitch_ratio)));
    }
    // An error, not a warning: the propeller turns above the keel, so one larger than the draft at
    // the stern stands out of the water, and the open-water curves of MODEL.md §5.2 (and the
    // wake, §5.1) are of a propeller wholly under water — the model has no emergence or
    // ventilation. The ships of DATA.md have D/d_a = 0.42 (Esso Osaka) to 0.80 (Aida ballast).
    let d_aft = f.hull.draft_aft_m;
    if dia > d_aft {
        return Err(at.at(
            "propeller.diameter_m",
            format!(
                "a propeller of D = {dia} m is larger than the draft at the stern (hull.draft_aft_m = {d_aft} m): it would stand out of the water, and the model's open-water curves are of a submerged propeller"
            ),
        ));
    }
    let open_water = match p.open_water {
        OpenWaterKind::BSeries => {
            let z = p.blades.ok_or_else(|| at.at("propeller.blades", "the B-series needs the number of blades"))?;
            let ae = p
                .area_ratio
                .ok_or_else(|| at.at("propeller.area_ratio", "the B-series needs the blade area ratio A_E/A_0"))?;
            if !(2..=7).contains(&z) {
                return Err(at.at("propeller.blades", format!("the B-series is valid for 2 to 7 blades, got {z}")));
            }
            if !(0.30..=1.05).contains(&ae) {
                return Err(
                    at.at("propeller.area_ratio", format!("the B-series is valid for 0.30 ≤ A_E/A_0 ≤ 1.05, got {ae}"))
                );
            }
            if !(0.5..=1.4).contains(&p.pitch_ratio) {
                return Err(at.at(
                    "propeller.pitch_ratio",
                    format!("the B-series is valid for 0.5 ≤ P/D ≤ 1.4, got {}", p.pitch_ratio),
                ));
            }
            OpenWater::b_series(z as f64, p.pitch_ratio, ae)
        }
        OpenWaterKind::Quadratic => {
            let kt = p
                .kt_coeffs
                .ok_or_else(|| at.at("propeller.kt_coeffs", "a quadratic curve needs kt_coeffs = [k0, k1, k2]"))?;
            if !(kt[0] > 0.0) {
                return Err(at.at("propeller.kt_coeffs", format!("K_T(0) = k0 must be positive, got {}", kt[0])));
            }
            if let Some(problem) = quadratic_kt_problem(kt) {
                return Err(at.at("propeller.kt_coeffs", problem));
            }
            OpenWater::quadratic(kt, p.kq_coeffs)
        }
        OpenWaterKind::Table => {
            let t = p
                .table
                .as_ref()
                .ok_or_else(|| at.at("propeller.table", "a tabulated curve needs table = { j = [...], kt = [...] }"))?;
            if t.j.len() < 2 || t.j.len() != t.kt.len() || t.kq.as_ref().is_some_and(|q| q.len() != t.j.len()) {
                return Err(at.at("propeller.table", "j, kt (and kq) must have equal lengths of at least 2"));
            }
            if t.j.windows(2).any(|w| w[1] <= w[0]) {
                return Err(at.at("propeller.table", "j must increase"));
            }
            if !(t.kt[0] > 0.0) {
                return Err(at.at(
                    "propeller.table",
                    format!("K_T at the first J ({}) must be positive, got {}", t.j[0], t.kt[0]),
                ));
            }
            // K_T falls with J while the propeller gives thrust (the approach's root finder and
            // the governor rely on it, MODEL.md §8).
            if let Some(i) = (1..t.kt.len()).find(|&i| t.kt[i - 1] > 0.0 && t.kt[i] >= t.kt[i - 1]) {
                return Err(at.at(
                    "propeller.table",
                    format!(
                        "K_T must fall with J while it is positive (a propeller gives less thrust the faster it advances): it rises from {} at J = {} to {} at J = {}",
                        t.kt[i - 1],
                        t.j[i - 1],
                        t.kt[i],
                        t.j[i]
                    ),
                ));
            }
            OpenWater::table(t.j.clone(), t.kt.clone(), t.kq.clone())
        }
    };
    let w_p0 = p.wake_fraction.unwrap_or(0.5 * c_b - 0.05);
    if !(0.0..0.8).contains(&w_p0) {
        return Err(at.at("propeller.wake_fraction", format!("w_P0 must lie in [0, 0.8), got {w_p0}")));
    }
    let t_p0 = p.thrust_deduction.unwrap_or(0.6 * w_p0);
    if !(0.0..0.6).contains(&t_p0) {
        return Err(at.at("propeller.thrust_deduction", format!("t_P0 must lie in [0, 0.6), got {t_p0}")));
    }
    if !(p.wake_decay >= 0.0) {
        return Err(at.at("propeller.wake_decay", format!("must not be negative, got {}", p.wake_decay)));
    }
    if !(p.x_p_prime >= -0.6 && p.x_p_prime <= 0.0) {
        return Err(at.at(
            "propeller.x_p_prime",
            format!("the propeller lies aft: x'_P must lie in [-0.6, 0], got {}", p.x_p_prime),
        ));
    }
    let wake = match &p.mmg_wake {
        Some(m) => {
            check_mmg_wake(m, w_p0, p.x_p_prime, at)?;
            WakeModel::Mmg { c1: m.c1, c2_plus: m.c2_plus, c2_minus: m.c2_minus }
        }
        None => WakeModel::Thesis { decay: p.wake_decay },
    };
    Ok(Propeller {
        diameter_m: dia,
        pitch_m: p.pitch_ratio * dia,
        open_water,
        w_p0,
        t_p0,
        x_p_prime: p.x_p_prime,
        wake,
    })
}

/// Why a quadratic K_T = k0 + k1 J + k2 J² (k0 > 0) is not a propeller's, if it is not: K_T must
/// fall with J from J = 0 until it crosses zero (thrust falls as the propeller advances faster;
/// the approach's root finder, MODEL.md §8, takes X to rise with n). The slope k1 + 2 k2 J is
/// linear, so k1 ≤ 0 and a crossing that is not a touch suffice.
fn quadratic_kt_problem([k0, k1, k2]: [f64; 3]) -> Option<String> {
    let curve = format!("K_T = {k0} + ({k1}) J + ({k2}) J²");
    if k1 > 0.0 {
        return Some(format!(
            "{curve} rises with J at J = 0 (dK_T/dJ = k1 = {k1}): a propeller's thrust falls the faster it advances, so K_T must fall with J up to its zero-thrust J"
        ));
    }
    // The smallest positive root, and the slope there (−√disc at a crossing from above).
    let crosses = if k2 == 0.0 { k1 < 0.0 } else { k1 * k1 - 4.0 * k2 * k0 > 0.0 && (k2 < 0.0 || k1 < 0.0) };
    if !crosses {
        return Some(format!(
            "{curve} never falls to zero: a propeller gives no thrust beyond some advance ratio, so K_T must fall with J to a zero-thrust J"
        ));
    }
    None
}

/// Working range in which the MMG wake must give a wake fraction in [0, 1): drifts up to 45° (the
/// hull model's range, MODEL.md §12) and yaw rates up to r' = 1 (a turning radius of one L, tighter
/// than any ship of DATA.md turns), so |β_P| = |β − x'_P r'| ≤ 45° + |x'_P|.
pub const MMG_WAKE_CHECK_DRIFT_DEG: f64 = 45.0;
pub const MMG_WAKE_CHECK_R_PRIME: f64 = 1.0;

/// The MMG wake 1 − w_P = (1 − w_P0)[1 + (1 − e^(−C_1|β_P|))(C_2 − 1)] (MODEL.md §9): C_1 ≥ 0 (the
/// bracket rises from 1 straight ahead towards C_2; a negative C_1 makes it grow without bound), and
/// w_P in [0, 1) over the working range — it is monotone in |β_P|, so its ends decide. w_P ≥ 1 is a
/// propeller with no or a reversed inflow, w_P < 0 one in water faster than the ship.
fn check_mmg_wake(m: &MmgWake, w_p0: f64, x_p_prime: f64, at: &Locator) -> Result<(), ShipError> {
    if !(m.c1 >= 0.0) {
        return Err(at.at(
            "propeller.mmg_wake.c1",
            format!(
                "C_1 must not be negative (1 − e^(−C_1|β_P|) rises from 0 straight ahead to 1 at large inflow angles), got {}",
                m.c1
            ),
        ));
    }
    let beta_p = rad(MMG_WAKE_CHECK_DRIFT_DEG) + x_p_prime.abs() * MMG_WAKE_CHECK_R_PRIME;
    let a = 1.0 - (-m.c1 * beta_p).exp();
    for (field, c2) in [("propeller.mmg_wake.c2_plus", m.c2_plus), ("propeller.mmg_wake.c2_minus", m.c2_minus)] {
        let w_p = 1.0 - (1.0 - w_p0) * (1.0 + a * (c2 - 1.0));
        if !(0.0..1.0).contains(&w_p) {
            // 0 ≤ w_P < 1 ⇔ 1 − 1/a < C_2 ≤ 1 + (1/(1 − w_P0) − 1)/a (a > 0 here: at a = 0 w_P = w_P0).
            let (lo, hi) = (1.0 - 1.0 / a, 1.0 + (1.0 / (1.0 - w_p0) - 1.0) / a);
            return Err(at.at(
                field,
                format!(
                    "C_2 = {c2} gives a wake fraction w_P = {w_p:.3} at |β_P| = {:.0}° (drift {MMG_WAKE_CHECK_DRIFT_DEG}°, r' = {MMG_WAKE_CHECK_R_PRIME}), outside [0, 1): with w_P0 = {w_p0} and C_1 = {} it must lie in ({lo:.3}, {hi:.3}]",
                    beta_p.to_degrees(),
                    m.c1
                ),
            ));
        }
    }
    Ok(())
}

fn rudder(f: &ShipFile, c_b: f64, b_over_l: f64, prop: &Propeller, at: &Locator) -> Result<Rudder, ShipError> {
    let r = &f.rudder;
    let area = r.area_m2;
    if !(area.is_finite() && area > 0.0) {
        return Err(at.at("rudder.area_m2", format!("must be a positive number, got {area}")));
    }
    if !(r.height_m.is_finite() && r.height_m > 0.0) {
        return Err(at.at("rudder.height_m", format!("must be a positive number, got {}", r.height_m)));
    }
    if !(r.max_deg > 0.0 && r.max_deg <= 90.0) {
        return Err(at.at("rudder.max_deg", format!("must lie in (0, 90], got {}", r.max_deg)));
    }
    if !(r.rate_degps > 0.0 && r.rate_degps.is_finite()) {
        return Err(at.at("rudder.rate_degps", format!("must be a positive number, got {}", r.rate_degps)));
    }
    if !(r.time_constant_s >= 0.0) {
        return Err(at.at("rudder.time_constant_s", "must be zero or positive"));
    }
    for (field, v, lo, hi) in [
        ("rudder.cl_scale", r.cl_scale, 0.1, 5.0),
        ("rudder.c_r_asymmetry", r.c_r_asymmetry, 0.0, 0.5),
        ("rudder.k_x", r.k_x, 0.0, 2.0),
        ("rudder.x_r_prime", r.x_r_prime, -0.6, 0.0),
    ] {
        if !(v >= lo && v <= hi) {
            return Err(at.at(field, format!("must lie in [{lo}, {hi}], got {v}")));
        }
    }
    for (field, v, lo, hi) in [
        ("rudder.a_h", r.a_h, 0.0, 2.0),
        ("rudder.x_h_prime", r.x_h_prime, -3.0, 0.0),
        ("rudder.t_r", r.t_r, 0.0, 0.99),
        ("rudder.gamma", r.gamma, 0.0, 1.5),
    ] {
        if let Some(v) = v
            && !(v >= lo && v <= hi)
        {
            return Err(at.at(field, format!("must lie in [{lo}, {hi}], got {v}")));
        }
    }
    let x = c_b * b_over_l;
    let model = match r.kind {
        RudderKind::Conventional => {
            let lambda = r.height_m * r.height_m / area;
            RudderModel::Fujii { slope: 6.13 * lambda / (lambda + 2.25) }
        }
        RudderKind::Flap => {
            let (alpha, c_l, c_d) = match &r.lift_table {
                Some(t) => (t.alpha_deg.clone(), t.c_l.clone(), t.c_d.clone()),
                // DATA.md §6 default (assumption): 1.65 × Fujii slope to the stall.
                None => (
                    (0..10).map(|i| (5 * i) as f64).collect(),
                    vec![0.0, 0.33, 0.66, 0.97, 1.26, 1.52, 1.74, 1.90, 1.95, 1.75],
                    vec![0.012, 0.03, 0.08, 0.16, 0.27, 0.41, 0.57, 0.75, 0.95, 1.15],
                ),
            };
            if alpha.is_empty() {
                return Err(at.at("rudder.lift_table", "is empty: give alpha_deg, c_l and c_d from 0° past the stall"));
            }
            if alpha.len() != c_l.len() || alpha.len() != c_d.len() {
                return Err(at.at(
                    "rudder.lift_table",
                    format!(
                        "alpha_deg, c_l and c_d must have equal lengths ({}, {}, {})",
                        alpha.len(),
                        c_l.len(),
                        c_d.len()
                    ),
                ));
            }
            if c_l.iter().chain(&c_d).any(|v| *v < 0.0) {
                return Err(at.at(
                    "rudder.lift_table",
                    "c_l and c_d must not be negative for α ≥ 0 (the table is mirrored for negative angles)",
                ));
            }
            if alpha[0] != 0.0 || alpha.windows(2).any(|w| w[1] <= w[0]) {
                return Err(at.at(
                    "rudder.lift_table",
                    "alpha_deg must start at 0 and increase (the table is mirrored for negative angles)",
                ));
            }
            if alpha.last().copied().unwrap_or(0.0) < r.max_deg {
                return Err(at.at(
                    "rudder.lift_table",
                    format!("alpha_deg must reach at least the maximum rudder angle {}°", r.max_deg),
                ));
            }
            let alpha_rad: Vec<f64> = alpha.iter().map(|a| rad(*a)).collect();
            RudderModel::Flap(FlapTable::new(&alpha_rad, &c_l, &c_d, r.cl_scale))
        }
        RudderKind::Mmg => {
            let m = r.mmg.as_ref().ok_or_else(|| at.at("rudder.mmg", "kind = \"mmg\" needs a [rudder.mmg] table (epsilon, kappa, l_r_prime, gamma_r_plus, gamma_r_minus, f_alpha)"))?;
            check_mmg_rudder(m, at)?;
            RudderModel::Mmg(MmgRudder {
                epsilon: m.epsilon,
                kappa: m.kappa,
                l_r_prime: m.l_r_prime,
                gamma_r_plus: m.gamma_r_plus,
                gamma_r_minus: m.gamma_r_minus,
                f_alpha: m.f_alpha,
            })
        }
    };
    if (r.kind == RudderKind::Mmg) != (f.ship.form == Formulation::Mmg) {
        return Err(at.at("rudder.kind", "the MMG rudder goes with form = \"mmg\", and only with it"));
    }
    let a_h = r.a_h.unwrap_or((2.2835 * c_b * c_b - 0.833 * c_b).min(0.82));
    let x_h_prime = r.x_h_prime.unwrap_or((9.72289 * c_b * c_b - 8.243538 * c_b - 0.00498539).min(-0.45));
    // (1 − w_R0)/(1 − w_P0) = −156.2 x² + 41.6 x − 1.76 (MODEL.md §6).
    let w_r0 = 1.0 - (1.0 - prop.w_p0) * (-156.2 * x * x + 41.6 * x - 1.76);
    let t_r = r.t_r.unwrap_or(1.0 - (0.28 * c_b + 0.55));
    Ok(Rudder {
        model,
        area_m2: area,
        height_m: r.height_m,
        eta: prop.diameter_m / r.height_m,
        max_rad: rad(r.max_deg),
        rate_radps: rad(r.rate_degps),
        time_constant_s: r.time_constant_s,
        a_h,
        x_h_prime,
        x_r_prime: r.x_r_prime,
        one_minus_t_r: 1.0 - t_r,
        gamma: r.gamma.unwrap_or(-22.2 * x * x + 0.02 * x + 0.68),
        k_x: r.k_x,
        w_r0,
        c_r_asymmetry: r.c_r_asymmetry,
    })
}

/// Largest f_α of the MMG rudder: Fujii's lift slope at infinite aspect ratio, 6.13, times the
/// 1.65 a flap rudder gains (DATA.md §6) — no rudder's normal-force slope is steeper.
pub const MAX_MMG_F_ALPHA: f64 = 6.13 * 1.65;
/// Largest ε = (1 − w_R)/(1 − w_P) of the MMG rudder (a choice: KVLCC2's is 1.09, DATA.md §3;
/// 3 would put the rudder in a flow three times the propeller's wake speed).
pub const MAX_MMG_EPSILON: f64 = 3.0;
/// Largest κ of the MMG rudder (as the thesis rudder's k_x: KVLCC2's is 0.50, DATA.md §3).
pub const MAX_MMG_KAPPA: f64 = 2.0;
/// Largest flow-straightening γ_R of the MMG rudder (as the thesis rudder's γ: KVLCC2's are
/// 0.395 and 0.640, DATA.md §3; above 1 the hull would turn the flow past the ship's own drift).
pub const MAX_MMG_GAMMA_R: f64 = 1.5;

/// The MMG rudder data of MODEL.md §9, F_N = ½ρ A_R U_R² f_α sin α_R,
/// u_R = ε u (1 − w_P) √(η {1 + κ(…)}² + 1 − η), v_R = U γ_R β_R, refused where impossible:
/// - f_α ≤ 0 is a rudder that gives no or a reversed normal force (f_α = 0 ran a 35° turn to the
///   backstop without turning); above [`MAX_MMG_F_ALPHA`] it is steeper than any rudder's slope;
/// - ε ≤ 0 is a rudder inflow u_R of zero or against the ship's motion;
/// - κ < 0 makes the propeller slow the rudder's inflow down instead of accelerating it;
/// - γ_R ≤ 0 turns the flow at the rudder away from the drift the hull imposes on it (KVLCC2's
///   0.395 / 0.640 straighten it, DATA.md §3);
/// - l'_R, the effective lever of the rudder's inflow angle β_R = β − l'_R r', lies aft of
///   midship, at most 2 L (KVLCC2 −0.710; twice the rudder's position x'_R = −0.5).
fn check_mmg_rudder(m: &super::file::MmgRudder, at: &Locator) -> Result<(), ShipError> {
    if !(m.f_alpha > 0.0 && m.f_alpha <= MAX_MMG_F_ALPHA) {
        return Err(at.at(
            "rudder.mmg.f_alpha",
            format!(
                "the rudder's lift slope f_α must lie in (0, {MAX_MMG_F_ALPHA:.2}] (f_α ≤ 0 gives no or a reversed rudder force; the upper bound is 1.65 × Fujii's 6.13), got {}",
                m.f_alpha
            ),
        ));
    }
    if !(m.epsilon > 0.0 && m.epsilon <= MAX_MMG_EPSILON) {
        return Err(at.at(
            "rudder.mmg.epsilon",
            format!(
                "ε = (1 − w_R)/(1 − w_P) must lie in (0, {MAX_MMG_EPSILON}] (ε ≤ 0 is no or a reversed inflow to the rudder), got {}",
                m.epsilon
            ),
        ));
    }
    if !(m.kappa >= 0.0 && m.kappa <= MAX_MMG_KAPPA) {
        return Err(at.at(
            "rudder.mmg.kappa",
            format!(
                "κ must lie in [0, {MAX_MMG_KAPPA}] (κ < 0 makes the propeller slow the rudder's inflow), got {}",
                m.kappa
            ),
        ));
    }
    for (field, v) in [("rudder.mmg.gamma_r_plus", m.gamma_r_plus), ("rudder.mmg.gamma_r_minus", m.gamma_r_minus)] {
        if !(v > 0.0 && v <= MAX_MMG_GAMMA_R) {
            return Err(at.at(
                field,
                format!(
                    "the flow-straightening coefficient γ_R must lie in (0, {MAX_MMG_GAMMA_R}] (γ_R ≤ 0 turns the rudder's inflow against the drift), got {v}"
                ),
            ));
        }
    }
    if !(m.l_r_prime >= -2.0 && m.l_r_prime <= 0.0) {
        return Err(at.at(
            "rudder.mmg.l_r_prime",
            format!("the rudder's effective lever l'_R lies aft: it must lie in [-2, 0], got {}", m.l_r_prime),
        ));
    }
    Ok(())
}

/// Largest |y_φ|, |n_φ| of the roll coupling [per rad] (a choice: 50 times the discovery
/// protocol's large size 0.02; the Otello's N'_r is about 0.05).
pub const MAX_ROLL_COUPLING_PER_RAD: f64 = 1.0;
/// Largest |n0| of the constant yaw moment N' (a choice: 25 times the protocol's large size
/// 0.002, about the whole yaw damping moment N'_r r' of a turn at r' = 1; 10³⁰ used to be
/// accepted and blew the run up in its first step).
pub const MAX_YAW_MOMENT_N0: f64 = 0.05;
/// Largest |n_p| of the test-only roll-rate yaw moment (a choice: 100 times the protocol's 0.1).
pub const MAX_TEST_ROLL_RATE_YAW: f64 = 10.0;

fn effects(
    f: &ShipFile,
    has_windage: bool,
    has_roll: bool,
    has_engine: bool,
    at: &Locator,
) -> Result<Effects, ShipError> {
    let e = &f.effects;
    let mut out = Effects::none();
    let coefficient = |field: &str, v: f64, limit: f64| -> Result<f64, ShipError> {
        if v.abs() <= limit {
            Ok(v)
        } else {
            Err(at.at(field, format!("a non-dimensional coefficient here must lie within ±{limit}, got {v}")))
        }
    };
    if let Some(w) = &e.wind {
        if !has_windage {
            return Err(at.at("effects.wind", "the wind effect needs the ship's [windage] data"));
        }
        if !(w.speed_mps >= 0.0 && w.speed_mps < 80.0) {
            return Err(at.at("effects.wind.speed_mps", format!("must lie in [0, 80) m/s, got {}", w.speed_mps)));
        }
        out.wind = Some(TrueWind::new(w.speed_mps, rad(w.from_deg)));
        out.active.push("wind");
    }
    if let Some(c) = &e.current {
        if !(c.speed_mps >= 0.0 && c.speed_mps < 5.0) {
            return Err(at.at("effects.current.speed_mps", format!("must lie in [0, 5) m/s, got {}", c.speed_mps)));
        }
        let to = rad(c.towards_deg);
        out.current_ne_mps = (c.speed_mps * to.cos(), c.speed_mps * to.sin());
        out.active.push("current");
    }
    if let Some(c) = &e.roll_coupling {
        if !has_roll {
            return Err(at.at("effects.roll_coupling", "needs the [roll] section (KG, GM)"));
        }
        let y_phi = coefficient("effects.roll_coupling.y_phi", c.y_phi, MAX_ROLL_COUPLING_PER_RAD)?;
        let n_phi = coefficient("effects.roll_coupling.n_phi", c.n_phi, MAX_ROLL_COUPLING_PER_RAD)?;
        out.roll_coupling = Some((y_phi, n_phi));
        out.active.push("roll_coupling");
    }
    let scale = |field: &str, v: f64| -> Result<f64, ShipError> {
        if v.is_finite() && v > 0.0 && v <= 10.0 {
            Ok(v)
        } else {
            Err(at.at(field, format!("a scale must lie in (0, 10], got {v}")))
        }
    };
    if let Some(s) = &e.rudder_lift {
        out.rudder_lift_scale = scale("effects.rudder_lift.scale", s.scale)?;
        out.active.push("rudder_lift");
    }
    if let Some(o) = &e.rudder_offset {
        if !(o.deg.abs() <= 10.0) {
            return Err(at.at("effects.rudder_offset.deg", format!("must lie within ±10°, got {}", o.deg)));
        }
        out.rudder_offset_rad = rad(o.deg);
        out.active.push("rudder_offset");
    }
    if let Some(s) = &e.steering_delay {
        if !(s.s >= 0.0 && s.s <= 60.0) {
            return Err(at.at("effects.steering_delay.s", format!("must lie in [0, 60] s, got {}", s.s)));
        }
        out.steering_delay_s = s.s;
        out.active.push("steering_delay");
    }
    if let Some(y) = &e.yaw_moment {
        out.yaw_moment_n0 = coefficient("effects.yaw_moment.n0", y.n0, MAX_YAW_MOMENT_N0)?;
        out.active.push("yaw_moment");
    }
    if let Some(s) = &e.roll_lever {
        out.roll_lever_scale = scale("effects.roll_lever.scale", s.scale)?;
        out.active.push("roll_lever");
    }
    if let Some(s) = &e.rudder_roll_lever {
        if !has_roll {
            return Err(at.at("effects.rudder_roll_lever", "needs the [roll] section"));
        }
        out.rudder_roll_lever_scale = scale("effects.rudder_roll_lever.scale", s.scale)?;
        out.active.push("rudder_roll_lever");
    }
    if let Some(s) = &e.roll_damping {
        out.roll_damping_scale = scale("effects.roll_damping.scale", s.scale)?;
        out.active.push("roll_damping");
    }
    if let Some(s) = &e.power_limit {
        if !has_engine {
            return Err(at.at("effects.power_limit", "needs the [engine] section"));
        }
        out.power_limit_scale = scale("effects.power_limit.scale", s.scale)?;
        out.active.push("power_limit");
    }
    if let Some(t) = &e.test_roll_rate_yaw {
        if !has_roll {
            return Err(at.at("effects.test_roll_rate_yaw", "needs the [roll] section"));
        }
        out.test_roll_rate_yaw_np = coefficient("effects.test_roll_rate_yaw.n_p", t.n_p, MAX_TEST_ROLL_RATE_YAW)?;
        out.active.push("test_roll_rate_yaw");
    }
    Ok(out)
}

#[cfg(test)]
mod tests {

    #[test]
    fn edited_ship_text_keeps_the_comments_and_sets_the_values() {
        let text = "# a ship\n[hull]\nlpp_m = 190.5   # L, [Z] Table 5\n\n[hull.corrections]\ny_vvv = -1.0   # the sign flip (MODEL.md §7)\n";
        let overrides = [
            ("hull.lpp_m".to_string(), "191".to_string()),
            ("hull.corrections.n_v".to_string(), "1.2".to_string()),
            ("effects.rudder_offset.deg".to_string(), "0.4".to_string()),
            ("ship.name".to_string(), "bare words are strings".to_string()),
        ];
        let out = edit_ship_text(text, &overrides).expect("edits");
        for kept in ["# a ship", "# L, [Z] Table 5", "# the sign flip (MODEL.md §7)", "[effects.rudder_offset]"] {
            assert!(out.contains(kept), "{kept} missing from:\n{out}");
        }
        assert!(!out.contains("[effects]\n"), "the intermediate table stays implicit:\n{out}");
        let t: toml::Table = toml::from_str(&out).expect("still TOML");
        assert_eq!(t["hull"]["lpp_m"].as_integer(), Some(191));
        assert_eq!(t["hull"]["corrections"]["n_v"].as_float(), Some(1.2));
        assert_eq!(t["hull"]["corrections"]["y_vvv"].as_float(), Some(-1.0));
        assert_eq!(t["effects"]["rudder_offset"]["deg"].as_float(), Some(0.4));
        assert_eq!(t["ship"]["name"].as_str(), Some("bare words are strings"));
        assert!(edit_ship_text(text, &[("hull.lpp_m.x".into(), "1".into())]).is_err(), "a value is not a table");
    }
    use super::*;

    #[test]
    fn find_key_locates_fields_under_headers() {
        let text = "[ship]\nname = \"x\"\n\n[hull]\nlpp_m = 1 # c\nbeam_m = 2\n[hull.corrections]\nn_v = 1.2\n";
        assert_eq!(find_key(text, "hull.beam_m"), Some((6, 1)));
        assert_eq!(find_key(text, "hull.corrections.n_v"), Some((8, 1)));
        assert_eq!(find_key(text, "hull"), Some((4, 1)));
        assert_eq!(find_key(text, "hull.corrections.y_v"), Some((7, 1)));
    }

    #[test]
    fn override_creates_tables_and_parses_values() {
        let mut t: toml::Table = toml::from_str("[a]\nb = 1\n").unwrap();
        apply_override(&mut t, "effects.wind.speed_mps", "7").unwrap();
        apply_override(&mut t, "a.name", "starboard").unwrap();
        assert_eq!(t["effects"]["wind"]["speed_mps"].as_integer(), Some(7));
        assert_eq!(t["a"]["name"].as_str(), Some("starboard"));
    }
}
