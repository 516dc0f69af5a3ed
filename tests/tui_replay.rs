//! The workbench's replay of measured data (issue 5): load a measured file, replay it, and see
//! measured and simulated traces overlaid on the track and every chart, with the disagreement
//! windows marked. Driven headless (`tui::headless`) like `tests/tui.rs`; the numbers are
//! checked against `helmsman compare`'s own functions, so the workbench shows what the CLI
//! reports.

use helmsman::cli::STANDARD_SHIPS;
use helmsman::data::compare::compare;
use helmsman::data::{Format, ShipLimits, import};
use helmsman::model::Ship;
use helmsman::tui::app::{App, AppConfig, Event, HelmMode, Overlay};
use helmsman::tui::catalog::Catalog;
use helmsman::tui::headless::{Input, drive};
use helmsman::tui::sim_thread::{MeasuredSource, RunError};
use helmsman::tui::{TuiArgs, configure, ui};
use ratatui::Terminal;
use ratatui::backend::TestBackend;
use ratatui::style::{Color, Modifier};
use std::path::{Path, PathBuf};

fn crate_dir() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// A MARIN free-running record (DATA.md §3); CI copies `shared/` beside the crate.
fn marin(name: &str) -> PathBuf {
    let p = crate_dir().join("../shared/data/kvlcc2-marin").join(name);
    assert!(p.is_file(), "{} is missing: the MARIN data must be in ../shared/data/kvlcc2-marin", p.display());
    p
}

fn zz10() -> PathBuf {
    marin("MARIN_FREE_KVLCC2_zz_10_m.dat")
}

fn ship_named(file: &str) -> Ship {
    let (n, text) = STANDARD_SHIPS.iter().find(|(n, _)| *n == file).expect("built-in ship");
    Ship::from_toml(n, text, &[]).expect("ship")
}

/// The workbench as `helmsman tui --measured FILE` starts it (the built-in MARIN ship).
fn replay_app(file: PathBuf) -> App {
    let args = TuiArgs { measured: Some(file), ..TuiArgs::default() };
    let (catalog, cfg) = configure(&args, Path::new("/nonexistent")).expect("configure");
    App::new(catalog, cfg)
}

fn run(app: &mut App, inputs: Vec<Input>) {
    drive(app, inputs).unwrap_or_else(|e| panic!("{e}"));
}

/// Runs the replay to its end, as fast as possible.
fn finish(app: &mut App) {
    run(app, vec![Input::keys("4"), Input::Idle]);
    assert!(app.run.as_ref().is_some_and(|r| r.ended), "the replay ended");
}

fn terminal(app: &App, w: u16, h: u16) -> Terminal<TestBackend> {
    let mut a = app.clone();
    a.update(Event::Resize(w, h));
    let mut t = Terminal::new(TestBackend::new(w, h)).expect("test terminal");
    t.draw(|f| ui::render(&a, f)).expect("draw");
    t
}

#[test]
fn measured_file_on_the_command_line_starts_a_replay_with_the_marin_ship() {
    let app = replay_app(zz10());
    assert_eq!(app.helm, HelmMode::Replay);
    let m = app.measured.as_ref().expect("a measured file");
    assert_eq!(m.format, "marin", "detected from the first line");
    assert_eq!(app.catalog.ships[app.ship].source.name(), "kvlcc2_marin.toml");
    // --ship wins over the MARIN default.
    let args = TuiArgs { measured: Some(zz10()), ship: Some("kvlcc2_model".into()), ..TuiArgs::default() };
    let (c, cfg) = configure(&args, Path::new("/nonexistent")).unwrap();
    assert_eq!(c.ships[cfg.ship].source.name(), "kvlcc2_model.toml");
    let bad = TuiArgs { measured: Some("no/such/file.csv".into()), ..TuiArgs::default() };
    let e = configure(&bad, Path::new("/nonexistent")).unwrap_err().to_string();
    assert!(e.contains("no/such/file.csv") && e.contains("no such measured file"), "{e}");
}

