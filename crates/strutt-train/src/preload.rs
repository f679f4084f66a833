//! Pre-load sizing for any pre-load pattern, on the exact periodic response with every mesh
//! closed.
//!
//! With every mesh in working-flank contact the train is linear and its forcing is affine in
//! the pre-load magnitude P, so every mesh force and deflection is
//!
//! ```text
//! F_m(t) = F_m⁰(t) + P s_m(t),   u_m(t) = u_m⁰(t) + P v_m(t)
//! ```
//!
//! (F⁰, u⁰: loads and STE at P = 0; s, v: the unit pattern alone, no STE). The pre-loads
//! that keep mesh m closed (F_m ≥ 0 and u_m ≥ 0, the force and the contact criterion) at
//! every t form an interval: where s_m(t) > 0, P ≥ −F⁰/s; where s_m(t) < 0, P ≤ −F⁰/s;
//! where s_m(t) = 0 the mesh force is F⁰ whatever P, so F⁰ < 0 there empties the set. Hence
//!
//! ```text
//! P_lo = max_{t, s>0} (−F⁰/s),   P_hi = min_{t, s<0} (−F⁰/s),   feasible: [max(P_lo, 0), P_hi]
//! ```
//!
//! over every mesh and both criteria. The extrema of the ratio R = −F⁰/s are located on the
//! closed-form orbit: at the piece ends and at the zeros of N = F⁰' s − F⁰ s' (R' = −N/s²)
//! inside each subinterval, after splitting the subinterval at the zeros of s.
//!
//! Over a speed range the empty bands are found on the grid and their edges refined by
//! bisection on speed; the largest required pre-load is taken outside the bands only, with
//! each of the highest local maxima of the grid refined by golden section between its grid
//! neighbours (so that a finer grid gives the same value), and the value at every refined
//! band edge as a candidate.

use crate::forced::{
    ForcedError, ForcedOptions, LoadCase, PeriodicOrbit, Quantity, Signal, critical_points,
};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use strutt_model::train::GearTrain;
use strutt_model::train::statics::ContactState;

/// Default relative tolerance of the band edges (in speed): 1e-12, well inside the 1e-9
/// asked, because the required pre-load just outside a band can be steep (hundreds of N m
/// per rpm), and the largest required is often there.
pub const EDGE_TOLERANCE: f64 = 1e-12;
/// Golden-section iterations at most for the largest required pre-load between two grid
/// points: 0.618⁶⁰ ≈ 3e-13 of the bracket.
const GOLDEN_ITERS: usize = 60;
/// Bisection steps at most for one band edge.
const BISECT_MAX: usize = 80;

/// Which closure condition a bound comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Criterion {
    /// Mesh force F_m ≥ 0.
    Force,
    /// Mesh deflection u_m ≥ 0 (geometric contact).
    Deflection,
}

impl Criterion {
    fn symbol(self) -> &'static str {
        match self {
            Criterion::Force => "F",
            Criterion::Deflection => "u",
        }
    }
    fn unit_symbol(self) -> &'static str {
        match self {
            Criterion::Force => "s",
            Criterion::Deflection => "v",
        }
    }
}

/// One end of the feasible interval and where it binds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Bound {
    /// Pre-load magnitude (N m, the pattern's unit).
    pub value: f64,
    /// Mesh index.
    pub mesh: usize,
    /// Mesh name.
    pub mesh_name: String,
    /// Criterion.
    pub criterion: Criterion,
    /// Time in the period where it binds (s).
    pub t: f64,
}

/// The feasible pre-loads at one speed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "kind")]
pub enum Feasibility {
    /// [max(P_lo, 0), P_hi]: `lo` absent when no constraint bounds P below, `hi` absent when
    /// none bounds it above.
    Interval {
        /// P_lo (may be negative: no pre-load needed).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        lo: Option<Bound>,
        /// P_hi.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        hi: Option<Bound>,
    },
    /// No pre-load keeps every mesh closed.
    Empty {
        /// Why, in words.
        reason: String,
        /// P_lo where the interval crossed (absent when a mesh opens for every pre-load).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        lo: Option<Bound>,
        /// P_hi where the interval crossed.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        hi: Option<Bound>,
    },
}

