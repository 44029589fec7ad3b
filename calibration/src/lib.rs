//! `distox-calibration`: computing a DistoX calibration from its G/M
//! readings, with no I/O.
//!
//! A calibration session is a list of [`Reading`]s: the raw int16 values
//! of the accelerometer (G) and the magnetometer (M) for each calibration
//! shot, taken in groups of four (one direction, four rolls). [`compute`]
//! finds, for each sensor, the offset vector and 3×3 matrix that make the
//! calibrated vectors unit long, keep the angle between G and M the same
//! for every shot, and make the shots of a group agree in direction — the
//! linear algorithm PocketTopo uses ([`solve`]), with its grouping rule
//! (the first 16 readings are four groups of four, the rest count one by
//! one), its 1/24000 input scale, its stopping rule and its *delta*; with
//! [`Variant::NonLinear`], also the three non-linear G coefficients that
//! firmware 2.3 and later accept. [`report`] then judges the result: each
//! shot's error in degrees, each group's spread, how much of the sphere
//! of directions the session covers, and a plain [`Verdict`].
//!
//! [`check`] judges fixed coefficients (a device's current ones) on a
//! fresh session the same way, fitting nothing.
//!
//! [`before_trip`] judges the short check a caver makes at the entrance
//! (a mark shot at four rolls, a leg forward and back) against stated
//! tolerances.
//!
//! [`csv`] reads the readings from a text file (`gx,gy,gz,mx,my,mz` a
//! line). The coefficients come out as `distox_protocol`'s
//! [`Coefficients`], which that crate encodes into the block the device
//! stores at 0x8010.
//!
//! This crate does not talk to a device, store readings, or decide when a
//! session is complete; the application does (`hedgehog calibrate`).

#![warn(missing_docs)]

pub mod before_trip;
pub mod csv;
pub mod report;
pub mod solve;

pub use distox_protocol::coefficients::{Coefficients, SensorCoefficients};
pub use report::{Calibration, GroupSpread, ShotError, Verdict};
pub use solve::{Solution, Variant};

/// One calibration shot: the raw sensor values as the device sends them.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Reading {
    /// Accelerometer x, y, z (raw int16).
    pub g: [i16; 3],
    /// Magnetometer x, y, z (raw int16).
    pub m: [i16; 3],
}

/// Readings per group: one direction shot at four rolls.
pub const GROUP_SIZE: usize = 4;

/// The fewest readings [`compute`] accepts: PocketTopo's four leading
/// groups of four.
pub const MIN_READINGS: usize = 16;

/// Why a session cannot be calibrated.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum CalibrationError {
    /// Too few readings for a calibration.
    #[error(
        "{count} calibration readings; a calibration needs at least {needed} (56 is the usual session)"
    )]
    TooFewReadings {
        /// How many there are.
        count: usize,
        /// How many are needed.
        needed: usize,
    },
    /// The readings do not fall into groups of four.
    #[error(
        "{count} calibration readings do not make groups of {GROUP_SIZE}: the last group (from reading {last_group_start}) has {last_group_len}"
    )]
    GroupSize {
        /// How many readings there are.
        count: usize,
        /// 1-based index of the first reading of the short group.
        last_group_start: usize,
        /// How many readings the short group has.
        last_group_len: usize,
    },
    /// The readings do not span three dimensions (every shot in one plane
    /// or one direction), so no matrix fits them.
    #[error("the {sensor} readings do not span three dimensions: shoot in more directions")]
    Degenerate {
        /// "G" or "M".
        sensor: &'static str,
    },
}

/// Computes a calibration from a session's readings and judges it.
///
/// The readings must be in groups of four, at least [`MIN_READINGS`].
pub fn compute(readings: &[Reading], variant: Variant) -> Result<Calibration, CalibrationError> {
    check_session(readings)?;
    let solution = solve::solve(readings, variant)?;
    Ok(report::judge(readings, solution))
}

/// Judges fixed coefficients (a device's current ones) on a fresh
/// session's readings without fitting anything: a *check* calibration.
/// Its delta is PocketTopo's measure of how well they fit these readings.
pub fn check(
    readings: &[Reading],
    coefficients: &Coefficients,
) -> Result<Calibration, CalibrationError> {
    check_session(readings)?;
    Ok(report::judge(
        readings,
        solve::evaluate(readings, coefficients),
    ))
}

/// Checks the count and grouping of a session's readings.
pub fn check_session(readings: &[Reading]) -> Result<(), CalibrationError> {
    let count = readings.len();
    if count < MIN_READINGS {
        return Err(CalibrationError::TooFewReadings {
            count,
            needed: MIN_READINGS,
        });
    }
    let rest = count % GROUP_SIZE;
    if rest != 0 {
        return Err(CalibrationError::GroupSize {
            count,
            last_group_start: count - rest + 1,
            last_group_len: rest,
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn readings(n: usize) -> Vec<Reading> {
        vec![
            Reading {
                g: [1, 2, 3],
                m: [4, 5, 6],
            };
            n
        ]
    }

    #[test]
    fn too_few_readings_is_an_error() {
        assert_eq!(
            check_session(&readings(12)),
            Err(CalibrationError::TooFewReadings {
                count: 12,
                needed: 16
            })
        );
    }

    #[test]
    fn a_short_last_group_is_named() {
        assert_eq!(
            check_session(&readings(18)),
            Err(CalibrationError::GroupSize {
                count: 18,
                last_group_start: 17,
                last_group_len: 2
            })
        );
        assert!(check_session(&readings(20)).is_ok());
    }

    #[test]
    fn identical_readings_are_degenerate_not_a_panic() {
        let e = compute(&readings(16), Variant::Linear).unwrap_err();
        assert!(matches!(e, CalibrationError::Degenerate { .. }), "{e}");
    }
}
