//! The track plot's geometry: earth-fixed x0 (north) to the right and y0 (east) downwards — the
//! map turned a quarter clockwise, so that the approach (due north) runs along the wide side of
//! the pane; turns keep their sense. Equal scale on both axes, for a terminal cell about twice as
//! tall as wide. Pure, shared by the terminal view and the SVG.

use super::charts::MeasuredRef;
use super::sim_thread::RunInfo;
use crate::measures::TurningMeasures;
use crate::sim::Record;

/// Height of a terminal cell over its width (a typical monospace font).
pub const CELL_ASPECT: f64 = 2.0;
/// Track run between two drawn outlines of the ship, in ship lengths.
pub const OUTLINE_EVERY_L: f64 = 2.0;

/// A point in plot coordinates: (x0 north \[m\], −y0 east \[m\]).
pub type P = (f64, f64);

/// A labelled line of the turning-circle geometry.
#[derive(Debug, Clone, PartialEq)]
pub struct GeoLine {
    pub from: P,
    pub to: P,
    pub label: &'static str,
}

/// Everything the track pane draws.
#[derive(Debug, Clone, PartialEq)]
pub struct TrackData {
    pub x: [f64; 2],
    pub y: [f64; 2],
    /// The midship point's track.
    pub trail: Vec<P>,
    pub pinned_trail: Vec<P>,
    /// The measured track of a replay.
    pub measured_trail: Vec<P>,
    /// The measured track in each disagreement window, numbered from 1 at its start as the
    /// side panel lists them.
    pub disagree: Vec<(String, Vec<P>)>,
    /// Closed outlines of the ship to scale at its heading, every few ship lengths and now.
    pub outlines: Vec<Vec<P>>,
    /// Script marks (executes and others) where they happened, with a short label.
    pub marks: Vec<(P, String)>,
    /// Advance, transfer and tactical diameter of a turn.
    pub geometry: Vec<GeoLine>,
    /// Metres per cell width (the scale), for the pane title.
    pub metres_per_cell: f64,
}

fn plot(x: f64, y: f64) -> P {
    (x, -y)
}

/// Where to print text labels in a pane of `width` × `height` cells showing `x` × `y` so that no
/// label overwrites another: each at its point if its cells are free, else one row above or
/// below it, else not at all (its point is still drawn). `fixed` labels (the turn's geometry)
/// are placed first, where they are. Returns the print position of each of `labels`, in order.
/// (At 80×24 the KVLCC2's pull-out printed "pullout" over "starboard" as "spulloutd".)
pub fn place_labels(
    fixed: &[(P, &str)],
    labels: &[(P, &str)],
    x: [f64; 2],
    y: [f64; 2],
    width: u16,
    height: u16,
) -> Vec<Option<P>> {
    // The cell a label lands in, as ratatui's canvas computes it (over width − 1 columns and
    // height − 1 rows, truncated).
    let (w, h) = (f64::from(width.max(2) - 1), f64::from(height.max(2) - 1));
    let cell_h = (y[1] - y[0]) / h;
    let cell = |p: P| {
        let col = ((p.0 - x[0]) * w / (x[1] - x[0])) as i64;
        let row = ((y[1] - p.1) * h / (y[1] - y[0])) as i64;
        (row, col)
    };
    let mut taken: Vec<(i64, i64, i64)> = Vec::new();
    let span = |p: P, text: &str| {
        let (row, col) = cell(p);
        // One blank cell after each label, so that two never read as one word.
        (row, col, col + text.chars().count() as i64 + 1)
    };
    let free = |taken: &[(i64, i64, i64)], (row, a, b): (i64, i64, i64)| {
        taken.iter().all(|&(r, c0, c1)| r != row || b <= c0 || a >= c1)
    };
    for (p, text) in fixed {
        taken.push(span(*p, text));
    }
    labels
        .iter()
        .map(|(p, text)| {
            let at =
                [0.0, cell_h, -cell_h].into_iter().map(|dy| (p.0, p.1 + dy)).find(|&q| free(&taken, span(q, text)));
            if let Some(q) = at {
                taken.push(span(q, text));
            }
            at
        })
        .collect()
}

/// The outline of a ship of length `l` and beam `b` with its midship point at (x, y) and heading
/// `psi`: a parallel body to 0.3 L forward of midship, then a pointed bow.
pub fn outline(x: f64, y: f64, psi: f64, l: f64, b: f64) -> Vec<P> {
    let body = [
        (-0.5 * l, -0.5 * b),
        (0.3 * l, -0.5 * b),
        (0.5 * l, 0.0),
        (0.3 * l, 0.5 * b),
        (-0.5 * l, 0.5 * b),
        (-0.5 * l, -0.5 * b),
    ];
    let (c, s) = (psi.cos(), psi.sin());
    body.iter().map(|&(xb, yb)| plot(x + xb * c - yb * s, y + xb * s + yb * c)).collect()
}

