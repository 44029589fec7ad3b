//! The guided calibration of the live view: which direction and roll the
//! caver shoots next, how much of the sphere of directions the readings so
//! far cover, and, once the session is complete, its coefficients' delta
//! and verdict (`distox_calibration`, PocketTopo's algorithm).
//!
//! The standard session is 56 readings in 14 groups of four: one direction
//! each, shot at four rolls a quarter turn apart. The directions are the
//! four level ones a quarter turn apart, straight up and straight down,
//! then the eight corners of a cube (four azimuths between the level ones,
//! 35° up and 35° down) — the six face centres and eight corners the field
//! apps' calibration guides name. The level groups come first: PocketTopo
//! takes the first 16 readings as its four groups.
//!
//! It takes the readings the daemon stored and said ([`crate::daemon::Status::Calibration`]),
//! pairing each G packet with the M packet after it. It does not talk to
//! the device or store anything; no egui.

use distox_calibration::{Calibration, Reading, Variant};
use nalgebra::Vector3;

/// Readings in the standard session.
pub const SESSION: usize = 56;

/// One of the session's 14 directions.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Direction {
    /// Azimuth, degrees (from wherever the caver calls north: the device
    /// is not calibrated while it calibrates, so this is a rough aim).
    pub azimuth_deg: f64,
    /// Inclination, degrees.
    pub inclination_deg: f64,
}

impl Direction {
    /// The aim in words.
    pub fn words(&self) -> String {
        match self.inclination_deg {
            i if i >= 89.0 => "straight up".to_string(),
            i if i <= -89.0 => "straight down".to_string(),
            i => {
                let az = self.azimuth_deg;
                let point = [
                    "north",
                    "north-east",
                    "east",
                    "south-east",
                    "south",
                    "south-west",
                    "west",
                    "north-west",
                ][((az / 45.0).round() as usize) % 8];
                if i.abs() < 1.0 {
                    format!("{point} ({az:.0}°), level")
                } else {
                    format!(
                        "{point} ({az:.0}°), {:.0}° {}",
                        i.abs(),
                        if i > 0.0 { "up" } else { "down" }
                    )
                }
            }
        }
    }
}

/// The session's 14 directions, in the order they are shot.
pub fn directions() -> [Direction; 14] {
    let d = |azimuth_deg: f64, inclination_deg: f64| Direction {
        azimuth_deg,
        inclination_deg,
    };
    [
        d(0.0, 0.0),
        d(90.0, 0.0),
        d(180.0, 0.0),
        d(270.0, 0.0),
        d(0.0, 90.0),
        d(0.0, -90.0),
        d(45.0, 35.0),
        d(135.0, 35.0),
        d(225.0, 35.0),
        d(315.0, 35.0),
        d(45.0, -35.0),
        d(135.0, -35.0),
        d(225.0, -35.0),
        d(315.0, -35.0),
    ]
}

/// What the caver shoots next.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Step {
    /// The reading it will be (1-based).
    pub reading: usize,
    /// Its group (1–14) and the group's direction.
    pub group: usize,
    /// The direction.
    pub direction: Direction,
    /// Its roll in the group (1–4).
    pub roll: usize,
}

impl Step {
    /// The step in words.
    pub fn words(&self) -> String {
        let roll = match self.roll {
            1 => "device held as usual".to_string(),
            _ => "rolled a quarter turn further".to_string(),
        };
        format!(
            "reading {} of {SESSION}: group {} of 14, roll {} of 4 — aim {}, {roll}",
            self.reading,
            self.group,
            self.roll,
            self.direction.words()
        )
    }
}

/// A calibration session followed in the live view.
#[derive(Debug, Clone, Default)]
pub struct Guide {
    readings: Vec<Reading>,
    /// A G packet waiting for its M.
    g: Option<[i16; 3]>,
    /// Packets that came out of pairs (an M with no G before it).
    pub unpaired: usize,
    /// The complete session's calibration, computed once (or why not).
    outcome: Option<Result<Calibration, String>>,
}

impl Guide {
    /// A new session.
    pub fn new() -> Guide {
        Guide::default()
    }

