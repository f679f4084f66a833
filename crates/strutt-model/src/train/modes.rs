//! Undamped natural modes of a gear train at mean stiffness: the eigenvalues ω_i² of
//! M^{−1/2} K̄ M^{−1/2} (cyclic Jacobi), mass-normalised shapes, mesh deflections and the
//! share of each mesh and spring in the modal strain energy. A free rotation of the whole
//! train (no grounded body) is the zero eigenvalue; it is left out of the list.

// Matrix code: index loops mirror the formulas.
#![allow(clippy::needless_range_loop)]

use super::GearTrain;
use super::linalg::{dot, jacobi};
use super::statics::RIGID_TOLERANCE;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// A natural mode of the train.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrainMode {
    /// Natural frequency (Hz).
    pub frequency_hz: f64,
    /// Non-dimensional ω_i / ω_ref.
    pub omega: f64,
    /// Mass-normalised shape (qᵀ M q = 1 kg m² rad²), sign fixed so that the largest
    /// |component| is positive.
    pub shape: Vec<f64>,
    /// Mesh deflections g_m·q of the shape (m), one per mesh (0 for meshes not engaged).
    pub mesh_deflection: Vec<f64>,
    /// Fraction of the modal strain energy in each mesh (engaged ones).
    pub mesh_energy: Vec<f64>,
    /// Fraction of the modal strain energy in each spring.
    pub spring_energy: Vec<f64>,
    /// Fraction of the modal kinetic energy in each body.
    pub body_energy: Vec<f64>,
    /// A label in words: the bodies that move most and the element that is strained most.
    pub label: String,
}

/// The modes over the engaged meshes, ascending frequency, without a free rotation.
pub fn modes(train: &GearTrain, engaged: &[bool]) -> Vec<TrainMode> {
    let n = train.dof();
    let omega_ref = train.scales().omega_ref;
    let k = train.stiffness(engaged, 0.0, None);
    let mass = train.mass();
    let sq: Vec<f64> = mass.iter().map(|m| m.sqrt()).collect();
    let kh: Vec<Vec<f64>> = (0..n)
        .map(|i| (0..n).map(|j| k[i][j] / (sq[i] * sq[j])).collect())
        .collect();
    let (vals, vecs) = jacobi(&kh);
    let top = vals.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    let mut idx: Vec<usize> = (0..n)
        .filter(|&i| vals[i] > RIGID_TOLERANCE * top)
        .collect();
    idx.sort_by(|&a, &b| vals[a].total_cmp(&vals[b]));
    idx.iter()
        .map(|&kx| {
            let lam = vals[kx];
            let mut shape: Vec<f64> = (0..n).map(|i| vecs[i][kx] / sq[i]).collect();
            let big = shape
                .iter()
                .copied()
                .max_by(|a, b| a.abs().total_cmp(&b.abs()))
                .unwrap_or(1.0);
            if big < 0.0 {
                shape.iter_mut().for_each(|v| *v = -*v);
            }
            let u: Vec<f64> = train
                .meshes
                .iter()
                .enumerate()
                .map(|(m, mesh)| {
                    if engaged[m] {
                        dot(&mesh.vector(n), &shape)
                    } else {
                        0.0
                    }
                })
                .collect();
            let mut me: Vec<f64> = train
                .meshes
                .iter()
                .enumerate()
                .map(|(m, mesh)| {
                    if engaged[m] {
                        mesh.stiffness_mean * u[m] * u[m]
                    } else {
                        0.0
                    }
                })
                .collect();
            let mut se: Vec<f64> = train
                .springs
                .iter()
                .map(|s| {
                    let d = dot(&s.vector(n), &shape);
                    s.stiffness * d * d
                })
                .collect();
            let tot: f64 = me.iter().chain(se.iter()).sum();
            if tot > 0.0 {
                me.iter_mut().for_each(|v| *v /= tot);
                se.iter_mut().for_each(|v| *v /= tot);
            }
            let body_energy: Vec<f64> = (0..n).map(|i| mass[i] * shape[i] * shape[i]).collect();
            let label = label(train, &body_energy, &me, &se);
            TrainMode {
                frequency_hz: lam.sqrt() / (2.0 * PI),
                omega: lam.sqrt() / omega_ref,
                shape,
                mesh_deflection: u,
                mesh_energy: me,
                spring_energy: se,
                body_energy,
                label,
            }
        })
        .collect()
}

/// "bull on mesh A, mesh B": the bodies with ≥ 25 % of the kinetic energy, then the
/// elements with ≥ 25 % of the strain energy.
fn label(train: &GearTrain, body: &[f64], mesh: &[f64], spring: &[f64]) -> String {
    const SHARE: f64 = 0.25;
    let mut b: Vec<(f64, &str)> = body
        .iter()
        .zip(&train.bodies)
        .filter(|(e, _)| **e >= SHARE)
        .map(|(e, x)| (*e, x.name.as_str()))
        .collect();
    b.sort_by(|x, y| y.0.total_cmp(&x.0));
    let mut el: Vec<(f64, String)> = mesh
        .iter()
        .zip(&train.meshes)
        .map(|(e, m)| (*e, format!("mesh {}", m.name)))
        .chain(
            spring
                .iter()
                .zip(&train.springs)
                .map(|(e, s)| (*e, format!("spring {}", s.name))),
        )
        .filter(|(e, _)| *e >= SHARE)
        .collect();
    el.sort_by(|x, y| y.0.total_cmp(&x.0));
    let bodies: Vec<&str> = b.iter().map(|x| x.1).collect();
    let elems: Vec<String> = el.into_iter().map(|x| x.1).collect();
    match (bodies.is_empty(), elems.is_empty()) {
        (false, false) => format!("{} on {}", bodies.join(" + "), elems.join(", ")),
        (false, true) => bodies.join(" + "),
        (true, false) => format!("spread, on {}", elems.join(", ")),
        (true, true) => "spread over the train".into(),
    }
}
