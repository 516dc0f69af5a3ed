//! Measured data (issue 5): the MARIN KVLCC2 records import and show DATA.md §3's measures; a
//! simulated run written as CSV and replayed compares with itself; the baseline KVLCC2 replay of
//! the 10°/10° zig-zag under-predicts the second overshoot; every class of bad input is an error
//! that names the file, the line and the column.
//!
//! The MARIN files live in `../shared/data/kvlcc2-marin/` beside the crate (CI copies `shared/`
//! there). If they are missing these tests fail; they do not skip.

use helmsman::data::compare::{Quantity, compare};
use helmsman::data::{Format, Measured, RecordMeasures, ShipLimits, import};
use helmsman::measures::{TurningMeasures, ZigzagMeasures};
use helmsman::model::Ship;
use helmsman::sim::{Context, Events, HelmError, Helmsman, Observation, Orders, RunConfig, run};
use std::path::PathBuf;
use std::process::Command;

fn crate_dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// A MARIN file; panics (does not skip) when shared/ is not beside the crate.
fn marin(name: &str) -> PathBuf {
    let dir = crate_dir().join("../shared/data/kvlcc2-marin");
    assert!(
        dir.is_dir(),
        "{} is missing: the MARIN data must be in ../shared/data/kvlcc2-marin beside the crate (CI copies shared/ there); these tests do not skip",
        dir.display()
    );
    let p = dir.join(format!("MARIN_FREE_KVLCC2_{name}_m.dat"));
    assert!(p.is_file(), "{} is missing", p.display());
    p
}

fn ship(path: &str) -> Ship {
    Ship::load(&crate_dir().join(path), &[]).unwrap_or_else(|e| panic!("{e}"))
}

fn import_marin(name: &str) -> Measured {
    import(&marin(name), &Format::marin(), &ShipLimits::default()).unwrap_or_else(|e| panic!("{e}"))
}

fn measures(m: &Measured) -> RecordMeasures {
    RecordMeasures::of(&m.record(&m.orders()))
}

fn close(what: &str, got: Option<f64>, want: f64, tol: f64) {
    let g = got.unwrap_or_else(|| panic!("{what}: no value"));
    assert!((g - want).abs() <= tol, "{what}: got {g:.4}, want {want} ± {tol}");
}

fn has_repair(m: &Measured, kind: &str, text: &str) {
    assert!(
        m.repairs.iter().any(|r| r.kind == kind && r.detail.contains(text)),
        "no repair {kind} mentioning {text:?} in {:#?}",
        m.repairs
    );
}

#[test]
fn marin_turning_circle_shows_the_reference_indices() {
    let m = import_marin("tc_35");
    assert_eq!(m.rows, 15288);
    assert_eq!(m.lpp_m, Some(320.0));
    has_repair(&m, "rudder_sign_flipped", "δ > 0 turns the ship to port");
    has_repair(&m, "time_rebuilt", "13541 of 15287 steps have Δt ≤ 0");
    has_repair(&m, "blank_rows_skipped", "skipped 4231 rows");
    let t: TurningMeasures = measures(&m).turning.expect("a turn");
    // DATA.md §3: execute = first sample, approach-course axes.
    assert_eq!(t.execute_time_s, 0.0);
    assert_eq!(t.rudder_deg, -35.0);
    close("advance", t.advance_L, 3.122, 0.01);
    close("transfer", t.transfer_L, 1.202, 0.01);
    close("tactical diameter", t.tactical_diameter_L, 3.067, 0.01);
    // The steady values depend on where "steady" starts and on V0 (here the speed at the first
    // sample); DATA.md gives V/V0 0.367, drift 19.6°, max heel 0.89°.
    close("steady V/V0", t.steady_speed_ratio, 0.367, 0.005);
    close("steady drift", t.steady_drift_deg, 19.6, 0.5);
    close("max heel", t.max_heel_deg, 0.89, 0.01);
}

fn overshoots_with_unfinished(z: &ZigzagMeasures) -> Vec<f64> {
    z.overshoots_deg.iter().copied().chain(z.unfinished_overshoot_deg).collect()
}

#[test]
fn marin_zigzags_show_the_reference_overshoots() {
    let z10 = measures(&import_marin("zz_10")).zigzag.expect("a zig-zag");
    assert_eq!(z10.execute_times_s.len(), 3);
    let o = overshoots_with_unfinished(&z10);
    assert_eq!(o.len(), 2, "{o:?}");
    for (got, want) in o.iter().zip([9.33, 15.17]) {
        close("10/10 overshoot", Some(*got), want, 0.1);
    }
    let z20 = measures(&import_marin("zz_20")).zigzag.expect("a zig-zag");
    assert_eq!(z20.execute_times_s.len(), 4);
    // The record ends while the heading still swings out after the 4th execute (r = −0.025 °/s
    // in the last row): the measures keep the third overshoot apart as unfinished, a lower
    // bound; DATA.md's 14.36° is that value.
    assert_eq!(z20.overshoots_deg.len(), 2, "{:?}", z20.overshoots_deg);
    assert!(z20.unfinished_overshoot_deg.is_some());
    let o = overshoots_with_unfinished(&z20);
    for (got, want) in o.iter().zip([15.66, 12.74, 14.36]) {
        close("20/20 overshoot", Some(*got), want, 0.1);
    }
}

