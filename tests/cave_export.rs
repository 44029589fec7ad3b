//! `hedgehog export` of a cave of several trips, read by the real tools:
//! `--all` to Survex and Therion is one connected cave in cavern and
//! therion with Hedgehog's positions, `--trip` places its shots where the
//! cave does, Compass and PMLS hold every trip under the same station
//! names, turtles are one file per station of the cave. The caves: ferenc
//! split into two trips (as `tests/cave.rs` splits it) and the Polygon
//! example with its PMLS hedgehogs, from `testdata/` (a missing file
//! fails the test, naming it). A missing tool fails
//! the test, saying which: a test that skips then would pass without the
//! feature.
//!
//! cavern's `.3d` holds centimetres: positions are compared with what
//! `hedgehog stations` prints to half a centimetre on each axis (the
//! rounding of the two).

#![cfg(target_os = "linux")]

use std::collections::{BTreeMap, BTreeSet, VecDeque};
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

mod testdata_support;

use hedgehog::export::unescape_name;
use testdata_support::testdata;

type Positions = BTreeMap<String, [f64; 3]>;

/// Half the centimetre a `.3d` file rounds to, plus half the 0.1 mm
/// `hedgehog stations` rounds to, plus float noise.
const CM_ROUNDING: f64 = 0.005 + 0.00005 + 1e-9;

