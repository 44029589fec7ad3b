//! The connect sequence of every device family (`distox_protocol::connect`),
//! carried out by the real link (or the BRIC decoder) against the simulated
//! devices, which are built from the command tables in `firmware-notes/`
//! (`sim/src/wire`), not from the logger's codecs.
//!
//! For each family a golden test records every byte the host writes from
//! connect to the first acknowledged (or, with no ack, stored) shot, and
//! every byte the device sends back, and compares both with literal bytes
//! written out here from the documents (each line cites its source; tags
//! as in `firmware-notes/README.md`). Nothing expected is built with the
//! code under test. Every host write is also checked against the family's
//! "Host writes" table in `firmware-notes/`. Then one test per discrepancy
//! of issue 14: each failed on the code before the fix.
//!
//! Over the simulator's stream a BLE write is one message: a command
//! write as it is, a subscription `00 'S' uuid`, a characteristic write
//! `00 'W' uuid value`, an MTU request `00 'M' lo hi` (Hedgehog's own
//! framing [HH], `protocol/src/ble/gatt.rs`); [`sub`], [`char_write`] and
//! [`MTU_247`] spell those out.

mod connect_support;

use connect_support::*;

use distox_protocol::ble::bric::{self};
use distox_protocol::command::Command;
use distox_protocol::connect::{ConnectContext, connect_steps};
use distox_protocol::{DeviceModel, Firmware};
use distox_sim::bric::BricDevice;

// The shot every golden test takes: 2.5 m at 123°, -4.5°, roll 0.
// Distance 2500 mm = 0x09C4 [AI]/[ID2] (below 100 m: millimetres).
// Azimuth 123° × 65536 / 360 = 22391.5 → 0x5777 [AI] (full circle 2^16).
// Inclination -4.5° × 65536 / 360 = -819.2 → -819 = 0xFCCD [AI] (int16).
// Roll 0. Dip -62° → -11287 = 0xD3E9; |G| 16384 = 0x4000, |M| 14500 =
// 0x38A4 (the simulator's fixed field; [ID2] vector layout).

#[test]
fn golden_a3_connect_to_first_acked_shot() {
    let t = distox_connect(DeviceModel::A3);
    assert_eq!(
        t.host,
        vec![
            vec![0x38, 0x00, 0xE0], // [AI] read 0xE000, firmware
            vec![0x38, 0x00, 0x80], // [AI] read 0x8000, mode byte
            vec![0x38, 0x08, 0x80], // [AI] read 0x8008, serial number
            vec![0x55],             // [AI] ack, seq 0
        ]
    );
    assert_eq!(
        t.device,
        vec![
            // [AI] read reply 38 lo hi d0..d3 00: firmware 1.4, 0, 0.
            vec![0x38, 0x00, 0xE0, 0x01, 0x04, 0x00, 0x00, 0x00],
            // Mode byte: Bluetooth (bit 1) and compass (bit 2) on [AI].
            vec![0x38, 0x00, 0x80, 0x06, 0x00, 0x00, 0x00, 0x00],
            // Serial 2017 = 0x07E1, low byte first [AI].
            vec![0x38, 0x08, 0x80, 0xE1, 0x07, 0x00, 0x00, 0x00],
            // [AI] measurement, seq 0: type 1, distance, azimuth,
            // inclination, roll byte.
            vec![0x01, 0xC4, 0x09, 0x77, 0x57, 0xCD, 0xFC, 0x00],
        ]
    );
    assert_eq!(t.link.firmware(), Some(Firmware::new(1, 4)));
    check_against_notes("distox-a3.md", &t.host);
}

