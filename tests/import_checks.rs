//! The import's plausibility and consistency checks (an acceptance test's defects): a spike on
//! any channel is refused with its line; a rate column that disagrees with its angle in sign or
//! unit is refused with what looks wrong; a byte-order mark, a `;` or tab delimiter are read; a
//! decimal comma, a duplicated row or column name and an extra field are refused with file:line;
//! times print without float noise; a record without roll imports for a ship without a roll
//! model. Every MARIN file and the synthetic outputs at high noise still import.
//!
//! The MARIN files live in `../shared/data/kvlcc2-marin/` beside the crate (as in
//! tests/measured_data.rs: missing files fail the tests, they do not skip).

use helmsman::data::{Format, Measured, ShipLimits, import, import_text};
use helmsman::model::Ship;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::sync::OnceLock;

fn crate_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn ship(path: &str) -> Ship {
    Ship::load(&crate_dir().join(path), &[]).unwrap_or_else(|e| panic!("{e}"))
}

fn helmsman(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_helmsman")).args(args).current_dir(crate_dir()).output().expect("runs")
}

/// A fresh directory for one test (tests run in parallel); the test removes it.
fn temp_dir(test: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("helmsman-import-checks-{}-{test}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temp dir");
    dir
}

/// `helmsman synth` of `script` on `ship_file` at `noise`, as text (2 comment lines, a header,
/// then the rows).
fn synth(ship_file: &str, script: &str, noise: &str, dir: &Path) -> String {
    let out = dir.join(format!("{}-{script}-{noise}.csv", ship_file.replace(['/', '.'], "-")));
    let o = helmsman(&[
        "synth",
        "--ship",
        ship_file,
        "--script",
        script,
        "--noise",
        noise,
        "--out",
        out.to_str().expect("UTF-8"),
        "--force",
    ]);
    assert!(o.status.success(), "synth {ship_file} {script}: {}", String::from_utf8_lossy(&o.stderr));
    std::fs::read_to_string(&out).expect("read")
}

/// The Otello's 10°/10° zig-zag at nominal noise, made once.
fn zigzag() -> &'static str {
    static TEXT: OnceLock<String> = OnceLock::new();
    TEXT.get_or_init(|| {
        let dir = temp_dir("zigzag");
        let text = synth("ships/otello_ballast.toml", "zigzag.rhai", "nominal", &dir);
        std::fs::remove_dir_all(&dir).ok();
        text
    })
}

/// `text` with its first comment line (the synth line naming the ship and its length) replaced
/// by a plain comment: a record that gives no length, with the same line numbers.
fn without_length(text: &str) -> String {
    format!("# a record of unknown length\n{}", text.split_once('\n').expect("comment line").1)
}

/// The file line of 0-based data row `row` of a synth file (2 comment lines and a header).
fn line_of_row(row: usize) -> usize {
    row + 4
}

fn header(text: &str) -> Vec<String> {
    text.lines().nth(2).expect("header").split(',').map(str::to_string).collect()
}

/// `text` with column `name` of every data row for which `pick(row)` holds replaced by `f(value)`.
fn edit(text: &str, name: &str, pick: impl Fn(usize) -> bool, f: impl Fn(f64) -> String) -> String {
    let col = header(text).iter().position(|h| h == name).unwrap_or_else(|| panic!("no column {name}"));
    let mut out = String::new();
    for (k, line) in text.lines().enumerate() {
        if k >= 3 && pick(k - 3) {
            let mut cells: Vec<String> = line.split(',').map(str::to_string).collect();
            cells[col] = f(cells[col].parse().expect("number"));
            out.push_str(&cells.join(","));
        } else {
            out.push_str(line);
        }
        out.push('\n');
    }
    out
}

/// `text` without the columns `names`.
fn without(text: &str, names: &[&str]) -> String {
    let h = header(text);
    let drop: Vec<usize> = names.iter().map(|n| h.iter().position(|x| x == n).expect("column")).collect();
    text.lines()
        .enumerate()
        .map(|(k, line)| {
            if k < 2 {
                return format!("{line}\n");
            }
            let kept: Vec<&str> =
                line.split(',').enumerate().filter(|(i, _)| !drop.contains(i)).map(|(_, c)| c).collect();
            format!("{}\n", kept.join(","))
        })
        .collect()
}

fn csv() -> Format {
    Format::builtin("csv").expect("built in")
}