/// The replay on screen is `helmsman compare`'s replay, sample for sample, and the comparison
/// the workbench shows is the CLI's.
#[test]
fn the_replay_is_the_compare_commands_replay() {
    let mut app = replay_app(zz10());
    finish(&mut app);
    let ship = ship_named("kvlcc2_marin.toml");
    let m = import(&zz10(), &Format::marin(), &ShipLimits::of(&ship)).unwrap();
    let cli = compare(&ship, &m).unwrap();

    let run = app.run.as_ref().unwrap();
    let (a, b) = (&run.record.samples, &cli.simulated_record.samples);
    assert_eq!(a.len(), b.len());
    for (x, y) in a.iter().zip(b) {
        assert_eq!((x.t, x.x, x.y, x.psi, x.phi, x.delta, x.n), (y.t, y.x, y.y, y.psi, y.phi, y.delta, y.n));
    }
    let replay = app.replay.as_ref().expect("the replay's measurement");
    assert_eq!(replay.measured.samples.len(), cli.measured_record.samples.len());
    let shown = replay.comparison.as_ref().expect("compared once ended");
    for (s, c) in shown.channels.iter().zip(&cli.channels) {
        assert_eq!((s.channel, s.rms, s.bias), (c.channel, c.rms, c.bias));
    }
    let windows = |c: &helmsman::data::compare::Comparison| -> Vec<(f64, f64)> {
        c.windows.iter().map(|w| (w.t_start_s, w.t_end_s)).collect()
    };
    assert!(!cli.windows.is_empty());
    assert_eq!(windows(shown), windows(&cli));
    assert_eq!(replay.windows(), windows(&cli));

    // The measures side by side: the measurement's own (DATA.md §3: 9.33° and 15.17°, within
    // the 0.1° the MARIN files' rounding allows) beside the simulation's.
    let z = replay.measures.zigzag.as_ref().expect("a zig-zag in the measurement");
    assert!((z.overshoots_deg[0] - 9.33).abs() < 0.1 && (z.overshoots_deg[1] - 15.17).abs() < 0.1, "{z:?}");
    let sim = run.measures.zigzag.as_ref().expect("a zig-zag in the replay");
    // The baseline MMG set under-predicts the second overshoot by 3–9° (issue 5).
    let gap = sim.overshoots_deg[1] - z.overshoots_deg[1];
    assert!((-9.0..=-3.0).contains(&gap), "second overshoot sim − measured {gap}");
}

#[test]
fn measured_traces_and_disagreement_windows_are_drawn_on_track_and_charts() {
    let mut app = replay_app(zz10());
    finish(&mut app);
    let t = terminal(&app, 160, 48);
    let buf = t.backend().buffer();
    let text = t.backend().to_string();
    if std::env::var_os("SHOW").is_some() {
        println!("{text}");
    }
    for want in ["replay of MARIN_FREE_KVLCC2_zz_10_m.dat", "meas. Δψ", "meas. roll", "meas. U", "meas. drift"] {
        assert!(text.contains(want), "{want} missing:\n{text}");
    }
    for want in ["Sim − measured", "Disagree most", "#1 ", "Measures (measured)"] {
        assert!(text.contains(want), "{want} missing in the side panel:\n{text}");
    }
    let cells: Vec<_> = buf.content().iter().collect();
    let measured_dots = cells.iter().filter(|c| c.fg == Color::LightRed && c.symbol() != " ").count();
    assert!(measured_dots > 50, "the measured traces are drawn ({measured_dots} cells)");
    let shaded = cells.iter().filter(|c| c.bg == Color::DarkGray).count();
    assert!(shaded > 100, "the disagreement windows are shaded ({shaded} cells)");
    assert!(cells.iter().any(|c| c.fg == Color::Red && c.symbol() != " "), "the windows are marked on the track");

    // Without colour the bands are reversed cells, and nothing has a colour.
    let mut mono = app.clone();
    mono.theme = helmsman::tui::theme::Theme::monochrome();
    let t = terminal(&mono, 160, 48);
    let cells = t.backend().buffer().content();
    assert!(cells.iter().all(|c| c.fg == Color::Reset && c.bg == Color::Reset));
    assert!(cells.iter().filter(|c| c.modifier.contains(Modifier::REVERSED)).count() > 100);
}

