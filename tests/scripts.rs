//! The scripting layer: the error classes (each with its position), the sandbox (each escape
//! attempt), the host functions, and the standard library's behaviour on the KVLCC2 model.

use helmsman::measures::zigzag;
use helmsman::model::Ship;
use helmsman::script::{RecordedInputs, ScriptError, ScriptHelmsman, standard_script, standard_scripts};
use helmsman::sim::{EndReason, Record, RunConfig, run};
use std::collections::BTreeMap;
use std::path::Path;

fn kvlcc2() -> Ship {
    Ship::load(Path::new("ships/kvlcc2_model.toml"), &[]).expect("the KVLCC2 model loads")
}

fn kv(pairs: &[(&str, &str)]) -> Vec<(String, String)> {
    pairs.iter().map(|(k, v)| (k.to_string(), v.to_string())).collect()
}

fn compile(src: &str) -> Result<ScriptHelmsman, ScriptError> {
    ScriptHelmsman::compile("t.rhai", src, &[], None)
}

/// Runs `src` on the KVLCC2 model for `duration` seconds.
fn run_src(src: &str, params: &[(&str, &str)], duration: f64) -> Record {
    let mut h = ScriptHelmsman::compile("t.rhai", src, &kv(params), None).unwrap_or_else(|e| panic!("{e}"));
    run(&kvlcc2(), &mut h, &RunConfig { duration_s: duration, ..Default::default() }).unwrap()
}

/// Runs a standard script on the KVLCC2 model.
fn run_std(name: &str, params: &[(&str, &str)], cfg: RunConfig) -> Record {
    let src = standard_script(name).unwrap_or_else(|| panic!("no standard script {name}"));
    let mut h = ScriptHelmsman::compile(name, src, &kv(params), None).unwrap_or_else(|e| panic!("{e}"));
    run(&kvlcc2(), &mut h, &cfg).unwrap()
}

fn long(duration_s: f64) -> RunConfig {
    RunConfig { duration_s, ..Default::default() }
}

/// The run ended with a script error; its message.
fn script_error(rec: &Record) -> &str {
    assert_eq!(rec.end.reason, EndReason::ScriptError, "expected a script error, got {:?}", rec.end);
    &rec.end.message
}

// ---- error classes ------------------------------------------------------------------------

#[test]
fn syntax_error_has_line_column_and_caret() {
    let e = compile("let a = 1;\nlet b = ;\nfn step(s) { 0.0 }\n").unwrap_err();
    assert_eq!((e.line, e.column), (Some(2), Some(9)), "{e}");
    let text = e.to_string();
    assert!(text.starts_with("t.rhai:2:9: syntax error"), "{text}");
    let lines: Vec<&str> = text.lines().collect();
    assert_eq!(lines[1], "let b = ;");
    assert_eq!(lines[2], "        ^");
}

#[test]
fn runtime_error_in_a_helper_points_inside_the_helper() {
    let src = "fn helper(x) {\n    let y = x + 1;\n    y + undefined_thing\n}\nfn step(s) {\n    helper(1)\n}\n";
    let rec = run_src(src, &[], 10.0);
    let m = script_error(&rec);
    assert!(m.starts_with("t.rhai:3:9: "), "{m}");
    assert!(m.contains("undefined_thing") && m.contains("helper"), "{m}");
    assert!(m.ends_with("    y + undefined_thing\n        ^"), "{m}");
    assert_eq!(rec.end.t_s, 0.0);
}

#[test]
fn thrown_error_is_positioned_and_shown_as_given() {
    let rec = run_src("fn step(s) {\n  if s.t > 1.0 { throw \"too late\"; }\n  0.0\n}", &[], 10.0);
    let m = script_error(&rec);
    assert!(m.starts_with("t.rhai:2:18: too late"), "{m}");
    assert!(rec.end.t_s > 1.0 && rec.end.t_s < 1.1, "{:?}", rec.end);
}

#[test]
fn top_level_error_comes_from_compile() {
    let e = compile("let x = [1, 2];\nlet y = x[5];\nfn step(s) { 0.0 }").unwrap_err();
    assert_eq!(e.line, Some(2), "{e}");
    assert!(e.to_string().starts_with("t.rhai:2:"), "{e}");
}

#[test]
fn runaway_loop_is_stopped_by_the_operation_limit() {
    // Shown at the loop that ran away, with its source line and a caret.
    let rec = run_src("let a = 1;\nfn step(s) {\n    let i = 0;\n    loop { i += 1; }\n}", &[], 10.0);
    let m = script_error(&rec);
    assert!(m.starts_with("t.rhai:4:5: `step` ran more than 100000 operations"), "{m}");
    assert!(m.ends_with("    loop { i += 1; }\n    ^"), "{m}");
    // The loop still running, not one that has ended before it.
    let src = "fn step(s) {\n  for i in 0..3 { }\n  let x = 0;\n  while x >= 0 { x += 1; }\n}";
    let m = script_error(&run_src(src, &[], 10.0)).to_string();
    assert!(m.starts_with("t.rhai:4:3: "), "{m}");
    // In init too, named.
    let rec = run_src("fn step(s) { 0.0 }\nfn init(s) { while true { } }", &[], 10.0);
    let m = script_error(&rec);
    assert!(m.starts_with("t.rhai:2:14:") && m.contains("`init`"), "{m}");
    // A loop in a helper: shown in the helper, which is named.
    let rec = run_src("fn spin() { loop { } }\nfn step(s) {\n  spin()\n}", &[], 10.0);
    let m = script_error(&rec);
    assert!(m.starts_with("t.rhai:1:13:") && m.contains("operations") && m.contains("(in fn spin)"), "{m}");
    // A loop that runs away only on the state the failed step found: shown at `fn step`.
    let src = "let n = 0;\nfn step(s) {\n  n += 1;\n  if n == 1 { loop { } }\n  0.0\n}";
    let m = script_error(&run_src(src, &[], 10.0)).to_string();
    assert!(m.starts_with("t.rhai:2:1: `step` ran more than"), "{m}");
    // And at the top level, from compile.
    let e = compile("let n = 0;\nwhile true { n += 1; }\nfn step(s) { 0.0 }").unwrap_err();
    assert!(e.to_string().starts_with("t.rhai:2:1: ") && e.message.contains("operations"), "{e}");
}

#[test]
fn the_operation_limit_is_per_step() {
    // About 40 000 operations per call: far more than the limit over the run, well under it in
    // any one step.
    let src = "fn step(s) { let x = 0; for i in 0..10000 { x += i; } 0.0 }";
    let rec = run_src(src, &[], 1.0);
    assert_eq!(rec.end.reason, EndReason::Duration, "{:?}", rec.end);
}

#[test]
fn runaway_recursion_is_stopped() {
    let rec = run_src("fn f(n) { f(n + 1) }\nfn step(s) { f(0) }", &[], 1.0);
    let m = script_error(&rec);
    assert!(m.starts_with("t.rhai:1:11: ") && m.contains("nested deeper") && m.contains("(in fn f)"), "{m}");
}

