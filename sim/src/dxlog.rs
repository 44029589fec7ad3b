//! The `.dxlog` recording format: a session on the wire, byte for byte.
//!
//! ```text
//! dxlog 1
//! model: x310
//! firmware: 2.5
//! source: free text saying where the recording came from
//! ---
//! # seconds  direction  bytes
//! 0.000 D 01 e1 07 a2 32 3a 03 fb
//! 0.004 H 55
//! ```
//!
//! The first line is `dxlog 1`. Header lines `key: value` follow until a
//! line `---`; `model` is required (`a3`, `x310`, `xble`, `sap5`, `sap6`),
//! `firmware` is optional, other keys are kept. Each record line is the time
//! since the start in seconds, `D` for device-to-host or `H` for
//! host-to-device, and the bytes in hex (spaces optional). For a BLE device
//! each line is one notification or one write; for a serial link a line is
//! one read or write as it happened, so the chunking is kept too. `#` starts
//! a comment line; blank lines are ignored. The daemon writes this format for
//! every real session; the simulator replays it.

use std::fmt;
use std::io::{self, Write};
use std::path::{Path, PathBuf};
use std::time::Duration;

use crate::model::{Firmware, Model};

/// The latest time a record may have, in seconds from the start.
pub const MAX_TIME_S: f64 = 366.0 * 24.0 * 3600.0;
/// Which way a chunk went.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Direction {
    /// Device to host (`D`).
    DeviceToHost,
    /// Host to device (`H`).
    HostToDevice,
}

/// One chunk on the wire.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Chunk {
    /// Time since the start of the recording.
    pub at: Duration,
    /// Which way the bytes went (device to host, or host to device).
    pub direction: Direction,
    /// The bytes.
    pub bytes: Vec<u8>,
}

/// A whole recording.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Recording {
    /// The device family.
    pub model: Model,
    /// The firmware, when the header names it.
    pub firmware: Option<Firmware>,
    /// Other header lines, in order.
    pub header: Vec<(String, String)>,
    /// The chunks, in time order.
    pub chunks: Vec<Chunk>,
}

/// A malformed recording.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub struct DxlogError {
    /// The file (empty when parsed from a string).
    pub path: PathBuf,
    /// 1-based line.
    pub line: usize,
    /// What is wrong.
    pub message: String,
}

impl fmt::Display for DxlogError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}: {}", self.path.display(), self.line, self.message)
    }
}

impl Recording {
    /// An empty recording for a device.
    pub fn new(model: Model, firmware: Option<Firmware>) -> Self {
        Recording {
            model,
            firmware,
            header: Vec::new(),
            chunks: Vec::new(),
        }
    }

    /// Reads a file.
    pub fn read(path: &Path) -> Result<Self, DxlogError> {
        let text = std::fs::read_to_string(path).map_err(|e| DxlogError {
            path: path.to_path_buf(),
            line: 0,
            message: format!("cannot read: {e}"),
        })?;
        Self::parse(&text).map_err(|e| DxlogError {
            path: path.to_path_buf(),
            ..e
        })
    }

    /// Parses the text of a recording.
    pub fn parse(text: &str) -> Result<Self, DxlogError> {
        let bad = |line: usize, message: String| DxlogError {
            path: PathBuf::new(),
            line,
            message,
        };
        let mut lines = text
            .lines()
            .enumerate()
            .map(|(i, l)| (i + 1, l.trim_end_matches('\r')));
        match lines.next() {
            Some((_, "dxlog 1")) => {}
            Some((n, other)) => {
                return Err(bad(n, format!("expected \"dxlog 1\", found {other:?}")));
            }
            None => return Err(bad(1, "empty file: expected \"dxlog 1\"".into())),
        }
        let mut model = None;
        let mut firmware = None;
        let mut header = Vec::new();
        let mut body_started = false;
        let mut chunks = Vec::new();
        let mut last_at = Duration::ZERO;
        for (n, line) in lines {
            let t = line.trim();
            if t.is_empty() || t.starts_with('#') {
                continue;
            }
            if !body_started {
                if t == "---" {
                    if model.is_none() {
                        return Err(bad(n, "header has no \"model:\" line".into()));
                    }
                    body_started = true;
                    continue;
                }
                let (k, v) = t.split_once(':').ok_or_else(|| {
                    bad(
                        n,
                        format!("expected a header line \"key: value\" or \"---\", found {t:?}"),
                    )
                })?;
                let (k, v) = (k.trim(), v.trim());
                match k {
                    "model" => model = Some(v.parse::<Model>().map_err(|e| bad(n, e.to_string()))?),
                    "firmware" => {
                        firmware = Some(v.parse::<Firmware>().map_err(|e| bad(n, e.to_string()))?)
                    }
                    _ => header.push((k.to_string(), v.to_string())),
                }
                continue;
            }
            let mut parts = t.splitn(3, char::is_whitespace);
            let time = parts.next().unwrap_or("");
            let secs: f64 = time
                .parse()
                .ok()
                .filter(|s: &f64| s.is_finite() && *s >= 0.0)
                .ok_or_else(|| bad(n, format!("time {time:?} is not a number of seconds")))?;
            // A year is longer than any recording; more would overflow a
            // replay's clock.
            if secs > MAX_TIME_S {
                return Err(bad(
                    n,
                    format!("time {time:?} is more than a year ({MAX_TIME_S} s) after the start"),
                ));
            }
            let at = Duration::from_secs_f64(secs);
            if at < last_at {
                return Err(bad(
                    n,
                    format!("time {secs} goes back before the line above"),
                ));
            }
            last_at = at;
            let direction = match parts.next() {
                Some("D") => Direction::DeviceToHost,
                Some("H") => Direction::HostToDevice,
                other => {
                    return Err(bad(
                        n,
                        format!("direction must be D or H, found {:?}", other.unwrap_or("")),
                    ));
                }
            };
            let hex = parts.next().unwrap_or("");
            let bytes = parse_hex(hex).map_err(|m| bad(n, m))?;
            if bytes.is_empty() {
                return Err(bad(n, "no bytes".into()));
            }
            chunks.push(Chunk {
                at,
                direction,
                bytes,
            });
        }
        if !body_started {
            return Err(bad(
                text.lines().count().max(1),
                "no \"---\" line ends the header".into(),
            ));
        }
        let Some(model) = model else {
            return Err(bad(1, "header has no \"model:\" line".into()));
        };
        Ok(Recording {
            model,
            firmware,
            header,
            chunks,
        })
    }

