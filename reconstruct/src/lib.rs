//! `reconstruct`: the Poor Man's Laser Scanner's surface reconstruction
//! (PMLS, "The Proposed Method" through "Optimization"), natively and
//! with no I/O: plain turtles and splay points in, a closed mesh out.
//!
//! [`reconstruct`] runs, for each voxel size of [`Options::voxels`]
//! (coarse to fine), one pass of:
//! 1. [`voxelise`]: the voxelised union of the turtles, in a sparse
//!    blocked grid ([`grid`]), after a memory estimate of every pass
//!    (an error before any long work if one would exceed the limit);
//! 2. [`surface`]: the union's boundary by marching tetrahedra, one
//!    closed outward 2-manifold per connected solid ([`mesh`] checks it);
//!    a solid holding no station (a thin spike cut into islands by the
//!    voxels) is left out;
//! 3. [`constraints`]: the paper's f and f⁻¹ between mesh vertices and
//!    splay points; splay points no vertex chose are outliers, left out of
//!    the later passes and reported.
//!
//! The last pass then deforms its mesh ([`deform`]): the biharmonic
//! solve ([`laplacian`], [`solver`]) with each chosen vertex moved to its
//! splay point (Constraint 1), then Constraint 2: points of the station →
//! splay segments that the deformed surface leaves outside pin their
//! closest rest vertices where they are, and the union mesh is solved
//! again. Where the result cuts through itself, the free vertices around
//! the crossing are relaxed ([`untangle`]). The coarser passes are cheap: they find the outliers before the
//! fine pass, which is what this crate takes PMLS's "4 cm, then 3 cm" to
//! be for.
//!
//! At 3 cm one factorisation of the whole fine mesh does not fit a
//! laptop (ferenc: five million vertices, some 13 GiB). So by default
//! ([`Options::solve_voxel`], [`plan`]) the deformation is solved, with
//! both constraints and the untangling, on a mesh of its own at about
//! 0.1 m, made in a first pass, and carried to the last pass's mesh
//! ([`carry`]): each fine vertex moves as the closest point of the coarse
//! mesh moved, then small biharmonic solves around the fine vertices the
//! splay points choose put them on their splay points, the stations the
//! carried mesh leaves outside pin the fine vertices around them, and
//! a few rounds of untangling follow. `solve_voxel: None` is the method
//! as written, solved on the last pass's mesh.
//!
//! Every stage reports to a [`Callback`] ([`progress`]), which can stop
//! the work ([`Flow::Stop`]); the crate reads no clock and starts no
//! thread. It does not build turtles, extend hedgehogs or judge outliers
//! by the checks (the app's `geometry` does), and it writes no file.
#![warn(missing_docs)]

pub mod carry;
pub mod constraints;
pub mod deform;
pub mod error;
pub mod grid;
pub mod input;
pub mod intersect;
pub mod laplacian;
pub mod mesh;
pub mod nearest;
pub mod plan;
pub mod progress;
pub mod query;
pub mod solver;
pub mod surface;
#[cfg(test)]
mod test_support;
pub mod untangle;
pub mod voxelise;

use glam::DVec3;

pub use error::ReconstructError;
pub use input::{Input, SplayPoint, StationTurtle};
pub use mesh::{Mesh, SurfaceFault};
pub use progress::{Callback, Flow, Progress, Stage};
pub use query::MeshQuery;

use progress::report;

/// Untangling rounds of a fine mesh a deformation was carried to.
const CARRIED_UNTANGLE_ROUNDS: usize = 3;

/// How to reconstruct.
#[derive(Debug, Clone, PartialEq)]
pub struct Options {
    /// Voxel sizes (m), one pass each, coarse to fine.
    pub voxels: Vec<f64>,
    /// The most memory a pass may be estimated to need (bytes).
    pub memory_limit: u64,
    /// How many times Constraint 2 pins and solves again (the paper: once).
    pub sight_line_rounds: usize,
    /// The voxel size (m) of the mesh the deformation is solved on when
    /// it is carried ([`carry`]): that mesh is made first (a pass of its
    /// own), deformed, and its deformation carried to the last pass's
    /// mesh, which then gets local solves onto the splay points. Carried
    /// when this is at least twice the last of [`Options::voxels`], or
    /// when the last pass's mesh would be too large to factor ([`plan`]
    /// says, and coarsens this where its own mesh would be). `None`: the
    /// deformation is solved on the last pass's mesh (the method as the
    /// paper writes it), whatever its size.
    pub solve_voxel: Option<f64>,
}

