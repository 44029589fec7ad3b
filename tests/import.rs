//! `hedgehog import` as a user runs it, on the real surveys in `testdata/`,
//! and on small files written here or kept in
//! `tests/data/` (PMLS trips sharing a name, inclinations beyond ±90°).

use std::path::{Path, PathBuf};
use std::process::Command;

mod testdata_support;

use hedgehog::store::Store;
use testdata_support::testdata;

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
    let snap = hedgehog::cave::snapshot(&mut s, Some(trip.id)).unwrap();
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
    let main = testdata("pmls-ferenc/main.csv");
    let db = temp("ferenc").join("log.sqlite");
    let (code, out) = import(&db, "pmls", &main, None);
    assert_eq!(code, 0, "{out}");
    let mut s = Store::open_read_only(&db).unwrap();
    let trip = s.trip_by_name("ferenc").unwrap().unwrap();
    let snap = hedgehog::cave::snapshot(&mut s, Some(trip.id)).unwrap();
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
    {
        let p = testdata("pockettopo/Demo.txt");
        let db = temp("pt").join("log.sqlite");
        let (code, out) = import(&db, "pockettopo-txt", &p, Some("demo"));
        assert_eq!(code, 0, "{out}");
        let mut s = Store::open_read_only(&db).unwrap();
        let t = s.trip_by_name("demo").unwrap().unwrap();
        assert_eq!(t.details.date, "2008-01-01");
        let snap = hedgehog::cave::snapshot(&mut s, Some(t.id)).unwrap();
        assert_eq!(snap.splays.values().map(|v| v.len()).sum::<usize>(), 41);
        assert_eq!(snap.splays["503.0"][0].distance_m, 1.8);
    }
    {
        let p = testdata("topodroid-csv/Laci-zsomboly.csv");
        let db = temp("td").join("log.sqlite");
        let (code, out) = import(&db, "topodroid-csv", &p, None);
        assert_eq!(code, 0, "{out}");
        let mut s = Store::open_read_only(&db).unwrap();
        let t = s.trip_by_name("Laci-zsomboly").unwrap().unwrap();
        assert_eq!(t.details.date, "2022.01.29");
        let snap = hedgehog::cave::snapshot(&mut s, Some(t.id)).unwrap();
        assert!(snap.stations.values().any(|n| n == "-1"));
        assert!(snap.splays.values().map(|v| v.len()).sum::<usize>() > 700);
    }
}

/// A test file of `tests/data/`.
fn data(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(rel)
}

/// The trips and the shot rows of a log, for "nothing stored" checks.
fn counts(db: &Path) -> (usize, usize) {
    let s = Store::open_read_only(db).unwrap();
    (s.trips().unwrap().len(), s.all_shots().unwrap().len())
}

/// `b - a`, by component.
fn minus(b: [f64; 3], a: [f64; 3]) -> [f64; 3] {
    [b[0] - a[0], b[1] - a[1], b[2] - a[2]]
}

fn assert_close(got: [f64; 3], want: [f64; 3], what: &str) {
    for c in 0..3 {
        assert!(
            (got[c] - want[c]).abs() < 1e-9,
            "{what}: got {got:?}, want {want:?}"
        );
    }
}