#[test]
fn marin_zigzag_orders_follow_the_test_rule() {
    let m = import_marin("zz_10");
    let o = m.orders();
    let sources: Vec<&str> = o.orders.iter().map(|k| k.source.as_str()).collect();
    assert_eq!(sources, ["rudder movement", "zig-zag rule", "zig-zag rule"]);
    let degs: Vec<f64> = o.orders.iter().map(|k| k.rudder_deg).collect();
    assert_eq!(degs, [-10.0, 10.0, -10.0], "port first, nominal 10°");
    // The steering gear follows each counter order within a few seconds.
    for k in &o.orders[1..] {
        let lag = k.rudder_lag_s.expect("a lag");
        assert!((-0.5..3.0).contains(&lag), "lag {lag}");
    }
}

/// A 20°/20° zig-zag to starboard first, orders at the control steps.
struct Zigzag {
    order: f64,
    psi0: f64,
}

impl Helmsman for Zigzag {
    fn step(&mut self, _ctx: &Context, obs: &Observation, _ev: &mut Events) -> Result<Orders, HelmError> {
        let (x, dev) = (20f64.to_radians(), obs.now.psi - self.psi0);
        if self.order > 0.0 && dev >= x || self.order < 0.0 && dev <= -x {
            self.order = -self.order;
        }
        Ok(Orders { rudder_rad: self.order, ..Orders::default() })
    }
}

/// A fresh directory for one test (tests run in parallel), removed when the test ends, however
/// it ends.
fn temp_dir(test: &str) -> tempfile::TempDir {
    tempfile::Builder::new().prefix(&format!("helmsman-measured-{test}-")).tempdir().expect("temp dir")
}

/// A 400 s 20°/20° zig-zag of `ship_file`, written as a record CSV into `dir` and imported.
fn zigzag_written_and_read(ship_file: &str, dir: &std::path::Path) -> (Ship, helmsman::sim::Record, Measured) {
    let s = ship(ship_file);
    let cfg = RunConfig { duration_s: 400.0, ..Default::default() };
    let rec = run(&s, &mut Zigzag { order: 20f64.to_radians(), psi0: 0.0 }, &cfg).expect("approach");
    let path = dir.join("zigzag.csv");
    std::fs::write(&path, helmsman::io::record_csv::to_csv(&rec)).expect("write");
    let format = Format::load(&crate_dir().join("formats/helmsman_record.toml")).unwrap_or_else(|e| panic!("{e}"));
    let m = import(&path, &format, &ShipLimits::of(&s)).unwrap_or_else(|e| panic!("{e}"));
    (s, rec, m)
}

/// A zig-zag whose orders are recorded at 1 Hz: each counter order is known only to within the
/// second before the sample that shows it, and is timed where the heading reached the check
/// angle. Its overshoots are those of the full-rate record (at the sample times they came out
/// 0.4° low: 4.89° against 5.32° on the 10°/10° zig-zag).
#[test]
fn orders_recorded_at_one_hertz_give_the_full_rate_overshoots() {
    let scratch = temp_dir("orders-at-one-hertz");
    let (s, _, full) = zigzag_written_and_read("ships/otello_ballast.toml", scratch.path());
    let text = std::fs::read_to_string(scratch.path().join("zigzag.csv")).expect("read");
    let mut rows = 0;
    let coarse: String = text
        .lines()
        .filter(|l| {
            let data = l.starts_with(|c: char| c.is_ascii_digit() || c == '-');
            rows += usize::from(data);
            !data || (rows - 1) % 10 == 0
        })
        .flat_map(|l| [l, "\n"])
        .collect();
    let path = scratch.path().join("zigzag_1hz.csv");
    std::fs::write(&path, coarse).expect("write");
    let format = Format::load(&crate_dir().join("formats/helmsman_record.toml")).unwrap_or_else(|e| panic!("{e}"));
    let sparse = import(&path, &format, &ShipLimits::of(&s)).unwrap_or_else(|e| panic!("{e}"));
    assert!((sparse.dt_s - 1.0).abs() < 1e-9, "{}", sparse.dt_s);
    let orders = sparse.orders();
    assert!(
        orders.orders.iter().skip(1).all(|o| o.source == "recorded; timed at the check angle"),
        "{:?}",
        orders.orders
    );
    assert!(
        orders.notes.iter().any(|n| n.contains("timed where the heading reached the 20° check angle")),
        "{:?}",
        orders.notes
    );
    let (a, b) = (measures(&full).zigzag.expect("zig-zag"), measures(&sparse).zigzag.expect("zig-zag"));
    assert!(a.overshoots_deg.len() >= 2 && a.overshoots_deg.len() == b.overshoots_deg.len(), "{a:?} {b:?}");
    for (x, y) in a.overshoots_deg.iter().zip(&b.overshoots_deg) {
        assert!((x - y).abs() < 0.02, "overshoots {:?} at full rate, {:?} at 1 Hz", a.overshoots_deg, b.overshoots_deg);
    }
}

