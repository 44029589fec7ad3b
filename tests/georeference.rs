//! Georeferencing (issue 26): the cave's fixed points, read on import
//! (PocketTopo `FIX`, Polygon's fixed point), set by `hedgehog station
//! --fix`, placing the stations in `hedgehog stations`, written by the
//! exports and read by `cavern` and `therion` where Hedgehog puts them;
//! and a real v6 station log migrating (through v7, the fixes, to v8)
//! with its data intact.
//!
//! Expected coordinates are computed by hand from the hand-written files
//! in `tests/data/` (their README says where each station is), or, for a
//! fix set on a survey with no fix, as the fix minus the fixed station's
//! old position plus each station's old position.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::Command;

use hedgehog::export::unescape_name;
use hedgehog::store::Store;
use hedgehog::store::edit::EditId;

fn temp(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("hedgehog-georef-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn data(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(rel)
}

/// Runs `hedgehog ARGS`: (exit code, stdout, stderr).
fn hedgehog(args: &[&str]) -> (i32, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_hedgehog"))
        .args(args)
        .output()
        .unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn ok(args: &[&str]) -> String {
    let (code, out, err) = hedgehog(args);
    assert_eq!(code, 0, "hedgehog {args:?} failed:\n{out}{err}");
    out
}

fn import(db: &Path, format: &str, file: &Path) -> String {
    ok(&[
        "import",
        "--db",
        db.to_str().unwrap(),
        "--format",
        format,
        file.to_str().unwrap(),
    ])
}

/// `hedgehog stations`: station → (position, piece column).
fn stations(db: &Path) -> BTreeMap<String, ([f64; 3], String)> {
    let out = ok(&["stations", "--db", db.to_str().unwrap()]);
    let mut m = BTreeMap::new();
    for line in out.lines().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        assert_eq!(f.len(), 6, "{line}");
        let p = [2, 3, 4].map(|k| f[k].parse::<f64>().unwrap());
        m.insert(f[1].to_string(), (p, f[5].to_string()));
    }
    m
}

fn positions(db: &Path) -> BTreeMap<String, [f64; 3]> {
    stations(db).into_iter().map(|(k, v)| (k, v.0)).collect()
}

fn assert_at(what: &str, got: &BTreeMap<String, [f64; 3]>, want: &[(&str, [f64; 3])], tol: f64) {
    for (name, p) in want {
        let q = got
            .get(*name)
            .unwrap_or_else(|| panic!("{what}: no station {name}; has {:?}", got.keys()));
        assert!(
            (0..3).all(|k| (p[k] - q[k]).abs() <= tol),
            "{what}: station {name} at {q:?}, expected {p:?}"
        );
    }
}

/// The edit id a `hedgehog station` line ends with: `(edit N; …`.
fn edit_id(out: &str) -> EditId {
    let at = out
        .find("(edit ")
        .unwrap_or_else(|| panic!("no edit id in {out:?}"))
        + 6;
    let n: String = out[at..].chars().take_while(char::is_ascii_digit).collect();
    EditId(n.parse().unwrap())
}

/// Where the hand-written PocketTopo file puts its stations.
const POCKETTOPO: [(&str, [f64; 3]); 4] = [
    ("A0", [1000.0, 2000.0, 300.0]),
    ("A1", [1010.0, 2000.0, 300.0]),
    ("A2", [1010.0, 2005.0, 300.0]),
    ("A3", [1010.0, 2005.0, 302.0]),
];

/// Where the hand-written Polygon file puts its stations.
const POLYGON: [(&str, [f64; 3]); 3] = [
    ("P0", [650100.5, 250200.25, 410.0]),
    ("P1", [650100.5, 250204.25, 410.0]),
    ("P2", [650103.5, 250204.25, 410.0]),
];

#[test]
fn a_pockettopo_fix_line_is_stored_on_import_and_places_the_stations() {
    let dir = temp("pockettopo");
    let db = dir.join("cave.sqlite");
    let file = data("pockettopo-fix.txt");
    let out = import(&db, "pockettopo-txt", &file);
    assert!(
        out.contains("fixed station A0 at east 1000 north 2000 up 300 m"),
        "{out}"
    );
    let store = Store::open_read_only(&db).unwrap();
    let fixes = store.fixes().unwrap();
    assert_eq!(fixes.len(), 1, "{fixes:?}");
    assert_eq!(fixes[0].name, "A0");
    assert_eq!(fixes[0].position, [1000.0, 2000.0, 300.0]);
    assert_eq!(fixes[0].source, format!("{}:2", file.display()));
    drop(store);
    let s = stations(&db);
    assert_at("stations", &positions(&db), &POCKETTOPO, 1e-4);
    assert!(s.values().all(|(_, piece)| piece == "cave"), "{s:?}");
}

#[test]
fn a_polygon_fixed_point_is_stored_on_import_and_places_the_stations() {
    let dir = temp("polygon");
    let db = dir.join("cave.sqlite");
    let file = data("polygon-fix.cave");
    let out = import(&db, "polygon", &file);
    assert!(
        out.contains("fixed station P0 at east 650100.5 north 250200.25 up 410 m"),
        "{out}"
    );
    let store = Store::open_read_only(&db).unwrap();
    let fixes = store.fixes().unwrap();
    assert_eq!(fixes.len(), 1, "{fixes:?}");
    assert_eq!(
        (fixes[0].name.as_str(), fixes[0].position),
        ("P0", [650100.5, 250200.25, 410.0])
    );
    assert_eq!(fixes[0].source, format!("{}:25", file.display()));
    drop(store);
    assert_at("stations", &positions(&db), &POLYGON, 1e-4);
}

#[test]
fn an_import_whose_fix_disagrees_with_the_stored_one_names_both_and_stores_nothing() {
    let dir = temp("conflict");
    let db = dir.join("cave.sqlite");
    let first = data("pockettopo-fix.txt");
    import(&db, "pockettopo-txt", &first);
    let other = data("pockettopo-fix-other.txt");
    let (code, out, err) = hedgehog(&[
        "import",
        "--db",
        db.to_str().unwrap(),
        "--format",
        "pockettopo-txt",
        other.to_str().unwrap(),
    ]);
    assert_ne!(code, 0, "{out}{err}");
    for want in [
        "station \"A0\" is fixed at 1000 2000 300".to_string(),
        format!("{}:2", first.display()),
        format!("{}:2 fixes it at 1000.5 2000 300", other.display()),
        "nothing stored".to_string(),
    ] {
        assert!(err.contains(&want), "{want:?} not in {err}");
    }
    let store = Store::open_read_only(&db).unwrap();
    assert_eq!(
        store.trips().unwrap().len(),
        1,
        "the other trip is not stored"
    );
    assert_eq!(store.fixes().unwrap()[0].position, [1000.0, 2000.0, 300.0]);
}

#[test]
fn a_malformed_fix_is_an_error_naming_file_line_or_value() {
    let dir = temp("malformed");
    let bad = dir.join("bad.txt");
    std::fs::write(
        &bad,
        "FIX\nA0\t1000\t2000\nTRIP\nDATE 2026-01-10\nDATA\nA0\tA1\t0\t0\t1\t>\n",
    )
    .unwrap();
    let db = dir.join("cave.sqlite");
    let (code, _, err) = hedgehog(&[
        "import",
        "--db",
        db.to_str().unwrap(),
        "--format",
        "pockettopo-txt",
        bad.to_str().unwrap(),
    ]);
    assert_ne!(code, 0);
    assert!(
        err.contains(&format!("{}:2:", bad.display())) && err.contains("found 3 field(s)"),
        "{err}"
    );
    assert!(!err.contains("panicked"), "{err}");
    std::fs::write(
        &bad,
        "FIX\nA0\t1000\tnorth\t3\nTRIP\nDATE 2026-01-10\nDATA\nA0\tA1\t0\t0\t1\t>\n",
    )
    .unwrap();
    let (code, _, err) = hedgehog(&[
        "import",
        "--db",
        db.to_str().unwrap(),
        "--format",
        "pockettopo-txt",
        bad.to_str().unwrap(),
    ]);
    assert_ne!(code, 0);
    assert!(
        err.contains(&format!("{}:2:", bad.display()))
            && err.contains("FIX north \"north\" is not a number"),
        "{err}"
    );
    // The command line: a value that is not a number, a station the cave
    // does not have.
    import(&db, "pockettopo-txt", &data("pockettopo-fix.txt"));
    let d = db.to_str().unwrap();
    let (code, _, err) = hedgehog(&["station", "--db", d, "--fix", "A1", "1", "up", "3"]);
    assert_ne!(code, 0);
    assert!(err.contains("north \"up\" is not a number"), "{err}");
    let (code, _, err) = hedgehog(&["station", "--db", d, "--fix", "Z9", "1", "2", "3"]);
    assert_ne!(code, 0);
    assert!(err.contains("no station named \"Z9\""), "{err}");
    let (code, _, err) = hedgehog(&["station", "--db", d, "--unfix", "A1"]);
    assert_ne!(code, 0);
    assert!(err.contains("station \"A1\" has no fix"), "{err}");
    assert!(!err.contains("panicked"), "{err}");
}

#[test]
fn station_fix_moves_every_station_by_the_fix_and_undo_puts_them_back() {
    let dir = temp("fix-undo");
    let db = dir.join("cave.sqlite");
    let d = db.to_str().unwrap();
    import(&db, "pmls", &data("v2-two-trip-survey/main.csv"));
    let before_text = ok(&["stations", "--db", d]);
    let before = positions(&db);
    assert_eq!(before["0"], [0.0; 3], "no fix: the origin at 0, 0, 0");
    let fix = [512_345.25, 5_123_456.5, 1_234.75];
    let out = ok(&[
        "station",
        "--db",
        d,
        "--fix",
        "3",
        "512345.25",
        "5123456.5",
        "1234.75",
    ]);
    assert!(
        out.contains("station 3 fixed at east 512345.25 north 5123456.5 up 1234.75 m"),
        "{out}"
    );
    let after = stations(&db);
    assert_eq!(after.len(), before.len());
    let old3 = before["3"];
    for (name, old) in &before {
        let want = [0, 1, 2].map(|k| fix[k] - old3[k] + old[k]);
        let (got, piece) = &after[name];
        assert!(
            (0..3).all(|k| (got[k] - want[k]).abs() <= 2e-4),
            "station {name}: {got:?}, expected {want:?}"
        );
        assert_eq!(piece, "cave");
    }
    let (_, _, err) = hedgehog(&["stations", "--db", d]);
    assert!(
        err.contains("fixed: 3 at east 512345.25 north 5123456.5 up 1234.75 m"),
        "{err}"
    );
    // Undo: every station where it was, to the printed digit.
    Store::open(&db).unwrap().undo(edit_id(&out)).unwrap();
    assert_eq!(ok(&["stations", "--db", d]), before_text);
    assert!(
        Store::open_read_only(&db)
            .unwrap()
            .fixes()
            .unwrap()
            .is_empty()
    );
}

#[test]
fn unfix_removes_a_fix_and_undoing_it_puts_the_fix_back() {
    let dir = temp("unfix");
    let db = dir.join("cave.sqlite");
    let d = db.to_str().unwrap();
    import(&db, "pockettopo-txt", &data("pockettopo-fix.txt"));
    let out = ok(&["station", "--db", d, "--unfix", "A0"]);
    assert!(
        out.contains("station A0 no longer fixed (it was at east 1000 north 2000 up 300 m"),
        "{out}"
    );
    // No fix: as before georeferencing, the origin A0 at 0, 0, 0.
    let unfixed = [0.0, 0.0, 0.0];
    let want: Vec<(&str, [f64; 3])> = POCKETTOPO
        .iter()
        .map(|(n, p)| {
            (
                *n,
                [0, 1, 2].map(|k| p[k] - POCKETTOPO[0].1[k] + unfixed[k]),
            )
        })
        .collect();
    assert_at("unfixed", &positions(&db), &want, 1e-4);
    Store::open(&db).unwrap().undo(edit_id(&out)).unwrap();
    assert_at("fix back", &positions(&db), &POCKETTOPO, 1e-4);
    let f = &Store::open_read_only(&db).unwrap().fixes().unwrap()[0];
    assert!(f.source.ends_with("pockettopo-fix.txt:2"), "{}", f.source);
}

#[test]
fn a_piece_untied_from_the_origin_holding_a_fix_is_tied_and_checked_with_the_cave() {
    let dir = temp("pieces");
    let db = dir.join("cave.sqlite");
    let d = db.to_str().unwrap();
    import(&db, "pmls", &data("untied-side-passage/main.csv"));
    let before = stations(&db);
    assert_eq!(before["T0"].1, "untied from T0");
    let check = |db: &str| -> String {
        let (_, out, err) = hedgehog(&["check", "--db", db, "--all", "--json"]);
        assert!(!err.contains("panicked"), "{err}");
        out
    };
    assert!(check(d).contains("\"kind\":\"untied\""));
    // Fix the origin S0 and the untied piece's T0: both pieces placed.
    ok(&["station", "--db", d, "--fix", "S0", "100", "200", "30"]);
    let out = ok(&["station", "--db", d, "--fix", "T0", "103", "205", "30"]);
    let after = stations(&db);
    for (name, (p, piece)) in &after {
        assert_eq!(piece, "cave", "{name} is tied by its piece's fix");
        let root = if name.starts_with('S') { "S0" } else { "T0" };
        let fix = if root == "S0" {
            [100.0, 200.0, 30.0]
        } else {
            [103.0, 205.0, 30.0]
        };
        let old = before[name].0;
        let old_root = before[root].0;
        let want = [0, 1, 2].map(|k| fix[k] - old_root[k] + old[k]);
        assert!(
            (0..3).all(|k| (p[k] - want[k]).abs() <= 2e-4),
            "{name}: {p:?}, expected {want:?}"
        );
    }
    let json = check(d);
    assert!(!json.contains("\"kind\":\"untied\""), "{json}");
    // With the origin's fix gone, the origin's piece is the one whose
    // place among the fixes is unknown.
    Store::open(&db).unwrap().undo(edit_id(&out)).unwrap();
    ok(&["station", "--db", d, "--unfix", "S0"]);
    ok(&["station", "--db", d, "--fix", "T0", "103", "205", "30"]);
    let only_t = stations(&db);
    assert_eq!(only_t["S1"].1, "untied from S0");
    assert_eq!(only_t["T1"].1, "cave");
    assert_eq!(only_t["S0"].0, [0.0; 3]);
    let (_, _, err) = hedgehog(&["stations", "--db", d]);
    assert!(
        err.contains("untied from S0: not connected to a fixed station (T0)"),
        "{err}"
    );
    assert!(check(d).contains("\"kind\":\"untied\""));
}

/// What `dump3d` says of the named stations: name → position.
fn dump3d(dir: &Path, file: &Path, prefix: &str) -> BTreeMap<String, [f64; 3]> {
    let text = run(dir, "dump3d", &[file.to_str().unwrap()]);
    let mut m = BTreeMap::new();
    for line in text.lines() {
        let Some((head, rest)) = line.split_once('[') else {
            continue;
        };
        let Some((name, _)) = rest.split_once(']') else {
            continue;
        };
        let w: Vec<&str> = head.split_whitespace().collect();
        if w.first() != Some(&"NODE") || name.is_empty() {
            continue;
        }
        let p = [1, 2, 3].map(|k| w[k].parse::<f64>().unwrap());
        let local = name
            .strip_prefix(prefix)
            .and_then(|n| n.strip_prefix('.'))
            .unwrap_or_else(|| panic!("{name} outside {prefix}"));
        m.insert(unescape_name(local).unwrap(), p);
    }
    m
}

/// Runs a tool, failing clearly when it is not installed.
fn run(dir: &Path, tool: &str, args: &[&str]) -> String {
    let out = match Command::new(tool).args(args).current_dir(dir).output() {
        Ok(o) => o,
        Err(e) => panic!(
            "{tool} could not be run ({e}): it is not installed. `.ci/run` installs it \
             (apt-get install survex therion)"
        ),
    };
    let text =
        String::from_utf8_lossy(&out.stdout).into_owned() + &String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{tool} {args:?} failed:\n{text}");
    text
}

/// Exports `--all` to Survex and Therion, runs cavern and therion, and
/// checks every station of `want` where they put it, to 0.02 m.
fn tools_place(dir: &Path, db: &Path, prefix: &str, want: &[(&str, [f64; 3])]) {
    let d = db.to_str().unwrap();
    let svx = dir.join("cave.svx");
    ok(&[
        "export",
        "--db",
        d,
        "--all",
        "--format",
        "survex",
        "--out",
        svx.to_str().unwrap(),
    ]);
    let log = run(
        dir,
        "cavern",
        &["-o", dir.to_str().unwrap(), svx.to_str().unwrap()],
    );
    assert!(!log.contains("error"), "{log}");
    let cavern = dump3d(dir, &dir.join("cave.3d"), prefix);
    assert_at("cavern", &cavern, want, 0.02);
    let th = dir.join("cave.th");
    ok(&[
        "export",
        "--db",
        d,
        "--all",
        "--format",
        "therion",
        "--out",
        th.to_str().unwrap(),
    ]);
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
        "{log}"
    );
    let therion = dump3d(dir, &out, prefix);
    assert_at("therion", &therion, want, 0.02);
}

