//! The sandboxed Rhai engine and the host functions scripts may call.
//!
//! Sandbox: the engine starts from [`Engine::new_raw`] (no functions at all) and gets only pure
//! packages — arithmetic, logic, maths, strings, arrays, maps, ranges, function pointers. Left
//! out: the time package (`timestamp`, clocks), the language-core package (`sleep`, `exit`,
//! `parse_json`, function metadata), blobs and the debugger. There is no file, process or
//! network function; `eval` is disabled as a symbol; rhai is built without modules (`no_module`),
//! so `import` is a syntax error; `print` and `debug` go to the run's log. Every
//! limit of [`super::limits`] is set explicitly, so debug and release builds behave the same.
//!
//! Rhai is built with its `debugging` feature for one purpose: [`build_tracing`], the engine that
//! re-runs a call which hit a limit to find where it was. The engine of a normal run registers no
//! debugger (scripts get no debugging functions either).

use super::RecordedInputs;
use super::limits::*;
use super::state::{channel, channel_names};
use crate::sim::{Event, Events, Snapshot};
use rhai::debugger::{DebuggerCommand, DebuggerEvent};
use rhai::packages::{
    ArithmeticPackage, BasicArrayPackage, BasicFnPackage, BasicIteratorPackage, BasicMapPackage, BasicMathPackage,
    BasicStringPackage, BitFieldPackage, LogicPackage, MoreStringPackage, Package,
};
use rhai::{
    ASTNode, Array, Dynamic, Engine, EvalAltResult, FLOAT, FnPtr, INT, ImmutableString, Map, NativeCallContext,
    OptimizationLevel, Position, Shared,
};
use std::cell::RefCell;
use std::rc::Rc;

type Fallible<T> = Result<T, Box<EvalAltResult>>;

/// What the host functions see and produce while the script runs.
#[derive(Debug, Default)]
pub(crate) struct Host {
    /// The observation of the current call (`None` while the top level runs).
    pub now: Option<Snapshot>,
    pub prev: Option<Snapshot>,
    /// Marks and log lines since the last call handed them over.
    pub events: Events,
    /// The reason of a `stop(...)` not yet turned into orders.
    pub stop: Option<String>,
    /// Parameter overrides (name, text) and the parameters the script read (name, value).
    pub overrides: Vec<(String, String)>,
    pub used: Vec<(String, String)>,
    pub inputs: Option<RecordedInputs>,
    /// Log lines and marks made in this run (for [`MAX_LOG_LINES`] and [`MAX_MARKS`]).
    pub logged: usize,
    pub marked: usize,
    /// A line `print` or `debug` could not add, which the call's caller turns into an error
    /// (their callbacks cannot fail; the functions of [`register_print`] check first, so this
    /// is only a safeguard).
    pub refused: Option<String>,
    /// The times a `mark(label, t)` may name \[s\]: from the start of the run to the end of the
    /// next control step, like an `at` (set before each call of `init` and `step`); `None` while
    /// the top level runs, before the run has started.
    pub mark_window: Option<(f64, f64)>,
}

impl Host {
    /// A copy with the same observation and inputs but no events, for a call run again.
    pub fn scratch(&self) -> Host {
        Host {
            now: self.now,
            prev: self.prev,
            overrides: self.overrides.clone(),
            inputs: self.inputs.clone(),
            mark_window: self.mark_window,
            ..Host::default()
        }
    }

    fn t(&self) -> f64 {
        self.now.map_or(0.0, |s| s.t)
    }

    /// Starts counting the run's log lines and marks, from those made before it (by the top
    /// level) and not handed over yet.
    pub fn start_run(&mut self) {
        self.logged = self.events.logs.len();
        self.marked = self.events.marks.len();
        self.refused = None;
    }

