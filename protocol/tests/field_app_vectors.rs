//! Decode vectors from the field apps' own tests: real bytes that came off
//! real instruments, with the values those apps expect for them. Nothing
//! here is built by the code under test; every input is written out as it
//! stands in the app's test (Java's signed bytes turned into hex), and
//! every expected raw value was worked out by hand from the documents'
//! layouts (`firmware-notes/distox2-x310.md`, `distox-ble.md`,
//! `bric4-bric5.md`). The sources are listed in
//! `firmware-notes/field-app-vectors.md`.
//!
//! - [CS-BLE] `lz1asl/CaveSurvey` @a8c891327ed08647fa1770c2d9bcf2d3c19ad456,
//!   `src/androidTest/java/com/astoev/cave/survey/test/service/bluetooth/ledevice/DistoXBleDeviceProtocolTest.java`
//!   (last changed in 267f71a9): six DistoX-BLE shot notifications and the
//!   ack of the last one.
//! - [CS-X] same commit,
//!   `src/test/java/com/astoev/cave/survey/test/service/bluetooth/device/DistoXProtocolTest.java`:
//!   one classic DistoX measurement packet and its ack.
//! - [CS-BRIC] same commit, `.../ledevice/Bric4LeDeviceProtocolTest.java`:
//!   two BRIC4 primary records.
//! - [ST] `richsmith/sexytopo` @7e684cf6d70563d13417e4754ed19f9afc66999f,
//!   `app/src/test/java/org/hwyl/sexytopo/comms/MeasurementProtocolTest.java`:
//!   two measurement packets; `CalibrationProtocolTest.java`: a G and an M
//!   calibration packet (their first byte is a placeholder 0 there).

use std::time::Instant;

use distox_protocol::ble::bric;
use distox_protocol::ble::xble::{self, Notification};
use distox_protocol::link::{Event, Link, LinkConfig};
use distox_protocol::packet::{Calibration, Measurement, Sensor};
use distox_protocol::{DeviceModel, Reading};

/// One DistoX-BLE notification from [CS-BLE], with the raw fields read by
/// hand (distance raw, azimuth raw, inclination raw, |G|, |M|, dip raw,
/// roll high, roll low) and what CaveSurvey expects (m, °, °).
struct BleVector {
    bytes: [u8; 17],
    raw: (u32, u16, i16, u16, u16, i16, u8, u8),
    caves_survey: (f64, f64, f64),
}

const CS_BLE: [BleVector; 6] = [
    BleVector {
        // {1, 1, 25, 12, 97, -9, -39, 20, 17, -124, 8, 99, 97, 70, 71, -41, -111}
        bytes: [
            0x01, 0x01, 0x19, 0x0C, 0x61, 0xF7, 0xD9, 0x14, 0x11, 0x84, 0x08, 0x63, 0x61, 0x46,
            0x47, 0xD7, 0x91,
        ],
        raw: (3097, 0xF761, 0x14D9, 0x6308, 0x4661, -0x28B9, 0x11, 0x91),
        caves_survey: (3.097, 347.9, 29.3),
    },
    BleVector {
        // {1, 1, 62, 28, 19, -37, 29, 6, 34, -124, 45, 96, 28, 72, 6, -42, 100}
        bytes: [
            0x01, 0x01, 0x3E, 0x1C, 0x13, 0xDB, 0x1D, 0x06, 0x22, 0x84, 0x2D, 0x60, 0x1C, 0x48,
            0x06, 0xD6, 0x64,
        ],
        raw: (7230, 0xDB13, 0x061D, 0x602D, 0x481C, -0x29FA, 0x22, 0x64),
        caves_survey: (7.23, 308.1, 8.6),
    },
    BleVector {
        // {1, 1, -65, 1, -102, -47, -70, 11, 2, -124, 78, 97, 16, 61, -76, -46, 90}
        bytes: [
            0x01, 0x01, 0xBF, 0x01, 0x9A, 0xD1, 0xBA, 0x0B, 0x02, 0x84, 0x4E, 0x61, 0x10, 0x3D,
            0xB4, 0xD2, 0x5A,
        ],
        raw: (447, 0xD19A, 0x0BBA, 0x614E, 0x3D10, -0x2D4C, 0x02, 0x5A),
        caves_survey: (0.447, 294.7522, 16.49),
    },
    BleVector {
        // {1, 1, -19, 2, 119, -65, 22, -11, 6, -124, -67, 96, 50, 56, 58, -41, -32}
        bytes: [
            0x01, 0x01, 0xED, 0x02, 0x77, 0xBF, 0x16, 0xF5, 0x06, 0x84, 0xBD, 0x60, 0x32, 0x38,
            0x3A, 0xD7, 0xE0,
        ],
        raw: (749, 0xBF77, -0x0AEA, 0x60BD, 0x3832, -0x28C6, 0x06, 0xE0),
        caves_survey: (0.749, 269.24744, -15.3),
    },
    BleVector {
        // {1, 1, 93, 16, -15, 73, -67, 20, -17, -124, 109, 98, 55, 66, 101, -50, -94}
        bytes: [
            0x01, 0x01, 0x5D, 0x10, 0xF1, 0x49, 0xBD, 0x14, 0xEF, 0x84, 0x6D, 0x62, 0x37, 0x42,
            0x65, 0xCE, 0xA2,
        ],
        raw: (4189, 0x49F1, 0x14BD, 0x626D, 0x4237, -0x319B, 0xEF, 0xA2),
        caves_survey: (4.189, 103.9801, 29.163208),
    },
    BleVector {
        // {1, 1, -2, 5, 67, -19, -9, -32, 71, -124, 125, 93, 103, 69, -56, -45, 66}
        bytes: [
            0x01, 0x01, 0xFE, 0x05, 0x43, 0xED, 0xF7, 0xE0, 0x47, 0x84, 0x7D, 0x5D, 0x67, 0x45,
            0xC8, 0xD3, 0x42,
        ],
        raw: (1534, 0xED43, -0x1F09, 0x5D7D, 0x4567, -0x2C38, 0x47, 0x42),
        caves_survey: (1.534, 333.6, -43.6),
    },
];