#[test]
fn nan_rudder_order_stops_the_run_at_fn_step() {
    let rec = run_src("let a = 1;\nfn step(s) { parse_float(\"NaN\") }", &[], 10.0);
    let m = script_error(&rec);
    assert!(m.starts_with("t.rhai:2:1: ") && m.contains("NaN") && m.contains("finite"), "{m}");
    let rec = run_src("fn step(s) { #{ rudder: 1.0 / 0.0 } }", &[], 10.0);
    assert!(script_error(&rec).contains("finite"), "{:?}", rec.end);
}

/// `at` places an order in the last control step (re-integrated) or the next; beyond that it
/// used to be clamped silently (`at: 50` at t = 0 executed at 0.1 s, `at: -100` now).
#[test]
fn an_at_outside_the_last_and_next_control_step_is_an_error() {
    for at in ["50.0", "-100.0"] {
        let src = format!("fn step(s) {{\n  #{{ rudder: 20.0, at: {at} }}\n}}");
        let m = script_error(&run_src(&src, &[], 10.0)).to_string();
        assert!(
            m.starts_with("t.rhai:1:1: `at`:") && m.contains("lies outside the last and the next control step"),
            "{m}"
        );
    }
    // Inside the next step it is an order placed then.
    let rec = run_src("fn step(s) { #{ rudder: 20.0, at: s.t + 0.5 * s.control_dt } }", &[], 10.0);
    assert_eq!(rec.end.reason, EndReason::Duration, "{:?}", rec.end);
}

/// An order `at` an instant in the last control step re-integrates it; the step after that is
/// the next order's last step again. A second such order in a row was refused ("`at: 5.15` lies
/// outside … [5.2, 5.3] s").
#[test]
fn orders_in_the_last_step_can_follow_each_other() {
    let src = "let n = 0;\nfn step(s) {\n  if s.t > 5.0 { n += 1; if n > 3 { stop(\"ok\"); }\n    return #{ rudder: 5.0 * n, at: s.t - 0.5 * s.control_dt }; }\n  0.0\n}";
    let rec = run_src(src, &[], 10.0);
    assert_eq!(rec.end.reason, EndReason::ScriptStop, "{:?}", rec.end);
    let placed: Vec<(f64, f64)> =
        rec.orders.iter().filter(|o| o.rudder_rad != 0.0).map(|o| (o.t_s, o.rudder_rad.to_degrees())).collect();
    assert_eq!(placed.len(), 3, "{placed:?}");
    let h = rec.control_dt_s;
    for (k, (t, deg)) in placed.iter().enumerate() {
        // Half a step before the control step it was given at, and one step after the last.
        let steps = t / h + 0.5;
        assert!(*t > 5.0 - h && (steps - steps.round()).abs() < 1e-6, "{placed:?} with steps of {h} s");
        assert!(k == 0 || (t - placed[k - 1].0 - h).abs() < 1e-9, "{placed:?}");
        assert!((deg - 5.0 * (k + 1) as f64).abs() < 1e-9, "{placed:?}");
    }
}

/// After an order `at` an instant in the last step, the step is re-integrated, and the next
/// call's previous observation is the re-integrated one: `crossing` used to see the rudder order
/// cross 10° half a step after the order it had itself placed before that step's end.
#[test]
fn crossing_after_a_reintegrated_step_sees_the_order_in_force() {
    let src = "let done = false;\nfn step(s) {\n  let c = crossing(\"rudder_order\", 10.0);\n  if c != () { log(`crossing at ${c}`); }\n  if !done && s.t > 1.0 { done = true; return #{ rudder: 20.0, at: s.t - 0.5 * s.control_dt }; }\n  #{}\n}";
    let rec = run_src(src, &[], 3.0);
    assert_eq!(rec.end.reason, EndReason::Duration, "{:?}", rec.end);
    assert!(rec.orders.iter().any(|o| (o.rudder_rad.to_degrees() - 20.0).abs() < 1e-9), "{:?}", rec.orders);
    assert!(rec.logs.is_empty(), "{:?}", rec.logs);
}

#[test]
fn string_returned_is_an_error() {
    let rec = run_src("fn step(s) { \"hard a-port\" }", &[], 10.0);
    let m = script_error(&rec);
    assert!(m.starts_with("t.rhai:1:1: `step` returned a string"), "{m}");
    assert!(m.contains("hard a-port"), "{m}");
}

#[test]
fn nothing_returned_is_an_error_unless_stopping() {
    let rec = run_src("fn step(s) { if s.t > 100.0 { 5.0 } }", &[], 10.0);
    assert!(script_error(&rec).contains("nothing"), "{:?}", rec.end);
    let rec = run_src("fn step(s) { if s.t >= 1.0 { stop(\"done\"); } else { 5.0 } }", &[], 10.0);
    assert_eq!(rec.end.reason, EndReason::ScriptStop);
    assert_eq!(rec.end.message, "done");
}

#[test]
fn order_map_keys_and_types_are_checked() {
    let rec = run_src("fn step(s) { #{ ruder: 5.0 } }", &[], 10.0);
    let m = script_error(&rec);
    assert!(m.contains("unknown order `ruder`"), "{m}");
    let rec = run_src("fn step(s) { #{ ruder: \"5\" } }", &[], 10.0);
    assert!(script_error(&rec).contains("unknown order `ruder`"), "{:?}", rec.end);
    let rec = run_src("fn step(s) { #{ rudder: \"5\" } }", &[], 10.0);
    let m = script_error(&rec);
    assert!(m.contains("`rudder` is a string"), "{m}");
    let rec = run_src("fn step(s) { #{ rudder: 5.0, rpm: -3.0 } }", &[], 10.0);
    assert!(script_error(&rec).contains("rpm"), "{:?}", rec.end);
    let rec = run_src("fn step(s) { [1.0] }", &[], 10.0);
    assert!(script_error(&rec).contains("an array"), "{:?}", rec.end);
    let rec = run_src("fn step(s) { true }", &[], 10.0);
    assert!(script_error(&rec).contains("a bool"), "{:?}", rec.end);
}

#[test]
fn missing_step_is_a_compile_error() {
    let e = compile("let a = 1;\nfn init(s) { }").unwrap_err();
    assert_eq!(e.line, None);
    assert_eq!(
        e.to_string(),
        "t.rhai: the script defines no `fn step(s)`: it is called every control step and returns the orders"
    );
    let e = compile("fn step(a, b) { 0.0 }").unwrap_err();
    assert!(e.to_string().starts_with("t.rhai:1:1: `fn step` must take one parameter"), "{e}");
}

#[test]
fn unset_memory_is_named() {
    let rec = run_src("fn step(s) {\n  this.count += 1;\n  0.0\n}", &[], 1.0);
    let m = script_error(&rec);
    assert!(m.starts_with("t.rhai:2:") && m.contains("never set"), "{m}");
}

#[test]
fn misspelt_state_channel_is_an_error() {
    let rec = run_src("fn step(s) {\n  s.headng\n}", &[], 10.0);
    let m = script_error(&rec);
    assert!(m.starts_with("t.rhai:2:") && m.contains("headng"), "{m}");
}

