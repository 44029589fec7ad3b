//! Station coordinates from the leg network: east, north, up in metres,
//! the first (or named) station at the origin, declination applied. Where
//! legs close loops, the positions are the least-squares fit of all legs
//! (nalgebra), and each leg's residual is reported as the misclosure.
//!
//! **Pieces.** The network may fall apart: a trip logged without saying
//! where it started, a station with splays and no leg, a survey whose legs
//! really are in two. Stations joined by legs (directly or through others)
//! are one [`Piece`]; the origin's piece is the cave's, *tied*; every other
//! piece is *untied*: its position relative to the cave is unknown. An
//! untied piece is placed in a frame of its own, its first station (where
//! its first leg starts) at (0, 0, 0) of that frame, and [`Pieces`] says
//! so for every station: its coordinates are comparable only with those
//! of its own piece, and nothing may put it among the stations of another
//! (the types are in `coords/pieces.rs`).
//!
//! **Fixed points.** A cave may have stations with known coordinates (a
//! grid's, or a local frame's): [`adjust_fixed`]. Then the fixes are the
//! cave's frame: every piece holding a fixed station is tied, its fixes
//! held exactly and its other stations the least squares of its legs with
//! them (one fix: the piece laid from it; several: each after the first
//! says how far the legs from the first miss it, [`FixMisfit`]), and all
//! tied pieces are one piece of [`Pieces`], drawn and checked together; a
//! piece with no fix is untied, the origin's too. No fix: the origin's
//! piece is tied at (0, 0, 0), as above.

use std::collections::{BTreeMap, HashMap, VecDeque};

use nalgebra::{DMatrix, DVector};

use super::legs::LegReading;

mod pieces;

pub use pieces::{Piece, Pieces};

/// One leg for the network.
#[derive(Debug, Clone, PartialEq)]
pub struct LegObservation {
    /// From station.
    pub from: String,
    /// To station.
    pub to: String,
    /// The reading from `from` toward `to` (a backsight's reading must be
    /// given reversed, or with `backsight` set).
    pub reading: LegReading,
    /// The reading was taken from `to` toward `from`.
    pub backsight: bool,
    /// The declination of the trip it was shot in (degrees east).
    pub declination_deg: f64,
}

/// The vector a reading describes, east/north/up, with declination applied
/// ([`distox_protocol::shot::reading_vector`] of the turned azimuth).
pub fn reading_vector(
    distance_m: f64,
    azimuth_deg: f64,
    inclination_deg: f64,
    declination_deg: f64,
) -> [f64; 3] {
    distox_protocol::shot::reading_vector(
        distance_m,
        azimuth_deg + declination_deg,
        inclination_deg,
    )
}

/// The result.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Coordinates {
    /// Position of every station in the network, each in its piece's
    /// frame (see [`Pieces`]: only the tied piece's are the cave's).
    pub positions: BTreeMap<String, [f64; 3]>,
    /// Per leg (in input order): measured minus adjusted vector, metres.
    pub residuals: Vec<[f64; 3]>,
    /// Independent loops in the network.
    pub loops: usize,
    /// Stations in other pieces of the network than the tied one (the
    /// untied pieces' stations, in name order; what [`Coordinates::pieces`]
    /// says, as a list of names).
    pub disconnected: Vec<String>,
    /// The station each piece of [`Coordinates::pieces`] is placed from
    /// (each piece's [`Piece::root`]), the tied piece's first: the origin,
    /// at (0, 0, 0), in a cave with no fixed point, else the first fixed
    /// station, at its fix; then the first station of every untied piece,
    /// at (0, 0, 0) of its frame.
    pub roots: Vec<String>,
    /// The pieces of the network: the cave's, and the untied ones.
    pub pieces: Pieces,
    /// The fixed stations that place the cave (see [`adjust_fixed`]), in
    /// the order they were made; empty when the cave has none (then the
    /// origin is at (0, 0, 0)).
    pub fixes: Vec<FixedStation>,
    /// For each fixed station after its piece's first: how far the legs
    /// from that first fix alone miss it.
    pub misfits: Vec<FixMisfit>,
}

impl Coordinates {
    /// The largest leg residual length, metres.
    pub fn worst_misclosure_m(&self) -> f64 {
        self.residuals
            .iter()
            .map(|r| (r[0] * r[0] + r[1] * r[1] + r[2] * r[2]).sqrt())
            .fold(0.0, f64::max)
    }
}