impl Default for Options {
    fn default() -> Options {
        Options {
            voxels: vec![0.04, 0.03],
            memory_limit: 4 << 30,
            sight_line_rounds: 1,
            solve_voxel: Some(0.1),
        }
    }
}

/// What one pass made.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PassFigures {
    /// Its voxel size (m).
    pub voxel: f64,
    /// Voxels set.
    pub voxels: u64,
    /// Blocks of the grid allocated.
    pub blocks: usize,
    /// The union mesh's vertices.
    pub vertices: usize,
    /// The union mesh's triangles.
    pub triangles: usize,
    /// Splay points a vertex was moved to (Constraint 1).
    pub held: usize,
    /// Vertices pinned at rest for Constraint 2 (the last pass only).
    pub pinned: usize,
    /// Splay points this pass found no vertex for.
    pub outliers: usize,
    /// Solids of the union left out: they hold no station (bits of thin
    /// spikes the voxels cut apart).
    pub dropped_solids: usize,
    /// Pairs of faces of the model that still cross after the untangling
    /// (the last pass only; 0 is a model free of self-intersections).
    pub crossings: usize,
    /// Vertices held on splay points (or pinned) that the untangling let
    /// go; their splay points are among the outliers.
    pub released: usize,
}

/// The reconstructed model.
#[derive(Debug, Clone, PartialEq)]
pub struct Model {
    /// The deformed union mesh: closed, faces outward.
    pub mesh: Mesh,
    /// Indices into [`Input::splays`] of the splay points left out as
    /// outliers (assigned to no vertex, or let go where they folded the
    /// surface), sorted.
    pub outliers: Vec<usize>,
    /// Per pass, what it made.
    pub passes: Vec<PassFigures>,
}

/// Checks the options and every pass's memory estimate, before any long
/// work (the estimate voxelises and meshes the union once, coarsely:
/// [`plan`]); returns the plan.
pub fn check(input: &Input, options: &Options) -> Result<plan::Plan, ReconstructError> {
    let plan = plan::plan(input, options)?;
    for (&h, &need) in plan.sizes.iter().zip(&plan.bytes) {
        if need > options.memory_limit {
            return Err(ReconstructError::TooBig {
                voxel: h,
                estimate_mib: need >> 20,
                limit_mib: options.memory_limit >> 20,
            });
        }
    }
    Ok(plan)
}

