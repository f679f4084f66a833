//! Floquet stability of the whole drive (docs/theory.md §5): the 3-DOF linear periodic system
//! x'' + Ĉ x' + K̂(τ) x = 0 of [`strutt_model::DriveSystem`] (state (x, x') ∈ R⁶,
//! x = M^{1/2} q, τ = ω_n t, period T = 2π/Ω).
//!
//! Method ([`Method::HighOrder`]):
//! 1. exact scalar damping shift x = e^{−στ} y with σ = tr Ĉ / 6, so that
//!    `y'' + (Ĉ − 2σI) y' + (K̂ − σĈ + σ²I) y = 0` has a traceless damping matrix and
//!    det Φ_y(T) = 1 exactly (Liouville): Φ_x = e^{−σT} P Φ_y P⁻¹, P = [[I, 0], [−σI, I]];
//!    the multipliers are e^{−σT} times those of Φ_y (no underflow at long periods);
//! 2. the period is split at the breaks of rectangular meshes (mesh B's shifted by γT);
//! 3. on each segment a variable-order Taylor series (the N-DOF form of the 2×2 scheme of
//!    `taylor.rs`): with τ = τ₀ + h s and Taylor coefficients Y_m (in s) of y,
//!
//!    ```text
//!    (m+1)(m+2) Y_{m+2} = −(m+1) h D Y_{m+1} − h² K₀ Y_m − Σ_c w_c Σ_{i=0}^{m} κ_{c,i} (w_c·Y_{m−i})
//!    D = Ĉ − 2σI,  K₀ = K̂_w + Σ_c w_c w_cᵀ − σĈ + σ²I,
//!    κ_{c,i} = h² Σ_j a_j (jΩh)^i / i! cos(jΩτ₀ + φ_j − 2πjγ_c + iπ/2)   (Taylor coefficients of h²(k̂_c − 1))
//!    ```
//!
//!    (each mesh is rank one, so its convolution is a scalar one); the series is summed
//!    until the last two terms fall below the step's error budget; the step is chosen from
//!    ω_eff = sqrt(λ_max K̂_max) + ‖D‖ + j_max Ω (ω_eff h ≈ 3.5);
//! 4. on segments where every mesh is constant (rectangular pieces, κ = 0) the exact matrix
//!    exponential by scaling and squaring of one converged Taylor step;
//! 5. multipliers by faer's eigenvalues (`dense.rs`), sorted by modulus.
//!
//! [`Method::Rk4`]: the workspace's classic RK4 (`strutt_ode::Rk4`) on the unshifted system,
//! split at the same breaks: the independent cross-check.

// Matrix code: index loops mirror the formulas.
#![allow(clippy::needless_range_loop)]

use crate::dense;
use crate::eig_small;
use crate::error::FloquetError;
use crate::options::{FloquetOptions, Method};
use crate::result::{Complex64, Verdict};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;
use strutt_model::drive::{DOF, M3, STATE, V3, jacobi3};
use strutt_model::{DriveSystem, Harmonic, MeshStiffness, System};
use strutt_ode::Rk4;

/// 6×6 matrix, row-major.
pub type M6 = [[f64; STATE]; STATE];

/// Highest Taylor order.
const P_MAX: usize = 60;
/// Lowest order at which the convergence test may stop the series.
const P_MIN: usize = 8;
/// Target scaled step ω_eff h (as the 2×2 scheme).
const RHO_TARGET: f64 = 3.5;
/// Fraction of the tolerance given to truncation.
const TRUNCATION_SHARE: f64 = 0.1;
/// Relative size (to the step budget) below which a stiffness Taylor coefficient is dropped.
const KAPPA_NEGLIGIBLE: f64 = 1e-6;
/// RK4 error constant and step cap (as `rk4path.rs`): ωh = (12 tol / Θ)^{1/4} ≤ 0.5.
const RK4_ERROR_CONSTANT: f64 = 12.0;
const RK4_MAX_WH: f64 = 0.5;
/// Most harmonics kept per mesh on a trigonometric segment.
const MAX_HARMONICS: usize = 64;

/// How the drive loses stability (dominant multiplier of an unstable point). Results hold
/// it as `Option<DriveInstability>`, `Some` exactly when the verdict is unstable, serialized
/// by [`drive_instability_field`] as one string (`"none"` when stable), like the single-mesh
/// [`crate::Instability`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DriveInstability {
    /// A real multiplier through −1 (odd primary tongue: period-2T response).
    Flip,
    /// A real multiplier through +1 (even primary tongue: period-T response).
    Divergence,
    /// A complex pair leaves the unit circle (combination tongue: quasi-periodic growth).
    NeimarkSacker,
}

/// Serde of an `Option<DriveInstability>` as one string: the instability's name, or
/// `"none"` for a point that is not unstable (the JSON of every drive result and map).
pub mod drive_instability_field {
    use super::DriveInstability;
    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    #[derive(Serialize, Deserialize)]
    #[serde(rename_all = "snake_case")]
    enum Name {
        None,
        Flip,
        Divergence,
        NeimarkSacker,
    }

    fn name(v: Option<DriveInstability>) -> Name {
        match v {
            None => Name::None,
            Some(DriveInstability::Flip) => Name::Flip,
            Some(DriveInstability::Divergence) => Name::Divergence,
            Some(DriveInstability::NeimarkSacker) => Name::NeimarkSacker,
        }
    }

    fn of(n: Name) -> Option<DriveInstability> {
        match n {
            Name::None => None,
            Name::Flip => Some(DriveInstability::Flip),
            Name::Divergence => Some(DriveInstability::Divergence),
            Name::NeimarkSacker => Some(DriveInstability::NeimarkSacker),
        }
    }

    /// `Some(i)` as `i`'s name, `None` as `"none"`.
    pub fn serialize<S: Serializer>(v: &Option<DriveInstability>, s: S) -> Result<S::Ok, S::Error> {
        name(*v).serialize(s)
    }