#[test]
fn the_state_map_is_read_only() {
    for body in ["s.heading = 5.0; 0.0", "s.remove(\"t\"); 0.0", "s = 5; 0.0"] {
        let rec = run_src(&format!("fn step(s) {{ {body} }}"), &[], 1.0);
        let m = script_error(&rec);
        assert!(m.contains("read-only"), "{body}: {m}");
    }
    // A copy is the script's own, and the host's map is unaffected.
    let src = "fn step(s) { let c = s; c.t = -1.0; this.c = s; this.c.heading = 99.0; if s.t < 0.0 || s.heading > 90.0 { throw \"changed\"; } 0.0 }";
    let rec = run_src(src, &[], 1.0);
    assert_eq!(rec.end.reason, EndReason::Duration, "{:?}", rec.end);
}

// ---- parameters ---------------------------------------------------------------------------

#[test]
fn params_take_overrides_in_the_default_type() {
    let src = "let a = param(\"a\", 1.0);\nlet n = param(\"n\", 2);\nlet b = param(\"b\", false);\nlet w = param(\"w\", \"port\");\nfn step(s) { if type_of(n) != \"i64\" || !b || w != \"starboard\" { throw \"bad\"; } a }";
    let h = ScriptHelmsman::compile(
        "t.rhai",
        src,
        &kv(&[("a", "7.5"), ("n", "3"), ("b", "true"), ("w", "starboard")]),
        None,
    )
    .unwrap();
    assert_eq!(h.params(), kv(&[("a", "7.5"), ("n", "3"), ("b", "true"), ("w", "starboard")]).as_slice());
    let mut h = h;
    let rec = run(&kvlcc2(), &mut h, &long(1.0)).unwrap();
    assert_eq!(rec.end.reason, EndReason::Duration, "{:?}", rec.end);
    assert!((rec.last().unwrap().delta_c - 7.5f64.to_radians()).abs() < 1e-12);
    // Defaults are reported too.
    let h = ScriptHelmsman::compile("t.rhai", src, &[], None).unwrap();
    assert_eq!(h.params(), kv(&[("a", "1.0"), ("n", "2"), ("b", "false"), ("w", "port")]).as_slice());
}

#[test]
fn unknown_and_unreadable_params_are_errors() {
    let src = "let a = param(\"rudder\", 10.0);\nfn step(s) { a }";
    let e = ScriptHelmsman::compile("t.rhai", src, &kv(&[("ruder", "5")]), None).unwrap_err();
    assert_eq!(e.to_string(), "t.rhai: unknown parameter `ruder` (the script's parameters: rudder)");
    let e = ScriptHelmsman::compile("t.rhai", src, &kv(&[("rudder", "ten")]), None).unwrap_err();
    assert!(e.to_string().starts_with("t.rhai:1:9: parameter `rudder`: cannot read \"ten\" as a number"), "{e}");
}

// ---- the sandbox --------------------------------------------------------------------------

#[test]
fn import_fails() {
    // Rhai is built without modules: `import` is not part of the language, at the top level or
    // inside a function, and the script does not compile.
    let e = compile("import \"scripts/zigzag\" as z;\nfn step(s) { 0.0 }").unwrap_err();
    assert!(e.to_string().starts_with("t.rhai:1:1: syntax error") && e.message.contains("import"), "{e}");
    let e = compile("fn step(s) { import \"/etc/passwd\" as p; 0.0 }").unwrap_err();
    assert!(e.to_string().starts_with("t.rhai:1:14: syntax error") && e.message.contains("import"), "{e}");
}

#[test]
fn eval_is_disabled() {
    let e = compile("fn step(s) { eval(\"1.0\") }").unwrap_err();
    assert_eq!(e.line, Some(1), "{e}");
    assert!(e.message.contains("eval"), "{e}");
    // Nor through a function pointer.
    let rec = run_src("fn step(s) { let f = Fn(\"ev\" + \"al\"); f.call(\"1.0\") }", &[], 1.0);
    assert_eq!(rec.end.reason, EndReason::ScriptError, "{:?}", rec.end);
}

#[test]
fn print_and_debug_go_to_the_log() {
    let rec = run_src(
        "print(\"top\");\nfn step(s) { if s.t == 0.0 { print(\"hello\"); debug(42); log(\"a\", 1, true); } 0.0 }",
        &[],
        1.0,
    );
    let logs: Vec<&str> = rec.logs.iter().map(|e| e.label.as_str()).collect();
    assert_eq!(logs, vec!["top", "hello", "42", "a 1 true"]);
    assert!(rec.logs.iter().all(|e| e.t_s == 0.0));
}

#[test]
fn no_file_process_or_clock_functions_exist() {
    for call in [
        "open(\"/etc/passwd\")",
        "read_file(\"/etc/passwd\")",
        "File::open(\"/etc/passwd\")",
        "fs::read_to_string(\"/etc/passwd\")",
        "read_to_string(\"/etc/passwd\")",
        "system(\"ls\")",
        "exec(\"ls\")",
        "timestamp()",
        "sleep(1)",
        "exit()",
    ] {
        let src = format!("fn step(s) {{ {call}; 0.0 }}");
        match compile(&src) {
            Err(e) => assert!(e.line.is_some(), "{call}: {e}"),
            Ok(mut h) => {
                let rec = run(&kvlcc2(), &mut h, &long(1.0)).unwrap();
                let m = script_error(&rec);
                assert!(m.starts_with("t.rhai:1:"), "{call}: {m}");
                assert!(m.contains("not found") || m.contains("no module"), "{call}: {m}");
            }
        }
    }
}

#[test]
fn limits_on_data_sizes() {
    let rec = run_src("fn step(s) { let x = \"a\"; loop { x += x; } }", &[], 1.0);
    assert!(script_error(&rec).contains("exceeds the sandbox limit"), "{:?}", rec.end);
    let rec = run_src("fn step(s) { let a = []; loop { a.push(1); } }", &[], 1.0);
    let m = script_error(&rec);
    assert!(m.contains("sandbox limit") || m.contains("operations"), "{m}");
}

