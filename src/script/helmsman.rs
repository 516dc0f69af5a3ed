//! [`ScriptHelmsman`]: a Rhai script as a [`Helmsman`].

use super::RecordedInputs;
use super::engine::{Host, SharedHost, Trace, build, build_tracing};
use super::error::ScriptError;
use super::state::StateMap;
use crate::sim::{Context, Events, HelmError, Helmsman, Observation, Orders, Snapshot};
use crate::units::{rad, rpm_to_rps};
use rhai::{
    AST, ASTNode, CallFnOptions, Dynamic, Engine, EvalAltResult, Expr, FLOAT, Map, OptimizationLevel, Position, Scope,
    Stmt,
};
use std::cell::RefCell;
use std::rc::Rc;

/// A compiled manoeuvre script (see the [module docs](super) for the contract).
///
/// Compile it once per run: `compile` runs the top level (parameters, constants), `init` resets
/// the memory map `this` and calls the script's `init`, and `step` is called every control step.
///
/// It is not `Send`: rhai is built without its `sync` feature, which costs a fifth of a step in
/// atomic reference counts and locks, so a script is compiled on the thread that runs it (the
/// TUI's simulation thread, each sweep job).
pub struct ScriptHelmsman {
    name: String,
    source: String,
    engine: Engine,
    /// The script with the top level's constants inlined ([`inline_constants`]): what `init` runs.
    base: AST,
    /// What `step` runs: `base` with, once `init` has run, the variables no function but `init`
    /// changes inlined too ([`written_outside_init`]).
    ast: AST,
    /// The top-level names some function other than `init` may change.
    written: Vec<String>,
    /// The top level's variables: `init` and `step` see them.
    scope: Scope<'static>,
    /// The memory between calls, bound as `this`.
    this: Dynamic,
    /// The state maps `init` and `step` receive, each with the fields that function can read.
    init_state: StateMap,
    state: StateMap,
    host: SharedHost,
    /// Whether the script defines `fn init(s)`.
    has_init: bool,
    /// Where `fn step` is defined: the place of an error in what it returned.
    step_place: Option<(usize, usize)>,
    params: Vec<(String, String)>,
}

impl std::fmt::Debug for ScriptHelmsman {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ScriptHelmsman").field("name", &self.name).field("params", &self.params).finish_non_exhaustive()
    }
}

