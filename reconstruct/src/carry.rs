//! The deformation solved on a coarse mesh and carried to the fine one,
//! for a fine mesh too large for one sparse factorisation (ferenc at
//! 3 cm is about five million vertices; the factor's fill alone would
//! need some 13 GiB).
//!
//! [`carry`] moves each vertex of the fine rest mesh by the displacement
//! of the closest point of the coarse rest mesh (interpolated across the
//! coarse face it lies on), so the fine mesh follows the coarse solution
//! and keeps its own detail. [`correct`] then makes the fine mesh pass
//! through the splay points: f and f⁻¹ are taken again between the
//! *carried* fine vertices and the splay points, and where a chosen
//! vertex lies further from its splay point than a tolerance, a small
//! biharmonic solve of the displacement around it (a few rings of
//! vertices, growing with the residual) moves it there, with every vertex
//! outside the patches held where the carrying put it. The patches are
//! solved a batch of connected patches at a time, so the memory follows
//! the largest batch, not the mesh. No I/O.

use glam::DVec3;

use crate::ReconstructError;
use crate::constraints;
use crate::laplacian::Laplacian;
use crate::mesh::Mesh;
use crate::nearest::Nearest;
use crate::progress::{Callback, Progress, Stage, report};
use crate::query::closest_on_triangle;
use crate::solver;

/// Free vertices per batch of patches solved together.
const BATCH: usize = 150_000;
/// Jacobi steps smoothing the carried displacement.
const SMOOTHING: usize = 40;
/// The fewest and most rings of a patch around a corrected vertex.
const RINGS: (usize, usize) = (3, 30);

/// Compressed lists of each vertex's neighbours.
#[derive(Debug, Clone, Default)]
pub struct Adjacency {
    start: Vec<u32>,
    list: Vec<u32>,
}

impl Adjacency {
    /// The neighbours of `mesh`'s vertices (each once).
    pub fn new(mesh: &Mesh) -> Adjacency {
        let n = mesh.vertices.len();
        let mut count = vec![0u32; n + 1];
        for t in &mesh.triangles {
            for &v in t {
                count[v as usize + 1] += 2;
            }
        }
        for i in 0..n {
            count[i + 1] += count[i];
        }
        let mut fill = count.clone();
        let mut list = vec![0u32; count[n] as usize];
        for t in &mesh.triangles {
            for k in 0..3 {
                let v = t[k] as usize;
                for w in [t[(k + 1) % 3], t[(k + 2) % 3]] {
                    list[fill[v] as usize] = w;
                    fill[v] += 1;
                }
            }
        }
        // Sort and drop the repeats within each vertex's list.
        let mut start = Vec::with_capacity(n + 1);
        let mut out = 0usize;
        start.push(0u32);
        for v in 0..n {
            let (a, b) = (count[v] as usize, count[v + 1] as usize);
            list[a..b].sort_unstable();
            let mut last = u32::MAX;
            for k in a..b {
                let w = list[k];
                if w != last {
                    list[out] = w;
                    out += 1;
                    last = w;
                }
            }
            start.push(out as u32);
        }
        list.truncate(out);
        list.shrink_to_fit();
        Adjacency { start, list }
    }

    /// The neighbours of `v`.
    pub fn of(&self, v: usize) -> &[u32] {
        &self.list[self.start[v] as usize..self.start[v + 1] as usize]
    }
}

/// The barycentric weights of `p` (on or near triangle `abc`).
fn barycentric(p: DVec3, a: DVec3, b: DVec3, c: DVec3) -> [f64; 3] {
    let (v0, v1, v2) = (b - a, c - a, p - a);
    let (d00, d01, d11) = (v0.dot(v0), v0.dot(v1), v1.dot(v1));
    let (d20, d21) = (v2.dot(v0), v2.dot(v1));
    let den = d00 * d11 - d01 * d01;
    if den <= 0.0 {
        return [1.0, 0.0, 0.0];
    }
    let v = (d11 * d20 - d01 * d21) / den;
    let w = (d00 * d21 - d01 * d20) / den;
    [1.0 - v - w, v, w]
}

