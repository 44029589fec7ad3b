//! What the board measures and computes for a shot: the accelerometer's
//! and magnetometer's vectors in the device's frame for a direction and a
//! roll, the coefficient block in the device's memory applied to them,
//! and the azimuth, inclination, roll, |G|, |M| and dip the firmware
//! computes from the calibrated vectors.
//!
//! The simulated sensors are ideal: a board whose memory holds the identity
//! block reads every shot exactly as it was aimed. Any other block is
//! applied as the firmware applies its calibration — `g = aG·g' + bG`,
//! `m = aM·m + bM`, with `g' = g + diag(g² − ½)·n` for the non-linear
//! terms (\[CN\], as `firmware-notes/README.md` lists it) — so a block that
//! does not belong to these sensors (a deliberately bad calibration,
//! or one computed for another device) turns each reading by an amount
//! that depends on the direction and the roll, as a miscalibrated DistoX
//! does. The block's layout is the documents' (\[CN\], `firmware-notes/
//! distox2-x310.md`, "Coefficient block at 0x8010"): per sensor 12 int16,
//! `bX aXX aXY aXZ bY aYX aYY aYZ bZ aZX aZY aZZ`, offsets × 24000, matrix
//! entries × 16384; then three non-linear bytes `round(n × 2796) − 1`.
//!
//! Frames (Hedgehog's own \[HH\]; the board's axis signs are not in the
//! documents, and only the round trip matters here): the cave's is east,
//! north, up; the device's x axis is the laser's, and the roll turns the
//! y and z axes about it. The accelerometer reads the up vector, the
//! magnetometer the field ([`crate::steel`]: the Earth's, plus a steel
//! object's beside the device).
//!
//! What it does not do: no sensor noise, no temperature, no int16 rounding
//! of the raw vectors (the packets' own rounding of the angles stays).

/// A 3-vector.
pub type V3 = [f64; 3];

