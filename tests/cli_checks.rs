//! The command line's output and its refusals: stdout errors reported instead of a panic, sweep
//! workers and ranges bounded, steps that cannot be taken refused, a fine step that can run,
//! negative numbers read as values, measures printed with their digits, `--set` errors naming
//! the `--set`, and tables whose columns do not run into each other.

use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

fn helmsman(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_helmsman")).args(args).output().expect("run helmsman")
}

/// Runs helmsman with a time limit: killed (and the test failed) when it takes longer.
fn helmsman_within(args: &[&str], limit: Duration) -> Output {
    let mut child = Command::new(env!("CARGO_BIN_EXE_helmsman"))
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("run helmsman");
    let started = Instant::now();
    while child.try_wait().expect("wait").is_none() {
        if started.elapsed() > limit {
            child.kill().ok();
            child.wait().ok();
            panic!("{args:?} still running after {limit:?}");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    child.wait_with_output().expect("output")
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn assert_refused(args: &[&str], want: &str) {
    let o = helmsman(args);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{args:?}: {e}");
    assert!(e.contains(want) && !e.contains("panicked"), "{args:?}: wanted `{want}` in: {e}");
}

const RUN_ZIGZAG: [&str; 5] = ["run", "--ship", "otello_ballast.toml", "--script", "zigzag.rhai"];

fn with<'a>(base: &[&'a str], extra: &[&'a str]) -> Vec<&'a str> {
    base.iter().chain(extra).copied().collect()
}

#[test]
fn a_full_stdout_is_one_error_line_and_exit_2_not_a_panic() {
    let Ok(full) = std::fs::OpenOptions::new().write(true).open("/dev/full") else {
        eprintln!("no /dev/full here; skipped");
        return;
    };
    let commands: [&[&str]; 6] = [
        &RUN_ZIGZAG,
        &["run", "--ship", "otello_ballast.toml", "--script", "zigzag.rhai", "--json"],
        &["ship", "otello_ballast.toml"],
        &["ship", "otello_ballast.toml", "--json"],
        &["sweep", "--ship", "otello_ballast.toml", "--script", "zigzag.rhai", "--param", "rudder=5:10:5"],
        &["imo", "--ship", "otello_ballast.toml"],
    ];
    for args in commands {
        let o = Command::new(env!("CARGO_BIN_EXE_helmsman"))
            .args(args)
            .stdout(Stdio::from(full.try_clone().expect("clone")))
            .output()
            .expect("run helmsman");
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {e}");
        assert_eq!(e.lines().count(), 1, "{args:?}: {e}");
        assert!(e.starts_with("helmsman: writing stdout: No space left on device"), "{args:?}: {e}");
    }
}

#[test]
fn sweep_workers_are_bounded_and_none_is_refused() {
    let sweep = ["sweep", "--ship", "otello_ballast.toml", "--script", "zigzag.rhai", "--param", "rudder=5:10:5"];
    // 100 000 workers for two points started 13,500 threads that took minutes to end.
    let o = helmsman_within(&with(&sweep, &["--jobs", "100000"]), Duration::from_secs(30));
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(stdout(&o).lines().filter(|l| l.contains("script_stop")).count(), 2, "{}", stdout(&o));
    assert_refused(&with(&sweep, &["--jobs", "0"]), "--jobs 0: a sweep needs at least one worker thread");
    // A negative count is a value clap reads and refuses, not an unknown option.
    let o = helmsman(&with(&sweep, &["--jobs", "-3"]));
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("invalid value '-3' for '--jobs"), "{}", stderr(&o));
}

#[test]
fn sweep_ranges_that_are_not_finite_or_too_fine_are_refused() {
    let cases = [
        ("rudder=5:inf:1", "`inf` is not a finite number"),
        ("rudder=-inf:5:1", "`-inf` is not a finite number"),
        ("rudder=5:nan:1", "`nan` is not a finite number"),
        ("rudder=5:6:inf", "`inf` is not a finite number"),
        ("rudder=5:6:1e-300", "points is too many (at most 10000)"),
    ];
    for (param, want) in cases {
        let args = ["sweep", "--ship", "otello_ballast.toml", "--script", "zigzag.rhai", "--param", param];
        assert_refused(&args, &format!("--param {param}: "));
        assert_refused(&args, want);
    }
}

#[test]
fn a_control_step_shorter_than_the_integration_step_is_refused() {
    assert_refused(
        &with(&RUN_ZIGZAG, &["--control-dt", "0.033", "--dt", "0.1"]),
        "the control step 0.033 s (--control-dt) is shorter than the integration step 0.1 s (--dt): a control step is a whole number of integration steps",
    );
    // Against the default step, which is named as such.
    assert_refused(&with(&RUN_ZIGZAG, &["--control-dt", "0.05"]), "integration step 0.1 s (the default");
    // A longer one, not a whole multiple, runs (the integration step is shortened to fit).
    let o = helmsman(&with(&RUN_ZIGZAG, &["--control-dt", "0.15", "--dt", "0.1"]));
    assert!(o.status.success(), "{}", stderr(&o));
}

#[test]
fn a_fine_step_runs_within_the_default_backstop_and_an_explicit_huge_record_is_refused() {
    // 1600 L/U0 at 0.01 s would be 3.4e6 samples: the backstop records at most 2e6.
    let o = helmsman(&with(&RUN_ZIGZAG, &["--dt", "0.01"]));
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).contains("ended `script_stop`"), "{}", stdout(&o));
    assert_refused(
        &with(&RUN_ZIGZAG, &["--dt", "0.01", "--duration", "40000"]),
        "would record 4.000e6 samples, more than 2e6: take a longer step or a shorter --duration",
    );
    // The backstop itself, in the library.
    let ship = helmsman::cli::load_ship("otello_ballast.toml".as_ref(), &Default::default()).expect("ship");
    let fine = helmsman::cli::run_cmd::RunSettings { dt: Some(0.01), ..Default::default() };
    let (backstop, shortened) = fine.backstop(&ship);
    assert!(shortened && backstop / 0.01 <= helmsman::sim::MAX_SAMPLES, "{backstop}");
    let cfg = fine.run_config(&ship);
    cfg.check_steps(&ship, ship.approach.speed_mps).expect("the default backstop passes the sample check");
    // Not below MIN_BACKSTOP_L_PER_U: a step of a nanosecond is refused, not run for 2 ms.
    let tiny = helmsman::cli::run_cmd::RunSettings { dt: Some(1e-9), ..Default::default() };
    assert!(!tiny.backstop(&ship).1);
    let (full, shortened) = helmsman::cli::run_cmd::RunSettings::default().backstop(&ship);
    assert!(!shortened);
    assert!((full - helmsman::cli::run_cmd::BACKSTOP_L_PER_U * ship.l / ship.approach.speed_mps).abs() < 1e-9);
}