/// Reconstructs the cave's surface from its turtles and splay points.
pub fn reconstruct(
    input: &Input,
    options: &Options,
    cb: &mut Callback<'_>,
) -> Result<Model, ReconstructError> {
    let plan = check(input, options)?;
    let mut active: Vec<usize> = (0..input.splays.len()).collect();
    let mut outliers: Vec<usize> = Vec::new();
    let mut passes = Vec::new();
    let (sizes, carried) = (plan.sizes, plan.carried);
    let last = sizes.len() - 1;
    // With carrying: the coarse rest mesh and its deformed positions.
    let mut coarse: Option<(Mesh, Vec<DVec3>)> = None;
    for (pass, &planned) in sizes.iter().enumerate() {
        let mut h = planned;
        let (mesh, voxels, blocks, dropped_solids) = loop {
            let grid = voxelise::union(&input.stations, h, pass, cb)?;
            let (voxels, blocks) = (grid.count(), grid.block_count());
            let all = surface::boundary(&grid, h, pass, cb)?;
            drop(grid);
            // A carried solve mesh larger than planned (the probe missed
            // detail) is made again, coarser, rather than factored.
            let over = all.vertices.len() as f64 / plan::SOLVE_VERTICES;
            if carried && pass == 0 && over > 1.1 {
                h *= over.sqrt() * 1.05;
                continue;
            }
            let (mesh, dropped_solids) = with_stations(&all, input, h);
            break (mesh, voxels, blocks, dropped_solids);
        };
        let stage = Stage::Constrain { pass };
        report(cb, Progress::Started(stage))?;
        let points: Vec<DVec3> = active.iter().map(|&s| input.splays[s].point).collect();
        let a = constraints::assign(&mesh.vertices, &points);
        report(
            cb,
            Progress::Finished {
                stage,
                bytes: (a.pairs.len() * 8) as u64,
            },
        )?;
        let mut figures = PassFigures {
            voxel: h,
            voxels,
            blocks,
            vertices: mesh.vertices.len(),
            triangles: mesh.triangles.len(),
            held: a.pairs.len(),
            pinned: 0,
            outliers: a.unassigned.len(),
            dropped_solids,
            crossings: 0,
            released: 0,
        };
        let dropped: Vec<usize> = a.unassigned.iter().map(|&k| active[k as usize]).collect();
        outliers.extend(&dropped);
        let solve_here = if carried { pass == 0 } else { pass == last };
        if !solve_here && pass < last {
            active.retain(|s| !dropped.contains(s));
            passes.push(figures);
            continue;
        }
        if pass == last && carried {
            // The fine mesh follows the coarse solution, then its own
            // local solves onto the splay points.
            active.retain(|s| !dropped.contains(s));
            let stage = Stage::Carry { pass };
            report(cb, Progress::Started(stage))?;
            // The coarse pass (pass 0) ran first and left its solution;
            // a plan that carries has at least two passes.
            let Some((coarse_rest, coarse_moved)) = coarse.take() else {
                return Err(ReconstructError::BadVoxel {
                    sizes: options.voxels.clone(),
                });
            };
            let mut moved = carry::carry(&coarse_rest, &coarse_moved, &mesh);
            drop((coarse_rest, coarse_moved));
            let points: Vec<DVec3> = active.iter().map(|&s| input.splays[s].point).collect();
            // A station the carried mesh leaves outside holds the fine
            // rest vertices around it where they are (Constraint 2's
            // pins, at the fine level: the voxels around a station are
            // set).
            let stations: Vec<DVec3> = input
                .stations
                .iter()
                .filter(|s| !s.triangles.is_empty())
                .map(|s| s.position)
                .collect();
            let carried_mesh = Mesh {
                vertices: moved,
                triangles: mesh.triangles.clone(),
            };
            let lost = carry::outside(&carried_mesh, &stations);
            moved = carried_mesh.vertices;
            let pins: Vec<(u32, DVec3)> = if lost.is_empty() {
                Vec::new()
            } else {
                let lost: Vec<DVec3> = lost.iter().map(|&i| stations[i]).collect();
                let tree = nearest::Nearest::new(&lost);
                (0..mesh.vertices.len() as u32)
                    .filter(|&v| {
                        tree.nearest(mesh.vertices[v as usize])
                            .is_some_and(|(_, d2)| d2 < (2.5 * h) * (2.5 * h))
                    })
                    .map(|v| (v, mesh.vertices[v as usize]))
                    .collect()
            };
            figures.pinned = pins.len();
            let c = carry::correct(&mesh, &mut moved, &points, &pins, h / 6.0, pass, cb)?;
            report(
                cb,
                Progress::Finished {
                    stage,
                    bytes: c.bytes,
                },
            )?;
            figures.held = c.pairs.len();
            figures.outliers += c.unassigned.len();
            outliers.extend(c.unassigned.iter().map(|&k| active[k as usize]));
            let mut is_held = vec![false; mesh.vertices.len()];
            for &(v, _) in &c.pairs {
                is_held[v as usize] = true;
            }
            let splay_of: Vec<(u32, usize)> = c
                .pairs
                .iter()
                .map(|&(v, k)| (v, active[k as usize]))
                .collect();
            let model = untangled(
                moved,
                mesh.triangles,
                &is_held,
                &splay_of,
                &mut figures,
                &mut outliers,
                (pass, CARRIED_UNTANGLE_ROUNDS),
                cb,
            )?;
            passes.push(figures);
            outliers.sort_unstable();
            outliers.dedup();
            return Ok(Model {
                mesh: model,
                outliers,
                passes,
            });
        }
        let held: Vec<(u32, DVec3)> = a
            .pairs
            .iter()
            .map(|&(v, k)| (v, points[k as usize]))
            .collect();
        let kept: Vec<usize> = a.pairs.iter().map(|&(_, k)| active[k as usize]).collect();
        let splay_of: Vec<(u32, usize)> = a
            .pairs
            .iter()
            .map(|&(v, k)| (v, active[k as usize]))
            .collect();
        let (deformed, pinned, is_held) =
            deform_with_sight_lines(input, &mesh, held, &kept, h, options, pass, cb)?;
        figures.pinned = pinned;
        let model = untangled(
            deformed,
            mesh.triangles.clone(),
            &is_held,
            &splay_of,
            &mut figures,
            &mut outliers,
            (pass, untangle::ROUNDS),
            cb,
        )?;
        passes.push(figures);
        if pass < last {
            active.retain(|s| !dropped.contains(s));
            coarse = Some((mesh, model.vertices));
            continue;
        }
        outliers.sort_unstable();
        outliers.dedup();
        return Ok(Model {
            mesh: model,
            outliers,
            passes,
        });
    }
    unreachable!("options were checked to hold a voxel size")
}

