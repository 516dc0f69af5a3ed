//! Import of measured manoeuvres: a delimited text file read through a [`Format`] (the built-in
//! MARIN SIMMAN format, the generic CSV whose header names carry the units, or a format file in
//! TOML), validated and converted to SI channels ([`Measured`]).
//!
//! Nothing is silently dropped: every repair (a flipped sign, a rebuilt time column, skipped rows,
//! an unwrapped heading, a resampled rate, a moved position reference) is listed in
//! [`Measured::repairs`]. Bad input is an [`DataError`] that names the file, the line and the
//! column (channel) at fault.
//!
//! Every channel is checked for what a ship can do, beyond the record's own noise (estimated from
//! its second differences) and the resolution its numbers are printed with: positions may not
//! jump faster than 8 × the record's median speed (at least 10, at most 30 m/s), heel stays
//! within 90° and rolls below 30 °/s, the rudder moves below 30 °/s, the propeller speed stays
//! below 3 × its median (and the ship's approach rpm) without jumps, the yaw rate below
//! |r| L/U = 3. A yaw- or roll-rate column must agree in sign and size with the rate of change of
//! its angle, when the record turns enough to tell.
//!
//! The ship's length L (the smoothing width 0.1 L/U of velocities from positions, the measures
//! in L) comes from the ship, else the format's `lpp_m`, else the file: a MARIN title line or
//! the comment line `synth` writes ([`super::synth_header`]).
//!
//! Format file (TOML; see `formats/` for examples):
//!
//! ```toml
//! name = "my trial logger"
//! # base = "marin"         # start from a built-in format (`marin`, `csv`) and change only what follows
//! delimiter = ","            # ",", ";", "\t", "tab" or "whitespace"
//! skip_lines = 0             # lines before the header (or before the data without a header)
//! header = true              # the first line after them names the columns
//! comment = "#"              # lines starting with this are skipped
//! starts_at_order = false    # the record starts at the first rudder order (the execute)
//! lpp_m = 190.5              # ship length for measures in L (a ship file, if given, wins)
//! [time]
//! rebuild_dt_s = 0.1         # rebuild time from the row index (a rounded time column)
//! significant_digits = 3     # the recorded time's precision, checked against the rebuilt one
//! [antenna]                  # the position sensor, from midship: forward, to starboard [m]
//! x_m = 80.0
//! y_m = -2.0
//! [validation]
//! max_gap_s = 2.0            # default: 5 median steps
//! max_yaw_rate_degps = 20.0  # a heading jump beyond this rate is an error
//! max_rudder_deg = 35.0      # default: the ship's maximum, else 45°
//! [manoeuvre]                # optional; otherwise from the rudder (or the MARIN title line)
//! kind = "zigzag"            # or "turning"
//! rudder_deg = 10.0
//! heading_deg = 10.0
//! # Channels: time, x, y (or lat, lon), heading, roll, rudder, propeller — required — and
//! # rudder_order, sog, cog, vx, vy (north/east), u, v (surge/sway), yaw_rate, roll_rate,
//! # wind_speed, wind_direction.
//! [channels]                 # column by header name or 1-based index; unit (else from the name)
//! time = { column = "Time", unit = "s" }
//! lat = { column = "Lat", unit = "deg" }
//! lon = { column = "Lon", unit = "deg" }
//! heading = { column = "Gyro", unit = "deg", offset = -0.4 }
//! rudder = { column = "Rudder", unit = "deg", sign = -1 }   # value = sign × raw + offset
//! ```

use super::{ChannelInfo, Manoeuvre, Measured, Repair, Traces, quadratic_slope};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::f64::consts::{PI, TAU};
use std::fmt;
use std::path::Path;

// ---------------------------------------------------------------------------------------------
// Errors

/// A problem with measured data or a format, located in its file.
#[derive(Debug, Clone, PartialEq)]
pub struct DataError {
    /// File name as given.
    pub file: String,
    /// 1-based line of the file, when known.
    pub line: Option<usize>,
    /// The column (and channel) at fault, e.g. "`heading_deg` (heading)".
    pub column: Option<String>,
    pub message: String,
}

impl fmt::Display for DataError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self.line {
            Some(l) => write!(f, "{}:{}: ", self.file, l)?,
            None => write!(f, "{}: ", self.file)?,
        }
        if let Some(c) = &self.column {
            write!(f, "column {c}: ")?;
        }
        f.write_str(&self.message)
    }
}

impl std::error::Error for DataError {}

fn err(file: &str, line: Option<usize>, column: Option<String>, message: impl Into<String>) -> DataError {
    DataError { file: file.to_string(), line, column, message: message.into() }
}

// ---------------------------------------------------------------------------------------------
// Channels and units

/// A measured channel.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Channel {
    Time,
    X,
    Y,
    Lat,
    Lon,
    Heading,
    Roll,
    Rudder,
    Propeller,
    RudderOrder,
    Sog,
    Cog,
    Vx,
    Vy,
    U,
    V,
    YawRate,
    RollRate,
    WindSpeed,
    WindDirection,
}

/// What a unit measures.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Dimension {
    Time,
    Length,
    Angle,
    AngularRate,
    Speed,
    Rotation,
}

impl Dimension {
    fn describe(self) -> &'static str {
        match self {
            Dimension::Time => "a time unit (s, ms, min, h)",
            Dimension::Length => "a length unit (m, km, ft, nmi)",
            Dimension::Angle => "an angle unit (deg, rad)",
            Dimension::AngularRate => "an angular-rate unit (deg/s, rad/s, deg/min; degps, radps)",
            Dimension::Speed => "a speed unit (m/s, kn, km/h; mps)",
            Dimension::Rotation => "a propeller-speed unit (rpm, rps, rev/s, Hz)",
        }
    }
}

impl Channel {
    pub const ALL: [Channel; 20] = [
        Channel::Time,
        Channel::X,
        Channel::Y,
        Channel::Lat,
        Channel::Lon,
        Channel::Heading,
        Channel::Roll,
        Channel::Rudder,
        Channel::Propeller,
        Channel::RudderOrder,
        Channel::Sog,
        Channel::Cog,
        Channel::Vx,
        Channel::Vy,
        Channel::U,
        Channel::V,
        Channel::YawRate,
        Channel::RollRate,
        Channel::WindSpeed,
        Channel::WindDirection,
    ];

    /// The key of the channel in format files and `--map`.
    pub fn key(self) -> &'static str {
        match self {
            Channel::Time => "time",
            Channel::X => "x",
            Channel::Y => "y",
            Channel::Lat => "lat",
            Channel::Lon => "lon",
            Channel::Heading => "heading",
            Channel::Roll => "roll",
            Channel::Rudder => "rudder",
            Channel::Propeller => "propeller",
            Channel::RudderOrder => "rudder_order",
            Channel::Sog => "sog",
            Channel::Cog => "cog",
            Channel::Vx => "vx",
            Channel::Vy => "vy",
            Channel::U => "u",
            Channel::V => "v",
            Channel::YawRate => "yaw_rate",
            Channel::RollRate => "roll_rate",
            Channel::WindSpeed => "wind_speed",
            Channel::WindDirection => "wind_direction",
        }
    }

    pub fn from_key(key: &str) -> Option<Channel> {
        Channel::ALL.into_iter().find(|c| c.key() == key)
    }

    pub fn dimension(self) -> Dimension {
        match self {
            Channel::Time => Dimension::Time,
            Channel::X | Channel::Y => Dimension::Length,
            Channel::Lat
            | Channel::Lon
            | Channel::Heading
            | Channel::Roll
            | Channel::Rudder
            | Channel::RudderOrder
            | Channel::Cog
            | Channel::WindDirection => Dimension::Angle,
            Channel::Propeller => Dimension::Rotation,
            Channel::Sog | Channel::Vx | Channel::Vy | Channel::U | Channel::V | Channel::WindSpeed => Dimension::Speed,
            Channel::YawRate | Channel::RollRate => Dimension::AngularRate,
        }
    }

    /// Header-name stems that mean this channel (lower case, `_` for blanks).
    fn synonyms(self) -> &'static [&'static str] {
        match self {
            Channel::Time => &["t", "time"],
            Channel::X => &["x", "x0", "north"],
            Channel::Y => &["y", "y0", "east"],
            Channel::Lat => &["lat", "latitude"],
            Channel::Lon => &["lon", "long", "longitude"],
            Channel::Heading => &["heading", "psi", "hdg"],
            Channel::Roll => &["roll", "phi", "heel"],
            Channel::Rudder => &["rudder", "delta", "rudder_angle"],
            Channel::Propeller => &["propeller", "n", "prop", "shaft_speed", "propeller_speed"],
            Channel::RudderOrder => &["rudder_order", "delta_c", "rudder_command"],
            Channel::Sog => &["sog", "speed_over_ground"],
            Channel::Cog => &["cog", "course_over_ground"],
            Channel::Vx => &["vx", "x_dot", "v_north"],
            Channel::Vy => &["vy", "y_dot", "v_east"],
            Channel::U => &["u", "surge"],
            Channel::V => &["v", "sway"],
            Channel::YawRate => &["yaw_rate", "r", "rot", "rate_of_turn"],
            Channel::RollRate => &["roll_rate", "p"],
            Channel::WindSpeed => &["wind_speed"],
            Channel::WindDirection => &["wind_direction", "wind_dir"],
        }
    }
}

/// Factor to SI of `unit` for a quantity of dimension `dim`, and the unit's canonical spelling.
pub fn parse_unit(unit: &str, dim: Dimension) -> Result<(f64, &'static str), String> {
    let u = unit.trim().to_lowercase().replace('°', "deg").replace(' ', "");
    let deg = PI / 180.0;
    let known: &[(&[&str], f64, &'static str)] = match dim {
        Dimension::Time => &[
            (&["s", "sec", "secs"], 1.0, "s"),
            (&["ms"], 1e-3, "ms"),
            (&["min"], 60.0, "min"),
            (&["h", "hr"], 3600.0, "h"),
        ],
        Dimension::Length => {
            &[(&["m"], 1.0, "m"), (&["km"], 1e3, "km"), (&["ft"], 0.3048, "ft"), (&["nmi", "nm"], 1852.0, "nmi")]
        }
        Dimension::Angle => &[(&["deg", "degree", "degrees"], deg, "deg"), (&["rad", "radian", "radians"], 1.0, "rad")],
        Dimension::AngularRate => &[
            (&["deg/s", "degps", "degs-1"], deg, "deg/s"),
            (&["rad/s", "radps", "rads-1"], 1.0, "rad/s"),
            (&["deg/min", "degpmin"], deg / 60.0, "deg/min"),
        ],
        Dimension::Speed => &[
            (&["m/s", "mps", "ms-1"], 1.0, "m/s"),
            (&["kn", "kt", "kts", "knot", "knots"], crate::units::KNOT_MPS, "kn"),
            (&["km/h", "kmh", "kph"], 1.0 / 3.6, "km/h"),
        ],
        Dimension::Rotation => {
            &[(&["rpm", "1/min", "rev/min"], 1.0 / 60.0, "rpm"), (&["rps", "rev/s", "1/s", "hz"], 1.0, "rps")]
        }
    };
    known
        .iter()
        .find(|(names, _, _)| names.contains(&u.as_str()))
        .map(|&(_, f, c)| (f, c))
        .ok_or_else(|| format!("unit `{unit}` does not parse as {}", dim.describe()))
}

/// A header name split into the channel it names and the unit it carries:
/// `heading_deg`, `heading [deg]`, `heading (deg)`, `rpm`.
pub fn infer_channel(name: &str) -> Option<(Channel, Option<String>)> {
    let lower = name.trim().to_lowercase();
    let (stem, unit) = if let Some(open) = lower.find(['[', '(']) {
        let close = lower[open..].find([']', ')']).map_or(lower.len(), |c| open + c);
        (lower[..open].trim().to_string(), Some(lower[open + 1..close].trim().to_string()))
    } else {
        (lower.clone(), None)
    };
    let stem = stem.replace([' ', '-'], "_");
    let find = |s: &str| Channel::ALL.into_iter().find(|c| c.synonyms().contains(&s));
    match (stem.as_str(), unit) {
        ("rpm", None) => return Some((Channel::Propeller, Some("rpm".into()))),
        ("rps", None) => return Some((Channel::Propeller, Some("rps".into()))),
        (s, Some(u)) => return find(s).map(|c| (c, Some(u))),
        _ => {}
    }
    // `name_unit`: the longest known stem before an underscore.
    if let Some(c) = find(&stem) {
        return Some((c, None));
    }
    let mut best = None;
    for (i, _) in stem.match_indices('_') {
        if let Some(c) = find(&stem[..i]) {
            best = Some((c, Some(stem[i + 1..].to_string())));
        }
    }
    best
}

// ---------------------------------------------------------------------------------------------
// Formats

/// How a column is found: by its header name or its 1-based position.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(untagged)]
pub enum ColumnRef {
    Index(usize),
    Name(String),
}

impl fmt::Display for ColumnRef {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ColumnRef::Index(i) => write!(f, "{i}"),
            ColumnRef::Name(n) => write!(f, "`{n}`"),
        }
    }
}

/// One channel of a format: `value = sign × raw + offset` in `unit`, then SI.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ChannelSpec {
    pub column: ColumnRef,
    /// Unit of the column; absent: taken from the header name (`heading_deg`, `roll [deg]`).
    #[serde(default)]
    pub unit: Option<String>,
    #[serde(default = "one")]
    pub sign: f64,
    /// Offset in the column's unit, added after the sign.
    #[serde(default)]
    pub offset: f64,
}

