//! The tongue labels, tips and edges of `strutt margin` against a brute-force Floquet scan.
//!
//! Case: a robot-joint spur pair 17/136 (module 3, rectangular mesh ε_α = 1.55, 25 %
//! peak-to-peak, ζ = 0.04, 20–1000 rpm). Near the top of its variation axis (181.8 %, where
//! the single-contact stiffness reaches 0) the tongues 24–30 open within 0.3 % of each other
//! and move by several per cent in Ω per per cent of variation; the tracer once followed
//! tongue 28 into the valley of tongue 26 and reported n = 26's tip for both.
//!
//! The oracle is independent of the tracer: the full Floquet verdict
//! (`strutt_floquet::analyze`, not the tracer's boundary function) on a fine Ω scan, and the
//! order of an unstable point from the zeros of the damped mesh x'' + 2ζx' + k(Ωτ)x = 0
//! integrated here by a plain RK4 loop on a uniform grid (not the tracer's exact-piece
//! count of the Hill equation): inside tongue n every solution has n ± 1/M zeros per period
//! averaged over M periods (Sturm oscillation), so round(zeros / M) is n.

use strutt_floquet::{FloquetOptions, Instability, Verdict, analyze};
use strutt_model::case::CaseFile;
use strutt_model::stiffness::MeshStiffness;
use strutt_model::{Case, Params};
use strutt_report::margin::{MarginReport, margin_check};

const CONTACT_RATIO: f64 = 1.55;

fn joint(variation_pp: f64) -> Case {
    let text = format!(
        r#"
name = "joint_labels"
[gear]
pinion_teeth = 17
gear_teeth = 136
module_mm = 3.0
pinion_inertia = 5.0e-4
gear_inertia = 0.2
stiffness = {{ kind = "rectangular", contact_ratio = {CONTACT_RATIO}, variation_pp = {variation_pp} }}
damping_ratio = 0.04
torque = 60.0
pinion_speed_rpm = 500.0
[gear.iso6336]
face_width_mm = 20.0
[margin]
rpm_range = [20.0, 1000.0]
"#
    );
    Case::from_file(CaseFile::from_toml(&text).unwrap(), "joint_labels").unwrap()
}

/// The stability parameters at peak-to-peak variation `y` (the README's rectangular wave
/// in a designer's terms: r = (1 − y(ε − 1)) / (1 + y(2 − ε))) and Ω.
fn at(case: &Case, y: f64, omega: f64) -> Params {
    let e = CONTACT_RATIO;
    let mut p = case.params.clone();
    p.fbar = 0.0;
    p.ste.clear();
    p.backlash = 0.0;
    p.stiffness = MeshStiffness::Rectangular {
        contact_ratio: e,
        stiffness_ratio: (1.0 - y * (e - 1.0)) / (1.0 + y * (2.0 - e)),
        phase: 0.0,
    };
    p.omega = omega;
    p
}

fn own_type(n: u32) -> Instability {
    if n % 2 == 1 {
        Instability::Flip
    } else {
        Instability::Divergence
    }
}

fn unstable_own(p: &Params, n: u32) -> bool {
    let r = analyze(p, &FloquetOptions::default()).unwrap();
    r.verdict == Verdict::Unstable && r.instability == Some(own_type(n))
}

/// Periods of the zero count.
const COUNT_PERIODS: usize = 8;
/// RK4 steps per period (h ≈ 0.01 at Ω = 0.05: far below the zero spacing π/√k_d ≈ 2.3).
const STEPS_PER_PERIOD: usize = 12_000;

/// round(zeros of x over M periods / M) for x'' + 2ζx' + k(Ωτ) x = 0 from (1, 0).
fn zero_count_order(p: &Params) -> u32 {
    let t = 2.0 * std::f64::consts::PI / p.omega;
    let h = t / STEPS_PER_PERIOD as f64;
    let f = |tau: f64, x: f64, v: f64| (v, -2.0 * p.zeta * v - p.stiffness.eval(p.omega * tau) * x);
    let (mut x, mut v) = (1.0_f64, 0.0_f64);
    let mut zeros = 0;
    for i in 0..COUNT_PERIODS * STEPS_PER_PERIOD {
        let tau = i as f64 * h;
        let k1 = f(tau, x, v);
        let k2 = f(tau + 0.5 * h, x + 0.5 * h * k1.0, v + 0.5 * h * k1.1);
        let k3 = f(tau + 0.5 * h, x + 0.5 * h * k2.0, v + 0.5 * h * k2.1);
        let k4 = f(tau + h, x + h * k3.0, v + h * k3.1);
        let xn = x + h / 6.0 * (k1.0 + 2.0 * k2.0 + 2.0 * k3.0 + k4.0);
        let vn = v + h / 6.0 * (k1.1 + 2.0 * k2.1 + 2.0 * k3.1 + k4.1);
        if (xn < 0.0) != (x < 0.0) {
            zeros += 1;
        }
        let s = xn.abs().max(vn.abs());
        (x, v) = (xn / s, vn / s);
    }
    (zeros as f64 / COUNT_PERIODS as f64).round() as u32
}

