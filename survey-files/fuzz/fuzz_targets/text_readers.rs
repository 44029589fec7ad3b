//! The other text readers, on arbitrary bytes read as UTF-8 with
//! replacement: a TopoDroid CSV export and a PocketTopo text export.
//!
//! Checks, besides "no panic":
//! - a survey that reads has one detail and one source per shot, every
//!   shot's trip exists, every source line is a line of the input, every
//!   shot passes the readers' range checks, and every trip's declination
//!   is a finite number;
//! - an error names a line of the input (or 0, the whole file).
#![no_main]

use std::path::Path;

use survey_files::pockettopo::parse_pockettopo_txt;
use survey_files::topodroid::parse_topodroid_csv;
use survey_files::{Survey, SurveyError};
use libfuzzer_sys::fuzz_target;

fn survey(s: &Survey, max_line: usize) {
    assert_eq!(s.details.len(), s.shots.len());
    assert_eq!(s.sources.len(), s.shots.len());
    for ((t, shot), source) in s.shots.iter().zip(&s.sources) {
        let line = source.line;
        assert!(*t < s.trips.len());
        assert!(line >= 1 && line <= max_line, "line {line} of {max_line}");
        assert!((0.0..=1310.71).contains(&shot.distance_m));
        assert!((-90.0..=90.0).contains(&shot.inclination_deg));
        assert!(shot.azimuth_deg.is_finite());
        assert!(!shot.from.is_empty());
    }
    for t in &s.trips {
        assert!(t.declination_deg.is_finite());
    }
}

fn error(e: &SurveyError, max_line: usize) {
    assert!(e.line <= max_line, "{e}");
    assert!(!e.message.is_empty());
}

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
    let n = text.split('\n').count();
    match parse_topodroid_csv(Path::new("fuzz.csv"), &text) {
        Ok(s) => survey(&s, n),
        Err(e) => error(&e, n),
    }
    match parse_pockettopo_txt(Path::new("fuzz.txt"), &text) {
        Ok(s) => survey(&s, n),
        Err(e) => error(&e, n),
    }
});