/// The fine rest mesh's vertices moved as the closest points of the
/// coarse rest mesh moved (`coarse_moved` per coarse vertex). The closest
/// point is sought on the faces around the coarse vertex closest to the
/// fine one (not over the whole mesh: the fine surface lies within about
/// a coarse voxel of the coarse one, and a vertex's faces hold the
/// closest point of a surface that near but at its sharpest creases).
pub fn carry(coarse_rest: &Mesh, coarse_moved: &[DVec3], fine: &Mesh) -> Vec<DVec3> {
    let tree = Nearest::new(&coarse_rest.vertices);
    let faces = vertex_faces(coarse_rest);
    let moved = |v: u32| coarse_moved[v as usize] - coarse_rest.vertices[v as usize];
    let mut shift: Vec<DVec3> = fine
        .vertices
        .iter()
        .map(|&p| {
            let Some((v, _)) = tree.nearest(p) else {
                return DVec3::ZERO;
            };
            let mut best = (f64::INFINITY, moved(v));
            for &f in faces.of(v) {
                let t = coarse_rest.triangles[f as usize];
                let [a, b, c] = t.map(|i| coarse_rest.vertices[i as usize]);
                let q = closest_on_triangle(p, a, b, c);
                let d = q.distance_squared(p);
                if d < best.0 {
                    let w = barycentric(q, a, b, c);
                    best = (
                        d,
                        moved(t[0]) * w[0] + moved(t[1]) * w[1] + moved(t[2]) * w[2],
                    );
                }
            }
            best.1
        })
        .collect();
    // Neighbouring fine vertices can find their closest points on faces
    // of different coarse vertices, with a jump between: smooth the
    // displacement over the fine mesh, a few Jacobi steps.
    let adjacency = Adjacency::new(fine);
    for _ in 0..SMOOTHING {
        shift = (0..fine.vertices.len())
            .map(|v| {
                let n = adjacency.of(v);
                if n.is_empty() {
                    return shift[v];
                }
                let avg = n.iter().map(|&w| shift[w as usize]).sum::<DVec3>() / n.len() as f64;
                (shift[v] + avg) * 0.5
            })
            .collect();
    }
    fine.vertices
        .iter()
        .zip(shift)
        .map(|(p, d)| *p + d)
        .collect()
}

/// Which of `points` the closed `mesh` leaves outside. Only the faces
/// whose shadow on the y–z plane holds a point's can be crossed by its ray
/// along +x, so only those are bucketed (a few points against a mesh of
/// millions of faces).
pub fn outside(mesh: &Mesh, points: &[DVec3]) -> Vec<usize> {
    let cell = 0.5;
    let key = |y: f64, z: f64| [(y / cell).floor() as i32, (z / cell).floor() as i32];
    let mut columns: crate::grid::FastMap<[i32; 2], Vec<usize>> = Default::default();
    for (i, p) in points.iter().enumerate() {
        columns.entry(key(p.y, p.z)).or_default().push(i);
    }
    let mut sub = Mesh {
        vertices: mesh.vertices.clone(),
        triangles: Vec::new(),
    };
    for t in &mesh.triangles {
        let [a, b, c] = t.map(|i| mesh.vertices[i as usize]);
        let (lo, hi) = (a.min(b).min(c), a.max(b).max(c));
        let [j0, k0] = key(lo.y, lo.z);
        let [j1, k1] = key(hi.y, hi.z);
        let hit = (j0..=j1).any(|j| {
            (k0..=k1).any(|k| {
                columns.get(&[j, k]).is_some_and(|ps| {
                    ps.iter().any(|&i| {
                        let p = points[i];
                        p.y >= lo.y && p.y <= hi.y && p.z >= lo.z && p.z <= hi.z
                    })
                })
            })
        });
        if hit {
            sub.triangles.push(*t);
        }
    }
    let query = crate::query::MeshQuery::new(&sub);
    (0..points.len())
        .filter(|&i| !query.contains(points[i]))
        .collect()
}

/// What the fine correction did.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Correction {
    /// `(vertex, target)`: f and f⁻¹ between the carried vertices and the
    /// targets; each such vertex is now on its target.
    pub pairs: Vec<(u32, u32)>,
    /// Targets no carried vertex chose.
    pub unassigned: Vec<u32>,
    /// Held vertices that were further than the tolerance from their
    /// target, and so had a patch solved around them.
    pub corrected: usize,
    /// Free vertices moved by the patch solves.
    pub free: usize,
    /// The most free vertices in one solve.
    pub largest: usize,
    /// About how many bytes the largest solve's system held.
    pub bytes: u64,
}

