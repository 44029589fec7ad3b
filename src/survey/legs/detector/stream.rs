//! What the leg detector reads from the stream of recent shots: the pace
//! the button is pressed at for legs (noted and forgotten leg by leg), the
//! steps and intervals between recent shots, and from them the stream's
//! [`Context`] (sweep or not, the jump that breaks it, cadence, longest
//! pause) before a run.
//!
//! It decides nothing: the detector ([`super::LegDetector`]) weighs these
//! with the signs of `legs/signs.rs` and makes the decisions.

use crate::survey::legs::DetectorShot;
use crate::survey::legs::signs::{
    CADENCE_INTERVALS, Context, HAND_PACE_RATIO, JUMP_MIN_DEG, LONGEST_INTERVALS, PACE_LEGS,
    RESOLVED_CADENCE_S, SWEEP_MEDIAN_DEG, SWEEP_STEPS, Seen, angle_deg, interval, median,
};

use super::LegDetector;

impl LegDetector {
    /// The median interval between the presses of recent legs, seconds,
    /// once two legs have shown it.
    fn press_pace_s(&self) -> Option<f64> {
        if self.press_intervals.len() < 2 {
            return None;
        }
        let mut v: Vec<f64> = self
            .press_intervals
            .iter()
            .flat_map(|(_, iv)| iv.iter().copied())
            .collect();
        median(&mut v).filter(|c| *c >= RESOLVED_CADENCE_S)
    }

    /// Whether shots `cadence_s` apart come at the pace of hand presses
    /// (no scan fires that slowly next to the legs of this stream).
    pub(super) fn at_hand_pace(&self, cadence_s: Option<f64>) -> bool {
        match (cadence_s, self.press_pace_s()) {
            (Some(c), Some(p)) => c >= HAND_PACE_RATIO * p,
            _ => false,
        }
    }

    pub(super) fn note_presses(&mut self, run: &[DetectorShot]) {
        let ids: Vec<i64> = run.iter().map(|r| r.id).collect();
        self.press_intervals.retain(|(i, _)| *i != ids);
        // A press the device held until the logger's ack keeps the logger's
        // pace, not the surveyor's: such a run gives no press pace.
        let iv: Vec<f64> = run
            .windows(2)
            .filter(|w| !w[1].held)
            .filter_map(|w| interval(w[0].at_s, w[1].at_s))
            .collect();
        if iv.len() + 1 == run.len() {
            self.press_intervals.push_back((ids, iv));
        }
        while self.press_intervals.len() > PACE_LEGS {
            self.press_intervals.pop_front();
        }
    }

    pub(super) fn forget_presses(&mut self, run: &[i64]) {
        self.press_intervals.retain(|(i, _)| i.as_slice() != run);
        if self
            .fresh_leg
            .as_ref()
            .is_some_and(|f| f.run.iter().map(|r| r.id).eq(run.iter().copied()))
        {
            self.fresh_leg = None;
        }
    }

    /// The steps between consecutive directions of the last `n + 1`
    /// remembered shots before `skip_last` of them.
    pub(super) fn steps(&self, skip_last: usize, n: usize) -> Vec<f64> {
        let end = self.recent.len().saturating_sub(skip_last);
        let start = end.saturating_sub(n + 1);
        let v: Vec<&Seen> = self.recent.range(start..end).collect();
        v.windows(2)
            .filter(|w| !w[1].gap_before)
            .map(|w| angle_deg(w[0].dir, w[1].dir))
            .collect()
    }

    /// The intervals between the last `n + 1` remembered shots before
    /// `skip_last` of them (none across a forgotten leg), each with the
    /// shots it runs between.
    fn timed_intervals(&self, skip_last: usize, n: usize) -> Vec<(Seen, Seen, f64)> {
        let end = self.recent.len().saturating_sub(skip_last);
        let start = end.saturating_sub(n + 1);
        let v: Vec<&Seen> = self.recent.range(start..end).collect();
        v.windows(2)
            .filter(|w| !w[1].gap_before)
            .filter_map(|w| Some((*w[0], *w[1], interval(w[0].at_s, w[1].at_s)?)))
            .collect()
    }

    /// The intervals the stream's cadence is taken from, before the last
    /// `skip_last` remembered shots: the newest [`CADENCE_INTERVALS`] of
    /// the last [`LONGEST_INTERVALS`] that are no part of a burst (between
    /// two shots the device held: `cadence_interval`). A burst of held
    /// shots after a stall of the logger comes at the logger's pace, and
    /// would pull the cadence down to its milliseconds. When fewer than
    /// half of [`CADENCE_INTERVALS`] are left, the logger has paced the
    /// stream for a while (its backlog drains no faster than it takes
    /// shots), and the newest intervals as they came are the cadence, as
    /// with no held shots: the held shots give no sign of time all the
    /// same, and the free ones (a pause, the presses of a leg) are
    /// measured by the pace the stream had.
    pub(super) fn cadence_intervals(&self, skip_last: usize) -> Vec<f64> {
        let all = self.timed_intervals(skip_last, LONGEST_INTERVALS);
        let mut kept: Vec<f64> = all
            .iter()
            .rev()
            .filter(|(a, b, _)| !(a.held && b.held))
            .map(|(_, _, g)| *g)
            .take(CADENCE_INTERVALS)
            .collect();
        if 2 * kept.len() < CADENCE_INTERVALS.min(all.len()) {
            kept = all
                .iter()
                .rev()
                .map(|(_, _, g)| *g)
                .take(CADENCE_INTERVALS)
                .collect();
        }
        kept.reverse();
        kept
    }

    /// The stream before the last `skip_last` remembered shots.
    pub(super) fn context(&self, skip_last: usize) -> Context {
        let mut steps = self.steps(skip_last, SWEEP_STEPS);
        let m = if steps.len() >= SWEEP_STEPS - 2 {
            median(&mut steps)
        } else {
            None
        };
        // The longest a pause must stand out from, from the free intervals
        // too: a stall of the logger is no pause of the surveyor's. (A
        // cadence needs free intervals, so there are some when it counts.)
        let mut iv = self.cadence_intervals(skip_last);
        let cadence = median(&mut iv).filter(|c| *c >= RESOLVED_CADENCE_S);
        let longest = self
            .timed_intervals(skip_last, LONGEST_INTERVALS)
            .into_iter()
            .filter(|(_, b, _)| !b.held)
            .map(|(_, _, g)| g)
            .reduce(f64::max);
        Context {
            // Splays pressed one by one around a passage can step like a
            // sweep; they come at the pace of the legs' presses, a scan
            // much faster.
            sweep: m.is_some_and(|m| m <= SWEEP_MEDIAN_DEG) && !self.at_hand_pace(cadence),
            jump_deg: m.map_or(JUMP_MIN_DEG, |m| (3.0 * m).max(JUMP_MIN_DEG)),
            cadence_s: cadence,
            longest_s: longest,
        }
    }
}
