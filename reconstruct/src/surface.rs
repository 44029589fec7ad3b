//! The boundary of the set voxels as a closed triangle mesh, by marching
//! tetrahedra.
//!
//! What was looked at: `fast-surface-nets` (well kept, fast, dense chunks
//! of signed distances; its surface nets put one vertex per cell and join
//! them by quads, which on a binary grid is not a manifold where two
//! sheets meet at a cell) and the marching cubes crates (`mcubes`,
//! `isosurface`: dense grids, and the 15-case table leaves holes or
//! non-manifold edges in ambiguous cells unless cases are resolved with
//! care). Neither takes a sparse blocked grid, and the deformation needs
//! a closed 2-manifold whatever the voxels are, so this is written here:
//! each cell between eight voxel centres is cut into the six tetrahedra
//! of its main diagonal (the Freudenthal cut, the same in every cell, so
//! neighbouring cells cut their shared face alike), and each tetrahedron
//! whose corners differ gets one triangle or two, with vertices at the
//! midpoints of its edges between a set and an unset corner. The
//! piecewise-linear field's level ½ is a regular value, so the result is
//! a closed 2-manifold, one surface per connected solid (with the
//! Freudenthal diagonals deciding which voxels touching at an edge or a
//! corner join), oriented outward (each triangle turned by the exact
//! integer test of which side its set corners are on). Every triangle has
//! one of a few shapes with angles bounded away from 0, which keeps the
//! cotangent weights of [`crate::laplacian`] bounded.
//!
//! Cells are swept a block at a time: for each block that can hold a cell
//! with a set corner, the block's 9 × 9 × 9 corners are read into rows of
//! bits, and the cells whose corners are all set or all unset are skipped
//! by word operations, so the solid's inside costs little. No I/O.

use glam::DVec3;

use crate::ReconstructError;
use crate::grid::{BLOCK, BlockKey, FastMap, Grid};
use crate::mesh::Mesh;
use crate::progress::{Callback, Progress, Stage, report};

/// The six tetrahedra of a cell, as corner numbers (bit 0: +x, bit 1: +y,
/// bit 2: +z), each from corner 0 to corner 7 along one path of edges.
const TETS: [[usize; 4]; 6] = [
    [0, 1, 3, 7],
    [0, 1, 5, 7],
    [0, 2, 3, 7],
    [0, 2, 6, 7],
    [0, 4, 5, 7],
    [0, 4, 6, 7],
];

/// The row of 8 bits `y, z` of a block (0 if not allocated).
#[inline]
fn row(grid: &Grid, key: BlockKey, y: usize, z: usize) -> u16 {
    grid.block(key)
        .map_or(0, |b| (b[z] >> (8 * y) & 0xff) as u16)
}

struct Builder {
    index: FastMap<[i32; 3], u32>,
    mesh: Mesh,
    h: f64,
}

impl Builder {
    /// The vertex at doubled coordinates `key` (a midpoint between two
    /// voxel centres, in half voxels).
    fn vertex(&mut self, key: [i32; 3]) -> u32 {
        let n = self.mesh.vertices.len() as u32;
        let h = self.h;
        *self.index.entry(key).or_insert_with(|| {
            let p = (DVec3::new(key[0] as f64, key[1] as f64, key[2] as f64) + 1.0) * (h * 0.5);
            self.mesh.vertices.push(p);
            n
        })
    }

    /// A triangle of doubled coordinates, turned so that its normal has a
    /// positive dot with `out`.
    fn triangle(&mut self, mut t: [[i32; 3]; 3], out: [i64; 3]) {
        let d = |a: [i32; 3], b: [i32; 3]| {
            [
                (b[0] - a[0]) as i64,
                (b[1] - a[1]) as i64,
                (b[2] - a[2]) as i64,
            ]
        };
        let (u, v) = (d(t[0], t[1]), d(t[0], t[2]));
        let n = [
            u[1] * v[2] - u[2] * v[1],
            u[2] * v[0] - u[0] * v[2],
            u[0] * v[1] - u[1] * v[0],
        ];
        if n[0] * out[0] + n[1] * out[1] + n[2] * out[2] < 0 {
            t.swap(1, 2);
        }
        let f = t.map(|k| self.vertex(k));
        self.mesh.triangles.push(f);
    }

