//! Campbell diagram of a gear drive: where the excitation orders of the mesh meet the
//! natural frequencies over a speed range.
//!
//! With pinion speed n (rpm) and Z1 pinion teeth the mesh frequency is f_e = Z1 n / 60 (Hz).
//! For each natural frequency f_k (a list, so a multi-mode model can use it):
//!
//! - forced resonance of mesh order j: j f_e = f_k, i.e. n = 60 f_k / (j Z1)
//!   (non-dimensionally jΩ = 1 with Ω = f_e / f_k);
//! - parametric (Mathieu) resonance of order n: f_e = 2 f_k / n, i.e. Ω = 2/n, at
//!   n_rpm = 120 f_k / (n Z1): the horizontal line 2 f_k / n meets the mesh line f_e.
//!
//! Every crossing inside the speed range is listed, in ascending speed; [`rank_crossings`]
//! orders them by the excitation of their order for their mode (from a list of per-mode,
//! per-order excitations), so a chart or a text can show the ones that matter.

use crate::error::{ModelError, check};
use serde::{Deserialize, Serialize};

/// A natural frequency with its label (e.g. "mesh mode", "mode 2").
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Mode {
    /// Label in tables and charts.
    pub label: String,
    /// Natural frequency (Hz), > 0.
    pub hz: f64,
}

/// Which orders to draw and search.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CampbellOptions {
    /// Pinion-speed range [min, max] (rpm), 0 < min < max.
    pub rpm: [f64; 2],
    /// Mesh orders j = 1..=mesh_orders (`None`: every order with a crossing in the range,
    /// at least 1, at most [`MAX_ORDERS`]).
    pub mesh_orders: Option<usize>,
    /// Parametric orders n = 1..=parametric_orders (`None`: every order with a crossing in
    /// the range, at most [`MAX_ORDERS`]).
    pub parametric_orders: Option<usize>,
}

/// Largest number of orders of either kind.
pub const MAX_ORDERS: usize = 200;

/// Forced (jΩ = 1) or parametric (Ω = 2/n).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CrossingKind {
    /// Mesh order j meets f_k: forced resonance (jΩ = 1).
    Forced,
    /// f_e meets 2 f_k / n: parametric resonance (Ω = 2/n).
    Parametric,
}

/// One crossing.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Crossing {
    /// Forced or parametric.
    pub kind: CrossingKind,
    /// j (forced) or n (parametric).
    pub order: usize,
    /// Index of the mode in the input list.
    pub mode: usize,
    /// Label of the mode.
    pub mode_label: String,
    /// Pinion speed (rpm).
    pub rpm: f64,
    /// Mesh frequency f_e there (Hz).
    pub mesh_hz: f64,
    /// Frequency of the crossing on the diagram (Hz): f_k (forced) or 2 f_k / n (parametric).
    pub hz: f64,
    /// Ω = f_e / f_k there: 1/j or 2/n.
    pub omega: f64,
}

/// A Campbell diagram.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Campbell {
    /// The natural frequencies.
    pub modes: Vec<Mode>,
    /// Pinion teeth Z1.
    pub pinion_teeth: u32,
    /// Speed range (rpm).
    pub rpm: [f64; 2],
    /// Mesh orders drawn, 1..=this.
    pub mesh_orders: usize,
    /// Parametric orders drawn, 1..=this.
    pub parametric_orders: usize,
    /// Crossings inside the range, ascending in speed (ties: forced first, then order).
    pub crossings: Vec<Crossing>,
}

impl Campbell {
    /// Mesh frequency (Hz) at a pinion speed.
    pub fn mesh_hz(&self, rpm: f64) -> f64 {
        self.pinion_teeth as f64 * rpm / 60.0
    }
}

