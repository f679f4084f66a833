//! The located extrema of the exact piecewise flow (x, x' and the mesh force) against a dense
//! sampling of the same exact orbit, refined by an independent derivative-free search.
//!
//! The located values come from the segment ends (each side of every stiffness and contact
//! switch) and the zeros of q' found by Newton on the closed form. The reference: 2·10⁵
//! equally spaced samples a period; every sample that is a local maximum (minimum) of the
//! samples near the top (bottom) is refined by golden-section search on the flow evaluated
//! at arbitrary times (no derivative, no root finding). Hence two checks:
//! - no sample beyond the located extremum by more than rounding (`ROUNDING`, relative to the
//!   quantity's scale: the flow is a few closed-form exponentials from the segment start);
//! - the refined extremum equals the located one to `AGREEMENT` (golden section converges to
//!   rounding in the value, at a smooth extremum as at a corner of x' or a jump of F).
//!
//! Speeds from 10 to 3000 rpm on the spur case: at 20 rpm a mesh period holds ≈ 138 natural
//! periods of free ringing after each stiffness jump, which the former search (sub-intervals
//! of 4 in τ, longer than half a ringing period) stepped over: DTE max 3.0977 against 3.1279.

use std::f64::consts::PI;
use strutt_floquet::FloquetOptions;
use strutt_hb::balance::NewtonOptions;
use strutt_hb::piecewise::{PiecewiseMesh, periodic_response_exact};
use strutt_model::{Case, Harmonic, MeshStiffness, Params};

/// Samples a period of the reference.
const SAMPLES: usize = 200_000;
/// Rounding allowance of a sample beyond the located extremum, relative to 1 + |q|.
const ROUNDING: f64 = 1e-12;
/// Agreement of the refined sample extremum with the located one, relative to 1 + |q|.
const AGREEMENT: f64 = 1e-9;
/// Sample local extrema within this fraction of the range of the top are refined (the
/// sampling error ½ q'' δ² is far below it, so the true extremum's neighbourhood is among them).
const CANDIDATE_BAND: f64 = 1e-3;
/// Golden-section iterations (0.618¹⁶⁰ shrinks any bracket below rounding).
const GOLDEN_ITERATIONS: usize = 160;

fn spur_at_rpm(rpm: f64) -> Params {
    let p = Case::load(std::path::Path::new("../../reports/cases/spur_19_87.toml"))
        .expect("spur_19_87 case")
        .params;
    // Ω is proportional to rpm; 1500 rpm is the case's.
    let w = p.omega * rpm / 1500.0;
    p.with_omega(w)
}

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

/// The three quantities at (τ, x, x').
fn quantities(p: &Params, tau: f64, y: [f64; 2]) -> [f64; 3] {
    [
        y[0],
        y[1],
        strutt_model::view::mesh_force(p, p.omega * tau, y[0], y[1]),
    ]
}

/// Largest value of quantity `i` (times `sign`) near τ = `t` by golden section on [t − h, t + h].
fn golden(
    mesh: &PiecewiseMesh,
    p: &Params,
    y0: [f64; 2],
    i: usize,
    sign: f64,
    t: f64,
    h: f64,
) -> f64 {
    let f = |tau: f64| {
        let y = mesh.states_at(p.omega, y0, &[tau]).unwrap()[0];
        sign * quantities(p, tau, y)[i]
    };
    let g = 0.5 * (5f64.sqrt() - 1.0);
    let (mut a, mut b) = (t - h, t + h);
    let (mut c, mut d) = (b - g * (b - a), a + g * (b - a));
    let (mut fc, mut fd) = (f(c), f(d));
    let mut best = f(t).max(fc).max(fd);
    for _ in 0..GOLDEN_ITERATIONS {
        if fc > fd {
            b = d;
            d = c;
            fd = fc;
            c = b - g * (b - a);
            fc = f(c);
        } else {
            a = c;
            c = d;
            fc = fd;
            d = a + g * (b - a);
            fd = f(d);
        }
        best = best.max(fc).max(fd);
        if b - a <= f64::EPSILON * t.abs().max(1.0) {
            break;
        }
    }
    best
}

