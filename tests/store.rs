//! The station log on a real SQLite file: opening, refusing files that are
//! not ours or too new without touching them, the durable write path, the
//! change feed for readers, and reversible edits that never touch raw data.

use std::path::PathBuf;

use distox_protocol::link::{DedupeState, ShotId};
use distox_protocol::packet::Measurement;
use distox_protocol::{DeviceModel, Reading, Shot};
use hedgehog::store::edit::Edit;
use hedgehog::store::{NewShot, NewTrip, ShotRowId, Store, StoreError, Table};

fn temp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("hedgehog-store-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir.join("log.sqlite")
}

fn shot(mm: u32) -> Shot {
    let m = Measurement {
        seq: false,
        distance_raw: mm,
        azimuth_raw: 0x2000,
        inclination_raw: 0x0400,
        roll_raw: 3,
    };
    Shot {
        model: DeviceModel::X310,
        raw: m.encode().to_vec(),
        reading: Reading::Distox {
            measurement: m,
            vector: None,
        },
    }
}

fn add(store: &mut Store, trip: hedgehog::store::TripId, mm: u32, n: u64) -> ShotRowId {
    let dev = store
        .device_or_new(DeviceModel::X310, "/dev/pts/9")
        .unwrap();
    let s = shot(mm);
    let dedupe = DedupeState {
        last_packet: Some(s.raw.clone()),
        next_shot: n + 1,
        awaiting_vector: Some(ShotId(n)),
    };
    store
        .store_shot(&NewShot {
            trip,
            device: Some(dev),
            link_shot: Some(ShotId(n)),
            received_at: "2026-12-13T00:00:00.000Z",
            shot: &s,
            suspect: false,
            scan_run: None,
            dedupe: Some(&dedupe),
            journal: &[],
            leg_at_s: None,
            leg_held: false,
        })
        .unwrap()
}

#[test]
fn shots_and_duplicate_memory_survive_reopening() {
    let path = temp("reopen");
    {
        let mut s = Store::open(&path).unwrap();
        let trip = s.trip_for_logging("day 1").unwrap();
        add(&mut s, trip, 1234, 0);
        add(&mut s, trip, 2345, 1);
    }
    let mut s = Store::open(&path).unwrap();
    let shots = s.all_shots().unwrap();
    assert_eq!(shots.len(), 2);
    assert_eq!(shots[1].distance_m, 2.345);
    assert_eq!(shots[1].raw, shot(2345).raw);
    let dev = s.device_or_new(DeviceModel::X310, "/dev/pts/9").unwrap();
    let d = s.dedupe_state(dev).unwrap().unwrap();
    assert_eq!(d.last_packet, Some(shot(2345).raw));
    assert_eq!(d.next_shot, 2);
}

#[test]
fn foreign_database_is_refused_and_left_untouched() {
    let path = temp("foreign");
    {
        let c = rusqlite::Connection::open(&path).unwrap();
        c.execute_batch("CREATE TABLE t (x); INSERT INTO t VALUES (1);")
            .unwrap();
    }
    let before = std::fs::read(&path).unwrap();
    let e = Store::open(&path).err().unwrap();
    assert!(matches!(e, StoreError::NotOurs { .. }), "{e}");
    assert!(e.to_string().contains("not a Hedgehog station log"));
    assert_eq!(std::fs::read(&path).unwrap(), before);
}

#[test]
fn garbage_file_is_refused_and_left_untouched() {
    let path = temp("garbage");
    std::fs::write(
        &path,
        b"this is not a database, it is a shopping list\n".repeat(100),
    )
    .unwrap();
    let before = std::fs::read(&path).unwrap();
    let e = Store::open(&path).err().unwrap();
    assert!(matches!(e, StoreError::Corrupt { .. }), "{e}");
    assert_eq!(std::fs::read(&path).unwrap(), before);
}

#[test]
fn newer_schema_is_refused_and_left_untouched() {
    let path = temp("newer");
    drop(Store::open(&path).unwrap());
    {
        let c = rusqlite::Connection::open(&path).unwrap();
        c.pragma_update(None, "user_version", 99).unwrap();
    }
    let before = std::fs::read(&path).unwrap();
    let e = Store::open(&path).err().unwrap();
    assert!(matches!(e, StoreError::TooNew { found: 99, .. }), "{e}");
    assert_eq!(std::fs::read(&path).unwrap(), before);
}

