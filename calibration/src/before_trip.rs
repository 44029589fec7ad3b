//! The check before a trip: whether the device's calibration still holds,
//! from six survey shots a caver takes at the entrance (Perne, "DistoX
//! calibration tools and the need for calibration checking", Acta
//! Carsologica 2020: a shot measured several times at different rolls, and
//! a back shot). A calibration that does not fit the device turns each
//! reading by an amount that depends on the direction and the roll, so
//!
//! - a mark shot at four rolls a quarter turn apart reads four different
//!   directions (steps 1–4; the *roll spread*: the largest angle between a
//!   shot and the four's mean direction), and
//! - a leg shot forward and back does not read as one line reversed
//!   (steps 5 and 6; the *forward/back disagreement*: the angle between
//!   the forward direction and the back one reversed).
//!
//! Each is judged against a stated tolerance ([`Tolerances`]), and the
//! result is said in words a caver acts on. Hedgehog's default tolerances
//! are 0.5° for the roll spread (a good DistoX2 calibration's shots agree
//! to a few tenths of a degree, aiming at a mark by hand adds about 0.1°)
//! and 1.0° for forward and back (two shots' errors, and two aims).
//!
//! What it does not do: it fits no coefficients (that is a calibration,
//! [`crate::compute`]), and it does not judge the distance (the laser's,
//! not the calibration's); it reports the forward and back distances.

/// How many shots the procedure takes.
pub const SHOTS: usize = 6;

/// One shot of the procedure as the device read it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CheckReading {
    /// Distance, metres.
    pub distance_m: f64,
    /// Azimuth, degrees.
    pub azimuth_deg: f64,
    /// Inclination, degrees.
    pub inclination_deg: f64,
    /// Roll, degrees; `None` where the device sends none.
    pub roll_deg: Option<f64>,
}

/// How far the shots may disagree, degrees.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tolerances {
    /// The largest angle between a shot of the mark and the four's mean.
    pub roll_deg: f64,
    /// The angle between the forward shot and the back one reversed.
    pub back_deg: f64,
}

impl Default for Tolerances {
    fn default() -> Self {
        Tolerances {
            roll_deg: 0.5,
            back_deg: 1.0,
        }
    }
}

/// Why the shots are no check.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum CheckError {
    /// Not the procedure's six shots.
    #[error(
        "{count} shots; the check before a trip is {SHOTS}: the mark at four rolls, the leg forward and back"
    )]
    Count {
        /// How many there are.
        count: usize,
    },
    /// A reading that is not a number.
    #[error("shot {step}: the device sent no number (distance, azimuth or inclination)")]
    NotANumber {
        /// The shot's step, 1-based.
        step: usize,
    },
    /// The mark's shots were not rolled: their rolls lie within a quarter
    /// turn of each other, so they test nothing the calibration does.
    #[error(
        "the mark's four shots were taken at rolls within {span:.0}° of each other; turn the device a quarter turn between them and check again"
    )]
    NotRolled {
        /// The smallest arc holding all four rolls, degrees.
        span: f64,
    },
}

/// What the check found.
#[derive(Debug, Clone, PartialEq)]
pub struct BeforeTrip {
    /// The largest angle between a shot of the mark and the four's mean
    /// direction, degrees.
    pub roll_spread_deg: f64,
    /// Which shot of the mark that is (1–4).
    pub roll_worst: usize,
    /// The smallest arc holding the mark's four rolls, degrees (`None`
    /// where the device sends no roll).
    pub roll_span_deg: Option<f64>,
    /// The angle between the forward shot and the back one reversed,
    /// degrees.
    pub back_deg: f64,
    /// The back shot's azimuth minus the forward's reversed, degrees
    /// (−180–180).
    pub back_azimuth_deg: f64,
    /// The back shot's inclination plus the forward's, degrees.
    pub back_inclination_deg: f64,
    /// The forward and back distances, metres.
    pub distances_m: (f64, f64),
    /// The tolerances judged against.
    pub tolerances: Tolerances,
}

impl BeforeTrip {
    /// Whether the roll spread is within its tolerance.
    pub fn rolls_agree(&self) -> bool {
        self.roll_spread_deg <= self.tolerances.roll_deg
    }

    /// Whether forward and back agree within their tolerance.
    pub fn back_agrees(&self) -> bool {
        self.back_deg <= self.tolerances.back_deg
    }

    /// Whether the calibration holds.
    pub fn passed(&self) -> bool {
        self.rolls_agree() && self.back_agrees()
    }

