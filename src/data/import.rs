//! Import of measured manoeuvres: a delimited text file read through a [`Format`] (the built-in
//! MARIN SIMMAN format, the generic CSV whose header names carry the units, or a format file in
//! TOML), validated and converted to SI channels ([`Measured`]).
//!
//! Nothing is silently dropped: every repair (a flipped sign, a rebuilt time column, skipped rows,
//! an unwrapped heading, a resampled rate, a moved position reference) is listed in
//! [`Measured::repairs`]. Bad input is an [`DataError`] that names the file, the line and the
//! column (channel) at fault.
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
    /// Position sensor from midship: forward, to starboard [m].
    pub antenna_m: Option<(f64, f64)>,
    pub max_gap_s: Option<f64>,
    pub max_yaw_rate_radps: f64,
    pub max_rudder_rad: Option<f64>,
    /// Channels not mapped are looked for among the header names.
    pub infer_from_header: bool,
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

/// The SIMMAN ships named in MARIN title lines: name, L_pp [m], δ_max [deg] (DATA.md §3).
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
}

impl ShipLimits {
    pub fn of(ship: &crate::model::Ship) -> ShipLimits {
        ShipLimits { name: Some(ship.name.clone()), lpp_m: Some(ship.l), max_rudder_rad: Some(ship.rudder.max_rad) }
    }
}

/// A column of the file as found: its display name, values (already `sign × raw + offset`) and the
/// SI factor.
struct Column {
    label: String,
    unit: &'static str,
    factor: f64,
    values: Vec<f64>,
}

impl Column {
    fn si(&self) -> Vec<f64> {
        self.values.iter().map(|v| v * self.factor).collect()
    }
}

/// Where a channel was found: column index (0-based), its label, unit (if given), sign, offset.
type Mapped = (usize, String, Option<String>, f64, f64);

/// Reads and validates a measured file.
pub fn import(path: &Path, format: &Format, limits: &ShipLimits) -> Result<Measured, DataError> {
    let file = path.display().to_string();
    let bytes =
        std::fs::read(path).map_err(|e| err(&file, None, None, format!("cannot read the measured file: {e}")))?;
    let text = String::from_utf8_lossy(&bytes);
    import_text(&file, &text, format, limits)
}

