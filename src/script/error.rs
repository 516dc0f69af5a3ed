//! Script errors people can act on: `NAME:LINE:COL: message`, the source line and a caret.

use rhai::{EvalAltResult, ParseError, Position};
use std::fmt;

/// A script failure: a syntax error, a runtime error, a limit hit, a bad order or parameter.
///
/// Displayed as `NAME:LINE:COL: message`, a newline, the source line and a caret line under the
/// column. An error that belongs to no place in the source (an unknown parameter, a missing
/// `step`) is displayed as `NAME: message`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ScriptError {
    /// The script's name as given to `compile` (usually its file name).
    pub script: String,
    /// 1-based line and column of the error, when it has a place in the source.
    pub line: Option<usize>,
    pub column: Option<usize>,
    /// What went wrong, without the position.
    pub message: String,
    /// The source line at `line`, when there is one.
    pub source_line: Option<String>,
}

impl ScriptError {
    /// An error at a rhai position of `source` (`Position::NONE`: no place).
    pub(crate) fn at(script: &str, source: &str, pos: Position, message: impl Into<String>) -> Self {
        let (line, column) = match (pos.line(), pos.position()) {
            (Some(l), c) => (Some(l), Some(c.unwrap_or(1).max(1))),
            (None, _) => (None, None),
        };
        Self::at_line_col(script, source, line.zip(column), message)
    }

    /// An error at a 1-based (line, column) of `source`, or at no place.
    pub(crate) fn at_line_col(
        script: &str,
        source: &str,
        place: Option<(usize, usize)>,
        message: impl Into<String>,
    ) -> Self {
        let source_line = place.and_then(|(l, _)| source.lines().nth(l.saturating_sub(1))).map(|s| s.to_string());
        ScriptError {
            script: script.to_string(),
            line: place.map(|p| p.0),
            column: place.map(|p| p.1),
            message: message.into(),
            source_line,
        }
    }

    /// An error that has no place in the source.
    pub(crate) fn unplaced(script: &str, message: impl Into<String>) -> Self {
        ScriptError { script: script.to_string(), line: None, column: None, message: message.into(), source_line: None }
    }

    /// A syntax error from the parser.
    pub(crate) fn from_parse(script: &str, source: &str, err: &ParseError) -> Self {
        Self::at(script, source, err.position(), format!("syntax error: {}", err.err_type()))
    }

    /// A runtime error from the engine, unwrapped to the innermost real position.
    /// `during` names what was running ("the top level", "`step`", "`init`"); `fallback` is the
    /// place to show when the engine gives none (the definition of the function that was called).
    ///
    /// Rhai replaces the position of its "system" errors — the operation, call-depth, size and
    /// variable limits — by the call site of each function they leave, so for a limit hit inside
    /// `step` the innermost place it knows is the call from the host: none. Those errors are
    /// shown at `fallback` unless the call could be traced ([`Self::from_limit`]).
    pub(crate) fn from_eval(
        script: &str,
        source: &str,
        err: EvalAltResult,
        during: &str,
        fallback: Option<(usize, usize)>,
    ) -> Self {
        let (pos, inner, functions) = innermost(err);
        let mut message = describe(inner, during);
        // Name the script functions the error happened in, innermost first, when it was not
        // directly in the entry point.
        if !functions.is_empty() {
            message.push_str(&format!(" (in fn {})", functions.join(" ← ")));
        }
        if pos.is_none() {
            return Self::at_line_col(script, source, fallback, message);
        }
        Self::at(script, source, pos, message)
    }

    /// A limit error at the place a traced re-run found (`pos`), in the script functions
    /// `functions` (innermost first, the function called from the host left out).
    pub(crate) fn from_limit(
        script: &str,
        source: &str,
        err: EvalAltResult,
        during: &str,
        pos: Position,
        functions: &[String],
    ) -> Self {
        let mut message = describe(err, during);
        if !functions.is_empty() {
            message.push_str(&format!(" (in fn {})", functions.join(" ← ")));
        }
        Self::at(script, source, pos, message)
    }
}

impl fmt::Display for ScriptError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match (self.line, self.column) {
            (Some(line), Some(col)) => {
                write!(f, "{}:{}:{}: {}", self.script, line, col, self.message)?;
                if let Some(src) = &self.source_line {
                    write!(f, "\n{}\n{}", src, caret_line(src, col))?;
                }
                Ok(())
            }
            _ => write!(f, "{}: {}", self.script, self.message),
        }
    }
}