#[test]
fn cavern_and_therion_place_the_stations_at_the_fix() {
    // The imported fix, far from 0, 0, 0, as the file's README computes.
    let dir = temp("tools-pockettopo");
    let db = dir.join("cave.sqlite");
    import(&db, "pockettopo-txt", &data("pockettopo-fix.txt"));
    tools_place(&dir, &db, "pockettopo_fix", &POCKETTOPO);
    let dir = temp("tools-polygon");
    let db = dir.join("cave.sqlite");
    import(&db, "polygon", &data("polygon-fix.cave"));
    tools_place(&dir, &db, "fixed", &POLYGON);
}

#[test]
fn cavern_holds_two_fixes_of_one_piece_as_hedgehog_does() {
    // Two trips, one piece; station 0 and station 5 fixed 0.5 m further
    // apart (east) than the legs say: the fixes are held, the legs
    // between them take the difference, as Hedgehog's adjustment does.
    let dir = temp("tools-two-fixes");
    let db = dir.join("cave.sqlite");
    let d = db.to_str().unwrap();
    import(&db, "pmls", &data("v2-two-trip-survey/main.csv"));
    let before = positions(&db);
    let f0 = [1000.0, 2000.0, 100.0];
    let f5 = [0, 1, 2].map(|k| f0[k] + before["5"][k] + if k == 0 { 0.5 } else { 0.0 });
    ok(&["station", "--db", d, "--fix", "0", "1000", "2000", "100"]);
    let (f5e, f5n, f5u) = (f5[0].to_string(), f5[1].to_string(), f5[2].to_string());
    ok(&["station", "--db", d, "--fix", "5", &f5e, &f5n, &f5u]);
    let (_, _, err) = hedgehog(&["stations", "--db", d]);
    assert!(
        err.contains("fix of 5 is 0.500 m from where the legs from 0 put it (east +0.500"),
        "{err}"
    );
    let now = positions(&db);
    assert_at(
        "hedgehog holds the fixes",
        &now,
        &[("0", f0), ("5", f5)],
        1e-4,
    );
    // Five legs between 0 and 5 (0-1-2-3 on day 1, 3-4-5 on day 2), each
    // shot thrice and weighed alike: each leg takes a fifth of the 0.5 m.
    let want_3 = [0, 1, 2].map(|k| f0[k] + before["3"][k] + if k == 0 { 0.3 } else { 0.0 });
    assert_at("least squares", &now, &[("3", want_3)], 2e-4);
    let want: Vec<(String, [f64; 3])> = now.into_iter().collect();
    let want: Vec<(&str, [f64; 3])> = want.iter().map(|(n, p)| (n.as_str(), *p)).collect();
    // One block per trip: compare station by station under each prefix.
    for (prefix, names) in [
        ("day_1", ["0", "1", "2", "3"].as_slice()),
        ("day_2", &["3", "4", "5"]),
    ] {
        let mine: Vec<(&str, [f64; 3])> = want
            .iter()
            .filter(|(n, _)| names.contains(n))
            .copied()
            .collect();
        let svx = dir.join("cave.svx");
        ok(&[
            "export",
            "--db",
            d,
            "--all",
            "--format",
            "survex",
            "--out",
            svx.to_str().unwrap(),
            "--force",
        ]);
        run(
            &dir,
            "cavern",
            &["-o", dir.to_str().unwrap(), svx.to_str().unwrap()],
        );
        let all = run(&dir, "dump3d", &[dir.join("cave.3d").to_str().unwrap()]);
        let got: BTreeMap<String, [f64; 3]> = all
            .lines()
            .filter(|l| l.starts_with("NODE"))
            .filter_map(|l| {
                let (head, rest) = l.split_once('[')?;
                let (name, _) = rest.split_once(']')?;
                let local = name.strip_prefix(prefix)?.strip_prefix('.')?;
                let w: Vec<&str> = head.split_whitespace().collect();
                Some((
                    local.to_string(),
                    [1, 2, 3].map(|k| w[k].parse::<f64>().unwrap()),
                ))
            })
            .collect();
        assert_at(&format!("cavern {prefix}"), &got, &mine, 0.02);
    }
}