fn one() -> f64 {
    1.0
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Delimiter {
    Comma,
    Semicolon,
    Tab,
    Whitespace,
}

impl Delimiter {
    fn parse(s: &str) -> Option<Delimiter> {
        match s {
            "," | "comma" => Some(Delimiter::Comma),
            ";" | "semicolon" => Some(Delimiter::Semicolon),
            "\t" | "tab" => Some(Delimiter::Tab),
            "whitespace" | " " => Some(Delimiter::Whitespace),
            _ => None,
        }
    }

    /// The delimiter as a message shows it.
    fn symbol(self) -> &'static str {
        match self {
            Delimiter::Comma => "`,`",
            Delimiter::Semicolon => "`;`",
            Delimiter::Tab => "tab",
            Delimiter::Whitespace => "whitespace",
        }
    }

    /// The delimiter of a header line read with `self`: a line without a comma that has
    /// semicolons, or tabs, is separated by them (a header always has several columns).
    fn detected(self, header: &str) -> Delimiter {
        match self {
            Delimiter::Comma if !header.contains(',') && header.contains(';') => Delimiter::Semicolon,
            Delimiter::Comma if !header.contains(',') && header.contains('\t') => Delimiter::Tab,
            d => d,
        }
    }

    fn split(self, line: &str) -> Vec<&str> {
        match self {
            Delimiter::Comma => line.split(',').map(str::trim).collect(),
            Delimiter::Semicolon => line.split(';').map(str::trim).collect(),
            Delimiter::Tab => line.split('\t').map(str::trim).collect(),
            Delimiter::Whitespace => line.split_whitespace().collect(),
        }
    }
}

/// A validated data format.
#[derive(Debug, Clone, Serialize)]
pub struct Format {
    pub name: String,
    /// The format file, if the format came from one.
    pub file: Option<String>,
    pub delimiter: Delimiter,
    pub skip_lines: usize,
    pub header: bool,
    pub comment: Option<String>,
    /// The record starts at the first rudder order (the execute), before the rudder moves.
    pub starts_at_order: bool,
    pub lpp_m: Option<f64>,
    pub manoeuvre: Option<Manoeuvre>,
    pub rebuild_dt_s: Option<f64>,
    pub time_significant_digits: Option<u32>,
    /// Position sensor from midship: forward, to starboard \[m\].
    pub antenna_m: Option<(f64, f64)>,
    pub max_gap_s: Option<f64>,
    pub max_yaw_rate_radps: f64,
    pub max_rudder_rad: Option<f64>,
    /// Channels not mapped are looked for among the header names.
    pub infer_from_header: bool,
    /// A header without a comma but with semicolons (or tabs) sets the delimiter (the built-in
    /// `csv`: spreadsheets in locales with a decimal comma separate fields by `;`).
    #[serde(skip)]
    pub detect_delimiter: bool,
    pub channels: BTreeMap<Channel, ChannelSpec>,
    /// Read the MARIN title line (line 2) for the manoeuvre and the ship.
    pub marin_title: bool,
    /// Flip of the rudder sign to explain in the repairs (the MARIN convention).
    pub rudder_flip_note: Option<String>,
    /// Known properties of the data (quantisation), reported with every import.
    pub notes: Vec<String>,
}

/// A heading changing faster than this between two rows is a jump, not a turn: 20 °/s is about
/// ten times the largest full-scale rate of turn and above the 7 m KVLCC2 model's (≈ 3 °/s).
const DEFAULT_MAX_YAW_RATE_DEGPS: f64 = 20.0;
/// Heading steps up to this size are never jumps (a quantised heading steps by its resolution:
/// 1° in the MARIN files above 100°).
const HEADING_JUMP_FLOOR_DEG: f64 = 2.0;
/// A gap is a time step longer than this many median steps (unless the format says otherwise).
const DEFAULT_GAP_STEPS: f64 = 5.0;
/// Rudder limit without a ship or a format limit: the hard-over angle of common high-lift rudders.
const DEFAULT_MAX_RUDDER_DEG: f64 = 45.0;
/// A measured rudder may exceed the ship's maximum by this much before it is implausible: the
/// accuracy of a rudder-angle indicator (assumption).
pub const RUDDER_LIMIT_TOLERANCE_DEG: f64 = 1.0;
/// Time steps scattering more than this fraction of the median step are resampled.
const IRREGULAR_STEP_FRACTION: f64 = 0.05;
/// MARIN SIMMAN 2008 sample interval (DATA.md §3).
pub const MARIN_DT_S: f64 = 0.13526;

/// The SIMMAN ships named in MARIN title lines: name, L_pp \[m\], δ_max \[deg\] (DATA.md §3).
const MARIN_SHIPS: [(&str, f64, f64); 1] = [("KVLCC2", 320.0, 35.0)];

impl Format {
    fn empty(name: &str) -> Format {
        Format {
            name: name.to_string(),
            file: None,
            delimiter: Delimiter::Comma,
            skip_lines: 0,
            header: true,
            comment: Some("#".into()),
            starts_at_order: false,
            lpp_m: None,
            manoeuvre: None,
            rebuild_dt_s: None,
            time_significant_digits: None,
            antenna_m: None,
            max_gap_s: None,
            max_yaw_rate_radps: DEFAULT_MAX_YAW_RATE_DEGPS.to_radians(),
            max_rudder_rad: None,
            infer_from_header: false,
            detect_delimiter: false,
            channels: BTreeMap::new(),
            marin_title: false,
            rudder_flip_note: None,
            notes: Vec::new(),
        }
    }

    /// The built-in formats: `marin` (SIMMAN free-running, DATA.md §3) and `csv` (comma separated,
    /// channels and units from the header names, as `helmsman run --out` writes records,
    /// [`crate::io::record_csv`]).
    pub fn builtin(name: &str) -> Option<Format> {
        match name {
            "marin" => Some(Format::marin()),
            "csv" => {
                let mut f = Format::empty("csv");
                f.infer_from_header = true;
                f.detect_delimiter = true;
                Some(f)
            }
            _ => None,
        }
    }

    /// The MARIN SIMMAN free-running format (DATA.md §3): three header lines, tab-separated
    /// full-scale values, three significant digits, δ > 0 to port.
    pub fn marin() -> Format {
        let mut f = Format::empty("marin");
        f.delimiter = Delimiter::Tab;
        f.skip_lines = 3;
        f.header = false;
        f.comment = None;
        f.starts_at_order = true;
        f.rebuild_dt_s = Some(MARIN_DT_S);
        f.time_significant_digits = Some(3);
        f.marin_title = true;
        let col = |i: usize, unit: &str, sign: f64| ChannelSpec {
            column: ColumnRef::Index(i),
            unit: Some(unit.into()),
            sign,
            offset: 0.0,
        };
        for (c, spec) in [
            (Channel::Time, col(1, "s", 1.0)),
            (Channel::X, col(2, "m", 1.0)),
            (Channel::Y, col(3, "m", 1.0)),
            (Channel::Roll, col(4, "deg", 1.0)),
            (Channel::Heading, col(5, "deg", 1.0)),
            (Channel::Vx, col(6, "m/s", 1.0)),
            (Channel::Vy, col(7, "m/s", 1.0)),
            (Channel::RollRate, col(8, "deg/s", 1.0)),
            (Channel::YawRate, col(9, "deg/s", 1.0)),
            (Channel::Rudder, col(10, "deg", -1.0)),
            (Channel::Propeller, col(11, "rpm", 1.0)),
        ] {
            f.channels.insert(c, spec);
        }
        f.rudder_flip_note = Some(
            "rudder sign flipped: in MARIN files δ > 0 turns the ship to port; in helmsman δ > 0 is starboard rudder (MODEL.md §1)"
                .into(),
        );
        f.notes = vec![
            "every value has three significant digits: the heading has 1° resolution where |ψ| ≥ 100° and 0.1° where |ψ| ≥ 10°, positions 10 m resolution beyond 1000 m; the yaw and roll rates are taken from their own columns, not differentiated".into(),
            "the position reference point is not documented; positions are used as recorded (DATA.md §3)".into(),
            "speed and drift are over ground (no current in a basin)".into(),
        ];
        f
    }

    /// The built-in `csv` as it is (no format file, no `--map`).
    fn is_plain_csv(&self) -> bool {
        self.detect_delimiter && self.file.is_none() && self.channels.is_empty()
    }

    /// `marin`, `csv`, or the path of a format file.
    pub fn resolve(spec: &str) -> Result<Format, DataError> {
        if let Some(f) = Format::builtin(spec) {
            return Ok(f);
        }
        let path = Path::new(spec);
        if !path.exists() {
            return Err(err(
                spec,
                None,
                None,
                "no such format: the built-in formats are `marin` and `csv`; anything else is a format file (TOML)",
            ));
        }
        Format::load(path)
    }

    /// A format file.
    pub fn load(path: &Path) -> Result<Format, DataError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path)
            .map_err(|e| err(&file, None, None, format!("cannot read the format file: {e}")))?;
        Format::from_toml(&file, &text)
    }

    /// Parses format-file text; `file` names it in errors.
    pub fn from_toml(file: &str, text: &str) -> Result<Format, DataError> {
        let raw: FormatFile = toml::from_str(text).map_err(|e| {
            let line = e.span().map(|s| text[..s.start.min(text.len())].matches('\n').count() + 1);
            err(file, line, None, format!("format file: {}", e.message().trim()))
        })?;
        let at = |needle: &str| line_of(text, needle, 0);
        // `base` starts from a built-in format, so that a file needs only what it changes (the
        // MARIN format with a position reference, say); without it, from the generic defaults.
        let mut f = match &raw.base {
            Some(b) => Format::builtin(b).ok_or_else(|| {
                err(file, at("base"), None, format!("base `{b}` is not a built-in format (`marin` or `csv`)"))
            })?,
            None => Format::empty(file),
        };
        match (&raw.name, &raw.base) {
            (Some(name), _) => f.name = name.clone(),
            (None, Some(b)) => f.name = format!("{b} as changed by {file}"),
            (None, None) => {}
        }
        f.file = Some(file.to_string());
        f.detect_delimiter = false;
        if let Some(d) = &raw.delimiter {
            f.delimiter = Delimiter::parse(d).ok_or_else(|| {
                err(
                    file,
                    at("delimiter"),
                    None,
                    format!("delimiter `{d}` is not one of \",\", \";\", \"\\t\" (or \"tab\"), \"whitespace\""),
                )
            })?;
        }
        f.skip_lines = raw.skip_lines.unwrap_or(f.skip_lines);
        if let Some(h) = raw.header {
            f.header = h;
            f.infer_from_header = h;
        } else if raw.base.is_none() {
            f.infer_from_header = f.header;
        }
        f.comment = raw.comment.filter(|c| !c.is_empty()).or(f.comment);
        f.starts_at_order = raw.starts_at_order.unwrap_or(f.starts_at_order);
        if let Some(l) = raw.lpp_m {
            if !(l.is_finite() && l > 0.0) {
                return Err(err(file, at("lpp_m"), None, format!("lpp_m must be a positive length in metres ({l})")));
            }
            f.lpp_m = Some(l);
        }
        if let Some(t) = raw.time {
            if let Some(dt) = t.rebuild_dt_s
                && !(dt.is_finite() && dt > 0.0)
            {
                return Err(err(
                    file,
                    at("rebuild_dt_s"),
                    None,
                    format!("time.rebuild_dt_s must be a positive step in seconds ({dt})"),
                ));
            }
            f.rebuild_dt_s = t.rebuild_dt_s.or(f.rebuild_dt_s);
            f.time_significant_digits = t.significant_digits.or(f.time_significant_digits);
        }
        if let Some(a) = raw.antenna {
            if !(a.x_m.is_finite() && a.y_m.is_finite()) {
                return Err(err(
                    file,
                    at("[antenna]"),
                    None,
                    "antenna.x_m and antenna.y_m must be finite lengths in metres",
                ));
            }
            f.antenna_m = Some((a.x_m, a.y_m));
        }
        if let Some(v) = raw.validation {
            let positive = |x: Option<f64>, key: &str| -> Result<Option<f64>, DataError> {
                match x {
                    Some(x) if !(x.is_finite() && x > 0.0) => {
                        Err(err(file, at(key), None, format!("validation.{key} must be positive ({x})")))
                    }
                    _ => Ok(x),
                }
            };
            f.max_gap_s = positive(v.max_gap_s, "max_gap_s")?;
            if let Some(r) = positive(v.max_yaw_rate_degps, "max_yaw_rate_degps")? {
                f.max_yaw_rate_radps = r.to_radians();
            }
            f.max_rudder_rad = positive(v.max_rudder_deg, "max_rudder_deg")?.map(f64::to_radians);
        }
        if let Some(m) = raw.manoeuvre {
            f.manoeuvre = Some(match m.kind.as_str() {
                "turning" => Manoeuvre::Turning { rudder_deg: m.rudder_deg },
                "zigzag" => {
                    Manoeuvre::Zigzag { rudder_deg: m.rudder_deg, heading_deg: m.heading_deg.unwrap_or(m.rudder_deg) }
                }
                other => {
                    return Err(err(
                        file,
                        at("kind"),
                        None,
                        format!("manoeuvre.kind `{other}` is not `turning` or `zigzag`"),
                    ));
                }
            });
        }
        for (key, spec) in raw.channels {
            let line = text
                .lines()
                .position(|l| {
                    let l = l.trim_start();
                    l == format!("[channels.{key}]")
                        || l.strip_prefix(key.as_str()).is_some_and(|r| r.trim_start().starts_with('='))
                })
                .map(|i| i + 1);
            let channel = Channel::from_key(&key).ok_or_else(|| {
                let keys: Vec<&str> = Channel::ALL.iter().map(|c| c.key()).collect();
                err(file, line, None, format!("channel `{key}` is not one of {}", keys.join(", ")))
            })?;
            check_spec(&spec, channel).map_err(|m| {
                let l = spec
                    .unit
                    .as_ref()
                    .and_then(|u| line_of(text, &format!("\"{u}\""), line.map_or(0, |l| l - 1)))
                    .or(line);
                err(file, l, None, format!("channel `{key}`: {m}"))
            })?;
            f.channels.insert(channel, spec);
        }
        Ok(f)
    }

    /// Adds or replaces channel mappings given as `CHANNEL=COLUMN[:UNIT[:SIGN[:OFFSET]]]`
    /// (`--map`); a numeric COLUMN is a 1-based position.
    pub fn apply_maps(&mut self, maps: &[String]) -> Result<(), DataError> {
        for m in maps {
            let bad = |msg: String| err("--map", None, None, format!("{m}: {msg}"));
            let (key, rest) =
                m.split_once('=').ok_or_else(|| bad("expected CHANNEL=COLUMN[:UNIT[:SIGN[:OFFSET]]]".into()))?;
            let channel =
                Channel::from_key(key.trim()).ok_or_else(|| bad(format!("`{}` is not a channel", key.trim())))?;
            let mut parts = rest.split(':');
            let column = parts.next().unwrap_or("").trim();
            if column.is_empty() {
                return Err(bad("no column".into()));
            }
            let column =
                column.parse::<usize>().map(ColumnRef::Index).unwrap_or_else(|_| ColumnRef::Name(column.to_string()));
            let unit = parts.next().map(|u| u.trim().to_string()).filter(|u| !u.is_empty());
            let num = |p: Option<&str>, default: f64| -> Result<f64, DataError> {
                match p.map(str::trim).filter(|p| !p.is_empty()) {
                    None => Ok(default),
                    Some(p) => p.parse::<f64>().map_err(|_| bad(format!("`{p}` is not a number"))),
                }
            };
            let sign = num(parts.next(), 1.0)?;
            let offset = num(parts.next(), 0.0)?;
            let spec = ChannelSpec { column, unit, sign, offset };
            check_spec(&spec, channel).map_err(bad)?;
            self.channels.insert(channel, spec);
        }
        Ok(())
    }
}

