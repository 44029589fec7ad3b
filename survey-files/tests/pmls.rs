//! PMLS input in every layout the reader accepts: trip files in the
//! 7-field layout and in TopoDroid's 12- to 30-field `shots` layouts read
//! to the same shots, TopoDroid's status 1 comes in as deleted, `main.csv`
//! keys its trips by id, and bad input names file and line.

use std::path::{Path, PathBuf};

use survey_files::pmls::{parse_pmls_trip, read_pmls};
use survey_files::{SurveyError, SurveyShot, read_survey};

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
fn reading(s: &SurveyShot) -> (String, Option<String>, f64, f64, f64) {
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
/// layout of `fields` fields (see the docs of `survey_files::pmls`).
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
            assert_eq!(wide.sources[i].text.split('|').count(), fields);
            assert_eq!(wide.sources[i].line, i + 1);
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
    assert_eq!(s.shots.len(), 9494);
    let r: Vec<_> = s.records().collect();
    assert_eq!(r.len(), 9494);
    assert!(r[40].details.deleted && r[40].source.line == 41 && r[40].trip.id == "1");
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
    assert_eq!(s.details[1].fields, 11);
    assert_eq!(s.details[1].roll_deg, Some(44.5));
    assert_eq!((s.details[1].status, s.details[1].deleted), (None, false));
    // 15 fields, status 1, a roll that does not read: unknown, not an error.
    assert_eq!(s.details[2].roll_deg, None);
    assert!(s.details[2].deleted);
    assert_eq!(s.sources[2].text, "1|3|1||1.0|20|-5|x|1|1|1|1|1|1|1");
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
fn malformed_survey_names_file_and_line() {
    let dir = temp("malformed");
    std::fs::write(
        dir.join("main.csv"),
        "id|name|day|team|comment|declination|init_station\n1|t|d|||2.5|0\n",
    )
    .unwrap();
    std::fs::write(dir.join("1.csv"), "1|1|0|1|3.2|10.0|5.0\n1|2|1||x|10|5\n").unwrap();
    let e: SurveyError = read_survey(&dir.join("main.csv")).unwrap_err();
    assert_eq!(e.line, 2);
    assert!(e.path.ends_with("1.csv"));
    assert!(
        e.to_string().contains("distance \"x\" is not a number"),
        "{e}"
    );
    std::fs::write(dir.join("1.csv"), "1|1|0|1|3.2|10.0|inf\n").unwrap();
    let e = read_survey(&dir.join("main.csv")).unwrap_err();
    assert!(
        e.to_string()
            .contains("1.csv:1: inclination \"inf\" is not finite"),
        "{e}"
    );
    // Beyond ±90° is a direction, read as the one it describes.
    std::fs::write(dir.join("1.csv"), "1|1|0|1|3.2|10.0|95.0\n").unwrap();
    let s = read_survey(&dir.join("main.csv")).unwrap();
    assert_eq!(
        (s.shots[0].1.azimuth_deg, s.shots[0].1.inclination_deg),
        (190.0, 85.0)
    );
    std::fs::write(dir.join("td.csv"), "# from, to, tape\nA,-,1.0,2.0\n").unwrap();
    let e = read_survey(&dir.join("td.csv")).unwrap_err();
    assert!(
        e.to_string().contains("td.csv:2: expected at least 5"),
        "{e}"
    );
}
