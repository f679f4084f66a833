//! Simulation and metrics against closed forms and identities.
use strutt_model::oracle::constant_response;
use strutt_model::{MeshStiffness, Params};
use strutt_sim::{SimOptions, simulate};

#[test]
fn kappa_zero_matches_closed_form_with_fine_step() {
    // Issue 2: 1e-8 relative with a fine step. With the default 200 steps per natural period
    // the error over the ~60 natural periods of the default horizon is ≈ 2e-8; with 800
    // steps per natural period the h⁴ law predicts ≈ 1e-10, so 1e-8 has a 100× margin.
    let mut p = Params::article_baseline();
    p.stiffness = MeshStiffness::constant();
    p.omega = 0.35;
    let fine = SimOptions {
        step: Some(2.0 * std::f64::consts::PI / 800.0),
        ..Default::default()
    };
    let sim = simulate(&p, &fine).unwrap();
    let h = &sim.history;
    let scale = h.x.iter().fold(0.0f64, |a, &b| a.max(b.abs()));
    let mut worst = 0.0f64;
    for k in (0..h.x.len()).step_by(97) {
        let e = constant_response(&p, [0.0, 0.0], h.tau[k]);
        worst = worst.max((h.x[k] - e[0]).abs() / scale);
    }
    assert!(worst < 1e-8, "max relative error {worst}");
}

#[test]
fn mean_force_identity_on_steady_period() {
    // ⟨k f(x)⟩ = F̄ over a period of the periodic steady state. The residual is limited by
    // the remaining transient (e^{−ζτ} decayed to 1e-8) and the trapezoid sum (spectral for
    // smooth periodic data): require 1e-7 for b = 0; with backlash the kinks make the sum
    // only O(h²) accurate, so require 1e-4.
    let mut p = Params::article_baseline();
    p.omega = 0.6;
    p.stiffness = MeshStiffness::Cosine {
        kappa: 0.2,
        phase: 0.3,
    };
    let sim = simulate(&p, &SimOptions::default()).unwrap();
    assert!(sim.metrics.settled);
    assert!(
        sim.metrics.mean_force_residual < 1e-7,
        "{}",
        sim.metrics.mean_force_residual
    );
    let mut q = p.clone();
    q.fbar = 0.1;
    q.ste[0].amplitude = 0.05;
    q.backlash = 1.0;
    q.omega = 1.3;
    let sim = simulate(&q, &SimOptions::default()).unwrap();
    assert!(
        sim.metrics.mean_force_residual < 1e-4,
        "{}",
        sim.metrics.mean_force_residual
    );
}

#[test]
fn settling_time_follows_the_damping_envelope() {
    // κ = 0: the transient is the free vibration with envelope A₀ e^{−ζτ}; the settling time
    // for threshold f·pp must lie within one natural period (2π) of ln(A₀/(f·pp))/ζ
    // (A₀ estimated from the initial offset from the periodic orbit; the cosine factor of
    // the free vibration can end the exceedance up to a period earlier).
    let mut p = Params::article_baseline();
    p.stiffness = MeshStiffness::constant();
    p.omega = 0.5;
    p.fbar = 10.0;
    p.ste[0].amplitude = 4.0;
    let sim = simulate(&p, &SimOptions::default()).unwrap();
    let m = &sim.metrics;
    let ts = m.settling_time.expect("settled");
    let pp = m.steady.peak_to_peak;
    // initial offset: x(0) − x_p(0) = −x_p(0), x'(0) − x_p'(0) = −x_p'(0)
    let xp0 = constant_response(&p, [0.0, 0.0], 1e4 * p.period());
    let a0 = (xp0[0].powi(2)
        + ((xp0[1] + p.zeta * xp0[0]) / (1.0 - p.zeta.powi(2)).sqrt()).powi(2))
    .sqrt();
    let predicted = (a0 / (m.settle_fraction * pp)).ln() / p.zeta;
    assert!(
        (ts - predicted).abs() < 2.0 * std::f64::consts::PI + 1.0,
        "ts {ts} predicted {predicted}"
    );
    assert!(ts <= predicted + 1.0);
}

#[test]
fn harmonics_reconstruct_the_steady_period() {
    // The DFT of the last period reconstructs it: Σ of harmonics 0..10 vs samples,
    // residual bounded by the neglected harmonics (> 10) of the response (tiny for
    // κ = 0.1 at Ω = 0.8: the k-th harmonic falls like (κ/2)^k).
    let mut p = Params::article_baseline();
    p.omega = 0.8;
    p.fbar = 1.0;
    p.ste[0].amplitude = 0.3;
    let sim = simulate(&p, &SimOptions::default()).unwrap();
    let h = &sim.history;
    let m = h.steps_per_period;
    let n = h.x.len() - 1;
    let mut worst = 0.0f64;
    for i in (0..m).step_by(7) {
        let tau = h.tau[n - m + i] - h.tau[n - m];
        let mut s = 0.0;
        for hh in &sim.metrics.harmonics {
            s += hh.amplitude * (hh.order as f64 * p.omega * tau + hh.phase).cos();
        }
        worst = worst.max((s - h.x[n - m + i]).abs());
    }
    assert!(worst < 1e-8 * sim.metrics.steady.max.abs(), "{worst}");
}

#[test]
fn bad_options_are_rejected() {
    let p = Params::article_baseline();
    let e = simulate(
        &p,
        &SimOptions {
            step: Some(-1.0),
            ..Default::default()
        },
    )
    .unwrap_err();
    assert!(e.to_string().contains("step"));
    let e = simulate(
        &p,
        &SimOptions {
            tau_end: Some(f64::NAN),
            ..Default::default()
        },
    )
    .unwrap_err();
    assert!(e.to_string().contains("tau_end"));
    let e = simulate(
        &p,
        &SimOptions {
            step: Some(1e-9),
            tau_end: Some(1e6),
            ..Default::default()
        },
    )
    .unwrap_err();
    assert!(e.to_string().contains("too long"));
}
