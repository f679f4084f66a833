//! Issue 12: forced periodic response of the whole drive and pre-load sizing.
#![allow(clippy::needless_range_loop)] // per-mesh index loops mirror the formulas
use std::path::Path;
use strutt_model::drive::DriveModel;
use strutt_model::{DriveCase, MeshStiffness};
use strutt_ode::Rk4;
use strutt_sim::drive_forced::{
    PeriodicOptions, periodic_parts, periodic_parts_direct, static_forces,
};

fn shipped() -> DriveModel {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../reports/cases/dual_pinion.toml");
    DriveCase::load(&p).unwrap().unwrap().model
}

fn min_fb(model: &DriveModel, rpm: f64, opts: &PeriodicOptions) -> f64 {
    let pp = periodic_parts_direct(model, rpm, opts, model.preload_torque).unwrap();
    -pp.maximize(|p| -p.f0[1]).1
}

#[test]
fn statics_force_difference_and_release_load() {
    // docs/theory.md §5, both meshes in contact at mean stiffness: F_A − F_B = T_L / R_G and, for
    // symmetric chains, F_B = F_pre − T_L/(2 R_G), so mesh B opens at T_L = 2 R_G F_pre.
    // Exact linear algebra: 1e-10 relative.
    let m = shipped();
    let lin = strutt_sim::drive_forced::DriveLinear::new(&m, 60.0).unwrap();
    let f = static_forces(&lin, m.preload_torque);
    assert!(
        ((f[0] - f[1]) * m.r_g / m.load_torque - 1.0).abs() < 1e-10,
        "{f:?}"
    );
    let fpre = m.preload_torque / m.r_p;
    assert!((f[1] / (fpre - m.load_torque / (2.0 * m.r_g)) - 1.0).abs() < 1e-10);
    let mut m2 = m.clone();
    m2.load_torque = 2.0 * m.r_g * fpre;
    let lin2 = strutt_sim::drive_forced::DriveLinear::new(&m2, 60.0).unwrap();
    let f2 = static_forces(&lin2, m2.preload_torque);
    assert!(f2[1].abs() < 1e-10 * fpre, "{f2:?}");
}

#[test]
fn statics_asymmetric_chains() {
    // Asymmetric chains (different mesh stiffness and pinion inertia do not enter the
    // statics; different mesh stiffness does): with both in contact, F_A − F_B = T_L/R_G
    // still holds (bull-gear equilibrium) and the load splits by the chain compliances
    // λ_c = 1/k_m,c + r_p²/k_w: F_A = F_pre + T_L/R_G · λ_B/(λ_A+λ_B),
    // F_B = F_pre − T_L/R_G · λ_A/(λ_A+λ_B); mesh B opens at T_L = R_G F_pre (λ_A+λ_B)/λ_A.
    // (Derivation: φ_G moves by Δ, both chains are springs in series 1/λ_c to ground.)
    let mut m = shipped();
    if let Some(mb) = &mut m.meshes[1] {
        mb.stiffness_mean = 0.6e8;
    }
    let lin = strutt_sim::drive_forced::DriveLinear::new(&m, 60.0).unwrap();
    let f = static_forces(&lin, m.preload_torque);
    let kw = m.worm_stiffness;
    let lam = |k: f64| 1.0 / k + m.r_p * m.r_p / kw;
    let (la, lb) = (lam(1e8), lam(0.6e8));
    let fpre = m.preload_torque / m.r_p;
    let tl = m.load_torque / m.r_g;
    assert!(
        (f[0] / (fpre + tl * lb / (la + lb)) - 1.0).abs() < 1e-10,
        "{f:?}"
    );
    assert!(
        (f[1] / (fpre - tl * la / (la + lb)) - 1.0).abs() < 1e-10,
        "{f:?}"
    );
    let mut m2 = m.clone();
    m2.load_torque = m.r_g * fpre * (la + lb) / la;
    let lin2 = strutt_sim::drive_forced::DriveLinear::new(&m2, 60.0).unwrap();
    assert!(static_forces(&lin2, m2.preload_torque)[1].abs() < 1e-9 * fpre);
}

