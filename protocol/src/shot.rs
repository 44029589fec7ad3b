//! The shot: one measurement as any supported device delivers it.
//!
//! Every codec (classic, DistoX-BLE, SAP5, SAP6, BRIC) produces the same
//! [`Shot`], keeping the bytes it came from and the values as sent
//! (integers for the DistoX family, floats for SAP6 and BRIC). Conversions
//! to metres and degrees are methods. Whether a shot is a leg or a splay is
//! not known here: that is the survey model's decision. [`reading_vector`]
//! is the one place a distance, azimuth and inclination become a vector,
//! and [`unit_direction`] (the same formula at distance 1) the one place
//! an azimuth and inclination become a unit direction: the app's survey
//! model, leg detection's signs and the live view's aim words all use
//! them.

use crate::model::DeviceModel;
use crate::packet::{Measurement, Vector};

/// A shot as received.
#[derive(Debug, Clone, PartialEq)]
pub struct Shot {
    /// The device family that sent it.
    pub model: DeviceModel,
    /// The bytes it arrived in, exactly (for the classic link the
    /// measurement packet; the vector arrives as its own event).
    pub raw: Vec<u8>,
    /// The values as sent.
    pub reading: Reading,
}

/// The values of a shot, in the device's own representation.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub enum Reading {
    /// DistoX family: raw integers. The vector is present when the framing
    /// carries it with the measurement (DistoX-BLE); on the classic X310 it
    /// follows as [`crate::link::Event::Vector`].
    Distox {
        /// The measurement packet.
        measurement: Measurement,
        /// The vector packet, if it came with the measurement.
        vector: Option<Vector>,
    },
    /// SAP6 / DiscoX: single-precision floats as sent.
    Sap6 {
        /// Sequence bit (0 or 1).
        seq: u8,
        /// Azimuth in degrees.
        azimuth_deg: f32,
        /// Inclination in degrees.
        inclination_deg: f32,
        /// Roll in degrees.
        roll_deg: f32,
        /// Distance in metres.
        distance_m: f32,
    },
    /// BRIC4 / BRIC5: the primary record, with the metadata when it came.
    Bric(crate::ble::bric::BricShot),
}

/// Why a shot is suspect. Suspect shots are kept and acknowledged like any
/// other, and shown to the surveyor.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum Suspect {
    /// The inclination lies outside ±90° (raw strictly between 0x4000 and
    /// 0xC000 as unsigned).
    InclinationOutOfRange,
    /// A value is not a finite number (float framings).
    NotFinite,
    /// The BRIC reported an error code with the shot.
    DeviceError(u8),
}

impl Shot {
    /// Distance in metres.
    pub fn distance_m(&self) -> f64 {
        match &self.reading {
            Reading::Distox { measurement, .. } => measurement.distance_m(self.model),
            Reading::Sap6 { distance_m, .. } => *distance_m as f64,
            Reading::Bric(b) => b.distance_m as f64,
        }
    }

    /// Azimuth in degrees as read (no declination applied).
    pub fn azimuth_deg(&self) -> f64 {
        match &self.reading {
            Reading::Distox { measurement, .. } => measurement.azimuth_deg(),
            Reading::Sap6 { azimuth_deg, .. } => *azimuth_deg as f64,
            Reading::Bric(b) => b.azimuth_deg as f64,
        }
    }

    /// Inclination in degrees.
    pub fn inclination_deg(&self) -> f64 {
        match &self.reading {
            Reading::Distox { measurement, .. } => measurement.inclination_deg(),
            Reading::Sap6 {
                inclination_deg, ..
            } => *inclination_deg as f64,
            Reading::Bric(b) => b.inclination_deg as f64,
        }
    }

    /// Roll in degrees, when the device sends one. On a classic X310 this is
    /// the coarse roll until the vector arrives: use
    /// [`Shot::roll_deg_with`] then. A SAP5 sends none (its byte 7 is
    /// always 0, `firmware-notes/sap5.md`), so its roll is `None`, not 0°.
    pub fn roll_deg(&self) -> Option<f64> {
        match &self.reading {
            Reading::Distox { .. } if self.model == DeviceModel::Sap5 => None,
            Reading::Distox {
                measurement,
                vector,
            } => Some(
                self.model
                    .roll_deg(measurement.roll_raw, vector.map(|v| v.roll_low_raw)),
            ),
            Reading::Sap6 { roll_deg, .. } => Some(*roll_deg as f64),
            Reading::Bric(b) => b.metadata.map(|m| m.roll_deg as f64),
        }
    }

