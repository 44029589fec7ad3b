//! Where the cave's passages, stations, chambers and pillars go for a
//! spec: the main line and the side passage, stations 3–8 m apart in line
//! of sight of their neighbours, a chamber with its pillar per 60 main-line
//! stations, and the crawl.
//!
//! It takes no shots ([`super::shot_plan`] does) and computes no distances
//! itself ([`super::shape`] does).

use glam::DVec3;

use super::rng::Rng;
use super::shape::*;
use super::*;

pub(super) struct Layout {
    pub(super) stations: Vec<TrueStation>,
    pub(super) legs: Vec<(String, String)>,
    pub(super) passage_length_m: f64,
    pub(super) chambers: Vec<Chamber>,
    pub(super) pillars: Vec<Pillar>,
    pub(super) geometry: Geometry,
}

impl Layout {
    pub(super) fn build(spec: &CaveSpec) -> Layout {
        let mut rng = Rng::new(spec.seed, 0);
        let n = spec.stations;
        let half = (spec.mean_leg_m - SPACING_MIN_M)
            .min(SPACING_MAX_M - spec.mean_leg_m)
            .min(0.9);
        let spacing = |rng: &mut Rng| rng.range(spec.mean_leg_m - half, spec.mean_leg_m + half);

        // Main line.
        let mut arcs = Vec::with_capacity(n);
        let mut s = rng.range(3.0, 5.0);
        for _ in 0..n {
            arcs.push(s);
            s += spacing(&mut rng);
        }
        let main_len = arcs[n - 1] + rng.range(5.0, 8.0);
        let heading = rng.range(0.0, std::f64::consts::TAU);
        let main = Path::build(
            &mut rng,
            &MAIN_SHAPE,
            DVec3::ZERO,
            heading,
            main_len,
            Some(arcs[n / 2]),
        );

        // Side passage from A3 (or the last station of a short line).
        let branch_from = 3.min(n - 1);
        let side = if rng.f64() < 0.5 { -1.0 } else { 1.0 };
        let turn = side * rng.range(50f64, 100.0).to_radians();
        let mut side_arcs = Vec::with_capacity(spec.side_stations);
        let mut s = rng.range(5.0, 7.0);
        for _ in 0..spec.side_stations {
            side_arcs.push(s);
            s += spacing(&mut rng);
        }
        let side_len = side_arcs
            .last()
            .map_or(rng.range(8.0, 15.0), |last| last + rng.range(4.0, 7.0));
        let mut side_rng = Rng::new(spec.seed, 1);
        let branch_start = main.point(arcs[branch_from]);
        let branch = Path::build(
            &mut side_rng,
            &SIDE_SHAPE,
            branch_start,
            main.heading(arcs[branch_from]) + turn,
            side_len,
            None,
        );

        // Chambers between two main-line stations away from the branch,
        // each with a pillar on the side away from the side passage.
        let count = 1 + (n - 1) / STATIONS_PER_CHAMBER;
        let mut chambers = Vec::new();
        let mut ellipsoids = Vec::new();
        let mut columns = Vec::new();
        let mut used = Vec::new();
        for k in 0..count {
            let want = ((k as f64 + 0.75) / count as f64 * (n - 2) as f64).round() as usize;
            // Not at the branch, nor within a leg of the crawl.
            let mid = n / 2;
            let allowed = |c: usize| {
                c + 1 < n
                    && c + 1 != branch_from
                    && c != branch_from
                    && (c + 2 < mid || c > mid + 1)
                    && !used.contains(&c)
            };
            let Some(c) = (0..n)
                .flat_map(|d| [want.checked_add(d), want.checked_sub(d)])
                .flatten()
                .find(|&c| allowed(c))
            else {
                continue;
            };
            used.push(c);
            let s_mid = 0.5 * (arcs[c] + arcs[c + 1]);
            let centre = main.point(s_mid);
            let t = main.tangent(s_mid);
            let along = DVec3::new(t.x, t.y, 0.0)
                .try_normalize()
                .unwrap_or(DVec3::Y);
            let across = along.cross(DVec3::Z);
            let semi = [
                rng.range(6.0, 9.0),
                rng.range(5.5, 7.0),
                rng.range(3.5, 5.0),
            ];
            ellipsoids.push(Ellipsoid {
                centre,
                axes: [along, across, DVec3::Z],
                semi,
            });
            chambers.push(Chamber {
                centre: centre.to_array(),
                semi_axes_m: semi,
            });
            // `across` is to the right of the heading; the branch turned by
            // `turn` (positive = clockwise = right).
            let pillar_side = -side;
            let offset = rng.range(0.5, 0.6) * semi[1];
            columns.push(Column {
                centre: centre + across * (pillar_side * offset),
                radius: rng.range(0.5, 0.9),
                half_height: semi[2] + 3.0,
            });
        }

        let mut segments: Vec<Segment> = main.segments().collect();
        segments.extend(branch.segments());
        let passage_length_m = main_len.ceil() + side_len.ceil();

        let grid = Grid::build(&segments);
        let mut geometry = Geometry {
            segments,
            chambers: ellipsoids,
            columns,
            grid,
        };

        // Stations, with a small offset from the centreline.
        let mut stations = Vec::with_capacity(n + spec.side_stations);
        let mut place = |rng: &mut Rng, path: &Path, s: f64, name: String| {
            let (across, up) = cross_frame(path.tangent(s));
            let off = across * rng.range(-STATION_OFFSET_M, STATION_OFFSET_M)
                + up * rng.range(-STATION_OFFSET_M, 0.5 * STATION_OFFSET_M);
            stations.push(TrueStation {
                name,
                position: (path.point(s) + off).to_array(),
            });
        };
        for (i, &s) in arcs.iter().enumerate() {
            place(&mut rng, &main, s, format!("A{i}"));
        }
        for (i, &s) in side_arcs.iter().enumerate() {
            place(&mut side_rng, &branch, s, format!("B{}", i + 1));
        }
        let mut legs = Vec::with_capacity(stations.len());
        for i in 0..n - 1 {
            legs.push((format!("A{i}"), format!("A{}", i + 1)));
            if i == branch_from && spec.side_stations > 0 {
                legs.push((format!("A{i}"), "B1".to_string()));
            }
        }
        if branch_from == n - 1 && spec.side_stations > 0 {
            legs.push((format!("A{branch_from}"), "B1".to_string()));
        }
        for i in 1..spec.side_stations {
            legs.push((format!("B{i}"), format!("B{}", i + 1)));
        }

        // Drop any pillar that would come within 0.5 m of a leg.
        let position = |name: &str| {
            stations
                .iter()
                .find(|s| s.name == name)
                .map(|s| DVec3::from(s.position))
        };
        let blocks = |col: &Column| {
            legs.iter().any(|(a, b)| match (position(a), position(b)) {
                (Some(pa), Some(pb)) => {
                    let steps = (pa.distance(pb) / 0.1).ceil().max(1.0) as usize;
                    (0..=steps).any(|i| col.eval(pa.lerp(pb, i as f64 / steps as f64)) < 0.5)
                }
                _ => false,
            })
        };
        let keep: Vec<bool> = geometry.columns.iter().map(|c| !blocks(c)).collect();
        let columns: Vec<Column> = std::mem::take(&mut geometry.columns)
            .into_iter()
            .zip(&keep)
            .filter_map(|(c, &k)| k.then_some(c))
            .collect();
        let pillars = columns
            .iter()
            .map(|c| Pillar {
                centre: c.centre.to_array(),
                radius_m: c.radius,
                half_height_m: c.half_height,
            })
            .collect();

        geometry.columns = columns;
        Layout {
            stations,
            legs,
            passage_length_m,
            chambers,
            pillars,
            geometry,
        }
    }
}
