//! The live view on a big cave (900 stations), driven through
//! egui_kittest with the real model worker: *Stand at…* finds a station by
//! a typed name and lists the nearest ones first, with their distances;
//! choosing one is the same edit as `hedgehog station --current`.

use std::path::PathBuf;
use std::process::Command;
use std::time::{Duration, Instant};

mod big_cave_support;

use big_cave_support::big_cave;
use egui_kittest::Harness;
use egui_kittest::kittest::{NodeT, Queryable};
use hedgehog::live::{LiveApp, LiveConfig};
use hedgehog::store::Store;

fn temp_db(name: &str) -> PathBuf {
    let dir =
        std::env::temp_dir().join(format!("hedgehog-live-find-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir.join("log.sqlite")
}

fn harness(app: LiveApp) -> Harness<'static, LiveApp> {
    Harness::builder()
        .with_size(egui::vec2(1400.0, 900.0))
        .build_ui_state(|ui, app: &mut LiveApp| app.ui(ui), app)
}

fn step_until(h: &mut Harness<'_, LiveApp>, what: &str, done: impl Fn(&LiveApp) -> bool) {
    let end = Instant::now() + Duration::from_secs(60);
    while !done(h.state()) {
        assert!(
            Instant::now() < end,
            "timed out waiting for {what}; last message {:?}",
            h.state().message
        );
        std::thread::sleep(Duration::from_millis(20));
        h.step();
    }
    h.step();
}

fn text_of(node: &egui_kittest::Node<'_>) -> String {
    let n = node.accesskit_node();
    n.label().or_else(|| n.value()).unwrap_or_default()
}

/// The newest edit row: kind, target, after.
fn last_edit(db: &std::path::Path) -> (String, i64, String) {
    let c = rusqlite::Connection::open(db).unwrap();
    c.query_row(
        "SELECT kind, target, after FROM edits ORDER BY id DESC LIMIT 1",
        [],
        |r| Ok((r.get(0)?, r.get(1)?, r.get(2)?)),
    )
    .unwrap()
}

#[test]
fn stand_at_finds_a_typed_station_in_a_long_list_and_lists_the_nearest_first() {
    let db = temp_db("stand-at");
    let (_, today) = big_cave(&db, 900);
    // Where the whole network places each station (the survey model, not
    // the finder): the nearest to T2, where the caver stands.
    let positions = {
        let mut store = Store::open_read_only(&db).unwrap();
        hedgehog::cave::snapshot(&mut store, Some(today))
            .unwrap()
            .coordinates
            .positions
    };
    let t2 = positions["T2"];
    let mut by_distance: Vec<(f64, String)> = positions
        .iter()
        .filter(|(n, _)| n.as_str() != "T2")
        .map(|(n, p)| {
            let d =
                ((p[0] - t2[0]).powi(2) + (p[1] - t2[1]).powi(2) + (p[2] - t2[2]).powi(2)).sqrt();
            (d, n.clone())
        })
        .collect();
    by_distance.sort_by(|a, b| a.0.total_cmp(&b.0));
    assert!(positions.len() >= 902);

    let mut h = harness(LiveApp::new(LiveConfig::new(db.clone())));
    step_until(&mut h, "the big cave", |a| {
        a.scene.stations.len() >= 902 && a.scene.current_station.as_deref() == Some("T2")
    });
    h.get_by_label("Stand at…").click();
    for _ in 0..3 {
        h.step();
    }
    // Nothing typed: the first rows are the stations nearest T2, each with
    // its distance.
    let rows: Vec<String> = h
        .query_all_by_label_contains("Stand at ")
        .map(|n| text_of(&n))
        .filter(|t| t != "Stand at…")
        .collect();
    assert!(rows.len() >= 8, "{rows:?}");
    for (k, (d, name)) in by_distance.iter().take(5).enumerate() {
        assert_eq!(
            rows[k],
            format!("Stand at {name} · {d:.1} m"),
            "row {k}: {rows:?}"
        );
    }
    // Typing `pf7` offers Pf7 first (out of 900 Pf stations).
    h.get_by_label("Find station").type_text("pf7");
    for _ in 0..3 {
        h.step();
    }
    let rows: Vec<String> = h
        .query_all_by_label_contains("Stand at ")
        .map(|n| text_of(&n))
        .filter(|t| t != "Stand at…")
        .collect();
    assert!(rows[0].starts_with("Stand at Pf7 · "), "{rows:?}");
    assert!(
        rows.iter().all(|r| r.to_lowercase().contains("pf7")),
        "only names holding pf7: {rows:?}"
    );
    assert!(!rows.iter().any(|r| r.contains("new station")), "{rows:?}");
    h.get_by_label_contains("Stand at Pf7 · ").click();
    step_until(&mut h, "Pf7 current", |a| {
        a.scene.current_station.as_deref() == Some("Pf7")
    });
    // The stored row: the trip's current station is the cave's Pf7 (no
    // new station), by the edit `hedgehog station --current` makes.
    let pf7 = {
        let mut store = Store::open(&db).unwrap();
        let id = store.find_station("Pf7").unwrap().unwrap();
        assert_eq!(store.current_station(today).unwrap(), Some(id));
        assert_eq!(store.cave_station_names().unwrap().len(), 902);
        id
    };
    let window = last_edit(&db);
    assert_eq!(
        window,
        ("current_station".into(), today.0, pf7.0.to_string())
    );
    let out = Command::new(env!("CARGO_BIN_EXE_hedgehog"))
        .args(["station", "--db", db.to_str().unwrap(), "--current", "Pf7"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(
        last_edit(&db),
        window,
        "the same edit as the command line's"
    );
}

#[test]
fn a_name_the_cave_lacks_is_offered_as_new_and_said_so() {
    let db = temp_db("stand-at-new");
    let (_, today) = big_cave(&db, 900);
    let mut h = harness(LiveApp::new(LiveConfig::new(db.clone())));
    step_until(&mut h, "the big cave", |a| a.scene.stations.len() >= 902);
    h.get_by_label("Stand at…").click();
    for _ in 0..3 {
        h.step();
    }
    h.get_by_label("Find station").type_text("Pf7x");
    for _ in 0..3 {
        h.step();
    }
    h.get_by_label("Stand at Pf7x · new station").click();
    step_until(&mut h, "Pf7x current", |a| {
        a.scene.current_station.as_deref() == Some("Pf7x")
    });
    let mut store = Store::open(&db).unwrap();
    let id = store.find_station("Pf7x").unwrap().unwrap();
    assert_eq!(store.current_station(today).unwrap(), Some(id));
}

/// The station bar's controls at a window size, with a station other than
/// the current one in view (the widest bar: *Stand at* it shows too).
fn station_bar(size: (f32, f32)) -> Vec<(String, egui::Rect)> {
    let db = temp_db(&format!("bar-{}x{}", size.0, size.1));
    big_cave(&db, 900);
    let app = LiveApp::new(LiveConfig::new(db));
    let zoom = app.state.zoom;
    let mut h = Harness::builder()
        .with_size(egui::vec2(size.0 / zoom, size.1 / zoom))
        .build_ui_state(|ui, app: &mut LiveApp| app.ui(ui), app);
    step_until(&mut h, "the big cave", |a| {
        a.scene.current_station.as_deref() == Some("T2")
    });
    h.state_mut().state.selected = Some("Pf448".into());
    for _ in 0..4 {
        h.step();
    }
    let window = h.ctx.content_rect();
    let labels = [
        "Trip",
        "At station T2",
        "Next station",
        "New station",
        "Name next leg",
        "Stand at…",
        "Stand at Pf448",
        "Station Pf448…",
    ];
    labels
        .iter()
        .map(|l| {
            let r = h.get_by_label(l).rect();
            assert!(
                window.expand(0.5).contains_rect(r),
                "{size:?}: {l:?} at {r:?} outside the window {window:?}"
            );
            (l.to_string(), r)
        })
        .collect()
}

#[test]
fn the_station_bar_is_one_row_at_1280_px_and_wraps_in_whole_groups_in_portrait() {
    for size in [(1280.0, 800.0), (1920.0, 1080.0)] {
        let bar = station_bar(size);
        let top = bar
            .iter()
            .map(|(_, r)| r.min.y)
            .fold(f32::INFINITY, f32::min);
        let bottom = bar.iter().map(|(_, r)| r.max.y).fold(0.0, f32::max);
        for (l, r) in &bar {
            assert!(
                r.center().y > top && r.center().y < bottom && r.min.y < top + 12.0,
                "{size:?}: {l:?} at {r:?} is not on the bar's one row ({top}..{bottom})"
            );
        }
    }
    // Portrait: more than one row, each group whole (a label on its
    // field's row, a button beside what it acts on).
    let bar = station_bar((800.0, 1280.0));
    let row = |l: &str| bar.iter().find(|(n, _)| n == l).unwrap().1;
    let same = |a: &str, b: &str| (row(a).center().y - row(b).center().y).abs() < 12.0;
    assert!(!same("Trip", "Station Pf448…"), "800 px wraps: {bar:?}");
    assert!(same("Next station", "New station"), "{bar:?}");
    assert!(same("Stand at…", "Stand at Pf448"), "{bar:?}");
}
