//! The shared line reader: a file's bytes, as UTF-8 text without a
//! leading byte order mark (as Windows editors write one), cut into
//! numbered lines, and the numbers read from their fields.
//!
//! Lines end in LF or CRLF; [`numbered`] gives each with its 1-based
//! number and without its CR. Polygon files are decoded by
//! [`crate::polygon`] (Windows-1250) and cut there, keeping their last
//! empty line for its look-ahead; they share [`read_bytes`] and [`number`].

use std::path::Path;

use crate::error::{ErrorKind, SurveyError, err};

/// The bytes of `path`; an [`ErrorKind::Unreadable`] error naming it when
/// they cannot be read.
pub(crate) fn read_bytes(path: &Path) -> Result<Vec<u8>, SurveyError> {
    std::fs::read(path).map_err(|e| SurveyError {
        kind: ErrorKind::Unreadable,
        ..err(path, 0, format!("cannot read: {e}"))
    })
}

/// UTF-8 text, without a leading byte order mark. Invalid UTF-8 is an
/// [`ErrorKind::NotText`] error naming the line it is on.
pub(crate) fn utf8(path: &Path, mut bytes: Vec<u8>) -> Result<String, SurveyError> {
    if bytes.starts_with(b"\xEF\xBB\xBF") {
        bytes.drain(..3);
    }
    String::from_utf8(bytes).map_err(|e| {
        let text = &e.as_bytes()[..e.utf8_error().valid_up_to()];
        not_text(path, text, "not valid UTF-8")
    })
}

/// An [`ErrorKind::NotText`] error on the line after the last line feed
/// of `valid` (the text read before the fault).
pub(crate) fn not_text(path: &Path, valid: &[u8], message: &str) -> SurveyError {
    let line = valid.iter().filter(|b| **b == b'\n').count() + 1;
    SurveyError {
        kind: ErrorKind::NotText,
        ..err(path, line, message)
    }
}

/// The text of `path` ([`read_bytes`], then [`utf8`]).
pub(crate) fn read(path: &Path) -> Result<String, SurveyError> {
    utf8(path, read_bytes(path)?)
}

/// Each line of `text` with its 1-based number, without its line end (LF
/// or CRLF; any CRs before the LF go too).
pub(crate) fn numbered(text: &str) -> impl Iterator<Item = (usize, &str)> + '_ {
    text.lines()
        .enumerate()
        .map(|(i, line)| (i + 1, line.trim_end_matches('\r')))
}

/// A field that must be a finite number; `field` names it in the error.
pub(crate) fn number(
    path: &Path,
    line: usize,
    field: &str,
    text: &str,
) -> Result<f64, SurveyError> {
    let v: f64 = text
        .trim()
        .parse()
        .map_err(|_| err(path, line, format!("{field} {text:?} is not a number")))?;
    if !v.is_finite() {
        return Err(err(path, line, format!("{field} {text:?} is not finite")));
    }
    Ok(v)
}
