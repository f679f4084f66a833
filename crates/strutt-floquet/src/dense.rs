//! All faer calls of the crate (pin faer, keep its calls in one module).
//! Sequential (`Par::Seq`): callers parallelise at the sweep level.

use faer::diag::Diag;
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::evd::{self, ComputeEigenvectors};
use faer::{Mat, Par};
use num_complex::Complex64;

/// Eigenvalues of a real square matrix given row-major (unsorted).
pub(crate) fn eigenvalues(rows: &[Vec<f64>]) -> Result<Vec<Complex64>, String> {
    let n = rows.len();
    let a = Mat::<f64>::from_fn(n, n, |i, j| rows[i][j]);
    let mut s_re = Diag::<f64>::zeros(n);
    let mut s_im = Diag::<f64>::zeros(n);
    let par = Par::Seq;
    let mut buf = MemBuffer::new(evd::evd_scratch::<f64>(
        n,
        ComputeEigenvectors::No,
        ComputeEigenvectors::No,
        par,
        Default::default(),
    ));
    evd::evd_real(
        a.as_ref(),
        s_re.as_mut(),
        s_im.as_mut(),
        None,
        None,
        par,
        MemStack::new(&mut buf),
        Default::default(),
    )
    .map_err(|e| format!("{e:?}"))?;
    Ok((0..n)
        .map(|i| Complex64::new(s_re.column_vector()[i], s_im.column_vector()[i]))
        .collect())
}

/// Reusable work areas of the N×N real eigenvalue solve (faer's `evd_real`, `Par::Seq`):
/// the matrix, the two eigenvalue diagonals and the scratch memory, allocated once.
pub(crate) struct EigenWork<const N: usize> {
    a: Mat<f64>,
    s_re: Diag<f64>,
    s_im: Diag<f64>,
    buf: MemBuffer,
}

impl<const N: usize> EigenWork<N> {
    pub(crate) fn new() -> Self {
        EigenWork {
            a: Mat::zeros(N, N),
            s_re: Diag::zeros(N),
            s_im: Diag::zeros(N),
            buf: MemBuffer::new(evd::evd_scratch::<f64>(
                N,
                ComputeEigenvectors::No,
                ComputeEigenvectors::No,
                Par::Seq,
                Default::default(),
            )),
        }
    }

    /// Eigenvalues of `m` (row-major; unsorted), the same numbers as [`eigenvalues`].
    pub(crate) fn eigenvalues(&mut self, m: &[[f64; N]; N]) -> Result<[Complex64; N], String> {
        for (i, row) in m.iter().enumerate() {
            for (j, &v) in row.iter().enumerate() {
                self.a[(i, j)] = v;
            }
        }
        evd::evd_real(
            self.a.as_ref(),
            self.s_re.as_mut(),
            self.s_im.as_mut(),
            None,
            None,
            Par::Seq,
            MemStack::new(&mut self.buf),
            Default::default(),
        )
        .map_err(|e| format!("{e:?}"))?;
        let (re, im) = (self.s_re.column_vector(), self.s_im.column_vector());
        Ok(std::array::from_fn(|i| Complex64::new(re[i], im[i])))
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn rotation_block_and_real() {
        // [[0, −2, 0], [2, 0, 0], [0, 0, 3]]: eigenvalues ±2i and 3, exact to rounding.
        let m = vec![
            vec![0.0, -2.0, 0.0],
            vec![2.0, 0.0, 0.0],
            vec![0.0, 0.0, 3.0],
        ];
        let mut e = super::eigenvalues(&m).unwrap();
        e.sort_by(|a, b| a.im.total_cmp(&b.im));
        assert!((e[0].im + 2.0).abs() < 1e-13 && e[0].re.abs() < 1e-13);
        assert!((e[1].re - 3.0).abs() < 1e-13);
        assert!((e[2].im - 2.0).abs() < 1e-13);
    }
}
