//! `hedgehog decode`: packets as hex text in, one JSON object per packet out.
//!
//! Reads one packet per line (spaces optional, `#` starts a comment line),
//! decodes it with the `distox-protocol` codecs for the chosen device model
//! and writes the raw fields with their converted values. A line that is not
//! a valid packet gives a JSON error object naming the line and the reason.
//! This module only formats; all protocol knowledge is in the protocol
//! crate.

use std::io::{BufRead, Write};

use distox_protocol::DeviceModel;
use distox_protocol::ble::{sap5, sap6, xble};
use distox_protocol::packet::{Calibration, Measurement, MemoryReply, Packet, Sensor, Vector};
use serde_json::{Map, Value, json};

/// Why a line could not be read as a packet.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum LineError {
    /// A character that is not a hex digit.
    #[error("invalid hex digit {ch:?} at column {column}")]
    BadHex {
        /// The character.
        ch: char,
        /// 1-based column.
        column: usize,
    },
    /// An odd number of hex digits.
    #[error("odd number of hex digits ({0})")]
    OddLength(usize),
    /// The bytes are not a packet.
    #[error("{0}")]
    Packet(String),
    /// The model is not one `decode` reads.
    #[error("model {0} is not read by `hedgehog decode` (use a3, x310, xble, sap5 or sap6)")]
    Model(DeviceModel),
}

/// Parses hex digits, ignoring spaces, tabs, `:` and `,` between bytes.
pub fn parse_hex(line: &str) -> Result<Vec<u8>, LineError> {
    let mut digits = Vec::new();
    for (i, ch) in line.chars().enumerate() {
        if ch.is_whitespace() || ch == ':' || ch == ',' {
            continue;
        }
        let d = ch
            .to_digit(16)
            .ok_or(LineError::BadHex { ch, column: i + 1 })?;
        digits.push(d as u8);
    }
    if digits.len() % 2 != 0 {
        return Err(LineError::OddLength(digits.len()));
    }
    Ok(digits.chunks(2).map(|p| p[0] << 4 | p[1]).collect())
}

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

fn measurement_fields(
    m: &Measurement,
    model: DeviceModel,
    roll_low: Option<u8>,
    out: &mut Map<String, Value>,
) {
    out.insert("seq".into(), json!(m.seq));
    out.insert("distance_raw".into(), json!(m.distance_raw));
    out.insert("azimuth_raw".into(), json!(m.azimuth_raw));
    out.insert("inclination_raw".into(), json!(m.inclination_raw));
    out.insert("roll_raw".into(), json!(m.roll_raw));
    out.insert("distance_m".into(), json!(m.distance_m(model)));
    out.insert("azimuth_deg".into(), json!(m.azimuth_deg()));
    out.insert("inclination_deg".into(), json!(m.inclination_deg()));
    out.insert(
        "roll_deg".into(),
        json!(model.roll_deg(m.roll_raw, roll_low)),
    );
    out.insert("suspect".into(), json!(m.inclination_out_of_range()));
}

fn vector_fields(v: &Vector, out: &mut Map<String, Value>) {
    out.insert("vector_seq".into(), json!(v.seq));
    out.insert("abs_g_raw".into(), json!(v.abs_g_raw));
    out.insert("abs_m_raw".into(), json!(v.abs_m_raw));
    out.insert("dip_raw".into(), json!(v.dip_raw));
    out.insert("roll_low_raw".into(), json!(v.roll_low_raw));
    out.insert("abs_g".into(), json!(v.abs_g_raw));
    out.insert("abs_m".into(), json!(v.abs_m_raw));
    out.insert("dip_deg".into(), json!(v.dip_deg()));
    out.insert("reverse".into(), json!(v.reverse));
}

fn calibration_fields(c: &Calibration, prefix: &str, out: &mut Map<String, Value>) {
    let s = match c.sensor {
        Sensor::G => "g",
        Sensor::M => "m",
    };
    let p = if prefix.is_empty() {
        String::new()
    } else {
        format!("{prefix}_")
    };
    out.insert(format!("{p}sensor"), json!(s.to_uppercase()));
    out.insert(format!("{p}seq"), json!(c.seq));
    for (axis, v) in ["x", "y", "z"].iter().zip(c.xyz) {
        out.insert(format!("{p}{s}{axis}"), json!(v));
    }
    out.insert(format!("{p}index"), json!(c.index));
}

fn reply_fields(r: &MemoryReply, out: &mut Map<String, Value>) {
    out.insert("address".into(), json!(format!("0x{:04x}", r.address)));
    out.insert("data".into(), json!(hex(&r.data)));
}