#[test]
fn trip_names_are_unique() {
    let path = temp("trips");
    let mut s = Store::open(&path).unwrap();
    let t = NewTrip {
        name: "Ferenc".into(),
        ..Default::default()
    };
    s.create_trip(&t).unwrap();
    let e = s.create_trip(&t).unwrap_err();
    assert!(
        matches!(e, StoreError::TripExists(ref n) if n == "Ferenc"),
        "{e}"
    );
    // Logging into an existing trip is how two devices share one.
    let id = s.trip_for_logging("Ferenc").unwrap();
    assert_eq!(s.trips().unwrap().len(), 1);
    assert_eq!(s.trip_by_name("Ferenc").unwrap().unwrap().id, id);
}

#[test]
fn reader_learns_of_new_shots_from_data_version() {
    let path = temp("reader");
    let mut w = Store::open(&path).unwrap();
    let trip = w.trip_for_logging("t").unwrap();
    let r = Store::open_read_only(&path).unwrap();
    let v0 = r.data_version().unwrap();
    assert_eq!(r.data_version().unwrap(), v0, "nothing changed");
    let id = add(&mut w, trip, 1000, 0);
    assert_ne!(
        r.data_version().unwrap(),
        v0,
        "the reader sees another connection's commit"
    );
    let new = r.shots_after(Some(trip), ShotRowId(0)).unwrap();
    assert_eq!(new.len(), 1);
    assert_eq!(new[0].id, id);
    assert!(r.shots_after(Some(trip), id).unwrap().is_empty());
}

#[test]
fn edits_are_reversible_and_never_touch_raw_packets() {
    let path = temp("edits");
    let mut s = Store::open(&path).unwrap();
    let trip = s.trip_for_logging("t").unwrap();
    let a = s.station_or_new(trip, "A1").unwrap();
    let a_lower = s.station_or_new(trip, "a1").unwrap();
    assert_ne!(a, a_lower, "station names are case-sensitive");
    let b = s.station_or_new(trip, "A2").unwrap();
    s.edit(&Edit::SetCurrentStation {
        trip,
        station: Some(a),
    })
    .unwrap();
    let id = add(&mut s, trip, 1500, 0);
    let before = s.all_shots().unwrap();
    assert_eq!(
        before[0].from_station,
        Some(a),
        "new shots start at the current station"
    );

    let e1 = s.edit(&Edit::DeleteShot(id)).unwrap();
    let e2 = s
        .edit(&Edit::MoveShots {
            shots: vec![id],
            station: b,
        })
        .unwrap();
    let e3 = s
        .edit(&Edit::SetLeg {
            shot: id,
            to: Some(a),
        })
        .unwrap();
    let e4 = s
        .edit(&Edit::RenameStation {
            station: b,
            name: "B".into(),
        })
        .unwrap();
    let after = s.all_shots().unwrap();
    assert!(after[0].deleted);
    assert_eq!(after[0].from_station, Some(b));
    assert_eq!(after[0].to_station, Some(a));
    assert_eq!(s.station_name(b).unwrap(), "B");
    assert_eq!(after[0].raw, before[0].raw, "raw packet untouched");
    assert_eq!(after[0].distance_m, before[0].distance_m);
    assert!(matches!(
        s.edit(&Edit::RenameStation {
            station: b,
            name: "A1".into()
        }),
        Err(StoreError::StationExists(_))
    ));
    for e in [e4, e3, e2, e1] {
        s.undo(e).unwrap();
    }
    assert_eq!(s.all_shots().unwrap(), before);
    assert_eq!(s.station_name(b).unwrap(), "A2");
    // Five edits (the first current station's included), and each undo
    // an edit of its own.
    assert_eq!(s.count(Table::Edits).unwrap(), 9);
    assert!(matches!(
        s.edit(&Edit::DeleteShot(ShotRowId(999))),
        Err(StoreError::NotFound { .. })
    ));
}

