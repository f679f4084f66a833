//! Tongue boundaries traced as curves: zeros of the smooth boundary functions
//! g₊ = tr Φ − (1 + det Φ) (μ = +1) and g₋ = tr Φ + (1 + det Φ) (μ = −1), not of ρ − 1,
//! which has a kink where the multipliers collide (docs/theory.md §2).
//!
//! Tongue n grows from Ω = 2/n at κ = 0. With h_n = (1 + det Φ) + s_n tr Φ, s_n = +1 for
//! odd n (h = g₋, flip, μ = −1) and s_n = −1 for even n (h = −g₊, divergence, μ = +1), the
//! tongue is the set h_n < 0 in the valley of h_n that starts at the undamped origin
//! Ω₀ = 2 ω_d/n (κ = 0, where h_n = |1 ∓ e^{(−ζ+iω_d)T}|² has a minimum between its
//! maxima at the other-type centres Ω₀ n/(n ± 1)). At large variation the tongues are
//! displaced (spur_19_87, ε_α = 1.6: 12–17 % below 2/n near the top of the axis, out of
//! any fixed window around 2/n), so each tongue is followed from its origin, not searched
//! in a window:
//!
//! - Ridge: the local minimum Ω_r(y) of h_n in Ω, continued in y from the origin (Ω × κ:
//!   κ from 0 to the top of the map at the map's ζ; Ω × ζ: first the stiffness variation
//!   from 0 to the case's at ζ = ζ_min, then ζ upward). Each step predicts Ω_r linearly,
//!   minimises h_n by Brent's `localmin` in the bracket Ω_r ± 0.45 Ω_r/n (the valley, not
//!   its neighbours'), and halves the step while the minimum strays from the prediction or
//!   lands near the bracket's ends. m(y) = h_n(Ω_r(y), y) is negative exactly where the
//!   tongue is open.
//! - Tip: the first sign change of m along the ridge (Ω × κ: where the tongue opens; Ω × ζ:
//!   where it closes), solved by Brent's `zero` in y on m(y) with the inner minimisation to
//!   1e-10 in Ω, to the trace tolerance; the tip is (Ω_r(y*), y*), the lowest point of the
//!   tongue's boundary, where its two edges of the same type meet. A tongue the grid cannot
//!   resolve is found all the same: nothing here depends on the grid.
//! - Edges: for y_k = y* + (y_open − y*)(k/K)², k = 1..K, solve h_n(Ω, y_k) = 0 for Ω on
//!   each side of an interior point (the middle of the previous edges, else the ridge), by
//!   stepping out from the linear prediction of the previous two roots, then Brent's
//!   `zero` to the trace tolerance in Ω. Near the tip Ω − Ω* ∝ sqrt(y − y*), so the
//!   quadratic spacing in y gives points evenly spaced along the curve. Levels where the
//!   tongue is pinched shut (m ≥ 0 above the tip) or merges with a neighbour are skipped.

use crate::error::MapError;
use crate::floquet::{self, FloquetOptions};
use crate::roots::{brent_min, brent_root};
use crate::rotation;
use crate::spec::{MapSpec, Plane, set_y, y_of};
use serde::ser::SerializeStruct;
use serde::{Serialize, Serializer};
use strutt_model::Params;

