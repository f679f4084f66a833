//! The exact piecewise flow (strutt_hb::piecewise) against independent references:
//! the Meissner closed-form monodromy (strutt_model::oracle), the closed-form response of the
//! constant-stiffness drive, finite differences of the period map (saltation = identity),
//! the Floquet crate's own integrator on the separated pieces, a fine RK4 long-time run with
//! kink location (strutt_ode::Rk4), and harmonic balance with growing H.

use std::f64::consts::PI;
use strutt_floquet::{FloquetOptions, analyze_hill_pieces};
use strutt_hb::HarmonicBalance;
use strutt_hb::balance::NewtonOptions;
use strutt_hb::piecewise::{PiecewiseMesh, periodic_response_exact};
use strutt_hb::response::{analyze_orbit, separation_intervals};
use strutt_hb::{
    FrcOptions, Harmonics, ResponseOptions, SolverMethod, frequency_response, periodic_response,
};
use strutt_model::oracle::{constant_response, meissner_monodromy};
use strutt_model::{Backlash, Case, Harmonic, MeshStiffness, Params, System};
use strutt_ode::Rk4;

/// A rectangular mesh with impacts: ζ = 0.05, ε_α = 1.6, r = 0.7, F̄ = 0.1, η = 0.05, b = 1.
fn impacting(omega: f64) -> Params {
    Params {
        zeta: 0.05,
        stiffness: MeshStiffness::Rectangular {
            contact_ratio: 1.6,
            stiffness_ratio: 0.7,
            phase: 0.0,
        },
        omega,
        fbar: 0.1,
        ste: vec![Harmonic {
            order: 1,
            amplitude: 0.05,
            phase: 0.0,
        }],
        backlash: 1.0,
    }
}

fn spur() -> Params {
    Case::load(std::path::Path::new("../../reports/cases/spur_19_87.toml"))
        .expect("spur_19_87 case")
        .params
}

/// Ω of the spur case at a pinion speed (Ω is proportional to rpm; 1500 rpm is the case's).
fn spur_at_rpm(rpm: f64) -> Params {
    let p = spur();
    let w = p.omega * rpm / 1500.0;
    p.with_omega(w)
}

/// Without backlash the monodromy of the walk is the Meissner product of exponentials.
/// Both are closed forms of the same matrices (different code): tolerance 1e-13 relative to
/// the largest entry (rounding of a product of 3 exponentials).
#[test]
fn monodromy_equals_meissner_closed_form() {
    for &(w, phase) in &[(0.3, 0.0), (1.1, 0.7), (2.05, 2.0), (0.07, 0.0)] {
        let mut p = impacting(w);
        p.backlash = 0.0;
        if let MeshStiffness::Rectangular { phase: ph, .. } = &mut p.stiffness {
            *ph = phase;
        }
        let mesh = PiecewiseMesh::new(&p).unwrap();
        let (_, m) = mesh.walk(w, [0.3, -0.1], false, |_| {}).unwrap();
        let o = meissner_monodromy(&p).unwrap();
        let big = o.iter().flatten().fold(0.0f64, |a, v| a.max(v.abs()));
        for r in 0..2 {
            for c in 0..2 {
                assert!(
                    (m[r][c] - o[r][c]).abs() <= 1e-13 * big,
                    "Ω={w}: {m:?} vs {o:?}"
                );
            }
        }
    }
}

/// Constant stiffness: the forced flow equals the closed-form solution of
/// x'' + 2ζx' + x = F̄ + ηΩ² sin Ωτ (oracle). Tolerance 1e-12 (rounding of O(1) values).
#[test]
fn forced_flow_equals_constant_stiffness_closed_form() {
    let mut p = impacting(0.8);
    p.stiffness = MeshStiffness::constant();
    p.backlash = 0.0;
    let mesh = PiecewiseMesh::new(&p).unwrap();
    let y0 = [0.4, -0.2];
    let (y, _) = mesh.walk(p.omega, y0, false, |_| {}).unwrap();
    let e = constant_response(&p, y0, p.period());
    assert!(
        (y[0] - e[0]).abs() < 1e-12 && (y[1] - e[1]).abs() < 1e-12,
        "{y:?} vs {e:?}"
    );
}