    /// Roll in degrees with a vector that arrived separately.
    pub fn roll_deg_with(&self, vector: &Vector) -> Option<f64> {
        match &self.reading {
            Reading::Distox { measurement, .. } => Some(
                self.model
                    .roll_deg(measurement.roll_raw, Some(vector.roll_low_raw)),
            ),
            _ => self.roll_deg(),
        }
    }

    /// The vector that came with the measurement, if any.
    pub fn vector(&self) -> Option<&Vector> {
        match &self.reading {
            Reading::Distox { vector, .. } => vector.as_ref(),
            _ => None,
        }
    }

    /// The reasons this shot is suspect (empty when it is not).
    pub fn suspect(&self) -> Vec<Suspect> {
        let mut out = Vec::new();
        match &self.reading {
            Reading::Distox { measurement, .. } => {
                if measurement.inclination_out_of_range() {
                    out.push(Suspect::InclinationOutOfRange);
                }
            }
            Reading::Sap6 {
                azimuth_deg,
                inclination_deg,
                roll_deg,
                distance_m,
                ..
            } => {
                if ![azimuth_deg, inclination_deg, roll_deg, distance_m]
                    .iter()
                    .all(|v| v.is_finite())
                {
                    out.push(Suspect::NotFinite);
                } else if inclination_deg.abs() > 90.0 {
                    out.push(Suspect::InclinationOutOfRange);
                }
            }
            Reading::Bric(b) => {
                if ![b.distance_m, b.azimuth_deg, b.inclination_deg]
                    .iter()
                    .all(|v| v.is_finite())
                {
                    out.push(Suspect::NotFinite);
                } else if b.inclination_deg.abs() > 90.0 {
                    out.push(Suspect::InclinationOutOfRange);
                }
                if let Some(e) = b.errors {
                    for (code, _, _) in e.errors {
                        if code != 0 {
                            out.push(Suspect::DeviceError(code));
                        }
                    }
                }
            }
        }
        out
    }
}

/// The vector a reading describes, metres east, north, up: `distance_m`
/// along azimuth `azimuth_deg` (degrees clockwise from north, as given: add
/// any declination first) and inclination `inclination_deg` (degrees, up
/// positive). With `distance_m` 1 it is the unit direction.
pub fn reading_vector(distance_m: f64, azimuth_deg: f64, inclination_deg: f64) -> [f64; 3] {
    let az = azimuth_deg.to_radians();
    let inc = inclination_deg.to_radians();
    let h = distance_m * inc.cos();
    [h * az.sin(), h * az.cos(), distance_m * inc.sin()]
}

/// The unit direction of azimuth `azimuth_deg` and inclination
/// `inclination_deg` (degrees, as [`reading_vector`] takes them: add any
/// declination first), east, north, up: [`reading_vector`] at distance 1,
/// the same numbers bit for bit (`1.0 * x` is `x`).
pub fn unit_direction(azimuth_deg: f64, inclination_deg: f64) -> [f64; 3] {
    reading_vector(1.0, azimuth_deg, inclination_deg)
}

#[cfg(test)]
mod direction_tests {
    use super::*;

    #[test]
    fn a_unit_direction_points_east_north_up_and_has_length_one() {
        let close = |a: [f64; 3], b: [f64; 3]| (0..3).all(|k| (a[k] - b[k]).abs() < 1e-12);
        assert!(close(unit_direction(0.0, 0.0), [0.0, 1.0, 0.0]), "north");
        assert!(close(unit_direction(90.0, 0.0), [1.0, 0.0, 0.0]), "east");
        assert!(close(unit_direction(180.0, 0.0), [0.0, -1.0, 0.0]), "south");
        assert!(close(unit_direction(123.0, 90.0), [0.0, 0.0, 1.0]), "up");
        assert!(close(unit_direction(7.0, -90.0), [0.0, 0.0, -1.0]), "down");
        for (a, i) in [(12.5, 33.0), (271.0, -48.25), (359.9, 89.0)] {
            let d = unit_direction(a, i);
            let len = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
            assert!((len - 1.0).abs() < 1e-12, "{a} {i}: {len}");
            // The textbook form, written out: the bits leg detection and
            // the aim words computed before they shared this function.
            let (ar, ir) = (f64::to_radians(a), f64::to_radians(i));
            assert_eq!(d, [ir.cos() * ar.sin(), ir.cos() * ar.cos(), ir.sin()]);
            let v = reading_vector(4.5, a, i);
            assert!(close(v, d.map(|c| 4.5 * c)), "{v:?} {d:?}");
        }
    }
}