/// Window of tongue 1 (Ω from the centre of tongue 2 to where T = π/2).
const WINDOW_ORDER_ONE: (f64, f64) = (1.0, 4.0);
/// |h| below this many Floquet tolerances is treated as zero (the tongue is not resolved).
const NOISE_FACTOR: f64 = 100.0;
/// x tolerance of the inner minimisations (plus √ε relative, Brent's floor).
const MIN_XTOL: f64 = 1e-10;
/// Relative x tolerance of the minimisations while following a ridge (only the sign of the
/// minimum matters there; the tip is refined to [`MIN_XTOL`]).
const RIDGE_XTOL: f64 = 1e-6;
/// Relative size of the first bracketing probe (fraction of Ω_r/n).
const FIRST_PROBE: f64 = 1e-4;
/// Half-width of the bracket in which the ridge of tongue n is followed, as a fraction of
/// Ω_r/n: about half the distance from the ridge Ω_r to the centres of the neighbouring
/// tongues of the other type, Ω_r n/(n ± 1), where h_n has its maxima.
const RIDGE_HALF: f64 = 0.45;
/// First, largest and smallest ridge step, as fractions of the followed y range (the step
/// grows only while the ridge is predictable and m changes by less than
/// [`RIDGE_M_GROW`] of its distance from 0, and shrinks when it changes by more than
/// [`RIDGE_M_SHRINK`], so a sign change of m is approached in small steps).
const RIDGE_FIRST_STEP: f64 = 1.0 / 32.0;
const RIDGE_MAX_STEP: f64 = 1.0 / 8.0;
const RIDGE_MIN_STEP: f64 = 1e-6;
/// Largest deviation of the followed ridge from its (quadratic) prediction over one step, as a
/// fraction of Ω_r/n, before the step is halved.
const RIDGE_MAX_SHIFT: f64 = 0.1;
const RIDGE_M_GROW: f64 = 0.1;
const RIDGE_M_SHRINK: f64 = 0.5;
/// Probe spacing of the parabolic ridge step, as a fraction of Ω_r/n.
const RIDGE_PROBE: f64 = 0.02;
/// A minimum closer than this fraction of the bracket to its ends is not interior.
const RIDGE_EDGE: f64 = 0.05;
/// The ridge step's noise floor in units of the tracer's noise level (see `follow_ridge`).
const RIDGE_STEP_NOISE: f64 = 10.0;

/// How a tongue loses stability.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum TongueKind {
    /// A multiplier through μ = −1 (period-2T response): odd n.
    Flip,
    /// A multiplier through μ = +1 (period-T response): even n.
    Divergence,
}

impl TongueKind {
    /// The type of tongue n.
    pub fn of_order(n: u32) -> Self {
        if n % 2 == 1 {
            TongueKind::Flip
        } else {
            TongueKind::Divergence
        }
    }
    /// The multiplier at the boundary, −1 or +1.
    pub fn multiplier(self) -> f64 {
        match self {
            TongueKind::Flip => -1.0,
            TongueKind::Divergence => 1.0,
        }
    }
}

/// Which edge of a tongue.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Edge {
    /// The lower-Ω edge.
    Left,
    /// The higher-Ω edge.
    Right,
}

/// One traced edge of a tongue.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Boundary {
    /// Tongue order n (Ω ≈ 2/n).
    pub order: u32,
    /// Boundary type.
    pub kind: TongueKind,
    /// Which edge.
    pub edge: Edge,
    /// The tip (Ω*, y*) where both edges meet, if it lies inside the map (absent from the
    /// JSON otherwise).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tip: Option<[f64; 2]>,
    /// Points [Ω, y], ordered from the tip outwards; each solves h_n(Ω, y) = 0 in Ω at
    /// fixed y to the trace tolerance. Only points inside the map's Ω range are kept.
    pub points: Vec<[f64; 2]>,
}

/// Where a tongue opens (Ω × κ: the least κ of its boundary; Ω × ζ: the largest ζ).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Critical {
    /// Tongue order n.
    pub order: u32,
    /// Boundary type.
    pub kind: TongueKind,
    /// Ω of the tip (argmin, to ≈ √ε relative: the boundary is flat there).
    pub omega: f64,
    /// Critical κ or ζ, to the trace tolerance.
    pub y: f64,
    /// The plane (names `y` in JSON).
    pub plane: Plane,
    /// Whether the tip lies inside the map's y range.
    pub inside_map: bool,
}

impl Serialize for Critical {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut st = s.serialize_struct("Critical", 5)?;
        st.serialize_field("order", &self.order)?;
        st.serialize_field("kind", &self.kind)?;
        st.serialize_field(self.plane.y_key(), &self.y)?;
        st.serialize_field("omega", &self.omega)?;
        st.serialize_field("inside_map", &self.inside_map)?;
        st.end()
    }
}

/// All traced tongues of a map.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Tongues {
    /// Traced edges, by order then edge.
    pub boundaries: Vec<Boundary>,
    /// Critical points of the tongues that open within the searched range.
    pub critical: Vec<Critical>,
    /// Orders examined that do not open inside the map.
    pub closed: Vec<u32>,
    /// Floquet evaluations spent.
    pub evaluations: usize,
}

/// Evaluates h_n(Ω, y) with one reusable parameter set.
struct Eval<'a> {
    p: Params,
    base: Params,
    plane: Plane,
    opts: &'a FloquetOptions,
    evals: usize,
    /// Zone labels computed ([`Eval::order_at`]).
    labels: usize,
}