#[test]
fn a_simulated_run_written_as_csv_replays_to_itself() {
    // Both formulations: the thesis form's body origin is G, the MMG form's midship, and the CSV
    // and the comparison must both put the velocities at midship (x_G = −4.7 m on the Otello
    // would otherwise leave a drift "error" of x_G r/U, about 0.6° in this zig-zag).
    for ship_file in ["ships/kvlcc2_marin.toml", "ships/otello_ballast.toml"] {
        round_trip(ship_file);
    }
}

fn round_trip(ship_file: &str) {
    let scratch = temp_dir(&format!("round-trip-{}", ship_file.replace(['/', '.'], "-")));
    let dir = scratch.path();
    let (s, rec, m) = zigzag_written_and_read(ship_file, dir);
    assert_eq!(m.rows, rec.samples.len());
    let c = compare(&s, &m).expect("replay");
    assert_eq!(c.replay.end_reason, "duration");
    // To rounding: the record is written with round-trip precision; what is left is the rudder
    // replayed as a linear interpolation between samples.
    let tol = |q: Quantity| match q {
        Quantity::Heading | Quantity::Drift | Quantity::Roll => 1e-3,
        Quantity::YawRate => 1e-4,
        Quantity::Speed => 1e-4,
        Quantity::Track => 1e-2,
    };
    for ch in &c.channels {
        assert!(
            ch.max_abs <= tol(ch.channel),
            "{ship_file} {:?}: max |sim − measured| {} > {}",
            ch.channel,
            ch.max_abs,
            tol(ch.channel)
        );
    }
    // Same orders on both sides, so the same measures.
    let zm = c.measures_measured.zigzag.as_ref().expect("zig-zag");
    assert!(zm.overshoots_deg.len() >= 2, "{:?}", zm.overshoots_deg);
    for p in &c.measures {
        if let Some(d) = p.difference {
            assert!(d.abs() < 1e-3, "{}: {:?} vs {:?}", p.measure, p.measured, p.simulated);
        }
    }
}

#[test]
fn a_position_reference_off_midship_shows_as_the_drift_slope_against_r_over_u() {
    // The Otello zig-zag written as if its positions and velocities were of a point 25 m aft of
    // midship, read as midship's: the measured drift is then β − x r/U with x = −25 m, and the
    // drift check must give that slope back, with a constant near zero.
    let x_ref = -25.0;
    let scratch = temp_dir("reference-point");
    let dir = scratch.path();
    let (s, _, _) = zigzag_written_and_read("ships/otello_ballast.toml", dir);
    let text = std::fs::read_to_string(dir.join("zigzag.csv")).expect("read");
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().expect("header").split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).expect(name);
    let (cx, cy, cpsi, cv, cr) = (col("x_m"), col("y_m"), col("heading_deg"), col("v_mps"), col("yaw_rate_degps"));
    let mut moved = header.join(",") + "\n";
    for line in lines {
        let mut f: Vec<f64> = line.split(',').map(|v| v.parse().expect("number")).collect();
        let (psi, r) = (f[cpsi].to_radians(), f[cr].to_radians());
        f[cx] += x_ref * psi.cos();
        f[cy] += x_ref * psi.sin();
        f[cv] += x_ref * r;
        moved += &(f.iter().map(|v| v.to_string()).collect::<Vec<_>>().join(",") + "\n");
    }
    let path = dir.join("moved.csv");
    std::fs::write(&path, moved).expect("write");
    let format = Format::load(&crate_dir().join("formats/helmsman_record.toml")).unwrap_or_else(|e| panic!("{e}"));
    let m = import(&path, &format, &ShipLimits::of(&s)).unwrap_or_else(|e| panic!("{e}"));
    let c = compare(&s, &m).expect("replay");
    let d = c.drift_against_rate.expect("the zig-zag turns enough for the check");
    assert!((d.reference_x_m - x_ref).abs() < 0.5, "{d:?}");
    assert!(d.constant_deg.abs() < 0.01 && d.rms_after_deg < 0.05 * d.rms_deg, "{d:?}");
    assert!(d.explains_much());
}