/// With impacts, the product of the pieces' exponentials is the Jacobian of the period map
/// (the saltation at the contact switches is the identity because the vector field is
/// continuous there): central differences with step 1e-6 agree to 1e-8 (FD truncation
/// ~1e-12·|P'''|, rounding ~1e-16/1e-6 = 1e-10, margin for the switch-time sensitivity).
#[test]
fn monodromy_is_the_jacobian_of_the_period_map_saltation_identity() {
    for &w in &[0.5, 0.9, 1.2] {
        let p = impacting(w);
        let (r, _) =
            periodic_response_exact(&p, &NewtonOptions::default(), &FloquetOptions::default())
                .unwrap();
        assert!(r.separated_fraction > 0.05, "Ω={w}: the orbit must impact");
        let y0 = r.initial_state.unwrap();
        let mesh = PiecewiseMesh::new(&p).unwrap();
        let (_, m) = mesh.walk(w, y0, true, |_| {}).unwrap();
        let d = 1e-6;
        for c in 0..2 {
            let mut a = y0;
            let mut b = y0;
            a[c] += d;
            b[c] -= d;
            let pa = mesh.walk(w, a, true, |_| {}).unwrap().0;
            let pb = mesh.walk(w, b, true, |_| {}).unwrap().0;
            for rr in 0..2 {
                let fd = (pa[rr] - pb[rr]) / (2.0 * d);
                assert!(
                    (fd - m[rr][c]).abs() < 1e-8 * (1.0 + m[rr][c].abs()),
                    "Ω={w} ∂P{rr}/∂y{c}: FD {fd} vs {}",
                    m[rr][c]
                );
            }
        }
        // The same linearisation by the Floquet crate's own integrator, split at the
        // separation intervals of the orbit: multipliers agree to 1e-9 (its tolerance 1e-10).
        let sw = separation_intervals(&r.pieces, w);
        let f = analyze_hill_pieces(&p, &sw, &FloquetOptions::default()).unwrap();
        for (a, b) in f.multipliers.iter().zip(&r.stability.multipliers) {
            assert!(
                (a.re - b.re).abs() < 1e-9 && (a.im - b.im).abs() < 1e-9,
                "Ω={w}: {a:?} vs {b:?}"
            );
        }
        assert!(r.stability.liouville_residual < 1e-13);
        assert!(r.mean_force_residual < 1e-10, "{}", r.mean_force_residual);
    }
}

/// The gear mesh with the stiffness held at the value of one constant piece (so that RK4 never
/// samples the other side of a stiffness jump), backlash kinks as switching functions.
struct PieceSystem<'a> {
    p: &'a Params,
    k: f64,
    f: Backlash,
}

impl System<2> for PieceSystem<'_> {
    fn period(&self) -> f64 {
        self.p.period()
    }
    fn rhs(&self, tau: f64, y: &[f64; 2], dy: &mut [f64; 2]) {
        dy[0] = y[1];
        dy[1] = self.p.forcing_at(tau) - 2.0 * self.p.zeta * y[1] - self.k * self.f.f(y[0]);
    }
    fn jacobian(&self, _tau: f64, y: &[f64; 2], jac: &mut [[f64; 2]; 2]) {
        jac[0] = [0.0, 1.0];
        jac[1] = [-self.k * self.f.df(y[0]), -2.0 * self.p.zeta];
    }
    fn switch_count(&self) -> usize {
        if self.f.is_linear() { 0 } else { 2 }
    }
    fn switch_value(&self, i: usize, _tau: f64, y: &[f64; 2]) -> f64 {
        if i == 0 {
            y[0] - self.f.b
        } else {
            y[0] + self.f.b
        }
    }
}