#[test]
fn every_survey_format_writes_the_fix() {
    let dir = temp("formats");
    let db = dir.join("cave.sqlite");
    let d = db.to_str().unwrap();
    import(&db, "pockettopo-txt", &data("pockettopo-fix.txt"));
    let export = |format: &str, name: &str| -> PathBuf {
        let out = dir.join(name);
        ok(&[
            "export",
            "--db",
            d,
            "--all",
            "--format",
            format,
            "--out",
            out.to_str().unwrap(),
        ]);
        out
    };
    let read = |p: PathBuf| std::fs::read_to_string(p).unwrap();
    let svx = read(export("survex", "c.svx"));
    assert!(svx.contains("*fix A0 1000 2000 300\n"), "{svx}");
    assert!(!svx.contains("*fix A0 0 0 0"), "{svx}");
    let th = read(export("therion", "c.th"));
    assert!(th.contains("    fix A0 1000 2000 300\n"), "{th}");
    let txt = read(export("pockettopo-txt", "c.txt"));
    assert!(txt.starts_with("FIX\nA0\t1000\t2000\t300\nTRIP\n"), "{txt}");
    let dat = read(export("compass", "c.dat"));
    assert!(
        dat.contains("fixed: A0 E 1000 N 2000 U 300 m (a .mak's fixed stations)"),
        "{dat}"
    );
    let pmls = export("pmls", "pmls");
    let main = read(pmls.join("main.csv"));
    assert!(
        main.contains("georeferenced: PMLS's origin (station 0) is the fix of station A0, at east 1000 north 2000 up 300 m"),
        "{main}"
    );
    // A0 is tied to PMLS's 0 by a leg of length zero: 0 stands at A0's fix.
    let trip = read(pmls.join("1.csv"));
    let first = trip.lines().next().unwrap();
    assert!(
        first.starts_with("1|") && first.contains("|0|A0|0|"),
        "{first}"
    );
    // The PocketTopo export reads back with its fix.
    let back = dir.join("back.sqlite");
    let out = import(&back, "pockettopo-txt", &dir.join("c.txt"));
    assert!(
        out.contains("fixed station A0 at east 1000 north 2000 up 300 m"),
        "{out}"
    );
    assert_at("read back", &positions(&back), &POCKETTOPO, 1e-4);
}