    /// One cell: `m` its lowest corner (voxel), `set` its corners' values.
    fn cell(&mut self, m: [i32; 3], set: [bool; 8]) {
        let corner = |o: usize| {
            [
                2 * (m[0] + (o & 1) as i32),
                2 * (m[1] + (o >> 1 & 1) as i32),
                2 * (m[2] + (o >> 2 & 1) as i32),
            ]
        };
        let mid = |a: usize, b: usize| {
            let (p, q) = (corner(a), corner(b));
            [(p[0] + q[0]) / 2, (p[1] + q[1]) / 2, (p[2] + q[2]) / 2]
        };
        let away = |from: [i32; 3], to: [i32; 3]| {
            [
                (to[0] - from[0]) as i64,
                (to[1] - from[1]) as i64,
                (to[2] - from[2]) as i64,
            ]
        };
        for tet in TETS {
            let ins: Vec<usize> = tet.iter().copied().filter(|&c| set[c]).collect();
            let outs: Vec<usize> = tet.iter().copied().filter(|&c| !set[c]).collect();
            match (ins.len(), outs.len()) {
                (1, 3) => {
                    let i = ins[0];
                    let t = [mid(i, outs[0]), mid(i, outs[1]), mid(i, outs[2])];
                    self.triangle(t, away(corner(i), t[0]));
                }
                (3, 1) => {
                    let o = outs[0];
                    let t = [mid(o, ins[0]), mid(o, ins[1]), mid(o, ins[2])];
                    self.triangle(t, away(t[0], corner(o)));
                }
                (2, 2) => {
                    let (i, j, k, l) = (ins[0], ins[1], outs[0], outs[1]);
                    let q = [mid(i, k), mid(i, l), mid(j, l), mid(j, k)];
                    let (ci, cj, ck, cl) = (corner(i), corner(j), corner(k), corner(l));
                    let out = [
                        (ck[0] + cl[0] - ci[0] - cj[0]) as i64,
                        (ck[1] + cl[1] - ci[1] - cj[1]) as i64,
                        (ck[2] + cl[2] - ci[2] - cj[2]) as i64,
                    ];
                    self.triangle([q[0], q[1], q[2]], out);
                    self.triangle([q[0], q[2], q[3]], out);
                }
                _ => {}
            }
        }
    }
}

