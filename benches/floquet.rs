//! Cost of the Floquet fast path `trace_det` (issue 3 speed target: a 1000 × 1000 map over
//! Ω ∈ [0.2, 4] × κ ∈ [0, 1], ζ = 0.05, in ≤ 2 s on 2 cores ⇒ ≲ 3 µs per call on average).
//!
//! Run: `cargo bench --bench floquet` (criterion; add `-- --quick` for a short run).

use criterion::{BenchmarkId, Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use strutt::floquet::{FloquetOptions, Method, trace_det};
use strutt::model::{MeshStiffness, Params};

/// ζ of the map benchmark (issue 3).
const ZETA: f64 = 0.05;
/// Sub-grid size per axis for the mean cost.
const GRID: usize = 100;

fn single_points(c: &mut Criterion) {
    let o = FloquetOptions::default();
    let mut g = c.benchmark_group("trace_det");
    for &omega in &[0.2, 1.0, 2.0, 4.0] {
        for &kappa in &[0.1, 0.5, 0.9] {
            let p = Params::mathieu(ZETA, kappa, omega);
            g.bench_with_input(
                BenchmarkId::from_parameter(format!("omega={omega},kappa={kappa}")),
                &p,
                |b, p| b.iter(|| trace_det(black_box(p), &o)),
            );
        }
    }
    let rk = FloquetOptions::with_method(Method::Rk4);
    let p = Params::mathieu(ZETA, 0.5, 1.0);
    g.bench_function("rk4,omega=1,kappa=0.5", |b| {
        b.iter(|| trace_det(black_box(&p), &rk))
    });
    g.finish();
}

fn grid_mean(c: &mut Criterion) {
    // Mean over a 100 × 100 sub-grid of Ω ∈ [0.2, 4] × κ ∈ [0, 1) (κ = 1 is excluded by the
    // model: the stiffness must stay positive; the last row is κ = 0.99): one iteration is
    // 10⁴ calls, so criterion's time per iteration / 10⁴ is the mean cost per call.
    let o = FloquetOptions::default();
    let mut g = c.benchmark_group("trace_det_grid");
    g.sample_size(20);
    g.bench_function("100x100,zeta=0.05", |b| {
        let mut p = Params::mathieu(ZETA, 0.0, 1.0);
        b.iter(|| {
            let mut acc = 0.0;
            for i in 0..GRID {
                p.omega = 0.2 + 3.8 * i as f64 / (GRID - 1) as f64;
                for j in 0..GRID {
                    let kappa = 0.99 * j as f64 / (GRID - 1) as f64;
                    p.stiffness = MeshStiffness::Cosine { kappa, phase: 0.0 };
                    let (tr, det) = trace_det(&p, &o);
                    acc += tr + det;
                }
            }
            black_box(acc)
        })
    });
    g.finish();
}

criterion_group!(benches, single_points, grid_mean);
criterion_main!(benches);
