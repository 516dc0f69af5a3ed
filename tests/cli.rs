//! The command line's answers to settings it cannot run with, and its verdicts on runs that end
//! early: each a clear message and exit code, never a hang, an abort or a silent pass.

use std::io::Read;
use std::process::{Command, Output, Stdio};

const OTELLO: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/ships/otello_ballast.toml");

fn helmsman(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_helmsman")).args(args).output().expect("run helmsman")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Each `(extra arguments, message part)`: an Otello zig-zag run with them exits 2 with the
/// message and no panic.
fn assert_zigzag_refused(cases: &[(&[&str], &str)]) {
    for (extra, want) in cases {
        let mut args = vec!["run", "--ship", OTELLO, "--script", "zigzag.rhai"];
        args.extend_from_slice(extra);
        let o = helmsman(&args);
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{extra:?}: {e}");
        assert!(e.contains(want) && !e.contains("panicked"), "{extra:?}: {e}");
    }
}

#[test]
fn steps_the_integrator_cannot_take_are_refused_with_the_limit() {
    // A zero step never ended, 1e-9 s asked for petabytes of record, NaN and 1000 s integrated
    // nonsense; a negative value is read as a number (not as an unknown option).
    let cases: [(&[&str], &str); 6] = [
        (&["--dt", "0"], "must be a positive number of seconds, not 0"),
        (&["--dt", "nan"], "not NaN"),
        (&["--dt", "-0.1"], "not -0.1"),
        (&["--dt", "1e-9"], "samples, more than"),
        (&["--dt", "1000"], "is longer than 0.05 L/U0"),
        (&["--control-dt", "30"], "is longer than 0.25 L/U0"),
    ];
    assert_zigzag_refused(&cases);
}

#[test]
fn steps_and_rpm_the_roll_or_the_model_cannot_take_are_refused() {
    // 5 s is within 0.05 L/U0 at 1 kn but more than a tenth of the Otello's 17.5 s roll period;
    // NaN, infinite and astern rpm orders are refused as a script's are.
    let cases: [(&[&str], &str); 4] = [
        (&["--speed", "1", "--dt", "5"], "a 10th of the natural roll period T_φ = 17.4"),
        (&["--rpm", "nan"], "the rpm order must be a finite, non-negative number, not NaN"),
        (&["--rpm", "inf"], "not inf"),
        (&["--rpm", "-5"], "not -5"),
    ];
    assert_zigzag_refused(&cases);
    // Without an engine, the initial order is bounded as a script's is.
    let esso = concat!(env!("CARGO_MANIFEST_DIR"), "/ships/esso_osaka.toml");
    let o = helmsman(&["run", "--ship", esso, "--script", "zigzag.rhai", "--rpm", "1e5"]);
    assert!(stderr(&o).contains("more than 3 × the approach rpm 51.0"), "{}", stderr(&o));
}

#[test]
fn a_parameter_or_override_given_twice_is_refused() {
    // The first value used to be dropped without a word.
    for (flag, a, b) in [("--param", "rudder=10", "rudder=20"), ("--set", "roll.gm_m=1.5", "roll.gm_m=2")] {
        let o = helmsman(&["run", "--ship", OTELLO, "--script", "zigzag.rhai", flag, a, flag, b]);
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{e}");
        assert!(e.contains("is given twice") && e.contains(a) && e.contains(b), "{e}");
    }
}

#[test]
fn imo_does_not_pass_a_ship_whose_turns_run_away() {
    // With Y'_vvv not flipped the PCTC's 35° turns end `drift_out_of_range` before 90°: their
    // criteria are failed as not measured, not left out of an "all criteria met".
    let o = helmsman(&["imo", "--ship", OTELLO, "--set", "hull.corrections.y_vvv=1", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("json");
    assert_eq!(v["pass"], false);
    let rows = v["criteria"].as_array().expect("criteria");
    let turning: Vec<&serde_json::Value> =
        rows.iter().filter(|c| c["manoeuvre"].as_str().is_some_and(|m| m.starts_with("turning"))).collect();
    assert_eq!(turning.len(), 4, "advance and tactical diameter, both sides: {turning:?}");
    for c in turning {
        assert!(c["value"].is_null() && c["pass"] == false, "{c}");
        assert!(c["not_measured"].as_str().is_some_and(|s| s.contains("drift_out_of_range")), "{c}");
    }
    // The unmodified ship passes with every criterion measured (6 manoeuvres, 12 criteria).
    let o = helmsman(&["imo", "--ship", OTELLO, "--json"]);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("json");
    assert_eq!(v["pass"], true);
    assert_eq!(v["criteria"].as_array().map(Vec::len), Some(12));
    // The stopping criterion is not simulated, so the verdict says what "all" covers.
    assert!(v["not_simulated"].to_string().contains("stopping"), "{}", v["not_simulated"]);
    let text = String::from_utf8(helmsman(&["imo", "--ship", OTELLO]).stdout).expect("utf-8");
    assert!(text.contains("all criteria simulated are met (stopping is not simulated, see below)"), "{text}");
}

#[test]
fn a_closed_pipe_ends_the_output_quietly() {
    // `helmsman run ... | head -c 10`: the reader has gone before the summary is printed (here
    // the read end is closed at once, before the run ends); the program must not panic.
    let mut child = Command::new(env!("CARGO_BIN_EXE_helmsman"))
        .args(["run", "--ship", OTELLO, "--script", "zigzag.rhai"])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("spawn");
    drop(child.stdout.take());
    let mut e = String::new();
    child.stderr.take().expect("stderr").read_to_string(&mut e).expect("stderr");
    child.wait().expect("wait");
    assert!(!e.contains("panicked") && !e.contains("Broken pipe"), "{e}");
}

#[test]
fn a_forced_sweep_into_an_old_directory_leaves_only_its_own_points() {
    let dir = std::env::temp_dir().join(format!("helmsman-cli-sweep-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let out = dir.to_str().expect("a UTF-8 path");
    let sweep = |range: &str, force: bool| {
        let p = format!("rudder={range}");
        let mut args = vec!["sweep", "--ship", OTELLO, "--script", "zigzag.rhai", "--param", &p, "--out", out];
        if force {
            args.push("--force");
        }
        helmsman(&args)
    };
    assert!(sweep("10:25:5", false).status.success());
    let points = || {
        let mut v: Vec<String> = std::fs::read_dir(&dir)
            .expect("the directory")
            .filter_map(|e| e.ok()?.file_name().into_string().ok())
            .filter(|n| n.starts_with("point_"))
            .collect();
        v.sort();
        v
    };
    assert_eq!(points().len(), 4);
    std::fs::write(dir.join("notes.txt"), "mine").expect("a file of the user's");
    let o = sweep("10:15:5", false);
    assert!(!o.status.success() && stderr(&o).contains("--force"), "{}", stderr(&o));
    let o = sweep("10:15:5", true);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(points(), ["point_0000.csv", "point_0001.csv"]);
    assert!(dir.join("notes.txt").exists(), "only the sweep's own point files are removed");
    std::fs::remove_dir_all(&dir).ok();
}

/// A script in a fresh directory, removed when the returned guard drops.
fn script_file(name: &str, src: &str) -> (tempfile::TempDir, String) {
    let dir = tempfile::Builder::new().prefix("helmsman-cli-").tempdir().expect("temp dir");
    let path = dir.path().join(name);
    std::fs::write(&path, src).expect("write script");
    let p = path.to_string_lossy().into_owned();
    (dir, p)
}

/// MODEL.md §12: the same inputs give the same output. rhai names closures by a hash whose seed
/// was random per process, so an error in a closure read differently in two runs (and a script
/// could steer by a closure's name).
#[test]
fn two_runs_of_a_script_with_a_closure_print_the_same() {
    let (_dir, script) = script_file(
        "closure.rhai",
        "fn step(s) {\n  let f = |x| x / 0;\n  if s.t > 1.0 { f.call(1) } else { 0.0 }\n}\n",
    );
    let once = || helmsman(&["run", "--ship", OTELLO, "--script", &script, "--duration", "2", "--json"]).stdout;
    let first = once();
    assert!(String::from_utf8_lossy(&first).contains("in fn anon$"), "{}", String::from_utf8_lossy(&first));
    assert_eq!(first, once());
}

/// rhai compares and copies nested arrays recursively on the native stack, and the size limits
/// count items, not depth: 5 000 levels overflowed the main thread's stack and aborted the
/// process, record lost. Scripts run on threads with a stack for the deepest nesting the limits
/// allow.
#[test]
fn deeply_nested_arrays_do_not_overflow_the_stack() {
    let src = "fn step(s) {\n  if s.t < 0.05 {\n    let a = [];\n    for i in 0..6000 { a = [a]; }\n    let b = a == a;\n  }\n  0.0\n}\n";
    let (dir, script) = script_file("deep.rhai", src);
    let out = dir.path().join("deep.csv");
    let o =
        helmsman(&["run", "--ship", OTELLO, "--script", &script, "--duration", "0.3", "--out", &out.to_string_lossy()]);
    assert!(o.status.success(), "exit {:?}: {}", o.status, stderr(&o));
    assert!(out.exists(), "the record is written");
}

/// A string limit hit printing a deeply nested array is a script error, reported at the `fn`,
/// in about a second: the re-run under rhai's debugger that looked for its statement copied the
/// array at every level of the recursion and grew to 24 GB.
#[test]
fn a_size_limit_hit_deep_in_nested_data_is_a_quick_script_error() {
    let src = "fn step(s) {\n  if s.t > 0.05 {\n    let a = [];\n    for i in 0..5010 { a = [a]; }\n    let x = a.to_string();\n  }\n  0.0\n}\n";
    let (_dir, script) = script_file("deep_string.rhai", src);
    let o = helmsman(&["run", "--ship", OTELLO, "--script", &script, "--duration", "0.3", "--json"]);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap_or_else(|e| panic!("{e}: {}", stderr(&o)));
    assert_eq!(v["end"]["reason"], "script_error", "{v}");
    let m = v["end"]["message"].as_str().unwrap_or_default();
    assert!(m.contains("deep_string.rhai:1:1:") && m.contains("Length of string exceeds the sandbox limit"), "{m}");
}
