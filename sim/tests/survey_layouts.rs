//! Every layout the survey readers accept: PMLS trip files in the 7-field
//! layout and in TopoDroid's 12- to 30-field `shots` layouts read to the
//! same shots, TopoDroid's status 1 comes in as deleted, the Polygon
//! example reads with its surveys, fixed point, Hungarian letters and loop,
//! its PMLS hedgehogs hang off it by name, bad input names file and line,
//! and the simulator plays a 17-field file.

use std::path::{Path, PathBuf};

use distox_sim::polygon::{parse_polygon, read_polygon};
use distox_sim::scenario::ScenarioShot;
use distox_sim::survey::{
    Survey, SurveyError, parse_pmls_trip, parse_pockettopo_txt, parse_topodroid_csv, read_pmls,
    read_survey,
};

#[path = "../../tests/testdata_support/mod.rs"]
mod testdata_support;

use testdata_support::testdata;

fn temp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!(
        "hedgehog-survey-layouts-{}-{name}",
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The reading alone: what PMLS reads of a line.
fn reading(s: &ScenarioShot) -> (String, Option<String>, f64, f64, f64) {
    (
        s.from.clone(),
        s.to.clone(),
        s.distance_m,
        s.azimuth_deg,
        s.inclination_deg,
    )
}

/// A plausible roll for line `i`, written as TopoDroid writes its floats.
fn roll(i: usize) -> String {
    format!("{:.10}", (i * 37 % 3600) as f64 / 10.0)
}

/// Line `i` of a 7-field PMLS file with TopoDroid's columns added, in the
/// layout of `fields` fields (see the module docs of `survey`).
fn widen(line: &str, i: usize, fields: usize, deleted: bool) -> String {
    let leg = line.split('|').nth(3).is_some_and(|t| !t.is_empty());
    let roll = roll(i);
    let acc = format!("{}", 23950 + i % 97);
    let mag = format!("{}", 23900 + i % 131);
    let dip = format!("{:.10}", -64.5 - (i % 50) as f64 / 100.0);
    let extend = if leg { "1" } else { "-1" };
    let status = if deleted { "1" } else { "0" };
    let comment = if i.is_multiple_of(500) {
        format!("note {i}")
    } else {
        String::new()
    };
    let extra: Vec<String> = match fields {
        12 => vec![roll, extend.into(), "0".into(), status.into(), comment],
        13 => vec![
            roll,
            extend.into(),
            "0".into(),
            "0".into(),
            status.into(),
            comment,
        ],
        15 | 16 | 17 | 30 => {
            let mut v = vec![
                roll,
                acc,
                mag,
                dip,
                extend.into(),
                "0".into(),
                "0".into(),
                status.into(),
            ];
            if fields >= 16 {
                v.push(comment);
            }
            if fields >= 17 {
                v.push("0".into());
            }
            if fields == 30 {
                // millis, color, stretch, address, rawMx..rawGz, idx, time
                v.extend(
                    [
                        "1700000000",
                        "0",
                        "0.0",
                        "00:13:43:01:02:03",
                        "1",
                        "2",
                        "3",
                        "4",
                        "5",
                        "6",
                        "0",
                        "0",
                        "0",
                    ]
                    .map(String::from),
                );
            }
            v
        }
        _ => unreachable!("test layouts"),
    };
    let mut out = line.to_string();
    for e in extra {
        out.push('|');
        out.push_str(&e);
    }
    assert_eq!(out.split('|').count(), fields, "{out}");
    out
}

/// Writes ferenc's trip in the layout of `fields` fields into a new
/// directory, the lines in `deleted` with status 1; returns its main.csv.
fn ferenc_as(fields: usize, deleted: &[usize]) -> PathBuf {
    let src = testdata("pmls-ferenc");
    // Tests run in parallel: each layout and set of deleted lines has its
    // own directory.
    let tag: Vec<String> = deleted.iter().map(|d| d.to_string()).collect();
    let dir = temp(&format!("ferenc-{fields}-deleted-{}", tag.join("-")));
    std::fs::copy(src.join("main.csv"), dir.join("main.csv")).unwrap();
    let text = std::fs::read_to_string(src.join("1.csv")).unwrap();
    let mut out = String::new();
    for (i, line) in text.lines().enumerate() {
        out.push_str(&widen(line, i, fields, deleted.contains(&i)));
        out.push('\n');
    }
    std::fs::write(dir.join("1.csv"), out).unwrap();
    dir.join("main.csv")
}

#[test]
fn ferenc_reads_to_the_same_shots_in_every_topodroid_layout() {
    let main = testdata("pmls-ferenc/main.csv");
    let seven = read_pmls(&main).unwrap();
    assert_eq!(seven.shots.len(), 9494);
    assert!(
        seven
            .details
            .iter()
            .all(|d| d.fields == 7 && d.roll_deg.is_none() && d.status.is_none() && !d.deleted)
    );
    assert_eq!(seven.trips[0].init_station, "0");
    for fields in [12, 13, 15, 16, 17, 30] {
        let wide = read_pmls(&ferenc_as(fields, &[])).unwrap();
        assert_eq!(wide.trips, seven.trips, "{fields} fields");
        assert_eq!(wide.shots.len(), seven.shots.len(), "{fields} fields");
        for (i, ((ta, a), (tb, b))) in seven.shots.iter().zip(&wide.shots).enumerate() {
            assert_eq!(ta, tb);
            assert_eq!(reading(a), reading(b), "{fields} fields, line {}", i + 1);
            let want_roll: f64 = roll(i).parse().unwrap();
            assert_eq!(b.roll_deg, want_roll, "the roll is played");
            let d = &wide.details[i];
            assert_eq!(d.fields, fields);
            assert_eq!(d.roll_deg, Some(want_roll));
            assert_eq!(d.status, Some(0), "{fields} fields, line {}", i + 1);
            assert!(!d.deleted);
            assert_eq!(d.shot_id.as_deref(), Some((i + 1).to_string().as_str()));
            assert_eq!(d.extend, Some(if a.is_leg() { 1 } else { -1 }));
            if fields >= 15 {
                assert_eq!(d.acceleration, Some((23950 + i % 97) as f64));
                assert_eq!(d.magnetic, Some((23900 + i % 131) as f64));
                let dip = -64.5 - (i % 50) as f64 / 100.0;
                assert!((d.dip_deg.unwrap() - dip).abs() < 1e-9);
                assert_eq!(d.leg, Some(0));
            } else {
                assert_eq!((d.acceleration, d.magnetic, d.dip_deg), (None, None, None));
            }
            if fields == 15 {
                assert_eq!(d.comment, "");
            } else if i.is_multiple_of(500) {
                assert_eq!(d.comment, format!("note {i}"));
            }
            assert_eq!(d.shot_type, (fields >= 17).then_some(0), "{fields} fields");
            // The raw line is the line as written, every field of it.
            assert_eq!(wide.sources[i].2.split('|').count(), fields);
            assert_eq!(wide.sources[i].1, i + 1);
        }
    }
}

#[test]
fn a_status_1_shot_reads_as_deleted_and_stays_in_the_survey() {
    let main = ferenc_as(17, &[2, 40]);
    let s = read_pmls(&main).unwrap();
    let deleted: Vec<usize> = s
        .details
        .iter()
        .enumerate()
        .filter(|(_, d)| d.deleted)
        .map(|(i, _)| i)
        .collect();
    assert_eq!(deleted, vec![2, 40]);
    assert_eq!(s.details[2].status, Some(1));
    // Line 3 of ferenc is the leg 1.1 -> 0: it stays a leg, and is played.
    assert_eq!(s.shots[2].1.to.as_deref(), Some("0"));
    assert_eq!(s.scenario().len(), 9494);
    let r: Vec<_> = s.records().collect();
    assert_eq!(r.len(), 9494);
    assert!(r[40].details.deleted && r[40].source.1 == 41 && r[40].trip.id == "1");
    // Old layouts carry the status too.
    for fields in [12, 13, 15, 16] {
        let s = read_pmls(&ferenc_as(fields, &[7])).unwrap();
        assert!(s.details[7].deleted, "{fields} fields");
        assert_eq!(s.details.iter().filter(|d| d.deleted).count(), 1);
    }
}

#[test]
fn layouts_that_cannot_be_told_apart_keep_the_roll_and_the_raw_line_only() {
    let dir = temp("ambiguous");
    let f = dir.join("1.csv");
    std::fs::write(
        &f,
        "1|1|0|1|2.0|10|5|33.5\n1|2|1||1.0|20|-5|44.5|1|1|1\n1|3|1||1.0|20|-5|x|1|1|1|1|1|1|1\n",
    )
    .unwrap();
    let s = parse_pmls_trip(&f, &std::fs::read_to_string(&f).unwrap()).unwrap();
    assert_eq!(s.trips[0].id, "1");
    assert_eq!(s.details[0].roll_deg, Some(33.5));
    assert_eq!(s.shots[0].1.roll_deg, 33.5);
    assert_eq!(s.details[1].fields, 11);
    assert_eq!(s.details[1].roll_deg, Some(44.5));
    assert_eq!((s.details[1].status, s.details[1].deleted), (None, false));
    // 15 fields, status 1, a roll that does not read: unknown, not an error.
    assert_eq!(s.details[2].roll_deg, None);
    assert_eq!(s.shots[2].1.roll_deg, 0.0);
    assert!(s.details[2].deleted);
    assert_eq!(s.sources[2].2, "1|3|1||1.0|20|-5|x|1|1|1|1|1|1|1");
}

#[test]
fn main_csv_init_station_and_short_rows_read_as_pmls_reads_them() {
    let dir = temp("main");
    std::fs::write(
        dir.join("main.csv"),
        "id|name|day|team|comment|declination|init_station\n\
         a|first|2020.01.01|Ann, Bob|wet|3.5|A0\n\
         b|second|2020.01.02|||4.38\n\
         c\n\
         d|fourth|2020.01.04|||1.5|0|0|0|0|1700000000|0\n",
    )
    .unwrap();
    for id in ["a", "b", "c", "d"] {
        std::fs::write(
            dir.join(format!("{id}.csv")),
            format!("{id}|1|A0|A1|1.0|0|0\n"),
        )
        .unwrap();
    }
    let s = read_pmls(&dir.join("main.csv")).unwrap();
    let t = &s.trips;
    assert_eq!(t.len(), 4);
    assert_eq!(
        (
            t[0].name.as_str(),
            t[0].team.as_str(),
            t[0].comment.as_str()
        ),
        ("first", "Ann, Bob", "wet")
    );
    assert_eq!(
        (t[0].declination_deg, t[0].init_station.as_str()),
        (3.5, "A0")
    );
    assert_eq!(
        (t[1].declination_deg, t[1].init_station.as_str()),
        (4.38, "")
    );
    assert_eq!((t[2].name.as_str(), t[2].declination_deg), ("", 0.0));
    assert_eq!(
        (t[3].declination_deg, t[3].init_station.as_str()),
        (1.5, "0")
    );
    assert_eq!(
        s.shots.iter().map(|(t, _)| *t).collect::<Vec<_>>(),
        [0, 1, 2, 3]
    );
    // The same main.csv saved with a UTF-8 byte order mark.
    let text = std::fs::read(dir.join("main.csv")).unwrap();
    std::fs::write(
        dir.join("main.csv"),
        [b"\xEF\xBB\xBF".as_slice(), &text].concat(),
    )
    .unwrap();
    assert_eq!(read_survey(&dir.join("main.csv")).unwrap(), s);
}

fn read_err(main: &Path) -> SurveyError {
    read_survey(main).expect_err("should be refused")
}

#[test]
fn bad_pmls_input_names_the_file_and_line() {
    let dir = temp("bad-pmls");
    let main = dir.join("main.csv");
    std::fs::write(
        &main,
        "id|name|day|team|comment|declination|init_station\n1|t|d|||0|0\n",
    )
    .unwrap();
    // Fewer than 7 fields.
    std::fs::write(dir.join("1.csv"), "1|1|0|1|1.0|2.0|3.0\n\n1|2|1||1.0|2.0\n").unwrap();
    let e = read_err(&main);
    assert_eq!((e.path.as_path(), e.line), (dir.join("1.csv").as_path(), 3));
    assert!(
        e.to_string()
            .contains("1.csv:3: expected at least 7 |-separated fields"),
        "{e}"
    );
    assert!(e.message.ends_with("found 6"), "{e}");
    // A distance that is not a number, in a 17-field line.
    std::fs::write(
        dir.join("1.csv"),
        "1|1|0|1|1.0|2.0|3.0\n1|2|1||1,5|2.0|3.0|0|0|0|0|-1|0|0|0||0\n",
    )
    .unwrap();
    let e = read_err(&main);
    assert_eq!(e.line, 2);
    assert!(
        e.to_string()
            .contains("1.csv:2: distance \"1,5\" is not a number (field 5)"),
        "{e}"
    );
    // main.csv names a trip whose file is missing: main.csv's line.
    std::fs::write(dir.join("1.csv"), "1|1|0|1|1.0|2.0|3.0\n").unwrap();
    std::fs::write(
        &main,
        "id|name|day|team|comment|declination|init_station\n1|t|d|||0|0\n\n9|gone|d|||0|\n",
    )
    .unwrap();
    let e = read_err(&main);
    assert_eq!((e.path.as_path(), e.line), (main.as_path(), 4));
    assert!(
        e.message.contains("trip \"9\"") && e.message.contains("9.csv"),
        "{e}"
    );
    // A declination that is not a number.
    std::fs::write(
        &main,
        "id|name|day|team|comment|declination|init_station\n1|t|d|||east|0\n",
    )
    .unwrap();
    let e = read_err(&main);
    assert!(
        e.to_string()
            .contains("main.csv:2: declination \"east\" is not a number (field 6)"),
        "{e}"
    );
    // An empty id.
    std::fs::write(&main, "id|name\n|t\n").unwrap();
    let e = read_err(&main);
    assert_eq!(e.line, 2);
    assert!(e.message.contains("empty trip id"), "{e}");
}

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
    assert_eq!(s.sources[0].1, 35);
    assert_eq!(
        s.sources[1].2,
        "1\t2\t6.85\t88.0\t-4.5\t\t0\t0\t0\t0\tkis k\u{151}t\u{f6}mb \u{e9}l"
    );
    assert_eq!(s.sources[4].1, 56);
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
        distox_sim::polygon::decode_cp1250(&changed).as_bytes(),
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
    assert_eq!(ok.sources[1].2, "1\t2\t1.5\t10\t-93\t\t0\t0\t0\t0\t");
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

#[cfg(target_os = "linux")]
#[test]
fn the_simulator_plays_a_17_field_file_deleted_shots_included() {
    use distox_protocol::DeviceModel;
    use distox_protocol::link::{Event, Link, LinkConfig};
    use distox_sim::setup::{Listen, Scenario, Sim, SimOptions, build};
    use std::io::{Read, Write};
    use std::os::fd::AsFd;
    use std::time::{Duration, Instant};

    let main = testdata("polygon/pmls/main.csv");
    let want = read_survey(&main).unwrap();
    // As `hedgehog sim --survey FILE` builds it.
    let opts = SimOptions {
        model: distox_sim::Model::X310,
        firmware: None,
        scenario: Scenario::from_name(main.to_str().unwrap(), 1),
        interval: Duration::from_millis(5),
        speed: 1.0,
        faults: None,
        listen: Listen::Pty,
    };
    // A Polygon centreline plays too, its legs as shots.
    {
        let cave = testdata("polygon/example.cave");
        let cave = SimOptions {
            scenario: Scenario::from_name(cave.to_str().unwrap(), 1),
            ..opts.clone()
        };
        let Sim::Distox(runner) = build(&cave).unwrap() else {
            panic!("an X310 is a DistoX");
        };
        assert_eq!(runner.device().remaining(), 7);
    }
    let mut sim = build(&opts).unwrap();
    let Sim::Distox(runner) = &sim else {
        panic!("an X310 is a DistoX");
    };
    assert_eq!(runner.device().remaining(), 80, "deleted shots are played");
    let path = sim.describe();
    let stop = sim.stop_flag();
    let h = std::thread::spawn(move || sim.run());
    let mut port = std::fs::OpenOptions::new()
        .read(true)
        .write(true)
        .open(&path)
        .unwrap();
    let mut link = Link::new(DeviceModel::X310, LinkConfig::default());
    let mut shots = Vec::new();
    let deadline = Instant::now() + Duration::from_secs(60);
    let mut buf = [0u8; 256];
    while shots.len() < 80 && Instant::now() < deadline {
        let mut fds = [nix::poll::PollFd::new(
            port.as_fd(),
            nix::poll::PollFlags::POLLIN,
        )];
        nix::poll::poll(&mut fds, nix::poll::PollTimeout::from(50u16)).unwrap();
        let now = Instant::now();
        if fds[0]
            .revents()
            .is_some_and(|r| r.contains(nix::poll::PollFlags::POLLIN))
        {
            let n = port.read(&mut buf).unwrap();
            link.handle_bytes(now, &buf[..n]);
        }
        link.handle_timeout(now);
        while let Some(e) = link.poll_event() {
            match e {
                Event::Shot { token, shot, .. } => {
                    shots.push(shot);
                    link.confirm(token).unwrap();
                }
                Event::Vector { token, .. } => link.confirm(token).unwrap(),
                _ => {}
            }
        }
        while let Some(t) = link.poll_transmit() {
            port.write_all(&t.bytes).unwrap();
        }
    }
    stop.store(true, std::sync::atomic::Ordering::Relaxed);
    let _ = h.join();
    assert_eq!(shots.len(), 80);
    for (got, (_, w)) in shots.iter().zip(&want.shots) {
        assert_eq!(got.distance_m(), w.distance_m);
        let d = (got.azimuth_deg() - w.azimuth_deg).rem_euclid(360.0);
        assert!(
            d.min(360.0 - d) < 0.006,
            "{} vs {}",
            got.azimuth_deg(),
            w.azimuth_deg
        );
        assert!((got.inclination_deg() - w.inclination_deg).abs() < 0.006);
        // The measurement's coarse roll (1/256 of a turn); the vector has
        // the rest.
        let roll = got.roll_deg().expect("a DistoX sends its roll");
        let r = (roll - w.roll_deg).rem_euclid(360.0);
        assert!(r.min(360.0 - r) < 1.5, "roll {roll} vs {}", w.roll_deg);
    }
    // Shot 6 (deleted in TopoDroid) came through like the others.
    assert_eq!(shots[5].distance_m(), 2.932);
}

/// The unit vector (east, north, up) of a reading, by the textbook
/// formula: what the angles as written describe.
fn direction(azimuth_deg: f64, inclination_deg: f64) -> [f64; 3] {
    let (a, i) = (azimuth_deg.to_radians(), inclination_deg.to_radians());
    [i.cos() * a.sin(), i.cos() * a.cos(), i.sin()]
}

/// Inclinations written beyond ±90° (as at azimuth 10°), each with the
/// reading it describes worked out by hand.
const BEYOND: [(&str, f64, f64); 5] = [
    ("-179.69", 190.0, -0.31),
    ("95", 190.0, 85.0),
    ("-90.0001", 190.0, -89.9999),
    ("180", 190.0, 0.0),
    ("450", 10.0, 90.0),
];

fn assert_folded(s: &Survey, file: &str, first_line: usize) {
    assert_eq!(s.shots.len(), BEYOND.len() + 1, "every row read");
    assert_eq!(s.folded.len(), BEYOND.len(), "{:?}", s.folded);
    for (k, (written, az, inc)) in BEYOND.iter().enumerate() {
        let shot = &s.shots[k + 1].1;
        let f = &s.folded[k];
        assert_eq!((f.shot, f.line), (k + 1, first_line + k), "{f:?}");
        assert!(f.path.ends_with(file), "{f:?}");
        assert_eq!(f.inclination_written_deg, written.parse::<f64>().unwrap());
        assert_eq!(f.azimuth_written_deg, 10.0);
        // Exactly the folded angles a surveyor writes (no -0.31000000000000227).
        assert_eq!(
            (shot.azimuth_deg, shot.inclination_deg),
            (*az, *inc),
            "{written}: read as {shot:?}"
        );
        // The same direction as the angles written.
        let (got, want) = (
            direction(shot.azimuth_deg, shot.inclination_deg),
            direction(10.0, written.parse().unwrap()),
        );
        for c in 0..3 {
            assert!(
                (got[c] - want[c]).abs() < 1e-10,
                "{written}: {got:?} vs {want:?}"
            );
        }
        // The line as written is kept.
        assert!(
            s.sources[k + 1].2.contains(written),
            "{:?}",
            s.sources[k + 1]
        );
        assert!(
            f.to_string().starts_with(&format!(
                "{file}:{}: inclination {}° is beyond ±90°: read as the direction it describes",
                first_line + k,
                written.parse::<f64>().unwrap()
            )),
            "{f}"
        );
    }
    // A row within ±90° is read as written.
    assert_eq!(
        (s.shots[0].1.azimuth_deg, s.shots[0].1.inclination_deg),
        (10.0, -90.0)
    );
}

#[test]
fn every_reader_reads_an_inclination_beyond_90_as_the_direction_it_describes() {
    let p = Path::new("t.csv");
    let mut pmls = String::from("1|1|0|1|2.0|10|-90\n");
    let mut td = String::from("# name: t\n0,1,2.0,10,-90\n");
    let mut pt = String::from("TRIP\nDATE 2020-01-01\nDATA\n0\t1\t10\t-90\t2.0\t>\n");
    for (k, (written, _, _)) in BEYOND.iter().enumerate() {
        pmls.push_str(&format!("1|{}|1||1.5|10|{written}\n", k + 2));
        td.push_str(&format!("1,-,1.5,10,{written}\n"));
        pt.push_str(&format!("1\t\t10\t{written}\t1.5\t>\n"));
    }
    assert_folded(&parse_pmls_trip(p, &pmls).unwrap(), "t.csv", 2);
    assert_folded(&parse_topodroid_csv(p, &td).unwrap(), "t.csv", 3);
    let pt_path = Path::new("t.txt");
    assert_folded(&parse_pockettopo_txt(pt_path, &pt).unwrap(), "t.txt", 5);
    // Not a number stays an error.
    let e = parse_pmls_trip(p, "1|1|0|1|2.0|10|-inf\n").unwrap_err();
    assert!(
        e.to_string()
            .contains("t.csv:1: inclination \"-inf\" is not finite"),
        "{e}"
    );
    let e = parse_topodroid_csv(p, "0,1,2.0,10,NaN\n").unwrap_err();
    assert!(
        e.to_string()
            .contains("t.csv:1: clino \"NaN\" is not finite"),
        "{e}"
    );
}

#[test]
fn main_csv_keys_trips_by_id_and_refuses_an_id_listed_twice() {
    let dir = temp("ids");
    let main = dir.join("main.csv");
    std::fs::write(
        &main,
        "id|name|day|team|comment|declination|init_station\n3|cave|2024.05.01|||0|0\n4|cave|2024.05.01|||0|\n",
    )
    .unwrap();
    std::fs::write(dir.join("3.csv"), "3|1|0|1|2.0|10|0\n").unwrap();
    // An empty trip file: a trip with no shots.
    std::fs::write(dir.join("4.csv"), "").unwrap();
    let s = read_pmls(&main).unwrap();
    let trips: Vec<(&str, &str)> = s
        .trips
        .iter()
        .map(|t| (t.id.as_str(), t.name.as_str()))
        .collect();
    assert_eq!(trips, [("3", "cave"), ("4", "cave")]);
    assert_eq!(s.shots.len(), 1);

    std::fs::write(
        &main,
        "id|name|day|team|comment|declination|init_station\n3|a|||||\n4|b|||||\n3|c|||||\n",
    )
    .unwrap();
    let e = read_err(&main);
    assert_eq!(e.line, 4, "{e}");
    assert!(
        e.message
            .contains("trip id \"3\" is listed twice (lines 2 and 4)"),
        "{e}"
    );

    std::fs::write(&main, "id|name|day|team|comment|declination|init_station\n").unwrap();
    let e = read_err(&main);
    assert!(
        e.to_string()
            .ends_with("main.csv: lists no trips (a header and no trip line): nothing to read"),
        "{e}"
    );
}

#[test]
fn a_topodroid_csv_with_no_shot_row_is_an_error() {
    let p = Path::new("empty.csv");
    for (text, what) in [
        ("", "empty file"),
        ("\n\n", "empty file"),
        (
            "# name: x\n# date: 2024.01.01\n# from, to, tape, compass, clino\n",
            "only header lines",
        ),
    ] {
        let e = parse_topodroid_csv(p, text).unwrap_err();
        assert_eq!(e.line, 0);
        assert_eq!(
            e.to_string(),
            format!(
                "empty.csv: {what}, no shot rows: a TopoDroid CSV export of a trip has at least one"
            )
        );
    }
}
