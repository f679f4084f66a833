//! Small dense and banded linear algebra for the forced-response engines (state dimension
//! 2N ≤ 64): row-major square matrices in a `Vec<f64>`, real and complex LU with partial
//! pivoting, the Taylor matrix exponential of a short step, and a banded complex LU for
//! harmonic balance.

// Matrix code: index loops mirror the formulas.
#![allow(clippy::needless_range_loop)]

use num_complex::Complex64 as C64;

/// Relative pivot size below which a matrix counts as singular.
pub const SINGULAR_PIVOT: f64 = 1e-14;

/// Terms of the Taylor series of e^{Aσ} for ‖Aσ‖_∞ ≤ 1: the remainder after 26 terms is
/// below 1/27! ≈ 1e-28 of the leading term.
pub const TAYLOR_TERMS: usize = 26;

/// y = A x (A n×n row-major).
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

/// C = A B (n×n): c_ij = Σ_k a_ik b_kj, k ascending (zero a_ik skipped); fixed-size code
/// for the small state dimensions (the same sums in the same order).
pub fn mat_mul(a: &[f64], b: &[f64], n: usize) -> Vec<f64> {
    let mut c = vec![0.0; n * n];
    mat_mul_into(a, b, n, &mut c);
    c
}

/// C = A B into `c` (n×n, overwritten), as [`mat_mul`].
pub fn mat_mul_into(a: &[f64], b: &[f64], n: usize, c: &mut [f64]) {
    match n {
        2 => mat_mul_fixed::<2>(a, b, c),
        4 => mat_mul_fixed::<4>(a, b, c),
        6 => mat_mul_fixed::<6>(a, b, c),
        8 => mat_mul_fixed::<8>(a, b, c),
        10 => mat_mul_fixed::<10>(a, b, c),
        12 => mat_mul_fixed::<12>(a, b, c),
        _ => {
            c.fill(0.0);
            mat_mul_any(a, b, n, c)
        }
    }
}

fn mat_mul_fixed<const N: usize>(a: &[f64], b: &[f64], c: &mut [f64]) {
    let mut bm = [[0.0; N]; N];
    for (r, src) in bm.iter_mut().zip(b.chunks_exact(N)) {
        r.copy_from_slice(src);
    }
    for (crow, arow) in c.chunks_exact_mut(N).zip(a.chunks_exact(N)) {
        let mut row = [0.0; N];
        for k in 0..N {
            let aik = arow[k];
            if aik == 0.0 {
                continue;
            }
            for j in 0..N {
                row[j] += aik * bm[k][j];
            }
        }
        crow.copy_from_slice(&row);
    }
}

fn mat_mul_any(a: &[f64], b: &[f64], n: usize, c: &mut [f64]) {
    for (crow, arow) in c.chunks_exact_mut(n).zip(a.chunks_exact(n)) {
        for (&aik, brow) in arow.iter().zip(b.chunks_exact(n)) {
            if aik == 0.0 {
                continue;
            }
            for (cj, bj) in crow.iter_mut().zip(brow) {
                *cj += aik * bj;
            }
        }
    }
}

/// ‖A‖_∞ (largest absolute row sum).
pub fn norm_inf(a: &[f64], n: usize) -> f64 {
    (0..n)
        .map(|i| a[i * n..(i + 1) * n].iter().map(|v| v.abs()).sum::<f64>())
        .fold(0.0, f64::max)
}

/// e^{Aσ} by its Taylor series (valid to rounding for ‖Aσ‖_∞ ≤ 1; the caller keeps
/// σ there): Σ_k (Aσ)^k / k!, summed until the term is below 1e-18 of the sum.
pub fn expm_short(a: &[f64], n: usize, sigma: f64) -> Vec<f64> {
    let mut sum = vec![0.0; n * n];
    let mut term = vec![0.0; n * n];
    for i in 0..n {
        sum[i * n + i] = 1.0;
        term[i * n + i] = 1.0;
    }
    let mut t = vec![0.0; n * n];
    for k in 1..=TAYLOR_TERMS {
        // term_k = term_{k−1} (Aσ) / k
        mat_mul_into(&term, a, n, &mut t);
        let f = sigma / k as f64;
        let mut big = 0.0f64;
        for v in &mut t {
            *v *= f;
            big = big.max(v.abs());
        }
        for (s, v) in sum.iter_mut().zip(&t) {
            *s += v;
        }
        std::mem::swap(&mut term, &mut t);
        if big < 1e-18 {
            break;
        }
    }
    sum
}