fn read(name: &str, text: &str, format: &Format, limits: &ShipLimits) -> Measured {
    import_text(name, text, format, limits).unwrap_or_else(|e| panic!("{name}: {e}"))
}

/// The error importing `text` gives; panics if it imports.
fn refused(name: &str, text: &str, format: &Format, limits: &ShipLimits) -> String {
    match import_text(name, text, format, limits) {
        Ok(_) => panic!("{name}: imported without error"),
        Err(e) => e.to_string(),
    }
}

fn contains_all(msg: &str, pieces: &[&str]) {
    for p in pieces {
        assert!(msg.contains(p), "{msg:?} lacks {p:?}");
    }
}

#[test]
fn a_spike_on_any_channel_is_refused_with_its_line() {
    let text = zigzag();
    let row = 500;
    let at = |r: usize| r == row;
    let line = format!("z10.csv:{}:", line_of_row(row));
    let none = ShipLimits::default();
    let otello = ShipLimits::of(&ship("ships/otello_ballast.toml"));
    let cases: Vec<(String, &ShipLimits, Vec<&str>)> = vec![
        (edit(text, "x_m", at, |_| "1e9".into()), &none, vec!["`x_m` (x)", "implausible value: the position jumps"]),
        (edit(text, "y_m", at, |v| format!("{}", v + 300.0)), &none, vec!["`y_m` (y)", "the position jumps"]),
        (edit(text, "rpm", at, |_| "1e9".into()), &none, vec!["`rpm` (propeller)", "propeller speed 1000000000 rpm"]),
        (
            edit(text, "rpm", at, |v| format!("{}", v * 1.6)),
            &none,
            vec!["`rpm` (propeller)", "the propeller speed jumps"],
        ),
        (edit(text, "roll_deg", at, |_| "170".into()), &none, vec!["`roll_deg` (roll)", "heel 170 deg is beyond 90°"]),
        (edit(text, "roll_deg", at, |v| format!("{}", v + 25.0)), &none, vec!["`roll_deg` (roll)", "the heel jumps 2"]),
        // Without a length the bound is the default 20 °/s; the synth file's own length, like
        // the ship's, makes it |r| L/U = 3: 3 × 8.4 m/s / 190.5 m = 7.6 °/s.
        (
            edit(&without_length(text), "yaw_rate_degps", at, |_| "500".into()),
            &none,
            vec!["`yaw_rate_degps` (yaw_rate)", "yaw rate 500 deg/s is beyond 20.00 °/s"],
        ),
        (
            edit(text, "yaw_rate_degps", at, |_| "500".into()),
            &none,
            vec!["`yaw_rate_degps` (yaw_rate)", "yaw rate 500 deg/s is beyond 7.61 °/s", "with L = 190.5 m"],
        ),
        // With the ship's length the bound is |r| L/U = 3: 3 × 8.4 m/s / 190.5 m = 7.6 °/s.
        (
            edit(text, "yaw_rate_degps", at, |_| "12".into()),
            &otello,
            vec!["`yaw_rate_degps` (yaw_rate)", "yaw rate 12 deg/s", "|r| L/U = 3 with L = 190.5 m"],
        ),
        (
            edit(text, "roll_rate_degps", at, |_| "200".into()),
            &none,
            vec!["`roll_rate_degps` (roll_rate)", "roll rate 200 deg/s"],
        ),
        (
            edit(text, "rudder_deg", at, |v| format!("{}", v + 15.0)),
            &none,
            vec!["`rudder_deg` (rudder)", "rudder jumps"],
        ),
    ];
    for (bad, limits, pieces) in &cases {
        let msg = refused("z10.csv", bad, &csv(), limits);
        contains_all(&msg, &[&line]);
        contains_all(&msg, pieces);
    }
    // The clean record passes with and without the ship.
    read("z10.csv", text, &csv(), &none);
    read("z10.csv", text, &csv(), &otello);
}