fn check_spec(spec: &ChannelSpec, channel: Channel) -> Result<(), String> {
    if let ColumnRef::Index(0) = spec.column {
        return Err("column positions count from 1".into());
    }
    if !(spec.sign.is_finite() && spec.sign != 0.0) {
        return Err(format!("sign must be a non-zero number ({})", spec.sign));
    }
    if !spec.offset.is_finite() {
        return Err("offset must be finite".into());
    }
    if let Some(u) = &spec.unit {
        parse_unit(u, channel.dimension())?;
    }
    Ok(())
}

/// 1-based line of the first occurrence of `needle` at or after line index `from` (0-based).
fn line_of(text: &str, needle: &str, from: usize) -> Option<usize> {
    text.lines().enumerate().skip(from).find(|(_, l)| l.contains(needle)).map(|(i, _)| i + 1)
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct FormatFile {
    base: Option<String>,
    name: Option<String>,
    delimiter: Option<String>,
    skip_lines: Option<usize>,
    header: Option<bool>,
    comment: Option<String>,
    starts_at_order: Option<bool>,
    lpp_m: Option<f64>,
    time: Option<TimeSection>,
    antenna: Option<AntennaSection>,
    validation: Option<ValidationSection>,
    manoeuvre: Option<ManoeuvreSection>,
    #[serde(default)]
    channels: BTreeMap<String, ChannelSpec>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct TimeSection {
    rebuild_dt_s: Option<f64>,
    significant_digits: Option<u32>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct AntennaSection {
    x_m: f64,
    #[serde(default)]
    y_m: f64,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ValidationSection {
    max_gap_s: Option<f64>,
    max_yaw_rate_degps: Option<f64>,
    max_rudder_deg: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ManoeuvreSection {
    kind: String,
    rudder_deg: f64,
    heading_deg: Option<f64>,
}

// ---------------------------------------------------------------------------------------------
// Import

/// What the ship (when one is given) tells the import.
#[derive(Debug, Clone, Default)]
pub struct ShipLimits {
    pub name: Option<String>,
    pub lpp_m: Option<f64>,
    pub max_rudder_rad: Option<f64>,
    /// The ship's approach propeller speed [rev/s], the file's or, when the file solves it, the
    /// solved one: the record's propeller speed must stay within a multiple of it.
    pub approach_rps: Option<f64>,
    /// The ship file's approach speed [m/s]: a record whose median speed is far from it is of
    /// another scale (or ship), and is not held to the ship's rpm and length (`compare` names the
    /// scale).
    pub approach_mps: Option<f64>,
    /// Whether the ship has a roll model; `None` without a ship. A record without a roll column
    /// is refused for a ship that has one (its replay would compare the heel with zeros).
    pub roll_model: Option<bool>,
}

impl ShipLimits {
    pub fn of(ship: &crate::model::Ship) -> ShipLimits {
        ShipLimits {
            name: Some(ship.name.clone()),
            lpp_m: Some(ship.l),
            max_rudder_rad: Some(ship.rudder.max_rad),
            // Most ship files solve n for the approach speed (MODEL.md §8); without the solved
            // value a record in rpm read as rev/s (60×) passed and was replayed at 4 925 rpm.
            approach_rps: ship
                .approach
                .rps
                .or_else(|| crate::model::approach::solve_approach(ship, None).ok().map(|a| a.n_rps)),
            approach_mps: Some(ship.approach.speed_mps),
            roll_model: Some(ship.roll.is_some()),
        }
    }
}

/// A column of the file as found: its display name, values (already `sign × raw + offset`) and the
/// SI factor.
#[derive(Clone)]
struct Column {
    label: String,
    unit: &'static str,
    factor: f64,
    values: Vec<f64>,
    /// The resolution each value is printed with, in the column's unit (after the sign): a
    /// quantised value may step by it without moving.
    resolution: Vec<f64>,
}

impl Column {
    fn si(&self) -> Vec<f64> {
        self.values.iter().map(|v| v * self.factor).collect()
    }

    /// The printed resolution of each value \[SI\], credited up to the column's typical one or 1 %
    /// of the value (three significant digits), whichever is more: a spike printed as `1e9` is
    /// not "within its resolution" of its neighbours.
    fn resolution_si(&self) -> Vec<f64> {
        let typical = median_of(&self.resolution);
        self.resolution
            .iter()
            .zip(&self.values)
            .map(|(r, v)| r.min(typical.max(0.01 * v.abs())) * self.factor)
            .collect()
    }

    /// A value in the column's unit, rounded for a message.
    fn show(&self, si: f64) -> String {
        format!("{} {}", display_number(si / self.factor), self.unit)
    }

    /// A derived value (a median, a reference) in the column's unit, to four significant digits.
    fn show_about(&self, si: f64) -> String {
        format!("{} {}", significant(si / self.factor, 4), self.unit)
    }
}

/// Where a channel was found.
struct MappedColumn {
    /// Column index (0-based) and its label (the header name, else the 1-based index).
    index: usize,
    label: String,
    /// The unit the format gives (else the header name's).
    unit: Option<String>,
    /// value = sign × raw + offset.
    sign: f64,
    offset: f64,
}

/// Reads and validates a measured file.
pub fn import(path: &Path, format: &Format, limits: &ShipLimits) -> Result<Measured, DataError> {
    let file = path.display().to_string();
    let bytes =
        std::fs::read(path).map_err(|e| err(&file, None, None, format!("cannot read the measured file: {e}")))?;
    let text = String::from_utf8_lossy(&bytes);
    import_text(&file, &text, format, limits)
}

/// Reads and validates measured-data text; `file` names it in errors.
///
/// The stages in order, each a function below: what the file and its format say about the ship
/// and manoeuvre ([`identify`]), the header ([`read_header`]), which column holds each channel
/// ([`map_columns`], [`check_required_channels`]) in which unit ([`column_units`]), the rows
/// ([`read_rows`]), then each channel checked and converted: time ([`Rows::time_axis`]),
/// heading ([`Rows::unwrapped_heading`]), rudder ([`Rows::checked_rudder`]), heel and
/// propeller, positions ([`Rows::sensor_positions`]), the rates and velocities the file lacks
/// ([`rates`], [`midship_velocity`]), and an irregular record resampled ([`resample_irregular`]).
pub fn import_text(file: &str, text: &str, format: &Format, limits: &ShipLimits) -> Result<Measured, DataError> {
    // A UTF-8 byte-order mark (spreadsheet exports write one) is not part of the first name.
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    // The plain CSV format given a MARIN file (the format guess of `compare` reads the first
    // line as it is, byte-order mark and all): no CSV reading of it can succeed, so read it as
    // what its first line says it is.
    let marin;
    let (format, read_as_marin) = if format.is_plain_csv() && text.trim_start().starts_with("MARIN") {
        marin = Format::marin();
        (&marin, true)
    } else {
        (format, false)
    };
    let lines: Vec<&str> = text.lines().collect();
    let mut repairs = Vec::new();
    let mut notes = format.notes.clone();
    if read_as_marin {
        notes.push("read in the MARIN format: the first line starts with \"MARIN\"".into());
    }

    // Title (MARIN line 2): the manoeuvre and the ship.
    let title =
        if format.marin_title { lines.get(1).map(|l| l.trim().to_string()).filter(|l| !l.is_empty()) } else { None };
    let id = identify(format, limits, title.as_deref(), super::synth_header::lpp_named_in(text), &mut notes);

    // Which column holds each channel, in which unit; then the rows.
    let header = read_header(file, &lines, format, &mut notes)?;
    let (mapping, misfits) = map_columns(file, format, &header, &mut notes)?;
    let positions_xy = check_required_channels(file, format, limits, &header, &mapping, &misfits)?;
    let units = column_units(file, header.line(), &mapping)?;
    let record = read_rows(file, &lines, format, &header, &mapping, &units, &mut repairs)?;
    let (columns, row_lines) = (&record.columns, &record.lines);
    let rows = row_lines.len();
    let have = |c: Channel| mapping.contains_key(&c);

    // Each channel checked for what a ship can do, and converted.
    let (t, median_dt) = record.time_axis(&lines, &mut repairs)?;
    let psi = record.unwrapped_heading(&t, &mut repairs)?;
    let delta = record.checked_rudder(&id, &t, &mut repairs)?;
    let delta_order = columns.get(&Channel::RudderOrder).map(Column::si);
    let checks = Checks { file, t: &t, lines: row_lines, columns };
    let phi = match columns.get(&Channel::Roll) {
        Some(rc) => {
            let phi = rc.si();
            checks.roll(rc, &phi)?;
            phi
        }
        None => {
            notes.push(
                "roll not measured (no roll column): heel and roll rate are taken as 0, and the heel measures of these data are not measurements"
                    .into(),
            );
            vec![0.0; rows]
        }
    };
    let n = columns[&Channel::Propeller].si();
    if let Some(i) = n.iter().position(|v| *v < 0.0) {
        return Err(err(
            file,
            Some(row_lines[i]),
            col_name(columns, Channel::Propeller),
            "implausible value: a negative propeller speed (astern manoeuvres are outside the model)",
        ));
    }
    let (mut x, mut y, position_resolution) = record.sensor_positions(positions_xy, &mut repairs)?;
    let median_speed = median_chord_speed(&t, &x, &y);
    let max_speed = checks.positions(&x, &y, &position_resolution, median_speed)?;
    let ship_scale = at_ship_scale(median_speed, limits);
    checks.propeller(&n, limits, ship_scale)?;
    checks.speeds(max_speed)?;
    // The ship's length sets the yaw-rate bound only for a record at its scale.
    let bound_lpp = if ship_scale || limits.lpp_m.is_none() { id.lpp_m } else { None };
    checks.rate_columns(bound_lpp, median_speed, format.max_yaw_rate_radps)?;
    // Rates and velocities the file lacks are differentiated; with the ship's length known, by
    // a local quadratic fit over ±0.1 L/U (a central difference of a GPS fix or a gyro at 10 Hz
    // is mostly noise: 0.4 m of position noise is ±3 m/s).
    let half_width = id.lpp_m.and_then(|l| median_speed.filter(|&u| u > 0.0).map(|u| 0.1 * l / u));
    let d = Differentiation { t: &t, half_width };
    let (r, p) = rates(&checks, &d, header.line(), &psi, &phi, have(Channel::Roll), &mut notes)?;
    let (vx, vy, velocity_from_positions) =
        midship_velocity(format, &d, columns, &psi, &r, &mut x, &mut y, &mut notes, &mut repairs);
    let (x0, y0) = (x[0], y[0]);
    if x0 != 0.0 || y0 != 0.0 {
        for i in 0..rows {
            x[i] -= x0;
            y[i] -= y0;
        }
        repairs.push(Repair::new(
            "positions_relative_to_start",
            format!("positions taken relative to the first sample ({x0:.3} m, {y0:.3} m)"),
        ));
    }
    let (u, v): (Vec<f64>, Vec<f64>) = (0..rows)
        .map(|i| (vx[i] * psi[i].cos() + vy[i] * psi[i].sin(), -vx[i] * psi[i].sin() + vy[i] * psi[i].cos()))
        .unzip();
    let wind = match (columns.get(&Channel::WindSpeed), columns.get(&Channel::WindDirection)) {
        (Some(s), Some(d)) => {
            notes.push("wind is imported but not replayed: a replay uses the ship file's wind effect, if any".into());
            Some((s.si(), d.si()))
        }
        _ => None,
    };

    let channels = channel_infos(format, &mapping, columns, &t);
    let mut traces = Traces { t, x, y, psi, phi, delta, n, u, v, r, p, delta_order, wind };
    if format.rebuild_dt_s.is_none() {
        traces = resample_irregular(traces, median_dt, &mut repairs);
    }

    Ok(Measured {
        file: file.to_string(),
        format: format.name.clone(),
        title,
        manoeuvre: id.manoeuvre,
        starts_at_order: format.starts_at_order,
        lpp_m: id.lpp_m,
        rows,
        dt_s: median_dt,
        channels,
        repairs,
        notes,
        velocity_from_positions,
        roll_measured: have(Channel::Roll),
        yaw_rate_measured: have(Channel::YawRate),
        traces,
    })
}

/// What the file and its format say about the record: the manoeuvre, the ship's length, and
/// the rudder limit the record is checked against, with where that limit comes from (for the
/// message).
struct Identity {
    manoeuvre: Option<Manoeuvre>,
    lpp_m: Option<f64>,
    max_rudder_rad: f64,
    rudder_limit_source: String,
}

/// The ship's limits win over the format's, and both over what the file names: a MARIN title
/// line, or the length in a `synth` file's comment line (`synth_lpp_m`).
fn identify(
    format: &Format,
    limits: &ShipLimits,
    title: Option<&str>,
    synth_lpp_m: Option<f64>,
    notes: &mut Vec<String>,
) -> Identity {
    let mut manoeuvre = format.manoeuvre.clone();
    let mut lpp_m = limits.lpp_m.or(format.lpp_m);
    if let (None, Some(l)) = (lpp_m, synth_lpp_m) {
        lpp_m = Some(l);
        notes.push(format!("L = {l} m from the file's `helmsman synth` comment line"));
    }
    let mut max_rudder = limits.max_rudder_rad.or(format.max_rudder_rad);
    let mut rudder_limit_source = if limits.max_rudder_rad.is_some() {
        format!("the ship's maximum ({})", limits.name.as_deref().unwrap_or("ship file"))
    } else if format.max_rudder_rad.is_some() {
        "the format's validation.max_rudder_deg".to_string()
    } else {
        "the default limit (no ship given)".to_string()
    };
    if let Some(t) = title {
        if manoeuvre.is_none() {
            manoeuvre = marin_manoeuvre(t);
        }
        if let Some(&(name, l, dmax)) = MARIN_SHIPS.iter().find(|(n, _, _)| t.contains(n)) {
            if lpp_m.is_none() {
                lpp_m = Some(l);
                notes.push(format!("L = {l} m for the {name} named in the title line (DATA.md §3)"));
            }
            if max_rudder.is_none() {
                max_rudder = Some(dmax.to_radians());
                rudder_limit_source = format!("the {name}'s maximum");
            }
        }
    }
    Identity {
        manoeuvre,
        lpp_m,
        max_rudder_rad: max_rudder.unwrap_or(DEFAULT_MAX_RUDDER_DEG.to_radians()),
        rudder_limit_source,
    }
}

/// The header as read.
struct Header {
    /// The header line (1-based) and its names, if the format has one.
    names: Option<(usize, Vec<String>)>,
    /// What the fields are split at (detected from the header where the format allows).
    delimiter: Delimiter,
    /// Index of the first line after the header (or after the skipped lines).
    data_from: usize,
}

impl Header {
    fn line(&self) -> Option<usize> {
        self.names.as_ref().map(|h| h.0)
    }
}

/// Whether `line` is a comment of the format.
fn is_comment(format: &Format, line: &str) -> bool {
    format.comment.as_deref().is_some_and(|c| line.trim_start().starts_with(c))
}

/// The header line after the skipped lines, blank lines and comments, split into names; a
/// header that is one field at the delimiter, or that names a column twice, is an error.
fn read_header(file: &str, lines: &[&str], format: &Format, notes: &mut Vec<String>) -> Result<Header, DataError> {
    let mut idx = format.skip_lines.min(lines.len());
    let mut header: Option<(usize, Vec<String>)> = None;
    let mut delimiter = format.delimiter;
    if format.header {
        while idx < lines.len() && (lines[idx].trim().is_empty() || is_comment(format, lines[idx])) {
            idx += 1;
        }
        let Some(line) = lines.get(idx) else {
            return Err(err(file, None, None, "no header line: the file has no lines after the skipped ones"));
        };
        if format.detect_delimiter {
            delimiter = delimiter.detected(line);
            if delimiter != format.delimiter {
                notes.push(format!(
                    "fields separated by {} (the header line {} has no comma)",
                    delimiter.symbol(),
                    idx + 1
                ));
            }
        }
        let names: Vec<String> = delimiter.split(line).into_iter().map(|s| s.trim_matches('"').to_string()).collect();
        if let Some(other) = other_delimiter(&names, delimiter) {
            return Err(err(
                file,
                Some(idx + 1),
                None,
                format!(
                    "the header is one field when split at {}: are the fields separated by {} (`delimiter` in a format file)?",
                    delimiter.symbol(),
                    other.symbol()
                ),
            ));
        }
        if let Some((a, b)) = duplicated_name(&names) {
            return Err(err(
                file,
                Some(idx + 1),
                Some(format!("`{}`", names[a])),
                format!(
                    "the header names `{}` twice (fields {} and {}): which column is meant is ambiguous; rename one",
                    names[a],
                    a + 1,
                    b + 1
                ),
            ));
        }
        header = Some((idx + 1, names));
        idx += 1;
    }
    Ok(Header { names: header, delimiter, data_from: idx })
}

/// Header columns that look like a channel but whose unit does not parse for it: the column's
/// name and unit.
type Misfits = BTreeMap<Channel, (String, String)>;

/// Which column holds each channel: the format's mapping, then (where the format infers from
/// the header) every header name that reads as a channel with a unit of its kind. Also returns
/// the names that look like a channel but carry no unit of its kind, and notes the columns not
/// used.
fn map_columns(
    file: &str,
    format: &Format,
    header: &Header,
    notes: &mut Vec<String>,
) -> Result<(BTreeMap<Channel, MappedColumn>, Misfits), DataError> {
    let mut mapping: BTreeMap<Channel, MappedColumn> = BTreeMap::new();
    for (&c, spec) in &format.channels {
        let (i, label) = match (&spec.column, &header.names) {
            (ColumnRef::Index(i), Some((_, names))) => {
                (i - 1, names.get(i - 1).cloned().unwrap_or_else(|| format!("{i}")))
            }
            (ColumnRef::Index(i), None) => (i - 1, format!("{i}")),
            (ColumnRef::Name(n), Some((line, names))) => match names.iter().position(|h| h == n) {
                Some(i) => (i, n.clone()),
                None => {
                    return Err(err(
                        file,
                        Some(*line),
                        Some(format!("`{n}` ({})", c.key())),
                        format!(
                            "missing channel: the header has no column `{n}` for channel {} (it has: {})",
                            c.key(),
                            names.join(", ")
                        ),
                    ));
                }
            },
            (ColumnRef::Name(n), None) => {
                return Err(err(
                    file,
                    None,
                    None,
                    format!("channel {} names column `{n}`, but the format has no header line", c.key()),
                ));
            }
        };
        mapping
            .insert(c, MappedColumn { index: i, label, unit: spec.unit.clone(), sign: spec.sign, offset: spec.offset });
    }
    let mut misfits = Misfits::new();
    if format.infer_from_header
        && let Some((_, names)) = &header.names
    {
        for (i, name) in names.iter().enumerate() {
            if let Some((c, unit)) = infer_channel(name) {
                // A name that looks like a channel but carries no unit of its kind
                // (`rudder_x_n`, a force component) is not that channel.
                let fits = unit.as_ref().is_none_or(|u| parse_unit(u, c.dimension()).is_ok());
                if !fits {
                    misfits.entry(c).or_insert((name.clone(), unit.clone().unwrap_or_default()));
                } else if !mapping.contains_key(&c) && !mapping.values().any(|m| m.index == i) {
                    mapping.insert(c, MappedColumn { index: i, label: name.clone(), unit, sign: 1.0, offset: 0.0 });
                }
            }
        }
        let unused: Vec<&str> = names
            .iter()
            .enumerate()
            .filter(|(i, _)| !mapping.values().any(|m| m.index == *i))
            .map(|(_, n)| n.as_str())
            .collect();
        /// Columns named in the note before it says "and N more".
        const LISTED: usize = 8;
        if !unused.is_empty() {
            let more = unused.len().saturating_sub(LISTED);
            let tail = if more > 0 { format!(" and {more} more") } else { String::new() };
            notes.push(format!("columns not used: {}{tail}", unused[..unused.len().min(LISTED)].join(", ")));
        }
    }
    Ok((mapping, misfits))
}

/// Heading, rudder, propeller speed, time (unless rebuilt) and a position (x and y, or lat and
/// lon) must each have a column; roll too where the ship's replay would compare its heel. A
/// required channel whose only candidate column has a unit that does not parse is named with
/// that unit's problem. Returns whether the positions are x and y.
fn check_required_channels(
    file: &str,
    format: &Format,
    limits: &ShipLimits,
    header: &Header,
    mapping: &BTreeMap<Channel, MappedColumn>,
    misfits: &Misfits,
) -> Result<bool, DataError> {
    let header_line = header.line();
    let have = |c: Channel| mapping.contains_key(&c);
    let missing = |what: &str| -> DataError {
        let found =
            header.names.as_ref().map(|(_, n)| format!(" (the header has: {})", n.join(", "))).unwrap_or_default();
        err(
            file,
            header_line,
            None,
            format!(
                "missing channel: no column for {what}{found}; map it in the format file's [channels] or with --map"
            ),
        )
    };
    let misfit = |c: Channel| -> Option<DataError> {
        misfits.get(&c).map(|(name, unit)| {
            let why = parse_unit(unit, c.dimension()).err().unwrap_or_default();
            err(file, header_line, Some(format!("`{name}` ({})", c.key())), why)
        })
    };
    let required = [Channel::Heading, Channel::Rudder, Channel::Propeller];
    for c in required.into_iter().chain((format.rebuild_dt_s.is_none()).then_some(Channel::Time)) {
        if !have(c) {
            return Err(misfit(c).unwrap_or_else(|| missing(c.key())));
        }
    }
    // Roll may be missing (a trial without a heel sensor) unless the ship's replay would compare
    // its heel with the zeros that stand in for it.
    if !have(Channel::Roll) {
        if let Some(e) = misfit(Channel::Roll) {
            return Err(e);
        }
        if limits.roll_model == Some(true) {
            let ship = limits.name.as_deref().unwrap_or("the ship file");
            return Err(missing(&format!(
                "roll ({ship} has a roll model, and a replay would compare its heel with a heel not measured)"
            )));
        }
    }
    let positions_xy = have(Channel::X) && have(Channel::Y);
    if !(positions_xy || have(Channel::Lat) && have(Channel::Lon)) {
        if let Some(e) = [Channel::X, Channel::Y, Channel::Lat, Channel::Lon]
            .into_iter()
            .find_map(|c| (!have(c)).then(|| misfit(c)).flatten())
        {
            return Err(e);
        }
        return Err(missing("the position (x and y, or lat and lon)"));
    }
    Ok(positions_xy)
}

/// Each mapped channel's unit (from the format or the header name) as its display name and SI
/// factor.
fn column_units(
    file: &str,
    header_line: Option<usize>,
    mapping: &BTreeMap<Channel, MappedColumn>,
) -> Result<BTreeMap<Channel, (&'static str, f64)>, DataError> {
    let mut units = BTreeMap::new();
    for (&c, m) in mapping {
        let col = Some(format!("`{}` ({})", m.label, c.key()));
        let Some(u) = m.unit.clone().or_else(|| infer_channel(&m.label).and_then(|(_, u)| u)) else {
            return Err(err(
                file,
                header_line,
                col,
                "no unit: give `unit` in the format file or put it in the column name (e.g. `heading_deg`)",
            ));
        };
        let parsed = parse_unit(&u, c.dimension()).map_err(|m| err(file, header_line, col.clone(), m))?;
        units.insert(c, (parsed.1, parsed.0));
    }
    Ok(units)
}

/// The data rows: every mapped cell a finite number, no row wider than the header (or the
/// first row), no empty row inside a record whose time is rebuilt from the row index, at least
/// two rows.
fn read_rows<'a>(
    file: &'a str,
    lines: &[&str],
    format: &'a Format,
    header: &Header,
    mapping: &BTreeMap<Channel, MappedColumn>,
    units: &BTreeMap<Channel, (&'static str, f64)>,
    repairs: &mut Vec<Repair>,
) -> Result<Rows<'a>, DataError> {
    let delimiter = header.delimiter;
    let mut columns: BTreeMap<Channel, Column> = mapping
        .iter()
        .map(|(&c, m)| {
            let (unit, factor) = units[&c];
            (c, Column { label: m.label.clone(), unit, factor, values: Vec::new(), resolution: Vec::new() })
        })
        .collect();
    let mut row_lines: Vec<usize> = Vec::new();
    let mut blank: Vec<usize> = Vec::new();
    // The fields a row may have: the header's, else the first data row's (trailing empty fields
    // aside: loggers end rows with a delimiter).
    let mut width: Option<(usize, String)> =
        header.names.as_ref().map(|(l, names)| (filled_width(names), format!("the header (line {l})")));
    for (k, line) in lines.iter().enumerate().skip(header.data_from) {
        let n = k + 1;
        if is_comment(format, line) {
            continue;
        }
        let cells = delimiter.split(line);
        if cells.iter().all(|c| c.is_empty()) {
            blank.push(n);
            continue;
        }
        let filled = filled_width(&cells);
        match &width {
            Some((w, what)) if filled > *w => {
                return Err(err(
                    file,
                    Some(n),
                    Some(format!("{} (beyond the last column)", w + 1)),
                    format!(
                        "the row has {filled} fields, {what} {w}: an extra field (a stray {} or a decimal comma?)",
                        if delimiter == Delimiter::Whitespace { "blank" } else { "delimiter" }
                    ),
                ));
            }
            Some(_) => {}
            None => width = Some((filled, format!("the first data row (line {n})"))),
        }
        if let (Some(&first_blank), true) = (blank.first(), format.rebuild_dt_s.is_some()) {
            return Err(err(
                file,
                Some(first_blank),
                None,
                format!(
                    "an empty row inside the data (before line {n}): the time is rebuilt from the row index, so a missing row would shift it"
                ),
            ));
        }
        for (&c, m) in mapping {
            let col = || Some(format!("`{}` ({})", m.label, c.key()));
            let cell = cells.get(m.index).copied().unwrap_or("");
            if cell.is_empty() {
                let why = if m.index >= cells.len() {
                    format!("the row has {} fields; column {} is missing", cells.len(), m.index + 1)
                } else {
                    "empty cell".into()
                };
                return Err(err(file, Some(n), col(), why));
            }
            let v: f64 = cell.trim_matches('"').parse().map_err(|_| {
                let hint = if cell.trim_matches('"').replacen(',', ".", 1).parse::<f64>().is_ok() {
                    ": a decimal comma? helmsman reads decimal points only (export with `.` as the decimal separator)"
                } else {
                    ""
                };
                err(file, Some(n), col(), format!("`{cell}` is not a number{hint}"))
            })?;
            if !v.is_finite() {
                return Err(err(file, Some(n), col(), format!("`{cell}` is not a finite number (NaN or infinite)")));
            }
            let column = columns.get_mut(&c).expect("every mapped channel has a column");
            column.values.push(m.sign * v + m.offset);
            column.resolution.push(m.sign.abs() * printed_resolution(cell));
        }
        row_lines.push(n);
    }
    let rows = row_lines.len();
    if rows < 2 {
        return Err(err(file, None, None, format!("only {rows} data row(s): a record needs at least two")));
    }
    if !blank.is_empty() {
        let (a, b) = (blank[0], blank[blank.len() - 1]);
        let trailing = a > row_lines[rows - 1];
        repairs.push(Repair::new(
            "blank_rows_skipped",
            format!(
                "skipped {} {} (lines {a}–{b})",
                blank.len(),
                if trailing { "rows with no values at the end of the file" } else { "rows with no values" }
            ),
        ));
    }
    Ok(Rows { file, format, columns, lines: row_lines })
}

/// The data rows as read: each mapped channel's column and each row's file line, with the file
/// and the format they were read with (for the messages of the checks below).
struct Rows<'a> {
    file: &'a str,
    format: &'a Format,
    columns: BTreeMap<Channel, Column>,
    lines: Vec<usize>,
}

/// A channel's column for a message: "`label` (channel)".
fn col_name(columns: &BTreeMap<Channel, Column>, c: Channel) -> Option<String> {
    columns.get(&c).map(|k| format!("`{}` ({})", k.label, c.key()))
}

impl Rows<'_> {
    /// The time axis \[s\] from 0, and its median step: rebuilt from the row index (checked against
    /// a recorded, rounded time column), or the recorded time, strictly increasing and without
    /// gaps beyond the format's limit.
    fn time_axis(&self, lines: &[&str], repairs: &mut Vec<Repair>) -> Result<(Vec<f64>, f64), DataError> {
        let (file, format, columns, row_lines) = (self.file, self.format, &self.columns, &self.lines);
        let rows = row_lines.len();
        let mut t: Vec<f64>;
        let median_dt;
        if let Some(dt) = format.rebuild_dt_s {
            t = (0..rows).map(|i| i as f64 * dt).collect();
            let mut detail = format!("time rebuilt from the row index with Δt = {dt} s");
            if let Some(tc) = columns.get(&Channel::Time) {
                let rec = tc.si();
                let stalls = rec.windows(2).filter(|w| w[1] <= w[0]).count();
                let offset = rec[0];
                for (i, &tr) in rec.iter().enumerate() {
                    let expect = t[i] + offset;
                    // Its rounding, plus half a step: the recorded clock jitters and drifts against
                    // the nominal step (by up to 0.44 Δt over the 15,288 rows of the MARIN turn),
                    // while a missing row shifts it by a whole step.
                    let rounding =
                        format.time_significant_digits.map_or(0.0, |d| half_ulp(expect, d).max(half_ulp(tr, d)));
                    let tol = rounding + 0.5 * dt;
                    if (tr - expect).abs() > tol + 1e-12 {
                        return Err(err(
                            file,
                            Some(row_lines[i]),
                            col_name(columns, Channel::Time),
                            format!(
                                "the recorded time {tr} s disagrees with the rebuilt {expect:.4} s (row {} × {dt} s) by more than its rounding and half a step: a row is missing or the step is not {dt} s",
                                i + 1
                            ),
                        ));
                    }
                }
                detail.push_str(&format!(
                    ": the recorded column is rounded{} ({stalls} of {} steps have Δt ≤ 0), and agrees with the rebuilt time to its rounding",
                    format.time_significant_digits.map(|d| format!(" to {d} significant digits")).unwrap_or_default(),
                    rows - 1
                ));
                if offset != 0.0 {
                    for v in t.iter_mut() {
                        *v += offset;
                    }
                }
            }
            repairs.push(Repair::new("time_rebuilt", detail));
            median_dt = dt;
        } else {
            let tc = &columns[&Channel::Time];
            t = tc.si();
            for i in 1..rows {
                if !(t[i] > t[i - 1]) {
                    let (line, before) = (row_lines[i], row_lines[i - 1]);
                    let message = if lines[line - 1].trim() == lines[before - 1].trim() {
                        format!("duplicated row (same as line {before}): remove one of them")
                    } else {
                        format!(
                            "time not increasing: {} after {} on line {before} (if the column is rounded, set time.rebuild_dt_s in a format file)",
                            tc.show(t[i]),
                            tc.show(t[i - 1]),
                        )
                    };
                    return Err(err(file, Some(line), col_name(columns, Channel::Time), message));
                }
            }
            let mut steps: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
            steps.sort_by(f64::total_cmp);
            median_dt = steps[steps.len() / 2];
            let max_gap = format.max_gap_s.unwrap_or(DEFAULT_GAP_STEPS * median_dt);
            for i in 1..rows {
                let step = t[i] - t[i - 1];
                if step > max_gap {
                    return Err(err(
                        file,
                        Some(row_lines[i]),
                        col_name(columns, Channel::Time),
                        format!(
                            "a gap of {step:.3} s after t = {:.3} s (line {}): more than the {max_gap:.3} s allowed ({}; validation.max_gap_s in a format file)",
                            t[i - 1],
                            row_lines[i - 1],
                            if format.max_gap_s.is_some() {
                                "the format's limit".to_string()
                            } else {
                                format!("{DEFAULT_GAP_STEPS} median steps")
                            }
                        ),
                    ));
                }
            }
        }
        if t[0] != 0.0 {
            let t0 = t[0];
            for v in t.iter_mut() {
                *v -= t0;
            }
            repairs.push(Repair::new(
                "time_rebased",
                format!("time rebased to start at 0 (the first row is at t = {t0} s)"),
            ));
        }
        Ok((t, median_dt))
    }

    /// The heading \[rad\], unwrapped through ±180°/360°, without a jump faster than a ship turns
    /// (beyond the record's noise).
    fn unwrapped_heading(&self, t: &[f64], repairs: &mut Vec<Repair>) -> Result<Vec<f64>, DataError> {
        let (file, format, columns, row_lines) = (self.file, self.format, &self.columns, &self.lines);
        let hc = &columns[&Channel::Heading];
        let mut psi = hc.si();
        let mut wraps = 0usize;
        let mut shift = 0.0;
        let raw_psi = psi.clone();
        for i in 1..psi.len() {
            let d = raw_psi[i] - raw_psi[i - 1];
            if d.abs() > PI {
                let k = (d / TAU).round();
                shift -= k * TAU;
                wraps += 1;
            }
            psi[i] = raw_psi[i] + shift;
        }
        let floor = HEADING_JUMP_FLOOR_DEG.to_radians();
        if let Some(i) = first_jump(t, &psi, &hc.resolution_si(), format.max_yaw_rate_radps, floor) {
            let (d, dt) = (psi[i] - psi[i - 1], t[i] - t[i - 1]);
            return Err(err(
                file,
                Some(row_lines[i]),
                col_name(columns, Channel::Heading),
                format!(
                    "implausible value: the heading jumps {:.1}° in {dt:.3} s from line {} ({:.0} °/s; more than the {:.0} °/s a ship turns — validation.max_yaw_rate_degps — and the record's noise)",
                    d.to_degrees(),
                    row_lines[i - 1],
                    (d / dt).to_degrees().abs(),
                    format.max_yaw_rate_radps.to_degrees()
                ),
            ));
        }
        if wraps > 0 {
            repairs.push(Repair::new(
                "heading_unwrapped",
                format!("heading unwrapped: {wraps} wrap(s) through ±180°/360° removed"),
            ));
        }
        Ok(psi)
    }

    /// The rudder angle \[rad\]: within the limit by the indicator's accuracy and the record's own
    /// noise, and not faster than any steering gear; a rudder order within the limit too.
    fn checked_rudder(&self, id: &Identity, t: &[f64], repairs: &mut Vec<Repair>) -> Result<Vec<f64>, DataError> {
        let (file, format, columns, row_lines) = (self.file, self.format, &self.columns, &self.lines);
        let (max_rudder, rudder_limit_source) = (id.max_rudder_rad, &id.rudder_limit_source);
        let rc = &columns[&Channel::Rudder];
        let delta = rc.si();
        let tolerance = RUDDER_LIMIT_TOLERANCE_DEG.to_radians() + RANGE_NOISE_SIGMAS * sample_noise(&delta);
        let limit = max_rudder + tolerance;
        if let Some(i) = delta.iter().position(|d| d.abs() > limit) {
            return Err(err(
                file,
                Some(row_lines[i]),
                col_name(columns, Channel::Rudder),
                format!(
                    "implausible value: rudder {:.1}° is beyond {rudder_limit_source} of {:.1}° (by more than {:.1}°: the indicator's {RUDDER_LIMIT_TOLERANCE_DEG}° and the record's noise)",
                    delta[i].to_degrees(),
                    max_rudder.to_degrees(),
                    tolerance.to_degrees()
                ),
            ));
        }
        let rudder_rate = MAX_RUDDER_RATE_DEGPS.to_radians();
        if let Some(i) = first_jump(t, &delta, &rc.resolution_si(), rudder_rate, RUDDER_JUMP_FLOOR_DEG.to_radians()) {
            let (d, dt) = (delta[i] - delta[i - 1], t[i] - t[i - 1]);
            return Err(err(
                file,
                Some(row_lines[i]),
                col_name(columns, Channel::Rudder),
                format!(
                    "implausible value: the rudder jumps {:.1}° in {dt:.3} s from line {} ({:.0} °/s; more than the {MAX_RUDDER_RATE_DEGPS} °/s of any steering gear and the record's noise)",
                    d.to_degrees(),
                    row_lines[i - 1],
                    (d / dt).to_degrees().abs()
                ),
            ));
        }
        if let Some(oc) = columns.get(&Channel::RudderOrder) {
            let limit = max_rudder + RUDDER_LIMIT_TOLERANCE_DEG.to_radians();
            if let Some(i) = oc.si().iter().position(|d| d.abs() > limit) {
                return Err(err(
                    file,
                    Some(row_lines[i]),
                    col_name(columns, Channel::RudderOrder),
                    format!(
                        "implausible value: rudder order {} is beyond {rudder_limit_source} of {:.1}°",
                        oc.show(oc.si()[i]),
                        max_rudder.to_degrees()
                    ),
                ));
            }
        }
        if let Some(note) = &format.rudder_flip_note {
            repairs.push(Repair::new("rudder_sign_flipped", note.clone()));
        } else if format.channels.get(&Channel::Rudder).is_some_and(|s| s.sign < 0.0) {
            repairs.push(Repair::new(
                "rudder_sign_flipped",
                "rudder sign flipped as the format says (δ > 0 is starboard rudder in helmsman)",
            ));
        }
        Ok(delta)
    }

    /// The position sensor's track north and east \[m\] (latitude and longitude converted to a local
    /// tangent plane at the first fix), and each sample's printed resolution \[m\].
    fn sensor_positions(
        &self,
        positions_xy: bool,
        repairs: &mut Vec<Repair>,
    ) -> Result<(Vec<f64>, Vec<f64>, Vec<f64>), DataError> {
        let (file, columns, row_lines) = (self.file, &self.columns, &self.lines);
        if positions_xy {
            let (a, b) = (columns[&Channel::X].resolution_si(), columns[&Channel::Y].resolution_si());
            let resolution = a.iter().zip(&b).map(|(a, b)| a.max(*b)).collect();
            return Ok((columns[&Channel::X].si(), columns[&Channel::Y].si(), resolution));
        }
        let (lat, lon) = (columns[&Channel::Lat].si(), columns[&Channel::Lon].si());
        for (c, v, lim) in [(Channel::Lat, &lat, PI / 2.0), (Channel::Lon, &lon, 2.0 * PI)] {
            if let Some(i) = v.iter().position(|a| a.abs() > lim) {
                return Err(err(
                    file,
                    Some(row_lines[i]),
                    col_name(columns, c),
                    format!("implausible value: {:.6}° is not a {}", v[i].to_degrees(), c.key()),
                ));
            }
        }
        let (lat0, lon0) = (lat[0], lon[0]);
        let (xs, ys): (Vec<f64>, Vec<f64>) =
            lat.iter().zip(&lon).map(|(&a, &b)| local_tangent_plane(lat0, lon0, a, b)).unzip();
        repairs.push(Repair::new(
            "lat_lon_to_local",
            format!(
                "latitude/longitude converted to a local tangent plane (WGS 84, north/east) at the first fix {:.6}°, {:.6}°",
                lat0.to_degrees(),
                lon0.to_degrees()
            ),
        ));
        let (a, b) = (columns[&Channel::Lat].resolution_si(), columns[&Channel::Lon].resolution_si());
        let resolution = a.iter().zip(&b).map(|(a, b)| a.max(*b) * EARTH_RADIUS_M).collect();
        Ok((xs, ys, resolution))
    }
}

/// How a channel the file lacks is differentiated: by a local quadratic fit over ± `half_width`
/// \[s\] where the ship's length sets one, else by central differences.
struct Differentiation<'a> {
    t: &'a [f64],
    half_width: Option<f64>,
}

impl Differentiation<'_> {
    fn of(&self, v: &[f64]) -> Vec<f64> {
        match self.half_width {
            Some(h) => local_slope(self.t, v, h),
            None => central_difference(self.t, v),
        }
    }

    /// How, for the notes.
    fn how(&self) -> String {
        match self.half_width {
            Some(h) => format!("by a local quadratic fit over ±{h:.2} s (0.1 L/U)"),
            // Said where it is read: a measure made from noise looks like any other.
            None => "by central differences (no ship length to set a smoothing width: from noisy positions or angles \
                     the rates and velocities are noisy, and so are the measures made from them, such as V/V0 and \
                     the steady drift; give --ship, or lpp_m in a format file)"
                .to_string(),
        }
    }
}