/// The boundary function of tongue n at (Ω, y) of a map's plane:
/// h_n = (1 + det Φ) + s_n tr Φ (= g₋ for odd n, −g₊ for even n), negative inside tongue n.
/// `base` is [`MapSpec::stability_base`] of the map, `p` a workspace clone of it. The one
/// implementation shared by the tracer and the margin check (`strutt-report`).
#[inline]
pub fn boundary_value(
    p: &mut Params,
    base: &Params,
    plane: Plane,
    n: u32,
    omega: f64,
    y: f64,
    opts: &FloquetOptions,
) -> f64 {
    p.omega = omega;
    set_y(p, base, plane, y);
    let (tr, det) = floquet::trace_det(p, opts);
    let (gp, gm) = floquet::boundary_functions(tr, det);
    if n % 2 == 1 { gm } else { -gp }
}

impl Eval<'_> {
    /// h_n = (1 + det Φ) + s_n tr Φ (= g₋ for odd n, −g₊ for even n); unstable iff < 0.
    fn h(&mut self, n: u32, omega: f64, y: f64) -> f64 {
        self.evals += 1;
        boundary_value(&mut self.p, &self.base, self.plane, n, omega, y, self.opts)
    }

    /// The order of the zone that holds (Ω, y): [`rotation::zone_order`], the oscillation
    /// count, which does not depend on how the point was reached.
    fn order_at(&mut self, omega: f64, y: f64) -> Option<u32> {
        self.labels += 1;
        self.p.omega = omega;
        set_y(&mut self.p, &self.base, self.plane, y);
        rotation::zone_order(&self.p)
    }

    /// The local minimum of h_n(·, y) in the ridge bracket around `centre`: (argmin Ω, min).
    fn local_min(&mut self, n: u32, centre: f64, y: f64, xtol: f64) -> (f64, f64) {
        let (a, b) = ridge_bracket(n, centre);
        let (x, fx, _) = brent_min(|om| self.h(n, om, y), a, b, xtol);
        (x, fx)
    }
}

/// The bracket [Ω_c − δ, Ω_c + δ], δ = [`RIDGE_HALF`] Ω_c / n, in which the ridge of tongue
/// n is sought around Ω_c: it holds the valley of h_n of tongue n and none of its
/// neighbours' (at κ = 0 the nearest maxima of h_n sit at Ω_c n/(n ± 1)).
fn ridge_bracket(n: u32, centre: f64) -> (f64, f64) {
    let d = RIDGE_HALF * centre / n as f64;
    (centre - d, centre + d)
}

/// Hard limits for stepping outward from the ridge Ω_r to an edge: just short of the
/// valleys of the nearest tongues of the same type, Ω_r n/(n ± 2) (tongue 1: 2 Ω_r, the
/// end of its window; tongue 2: 4 Ω_r). The first sign change found stepping out from
/// the ridge is this tongue's edge.
fn step_limits(n: u32, ridge: f64) -> (f64, f64) {
    let nf = n as f64;
    let hi = match n {
        1 => 2.0 * ridge,
        2 => 4.0 * ridge,
        _ => ridge * nf / (nf - 1.8),
    };
    (ridge * nf / (nf + 1.8), hi)
}

/// The window W_n = [2/(n+1), 2/(n−1)] around the undamped centre 2/n of tongue n (W_1 =
/// [1, 4]): between the centres of its neighbours of the other type. A reference for scans;
/// the tracer itself follows the tongue from Ω = 2/n and is not confined to it.
pub fn window(n: u32) -> (f64, f64) {
    if n == 1 {
        WINDOW_ORDER_ONE
    } else {
        (2.0 / (n as f64 + 1.0), 2.0 / (n as f64 - 1.0))
    }
}

/// Orders n ≤ `max_order` whose centre 2/n lies in [Ω_min, Ω_max].
pub fn orders_in(omega_min: f64, omega_max: f64, max_order: u32) -> Vec<u32> {
    (1..=max_order)
        .filter(|&n| {
            let c = 2.0 / n as f64;
            c >= omega_min && c <= omega_max
        })
        .collect()
}

/// Trace every tongue of `spec` (orders from [`orders_in`]).
pub fn trace_tongues(spec: &MapSpec) -> Result<Tongues, MapError> {
    spec.validate()?;
    let orders = orders_in(spec.x.min, spec.x.max, spec.options.trace.max_order);
    Ok(trace_orders(spec, &orders))
}

