//! The thin-slice mesh model against closed forms, ISO 6336-1 and the classic tip-relief
//! result.
use strutt_mesh::{FlankModification, Mesh, MeshInput, PairModel, Relief, ReliefShape};

/// The spur pair the project checks by hand (19/87, m = 4 mm, α = 20°, b = 15 mm, x = 0).
fn spur() -> MeshInput {
    toml::from_str(
        r#"
        teeth = [19, 87]
        module_mm = 4.0
        face_width_mm = 15.0
        load_n = 3000.0
        "#,
    )
    .unwrap()
}

/// A helical pair: 24/71, m_n = 3 mm, β = 20°, b = 30 mm.
fn helical(beta: f64, b: f64) -> MeshInput {
    let mut m = spur();
    m.teeth = [24, 71];
    m.module_mm = 3.0;
    m.helix_angle_deg = beta;
    m.face_width_mm = b;
    m.load_n = Some(6000.0);
    m
}

fn relief(amount: f64, length: f64) -> Relief {
    Relief {
        amount_um: amount,
        length_mm: length,
        shape: ReliefShape::Linear,
    }
}

/// Classic closed form of the total contact-line length of a helical pair in the plane of
/// action (the rectangle g_α × b crossed by lines inclined at β_b, one base pitch apart):
/// with t = θ/2π,
///   L(t) = (p_bt / sin β_b) Σ_k [clamp(t + k, 0, ε_β) − clamp(t + k − ε_α, 0, ε_β)].
/// Each line k enters the rectangle at the face end when t + k = 0 and leaves it fully at
/// t + k = ε_α + ε_β; its length grows at rate p_bt/sin β_b while it spans less than the
/// face and less than the path. Its mean is ε_α b / cos β_b.
fn contact_line_length(t: f64, eps_a: f64, eps_b: f64, pbt: f64, beta_b: f64) -> f64 {
    let c = |x: f64| x.clamp(0.0, eps_b);
    let mut sum = 0.0;
    for k in -2..=(eps_a + eps_b).ceil() as i32 + 2 {
        let x = t + k as f64;
        sum += c(x) - c(x - eps_a);
    }
    pbt / beta_b.sin() * sum
}

/// Constant stiffness per unit contact-line length: k(θ) = c cos β_b · L(θ) at every position
/// (c per unit face width; a contact line of length L covers L cos β_b of face). The slices
/// are cut exactly at the path ends, so the slice sum integrates the piecewise-constant
/// integrand exactly: agreement to rounding (1e-9 relative, the brief's tolerance; seen
/// ~1e-15). Three overlap ratios, one of them an integer (k constant).
#[test]
fn helical_stiffness_follows_the_contact_line_length() {
    for (beta, b) in [(20.0, 30.0), (12.0, 47.0), (30.0, 0.0)] {
        let mut m = helical(beta, b);
        if b == 0.0 {
            // ε_β = 2 exactly: b = 2 π m_n / sin β.
            m.face_width_mm = 2.0 * std::f64::consts::PI * m.module_mm / beta.to_radians().sin();
        }
        m.stiffness_model = PairModel::Constant;
        let mesh = Mesh::new(&m, "mesh").unwrap();
        let r = mesh.solve().unwrap();
        let g = &r.geometry;
        let beta_b = g.base_helix_angle_deg.to_radians();
        let c = r.pair_stiffness.c_gamma_alpha / g.eps_alpha;
        let mut mean_l = 0.0;
        for (i, k) in r.stiffness_n_per_m.iter().enumerate() {
            let t = i as f64 / r.positions as f64;
            let l = contact_line_length(t, g.eps_alpha, g.eps_beta, g.base_pitch_mm, beta_b);
            mean_l += l / r.positions as f64;
            let expected = c * beta_b.cos() * l * 1e6;
            assert!(
                (k / expected - 1.0).abs() < 1e-9,
                "β = {beta}: position {i}: {k} vs {expected}"
            );
        }
        if b == 0.0 {
            assert!((g.eps_beta - 2.0).abs() < 1e-12);
            assert!(r.summary.variation_pp_percent < 1e-9, "{:?}", r.summary);
        }
        // Sample mean of L against ε_α b / cos β_b: exact for a piecewise-linear periodic
        // function only up to its kinks, O(1/N²) ≈ 2.4e-4 relative at N = 64.
        let mean_exact = g.eps_alpha * m.face_width_mm / beta_b.cos();
        assert!(
            (mean_l / mean_exact - 1.0).abs() < 2.5e-4,
            "{mean_l} {mean_exact}"
        );
    }
}

