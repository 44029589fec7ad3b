//! Recordings: the rebuilt ferenc stream decodes back to
//! the CSV, a replayed recording gives the same shots as the session it
//! recorded, and the bundled recordings hold what their notes say.

use std::path::{Path, PathBuf};
use std::time::Duration;

use distox_protocol::link::{Event, Link, LinkConfig};
use distox_protocol::{DeviceModel, Firmware};
use distox_sim::Model;
use distox_sim::device::DeviceConfig;
use distox_sim::dxlog::Recording;
use distox_sim::record::{RecordSpec, record, shot_packets};
use distox_sim::survey::read_scenario;

#[path = "../../tests/testdata_support/mod.rs"]
mod testdata_support;

use testdata_support::testdata;

fn recordings() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("recordings")
}

/// A data packet as the logger's link handed it on.
enum Received {
    Shot(distox_protocol::Shot),
    Vector,
    Calibration,
    Unknown,
}

/// Feeds what the device sent into a fresh link (the logger's side), stores
/// (confirms) everything at once, and returns what it handed on, in order.
fn replay(rec: &Recording) -> Vec<Received> {
    let t0 = std::time::Instant::now();
    let model: DeviceModel = rec.model.as_str().parse().unwrap();
    let mut link = Link::new(model, LinkConfig::default());
    if let Some(f) = rec.firmware {
        link.set_firmware(f.to_string().parse::<Firmware>().unwrap());
    }
    let mut out = Vec::new();
    for c in rec.device_chunks() {
        let now = t0 + c.at;
        link.handle_timeout(now);
        if rec.model == Model::XBle {
            link.handle_notification(now, &c.bytes);
        } else {
            link.handle_bytes(now, &c.bytes);
        }
        while let Some(e) = link.poll_event() {
            let (token, r) = match e {
                Event::Shot { token, shot, .. } => (token, Received::Shot(shot)),
                Event::Vector { token, .. } => (token, Received::Vector),
                Event::Calibration { token, .. } => (token, Received::Calibration),
                Event::UnknownData { token, .. } => (token, Received::Unknown),
                _ => continue,
            };
            let _ = link.confirm(token);
            out.push(r);
        }
        while link.poll_transmit().is_some() {}
    }
    assert!(
        !out.iter().any(|r| matches!(r, Received::Unknown)),
        "the link read every packet"
    );
    out
}

fn shots_of(r: &[Received]) -> Vec<distox_protocol::Shot> {
    r.iter()
        .filter_map(|x| match x {
            Received::Shot(s) => Some(s.clone()),
            _ => None,
        })
        .collect()
}

fn r2(x: f64) -> String {
    format!("{:.2}", x)
}

#[test]
fn bundled_ferenc_stream_decodes_back_to_the_csv() {
    let rec = Recording::read(&recordings().join("ferenc-x310.dxlog")).expect("bundled recording");
    assert_eq!(rec.model, Model::X310);
    let got = replay(&rec);
    let shots = shots_of(&got);
    let vectors = got.iter().filter(|r| matches!(r, Received::Vector)).count();
    assert_eq!(shots.len(), vectors, "an X310 sends a vector per shot");
    // The figures in the recording's note.
    assert_eq!(shots.len(), 9494);
    let main = testdata("pmls-ferenc/main.csv");
    let want = read_scenario(&main).unwrap();
    assert_eq!(want.len(), shots.len());
    let splays = want.iter().filter(|s| s.to.is_none()).count();
    assert_eq!(splays, 9381);
    for (i, (s, w)) in shots.iter().zip(&want).enumerate() {
        assert_eq!(
            format!("{:.3}", s.distance_m()),
            format!("{:.3}", w.distance_m),
            "row {}",
            i + 1
        );
        let az = r2(s.azimuth_deg());
        let az = if az == "360.00" {
            "0.00".to_string()
        } else {
            az
        };
        let want_az = if r2(w.azimuth_deg) == "360.00" {
            "0.00".into()
        } else {
            r2(w.azimuth_deg)
        };
        assert_eq!(az, want_az, "row {} azimuth", i + 1);
        assert_eq!(
            r2(s.inclination_deg()),
            r2(w.inclination_deg),
            "row {} inclination",
            i + 1
        );
    }
}

#[test]
fn replayed_recording_gives_the_same_shots_as_the_session() {
    let survey_rows: Vec<_> = (0..30)
        .map(|i| {
            distox_sim::scenario::ScenarioShot::splay(
                "1",
                1.0 + i as f64 * 0.5,
                i as f64 * 11.0,
                -40.0 + i as f64,
            )
        })
        .collect();
    for model in [Model::A3, Model::X310, Model::XBle] {
        let spec = RecordSpec {
            config: DeviceConfig::new(model),
            shots: survey_rows.clone(),
            calibration: vec![],
            interval: Duration::from_millis(1500),
            header: vec![("source".into(), "test".into())],
        };
        let rec = record(&spec);
        let mut text = Vec::new();
        rec.write(&mut text).unwrap();
        let back = Recording::parse(std::str::from_utf8(&text).unwrap()).unwrap();
        assert_eq!(back, rec, "{model}: the text form holds the whole session");
        let shots = shots_of(&replay(&back));
        assert_eq!(shots.len(), survey_rows.len(), "{model}");
        // The device's own cut of the recording agrees with the link's.
        let raws: Vec<Vec<u8>> = shots.iter().map(|s| s.raw.clone()).collect();
        assert_eq!(shot_packets(&back), raws, "{model}");
        for (s, w) in shots.iter().zip(&survey_rows) {
            assert_eq!(s.distance_m(), (w.distance_m * 1000.0).round() / 1000.0);
            assert!((s.azimuth_deg() - w.azimuth_deg).abs() < 0.006);
        }
    }
}

#[test]
fn bundled_calibration_session_holds_56_readings() {
    let rec =
        Recording::read(&recordings().join("calibration-x310.dxlog")).expect("bundled recording");
    let got = replay(&rec);
    let cal = got
        .iter()
        .filter(|r| matches!(r, Received::Calibration))
        .count();
    assert_eq!(cal, 112, "56 readings, each a G and an M packet");
}

#[test]
fn bundled_synthetic_scan_session_matches_its_cave() {
    let rec = Recording::read(&recordings().join("synthetic-scan-x310.dxlog"))
        .expect("bundled recording");
    let shots = shots_of(&replay(&rec));
    let cave = distox_sim::synthetic::CaveSpec {
        seed: 7,
        stations: 3,
        side_stations: 0,
        splays_per_station: 200,
        ..Default::default()
    }
    .generate()
    .unwrap();
    assert_eq!(shots.len(), cave.shots.len());
    for (s, w) in shots.iter().zip(&cave.shots) {
        assert_eq!(s.distance_m(), (w.distance_m * 1000.0).round() / 1000.0);
        let d = (s.azimuth_deg() - w.azimuth_deg).rem_euclid(360.0);
        assert!(d.min(360.0 - d) < 0.006);
    }
}