#[test]
fn a_format_file_can_start_from_the_marin_format() {
    // formats/marin_reference_aft.toml is the built-in MARIN format with a position reference
    // 18 m aft of midship: the MARIN reading (title, rudder flip, time rebuilt) is kept, and the
    // positions are moved 18 m forward along the heading.
    let f = Format::load(&crate_dir().join("formats/marin_reference_aft.toml")).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(f.antenna_m, Some((-18.0, 0.0)));
    let path = marin("zz_20");
    let moved = import(&path, &f, &ShipLimits::default()).unwrap_or_else(|e| panic!("{e}"));
    let plain = import_marin("zz_20");
    assert_eq!(moved.rows, plain.rows);
    assert_eq!(moved.manoeuvre, plain.manoeuvre, "the manoeuvre from the MARIN title line");
    for kind in ["antenna_to_midship", "time_rebuilt"] {
        assert!(moved.repairs.iter().any(|r| r.kind == kind), "{kind} missing from {:#?}", moved.repairs);
    }
    let (a, b) = (&moved.traces, &plain.traces);
    assert_eq!(a.delta, b.delta, "the rudder flipped as in the built-in format");
    for i in [0, a.len() / 2, a.len() - 1] {
        // Both are relative to their own first sample, which moved by 18 m along the first heading.
        let (dx, dy) = (a.x[i] - b.x[i], a.y[i] - b.y[i]);
        let want = (18.0 * (a.psi[i].cos() - a.psi[0].cos()), 18.0 * (a.psi[i].sin() - a.psi[0].sin()));
        assert!((dx - want.0).abs() < 1e-6 && (dy - want.1).abs() < 1e-6, "{i}: {dx} {dy} vs {want:?}");
        assert!((a.v[i] - (b.v[i] + 18.0 * b.r[i])).abs() < 1e-9, "{i}: v moved by −x r (x = −18 m)");
    }
    let bad = Format::from_toml("bad.toml", "base = \"nmea\"\n").expect_err("an unknown base");
    assert!(bad.to_string().contains("bad.toml:1") && bad.to_string().contains("base `nmea`"), "{bad}");
}

#[test]
fn baseline_kvlcc2_replay_under_predicts_the_10_10_second_overshoot() {
    let s = ship("ships/kvlcc2_marin.toml");
    let c = compare(&s, &import_marin("zz_10")).expect("replay");
    assert_eq!(c.replay.end_reason, "duration");
    let second = c.measures.iter().find(|p| p.measure == "overshoot 2").expect("a second overshoot");
    let d = second.difference.expect("both");
    // DATA.md §3: the MMG standard set gives about 10° against the measured 15.17°.
    assert!(
        (-9.0..=-3.0).contains(&d),
        "simulated − measured second overshoot {d:.2}° ({:?} vs {:?})",
        second.simulated,
        second.measured
    );
    // The comparison names its windows and regimes.
    assert_eq!(c.windows.len(), 3);
    assert!(c.windows.iter().all(|w| w.t_end_s > w.t_start_s && w.regime_share > 0.0));
}

#[test]
fn bad_input_is_an_error_naming_file_line_and_column() {
    let dir = crate_dir().join("tests/bad_measured");
    let csv = Format::builtin("csv").expect("built in");
    let kvlcc2 = ShipLimits::of(&ship("ships/kvlcc2_marin.toml"));
    let none = ShipLimits::default();
    // (fixture, format file or built-in, ship limits, expected pieces of the message)
    let cases: &[(&str, Option<&str>, &ShipLimits, &[&str])] = &[
        ("missing_channel.csv", None, &none, &["missing_channel.csv:1:", "missing channel: no column for rudder"]),
        (
            "time_not_increasing.csv",
            None,
            &none,
            &["time_not_increasing.csv:14:", "`t_s` (time)", "time not increasing: 10.5 s after 11 s"],
        ),
        ("gap.csv", None, &none, &["gap.csv:17:", "`t_s` (time)", "a gap of 11.000 s"]),
        ("nan.csv", None, &none, &["nan.csv:9:", "`heading_deg` (heading)", "`nan` is not a finite number"]),
        ("not_a_number.csv", None, &none, &["not_a_number.csv:11:", "`roll_deg` (roll)", "`0.1o` is not a number"]),
        ("short_row.csv", None, &none, &["short_row.csv:22:", "`rudder_deg` (rudder)", "the row has 5 fields"]),
        (
            "bad_unit_header.csv",
            None,
            &none,
            &["bad_unit_header.csv:1:", "`heading_grad` (heading)", "unit `grad` does not parse as an angle unit"],
        ),
        (
            "good.csv",
            Some("bad_unit.toml"),
            &none,
            &["bad_unit.toml:7:", "channel `heading`", "unit `degrees_per_fortnight` does not parse as an angle unit"],
        ),
        (
            "heading_jump.csv",
            None,
            &none,
            &["heading_jump.csv:20:", "`heading_deg` (heading)", "implausible value: the heading jumps 80.0°"],
        ),
        (
            "rudder_beyond_max.csv",
            None,
            &kvlcc2,
            &[
                "rudder_beyond_max.csv:12:",
                "`rudder_deg` (rudder)",
                "rudder 40.0° is beyond the ship's maximum",
                "35.0°",
            ],
        ),
        (
            "marin_missing_row.dat",
            Some("marin"),
            &none,
            &["marin_missing_row.dat:20:", "`1` (time)", "disagrees with the rebuilt", "a row is missing"],
        ),
        ("marin_empty_row.dat", Some("marin"), &none, &["marin_empty_row.dat:31:", "an empty row inside the data"]),
    ];
    for (fixture, format, limits, expect) in cases {
        let f = match format {
            None => csv.clone(),
            Some(name) => match Format::builtin(name) {
                Some(f) => f,
                None => match Format::load(&dir.join(name)) {
                    Ok(f) => f,
                    Err(e) => {
                        let msg = e.to_string();
                        for piece in *expect {
                            assert!(msg.contains(piece), "{fixture} with {name}: {msg:?} lacks {piece:?}");
                        }
                        continue;
                    }
                },
            },
        };
        let msg = match import(&dir.join(fixture), &f, limits) {
            Ok(_) => panic!("{fixture}: imported without error"),
            Err(e) => e.to_string(),
        };
        for piece in *expect {
            assert!(msg.contains(piece), "{fixture}: {msg:?} lacks {piece:?}");
        }
    }
    // The good fixture imports: nothing wrong with the data themselves.
    let m = import(&dir.join("good.csv"), &csv, &kvlcc2).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(m.rows, 30);
}