fn temp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!(
        "hedgehog-cave-export-{}-{name}",
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn hedgehog(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_hedgehog"))
        .args(args)
        .output()
        .unwrap()
}

fn text(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned() + &String::from_utf8_lossy(&o.stderr)
}

fn import(db: &Path, format: &str, path: &Path) {
    let out = hedgehog(&[
        "import",
        "--db",
        db.to_str().unwrap(),
        "--format",
        format,
        path.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "import {}: {}",
        path.display(),
        text(&out)
    );
}

/// `hedgehog export --db db <selection…> --format f --out out`; its output.
fn export(db: &Path, selection: &[&str], format: &str, out: &Path) -> String {
    let mut args = vec!["export", "--db", db.to_str().unwrap()];
    args.extend_from_slice(selection);
    args.extend_from_slice(&["--format", format, "--out", out.to_str().unwrap()]);
    let o = hedgehog(&args);
    assert!(o.status.success(), "export {args:?}: {}", text(&o));
    text(&o)
}

/// `hedgehog stations` (of one trip, or the whole cave) as a map, and
/// what it said on stderr.
fn stations(db: &Path, trip: Option<&str>) -> (Positions, String) {
    let mut args = vec!["stations", "--db", db.to_str().unwrap()];
    if let Some(t) = trip {
        args.extend_from_slice(&["--trip", t]);
    }
    let out = hedgehog(&args);
    assert!(out.status.success(), "{}", text(&out));
    let mut m = BTreeMap::new();
    for line in String::from_utf8_lossy(&out.stdout).lines().skip(1) {
        // trip,station,east,north,up,piece: names may hold commas, the
        // last four fields do not.
        let f: Vec<&str> = line.rsplitn(5, ',').collect();
        let p = [f[3], f[2], f[1]].map(|v| v.parse::<f64>().unwrap());
        let name = f[4].split_once(',').unwrap().1.to_string();
        assert!(m.insert(name.clone(), p).is_none(), "{name} listed twice");
    }
    (m, String::from_utf8_lossy(&out.stderr).into_owned())
}

/// Runs a tool in `dir`, failing clearly when it is not installed.
fn run(dir: &Path, tool: &str, args: &[&str]) -> String {
    let out = match Command::new(tool).args(args).current_dir(dir).output() {
        Ok(o) => o,
        Err(e) => panic!(
            "{tool} could not be run ({e}): it is not installed. `.ci/run` installs it \
             (apt-get install survex therion)"
        ),
    };
    let t = text(&out);
    assert!(out.status.success(), "{tool} {args:?} failed:\n{t}");
    t
}

/// cavern on a file: its log (checked for errors, for stations not
/// attached to a fixed one, and with `one_network` for a network in
/// pieces) and the `.3d` it wrote.
fn cavern(dir: &Path, file: &Path, one_network: bool) -> (String, PathBuf) {
    let log = run(
        dir,
        "cavern",
        &["-o", dir.to_str().unwrap(), file.to_str().unwrap()],
    );
    assert!(
        !log.lines().any(|l| l.contains(": error:")),
        "cavern reported errors:\n{log}"
    );
    for apart in ["not all connected", "not attached to a fixed point"] {
        assert!(!log.contains(apart), "cavern: {apart}:\n{log}");
    }
    if one_network {
        assert!(
            !log.contains("connected components"),
            "cavern reads several networks:\n{log}"
        );
    }
    let stem = file.file_stem().unwrap().to_str().unwrap();
    (log, dir.join(format!("{stem}.3d")))
}

/// therion on a `.th`: the `.3d` of its model.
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
    let log = run(dir, "therion", &["thconfig"]);
    assert!(
        !log.lines()
            .any(|l| l.contains("error --") || l.starts_with("therion: error")),
        "therion reported errors:\n{log}"
    );
    out
}

/// The named stations of a `.3d` (as `dump3d` prints them), by their
/// station log names: the survey prefix (one of `surveys`, or none) taken
/// off and the name unescaped. A station several blocks share must be at
/// one place under each name. Also the number of anonymous (splay) points.
fn dump3d(dir: &Path, file: &Path, surveys: &[&str]) -> (Positions, usize) {
    let listing = run(dir, "dump3d", &[file.to_str().unwrap()]);
    let mut m: Positions = BTreeMap::new();
    let mut anonymous = 0;
    for line in listing.lines() {
        let Some(rest) = line.strip_prefix("NODE ") else {
            continue;
        };
        let (head, tail) = rest.split_once('[').unwrap();
        let label = tail.split_once(']').unwrap().0;
        if label.is_empty() {
            anonymous += 1;
            continue;
        }
        let w: Vec<f64> = head
            .split_whitespace()
            .map(|x| x.parse().unwrap())
            .collect();
        let p = [w[0], w[1], w[2]];
        let local = if surveys.is_empty() {
            label
        } else {
            surveys
                .iter()
                .find_map(|s| label.strip_prefix(s).and_then(|r| r.strip_prefix('.')))
                .unwrap_or_else(|| panic!("{label} is in none of the surveys {surveys:?}"))
        };
        let name = unescape_name(local).unwrap_or_else(|| panic!("{local} does not unescape"));
        if let Some(q) = m.insert(name.clone(), p) {
            assert_eq!(q, p, "{name}: two places for one station of the cave");
        }
    }
    (m, anonymous)
}

/// Every station of `want` in `got` within `tolerance` on each axis.
fn assert_close(what: &str, want: &Positions, got: &Positions, tolerance: f64) {
    let mut worst = 0.0f64;
    for (name, p) in want {
        let q = got
            .get(name)
            .unwrap_or_else(|| panic!("{what}: station {name:?} missing; it has {:?}", got.keys()));
        for k in 0..3 {
            let d = (p[k] - q[k]).abs();
            worst = worst.max(d);
            assert!(
                d <= tolerance,
                "{what}: station {name:?} at {q:?}, Hedgehog has {p:?}"
            );
        }
    }
    eprintln!("{what}: {} stations, worst axis {worst:.4} m", want.len());
}

/// ferenc's PMLS table split into two trips as `tests/cave.rs` splits it
/// (trip 2 continues from stations of trip 1, with a declination 3° more
/// and its azimuths read 3° less, so the cave is the same), and with every
/// other splay of the trip 1 stations trip 2 continues from moved into
/// trip 2: those stations have splays of both trips. Returns the
/// two-trip `main.csv` and the stations with splays of both.
fn ferenc_in_two_trips(dir: &Path) -> (PathBuf, BTreeSet<String>) {
    let src = testdata("pmls-ferenc");
    let table = std::fs::read_to_string(src.join("1.csv")).unwrap();
    let rows: Vec<Vec<String>> = table
        .lines()
        .filter(|l| !l.trim().is_empty())
        .map(|l| l.split('|').map(str::to_string).collect())
        .collect();
    let mut graph: BTreeMap<&str, BTreeSet<&str>> = BTreeMap::new();
    for r in &rows {
        if !r[3].is_empty() && r[3] != r[2] {
            graph.entry(&r[2]).or_default().insert(&r[3]);
            graph.entry(&r[3]).or_default().insert(&r[2]);
        }
    }
    let mut order = Vec::new();
    let mut seen = BTreeSet::from(["0"]);
    let mut queue = VecDeque::from(["0"]);
    while let Some(s) = queue.pop_front() {
        order.push(s);
        for n in graph.get(s).into_iter().flatten() {
            if seen.insert(*n) {
                queue.push_back(*n);
            }
        }
    }
    let first: BTreeSet<&str> = order[..order.len() / 2].iter().copied().collect();
    // Trip 1 stations with a leg into trip 2's part.
    let joins: BTreeSet<&str> = rows
        .iter()
        .filter(|r| !r[3].is_empty() && r[3] != r[2])
        .filter(|r| first.contains(r[2].as_str()) != first.contains(r[3].as_str()))
        .map(|r| {
            if first.contains(r[2].as_str()) {
                r[2].as_str()
            } else {
                r[3].as_str()
            }
        })
        .collect();
    let (mut one, mut two) = (String::new(), String::new());
    let mut both = BTreeSet::new();
    let mut alternate: BTreeMap<&str, usize> = BTreeMap::new();
    for r in &rows {
        let mut in_first =
            first.contains(r[2].as_str()) && (r[3].is_empty() || first.contains(r[3].as_str()));
        if r[3].is_empty() && joins.contains(r[2].as_str()) {
            let k = alternate.entry(&r[2]).or_default();
            *k += 1;
            if (*k).is_multiple_of(2) {
                in_first = false;
                both.insert(r[2].clone());
            }
        }
        if in_first {
            one.push_str(&format!("1|{}\n", r[1..].join("|")));
        } else {
            let az: f64 = r[5].parse().unwrap();
            let mut f = r.clone();
            f[0] = "2".into();
            f[5] = format!("{:.9}", (az - 3.0).rem_euclid(360.0));
            two.push_str(&format!("{}\n", f.join("|")));
        }
    }
    assert!(!one.is_empty() && !two.is_empty() && !both.is_empty());
    std::fs::write(dir.join("1.csv"), one).unwrap();
    std::fs::write(dir.join("2.csv"), two).unwrap();
    std::fs::write(
        dir.join("main.csv"),
        "id|name|day|team|comment|declination|init_station\n\
         1|ferenc day 1|1900.01.01|||0.0|0\n\
         2|ferenc day 2|1900.01.02|||3.0|\n",
    )
    .unwrap();
    (dir.join("main.csv"), both)
}

/// The two-trip ferenc in a station log of its own, with `hedgehog
/// stations`' positions (one connected network) and the stations with
/// splays of both trips.
fn two_trip_ferenc(dir: &Path) -> (PathBuf, Positions, BTreeSet<String>) {
    let src = dir.join("src");
    std::fs::create_dir_all(&src).unwrap();
    let (main, both) = ferenc_in_two_trips(&src);
    let db = dir.join("cave.sqlite");
    import(&db, "pmls", &main);
    let (pos, err) = stations(&db, None);
    assert!(!err.contains("not connected"), "{err}");
    assert_eq!(pos.len(), 53, "ferenc's stations");
    (db, pos, both)
}

const TRIPS: [&str; 2] = ["ferenc_day_1", "ferenc_day_2"];

#[test]
fn all_trips_to_survex_and_therion_are_one_cave_where_hedgehog_has_it() {
    let dir = temp("all-svx-th");
    let (db, want, both) = two_trip_ferenc(&dir);
    let svx = dir.join("cave.svx");
    let said = export(&db, &["--all"], "survex", &svx);
    assert!(said.contains("survex: 2 trip(s), 53 station(s)"), "{said}");
    let file = std::fs::read_to_string(&svx).unwrap();
    assert!(
        file.contains("*begin ferenc_day_1") && file.contains("*begin ferenc_day_2"),
        "one block per trip"
    );
    assert!(file.contains("*declination 3 degrees"), "day 2's own");
    for j in &both {
        let line = format!("*equate ferenc_day_1!{j} ferenc_day_2!{j}");
        assert!(file.lines().any(|l| l == line), "{line} missing");
    }
    let (log, model) = cavern(&dir, &svx, true);
    assert!(log.contains("Survey contains"), "{log}");
    let (got, anonymous) = dump3d(&dir, &model, &TRIPS);
    assert_eq!(
        got.keys().collect::<Vec<_>>(),
        want.keys().collect::<Vec<_>>(),
        "every station once"
    );
    assert_close("cavern, --all", &want, &got, CM_ROUNDING);
    assert_eq!(anonymous, 9381, "every splay of both trips a wall point");

    let th = dir.join("cave.th");
    export(&db, &["--all"], "therion", &th);
    let (got, anonymous) = dump3d(&dir, &therion(&dir, &th), &TRIPS);
    assert_eq!(got.len(), want.len());
    assert_close("therion, --all", &want, &got, CM_ROUNDING);
    assert_eq!(anonymous, 9381);
}

#[test]
fn one_trip_of_the_cave_is_placed_where_the_cave_places_it() {
    let dir = temp("one-trip");
    let (db, cave, _) = two_trip_ferenc(&dir);
    let (day2, _) = stations(&db, Some("ferenc day 2"));
    // Day 2's stations, those it shares with day 1 among them.
    let want: Positions = day2.keys().map(|n| (n.clone(), cave[n])).collect();
    let svx = dir.join("day2.svx");
    export(&db, &["--trip", "ferenc day 2"], "survex", &svx);
    let file = std::fs::read_to_string(&svx).unwrap();
    let fixes: Vec<&str> = file.lines().filter(|l| l.starts_with("*fix ")).collect();
    assert!(
        !fixes.is_empty(),
        "the stations shared with day 1 are fixed"
    );
    for f in &fixes {
        let name = unescape_name(f.split(' ').nth(1).unwrap()).unwrap();
        assert!(want.contains_key(&name), "{f}: not a station of day 2");
        assert_ne!(cave[&name], [0.0; 3], "{f}: at its cave coordinates");
    }
    assert!(
        !file.contains("*begin ferenc_day_1"),
        "day 1's shots stay out"
    );
    // Day 2's legs make pieces of their own, each fixed where it joins
    // day 1: several networks, every station attached to a fixed one.
    let (_, model) = cavern(&dir, &svx, false);
    let (got, _) = dump3d(&dir, &model, &["ferenc_day_2"]);
    assert_eq!(got.len(), want.len(), "{:?}", got.keys());
    assert_close("cavern, --trip day 2", &want, &got, CM_ROUNDING);

    let th = dir.join("day2.th");
    export(&db, &["--trip", "ferenc day 2"], "therion", &th);
    let (got, _) = dump3d(&dir, &therion(&dir, &th), &["ferenc_day_2"]);
    assert_close("therion, --trip day 2", &want, &got, CM_ROUNDING);
}

#[test]
fn compass_holds_both_trips_under_the_same_station_names() {
    let dir = temp("compass");
    let (db, want, _) = two_trip_ferenc(&dir);
    let dat = dir.join("cave.dat");
    export(&db, &["--all"], "compass", &dat);
    let file = std::fs::read_to_string(&dat).unwrap();
    assert!(file.contains("SURVEY NAME: ferencday1\r\n"), "{file:.300}");
    assert!(file.contains("SURVEY NAME: ferencday2\r\n"));
    assert!(file.contains("DECLINATION: 3  "));
    // cavern joins the two surveys by name into one network (it fixes
    // nothing itself in a .dat: compare relative to the origin). No error
    // model in a .dat: ferenc's loops close a little differently.
    // cavern counts two networks in ferenc's .dat even as one trip (with
    // its splay stations; without them, one): checked by every station
    // placed from the origin instead.
    let (_, model) = cavern(&dir, &dat, false);
    let (got, _) = dump3d(&dir, &model, &[]);
    let o = got["0"];
    let got: Positions = got
        .into_iter()
        .filter(|(n, _)| !n.contains('~'))
        .map(|(n, p)| (n, [0, 1, 2].map(|k| p[k] - o[k])))
        .collect();
    assert_eq!(got.len(), want.len(), "{:?}", got.keys());
    assert_close("compass, --all", &want, &got, 0.05);

    // One trip: Compass fixes nothing, so the stations day 2 shares with
    // day 1 are tied to the first of them by their cave-coordinate
    // difference: day 2 keeps its shape and place relative to them.
    let dat = dir.join("day2.dat");
    export(&db, &["--trip", "ferenc day 2"], "compass", &dat);
    let file = std::fs::read_to_string(&dat).unwrap();
    let ties: Vec<&str> = file.lines().filter(|l| l.contains("#|L# tie")).collect();
    assert!(!ties.is_empty(), "day 2 joins day 1 at several stations");
    let first = ties[0].split(' ').next().unwrap();
    let (_, model) = cavern(&dir, &dat, false);
    let (got, _) = dump3d(&dir, &model, &[]);
    let (day2, _) = stations(&db, Some("ferenc day 2"));
    let o = got[first];
    let got: Positions = got
        .into_iter()
        .filter(|(n, _)| !n.contains('~'))
        .map(|(n, p)| (n, [0, 1, 2].map(|k| p[k] - o[k] + want[first][k])))
        .collect();
    let want2: Positions = day2.keys().map(|n| (n.clone(), want[n])).collect();
    assert_eq!(got.len(), want2.len(), "{:?}", got.keys());
    assert_close("compass, --trip day 2", &want2, &got, 0.05);
}

#[test]
fn pockettopo_holds_both_trips_and_reads_back_to_the_same_cave() {
    let dir = temp("pockettopo");
    let (db, want, _) = two_trip_ferenc(&dir);
    let txt = dir.join("cave.txt");
    export(&db, &["--all"], "pockettopo-txt", &txt);
    let file = std::fs::read_to_string(&txt).unwrap();
    assert_eq!(file.matches("\nTRIP\n").count(), 2, "a TRIP per trip");
    assert!(file.starts_with("FIX\n0\t0\t0\t0\nTRIP\n"), "{file:.80}");
    assert!(file.contains("DECLINATION\t3\n"), "day 2's own");
    let back = dir.join("back.sqlite");
    import(&back, "pockettopo-txt", &txt);
    let (got, err) = stations(&back, None);
    assert!(!err.contains("not connected"), "{err}");
    // Our reader takes the first shot's station as the origin: compare
    // relative to 0.
    let o = got["0"];
    let got: Positions = got
        .into_iter()
        .map(|(n, p)| (n, [0, 1, 2].map(|k| p[k] - o[k])))
        .collect();
    assert_close("pockettopo, read back", &want, &got, 0.0002);
}

#[test]
fn pmls_of_one_trip_ties_its_shared_stations_where_the_cave_has_them() {
    let dir = temp("pmls-trip");
    let (db, want, _) = two_trip_ferenc(&dir);
    let out = dir.join("pmls");
    export(&db, &["--trip", "ferenc day 2"], "pmls", &out);
    let csv = std::fs::read_to_string(out.join("1.csv")).unwrap();
    // Ties from 0 first (PMLS places stations in file order, from 0).
    let ties: Vec<&str> = csv
        .lines()
        .take_while(|l| l.split('|').nth(2) == Some("0"))
        .collect();
    assert!(!ties.is_empty(), "{csv:.200}");
    let back = dir.join("back.sqlite");
    import(&back, "pmls", &out.join("main.csv"));
    let (got, _) = stations(&back, None);
    let (day2, _) = stations(&db, Some("ferenc day 2"));
    let want2: Positions = day2.keys().map(|n| (n.clone(), want[n])).collect();
    // Read back, the ties (legs of the shared stations' cave coordinates)
    // put day 2 where the cave has it, to the 0.1 mm `hedgehog stations`
    // prints (twice).
    assert_close("pmls --trip, read back", &want2, &got, 0.0002);
}

#[test]
fn turtles_are_one_file_per_station_of_the_cave() {
    let dir = temp("turtles");
    let (db, _, both) = two_trip_ferenc(&dir);
    let out = dir.join("turtles");
    export(&db, &["--all"], "turtles-ply", &out);
    let files: BTreeSet<String> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(files.len(), 38, "ferenc's 38 turtles: {files:?}");
    // Named by the station alone, each a station of the cave.
    let (cave, _) = stations(&db, None);
    for f in &files {
        let stem = f.strip_suffix(".ply").unwrap();
        assert!(!stem.contains("trip") && !stem.contains("ferenc"), "{f}");
        let station = unescape_name(stem).unwrap();
        assert!(cave.contains_key(&station), "{f}: no station {station:?}");
    }
    // A station shot on both days is one turtle of all its splays.
    let mut store = hedgehog::store::Store::open_read_only(&db).unwrap();
    let snap = hedgehog::cave::snapshot(&mut store, None).unwrap();
    for j in &both {
        let trips: BTreeSet<_> = snap.splays[j].iter().map(|s| s.trip).collect();
        assert_eq!(trips.len(), 2, "{j} has splays of both trips");
        let f = format!("{}.ply", j);
        assert!(files.contains(&f), "{f} missing");
        let bytes = std::fs::read(out.join(&f)).unwrap();
        let head = String::from_utf8_lossy(&bytes[..bytes.len().min(400)]).into_owned();
        let n = snap.splays[j]
            .iter()
            .filter(|s| s.distance_m >= 0.1)
            .count();
        assert!(
            head.contains(&format!("turtle of station {j}, {n} splays")),
            "{f}: {head}"
        );
    }
    // One trip: the turtles of the stations it uses, each whole.
    let out2 = dir.join("day2");
    export(&db, &["--trip", "ferenc day 2"], "turtles-ply", &out2);
    for j in &both {
        let a = std::fs::read(out.join(format!("{j}.ply"))).unwrap();
        let b = std::fs::read(out2.join(format!("{j}.ply"))).unwrap();
        let body = |x: &[u8]| {
            let end = x.windows(11).position(|w| w == b"end_header\n").unwrap();
            x[end..].to_vec()
        };
        assert_eq!(body(&a), body(&b), "{j}: the same whole-cave turtle");
    }
}

#[test]
fn pmls_holds_every_trip_and_reads_back_to_the_same_cave() {
    let dir = temp("pmls");
    let (db, want, _) = two_trip_ferenc(&dir);
    let out = dir.join("pmls");
    export(&db, &["--all"], "pmls", &out);
    let main = std::fs::read_to_string(out.join("main.csv")).unwrap();
    let rows: Vec<&str> = main.lines().skip(1).collect();
    assert_eq!(
        rows,
        vec![
            "1|ferenc day 1|1900.01.01||legs adjusted: each leg PMLS places a station from is the vector between its stations as Hedgehog places them, loops closed (the readings are in the station log and the survey-tool exports)|0|0",
            "2|ferenc day 2|1900.01.02|||3|"
        ],
        "{main}"
    );
    // Names as they are: day 2 goes on from day 1's stations by name.
    let day2 = std::fs::read_to_string(out.join("2.csv")).unwrap();
    let day1 = std::fs::read_to_string(out.join("1.csv")).unwrap();
    let named = |csv: &str| -> BTreeSet<String> {
        csv.lines()
            .flat_map(|l| {
                let f: Vec<&str> = l.split('|').collect();
                [f[2].to_string(), f[3].to_string()]
            })
            .filter(|n| !n.is_empty())
            .collect()
    };
    assert!(
        !named(&day1).is_disjoint(&named(&day2)),
        "the trips share stations"
    );
    let back = dir.join("back.sqlite");
    import(&back, "pmls", &out.join("main.csv"));
    let (got, err) = stations(&back, None);
    assert!(!err.contains("not connected"), "{err}");
    assert_eq!(got, want, "the same stations at the same places");
}

#[test]
fn the_polygon_example_and_its_hedgehogs_agree_with_cavern() {
    let (cave, hedgehogs) = (
        testdata("polygon/example.cave"),
        testdata("polygon/pmls/main.csv"),
    );
    let dir = temp("polygon");
    let db = dir.join("log.sqlite");
    import(&db, "polygon", &cave);
    import(&db, "pmls", &hedgehogs);
    let (want, err) = stations(&db, None);
    assert!(!err.contains("not connected"), "{err}");
    assert!(err.contains("1 loop(s)"), "the loop 3-4-5-3: {err}");
    let svx = dir.join("polygon.svx");
    export(&db, &["--all"], "survex", &svx);
    let file = std::fs::read_to_string(&svx).unwrap();
    let surveys: Vec<String> = file
        .lines()
        .filter_map(|l| l.strip_prefix("*begin "))
        .map(str::to_string)
        .collect();
    assert_eq!(
        surveys.len(),
        3,
        "two surveys and the hedgehogs: {surveys:?}"
    );
    let (log, model) = cavern(&dir, &svx, true);
    assert!(log.contains("There is 1 loop."), "{log}");
    let prefixes: Vec<&str> = surveys.iter().map(String::as_str).collect();
    let (got, anonymous) = dump3d(&dir, &model, &prefixes);
    assert_eq!(
        got.keys().collect::<Vec<_>>(),
        want.keys().collect::<Vec<_>>()
    );
    assert_close("cavern, Polygon", &want, &got, CM_ROUNDING);
    assert_eq!(anonymous, 78, "the hedgehogs' splays on 2 and 3");
    // The loop is closed: the legs around it fit their stations as
    // Hedgehog's adjustment does, and 3 is one station of both surveys.
    let mut store = hedgehog::store::Store::open_read_only(&db).unwrap();
    let snap = hedgehog::cave::snapshot(&mut store, None).unwrap();
    assert_eq!(snap.coordinates.loops, 1);
    assert!(snap.coordinates.disconnected.is_empty());
    // Stations 2 and 3 get turtles, one file each.
    let out = dir.join("turtles");
    export(&db, &["--all"], "turtles-obj", &out);
    let files: BTreeSet<String> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    assert_eq!(
        files,
        BTreeSet::from(["2.obj".to_string(), "3.obj".to_string()])
    );
}

#[test]
fn hedgehogs_and_points_are_per_station_of_the_cave() {
    let dir = temp("hedgehogs");
    let (db, cave, both) = two_trip_ferenc(&dir);
    let json = dir.join("h.json");
    export(&db, &["--all"], "hedgehogs-json", &json);
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    assert_eq!(v["origin"], "0");
    assert_eq!(v["trips"].as_array().unwrap().len(), 2);
    let stations = v["stations"].as_array().unwrap();
    let names: Vec<&str> = stations
        .iter()
        .map(|s| s["station"].as_str().unwrap())
        .collect();
    let unique: BTreeSet<&str> = names.iter().copied().collect();
    assert_eq!(names.len(), unique.len(), "each station once");
    assert_eq!(
        unique,
        cave.keys().map(String::as_str).collect::<BTreeSet<_>>()
    );
    for s in stations {
        let name = s["station"].as_str().unwrap();
        let p: Vec<f64> = s["position"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect();
        for k in 0..3 {
            assert!((p[k] - cave[name][k]).abs() <= 0.00005 + 1e-9, "{name}");
        }
        let trips: BTreeSet<&str> = s["trips"]
            .as_array()
            .unwrap()
            .iter()
            .map(|t| t.as_str().unwrap())
            .collect();
        if both.contains(name) {
            assert_eq!(
                trips,
                BTreeSet::from(["ferenc day 1", "ferenc day 2"]),
                "{name}: one hedgehog of both trips' splays"
            );
        }
    }
    // The point cloud: every splay end of the cave once, named by station.
    let ply = dir.join("p.ply");
    let said = export(&db, &["--all"], "points-ply", &ply);
    let b = std::fs::read(&ply).unwrap();
    let end = b.windows(11).position(|w| w == b"end_header\n").unwrap();
    let head = String::from_utf8_lossy(&b[..end]).into_owned();
    let ends: usize = stations
        .iter()
        .map(|s| s["splays"].as_array().unwrap().len())
        .sum();
    assert!(
        head.contains(&format!("element vertex {ends}\n")),
        "{head:.400}"
    );
    assert!(
        !head.contains("ferenc day"),
        "stations named alone: {head:.400}"
    );
    assert!(said.contains(&format!("{ends} splay(s)")), "{said}");
}
