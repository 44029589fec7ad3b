//! One undo for every edit: an edit made by `hedgehog station` in another
//! process while the window is open shows in its status bar within a
//! second, and *Undo* there takes it back; undo then redo gives back the
//! same station log (its stations, its legs, each shot's station); each is
//! an edit of its own, in the trip's history, and Ctrl+Z undoes too.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

mod big_cave_support;

use big_cave_support::big_cave;
use egui_kittest::Harness;
use egui_kittest::kittest::{NodeT, Queryable};
use hedgehog::live::{LiveApp, LiveConfig};

fn temp_db(name: &str) -> PathBuf {
    let dir =
        std::env::temp_dir().join(format!("hedgehog-live-undo-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir.join("log.sqlite")
}

fn step_until(h: &mut Harness<'_, LiveApp>, what: &str, done: impl Fn(&LiveApp) -> bool) {
    let end = Instant::now() + Duration::from_secs(60);
    while !done(h.state()) {
        assert!(
            Instant::now() < end,
            "timed out waiting for {what}; last message {:?}",
            h.state().message
        );
        std::thread::sleep(Duration::from_millis(10));
        h.step();
    }
    h.step();
}

/// The station log as a caver would compare it: every station's name,
/// every shot's stations (its legs), deleted mark and scan run, each
/// trip's current and next station, the fixes.
/// A shot's row, its stations, deleted mark and scan run.
type ShotStations = (i64, Option<i64>, Option<i64>, bool, Option<i64>);

#[derive(Debug, PartialEq)]
struct Log {
    stations: Vec<(i64, String)>,
    shots: Vec<ShotStations>,
    trips: Vec<(i64, Option<i64>, Option<String>)>,
    fixes: Vec<(i64, f64, f64, f64)>,
}

fn log(db: &Path) -> Log {
    let c = rusqlite::Connection::open(db).unwrap();
    let rows = |sql: &str| -> Vec<Vec<rusqlite::types::Value>> {
        let mut st = c.prepare(sql).unwrap();
        let n = st.column_count();
        st.query_map([], |r| (0..n).map(|k| r.get(k)).collect())
            .unwrap()
            .collect::<Result<_, _>>()
            .unwrap()
    };
    use rusqlite::types::Value::*;
    let int = |v: &rusqlite::types::Value| match v {
        Integer(i) => Some(*i),
        _ => None,
    };
    let real = |v: &rusqlite::types::Value| match v {
        Real(x) => *x,
        Integer(i) => *i as f64,
        _ => f64::NAN,
    };
    let text = |v: &rusqlite::types::Value| match v {
        Text(s) => Some(s.clone()),
        _ => None,
    };
    Log {
        stations: rows("SELECT id, name FROM stations ORDER BY id")
            .iter()
            .map(|r| (int(&r[0]).unwrap(), text(&r[1]).unwrap()))
            .collect(),
        shots: rows(
            "SELECT id, from_station, to_station, deleted, scan_run FROM shots ORDER BY id",
        )
        .iter()
        .map(|r| {
            (
                int(&r[0]).unwrap(),
                int(&r[1]),
                int(&r[2]),
                int(&r[3]) == Some(1),
                int(&r[4]),
            )
        })
        .collect(),
        trips: rows(
            "SELECT trip_id, current_station, next_station FROM trip_state ORDER BY trip_id",
        )
        .iter()
        .map(|r| (int(&r[0]).unwrap(), int(&r[1]), text(&r[2])))
        .collect(),
        fixes: rows("SELECT station_id, east_m, north_m, up_m FROM fixes ORDER BY station_id")
            .iter()
            .map(|r| (int(&r[0]).unwrap(), real(&r[1]), real(&r[2]), real(&r[3])))
            .collect(),
    }
}

fn last_kind(a: &LiveApp) -> Option<String> {
    a.scene.edits.last().map(|r| r.kind.clone())
}

fn text_of(node: &egui_kittest::Node<'_>) -> String {
    let n = node.accesskit_node();
    n.label().or_else(|| n.value()).unwrap_or_default()
}

#[test]
fn an_edit_from_another_process_shows_at_once_and_undo_then_redo_gives_the_same_log() {
    let db = temp_db("cross");
    big_cave(&db, 450);
    let mut h = Harness::builder()
        .with_size(egui::vec2(1400.0, 900.0))
        .build_ui_state(
            |ui, app: &mut LiveApp| app.ui(ui),
            LiveApp::new(LiveConfig::new(db.clone())),
        );
    step_until(&mut h, "the cave", |a| {
        a.scene.current_station.as_deref() == Some("T2") && a.scene.stations.len() >= 452
    });
    let before = log(&db);
    // Another process joins T1 into Pf449: every shot of T1 goes there.
    let out = Command::new(env!("CARGO_BIN_EXE_hedgehog"))
        .args([
            "station",
            "--db",
            db.to_str().unwrap(),
            "--join",
            "T1",
            "--into",
            "Pf449",
        ])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let t0 = Instant::now();
    step_until(&mut h, "the join in the status bar", |a| {
        last_kind(a).as_deref() == Some("join_stations")
    });
    let took = t0.elapsed();
    assert!(
        took < Duration::from_secs(1),
        "the edit showed after {took:?}"
    );
    let said = text_of(&h.get_by_label_contains("last edit: "));
    assert!(
        said.contains("last edit: station T1 joined into Pf449"),
        "{said}"
    );
    let joined = log(&db);
    assert_ne!(joined, before, "the join moved shots");
    // Undo (the status bar's) takes it back: the log as it was.
    h.get_by_label("Undo").click();
    step_until(&mut h, "the undo", |a| {
        last_kind(a).as_deref() == Some("undo")
    });
    assert_eq!(log(&db), before, "undone");
    assert!(
        text_of(&h.get_by_label_contains("last edit: "))
            .contains("undo: station T1 joined into Pf449")
    );
    // Redo: the same log as the join made.
    h.get_by_label("Redo").click();
    step_until(&mut h, "the redo", |a| {
        last_kind(a).as_deref() == Some("redo")
    });
    assert_eq!(log(&db), joined, "redone");
    // Ctrl+Z: undone again, by an edit of its own.
    h.key_press_modifiers(egui::Modifiers::COMMAND, egui::Key::Z);
    step_until(&mut h, "Ctrl+Z", |a| {
        last_kind(a).as_deref() == Some("undo") && a.scene.edits.rows.len() >= 4
    });
    assert_eq!(log(&db), before, "undone by Ctrl+Z");
    let kinds: Vec<String> = h.state().scene.edits.rows[..4]
        .iter()
        .map(|r| r.kind.clone())
        .collect();
    assert_eq!(kinds, ["undo", "redo", "undo", "join_stations"]);
    // The history lists them, newest first.
    h.get_by_label("History…").click();
    for _ in 0..3 {
        h.step();
    }
    let rows: Vec<String> = h
        .query_all_by_label_contains(" · edit ")
        .map(|n| text_of(&n))
        .collect();
    assert!(rows.len() >= 4, "{rows:?}");
    assert!(
        rows[0].contains("undo: station T1 joined into Pf449"),
        "{rows:?}"
    );
    assert!(
        rows[3].contains("station T1 joined into Pf449 (undone)"),
        "{rows:?}"
    );
}

#[test]
fn the_window_undoes_its_own_edit_and_leg_detections_alike() {
    let db = temp_db("own");
    let (_, today) = big_cave(&db, 450);
    let mut h = Harness::builder()
        .with_size(egui::vec2(1400.0, 900.0))
        .build_ui_state(
            |ui, app: &mut LiveApp| app.ui(ui),
            LiveApp::new(LiveConfig::new(db.clone())),
        );
    step_until(&mut h, "the cave", |a| {
        a.scene.current_station.as_deref() == Some("T2")
    });
    // A leg detection's edit (a leg made of a shot), as the placement
    // stage stores it: the newest edit, and Undo takes it back.
    let before = log(&db);
    {
        use hedgehog::store::edit::Edit;
        let mut s = hedgehog::store::Store::open(&db).unwrap();
        let shots = s.all_shots().unwrap();
        let last = shots.iter().rfind(|r| r.trip == today).unwrap().id;
        let (t2, pf7) = (
            s.find_station("T2").unwrap().unwrap(),
            s.find_station("Pf7").unwrap().unwrap(),
        );
        s.edit(&Edit::MakeLeg {
            trip: today,
            shots: vec![last],
            from: pf7,
            to: t2,
            current: t2,
        })
        .unwrap();
    }
    step_until(&mut h, "the leg", |a| {
        last_kind(a).as_deref() == Some("make_leg")
    });
    assert!(
        text_of(&h.get_by_label_contains("last edit: ")).contains("leg detection: leg Pf7 to T2")
    );
    h.get_by_label("Undo").click();
    step_until(&mut h, "its undo", |a| {
        last_kind(a).as_deref() == Some("undo")
    });
    assert_eq!(log(&db), before);
}