#[test]
fn gps_trial_example_format_moves_the_antenna_to_midship() {
    let f = Format::load(&crate_dir().join("formats/gps_trial.toml")).unwrap_or_else(|e| panic!("{e}"));
    // Heading 030° at 8 m/s, the antenna 62 m forward of midship; positions by the local
    // meridional and prime-vertical radii (WGS 84) at 57.7° N.
    let (lat0, lon0, psi, u) = (57.7f64.to_radians(), 11.9f64.to_radians(), 30f64.to_radians(), 8.0);
    let e2 = 0.006_694_379_990_14;
    let w = (1.0 - e2 * lat0.sin().powi(2)).sqrt();
    let (m_r, n_r) = (6_378_137.0 * (1.0 - e2) / w.powi(3), 6_378_137.0 / w);
    let mut text =
        String::from("# a synthetic trial\nUTC seconds;Latitude;Longitude;Gyro;SOG;COG;Heel;Rudder;Shaft;ROT\n");
    for i in 0..60 {
        let t = 1000.0 + i as f64;
        let (n, e) = (u * (t - 1000.0) * psi.cos() + 62.0 * psi.cos(), u * (t - 1000.0) * psi.sin() + 62.0 * psi.sin());
        let (lat, lon) = (lat0 + n / m_r, lon0 + e / (n_r * lat0.cos()));
        text.push_str(&format!(
            "{t};{:.9};{:.9};30.0;{:.4};30.0;-1.5;0.0;80;0\n",
            lat.to_degrees(),
            lon.to_degrees(),
            u / 0.514_444
        ));
    }
    let scratch = temp_dir("gps-trial");
    let dir = scratch.path();
    let path = dir.join("trial.csv");
    std::fs::write(&path, text).expect("write");
    let m = import(&path, &f, &ShipLimits::default()).unwrap_or_else(|e| panic!("{e}"));
    for kind in ["lat_lon_to_local", "antenna_to_midship", "positions_relative_to_start", "time_rebased"] {
        assert!(m.repairs.iter().any(|r| r.kind == kind), "{kind} missing from {:#?}", m.repairs);
    }
    let tr = &m.traces;
    let last = tr.len() - 1;
    // The midship point ran 8 m/s × 59 s along 030° from its own start.
    assert!(
        (tr.x[last] - 472.0 * psi.cos()).abs() < 0.05 && (tr.y[last] - 472.0 * psi.sin()).abs() < 0.05,
        "{} {}",
        tr.x[last],
        tr.y[last]
    );
    assert!((tr.u[0] - u).abs() < 1e-3 && tr.v[0].abs() < 1e-3);
    assert!((tr.phi[0].to_degrees() - 1.5).abs() < 1e-12, "the heel's sign is flipped by the format");
    assert_eq!(m.lpp_m, Some(190.5));
}

fn helmsman(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_helmsman")).args(args).current_dir(crate_dir()).output().expect("runs")
}