/// CaveSurvey states some angles to one decimal (347.9 for a raw azimuth
/// that is 347.877°), so its values are compared to a twentieth of a
/// degree; the raw fields above are compared exactly.
const CAVESURVEY_ANGLE_TOLERANCE: f64 = 0.05;

#[test]
fn cavesurvey_distox_ble_frames_decode_to_their_raw_fields() {
    for v in &CS_BLE {
        let Ok(Notification::Shot {
            measurement: m,
            vector: x,
        }) = Notification::decode(&v.bytes)
        else {
            panic!("{:02X?} is a DistoX-BLE shot frame", v.bytes);
        };
        let (d, az, inc, g, mm, dip, roll_hi, roll_lo) = v.raw;
        assert_eq!(
            (m.distance_raw, m.azimuth_raw, m.inclination_raw, m.roll_raw),
            (d, az, inc, roll_hi),
            "{:02X?}",
            v.bytes
        );
        assert_eq!(
            (x.abs_g_raw, x.abs_m_raw, x.dip_raw, x.roll_low_raw),
            (g, mm, dip, roll_lo),
            "{:02X?}",
            v.bytes
        );
        // Every frame CaveSurvey holds carries seq 0 in its first packet
        // and seq 1 in its second (0x01 then 0x84): the X2's per-packet
        // sequence bit, two flips per frame (firmware-notes D23).
        assert!(!m.seq && x.seq && !x.reverse, "{:02X?}", v.bytes);
        let (cs_d, cs_az, cs_inc) = v.caves_survey;
        assert_eq!(m.distance_m(DeviceModel::XBle), cs_d);
        assert!(
            (m.azimuth_deg() - cs_az).abs() < CAVESURVEY_ANGLE_TOLERANCE,
            "azimuth {} vs CaveSurvey's {cs_az}",
            m.azimuth_deg()
        );
        assert!(
            (m.inclination_deg() - cs_inc).abs() < CAVESURVEY_ANGLE_TOLERANCE,
            "inclination {} vs CaveSurvey's {cs_inc}",
            m.inclination_deg()
        );
    }
}