/// A^p by repeated squaring.
pub fn mat_pow(a: &[f64], n: usize, mut p: usize) -> Vec<f64> {
    let mut result = vec![0.0; n * n];
    for i in 0..n {
        result[i * n + i] = 1.0;
    }
    let mut base = a.to_vec();
    let mut tmp = vec![0.0; n * n];
    while p > 0 {
        if p & 1 == 1 {
            mat_mul_into(&result, &base, n, &mut tmp);
            std::mem::swap(&mut result, &mut tmp);
        }
        p >>= 1;
        if p > 0 {
            mat_mul_into(&base, &base, n, &mut tmp);
            std::mem::swap(&mut base, &mut tmp);
        }
    }
    result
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

/// Solve the complex system A x = b (n×n row-major) by LU with partial pivoting; `None` if
/// singular.
pub fn solve_complex(a: &[C64], b: &[C64], n: usize) -> Option<Vec<C64>> {
    let mut m = a.to_vec();
    let mut x = b.to_vec();
    let scale = a.iter().fold(0.0f64, |s, v| s.max(v.norm()));
    if !(scale > 0.0 && scale.is_finite()) {
        return None;
    }
    for k in 0..n {
        let p = (k..n)
            .max_by(|&i, &j| m[i * n + k].norm().total_cmp(&m[j * n + k].norm()))
            .unwrap_or(k);
        if m[p * n + k].norm() <= SINGULAR_PIVOT * scale {
            return None;
        }
        if p != k {
            for j in 0..n {
                m.swap(k * n + j, p * n + j);
            }
            x.swap(k, p);
        }
        let d = m[k * n + k];
        for i in k + 1..n {
            let f = m[i * n + k] / d;
            if f == C64::new(0.0, 0.0) {
                continue;
            }
            for j in k..n {
                let v = m[k * n + j];
                m[i * n + j] -= f * v;
            }
            let v = x[k];
            x[i] -= f * v;
        }
    }
    for i in (0..n).rev() {
        let mut s = x[i];
        for j in i + 1..n {
            s -= m[i * n + j] * x[j];
        }
        x[i] = s / m[i * n + i];
    }
    x.iter()
        .all(|v| v.re.is_finite() && v.im.is_finite())
        .then_some(x)
}

/// A complex band matrix of order n with `kl` sub- and `ku` super-diagonals, stored by rows
/// with room for the fill-in of partial pivoting (row i holds columns i − kl … i + kl + ku).
#[derive(Debug, Clone)]
pub struct Band {
    n: usize,
    kl: usize,
    ku: usize,
    w: usize,
    data: Vec<C64>,
}

impl Band {
    /// A zero band matrix.
    pub fn new(n: usize, kl: usize, ku: usize) -> Band {
        let w = 2 * kl + ku + 1;
        Band {
            n,
            kl,
            ku,
            w,
            data: vec![C64::new(0.0, 0.0); n * w],
        }
    }

    #[inline]
    fn idx(&self, i: usize, j: usize) -> usize {
        // column j of row i sits at offset j + kl − i
        i * self.w + (j + self.kl - i)
    }

    /// A[i][j] += v (|i − j| within the band).
    pub fn add(&mut self, i: usize, j: usize, v: C64) {
        debug_assert!(j + self.kl >= i && j <= i + self.ku);
        let k = self.idx(i, j);
        self.data[k] += v;
    }

    /// Solve A x_r = b_r for every right-hand side by banded LU with partial pivoting
    /// (destroys A); `None` if singular.
    pub fn solve(mut self, rhs: &mut [Vec<C64>]) -> Option<()> {
        let (n, kl) = (self.n, self.kl);
        let ku_fill = kl + self.ku;
        let scale = self.data.iter().fold(0.0f64, |s, v| s.max(v.norm()));
        if !(scale > 0.0 && scale.is_finite()) {
            return None;
        }
        for k in 0..n {
            let last = (k + kl).min(n - 1);
            let p = (k..=last)
                .max_by(|&i, &j| {
                    let a = self.data[self.idx(i, k)].norm();
                    let c = self.data[self.idx(j, k)].norm();
                    a.total_cmp(&c)
                })
                .unwrap_or(k);
            if self.data[self.idx(p, k)].norm() <= SINGULAR_PIVOT * scale {
                return None;
            }
            let jmax = (k + ku_fill).min(n - 1);
            if p != k {
                for j in k..=jmax {
                    let (a, c) = (self.idx(k, j), self.idx(p, j));
                    self.data.swap(a, c);
                }
                for b in rhs.iter_mut() {
                    b.swap(k, p);
                }
            }
            let d = self.data[self.idx(k, k)];
            for i in k + 1..=last {
                let ik = self.idx(i, k);
                let f = self.data[ik] / d;
                if f == C64::new(0.0, 0.0) {
                    continue;
                }
                for j in k..=jmax {
                    let v = self.data[self.idx(k, j)];
                    let ij = self.idx(i, j);
                    self.data[ij] -= f * v;
                }
                for b in rhs.iter_mut() {
                    let v = b[k];
                    b[i] -= f * v;
                }
            }
        }
        for b in rhs.iter_mut() {
            for i in (0..n).rev() {
                let mut s = b[i];
                let jmax = (i + ku_fill).min(n - 1);
                for j in i + 1..=jmax {
                    s -= self.data[self.idx(i, j)] * b[j];
                }
                b[i] = s / self.data[self.idx(i, i)];
            }
        }
        rhs.iter()
            .flatten()
            .all(|v| v.re.is_finite() && v.im.is_finite())
            .then_some(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// e^{Aσ} of the rotation generator [[0, 1], [−1, 0]] is the rotation by σ (closed form).
    #[test]
    fn expm_of_rotation() {
        let a = [0.0, 1.0, -1.0, 0.0];
        let e = expm_short(&a, 2, 0.5);
        let (s, c) = 0.5f64.sin_cos();
        for (x, y) in e.iter().zip([c, s, -s, c]) {
            assert!((x - y).abs() < 1e-16, "{x} {y}");
        }
        let p = mat_pow(&e, 2, 7);
        let (s, c) = 3.5f64.sin_cos();
        for (x, y) in p.iter().zip([c, s, -s, c]) {
            assert!((x - y).abs() < 1e-15);
        }
    }

    /// The band solver agrees with the dense complex solver on a random tridiagonal-plus
    /// system (both LU with partial pivoting: equal to rounding, 1e-13).
    #[test]
    fn band_matches_dense() {
        let n = 9;
        let (kl, ku) = (2, 1);
        let mut band = Band::new(n, kl, ku);
        let mut dense = vec![C64::new(0.0, 0.0); n * n];
        let mut seed = 1u64;
        let mut rnd = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        for i in 0..n {
            for j in i.saturating_sub(kl)..=(i + ku).min(n - 1) {
                let v = C64::new(rnd(), rnd());
                band.add(i, j, v);
                dense[i * n + j] = v;
            }
        }
        let b: Vec<C64> = (0..n).map(|i| C64::new(i as f64, 1.0)).collect();
        let x = solve_complex(&dense, &b, n).unwrap();
        let mut y = vec![b.clone()];
        band.solve(&mut y).unwrap();
        for (p, q) in x.iter().zip(&y[0]) {
            assert!((p - q).norm() < 1e-13 * (1.0 + p.norm()));
        }
    }
}
