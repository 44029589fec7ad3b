//! `hedgehog decode` run as a user runs it: hex on stdin, JSON lines out.

use std::io::Write;
use std::process::{Command, Stdio};

use serde_json::Value;

fn decode(model: &str, input: &str) -> (Vec<Value>, i32, String) {
    let mut child = Command::new(env!("CARGO_BIN_EXE_hedgehog"))
        .args(["decode", "--model", model])
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("run hedgehog");
    child
        .stdin
        .take()
        .unwrap()
        .write_all(input.as_bytes())
        .unwrap();
    let out = child.wait_with_output().unwrap();
    let lines = String::from_utf8(out.stdout)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).expect("each line is JSON"))
        .collect();
    (
        lines,
        out.status.code().unwrap(),
        String::from_utf8(out.stderr).unwrap(),
    )
}

fn round(v: &Value, places: i32) -> f64 {
    let f = 10f64.powi(places);
    (v.as_f64().unwrap() * f).round() / f
}

#[test]
fn real_vectors_from_other_projects_decode_exactly() {
    let (out, code, _) = decode("x310", "01 e1 07 a2 32 3a 03 fb\n01540371a9adcaf3\n");
    assert_eq!(code, 0);
    assert_eq!(out[0]["distance_m"], 2.017);
    assert_eq!(round(&out[0]["azimuth_deg"], 2), 71.20);
    assert_eq!(round(&out[0]["inclination_deg"], 2), 4.54);
    assert_eq!(out[0]["type"], "measurement");
    assert_eq!(out[1]["distance_m"], 0.852);
    assert_eq!(round(&out[1]["azimuth_deg"], 2), 238.28);
    assert_eq!(round(&out[1]["inclination_deg"], 2), -74.99);
}

#[test]
fn x310_distances_above_100_m_use_centimetres() {
    // 99999, 100001, 110000 raw (bit 16 in byte 0, bit 6).
    let input = "41 9f 86 00 00 00 00 00\n41 a1 86 00 00 00 00 00\n41 b0 ad 00 00 00 00 00\n";
    let (out, code, _) = decode("x310", input);
    assert_eq!(code, 0);
    let d: Vec<f64> = out
        .iter()
        .map(|o| o["distance_m"].as_f64().unwrap())
        .collect();
    assert_eq!(d, vec![99.999, 100.010, 200.0]);
    let (a3, _, _) = decode("a3", input);
    assert_eq!(a3[2]["distance_m"], 110.0, "the A3 has no centimetre rule");
}

#[test]
fn calibration_body_decodes_signed() {
    let (out, code, _) = decode("x310", "02 9a ff 56 fd cc 60 01\n");
    assert_eq!(code, 0);
    assert_eq!(
        (
            out[0]["gx"].clone(),
            out[0]["gy"].clone(),
            out[0]["gz"].clone()
        ),
        (Value::from(-102), Value::from(-682), Value::from(24780))
    );
}

#[test]
fn vector_and_xble_shot_report_reverse_and_dip() {
    let (out, _, _) = decode("x310", "c4 e8 03 d0 07 48 f4 09\n");
    assert_eq!(out[0]["type"], "vector");
    assert_eq!(out[0]["reverse"], true);
    assert_eq!(out[0]["abs_g"], 1000);
    assert!(out[0]["dip_deg"].as_f64().unwrap() < 0.0);
    let (out, code, _) = decode(
        "xble",
        "01 01 e1 07 a2 32 3a 03 fb 84 e8 03 d0 07 48 f4 09\n",
    );
    assert_eq!(code, 0);
    assert_eq!(out[0]["type"], "shot");
    assert_eq!(out[0]["distance_m"], 2.017);
    assert_eq!(out[0]["reverse"], false);
}

#[test]
fn bad_lines_are_named_and_fail_the_run() {
    let (out, code, stderr) = decode(
        "x310",
        "# a comment\n01 e1 07 a2 32 3a 03 fb\n01 e1\nzz\n45 00 00 00 00 00 00 00\n",
    );
    assert_eq!(code, 1);
    assert!(stderr.contains("3 of 4"), "{stderr}");
    assert_eq!(out.len(), 4);
    assert_eq!(out[1]["line"], 3);
    assert!(
        out[1]["error"]
            .as_str()
            .unwrap()
            .contains("2 bytes, expected 8")
    );
    assert_eq!(out[2]["line"], 4);
    assert!(
        out[2]["error"]
            .as_str()
            .unwrap()
            .contains("invalid hex digit")
    );
    assert_eq!(out[3]["line"], 5);
    assert!(
        out[3]["error"]
            .as_str()
            .unwrap()
            .contains("unknown packet type 0x45")
    );
}

#[test]
fn suspect_inclination_is_decoded_and_flagged() {
    let (out, code, _) = decode("x310", "01 10 00 00 00 00 50 00\n");
    assert_eq!(code, 0);
    assert_eq!(out[0]["suspect"], true);
    assert!(out[0]["inclination_deg"].as_f64().unwrap() > 90.0);
}

#[test]
fn unknown_model_is_a_clear_error() {
    let (_, code, stderr) = decode("x999", "");
    assert_eq!(code, 2);
    assert!(stderr.contains("unknown device model"), "{stderr}");
}

#[test]
fn a_sap5_shot_has_no_roll_and_an_a3_shot_has_its_roll() {
    // One measurement: 2.017 m, az 71.20°, inc +4.54°, byte 7 0x00 (the
    // SAP5 sends no roll) / 0x40 (the A3's roll byte, 90°).
    let (out, code, err) = decode("sap5", "01 e1 07 a2 32 3a 03 00\n");
    assert_eq!(code, 0, "{err}");
    assert_eq!(out[0]["distance_m"], 2.017);
    assert!(out[0]["roll_deg"].is_null(), "{}", out[0]);
    let (out, code, err) = decode("a3", "01 e1 07 a2 32 3a 03 40\n");
    assert_eq!(code, 0, "{err}");
    assert_eq!(out[0]["roll_deg"], 90.0);
}
