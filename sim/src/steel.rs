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
//! What the device makes of that field is [`crate::sensors`]'s.
//!
//! What it does not do: no field that changes with the device's
//! orientation (steel carried on the caver), no effect on G or on the
//! distance.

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

/// The field the device senses, in the cave's frame (east, north, up), in
/// units of the Earth's field: the Earth's, plus the steel's when
/// `near_steel`.
pub fn field(near_steel: bool) -> [f64; 3] {
    let dip = DIP_DEG.to_radians();
    let earth = [0.0, dip.cos(), dip.sin()];
    if near_steel {
        [0, 1, 2].map(|k| earth[k] + STEEL[k])
    } else {
        earth
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sensors::{compute, sensed};

    #[test]
    fn steel_beside_the_device_changes_the_field_it_reads_and_turns_the_azimuth() {
        let identity =
            crate::sensors::Coefficients::decode(&crate::wire::distox::identity_coefficients(
                crate::wire::distox::Board::X310,
                crate::model::Firmware::new(2, 5),
            ))
            .unwrap();
        let (g, m) = sensed(10.0, 5.0, 30.0, field(true));
        let r = compute(&identity, g, m);
        // earth (0, cos 62°, −sin 62°) + steel = (0.08, 0.5195, −0.8829):
        // magnitude 1.0275, dip atan2(−0.8829, 0.5256) = −59.24°.
        assert!((r.m - 1.0275).abs() < 1e-3, "{r:?}");
        assert!((r.dip_deg - (-59.24)).abs() < 0.01, "{r:?}");
        // North turned atan2(0.08, 0.5195) = 8.75° east: 10° reads 1.25°.
        assert!((r.azimuth_deg - 1.245).abs() < 0.01, "{r:?}");
        assert!((r.inclination_deg - 5.0).abs() < 1e-9, "{r:?}");
        assert!((r.roll_deg - 30.0).abs() < 1e-9, "{r:?}");
    }
}
