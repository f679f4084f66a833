//! The harmonic-balance residual of the mesh equation and its analytic Jacobian.
//!
//! In the mesh phase θ = Ωτ the equation x'' + 2ζx' + k f(x) = F̄ + Σ η_n n²Ω² sin(nτΩ + ψ_n)
//! reads
//!
//! ```text
//! Ω² x_θθ + 2ζΩ x_θ + k(θ) f(x) = F̄ + Σ_n η_n n² Ω² sin(nθ + ψ_n)
//! ```
//!
//! and its Galerkin projection on {1, cos kθ, sin kθ}_{k ≤ H} (rows scaled by 1/2π for the
//! mean and 1/π for the harmonics, so that they are coefficient equations) is
//!
//! ```text
//! R(z, Ω) = L(Ω) z + N(z) − F(Ω) = 0
//! ```
//!
//! with L block-diagonal (harmonic k: [[−k²Ω², 2ζkΩ], [−2ζkΩ, −k²Ω²]]).
//!
//! **The dead-zone force, exactly.** With χ the contact indicator (|x| > b) and σ the signed
//! one (+1 for x > b, −1 for x < −b, 0 separated), f(x) = χ x − b σ, so
//!
//! ```text
//! N(z) = J(z) z − b q(z),   J_ml = P_m[k χ φ_l],   q_m = P_m[k σ]
//! ```
//!
//! where φ_l are the basis functions and P_m the projections. χ and σ are piecewise constant
//! between the switching times x(θ) = ±b, which are located to machine precision
//! ([`crate::fourier::Grid::level_crossings`]); their Fourier coefficients are then exact in
//! closed form: for a piece [α, β] with centre m and half-width d,
//! (1/2π)∫_α^β e^{−ipθ} dθ = e^{−ipm} sin(pd) / (πp). The stiffness k is a trigonometric
//! polynomial, so the coefficients of kχ and kσ are exact finite convolutions, and J is
//! assembled from them by the product-to-sum rules. Nothing is sampled: the kinks are not
//! smeared, whatever H. Because k f(x) vanishes at the switching times, the moving
//! boundaries contribute nothing to the derivative (Leibniz), so ∂N/∂z = J(z) exactly — the
//! analytic Jacobian is the matrix already assembled for the residual.
//!
//! For the rectangular-wave stiffness the Fourier series of k is truncated at
//! [`RECT_HARMONICS_PER_H`]·H harmonics (the Galerkin rows need the harmonics of kχ up to 2H
//! only; higher stiffness harmonics enter through the decay of χ̂).

use crate::error::HbError;
use crate::fourier::{self, Grid, SAMPLES_PER_HARMONIC, cos_index, sin_index};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;
use strutt_model::backlash::Contact;
use strutt_model::{MeshStiffness, Params};

/// Harmonics of the rectangular-wave stiffness retained per harmonic of the response.
pub const RECT_HARMONICS_PER_H: usize = 4;
/// Largest H accepted.
pub const MAX_HARMONICS: usize = 400;

/// A piece [start, end) of the period (in θ, end may exceed 2π for the piece that wraps)
/// with one contact regime.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Piece {
    /// Start θ.
    pub start: f64,
    /// End θ (> start).
    pub end: f64,
    /// Contact regime on the piece.
    #[serde(with = "contact_serde")]
    pub region: Contact,
}

mod contact_serde {
    use serde::{Deserialize, Deserializer, Serialize, Serializer};
    use strutt_model::backlash::Contact;
    pub fn serialize<S: Serializer>(c: &Contact, s: S) -> Result<S::Ok, S::Error> {
        match c {
            Contact::Drive => "drive",
            Contact::Separated => "separated",
            Contact::Back => "back",
        }
        .serialize(s)
    }
    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Contact, D::Error> {
        match String::deserialize(d)?.as_str() {
            "drive" => Ok(Contact::Drive),
            "separated" => Ok(Contact::Separated),
            "back" => Ok(Contact::Back),
            o => Err(serde::de::Error::custom(format!("unknown contact `{o}`"))),
        }
    }
}

