//! The voxelised union of the turtles: a voxel is set where its centre is
//! inside any turtle.
//!
//! A turtle is star-shaped around its station: the ray from the station
//! through a point crosses exactly one face whose cone holds it, and the
//! point is inside iff it lies on the station's side of that face's plane.
//! That is the same as being inside the tetrahedron of the station and
//! that face, so a turtle is the union of its faces' tetrahedra (which
//! meet only on their sides), and this module rasterises tetrahedra: per
//! slice of voxel centres it takes the tetrahedron's cross-section's
//! extent, and per row of that extent the interval of centres inside all
//! four of its planes. Each voxel is tested only against the tetrahedra
//! whose cross-section covers its row, so no turtle is tested where it is
//! not, and a long spike costs the rows it crosses, not its bounding box.
//! A face through a wall station's own point has a flat tetrahedron and
//! sets nothing.
//!
//! [`estimate`] bounds the memory before any voxel is set, from each
//! tetrahedron's volume, projected areas and extents (the Steiner formula
//! of the tetrahedron grown by a block), so a voxel size too small for
//! the limit is an error before the long work.

use glam::DVec3;

use crate::ReconstructError;
use crate::grid::{BLOCK, Grid};
use crate::input::StationTurtle;
use crate::progress::{Callback, Progress, Stage, report};

/// Voxel indices beyond this magnitude are refused (room for the mesher's
/// neighbours and the block arithmetic).
const MAX_INDEX: f64 = (1u64 << 30) as f64;

/// The four corners of a face's tetrahedron with the station.
fn tetrahedra(t: &StationTurtle) -> impl Iterator<Item = [DVec3; 4]> + '_ {
    t.triangles.iter().map(move |f| {
        [
            t.position,
            t.vertices[f[0] as usize],
            t.vertices[f[1] as usize],
            t.vertices[f[2] as usize],
        ]
    })
}

/// About how many bytes the grid and the mesh of one pass at voxel size
/// `h` will need, before any voxel is set: the blocks the turtles'
/// tetrahedra can touch (each counted alone, so overlaps count more than
/// once: an upper estimate) and the vertices the turtles' surface can
/// give (at most about five mesh vertices per voxel face of surface, each
/// with its share of triangles, Laplacian and factor).
pub fn estimate(stations: &[StationTurtle], h: f64) -> u64 {
    let (grid, area) = grid_and_area(stations, h);
    // Per mesh vertex: position, two triangles, a Laplacian row, a row of
    // the biharmonic system and of its factor: about 1.2 KiB.
    grid + (area / (h * h) * 5.0 * 1200.0) as u64
}

/// The bytes of the grid alone at voxel size `h` (the first part of
/// [`estimate`]: each tetrahedron's blocks counted alone).
pub fn estimate_grid(stations: &[StationTurtle], h: f64) -> u64 {
    grid_and_area(stations, h).0
}

fn grid_and_area(stations: &[StationTurtle], h: f64) -> (u64, f64) {
    let b = h * BLOCK as f64;
    let mut blocks = 0.0f64;
    let mut area = 0.0f64;
    for t in stations {
        for [s, p, q, r] in tetrahedra(t) {
            let vol = (p - s).dot((q - s).cross(r - s)).abs() / 6.0;
            // Projected areas onto the three axis planes: half the sum over
            // the four faces of |normal component| × area.
            let faces = [[s, p, q], [s, q, r], [s, r, p], [p, q, r]];
            let mut proj = 0.0;
            for [a, c, d] in faces {
                let n = (c - a).cross(d - a) * 0.5;
                proj += (n.x.abs() + n.y.abs() + n.z.abs()) * 0.5;
            }
            let lo = s.min(p).min(q).min(r);
            let hi = s.max(p).max(q).max(r);
            let w = hi - lo;
            blocks += (vol + b * proj + b * b * (w.x + w.y + w.z)) / (b * b * b) + 1.0;
            area += (q - p).cross(r - p).length() * 0.5;
        }
    }
    ((blocks * 93.0) as u64, area)
}