/// An unmodified spur pair with the ISO shape: k(θ) is exactly the rectangular wave with
/// double contact (1.75 c′ b) for t = θ/2π < ε_α − 1 and single contact (c′ b) otherwise, at
/// every position (1e-12: the two ramps add to a constant up to rounding), with 1 or 30
/// slices (a spur pair has no helix shift). The double-contact fraction is then ε_α − 1 to
/// within the grid spacing 1/N.
#[test]
fn unmodified_spur_is_rectangular_with_double_contact_fraction_eps_minus_one() {
    for slices in [1, 30] {
        let mut m = spur();
        m.slices = slices;
        m.positions = 1000;
        let r = Mesh::new(&m, "mesh").unwrap().solve().unwrap();
        let eps = r.geometry.eps_alpha;
        let single = r.pair_stiffness.c_prime * 15.0 * 1e6;
        let mut double = 0;
        for (i, k) in r.stiffness_n_per_m.iter().enumerate() {
            let t = i as f64 / 1000.0;
            let expected = if t < eps - 1.0 { 1.75 * single } else { single };
            double += usize::from(t < eps - 1.0);
            assert!((k / expected - 1.0).abs() < 1e-12, "{i}: {k} {expected}");
        }
        let frac = double as f64 / 1000.0;
        assert!((frac - (eps - 1.0)).abs() <= 1e-3, "{frac} {eps}");
        // Unloaded TE of an unmodified pair is zero; loaded TE = W / k.
        assert!(r.te_unloaded_um.iter().all(|&d| d == 0.0));
    }
}

/// Mean stiffness against ISO 6336-1.
/// (a) The spur pair: the project's own ISO chain (`Iso6336Input::stiffness` with the geometric
///     ε_α) gives c_γα; the slice model's mean over N = 4000 positions matches it to the
///     sampling of the rectangular wave: |Δ| ≤ (k_d − k_s)/k_m / N ≈ 0.75/1.93/4000 ≈ 1e-4.
/// (b) The ISO/TR 6336-30 worked example 1 (helical 17/103, m_n = 8, β = 15.8°, x = 0.145/0,
///     h_fP = 1.4 m_n): the mean per unit face width against the published c_γα = 17.46485
///     N/(mm µm). Residual 2.7e-4 relative (measured): our ε_α comes from tips d + 2 m_n (1 + x)
///     on the centre distance the profile shift gives (the example's tip diameters are not
///     available to us) and lies above the ε_α the published c_γα implies (2.4e-4 of the
///     residual); the slice model reproduces its own c_γα = c′ (0.75 ε_α + 0.25) to 2.8e-5
///     (the helical k(θ) sampled at 64 positions: kinks, O(1/N²)). Tolerance 1e-3.
#[test]
fn mean_stiffness_matches_iso_6336() {
    let mut m = spur();
    m.positions = 4000;
    m.slices = 1;
    let r = Mesh::new(&m, "mesh").unwrap().solve().unwrap();
    let iso = strutt_model::iso6336::Iso6336Input {
        face_width_mm: 15.0,
        profile_shift: [0.0, 0.0],
        c_m: 0.8,
        c_r: 1.0,
        dedendum: 1.25,
        addendum: 1.0,
    }
    .stiffness(
        [19, 87],
        4.0,
        20.0,
        None,
        Some(3000.0 * 20f64.to_radians().cos() / 15.0),
    );
    assert!((r.geometry.eps_alpha - iso.contact_ratio).abs() < 1e-12);
    assert!((r.pair_stiffness.c_prime / iso.c_prime - 1.0).abs() < 1e-12);
    let rel = r.summary.mean_stiffness_n_per_m / iso.mesh_stiffness - 1.0;
    assert!(rel.abs() < 1.24e-4, "spur: {rel:e}");

    let ex: MeshInput = toml::from_str(
        r#"
        teeth = [17, 103]
        module_mm = 8.0
        helix_angle_deg = 15.8
        face_width_mm = 100.0
        profile_shift = [0.145, 0.0]
        dedendum = 1.4
        load_n = 200000.0
        "#,
    )
    .unwrap();
    let r = Mesh::new(&ex, "mesh").unwrap().solve().unwrap();
    assert!((r.geometry.centre_distance_mm - 500.0).abs() < 0.01);
    assert!((r.pair_stiffness.c_prime / 12.37047 - 1.0).abs() < 1e-6);
    let own = r.summary.mean_stiffness_per_width / r.pair_stiffness.c_gamma_alpha - 1.0;
    assert!(own.abs() < 1e-4, "helical vs its own c_γα: {own:e}");
    let published = r.summary.mean_stiffness_per_width / 17.46485 - 1.0;
    assert!(
        published.abs() < 1e-3,
        "helical vs ISO/TR 6336-30: {published:e}"
    );
    eprintln!("residuals: spur {rel:e}, helical own {own:e}, published {published:e}");
}

