//! Polygon `.cave` centrelines: the example reads with its surveys, fixed
//! point, Hungarian letters and loop, its PMLS hedgehogs hang off it by
//! name, and bad input names file and line.

use std::path::Path;

use survey_files::polygon::{parse_polygon, read_polygon};
use survey_files::{Survey, read_survey};

#[path = "../../tests/testdata_support/mod.rs"]
mod testdata_support;

use testdata_support::testdata;

/// The Polygon example's text, re-encoded in Windows-1250.
fn cp1250(s: &str) -> Vec<u8> {
    let pairs = [
        ('á', 0xE1u8),
        ('é', 0xE9),
        ('í', 0xED),
        ('ó', 0xF3),
        ('ö', 0xF6),
        ('ő', 0xF5),
        ('ú', 0xFA),
        ('ü', 0xFC),
        ('ű', 0xFB),
        ('Ő', 0xD5),
        ('Ű', 0xDB),
        ('É', 0xC9),
    ];
    s.chars()
        .map(|c| {
            if c.is_ascii() {
                c as u8
            } else {
                pairs
                    .iter()
                    .find(|(p, _)| *p == c)
                    .map(|(_, b)| *b)
                    .unwrap_or_else(|| panic!("no 1250 byte in the test table for {c:?}"))
            }
        })
        .collect()
}

#[test]
fn the_polygon_example_reads_with_its_surveys_fixed_point_and_loop() {
    let cave = testdata("polygon/example.cave");
    let s = read_survey(&cave).unwrap();
    assert_eq!(s, read_polygon(&cave).unwrap());
    assert_eq!(s.trips.len(), 2);
    let (a, b) = (&s.trips[0], &s.trips[1]);
    assert_eq!((a.id.as_str(), a.name.as_str()), ("1", "2026.01.10."));
    assert_eq!((b.id.as_str(), b.name.as_str()), ("2", "2026.01.17."));
    assert_eq!(
        (a.day.as_str(), b.day.as_str()),
        ("2026.01.10", "2026.01.17")
    );
    assert_eq!((a.declination_deg, b.declination_deg), (4.20, 4.25));
    assert_eq!(
        a.team,
        "Example team: Anna P\u{e9}lda (M\u{e9}r\u{e9}s), B\u{e9}la P\u{e9}lda (Rajz)"
    );
    assert_eq!(b.team, "Example team: Anna P\u{e9}lda (M\u{e9}r\u{e9}s)");
    assert_eq!(a.instruments, "DistoX (0.27) 0");
    let fix = a.fixed.as_ref().expect("the first survey is fixed");
    assert_eq!(fix.station, "0");
    assert_eq!(
        (fix.east_m, fix.north_m, fix.up_m),
        (650000.0, 250000.0, 400.0)
    );
    assert_eq!(fix.line, 32);
    assert_eq!(a.init_station, "0");
    assert_eq!((b.fixed.as_ref(), b.init_station.as_str()), (None, ""));

    let legs: Vec<(usize, &str, &str)> = s
        .shots
        .iter()
        .map(|(t, x)| (*t, x.from.as_str(), x.to.as_deref().unwrap_or("")))
        .collect();
    assert_eq!(
        legs,
        [
            (0, "0", "1"),
            (0, "1", "2"),
            (0, "2", "2A"),
            (0, "2", "3"),
            (1, "3", "4"),
            (1, "4", "5"),
            (1, "5", "3"),
        ]
    );
    assert!(s.shots.iter().all(|(_, x)| x.is_leg()));
    let loop_back = &s.shots[6].1;
    assert_eq!(
        (
            loop_back.distance_m,
            loop_back.azimuth_deg,
            loop_back.inclination_deg
        ),
        (7.35, 289.2, 8.1)
    );
    // Notes, decoded from Windows-1250.
    assert_eq!(s.details[0].comment, "bej\u{e1}rat, fal csavar");
    assert_eq!(s.details[1].comment, "kis k\u{151}t\u{f6}mb \u{e9}l");
    assert_eq!(s.details[5].comment, "sz\u{171}k\u{fc}let v\u{e9}ge");
    assert_eq!(s.details[0].lrud_m, Some([0.0; 4]));
    assert_eq!(s.details[0].label, "");
    assert!(s.details.iter().all(|d| !d.deleted && d.fields == 0));
    // Sources: the file's lines, decoded, without the CR.
    assert_eq!(s.sources[0].line, 35);
    assert_eq!(
        s.sources[1].text,
        "1\t2\t6.85\t88.0\t-4.5\t\t0\t0\t0\t0\tkis k\u{151}t\u{f6}mb \u{e9}l"
    );
    assert_eq!(s.sources[4].line, 56);
}

