//! What arrives from the device: the classic byte stream cut into 8-byte
//! packets, and BLE notifications read by the link's framing (DistoX-BLE,
//! SAP5, SAP6, BRIC in [`super::bric`]). Each framing decodes its own bytes; the shot event they
//! all hand on is built in one place ([`Link::new_shot`]).
//!
//! It decides nothing about acks (that is [`super::acks`]) and matches no
//! replies (that is [`super::requests`]).

use std::time::Instant;

use super::{Event, Link, ShotId, StreamError};
use crate::ble::{sap5, sap6, xble};
use crate::model::DeviceModel;
use crate::packet::{self, Measurement, MemoryReply, Packet};
use crate::shot::{Reading, Shot};

/// A decoded shot on its way to becoming an [`Event::Shot`].
pub(super) struct DecodedShot {
    /// The bytes as received (the dedupe key and `Shot::raw`).
    pub(super) raw: Vec<u8>,
    /// The acknowledgement to send once stored; empty when the framing has
    /// none (SAP5, BRIC).
    pub(super) ack: Vec<u8>,
    /// What the device measured.
    pub(super) reading: Reading,
    /// Classic stream only: whether a vector packet follows this
    /// measurement (X310). `Some` resets what the link waits for; `None`
    /// (BLE framings) leaves it alone.
    pub(super) vector_follows: Option<bool>,
    /// SAP5: the sequence bit says packets were missed before this one.
    pub(super) gap: bool,
}

impl Link {
    /// Bytes from the classic serial stream, in any chunking.
    pub fn handle_bytes(&mut self, now: Instant, bytes: &[u8]) {
        self.expire_partial(now);
        if bytes.is_empty() {
            return;
        }
        self.last_rx = Some(now);
        if self.out_of_step {
            self.discard(bytes.to_vec(), StreamError::OutOfStep);
            return;
        }
        self.rx.extend_from_slice(bytes);
        while let Some(&b0) = self.rx.first() {
            let known = packet::is_data_type(b0) || b0 == packet::kind::MEMORY_REPLY;
            if !known {
                self.out_of_step = true;
                let bytes = std::mem::take(&mut self.rx);
                self.discard(bytes, StreamError::UnknownType { type_byte: b0 });
                return;
            }
            let Some(Ok(raw)) = self.rx.get(..packet::PACKET_LEN).map(<[u8; 8]>::try_from) else {
                return;
            };
            self.rx.drain(..8);
            let ack = vec![packet::ack_byte(raw[0])];
            self.handle_classic_packet(now, raw, ack);
        }
    }

    /// One BLE notification (a whole message): DistoX-BLE, SAP5, SAP6 or
    /// BRIC (its record tag, then the record: [`crate::ble::bric::BricRecord::tag`]),
    /// by the link's model.
    pub fn handle_notification(&mut self, now: Instant, notification: &[u8]) {
        self.last_rx = Some(now);
        match self.model {
            DeviceModel::Sap5 => return self.handle_sap5(now, notification),
            DeviceModel::Sap6 => return self.handle_sap6(notification),
            DeviceModel::Bric => return self.handle_bric(notification),
            _ => {}
        }
        match xble::Notification::decode(notification) {
            Ok(xble::Notification::Shot {
                measurement,
                vector,
            }) => self.new_shot(DecodedShot {
                raw: notification.to_vec(),
                ack: xble::frame(&[packet::ack_byte(notification[1])]),
                reading: Reading::Distox {
                    measurement,
                    vector: Some(vector),
                },
                vector_follows: None,
                gap: false,
            }),
            Ok(xble::Notification::Calibration { g, m }) => {
                let raw = notification.to_vec();
                let ack = xble::frame(&[packet::ack_byte(notification[1])]);
                self.data(raw.clone(), ack, |token, _| Event::Calibration {
                    token,
                    reading: g,
                    m: Some(m),
                    raw,
                });
            }
            Ok(xble::Notification::MemoryReply(r)) => {
                self.reply(now, r.address, r.data.to_vec(), notification)
            }
            Ok(xble::Notification::BlockReply { address, data }) => {
                self.reply(now, address, data, notification)
            }
            Err(e) => self.discard(notification.to_vec(), StreamError::BadNotification(e)),
        }
    }

    fn handle_sap5(&mut self, now: Instant, notification: &[u8]) {
        let Ok(raw) = <[u8; 8]>::try_from(notification) else {
            self.discard(
                notification.to_vec(),
                StreamError::Truncated {
                    got: notification.len(),
                    expected: packet::PACKET_LEN,
                },
            );
            return;
        };
        if raw[0] == packet::kind::MEMORY_REPLY || !packet::is_data_type(raw[0]) {
            return self.handle_classic_packet(now, raw, Vec::new());
        }
        let fixed = if self.config.sap5_bit16_fix {
            sap5::correct_bit16(raw).0
        } else {
            raw
        };
        match Measurement::decode(&fixed) {
            Ok(measurement) => {
                let seq = raw[0] & 0x80 != 0;
                let is_repeat = self.last_data.as_ref().is_some_and(|(l, _)| *l == raw);
                let gap = !is_repeat && self.sap5_last_seq == Some(seq);
                if !is_repeat {
                    self.sap5_last_seq = Some(seq);
                }
                self.new_shot(DecodedShot {
                    raw: raw.to_vec(),
                    ack: Vec::new(),
                    reading: Reading::Distox {
                        measurement,
                        vector: None,
                    },
                    vector_follows: None,
                    gap,
                })
            }
            Err(_) => self.handle_classic_packet(now, raw, Vec::new()),
        }
    }

