//! The charts of a run as one SVG (plotters' SVG backend: no system fonts, text as SVG text):
//! the track and the four time charts, the pinned run in grey, a replay's measurement in red
//! with its disagreement windows shaded. The same data as on screen ([`charts`], [`track`]),
//! drawn finer.

use super::app::{Pinned, ReplayView, RunView};
use super::charts::{self, ChartKind, MeasuredRef, RunRef};
use super::theme::Series;
use super::track;
use plotters::prelude::*;

/// Size of the whole picture \[px\].
pub const SIZE: (u32, u32) = (1400, 1000);
/// Width of a chart in "columns" for the decimation (a point per two pixels is plenty).
const CHART_COLUMNS: usize = 300;

fn colour(s: Series) -> RGBColor {
    match s {
        Series::Heading | Series::Rpm | Series::Speed | Series::Trail => RGBColor(0, 110, 190),
        Series::Rudder | Series::Power | Series::Mark => RGBColor(215, 140, 0),
        Series::RudderOrder | Series::Drift => RGBColor(170, 0, 170),
        Series::Roll => RGBColor(0, 150, 60),
        Series::LoadLimit => RGBColor(200, 30, 30),
        Series::Outline => RGBColor(40, 40, 40),
        Series::Geometry => RGBColor(60, 160, 60),
        Series::Pinned => RGBColor(160, 160, 160),
        Series::Measured => RGBColor(230, 80, 80),
        Series::Disagree => RGBColor(180, 0, 0),
    }
}

/// The SVG text of the run's charts.
pub fn charts_svg(run: &RunView, pinned: Option<&Pinned>, replay: Option<&ReplayView>) -> Result<String, String> {
    let mut out = String::new();
    draw(&mut out, run, pinned, replay).map_err(|e| format!("drawing the SVG: {e}"))?;
    Ok(out)
}

type Err = Box<dyn std::error::Error>;

fn draw(out: &mut String, run: &RunView, pinned: Option<&Pinned>, replay: Option<&ReplayView>) -> Result<(), Err> {
    let root = SVGBackend::with_string(out, SIZE).into_drawing_area();
    root.fill(&WHITE)?;
    let script = match (&run.info.script, &run.info.replay_of) {
        (Some(s), _) => s.clone(),
        (None, Some(file)) => format!("replay of {file}"),
        (None, None) => "manual helm".into(),
    };
    let mut title = format!("{} — {}", run.info.ship, script);
    if !run.info.params.is_empty() {
        let p: Vec<String> = run.info.params.iter().map(|(k, v)| format!("{k}={v}")).collect();
        title.push_str(&format!(" ({})", p.join(", ")));
    }
    if let Some(p) = pinned {
        title.push_str(&format!("   grey: {}", p.label));
    }
    if replay.is_some() {
        title.push_str("   red: measured, shaded: disagree most");
    }
    let windows = replay.map(ReplayView::windows).unwrap_or_default();
    let measured = replay.map(|r| MeasuredRef { record: &r.measured, windows: &windows });
    let root = root.titled(&title, ("sans-serif", 22))?;
    let (top, bottom) = root.split_vertically(SIZE.1 as i32 * 2 / 5 - 20);
    draw_track(&top, run, pinned, measured)?;
    let cells = bottom.split_evenly((2, 2));
    let pinned_ref = pinned.map(|p| RunRef { record: &p.record, info: &p.info });
    for (area, kind) in cells.iter().zip(ChartKind::ALL) {
        let d =
            charts::chart(kind, RunRef { record: &run.record, info: &run.info }, pinned_ref, measured, CHART_COLUMNS);
        let mut chart = ChartBuilder::on(area)
            .caption(kind.title(), ("sans-serif", 16))
            .margin(8)
            .x_label_area_size(28)
            .y_label_area_size(48)
            .build_cartesian_2d(d.x.lo..d.x.hi, d.y.lo..d.y.hi)?;
        chart.configure_mesh().x_desc("t [s]").y_desc(d.unit).light_line_style(WHITE.mix(0.0)).draw()?;
        let band = colour(Series::Disagree).mix(0.12).filled();
        chart.draw_series(d.bands.iter().map(|&(t0, t1)| Rectangle::new([(t0, d.y.lo), (t1, d.y.hi)], band)))?;
        for l in &d.lines {
            let c = colour(l.series);
            chart
                .draw_series(LineSeries::new(l.points.iter().copied(), c.stroke_width(1)))?
                .label(l.label.clone())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], c.stroke_width(2)));
        }
        chart.configure_series_labels().background_style(WHITE.mix(0.85)).border_style(BLACK.mix(0.3)).draw()?;
    }
    root.present()?;
    Ok(())
}

fn draw_track<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    run: &RunView,
    pinned: Option<&Pinned>,
    measured: Option<MeasuredRef>,
) -> Result<(), Err>
where
    DB::ErrorType: 'static,
{
    let (w, h) = area.dim_in_pixel();
    let (label_x, label_y) = (30u32, 60u32);
    let (pw, ph) = (w.saturating_sub(label_y + 20).max(10), h.saturating_sub(label_x + 40).max(10));
    // One "cell" per pixel, square pixels.
    let d = track::track(
        &run.record,
        &run.info,
        run.measures.turning.as_ref(),
        pinned.map(|p| &p.record),
        measured,
        pw as u16,
        (ph as f64 / track::CELL_ASPECT) as u16,
    );
    let mut chart = ChartBuilder::on(area)
        .caption("Track (x0 north →, y0 east ↓)", ("sans-serif", 16))
        .margin(8)
        .x_label_area_size(label_x)
        .y_label_area_size(label_y)
        .build_cartesian_2d(d.x[0]..d.x[1], d.y[0]..d.y[1])?;
    let east = |v: &f64| format!("{:.0}", -v);
    chart
        .configure_mesh()
        .x_desc("x0 [m]")
        .y_desc("y0 [m]")
        .y_label_formatter(&east)
        .light_line_style(WHITE.mix(0.0))
        .draw()?;
    chart.draw_series(LineSeries::new(d.pinned_trail.iter().copied(), colour(Series::Pinned)))?;
    chart.draw_series(LineSeries::new(d.measured_trail.iter().copied(), colour(Series::Measured)))?;
    for (n, w) in &d.disagree {
        chart.draw_series(LineSeries::new(w.iter().copied(), colour(Series::Disagree).stroke_width(3)))?;
        if let Some(p) = w.first() {
            chart.draw_series(std::iter::once(Text::new(format!("#{n}"), *p, ("sans-serif", 13))))?;
        }
    }
    chart.draw_series(LineSeries::new(d.trail.iter().copied(), colour(Series::Trail)))?;
    for o in &d.outlines {
        chart.draw_series(LineSeries::new(o.iter().copied(), colour(Series::Outline)))?;
    }
    for g in &d.geometry {
        chart.draw_series(LineSeries::new([g.from, g.to], colour(Series::Geometry).stroke_width(2)))?;
        if !g.label.is_empty() {
            let mid = (0.5 * (g.from.0 + g.to.0), 0.5 * (g.from.1 + g.to.1));
            chart.draw_series(std::iter::once(Text::new(g.label.to_string(), mid, ("sans-serif", 14))))?;
        }
    }
    for (p, label) in &d.marks {
        chart.draw_series(std::iter::once(Circle::new(*p, 3, colour(Series::Mark).filled())))?;
        chart.draw_series(std::iter::once(Text::new(label.clone(), *p, ("sans-serif", 13))))?;
    }
    Ok(())
}
