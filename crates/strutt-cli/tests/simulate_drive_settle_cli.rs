//! The drive simulation's settling check against the Floquet multipliers of the same orbit:
//! a run is settled only on an attracting orbit, and the growth per period it measures on a
//! renormalised perturbed copy is the dominant multiplier's modulus ρ.
mod common;

/// Agreement of the measured growth with Floquet ρ: the copy is measured over periods
/// 64–128, when the second multiplier's share has fallen by (0.94/1.0165)⁶⁴ ≈ 7e-3 at
/// 641 rpm; 1 % is above that and far below the distance of ρ from 1 at both speeds.
const GROWTH_TOL: f64 = 0.01;

fn rho(rpm: &str) -> f64 {
    let v = common::json(&["floquet", common::DUAL_PINION, "--rpm", rpm, "--json"]);
    v["spectral_radius"].as_f64().unwrap()
}

fn simulate(rpm: &str, periods: &str) -> (Option<i32>, serde_json::Value) {
    let d = common::tmp("strutt-settle", rpm);
    let o = common::run(&[
        "simulate",
        common::DUAL_PINION,
        "--rpm",
        rpm,
        "--periods",
        periods,
        "--no-plots",
        "--json",
        "--out",
        d.to_str().unwrap(),
    ]);
    let v = serde_json::from_slice(&o.stdout).unwrap();
    let _ = std::fs::remove_dir_all(&d);
    (o.status.code(), v)
}

#[test]
fn settled_only_on_an_attracting_orbit_with_the_floquet_growth() {
    // 641 rpm: the linear orbit (both meshes closed) is in the flip tongue of the bull-gear
    // mode, ρ = 1.0165; the run from that orbit drifts only 3.6e-8 in 1000 periods (it was
    // called settled) — now not settled, exit 1.
    let (code, v) = simulate("641", "1000");
    assert_eq!(code, Some(1));
    let s = &v["settled"];
    assert_eq!(s["settled"], serde_json::json!(false));
    assert!(s["poincare_drift"].as_f64().unwrap() <= 1e-6);
    let g = s["perturbation_growth_per_period"].as_f64().unwrap();
    let r = rho("641");
    assert!(
        r > 1.0 && (g / r - 1.0).abs() < GROWTH_TOL,
        "growth {g} ρ {r}"
    );
    // 60 rpm: a stable orbit (ρ = 0.78), settled, exit 0, the same agreement.
    let (code, v) = simulate("60", "300");
    assert_eq!(code, Some(0));
    let s = &v["settled"];
    assert_eq!(s["settled"], serde_json::json!(true));
    let g = s["perturbation_growth_per_period"].as_f64().unwrap();
    let r = rho("60");
    assert!(
        r < 1.0 && (g / r - 1.0).abs() < GROWTH_TOL,
        "growth {g} ρ {r}"
    );
}
