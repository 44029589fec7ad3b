//! The link state machine driven by a fuzzer-written script.
//!
//! Script layout:
//! - byte 0: the model, `b % 6` → A3, X310 (classic: `handle_bytes`), XBle,
//!   Sap5, Sap6, Bric (BLE: `handle_notification`);
//! - then steps, each starting with a control byte `c`:
//!   - `c & 0x07` in 0..=4: a data chunk: a length byte `n`, then `n` bytes
//!     (fewer at the end of the input), then a time-advance byte `t`
//!     (`now += t * 10 ms`, so up to 2.55 s: past the 1 s reply timeout and
//!     resync gap). The chunk goes to `handle_bytes` (classic) or is one
//!     notification (BLE).
//!   - 5: `send_command`, the command chosen by the next byte, its address
//!     by the two after;
//!   - 6: `start_operation`, chosen by the next byte (`Status` most often);
//!   - 7: a time-advance byte, then `handle_timeout`;
//!   - bits 3–4 (the token policy for tokens this step yields): 00/01
//!     confirm at once, 10 hold them back (confirmed later), 11 abandon;
//!   - bit 5: confirm the held-back tokens at the end of this step;
//!   - bit 6: also call `handle_timeout` when `poll_timeout` is due;
//!   - bit 7 with bits 0–2 all set: with bit 4 set, `reconnected` (same
//!     link, new connection); otherwise a restart (a new link restoring the
//!     old link's dedupe state; held tokens then belong to a dead link).
//!
//! Checks after every step:
//! - `stats.acks <= confirmed + stats.duplicates` (no ack without a stored
//!   packet or a recognised resend), and the Ack transmits drained equal
//!   `stats.acks`;
//! - `stats.data_packets` equals the data events handed out;
//! - `confirm`/`abandon` of a fresh token succeed, a dead link's token is
//!   refused;
//! - SAP5 and BRIC never ack; ack bytes have the model's shape; a GATT
//!   transmit is a BRIC's Last Time write and nothing else;
//! - on BLE, an ack caused by a resend names a packet that was confirmed.
#![no_main]

use std::collections::HashSet;
use std::time::{Duration, Instant};

use distox_protocol::ble::gatt::{GattOp, HostMessage};
use distox_protocol::ble::{bric, sap6, xble};
use distox_protocol::command::Command;
use distox_protocol::link::{AckToken, Event, Link, LinkConfig, LinkError, TransmitKind};
use distox_protocol::ops::Operation;
use distox_protocol::DeviceModel;
use libfuzzer_sys::fuzz_target;

const MODELS: [DeviceModel; 6] = [
    DeviceModel::A3,
    DeviceModel::X310,
    DeviceModel::XBle,
    DeviceModel::Sap5,
    DeviceModel::Sap6,
    DeviceModel::Bric,
];

struct Script<'a> {
    data: &'a [u8],
}

impl<'a> Script<'a> {
    fn byte(&mut self) -> Option<u8> {
        let (&b, rest) = self.data.split_first()?;
        self.data = rest;
        Some(b)
    }
    fn byte_or0(&mut self) -> u8 {
        self.byte().unwrap_or(0)
    }
    fn take(&mut self, n: usize) -> &'a [u8] {
        let n = n.min(self.data.len());
        let (a, b) = self.data.split_at(n);
        self.data = b;
        a
    }
}

/// One link and what the harness knows about it.
struct Harness {
    model: DeviceModel,
    link: Link,
    now: Instant,
    /// Tokens confirmed on this link.
    confirmed: u64,
    /// Data events (Shot, Vector, Calibration, UnknownData) on this link.
    data_events: u64,
    /// Ack transmits drained from this link.
    acks_seen: u64,
    /// Raw bytes of every confirmed packet, across restarts.
    stored_raws: HashSet<Vec<u8>>,
    /// Tokens held back, with their packet's raw bytes and link generation.
    held: Vec<(AckToken, Vec<u8>, u32)>,
    generation: u32,
}

#[derive(Clone, Copy, PartialEq)]
enum Policy {
    Confirm,
    Hold,
    Abandon,
}

impl Harness {
    fn classic(&self) -> bool {
        matches!(self.model, DeviceModel::A3 | DeviceModel::X310)
    }