#[test]
fn imo_at_a_low_speed_is_not_told_to_take_options_it_does_not_have() {
    let o = helmsman(&["imo", "--ship", "otello_ballast.toml", "--speed", "0.5", "--json"]);
    let e = stderr(&o);
    assert!(!e.contains("--duration") && !e.contains("longer step"), "{e}");
    assert!(o.status.success(), "{e}");
    // So slow that even the shortened backstop would record too much: refused in imo's terms.
    let o = helmsman(&["imo", "--ship", "otello_ballast.toml", "--speed", "0.001"]);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{e}");
    assert!(e.contains("more than 2e6: imo takes no --dt or --duration") && e.contains("higher --speed"), "{e}");
}

#[test]
fn negative_speeds_are_values_with_the_proper_message_everywhere() {
    let o = helmsman(&["ship", "otello_ballast.toml", "--speed", "-3"]);
    let text = stdout(&o) + stderr(&o).as_str();
    assert!(!text.contains("unexpected argument") && text.contains("must be positive"), "{text}");
    assert_refused(&["imo", "--ship", "otello_ballast.toml", "--speed", "-3"], "the approach speed must be positive");
    assert_refused(&with(&RUN_ZIGZAG, &["--speed", "-3"]), "the approach speed must be positive");
}

#[test]
fn small_measures_keep_their_digits_and_no_zero_is_negative() {
    use helmsman::cli::run_cmd::fmt_measure;
    assert_eq!(fmt_measure(0.0047, 2), "0.0047");
    assert_eq!(fmt_measure(-0.0047, 2), "-0.0047");
    assert_eq!(fmt_measure(0.001, 2), "0.0010");
    assert_eq!(fmt_measure(0.000_999_999_9, 2), "0.0010");
    assert_eq!(fmt_measure(0.099_99, 2), "0.10");
    assert_eq!(fmt_measure(10.0, 2), "10.00");
    assert_eq!(fmt_measure(715.85652, 4), "715.8565");
    assert_eq!(fmt_measure(-0.0, 2), "0.00");
    assert_eq!(fmt_measure(3.0e-9, 4), "3.0e-9");
    let o = helmsman(&["run", "--ship", "otello_ballast.toml", "--script", "pullout.rhai"]);
    let out = stdout(&o);
    let rates = out.lines().find(|l| l.contains("residual_rates_degps")).unwrap_or_else(|| panic!("{out}"));
    let values: Vec<&str> = rates.split_whitespace().skip(1).map(|v| v.trim_end_matches(',')).collect();
    assert!(values.iter().all(|v| v.parse::<f64>().is_ok_and(|x| x != 0.0)), "rounded to zero: {rates}");
    assert_eq!(values, ["0.0047", "-0.0047"], "{rates}");
    let o = helmsman(&with(&RUN_ZIGZAG, &["--param", "rudder=0.001"]));
    let out = stdout(&o);
    let angles = out.lines().find(|l| l.contains("check_angles_deg")).unwrap_or_else(|| panic!("{out}"));
    assert!(angles.contains("0.0010, 0.0010, 0.0010"), "{angles}");
}