fn dot(a: V3, b: V3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn cross(a: V3, b: V3) -> V3 {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn scale(a: V3, k: f64) -> V3 {
    [a[0] * k, a[1] * k, a[2] * k]
}

fn sub(a: V3, b: V3) -> V3 {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn norm(a: V3) -> f64 {
    dot(a, a).sqrt()
}

/// One sensor's calibration: offset and matrix.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensorCoefficients {
    /// Offset.
    pub b: V3,
    /// Matrix, by rows.
    pub a: [V3; 3],
}

/// A coefficient block as the firmware reads it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Coefficients {
    /// The accelerometer's.
    pub g: SensorCoefficients,
    /// The magnetometer's.
    pub m: SensorCoefficients,
    /// The non-linear terms (zero where the block has none).
    pub n: V3,
}

impl Coefficients {
    /// Reads a block of 48 bytes (linear) or more (the non-linear bytes
    /// follow); `None` when it is shorter than 48.
    pub fn decode(block: &[u8]) -> Option<Coefficients> {
        if block.len() < 48 {
            return None;
        }
        let word = |i: usize| f64::from(i16::from_le_bytes([block[2 * i], block[2 * i + 1]]));
        let sensor = |first: usize| {
            let w = |k: usize| word(first + k);
            SensorCoefficients {
                b: [w(0) / 24000.0, w(4) / 24000.0, w(8) / 24000.0],
                a: [
                    [w(1) / 16384.0, w(2) / 16384.0, w(3) / 16384.0],
                    [w(5) / 16384.0, w(6) / 16384.0, w(7) / 16384.0],
                    [w(9) / 16384.0, w(10) / 16384.0, w(11) / 16384.0],
                ],
            }
        };
        let n = if block.len() >= 51 {
            let k = |i: usize| (f64::from(block[48 + i] as i8) + 1.0) / 2796.0;
            [k(0), k(1), k(2)]
        } else {
            [0.0; 3]
        };
        Some(Coefficients {
            g: sensor(0),
            m: sensor(12),
            n,
        })
    }

    /// The block's bytes (48, or 52 with the non-linear bytes and the pad),
    /// each value rounded to its int16.
    pub fn encode(&self, nonlinear: bool) -> Vec<u8> {
        let mut out = Vec::with_capacity(52);
        for s in [self.g, self.m] {
            for row in 0..3 {
                let words = [
                    s.b[row] * 24000.0,
                    s.a[row][0] * 16384.0,
                    s.a[row][1] * 16384.0,
                    s.a[row][2] * 16384.0,
                ];
                for w in words {
                    out.extend((w.round().clamp(-32768.0, 32767.0) as i16).to_le_bytes());
                }
            }
        }
        if nonlinear {
            for k in self.n {
                out.push(((k * 2796.0).round() - 1.0).clamp(-128.0, 127.0) as i8 as u8);
            }
            out.push(0xFF);
        }
        out
    }

    fn apply(s: &SensorCoefficients, v: V3) -> V3 {
        let mut out = s.b;
        for (row, o) in out.iter_mut().enumerate() {
            *o += dot(s.a[row], v);
        }
        out
    }
}

/// A miscalibrated block for these sensors (`hedgehog sim
/// --bad-calibration`): the accelerometer's axes skewed by about 1 %
/// and offset, the magnetometer offset by about 2 % of the field — the
/// kind of error a DistoX shows whose calibration was taken for another
/// board or no longer fits it (a magnetised part), a few degrees. Hedgehog's
/// own values \[HH\].
pub const BAD: Coefficients = Coefficients {
    g: SensorCoefficients {
        b: [0.008, -0.01, 0.005],
        a: [
            [1.0, 0.01, -0.005],
            [0.01, 0.99, 0.008],
            [-0.005, 0.008, 1.01],
        ],
    },
    m: SensorCoefficients {
        b: [0.02, -0.015, 0.01],
        a: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
    },
    n: [0.0; 3],
};

/// What the firmware computes for a shot.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Reading {
    /// Azimuth, degrees from the sensed magnetic north, 0–360.
    pub azimuth_deg: f64,
    /// Inclination, degrees, up positive.
    pub inclination_deg: f64,
    /// Roll, degrees, 0–360.
    pub roll_deg: f64,
    /// |G| of the calibrated vector (1 for an exact calibration).
    pub g: f64,
    /// |M| of the calibrated vector, in units of the Earth's field.
    pub m: f64,
    /// The calibrated field's dip, degrees (negative: pointing down).
    pub dip_deg: f64,
}

/// The device's axes in the cave's frame for a shot aimed along
/// `azimuth_deg`, `inclination_deg` (from the field's north) at roll
/// `roll_deg`: x along the laser, y and z turned about it by the roll.
fn axes(azimuth_deg: f64, inclination_deg: f64, roll_deg: f64) -> [V3; 3] {
    let (az, inc, roll) = (
        azimuth_deg.to_radians(),
        inclination_deg.to_radians(),
        roll_deg.to_radians(),
    );
    let x = [az.sin() * inc.cos(), az.cos() * inc.cos(), inc.sin()];
    // With no roll y is level, to the laser's right; near the vertical,
    // "right" is taken from the azimuth alone.
    let right = [az.cos(), -az.sin(), 0.0];
    let z0 = cross(x, right);
    let (c, s) = (roll.cos(), roll.sin());
    let y = [0, 1, 2].map(|k| right[k] * c + z0[k] * s);
    let z = cross(x, y);
    [x, y, z]
}

/// The sensors' vectors in the device's frame for a shot aimed along
/// `azimuth_deg` (from the Earth's north), `inclination_deg`, at
/// `roll_deg`, in the magnetic field `field` (cave frame, units of the
/// Earth's field): (up, field).
pub fn sensed(azimuth_deg: f64, inclination_deg: f64, roll_deg: f64, field: V3) -> (V3, V3) {
    let [x, y, z] = axes(azimuth_deg, inclination_deg, roll_deg);
    let up = [0.0, 0.0, 1.0];
    let local = |v: V3| [dot(v, x), dot(v, y), dot(v, z)];
    (local(up), local(field))
}

