//! The one error of every reader: the file, the line and what is wrong.

use std::fmt;
use std::path::{Path, PathBuf};

/// What kind of fault a [`SurveyError`] is; its
/// [`message`](SurveyError::message) says the rest.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum ErrorKind {
    /// The file could not be read (missing, unreadable): the system's
    /// words are in the message.
    Unreadable,
    /// The file is not valid text in its encoding (UTF-8, or UTF-8 after
    /// a Polygon file's byte order mark).
    NotText,
    /// The text is not what the format holds: a row with too few fields,
    /// a number that does not read or is out of range, a missing header
    /// or section, a trip listed twice.
    Malformed,
}

/// A survey file that could not be read.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub struct SurveyError {
    /// The file.
    pub path: PathBuf,
    /// 1-based line, 0 when the whole file is at fault.
    pub line: usize,
    /// What kind of fault.
    pub kind: ErrorKind,
    /// What is wrong, in words.
    pub message: String,
}

impl fmt::Display for SurveyError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.line == 0 {
            write!(f, "{}: {}", self.path.display(), self.message)
        } else {
            write!(f, "{}:{}: {}", self.path.display(), self.line, self.message)
        }
    }
}

/// A [`ErrorKind::Malformed`] error at `line` of `path`.
pub(crate) fn err(path: &Path, line: usize, message: impl Into<String>) -> SurveyError {
    SurveyError {
        path: path.to_path_buf(),
        line,
        kind: ErrorKind::Malformed,
        message: message.into(),
    }
}