impl std::error::Error for ScriptError {}

/// Spaces (tabs where the source has tabs, so it lines up) up to column `col`, then `^`.
fn caret_line(src: &str, col: usize) -> String {
    let mut out: String = src.chars().take(col.saturating_sub(1)).map(|c| if c == '\t' { '\t' } else { ' ' }).collect();
    // A column past the end of the line (an error at the end of input) still gets its caret.
    let have = out.chars().count();
    out.extend(std::iter::repeat_n(' ', col.saturating_sub(1).saturating_sub(have)));
    out.push('^');
    out
}

/// Unwraps `ErrorInFunctionCall`/`ErrorInModule` to the innermost error. Returns the innermost
/// known position (falling back outward to the call site when the inner one has none), the inner
/// error with its position taken out, and the script functions passed through, innermost first.
fn innermost(err: EvalAltResult) -> (Position, EvalAltResult, Vec<String>) {
    let mut pos = Position::NONE;
    let mut functions = Vec::new();
    let mut cur = err;
    loop {
        match cur {
            EvalAltResult::ErrorInFunctionCall(name, _, inner, p) => {
                if !p.is_none() {
                    pos = p;
                }
                if !name.is_empty() {
                    functions.push(name);
                }
                cur = *inner;
            }
            EvalAltResult::ErrorInModule(_, inner, p) => {
                if !p.is_none() {
                    pos = p;
                }
                cur = *inner;
            }
            mut other => {
                let p = other.take_position();
                if !p.is_none() {
                    pos = p;
                }
                functions.reverse();
                return (pos, other, functions);
            }
        }
    }
}

/// A message for an engine error, with the limits spelt out where one was hit.
fn describe(err: EvalAltResult, during: &str) -> String {
    use super::limits::*;
    match err {
        EvalAltResult::ErrorTooManyOperations(_) => format!(
            "{during} ran more than {MAX_OPERATIONS} operations in one call (a runaway loop?); the limit is per call"
        ),
        EvalAltResult::ErrorStackOverflow(_) => {
            format!("function calls nested deeper than {MAX_CALL_LEVELS} levels (runaway recursion?)")
        }
        EvalAltResult::ErrorDataTooLarge(what, _) => format!(
            "{what} exceeds the sandbox limit (strings {MAX_STRING_SIZE} characters, arrays {MAX_ARRAY_SIZE} items, maps {MAX_MAP_SIZE} keys)"
        ),
        EvalAltResult::ErrorTooManyVariables(_) => format!("more than {MAX_VARIABLES} variables at once"),
        EvalAltResult::ErrorTooManyModules(_) => "`import` is not available: scripts cannot load modules".to_string(),
        EvalAltResult::ErrorModuleNotFound(name, _) => {
            format!("no module `{name}`: scripts cannot load modules (`import` and `module::` paths are not available)")
        }
        EvalAltResult::ErrorAssignmentToConstant(name, _) => {
            format!("cannot modify `{name}`: constants and the state map are read-only")
        }
        EvalAltResult::ErrorNonPureMethodCallOnConstant(f, _) => {
            format!("cannot call `{f}` on a constant: constants and the state map are read-only")
        }
        EvalAltResult::ErrorFunctionNotFound(sig, _)
            if sig.contains("((), ") || sig.contains(", ())") || sig.contains("(())") =>
        {
            format!(
                "Function not found: {sig} — a `()` value: a field of `this` or a variable never set? (set it in `init`)"
            )
        }
        EvalAltResult::ErrorRuntime(value, _) if value.is_string() => value.to_string(),
        EvalAltResult::ErrorRuntime(value, _) if !value.is_unit() => format!("error thrown: {value}"),
        other => other.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn caret_follows_tabs_and_columns() {
        assert_eq!(caret_line("\tlet x = ;", 10), "\t        ^");
        assert_eq!(caret_line("ab", 5), "    ^");
    }

    #[test]
    fn display_with_and_without_place() {
        let e = ScriptError::at_line_col("a.rhai", "let a = 1;\nlet b = ;\n", Some((2, 9)), "boom");
        assert_eq!(e.to_string(), "a.rhai:2:9: boom\nlet b = ;\n        ^");
        let e = ScriptError::unplaced("a.rhai", "no step");
        assert_eq!(e.to_string(), "a.rhai: no step");
    }
}