#[test]
fn pmls_trips_sharing_a_name_and_inclinations_beyond_90_import_with_every_shot() {
    // tests/data/pmls-shared-names: four trips named "Barlang" (ids 3 to
    // 6, 5.csv empty), legs and splays with inclinations -179.69°, 95° and
    // -90.0001°.
    let main = data("pmls-shared-names/main.csv");
    let db = temp("shared-names").join("log.sqlite");
    let (code, out) = import(&db, "pmls", &main, None);
    assert_eq!(code, 0, "{out}");
    for id in 3..=6 {
        assert!(
            out.contains(&format!(
                "trip id {id} of the file is named \"Barlang\" like another of its trips: imported as \"Barlang (id {id})\""
            )),
            "{out}"
        );
    }
    for (file, line, written) in [
        ("3.csv", 2, "-179.69"),
        ("3.csv", 3, "95"),
        ("4.csv", 1, "-90.0001"),
    ] {
        let at = format!("pmls-shared-names/{file}:{line}: inclination {written}° is beyond ±90°");
        assert!(out.contains(&at), "{at:?} not in\n{out}");
    }
    assert_eq!(out.matches("is beyond ±90°").count(), 3, "{out}");
    for (id, n) in [(3, 4), (4, 2), (5, 0), (6, 1)] {
        assert!(
            out.contains(&format!("imported trip \"Barlang (id {id})\": {n} shots")),
            "{out}"
        );
    }
    assert_eq!(counts(&db), (4, 7), "every trip and every shot");

    let mut s = Store::open_read_only(&db).unwrap();
    let t3 = s.trip_by_name("Barlang (id 3)").unwrap().unwrap();
    let snap = hedgehog::cave::snapshot(&mut s, Some(t3.id)).unwrap();
    let p = |n: &str| snap.coordinates.positions[n];
    // The legs as the rows describe them, worked out here from the angles
    // as written: d (cos i sin a, cos i cos a, sin i).
    let leg = |d: f64, a: f64, i: f64| {
        let (a, i) = (a.to_radians(), i.to_radians());
        [d * i.cos() * a.sin(), d * i.cos() * a.cos(), d * i.sin()]
    };
    assert_close(p("0"), [0.0; 3], "station 0");
    assert_close(p("1"), [4.0, 0.0, 0.0], "station 1");
    // 1 -> 2: 3 m at azimuth 10°, inclination -179.69°: nearly level,
    // back towards azimuth 190°, a little down.
    let want = [
        3.0 * (-179.69f64).to_radians().cos() * 10f64.to_radians().sin(),
        3.0 * (-179.69f64).to_radians().cos() * 10f64.to_radians().cos(),
        3.0 * (-179.69f64).to_radians().sin(),
    ];
    assert!(want[0] < -0.5 && want[1] < -2.9 && (-0.02..0.0).contains(&want[2]));
    assert_close(minus(p("2"), p("1")), want, "leg 1-2");
    assert_close(minus(p("2"), p("1")), leg(3.0, 10.0, -179.69), "leg 1-2");
    // 2 -> 3 (trip id 4): 2 m at -90.0001°: straight down, and 3.5 µm
    // towards azimuth 180°.
    assert_close(minus(p("3"), p("2")), leg(2.0, 0.0, -90.0001), "leg 2-3");
    assert!((p("3")[2] - p("2")[2] + 2.0).abs() < 1e-9);

    // The splay of 95° at 10° is stored as 85° at 190°, its line kept.
    let rows = s.all_shots().unwrap();
    let splay = rows
        .iter()
        .find(|r| r.raw.starts_with(b"3|3|1||2.000|10.00|95.00|"))
        .expect("the 95° row");
    assert_eq!(
        splay.raw,
        b"3|3|1||2.000|10.00|95.00|0.0|0|0|0|0|0|0|0||0".to_vec()
    );
    assert!(
        (splay.azimuth_deg - 190.0).abs() < 1e-9,
        "{}",
        splay.azimuth_deg
    );
    assert!(
        (splay.inclination_deg - 85.0).abs() < 1e-9,
        "{}",
        splay.inclination_deg
    );
    assert!(
        splay
            .comment
            .starts_with("3.csv:3 (written: azimuth 10°, inclination 95°"),
        "{}",
        splay.comment
    );
    let sp = &snap.splays["1"];
    assert_eq!(sp.len(), 2, "{sp:?}");
    let leg12 = rows
        .iter()
        .find(|r| r.raw == b"3|2|1|2|3.000|10.00|-179.69".to_vec())
        .expect("the -179.69° row, its line as written");
    assert_eq!((leg12.azimuth_deg, leg12.inclination_deg), (190.0, -0.31));
    // A row within ±90° is stored as written.
    let plain = rows
        .iter()
        .find(|r| r.raw == b"4|2|2||1.000|45.00|30.00".to_vec())
        .unwrap();
    assert_eq!((plain.azimuth_deg, plain.inclination_deg), (45.0, 30.0));
    assert_eq!(plain.comment, "4.csv:2");
    drop(s);

    // The same file again: refused, nothing stored twice.
    let (code, out) = import(&db, "pmls", &main, None);
    assert_eq!(code, 2, "{out}");
    assert!(
        out.contains("main.csv: a trip named \"Barlang (id 3)\" already exists in the station log (trip id 3 of the file)")
            && out.contains("nothing imported"),
        "{out}"
    );
    assert_eq!(counts(&db), (4, 7));
}

#[test]
fn a_name_the_renaming_makes_that_the_file_has_already_is_refused() {
    let dir = temp("clash");
    std::fs::write(
        dir.join("main.csv"),
        "id|name|day|team|comment|declination|init_station\n1|a|||||\n2|a (id 1)|||||\n3|a|||||\n",
    )
    .unwrap();
    for id in 1..=3 {
        std::fs::write(
            dir.join(format!("{id}.csv")),
            format!("{id}|1|0|{id}|1.0|0|0\n"),
        )
        .unwrap();
    }
    let db = dir.join("log.sqlite");
    let (code, out) = import(&db, "pmls", &dir.join("main.csv"), None);
    assert_eq!(code, 2, "{out}");
    assert!(
        out.contains("main.csv: trips 1 and 2 of the file would both be named \"a (id 1)\""),
        "{out}"
    );
}

#[test]
fn an_empty_or_header_only_topodroid_csv_is_an_error_and_stores_nothing() {
    let dir = temp("empty-td");
    let db = dir.join("log.sqlite");
    // A log with a trip in it already.
    let (code, out) = import(&db, "pmls", &data("v2-two-trip-survey/main.csv"), None);
    assert_eq!(code, 0, "{out}");
    let before = counts(&db);
    assert_eq!(before, (2, 99));
    for (name, text, why) in [
        ("empty.csv", "", "empty file"),
        ("blank.csv", "\r\n\n", "empty file"),
        (
            "header.csv",
            "# TopoDroid v 6.2.74\n# 2024.08.10\n# name: null\n# from to tape compass clino\n",
            "only header lines",
        ),
    ] {
        let f = dir.join(name);
        std::fs::write(&f, text).unwrap();
        let (code, out) = import(&db, "topodroid-csv", &f, None);
        assert_eq!(code, 2, "{out}");
        assert!(
            out.contains(&format!("{}: {why}, no shot rows", f.display())),
            "{out}"
        );
        assert!(!out.contains("imported trip"), "{out}");
        assert_eq!(counts(&db), before, "{name}: nothing stored");
        // Into no log: none is made.
        let fresh = dir.join(format!("{name}.sqlite"));
        let (code, _) = import(&fresh, "topodroid-csv", &f, None);
        assert_eq!(code, 2);
        assert!(!fresh.exists());
    }
    // A main.csv with no trip line.
    std::fs::write(
        dir.join("main.csv"),
        "id|name|day|team|comment|declination|init_station\n",
    )
    .unwrap();
    let (code, out) = import(&db, "pmls", &dir.join("main.csv"), None);
    assert_eq!(code, 2, "{out}");
    assert!(out.contains("main.csv: lists no trips"), "{out}");
    assert_eq!(counts(&db), before);
}
