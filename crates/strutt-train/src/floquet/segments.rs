//! The constant segments of the common period: between every stiffness switch of every
//! piecewise-constant mesh (all its cycles in T), with the piece each such mesh is on.
//!
//! A segment bounded by two consecutive switches of the same mesh is one whole piece of it:
//! its length is taken as the piece's length Δθ_j / Ω_m (the same bits for every cycle), not
//! as the difference of the two switch times, so that repeated segments can share one
//! matrix exponential exactly.

use super::system::{FloquetSystem, MeshProfile};
use std::f64::consts::PI;

/// Switch times closer than this many ulps of T are one switch.
const COINCIDENT_ULPS: f64 = 4.0;

/// One switch: piecewise mesh `mesh` enters piece `piece` at `t`.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Event {
    t: f64,
    mesh: u32,
    piece: u32,
}

/// The segments of one period (reused across points: no allocation once grown).
#[derive(Debug, Default)]
pub(crate) struct Segments {
    /// Start τ of each segment.
    pub t0: Vec<f64>,
    /// Length of each segment.
    pub len: Vec<f64>,
    /// Piece index of each piecewise mesh on each segment (segment-major, `npw` each).
    pub pieces: Vec<u32>,
    /// Class key (mixed radix of the pieces) when the piece counts allow one.
    pub key: Vec<Option<u64>>,
    /// Indices (into `sys.meshes`) of the piecewise meshes.
    pub pw: Vec<usize>,
    events: Vec<Event>,
    cur: Vec<u32>,
}

impl Segments {
    /// Number of segments.
    pub fn count(&self) -> usize {
        self.t0.len()
    }

    /// Build the segments of `sys` over one period `period`.
    pub fn build(&mut self, sys: &FloquetSystem, period: f64) {
        self.t0.clear();
        self.len.clear();
        self.pieces.clear();
        self.key.clear();
        self.pw.clear();
        self.events.clear();
        self.cur.clear();
        for (k, m) in sys.meshes.iter().enumerate() {
            if matches!(m.profile, MeshProfile::Pieces { .. }) {
                self.pw.push(k);
            }
        }
        let npw = self.pw.len();
        // Mixed-radix class key, if it fits in 63 bits.
        let mut radix = Vec::with_capacity(npw);
        let mut r: Option<u64> = Some(1);
        for (i, &k) in self.pw.iter().enumerate() {
            let MeshProfile::Pieces {
                starts, lengths, ..
            } = &sys.meshes[k].profile
            else {
                unreachable!()
            };
            radix.push(r.unwrap_or(0));
            r = r.and_then(|r| r.checked_mul(starts.len() as u64));
            let m = &sys.meshes[k];
            let c = m.cycles as f64;
            // Piece at τ = 0: θ = −2πγ.
            let th0 = (-2.0 * PI * m.phase).rem_euclid(2.0 * PI);
            let first = (0..starts.len())
                .find(|&j| (th0 - starts[j]).rem_euclid(2.0 * PI) < lengths[j])
                .unwrap_or(starts.len() - 1);
            self.cur.push(first as u32);
            for cyc in 0..m.cycles {
                for (j, &s) in starts.iter().enumerate() {
                    // θ_m(τ) = Ω_m τ − 2πγ = s + 2π cyc  ⇔  τ/T = (cyc + s/2π + γ) / c_m.
                    let frac = ((cyc as f64 + s / (2.0 * PI) + m.phase) / c).rem_euclid(1.0);
                    self.events.push(Event {
                        t: frac * period,
                        mesh: i as u32,
                        piece: j as u32,
                    });
                }
            }
        }
        let keyed = r.is_some_and(|r| r < (1u64 << 63));
        self.events.sort_by(|a, b| a.t.total_cmp(&b.t));
        let tol = COINCIDENT_ULPS * f64::EPSILON * period;
        let mut prev_t = 0.0;
        let mut prev_mask: u64 = 0;
        let mut i = 0;
        let ne = self.events.len();
        while i < ne {
            let tg = self.events[i].t;
            let mut j = i;
            let mut mask: u64 = 0;
            while j < ne && self.events[j].t - tg <= tol {
                mask |= 1u64 << (self.events[j].mesh % 64);
                j += 1;
            }
            if tg - prev_t > tol {
                let common = prev_mask & mask;
                let len = if common != 0 && npw <= 64 {
                    let k = common.trailing_zeros() as usize;
                    piece_len(sys, self.pw[k], self.cur[k] as usize, period)
                } else {
                    tg - prev_t
                };
                self.push(prev_t, len, &radix, keyed);
            }
            for e in &self.events[i..j] {
                self.cur[e.mesh as usize] = e.piece;
            }
            prev_mask = mask;
            prev_t = tg;
            i = j;
        }
        if period - prev_t > tol || self.t0.is_empty() {
            self.push(prev_t, period - prev_t, &radix, keyed);
        }
    }

    fn push(&mut self, t0: f64, len: f64, radix: &[u64], keyed: bool) {
        self.t0.push(t0);
        self.len.push(len);
        self.pieces.extend_from_slice(&self.cur);
        self.key.push(keyed.then(|| {
            self.cur
                .iter()
                .zip(radix)
                .map(|(&p, &r)| u64::from(p) * r)
                .sum()
        }));
    }
}

/// Length (in τ) of piece `j` of piecewise mesh `k`: Δθ_j / Ω_m, Ω_m = 2π c_m / T.
fn piece_len(sys: &FloquetSystem, k: usize, j: usize, period: f64) -> f64 {
    let MeshProfile::Pieces { lengths, .. } = &sys.meshes[k].profile else {
        unreachable!()
    };
    lengths[j] / sys.mesh_omega(k, period)
}