    /// Writes the recording.
    pub fn write(&self, mut out: impl Write) -> io::Result<()> {
        writeln!(out, "dxlog 1")?;
        writeln!(out, "model: {}", self.model)?;
        if let Some(f) = self.firmware {
            writeln!(out, "firmware: {f}")?;
        }
        for (k, v) in &self.header {
            writeln!(out, "{k}: {v}")?;
        }
        writeln!(out, "---")?;
        for c in &self.chunks {
            write_chunk(&mut out, c)?;
        }
        Ok(())
    }

    /// The chunks the device sent.
    pub fn device_chunks(&self) -> impl Iterator<Item = &Chunk> {
        self.chunks
            .iter()
            .filter(|c| c.direction == Direction::DeviceToHost)
    }
}

/// Writes one record line (for a daemon appending as it goes).
pub fn write_chunk(mut out: impl Write, c: &Chunk) -> io::Result<()> {
    let d = match c.direction {
        Direction::DeviceToHost => 'D',
        Direction::HostToDevice => 'H',
    };
    let hex: Vec<String> = c.bytes.iter().map(|b| format!("{b:02x}")).collect();
    writeln!(out, "{:.3} {d} {}", c.at.as_secs_f64(), hex.join(" "))
}

fn parse_hex(s: &str) -> Result<Vec<u8>, String> {
    let digits: Vec<(usize, char)> = s
        .chars()
        .enumerate()
        .filter(|(_, c)| !c.is_whitespace())
        .collect();
    if let Some((i, c)) = digits.iter().find(|(_, c)| !c.is_ascii_hexdigit()) {
        return Err(format!(
            "invalid hex digit {c:?} at column {} of the bytes",
            i + 1
        ));
    }
    if !digits.len().is_multiple_of(2) {
        return Err(format!("odd number of hex digits ({})", digits.len()));
    }
    Ok(digits
        .chunks(2)
        .map(|p| (p[0].1.to_digit(16).unwrap_or(0) << 4 | p[1].1.to_digit(16).unwrap_or(0)) as u8)
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    const GOOD: &str = "dxlog 1\nmodel: x310\nfirmware: 2.5\nsource: test\n---\n# comment\n0.000 D 01 e1 07 a2 32 3a 03 fb\n0.004 H 55\n";

    #[test]
    fn parses_and_writes_back_the_same_text() {
        let r = Recording::parse(GOOD).unwrap();
        assert_eq!(r.model, Model::X310);
        assert_eq!(r.firmware, Some(Firmware::new(2, 5)));
        assert_eq!(r.chunks.len(), 2);
        assert_eq!(r.chunks[1].bytes, vec![0x55]);
        let mut out = Vec::new();
        r.write(&mut out).unwrap();
        assert_eq!(
            Recording::parse(std::str::from_utf8(&out).unwrap()).unwrap(),
            r
        );
    }

    #[test]
    fn errors_name_the_line_and_the_fault() {
        let cases = [
            ("dxlog 2\n", 1, "expected \"dxlog 1\""),
            ("dxlog 1\nmodel: x999\n---\n", 2, "unknown device model"),
            ("dxlog 1\nfirmware: 2.5\n---\n", 3, "no \"model:\""),
            (
                "dxlog 1\nmodel: a3\n---\n0.1 X 55\n",
                4,
                "direction must be D or H",
            ),
            (
                "dxlog 1\nmodel: a3\n---\n0.1 D 5z\n",
                4,
                "invalid hex digit",
            ),
            (
                "dxlog 1\nmodel: a3\n---\n0.2 D 55\n0.1 D 55\n",
                5,
                "goes back",
            ),
            ("dxlog 1\nmodel: a3\n---\nabc D 55\n", 4, "not a number"),
            ("dxlog 1\nmodel: a3\n", 2, "no \"---\""),
        ];
        for (text, line, msg) in cases {
            let e = Recording::parse(text).unwrap_err();
            assert_eq!(e.line, line, "{text:?}: {e}");
            assert!(e.message.contains(msg), "{text:?}: {e}");
        }
    }
}
