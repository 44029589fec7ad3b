//! The union mesh's discrete Laplace–Beltrami operator: the cotangent
//! stiffness matrix `K` (`Kᵢⱼ = −½(cot α + cot β)` over the two angles
//! facing edge `ij`, `Kᵢᵢ = −Σⱼ Kᵢⱼ`) and the lumped (barycentric) mass
//! `M` (a third of each face's area to each corner). The Laplacian energy
//! of positions `p` is `pᵀ K M⁻¹ K p`; [`Laplacian::biharmonic`] assembles
//! its matrix restricted to the free vertices. Built once on the rest
//! mesh; no I/O.

use glam::DVec3;

use crate::mesh::Mesh;
use crate::solver::Symmetric;

/// `K` as rows of `(column, value)` off the diagonal, the diagonal apart,
/// and `M`'s diagonal.
#[derive(Debug, Clone)]
pub struct Laplacian {
    /// Per vertex: its neighbours and `Kᵢⱼ` (sorted by neighbour).
    pub rows: Vec<Vec<(u32, f64)>>,
    /// `Kᵢᵢ`.
    pub diagonal: Vec<f64>,
    /// `Mᵢᵢ` (m²).
    pub mass: Vec<f64>,
}

impl Laplacian {
    /// The cotangent Laplacian and mass of `mesh`. A face of no area
    /// gives no weight; a vertex whose faces have no area gets a tiny
    /// mass, so `M⁻¹` stays finite.
    pub fn new(mesh: &Mesh) -> Laplacian {
        let n = mesh.vertices.len();
        let mut rows: Vec<Vec<(u32, f64)>> = vec![Vec::new(); n];
        let mut mass = vec![0.0; n];
        for t in &mesh.triangles {
            let p = t.map(|i| mesh.vertices[i as usize]);
            let double_area = (p[1] - p[0]).cross(p[2] - p[0]).length();
            if double_area <= 0.0 {
                continue;
            }
            for k in 0..3 {
                let (i, j, o) = (t[k], t[(k + 1) % 3], t[(k + 2) % 3]);
                let (a, b) = (
                    mesh.vertices[i as usize] - mesh.vertices[o as usize],
                    mesh.vertices[j as usize] - mesh.vertices[o as usize],
                );
                let cot = a.dot(b) / a.cross(b).length().max(1e-300);
                let w = -0.5 * cot;
                rows[i as usize].push((j, w));
                rows[j as usize].push((i, w));
                mass[t[k] as usize] += double_area / 6.0;
            }
        }
        let mut diagonal = vec![0.0; n];
        for (i, r) in rows.iter_mut().enumerate() {
            r.sort_unstable_by_key(|e| e.0);
            let mut merged: Vec<(u32, f64)> = Vec::with_capacity(r.len() / 2 + 1);
            for &(j, w) in r.iter() {
                match merged.last_mut() {
                    Some(last) if last.0 == j => last.1 += w,
                    _ => merged.push((j, w)),
                }
            }
            diagonal[i] = -merged.iter().map(|e| e.1).sum::<f64>();
            *r = merged;
        }
        let typical = mass.iter().copied().fold(0.0, f64::max) * 1e-9;
        for m in &mut mass {
            if *m <= 0.0 {
                *m = typical.max(1e-300);
            }
        }
        Laplacian {
            rows,
            diagonal,
            mass,
        }
    }

    /// `K x`.
    pub fn apply(&self, x: &[DVec3]) -> Vec<DVec3> {
        self.rows
            .iter()
            .enumerate()
            .map(|(i, r)| {
                r.iter()
                    .fold(x[i] * self.diagonal[i], |s, &(j, w)| s + x[j as usize] * w)
            })
            .collect()
    }

    /// The Laplacian energy `pᵀ K M⁻¹ K p` of positions `p`, summed over
    /// the three coordinates.
    pub fn energy(&self, p: &[DVec3]) -> f64 {
        let kp = self.apply(p);
        kp.iter()
            .zip(&self.mass)
            .map(|(v, m)| v.length_squared() / m)
            .sum()
    }