    /// The inverse of [`serialize`].
    pub fn deserialize<'de, D: Deserializer<'de>>(
        d: D,
    ) -> Result<Option<DriveInstability>, D::Error> {
        Name::deserialize(d).map(of)
    }

    /// A grid of them (`grid[iy][ix]`), each as one string.
    pub mod grid {
        use super::{DriveInstability, Name, name, of};
        use serde::ser::SerializeSeq;
        use serde::{Deserialize, Deserializer, Serializer};

        /// Rows of names.
        pub fn serialize<S: Serializer>(
            v: &[Vec<Option<DriveInstability>>],
            s: S,
        ) -> Result<S::Ok, S::Error> {
            let mut seq = s.serialize_seq(Some(v.len()))?;
            for row in v {
                let names: Vec<Name> = row.iter().map(|x| name(*x)).collect();
                seq.serialize_element(&names)?;
            }
            seq.end()
        }

        /// The inverse of [`serialize`].
        pub fn deserialize<'de, D: Deserializer<'de>>(
            d: D,
        ) -> Result<Vec<Vec<Option<DriveInstability>>>, D::Error> {
            let rows = Vec::<Vec<Name>>::deserialize(d)?;
            Ok(rows
                .into_iter()
                .map(|r| r.into_iter().map(of).collect())
                .collect())
        }
    }
}

/// Multiplier range (max |μ| / min |μ|) up to which the Liouville residual is measured on the
/// period's monodromy.
const LIOUVILLE_RANGE: f64 = 1e6;

/// Where the Liouville residual is measured.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LiouvilleBasis {
    /// det Φ(T) from the multipliers.
    Period,
    /// Π det S_k of the step propagators.
    Steps,
}

/// Kind of parametric resonance a tongue belongs to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TongueKind {
    /// Primary: Ω ≈ 2 ω_i / n.
    Primary,
    /// Sum combination: Ω ≈ (ω_i + ω_j) / n.
    Sum,
}

/// The mode or mode pair held responsible for an instability: the resonance of the matching
/// kind (primary with the parity of the multiplier's sign for real multipliers, sum
/// combination for a complex pair) whose centre is nearest to Ω.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TongueLabel {
    /// Primary or sum.
    pub kind: TongueKind,
    /// Mode indices (ascending frequency).
    pub modes: Vec<usize>,
    /// Tongue order n.
    pub order: u32,
    /// Centre Ω_c of the tongue (2ω_i/n or (ω_i + ω_j)/n).
    pub centre_omega: f64,
}

/// Result of the drive's Floquet analysis.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DriveFloquetResult {
    /// Multipliers (serialized as [re, im]), descending modulus (ties: +im first).
    pub multipliers: Vec<Complex64>,
    /// Exponents ln μ / T (serialized as [re, im]).
    pub exponents: Vec<Complex64>,
    /// ρ = max |μ|.
    pub spectral_radius: f64,
    /// 1 − ρ.
    pub margin: f64,
    /// Φ_x(T) for the state (x, x'), x = M^{1/2} q (mass-normalised, non-dimensional time).
    pub monodromy: Vec<Vec<f64>>,
    /// tr Φ_x.
    pub trace: f64,
    /// det Φ_x = e^{−6σT} det Φ_y.
    pub det: f64,
    /// |det Φ / exp(−T tr(M⁻¹C)) − 1|, measured on the shifted monodromy (|det Φ_y − 1|).
    pub liouville_residual: f64,
    /// Where the Liouville residual was measured: on the period's monodromy (eigenvalue
    /// product), or, when the multipliers span more than 1e6 (strong damping over a long
    /// period: the smallest carry no digits), on the product of the step determinants.
    pub liouville_basis: LiouvilleBasis,
    /// Verdict.
    pub verdict: Verdict,
    /// Instability type (`"none"` in JSON when stable).
    #[serde(with = "drive_instability_field")]
    pub instability: Option<DriveInstability>,
    /// Floquet frequency of the dominant multiplier, arg μ / T (non-dimensional).
    pub floquet_frequency: f64,
    /// The tongue held responsible (unstable points only, when modes were supplied;
    /// omitted otherwise).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tongue: Option<TongueLabel>,
    /// T = 2π/Ω.
    pub period: f64,
    /// Integration steps (Taylor steps plus squarings, or RK4 steps).
    pub steps: usize,
    /// Options.
    pub options: FloquetOptions,
}

/// Per-mesh coefficient view on a segment.
#[derive(Debug, Clone)]
enum MeshSeg {
    /// k̂_c = value (constant on the segment).
    Const(f64),
    /// k̂_c = 1 + Σ a_j cos(jΩτ + φ'_j), phases already shifted by −2πjγ_c.
    Trig(Vec<Harmonic>),
}

/// A segment [t0, t1) with the per-mesh coefficient views (order of `sys.meshes`).
#[derive(Debug, Clone)]
struct Segment {
    t0: f64,
    t1: f64,
    meshes: Vec<MeshSeg>,
}

fn shifted_harmonics(shape: &MeshStiffness, gamma: f64) -> Vec<Harmonic> {
    shape
        .harmonics(0)
        .into_iter()
        .filter(|h| h.amplitude != 0.0)
        .take(MAX_HARMONICS)
        .map(|h| Harmonic {
            phase: h.phase - 2.0 * PI * h.order as f64 * gamma,
            ..h
        })
        .collect()
}

