//! Named ANSI colours only: truecolor is rarely forwarded over SSH, and the 16 named colours follow
//! the user's terminal palette. `NO_COLOR` (any non-empty value, <https://no-color.org>) turns
//! every colour off; emphasis (bold, reversed) stays, so the screen still reads.

use ratatui::style::{Color, Modifier, Style};

/// A line or marker drawn in a chart or on the track, each with its colour.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Series {
    Heading,
    Rudder,
    RudderOrder,
    Roll,
    Rpm,
    Power,
    LoadLimit,
    Speed,
    Drift,
    Trail,
    Outline,
    Mark,
    Geometry,
    /// Every line of the pinned run (compare).
    Pinned,
    /// Every line of the measurement a replay is drawn over.
    Measured,
    /// The measured track where a replay disagrees most with it.
    Disagree,
}

/// The workbench's styles, with or without colour.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Theme {
    pub color: bool,
}

impl Default for Theme {
    fn default() -> Self {
        Theme { color: true }
    }
}

impl Theme {
    /// Colour unless `NO_COLOR` is set to a non-empty value.
    pub fn from_env() -> Theme {
        Theme { color: std::env::var_os("NO_COLOR").is_none_or(|v| v.is_empty()) }
    }

    pub fn monochrome() -> Theme {
        Theme { color: false }
    }

    fn fg(&self, c: Color) -> Style {
        if self.color { Style::new().fg(c) } else { Style::new() }
    }

    /// The colour of a series (`Color::Reset`, the terminal's foreground, without colour).
    pub fn series(&self, s: Series) -> Color {
        if !self.color {
            return Color::Reset;
        }
        match s {
            Series::Heading | Series::Rpm | Series::Speed | Series::Trail => Color::Cyan,
            Series::Rudder | Series::Power | Series::Mark => Color::Yellow,
            Series::RudderOrder | Series::Drift => Color::Magenta,
            Series::Roll => Color::Green,
            Series::LoadLimit => Color::Red,
            Series::Outline => Color::White,
            Series::Geometry => Color::LightGreen,
            Series::Pinned => Color::DarkGray,
            Series::Measured => Color::LightRed,
            Series::Disagree => Color::Red,
        }
    }

    pub fn series_style(&self, s: Series) -> Style {
        self.fg(self.series(s))
    }

    /// The title bar along the top.
    pub fn title_bar(&self) -> Style {
        if self.color {
            Style::new().fg(Color::Black).bg(Color::Cyan)
        } else {
            Style::new().add_modifier(Modifier::REVERSED)
        }
    }

    pub fn app_name(&self) -> Style {
        self.title_bar().add_modifier(Modifier::BOLD)
    }

    /// A pane's border and title.
    pub fn border(&self) -> Style {
        self.fg(Color::DarkGray)
    }

    /// The border of the pane that has the keyboard.
    pub fn border_focus(&self) -> Style {
        self.fg(Color::Cyan).add_modifier(Modifier::BOLD)
    }

    pub fn pane_title(&self) -> Style {
        self.fg(Color::Cyan).add_modifier(Modifier::BOLD)
    }

    /// Section headings in the side panel.
    pub fn heading(&self) -> Style {
        self.fg(Color::Cyan).add_modifier(Modifier::BOLD)
    }

    /// Names of values (labels).
    pub fn label(&self) -> Style {
        self.fg(Color::Gray)
    }

    pub fn value(&self) -> Style {
        Style::new().add_modifier(Modifier::BOLD)
    }

    /// Secondary text: units, explanations.
    pub fn dim(&self) -> Style {
        if self.color { Style::new().fg(Color::DarkGray) } else { Style::new().add_modifier(Modifier::DIM) }
    }

    /// A key in the hint bar and the help.
    pub fn key(&self) -> Style {
        if self.color {
            Style::new().fg(Color::Black).bg(Color::Gray).add_modifier(Modifier::BOLD)
        } else {
            Style::new().add_modifier(Modifier::REVERSED | Modifier::BOLD)
        }
    }

    pub fn hint(&self) -> Style {
        Style::new()
    }

    pub fn pass(&self) -> Style {
        self.fg(Color::Green).add_modifier(Modifier::BOLD)
    }

    pub fn fail(&self) -> Style {
        self.fg(Color::Red).add_modifier(Modifier::BOLD)
    }

    pub fn error(&self) -> Style {
        self.fg(Color::Red).add_modifier(Modifier::BOLD)
    }

    pub fn warn(&self) -> Style {
        self.fg(Color::Yellow)
    }

    /// The selected row of a list.
    pub fn selected(&self) -> Style {
        if self.color {
            Style::new().fg(Color::Black).bg(Color::Cyan)
        } else {
            Style::new().add_modifier(Modifier::REVERSED)
        }
    }

    /// The cells of a chart in a disagreement window: a dark background, or reversed without
    /// colour.
    pub fn band(&self) -> Style {
        if self.color { Style::new().bg(Color::DarkGray) } else { Style::new().add_modifier(Modifier::REVERSED) }
    }

    /// Play/pause/finished state in the title bar.
    pub fn state(&self) -> Style {
        self.title_bar().add_modifier(Modifier::BOLD)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn no_color_uses_no_colour_at_all() {
        let t = Theme::monochrome();
        for s in [Series::Heading, Series::Pinned, Series::LoadLimit] {
            assert_eq!(t.series(s), Color::Reset);
        }
        for st in [t.border(), t.error(), t.title_bar(), t.key(), t.selected(), t.dim(), t.band()] {
            assert_eq!(st.fg, None);
            assert_eq!(st.bg, None);
        }
    }

    #[test]
    fn colours_are_named_ansi() {
        let t = Theme::default();
        for st in [t.border(), t.error(), t.title_bar(), t.key(), t.selected(), t.pass(), t.band()] {
            for c in [st.fg, st.bg].into_iter().flatten() {
                assert!(!matches!(c, Color::Rgb(..) | Color::Indexed(_)), "{c:?} is not a named colour");
            }
        }
    }
}
