//! Acknowledgements and the dedupe memory: every data packet, whatever
//! its framing, goes through [`Link::data`], which recognises the device's
//! resend of the last packet and holds the ack until the application
//! confirms the packet stored. Restoring the memory after a restart lives
//! here too.
//!
//! It decodes nothing (that is [`super::input`]).

use super::{
    AckToken, DedupeState, Event, LastData, Link, LinkError, PendingAck, Transmit, TransmitKind,
};

impl Link {
    /// Restores what a previous link had stored, so that a packet the
    /// device resends after a restart is acknowledged and not handed on a
    /// second time.
    pub fn restore_dedupe(&mut self, state: DedupeState) {
        self.last_data = state.last_packet.clone().map(|p| (p, LastData::Stored));
        self.next_shot = self.next_shot.max(state.next_shot);
        self.awaiting_vector = state.awaiting_vector;
        self.stored = state;
    }

    /// The dedupe state as of the last confirmed packet.
    pub fn dedupe_state(&self) -> DedupeState {
        self.stored.clone()
    }

    /// The common path of every acknowledged packet: dedupe, then hand on
    /// with a token, holding the ack until the token is confirmed.
    pub(super) fn data(
        &mut self,
        raw: Vec<u8>,
        ack: Vec<u8>,
        make: impl FnOnce(AckToken, &mut Link) -> Event,
    ) {
        if let Some((last, state)) = &self.last_data
            && *last == raw
        {
            self.stats.duplicates += 1;
            if matches!(state, LastData::Stored) && !ack.is_empty() {
                self.stats.acks += 1;
                self.transmits.push_back(Transmit {
                    bytes: ack,
                    kind: TransmitKind::Ack,
                });
            }
            // A resend of a packet still being stored: its ack follows the
            // confirmation.
            return;
        }
        let id = self.next_token;
        self.next_token += 1;
        self.stats.data_packets += 1;
        self.last_data = Some((raw.clone(), LastData::Pending(id)));
        self.pending.insert(
            id,
            PendingAck {
                ack,
                raw: raw.clone(),
            },
        );
        let placeholder = AckToken {
            link: self.link_id,
            id,
            dedupe: DedupeState::default(),
        };
        let mut event = make(placeholder, self);
        let dedupe = DedupeState {
            last_packet: Some(raw),
            next_shot: self.next_shot,
            awaiting_vector: self.awaiting_vector,
        };
        match &mut event {
            Event::Shot { token, .. }
            | Event::Vector { token, .. }
            | Event::Calibration { token, .. }
            | Event::UnknownData { token, .. } => token.dedupe = dedupe,
            _ => {}
        }
        self.events.push_back(event);
    }

    /// The packet behind `token` is stored: release its acknowledgement.
    pub fn confirm(&mut self, token: AckToken) -> Result<(), LinkError> {
        let pending = self.take_pending(&token)?;
        if let Some((raw, state)) = &mut self.last_data
            && matches!(state, LastData::Pending(id) if *id == token.id)
            && *raw == pending.raw
        {
            *state = LastData::Stored;
        }
        // Tokens may be confirmed out of order: the stored state only ever
        // moves forward.
        if self.stored_token.is_none_or(|t| token.id > t) {
            self.stored = token.dedupe;
            self.stored_token = Some(token.id);
        }
        if !pending.ack.is_empty() {
            self.stats.acks += 1;
            self.transmits.push_back(Transmit {
                bytes: pending.ack,
                kind: TransmitKind::Ack,
            });
        }
        Ok(())
    }

    /// Storing the packet behind `token` failed: no ack is sent, and the
    /// device's resend will be handed on again as new. A BRIC, which does
    /// not resend, is asked for the shot again (its sync point moved back
    /// to just before it).
    pub fn abandon(&mut self, token: AckToken) -> Result<(), LinkError> {
        let pending = self.take_pending(&token)?;
        if self.model == crate::DeviceModel::Bric {
            self.ask_bric_again(&pending.raw);
        }
        if matches!(&self.last_data, Some((_, LastData::Pending(id))) if *id == token.id) {
            self.last_data = self
                .stored
                .last_packet
                .clone()
                .map(|p| (p, LastData::Stored));
            self.awaiting_vector = self.stored.awaiting_vector;
        }
        Ok(())
    }

    /// The held ack behind a token of this link, taken out: each token is
    /// confirmed or abandoned once.
    fn take_pending(&mut self, token: &AckToken) -> Result<PendingAck, LinkError> {
        if token.link != self.link_id {
            return Err(LinkError::UnknownToken);
        }
        self.pending
            .remove(&token.id)
            .ok_or(LinkError::UnknownToken)
    }
}
