//! Shared by the export tests: station logs to export (the ferenc survey
//! from `testdata/`, a synthetic cave, a small survey with
//! every awkward name), and reading a trip's shots back.
#![allow(dead_code)]

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

#[path = "../testdata_support/mod.rs"]
mod testdata_support;

use distox_sim::synthetic::{CaveSpec, SyntheticCave};
use hedgehog::import::SurveyFormat;
use hedgehog::store::{ImportedShot, NewTrip, ShotRowId, Store};
pub use testdata_support::testdata;

pub fn temp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("hedgehog-export-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// The ferenc survey imported into a new station log in `dir`.
pub fn ferenc_db(dir: &Path) -> PathBuf {
    let main = testdata("pmls-ferenc/main.csv");
    let db = dir.join("ferenc.sqlite");
    let mut store = Store::open(&db).unwrap();
    hedgehog::import::import(&mut store, SurveyFormat::Pmls, &main, None).unwrap();
    db
}

fn imported(from: &str, to: Option<&str>, d: f64, az: f64, inc: f64) -> ImportedShot {
    ImportedShot {
        from: from.into(),
        to: to.map(Into::into),
        distance_m: d,
        azimuth_deg: az,
        inclination_deg: inc,
        raw: format!("{from} {to:?} {d} {az} {inc}").into_bytes(),
        comment: String::new(),
        ..Default::default()
    }
}

/// A synthetic cave (10 stations, 150 splays each, triple-shot legs, a
/// side passage) stored as trip "synthetic", with a declination of 4.5°.
pub fn synthetic_db(dir: &Path) -> (PathBuf, SyntheticCave) {
    let cave = CaveSpec {
        seed: 7,
        ..Default::default()
    }
    .generate()
    .unwrap();
    let db = dir.join("synthetic.sqlite");
    let mut store = Store::open(&db).unwrap();
    let trip = store
        .create_trip(&NewTrip {
            name: "synthetic".into(),
            date: "2024-05-03".into(),
            team: "A. Caver, B. Caver".into(),
            declination_deg: 4.5,
            instruments: "DistoX2 (simulated)".into(),
            comment: "distox_sim synthetic cave, seed 7".into(),
        })
        .unwrap();
    let shots: Vec<ImportedShot> = cave
        .shots
        .iter()
        .map(|s| {
            imported(
                &s.from,
                s.to.as_deref(),
                s.distance_m,
                s.azimuth_deg,
                s.inclination_deg,
            )
        })
        .collect();
    store.import_shots(trip, "synthetic", &shots).unwrap();
    (db, cave)
}

/// A small survey with the names that trip survey tools up: `1.10` and
/// `2.601` (a dot), `A1` and `a1` (case), `-1`, `Plöm 2` (a space and a
/// non-ASCII letter), a loop closed with a misclosure, a leg shot three
/// times, three splays that must stay three points, a zero-shot, and a
/// declination.
pub fn awkward_db(dir: &Path) -> PathBuf {
    let db = dir.join("awkward.sqlite");
    let mut store = Store::open(&db).unwrap();
    let trip = store
        .create_trip(&NewTrip {
            name: "Awkward names".into(),
            date: "2025.07.14".into(),
            team: "Kata; Zsolt".into(),
            declination_deg: -3.25,
            instruments: String::new(),
            comment: String::new(),
        })
        .unwrap();
    let shots = vec![
        imported("0", Some("1.10"), 5.0, 10.0, 2.0),
        imported("1.10", Some("A1"), 4.123, 95.5, -10.25),
        imported("1.10", Some("A1"), 4.131, 95.1, -10.0),
        imported("1.10", Some("A1"), 4.118, 95.9, -10.5),
        imported("A1", None, 1.5, 0.0, 0.0),
        imported("A1", None, 1.6, 120.0, 10.0),
        imported("A1", None, 1.7, 240.0, -10.0),
        imported("A1", Some("a1"), 3.0, 180.0, 0.0),
        imported("a1", Some("a1"), 0.0, 270.0, 0.0),
        imported("a1", Some("-1"), 2.5, 300.0, 30.0),
        imported("-1", Some("Plöm 2"), 6.0, 280.0, 1.0),
        imported("Plöm 2", Some("2.601"), 3.3, 190.0, -5.0),
        // Back to 0: a loop that misses by some decimetres.
        imported("2.601", Some("0"), 7.9, 190.0, -2.0),
        imported("Plöm 2", None, 2.0, 45.0, 60.0),
        imported("Plöm 2", None, 2.2, 90.0, -60.0),
    ];
    store.import_shots(trip, "test", &shots).unwrap();
    db
}

/// A trip's shots that are not deleted, as (from, to, distance, azimuth,
/// inclination), in the order stored.
pub type ShotTuple = (String, Option<String>, f64, f64, f64);

pub fn trip_shots(db: &Path, trip: &str) -> Vec<ShotTuple> {
    let mut s = Store::open_read_only(db).unwrap();
    let t = s.trip_by_name(trip).unwrap().unwrap();
    let names: BTreeMap<_, _> = s.station_names(t.id).unwrap().into_iter().collect();
    s.shots_after(Some(t.id), ShotRowId(0))
        .unwrap()
        .into_iter()
        .filter(|r| !r.deleted)
        .map(|r| {
            (
                names[&r.from_station.unwrap()].clone(),
                r.to_station.map(|t| names[&t].clone()),
                r.distance_m,
                r.azimuth_deg,
                r.inclination_deg,
            )
        })
        .collect()
}

/// Hedgehog's own station coordinates of a trip.
pub fn coordinates(db: &Path, trip: &str) -> BTreeMap<String, [f64; 3]> {
    let mut s = Store::open_read_only(db).unwrap();
    let t = s.trip_by_name(trip).unwrap().unwrap();
    hedgehog::cave::snapshot(&mut s, Some(t.id))
        .unwrap()
        .coordinates
        .positions
}

/// Runs `hedgehog export`; returns (exit code, stdout + stderr).
pub fn cli_export(db: &Path, args: &[&str]) -> (i32, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_hedgehog"))
        .arg("export")
        .arg("--db")
        .arg(db)
        .args(args)
        .output()
        .unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned() + &String::from_utf8_lossy(&out.stderr),
    )
}