/// Checks that every turtle's voxel indices fit the grid at size `h`.
pub fn check_range(stations: &[StationTurtle], h: f64) -> Result<(), ReconstructError> {
    for (i, t) in stations.iter().enumerate() {
        let reach = t
            .vertices
            .iter()
            .chain(std::iter::once(&t.position))
            .map(|v| v.abs().max_element())
            .fold(0.0f64, f64::max);
        if reach / h >= MAX_INDEX {
            return Err(ReconstructError::OutOfRange {
                station: i,
                reach,
                voxel: h,
            });
        }
    }
    Ok(())
}

/// Index range of voxel centres `(n + ½) h` within `[lo, hi]` (widened by
/// `eps` voxels).
#[inline]
fn centres(lo: f64, hi: f64, h: f64, eps: f64) -> (i32, i32) {
    let a = (lo / h - 0.5 - eps).ceil();
    let b = (hi / h - 0.5 + eps).floor();
    (a as i32, b as i32)
}

/// A tetrahedron's four planes as `n · p ≤ d`, normals pointing out.
fn planes(c: &[DVec3; 4]) -> Option<[(DVec3, f64); 4]> {
    let vol6 = (c[1] - c[0]).dot((c[2] - c[0]).cross(c[3] - c[0]));
    let scale = (c[1] - c[0])
        .length()
        .max((c[2] - c[0]).length())
        .max((c[3] - c[0]).length());
    if vol6.abs() <= 1e-12 * scale * scale * scale {
        return None;
    }
    let mut out = [(DVec3::ZERO, 0.0); 4];
    for (k, slot) in out.iter_mut().enumerate() {
        let [a, b, d] = [c[(k + 1) % 4], c[(k + 2) % 4], c[(k + 3) % 4]];
        let mut n = (b - a).cross(d - a);
        if n.dot(c[k] - a) > 0.0 {
            n = -n;
        }
        // A relative slack, so that a centre on a side shared by two
        // tetrahedra is inside at least one of them.
        let slack = 1e-9 * n.length() * scale;
        *slot = (n, n.dot(a) + slack);
    }
    Some(out)
}

/// Sets every voxel whose centre is inside the tetrahedron `c`; returns
/// the number of rows it looked at.
pub fn rasterise(grid: &mut Grid, c: &[DVec3; 4], h: f64) -> u64 {
    let Some(pl) = planes(c) else { return 0 };
    let lo = c[0].min(c[1]).min(c[2]).min(c[3]);
    let hi = c[0].max(c[1]).max(c[2]).max(c[3]);
    const EDGES: [(usize, usize); 6] = [(0, 1), (0, 2), (0, 3), (1, 2), (1, 3), (2, 3)];
    let (k0, k1) = centres(lo.z, hi.z, h, 1e-9);
    let mut rows = 0;
    for k in k0..=k1 {
        let z = (k as f64 + 0.5) * h;
        // The cross-section's extent in y: where the edges cross the slice.
        let (mut ylo, mut yhi) = (f64::INFINITY, f64::NEG_INFINITY);
        for (a, b) in EDGES {
            let (p, q) = (c[a], c[b]);
            if (p.z - z) * (q.z - z) > 0.0 {
                continue;
            }
            if p.z == q.z {
                ylo = ylo.min(p.y.min(q.y));
                yhi = yhi.max(p.y.max(q.y));
            } else {
                let t = ((z - p.z) / (q.z - p.z)).clamp(0.0, 1.0);
                let y = p.y + t * (q.y - p.y);
                ylo = ylo.min(y);
                yhi = yhi.max(y);
            }
        }
        if ylo > yhi {
            continue;
        }
        let (j0, j1) = centres(ylo, yhi, h, 1e-6);
        for j in j0..=j1 {
            rows += 1;
            let y = (j as f64 + 0.5) * h;
            let (mut xlo, mut xhi) = (lo.x - h, hi.x + h);
            let mut empty = false;
            for (n, d) in pl {
                let rest = d - n.y * y - n.z * z;
                if n.x > 0.0 {
                    xhi = xhi.min(rest / n.x);
                } else if n.x < 0.0 {
                    xlo = xlo.max(rest / n.x);
                } else if rest < 0.0 {
                    empty = true;
                }
            }
            if empty || xlo > xhi {
                continue;
            }
            let (i0, i1) = centres(xlo, xhi, h, 0.0);
            grid.set_row(i0, i1, j, k);
        }
    }
    rows
}

