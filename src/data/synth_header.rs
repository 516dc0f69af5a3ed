//! The comment line `helmsman synth` writes first in its files, naming the ship and its length,
//! and the reading of it. A contract between the writer ([`crate::discover::synth`]) and the
//! readers: [`mod@super::import`] takes the length for the measures in L when no ship or format
//! gives one, and `discover` refuses runs of different ships mixed.

/// What the line starts with (after the comment marker `#`).
const PREFIX: &str = "helmsman synth: ship = \"";

/// The comment line (without the `#`) for a run of `ship_name`, L = `lpp_m` \[m\].
pub fn ship_comment(ship_name: &str, lpp_m: f64) -> String {
    format!("{PREFIX}{ship_name}\", lpp_m = {lpp_m}")
}

/// The synth comment line among the first lines of `text`, after its `PREFIX`.
fn synth_line(text: &str) -> Option<&str> {
    text.lines().take(5).find_map(|line| line.trim_start().strip_prefix('#')?.trim_start().strip_prefix(PREFIX))
}

/// The ship a synthetic file names.
pub fn ship_named_in(text: &str) -> Option<String> {
    synth_line(text).and_then(|rest| rest.split('"').next()).map(str::to_string)
}

/// The ship length \[m\] a synthetic file names (positive and finite, else none).
pub fn lpp_named_in(text: &str) -> Option<f64> {
    let rest = synth_line(text)?;
    let after_name = &rest[rest.find('"')? + 1..];
    let value = after_name.split_once("lpp_m = ")?.1;
    value.split([',', ' ']).next()?.parse().ok().filter(|l: &f64| l.is_finite() && *l > 0.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_back_what_it_writes() {
        let text = format!("# {}\n# script = \"x.rhai\"\nt_s,x_m\n", ship_comment("M/V Otello", 190.5));
        assert_eq!(ship_named_in(&text).as_deref(), Some("M/V Otello"));
        assert_eq!(lpp_named_in(&text), Some(190.5));
    }

    /// Only the synth line counts: a length in another comment, or a name with "lpp_m = " in it,
    /// is not the file's length.
    #[test]
    fn other_comments_give_no_length() {
        assert_eq!(lpp_named_in("# lpp_m = 320\nt_s,x_m\n"), None);
        assert_eq!(ship_named_in("# ship = \"A\"\n"), None);
        let tricky = format!("# {}\n", ship_comment("lpp_m = 5", 7.0));
        assert_eq!(lpp_named_in(&tricky), Some(7.0));
        assert_eq!(lpp_named_in("# helmsman synth: ship = \"A\", lpp_m = -3\n"), None);
    }
}
