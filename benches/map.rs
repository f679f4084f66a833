//! Stability-map benchmarks (issue 3): Ω ∈ [0.2, 4] × κ ∈ [0, 1], ζ = 0.05, default
//! accuracy (multipliers to 1e-10).
//!
//! - `raster/200x200` (target ≤ 0.1 s) and `raster/1000x1000` (target ≤ 2 s for the whole
//!   process with JSON written: time `strutt map` end-to-end as well, see benches/peers);
//! - `threads/{1,2}` on 400 × 400: the 2-thread speed-up (target ≥ 1.8×);
//! - `trace/tongues_1_3` against `raster/200x200` (target: tracing cheaper).
//!
//! `cargo bench --bench map -- --warm-up-time 1 --sample-size 10` finishes in a few minutes.

use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use std::time::Duration;
use strutt::map::{Axis, MapSpec, in_pool, raster, tongue::trace_orders};
use strutt::model::Params;

fn spec(n_omega: usize, n_kappa: usize) -> MapSpec {
    MapSpec::omega_kappa(
        Axis {
            min: 0.2,
            max: 4.0,
            n: n_omega,
        },
        Axis {
            min: 0.0,
            max: 1.0,
            n: n_kappa,
        },
        Params::mathieu(0.05, 0.1, 1.0),
    )
}

fn bench_raster(c: &mut Criterion) {
    let mut g = c.benchmark_group("raster");
    let s = spec(200, 200);
    g.bench_function("200x200", |b| {
        b.iter(|| black_box(raster(&s, &|| {}).unwrap()))
    });
    let s = spec(1000, 1000);
    g.sample_size(10);
    g.bench_function("1000x1000", |b| {
        b.iter(|| black_box(raster(&s, &|| {}).unwrap()))
    });
    g.finish();
}

fn bench_threads(c: &mut Criterion) {
    let mut g = c.benchmark_group("threads");
    let s = spec(400, 400);
    for t in [1usize, 2] {
        g.bench_function(format!("{t}"), |b| {
            b.iter(|| black_box(in_pool(Some(t), || raster(&s, &|| {}).unwrap()).unwrap()))
        });
    }
    g.finish();
}

fn bench_trace(c: &mut Criterion) {
    let mut g = c.benchmark_group("trace");
    let s = spec(200, 200);
    g.bench_function("tongues_1_3", |b| {
        b.iter(|| black_box(trace_orders(&s, &[1, 2, 3])))
    });
    let s1 = s.clone();
    g.bench_function("raster_200x200_1thread", |b| {
        b.iter(|| black_box(in_pool(Some(1), || raster(&s1, &|| {}).unwrap()).unwrap()))
    });
    g.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default()
        .sample_size(10)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(3));
    targets = bench_raster, bench_threads, bench_trace
}
criterion_main!(benches);