impl ScriptHelmsman {
    /// Compiles `source` (named `name` in messages), runs its top level with the parameter
    /// overrides `params` (name, text), and checks that it defines `fn step(s)` and that every
    /// override was read by a `param(...)` call of the top level.
    pub fn compile(
        name: &str,
        source: &str,
        params: &[(String, String)],
        inputs: Option<RecordedInputs>,
    ) -> Result<ScriptHelmsman, ScriptError> {
        if let Some(i) = &inputs {
            i.validate().map_err(|m| ScriptError::unplaced(name, format!("recorded inputs: {m}")))?;
        }
        // A byte-order mark (an editor's UTF-8 signature) is no part of the script.
        let source = source.strip_prefix('\u{feff}').unwrap_or(source);
        let host: SharedHost = Rc::new(RefCell::new(Host { overrides: params.to_vec(), inputs, ..Host::default() }));
        let engine = build(&host);
        let ast = engine.compile(source).map_err(|e| ScriptError::from_parse(name, source, &e))?;

        // `step` and `init` take the state map: the one-parameter form is the one called. Any
        // other is refused where it is defined, rather than called without the map (`fn step()`
        // ran, and `fn init()` too, while `fn step(a, b)` was refused).
        let defined = |f: &str| -> (bool, Option<usize>) {
            let arities: Vec<usize> = ast.iter_functions().filter(|m| m.name == f).map(|m| m.params.len()).collect();
            (arities.contains(&1), arities.first().copied())
        };
        let refuse = |f: &str, n: usize| {
            ScriptError::at_line_col(
                name,
                source,
                find_fn(source, f),
                format!(
                    "`fn {f}` must take one parameter (the state map: `fn {f}(s)`), it takes {}",
                    if n == 0 { "none".to_string() } else { n.to_string() }
                ),
            )
        };
        match defined("step") {
            (true, _) => {}
            (false, Some(n)) => return Err(refuse("step", n)),
            (false, None) => {
                return Err(ScriptError::unplaced(
                    name,
                    "the script defines no `fn step(s)`: it is called every control step and returns the orders",
                ));
            }
        }
        let has_init = match defined("init") {
            (true, _) => true,
            (false, Some(n)) => return Err(refuse("init", n)),
            (false, None) => false,
        };

        let mut scope = Scope::new();
        engine.run_ast_with_scope(&mut scope, &ast).map_err(|e| {
            // At the top level rhai keeps the place of the statement that hit the limit.
            let mut e = *e;
            if let EvalAltResult::ErrorTooManyOperations(pos) = &mut e {
                *pos = enclosing_loop(&ast, *pos);
            }
            ScriptError::from_eval(name, source, e, "the top level", None)
        })?;
        if let Some(m) = host.borrow_mut().refused.take() {
            return Err(ScriptError::unplaced(name, format!("the top level: {m}")));
        }
        let ast = inline_constants(&engine, &scope, ast, &[]);
        let written = written_outside_init(&ast);
        let init_state = StateMap::with_fields(state_fields_read(&ast, "init").as_deref());
        let state = StateMap::with_fields(state_fields_read(&ast, "step").as_deref());

        let used = {
            let h = host.borrow();
            let unknown: Vec<&str> =
                params.iter().map(|(k, _)| k.as_str()).filter(|k| !h.used.iter().any(|(u, _)| u == k)).collect();
            if !unknown.is_empty() {
                let known = h.used.iter().map(|(k, _)| k.as_str()).collect::<Vec<_>>().join(", ");
                let known = if known.is_empty() { "none".to_string() } else { known };
                return Err(ScriptError::unplaced(
                    name,
                    format!(
                        "unknown parameter{} {} (the script's parameters: {known})",
                        if unknown.len() > 1 { "s" } else { "" },
                        unknown.iter().map(|k| format!("`{k}`")).collect::<Vec<_>>().join(", ")
                    ),
                ));
            }
            h.used.clone()
        };

        Ok(ScriptHelmsman {
            name: name.to_string(),
            source: source.to_string(),
            engine,
            base: ast.clone(),
            ast,
            written,
            scope,
            this: Dynamic::from_map(Map::new()),
            init_state,
            state,
            host,
            has_init,
            step_place: find_fn(source, "step"),
            params: used,
        })
    }

    /// The script's name, as given to `compile`.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The parameters the script read, in the order it read them, with their values (an
    /// override or the default) as text.
    pub fn params(&self) -> &[(String, String)] {
        &self.params
    }

    /// The memory map `this` as it stands (for a UI's inspector and for tests).
    pub fn memory(&self) -> &Dynamic {
        &self.this
    }

    /// Points the host functions at this call's observation and fills the state map of `init`
    /// or of `step`.
    fn begin(&mut self, ctx: &Context, obs: &Observation, for_init: bool) -> Dynamic {
        {
            let mut h = self.host.borrow_mut();
            h.now = Some(obs.now);
            h.prev = obs.prev;
            // A mark may name a time from the start of the run (the state `init` sees) to the end
            // of the next control step, where an `at` may put an order.
            let start = if for_init { obs.now.t } else { h.mark_window.map_or(obs.now.t, |w| w.0) };
            h.mark_window = Some((start, obs.now.t + ctx.control_dt_s));
        }
        if for_init { self.init_state.update(ctx, &obs.now) } else { self.state.update(ctx, &obs.now) }
    }

    /// Hands over the events and a pending stop.
    fn end(&mut self, events: &mut Events) -> Option<String> {
        let mut h = self.host.borrow_mut();
        events.marks.append(&mut h.events.marks);
        events.logs.append(&mut h.events.logs);
        h.stop.take()
    }

