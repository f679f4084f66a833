//! The only module of the crate that calls faer: dense LU with partial pivoting on a
//! reusable workspace, always with `Par::Seq` (parallelism lives at the sweep level only,
//! docs/theory.md §6). Harmonic-balance systems are small (2H + 1 ≤ a few hundred unknowns), so
//! the dense factorisation of the banded matrix costs microseconds; the band structure is
//! exploited when the matrix is assembled.

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::lu::partial_pivoting::{factor, solve};
use faer::{Mat, MatMut, Par};

/// Reusable dense LU workspace for n × n systems (allocation-free after construction).
pub struct DenseLu {
    n: usize,
    lu: Mat<f64>,
    perm: Vec<usize>,
    perm_inv: Vec<usize>,
    factor_buf: MemBuffer,
    solve_buf: MemBuffer,
}

impl std::fmt::Debug for DenseLu {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("DenseLu")
            .field("n", &self.n)
            .finish_non_exhaustive()
    }
}

impl Clone for DenseLu {
    /// A fresh workspace of the same size (the factorisation is scratch, not state).
    fn clone(&self) -> Self {
        DenseLu::new(self.n)
    }
}

impl DenseLu {
    /// Workspace for n × n systems with one right-hand side.
    pub fn new(n: usize) -> Self {
        let factor_req =
            factor::lu_in_place_scratch::<usize, f64>(n, n, Par::Seq, Default::default());
        let solve_req = solve::solve_in_place_scratch::<usize, f64>(n, 1, Par::Seq);
        DenseLu {
            n,
            lu: Mat::zeros(n, n),
            perm: vec![0; n],
            perm_inv: vec![0; n],
            factor_buf: MemBuffer::new(factor_req),
            solve_buf: MemBuffer::new(solve_req),
        }
    }

    /// Dimension n.
    #[allow(dead_code)]
    pub fn dim(&self) -> usize {
        self.n
    }

    /// Solve A x = rhs in place (`rhs` becomes x). `a` is row-major n × n and is not
    /// modified. Returns false if the solution is not finite (singular matrix).
    pub fn solve(&mut self, a: &[f64], rhs: &mut [f64]) -> bool {
        let n = self.n;
        debug_assert_eq!(a.len(), n * n);
        debug_assert_eq!(rhs.len(), n);
        for i in 0..n {
            for j in 0..n {
                self.lu[(i, j)] = a[i * n + j];
            }
        }
        let (_, perm) = factor::lu_in_place(
            self.lu.as_mut(),
            &mut self.perm,
            &mut self.perm_inv,
            Par::Seq,
            MemStack::new(&mut self.factor_buf),
            Default::default(),
        );
        let rhs_mat = MatMut::from_column_major_slice_mut(rhs, n, 1);
        // The in-place factor holds L (unit, strictly lower part) and U (upper part); the
        // triangular solves read only their own triangle.
        solve::solve_in_place(
            self.lu.as_ref(),
            self.lu.as_ref(),
            perm,
            rhs_mat,
            Par::Seq,
            MemStack::new(&mut self.solve_buf),
        );
        rhs.iter().all(|v| v.is_finite())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn solves_a_pivoting_system() {
        // A needs pivoting (zero leading entry); exact solution (1, 2, 3); tolerance 1e-14
        // covers rounding of a well-conditioned 3 × 3 solve.
        let a = [0.0, 2.0, 1.0, 1.0, 1.0, 1.0, 4.0, -1.0, 2.0];
        let x = [1.0, 2.0, 3.0];
        let mut rhs: Vec<f64> = (0..3)
            .map(|i| (0..3).map(|j| a[i * 3 + j] * x[j]).sum())
            .collect();
        let mut lu = DenseLu::new(3);
        assert!(lu.solve(&a, &mut rhs));
        for i in 0..3 {
            assert!((rhs[i] - x[i]).abs() < 1e-14, "{rhs:?}");
        }
        // Reuse of the workspace with another matrix.
        let b = [2.0, 0.0, 0.0, 0.0, 3.0, 0.0, 0.0, 0.0, 4.0];
        let mut r = vec![2.0, 3.0, 4.0];
        assert!(lu.solve(&b, &mut r));
        assert!(r.iter().all(|v| (v - 1.0).abs() < 1e-15));
    }
}
