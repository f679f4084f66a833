//! Balance of the shard cut: the slowest of N shards relative to the mean, N = 2, 4, 8, 16,
//! on the issue-3 grid Ω ∈ [0.2, 4] × κ ∈ [0, 1], ζ = 0.05 (200 × 200, default accuracy).
//!
//! Each shard's points are computed in one thread (`compute_range_seq`) and timed; the
//! figure is the best of `REPEATS` interleaved runs per shard, so that it measures the cut, not the
//! machine's noise. For comparison it also reports the cut at whole rows only (same cost
//! model, nearest row boundary) and the fit of the per-point time t(Ω) = a + b · T(Ω)^{3/4} that
//! calibrates the cost model's overhead a / b (`strutt_map::shard::DEFAULT_COST_OVERHEAD`).
//!
//! Run: `cargo bench --bench shard_balance` (about 20 s).

use std::ops::Range;
use std::time::Instant;
use strutt_map::shard::{CostModel, compute_range_seq, partition_range};
use strutt_map::{Axis, MapSpec};
use strutt_model::Params;

/// Timing repeats per shard (the minimum is kept).
const REPEATS: usize = 15;
/// Shard counts reported.
const COUNTS: [usize; 4] = [2, 4, 8, 16];

fn time_range(spec: &MapSpec, r: Range<usize>) -> f64 {
    (0..REPEATS)
        .map(|_| {
            let t = Instant::now();
            let b = compute_range_seq(spec, r.clone(), &|_| {});
            std::hint::black_box(&b);
            t.elapsed().as_secs_f64()
        })
        .fold(f64::INFINITY, f64::min)
}

/// Best-of-`REPEATS` time of every range, interleaved (repeat-major) so that a load from
/// other processes falls on all shards alike.
fn time_all(spec: &MapSpec, ranges: &[Range<usize>]) -> Vec<f64> {
    let mut best = vec![f64::INFINITY; ranges.len()];
    for _ in 0..REPEATS {
        for (b, r) in best.iter_mut().zip(ranges) {
            let t = Instant::now();
            let blk = compute_range_seq(spec, r.clone(), &|_| {});
            std::hint::black_box(&blk);
            *b = b.min(t.elapsed().as_secs_f64());
        }
    }
    best
}

/// Whole-row cut: the equal-cost cut rounded to the nearest row boundary.
fn row_cut(parts: &[Range<usize>], ny: usize, total: usize) -> Vec<Range<usize>> {
    let mut cuts: Vec<usize> = vec![0];
    for p in &parts[1..] {
        let r = ((p.start as f64 / ny as f64).round() as usize * ny).max(cuts[cuts.len() - 1] + ny);
        cuts.push(r.min(total));
    }
    cuts.push(total);
    cuts.windows(2).map(|w| w[0]..w[1]).collect()
}

fn stats(times: &[f64]) -> (f64, f64) {
    let mean = times.iter().sum::<f64>() / times.len() as f64;
    let max = times.iter().cloned().fold(0.0, f64::max);
    (max / mean, mean)
}

fn main() {
    // `cargo bench` passes --bench; `cargo test --benches` runs this too: keep it quick then.
    let quick = !std::env::args().any(|a| a == "--bench");
    let n = if quick { 40 } else { 200 };
    let spec = MapSpec::omega_kappa(
        Axis {
            min: 0.2,
            max: 4.0,
            n,
        },
        Axis {
            min: 0.0,
            max: 1.0,
            n,
        },
        Params::mathieu(0.05, 0.1, 1.0),
    );
    spec.validate().expect("valid spec");
    let omega = spec.x.values();
    let total = n * n;
    let model = CostModel::default();

    // Calibration: time per point of each row against T^{3/4}, T = 2π/Ω: least-squares a + b x.
    let rows: Vec<(f64, f64)> = (0..n)
        .step_by(if quick { 8 } else { 4 })
        .map(|i| {
            let t = time_range(&spec, i * n..(i + 1) * n) / n as f64;
            ((2.0 * std::f64::consts::PI / omega[i]).powf(0.75), t)
        })
        .collect();
    let m = rows.len() as f64;
    let (sx, sy) = rows
        .iter()
        .fold((0.0, 0.0), |(a, b), (x, y)| (a + x, b + y));
    let (sxx, sxy) = rows
        .iter()
        .fold((0.0, 0.0), |(a, b), (x, y)| (a + x * x, b + x * y));
    let b = (m * sxy - sx * sy) / (m * sxx - sx * sx);
    let a = (sy - b * sx) / m;
    println!(
        "shard_balance: {n} × {n} map, Ω ∈ [0.2, 4] × κ ∈ [0, 1], ζ = 0.05; best of {REPEATS} per shard"
    );
    println!(
        "cost fit: t(point) = {:.3} µs + {:.4} µs · T^(3/4)  → overhead a/b = {:.2} (model uses {})",
        a * 1e6,
        b * 1e6,
        a / b,
        model.overhead
    );
    println!(
        "{:>4} {:>16} {:>16} {:>14}",
        "N", "cut max/mean", "rows max/mean", "mean shard ms"
    );
    for parts in COUNTS {
        let cut = partition_range(&omega, n, 0..total, parts, &model).expect("cut");
        let t = time_all(&spec, &cut);
        let (ratio, mean) = stats(&t);
        let rc = row_cut(&cut, n, total);
        let tr = time_all(&spec, &rc);
        let (rratio, _) = stats(&tr);
        println!(
            "{parts:>4} {ratio:>16.3} {rratio:>16.3} {:>14.2}",
            mean * 1e3
        );
    }
}
