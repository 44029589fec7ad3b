//! CPU time to build one frame of the live view with a Bányász-scale trip
//! loaded (197 stations, about 61,000 splays): the app's `ui()` through a
//! headless egui context, plus tessellation of what it drew. The scene
//! (snapshot, turtle meshes, checks) is built beforehand by the model
//! worker, as in the window; the GL draw calls of the 3D view are not in
//! this figure (there is no GL context here: the view draws its station
//! and leg shapes instead).
//!
//! `cargo bench --bench live_frame`

use std::time::{Duration, Instant};

#[path = "../tests/synthetic_support/mod.rs"]
mod synthetic_support;

use criterion::{Criterion, criterion_group, criterion_main};
use hedgehog::live::{LiveApp, LiveConfig};
use hedgehog::store::{ImportedShot, NewTrip, Store};

fn banyasz_log() -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("hedgehog-bench-live-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let db = dir.join("banyasz.sqlite");
    let cave = distox_sim::synthetic::CaveSpec::banyasz()
        .generate()
        .unwrap();
    let shots: Vec<ImportedShot> = synthetic_support::imported_shots(&cave);
    let mut store = Store::open(&db).unwrap();
    let trip = store
        .create_trip(&NewTrip {
            name: "banyasz".into(),
            ..Default::default()
        })
        .unwrap();
    store.import_shots(trip, "x310", &shots).unwrap();
    db
}

fn input(t: f64) -> egui::RawInput {
    egui::RawInput {
        screen_rect: Some(egui::Rect::from_min_size(
            egui::Pos2::ZERO,
            egui::vec2(1280.0, 800.0),
        )),
        time: Some(t),
        ..Default::default()
    }
}

fn live_frame(c: &mut Criterion) {
    let db = banyasz_log();
    let mut app = LiveApp::new(LiveConfig::new(db));
    let ctx = egui::Context::default();
    let t0 = Instant::now();
    // Let the worker load the trip and finish the checks.
    loop {
        let _ = ctx.run_ui(input(t0.elapsed().as_secs_f64()), |ui| app.ui(ui));
        let s = &app.scene;
        if s.check
            .as_ref()
            .is_some_and(|c| c.last_shot.0 as usize >= s.shot_count)
        {
            break;
        }
        assert!(
            t0.elapsed() < Duration::from_secs(900),
            "no scene after 15 min"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
    let splays: usize = app.scene.stations.iter().map(|s| s.splays).sum();
    let turtles = app.scene.stations.iter().filter(|s| s.turtle).count();
    eprintln!(
        "loaded in {:.1} s: {} stations, {splays} splays, {turtles} turtles, {} findings (check {:.1} s)",
        t0.elapsed().as_secs_f64(),
        app.scene.stations.len(),
        app.scene
            .check
            .as_ref()
            .map_or(0, |c| c.report.findings.len()),
        app.scene
            .check
            .as_ref()
            .map_or(0.0, |c| c.took.as_secs_f64()),
    );
    assert_eq!(app.scene.stations.len(), 197);
    // A station mid-cave in focus: its 310 shots in the table, its
    // findings and neighbours in the warnings.
    app.state.selected = Some(app.scene.stations[100].name.clone());
    app.state.all_findings = false;
    let mut t = t0.elapsed().as_secs_f64();
    c.bench_function("live frame, Bányász-scale trip", |b| {
        b.iter(|| {
            t += 1.0 / 60.0;
            let out = ctx.run_ui(input(t), |ui| app.ui(ui));
            ctx.tessellate(out.shapes, out.pixels_per_point)
        })
    });
    app.state.all_findings = true;
    c.bench_function("live frame, Bányász-scale trip, all findings", |b| {
        b.iter(|| {
            t += 1.0 / 60.0;
            let out = ctx.run_ui(input(t), |ui| app.ui(ui));
            ctx.tessellate(out.shapes, out.pixels_per_point)
        })
    });
}

criterion_group!(benches, live_frame);
criterion_main!(benches);