    fn call(&mut self, f: &str, s: Dynamic) -> Result<Dynamic, HelmError> {
        let options = CallFnOptions::new().eval_ast(false).rewind_scope(true).bind_this_ptr(&mut self.this);
        let result = self.engine.call_fn_with_options::<Dynamic>(options, &mut self.scope, &self.ast, f, (s,));
        let refused = self.host.borrow_mut().refused.take();
        if let (Ok(_), Some(m)) = (&result, refused) {
            let place = find_fn(&self.source, f);
            return Err(HelmError(ScriptError::at_line_col(&self.name, &self.source, place, m).to_string()));
        }
        result.map_err(|e| {
            let during = format!("`{f}`");
            let error = match self.trace(f, &e) {
                Some((pos, functions)) => {
                    ScriptError::from_limit(&self.name, &self.source, *e, &during, pos, &functions)
                }
                None => ScriptError::from_eval(&self.name, &self.source, *e, &during, find_fn(&self.source, f)),
            };
            HelmError(error.to_string())
        })
    }

    /// Where a call of `f` that failed with the limit error `err` was: the statement it was
    /// running (for the operation limit, the innermost loop around it) and the script functions
    /// it was in, innermost first. `None` for other errors, which rhai places itself.
    ///
    /// The call is run again on a tracing engine ([`build_tracing`]), from copies of the memory
    /// and the top-level variables as the failed call left them, with events going nowhere; so
    /// only a failed call pays for the debugger. A loop that ran away once runs away again; if
    /// the re-run does not fail the same way, `None` (the error is then shown at the `fn`).
    ///
    /// A size limit (`ErrorDataTooLarge`) is not traced: rhai's debugger keeps a copy of every
    /// call's arguments, and a string limit hit printing an array nested 5 000 deep made the
    /// re-run copy the array at every level of its recursion, 24 GB before the system killed
    /// the process. Its message names the limit; it is shown at the `fn`.
    fn trace(&self, f: &str, err: &EvalAltResult) -> Option<(Position, Vec<String>)> {
        use EvalAltResult::*;
        if !matches!(err, ErrorTooManyOperations(_) | ErrorStackOverflow(_) | ErrorTooManyVariables(_)) {
            return None;
        }
        let host: SharedHost = Rc::new(RefCell::new(self.host.borrow().scratch()));
        let trace = Rc::new(RefCell::new(Trace::default()));
        let engine = build_tracing(&host, &trace);
        let (mut scope, mut this) = (self.scope.clone(), self.this.clone());
        let options = CallFnOptions::new().eval_ast(false).rewind_scope(true).bind_this_ptr(&mut this);
        let state = if f == "init" { &self.init_state } else { &self.state };
        let again =
            engine.call_fn_with_options::<Dynamic>(options, &mut scope, &self.ast, f, (state.handle(),)).err()?;
        if std::mem::discriminant(&*again) != std::mem::discriminant(err) {
            return None;
        }
        let trace = trace.borrow();
        let pos = match err {
            ErrorTooManyOperations(_) => enclosing_loop(&self.ast, trace.pos),
            _ => trace.pos,
        };
        // The stack starts with `f` itself, which the message names already; a recursion is
        // named once.
        let mut functions: Vec<String> = trace.functions.iter().skip(1).rev().map(|name| name.to_string()).collect();
        functions.dedup();
        Some((pos, functions))
    }

    fn order_error(&self, message: String) -> HelmError {
        HelmError(ScriptError::at_line_col(&self.name, &self.source, self.step_place, message).to_string())
    }

