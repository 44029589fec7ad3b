//! Whether a mesh cuts through itself: pairs of faces that share no
//! vertex and overlap in space, by the separating axis test (two triangles
//! are apart iff some axis among their normals, the cross products of
//! their edges and, for triangles in one plane, the in-plane normals of
//! their edges separates their projections), with faces bucketed in a 3D
//! grid so only neighbours are compared. Touching counts as apart (within
//! a relative 1e-12). Faces that share a vertex are not compared. No I/O.

use glam::DVec3;

use crate::grid::FastMap;
use crate::mesh::Mesh;

/// Whether triangles `a` and `b` overlap (share a point beyond touching).
pub fn triangles_cross(a: [DVec3; 3], b: [DVec3; 3]) -> bool {
    let ea = [a[1] - a[0], a[2] - a[1], a[0] - a[2]];
    let eb = [b[1] - b[0], b[2] - b[1], b[0] - b[2]];
    let (na, nb) = (ea[0].cross(ea[1]), eb[0].cross(eb[1]));
    let scale = ea.iter().chain(&eb).map(|e| e.length()).fold(0.0, f64::max);
    let mut axes: Vec<DVec3> = vec![na, nb];
    for x in &ea {
        for y in &eb {
            axes.push(x.cross(*y));
        }
    }
    for e in ea.iter().chain(&eb) {
        axes.push(na.cross(*e));
        axes.push(nb.cross(*e));
    }
    for axis in axes {
        let len = axis.length();
        if len <= 1e-12 * scale * scale {
            continue;
        }
        let d = axis / len;
        let (alo, ahi) = span(&a, d);
        let (blo, bhi) = span(&b, d);
        let tol = 1e-12 * scale;
        let gap = (blo - ahi).max(alo - bhi);
        // Apart, or touching; but two flat spans at one place are the two
        // triangles in one plane, which this axis does not decide.
        let flat = ahi - alo <= tol && bhi - blo <= tol;
        if gap > tol || (gap >= -tol && !flat) {
            return false;
        }
    }
    true
}

fn span(t: &[DVec3; 3], d: DVec3) -> (f64, f64) {
    let p = [t[0].dot(d), t[1].dot(d), t[2].dot(d)];
    (p[0].min(p[1]).min(p[2]), p[0].max(p[1]).max(p[2]))
}

/// Up to `limit` pairs of faces of `mesh` that share no vertex and cross.
pub fn self_intersections(mesh: &Mesh, limit: usize) -> Vec<(u32, u32)> {
    crossings_near(mesh, None, mean_edge(mesh), limit)
}

/// The mean length of the faces' first edges: the bucket size is twice it.
pub fn mean_edge(mesh: &Mesh) -> f64 {
    let n = mesh.triangles.len().max(1);
    mesh.triangles
        .iter()
        .map(|t| mesh.vertices[t[0] as usize].distance(mesh.vertices[t[1] as usize]))
        .sum::<f64>()
        / n as f64
}

/// A face's bounding box.
#[inline]
fn face_box(mesh: &Mesh, f: usize) -> (DVec3, DVec3) {
    let p = mesh.triangles[f].map(|i| mesh.vertices[i as usize]);
    (p[0].min(p[1]).min(p[2]), p[0].max(p[1]).max(p[2]))
}