/// Newton options for one periodic orbit.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NewtonOptions {
    /// Convergence: ‖R‖∞ ≤ tol · (1 + |F̄| + Σ η_n n²Ω²) and ‖Δz‖∞ ≤ tol · (1 + ‖z‖∞)
    /// (default 1e-11).
    pub tolerance: f64,
    /// Iteration cap (default 50; a backtracking line search halves steps that do not
    /// decrease ‖R‖).
    pub max_iterations: usize,
}

impl Default for NewtonOptions {
    fn default() -> Self {
        NewtonOptions {
            tolerance: 1e-11,
            max_iterations: 50,
        }
    }
}

impl NewtonOptions {
    /// Validate the ranges.
    pub fn validate(&self) -> Result<(), HbError> {
        if !(self.tolerance.is_finite() && self.tolerance > 0.0 && self.tolerance < 1e-2) {
            return Err(HbError::InvalidOption {
                field: "newton.tolerance",
                value: format!("{}", self.tolerance),
                allowed: "in (0, 1e-2)".into(),
            });
        }
        if self.max_iterations == 0 {
            return Err(HbError::InvalidOption {
                field: "newton.max_iterations",
                value: "0".into(),
                allowed: "≥ 1".into(),
            });
        }
        Ok(())
    }
}

/// Harmonic-balance residual, Jacobian and workspace for one parameter set (Ω free) and H.
#[derive(Debug, Clone)]
pub struct HarmonicBalance {
    h: usize,
    n: usize,
    zeta: f64,
    fbar: f64,
    b: f64,
    /// Stiffness harmonics (j, Re k̂_j, Im k̂_j), k̂_j = κ_j e^{iφ_j} / 2, j ≥ 1.
    stiff: Vec<(usize, f64, f64)>,
    jmax: usize,
    /// STE forcing (n, η n² sin ψ, η n² cos ψ): multiplies Ω² in rows a_n, b_n.
    forcing: Vec<(usize, f64, f64)>,
    grid: Grid,
    roots: Vec<f64>,
    pieces: Vec<Piece>,
    chi: Vec<[f64; 2]>,
    sigma: Vec<[f64; 2]>,
    w: Vec<[f64; 2]>,
    v: Vec<[f64; 2]>,
    jnl: Vec<f64>,
    scratch: Vec<f64>,
    lu: crate::linalg::DenseLu,
    lu_ext: Option<crate::linalg::DenseLu>,
}

impl HarmonicBalance {
    /// Set up for `params` (Ω is ignored: it is an argument of every evaluation) and H
    /// harmonics. Errors if the parameters are invalid, H is 0 or above [`MAX_HARMONICS`],
    /// or an STE harmonic order exceeds H (its forcing would be dropped).
    pub fn new(params: &Params, h: usize) -> Result<Self, HbError> {
        params.validate("")?;
        if h == 0 || h > MAX_HARMONICS {
            return Err(HbError::InvalidOption {
                field: "harmonics",
                value: format!("{h}"),
                allowed: format!("an integer in [1, {MAX_HARMONICS}]"),
            });
        }
        let max_order = params
            .ste
            .iter()
            .map(|s| s.order as usize)
            .max()
            .unwrap_or(0);
        if max_order > h {
            return Err(HbError::InvalidOption {
                field: "harmonics",
                value: format!("{h}"),
                allowed: format!("≥ {max_order}, the highest STE harmonic order"),
            });
        }
        let nk = match params.stiffness {
            MeshStiffness::Rectangular { .. } => RECT_HARMONICS_PER_H * h,
            _ => 0,
        };
        let mut stiff: Vec<(usize, f64, f64)> = Vec::new();
        for hk in params.stiffness.harmonics(nk) {
            let j = hk.order as usize;
            let (s, c) = hk.phase.sin_cos();
            let (re, im) = (0.5 * hk.amplitude * c, 0.5 * hk.amplitude * s);
            match stiff.iter_mut().find(|e| e.0 == j) {
                Some(e) => {
                    e.1 += re;
                    e.2 += im;
                }
                None => stiff.push((j, re, im)),
            }
        }
        stiff.retain(|e| e.1 != 0.0 || e.2 != 0.0);
        let jmax = stiff.iter().map(|e| e.0).max().unwrap_or(0);
        let mut forcing: Vec<(usize, f64, f64)> = Vec::new();
        for s in &params.ste {
            let o = s.order as usize;
            let w = s.amplitude * (o * o) as f64;
            let (sp, cp) = s.phase.sin_cos();
            match forcing.iter_mut().find(|e| e.0 == o) {
                Some(e) => {
                    e.1 += w * sp;
                    e.2 += w * cp;
                }
                None => forcing.push((o, w * sp, w * cp)),
            }
        }
        let n = fourier::dim(h);
        // χ̂, σ̂ up to 3H + J: the residual needs kχ up to 2H, the truncation estimate up
        // to 3H.
        let p = 3 * h + jmax;
        Ok(HarmonicBalance {
            h,
            n,
            zeta: params.zeta,
            fbar: params.fbar,
            b: params.backlash,
            stiff,
            jmax,
            forcing,
            grid: Grid::new(h, SAMPLES_PER_HARMONIC),
            roots: Vec::with_capacity(16),
            pieces: Vec::with_capacity(16),
            chi: vec![[0.0; 2]; p + 1],
            sigma: vec![[0.0; 2]; p + 1],
            w: vec![[0.0; 2]; 3 * h + 1],
            v: vec![[0.0; 2]; 3 * h + 1],
            jnl: vec![0.0; n * n],
            scratch: vec![0.0; n],
            lu: crate::linalg::DenseLu::new(n),
            lu_ext: None,
        })
    }