/// A trip in three pieces: legs A–B and C–D that no leg joins, and a
/// station E with splays but no leg; a zero-shot at B.
pub fn pieces_db(dir: &Path) -> PathBuf {
    let db = dir.join("pieces.sqlite");
    let mut store = Store::open(&db).unwrap();
    let trip = store
        .create_trip(&NewTrip {
            name: "pieces".into(),
            date: "2025-01-02".into(),
            ..Default::default()
        })
        .unwrap();
    let shots = vec![
        imported("A", Some("B"), 4.0, 30.0, 5.0),
        imported("A", Some("B"), 4.02, 30.5, 5.1),
        imported("B", None, 1.0, 0.0, 0.0),
        imported("B", Some("B"), 0.0, 90.0, 0.0),
        imported("C", Some("D"), 6.0, 200.0, -20.0),
        imported("D", None, 2.0, 10.0, 10.0),
        imported("E", None, 1.5, 100.0, 0.0),
        imported("E", None, 1.25, 200.0, 3.0),
    ];
    store.import_shots(trip, "test", &shots).unwrap();
    db
}

/// Runs a Python `script` (after a prelude importing trimesh, scipy,
/// laspy and rtree) with `args`, and returns what it printed. Fails, saying what to
/// install, when python3 or one of the packages is missing (`.ci/run`
/// installs them): never a silent skip.
pub fn python(dir: &Path, script: &str, args: &[&str]) -> String {
    let path = dir.join("check.py");
    std::fs::write(&path, format!("{PY_PRELUDE}{script}")).unwrap();
    let out = match Command::new("python3").arg(&path).args(args).output() {
        Ok(o) => o,
        Err(e) => panic!(
            "python3 could not be run ({e}): install it (apt-get install python3 python3-pip), then {PIP}; `.ci/run` does both"
        ),
    };
    let text = String::from_utf8_lossy(&out.stdout).into_owned();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        out.status.code() != Some(3),
        "python3 lacks a package the tests need: {err}; {PIP} (`.ci/run` does)"
    );
    assert!(out.status.success(), "python3 check failed:\n{text}{err}");
    text
}

/// How to install the Python packages, as `.ci/run` pins them.
const PIP: &str = "python3 -m pip install trimesh==5.2.4 scipy==1.17.1 laspy==2.7.0 rtree==1.4.1";

/// Fails with exit code 3 when a package is missing.
const PY_PRELUDE: &str = r#"
import sys
try:
    import trimesh, scipy, laspy, rtree
except ImportError as e:
    print(e, file=sys.stderr)
    sys.exit(3)
"#;