fn segments(sys: &DriveSystem) -> Vec<Segment> {
    let period = sys.period();
    let mut breaks = vec![0.0, period];
    for m in &sys.meshes {
        if let Some(p) = m.shape.pieces() {
            for &th in &p.breaks[1..p.breaks.len() - 1] {
                let t = ((th + 2.0 * PI * m.phase) / sys.omega).rem_euclid(period);
                breaks.push(t);
            }
            // θ = 0 may itself be a jump (double contact starting there): add it too; an
            // extra break where k is continuous costs one segment and changes nothing.
            breaks.push((2.0 * PI * m.phase / sys.omega).rem_euclid(period));
        }
    }
    breaks.sort_by(|a, b| a.total_cmp(b));
    breaks.dedup_by(|a, b| (*a - *b).abs() <= 1e-14 * period);
    breaks
        .windows(2)
        .filter(|w| w[1] > w[0])
        .map(|w| {
            let mid = 0.5 * (w[0] + w[1]);
            let meshes = sys
                .meshes
                .iter()
                .map(|m| match &m.shape {
                    MeshStiffness::Rectangular { .. } => {
                        MeshSeg::Const(m.shape.eval(sys.omega * mid - 2.0 * PI * m.phase))
                    }
                    s => {
                        let h = shifted_harmonics(s, m.phase);
                        if h.is_empty() {
                            MeshSeg::Const(1.0)
                        } else {
                            MeshSeg::Trig(h)
                        }
                    }
                })
                .collect();
            Segment {
                t0: w[0],
                t1: w[1],
                meshes,
            }
        })
        .collect()
}

/// The shifted constant matrices: (σ, D = Ĉ − 2σI, K₀ = K̂_w + Σ w wᵀ − σĈ + σ²I).
fn shifted(sys: &DriveSystem) -> (f64, M3, M3) {
    let sigma = sys.trace_c() / (2.0 * DOF as f64);
    let mut d = sys.c;
    let mut k0 = sys.k_worm;
    for i in 0..DOF {
        d[i][i] -= 2.0 * sigma;
        k0[i][i] += sigma * sigma;
        for j in 0..DOF {
            k0[i][j] -= sigma * sys.c[i][j];
        }
    }
    for m in &sys.meshes {
        for i in 0..DOF {
            for j in 0..DOF {
                k0[i][j] += m.w[i] * m.w[j];
            }
        }
    }
    (sigma, d, k0)
}

fn frob(a: &M3) -> f64 {
    a.iter().flatten().map(|v| v * v).sum::<f64>().sqrt()
}

/// ω_eff on a segment: sqrt(λ_max of K₀ + Σ (k̂_max − 1) w wᵀ) + ‖D‖_F + j_max Ω.
fn omega_eff(sys: &DriveSystem, seg: &Segment, d: &M3, k0: &M3) -> f64 {
    let mut k = *k0;
    let mut jmax = 0u32;
    for (m, ms) in sys.meshes.iter().zip(&seg.meshes) {
        let extra = match ms {
            MeshSeg::Const(v) => v - 1.0,
            MeshSeg::Trig(h) => {
                jmax = jmax.max(h.iter().map(|h| h.order).max().unwrap_or(0));
                h.iter().map(|h| h.amplitude).sum::<f64>()
            }
        };
        for i in 0..DOF {
            for j in 0..DOF {
                k[i][j] += extra.max(0.0) * m.w[i] * m.w[j];
            }
        }
    }
    let (l, _) = jacobi3(&k);
    let lmax = l.iter().copied().fold(0.0, f64::max);
    lmax.sqrt() + frob(d) + jmax as f64 * sys.omega
}

/// Two meshes × six propagator columns: the width of the mesh convolutions.
const NC: usize = 2 * STATE;

/// A Taylor coefficient Y_m of the six propagator columns: `[component][column]`
/// (column-contiguous, so that the columns advance together: SIMD over the columns).
type Coef = [[f64; STATE]; DOF];

/// Work area of one Taylor step (fixed size, boxed once per [`DriveWorkspace`]; a step
/// reads only what it wrote, so nothing is cleared between steps).
struct Work {
    /// Y_m.
    y: [Coef; P_MAX + 2],
    /// w_c·Y_m: `p[m][c·6 + col]`.
    p: [[f64; NC]; P_MAX + 2],
    /// κ_{c,i} broadcast over the columns: `kv[i][c·6 + col] = κ_{c,i}`.
    kv: [[f64; NC]; P_MAX + 1],
}

impl Work {
    fn new() -> Box<Self> {
        Box::new(Work {
            y: [[[0.0; STATE]; DOF]; P_MAX + 2],
            p: [[0.0; NC]; P_MAX + 2],
            kv: [[0.0; NC]; P_MAX + 1],
        })
    }
}

/// Reusable work areas of the drive's Floquet kernel (the Taylor recurrence and the
/// eigen-solve): one per worker, so that a map's points allocate nothing.
pub struct DriveWorkspace {
    work: Box<Work>,
    eig: dense::EigenWork<STATE>,
}

impl Default for DriveWorkspace {
    fn default() -> Self {
        DriveWorkspace {
            work: Work::new(),
            eig: dense::EigenWork::new(),
        }
    }
}

impl std::fmt::Debug for DriveWorkspace {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str("DriveWorkspace")
    }
}

#[inline]
fn mv(a: &M3, x: &V3) -> V3 {
    [
        a[0][0] * x[0] + a[0][1] * x[1] + a[0][2] * x[2],
        a[1][0] * x[0] + a[1][1] * x[1] + a[1][2] * x[2],
        a[2][0] * x[0] + a[2][1] * x[1] + a[2][2] * x[2],
    ]
}

/// w_c·Y for both meshes: `[c·6 + col]`.
#[inline(always)]
fn project(w: &[V3; 2], y: &Coef) -> [f64; NC] {
    let mut p = [0.0; NC];
    for c in 0..2 {
        for col in 0..STATE {
            p[c * STATE + col] = w[c][0] * y[0][col] + w[c][1] * y[1][col] + w[c][2] * y[2][col];
        }
    }
    p
}

