//! The station log's calibration packets read back as sessions: G and M
//! rows paired, a new session after a 10-minute pause or at another
//! device, a packet without its partner counted and left out.

use distox_protocol::DeviceModel;
use distox_protocol::link::DedupeState;
use distox_protocol::packet::{Calibration, Sensor};
use hedgehog::calibration::sessions;
use hedgehog::store::Store;

fn packet(sensor: Sensor, v: i16, index: u8) -> Calibration {
    Calibration {
        seq: false,
        sensor,
        xyz: [v, v + 1, v + 2],
        index,
    }
}

#[test]
fn packets_pair_into_readings_and_pauses_cut_sessions() {
    let dir = std::env::temp_dir().join(format!("hedgehog-cal-sessions-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let mut s = Store::open(&dir.join("log.sqlite")).unwrap();
    let x310 = s.device_or_new(DeviceModel::X310, "/dev/rfcomm0").unwrap();
    let a3 = s.device_or_new(DeviceModel::A3, "/dev/rfcomm1").unwrap();
    let d = DedupeState::default();
    let mut put = |dev, at: &str, p: &[Calibration]| {
        s.store_calibration(dev, p, &[0u8; 8], at, &d, &[]).unwrap();
    };
    // Session 1: two readings a few seconds apart, G and M each its own row.
    put(
        x310,
        "2026-12-24T10:00:00.000Z",
        &[packet(Sensor::G, 10, 1)],
    );
    put(
        x310,
        "2026-12-24T10:00:00.100Z",
        &[packet(Sensor::M, 20, 1)],
    );
    put(
        x310,
        "2026-12-24T10:00:05.000Z",
        &[packet(Sensor::G, 30, 2)],
    );
    put(
        x310,
        "2026-12-24T10:00:05.100Z",
        &[packet(Sensor::M, 40, 2)],
    );
    // Session 2, after a pause of more than ten minutes: a G left alone,
    // then a DistoX-BLE-like pair stored at once.
    put(
        x310,
        "2026-12-24T10:11:00.000Z",
        &[packet(Sensor::G, 50, 3)],
    );
    put(
        x310,
        "2026-12-24T10:11:02.000Z",
        &[packet(Sensor::G, 60, 4), packet(Sensor::M, 70, 4)],
    );
    // Session 3: another device, at once.
    put(a3, "2026-12-24T10:11:03.000Z", &[packet(Sensor::G, 80, 0)]);
    put(a3, "2026-12-24T10:11:03.100Z", &[packet(Sensor::M, 90, 0)]);

    let all = sessions(&s).unwrap();
    assert_eq!(all.len(), 3, "{all:#?}");
    assert_eq!(all[0].number, 1);
    assert_eq!(all[0].readings.len(), 2);
    assert_eq!(all[0].readings[1].g, [30, 31, 32]);
    assert_eq!(all[0].readings[1].m, [40, 41, 42]);
    assert_eq!(all[0].shot_numbers, vec![1, 2]);
    assert_eq!(all[0].unpaired, 0);
    assert_eq!(all[0].first_at, "2026-12-24T10:00:00.000Z");
    assert_eq!(all[0].last_at, "2026-12-24T10:00:05.100Z");
    assert_eq!(all[1].readings.len(), 1);
    assert_eq!(all[1].readings[0].g, [60, 61, 62]);
    assert_eq!(all[1].unpaired, 1, "the lone G");
    assert_eq!(all[2].device, Some(a3.0));
    assert_eq!(all[2].readings[0].m, [90, 91, 92]);
    let _ = std::fs::remove_dir_all(&dir);
}