#[test]
fn a_v6_log_migrates_to_v7_with_its_data_intact() {
    let dir = temp("v6");
    let db = dir.join("v6.sqlite");
    std::fs::copy(data("v6-two-trips.sqlite"), &db).unwrap();
    let tables = [
        "trips",
        "stations",
        "shots",
        "edits",
        "trip_state",
        "cave_state",
        "migration_notes",
    ];
    // The v6 file's own columns of each table (read from the copy, before
    // it migrates): later versions add columns (v9: `shots.recovered_slot`),
    // and the rows are compared on these.
    let columns: Vec<String> = {
        let c =
            rusqlite::Connection::open_with_flags(&db, rusqlite::OpenFlags::SQLITE_OPEN_READ_ONLY)
                .unwrap();
        tables
            .iter()
            .map(|t| {
                let mut st = c.prepare(&format!("PRAGMA table_info({t})")).unwrap();
                let names: Vec<String> = st
                    .query_map([], |r| r.get::<_, String>(1))
                    .unwrap()
                    .map(Result::unwrap)
                    .collect();
                names.join(", ")
            })
            .collect()
    };
    let dump = |path: &Path| -> Vec<String> {
        let c =
            rusqlite::Connection::open_with_flags(path, rusqlite::OpenFlags::SQLITE_OPEN_READ_ONLY)
                .unwrap();
        let mut rows = Vec::new();
        for (table, cols) in tables.iter().zip(&columns) {
            let mut st = c
                .prepare(&format!("SELECT {cols} FROM {table} ORDER BY 1"))
                .unwrap();
            let n = st.column_count();
            let mut q = st.query([]).unwrap();
            while let Some(r) = q.next().unwrap() {
                let cells: Vec<String> = (0..n)
                    .map(|i| format!("{:?}", r.get_ref(i).unwrap()))
                    .collect();
                rows.push(format!("{table}: {}", cells.join(" | ")));
            }
        }
        rows
    };
    let version = |path: &Path| -> i32 {
        rusqlite::Connection::open(path)
            .unwrap()
            .query_row("PRAGMA user_version", [], |r| r.get(0))
            .unwrap()
    };
    assert_eq!(version(&db), 6);
    let before = dump(&db);
    assert_eq!(
        before.iter().filter(|r| r.starts_with("shots:")).count(),
        99
    );
    assert_eq!(before.iter().filter(|r| r.starts_with("edits:")).count(), 1);
    // Read-only commands do not migrate: they say how.
    let (code, _, err) = hedgehog(&["stations", "--db", db.to_str().unwrap()]);
    assert_ne!(code, 0);
    assert!(err.contains("schema version 6 is older than 9"), "{err}");
    {
        let s = Store::open(&db).unwrap();
        assert!(s.fixes().unwrap().is_empty());
    }
    assert_eq!(version(&db), 9);
    assert_eq!(dump(&db), before, "every row as it was");
    // Version 8: leg detection's inputs say no shot was held by the device
    // (none was known to be when they were logged).
    let held: i64 = rusqlite::Connection::open(&db)
        .unwrap()
        .query_row("SELECT count(*) FROM leg_inputs WHERE held != 0", [], |r| {
            r.get(0)
        })
        .unwrap();
    assert_eq!(held, 0);
    // The migrated log takes a fix and gives it back.
    let d = db.to_str().unwrap();
    let out = ok(&["station", "--db", d, "--fix", "0", "10", "20", "30"]);
    let fixed = positions(&db);
    assert_eq!(fixed["0"], [10.0, 20.0, 30.0]);
    Store::open(&db).unwrap().undo(edit_id(&out)).unwrap();
    assert_eq!(positions(&db)["0"], [0.0; 3]);
}

