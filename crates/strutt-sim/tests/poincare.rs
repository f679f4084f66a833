//! Periodicity detection on constructed signals with known periods (issue 5).
//!
//! The signals are continuous functions of t (in excitation periods), sampled densely for the
//! orbit scale and at integer t for the Poincaré points, as the sweeps do.

use std::f64::consts::PI;
use strutt_sim::poincare::{Periodicity, PeriodicityOptions, detect_period, orbit_scale};

/// Dense samples per period for the orbit scale.
const DENSE: usize = 64;

fn section(f: impl Fn(f64) -> [f64; 2], periods: usize) -> (Vec<[f64; 2]>, [f64; 2]) {
    let pts: Vec<[f64; 2]> = (0..=periods).map(|j| f(j as f64)).collect();
    let dense: Vec<[f64; 2]> = (0..=periods * DENSE)
        .map(|i| f(i as f64 / DENSE as f64))
        .collect();
    (pts, orbit_scale(&dense))
}

/// x = cos 2πt + a₂ cos πt + a₄ cos(πt/2) (+ the derivative as the velocity).
fn signal(a2: f64, a4: f64) -> impl Fn(f64) -> [f64; 2] {
    move |t| {
        [
            (2.0 * PI * t).cos() + a2 * (PI * t).cos() + a4 * (0.5 * PI * t).cos(),
            -2.0 * PI * (2.0 * PI * t).sin()
                - a2 * PI * (PI * t).sin()
                - a4 * 0.5 * PI * (0.5 * PI * t).sin(),
        ]
    }
}

#[test]
fn period_one_two_four() {
    let o = PeriodicityOptions::default();
    for (a2, a4, expect) in [(0.0, 0.0, 1), (0.3, 0.0, 2), (0.3, 0.1, 4)] {
        let (pts, scale) = section(signal(a2, a4), 64);
        let r = detect_period(&pts, scale, &o);
        assert_eq!(r.period(), Some(expect), "a2 = {a2}, a4 = {a4}: {r:?}");
        // Exact signals repeat to rounding (relative 1e-15 of the peak-to-peak).
        assert!(r.residual() < 1e-13, "{r:?}");
    }
}

#[test]
fn period_three_is_found_too() {
    let f = |t: f64| [(2.0 * PI * t / 3.0).cos(), 0.0];
    let (pts, scale) = section(f, 30);
    assert_eq!(
        detect_period(&pts, scale, &PeriodicityOptions::default()).period(),
        Some(3)
    );
}

#[test]
fn quasi_periodic_is_not_periodic() {
    // Incommensurate frequency (golden ratio): no period up to 16 within 64 periods. The
    // closest return of {jφ} mod 1 for k ≤ 16 is |13φ − 8|... ≈ 0.034 of a cycle, far above
    // the 1e-6 tolerance.
    let phi = 0.5 * (1.0 + 5f64.sqrt());
    let f = move |t: f64| {
        let a = 2.0 * PI * phi * t;
        [
            a.cos() + 0.5 * (2.0 * PI * t).cos(),
            -2.0 * PI * phi * a.sin(),
        ]
    };
    let (pts, scale) = section(f, 64);
    let r = detect_period(&pts, scale, &PeriodicityOptions::default());
    assert_eq!(r.period(), None, "{r:?}");
    assert!(matches!(r, Periodicity::NotPeriodic { residual } if residual > 1e-2));
}

#[test]
fn tolerance_is_relative_to_the_orbit_size() {
    // Period 2 with a difference of 1e-7 of the peak-to-peak between alternate points:
    // period 1 at tolerance 1e-6, period 2 at 1e-8. Same answer at any overall scale.
    for scale_factor in [1e-6, 1.0, 1e6] {
        let f = move |t: f64| {
            let x = (2.0 * PI * t).cos() + 1e-7 * (PI * t).cos();
            [scale_factor * x, 0.0]
        };
        let (pts, scale) = section(f, 32);
        let loose = PeriodicityOptions::default();
        let tight = PeriodicityOptions {
            tolerance: 1e-8,
            ..loose
        };
        assert_eq!(detect_period(&pts, scale, &loose).period(), Some(1));
        assert_eq!(detect_period(&pts, scale, &tight).period(), Some(2));
    }
}

#[test]
fn decaying_transient_is_not_periodic_until_it_has_decayed() {
    // Period-1 orbit plus a transient decaying by 0.5 per period from 1e-2: the points
    // repeat to 1e-6 only once 1e-2 · 0.5^j ≲ 1e-6 · peak-to-peak (j ≈ 15).
    let f = |t: f64| [(2.0 * PI * t).cos() + 1e-2 * 0.5f64.powf(t), 0.0];
    let (pts, scale) = section(f, 48);
    let o = PeriodicityOptions {
        max_period: 4,
        ..Default::default()
    };
    assert_eq!(detect_period(&pts[..8], scale, &o).period(), None);
    assert_eq!(detect_period(&pts[24..], scale, &o).period(), Some(1));
}
