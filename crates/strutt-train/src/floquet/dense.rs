//! Dense linear algebra of the train Floquet engine: every faer call of the crate is here
//! (eigenvalues of a real matrix, `Par::Seq`: callers parallelise over points), plus the
//! small complex LU of the inverse iterations (eigenvectors, eigenvalue condition numbers)
//! and a real determinant.

// Matrix code: index loops mirror the formulas.
#![allow(clippy::needless_range_loop)]

use faer::diag::Diag;
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::evd::{self, ComputeEigenvectors};
use faer::{Mat, Par};
use num_complex::Complex64;

/// Reusable work areas of faer's real eigenvalue solve of an m × m matrix.
pub(crate) struct EigenWork {
    m: usize,
    a: Mat<f64>,
    s_re: Diag<f64>,
    s_im: Diag<f64>,
    buf: MemBuffer,
}

impl EigenWork {
    pub(crate) fn new(m: usize) -> Self {
        EigenWork {
            m,
            a: Mat::zeros(m, m),
            s_re: Diag::zeros(m),
            s_im: Diag::zeros(m),
            buf: MemBuffer::new(evd::evd_scratch::<f64>(
                m,
                ComputeEigenvectors::No,
                ComputeEigenvectors::No,
                Par::Seq,
                Default::default(),
            )),
        }
    }

    /// The matrix size.
    pub(crate) fn m_size(&self) -> usize {
        self.m
    }

