//! The view: a pure function of [`App`] onto a ratatui frame. Nothing here changes state.
//!
//! Layout: a title bar, the panes, a key-hint bar. In a small window (from 80×24) the track and
//! one chart (Tab cycles the charts and the log) sit beside the side panel; from 120×36 the
//! track runs across the top, the four charts below it and the log at the bottom.

use super::app::{App, Focus, HelmMode, Lower, MIN_COLS, MIN_ROWS, Measures, Overlay, RunView};
use super::charts::{self, ChartKind, MeasuredRef, RunRef, fixed};
use super::keys::{BINDINGS, Group, HINT_ORDER, LIST_KEYS};
use super::theme::{Series, Theme};
use super::track;
use crate::units::{deg, mps_to_kn, rps_to_rpm};

use crate::measures::{PulloutMeasures, RapidRudderMeasures, TurningMeasures, ZigzagMeasures};
use ratatui::Frame;
use ratatui::layout::{Constraint, Layout, Rect};
use ratatui::style::Style;
use ratatui::text::{Line, Span};
use ratatui::widgets::canvas::{Canvas, Line as CLine, Points};
use ratatui::widgets::{Axis, Block, Chart, Clear, Dataset, GraphType, List, ListItem, ListState, Paragraph};

/// Whether the window is big enough for the large layout.
pub fn is_large(area: Rect) -> bool {
    area.width >= 120 && area.height >= 36
}

/// Draws the whole workbench.
pub fn render(app: &App, f: &mut Frame) {
    let area = f.area();
    if area.width < MIN_COLS || area.height < MIN_ROWS {
        too_small(app, f, area);
        return;
    }
    let [title, body, hints] =
        Layout::vertical([Constraint::Length(1), Constraint::Min(0), Constraint::Length(1)]).areas(area);
    title_bar(app, f, title);
    hint_bar(app, f, hints);

    let side_w = if is_large(area) { (area.width / 4).clamp(36, 48) } else { (area.width * 3 / 8).clamp(30, 40) };
    let [main, side] = Layout::horizontal([Constraint::Min(0), Constraint::Length(side_w)]).areas(body);
    side_panel(app, f, side);

    let run = app.run.as_ref();
    if run.is_none() && app.failure.is_some() && app.shows_error() {
        error_pane(app, f, main);
    } else if is_large(area) {
        let log_h = 7;
        let [top, mid, bottom] =
            Layout::vertical([Constraint::Percentage(35), Constraint::Min(0), Constraint::Length(log_h)]).areas(main);
        track_pane(app, f, top);
        let rows = Layout::vertical([Constraint::Ratio(1, 2), Constraint::Ratio(1, 2)]).split(mid);
        for (r, kinds) in rows.iter().zip([[ChartKind::Heading, ChartKind::Roll], [ChartKind::Rpm, ChartKind::Speed]]) {
            let cols = Layout::horizontal([Constraint::Ratio(1, 2), Constraint::Ratio(1, 2)]).split(*r);
            for (c, kind) in cols.iter().zip(kinds) {
                chart_pane(app, f, *c, kind);
            }
        }
        if app.shows_error() { error_pane(app, f, bottom) } else { log_pane(app, f, bottom) }
    } else {
        let [top, bottom] = Layout::vertical([Constraint::Percentage(42), Constraint::Min(0)]).areas(main);
        track_pane(app, f, top);
        if app.shows_error() {
            error_pane(app, f, bottom);
        } else {
            match app.lower {
                Lower::Chart(kind) => chart_pane(app, f, bottom, kind),
                Lower::Log => log_pane(app, f, bottom),
            }
        }
    }

    match &app.overlay {
        Overlay::None => {}
        Overlay::Help => help_overlay(app, f, body),
        Overlay::Ships { selected } => {
            let items: Vec<String> = app.catalog.ships.iter().map(|e| e.label()).collect();
            list_overlay(app, f, body, " Ship ", &items, *selected, app.ship);
        }
        Overlay::Scripts { selected } => {
            let items: Vec<String> = app.catalog.scripts.iter().map(|e| e.label()).collect();
            list_overlay(app, f, body, " Script ", &items, *selected, app.script);
        }
        Overlay::Measured { selected } => {
            let items: Vec<String> = app.catalog.measured.iter().map(|p| p.display().to_string()).collect();
            let current = app
                .measured
                .as_ref()
                .and_then(|m| app.catalog.measured.iter().position(|p| *p == m.path))
                .unwrap_or(usize::MAX);
            list_overlay(app, f, body, " Measured data to replay ", &items, *selected, current);
        }
    }
}

fn too_small(app: &App, f: &mut Frame, area: Rect) {
    let t = &app.theme;
    let lines = vec![
        Line::styled("helmsman", t.heading()),
        Line::raw(""),
        Line::styled(format!("The terminal is {}×{}.", area.width, area.height), t.warn()),
        Line::raw(format!("It needs at least {MIN_COLS}×{MIN_ROWS}:")),
        Line::raw("make the window larger"),
        Line::raw("(or the font smaller)."),
        Line::raw(""),
        Line::styled("q quits", t.dim()),
    ];
    let h = (lines.len() as u16).min(area.height);
    let y = area.y + (area.height - h) / 2;
    let p = Paragraph::new(lines).centered();
    f.render_widget(p, Rect { x: area.x, y, width: area.width, height: h });
}

/// The state word of the title bar.
fn state_word(app: &App) -> String {
    match &app.run {
        None if app.failure.is_some() => "✗ failed".into(),
        None => "… starting".into(),
        Some(r) if r.script_error().is_some() => "✗ script error".into(),
        Some(r) if r.ended => "■ ended".into(),
        Some(_) if app.playing => format!("▶ {}", app.factor.label()),
        Some(_) => format!("‖ paused {}", app.factor.label()),
    }
}