    /// Number of harmonics H.
    pub fn harmonics(&self) -> usize {
        self.h
    }

    /// Number of unknowns 2H + 1.
    pub fn dim(&self) -> usize {
        self.n
    }

    /// Backlash half-width b.
    pub fn backlash(&self) -> f64 {
        self.b
    }

    /// Mean force F̄.
    pub fn fbar(&self) -> f64 {
        self.fbar
    }

    /// Highest stiffness harmonic retained.
    pub fn stiffness_order(&self) -> usize {
        self.jmax
    }

    /// The stiffness k(θ) = 1 + Σ_j 2 Re(k̂_j e^{ijθ}) as represented here (exact for the
    /// cosine and Fourier shapes, truncated for the rectangular wave).
    pub fn stiffness_at(&self, theta: f64) -> f64 {
        let mut k = 1.0;
        for &(j, re, im) in &self.stiff {
            let (s, c) = (j as f64 * theta).sin_cos();
            k += 2.0 * (re * c - im * s);
        }
        k
    }

    /// Scale of the forcing, 1 + |F̄| + Σ η_n n²Ω², used in the residual tolerance.
    pub fn forcing_scale(&self, omega: f64) -> f64 {
        let w2 = omega * omega;
        1.0 + self.fbar.abs()
            + self
                .forcing
                .iter()
                .map(|&(_, s, c)| s.hypot(c) * w2)
                .sum::<f64>()
    }

    /// The contact pieces of the last evaluated orbit (covering one period).
    pub fn pieces(&self) -> &[Piece] {
        &self.pieces
    }

    /// The sampling grid with the samples of the last evaluated orbit.
    pub fn grid(&self) -> &Grid {
        &self.grid
    }

