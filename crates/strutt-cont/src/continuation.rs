//! Pseudo-arclength continuation, generic over the problem R(z, p) = 0 (z ∈ ℝⁿ, p the
//! continuation parameter): harmonic balance in (coefficients, Ω) and shooting in
//! (initial state, Ω).
//!
//! With u = (z, p), a weighted inner product ⟨a, b⟩ = Σ w_i a_i b_i (weights 1/z_scale² on z,
//! 1/p_scale² on p, so that amplitude and frequency count alike) and the unit tangent t:
//!
//! ```text
//! predictor   u_pred = u_k + Δs t_k
//! corrector   R(z, p) = 0,  ⟨t_k, u − u_pred⟩ = 0            (Newton, Keller 1977)
//! tangent     [R_z R_p; (W t_k)ᵀ] t_{k+1} = [0; 1], normalised   (keeps ⟨t_k, t_{k+1}⟩ > 0)
//! ```
//!
//! Step control: a step is rejected (Δs halved) when the corrector needs more than
//! `max_corrector_iterations` or when the tangent turns by more than `max_turn_angle`
//! (a sharp fold is otherwise stepped over and mislocated); accepted steps grow or shrink
//! Δs from the corrector effort and the turning angle.
//!
//! Events between two accepted points are refined by the Illinois variant of regula falsi
//! on the arclength σ ∈ (0, Δs) from the earlier point (each trial point corrected on the
//! hyperplane ⟨t_k, u − u_k − σ t_k⟩ = 0):
//! - folds: sign change of dp/ds, refined to |dp/ds| ≤ `refine_tolerance`;
//! - problem monitors (period doubling, grazing, …): sign change of a value that the
//!   problem computes from its evaluated point, refined to |value| ≤ `refine_tolerance`;
//! - the end of the parameter window: the last point is placed on the boundary.
//!
//! Expected endings are an [`Outcome`], never a panic; the partial branch is kept.

use crate::linalg::DenseLu;
use serde::{Deserialize, Serialize};

/// A continuation option outside its allowed range (names the option and the range).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("invalid `{field}` = {value}: must be {allowed}")]
pub struct InvalidOption {
    /// Option name, e.g. `continuation.ds_min`.
    pub field: &'static str,
    /// The offending value, as written.
    pub value: String,
    /// The allowed range, in words.
    pub allowed: String,
}

/// A continuation problem R(z, p) = 0 with its Jacobians and a point-evaluation hook.
pub trait ContinuationProblem {
    /// What the problem computes at each accepted point (response summary, stability, …).
    type Point: Clone;
    /// Failure of the evaluation hook.
    type Error: std::fmt::Display;
    /// Number of unknowns n (without the parameter).
    fn dim(&self) -> usize;
    /// R(z, p) into `r`.
    fn residual(&mut self, z: &[f64], p: f64, r: &mut [f64]);
    /// R(z, p) into `r`, ∂R/∂z (row-major n × n) into `jz`, ∂R/∂p into `jp`.
    fn residual_jacobian(
        &mut self,
        z: &[f64],
        p: f64,
        r: &mut [f64],
        jz: &mut [f64],
        jp: &mut [f64],
    );
    /// Scale of the residual at p: convergence is ‖R‖∞ ≤ tolerance · scale.
    fn residual_scale(&self, _p: f64) -> f64 {
        1.0
    }
    /// Evaluate an accepted (or refined) point.
    fn evaluate(&mut self, z: &[f64], p: f64) -> Result<Self::Point, Self::Error>;
    /// Number of monitor functions whose sign changes are events.
    fn monitor_count(&self) -> usize {
        0
    }
    /// Value of monitor `i` at an evaluated point (NaN: undefined here, no event).
    fn monitor(&self, _point: &Self::Point, _i: usize) -> f64 {
        f64::NAN
    }
}