/// The yaw and roll rates [rad/s]: the file's columns, checked against the rates of change of
/// the angles they are the rates of (a unit or a sign wrong in either), else differentiated.
fn rates(
    checks: &Checks,
    d: &Differentiation,
    header_line: Option<usize>,
    psi: &[f64],
    phi: &[f64],
    roll_measured: bool,
    notes: &mut Vec<String>,
) -> Result<(Vec<f64>, Vec<f64>), DataError> {
    let columns = checks.columns;
    let r: Vec<f64> = columns.get(&Channel::YawRate).map(Column::si).unwrap_or_else(|| {
        notes.push(format!("yaw rate: differentiated from the heading {} (no yaw-rate column)", d.how()));
        d.of(psi)
    });
    let p: Vec<f64> = columns.get(&Channel::RollRate).map(Column::si).unwrap_or_else(|| {
        if !roll_measured {
            return vec![0.0; psi.len()];
        }
        notes.push(format!("roll rate: differentiated from the roll angle {} (no roll-rate column)", d.how()));
        d.of(phi)
    });
    let smoothing = consistency_half_width(d.t, d.half_width);
    if columns.contains_key(&Channel::YawRate) {
        checks.rate_matches_angle(Channel::YawRate, &r, Channel::Heading, psi, smoothing, header_line)?;
    }
    if columns.contains_key(&Channel::RollRate) && roll_measured {
        checks.rate_matches_angle(Channel::RollRate, &p, Channel::Roll, phi, smoothing, header_line)?;
    }
    Ok((r, p))
}