fn title_bar(app: &App, f: &mut Frame, area: Rect) {
    let t = &app.theme;
    let ship = app
        .run
        .as_ref()
        .map(|r| r.info.ship.clone())
        .or_else(|| app.ship_source().map(|s| s.name()))
        .unwrap_or_default();
    let helm = match app.helm {
        HelmMode::Manual => "manual helm".to_string(),
        HelmMode::Script => app.script_source().map(|s| s.name()).unwrap_or_default(),
        HelmMode::Replay => format!("replay of {}", measured_name(app)),
    };
    let time = match &app.run {
        Some(r) => format!("t {:.1} s", r.time()),
        None => String::new(),
    };
    let mut spans = vec![
        Span::styled(" helmsman ", t.app_name()),
        Span::styled(format!(" {ship} · {helm} "), t.title_bar()),
        Span::styled(format!(" {} ", state_word(app)), t.state()),
        Span::styled(format!(" {time} "), t.title_bar()),
    ];
    if let Some(p) = &app.pinned {
        spans.push(Span::styled(format!(" pinned: {} ", p.label), t.title_bar()));
    }
    f.render_widget(Paragraph::new(Line::from(spans)).style(t.title_bar()), area);
}

/// The measured file's name under replay.
fn measured_name(app: &App) -> String {
    app.measured.as_ref().map(|m| file_name(&m.path)).unwrap_or_default()
}

/// A path's last component (the whole path if it has none).
fn file_name(path: &std::path::Path) -> String {
    path.file_name().map_or_else(|| path.display().to_string(), |n| n.to_string_lossy().into_owned())
}

/// The hint bar's entries for the current mode: (keys, word).
fn hints(app: &App) -> Vec<(&'static str, &'static str)> {
    if let Focus::Params { editing, .. } = &app.focus {
        return if editing.is_some() {
            vec![("enter", "apply"), ("esc", "cancel"), ("C-u", "clear")]
        } else {
            vec![("↑↓", "move"), ("enter", "edit"), ("esc", "done")]
        };
    }
    match app.overlay {
        Overlay::Ships { .. } | Overlay::Scripts { .. } | Overlay::Measured { .. } => {
            return vec![("↑↓", "move"), ("enter", "choose"), ("esc", "close")];
        }
        Overlay::Help => return vec![("esc", "close the help")],
        Overlay::None => {}
    }
    let mut out = Vec::new();
    if app.helm == HelmMode::Manual {
        out.extend([("← →", "rudder"), ("↓", "midships"), ("+ -", "rpm")]);
    }
    let mut table: Vec<(&'static str, &'static str)> =
        BINDINGS.iter().filter_map(|b| b.hint.map(|h| (b.label.split(' ').next().unwrap_or(b.label), h))).collect();
    table.sort_by_key(|(_, w)| HINT_ORDER.iter().position(|o| o == w).unwrap_or(HINT_ORDER.len()));
    out.extend(table);
    out
}

fn hint_bar(app: &App, f: &mut Frame, area: Rect) {
    let t = &app.theme;
    if let Some(msg) = &app.status {
        f.render_widget(Paragraph::new(Line::styled(format!(" {msg}"), t.warn())), area);
        return;
    }
    let all = hints(app);
    // Help and quit always show; the others as far as they fit, in table order.
    let (tail, head): (Vec<_>, Vec<_>) = all.into_iter().partition(|(_, w)| *w == "help" || *w == "quit");
    let width = |h: &[(&str, &str)]| h.iter().map(|(k, w)| k.chars().count() + w.chars().count() + 3).sum::<usize>();
    let budget = (area.width as usize).saturating_sub(width(&tail) + 1);
    let mut shown = Vec::new();
    for h in head {
        if width(&shown) + width(&[h]) > budget {
            break;
        }
        shown.push(h);
    }
    shown.extend(tail);
    let mut spans = vec![Span::raw(" ")];
    for (k, w) in shown {
        spans.push(Span::styled(k, t.key()));
        spans.push(Span::styled(format!(" {w}  "), t.hint()));
    }
    f.render_widget(Paragraph::new(Line::from(spans)), area);
}