#[test]
fn a_pockettopo_export_fixes_no_untied_station_so_reading_it_back_keeps_it_untied() {
    let dir = temp("untied-pockettopo");
    let db = dir.join("cave.sqlite");
    let d = db.to_str().unwrap();
    import(&db, "pmls", &data("untied-side-passage/main.csv"));
    let txt = dir.join("c.txt");
    ok(&[
        "export",
        "--db",
        d,
        "--all",
        "--format",
        "pockettopo-txt",
        "--out",
        txt.to_str().unwrap(),
    ]);
    let text = std::fs::read_to_string(&txt).unwrap();
    assert!(text.starts_with("FIX\nS0\t0\t0\t0\nTRIP\n"), "{text:.80}");
    let back = dir.join("back.sqlite");
    import(&back, "pockettopo-txt", &txt);
    let s = stations(&back);
    assert_eq!(s["T1"].1, "untied from T0", "{s:?}");
    assert_eq!(s["S1"].1, "cave");
}

#[test]
fn joining_a_fixed_station_takes_its_fix_along_or_is_refused_when_both_are_fixed() {
    let dir = temp("join");
    let db = dir.join("cave.sqlite");
    let d = db.to_str().unwrap();
    import(&db, "pockettopo-txt", &data("pockettopo-fix.txt"));
    import(&db, "polygon", &data("polygon-fix.cave"));
    // Both fixed, 650 km apart: one point cannot be both.
    let (code, out, err) = hedgehog(&["station", "--db", d, "--join", "A0", "--into", "P0"]);
    assert_ne!(code, 0, "{out}");
    assert!(
        err.contains("station \"P0\" is fixed at 650100.5 250200.25 410")
            && err.contains("joining station \"A0\" (fixed from")
            && err.contains("fixes it at 1000 2000 300"),
        "{err}"
    );
    // P0 unfixed: the join takes A0's fix to P0.
    ok(&["station", "--db", d, "--unfix", "P0"]);
    let out = ok(&["station", "--db", d, "--join", "A0", "--into", "P0"]);
    let fixes = Store::open_read_only(&db).unwrap().fixes().unwrap();
    assert_eq!(fixes.len(), 1, "{fixes:?}");
    assert_eq!(
        (fixes[0].name.as_str(), fixes[0].position),
        ("P0", [1000.0, 2000.0, 300.0])
    );
    let p = positions(&db);
    assert_at(
        "joined",
        &p,
        &[
            ("P0", [1000.0, 2000.0, 300.0]),
            ("P1", [1000.0, 2004.0, 300.0]),
            ("P2", [1003.0, 2004.0, 300.0]),
            ("A1", [1010.0, 2000.0, 300.0]),
        ],
        1e-4,
    );
    // Undone: the fix is A0's again.
    Store::open(&db).unwrap().undo(edit_id(&out)).unwrap();
    let fixes = Store::open_read_only(&db).unwrap().fixes().unwrap();
    assert_eq!(fixes[0].name, "A0");
    assert_at("unjoined", &positions(&db), &POCKETTOPO, 1e-4);
}

