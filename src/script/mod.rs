//! Manoeuvres as Rhai scripts: the helmsman's logic, evaluated every control step.
//!
//! # The script contract
//!
//! A script is compiled once by [`ScriptHelmsman::compile`]. Its **top level** runs once, there
//! and then: parameters (`param`), constants, helper values. Its top-level variables and
//! constants stay visible to `init` and `step` — but not to other functions they call (a rhai
//! function sees only its arguments): pass helpers what they need, or call them as methods of
//! `this`. Then:
//!
//! - `fn init(s)` (optional) runs before the first step; its value is ignored.
//! - Both take the state map as their one parameter: a script whose `step` or `init` is defined
//!   only with another number of parameters (`fn step()`, `fn init(a, b)`) is refused by
//!   `compile`, at the definition. A UTF-8 byte-order mark at the start of the source is dropped.
//! - `fn step(s)` runs every control step and returns the orders: a number (the rudder order in
//!   degrees, + starboard, which turns the ship to starboard) or a map
//!   `#{ rudder: deg, rpm: rpm, at: t_s }`. Every key is optional: an absent `rudder` keeps the
//!   current rudder order, an absent `rpm` the current rpm order, and a key whose value is `()`
//!   counts as absent (so `at: crossing(...)` can be written directly). `at` applies the orders
//!   from that instant instead of now; an instant inside the last control step re-integrates it,
//!   so an execute at an interpolated crossing time does not depend on the control step, and one
//!   inside the next control step applies the orders then. An instant outside those two steps,
//!   any other key, a non-numeric or non-finite value, or another return type (a string, a bool, `()`)
//!   ends the run with `script_error`.
//! - `s` is the state map, read-only in effect (the host rewrites it every step), in user units:
//!   see [`state::CHANNELS`] and [`state::CONSTANTS`] (`t`, `heading`, `heading_change`,
//!   `yaw_rate`, `roll`, `roll_rate`, `speed`, `u`, `v`, `drift`, `rudder`, `rudder_order`, `rpm`,
//!   `rpm_order`, `power`, `x`, `y`; `L`, `B`, `approach_speed`, `approach_rpm`, `max_rudder`,
//!   `dt`, `control_dt`). Reading a key that does not exist is an error (a misspelt channel does
//!   not silently give `()`). (When a script only ever reads fields, `s.NAME`, the host fills in
//!   just those; any other use of `s` gets the whole map. A script cannot tell the difference.)
//! - `this` is the memory between calls: a host-owned map, empty when the run starts (`init`
//!   resets it). Write `this.phase = 1;`. Reading a field never written is an error: set the
//!   fields in `init`, or test with `"phase" in this`. A helper function sees `this` when called
//!   as a method: `this.helper(x)`. `init` and `step` may also assign top-level variables, which
//!   then keep their values between calls; that is several times cheaper than a field of `this`
//!   (the standard scripts keep their state so, and set all of it in `init`).
//! - A top-level `const` (`const kp = param("kp", 2.0);`) costs nothing in `step`: once the top
//!   level has run, its number, bool and string constants are written into the functions as
//!   literals (not where a function takes a parameter of that name), where a `let` variable is
//!   looked up by name on every read. The standard scripts declare their parameters so.
//!   Likewise, once `init` has run, a top-level variable that no other function changes (assigns,
//!   declares again, changes in place or hands first to a named function) is written into `step`
//!   as its value: what `init` derived from the state (`kd_lu = kd * s.L / U0`) is then as cheap
//!   as a constant. Each run's `init` starts again from the script as compiled.
//!
//! # Host functions
//!
//! - `param(name, default)`: the value given on the command line or in the UI (`--param K=V`),
//!   read as the default's type (number, bool or string), else the default. Call it at the top
//!   level: after the top level has run, an override that no `param` call read is an error.
//! - `stop(reason)` / `stop()`: ends the run (`script_stop`) after this step; `step` may then
//!   return `()`. Called at the top level or in `init`, the run ends at the first step.
//! - `mark(label)`, `mark(label, t)`: an event in the record at the current time (or at `t`, a
//!   finite time from the start of the run to the end of the next control step, the latest an
//!   `at` may name; any other is an error at the call. At the top level, before the run, only 0).
//! - `log(a, ...)` (one to eight values, joined by spaces), `print(x)`, `debug(x)`: a line in the
//!   record's log (and the UI's log pane), never on stdout. `log` is always this, also for one or
//!   two numbers (Rhai's `log(x)` and `log(x, base)` logarithms are not available; `ln(x)` is).
//!   A run keeps at most [`limits::MAX_LOG_LINES`] log lines and [`limits::MAX_MARKS`] marks, each
//!   of at most [`limits::MAX_LABEL_CHARS`] characters: one more, or a longer one, is an error at
//!   the call (the record keeps what came before).
//! - `input(channel)`: the value of a recorded channel ([`RecordedInputs`]) at the current time,
//!   interpolated linearly (held constant before the first and after the last sample); an error
//!   if the run has no such channel. `input_at(channel, t)` is the value at another time,
//!   `input_end()` the last recorded time, and `has_input(channel)` tells whether there is such
//!   a channel.
//! - `crossing(channel, level)`: the time at which the state channel `channel` (a name of
//!   [`state::CHANNELS`]) crossed `level`, from either side, between the previous observation
//!   and the current one, interpolated linearly; **`()` if it did not** (and at the first step).
//!   Starting exactly at the level is not a crossing; arriving at it is.
//!
//! # Sandbox
//!
//! No file, process, network or clock access; `eval` is disabled; `import` is a syntax error
//! (rhai is built without modules, `no_module`); `print`/`debug` go to the log. Every limit in [`limits`] is
//! set explicitly, so debug and release builds behave the same. The operation limit applies per
//! call (the top level, `init`, each `step`): a runaway loop stops the run with the script's name
//! and the position of the loop, also inside a helper function (which is named). Rhai reports a
//! limit hit inside a function at the call from the host, so the failed call is run once more on
//! an engine with a debugger to find the statement; should that re-run not fail again, the
//! position is that of the function called (`fn step` or `fn init`). No result depends on the
//! clock.
//!
//! # Errors
//!
//! [`ScriptError`] displays as `NAME:LINE:COL: message`, the source line and a caret. Syntax
//! errors, errors of the top level and unknown parameters come from `compile`; errors of `init`
//! and `step` come back as [`crate::sim::HelmError`] carrying the same text, and the run ends with
//! `script_error`. An error inside a helper function is reported at its real position.