/// Trace the given tongue orders of `spec` (validated by the caller).
pub fn trace_orders(spec: &MapSpec, orders: &[u32]) -> Tongues {
    let base = spec.stability_base();
    let mut ev = Eval {
        p: base.clone(),
        base,
        plane: spec.kind,
        opts: &spec.options.floquet,
        evals: 0,
        labels: 0,
    };
    let mut out = Tongues::default();
    for &n in orders {
        trace_one(spec, &mut ev, n, &mut out);
    }
    out.evaluations += ev.evals;
    out
}

/// One point of a followed ridge: y, the argmin Ω_r of h_n(·, y) in the valley of tongue
/// n, and the minimum m(y) = h_n(Ω_r, y) (negative where the tongue is open).
#[derive(Debug, Clone, Copy)]
struct RidgePoint {
    y: f64,
    omega: f64,
    m: f64,
}

/// A ridge followed from y₀ to where it stopped.
struct Ridge {
    points: Vec<RidgePoint>,
}

impl Ridge {
    /// Ω_r at `y`, linear between the followed points (`None` outside the followed range).
    fn omega_at(&self, y: f64) -> Option<f64> {
        let p = &self.points;
        let (lo, hi) = (p[0].y.min(p[p.len() - 1].y), p[0].y.max(p[p.len() - 1].y));
        if y < lo || y > hi {
            return None;
        }
        if p.len() == 1 {
            return Some(p[0].omega);
        }
        let i = p
            .windows(2)
            .position(|w| (y - w[0].y) * (y - w[1].y) <= 0.0)
            .unwrap_or(p.len() - 2);
        let (a, b) = (p[i], p[i + 1]);
        Some(if b.y == a.y {
            a.omega
        } else {
            a.omega + (b.omega - a.omega) * (y - a.y) / (b.y - a.y)
        })
    }
}