#[test]
fn too_many_log_lines_are_an_error() {
    // 100 lines a step: the limit is reached after 100 steps, well inside the run.
    let src = "fn step(s) {\n  for i in 0..100 {\n    log(\"line\", i);\n  }\n  0.0\n}";
    let rec = run_src(src, &[], 1000.0);
    let m = script_error(&rec);
    assert!(m.starts_with("t.rhai:3:5: more than 10000 log lines in one run"), "{m}");
    assert!(m.contains("sandbox limit") && m.ends_with("    log(\"line\", i);\n    ^"), "{m}");
    // The record keeps the lines up to the limit, and ends where the step failed.
    assert_eq!(rec.logs.len(), 10_000);
    assert_eq!(rec.logs.last().unwrap().label, "line 99");
    assert!(rec.end.t_s < 1000.0, "{:?}", rec.end);
    // `print` and `debug` count too, and are stopped at the call, also inside a helper; the
    // top level's lines count for the run.
    let src = "print(\"top\");\nfn say(i) {\n  print(i)\n}\nfn step(s) { for i in 0..100 { say(i); } 0.0 }";
    let rec = run_src(src, &[], 1000.0);
    let m = script_error(&rec);
    assert!(m.starts_with("t.rhai:3:3: more than 10000 log lines") && m.contains("(in fn say)"), "{m}");
    assert_eq!(rec.logs.len(), 10_000);
    assert_eq!((rec.logs[0].label.as_str(), rec.logs[9_999].label.as_str()), ("top", "98"));
    let rec = run_src("fn step(s) {\n  for i in 0..100 { debug(i); }\n  0.0\n}", &[], 1000.0);
    let m = script_error(&rec);
    assert!(m.starts_with("t.rhai:2:21: more than 10000 log lines"), "{m}");
    // At the top level, from compile.
    let e = compile("for i in 0..10001 {\n  log(i);\n}\nfn step(s) { 0.0 }").unwrap_err();
    assert!(e.to_string().starts_with("t.rhai:2:3: more than 10000 log lines"), "{e}");
}

#[test]
fn too_many_marks_are_an_error() {
    let src = "fn step(s) {\n  for i in 0..100 {\n    mark(`m ${i}`, s.t);\n  }\n  0.0\n}";
    let rec = run_src(src, &[], 1000.0);
    let m = script_error(&rec);
    assert!(m.starts_with("t.rhai:3:5: more than 10000 marks in one run"), "{m}");
    assert!(m.contains("sandbox limit"), "{m}");
    assert_eq!(rec.marks.len(), 10_000);
    // `mark(label)` alike.
    let src = "fn step(s) {\n  for i in 0..100 { mark(\"x\"); }\n  0.0\n}";
    let m = script_error(&run_src(src, &[], 1000.0)).to_string();
    assert!(m.starts_with("t.rhai:2:21: more than 10000 marks"), "{m}");
    // A run keeps no count from the last: each `init` starts again. (Some 5 400 of each a run.)
    let src = "fn step(s) { for i in 0..160 { mark(\"x\"); log(i); } 0.0 }";
    let mut h = compile(src).unwrap();
    for _ in 0..2 {
        let rec = run(&kvlcc2(), &mut h, &long(1.0)).unwrap();
        assert_eq!(rec.end.reason, EndReason::Duration, "{:?}", rec.end);
        assert!(rec.marks.len() > 5_000 && rec.logs.len() == rec.marks.len(), "{}", rec.marks.len());
    }
}

#[test]
fn an_over_long_label_or_log_line_is_an_error() {
    let top = "let long = \"\";\nfor i in 0..1001 { long += \"é\"; }\n";
    let rec = run_src(&format!("{top}fn step(s) {{\n  mark(long);\n  0.0\n}}"), &[], 10.0);
    let m = script_error(&rec);
    assert!(
        m.starts_with("t.rhai:4:3: a mark label of 1001 characters exceeds the sandbox limit of 1000 characters"),
        "{m}"
    );
    assert!(rec.marks.is_empty());
    // A log line is limited once joined; one of 1000 characters is fine.
    let rec = run_src(&format!("{top}fn step(s) {{\n  log(long.sub_string(1), \"\");\n  0.0\n}}"), &[], 10.0);
    assert!(script_error(&rec).starts_with("t.rhai:4:3: a log line of 1001 characters exceeds"), "{:?}", rec.end);
    let rec = run_src(&format!("{top}fn step(s) {{\n  print(long);\n  0.0\n}}"), &[], 10.0);
    assert!(script_error(&rec).starts_with("t.rhai:4:3: a log line of 1001 characters"), "{:?}", rec.end);
    let rec = run_src(&format!("{top}fn step(s) {{ if s.t == 0.0 {{ log(long.sub_string(1)); }} 0.0 }}"), &[], 10.0);
    assert_eq!(rec.end.reason, EndReason::Duration, "{:?}", rec.end);
    assert_eq!(rec.logs[0].label.chars().count(), 1000);
}

#[test]
fn the_standard_scripts_stay_far_below_the_record_limits() {
    for (name, _) in standard_scripts() {
        if *name == "sequence.rhai" {
            continue; // it needs recorded inputs
        }
        let rec = run_std(name, &[], long(3000.0));
        assert!(rec.end.reason != EndReason::ScriptError, "{name}: {:?}", rec.end);
        assert!(rec.logs.len() < 100 && rec.marks.len() < 100, "{name}: {} {}", rec.logs.len(), rec.marks.len());
        let longest = rec.logs.iter().chain(&rec.marks).map(|e| e.label.chars().count()).max().unwrap_or(0);
        assert!(longest < 200, "{name}: {longest}");
    }
}

// ---- host functions -----------------------------------------------------------------------

#[test]
fn state_map_is_in_user_units() {
    let src = "fn step(s) { if s.t == 0.0 { log(s.speed, s.L, s.B, s.approach_speed, s.rpm, s.approach_rpm, s.max_rudder); } 0.0 }";
    let rec = run_src(src, &[], 0.1);
    let ship = kvlcc2();
    let vals: Vec<f64> = rec.logs[0].label.split(' ').map(|x| x.parse().unwrap()).collect();
    let kn = rec.approach_speed_mps / (1852.0 / 3600.0);
    assert!((vals[0] - kn).abs() < 1e-9 && (vals[3] - kn).abs() < 1e-9, "{vals:?}");
    assert_eq!(vals[1], ship.l);
    assert_eq!(vals[2], ship.b);
    assert!((vals[4] - rec.approach_rps * 60.0).abs() < 1e-9 && (vals[5] - rec.approach_rps * 60.0).abs() < 1e-9);
    assert!((vals[6] - 35.0).abs() < 1e-9);
}

#[test]
fn log_of_one_or_two_numbers_is_logged_not_a_logarithm() {
    let rec = run_src("fn step(s) { if s.t == 0.0 { log(100.0); log(2.0, 8.0); log(1, 2); } 0.0 }", &[], 0.1);
    let lines: Vec<&str> = rec.logs.iter().map(|e| e.label.as_str()).collect();
    assert_eq!(lines, ["100.0", "2.0 8.0", "1 2"]);
    assert!((first_order_deg("fn step(s) { ln(100.0) }", &[]) - 100f64.ln()).abs() < 1e-9);
}

#[test]
fn a_script_that_reads_only_fields_sees_the_same_values_and_one_that_looks_sees_the_whole_map() {
    // The host writes only the fields a script names (s.NAME) — values must not depend on that.
    let few = run_src("fn step(s) { if s.t > 5.0 { log(s.heading, s.speed); stop(); } 0.0 }", &[], 10.0);
    let all =
        run_src("fn step(s) { if s.t > 5.0 { log(s.heading, s.speed, s.keys().len()); stop(); } 0.0 }", &[], 10.0);
    let (few, all) = (&few.logs[0].label, &all.logs[0].label);
    assert!(all.starts_with(few.as_str()) && all.ends_with(" 24"), "{few} / {all}");
    // A map handed on whole, and a field no script names (only the helper reads it).
    let src = "fn speed_of(m) { m.speed }\nfn step(s) { if speed_of(s) <= 0.0 { throw \"no speed\"; } 0.0 }";
    assert_eq!(run_src(src, &[], 1.0).end.reason, EndReason::Duration);
}