/// Moves `positions` (the carried fine mesh) so that each vertex chosen
/// by a target (f, f⁻¹ on the carried positions) is on it, by small
/// biharmonic solves of the displacement around the vertices further than
/// `tolerance` from theirs; reports each batch to `cb` as steps of
/// [`Stage::Carry`].
pub fn correct(
    rest: &Mesh,
    positions: &mut [DVec3],
    targets: &[DVec3],
    pins: &[(u32, DVec3)],
    tolerance: f64,
    pass: usize,
    cb: &mut Callback<'_>,
) -> Result<Correction, ReconstructError> {
    let n = rest.vertices.len();
    let a = constraints::assign(positions, targets);
    let adjacency = Adjacency::new(rest);
    let edge = mean_edge(rest);
    // Held vertices, their displacement, and the rings of each patch.
    let mut shift: Vec<Option<DVec3>> = vec![None; n];
    let mut budget: Vec<i32> = vec![-1; n];
    let mut buckets: Vec<Vec<u32>> = vec![Vec::new(); RINGS.1 + 1];
    let mut corrected = 0;
    let goals = a
        .pairs
        .iter()
        .map(|&(v, k)| (v, targets[k as usize]))
        .chain(pins.iter().copied());
    for (v, goal) in goals {
        let r = goal - positions[v as usize];
        shift[v as usize] = Some(r);
        if r.length() > tolerance {
            corrected += 1;
            let rings = ((3.0 * r.length() / edge).ceil() as usize).clamp(RINGS.0, RINGS.1);
            if budget[v as usize] < rings as i32 {
                budget[v as usize] = rings as i32;
                buckets[rings].push(v);
            }
        }
    }
    // Grow the patches: a vertex is in one if it is within its seed's
    // rings.
    for b in (1..=RINGS.1).rev() {
        let here = std::mem::take(&mut buckets[b]);
        for v in here {
            if budget[v as usize] != b as i32 {
                continue;
            }
            for &w in adjacency.of(v as usize) {
                if budget[w as usize] < b as i32 - 1 {
                    budget[w as usize] = b as i32 - 1;
                    buckets[b - 1].push(w);
                }
            }
        }
    }
    // Connected patches, in batches.
    let mut seen = vec![false; n];
    let mut batches: Vec<Vec<u32>> = Vec::new();
    let mut batch: Vec<u32> = Vec::new();
    for s in 0..n {
        if budget[s] < 0 || seen[s] {
            continue;
        }
        let mut stack = vec![s as u32];
        seen[s] = true;
        let mut patch = Vec::new();
        while let Some(v) = stack.pop() {
            patch.push(v);
            for &w in adjacency.of(v as usize) {
                if budget[w as usize] >= 0 && !seen[w as usize] {
                    seen[w as usize] = true;
                    stack.push(w);
                }
            }
        }
        if !batch.is_empty() && batch.len() + patch.len() > BATCH {
            batches.push(std::mem::take(&mut batch));
        }
        batch.extend(patch);
    }
    if !batch.is_empty() {
        batches.push(batch);
    }
    drop(seen);
    let mut out = Correction {
        corrected,
        ..Correction::default()
    };
    // The faces of each vertex, to cut out a batch's piece of the mesh.
    let faces = vertex_faces(rest);
    let total = batches.len() as u64;
    let mut local = vec![u32::MAX; n];
    for (done, region) in batches.iter().enumerate() {
        // The piece: faces around the region and one ring beyond it, so
        // that the Laplacian rows of every vertex within a ring of a free
        // one are whole.
        let mut inner: Vec<u32> = region.clone();
        let mut mark = vec![];
        for &v in region {
            local[v as usize] = 0;
            mark.push(v);
        }
        for &v in region {
            for &w in adjacency.of(v as usize) {
                if local[w as usize] == u32::MAX {
                    local[w as usize] = 0;
                    mark.push(w);
                    inner.push(w);
                }
            }
        }
        let mut tri: Vec<u32> = Vec::new();
        for &v in &inner {
            tri.extend(faces.of(v));
        }
        tri.sort_unstable();
        tri.dedup();
        for &v in &mark {
            local[v as usize] = u32::MAX;
        }
        let mut piece = Mesh::default();
        let mut global: Vec<u32> = Vec::new();
        for &f in &tri {
            let t = rest.triangles[f as usize].map(|v| {
                if local[v as usize] == u32::MAX {
                    local[v as usize] = piece.vertices.len() as u32;
                    piece.vertices.push(rest.vertices[v as usize]);
                    global.push(v);
                }
                local[v as usize]
            });
            piece.triangles.push(t);
        }
        let lap = Laplacian::new(&piece);
        let mut free = vec![u32::MAX; global.len()];
        let mut x = vec![DVec3::ZERO; global.len()];
        let mut nf = 0u32;
        for (l, &g) in global.iter().enumerate() {
            let g = g as usize;
            if let Some(r) = shift[g] {
                x[l] = r;
            } else if budget[g] >= 0 {
                free[l] = nf;
                nf += 1;
            }
        }
        for &g in &global {
            local[g as usize] = u32::MAX;
        }
        let (q, mut rhs) = lap.biharmonic(&free, &x);
        out.bytes = out.bytes.max(q.bytes() * 3);
        solver::solve(&q, &mut rhs)?;
        for (l, &g) in global.iter().enumerate() {
            if free[l] != u32::MAX {
                positions[g as usize] += rhs[free[l] as usize];
            }
        }
        out.free += nf as usize;
        out.largest = out.largest.max(nf as usize);
        report(
            cb,
            Progress::Step {
                stage: Stage::Carry { pass },
                done: done as u64 + 1,
                total,
            },
        )?;
    }
    // Held vertices go to their targets (the patches' solves held them
    // there; those within the tolerance move alone).
    for (v, goal) in a
        .pairs
        .iter()
        .map(|&(v, k)| (v, targets[k as usize]))
        .chain(pins.iter().copied())
    {
        positions[v as usize] = goal;
    }
    out.pairs = a.pairs;
    out.unassigned = a.unassigned;
    Ok(out)
}