    /// The orders from what `step` returned; `at_window` is the span of times \[s\] an `at` may
    /// name.
    fn orders(
        &self,
        value: Dynamic,
        stop: Option<String>,
        now: &Snapshot,
        at_window: (f64, f64),
    ) -> Result<Orders, HelmError> {
        let keep = Orders { rudder_rad: now.delta_c, n_rps: None, at_s: None, stop: None };
        if stop.is_some() && value.is_unit() {
            return Ok(Orders { stop, ..keep });
        }
        const EXPECTED: &str =
            "expected a rudder angle in degrees (a number) or a map #{ rudder: deg, rpm: rpm, at: t_s }";
        let mut orders = keep;
        orders.stop = stop;
        if let Some(deg) = number(&value) {
            orders.rudder_rad = self.rudder(deg)?;
            return Ok(orders);
        }
        let Some(map) = value.read_lock::<Map>() else {
            return Err(self.order_error(format!("`step` returned {}; {EXPECTED}", describe(&value))));
        };
        for (key, v) in map.iter() {
            let unit = match key.as_str() {
                "rudder" => " (deg, + starboard)",
                "rpm" => " (rev/min)",
                "at" => " (the time in s from which the order applies)",
                other => {
                    return Err(self.order_error(format!(
                        "unknown order `{other}` in the map `step` returned; the orders are rudder, rpm and at"
                    )));
                }
            };
            if v.is_unit() {
                continue; // an absent order: `at: crossing(...)` without a crossing
            }
            let Some(x) = number(v) else {
                return Err(
                    self.order_error(format!("the order `{key}` is {}; it must be a number{unit}", describe(v)))
                );
            };
            match key.as_str() {
                "rudder" => orders.rudder_rad = self.rudder(x)?,
                "rpm" => {
                    if !(x.is_finite() && x >= 0.0) {
                        return Err(self.order_error(format!("`rpm`: {x} is not a finite, non-negative rev/min")));
                    }
                    orders.n_rps = Some(rpm_to_rps(x));
                }
                _ => {
                    if !x.is_finite() {
                        return Err(self.order_error(format!("`at`: {x} is not a finite time in s")));
                    }
                    let (from, to) = at_window;
                    if !crate::sim::within_order_window(x, at_window) {
                        return Err(self.order_error(format!(
                            "`at`: {x} s lies outside the last and the next control step, [{from}, {to}] s, where an order can be placed at t = {} s",
                            now.t
                        )));
                    }
                    orders.at_s = Some(x);
                }
            }
        }
        Ok(orders)
    }

    fn rudder(&self, deg: FLOAT) -> Result<f64, HelmError> {
        if deg.is_finite() {
            Ok(rad(deg))
        } else {
            Err(self.order_error(format!("the rudder order `step` returned is {deg}°, not a finite number")))
        }
    }
}

impl Helmsman for ScriptHelmsman {
    fn init(&mut self, ctx: &Context, obs: &Observation, events: &mut Events) -> Result<(), HelmError> {
        self.this = Dynamic::from_map(Map::new());
        self.ast = self.base.clone();
        self.host.borrow_mut().start_run();
        let s = self.begin(ctx, obs, true);
        let result = if self.has_init { self.call("init", s).map(|_| ()) } else { Ok(()) };
        if result.is_ok() {
            // What init set is now as fixed as a constant wherever nothing else writes it.
            let fixed: Vec<&str> = self
                .scope
                .iter_raw()
                .map(|(name, ..)| name)
                .filter(|name| !self.written.iter().any(|w| w == name))
                .collect();
            self.ast = inline_constants(&self.engine, &self.scope, self.base.clone(), &fixed);
        }
        // A stop from the top level or from init ends the run at the first step.
        let stop = self.end(events);
        self.host.borrow_mut().stop = stop;
        result
    }

    fn step(&mut self, ctx: &Context, obs: &Observation, events: &mut Events) -> Result<Orders, HelmError> {
        let s = self.begin(ctx, obs, false);
        let result = self.call("step", s);
        let stop = self.end(events);
        // `at` may lie in the last control step (re-integrated) or the next (MODEL.md §12).
        let at_window = (obs.prev.as_ref().map_or(obs.now.t, |p| p.t), obs.now.t + ctx.control_dt_s);
        self.orders(result?, stop, &obs.now, at_window)
    }
}

