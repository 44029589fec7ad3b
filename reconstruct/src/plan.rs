//! What a reconstruction will do and about how much memory each pass
//! needs, decided before the long work: the voxel sizes of its passes
//! (with the solve mesh's first when the deformation is carried, see
//! [`crate::carry`]) and an estimate of each pass's peak.
//!
//! The estimate comes from a probe: the union is voxelised and meshed at a
//! coarse voxel (0.2 m, or the coarsest pass's if coarser; a second or
//! so), and a mesh at voxel `h` is taken to have the probe's vertices
//! times `(probe / h)²` (a surface's vertices grow with its area in
//! voxel faces), with a margin for the detail the probe cannot see. The
//! grid's blocks are bounded from the turtles' tetrahedra
//! ([`crate::voxelise::estimate_grid`]). The solve mesh's voxel is
//! [`crate::Options::solve_voxel`], used when it is at least twice the
//! last pass's voxel or the last pass's mesh would have more than
//! [`SOLVE_VERTICES`], and coarsened where needed so that its own mesh
//! stays within that (one sparse factorisation of that many vertices fits
//! in about 1.5 GiB). No I/O.

use crate::progress::{Flow, Progress};
use crate::{Input, Options, ReconstructError, surface, voxelise};

/// The most vertices the solve mesh of a carried deformation is planned
/// to have.
pub const SOLVE_VERTICES: f64 = 500_000.0;
/// The probe's voxel (m), unless a pass is coarser.
const PROBE: f64 = 0.2;
/// The margin on the probe's vertex count.
const MARGIN: f64 = 1.3;
/// Bytes per vertex of a mesh solved on as a whole (its system and
/// factor most of it; 2.5 KiB measured on ferenc at 0.1 m).
const SOLVED_VERTEX: f64 = 2800.0;
/// Bytes per vertex of a mesh that is not (an outlier pass, or the fine
/// mesh a deformation is carried to; 330 B measured on ferenc at 3 cm).
const CARRIED_VERTEX: f64 = 400.0;

/// The passes of a reconstruction.
#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    /// Voxel sizes (m), one pass each, coarse to fine.
    pub sizes: Vec<f64>,
    /// Whether the first pass is the solve mesh of a carried deformation
    /// (otherwise the last pass's mesh is solved on).
    pub carried: bool,
    /// Per pass, about how many vertices its mesh will have.
    pub vertices: Vec<u64>,
    /// Per pass, about how many bytes it will need.
    pub bytes: Vec<u64>,
}

/// Plans the passes of `options` on `input`, or says why not.
pub fn plan(input: &Input, options: &Options) -> Result<Plan, ReconstructError> {
    input.check()?;
    let bad = |h: &f64| !h.is_finite() || *h <= 0.0;
    if options.voxels.is_empty()
        || options.voxels.iter().any(bad)
        || options.solve_voxel.as_ref().is_some_and(bad)
    {
        return Err(ReconstructError::BadVoxel {
            sizes: options.voxels.clone(),
        });
    }
    for &h in options.voxels.iter().chain(&options.solve_voxel) {
        voxelise::check_range(&input.stations, h)?;
    }
    let coarsest = options.voxels.iter().copied().fold(PROBE, f64::max);
    let mut go = |_: Progress| Flow::Continue;
    let grid = voxelise::union(&input.stations, coarsest, 0, &mut go)?;
    let probe = surface::boundary(&grid, coarsest, 0, &mut go)?
        .vertices
        .len() as f64;
    let vertices_at = |h: f64| MARGIN * probe * (coarsest / h).powi(2);
    let Some(&last) = options.voxels.last() else {
        return Err(ReconstructError::BadVoxel {
            sizes: options.voxels.clone(),
        });
    };
    // Carried when the solve mesh is at least twice as coarse as the last
    // pass's, or the last pass's mesh is too large to factor; the solve
    // mesh made coarser where its own would be.
    let fits = (coarsest * (MARGIN * probe / SOLVE_VERTICES).sqrt()).min(coarsest);
    let solve = options
        .solve_voxel
        .filter(|&s| s >= 2.0 * last || vertices_at(last) > SOLVE_VERTICES)
        .map(|s| s.max(fits));
    let sizes: Vec<f64> = solve
        .into_iter()
        .chain(options.voxels.iter().copied())
        .collect();
    let carried = solve.is_some();
    let mut out = Plan {
        sizes: sizes.clone(),
        carried,
        vertices: Vec::new(),
        bytes: Vec::new(),
    };
    for (pass, &h) in sizes.iter().enumerate() {
        let solved = if carried {
            pass == 0
        } else {
            pass + 1 == sizes.len()
        };
        let per = if solved {
            SOLVED_VERTEX
        } else {
            CARRIED_VERTEX
        };
        // A carried solve mesh is made again coarser when larger than
        // planned (`crate::reconstruct`), so it never factors more.
        let v = if carried && pass == 0 {
            vertices_at(h).min(1.1 * SOLVE_VERTICES)
        } else {
            vertices_at(h)
        };
        out.vertices.push(v as u64);
        out.bytes
            .push((v * per) as u64 + voxelise::estimate_grid(&input.stations, h));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::input::{SplayPoint, StationTurtle};
    use glam::DVec3;

    /// An octahedron turtle of radius `r` at the origin.
    fn input(r: f64) -> Input {
        let v = vec![
            DVec3::X * r,
            -DVec3::X * r,
            DVec3::Y * r,
            -DVec3::Y * r,
            DVec3::Z * r,
            -DVec3::Z * r,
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
        Input {
            splays: v
                .iter()
                .map(|&point| SplayPoint { station: 0, point })
                .collect(),
            stations: vec![StationTurtle {
                position: DVec3::ZERO,
                vertices: v,
                triangles,
            }],
        }
    }

    #[test]
    fn a_coarse_solve_voxel_is_carried_and_the_vertex_estimate_bounds_the_mesh() {
        let inp = input(3.0);
        let carried = Options {
            voxels: vec![0.1, 0.05],
            solve_voxel: Some(0.2),
            ..Options::default()
        };
        let p = plan(&inp, &carried).unwrap();
        assert!(p.carried);
        assert_eq!(p.sizes, vec![0.2, 0.1, 0.05]);
        // The mesh at 0.05 m: the estimate is above it, within 2×.
        let mut go = |_: Progress| Flow::Continue;
        let g = voxelise::union(&inp.stations, 0.05, 0, &mut go).unwrap();
        let n = surface::boundary(&g, 0.05, 0, &mut go)
            .unwrap()
            .vertices
            .len() as u64;
        assert!(
            p.vertices[2] >= n && p.vertices[2] < 2 * n,
            "{} vs {n}",
            p.vertices[2]
        );
        // Not twice as coarse, and a small mesh: solved on the last pass.
        let written = Options {
            solve_voxel: Some(0.08),
            ..carried.clone()
        };
        let p = plan(&inp, &written).unwrap();
        assert!(!p.carried);
        assert_eq!(p.sizes, vec![0.1, 0.05]);
        let none = Options {
            solve_voxel: None,
            ..carried
        };
        assert!(!plan(&inp, &none).unwrap().carried);
    }
}