#[test]
fn version_1_file_is_migrated_forward_keeping_its_shots() {
    use hedgehog::store::schema;
    let path = temp("migrate");
    {
        let c = rusqlite::Connection::open(&path).unwrap();
        c.execute_batch(schema::V1).unwrap();
        c.pragma_update(None, "application_id", schema::APPLICATION_ID)
            .unwrap();
        c.pragma_update(None, "user_version", 1).unwrap();
        c.execute(
            "INSERT INTO trips (name, created_at) VALUES ('old', '2020-01-01T00:00:00.000Z')",
            [],
        )
        .unwrap();
        c.execute(
            "INSERT INTO shots (trip_id, received_at, model, raw, distance_m, azimuth_deg, inclination_deg)
             VALUES (1, 'then', 'x310', x'0102', 1.5, 2.5, 3.5)",
            [],
        )
        .unwrap();
    }
    // Read-only opening refuses to migrate, and says how to.
    let e = Store::open_read_only(&path).err().unwrap();
    assert!(e.to_string().contains("older"), "{e}");
    let mut s = Store::open(&path).unwrap();
    let v: i32 = rusqlite::Connection::open(&path)
        .unwrap()
        .query_row("PRAGMA user_version", [], |r| r.get(0))
        .unwrap();
    assert_eq!(v, schema::VERSION);
    let shots = s.all_shots().unwrap();
    assert_eq!(shots.len(), 1);
    assert_eq!(shots[0].raw, vec![1, 2]);
    let trip = s.trip_by_name("old").unwrap().unwrap().id;
    let run = s.start_scan(trip, None).unwrap();
    assert_eq!(s.scan_state(trip).unwrap(), Some((run, None)));
}

#[test]
fn open_window_holds_the_shots_after_the_last_leg() {
    let path = temp("window");
    let mut s = Store::open(&path).unwrap();
    let trip = s.trip_for_logging("t").unwrap();
    let ids: Vec<_> = (0..6)
        .map(|i| add(&mut s, trip, 1000 + i as u32, i))
        .collect();
    let a = s.station_or_new(trip, "0").unwrap();
    let b = s.station_or_new(trip, "1").unwrap();
    s.edit(&Edit::MakeLeg {
        trip,
        shots: ids[1..4].to_vec(),
        from: a,
        to: b,
        current: b,
    })
    .unwrap();
    let dev = s.device_or_new(DeviceModel::X310, "/dev/pts/9").unwrap();
    let w = s.open_window(trip, dev, 4).unwrap();
    assert_eq!(
        w.iter().map(|r| r.id).collect::<Vec<_>>(),
        ids[4..].to_vec()
    );
    assert_eq!(s.open_window(trip, dev, 1).unwrap().len(), 1);
}

#[test]
fn marking_a_scan_afterwards_undoes_its_legs_and_is_itself_undoable() {
    let path = temp("markscan");
    let mut s = Store::open(&path).unwrap();
    let trip = s.trip_for_logging("t").unwrap();
    let ids: Vec<_> = (0..5)
        .map(|i| add(&mut s, trip, 3000 + i as u32, i))
        .collect();
    let a = s.station_or_new(trip, "0").unwrap();
    let b = s.station_or_new(trip, "1").unwrap();
    s.edit(&Edit::SetCurrentStation {
        trip,
        station: Some(a),
    })
    .unwrap();
    s.edit(&Edit::MoveShots {
        shots: ids.clone(),
        station: a,
    })
    .unwrap();
    s.edit(&Edit::MakeLeg {
        trip,
        shots: ids[1..4].to_vec(),
        from: a,
        to: b,
        current: b,
    })
    .unwrap();
    let before = s.all_shots().unwrap();
    let (run, edit) = s.mark_scan(trip, ids[0], Some(ids[4])).unwrap();
    let after = s.all_shots().unwrap();
    assert!(
        after
            .iter()
            .all(|r| r.scan_run == Some(run) && r.to_station.is_none())
    );
    assert_eq!(
        s.current_station(trip).unwrap(),
        Some(a),
        "back where the scan was taken"
    );
    assert_eq!(s.scan_state(trip).unwrap(), None, "a closed run");
    s.undo(edit).unwrap();
    assert_eq!(s.all_shots().unwrap(), before);
    assert_eq!(s.current_station(trip).unwrap(), Some(b));
}

