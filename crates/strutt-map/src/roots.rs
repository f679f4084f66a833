//! Scalar root finding and minimisation (Brent 1973, "Algorithms for Minimization without
//! Derivatives", ch. 4 `zero` and ch. 5 `localmin`), counting function evaluations.

/// Iteration cap of both methods (far above what a bracket of width ≥ 1e-300 needs).
const MAX_ITER: usize = 200;
/// Golden-section ratio c = (3 − √5)/2 of `localmin`.
const GOLDEN: f64 = 0.381_966_011_250_105_1;

/// A root of `f` in the bracket [a, b] with f(a) f(b) ≤ 0, to `xtol` absolute: the returned x
/// is within `xtol` of a sign change of `f`. `fa`, `fb` are f(a), f(b). Returns (x, evals).
pub fn brent_root(
    mut f: impl FnMut(f64) -> f64,
    a: f64,
    b: f64,
    fa: f64,
    fb: f64,
    xtol: f64,
) -> (f64, usize) {
    debug_assert!(fa * fb <= 0.0, "brent_root needs a bracket");
    let (mut a, mut b, mut fa, mut fb) = (a, b, fa, fb);
    let (mut c, mut fc) = (a, fa);
    let mut d = b - a;
    let mut e = d;
    let mut evals = 0;
    for _ in 0..MAX_ITER {
        if fb == 0.0 {
            return (b, evals);
        }
        if (fb > 0.0) == (fc > 0.0) {
            c = a;
            fc = fa;
            d = b - a;
            e = d;
        }
        if fc.abs() < fb.abs() {
            a = b;
            b = c;
            c = a;
            fa = fb;
            fb = fc;
            fc = fa;
        }
        // Stop when the bracket [b, c] is within 2·tol1 (|x − root| ≤ tol1 ≤ xtol).
        let tol1 = 2.0 * f64::EPSILON * b.abs() + 0.5 * xtol;
        let m = 0.5 * (c - b);
        if m.abs() <= tol1 {
            return (b, evals);
        }
        if e.abs() >= tol1 && fa.abs() > fb.abs() {
            // Secant (a = c) or inverse quadratic interpolation.
            let s = fb / fa;
            let (mut p, mut q);
            if a == c {
                p = 2.0 * m * s;
                q = 1.0 - s;
            } else {
                let qa = fa / fc;
                let r = fb / fc;
                p = s * (2.0 * m * qa * (qa - r) - (b - a) * (r - 1.0));
                q = (qa - 1.0) * (r - 1.0) * (s - 1.0);
            }
            if p > 0.0 {
                q = -q;
            } else {
                p = -p;
            }
            if 2.0 * p < (3.0 * m * q - (tol1 * q).abs()).min((e * q).abs()) {
                e = d;
                d = p / q;
            } else {
                d = m;
                e = m;
            }
        } else {
            d = m;
            e = m;
        }
        a = b;
        fa = fb;
        b += if d.abs() > tol1 { d } else { tol1.copysign(m) };
        fb = f(b);
        evals += 1;
    }
    (b, evals)
}

/// Minimum of a unimodal `f` on [a, b] to `xtol` (plus √ε relative): returns
/// (x_min, f(x_min), evals).
pub fn brent_min(mut f: impl FnMut(f64) -> f64, a: f64, b: f64, xtol: f64) -> (f64, f64, usize) {
    let sqrt_eps = f64::EPSILON.sqrt();
    let (mut a, mut b) = (a, b);
    let mut x = a + GOLDEN * (b - a);
    let (mut w, mut v) = (x, x);
    let mut fx = f(x);
    let mut evals = 1;
    let (mut fw, mut fv) = (fx, fx);
    let (mut d, mut e) = (0.0f64, 0.0f64);
    for _ in 0..MAX_ITER {
        let m = 0.5 * (a + b);
        let tol = sqrt_eps * x.abs() + xtol / 3.0;
        let t2 = 2.0 * tol;
        if (x - m).abs() <= t2 - 0.5 * (b - a) {
            break;
        }
        let mut golden = true;
        if e.abs() > tol {
            // Parabola through (v, fv), (w, fw), (x, fx).
            let r = (x - w) * (fx - fv);
            let mut q = (x - v) * (fx - fw);
            let mut p = (x - v) * q - (x - w) * r;
            q = 2.0 * (q - r);
            if q > 0.0 {
                p = -p;
            } else {
                q = -q;
            }
            if p.abs() < (0.5 * q * e).abs() && p > q * (a - x) && p < q * (b - x) {
                e = d;
                d = p / q;
                let u = x + d;
                if u - a < t2 || b - u < t2 {
                    d = tol.copysign(m - x);
                }
                golden = false;
            }
        }
        if golden {
            e = if x < m { b - x } else { a - x };
            d = GOLDEN * e;
        }
        let u = if d.abs() >= tol {
            x + d
        } else {
            x + tol.copysign(d)
        };
        let fu = f(u);
        evals += 1;
        if fu <= fx {
            if u < x {
                b = x;
            } else {
                a = x;
            }
            (v, fv, w, fw, x, fx) = (w, fw, x, fx, u, fu);
        } else {
            if u < x {
                a = u;
            } else {
                b = u;
            }
            if fu <= fw || w == x {
                (v, fv, w, fw) = (w, fw, u, fu);
            } else if fu <= fv || v == x || v == w {
                (v, fv) = (u, fu);
            }
        }
    }
    (x, fx, evals)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn root_of_cubic_to_tolerance() {
        // x³ − 2x − 5 = 0 has the root 2.0945514815423265 (Brent's classic example).
        let f = |x: f64| x * x * x - 2.0 * x - 5.0;
        let (x, n) = brent_root(f, 2.0, 3.0, f(2.0), f(3.0), 1e-12);
        assert!((x - 2.094_551_481_542_326_5).abs() < 1e-12, "{x}");
        assert!(n < 15, "{n}");
    }

    #[test]
    fn minimum_of_smooth_function() {
        // cos has its minimum at π on [2, 4].
        let (x, fx, n) = brent_min(f64::cos, 2.0, 4.0, 1e-10);
        assert!((x - std::f64::consts::PI).abs() < 1e-7, "{x}");
        assert!((fx + 1.0).abs() < 1e-14);
        assert!(n < 30, "{n}");
    }
}