    /// Whether one more log line `line` is within the limits; the error names the limit.
    fn check_log(&self, line: &str) -> Result<(), String> {
        check_length("a log line", line)?;
        if self.logged >= MAX_LOG_LINES {
            return Err(format!(
                "more than {MAX_LOG_LINES} log lines in one run (`log`, `print`, `debug`): that is the sandbox limit"
            ));
        }
        Ok(())
    }

    fn log(&mut self, line: String) -> Result<(), String> {
        self.check_log(&line)?;
        let t = self.t();
        self.events.logs.push(Event { t_s: t, label: line });
        self.logged += 1;
        Ok(())
    }

    /// A line from `print` or `debug`: one that does not fit is kept in [`Host::refused`].
    fn log_or_refuse(&mut self, line: String) {
        if let Err(m) = self.log(line) {
            self.refused.get_or_insert(m);
        }
    }

    fn mark(&mut self, t: f64, label: String) -> Result<(), String> {
        check_length("a mark label", &label)?;
        if self.marked >= MAX_MARKS {
            return Err(format!("more than {MAX_MARKS} marks in one run: that is the sandbox limit"));
        }
        self.events.marks.push(Event { t_s: t, label });
        self.marked += 1;
        Ok(())
    }
}

/// An error if `text` (`what`: "a log line", "a mark label") is longer than [`MAX_LABEL_CHARS`].
fn check_length(what: &str, text: &str) -> Result<(), String> {
    // (A byte is at most one character: most lines need no count.)
    if text.len() <= MAX_LABEL_CHARS {
        return Ok(());
    }
    let n = text.chars().count();
    if n > MAX_LABEL_CHARS {
        return Err(format!("{what} of {n} characters exceeds the sandbox limit of {MAX_LABEL_CHARS} characters"));
    }
    Ok(())
}

/// The host state the engine's functions and the [`super::ScriptHelmsman`] share. A script runs
/// on the thread that compiled it (rhai is built without its `sync` feature), so this is an `Rc`,
/// and no borrow is held while the script runs.
pub(crate) type SharedHost = Rc<RefCell<Host>>;

/// The packages, built once per thread and shared by every engine of the thread.
fn packages() -> Vec<Shared<rhai::Module>> {
    thread_local! {
        static PACKAGES: Vec<Shared<rhai::Module>> = vec![
            ArithmeticPackage::new().as_shared_module(),
            LogicPackage::new().as_shared_module(),
            BasicMathPackage::new().as_shared_module(),
            BitFieldPackage::new().as_shared_module(),
            BasicStringPackage::new().as_shared_module(),
            MoreStringPackage::new().as_shared_module(),
            BasicArrayPackage::new().as_shared_module(),
            BasicMapPackage::new().as_shared_module(),
            BasicIteratorPackage::new().as_shared_module(),
            BasicFnPackage::new().as_shared_module(),
        ];
    }
    PACKAGES.with(|p| p.clone())
}

/// rhai hashes with ahash, whose seed is random per process by default (its `runtime-rng`
/// feature). Closures are named `anon$<hash>`, so an error in one read differently in two runs of
/// the same script, and a script reading a closure's name steered differently. A fixed seed,
/// set before anything is hashed, makes every run the same (MODEL.md §12: deterministic).
const HASHING_SEED: [u64; 4] = [0x6865_6c6d, 0x736d_616e, 0x4d4d_4721, 0x4b54_4821];

fn fix_hashing_seed() {
    static SEED: std::sync::Once = std::sync::Once::new();
    SEED.call_once(|| {
        // An error means the seed was already set, which only this function does.
        let _ = rhai::config::hashing::set_hashing_seed(Some(HASHING_SEED));
    });
}

