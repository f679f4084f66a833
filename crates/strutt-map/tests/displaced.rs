//! Displaced tongues at large stiffness variation (spur_19_87: rectangular mesh,
//! ε_α = 1.6, variation axis up to 1/(ε_α − 1) = 1.667), against a brute-force scan.
//!
//! The reference is independent of the tracer: the exact Meissner monodromy of the
//! rectangular wave (`strutt_model::oracle`, products of closed-form exponentials, not the
//! Floquet solver), the stiffness levels set here from the axis definition
//! (k_d = 1 + (2 − ε) y, k_s = 1 − (ε − 1) y, so r = k_s/k_d), and the instability of the
//! tongue's own type read off tr/det (flip: tr < −(1 + det), odd n; divergence:
//! tr > 1 + det, even n) on grids — no ridge, no window, no continuation.
//!
//! Brute-force critical value: on a coarse Ω grid across the tongue's valley, the lowest
//! unstable y at each Ω (y scanned upward from 0 in steps of 0.004, the first unstable step
//! bisected to 1e-13); then the same on a fine Ω grid (1e-6 apart) around the coarse
//! minimum. The boundary κ_b(Ω) is parabolic at the tip, κ_b − κ* ≈ c (Ω − Ω*)²; the fine
//! grid's error is at most c δ²/4 with δ = 1e-6, ≈ 5e-9 for the thinnest tongue here
//! (n = 8 at ζ = 0.01, c ≈ 2e4 measured: 5.1e-9 at a grid offset of 5e-7), so the traced
//! critical value must agree to 1e-8, must not lie above the scan's minimum by more than
//! the trace tolerance (1e-10), and its Ω must agree to 1e-4 (the tip is flat in Ω).
//!
//! Brute-force edges: at the κ of a traced boundary point, a 4000-point Ω scan across the
//! valley, each sign change of "own-type unstable" bisected to 1e-13; the traced edge must
//! match the nearest scanned edge to 1e-9 (the trace tolerance is 1e-10 in Ω).

use strutt_floquet::FloquetOptions;
use strutt_map::{Axis, Edge, MapSpec, trace_tongues};
use strutt_model::oracle::meissner_monodromy;
use strutt_model::{Case, MeshStiffness, Params};

fn spur(zeta: f64) -> Params {
    let case = Case::load(std::path::Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../reports/cases/spur_19_87.toml"
    )))
    .unwrap();
    let mut p = case.params.clone();
    p.zeta = zeta;
    p.fbar = 0.0;
    p.ste.clear();
    p.backlash = 0.0;
    p
}

/// Whether (Ω, y) lies inside a tongue of the type of order n (exact Meissner monodromy).
fn own_unstable(p: &mut Params, n: u32, omega: f64, y: f64) -> bool {
    let MeshStiffness::Rectangular {
        contact_ratio,
        stiffness_ratio,
        ..
    } = &mut p.stiffness
    else {
        panic!("rectangular case expected")
    };
    let e = *contact_ratio;
    *stiffness_ratio = (1.0 - (e - 1.0) * y) / (1.0 + (2.0 - e) * y);
    p.omega = omega;
    let m = meissner_monodromy(p).unwrap();
    let tr = m[0][0] + m[1][1];
    let det = m[0][0] * m[1][1] - m[0][1] * m[1][0];
    if n % 2 == 1 {
        tr < -(1.0 + det)
    } else {
        tr > 1.0 + det
    }
}

fn bisect(mut inside: impl FnMut(f64) -> bool, mut out: f64, mut inn: f64, width: f64) -> f64 {
    while (inn - out).abs() > width {
        let m = 0.5 * (out + inn);
        if inside(m) {
            inn = m;
        } else {
            out = m;
        }
    }
    0.5 * (out + inn)
}

/// The lowest y ≤ y_max at which Ω is inside a tongue of n's type (upward scan, bisected).
fn lowest_unstable(p: &mut Params, n: u32, omega: f64, y_max: f64) -> Option<f64> {
    let step = 0.004;
    let mut prev = 0.0;
    let mut y = step;
    while y <= y_max {
        if own_unstable(p, n, omega, y) {
            return Some(bisect(|v| own_unstable(p, n, omega, v), prev, y, 1e-13));
        }
        prev = y;
        y += step;
    }
    None
}