/// The pre-load result at one speed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SpeedPreload {
    /// Input speed (rpm).
    pub rpm: f64,
    /// The feasible set.
    pub feasibility: Feasibility,
    /// Required pre-load max(P_lo, 0) where the set is not empty.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub required: Option<f64>,
    /// The bounds of every mesh and criterion.
    pub constraints: Vec<Constraint>,
}

/// The bounds one mesh and criterion put on P at one speed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Constraint {
    /// Mesh index.
    pub mesh: usize,
    /// Criterion.
    pub criterion: Criterion,
    /// max over s > 0 of −F⁰/s (absent: s ≤ 0 throughout).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lo: Option<f64>,
    /// min over s < 0 of −F⁰/s (absent: s ≥ 0 throughout).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub hi: Option<f64>,
    /// A time where s = 0 with F⁰ ≤ 0: this mesh opens there for every pre-load.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub opens_for_every_preload_at: Option<f64>,
}

impl SpeedPreload {
    /// Whether no pre-load works here.
    pub fn is_empty(&self) -> bool {
        matches!(self.feasibility, Feasibility::Empty { .. })
    }
    /// Whether pre-load `p` keeps every mesh closed.
    pub fn feasible(&self, p: f64) -> bool {
        match &self.feasibility {
            Feasibility::Empty { .. } => false,
            Feasibility::Interval { lo, hi } => {
                p >= 0.0
                    && lo.as_ref().is_none_or(|b| p >= b.value)
                    && hi.as_ref().is_none_or(|b| p <= b.value)
            }
        }
    }
}

/// Options of the pre-load sizing.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PreloadOptions {
    /// Options of the periodic solve.
    pub forced: ForcedOptions,
    /// Relative tolerance of band edges in speed (default 1e-12).
    pub edge_tolerance: f64,
    /// How many of the highest local maxima of the grid are refined by golden section
    /// (default 4).
    pub refine_maxima: usize,
}

impl Default for PreloadOptions {
    fn default() -> Self {
        PreloadOptions {
            forced: ForcedOptions::default(),
            edge_tolerance: EDGE_TOLERANCE,
            refine_maxima: 4,
        }
    }
}

/// The superposition parts at one speed: case 0 = loads + STE at P = 0, case 1 = the unit
/// pre-load pattern alone.
pub fn superposition(
    train: &GearTrain,
    rpm: f64,
    opts: &ForcedOptions,
) -> Result<PeriodicOrbit, ForcedError> {
    let pattern = train
        .preload
        .as_ref()
        .ok_or_else(|| ForcedError::Unsupported("the case has no pre-load pattern".into()))?
        .pattern
        .clone();
    let cases = [
        LoadCase {
            torque: train.constant_torque(0.0),
            kinematic: true,
        },
        LoadCase {
            torque: pattern,
            kinematic: false,
        },
    ];
    PeriodicOrbit::solve(
        train,
        rpm,
        &vec![ContactState::Contact; train.meshes.len()],
        &cases,
        opts,
    )
}

/// Bounds of the ratio −a/b over the period: (lo over b > 0, hi over b < 0, a time where
/// b = 0 with a ≤ 0).
#[derive(Debug, Clone, Copy, Default)]
struct RatioBounds {
    lo: Option<(f64, f64)>,
    hi: Option<(f64, f64)>,
    never: Option<f64>,
}