    /// Takes a stored calibration packet: `'G'` or `'M'` and its values.
    pub fn take(&mut self, sensor: char, xyz: [i16; 3]) {
        match (sensor, self.g.take()) {
            ('G', None) => self.g = Some(xyz),
            ('G', Some(_)) => {
                self.unpaired += 1;
                self.g = Some(xyz);
            }
            ('M', Some(g)) => {
                self.readings.push(Reading { g, m: xyz });
                if self.readings.len() == SESSION {
                    self.outcome = Some(
                        distox_calibration::compute(&self.readings, Variant::Linear)
                            .map_err(|e| e.to_string()),
                    );
                }
            }
            _ => self.unpaired += 1,
        }
    }

    /// The whole readings so far.
    pub fn readings(&self) -> &[Reading] {
        &self.readings
    }

    /// The next step, while the session is not complete.
    pub fn next(&self) -> Option<Step> {
        let n = self.readings.len();
        (n < SESSION).then(|| Step {
            reading: n + 1,
            group: n / 4 + 1,
            direction: directions()[n / 4],
            roll: n % 4 + 1,
        })
    }

    /// The groups complete so far.
    pub fn groups_done(&self) -> usize {
        self.readings.len() / 4
    }

    /// Percent of the sphere the G directions so far cover (as the
    /// session's report counts it).
    pub fn coverage(&self) -> f64 {
        let g: Vec<Vector3<f64>> = self
            .readings
            .iter()
            .map(|r| Vector3::new(r.g[0] as f64, r.g[1] as f64, r.g[2] as f64))
            .filter(|v| v.norm() > 0.0)
            .collect();
        distox_calibration::report::coverage(&g)
    }

    /// The session's coefficients and verdict (PocketTopo's linear
    /// algorithm on its first 56 readings), once it is complete; readings
    /// after those are kept but change nothing.
    pub fn result(&self) -> Option<&Result<Calibration, String>> {
        self.outcome.as_ref()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_steps_go_through_fourteen_directions_at_four_rolls() {
        let mut g = Guide::new();
        let first = g.next().unwrap();
        assert_eq!((first.reading, first.group, first.roll), (1, 1, 1));
        assert!(
            first.words().contains("aim north (0°), level"),
            "{}",
            first.words()
        );
        for k in 0..21 {
            g.take('G', [1000 + k, 0, 0]);
            g.take('M', [0, 1000, k]);
        }
        let s = g.next().unwrap();
        // Reading 22: group 6 (straight down), its second roll.
        assert_eq!((s.reading, s.group, s.roll), (22, 6, 2));
        assert!(
            s.words().contains("straight down, rolled a quarter turn"),
            "{}",
            s.words()
        );
        assert_eq!(g.groups_done(), 5);
        assert!(g.result().is_none());
        assert_eq!(directions()[13].words(), "north-west (315°), 35° down");
    }

    #[test]
    fn packets_out_of_pairs_are_counted_not_paired() {
        let mut g = Guide::new();
        g.take('M', [1, 2, 3]);
        g.take('G', [1, 0, 0]);
        g.take('G', [2, 0, 0]);
        g.take('M', [0, 1, 0]);
        assert_eq!(g.unpaired, 2);
        assert_eq!(
            g.readings(),
            &[Reading {
                g: [2, 0, 0],
                m: [0, 1, 0]
            }]
        );
    }

    #[test]
    fn a_complete_session_of_real_readings_gives_pockettopos_delta() {
        let text = include_str!("../../testdata/calibration/set1.csv");
        let readings = distox_calibration::csv::read(text).unwrap();
        let mut g = Guide::new();
        for r in &readings {
            g.take('G', r.g);
            g.take('M', r.m);
        }
        assert!(g.next().is_none());
        // PocketTopo's figure on these readings (testdata/SOURCES.md).
        let c = g.result().unwrap().as_ref().unwrap();
        assert!(
            (c.solution.delta - 0.603272).abs() < 1e-4,
            "{}",
            c.solution.delta
        );
        assert!(g.coverage() > 50.0, "{}", g.coverage());
    }
}