/// What the firmware computes from the sensors' vectors `g` and `m`
/// (device frame) with coefficients `c`.
pub fn compute(c: &Coefficients, g: V3, m: V3) -> Reading {
    let linear = [0, 1, 2].map(|k| g[k] + (g[k] * g[k] - 0.5) * c.n[k]);
    let g = Coefficients::apply(&c.g, linear);
    let m = Coefficients::apply(&c.m, m);
    let up = scale(g, 1.0 / norm(g));
    let north = sub(m, scale(up, dot(m, up)));
    let east = cross(north, up);
    let inclination = up[0].clamp(-1.0, 1.0).asin();
    let azimuth = east[0].atan2(north[0]);
    // y and z components of up: −cos(inc)·(sin roll, cos roll).
    let roll = (-up[1]).atan2(-up[2]);
    Reading {
        azimuth_deg: azimuth.to_degrees().rem_euclid(360.0),
        inclination_deg: inclination.to_degrees(),
        roll_deg: roll.to_degrees().rem_euclid(360.0),
        g: norm(g),
        m: norm(m),
        dip_deg: (dot(m, up) / norm(m)).clamp(-1.0, 1.0).asin().to_degrees(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const IDENTITY: Coefficients = Coefficients {
        g: SensorCoefficients {
            b: [0.0; 3],
            a: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
        },
        m: SensorCoefficients {
            b: [0.0; 3],
            a: [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]],
        },
        n: [0.0; 3],
    };

    fn earth() -> V3 {
        let d = (-62f64).to_radians();
        [0.0, d.cos(), d.sin()]
    }

    fn off(a: f64, b: f64) -> f64 {
        let d = (a - b).rem_euclid(360.0);
        d.min(360.0 - d)
    }

    #[test]
    fn the_identity_block_reads_every_direction_and_roll_as_aimed() {
        for az in [0.0, 37.0, 123.4, 250.0, 359.0] {
            for inc in [-80.0, -30.0, 0.0, 12.5, 75.0] {
                for roll in [0.0, 90.0, 200.0, 300.0] {
                    let (g, m) = sensed(az, inc, roll, earth());
                    let r = compute(&IDENTITY, g, m);
                    assert!(off(r.azimuth_deg, az) < 1e-9, "az {az} {inc} {roll}: {r:?}");
                    assert!((r.inclination_deg - inc).abs() < 1e-9, "{r:?}");
                    assert!(
                        off(r.roll_deg, roll) < 1e-9,
                        "roll {az} {inc} {roll}: {r:?}"
                    );
                    assert!((r.g - 1.0).abs() < 1e-12 && (r.m - 1.0).abs() < 1e-12);
                    assert!((r.dip_deg + 62.0).abs() < 1e-9, "{r:?}");
                }
            }
        }
    }

    #[test]
    fn the_identity_block_is_the_one_the_simulator_starts_with() {
        let block = crate::wire::distox::identity_coefficients(
            crate::wire::distox::Board::X310,
            crate::model::Firmware::new(2, 5),
        );
        assert_eq!(Coefficients::decode(&block), Some(IDENTITY));
        assert_eq!(IDENTITY.encode(true), block);
    }

    #[test]
    fn a_bad_block_reads_one_mark_differently_at_each_roll() {
        let mut az = Vec::new();
        let mut inc = Vec::new();
        for roll in [0.0, 90.0, 180.0, 270.0] {
            let (g, m) = sensed(40.0, 10.0, roll, earth());
            let r = compute(&BAD, g, m);
            az.push(r.azimuth_deg);
            inc.push(r.inclination_deg);
        }
        let spread = |v: &[f64]| {
            v.iter().fold(f64::MIN, |a, &b| a.max(b)) - v.iter().fold(f64::MAX, |a, &b| a.min(b))
        };
        assert!(spread(&az) > 2.0, "{az:?}");
        assert!(spread(&inc) > 0.5, "{inc:?}");
        // The block survives its own encoding to the int16 resolution.
        let back = Coefficients::decode(&BAD.encode(true)).unwrap();
        assert!((back.m.b[0] - 0.02).abs() < 1.0 / 24000.0);
        assert!((back.g.a[0][1] - 0.01).abs() < 1.0 / 16384.0);
    }
}