#[test]
fn the_propeller_speed_is_bounded_by_the_ships_approach_rpm_when_it_has_one() {
    // The whole record at 4 × its rpm (as if in another unit): it is its own median without a
    // ship; against the KVLCC2's 91.5 rpm approach it is beyond 3 ×.
    let text = edit(zigzag(), "rpm", |_| true, |v| format!("{}", v * 4.0));
    read("z10.csv", &text, &csv(), &ShipLimits::default());
    let msg = refused("z10.csv", &text, &csv(), &ShipLimits::of(&ship("ships/kvlcc2_marin.toml")));
    contains_all(&msg, &["z10.csv:4:", "`rpm` (propeller)", "the approach propeller speed of KVLCC2", "91.5 rpm"]);
    // A model-scale record against the full-scale ship is not refused by its rpm or yaw rate
    // here: its speed says it is at another scale, which `compare` names.
    let dir = temp_dir("model-scale");
    let model = synth("ships/kvlcc2_model.toml", "zigzag.rhai", "nominal", &dir);
    read("model.csv", &model, &csv(), &ShipLimits::of(&ship("ships/kvlcc2_marin.toml")));
    std::fs::remove_dir_all(&dir).ok();
}

/// A ship file that solves n for its approach (the Otello's) bounds the record's propeller speed
/// by the solved n: an rpm column named as rev/s (60×) passed and was replayed at 4 925 rpm.
#[test]
fn the_propeller_speed_is_bounded_by_a_solved_approach_rpm_too() {
    let s = ship("ships/otello_ballast.toml");
    assert!(s.approach.rps.is_none(), "the Otello's file solves its approach rpm");
    let text = zigzag().replacen(",rpm,", ",n_rps,", 1);
    let msg = refused("z10.csv", &text, &csv(), &ShipLimits::of(&s));
    contains_all(&msg, &["`n_rps` (propeller)", "the approach propeller speed of M/V Otello", "rev/s read as rpm"]);
}

#[test]
fn rate_columns_must_agree_with_their_angles_in_sign_and_unit() {
    let text = zigzag();
    let none = ShipLimits::default();
    // A yaw rate in rad/s under a deg/s name.
    let rad = edit(text, "yaw_rate_degps", |_| true, |v| format!("{}", v.to_radians()));
    let msg = refused("z10.csv", &rad, &csv(), &none);
    contains_all(&msg, &["z10.csv:3:", "`yaw_rate_degps` (yaw_rate)", "the yaw rate is about 1/5", "in rad/s"]);
    // The heading's sign flipped by the mapping.
    let mut flipped = csv();
    flipped.apply_maps(&["heading=heading_deg:deg:-1".to_string()]).expect("map");
    let msg = refused("z10.csv", text, &flipped, &none);
    contains_all(&msg, &["z10.csv:3:", "opposite sign of the heading's rate of change", "sign flipped"]);
    // A roll rate in rad/s.
    let rad = edit(text, "roll_rate_degps", |_| true, |v| format!("{}", v.to_radians()));
    let msg = refused("z10.csv", &rad, &csv(), &none);
    contains_all(&msg, &["`roll_rate_degps` (roll_rate)", "the roll rate is about 1/", "in rad/s"]);
    // A record too short to tell is not judged.
    let short: String = text.lines().take(3 + 15).map(|l| format!("{l}\n")).collect();
    read("short.csv", &short, &flipped, &none);
}

#[test]
fn high_noise_passes_the_rate_and_spike_checks() {
    let dir = temp_dir("high-noise");
    for (ship_file, script) in
        [("ships/otello_ballast.toml", "zigzag.rhai"), ("ships/kvlcc2_model.toml", "turning.rhai")]
    {
        let text = synth(ship_file, script, "high", &dir);
        read(script, &text, &csv(), &ShipLimits::of(&ship(ship_file)));
        read(script, &text, &csv(), &ShipLimits::default());
    }
    std::fs::remove_dir_all(&dir).ok();
}

/// The MARIN files, each read in the MARIN format.
fn marin_files() -> Vec<PathBuf> {
    let dir = crate_dir().join("../shared/data/kvlcc2-marin");
    assert!(dir.is_dir(), "{} is missing: the MARIN data must be beside the crate", dir.display());
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .expect("dir")
        .map(|e| e.expect("entry").path())
        .filter(|p| p.extension().is_some_and(|e| e == "dat"))
        .collect();
    files.sort();
    assert_eq!(files.len(), 3, "{files:?}");
    files
}