/// Follow the ridge of tongue n — the local minimum of h_n in Ω — from Ω near `omega0` at
/// `y0` to `y1` (continuation in y: quadratic prediction from the last three points, a parabolic
/// step or Brent's `localmin` in the ridge bracket around the prediction; the step halves while the
/// minimum lands near the bracket's ends or strays from the prediction by more than
/// [`RIDGE_MAX_SHIFT`] Ω_r/n, and doubles when the ridge is smooth). Stops after the first
/// point for which `stop(m)` holds, or when the valley cannot be followed (the step falls
/// below [`RIDGE_MIN_STEP`] of the range: the valley merges with a neighbour's or fades
/// into the Floquet noise). With `guard`, a step is also rejected (and halved) when its
/// minimum lies in another tongue's zone ([`Eval::order_at`] ≠ n): near the top of a
/// rectangular mesh's axis the valleys of one parity move by several per cent in Ω per
/// percent of variation, and an unguarded step can land in the valley of tongue n ± 2.
#[allow(clippy::too_many_arguments)]
fn follow_ridge(
    ev: &mut Eval<'_>,
    n: u32,
    omega0: f64,
    y0: f64,
    y1: f64,
    noise: f64,
    guard: bool,
    stop: impl Fn(f64) -> bool,
) -> Ridge {
    let span = y1 - y0;
    let (x, m) = ev.local_min(n, omega0, y0, RIDGE_XTOL * omega0);
    let mut points = vec![RidgePoint { y: y0, omega: x, m }];
    if span.abs() == 0.0 || stop(m) {
        return Ridge { points };
    }
    let mut d = RIDGE_FIRST_STEP * span;
    loop {
        let last = points[points.len() - 1];
        if (last.y - y1) * span.signum() >= 0.0 {
            break;
        }
        let yn = if ((last.y + d) - y1) * span.signum() > 0.0 {
            y1
        } else {
            last.y + d
        };
        // Prediction: the Lagrange polynomial through the last (up to) three points.
        let pred = match points.len() {
            1 => last.omega,
            2 => {
                let p = points[0];
                last.omega + (last.omega - p.omega) * (yn - last.y) / (last.y - p.y)
            }
            k => {
                let (p0, p1, p2) = (points[k - 3], points[k - 2], last);
                let l0 = (yn - p1.y) * (yn - p2.y) / ((p0.y - p1.y) * (p0.y - p2.y));
                let l1 = (yn - p0.y) * (yn - p2.y) / ((p1.y - p0.y) * (p1.y - p2.y));
                let l2 = (yn - p0.y) * (yn - p1.y) / ((p2.y - p0.y) * (p2.y - p1.y));
                l0 * p0.omega + l1 * p1.omega + l2 * p2.omega
            }
        };
        let (a, b) = ridge_bracket(n, pred);
        let scale = pred / n as f64;
        // A parabola through h at pred and pred ± δ (δ = RIDGE_PROBE Ω/n) locates the
        // minimum in 4 evaluations when the valley is smooth there (vertex within 1.5 δ and
        // no lower than the probes); else Brent's `localmin` in the whole bracket.
        let (x, fx) = match parabolic_step(ev, n, pred, RIDGE_PROBE * scale, yn) {
            Some(v) => v,
            None => {
                let (x, fx, _) = brent_min(|om| ev.h(n, om, yn), a, b, RIDGE_XTOL * pred);
                (x, fx)
            }
        };
        let interior = (x - a).min(b - x) > RIDGE_EDGE * (b - a);
        let shift = (x - pred).abs() / scale;
        if !interior || shift > RIDGE_MAX_SHIFT || (guard && ev.order_at(x, yn) != Some(n)) {
            if d.abs() > RIDGE_MIN_STEP * span.abs() {
                d *= 0.5;
                continue;
            }
            break;
        }
        points.push(RidgePoint {
            y: yn,
            omega: x,
            m: fx,
        });
        if stop(fx) {
            break;
        }
        // Distance of m from 0, floored at the noise level (an undamped ridge runs along
        // h = 0 within the noise).
        // Step control sees m through a coarser noise floor than the opening decisions: h
        // near 0 jitters by a few × `noise` (measured 2.5e-8 at tolerance 1e-10 on an
        // undamped ridge), and that jitter is not curvature of m.
        let noise = RIDGE_STEP_NOISE * noise;
        let dm = (fx - last.m).abs();
        let dist = fx.abs().max(noise);
        // Both minima within the noise of 0 (an undamped ridge, or a closed valley floor at
        // the Floquet noise): their difference is noise, not curvature of m — it must
        // neither shrink the step nor stop it growing (else the step sits at its minimum
        // and the ridge costs ~1/RIDGE_MIN_STEP evaluations).
        let in_noise = fx.abs() <= noise && last.m.abs() <= noise;
        if shift < 0.25 * RIDGE_MAX_SHIFT && (dm < RIDGE_M_GROW * dist || in_noise) {
            d = (2.0 * d).abs().min(RIDGE_MAX_STEP * span.abs()) * span.signum();
        } else if !in_noise && dm > RIDGE_M_SHRINK * dist && d.abs() > RIDGE_MIN_STEP * span.abs() {
            d *= 0.5;
        }
    }
    Ridge { points }
}

/// The minimum of h_n(·, y) near `c` from a parabola through c − δ, c, c + δ and one more
/// evaluation at its vertex (`None` when the parabola is not convex, its vertex lies
/// farther than 1.5 δ from c, or the vertex is not the lowest of the four values).
fn parabolic_step(ev: &mut Eval<'_>, n: u32, c: f64, delta: f64, y: f64) -> Option<(f64, f64)> {
    let (f0, f1, f2) = (ev.h(n, c - delta, y), ev.h(n, c, y), ev.h(n, c + delta, y));
    let curv = f0 - 2.0 * f1 + f2;
    if curv.is_nan() || curv <= 0.0 {
        return None;
    }
    let t = 0.5 * (f0 - f2) / curv;
    if t.abs() > 1.5 {
        return None;
    }
    let x = c + t * delta;
    let fx = ev.h(n, x, y);
    (fx <= f0.min(f1).min(f2)).then_some((x, fx))
}

/// m(y) to [`MIN_XTOL`] in Ω: the local minimum of h_n around the ridge at y.
fn ridge_min(ev: &mut Eval<'_>, ridge: &Ridge, n: u32, y: f64) -> (f64, f64) {
    let c = ridge.omega_at(y).unwrap_or(ridge.points[0].omega);
    ev.local_min(n, c, y, MIN_XTOL)
}