#[test]
fn compare_writes_plots_atomically_and_keeps_existing_files() {
    let zz = marin("zz_20");
    let zz = zz.to_str().expect("utf-8 path");
    let scratch = temp_dir("compare-out");
    let dir = scratch.path();
    let out = dir.join("out");
    let out_s = out.to_str().expect("utf-8 path");
    let args = ["compare", "--ship", "ships/kvlcc2_marin.toml", "--measured", zz, "--out", out_s];
    let first = helmsman(&args);
    assert!(first.status.success(), "{}", String::from_utf8_lossy(&first.stderr));
    let text = String::from_utf8_lossy(&first.stdout);
    assert!(text.contains("overshoot 2") && text.contains("where they disagree most"), "{text}");
    for name in [
        "heading.svg",
        "yaw_rate.svg",
        "drift.svg",
        "roll.svg",
        "speed.svg",
        "track.svg",
        "comparison.json",
        "measured.csv",
        "simulated.csv",
    ] {
        let p = out.join(name);
        assert!(p.is_file(), "{} not written", p.display());
        if name.ends_with(".svg") {
            let svg = std::fs::read_to_string(&p).expect("read");
            assert!(
                svg.contains("<svg") && svg.contains("<text") && svg.contains("<rect"),
                "{name} is not a labelled plot"
            );
        }
    }
    // The measured record has no thrust, power or force columns: zeros there read as measured.
    let measured_header = std::fs::read_to_string(out.join("measured.csv")).expect("read");
    let measured_header = measured_header.lines().next().unwrap_or_default();
    assert!(measured_header.starts_with("t_s,x_m,y_m,heading_deg") && measured_header.contains("rpm"));
    assert!(!measured_header.contains("thrust") && !measured_header.contains("hull_x_n"), "{measured_header}");
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("comparison.json")).expect("read")).expect("json");
    assert_eq!(json["channels"].as_array().map(Vec::len), Some(6));
    // A second run refuses to replace the files …
    let before = std::fs::read(out.join("heading.svg")).expect("read");
    let second = helmsman(&args);
    assert_eq!(second.status.code(), Some(2));
    let err = String::from_utf8_lossy(&second.stderr);
    assert!(err.contains("already exist") && err.contains("--force"), "{err}");
    assert_eq!(std::fs::read(out.join("heading.svg")).expect("read"), before);
    // … unless told to.
    let mut forced = args.to_vec();
    forced.push("--force");
    assert!(helmsman(&forced).status.success());
    assert!(
        std::fs::read_dir(&out).expect("dir").all(|e| !e
            .expect("entry")
            .file_name()
            .to_string_lossy()
            .contains(".tmp-")),
        "a temporary file was left"
    );
}