    /// Locate the switching times x(θ) = ±b of the orbit `z` and split the period into
    /// contact pieces. With b = 0 the whole period is one drive-side piece.
    pub fn update_pieces(&mut self, z: &[f64]) {
        self.pieces.clear();
        self.grid.sample(z);
        if self.b == 0.0 {
            self.pieces.push(Piece {
                start: 0.0,
                end: 2.0 * PI,
                region: Contact::Drive,
            });
            return;
        }
        self.roots.clear();
        self.grid.level_crossings(z, self.b, &mut self.roots);
        self.grid.level_crossings(z, -self.b, &mut self.roots);
        self.roots.sort_by(f64::total_cmp);
        self.roots.dedup_by(|a, b| (*a - *b).abs() <= 1e-14);
        let b = self.b;
        let classify = |x: f64| {
            if x > b {
                Contact::Drive
            } else if x < -b {
                Contact::Back
            } else {
                Contact::Separated
            }
        };
        if self.roots.is_empty() {
            self.pieces.push(Piece {
                start: 0.0,
                end: 2.0 * PI,
                region: classify(self.grid.x[0]),
            });
            return;
        }
        let m = self.roots.len();
        for i in 0..m {
            let start = self.roots[i];
            let end = if i + 1 < m {
                self.roots[i + 1]
            } else {
                self.roots[0] + 2.0 * PI
            };
            if end - start <= 0.0 {
                continue;
            }
            let x = fourier::eval(z, 0.5 * (start + end))[0];
            let region = classify(x);
            match self.pieces.last_mut() {
                Some(last) if last.region == region => last.end = end,
                _ => self.pieces.push(Piece { start, end, region }),
            }
        }
        if self.pieces.len() > 1 {
            let (first, last) = (self.pieces[0], self.pieces[self.pieces.len() - 1]);
            if first.region == last.region {
                // Merge the wrapping piece into the first one.
                self.pieces.pop();
                self.pieces[0].start = last.start - 2.0 * PI;
                self.pieces[0].end = first.end;
            }
        }
    }

    /// Exact Fourier coefficients of χ and σ up to order `w_max` + J from the pieces
    /// (χ = 1 − separated, σ = 1 − separated − 2·back), then those of kχ and kσ up to
    /// `w_max` by convolution with k̂, stored as (C_p, S_p) = (1/2π)∫ g (cos pθ, sin pθ) dθ.
    fn coefficients(&mut self, w_max: usize) {
        let p_max = w_max + self.jmax;
        for c in self.chi[..=p_max]
            .iter_mut()
            .chain(self.sigma[..=p_max].iter_mut())
        {
            *c = [0.0; 2];
        }
        self.chi[0][0] = 1.0;
        self.sigma[0][0] = 1.0;
        for piece in &self.pieces {
            let weight_sigma = match piece.region {
                Contact::Drive => continue,
                Contact::Separated => 1.0,
                Contact::Back => 2.0,
            };
            let weight_chi = if piece.region == Contact::Separated {
                1.0
            } else {
                0.0
            };
            let m = 0.5 * (piece.start + piece.end);
            let d = 0.5 * (piece.end - piece.start);
            // Î_p = (1/2π)∫_α^β e^{−ipθ} dθ = e^{−ipm} sin(pd)/(πp); Î_0 = d/π.
            let (sm, cm) = m.sin_cos();
            let (sd, cd) = d.sin_cos();
            let (mut c_pm, mut s_pm) = (1.0, 0.0);
            let (mut c_pd, mut s_pd) = (1.0, 0.0);
            for p in 0..=p_max {
                let (re, im) = if p == 0 {
                    (d / PI, 0.0)
                } else {
                    let a = s_pd / (PI * p as f64);
                    (c_pm * a, -s_pm * a)
                };
                self.chi[p][0] -= weight_chi * re;
                self.chi[p][1] -= weight_chi * im;
                self.sigma[p][0] -= weight_sigma * re;
                self.sigma[p][1] -= weight_sigma * im;
                // Rotate to p + 1.
                let c = c_pm * cm - s_pm * sm;
                s_pm = s_pm * cm + c_pm * sm;
                c_pm = c;
                let c = c_pd * cd - s_pd * sd;
                s_pd = s_pd * cd + c_pd * sd;
                c_pd = c;
            }
        }
        // ĝ_q for q < 0 is conj(ĝ_{−q}) (real functions).
        let at = |g: &[[f64; 2]], q: isize| -> (f64, f64) {
            let e = g[q.unsigned_abs()];
            if q >= 0 { (e[0], e[1]) } else { (e[0], -e[1]) }
        };
        for p in 0..=w_max {
            let (mut wr, mut wi) = at(&self.chi, p as isize);
            let (mut vr, mut vi) = at(&self.sigma, p as isize);
            for &(j, kr, ki) in &self.stiff {
                let (j, pi) = (j as isize, p as isize);
                // k̂_j ĝ_{p−j} + conj(k̂_j) ĝ_{p+j}
                let (ar, ai) = at(&self.chi, pi - j);
                let (br, bi) = at(&self.chi, pi + j);
                wr += kr * ar - ki * ai + kr * br + ki * bi;
                wi += kr * ai + ki * ar + kr * bi - ki * br;
                let (ar, ai) = at(&self.sigma, pi - j);
                let (br, bi) = at(&self.sigma, pi + j);
                vr += kr * ar - ki * ai + kr * br + ki * bi;
                vi += kr * ai + ki * ar + kr * bi - ki * br;
            }
            // ĝ_p = C_p − i S_p.
            self.w[p] = [wr, -wi];
            self.v[p] = [vr, -vi];
        }
    }