#[test]
fn what_init_sets_is_read_afresh_in_every_run_and_what_step_changes_is_not_fixed() {
    // `gain` is set by init and only read by step, so the host writes its value into step once
    // init has run; `count` is changed by step, `bumped` by a closure step calls, and `list` in
    // place by a method call. A second run with another control step must see its own gain.
    let src = "let gain = 0.0;\nlet count = 0.0;\nlet bumped = 0.0;\nlet list = [];\n\
        fn init(s) { gain = s.control_dt * 100.0; count = 0.0; bumped = 0.0; list = []; }\n\
        fn step(s) { count += 1.0; let bump = || bumped += 1.0; bump.call(); list.push(1); \
        if count == 3.0 { stop(`${gain} ${count} ${bumped} ${list.len()}`); } gain }";
    let mut h = ScriptHelmsman::compile("t.rhai", src, &[], None).unwrap();
    let cfg = |dt: f64| RunConfig { duration_s: 10.0, control_dt_s: Some(dt), dt_s: Some(dt), ..Default::default() };
    let rec = run(&kvlcc2(), &mut h, &cfg(0.05)).unwrap();
    assert_eq!((rec.end.reason, rec.end.message.as_str()), (EndReason::ScriptStop, "5.0 3.0 3.0 3"));
    let rec = run(&kvlcc2(), &mut h, &cfg(0.1)).unwrap();
    assert_eq!(rec.end.message, "10.0 3.0 3.0 3");
    assert!((rec.samples[1].delta_c - 10f64.to_radians()).abs() < 1e-12, "the order is the second run's gain");
}

#[test]
fn this_is_memory_and_top_level_variables_are_visible() {
    let src = "let k = 2.0;\nfn init(s) { this.count = 0; }\nfn step(s) { this.count += 1; if this.count == 3 { stop(`count ${this.count}`); } k }";
    let mut h = ScriptHelmsman::compile("t.rhai", src, &[], None).unwrap();
    let rec = run(&kvlcc2(), &mut h, &long(10.0)).unwrap();
    assert_eq!(rec.end.reason, EndReason::ScriptStop);
    assert_eq!(rec.end.message, "count 3");
    assert!((rec.samples[1].delta_c - 2f64.to_radians()).abs() < 1e-12);
    // A second run starts with a fresh memory.
    let rec = run(&kvlcc2(), &mut h, &long(10.0)).unwrap();
    assert_eq!(rec.end.message, "count 3");
}

#[test]
fn top_level_variables_can_be_assigned_in_init_and_step() {
    let src = "let count = 0;\nfn init(s) { count = 10; }\nfn step(s) { count += 1; if count == 13 { stop(`count ${count}`); } 0.0 }";
    let rec = run_src(src, &[], 10.0);
    assert_eq!((rec.end.reason, rec.end.message.as_str()), (EndReason::ScriptStop, "count 13"));
}

/// The rudder order of the first step, in degrees.
fn first_order_deg(src: &str, params: &[(&str, &str)]) -> f64 {
    run_src(src, params, 1.0).samples[1].delta_c.to_degrees()
}

#[test]
fn top_level_constants_are_written_into_the_functions_with_their_values() {
    // A constant from a parameter takes the override's value (it is inlined after the top level ran).
    let src = "const k = param(\"k\", 2.0);\nfn step(s) { k * 3.0 }";
    assert!((first_order_deg(src, &[]) - 6.0).abs() < 1e-9);
    assert!((first_order_deg(src, &[("k", "4")]) - 12.0).abs() < 1e-9);
    // A function parameter, a local and a later top-level variable of the same name win.
    let shadowed_by_parameter = "const x = 5.0;\nfn f(x) { x }\nfn step(s) { f(1.0) }";
    assert!((first_order_deg(shadowed_by_parameter, &[]) - 1.0).abs() < 1e-9);
    let shadowed_by_local = "const x = 5.0;\nfn step(s) { let x = 2.0; x }";
    assert!((first_order_deg(shadowed_by_local, &[]) - 2.0).abs() < 1e-9);
    let shadowed_at_top_level = "const x = 5.0;\nlet x = 3.0;\nfn init(s) { x = 7.0; }\nfn step(s) { x }";
    assert!((first_order_deg(shadowed_at_top_level, &[]) - 7.0).abs() < 1e-9);
    // An error after an inlined constant is still placed in the source.
    let rec = run_src("const k = 2.0;\nfn step(s) {\n  k + nothing_here\n}", &[], 1.0);
    let m = script_error(&rec);
    assert!(m.starts_with("t.rhai:3:7: "), "{m}");
}

#[test]
fn marks_and_stop() {
    let src = "fn init(s) { mark(\"start\"); }\nfn step(s) { if s.t >= 0.5 { mark(\"half\"); mark(\"back\", 0.25); stop(\"enough\"); } 3.0 }";
    let rec = run_src(src, &[], 10.0);
    assert_eq!(rec.end.reason, EndReason::ScriptStop);
    assert_eq!(rec.end.message, "enough");
    let marks: Vec<(&str, f64)> = rec.marks.iter().map(|m| (m.label.as_str(), m.t_s)).collect();
    assert_eq!(marks[0], ("start", 0.0));
    assert_eq!(marks[1].0, "half");
    assert!(marks[1].1 >= 0.5 && marks[1].1 < 0.55);
    assert_eq!(marks[2], ("back", 0.25));
    // stop() at the top level ends the run at the first step.
    let rec = run_src("stop(\"nothing to do\");\nfn step(s) { 0.0 }", &[], 10.0);
    assert_eq!((rec.end.reason, rec.end.t_s), (EndReason::ScriptStop, 0.0));
}

#[test]
fn crossing_gives_the_interpolated_time_or_unit() {
    // The rudder to starboard from t = 0; log the crossing of 1° heading change.
    let src = "fn step(s) { let c = crossing(\"heading_change\", 1.0); if c != () { log(c, s.t, s.control_dt); stop(\"crossed\"); } 10.0 }";
    let rec = run_src(src, &[], 60.0);
    assert_eq!(rec.end.reason, EndReason::ScriptStop, "{:?}", rec.end);
    let v: Vec<f64> = rec.logs[0].label.split(' ').map(|x| x.parse().unwrap()).collect();
    let (tc, t, dt) = (v[0], v[1], v[2]);
    assert!(tc <= t && tc > t - dt, "{v:?}");
    // The record's heading at tc, interpolated, is 1°.
    let s = &rec.samples;
    let i = s.iter().position(|p| p.t >= tc).unwrap();
    let f = (tc - s[i - 1].t) / (s[i].t - s[i - 1].t);
    let hc = s[i - 1].psi + f * (s[i].psi - s[i - 1].psi);
    assert!((hc.to_degrees() - 1.0).abs() < 1e-3, "{}", hc.to_degrees());
    // Unknown channels are errors.
    let rec = run_src("fn step(s) { crossing(\"headng\", 1.0); 0.0 }", &[], 1.0);
    assert!(script_error(&rec).contains("no such channel"), "{:?}", rec.end);
}

