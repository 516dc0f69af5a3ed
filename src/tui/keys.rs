//! The key map, one table: the help overlay and the key-hint bar are built from it, and
//! [`action`] looks keys up in it. Also [`parse`], the compact key notation of the tests
//! (`"s down enter"`, `"C-c"`).

use super::sim_thread::TimeFactor;
use crossterm::event::{KeyCode, KeyEvent, KeyEventKind, KeyModifiers};

/// What a key does in the main view.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Action {
    Quit,
    Help,
    PlayPause,
    Step,
    Restart,
    Factor(TimeFactor),
    CycleFactor,
    NextChart,
    PrevChart,
    PickShip,
    PickScript,
    Params,
    EditScript,
    Manual,
    /// Manual helm: rudder order change \[deg\], + starboard.
    Rudder(i8),
    Midships,
    /// Manual helm: rpm order up (+1) or down (−1) by one step.
    Rpm(i8),
    Pin,
    /// Pick a measured file and replay it over its measurement.
    PickMeasured,
    Save,
    Dismiss,
}

/// A group of the help overlay.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Group {
    Run,
    Choose,
    Manual,
    Compare,
    View,
}

impl Group {
    pub const ALL: [Group; 5] = [Group::Run, Group::Choose, Group::Manual, Group::Compare, Group::View];

    pub fn title(self) -> &'static str {
        match self {
            Group::Run => "Run",
            Group::Choose => "Ship, script, parameters",
            Group::Manual => "Manual helm (m)",
            Group::Compare => "Compare and save",
            Group::View => "View",
        }
    }
}

/// A key (code and the modifiers that must be held).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Key {
    pub code: KeyCode,
    pub mods: KeyModifiers,
}

const fn k(c: char) -> Key {
    Key { code: KeyCode::Char(c), mods: KeyModifiers::NONE }
}
const fn code(code: KeyCode) -> Key {
    Key { code, mods: KeyModifiers::NONE }
}
const fn shift(code: KeyCode) -> Key {
    Key { code, mods: KeyModifiers::SHIFT }
}
const fn ctrl(c: char) -> Key {
    Key { code: KeyCode::Char(c), mods: KeyModifiers::CONTROL }
}

/// One row of the key map.
#[derive(Debug, Clone, Copy)]
pub struct Binding {
    pub keys: &'static [Key],
    /// How the keys are written in the help and the hint bar.
    pub label: &'static str,
    pub action: Action,
    pub help: &'static str,
    /// The word in the hint bar; `None`: only in the help.
    pub hint: Option<&'static str>,
    pub group: Group,
}

/// Rudder order step of the arrow keys \[deg\], and of the arrow keys with Shift.
pub const RUDDER_STEP_DEG: i8 = 5;
pub const RUDDER_FINE_STEP_DEG: i8 = 1;