/// Options of the continuation driver (documented defaults; validated by [`Self::validate`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ContinuationOptions {
    /// First step Δs (weighted arclength; default 0.01).
    pub ds_initial: f64,
    /// Smallest step before giving up (default 1e-7).
    pub ds_min: f64,
    /// Largest step (default 0.05).
    pub ds_max: f64,
    /// Cap on accepted steps (default 20 000).
    pub max_steps: usize,
    /// Corrector iterations allowed per step (default 8).
    pub max_corrector_iterations: usize,
    /// Corrector iterations aimed at; fewer grow the step, more shrink it (default 3).
    pub target_iterations: usize,
    /// Largest turning angle of the tangent per step, radians (default 0.1).
    pub max_turn_angle: f64,
    /// Corrector tolerance: ‖R‖∞ ≤ tol · scale and weighted ‖Δu‖∞ ≤ tol (default 1e-10).
    pub tolerance: f64,
    /// Event refinement: |dp/ds| or |monitor| at most this (default 1e-10).
    pub refine_tolerance: f64,
    /// Cap on refinement iterations per event (default 60).
    pub max_refine_iterations: usize,
    /// Monitor step control: while a monitor approaches zero, Δs is at most half the
    /// linearly predicted distance to its zero, but not below this fraction of `ds_max`
    /// (default 0.02), so that an event interval shorter than a step is not jumped over.
    pub monitor_step_floor: f64,
    /// Scale of z in the arclength (default 1).
    pub z_scale: f64,
    /// Scale of p in the arclength (default 1).
    pub p_scale: f64,
}

impl Default for ContinuationOptions {
    fn default() -> Self {
        ContinuationOptions {
            ds_initial: 0.01,
            ds_min: 1e-7,
            ds_max: 0.05,
            max_steps: 20_000,
            max_corrector_iterations: 8,
            target_iterations: 3,
            max_turn_angle: 0.1,
            tolerance: 1e-10,
            refine_tolerance: 1e-10,
            max_refine_iterations: 60,
            monitor_step_floor: 0.02,
            z_scale: 1.0,
            p_scale: 1.0,
        }
    }
}

impl ContinuationOptions {
    /// Check ranges; the error names the option.
    pub fn validate(&self) -> Result<(), InvalidOption> {
        let bad = |field: &'static str, v: String, allowed: &str| InvalidOption {
            field,
            value: v,
            allowed: allowed.into(),
        };
        let pos = |x: f64| x.is_finite() && x > 0.0;
        if !pos(self.ds_min) {
            return Err(bad("continuation.ds_min", self.ds_min.to_string(), "> 0"));
        }
        if !(pos(self.ds_max) && self.ds_max >= self.ds_min) {
            return Err(bad(
                "continuation.ds_max",
                self.ds_max.to_string(),
                "≥ ds_min",
            ));
        }
        if !(self.ds_initial >= self.ds_min && self.ds_initial <= self.ds_max) {
            return Err(bad(
                "continuation.ds_initial",
                self.ds_initial.to_string(),
                "in [ds_min, ds_max]",
            ));
        }
        if self.max_steps == 0 {
            return Err(bad("continuation.max_steps", "0".into(), "≥ 1"));
        }
        if self.max_corrector_iterations < 2 || self.target_iterations == 0 {
            return Err(bad(
                "continuation.max_corrector_iterations",
                self.max_corrector_iterations.to_string(),
                "≥ 2 (and target_iterations ≥ 1)",
            ));
        }
        if !(pos(self.max_turn_angle) && self.max_turn_angle < 1.5) {
            return Err(bad(
                "continuation.max_turn_angle",
                self.max_turn_angle.to_string(),
                "in (0, 1.5) rad",
            ));
        }
        for (f, v) in [
            ("continuation.tolerance", self.tolerance),
            ("continuation.refine_tolerance", self.refine_tolerance),
        ] {
            if !(pos(v) && v < 1e-2) {
                return Err(bad(f, v.to_string(), "in (0, 1e-2)"));
            }
        }
        if !(pos(self.monitor_step_floor) && self.monitor_step_floor <= 1.0) {
            return Err(bad(
                "continuation.monitor_step_floor",
                self.monitor_step_floor.to_string(),
                "in (0, 1]",
            ));
        }
        if !(pos(self.z_scale) && pos(self.p_scale)) {
            return Err(bad(
                "continuation.z_scale",
                format!("{} / {}", self.z_scale, self.p_scale),
                "z_scale > 0 and p_scale > 0",
            ));
        }
        Ok(())
    }
}

/// How a continuation ended.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Outcome {
    /// The branch left the parameter window; its last point lies on the boundary.
    ReachedEnd,
    /// Δs fell below `ds_min` at parameter `omega` (corrector failures or turning).
    StepTooSmall {
        /// Parameter of the last accepted point.
        omega: f64,
    },
    /// Newton failed on the starting point at `omega`.
    NewtonFailed {
        /// Parameter where it failed.
        omega: f64,
    },
    /// `max_steps` accepted steps without reaching the end.
    MaxSteps,
    /// The branch turned back at a fold and left the window through its starting end at
    /// `omega`: the part of the window beyond the turning point is not covered by this
    /// branch (an undamped or strongly resonant curve can do this at its first fold).
    TurnedBack {
        /// The starting end, where the branch left the window.
        omega: f64,
        /// The furthest parameter the branch reached towards the end.
        furthest: f64,
    },
    /// The evaluation hook failed at `omega`.
    EvaluationFailed {
        /// Parameter of the failing point.
        omega: f64,
        /// The hook's message.
        message: String,
    },
}