/// Computes station coordinates of the legs' stations. `origin` is placed
/// at (0, 0, 0); when it is not in the network the first leg's
/// from-station is.
pub fn adjust(legs: &[LegObservation], origin: &str) -> Coordinates {
    adjust_network(legs, &[], origin)
}

/// Computes station coordinates of the legs' stations and of `lone`
/// stations (stations with shots but perhaps no leg: each not in a leg is
/// a piece of its own, at the origin of its frame). `origin` is placed at
/// (0, 0, 0), its piece is the cave's (tied); when it is not in the
/// network, the first leg's from-station (or the first lone station) takes
/// its place.
pub fn adjust_network(legs: &[LegObservation], lone: &[String], origin: &str) -> Coordinates {
    adjust_fixed(legs, lone, origin, &[])
}

/// A station with known coordinates, placing its piece (see
/// [`adjust_fixed`]).
#[derive(Debug, Clone, PartialEq)]
pub struct FixedStation {
    /// The station.
    pub station: String,
    /// East, north, up in metres.
    pub position: [f64; 3],
}

/// A fixed station that is not its piece's first fix: how far its fix is
/// from where the legs alone put it, placed from the first fix.
#[derive(Debug, Clone, PartialEq)]
pub struct FixMisfit {
    /// The station.
    pub station: String,
    /// Its piece's first fixed station, the legs are laid from.
    pub first: String,
    /// Its fix minus where the legs from `first` alone put it (east,
    /// north, up, metres). The adjustment holds both fixes and spreads
    /// this over the legs between them.
    pub misfit: [f64; 3],
}

impl FixMisfit {
    /// Its length, metres.
    pub fn length_m(&self) -> f64 {
        let m = self.misfit;
        (m[0] * m[0] + m[1] * m[1] + m[2] * m[2]).sqrt()
    }
}

