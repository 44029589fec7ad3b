//! The sparse symmetric positive definite solve of the deformation: the
//! lower triangle of a matrix in compressed columns, factored by `faer`'s
//! sparse Cholesky (`LLᵀ`, with its fill-reducing ordering), and solved
//! for the three coordinates at once.
//!
//! Why `faer`: `benches/solver.rs` compares it with `nalgebra-sparse`'s
//! `CscCholesky` on the biharmonic system of a real-size union mesh
//! (BENCHMARKS.md has the figures and the command); `nalgebra-sparse`
//! factors in the given order, with no fill-reducing permutation, and was
//! many times slower. No I/O.

use faer::Side;
use faer::prelude::Solve;
use faer::sparse::{SparseColMatRef, SymbolicSparseColMatRef};
use glam::DVec3;

use crate::ReconstructError;

/// A symmetric matrix by its lower triangle, compressed by columns (row
/// indices sorted within each column, the diagonal first).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Symmetric {
    /// Its order.
    pub n: usize,
    /// Where each column starts in `row_idx` (n + 1 entries).
    pub col_ptr: Vec<usize>,
    /// Row indices, each ≥ its column.
    pub row_idx: Vec<usize>,
    /// The entries.
    pub values: Vec<f64>,
}

impl Symmetric {
    /// Entry `(r, c)` of the lower triangle (`r ≥ c`; 0 where none is
    /// stored).
    pub fn get(&self, r: usize, c: usize) -> f64 {
        let (a, b) = (self.col_ptr[c], self.col_ptr[c + 1]);
        match self.row_idx[a..b].binary_search(&r) {
            Ok(k) => self.values[a + k],
            Err(_) => 0.0,
        }
    }

    /// About how many bytes it holds.
    pub fn bytes(&self) -> u64 {
        (self.row_idx.len() * 16 + self.col_ptr.len() * 8) as u64
    }
}

/// Solves `A x = b` for the three columns of `b`, in place.
pub fn solve(a: &Symmetric, b: &mut [DVec3]) -> Result<(), ReconstructError> {
    if a.n == 0 {
        return Ok(());
    }
    let symbolic = SymbolicSparseColMatRef::new_checked(a.n, a.n, &a.col_ptr, None, &a.row_idx);
    let m = SparseColMatRef::new(symbolic, &a.values);
    let llt = m
        .sp_cholesky(Side::Lower)
        .map_err(|e| ReconstructError::Solve {
            what: format!("{e:?}"),
        })?;
    let mut rhs = faer::Mat::<f64>::from_fn(a.n, 3, |i, j| b[i][j]);
    llt.solve_in_place(rhs.as_mut());
    for (i, v) in b.iter_mut().enumerate() {
        *v = DVec3::new(rhs[(i, 0)], rhs[(i, 1)], rhs[(i, 2)]);
        if !v.is_finite() {
            return Err(ReconstructError::Solve {
                what: format!("unknown {i} is not finite"),
            });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_small_spd_system_is_solved_and_an_indefinite_one_refused() {
        // [4 1 0; 1 3 1; 0 1 2] x = b, with x known.
        let a = Symmetric {
            n: 3,
            col_ptr: vec![0, 2, 4, 5],
            row_idx: vec![0, 1, 1, 2, 2],
            values: vec![4.0, 1.0, 3.0, 1.0, 2.0],
        };
        let x = [
            DVec3::new(1.0, -2.0, 0.5),
            DVec3::new(0.0, 1.0, 2.0),
            DVec3::new(3.0, 0.0, -1.0),
        ];
        let mut b = [
            x[0] * 4.0 + x[1],
            x[0] + x[1] * 3.0 + x[2],
            x[1] + x[2] * 2.0,
        ];
        solve(&a, &mut b).unwrap();
        for (got, want) in b.iter().zip(&x) {
            assert!((*got - *want).length() < 1e-12, "{got} {want}");
        }
        let bad = Symmetric {
            values: vec![1.0, 2.0, 1.0, 0.0, 1.0],
            ..a
        };
        let mut b = [DVec3::ONE; 3];
        assert!(matches!(
            solve(&bad, &mut b),
            Err(ReconstructError::Solve { .. })
        ));
    }
}
