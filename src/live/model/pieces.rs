//! Where the 3D view draws each piece of the leg network. The cave's piece
//! is drawn where it is; an untied piece (no leg to the cave, no station
//! shared with it) has no known place in the cave, so it is never drawn
//! among the cave's stations: each is drawn beside the cave's bounding box,
//! east of it, with a gap, one after another, each labelled as untied. The
//! offset is for drawing only: the checks and everything stored keep each
//! piece's own coordinates. Pure computation: no log, no GL.
//!
//! The cave's piece is drawn from its root: the origin, at (0, 0, 0), in
//! a cave with no fixed point (so drawn where it is), else its first fixed
//! station, whose fix may be millions of metres from 0 on a national grid,
//! where the window's single-precision vertices would be half a metre
//! apart; drawn from the fix, they keep millimetres.

use std::collections::BTreeMap;

use glam::DVec3;

use super::scene::PieceView;
use crate::geometry::hedgehog::{Hedgehog, Hedgehogs};

/// The least gap between two pieces as drawn, metres.
const MIN_GAP_M: f64 = 5.0;
/// The gap as a share of the cave's largest extent, when that is more.
const GAP_SHARE: f64 = 0.1;

/// The box of a set of points, grown by one.
fn grow(b: &mut Option<(DVec3, DVec3)>, p: DVec3) {
    *b = Some(match *b {
        Some((lo, hi)) => (lo.min(p), hi.max(p)),
        None => (p, p),
    });
}

/// A box grown by another (`lo`, `hi`).
pub(super) fn join(b: &mut Option<(DVec3, DVec3)>, lo: DVec3, hi: DVec3) {
    *b = Some(match *b {
        Some((l, h)) => (l.min(lo), h.max(hi)),
        None => (lo, hi),
    });
}

/// The box of a station and its splay ends, relative to the station
/// (`p + lo` and `p + hi` are, bit for bit, the least and greatest of the
/// station `p` and its splay ends: rounding keeps the order).
pub(super) fn station_box(h: &Hedgehog) -> (DVec3, DVec3) {
    let mut b = None;
    grow(&mut b, DVec3::ZERO);
    for s in &h.splays {
        grow(&mut b, s.vector);
    }
    b.unwrap_or_default()
}