impl Outcome {
    /// Whether the branch was traced over the whole window.
    pub fn is_complete(&self) -> bool {
        matches!(self, Outcome::ReachedEnd)
    }
}

impl Outcome {
    /// The sentence of [`Display`](std::fmt::Display) with the continuation parameter named
    /// `at(value)` (e.g. `|v| format!("{v} rpm")` when the parameter is a speed in rpm, not Ω).
    pub fn describe(&self, at: impl Fn(f64) -> String) -> String {
        match self {
            Outcome::ReachedEnd => "reached the end of the window".into(),
            Outcome::StepTooSmall { omega } => {
                format!("step fell below its minimum at {}", at(*omega))
            }
            Outcome::NewtonFailed { omega } => {
                format!("Newton failed on the starting point at {}", at(*omega))
            }
            Outcome::MaxSteps => "stopped at the maximum number of steps".into(),
            Outcome::TurnedBack { omega, furthest } => format!(
                "turned back at a fold at {} and left the window through its start {}; the rest of the window is not covered",
                at(*furthest),
                at(*omega)
            ),
            Outcome::EvaluationFailed { omega, message } => {
                format!("evaluation failed at {}: {message}", at(*omega))
            }
        }
    }
}

impl std::fmt::Display for Outcome {
    /// A sentence for tables and reports (the JSON form is the serde one).
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.describe(|w| format!("Ω = {w:.6}")))
    }
}

/// One accepted point of a branch.
#[derive(Debug, Clone)]
pub struct BranchPoint<P> {
    /// Weighted arclength from the start.
    pub s: f64,
    /// Unknowns z.
    pub z: Vec<f64>,
    /// Parameter p.
    pub p: f64,
    /// Parameter component of the unit tangent, dp/ds (its sign change marks a fold).
    pub dp_ds: f64,
    /// Corrector iterations spent on this point.
    pub iterations: usize,
    /// The problem's evaluation.
    pub data: P,
}

/// What an event is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EventKind {
    /// A fold (turning point in p).
    Fold,
    /// A sign change of problem monitor `i`.
    Monitor(usize),
}

/// A refined event.
#[derive(Debug, Clone)]
pub struct Event<P> {
    /// Kind.
    pub kind: EventKind,
    /// The refined point (its `dp_ds` is the refined tangent component).
    pub point: BranchPoint<P>,
    /// |indicator| reached: |dp/ds| for folds, |monitor| for monitors.
    pub indicator: f64,
    /// Refinement iterations.
    pub iterations: usize,
    /// Index of the accepted point before the event.
    pub after_index: usize,
}

/// Work counters.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct Stats {
    /// Accepted steps.
    pub accepted: usize,
    /// Rejected steps (corrector failure or turning angle).
    pub rejected: usize,
    /// Corrector (Newton) iterations over accepted and rejected steps, start included.
    pub newton_iterations: usize,
    /// Corrector iterations spent refining events.
    pub refine_iterations: usize,
    /// Evaluation-hook calls.
    pub evaluations: usize,
}

/// A continued branch.
#[derive(Debug, Clone)]
pub struct Branch<P> {
    /// Accepted points in arclength order.
    pub points: Vec<BranchPoint<P>>,
    /// Refined events in arclength order.
    pub events: Vec<Event<P>>,
    /// How it ended.
    pub outcome: Outcome,
    /// Work counters.
    pub stats: Stats,
}

/// Driver workspace (allocation-free inner loops once built).
struct Driver<'a, Q: ContinuationProblem> {
    q: &'a mut Q,
    o: ContinuationOptions,
    n: usize,
    w: Vec<f64>,
    r: Vec<f64>,
    jz: Vec<f64>,
    jp: Vec<f64>,
    a: Vec<f64>,
    lu: DenseLu,
    lu_n: DenseLu,
    stats: Stats,
}

/// A point of the branch with its tangent, as the driver keeps it.
#[derive(Clone)]
struct State {
    u: Vec<f64>,
    t: Vec<f64>,
    s: f64,
}