#[test]
fn every_marin_file_imports_with_and_without_the_ship_and_with_a_byte_order_mark() {
    let kvlcc2 = ShipLimits::of(&ship("ships/kvlcc2_marin.toml"));
    for path in marin_files() {
        for limits in [&ShipLimits::default(), &kvlcc2] {
            let m = import(&path, &Format::marin(), limits).unwrap_or_else(|e| panic!("{e}"));
            assert!(m.roll_measured && m.rows > 3000, "{}", path.display());
        }
        // With a byte-order mark, in the MARIN format and in the plain CSV format (which
        // `compare` guesses for a file whose first bytes are not "MARIN"): read as MARIN.
        let text = format!("\u{feff}{}", std::fs::read_to_string(&path).expect("read"));
        let plain = import(&path, &Format::marin(), &kvlcc2).unwrap_or_else(|e| panic!("{e}"));
        for f in [Format::marin(), csv()] {
            let m = read("bom.dat", &text, &f, &kvlcc2);
            assert_eq!((m.format.as_str(), m.rows, m.title.clone()), ("marin", plain.rows, plain.title.clone()));
        }
    }
}

#[test]
fn a_byte_order_mark_is_not_part_of_the_first_column_name() {
    let m = read("bom.csv", &format!("\u{feff}{}", zigzag()), &csv(), &ShipLimits::default());
    assert_eq!(m.channels.iter().find(|c| c.channel == "time").map(|c| c.column.as_str()), Some("t_s"));
}

#[test]
fn semicolons_and_tabs_are_detected_and_a_decimal_comma_is_refused() {
    let text = zigzag();
    let plain = read("z10.csv", text, &csv(), &ShipLimits::default());
    for (sep, name) in [(";", "`;`"), ("\t", "tab")] {
        let m = read("z10.csv", &text.replace(',', sep), &csv(), &ShipLimits::default());
        assert_eq!(m.rows, plain.rows);
        assert_eq!(m.traces.psi, plain.traces.psi);
        assert!(m.notes.iter().any(|n| n.contains(&format!("fields separated by {name}"))), "{:?}", m.notes);
    }
    // Decimal commas with `;` between fields: the number names the cause.
    let decimal = text.replace(',', ";").replace('.', ",");
    let msg = refused("z10.csv", &decimal, &csv(), &ShipLimits::default());
    contains_all(&msg, &["z10.csv:4:", "is not a number: a decimal comma?"]);
    // Decimal commas with `,` between fields: more fields than the header.
    let comma = text.lines().enumerate().map(|(k, l)| if k == 3 { l.replacen('.', ",", 1) } else { l.into() });
    let comma: String = comma.map(|l| format!("{l}\n")).collect();
    let msg = refused("z10.csv", &comma, &csv(), &ShipLimits::default());
    contains_all(&msg, &["z10.csv:4:", "the row has 10 fields, the header (line 3) 9", "decimal comma"]);
    // A format file that says `,` for a `;` file: the header is one field, and the error says so.
    let f = Format::from_toml("comma.toml", "delimiter = \",\"\nheader = true\n").expect("format");
    let msg = refused("z10.csv", &text.replace(',', ";"), &f, &ShipLimits::default());
    contains_all(&msg, &["z10.csv:3:", "the header is one field when split at `,`", "separated by `;`"]);
}

#[test]
fn time_messages_have_no_float_noise_and_a_duplicated_row_says_so() {
    let mut text = String::from("t_s,x_m,y_m,heading_deg,roll_deg,rudder_deg,rpm\n");
    let times = ["68", "68.5", "69", "69.5", "70.10000000000001", "70", "70.5", "71", "71.5", "72", "72.5", "73"];
    for (i, t) in times.iter().enumerate() {
        text.push_str(&format!("{t},{},0,0,0,0,60\n", 4.0 * i as f64));
    }
    let msg = refused("t.csv", &text, &csv(), &ShipLimits::default());
    contains_all(&msg, &["t.csv:7:", "`t_s` (time)", "time not increasing: 70 s after 70.1 s on line 6"]);
    let mut dup = String::from("t_s,x_m,y_m,heading_deg,roll_deg,rudder_deg,rpm\n");
    for i in 0..20 {
        dup.push_str(&format!("{i},{},0,0,0,0,60\n", 5.0 * i as f64));
        if i == 7 {
            dup.push_str(&format!("{i},{},0,0,0,0,60\n", 5.0 * i as f64));
        }
    }
    let msg = refused("dup.csv", &dup, &csv(), &ShipLimits::default());
    contains_all(&msg, &["dup.csv:10:", "duplicated row (same as line 9)"]);
}