fn pane(t: &Theme, title: Line<'static>, focused: bool) -> Block<'static> {
    Block::bordered().border_style(if focused { t.border_focus() } else { t.border() }).title(title)
}

fn track_pane(app: &App, f: &mut Frame, area: Rect) {
    let t = app.theme;
    let Some(run) = &app.run else {
        f.render_widget(pane(&t, Line::styled(" Track ", t.pane_title()), false), area);
        return;
    };
    let inner = Block::bordered().inner(area);
    let pinned = app.pinned.as_ref().map(|p| &p.record);
    let windows = app.replay.as_ref().map(|r| r.windows()).unwrap_or_default();
    let measured = app.replay.as_ref().map(|r| MeasuredRef { record: &r.measured, windows: &windows });
    let d = track::track(
        &run.record,
        &run.info,
        run.measures.turning.as_ref(),
        pinned,
        measured,
        inner.width,
        inner.height,
    );
    let title = Line::from(vec![
        Span::styled(" Track ", t.pane_title()),
        Span::styled(format!("x0 → y0 ↓  1 cell = {} m ", fmt_metres(d.metres_per_cell)), t.dim()),
    ]);
    let canvas =
        Canvas::default().block(pane(&t, title, false)).marker(app.marker.marker()).x_bounds(d.x).y_bounds(d.y).paint(
            |ctx| {
                let seg = |ctx: &mut ratatui::widgets::canvas::Context, pts: &[track::P], color| {
                    for w in pts.windows(2) {
                        ctx.draw(&CLine::new(w[0].0, w[0].1, w[1].0, w[1].1, color));
                    }
                };
                seg(ctx, &d.pinned_trail, t.series(Series::Pinned));
                seg(ctx, &d.measured_trail, t.series(Series::Measured));
                for (_, w) in &d.disagree {
                    seg(ctx, w, t.series(Series::Disagree));
                }
                seg(ctx, &d.trail, t.series(Series::Trail));
                ctx.layer();
                for o in &d.outlines {
                    seg(ctx, o, t.series(Series::Outline));
                }
                for g in &d.geometry {
                    ctx.draw(&CLine::new(g.from.0, g.from.1, g.to.0, g.to.1, t.series(Series::Geometry)));
                }
                ctx.layer();
                let geometry: Vec<(track::P, &str)> = d
                    .geometry
                    .iter()
                    .filter(|g| !g.label.is_empty())
                    .map(|g| ((0.5 * (g.from.0 + g.to.0), 0.5 * (g.from.1 + g.to.1)), g.label))
                    .collect();
                for (p, label) in &geometry {
                    ctx.print(p.0, p.1, Span::styled(*label, t.series_style(Series::Geometry)));
                }
                let marks: Vec<(track::P, &str)> = d.marks.iter().map(|(p, l)| (*p, l.as_str())).collect();
                let placed = track::place_labels(&geometry, &marks, d.x, d.y, inner.width, inner.height);
                for ((p, label), at) in marks.iter().zip(placed) {
                    ctx.draw(&Points { coords: &[*p], color: t.series(Series::Mark) });
                    if let Some(q) = at {
                        ctx.print(q.0, q.1, Span::styled(label.to_string(), t.series_style(Series::Mark)));
                    }
                }
                for (n, w) in &d.disagree {
                    if let Some(p) = w.first() {
                        ctx.print(p.0, p.1, Span::styled(format!("#{n}"), t.series_style(Series::Disagree)));
                    }
                }
            },
        );
    f.render_widget(canvas, area);
}

/// A scale in metres with two significant digits.
fn fmt_metres(m: f64) -> String {
    if m >= 100.0 {
        format!("{:.0}", (m / 10.0).round() * 10.0)
    } else if m >= 10.0 {
        format!("{m:.0}")
    } else {
        format!("{m:.1}")
    }
}

fn chart_pane(app: &App, f: &mut Frame, area: Rect, kind: ChartKind) {
    let t = app.theme;
    let Some(run) = &app.run else {
        f.render_widget(pane(&t, Line::styled(format!(" {} ", kind.title()), t.pane_title()), false), area);
        return;
    };
    let pinned = app.pinned.as_ref().map(|p| RunRef { record: &p.record, info: &p.info });
    let windows = app.replay.as_ref().map(|r| r.windows()).unwrap_or_default();
    let measured = app.replay.as_ref().map(|r| MeasuredRef { record: &r.measured, windows: &windows });
    let columns = area.width.saturating_sub(8) as usize;
    let d = charts::chart(kind, RunRef { record: &run.record, info: &run.info }, pinned, measured, columns);
    let unit = match d.unit {
        "°" => String::new(),
        u => format!("{u} "),
    };
    let mut title = vec![Span::styled(format!(" {} ", kind.title()), t.pane_title()), Span::styled(unit, t.dim())];
    for l in &d.lines {
        title.push(Span::styled("━", t.series_style(l.series)));
        title.push(Span::styled(
            format!("{} ", l.label),
            if matches!(l.series, Series::Pinned | Series::Measured) { t.dim() } else { Style::new() },
        ));
    }
    let datasets: Vec<Dataset> = d
        .lines
        .iter()
        .map(|l| {
            Dataset::default()
                .marker(app.marker.marker())
                .graph_type(GraphType::Line)
                .style(t.series_style(l.series))
                .data(&l.points)
        })
        .collect();
    let chart = Chart::new(datasets)
        .block(pane(&t, Line::from(title), false))
        .legend_position(None)
        .x_axis(Axis::default().bounds([d.x.lo, d.x.hi]).labels(d.x.labels.clone()).style(t.dim()))
        .y_axis(Axis::default().bounds([d.y.lo, d.y.hi]).labels(d.y.labels.clone()).style(t.dim()));
    f.render_widget(chart, area);
    shade_bands(f, Block::bordered().inner(area), (d.x.lo, d.x.hi), &d.bands, t.band());
}

/// Shades the columns of a rendered chart's plot that lie in the time spans `bands`. The plot
/// is found from the axes ratatui drew: it lies right of and above their corner `└`.
fn shade_bands(f: &mut Frame, inner: Rect, (lo, hi): (f64, f64), bands: &[(f64, f64)], style: Style) {
    if bands.is_empty() || hi <= lo {
        return;
    }
    let buf = f.buffer_mut();
    let corner = (inner.top()..inner.bottom())
        .rev()
        .flat_map(|y| (inner.left()..inner.right()).map(move |x| (x, y)))
        .find(|&(x, y)| buf[(x, y)].symbol() == "└");
    let Some((cx, cy)) = corner else { return };
    let (left, width) = (cx + 1, inner.right().saturating_sub(cx + 1));
    if width == 0 {
        return;
    }
    // The chart maps [lo, hi] onto the plot's columns [left, left + width − 1].
    let column =
        |t: f64| left + ((t - lo) / (hi - lo) * f64::from(width - 1)).round().clamp(0.0, f64::from(width - 1)) as u16;
    for &(t0, t1) in bands {
        for x in column(t0)..=column(t1) {
            for y in inner.top()..cy {
                buf[(x, y)].set_style(style);
            }
        }
    }
}

fn log_pane(app: &App, f: &mut Frame, area: Rect) {
    let t = app.theme;
    let logs = app.run.as_ref().map(|r| r.record.logs.as_slice()).unwrap_or_default();
    let title = Line::from(vec![
        Span::styled(" Log ", t.pane_title()),
        Span::styled(format!("{} lines ", logs.len()), t.dim()),
    ]);
    let block = pane(&t, title, false);
    let h = block.inner(area).height as usize;
    let lines: Vec<Line> = if let Some(r) = app.replay.as_ref().filter(|_| logs.is_empty()) {
        // A replay has no script: the import's repairs and notes instead.
        let name = file_name(std::path::Path::new(&r.file));
        let mut l = vec![Line::styled(format!("{name}: {} samples", r.measured.samples.len()), t.dim())];
        l.extend(r.notes.iter().take(h.saturating_sub(1)).map(|n| Line::raw(n.clone())));
        l
    } else if logs.is_empty() {
        vec![Line::styled("the script's log(...) lines appear here", t.dim())]
    } else {
        logs[logs.len().saturating_sub(h)..]
            .iter()
            .map(|e| Line::from(vec![Span::styled(format!("{:>8.1} s  ", e.t_s), t.dim()), Span::raw(e.label.clone())]))
            .collect()
    };
    f.render_widget(Paragraph::new(lines).block(block), area);
}

fn error_pane(app: &App, f: &mut Frame, area: Rect) {
    let t = app.theme;
    let Some((title, text, hint)) = app.error_text() else { return };
    let block = Block::bordered()
        .border_style(t.error())
        .title(Line::styled(format!(" {title} "), t.error()))
        .title_bottom(Line::styled(" esc hide · e edit · o other script · r re-run ", t.dim()));
    let width = block.inner(area).width as usize;
    let mut lines = Vec::new();
    let mut parts = text.lines();
    if let Some(first) = parts.next() {
        for w in wrap(first, width) {
            lines.push(Line::styled(w, t.error()));
        }
    }
    // The source line and the caret line below it, tabs as four spaces (both alike).
    for (i, l) in parts.enumerate() {
        let l = l.replace('\t', "    ");
        lines.push(if i == 1 { Line::styled(l, t.warn()) } else { Line::raw(l) });
    }
    lines.push(Line::raw(""));
    for l in wrap(hint, width) {
        lines.push(Line::styled(l, t.dim()));
    }
    f.render_widget(Paragraph::new(lines).block(block), area);
}

/// Words wrapped to `width` columns (a word longer than the width is cut).
fn wrap(text: &str, width: usize) -> Vec<String> {
    let width = width.max(8);
    let mut out = Vec::new();
    let mut line = String::new();
    for word in text.split(' ') {
        let n = line.chars().count();
        if n > 0 && n + 1 + word.chars().count() > width {
            out.push(std::mem::take(&mut line));
        }
        if !line.is_empty() {
            line.push(' ');
        }
        line.push_str(word);
        while line.chars().count() > width {
            let head: String = line.chars().take(width).collect();
            line = line.chars().skip(width).collect();
            out.push(head);
        }
    }
    if !line.is_empty() || out.is_empty() {
        out.push(line);
    }
    out
}

/// `label   value` padded to the width.
fn kv(t: &Theme, label: &str, value: String, width: usize) -> Line<'static> {
    let pad = width.saturating_sub(label.chars().count() + value.chars().count() + 1).max(1);
    Line::from(vec![
        Span::styled(format!(" {label}"), t.label()),
        Span::raw(" ".repeat(pad)),
        Span::styled(value, t.value()),
    ])
}