impl<'a, Q: ContinuationProblem> Driver<'a, Q> {
    fn new(q: &'a mut Q, o: ContinuationOptions) -> Self {
        let n = q.dim();
        let mut w = vec![1.0 / (o.z_scale * o.z_scale); n + 1];
        w[n] = 1.0 / (o.p_scale * o.p_scale);
        Driver {
            q,
            o,
            n,
            w,
            r: vec![0.0; n],
            jz: vec![0.0; n * n],
            jp: vec![0.0; n],
            a: vec![0.0; (n + 1) * (n + 1)],
            lu: DenseLu::new(n + 1),
            lu_n: DenseLu::new(n),
            stats: Stats::default(),
        }
    }

    fn wdot(&self, a: &[f64], b: &[f64]) -> f64 {
        a.iter()
            .zip(b)
            .zip(&self.w)
            .map(|((x, y), w)| w * x * y)
            .sum()
    }

    fn normalise(&self, t: &mut [f64]) {
        let nrm = self.wdot(t, t).sqrt();
        t.iter_mut().for_each(|v| *v /= nrm);
    }

    /// Fill the bordered matrix [[R_z, R_p], [(W t)ᵀ]] at u (also fills r).
    fn bordered(&mut self, u: &[f64], t: &[f64]) {
        let n = self.n;
        self.q
            .residual_jacobian(&u[..n], u[n], &mut self.r, &mut self.jz, &mut self.jp);
        for i in 0..n {
            self.a[i * (n + 1)..i * (n + 1) + n].copy_from_slice(&self.jz[i * n..(i + 1) * n]);
            self.a[i * (n + 1) + n] = self.jp[i];
        }
        let last = &mut self.a[n * (n + 1)..];
        for ((a, w), t) in last.iter_mut().zip(&self.w).zip(t) {
            *a = w * t;
        }
    }

    /// Newton at fixed p from z (overwritten). Returns iterations or None.
    fn solve_fixed(&mut self, z: &mut [f64], p: f64) -> Option<usize> {
        let n = self.n;
        let scale = self.q.residual_scale(p);
        let cap = 4 * self.o.max_corrector_iterations;
        for it in 1..=cap {
            self.q
                .residual_jacobian(z, p, &mut self.r, &mut self.jz, &mut self.jp);
            let mut dz = self.r.clone();
            if !self.lu_n.solve(&self.jz, &mut dz) {
                return None;
            }
            let res = self.r.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            let step = dz.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            for i in 0..n {
                z[i] -= dz[i];
            }
            self.stats.newton_iterations += 1;
            if res <= self.o.tolerance * scale && step <= self.o.tolerance * self.o.z_scale {
                return Some(it);
            }
            if !res.is_finite() {
                return None;
            }
        }
        None
    }

    /// Corrector on the hyperplane ⟨t, u − u_pred⟩ = 0 from u = u_pred (overwritten).
    /// Returns the number of linear solves (Jacobian factorisations) spent.
    fn correct(&mut self, u: &mut [f64], t: &[f64]) -> Option<usize> {
        let n = self.n;
        let pred = u.to_vec();
        let mut prev_res = f64::INFINITY;
        let mut last_step = f64::INFINITY;
        let mut du = vec![0.0; n + 1];
        for it in 0..=self.o.max_corrector_iterations {
            self.bordered(u, t);
            let scale = self.q.residual_scale(u[n]);
            let res = self.r.iter().fold(0.0f64, |m, v| m.max(v.abs()));
            if !res.is_finite() || (it > 2 && res > 2.0 * prev_res) {
                return None;
            }
            // Converged when the residual is small and the last Newton step was small
            // (the hyperplane equation is linear, so it holds after any step).
            if res <= self.o.tolerance * scale && last_step <= self.o.tolerance.sqrt() {
                return Some(it);
            }
            if it == self.o.max_corrector_iterations {
                break;
            }
            prev_res = res;
            du[..n].copy_from_slice(&self.r);
            let diff: f64 = (0..=n).map(|j| self.w[j] * t[j] * (u[j] - pred[j])).sum();
            du[n] = diff;
            if !self.lu.solve(&self.a, &mut du) {
                return None;
            }
            let mut step = 0.0f64;
            for j in 0..=n {
                u[j] -= du[j];
                step = step.max(du[j].abs() * self.w[j].sqrt());
            }
            last_step = step;
            self.stats.newton_iterations += 1;
        }
        None
    }

    /// Unit tangent at u with the bordering row from `t_prev` (orientation kept).
    fn tangent(&mut self, u: &[f64], t_prev: &[f64]) -> Option<Vec<f64>> {
        let n = self.n;
        self.bordered(u, t_prev);
        let mut t = vec![0.0; n + 1];
        t[n] = 1.0;
        if !self.lu.solve(&self.a, &mut t) {
            return None;
        }
        self.normalise(&mut t);
        Some(t)
    }