fn ratio_bounds(a: &Signal, b: &Signal) -> RatioBounds {
    let mut out = RatioBounds::default();
    let take = |out: &mut RatioBounds, t: f64, av: f64, bv: f64| {
        if bv > 0.0 {
            let r = -av / bv;
            if out.lo.is_none_or(|(v, _)| r > v) {
                out.lo = Some((r, t));
            }
        } else if bv < 0.0 {
            let r = -av / bv;
            if out.hi.is_none_or(|(v, _)| r < v) {
                out.hi = Some((r, t));
            }
        } else if av <= 0.0 && out.never.is_none() {
            out.never = Some(t);
        }
    };
    // Pass 1: every node (exact values; the cheap part). A node inside a piece ends one
    // subinterval and starts the next: evaluated once (the same call, the same bits).
    let subs = a.subintervals_pub();
    let mut ends = Vec::with_capacity(subs.len());
    let mut prev: Option<(usize, usize, [f64; 4], [f64; 4])> = None;
    for &(p, node, delta) in &subs {
        let (a0, b0) = match prev {
            Some((pp, pn, pa, pb)) if pp == p && pn == node => (pa, pb),
            _ => (a.eval(p, node, 0.0), b.eval(p, node, 0.0)),
        };
        let (a1, b1) = (a.eval(p, node + 1, 0.0), b.eval(p, node + 1, 0.0));
        prev = Some((p, node + 1, a1, b1));
        take(&mut out, a.time(p, node, 0.0), a0[0], b0[0]);
        take(&mut out, a.time(p, node, delta), a1[0], b1[0]);
        ends.push((a0, b0, a1, b1));
    }
    // Pass 2: interior extrema of R, where they can beat the bounds found.
    for (&(p, node, delta), (a0, b0, a1, b1)) in subs.iter().zip(ends) {
        let (la, lb) = (a.local(p, node), b.local(p, node));
        let fa = |s: f64| la.eval(s);
        let fb = |s: f64| lb.eval(s);
        // Zeros of b: a sign change, or a dip of |b| that may reach zero (|b| falling at
        // the left end, rising at the right, and within one subinterval of slope of zero).
        let mut cuts = Cuts::default();
        cuts.push(0.0);
        let dip = b0[0] * b0[1] < 0.0
            && b1[0] * b1[1] > 0.0
            && b0[0].abs().min(b1[0].abs()) <= delta * b0[1].abs().max(b1[1].abs());
        if b0[0] * b1[0] < 0.0 || dip {
            for s in critical_points(&fb, 0, delta, &b0, &b1, 0.0) {
                if s > 0.0 && s < delta {
                    let av = fa(s)[0];
                    if av <= 0.0 && out.never.is_none() {
                        out.never = Some(a.time(p, node, s));
                    }
                    cuts.push(s);
                }
            }
        }
        if cuts.n == 1 && b0[0] * b1[0] > 0.0 {
            // b keeps its sign: R = −a/b is smooth here. R' = −N/b², N = a' b − a b'. An
            // interior extremum exceeds the ends by less than δ (|R'(0)| + |R'(δ)|) (twice
            // the bound of a quadratic bump), so a subinterval that cannot beat the bound
            // already found is skipped.
            let r0 = -a0[0] / b0[0];
            let r1 = -a1[0] / b1[0];
            let d0 = (a0[1] * b0[0] - a0[0] * b0[1]) / (b0[0] * b0[0]);
            let d1 = (a1[1] * b1[0] - a1[0] * b1[1]) / (b1[0] * b1[0]);
            let (hmin, hmax) = hermite_range(r0, d0, r1, d1, delta);
            // Slack over the cubic Hermite interpolant: its error is ≤ δ⁴ max|R⁗| / 384, far
            // below a tenth of the slope change over a subinterval of ≤ 1 rad of the fastest
            // frequency.
            let slack = 0.1 * delta * (d0.abs() + d1.abs()) + 1e-12 * (r0.abs() + r1.abs());
            let hopeless = if b0[0] > 0.0 {
                out.lo.is_some_and(|(v, _)| hmax + slack < v)
            } else {
                out.hi.is_some_and(|(v, _)| hmin - slack > v)
            };
            if hopeless {
                continue;
            }
        }
        cuts.push(delta);
        let cuts = &mut cuts.v[..cuts.n];
        cuts.sort_by(f64::total_cmp);
        for w in cuts.windows(2) {
            let (l, r) = (w[0], w[1]);
            if r <= l {
                continue;
            }
            // [−, N, N', N''] with N = a' b − a b'.
            let n = |s: f64| {
                let (x, y) = (fa(l + s), fb(l + s));
                [
                    0.0,
                    x[1] * y[0] - x[0] * y[1],
                    x[2] * y[0] - x[0] * y[2],
                    x[3] * y[0] + x[2] * y[1] - x[1] * y[2] - x[0] * y[3],
                ]
            };
            let (n0, n1) = (n(0.0), n(r - l));
            // R' = −N/b²: a maximum of R (wanted on b > 0, for P_lo) where N rises through
            // zero, a minimum (wanted on b < 0, for P_hi) where N falls.
            let bsign = fb(0.5 * (l + r))[0].signum();
            for s in critical_points(&n, 1, r - l, &n0, &n1, bsign) {
                let (x, y) = (fa(l + s), fb(l + s));
                take(&mut out, a.time(p, node, l + s), x[0], y[0]);
            }
        }
    }
    out
}