#[test]
fn a_trip_of_a_georeferenced_cave_exported_alone_is_placed_at_the_fixes_by_cavern() {
    // Day 2 names no fixed station: its station 3, shared with day 1,
    // is fixed where the fixes put it, so cavern places day 2 there.
    let dir = temp("tools-one-trip");
    let db = dir.join("cave.sqlite");
    let d = db.to_str().unwrap();
    import(&db, "pmls", &data("v2-two-trip-survey/main.csv"));
    let before = positions(&db);
    ok(&["station", "--db", d, "--fix", "0", "1000", "2000", "100"]);
    let want: Vec<(&str, [f64; 3])> = ["3", "4", "5"]
        .iter()
        .map(|n| {
            let old = before[*n];
            (*n, [1000.0 + old[0], 2000.0 + old[1], 100.0 + old[2]])
        })
        .collect();
    assert_at("hedgehog", &positions(&db), &want, 2e-4);
    let svx = dir.join("day2.svx");
    ok(&[
        "export",
        "--db",
        d,
        "--trip",
        "day 2",
        "--format",
        "survex",
        "--out",
        svx.to_str().unwrap(),
    ]);
    let text = std::fs::read_to_string(&svx).unwrap();
    assert!(!text.contains("*fix 0 "), "day 2 does not name 0: {text}");
    run(
        &dir,
        "cavern",
        &["-o", dir.to_str().unwrap(), svx.to_str().unwrap()],
    );
    let got = dump3d(&dir, &dir.join("day2.3d"), "day_2");
    assert_at("cavern day 2", &got, &want, 0.02);
}

