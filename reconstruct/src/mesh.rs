//! A triangle mesh and the checks a closed surface must pass: every edge
//! shared by exactly two faces in opposite directions (watertight and
//! consistently oriented), its connected pieces, their Euler
//! characteristics and signed volumes (positive: faces outward). No I/O:
//! writing PLY, OBJ or STL is the caller's.

use glam::DVec3;

use crate::grid::FastMap;

/// A triangle mesh.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Mesh {
    /// Vertex positions (m).
    pub vertices: Vec<DVec3>,
    /// Faces, counter-clockwise seen from outside.
    pub triangles: Vec<[u32; 3]>,
}

/// What is wrong with a surface that should be closed.
#[derive(Debug, Clone, PartialEq, Eq)]
#[non_exhaustive]
pub enum SurfaceFault {
    /// A directed edge used by more than one face.
    RepeatedEdge {
        /// From vertex.
        from: u32,
        /// To vertex.
        to: u32,
    },
    /// An edge with no face on its other side.
    OpenEdge {
        /// From vertex.
        from: u32,
        /// To vertex.
        to: u32,
    },
    /// A vertex whose faces make more than one fan (two sheets touching
    /// at a point).
    PinchedVertex {
        /// The vertex.
        vertex: u32,
    },
    /// A face naming the same vertex twice, or a vertex not in the mesh.
    BadFace {
        /// The face.
        face: usize,
    },
}

impl Mesh {
    /// Whether the surface is closed and consistently oriented: each
    /// directed edge used once and its reverse once.
    pub fn check_closed(&self) -> Result<(), SurfaceFault> {
        let n = self.vertices.len() as u32;
        let mut directed: FastMap<(u32, u32), u32> = FastMap::default();
        directed.reserve(self.triangles.len() * 3);
        for (fi, t) in self.triangles.iter().enumerate() {
            if t.iter().any(|&v| v >= n) || t[0] == t[1] || t[1] == t[2] || t[0] == t[2] {
                return Err(SurfaceFault::BadFace { face: fi });
            }
            for k in 0..3 {
                let e = (t[k], t[(k + 1) % 3]);
                if directed.insert(e, fi as u32).is_some() {
                    return Err(SurfaceFault::RepeatedEdge { from: e.0, to: e.1 });
                }
            }
        }
        for &(a, b) in directed.keys() {
            if !directed.contains_key(&(b, a)) {
                return Err(SurfaceFault::OpenEdge { from: a, to: b });
            }
        }
        self.check_fans()
    }

    /// Whether each vertex's faces make one fan: around vertex `v`, face
    /// `(v, a, b)` leads from `a` to `b`, and following those steps from
    /// any face must pass every face at `v` before it comes back.
    fn check_fans(&self) -> Result<(), SurfaceFault> {
        let n = self.vertices.len();
        let mut start = vec![0u32; n + 1];
        for t in &self.triangles {
            for &v in t {
                start[v as usize + 1] += 1;
            }
        }
        for i in 0..n {
            start[i + 1] += start[i];
        }
        let mut fill = start.clone();
        let mut steps = vec![(0u32, 0u32); self.triangles.len() * 3];
        for t in &self.triangles {
            for k in 0..3 {
                let v = t[k] as usize;
                steps[fill[v] as usize] = (t[(k + 1) % 3], t[(k + 2) % 3]);
                fill[v] += 1;
            }
        }
        for v in 0..n {
            let fan = &steps[start[v] as usize..start[v + 1] as usize];
            if fan.is_empty() {
                continue;
            }
            let first = fan[0].0;
            let mut at = fan[0].1;
            let mut walked = 1;
            while at != first {
                match fan.iter().find(|s| s.0 == at) {
                    Some(s) => at = s.1,
                    None => {
                        return Err(SurfaceFault::OpenEdge {
                            from: v as u32,
                            to: at,
                        });
                    }
                }
                walked += 1;
                if walked > fan.len() {
                    break;
                }
            }
            if walked != fan.len() {
                return Err(SurfaceFault::PinchedVertex { vertex: v as u32 });
            }
        }
        Ok(())
    }

    /// The connected pieces: per face, the index of its piece (faces that
    /// share a vertex are in one piece), and the number of pieces.
    pub fn pieces(&self) -> (Vec<u32>, usize) {
        let n = self.vertices.len();
        let mut parent: Vec<u32> = (0..n as u32).collect();
        fn root(p: &mut [u32], mut x: u32) -> u32 {
            while p[x as usize] != x {
                p[x as usize] = p[p[x as usize] as usize];
                x = p[x as usize];
            }
            x
        }
        for t in &self.triangles {
            let a = root(&mut parent, t[0]);
            for &v in &t[1..] {
                let b = root(&mut parent, v);
                if a != b {
                    parent[b as usize] = a;
                }
            }
        }
        let mut label: FastMap<u32, u32> = FastMap::default();
        let mut out = Vec::with_capacity(self.triangles.len());
        for t in &self.triangles {
            let r = root(&mut parent, t[0]);
            let next = label.len() as u32;
            out.push(*label.entry(r).or_insert(next));
        }
        (out, label.len())
    }