/// Where m changes sign between the ridge points `a` and `b` (m(a) and m(b) of opposite
/// signs after refinement): Brent's `zero` in y on m(y) = min_Ω h_n near the ridge, to the
/// trace tolerance; returns (Ω*, y*). When the refined minima do not bracket a sign change
/// (the coarse minima were within the refinement's noise), the point whose refined m is
/// nearer zero is the tip.
fn tip_between(ev: &mut Eval<'_>, ridge: &Ridge, n: u32, a: f64, b: f64, tol: f64) -> (f64, f64) {
    let (_, ma) = ridge_min(ev, ridge, n, a);
    let (_, mb) = ridge_min(ev, ridge, n, b);
    let y = if ma * mb <= 0.0 {
        brent_root(|y| ridge_min(ev, ridge, n, y).1, a, b, ma, mb, tol).0
    } else if ma.abs() <= mb.abs() {
        a
    } else {
        b
    };
    let (om, _) = ridge_min(ev, ridge, n, y);
    (om, y)
}

/// The undamped centre of tongue n at damping ζ (κ = 0): Ω = 2 ω_d / n, ω_d = sqrt(1 − ζ²),
/// where h_n(·, κ = 0) = |1 ∓ e^{(−ζ + iω_d)T}|² has its minimum.
fn origin(n: u32, zeta: f64) -> Option<f64> {
    (zeta < 1.0).then(|| 2.0 * (1.0 - zeta * zeta).sqrt() / n as f64)
}

/// The tongue's tip (Ω*, y*) and its followed ridge, or `None` when it does not open in
/// the searched range. Ω × κ: the ridge is followed from the undamped origin (Ω = 2 ω_d/n,
/// κ = 0) upward to the top of the map; the tip is the first κ where m(κ) < 0. Ω × ζ: the
/// ridge is first followed in the stiffness variation at ζ = ζ_min from its origin to the
/// case's variation (so a displaced tongue at large variation is found where it is), then
/// upward in ζ until the tongue closes; the tip is where m(ζ) returns to 0 (`None` as tip
/// when it stays open up to ζ = 1 or as far as the ridge can be followed).
enum Opening {
    Closed,
    Open {
        tip: Option<(f64, f64)>,
        ridge: Ridge,
    },
}

/// The tip of an Ω × κ ridge: the first sign change of m along it, refined (`None`: closed).
fn kappa_tip(ev: &mut Eval<'_>, ridge: &Ridge, n: u32, noise: f64, tol: f64) -> Option<(f64, f64)> {
    let pts = &ridge.points;
    let k = pts.iter().position(|p| p.m < -noise)?;
    // The last ridge point before k where the tongue is clearly closed (m > noise).
    // (The coarse ridge minima are upper bounds; confirm with the refined minimum.)
    let mut j_end = k;
    let closed_at = loop {
        match pts[..j_end].iter().rposition(|p| p.m > noise) {
            Some(j) if ridge_min(ev, ridge, n, pts[j].y).1 <= noise => j_end = j,
            other => break other,
        }
    };
    Some(match closed_at {
        Some(j) => tip_between(ev, ridge, n, pts[j].y, pts[k].y, tol),
        // h = 0 along the ridge from κ = 0 up to where it turns negative: the undamped tongue
        // touches κ = 0 at its origin (its width ∝ κⁿ is below the Floquet noise there).
        None => (pts[0].omega, pts[0].y),
    })
}

