//! Stacks of maps: one map per value of a third parameter on the common grid.

use strutt_map::stack::{StackInput, StackParameter, compute_stack, spec_for};
use strutt_map::{Axis, MapSpec, compute, in_pool};
use strutt_model::{MeshStiffness, Params};

/// Ω around the first tongue (only n = 1 has its centre 2/n inside), κ over [0, 0.5].
fn base() -> MapSpec {
    MapSpec::omega_kappa(
        Axis {
            min: 1.6,
            max: 2.4,
            n: 21,
        },
        Axis {
            min: 0.0,
            max: 0.5,
            n: 11,
        },
        Params::mathieu(0.03, 0.1, 2.0),
    )
}

fn zeta_stack() -> StackInput {
    StackInput {
        parameter: StackParameter::Zeta,
        values: vec![0.01, 0.05],
    }
}

/// Damped Mathieu x'' + 2ζx' + (1 + κ cos Ωτ)x = 0: the first tongue opens at
/// κ_c = 4ζ + O(ζ³) (first-order averaging gives κ_c/4 = ζ exactly at Ω = 2; the next
/// correction is cubic, ≈ ζ³/4 numerically: 2.5e-7 at ζ = 0.01, 3.1e-5 at ζ = 0.05).
/// The bound |κ_c − 4ζ| < ζ³ + 1e-6 keeps a factor ≈ 4 over the cubic term, and the
/// 1e-6 floor is far above the trace tolerance (1e-10).
#[test]
fn first_tongue_opens_at_four_zeta_and_grows_with_zeta() {
    let st = in_pool(Some(2), || compute_stack(&base(), &zeta_stack(), &|| {}))
        .unwrap()
        .unwrap();
    assert_eq!(st.values, vec![0.01, 0.05]);
    assert_eq!(st.maps.len(), 2);
    assert_eq!(st.critical.len(), 2);
    let mut last = 0.0;
    for (z, cs) in st.values.iter().zip(&st.critical) {
        let c = cs.iter().find(|c| c.order == 1).expect("tongue 1 traced");
        let err = (c.y - 4.0 * z).abs();
        assert!(
            err < z * z * z + 1e-6,
            "ζ = {z}: κ_c = {}, |κ_c − 4ζ| = {err:e}",
            c.y
        );
        assert!((c.omega - 2.0).abs() < 0.01, "tip at Ω = {}", c.omega);
        assert!(c.y > last, "κ_c not increasing in ζ");
        last = c.y;
    }
    // Common grid; each map equals the plain map at that ζ.
    for (m, &z) in st.maps.iter().zip(&st.values) {
        assert_eq!(m.raster.omega, st.maps[0].raster.omega);
        assert_eq!(m.raster.y, st.maps[0].raster.y);
        let mut s = base();
        s.base.zeta = z;
        let plain = compute(&s, &|| {}).unwrap();
        assert_eq!(&plain, m);
    }
}

#[test]
fn stack_is_bitwise_deterministic_across_runs_and_thread_counts() {
    let a = in_pool(Some(1), || compute_stack(&base(), &zeta_stack(), &|| {}))
        .unwrap()
        .unwrap();
    let b = in_pool(Some(4), || compute_stack(&base(), &zeta_stack(), &|| {}))
        .unwrap()
        .unwrap();
    let bits = |s: &strutt_map::stack::MapStack| -> Vec<u64> {
        let mut v = Vec::new();
        for m in &s.maps {
            for row in &m.raster.spectral_radius {
                v.extend(row.iter().map(|x| x.to_bits()));
            }
        }
        for cs in &s.critical {
            for c in cs {
                v.push(c.y.to_bits());
                v.push(c.omega.to_bits());
            }
        }
        v
    };
    assert_eq!(bits(&a), bits(&b));
    assert_eq!(a, b);
}

#[test]
fn inapplicable_parameters_are_refused_naming_the_key() {
    // Contact ratio needs a rectangular stiffness.
    let e = spec_for(&base(), StackParameter::ContactRatio, 1.5).unwrap_err();
    assert!(e.to_string().contains("map.stack.parameter"), "{e}");
    // ζ cannot be stacked on an Ω × ζ map.
    let mut z = base();
    z.kind = strutt_map::Plane::OmegaZeta;
    let e = spec_for(&z, StackParameter::Zeta, 0.1).unwrap_err();
    assert!(e.to_string().contains("map.stack.parameter"), "{e}");
    // Empty and out-of-range values are refused before any work.
    let bad = StackInput {
        parameter: StackParameter::Zeta,
        values: vec![],
    };
    assert!(compute_stack(&base(), &bad, &|| {}).is_err());
    let bad = StackInput {
        parameter: StackParameter::Zeta,
        values: vec![0.01, -0.1],
    };
    assert!(compute_stack(&base(), &bad, &|| {}).is_err());
}

#[test]
fn contact_ratio_stack_on_an_omega_zeta_map() {
    let mut p = Params::mathieu(0.0, 0.0, 2.0);
    p.stiffness = MeshStiffness::Rectangular {
        contact_ratio: 1.5,
        stiffness_ratio: 0.7,
        phase: 0.0,
    };
    let spec = MapSpec::omega_zeta(
        Axis {
            min: 1.6,
            max: 2.4,
            n: 9,
        },
        Axis {
            min: 0.0,
            max: 0.3,
            n: 7,
        },
        p,
    );
    let st = StackInput {
        parameter: StackParameter::ContactRatio,
        values: vec![1.3, 1.7],
    };
    let r = compute_stack(&spec, &st, &|| {}).unwrap();
    assert_eq!(r.maps.len(), 2);
    assert_ne!(r.maps[0].raster.trace, r.maps[1].raster.trace);
}