struct Report {
    worst_excess: f64,
    worst_disagreement: f64,
}

/// Compares the located extrema of the orbit of `p` with the refined dense samples.
fn check(p: &Params, label: &str, rep: &mut Report) {
    let (r, _) = periodic_response_exact(p, &NewtonOptions::default(), &FloquetOptions::default())
        .unwrap_or_else(|e| panic!("{label}: {e}"));
    let y0 = r.initial_state.unwrap();
    let mesh = PiecewiseMesh::new(p).unwrap();
    let pts = mesh.samples(p.omega, y0, SAMPLES).unwrap();
    let period = 2.0 * PI / p.omega;
    let dt = period / SAMPLES as f64;
    let located = [
        [r.min, r.max],
        [r.velocity_min, r.velocity_max],
        [r.force.min, r.force.max],
    ];
    let names = ["x", "x'", "F"];
    for i in 0..3 {
        let vals: Vec<f64> = pts[..SAMPLES]
            .iter()
            .map(|s| quantities(p, s[0], [s[1], s[2]])[i])
            .collect();
        let (lo, hi) = vals
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
                (a.min(v), b.max(v))
            });
        let range = (hi - lo).max(f64::MIN_POSITIVE);
        for (side, sign) in [(0usize, -1.0f64), (1, 1.0)] {
            let loc = located[i][side];
            let top = sign * if side == 1 { hi } else { lo };
            let scale = 1.0 + loc.abs();
            // No sample beyond the located extremum.
            let excess = (top - sign * loc) / scale;
            rep.worst_excess = rep.worst_excess.max(excess);
            assert!(
                excess <= ROUNDING,
                "{label}: {} sample {} beyond the located {} ({excess:.3e} relative)",
                names[i],
                sign * top,
                loc
            );
            // Refine every sample local extremum near the top.
            let mut refined = f64::NEG_INFINITY;
            for k in 0..SAMPLES {
                let v = sign * vals[k];
                let (vp, vn) = (
                    sign * vals[(k + SAMPLES - 1) % SAMPLES],
                    sign * vals[(k + 1) % SAMPLES],
                );
                if v >= vp && v >= vn && v >= top - CANDIDATE_BAND * range {
                    refined = refined.max(golden(&mesh, p, y0, i, sign, pts[k][0], dt));
                }
            }
            let dis = (sign * loc - refined).abs() / scale;
            rep.worst_disagreement = rep.worst_disagreement.max(dis);
            assert!(
                dis <= AGREEMENT,
                "{label}: {} located {} vs refined samples {} ({dis:.3e} relative)",
                names[i],
                loc,
                sign * refined
            );
        }
    }
    eprintln!(
        "{label}: x ∈ [{:.10}, {:.10}]  x' ∈ [{:.6}, {:.6}]  F ∈ [{:.8}, {:.8}]  separated {:.3}",
        r.min,
        r.max,
        r.velocity_min,
        r.velocity_max,
        r.force.min,
        r.force.max,
        r.separated_fraction
    );
}

#[test]
fn located_extrema_bound_and_meet_dense_samples_from_10_to_3000_rpm() {
    let mut rep = Report {
        worst_excess: f64::NEG_INFINITY,
        worst_disagreement: 0.0,
    };
    for rpm in [
        10.0, 20.0, 27.9, 50.0, 100.0, 200.0, 500.0, 1000.0, 1500.0, 1801.0, 2500.0, 3000.0,
    ] {
        check(&spur_at_rpm(rpm), &format!("spur {rpm} rpm"), &mut rep);
    }
    // Contact loss and back-flank impacts (contact switches inside the stiffness pieces).
    for w in [0.9, 1.2] {
        check(&impacting(w), &format!("impacting Ω = {w}"), &mut rep);
    }
    eprintln!(
        "worst sample excess {:.3e}, worst refined disagreement {:.3e} (relative to 1 + |q|)",
        rep.worst_excess, rep.worst_disagreement
    );
}