    /// The point at arclength σ from `base` (predictor + corrector), with its tangent.
    fn point_at(&mut self, base: &State, sigma: f64) -> Option<(Vec<f64>, Vec<f64>, usize)> {
        let mut u: Vec<f64> = base
            .u
            .iter()
            .zip(&base.t)
            .map(|(a, b)| a + sigma * b)
            .collect();
        let its = self.correct(&mut u, &base.t)?;
        // The corrector's convergence test left the bordered matrix at the converged point
        // (row W·base.t) in `self.a`: the tangent needs only its factorisation.
        let n = self.n;
        let mut t = vec![0.0; n + 1];
        t[n] = 1.0;
        if !self.lu.solve(&self.a, &mut t) {
            return None;
        }
        self.normalise(&mut t);
        Some((u, t, its))
    }

    fn make_point(
        &mut self,
        u: &[f64],
        t: &[f64],
        s: f64,
        iterations: usize,
    ) -> Result<BranchPoint<Q::Point>, Q::Error> {
        let n = self.n;
        self.stats.evaluations += 1;
        let data = self.q.evaluate(&u[..n], u[n])?;
        Ok(BranchPoint {
            s,
            z: u[..n].to_vec(),
            p: u[n],
            dp_ds: t[n],
            iterations,
            data,
        })
    }

    /// Illinois regula falsi on σ ∈ (a, b) for f(σ) = 0 with f(a) = fa, f(b) = fb of
    /// opposite signs, σ the arclength from `base`. `f` maps (u, t) to the indicator (and
    /// the evaluated point when it needs one).
    #[allow(clippy::type_complexity, clippy::too_many_arguments)]
    fn refine(
        &mut self,
        base: &State,
        a: f64,
        fa: f64,
        b: f64,
        fb: f64,
        f: &mut dyn FnMut(&mut Self, &[f64], &[f64]) -> Option<(f64, Option<Q::Point>)>,
    ) -> Option<(Vec<f64>, Vec<f64>, f64, usize, Option<Q::Point>)> {
        let ds = b - a;
        let (mut a, mut fa, mut b, mut fb) = (a, fa, b, fb);
        let mut side = 0i8;
        let mut best = None;
        for it in 1..=self.o.max_refine_iterations {
            let mut c = (a * fb - b * fa) / (fb - fa);
            if !(c > a && c < b) {
                c = 0.5 * (a + b);
            }
            let (u, t, its) = self.point_at(base, c)?;
            self.stats.refine_iterations += its;
            let (fc, pt) = f(self, &u, &t)?;
            let done = fc.abs() <= self.o.refine_tolerance || (b - a) <= 1e-14 * ds;
            best = Some((u, t, c, it, pt));
            if done {
                break;
            }
            if (fc > 0.0) == (fb > 0.0) {
                b = c;
                fb = fc;
                if side == 1 {
                    fa *= 0.5;
                }
                side = 1;
            } else {
                a = c;
                fa = fc;
                if side == -1 {
                    fb *= 0.5;
                }
                side = -1;
            }
        }
        best
    }
}