    fn check_ack_bytes(&self, bytes: &[u8]) {
        match self.model {
            DeviceModel::A3 | DeviceModel::X310 => {
                assert!(bytes == [0x55] || bytes == [0xD5], "classic ack {bytes:02x?}")
            }
            DeviceModel::XBle => {
                let p = xble::unframe(bytes).expect("xble ack is framed");
                assert!(p == [0x55] || p == [0xD5], "xble ack payload {p:02x?}");
            }
            DeviceModel::Sap6 => assert!(bytes == [0x55] || bytes == [0x56], "sap6 ack {bytes:02x?}"),
            _ => panic!("{:?} link sent an ack: {bytes:02x?}", self.model),
        }
    }

    /// Drains events, applies the token policy, drains transmits, checks.
    fn settle(&mut self, policy: Policy, release_held: bool) {
        let mut tokens = Vec::new();
        while let Some(ev) = self.link.poll_event() {
            match ev {
                Event::Shot { token, id: _, shot, suspect } => {
                    self.data_events += 1;
                    assert!(!shot.raw.is_empty());
                    if self.classic() {
                        assert_eq!(shot.raw.len(), 8);
                    }
                    let _ = (
                        shot.distance_m(),
                        shot.azimuth_deg(),
                        shot.inclination_deg(),
                        shot.roll_deg(),
                        shot.vector(),
                    );
                    let s = shot.suspect();
                    assert_eq!(suspect, !s.is_empty(), "suspect flag disagrees with Shot::suspect");
                    tokens.push((token, shot.raw));
                }
                Event::Vector { token, raw, shot: _, vector } => {
                    self.data_events += 1;
                    assert_eq!(vector.encode(), raw);
                    tokens.push((token, raw.to_vec()));
                }
                Event::Calibration { token, raw, reading, m } => {
                    self.data_events += 1;
                    assert_eq!(m.is_some(), self.model == DeviceModel::XBle);
                    if self.classic() {
                        assert_eq!(reading.encode()[..], raw[..]);
                    }
                    tokens.push((token, raw));
                }
                Event::UnknownData { token, raw, error: _ } => {
                    self.data_events += 1;
                    tokens.push((token, raw));
                }
                Event::Discarded { bytes, reason } => {
                    let _ = (bytes, reason.to_string());
                }
                other => {
                    let _ = format!("{other:?}");
                }
            }
        }
        for (token, raw) in tokens {
            let _ = token.dedupe_state();
            match policy {
                Policy::Confirm => self.confirm(token, raw),
                Policy::Hold => self.held.push((token, raw, self.generation)),
                Policy::Abandon => self.link.abandon(token).expect("abandon of a fresh token"),
            }
        }
        if release_held {
            for (token, raw, generation) in std::mem::take(&mut self.held) {
                if generation == self.generation {
                    self.confirm(token, raw);
                } else {
                    assert_eq!(
                        self.link.confirm(token),
                        Err(LinkError::UnknownToken),
                        "a dead link's token was accepted"
                    );
                }
            }
        }
        self.drain_transmits();
        self.check();
    }

    fn confirm(&mut self, token: AckToken, raw: Vec<u8>) {
        self.link.confirm(token).expect("confirm of a fresh token");
        self.confirmed += 1;
        self.stored_raws.insert(raw);
    }

    fn drain_transmits(&mut self) {
        while let Some(t) = self.link.poll_transmit() {
            match t.kind {
                TransmitKind::Ack => {
                    self.acks_seen += 1;
                    self.check_ack_bytes(&t.bytes);
                }
                TransmitKind::Command => assert!(!t.bytes.is_empty()),
                TransmitKind::Gatt => {
                    assert_eq!(self.model, DeviceModel::Bric, "GATT write from a {:?} link", self.model);
                    match HostMessage::decode(&t.bytes) {
                        Ok(HostMessage::Gatt(GattOp::Write { characteristic, value })) => {
                            assert_eq!(characteristic, bric::LAST_TIME);
                            bric::decode_last_time(&value).expect("a Last Time value");
                        }
                        other => panic!("not a Last Time write: {other:?}"),
                    }
                }
            }
        }
    }

    fn check(&self) {
        let s = self.link.stats();
        assert!(
            s.acks <= self.confirmed + s.duplicates,
            "ack without a stored packet: {s:?}, confirmed {}",
            self.confirmed
        );
        assert_eq!(s.acks, self.acks_seen, "stats.acks vs Ack transmits: {s:?}");
        assert_eq!(s.data_packets, self.data_events, "stats.data_packets vs data events: {s:?}");
        if matches!(self.model, DeviceModel::Sap5 | DeviceModel::Bric) {
            assert_eq!(s.acks, 0, "{:?} reads no ack", self.model);
        }
        let _ = (self.link.poll_timeout(), self.link.has_pending_acks(), self.link.dedupe_state());
    }

