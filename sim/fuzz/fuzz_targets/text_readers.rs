//! The other text readers, on arbitrary bytes read as UTF-8 with
//! replacement: a TopoDroid CSV export, a PocketTopo text export, and a
//! `.dxlog` recording.
//!
//! Checks, besides "no panic":
//! - a survey that reads has one detail and one source per shot, every
//!   shot's trip exists, every source line is a line of the input, every
//!   shot passes the readers' range checks, and every trip's declination
//!   is a finite number;
//! - an error names a line of the input (or 0, the whole file);
//! - a recording that reads has its times in order and within a year, and
//!   reads back from what it writes: the same model, header and chunks
//!   (times to the millisecond the format keeps).
#![no_main]

use std::path::Path;

use distox_sim::dxlog::{Recording, MAX_TIME_S};
use distox_sim::survey::{parse_pockettopo_txt, parse_topodroid_csv, Survey, SurveyError};
use libfuzzer_sys::fuzz_target;

fn survey(s: &Survey, max_line: usize) {
    assert_eq!(s.details.len(), s.shots.len());
    assert_eq!(s.sources.len(), s.shots.len());
    for ((t, shot), (_, line, _)) in s.shots.iter().zip(&s.sources) {
        assert!(*t < s.trips.len());
        assert!(*line >= 1 && *line <= max_line, "line {line} of {max_line}");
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
    if let Ok(r) = Recording::parse(&text) {
        let mut last = std::time::Duration::ZERO;
        for c in &r.chunks {
            assert!(c.at >= last);
            assert!(c.at.as_secs_f64() <= MAX_TIME_S);
            last = c.at;
        }
        let mut out = Vec::new();
        r.write(&mut out).unwrap();
        let back = Recording::parse(std::str::from_utf8(&out).unwrap())
            .unwrap_or_else(|e| panic!("what it wrote does not read back: {e}"));
        assert_eq!(back.model, r.model);
        assert_eq!(back.header, r.header);
        assert_eq!(back.chunks.len(), r.chunks.len());
        for (a, b) in back.chunks.iter().zip(&r.chunks) {
            assert_eq!(a.direction, b.direction);
            assert_eq!(a.bytes, b.bytes);
            assert!((a.at.as_secs_f64() - b.at.as_secs_f64()).abs() <= 0.0005 + 1e-9);
        }
    }
});