/// The key map of the main view.
pub const BINDINGS: &[Binding] = &[
    Binding {
        keys: &[k(' ')],
        label: "space",
        action: Action::PlayPause,
        help: "play / pause",
        hint: Some("play"),
        group: Group::Run,
    },
    Binding {
        keys: &[k('.')],
        label: ".",
        action: Action::Step,
        help: "one control step",
        hint: Some("step"),
        group: Group::Run,
    },
    Binding {
        keys: &[k('r')],
        label: "r",
        action: Action::Restart,
        help: "restart the run",
        hint: Some("restart"),
        group: Group::Run,
    },
    Binding {
        keys: &[k('f')],
        label: "f",
        action: Action::CycleFactor,
        help: "next time factor",
        hint: Some("speed"),
        group: Group::Run,
    },
    Binding {
        keys: &[k('1')],
        label: "1",
        action: Action::Factor(TimeFactor::X1),
        help: "time factor 1× (real time)",
        hint: None,
        group: Group::Run,
    },
    Binding {
        keys: &[k('2')],
        label: "2",
        action: Action::Factor(TimeFactor::X10),
        help: "time factor 10×",
        hint: None,
        group: Group::Run,
    },
    Binding {
        keys: &[k('3')],
        label: "3",
        action: Action::Factor(TimeFactor::X100),
        help: "time factor 100×",
        hint: None,
        group: Group::Run,
    },
    Binding {
        keys: &[k('4')],
        label: "4",
        action: Action::Factor(TimeFactor::Max),
        help: "as fast as possible",
        hint: None,
        group: Group::Run,
    },
    Binding {
        keys: &[k('s')],
        label: "s",
        action: Action::PickShip,
        help: "pick the ship",
        hint: Some("ship"),
        group: Group::Choose,
    },
    Binding {
        keys: &[k('o')],
        label: "o",
        action: Action::PickScript,
        help: "pick the script",
        hint: Some("script"),
        group: Group::Choose,
    },
    Binding {
        keys: &[k('p')],
        label: "p",
        action: Action::Params,
        help: "edit the parameters",
        hint: Some("params"),
        group: Group::Choose,
    },
    Binding {
        keys: &[k('e')],
        label: "e",
        action: Action::EditScript,
        help: "script in $EDITOR, re-run",
        hint: Some("edit"),
        group: Group::Choose,
    },
    Binding {
        keys: &[k('m')],
        label: "m",
        action: Action::Manual,
        help: "manual helm on / off",
        hint: Some("manual"),
        group: Group::Manual,
    },
    Binding {
        keys: &[code(KeyCode::Left)],
        label: "←",
        action: Action::Rudder(-RUDDER_STEP_DEG),
        help: "rudder 5° to port",
        hint: None,
        group: Group::Manual,
    },
    Binding {
        keys: &[code(KeyCode::Right)],
        label: "→",
        action: Action::Rudder(RUDDER_STEP_DEG),
        help: "rudder 5° to starboard",
        hint: None,
        group: Group::Manual,
    },
    Binding {
        keys: &[shift(KeyCode::Left)],
        label: "S-←",
        action: Action::Rudder(-RUDDER_FINE_STEP_DEG),
        help: "rudder 1° to port",
        hint: None,
        group: Group::Manual,
    },
    Binding {
        keys: &[shift(KeyCode::Right)],
        label: "S-→",
        action: Action::Rudder(RUDDER_FINE_STEP_DEG),
        help: "rudder 1° to starboard",
        hint: None,
        group: Group::Manual,
    },
    Binding {
        keys: &[code(KeyCode::Down), k('0')],
        label: "↓ 0",
        action: Action::Midships,
        help: "rudder midships",
        hint: None,
        group: Group::Manual,
    },
    Binding {
        keys: &[k('+'), k('=')],
        label: "+",
        action: Action::Rpm(1),
        help: "rpm order up 5 %",
        hint: None,
        group: Group::Manual,
    },
    Binding {
        keys: &[k('-')],
        label: "-",
        action: Action::Rpm(-1),
        help: "rpm order down 5 %",
        hint: None,
        group: Group::Manual,
    },
    Binding {
        keys: &[k('x')],
        label: "x",
        action: Action::Pin,
        help: "pin to compare / unpin",
        hint: Some("pin"),
        group: Group::Compare,
    },
    Binding {
        keys: &[k('d')],
        label: "d",
        action: Action::PickMeasured,
        help: "replay measured data over it",
        hint: Some("data"),
        group: Group::Compare,
    },
    Binding {
        keys: &[k('w')],
        label: "w",
        action: Action::Save,
        help: "save record CSV, charts SVG",
        hint: Some("save"),
        group: Group::Compare,
    },
    Binding {
        keys: &[code(KeyCode::Tab)],
        label: "tab",
        action: Action::NextChart,
        help: "next chart / the log",
        hint: Some("chart"),
        group: Group::View,
    },
    Binding {
        keys: &[code(KeyCode::BackTab)],
        label: "S-tab",
        action: Action::PrevChart,
        help: "previous chart",
        hint: None,
        group: Group::View,
    },
    Binding {
        keys: &[code(KeyCode::Esc)],
        label: "esc",
        action: Action::Dismiss,
        help: "close the error view",
        hint: None,
        group: Group::View,
    },
    Binding {
        keys: &[k('?')],
        label: "?",
        action: Action::Help,
        help: "this help",
        hint: Some("help"),
        group: Group::View,
    },
    Binding {
        keys: &[k('q'), ctrl('c')],
        label: "q C-c",
        action: Action::Quit,
        help: "quit",
        hint: Some("quit"),
        group: Group::View,
    },
];

/// The order in which the hint bar shows the hints, as far as they fit (help and quit always).
pub const HINT_ORDER: &[&str] =
    &["play", "step", "ship", "script", "params", "chart", "manual", "restart", "speed", "edit", "pin", "data", "save"];