/// A long-time RK4 run (strutt_ode::Rk4 with kink location at x = ±b), integrating each
/// constant-stiffness piece of every period separately with `per_piece` steps per unit of
/// θ-length·(steps/2π) (the stiffness switches are step boundaries, located exactly): the
/// steady orbit's extremes, located by secant iteration on x' = 0 with single RK4 sub-steps
/// from the grid point, and the state after the last period.
fn rk4_steady(p: &Params, y0: [f64; 2], steps: usize, periods: usize) -> (f64, f64, [f64; 2]) {
    let pieces = p.stiffness.pieces().expect("rectangular");
    let f = Backlash::new(p.backlash);
    // Start off the orbit (1e-3) so the run has to converge to it.
    let mut y = [y0[0] + 1e-3, y0[1] - 1e-3];
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for period in 0..=periods {
        let t_base = period as f64 * p.period();
        let last = period == periods;
        for (w, &k) in pieces.breaks.windows(2).zip(&pieces.values) {
            let (ta, tb) = (w[0] / p.omega, w[1] / p.omega);
            let n = (((w[1] - w[0]) / (2.0 * PI) * steps as f64).round() as usize).max(1);
            let h = (tb - ta) / n as f64;
            let rk = Rk4::new(h);
            let sys = PieceSystem { p, k, f };
            let mut prev: Option<(f64, [f64; 2])> = None;
            rk.integrate(&sys, t_base + ta, &mut y, n, |_, tau, yk| {
                if !last {
                    return;
                }
                lo = lo.min(yk[0]);
                hi = hi.max(yk[0]);
                if let Some((tp, yp)) = prev
                    && yp[1] * yk[1] < 0.0
                {
                    // x' changes sign in (tp, tau): secant on s ∈ (0, h), one RK4 step.
                    let v = |s: f64| {
                        let mut out = [0.0; 2];
                        Rk4::step(&sys, tp, &yp, s, &mut out);
                        out
                    };
                    let (mut a, mut b) = (0.0, tau - tp);
                    let (mut va, mut vb) = (yp[1], yk[1]);
                    for _ in 0..60 {
                        if vb == va {
                            break;
                        }
                        let c = b - vb * (b - a) / (vb - va);
                        let vc = v(c)[1];
                        a = b;
                        va = vb;
                        b = c;
                        vb = vc;
                        if (b - a).abs() < 1e-15 * h || vb == 0.0 {
                            break;
                        }
                    }
                    let xm = v(b)[0];
                    lo = lo.min(xm);
                    hi = hi.max(xm);
                }
                prev = Some((tau, *yk));
            });
        }
    }
    (lo, hi, y)
}

/// Amplitudes of the exact orbit agree with a fine long-time RK4 run to 1e-8 at three
/// speeds of the spur pair (800, 1786 (4th mesh order on f_n) and 2500 rpm) and at three
/// impacting points of the rectangular mesh with backlash. RK4 with 20 000 steps per
/// period (h ≤ 0.005 here) has a global error ~h⁴ ≈ 1e-10; 1e-8 is the target.
#[test]
fn amplitudes_match_fine_rk4_long_time_run() {
    let cases: Vec<Params> = vec![
        spur_at_rpm(800.0),
        spur_at_rpm(1786.0),
        spur_at_rpm(2500.0),
        impacting(0.5),
        impacting(0.9),
        impacting(1.2),
    ];
    for p in cases {
        let (r, _) =
            periodic_response_exact(&p, &NewtonOptions::default(), &FloquetOptions::default())
                .unwrap();
        assert!(r.stability.stable, "Ω={}: need a stable orbit", p.omega);
        let y0 = r.initial_state.unwrap();
        let steps = 20_000;
        // Decay of the transient to 1e-14: ln(1e11)/ζ of time (1e-3 start offset).
        let periods = ((25.0 / p.zeta) / p.period()).ceil() as usize + 2;
        let (lo, hi, yend) = rk4_steady(&p, y0, steps, periods);
        let amp = 0.5 * (hi - lo);
        eprintln!(
            "Ω = {:.6}: exact amplitude {:.12}, RK4 {:.12}, |Δ| {:.2e}, contact {:?}",
            p.omega,
            r.amplitude,
            amp,
            (amp - r.amplitude).abs(),
            r.contact
        );
        assert!((amp - r.amplitude).abs() < 1e-8, "Ω={}", p.omega);
        assert!((lo - r.min).abs() < 1e-8 && (hi - r.max).abs() < 1e-8);
        assert!((yend[0] - y0[0]).abs() < 1e-8 && (yend[1] - y0[1]).abs() < 1e-8);
    }
}

