//! Whose pace a shot's arrival time keeps: the surveyor's, or the
//! logger's own.
//!
//! A device that waits for an ack before sending its next packet (every
//! family but the BRIC) holds a shot taken while the logger was still
//! busy with the one before, and sends it the moment the ack arrives. The
//! arrival of such a shot says when the logger finished, not when the
//! surveyor pressed: a run of them is a burst at the logger's pace, and a
//! loaded logger's pace (tens of milliseconds a shot) looks like a
//! surveyor's cadence to leg detection when the shots come faster than
//! that (a replay at hundreds of times the surveyor's speed: scan_e2e's
//! walked ferenc at 500× made splays of a resting sweep into legs, 1 run
//! in 12 under load). A shot that arrives within [`HELD_FLOOR`] of the
//! logger's last ack was held by the device; it is stored so
//! (`leg_inputs.held`), and leg detection leaves its interval out of the
//! stream's cadence (`DetectorShot::held`), so that a stream the logger
//! paces has no cadence, and its readings alone decide.
//!
//! Its time is kept, and still weighed where one interval is (a pause
//! before a run, a leg's presses): dropping it dropped the signs of the
//! legs that came after a held shot on a loaded machine (scan_e2e's walked
//! ferenc at 40× missed a leg in 2 runs of 4). Only the floor tells a
//! held shot, not the time the logger took to answer: a slow answer does
//! not prove the device held the next shot (its press may have come after
//! the ack). A shot held while the logger stalled for longer than the
//! device's reply takes over the air (tens of milliseconds over
//! Bluetooth) is not told apart.
//!
//! This module only keeps the last ack's instant and answers; the device loop
//! (`link_loop`) tells it of each ack it sends and asks it of each read.

use std::time::{Duration, Instant};

/// A shot arriving within this of the logger's last ack was held by the
/// device, whatever the logger took to answer: the same floor as leg
/// detection's `RESOLVED_CADENCE_S` (a stream faster than it arrives at
/// the logger's pace).
pub(super) const HELD_FLOOR: Duration = Duration::from_millis(15);

/// When the logger's last ack left.
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct AckPace {
    last: Option<Instant>,
}

impl AckPace {
    /// An ack left at `sent`.
    pub(super) fn acked(&mut self, sent: Instant) {
        self.last = Some(sent);
    }

    /// Whether bytes read at `read` were held by the device until the
    /// logger's last ack: they came within [`HELD_FLOOR`] of it.
    pub(super) fn held(&self, read: Instant) -> bool {
        self.last
            .is_some_and(|sent| read.saturating_duration_since(sent) < HELD_FLOOR)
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
    fn a_shot_within_the_floor_of_the_last_ack_was_held_by_the_device() {
        let t0 = Instant::now();
        let mut p = AckPace::default();
        p.acked(t0);
        assert!(p.held(t0 + HELD_FLOOR - ms(1)));
        assert!(!p.held(t0 + HELD_FLOOR + ms(1)));
        // A surveyor's pace of 1.5 s keeps every time.
        assert!(!p.held(t0 + ms(1500)));
    }

    #[test]
    fn a_slow_answer_does_not_make_the_next_shot_held() {
        // The logger took 3 s to store and ack a shot; the next came 60 ms
        // after the ack (a press after it): its time is the surveyor's.
        let t0 = Instant::now();
        let mut p = AckPace::default();
        p.acked(t0 + ms(3000));
        assert!(!p.held(t0 + ms(3060)));
    }
}