/// Keys of the pick lists and the parameter editor (shown in the help).
pub const LIST_KEYS: &[(&str, &str)] =
    &[("↑ ↓ pgup pgdn", "move"), ("enter", "choose / edit / apply"), ("esc", "close / cancel")];

/// The action of a key in the main view.
pub fn action(ev: &KeyEvent) -> Option<Action> {
    let mods = ev.modifiers & (KeyModifiers::SHIFT | KeyModifiers::CONTROL | KeyModifiers::ALT);
    let matches = |key: &Key| {
        if key.code != ev.code {
            return false;
        }
        match ev.code {
            // A typed character carries its own case; terminals differ in reporting SHIFT.
            KeyCode::Char(_) => (mods - KeyModifiers::SHIFT) == key.mods,
            KeyCode::BackTab => true,
            _ => mods == key.mods,
        }
    };
    BINDINGS.iter().find(|b| b.keys.iter().any(matches)).map(|b| b.action)
}

/// Whether the key is Ctrl-C (quits from anywhere, as raw mode turns it into a key).
pub fn is_ctrl_c(ev: &KeyEvent) -> bool {
    ev.code == KeyCode::Char('c') && ev.modifiers.contains(KeyModifiers::CONTROL)
}

/// Keys from the compact notation of the tests: names separated by spaces — a character, or
/// `space enter esc tab backtab bs up down left right pgup pgdn home end`, with `C-` (Ctrl) or
/// `S-` (Shift) in front.
pub fn parse(keys: &str) -> Result<Vec<KeyEvent>, String> {
    keys.split_whitespace()
        .map(|word| {
            let (mods, name) = if let Some(r) = word.strip_prefix("C-") {
                (KeyModifiers::CONTROL, r)
            } else if let Some(r) = word.strip_prefix("S-") {
                (KeyModifiers::SHIFT, r)
            } else {
                (KeyModifiers::NONE, word)
            };
            let code = match name {
                "space" => KeyCode::Char(' '),
                "enter" => KeyCode::Enter,
                "esc" => KeyCode::Esc,
                "tab" => KeyCode::Tab,
                "backtab" => KeyCode::BackTab,
                "bs" => KeyCode::Backspace,
                "up" => KeyCode::Up,
                "down" => KeyCode::Down,
                "left" => KeyCode::Left,
                "right" => KeyCode::Right,
                "pgup" => KeyCode::PageUp,
                "pgdn" => KeyCode::PageDown,
                "home" => KeyCode::Home,
                "end" => KeyCode::End,
                s if s.chars().count() == 1 => KeyCode::Char(s.chars().next().unwrap_or(' ')),
                other => return Err(format!("unknown key `{other}` in `{keys}`")),
            };
            Ok(KeyEvent {
                code,
                modifiers: mods,
                kind: KeyEventKind::Press,
                state: crossterm::event::KeyEventState::NONE,
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn one(s: &str) -> KeyEvent {
        parse(s).unwrap().remove(0)
    }

    #[test]
    fn keys_map_to_actions() {
        assert_eq!(action(&one("space")), Some(Action::PlayPause));
        assert_eq!(action(&one("q")), Some(Action::Quit));
        assert_eq!(action(&one("C-c")), Some(Action::Quit));
        assert_eq!(action(&one("left")), Some(Action::Rudder(-5)));
        assert_eq!(action(&one("S-right")), Some(Action::Rudder(1)));
        assert_eq!(action(&one("4")), Some(Action::Factor(TimeFactor::Max)));
        assert_eq!(action(&one("z")), None);
        assert!(is_ctrl_c(&one("C-c")));
        assert!(parse("nope").is_err());
    }

    #[test]
    fn every_group_has_keys_and_every_hint_an_order() {
        for g in Group::ALL {
            assert!(BINDINGS.iter().any(|b| b.group == g), "{g:?}");
        }
        for b in BINDINGS.iter().filter_map(|b| b.hint) {
            assert!(b == "help" || b == "quit" || HINT_ORDER.contains(&b), "{b} has no place in HINT_ORDER");
        }
    }

    #[test]
    fn no_key_is_bound_twice() {
        let all: Vec<&Key> = BINDINGS.iter().flat_map(|b| b.keys.iter()).collect();
        for (i, a) in all.iter().enumerate() {
            assert!(!all[i + 1..].contains(a), "{a:?} is bound twice");
        }
    }
}