fn truncate(s: &str, width: usize) -> String {
    if s.chars().count() <= width {
        s.to_string()
    } else {
        let mut out: String = s.chars().take(width.saturating_sub(1)).collect();
        out.push('…');
        out
    }
}

fn side_panel(app: &App, f: &mut Frame, area: Rect) {
    let t = app.theme;
    let focused = matches!(app.focus, Focus::Params { .. });
    let block = pane(&t, Line::styled(" Run ", t.pane_title()), focused);
    let w = block.inner(area).width as usize;
    let large = is_large(f.area());
    let mut lines: Vec<Line> = Vec::new();

    // Ship and loading condition.
    match &app.run {
        Some(r) => {
            let i = &r.info;
            lines.push(Line::styled(truncate(&i.ship, w), t.heading()));
            for l in wrap(&i.condition, w.saturating_sub(1)).into_iter().take(if large { 3 } else { 1 }) {
                lines.push(Line::styled(format!(" {}", truncate(&l, w - 1)), t.dim()));
            }
            lines.push(Line::styled(
                truncate(
                    &format!(" L {:.1} m, {:.1} kn, {:.0} rpm", i.l_m, mps_to_kn(i.u0_mps), rps_to_rpm(i.n0_rps)),
                    w,
                ),
                t.label(),
            ));
        }
        None => {
            lines.push(Line::styled(truncate(&app.ship_source().map(|s| s.name()).unwrap_or_default(), w), t.heading()))
        }
    }

    // The helm: the script and its parameters, or the manual orders.
    match app.helm {
        HelmMode::Manual => {
            lines.push(Line::styled("Manual helm", t.heading()));
            let m = &app.manual;
            let side = if m.rudder_deg > 0.0 {
                " stbd"
            } else if m.rudder_deg < 0.0 {
                " port"
            } else {
                ""
            };
            lines.push(kv(&t, "rudder order", format!("{:.0}°{side}", m.rudder_deg.abs()), w));
            let rpm = match (m.rpm, &app.run) {
                (Some(r), _) => format!("{r:.0} rpm"),
                (None, Some(run)) => format!("{:.0} rpm", rps_to_rpm(run.info.n0_rps)),
                (None, None) => "approach".into(),
            };
            lines.push(kv(&t, "rpm order", rpm, w));
        }
        HelmMode::Replay => {
            lines.push(Line::styled("Replay", t.heading()));
            lines.push(Line::styled(format!(" {}", truncate(&measured_name(app), w.saturating_sub(1))), t.label()));
            lines.push(Line::styled(truncate(" measured rudder and rpm, open loop", w), t.dim()));
        }
        HelmMode::Script => {
            let name = app.script_source().map(|s| s.name()).unwrap_or_default();
            lines.push(Line::from(vec![
                Span::styled("Script ", t.heading()),
                Span::raw(truncate(&name, w.saturating_sub(7))),
            ]));
            let params = app.param_list();
            match &app.focus {
                Focus::Params { selected, editing } => {
                    for (i, (k, v)) in params.iter().enumerate() {
                        let sel = i == *selected;
                        let value = match editing {
                            Some(text) if sel => format!("{text}▏"),
                            _ => v.clone(),
                        };
                        let line = kv(&t, k, value, w);
                        lines.push(if sel { line.style(t.selected()) } else { line });
                    }
                }
                Focus::Main => {
                    let text = params.iter().map(|(k, v)| format!("{k}={v}")).collect::<Vec<_>>().join(" ");
                    if !text.is_empty() {
                        for l in wrap(&text, w.saturating_sub(1)) {
                            lines.push(Line::styled(format!(" {l}"), t.label()));
                        }
                    }
                }
            }
        }
    }

    // What follows the measures, built first: the measures may fill the rows it leaves (a
    // spiral's points).
    let mut after: Vec<Line> = Vec::new();
    if let Some(c) = app.replay.as_ref().and_then(|r| r.comparison.as_deref()) {
        disagreement_lines(&t, c, &mut after, w, large);
    }
    if large && let Some(r) = &app.run {
        now_lines(&t, r, &mut after, w);
    }
    if let Some(r) = &app.run {
        let room = (block.inner(area).height as usize).saturating_sub(lines.len() + after.len());
        measures_lines(app, r, &mut lines, w, large, room);
    }
    lines.extend(after);
    f.render_widget(Paragraph::new(lines).block(block), area);
}