/// [`adjust_network`] with fixed stations (the cave's georeference).
///
/// Without fixes it is [`adjust_network`]: the origin's piece is tied, at
/// (0, 0, 0). With fixes, the fixes are the cave's frame:
///
/// - A fixed station not in the network (no shot yet) is a lone station.
/// - Every piece (connected by legs) holding a fixed station is *tied*:
///   its fixed stations are held at their fixes, exactly, and the others
///   are the least squares of its legs with them held, as a survey tool
///   with several fixes computes them (each leg's misclosure is then in
///   [`Coordinates::residuals`]). With one fix the piece is the legs laid
///   from it: every station moved by the same vector. With several, each
///   fix after the piece's first says in [`Coordinates::misfits`] how far
///   it is from where the legs from the first alone put it.
/// - All tied pieces are one [`Piece`] of [`Pieces`] (the first): their
///   positions relate through the fixes, so they are drawn and checked
///   together. Its root is the first fixed station.
/// - A piece with no fixed station is untied, in a frame of its own from
///   its first station, the origin's piece too: where it lies among the
///   fixes is unknown. (Fix one of its stations, or tie it by a leg.)
pub fn adjust_fixed(
    legs: &[LegObservation],
    lone: &[String],
    origin: &str,
    fixes: &[FixedStation],
) -> Coordinates {
    let mut index: HashMap<&str, usize> = HashMap::new();
    let mut names: Vec<&str> = Vec::new();
    let leg_ends = legs.iter().flat_map(|l| [l.from.as_str(), l.to.as_str()]);
    let fixed_names = fixes.iter().map(|f| f.station.as_str());
    for n in leg_ends
        .chain(lone.iter().map(String::as_str))
        .chain(fixed_names)
    {
        if !index.contains_key(n) {
            index.insert(n, names.len());
            names.push(n);
        }
    }
    let n = names.len();
    let mut out = Coordinates::default();
    if n == 0 {
        out.positions.insert(origin.to_string(), [0.0; 3]);
        out.roots.push(origin.to_string());
        out.pieces = Pieces {
            list: vec![Piece {
                root: origin.to_string(),
                stations: vec![origin.to_string()],
                tied: true,
                trips: Vec::new(),
            }],
            of: BTreeMap::from([(origin.to_string(), 0)]),
        };
        return out;
    }
    let vectors: Vec<[f64; 3]> = legs
        .iter()
        .map(|l| {
            let v = reading_vector(
                l.reading.distance_m,
                l.reading.azimuth_deg,
                l.reading.inclination_deg,
                l.declination_deg,
            );
            if l.backsight {
                [-v[0], -v[1], -v[2]]
            } else {
                v
            }
        })
        .collect();
    let ends: Vec<(usize, usize)> = legs
        .iter()
        .map(|l| (index[l.from.as_str()], index[l.to.as_str()]))
        .collect();
    // Connected pieces, the origin's first.
    let mut adj: Vec<Vec<usize>> = vec![Vec::new(); n];
    for &(a, b) in &ends {
        adj[a].push(b);
        adj[b].push(a);
    }
    let mut piece = vec![usize::MAX; n];
    let mut roots = Vec::new();
    let first = index.get(origin).copied().unwrap_or(0);
    let order: Vec<usize> = std::iter::once(first)
        .chain((0..n).filter(|&i| i != first))
        .collect();
    let mut members: Vec<Vec<usize>> = Vec::new();
    for &start in &order {
        if piece[start] != usize::MAX {
            continue;
        }
        let p = roots.len();
        roots.push(start);
        let mut q = VecDeque::from([start]);
        piece[start] = p;
        let mut these = Vec::new();
        while let Some(u) = q.pop_front() {
            these.push(u);
            for &v in &adj[u] {
                if piece[v] == usize::MAX {
                    piece[v] = p;
                    q.push_back(v);
                }
            }
        }
        // The root first, then in order of first mention.
        these[1..].sort_unstable();
        members.push(these);
    }
    // Repeated shots of one leg are not loops: count distinct station pairs.
    let pairs: std::collections::HashSet<(usize, usize)> = ends
        .iter()
        .map(|&(a, b)| (a.min(b), a.max(b)))
        .filter(|(a, b)| a != b)
        .collect();
    out.loops = (pairs.len() + roots.len()).saturating_sub(n);
    // Each fix once (the first given for a station), in order.
    let mut fixed_at: Vec<Option<[f64; 3]>> = vec![None; n];
    let mut fix_order: Vec<usize> = Vec::new();
    for f in fixes {
        let i = index[f.station.as_str()];
        if fixed_at[i].is_none() {
            fixed_at[i] = Some(f.position);
            fix_order.push(i);
        }
    }
    let pos = if fix_order.is_empty() {
        // No fix: every piece from its root at (0, 0, 0).
        let mut known = vec![None; n];
        for &r in &roots {
            known[r] = Some([0.0; 3]);
        }
        solve(n, &ends, &vectors, &known)
    } else {
        // The legs from each fixed piece's first fix alone, for the
        // misfits of its other fixes; then every fix held.
        let mut first_fix = vec![usize::MAX; roots.len()];
        for &i in &fix_order {
            if first_fix[piece[i]] == usize::MAX {
                first_fix[piece[i]] = i;
            }
        }
        let mut known = vec![None; n];
        for (p, &r) in roots.iter().enumerate() {
            match first_fix[p] {
                usize::MAX => known[r] = Some([0.0; 3]),
                f => known[f] = fixed_at[f],
            }
        }
        let free = solve(n, &ends, &vectors, &known);
        for &i in &fix_order {
            let f = first_fix[piece[i]];
            if f != i
                && let Some(at) = fixed_at[i]
            {
                out.misfits.push(FixMisfit {
                    station: names[i].to_string(),
                    first: names[f].to_string(),
                    misfit: [0, 1, 2].map(|k| at[k] - free[i][k]),
                });
            }
        }
        for &i in &fix_order {
            known[i] = fixed_at[i];
        }
        out.fixes = fix_order
            .iter()
            .map(|&i| FixedStation {
                station: names[i].to_string(),
                position: fixed_at[i].unwrap_or_default(),
            })
            .collect();
        solve(n, &ends, &vectors, &known)
    };
    for (&(a, b), v) in ends.iter().zip(&vectors) {
        out.residuals
            .push([0, 1, 2].map(|k| v[k] - (pos[b][k] - pos[a][k])));
    }
    // Which pieces are tied: without fixes the origin's; with fixes each
    // holding one, all of them one piece of `Pieces`.
    let tied: Vec<bool> = if fix_order.is_empty() {
        (0..roots.len()).map(|p| p == 0).collect()
    } else {
        let mut t = vec![false; roots.len()];
        for &i in &fix_order {
            t[piece[i]] = true;
        }
        t
    };
    let mut list: Vec<Piece> = Vec::new();
    let mut slot = vec![usize::MAX; roots.len()];
    if tied.iter().any(|&t| t) {
        let root = match fix_order.first() {
            Some(&f) => f,
            None => roots[0],
        };
        let mut stations: Vec<usize> = vec![root];
        // The first fix's piece first, then the other tied pieces in order.
        let mut tied_order: Vec<usize> = vec![piece[root]];
        tied_order.extend((0..roots.len()).filter(|&p| tied[p] && p != piece[root]));
        for &p in &tied_order {
            stations.extend(members[p].iter().copied().filter(|&i| i != root));
            slot[p] = 0;
        }
        list.push(Piece {
            root: names[root].to_string(),
            stations: stations.iter().map(|&i| names[i].to_string()).collect(),
            tied: true,
            trips: Vec::new(),
        });
        out.roots.push(names[root].to_string());
    }
    for (p, m) in members.iter().enumerate() {
        if tied[p] {
            continue;
        }
        slot[p] = list.len();
        list.push(Piece {
            root: names[m[0]].to_string(),
            stations: m.iter().map(|&i| names[i].to_string()).collect(),
            tied: false,
            trips: Vec::new(),
        });
        out.roots.push(names[m[0]].to_string());
    }
    for i in 0..n {
        out.positions.insert(names[i].to_string(), pos[i]);
        if !tied[piece[i]] {
            out.disconnected.push(names[i].to_string());
        }
    }
    out.disconnected.sort();
    out.pieces = Pieces {
        list,
        of: (0..n)
            .map(|i| (names[i].to_string(), slot[piece[i]]))
            .collect(),
    };
    out
}