#[test]
fn import_json_lists_channels_repairs_and_measures() {
    let p = marin("zz_10");
    let out = helmsman(&["import", "--format", "marin", p.to_str().expect("utf-8 path"), "--json"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    assert_eq!(v["rows"], 3844);
    assert!(
        v["channels"]
            .as_array()
            .is_some_and(|c| c.iter().any(|c| c["channel"] == "rudder" && c["note"] == "sign flipped"))
    );
    assert!(v["repairs"].as_array().is_some_and(|r| r.iter().any(|r| r["kind"] == "time_rebuilt")));
    let o = v["measures"]["zigzag"]["overshoots_deg"].as_array().expect("overshoots");
    assert!((o[0].as_f64().unwrap() - 9.33).abs() < 0.1);
    let bad = helmsman(&["import", "--format", "csv", "tests/bad_measured/nan.csv"]);
    assert_eq!(bad.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&bad.stderr).contains("nan.csv:9: column `heading_deg` (heading)"));
}

/// A GPS-like trial (the synth's nominal noise: 0.4 m on the Otello's positions at 10 Hz)
/// without velocity columns: the importer differentiates the positions with a local quadratic
/// over ±0.1 L/U and the replay starts from a fit over the first half length, so the truth's
/// own replay shows speed and drift errors of the noise's size, not of its central difference
/// (±3 m/s, tens of degrees of drift).
#[test]
fn noisy_positions_give_a_sane_initial_state_and_smooth_velocities() {
    use helmsman::cli::run_cmd::{RunSettings, read_script, run_script};
    use helmsman::discover::synth::{self, NoiseLevel};
    let s = ship("ships/otello_ballast.toml");
    let (name, src) = read_script(std::path::Path::new("zigzag.rhai")).expect("standard script");
    let rec = run_script(&s, &name, &src, &RunSettings::default(), &[]).expect("run");
    let data = synth::synthesize(&rec, NoiseLevel::Nominal, 7);
    let text = synth::to_csv(&[synth::ship_comment(&s.name, s.l)], &data.noisy);
    let m = helmsman::data::import_text("noisy.csv", &text, &Format::builtin("csv").unwrap(), &ShipLimits::of(&s))
        .unwrap_or_else(|e| panic!("{e}"));
    assert!(m.velocity_from_positions);
    assert!(m.notes.iter().any(|n| n.contains("local quadratic fit")), "{:?}", m.notes);
    let (u0, v0) = helmsman::data::compare::initial_velocity(&s, &m);
    let truth = rec.samples[0].u;
    assert!((u0 - truth).abs() < 0.02 * truth && v0.abs() < 0.3, "initial u {u0} (truth {truth}), v {v0}");
    let c = compare(&s, &m).expect("replay");
    let rms = |q: Quantity| c.channels.iter().find(|ch| ch.channel == q).unwrap().rms;
    assert!(rms(Quantity::Speed) < 0.6, "speed RMS {} kn", rms(Quantity::Speed));
    assert!(rms(Quantity::Drift) < 1.5, "drift RMS {}°", rms(Quantity::Drift));
}

/// The rudder orders rebuilt from a noisy rudder are the zig-zag's, at every noise level the
/// protocol uses: the KVLCC2 model's rudder (33 samples a second) at nominal noise used to be
/// rebuilt as "port first" at 0 s in half the seeds, and the Otello's at high noise as ramps of
/// 6°, 10° and 0°, which no measure could read. (The counter orders are timed where the raw
/// heading reaches the check angle: at high noise, 0.75° on the heading, that is up to 3.5 s
/// early.)
#[test]
fn noisy_rudders_give_the_zigzags_orders() {
    use helmsman::cli::run_cmd::{RunSettings, read_script, run_script};
    use helmsman::discover::synth::{self, NoiseLevel};
    let (name, src) = read_script(std::path::Path::new("zigzag.rhai")).expect("standard script");
    for (file, noise, within_s) in
        [("ships/kvlcc2_model.toml", NoiseLevel::Nominal, 1.0), ("ships/otello_ballast.toml", NoiseLevel::High, 5.0)]
    {
        let s = ship(file);
        let rec = run_script(&s, &name, &src, &RunSettings::default(), &[]).expect("run");
        let truth = helmsman::measures::zigzag(&rec).expect("a zig-zag");
        for seed in 1..=6 {
            let data = synth::synthesize(&rec, noise, seed);
            let text = synth::to_csv(&[synth::ship_comment(&s.name, s.l)], &data.noisy);
            let m =
                helmsman::data::import_text("noisy.csv", &text, &Format::builtin("csv").unwrap(), &ShipLimits::of(&s))
                    .unwrap_or_else(|e| panic!("{e}"));
            let orders = m.orders();
            let z =
                measures(&m).zigzag.unwrap_or_else(|| panic!("{file} seed {seed}: no zig-zag in {:?}", orders.orders));
            let what = format!("{file} {noise:?} seed {seed}: {:?}", orders.orders);
            assert_eq!(z.first_side, truth.first_side, "{what}");
            assert_eq!(z.rudder_deg.round(), 10.0, "{what}");
            assert_eq!(z.execute_times_s.len(), truth.execute_times_s.len(), "{what}");
            for (a, b) in z.execute_times_s.iter().zip(&truth.execute_times_s) {
                assert!(
                    (a - b).abs() < within_s,
                    "executes {:?} against {:?}: {what}",
                    z.execute_times_s,
                    truth.execute_times_s
                );
            }
        }
    }
}

#[test]
fn a_record_that_starts_with_the_rudder_moving_has_no_held_rudder_before_the_order() {
    // A noise-free synthetic zig-zag starts at the execute: the rudder ramps from 0° at t = 0.
    // The median of that ramp's first stretch read as "the rudder holds +1.05° before the first
    // order"; the rudder before the order is the first sample's, 0°.
    let scratch = temp_dir("ramp-start");
    let dir = scratch.path();
    let path = dir.join("zz.csv");
    let out = Command::new(env!("CARGO_BIN_EXE_helmsman"))
        .args(["synth", "--ship", "ships/otello_ballast.toml", "--script", "zigzag.rhai", "--noise", "none"])
        .args(["--out", path.to_str().expect("UTF-8"), "--force"])
        .current_dir(crate_dir())
        .output()
        .expect("synth");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let m = import(&path, &Format::builtin("csv").expect("csv"), &ShipLimits::of(&ship("ships/otello_ballast.toml")))
        .unwrap_or_else(|e| panic!("{e}"));
    let orders = m.orders();
    assert_eq!(orders.initial_deg, 0.0);
    assert!(!orders.notes.iter().any(|n| n.contains("holds")), "{:?}", orders.notes);
    assert!(orders.orders.first().is_some_and(|o| o.t_s <= 0.1 + 1e-9 && o.rudder_deg == 10.0), "{:?}", orders.orders);
}

/// A record at another scale than the ship file is refused with the scale named: the MARIN
/// records are full scale, and replayed with the 7 m model's file they used to run for 31 s,
/// end on `low_speed`, and let discovery "name" Y'_vvv × −0.07 and N'_v × 0.16 — the scale
/// factor. The same record with the full-scale file is accepted; the model's own run replayed
/// with the full-scale file is refused the other way, with the model scale it implies.
#[test]
fn a_record_at_another_scale_is_refused_with_the_scale_named() {
    let zz = import_marin("zz_10");
    let model = ship("ships/kvlcc2_model.toml");
    let Err(e) = compare(&model, &zz) else { panic!("a full-scale record replayed with the model-scale ship") };
    assert!(e.contains("6.77 × the approach speed") && e.contains("λ = 45.714") && e.contains("full scale"), "{e}");
    let full = ship("ships/kvlcc2_marin.toml");
    assert!(helmsman::data::compare::check_run_speed(&full, &zz).is_ok());

    let scratch = temp_dir("scale");
    let dir = scratch.path();
    let (_, _, model_run) = zigzag_written_and_read("ships/kvlcc2_model.toml", dir);
    let Err(e) = compare(&full, &model_run) else { panic!("a model-scale record replayed with the full-scale ship") };
    // U 1.179 against 7.974 m/s: λ ≈ (7.974/1.179)² = 45.7.
    assert!(e.contains("0.15 × the approach speed") && e.contains("λ = 45."), "{e}");
}

/// A record whose format gives its length is of a ship of that length: the MARIN KVLCC2's
/// 15.5 kn zig-zag (L = 320 m) passes the Otello's speed check and used to be compared on the
/// Otello without a word.
#[test]
fn a_record_of_another_ship_is_refused_by_its_length() {
    let zz = import_marin("zz_10");
    let otello = ship("ships/otello_ballast.toml");
    let Err(e) = compare(&otello, &zz) else { panic!("the KVLCC2 record replayed on the Otello") };
    assert!(e.contains("L = 320 m") && e.contains("another ship"), "{e}");
    assert!(compare(&ship("ships/kvlcc2_marin.toml"), &zz).is_ok());
}

/// A same-ship replay of a record with trial-like position noise misses by as much as a wrong
/// model would, because the start's sway velocity is fitted from noisy positions: compare reports
/// the start floor, the error that start alone gives. Noise-free, the fit is tight and the floor
/// small; with nominal noise (seed 1, the Otello's zig-zag) the fitted v is 0.14 m/s off the
/// truth's 0, and the floor is a sizeable part of the heading error. A record with measured
/// velocities (MARIN) has none.
#[test]
fn compare_reports_the_floor_the_start_state_leaves() {
    let scratch = temp_dir("start-floor");
    let dir = scratch.path();
    let floor_of = |noise: &str| {
        let f = dir.join(format!("zz_{noise}.csv"));
        let f = f.to_str().expect("utf-8 path");
        let synth = helmsman(&[
            "synth",
            "--ship",
            "ships/otello_ballast.toml",
            "--script",
            "zigzag.rhai",
            "--noise",
            noise,
            "--seed",
            "1",
            "--out",
            f,
            "--force",
        ]);
        assert!(synth.status.success(), "{}", String::from_utf8_lossy(&synth.stderr));
        let out = helmsman(&["compare", "--ship", "ships/otello_ballast.toml", "--measured", f, "--json"]);
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        let json: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
        let heading = json["channels"].as_array().unwrap().iter().find(|c| c["channel"] == "heading").unwrap().clone();
        (
            json["replay"]["initial_v_sigma_mps"].as_f64().unwrap(),
            heading["rms"].as_f64().unwrap(),
            heading["start_floor"].as_f64().unwrap(),
        )
    };
    let (sigma_clean, _, floor_clean) = floor_of("none");
    let (sigma, rms, floor) = floor_of("nominal");
    assert!(sigma_clean < 0.02 && floor_clean < 0.3, "noise-free: σ_v {sigma_clean}, floor {floor_clean}°");
    assert!(sigma > 3.0 * sigma_clean && floor > 3.0 * floor_clean, "σ_v {sigma}, floor {floor}°");
    assert!(floor > 0.25 * rms && floor < rms, "floor {floor}° against the RMS {rms}°");
    let zz = marin("zz_10");
    let out = helmsman(&["compare", "--ship", "ships/kvlcc2_marin.toml", "--measured", zz.to_str().unwrap(), "--json"]);
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).expect("json");
    assert!(json["channels"][0]["start_floor"].is_null() && json["replay"]["initial_v_sigma_mps"].is_null());
}