/// Reads and validates measured-data text; `file` names it in errors.
pub fn import_text(file: &str, text: &str, format: &Format, limits: &ShipLimits) -> Result<Measured, DataError> {
    let lines: Vec<&str> = text.lines().collect();
    let mut repairs = Vec::new();
    let mut notes = format.notes.clone();

    // Title (MARIN line 2): the manoeuvre and the ship.
    let title =
        if format.marin_title { lines.get(1).map(|l| l.trim().to_string()).filter(|l| !l.is_empty()) } else { None };
    let mut manoeuvre = format.manoeuvre.clone();
    let mut lpp_m = limits.lpp_m.or(format.lpp_m);
    let mut max_rudder = limits.max_rudder_rad.or(format.max_rudder_rad);
    let mut rudder_limit_source = if limits.max_rudder_rad.is_some() {
        format!("the ship's maximum ({})", limits.name.as_deref().unwrap_or("ship file"))
    } else if format.max_rudder_rad.is_some() {
        "the format's validation.max_rudder_deg".to_string()
    } else {
        format!("the default limit {DEFAULT_MAX_RUDDER_DEG}° (no ship given)")
    };
    if let Some(t) = &title {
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
    let max_rudder = max_rudder.unwrap_or(DEFAULT_MAX_RUDDER_DEG.to_radians());

    // Header.
    let mut idx = format.skip_lines.min(lines.len());
    let is_comment = |l: &str| format.comment.as_deref().is_some_and(|c| l.trim_start().starts_with(c));
    let mut header: Option<(usize, Vec<String>)> = None;
    if format.header {
        while idx < lines.len() && (lines[idx].trim().is_empty() || is_comment(lines[idx])) {
            idx += 1;
        }
        let Some(line) = lines.get(idx) else {
            return Err(err(file, None, None, "no header line: the file has no lines after the skipped ones"));
        };
        header = Some((
            idx + 1,
            format.delimiter.split(line).into_iter().map(|s| s.trim_matches('"').to_string()).collect(),
        ));
        idx += 1;
    }

    // Which column holds each channel.
    let mut mapping: BTreeMap<Channel, Mapped> = BTreeMap::new();
    for (&c, spec) in &format.channels {
        let (i, label) = match (&spec.column, &header) {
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
        mapping.insert(c, (i, label, spec.unit.clone(), spec.sign, spec.offset));
    }
    // Header columns that look like a channel but whose unit does not parse for it.
    let mut misfits: BTreeMap<Channel, (String, String)> = BTreeMap::new();
    if format.infer_from_header
        && let Some((_, names)) = &header
    {
        for (i, name) in names.iter().enumerate() {
            if let Some((c, unit)) = infer_channel(name) {
                // A name that looks like a channel but carries no unit of its kind
                // (`rudder_x_n`, a force component) is not that channel.
                let fits = unit.as_ref().is_none_or(|u| parse_unit(u, c.dimension()).is_ok());
                if !fits {
                    misfits.entry(c).or_insert((name.clone(), unit.clone().unwrap_or_default()));
                } else if !mapping.contains_key(&c) && !mapping.values().any(|m| m.0 == i) {
                    mapping.insert(c, (i, name.clone(), unit, 1.0, 0.0));
                }
            }
        }
        let unused: Vec<&str> = names
            .iter()
            .enumerate()
            .filter(|(i, _)| !mapping.values().any(|m| m.0 == *i))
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
    let header_line = header.as_ref().map(|h| h.0);
    let have = |c: Channel| mapping.contains_key(&c);
    let missing = |what: &str| -> DataError {
        let found = header.as_ref().map(|(_, n)| format!(" (the header has: {})", n.join(", "))).unwrap_or_default();
        err(
            file,
            header_line,
            None,
            format!(
                "missing channel: no column for {what}{found}; map it in the format file's [channels] or with --map"
            ),
        )
    };
    // A required channel whose only candidate column has a unit that does not parse: say so.
    let misfit = |c: Channel| -> Option<DataError> {
        misfits.get(&c).map(|(name, unit)| {
            let why = parse_unit(unit, c.dimension()).err().unwrap_or_default();
            err(file, header_line, Some(format!("`{name}` ({})", c.key())), why)
        })
    };
    let required = [Channel::Heading, Channel::Roll, Channel::Rudder, Channel::Propeller];
    for c in required.into_iter().chain((format.rebuild_dt_s.is_none()).then_some(Channel::Time)) {
        if !have(c) {
            return Err(misfit(c).unwrap_or_else(|| missing(c.key())));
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

    // Units (from the format or the header name).
    let mut units: BTreeMap<Channel, (&'static str, f64)> = BTreeMap::new();
    for (&c, (_, label, unit, _, _)) in &mapping {
        let col = Some(format!("`{label}` ({})", c.key()));
        let Some(u) = unit.clone().or_else(|| infer_channel(label).and_then(|(_, u)| u)) else {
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

    // Rows.
    let mut columns: BTreeMap<Channel, Column> = mapping
        .iter()
        .map(|(&c, (_, label, _, _, _))| {
            (c, Column { label: label.clone(), unit: units[&c].0, factor: units[&c].1, values: Vec::new() })
        })
        .collect();
    let mut row_lines: Vec<usize> = Vec::new();
    let mut blank: Vec<usize> = Vec::new();
    for (k, line) in lines.iter().enumerate().skip(idx) {
        let n = k + 1;
        if is_comment(line) {
            continue;
        }
        let cells = format.delimiter.split(line);
        if cells.iter().all(|c| c.is_empty()) {
            blank.push(n);
            continue;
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
        for (&c, (i, label, _, sign, offset)) in &mapping {
            let col = || Some(format!("`{label}` ({})", c.key()));
            let cell = cells.get(*i).copied().unwrap_or("");
            if cell.is_empty() {
                let why = if *i >= cells.len() {
                    format!("the row has {} fields; column {} is missing", cells.len(), i + 1)
                } else {
                    "empty cell".into()
                };
                return Err(err(file, Some(n), col(), why));
            }
            let v: f64 = cell
                .trim_matches('"')
                .parse()
                .map_err(|_| err(file, Some(n), col(), format!("`{cell}` is not a number")))?;
            if !v.is_finite() {
                return Err(err(file, Some(n), col(), format!("`{cell}` is not a finite number (NaN or infinite)")));
            }
            columns.get_mut(&c).expect("every mapped channel has a column").values.push(sign * v + offset);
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
    let col_name = |c: Channel| columns.get(&c).map(|k| format!("`{}` ({})", k.label, c.key()));

    // Time.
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
                let rounding = format.time_significant_digits.map_or(0.0, |d| half_ulp(expect, d).max(half_ulp(tr, d)));
                let tol = rounding + 0.5 * dt;
                if (tr - expect).abs() > tol + 1e-12 {
                    return Err(err(
                        file,
                        Some(row_lines[i]),
                        col_name(Channel::Time),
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
        t = columns[&Channel::Time].si();
        for i in 1..rows {
            if !(t[i] > t[i - 1]) {
                return Err(err(
                    file,
                    Some(row_lines[i]),
                    col_name(Channel::Time),
                    format!(
                        "time not increasing: {} s after {} s on line {} (if the column is rounded, set time.rebuild_dt_s in a format file)",
                        t[i] / columns[&Channel::Time].factor,
                        t[i - 1] / columns[&Channel::Time].factor,
                        row_lines[i - 1]
                    ),
                ));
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
                    col_name(Channel::Time),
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
        repairs
            .push(Repair::new("time_rebased", format!("time rebased to start at 0 (the first row is at t = {t0} s)")));
    }

    // Heading: unwrap, then check for jumps.
    let hc = &columns[&Channel::Heading];
    let mut psi = hc.si();
    let mut wraps = 0usize;
    let mut shift = 0.0;
    let raw_psi = psi.clone();
    for i in 1..rows {
        let d = raw_psi[i] - raw_psi[i - 1];
        if d.abs() > PI {
            let k = (d / TAU).round();
            shift -= k * TAU;
            wraps += 1;
        }
        psi[i] = raw_psi[i] + shift;
    }
    let floor = HEADING_JUMP_FLOOR_DEG.to_radians();
    for i in 1..rows {
        let (d, dt) = (psi[i] - psi[i - 1], t[i] - t[i - 1]);
        if d.abs() > format.max_yaw_rate_radps * dt + floor {
            return Err(err(
                file,
                Some(row_lines[i]),
                col_name(Channel::Heading),
                format!(
                    "implausible value: the heading jumps {:.1}° in {dt:.3} s from line {} ({:.0} °/s; more than the {:.0} °/s a ship turns — validation.max_yaw_rate_degps)",
                    d.to_degrees(),
                    row_lines[i - 1],
                    (d / dt).to_degrees().abs(),
                    format.max_yaw_rate_radps.to_degrees()
                ),
            ));
        }
    }
    if wraps > 0 {
        repairs.push(Repair::new(
            "heading_unwrapped",
            format!("heading unwrapped: {wraps} wrap(s) through ±180°/360° removed"),
        ));
    }

    // Rudder.
    let rc = &columns[&Channel::Rudder];
    let delta = rc.si();
    let limit = max_rudder + RUDDER_LIMIT_TOLERANCE_DEG.to_radians();
    if let Some(i) = delta.iter().position(|d| d.abs() > limit) {
        return Err(err(
            file,
            Some(row_lines[i]),
            col_name(Channel::Rudder),
            format!(
                "implausible value: rudder {:.1}° is beyond {rudder_limit_source} of {:.1}° (by more than {RUDDER_LIMIT_TOLERANCE_DEG}°)",
                delta[i].to_degrees(),
                max_rudder.to_degrees()
            ),
        ));
    }
    if let Some(note) = &format.rudder_flip_note {
        repairs.push(Repair::new("rudder_sign_flipped", note.clone()));
    } else if format.channels.get(&Channel::Rudder).is_some_and(|s| s.sign < 0.0) {
        repairs.push(Repair::new(
            "rudder_sign_flipped",
            "rudder sign flipped as the format says (δ > 0 is starboard rudder in helmsman)",
        ));
    }
    let delta_order = columns.get(&Channel::RudderOrder).map(Column::si);
    let phi = columns[&Channel::Roll].si();
    let n = columns[&Channel::Propeller].si();
    if let Some(i) = n.iter().position(|v| *v < 0.0) {
        return Err(err(
            file,
            Some(row_lines[i]),
            col_name(Channel::Propeller),
            "implausible value: a negative propeller speed (astern manoeuvres are outside the model)",
        ));
    }

    // Position of the sensor, then of midship.
    let (mut x, mut y) = if positions_xy {
        (columns[&Channel::X].si(), columns[&Channel::Y].si())
    } else {
        let (lat, lon) = (columns[&Channel::Lat].si(), columns[&Channel::Lon].si());
        for (c, v, lim) in [(Channel::Lat, &lat, PI / 2.0), (Channel::Lon, &lon, 2.0 * PI)] {
            if let Some(i) = v.iter().position(|a| a.abs() > lim) {
                return Err(err(
                    file,
                    Some(row_lines[i]),
                    col_name(c),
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
        (xs, ys)
    };
    // Rates and velocities the file lacks are differentiated; with the ship's length known, by
    // a local quadratic fit over ±0.1 L/U (a central difference of a GPS fix or a gyro at 10 Hz
    // is mostly noise: 0.4 m of position noise is ±3 m/s).
    let half_width = lpp_m.and_then(|l| differentiation_half_width(&t, &x, &y, l));
    let how = match half_width {
        Some(h) => format!("by a local quadratic fit over ±{h:.2} s (0.1 L/U)"),
        None => "by central differences (no ship length to set a smoothing width)".to_string(),
    };
    let differentiate = |v: &[f64]| match half_width {
        Some(h) => local_slope(&t, v, h),
        None => central_difference(&t, v),
    };
    let r: Vec<f64> = columns.get(&Channel::YawRate).map(Column::si).unwrap_or_else(|| {
        notes.push(format!("yaw rate: differentiated from the heading {how} (no yaw-rate column)"));
        differentiate(&psi)
    });
    let p: Vec<f64> = columns.get(&Channel::RollRate).map(Column::si).unwrap_or_else(|| {
        notes.push(format!("roll rate: differentiated from the roll angle {how} (no roll-rate column)"));
        differentiate(&phi)
    });
    // Velocity over ground of the sensor, earth-fixed.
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
    let velocity_from_positions = ground.is_none();
    let (vx, vy) = match ground {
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
            (vx, vy)
        }
        None => {
            notes.push(format!("velocity over ground: differentiated from the positions {how} (no velocity, speed-and-course or surge-and-sway columns)"));
            (differentiate(&x), differentiate(&y))
        }
    };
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

    let mut channels: Vec<ChannelInfo> = columns
        .iter()
        .map(|(&c, col)| {
            let (lo, hi) =
                col.values.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| (a.min(v), b.max(v)));
            let derived = match c {
                Channel::Time if format.rebuild_dt_s.is_some() => Some("rebuilt from the row index".to_string()),
                Channel::Rudder if format.rudder_flip_note.is_some() || mapping[&c].3 < 0.0 => {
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
    if format.rebuild_dt_s.is_some() && !have(Channel::Time) {
        channels.insert(
            0,
            ChannelInfo {
                channel: "time".into(),
                column: "-".into(),
                unit: "s".into(),
                min: t[0],
                max: t[rows - 1],
                note: Some("rebuilt from the row index".into()),
            },
        );
    }

    let mut traces = Traces { t, x, y, psi, phi, delta, n, u, v, r, p, delta_order, wind };
    // Irregular sampling: resample to the median step.
    if format.rebuild_dt_s.is_none() {
        let jitter = traces.t.windows(2).map(|w| ((w[1] - w[0]) - median_dt).abs()).fold(0.0, f64::max);
        if jitter > IRREGULAR_STEP_FRACTION * median_dt {
            let before = traces.t.len();
            traces = traces.resampled(median_dt);
            repairs.push(Repair::new(
                "resampled",
                format!(
                    "resampled to a uniform Δt = {median_dt} s by linear interpolation ({before} irregular rows, steps scattering up to {jitter:.4} s, to {} samples)",
                    traces.t.len()
                ),
            ));
        }
    }

    Ok(Measured {
        file: file.to_string(),
        format: format.name.clone(),
        title,
        manoeuvre,
        starts_at_order: format.starts_at_order,
        lpp_m,
        rows,
        dt_s: median_dt,
        channels,
        repairs,
        notes,
        velocity_from_positions,
        traces,
    })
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
/// through earth-centred coordinates; the height is taken as zero) [m].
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

/// Half-width of the differentiation [s]: 0.1 L/U (a choice: short against a manoeuvre's
/// time scale of several L/U, long against the 0.1 s of a fix), U the median speed over ground
/// of 1 s chords (robust to the noise of single fixes); `None` for a record that does not move.
fn differentiation_half_width(t: &[f64], x: &[f64], y: &[f64], lpp_m: f64) -> Option<f64> {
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
    let u = *speeds.get(speeds.len() / 2)?;
    (u > 0.0).then(|| 0.1 * lpp_m / u)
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