#[test]
fn cavesurvey_distox_ble_frames_through_the_link_are_acked_as_cavesurvey_expects() {
    let t = Instant::now();
    let mut link = Link::new(DeviceModel::XBle, LinkConfig::for_model(DeviceModel::XBle));
    let mut shots = Vec::new();
    for v in &CS_BLE {
        link.handle_notification(t, &v.bytes);
        while let Some(e) = link.poll_event() {
            if let Event::Shot { token, shot, .. } = e {
                shots.push(shot);
                link.confirm(token).unwrap();
            }
        }
        let tx = link.poll_transmit().expect("every shot frame is acked");
        // [CS-BLE] testAck: {0x64, 0x61, 0x74, 0x61, 0x3a, 0x01, 85, 0x0d, 0x0a}
        // for the sixth frame; [XB]: the reply byte is (2nd byte & 0x80) | 0x55.
        assert_eq!(
            tx.bytes,
            [0x64, 0x61, 0x74, 0x61, 0x3A, 0x01, 0x55, 0x0D, 0x0A]
        );
        assert!(link.poll_transmit().is_none());
    }
    assert_eq!(shots.len(), 6, "no real frame is taken for a repeat");
    for (s, v) in shots.iter().zip(&CS_BLE) {
        assert_eq!(s.raw, v.bytes.to_vec());
        assert_eq!(s.distance_m(), v.caves_survey.0);
        assert!(
            matches!(
                s.reading,
                Reading::Distox {
                    vector: Some(_),
                    ..
                }
            ),
            "{s:?}"
        );
    }
    // Roll from the two halves: (0x47 << 8 | 0x42) × 360 / 65536 = 100.2063°.
    let roll = shots[5].roll_deg().unwrap();
    assert!((roll - 100.2063).abs() < 1e-3, "{roll}");
    assert_eq!(
        xble::ack_frame(CS_BLE[5].bytes[1]),
        [0x64, 0x61, 0x74, 0x61, 0x3A, 0x01, 0x55, 0x0D, 0x0A]
    );
}

#[test]
fn cavesurvey_classic_distox_packet() {
    // [CS-X] testDataPacket: {1, -5, 93, -5, 113, 51, -52, 105} is
    // 24.059 m, 160.285°, -72.845°; testAck: the ack is one byte, 85.
    let bytes = [0x01, 0xFB, 0x5D, 0xFB, 0x71, 0x33, 0xCC, 0x69];
    let m = Measurement::decode(&bytes).unwrap();
    assert_eq!(
        (m.seq, m.distance_raw, m.azimuth_raw, m.inclination_raw),
        (false, 24059, 0x71FB, -0x33CD)
    );
    for model in [DeviceModel::A3, DeviceModel::X310] {
        assert_eq!(m.distance_m(model), 24.059);
    }
    assert!((m.azimuth_deg() - 160.285).abs() < 1e-3);
    assert!((m.inclination_deg() - -72.845).abs() < 1e-3);
    assert_eq!(distox_protocol::packet::ack_byte(bytes[0]), 0x55);

    let t = Instant::now();
    let mut link = Link::new(DeviceModel::A3, LinkConfig::for_model(DeviceModel::A3));
    link.handle_bytes(t, &bytes);
    let Some(Event::Shot { token, shot, .. }) = link.poll_event() else {
        panic!("no shot")
    };
    link.confirm(token).unwrap();
    assert_eq!(shot.distance_m(), 24.059);
    assert_eq!(link.poll_transmit().unwrap().bytes, [0x55]);
}

/// A packet, its distance/azimuth/inclination raw fields, and what the app
/// expects (m, °, °).
type Packet = [u8; 8];
type RawFields = (u32, u16, i16);
type Expected = (f64, f64, f64);
/// A BRIC primary record, its stamp (year … centisecond), and its floats.
type BricRecord = [u8; 20];
type StampFields = (u16, u8, u8, u8, u8, u8, u8);
type BricValues = (f32, f32, f32);

