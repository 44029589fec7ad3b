//! The cave model kept current (`hedgehog::cave`): a stream of splays
//! logged by the real logger from a simulated X310 is taken in shot by
//! shot (`Field::add_splay`), with no whole read of the cave after the
//! trip's first shot, and ends where a model read from scratch stands;
//! edits that change what the model holds make it read the cave again,
//! the caver's current station does not; and the live view's check thread,
//! which owns the check's fields, takes splays that come while it checks
//! without building or copying its fields again.
#![cfg(target_os = "linux")]

use std::path::PathBuf;
use std::process::{Command, Stdio};
use std::sync::Arc;
use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};

mod log_support;
mod synthetic_support;

use distox_sim::device::{Device, DeviceConfig};
use distox_sim::run::{Pacing, Runner};
use distox_sim::scenario::ScenarioShot;
use distox_sim::synthetic::{CaveSpec, SyntheticCave};
use distox_sim::transport::PtyEndpoint;
use hedgehog::cave::{CaveModel, Refresh, TripPick, Why};
use hedgehog::geometry::checks::CheckOptions;
use hedgehog::live::scene::Scene;
use hedgehog::live::worker::{ModelHandle, ModelOptions, Update, spawn};
use hedgehog::store::edit::Edit;
use hedgehog::store::{ImportedShot, NewTrip, Store};