    /// Eigenvalues of the row-major m × m matrix `a` (unsorted), into `out`.
    pub(crate) fn eigenvalues(
        &mut self,
        a: &[f64],
        out: &mut Vec<Complex64>,
    ) -> Result<(), String> {
        let m = self.m;
        for i in 0..m {
            for j in 0..m {
                self.a[(i, j)] = a[i * m + j];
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
        out.clear();
        out.extend((0..m).map(|i| Complex64::new(re[i], im[i])));
        if out.iter().all(|z| z.re.is_finite() && z.im.is_finite()) {
            Ok(())
        } else {
            Err("non-finite eigenvalue".into())
        }
    }
}

/// Determinant of a row-major m × m matrix (partial pivoting).
pub(crate) fn det(a: &[f64], m: usize, work: &mut Vec<f64>) -> f64 {
    work.clear();
    work.extend_from_slice(a);
    let w = work;
    let mut det = 1.0;
    for k in 0..m {
        let mut p = k;
        for i in k + 1..m {
            if w[i * m + k].abs() > w[p * m + k].abs() {
                p = i;
            }
        }
        if w[p * m + k] == 0.0 {
            return 0.0;
        }
        if p != k {
            for j in 0..m {
                w.swap(p * m + j, k * m + j);
            }
            det = -det;
        }
        let piv = w[k * m + k];
        det *= piv;
        for i in k + 1..m {
            let f = w[i * m + k] / piv;
            if f == 0.0 {
                continue;
            }
            for j in k..m {
                w[i * m + j] -= f * w[k * m + j];
            }
        }
    }
    det
}

/// ln |det A| of a row-major m × m matrix (partial pivoting; the sum of the logs of the
/// pivots, so that a determinant below the double range stays finite). −∞ when singular.
pub(crate) fn log_abs_det(a: &[f64], m: usize, work: &mut Vec<f64>) -> f64 {
    work.clear();
    work.extend_from_slice(a);
    let w = work;
    let mut ld = 0.0;
    for k in 0..m {
        let mut p = k;
        for i in k + 1..m {
            if w[i * m + k].abs() > w[p * m + k].abs() {
                p = i;
            }
        }
        if w[p * m + k] == 0.0 {
            return f64::NEG_INFINITY;
        }
        if p != k {
            for j in 0..m {
                w.swap(p * m + j, k * m + j);
            }
        }
        let piv = w[k * m + k];
        ld += piv.abs().ln();
        for i in k + 1..m {
            let f = w[i * m + k] / piv;
            if f == 0.0 {
                continue;
            }
            for j in k..m {
                w[i * m + j] -= f * w[k * m + j];
            }
        }
    }
    ld
}

/// Complex LU (partial pivoting) of A − μ I for the inverse iterations.
pub(crate) struct ShiftedLu {
    m: usize,
    lu: Vec<Complex64>,
    perm: Vec<usize>,
}

impl ShiftedLu {
    pub(crate) fn new() -> Self {
        ShiftedLu {
            m: 0,
            lu: Vec::new(),
            perm: Vec::new(),
        }
    }

    /// Factor A − μ I (A real, row-major m × m); a zero pivot is replaced by `tiny`.
    pub(crate) fn factor(&mut self, a: &[f64], m: usize, mu: Complex64, tiny: f64) {
        self.m = m;
        self.lu.clear();
        self.lu
            .extend((0..m * m).map(|k| Complex64::new(a[k], 0.0)));
        for i in 0..m {
            self.lu[i * m + i] -= mu;
        }
        self.perm.clear();
        self.perm.extend(0..m);
        let lu = &mut self.lu;
        for k in 0..m {
            let mut p = k;
            for i in k + 1..m {
                if lu[i * m + k].norm() > lu[p * m + k].norm() {
                    p = i;
                }
            }
            if p != k {
                for j in 0..m {
                    lu.swap(p * m + j, k * m + j);
                }
                self.perm.swap(p, k);
            }
            if lu[k * m + k].norm() <= tiny {
                lu[k * m + k] = Complex64::new(tiny, 0.0);
            }
            let piv = lu[k * m + k];
            for i in k + 1..m {
                let f = lu[i * m + k] / piv;
                lu[i * m + k] = f;
                if f == Complex64::new(0.0, 0.0) {
                    continue;
                }
                for j in k + 1..m {
                    let v = lu[k * m + j];
                    lu[i * m + j] -= f * v;
                }
            }
        }
    }

    /// Solve (A − μI) x = b in place.
    pub(crate) fn solve(&self, b: &mut [Complex64], tmp: &mut Vec<Complex64>) {
        let m = self.m;
        let lu = &self.lu;
        tmp.clear();
        tmp.extend(self.perm.iter().map(|&p| b[p]));
        for i in 0..m {
            let mut s = tmp[i];
            for j in 0..i {
                s -= lu[i * m + j] * tmp[j];
            }
            tmp[i] = s;
        }
        for i in (0..m).rev() {
            let mut s = tmp[i];
            for j in i + 1..m {
                s -= lu[i * m + j] * tmp[j];
            }
            tmp[i] = s / lu[i * m + i];
        }
        b.copy_from_slice(tmp);
    }

    /// Solve (A − μI)ᴴ y = b in place (P(A − μI) = LU ⇒ (A − μI)ᴴ = Uᴴ Lᴴ P).
    pub(crate) fn solve_adjoint(&self, b: &mut [Complex64], tmp: &mut Vec<Complex64>) {
        let m = self.m;
        let lu = &self.lu;
        tmp.clear();
        tmp.extend_from_slice(b);
        // Uᴴ z = b (lower triangular).
        for i in 0..m {
            let mut s = tmp[i];
            for j in 0..i {
                s -= lu[j * m + i].conj() * tmp[j];
            }
            tmp[i] = s / lu[i * m + i].conj();
        }
        // Lᴴ u = z (unit upper triangular).
        for i in (0..m).rev() {
            let mut s = tmp[i];
            for j in i + 1..m {
                s -= lu[j * m + i].conj() * tmp[j];
            }
            tmp[i] = s;
        }
        // y = Pᵀ u.
        for (i, &p) in self.perm.iter().enumerate() {
            b[p] = tmp[i];
        }
    }
}

/// Normalise to unit 2-norm (returns the norm before).
pub(crate) fn normalise(v: &mut [Complex64]) -> f64 {
    let n = v.iter().map(|z| z.norm_sqr()).sum::<f64>().sqrt();
    if n > 0.0 && n.is_finite() {
        v.iter_mut().for_each(|z| *z /= n);
    }
    n
}

#[cfg(test)]
mod tests {
    use super::*;

    /// faer's eigenvalues and the inverse-iteration condition number on a matrix with known
    /// answers: diag(2, 3) similar by [[1, 1], [0, 1]] → eigenvalues 2, 3; the eigenvalue
    /// condition number of [[2, 1], [0, 3]] is sqrt(2) for both (‖x‖‖y‖/|yᴴx| with
    /// x = (1, 0), y = (1, −1) for λ = 2).
    #[test]
    fn eigenvalues_and_condition() {
        let a = [2.0, 1.0, 0.0, 3.0];
        let mut w = EigenWork::new(2);
        let mut out = Vec::new();
        w.eigenvalues(&a, &mut out).unwrap();
        out.sort_by(|x, y| x.re.total_cmp(&y.re));
        assert!((out[0].re - 2.0).abs() < 1e-14 && (out[1].re - 3.0).abs() < 1e-14);
        let mut lu = ShiftedLu::new();
        lu.factor(&a, 2, Complex64::new(2.0 + 1e-12, 0.0), 1e-300);
        let mut tmp = Vec::new();
        // The start of the production code, (1, 0.1i): (1, 1) would be exactly the right
        // eigenvector of λ = 3, which inverse iteration at λ ≈ 2 can never leave.
        let mut x = vec![Complex64::new(1.0, 0.0), Complex64::new(1.0, 0.1)];
        let mut y = x.clone();
        for _ in 0..2 {
            lu.solve(&mut x, &mut tmp);
            normalise(&mut x);
            lu.solve_adjoint(&mut y, &mut tmp);
            normalise(&mut y);
        }
        let dot: Complex64 = y.iter().zip(&x).map(|(a, b)| a.conj() * b).sum();
        let kappa = 1.0 / dot.norm();
        assert!((kappa - 2f64.sqrt()).abs() < 1e-9, "{kappa}");
        let mut dw = Vec::new();
        assert!((det(&a, 2, &mut dw) - 6.0).abs() < 1e-14);
    }
}