/// The cut points of one subinterval: 0, the zeros of b inside (at most three), δ.
#[derive(Default)]
struct Cuts {
    v: [f64; 5],
    n: usize,
}

impl Cuts {
    fn push(&mut self, x: f64) {
        self.v[self.n] = x;
        self.n += 1;
    }
}

/// Range of the cubic Hermite interpolant of (y₀, y₀') at 0 and (y₁, y₁') at δ on [0, δ].
fn hermite_range(y0: f64, d0: f64, y1: f64, d1: f64, delta: f64) -> (f64, f64) {
    // p(x) = y0 + d0 x + c2 x² + c3 x³
    let c2 = (3.0 * (y1 - y0) / delta - 2.0 * d0 - d1) / delta;
    let c3 = (d0 + d1 - 2.0 * (y1 - y0) / delta) / (delta * delta);
    let p = |x: f64| y0 + x * (d0 + x * (c2 + x * c3));
    let (mut lo, mut hi) = (y0.min(y1), y0.max(y1));
    // p'(x) = d0 + 2 c2 x + 3 c3 x²
    let (qa, qb, qc) = (3.0 * c3, 2.0 * c2, d0);
    let mut roots = [f64::NAN; 2];
    if qa.abs() <= 1e-300 {
        if qb != 0.0 {
            roots[0] = -qc / qb;
        }
    } else {
        let disc = qb * qb - 4.0 * qa * qc;
        if disc >= 0.0 {
            let sq = disc.sqrt();
            roots = [(-qb - sq) / (2.0 * qa), (-qb + sq) / (2.0 * qa)];
        }
    }
    for x in roots {
        if x > 0.0 && x < delta {
            let v = p(x);
            lo = lo.min(v);
            hi = hi.max(v);
        }
    }
    (lo, hi)
}

/// The feasible pre-load interval at one speed (every mesh closed).
pub fn preload_at(
    train: &GearTrain,
    rpm: f64,
    opts: &ForcedOptions,
) -> Result<SpeedPreload, ForcedError> {
    let orbit = superposition(train, rpm, opts)?;
    Ok(feasibility_of(train, &orbit))
}

