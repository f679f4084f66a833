//! Statics of a gear train at mean stiffness, with the contact state of every mesh that
//! makes them consistent, and the loads at which each mesh lets go.
//!
//! For a contact state (working flank, open inside the clearance, back flank) of every mesh
//! the equilibrium is linear: K̄_s q = T + P p̂ − Σ_{back} g_m k̄_m 2b_m, with K̄_s over the
//! meshes in contact. It is consistent when every mesh's deflection u_m = g_m·q lies in its
//! state's range (u ≥ 0, −2b < u < 0, u ≤ −2b). The energy is convex, so the consistent
//! equilibrium is unique where it exists; states are tried from "every mesh in contact"
//! outwards (fewest meshes out of contact first) and the first consistent one is returned.
//!
//! A train with no grounded body (every body torque-driven) turns freely as a whole: its
//! stiffness has the kinematic null vector z (z_b = the body's speed ratio, g_m·z = 0 for
//! every mesh). Then the external torques must balance on it (zᵀ Q = 0, else the train
//! accelerates) and q is fixed by zᵀ M q = 0 (the solvers exclude the free rotation).

// Matrix code: index loops mirror the formulas.
#![allow(clippy::needless_range_loop)]

use super::GearTrain;
use super::linalg::{dot, jacobi, solve};
use serde::{Deserialize, Serialize};

pub use crate::drive::ContactState;

/// Relative size of a stiffness eigenvalue (to the largest) below which it is a free
/// rigid-body rotation.
pub const RIGID_TOLERANCE: f64 = 1e-12;
/// Relative imbalance of the external torques on a free rotation that is accepted as
/// rounding (to the sum of |torques|).
pub const BALANCE_TOLERANCE: f64 = 1e-9;

/// Statics of the train.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TrainStatics {
    /// Static rotations q (rad).
    pub q: Vec<f64>,
    /// Mesh deflections u_m (m).
    pub deflection: Vec<f64>,
    /// Mesh forces F_m (N): ≥ 0 on the working flank, 0 open, < 0 on the back flank.
    pub force: Vec<f64>,
    /// Contact state of every mesh.
    pub state: Vec<ContactState>,
    /// Release of each mesh with every mesh closed (see [`Release`]).
    pub release: Vec<Release>,
}

/// Where a mesh lets go when the external torques are scaled by λ (the pre-load fixed),
/// every mesh closed: F_m(λ) = F_m,pre + λ F_m,load, zero at λ_m = −F_m,pre / F_m,load.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Release {
    /// Force from the pre-load alone (N).
    pub preload_force: f64,
    /// Force from the external torques at their case values (N).
    pub load_force: f64,
    /// λ_m: > 1 the load can grow by that factor, in (0, 1] it lets go at or below the
    /// case's load, < 0 it lets go when the load is reversed (scaled by |λ|); absent when
    /// the load does not change this mesh's force.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub factor: Option<f64>,
}

impl TrainStatics {
    /// Whether every mesh is in working-flank contact.
    pub fn all_in_contact(&self) -> bool {
        self.state.iter().all(|s| *s == ContactState::Contact)
    }
    /// Which meshes carry stiffness at rest.
    pub fn engaged(&self) -> Vec<bool> {
        self.state.iter().map(|s| s.engaged()).collect()
    }
}

/// Why the statics have no solution.
#[derive(Debug, Clone, PartialEq)]
pub enum StaticsError {
    /// The external torques do not balance on the free rotation.
    Unbalanced {
        /// Net torque on the free rotation, reduced to the input body (N m).
        net: f64,
    },
    /// More than one free motion (a body or group held by nothing).
    Unsupported {
        /// Bodies that move freely.
        bodies: Vec<String>,
    },
    /// No contact state gives an equilibrium (the load exceeds what the train can hold).
    NoEquilibrium,
}

