//! Accuracy of the map layer against analytic limits and independent recomputations.

use strutt_floquet::{FloquetOptions, Method, boundary_functions, trace_det};
use strutt_map::{Axis, Edge, MapSpec, Plane, TongueKind, raster, trace_tongues};
use strutt_model::Params;

/// h_n = g₋ (odd n) or −g₊ (even n), computed here from the public Floquet API.
fn h(n: u32, omega: f64, kappa: f64, zeta: f64, opts: &FloquetOptions) -> f64 {
    let (tr, det) = trace_det(&Params::mathieu(zeta, kappa, omega), opts);
    let (gp, gm) = boundary_functions(tr, det);
    if n % 2 == 1 { gm } else { -gp }
}

/// Plain bisection of f on [a, b] (f(a) f(b) < 0) down to a bracket of `width`.
fn bisect(f: impl Fn(f64) -> f64, mut a: f64, mut b: f64, width: f64) -> f64 {
    let mut fa = f(a);
    assert!(fa * f(b) < 0.0, "no bracket on [{a}, {b}]");
    while b - a > width {
        let m = 0.5 * (a + b);
        let fm = f(m);
        if (fm > 0.0) == (fa > 0.0) {
            a = m;
            fa = fm;
        } else {
            b = m;
        }
    }
    0.5 * (a + b)
}

fn axis(min: f64, max: f64, n: usize) -> Axis {
    Axis { min, max, n }
}

#[test]
fn traced_points_match_plain_bisection_to_1e10() {
    // Every traced point of tongues 1–3 (ζ = 0.05, κ ≤ 1) against a bisection of the same
    // g± at the same κ on [Ω − 1e-7, Ω + 1e-7], run to a bracket of 1e-13.
    let spec = MapSpec::omega_kappa(
        axis(0.2, 4.0, 8),
        axis(0.0, 1.0, 8),
        Params::mathieu(0.05, 0.1, 1.0),
    );
    let t = trace_tongues(&spec).unwrap();
    let opts = FloquetOptions::default();
    let mut checked = 0;
    let mut worst: f64 = 0.0;
    for b in t.boundaries.iter().filter(|b| b.order <= 3) {
        for p in &b.points {
            let f = |om: f64| h(b.order, om, p[1], 0.05, &opts);
            let ob = bisect(f, p[0] - 1e-7, p[0] + 1e-7, 1e-13);
            worst = worst.max((p[0] - ob).abs());
            checked += 1;
        }
    }
    assert!(checked >= 300, "{checked}");
    assert!(worst < 1e-10, "worst |Ω_traced − Ω_bisection| = {worst:e}");
}

#[test]
fn primary_tongue_edges_approach_first_order_formula() {
    // Ω = 2 ± ½ sqrt(κ² − 16ζ²) is first order; the neglected terms are O(κ², ζ²). At
    // ζ = κ_max / 8 the error must fall ~4× when κ and ζ halve (second-order remainder)
    // and stay below C κ² with C = 0.5 (measured ≈ 0.3: the O(κ²) shift of the tongue
    // centre, Ω_c ≈ 2 − κ²/(…), dominates).
    let mut errs = Vec::new();
    for &kmax in &[0.04, 0.02, 0.01] {
        let zeta = kmax / 8.0;
        let spec = MapSpec::omega_kappa(
            axis(1.5, 2.5, 4),
            axis(0.0, kmax, 4),
            Params::mathieu(zeta, 0.0, 2.0),
        );
        let t = trace_tongues(&spec).unwrap();
        let mut worst: f64 = 0.0;
        for b in t.boundaries.iter().filter(|b| b.order == 1) {
            let p = b.points.last().unwrap();
            assert_eq!(p[1], kmax);
            let half = 0.5 * (p[1] * p[1] - 16.0 * zeta * zeta).sqrt();
            let formula = match b.edge {
                Edge::Left => 2.0 - half,
                Edge::Right => 2.0 + half,
            };
            worst = worst.max((p[0] - formula).abs());
        }
        assert!(worst < 0.5 * kmax * kmax, "κ = {kmax}: error {worst:e}");
        errs.push(worst);
    }
    for w in errs.windows(2) {
        let rate = w[0] / w[1];
        assert!(
            (3.0..5.5).contains(&rate),
            "error ratio {rate} (errors {errs:?})"
        );
    }
}