mod engine;
mod error;
mod helmsman;
pub mod state;

pub use error::ScriptError;
pub use helmsman::ScriptHelmsman;

use std::collections::BTreeMap;

/// The sandbox's limits, identical in debug and release builds.
pub mod limits {
    /// Operations per call of the top level, `init` or `step` (a standard script's step takes a
    /// few hundred; this stops a runaway loop within a few milliseconds).
    pub const MAX_OPERATIONS: u64 = 100_000;
    /// Nested function calls (recursion depth).
    pub const MAX_CALL_LEVELS: usize = 32;
    /// Expression nesting at the top level and inside functions.
    pub const MAX_EXPR_DEPTH: usize = 64;
    pub const MAX_FUNCTION_EXPR_DEPTH: usize = 32;
    /// Characters in a string, items in an array, keys in a map.
    pub const MAX_STRING_SIZE: usize = 10_000;
    pub const MAX_ARRAY_SIZE: usize = 10_000;
    pub const MAX_MAP_SIZE: usize = 1_000;
    /// Variables alive at once, and script functions defined.
    pub const MAX_VARIABLES: usize = 1_000;
    pub const MAX_FUNCTIONS: usize = 256;
    /// Log lines (`log`, `print`, `debug`) and marks one run keeps in its record. Every other
    /// limit is per call, but these lines outlive the call: without a cap, a script that logs
    /// in every step grows the record until the process runs out of memory. A standard script
    /// writes a few dozen of each in a run; with [`MAX_LABEL_CHARS`] the cap keeps each to
    /// 10 MB of text (40 MB in 4-byte characters).
    pub const MAX_LOG_LINES: usize = 10_000;
    pub const MAX_MARKS: usize = 10_000;
    /// Characters in one log line or mark label (a line is a message to read, not a data dump;
    /// `MAX_STRING_SIZE` alone would let 10 000 lines take 100 MB and more).
    pub const MAX_LABEL_CHARS: usize = 1_000;
    /// Stack of every thread that runs scripts \[bytes\] (reserved, touched only as used). rhai
    /// compares, prints and copies nested arrays and maps recursively on the native stack, and
    /// the size limits count items, not depth: 5 000 levels of `a = [a]` and `a == a` overflowed
    /// the 8 MB main thread and aborted the process, record and terminal state lost. Arrays and
    /// maps nest at most `MAX_ARRAY_SIZE + MAX_MAP_SIZE` deep, which this holds with room.
    pub const SCRIPT_STACK_BYTES: usize = 256 << 20;
}

