//! A shot taken beside a piece of steel: what the device then reads.
//!
//! The DistoX measures the azimuth against the horizontal part of the
//! magnetic field it senses, and the X310 family reports that field's
//! magnitude |M| and its dip in the vector packet (\[ID2\]; dip 0 at the
//! magnetic equator and negative in the northern hemisphere,
//! `firmware-notes/simulator.md`). A steel object held still beside the
//! device — a ladder at the station, a karabiner, a lamp — adds its own
//! field to the Earth's. Modelled here as a fixed addition in the cave's
//! frame, so the field the device senses is `earth + steel`: its magnitude
//! and dip change, and its horizontal part turns, which turns every
//! azimuth read by the same angle. Hedgehog's own model \[HH\]: no device
//! document describes it; it is the plain vector sum.
//!
//! What it does not do: no field that changes with the device's
//! orientation (steel carried on the caver), no effect on G or on the
//! distance.

use crate::scenario::ScenarioShot;

/// |M| of every simulated shot (unitless, as the vector packet carries it
/// \[ID2\]).
pub const ABS_M: u16 = 14500;
/// The Earth's dip where the simulated cave is, degrees (a northern
/// cave's: negative \[ID2\]).
pub const DIP_DEG: f64 = -62.0;

/// What the steel adds to the Earth's field, as a share of the Earth's
/// field's magnitude along (east, north, up): about a tenth of the
/// Earth's field, level, across and along the magnetic north.
pub const STEEL: [f64; 3] = [0.08, 0.05, 0.0];

/// The Earth's field in the cave's frame (east, north, up), of magnitude 1.
fn earth() -> [f64; 3] {
    let dip = DIP_DEG.to_radians();
    [0.0, dip.cos(), dip.sin()]
}

/// What a device beside the steel reads instead of `s`, with the |M| and
/// dip (degrees) of its vector packet.
pub fn near_steel(s: &ScenarioShot) -> (ScenarioShot, u16, f64) {
    let e = earth();
    let m = [e[0] + STEEL[0], e[1] + STEEL[1], e[2] + STEEL[2]];
    let magnitude = (m[0] * m[0] + m[1] * m[1] + m[2] * m[2]).sqrt();
    let horizontal = (m[0] * m[0] + m[1] * m[1]).sqrt();
    let dip = m[2].atan2(horizontal).to_degrees();
    // The sensed north lies this many degrees east of the Earth's; an
    // azimuth measured from it reads that much less.
    let turn = m[0].atan2(m[1]).to_degrees();
    let mut read = s.clone();
    read.azimuth_deg = (s.azimuth_deg - turn).rem_euclid(360.0);
    let abs_m = (f64::from(ABS_M) * magnitude).round() as u16;
    (read, abs_m, dip)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn steel_beside_the_device_changes_the_field_it_reads_and_turns_the_azimuth() {
        let s = ScenarioShot::splay("1", 3.0, 10.0, 5.0);
        let (read, abs_m, dip) = near_steel(&s);
        // earth (0, cos 62°, −sin 62°) + steel = (0.08, 0.5195, −0.8829):
        // magnitude 1.0275, dip atan2(−0.8829, 0.5256) = −59.24°.
        assert!(
            (f64::from(abs_m) / f64::from(ABS_M) - 1.0275).abs() < 1e-3,
            "{abs_m}"
        );
        assert!((dip - (-59.24)).abs() < 0.01, "{dip}");
        // North turned atan2(0.08, 0.5195) = 8.75° east: 10° reads 1.25°.
        assert!(
            (read.azimuth_deg - 1.245).abs() < 0.01,
            "{}",
            read.azimuth_deg
        );
        assert_eq!(read.distance_m, s.distance_m);
        assert_eq!(read.inclination_deg, s.inclination_deg);
    }
}