/// Untangles the deformed `vertices` around their held ones, counting
/// what is left in `figures` and the splay points of released vertices
/// among the `outliers`.
#[allow(clippy::too_many_arguments)]
fn untangled(
    vertices: Vec<DVec3>,
    triangles: Vec<[u32; 3]>,
    is_held: &[bool],
    splay_of: &[(u32, usize)],
    figures: &mut PassFigures,
    outliers: &mut Vec<usize>,
    (pass, rounds): (usize, usize),
    cb: &mut Callback<'_>,
) -> Result<Mesh, ReconstructError> {
    let stage = Stage::Untangle { pass };
    report(cb, Progress::Started(stage))?;
    let mut model = Mesh {
        vertices,
        triangles,
    };
    let u = untangle::untangle_rounds(&mut model, is_held, rounds);
    figures.crossings = u.crossings;
    figures.released = u.released.len();
    // A released vertex's splay point is an outlier now.
    let of: std::collections::HashMap<u32, usize> = splay_of.iter().copied().collect();
    for v in u.released {
        if let Some(&s) = of.get(&v) {
            outliers.push(s);
        }
    }
    report(cb, Progress::Finished { stage, bytes: 0 })?;
    Ok(model)
}

/// The solids of `mesh` that hold a station (or pass within two voxels
/// of one: a wall station's solid may leave it just outside), and how
/// many others were left out. A solid that holds no station is a bit of a
/// turtle thinner than a voxel elsewhere (a spike cut into islands).
fn with_stations(mesh: &Mesh, input: &Input, h: f64) -> (Mesh, usize) {
    let mut parts = mesh.split_pieces();
    if parts.len() <= 1 {
        return (mesh.clone(), 0);
    }
    let before = parts.len();
    parts.retain(|piece| {
        let q = MeshQuery::new(piece);
        input
            .stations
            .iter()
            .filter(|s| !s.triangles.is_empty())
            .any(|s| q.contains(s.position) || q.distance(s.position) < 2.0 * h)
    });
    let dropped = before - parts.len();
    (Mesh::join(&parts), dropped)
}

