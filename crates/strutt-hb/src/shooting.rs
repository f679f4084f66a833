//! The exact periodic solution of the linear drive by shooting, the independent check of
//! linear harmonic balance: with y' = A(τ) y + g(τ) and period T,
//!
//! ```text
//! y(T) = Φ(T) y₀ + y_p(T)   ⇒   y₀ = (I − Φ)⁻¹ y_p(T)
//! ```
//!
//! where Φ is the monodromy (homogeneous solutions from e₁, e₂) and y_p the forced solution
//! from rest, both from the workspace's one RK4 ([`strutt_ode::Rk4`]) with a fine step.

use strutt_model::system::AsSystem;
use strutt_model::{GearMesh, Params};
use strutt_ode::Rk4;

/// Initial state y₀ = (x(0), x'(0)) of the periodic orbit of the linear drive
/// (backlash ignored) at `params.omega`, with `steps` RK4 steps per period. `None` if
/// I − Φ is singular (a multiplier at +1).
pub fn linear_periodic_state(params: &Params, steps: usize) -> Option<[f64; 2]> {
    let p = Params {
        backlash: 0.0,
        ..params.clone()
    };
    let t = p.period();
    let rk = Rk4::new(t / steps as f64);
    let mesh = GearMesh::new(p);
    let hom = AsSystem(mesh.homogeneous());
    let mut c1 = [1.0, 0.0];
    let mut c2 = [0.0, 1.0];
    rk.integrate(&hom, 0.0, &mut c1, steps, |_, _, _| {});
    rk.integrate(&hom, 0.0, &mut c2, steps, |_, _, _| {});
    let mut yp = [0.0, 0.0];
    rk.integrate(&mesh, 0.0, &mut yp, steps, |_, _, _| {});
    // (I − Φ) y₀ = y_p(T), Φ = [c1 c2] by columns; Cramer's rule for the 2 × 2.
    let (a, b, c, d) = (1.0 - c1[0], -c2[0], -c1[1], 1.0 - c2[1]);
    let det = a * d - b * c;
    if det == 0.0 || !det.is_finite() {
        return None;
    }
    Some([(d * yp[0] - b * yp[1]) / det, (a * yp[1] - c * yp[0]) / det])
}

/// The periodic orbit of the linear drive sampled at `samples` + 1 equally spaced times
/// over one period (RK4 from the shooting state, `steps` per period, `steps` a multiple of
/// `samples`): (τ, x, x').
pub fn linear_periodic_orbit(
    params: &Params,
    steps: usize,
    samples: usize,
) -> Option<Vec<(f64, f64, f64)>> {
    let y0 = linear_periodic_state(params, steps)?;
    let p = Params {
        backlash: 0.0,
        ..params.clone()
    };
    let rk = Rk4::new(p.period() / steps as f64);
    let mesh = GearMesh::new(p);
    let every = (steps / samples).max(1);
    let mut out = Vec::with_capacity(samples + 1);
    let mut y = y0;
    rk.integrate(&mesh, 0.0, &mut y, steps, |k, t, y| {
        if k % every == 0 {
            out.push((t, y[0], y[1]));
        }
    });
    Some(out)
}