#[test]
fn bands_lie_over_the_windows_time_span() {
    let mut app = replay_app(zz10());
    finish(&mut app);
    // The small layout's heading chart, alone under the track: the shaded columns, as a
    // fraction of the time axis, cover the windows' spans.
    let t = terminal(&app, 100, 30);
    let buf = t.backend().buffer();
    let area = buf.area;
    let rows: Vec<u16> =
        (0..area.height).filter(|&y| (0..area.width).any(|x| buf[(x, y)].bg == Color::DarkGray)).collect();
    assert!(!rows.is_empty(), "shaded");
    let y = rows[rows.len() / 2];
    let shaded: Vec<u16> = (0..area.width).filter(|&x| buf[(x, y)].bg == Color::DarkGray).collect();
    // The plot: right of the y axis' corner `└`, as far as the x axis `─` runs.
    let (left, axis_row) = (1..area.width)
        .flat_map(|x| (0..area.height).map(move |y| (x, y)))
        .find(|&(x, y)| {
            buf[(x, y)].symbol() == "└" && buf[(x - 1, y)].symbol() != "│" && buf[(x - 1, y)].symbol() != "─"
        })
        .expect("the chart's axes");
    let right = (left + 1..area.width).take_while(|&x| buf[(x, axis_row)].symbol() == "─").last().unwrap();
    let replay = app.replay.as_ref().unwrap();
    let t_end =
        app.run.as_ref().unwrap().record.samples.last().unwrap().t.max(replay.measured.samples.last().unwrap().t);
    let axis_hi = helmsman::tui::charts::nice_axis(0.0, t_end, 1.0, true, " s").hi;
    let col_t = |x: u16| f64::from(x - left - 1) / f64::from(right - left - 1) * axis_hi;
    // Every shaded column lies in a window (to a column's width), and every window is shaded.
    let column_s = axis_hi / f64::from(right - left - 1);
    let windows = replay.windows();
    for &x in &shaded {
        assert!(x > left && x <= right, "column {x} outside the plot {left}..={right}");
        let tc = col_t(x);
        assert!(
            windows.iter().any(|w| tc >= w.0 - column_s && tc <= w.1 + column_s),
            "column {x} (t {tc:.0} s) is in no window {windows:?}"
        );
    }
    let covered = windows.iter().all(|w| shaded.iter().any(|&x| (w.0 - column_s..=w.1 + column_s).contains(&col_t(x))));
    assert!(covered, "each window {windows:?} has shaded columns: {shaded:?}");
}

#[test]
fn pick_measured_data_with_d_and_back_to_the_script() {
    let mut catalog = Catalog::embedded();
    let mut app = App::new(catalog.clone(), AppConfig::default_for(&catalog));
    run(&mut app, vec![Input::keys("d"), Input::Stop]);
    assert!(app.status.as_deref().unwrap_or("").contains("no measured files"), "{:?}", app.status);
    assert_eq!(app.overlay, Overlay::None);

    catalog.measured.push(zz10());
    let mut cfg = AppConfig::default_for(&catalog);
    cfg.ship = catalog.embedded_ship("kvlcc2_marin.toml").unwrap();
    let mut app = App::new(catalog, cfg);
    run(&mut app, vec![Input::keys("d"), Input::Stop]);
    assert_eq!(app.overlay, Overlay::Measured { selected: 0 });
    let text = terminal(&app, 120, 36).backend().to_string();
    assert!(text.contains("Measured data to replay") && text.contains("MARIN_FREE_KVLCC2_zz_10_m.dat"), "{text}");
    run(&mut app, vec![Input::keys("enter 4"), Input::Idle]);
    assert_eq!(app.helm, HelmMode::Replay);
    assert!(app.replay.as_ref().is_some_and(|r| r.comparison.is_some()));
    // A pinned replay is labelled as such.
    run(&mut app, vec![Input::keys("x"), Input::Stop]);
    assert!(app.pinned.as_ref().unwrap().label.contains("replay of"), "{:?}", app.pinned.as_ref().unwrap().label);
    // Picking a script leaves the replay.
    run(&mut app, vec![Input::keys("o enter"), started(), Input::Stop]);
    assert_eq!(app.helm, HelmMode::Script);
    assert!(app.replay.is_none());
}

