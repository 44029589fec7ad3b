//! Whose pace a shot's arrival time keeps: the surveyor's, or the
//! logger's own.
//!
//! A device that waits for an ack before sending its next packet (every
//! family but the BRIC) holds a shot taken while the logger was still
//! busy with the one before, and sends it the moment the ack arrives. The
//! arrival of such a shot says when the logger finished, not when the
//! surveyor pressed: a loaded logger's stall reads as a pause, and the
//! shots held behind it as presses, when the shots come faster than the
//! logger takes them (a replay at tens to hundreds of times the
//! surveyor's speed: scan_e2e's walked ferenc at 500× made splays of a
//! resting sweep into legs, 1 run in 12 under load).
//!
//! A shot that arrives within the **held floor** of the logger's last ack
//! was held by the device; it is stored so (`leg_inputs.held`), and leg
//! detection takes its interval as no sign of time (`DetectorShot::held`):
//! no pause, no press, no part of the stream's cadence, not weighed where
//! a rest's pace is judged. The cadence comes from the free
//! shots around it, so a stream with a burst of held shots here and there
//! keeps the cadence and the pauses and presses of its free shots; a
//! stream the logger paces throughout has none, and its readings decide.
//!
//! The floor is [`HELD_FLOOR`], or three times the device's reply latency
//! on this connection when that is longer (a Bluetooth link answers in
//! tens of milliseconds). The latency is measured where the device is
//! known to have held a packet: an X310 sends a shot's vector packet only
//! after the ack of its measurement packet (`firmware-notes/`
//! distox2-x310.md, "The next packet waits for the ack"), so the gap from
//! that ack to the vector packet is the reply latency itself; its median
//! over the last [`LATENCY_SAMPLES`] shots is taken, so that one slow
//! answer on a loaded machine does not move it. On the A3 and the
//! DistoX-BLE, which send no second packet, the floor stays at
//! [`HELD_FLOOR`].
//!
//! This module only keeps the last ack's instant and the latency samples,
//! and answers; the device loop (`link_loop`) tells it of each ack it
//! sends and of each vector packet, and asks it of each read.

use std::collections::VecDeque;
use std::time::{Duration, Instant};

/// The shortest held floor: a shot arriving within this of the logger's
/// last ack was held by the device, whatever the logger took to answer
/// (the same as leg detection's `RESOLVED_CADENCE_S`: a stream faster than
/// it arrives at the logger's pace).
pub(super) const HELD_FLOOR: Duration = Duration::from_millis(15);

/// Reply latencies whose median sets the floor.
pub(super) const LATENCY_SAMPLES: usize = 16;

/// The floor is at most this (a link that answers slower than this has
/// no use for the mark).
const HELD_CEILING: Duration = Duration::from_millis(500);

/// When the logger's last ack left, and how fast the device answered one.
#[derive(Debug, Clone, Default)]
pub(super) struct AckPace {
    last: Option<Instant>,
    latencies: VecDeque<Duration>,
}

impl AckPace {
    /// An ack left at `sent`.
    pub(super) fn acked(&mut self, sent: Instant) {
        self.last = Some(sent);
    }

    /// The time from the last ack to bytes read at `read` (`None` before
    /// the first ack).
    pub(super) fn since_ack(&self, read: Instant) -> Option<Duration> {
        self.last.map(|sent| read.saturating_duration_since(sent))
    }

    /// A packet the device sends only after the ack before it (an X310's
    /// vector packet) came `gap` after that ack: the device's reply
    /// latency.
    pub(super) fn reply_seen(&mut self, gap: Option<Duration>) {
        let Some(gap) = gap else { return };
        self.latencies.push_back(gap);
        while self.latencies.len() > LATENCY_SAMPLES {
            self.latencies.pop_front();
        }
    }

    /// The held floor now: [`HELD_FLOOR`], or three times the median reply
    /// latency measured when that is longer (at most half a second).
    pub(super) fn floor(&self) -> Duration {
        let mut v: Vec<Duration> = self.latencies.iter().copied().collect();
        v.sort();
        let median = v.get(v.len() / 2).copied().unwrap_or_default();
        (3 * median).clamp(HELD_FLOOR, HELD_CEILING)
    }

    /// Whether bytes that came `gap` after the logger's last ack were held
    /// by the device until it: they came within the floor of it.
    pub(super) fn held(&self, gap: Option<Duration>) -> bool {
        gap.is_some_and(|g| g < self.floor())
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
        let p = AckPace::default();
        assert!(!p.held(p.since_ack(Instant::now())));
    }

    #[test]
    fn a_shot_within_the_floor_of_the_last_ack_was_held_by_the_device() {
        let t0 = Instant::now();
        let mut p = AckPace::default();
        p.acked(t0);
        assert!(p.held(p.since_ack(t0 + HELD_FLOOR - ms(1))));
        assert!(!p.held(p.since_ack(t0 + HELD_FLOOR + ms(1))));
        // A surveyor's pace of 1.5 s keeps every time.
        assert!(!p.held(p.since_ack(t0 + ms(1500))));
    }

    #[test]
    fn a_slow_answer_does_not_make_the_next_shot_held() {
        // The logger took 3 s to store and ack a shot; the next came 60 ms
        // after the ack (a press after it): its time is the surveyor's.
        let t0 = Instant::now();
        let mut p = AckPace::default();
        p.acked(t0 + ms(3000));
        assert!(!p.held(p.since_ack(t0 + ms(3060))));
    }

    #[test]
    fn a_link_that_answers_slowly_raises_the_floor_by_its_median_latency() {
        let mut p = AckPace::default();
        // A pty answers within a millisecond: the floor stays.
        for _ in 0..LATENCY_SAMPLES {
            p.reply_seen(Some(Duration::from_micros(300)));
        }
        assert_eq!(p.floor(), HELD_FLOOR);
        // A Bluetooth link answering in 40 ms: a shot held behind a stall
        // comes 40 ms or so after the ack, and is told as held.
        for _ in 0..LATENCY_SAMPLES {
            p.reply_seen(Some(ms(40)));
        }
        assert_eq!(p.floor(), ms(120));
        assert!(p.held(Some(ms(45))));
        assert!(!p.held(Some(ms(400))));
        // One slow answer among them moves it not.
        p.reply_seen(Some(ms(2000)));
        assert_eq!(p.floor(), ms(120));
        // A link slower than half a second gives no floor beyond that.
        for _ in 0..LATENCY_SAMPLES {
            p.reply_seen(Some(ms(900)));
        }
        assert_eq!(p.floor(), HELD_CEILING);
    }
}