#[test]
fn sexytopo_measurement_packets() {
    // [ST] MeasurementProtocolTest: {1, -31, 7, -94, 50, 58, 3, -5} is a
    // flat leg of 2.017 m, 71.2°, 4.5°; {1, 84, 3, 113, -87, -83, -54, -13}
    // a down leg of 0.852 m, 238.3°, -75.0° (SexyTopo's tolerance: 0.01 m,
    // 0.1°).
    let cases: [(Packet, RawFields, Expected); 2] = [
        (
            [0x01, 0xE1, 0x07, 0xA2, 0x32, 0x3A, 0x03, 0xFB],
            (2017, 0x32A2, 0x033A),
            (2.017, 71.2, 4.5),
        ),
        (
            [0x01, 0x54, 0x03, 0x71, 0xA9, 0xAD, 0xCA, 0xF3],
            (852, 0xA971, -0x3553),
            (0.852, 238.3, -75.0),
        ),
    ];
    for (bytes, (d, az, inc), (st_d, st_az, st_inc)) in cases {
        let m = Measurement::decode(&bytes).unwrap();
        assert_eq!(
            (m.distance_raw, m.azimuth_raw, m.inclination_raw),
            (d, az, inc)
        );
        for model in [DeviceModel::A3, DeviceModel::X310, DeviceModel::XBle] {
            assert_eq!(m.distance_m(model), st_d);
        }
        assert!((m.azimuth_deg() - st_az).abs() < 0.1, "{}", m.azimuth_deg());
        assert!(
            (m.inclination_deg() - st_inc).abs() < 0.1,
            "{}",
            m.inclination_deg()
        );
    }
}

#[test]
fn sexytopo_calibration_packets() {
    // [ST] CalibrationProtocolTest: the packets' first byte is a
    // placeholder 0 there; here it is the type the X2 sends ([ID2]: 0x02 G,
    // 0x03 M). SexyTopo expects G (-79, -603, 24785) and M (7978, -1607,
    // 16090) within 80 counts; the bytes read exactly as below.
    let g = [0x02, 0x9A, 0xFF, 0x56, 0xFD, 0xCC, 0x60, 0x0B];
    let m = [0x03, 0x30, 0x1F, 0xD5, 0xF9, 0xC8, 0x3E, 0x01];
    let g = Calibration::decode(&g).unwrap();
    let m = Calibration::decode(&m).unwrap();
    assert_eq!(
        (g.sensor, g.xyz, g.index),
        (Sensor::G, [-102, -682, 24780], 11)
    );
    assert_eq!(
        (m.sensor, m.xyz, m.index),
        (Sensor::M, [7984, -1579, 16072], 1)
    );
    for (got, want) in g.xyz.iter().zip([-79, -603, 24785]) {
        assert!((*got as i32 - want).abs() <= 80, "{got} vs {want}");
    }
    for (got, want) in m.xyz.iter().zip([7978, -1607, 16090]) {
        assert!((*got as i32 - want).abs() <= 80, "{got} vs {want}");
    }
}

#[test]
fn cavesurvey_bric4_primary_records() {
    // [CS-BRIC]: {-27, 7, 2, 13, 0, 29, 14, 97, -123, -21, 57, 64, -118,
    // -102, 13, 66, 46, 116, -59, 65} is 2.905 m, 35.400917°, 24.681728°;
    // the second record 2.306 m, 12.861023°, 18.430416°.
    let cases: [(BricRecord, StampFields, BricValues); 2] = [
        (
            [
                0xE5, 0x07, 0x02, 0x0D, 0x00, 0x1D, 0x0E, 0x61, 0x85, 0xEB, 0x39, 0x40, 0x8A, 0x9A,
                0x0D, 0x42, 0x2E, 0x74, 0xC5, 0x41,
            ],
            (2021, 2, 13, 0, 29, 14, 97),
            (2.905, 35.400917, 24.681728),
        ),
        (
            [
                0xE5, 0x07, 0x02, 0x0D, 0x00, 0x1D, 0x14, 0x14, 0x81, 0x95, 0x13, 0x40, 0xC0, 0xC6,
                0x4D, 0x41, 0x7E, 0x71, 0x93, 0x41,
            ],
            (2021, 2, 13, 0, 29, 20, 20),
            (2.306, 12.861023, 18.430416),
        ),
    ];
    for (bytes, (y, mo, d, h, mi, s, cs), (dist, az, inc)) in cases {
        let (t, got_d, got_az, got_inc) = bric::decode_primary(&bytes).unwrap();
        assert_eq!(
            (
                t.year,
                t.month,
                t.day,
                t.hour,
                t.minute,
                t.second,
                t.centisecond
            ),
            (y, mo, d, h, mi, s, cs)
        );
        assert!((got_d - dist).abs() < 1e-6, "{got_d}");
        assert!((got_az - az).abs() < 1e-5, "{got_az}");
        assert!((got_inc - inc).abs() < 1e-5, "{got_inc}");
    }
}