    /// Assemble J = P[kχ φ_l] (row-major, n × n) from the (C_p, S_p) of kχ by the
    /// product-to-sum rules.
    fn assemble_stiffness(&mut self) {
        let (h, n) = (self.h, self.n);
        let w = &self.w;
        let cc = |p: isize| w[p.unsigned_abs()][0];
        let ss = |p: isize| {
            let s = w[p.unsigned_abs()][1];
            if p >= 0 { s } else { -s }
        };
        let j = &mut self.jnl;
        j[0] = cc(0);
        for l in 1..=h {
            j[cos_index(l)] = cc(l as isize);
            j[sin_index(l)] = ss(l as isize);
        }
        for k in 1..=h {
            let (ra, rb) = (cos_index(k) * n, sin_index(k) * n);
            let ki = k as isize;
            j[ra] = 2.0 * cc(ki);
            j[rb] = 2.0 * ss(ki);
            for l in 1..=h {
                let li = l as isize;
                let (ca, cb) = (cos_index(l), sin_index(l));
                // (1/π)∫ w cos k cos l = C_{k−l} + C_{k+l}
                j[ra + ca] = cc(ki - li) + cc(ki + li);
                // (1/π)∫ w cos k sin l = S_{l+k} + S_{l−k}
                j[ra + cb] = ss(li + ki) + ss(li - ki);
                // (1/π)∫ w sin k cos l = S_{k+l} + S_{k−l}
                j[rb + ca] = ss(ki + li) + ss(ki - li);
                // (1/π)∫ w sin k sin l = C_{k−l} − C_{k+l}
                j[rb + cb] = cc(ki - li) - cc(ki + li);
            }
        }
    }

    /// N(z) = P[k f(x)] into `out`, and J = ∂N/∂z (row-major) kept in the workspace.
    fn nonlinear(&mut self, z: &[f64], out: &mut [f64]) {
        self.update_pieces(z);
        self.coefficients(2 * self.h);
        self.assemble_stiffness();
        let n = self.n;
        for (i, o) in out.iter_mut().enumerate() {
            let row = &self.jnl[i * n..(i + 1) * n];
            *o = row.iter().zip(z).map(|(a, b)| a * b).sum();
        }
        if self.b != 0.0 {
            // − b q, q = P[kσ]: (C₀, 2C_k, 2S_k).
            out[0] -= self.b * self.v[0][0];
            for k in 1..=self.h {
                out[cos_index(k)] -= self.b * 2.0 * self.v[k][0];
                out[sin_index(k)] -= self.b * 2.0 * self.v[k][1];
            }
        }
    }

    /// Add L(Ω) z − F(Ω) to `r` (the linear part of the residual).
    fn add_linear(&self, z: &[f64], omega: f64, r: &mut [f64]) {
        let w2 = omega * omega;
        for k in 1..=self.h {
            let kf = k as f64;
            let (ia, ib) = (cos_index(k), sin_index(k));
            let (a, b) = (z[ia], z[ib]);
            // cos kθ: −k²Ω² a + 2ζkΩ b;  sin kθ: −2ζkΩ a − k²Ω² b
            r[ia] += -kf * kf * w2 * a + 2.0 * self.zeta * kf * omega * b;
            r[ib] += -2.0 * self.zeta * kf * omega * a - kf * kf * w2 * b;
        }
        // F = F̄ + Σ η_n n²Ω² (sin ψ cos nθ + cos ψ sin nθ)
        r[0] -= self.fbar;
        for &(o, fs, fc) in &self.forcing {
            r[cos_index(o)] -= fs * w2;
            r[sin_index(o)] -= fc * w2;
        }
    }