/// One Taylor step of y'' + D y' + (K₀ + Σ (k̂_c − 1) w wᵀ) y = 0 over [τ₀, τ₀ + h):
/// the 6×6 propagator and the order used.
#[allow(clippy::too_many_arguments)]
fn taylor_step(
    sys: &DriveSystem,
    seg: &Segment,
    d: &M3,
    k0: &M3,
    tau0: f64,
    h: f64,
    eps: f64,
    wk: &mut Work,
) -> (M6, usize) {
    let nm = sys.meshes.len();
    let h2 = h * h;
    let mut dh = *d;
    let mut k0h = *k0;
    for i in 0..DOF {
        for j in 0..DOF {
            dh[i][j] *= h;
            k0h[i][j] *= h2;
        }
    }
    let negligible = KAPPA_NEGLIGIBLE * eps;
    // κ_{c,i}: Taylor coefficients (in s) of h²(k̂_c − 1) on the step; an absent mesh has
    // none (its w is zero as well).
    let mut kap = [[0.0f64; P_MAX + 1]; 2];
    let mut kap_len = 1usize;
    for c in 0..nm {
        let kap = &mut kap[c];
        match &seg.meshes[c] {
            MeshSeg::Const(v) => {
                kap[0] = (v - 1.0) * h2;
            }
            MeshSeg::Trig(harms) => {
                for hm in harms {
                    let j = hm.order as f64;
                    let theta = j * sys.omega * h;
                    // d^i/ds^i cos(φ₀ + θ s) at s = 0: θ^i cos(φ₀ + iπ/2), cycle (c, −s, −c, s).
                    let (s, co) = (j * sys.omega * tau0 + hm.phase).sin_cos();
                    let cyc = [co, -s, -co, s];
                    let mut t = hm.amplitude * h2;
                    for (i, ki) in kap.iter_mut().enumerate() {
                        *ki += t * cyc[i & 3];
                        kap_len = kap_len.max(i + 1);
                        t *= theta / (i + 1) as f64;
                        if t.abs() < negligible && i as f64 >= theta {
                            break;
                        }
                    }
                }
            }
        }
    }
    for (i, kv) in wk.kv[..kap_len].iter_mut().enumerate() {
        kv[..STATE].fill(kap[0][i]);
        kv[STATE..].fill(kap[1][i]);
    }
    let w: [V3; 2] = [
        sys.meshes.first().map_or([0.0; 3], |m| m.w),
        sys.meshes.get(1).map_or([0.0; 3], |m| m.w),
    ];
    let inv_h = 1.0 / h;
    // Column col < 3: y(0) = e_col, y'(0) = 0; col ≥ 3: y(0) = 0, dy/ds(0) = h e_{col−3}.
    let mut y0 = [[0.0; STATE]; DOF];
    let mut y1 = [[0.0; STATE]; DOF];
    for i in 0..DOF {
        y0[i][i] = 1.0;
        y1[i][DOF + i] = h;
    }
    wk.y[0] = y0;
    wk.y[1] = y1;
    wk.p[0] = project(&w, &y0);
    wk.p[1] = project(&w, &y1);
    let mut sum = [[0.0f64; STATE]; DOF];
    let mut dsum = [[0.0f64; STATE]; DOF];
    for i in 0..DOF {
        for col in 0..STATE {
            sum[i][col] = y0[i][col] + y1[i][col];
            dsum[i][col] = y1[i][col];
        }
    }
    let mut order = 1;
    let mut prev_tail = f64::INFINITY;
    for m in 0..P_MAX {
        let k = m + 2;
        let f = -1.0 / ((m + 1) * (m + 2)) as f64;
        let mf = (m + 1) as f64;
        let mut r = [[0.0f64; STATE]; DOF];
        {
            let (ya, yb) = (&wk.y[m + 1], &wk.y[m]);
            for i in 0..DOF {
                let a = [mf * dh[i][0], mf * dh[i][1], mf * dh[i][2]];
                let b = k0h[i];
                for col in 0..STATE {
                    r[i][col] = a[0] * ya[0][col]
                        + a[1] * ya[1][col]
                        + a[2] * ya[2][col]
                        + (b[0] * yb[0][col] + b[1] * yb[1][col] + b[2] * yb[2][col]);
                }
            }
        }
        // Σ_i κ_{c,i} (w_c·Y_{m−i}) for both meshes at once (12 lanes).
        let top = m.min(kap_len - 1);
        let mut conv = [0.0f64; NC];
        for (kv, pp) in wk.kv[..=top].iter().zip(wk.p[m - top..=m].iter().rev()) {
            for n in 0..NC {
                conv[n] += kv[n] * pp[n];
            }
        }
        let kf = k as f64;
        let mut ay = [0.0f64; STATE];
        for i in 0..DOF {
            for col in 0..STATE {
                let v = (r[i][col] + (w[0][i] * conv[col] + w[1][i] * conv[STATE + col])) * f;
                r[i][col] = v;
                sum[i][col] += v;
                dsum[i][col] += kf * v;
                ay[col] += v.abs();
            }
        }
        wk.p[k] = project(&w, &r);
        wk.y[k] = r;
        order = k;
        // Error of the last two terms in Φ: |Y_k| in the position rows, k|Y_k|/h in the
        // velocity rows.
        let ay = (ay[0] + ay[1]) + (ay[2] + ay[3]) + (ay[4] + ay[5]);
        let tail_k = ay * (1.0 + kf * inv_h);
        if k >= P_MIN && tail_k + prev_tail <= eps {
            break;
        }
        prev_tail = tail_k;
    }
    let mut s = [[0.0; STATE]; STATE];
    for i in 0..DOF {
        for col in 0..STATE {
            s[i][col] = sum[i][col];
            s[DOF + i][col] = dsum[i][col] * inv_h;
        }
    }
    (s, order)
}

#[inline]
fn mul6(a: &M6, b: &M6) -> M6 {
    let mut c = [[0.0; STATE]; STATE];
    for i in 0..STATE {
        for k in 0..STATE {
            let aik = a[i][k];
            for j in 0..STATE {
                c[i][j] += aik * b[k][j];
            }
        }
    }
    c
}