fn opening(spec: &MapSpec, ev: &mut Eval<'_>, n: u32) -> Opening {
    let tol = spec.options.trace.tolerance;
    let noise = NOISE_FACTOR * spec.options.floquet.tolerance;
    let (dlo, dhi) = spec.y_domain();
    match spec.kind {
        Plane::OmegaKappa => {
            let Some(om0) = origin(n, spec.base.zeta) else {
                return Opening::Closed;
            };
            // The tip's zone must be tongue n's; else the ridge strayed into a neighbour's
            // valley and is followed again with every step checked.
            for guard in [false, true] {
                let ridge = follow_ridge(ev, n, om0, dlo, spec.y.max, noise, guard, |_| false);
                let Some(tip) = kappa_tip(ev, &ridge, n, noise, tol) else {
                    return Opening::Closed;
                };
                if ev.order_at(tip.0, tip.1) == Some(n) {
                    return Opening::Open {
                        tip: Some(tip),
                        ridge,
                    };
                }
            }
            Opening::Closed
        }
        Plane::OmegaZeta => {
            let y_open = spec.y.min;
            let Some(om0) = origin(n, y_open) else {
                return Opening::Closed;
            };
            // The stiffness variation of the case, reached at ζ = ζ_min along the κ axis.
            let mut kspec = spec.clone();
            kspec.kind = Plane::OmegaKappa;
            kspec.base.zeta = y_open;
            let kbase = kspec.stability_base();
            let y_case = y_of(&spec.base, Plane::OmegaKappa).unwrap_or(0.0);
            let mut kev = Eval {
                p: kbase.clone(),
                base: kbase,
                plane: Plane::OmegaKappa,
                opts: ev.opts,
                evals: 0,
                labels: 0,
            };
            for guard in [false, true] {
                let pre = follow_ridge(&mut kev, n, om0, 0.0, y_case, noise, guard, |_| false);
                let last = pre.points[pre.points.len() - 1];
                if (last.y - y_case).abs() > 1e-12 * y_case.max(1.0) {
                    // The valley is lost before the case's variation is reached.
                    break;
                }
                let ridge =
                    follow_ridge(ev, n, last.omega, y_open, dhi, noise, guard, |m| m > noise);
                let pts = &ridge.points;
                if pts[0].m >= -noise {
                    break;
                }
                let tip = match pts.iter().position(|p| p.m > noise) {
                    Some(k) => Some(tip_between(ev, &ridge, n, pts[k - 1].y, pts[k].y, tol)),
                    None => {
                        let l = pts[pts.len() - 1];
                        (l.m >= -noise).then_some((l.omega, l.y))
                    }
                };
                // The zone of the tip (or of the last followed point) must be tongue n's.
                let at = tip.unwrap_or((pts[pts.len() - 1].omega, pts[pts.len() - 1].y));
                if ev.order_at(at.0, at.1) == Some(n) {
                    ev.evals += kev.evals;
                    ev.labels += kev.labels;
                    return Opening::Open { tip, ridge };
                }
            }
            ev.evals += kev.evals;
            ev.labels += kev.labels;
            Opening::Closed
        }
    }
}

fn trace_one(spec: &MapSpec, ev: &mut Eval<'_>, n: u32, out: &mut Tongues) {
    let tol = spec.options.trace.tolerance;
    let noise = NOISE_FACTOR * spec.options.floquet.tolerance;
    let op = opening(spec, ev, n);
    let Opening::Open { tip, ridge } = op else {
        out.closed.push(n);
        return;
    };
    // The y where the tongue is widest inside the map.
    let y_open = match spec.kind.opening_direction() > 0.0 {
        true => spec.y.max,
        false => spec.y.min,
    };
    let kind = TongueKind::of_order(n);
    let (ylo, yhi) = (spec.y.min, spec.y.max);
    let y_far = ridge.points[ridge.points.len() - 1].y;
    let y_start = match tip {
        Some((_, ys)) => ys.clamp(ylo, yhi),
        None => y_far.clamp(ylo, yhi),
    };
    if let Some((om, ys)) = tip {
        out.critical.push(Critical {
            order: n,
            kind,
            omega: om,
            y: ys,
            plane: spec.kind,
            inside_map: ys >= ylo && ys <= yhi,
        });
    }
    let tip_in_map = tip
        .filter(|&(om, ys)| ys >= ylo && ys <= yhi && om >= spec.x.min && om <= spec.x.max)
        .map(|(om, ys)| [om, ys]);
    // Include y_start itself when the tip lies outside the map (the map's edge row).
    let k0 = if tip_in_map.is_some() { 1 } else { 0 };
    let k_max = spec.options.trace.points_per_edge;
    let mut left: Vec<[f64; 2]> = Vec::with_capacity(k_max);
    let mut right: Vec<[f64; 2]> = Vec::with_capacity(k_max);
    let (mut l_hist, mut r_hist): (Vec<f64>, Vec<f64>) = (Vec::new(), Vec::new());
    for k in k0..=k_max {
        let s = k as f64 / k_max as f64;
        // Quadratic spacing from the tip: y_k = y_s + (y_open − y_s) s².
        let y = y_start + (y_open - y_start) * s * s;
        let Some((l, r)) = edge_pair(ev, &ridge, n, y, &l_hist, &r_hist, noise, tol) else {
            continue;
        };
        l_hist.push(l);
        r_hist.push(r);
        if l >= spec.x.min && l <= spec.x.max {
            left.push([l, y]);
        }
        if r >= spec.x.min && r <= spec.x.max {
            right.push([r, y]);
        }
    }
    for (edge, points) in [(Edge::Left, left), (Edge::Right, right)] {
        if !points.is_empty() || tip_in_map.is_some() {
            out.boundaries.push(Boundary {
                order: n,
                kind,
                edge,
                tip: tip_in_map,
                points,
            });
        }
    }
}