/// The run's measures, those of its kind of manoeuvre only (as `helmsman run` reports them), the
/// IMO verdict and how the run ended, in at most about `room` rows (a spiral shows as many of its
/// points as fit).
fn measures_lines(app: &App, r: &RunView, lines: &mut Vec<Line<'static>>, w: usize, large: bool, room: usize) {
    let t = app.theme;
    let m = &r.measures;
    // A replay's measures are shown with the measurement's beside them, else with the pinned
    // run's.
    let (pinned, beside) = match (&app.replay, &app.pinned) {
        (Some(rp), _) => (Some(&rp.measures), " (measured)"),
        (None, Some(p)) => (Some(&p.measures), " (pinned)"),
        (None, None) => (None, ""),
    };
    let mut rows: Vec<(String, String)> = Vec::new();
    if let Some(z) = &m.zigzag {
        zigzag_rows(z, pinned.and_then(|p| p.zigzag.as_ref()), large, &mut rows);
    }
    if let Some(tm) = &m.turning {
        turning_rows(tm, pinned.and_then(|p| p.turning.as_ref()), large, &mut rows);
    }
    pullout_rows(&m.pullouts, pinned.map(|p| p.pullouts.as_slice()), &mut rows);
    if let Some(ra) = &m.rapid {
        rapid_rows(ra, pinned.and_then(|p| p.rapid.as_ref()), large, w, &mut rows);
    }
    spiral_summary_rows(m, pinned, &mut rows);
    if (large || (m.zigzag.is_none() && m.turning.is_none())) && m.max_heel_deg.is_finite() {
        rows.push(("max heel".into(), format!("{:.1}°", m.max_heel_deg)));
    }
    let tail = verdict_and_end_lines(&t, m, r, w);

    // A spiral's points in the rows the rest leaves.
    let points = if m.spiral.is_empty() {
        Vec::new()
    } else {
        let left = room.saturating_sub(1 + rows.len() + tail.len());
        spiral_rows(&t, m, pinned.filter(|p| !p.spiral.is_empty()), w, left)
    };
    if !rows.is_empty() || !points.is_empty() {
        lines.push(Line::from(vec![Span::styled("Measures", t.heading()), Span::styled(beside, t.dim())]));
        lines.extend(points);
        for (k, v) in rows {
            lines.push(kv(&t, &k, v, w));
        }
    }
    lines.extend(tail);
}

/// A value with the pinned run's beside it, when there is one.
fn with_pin(v: String, p: Option<String>) -> String {
    match p {
        Some(p) => format!("{v} ({p})"),
        None => v,
    }
}

fn degrees(v: f64) -> String {
    format!("{v:.2}°")
}

/// A zig-zag's overshoots and initial turning (with the pinned run's `pz`), and in the large
/// layout its time to 10° and period.
fn zigzag_rows(z: &ZigzagMeasures, pz: Option<&ZigzagMeasures>, large: bool, rows: &mut Vec<(String, String)>) {
    for (i, o) in z.overshoots_deg.iter().enumerate() {
        let p = pz.and_then(|p| p.overshoots_deg.get(i)).map(|v| format!("{v:.2}°"));
        rows.push((format!("overshoot {}", i + 1), with_pin(format!("{o:.2}°"), p)));
    }
    if let Some(u) = z.unfinished_overshoot_deg {
        rows.push((format!("overshoot {}", z.overshoots_deg.len() + 1), format!("≥{u:.2}°")));
    }
    if let Some(v) = z.initial_turning_L {
        let p = pz.and_then(|p| p.initial_turning_L).map(|v| format!("{v:.2} L"));
        rows.push(("initial turning".into(), with_pin(format!("{v:.2} L"), p)));
    }
    if large {
        if let Some(v) = z.time_to_10deg_s {
            rows.push(("time to 10°".into(), format!("{v:.1} s")));
        }
        if let Some(v) = z.period_s {
            rows.push(("period".into(), format!("{v:.1} s")));
        }
    }
}

