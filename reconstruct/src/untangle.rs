//! Where the deformed surface cuts through itself (a fold, mostly where
//! two turtles meet at a sharp crease and the smooth solution overshoots
//! it), the free vertices around the crossing faces are relaxed towards
//! the average of their neighbours, a few steps at a time, until no face
//! crosses another or the rounds run out. Held vertices (on their splay
//! points, or pinned by Constraint 2) do not move while the free ones can
//! still undo the fold; when relaxing them stops helping, the held
//! vertices of the faces still crossing are let go (their splay points
//! are then outliers: two points that no surface passes through without
//! folding) and relaxed too. No I/O.

use glam::DVec3;

use crate::intersect::{crossings_near, mean_edge};
use crate::mesh::Mesh;

/// How many rounds of finding the crossings and relaxing around them.
pub const ROUNDS: usize = 20;
/// Relaxation steps per round.
const STEPS: usize = 4;
/// How many rings of neighbours around a crossing face are relaxed.
const RINGS: usize = 3;

/// What untangling left.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Untangled {
    /// Pairs of faces still crossing.
    pub crossings: usize,
    /// Held vertices let go.
    pub released: Vec<u32>,
}

/// Relaxes `mesh`'s free vertices (`held[v]` false) around its
/// self-intersections, letting held ones go when that stops helping.
pub fn untangle(mesh: &mut Mesh, held: &[bool]) -> Untangled {
    untangle_rounds(mesh, held, ROUNDS)
}

/// [`untangle`] with at most `rounds` rounds (a mesh of millions of
/// faces carried from a coarse one gets few: its folds are mostly the
/// coarse mesh's, which the coarse untangling already worked on).
pub fn untangle_rounds(mesh: &mut Mesh, held: &[bool], rounds: usize) -> Untangled {
    let neighbours = mesh.neighbours();
    let mut held = held.to_vec();
    let mut out = Untangled::default();
    // One bucket size for every round: relaxing moves vertices little.
    let edge = mean_edge(mesh);
    let mut crossing = crossings_near(mesh, None, edge, usize::MAX);
    let (mut best, mut stuck) = (crossing.len(), 0);
    for _ in 0..rounds {
        if crossing.is_empty() {
            return out;
        }
        if stuck >= 2 {
            // The free vertices cannot undo these: let their held ones go.
            for &(a, b) in &crossing {
                for f in [a, b] {
                    for &v in &mesh.triangles[f as usize] {
                        if held[v as usize] {
                            held[v as usize] = false;
                            out.released.push(v);
                        }
                    }
                }
            }
            stuck = 0;
        }
        let mut region = vec![false; mesh.vertices.len()];
        let mut front: Vec<u32> = Vec::new();
        for &(a, b) in &crossing {
            for f in [a, b] {
                for &v in &mesh.triangles[f as usize] {
                    if !region[v as usize] {
                        region[v as usize] = true;
                        front.push(v);
                    }
                }
            }
        }
        for _ in 0..RINGS {
            let mut next = Vec::new();
            for &v in &front {
                for &w in &neighbours[v as usize] {
                    if !region[w as usize] {
                        region[w as usize] = true;
                        next.push(w);
                    }
                }
            }
            front = next;
        }
        let moving: Vec<usize> = (0..region.len())
            .filter(|&v| region[v] && !held[v])
            .collect();
        for _ in 0..STEPS {
            let new: Vec<DVec3> = moving
                .iter()
                .map(|&v| {
                    let n = &neighbours[v];
                    let avg = n.iter().map(|&w| mesh.vertices[w as usize]).sum::<DVec3>()
                        / n.len() as f64;
                    (mesh.vertices[v] + avg) * 0.5
                })
                .collect();
            for (&v, p) in moving.iter().zip(new) {
                mesh.vertices[v] = p;
            }
        }
        // Only faces near the moved vertices can have begun or ceased
        // to cross.
        let mut near = vec![false; mesh.triangles.len()];
        for (f, t) in mesh.triangles.iter().enumerate() {
            near[f] = t.iter().any(|&v| region[v as usize]);
        }
        let kept: Vec<(u32, u32)> = crossing
            .iter()
            .copied()
            .filter(|&(a, b)| !near[a as usize] && !near[b as usize])
            .collect();
        crossing = crossings_near(mesh, Some(&near), edge, usize::MAX);
        crossing.extend(kept);
        if crossing.len() < best {
            (best, stuck) = (crossing.len(), 0);
        } else {
            stuck += 1;
        }
    }
    out.crossings = crossing.len();
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::grid::Grid;
    use crate::intersect::self_intersections;
    use crate::progress::{Flow, Progress};

    #[test]
    fn a_held_vertex_through_the_far_side_is_let_go() {
        let mut g = Grid::new();
        for i in 0..8 {
            for j in 0..8 {
                for k in 0..3 {
                    g.set(i, j, k);
                }
            }
        }
        let mut m =
            crate::surface::boundary(&g, 1.0, 0, &mut |_: Progress| Flow::Continue).unwrap();
        let top = (0..m.vertices.len())
            .max_by(|&a, &b| {
                let score = |v: DVec3| v.z * 100.0 - (v.x - 4.0).abs() - (v.y - 4.0).abs();
                score(m.vertices[a]).total_cmp(&score(m.vertices[b]))
            })
            .unwrap();
        m.vertices[top].z = -3.0;
        let mut held = vec![false; m.vertices.len()];
        held[top] = true;
        let u = untangle(&mut m, &held);
        assert_eq!(u.crossings, 0);
        assert_eq!(u.released, vec![top as u32]);
        assert!(self_intersections(&m, 1).is_empty());
    }

    #[test]
    fn a_vertex_pushed_through_the_far_side_is_relaxed_back_and_held_ones_stay() {
        let mut g = Grid::new();
        for i in 0..8 {
            for j in 0..8 {
                for k in 0..3 {
                    g.set(i, j, k);
                }
            }
        }
        let mut m =
            crate::surface::boundary(&g, 1.0, 0, &mut |_: Progress| Flow::Continue).unwrap();
        let top = (0..m.vertices.len())
            .max_by(|&a, &b| {
                let score = |v: DVec3| v.z * 100.0 - (v.x - 4.0).abs() - (v.y - 4.0).abs();
                score(m.vertices[a]).total_cmp(&score(m.vertices[b]))
            })
            .unwrap();
        let lowest = m.vertices.iter().map(|v| v.z).fold(f64::INFINITY, f64::min);
        m.vertices[top].z = lowest - 1.0;
        assert!(!self_intersections(&m, 1).is_empty());
        // Hold one vertex of the bottom face, away from the fold.
        let held_v = (0..m.vertices.len())
            .find(|&v| m.vertices[v].z == lowest && m.vertices[v].x < 2.0)
            .unwrap();
        let mut held = vec![false; m.vertices.len()];
        held[held_v] = true;
        let before = m.vertices[held_v];
        assert_eq!(untangle(&mut m, &held), Untangled::default());
        assert!(self_intersections(&m, 1).is_empty());
        assert_eq!(m.vertices[held_v], before);
        assert_eq!(m.check_closed(), Ok(()));
        assert!(m.volume() > 0.0);
    }
}