    /// Residual R(z, Ω) into `r`.
    pub fn residual(&mut self, z: &[f64], omega: f64, r: &mut [f64]) {
        self.nonlinear(z, r);
        self.add_linear(z, omega, r);
    }

    /// Residual R(z, Ω) into `r`, ∂R/∂z (row-major n × n) into `jz` and ∂R/∂Ω into `jw`.
    pub fn residual_jacobian(
        &mut self,
        z: &[f64],
        omega: f64,
        r: &mut [f64],
        jz: &mut [f64],
        jw: &mut [f64],
    ) {
        self.residual(z, omega, r);
        let n = self.n;
        jz.copy_from_slice(&self.jnl);
        let w2 = omega * omega;
        jw.fill(0.0);
        for k in 1..=self.h {
            let kf = k as f64;
            let (ia, ib) = (cos_index(k), sin_index(k));
            let (a, b) = (z[ia], z[ib]);
            jz[ia * n + ia] -= kf * kf * w2;
            jz[ia * n + ib] += 2.0 * self.zeta * kf * omega;
            jz[ib * n + ia] -= 2.0 * self.zeta * kf * omega;
            jz[ib * n + ib] -= kf * kf * w2;
            // ∂/∂Ω of the linear part
            jw[ia] = -2.0 * kf * kf * omega * a + 2.0 * self.zeta * kf * b;
            jw[ib] = -2.0 * self.zeta * kf * a - 2.0 * kf * kf * omega * b;
        }
        for &(o, fs, fc) in &self.forcing {
            jw[cos_index(o)] -= 2.0 * fs * omega;
            jw[sin_index(o)] -= 2.0 * fc * omega;
        }
    }

    /// Estimated relative truncation error of the solution `z` at Ω (see
    /// [`crate::truncation`]): the harmonics H+1..2H of k f(x) that the H-system drops,
    /// r_p, exactly from the pieces, each divided by |1 − p²Ω² + 2iζpΩ|, relative to the
    /// dynamic part of z: sqrt(Σ |r_p|² / |d_p|²) / ‖z_dyn‖₂.
    pub fn truncation_error(&mut self, z: &[f64], omega: f64) -> f64 {
        let h = self.h;
        self.update_pieces(z);
        self.coefficients(3 * h);
        let w = &self.w;
        let cc = |p: isize| w[p.unsigned_abs()][0];
        let ss = |p: isize| {
            let s = w[p.unsigned_abs()][1];
            if p >= 0 { s } else { -s }
        };
        let mut err2 = 0.0;
        for p in h + 1..=2 * h {
            let pi = p as isize;
            // Rows a_p, b_p of P[kχ x] − b P[kσ] (same product-to-sum rules as J).
            let mut ra = 2.0 * cc(pi) * z[0] - self.b * 2.0 * self.v[p][0];
            let mut rb = 2.0 * ss(pi) * z[0] - self.b * 2.0 * self.v[p][1];
            for l in 1..=h {
                let li = l as isize;
                let (a, b) = (z[cos_index(l)], z[sin_index(l)]);
                ra += (cc(pi - li) + cc(pi + li)) * a + (ss(li + pi) + ss(li - pi)) * b;
                rb += (ss(pi + li) + ss(pi - li)) * a + (cc(pi - li) - cc(pi + li)) * b;
            }
            let pf = p as f64;
            let dre = 1.0 - pf * pf * omega * omega;
            let dim = 2.0 * self.zeta * pf * omega;
            err2 += (ra * ra + rb * rb) / (dre * dre + dim * dim);
        }
        let dyn2: f64 = z[1..].iter().map(|v| v * v).sum();
        if err2 == 0.0 {
            0.0
        } else if dyn2 == 0.0 {
            f64::INFINITY
        } else {
            (err2 / dyn2).sqrt()
        }
    }