/// A turning circle's advance, transfer and diameters in L (with the pinned run's `pt`), and in
/// the large layout its times, speed loss and steady values.
fn turning_rows(tm: &TurningMeasures, pt: Option<&TurningMeasures>, large: bool, rows: &mut Vec<(String, String)>) {
    let l = |v: Option<f64>, p: Option<f64>| v.map(|v| with_pin(format!("{v:.2} L"), p.map(|p| format!("{p:.2} L"))));
    let items = [
        ("advance", l(tm.advance_L, pt.and_then(|p| p.advance_L))),
        ("transfer", l(tm.transfer_L, pt.and_then(|p| p.transfer_L))),
        ("tactical diam.", l(tm.tactical_diameter_L, pt.and_then(|p| p.tactical_diameter_L))),
        ("steady diameter", l(tm.steady_diameter_L, pt.and_then(|p| p.steady_diameter_L))),
        ("time to 90°", tm.time_90_s.map(|v| format!("{v:.1} s"))),
        ("time to 180°", tm.time_180_s.map(|v| format!("{v:.1} s"))),
        ("speed loss", tm.steady_speed_ratio.map(|v| format!("{:.0} %", 100.0 * (1.0 - v)))),
        ("steady drift", tm.steady_drift_deg.map(|v| format!("{v:.1}°"))),
        ("steady rate", tm.steady_rate_degps.map(|v| format!("{v:.2}°/s"))),
    ];
    let keep = if large { items.len() } else { 4 };
    rows.extend(items.into_iter().take(keep).filter_map(|(k, v)| v.map(|v| (k.to_string(), v))));
}

/// A turn's pull-outs (numbered when there is one to each side), with the pinned run's.
fn pullout_rows(pullouts: &[PulloutMeasures], pinned: Option<&[PulloutMeasures]>, rows: &mut Vec<(String, String)>) {
    let many = pullouts.len() > 1;
    for (i, p) in pullouts.iter().enumerate() {
        // A rate still decaying is no residual: the label says so ("(still decaying)" after the
        // value was cut off by the panel at both 80×24 and 160×48).
        let name = if p.settled { "residual rate" } else { "still decaying" };
        let pp = pinned.and_then(|q| q.get(i)).map(|q| format!("{:.2}°/s", q.residual_rate_degps));
        let label = if many { format!("{name} {}", i + 1) } else { name.into() };
        rows.push((label, with_pin(format!("{:.2}°/s", p.residual_rate_degps), pp)));
    }
}

/// A rapid-rudder run's heel peaks and heading change (with the pinned run's `pr`), and in the
/// large layout its order times, cut to the panel's width `w`.
fn rapid_rows(
    ra: &RapidRudderMeasures,
    pr: Option<&RapidRudderMeasures>,
    large: bool,
    w: usize,
    rows: &mut Vec<(String, String)>,
) {
    if let Some(v) = ra.first_inward_heel_deg {
        rows.push((
            "first inward heel".into(),
            with_pin(degrees(v), pr.and_then(|p| p.first_inward_heel_deg).map(degrees)),
        ));
    }
    if let Some(v) = ra.max_outward_heel_deg {
        rows.push((
            "max outward heel".into(),
            with_pin(degrees(v), pr.and_then(|p| p.max_outward_heel_deg).map(degrees)),
        ));
    }
    rows.push((
        "max heading change".into(),
        with_pin(degrees(ra.max_heading_change_deg), pr.map(|p| degrees(p.max_heading_change_deg))),
    ));
    if large && !ra.order_times_s.is_empty() {
        let times = ra.order_times_s.iter().map(|v| format!("{v:.1}")).collect::<Vec<_>>().join(", ");
        let label = "orders at";
        rows.push((label.into(), truncate(&format!("{times} s"), w.saturating_sub(label.len() + 3))));
    }
}

/// A spiral's loop (or the gap where a loop would be) and the points left out of it.
fn spiral_summary_rows(m: &Measures, pinned: Option<&Measures>, rows: &mut Vec<(String, String)>) {
    if let Some(lp) = &m.spiral_loop {
        let pl = pinned.and_then(|p| p.spiral_loop.as_ref());
        rows.push(("loop width".into(), with_pin(degrees(lp.width_deg), pl.map(|p| degrees(p.width_deg)))));
        let rate = |v: f64| format!("{v:.2}°/s");
        rows.push(("loop height".into(), with_pin(rate(lp.height_degps), pl.map(|p| rate(p.height_degps)))));
    }
    if let Some(g) = &m.spiral_gap {
        // No loop width: a loop narrower than the step, or rates not yet steady (README).
        rows.push((format!("gap at {:.1}°", g.rudder_deg), format!("{:.2}°/s", g.gap_degps)));
    }
    if m.spiral_points_at_rudder_stop > 0 {
        rows.push(("at rudder stop".into(), format!("{} left out", m.spiral_points_at_rudder_stop)));
    }
    if m.spiral_points_unsteady > 0 {
        rows.push(("not steady".into(), format!("{} left out", m.spiral_points_unsteady)));
    }
}

