//! Bifurcation-diagram benchmark (issue 5): a 500-point diagram (up and down sweeps, so
//! 1000 steady-state runs) of a backlash case, 200 transient periods (fixed, no early exit)
//! and 64 recorded periods per point, RK4 with the default 128 steps per natural period of
//! the diagram. Target: ≤ 5 s on 2 cores. Also `rk4_kernel`: one excitation period of the
//! backlash mesh (with kink location), to report RK4 steps per second, with the plain
//! `GearMesh` and with the `TabulatedMesh` the sweeps integrate (bitwise the same result).
//!
//! Case: ζ = 0.05, κ = 0.2, F̄ = 0.1, η = 0.3, b̄ = 1, Ω ∈ [0.5, 2.5] (contact loss,
//! period doubling and chaotic windows). The work count (RK4 steps) is printed on stderr
//! so that steps per second of the whole diagram follow from criterion's time.
//!
//! `cargo bench --bench bifurcation -- --warm-up-time 1 --sample-size 10`

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use std::hint::black_box;
use std::time::Duration;
use strutt::model::case::Axis;
use strutt::model::{GearMesh, Harmonic, MeshStiffness, Params};
use strutt::ode::Rk4;
use strutt::sim::bifurcation::{BifurcationOptions, bifurcation};
use strutt::sim::sweep::TabulatedMesh;

/// RK4 steps per natural period used by `strutt bifurcation` by default.
const STEPS_PER_NATURAL_PERIOD: f64 = 128.0;

fn case() -> Params {
    Params {
        zeta: 0.05,
        stiffness: MeshStiffness::Cosine {
            kappa: 0.2,
            phase: 0.0,
        },
        omega: 1.0,
        fbar: 0.1,
        ste: vec![Harmonic {
            order: 1,
            amplitude: 0.3,
            phase: 0.0,
        }],
        backlash: 1.0,
    }
}

fn options(p: &Params) -> BifurcationOptions {
    let mut o = BifurcationOptions::new(
        p,
        Axis {
            min: 0.5,
            max: 2.5,
            n: 500,
        },
    );
    o.point.transient_periods = 200;
    o.point.record_periods = 64;
    o.point.early_exit = false;
    o.point.steps_per_natural_period = STEPS_PER_NATURAL_PERIOD;
    o
}

fn bench_diagram(c: &mut Criterion) {
    let p = case();
    let o = options(&p);
    let once = bifurcation(&p, &o).unwrap();
    eprintln!(
        "diagram: {} RK4 steps, {} rhs evaluations, {} kink crossings per run",
        once.work.steps, once.work.rhs_evals, once.work.crossings
    );
    let mut g = c.benchmark_group("bifurcation");
    g.sample_size(10);
    g.measurement_time(Duration::from_secs(30));
    g.throughput(Throughput::Elements(once.work.steps));
    g.bench_function("500_points_200+64_periods", |b| {
        b.iter(|| black_box(bifurcation(&p, &o).unwrap()))
    });
    g.finish();
}

fn bench_kernel(c: &mut Criterion) {
    let p = case().with_omega(1.2);
    let sys = GearMesh::new(p.clone());
    let m = 128;
    let rk = Rk4::new(p.period() / m as f64);
    let mut g = c.benchmark_group("rk4_kernel");
    g.throughput(Throughput::Elements(m as u64));
    g.bench_function("backlash_one_period_128_steps", |b| {
        let mut y = [1.1, 0.0];
        b.iter(|| {
            rk.integrate(&sys, 0.0, &mut y, m, |_, _, _| {});
            black_box(y)
        })
    });
    let tab = TabulatedMesh::new(&p, m);
    g.bench_function("backlash_one_period_128_steps_tabulated", |b| {
        let mut y = [1.1, 0.0];
        b.iter(|| {
            rk.integrate(&tab, 0.0, &mut y, m, |_, _, _| {});
            black_box(y)
        })
    });
    g.finish();
}

criterion_group!(benches, bench_kernel, bench_diagram);
criterion_main!(benches);