/// Each piece's display offset (by piece index) and view: its display
/// offset and its bounding box as drawn, given each piece's box in its own
/// frame (its stations and their splay ends, by piece index; none for a
/// piece without a placed station).
pub(super) fn lay_out(
    hh: &Hedgehogs,
    boxes: &BTreeMap<usize, (DVec3, DVec3)>,
) -> (Vec<DVec3>, Vec<PieceView>) {
    let boxes: BTreeMap<usize, Option<(DVec3, DVec3)>> =
        boxes.iter().map(|(i, b)| (*i, Some(*b))).collect();
    let cave = hh
        .pieces
        .list()
        .iter()
        .enumerate()
        .filter(|(_, p)| p.tied)
        .filter_map(|(i, _)| boxes.get(&i).copied().flatten())
        .reduce(|(a, b), (c, d)| (a.min(c), b.max(d)));
    // The cave drawn from its root (at 0, 0, 0 without fixed points).
    let base = hh
        .pieces
        .list()
        .iter()
        .find(|p| p.tied)
        .and_then(|p| hh.stations.get(&p.root))
        .map_or(DVec3::ZERO, |h| h.position);
    let (cave_lo, cave_hi) = cave.map_or((DVec3::ZERO, DVec3::ZERO), |(lo, hi)| {
        (lo - base, hi - base)
    });
    let extent = (cave_hi - cave_lo).max_element();
    let gap = MIN_GAP_M.max(GAP_SHARE * extent);
    let mut next_x = cave_hi.x + gap;
    let mut offsets = Vec::new();
    let mut views = Vec::new();
    for (i, p) in hh.pieces.list().iter().enumerate() {
        let own = boxes.get(&i).copied().flatten();
        let offset = match own {
            Some((lo, hi)) if !p.tied => {
                let o = DVec3::new(next_x - lo.x, cave_lo.y - lo.y, cave_lo.z - lo.z);
                next_x += (hi.x - lo.x) + gap;
                o
            }
            _ if p.tied => -base,
            _ => DVec3::ZERO,
        };
        offsets.push(offset);
        views.push(PieceView {
            root: p.root.clone(),
            stations: p.stations.clone(),
            tied: p.tied,
            trips: p.trips.clone(),
            offset: offset.to_array(),
            bounds: own.map(|(lo, hi)| ((lo + offset).to_array(), (hi + offset).to_array())),
        });
    }
    (offsets, views)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::hedgehog::SplayVector;

    /// The hedgehogs as drawn and the pieces' views, every box taken
    /// from the stations' own.
    fn shown(hh: &Hedgehogs) -> (Hedgehogs, Vec<PieceView>) {
        let mut boxes: BTreeMap<usize, Option<(DVec3, DVec3)>> = BTreeMap::new();
        for (name, h) in &hh.stations {
            let (lo, hi) = station_box(h);
            join(
                boxes.entry(hh.pieces.of(name)).or_default(),
                h.position + lo,
                h.position + hi,
            );
        }
        let boxes = boxes
            .into_iter()
            .filter_map(|(i, b)| Some((i, b?)))
            .collect();
        let (offsets, views) = lay_out(hh, &boxes);
        let mut shown = hh.clone();
        for (name, h) in &mut shown.stations {
            h.position += offsets[hh.pieces.of(name)];
        }
        (shown, views)
    }
    use crate::ids::ShotRowId;
    use crate::survey::coords::{LegObservation, adjust_network};
    use crate::survey::legs::LegReading;

    fn hedgehog(name: &str, at: [f64; 3], r: f64) -> (String, Hedgehog) {
        let splays = [DVec3::X, DVec3::NEG_X, DVec3::Y, DVec3::NEG_Y, DVec3::Z]
            .iter()
            .enumerate()
            .map(|(i, d)| SplayVector {
                shot: ShotRowId(i as i64),
                vector: *d * r,
            })
            .collect();
        let h = Hedgehog {
            station: name.into(),
            position: DVec3::from_array(at),
            splays,
            zero_shot: None,
        };
        (name.to_string(), h)
    }

    #[test]
    fn untied_pieces_are_drawn_beside_the_cave_each_apart() {
        let leg = |f: &str, t: &str| LegObservation {
            from: f.into(),
            to: t.into(),
            reading: LegReading {
                distance_m: 10.0,
                azimuth_deg: 90.0,
                inclination_deg: 0.0,
            },
            backsight: false,
            declination_deg: 0.0,
        };
        // The cave 0 → 1 (10 m east), an untied trip 7 → 8 in its own
        // frame (on top of the cave), and a lone station 9.
        let c = adjust_network(&[leg("0", "1"), leg("7", "8")], &["9".into()], "0");
        let mut hh = Hedgehogs {
            pieces: c.pieces.clone(),
            ..Default::default()
        };
        for (n, p) in &c.positions {
            let (k, h) = hedgehog(n, *p, 2.0);
            hh.stations.insert(k, h);
        }
        let (shown, views) = shown(&hh);
        assert_eq!(views.len(), 3);
        assert!(views[0].tied && !views[1].tied && !views[2].tied);
        assert_eq!(views[0].offset, [0.0; 3], "the cave stays where it is");
        let b: Vec<([f64; 3], [f64; 3])> = views.iter().map(|v| v.bounds.unwrap()).collect();
        // The cave's box: -2 .. 12 east; each untied one east of it, 5 m
        // (at least) from the one before.
        assert_eq!(b[0].1[0], 12.0);
        assert!(b[1].0[0] >= b[0].1[0] + 5.0, "{b:?}");
        assert!(b[2].0[0] >= b[1].1[0] + 5.0, "{b:?}");
        for k in 0..3 {
            assert_eq!(
                b[1].0[k] - b[1].1[k],
                -[14.0, 4.0, 2.0][k],
                "its size is kept"
            );
        }
        // Moved whole: its legs keep their length, its stations their
        // splays; the cave's are not moved.
        let d = shown.stations["8"].position - shown.stations["7"].position;
        assert!((d - DVec3::new(10.0, 0.0, 0.0)).length() < 1e-9);
        assert_eq!(shown.stations["1"].position, hh.stations["1"].position);
        assert_eq!(shown.stations["9"].splays, hh.stations["9"].splays);
    }

    #[test]
    fn a_georeferenced_cave_is_drawn_from_its_first_fix() {
        use crate::survey::coords::{FixedStation, adjust_fixed};
        let leg = |f: &str, t: &str| LegObservation {
            from: f.into(),
            to: t.into(),
            reading: LegReading {
                distance_m: 10.0,
                azimuth_deg: 90.0,
                inclination_deg: 0.0,
            },
            backsight: false,
            declination_deg: 0.0,
        };
        let fix = [650_000.5, 5_250_000.25, 400.0];
        let c = adjust_fixed(
            &[leg("0", "1"), leg("7", "8")],
            &[],
            "0",
            &[FixedStation {
                station: "0".into(),
                position: fix,
            }],
        );
        let mut hh = Hedgehogs {
            pieces: c.pieces.clone(),
            ..Default::default()
        };
        for (n, p) in &c.positions {
            let (k, h) = hedgehog(n, *p, 2.0);
            hh.stations.insert(k, h);
        }
        let (shown, views) = shown(&hh);
        assert_eq!(views[0].offset, fix.map(|v| -v));
        assert_eq!(shown.stations["0"].position, DVec3::ZERO);
        let p1 = shown.stations["1"].position;
        assert!((p1.x - 10.0).abs() < 1e-6 && p1.y.abs() < 1e-6, "{p1}");
        // The untied trip beside the cave as drawn, not 650 km away.
        let b = views[1].bounds.unwrap();
        assert!(b.0[0] >= 12.0 + 5.0 && b.0[0] < 30.0, "{b:?}");
        // The hedgehogs themselves keep the cave's coordinates.
        assert_eq!(hh.stations["0"].position, DVec3::from_array(fix));
    }
}
