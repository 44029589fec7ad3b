//! The BRIC4/BRIC5 through the link: its tagged indications joined into
//! shots by [`BricDecoder`], handed on through [`Link::new_shot`] like
//! every other family's, and its sync point (Last Time) moved by GATT
//! writes the link puts out as [`TransmitKind::Gatt`].
//!
//! The BLE stack confirms each indication itself, so a BRIC shot has no ack
//! to hold back. What takes its place: at connect the host writes Last Time
//! to the newest stored shot's time ([`Link::connect_context`], from
//! [`Link::restore_bric_records`]); a gap in the index within a connection
//! is asked for again the same way; and a shot whose storing failed
//! ([`Link::abandon`]) is asked for again from just before its time
//! (`firmware-notes/bric4-bric5.md`). It decodes no record itself (that is
//! [`crate::ble::bric`]).

use std::time::Instant;

use super::input::DecodedShot;
use super::{Event, Link, StreamError, Transmit, TransmitKind};
use crate::ble::bric::{self, BricDecoder, BricEvent, BricRecord};
use crate::ble::gatt::GattOp;
use crate::connect::ConnectContext;
use crate::shot::Shot;

impl Link {
    /// BRIC: what the log already holds from this device, as the raw
    /// records of its recent shots (any order; the 64 newest rows are
    /// plenty). The newest by the BRIC's clock sets where the device is
    /// asked to resume ([`Link::connect_context`]) and which resends are
    /// dropped. Records that do not decode are passed over. Call it before
    /// any input; other families ignore it.
    pub fn restore_bric_records<'a>(&mut self, raws: impl IntoIterator<Item = &'a [u8]>) {
        if self.model != crate::DeviceModel::Bric {
            return;
        }
        let newest = raws
            .into_iter()
            .filter_map(|r| match bric::time_and_index(r)? {
                (time, Some(index)) => Some((time, index)),
                (_, None) => None,
            })
            .max();
        let mut decoder = BricDecoder::with_last(newest.map(|n| n.1), newest.map(|n| n.0));
        if let Some(old) = &self.bric {
            // Counted before the decoder is replaced; and the shots it
            // asked back that never came are still asked for.
            self.stats.duplicates += old.duplicates();
            decoder.carry_missing(old);
        }
        self.bric = Some(decoder);
    }

    /// What [`crate::connect::connect_steps`] needs to know of this link:
    /// for a BRIC, where it should resume (the newest shot's time it has
    /// stored or handed on, or earlier while shots it asked back have not
    /// come: a link dropped before they came must not lose them).
    pub fn connect_context(&self) -> ConnectContext {
        ConnectContext {
            bric_last_stored: self.bric.as_ref().and_then(BricDecoder::resume_after),
        }
    }

    /// One BRIC message: the record's tag ([`BricRecord::tag`]), then the
    /// record.
    pub(super) fn handle_bric(&mut self, message: &[u8]) {
        let Some(record) = message.first().copied().and_then(BricRecord::from_tag) else {
            let tag = message.first().copied();
            self.discard(message.to_vec(), StreamError::BricTag { tag });
            return;
        };
        let decoder = self.bric.get_or_insert_with(BricDecoder::default);
        if let Err(e) = decoder.handle(record, &message[1..]) {
            self.discard(message.to_vec(), StreamError::BadBric(e));
        }
        self.bric_events();
    }

    /// Whether the decoder waits for the rest of a shot.
    pub(super) fn bric_partial(&self) -> bool {
        self.bric.as_ref().is_some_and(BricDecoder::holds_partial)
    }

    /// The shot behind an abandoned token is asked for again.
    pub(super) fn ask_bric_again(&mut self, raw: &[u8]) {
        if let Some(d) = &mut self.bric {
            d.ask_again(raw);
        }
        self.bric_events();
    }

    /// The decoder's events, as the link's.
    fn bric_events(&mut self) {
        while let Some(e) = self.bric.as_mut().and_then(BricDecoder::poll_event) {
            match e {
                BricEvent::Shot(Shot { raw, reading, .. }) => self.new_shot(DecodedShot {
                    raw,
                    ack: Vec::new(),
                    reading,
                    vector_follows: None,
                    gap: false,
                }),
                BricEvent::LostShots { first, last } => {
                    self.events.push_back(Event::LostShots { first, last })
                }
                BricEvent::Rewind(at) => self.transmits.push_back(Transmit {
                    bytes: GattOp::Write {
                        characteristic: bric::LAST_TIME.to_string(),
                        value: bric::encode_last_time(at),
                    }
                    .encode(),
                    kind: TransmitKind::Gatt,
                }),
                BricEvent::IndexReset { previous, now } => {
                    self.events.push_back(Event::IndexReset { previous, now })
                }
            }
        }
    }

    /// A record set cut short (no errors record after
    /// [`resync_gap`](super::LinkConfig::resync_gap) of silence): the shot
    /// is handed on with what came.
    pub(super) fn expire_bric(&mut self, now: Instant) {
        let quiet = self
            .last_rx
            .is_some_and(|t| now >= t + self.config.resync_gap);
        if quiet && let Some(d) = self.bric.as_mut().filter(|d| d.holds_partial()) {
            d.flush();
            self.bric_events();
        }
    }
}
