//! Eigenvalues of a small real matrix of fixed size N (the drive map kernel's 6×6
//! monodromy), allocation-free: Householder reduction to upper Hessenberg form, then the
//! implicit double-shift (Francis) QR iteration with the classic deflation test and
//! exceptional shifts after 10 and 20 iterations (EISPACK `hqr`, Wilkinson & Reinsch,
//! *Handbook for Automatic Computation* II, 1971).
//!
//! Why not faer here: on a 6×6 matrix faer's general eigen-solver (`dense.rs`) spends most
//! of its time in dispatch and robust-norm bookkeeping sized for large matrices (≈ 45 000
//! instructions per solve against ≈ 6 000 here), which made it ~40 % of a drive map point.
//! `strutt floquet` keeps faer (`analyze_drive`); the map kernel's multipliers are tested
//! against faer's to 1e-12 relative to ρ (`tests/drive_kernel.rs`), and a matrix on which
//! the iteration does not converge (30 iterations for one eigenvalue) is handed to faer.
//! Public: the gear-train Floquet kernel (`strutt-train`) uses the same solver.

// Matrix code: index loops mirror the algorithm.
#![allow(clippy::needless_range_loop)]

use num_complex::Complex64;

/// Iterations allowed for one eigenvalue (or pair) before giving up (EISPACK's 30).
const MAX_ITS: usize = 30;

/// Eigenvalues of `a` (row-major, unsorted), or `None` when the QR iteration does not
/// converge, or a value is not finite.
pub fn eigenvalues<const N: usize>(a: &[[f64; N]; N]) -> Option<[Complex64; N]> {
    let mut h = *a;
    hessenberg(&mut h);
    let (wr, wi) = hqr(&mut h)?;
    let out: [Complex64; N] = std::array::from_fn(|i| Complex64::new(wr[i], wi[i]));
    out.iter()
        .all(|z| z.re.is_finite() && z.im.is_finite())
        .then_some(out)
}

/// In-place Householder reduction to upper Hessenberg form (similarity: eigenvalues kept).
fn hessenberg<const N: usize>(a: &mut [[f64; N]; N]) {
    for k in 0..N.saturating_sub(2) {
        // Reflector v (in rows k+1..N) with H x = α e₁ for x = a[k+1..][k].
        let scale: f64 = (k + 1..N).map(|i| a[i][k].abs()).sum();
        if scale == 0.0 {
            continue;
        }
        let mut v = [0.0f64; N];
        let mut sq = 0.0;
        for i in k + 1..N {
            v[i] = a[i][k] / scale;
            sq += v[i] * v[i];
        }
        let norm = sq.sqrt();
        let alpha = if v[k + 1] > 0.0 { -norm } else { norm };
        v[k + 1] -= alpha;
        let vv: f64 = (k + 1..N).map(|i| v[i] * v[i]).sum();
        if vv == 0.0 {
            continue;
        }
        let beta = 2.0 / vv;
        // Left: rows k+1..N, columns k..N.
        for j in k..N {
            let mut s = 0.0;
            for i in k + 1..N {
                s += v[i] * a[i][j];
            }
            let s = s * beta;
            for i in k + 1..N {
                a[i][j] -= s * v[i];
            }
        }
        // Right: all rows, columns k+1..N.
        for i in 0..N {
            let mut s = 0.0;
            for j in k + 1..N {
                s += a[i][j] * v[j];
            }
            let s = s * beta;
            for j in k + 1..N {
                a[i][j] -= s * v[j];
            }
        }
        a[k + 1][k] = alpha * scale;
        for i in k + 2..N {
            a[i][k] = 0.0;
        }
    }
}

#[inline]
fn sign(a: f64, b: f64) -> f64 {
    if b >= 0.0 { a.abs() } else { -a.abs() }
}