/// Variation step above and below a tip for the scan (peak-to-peak units; the trace
/// tolerance is far smaller, and the tongue 1e-4 above its tip is still wider than the scan
/// spacing below).
const TIP_DY: f64 = 1e-4;
/// Scan half-width around a tip, as a fraction of Ω*/n (the neighbouring tongues of the
/// same parity sit ≈ 2 Ω*/n away, those of the other parity ≈ Ω*/n).
const SCAN_HALF: f64 = 0.4;
const SCAN_POINTS: usize = 801;

fn check_tips(case: &Case, m: &MarginReport) {
    assert!(!m.critical.is_empty());
    for c in &m.critical {
        let n = c.order;
        let (w, y) = (c.omega, c.critical);
        // The label at the tip itself: the zone of tongue n.
        assert_eq!(
            zero_count_order(&at(case, y, w)),
            n,
            "tongue {n}: its tip Ω = {w}, Δk_pp = {y} lies in another tongue's zone"
        );
        let d = SCAN_HALF * w / n as f64;
        let scan = |yy: f64| -> Vec<f64> {
            (0..SCAN_POINTS)
                .map(|i| w - d + 2.0 * d * i as f64 / (SCAN_POINTS - 1) as f64)
                .filter(|&om| unstable_own(&at(case, yy, om), n))
                .collect()
        };
        // Just above the tip the scan finds tongue n's type unstable next to Ω*, and the
        // unstable point nearest Ω* is of tongue n; just below, nothing of that type.
        let above = scan(y + TIP_DY);
        let near = above
            .iter()
            .copied()
            .min_by(|a, b| (a - w).abs().total_cmp(&(b - w).abs()))
            .unwrap_or_else(|| panic!("tongue {n}: stable around Ω* = {w} at Δk_pp* + {TIP_DY}"));
        assert!(
            (near - w).abs() < 0.05 * d,
            "tongue {n}: nearest unstable Ω {near} far from the tip {w}"
        );
        assert_eq!(
            zero_count_order(&at(case, y + TIP_DY, near)),
            n,
            "tongue {n}"
        );
        let below = scan(y - TIP_DY);
        assert!(
            below.is_empty(),
            "tongue {n}: unstable at Δk_pp* − {TIP_DY} near Ω* = {w}: {below:?}"
        );
    }
    // Two tongues never share a tip.
    for (i, a) in m.critical.iter().enumerate() {
        for b in &m.critical[i + 1..] {
            assert!(
                (a.omega - b.omega).abs() > 1e-6 * a.omega,
                "tongues {} and {} share the tip Ω = {}",
                a.order,
                b.order,
                a.omega
            );
        }
    }
    // The per-tongue list shows the same tips.
    for t in &m.tongues {
        let c = m.critical.iter().find(|c| c.order == t.order);
        assert_eq!(t.tip_omega, c.map(|c| c.omega), "tongue {}", t.order);
        assert_eq!(t.critical, c.map(|c| c.critical), "tongue {}", t.order);
    }
}

/// Tips and labels at the case variation (25 %, every tongue closed), including the
/// crowded tongues 24–30 that open within 0.3 % of the top of the axis.
#[test]
fn margin_tips_and_labels_against_a_floquet_scan() {
    let case = joint(25.0);
    let m = margin_check(&case).unwrap();
    let orders: Vec<u32> = m.critical.iter().map(|c| c.order).collect();
    for n in 24..=30 {
        assert!(orders.contains(&n), "tongue {n} not traced: {orders:?}");
    }
    check_tips(&case, &m);
}

/// Relative offset of the edge probes (the trace tolerance is ~1e-10 in Ω).
const EDGE_DELTA: f64 = 1e-7;

/// At a variation where the crowded tongues are open (181.75 %, 0.07 % below the top), each
/// open tongue's edges [l, r]: unstable of its type just inside both, not just outside, and the
/// middle of [l, r] belongs to tongue n.
#[test]
fn margin_open_tongue_edges_against_a_floquet_scan() {
    let y = 1.8175;
    let case = joint(100.0 * y);
    let m = margin_check(&case).unwrap();
    assert!(m.open_tongues.len() >= 3, "{:?}", m.open_tongues);
    for t in &m.open_tongues {
        let n = t.order;
        let [l, r] = t.omega;
        assert!(l < r, "tongue {n}: edges {l}, {r}");
        for (inside, outside) in [
            (l * (1.0 + EDGE_DELTA), l * (1.0 - EDGE_DELTA)),
            (r * (1.0 - EDGE_DELTA), r * (1.0 + EDGE_DELTA)),
        ] {
            assert!(
                unstable_own(&at(&case, y, inside), n),
                "tongue {n}: stable just inside {inside}"
            );
            assert!(
                !unstable_own(&at(&case, y, outside), n),
                "tongue {n}: unstable just outside {outside}"
            );
        }
        assert_eq!(
            zero_count_order(&at(&case, y, 0.5 * (l + r))),
            n,
            "tongue {n} at [{l}, {r}]"
        );
    }
    check_tips(&case, &m);
}