/// Recorded input channels a script reads with `input(channel)`, e.g. a measured rudder history.
///
/// Values are in the script's units (rudder in deg, rpm in rev/min), one per time.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RecordedInputs {
    /// Sample times \[s\], finite and strictly increasing.
    pub t: Vec<f64>,
    /// Channel name → values, one per entry of `t`.
    pub channels: BTreeMap<String, Vec<f64>>,
}

/// Unit suffixes a channel name may carry in a CSV header: `input("rudder")` finds `rudder_deg`.
const UNIT_SUFFIXES: [&str; 8] = ["deg", "degps", "rpm", "kn", "mps", "m", "s", "kw"];

impl RecordedInputs {
    /// Checks the times and the channel lengths.
    pub fn validate(&self) -> Result<(), String> {
        if self.t.is_empty() {
            return Err("no samples".to_string());
        }
        if let Some(i) = self.t.iter().position(|t| !t.is_finite()) {
            return Err(format!("time {} at sample {} is not finite", self.t[i], i + 1));
        }
        if let Some(i) = self.t.windows(2).position(|w| w[1] <= w[0]) {
            return Err(format!(
                "times must increase: {} s at sample {} follows {} s",
                self.t[i + 1],
                i + 2,
                self.t[i]
            ));
        }
        for (name, v) in &self.channels {
            if v.len() != self.t.len() {
                return Err(format!("channel `{name}` has {} values for {} times", v.len(), self.t.len()));
            }
            if let Some(i) = v.iter().position(|x| !x.is_finite()) {
                return Err(format!("channel `{name}`: value at sample {} is not finite", i + 1));
            }
        }
        Ok(())
    }

    /// A channel by name, or by name plus a unit suffix (`rudder` finds `rudder_deg`).
    ///
    /// Scripts call this every step (`input("rudder")`), so the suffixed names are matched in
    /// place rather than built as strings.
    pub fn channel(&self, name: &str) -> Option<&[f64]> {
        if let Some(v) = self.channels.get(name) {
            return Some(v);
        }
        let suffixed =
            |key: &str, unit: &str| key.strip_prefix(name).and_then(|rest| rest.strip_prefix('_')) == Some(unit);
        UNIT_SUFFIXES.iter().find_map(|u| self.channels.iter().find(|(k, _)| suffixed(k, u))).map(|(_, v)| v.as_slice())
    }

    /// The channel's value at `t`, linear between samples, held outside the recorded times.
    pub fn value(&self, name: &str, t: f64) -> Option<f64> {
        let v = self.channel(name)?;
        let ts = &self.t;
        let k = ts.partition_point(|&x| x <= t);
        Some(if k == 0 {
            v[0]
        } else if k >= ts.len() {
            v[ts.len() - 1]
        } else {
            let f = (t - ts[k - 1]) / (ts[k] - ts[k - 1]);
            v[k - 1] + f * (v[k] - v[k - 1])
        })
    }

    /// The channel names, comma-separated (for messages).
    pub fn names(&self) -> String {
        if self.channels.is_empty() {
            return "no channels".to_string();
        }
        self.channels.keys().cloned().collect::<Vec<_>>().join(", ")
    }

