//! The exports read by the real tools: Survex's `cavern` (and `dump3d` to
//! read its `.3d`), Therion, and Python's `trimesh` and `laspy`, which
//! `.ci/run` installs. A missing tool fails the test with a message saying
//! which one and how to install it: a test that skips when the tool is
//! missing would pass when the feature is missing.
//!
//! Station positions are compared with Hedgehog's own (what `hedgehog
//! stations` prints) to 0.01 m; the `.3d` files hold centimetres.

mod export_support;

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

use export_support::*;
use hedgehog::export::{Format, Selection, export, unescape_name};
use hedgehog::geometry::hedgehog::Hedgehogs;
use hedgehog::geometry::turtle::Turtle;
use hedgehog::store::Store;

/// Runs a tool, failing clearly when it is not installed.
fn run(dir: &Path, tool: &str, args: &[&str]) -> String {
    let out = match Command::new(tool).args(args).current_dir(dir).output() {
        Ok(o) => o,
        Err(e) => panic!(
            "{tool} could not be run ({e}): it is not installed. `.ci/run` installs it \
             (apt-get install survex therion; pip install trimesh scipy laspy)"
        ),
    };
    let text =
        String::from_utf8_lossy(&out.stdout).into_owned() + &String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{tool} {args:?} failed:\n{text}");
    text
}

/// What a `.3d` file holds, as `dump3d` prints it.
struct Model {
    /// Named stations: name (after the survey prefix, unescaped) → position.
    stations: BTreeMap<String, [f64; 3]>,
    /// Anonymous stations.
    anonymous: usize,
    /// Legs flagged splay.
    splays: usize,
}

fn dump3d(dir: &Path, file: &Path, prefix: Option<&str>) -> Model {
    let text = run(dir, "dump3d", &[file.to_str().unwrap()]);
    let mut m = Model {
        stations: BTreeMap::new(),
        anonymous: 0,
        splays: 0,
    };
    for line in text.lines() {
        let Some((head, rest)) = line.split_once('[') else {
            continue;
        };
        let Some((name, flags)) = rest.split_once(']') else {
            continue;
        };
        let w: Vec<&str> = head.split_whitespace().collect();
        match w.first() {
            Some(&"NODE") => {
                if name.is_empty() {
                    m.anonymous += 1;
                    continue;
                }
                let p = [1, 2, 3].map(|k| w[k].parse::<f64>().unwrap());
                let local = match prefix {
                    Some(pre) => name
                        .strip_prefix(pre)
                        .and_then(|n| n.strip_prefix('.'))
                        .unwrap_or_else(|| panic!("{name} outside survey {pre}")),
                    None => name,
                };
                let n = unescape_name(local).unwrap_or_else(|| panic!("{local} does not unescape"));
                m.stations.insert(n, p);
            }
            Some(&"LINE") if flags.split_whitespace().any(|f| f == "SPLAY") => m.splays += 1,
            _ => {}
        }
    }
    m
}

fn cavern(dir: &Path, file: &Path) -> (String, PathBuf) {
    let text = run(
        dir,
        "cavern",
        &["-o", dir.to_str().unwrap(), file.to_str().unwrap()],
    );
    assert!(
        !text
            .lines()
            .any(|l| l.contains(": error:") || l.contains("error(s)")),
        "cavern reported errors:\n{text}"
    );
    let stem = file.file_stem().unwrap().to_str().unwrap();
    (text, dir.join(format!("{stem}.3d")))
}

fn therion(dir: &Path, th: &Path) -> PathBuf {
    let out = dir.join("therion.3d");
    std::fs::write(
        dir.join("thconfig"),
        format!(
            "source {}\nexport model -fmt survex -o {}\n",
            th.display(),
            out.display()
        ),
    )
    .unwrap();
    let text = run(dir, "therion", &["thconfig"]);
    // Its summary says "average loop error"; its errors say "error --".
    assert!(
        !text
            .lines()
            .any(|l| l.contains("error --") || l.starts_with("therion: error")),
        "therion reported errors:\n{text}"
    );
    out
}

