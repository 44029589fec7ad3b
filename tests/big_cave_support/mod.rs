//! A big cave for the tests of finding a station in a long list: trip
//! "cave", a meandering line of legs `Pf1` → `Pf2` → … `PfN` heading east
//! (4 m each), imported through the store's import; and trip "today", the
//! newest, from `Pf450` north to `T1` and `T2` (5 m each), standing at
//! `T2`.

#![allow(dead_code)]

use std::path::Path;

use hedgehog::store::edit::Edit;
use hedgehog::store::{ImportedShot, NewTrip, Store, TripId};

/// A leg as the import takes it.
pub fn leg(from: &str, to: &str, distance_m: f64, azimuth_deg: f64) -> ImportedShot {
    ImportedShot {
        from: from.into(),
        to: Some(to.into()),
        distance_m,
        azimuth_deg,
        inclination_deg: 0.0,
        raw: format!("{from},{to}").into_bytes(),
        comment: format!("big cave {from}-{to}"),
        deleted: false,
        roll_deg: None,
        abs_g: None,
        abs_m: None,
        dip_deg: None,
    }
}

/// Builds the big cave of `n` stations (`n` ≥ 450) in the log at `db`;
/// returns the trips (cave, today).
pub fn big_cave(db: &Path, n: usize) -> (TripId, TripId) {
    assert!(n >= 450);
    let mut store = Store::open(db).unwrap();
    let cave = store
        .create_trip(&NewTrip {
            name: "cave".into(),
            ..Default::default()
        })
        .unwrap();
    let legs: Vec<ImportedShot> = (1..n)
        .map(|i| {
            let az = 90.0 + 60.0 * (i as f64 / 7.0).sin();
            leg(&format!("Pf{i}"), &format!("Pf{}", i + 1), 4.0, az)
        })
        .collect();
    store.import_shots(cave, "x310", &legs).unwrap();
    let today = store
        .create_trip(&NewTrip {
            name: "today".into(),
            ..Default::default()
        })
        .unwrap();
    store
        .import_shots(
            today,
            "x310",
            &[leg("Pf450", "T1", 5.0, 0.0), leg("T1", "T2", 5.0, 0.0)],
        )
        .unwrap();
    let t2 = store.station_or_new(today, "T2").unwrap();
    store
        .edit(&Edit::SetCurrentStation {
            trip: today,
            station: Some(t2),
        })
        .unwrap();
    (cave, today)
}

/// Gives each of `stations` of `trip` a hedgehog: `n` splays of `r`
/// metres spread over the sphere (a turtle the checks and the 3D view
/// show).
pub fn add_turtles(db: &Path, trip: TripId, stations: &[&str], n: usize, r: f64) {
    let mut store = Store::open(db).unwrap();
    let mut shots = Vec::new();
    for s in stations {
        for v in hedgehog::geometry::turtle::sphere_directions(n) {
            let mut shot = leg(s, s, r, v.x.atan2(v.y).to_degrees().rem_euclid(360.0));
            shot.to = None;
            shot.inclination_deg = v.z.clamp(-1.0, 1.0).asin().to_degrees();
            shot.comment = format!("big cave splay at {s}");
            shots.push(shot);
        }
    }
    store.import_shots(trip, "x310", &shots).unwrap();
}