/// Both edge roots at fixed y, or `None` when the tongue is not resolved there (closed at
/// this y, beyond the followed ridge, or merged with a neighbour).
#[allow(clippy::too_many_arguments)]
fn edge_pair(
    ev: &mut Eval<'_>,
    ridge: &Ridge,
    n: u32,
    y: f64,
    l_hist: &[f64],
    r_hist: &[f64],
    noise: f64,
    tol: f64,
) -> Option<(f64, f64)> {
    let centre = ridge.omega_at(y)?;
    // An interior point: the middle of the previous edges, else the minimum of h_n near the
    // ridge. The middle of the edges of the previous level continues tongue n; a minimum
    // found afresh must lie in tongue n's own zone (not in a neighbour of the same parity).
    let mut inside = None;
    if let (Some(&l), Some(&r)) = (l_hist.last(), r_hist.last()) {
        let mid = 0.5 * (l + r);
        let hm = ev.h(n, mid, y);
        if hm < -noise {
            inside = Some((mid, hm));
        }
    }
    let (xi, hi) = match inside {
        Some(v) => v,
        None => {
            let (x, fx) = ev.local_min(n, centre, y, MIN_XTOL);
            if fx >= -noise || ev.order_at(x, y) != Some(n) {
                return None;
            }
            (x, fx)
        }
    };
    let probe0 = FIRST_PROBE * centre / n as f64;
    let lim = step_limits(n, centre);
    let l = edge_root(ev, n, y, (xi, hi), lim.0, -1.0, l_hist, probe0, tol)?;
    let r = edge_root(ev, n, y, (xi, hi), lim.1, 1.0, r_hist, probe0, tol)?;
    Some((l, r))
}

/// The root of h_n(·, y) between the interior point and `limit`, in the outward direction
/// `dir` (−1 left, +1 right).
#[allow(clippy::too_many_arguments)]
fn edge_root(
    ev: &mut Eval<'_>,
    n: u32,
    y: f64,
    interior: (f64, f64),
    limit: f64,
    dir: f64,
    hist: &[f64],
    probe0: f64,
    tol: f64,
) -> Option<f64> {
    let (mut x_in, mut h_in) = interior;
    // An interior point already at or beyond the limit (a lightly damped tongue that leans
    // past its ridge's bracket): the clamp below would pin x there and the outward walk
    // would never reach the limit — not resolved here.
    if (interior.0 - limit) * dir >= 0.0 {
        return None;
    }
    let clamp = |x: f64| {
        if dir < 0.0 {
            x.max(limit).min(interior.0)
        } else {
            x.min(limit).max(interior.0)
        }
    };
    // Linear prediction from the last two roots, with a probe step of a quarter of the
    // last increment; the first root is found by stepping out from the interior point.
    let (guess, mut step) = match hist {
        [.., a, b] => (2.0 * b - a, (0.25 * (b - a).abs()).max(probe0 * 1e-3)),
        [b] => (*b, probe0),
        [] => (interior.0 + dir * probe0, probe0),
    };
    let mut x = clamp(guess);
    loop {
        let hx = ev.h(n, x, y);
        if hx > 0.0 {
            // Outside: tighten with one inward probe, then solve.
            let x2 = x - dir * step;
            let (mut a, mut fa, b, fb) = (x, hx, x_in, h_in);
            if (x2 - x_in) * dir > 0.0 {
                let h2 = ev.h(n, x2, y);
                if h2 < 0.0 {
                    return Some(solve(ev, n, y, a, fa, x2, h2, tol));
                }
                a = x2;
                fa = h2;
            }
            return Some(solve(ev, n, y, a, fa, b, fb, tol));
        }
        if x == limit {
            // h_n ≤ 0 out to the limit: the tongue merges with a neighbour; give up here.
            return None;
        }
        x_in = x;
        h_in = hx;
        let next = clamp(x + dir * step);
        if next == x {
            // The step no longer moves x (below its ulp): no root found before the limit.
            return None;
        }
        x = next;
        step *= 2.0;
    }
}

#[allow(clippy::too_many_arguments)]
fn solve(ev: &mut Eval<'_>, n: u32, y: f64, a: f64, fa: f64, b: f64, fb: f64, tol: f64) -> f64 {
    let (x, _) = brent_root(|om| ev.h(n, om, y), a, b, fa, fb, tol);
    x
}