fn assert_close(
    what: &str,
    want: &BTreeMap<String, [f64; 3]>,
    got: &BTreeMap<String, [f64; 3]>,
    tolerance: f64,
) {
    let mut worst = 0.0f64;
    for (name, p) in want {
        let q = got
            .get(name)
            .unwrap_or_else(|| panic!("{what}: station {name:?} missing; it has {:?}", got.keys()));
        let d = (0..3).map(|k| (p[k] - q[k]).powi(2)).sum::<f64>().sqrt();
        worst = worst.max(d);
        assert!(
            d <= tolerance,
            "{what}: station {name:?} at {q:?}, Hedgehog has {p:?} ({d:.4} m off)"
        );
    }
    eprintln!("{what}: {} stations, worst {worst:.4} m", want.len());
}

fn splays_in(db: &Path, trip: &str) -> usize {
    trip_shots(db, trip)
        .iter()
        .filter(|s| s.1.is_none())
        .count()
}

/// Exports a trip to Survex and Therion; checks both against Hedgehog and
/// each other.
fn survex_and_therion(dir: &Path, db: &Path, trip: &str, survey: &str) {
    let svx = dir.join(format!("{survey}.svx"));
    export(
        db,
        &Selection::Trip(trip.into()),
        Format::Survex,
        &svx,
        false,
    )
    .unwrap();
    let (log, file) = cavern(dir, &svx);
    let cave = dump3d(dir, &file, Some(survey));
    let want = coordinates(db, trip);
    assert_close(&format!("cavern {trip}"), &want, &cave.stations, 0.01);
    // Every station the shots name, no other (stations with no leg too).
    let named: std::collections::BTreeSet<String> = trip_shots(db, trip)
        .into_iter()
        .flat_map(|s| std::iter::once(s.0).chain(s.1))
        .collect();
    assert_eq!(
        cave.stations
            .keys()
            .cloned()
            .collect::<std::collections::BTreeSet<_>>(),
        named,
        "{log}"
    );
    let splays = splays_in(db, trip);
    assert_eq!(cave.splays, splays, "every splay a splay leg");
    assert_eq!(cave.anonymous, splays, "every splay its own wall point");

    let th = dir.join(format!("{survey}.th"));
    export(
        db,
        &Selection::Trip(trip.into()),
        Format::Therion,
        &th,
        false,
    )
    .unwrap();
    let model = dump3d(dir, &therion(dir, &th), Some(survey));
    assert_eq!(model.splays, splays);
    assert_eq!(model.stations.len(), cave.stations.len());
    for (name, p) in &cave.stations {
        let q = model.stations[name];
        assert!(
            (0..3).all(|k| (p[k] - q[k]).abs() <= 0.01 + 1e-9),
            "therion puts {name:?} at {q:?}, cavern at {p:?}"
        );
    }
    assert_close(&format!("therion {trip}"), &want, &model.stations, 0.01);
}

#[test]
fn cavern_and_therion_place_the_ferenc_stations_where_hedgehog_does() {
    let dir = temp("tools-ferenc");
    let db = ferenc_db(&dir);
    survex_and_therion(&dir, &db, "ferenc", "ferenc");
}

#[test]
fn cavern_and_therion_place_the_synthetic_cave_with_its_declination() {
    let dir = temp("tools-synthetic");
    let (db, _) = synthetic_db(&dir);
    survex_and_therion(&dir, &db, "synthetic", "synthetic");
    // The declination is applied by the tools, not baked into the readings.
    let svx = std::fs::read_to_string(dir.join("synthetic.svx")).unwrap();
    assert!(svx.contains("*declination 4.5 degrees"));
    assert!(svx.contains("*date 2024.05.03") && svx.contains("*team \"B. Caver\""));
    assert!(svx.contains("*instrument insts \"DistoX2 (simulated)\""));
}

#[test]
fn dotted_cased_and_spaced_names_and_dash_splays_survive_cavern_and_therion() {
    let dir = temp("tools-awkward");
    let db = awkward_db(&dir);
    survex_and_therion(&dir, &db, "Awkward names", "Awkward_names");
    let cave = dump3d(&dir, &dir.join("Awkward_names.3d"), Some("Awkward_names"));
    for n in ["1.10", "2.601", "A1", "a1", "-1", "Plöm 2"] {
        assert!(
            cave.stations.contains_key(n),
            "{n} in {:?}",
            cave.stations.keys()
        );
    }
    assert_ne!(
        cave.stations["A1"], cave.stations["a1"],
        "A1 and a1 are two stations"
    );
    assert_eq!(
        cave.anonymous, 5,
        "three splays to - are three points at A1, two at Plöm 2"
    );
}