#[test]
fn a_duplicated_column_name_and_an_extra_field_are_refused() {
    let text = zigzag();
    let named_twice = text.replacen("roll_rate_degps", "x_m", 1);
    let msg = refused("z10.csv", &named_twice, &csv(), &ShipLimits::default());
    contains_all(&msg, &["z10.csv:3:", "the header names `x_m` twice (fields 2 and 9)"]);
    let extra: String =
        text.lines().enumerate().map(|(k, l)| if k == 600 { format!("{l},7\n") } else { format!("{l}\n") }).collect();
    let msg = refused("z10.csv", &extra, &csv(), &ShipLimits::default());
    contains_all(&msg, &["z10.csv:601:", "the row has 10 fields, the header (line 3) 9: an extra field"]);
    // A trailing delimiter is not a field.
    let trailing: String =
        text.lines().enumerate().map(|(k, l)| if k >= 3 { format!("{l},\n") } else { format!("{l}\n") }).collect();
    read("z10.csv", &trailing, &csv(), &ShipLimits::default());
}

#[test]
fn a_record_without_roll_imports_for_a_ship_without_a_roll_model() {
    let dir = temp_dir("no-roll");
    let text =
        without(&synth("ships/esso_osaka.toml", "zigzag.rhai", "nominal", &dir), &["roll_deg", "roll_rate_degps"]);
    let esso = ShipLimits::of(&ship("ships/esso_osaka.toml"));
    for limits in [&esso, &ShipLimits::default()] {
        let m = read("esso.csv", &text, &csv(), limits);
        assert!(!m.roll_measured && m.traces.phi.iter().chain(&m.traces.p).all(|&v| v == 0.0));
        assert!(m.notes.iter().any(|n| n.contains("roll not measured")), "{:?}", m.notes);
    }
    // A ship with a roll model would compare its heel with zeros: refused.
    let msg = refused("esso.csv", &text, &csv(), &ShipLimits::of(&ship("ships/otello_ballast.toml")));
    contains_all(&msg, &["esso.csv:3:", "missing channel: no column for roll (M/V Otello has a roll model"]);
    // Compare replays it (the Esso has no roll model: its heel is 0 like the stand-in).
    let path = dir.join("esso_no_roll.csv");
    std::fs::write(&path, &text).expect("write");
    let out = helmsman(&["compare", "--ship", "ships/esso_osaka.toml", "--measured", path.to_str().expect("UTF-8")]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    std::fs::remove_dir_all(&dir).ok();
}

/// Without a ship length the velocities are central differences of the positions, and on noisy
/// positions the measures made from them are noise (a synthesized 20° Otello turn's V/V0 read
/// 0.41 against 0.62 noise-free): the notes say so where the measures are read, and what to give.
/// With the ship the same record is smoothed over ±0.1 L/U, and the warning is not there.
#[test]
fn velocities_without_a_ship_length_are_said_to_be_noisy() {
    let text = &without_length(zigzag());
    let warned = |m: &Measured| m.notes.iter().any(|n| n.contains("central differences") && n.contains("give --ship"));
    assert!(warned(&read("no_ship.csv", text, &csv(), &ShipLimits::default())));
    let with_ship = read("with_ship.csv", text, &csv(), &ShipLimits::of(&ship("ships/otello_ballast.toml")));
    assert!(!warned(&with_ship), "{:?}", with_ship.notes);
    assert!(with_ship.notes.iter().any(|n| n.contains("local quadratic fit")), "{:?}", with_ship.notes);
}

/// A `synth` file names its ship's length in its first comment line; without --ship the import
/// takes it, and so smooths and measures as it would with the ship: the same velocities and the
/// same measures in L.
#[test]
fn a_synth_file_gives_its_own_length() {
    let text = zigzag();
    let own = read("own_length.csv", text, &csv(), &ShipLimits::default());
    assert_eq!(own.lpp_m, Some(190.5));
    assert!(
        own.notes.iter().any(|n| n.contains("L = 190.5 m from the file's `helmsman synth` comment line")),
        "{:?}",
        own.notes
    );
    assert!(!own.notes.iter().any(|n| n.contains("central differences")), "{:?}", own.notes);
    let with_ship = read("with_ship.csv", text, &csv(), &ShipLimits::of(&ship("ships/otello_ballast.toml")));
    assert_eq!(own.traces.u, with_ship.traces.u);
    assert_eq!(own.traces.v, with_ship.traces.v);
    let measures = |m: &Measured| helmsman::measures::zigzag(&m.record(&m.orders()));
    let (a, b) = (measures(&own).expect("a zig-zag"), measures(&with_ship).expect("a zig-zag"));
    assert!(a.initial_turning_L.is_some(), "{a:?}");
    assert_eq!(format!("{a:?}"), format!("{b:?}"));
}
