//! Shots read in a disturbed magnetic field: a steel ladder at the
//! station, a lamp or a karabiner held close. Such a shot's azimuth is
//! wrong, and nothing in the reading itself says so — except the field the
//! device sensed: an X310's vector packet carries its magnitude |M| and
//! its dip with every shot (`firmware-notes/`, the vector packet). Where
//! nothing disturbs it, the Earth's field is the same for every shot of a
//! trip, so a shot whose |M| or dip departs from the others' is flagged.
//!
//! |M| is unitless (only comparable with the same device's other
//! readings), so each shot is compared with the **median of its own
//! device's shots in the same trip** — the median, so that a few disturbed
//! shots do not move the reference — and only once there are
//! [`MagneticRules::min_shots`] of them. TopoDroid flags shots against the
//! survey's mean |M| and dip the same way (its defaults: 1 % and 2°); the
//! defaults here are the same amounts.
//!
//! What it does not do: no judgement of a device without vector packets
//! (A3, SAP, BRIC: nothing is flagged), no |G| check (a shot taken while
//! the device moves, common in scan mode, is not magnetic interference),
//! no correction of the azimuth. No I/O: it reads rows the store read.

use std::collections::BTreeMap;

use crate::ids::{DeviceId, ShotRowId, TripId};
use crate::store::ShotRow;

/// When a shot's field counts as disturbed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MagneticRules {
    /// |M| further than this many percent from the median.
    pub abs_m_pct: f64,
    /// Dip further than this many degrees from the median.
    pub dip_deg: f64,
    /// A device's shots in a trip are judged once it has this many with a
    /// field reading.
    pub min_shots: usize,
}

impl Default for MagneticRules {
    fn default() -> Self {
        MagneticRules {
            abs_m_pct: 1.0,
            dip_deg: 2.0,
            min_shots: 8,
        }
    }
}

/// A shot whose field departs from its device's other shots in the trip.
#[derive(Debug, Clone, PartialEq)]
pub struct Disturbed {
    /// The shot.
    pub shot: ShotRowId,
    /// Its trip.
    pub trip: TripId,
    /// How far its |M| is from the median, percent (positive: stronger).
    pub abs_m_pct: f64,
    /// How far its dip is from the median, degrees (positive: steeper up).
    pub dip_deg: f64,
    /// Whether the |M| departs by more than the rules allow.
    pub abs_m_off: bool,
    /// Whether the dip does.
    pub dip_off: bool,
}

/// A shot's field reading, when it has one worth judging.
fn reading(r: &ShotRow) -> Option<(f64, f64)> {
    let (m, dip) = (r.abs_m?, r.dip_deg?);
    (!r.deleted && m.is_finite() && m > 0.0 && dip.is_finite()).then_some((m, dip))
}

/// A shot's field reading: its row, |M| and dip.
type Field = (ShotRowId, f64, f64);

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        (v[n / 2 - 1] + v[n / 2]) / 2.0
    }
}