#[test]
fn a_backsight_shot_is_written_from_the_station_it_was_read_at() {
    let dir = temp("tools-backsight");
    let db = awkward_db(&dir);
    // An X310 shot with its reverse bit: read at -1 toward a1.
    let conn = rusqlite::Connection::open(&db).unwrap();
    let n = conn
        .execute("UPDATE shots SET backsight = 1 WHERE distance_m = 2.5", [])
        .unwrap();
    assert_eq!(n, 1);
    drop(conn);
    let svx = dir.join("b.svx");
    export(&db, &Selection::All, Format::Survex, &svx, false).unwrap();
    let text = std::fs::read_to_string(&svx).unwrap();
    assert!(text.lines().any(|l| l == "-1 a1 2.5 300 30"), "{text}");
    let (_, file) = cavern(&dir, &svx);
    let cave = dump3d(&dir, &file, Some("Awkward_names"));
    assert_close(
        "backsight",
        &coordinates(&db, "Awkward names"),
        &cave.stations,
        0.01,
    );
}

#[test]
fn cavern_reads_the_compass_export() {
    let dir = temp("tools-compass");
    let (db, _) = synthetic_db(&dir);
    let mut cases = vec![(db, "synthetic", 0.01)];
    // Compass files carry no error model: cavern weighs them with its own
    // instrument errors, so ferenc's loops close a little differently.
    {
        let f = ferenc_db(&dir);
        cases.push((f, "ferenc", 0.05));
    }
    for (db, trip, tolerance) in cases {
        let dat = dir.join(format!("{trip}.dat"));
        export(
            &db,
            &Selection::Trip(trip.into()),
            Format::Compass,
            &dat,
            false,
        )
        .unwrap();
        let (_, file) = cavern(&dir, &dat);
        let cave = dump3d(&dir, &file, None);
        // Survex 1.4.4 reads no splay flag (S) in a .dat, so the splays are
        // legs to their <from>~<k> stations.
        let splays = splays_in(&db, trip);
        let splay_stations = cave.stations.keys().filter(|n| n.contains('~')).count();
        assert_eq!(splay_stations, splays, "{trip}");
        let want = coordinates(&db, trip);
        // No fixed point in a .dat: compare relative to Hedgehog's origin.
        let origin = want
            .iter()
            .find(|(_, p)| **p == [0.0; 3])
            .unwrap()
            .0
            .clone();
        let o = cave.stations[&origin];
        let got: BTreeMap<String, [f64; 3]> = cave
            .stations
            .iter()
            .filter(|(n, _)| !n.contains('~'))
            .map(|(n, p)| (n.clone(), [0, 1, 2].map(|k| p[k] - o[k])))
            .collect();
        assert_eq!(got.len(), want.len(), "{trip}: {:?}", got.keys());
        assert_close(&format!("compass {trip}"), &want, &got, tolerance);
    }
}

const TRIMESH: &str = r#"
import os
for folder in sys.argv[1:]:
    for name in sorted(os.listdir(folder)):
        m = trimesh.load(os.path.join(folder, name), force="mesh")
        print(folder, name, m.is_watertight, m.is_winding_consistent, repr(float(m.volume)), len(m.faces))
"#;

/// Turtles of a trip by station, with Hedgehog's volumes.
fn turtle_volumes(db: &Path, trip: &str) -> BTreeMap<String, f64> {
    let mut s = Store::open_read_only(db).unwrap();
    let t = s.trip_by_name(trip).unwrap().unwrap();
    let hh = Hedgehogs::from_snapshot(&hedgehog::cave::snapshot(&mut s, Some(t.id)).unwrap());
    hh.stations
        .values()
        .filter_map(|h| Turtle::new(h).ok())
        .filter(|t| t.is_closed())
        .map(|t| (t.station.clone(), t.volume()))
        .collect()
}