/// [`self_intersections`] among the pairs with at least one face that
/// `near` marks (all pairs without it), faces bucketed in cells of twice
/// `edge` (any size finds every pair; about twice the mean edge,
/// [`mean_edge`], finds them fastest).
///
/// With `near`, only the cells its faces touch are bucketed, and only the
/// faces in them keep their boxes: a few rounds of untangling on a mesh of
/// millions of faces pass over the faces once a round, holding nothing
/// per face.
pub fn crossings_near(
    mesh: &Mesh,
    near: Option<&[bool]>,
    edge: f64,
    limit: usize,
) -> Vec<(u32, u32)> {
    let cell = (2.0 * edge).max(1e-9);
    let key = |x: f64| (x / cell).floor() as i32;
    let cover = |lo: DVec3, hi: DVec3| {
        (key(lo.x)..=key(hi.x)).flat_map(move |i| {
            (key(lo.y)..=key(hi.y))
                .flat_map(move |j| (key(lo.z)..=key(hi.z)).map(move |k| [i, j, k]))
        })
    };
    let mut cells: FastMap<[i32; 3], Vec<u32>> = FastMap::default();
    let mut kept: FastMap<u32, (DVec3, DVec3)> = FastMap::default();
    let all: Vec<(DVec3, DVec3)>;
    let boxes: &dyn Fn(u32) -> (DVec3, DVec3) = match near {
        None => {
            all = (0..mesh.triangles.len())
                .map(|f| face_box(mesh, f))
                .collect();
            for (f, &(lo, hi)) in all.iter().enumerate() {
                for c in cover(lo, hi) {
                    cells.entry(c).or_default().push(f as u32);
                }
            }
            &|f: u32| all[f as usize]
        }
        Some(m) => {
            // Only the cells the marked faces touch can hold a pair to test.
            let mut wanted: FastMap<[i32; 3], ()> = FastMap::default();
            for f in (0..mesh.triangles.len()).filter(|&f| m[f]) {
                let (lo, hi) = face_box(mesh, f);
                wanted.extend(cover(lo, hi).map(|c| (c, ())));
            }
            if wanted.is_empty() {
                return Vec::new();
            }
            for f in 0..mesh.triangles.len() {
                let (lo, hi) = face_box(mesh, f);
                let mut any = false;
                for c in cover(lo, hi) {
                    if wanted.contains_key(&c) {
                        cells.entry(c).or_default().push(f as u32);
                        any = true;
                    }
                }
                if any {
                    kept.insert(f as u32, (lo, hi));
                }
            }
            &|f: u32| kept[&f]
        }
    };
    let mut out = Vec::new();
    for (c, faces) in &cells {
        for (x, &f) in faces.iter().enumerate() {
            for &g in &faces[x + 1..] {
                if near.is_some_and(|m| !m[f as usize] && !m[g as usize]) {
                    continue;
                }
                let (tf, tg) = (mesh.triangles[f as usize], mesh.triangles[g as usize]);
                if tf.iter().any(|v| tg.contains(v)) {
                    continue;
                }
                let (bf, bg) = (boxes(f), boxes(g));
                let lo = bf.0.max(bg.0);
                if lo.cmpgt(bf.1.min(bg.1)).any() {
                    continue;
                }
                // Compare each pair once: in the cell holding the low
                // corner of the boxes' overlap.
                if [key(lo.x), key(lo.y), key(lo.z)] != *c {
                    continue;
                }
                let pf = tf.map(|i| mesh.vertices[i as usize]);
                let pg = tg.map(|i| mesh.vertices[i as usize]);
                if triangles_cross(pf, pg) {
                    out.push((f.min(g), f.max(g)));
                    if out.len() >= limit {
                        return out;
                    }
                }
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn t(a: [f64; 3], b: [f64; 3], c: [f64; 3]) -> [DVec3; 3] {
        [DVec3::from(a), DVec3::from(b), DVec3::from(c)]
    }

    #[test]
    fn crossing_touching_apart_and_coplanar_triangles() {
        let base = t([0.0, 0.0, 0.0], [2.0, 0.0, 0.0], [0.0, 2.0, 0.0]);
        // Pierces the base.
        assert!(triangles_cross(
            base,
            t([0.5, 0.5, -1.0], [0.5, 0.5, 1.0], [1.0, 0.2, 1.0])
        ));
        // Above it.
        assert!(!triangles_cross(
            base,
            t([0.5, 0.5, 0.1], [0.5, 1.5, 1.0], [1.0, 0.2, 1.0])
        ));
        // Standing on it (touching at a point only).
        assert!(!triangles_cross(
            base,
            t([0.5, 0.5, 0.0], [0.5, 0.5, 1.0], [1.0, 0.2, 1.0])
        ));
        // In its plane, overlapping; in its plane, beside it.
        assert!(triangles_cross(
            base,
            t([0.5, 0.5, 0.0], [3.0, 0.5, 0.0], [0.5, 3.0, 0.0])
        ));
        assert!(!triangles_cross(
            base,
            t([2.5, 0.0, 0.0], [4.0, 0.0, 0.0], [2.5, 2.0, 0.0])
        ));
    }

    #[test]
    fn a_folded_surface_is_found_and_a_closed_one_is_clean() {
        use crate::grid::Grid;
        use crate::progress::{Flow, Progress};
        let mut g = Grid::new();
        for i in 0..6 {
            for j in 0..5 {
                for k in 0..4 {
                    g.set(i, j, k);
                }
            }
        }
        let mut m =
            crate::surface::boundary(&g, 1.0, 0, &mut |_: Progress| Flow::Continue).unwrap();
        assert!(self_intersections(&m, 10).is_empty());
        // Push one vertex of the top through the bottom.
        let top = (0..m.vertices.len())
            .max_by(|&a, &b| {
                let score = |v: DVec3| v.z * 100.0 - (v.x - 3.0).abs() - (v.y - 2.5).abs();
                score(m.vertices[a]).total_cmp(&score(m.vertices[b]))
            })
            .unwrap();
        m.vertices[top].z = -2.0;
        assert!(!self_intersections(&m, 10).is_empty());
    }
}