/// The last pass's solves: Constraint 1, then Constraint 2's rounds.
/// Returns the positions, how many vertices were pinned, and which
/// vertices are held (on splay points or pinned).
#[allow(clippy::too_many_arguments)]
fn deform_with_sight_lines(
    input: &Input,
    rest: &Mesh,
    mut held: Vec<(u32, DVec3)>,
    kept: &[usize],
    h: f64,
    options: &Options,
    pass: usize,
    cb: &mut Callback<'_>,
) -> Result<(Vec<DVec3>, usize, Vec<bool>), ReconstructError> {
    let lap = laplacian::Laplacian::new(rest);
    let solve = |held: &[(u32, DVec3)], round: usize, cb: &mut Callback<'_>| {
        let stage = Stage::Deform { pass, round };
        report(cb, Progress::Started(stage))?;
        let (p, q) = deform::biharmonic(rest, &lap, held)?;
        report(
            cb,
            Progress::Finished {
                stage,
                bytes: q.bytes(),
            },
        )?;
        Ok::<_, ReconstructError>(p)
    };
    let mut p = solve(&held, 0, cb)?;
    let mut is_held = vec![false; rest.vertices.len()];
    for &(v, _) in &held {
        is_held[v as usize] = true;
    }
    let mut segments: Vec<(DVec3, DVec3)> = kept
        .iter()
        .map(|&s| {
            let sp = input.splays[s];
            (input.stations[sp.station].position, sp.point)
        })
        .collect();
    segments.sort_by(|a, b| {
        a.0.to_array()
            .partial_cmp(&b.0.to_array())
            .unwrap_or(std::cmp::Ordering::Equal)
    });
    let points: Vec<DVec3> = kept.iter().map(|&s| input.splays[s].point).collect();
    let mut pinned = 0;
    for round in 1..=options.sight_line_rounds {
        let deformed = Mesh {
            vertices: p.clone(),
            triangles: rest.triangles.clone(),
        };
        let samples = deform::sight_line_samples(&deformed, &segments, h);
        if samples.is_empty() {
            break;
        }
        let mut targets = points.clone();
        targets.extend(&samples);
        let a = constraints::assign(&rest.vertices, &targets);
        let before = pinned;
        for &(v, k) in &a.pairs {
            if k as usize >= points.len() && !is_held[v as usize] {
                is_held[v as usize] = true;
                held.push((v, rest.vertices[v as usize]));
                pinned += 1;
            }
        }
        if pinned == before {
            break;
        }
        p = solve(&held, round, cb)?;
    }
    Ok((p, pinned, is_held))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ball_mesh(c: DVec3, r: f64, h: f64) -> Mesh {
        let mut g = grid::Grid::new();
        let n = (r / h) as i32 + 2;
        let k0 = |x: f64| (x / h).floor() as i32;
        for i in k0(c.x) - n..k0(c.x) + n {
            for j in k0(c.y) - n..k0(c.y) + n {
                for k in k0(c.z) - n..k0(c.z) + n {
                    let p = (DVec3::new(i as f64, j as f64, k as f64) + 0.5) * h;
                    if p.distance(c) < r {
                        g.set(i, j, k);
                    }
                }
            }
        }
        surface::boundary(&g, h, 0, &mut |_: Progress| Flow::Continue).unwrap()
    }

    #[test]
    fn solids_holding_no_station_are_left_out() {
        let h = 0.1;
        let with = ball_mesh(DVec3::ZERO, 1.0, h);
        let island = ball_mesh(DVec3::new(4.0, 0.0, 0.0), 0.3, h);
        let wall = ball_mesh(DVec3::new(0.0, 5.0, 0.0), 0.5, h);
        let mesh = Mesh::join(&[with.clone(), island, wall]);
        let station = |p: DVec3| StationTurtle {
            position: p,
            vertices: vec![p; 3],
            triangles: vec![[0, 1, 2]],
        };
        // A station inside the first ball, one just outside the third
        // (a wall station), none near the second.
        let input = Input {
            stations: vec![
                station(DVec3::new(0.1, 0.0, 0.0)),
                station(DVec3::new(0.0, 5.6, 0.0)),
            ],
            splays: vec![],
        };
        let (kept, dropped) = with_stations(&mesh, &input, h);
        assert_eq!(dropped, 1);
        assert_eq!(kept.pieces().1, 2);
        assert_eq!(kept.check_closed(), Ok(()));
        assert!(
            kept.vertices.iter().all(|v| v.x < 2.0),
            "the island at x = 4 is gone"
        );
    }
}
