//! RK4 order and accuracy against closed forms.
use strutt_model::oracle::constant_response;
use strutt_model::{GearMesh, MeshStiffness, Params, System};
use strutt_ode::Rk4;

fn run(sys: &GearMesh, h: f64, t_end: f64, y0: [f64; 2]) -> [f64; 2] {
    let n = (t_end / h).round() as usize;
    let mut y = y0;
    Rk4::new(h).integrate(sys, 0.0, &mut y, n, |_, _, _| {});
    y
}

fn forced_constant() -> Params {
    let mut p = Params::article_baseline();
    p.stiffness = MeshStiffness::constant();
    p.omega = 0.7;
    p.fbar = 1.0;
    p.ste[0].amplitude = 0.5;
    p
}

#[test]
fn matches_closed_form_kappa_zero() {
    // κ = 0: exact response known (oracle). With h = T/4000 the RK4 global error is
    // ~ C h⁴ ≈ 1e-11 of the amplitude; require 1e-8 relative to max |x| (issue 2).
    let p = forced_constant();
    let sys = GearMesh::new(p.clone());
    let t_end = 5.0 * p.period();
    let h = p.period() / 4000.0;
    let y = run(&sys, h, t_end, [0.0, 0.0]);
    let exact = constant_response(&p, [0.0, 0.0], t_end);
    let scale = (0..1000)
        .map(|i| constant_response(&p, [0.0, 0.0], t_end * i as f64 / 1000.0)[0].abs())
        .fold(0.0, f64::max);
    assert!(
        (y[0] - exact[0]).abs() / scale < 1e-8,
        "{} vs {}",
        y[0],
        exact[0]
    );
}

/// Observed order from three step sizes h, h/2, h/4 against a reference at h/64.
fn observed_order(sys: &GearMesh, h: f64, t_end: f64, y0: [f64; 2]) -> f64 {
    let r = run(sys, h / 64.0, t_end, y0);
    let e1 = (run(sys, h, t_end, y0)[0] - r[0]).abs();
    let e2 = (run(sys, h / 2.0, t_end, y0)[0] - r[0]).abs();
    (e1 / e2).log2()
}

#[test]
fn order_four_smooth() {
    // Issue 2: observed order 4 ± 0.2 on halving the step.
    let mut p = Params::article_baseline();
    p.omega = 0.8;
    p.stiffness = MeshStiffness::Cosine {
        kappa: 0.3,
        phase: 0.2,
    };
    p.ste[0].amplitude = 0.4;
    p.fbar = 1.0;
    let sys = GearMesh::new(p.clone());
    let q = observed_order(&sys, p.period() / 64.0, 3.0 * p.period(), [0.0, 0.0]);
    assert!((q - 4.0).abs() < 0.2, "order {q}");
}

#[test]
fn order_four_with_backlash_kinks() {
    // Backlash b = 1 with forcing large enough to lose contact: many kink crossings.
    // Without kink location the order drops to about 2; with it, 4 ± 0.2.
    let mut p = Params::article_baseline();
    p.omega = 0.9;
    p.zeta = 0.05;
    p.stiffness = MeshStiffness::Cosine {
        kappa: 0.2,
        phase: 0.0,
    };
    p.fbar = 0.1;
    p.ste[0].amplitude = 1.5;
    p.backlash = 1.0;
    let sys = GearMesh::new(p.clone());
    let t_end = 4.0 * p.period();
    let y0 = [0.0, 0.0];
    // the trajectory really crosses the kinks
    let mut y = y0;
    let st = Rk4::new(p.period() / 256.0).integrate(&sys, 0.0, &mut y, 1024, |_, _, _| {});
    assert!(st.crossings >= 4, "crossings {}", st.crossings);
    let q = observed_order(&sys, p.period() / 128.0, t_end, y0);
    assert!((q - 4.0).abs() < 0.2, "order with kink location {q}");
    // Without kink location the error is erratic and converges more slowly: the
    // least-squares order over 5 halvings is visibly below 4 (shows the test can fail).
    let plain = |h: f64| {
        let n = (t_end / h).round() as usize;
        let mut y = y0;
        Rk4 {
            h,
            locate_kinks: false,
        }
        .integrate(&sys, 0.0, &mut y, n, |_, _, _| {});
        y
    };
    let h0 = p.period() / 128.0;
    let r = run(&sys, h0 / 256.0, t_end, y0);
    let pts: Vec<(f64, f64)> = (0..5)
        .map(|k| {
            let h = h0 / 2f64.powi(k);
            (h.ln(), (plain(h)[0] - r[0]).abs().ln())
        })
        .collect();
    let n = pts.len() as f64;
    let (sx, sy) = pts.iter().fold((0.0, 0.0), |a, p| (a.0 + p.0, a.1 + p.1));
    let (mx, my) = (sx / n, sy / n);
    let slope = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum::<f64>()
        / pts.iter().map(|p| (p.0 - mx).powi(2)).sum::<f64>();
    assert!(slope < 3.5, "plain RK4 order with kinks {slope}");
    let _ = sys.switch_count();
}
