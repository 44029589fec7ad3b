//! Recordings: the rebuilt ferenc stream decodes back to
//! the CSV, a replayed recording gives the same shots as the session it
//! recorded, and the bundled recordings hold what their notes say.

use std::path::{Path, PathBuf};
use std::time::Duration;

use distox_protocol::DeviceModel;
use distox_sim::device::DeviceConfig;
use distox_sim::dxlog::Recording;
use distox_sim::record::{Received, RecordSpec, record, replay};
use distox_sim::survey::read_scenario;

#[path = "../../tests/testdata_support/mod.rs"]
mod testdata_support;

use testdata_support::testdata;

fn recordings() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("recordings")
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
    assert_eq!(rec.model, DeviceModel::X310);
    let got = replay(&rec);
    let shots = shots_of(&got);
    let vectors = got
        .iter()
        .filter(|r| matches!(r, Received::Vector(_)))
        .count();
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
    for model in [DeviceModel::A3, DeviceModel::X310, DeviceModel::XBle] {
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
        .filter(|r| matches!(r, Received::Calibration(_)))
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