#[test]
fn a_ship_without_a_roll_model_shows_no_heel_measures() {
    let o = helmsman(&["run", "--ship", "esso_osaka.toml", "--script", "autopilot.rhai"]);
    let out = stdout(&o);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(!out.contains("max_heel_deg") && out.contains("no roll model"), "{out}");
    let o = helmsman(&["sweep", "--ship", "esso_osaka.toml", "--script", "zigzag.rhai", "--param", "rudder=5:10:5"]);
    let out = stdout(&o);
    for row in out.lines().filter(|l| l.contains("script_stop")) {
        assert!(row.trim_end().ends_with('—'), "a heel without a roll model: {row}");
    }
}

#[test]
fn set_errors_name_the_set_and_the_full_field_path() {
    assert_refused(
        &["run", "--ship", "esso_osaka.toml", "--script", "zigzag.rhai", "--set", "roll.gm_m=2"],
        "field `roll.kg_m`: missing (the table `roll` has no `kg_m`) (after --set roll.gm_m=2)",
    );
    assert_refused(
        &["run", "--ship", "otello_ballast.toml", "--script", "zigzag.rhai", "--set", "rudder.lift_table.c_l=[0,1]"],
        "must have equal lengths (10, 2, 10) (after --set rudder.lift_table.c_l=[0,1])",
    );
    // With several, the one that breaks the ship.
    assert_refused(
        &["ship", "esso_osaka.toml", "--set", "approach.speed_kn=10", "--set", "roll.gm_m=2"],
        "(after --set roll.gm_m=2)",
    );
}

#[test]
fn imo_table_columns_line_up() {
    let o = helmsman(&["imo", "--ship", "otello_ballast.toml"]);
    let out = stdout(&o);
    let header = out.lines().find(|l| l.starts_with("manoeuvre")).unwrap_or_else(|| panic!("{out}"));
    let byte = header.find("verdict").unwrap_or_else(|| panic!("no verdict column: {header}"));
    let verdict_at = header[..byte].chars().count();
    let rows: Vec<&str> = out.lines().filter(|l| l.ends_with(" pass") || l.contains(" FAIL")).collect();
    assert_eq!(rows.len(), 12, "{out}");
    for row in rows {
        let cells: Vec<char> = row.chars().collect();
        assert_eq!(cells[verdict_at - 1], ' ', "{row}");
        assert!(cells[verdict_at..].iter().collect::<String>().starts_with("pass"), "{header}\n{row}");
    }
}