    /// The result in words: what to do first, then each figure against its
    /// tolerance.
    pub fn words(&self) -> Vec<String> {
        let t = &self.tolerances;
        let mut out = vec![if self.passed() {
            "the calibration holds: survey on".to_string()
        } else {
            "recalibrate before surveying: this device's calibration does not fit it (readings would be off by degrees)".to_string()
        }];
        out.push(format!(
            "the mark at four rolls: {} by up to {:.2}° (shot {}; tolerance {}°)",
            if self.rolls_agree() {
                "agree"
            } else {
                "DISAGREE"
            },
            self.roll_spread_deg,
            self.roll_worst,
            t.roll_deg
        ));
        out.push(format!(
            "the leg forward and back: {} by {:.2}° (azimuth {:+.2}°, inclination {:+.2}°; tolerance {}°); distances {:.3} m and {:.3} m",
            if self.back_agrees() { "agree" } else { "DISAGREE" },
            self.back_deg,
            self.back_azimuth_deg,
            self.back_inclination_deg,
            t.back_deg,
            self.distances_m.0,
            self.distances_m.1
        ));
        out
    }
}

fn unit(azimuth_deg: f64, inclination_deg: f64) -> [f64; 3] {
    let (a, i) = (azimuth_deg.to_radians(), inclination_deg.to_radians());
    [a.sin() * i.cos(), a.cos() * i.cos(), i.sin()]
}

fn angle_deg(a: [f64; 3], b: [f64; 3]) -> f64 {
    let dot: f64 = (0..3).map(|k| a[k] * b[k]).sum();
    let cross = [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ];
    let sin = cross.iter().map(|c| c * c).sum::<f64>().sqrt();
    sin.atan2(dot).to_degrees()
}

/// The smallest arc (degrees) that holds every angle of `rolls`.
fn arc(rolls: &[f64]) -> f64 {
    let mut r: Vec<f64> = rolls.iter().map(|x| x.rem_euclid(360.0)).collect();
    r.sort_by(f64::total_cmp);
    let widest_gap = (0..r.len())
        .map(|k| {
            let next = if k + 1 < r.len() {
                r[k + 1]
            } else {
                r[0] + 360.0
            };
            next - r[k]
        })
        .fold(0.0, f64::max);
    360.0 - widest_gap
}