fn identity6() -> M6 {
    let mut m = [[0.0; STATE]; STATE];
    for (i, r) in m.iter_mut().enumerate() {
        r[i] = 1.0;
    }
    m
}

/// The monodromy of the shifted system: Φ_y(T), σ, and the step count.
#[derive(Debug, Clone, PartialEq)]
pub struct DriveMonodromy {
    /// Φ_y(T) of the shifted state (y, y'), x = e^{−στ} y.
    pub phi_y: M6,
    /// Shift σ = tr Ĉ / 6.
    pub sigma: f64,
    /// Period T.
    pub period: f64,
    /// Steps used.
    pub steps: usize,
    /// Σ ln det S_k over the step propagators (Liouville per step: ideally 0, since the
    /// shifted damping matrix is traceless).
    pub log_det_steps: f64,
}

/// Determinant of a 6×6 matrix by Gaussian elimination with partial pivoting.
fn det6(a: &M6) -> f64 {
    let mut m = *a;
    let mut det = 1.0;
    for k in 0..STATE {
        let p = (k..STATE)
            .max_by(|&i, &j| m[i][k].abs().total_cmp(&m[j][k].abs()))
            .unwrap_or(k);
        if m[p][k] == 0.0 {
            return 0.0;
        }
        if p != k {
            m.swap(p, k);
            det = -det;
        }
        det *= m[k][k];
        for i in k + 1..STATE {
            let f = m[i][k] / m[k][k];
            for j in k..STATE {
                m[i][j] -= f * m[k][j];
            }
        }
    }
    det
}

impl DriveMonodromy {
    /// Φ_x(T) = e^{−σT} P Φ_y P⁻¹, P = [[I, 0], [−σI, I]].
    pub fn phi_x(&self) -> M6 {
        let s = self.sigma;
        let e = (-s * self.period).exp();
        let mut p = identity6();
        let mut pinv = identity6();
        for i in 0..DOF {
            p[DOF + i][i] = -s;
            pinv[DOF + i][i] = s;
        }
        let mut m = mul6(&mul6(&p, &self.phi_y), &pinv);
        for r in &mut m {
            for v in r.iter_mut() {
                *v *= e;
            }
        }
        m
    }
}

/// Monodromy of the drive by the Taylor scheme (shifted; see the module docs).
pub fn drive_monodromy(
    sys: &DriveSystem,
    opts: &FloquetOptions,
) -> Result<DriveMonodromy, FloquetError> {
    drive_monodromy_in(sys, opts, &mut DriveWorkspace::default())
}

/// [`drive_monodromy`] in a reusable workspace (no allocation in the Taylor recurrence).
pub fn drive_monodromy_in(
    sys: &DriveSystem,
    opts: &FloquetOptions,
    ws: &mut DriveWorkspace,
) -> Result<DriveMonodromy, FloquetError> {
    opts.validate()?;
    validate_system(sys)?;
    let period = sys.period();
    let segs = segments(sys);
    let (sigma, d, k0) = shifted(sys);
    let wk = &mut *ws.work;
    let mut phi = identity6();
    let mut steps = 0;
    let mut log_det = 0.0;
    let eps_per_length = opts.tolerance * TRUNCATION_SHARE / period;
    for seg in &segs {
        let len = seg.t1 - seg.t0;
        let weff = omega_eff(sys, seg, &d, &k0);
        let all_const = seg.meshes.iter().all(|m| matches!(m, MeshSeg::Const(_)));
        let n_auto = ((weff * len / RHO_TARGET).ceil() as usize).max(1);
        let n = match opts.steps {
            Some(total) => ((total as f64 * len / period).round() as usize).max(1),
            None => n_auto,
        };
        if all_const {
            // exp(A L) = exp(A L / 2^s)^(2^s), 2^s ≥ n.
            let sq = (n as f64).log2().ceil().max(0.0) as u32;
            let h = len / f64::from(1u32 << sq.min(30));
            let (mut e, _) = taylor_step(sys, seg, &d, &k0, seg.t0, h, eps_per_length * h, wk);
            log_det += f64::from(1u32 << sq.min(30)) * det6(&e).abs().ln();
            for _ in 0..sq.min(30) {
                e = mul6(&e, &e);
            }
            phi = mul6(&e, &phi);
            steps += 1 + sq as usize;
        } else {
            let h = len / n as f64;
            for i in 0..n {
                let (s, _) = taylor_step(
                    sys,
                    seg,
                    &d,
                    &k0,
                    seg.t0 + i as f64 * h,
                    h,
                    eps_per_length * h,
                    wk,
                );
                log_det += det6(&s).abs().ln();
                phi = mul6(&s, &phi);
            }
            steps += n;
        }
    }
    if phi.iter().flatten().any(|v| !v.is_finite()) {
        return Err(FloquetError::NonFinite {
            omega: sys.omega,
            zeta: sigma,
            what: "drive monodromy overflowed".into(),
        });
    }
    Ok(DriveMonodromy {
        phi_y: phi,
        sigma,
        period,
        steps,
        log_det_steps: log_det,
    })
}

fn validate_system(sys: &DriveSystem) -> Result<(), FloquetError> {
    let bad = |field: &'static str, v: f64, allowed: &'static str| FloquetError::InvalidOption {
        field,
        value: format!("{v}"),
        allowed,
    };
    if !(sys.omega.is_finite() && sys.omega > 0.0) {
        return Err(bad("omega", sys.omega, "finite and > 0"));
    }
    if sys.meshes.len() > 2 {
        return Err(bad("meshes", sys.meshes.len() as f64, "at most 2"));
    }
    for m in &sys.meshes {
        if !(m.phase.is_finite() && (0.0..1.0).contains(&m.phase)) {
            return Err(bad("mesh_phase", m.phase, "in [0, 1)"));
        }
    }
    let all = sys
        .k_worm
        .iter()
        .chain(sys.c.iter())
        .flatten()
        .chain(sys.meshes.iter().flat_map(|m| m.w.iter()));
    for &v in all {
        if !v.is_finite() {
            return Err(bad("system", v, "finite coefficients"));
        }
    }
    Ok(())
}