/// Build the diagram (see the module doc); errors name `rpm`, `modes`, or the order counts.
pub fn campbell(
    modes: &[Mode],
    pinion_teeth: u32,
    opts: &CampbellOptions,
) -> Result<Campbell, ModelError> {
    let [lo, hi] = opts.rpm;
    check::positive("rpm.min", lo)?;
    check::positive("rpm.max", hi)?;
    if lo >= hi {
        return Err(ModelError::range(
            "rpm.max",
            hi,
            format!("> rpm.min = {lo}"),
        ));
    }
    if modes.is_empty() {
        return Err(ModelError::Missing {
            field: "modes".into(),
            hint: "give at least one natural frequency".into(),
        });
    }
    for (i, m) in modes.iter().enumerate() {
        check::positive(&format!("modes[{i}].hz"), m.hz)?;
    }
    if pinion_teeth == 0 {
        return Err(ModelError::range("pinion_teeth", 0.0, "≥ 1"));
    }
    for (name, v) in [
        ("mesh_orders", opts.mesh_orders),
        ("parametric_orders", opts.parametric_orders),
    ] {
        if let Some(n) = v
            && !(1..=MAX_ORDERS).contains(&n)
        {
            return Err(ModelError::range(
                name,
                n as f64,
                format!("in [1, {MAX_ORDERS}]"),
            ));
        }
    }
    let z = pinion_teeth as f64;
    // The largest order whose crossing speed 60 c f / (order Z1) is still ≥ lo.
    let fmax = modes.iter().map(|m| m.hz).fold(0.0, f64::max);
    let auto = |c: f64| (((60.0 * c * fmax) / (z * lo)).floor() as usize).clamp(1, MAX_ORDERS);
    let mesh_orders = opts.mesh_orders.unwrap_or_else(|| auto(1.0));
    let parametric_orders = opts.parametric_orders.unwrap_or_else(|| auto(2.0));
    let mut crossings = Vec::new();
    for (k, m) in modes.iter().enumerate() {
        let mut push = |kind, order: usize, rpm: f64, hz: f64, omega: f64| {
            if (lo..=hi).contains(&rpm) {
                crossings.push(Crossing {
                    kind,
                    order,
                    mode: k,
                    mode_label: m.label.clone(),
                    rpm,
                    mesh_hz: z * rpm / 60.0,
                    hz,
                    omega,
                });
            }
        };
        for j in 1..=mesh_orders {
            let rpm = 60.0 * m.hz / (j as f64 * z);
            push(CrossingKind::Forced, j, rpm, m.hz, 1.0 / j as f64);
        }
        for n in 1..=parametric_orders {
            let rpm = 120.0 * m.hz / (n as f64 * z);
            push(
                CrossingKind::Parametric,
                n,
                rpm,
                2.0 * m.hz / n as f64,
                2.0 / n as f64,
            );
        }
    }
    crossings.sort_by(|a, b| {
        a.rpm
            .total_cmp(&b.rpm)
            .then((a.kind as u8).cmp(&(b.kind as u8)))
            .then(a.order.cmp(&b.order))
            .then(a.mode.cmp(&b.mode))
    });
    Ok(Campbell {
        modes: modes.to_vec(),
        pinion_teeth,
        rpm: opts.rpm,
        mesh_orders,
        parametric_orders,
        crossings,
    })
}

/// What excites one mode, per order: `forced[j − 1]` the forcing that mesh order j carries
/// into the mode at its forced resonance, `parametric[n − 1]` the parametric excitation of its
/// tongue n (each already weighted by how much the mode loads the mesh or meshes; orders
/// beyond the vectors carry none). Nothing here is specific to one mesh: a gear train gives
/// one entry per mode.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ModeExcitation {
    /// Forced excitation of mesh order j = 1, 2, … (index j − 1).
    pub forced: Vec<f64>,
    /// Parametric excitation of tongue n = 1, 2, … (index n − 1).
    pub parametric: Vec<f64>,
}

impl ModeExcitation {
    /// The excitation of a crossing of this mode (0 for an order it does not list).
    pub fn of(&self, kind: CrossingKind, order: usize) -> f64 {
        let v = match kind {
            CrossingKind::Forced => &self.forced,
            CrossingKind::Parametric => &self.parametric,
        };
        order
            .checked_sub(1)
            .and_then(|i| v.get(i))
            .copied()
            .unwrap_or(0.0)
    }
}