/// Judges the six shots of the procedure against `tolerances`.
pub fn judge(shots: &[CheckReading], tolerances: Tolerances) -> Result<BeforeTrip, CheckError> {
    if shots.len() != SHOTS {
        return Err(CheckError::Count { count: shots.len() });
    }
    for (k, s) in shots.iter().enumerate() {
        if ![s.distance_m, s.azimuth_deg, s.inclination_deg]
            .iter()
            .all(|v| v.is_finite())
        {
            return Err(CheckError::NotANumber { step: k + 1 });
        }
    }
    let mark = &shots[..4];
    let rolls: Option<Vec<f64>> = mark.iter().map(|s| s.roll_deg).collect();
    let roll_span_deg = rolls.as_deref().map(arc);
    if let Some(span) = roll_span_deg
        && span < 90.0
    {
        return Err(CheckError::NotRolled { span });
    }
    let dirs: Vec<[f64; 3]> = mark
        .iter()
        .map(|s| unit(s.azimuth_deg, s.inclination_deg))
        .collect();
    let sum = dirs
        .iter()
        .fold([0.0; 3], |a, d| [a[0] + d[0], a[1] + d[1], a[2] + d[2]]);
    let (roll_worst, roll_spread_deg) =
        dirs.iter()
            .map(|d| angle_deg(*d, sum))
            .enumerate()
            .fold(
                (1, 0.0),
                |best, (k, a)| if a > best.1 { (k + 1, a) } else { best },
            );
    let (fwd, back) = (shots[4], shots[5]);
    let reversed = unit(fwd.azimuth_deg + 180.0, -fwd.inclination_deg);
    let back_deg = angle_deg(unit(back.azimuth_deg, back.inclination_deg), reversed);
    let back_azimuth_deg = (back.azimuth_deg - fwd.azimuth_deg).rem_euclid(360.0) - 180.0;
    Ok(BeforeTrip {
        roll_spread_deg,
        roll_worst,
        roll_span_deg,
        back_deg,
        back_azimuth_deg,
        back_inclination_deg: back.inclination_deg + fwd.inclination_deg,
        distances_m: (fwd.distance_m, back.distance_m),
        tolerances,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn shot(d: f64, az: f64, inc: f64, roll: f64) -> CheckReading {
        CheckReading {
            distance_m: d,
            azimuth_deg: az,
            inclination_deg: inc,
            roll_deg: Some(roll),
        }
    }

    #[test]
    fn a_device_that_reads_alike_passes() {
        let shots = [
            shot(6.2, 40.0, 10.0, 0.0),
            shot(6.2, 40.1, 10.0, 90.0),
            shot(6.2, 39.95, 10.05, 180.0),
            shot(6.2, 40.0, 9.95, 270.0),
            shot(8.5, 125.0, -6.0, 20.0),
            shot(8.51, 305.3, 6.1, 200.0),
        ];
        let r = judge(&shots, Tolerances::default()).unwrap();
        assert!(r.passed(), "{r:?}");
        // Shot 2 is 0.1° of azimuth off the others at 10° up: 0.0985° of
        // arc, about three quarters of it from the mean.
        assert_eq!(r.roll_worst, 2);
        assert!(r.roll_spread_deg > 0.05 && r.roll_spread_deg < 0.1, "{r:?}");
        // Back 0.3° of azimuth (at 6°: 0.298°) and 0.1° of inclination off.
        assert!((r.back_azimuth_deg - 0.3).abs() < 1e-9, "{r:?}");
        assert!((r.back_inclination_deg - 0.1).abs() < 1e-9, "{r:?}");
        let expect = (0.3f64 * 6f64.to_radians().cos()).hypot(0.1);
        assert!(
            (r.back_deg - expect).abs() < 2e-3,
            "{} {expect}",
            r.back_deg
        );
        assert_eq!(r.roll_span_deg, Some(270.0));
        assert!(r.words()[0].contains("survey on"), "{:?}", r.words());
    }

    #[test]
    fn a_device_whose_readings_turn_with_the_roll_is_told_to_recalibrate() {
        let shots = [
            shot(6.2, 40.0, 10.0, 0.0),
            shot(6.2, 42.0, 10.4, 90.0),
            shot(6.2, 40.2, 10.9, 180.0),
            shot(6.2, 38.5, 10.2, 270.0),
            shot(8.5, 125.0, -6.0, 20.0),
            shot(8.5, 302.0, 7.5, 200.0),
        ];
        let r = judge(&shots, Tolerances::default()).unwrap();
        assert!(!r.passed());
        assert!(!r.rolls_agree() && !r.back_agrees(), "{r:?}");
        let w = r.words();
        assert!(w[0].starts_with("recalibrate before surveying"), "{w:?}");
        assert!(
            w[1].contains("DISAGREE") && w[1].contains("tolerance 0.5°"),
            "{w:?}"
        );
        assert!(
            w[2].contains("DISAGREE") && w[2].contains("azimuth -3.00°"),
            "{w:?}"
        );
        // A looser tolerance passes the same shots.
        let loose = Tolerances {
            roll_deg: 5.0,
            back_deg: 5.0,
        };
        assert!(judge(&shots, loose).unwrap().passed());
    }

    #[test]
    fn shots_that_are_no_check_are_refused() {
        let good = [
            shot(6.2, 40.0, 10.0, 0.0),
            shot(6.2, 40.0, 10.0, 90.0),
            shot(6.2, 40.0, 10.0, 180.0),
            shot(6.2, 40.0, 10.0, 270.0),
            shot(8.5, 125.0, -6.0, 20.0),
            shot(8.5, 305.0, 6.0, 200.0),
        ];
        let t = Tolerances::default();
        assert_eq!(judge(&good[..5], t), Err(CheckError::Count { count: 5 }));
        let mut nan = good;
        nan[4].distance_m = f64::NAN;
        assert_eq!(judge(&nan, t), Err(CheckError::NotANumber { step: 5 }));
        // Rolls 350°, 10°, 20°, 30°: within 40° of each other.
        let mut unrolled = good;
        for (s, r) in unrolled.iter_mut().zip([350.0, 10.0, 20.0, 30.0]) {
            s.roll_deg = Some(r);
        }
        match judge(&unrolled, t) {
            Err(CheckError::NotRolled { span }) => assert!((span - 40.0).abs() < 1e-9),
            other => panic!("{other:?}"),
        }
        // A device with no roll is judged on the directions alone.
        let mut no_roll = good;
        for s in &mut no_roll {
            s.roll_deg = None;
        }
        let r = judge(&no_roll, t).unwrap();
        assert_eq!(r.roll_span_deg, None);
        assert!(r.passed());
    }
}
