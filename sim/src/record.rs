//! Recordings from the device's side: makes them, and reads back the data
//! packets a recording holds.
//!
//! [`record`] plays a scenario on the simulated device against an ideal
//! host that acknowledges every data packet at once, as the documents say
//! a host must (`(b0 & 0x80) | 0x55` \[AI\] \[ID2\]; on a DistoX-BLE
//! `data:` 01 `(byte 1 & 0x80) | 0x55` CR LF \[XB\]), over a fault-free
//! wire, and writes every chunk both ways with its time. This is how the
//! bundled recordings in `sim/recordings/` are made. [`device_items`] and
//! [`shot_packets`] cut what the device sent into its data packets, from
//! the documents' packet layouts, leaving out memory replies and resends.
//! Nothing here is the logger's: no link, no decoder, nothing stored.

use std::time::{Duration, Instant};

use crate::device::{CalibrationReading, Device, DeviceConfig};
use crate::dxlog::{Chunk, Direction, Recording};
use crate::model::Model;
use crate::scenario::ScenarioShot;
use crate::wire::distox::{self as wire, MEASUREMENT, MEMORY_REPLY, XBLE_CALIBRATION, XBLE_SHOT};

/// What to record.
#[derive(Debug, Clone)]
pub struct RecordSpec {
    /// The device.
    pub config: DeviceConfig,
    /// Shots, taken one per `interval`.
    pub shots: Vec<ScenarioShot>,
    /// Calibration readings, taken (in calibration mode) after the shots.
    pub calibration: Vec<CalibrationReading>,
    /// Time between shots.
    pub interval: Duration,
    /// Header lines to add (e.g. `source`).
    pub header: Vec<(String, String)>,
}

/// The ideal host's ack for one thing the device sent, if it is data.
fn ack_for(ble: bool, sent: &[u8]) -> Option<Vec<u8>> {
    if ble {
        let data = matches!(sent.first(), Some(&(XBLE_SHOT | XBLE_CALIBRATION)));
        let b1 = *sent.get(1)?;
        return data.then(|| wire::xble_frame(&[(b1 & wire::SEQ) | 0x55]));
    }
    (sent[0] != MEMORY_REPLY).then(|| vec![(sent[0] & wire::SEQ) | 0x55])
}

/// Plays `spec` and returns the recording.
pub fn record(spec: &RecordSpec) -> Recording {
    let model = spec.config.model;
    let ble = model == Model::XBle;
    let t0 = Instant::now();
    let mut device = Device::new(spec.config.clone());
    device.load_shots(spec.shots.iter().cloned());
    device.load_calibration(spec.calibration.iter().copied());
    let mut rec = Recording::new(model, Some(spec.config.firmware));
    rec.header = spec.header.clone();
    device.connect(t0);
    let push = |rec: &mut Recording, now: Instant, direction, bytes: Vec<u8>| {
        rec.chunks.push(Chunk {
            at: now - t0,
            direction,
            bytes,
        })
    };
    let send = |device: &mut Device, now: Instant, bytes: &[u8]| {
        if ble {
            device.handle_write(now, bytes);
        } else {
            device.handle_bytes(now, bytes);
        }
    };
    let total = spec.shots.len() + spec.calibration.len();
    let mut now = t0;
    let mut taken = 0;
    let mut calibrating = false;
    let mut stream = Vec::new();
    loop {
        if taken < total {
            if taken == spec.shots.len() && !calibrating {
                // The surveyor switches calibration on from the host: `31`
                // [AI] [ID2], framed on a DistoX-BLE [XB].
                let bytes = if ble {
                    wire::xble_frame(&[0x31])
                } else {
                    vec![0x31]
                };
                push(&mut rec, now, Direction::HostToDevice, bytes.clone());
                send(&mut device, now, &bytes);
                calibrating = true;
            }
            device.take_shot(now);
            taken += 1;
        }
        // Exchange until the wire is quiet.
        loop {
            let mut acks = Vec::new();
            device.handle_timeout(now);
            while let Some(b) = device.poll_transmit() {
                push(&mut rec, now, Direction::DeviceToHost, b.clone());
                if ble {
                    acks.extend(ack_for(true, &b));
                } else {
                    stream.extend_from_slice(&b);
                    while stream.len() >= 8 {
                        let packet: Vec<u8> = stream.drain(..8).collect();
                        acks.extend(ack_for(false, &packet));
                    }
                }
            }
            if acks.is_empty() {
                break;
            }
            for a in acks {
                now += Duration::from_millis(4);
                push(&mut rec, now, Direction::HostToDevice, a.clone());
                send(&mut device, now, &a);
            }
            now += Duration::from_millis(4);
        }
        if taken >= total && device.unsent() == 0 {
            break;
        }
        now += spec.interval;
    }
    rec
}

