//! `hedgehog import` as a user runs it, on the real surveys in `../shared`
//! when it is beside the clone, and on small files written here otherwise.

use std::path::{Path, PathBuf};
use std::process::Command;

use hedgehog::store::Store;
use hedgehog::survey::snapshot::Snapshot;

fn shared(rel: &str) -> Option<PathBuf> {
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../shared")
        .join(rel);
    p.exists().then_some(p)
}

fn temp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("hedgehog-import-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn import(db: &Path, format: &str, path: &Path, trip: Option<&str>) -> (i32, String) {
    let mut c = Command::new(env!("CARGO_BIN_EXE_hedgehog"));
    c.args(["import", "--db", db.to_str().unwrap(), "--format", format]);
    if let Some(t) = trip {
        c.args(["--trip", t]);
    }
    let out = c.arg(path).output().unwrap();
    (
        out.status.code().unwrap(),
        String::from_utf8_lossy(&out.stdout).into_owned() + &String::from_utf8_lossy(&out.stderr),
    )
}

#[test]
fn pmls_import_keeps_every_shot_station_name_and_source_line() {
    let dir = temp("pmls");
    std::fs::write(
        dir.join("main.csv"),
        "id|name|day|team|comment|declination|init_station\n7|Lower|2020.01.01|A, B||3.5|0\n",
    )
    .unwrap();
    std::fs::write(
        dir.join("7.csv"),
        "7|1|0|A1|5.000|90.00|0.00\n7|2|A1|a1|2.000|0.00|0.00\n7|3|A1||1.234|45.67|-12.34\n7|4|a1|a1|0.000|10.00|0.00\n",
    )
    .unwrap();
    let db = dir.join("log.sqlite");
    let (code, out) = import(&db, "pmls", &dir.join("main.csv"), None);
    assert_eq!(code, 0, "{out}");
    assert!(out.contains("imported trip \"Lower\": 4 shots"), "{out}");
    let mut s = Store::open_read_only(&db).unwrap();
    let trip = s.trip_by_name("Lower").unwrap().unwrap();
    assert_eq!(trip.details.declination_deg, 3.5);
    let snap = Snapshot::load(&mut s, trip.id).unwrap();
    let names: Vec<&String> = snap.stations.values().collect();
    assert!(
        names.contains(&&"A1".to_string()) && names.contains(&&"a1".to_string()),
        "case kept: {names:?}"
    );
    assert_eq!(snap.splays["A1"].len(), 1);
    assert_eq!(snap.splays["A1"][0].azimuth_deg, 45.67);
    // Station 0 at the origin; A1 5 m east turned by the 3.5° declination.
    let a1 = snap.coordinates.positions["A1"];
    assert!((a1[0] - 5.0 * 93.5f64.to_radians().sin()).abs() < 1e-9);
    let rows = s.all_shots().unwrap();
    assert_eq!(
        rows[2].raw,
        b"7|3|A1||1.234|45.67|-12.34".to_vec(),
        "the source line is the raw record"
    );
    assert_eq!(rows[2].comment, "7.csv:3");
    // The zero-shot (from == to) is kept, as a shot from a1 to a1.
    assert_eq!(rows[3].from_station, rows[3].to_station);

    let (code, out) = import(&db, "pmls", &dir.join("main.csv"), None);
    assert_eq!(code, 2);
    assert!(
        out.contains("a trip named \"Lower\" already exists"),
        "{out}"
    );
    assert_eq!(
        Store::open_read_only(&db)
            .unwrap()
            .all_shots()
            .unwrap()
            .len(),
        4,
        "nothing stored twice"
    );
}

#[test]
fn malformed_file_names_file_and_line_and_stores_nothing() {
    let dir = temp("bad");
    std::fs::write(
        dir.join("main.csv"),
        "id|name|day|team|comment|declination|init_station\n1|t|d|||0|0\n",
    )
    .unwrap();
    std::fs::write(
        dir.join("1.csv"),
        "1|1|0|1|1.0|2.0|3.0\n1|2|1||1.0|abc|3.0\n",
    )
    .unwrap();
    let db = dir.join("log.sqlite");
    let (code, out) = import(&db, "pmls", &dir.join("main.csv"), None);
    assert_eq!(code, 2);
    assert!(
        out.contains("1.csv:2: azimuth \"abc\" is not a number"),
        "{out}"
    );
    // Read before the log is opened: none is made.
    assert!(!db.exists(), "no station log made for a bad file");
}

#[test]
fn ferenc_imports_with_its_stations() {
    let Some(main) = shared("data/pmls-ferenc/main.csv") else {
        return;
    };
    let db = temp("ferenc").join("log.sqlite");
    let (code, out) = import(&db, "pmls", &main, None);
    assert_eq!(code, 0, "{out}");
    let mut s = Store::open_read_only(&db).unwrap();
    let trip = s.trip_by_name("ferenc").unwrap().unwrap();
    let snap = Snapshot::load(&mut s, trip.id).unwrap();
    assert_eq!(snap.stations.len(), 53);
    let splays: usize = snap.splays.values().map(|v| v.len()).sum();
    let zero_shots = s
        .all_shots()
        .unwrap()
        .iter()
        .filter(|r| r.to_station.is_some() && r.to_station == r.from_station)
        .count();
    assert_eq!(splays + zero_shots, 9381);
    assert_eq!(snap.splays.values().filter(|v| v.len() >= 20).count(), 38);
    assert_eq!(snap.coordinates.positions.len(), 53);
    assert!(snap.coordinates.disconnected.is_empty());
}

#[test]
fn pockettopo_and_topodroid_exports_import() {
    if let Some(p) = shared("data/pockettopo/Demo.txt") {
        let db = temp("pt").join("log.sqlite");
        let (code, out) = import(&db, "pockettopo-txt", &p, Some("demo"));
        assert_eq!(code, 0, "{out}");
        let mut s = Store::open_read_only(&db).unwrap();
        let t = s.trip_by_name("demo").unwrap().unwrap();
        assert_eq!(t.details.date, "2008-01-01");
        let snap = Snapshot::load(&mut s, t.id).unwrap();
        assert_eq!(snap.splays.values().map(|v| v.len()).sum::<usize>(), 41);
        assert_eq!(snap.splays["503.0"][0].distance_m, 1.8);
    }
    if let Some(p) = shared("data/topodroid-csv/Laci-zsomboly.csv") {
        let db = temp("td").join("log.sqlite");
        let (code, out) = import(&db, "topodroid-csv", &p, None);
        assert_eq!(code, 0, "{out}");
        let mut s = Store::open_read_only(&db).unwrap();
        let t = s.trip_by_name("Laci-zsomboly").unwrap().unwrap();
        assert_eq!(t.details.date, "2022.01.29");
        let snap = Snapshot::load(&mut s, t.id).unwrap();
        assert!(snap.stations.values().any(|n| n == "-1"));
        assert!(snap.splays.values().map(|v| v.len()).sum::<usize>() > 700);
    }
}
