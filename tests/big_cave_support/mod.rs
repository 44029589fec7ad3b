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
