//! A split survey (two runs of overlapping turtles joined by one long leg
//! whose ends' turtles do not meet): `hedgehog check --json` lists the
//! split's pieces, and in the live view each station's status line says
//! which piece it is in and names the nearest station across the gap,
//! how far and where to aim; a tap on it frames the two.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use egui_kittest::Harness;
use egui_kittest::kittest::{NodeT, Queryable};
use hedgehog::geometry::turtle::sphere_directions;
use hedgehog::live::{LiveApp, LiveConfig};
use hedgehog::store::{ImportedShot, NewTrip, Store};

const A: [&str; 3] = ["A0", "A1", "A2"];
const B: [&str; 3] = ["B0", "B1", "B2"];

fn temp_db(name: &str) -> PathBuf {
    let dir =
        std::env::temp_dir().join(format!("hedgehog-split-gap-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir.join("log.sqlite")
}

fn shot(from: &str, to: Option<&str>, d: f64, az: f64, inc: f64) -> ImportedShot {
    ImportedShot {
        from: from.into(),
        to: to.map(String::from),
        distance_m: d,
        azimuth_deg: az,
        inclination_deg: inc,
        raw: Vec::new(),
        comment: "split survey".into(),
        deleted: false,
        roll_deg: None,
        abs_g: None,
        abs_m: None,
        dip_deg: None,
    }
}

/// A0 → A1 → A2 east, 2 m each; A2 → B0 20 m east; B0 → B1 → B2, 2 m
/// each: every station a 3 m hedgehog of 60 splays, so the A turtles meet,
/// the B turtles meet, and A2's and B0's do not.
fn split_survey(db: &Path) {
    let mut shots = Vec::new();
    for (k, (from, to)) in [
        ("A0", "A1"),
        ("A1", "A2"),
        ("A2", "B0"),
        ("B0", "B1"),
        ("B1", "B2"),
    ]
    .into_iter()
    .enumerate()
    {
        let d = if k == 2 { 20.0 } else { 2.0 };
        shots.push(shot(from, Some(to), d, 90.0, 0.0));
    }
    for s in A.iter().chain(&B) {
        for v in sphere_directions(60) {
            let az = v.x.atan2(v.y).to_degrees().rem_euclid(360.0);
            let inc = v.z.clamp(-1.0, 1.0).asin().to_degrees();
            shots.push(shot(s, None, 3.0, az, inc));
        }
    }
    let mut store = Store::open(db).unwrap();
    let trip = store
        .create_trip(&NewTrip {
            name: "split".into(),
            ..Default::default()
        })
        .unwrap();
    store.import_shots(trip, "x310", &shots).unwrap();
}

fn sorted(mut v: Vec<Vec<String>>) -> Vec<Vec<String>> {
    for p in &mut v {
        p.sort();
    }
    v.sort();
    v
}

#[test]
fn check_json_lists_the_pieces_of_a_split_beside_its_stations() {
    let db = temp_db("json");
    split_survey(&db);
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_hedgehog"))
        .args(["check", "--db", db.to_str().unwrap(), "--json"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1), "a split is an alarm");
    let text = String::from_utf8(out.stdout).unwrap();
    let split: Vec<serde_json::Value> = text
        .lines()
        .map(|l| serde_json::from_str::<serde_json::Value>(l).unwrap())
        .filter(|v| v["kind"] == "split")
        .collect();
    assert_eq!(split.len(), 1, "{text}");
    let pieces: Vec<Vec<String>> = serde_json::from_value(split[0]["pieces"].clone()).unwrap();
    let want: Vec<Vec<String>> = [A, B].map(|p| p.map(String::from).to_vec()).to_vec();
    assert_eq!(sorted(pieces.clone()), want);
    // The flat list is still there: the pieces' stations.
    let mut flat: Vec<String> = serde_json::from_value(split[0]["stations"].clone()).unwrap();
    flat.sort();
    assert_eq!(
        flat,
        pieces
            .concat()
            .into_iter()
            .collect::<std::collections::BTreeSet<_>>()
            .into_iter()
            .collect::<Vec<_>>()
    );
    // No other finding carries pieces.
    for l in text.lines() {
        let v: serde_json::Value = serde_json::from_str(l).unwrap();
        if v["kind"] != "split" {
            assert!(v.get("pieces").is_none() || v["kind"] == "summary", "{v}");
        }
    }
}

fn step_until(h: &mut Harness<'_, LiveApp>, what: &str, done: impl Fn(&LiveApp) -> bool) {
    let end = Instant::now() + Duration::from_secs(60);
    while !done(h.state()) {
        assert!(Instant::now() < end, "timed out waiting for {what}");
        std::thread::sleep(Duration::from_millis(20));
        h.step();
    }
    h.step();
}

#[test]
fn each_stations_status_line_names_the_piece_across_the_gap_and_its_nearest_station() {
    let db = temp_db("live");
    split_survey(&db);
    let positions = {
        let mut store = Store::open_read_only(&db).unwrap();
        hedgehog::cave::snapshot(&mut store, None)
            .unwrap()
            .coordinates
            .positions
    };
    let app = LiveApp::new(LiveConfig::new(db.clone()));
    let mut h = Harness::builder()
        .with_size(egui::vec2(1600.0, 900.0))
        .build_ui_state(|ui, app: &mut LiveApp| app.ui(ui), app);
    step_until(&mut h, "the check", |a| {
        a.scene
            .check
            .as_ref()
            .is_some_and(|c| c.last_shot.0 as usize >= a.scene.shot_count)
    });
    // The pieces in the order the finding gives them.
    let pieces = h
        .state()
        .scene
        .check
        .as_ref()
        .unwrap()
        .report
        .findings
        .iter()
        .find(|f| f.kind == hedgehog::geometry::checks::FindingKind::Split)
        .expect("a split")
        .pieces
        .clone();
    assert_eq!(pieces.len(), 2);
    for station in A.iter().chain(&B) {
        let (own, other) = if A.contains(station) { (A, B) } else { (B, A) };
        let k = pieces
            .iter()
            .position(|p| p.iter().any(|s| s == station))
            .unwrap();
        assert_eq!(
            sorted(vec![pieces[k].clone()]),
            vec![own.map(String::from).to_vec()]
        );
        // The nearest station across, from the survey's coordinates.
        let at = positions[*station];
        let dist = |s: &str| {
            let q = positions[s];
            ((q[0] - at[0]).powi(2) + (q[1] - at[1]).powi(2) + (q[2] - at[2]).powi(2)).sqrt()
        };
        let across = *other
            .iter()
            .min_by(|a, b| dist(a).total_cmp(&dist(b)))
            .unwrap();
        let aim = if A.contains(station) { "090" } else { "270" };
        let want = format!(
            "ALARM split: piece {} of 2 (3 stations from {}); {:.1} m to {across}, aim {aim}° +0°",
            k + 1,
            pieces[k][0],
            dist(across)
        );
        h.state_mut().state.selected = Some(station.to_string());
        for _ in 0..3 {
            h.step();
        }
        let label = format!("station {station} · ");
        let line = h.get_by_label_contains(&label);
        let node = line.accesskit_node();
        let text = node.label().or_else(|| node.value()).unwrap_or_default();
        assert!(text.contains(&want), "{station}: {text:?} lacks {want:?}");
        // A tap frames the two: the camera looks between them.
        line.click();
        for _ in 0..3 {
            h.step();
        }
        let t = h.state().state.camera.target;
        let q = positions[across];
        let mid = [0, 1, 2].map(|k| ((at[k] + q[k]) / 2.0) as f32);
        for k in 0..3 {
            assert!(
                (t[k] - mid[k]).abs() < 0.5,
                "{station}: camera at {t:?}, not between it and {across} {mid:?}"
            );
        }
        assert!(h.state().state.framed);
    }
}