/// Least squares of the legs (`ends[k]`: from, to; `vectors[k]`: the
/// reading) with the `known` stations held where they are: each leg shot
/// weighs the same in every direction.
fn solve(
    n: usize,
    ends: &[(usize, usize)],
    vectors: &[[f64; 3]],
    known: &[Option<[f64; 3]>],
) -> Vec<[f64; 3]> {
    // Unknowns: every station not held.
    let mut unknown = vec![usize::MAX; n];
    let mut m = 0;
    for i in 0..n {
        if known[i].is_none() {
            unknown[i] = m;
            m += 1;
        }
    }
    let mut pos: Vec<[f64; 3]> = known.iter().map(|k| k.unwrap_or([0.0; 3])).collect();
    let mut normal = DMatrix::<f64>::zeros(m, m);
    let mut rhs = [
        DVector::<f64>::zeros(m),
        DVector::<f64>::zeros(m),
        DVector::<f64>::zeros(m),
    ];
    // A held station at (0, 0, 0) adds nothing: skipped, so that a
    // network with no fix is computed exactly as it always was.
    let held = |i: usize| known[i].filter(|p| *p != [0.0; 3]);
    for (&(ia, ib), v) in ends.iter().zip(vectors) {
        let (a, b) = (unknown[ia], unknown[ib]);
        // Observation: x_b - x_a = v.
        if b != usize::MAX {
            normal[(b, b)] += 1.0;
            for k in 0..3 {
                rhs[k][b] += v[k];
            }
            if let Some(xa) = held(ia) {
                for k in 0..3 {
                    rhs[k][b] += xa[k];
                }
            }
        }
        if a != usize::MAX {
            normal[(a, a)] += 1.0;
            for k in 0..3 {
                rhs[k][a] -= v[k];
            }
            if let Some(xb) = held(ib) {
                for k in 0..3 {
                    rhs[k][a] += xb[k];
                }
            }
        }
        if a != usize::MAX && b != usize::MAX {
            normal[(a, b)] -= 1.0;
            normal[(b, a)] -= 1.0;
        }
    }
    if m > 0 {
        match normal.clone().cholesky() {
            Some(ch) => {
                for k in 0..3 {
                    let x = ch.solve(&rhs[k]);
                    for i in 0..n {
                        if unknown[i] != usize::MAX {
                            pos[i][k] = x[unknown[i]];
                        }
                    }
                }
            }
            None => {
                // Cannot happen for a connected network with a held
                // station; fall back to walking the tree from each.
                let mut seen: Vec<bool> = known.iter().map(Option::is_some).collect();
                let mut q: VecDeque<usize> = (0..n).filter(|&i| seen[i]).collect();
                while let Some(u) = q.pop_front() {
                    for (&(a, b), v) in ends.iter().zip(vectors) {
                        let next = if a == u && !seen[b] {
                            Some((b, 1.0))
                        } else if b == u && !seen[a] {
                            Some((a, -1.0))
                        } else {
                            None
                        };
                        if let Some((w, s)) = next {
                            seen[w] = true;
                            for k in 0..3 {
                                pos[w][k] = pos[u][k] + s * v[k];
                            }
                            q.push_back(w);
                        }
                    }
                }
            }
        }
    }
    pos
}