/// Classic result: with linear long tip relief C_a on both gears (length L_d = (ε_α − 1) p_bt,
/// the whole double-contact zone), the loaded TE peak-to-peak over load is smallest at the
/// design load whose single-pair deflection W/(c b) equals C_a. With the constant pair
/// stiffness it is exactly there (the TE is then flat: δ = C_a everywhere); the minimum found
/// by golden section over W (to 1e-6 of W*) must lie within 1e-3 of W*. With the ISO shape
/// (pair stiffness ramps in the double-contact zone) the flat-TE argument holds only at the
/// zone ends, so the minimum moves; it must stay within 15 % of W* = C_a c′ b.
#[test]
fn tip_relief_minimises_te_at_the_load_whose_deflection_equals_the_relief() {
    for model in [PairModel::Constant, PairModel::Iso6336] {
        let mut m = spur();
        m.stiffness_model = model;
        m.line_load_factor = false;
        let g = Mesh::new(&m, "mesh").unwrap().geometry;
        let ld = g.path_of_contact_mm - g.base_pitch_mm;
        let ca = 10.0;
        let tip = FlankModification {
            tip_relief: Some(relief(ca, ld)),
            ..Default::default()
        };
        m.pinion = tip.clone();
        m.gear = tip;
        m.positions = 256;
        let mesh = Mesh::new(&m, "mesh").unwrap();
        let c = mesh.pair_stiffness(1.0).unwrap();
        let c_single = match model {
            PairModel::Constant => c.c_gamma_alpha / g.eps_alpha,
            PairModel::Iso6336 => c.c_prime,
        };
        let w_star = ca * c_single * 15.0;
        let pp = |w: f64| {
            let p = mesh.positions_at(w).unwrap();
            let (lo, hi) = p
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
                    (a.min(x.delta), b.max(x.delta))
                });
            hi - lo
        };
        let (mut a, mut b) = (0.2 * w_star, 3.0 * w_star);
        let phi = 0.5 * (5f64.sqrt() - 1.0);
        while b - a > 1e-6 * w_star {
            let (x1, x2) = (b - phi * (b - a), a + phi * (b - a));
            if pp(x1) < pp(x2) {
                b = x2;
            } else {
                a = x1;
            }
        }
        let w_min = 0.5 * (a + b);
        let rel = w_min / w_star - 1.0;
        eprintln!(
            "{model:?}: W_min / W* − 1 = {rel:.4e}, p-p there {:.4e} µm, at 0.5 W* {:.4} µm, at 2 W* {:.4} µm",
            pp(w_min),
            pp(0.5 * w_star),
            pp(2.0 * w_star)
        );
        // A real minimum: well below the p-p at half and at twice the design load.
        assert!(pp(w_min) < 0.3 * pp(0.5 * w_star) && pp(w_min) < 0.3 * pp(2.0 * w_star));
        match model {
            PairModel::Constant => {
                assert!(rel.abs() < 1e-3, "{rel}");
                assert!(pp(w_min) < 1e-3 * ca, "{}", pp(w_min));
            }
            PairModel::Iso6336 => assert!(rel.abs() < 0.15, "{rel}"),
        }
    }
}