/// Sets the 27 voxels around the one holding `station`: a wall station
/// lies on its turtle's surface, which the voxels may leave it just
/// outside of; with these it is inside the union (and, by Constraint 2's
/// pins, the model).
fn station_voxels(grid: &mut Grid, station: DVec3, h: f64) {
    let at = (station / h).floor();
    let (i, j, k) = (at.x as i32, at.y as i32, at.z as i32);
    for dj in -1..=1 {
        for dk in -1..=1 {
            grid.set_row(i - 1, i + 1, j + dj, k + dk);
        }
    }
}

/// The voxelised union of `stations`' turtles at voxel size `h`, with the
/// voxels around each station that has a turtle.
pub fn union(
    stations: &[StationTurtle],
    h: f64,
    pass: usize,
    cb: &mut Callback<'_>,
) -> Result<Grid, ReconstructError> {
    check_range(stations, h)?;
    let stage = Stage::Voxelise { pass };
    report(cb, Progress::Started(stage))?;
    let mut grid = Grid::new();
    let total = stations.len() as u64;
    for (n, t) in stations.iter().enumerate() {
        for tet in tetrahedra(t) {
            rasterise(&mut grid, &tet, h);
        }
        if !t.triangles.is_empty() {
            station_voxels(&mut grid, t.position, h);
        }
        report(
            cb,
            Progress::Step {
                stage,
                done: n as u64 + 1,
                total,
            },
        )?;
    }
    if grid.count() == 0 {
        return Err(ReconstructError::EmptyUnion { voxel: h });
    }
    report(
        cb,
        Progress::Finished {
            stage,
            bytes: grid.bytes(),
        },
    )?;
    Ok(grid)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::progress::Flow;

    fn go(_: Progress) -> Flow {
        Flow::Continue
    }

    /// A turtle: an octahedron of radius `r` around `c` (a star-shaped,
    /// here convex, solid whose inside is |x| + |y| + |z| ≤ r).
    fn octahedron(c: DVec3, r: f64) -> StationTurtle {
        let v = vec![
            c + DVec3::X * r,
            c - DVec3::X * r,
            c + DVec3::Y * r,
            c - DVec3::Y * r,
            c + DVec3::Z * r,
            c - DVec3::Z * r,
        ];
        let triangles = vec![
            [0, 2, 4],
            [2, 1, 4],
            [1, 3, 4],
            [3, 0, 4],
            [2, 0, 5],
            [1, 2, 5],
            [3, 1, 5],
            [0, 3, 5],
        ];
        StationTurtle {
            position: c,
            vertices: v,
            triangles,
        }
    }

    #[test]
    fn an_octahedron_sets_exactly_the_centres_inside_it() {
        let c = DVec3::new(0.31, -0.17, 0.05);
        let t = octahedron(c, 1.0);
        let h = 0.1;
        let g = union(std::slice::from_ref(&t), h, 0, &mut go).unwrap();
        let mut n = 0;
        for i in -15..15 {
            for j in -15..15 {
                for k in -15..15 {
                    let p = (DVec3::new(i as f64, j as f64, k as f64) + 0.5) * h;
                    let d = (p - c).abs();
                    let inside = d.x + d.y + d.z;
                    if (inside - 1.0).abs() < 1e-6 {
                        continue; // on the surface: either is right
                    }
                    assert_eq!(g.get(i, j, k), inside < 1.0, "{p}");
                    n += (inside < 1.0) as u32;
                }
            }
        }
        // The octahedron's volume is 4/3 r³: about 1333 voxels of 0.001 m³
        // (the station's 27 are inside it).
        assert!((n as f64 - 1333.0).abs() < 60.0, "{n}");
    }

    #[test]
    fn a_non_convex_star_turtle_is_not_filled_in_its_notch() {
        // The octahedron with its +x vertex pulled in to the station: a
        // notch, no longer convex.
        let c = DVec3::ZERO;
        let mut t = octahedron(c, 1.0);
        t.vertices[0] = DVec3::X * 0.2;
        let g = union(std::slice::from_ref(&t), 0.05, 0, &mut go).unwrap();
        // On the +x axis beyond 0.2 m: outside; on -x: inside.
        assert!(!g.get(8, 0, 0), "x = 0.425 lies in the notch");
        assert!(g.get(-12, 0, 0), "x = -0.575 lies inside");
        // Off-axis in the notch: (0.3, 0.3, 0.025) is beyond the faces.
        assert!(!g.get(5, 5, 0));
    }

    #[test]
    fn a_wall_station_is_inside_the_union() {
        // The octahedron's lower half only, the station on its top face.
        let c = DVec3::new(0.02, 0.03, 0.0);
        let mut t = octahedron(c, 1.0);
        t.triangles.retain(|f| f.contains(&5));
        t.vertices[4] = c; // the top vertex is the station
        t.triangles
            .extend([[0, 2, 4], [2, 1, 4], [1, 3, 4], [3, 0, 4]]);
        let h = 0.1;
        let g = union(std::slice::from_ref(&t), h, 0, &mut go).unwrap();
        assert!(
            g.get(0, 0, 0) && g.get(0, 0, -1) && g.get(0, 0, 1),
            "around the station"
        );
        assert!(
            !g.get(0, 0, 2),
            "nothing above the station but its own voxels"
        );
    }

    #[test]
    fn a_long_spike_allocates_its_blocks_not_its_box() {
        // A 200 m spike along the diagonal from a 2 m turtle.
        let mut t = octahedron(DVec3::ZERO, 1.0);
        t.vertices[0] = DVec3::new(120.0, 110.0, 115.0);
        let h = 0.04;
        let g = union(std::slice::from_ref(&t), h, 0, &mut go).unwrap();
        let dense = (120.0f64 * 110.0 * 115.0) / (h * h * h) / 512.0;
        assert!(
            (g.block_count() as f64) < dense / 1000.0,
            "{} blocks against a dense box's {dense}",
            g.block_count()
        );
        let est = estimate(std::slice::from_ref(&t), h);
        assert!(est < 2_000_000_000, "estimate {est} B");
        assert!(
            est as f64 >= g.bytes() as f64,
            "estimate {est} B, grid {} B",
            g.bytes()
        );
    }

    #[test]
    fn the_estimate_grows_as_the_voxel_shrinks_and_bounds_the_grid() {
        let t = octahedron(DVec3::ZERO, 3.0);
        let a = estimate(std::slice::from_ref(&t), 0.1);
        let b = estimate(std::slice::from_ref(&t), 0.01);
        assert!(b > 50 * a, "{a} {b}");
        let g = union(std::slice::from_ref(&t), 0.1, 0, &mut go).unwrap();
        assert!(a >= g.bytes());
    }

    #[test]
    fn a_flat_tetrahedron_sets_nothing_and_a_far_turtle_is_refused() {
        let mut g = Grid::new();
        let flat = [DVec3::ZERO, DVec3::X, DVec3::Y, DVec3::new(1.0, 1.0, 0.0)];
        assert_eq!(rasterise(&mut g, &flat, 0.1), 0);
        assert_eq!(g.count(), 0);
        let far = octahedron(DVec3::new(1e9, 0.0, 0.0), 1.0);
        assert!(matches!(
            union(&[far], 0.01, 0, &mut go),
            Err(ReconstructError::OutOfRange { station: 0, .. })
        ));
    }

    #[test]
    fn stopping_in_the_callback_cancels_the_union() {
        let t = octahedron(DVec3::ZERO, 1.0);
        let mut stop = |_: Progress| Flow::Stop;
        assert_eq!(
            union(&[t], 0.1, 0, &mut stop).unwrap_err(),
            ReconstructError::Cancelled {
                stage: Stage::Voxelise { pass: 0 }
            }
        );
    }
}
