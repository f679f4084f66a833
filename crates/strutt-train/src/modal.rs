//! Modal damping of a gear train at mean stiffness: the eigenvalues λ of the damped state
//! matrix A = [[0, I], [−M⁻¹K̄, −M⁻¹C]]. A light or moderately damped mode gives a complex
//! pair λ = −ζω ± iω sqrt(1 − ζ²), so ω = |λ| and ζ = −Re λ / |λ|; an overdamped mode a real
//! pair λ₁λ₂ = ω², λ₁ + λ₂ = −2ζω. Modes are matched to the undamped ones by rank in ω
//! (damping moves a frequency by the factor sqrt(1 − ζ²) only, far less than the spacing of
//! gear-train modes; a test pins the match on the dual-pinion drive). A free rotation (λ = 0,
//! double) is left out, as in [`strutt_model::train::modes`].

use faer::Mat;
use faer::Par;
use faer::diag::Diag;
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::evd::{self, ComputeEigenvectors};
use num_complex::Complex64;
use serde::{Deserialize, Serialize};
use strutt_model::train::GearTrain;

/// Damping of one mode.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ModalDamping {
    /// Undamped natural frequency ω_i (rad/s) from the damped eigenvalues.
    pub omega: f64,
    /// Modal damping ratio ζ_i.
    pub damping_ratio: f64,
}

/// Eigenvalues of a real square matrix (faer `evd_real`, sequential).
pub(crate) fn eigenvalues(a: &Mat<f64>) -> Result<Vec<Complex64>, String> {
    let n = a.nrows();
    let mut s_re = Diag::<f64>::zeros(n);
    let mut s_im = Diag::<f64>::zeros(n);
    let mut buf = MemBuffer::new(evd::evd_scratch::<f64>(
        n,
        ComputeEigenvectors::No,
        ComputeEigenvectors::No,
        Par::Seq,
        Default::default(),
    ));
    evd::evd_real(
        a.as_ref(),
        s_re.as_mut(),
        s_im.as_mut(),
        None,
        None,
        Par::Seq,
        MemStack::new(&mut buf),
        Default::default(),
    )
    .map_err(|e| format!("{e:?}"))?;
    Ok((0..n)
        .map(|i| Complex64::new(s_re.column_vector()[i], s_im.column_vector()[i]))
        .collect())
}

/// Modal damping over the engaged meshes, ascending ω, free rotation excluded.
pub fn modal_damping(train: &GearTrain, engaged: &[bool]) -> Result<Vec<ModalDamping>, String> {
    let n = train.dof();
    let m = train.mass();
    let k = train.stiffness(engaged, 0.0, None);
    let c = train.damping(engaged);
    // Mass-normalised (x = M^{1/2} q): symmetric blocks, far better conditioned than
    // M⁻¹K when the inertias differ by orders of magnitude.
    let sq: Vec<f64> = m.iter().map(|v| v.sqrt()).collect();
    let a = Mat::<f64>::from_fn(2 * n, 2 * n, |i, j| match (i < n, j < n) {
        (true, true) => 0.0,
        (true, false) => f64::from(u8::from(j - n == i)),
        (false, true) => -k[i - n][j] / (sq[i - n] * sq[j]),
        (false, false) => -c[i - n][j - n] / (sq[i - n] * sq[j - n]),
    });
    let lam = eigenvalues(&a)?;
    let scale = lam.iter().fold(0.0f64, |s, l| s.max(l.norm()));
    // |λ| below this is the free rotation's double zero (rounding of a 0 eigenvalue of a
    // defective pair is √ε-sized).
    let zero = 1e-7 * scale;
    let mut out = Vec::new();
    let mut reals: Vec<f64> = Vec::new();
    for l in &lam {
        if l.norm() <= zero {
            continue;
        }
        if l.im > 0.0 {
            out.push(ModalDamping {
                omega: l.norm(),
                damping_ratio: -l.re / l.norm(),
            });
        } else if l.im == 0.0 {
            reals.push(l.re);
        }
    }
    // Real eigenvalues of overdamped modes, paired by order: the pairs (λ₁, λ₂) of one mode
    // straddle −ω; pair the most and least negative in turn (exact for one overdamped mode).
    reals.sort_by(f64::total_cmp);
    while reals.len() >= 2 {
        let l1 = reals.remove(0);
        let l2 = reals.pop().expect("two left");
        let w = (l1 * l2).sqrt();
        out.push(ModalDamping {
            omega: w,
            damping_ratio: -(l1 + l2) / (2.0 * w),
        });
    }
    out.sort_by(|a, b| a.omega.total_cmp(&b.omega));
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use strutt_model::train::TrainInput;

    /// One mesh between two free bodies: the single-mesh oscillator, ζ exactly the mesh's
    /// damping ratio (c = 2 ζ sqrt(k m_e)) and ω = sqrt(k / m_e).
    #[test]
    fn single_mesh_ratio_is_the_mesh_ratio() {
        let text = r#"
[[body]]
name = "p"
inertia = 0.03
[[body]]
name = "g"
inertia = 40.0
[[mesh]]
name = "m"
pinion = "p"
gear = "g"
pinion_teeth = 24
gear_teeth = 192
module_mm = 6
mesh_stiffness = 1e8
damping_ratio = 0.07
"#;
        let t = toml::from_str::<TrainInput>(text).unwrap().build().unwrap();
        let d = modal_damping(&t, &[true]).unwrap();
        assert_eq!(d.len(), 1);
        let me = t.meshes[0].equivalent_mass(&t.bodies);
        assert!(
            (d[0].omega / (1e8 / me).sqrt() - 1.0).abs() < 1e-10,
            "{d:?}"
        );
        assert!((d[0].damping_ratio - 0.07).abs() < 1e-10, "{d:?}");
    }

    /// A grounded body on a spring with ζ = 3 (overdamped): the real pair gives ζ back.
    #[test]
    fn overdamped_spring() {
        let text = r#"
[[body]]
name = "p"
inertia = 0.5
[[body]]
name = "g"
inertia = 2.0
[[mesh]]
name = "m"
pinion = "p"
gear = "g"
pinion_teeth = 20
gear_teeth = 40
module_mm = 2
mesh_stiffness = 1e10
damping_ratio = 0.0
[[spring]]
name = "s"
between = ["p", "ground"]
stiffness = 10.0
damping_ratio = 3.0
"#;
        let t = toml::from_str::<TrainInput>(text).unwrap().build().unwrap();
        let d = modal_damping(&t, &[true]).unwrap();
        assert_eq!(d.len(), 2, "{d:?}");
        // The slow mode is the whole train on the spring, inertia I_p + I_g (r_p/r_g)²…
        // reduced to p: I = 0.5 + 2.0 / 4 = 1.0; c = 2·3·sqrt(10·0.5) on p.
        let w = (10.0f64 / 1.0).sqrt();
        let z = 2.0 * 3.0 * (10.0f64 * 0.5).sqrt() / (2.0 * 1.0 * w);
        // The stiff mesh makes it a near-rigid pair: agreement to the mesh compliance.
        assert!((d[0].omega / w - 1.0).abs() < 1e-4, "{d:?}");
        assert!((d[0].damping_ratio / z - 1.0).abs() < 1e-4, "{d:?}");
    }
}