/// A sandboxed engine whose host functions act on `host`.
pub(crate) fn build(host: &SharedHost) -> Engine {
    fix_hashing_seed();
    let mut engine = Engine::new_raw();
    for p in packages() {
        engine.register_global_module(p);
    }
    engine
        .set_max_operations(MAX_OPERATIONS)
        .set_max_call_levels(MAX_CALL_LEVELS)
        .set_max_expr_depths(MAX_EXPR_DEPTH, MAX_FUNCTION_EXPR_DEPTH)
        .set_max_string_size(MAX_STRING_SIZE)
        .set_max_array_size(MAX_ARRAY_SIZE)
        .set_max_map_size(MAX_MAP_SIZE)
        .set_max_variables(MAX_VARIABLES)
        .set_max_functions(MAX_FUNCTIONS)
        .set_optimization_level(OptimizationLevel::Simple)
        // A misspelt state channel (`s.headng`) is an error, not a silent `()`.
        .set_fail_on_invalid_map_property(true);
    engine.disable_symbol("eval");

    let h = host.clone();
    engine.on_print(move |s| h.borrow_mut().log_or_refuse(s.to_string()));
    let h = host.clone();
    engine.on_debug(move |s, _, _| h.borrow_mut().log_or_refuse(s.to_string()));

    register_param(&mut engine, host);
    register_print(&mut engine, host);
    register_events(&mut engine, host);
    register_inputs(&mut engine, host);
    engine
}

/// The statement a traced call was running, and the script functions it was in.
#[derive(Debug, Default)]
pub(crate) struct Trace {
    /// The last statement started.
    pub pos: Position,
    /// The functions on the call stack at that statement, outermost (the one called) first.
    pub functions: Vec<ImmutableString>,
}

/// [`build`] plus a debugger that records each statement started into `trace`.
///
/// Rhai reports a limit hit inside a function (operations, call depth, data size, variables) at
/// the function's call site, which for a call from the host is nowhere; only a debugger sees the
/// statement that was running. It slows every statement down, so this engine is built only to
/// re-run a call that failed so.
#[allow(deprecated)] // `register_debugger` is marked "volatile", not deprecated
pub(crate) fn build_tracing(host: &SharedHost, trace: &Rc<RefCell<Trace>>) -> Engine {
    let mut engine = build(host);
    let trace = trace.clone();
    engine.register_debugger(
        |_, debugger| debugger,
        move |context, event, node, _, pos| {
            // (Function exits come as events too, at the closing brace.)
            if matches!(event, DebuggerEvent::Step) && matches!(node, ASTNode::Stmt(_)) {
                let mut t = trace.borrow_mut();
                t.pos = pos;
                t.functions.clear();
                if let Some(debugger) = context.debugger() {
                    t.functions.extend(debugger.call_stack().iter().map(|frame| frame.fn_name.clone()));
                }
            }
            Ok(DebuggerCommand::StepInto)
        },
    );
    engine
}

/// `param(name, default)`: the override from the command line, read as the default's type.
fn register_param(engine: &mut Engine, host: &SharedHost) {
    let h = host.clone();
    engine.register_fn("param", move |name: ImmutableString, default: Dynamic| -> Fallible<Dynamic> {
        let mut host = h.borrow_mut();
        let text = host.overrides.iter().rev().find(|(k, _)| k.as_str() == name.as_str()).map(|(_, v)| v.clone());
        let value = match text {
            None => {
                if !(default.is_float() || default.is_int() || default.is_bool() || default.is_string()) {
                    return Err(format!(
                        "param(\"{name}\", ...): the default must be a number, a bool or a string, not {}",
                        default.type_name()
                    )
                    .into());
                }
                default
            }
            Some(t) => parse_override(&name, &t, &default)?,
        };
        if !host.used.iter().any(|(k, _)| k.as_str() == name.as_str()) {
            host.used.push((name.to_string(), value.to_string()));
        }
        Ok(value)
    });
}