#[test]
fn sweep_columns_are_apart_and_failed_points_are_named_compactly() {
    let o =
        helmsman(&["sweep", "--ship", "otello_ballast.toml", "--script", "zigzag.rhai", "--param", "rudder=35:40:5"]);
    let out = stdout(&o);
    let row = out.lines().find(|l| l.contains("script_error")).unwrap_or_else(|| panic!("{out}"));
    assert!(row.contains("40.000  script_error"), "the end runs into the parameter: {row}");
    let header = out.lines().next().expect("header");
    let end_of = |l: &str, w: &str| l.find(w).map(|i| l[..i + w.len()].chars().count());
    assert_eq!(end_of(header, "end"), end_of(row, "script_error"), "{header}\n{row}");
    // A point that fails to start is named by a compact value, not 301 digits.
    let args = ["sweep", "--ship", "otello_ballast.toml", "--script", "zigzag.rhai", "--param", "rudder=1e300:1e300:1"];
    let o = helmsman(&args);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{e}");
    assert!(e.starts_with("helmsman: rudder = 1.000000e300: ") && e.lines().next().unwrap().len() < 200, "{e}");
}

#[test]
fn ship_options_have_help_texts() {
    let help = stdout(&helmsman(&["ship", "--help"]));
    let line = help.lines().find(|l| l.trim_start().starts_with("--json")).unwrap_or_else(|| panic!("{help}"));
    assert!(line.trim_start()["--json".len()..].trim().len() > 5, "--json has no help: {line}");
}