#[test]
fn recorded_inputs_are_interpolated() {
    let mut channels = BTreeMap::new();
    channels.insert("rudder_deg".to_string(), vec![0.0, 10.0, 10.0]);
    let inputs = RecordedInputs { t: vec![0.0, 2.0, 100.0], channels };
    let src = standard_script("sequence").unwrap();
    let mut h = ScriptHelmsman::compile("sequence.rhai", src, &[], Some(inputs.clone())).unwrap();
    let rec = run(&kvlcc2(), &mut h, &long(5.0)).unwrap();
    assert_eq!(rec.end.reason, EndReason::Duration, "{:?}", rec.end);
    let at = |t: f64| rec.samples.iter().find(|p| (p.t - t).abs() < 1e-6).unwrap().delta_c.to_degrees();
    assert!((at(0.99) - 4.95).abs() < 0.02, "{}", at(0.99));
    assert!((at(3.0) - 10.0).abs() < 1e-9);
    // Without the channel or without inputs: clear errors.
    let e = ScriptHelmsman::compile("sequence.rhai", src, &[], None).unwrap_err();
    assert!(e.to_string().contains("rudder channel"), "{e}");
    let rec = run_src("fn step(s) { input(\"rudder\") }", &[], 1.0);
    assert!(script_error(&rec).contains("no recorded inputs"), "{:?}", rec.end);
    let mut h = ScriptHelmsman::compile("t.rhai", "fn step(s) { input(\"rpm\") }", &[], Some(inputs)).unwrap();
    let rec = run(&kvlcc2(), &mut h, &long(1.0)).unwrap();
    assert!(script_error(&rec).contains("rudder_deg"), "{:?}", rec.end);
    // Bad inputs are refused at compile.
    let bad = RecordedInputs { t: vec![1.0, 0.0], channels: BTreeMap::new() };
    assert!(ScriptHelmsman::compile("t.rhai", "fn step(s) { 0.0 }", &[], Some(bad)).is_err());
}

#[test]
fn an_order_may_keep_the_rudder_and_set_rpm() {
    let src = "fn step(s) { if s.t < 1.0 { 5.0 } else { #{ rpm: s.approach_rpm * 0.5 } } }";
    let rec = run_src(src, &[], 2.0);
    let last = rec.last().unwrap();
    assert!((last.delta_c - 5f64.to_radians()).abs() < 1e-12);
    assert!((last.n_c - 0.5 * rec.approach_rps).abs() < 1e-9);
}

// ---- the standard library -----------------------------------------------------------------

#[test]
fn every_standard_script_is_documented_and_compiles() {
    let mut inputs = RecordedInputs { t: vec![0.0, 1.0], channels: BTreeMap::new() };
    inputs.channels.insert("rudder".into(), vec![0.0, 0.0]);
    for (name, src) in standard_scripts() {
        assert!(src.starts_with(&format!("// {name} — ")), "{name}: the header names the script");
        assert!(src.contains("// Parameters") || *name == "sequence.rhai" && src.contains("Parameters"), "{name}");
        let inp = (*name == "sequence.rhai").then(|| inputs.clone());
        ScriptHelmsman::compile(name, src, &[], inp).unwrap_or_else(|e| panic!("{e}"));
    }
    assert_eq!(standard_scripts().len(), 9);
}

#[test]
fn zigzag_10_10_alternates_executes_with_positive_overshoots() {
    let rec = run_std("zigzag.rhai", &[], long(600.0));
    assert_eq!(rec.end.reason, EndReason::ScriptStop, "{:?}", rec.end);
    let labels: Vec<&str> = rec.marks.iter().map(|m| m.label.as_str()).collect();
    assert_eq!(labels, vec!["execute 1", "execute 2", "execute 3", "execute 4"]);
    let z = zigzag(&rec).expect("zig-zag measures");
    assert_eq!(z.execute_times_s.len(), 4);
    // The executes are at the marks, the check angles exact (interpolated crossings).
    for (t, m) in z.execute_times_s.iter().zip(&rec.marks) {
        assert!((t - m.t_s).abs() < rec.control_dt_s + 1e-9, "{t} vs {}", m.t_s);
    }
    for c in &z.check_angles_deg {
        assert!((c - 10.0).abs() < 0.01, "{c}");
    }
    assert_eq!(z.overshoots_deg.len(), 3, "{z:?}");
    assert!(z.overshoots_deg.iter().all(|&o| o > 0.0 && o < 40.0), "{z:?}");
    // The orders alternate: +10, −10, +10, −10.
    let order_at = |t: f64| rec.samples.iter().find(|p| p.t > t + 1e-6).unwrap().delta_c.to_degrees();
    let orders: Vec<f64> = rec.marks.iter().map(|m| order_at(m.t_s)).collect();
    for (o, want) in orders.iter().zip([10.0, -10.0, 10.0, -10.0]) {
        assert!((o - want).abs() < 1e-9, "{orders:?}");
    }
}

#[test]
fn zigzag_port_first_and_executes_param() {
    let rec = run_std("zigzag.rhai", &[("first", "port"), ("rudder", "20"), ("executes", "3")], long(600.0));
    assert_eq!(rec.end.reason, EndReason::ScriptStop, "{:?}", rec.end);
    let z = zigzag(&rec).unwrap();
    assert_eq!(z.first_side, helmsman::measures::Side::Port);
    assert_eq!(z.execute_times_s.len(), 3);
    assert!((z.rudder_deg - 20.0).abs() < 1e-9);
    assert!(z.check_angles_deg.iter().all(|c| (c - 20.0).abs() < 0.01), "{z:?}");
    assert!(z.overshoots_deg.iter().all(|&o| o > 0.0));
}

#[test]
fn zigzag_measures_do_not_depend_on_the_control_step() {
    let a = zigzag(&run_std("zigzag.rhai", &[], long(600.0))).unwrap();
    let cfg = RunConfig { duration_s: 600.0, control_dt_s: Some(0.3), ..Default::default() };
    let b = zigzag(&run_std("zigzag.rhai", &[], cfg)).unwrap();
    for (x, y) in a.execute_times_s.iter().zip(&b.execute_times_s) {
        assert!((x - y).abs() < 0.02, "{a:?}\n{b:?}");
    }
    for (x, y) in a.overshoots_deg.iter().zip(&b.overshoots_deg) {
        assert!((x - y).abs() < 0.02 * x.abs().max(1.0), "{a:?}\n{b:?}");
    }
}

#[test]
fn zigzag_with_pullout_ends_at_midship() {
    let rec = run_std("zigzag.rhai", &[("pullout", "true"), ("pullout_time", "30")], long(600.0));
    assert_eq!(rec.end.reason, EndReason::ScriptStop, "{:?}", rec.end);
    let p = rec.marks.iter().find(|m| m.label == "pullout").expect("a pullout mark");
    assert!(rec.end.t_s >= p.t_s + 30.0 - 1e-9 && rec.end.t_s < p.t_s + 30.1);
    assert_eq!(rec.last().unwrap().delta_c, 0.0);
}