/// Trace the branch of R(z, p) = 0 from the guess `z0` at `p0` towards `p_end`, within the
/// window [min(p0, p_end), max(p0, p_end)].
pub fn continue_branch<Q: ContinuationProblem>(
    q: &mut Q,
    z0: &[f64],
    p0: f64,
    p_end: f64,
    opts: &ContinuationOptions,
) -> Branch<Q::Point> {
    let mut d = Driver::new(q, *opts);
    let n = d.n;
    let (lo, hi) = (p0.min(p_end), p0.max(p_end));
    let mut branch = Branch {
        points: Vec::new(),
        events: Vec::new(),
        outcome: Outcome::MaxSteps,
        stats: Stats::default(),
    };
    let mut furthest = p0;
    let finish = |mut b: Branch<Q::Point>, outcome: Outcome, stats: Stats| {
        b.outcome = outcome;
        b.stats = stats;
        b
    };
    // Starting point at fixed p0.
    let mut z = z0.to_vec();
    let Some(its0) = d.solve_fixed(&mut z, p0) else {
        let st = d.stats;
        return finish(branch, Outcome::NewtonFailed { omega: p0 }, st);
    };
    let mut u = z.clone();
    u.push(p0);
    // Initial tangent: bordering row e_p gives dp = 1; orient towards p_end.
    let mut e = vec![0.0; n + 1];
    e[n] = 1.0 / d.w[n];
    let Some(mut t) = d.tangent(&u, &e) else {
        let st = d.stats;
        return finish(branch, Outcome::NewtonFailed { omega: p0 }, st);
    };
    if (t[n] > 0.0) != (p_end > p0) {
        t.iter_mut().for_each(|v| *v = -*v);
    }
    match d.make_point(&u, &t, 0.0, its0) {
        Ok(p) => branch.points.push(p),
        Err(m) => {
            let st = d.stats;
            return finish(
                branch,
                Outcome::EvaluationFailed {
                    omega: p0,
                    message: m.to_string(),
                },
                st,
            );
        }
    }
    let mut state = State { u, t, s: 0.0 };
    let mut ds = opts.ds_initial;
    let n_mon = d.q.monitor_count();
    loop {
        if d.stats.accepted >= opts.max_steps {
            let st = d.stats;
            return finish(branch, Outcome::MaxSteps, st);
        }
        // Predictor–corrector with step control.
        let attempt = d.point_at(&state, ds);
        let accepted = match attempt {
            None => None,
            Some((u, t, its)) => {
                let cosang = d.wdot(&state.t, &t).clamp(-1.0, 1.0);
                let angle = cosang.acos();
                if angle > opts.max_turn_angle && ds > opts.ds_min {
                    None
                } else {
                    Some((u, t, its, angle))
                }
            }
        };
        let Some((u_new, t_new, its, angle)) = accepted else {
            d.stats.rejected += 1;
            ds *= 0.5;
            if ds < opts.ds_min {
                let st = d.stats;
                let omega = state.u[n];
                return finish(branch, Outcome::StepTooSmall { omega }, st);
            }
            continue;
        };
        d.stats.accepted += 1;
        let s_new = state.s + ds;
        let p_new = u_new[n];
        furthest = if p_end > p0 {
            furthest.max(p_new.min(hi))
        } else {
            furthest.min(p_new.max(lo))
        };
        // Leaving the window: place the last point on the boundary and stop.
        if p_new > hi || p_new < lo {
            let bound = if p_new > hi { hi } else { lo };
            let f0 = state.u[n] - bound;
            let f1 = p_new - bound;
            let mut fb = |_: &mut Driver<'_, Q>, u: &[f64], _: &[f64]| Some((u[n] - bound, None));
            let (ub, tb, sig, _) = match d.refine(&state, 0.0, f0, ds, f1, &mut fb) {
                Some((u, t, c, it, _)) => (u, t, c, it),
                None => (u_new.clone(), t_new.clone(), ds, 0),
            };
            let base_idx = branch.points.len() - 1;
            detect_events(&mut d, &mut branch, &state, sig, &ub, &tb, n_mon, base_idx);
            match d.make_point(&ub, &tb, state.s + sig, its) {
                Ok(p) => {
                    // Events between the last point and the boundary are checked on the
                    // boundary point.
                    branch.points.push(p);
                    let st = d.stats;
                    let outcome = if bound == p_end {
                        Outcome::ReachedEnd
                    } else {
                        Outcome::TurnedBack {
                            omega: bound,
                            furthest,
                        }
                    };
                    let mut b = finish(branch, outcome, st);
                    b.events.sort_by(|x, y| x.point.s.total_cmp(&y.point.s));
                    return b;
                }
                Err(m) => {
                    let st = d.stats;
                    return finish(
                        branch,
                        Outcome::EvaluationFailed {
                            omega: ub[n],
                            message: m.to_string(),
                        },
                        st,
                    );
                }
            }
        }
        let base_idx = branch.points.len() - 1;
        match d.make_point(&u_new, &t_new, s_new, its) {
            Ok(p) => branch.points.push(p),
            Err(m) => {
                let st = d.stats;
                return finish(
                    branch,
                    Outcome::EvaluationFailed {
                        omega: p_new,
                        message: m.to_string(),
                    },
                    st,
                );
            }
        }
        detect_events(
            &mut d,
            &mut branch,
            &state,
            ds,
            &u_new,
            &t_new,
            n_mon,
            base_idx,
        );
        // Step adaptation from the corrector effort and the turning angle.
        let mut factor: f64 = if its < opts.target_iterations {
            1.5
        } else if its > opts.target_iterations {
            0.7
        } else {
            1.0
        };
        if angle > 0.0 {
            factor = factor.min(0.9 * opts.max_turn_angle / angle).max(0.25);
        }
        let mut ds_next = (ds * factor).clamp(opts.ds_min, opts.ds_max);
        if let [.., prev, last] = branch.points.as_slice() {
            for i in 0..n_mon {
                let (m0, m1) = (d.q.monitor(&prev.data, i), d.q.monitor(&last.data, i));
                let slope = (m1 - m0) / ds;
                if m1.is_finite() && slope.is_finite() && m1 * slope < 0.0 {
                    let reach = 0.5 * (m1 / slope).abs();
                    ds_next = ds_next.min(reach.max(opts.monitor_step_floor * opts.ds_max));
                }
            }
        }
        ds = ds_next.max(opts.ds_min);
        state = State {
            u: u_new,
            t: t_new,
            s: s_new,
        };
    }
}