    fn handle_sap6(&mut self, notification: &[u8]) {
        let record = match sap6::Record::decode(notification) {
            Ok(r) => r,
            Err(e) => {
                self.discard(notification.to_vec(), StreamError::BadSap6(e));
                return;
            }
        };
        self.new_shot(DecodedShot {
            raw: notification.to_vec(),
            ack: vec![record.ack()],
            reading: Reading::Sap6 {
                seq: record.seq,
                azimuth_deg: record.azimuth_deg,
                inclination_deg: record.inclination_deg,
                roll_deg: record.roll_deg,
                distance_m: record.distance_m,
            },
            vector_follows: None,
            gap: false,
        });
    }

    fn handle_classic_packet(&mut self, now: Instant, raw: [u8; 8], ack: Vec<u8>) {
        let b0 = raw[0];
        if b0 == packet::kind::MEMORY_REPLY {
            match MemoryReply::decode(&raw) {
                Ok(r) => self.reply(now, r.address, r.data.to_vec(), &raw),
                Err(e) => self.discard(raw.to_vec(), StreamError::BadReply(e)),
            }
            return;
        }
        match Packet::decode(&raw) {
            Ok(Packet::Measurement(measurement)) => self.new_shot(DecodedShot {
                raw: raw.to_vec(),
                ack,
                reading: Reading::Distox {
                    measurement,
                    vector: None,
                },
                vector_follows: Some(self.model.sends_vector()),
                gap: false,
            }),
            Ok(Packet::Vector(vector)) => self.data(raw.to_vec(), ack, |token, link| {
                let shot = link.awaiting_vector.take();
                Event::Vector {
                    token,
                    shot,
                    vector,
                    raw,
                }
            }),
            Ok(Packet::Calibration(reading)) => {
                self.data(raw.to_vec(), ack, |token, _| Event::Calibration {
                    token,
                    reading,
                    m: None,
                    raw: raw.to_vec(),
                })
            }
            // Taken above (with its own decode error); the same if it came here.
            Ok(Packet::MemoryReply(r)) => self.reply(now, r.address, r.data.to_vec(), &raw),
            Err(error) => self.data(raw.to_vec(), ack, |token, _| Event::UnknownData {
                token,
                raw: raw.to_vec(),
                error,
            }),
        }
    }

    /// The one place a shot event is made, whatever the framing: the shot
    /// gets the next [`ShotId`], is flagged suspect when [`Shot::suspect`]
    /// finds anything, and goes through [`Link::data`] (dedupe, ack held).
    pub(super) fn new_shot(&mut self, new: DecodedShot) {
        let DecodedShot {
            raw,
            ack,
            reading,
            vector_follows,
            gap,
        } = new;
        let shot = Shot {
            model: self.model,
            raw: raw.clone(),
            reading,
        };
        let suspect = !shot.suspect().is_empty();
        self.data(raw, ack, |token, link| {
            let id = ShotId(link.next_shot);
            link.next_shot += 1;
            if let Some(follows) = vector_follows {
                link.awaiting_vector = follows.then_some(id);
            }
            if gap {
                link.events.push_back(Event::PossibleGap { after: id });
            }
            Event::Shot {
                token,
                id,
                shot,
                suspect,
            }
        });
    }

    /// A new connection to the same device (after a dropped link): bytes of
    /// a packet cut off by the drop are discarded, a command waiting for its
    /// reply is sent again, and the dedupe memory is kept, so the device's
    /// resend of an unacknowledged packet is recognised.
    pub fn reconnected(&mut self, now: Instant) {
        self.drop_partial();
        self.last_rx = None;
        if let Some((flight, _)) = &mut self.in_flight {
            flight.sent_at = now;
            let command = flight.command.clone();
            self.transmit_command(&command);
        }
    }

    /// After a pause of [`resync_gap`](super::LinkConfig::resync_gap): the
    /// stream is back in step and a partial packet is dropped.
    pub(super) fn expire_partial(&mut self, now: Instant) {
        self.expire_bric(now);
        let Some(last) = self.last_rx else { return };
        if now < last + self.config.resync_gap {
            return;
        }
        self.drop_partial();
    }

    /// Back in step; the bytes of a cut-off packet are discarded.
    fn drop_partial(&mut self) {
        self.out_of_step = false;
        if !self.rx.is_empty() {
            let bytes = std::mem::take(&mut self.rx);
            let got = bytes.len();
            self.discard(
                bytes,
                StreamError::Truncated {
                    got,
                    expected: packet::PACKET_LEN,
                },
            );
        }
    }

    pub(super) fn discard(&mut self, bytes: Vec<u8>, reason: StreamError) {
        self.stats.discarded_bytes += bytes.len() as u64;
        self.events.push_back(Event::Discarded { bytes, reason });
    }
}