/// Mean rate of turn [rad/s] over the last quarter of the samples before `t_end`.
fn late_rate(rec: &Record, t_end: f64) -> f64 {
    let s: Vec<_> = rec.samples.iter().filter(|p| p.t <= t_end).collect();
    let tail = &s[s.len() * 3 / 4..];
    tail.iter().map(|p| p.r).sum::<f64>() / tail.len() as f64
}

#[test]
fn turning_starboard_turns_starboard_and_port_mirrors() {
    let stb = run_std("turning.rhai", &[], long(2000.0));
    let port = run_std("turning.rhai", &[("side", "port")], long(2000.0));
    for rec in [&stb, &port] {
        assert_eq!(rec.end.reason, EndReason::ScriptStop, "{:?}", rec.end);
        let hc = rec.last().unwrap().psi.to_degrees().abs();
        assert!((540.0..541.0).contains(&hc), "{hc}");
    }
    let (rs, rp) = (late_rate(&stb, f64::INFINITY), late_rate(&port, f64::INFINITY));
    assert!(stb.samples[1..].iter().all(|p| p.delta_c > 0.0) && rs > 0.0, "{rs}");
    assert!(port.samples[1..].iter().all(|p| p.delta_c < 0.0) && rp < 0.0, "{rp}");
    // The KVLCC2 set is asymmetric by design (DATA.md §3), so a mirror only to ~10 %.
    assert!((rs + rp).abs() < 0.1 * rs, "{rs} {rp}");
    let turn = helmsman::measures::turning(&stb).unwrap();
    assert!(turn.advance_L.unwrap() > 2.5 && turn.advance_L.unwrap() < 4.0, "{turn:?}");
}

#[test]
fn turning_with_time_limit_and_pullout() {
    let rec = run_std(
        "turning.rhai",
        &[("rudder", "20"), ("until_time", "40"), ("pullout", "true"), ("pullout_time", "50")],
        long(2000.0),
    );
    assert_eq!(rec.end.reason, EndReason::ScriptStop, "{:?}", rec.end);
    let p = rec.marks.iter().find(|m| m.label == "pullout").unwrap();
    assert!((p.t_s - 40.0).abs() < 1e-9, "{}", p.t_s);
    assert!((rec.end.t_s - 90.0).abs() < 0.05, "{:?}", rec.end);
    assert!(rec.samples.iter().filter(|s| s.t > 40.0 + 1e-6).all(|s| s.delta_c == 0.0));
    assert!(!helmsman::measures::pullouts(&rec).is_empty());
}

#[test]
fn pullout_both_sides() {
    let rec = run_std("pullout.rhai", &[("turn", "180"), ("hold", "60")], long(3000.0));
    assert_eq!(rec.end.reason, EndReason::ScriptStop, "{:?}", rec.end);
    let labels: Vec<&str> = rec.marks.iter().map(|m| m.label.as_str()).collect();
    assert_eq!(labels, vec!["execute starboard", "pullout", "execute port", "pullout"]);
    let p = helmsman::measures::pullouts(&rec);
    assert_eq!(p.len(), 2, "{p:?}");
    assert_eq!(rec.logs.len(), 2);
}

#[test]
fn spiral_steps_hold_until_steady() {
    let rec = run_std("spiral.rhai", &[("steps", "10, 0, -10"), ("back", "false")], long(5000.0));
    assert_eq!(rec.end.reason, EndReason::ScriptStop, "{:?}", rec.end);
    let labels: Vec<&str> = rec.marks.iter().map(|m| m.label.as_str()).collect();
    assert_eq!(labels, vec!["rudder 10.0", "rudder 0.0", "rudder -10.0"]);
    let pts = helmsman::measures::spiral_points(&rec);
    assert_eq!(pts.len(), 3, "{pts:?}");
    assert!(pts[0].rate_degps > 0.0 && pts[2].rate_degps < 0.0, "{pts:?}");
    // Each hold at least 15 L/U0.
    let lu = rec.lpp_m / rec.approach_speed_mps;
    for w in rec.marks.windows(2) {
        assert!(w[1].t_s - w[0].t_s >= 15.0 * lu - 1e-6);
    }
}

#[test]
fn reverse_spiral_holds_commanded_rates() {
    let rec = run_std("reverse_spiral.rhai", &[("rates", "1.5, -1.5")], long(5000.0));
    assert_eq!(rec.end.reason, EndReason::ScriptStop, "{:?}", rec.end);
    assert_eq!(rec.marks.len(), 2);
    let pts = helmsman::measures::spiral_points_between_marks(&rec);
    assert_eq!(pts.len(), 2, "{pts:?}");
    assert!((pts[0].rate_degps - 1.5).abs() < 0.05, "{pts:?}");
    assert!((pts[1].rate_degps + 1.5).abs() < 0.05, "{pts:?}");
    assert!(pts[0].rudder_deg > 0.0 && pts[1].rudder_deg < 0.0, "{pts:?}");
    assert_eq!(rec.logs.len(), 2);
}

/// The reverse spiral holds each rate until the point it gives is steady: on the Aida (thesis
/// form, symmetric but for the propeller's rotation) the first rate inside the rudder stop comes
/// after two hard-over rates that cost half the speed; held a fixed 25 L/U0 it read 29.2° against
/// 8.2° for its mirror to port. Held until steady, each starboard point matches its mirror within
/// what the propeller's rotation allows (MODEL.md §6: the rudder's inflow × 1 ∓ 0.065, so up to
/// 1.065/0.935 = 1.14 between the sides).
#[test]
fn reverse_spiral_points_after_the_hard_over_rates_match_their_mirror() {
    let aida = Ship::load(Path::new("ships/aida_ballast.toml"), &[]).unwrap();
    let mut h =
        ScriptHelmsman::compile("reverse_spiral.rhai", standard_script("reverse_spiral.rhai").unwrap(), &[], None)
            .unwrap_or_else(|e| panic!("{e}"));
    let lu = aida.l / aida.approach.speed_mps;
    let rec = run(&aida, &mut h, &RunConfig { duration_s: 1600.0 * lu, ..Default::default() }).unwrap();
    assert_eq!(rec.end.reason, EndReason::ScriptStop, "{:?}", rec.end);
    let curve = helmsman::measures::reverse_spiral(&rec);
    assert_eq!(curve.unsteady, 0, "{curve:?}");
    assert_eq!(curve.points.len() + curve.at_rudder_stop, 15, "{curve:?}");
    let stbd: Vec<_> = curve.points.iter().filter(|p| p.rate_degps > 0.01).collect();
    assert!(stbd.len() >= 4, "{curve:?}");
    for p in stbd {
        let mirror = curve
            .points
            .iter()
            .find(|q| (q.rate_degps + p.rate_degps).abs() < 0.02 * p.rate_degps)
            .unwrap_or_else(|| panic!("no mirror of {p:?}"));
        let ratio = -mirror.rudder_deg / p.rudder_deg;
        assert!((1.0 / 1.14..=1.14).contains(&ratio), "{p:?} against {mirror:?}");
    }
}