/// Detect and refine the events between `state` and the point at arclength `ds` from it.
#[allow(clippy::too_many_arguments)]
fn detect_events<Q: ContinuationProblem>(
    d: &mut Driver<'_, Q>,
    branch: &mut Branch<Q::Point>,
    state: &State,
    ds: f64,
    u_new: &[f64],
    t_new: &[f64],
    n_mon: usize,
    base_idx: usize,
) {
    let n = d.n;
    // Fold: sign change of dp/ds.
    let (f0, f1) = (state.t[n], t_new[n]);
    if f0 != 0.0 && (f0 > 0.0) != (f1 > 0.0) {
        let mut ff = |_: &mut Driver<'_, Q>, _: &[f64], t: &[f64]| Some((t[n], None));
        if let Some((u, t, sig, it, _)) = d.refine(state, 0.0, f0, ds, f1, &mut ff)
            && let Ok(pt) = d.make_point(&u, &t, state.s + sig, 0)
        {
            branch.events.push(Event {
                kind: EventKind::Fold,
                indicator: t[n].abs(),
                point: pt,
                iterations: it,
                after_index: base_idx,
            });
        }
    }
    if n_mon == 0 {
        return;
    }
    // Monitors: values at both ends from the evaluated points.
    let Some(prev) = branch.points.get(base_idx) else {
        return;
    };
    let prev_data = prev.data.clone();
    let new_data = match branch.points.get(base_idx + 1) {
        Some(p) if (p.p - u_new[n]).abs() == 0.0 => p.data.clone(),
        _ => match d.q.evaluate(&u_new[..n], u_new[n]) {
            Ok(p) => p,
            Err(_) => return,
        },
    };
    let before = base_idx
        .checked_sub(1)
        .and_then(|k| branch.points.get(k))
        .map(|p| (p.s, p.data.clone()));
    for i in 0..n_mon {
        let m0 = d.q.monitor(&prev_data, i);
        let m1 = d.q.monitor(&new_data, i);
        if !(m0.is_finite() && m1.is_finite()) || m0 == 0.0 {
            continue;
        }
        // Brackets (σ_a, m_a, σ_b, m_b) with a sign change.
        let mut brackets: Vec<(f64, f64, f64, f64)> = Vec::new();
        if (m0 > 0.0) != (m1 > 0.0) {
            brackets.push((0.0, m0, ds, m1));
        } else if let Some((s_prev, data_prev)) = &before {
            // A dip that crosses zero and returns within one step: fit the parabola
            // through the last three values; if its vertex lies inside this step with the
            // opposite sign, evaluate there and refine both crossings.
            let mp = d.q.monitor(data_prev, i);
            let (x0, x1, x2) = (s_prev - state.s, 0.0, ds);
            if let Some(vertex) = parabola_vertex([x0, x1, x2], [mp, m0, m1])
                && vertex.0 > 0.0
                && vertex.0 < ds
                && (vertex.1 > 0.0) != (m0 > 0.0)
                && let Some((u, _, its)) = d.point_at(state, vertex.0)
            {
                d.stats.refine_iterations += its;
                d.stats.evaluations += 1;
                if let Ok(pt) = d.q.evaluate(&u[..n], u[n]) {
                    let mv = d.q.monitor(&pt, i);
                    if mv.is_finite() && (mv > 0.0) != (m0 > 0.0) {
                        brackets.push((0.0, m0, vertex.0, mv));
                        brackets.push((vertex.0, mv, ds, m1));
                    }
                }
            }
        }
        for (a, ma, b, mb) in brackets {
            let mut fm = |dr: &mut Driver<'_, Q>, u: &[f64], _: &[f64]| {
                dr.stats.evaluations += 1;
                let pt = dr.q.evaluate(&u[..n], u[n]).ok()?;
                let v = dr.q.monitor(&pt, i);
                v.is_finite().then_some((v, Some(pt)))
            };
            if let Some((u, t, sig, it, Some(pt))) = d.refine(state, a, ma, b, mb, &mut fm) {
                let indicator = d.q.monitor(&pt, i).abs();
                branch.events.push(Event {
                    kind: EventKind::Monitor(i),
                    indicator,
                    point: BranchPoint {
                        s: state.s + sig,
                        z: u[..n].to_vec(),
                        p: u[n],
                        dp_ds: t[n],
                        iterations: 0,
                        data: pt,
                    },
                    iterations: it,
                    after_index: base_idx,
                });
            }
        }
    }
}