#[test]
fn golden_x310_connect_to_first_acked_shot() {
    let t = distox_connect(DeviceModel::X310);
    assert_eq!(
        t.host,
        vec![
            vec![0x38, 0x00, 0xE0], // [ID2] read 0xE000, firmware
            vec![0x38, 0x44, 0xC0], // [TD] status word of fw 2.4+ (D8)
            vec![0x38, 0x08, 0x80], // [ID2] read 0x8008, serial number
            vec![0x55],             // [ID2] ack of the measurement, seq 0
            vec![0xD5],             // [ID2] ack of the vector, seq 1
        ]
    );
    assert_eq!(
        t.device,
        vec![
            // [ID2] firmware 2.5 (major, minor, 0, 0).
            vec![0x38, 0x00, 0xE0, 0x02, 0x05, 0x00, 0x00, 0x00],
            // Status word 0x0200: Bluetooth on (bit 9) [TD].
            vec![0x38, 0x44, 0xC0, 0x00, 0x02, 0x00, 0x00, 0x00],
            vec![0x38, 0x08, 0x80, 0xE1, 0x07, 0x00, 0x00, 0x00],
            // [ID2] measurement, seq 0, byte 7 the roll's high byte.
            vec![0x01, 0xC4, 0x09, 0x77, 0x57, 0xCD, 0xFC, 0x00],
            // [ID2] vector after the ack, seq 1 (0x80 | 0x04): |G|, |M|,
            // dip, roll low byte.
            vec![0x84, 0x00, 0x40, 0xA4, 0x38, 0xE9, 0xD3, 0x00],
        ]
    );
    check_against_notes("distox2-x310.md", &t.host);
}

#[test]
fn golden_distox_ble_connect_to_first_acked_shot() {
    let t = distox_connect(DeviceModel::XBle);
    // [XB]: host writes are framed "data:" LEN payload CR LF.
    assert_eq!(
        t.host,
        vec![
            sub("6e400003-b5a3-f393-e0a9-e50e24dcca9e"), // [XB] read (notify) characteristic
            MTU_247.to_vec(),                            // [HH] distox-ble.md MTU
            // [XB] read memory 3D lo hi N: 0xE000, 4 bytes (firmware).
            vec![
                0x64, 0x61, 0x74, 0x61, 0x3A, 0x04, 0x3D, 0x00, 0xE0, 0x04, 0x0D, 0x0A
            ],
            // 0xE004, hardware [XB] memory map.
            vec![
                0x64, 0x61, 0x74, 0x61, 0x3A, 0x04, 0x3D, 0x04, 0xE0, 0x04, 0x0D, 0x0A
            ],
            // 0xC044, status word [TD] (D8).
            vec![
                0x64, 0x61, 0x74, 0x61, 0x3A, 0x04, 0x3D, 0x44, 0xC0, 0x04, 0x0D, 0x0A
            ],
            // [XB] reply: (2nd byte of the notification & 0x80) | 0x55.
            vec![0x64, 0x61, 0x74, 0x61, 0x3A, 0x01, 0x55, 0x0D, 0x0A],
        ]
    );
    assert_eq!(
        t.device,
        vec![
            // [XB] read reply 3D lo hi data: firmware 2.7.0 (D6).
            vec![0x3D, 0x00, 0xE0, 0x02, 0x07, 0x00, 0x00],
            // Hardware 23 = 0x17 (2.3, major·10 + minor) [ID2].
            vec![0x3D, 0x04, 0xE0, 0x17, 0x00, 0x00, 0x00],
            // Status word 0x0200 [TD].
            vec![0x3D, 0x44, 0xC0, 0x00, 0x02, 0x00, 0x00],
            // [XB] shot notification: 0x01, the X2 measurement (seq 0),
            // the X2 vector (seq 1: per-packet bit, as in CaveSurvey's real
            // frames, D23).
            vec![
                0x01, 0x01, 0xC4, 0x09, 0x77, 0x57, 0xCD, 0xFC, 0x00, 0x84, 0x00, 0x40, 0xA4, 0x38,
                0xE9, 0xD3, 0x00,
            ],
        ]
    );
    assert_eq!(
        t.link.firmware().map(|f| (f.major, f.minor, f.patch)),
        Some((2, 7, 0))
    );
    check_against_notes("distox-ble.md", &t.host);
}

#[test]
fn golden_sap5_connect_to_first_stored_shot() {
    let (writes, device, _) = sap5_connect();
    // [S5] gatt_db.c: the device notifies on ...0002 ("TX").
    assert_eq!(writes, vec![sub("6e400002-b5a3-f393-e0a9-e50e24dcca9e")]);
    // [S5] make_bt_packet: 40 000 mm > 32 767 sets the long flag (byte 0
    // bit 6, D16) and bytes 1-2 hold 40 000 & 0xFFFF = 0x9C40; angles
    // deg × 32768 / 180 truncated: 123° → 22391 = 0x5777, -4.5° → -819 =
    // 0xFCCD; byte 7 is 0.
    assert_eq!(
        device,
        vec![vec![0x41, 0x40, 0x9C, 0x77, 0x57, 0xCD, 0xFC, 0x00]]
    );
    check_against_notes("sap5.md", &writes);
}