#[test]
fn the_pmls_export_of_a_georeferenced_cave_keeps_0_at_pmls_origin_and_says_where_it_is() {
    let dir = temp("pmls-origin");
    let db = dir.join("cave.sqlite");
    let d = db.to_str().unwrap();
    import(&db, "pmls", &data("v2-two-trip-survey/main.csv"));
    let old3 = positions(&db)["3"];
    ok(&["station", "--db", d, "--fix", "3", "500", "600", "70"]);
    let out = dir.join("pmls");
    ok(&[
        "export",
        "--db",
        d,
        "--all",
        "--format",
        "pmls",
        "--out",
        out.to_str().unwrap(),
    ]);
    let main = std::fs::read_to_string(out.join("main.csv")).unwrap();
    let row = main.lines().nth(1).unwrap();
    assert!(
        row.contains("georeferenced: PMLS's origin (station 0) is station 0, at east "),
        "{row}"
    );
    // Where 0 is: the fix minus 3's vector from 0.
    let at: Vec<f64> = row
        .split("at east ")
        .nth(1)
        .unwrap()
        .split(" m of")
        .next()
        .unwrap()
        .split_whitespace()
        .filter_map(|w| w.parse().ok())
        .collect();
    let want = [500.0 - old3[0], 600.0 - old3[1], 70.0 - old3[2]];
    assert!(
        at.len() == 3 && (0..3).all(|k| (at[k] - want[k]).abs() < 2e-4),
        "{at:?} vs {want:?}"
    );
    // 3 is tied to 0 by a leg of its vector from 0 (the legs' own), not
    // of its grid coordinates.
    let tie = std::fs::read_to_string(out.join("1.csv")).unwrap();
    let first: Vec<&str> = tie.lines().next().unwrap().split('|').collect();
    assert_eq!((first[2], first[3]), ("0", "3"), "{first:?}");
    let dist: f64 = first[4].parse().unwrap();
    let len = (old3[0].powi(2) + old3[1].powi(2) + old3[2].powi(2)).sqrt();
    assert!((dist - len).abs() < 2e-4, "{dist} vs {len}");
}
