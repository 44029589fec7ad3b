//! The `.dxlog` recording reader, on arbitrary bytes read as UTF-8 with
//! replacement (the survey file readers' targets are in
//! `survey-files/fuzz/`).
//!
//! Checks, besides "no panic":
//! - a recording that reads has its times in order and within a year, and
//!   reads back from what it writes: the same model, header and chunks
//!   (times to the millisecond the format keeps).
#![no_main]

use distox_sim::dxlog::{Recording, MAX_TIME_S};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let text = String::from_utf8_lossy(data);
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