/// The IMO verdict and the run's end, shown after the measures.
fn verdict_and_end_lines(t: &Theme, m: &Measures, r: &RunView, w: usize) -> Vec<Line<'static>> {
    let mut tail: Vec<Line<'static>> = Vec::new();
    if let Some(v) = &m.verdict {
        let word = if !r.ended {
            Span::styled("so far", t.dim())
        } else if v.pass() {
            Span::styled("pass", t.pass())
        } else {
            Span::styled("FAIL", t.fail())
        };
        let head = format!("IMO {}", v.manoeuvre);
        let pad = w.saturating_sub(head.chars().count() + word.content.chars().count()).max(1);
        tail.push(Line::from(vec![Span::styled(head, t.heading()), Span::raw(" ".repeat(pad)), word]));
        for c in &v.criteria {
            let name = match c.name {
                "initial_turning" => "init. turning",
                "zigzag10_first_overshoot" | "zigzag20_first_overshoot" => "1st overshoot",
                "zigzag10_second_overshoot" => "2nd overshoot",
                "tactical_diameter" => "tact. diam.",
                other => other,
            };
            let unit = if c.unit == "deg" { "°" } else { " L" };
            let (word, style) = if c.pass { ("ok", t.pass()) } else { ("no", t.fail()) };
            let value = format!("{:.2}≤{:.1}{unit} ", c.value, c.limit);
            let pad = w.saturating_sub(1 + name.chars().count() + value.chars().count() + 2).max(1);
            tail.push(Line::from(vec![
                Span::styled(format!(" {name}"), t.label()),
                Span::raw(" ".repeat(pad)),
                Span::styled(value, t.value()),
                Span::styled(word, style),
            ]));
        }
    }
    if r.ended {
        let e = &r.record.end;
        tail.push(Line::from(vec![
            Span::styled("End ", t.heading()),
            Span::raw(truncate(&format!("{} at {:.1} s", e.reason, e.t_s), w.saturating_sub(4))),
        ]));
        if !e.message.is_empty() && e.reason != crate::sim::EndReason::ScriptError {
            tail.push(Line::styled(format!(" {}", truncate(&e.message, w.saturating_sub(1))), t.dim()));
        }
    }
    tail
}

/// A spiral's points, rudder → steady rate, in at most `room` rows: a heading, then the points,
/// two to a row when the panel is wide enough and nothing is compared; when not all fit, the
/// latest (as the log shows its last lines) after a line saying how many earlier ones are left
/// out. With `pinned`, a point's value has the compared point's beside it when both are at the
/// same rudder angle.
fn spiral_rows(t: &Theme, m: &Measures, pinned: Option<&Measures>, w: usize, room: usize) -> Vec<Line<'static>> {
    let pts = &m.spiral;
    if room < 2 {
        // No room for the points: how many there are.
        return if room == 1 { vec![kv(t, "spiral points", pts.len().to_string(), w)] } else { Vec::new() };
    }
    let cols = if w >= 36 && pinned.is_none() { 2 } else { 1 };
    let capacity = room - 1;
    let (skip, earlier_line) = if pts.len().div_ceil(cols) <= capacity {
        (0, false)
    } else {
        // One row says how many are left out; the rest show the latest points.
        let shown = (capacity - 1) * cols;
        (pts.len() - shown, true)
    };
    let cell = |i: usize, width: usize| {
        let p = &pts[i];
        let rate = |v: f64| format!("{v:.2}°/s");
        let compared = pinned
            .and_then(|q| q.spiral.get(i))
            .filter(|q| (q.rudder_deg - p.rudder_deg).abs() < 0.05)
            .map(|q| rate(q.rate_degps));
        let value = match compared {
            Some(c) => format!("{} ({c})", rate(p.rate_degps)),
            None => rate(p.rate_degps),
        };
        kv(t, &format!("{:>6.1}°", p.rudder_deg), value, width)
    };
    let mut out = vec![Line::styled(truncate(" rudder → steady rate", w), t.dim())];
    if earlier_line {
        out.push(Line::styled(format!(" … {skip} earlier"), t.dim()));
    }
    let shown: Vec<usize> = (skip..pts.len()).collect();
    for row in shown.chunks(cols) {
        if cols == 1 {
            out.push(cell(row[0], w));
        } else {
            let half = w / 2;
            let mut l = cell(row[0], half);
            if let Some(&j) = row.get(1) {
                l.spans.extend(cell(j, w - half).spans);
            }
            out.push(l);
        }
    }
    out
}

/// A replay against its measurement: the RMS and bias of simulation minus measurement per
/// channel, and the windows where they disagree most (numbered as on the track).
fn disagreement_lines(
    t: &Theme,
    c: &crate::data::compare::Comparison,
    lines: &mut Vec<Line<'static>>,
    w: usize,
    large: bool,
) {
    use crate::data::compare::Quantity;
    lines.push(Line::from(vec![Span::styled("Sim − measured", t.heading()), Span::styled(" RMS (bias)", t.dim())]));
    let short = |q: Quantity| match q {
        Quantity::Heading => "heading",
        Quantity::YawRate => "yaw rate",
        Quantity::Drift => "drift",
        Quantity::Roll => "heel",
        Quantity::Speed => "speed",
        Quantity::Track => "track",
    };
    let unit = |q: Quantity| match q {
        Quantity::Heading | Quantity::Drift | Quantity::Roll => "°",
        Quantity::YawRate => "°/s",
        Quantity::Speed => " kn",
        Quantity::Track => " m",
    };
    let digits = |q: Quantity| match q {
        Quantity::YawRate => 3,
        Quantity::Track => 0,
        _ => 2,
    };
    for ch in &c.channels {
        let (q, d) = (ch.channel, digits(ch.channel));
        let value = if q == Quantity::Track {
            format!("{} (max {}){}", fixed(ch.rms, d), fixed(ch.max_abs, d), unit(q))
        } else {
            format!("{} ({:+.d$}){}", fixed(ch.rms, d), ch.bias, unit(q))
        };
        lines.push(kv(t, short(q), value, w));
    }
    if c.windows.is_empty() {
        return;
    }
    lines.push(Line::from(vec![Span::styled("Disagree most", t.heading()), Span::styled(" (shaded)", t.dim())]));
    for (i, win) in c.windows.iter().enumerate().take(if large { 5 } else { 3 }) {
        let text = format!(
            "#{} {:.0}–{:.0} s {}, {}",
            i + 1,
            win.t_start_s,
            win.t_end_s,
            win.regime.label(),
            short(win.worst_channel)
        );
        lines.push(Line::styled(format!(" {}", truncate(&text, w.saturating_sub(1))), t.label()));
    }
}