#[test]
fn superposition_preload_equals_direct_zero_crossing() {
    // The required pre-load from superposition, max_t[−F_B⁰/s_B], equals the pre-load at
    // which a direct periodic solve (forcing with that pre-load, one solve) has min F_B = 0:
    // secant iteration on direct solves; 1e-8 relative (issue 12).
    let mut m = shipped();
    m.load_torque = 2500.0; // the rated 1000 N m needs less than the shipped pre-load
    let opts = PeriodicOptions::default();
    for rpm in [20.0, 60.0, 140.0] {
        let pp = periodic_parts(&m, rpm, &opts).unwrap();
        let req = pp.required_preload();
        let t_req = req.force[1];
        assert!(t_req.is_finite() && t_req > 0.0);
        let g = |tp: f64| {
            // Direct: the pre-load enters the forcing of one periodic solve; min F_B.
            let pp = periodic_parts_direct(&m, rpm, &opts, tp).unwrap();
            -pp.maximize(|p| -p.f0[1]).1
        };
        let (mut a, mut b) = (0.5 * t_req, 1.5 * t_req);
        let (mut ga, mut gb) = (g(a), g(b));
        for _ in 0..40 {
            let c = b - gb * (b - a) / (gb - ga);
            a = b;
            ga = gb;
            b = c;
            gb = g(b);
            if (b - a).abs() <= 1e-14 * b {
                break;
            }
        }
        let rel = (b / t_req - 1.0).abs();
        eprintln!("rpm {rpm}: T_req = {t_req:.12e} N m, direct zero at {b:.12e}, rel {rel:.2e}");
        assert!(rel < 1e-8, "rpm {rpm}: {t_req} vs {b} ({rel:.2e})");
    }
}

#[test]
fn direct_preload_solve_matches_superposition_min_force() {
    // A periodic solve with the pre-load in the forcing (independent of the superposition
    // split) gives the same min F_B as F_B⁰ + T_pre s_B: linear, 1e-9 relative to F_pre.
    let m = shipped();
    let opts = PeriodicOptions::default();
    let pp = periodic_parts(&m, 60.0, &opts).unwrap();
    let sup = -pp.maximize(|p| -p.force(m.preload_torque)[1]).1;
    let direct = min_fb(&m, 60.0, &opts);
    let fpre = m.preload_torque / m.r_p;
    assert!((sup - direct).abs() < 1e-9 * fpre, "{sup} {direct}");
}

#[test]
fn periodic_solve_matches_long_rk4_run() {
    // y₀ = (I − Φ)⁻¹ y_p(T) against a long RK4 run from rest on the same grid: after the
    // transient has decayed (many periods) the Poincaré state equals y₀ to 1e-8 relative.
    let m = shipped();
    let opts = PeriodicOptions {
        steps: Some(4000),
        ..Default::default()
    };
    let rpm = 60.0;
    let pp = periodic_parts(&m, rpm, &opts).unwrap();
    let tp = m.preload_torque;
    let y_star: Vec<f64> = (0..6).map(|i| pp.y[0][i] * tp + pp.y[0][6 + i]).collect();
    // Long run of the full forced drive (pre-load in the forcing) with strutt_ode::Rk4.
    let sys = strutt_sim::drive_forced::FullLinear::new(&m, rpm, tp).unwrap();
    let t = pp.lin.period();
    let rk = Rk4::new(t / 4000.0);
    let mut y = [0.0; 6];
    let mut st = strutt_ode::StepStats::default();
    let periods = 400;
    for k in 0..periods * 4000 {
        rk.advance(&sys, k as f64 * rk.h, &mut y, &mut st);
    }
    let scale = y_star.iter().map(|v| v.abs()).fold(0.0, f64::max);
    let err = (0..6).map(|i| (y[i] - y_star[i]).abs()).fold(0.0, f64::max) / scale;
    eprintln!("long RK4 ({periods} periods) vs periodic solve: {err:.2e}");
    assert!(err < 1e-8, "{err:.2e}");
}

