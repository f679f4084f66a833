//! Cost of the gear-train Floquet engine (`strutt_train::floquet`) against the old drive
//! kernel (`strutt_floquet::drive_point`) on the same points, and on a two-stage reducer.
//!
//! - `dual_bull/{old,train}`: 100 points of the dual-pinion (rpm, γ) map's bull-gear window
//!   (560–720 rpm × γ ∈ [0, 1), the shipped case's cosine κ = 0.1), 10 × 10, one thread;
//! - `dual_pinion/{old,train}`: 100 points of the pinion window (3400–5200 rpm, κ = 0.6);
//! - `dual_rect/{old,train}`: the bull window with a rectangular mesh (ε = 1.55, r = 0.6);
//! - `reducer/{rect,cosine}`: one point of a two-stage reducer (4 bodies, servo-grounded
//!   input) over its common period of 100 + 21 mesh cycles, rectangular meshes (exact
//!   segments) and cosine meshes (Taylor);
//! - `two_stage/rpm=…`: one point of reports/cases/two_stage.toml (6 bodies, free, 101 + 23
//!   mesh cycles, rectangular meshes); at 300 rpm σT ≈ 777 (the running scale of the product);
//! - `preload/rpm=…`: one speed of the robot joint's pre-load sizing (`preload_at`: the
//!   periodic orbit of both superposition cases and the feasible interval from its located
//!   ratio extrema), at the slow end (many subintervals) and the fast end of its range.
//!
//! Per point: divide a 100-point figure by 100. Run: `cargo bench --bench train`
//! (add `-- --quick` for a short run).

use criterion::{Criterion, criterion_group, criterion_main};
use std::hint::black_box;
use strutt::floquet::{DriveWorkspace, FloquetOptions, drive_point};
use strutt::model::train::{GearTrain, TrainInput};
use strutt::model::{DriveCase, DriveModel, MeshStiffness};
use strutt_train::floquet::{FloquetSystem, FloquetWorkspace, point};

fn case() -> DriveCase {
    DriveCase::load(std::path::Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/reports/cases/dual_pinion.toml"
    )))
    .expect("case")
    .expect("[drive]")
}

fn with_shape(m: &DriveModel, shape: &MeshStiffness) -> DriveModel {
    let mut m = m.clone();
    for mesh in m.meshes.iter_mut().flatten() {
        mesh.shape = shape.clone();
    }
    m
}

/// 10 × 10 points of a window: (rpm, γ).
fn grid(lo: f64, hi: f64) -> Vec<(f64, f64)> {
    let mut v = Vec::new();
    for i in 0..10 {
        for j in 0..10 {
            v.push((lo + (hi - lo) * i as f64 / 9.0, j as f64 / 10.0));
        }
    }
    v
}

fn window(c: &mut Criterion, name: &str, shape: &MeshStiffness, lo: f64, hi: f64) {
    let case = case();
    let s = case.model.scales();
    let eng = case.engaged();
    let o = FloquetOptions::default();
    let model = with_shape(&case.model, shape);
    let pts = grid(lo, hi);
    // Old kernel: one DriveSystem per point (as its map builds them).
    let old_sys: Vec<_> = pts
        .iter()
        .map(|&(rpm, g)| {
            let mut m = model.clone();
            m.mesh_phase = g;
            m.system(s.omega_from_rpm(rpm), eng)
        })
        .collect();
    let train = GearTrain::from_drive(&model);
    let base = FloquetSystem::with_engaged(&train, &eng).expect("system");
    let mut g = c.benchmark_group(name);
    let mut ows = DriveWorkspace::default();
    g.bench_function("old", |b| {
        b.iter(|| {
            for sys in &old_sys {
                black_box(drive_point(black_box(sys), &o, &mut ows).expect("ok"));
            }
        })
    });
    let mut ws = FloquetWorkspace::default();
    let mut sys = base.clone();
    g.bench_function("train", |b| {
        b.iter(|| {
            for &(rpm, gamma) in &pts {
                sys.set_mesh_phase(1, gamma);
                black_box(point(black_box(&sys), rpm, &o, &mut ws).expect("ok"));
            }
        })
    });
    g.finish();
}