/// The positions `x`, `y` moved from the antenna to midship, and midship's velocity over ground
/// north and east [m/s]: the file's (north/east, speed and course, or body-axis surge and sway
/// rotated with the heading), moved from the antenna with the yaw rate `r`, else differentiated
/// from the positions (the third value says which).
#[allow(clippy::too_many_arguments)]
fn midship_velocity(
    format: &Format,
    d: &Differentiation,
    columns: &BTreeMap<Channel, Column>,
    psi: &[f64],
    r: &[f64],
    x: &mut [f64],
    y: &mut [f64],
    notes: &mut Vec<String>,
    repairs: &mut Vec<Repair>,
) -> (Vec<f64>, Vec<f64>, bool) {
    let rows = psi.len();
    let have = |c: Channel| columns.contains_key(&c);
    let ground: Option<(Vec<f64>, Vec<f64>, &str)> = if have(Channel::Vx) && have(Channel::Vy) {
        Some((columns[&Channel::Vx].si(), columns[&Channel::Vy].si(), "vx, vy"))
    } else if have(Channel::Sog) && have(Channel::Cog) {
        let (sog, cog) = (columns[&Channel::Sog].si(), columns[&Channel::Cog].si());
        Some((
            sog.iter().zip(&cog).map(|(s, c)| s * c.cos()).collect(),
            sog.iter().zip(&cog).map(|(s, c)| s * c.sin()).collect(),
            "sog, cog",
        ))
    } else if have(Channel::U) && have(Channel::V) {
        // Body-axis surge and sway, rotated to north/east with the heading.
        let (bu, bv) = (columns[&Channel::U].si(), columns[&Channel::V].si());
        let vx = (0..rows).map(|i| bu[i] * psi[i].cos() - bv[i] * psi[i].sin()).collect();
        let vy = (0..rows).map(|i| bu[i] * psi[i].sin() + bv[i] * psi[i].cos()).collect();
        Some((vx, vy, "u, v"))
    } else {
        None
    };
    if let Some((ax, ay)) = format.antenna_m {
        for i in 0..rows {
            let (c, s) = (psi[i].cos(), psi[i].sin());
            x[i] -= ax * c - ay * s;
            y[i] -= ax * s + ay * c;
        }
        repairs.push(Repair::new("antenna_to_midship", format!("positions moved from the antenna ({ax} m forward, {ay} m to starboard of midship) to midship with the heading")));
    }
    match ground {
        Some((mut vx, mut vy, _)) => {
            if let Some((ax, ay)) = format.antenna_m {
                // v_midship = v_antenna − ω × offset (z down, r about z), offset in north/east.
                for i in 0..rows {
                    let (c, s) = (psi[i].cos(), psi[i].sin());
                    let (ox, oy) = (ax * c - ay * s, ax * s + ay * c);
                    vx[i] += r[i] * oy;
                    vy[i] -= r[i] * ox;
                }
            }
            (vx, vy, false)
        }
        None => {
            notes.push(format!("velocity over ground: differentiated from the positions {} (no velocity, speed-and-course or surge-and-sway columns)", d.how()));
            (d.of(x), d.of(y), true)
        }
    }
}