/// The data packets of a recording as the device would queue them again,
/// with the time each first went out: one item per data packet (for
/// DistoX-BLE one per notification). Memory replies (`38 …` \[AI\]; on a
/// DistoX-BLE `3D`/`3E …` \[XB\]) are left out, and so are resends: a data
/// packet equal, sequence bit and all, to the one before it is that packet
/// again (the documents' repeat rule, firmware-notes D1).
pub fn device_items(rec: &Recording) -> Vec<(Duration, Vec<Vec<u8>>)> {
    data_packets(rec)
        .into_iter()
        .map(|(at, p)| (at, vec![p]))
        .collect()
}

/// The shots of a recording as the device sent them: measurement packets
/// (type 1 \[AI\]; an X310's vector comes apart), DistoX-BLE shot
/// notifications (identifier 0x01 \[XB\]), resends left out.
pub fn shot_packets(rec: &Recording) -> Vec<Vec<u8>> {
    let ble = matches!(
        rec.model,
        Model::XBle | Model::Sap5 | Model::Sap6 | Model::Bric
    );
    data_packets(rec)
        .into_iter()
        .map(|(_, p)| p)
        .filter(|p| {
            if rec.model == Model::XBle {
                p[0] == XBLE_SHOT
            } else {
                ble || p[0] & 0x3F == MEASUREMENT
            }
        })
        .collect()
}

fn data_packets(rec: &Recording) -> Vec<(Duration, Vec<u8>)> {
    let stream = !matches!(
        rec.model,
        Model::XBle | Model::Sap5 | Model::Sap6 | Model::Bric
    );
    let mut out: Vec<(Duration, Vec<u8>)> = Vec::new();
    let mut last: Option<Vec<u8>> = None;
    let mut keep = |at: Duration, p: Vec<u8>, out: &mut Vec<(Duration, Vec<u8>)>| {
        if last.as_ref() != Some(&p) {
            last = Some(p.clone());
            out.push((at, p));
        }
    };
    let mut pending: Vec<u8> = Vec::new();
    let mut pending_at = Duration::ZERO;
    for c in rec.device_chunks() {
        if !stream {
            let reply =
                rec.model == Model::XBle && matches!(c.bytes.first(), Some(&(0x38 | 0x3D | 0x3E)));
            if !reply && !c.bytes.is_empty() {
                keep(c.at, c.bytes.clone(), &mut out);
            }
            continue;
        }
        for &b in &c.bytes {
            if pending.is_empty() {
                pending_at = c.at;
            }
            pending.push(b);
            if pending.len() == 8 {
                let p = std::mem::take(&mut pending);
                if p[0] != MEMORY_REPLY {
                    keep(pending_at, p, &mut out);
                }
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_recording_holds_each_packet_once_and_every_ack() {
        let shots: Vec<_> = (0..3)
            .map(|i| ScenarioShot::splay("1", 1.0 + i as f64, 10.0, 0.0))
            .collect();
        let rec = record(&RecordSpec {
            config: DeviceConfig::new(Model::X310),
            shots,
            calibration: vec![],
            interval: Duration::from_secs(1),
            header: vec![],
        });
        let items = device_items(&rec);
        // Measurement + vector per shot, the seq bit complemented per
        // packet: 0, 1, 0, 1, 0, 1 [ID2].
        let b0: Vec<u8> = items.iter().map(|(_, p)| p[0][0]).collect();
        assert_eq!(b0, [0x01, 0x84, 0x01, 0x84, 0x01, 0x84]);
        // 1 m = 1000 mm = 0x03E8 [AI].
        assert_eq!(items[0].1[0][1..3], [0xE8, 0x03]);
        let acks: Vec<Vec<u8>> = rec
            .chunks
            .iter()
            .filter(|c| c.direction == Direction::HostToDevice)
            .map(|c| c.bytes.clone())
            .collect();
        let want: Vec<Vec<u8>> = [0x55, 0xD5, 0x55, 0xD5, 0x55, 0xD5]
            .iter()
            .map(|b| vec![*b])
            .collect();
        assert_eq!(acks, want);
        assert_eq!(shot_packets(&rec).len(), 3);
    }

    #[test]
    fn resends_and_replies_are_left_out() {
        let mut rec = Recording::new(Model::X310, None);
        let chunk = |ms: u64, bytes: &[u8]| Chunk {
            at: Duration::from_millis(ms),
            direction: Direction::DeviceToHost,
            bytes: bytes.to_vec(),
        };
        let m = [0x01, 0xE8, 0x03, 0, 0, 0, 0, 0];
        rec.chunks
            .push(chunk(0, &[0x38, 0x00, 0xE0, 2, 5, 0, 0, 0]));
        rec.chunks.push(chunk(10, &m[..5]));
        rec.chunks.push(chunk(12, &m[5..]));
        rec.chunks.push(chunk(5000, &m));
        let items = device_items(&rec);
        assert_eq!(items, vec![(Duration::from_millis(10), vec![m.to_vec()])]);
    }
}