    fn advance(&mut self, t: u8) {
        self.now += Duration::from_millis(10 * t as u64);
    }

    fn feed(&mut self, chunk: &[u8]) {
        if self.classic() {
            self.link.handle_bytes(self.now, chunk);
        } else {
            let before = self.link.stats();
            self.link.handle_notification(self.now, chunk);
            let after = self.link.stats();
            if after.acks > before.acks {
                // The only ack a notification can cause at once is the
                // re-ack of a resend of a stored packet.
                assert_eq!(after.duplicates, before.duplicates + 1);
                assert!(
                    self.stored_raws.contains(chunk),
                    "re-ack of a packet never confirmed: {chunk:02x?}"
                );
            }
            if self.model == DeviceModel::Sap6 {
                let _ = sap6::Record::decode(chunk);
            }
        }
    }

    fn command(&mut self, sel: u8, a0: u8, a1: u8) {
        let address = u16::from_le_bytes([a0, a1]);
        let command = match sel % 8 {
            0..=2 => Command::ReadMemory { address },
            3 => Command::WriteMemory { address, data: [a0, a1, sel, !sel] },
            4 => Command::TriggerMeasurement,
            5 => Command::SilentOn,
            6 => Command::ReadBlock { address, len: (a0 & 0x7C) },
            _ => Command::CalibrationOn,
        };
        let _ = self.link.send_command(self.now, command);
    }

    fn operation(&mut self, sel: u8, a0: u8, a1: u8) {
        let op = match sel % 8 {
            0..=3 => Operation::Status,
            4 => Operation::FirmwareVersion,
            5 => Operation::SerialNumber,
            6 => Operation::ReadCoefficients,
            _ => Operation::ReadMemory {
                address: u16::from_le_bytes([a0, a1]),
                len: (a1 as u16) & 0x3F,
            },
        };
        let _ = self.link.start_operation(self.now, op);
    }

    fn restart(&mut self) {
        let state = self.link.dedupe_state();
        self.link = Link::new(self.model, LinkConfig::default());
        self.link.restore_dedupe(state);
        self.link.restore_bric_records(self.stored_raws.iter().map(Vec::as_slice));
        self.generation += 1;
        self.confirmed = 0;
        self.data_events = 0;
        self.acks_seen = 0;
    }
}

fuzz_target!(|data: &[u8]| {
    let mut s = Script { data };
    let Some(m) = s.byte() else { return };
    let model = MODELS[m as usize % MODELS.len()];
    let mut h = Harness {
        model,
        link: Link::new(model, LinkConfig::default()),
        now: Instant::now(),
        confirmed: 0,
        data_events: 0,
        acks_seen: 0,
        stored_raws: HashSet::new(),
        held: Vec::new(),
        generation: 0,
    };
    let mut steps = 0;
    while let Some(c) = s.byte() {
        steps += 1;
        if steps > 4096 {
            break;
        }
        let policy = match (c >> 3) & 0x03 {
            0 | 1 => Policy::Confirm,
            2 => Policy::Hold,
            _ => Policy::Abandon,
        };
        match c & 0x07 {
            0..=4 => {
                let n = s.byte_or0() as usize;
                let chunk = s.take(n);
                h.feed(chunk);
                h.settle(policy, false);
                let t = s.byte_or0();
                h.advance(t);
            }
            5 => {
                let (sel, a0, a1) = (s.byte_or0(), s.byte_or0(), s.byte_or0());
                h.command(sel, a0, a1);
            }
            6 => {
                let (sel, a0, a1) = (s.byte_or0(), s.byte_or0(), s.byte_or0());
                h.operation(sel, a0, a1);
            }
            _ if c & 0x80 != 0 && c & 0x10 != 0 => {
                h.link.reconnected(h.now);
            }
            _ if c & 0x80 != 0 => h.restart(),
            _ => {
                let t = s.byte_or0();
                h.advance(t);
                h.link.handle_timeout(h.now);
            }
        }
        if c & 0x40 != 0 && h.link.poll_timeout().is_some_and(|d| d <= h.now) {
            h.link.handle_timeout(h.now);
        }
        h.settle(policy, c & 0x20 != 0);
    }
    h.settle(Policy::Confirm, true);
});