fn temp_db(name: &str) -> PathBuf {
    let dir =
        std::env::temp_dir().join(format!("hedgehog-cave-model-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir.join("log.sqlite")
}

fn cave() -> SyntheticCave {
    CaveSpec {
        seed: 3,
        stations: 5,
        side_stations: 0,
        splays_per_station: 60,
        ..Default::default()
    }
    .generate()
    .unwrap()
}

/// Imports the cave as trip "day 1", leaving out the last `held` splays of
/// `station`; returns those splays.
fn import_all_but(
    db: &std::path::Path,
    cave: &SyntheticCave,
    station: &str,
    held: usize,
) -> Vec<ScenarioShot> {
    let of_station: Vec<usize> = (0..cave.shots.len())
        .filter(|&i| cave.shots[i].from == station && cave.shots[i].to.is_none())
        .collect();
    let keep_back: Vec<usize> = of_station[of_station.len() - held..].to_vec();
    let mut store = Store::open(db).unwrap();
    let trip = store
        .create_trip(&NewTrip {
            name: "day 1".into(),
            ..Default::default()
        })
        .unwrap();
    let imported: Vec<ImportedShot> = (0..cave.shots.len())
        .filter(|i| !keep_back.contains(i))
        .map(|i| synthetic_support::imported_shot(&cave.shots[i]))
        .collect();
    store.import_shots(trip, "x310", &imported).unwrap();
    keep_back.iter().map(|&i| cave.shots[i].clone()).collect()
}

/// Whether every logged shot's vector packet is stored (an X310 sends it
/// after the measurement, so it may come after the shot's decisions).
fn vectors_in(db: &std::path::Path) -> bool {
    let c = rusqlite::Connection::open_with_flags(db, rusqlite::OpenFlags::SQLITE_OPEN_READ_ONLY)
        .unwrap();
    c.query_row(
        "SELECT count(*) = 0 FROM shots WHERE device_id IS NOT NULL AND vector_raw IS NULL",
        [],
        |r| r.get(0),
    )
    .unwrap()
}

fn opts() -> CheckOptions {
    CheckOptions::default()
}

/// The model and a model read from scratch hold the same cave: the same
/// rows, snapshot splays and hedgehogs, the same report word for word, and
/// the same turtles.
fn assert_same(model: &mut CaveModel, fresh: &mut CaveModel) {
    assert_eq!(model.rows().shots, fresh.rows().shots, "the shot rows");
    assert_eq!(model.snapshot().splays, fresh.snapshot().splays);
    assert_eq!(
        model.snapshot().trip_stations,
        fresh.snapshot().trip_stations
    );
    assert_eq!(
        model.hedgehogs().stations,
        fresh.hedgehogs().stations,
        "the hedgehogs"
    );
    assert_eq!(
        model.checks().unwrap().scope,
        fresh.checks().unwrap().scope,
        "the check's scope"
    );
    let (a, b) = (model.report().unwrap(), fresh.report().unwrap());
    assert_eq!(a.findings, b.findings, "the findings");
    assert_eq!(
        (a.turtles, a.overlap_components),
        (b.turtles, b.overlap_components)
    );
    let turtles = |m: &mut CaveModel| -> Vec<(String, f64, usize)> {
        m.fields()
            .unwrap()
            .fields()
            .flat_map(|(_, f)| {
                f.solids()
                    .map(|(n, s)| {
                        (
                            n.to_string(),
                            s.turtle.volume(),
                            s.turtle.splay_vertices().len(),
                        )
                    })
                    .collect::<Vec<_>>()
            })
            .collect()
    };
    let (ta, tb) = (turtles(model), turtles(fresh));
    assert_eq!(ta.len(), tb.len(), "as many turtles");
    for ((na, va, ka), (nb, vb, kb)) in ta.iter().zip(&tb) {
        assert_eq!((na, ka), (nb, kb), "turtle {na}: its splay vertices");
        assert!(
            (va - vb).abs() <= 1e-9 * vb.abs(),
            "turtle {na}: volume {va} vs {vb}"
        );
    }
}

#[test]
fn a_logged_stream_of_splays_is_taken_shot_by_shot_and_ends_where_a_fresh_read_does() {
    let cave = cave();
    let db = temp_db("stream");
    let held = 30;
    let splays = import_all_but(&db, &cave, "A3", held);
    // The model follows the log as the live view's worker does, with the
    // check's fields built.
    let mut reader = Store::open_read_only(&db).unwrap();
    let day2 = TripPick::Named("day 2".into());
    let mut model = CaveModel::load(&mut reader, day2.clone(), Some(opts())).unwrap();
    model.fields().unwrap();

    // Day 2 stands at A3 and shoots its last splays, one every 40 ms.
    let mut device = Device::new(DeviceConfig::new(distox_sim::Model::X310));
    device.load_shots(
        splays
            .iter()
            .map(|s| ScenarioShot::splay("A3", s.distance_m, s.azimuth_deg, s.inclination_deg)),
    );
    let pacing = Pacing::Every {
        interval: Duration::from_millis(40),
        speed: 1.0,
    };
    let mut runner = Runner::new(device, Box::new(PtyEndpoint::open().unwrap()), pacing, None);
    let path = runner.describe();
    let stop = runner.stop_flag();
    let sim = std::thread::spawn(move || runner.run(|_| false).unwrap());
    let child = Command::new(env!("CARGO_BIN_EXE_hedgehog"))
        .args([
            "log",
            "--quiet",
            "--device",
            &path,
            "--db",
            db.to_str().unwrap(),
            "--trip",
            "day 2",
            "--start",
            "A3",
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();

    let total = cave.shots.len();
    let end = Instant::now() + Duration::from_secs(120);
    // The rebuilds once the model holds a shot of day 2 (the trip's first
    // shot at A3 names A3's piece's trips: read whole), and what each
    // refresh did after that.
    let mut settled: Option<u64> = None;
    let mut in_place = 0;
    let mut after: Vec<Refresh> = Vec::new();
    loop {
        let r = model.refresh(&mut reader).unwrap();
        model.fields().unwrap();
        let day2_shots = model.trip().map_or(0, |t| {
            model.rows().shots.iter().filter(|s| s.trip == t.id).count()
        });
        if let Some(n) = settled {
            after.push(r);
            if let Refresh::InPlace { splays, .. } = r {
                in_place += splays;
            }
            assert_eq!(
                model.rebuilds(),
                n,
                "a new splay made the model read the cave again ({r:?}); refreshes since day 2's first shot: {after:?}"
            );
        } else if day2_shots > 0 {
            settled = Some(model.rebuilds());
        }
        let (stored, decided) = log_support::progress(&db);
        if stored == total && decided && vectors_in(&db) && model.rows().shots.len() == total {
            // One more look: the last decisions and vector are in.
            let r = model.refresh(&mut reader).unwrap();
            assert!(
                !matches!(r, Refresh::Rebuilt(_)),
                "the last look rebuilt: {r:?}"
            );
            break;
        }
        assert!(
            Instant::now() < end,
            "the logger stored {stored} of {total} shots (all decided: {decided}); the model holds {}",
            model.rows().shots.len()
        );
        std::thread::sleep(Duration::from_millis(5));
    }
    log_support::terminate(child);
    stop.store(true, Ordering::Relaxed);
    sim.join().unwrap();

    assert!(
        in_place >= held - 2,
        "only {in_place} of {held} splays were taken in place: {after:?}"
    );
    let c = model.counts();
    assert!(
        c.splays_added > 0,
        "no splay reached a field one by one: {c:?}"
    );
    eprintln!("{in_place} of {held} splays taken in place; {c:?}");
    // Every X310 shot's vector came after it: the rows were read again.
    assert!(
        model
            .rows()
            .shots
            .iter()
            .filter(|s| s.device.is_some())
            .all(|s| s.vector_raw.is_some()),
        "the vectors of the logged shots"
    );
    let mut fresh = CaveModel::load(&mut reader, day2, Some(opts())).unwrap();
    assert_eq!(fresh.rebuilds(), 0);
    assert_same(&mut model, &mut fresh);
}

#[test]
fn an_edit_reads_the_cave_again_and_the_current_station_does_not() {
    let cave = cave();
    let db = temp_db("edits");
    let held = import_all_but(&db, &cave, "A2", 5);
    let mut store = Store::open(&db).unwrap();
    let trip = store.trip_by_name("day 1").unwrap().unwrap().id;
    let mut reader = Store::open_read_only(&db).unwrap();
    let mut model = CaveModel::load(&mut reader, TripPick::Id(trip), Some(opts())).unwrap();
    model.fields().unwrap();

    // New splays at a station of the trip: in place.
    for s in &held {
        store
            .import_shots(trip, "x310", &[synthetic_support::imported_shot(s)])
            .unwrap();
        let r = model.refresh(&mut reader).unwrap();
        assert_eq!(
            r,
            Refresh::InPlace {
                shots: 1,
                splays: 1
            },
            "a new splay"
        );
    }
    assert_eq!(model.rebuilds(), 0);
    assert_eq!(model.refresh(&mut reader).unwrap(), Refresh::Unchanged);

    // The caver stands at a station the trip already uses: in place.
    let a1 = store.find_station("A1").unwrap().unwrap();
    store
        .edit(&Edit::SetCurrentStation {
            trip,
            station: Some(a1),
        })
        .unwrap();
    let r = model.refresh(&mut reader).unwrap();
    assert!(!matches!(r, Refresh::Rebuilt(_)), "{r:?}");
    assert_eq!(model.trip_rows().unwrap().current, Some(a1));

    // A shot deleted, then its deletion undone: read again each time.
    let last = model.last_shot();
    let edit = store.edit(&Edit::DeleteShot(last)).unwrap();
    assert_eq!(
        model.refresh(&mut reader).unwrap(),
        Refresh::Rebuilt(Why::Stamp)
    );
    store.undo(edit).unwrap();
    assert_eq!(
        model.refresh(&mut reader).unwrap(),
        Refresh::Rebuilt(Why::Stamp)
    );
    // A station renamed.
    store
        .edit(&Edit::RenameStation {
            station: a1,
            name: "entrance".into(),
        })
        .unwrap();
    assert_eq!(
        model.refresh(&mut reader).unwrap(),
        Refresh::Rebuilt(Why::Stamp)
    );
    assert_eq!(model.rebuilds(), 3);
    assert!(model.snapshot().stations.values().any(|n| n == "entrance"));

    // A splay from a station with no position yet makes a piece: read again.
    store
        .import_shots(
            trip,
            "x310",
            &[synthetic_support::imported_shot(&ScenarioShot::splay(
                "lone", 2.0, 10.0, 0.0,
            ))],
        )
        .unwrap();
    assert!(
        matches!(model.refresh(&mut reader).unwrap(), Refresh::Rebuilt(_)),
        "a new station"
    );
    let mut fresh = CaveModel::load(&mut reader, TripPick::Id(trip), Some(opts())).unwrap();
    assert_same(&mut model, &mut fresh);
}

/// Waits (at most `limit`) until the worker's newest scene satisfies
/// `done`; says what it last saw when it gives up.
fn scene_until(
    handle: &ModelHandle,
    latest: &mut Option<Arc<Scene>>,
    what: &str,
    limit: Duration,
    done: impl Fn(&Scene) -> bool,
) {
    let end = Instant::now() + limit;
    loop {
        for u in handle.poll() {
            if let Update::Scene(s) = u {
                *latest = Some(s);
            }
        }
        if latest.as_deref().is_some_and(&done) {
            return;
        }
        assert!(
            Instant::now() < end,
            "waited {limit:?} for {what}; the last scene: {:?}; the worker: {:?}",
            latest
                .as_ref()
                .map(|s| (s.generation, s.shot_count, s.error.clone())),
            handle.progress()
        );
        std::thread::sleep(Duration::from_millis(2));
    }
}

#[test]
fn splays_arriving_while_the_live_check_runs_build_and_copy_no_field() {
    // A cave whose check takes far longer than the worker's look at a new
    // shot: each splay is committed as soon as the scene before it is out,
    // so it comes while the check thread checks the one before.
    let cave = CaveSpec {
        seed: 11,
        stations: 12,
        side_stations: 0,
        splays_per_station: 150,
        ..Default::default()
    }
    .generate()
    .unwrap();
    let db = temp_db("check-runs");
    let held = import_all_but(&db, &cave, "A4", 8);
    let total = cave.shots.len() - held.len();
    let mut model_opts = ModelOptions::new(db.clone());
    model_opts.poll = Duration::from_millis(2);
    let handle = spawn(model_opts, Arc::new(|| {}));
    let mut latest = None;
    let checked = |n: usize| {
        move |s: &Scene| {
            s.shot_count == n
                && s.check
                    .as_ref()
                    .is_some_and(|c| c.last_shot.0 as usize >= n)
        }
    };
    scene_until(
        &handle,
        &mut latest,
        "the first scene, checked",
        Duration::from_secs(300),
        checked(total),
    );
    let first = handle.progress();
    assert_eq!(
        first.field_builds, 1,
        "the check thread's fields: {first:?}"
    );
    let mut store = Store::open(&db).unwrap();
    let trip = store.trip_by_name("day 1").unwrap().unwrap().id;
    for (k, s) in held.iter().enumerate() {
        store
            .import_shots(trip, "x310", &[synthetic_support::imported_shot(s)])
            .unwrap();
        scene_until(
            &handle,
            &mut latest,
            "the scene with the new splay",
            Duration::from_secs(60),
            |sc| sc.shot_count == total + k + 1,
        );
        let p = handle.progress();
        assert_eq!(
            p.field_builds, 1,
            "splay {k} built the check's fields again: {p:?}"
        );
    }
    scene_until(
        &handle,
        &mut latest,
        "the check of every splay",
        Duration::from_secs(300),
        checked(total + held.len()),
    );
    let p = handle.progress();
    eprintln!("{p:?}");
    assert!(
        p.splays_while_checking > 0,
        "no splay came while a check ran, so this test showed nothing: {p:?}"
    );
    assert_eq!(p.field_builds, 1, "the fields were built again: {p:?}");
    assert_eq!(
        p.splays_added,
        held.len() as u64,
        "every splay given to the fields one by one: {p:?}"
    );
    let scene = latest.unwrap();
    assert_eq!(scene.model_rebuilds, 0, "the cave model was read again");
    // The check thread's fields after the splays report what fields built
    // from a fresh read of the log do.
    let mut reader = Store::open_read_only(&db).unwrap();
    let mut fresh = CaveModel::load(&mut reader, TripPick::Newest, Some(opts())).unwrap();
    let want = fresh.report().unwrap();
    let got = &scene.check.as_ref().unwrap().report;
    assert_eq!(got.findings, want.findings, "the findings");
    assert_eq!(
        (got.turtles, got.overlap_components, got.pieces),
        (want.turtles, want.overlap_components, want.pieces)
    );
    assert_eq!(
        fresh.counts().field_builds,
        1,
        "the fresh model built its own fields"
    );
}