fn number(v: &Dynamic) -> Option<FLOAT> {
    v.as_float().ok().or_else(|| v.as_int().ok().map(|i| i as FLOAT))
}

/// A value as a message names it.
fn describe(v: &Dynamic) -> String {
    if v.is_unit() {
        "nothing (`()`: a missing return value?)".to_string()
    } else if v.is_string() {
        format!("a string ({:?})", v.to_string())
    } else if v.is_bool() {
        format!("a bool ({v})")
    } else if v.is_array() {
        "an array".to_string()
    } else if v.is_map() {
        "a map".to_string()
    } else {
        format!("a value of type {}", v.type_name())
    }
}

/// The innermost loop (`loop`, `while`, `do`, `for`) around the statement or expression at
/// `pos`, or `pos` itself when it is in none: where a runaway is.
fn enclosing_loop(ast: &AST, pos: Position) -> Position {
    let mut found = pos;
    ast.walk(&mut |path: &[ASTNode]| {
        if path.last().is_none_or(|node| node.position() != pos) {
            return true;
        }
        let is_loop = |n: &&ASTNode| matches!(n, ASTNode::Stmt(Stmt::While(..) | Stmt::Do(..) | Stmt::For(..)));
        if let Some(l) = path.iter().rev().find(is_loop) {
            found = l.position();
        }
        false
    });
    found
}

/// The fields of the state map that `function` (`init` or `step`) can read: the `NAME`s of every
/// `s.NAME` where `s` is its state parameter, or `None` (the whole map) when that name is used in
/// any other way in it or in a function it may call — passed to a function, copied, indexed,
/// iterated, captured by a closure, or a variable of that name elsewhere — since the map could
/// then be read whole. (The other of the two is left out: `init` and `step` are called by the
/// host only, each with its own map.)
fn state_fields_read(ast: &AST, function: &str) -> Option<Vec<String>> {
    let other = if function == "init" { "step" } else { "init" };
    let mut functions = ast.clone_functions_only();
    functions.retain_functions(|_, _, name, _| name != other);
    let names: Vec<String> = functions
        .iter_functions()
        .filter(|f| f.name == function && f.params.len() == 1)
        .map(|f| f.params[0].to_string())
        .collect();
    let mut fields: Vec<String> = Vec::new();
    let mut only_fields = true;
    functions.walk(&mut |path: &[ASTNode]| {
        let Some(ASTNode::Expr(var @ Expr::Variable(v, ..))) = path.last() else { return true };
        if !names.iter().any(|n| n.as_str() == v.1.as_str()) {
            return true;
        }
        // `s.NAME`, or the start of a chain `s.NAME.more`, with `s` the left-hand side.
        let field = match path.iter().rev().nth(1) {
            Some(ASTNode::Expr(Expr::Dot(x, ..))) if std::ptr::eq(&x.lhs, *var) => match &x.rhs {
                Expr::Property(p, _) => Some(&p.2),
                Expr::Dot(chain, ..) | Expr::Index(chain, ..) => match &chain.lhs {
                    Expr::Property(p, _) => Some(&p.2),
                    _ => None,
                },
                _ => None,
            },
            _ => None,
        };
        match field {
            Some(f) => {
                if !fields.iter().any(|known| known.as_str() == f.as_str()) {
                    fields.push(f.to_string());
                }
                true
            }
            None => {
                only_fields = false;
                false
            }
        }
    });
    // (The walk visits the functions in no fixed order.)
    fields.sort();
    only_fields.then_some(fields)
}