/// Vertex (x*, y*) of the parabola through three points, if it is curved.
fn parabola_vertex(x: [f64; 3], y: [f64; 3]) -> Option<(f64, f64)> {
    // Newton divided differences: q(s) = y0 + d1 (s − x0) + d2 (s − x0)(s − x1).
    let d01 = (y[1] - y[0]) / (x[1] - x[0]);
    let d12 = (y[2] - y[1]) / (x[2] - x[1]);
    let d2 = (d12 - d01) / (x[2] - x[0]);
    if !(d2.is_finite() && d2 != 0.0) {
        return None;
    }
    let xs = 0.5 * (x[0] + x[1]) - 0.5 * d01 / d2;
    let ys = y[0] + d01 * (xs - x[0]) + d2 * (xs - x[0]) * (xs - x[1]);
    Some((xs, ys))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The unit circle z² + p² = 1: folds at p = ±1 (z = 0), a closed-form oracle for the
    /// driver alone.
    struct Circle;
    impl ContinuationProblem for Circle {
        type Point = ();
        type Error = String;
        fn dim(&self) -> usize {
            1
        }
        fn residual(&mut self, z: &[f64], p: f64, r: &mut [f64]) {
            r[0] = z[0] * z[0] + p * p - 1.0;
        }
        fn residual_jacobian(
            &mut self,
            z: &[f64],
            p: f64,
            r: &mut [f64],
            jz: &mut [f64],
            jp: &mut [f64],
        ) {
            self.residual(z, p, r);
            jz[0] = 2.0 * z[0];
            jp[0] = 2.0 * p;
        }
        fn evaluate(&mut self, _z: &[f64], _p: f64) -> Result<(), String> {
            Ok(())
        }
    }

    #[test]
    fn circle_fold_is_refined_and_a_branch_that_turns_back_is_incomplete() {
        // From (z, p) = (1, 0) towards p = 2: the branch folds at p = 1 and leaves the
        // window [0, 2] through p = 0 at z = −1. |dp/ds| ≤ 1e-10 at the refined fold means
        // |z| ≲ 1e-10 there, so |p − 1| ≲ 1e-20: tolerance 1e-12 on p, 1e-9 on z.
        let b = continue_branch(
            &mut Circle,
            &[1.0],
            0.0,
            2.0,
            &ContinuationOptions::default(),
        );
        // It left through its start: not a complete trace of [0, 2].
        match b.outcome {
            Outcome::TurnedBack { omega, furthest } => {
                assert_eq!(omega, 0.0);
                assert!((furthest - 1.0).abs() < 1e-2, "{furthest}");
            }
            ref o => panic!("{o:?}"),
        }
        assert!(!b.outcome.is_complete());
        assert_eq!(b.events.len(), 1);
        let f = &b.events[0];
        assert_eq!(f.kind, EventKind::Fold);
        assert!((f.point.p - 1.0).abs() < 1e-12 && f.point.z[0].abs() < 1e-9);
        let last = b.points.last().unwrap();
        assert!(last.p.abs() < 1e-10 && (last.z[0] + 1.0).abs() < 1e-9);
        // Half a circle: s sums the tangent projections of the steps, sin Δα ≈ Δα(1 − Δα²/6)
        // for the unit circle, so with Δα ≤ ds_max = 0.05 it is π to within ≈ 0.05²/6·π ≈ 1.3e-3.
        assert!((last.s - std::f64::consts::PI).abs() < 2e-3, "{}", last.s);
    }

    #[test]
    fn newton_failure_at_the_start_is_an_outcome() {
        // No real solution of z² + p² = 1 at p = 2.
        let b = continue_branch(
            &mut Circle,
            &[1.0],
            2.0,
            3.0,
            &ContinuationOptions::default(),
        );
        assert_eq!(b.outcome, Outcome::NewtonFailed { omega: 2.0 });
        assert!(b.points.is_empty());
    }
}