/// Eigenvalues of an upper Hessenberg matrix (destroyed) by the implicit double-shift QR
/// iteration: (real parts, imaginary parts), a complex pair as (+im, −im).
#[allow(clippy::many_single_char_names)]
fn hqr<const N: usize>(a: &mut [[f64; N]; N]) -> Option<([f64; N], [f64; N])> {
    let mut wr = [0.0f64; N];
    let mut wi = [0.0f64; N];
    let mut anorm = 0.0;
    for i in 0..N {
        for j in i.saturating_sub(1)..N {
            anorm += a[i][j].abs();
        }
    }
    if !anorm.is_finite() {
        return None;
    }
    // nn: index of the last row of the active block (as a signed count for the loop end).
    let mut nn = N as isize - 1;
    let mut t = 0.0;
    while nn >= 0 {
        let n = nn as usize;
        let mut its = 0;
        loop {
            // Look for a single small subdiagonal element.
            let mut l = n;
            while l >= 1 {
                let mut s = a[l - 1][l - 1].abs() + a[l][l].abs();
                if s == 0.0 {
                    s = anorm;
                }
                if a[l][l - 1].abs() + s == s {
                    a[l][l - 1] = 0.0;
                    break;
                }
                l -= 1;
            }
            let mut x = a[n][n];
            if l == n {
                // One root.
                wr[n] = x + t;
                wi[n] = 0.0;
                nn -= 1;
                break;
            }
            let mut y = a[n - 1][n - 1];
            let mut w = a[n][n - 1] * a[n - 1][n];
            if l == n - 1 {
                // Two roots.
                let p = 0.5 * (y - x);
                let q = p * p + w;
                let z = q.abs().sqrt();
                x += t;
                if q >= 0.0 {
                    let z = p + sign(z, p);
                    wr[n - 1] = x + z;
                    wr[n] = if z != 0.0 { x - w / z } else { x + z };
                    wi[n - 1] = 0.0;
                    wi[n] = 0.0;
                } else {
                    wr[n - 1] = x + p;
                    wr[n] = x + p;
                    wi[n - 1] = z;
                    wi[n] = -z;
                }
                nn -= 2;
                break;
            }
            // No roots yet: a double-shift QR sweep on rows/columns l..=n.
            if its == MAX_ITS {
                return None;
            }
            if its == 10 || its == 20 {
                // Exceptional shift.
                t += x;
                for i in 0..=n {
                    a[i][i] -= x;
                }
                let s = a[n][n - 1].abs() + a[n - 1][n - 2].abs();
                x = 0.75 * s;
                y = x;
                w = -0.4375 * s * s;
            }
            its += 1;
            // Form the shift and look for two consecutive small subdiagonal elements.
            let (mut p, mut q, mut r);
            let mut m = n - 2;
            loop {
                let z = a[m][m];
                let rr = x - z;
                let ss = y - z;
                p = (rr * ss - w) / a[m + 1][m] + a[m][m + 1];
                q = a[m + 1][m + 1] - z - rr - ss;
                r = a[m + 2][m + 1];
                let s = p.abs() + q.abs() + r.abs();
                p /= s;
                q /= s;
                r /= s;
                if m == l {
                    break;
                }
                let u = a[m][m - 1].abs() * (q.abs() + r.abs());
                let v = p.abs() * (a[m - 1][m - 1].abs() + z.abs() + a[m + 1][m + 1].abs());
                if u + v == v {
                    break;
                }
                m -= 1;
            }
            for i in m + 2..=n {
                a[i][i - 2] = 0.0;
                if i != m + 2 {
                    a[i][i - 3] = 0.0;
                }
            }
            // The double QR step on rows l..=n and columns m..=n.
            let mut k = m;
            while k < n {
                if k != m {
                    p = a[k][k - 1];
                    q = a[k + 1][k - 1];
                    r = if k != n - 1 { a[k + 2][k - 1] } else { 0.0 };
                    x = p.abs() + q.abs() + r.abs();
                    if x != 0.0 {
                        p /= x;
                        q /= x;
                        r /= x;
                    }
                }
                let s = sign((p * p + q * q + r * r).sqrt(), p);
                if s != 0.0 {
                    if k == m {
                        if l != m {
                            a[k][k - 1] = -a[k][k - 1];
                        }
                    } else {
                        a[k][k - 1] = -s * x;
                    }
                    p += s;
                    x = p / s;
                    y = q / s;
                    let z = r / s;
                    q /= p;
                    r /= p;
                    // Row modification.
                    for j in k..=n {
                        let mut pp = a[k][j] + q * a[k + 1][j];
                        if k != n - 1 {
                            pp += r * a[k + 2][j];
                            a[k + 2][j] -= pp * z;
                        }
                        a[k + 1][j] -= pp * y;
                        a[k][j] -= pp * x;
                    }
                    // Column modification.
                    let mmin = if n < k + 3 { n } else { k + 3 };
                    for i in l..=mmin {
                        let mut pp = x * a[i][k] + y * a[i][k + 1];
                        if k != n - 1 {
                            pp += z * a[i][k + 2];
                            a[i][k + 2] -= pp * r;
                        }
                        a[i][k + 1] -= pp * q;
                        a[i][k] -= pp;
                    }
                }
                k += 1;
            }
        }
    }
    Some((wr, wi))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sorted(mut v: Vec<Complex64>) -> Vec<Complex64> {
        v.sort_by(|a, b| a.re.total_cmp(&b.re).then(a.im.total_cmp(&b.im)));
        v
    }

    #[test]
    fn rotation_block_and_real() {
        // [[0, −2, 0], [2, 0, 0], [0, 0, 3]]: eigenvalues ±2i and 3, exact to rounding.
        let m = [[0.0, -2.0, 0.0], [2.0, 0.0, 0.0], [0.0, 0.0, 3.0]];
        let e = sorted(eigenvalues(&m).unwrap().to_vec());
        assert!(
            e[0].re.abs() < 1e-14 && (e[0].im + 2.0).abs() < 1e-14,
            "{e:?}"
        );
        assert!(
            e[1].re.abs() < 1e-14 && (e[1].im - 2.0).abs() < 1e-14,
            "{e:?}"
        );
        assert!((e[2].re - 3.0).abs() < 1e-14 && e[2].im == 0.0, "{e:?}");
    }

    #[test]
    fn companion_matrix_roots() {
        // Companion matrix of Π (x − r_i)(x² + 1) with r = 1, 2, −3, 0.5: roots known exactly.
        // p(x) = (x − 1)(x − 2)(x + 3)(x − 0.5)(x² + 1).
        let roots = [1.0, 2.0, -3.0, 0.5];
        let mut c = vec![1.0]; // coefficients, highest first
        let mul = |c: &Vec<f64>, f: &[f64]| {
            let mut o = vec![0.0; c.len() + f.len() - 1];
            for (i, a) in c.iter().enumerate() {
                for (j, b) in f.iter().enumerate() {
                    o[i + j] += a * b;
                }
            }
            o
        };
        for r in roots {
            c = mul(&c, &[1.0, -r]);
        }
        c = mul(&c, &[1.0, 0.0, 1.0]);
        let mut m = [[0.0f64; 6]; 6];
        for j in 0..6 {
            m[0][j] = -c[j + 1];
        }
        for i in 1..6 {
            m[i][i - 1] = 1.0;
        }
        let e = sorted(eigenvalues(&m).unwrap().to_vec());
        let want = sorted(vec![
            Complex64::new(-3.0, 0.0),
            Complex64::new(0.0, -1.0),
            Complex64::new(0.0, 1.0),
            Complex64::new(0.5, 0.0),
            Complex64::new(1.0, 0.0),
            Complex64::new(2.0, 0.0),
        ]);
        for (a, b) in e.iter().zip(&want) {
            assert!((a - b).norm() < 1e-12, "{e:?}");
        }
    }

    #[test]
    fn non_finite_is_refused() {
        let mut m = [[1.0f64; 6]; 6];
        m[2][3] = f64::NAN;
        assert!(eigenvalues(&m).is_none());
    }
}
