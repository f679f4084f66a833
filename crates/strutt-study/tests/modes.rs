//! The ranked resonances against closed forms: the single mesh's κ ≈ 4ζ rule and the
//! first-order mesh-phasing rule of two equal meshes.

use std::path::Path;
use strutt_study::TrainCase;
use strutt_study::modes::{ResonanceKind, modes_study};

fn case(path: &str) -> TrainCase {
    TrainCase::load(
        &Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../..")
            .join(path),
    )
    .unwrap()
}

/// The single mesh (`[gear]`, cosine κ = 0.1, ζ = 0.05) as a two-body train: one mode at
/// ω_n, its primary tongue n = 1 at Ω = 2 with strength κ / (4ζ) = 0.5 (the damped primary
/// tongue opens at κ ≈ 4ζ), no other order (a pure cosine has one harmonic).
#[test]
fn single_mesh_primary_is_kappa_over_4_zeta() {
    let c = case("reports/cases/baseline.toml");
    let r = modes_study(&c, 4, None).unwrap();
    assert_eq!(r.modes.len(), 1);
    assert!((r.modes[0].damping_ratio - 0.05).abs() < 1e-9);
    assert!((r.modes[0].mode.omega - 1.0).abs() < 1e-12);
    let p: Vec<_> = r.parametric.iter().collect();
    assert_eq!(p.len(), 1, "{p:?}");
    assert_eq!(p[0].kind, ResonanceKind::Primary);
    assert_eq!(p[0].order, 1);
    assert!(
        (p[0].strength - 0.1 / (4.0 * 0.05)).abs() < 1e-9,
        "{}",
        p[0].strength
    );
    // Ω = 2 at the tongue: rpm from the train's scales.
    let omega = c.train.scales().omega_from_rpm(p[0].rpm);
    assert!((omega - 2.0).abs() < 1e-12, "{omega}");
}

/// The dual-pinion drive with γ = 1/2: the mode that loads both meshes alike (u_A = u_B) has
/// no odd primary tongue to first order (the two meshes' harmonics cancel, e^{−iπn} = −1),
/// and with γ = 0 it has its largest; the opposed mode is the other way round.
#[test]
fn half_phase_cancels_odd_primary_of_symmetric_mode() {
    let text = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../reports/cases/dual_pinion.toml"),
    )
    .unwrap();
    let with_phase = |g: f64| {
        let t = text.replace("mesh_phase = 0.0 ", &format!("mesh_phase = {g} "));
        assert_ne!(t, text);
        let file = strutt_model::case::CaseFile::from_toml(&t).unwrap();
        TrainCase::from_file(file, "dual").unwrap()
    };
    let c0 = with_phase(0.0);
    let ch = with_phase(0.5);
    let r0 = modes_study(&c0, 3, None).unwrap();
    let rh = modes_study(&ch, 3, None).unwrap();
    // Find the mode whose mesh deflections are alike (same sign, equal size).
    let alike = r0
        .modes
        .iter()
        .position(|m| {
            let u = &m.mode.mesh_deflection;
            (u[0] - u[1]).abs() < 1e-9 * u[0].abs().max(u[1].abs())
        })
        .expect("a symmetric mode");
    let primary = |r: &strutt_study::modes::ModesResult, i: usize| {
        r.parametric
            .iter()
            .find(|p| p.kind == ResonanceKind::Primary && p.modes == vec![i] && p.order == 1)
            .map_or(0.0, |p| p.strength)
    };
    let s0 = primary(&r0, alike);
    let sh = primary(&rh, alike);
    assert!(s0 > 0.1, "{s0}");
    assert!(sh < 1e-12 * s0, "{sh} vs {s0}");
}