/// The feasible interval from the superposition parts of `orbit` (see [`superposition`]).
pub fn feasibility_of(train: &GearTrain, orbit: &PeriodicOrbit) -> SpeedPreload {
    let mut lo: Option<Bound> = None;
    let mut hi: Option<Bound> = None;
    let mut never: Option<Bound> = None;
    let mut constraints = Vec::with_capacity(2 * train.meshes.len());
    for (m, mesh) in train.meshes.iter().enumerate() {
        for crit in [Criterion::Force, Criterion::Deflection] {
            let q = match crit {
                Criterion::Force => Quantity::MeshForce(m),
                Criterion::Deflection => Quantity::MeshDeflection(m),
            };
            let a = orbit.signal(q, &[1.0, 0.0]);
            let b = orbit.signal(q, &[0.0, 1.0]);
            let r = ratio_bounds(&a, &b);
            constraints.push(Constraint {
                mesh: m,
                criterion: crit,
                lo: r.lo.map(|x| x.0),
                hi: r.hi.map(|x| x.0),
                opens_for_every_preload_at: r.never,
            });
            let bound = |(value, t): (f64, f64)| Bound {
                value,
                mesh: m,
                mesh_name: mesh.name.clone(),
                criterion: crit,
                t,
            };
            if let Some(l) = r.lo
                && lo.as_ref().is_none_or(|b| l.0 > b.value)
            {
                lo = Some(bound(l));
            }
            if let Some(h) = r.hi
                && hi.as_ref().is_none_or(|b| h.0 < b.value)
            {
                hi = Some(bound(h));
            }
            if let (Some(t), None) = (r.never, &never) {
                never = Some(bound((f64::NAN, t)));
            }
        }
    }
    let rpm = orbit.rpm;
    if let Some(nv) = never {
        let (x, y) = (nv.criterion.symbol(), nv.criterion.unit_symbol());
        let reason = format!(
            "mesh {} opens at t = {:.6e} s for every pre-load: {y}_{} changes sign there while {x}_{}⁰ < 0",
            nv.mesh_name, nv.t, nv.mesh_name, nv.mesh_name
        );
        return SpeedPreload {
            rpm,
            feasibility: Feasibility::Empty {
                reason,
                lo: None,
                hi: None,
            },
            required: None,
            constraints,
        };
    }
    let lo_eff = lo.as_ref().map_or(0.0, |b| b.value.max(0.0));
    if let Some(h) = &hi
        && h.value < lo_eff
    {
        let reason = match &lo {
            Some(l) if l.value >= 0.0 => format!(
                "P_lo > P_hi: closing mesh {} ({}, t = {:.6e} s) needs P ≥ {:.6e}, but P > {:.6e} opens mesh {} ({}, t = {:.6e} s)",
                l.mesh_name,
                l.criterion.symbol(),
                l.t,
                l.value,
                h.value,
                h.mesh_name,
                h.criterion.symbol(),
                h.t
            ),
            _ => format!(
                "P_hi < 0: any pre-load above {:.6e} opens mesh {} ({}, t = {:.6e} s)",
                h.value,
                h.mesh_name,
                h.criterion.symbol(),
                h.t
            ),
        };
        return SpeedPreload {
            rpm,
            feasibility: Feasibility::Empty { reason, lo, hi },
            required: None,
            constraints,
        };
    }
    SpeedPreload {
        rpm,
        feasibility: Feasibility::Interval { lo, hi },
        required: Some(lo_eff),
        constraints,
    }
}

/// A band of speeds where no pre-load works.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EmptyBand {
    /// Lower edge (rpm): refined by bisection unless it is the sweep's first speed.
    pub from_rpm: f64,
    /// Upper edge (rpm).
    pub to_rpm: f64,
    /// Whether the lower edge was refined (false: the band starts at the sweep's start).
    pub from_refined: bool,
    /// Whether the upper edge was refined.
    pub to_refined: bool,
    /// The reason at the first grid speed inside the band.
    pub reason: String,
}

/// The largest required pre-load over the speeds outside the empty bands.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LargestRequired {
    /// Pre-load (N m).
    pub required: f64,
    /// Speed where it is needed (rpm).
    pub rpm: f64,
    /// Where it binds.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub binding: Option<Bound>,
    /// At a band edge (the required pre-load just outside an empty band).
    pub at_band_edge: bool,
}

/// The pre-load over a speed range.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PreloadSweep {
    /// Every grid speed.
    pub points: Vec<SpeedPreload>,
    /// Empty bands, ascending.
    pub bands: Vec<EmptyBand>,
    /// The largest required pre-load outside the bands (absent when every speed is empty).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub largest: Option<LargestRequired>,
}