#[test]
fn record_csv_times_are_rounded_and_no_value_is_negative_zero() {
    let dir = std::env::temp_dir().join(format!("helmsman-cli-checks-csv-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("dir");
    let out = dir.join("zigzag.csv");
    let o = helmsman(&with(&RUN_ZIGZAG, &["--out", out.to_str().expect("utf-8"), "--force"]));
    assert!(o.status.success(), "{}", stderr(&o));
    let text = std::fs::read_to_string(&out).expect("read");
    let mut lines = text.lines();
    let header = lines.next().expect("header");
    assert!(header.starts_with("t_s,x_m,y_m,heading_deg,"), "the columns are a contract: {header}");
    let drift = header.split(',').position(|c| c == "drift_deg").expect("drift_deg");
    for (i, line) in lines.enumerate() {
        let cells: Vec<&str> = line.split(',').collect();
        let t = cells[0];
        assert!(t.split('.').nth(1).is_none_or(|d| d.len() <= 9), "line {}: t_s {t}", i + 2);
        assert!(cells.iter().all(|c| *c != "-0"), "line {}: a negative zero: {line}", i + 2);
        assert_ne!(cells[drift], "-0");
    }
    assert!(text.contains("\n0.3,") && text.contains("\n0.7,"), "the times are not rounded");
    std::fs::remove_dir_all(&dir).ok();
}

/// MSC.137(76) turns at 35° or the largest angle the rudder allows: a ship whose stop is 30°
/// turns at 30° (the turning script refuses an angle beyond the stop, so 35° was a script error).
#[test]
fn imo_turns_a_ship_with_a_smaller_stop_at_its_stop() {
    let o = helmsman(&["imo", "--ship", "otello_ballast.toml", "--set", "rudder.max_deg=30", "--json"]);
    assert!(o.status.success() || o.status.code() == Some(1), "{}", stderr(&o));
    let report: serde_json::Value = serde_json::from_str(&stdout(&o)).expect("JSON");
    for side in ["turning_35_starboard", "turning_35_port"] {
        let m = &report["manoeuvres"][side];
        assert_eq!(m["end"], "script_stop", "{side}: {m}");
        let rudder = m["measures"]["rudder_deg"].as_f64().unwrap_or_else(|| panic!("{side}: {m}"));
        assert!((rudder.abs() - 30.0).abs() < 1e-9, "{side}: {rudder}°");
    }
}

/// An rpm the engine cannot give: `--rpm` beyond 1.05 × MCR (110.25 rpm on the Otello) is
/// refused; a script's order beyond it is capped, as a telegraph is at full ahead, and said once
/// (it was capped silently, the record's rpm order column showing 110.25).
#[test]
fn an_rpm_beyond_the_engine_is_refused_or_said_to_be_capped() {
    let o = helmsman(&["run", "--ship", "otello_ballast.toml", "--script", "zigzag.rhai", "--rpm", "1e9"]);
    assert_eq!(o.status.code(), Some(2), "{}", stdout(&o));
    assert!(stderr(&o).contains("above what the engine gives, 110.25 rpm"), "{}", stderr(&o));
    let dir = std::env::temp_dir().join(format!("helmsman_rpm_cap_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let script = dir.join("full_ahead.rhai");
    std::fs::write(
        &script,
        "fn step(s) {\n    if s.t > 20.0 { stop(\"done\"); }\n    #{ rudder: 0.0, rpm: 1000.0 }\n}\n",
    )
    .unwrap();
    let script = script.to_str().unwrap();
    let o = helmsman(&["run", "--ship", "otello_ballast.toml", "--script", script]);
    assert!(o.status.success(), "{}", stderr(&o));
    let notes: Vec<String> = stdout(&o).lines().filter(|l| l.contains("capped")).map(str::to_string).collect();
    assert_eq!(notes, ["  note: at 0.0 s the rpm order 1000.00 capped at the engine's limit 110.25 rpm (1.05 × MCR)"]);
    let o = helmsman(&["run", "--ship", "otello_ballast.toml", "--script", script, "--json"]);
    let report: serde_json::Value = serde_json::from_str(&stdout(&o)).expect("JSON");
    let logs = report["log"].as_array().expect("the log");
    assert_eq!(logs.iter().filter(|l| l["text"].as_str().is_some_and(|t| t.contains("capped"))).count(), 1, "{logs:?}");
    assert_eq!(report["rpm_capped"]["t_s"], 0.0, "{}", report["rpm_capped"]);
    assert!(
        report["rpm_capped"]["text"].as_str().is_some_and(|t| t.contains("capped at the engine's limit 110.25 rpm"))
    );
    let o = helmsman(&["run", "--ship", "otello_ballast.toml", "--script", "zigzag.rhai", "--json"]);
    let report: serde_json::Value = serde_json::from_str(&stdout(&o)).expect("JSON");
    assert!(report["rpm_capped"].is_null(), "{}", report["rpm_capped"]);
    let _ = std::fs::remove_dir_all(&dir);
}

/// A sweep's table shows the measures of its points' manoeuvre: a zig-zag's three overshoots and
/// no advance (its rows were "—" under advance and dropped the third overshoot), a turn's advance,
/// transfer and tactical diameter and no overshoot.
#[test]
fn sweep_tables_show_the_measures_of_their_manoeuvre() {
    let table = |script: &str, range: &str| {
        let o = helmsman(&["sweep", "--ship", "otello_ballast.toml", "--script", script, "--param", range]);
        assert!(o.status.success(), "{}", stderr(&o));
        stdout(&o)
    };
    let zz = table("zigzag.rhai", "rudder=10:20:10");
    let header = zz.lines().next().unwrap();
    assert!(header.contains("overshoots_deg") && !header.contains("advance_L"), "{zz}");
    for row in zz.lines().skip(1) {
        let overshoots = row.split_whitespace().nth(2).unwrap_or_default();
        assert_eq!(overshoots.split('/').count(), 3, "{row}");
    }
    let tc = table("turning.rhai", "rudder=20:35:15");
    let header = tc.lines().next().unwrap();
    assert!(header.contains("advance_L") && header.contains("transfer_L") && !header.contains("overshoots"), "{tc}");
}