/// The unshifted drive x'' = −Ĉ x' − K̂(τ) x on one segment (RK4 path).
struct Rk4Seg<'a> {
    sys: &'a DriveSystem,
    seg: &'a Segment,
}

impl System<STATE> for Rk4Seg<'_> {
    fn period(&self) -> f64 {
        self.sys.period()
    }
    #[inline]
    fn rhs(&self, tau: f64, y: &[f64; STATE], dy: &mut [f64; STATE]) {
        let mut k = self.sys.k_worm;
        for (m, ms) in self.sys.meshes.iter().zip(&self.seg.meshes) {
            let v = match ms {
                MeshSeg::Const(v) => *v,
                MeshSeg::Trig(_) => m.shape.eval(self.sys.omega * tau - 2.0 * PI * m.phase),
            };
            for i in 0..DOF {
                for j in 0..DOF {
                    k[i][j] += v * m.w[i] * m.w[j];
                }
            }
        }
        let x = [y[0], y[1], y[2]];
        let v = [y[3], y[4], y[5]];
        let cv = mv(&self.sys.c, &v);
        let kx = mv(&k, &x);
        for i in 0..DOF {
            dy[i] = v[i];
            dy[DOF + i] = -cv[i] - kx[i];
        }
    }
    fn jacobian(&self, _tau: f64, _y: &[f64; STATE], jac: &mut [[f64; STATE]; STATE]) {
        // Not used by the fixed-step path; the state matrix is linear in y.
        *jac = [[0.0; STATE]; STATE];
    }
}

/// Φ_x(T) by classic RK4 (`strutt_ode::Rk4`), split at the rectangular breaks; `steps` over
/// the period (default from the tolerance). Returns (Φ_x, steps).
pub fn drive_monodromy_rk4(
    sys: &DriveSystem,
    opts: &FloquetOptions,
) -> Result<(M6, usize), FloquetError> {
    opts.validate()?;
    validate_system(sys)?;
    let period = sys.period();
    let segs = segments(sys);
    let (_, d, k0) = shifted(sys);
    let total = opts.steps.unwrap_or_else(|| {
        let w = segs
            .iter()
            .map(|s| omega_eff(sys, s, &d, &k0))
            .fold(0.0, f64::max)
            + frob(&sys.c);
        let theta = w * period;
        let wh = (RK4_ERROR_CONSTANT * opts.tolerance / theta)
            .powf(0.25)
            .min(RK4_MAX_WH);
        ((theta / wh).ceil() as usize).max(1)
    });
    let mut cols = identity6();
    let mut steps = 0;
    for seg in &segs {
        let n = ((total as f64 * (seg.t1 - seg.t0) / period).round() as usize).max(1);
        let h = (seg.t1 - seg.t0) / n as f64;
        let s = Rk4Seg { sys, seg };
        for col in cols.iter_mut() {
            let mut out = [0.0; STATE];
            for i in 0..n {
                Rk4::step(&s, seg.t0 + i as f64 * h, col, h, &mut out);
                *col = out;
            }
        }
        steps += n;
    }
    let mut phi = [[0.0; STATE]; STATE];
    for (c, col) in cols.iter().enumerate() {
        for r in 0..STATE {
            phi[r][c] = col[r];
        }
    }
    if phi.iter().flatten().any(|v| !v.is_finite()) {
        return Err(FloquetError::NonFinite {
            omega: sys.omega,
            zeta: 0.0,
            what: "drive RK4 monodromy overflowed".into(),
        });
    }
    Ok((phi, steps))
}

/// The sorted spectrum of one drive monodromy and what every result derives from it.
struct Spectrum {
    /// Multipliers of the shifted monodromy Φ_y, descending modulus (ties: +im first).
    my: [Complex64; STATE],
    period: f64,
    liouville_residual: f64,
    liouville_basis: LiouvilleBasis,
    /// ln ρ of Φ_x.
    ln_rho: f64,
    instability: Option<DriveInstability>,
}

impl Spectrum {
    /// From the (unsorted) eigenvalues `my` of Φ_y.
    fn new(
        sys: &DriveSystem,
        mut my: [Complex64; STATE],
        sigma: f64,
        log_det_steps: Option<f64>,
        opts: &FloquetOptions,
    ) -> Self {
        let period = sys.period();
        my.sort_by(|a, b| b.norm().total_cmp(&a.norm()).then(b.im.total_cmp(&a.im)));
        // det Φ_y = Π μ_y (imaginary parts cancel).
        let det_y: Complex64 = my.iter().product();
        // Liouville: det Φ_x = exp(−T tr Ĉ); det Φ_y = det Φ_x e^{6σT} = exp(−T(tr Ĉ − 6σ)).
        let expected_ln = -period * (sys.trace_c() - 2.0 * DOF as f64 * sigma);
        let range = my[0].norm() / my[STATE - 1].norm();
        let (liouville_residual, liouville_basis) = match log_det_steps {
            // The eigenvalue product carries the determinant only while the multipliers span
            // less than LIOUVILLE_RANGE; beyond it the small ones are rounding noise and the
            // per-step determinants (each well conditioned) are the honest check.
            Some(ld) if range.is_nan() || range >= LIOUVILLE_RANGE => (
                ((ld - expected_ln).exp() - 1.0).abs(),
                LiouvilleBasis::Steps,
            ),
            _ => (
                (det_y.re / expected_ln.exp() - 1.0).abs(),
                LiouvilleBasis::Period,
            ),
        };
        let ln_rho = my[0].norm().ln() - sigma * period;
        let dom = my[0];
        let instability = if ln_rho < 0.0 {
            None
        } else if dom.im.abs() > opts.tolerance.sqrt() * dom.norm() {
            Some(DriveInstability::NeimarkSacker)
        } else if dom.re < 0.0 {
            Some(DriveInstability::Flip)
        } else {
            Some(DriveInstability::Divergence)
        };
        Spectrum {
            my,
            period,
            liouville_residual,
            liouville_basis,
            ln_rho,
            instability,
        }
    }
}