/// The functions of `ast` with the top level's constants (`const kp = param("kp", 2.0);`)
/// written into them as literals, now that their values are known: a constant read in `step` then
/// costs nothing, where a variable is looked up by name in the scope every call.
///
/// `fixed` names top-level variables to inline as well (values that can no longer change, see
/// [`written_outside_init`]). Only numbers, bools and strings are inlined, and never a name that
/// some function takes as a parameter (rhai's optimizer would put the constant in the parameter's
/// place). Positions are kept, so errors still point into the source.
fn inline_constants(engine: &Engine, scope: &Scope, ast: AST, fixed: &[&str]) -> AST {
    let parameters: Vec<String> =
        ast.iter_functions().flat_map(|f| f.params.iter().map(|p| p.to_string()).collect::<Vec<_>>()).collect();
    let mut constants = Scope::new();
    for (name, is_constant, value) in scope.iter_raw() {
        let scalar = value.is_float() || value.is_int() || value.is_bool() || value.is_string() || value.is_char();
        if (is_constant || fixed.contains(&name)) && scalar && !parameters.iter().any(|p| p == name) {
            constants.push_constant_dynamic(name, value.flatten_clone());
        } else {
            // Keeps the shadowing right: a later variable of the same name is not a constant.
            constants.push_dynamic(name, Dynamic::UNIT);
        }
    }
    engine.optimize_ast(&constants, ast, OptimizationLevel::Simple)
}

/// The names that a function other than `init` (or a closure) may change, which are therefore
/// not fixed once `init` has run: every variable it assigns, declares (`let`, `for`, `catch`,
/// so that a local never meets an inlined value of the same name), calls a method on or indexes
/// (which may change it in place), or passes first to a function that is not an operator (a
/// native function may take its first argument by reference). Everything else a function
/// reads of the top level is only read.
fn written_outside_init(ast: &AST) -> Vec<String> {
    let mut written: Vec<String> = Vec::new();
    let mut add = |name: &str| {
        if !written.iter().any(|w| w == name) {
            written.push(name.to_string());
        }
    };
    // (rhai 1.27's `clone_functions_only_filtered` copies every function into an AST without
    // functions of its own, so the filter is applied afterwards.)
    let mut others = ast.clone_functions_only();
    others.retain_functions(|_, _, name, _| name != "init");
    others.walk(&mut |path: &[ASTNode]| {
        match path.last() {
            Some(ASTNode::Stmt(Stmt::Var(x, ..))) => add(&x.0.name),
            Some(ASTNode::Stmt(Stmt::For(x, ..))) => {
                add(&x.0.name);
                if let Some(counter) = &x.1 {
                    add(&counter.name);
                }
            }
            // (rhai's walk does not visit the catch variable.)
            Some(ASTNode::Stmt(Stmt::TryCatch(x, ..))) => {
                if let Expr::Variable(v, ..) = &x.expr {
                    add(&v.1);
                }
            }
            Some(ASTNode::Expr(var @ Expr::Variable(v, ..))) => {
                let first_of = |f: &rhai::FnCallExpr| {
                    !f.is_operator_call() && f.args.first().is_some_and(|a| std::ptr::eq(a, *var))
                };
                let changes = match path.iter().rev().nth(1) {
                    Some(ASTNode::Stmt(Stmt::Assignment(x))) => std::ptr::eq(&x.1.lhs, *var),
                    Some(ASTNode::Stmt(Stmt::FnCall(f, ..)) | ASTNode::Expr(Expr::FnCall(f, ..))) => first_of(f),
                    Some(ASTNode::Expr(Expr::Dot(x, ..) | Expr::Index(x, ..))) => std::ptr::eq(&x.lhs, *var),
                    _ => false,
                };
                if changes {
                    add(&v.1);
                }
            }
            _ => {}
        }
        true
    });
    written
}