#[cfg(test)]
mod tests {
    use super::*;

    fn leg(from: &str, to: &str, d: f64, az: f64, inc: f64) -> LegObservation {
        LegObservation {
            from: from.into(),
            to: to.into(),
            reading: LegReading {
                distance_m: d,
                azimuth_deg: az,
                inclination_deg: inc,
            },
            backsight: false,
            declination_deg: 0.0,
        }
    }

    #[test]
    fn a_traverse_with_declination() {
        let turned = |mut l: LegObservation| {
            l.declination_deg = 90.0;
            l
        };
        let c = adjust(
            &[
                turned(leg("0", "1", 10.0, 0.0, 0.0)),
                turned(leg("1", "2", 5.0, 90.0, 90.0)),
            ],
            "0",
        );
        let p1 = c.positions["1"];
        assert!(
            (p1[0] - 10.0).abs() < 1e-9 && p1[1].abs() < 1e-9,
            "declination turns north to east: {p1:?}"
        );
        let p2 = c.positions["2"];
        assert!((p2[2] - 5.0).abs() < 1e-9);
        assert_eq!(c.loops, 0);
        assert!(c.worst_misclosure_m() < 1e-9);
    }

    #[test]
    fn a_loop_is_closed_by_least_squares_and_its_misclosure_reported() {
        // A square that misses by 0.4 m east.
        let legs = [
            leg("0", "1", 10.0, 0.0, 0.0),
            leg("1", "2", 10.0, 90.0, 0.0),
            leg("2", "3", 10.0, 180.0, 0.0),
            leg("3", "0", 9.6, 270.0, 0.0),
        ];
        let c = adjust(&legs, "0");
        assert_eq!(c.loops, 1);
        // The 0.4 m misclosure is spread evenly: 0.1 m on each leg.
        for r in &c.residuals {
            let len = (r[0] * r[0] + r[1] * r[1] + r[2] * r[2]).sqrt();
            assert!((len - 0.1).abs() < 1e-9, "{r:?}");
        }
        assert_eq!(c.positions["0"], [0.0; 3]);
    }

    #[test]
    fn each_leg_is_turned_by_its_own_trips_declination() {
        // Day 1 (declination 0) goes 10 m north from 0 to 1; day 2
        // (declination 90°) reads 0° from 1 to 2, which is east.
        let mut day2 = leg("1", "2", 10.0, 0.0, 0.0);
        day2.declination_deg = 90.0;
        let c = adjust(&[leg("0", "1", 10.0, 0.0, 0.0), day2], "0");
        let p2 = c.positions["2"];
        assert!(
            (p2[0] - 10.0).abs() < 1e-9 && (p2[1] - 10.0).abs() < 1e-9,
            "{p2:?}"
        );
    }

    #[test]
    fn backsight_is_reversed_and_disconnected_pieces_reported() {
        let mut b = leg("1", "0", 10.0, 180.0, 0.0);
        // Read from 0 toward 1 as a backsight: its reversed vector (south
        // from 1 to 0 is north...) contradicts the foresight here on purpose.
        b.backsight = true;
        let c = adjust(
            &[
                leg("0", "1", 10.0, 0.0, 0.0),
                leg("5", "6", 1.0, 0.0, 0.0),
                b,
            ],
            "0",
        );
        assert_eq!(c.disconnected, vec!["5".to_string(), "6".to_string()]);
        assert_eq!(c.roots, vec!["0".to_string(), "5".to_string()]);
        assert_eq!(c.loops, 0, "a repeated leg is no loop");
        assert!(
            c.worst_misclosure_m() > 9.0,
            "this backsight contradicts the foresight"
        );
    }