#[test]
fn every_turtle_mesh_is_watertight_in_trimesh_with_our_volume() {
    let dir = temp("tools-turtles");
    let (db, _) = synthetic_db(&dir);
    let mut cases = vec![(db, "synthetic")];
    {
        let f = ferenc_db(&dir);
        cases.push((f, "ferenc"));
    }
    // One Python run for every folder (importing trimesh takes a second).
    let mut volumes = BTreeMap::new();
    let mut folders = Vec::new();
    for (db, trip) in &cases {
        let v = turtle_volumes(db, trip);
        assert!(v.len() >= 8, "{trip}: {} turtles", v.len());
        for f in [Format::TurtlesPly, Format::TurtlesObj, Format::TurtlesStl] {
            let out = dir.join(format!("{trip}-{}", f.name()));
            let s = export(db, &Selection::Trip(trip.to_string()), f, &out, false).unwrap();
            assert_eq!(s.files.len(), v.len(), "one file per closed turtle");
            folders.push(out);
        }
        volumes.insert(trip.to_string(), v);
    }
    let args: Vec<&str> = folders.iter().map(|p| p.to_str().unwrap()).collect();
    let text = python(&dir, TRIMESH, &args);
    let mut seen = 0;
    for line in text.lines() {
        let w: Vec<&str> = line.split(' ').collect();
        let (folder, file, watertight, winding, volume) = (w[0], w[1], w[2], w[3], w[4]);
        let (stem, _) = file.rsplit_once('.').unwrap();
        let station = unescape_name(stem).unwrap();
        assert_eq!(watertight, "True", "{folder}/{file} is not watertight");
        assert_eq!(winding, "True", "{folder}/{file}");
        let v: f64 = volume.parse().unwrap();
        let trip = Path::new(folder)
            .file_name()
            .unwrap()
            .to_str()
            .unwrap()
            .split('-')
            .next()
            .unwrap();
        let want = volumes[trip][&station];
        let tol = if folder.ends_with("stl") { 1e-5 } else { 1e-9 };
        assert!(
            (v - want).abs() <= tol * want.abs().max(1.0),
            "{folder}/{file}: trimesh volume {v}, Hedgehog {want}"
        );
        seen += 1;
    }
    let total: usize = volumes.values().map(|v| v.len()).sum();
    assert_eq!(seen, 3 * total, "{text}");
}

const LASPY: &str = r#"
las = laspy.read(sys.argv[1])
h = las.header
print(h.point_count, h.version, h.point_format.id, *h.scales, *h.mins, *h.maxs)
for x, y, z in list(zip(las.x, las.y, las.z))[:5]:
    print(repr(float(x)), repr(float(y)), repr(float(z)))
"#;

#[test]
fn laspy_reads_the_las_point_cloud() {
    let dir = temp("tools-las");
    let (db, _) = synthetic_db(&dir);
    let out = dir.join("points.las");
    let s = export(&db, &Selection::All, Format::PointsLas, &out, false).unwrap();
    let text = python(&dir, LASPY, &[out.to_str().unwrap()]);
    let mut lines = text.lines();
    let head: Vec<&str> = lines.next().unwrap().split(' ').collect();
    assert_eq!(head[0].parse::<usize>().unwrap(), s.splays);
    assert_eq!((head[1], head[2]), ("1.2", "0"));
    let mut store = Store::open_read_only(&db).unwrap();
    let t = store.trip_by_name("synthetic").unwrap().unwrap();
    let hh = Hedgehogs::from_snapshot(&hedgehog::cave::snapshot(&mut store, Some(t.id)).unwrap());
    let ends: Vec<[f64; 3]> = hh
        .stations
        .values()
        .flat_map(|h| h.endpoints().map(|e| e.to_array()).collect::<Vec<_>>())
        .collect();
    for (line, e) in lines.zip(&ends) {
        let p: Vec<f64> = line.split(' ').map(|x| x.parse().unwrap()).collect();
        for k in 0..3 {
            assert!((p[k] - e[k]).abs() <= 0.00005 + 1e-9, "{p:?} vs {e:?}");
        }
    }
}