#[test]
fn trip_details_edit_turns_the_splays_and_is_undone() {
    use hedgehog::geometry::hedgehog::Hedgehogs;
    let path = temp("trip-details");
    let mut s = Store::open(&path).unwrap();
    let trip = s
        .create_trip(&NewTrip {
            name: "day 1".into(),
            team: "Ann".into(),
            ..Default::default()
        })
        .unwrap();
    let other = s
        .create_trip(&NewTrip {
            name: "day 2".into(),
            ..Default::default()
        })
        .unwrap();
    let id = add(&mut s, trip, 2000, 1);
    let st = s.station_or_new(trip, "1").unwrap();
    s.place_shot(id, st).unwrap();
    let raw_before = s.all_shots().unwrap()[0].raw.clone();
    let end = |s: &mut Store| {
        let snap = hedgehog::cave::snapshot(s, Some(trip)).unwrap();
        let hh = Hedgehogs::from_snapshot(&snap);
        let h = hh.stations.values().find(|h| !h.splays.is_empty()).unwrap();
        h.splays.iter().find(|x| x.shot == id).unwrap().vector
    };
    let v0 = end(&mut s);
    let e = s
        .edit(&Edit::SetTripDetails {
            trip,
            name: "Day one".into(),
            team: "Ann, Bob".into(),
            declination_deg: 90.0,
        })
        .unwrap();
    let t = s.trip_by_name("Day one").unwrap().unwrap();
    assert_eq!(t.details.team, "Ann, Bob");
    assert_eq!(t.details.declination_deg, 90.0);
    // The splay turned a quarter east; its reading did not change.
    let v1 = end(&mut s);
    let turned = glam::DVec3::new(v0.y, -v0.x, v0.z);
    assert!((v1 - turned).length() < 1e-9, "{v0} → {v1}");
    assert_eq!(s.all_shots().unwrap()[0].raw, raw_before);
    // Another trip's name is taken; a silly declination is refused.
    let taken = s.edit(&Edit::SetTripDetails {
        trip: other,
        name: "Day one".into(),
        team: String::new(),
        declination_deg: 0.0,
    });
    assert!(matches!(taken, Err(StoreError::TripExists(_))), "{taken:?}");
    let silly = s.edit(&Edit::SetTripDetails {
        trip,
        name: "Day one".into(),
        team: String::new(),
        declination_deg: f64::NAN,
    });
    assert!(matches!(silly, Err(StoreError::Invalid(_))), "{silly:?}");
    s.undo(e).unwrap();
    let t = s.trip_by_name("day 1").unwrap().unwrap();
    assert_eq!(
        (t.details.team.as_str(), t.details.declination_deg),
        ("Ann", 0.0)
    );
    assert!((end(&mut s) - v0).length() < 1e-12);
}

/// The `kind`, `before` and `after` columns of an edit's row.
fn edit_row(
    path: &std::path::Path,
    edit: hedgehog::store::edit::EditId,
) -> (String, String, String) {
    let c = rusqlite::Connection::open(path).unwrap();
    c.query_row(
        "SELECT kind, before, after FROM edits WHERE id = ?1",
        [edit.0],
        |r| Ok((r.get(0)?, r.get(1)?, r.get(2)?)),
    )
    .unwrap()
}