fn eigen_error(message: String) -> FloquetError {
    FloquetError::Eigen { n: STATE, message }
}

/// The monodromy by `opts.method`: (Φ_x, Φ_y, σ, steps, Σ ln det of the Taylor steps).
#[allow(clippy::type_complexity)]
fn monodromy_by_method(
    sys: &DriveSystem,
    opts: &FloquetOptions,
    ws: &mut DriveWorkspace,
) -> Result<(M6, M6, f64, usize, Option<f64>), FloquetError> {
    Ok(match opts.method {
        Method::HighOrder => {
            let m = drive_monodromy_in(sys, opts, ws)?;
            (m.phi_x(), m.phi_y, m.sigma, m.steps, Some(m.log_det_steps))
        }
        Method::Rk4 => {
            let (phi, steps) = drive_monodromy_rk4(sys, opts)?;
            (phi, phi, 0.0, steps, None)
        }
    })
}

/// One point of a drive map: what [`analyze_drive`] decides there, without the multiplier
/// list, the monodromy or the tongue label. The same monodromy bit for bit; the multipliers
/// from the fixed-size QR of `eig_small.rs` instead of faer's (equal to 1e-12 relative to
/// ρ, tested), so ρ may differ from [`analyze_drive`]'s in the last digits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DrivePoint {
    /// ρ = max |μ|.
    pub spectral_radius: f64,
    /// ln ρ (its sign is the verdict: unstable when ≥ 0).
    pub ln_rho: f64,
    /// ln ρ / T (per unit τ).
    pub exponent: f64,
    /// How stability is lost; `None` when stable (ρ < 1).
    pub instability: Option<DriveInstability>,
    /// As [`DriveFloquetResult::liouville_residual`].
    pub liouville_residual: f64,
}

/// The map kernel: the monodromy, one eigen-solve and the classification at `sys`'s Ω, in
/// a reusable workspace (the Taylor recurrence and the eigen-solve allocate nothing).
/// The multipliers come from a fixed-size Householder–Hessenberg + Francis double-shift QR
/// (≈ 7× cheaper than faer's general solver on a 6×6; faer if it fails to converge).
pub fn drive_point(
    sys: &DriveSystem,
    opts: &FloquetOptions,
    ws: &mut DriveWorkspace,
) -> Result<DrivePoint, FloquetError> {
    let (_, phi_y, sigma, _, log_det_steps) = monodromy_by_method(sys, opts, ws)?;
    // The fixed-size Francis QR (`eig_small.rs`); faer when it does not converge.
    let my = match eig_small::eigenvalues(&phi_y) {
        Some(my) => my,
        None => ws.eig.eigenvalues(&phi_y).map_err(eigen_error)?,
    };
    let sp = Spectrum::new(sys, my, sigma, log_det_steps, opts);
    Ok(DrivePoint {
        spectral_radius: sp.ln_rho.exp(),
        ln_rho: sp.ln_rho,
        exponent: sp.ln_rho / sp.period,
        instability: sp.instability,
        liouville_residual: sp.liouville_residual,
    })
}

/// Floquet analysis of the drive at its Ω: multipliers, verdict, instability type, the
/// tongue held responsible (from `mode_omegas`, the non-dimensional natural frequencies
/// ω_i/ω_n at mean stiffness, ascending; pass `&[]` to skip), Liouville residual.
pub fn analyze_drive(
    sys: &DriveSystem,
    mode_omegas: &[f64],
    opts: &FloquetOptions,
) -> Result<DriveFloquetResult, FloquetError> {
    let mut ws = DriveWorkspace::default();
    let (phi_x, phi_y, sigma, steps, log_det_steps) = monodromy_by_method(sys, opts, &mut ws)?;
    let my = ws.eig.eigenvalues(&phi_y).map_err(eigen_error)?;
    let sp = Spectrum::new(sys, my, sigma, log_det_steps, opts);
    let period = sp.period;
    let my = sp.my;
    let det_y: Complex64 = my.iter().product();
    let scale = (-sigma * period).exp();
    let multipliers: Vec<Complex64> = my.iter().map(|&m| m * scale).collect();
    let exponents: Vec<Complex64> = my
        .iter()
        .map(|&m| Complex64::new(m.norm().ln() / period - sigma, m.arg() / period))
        .collect();
    let spectral_radius = sp.ln_rho.exp();
    let stable = sp.instability.is_none();
    let dom = my[0];
    let tongue = sp
        .instability
        .and_then(|kind| label_tongue(kind, sys.omega, mode_omegas));
    let trace: f64 = (0..STATE).map(|i| phi_x[i][i]).sum();
    Ok(DriveFloquetResult {
        multipliers,
        exponents,
        spectral_radius,
        margin: 1.0 - spectral_radius,
        monodromy: phi_x.iter().map(|r| r.to_vec()).collect(),
        trace,
        det: det_y.re * (-(2.0 * DOF as f64) * sigma * period).exp(),
        liouville_residual: sp.liouville_residual,
        liouville_basis: sp.liouville_basis,
        verdict: if stable {
            Verdict::Stable
        } else {
            Verdict::Unstable
        },
        instability: sp.instability,
        floquet_frequency: dom.arg() / period,
        tongue,
        period,
        steps,
        options: *opts,
    })
}

/// Largest tongue order searched when labelling.
const MAX_TONGUE_ORDER: u32 = 64;