/// Harmonic balance converges to the exact orbit as H grows (rectangular mesh: the
/// stiffness jumps make the coefficients decay algebraically). Shown at Ω = 0.9 with
/// impacts and at 500 rpm of the spur pair (the 14th/15th harmonics near f_n): the
/// amplitude error at least halves with each doubling of H (measured: 1.1e-4, 1.8e-5,
/// 2.5e-6, 1.8e-7 at Ω = 0.9; 0.50, 2.4e-2, 2.3e-3, 1.4e-4 at 500 rpm — H = 10 gives half
/// the amplitude there, the old zero-backlash overlay's error) and at H = 80 is below 2e-4.
#[test]
fn harmonic_balance_converges_to_the_exact_orbit() {
    for p in [impacting(0.9), spur_at_rpm(500.0)] {
        let exact = periodic_response(&p, &ResponseOptions::default()).unwrap();
        assert_eq!(exact.method, SolverMethod::PiecewiseExact);
        let mut errs = Vec::new();
        for h in [10, 20, 40, 80] {
            // Newton warm-started from the exact orbit's Fourier coefficients (from the
            // full-contact orbit it may not converge with impacts); the converged HB orbit
            // does not depend on the start.
            let mut hb = HarmonicBalance::new(&p, h).unwrap();
            let mut z = vec![0.0; hb.dim()];
            let n = z.len().min(exact.coefficients.len());
            z[..n].copy_from_slice(&exact.coefficients[..n]);
            hb.newton(&mut z, p.omega, &NewtonOptions::default())
                .unwrap();
            let hb = analyze_orbit(&mut hb, &p, &z, p.omega, &FloquetOptions::default()).unwrap();
            errs.push((hb.amplitude - exact.amplitude).abs() / exact.amplitude);
        }
        eprintln!(
            "Ω = {}: HB relative amplitude error for H = 10, 20, 40, 80: {:?}",
            p.omega,
            errs.iter().map(|e| format!("{e:.2e}")).collect::<Vec<_>>()
        );
        assert!(errs.windows(2).all(|w| w[1] < 0.5 * w[0]), "{errs:?}");
        assert!(errs[3] < 2e-4, "{errs:?}");
    }
}

/// The spur pair over 500–3000 rpm with backlash: complete, every point with its verdict
/// and contact state, mean-force identity and Liouville at rounding, the zero-backlash
/// overlay equal to the exact linear orbit (0.36257 at 500 rpm; the HB overlay gave 0.183).
/// Work counts pinned (they change only if the continuation or the flow changes).
#[test]
fn spur_frc_complete_with_pinned_work() {
    let p = spur();
    let w = p.omega / 1500.0;
    let o = FrcOptions::new(&p, 500.0 * w, 3000.0 * w);
    let f = frequency_response(&p, &o).unwrap();
    assert_eq!(f.method, SolverMethod::PiecewiseExact);
    assert!(f.complete, "{:?}", f.outcome);
    assert!(f.max_mean_force_residual < 1e-10);
    assert!(f.max_liouville_residual < 1e-13);
    assert!(
        f.points
            .iter()
            .all(|q| q.amplitude.is_finite() && q.spectral_radius < 1.0)
    );
    let lin0 = f.linear[0];
    let exact0 = {
        let mut q = p.with_omega(500.0 * w);
        q.backlash = 0.0;
        periodic_response(&q, &ResponseOptions::default()).unwrap()
    };
    assert!((lin0.amplitude - exact0.amplitude).abs() < 1e-12);
    assert!(
        (lin0.amplitude - 0.36257).abs() < 1e-5,
        "{}",
        lin0.amplitude
    );
    eprintln!("spur frc stats {:?}, {} points", f.stats, f.points.len());
    assert_eq!(
        (
            f.stats.accepted,
            f.stats.rejected,
            f.stats.newton_iterations
        ),
        (430, 31, 954)
    );
}