#[test]
fn polygon_station_and_team_names_keep_their_hungarian_letters() {
    let cave = testdata("polygon/example.cave");
    let bytes = std::fs::read(&cave).unwrap();
    // Rename station 2A and a member, in the file's own encoding.
    let text: String = bytes.iter().map(|&b| b as char).collect();
    assert!(text.contains("2\t2A\t"), "the example has the 2A leg");
    let mut changed = Vec::new();
    for line in bytes.split_inclusive(|&b| b == b'\n') {
        if line.starts_with(b"2\t2A\t") {
            changed.extend(cp1250("2\t\u{150}z\u{171}\t"));
            changed.extend(&line[5..]);
        } else if line.starts_with(b"B") {
            changed.extend(cp1250("\u{c9}va \u{170}r\u{f6}s\tRajz\r\n"));
        } else {
            changed.extend(line);
        }
    }
    let s = parse_polygon(Path::new("renamed.cave"), &changed).unwrap();
    assert_eq!(s.shots[2].1.to.as_deref(), Some("\u{150}z\u{171}"));
    assert!(
        s.trips[0].team.ends_with("\u{c9}va \u{170}r\u{f6}s (Rajz)"),
        "{}",
        s.trips[0].team
    );
    // The same file in UTF-8 with a byte order mark reads the same.
    let utf8 = [
        b"\xEF\xBB\xBF".as_slice(),
        survey_files::polygon::decode_cp1250(&changed).as_bytes(),
    ]
    .concat();
    let u = parse_polygon(Path::new("renamed.cave"), &utf8).unwrap();
    assert_eq!(u.shots, s.shots);
    assert_eq!(u.trips, s.trips);
}

#[test]
fn the_polygon_hedgehogs_read_and_hang_off_its_stations_by_name() {
    let (cave, main) = (
        testdata("polygon/example.cave"),
        testdata("polygon/pmls/main.csv"),
    );
    let pmls = read_survey(&main).unwrap();
    assert_eq!(pmls.trips.len(), 1);
    assert_eq!(pmls.trips[0].name, "pelda");
    assert_eq!(pmls.trips[0].declination_deg, 4.3);
    assert_eq!(pmls.trips[0].init_station, "", "no station at the origin");
    assert_eq!(pmls.shots.len(), 80);
    assert!(pmls.details.iter().all(|d| d.fields == 17));
    for st in ["2", "3"] {
        let n = pmls
            .shots
            .iter()
            .filter(|(_, x)| x.from == st && !x.is_leg())
            .count();
        assert_eq!(n, 40, "splays at {st}");
    }
    let deleted: Vec<&str> = pmls
        .details
        .iter()
        .filter(|d| d.deleted)
        .filter_map(|d| d.shot_id.as_deref())
        .collect();
    assert_eq!(deleted, ["6", "46"]);
    assert_eq!(pmls.details[0].roll_deg, Some(332.7158102485));
    assert_eq!(pmls.details[0].acceleration, Some(24009.0));
    assert_eq!(pmls.details[0].magnetic, Some(24015.0));
    assert_eq!(pmls.details[0].dip_deg, Some(-64.6968634908));
    assert_eq!(pmls.details[0].extend, Some(-1));

    let mut both: Survey = read_survey(&cave).unwrap();
    both.extend(pmls);
    assert_eq!(both.trips.len(), 3);
    assert_eq!(both.shots.len(), 87);
    assert_eq!(both.details.len(), 87);
    assert_eq!(both.sources.len(), 87);
    let stations: std::collections::BTreeSet<&str> = both
        .shots
        .iter()
        .filter(|(t, _)| *t < 2)
        .flat_map(|(_, x)| [x.from.as_str(), x.to.as_deref().unwrap_or("")])
        .collect();
    for r in both.records().filter(|r| r.trip_index == 2) {
        assert_eq!(r.trip.name, "pelda");
        assert!(
            stations.contains(r.shot.from.as_str()),
            "{} hangs off a Polygon station",
            r.shot.from
        );
    }
}

fn polygon_with_row(row: &str) -> Vec<u8> {
    let mut t = String::from(
        "POLYGON Cave Surveying Software\r\n\r\n*** Project ***\r\nProject name: x\r\n\r\n\
         *** Surveys ***\r\nSurvey name: a\r\nSurvey team: \r\n\t\r\nSurvey date: 46032.5\r\n\
         Declination: 4.2\r\nInstruments: \r\nFix point: 0\r\n1.0\t2.0\t3.0\t0\t0\t0\t0\r\n\
         Survey data\r\nFrom\tTo\tLength\tAzimuth\tVertical\tLabel\tLeft\tRight\tUp\tDown\tNote\r\n\
         0\t1\t4.2\t62.5\t12.0\t\t0\t0\t0\t0\tnote\r\n",
    );
    t.push_str(row);
    t.push_str("\r\n\r\nEnd of survey data.\r\n");
    t.into_bytes()
}