/// The tongue of the matching kind nearest to Ω: flip → primary of odd n, divergence →
/// primary of even n, Neimark–Sacker → sum combination (i < j) of any n.
pub fn label_tongue(kind: DriveInstability, omega: f64, modes: &[f64]) -> Option<TongueLabel> {
    let mut best: Option<(f64, TongueLabel)> = None;
    let mut consider = |centre: f64, label: TongueLabel| {
        if centre <= 0.0 {
            return;
        }
        let d = (omega / centre - 1.0).abs();
        if best.as_ref().is_none_or(|(bd, _)| d < *bd) {
            best = Some((d, label));
        }
    };
    match kind {
        DriveInstability::Flip | DriveInstability::Divergence => {
            let want_odd = kind == DriveInstability::Flip;
            for (i, &w) in modes.iter().enumerate() {
                for n in 1..=MAX_TONGUE_ORDER {
                    if (n % 2 == 1) == want_odd {
                        let c = 2.0 * w / n as f64;
                        consider(
                            c,
                            TongueLabel {
                                kind: TongueKind::Primary,
                                modes: vec![i],
                                order: n,
                                centre_omega: c,
                            },
                        );
                    }
                }
            }
        }
        DriveInstability::NeimarkSacker => {
            for i in 0..modes.len() {
                for j in i + 1..modes.len() {
                    for n in 1..=MAX_TONGUE_ORDER {
                        let c = (modes[i] + modes[j]) / n as f64;
                        consider(
                            c,
                            TongueLabel {
                                kind: TongueKind::Sum,
                                modes: vec![i, j],
                                order: n,
                                centre_omega: c,
                            },
                        );
                    }
                }
            }
        }
    }
    best.map(|(_, l)| l)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Deterministic pseudo-random numbers in [0, 1) (LCG, fixed seed).
    struct Lcg(u64);
    impl Lcg {
        fn next(&mut self) -> f64 {
            self.0 = self
                .0
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (self.0 >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    /// The map kernel's multipliers (fixed-size Francis QR, `eig_small.rs`) against faer's
    /// (`dense.rs`, what `strutt floquet` reports) on the monodromies of 300 random points
    /// of the shipped drive over both speed windows of the issue's maps (bull-gear tongue
    /// 560–720 rpm, pinion modes 3400–5200 rpm) and beyond, random γ, κ and damping:
    /// every multiplier within 1e-12 ρ, and ρ, the instability type and the Liouville
    /// residual of `drive_point` against `analyze_drive`.
    #[test]
    fn kernel_multipliers_match_faer() {
        let case = strutt_model::DriveCase::load(std::path::Path::new(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../reports/cases/dual_pinion.toml"
        )))
        .expect("case")
        .expect("[drive]");
        let s = case.model.scales();
        let opts = FloquetOptions::default();
        let mut ws = DriveWorkspace::default();
        let mut rng = Lcg(11);
        let (mut worst_mu, mut worst_rho) = (0.0f64, 0.0f64);
        for i in 0..300 {
            let mut m = case.model.clone();
            m.mesh_phase = rng.next();
            let kappa = [0.1, 0.6, 0.8 * rng.next()][i % 3];
            for mesh in m.meshes.iter_mut().flatten() {
                mesh.shape = MeshStiffness::Cosine { kappa, phase: 0.0 };
            }
            let rpm = match i % 3 {
                0 => 560.0 + 160.0 * rng.next(),
                1 => 3400.0 + 1800.0 * rng.next(),
                _ => 100.0 + 8000.0 * rng.next(),
            };
            let sys = m.system(s.omega_from_rpm(rpm), case.engaged());
            let mono = drive_monodromy_in(&sys, &opts, &mut ws).unwrap();
            let small = eig_small::eigenvalues(&mono.phi_y).expect("converged");
            let faer =
                dense::eigenvalues(&mono.phi_y.iter().map(|r| r.to_vec()).collect::<Vec<_>>())
                    .unwrap();
            let rho = faer.iter().map(|z| z.norm()).fold(0.0, f64::max);
            for z in &faer {
                let d = small
                    .iter()
                    .map(|w| (w - z).norm())
                    .fold(f64::INFINITY, f64::min);
                worst_mu = worst_mu.max(d / rho);
                assert!(d <= 1e-12 * rho, "point {i} ({rpm} rpm): {z} vs {small:?}");
            }
            let p = drive_point(&sys, &opts, &mut ws).unwrap();
            let r = analyze_drive(&sys, &[], &opts).unwrap();
            let dr = (p.spectral_radius - r.spectral_radius).abs() / r.spectral_radius;
            worst_rho = worst_rho.max(dr);
            assert!(
                dr <= 1e-12,
                "point {i}: ρ {} vs {}",
                p.spectral_radius,
                r.spectral_radius
            );
            if p.ln_rho.abs() > 1e-12 {
                assert_eq!(p.instability, r.instability, "point {i}");
            }
            assert!((p.liouville_residual - r.liouville_residual).abs() <= 1e-12);
        }
        eprintln!("eig_small vs faer: worst |Δμ|/ρ {worst_mu:e}, worst |Δρ|/ρ {worst_rho:e}");
    }

    #[test]
    fn label_picks_parity_and_pairs() {
        let modes = [0.2, 1.4, 1.45];
        let l = label_tongue(DriveInstability::Flip, 2.0 * 1.4, &modes).unwrap();
        assert_eq!(
            (l.kind, l.modes.clone(), l.order),
            (TongueKind::Primary, vec![1], 1)
        );
        let l = label_tongue(DriveInstability::Divergence, 1.4, &modes).unwrap();
        assert_eq!(l.order % 2, 0);
        let l = label_tongue(DriveInstability::NeimarkSacker, 1.6, &modes).unwrap();
        assert_eq!((l.kind, l.modes, l.order), (TongueKind::Sum, vec![0, 1], 1));
    }
}