#[test]
fn edit_records_keep_the_format_older_logs_hold() {
    let path = temp("edit-format");
    let mut s = Store::open(&path).unwrap();
    let trip = s.trip_for_logging("t").unwrap();
    let a = s.station_or_new(trip, "A").unwrap();
    let b = s.station_or_new(trip, "B").unwrap();
    let id = add(&mut s, trip, 1500, 0);
    let row = |s: &mut Store, e: &Edit| edit_row(&path, s.edit(e).unwrap());
    let text = |k: &str, b: String, a: String| (k.to_string(), b, a);
    assert_eq!(
        row(&mut s, &Edit::DeleteShot(id)),
        text("deleted", "false".into(), "true".into())
    );
    assert_eq!(
        row(
            &mut s,
            &Edit::MoveShots {
                shots: vec![id],
                station: b
            }
        ),
        text(
            "from_station",
            format!("[[{},null]]", id.0),
            format!("[[{},{}]]", id.0, b.0)
        )
    );
    assert_eq!(
        row(
            &mut s,
            &Edit::RenameStation {
                station: b,
                name: "B2".into()
            }
        ),
        text("station_name", "\"B\"".into(), "\"B2\"".into())
    );
    assert_eq!(
        row(
            &mut s,
            &Edit::SetLeg {
                shot: id,
                to: Some(a)
            }
        ),
        text("to_station", "null".into(), a.0.to_string())
    );
    assert_eq!(
        row(
            &mut s,
            &Edit::SetCurrentStation {
                trip,
                station: Some(a)
            }
        ),
        text("current_station", "null".into(), a.0.to_string())
    );
    assert_eq!(
        row(
            &mut s,
            &Edit::MakeLeg {
                trip,
                shots: vec![id],
                from: a,
                to: b,
                current: b
            }
        ),
        text(
            "make_leg",
            format!(
                r#"{{"shots":[[{},{},{}]],"current":{}}}"#,
                id.0, b.0, a.0, a.0
            ),
            format!(
                r#"{{"shots":[[{},{},{}]],"current":{}}}"#,
                id.0, a.0, b.0, b.0
            )
        )
    );
    assert_eq!(
        row(
            &mut s,
            &Edit::SetNextStation {
                trip,
                name: Some("1.9".into())
            }
        ),
        text("next_station", "null".into(), "\"1.9\"".into())
    );
    assert_eq!(
        row(
            &mut s,
            &Edit::UnmakeLeg {
                trip,
                shots: vec![id],
                station: a,
                current: a
            }
        ),
        text(
            "make_leg",
            format!(
                r#"{{"shots":[[{},{},{}]],"current":{}}}"#,
                id.0, a.0, b.0, b.0
            ),
            format!(r#"{{"shots":[[{},{},null]],"current":{}}}"#, id.0, a.0, a.0)
        )
    );
    assert_eq!(
        row(
            &mut s,
            &Edit::SetTripDetails {
                trip,
                name: "u".into(),
                team: "AB".into(),
                declination_deg: 2.5
            }
        ),
        text(
            "trip_details",
            r#"{"name":"t","team":"","declination_deg":0.0}"#.into(),
            r#"{"name":"u","team":"AB","declination_deg":2.5}"#.into()
        )
    );
    assert_eq!(
        row(
            &mut s,
            &Edit::JoinStations {
                station: a,
                into: b
            }
        ),
        text(
            "join_stations",
            format!(r#"{{"from":[{}],"to":[],"standing":[{}]}}"#, id.0, trip.0),
            format!(r#"{{"into":{}}}"#, b.0)
        )
    );
}

#[test]
fn a_corrupt_edit_record_is_an_error_naming_the_edit_and_undoes_nothing() {
    use hedgehog::store::Corruption;
    let path = temp("edit-corrupt");
    let mut s = Store::open(&path).unwrap();
    let trip = s.trip_for_logging("t").unwrap();
    let id = add(&mut s, trip, 1500, 0);
    let c = rusqlite::Connection::open(&path).unwrap();
    for (kind, before) in [
        ("deleted", "not json"),
        ("deleted", "\"yes\""),
        ("make_leg", r#"{"current":3}"#),
        ("frobnicate", "false"),
    ] {
        let edit = s.edit(&Edit::DeleteShot(id)).unwrap();
        c.execute(
            "UPDATE edits SET kind = ?2, before = ?3 WHERE id = ?1",
            rusqlite::params![edit.0, kind, before],
        )
        .unwrap();
        let e = s.undo(edit).unwrap_err();
        match &e {
            StoreError::Corrupt {
                what:
                    Corruption::Edit {
                        edit: named,
                        kind: k,
                    },
                ..
            } => {
                assert_eq!((*named, k.as_str()), (edit, kind));
            }
            other => panic!("{kind} {before}: {other}"),
        }
        let msg = e.to_string();
        assert!(msg.contains(&format!("edit {}", edit.0)), "{msg}");
        assert!(
            s.all_shots().unwrap()[0].deleted,
            "{kind} {before}: nothing undone"
        );
        let undone: bool = c
            .query_row("SELECT undone FROM edits WHERE id = ?1", [edit.0], |r| {
                r.get(0)
            })
            .unwrap();
        assert!(!undone, "{kind} {before}: not marked undone");
    }
}

/// The daemon and `hedgehog station` opening a new log at the same moment
/// both get a log: the schema is set up once (each migration step reads
/// the version again under its exclusive lock).
#[test]
fn two_programs_opening_a_new_log_at_once_both_open_it() {
    for round in 0..20 {
        let path = temp(&format!("race-{round}"));
        let barrier = std::sync::Arc::new(std::sync::Barrier::new(2));
        let opened: Vec<Result<(), String>> = (0..2)
            .map(|_| {
                let (path, barrier) = (path.clone(), barrier.clone());
                std::thread::spawn(move || {
                    barrier.wait();
                    Store::open(&path).map(|_| ()).map_err(|e| e.to_string())
                })
            })
            .collect::<Vec<_>>()
            .into_iter()
            .map(|h| h.join().unwrap())
            .collect();
        assert!(
            opened.iter().all(|r| r.is_ok()),
            "round {round}: {opened:?}"
        );
        let s = Store::open(&path).unwrap();
        assert!(s.trips().unwrap().is_empty());
    }
}

/// The caver names the next station: an edit, undone like any other;
/// leg detection's use of the name keeps a name the caver gave meanwhile.
#[test]
fn the_next_station_is_named_and_undone_and_used_once() {
    let path = temp("next-station");
    let mut s = Store::open(&path).unwrap();
    let trip = s
        .create_trip(&NewTrip {
            name: "t".into(),
            ..Default::default()
        })
        .unwrap();
    assert_eq!(s.next_station(trip).unwrap(), None);
    s.edit(&Edit::SetNextStation {
        trip,
        name: Some("1.9".into()),
    })
    .unwrap();
    assert_eq!(s.next_station(trip).unwrap().as_deref(), Some("1.9"));
    assert!(matches!(
        s.edit(&Edit::SetNextStation {
            trip,
            name: Some("  ".into())
        }),
        Err(StoreError::Invalid(_))
    ));
    let e2 = s
        .edit(&Edit::SetNextStation {
            trip,
            name: Some("2.1".into()),
        })
        .unwrap();
    s.undo(e2).unwrap();
    assert_eq!(s.next_station(trip).unwrap().as_deref(), Some("1.9"));
    // A leg took "1.9" while the caver had named "2.1": the caver's stays.
    s.edit(&Edit::SetNextStation {
        trip,
        name: Some("2.1".into()),
    })
    .unwrap();
    assert!(!s.follow_next_station(trip, Some("1.9"), None).unwrap());
    assert_eq!(s.next_station(trip).unwrap().as_deref(), Some("2.1"));
    assert!(s.follow_next_station(trip, Some("2.1"), None).unwrap());
    assert_eq!(s.next_station(trip).unwrap(), None);
}

/// Guards the placement stage's second write: a splay decided at the
/// station it was stored at is not written again (nothing commits for
/// other connections to see), one decided elsewhere is.
#[test]
fn placing_a_shot_where_it_is_writes_nothing() {
    let path = temp("place-unchanged");
    let mut s = Store::open(&path).unwrap();
    let trip = s
        .create_trip(&NewTrip {
            name: "day 1".into(),
            ..Default::default()
        })
        .unwrap();
    let id = add(&mut s, trip, 2000, 1);
    let a = s.station_or_new(trip, "1").unwrap();
    let b = s.station_or_new(trip, "2").unwrap();
    s.place_shot(id, a).unwrap();
    let reader = Store::open_read_only(&path).unwrap();
    let seen = reader.data_version().unwrap();
    s.place_shot(id, a).unwrap();
    assert_eq!(reader.data_version().unwrap(), seen, "nothing written");
    s.place_shot(id, b).unwrap();
    assert_ne!(reader.data_version().unwrap(), seen, "the move is written");
    let row = s
        .all_shots()
        .unwrap()
        .into_iter()
        .find(|r| r.id == id)
        .unwrap();
    assert_eq!(row.from_station, Some(b));
}