/// Measured-record measures follow the kind of manoeuvre, as `run` classifies it: a direct
/// spiral's first step used to be compared as a turning circle (advance, tactical diameter).
#[test]
fn record_measures_follow_the_kind_of_manoeuvre() {
    use helmsman::script::{ScriptHelmsman, standard_script};
    let s = ship("ships/otello_ballast.toml");
    let params = vec![("steps".to_string(), "10,5,0".to_string()), ("back".to_string(), "false".to_string())];
    let mut h = ScriptHelmsman::compile("spiral.rhai", standard_script("spiral.rhai").unwrap(), &params, None).unwrap();
    let rec = run(&s, &mut h, &RunConfig { duration_s: 20_000.0, ..Default::default() }).unwrap();
    assert_eq!(helmsman::measures::summary::kind(&rec), helmsman::measures::summary::Kind::Spiral);
    assert!(helmsman::measures::turning(&rec).is_some_and(|t| t.advance_m.is_some()), "a turn's measures exist");
    let m = RecordMeasures::of(&rec);
    assert!(m.turning.is_none() && m.zigzag.is_none() && m.pullouts.is_empty(), "{m:?}");
    let zz = import_marin("zz_10");
    let mz = measures(&zz);
    assert!(mz.zigzag.is_some() && mz.turning.is_none());
}
