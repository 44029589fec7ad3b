//! The small text helpers every format shares: the provenance [`Header`],
//! numbers in their shortest exact form, dates, one-line text, station
//! names escaped reversibly for Survex and Therion, survey ids and file
//! stems.
//!
//! Pure functions on strings and numbers: no cave model, no files.

use std::collections::BTreeSet;
use std::path::Path;

/// What every file says about where it came from.
pub(crate) struct Header {
    /// "Hedgehog 0.1.0".
    pub program: String,
    /// The station log's file name.
    pub source: String,
    /// When (UTC, ISO 8601).
    pub at: String,
}

impl Header {
    pub(super) fn new(db: &Path) -> Header {
        Header {
            program: format!("Hedgehog {}", env!("CARGO_PKG_VERSION")),
            source: db
                .file_name()
                .map(|n| n.to_string_lossy().into_owned())
                .unwrap_or_default(),
            at: crate::store::now_utc(),
        }
    }

    /// "Hedgehog 0.1.0 export of log.sqlite, 2026-12-13T…".
    pub fn line(&self) -> String {
        format!(
            "{} export of {}, {}",
            self.program,
            one_line(&self.source),
            self.at
        )
    }
}

/// A number in the shortest form that reads back to the same `f64`, never
/// in exponent notation, `-0` written `0`.
pub(crate) fn decimal(x: f64) -> String {
    if x == 0.0 {
        "0".to_string()
    } else {
        format!("{x}")
    }
}

/// A date as surveyors write it (`2022.01.29`, `2022-01-29`, `2022/1/29`,
/// a leading ISO timestamp), as (year, month, day).
pub(crate) fn parse_date(s: &str) -> Option<(i32, u32, u32)> {
    let s = s.trim();
    let s = s.split(['T', ' ']).next().unwrap_or(s);
    let parts: Vec<&str> = s.split(['.', '-', '/']).collect();
    if parts.len() != 3
        || parts
            .iter()
            .any(|p| p.is_empty() || !p.bytes().all(|b| b.is_ascii_digit()))
    {
        return None;
    }
    if parts[0].len() != 4 {
        return None;
    }
    let y: i32 = parts[0].parse().ok()?;
    let m: u32 = parts[1].parse().ok()?;
    let d: u32 = parts[2].parse().ok()?;
    let leap = (y % 4 == 0 && y % 100 != 0) || y % 400 == 0;
    let days = match m {
        1 | 3 | 5 | 7 | 8 | 10 | 12 => 31,
        4 | 6 | 9 | 11 => 30,
        2 if leap => 29,
        2 => 28,
        _ => return None,
    };
    ((1..=days).contains(&d)).then_some((y, m, d))
}

/// Names as a quoted list.
pub(crate) fn quoted(names: &[String]) -> String {
    if names.is_empty() {
        return "none".into();
    }
    names
        .iter()
        .map(|n| format!("{n:?}"))
        .collect::<Vec<_>>()
        .join(", ")
}

/// Text on one line (newlines and tabs become spaces).
pub(crate) fn one_line(s: &str) -> String {
    s.chars()
        .map(|c| if c.is_control() { ' ' } else { c })
        .collect()
}

/// Escapes a name for the survey tools: ASCII letters, digits, `_`, `-` and
/// `.` stay; every other byte of its UTF-8 (`+` too) becomes `+XX` (two
/// lowercase hex digits); a name that is a lone `-` (the splay marker)
/// becomes `+2d`. Reversible: see [`unescape_name`].
pub(crate) fn escape_name(name: &str) -> String {
    if name == "-" {
        return "+2d".into();
    }
    let mut out = String::with_capacity(name.len());
    for b in name.bytes() {
        if b.is_ascii_alphanumeric() || matches!(b, b'_' | b'-' | b'.') {
            out.push(b as char);
        } else {
            out.push_str(&format!("+{b:02x}"));
        }
    }
    out
}

/// Reverses `escape_name`.
pub fn unescape_name(escaped: &str) -> Option<String> {
    let b = escaped.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'+' {
            let hex = escaped.get(i + 1..i + 3)?;
            out.push(u8::from_str_radix(hex, 16).ok()?);
            i += 3;
        } else {
            out.push(b[i]);
            i += 1;
        }
    }
    String::from_utf8(out).ok()
}

/// A survey identifier (`*begin`, `survey`): letters, digits and `_` only,
/// unique among `taken`.
pub(crate) fn survey_id(name: &str, taken: &mut BTreeSet<String>) -> String {
    let mut base: String = name
        .chars()
        .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
        .collect();
    if base.is_empty() || !base.as_bytes()[0].is_ascii_alphabetic() {
        base.insert(0, 't');
    }
    let mut id = base.clone();
    let mut k = 2;
    while !taken.insert(id.clone()) {
        id = format!("{base}_{k}");
        k += 1;
    }
    id
}

/// A file name for a station (or trip) inside an export folder.
pub(crate) fn file_stem(name: &str) -> String {
    let e = escape_name(name);
    match e.strip_prefix('.') {
        Some(rest) => format!("+2e{rest}"),
        None => e,
    }
}
