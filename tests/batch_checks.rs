//! The batch commands' answers found wanting by an acceptance test: a pull-out's steady diameter
//! from a sliver of track, targets and free parameters `calibrate` must refuse before it fits,
//! sweep points that failed without a reason, and the IMO table's missing pull-outs and stopping
//! test. Each test fails without its fix.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const OTELLO: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/ships/otello_ballast.toml");
const KVLCC2: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/ships/kvlcc2_model.toml");
const TRIALS: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/ships/trials/otello.toml");

fn helmsman(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_helmsman")).args(args).output().expect("run helmsman")
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// A fresh directory for one test's files.
fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("helmsman-batch-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("scratch directory");
    dir
}

fn path_str(p: &Path) -> &str {
    p.to_str().expect("a UTF-8 path")
}

/// The shipped targets with the first `from` replaced by `to`, written as `name` in `dir`, and
/// the 1-based line of the change.
fn targets_with(dir: &Path, name: &str, from: &str, to: &str) -> (PathBuf, usize) {
    let good = std::fs::read_to_string(TRIALS).expect("the shipped targets");
    let line = good.lines().position(|l| l.contains(from)).expect("in the targets file") + 1;
    let path = dir.join(name);
    std::fs::write(&path, good.replacen(from, to, 1)).expect("write targets");
    (path, line)
}

/// `calibrate` with `targets` and `--free free` (and `extra`) is refused (exit 2) with `want`.
fn assert_calibrate_refused(targets: &Path, free: &str, extra: &[&str], want: &[&str]) {
    let mut args = vec!["calibrate", "--ship", OTELLO, "--targets", path_str(targets), "--free", free];
    args.extend_from_slice(extra);
    let o = helmsman(&args);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{free} {extra:?}: {e}{}", stdout(&o));
    for w in want {
        assert!(e.contains(w), "{free} {extra:?}: wants `{w}` in: {e}");
    }
}

#[test]
fn a_measured_pullout_turn_gives_the_steady_diameter_of_its_rate_not_of_a_sliver() {
    // The pull-out returns the rudder at 360°; the measured record holds a few noisy samples past
    // it, which a circle fit read as 0.010 L. 2V/r of the steady turn is ≈ 4.6 L.
    let dir = scratch("pullout");
    let csv = dir.join("po1.csv");
    let o = helmsman(&[
        "synth",
        "--ship",
        OTELLO,
        "--script",
        "pullout.rhai",
        "--param",
        "rudder=20",
        "--param",
        "sides=starboard",
        "--out",
        path_str(&csv),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = helmsman(&["import", "--format", "csv", "--ship", OTELLO, path_str(&csv)]);
    let out = stdout(&o);
    assert!(o.status.success(), "{}", stderr(&o));
    let d: f64 = out
        .split("steady: diameter ")
        .nth(1)
        .and_then(|r| r.split(' ').next())
        .and_then(|v| v.parse().ok())
        .unwrap_or_else(|| panic!("no steady diameter in: {out}"));
    assert!((4.0..5.5).contains(&d), "steady diameter {d} L: {out}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn calibrate_refuses_non_finite_values_and_bad_tolerances_with_file_line_and_field() {
    let dir = scratch("nan");
    let (nan, line) = targets_with(&dir, "t_nan.toml", "value = 8.5", "value = nan");
    assert_calibrate_refused(
        &nan,
        "hull.corrections.n_v",
        &[],
        &[&format!("t_nan.toml:{line}: "), "field `value`", "NaN"],
    );
    for (tol, shown) in [("0.0", "not 0"), ("-1.0", "not -1"), ("inf", "not inf"), ("nan", "not NaN")] {
        let (p, line) = targets_with(&dir, "t_tol.toml", "tolerance = 1.0", &format!("tolerance = {tol}"));
        assert_calibrate_refused(
            &p,
            "hull.corrections.n_v",
            &[],
            &[&format!("t_tol.toml:{line}: "), "field `tolerance`", shown],
        );
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn calibrate_refuses_a_parameter_freed_twice_or_one_it_cannot_free() {
    let t = Path::new(TRIALS);
    assert_calibrate_refused(
        t,
        "hull.corrections.n_v,hull.corrections.n_v",
        &[],
        &["hull.corrections.n_v is given twice"],
    );
    assert_calibrate_refused(
        t,
        "hull.lpp_m",
        &[],
        &["--free hull.lpp_m: not a parameter calibrate can free", "n_v", "effects.rudder_lift.scale"],
    );
}

#[test]
fn calibrate_refuses_a_measure_the_manoeuvre_does_not_give_with_its_line_and_what_it_gives() {
    let dir = scratch("measures");
    // The 10°/10° zig-zag gives three overshoots, not six.
    let (p, line) = targets_with(&dir, "t_os5.toml", "overshoots_deg[1]", "overshoots_deg[5]");
    assert_calibrate_refused(
        &p,
        "hull.corrections.n_v",
        &[],
        &[
            &format!("t_os5.toml:{line}: "),
            "`overshoots_deg[5]` is not one this manoeuvre gives",
            "overshoots_deg[0..2]",
        ],
    );
    // A turn gives no overshoot at all.
    let (p, line) =
        targets_with(&dir, "t_os0.toml", "\"advance_L\", value = 3.1", "\"overshoots_deg[0]\", value = 3.1");
    assert_calibrate_refused(
        &p,
        "hull.corrections.n_v",
        &[],
        &[&format!("t_os0.toml:{line}: "), "turn 15 starboard", "advance_L"],
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn calibrate_checks_its_out_file_before_the_fit() {
    let dir = scratch("out");
    let out = dir.join("cal1.toml");
    std::fs::write(&out, "# an earlier calibration\n").expect("write");
    let started = std::time::Instant::now();
    assert_calibrate_refused(
        Path::new(TRIALS),
        "hull.corrections.n_v",
        &["--out", path_str(&out)],
        &["already exists; not replacing it (use --force)"],
    );
    // The fit takes seconds; the refusal none of them.
    assert!(started.elapsed().as_secs_f64() < 2.0, "refused after {:?}", started.elapsed());
    assert_eq!(std::fs::read_to_string(&out).expect("read"), "# an earlier calibration\n");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_failed_sweep_point_shows_its_error_and_no_measures() {
    let args = ["sweep", "--ship", OTELLO, "--script", "zigzag.rhai", "--param", "rudder=35:40:5"];
    let o = helmsman(&args);
    let out = stdout(&o);
    let row = out.lines().find(|l| l.contains("script_error")).unwrap_or_else(|| panic!("no failed row: {out}"));
    assert!(row.split_whitespace().skip(2).all(|m| m == "—"), "a failed run's measures are not zero: {row}");
    assert!(out.contains("beyond the ship's maximum 35.0°"), "the error is shown: {out}");
    let mut json_args = args.to_vec();
    json_args.push("--json");
    let v: serde_json::Value = serde_json::from_slice(&helmsman(&json_args).stdout).expect("JSON");
    let failed = &v["points"][1];
    assert_eq!(failed["end"], "script_error");
    assert!(failed["error"].as_str().is_some_and(|e| e.contains("beyond the ship's maximum")), "{failed}");
    assert!(failed["measures"].get("max_heel_deg").is_none(), "{failed}");
}

#[test]
fn sweep_options_have_help_texts() {
    let help = stdout(&helmsman(&["sweep", "--help"]));
    for flag in ["--ship <SHIP>", "--script <SCRIPT>", "--force", "--json"] {
        let line = help.lines().find(|l| l.trim_start().starts_with(flag)).unwrap_or_else(|| panic!("{flag}: {help}"));
        assert!(line.trim_start()[flag.len()..].trim().len() > 5, "{flag} has no help: {line}");
    }
}

#[test]
fn the_imo_table_shows_the_pullout_residuals_and_says_the_stopping_test_is_not_simulated() {
    let o = helmsman(&["imo", "--ship", KVLCC2]);
    let out = stdout(&o);
    let port = out
        .lines()
        .find(|l| l.starts_with("turning_35_port") && l.contains("residual"))
        .unwrap_or_else(|| panic!("no port pull-out: {out}"));
    assert!(port.contains("-0.92"), "{port}");
    assert!(out.lines().any(|l| l.starts_with("turning_35_starboard") && l.contains("residual")), "{out}");
    assert!(out.contains("stopping (MSC.137(76) §5.4") && out.contains("not simulated"), "{out}");
}