#[test]
fn bad_polygon_input_names_the_file_and_line() {
    let p = Path::new("bad.cave");
    // The scaffold itself reads.
    let ok = parse_polygon(p, &polygon_with_row("1\t2\t1.5\t10\t-3\t\t0\t0\t0\t0\t")).unwrap();
    assert_eq!(ok.shots.len(), 2);
    assert_eq!(ok.trips[0].team, "", "an empty club and no members");
    assert_eq!(
        ok.trips[0]
            .fixed
            .as_ref()
            .map(|f| (f.east_m, f.north_m, f.up_m)),
        Some((1.0, 2.0, 3.0))
    );
    // A trailing empty note may be missing.
    let ok = parse_polygon(p, &polygon_with_row("1\t2\t1.5\t10\t-3\t\t0\t0\t0\t0")).unwrap();
    assert_eq!(ok.details[1].comment, "");

    let e = parse_polygon(p, &polygon_with_row("1\t2\t1.5\t10")).unwrap_err();
    assert_eq!(e.line, 18);
    assert!(
        e.to_string()
            .starts_with("bad.cave:18: expected 11 tab-separated columns"),
        "{e}"
    );
    assert!(e.message.contains("no \"Vertical\""), "{e}");
    let e =
        parse_polygon(p, &polygon_with_row("1\t2\t1.5\tnorth\t-3\t\t0\t0\t0\t0\t")).unwrap_err();
    assert!(
        e.to_string()
            .contains("bad.cave:18: Azimuth \"north\" is not a number"),
        "{e}"
    );
    let e = parse_polygon(p, &polygon_with_row("1\t2\t1.5\t10\t-3\t\t0\t0\tup\t0\t")).unwrap_err();
    assert!(e.to_string().contains("bad.cave:18: Up \"up\""), "{e}");
    let e = parse_polygon(p, &polygon_with_row("1\t\t1.5\t10\t-3\t\t0\t0\t0\t0\t")).unwrap_err();
    assert!(
        e.to_string().contains("bad.cave:18: empty To station"),
        "{e}"
    );
    // An inclination beyond ±90° is the direction it describes, not an
    // error: -93° at 10° is -87° at 190°.
    let ok = parse_polygon(p, &polygon_with_row("1\t2\t1.5\t10\t-93\t\t0\t0\t0\t0\t")).unwrap();
    let s = &ok.shots[1].1;
    assert!((s.inclination_deg - -87.0).abs() < 1e-12, "{s:?}");
    assert!((s.azimuth_deg - 190.0).abs() < 1e-12, "{s:?}");
    assert_eq!(ok.folded.len(), 1);
    assert_eq!((ok.folded[0].shot, ok.folded[0].line), (1, 18));
    assert!(
        ok.folded[0]
            .to_string()
            .starts_with("bad.cave:18: inclination -93° is beyond ±90°"),
        "{}",
        ok.folded[0]
    );
    assert_eq!(ok.sources[1].text, "1\t2\t1.5\t10\t-93\t\t0\t0\t0\t0\t");
    let e = parse_polygon(p, &polygon_with_row("1\t2\t1.5\t10\tnan\t\t0\t0\t0\t0\t")).unwrap_err();
    assert!(
        e.to_string()
            .contains("bad.cave:18: Vertical \"nan\" is not finite"),
        "{e}"
    );

    let bad_fix = String::from_utf8(polygon_with_row(""))
        .unwrap()
        .replace("1.0\t2.0\t3.0\t0", "1.0\t2,0\t3.0\t0");
    let e = parse_polygon(p, bad_fix.as_bytes()).unwrap_err();
    assert!(
        e.to_string()
            .contains("bad.cave:14: fix point northing \"2,0\" is not a number"),
        "{e}"
    );
    let bad_decl = String::from_utf8(polygon_with_row(""))
        .unwrap()
        .replace("Declination: 4.2", "Declination: ?");
    let e = parse_polygon(p, bad_decl.as_bytes()).unwrap_err();
    assert!(e.to_string().contains("bad.cave:11: declination"), "{e}");
    let no_header = String::from_utf8(polygon_with_row(""))
        .unwrap()
        .replace("From\tTo\t", "Fro\tTo\t");
    let e = parse_polygon(p, no_header.as_bytes()).unwrap_err();
    assert!(
        e.to_string()
            .contains("bad.cave:16: expected the table header"),
        "{e}"
    );
    let e = parse_polygon(p, b"POLYGON\r\n*** Project ***\r\n").unwrap_err();
    assert!(
        e.to_string().contains("bad.cave: no \"*** Surveys ***\""),
        "{e}"
    );
}