/// The mean edge length of `mesh` (m).
fn mean_edge(mesh: &Mesh) -> f64 {
    let n = mesh.triangles.len().max(1) as f64;
    mesh.triangles
        .iter()
        .map(|t| mesh.vertices[t[0] as usize].distance(mesh.vertices[t[1] as usize]))
        .sum::<f64>()
        / n
}

/// Compressed lists of each vertex's faces.
struct VertexFaces {
    start: Vec<u32>,
    list: Vec<u32>,
}

impl VertexFaces {
    fn of(&self, v: u32) -> &[u32] {
        &self.list[self.start[v as usize] as usize..self.start[v as usize + 1] as usize]
    }
}

fn vertex_faces(mesh: &Mesh) -> VertexFaces {
    let n = mesh.vertices.len();
    let mut start = vec![0u32; n + 1];
    for t in &mesh.triangles {
        for &v in t {
            start[v as usize + 1] += 1;
        }
    }
    for i in 0..n {
        start[i + 1] += start[i];
    }
    let mut fill = start.clone();
    let mut list = vec![0u32; start[n] as usize];
    for (f, t) in mesh.triangles.iter().enumerate() {
        for &v in t {
            list[fill[v as usize] as usize] = f as u32;
            fill[v as usize] += 1;
        }
    }
    VertexFaces { start, list }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::progress::Flow;
    use crate::query::MeshQuery;
    use crate::test_support::ball;

    #[test]
    fn a_fine_mesh_follows_the_coarse_meshs_stretch() {
        let coarse = ball(1.0, 0.2);
        let fine = ball(1.0, 0.05);
        // The coarse mesh stretched 20 % along x.
        let moved: Vec<DVec3> = coarse
            .vertices
            .iter()
            .map(|v| *v * DVec3::new(1.2, 1.0, 1.0))
            .collect();
        let carried = carry(&coarse, &moved, &fine);
        let worst = fine
            .vertices
            .iter()
            .zip(&carried)
            .map(|(p, q)| (*q - *p).distance(*p * DVec3::new(0.2, 0.0, 0.0)))
            .fold(0.0, f64::max);
        // The displacement is linear in x: carried within the smoothing's
        // blur of a coarse voxel.
        assert!(worst < 0.2 * 0.2, "{worst}");
        let stretched = Mesh {
            vertices: carried,
            triangles: fine.triangles.clone(),
        };
        assert!(crate::intersect::self_intersections(&stretched, 1).is_empty());
        assert!(stretched.volume() > 1.1 * fine.volume());
    }

    #[test]
    fn the_correction_puts_chosen_vertices_on_their_targets_and_moves_only_near_them() {
        let fine = ball(1.0, 0.05);
        let mut p = fine.vertices.clone();
        // Two targets about 3 cm off the surface, one far out (no vertex
        // picks it: an outlier).
        let targets = [
            DVec3::new(1.04, 0.01, 0.0),
            DVec3::new(0.0, 0.01, -1.03),
            DVec3::new(0.0, 5.0, 0.0),
        ];
        let mut steps = 0;
        let c = correct(
            &fine,
            &mut p,
            &targets,
            &[],
            0.005,
            0,
            &mut |_: Progress| {
                steps += 1;
                Flow::Continue
            },
        )
        .unwrap();
        assert_eq!(c.unassigned, vec![2]);
        assert_eq!(c.corrected, 2);
        assert!(steps >= 1);
        for &(v, k) in &c.pairs {
            assert_eq!(p[v as usize], targets[k as usize]);
        }
        let corrected = Mesh {
            vertices: p.clone(),
            triangles: fine.triangles.clone(),
        };
        let q = MeshQuery::new(&corrected);
        assert!(q.distance(targets[0]) < 1e-9 && q.distance(targets[1]) < 1e-9);
        // Far from the targets nothing moved.
        for (a, b) in fine.vertices.iter().zip(&p) {
            if a.distance(targets[0]) > 0.6 && a.distance(targets[1]) > 0.6 {
                assert_eq!(a, b);
            }
        }
    }

    #[test]
    fn points_outside_a_closed_mesh_are_found() {
        let m = ball(1.0, 0.1);
        let points = [
            DVec3::ZERO,
            DVec3::new(0.5, 0.2, -0.1),
            DVec3::new(1.5, 0.0, 0.0),
            DVec3::new(0.0, -3.0, 0.2),
        ];
        assert_eq!(outside(&m, &points), vec![2, 3]);
    }
}