#[test]
fn golden_sap6_connect_to_first_acked_shot() {
    let (writes, device, dev) = sap6_connect(Command::TriggerMeasurement);
    assert_eq!(dev.acknowledged().len(), 1, "writes {writes:02x?}");
    assert_eq!(
        writes,
        vec![
            sub("137c4435-8a64-4bcb-93f1-3792c6bdc968"), // [CB] leg characteristic
            vec![0x38],                                  // [CB] take a reading
            vec![0x55],                                  // [CB] ack: 0x55 + seq 0
        ]
    );
    // [CB] `<Bffff`: seq 0, azimuth 123.0 (0x42F60000), inclination -4.5
    // (0xC0900000), roll 0.0, distance 3.25 m (0x40500000), little endian.
    assert_eq!(
        device,
        vec![vec![
            0x00, 0x00, 0x00, 0xF6, 0x42, 0x00, 0x00, 0x90, 0xC0, 0x00, 0x00, 0x00, 0x00, 0x00,
            0x00, 0x50, 0x40,
        ]]
    );
    check_against_notes("sap6-discox.md", &writes);
}

#[test]
fn golden_bric_connect_to_first_stored_shot() {
    let mut dev = BricDevice::new([shot(1.5)]);
    let mut host = BricHost::new(None);
    host.connect(
        &mut dev,
        connect_steps(DeviceModel::Bric, ConnectContext::default()),
    );
    dev.take_shot();
    host.pump(&mut dev);
    // [BR]: sending starts once Primary is subscribed; [TD] BricComm
    // subscribes it last (D20).
    assert_eq!(host.writes, vec![sub(METADATA), sub(ERRORS), sub(PRIMARY)]);
    // The first measurement, index 1, stamped 2026-12-13 00:00:01.00 (the
    // simulator's clock). Tag 1/2/3 names the characteristic [HH].
    assert_eq!(
        host.received,
        vec![
            // [BR] Primary: year 2026 = 0x07EA, month, day, h, m, s, cs;
            // distance 1.5 (0x3FC00000), azimuth 123.0 (0x42F60000),
            // inclination -4.5 (0xC0900000), float32 little endian.
            vec![
                1, 0xEA, 0x07, 12, 13, 0, 0, 1, 0, 0x00, 0x00, 0xC0, 0x3F, 0x00, 0x00, 0xF6, 0x42,
                0x00, 0x00, 0x90, 0xC0,
            ],
            // [BR] Metadata: index 1 (u32), dip 62.0 (0x42780000), roll 0.0,
            // temperature 9.5 (0x41180000), 8 samples (u16), type 0.
            vec![
                2, 0x01, 0x00, 0x00, 0x00, 0x00, 0x00, 0x78, 0x42, 0x00, 0x00, 0x00, 0x00, 0x00,
                0x00, 0x18, 0x41, 0x08, 0x00, 0x00,
            ],
            // [BR] Errors: two (code 0 = no error, 0.0, 0.0).
            [vec![3], vec![0; 18]].concat(),
        ]
    );
    assert_eq!(host.shots.len(), 1);
    assert_eq!(
        host.shots[0].raw,
        [
            &host.received[0][1..],
            &host.received[1][1..],
            &host.received[2][1..]
        ]
        .concat()
    );
    check_against_notes("bric4-bric5.md", &host.writes);

    // With shots already stored, Last Time goes before Primary.
    let stored = bric::BricTime {
        year: 2026,
        month: 12,
        day: 13,
        hour: 0,
        minute: 0,
        second: 4,
        centisecond: 0,
    };
    let steps = connect_steps(
        DeviceModel::Bric,
        ConnectContext {
            bric_last_stored: Some(stored),
        },
    );
    let mut dev = BricDevice::new([shot(1.5)]);
    let mut host = BricHost::new(None);
    host.connect(&mut dev, steps);
    assert_eq!(
        host.writes,
        vec![
            sub(METADATA),
            sub(ERRORS),
            // [BR] Last Time: the Primary record's 8-byte stamp
            // (2026-12-13 00:00:04.00), the rest of the 20 bytes unused.
            char_write(
                LAST_TIME,
                &[
                    0xEA, 0x07, 12, 13, 0, 0, 4, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0
                ]
            ),
            sub(PRIMARY),
        ]
    );
    check_against_notes("bric4-bric5.md", &host.writes);
}