fn started() -> Input {
    Input::until(|a| a.run.is_some())
}

#[test]
fn a_bad_measured_file_is_an_error_view_not_a_crash() {
    let bad = crate_dir().join("tests/bad_measured/time_not_increasing.csv");
    let catalog = Catalog::embedded();
    let mut cfg = AppConfig::default_for(&catalog);
    cfg.measured = Some(MeasuredSource::detect(bad));
    let mut app = App::new(catalog, cfg);
    run(&mut app, vec![Input::Idle]);
    match &app.failure {
        Some(RunError::Measured(m)) => assert!(m.contains("time_not_increasing.csv"), "{m}"),
        other => panic!("expected a measured-data error, got {other:?}"),
    }
    let text = terminal(&app, 120, 36).backend().to_string();
    assert!(text.contains("Measured data error"), "{text}");
}

/// The full-scale MARIN record with the 7 m model's ship: the scale mix-up is named in the error
/// view, with what to do about it, and the workbench keeps running.
#[test]
fn a_record_at_another_scale_is_an_error_view_naming_the_scale() {
    let catalog = Catalog::embedded();
    let mut cfg = AppConfig::default_for(&catalog);
    cfg.ship = catalog.embedded_ship("kvlcc2_model.toml").expect("built-in model-scale KVLCC2");
    cfg.measured = Some(MeasuredSource::detect(zz10()));
    let mut app = App::new(catalog, cfg);
    run(&mut app, vec![Input::Idle]);
    match &app.failure {
        Some(RunError::Measured(m)) => assert!(m.contains("full scale") && m.contains("45.714"), "{m}"),
        other => panic!("expected a measured-data error, got {other:?}"),
    }
    assert!(!app.quit);
    let text = terminal(&app, 120, 36).backend().to_string();
    assert!(text.contains("Measured data error") && text.contains("pick a ship that matches the record"), "{text}");
}

#[test]
fn saving_a_replay_writes_the_overlay_into_the_svg() {
    let mut app = replay_app(zz10());
    finish(&mut app);
    let dir = std::env::temp_dir().join(format!("helmsman-replay-save-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let written = helmsman::tui::save(&app, &dir).expect("saved");
    let names: Vec<String> = written.iter().map(|p| p.file_name().unwrap().to_string_lossy().into_owned()).collect();
    assert_eq!(
        names,
        [
            "kvlcc2_marin_replay_MARIN_FREE_KVLCC2_zz_10_m_001.csv",
            "kvlcc2_marin_replay_MARIN_FREE_KVLCC2_zz_10_m_001.svg"
        ]
    );
    let svg = std::fs::read_to_string(&written[1]).unwrap();
    assert!(svg.contains("replay of") && svg.contains("red: measured"), "the SVG's title says what is drawn");
    // The measured lines' colour, and one shaded band per window in each of the four charts.
    assert!(svg.contains("#E65050"), "measured lines drawn");
    let windows = app.replay.as_ref().unwrap().windows().len();
    assert!(svg.matches("opacity=\"0.12\" fill=\"#B40000\"").count() >= 4 * windows, "bands shaded");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Reviewed: the measured (light red) lines under the simulated ones, the side panel's
/// measures with the measurement's in brackets, the RMS table and the windows, `#n` on the
/// track where each window starts.
#[test]
fn replay_screens() {
    let mut app = replay_app(zz10());
    finish(&mut app);
    // The status line names the file by its full path: left out of the snapshot.
    app.status = None;
    for (w, h) in [(80, 24), (160, 48)] {
        let text = terminal(&app, w, h).backend().to_string();
        insta::with_settings!({ snapshot_path => "../snapshots", prepend_module_to_snapshot => false, omit_expression => true }, {
            insta::assert_snapshot!(format!("tui__replay_zz10_{w}x{h}"), text);
        });
    }
}