#[test]
fn critical_kappa_is_four_zeta_at_small_damping() {
    // κ_c = 4ζ + O(ζ²): check |κ_c − 4ζ| < 2ζ² (the first correction is ≈ ζ²-sized).
    for &zeta in &[0.001, 0.002, 0.005, 0.01] {
        let spec = MapSpec::omega_kappa(
            axis(1.0, 3.0, 4),
            axis(0.0, 0.2, 4),
            Params::mathieu(zeta, 0.0, 2.0),
        );
        let t = trace_tongues(&spec).unwrap();
        let c = t.critical.iter().find(|c| c.order == 1).unwrap();
        assert_eq!(c.kind, TongueKind::Flip);
        assert!(
            (c.y - 4.0 * zeta).abs() < 2.0 * zeta * zeta,
            "ζ = {zeta}: κ_c = {}",
            c.y
        );
        assert!((c.omega - 2.0).abs() < 10.0 * zeta, "Ω_c = {}", c.omega);
    }
}

#[test]
fn critical_kappa_matches_independent_min_over_omega() {
    // The brief's formulation: κ_b(Ω) solves g(Ω, κ) = 0 in κ (bisection), minimised over Ω
    // by golden section. The map finds the root of m(κ) = min_Ω g instead; both must give
    // the same critical κ to 1e-8 (the minimum is flat in Ω, so Ω agrees to ~1e-4 only).
    let zeta = 0.05;
    let spec = MapSpec::omega_kappa(
        axis(0.5, 2.5, 4),
        axis(0.0, 1.0, 4),
        Params::mathieu(zeta, 0.0, 2.0),
    );
    let t = trace_tongues(&spec).unwrap();
    let opts = FloquetOptions::default();
    for n in [1u32, 2] {
        let c = t.critical.iter().find(|c| c.order == n).unwrap();
        let kb = |om: f64| bisect(|k| h(n, om, k, zeta, &opts), c.y - 0.05, 1.0, 1e-13);
        let (mut a, mut b) = (c.omega - 0.02, c.omega + 0.02);
        let g = 0.5 * (5f64.sqrt() - 1.0);
        while b - a > 1e-7 {
            let (x1, x2) = (b - g * (b - a), a + g * (b - a));
            if kb(x1) < kb(x2) { b = x2 } else { a = x1 }
        }
        let k_ind = kb(0.5 * (a + b));
        assert!((c.y - k_ind).abs() < 1e-8, "n = {n}: {} vs {k_ind}", c.y);
        assert!((c.omega - 0.5 * (a + b)).abs() < 1e-3);
    }
}

#[test]
fn raster_flags_agree_with_independent_rk4_sign_of_g() {
    // Independent check: g± from the classic-RK4 monodromy (20000 steps per period, error
    // ≈ 1e-9 here) at every 7th grid point whose |g±| exceeds 1e-6 (away from the
    // boundaries, where the two methods could disagree within their errors).
    let spec = MapSpec::omega_kappa(
        axis(0.3, 4.0, 60),
        axis(0.0, 1.0, 40),
        Params::mathieu(0.05, 0.0, 1.0),
    );
    let r = raster(&spec, &|| {}).unwrap();
    let rk4 = FloquetOptions {
        method: Method::Rk4,
        steps: Some(20_000),
        ..FloquetOptions::default()
    };
    let (mut checked, mut unstable) = (0, 0);
    for i in (0..60).step_by(7) {
        for j in (0..40).step_by(3) {
            let p = Params::mathieu(0.05, r.y[j], r.omega[i]);
            let (tr, det) = trace_det(&p, &rk4);
            let (gp, gm) = boundary_functions(tr, det);
            if gp.abs().min(gm.abs()) < 1e-6 {
                continue;
            }
            assert_eq!(
                r.stable[i][j],
                gp < 0.0 && gm > 0.0,
                "Ω = {}, κ = {}",
                r.omega[i],
                r.y[j]
            );
            checked += 1;
            unstable += (!r.stable[i][j]) as usize;
        }
    }
    assert!(checked > 100 && unstable > 5, "{checked} {unstable}");
}

#[test]
fn omega_zeta_plane_tongue_closes_at_kappa_over_four() {
    // The Ω × ζ view of the same fact: at κ = 0.02 tongue 1 closes at ζ ≈ κ/4 = 0.005.
    let spec = MapSpec::omega_zeta(
        axis(1.5, 2.5, 4),
        axis(0.0, 0.02, 4),
        Params::mathieu(0.0, 0.02, 2.0),
    );
    let t = trace_tongues(&spec).unwrap();
    let c = t.critical.iter().find(|c| c.order == 1).unwrap();
    assert_eq!(c.plane, Plane::OmegaZeta);
    assert!((c.y - 0.005).abs() < 2e-5, "ζ_c = {}", c.y);
    // Edges traced from the tip down to ζ = 0.
    let left = t
        .boundaries
        .iter()
        .find(|b| b.order == 1 && b.edge == Edge::Left)
        .unwrap();
    assert_eq!(left.points.last().unwrap()[1], 0.0);
}