/// `response` and `frc` agree: at every 25th point of the impacting curve outside the
/// coexistence window, the single-point solver lands on the same orbit (1e-9).
#[test]
fn response_agrees_with_frc_points() {
    let p = impacting(1.0);
    let f = frequency_response(&p, &FrcOptions::new(&p, 0.3, 3.0)).unwrap();
    assert!(f.complete);
    let (flo, fhi) = (
        f.folds
            .iter()
            .map(|e| e.point.omega)
            .fold(f64::INFINITY, f64::min),
        f.folds.iter().map(|e| e.point.omega).fold(0.0, f64::max),
    );
    let mut n = 0;
    for q in f.points.iter().step_by(25) {
        if q.omega >= flo - 0.02 && q.omega <= fhi + 0.02 {
            continue;
        }
        let r = periodic_response(&p.with_omega(q.omega), &ResponseOptions::default()).unwrap();
        assert!((r.amplitude - q.amplitude).abs() < 1e-9, "Ω={}", q.omega);
        assert_eq!(r.stability.stable, q.stable);
        n += 1;
    }
    assert!(n >= 8);
    let _ = PI;
}

/// The RK4 reference itself converges at fourth order to the exact orbit (spur, 800 rpm):
/// halving h from T/5000 to T/10000 divides the amplitude error by ≥ 10 (16 expected), and
/// at T/20000 the error is below 1e-11.
#[test]
fn rk4_reference_converges_at_fourth_order_to_the_exact_orbit() {
    let p = spur_at_rpm(800.0);
    let (r, _) =
        periodic_response_exact(&p, &NewtonOptions::default(), &FloquetOptions::default()).unwrap();
    let y0 = r.initial_state.unwrap();
    let err = |steps| {
        let (lo, hi, _) = rk4_steady(&p, y0, steps, 60);
        (0.5 * (hi - lo) - r.amplitude).abs()
    };
    let (e1, e2, e3) = (err(5_000), err(10_000), err(20_000));
    eprintln!("RK4 amplitude error, T/5000, T/10000, T/20000: {e1:.2e} {e2:.2e} {e3:.2e}");
    assert!(e1 / e2 >= 10.0, "{e1} {e2}");
    assert!(e3 < 1e-11, "{e3}");
}

/// The folds of the κ = 0 backlash curve (ζ = 0.05, b = 1, F̄ = 0.1, η = 0.05): the exact
/// flow's folds are the limit of harmonic balance — |Ω_HB(H) − Ω_exact| shrinks with H and is
/// below 1e-3 at H = 30 — and at the exact fold one multiplier is +1 to 1e-6 (the refinement
/// stops at |dΩ/ds| ≤ 1e-10; no truncation).
#[test]
fn exact_folds_are_the_limit_of_harmonic_balance() {
    let mut p = impacting(1.0);
    p.stiffness = MeshStiffness::constant();
    let exact = frequency_response(&p, &FrcOptions::new(&p, 0.3, 3.0)).unwrap();
    assert_eq!(exact.method, SolverMethod::PiecewiseExact);
    assert_eq!(exact.folds.len(), 2);
    let mut we: Vec<f64> = exact.folds.iter().map(|e| e.point.omega).collect();
    we.sort_by(f64::total_cmp);
    for e in &exact.folds {
        let mu = e.point.multipliers[0];
        assert!((mu.re - 1.0).abs() < 1e-6 && mu.im == 0.0, "{mu:?}");
    }
    let mut prev = f64::INFINITY;
    for h in [5, 10, 20, 30] {
        let mut o = FrcOptions::new(&p, 0.3, 3.0);
        o.harmonics = Harmonics::Fixed(h);
        o.method = Some(SolverMethod::HarmonicBalance);
        let f = frequency_response(&p, &o).unwrap();
        let mut w: Vec<f64> = f.folds.iter().map(|e| e.point.omega).collect();
        w.sort_by(f64::total_cmp);
        let d = (w[0] - we[0]).abs().max((w[1] - we[1]).abs());
        eprintln!("H = {h}: folds {w:?}, exact {we:?}, max |Δ| {d:.2e}");
        assert!(d < prev, "H = {h}: {d} ≥ {prev}");
        prev = d;
    }
    assert!(prev < 1e-3, "{prev}");
}