#[test]
fn pieces_not_joined_by_legs_sit_where_hedgehog_puts_them_in_every_tool() {
    let dir = temp("tools-pieces");
    let db = pieces_db(&dir);
    let want = coordinates(&db, "pieces");
    assert_eq!(want["A"], [0.0; 3]);
    assert_eq!(
        want["C"], [0.0; 3],
        "each untied piece starts at the origin of its own frame"
    );
    assert_eq!(
        want["E"], [0.0; 3],
        "E has no leg: an untied piece of its own"
    );
    survex_and_therion(&dir, &db, "pieces", "pieces");
    let cave = dump3d(&dir, &dir.join("pieces.3d"), Some("pieces"));
    assert_eq!(
        cave.stations["E"], [0.0; 3],
        "fixed at 0, 0, 0 so that cavern reads it"
    );
    let svx = std::fs::read_to_string(dir.join("pieces.svx")).unwrap();
    assert!(
        svx.contains("; zero-shot (wall normal) at B: 0 90 0"),
        "{svx}"
    );
    // The untied pieces' first stations are fixed at 0, 0, 0 (cavern
    // refuses a piece with no fixed station), each saying that this is no
    // place in the cave.
    for line in ["*fix A 0 0 0", "*fix C 0 0 0", "*fix E 0 0 0"] {
        assert!(svx.lines().any(|l| l == line), "{line:?} in\n{svx}");
    }
    assert!(
        svx.contains("; C is the first station of an untied piece")
            && svx.contains("where it lies in the cave is unknown"),
        "{svx}"
    );
    let th = std::fs::read_to_string(dir.join("pieces.th")).unwrap();
    assert!(
        th.contains("    # C is the first station of an untied piece")
            && th.contains("    fix C 0 0 0"),
        "{th}"
    );

    let dat = dir.join("pieces.dat");
    export(&db, &Selection::All, Format::Compass, &dat, false).unwrap();
    let (_, file) = cavern(&dir, &dat);
    let got = dump3d(&dir, &file, None).stations;
    let o = got["A"];
    for (name, p) in want.iter().chain([(&"E".to_string(), &[0.0; 3])]) {
        let q = got[name];
        let d = (0..3)
            .map(|k| (p[k] - (q[k] - o[k])).powi(2))
            .sum::<f64>()
            .sqrt();
        assert!(d <= 0.01, "compass: {name} at {q:?}, Hedgehog {p:?}");
    }
}

const POINTS: &str = r#"
for path in sys.argv[1:]:
    m = trimesh.load(path)
    v = m.vertices
    print(type(m).__name__, len(v), *[repr(float(x)) for x in v[0]], *[repr(float(x)) for x in v[-1]])
"#;

#[test]
fn trimesh_reads_the_hedgehog_and_point_sets() {
    let dir = temp("tools-points");
    let (db, _) = synthetic_db(&dir);
    let off = dir.join("hedgehogs.off");
    let ply = dir.join("points.ply");
    export(&db, &Selection::All, Format::HedgehogsOff, &off, false).unwrap();
    let s = export(&db, &Selection::All, Format::PointsPly, &ply, false).unwrap();
    let text = python(
        &dir,
        POINTS,
        &[off.to_str().unwrap(), ply.to_str().unwrap()],
    );
    let mut store = Store::open_read_only(&db).unwrap();
    let t = store.trip_by_name("synthetic").unwrap().unwrap();
    let hh = Hedgehogs::from_snapshot(&hedgehog::cave::snapshot(&mut store, Some(t.id)).unwrap());
    // OFF: each station, then its splay ends, in station order.
    let mut off_points: Vec<[f64; 3]> = Vec::new();
    for h in hh.stations.values() {
        off_points.push(h.position.to_array());
        off_points.extend(h.endpoints().map(|e| e.to_array()));
    }
    let ends: Vec<[f64; 3]> = hh
        .stations
        .values()
        .flat_map(|h| h.endpoints().map(|e| e.to_array()).collect::<Vec<_>>())
        .collect();
    let lines: Vec<Vec<&str>> = text.lines().map(|l| l.split(' ').collect()).collect();
    assert_eq!(lines.len(), 2, "{text}");
    for (line, points) in lines.iter().zip([&off_points, &ends]) {
        assert_eq!(line[1].parse::<usize>().unwrap(), points.len(), "{text}");
        let first: Vec<f64> = line[2..5].iter().map(|x| x.parse().unwrap()).collect();
        let last: Vec<f64> = line[5..8].iter().map(|x| x.parse().unwrap()).collect();
        for k in 0..3 {
            assert!((first[k] - points[0][k]).abs() < 1e-9, "{text}");
            assert!(
                (last[k] - points[points.len() - 1][k]).abs() < 1e-9,
                "{text}"
            );
        }
    }
    assert_eq!(lines[1][0], "PointCloud");
    assert_eq!(ends.len(), s.splays);
}