/// The boundary of `grid`'s set voxels (voxel size `h`) as a closed mesh.
pub fn boundary(
    grid: &Grid,
    h: f64,
    pass: usize,
    cb: &mut Callback<'_>,
) -> Result<Mesh, ReconstructError> {
    let stage = Stage::Mesh { pass };
    report(cb, Progress::Started(stage))?;
    // A cell belongs to the block of its lowest corner; a cell with a set
    // corner has its lowest corner in an allocated block or in one of the
    // seven blocks below one.
    let mut cells: Vec<BlockKey> = Vec::with_capacity(grid.block_count() * 2);
    {
        let mut seen: FastMap<BlockKey, ()> = FastMap::default();
        for (k, _) in grid.blocks() {
            for o in 0..8 {
                let c = [k[0] - (o & 1), k[1] - (o >> 1 & 1), k[2] - (o >> 2 & 1)];
                if seen.insert(c, ()).is_none() {
                    cells.push(c);
                }
            }
        }
    }
    cells.sort_unstable_by_key(|k| (k[2], k[1], k[0]));
    let mut b = Builder {
        index: FastMap::default(),
        mesh: Mesh::default(),
        h,
    };
    let total = cells.len() as u64;
    for (n, &c) in cells.iter().enumerate() {
        // Rows of the block's 9 × 9 × 9 corners: bit x of occ[y][z].
        let mut occ = [[0u16; 9]; 9];
        for (y, rows) in occ.iter_mut().enumerate() {
            for (z, r) in rows.iter_mut().enumerate() {
                let (dy, yy) = (y / 8, y % 8);
                let (dz, zz) = (z / 8, z % 8);
                let here = [c[0], c[1] + dy as i32, c[2] + dz as i32];
                let next = [c[0] + 1, here[1], here[2]];
                *r = row(grid, here, yy, zz) | (row(grid, next, yy, zz) & 1) << 8;
            }
        }
        for y in 0..8 {
            for z in 0..8 {
                let r = [occ[y][z], occ[y + 1][z], occ[y][z + 1], occ[y + 1][z + 1]];
                let mut all = 0xffu16;
                let mut any = 0u16;
                for w in r {
                    all &= w & (w >> 1);
                    any |= w | (w >> 1);
                }
                let mut active = any & !all & 0xff;
                while active != 0 {
                    let x = active.trailing_zeros() as usize;
                    active &= active - 1;
                    let mut set = [false; 8];
                    for (o, s) in set.iter_mut().enumerate() {
                        let w = r[(o >> 1 & 1) + 2 * (o >> 2 & 1)];
                        *s = w >> (x + (o & 1)) & 1 == 1;
                    }
                    let m = [
                        c[0] * BLOCK + x as i32,
                        c[1] * BLOCK + y as i32,
                        c[2] * BLOCK + z as i32,
                    ];
                    b.cell(m, set);
                }
            }
        }
        if n % 1024 == 1023 {
            report(
                cb,
                Progress::Step {
                    stage,
                    done: n as u64 + 1,
                    total,
                },
            )?;
        }
    }
    let mesh = b.mesh;
    let bytes = (mesh.vertices.len() * 24 + mesh.triangles.len() * 12) as u64;
    report(cb, Progress::Finished { stage, bytes })?;
    Ok(mesh)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::progress::Flow;

    fn go(_: Progress) -> Flow {
        Flow::Continue
    }

    fn mesh_of(voxels: &[[i32; 3]]) -> Mesh {
        let mut g = Grid::new();
        for v in voxels {
            g.set(v[0], v[1], v[2]);
        }
        boundary(&g, 1.0, 0, &mut go).unwrap()
    }

    #[test]
    fn one_voxel_is_a_closed_outward_sphere() {
        let m = mesh_of(&[[3, -2, 7]]);
        assert_eq!(m.check_closed(), Ok(()));
        let f = m.piece_figures();
        assert_eq!(f.len(), 1);
        assert_eq!(f[0].0, 2, "a sphere's Euler characteristic");
        assert!(f[0].1 > 0.0, "outward: {}", f[0].1);
        // All its vertices lie within half a voxel of the voxel's centre.
        let c = DVec3::new(3.5, -1.5, 7.5);
        assert!(
            m.vertices
                .iter()
                .all(|v| (*v - c).abs().max_element() <= 0.5 + 1e-12)
        );
    }

    #[test]
    fn a_ring_of_voxels_is_a_torus_and_far_voxels_are_pieces() {
        let mut v = Vec::new();
        for i in 0..4 {
            for j in 0..4 {
                if i == 0 || j == 0 || i == 3 || j == 3 {
                    v.push([i, j, 0]);
                }
            }
        }
        v.push([20, 20, 20]);
        let m = mesh_of(&v);
        assert_eq!(m.check_closed(), Ok(()));
        let mut e: Vec<i64> = m.piece_figures().iter().map(|f| f.0).collect();
        e.sort();
        assert_eq!(e, vec![0, 2], "a torus and a sphere");
        assert!(m.piece_figures().iter().all(|f| f.1 > 0.0));
    }

    #[test]
    fn diagonal_and_checkerboard_voxels_still_make_a_manifold() {
        // Voxels touching only along edges and at corners: the hard cases
        // for marching cubes.
        let mut v = Vec::new();
        for i in 0..6 {
            for j in 0..6 {
                for k in 0..6 {
                    if (i + j + k) % 2 == 0 {
                        v.push([i, j, k]);
                    }
                }
            }
        }
        let m = mesh_of(&v);
        assert_eq!(m.check_closed(), Ok(()));
        assert!(m.piece_figures().iter().all(|f| f.1 > 0.0));
    }

    #[test]
    fn a_ball_of_voxels_meshes_to_about_its_volume_across_blocks() {
        // A ball of radius 10 voxels, centred off the block grid so it
        // spans blocks on every side.
        let c = DVec3::new(3.3, -4.1, 0.7);
        let r = 10.0;
        let mut v = Vec::new();
        for i in -15..20 {
            for j in -20..15 {
                for k in -15..20 {
                    let p = DVec3::new(i as f64, j as f64, k as f64) + 0.5;
                    if (p - c).length() < r {
                        v.push([i, j, k]);
                    }
                }
            }
        }
        let m = mesh_of(&v);
        assert_eq!(m.check_closed(), Ok(()));
        let f = m.piece_figures();
        assert_eq!(f.len(), 1);
        assert_eq!(f[0].0, 2);
        let want = 4.0 / 3.0 * std::f64::consts::PI * r * r * r;
        assert!((f[0].1 - want).abs() / want < 0.08, "{} vs {want}", f[0].1);
    }
}
