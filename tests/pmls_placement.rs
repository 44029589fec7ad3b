//! Where PMLS puts the stations of the PMLS export (issue 35).
//!
//! PMLS reads no coordinates: it places the stations itself, reading
//! `main.csv`'s trips in order and each trip file row by row. The reader
//! here is written from that description (the issue's), not from PMLS's
//! code nor from Hedgehog's: station `0` at the origin; a row from a placed
//! station to an unplaced one places the new one at the first plus the
//! row's vector (azimuth plus the trip's declination); from an unplaced
//! station to a placed one places the first at the second minus the
//! vector; between two placed stations it only joins them; a row it cannot
//! place (from an unplaced station, to nothing or to an unplaced one) is an
//! error, as in PMLS.
//!
//! A survey with two loops that miss by several centimetres, exported by
//! default, is placed by this reader within 1 mm of `hedgehog stations`;
//! exported with `--legs measured` it is not. A survey with no loop is
//! exported as before (but for `main.csv`'s comment). The survey tools
//! still get the measured legs and cavern places them where Hedgehog does.

mod export_support;

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::process::Command;

use export_support::temp;
use hedgehog::store::{ImportedShot, NewTrip, Store};

type Position = [f64; 3];

/// What the reader makes of a PMLS folder.
#[derive(Debug, Default)]
struct Pmls {
    /// Every station placed, in PMLS's frame.
    stations: BTreeMap<String, Position>,
    /// Each station's splays as written: (shot id, distance, azimuth,
    /// inclination), as text.
    splays: BTreeMap<String, BTreeSet<[String; 4]>>,
    /// Every leg row: from, to, its vector.
    legs: Vec<(String, String, Position)>,
    /// Each trip's comment in `main.csv`.
    comments: Vec<String>,
}

/// A reading's vector: east, north, up, the azimuth turned by the
/// declination.
fn vector(d: f64, az: f64, inc: f64, decl: f64) -> Position {
    let (a, i) = ((az + decl).to_radians(), inc.to_radians());
    [d * i.cos() * a.sin(), d * i.cos() * a.cos(), d * i.sin()]
}

fn distance(p: Position, q: Position) -> f64 {
    (0..3).map(|k| (p[k] - q[k]).powi(2)).sum::<f64>().sqrt()
}

/// PMLS's placement rule, as described above.
fn pmls_read(folder: &Path) -> Pmls {
    let main = std::fs::read_to_string(folder.join("main.csv")).unwrap();
    let mut out = Pmls::default();
    out.stations.insert("0".into(), [0.0; 3]);
    for trip in main.lines().skip(1) {
        let f: Vec<&str> = trip.split('|').collect();
        let decl: f64 = f[5].parse().unwrap();
        out.comments.push(f[4].to_string());
        let file = folder.join(format!("{}.csv", f[0]));
        let text = std::fs::read_to_string(&file).unwrap();
        for (n, line) in text.lines().enumerate() {
            let r: Vec<&str> = line.split('|').collect();
            let (id, from, to) = (r[1], r[2], r[3]);
            let (d, az, inc): (f64, f64, f64) = (
                r[4].parse().unwrap(),
                r[5].parse().unwrap(),
                r[6].parse().unwrap(),
            );
            let v = vector(d, az, inc, decl);
            let at = |s: &str| out.stations.get(s).copied();
            let here = || format!("{}:{}: {line}", file.display(), n + 1);
            if to.is_empty() || to == from {
                assert!(at(from).is_some(), "PMLS cannot place {}", here());
                if to.is_empty() {
                    out.splays
                        .entry(from.to_string())
                        .or_default()
                        .insert([id, r[4], r[5], r[6]].map(String::from));
                }
                continue;
            }
            match (at(from), at(to)) {
                (Some(p), None) => {
                    out.stations
                        .insert(to.to_string(), [0, 1, 2].map(|k| p[k] + v[k]));
                }
                (None, Some(q)) => {
                    out.stations
                        .insert(from.to_string(), [0, 1, 2].map(|k| q[k] - v[k]));
                }
                (Some(_), Some(_)) => {}
                (None, None) => panic!("PMLS cannot place {}", here()),
            }
            out.legs.push((from.to_string(), to.to_string(), v));
        }
    }
    out
}