fn check_rpms(rpms: &[f64]) -> Result<(), ForcedError> {
    if rpms.is_empty()
        || rpms.iter().any(|r| !(r.is_finite() && *r > 0.0))
        || rpms.windows(2).any(|w| w[1] <= w[0])
    {
        return Err(ForcedError::Invalid {
            field: "rpm grid".into(),
            value: format!("{} speeds", rpms.len()),
            allowed: "at least one speed, finite, > 0, strictly ascending".into(),
        });
    }
    Ok(())
}

/// The pre-load over the speeds `rpms` (ascending), parallel over speeds (output independent
/// of the thread count: results are collected in order, then refined sequentially).
pub fn preload_sweep(
    train: &GearTrain,
    rpms: &[f64],
    opts: &PreloadOptions,
) -> Result<PreloadSweep, ForcedError> {
    check_rpms(rpms)?;
    let points: Vec<SpeedPreload> = rpms
        .par_iter()
        .map(|&r| preload_at(train, r, &opts.forced))
        .collect::<Result<_, _>>()?;
    refine_sweep(train, points, opts)
}

/// Bands and the largest required pre-load from the grid results (sequential).
fn refine_sweep(
    train: &GearTrain,
    points: Vec<SpeedPreload>,
    opts: &PreloadOptions,
) -> Result<PreloadSweep, ForcedError> {
    let n = points.len();
    let eval = |r: f64| preload_at(train, r, &opts.forced);
    // Bisection between a feasible speed and an empty one: (edge, the feasible result there).
    let bisect = |mut ok: f64, mut bad: f64| -> Result<(f64, SpeedPreload), ForcedError> {
        let mut ok_res = eval(ok)?;
        for _ in 0..BISECT_MAX {
            if (bad - ok).abs() <= opts.edge_tolerance * ok.abs().max(bad.abs()) {
                break;
            }
            let mid = 0.5 * (ok + bad);
            let r = eval(mid)?;
            if r.is_empty() {
                bad = mid;
            } else {
                ok = mid;
                ok_res = r;
            }
        }
        Ok((0.5 * (ok + bad), ok_res))
    };
    let mut bands = Vec::new();
    let mut edge_candidates: Vec<SpeedPreload> = Vec::new();
    let mut i = 0;
    while i < n {
        if !points[i].is_empty() {
            i += 1;
            continue;
        }
        let start = i;
        while i < n && points[i].is_empty() {
            i += 1;
        }
        let end = i - 1;
        let reason = match &points[start].feasibility {
            Feasibility::Empty { reason, .. } => reason.clone(),
            Feasibility::Interval { .. } => String::new(),
        };
        let (from_rpm, from_refined) = if start > 0 {
            let (e, res) = bisect(points[start - 1].rpm, points[start].rpm)?;
            edge_candidates.push(res);
            (e, true)
        } else {
            (points[start].rpm, false)
        };
        let (to_rpm, to_refined) = if end + 1 < n {
            let (e, res) = bisect(points[end + 1].rpm, points[end].rpm)?;
            edge_candidates.push(res);
            (e, true)
        } else {
            (points[end].rpm, false)
        };
        bands.push(EmptyBand {
            from_rpm,
            to_rpm,
            from_refined,
            to_refined,
            reason,
        });
    }
    // Largest required outside the bands.
    let req = |p: &SpeedPreload| p.required.unwrap_or(f64::NEG_INFINITY);
    let mut maxima: Vec<usize> = (0..n)
        .filter(|&k| {
            let v = req(&points[k]);
            v > 0.0
                && (k == 0 || req(&points[k - 1]) <= v)
                && (k + 1 == n || req(&points[k + 1]) <= v)
        })
        .collect();
    maxima.sort_by(|&x, &y| req(&points[y]).total_cmp(&req(&points[x])));
    maxima.truncate(opts.refine_maxima);
    let mut best: Option<(SpeedPreload, bool)> = None;
    let mut consider = |p: SpeedPreload, edge: bool| {
        if p.required.is_some() && best.as_ref().is_none_or(|(b, _)| req(&p) > req(b)) {
            best = Some((p, edge));
        }
    };
    for p in &points {
        consider(p.clone(), false);
    }
    for p in edge_candidates {
        consider(p, true);
    }
    for k in maxima {
        if k == 0 || k + 1 == n {
            continue;
        }
        let (a, b) = (points[k - 1].rpm, points[k + 1].rpm);
        consider(golden_max(&eval, a, b)?, false);
    }
    let largest = best.map(|(p, edge)| {
        let binding = match &p.feasibility {
            Feasibility::Interval { lo, .. } => lo.clone(),
            Feasibility::Empty { .. } => None,
        };
        LargestRequired {
            required: p.required.unwrap_or(0.0),
            rpm: p.rpm,
            binding,
            at_band_edge: edge,
        }
    });
    Ok(PreloadSweep {
        points,
        bands,
        largest,
    })
}