    /// `Q = K M⁻¹ K` restricted to the free vertices (`free[v]` is `v`'s
    /// index among them, or `u32::MAX` for a fixed one), its lower
    /// triangle, and `−Q_UF x_F` for the fixed vertices at `x` (`x` of a
    /// free vertex is ignored): the system of the free positions.
    pub fn biharmonic(&self, free: &[u32], x: &[DVec3]) -> (Symmetric, Vec<DVec3>) {
        let n = self.rows.len();
        let nf = free.iter().filter(|&&f| f != u32::MAX).count();
        // −Q x̃, x̃ the fixed positions with zeros at the free vertices.
        let fixed: Vec<DVec3> = (0..n)
            .map(|v| {
                if free[v] == u32::MAX {
                    x[v]
                } else {
                    DVec3::ZERO
                }
            })
            .collect();
        let mkx: Vec<DVec3> = self
            .apply(&fixed)
            .iter()
            .zip(&self.mass)
            .map(|(v, m)| *v / *m)
            .collect();
        let qx = self.apply(&mkx);
        let mut rhs = vec![DVec3::ZERO; nf];
        let mut order = vec![0u32; nf];
        for v in 0..n {
            if free[v] != u32::MAX {
                rhs[free[v] as usize] = -qx[v];
                order[free[v] as usize] = v as u32;
            }
        }
        // Column c of the lower triangle is row c of the upper one:
        // Q_cj for free j with index ≥ c.
        let mut col_ptr = Vec::with_capacity(nf + 1);
        let mut row_idx = Vec::new();
        let mut values = Vec::new();
        let mut acc = vec![0.0f64; nf];
        let mut mark = vec![u32::MAX; nf];
        let mut touched: Vec<u32> = Vec::new();
        col_ptr.push(0usize);
        for (c, &v) in order.iter().enumerate() {
            touched.clear();
            let v = v as usize;
            let mut add = |k: usize, kvk: f64, acc: &mut [f64], touched: &mut Vec<u32>| {
                let a = kvk / self.mass[k];
                let mut put = |j: usize, kkj: f64| {
                    let fj = free[j];
                    if fj == u32::MAX || (fj as usize) < c {
                        return;
                    }
                    if mark[fj as usize] != c as u32 {
                        mark[fj as usize] = c as u32;
                        acc[fj as usize] = 0.0;
                        touched.push(fj);
                    }
                    acc[fj as usize] += a * kkj;
                };
                put(k, self.diagonal[k]);
                for &(j, w) in &self.rows[k] {
                    put(j as usize, w);
                }
            };
            add(v, self.diagonal[v], &mut acc, &mut touched);
            for &(k, w) in &self.rows[v] {
                add(k as usize, w, &mut acc, &mut touched);
            }
            touched.sort_unstable();
            for &j in &touched {
                row_idx.push(j as usize);
                values.push(acc[j as usize]);
            }
            col_ptr.push(row_idx.len());
        }
        (
            Symmetric {
                n: nf,
                col_ptr,
                row_idx,
                values,
            },
            rhs,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A flat grid of squares cut into triangles, in the plane z = 0.
    fn flat(n: usize) -> Mesh {
        let mut m = Mesh::default();
        for j in 0..=n {
            for i in 0..=n {
                m.vertices.push(DVec3::new(i as f64, j as f64, 0.0));
            }
        }
        let at = |i: usize, j: usize| (j * (n + 1) + i) as u32;
        for j in 0..n {
            for i in 0..n {
                m.triangles.push([at(i, j), at(i + 1, j), at(i + 1, j + 1)]);
                m.triangles.push([at(i, j), at(i + 1, j + 1), at(i, j + 1)]);
            }
        }
        m
    }

    #[test]
    fn a_flat_grid_has_the_five_point_stencil_and_its_area_as_mass() {
        let m = flat(4);
        let l = Laplacian::new(&m);
        // An inner vertex of right triangles: weight 1 to its four axis
        // neighbours, 0 across the diagonals, 4 on the diagonal.
        let v = 2 * 5 + 2;
        assert!((l.diagonal[v] - 4.0).abs() < 1e-12);
        for &(j, w) in &l.rows[v] {
            let d = m.vertices[j as usize] - m.vertices[v];
            let want = if d.x != 0.0 && d.y != 0.0 { 0.0 } else { -1.0 };
            assert!((w - want).abs() < 1e-12, "{d}: {w}");
        }
        let area: f64 = l.mass.iter().sum();
        assert!((area - 16.0).abs() < 1e-12);
        // Rows sum to zero: constants are in K's kernel, and a plane (a
        // linear function) has no Laplacian inside.
        let lin: Vec<DVec3> = m
            .vertices
            .iter()
            .map(|p| DVec3::splat(2.0 * p.x - p.y))
            .collect();
        assert!(l.apply(&lin)[v].length() < 1e-12);
    }

    #[test]
    fn the_biharmonic_matrix_is_q_on_the_free_vertices() {
        let m = flat(3);
        let l = Laplacian::new(&m);
        let n = m.vertices.len();
        // Free: every other vertex.
        let mut free = vec![u32::MAX; n];
        let mut k = 0;
        for (v, f) in free.iter_mut().enumerate() {
            if v % 2 == 0 {
                *f = k;
                k += 1;
            }
        }
        let x: Vec<DVec3> = m.vertices.iter().map(|p| *p + DVec3::Z * p.x).collect();
        let (q, rhs) = l.biharmonic(&free, &x);
        // Q's columns by applying K M⁻¹ K to unit vectors.
        let col = |v: usize| {
            let mut e = vec![DVec3::ZERO; n];
            e[v] = DVec3::X;
            let ke = l.apply(&e);
            let mk: Vec<DVec3> = ke.iter().zip(&l.mass).map(|(a, b)| *a / *b).collect();
            l.apply(&mk)
        };
        for c in 0..n {
            if free[c] == u32::MAX {
                continue;
            }
            let qc = col(c);
            for r in 0..n {
                if free[r] == u32::MAX || free[r] < free[c] {
                    continue;
                }
                let got = q.get(free[r] as usize, free[c] as usize);
                assert!((got - qc[r].x).abs() < 1e-12, "({r}, {c})");
            }
        }
        // The right side: −Σ over fixed j of Q_ij x_j.
        for i in 0..n {
            if free[i] == u32::MAX {
                continue;
            }
            let mut want = DVec3::ZERO;
            for j in 0..n {
                if free[j] == u32::MAX {
                    want -= x[j] * col(j)[i].x;
                }
            }
            assert!((rhs[free[i] as usize] - want).length() < 1e-12);
        }
    }
}
