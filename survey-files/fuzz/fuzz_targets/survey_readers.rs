//! The survey readers that take text from other programs, on arbitrary
//! bytes: a Polygon `.cave` file, a PMLS trip file (`<id>.csv`) and a PMLS
//! `main.csv`.
//!
//! Checks, besides "no panic":
//! - a survey that reads has one detail and one source per shot, every
//!   shot's trip exists, and every source line is a line of the input;
//! - every shot read passes the readers' own checks (distance 0 to
//!   1310.71 m, inclination within ±90°, a from station);
//! - a PMLS shot's details say how many fields its line had (7 or more),
//!   and it is deleted exactly when its TopoDroid status is 1;
//! - a Polygon shot is always a leg;
//! - an error names a line of the input (or 0, the whole file).
#![no_main]

use std::path::Path;

use survey_files::pmls::{parse_main_csv, parse_pmls_trip};
use survey_files::polygon::parse_polygon;
use survey_files::{Survey, SurveyError};
use libfuzzer_sys::fuzz_target;

fn lines(text: &str) -> usize {
    text.split('\n').count()
}

fn common(s: &Survey, max_line: usize) {
    assert_eq!(s.details.len(), s.shots.len());
    assert_eq!(s.sources.len(), s.shots.len());
    assert_eq!(s.records().count(), s.shots.len());
    for ((t, shot), source) in s.shots.iter().zip(&s.sources) {
        let line = source.line;
        assert!(*t < s.trips.len());
        assert!(line >= 1 && line <= max_line, "line {line} of {max_line}");
        assert!((0.0..=1310.71).contains(&shot.distance_m));
        assert!((-90.0..=90.0).contains(&shot.inclination_deg));
        assert!(shot.azimuth_deg.is_finite());
        assert!(!shot.from.is_empty());
    }
    for d in &s.details {
        assert!(d.roll_deg.is_none_or(f64::is_finite));
    }
}

fn error_line(e: &SurveyError, max_line: usize) {
    assert!(e.line <= max_line, "{e}");
    assert!(!e.message.is_empty());
}

fuzz_target!(|data: &[u8]| {
    let cave = Path::new("fuzz.cave");
    // Windows-1250 decodes every byte to one character, so the line count
    // of the decoded text is the byte count of line feeds, plus one.
    let cave_lines = data.iter().filter(|b| **b == b'\n').count() + 1;
    match parse_polygon(cave, data) {
        Ok(s) => {
            common(&s, cave_lines);
            assert!(!s.trips.is_empty());
            assert!(s.shots.iter().all(|(_, x)| x.is_leg()));
            for t in &s.trips {
                if let Some(f) = &t.fixed {
                    assert_eq!(t.init_station, f.station);
                    assert!(f.line >= 1 && f.line <= cave_lines);
                }
            }
        }
        Err(e) => error_line(&e, cave_lines),
    }

    let text = String::from_utf8_lossy(data);
    let n = lines(&text);
    match parse_pmls_trip(Path::new("1.csv"), &text) {
        Ok(s) => {
            common(&s, n);
            assert_eq!(s.trips.len(), 1);
            for (d, source) in s.details.iter().zip(&s.sources) {
                assert!(d.fields >= 7);
                assert_eq!(d.fields, source.text.split('|').count());
                assert_eq!(d.deleted, d.status == Some(1));
            }
        }
        Err(e) => error_line(&e, n),
    }
    match parse_main_csv(Path::new("main.csv"), &text) {
        Ok(trips) => {
            for (t, line) in trips {
                assert!(!t.id.trim().is_empty());
                assert!(t.declination_deg.is_finite());
                assert!(line >= 2 && line <= n);
            }
        }
        Err(e) => error_line(&e, n),
    }
});