/// 1-based (line, column) of `fn NAME(` in the source, for errors about that function.
fn find_fn(source: &str, name: &str) -> Option<(usize, usize)> {
    source.lines().enumerate().find_map(|(i, line)| {
        let code = line.split("//").next().unwrap_or("");
        let mut from = 0;
        while let Some(k) = code[from..].find("fn ") {
            let at = from + k;
            let before_ok = at == 0 || !code[..at].ends_with(|c: char| c.is_alphanumeric() || c == '_');
            let rest = code[at + 3..].trim_start();
            if before_ok && rest.starts_with(name) && rest[name.len()..].trim_start().starts_with('(') {
                return Some((i + 1, code[..at].chars().count() + 1));
            }
            from = at + 3;
        }
        None
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fields(src: &str) -> Option<Vec<String>> {
        state_fields_read(&Engine::new().compile(src).expect("it compiles"), "step")
    }

    #[test]
    fn the_state_fields_a_script_reads() {
        let names = |v: &[&str]| Some(v.iter().map(|s| s.to_string()).collect::<Vec<_>>());
        assert_eq!(fields("fn step(s) { s.t + s.heading + s.t }"), names(&["heading", "t"]));
        // init and step have a map each.
        let both = "fn init(q) { q.L + q.t }\nfn step(s) { s.t.abs() }";
        assert_eq!(fields(both), names(&["t"]));
        assert_eq!(state_fields_read(&Engine::new().compile(both).unwrap(), "init"), names(&["L", "t"]));
        assert_eq!(fields("fn step(s) { 0.0 }"), names(&[]));
        assert_eq!(fields("fn helper(x) { x.v }\nfn step(s) { s.u }"), names(&["u"]), "another name is not the state");
        // Any other use of the state's name may read the whole map.
        for body in [
            "s.keys().len()",
            "helper(s)",
            "let c = s; 0.0",
            "s[\"t\"]",
            "\"t\" in s",
            "this.s = s; 0.0",
            "let f = |x| s.t + x; f.call(1.0)",
        ] {
            let src = format!("fn helper(x) {{ 0.0 }}\nfn step(s) {{ {body} }}");
            assert_eq!(fields(&src), None, "{body}");
        }
        // The same name used elsewhere (here a helper's parameter) counts too.
        assert_eq!(fields("fn helper(s) { s }\nfn step(s) { s.t }"), None);
    }

    #[test]
    fn what_a_function_other_than_init_may_change() {
        let written = |body: &str| {
            let src = format!("let a = 0.0; let x = []; fn init(s) {{ a = 1.0; x = [1]; }}\nfn step(s) {{ {body} }}");
            let mut w = written_outside_init(&Engine::new().compile(&src).expect("it compiles"));
            w.retain(|n| n != "s");
            w.sort();
            w
        };
        let none: [&str; 0] = [];
        // Reads, as an operand, as a later argument, returned: nothing changes.
        assert_eq!(written("a * 2.0 + max(1.0, a) - a"), none, "init's writes do not count");
        assert_eq!(written("if a > 0.0 { -a } else { a }"), none);
        // Assigned, in place, through a method or a function's first argument, by a closure.
        assert_eq!(written("a = 2.0; 0.0"), ["a"]);
        assert_eq!(written("a += 2.0; 0.0"), ["a"]);
        assert_eq!(written("x.push(1); 0.0"), ["x"]);
        assert_eq!(written("x[0] = 2; 0.0"), ["x"]);
        assert_eq!(written("push(x, 1); 0.0"), ["x"]);
        assert_eq!(written("let f = || a = 3.0; f.call(); a"), ["a", "f"]);
        // Declared: a local of the same name must not meet an inlined value.
        assert_eq!(written("let a = 5.0; a"), ["a"]);
        assert_eq!(written("let n = 0; for a in 0..3 { n += a; } n"), ["a", "n"]);
        assert_eq!(written("try { throw 1; } catch (a) {} 0.0"), ["a"]);
    }

    #[test]
    fn finds_function_definitions() {
        let src = "// fn step(x) in a comment\nlet a = 1;\n  fn step (s) {\n}\nfn stepper(s) {}\n";
        assert_eq!(find_fn(src, "step"), Some((3, 3)));
        assert_eq!(find_fn(src, "init"), None);
    }
}
