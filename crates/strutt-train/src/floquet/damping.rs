//! Modal damping ratios: the complex eigenvalues λ of the damped state matrix at mean
//! stiffness, A = [[0, I], [−K̄, −Ĉ]] (per unit τ), ζ_i = −Re λ / |λ| for an underdamped
//! mode, each matched to the undamped mode its eigenvector loads most (the position part
//! projected on the mass-normalised undamped shapes; greedy assignment, largest share
//! first). An overdamped mode (two real eigenvalues) gets ζ = −(λ₁ + λ₂) / (2 sqrt(λ₁λ₂)).

// Matrix code: index loops mirror the formulas.
#![allow(clippy::needless_range_loop)]

use super::dense::{EigenWork, ShiftedLu, normalise};
use super::{FloquetSystem, FloquetTrainError};
use num_complex::Complex64;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// Relative imaginary part below which an eigenvalue of the state matrix is real.
const REAL_TOLERANCE: f64 = 1e-10;

/// The damping of one undamped mode.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ModalDamping {
    /// Mode index (ascending undamped frequency).
    pub mode: usize,
    /// Undamped natural frequency (Hz).
    pub frequency_hz: f64,
    /// Damped natural frequency |Im λ| (Hz); 0 when overdamped.
    pub damped_frequency_hz: f64,
    /// Modal damping ratio ζ_i.
    pub zeta: f64,
    /// The matched eigenvalue λ (per unit τ).
    pub eigenvalue: Complex64,
    /// Share of the eigenvector's modal projection in this mode (1: uncoupled).
    pub match_share: f64,
    /// The mode's label.
    pub label: String,
}

/// Modal damping ratios of `sys` at mean stiffness, one per undamped mode.
pub fn modal_damping(sys: &FloquetSystem) -> Result<Vec<ModalDamping>, FloquetTrainError> {
    let n = sys.n;
    let m = 2 * n;
    let k = sys.mean_stiffness();
    let mut a = vec![0.0; m * m];
    for i in 0..n {
        a[i * m + n + i] = 1.0;
        for j in 0..n {
            a[(n + i) * m + j] = -k[i][j];
            a[(n + i) * m + n + j] = -sys.c[i][j];
        }
    }
    let mut eig = EigenWork::new(m);
    let mut lam = Vec::new();
    eig.eigenvalues(&a, &mut lam)
        .map_err(|message| FloquetTrainError::Eigen { n: m, message })?;
    let scale = lam.iter().map(|z| z.norm()).fold(0.0, f64::max).max(1e-300);
    let nm = sys.modes.len();
    // Projection shares of each eigenvector on the undamped modes.
    let mut lu = ShiftedLu::new();
    let mut tmp = Vec::new();
    let shares: Vec<Vec<f64>> = lam
        .iter()
        .map(|&l| {
            let shift = l + Complex64::new(1e-12, 1e-12) * l.norm().max(1e-9 * scale);
            lu.factor(&a, m, shift, 1e-300);
            let mut x: Vec<Complex64> = (0..m)
                .map(|j| Complex64::new(1.0, 0.1 * j as f64))
                .collect();
            for _ in 0..3 {
                lu.solve(&mut x, &mut tmp);
                normalise(&mut x);
            }
            let p: Vec<f64> = sys
                .modes
                .iter()
                .map(|md| {
                    (0..n)
                        .map(|i| x[i] * md.psi[i])
                        .sum::<Complex64>()
                        .norm_sqr()
                })
                .collect();
            let t: f64 = p.iter().sum::<f64>().max(1e-300);
            p.into_iter().map(|v| v / t).collect()
        })
        .collect();
    let is_real = |z: Complex64| z.im.abs() <= REAL_TOLERANCE * z.norm().max(1e-300);
    let mut out: Vec<Option<ModalDamping>> = vec![None; nm];
    let mut pairs: Vec<(f64, usize, usize)> = Vec::new();
    for (e, &l) in lam.iter().enumerate() {
        if l.im > 0.0 && !is_real(l) {
            for i in 0..nm {
                pairs.push((shares[e][i], e, i));
            }
        }
    }
    pairs.sort_by(|x, y| y.0.total_cmp(&x.0));
    let mut used = vec![false; lam.len()];
    for (share, e, i) in pairs {
        if used[e] || out[i].is_some() {
            continue;
        }
        used[e] = true;
        let l = lam[e];
        out[i] = Some(ModalDamping {
            mode: i,
            frequency_hz: sys.modes[i].frequency_hz,
            damped_frequency_hz: l.im.abs() * sys.omega_ref / (2.0 * PI),
            zeta: -l.re / l.norm(),
            eigenvalue: l,
            match_share: share,
            label: sys.modes[i].label.clone(),
        });
    }
    // Overdamped modes: the two real eigenvalues that load them most.
    for i in 0..nm {
        if out[i].is_some() {
            continue;
        }
        let mut reals: Vec<usize> = (0..lam.len())
            .filter(|&e| !used[e] && is_real(lam[e]))
            .collect();
        reals.sort_by(|&x, &y| shares[y][i].total_cmp(&shares[x][i]));
        if reals.len() >= 2 {
            let (l1, l2) = (lam[reals[0]].re, lam[reals[1]].re);
            used[reals[0]] = true;
            used[reals[1]] = true;
            out[i] = Some(ModalDamping {
                mode: i,
                frequency_hz: sys.modes[i].frequency_hz,
                damped_frequency_hz: 0.0,
                zeta: -(l1 + l2) / (2.0 * (l1 * l2).abs().sqrt()),
                eigenvalue: Complex64::new(l1.max(l2), 0.0),
                match_share: 0.5 * (shares[reals[0]][i] + shares[reals[1]][i]),
                label: sys.modes[i].label.clone(),
            });
        }
    }
    Ok(out.into_iter().flatten().collect())
}