/// Load sharing sums to the transmitted load at every position (1e-12 relative: the solve
/// is exact, this is rounding of ~100 terms), per pair and along the face, for a helical pair
/// with every kind of modification.
#[test]
fn load_sharing_sums_to_the_load() {
    let mut m = helical(20.0, 30.0);
    m.pinion = FlankModification {
        tip_relief: Some(relief(12.0, 2.0)),
        root_relief: Some(Relief {
            shape: ReliefShape::Parabolic,
            ..relief(5.0, 1.0)
        }),
        crowning_um: 6.0,
        end_relief: Some(relief(8.0, 4.0)),
    };
    m.gear.tip_relief = Some(Relief {
        shape: ReliefShape::Parabolic,
        ..relief(10.0, 2.5)
    });
    let r = Mesh::new(&m, "mesh").unwrap().solve().unwrap();
    let dz = 30.0 / r.slices as f64;
    for i in 0..r.positions {
        let pairs: f64 = r.pair_load_n[i].iter().sum();
        assert!((pairs / 6000.0 - 1.0).abs() < 1e-12, "{i}: {pairs}");
        let face: f64 = r.face_load_n_per_mm[i].iter().flatten().sum::<f64>() * dz;
        assert!((face / 6000.0 - 1.0).abs() < 1e-12, "{i}: {face}");
        assert!(r.pair_load_n[i].iter().all(|&p| p >= 0.0));
    }
    assert!(r.summary.load_balance_residual < 1e-12);
    assert!(r.te_unloaded_um.iter().all(|&d| d >= 0.0));
    assert!(r.summary.te_pp_loaded_um > 0.0);
}

/// Loaded TE minus unloaded TE is the compliance part.
/// (a) Unmodified helical pair: δ₀ = 0 and δ = W / k(θ) at every position (1e-12 relative).
/// (b) Spur pair with tip relief on both gears, recomputed independently here: pair k sits at
///     s_k = (t + k) p_bt, its relief is m(s) = C (1 − (g − s)/L)⁺ + C (1 − s/L)⁺, its
///     stiffness c(s) b. The unloaded TE is min_k m(s_k); every loaded pair carries
///     P_k = c(s_k) b (δ − m(s_k)), so δ − δ₀ = P_first / (c(s_first) b), the elastic
///     deflection of the first pair to touch (1e-9 relative of δ).
#[test]
fn loaded_minus_unloaded_te_is_the_compliance_part() {
    let r = Mesh::new(&helical(20.0, 30.0), "mesh")
        .unwrap()
        .solve()
        .unwrap();
    for i in 0..r.positions {
        assert_eq!(r.te_unloaded_um[i], 0.0);
        let compliance = 6000.0 / (r.stiffness_n_per_m[i] * 1e-6);
        assert!((r.te_loaded_um[i] / compliance - 1.0).abs() < 1e-12);
    }

    let mut m = spur();
    let ca = 8.0;
    let len = 3.0;
    m.pinion.tip_relief = Some(relief(ca, len));
    m.gear.tip_relief = Some(relief(ca, len));
    let mesh = Mesh::new(&m, "mesh").unwrap();
    let r = mesh.solve().unwrap();
    let c = mesh.pair_stiffness(3000.0).unwrap();
    let g = r.geometry.path_of_contact_mm;
    let pbt = r.geometry.base_pitch_mm;
    let mods = |s: f64| ca * (1.0 - (g - s) / len).max(0.0) + ca * (1.0 - s / len).max(0.0);
    for i in 0..r.positions {
        let t = i as f64 / r.positions as f64;
        let in_zone: Vec<(usize, f64)> = (0..r.pair_load_n[i].len())
            .map(|k| (k, (t + k as f64) * pbt))
            .filter(|&(_, s)| s < g)
            .collect();
        let (first, s_first) = in_zone
            .iter()
            .copied()
            .min_by(|a, b| mods(a.1).total_cmp(&mods(b.1)))
            .unwrap();
        assert!((r.te_unloaded_um[i] - mods(s_first)).abs() < 1e-12);
        let d = r.te_loaded_um[i];
        for &(k, s) in &in_zone {
            let p = (c.at(s) * 15.0 * (d - mods(s))).max(0.0);
            assert!((r.pair_load_n[i][k] - p).abs() < 1e-9 * 3000.0, "{i} {k}");
        }
        let part = r.pair_load_n[i][first] / (c.at(s_first) * 15.0);
        assert!((d - r.te_unloaded_um[i] - part).abs() < 1e-9 * d, "{i}");
    }
}