    /// Reads a CSV with a header: the first column is the time (`t`, `t_s`, `time` or `time_s`),
    /// every other column a channel named by its header. Lines starting with `#` are comments
    /// (`synth` writes the ship and the noise there, so its files are recorded inputs as they are).
    pub fn from_csv(text: &str) -> Result<RecordedInputs, String> {
        let mut rd = csv::ReaderBuilder::new().trim(csv::Trim::All).comment(Some(b'#')).from_reader(text.as_bytes());
        let headers = rd.headers().map_err(|e| e.to_string())?.clone();
        let first = headers.get(0).unwrap_or("");
        if !matches!(first.to_ascii_lowercase().as_str(), "t" | "t_s" | "time" | "time_s") {
            return Err(format!("the first column must be the time (t_s), not `{first}`"));
        }
        let names: Vec<String> = headers.iter().skip(1).map(str::to_string).collect();
        let mut out =
            RecordedInputs { t: Vec::new(), channels: names.iter().map(|n| (n.clone(), Vec::new())).collect() };
        for (row, rec) in rd.records().enumerate() {
            let rec = rec.map_err(|e| e.to_string())?;
            let line = rec.position().map_or(row + 2, |p| p.line() as usize);
            let num = |i: usize| -> Result<f64, String> {
                let cell = rec.get(i).unwrap_or("");
                cell.parse::<f64>()
                    .map_err(|_| format!("line {line}, column {}: cannot read `{cell}` as a number", i + 1))
            };
            out.t.push(num(0)?);
            for (i, n) in names.iter().enumerate() {
                let x = num(i + 1)?;
                out.channels.get_mut(n).expect("created above").push(x);
            }
        }
        out.validate()?;
        Ok(out)
    }
}

/// The standard library of `scripts/`, embedded: (file name, source).
pub fn standard_scripts() -> &'static [(&'static str, &'static str)] {
    &[
        ("zigzag.rhai", include_str!("../../scripts/zigzag.rhai")),
        ("turning.rhai", include_str!("../../scripts/turning.rhai")),
        ("pullout.rhai", include_str!("../../scripts/pullout.rhai")),
        ("spiral.rhai", include_str!("../../scripts/spiral.rhai")),
        ("reverse_spiral.rhai", include_str!("../../scripts/reverse_spiral.rhai")),
        ("vszz.rhai", include_str!("../../scripts/vszz.rhai")),
        ("rapid_rudder.rhai", include_str!("../../scripts/rapid_rudder.rhai")),
        ("sequence.rhai", include_str!("../../scripts/sequence.rhai")),
        ("autopilot.rhai", include_str!("../../scripts/autopilot.rhai")),
    ]
}

/// A standard script's source by file name (`"zigzag.rhai"`; the `.rhai` may be left out).
pub fn standard_script(name: &str) -> Option<&'static str> {
    standard_scripts().iter().find(|(n, _)| *n == name || n.strip_suffix(".rhai") == Some(name)).map(|(_, s)| *s)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A `synth` file is recorded inputs as it is: its `#` comment lines are skipped, and a bad
    /// cell is named at its line in the file.
    #[test]
    fn comment_lines_are_skipped_and_lines_counted_in_the_file() {
        let text = "# ship M/V Otello, lpp_m 135\n# noise nominal\nt_s,rudder_deg\n0,0\n1,5\n";
        let r = RecordedInputs::from_csv(text).expect("read");
        assert_eq!(r.t, vec![0.0, 1.0]);
        let e = RecordedInputs::from_csv("# c\nt_s,rudder_deg\n0,0\n1,x\n").expect_err("bad cell");
        assert!(e.starts_with("line 4, column 2"), "{e}");
    }

    #[test]
    fn inputs_interpolate_and_hold() {
        let mut ch = BTreeMap::new();
        ch.insert("rudder_deg".to_string(), vec![0.0, 10.0, 10.0]);
        let inp = RecordedInputs { t: vec![0.0, 1.0, 3.0], channels: ch };
        inp.validate().unwrap();
        assert_eq!(inp.value("rudder", 0.5), Some(5.0));
        assert_eq!(inp.value("rudder_deg", -1.0), Some(0.0));
        assert_eq!(inp.value("rudder", 9.0), Some(10.0));
        assert_eq!(inp.value("rpm", 1.0), None);
    }

    #[test]
    fn inputs_from_csv() {
        let inp = RecordedInputs::from_csv("t_s,rudder_deg,rpm\n0,0,90\n1,10,91\n").unwrap();
        assert_eq!(inp.t, vec![0.0, 1.0]);
        assert_eq!(inp.value("rpm", 0.5), Some(90.5));
        assert!(RecordedInputs::from_csv("x,rudder\n0,1\n").is_err());
        assert!(RecordedInputs::from_csv("t,rudder\n1,1\n0,2\n").unwrap_err().contains("increase"));
    }
}