    #[test]
    fn each_piece_is_placed_in_a_frame_of_its_own_and_only_the_origins_is_tied() {
        // The cave: 0 → 1 → 2 (10 m north each). An untied trip: 7 → 8
        // (5 m east), shot before it joined nothing; a station with splays
        // and no leg: 9. A lone station the legs name too: 1.
        let legs = [
            leg("0", "1", 10.0, 0.0, 0.0),
            leg("7", "8", 5.0, 90.0, 0.0),
            leg("1", "2", 10.0, 0.0, 0.0),
        ];
        let lone = ["9".to_string(), "1".to_string()];
        let c = adjust_network(&legs, &lone, "0");
        let p = &c.pieces;
        assert_eq!(p.list().len(), 3, "{p:?}");
        assert!(p.list()[0].tied && !p.list()[1].tied && !p.list()[2].tied);
        assert_eq!(p.list()[0].stations, ["0", "1", "2"]);
        assert_eq!(p.list()[1].root, "7", "where the untied trip starts");
        assert_eq!(p.list()[1].stations, ["7", "8"]);
        assert_eq!(p.list()[2].stations, ["9"]);
        assert!(p.same("0", "2") && p.same("7", "8"));
        assert!(!p.same("0", "7") && !p.same("8", "9") && !p.same("2", "9"));
        assert!(p.is_tied("2") && !p.is_tied("8") && !p.is_tied("9"));
        assert_eq!(
            p.untied()
                .map(|(i, q)| (i, q.root.as_str()))
                .collect::<Vec<_>>(),
            [(1, "7"), (2, "9")]
        );
        // Each untied piece starts at the origin of its own frame.
        assert_eq!(c.positions["7"], [0.0; 3]);
        assert!((c.positions["8"][0] - 5.0).abs() < 1e-9);
        assert_eq!(c.positions["9"], [0.0; 3]);
        assert!((c.positions["2"][1] - 20.0).abs() < 1e-9);
        assert_eq!(c.roots, ["0", "7", "9"]);
        assert_eq!(c.disconnected, ["7", "8", "9"]);
        assert_eq!(c.loops, 0);
    }

    #[test]
    fn without_the_origin_in_the_network_the_first_legs_piece_is_the_caves() {
        let c = adjust_network(&[leg("A", "B", 3.0, 0.0, 0.0)], &["Z".into()], "0");
        assert!(c.pieces.is_tied("A") && c.pieces.is_tied("B"));
        assert!(!c.pieces.is_tied("Z"));
        // A name the network does not have counts as the cave's.
        assert!(c.pieces.is_tied("nowhere") && c.pieces.piece_of("nowhere").is_none());
        let empty = adjust_network(&[], &[], "0");
        assert_eq!(empty.pieces.list().len(), 1);
        assert!(empty.pieces.list()[0].tied);
    }

    fn fixed(station: &str, position: [f64; 3]) -> FixedStation {
        FixedStation {
            station: station.into(),
            position,
        }
    }

    #[test]
    fn with_no_fix_the_fixed_adjustment_is_the_plain_one() {
        let legs = [
            leg("0", "1", 10.0, 0.0, 0.0),
            leg("1", "2", 10.0, 90.0, 0.0),
            leg("2", "0", 14.0, 225.0, 3.0),
            leg("7", "8", 5.0, 90.0, 0.0),
        ];
        let lone = ["9".to_string()];
        let plain = adjust_network(&legs, &lone, "0");
        assert_eq!(adjust_fixed(&legs, &lone, "0", &[]), plain);
        assert!(plain.fixes.is_empty() && plain.misfits.is_empty());
    }

    #[test]
    fn one_fix_moves_its_piece_by_one_vector() {
        // 0 -> 1 10 m north, 1 -> 2 5 m east; 1 fixed at (100, 200, 30).
        let legs = [leg("0", "1", 10.0, 0.0, 0.0), leg("1", "2", 5.0, 90.0, 0.0)];
        let c = adjust_fixed(&legs, &[], "0", &[fixed("1", [100.0, 200.0, 30.0])]);
        let near = |a: [f64; 3], b: [f64; 3]| (0..3).all(|k| (a[k] - b[k]).abs() < 1e-9);
        assert!(near(c.positions["0"], [100.0, 190.0, 30.0]), "{c:?}");
        assert_eq!(c.positions["1"], [100.0, 200.0, 30.0]);
        assert!(near(c.positions["2"], [105.0, 200.0, 30.0]), "{c:?}");
        assert!(c.pieces.is_tied("0") && c.pieces.list().len() == 1);
        assert_eq!(c.pieces.list()[0].root, "1", "placed from its fix");
        assert_eq!(c.roots, ["1"]);
        assert!(c.misfits.is_empty() && c.worst_misclosure_m() < 1e-9);
    }