/// Brute-force tip (Ω*, y*) of the tongue whose valley spans [a, b] (coarse then fine).
fn brute_tip(p: &mut Params, n: u32, a: f64, b: f64, y_max: f64) -> (f64, f64) {
    let scan = |p: &mut Params, a: f64, b: f64, m: usize| {
        let mut best = (f64::NAN, f64::INFINITY, 0usize);
        for i in 0..=m {
            let om = a + (b - a) * i as f64 / m as f64;
            if let Some(y) = lowest_unstable(p, n, om, y_max)
                && y < best.1
            {
                best = (om, y, i);
            }
        }
        best
    };
    let m = 400;
    let (om_c, _, i) = scan(p, a, b, m);
    assert!(i > 0 && i < m, "n = {n}: coarse minimum at the scan's end");
    let d = 3.0 * (b - a) / m as f64;
    let fine = (2.0 * d / 1e-6) as usize;
    let (om, y, j) = scan(p, om_c - d, om_c + d, fine);
    assert!(j > 0 && j < fine, "n = {n}: fine minimum at the scan's end");
    (om, y)
}

/// Edges (Ω where own-type instability starts or ends) at fixed y over [a, b].
fn brute_edges(p: &mut Params, n: u32, y: f64, a: f64, b: f64) -> Vec<f64> {
    let m = 4000;
    let mut out = Vec::new();
    let mut prev = (a, own_unstable(p, n, a, y));
    for i in 1..=m {
        let om = a + (b - a) * i as f64 / m as f64;
        let u = own_unstable(p, n, om, y);
        if u != prev.1 {
            let (o, inn) = if u { (prev.0, om) } else { (om, prev.0) };
            out.push(bisect(|w| own_unstable(p, n, w, y), o, inn, 1e-13));
        }
        prev = (om, u);
    }
    out
}

fn check_tongues(zeta: f64, x: (f64, f64), y_top: f64, orders: &[u32]) {
    let base = spur(zeta);
    let mut spec = MapSpec::omega_kappa(
        Axis {
            min: x.0,
            max: x.1,
            n: 4,
        },
        Axis {
            min: 0.0,
            max: y_top,
            n: 4,
        },
        base.clone(),
    );
    spec.options.floquet = FloquetOptions::default();
    let t = trace_tongues(&spec).unwrap();
    let mut p = base.clone();
    for &n in orders {
        let c = t
            .critical
            .iter()
            .find(|c| c.order == n)
            .unwrap_or_else(|| panic!("ζ = {zeta}: tongue {n} not found ({:?})", t.closed));
        // The valley of tongue n around its traced tip, between the other-type neighbours.
        let nf = n as f64;
        let (a, b) = (c.omega * nf / (nf + 0.9), c.omega * nf / (nf - 0.9));
        let (om_bf, y_bf) = brute_tip(&mut p, n, a, b, y_top);
        eprintln!(
            "ζ = {zeta} n = {n}: traced tip ({:.10}, {:.12}), brute force ({om_bf:.10}, {y_bf:.12}), |Δy| = {:.2e}, |ΔΩ| = {:.2e}, centre 2/n = {:.4}",
            c.omega,
            c.y,
            (c.y - y_bf).abs(),
            (c.omega - om_bf).abs(),
            2.0 / nf
        );
        assert!(
            (c.y - y_bf).abs() < 1e-8,
            "n = {n}: critical {} vs {y_bf}",
            c.y
        );
        // The tip is the lowest unstable point: not above any scanned one by more than the
        // trace tolerance in y (1e-10).
        assert!(
            c.y <= y_bf + 1e-10,
            "n = {n}: traced tip above a scanned unstable point"
        );
        assert!(
            (c.omega - om_bf).abs() < 1e-4,
            "n = {n}: Ω {} vs {om_bf}",
            c.omega
        );
        let mut worst: f64 = 0.0;
        let mut checked = 0;
        for b in t.boundaries.iter().filter(|b| b.order == n) {
            let k = b.points.len();
            for q in [k / 4, k / 2, k - 1].into_iter().filter(|&i| i < k) {
                let [om, y] = b.points[q];
                let edges = brute_edges(&mut p, n, y, om - 0.02 * om / nf, om + 0.02 * om / nf);
                let near = edges
                    .iter()
                    .map(|e| (e - om).abs())
                    .fold(f64::INFINITY, f64::min);
                assert!(
                    near < 1e-9,
                    "n = {n} {:?} edge at y = {y}: traced {om}, scanned {edges:?}",
                    b.edge
                );
                worst = worst.max(near);
                checked += 1;
            }
            assert!(matches!(b.edge, Edge::Left | Edge::Right));
        }
        assert!(checked >= 6, "n = {n}: {checked} boundary points checked");
        eprintln!("  edges: {checked} points, worst |Ω_traced − Ω_scan| = {worst:.2e}");
    }
}