/// Reads an override as the type of the default: a number (an integer default also takes a
/// decimal), a bool (`true`/`false`, `yes`/`no`, `on`/`off`, `1`/`0`) or a string (as given).
fn parse_override(name: &str, text: &str, default: &Dynamic) -> Fallible<Dynamic> {
    let t = text.trim();
    let bad = |what: &str| -> Box<EvalAltResult> {
        format!("parameter `{name}`: cannot read \"{text}\" as {what} (the default is {default})").into()
    };
    if default.is_int()
        && let Ok(i) = t.parse::<INT>()
    {
        return Ok(Dynamic::from_int(i));
    }
    // An integer default given a whole number written as a float ("4.0", "1e3") reads it as that
    // integer: `--param executes=4.0` was refused as "not a whole number".
    const EXACT_INT: FLOAT = 9_007_199_254_740_992.0; // 2⁵³
    if default.is_int()
        && let Some(f) = t.parse::<FLOAT>().ok().filter(|f| f.fract() == 0.0 && f.abs() < EXACT_INT)
    {
        return Ok(Dynamic::from_int(f as INT));
    }
    // An integer default given a fractional value reads it as a float, like a float default.
    if default.is_int() || default.is_float() {
        return t
            .parse::<FLOAT>()
            .ok()
            .filter(|f| f.is_finite())
            .map(Dynamic::from_float)
            .ok_or_else(|| bad("a number"));
    }
    if default.is_bool() {
        return match t.to_ascii_lowercase().as_str() {
            "true" | "yes" | "on" | "1" => Ok(Dynamic::from_bool(true)),
            "false" | "no" | "off" | "0" => Ok(Dynamic::from_bool(false)),
            _ => Err(bad("a bool (true or false)")),
        };
    }
    if default.is_string() {
        return Ok(Dynamic::from(ImmutableString::from(text)));
    }
    Err(format!(
        "param(\"{name}\", ...): the default must be a number, a bool or a string, not {}",
        default.type_name()
    )
    .into())
}

fn number(v: &Dynamic) -> Option<FLOAT> {
    v.as_float().ok().or_else(|| v.as_int().ok().map(|i| i as FLOAT))
}

/// `stop`, `mark` and `log`.
fn register_events(engine: &mut Engine, host: &SharedHost) {
    let h = host.clone();
    engine.register_fn("stop", move |reason: Dynamic| {
        h.borrow_mut().stop = Some(reason.to_string());
    });
    let h = host.clone();
    engine.register_fn("stop", move || {
        h.borrow_mut().stop = Some("stopped by the script".to_string());
    });
    let h = host.clone();
    engine.register_fn("mark", move |label: Dynamic| -> Fallible<()> {
        let mut host = h.borrow_mut();
        let t = host.t();
        Ok(host.mark(t, label.to_string())?)
    });
    let h = host.clone();
    engine.register_fn("mark", move |label: Dynamic, t: Dynamic| -> Fallible<()> {
        let Some(t) = number(&t).filter(|t| t.is_finite()) else {
            return Err(format!("mark(label, t): t must be a finite number of seconds, not {t}").into());
        };
        let mut host = h.borrow_mut();
        // A mark is an event of the run: at a time the record can hold, as an `at` must be.
        match host.mark_window {
            None if t != 0.0 => {
                return Err(format!(
                    "mark(label, {t}): at the top level the run has not started; the only time is 0 s (or call it from init or step)"
                )
                .into());
            }
            Some(window @ (from, to)) if !crate::sim::within_order_window(t, window) => {
                return Err(format!(
                    "mark(label, t): t = {t} s lies outside the run, [{from}, {to}] s from its start to the end of the next control step (now t = {} s)",
                    host.t()
                )
                .into());
            }
            _ => {}
        }
        Ok(host.mark(t, label.to_string())?)
    });

    // `log(...)` with one to eight values, joined by spaces.
    macro_rules! reg_log {
        ($($a:ident),+) => {{
            let h = host.clone();
            engine.register_fn("log", move |$($a: Dynamic),+| -> Fallible<()> {
                let parts: Vec<String> = vec![$($a.to_string()),+];
                Ok(h.borrow_mut().log(parts.join(" "))?)
            });
        }};
    }
    reg_log!(a);
    reg_log!(a, b);
    reg_log!(a, b, c);
    reg_log!(a, b, c, d);
    reg_log!(a, b, c, d, e);
    reg_log!(a, b, c, d, e, f);
    reg_log!(a, b, c, d, e, f, g);
    reg_log!(a, b, c, d, e, f, g, k);
    // The maths package's logarithms, `log(x)` and `log(x, base)`, take exactly these types and
    // would be found before the overloads above, silently computing a number instead of logging
    // it: the record's log takes them over here (in the engine's namespace, searched first). The
    // natural logarithm stays `ln(x)`.
    let h = host.clone();
    engine.register_fn("log", move |a: FLOAT| -> Fallible<()> {
        Ok(h.borrow_mut().log(Dynamic::from_float(a).to_string())?)
    });
    let h = host.clone();
    engine.register_fn("log", move |a: FLOAT, b: FLOAT| -> Fallible<()> {
        Ok(h.borrow_mut().log(format!("{} {}", Dynamic::from_float(a), Dynamic::from_float(b)))?)
    });
}