/// Bad designs are refused naming the key: tip interference, undercut, ε_α > 2 with the ISO
/// shape, a relief longer than the path, a missing load.
#[test]
fn bad_designs_name_their_key() {
    let err = |m: &MeshInput| Mesh::new(m, "mesh").unwrap_err().to_string();
    let mut m = spur();
    m.teeth = [8, 87];
    assert!(err(&m).contains("mesh.profile_shift[0]"), "{}", err(&m));
    let mut m = spur();
    m.tip_diameter_mm = Some([84.0, 358.0]);
    assert!(err(&m).contains("mesh.tip_diameter_mm[1]"), "{}", err(&m));
    let mut m = spur();
    m.pressure_angle_deg = 14.5;
    m.addendum = 1.2;
    m.dedendum = 1.45;
    m.teeth = [60, 90];
    assert!(err(&m).contains("mesh.stiffness_model"), "{}", err(&m));
    m.stiffness_model = PairModel::Constant;
    assert!(Mesh::new(&m, "mesh").is_ok());
    let mut m = spur();
    m.pinion.tip_relief = Some(relief(10.0, 50.0));
    assert!(
        err(&m).contains("mesh.pinion.tip_relief.length_mm"),
        "{}",
        err(&m)
    );
    let mut m = spur();
    m.load_n = None;
    assert!(err(&m).contains("mesh.load_n"), "{}", err(&m));
    m.pinion_torque_nm = Some(100.0);
    let mesh = Mesh::new(&m, "mesh").unwrap();
    // W = T1 / r_b1.
    let rb1 = 0.5 * 19.0 * 4.0 * 20f64.to_radians().cos() * 1e-3;
    assert!((mesh.load_n - 100.0 / rb1).abs() < 1e-9);
}

/// A study over the tip-relief amount at a fixed load (the dual of the load sweep): with the
/// constant pair stiffness, no line-load factor and the long relief the study adds, the TE
/// peak-to-peak is piecewise linear in C_a with its zero at C* = W / (c b). The grid (step
/// 0.0507 C*) has its nearest point 1.3 % above C* and the next 3.8 % below: the nearest is the
/// lowest unless the two slopes differ by more than 3×, so the study's minimum must be there.
#[test]
fn tip_relief_study_has_its_minimum_at_the_deflection() {
    let mut m = spur();
    m.stiffness_model = PairModel::Constant;
    m.line_load_factor = false;
    let mesh = Mesh::new(&m, "mesh").unwrap();
    let c = mesh.pair_stiffness(3000.0).unwrap();
    let c_star = 3000.0 / (c.c_gamma_alpha / mesh.geometry.eps_alpha * 15.0);
    let values: Vec<f64> = (0..=40).map(|i| i as f64 * 0.05 * c_star * 1.013).collect();
    let pts =
        strutt_mesh::study(&m, strutt_mesh::Variable::TipReliefUm, &values, "--vary").unwrap();
    let best = pts
        .iter()
        .min_by(|a, b| a.te_pp_loaded_um.total_cmp(&b.te_pp_loaded_um))
        .unwrap();
    let nearest = values
        .iter()
        .copied()
        .min_by(|a, b| (a - c_star).abs().total_cmp(&(b - c_star).abs()))
        .unwrap();
    assert_eq!(best.value, nearest, "{} vs C* = {c_star}", best.value);
    // Without relief the p-p is the rectangular wave's W (1/k_s − 1/k_d) = W/(c b) / 2 = C*/2.
    assert!((pts[0].te_pp_loaded_um / (0.5 * c_star) - 1.0).abs() < 1e-12);
}

/// A study over the face width: ε_β = b tan β_b / p_bt is linear in b (1e-12), and at the
/// integer overlap ratio ε_β = 1 the constant-stiffness helical mesh has a constant k (every
/// κ_j < 1e-9 of k_m: the contact-line length does not vary).
#[test]
fn face_width_study_gives_constant_stiffness_at_integer_overlap() {
    let mut m = helical(20.0, 30.0);
    m.stiffness_model = PairModel::Constant;
    let g = Mesh::new(&m, "mesh").unwrap().geometry;
    let b1 = g.base_pitch_mm / g.base_helix_angle_deg.to_radians().tan();
    let values = [0.5 * b1, b1, 1.5 * b1];
    let pts =
        strutt_mesh::study(&m, strutt_mesh::Variable::FaceWidthMm, &values, "--vary").unwrap();
    for (p, b) in pts.iter().zip(values) {
        assert!((p.eps_beta / (b / b1) - 1.0).abs() < 1e-12);
    }
    assert!(pts[1].kappa.iter().all(|&k| k < 1e-9), "{:?}", pts[1].kappa);
    assert!(pts[0].kappa[0] > 1e-3 && pts[2].kappa[0] > 1e-3);
    // A bad value names the study point and the key.
    let e = strutt_mesh::study(&m, strutt_mesh::Variable::HelixAngleDeg, &[50.0], "--vary")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("--vary helix_angle_deg = 50 → mesh.helix_angle_deg"),
        "{e}"
    );
}
