//! Render cost of one workbench frame on ratatui's `TestBackend` (issue 4): the default zig-zag
//! finished (the most there is to draw: full charts, track, measures), at 160×48 and 80×24, with
//! and without a pinned run. The view redraws at most 20 times a second, so a frame well under
//! a millisecond keeps the workbench's CPU use small even while it plays.

use criterion::{Criterion, criterion_group, criterion_main};
use helmsman::tui::app::{App, AppConfig, Event};
use helmsman::tui::catalog::Catalog;
use helmsman::tui::headless::{Input, drive};
use helmsman::tui::ui;
use ratatui::Terminal;
use ratatui::backend::TestBackend;
use std::hint::black_box;

fn finished_app() -> App {
    let catalog = Catalog::embedded();
    let mut app = App::new(catalog.clone(), AppConfig::default_for(&catalog));
    drive(&mut app, vec![Input::keys("4"), Input::Idle]).expect("a finished run");
    app
}

fn bench(c: &mut Criterion) {
    let app = finished_app();
    let mut pinned = app.clone();
    // Pin the finished run and run a 15° zig-zag over it.
    drive(&mut pinned, vec![Input::keys("x p enter C-u 1 5 enter 4"), Input::Idle]).expect("a pinned comparison");

    for (name, a) in [("zigzag", &app), ("zigzag_pinned", &pinned)] {
        for (w, h) in [(160u16, 48u16), (80, 24)] {
            let mut a = a.clone();
            a.update(Event::Resize(w, h));
            let mut term = Terminal::new(TestBackend::new(w, h)).expect("terminal");
            c.bench_function(&format!("render_{name}_{w}x{h}"), |b| {
                b.iter(|| {
                    term.draw(|f| ui::render(black_box(&a), f)).expect("draw");
                })
            });
        }
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