/// `print` and `debug`, which check the log's limits before the engine hands their line to the
/// log (its callbacks cannot fail), so that an error is at the call.
///
/// They take over every overload of the string package (in the engine's namespace, searched
/// first, like `log` above), each making the same text: `print(x)` is `to_string(x)`, `debug(x)`
/// is `to_debug(x)`.
fn register_print(engine: &mut Engine, host: &SharedHost) {
    macro_rules! reg_print {
        ($name:literal, $text:literal, $($t:ty),+) => {$(
            let h = host.clone();
            engine.register_fn($name, move |ctx: NativeCallContext, x: $t| -> Fallible<ImmutableString> {
                let text: ImmutableString = ctx.call_native_fn($text, (x,))?;
                h.borrow().check_log(&text)?;
                Ok(text)
            });
        )+};
    }
    reg_print!("print", "to_string", Dynamic, ImmutableString, char, bool, (), FLOAT, f32, Array, Map);
    reg_print!("debug", "to_debug", Dynamic, ImmutableString, char, bool, (), FLOAT, f32, Array, Map, FnPtr);
    for name in ["print", "debug"] {
        let h = host.clone();
        engine.register_fn(name, move || -> Fallible<ImmutableString> {
            h.borrow().check_log("")?;
            Ok(ImmutableString::new())
        });
    }
}

/// `input`, `input_at`, `input_end`, `has_input` and `crossing`.
fn register_inputs(engine: &mut Engine, host: &SharedHost) {
    let h = host.clone();
    engine.register_fn("input", move |name: &str| -> Fallible<FLOAT> {
        let host = h.borrow();
        let t = host.t();
        let Some(inputs) = &host.inputs else {
            return Err(format!(
                "input(\"{name}\"): this run has no recorded inputs (give them with --input FILE.csv)"
            )
            .into());
        };
        inputs.value(name, t).ok_or_else(|| {
            format!("input(\"{name}\"): no recorded channel of that name (the inputs have: {})", inputs.names()).into()
        })
    });
    let h = host.clone();
    engine.register_fn("input_at", move |name: &str, t: FLOAT| -> Fallible<FLOAT> {
        let host = h.borrow();
        let Some(inputs) = &host.inputs else {
            return Err(format!(
                "input_at(\"{name}\", ...): this run has no recorded inputs (give them with --input FILE.csv)"
            )
            .into());
        };
        inputs.value(name, t).ok_or_else(|| {
            format!("input_at(\"{name}\", ...): no recorded channel of that name (the inputs have: {})", inputs.names())
                .into()
        })
    });
    let h = host.clone();
    engine.register_fn("input_end", move || -> Fallible<FLOAT> {
        match &h.borrow().inputs {
            Some(i) => Ok(i.t.last().copied().unwrap_or(0.0)),
            None => Err("input_end(): this run has no recorded inputs (give them with --input FILE.csv)".into()),
        }
    });
    let h = host.clone();
    engine.register_fn("has_input", move |name: &str| -> bool {
        h.borrow().inputs.as_ref().is_some_and(|i| i.channel(name).is_some())
    });

    let h = host.clone();
    let crossing = move |name: &str, level: FLOAT| -> Fallible<Dynamic> {
        let host = h.borrow();
        let Some(now) = host.now else {
            return Err("crossing(...) needs a state: call it from init or step, not at the top level".into());
        };
        let Some(b) = channel(&now, name) else {
            return Err(format!("crossing(\"{name}\", ...): no such channel (channels: {})", channel_names()).into());
        };
        let Some(prev) = host.prev else { return Ok(Dynamic::UNIT) };
        let a = channel(&prev, name).unwrap_or(f64::NAN);
        Ok(crossing_time(prev.t, a, now.t, b, level).map_or(Dynamic::UNIT, Dynamic::from_float))
    };
    let c = crossing.clone();
    engine.register_fn("crossing", move |name: &str, level: FLOAT| c(name, level));
    engine.register_fn("crossing", move |name: &str, level: INT| crossing(name, level as FLOAT));
}