fn reducer() -> GearTrain {
    // The `[train]` table as JSON (the same keys as the case file).
    let text = r#"{
      "body": [
        {"name": "p1", "inertia": 1.0e-3},
        {"name": "g1p2", "inertia": 4.0e-3},
        {"name": "g2", "inertia": 1.5e-2},
        {"name": "load", "inertia": 0.3}
      ],
      "mesh": [
        {"name": "stage1", "pinion": "p1", "gear": "g1p2", "pinion_teeth": 40,
         "gear_teeth": 100, "module_mm": 1.0, "mesh_stiffness": 2.0e8, "damping_ratio": 0.04},
        {"name": "stage2", "pinion": "g1p2", "gear": "g2", "pinion_teeth": 21,
         "gear_teeth": 63, "module_mm": 3.0, "mesh_stiffness": 3.0e8, "damping_ratio": 0.03,
         "phase": 0.2}
      ],
      "spring": [
        {"name": "servo", "between": ["p1", "ground"], "stiffness": 400.0,
         "damping_ratio": 0.05},
        {"name": "output_shaft", "between": ["g2", "load"], "stiffness": 3.0e4,
         "damping_ratio": 0.02}
      ]
    }"#;
    serde_json::from_str::<TrainInput>(text)
        .expect("json")
        .build()
        .expect("train")
}

fn reducer_bench(c: &mut Criterion) {
    let o = FloquetOptions::default();
    let mut g = c.benchmark_group("reducer");
    for (name, shapes) in [
        (
            "rect",
            [
                MeshStiffness::Rectangular {
                    contact_ratio: 1.6,
                    stiffness_ratio: 0.7,
                    phase: 0.3,
                },
                MeshStiffness::Rectangular {
                    contact_ratio: 1.45,
                    stiffness_ratio: 0.6,
                    phase: 0.0,
                },
            ],
        ),
        (
            "cosine",
            [
                MeshStiffness::Cosine {
                    kappa: 0.2,
                    phase: 0.0,
                },
                MeshStiffness::Cosine {
                    kappa: 0.2,
                    phase: 0.0,
                },
            ],
        ),
    ] {
        let mut t = reducer();
        for (m, s) in t.meshes.iter_mut().zip(shapes) {
            m.shape = s;
        }
        let sys = FloquetSystem::with_engaged(&t, &t.all_engaged()).expect("system");
        let mut ws = FloquetWorkspace::default();
        for rpm in [1500.0, 6000.0] {
            g.bench_function(format!("{name},rpm={rpm}"), |b| {
                b.iter(|| black_box(point(black_box(&sys), rpm, &o, &mut ws).expect("ok")))
            });
        }
    }
    g.finish();
}

fn case_train(name: &str) -> GearTrain {
    let path = format!("{}/reports/cases/{name}.toml", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(path).expect("case");
    strutt::model::case::CaseFile::from_toml(&text)
        .expect("toml")
        .train
        .expect("[train]")
        .build()
        .expect("train")
}

fn two_stage_bench(c: &mut Criterion) {
    let t = case_train("two_stage");
    let sys = FloquetSystem::new(&t).expect("system");
    let o = FloquetOptions::default();
    let mut ws = FloquetWorkspace::default();
    let mut g = c.benchmark_group("two_stage");
    for rpm in [300.0, 1300.0] {
        g.bench_function(format!("rpm={rpm}"), |b| {
            b.iter(|| black_box(point(black_box(&sys), rpm, &o, &mut ws).expect("ok")))
        });
    }
    g.finish();
}

fn preload_bench(c: &mut Criterion) {
    let t = case_train("robot_joint");
    let o = strutt_train::forced::ForcedOptions::default();
    let mut g = c.benchmark_group("preload");
    for rpm in [20.0, 1000.0] {
        g.bench_function(format!("rpm={rpm}"), |b| {
            b.iter(|| {
                black_box(strutt_train::preload::preload_at(black_box(&t), rpm, &o).expect("ok"))
            })
        });
    }
    g.finish();
}

fn train(c: &mut Criterion) {
    let cos = |kappa| MeshStiffness::Cosine { kappa, phase: 0.0 };
    window(c, "dual_bull", &cos(0.1), 560.0, 720.0);
    window(c, "dual_pinion", &cos(0.6), 3400.0, 5200.0);
    let rect = MeshStiffness::Rectangular {
        contact_ratio: 1.55,
        stiffness_ratio: 0.6,
        phase: 0.0,
    };
    window(c, "dual_rect", &rect, 560.0, 720.0);
    reducer_bench(c);
    two_stage_bench(c);
    preload_bench(c);
}

criterion_group!(benches, train);
criterion_main!(benches);