/// The free rigid-body rotation of the train (all meshes closed), if it has one.
pub fn free_rotation(train: &GearTrain) -> Result<Option<Vec<f64>>, StaticsError> {
    let n = train.dof();
    let k = train.stiffness(&train.all_engaged(), 0.0, None);
    let sq: Vec<f64> = train.mass().iter().map(|m| m.sqrt()).collect();
    let kh: Vec<Vec<f64>> = (0..n)
        .map(|i| (0..n).map(|j| k[i][j] / (sq[i] * sq[j])).collect())
        .collect();
    let (vals, vecs) = jacobi(&kh);
    let top = vals.iter().fold(0.0f64, |a, v| a.max(v.abs()));
    let zero: Vec<usize> = (0..n)
        .filter(|&i| vals[i].abs() <= RIGID_TOLERANCE * top)
        .collect();
    match zero.len() {
        0 => Ok(None),
        1 => {
            // The kinematic rotation z_b = ρ_b; check it is the null vector found.
            let z: Vec<f64> = train.bodies.iter().map(|b| b.speed_ratio.value()).collect();
            let kz = super::linalg::mat_vec(&k, &z);
            let kn = k.iter().flatten().fold(0.0f64, |a, v| a.max(v.abs()));
            let zn = z.iter().fold(0.0f64, |a, v| a.max(v.abs()));
            if kz.iter().all(|v| v.abs() <= 1e-10 * kn * zn) {
                Ok(Some(z))
            } else {
                Err(StaticsError::Unsupported {
                    bodies: free_bodies(train, &vecs, &zero, &sq),
                })
            }
        }
        _ => Err(StaticsError::Unsupported {
            bodies: free_bodies(train, &vecs, &zero, &sq),
        }),
    }
}

fn free_bodies(train: &GearTrain, vecs: &[Vec<f64>], zero: &[usize], sq: &[f64]) -> Vec<String> {
    let n = train.dof();
    (0..n)
        .filter(|&i| zero.iter().any(|&k| (vecs[i][k] / sq[i]).abs() > 1e-6))
        .map(|i| train.bodies[i].name.clone())
        .collect()
}

/// Solve K q = rhs over the engaged meshes, with the free rotation z (if any) removed:
/// [K Mz; (Mz)ᵀ 0] [q; λ] = [rhs; 0]. `None` if singular (a body left free by open meshes).
pub fn solve_static(
    train: &GearTrain,
    engaged: &[bool],
    rhs: &[f64],
    free: Option<&[f64]>,
) -> Option<Vec<f64>> {
    let n = train.dof();
    let k = train.stiffness(engaged, 0.0, None);
    match free {
        None => solve(&k, rhs),
        Some(z) => {
            let mz: Vec<f64> = z.iter().zip(train.mass()).map(|(a, m)| a * m).collect();
            let scale = k.iter().flatten().fold(0.0f64, |a, v| a.max(v.abs()))
                / mz.iter().fold(0.0f64, |a, v| a.max(v.abs()));
            let mut a = vec![vec![0.0; n + 1]; n + 1];
            for i in 0..n {
                a[i][..n].copy_from_slice(&k[i]);
                a[i][n] = mz[i] * scale;
                a[n][i] = mz[i] * scale;
            }
            let mut b = rhs.to_vec();
            b.push(0.0);
            let x = solve(&a, &b)?;
            Some(x[..n].to_vec())
        }
    }
}

/// The generalised forces at rest for a contact state (pre-load magnitude `preload`).
fn static_rhs(train: &GearTrain, state: &[ContactState], preload: f64) -> Vec<f64> {
    let n = train.dof();
    let mut rhs = train.constant_torque(preload);
    for (m, mesh) in train.meshes.iter().enumerate() {
        if state[m] == ContactState::BackFlank {
            let g = mesh.vector(n);
            for i in 0..n {
                rhs[i] -= g[i] * mesh.stiffness_mean * mesh.clearance;
            }
        }
    }
    rhs
}

/// Mesh forces of every mesh closed for a right-hand side (N).
fn closed_forces(train: &GearTrain, rhs: &[f64], free: Option<&[f64]>) -> Option<Vec<f64>> {
    let q = solve_static(train, &train.all_engaged(), rhs, free)?;
    let n = train.dof();
    Some(
        train
            .meshes
            .iter()
            .map(|m| m.stiffness_mean * dot(&m.vector(n), &q))
            .collect(),
    )
}