fn hedgehog(args: &[&str]) -> (i32, String, String) {
    let o = Command::new(env!("CARGO_BIN_EXE_hedgehog"))
        .args(args)
        .output()
        .unwrap();
    (
        o.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

/// `hedgehog stations`: every station's coordinates.
fn stations(db: &Path) -> BTreeMap<String, Position> {
    let (code, out, err) = hedgehog(&["stations", "--db", db.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    out.lines()
        .skip(1)
        .map(|l| {
            let f: Vec<&str> = l.split(',').collect();
            (
                f[1].to_string(),
                [2, 3, 4].map(|k| f[k].parse::<f64>().unwrap()),
            )
        })
        .collect()
}

fn export(db: &Path, out: &Path, extra: &[&str]) -> String {
    let mut args = vec![
        "export",
        "--db",
        db.to_str().unwrap(),
        "--all",
        "--format",
        "pmls",
        "--out",
        out.to_str().unwrap(),
    ];
    args.extend(extra);
    let (code, text, err) = hedgehog(&args);
    assert_eq!(code, 0, "{text}{err}");
    text
}

fn shot(from: &str, to: Option<&str>, d: f64, az: f64, inc: f64) -> ImportedShot {
    ImportedShot {
        from: from.into(),
        to: to.map(Into::into),
        distance_m: d,
        azimuth_deg: az,
        inclination_deg: inc,
        raw: format!("{from} {to:?} {d} {az} {inc}").into_bytes(),
        ..Default::default()
    }
}

/// The reading of a vector for a trip of `decl`.
fn reading(v: Position, decl: f64) -> (f64, f64, f64) {
    let h = v[0].hypot(v[1]);
    let az = (v[0].atan2(v[1]).to_degrees() - decl).rem_euclid(360.0);
    (h.hypot(v[2]), az, v[2].atan2(h).to_degrees())
}

/// Where the stations of the loop survey really are.
fn truth() -> BTreeMap<&'static str, Position> {
    BTreeMap::from([
        ("0", [0.0, 0.0, 0.0]),
        ("1", [9.0, 2.0, -1.0]),
        ("2", [10.0, 10.0, 0.5]),
        ("3", [1.0, 9.0, 1.0]),
        ("4", [17.0, 1.0, -2.0]),
        ("5", [18.0, 9.5, -0.5]),
        ("6", [24.0, 12.0, 0.0]),
    ])
}

/// A survey with two loops, 0-1-2-3-0 ("north", declination 3°) and
/// 1-4-5-2 ("east", declination -2°, from 1 of "north"), each leg shot
/// three times with a few millimetres between the shots, and legs that
/// miss by several centimetres (3-0 by 9 cm, 5-2 by 6 cm), so the loops
/// misclose. "east" ends with a leg shot from a new station, 6, toward 5,
/// after a splay at 6: PMLS can read neither before it reads the leg.
/// Six splays at every station, after the leg that reaches it.
fn loop_survey(dir: &Path) -> PathBuf {
    let db = dir.join("loops.sqlite");
    let mut store = Store::open(&db).unwrap();
    let t = truth();
    let leg = |shots: &mut Vec<ImportedShot>, a: &str, b: &str, miss: Position, decl: f64| {
        let v: Position = [0, 1, 2].map(|k| t[b][k] - t[a][k] + miss[k]);
        for (k, jitter) in [0.0, 0.004, -0.003].into_iter().enumerate() {
            let (d, az, inc) = reading(v, decl);
            let (d, az, inc) = (d + jitter, az + 0.05 * k as f64, inc - 0.03 * k as f64);
            shots.push(shot(a, Some(b), d, az, inc));
        }
    };
    let splays = |shots: &mut Vec<ImportedShot>, at: &str, seed: f64| {
        for k in 0..6 {
            let k = k as f64;
            shots.push(shot(
                at,
                None,
                1.5 + 0.1 * k + seed,
                60.0 * k + seed,
                10.0 * k - 25.0,
            ));
        }
    };
    let mut north = Vec::new();
    splays(&mut north, "0", 0.01);
    leg(&mut north, "0", "1", [0.0; 3], 3.0);
    splays(&mut north, "1", 0.02);
    leg(&mut north, "1", "2", [0.0; 3], 3.0);
    splays(&mut north, "2", 0.03);
    leg(&mut north, "2", "3", [0.0; 3], 3.0);
    splays(&mut north, "3", 0.04);
    leg(&mut north, "3", "0", [0.06, -0.05, 0.04], 3.0);
    let mut east = Vec::new();
    leg(&mut east, "1", "4", [0.0; 3], -2.0);
    splays(&mut east, "4", 0.05);
    east.push(shot("4", Some("4"), 0.0, 90.0, 0.0));
    leg(&mut east, "4", "5", [0.0; 3], -2.0);
    splays(&mut east, "5", 0.06);
    leg(&mut east, "5", "2", [-0.03, 0.04, -0.03], -2.0);
    splays(&mut east, "6", 0.07);
    leg(&mut east, "6", "5", [0.0; 3], -2.0);
    for (name, decl, shots) in [("north", 3.0, north), ("east", -2.0, east)] {
        let trip = store
            .create_trip(&NewTrip {
                name: name.into(),
                date: "2026.12.20".into(),
                declination_deg: decl,
                ..Default::default()
            })
            .unwrap();
        store.import_shots(trip, "test", &shots).unwrap();
    }
    db
}

/// The splays the station log holds, per station, as the export writes
/// them (shot id, distance, azimuth, inclination).
fn logged_splays(db: &Path) -> BTreeMap<String, BTreeSet<[String; 4]>> {
    let s = Store::open_read_only(db).unwrap();
    let names: BTreeMap<_, _> = s.cave_station_names().unwrap().into_iter().collect();
    let mut out: BTreeMap<String, BTreeSet<[String; 4]>> = BTreeMap::new();
    for r in s.all_shots().unwrap() {
        if r.to_station.is_none() {
            out.entry(names[&r.from_station.unwrap()].clone())
                .or_default()
                .insert([
                    r.id.0.to_string(),
                    r.distance_m.to_string(),
                    r.azimuth_deg.to_string(),
                    r.inclination_deg.to_string(),
                ]);
        }
    }
    out
}

#[test]
fn pmls_places_the_default_export_where_hedgehog_does_and_the_measured_one_apart() {
    let dir = temp("pmls-placement");
    let db = loop_survey(&dir);
    let (_, _, err) = hedgehog(&["stations", "--db", db.to_str().unwrap()]);
    assert!(err.contains("2 loop(s)"), "{err}");
    let want = stations(&db);
    assert_eq!(want.len(), 7);

    let adjusted = dir.join("adjusted");
    let said = export(&db, &adjusted, &[]);
    assert!(said.contains("pmls: legs adjusted: 8 of 8 legs"), "{said}");
    let got = pmls_read(&adjusted);
    assert_eq!(got.stations.len(), want.len(), "{:?}", got.stations);
    let mut worst = 0.0f64;
    for (name, p) in &want {
        let d = distance(*p, got.stations[name]);
        worst = worst.max(d);
        assert!(
            d < 0.001,
            "{name}: PMLS {:?}, hedgehog {p:?}",
            got.stations[name]
        );
    }
    eprintln!("default export: PMLS places every station within {worst:.5} m of hedgehog stations");
    // One row per leg, and every row (the loop-closing ones too) is the
    // vector between its stations: a reader that adjusts the legs instead
    // finds nothing to spread.
    assert_eq!(got.legs.len(), 8, "{:?}", got.legs);
    for (a, b, v) in &got.legs {
        let (p, q) = (got.stations[a], got.stations[b]);
        let miss = distance([0, 1, 2].map(|k| q[k] - p[k]), *v);
        assert!(miss < 1e-6, "{a}-{b} misses by {miss}");
    }
    assert!(
        got.comments[0].starts_with("legs adjusted"),
        "{:?}",
        got.comments
    );

    let measured = dir.join("measured");
    let said = export(&db, &measured, &["--legs", "measured"]);
    assert!(
        said.contains("pmls: legs as measured (--legs measured)"),
        "{said}"
    );
    let raw = pmls_read(&measured);
    assert!(
        raw.comments[0].starts_with("legs as measured"),
        "{:?}",
        raw.comments
    );
    assert_eq!(raw.legs.len(), 24, "every leg shot as read");
    assert_eq!(raw.stations.len(), want.len());
    let (mut far, mut at) = (0.0f64, String::new());
    for (name, p) in &want {
        let d = distance(*p, raw.stations[name]);
        if d > far {
            (far, at) = (d, name.clone());
        }
    }
    eprintln!(
        "--legs measured: PMLS places {at} {far:.4} m from hedgehog stations (the largest difference)"
    );
    assert!(far > 0.02, "the loops misclose by centimetres: {far}");

    // The same splays, shot for shot, in both, and as the log has them.
    assert_eq!(got.splays, raw.splays);
    assert_eq!(got.splays, logged_splays(&db));
    assert_eq!(got.splays.values().map(BTreeSet::len).sum::<usize>(), 42);

    // `hedgehog check` says, per station, how far PMLS would place it from
    // a measured export, where that is over 3 cm, and nowhere else.
    let (_, out, err) = hedgehog(&["check", "--db", db.to_str().unwrap(), "--all", "--json"]);
    let notes: BTreeMap<String, f64> = out
        .lines()
        .map(|l| serde_json::from_str::<serde_json::Value>(l).unwrap())
        .filter(|v| v["kind"] == "pmls")
        .map(|v| {
            let s = v["stations"][0].as_str().unwrap().to_string();
            let m = v["message"].as_str().unwrap();
            assert!(
                m.contains(&format!("PMLS will place {s} "))
                    && m.contains("unless the export closes the loops"),
                "{m}"
            );
            (s, v["pmls_off_m"].as_f64().unwrap())
        })
        .collect();
    assert!(!notes.is_empty(), "{out}{err}");
    for (name, p) in &want {
        let d = distance(*p, raw.stations[name]);
        match notes.get(name) {
            Some(off) => assert!(
                (off - d).abs() < 0.001,
                "{name}: check says {off}, PMLS {d}"
            ),
            None => assert!(d <= 0.03 + 0.001, "{name} is {d} m off and has no note"),
        }
    }
    assert!(notes.contains_key(&at), "{at} is the farthest: {notes:?}");
    let (_, text, _) = hedgehog(&["check", "--db", db.to_str().unwrap(), "--all"]);
    assert!(
        text.lines().any(|l| l.starts_with("pmls ")
            && l.contains(&format!("PMLS will place {at} {far:.2} m from here"))),
        "{text}"
    );
}

#[test]
fn legs_is_for_the_pmls_export_only() {
    let dir = temp("pmls-legs-option");
    let db = loop_survey(&dir);
    let (code, out, err) = hedgehog(&[
        "export",
        "--db",
        db.to_str().unwrap(),
        "--all",
        "--format",
        "survex",
        "--legs",
        "measured",
        "--out",
        dir.join("x.svx").to_str().unwrap(),
    ]);
    assert_ne!(code, 0, "{out}");
    assert!(err.contains("--legs is for --format pmls"), "{err}");
    assert!(!dir.join("x.svx").exists());
    let (code, _, err) = hedgehog(&[
        "export",
        "--db",
        db.to_str().unwrap(),
        "--format",
        "pmls",
        "--legs",
        "closed",
        "--out",
        dir.join("p").to_str().unwrap(),
    ]);
    assert_ne!(code, 0);
    assert!(err.contains("adjusted or measured"), "{err}");
}

/// The rows of a PMLS trip file as numbers: from, to, distance, azimuth,
/// inclination (not the shot id: the station log numbers shots its own
/// way).
fn rows(text: &str) -> Vec<(String, String, f64, f64, f64)> {
    text.lines()
        .map(|l| {
            let f: Vec<&str> = l.split('|').collect();
            (
                f[2].to_string(),
                f[3].to_string(),
                f[4].parse().unwrap(),
                f[5].parse().unwrap(),
                f[6].parse().unwrap(),
            )
        })
        .collect()
}

#[test]
fn a_survey_with_no_loop_is_exported_as_before_but_for_the_comment() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/v2-two-trip-survey");
    let dir = temp("pmls-no-loop");
    let db = dir.join("v2.sqlite");
    let (code, out, err) = hedgehog(&[
        "import",
        "--db",
        db.to_str().unwrap(),
        "--format",
        "pmls",
        src.join("main.csv").to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{out}{err}");
    let out = dir.join("pmls");
    let said = export(&db, &out, &[]);
    assert!(said.contains("legs adjusted: 0 of 5 legs"), "{said}");
    // main.csv as the export wrote it before, the comment aside.
    let main = std::fs::read_to_string(out.join("main.csv")).unwrap();
    assert_eq!(
        main,
        "id|name|day|team|comment|declination|init_station\n\
         1|day 1|2026.01.10|A B|legs adjusted: each leg PMLS places a station from is the vector between its stations as Hedgehog places them, loops closed (the readings are in the station log and the survey-tool exports)|2|0\n\
         2|day 2|2026.01.11|C D||2.5|\n"
    );
    // Every row of the survey, as read, in the order read.
    for id in ["1", "2"] {
        let want = rows(&std::fs::read_to_string(src.join(format!("{id}.csv"))).unwrap());
        let got = rows(&std::fs::read_to_string(out.join(format!("{id}.csv"))).unwrap());
        assert_eq!(got, want, "{id}.csv");
    }
    // And PMLS places its stations where Hedgehog does.
    let want = stations(&db);
    let got = pmls_read(&out);
    for (name, p) in &want {
        assert!(distance(*p, got.stations[name]) < 0.001, "{name}");
    }
}

/// What `dump3d` says a `.3d` file's named stations are.
fn dump3d(dir: &Path, file: &Path) -> BTreeMap<String, Position> {
    let o = Command::new("dump3d")
        .arg(file)
        .current_dir(dir)
        .output()
        .unwrap_or_else(|e| panic!("dump3d could not be run ({e}): apt-get install survex"));
    assert!(o.status.success());
    let mut out = BTreeMap::new();
    for line in String::from_utf8_lossy(&o.stdout).lines() {
        let (Some(("NODE", rest)), Some((_, name))) = (line.split_once(' '), line.split_once('['))
        else {
            continue;
        };
        let name = name.split(']').next().unwrap();
        if name.is_empty() {
            continue;
        }
        let w: Vec<f64> = rest
            .split_whitespace()
            .take(3)
            .map(|x| x.parse().unwrap())
            .collect();
        let local = name.rsplit('.').next().unwrap();
        out.insert(
            hedgehog::export::unescape_name(local).unwrap(),
            [w[0], w[1], w[2]],
        );
    }
    out
}

fn run(dir: &Path, tool: &str, args: &[&str]) -> String {
    let o = Command::new(tool)
        .args(args)
        .current_dir(dir)
        .output()
        .unwrap_or_else(|e| {
            panic!("{tool} could not be run ({e}): apt-get install survex therion")
        });
    let text =
        String::from_utf8_lossy(&o.stdout).into_owned() + &String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{tool} failed:\n{text}");
    text
}

#[test]
fn survex_and_therion_keep_the_measured_legs_and_cavern_places_them_where_hedgehog_does() {
    let dir = temp("pmls-tools");
    let db = loop_survey(&dir);
    let want = stations(&db);
    // Every leg shot's reading is in both files, as read.
    let s = Store::open_read_only(&db).unwrap();
    let legs: Vec<_> = s
        .all_shots()
        .unwrap()
        .into_iter()
        .filter(|r| r.to_station.is_some() && r.to_station != r.from_station)
        .collect();
    assert_eq!(legs.len(), 24);
    for (format, file) in [("survex", "cave.svx"), ("therion", "cave.th")] {
        let path = dir.join(file);
        let (code, out, err) = hedgehog(&[
            "export",
            "--db",
            db.to_str().unwrap(),
            "--all",
            "--format",
            format,
            "--out",
            path.to_str().unwrap(),
        ]);
        assert_eq!(code, 0, "{out}{err}");
        let text = std::fs::read_to_string(&path).unwrap();
        for r in &legs {
            let reading = format!("{}", r.distance_m);
            let az = format!("{}", r.azimuth_deg);
            assert!(
                text.lines().any(|l| {
                    let w: Vec<&str> = l.split_whitespace().collect();
                    w.contains(&reading.as_str()) && w.contains(&az.as_str())
                }),
                "{format}: the leg shot {} {} {} is not in the file",
                r.distance_m,
                r.azimuth_deg,
                r.inclination_deg
            );
        }
    }
    run(
        &dir,
        "cavern",
        &[
            "-o",
            dir.to_str().unwrap(),
            dir.join("cave.svx").to_str().unwrap(),
        ],
    );
    let cave = dump3d(&dir, &dir.join("cave.3d"));
    let mut worst = 0.0f64;
    for (name, p) in &want {
        let q = cave
            .get(name)
            .unwrap_or_else(|| panic!("cavern has no {name}: {cave:?}"));
        let d = distance(*p, *q);
        worst = worst.max(d);
        assert!(d <= 0.02, "cavern puts {name} at {q:?}, hedgehog at {p:?}");
    }
    eprintln!("cavern: every station within {worst:.4} m of hedgehog stations");
    std::fs::write(
        dir.join("thconfig"),
        format!(
            "source {}\nexport model -fmt survex -o {}\n",
            dir.join("cave.th").display(),
            dir.join("therion.3d").display()
        ),
    )
    .unwrap();
    run(&dir, "therion", &["thconfig"]);
    let model = dump3d(&dir, &dir.join("therion.3d"));
    for (name, p) in &want {
        let q = model
            .get(name)
            .unwrap_or_else(|| panic!("therion has no {name}: {model:?}"));
        assert!(
            distance(*p, *q) <= 0.02,
            "therion puts {name} at {q:?}, hedgehog at {p:?}"
        );
    }
}

/// Where `main.csv`'s comment says PMLS's origin is, if it says.
fn said_origin(comment: &str) -> Position {
    let at = comment
        .split(", at east ")
        .nth(1)
        .unwrap_or_else(|| panic!("{comment}"));
    let w: Vec<&str> = at.split_whitespace().collect();
    assert_eq!((w[1], w[3]), ("north", "up"), "{comment}");
    [w[0], w[2], w[4]].map(|x| x.parse().unwrap())
}

#[test]
fn a_georeferenced_cave_and_a_trip_alone_are_placed_where_hedgehog_does() {
    let dir = temp("pmls-georef");
    let db = loop_survey(&dir);
    let (code, out, err) = hedgehog(&[
        "station",
        "--db",
        db.to_str().unwrap(),
        "--fix",
        "2",
        "650000.5",
        "250000.25",
        "400",
    ]);
    assert_eq!(code, 0, "{out}{err}");
    let want = stations(&db);
    assert!((want["2"][0] - 650000.5).abs() < 1e-4, "{want:?}");
    // The whole cave: PMLS's frame is the cave's moved so that 0 is at its
    // origin, and the comment says by how much.
    let all = dir.join("all");
    export(&db, &all, &[]);
    let got = pmls_read(&all);
    let origin = said_origin(&got.comments[0]);
    for (name, p) in &want {
        let q = got.stations[name];
        let d = distance(*p, [0, 1, 2].map(|k| q[k] + origin[k]));
        assert!(d < 0.001, "{name}: PMLS {q:?} + {origin:?}, hedgehog {p:?}");
    }
    // One trip: the stations it shares with the other (1 and 2) tied to 0
    // where the cave has them, the rest from them.
    let east = dir.join("east");
    let (code, text, err) = hedgehog(&[
        "export",
        "--db",
        db.to_str().unwrap(),
        "--trip",
        "east",
        "--format",
        "pmls",
        "--out",
        east.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{text}{err}");
    let got = pmls_read(&east);
    let origin = said_origin(&got.comments[0]);
    for name in ["1", "2", "4", "5", "6"] {
        let (p, q) = (want[name], got.stations[name]);
        let d = distance(p, [0, 1, 2].map(|k| q[k] + origin[k]));
        assert!(d < 0.001, "{name}: PMLS {q:?} + {origin:?}, hedgehog {p:?}");
    }
    assert!(!got.stations.contains_key("3"), "3 is not in trip east");
}