/// What each channel was read from, its unit and range, and how it was derived.
fn channel_infos(
    format: &Format,
    mapping: &BTreeMap<Channel, MappedColumn>,
    columns: &BTreeMap<Channel, Column>,
    t: &[f64],
) -> Vec<ChannelInfo> {
    let mut channels: Vec<ChannelInfo> = columns
        .iter()
        .map(|(&c, col)| {
            let (lo, hi) =
                col.values.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| (a.min(v), b.max(v)));
            let derived = match c {
                Channel::Time if format.rebuild_dt_s.is_some() => Some("rebuilt from the row index".to_string()),
                Channel::Rudder if format.rudder_flip_note.is_some() || mapping[&c].sign < 0.0 => {
                    Some("sign flipped".to_string())
                }
                _ => None,
            };
            ChannelInfo {
                channel: c.key().to_string(),
                column: col.label.clone(),
                unit: col.unit.to_string(),
                min: lo,
                max: hi,
                note: derived,
            }
        })
        .collect();
    if format.rebuild_dt_s.is_some() && !columns.contains_key(&Channel::Time) {
        channels.insert(
            0,
            ChannelInfo {
                channel: "time".into(),
                column: "-".into(),
                unit: "s".into(),
                min: t[0],
                max: t[t.len() - 1],
                note: Some("rebuilt from the row index".into()),
            },
        );
    }
    channels
}

/// An irregularly sampled record (steps scattering by more than [`IRREGULAR_STEP_FRACTION`] of
/// the median) resampled to the median step by linear interpolation.
fn resample_irregular(traces: Traces, median_dt: f64, repairs: &mut Vec<Repair>) -> Traces {
    let jitter = traces.t.windows(2).map(|w| ((w[1] - w[0]) - median_dt).abs()).fold(0.0, f64::max);
    if jitter <= IRREGULAR_STEP_FRACTION * median_dt {
        return traces;
    }
    let before = traces.t.len();
    let traces = traces.resampled(median_dt);
    repairs.push(Repair::new(
        "resampled",
        format!(
            "resampled to a uniform Δt = {median_dt} s by linear interpolation ({before} irregular rows, steps scattering up to {jitter:.4} s, to {} samples)",
            traces.t.len()
        ),
    ));
    traces
}

// ---------------------------------------------------------------------------------------------
// Plausibility: bounds every channel must keep, and rates that must agree with their angles

/// A step of a channel is a jump when it exceeds its physical rate by more than this many times
/// the record's own step noise (besides a floor and the printed resolution): Gaussian noise never
/// reaches 8σ in a record; a spike of a sensor or a transmission does.
const NOISE_STEPS: f64 = 8.0;
/// A value is beyond a bound when it exceeds it by more than this many times its sample noise.
const RANGE_NOISE_SIGMAS: f64 = 6.0;
/// No ship sails faster than this over ground [m/s] (58 kn; the fastest displacement ships in
/// trials make about 35 kn, 18 m/s): a position step or a velocity beyond it is a jump.
const MAX_SPEED_MPS: f64 = 30.0;
/// Within a record, the speed over ground stays below this multiple of its median (a hard turn
/// loses 60–70 % of the approach speed, so the approach speed may be 3.3 × a turning record's
/// median; the synthetic turning circles reach 3.2 ×)…
const SPEED_MEDIAN_FACTOR: f64 = 8.0;
/// …or this [m/s], whichever is more (a stopping trial continued at rest has a median near 0).
const SPEED_RELATIVE_FLOOR_MPS: f64 = 10.0;
/// WGS 84 equatorial radius \[m\]: a printed latitude or longitude step as a distance.
const EARTH_RADIUS_M: f64 = 6_378_137.0;
/// Beyond this heel \[deg\] the ship has capsized: not a trial record.
const MAX_HEEL_DEG: f64 = 90.0;
/// No ship rolls faster than this [deg/s]: 15° of amplitude at a 3 s period, the short roll
/// period of a Froude-scaled model (full-scale ships roll below 5 °/s in manoeuvres).
const MAX_ROLL_RATE_DEGPS: f64 = 30.0;
/// Roll steps up to this size are never jumps \[deg\].
const ROLL_JUMP_FLOOR_DEG: f64 = 1.0;
/// No steering gear moves the rudder faster than this [deg/s]: twice the 15.8 °/s of the
/// Froude-scaled 7 m KVLCC2 model; full-scale gears move 2.3–7 °/s.
const MAX_RUDDER_RATE_DEGPS: f64 = 30.0;
/// Rudder steps up to this size are never jumps \[deg\].
const RUDDER_JUMP_FLOOR_DEG: f64 = 2.0;
/// The propeller speed stays below this multiple of its reference (the ship's approach rpm, or
/// the record's median): an engine's maximum is 1.05 × its MCR speed, about 1.75 × an approach
/// speed run at 60 % of it, and a load-limited engine's turn runs at 0.74 × the approach rpm (the
/// synthetic Aida turning circles: maximum 1.35 × median). A unit read wrong is 60 ×.
const RPM_FACTOR: f64 = 3.0;
/// The propeller speed changes by at most this fraction of its reference per second, and by this
/// fraction in any one step (the inertia of shaft and propeller; a governor changes 1 % per s).
const RPM_RATE_FRACTION_PER_S: f64 = 0.5;
const RPM_STEP_FRACTION: f64 = 0.1;
/// A displacement ship does not turn at |r| L/U > 2 (L/R > 2: a path radius below L/2); with U
/// the record's median speed, which a turn's speed loss puts below the speed at the highest
/// rate, the bound is 3.
const MAX_YAW_RATE_NONDIMENSIONAL: f64 = 3.0;
/// The yaw-rate bound is at least this [deg/s] (a record at rest: thrusters turn a ship at
/// about 0.5 °/s).
const MIN_YAW_RATE_BOUND_DEGPS: f64 = 1.0;
/// No trial is run in a wind above this [m/s] (hurricane force is 33 m/s).
const MAX_WIND_SPEED_MPS: f64 = 75.0;
/// A rate column agrees with its angle's rate of change when the two, smoothed alike, are
/// correlated by at least this much (in sign) …
const CONCLUSIVE_CORRELATION: f64 = 0.7;
/// … and their RMS values are within this factor of each other (a unit read wrong is a factor
/// of 57.3 or 60; noise on the angle makes the ratio less than 1, by 10 % at trial noise).
const MAX_RATE_RATIO: f64 = 3.0;
/// Fewer samples than this, or a record shorter than 4 smoothing widths, are not checked.
const CONSISTENCY_MIN_SAMPLES: usize = 20;

/// A record whose median speed is within this range of the ship's approach speed is at the
/// ship's scale: a turning record runs at 0.3–0.5 of it, a trial at half or twice its service
/// speed is ordinary, and a Froude-scaled model test differs by √λ = 4.5–10 (λ = 20–100).
const SAME_SCALE_SPEED_RATIO: (f64, f64) = (0.2, 3.0);

/// Whether the record's median speed says it is at the ship's scale (true without a ship or a
/// speed to tell).
fn at_ship_scale(median_speed: Option<f64>, limits: &ShipLimits) -> bool {
    match (median_speed, limits.approach_mps.filter(|&u0| u0 > 0.0)) {
        (Some(u), Some(u0)) => (SAME_SCALE_SPEED_RATIO.0..=SAME_SCALE_SPEED_RATIO.1).contains(&(u / u0)),
        _ => true,
    }
}

/// The number `v` as a message shows it: six decimals at most, trailing zeros dropped (the
/// float noise of a parsed or converted value, 70.10000000000001, is not the file's).
fn display_number(v: f64) -> String {
    if v != 0.0 && (v.abs() < 1e-3 || v.abs() >= 1e12) {
        return format!("{v:.3e}");
    }
    let s = format!("{v:.6}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" { "0".into() } else { s.to_string() }
}

/// `v` rounded to `digits` significant digits, as a message shows it.
fn significant(v: f64, digits: i32) -> String {
    if v == 0.0 || !v.is_finite() {
        return display_number(v);
    }
    let scale = 10f64.powi(digits - 1 - v.abs().log10().floor() as i32);
    let r = (v * scale).round() / scale;
    if r.abs() >= 1e6 { format!("{r:.1e}") } else { display_number(r) }
}

/// One unit in the last printed digit of a number: `1.08E+03` → 10, `0.25` → 0.01, `12` → 1. A
/// quantised channel (MARIN files have three significant digits) steps by it without moving.
fn printed_resolution(cell: &str) -> f64 {
    let s = cell.trim().trim_matches('"');
    let (mantissa, exponent) = match s.find(['e', 'E']) {
        Some(i) => (&s[..i], s[i + 1..].parse::<i32>().unwrap_or(0)),
        None => (s, 0),
    };
    let decimals = mantissa.find('.').map_or(0, |d| mantissa.len() - d - 1) as i32;
    10f64.powi(exponent - decimals)
}

/// The number of fields up to the last non-empty one.
fn filled_width<S: AsRef<str>>(cells: &[S]) -> usize {
    cells.iter().rposition(|c| !c.as_ref().trim().is_empty()).map_or(0, |i| i + 1)
}

/// The first two fields (0-based) of a header with the same non-empty name.
fn duplicated_name(names: &[String]) -> Option<(usize, usize)> {
    names
        .iter()
        .enumerate()
        .filter(|(_, n)| !n.is_empty())
        .find_map(|(j, n)| names[..j].iter().position(|m| m == n).map(|i| (i, j)))
}

/// The delimiter that would split a header read as one field (a record has several channels, so
/// a one-field header is read with the wrong delimiter).
fn other_delimiter(names: &[String], delimiter: Delimiter) -> Option<Delimiter> {
    if filled_width(names) != 1 {
        return None;
    }
    [Delimiter::Semicolon, Delimiter::Tab, Delimiter::Comma]
        .into_iter()
        .find(|&d| d != delimiter && d.split(&names[0]).len() > 1)
}

/// Median of `v` (0 for none).
fn median_of(v: &[f64]) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    s[s.len() / 2]
}

/// Robust standard deviation of the step-to-step noise of `v`, from the median absolute second
/// difference (white noise σ: second differences √6 σ, steps √2 σ): a spike or a manoeuvre's few
/// corners do not raise it, and a quantised channel that mostly holds has none.
fn step_noise(v: &[f64]) -> f64 {
    if v.len() < 3 {
        return 0.0;
    }
    let d2: Vec<f64> = v.windows(3).map(|w| (w[2] - 2.0 * w[1] + w[0]).abs()).collect();
    1.4826 * median_of(&d2) / 3f64.sqrt()
}

/// Robust standard deviation of the sample noise of `v` (white noise: steps are √2 of it).
pub(crate) fn sample_noise(v: &[f64]) -> f64 {
    step_noise(v) / 2f64.sqrt()
}

/// The first step of `v` larger than `rate` × its time step plus `floor`, both values' printed
/// resolution `res` and [`NOISE_STEPS`] × the record's step noise; the index after the step.
fn first_jump(t: &[f64], v: &[f64], res: &[f64], rate: f64, floor: f64) -> Option<usize> {
    let slack = floor + NOISE_STEPS * step_noise(v);
    (1..v.len()).find(|&i| (v[i] - v[i - 1]).abs() > rate * (t[i] - t[i - 1]) + slack + res[i] + res[i - 1])
}