    /// Per piece: its Euler characteristic V − E + F (2 for a sphere's
    /// topology, 0 for a torus') and its signed volume (m³, positive when
    /// the faces point outward).
    pub fn piece_figures(&self) -> Vec<(i64, f64)> {
        let (of, count) = self.pieces();
        let mut v = vec![FastMap::<u32, ()>::default(); count];
        let mut e = vec![0i64; count];
        let mut f = vec![0i64; count];
        let mut vol = vec![0.0f64; count];
        for (t, &p) in self.triangles.iter().zip(&of) {
            let p = p as usize;
            f[p] += 1;
            e[p] += 3; // each edge twice over the piece: halved below
            for &x in t {
                v[p].insert(x, ());
            }
            let [a, b, c] = t.map(|i| self.vertices[i as usize]);
            vol[p] += a.dot(b.cross(c)) / 6.0;
        }
        (0..count)
            .map(|p| (v[p].len() as i64 - e[p] / 2 + f[p], vol[p]))
            .collect()
    }

    /// The enclosed volume (m³): the sum of the pieces' signed volumes.
    pub fn volume(&self) -> f64 {
        self.triangles
            .iter()
            .map(|t| {
                let [a, b, c] = t.map(|i| self.vertices[i as usize]);
                a.dot(b.cross(c)) / 6.0
            })
            .sum()
    }

    /// The pieces as meshes of their own (each with only the vertices it
    /// uses), in the order [`Mesh::pieces`] numbers them.
    pub fn split_pieces(&self) -> Vec<Mesh> {
        let (of, count) = self.pieces();
        let mut map = vec![u32::MAX; self.vertices.len()];
        let mut out = vec![Mesh::default(); count];
        for (t, &p) in self.triangles.iter().zip(&of) {
            let m = &mut out[p as usize];
            let f = t.map(|v| {
                if map[v as usize] == u32::MAX {
                    map[v as usize] = m.vertices.len() as u32;
                    m.vertices.push(self.vertices[v as usize]);
                }
                map[v as usize]
            });
            m.triangles.push(f);
        }
        out
    }

    /// The meshes `parts` as one.
    pub fn join(parts: &[Mesh]) -> Mesh {
        let mut out = Mesh::default();
        for m in parts {
            let off = out.vertices.len() as u32;
            out.vertices.extend(&m.vertices);
            out.triangles
                .extend(m.triangles.iter().map(|t| t.map(|v| v + off)));
        }
        out
    }

    /// Per vertex, its neighbours (sorted, each once).
    pub fn neighbours(&self) -> Vec<Vec<u32>> {
        let mut out = vec![Vec::new(); self.vertices.len()];
        for t in &self.triangles {
            for k in 0..3 {
                let (a, b) = (t[k], t[(k + 1) % 3]);
                out[a as usize].push(b);
                out[b as usize].push(a);
            }
        }
        for n in &mut out {
            n.sort_unstable();
            n.dedup();
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tetrahedron() -> Mesh {
        Mesh {
            vertices: vec![DVec3::ZERO, DVec3::X, DVec3::Y, DVec3::Z],
            triangles: vec![[0, 2, 1], [0, 1, 3], [0, 3, 2], [1, 2, 3]],
        }
    }

    #[test]
    fn a_tetrahedron_is_closed_with_outward_faces() {
        let m = tetrahedron();
        assert_eq!(m.check_closed(), Ok(()));
        let f = m.piece_figures();
        assert_eq!(f.len(), 1);
        assert_eq!(f[0].0, 2);
        assert!((f[0].1 - 1.0 / 6.0).abs() < 1e-12);
    }

    #[test]
    fn a_missing_or_flipped_face_is_found() {
        let mut m = tetrahedron();
        m.triangles.pop();
        assert!(matches!(
            m.check_closed(),
            Err(SurfaceFault::OpenEdge { .. })
        ));
        let mut m = tetrahedron();
        m.triangles[3] = [1, 3, 2];
        assert!(matches!(
            m.check_closed(),
            Err(SurfaceFault::RepeatedEdge { .. })
        ));
        let mut m = tetrahedron();
        m.triangles[0] = [0, 0, 1];
        assert_eq!(m.check_closed(), Err(SurfaceFault::BadFace { face: 0 }));
    }

    #[test]
    fn two_tetrahedra_sharing_a_corner_are_pinched_there() {
        let mut m = tetrahedron();
        let t = tetrahedron();
        // The second one's vertex 0 is the first one's vertex 3.
        m.vertices
            .extend(t.vertices[1..].iter().map(|v| *v + DVec3::Z));
        let map = |i: u32| if i == 0 { 3 } else { i + 3 };
        m.triangles.extend(t.triangles.iter().map(|f| f.map(map)));
        assert_eq!(
            m.check_closed(),
            Err(SurfaceFault::PinchedVertex { vertex: 3 })
        );
    }

    #[test]
    fn two_apart_tetrahedra_are_two_pieces() {
        let mut m = tetrahedron();
        let t = tetrahedron();
        m.vertices
            .extend(t.vertices.iter().map(|v| *v + DVec3::X * 5.0));
        m.triangles
            .extend(t.triangles.iter().map(|f| f.map(|i| i + 4)));
        assert_eq!(m.pieces().1, 2);
        assert_eq!(m.neighbours()[0], vec![1, 2, 3]);
        let parts = m.split_pieces();
        assert_eq!(parts.len(), 2);
        assert!(
            parts
                .iter()
                .all(|p| p.vertices.len() == 4 && p.check_closed().is_ok())
        );
        assert_eq!(
            parts
                .iter()
                .filter(|p| p.vertices.iter().all(|v| v.x >= 5.0))
                .count(),
            1
        );
        let joined = Mesh::join(&parts);
        assert_eq!(joined.check_closed(), Ok(()));
        assert!((joined.volume() - m.volume()).abs() < 1e-12);
    }
}
