//! Small dense linear algebra of the contact engine (row-major square matrices in a
//! `Vec<f64>`, dimension 2N ≤ 64): products, the Taylor exponential of a short step and LU
//! with partial pivoting.

// Matrix code: index loops mirror the formulas.
#![allow(clippy::needless_range_loop)]

/// Relative pivot size below which a matrix counts as singular.
pub const SINGULAR_PIVOT: f64 = 1e-14;
/// Most terms of the Taylor series of e^{Aσ} for ‖Aσ‖_∞ ≤ 1 (1/30! ≈ 4e-33).
const EXPM_TERMS: usize = 30;

/// y = A x (A n×n).
#[inline]
pub fn mat_vec(a: &[f64], x: &[f64], y: &mut [f64]) {
    let n = x.len();
    for i in 0..n {
        let row = &a[i * n..(i + 1) * n];
        let mut s = 0.0;
        for j in 0..n {
            s += row[j] * x[j];
        }
        y[i] = s;
    }
}

/// C = A B (n×n).
pub fn mat_mul(a: &[f64], b: &[f64], n: usize) -> Vec<f64> {
    let mut c = vec![0.0; n * n];
    for i in 0..n {
        for k in 0..n {
            let aik = a[i * n + k];
            if aik == 0.0 {
                continue;
            }
            for j in 0..n {
                c[i * n + j] += aik * b[k * n + j];
            }
        }
    }
    c
}

/// ‖A‖_∞ (largest absolute row sum).
pub fn norm_inf(a: &[f64], n: usize) -> f64 {
    (0..n)
        .map(|i| a[i * n..(i + 1) * n].iter().map(|v| v.abs()).sum::<f64>())
        .fold(0.0, f64::max)
}

/// The identity (n×n).
pub fn identity(n: usize) -> Vec<f64> {
    let mut e = vec![0.0; n * n];
    for i in 0..n {
        e[i * n + i] = 1.0;
    }
    e
}

/// e^{Aσ} = Σ_k (Aσ)^k / k! (the caller keeps ‖Aσ‖_∞ ≤ 1, where the series converges to
/// rounding within [`EXPM_TERMS`] terms); summed until a term is below 1e-18 of the sum.
pub fn expm_short(a: &[f64], n: usize, sigma: f64) -> Vec<f64> {
    let mut sum = identity(n);
    let mut term = identity(n);
    for k in 1..=EXPM_TERMS {
        // term_k = term_{k−1} (Aσ) / k
        let mut t = mat_mul(&term, a, n);
        let f = sigma / k as f64;
        let mut big = 0.0f64;
        for v in &mut t {
            *v *= f;
            big = big.max(v.abs());
        }
        for (s, v) in sum.iter_mut().zip(&t) {
            *s += v;
        }
        term = t;
        if big < 1e-18 {
            break;
        }
    }
    sum
}

/// LU factors with partial pivoting of a real n×n matrix.
#[derive(Debug, Clone)]
pub struct Lu {
    n: usize,
    lu: Vec<f64>,
    piv: Vec<usize>,
}

impl Lu {
    /// Factor; `None` if singular (a pivot below [`SINGULAR_PIVOT`] of the largest entry).
    pub fn new(a: &[f64], n: usize) -> Option<Lu> {
        let mut lu = a.to_vec();
        let scale = a.iter().fold(0.0f64, |s, v| s.max(v.abs()));
        if !(scale > 0.0 && scale.is_finite()) {
            return None;
        }
        let mut piv = vec![0; n];
        for k in 0..n {
            let p = (k..n)
                .max_by(|&i, &j| lu[i * n + k].abs().total_cmp(&lu[j * n + k].abs()))
                .unwrap_or(k);
            if lu[p * n + k].abs() <= SINGULAR_PIVOT * scale {
                return None;
            }
            piv[k] = p;
            if p != k {
                for j in 0..n {
                    lu.swap(k * n + j, p * n + j);
                }
            }
            let d = lu[k * n + k];
            for i in k + 1..n {
                let f = lu[i * n + k] / d;
                lu[i * n + k] = f;
                if f != 0.0 {
                    for j in k + 1..n {
                        lu[i * n + j] -= f * lu[k * n + j];
                    }
                }
            }
        }
        Some(Lu { n, lu, piv })
    }

    /// Solve A x = b in place.
    pub fn solve(&self, b: &mut [f64]) {
        let n = self.n;
        for k in 0..n {
            b.swap(k, self.piv[k]);
        }
        for i in 0..n {
            let mut s = b[i];
            for j in 0..i {
                s -= self.lu[i * n + j] * b[j];
            }
            b[i] = s;
        }
        for i in (0..n).rev() {
            let mut s = b[i];
            for j in i + 1..n {
                s -= self.lu[i * n + j] * b[j];
            }
            b[i] = s / self.lu[i * n + i];
        }
    }
}
