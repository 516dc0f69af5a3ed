//! SVG plots of a comparison: each channel against time, measured over simulated, with the
//! disagreement windows shaded, and the two tracks. Drawn with plotters' SVG backend, which writes
//! text as `<text>` elements (no font files are read).

use super::compare::{Comparison, Quantity};
use plotters::prelude::*;

/// Width and height of a time-series plot \[px\].
const SIZE: (u32, u32) = (960, 420);
/// Side of the track plot \[px\].
const TRACK_SIDE: u32 = 820;
/// At most this many points per line (longer series are strided).
const MAX_POINTS: usize = 4000;
const SHADE: RGBColor = RGBColor(255, 214, 120);
const MEASURED: RGBColor = RGBColor(0, 0, 0);
const SIMULATED: RGBColor = RGBColor(200, 30, 30);

fn stride(n: usize) -> usize {
    n.div_ceil(MAX_POINTS).max(1)
}

fn range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (lo, hi) =
        values.filter(|v| v.is_finite()).fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)));
    if !lo.is_finite() {
        return (-1.0, 1.0);
    }
    let pad = ((hi - lo) * 0.05).max(1e-3 * hi.abs().max(lo.abs())).max(1e-9);
    (lo - pad, hi + pad)
}

fn draw_err<E: std::fmt::Debug>(e: E) -> String {
    format!("plot: {e:?}")
}

/// One channel against time: measured (black) and simulated (red), windows shaded.
pub fn time_series_svg(
    title: &str,
    y_label: &str,
    t: &[f64],
    measured: &[f64],
    simulated: &[f64],
    windows: &[(f64, f64)],
) -> Result<String, String> {
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, SIZE).into_drawing_area();
        root.fill(&WHITE).map_err(draw_err)?;
        let t_end = t.last().copied().unwrap_or(1.0).max(1e-9);
        let (y0, y1) = range(measured.iter().chain(simulated).copied());
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 20))
            .margin(12)
            .x_label_area_size(42)
            .y_label_area_size(70)
            .build_cartesian_2d(0.0..t_end, y0..y1)
            .map_err(draw_err)?;
        chart
            .configure_mesh()
            .x_desc("t [s]")
            .y_desc(y_label)
            .light_line_style(WHITE.mix(0.0))
            .draw()
            .map_err(draw_err)?;
        chart
            .draw_series(windows.iter().map(|&(a, b)| Rectangle::new([(a, y0), (b, y1)], SHADE.mix(0.45).filled())))
            .map_err(draw_err)?;
        let k = stride(t.len());
        chart
            .draw_series(LineSeries::new(
                t.iter().zip(measured).step_by(k).map(|(a, b)| (*a, *b)),
                MEASURED.stroke_width(2),
            ))
            .map_err(draw_err)?
            .label("measured")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], MEASURED.stroke_width(2)));
        chart
            .draw_series(LineSeries::new(
                t.iter().zip(simulated).step_by(k).map(|(a, b)| (*a, *b)),
                SIMULATED.stroke_width(2),
            ))
            .map_err(draw_err)?
            .label("simulated")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], SIMULATED.stroke_width(2)));
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()
            .map_err(draw_err)?;
        root.present().map_err(draw_err)?;
    }
    Ok(svg)
}

/// The two tracks, east across and north up, with equal scales; the measured track is thickened
/// inside the disagreement windows.
pub fn track_svg(
    title: &str,
    measured: &[(f64, f64)],
    simulated: &[(f64, f64)],
    in_window: &[bool],
) -> Result<String, String> {
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (TRACK_SIDE, TRACK_SIDE)).into_drawing_area();
        root.fill(&WHITE).map_err(draw_err)?;
        let (n0, n1) = range(measured.iter().chain(simulated).map(|p| p.0));
        let (e0, e1) = range(measured.iter().chain(simulated).map(|p| p.1));
        // Equal scales: both axes span the larger extent (the plotting area is close to square).
        let half = 0.5 * (n1 - n0).max(e1 - e0);
        let (nc, ec) = (0.5 * (n0 + n1), 0.5 * (e0 + e1));
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 20))
            .margin(12)
            .x_label_area_size(42)
            .y_label_area_size(70)
            .build_cartesian_2d(ec - half..ec + half, nc - half..nc + half)
            .map_err(draw_err)?;
        chart
            .configure_mesh()
            .x_desc("east [m]")
            .y_desc("north [m]")
            .light_line_style(WHITE.mix(0.0))
            .draw()
            .map_err(draw_err)?;
        // Window stretches of the measured track.
        let mut seg: Vec<(f64, f64)> = Vec::new();
        let mut segments = Vec::new();
        for (i, p) in measured.iter().enumerate() {
            if in_window.get(i).copied().unwrap_or(false) {
                seg.push((p.1, p.0));
            } else if !seg.is_empty() {
                segments.push(std::mem::take(&mut seg));
            }
        }
        if !seg.is_empty() {
            segments.push(seg);
        }
        chart
            .draw_series(segments.into_iter().map(|s| PathElement::new(s, SHADE.stroke_width(10))))
            .map_err(draw_err)?;
        let k = stride(measured.len());
        chart
            .draw_series(LineSeries::new(measured.iter().step_by(k).map(|p| (p.1, p.0)), MEASURED.stroke_width(2)))
            .map_err(draw_err)?
            .label("measured")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], MEASURED.stroke_width(2)));
        chart
            .draw_series(LineSeries::new(
                simulated.iter().step_by(stride(simulated.len())).map(|p| (p.1, p.0)),
                SIMULATED.stroke_width(2),
            ))
            .map_err(draw_err)?
            .label("simulated")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 24, y)], SIMULATED.stroke_width(2)));
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperLeft)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()
            .map_err(draw_err)?;
        root.present().map_err(draw_err)?;
    }
    Ok(svg)
}

/// Every plot of a comparison: (file name, SVG text).
pub fn comparison_plots(c: &Comparison) -> Result<Vec<(String, String)>, String> {
    let a = &c.aligned;
    let windows: Vec<(f64, f64)> = c.windows.iter().map(|w| (w.t_start_s, w.t_end_s)).collect();
    let mut out = Vec::new();
    for (q, quantity) in Quantity::ALL.iter().enumerate() {
        if *quantity == Quantity::Track {
            continue;
        }
        let title =
            format!("{} — {} vs {}", quantity.label(), c.measured.file.rsplit('/').next().unwrap_or(""), c.ship);
        let svg = time_series_svg(
            &title,
            &format!("{} [{}]", quantity.label(), quantity.unit()),
            &a.t,
            &a.measured[q],
            &a.simulated[q],
            &windows,
        )?;
        out.push((format!("{}.svg", quantity.key()), svg));
    }
    let in_window: Vec<bool> = a.t.iter().map(|&t| windows.iter().any(|&(s, e)| t >= s && t <= e)).collect();
    let title = format!("track — {} vs {}", c.measured.file.rsplit('/').next().unwrap_or(""), c.ship);
    out.push(("track.svg".into(), track_svg(&title, &a.track_measured, &a.track_simulated, &in_window)?));
    Ok(out)
}
