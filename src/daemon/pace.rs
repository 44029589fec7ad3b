//! Whose pace a shot's arrival time keeps: the surveyor's, or the
//! logger's own.
//!
//! A device that waits for an ack before sending its next packet (every
//! family but the BRIC) holds a shot taken while the logger was still
//! busy with the one before, and sends it the moment the ack arrives. The
//! arrival of such a shot says when the logger finished, not when the
//! surveyor pressed: a logger that stalled for three seconds (a slow card
//! syncing, a loaded laptop) would otherwise hand leg detection a
//! three-second pause the surveyor never made, and a burst of intervals at
//! the logger's pace. A shot that arrives this soon after the logger's
//! last ack — sooner than the logger itself took to answer, or than
//! [`HELD_FLOOR`] — was held by the device, and leg detection is given no
//! time for it (the time of the shots around it stands).
//!
//! This module only keeps the two instants and answers; the device loop
//! (`link_loop`) tells it of each ack it sends and asks it of each read.

use std::time::{Duration, Instant};

/// A shot arriving within this of the logger's last ack was held by the
/// device, whatever the logger took to answer: the same floor as leg
/// detection's `RESOLVED_CADENCE_S` (a stream faster than it arrives at
/// the logger's pace).
pub(super) const HELD_FLOOR: Duration = Duration::from_millis(15);

/// The logger's last ack: when the bytes it answered were read, and when
/// it left.
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct AckPace {
    last: Option<(Instant, Instant)>,
}

impl AckPace {
    /// An ack left at `sent`, answering bytes read at `read`.
    pub(super) fn acked(&mut self, read: Instant, sent: Instant) {
        self.last = Some((read, sent));
    }

    /// Whether bytes read at `read` were held by the device until the
    /// logger's last ack: they came sooner after it than the logger took to
    /// answer, or than [`HELD_FLOOR`].
    pub(super) fn held(&self, read: Instant) -> bool {
        match self.last {
            Some((answered, sent)) => {
                let took = sent.saturating_duration_since(answered);
                read.saturating_duration_since(sent) < took.max(HELD_FLOOR)
            }
            None => false,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ms(n: u64) -> Duration {
        Duration::from_millis(n)
    }

    #[test]
    fn the_first_shot_of_a_connection_keeps_its_time() {
        assert!(!AckPace::default().held(Instant::now()));
    }

    #[test]
    fn a_shot_right_after_a_stalled_ack_was_held_by_the_device() {
        // The logger took 3 s to store and ack a shot (a stalled card); the
        // next came 40 ms after the ack: the device held it.
        let t0 = Instant::now();
        let mut p = AckPace::default();
        p.acked(t0, t0 + ms(3000));
        assert!(p.held(t0 + ms(3040)));
        // One that came 3.5 s after the ack is the surveyor's.
        assert!(!p.held(t0 + ms(6500)));
    }

    #[test]
    fn a_quick_logger_holds_only_what_comes_within_the_floor() {
        // The logger answered in 2 ms.
        let t0 = Instant::now();
        let mut p = AckPace::default();
        p.acked(t0, t0 + ms(2));
        assert!(p.held(t0 + ms(2) + HELD_FLOOR - ms(1)));
        assert!(!p.held(t0 + ms(2) + HELD_FLOOR + ms(1)));
        // A surveyor's pace of 1.5 s keeps every time.
        assert!(!p.held(t0 + ms(1500)));
    }
}
