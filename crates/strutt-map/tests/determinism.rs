//! Sequential and parallel maps are bitwise equal; validation happens before any work.

use strutt_map::json::{MapFile, write_json};
use strutt_map::{Axis, MapError, MapSpec, compute, in_pool};
use strutt_model::Params;

fn spec() -> MapSpec {
    MapSpec::omega_kappa(
        Axis {
            min: 0.3,
            max: 3.0,
            n: 37,
        },
        Axis {
            min: 0.0,
            max: 0.9,
            n: 23,
        },
        Params::mathieu(0.03, 0.1, 1.0),
    )
}

fn json_bytes(threads: usize) -> Vec<u8> {
    let s = spec();
    let map = in_pool(Some(threads), || compute(&s, &|| {}))
        .unwrap()
        .unwrap();
    let mut out = Vec::new();
    let extra = serde_json::json!({ "tool": "test" });
    write_json(
        &mut out,
        &MapFile {
            extra: &extra,
            map: &map,
            options: &s.options,
            params: &s.base,
        },
    )
    .unwrap();
    out
}

#[test]
fn one_and_two_threads_give_identical_bytes() {
    let s = spec();
    let a = in_pool(Some(1), || compute(&s, &|| {})).unwrap().unwrap();
    let b = in_pool(Some(2), || compute(&s, &|| {})).unwrap().unwrap();
    let bits = |m: &Vec<Vec<f64>>| m.iter().flatten().map(|v| v.to_bits()).collect::<Vec<_>>();
    assert_eq!(
        bits(&a.raster.spectral_radius),
        bits(&b.raster.spectral_radius)
    );
    assert_eq!(bits(&a.raster.trace), bits(&b.raster.trace));
    assert_eq!(a.raster.stable, b.raster.stable);
    assert_eq!(a, b);
    assert_eq!(json_bytes(1), json_bytes(2));
}

#[test]
fn map_file_is_valid_json_with_rows_per_omega() {
    let bytes = json_bytes(2);
    let v: serde_json::Value = serde_json::from_slice(&bytes).unwrap();
    assert_eq!(v["omega"].as_array().unwrap().len(), 37);
    assert_eq!(v["kappa"].as_array().unwrap().len(), 23);
    let rho = v["spectral_radius"].as_array().unwrap();
    assert_eq!(rho.len(), 37);
    assert_eq!(rho[0].as_array().unwrap().len(), 23);
    assert_eq!(v["stable"][36].as_array().unwrap().len(), 23);
    let c = &v["critical"][0];
    assert_eq!(c["order"], 1);
    assert_eq!(c["kind"], "flip");
    assert!(c["kappa"].as_f64().unwrap() > 0.1 && c["omega"].as_f64().unwrap() > 1.9);
    let b = &v["boundaries"][0];
    assert!(b["edge"] == "left" && b["points"][0].as_array().unwrap().len() == 2);
    assert!(v["options"]["floquet"]["tolerance"].as_f64().unwrap() > 0.0);
    // One line per Ω row.
    let text = String::from_utf8(bytes).unwrap();
    assert!(text.lines().count() < 600, "{}", text.lines().count());
}

#[test]
fn validation_names_the_field_and_the_range() {
    let mut s = spec();
    s.x = Axis {
        min: 2.0,
        max: 1.0,
        n: 5,
    };
    let e = s.validate().unwrap_err().to_string();
    assert!(e.contains("`omega`") && e.contains("MIN < MAX"), "{e}");
    s.x = Axis {
        min: 0.0,
        max: 1.0,
        n: 5,
    };
    assert!(s.validate().unwrap_err().to_string().contains("Ω > 0"));
    s.x = Axis {
        min: 0.1,
        max: 1.0,
        n: 0,
    };
    assert!(s.validate().unwrap_err().to_string().contains("N ≥ 2"));
    s.x = Axis {
        min: f64::NAN,
        max: 1.0,
        n: 5,
    };
    assert!(s.validate().unwrap_err().to_string().contains("finite"));
    let mut s = spec();
    s.y = Axis {
        min: 0.0,
        max: 1.5,
        n: 5,
    };
    let e = s.validate().unwrap_err().to_string();
    assert!(e.contains("`kappa`") && e.contains("[0, 1]"), "{e}");
    let mut s = spec();
    s.x.n = 1_000_000;
    s.y.n = 1_000_000;
    let e = s.validate().unwrap_err();
    assert!(matches!(e, MapError::TooLarge { nx: 1_000_000, .. }), "{e}");
    assert!(
        e.to_string().contains("1000000 × 1000000") && e.to_string().contains("cap"),
        "{e}"
    );
    let mut s = spec();
    s.x.n = usize::MAX;
    assert!(matches!(
        s.validate().unwrap_err(),
        MapError::TooLarge { .. }
    ));
}