/// The least-squares slope of `v` over ±`h` of each sample (at least 2 samples either side), by
/// running sums: the same differentiating filter for both sides of a comparison.
fn windowed_slope(t: &[f64], v: &[f64], h: f64) -> Vec<f64> {
    let n = v.len();
    let t0 = t[0];
    let mut sums = vec![[0.0f64; 5]; n + 1];
    for i in 0..n {
        let s = t[i] - t0;
        let p = sums[i];
        sums[i + 1] = [p[0] + 1.0, p[1] + s, p[2] + v[i], p[3] + s * s, p[4] + s * v[i]];
    }
    let (mut lo, mut hi) = (0, 0);
    (0..n)
        .map(|i| {
            while t[lo] < t[i] - h {
                lo += 1;
            }
            while hi < n && t[hi] <= t[i] + h {
                hi += 1;
            }
            let (a, b) = (lo.min(i.saturating_sub(2)), hi.max((i + 3).min(n)));
            let w: Vec<f64> = (0..5).map(|k| sums[b][k] - sums[a][k]).collect();
            let det = w[0] * w[3] - w[1] * w[1];
            if det > 0.0 { (w[0] * w[4] - w[1] * w[2]) / det } else { 0.0 }
        })
        .collect()
}

/// Half-width \[s\] of the smoothing for the rate-against-angle checks: twice the
/// differentiation's (0.1 L/U) when known, at least 2 s and 10 steps (so that a trial's heading
/// noise at 10 Hz, differentiated, stays well below a manoeuvre's rates).
fn consistency_half_width(t: &[f64], differentiation: Option<f64>) -> f64 {
    let steps: Vec<f64> = t.windows(2).map(|w| w[1] - w[0]).collect();
    (2.0 * differentiation.unwrap_or(0.0)).max(2.0).max(10.0 * median_of(&steps))
}

/// What a rate that is `ratio` × its angle's rate of change suggests.
fn ratio_hint(ratio: f64, rate: &Column, angle: &Column) -> String {
    let near = |x: f64| (ratio / x - 1.0).abs() < 0.2;
    let deg = 180.0 / PI;
    let rate_is = |u: &str| rate.unit == u;
    if near(1.0 / deg) && rate_is("deg/s") {
        format!(": is `{}` in rad/s (it is read as deg/s)?", rate.label)
    } else if near(deg) && rate_is("rad/s") {
        format!(": is `{}` in deg/s (it is read as rad/s)?", rate.label)
    } else if near(1.0 / deg) || near(deg) {
        format!(
            ": a factor of 180/π — a column in degrees read as radians or the other way (`{}` is read as {}, `{}` as {})",
            rate.label, rate.unit, angle.label, angle.unit
        )
    } else if near(60.0) || near(1.0 / 60.0) {
        format!(": a factor of 60 — is `{}` per minute or per second (it is read as {})?", rate.label, rate.unit)
    } else {
        format!(": check the units of `{}` ({}) and `{}` ({})", rate.label, rate.unit, angle.label, angle.unit)
    }
}

/// The record as read, for the plausibility checks' messages.
struct Checks<'a> {
    file: &'a str,
    t: &'a [f64],
    /// File line of each row.
    lines: &'a [usize],
    columns: &'a BTreeMap<Channel, Column>,
}

impl Checks<'_> {
    fn col(&self, c: Channel) -> Option<String> {
        self.columns.get(&c).map(|k| format!("`{}` ({})", k.label, c.key()))
    }

    fn at(&self, i: usize, c: Channel, message: String) -> DataError {
        err(self.file, Some(self.lines[i]), self.col(c), message)
    }

    /// Heel within ±90° and no faster than any ship rolls.
    fn roll(&self, rc: &Column, phi: &[f64]) -> Result<(), DataError> {
        if let Some(i) = phi.iter().position(|a| a.abs() > MAX_HEEL_DEG.to_radians()) {
            return Err(self.at(
                i,
                Channel::Roll,
                format!(
                    "implausible value: heel {} is beyond {MAX_HEEL_DEG}° (a capsized ship is not a trial record: a spike, or the roll in another unit?)",
                    rc.show(phi[i])
                ),
            ));
        }
        let floor = ROLL_JUMP_FLOOR_DEG.to_radians();
        if let Some(i) = first_jump(self.t, phi, &rc.resolution_si(), MAX_ROLL_RATE_DEGPS.to_radians(), floor) {
            let (d, dt) = (phi[i] - phi[i - 1], self.t[i] - self.t[i - 1]);
            return Err(self.at(
                i,
                Channel::Roll,
                format!(
                    "implausible value: the heel jumps {:.1}° in {dt:.3} s from line {} ({:.0} °/s; more than the {MAX_ROLL_RATE_DEGPS} °/s a ship rolls and the record's noise)",
                    d.to_degrees(),
                    self.lines[i - 1],
                    (d / dt).to_degrees().abs()
                ),
            ));
        }
        Ok(())
    }

    /// Propeller speed without spikes or jumps against the record's own median, and below
    /// [`RPM_FACTOR`] × the ship's approach rpm when the record is at the ship's scale.
    fn propeller(&self, n: &[f64], limits: &ShipLimits, ship_scale: bool) -> Result<(), DataError> {
        let pc = &self.columns[&Channel::Propeller];
        let median = median_of(n);
        let noise = RANGE_NOISE_SIGMAS * sample_noise(n);
        if median > 0.0 {
            let what = format!("the record's median ({})", pc.show_about(median));
            if let Some(i) = n.iter().position(|&v| v > RPM_FACTOR * median + noise) {
                return Err(self.at(
                    i,
                    Channel::Propeller,
                    format!(
                        "implausible value: propeller speed {} is {}× {what}, more than {RPM_FACTOR}× (a spike?)",
                        pc.show(n[i]),
                        significant(n[i] / median, 2)
                    ),
                ));
            }
            let rate = RPM_RATE_FRACTION_PER_S * median;
            if let Some(i) = first_jump(self.t, n, &pc.resolution_si(), rate, RPM_STEP_FRACTION * median) {
                let dt = self.t[i] - self.t[i - 1];
                return Err(self.at(
                    i,
                    Channel::Propeller,
                    format!(
                        "implausible value: the propeller speed jumps from {} to {} in {dt:.3} s from line {} (more than {RPM_STEP_FRACTION} + {RPM_RATE_FRACTION_PER_S} per second of {what}, beyond the record's noise: a shaft and propeller do not change speed so fast)",
                        pc.show(n[i - 1]),
                        pc.show(n[i]),
                        self.lines[i - 1]
                    ),
                ));
            }
        }
        let Some(approach) = limits.approach_rps.filter(|&a| a > 0.0 && ship_scale) else { return Ok(()) };
        if let Some(i) = n.iter().position(|&v| v > RPM_FACTOR * approach + noise) {
            return Err(self.at(
                i,
                Channel::Propeller,
                format!(
                    "implausible value: propeller speed {} is {}× the approach propeller speed of {} ({}), more than {RPM_FACTOR}× at the speed the record runs at: is the propeller speed in another unit (rev/s read as rpm is 1/60, rpm read as rev/s 60×)?",
                    pc.show(n[i]),
                    significant(n[i] / approach, 2),
                    limits.name.as_deref().unwrap_or("the ship"),
                    pc.show_about(approach)
                ),
            ));
        }
        Ok(())
    }

    /// No position jump implies a speed beyond what a ship does; the speed bound [m/s].
    fn positions(&self, x: &[f64], y: &[f64], res: &[f64], median_speed: Option<f64>) -> Result<f64, DataError> {
        let (cx, cy) = if self.columns.contains_key(&Channel::X) {
            (Channel::X, Channel::Y)
        } else {
            (Channel::Lat, Channel::Lon)
        };
        let u = median_speed.unwrap_or(0.0);
        if u > MAX_SPEED_MPS {
            return Err(err(
                self.file,
                self.lines.first().copied(),
                self.col(cx),
                format!(
                    "implausible value: the positions move at a median {} m/s, more than any ship's {MAX_SPEED_MPS} m/s: are they in another unit?",
                    display_number(u.round())
                ),
            ));
        }
        let bound = (SPEED_MEDIAN_FACTOR * u).clamp(SPEED_RELATIVE_FLOOR_MPS, MAX_SPEED_MPS);
        let slack = NOISE_STEPS * step_noise(x).hypot(step_noise(y));
        for i in 1..x.len() {
            let (dx, dy, dt) = (x[i] - x[i - 1], y[i] - y[i - 1], self.t[i] - self.t[i - 1]);
            let d = dx.hypot(dy);
            if d > bound * dt + slack + res[i] + res[i - 1] {
                return Err(self.at(
                    i,
                    if dx.abs() >= dy.abs() { cx } else { cy },
                    format!(
                        "implausible value: the position jumps {} m in {dt:.3} s from line {} ({} m/s; more than the {bound:.1} m/s a ship makes here — {SPEED_MEDIAN_FACTOR}× the record's median speed {u:.2} m/s, at least {SPEED_RELATIVE_FLOOR_MPS} and at most {MAX_SPEED_MPS} m/s — and the record's noise)",
                        significant(d, 4),
                        self.lines[i - 1],
                        significant(d / dt, 3)
                    ),
                ));
            }
        }
        Ok(bound)
    }

    /// Velocity columns within the speed bound, the wind within any trial's.
    fn speeds(&self, max_speed: f64) -> Result<(), DataError> {
        let channels = [Channel::Sog, Channel::Vx, Channel::Vy, Channel::U, Channel::V, Channel::WindSpeed];
        for c in channels {
            let Some(col) = self.columns.get(&c) else { continue };
            let v = col.si();
            let limit = if c == Channel::WindSpeed { MAX_WIND_SPEED_MPS } else { max_speed };
            let res = col.resolution_si();
            let slack = RANGE_NOISE_SIGMAS * sample_noise(&v);
            if let Some(i) = (0..v.len()).find(|&i| v[i].abs() > limit + slack + res[i]) {
                let what = if c == Channel::WindSpeed { "any trial's wind" } else { "the speed a ship makes here" };
                return Err(self.at(
                    i,
                    c,
                    format!(
                        "implausible value: {} is more than {what} ({} m/s; a spike, or another unit?)",
                        col.show(v[i]),
                        display_number(limit)
                    ),
                ));
            }
        }
        Ok(())
    }

    /// Yaw and roll rate columns within what a ship does.
    fn rate_columns(&self, lpp_m: Option<f64>, median_speed: Option<f64>, max_yaw: f64) -> Result<(), DataError> {
        if let Some(col) = self.columns.get(&Channel::YawRate) {
            let r = col.si();
            let (bound, why) = match (lpp_m, median_speed) {
                (Some(l), Some(u)) if u > 0.0 => (
                    (MAX_YAW_RATE_NONDIMENSIONAL * u / l).max(MIN_YAW_RATE_BOUND_DEGPS.to_radians()),
                    format!(
                        "|r| L/U = {MAX_YAW_RATE_NONDIMENSIONAL} with L = {l} m and the record's median speed U = {u:.2} m/s, or at least {MIN_YAW_RATE_BOUND_DEGPS} °/s (a displacement ship turns at |r| L/U < 2; or is L of another scale than the record?)"
                    ),
                ),
                _ => (max_yaw, "the limit a ship turns at (validation.max_yaw_rate_degps)".to_string()),
            };
            let (res, slack) = (col.resolution_si(), RANGE_NOISE_SIGMAS * sample_noise(&r));
            if let Some(i) = (0..r.len()).find(|&i| r[i].abs() > bound + slack + res[i]) {
                return Err(self.at(
                    i,
                    Channel::YawRate,
                    format!(
                        "implausible value: yaw rate {} is beyond {:.2} °/s, {why}: a spike, or the rate in another unit?",
                        col.show(r[i]),
                        bound.to_degrees()
                    ),
                ));
            }
        }
        if let Some(col) = self.columns.get(&Channel::RollRate) {
            let p = col.si();
            let (res, slack) = (col.resolution_si(), RANGE_NOISE_SIGMAS * sample_noise(&p));
            let bound = MAX_ROLL_RATE_DEGPS.to_radians();
            if let Some(i) = (0..p.len()).find(|&i| p[i].abs() > bound + slack + res[i]) {
                return Err(self.at(
                    i,
                    Channel::RollRate,
                    format!(
                        "implausible value: roll rate {} is beyond the {MAX_ROLL_RATE_DEGPS} °/s a ship rolls: a spike, or the rate in another unit?",
                        col.show(p[i])
                    ),
                ));
            }
        }
        Ok(())
    }

    /// A rate column against the rate of change of its angle: both smoothed by one filter (the
    /// rate integrated, then both differentiated over ±`h`), they must agree in sign and size
    /// wherever the angle changes enough to tell (their correlation is high). A record too short
    /// or too quiet to tell is not judged.
    fn rate_matches_angle(
        &self,
        rate_c: Channel,
        rate: &[f64],
        angle_c: Channel,
        angle: &[f64],
        h: f64,
        header_line: Option<usize>,
    ) -> Result<(), DataError> {
        let (t, n) = (self.t, rate.len());
        if n < CONSISTENCY_MIN_SAMPLES || t[n - 1] - t[0] < 4.0 * h {
            return Ok(());
        }
        let mut integral = vec![0.0; n];
        for i in 1..n {
            integral[i] = integral[i - 1] + 0.5 * (rate[i] + rate[i - 1]) * (t[i] - t[i - 1]);
        }
        let (a, b) = (windowed_slope(t, &integral, h), windowed_slope(t, angle, h));
        let (ab, aa, bb) =
            a.iter().zip(&b).fold((0.0, 0.0, 0.0), |(s, p, q), (x, y)| (s + x * y, p + x * x, q + y * y));
        if !(aa > 0.0 && bb > 0.0) {
            return Ok(());
        }
        let (correlation, ratio) = (ab / (aa * bb).sqrt(), (aa / bb).sqrt());
        let (rc, ac) = (&self.columns[&rate_c], &self.columns[&angle_c]);
        let (rate_name, angle_name) = (rate_c.key().replace('_', " "), angle_c.key());
        let whole = format!("over the record, smoothed over ±{h:.1} s");
        let message = if correlation <= -CONCLUSIVE_CORRELATION {
            format!(
                "the {rate_name} has the opposite sign of the {angle_name}'s rate of change (correlation {correlation:.2} {whole}): one of `{}` and `{}` has its sign flipped (`sign` in a format file or --map)",
                rc.label, ac.label
            )
        } else if correlation >= CONCLUSIVE_CORRELATION && !(1.0 / MAX_RATE_RATIO..=MAX_RATE_RATIO).contains(&ratio) {
            let size = if ratio >= 1.0 {
                format!("{}×", significant(ratio, 2))
            } else {
                format!("1/{} of", significant(1.0 / ratio, 2))
            };
            format!(
                "the {rate_name} is about {size} the {angle_name}'s rate of change (RMS {whole}, correlation {correlation:.2}){}",
                ratio_hint(ratio, rc, ac)
            )
        } else {
            return Ok(());
        };
        Err(err(self.file, header_line, self.col(rate_c), message))
    }
}

