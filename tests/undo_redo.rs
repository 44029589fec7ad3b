//! Undo and redo in the store, for every kind of edit: each undo is an
//! edit of its own (an `undo` row), its undo a `redo` row, and undo then
//! redo gives back the log the edit made, down to each shot's stations, a
//! fix moved by a join, a trip's details and a scan run.

use std::path::{Path, PathBuf};

mod big_cave_support;

use big_cave_support::leg;
use hedgehog::store::edit::Edit;
use hedgehog::store::{NewTrip, Store};

fn temp_db(name: &str) -> PathBuf {
    let dir =
        std::env::temp_dir().join(format!("hedgehog-undo-redo-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir.join("log.sqlite")
}

/// Every table an edit can change, as text rows (the edits themselves
/// left out).
fn dump(db: &Path) -> Vec<String> {
    let c = rusqlite::Connection::open(db).unwrap();
    let mut out = Vec::new();
    for sql in [
        "SELECT id, name FROM stations ORDER BY id",
        "SELECT id, from_station, to_station, deleted, scan_run FROM shots ORDER BY id",
        // A state row of nothing says what no row says.
        "SELECT trip_id, current_station, next_station, scan_run FROM trip_state
         WHERE coalesce(current_station, next_station, scan_run) IS NOT NULL ORDER BY trip_id",
        "SELECT id, station_id, east_m, north_m, up_m, source, set_at FROM fixes ORDER BY id",
        "SELECT id, name, team, declination_deg FROM trips ORDER BY id",
    ] {
        let mut st = c.prepare(sql).unwrap();
        let n = st.column_count();
        let rows: Vec<String> = st
            .query_map([], |r| {
                let v: Vec<String> = (0..n)
                    .map(|k| format!("{:?}", r.get::<_, rusqlite::types::Value>(k).unwrap()))
                    .collect();
                Ok(v.join(","))
            })
            .unwrap()
            .collect::<Result<_, _>>()
            .unwrap();
        out.push(format!("{sql}: {rows:?}"));
    }
    out
}

/// One edit, made on the store.
type EditOf = Box<dyn Fn(&mut Store)>;

fn kinds(db: &Path, n: usize) -> Vec<String> {
    let c = rusqlite::Connection::open(db).unwrap();
    let mut st = c
        .prepare("SELECT kind FROM edits ORDER BY id DESC LIMIT ?1")
        .unwrap();
    st.query_map([n as i64], |r| r.get(0))
        .unwrap()
        .collect::<Result<_, _>>()
        .unwrap()
}

#[test]
fn undo_then_redo_gives_back_what_every_kind_of_edit_made() {
    let db = temp_db("kinds");
    let mut s = Store::open(&db).unwrap();
    let trip = s
        .create_trip(&NewTrip {
            name: "t".into(),
            ..Default::default()
        })
        .unwrap();
    s.import_shots(
        trip,
        "x310",
        &[
            leg("A", "B", 3.0, 10.0),
            leg("B", "C", 4.0, 20.0),
            leg("C", "D", 5.0, 30.0),
        ],
    )
    .unwrap();
    let st = |s: &Store, n: &str| s.find_station(n).unwrap().unwrap();
    let all: Vec<_> = s.all_shots().unwrap().iter().map(|r| r.id).collect();
    let shots = [all[0], all[1], all[2]];
    let (a, b, c, d) = (st(&s, "A"), st(&s, "B"), st(&s, "C"), st(&s, "D"));
    // D is fixed; joining it into C (which has none) moves its fix.
    s.edit(&Edit::SetFix {
        station: d,
        position: Some([1.0, 2.0, 3.0]),
    })
    .unwrap();
    let edits: Vec<EditOf> = vec![
        Box::new(move |s| {
            s.edit(&Edit::DeleteShot(shots[0])).unwrap();
        }),
        Box::new(move |s| {
            s.edit(&Edit::MoveShots {
                shots: vec![shots[1], shots[2]],
                station: a,
            })
            .unwrap();
        }),
        Box::new(move |s| {
            s.edit(&Edit::RenameStation {
                station: b,
                name: "B2".into(),
            })
            .unwrap();
        }),
        Box::new(move |s| {
            s.edit(&Edit::JoinStations {
                station: d,
                into: c,
            })
            .unwrap();
        }),
        Box::new(move |s| {
            s.edit(&Edit::SetLeg {
                shot: shots[0],
                to: None,
            })
            .unwrap();
        }),
        Box::new(move |s| {
            s.edit(&Edit::SetCurrentStation {
                trip,
                station: Some(b),
            })
            .unwrap();
        }),
        Box::new(move |s| {
            s.edit(&Edit::SetNextStation {
                trip,
                name: Some("Z".into()),
            })
            .unwrap();
        }),
        Box::new(move |s| {
            s.edit(&Edit::SetFix {
                station: a,
                position: Some([5.0, 6.0, 7.0]),
            })
            .unwrap();
        }),
        Box::new(move |s| {
            s.edit(&Edit::SetTripDetails {
                trip,
                name: "renamed".into(),
                team: "us".into(),
                declination_deg: 4.5,
            })
            .unwrap();
        }),
        Box::new(move |s| {
            s.mark_scan(trip, shots[1], None).unwrap();
        }),
    ];
    for (k, edit) in edits.iter().enumerate() {
        let before = dump(&db);
        edit(&mut s);
        let made = dump(&db);
        assert_ne!(made, before, "edit {k} changed something");
        let h = s.edit_history(trip, 10).unwrap();
        let e = h.undo.expect("an edit to undo");
        let u = s.undo(e).unwrap().expect("an undo row");
        assert_eq!(dump(&db), before, "edit {k} undone");
        assert_eq!(kinds(&db, 1), ["undo"]);
        let h = s.edit_history(trip, 10).unwrap();
        assert_eq!(h.redo, Some(u), "edit {k}: its undo can be redone");
        assert!(
            h.row(u).unwrap().words.starts_with("undo: "),
            "{:?}",
            h.row(u)
        );
        let r = s.undo(u).unwrap().expect("a redo row");
        assert_eq!(dump(&db), made, "edit {k} redone");
        assert_eq!(kinds(&db, 1), ["redo"]);
        let h = s.edit_history(trip, 10).unwrap();
        assert_eq!(h.redo, None, "nothing left to redo after edit {k}");
        assert_eq!(h.undo, Some(r), "the redo is what Undo takes back");
        // Undone once, an edit stays so: a second undo changes nothing.
        assert_eq!(s.undo(e).unwrap(), None);
        assert_eq!(dump(&db), made);
    }
}