/// The current values, large layout only.
fn now_lines(t: &Theme, r: &RunView, lines: &mut Vec<Line<'static>>, w: usize) {
    let Some(s) = r.record.samples.last() else { return };
    let psi0 = r.record.samples.first().map_or(0.0, |f| f.psi);
    lines.push(Line::styled("Now", t.heading()));
    let half = w / 2;
    let pair = |a: (&str, String), b: (&str, String)| {
        let mut l = kv(t, a.0, a.1, half);
        l.spans.extend(kv(t, b.0, b.1, w - half).spans);
        l
    };
    lines.push(pair(
        ("t", format!("{} s", fixed(s.t, 1))),
        ("heading", format!("{}°", fixed(deg(s.psi).rem_euclid(360.0), 1))),
    ));
    lines.push(pair(
        ("Δψ", format!("{}°", fixed(deg(s.psi - psi0), 1))),
        ("rate", format!("{}°/s", fixed(deg(s.r), 2))),
    ));
    lines.push(pair(
        ("rudder", format!("{}°", fixed(deg(s.delta), 1))),
        ("order", format!("{}°", fixed(deg(s.delta_c), 1))),
    ));
    lines.push(pair(("roll", format!("{}°", fixed(deg(s.phi), 2))), ("drift", format!("{}°", fixed(deg(s.beta), 1)))));
    lines.push(pair(("speed", format!("{} kn", fixed(mps_to_kn(s.speed), 2))), ("rpm", fixed(rps_to_rpm(s.n), 1))));
    let power = if s.power.is_finite() { format!("{} kW", fixed(s.power / 1000.0, 0)) } else { "n/a".into() };
    lines.push(pair(("power", power), ("x0", format!("{} m", fixed(s.x, 0)))));
}

fn centered(area: Rect, w: u16, h: u16) -> Rect {
    let w = w.min(area.width);
    let h = h.min(area.height);
    Rect { x: area.x + (area.width - w) / 2, y: area.y + (area.height - h) / 2, width: w, height: h }
}

fn help_overlay(app: &App, f: &mut Frame, area: Rect) {
    let t = app.theme;
    let key_w = 7;
    let entry = |k: &str, h: &str| {
        Line::from(vec![Span::styled(format!("{k:<key_w$}"), t.value()), Span::raw(format!(" {h}"))])
    };
    let group = |g: Group| {
        let mut v = vec![Line::styled(g.title(), t.heading())];
        v.extend(BINDINGS.iter().filter(|b| b.group == g).map(|b| entry(b.label, b.help)));
        v
    };
    // Two columns of equal height (20 lines: the help fits an 80×24 window).
    let mut left = group(Group::Run);
    left.push(Line::raw(""));
    left.extend(group(Group::Choose));
    left.push(Line::raw(""));
    left.push(Line::styled("Lists and parameters", t.heading()));
    left.extend(LIST_KEYS.iter().map(|(k, h)| entry(k, h)));
    let mut right = group(Group::Manual);
    right.push(Line::raw(""));
    right.extend(group(Group::Compare));
    right.push(Line::raw(""));
    right.extend(group(Group::View));
    let col_w = 36u16;
    let two = area.width >= 2 * col_w + 4;
    let (w, h) = if two {
        (2 * col_w + 3, left.len().max(right.len()) as u16 + 2)
    } else {
        (col_w + 2, (left.len() + right.len() + 1) as u16 + 2)
    };
    let r = centered(area, w, h);
    f.render_widget(Clear, r);
    let block = Block::bordered()
        .border_style(t.border_focus())
        .title(Line::styled(" Help ", t.pane_title()))
        .title_bottom(Line::styled(" any key closes ", t.dim()));
    let inner = block.inner(r);
    f.render_widget(block, r);
    if two {
        let [a, b] = Layout::horizontal([Constraint::Length(col_w + 1), Constraint::Min(0)]).areas(inner);
        f.render_widget(Paragraph::new(left), a);
        f.render_widget(Paragraph::new(right), b);
    } else {
        left.push(Line::raw(""));
        left.extend(right);
        f.render_widget(Paragraph::new(left), inner);
    }
}

fn list_overlay(app: &App, f: &mut Frame, area: Rect, title: &str, items: &[String], selected: usize, current: usize) {
    let t = app.theme;
    let w = items.iter().map(|s| s.chars().count()).max().unwrap_or(10) as u16 + 6;
    let h = items.len() as u16 + 2;
    let r = centered(area, w.max(30), h);
    f.render_widget(Clear, r);
    let list_items: Vec<ListItem> = items
        .iter()
        .enumerate()
        .map(|(i, s)| ListItem::new(format!("{} {s}", if i == current { "•" } else { " " })))
        .collect();
    let list = List::new(list_items)
        .block(
            Block::bordered()
                .border_style(t.border_focus())
                .title(Line::styled(title.to_string(), t.pane_title()))
                .title_bottom(Line::styled(" enter choose · esc close ", t.dim())),
        )
        .highlight_style(t.selected());
    let mut state = ListState::default().with_selected(Some(selected));
    f.render_stateful_widget(list, r, &mut state);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrapping() {
        assert_eq!(wrap("a bb ccc dddd eeeee", 8), vec!["a bb ccc", "dddd", "eeeee"]);
        assert_eq!(wrap("", 10), vec![""]);
        assert_eq!(wrap("abcdefghijkl", 8), vec!["abcdefgh", "ijkl"]);
    }
}