/// Half a unit in the last place of `v` printed with `digits` significant digits.
fn half_ulp(v: f64, digits: u32) -> f64 {
    if v == 0.0 {
        return 0.0;
    }
    0.5 * 10f64.powi(v.abs().log10().floor() as i32 - (digits as i32 - 1))
}

/// The manoeuvre a MARIN title line names: "Turning / Pull-out manoeuvring for KVLCC2 : 35 (deg)",
/// "Zig-zag manoeuvring for KVLCC2 : 10 / -10".
fn marin_manoeuvre(title: &str) -> Option<Manoeuvre> {
    let (what, angles) = title.rsplit_once(':')?;
    let first: f64 = angles.split('/').next()?.trim().trim_end_matches("(deg)").trim().parse().ok()?;
    let lower = what.to_lowercase();
    if lower.contains("zig") {
        Some(Manoeuvre::Zigzag { rudder_deg: first.abs(), heading_deg: first.abs() })
    } else if lower.contains("turning") {
        Some(Manoeuvre::Turning { rudder_deg: first.abs() })
    } else {
        None
    }
}

/// North and east of (`lat`, `lon`) from (`lat0`, `lon0`) in the local tangent plane there (WGS 84,
/// through earth-centred coordinates; the height is taken as zero) \[m\].
pub fn local_tangent_plane(lat0: f64, lon0: f64, lat: f64, lon: f64) -> (f64, f64) {
    const A: f64 = 6_378_137.0;
    const F: f64 = 1.0 / 298.257_223_563;
    let e2 = F * (2.0 - F);
    let ecef = |la: f64, lo: f64| {
        let n = A / (1.0 - e2 * la.sin().powi(2)).sqrt();
        (n * la.cos() * lo.cos(), n * la.cos() * lo.sin(), n * (1.0 - e2) * la.sin())
    };
    let (x0, y0, z0) = ecef(lat0, lon0);
    let (x1, y1, z1) = ecef(lat, lon);
    let (dx, dy, dz) = (x1 - x0, y1 - y0, z1 - z0);
    let east = -lon0.sin() * dx + lon0.cos() * dy;
    let north = -lat0.sin() * lon0.cos() * dx - lat0.sin() * lon0.sin() * dy + lat0.cos() * dz;
    (north, east)
}

/// The record's median speed over ground [m/s], of 1 s chords (robust to the noise of single
/// fixes and to a spike); `None` for a record shorter than 1 s. The half-width of the
/// differentiation is 0.1 L/U with it (a choice: short against a manoeuvre's time scale of several
/// L/U, long against the 0.1 s of a fix).
fn median_chord_speed(t: &[f64], x: &[f64], y: &[f64]) -> Option<f64> {
    let mut speeds = Vec::new();
    let mut j = 0;
    for i in 0..t.len() {
        while j < t.len() && t[j] < t[i] + 1.0 {
            j += 1;
        }
        if j < t.len() {
            speeds.push((x[j] - x[i]).hypot(y[j] - y[i]) / (t[j] - t[i]));
        }
    }
    speeds.sort_by(f64::total_cmp);
    speeds.get(speeds.len() / 2).copied()
}

/// The slope of a least-squares quadratic through the samples within ±`half_width` of each one
/// (one-sided at the ends; at least 5 samples): a differentiating filter of known width.
pub fn local_slope(t: &[f64], v: &[f64], half_width: f64) -> Vec<f64> {
    let n = v.len();
    if n < 3 {
        return central_difference(t, v);
    }
    let (mut lo, mut hi) = (0, 0);
    (0..n)
        .map(|i| {
            while t[lo] < t[i] - half_width {
                lo += 1;
            }
            while hi < n && t[hi] <= t[i] + half_width {
                hi += 1;
            }
            let (mut a, mut b) = (lo, hi);
            while b - a < 5 && (a > 0 || b < n) {
                a = a.saturating_sub(1);
                if b - a < 5 && b < n {
                    b += 1;
                }
            }
            quadratic_slope(&t[a..b], &v[a..b], t[i]).unwrap_or_else(|| central_difference(&t[a..b], &v[a..b])[i - a])
        })
        .collect()
}

/// Central differences (one-sided at the ends).
pub fn central_difference(t: &[f64], v: &[f64]) -> Vec<f64> {
    let n = v.len();
    if n < 2 {
        return vec![0.0; n];
    }
    (0..n)
        .map(|i| {
            let (a, b) = (i.saturating_sub(1), (i + 1).min(n - 1));
            (v[b] - v[a]) / (t[b] - t[a])
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn header_names_give_channel_and_unit() {
        assert_eq!(infer_channel("heading_deg"), Some((Channel::Heading, Some("deg".into()))));
        assert_eq!(infer_channel("yaw_rate_degps"), Some((Channel::YawRate, Some("degps".into()))));
        assert_eq!(infer_channel("rudder_order_deg"), Some((Channel::RudderOrder, Some("deg".into()))));
        assert_eq!(infer_channel("Roll [deg]"), Some((Channel::Roll, Some("deg".into()))));
        assert_eq!(infer_channel("rpm"), Some((Channel::Propeller, Some("rpm".into()))));
        assert_eq!(infer_channel("t_s"), Some((Channel::Time, Some("s".into()))));
        assert_eq!(infer_channel("depth_m"), None);
    }

    #[test]
    fn units_convert_to_si_and_reject_the_wrong_dimension() {
        assert_eq!(parse_unit("kn", Dimension::Speed).unwrap().0, 1852.0 / 3600.0);
        assert!((parse_unit("°/s", Dimension::AngularRate).unwrap().0 - PI / 180.0).abs() < 1e-15);
        assert_eq!(parse_unit("rpm", Dimension::Rotation).unwrap().0, 1.0 / 60.0);
        let e = parse_unit("kn", Dimension::Angle).unwrap_err();
        assert!(e.contains("`kn` does not parse as an angle unit"), "{e}");
    }

    #[test]
    fn tangent_plane_distances_match_the_radii_of_curvature() {
        // One arc-minute north is M dφ, one east N cos φ dλ (WGS 84 radii of curvature at 57.7° N:
        // M ≈ 6.3810e6 m, N ≈ 6.3937e6 m); the plane's curvature drop over 1 km is ~0.08 m.
        let (a, e2) = (6_378_137.0f64, 0.006_694_379_990_14);
        let lat0 = 57.7f64.to_radians();
        let w = (1.0 - e2 * lat0.sin().powi(2)).sqrt();
        let (m, n) = (a * (1.0 - e2) / w.powi(3), a / w);
        let arcmin = (1.0f64 / 60.0).to_radians();
        let (north, east) = local_tangent_plane(lat0, 0.2, lat0 + arcmin, 0.2);
        assert!((north - m * arcmin).abs() < 0.01 && east.abs() < 1e-6, "{north} {east}");
        let (north, east) = local_tangent_plane(lat0, 0.2, lat0, 0.2 + arcmin);
        assert!((east - n * lat0.cos() * arcmin).abs() < 0.01 && north.abs() < 0.2, "{north} {east}");
    }

    #[test]
    fn antenna_offset_and_wrap_are_repaired_and_listed() {
        // Heading 090° (east) wrapping through 360 → 0 is not a jump; an antenna 50 m forward.
        let mut text = String::from("t_s,x_m,y_m,heading_deg,roll_deg,rudder_deg,rpm\n");
        for i in 0..20 {
            let h = (358.0 + 0.5 * i as f64) % 360.0;
            text.push_str(&format!("{i},{},{},{h},0,0,60\n", 5.0 * i as f64, 0.0));
        }
        let mut f = Format::builtin("csv").unwrap();
        f.antenna_m = Some((50.0, 0.0));
        let m = import_text("mem.csv", &text, &f, &ShipLimits::default()).expect("imports");
        assert!(m.repairs.iter().any(|r| r.kind == "heading_unwrapped"));
        assert!(m.repairs.iter().any(|r| r.kind == "antenna_to_midship"));
        let last = m.traces.psi.len() - 1;
        assert!((m.traces.psi[last].to_degrees() - 367.5).abs() < 1e-9);
        // At heading 358° the antenna is 50 m ahead, almost due north: midship lies south of it.
        assert!(m.traces.x.iter().all(|x| x.is_finite()));
        assert!((m.traces.x[0]).abs() < 1e-12);
    }

    #[test]
    fn printed_resolution_is_one_unit_of_the_last_digit() {
        assert_eq!(printed_resolution("1.08E+03"), 10.0);
        assert!((printed_resolution("-2.80E-03") - 1e-5).abs() < 1e-18);
        assert!((printed_resolution("0.25") - 0.01).abs() < 1e-15);
        assert_eq!(printed_resolution("12"), 1.0);
        assert_eq!(printed_resolution("1e9"), 1e9);
    }

    #[test]
    fn a_spike_printed_coarsely_gets_no_credit_for_its_resolution() {
        // `1e9` prints with a resolution of 1e9; credited at most the column's typical one or
        // 1 % of the value, it is not within its resolution of its neighbours.
        let c = Column {
            label: "x_m".into(),
            unit: "m",
            factor: 1.0,
            values: vec![1.0, 2.0, 1e9, 4.0],
            resolution: vec![0.1, 0.1, 1e9, 0.1],
        };
        assert_eq!(c.resolution_si()[2], 1e7);
        assert_eq!(c.resolution_si()[0], 0.1);
    }

    #[test]
    fn numbers_in_messages_have_no_float_noise() {
        assert_eq!(display_number(70.10000000000001), "70.1");
        assert_eq!(display_number(70.0), "70");
        assert_eq!(display_number(-0.0000001), "-1.000e-7");
        assert_eq!(significant(12172806.5, 2), "1.2e7");
        assert_eq!(significant(82.150324, 4), "82.15");
    }

    #[test]
    fn step_noise_ignores_a_spike_and_a_quantised_hold() {
        let mut v: Vec<f64> = (0..200).map(|i| if i % 2 == 0 { 0.1 } else { -0.1 }).collect();
        let clean = step_noise(&v);
        v[100] = 1e9;
        assert!((step_noise(&v) - clean).abs() < 0.05 * clean, "{} vs {clean}", step_noise(&v));
        assert_eq!(step_noise(&[5.0; 50]), 0.0);
    }

    #[test]
    fn delimiters_are_detected_from_a_header_without_commas() {
        assert_eq!(Delimiter::Comma.detected("t_s;x_m;y_m"), Delimiter::Semicolon);
        assert_eq!(Delimiter::Comma.detected("t_s\tx_m\ty_m"), Delimiter::Tab);
        assert_eq!(Delimiter::Comma.detected("t_s,x_m;a"), Delimiter::Comma);
        assert_eq!(other_delimiter(&["t_s;x_m".into()], Delimiter::Comma), Some(Delimiter::Semicolon));
        assert_eq!(other_delimiter(&["t_s".into(), "x_m".into()], Delimiter::Comma), None);
    }

    #[test]
    fn a_rate_in_another_unit_than_its_angle_is_named() {
        // r = 0.5 °/s written in rad/s but read as deg/s, against a heading turning at 0.5 °/s.
        let t: Vec<f64> = (0..400).map(|i| 0.1 * i as f64).collect();
        let psi: Vec<f64> = t.iter().map(|&t| (10.0 * (t / 10.0).sin()).to_radians()).collect();
        let r_file: Vec<f64> = t.iter().map(|&t| (t / 10.0).cos().to_radians()).collect();
        let rate = |values: Vec<f64>| Column {
            label: "r_degps".into(),
            unit: "deg/s",
            factor: PI / 180.0,
            resolution: vec![1e-6; values.len()],
            values,
        };
        let heading = Column {
            label: "heading_deg".into(),
            unit: "deg",
            factor: PI / 180.0,
            values: psi.iter().map(|p| p.to_degrees()).collect(),
            resolution: vec![1e-6; 400],
        };
        let lines: Vec<usize> = (2..402).collect();
        let check = |r: Column| {
            let r_si = r.si();
            let columns = BTreeMap::from([(Channel::YawRate, r), (Channel::Heading, heading.clone())]);
            let c = Checks { file: "mem.csv", t: &t, lines: &lines, columns: &columns };
            c.rate_matches_angle(Channel::YawRate, &r_si, Channel::Heading, &psi, 2.0, Some(1))
        };
        let e = check(rate(r_file.clone())).expect_err("1/57").to_string();
        assert!(e.contains("about 1/57 of the heading's rate of change") && e.contains("in rad/s"), "{e}");
        assert!(check(rate(r_file.iter().map(|r| r.to_degrees()).collect())).is_ok());
        let e = check(rate(r_file.iter().map(|r| -r.to_degrees()).collect())).expect_err("sign").to_string();
        assert!(e.contains("opposite sign"), "{e}");
    }

    #[test]
    fn irregular_steps_are_resampled_and_listed() {
        let mut text = String::from("t_s,x_m,y_m,heading_deg,roll_deg,rudder_deg,rpm\n");
        let times = [0.0, 1.0, 2.2, 2.9, 4.0, 5.1, 6.0, 7.0, 8.3, 9.0, 10.0];
        for &t in &times {
            text.push_str(&format!("{t},{},0,0,0,0,60\n", 2.0 * t));
        }
        let m =
            import_text("mem.csv", &text, &Format::builtin("csv").unwrap(), &ShipLimits::default()).expect("imports");
        assert!(m.repairs.iter().any(|r| r.kind == "resampled"), "{:?}", m.repairs);
        assert!(m.traces.t.windows(2).all(|w| ((w[1] - w[0]) - 1.0).abs() < 1e-9));
        assert!((m.traces.x[5] - 10.0).abs() < 1e-9);
    }
}
