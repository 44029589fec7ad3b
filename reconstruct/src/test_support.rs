//! Meshes the unit tests of several stages share.

use glam::DVec3;

use crate::grid::Grid;
use crate::mesh::Mesh;
use crate::progress::{Flow, Progress};
use crate::surface::boundary;

/// The voxel boundary of a ball of radius `r` at voxel size `h`.
pub(crate) fn ball(r: f64, h: f64) -> Mesh {
    let mut g = Grid::new();
    let n = (r / h) as i32 + 2;
    for i in -n..n {
        for j in -n..n {
            for k in -n..n {
                let p = (DVec3::new(i as f64, j as f64, k as f64) + 0.5) * h;
                if p.length() < r {
                    g.set(i, j, k);
                }
            }
        }
    }
    boundary(&g, h, 0, &mut |_: Progress| Flow::Continue).unwrap()
}