#[test]
fn rk4_grid_converges_at_fourth_order() {
    // min F_B and the required pre-load with n, 2n, 4n steps: the differences shrink by
    // ≈ 16 (order 4); with the default step the estimated error (Richardson) is < 1e-8
    // relative.
    let m = shipped();
    let rpm = 60.0;
    let val = |n: usize| {
        let pp = periodic_parts(
            &m,
            rpm,
            &PeriodicOptions {
                steps: Some(n),
                ..Default::default()
            },
        )
        .unwrap();
        pp.required_preload().force[1]
    };
    let (a, b, c) = (val(1000), val(2000), val(4000));
    let ratio = (a - b) / (b - c);
    eprintln!("required pre-load {a:.12e} {b:.12e} {c:.12e}, ratio {ratio:.2}");
    assert!((ratio - 16.0).abs() < 3.0, "ratio {ratio}");
    let d = periodic_parts(&m, rpm, &PeriodicOptions::default())
        .unwrap()
        .required_preload()
        .force[1];
    assert!(((d - c) / c).abs() < 1e-8, "{d} {c}");
}

#[test]
fn single_pinion_rectangular_mesh_runs() {
    // Rectangular stiffness (breaks on the grid) and a missing mesh B: the solve works and
    // the orbit closes (closure at rounding level, 1e-9).
    let mut m = shipped();
    for mm in m.meshes.iter_mut().flatten() {
        mm.shape = MeshStiffness::Rectangular {
            contact_ratio: 1.6,
            stiffness_ratio: 1.4,
            phase: 0.3,
        };
    }
    m.mesh_phase = 0.37;
    let pp = periodic_parts(&m, 50.0, &PeriodicOptions::default()).unwrap();
    assert!(pp.closure < 1e-9, "{}", pp.closure);
    let r = pp.response(m.preload_torque);
    assert!(r.force[1].min < r.force[1].mean && r.force[1].mean < r.force[1].max);
    let single = m.without_mesh_b();
    let pp = periodic_parts(&single, 50.0, &PeriodicOptions::default()).unwrap();
    assert!(pp.closure < 1e-9);
}

#[test]
fn low_speed_limit_is_the_static_release_load() {
    // Constant stiffness and no STE: the forcing is constant, the periodic response is the
    // static one at every speed, and the required pre-load is the static limit
    // 2 R_G F_pre = T_L, i.e. T_pre = r_p T_L / (2 R_G) (symmetric chains). 1e-9 relative.
    let mut m = shipped();
    for mm in m.meshes.iter_mut().flatten() {
        mm.shape = MeshStiffness::constant();
        mm.ste.clear();
    }
    let want = m.r_p * m.load_torque / (2.0 * m.r_g);
    for rpm in [2.0, 60.0] {
        let r = periodic_parts(&m, rpm, &PeriodicOptions::default())
            .unwrap()
            .required_preload();
        assert!(
            (r.force[1] / want - 1.0).abs() < 1e-9,
            "{} {want}",
            r.force[1]
        );
        assert!((r.required / want - 1.0).abs() < 1e-9);
    }
}

#[test]
fn sweep_step_agrees_with_default() {
    // The sweeps' step (h ω_max = 0.1) against the default (0.05): the required pre-load
    // and min F_B agree to 1e-8 relative at slow, middle and resonant speeds (order 4:
    // the difference is ≈ 15/16 of the sweep step's error).
    let m = shipped();
    for rpm in [5.0, 60.0, 160.0, 320.0] {
        let a = periodic_parts(&m, rpm, &PeriodicOptions::default()).unwrap();
        let b = periodic_parts(&m, rpm, &PeriodicOptions::sweep()).unwrap();
        let (ra, rb) = (a.required_preload().required, b.required_preload().required);
        eprintln!(
            "{rpm} rpm: {ra:.12e} {rb:.12e} rel {:.2e}",
            (ra / rb - 1.0).abs()
        );
        assert!((ra / rb - 1.0).abs() < 1e-8, "{rpm}: {ra} {rb}");
    }
}