/// Decodes one packet for `model` into a JSON object (without the line).
pub fn decode_packet(model: DeviceModel, bytes: &[u8]) -> Result<Map<String, Value>, LineError> {
    let mut out = Map::new();
    out.insert("model".into(), json!(model.as_str()));
    out.insert("raw".into(), json!(hex(bytes)));
    let perr = |e: &dyn std::fmt::Display| LineError::Packet(e.to_string());
    match model {
        DeviceModel::A3 | DeviceModel::X310 | DeviceModel::Sap5 => {
            let fixed;
            let sap5 = <[u8; 8]>::try_from(bytes)
                .ok()
                .filter(|_| model == DeviceModel::Sap5);
            let bytes = if let Some(b) = sap5 {
                let (f, changed) = sap5::correct_bit16(b);
                out.insert("sap5_bit16_corrected".into(), json!(changed));
                fixed = f;
                &fixed[..]
            } else {
                bytes
            };
            match Packet::decode(bytes).map_err(|e| perr(&e))? {
                Packet::Measurement(m) => {
                    out.insert("type".into(), json!("measurement"));
                    measurement_fields(&m, model, None, &mut out);
                }
                Packet::Vector(v) => {
                    out.insert("type".into(), json!("vector"));
                    vector_fields(&v, &mut out);
                    out.insert("seq".into(), json!(v.seq));
                }
                Packet::Calibration(c) => {
                    out.insert("type".into(), json!("calibration"));
                    calibration_fields(&c, "", &mut out);
                }
                Packet::MemoryReply(r) => {
                    out.insert("type".into(), json!("memory_reply"));
                    reply_fields(&r, &mut out);
                }
            }
        }
        DeviceModel::XBle => match xble::Notification::decode(bytes).map_err(|e| perr(&e))? {
            xble::Notification::Shot {
                measurement,
                vector,
            } => {
                out.insert("type".into(), json!("shot"));
                measurement_fields(&measurement, model, Some(vector.roll_low_raw), &mut out);
                vector_fields(&vector, &mut out);
            }
            xble::Notification::Calibration { g, m } => {
                out.insert("type".into(), json!("calibration"));
                calibration_fields(&g, "g", &mut out);
                calibration_fields(&m, "m", &mut out);
            }
            xble::Notification::MemoryReply(r) => {
                out.insert("type".into(), json!("memory_reply"));
                reply_fields(&r, &mut out);
            }
            xble::Notification::BlockReply { address, data } => {
                out.insert("type".into(), json!("block_reply"));
                out.insert("address".into(), json!(format!("0x{address:04x}")));
                out.insert("data".into(), json!(hex(&data)));
            }
        },
        DeviceModel::Sap6 => {
            let r = sap6::Record::decode(bytes).map_err(|e| perr(&e))?;
            out.insert("type".into(), json!("shot"));
            out.insert("seq".into(), json!(r.seq));
            out.insert("distance_m".into(), json!(r.distance_m as f64));
            out.insert("azimuth_deg".into(), json!(r.azimuth_deg as f64));
            out.insert("inclination_deg".into(), json!(r.inclination_deg as f64));
            out.insert("roll_deg".into(), json!(r.roll_deg as f64));
            out.insert(
                "suspect".into(),
                json!(r.inclination_deg.is_nan() || r.inclination_deg.abs() > 90.0),
            );
        }
        other => return Err(LineError::Model(other)),
    }
    Ok(out)
}

/// Counts of what [`run`] wrote.
#[derive(Debug, Default, Clone, Copy, PartialEq, Eq)]
pub struct Summary {
    /// Packets decoded.
    pub decoded: usize,
    /// Lines that failed.
    pub failed: usize,
}

/// Reads `input` line by line and writes one JSON object per packet line.
pub fn run(
    model: DeviceModel,
    input: impl BufRead,
    mut output: impl Write,
) -> std::io::Result<Summary> {
    let mut summary = Summary::default();
    // Lines as bytes: text that is not UTF-8 is one bad line; a read error
    // (a directory, a device that failed) ends the run with that error
    // instead of repeating it as a bad line forever.
    for (i, line) in input.split(b'\n').enumerate() {
        let line_no = i + 1;
        let line = match String::from_utf8(line?) {
            Ok(l) => l,
            Err(e) => {
                let obj = json!({"line": line_no, "error": format!("unreadable line: {e}")});
                writeln!(output, "{obj}")?;
                summary.failed += 1;
                continue;
            }
        };
        let text = line.trim();
        if text.is_empty() || text.starts_with('#') {
            continue;
        }
        let result = parse_hex(text).and_then(|b| decode_packet(model, &b));
        match result {
            Ok(mut obj) => {
                let mut with_line = Map::new();
                with_line.insert("line".into(), json!(line_no));
                with_line.append(&mut obj);
                writeln!(output, "{}", Value::Object(with_line))?;
                summary.decoded += 1;
            }
            Err(e) => {
                let obj = json!({"line": line_no, "input": text, "error": e.to_string()});
                writeln!(output, "{obj}")?;
                summary.failed += 1;
            }
        }
    }
    Ok(summary)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hex_accepts_spaces_and_rejects_junk() {
        assert_eq!(parse_hex("01 e1 07").unwrap(), vec![1, 0xe1, 7]);
        assert_eq!(parse_hex("01e107").unwrap(), vec![1, 0xe1, 7]);
        assert_eq!(
            parse_hex("01 zz"),
            Err(LineError::BadHex { ch: 'z', column: 4 })
        );
        assert_eq!(parse_hex("012"), Err(LineError::OddLength(3)));
    }
}