/// The time at which a value going linearly from `a` at `t0` to `b` at `t1` reaches `level`, if it
/// crosses it in this interval: from below (a < level ≤ b) or from above (a > level ≥ b).
pub(crate) fn crossing_time(t0: f64, a: f64, t1: f64, b: f64, level: f64) -> Option<f64> {
    let up = a < level && b >= level;
    let down = a > level && b <= level;
    if !(up || down) {
        return None;
    }
    let f = (level - a) / (b - a);
    Some(t0 + f.clamp(0.0, 1.0) * (t1 - t0))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crossing_interpolates_both_ways() {
        assert_eq!(crossing_time(1.0, 0.0, 2.0, 10.0, 2.5), Some(1.25));
        assert_eq!(crossing_time(1.0, 10.0, 2.0, 0.0, 2.5), Some(1.75));
        assert_eq!(crossing_time(1.0, 0.0, 2.0, 2.0, 2.5), None);
        assert_eq!(crossing_time(1.0, 2.5, 2.0, 5.0, 2.5), None, "starting at the level is not a crossing");
        assert_eq!(crossing_time(1.0, 0.0, 2.0, 2.5, 2.5), Some(2.0));
        assert_eq!(crossing_time(1.0, f64::NAN, 2.0, 2.5, 2.5), None);
    }

    #[test]
    fn overrides_take_the_default_type() {
        let p = |t: &str, d: Dynamic| parse_override("p", t, &d);
        assert_eq!(p("12.5", Dynamic::from_float(10.0)).unwrap().as_float().unwrap(), 12.5);
        assert_eq!(p("12", Dynamic::from_int(4)).unwrap().as_int().unwrap(), 12);
        assert_eq!(p("12.5", Dynamic::from_int(4)).unwrap().as_float().unwrap(), 12.5);
        assert_eq!(p("4.0", Dynamic::from_int(2)).unwrap().as_int().unwrap(), 4);
        assert_eq!(p("1e3", Dynamic::from_int(2)).unwrap().as_int().unwrap(), 1000);
        assert!(p("1e300", Dynamic::from_int(2)).unwrap().is_float(), "beyond exact integers: a float");
        assert!(p("yes", Dynamic::from_bool(false)).unwrap().as_bool().unwrap());
        assert_eq!(p("port", "starboard".into()).unwrap().to_string(), "port");
        assert!(p("abc", Dynamic::from_float(1.0)).is_err());
        assert!(p("maybe", Dynamic::from_bool(true)).is_err());
        assert!(p("nan", Dynamic::from_float(1.0)).is_err());
    }
}