#[test]
fn harmonic_balance_agrees_with_the_periodic_solve() {
    // Two independent methods: HB in the frequency domain (block-banded solve, truncation
    // < 1e-14) and the time-domain periodic solve (RK4, h ω_max = 0.05, error ≈ 1e-10).
    // Required pre-load and min/max F_A, F_B agree to 1e-8 relative, at slow, middle and
    // resonant speeds, for the shipped cosine mesh and a two-harmonic Fourier mesh with
    // mesh phase 0.3.
    let fourier = fourier_variant();
    for m in [shipped(), fourier] {
        for rpm in [5.0, 60.0, 160.0, 320.0] {
            let td = periodic_parts(&m, rpm, &PeriodicOptions::default()).unwrap();
            let hb = strutt_sim::drive_hb::hb_parts(&m, rpm).unwrap();
            let (qa, qb) = (td.required_preload(), hb.required_preload());
            let (a, b) = (qa.required, qb.required);
            let r = td.response(m.preload_torque);
            let f = hb.force_stats(m.preload_torque);
            let fpre = m.preload_torque / m.r_p;
            eprintln!(
                "{rpm} rpm: H = {}, required {a:.12e} / {b:.12e} ({:.1e}); min F_B {:.10e} / {:.10e}",
                hb.harmonics,
                (a / b - 1.0).abs(),
                r.force[1].min,
                f[1].min
            );
            // Both methods agree on feasibility; where a pre-load works, on both ends of the
            // feasible interval (an empty interval's ends are ratios at a zero of s_c: no
            // digits to compare).
            assert_eq!(qa.sufficient_exists, qb.sufficient_exists, "{rpm}");
            if qa.sufficient_exists {
                assert!((a / b - 1.0).abs() < 1e-8, "{rpm}: {a} {b}");
                assert_eq!(qa.upper.is_some(), qb.upper.is_some(), "{rpm}");
                if let (Some(ua), Some(ub)) = (qa.upper, qb.upper) {
                    // The upper end is a ratio at a small negative s_c: more sensitive to the
                    // RK4 error of the time-domain solve (measured 7.5e-8 at 160 rpm).
                    assert!((ua / ub - 1.0).abs() < 1e-6, "{rpm}: {ua} {ub}");
                }
            }
            for c in 0..2 {
                assert!((r.force[c].min - f[c].min).abs() < 1e-8 * fpre);
                assert!((r.force[c].max - f[c].max).abs() < 1e-8 * fpre);
                assert!((r.force[c].mean - f[c].mean).abs() < 1e-6 * fpre);
            }
        }
    }
}

#[test]
fn monodromy_spectral_radius_matches_drive_floquet() {
    // The periodic solve's monodromy (RK4, physical q, q') has the spectral radius of the
    // Floquet solver's (Taylor scheme, mass-normalised non-dimensional state): the same
    // multipliers in another basis. Gelfand estimate vs eigenvalues: 1e-8 relative.
    let m = shipped();
    for rpm in [60.0, 320.0] {
        let pp = periodic_parts(&m, rpm, &PeriodicOptions::default()).unwrap();
        let rho = strutt_sim::drive_forced::spectral_radius_bound(&pp.phi);
        let sys = m.system(m.scales().omega_from_rpm(rpm), [true, true]);
        let f =
            strutt_floquet::analyze_drive(&sys, &[], &strutt_floquet::FloquetOptions::default())
                .unwrap();
        eprintln!(
            "{rpm} rpm: ρ {rho:.12} vs Floquet {:.12}",
            f.spectral_radius
        );
        assert!((rho / f.spectral_radius - 1.0).abs() < 1e-8);
    }
}