/// Golden-section maximum of the required pre-load on [a, b] (an empty speed counts as −∞).
fn golden_max(
    eval: &dyn Fn(f64) -> Result<SpeedPreload, ForcedError>,
    mut a: f64,
    mut b: f64,
) -> Result<SpeedPreload, ForcedError> {
    let g = 0.5 * (5f64.sqrt() - 1.0);
    let val = |p: &SpeedPreload| p.required.unwrap_or(f64::NEG_INFINITY);
    let mut x1 = b - g * (b - a);
    let mut x2 = a + g * (b - a);
    let mut p1 = eval(x1)?;
    let mut p2 = eval(x2)?;
    for _ in 0..GOLDEN_ITERS {
        // Stop on a bracket of 1e-10 relative, or of 1e-6 where the two values agree to
        // 1e-13 (a smooth maximum: the value error is quadratic in the bracket).
        let (v1, v2) = (val(&p1), val(&p2));
        if b - a <= 1e-10 * b || (b - a <= 1e-6 * b && (v1 - v2).abs() <= 1e-13 * v1.abs()) {
            break;
        }
        if val(&p1) < val(&p2) {
            a = x1;
            x1 = x2;
            p1 = p2;
            x2 = a + g * (b - a);
            p2 = eval(x2)?;
        } else {
            b = x2;
            x2 = x1;
            p2 = p1;
            x1 = b - g * (b - a);
            p1 = eval(x1)?;
        }
    }
    Ok(if val(&p1) >= val(&p2) { p1 } else { p2 })
}

/// The mesh-phase axis of a pre-load map.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "kind")]
pub enum PhaseAxis {
    /// The phase γ of one mesh.
    Phase {
        /// Mesh index.
        mesh: usize,
        /// Values of γ (mesh cycles).
        gammas: Vec<f64>,
    },
    /// The placement angle of one pinion about its gear: γ = frac(Z_g θ/360° + offset), the
    /// offset (the flank part) taken from the case's phase at its placement angle.
    Placement {
        /// Mesh index.
        mesh: usize,
        /// The case's placement angle of this pinion (degrees).
        reference_deg: f64,
        /// Placement angles (degrees).
        angles_deg: Vec<f64>,
    },
}

/// The best placement over the speed range.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BestPlacement {
    /// Index on the phase axis.
    pub index: usize,
    /// γ.
    pub gamma: f64,
    /// Placement angle (degrees), on a placement axis.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub angle_deg: Option<f64>,
    /// What it needs: the largest required pre-load over the range.
    pub largest: LargestRequired,
    /// Whether it has empty bands (only when every phase has them).
    pub has_empty_band: bool,
}

