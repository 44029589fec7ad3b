//! The deformation's sparse solve, `faer` against `nalgebra-sparse`
//! (issue 28, item 5): the biharmonic system `Q_UU x = b` of a union mesh
//! of the bent-tube synthetic cave (five stations, 150 splays each; every
//! 20th vertex held), factored and solved for three right-hand sides.
//!
//! - `faer`: its sparse Cholesky with its own AMD ordering (what the
//!   crate uses).
//! - `nalgebra-sparse, AMD`: `CscCholesky` on the same matrix permuted by
//!   faer's AMD ordering (it has no ordering of its own), so both factor
//!   the same fill; the ordering's time is counted.
//! - `nalgebra-sparse, mesh order`: `CscCholesky` as it comes (its
//!   documented behaviour: no fill reduction), on a small mesh only.
//!
//! Command: `cargo bench -p reconstruct --bench solver`.

#[path = "../tests/support/mod.rs"]
mod support;

use std::time::Duration;

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::sparse::SymbolicSparseColMatRef;
use faer::sparse::linalg::amd;
use glam::DVec3;
use nalgebra::DMatrix;
use nalgebra_sparse::{CooMatrix, CscMatrix, factorization::CscCholesky};
use reconstruct::laplacian::Laplacian;
use reconstruct::solver::{Symmetric, solve};
use reconstruct::{Flow, Progress, surface, voxelise};
use support::{Tube, survey};

/// The system of the tube's union mesh at voxel size `h`, and its mesh's
/// vertex count.
fn system(h: f64) -> (Symmetric, Vec<DVec3>, usize) {
    let tube = Tube {
        path: vec![
            DVec3::new(0.0, 0.0, 0.0),
            DVec3::new(5.0, 0.0, 0.0),
            DVec3::new(9.0, 3.0, 0.0),
            DVec3::new(12.0, 3.0, 1.0),
        ],
        radius: 1.2,
    };
    let stations = [
        DVec3::new(1.0, 0.1, 0.0),
        DVec3::new(3.5, -0.1, 0.1),
        DVec3::new(6.0, 0.8, 0.0),
        DVec3::new(8.2, 2.4, -0.1),
        DVec3::new(11.0, 3.0, 0.7),
    ];
    let s = survey(&tube, &stations, 150, 0, 1);
    let mut go = |_: Progress| Flow::Continue;
    let grid = voxelise::union(&s.input.stations, h, 0, &mut go).unwrap();
    let mesh = surface::boundary(&grid, h, 0, &mut go).unwrap();
    let lap = Laplacian::new(&mesh);
    let n = mesh.vertices.len();
    let mut free = vec![u32::MAX; n];
    let mut k = 0;
    for (v, f) in free.iter_mut().enumerate() {
        if v % 20 != 0 {
            *f = k;
            k += 1;
        }
    }
    let x: Vec<DVec3> = mesh.vertices.iter().map(|p| *p * 1.05).collect();
    let (q, rhs) = lap.biharmonic(&free, &x);
    (q, rhs, n)
}

fn faer_solve(q: &Symmetric, rhs: &[DVec3]) -> Vec<DVec3> {
    let mut b = rhs.to_vec();
    solve(q, &mut b).unwrap();
    b
}

/// The full symmetric matrix, permuted by `perm` (new index i is old
/// `perm[i]`), as nalgebra-sparse's CSC.
fn nalgebra_matrix(q: &Symmetric, inv: Option<&[usize]>) -> CscMatrix<f64> {
    let map = |i: usize| inv.map_or(i, |p| p[i]);
    let mut coo = CooMatrix::new(q.n, q.n);
    for c in 0..q.n {
        for k in q.col_ptr[c]..q.col_ptr[c + 1] {
            let r = q.row_idx[k];
            let v = q.values[k];
            coo.push(map(r), map(c), v);
            if r != c {
                coo.push(map(c), map(r), v);
            }
        }
    }
    CscMatrix::from(&coo)
}

fn nalgebra_solve(q: &Symmetric, rhs: &[DVec3], amd_order: bool) -> Vec<DVec3> {
    let (perm, inv) = if amd_order {
        let mut perm = vec![0usize; q.n];
        let mut inv = vec![0usize; q.n];
        let sym = SymbolicSparseColMatRef::new_checked(q.n, q.n, &q.col_ptr, None, &q.row_idx);
        let mut buf = MemBuffer::new(amd::order_scratch::<usize>(q.n, q.row_idx.len()));
        amd::order(
            &mut perm,
            &mut inv,
            sym,
            amd::Control::default(),
            MemStack::new(&mut buf),
        )
        .unwrap();
        (Some(perm), Some(inv))
    } else {
        (None, None)
    };
    let a = nalgebra_matrix(q, inv.as_deref());
    let chol = CscCholesky::factor(&a).unwrap();
    let b = DMatrix::from_fn(q.n, 3, |i, j| {
        let old = perm.as_ref().map_or(i, |p| p[i]);
        rhs[old][j]
    });
    let x = chol.solve(&b);
    let mut out = vec![DVec3::ZERO; q.n];
    for i in 0..q.n {
        let old = perm.as_ref().map_or(i, |p| p[i]);
        out[old] = DVec3::new(x[(i, 0)], x[(i, 1)], x[(i, 2)]);
    }
    out
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("biharmonic solve");
    g.sample_size(10)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(10));
    for h in [0.15, 0.06] {
        let (q, rhs, n) = system(h);
        // Both solvers agree before either is timed.
        let a = faer_solve(&q, &rhs);
        let b = nalgebra_solve(&q, &rhs, true);
        let worst = a
            .iter()
            .zip(&b)
            .map(|(x, y)| x.distance(*y))
            .fold(0.0, f64::max);
        assert!(worst < 1e-6, "the solvers disagree by {worst}");
        println!(
            "voxel {h} m: {n} vertices, {} unknowns, {} stored entries of Q's lower triangle",
            q.n,
            q.row_idx.len()
        );
        let id = |name: &str| BenchmarkId::new(name, format!("{n} vertices"));
        g.bench_function(id("faer"), |bch| bch.iter(|| faer_solve(&q, &rhs)));
        g.bench_function(id("nalgebra-sparse, AMD"), |bch| {
            bch.iter(|| nalgebra_solve(&q, &rhs, true))
        });
        if h > 0.1 {
            g.bench_function(id("nalgebra-sparse, mesh order"), |bch| {
                bch.iter(|| nalgebra_solve(&q, &rhs, false))
            });
        }
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