/// The shipped drive with κ = 0.3 and damping ratios / 10 (mesh 0.005, worm 0.002): near
/// 2100 rpm (mesh frequency near the 863/872 Hz pinion pair) the response to the pre-load
/// changes sign over the period.
fn resonant_variant() -> DriveModel {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../reports/cases/dual_pinion.toml");
    let text = std::fs::read_to_string(&p)
        .unwrap()
        .replace("kappa = 0.1,", "kappa = 0.3,")
        .replace("mesh_damping_ratio = 0.05 ", "mesh_damping_ratio = 0.005")
        .replace("worm_damping_ratio = 0.02 ", "worm_damping_ratio = 0.002");
    let dir = std::env::temp_dir().join(format!("strutt-preload-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let f = dir.join("resonant.toml");
    std::fs::write(&f, text).unwrap();
    let m = DriveCase::load(&f).unwrap().unwrap().model;
    let _ = std::fs::remove_dir_all(&dir);
    m
}

#[test]
fn empty_feasible_interval_is_confirmed_by_direct_solves() {
    // Where s_c changes sign and F_c⁰ < 0 at its zero, F_c = F_c⁰ there whatever the
    // pre-load: the feasible interval is empty. Both the time-domain and the HB superposition
    // say so at 2100 rpm, and direct periodic solves at pre-loads from 0 to 1e6 N m all have
    // a mesh force below zero somewhere in the period.
    let m = resonant_variant();
    let rpm = 2100.0;
    let pp = periodic_parts(&m, rpm, &PeriodicOptions::sweep()).unwrap();
    let q = pp.required_preload();
    let h = strutt_sim::drive_hb::hb_parts(&m, rpm)
        .unwrap()
        .required_preload();
    eprintln!(
        "2100 rpm: time domain feasible {} (upper {:?}), HB feasible {}",
        q.sufficient_exists, q.upper, h.sufficient_exists
    );
    assert!(!q.sufficient_exists && !h.sufficient_exists);
    assert!(q.upper.is_some());
    for tp in [0.0, 10.0, 100.0, 1e3, 1e4, 1e5, 1e6] {
        let d = periodic_parts_direct(&m, rpm, &PeriodicOptions::sweep(), tp).unwrap();
        let minf = (0..2)
            .map(|c| {
                d.parts
                    .iter()
                    .map(|p| p.f0[c])
                    .fold(f64::INFINITY, f64::min)
            })
            .fold(f64::INFINITY, f64::min);
        assert!(minf < 0.0, "pre-load {tp}: min force {minf}");
    }
}

/// The shipped drive with a two-harmonic Fourier mesh (0.08, 0.03), a second STE harmonic and
/// mesh phase 0.3.
fn fourier_variant() -> DriveModel {
    let mut fourier = shipped();
    for mm in fourier.meshes.iter_mut().flatten() {
        mm.shape = MeshStiffness::Fourier {
            harmonics: vec![
                strutt_model::Harmonic {
                    order: 1,
                    amplitude: 0.08,
                    phase: 0.4,
                },
                strutt_model::Harmonic {
                    order: 2,
                    amplitude: 0.03,
                    phase: -1.0,
                },
            ],
        };
        mm.ste.push(strutt_model::Harmonic {
            order: 2,
            amplitude: 1e-6,
            phase: 0.7,
        });
    }
    fourier.mesh_phase = 0.3;
    fourier
}

#[test]
fn feasible_interval_ends_by_direct_solves() {
    // The Fourier variant at 160 rpm: the response to the pre-load is negative somewhere in
    // the period, so the feasible pre-loads form a bounded interval [L, U]. Direct periodic
    // solves (the pre-load in the forcing, one solve each) at the two ends have min force 0
    // on the binding mesh — |min F| ≤ 1e-8 × max |F| at that pre-load — and the force turns
    // negative just outside (L(1 − 1e-6), U(1 + 1e-6)) and stays positive inside.
    let m = fourier_variant();
    let rpm = 160.0;
    let opts = PeriodicOptions {
        wh: 0.02,
        steps: None,
    };
    let q = periodic_parts(&m, rpm, &opts).unwrap().required_preload();
    let u = q.upper.expect("bounded interval at 160 rpm");
    let (uc, ucrit) = q.upper_binding.unwrap();
    eprintln!(
        "160 rpm: feasible [{:.9e}, {:.9e}] N m (lower: mesh {} {:?}; upper: mesh {uc} {ucrit:?})",
        q.required, u, q.binding_mesh, q.binding
    );
    assert!(q.sufficient_exists && q.required < u);
    assert_eq!(q.binding, strutt_sim::drive_forced::Criterion::Force);
    assert_eq!(ucrit, strutt_sim::drive_forced::Criterion::Force);
    let min_max = |tp: f64, c: usize| {
        let d = periodic_parts_direct(&m, rpm, &opts, tp).unwrap();
        let mn = -d.maximize(|p| -p.f0[c]).1;
        let mx = d.maximize(|p| p.f0[c].abs()).1;
        (mn, mx)
    };
    for (tp, c, out) in [
        (q.required, q.binding_mesh, 1.0 - 1e-6),
        (u, uc, 1.0 + 1e-6),
    ] {
        let (mn, mx) = min_max(tp, c);
        eprintln!(
            "  direct solve at {tp:.9e}: min F_{c} = {mn:.3e} N (max |F| {mx:.3e} N, rel {:.1e})",
            mn.abs() / mx
        );
        assert!(mn.abs() <= 1e-8 * mx, "{tp}: {mn} vs {mx}");
        assert!(min_max(tp * out, c).0 < 0.0);
    }
    let mid = 0.5 * (q.required + u);
    for c in 0..2 {
        assert!(min_max(mid, c).0 > 0.0);
    }
}