/// The (speed, mesh phase) map of the required pre-load.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PreloadMap {
    /// Speeds (rpm).
    pub rpms: Vec<f64>,
    /// Mesh index varied.
    pub mesh: usize,
    /// γ of every column.
    pub gammas: Vec<f64>,
    /// Placement angles (degrees) on a placement axis.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub angles_deg: Option<Vec<f64>>,
    /// One sweep per phase.
    pub sweeps: Vec<PreloadSweep>,
    /// The phase that needs the least pre-load over the range (phases without empty bands
    /// first).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub best: Option<BestPlacement>,
}

/// The (speed × mesh phase) map: the sweep at every phase, its bands and largest required,
/// and the best placement. Parallel over every (phase, speed) point, then over phases for
/// the refinements; the output does not depend on the thread count.
pub fn preload_map(
    train: &GearTrain,
    rpms: &[f64],
    axis: &PhaseAxis,
    opts: &PreloadOptions,
) -> Result<PreloadMap, ForcedError> {
    check_rpms(rpms)?;
    let (mesh, gammas, angles) = match axis {
        PhaseAxis::Phase { mesh, gammas } => (*mesh, gammas.clone(), None),
        PhaseAxis::Placement {
            mesh,
            reference_deg,
            angles_deg,
        } => {
            let m = train
                .meshes
                .get(*mesh)
                .ok_or_else(|| ForcedError::Invalid {
                    field: "mesh".into(),
                    value: format!("{mesh}"),
                    allowed: format!("a mesh index < {}", train.meshes.len()),
                })?;
            let zg = m.gear_teeth as f64;
            let offset = (m.phase - zg * reference_deg / 360.0).rem_euclid(1.0);
            let g = angles_deg
                .iter()
                .map(|a| (zg * a / 360.0 + offset).rem_euclid(1.0))
                .collect();
            (*mesh, g, Some(angles_deg.clone()))
        }
    };
    if mesh >= train.meshes.len() {
        return Err(ForcedError::Invalid {
            field: "mesh".into(),
            value: format!("{mesh}"),
            allowed: format!("a mesh index < {}", train.meshes.len()),
        });
    }
    if gammas.is_empty() || gammas.iter().any(|g| !g.is_finite()) {
        return Err(ForcedError::Invalid {
            field: "mesh phases".into(),
            value: format!("{} values", gammas.len()),
            allowed: "at least one finite value".into(),
        });
    }
    let trains: Vec<GearTrain> = gammas
        .iter()
        .map(|g| train.with_mesh_phase(mesh, g.rem_euclid(1.0)))
        .collect();
    let nr = rpms.len();
    let flat: Vec<SpeedPreload> = (0..trains.len() * nr)
        .into_par_iter()
        .map(|k| preload_at(&trains[k / nr], rpms[k % nr], &opts.forced))
        .collect::<Result<_, _>>()?;
    let mut columns: Vec<Vec<SpeedPreload>> = Vec::with_capacity(trains.len());
    let mut it = flat.into_iter();
    for _ in 0..trains.len() {
        columns.push(it.by_ref().take(nr).collect());
    }
    let sweeps: Vec<PreloadSweep> = trains
        .par_iter()
        .zip(columns.into_par_iter())
        .map(|(t, pts)| refine_sweep(t, pts, opts))
        .collect::<Result<_, _>>()?;
    let mut best: Option<BestPlacement> = None;
    for (i, s) in sweeps.iter().enumerate() {
        let Some(l) = &s.largest else { continue };
        let banded = !s.bands.is_empty();
        let better = match &best {
            None => true,
            Some(b) => {
                (!banded && b.has_empty_band)
                    || (banded == b.has_empty_band && l.required < b.largest.required)
            }
        };
        if better {
            best = Some(BestPlacement {
                index: i,
                gamma: gammas[i].rem_euclid(1.0),
                angle_deg: angles.as_ref().map(|a| a[i]),
                largest: l.clone(),
                has_empty_band: banded,
            });
        }
    }
    Ok(PreloadMap {
        rpms: rpms.to_vec(),
        mesh,
        gammas,
        angles_deg: angles,
        sweeps,
        best,
    })
}