    /// The orbit with the teeth in drive-side contact all period: x = b + y with
    /// (L(Ω) + P[kφ]) y = F(Ω), the linear (b = 0) harmonic-balance system. For b = 0 this is
    /// the periodic solution itself; for b > 0 it is exact as long as min x ≥ b.
    pub fn full_contact_solution(&mut self, omega: f64, z: &mut [f64]) -> Result<(), HbError> {
        let n = self.n;
        let saved_b = self.b;
        self.b = 0.0;
        z.fill(0.0);
        let mut r = std::mem::take(&mut self.scratch);
        let mut jz = vec![0.0; n * n];
        let mut jw = vec![0.0; n];
        // R is affine in z for b = 0: R(z) = A z − F, so z = A⁻¹ F = −A⁻¹ R(0).
        self.residual_jacobian(z, omega, &mut r, &mut jz, &mut jw);
        self.b = saved_b;
        for v in r.iter_mut() {
            *v = -*v;
        }
        let ok = self.lu.solve(&jz, &mut r);
        z.copy_from_slice(&r);
        self.scratch = r;
        if !ok {
            return Err(HbError::NonFinite {
                omega,
                what: "linear harmonic-balance solution (singular system)".into(),
            });
        }
        z[0] += saved_b;
        Ok(())
    }

    /// Newton's method at fixed Ω from the guess `z` (overwritten by the solution), with a
    /// backtracking line search on ‖R‖∞. Returns the iteration count.
    pub fn newton(
        &mut self,
        z: &mut [f64],
        omega: f64,
        opts: &NewtonOptions,
    ) -> Result<usize, HbError> {
        let n = self.n;
        let mut r = vec![0.0; n];
        let mut jz = vec![0.0; n * n];
        let mut jw = vec![0.0; n];
        let mut trial = vec![0.0; n];
        let mut rt = vec![0.0; n];
        let scale = self.forcing_scale(omega);
        let norm = |v: &[f64]| v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        self.residual_jacobian(z, omega, &mut r, &mut jz, &mut jw);
        let mut res = norm(&r);
        for it in 1..=opts.max_iterations {
            let mut dz = r.clone();
            if !self.lu.solve(&jz, &mut dz) {
                return Err(HbError::NonFinite {
                    omega,
                    what: "Newton step (singular Jacobian)".into(),
                });
            }
            let mut lambda = 1.0;
            loop {
                for i in 0..n {
                    trial[i] = z[i] - lambda * dz[i];
                }
                self.residual(&trial, omega, &mut rt);
                let rn = norm(&rt);
                if rn < res || lambda < 1e-3 || rn <= opts.tolerance * scale {
                    break;
                }
                lambda *= 0.5;
            }
            z.copy_from_slice(&trial);
            let step = lambda * norm(&dz);
            self.residual_jacobian(z, omega, &mut r, &mut jz, &mut jw);
            res = norm(&r);
            if !res.is_finite() {
                break;
            }
            if res <= opts.tolerance * scale && step <= opts.tolerance * (1.0 + norm(z)) {
                return Ok(it);
            }
        }
        Err(HbError::NewtonFailed {
            omega,
            harmonics: self.h,
            iterations: opts.max_iterations,
            residual: res,
        })
    }

    /// Solve the bordered system [[Jz, Jω], [tᵀ]] u = rhs in place (`a` row-major
    /// (n+1) × (n+1)). Returns false if singular.
    pub fn solve_bordered(&mut self, a: &[f64], rhs: &mut [f64]) -> bool {
        let lu = self
            .lu_ext
            .get_or_insert_with(|| crate::linalg::DenseLu::new(self.n + 1));
        lu.solve(a, rhs)
    }

    /// Solve Jz u = rhs in place with the Jacobian `jz` (row-major n × n).
    pub fn solve(&mut self, jz: &[f64], rhs: &mut [f64]) -> bool {
        self.lu.solve(jz, rhs)
    }
}