/// One crossing in a ranking: its index in [`Campbell::crossings`], its kind, the excitation
/// of its order for its mode, and its rank among the crossings of its kind (0: strongest).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RankedCrossing {
    /// Index into the diagram's crossings.
    pub index: usize,
    /// Forced or parametric.
    pub kind: CrossingKind,
    /// Excitation of the crossing ([`ModeExcitation::of`]).
    pub excitation: f64,
    /// Rank among the crossings of the same kind, 0 = largest excitation.
    pub rank: usize,
}

/// Rank the crossings of `c` by excitation, each kind separately (forced and parametric
/// excitations are not in the same units): `excitation[k]` is what excites mode k (the
/// modes' order in `c.modes`; a mode without an entry carries none). Forced crossings come
/// first, then parametric; within a kind by decreasing excitation, ties by speed (the
/// diagram's order). Every crossing is kept; cutting the list is the caller's choice.
pub fn rank_crossings(c: &Campbell, excitation: &[ModeExcitation]) -> Vec<RankedCrossing> {
    let mut out: Vec<RankedCrossing> = c
        .crossings
        .iter()
        .enumerate()
        .map(|(index, x)| RankedCrossing {
            index,
            kind: x.kind,
            excitation: excitation
                .get(x.mode)
                .map_or(0.0, |e| e.of(x.kind, x.order)),
            rank: 0,
        })
        .collect();
    out.sort_by(|a, b| {
        (a.kind as u8)
            .cmp(&(b.kind as u8))
            .then(b.excitation.total_cmp(&a.excitation))
            .then(a.index.cmp(&b.index))
    });
    let mut counts = [0usize; 2];
    for r in &mut out {
        let k = r.kind as usize;
        r.rank = counts[k];
        counts[k] += 1;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spur() -> Campbell {
        // f_n = 2290.054 Hz (spur_19_87), Z1 = 19, 500–3000 rpm.
        campbell(
            &[Mode {
                label: "mesh".into(),
                hz: 2290.054,
            }],
            19,
            &CampbellOptions {
                rpm: [500.0, 3000.0],
                mesh_orders: None,
                parametric_orders: None,
            },
        )
        .unwrap()
    }

    #[test]
    fn crossings_by_hand() {
        let c = spur();
        // Forced: n = 60 f_n / (j Z1) = 7231.75 / j rpm inside [500, 3000] for j = 3…14;
        // the 4th order at 1807.94 rpm.
        let forced: Vec<&Crossing> = c
            .crossings
            .iter()
            .filter(|x| x.kind == CrossingKind::Forced)
            .collect();
        let orders: Vec<usize> = forced.iter().map(|x| x.order).collect();
        let mut want: Vec<usize> = (3..=14).collect();
        want.reverse();
        assert_eq!(orders, want);
        let j4 = forced.iter().find(|x| x.order == 4).unwrap();
        let by_hand = 60.0 * 2290.054 / (4.0 * 19.0);
        assert!((j4.rpm - by_hand).abs() < 1e-9, "{}", j4.rpm);
        assert!((by_hand - 1807.94).abs() < 0.01);
        // There j f_e = f_n and Ω = 1/4.
        assert!((4.0 * j4.mesh_hz - 2290.054).abs() < 1e-9);
        assert_eq!(j4.omega, 0.25);
        // Parametric: 14463.5 / n rpm for n = 5…28; Ω = 2/n; f_e = 2 f_n / n.
        let par: Vec<&Crossing> = c
            .crossings
            .iter()
            .filter(|x| x.kind == CrossingKind::Parametric)
            .collect();
        assert_eq!(par.len(), 24);
        assert_eq!(par.first().unwrap().order, 28);
        assert_eq!(par.last().unwrap().order, 5);
        for p in &par {
            assert!((p.mesh_hz - 2.0 * 2290.054 / p.order as f64).abs() < 1e-9);
            assert!((p.hz - p.mesh_hz).abs() < 1e-9);
        }
        // Ascending speed.
        assert!(c.crossings.windows(2).all(|w| w[0].rpm <= w[1].rpm));
        assert_eq!(c.mesh_orders, 14);
        assert_eq!(c.parametric_orders, 28);
    }

    /// Ranking: two modes with their own excitation per order; every crossing kept, each kind
    /// by decreasing excitation (hand-computed order), ranks counted per kind.
    #[test]
    fn ranking_by_excitation_per_kind() {
        let modes = [
            Mode {
                label: "a".into(),
                hz: 100.0,
            },
            Mode {
                label: "b".into(),
                hz: 300.0,
            },
        ];
        let c = campbell(
            &modes,
            10,
            &CampbellOptions {
                rpm: [100.0, 1000.0],
                mesh_orders: Some(3),
                parametric_orders: Some(2),
            },
        )
        .unwrap();
        // Crossings (see several_modes_and_bad_input): a j3, a j2, a j1, b j3, a n2, b j2.
        let exc = [
            ModeExcitation {
                forced: vec![0.5, 0.1, 0.3],
                parametric: vec![0.0, 0.2],
            },
            // Mode b loads the mesh less: its orders carry a tenth, and no j = 2 entry beyond.
            ModeExcitation {
                forced: vec![0.05, 0.4, 0.01],
                parametric: vec![],
            },
        ];
        let r = rank_crossings(&c, &exc);
        assert_eq!(r.len(), c.crossings.len());
        let got: Vec<(usize, CrossingKind, usize, f64, usize)> = r
            .iter()
            .map(|x| {
                let cr = &c.crossings[x.index];
                (cr.mode, cr.kind, cr.order, x.excitation, x.rank)
            })
            .collect();
        use CrossingKind::*;
        assert_eq!(
            got,
            vec![
                (0, Forced, 1, 0.5, 0),
                (1, Forced, 2, 0.4, 1),
                (0, Forced, 3, 0.3, 2),
                (0, Forced, 2, 0.1, 3),
                (1, Forced, 3, 0.01, 4),
                (0, Parametric, 2, 0.2, 0),
            ]
        );
    }

    #[test]
    fn several_modes_and_bad_input() {
        let modes = [
            Mode {
                label: "a".into(),
                hz: 100.0,
            },
            Mode {
                label: "b".into(),
                hz: 300.0,
            },
        ];
        let c = campbell(
            &modes,
            10,
            &CampbellOptions {
                rpm: [100.0, 1000.0],
                mesh_orders: Some(3),
                parametric_orders: Some(2),
            },
        )
        .unwrap();
        // Mode a: forced 600/j → 600, 300, 200; parametric 1200/n → (1200 out), 600.
        // Mode b: forced 1800/j → (1800, 900) 900, 600; parametric 3600/n → out, out.
        let got: Vec<(usize, CrossingKind, usize, f64)> = c
            .crossings
            .iter()
            .map(|x| (x.mode, x.kind, x.order, x.rpm))
            .collect();
        use CrossingKind::*;
        assert_eq!(
            got,
            vec![
                (0, Forced, 3, 200.0),
                (0, Forced, 2, 300.0),
                (0, Forced, 1, 600.0),
                (1, Forced, 3, 600.0),
                (0, Parametric, 2, 600.0),
                (1, Forced, 2, 900.0),
            ]
        );
        let o = CampbellOptions {
            rpm: [10.0, 5.0],
            mesh_orders: None,
            parametric_orders: None,
        };
        assert!(
            campbell(&modes, 10, &o)
                .unwrap_err()
                .to_string()
                .contains("rpm.max")
        );
        assert!(
            campbell(
                &[],
                10,
                &CampbellOptions {
                    rpm: [1.0, 2.0],
                    ..o
                }
            )
            .is_err()
        );
    }
}
