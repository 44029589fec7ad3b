//! Station coordinates from the leg network: east, north, up in metres,
//! the first (or named) station at the origin, declination applied. Where
//! legs close loops, the positions are the least-squares fit of all legs
//! (nalgebra), and each leg's residual is reported as the misclosure.

use std::collections::{BTreeMap, HashMap, VecDeque};

use nalgebra::{DMatrix, DVector};

use super::legs::LegReading;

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
    /// Position of every station reached.
    pub positions: BTreeMap<String, [f64; 3]>,
    /// Per leg (in input order): measured minus adjusted vector, metres.
    pub residuals: Vec<[f64; 3]>,
    /// Independent loops in the network.
    pub loops: usize,
    /// Stations in other pieces of the network than the origin's; each
    /// piece is placed with its first station at the origin.
    pub disconnected: Vec<String>,
    /// The station each piece of the network is placed from, at (0, 0, 0):
    /// the origin's piece first, then the first station of every other
    /// piece (what a survey tool must fix to place the stations as here).
    pub roots: Vec<String>,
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

/// Computes station coordinates. `origin` is placed at (0, 0, 0); when it
/// is not in the network the first leg's from-station is.
pub fn adjust(legs: &[LegObservation], origin: &str) -> Coordinates {
    let mut index: HashMap<&str, usize> = HashMap::new();
    let mut names: Vec<&str> = Vec::new();
    for l in legs {
        for n in [l.from.as_str(), l.to.as_str()] {
            if !index.contains_key(n) {
                index.insert(n, names.len());
                names.push(n);
            }
        }
    }
    let n = names.len();
    let mut out = Coordinates::default();
    if n == 0 {
        out.positions.insert(origin.to_string(), [0.0; 3]);
        out.roots.push(origin.to_string());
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
    // Connected pieces, the origin's first.
    let mut adj: Vec<Vec<usize>> = vec![Vec::new(); n];
    for l in legs {
        let (a, b) = (index[l.from.as_str()], index[l.to.as_str()]);
        adj[a].push(b);
        adj[b].push(a);
    }
    let mut piece = vec![usize::MAX; n];
    let mut roots = Vec::new();
    let first = index.get(origin).copied().unwrap_or(0);
    let order: Vec<usize> = std::iter::once(first)
        .chain((0..n).filter(|&i| i != first))
        .collect();
    for &start in &order {
        if piece[start] != usize::MAX {
            continue;
        }
        let p = roots.len();
        roots.push(start);
        let mut q = VecDeque::from([start]);
        piece[start] = p;
        while let Some(u) = q.pop_front() {
            for &v in &adj[u] {
                if piece[v] == usize::MAX {
                    piece[v] = p;
                    q.push_back(v);
                }
            }
        }
    }
    // Repeated shots of one leg are not loops: count distinct station pairs.
    let pairs: std::collections::HashSet<(usize, usize)> = legs
        .iter()
        .map(|l| {
            let (a, b) = (index[l.from.as_str()], index[l.to.as_str()]);
            (a.min(b), a.max(b))
        })
        .filter(|(a, b)| a != b)
        .collect();
    out.loops = (pairs.len() + roots.len()).saturating_sub(n);
    // Unknowns: every station but the roots.
    let mut unknown = vec![usize::MAX; n];
    let mut m = 0;
    #[allow(clippy::needless_range_loop)] // `i` is a station index, compared too
    for i in 0..n {
        if !roots.contains(&i) {
            unknown[i] = m;
            m += 1;
        }
    }
    let mut normal = DMatrix::<f64>::zeros(m, m);
    let mut rhs = [
        DVector::<f64>::zeros(m),
        DVector::<f64>::zeros(m),
        DVector::<f64>::zeros(m),
    ];
    for (l, v) in legs.iter().zip(&vectors) {
        let (a, b) = (
            unknown[index[l.from.as_str()]],
            unknown[index[l.to.as_str()]],
        );
        // Observation: x_b - x_a = v.
        if b != usize::MAX {
            normal[(b, b)] += 1.0;
            for k in 0..3 {
                rhs[k][b] += v[k];
            }
        }
        if a != usize::MAX {
            normal[(a, a)] += 1.0;
            for k in 0..3 {
                rhs[k][a] -= v[k];
            }
        }
        if a != usize::MAX && b != usize::MAX {
            normal[(a, b)] -= 1.0;
            normal[(b, a)] -= 1.0;
        }
    }
    let mut pos = vec![[0.0f64; 3]; n];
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
                // Cannot happen for a connected network with a fixed root;
                // fall back to walking the tree.
                for &r in &roots {
                    let mut q = VecDeque::from([r]);
                    let mut seen = vec![false; n];
                    seen[r] = true;
                    while let Some(u) = q.pop_front() {
                        for (l, v) in legs.iter().zip(&vectors) {
                            let (a, b) = (index[l.from.as_str()], index[l.to.as_str()]);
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
    }
    for (l, v) in legs.iter().zip(&vectors) {
        let (a, b) = (index[l.from.as_str()], index[l.to.as_str()]);
        out.residuals
            .push([0, 1, 2].map(|k| v[k] - (pos[b][k] - pos[a][k])));
    }
    out.roots = roots.iter().map(|&r| names[r].to_string()).collect();
    for i in 0..n {
        out.positions.insert(names[i].to_string(), pos[i]);
        if piece[i] != 0 {
            out.disconnected.push(names[i].to_string());
        }
    }
    out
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
}