/// The position (x, y) at time `t`, linear between samples.
fn position_at(rec: &Record, t: f64) -> Option<(f64, f64)> {
    let s = &rec.samples;
    let k = s.partition_point(|p| p.t < t);
    if k == 0 {
        return s.first().map(|p| (p.x, p.y));
    }
    let b = s.get(k)?;
    let a = &s[k - 1];
    let f = if b.t > a.t { (t - a.t) / (b.t - a.t) } else { 1.0 };
    Some((a.x + f * (b.x - a.x), a.y + f * (b.y - a.y)))
}

/// A mark's label on the plot: the number of an execute, else the first word, short.
pub fn short_label(label: &str) -> String {
    match label.strip_prefix("execute") {
        Some("") => "E".to_string(),
        Some(n) if n.starts_with(' ') => n.trim().to_string(),
        _ => label.split_whitespace().next().unwrap_or("").chars().take(8).collect(),
    }
}

/// The lines of advance (along the approach heading to the 90° point), transfer (across, to the
/// 90° point) and tactical diameter (across, to the 180° point).
fn turn_geometry(rec: &Record, m: &TurningMeasures) -> Vec<GeoLine> {
    let s = &rec.samples;
    let Some(e) = s.iter().find(|p| p.t >= m.execute_time_s) else { return Vec::new() };
    let sign = m.side.sign();
    let (h, n) = ((e.psi.cos(), e.psi.sin()), (-sign * e.psi.sin(), sign * e.psi.cos()));
    let at = |along: f64, across: f64| plot(e.x + along * h.0 + across * n.0, e.y + along * h.1 + across * n.1);
    let mut out = Vec::new();
    let (Some(adv), Some(tr)) = (m.advance_m, m.transfer_m) else { return out };
    out.push(GeoLine { from: at(0.0, 0.0), to: at(adv, 0.0), label: "A" });
    out.push(GeoLine { from: at(adv, 0.0), to: at(adv, tr), label: "T" });
    if let Some(td) = m.tactical_diameter_m {
        // The 180° point, at sample resolution (the measure itself is interpolated).
        if let Some(p) = s.iter().find(|p| p.t >= e.t && sign * (p.psi - e.psi) >= std::f64::consts::PI) {
            let along = (p.x - e.x) * h.0 + (p.y - e.y) * h.1;
            if along > adv {
                out.push(GeoLine { from: at(adv, 0.0), to: at(along, 0.0), label: "" });
            }
            out.push(GeoLine { from: at(along, 0.0), to: at(along, td), label: "TD" });
        }
    }
    out
}

/// The track of a run (and of the pinned run, and of a replay's measurement) for a pane of
/// `cols` × `rows` cells; with the run's turning measures (when it is a turn) the advance,
/// transfer and tactical diameter.
pub fn track(
    rec: &Record,
    info: &RunInfo,
    turn: Option<&TurningMeasures>,
    pinned: Option<&Record>,
    measured: Option<MeasuredRef>,
    cols: u16,
    rows: u16,
) -> TrackData {
    let points = |r: &Record| -> Vec<P> { r.samples.iter().map(|s| plot(s.x, s.y)).collect() };
    let trail = points(rec);
    let pinned_trail = pinned.map(points).unwrap_or_default();
    let measured_trail = measured.map(|m| points(m.record)).unwrap_or_default();
    let disagree: Vec<(String, Vec<P>)> = measured
        .map(|m| {
            m.windows
                .iter()
                .enumerate()
                .map(|(i, &(t0, t1))| {
                    let inside = m.record.samples.iter().filter(|s| s.t >= t0 && s.t <= t1);
                    ((i + 1).to_string(), inside.map(|s| plot(s.x, s.y)).collect())
                })
                .collect()
        })
        .unwrap_or_default();
    let (l, b) = (info.l_m, info.b_m);

    let mut outlines = Vec::new();
    let mut run = f64::INFINITY; // the first sample gets an outline
    let mut prev: Option<(f64, f64)> = None;
    for s in &rec.samples {
        if let Some((px, py)) = prev {
            run += ((s.x - px).powi(2) + (s.y - py).powi(2)).sqrt();
        }
        prev = Some((s.x, s.y));
        if run >= OUTLINE_EVERY_L * l {
            outlines.push(outline(s.x, s.y, s.psi, l, b));
            run = 0.0;
        }
    }
    if let Some(s) = rec.samples.last()
        && run > 0.0
    {
        outlines.push(outline(s.x, s.y, s.psi, l, b));
    }

    let marks = rec
        .marks
        .iter()
        .filter_map(|m| position_at(rec, m.t_s).map(|(x, y)| (plot(x, y), short_label(&m.label))))
        .collect();
    let geometry = turn.filter(|m| m.advance_m.is_some()).map(|m| turn_geometry(rec, m)).unwrap_or_default();

    // Extent of everything, with half a ship length around it.
    let mut lo = (f64::INFINITY, f64::INFINITY);
    let mut hi = (f64::NEG_INFINITY, f64::NEG_INFINITY);
    let all = trail.iter().chain(pinned_trail.iter()).chain(measured_trail.iter()).chain(outlines.iter().flatten());
    for &(x, y) in all.chain(geometry.iter().flat_map(|g| [&g.from, &g.to])) {
        if x.is_finite() && y.is_finite() {
            lo = (lo.0.min(x), lo.1.min(y));
            hi = (hi.0.max(x), hi.1.max(y));
        }
    }
    if !lo.0.is_finite() {
        lo = (0.0, 0.0);
        hi = (0.0, 0.0);
    }
    let margin = 0.5 * l.max(1.0);
    let (w, h) = ((hi.0 - lo.0) + 2.0 * margin, (hi.1 - lo.1) + 2.0 * margin);
    let (cols, rows) = (f64::from(cols.max(1)), f64::from(rows.max(1)));
    // Metres per cell width, so that both axes have the same scale.
    let per_col = (w / cols).max(h / (rows * CELL_ASPECT)).max(4.0 * l / cols);
    let (cx, cy) = (0.5 * (lo.0 + hi.0), 0.5 * (lo.1 + hi.1));
    let (hw, hh) = (0.5 * per_col * cols, 0.5 * per_col * rows * CELL_ASPECT);
    TrackData {
        x: [cx - hw, cx + hw],
        y: [cy - hh, cy + hh],
        trail: thin(&trail, 0.25 * per_col),
        pinned_trail: thin(&pinned_trail, 0.25 * per_col),
        measured_trail: thin(&measured_trail, 0.25 * per_col),
        disagree: disagree.into_iter().map(|(n, pts)| (n, thin(&pts, 0.25 * per_col))).collect(),
        outlines,
        marks,
        geometry,
        metres_per_cell: per_col,
    }
}