/// The case's damping ζ = 0.05: tongues 5–8 open only near the top of the axis, displaced
/// by 12–17 % below 2/n (n = 7 at Ω ≈ 0.24, outside its window [0.25, 0.333]).
#[test]
fn displaced_tongues_match_brute_force_scan() {
    check_tongues(0.05, (0.2, 0.45), 1.0 / 0.6 - 1e-9, &[5, 6, 7, 8]);
}

/// ζ = 0.01 on the default map window (Ω ∈ [0.2, 4], variation ≤ 1): every tongue with
/// 2/n inside is found, including the faint displaced n = 8 (Ω ≈ 0.248) and the thin n = 7
/// tongue that the grid cannot resolve (tip near variation 0.43).
#[test]
fn faint_tongues_found_at_small_damping() {
    let spec = MapSpec::omega_kappa(
        Axis {
            min: 0.2,
            max: 4.0,
            n: 4,
        },
        Axis {
            min: 0.0,
            max: 1.0,
            n: 4,
        },
        spur(0.01),
    );
    let t = trace_tongues(&spec).unwrap();
    let found: Vec<u32> = t.critical.iter().map(|c| c.order).collect();
    assert_eq!(
        found,
        (1..=10).collect::<Vec<_>>(),
        "closed: {:?}",
        t.closed
    );
    check_tongues(0.01, (0.2, 4.0), 1.0, &[4, 7, 8]);
}

/// Undamped (ζ = 0), every tongue touches κ = 0 at its centre 2/n (its width ∝ κⁿ is far
/// below the Floquet noise for small κ: the tip must still be reported at the origin, not
/// where the width first exceeds the noise). Cosine mesh, orders 1–10; Ω to 1e-6 (the
/// minimum of h_n = |1 ∓ e^{iT}|² is flat, located to ≈ √ε).
#[test]
fn undamped_tongues_touch_zero_at_their_centres() {
    let spec = MapSpec::omega_kappa(
        Axis {
            min: 0.2,
            max: 4.0,
            n: 4,
        },
        Axis {
            min: 0.0,
            max: 1.0,
            n: 4,
        },
        Params::mathieu(0.0, 0.0, 1.0),
    );
    let t = trace_tongues(&spec).unwrap();
    assert_eq!(t.critical.len(), 10, "closed: {:?}", t.closed);
    // Work: an undamped ridge runs along h = 0 within the Floquet noise; that jitter must not
    // pin the ridge step at its minimum (it once took 3.5e6 evaluations for n = 8 alone, and
    // 160 s for the report's undamped companion map). Measured after the fix: 13 957.
    assert!(t.evaluations < 20_000, "{} evaluations", t.evaluations);
    for c in &t.critical {
        assert_eq!(c.y, 0.0, "n = {}", c.order);
        assert!(
            (c.omega - 2.0 / c.order as f64).abs() < 1e-6,
            "n = {}: Ω = {}",
            c.order,
            c.omega
        );
    }
}

/// A lightly damped rectangular mesh (ε_α = 1.55, k_s/k_d = 0.7357, i.e. 30 % peak-to-peak;
/// the 23/71 spur pair of a user trial) over the window `strutt margin` searches for its
/// 800–4500 rpm range (Ω ∈ [0.0365, 4], variation up to 181.8 %), at ζ = 0.001 and ζ = 0:
/// some tongues lean so far that the midpoint of their previous edges lies beyond the
/// bracket of the ridge, where the outward edge walk was clamped in place and never
/// returned (`strutt margin` did not finish in 10 minutes). Now such an edge is "not
/// resolved" at that y, the tracer finishes, and every tongue of the window still opens
/// (undamped: at its origin, variation 0). Work bounded: measured 309 856 evaluations at
/// ζ = 0.001 and 451 908 at ζ = 0 (54 tongues each); bound 10⁶.
#[test]
fn lightly_damped_leaning_tongues_finish() {
    for zeta in [0.001, 0.0] {
        let mut p = spur(zeta);
        p.stiffness = MeshStiffness::Rectangular {
            contact_ratio: 1.55,
            stiffness_ratio: 0.835 / 1.135,
            phase: 0.0,
        };
        let spec = MapSpec::omega_kappa(
            Axis {
                min: 0.0365,
                max: 4.0,
                n: 4,
            },
            Axis {
                min: 0.0,
                max: 1.818,
                n: 4,
            },
            p,
        );
        let t = trace_tongues(&spec).unwrap();
        eprintln!(
            "ζ = {zeta}: {} evaluations, {} tongues open, closed {:?}",
            t.evaluations,
            t.critical.len(),
            t.closed
        );
        assert!(t.evaluations < 1_000_000, "{} evaluations", t.evaluations);
        if zeta == 0.0 {
            assert!(t.critical.iter().all(|c| c.y == 0.0));
        }
        assert!(!t.critical.is_empty());
    }
}