    #[test]
    fn two_fixes_are_held_their_misfit_reported_and_spread_over_the_legs() {
        // 0 -> 1 -> 2, 10 m east each; the fixes are 20.4 m apart.
        let legs = [
            leg("0", "1", 10.0, 90.0, 0.0),
            leg("1", "2", 10.0, 90.0, 0.0),
        ];
        let fixes = [fixed("0", [100.0, 0.0, 0.0]), fixed("2", [120.4, 0.0, 0.0])];
        let c = adjust_fixed(&legs, &[], "0", &fixes);
        assert_eq!(c.positions["0"], [100.0, 0.0, 0.0]);
        assert_eq!(c.positions["2"], [120.4, 0.0, 0.0]);
        assert!((c.positions["1"][0] - 110.2).abs() < 1e-9, "{c:?}");
        assert_eq!(c.misfits.len(), 1);
        let m = &c.misfits[0];
        assert_eq!((m.station.as_str(), m.first.as_str()), ("2", "0"));
        assert!((m.misfit[0] - 0.4).abs() < 1e-9 && m.misfit[1].abs() < 1e-9);
        assert!((m.length_m() - 0.4).abs() < 1e-9);
        for r in &c.residuals {
            assert!((r[0] + 0.2).abs() < 1e-9, "each leg 0.2 m short: {r:?}");
        }
        assert_eq!(c.fixes, fixes);
    }

    #[test]
    fn fixed_pieces_are_one_tied_piece_and_a_piece_without_a_fix_is_untied() {
        let legs = [leg("0", "1", 10.0, 0.0, 0.0), leg("7", "8", 5.0, 90.0, 0.0)];
        let lone = ["9".to_string()];
        // Both leg pieces fixed: one tied piece, checked together.
        let both = [fixed("1", [5.0, 5.0, 0.0]), fixed("8", [50.0, 0.0, 0.0])];
        let c = adjust_fixed(&legs, &lone, "0", &both);
        let p = c.pieces.list();
        assert_eq!(p.len(), 2, "{p:?}");
        assert!(p[0].tied && !p[1].tied);
        assert_eq!(p[0].root, "1");
        assert_eq!(p[0].stations, ["1", "0", "7", "8"]);
        assert_eq!(p[1].stations, ["9"]);
        assert!(c.pieces.same("0", "7"));
        let p7 = c.positions["7"];
        assert!((p7[0] - 45.0).abs() < 1e-9 && p7[1].abs() < 1e-9 && p7[2] == 0.0);
        assert_eq!(c.disconnected, ["9"]);
        assert_eq!(c.roots, ["1", "9"]);
        // Only the other piece fixed: the origin's place among the fixes
        // is unknown, so its piece is untied, at 0, 0, 0 of its own frame.
        let c = adjust_fixed(&legs, &lone, "0", &[fixed("8", [50.0, 0.0, 0.0])]);
        let p = c.pieces.list();
        assert_eq!(p.len(), 3, "{p:?}");
        assert!(p[0].tied && p[0].stations == ["8", "7"]);
        assert!(!p[1].tied && p[1].root == "0" && p[1].stations == ["0", "1"]);
        assert!(!c.pieces.is_tied("1") && c.pieces.is_tied("7"));
        assert_eq!(c.positions["0"], [0.0; 3]);
        assert_eq!(c.disconnected, ["0", "1", "9"]);
        // A fixed station with no shot is placed at its fix, in the cave.
        let c = adjust_fixed(&legs, &[], "0", &[fixed("E", [1.0, 2.0, 3.0])]);
        assert_eq!(c.positions["E"], [1.0, 2.0, 3.0]);
        assert!(c.pieces.is_tied("E") && !c.pieces.is_tied("0"));
    }
}