/// The disturbed shots among `rows`, in row order. Shots are grouped by
/// trip and device; a group with fewer than `rules.min_shots` readings is
/// not judged.
pub fn disturbed<'a>(
    rows: impl IntoIterator<Item = &'a ShotRow>,
    rules: &MagneticRules,
) -> Vec<Disturbed> {
    let mut groups: BTreeMap<(TripId, Option<DeviceId>), Vec<Field>> = BTreeMap::new();
    for r in rows {
        if let Some((m, dip)) = reading(r) {
            groups
                .entry((r.trip, r.device))
                .or_default()
                .push((r.id, m, dip));
        }
    }
    let mut out = Vec::new();
    for ((trip, _), shots) in groups {
        if shots.len() < rules.min_shots.max(1) {
            continue;
        }
        let m0 = median(shots.iter().map(|s| s.1).collect());
        let dip0 = median(shots.iter().map(|s| s.2).collect());
        for (shot, m, dip) in shots {
            let abs_m_pct = 100.0 * (m - m0) / m0;
            let dip_deg = dip - dip0;
            let abs_m_off = abs_m_pct.abs() > rules.abs_m_pct;
            let dip_off = dip_deg.abs() > rules.dip_deg;
            if abs_m_off || dip_off {
                out.push(Disturbed {
                    shot,
                    trip,
                    abs_m_pct,
                    dip_deg,
                    abs_m_off,
                    dip_off,
                });
            }
        }
    }
    out.sort_by_key(|d| d.shot);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn row(id: i64, trip: i64, device: i64, m: Option<f64>, dip: Option<f64>) -> ShotRow {
        ShotRow {
            id: ShotRowId(id),
            trip: TripId(trip),
            device: Some(DeviceId(device)),
            link_shot: Some(id),
            received_at: String::new(),
            model: "x310".into(),
            raw: vec![0; 8],
            vector_raw: None,
            distance_m: 2.0,
            azimuth_deg: 10.0,
            inclination_deg: 0.0,
            roll_deg: None,
            abs_g: Some(16384.0),
            abs_m: m,
            dip_deg: dip,
            backsight: false,
            scan_run: None,
            suspect: false,
            from_station: None,
            to_station: None,
            deleted: false,
            comment: String::new(),
        }
    }

    /// Ten shots of a steady field with a little noise.
    fn steady(trip: i64, device: i64, first: i64) -> Vec<ShotRow> {
        (0..10)
            .map(|i| {
                let wobble = [0.0, 0.3, -0.2, 0.1, -0.4, 0.2, 0.0, -0.1, 0.4, -0.3][i as usize];
                row(
                    first + i,
                    trip,
                    device,
                    Some(14500.0 * (1.0 + wobble / 100.0)),
                    Some(-62.0 + wobble),
                )
            })
            .collect()
    }

    #[test]
    fn a_shot_beside_steel_is_flagged_and_the_steady_ones_are_not() {
        let mut rows = steady(1, 1, 1);
        // |M| 3 % up, dip as the others: only the |M| is off.
        rows[4].abs_m = Some(14935.0);
        // Dip 2.5° off, |M| as the others.
        rows[7].dip_deg = Some(-59.5);
        let d = disturbed(&rows, &MagneticRules::default());
        assert_eq!(
            d.iter().map(|d| d.shot.0).collect::<Vec<_>>(),
            vec![5, 8],
            "{d:?}"
        );
        assert!(d[0].abs_m_off && !d[0].dip_off);
        // The median of the other nine |M| readings and this one: 14500
        // within the wobble; 14935 is 3 % above it.
        assert!((d[0].abs_m_pct - 3.0).abs() < 0.15, "{}", d[0].abs_m_pct);
        assert!(d[1].dip_off && !d[1].abs_m_off);
        assert!((d[1].dip_deg - 2.5).abs() < 0.15, "{}", d[1].dip_deg);
    }

    #[test]
    fn each_device_and_trip_is_its_own_reference() {
        // The second device reads |M| on another scale; the second trip
        // is in another cave (another dip). Neither is disturbed.
        let mut rows = steady(1, 1, 1);
        rows.extend(steady(1, 2, 100).into_iter().map(|mut r| {
            r.abs_m = r.abs_m.map(|m| m * 1.3);
            r
        }));
        rows.extend(steady(2, 1, 200).into_iter().map(|mut r| {
            r.dip_deg = r.dip_deg.map(|d| d + 10.0);
            r
        }));
        assert_eq!(disturbed(&rows, &MagneticRules::default()), vec![]);
    }

    #[test]
    fn too_few_readings_and_shots_without_a_field_are_not_judged() {
        let mut rows = steady(1, 1, 1);
        rows.truncate(7);
        rows[3].abs_m = Some(20000.0);
        assert_eq!(disturbed(&rows, &MagneticRules::default()), vec![]);
        // Shots with no vector packet, or deleted, are no readings.
        let mut rows = steady(1, 1, 1);
        for r in &mut rows[..3] {
            r.abs_m = None;
        }
        rows[3].deleted = true;
        rows[4].abs_m = Some(20000.0);
        assert_eq!(disturbed(&rows, &MagneticRules::default()), vec![]);
    }
}