/// The plain gear mesh (strutt_model::GearMesh) under the workspace RK4 locates the
/// stiffness jumps as switching functions: on a grid that does not align with them it
/// converges at fourth order to the exact orbit (spur pair at 1500 rpm, 3001 and 6002 steps
/// per period, end state after a long run): the error falls ≥ 10× per halving (16 expected)
/// or is at rounding, and is below 1e-9 at 6002 steps.
#[test]
fn gear_mesh_rk4_locates_stiffness_jumps() {
    let p = spur();
    let (r, _) =
        periodic_response_exact(&p, &NewtonOptions::default(), &FloquetOptions::default()).unwrap();
    let y0 = r.initial_state.unwrap();
    let mesh = strutt_model::GearMesh::new(p.clone());
    let err = |steps: usize| {
        let rk = Rk4::new(p.period() / steps as f64);
        let mut y = [y0[0] + 1e-3, y0[1]];
        let periods = ((25.0 / p.zeta) / p.period()).ceil() as usize;
        rk.integrate(&mesh, 0.0, &mut y, steps * periods, |_, _, _| {});
        (y[0] - y0[0]).abs().max((y[1] - y0[1]).abs())
    };
    let (e1, e2) = (err(3_001), err(6_002));
    eprintln!("GearMesh RK4 end-state error: {e1:.2e} {e2:.2e}");
    assert!(e2 < 1e-9, "{e1} {e2}");
    assert!(e1 / e2 >= 10.0 || e2 < 1e-13, "{e1} {e2}");
}

/// Mesh-force extrema of the exact orbit are located exactly (segment ends on each side of
/// every stiffness and contact switch, and the zeros of F' inside a segment), so they bound
/// and meet a dense sampling of the same exact orbit: with 2·10⁵ samples a period, F near a
/// smooth extremum is below it by O(h²) ≈ F''/2 (T/2·10⁵)² < 1e-9 (F'' is O(1) at these
/// frequencies in units of F̄), and near a jump (the maximum right after a stiffness rise)
/// by F' h ≲ 1e-4. Hence: no sample above the located max (to rounding, 1e-12) and the located
/// max within 1e-4 of the densest sample; the mean is the mean-force identity ⟨F⟩ = F̄
/// (the damping term averages to 0) to 1e-10. The old estimate, 512 equally spaced samples,
/// read F_max of the spur pair at 1500 rpm low by up to F' T/512.
#[test]
fn force_extrema_are_exact_on_the_piecewise_orbit() {
    for p in [
        spur_at_rpm(1500.0),
        spur_at_rpm(1801.0),
        impacting(0.9),
        impacting(1.2),
    ] {
        let (r, _) =
            periodic_response_exact(&p, &NewtonOptions::default(), &FloquetOptions::default())
                .unwrap();
        let y0 = r.initial_state.unwrap();
        let mesh = PiecewiseMesh::new(&p).unwrap();
        let n = 200_000;
        let pts = mesh.samples(p.omega, y0, n).unwrap();
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for s in &pts[..n] {
            let f = strutt_model::view::mesh_force(&p, p.omega * s[0], s[1], s[2]);
            lo = lo.min(f);
            hi = hi.max(f);
        }
        eprintln!(
            "Ω = {:.6}: located F ∈ [{:.12}, {:.12}], dense [{:.12}, {:.12}]",
            p.omega, r.force.min, r.force.max, lo, hi
        );
        assert!(hi <= r.force.max + 1e-12 && lo >= r.force.min - 1e-12);
        assert!(r.force.max - hi < 1e-4 && lo - r.force.min < 1e-4);
        if r.separated_fraction == 0.0 {
            assert!((r.force.mean - p.fbar).abs() < 1e-10 * p.fbar.abs().max(1.0));
        }
        assert_eq!(r.force.separation_fraction, r.separated_fraction);
    }
}