/// Leaves out points closer than `min_step` to the last kept one (the last point stays).
pub fn thin(points: &[P], min_step: f64) -> Vec<P> {
    let mut out: Vec<P> = Vec::with_capacity(points.len().min(4096));
    for &p in points {
        match out.last() {
            Some(&q) if ((p.0 - q.0).powi(2) + (p.1 - q.1).powi(2)).sqrt() < min_step => {}
            _ => out.push(p),
        }
    }
    if let (Some(&last), Some(&kept)) = (points.last(), out.last())
        && last != kept
    {
        out.push(last);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn outline_points_the_bow_along_the_heading() {
        let o = outline(100.0, 50.0, std::f64::consts::FRAC_PI_2, 200.0, 30.0);
        // Heading east: the bow is 100 m east of midship, drawn downward.
        assert!((o[2].0 - 100.0).abs() < 1e-9 && (o[2].1 + 150.0).abs() < 1e-9, "{:?}", o[2]);
        assert_eq!(o.first(), o.last());
    }

    #[test]
    fn labels() {
        assert_eq!(short_label("execute 12"), "12");
        assert_eq!(short_label("execute"), "E");
        assert_eq!(short_label("executes"), "executes");
        assert_eq!(short_label("pullout"), "pullout");
        assert_eq!(short_label("rudder back to midship"), "rudder");
    }

    #[test]
    fn thinning_keeps_ends() {
        let pts: Vec<P> = (0..100).map(|i| (i as f64 * 0.1, 0.0)).collect();
        let t = thin(&pts, 1.0);
        assert_eq!(t.first(), Some(&(0.0, 0.0)));
        assert_eq!(t.last(), pts.last());
        assert!(t.len() <= 12);
    }

    /// Two labels on the same cells: the second moves a row up; a third on the same spot a row
    /// down; a fourth finds no room and is not printed. A label clear of the others stays.
    #[test]
    fn labels_never_overwrite_each_other() {
        // 81 × 25 cells over 80 × 24 units: one unit per cell.
        let (x, y) = ([0.0, 80.0], [0.0, 24.0]);
        let at = (10.5, 12.5);
        let labels =
            [(at, "starboard"), ((12.5, 12.5), "pullout"), (at, "third"), (at, "fourth"), ((60.5, 3.5), "far")];
        let placed = place_labels(&[], &labels, x, y, 81, 25);
        assert_eq!(placed[0], Some(at));
        assert_eq!(placed[1], Some((12.5, 13.5)));
        assert_eq!(placed[2], Some((10.5, 11.5)));
        assert_eq!(placed[3], None);
        assert_eq!(placed[4], Some((60.5, 3.5)));
        // A fixed label (the turn's "TD") is never moved; a mark on it moves.
        let placed = place_labels(&[(at, "TD")], &[(at, "pullout")], x, y, 81, 25);
        assert_eq!(placed[0], Some((10.5, 13.5)));
    }
}
