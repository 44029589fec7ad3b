//! The biharmonic deformation of the union mesh (PMLS's "Optimization",
//! after Jacobson et al. 2010): new positions `p` minimising the
//! Laplacian energy `pᵀ K M⁻¹ K p` of the rest mesh's cotangent operator
//! (`crate::laplacian`), with chosen vertices held at given positions,
//! by one sparse symmetric solve (`crate::solver`). A piece of the mesh
//! with no held vertex stays where it is (its energy has no minimum
//! otherwise).
//!
//! [`sight_line_samples`] is Constraint 2's first half: points along each
//! station → splay segment, and the station itself, that the deformed
//! surface leaves outside; the caller pins rest vertices for them and
//! solves again. No I/O.

use glam::DVec3;

use crate::ReconstructError;
use crate::laplacian::Laplacian;
use crate::mesh::Mesh;
use crate::query::MeshQuery;
use crate::solver::{self, Symmetric};

/// The positions minimising the Laplacian energy with `held` vertices at
/// their given positions (a vertex held twice keeps the last).
pub fn biharmonic(
    rest: &Mesh,
    lap: &Laplacian,
    held: &[(u32, DVec3)],
) -> Result<(Vec<DVec3>, Symmetric), ReconstructError> {
    let n = rest.vertices.len();
    let mut x = rest.vertices.clone();
    let mut is_held = vec![false; n];
    for &(v, p) in held {
        x[v as usize] = p;
        is_held[v as usize] = true;
    }
    // A piece with no held vertex is held where it is.
    let (of, count) = rest.pieces();
    let mut piece_held = vec![false; count];
    let mut vertex_piece = vec![u32::MAX; n];
    for (t, &p) in rest.triangles.iter().zip(&of) {
        for &v in t {
            vertex_piece[v as usize] = p;
        }
    }
    for v in 0..n {
        if is_held[v] && vertex_piece[v] != u32::MAX {
            piece_held[vertex_piece[v] as usize] = true;
        }
    }
    let mut free = vec![u32::MAX; n];
    let mut nf = 0u32;
    for v in 0..n {
        let p = vertex_piece[v];
        if !is_held[v] && p != u32::MAX && piece_held[p as usize] {
            free[v] = nf;
            nf += 1;
        }
    }
    let (q, mut rhs) = lap.biharmonic(&free, &x);
    solver::solve(&q, &mut rhs)?;
    for v in 0..n {
        if free[v] != u32::MAX {
            x[v] = rhs[free[v] as usize];
        }
    }
    Ok((x, q))
}

/// Points of the segments from each station to its splay points that lie
/// outside `deformed`, every `spacing` metres from the station (the
/// station included) up to `spacing` short of the splay point (which the
/// surface passes through). `segments` are `(station, splay point)`.
pub fn sight_line_samples(
    deformed: &Mesh,
    segments: &[(DVec3, DVec3)],
    spacing: f64,
) -> Vec<DVec3> {
    let query = MeshQuery::new(deformed);
    let mut out = Vec::new();
    let mut stations: Vec<DVec3> = Vec::new();
    for &(s, c) in segments {
        let len = s.distance(c);
        if stations.last() != Some(&s) {
            stations.push(s);
        }
        let steps = ((len - spacing) / spacing).floor();
        if steps < 1.0 {
            continue;
        }
        let d = (c - s) / len;
        for k in 1..=steps as usize {
            let p = s + d * (k as f64 * spacing);
            if !query.contains(p) {
                out.push(p);
            }
        }
    }
    stations.sort_by(|a, b| {
        a.to_array()
            .partial_cmp(&b.to_array())
            .unwrap_or(std::cmp::Ordering::Equal)
    });
    stations.dedup();
    for s in stations {
        if !query.contains(s) {
            out.push(s);
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::test_support::ball;

    #[test]
    fn held_vertices_stay_and_the_rest_lowers_the_energy() {
        let m = ball(1.0, 0.2);
        let lap = Laplacian::new(&m);
        // Hold every 7th vertex pushed out by 10 %.
        let held: Vec<(u32, DVec3)> = (0..m.vertices.len() as u32)
            .step_by(7)
            .map(|v| (v, m.vertices[v as usize] * 1.1))
            .collect();
        let (p, _) = biharmonic(&m, &lap, &held).unwrap();
        for &(v, want) in &held {
            assert_eq!(p[v as usize], want);
        }
        // The minimiser beats any other placement with the same held
        // vertices: the rest positions (scaled where held) and small
        // nudges of the solution.
        let mut naive = m.vertices.clone();
        for &(v, w) in &held {
            naive[v as usize] = w;
        }
        let e = lap.energy(&p);
        assert!(e < lap.energy(&naive), "{e} vs {}", lap.energy(&naive));
        for k in [1usize, 5, 11] {
            if held.iter().any(|h| h.0 as usize == k) {
                continue;
            }
            let mut nudged = p.clone();
            nudged[k] += DVec3::new(0.01, -0.02, 0.005);
            assert!(lap.energy(&nudged) > e);
        }
        // The solution is linear in the held positions and moves with
        // them: held positions scaled by 1.1 and shifted by t give the
        // solution scaled and shifted alike.
        let t = DVec3::new(3.0, -1.0, 2.0);
        let moved: Vec<(u32, DVec3)> = held.iter().map(|&(v, w)| (v, w * 1.1 + t)).collect();
        let (q, _) = biharmonic(&m, &lap, &moved).unwrap();
        let worst = q
            .iter()
            .zip(&p)
            .map(|(a, b)| a.distance(*b * 1.1 + t))
            .fold(0.0, f64::max);
        assert!(worst < 1e-9, "{worst}");
    }

    #[test]
    fn a_piece_with_no_held_vertex_stays_put() {
        let mut m = ball(0.5, 0.2);
        let other = ball(0.5, 0.2);
        let off = m.vertices.len() as u32;
        m.vertices
            .extend(other.vertices.iter().map(|v| *v + DVec3::X * 5.0));
        m.triangles
            .extend(other.triangles.iter().map(|t| t.map(|i| i + off)));
        let lap = Laplacian::new(&m);
        let (p, _) = biharmonic(&m, &lap, &[(0, m.vertices[0] * 2.0)]).unwrap();
        assert_eq!(p[off as usize..], m.vertices[off as usize..]);
    }

    #[test]
    fn sight_lines_poking_out_are_sampled_where_they_leave() {
        let m = ball(1.0, 0.1);
        // One segment from the centre to 1.5 m out: about 0.55 m of it
        // outside the 0.95 m surface; one inside.
        let segs = [
            (DVec3::ZERO, DVec3::new(1.5, 0.0, 0.0)),
            (DVec3::ZERO, DVec3::new(0.0, 0.5, 0.0)),
        ];
        let s = sight_line_samples(&m, &segs, 0.1);
        assert!(!s.is_empty());
        assert!(
            s.iter().all(|p| p.y == 0.0 && p.x > 0.85 && p.x < 1.45),
            "{s:?}"
        );
        assert!((4..=6).contains(&s.len()), "{}", s.len());
        // A station outside is a sample itself.
        let s = sight_line_samples(&m, &[(DVec3::X * 3.0, DVec3::X * 3.05)], 0.1);
        assert_eq!(s, vec![DVec3::X * 3.0]);
    }
}