/// Contact states in trial order: fewest meshes out of contact first, then lexicographic.
fn states_in_order(meshes: usize) -> impl Iterator<Item = Vec<ContactState>> {
    const ORDER: [ContactState; 3] = [
        ContactState::Contact,
        ContactState::Open,
        ContactState::BackFlank,
    ];
    let total = 3usize.pow(meshes as u32);
    let mut all: Vec<Vec<ContactState>> = (0..total)
        .map(|mut code| {
            (0..meshes)
                .map(|_| {
                    let s = ORDER[code % 3];
                    code /= 3;
                    s
                })
                .collect()
        })
        .collect();
    all.sort_by_key(|s| s.iter().filter(|&&c| c != ContactState::Contact).count());
    all.into_iter()
}

/// Most meshes for the exhaustive state search (3^M states).
pub const MAX_STATE_SEARCH_MESHES: usize = 10;

/// Statics at mean stiffness with pre-load magnitude `preload`.
pub fn statics(train: &GearTrain, preload: f64) -> Result<TrainStatics, StaticsError> {
    let n = train.dof();
    let free = free_rotation(train)?;
    let free = free.as_deref();
    if let Some(z) = free {
        let q = train.constant_torque(preload);
        let net = dot(z, &q);
        let size: f64 = q.iter().zip(z).map(|(a, b)| (a * b).abs()).sum();
        if net.abs() > BALANCE_TOLERANCE * size.max(f64::MIN_POSITIVE) {
            return Err(StaticsError::Unbalanced { net });
        }
    }
    // Release factors with every mesh closed.
    let pre_rhs = {
        let mut r = vec![0.0; n];
        if let Some(p) = &train.preload {
            for i in 0..n {
                r[i] = preload * p.pattern[i];
            }
        }
        r
    };
    let load_rhs = {
        let mut r = vec![0.0; n];
        for t in &train.torques {
            r[t.body] += t.torque;
        }
        r
    };
    let fp = closed_forces(train, &pre_rhs, free).ok_or(StaticsError::NoEquilibrium)?;
    let fl = closed_forces(train, &load_rhs, free).ok_or(StaticsError::NoEquilibrium)?;
    let release: Vec<Release> = fp
        .iter()
        .zip(&fl)
        .map(|(&p, &l)| Release {
            preload_force: p,
            load_force: l,
            factor: (l != 0.0 && (l.abs() > 1e-12 * p.abs())).then(|| -p / l),
        })
        .collect();
    let states: Box<dyn Iterator<Item = Vec<ContactState>>> =
        if train.meshes.len() <= MAX_STATE_SEARCH_MESHES {
            Box::new(states_in_order(train.meshes.len()))
        } else {
            Box::new(std::iter::once(vec![
                ContactState::Contact;
                train.meshes.len()
            ]))
        };
    for st in states {
        let engaged: Vec<bool> = st.iter().map(|s| s.engaged()).collect();
        let rhs = static_rhs(train, &st, preload);
        let Some(q) = solve_static(train, &engaged, &rhs, free) else {
            continue;
        };
        let u: Vec<f64> = train.meshes.iter().map(|m| dot(&m.vector(n), &q)).collect();
        let ok = train
            .meshes
            .iter()
            .enumerate()
            .all(|(m, mesh)| match st[m] {
                ContactState::Contact => u[m] >= 0.0,
                ContactState::Open => u[m] < 0.0 && u[m] > -mesh.clearance,
                ContactState::BackFlank => u[m] <= -mesh.clearance,
            });
        if ok {
            let force = train
                .meshes
                .iter()
                .enumerate()
                .map(|(m, mesh)| match st[m] {
                    ContactState::Contact => mesh.stiffness_mean * u[m],
                    ContactState::Open => 0.0,
                    ContactState::BackFlank => mesh.stiffness_mean * (u[m] + mesh.clearance),
                })
                .collect();
            return Ok(TrainStatics {
                q,
                deflection: u,
                force,
                state: st,
                release,
            });
        }
    }
    Err(StaticsError::NoEquilibrium)
}