/// The reverse spiral script's copies of the measure's steadiness constants are the measure's.
#[test]
fn reverse_spiral_script_tests_steadiness_as_the_measure_does() {
    use helmsman::measures::spiral::{
        STEADY_FRACTION, STEADY_RATE_ND_PER_L_PER_U, STEADY_RUDDER_DEG, STEADY_RUDDER_RELATIVE,
    };
    let src = standard_script("reverse_spiral.rhai").unwrap();
    for (name, value) in [
        ("STEADY_RUDDER_DEG", STEADY_RUDDER_DEG),
        ("STEADY_RUDDER_RELATIVE", STEADY_RUDDER_RELATIVE),
        ("STEADY_RATE_ND_PER_L_PER_U", STEADY_RATE_ND_PER_L_PER_U),
        ("STEADY_FRACTION", STEADY_FRACTION),
    ] {
        assert!(src.contains(&format!("const {name} = {value};")), "{name} = {value} in the script");
    }
}

/// A hold too short to settle gives no points: each is counted as not steady.
#[test]
fn reverse_spiral_held_too_short_gives_no_steady_points() {
    let rec = run_std("reverse_spiral.rhai", &[("rates", "1.5, 0.5, -1.5"), ("hold", "1")], long(100.0));
    assert_eq!(rec.end.reason, EndReason::ScriptStop, "{:?}", rec.end);
    let curve = helmsman::measures::reverse_spiral(&rec);
    assert!(curve.points.is_empty(), "{curve:?}");
    assert_eq!(curve.unsteady, 3);
    assert!(rec.logs.iter().all(|l| l.label.ends_with("(not steady)")), "{:?}", rec.logs);
    let Err(e) = ScriptHelmsman::compile(
        "reverse_spiral.rhai",
        standard_script("reverse_spiral.rhai").unwrap(),
        &kv(&[("hold", "100"), ("max_hold", "50")]),
        None,
    ) else {
        panic!("max_hold below hold is refused");
    };
    assert!(e.to_string().contains("max_hold (50.0 s) must not be less than hold (100.0 s)"), "{e}");
}

#[test]
fn vszz_is_a_small_zigzag() {
    let rec = run_std("vszz.rhai", &[("executes", "4")], long(600.0));
    assert_eq!(rec.end.reason, EndReason::ScriptStop, "{:?}", rec.end);
    let z = zigzag(&rec).unwrap();
    assert!((z.rudder_deg - 5.0).abs() < 1e-9);
    assert!(z.check_angles_deg.iter().all(|c| (c - 1.0).abs() < 0.01), "{z:?}");
    assert!(z.overshoots_deg.iter().all(|&o| o > 0.0), "{z:?}");
}

#[test]
fn rapid_rudder_reverses_at_arrival() {
    let rec = run_std("rapid_rudder.rhai", &[("rudder", "15")], long(600.0));
    assert_eq!(rec.end.reason, EndReason::ScriptStop, "{:?}", rec.end);
    let labels: Vec<&str> = rec.marks.iter().map(|m| m.label.as_str()).collect();
    assert_eq!(labels, vec!["rudder 15.0", "rudder -15.0", "rudder 0.0"]);
    let max = rec.samples.iter().map(|s| s.delta.to_degrees()).fold(f64::MIN, f64::max);
    let min = rec.samples.iter().map(|s| s.delta.to_degrees()).fold(f64::MAX, f64::min);
    assert!(max > 14.9 && max < 15.0 + 1e-9 && min < -14.9, "{max} {min}");
    // Heel: the first heel is inward (to starboard for a starboard rudder: φ > 0, starboard
    // side down).
    let first_heel = rec.samples.iter().map(|s| s.phi).find(|p| p.abs() > 1e-5).unwrap();
    assert!(first_heel > 0.0, "{first_heel}");
}

#[test]
fn autopilot_changes_course() {
    let rec = run_std("autopilot.rhai", &[("course_change", "20")], long(2000.0));
    assert_eq!(rec.end.reason, EndReason::ScriptStop, "{:?}", rec.end);
    let last = rec.last().unwrap();
    assert!((last.psi.to_degrees() - 20.0).abs() < 1.0, "{}", last.psi.to_degrees());
    assert!(last.r.to_degrees().abs() < 0.1);
    assert!(rec.samples.iter().all(|s| s.delta_c.to_degrees().abs() <= 20.0 + 1e-9));
}

#[test]
fn runs_are_deterministic() {
    let a = run_std("zigzag.rhai", &[], long(200.0));
    let b = run_std("zigzag.rhai", &[], long(200.0));
    assert_eq!(a.samples.len(), b.samples.len());
    assert!(
        a.samples
            .iter()
            .zip(&b.samples)
            .all(|(x, y)| x.psi.to_bits() == y.psi.to_bits() && x.delta_c.to_bits() == y.delta_c.to_bits())
    );
}

/// The standard scripts refuse parameters that would make another manoeuvre than the one asked
/// for, naming the parameter (each used to run: a 400° "zig-zag", "2.5 executes", a 35°/50°
/// zig-zag reported as 50°/50°, an autopilot steering away from its course).
#[test]
fn standard_scripts_refuse_parameters_that_make_another_manoeuvre() {
    let cases: [(&str, &[(&str, &str)], &str); 6] = [
        ("zigzag.rhai", &[("check", "400")], "check must be a heading change in (0, 90] degrees"),
        ("zigzag.rhai", &[("executes", "2.5")], "executes must be a whole number"),
        ("vszz.rhai", &[("executes", "2.5")], "executes must be a whole number"),
        ("rapid_rudder.rhai", &[("cycles", "2.5")], "cycles must be a whole number"),
        ("spiral.rhai", &[("min_hold", "100"), ("max_hold", "10")], "min_hold 100.0 s is longer than max_hold"),
        ("autopilot.rhai", &[("kp", "-2")], "the gains kp, ki, kd must not be negative"),
    ];
    for (name, params, want) in cases {
        let src = standard_script(name).unwrap();
        let e = ScriptHelmsman::compile(name, src, &kv(params), None).err().map(|e| e.to_string());
        let m = e.unwrap_or_else(|| script_error(&run_std(name, params, long(10.0))).to_string());
        assert!(m.starts_with(&format!("{name}:")) && m.contains(want), "{name} {params:?}: {m}");
    }
    // Beyond the steering gear: the KVLCC2's rudder stops at 35°.
    let m = script_error(&run_std("zigzag.rhai", &[("rudder", "50")], long(10.0))).to_string();
    assert!(m.contains("rudder 50.0° is beyond the ship's maximum 35.0°"), "{m}");
    let m = script_error(&run_std("spiral.rhai", &[("steps", "50,-50")], long(10.0))).to_string();
    assert!(m.contains("step 50.0° is beyond the ship's maximum rudder 35.0°"), "{m}");
}
