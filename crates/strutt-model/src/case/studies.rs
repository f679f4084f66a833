//! Study options as written in case files. Every key is optional; the defaults are
//! documented on each field and in `reports/cases/README.md`.

use crate::error::{ModelError, check};
use serde::{Deserialize, Deserializer, Serialize};

/// Most points on one axis (a grid of more is refused before any work; each command also
/// caps its total work and memory).
pub const MAX_AXIS_POINTS: usize = 1_000_000;
/// The step of an axis must exceed this many units of rounding (ε · magnitude) for its
/// values to be distinct in f64 (with a margin over the half-ulp rounding of each value).
pub const AXIS_RESOLUTION_ULPS: f64 = 8.0;

/// An inclusive grid axis `min:max:n` (n points, endpoints included). In TOML either the
/// string `"0.2:4:200"` or a table `{ min = 0.2, max = 4, n = 200 }`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Axis {
    /// First value.
    pub min: f64,
    /// Last value.
    pub max: f64,
    /// Number of points (≥ 1; with 1 point, min = max).
    pub n: usize,
}

impl Axis {
    /// Parse `MIN:MAX:N`.
    pub fn parse(s: &str) -> Result<Axis, String> {
        let parts: Vec<&str> = s.split(':').collect();
        if parts.len() != 3 {
            return Err(format!("`{s}`: expected MIN:MAX:N, e.g. 0.2:4:200"));
        }
        let min: f64 = parts[0]
            .trim()
            .parse()
            .map_err(|_| format!("`{s}`: MIN `{}` is not a number", parts[0]))?;
        let max: f64 = parts[1]
            .trim()
            .parse()
            .map_err(|_| format!("`{s}`: MAX `{}` is not a number", parts[1]))?;
        let n: usize = parts[2]
            .trim()
            .parse()
            .map_err(|_| format!("`{s}`: N `{}` is not a positive integer", parts[2]))?;
        let axis = Axis { min, max, n };
        axis.check_distinct()?;
        Ok(axis)
    }
    /// Every grid value distinct in f64: with n > 1 points over an increasing finite range,
    /// the step (max − min)/(n − 1) must exceed [`AXIS_RESOLUTION_ULPS`] units of rounding at
    /// the axis' magnitude (each value min + i·step is rounded by at most half an ulp, so
    /// neighbours cannot coincide). `Err` holds the requirement in words. Other defects
    /// (non-finite ends, a decreasing range, n = 0) are left to [`Axis::validate`].
    pub fn check_distinct(&self) -> Result<(), String> {
        if self.n < 2 || !(self.min.is_finite() && self.max.is_finite()) || self.min >= self.max {
            return Ok(());
        }
        let step = (self.max - self.min) / (self.n - 1) as f64;
        let scale = self.min.abs().max(self.max.abs());
        if step.is_nan() || step <= AXIS_RESOLUTION_ULPS * f64::EPSILON * scale {
            return Err(format!(
                "the N = {} values must be distinct in f64: step {step:.3e} ≤ {:.3e} (8 ε × \
                 {scale:.3e}); widen MIN:MAX or use fewer points",
                self.n,
                AXIS_RESOLUTION_ULPS * f64::EPSILON * scale
            ));
        }
        Ok(())
    }
    /// Validate: finite, n ≥ 1, min < max when n > 1 (min = max when n = 1).
    pub fn validate(&self, field: &str) -> Result<(), ModelError> {
        check::finite(&format!("{field}.min"), self.min)?;
        check::finite(&format!("{field}.max"), self.max)?;
        if self.n == 0 {
            return Err(ModelError::range(
                format!("{field}.n"),
                0.0,
                "≥ 1 (the grid would be empty)",
            ));
        }
        if self.n > 1 && self.min >= self.max {
            return Err(ModelError::OutOfRange {
                field: field.into(),
                value: format!("{}:{}:{}", self.min, self.max, self.n),
                allowed: "MIN < MAX (an increasing range)".into(),
            });
        }
        if self.n == 1 && self.min != self.max {
            return Err(ModelError::OutOfRange {
                field: field.into(),
                value: format!("{}:{}:{}", self.min, self.max, self.n),
                allowed: "MIN = MAX when N = 1".into(),
            });
        }
        if self.n > MAX_AXIS_POINTS {
            return Err(ModelError::OutOfRange {
                field: format!("{field}.n"),
                value: self.n.to_string(),
                allowed: format!("≤ {MAX_AXIS_POINTS} (MAX_AXIS_POINTS)"),
            });
        }
        // Distinct values: the spacing must be resolvable in f64 at these magnitudes.
        self.check_distinct()
            .map_err(|allowed| ModelError::OutOfRange {
                field: field.into(),
                value: format!("{}:{}:{}", self.min, self.max, self.n),
                allowed,
            })?;
        Ok(())
    }
    /// The i-th value, `min + i (max − min) / (n − 1)`, exact at both ends.
    #[inline]
    pub fn value(&self, i: usize) -> f64 {
        if self.n == 1 {
            self.min
        } else if i + 1 == self.n {
            self.max
        } else {
            self.min + (self.max - self.min) * (i as f64) / ((self.n - 1) as f64)
        }
    }
    /// All values.
    pub fn values(&self) -> Vec<f64> {
        (0..self.n).map(|i| self.value(i)).collect()
    }
}

impl std::str::FromStr for Axis {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Axis::parse(s)
    }
}

impl<'de> Deserialize<'de> for Axis {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        #[derive(Deserialize)]
        #[serde(deny_unknown_fields)]
        struct T {
            min: f64,
            max: f64,
            n: usize,
        }
        #[derive(Deserialize)]
        #[serde(untagged)]
        enum Raw {
            S(String),
            T(T),
        }
        match Raw::deserialize(d).map_err(|_| {
            serde::de::Error::custom("expected a grid axis: \"MIN:MAX:N\" or { min, max, n }")
        })? {
            Raw::S(s) => Axis::parse(&s).map_err(serde::de::Error::custom),
            Raw::T(t) => {
                let axis = Axis {
                    min: t.min,
                    max: t.max,
                    n: t.n,
                };
                axis.check_distinct().map_err(serde::de::Error::custom)?;
                Ok(axis)
            }
        }
    }
}

/// `[simulate]`: time-domain simulation.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SimulateStudy {
    /// End time τ_end (default: long enough to settle, see `strutt simulate --help`).
    pub tau_end: Option<f64>,
    /// Fixed RK4 step (default: from the natural and excitation periods).
    pub step: Option<f64>,
    /// Initial state [x0, x0'] (default at rest, [0, 0]); exactly two numbers.
    #[serde(default, deserialize_with = "exactly_two")]
    pub initial: Option<[f64; 2]>,
    /// Settling threshold as a fraction of the steady peak-to-peak (default 0.02).
    pub settle_fraction: Option<f64>,
}

/// `[x0, x0']`: a list of exactly two numbers (not cut from a longer one).
fn exactly_two<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Option<[f64; 2]>, D::Error> {
    let v: Option<Vec<f64>> = Option::deserialize(d)?;
    match v {
        None => Ok(None),
        Some(v) if v.len() == 2 => Ok(Some([v[0], v[1]])),
        Some(v) => Err(serde::de::Error::custom(format!(
            "`initial` must be exactly two numbers [x0, x0'], got {}",
            v.len()
        ))),
    }
}

impl SimulateStudy {
    /// Validate.
    pub fn validate(&self) -> Result<(), ModelError> {
        if let Some(t) = self.tau_end {
            check::positive("simulate.tau_end", t)?;
        }
        if let Some(h) = self.step {
            check::positive("simulate.step", h)?;
        }
        if let Some([a, b]) = self.initial {
            check::finite("simulate.initial[0]", a)?;
            check::finite("simulate.initial[1]", b)?;
        }
        if let Some(f) = self.settle_fraction {
            check::in_open("simulate.settle_fraction", f, 0.0, 1.0)?;
        }
        Ok(())
    }
}

/// `[floquet]`: stability at the operating point.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FloquetStudy {
    /// Relative accuracy target for the multipliers (default 1e-10).
    pub tolerance: Option<f64>,
}

impl FloquetStudy {
    /// Validate.
    pub fn validate(&self) -> Result<(), ModelError> {
        if let Some(t) = self.tolerance {
            check::in_open("floquet.tolerance", t, 0.0, 1.0)?;
        }
        Ok(())
    }
}

/// `[map]`: stability map over two parameters.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MapStudy {
    /// Ω axis (default 0.2:4:400).
    pub omega: Option<Axis>,
    /// Pinion-speed axis in rpm instead of `omega` (needs `[gear]`); the map is stored and
    /// labelled in rpm.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rpm: Option<Axis>,
    /// κ axis (default 0:1:200); give this or `zeta`.
    pub kappa: Option<Axis>,
    /// ζ axis (for an Ω × ζ map).
    pub zeta: Option<Axis>,
    /// A third parameter swept over a stack of maps on the common grid (default: none).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stack: Option<MapStack>,
}

/// The parameter swept by a [`MapStack`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StackParameter {
    /// Damping ratio ζ ≥ 0 (Ω × κ maps only: on an Ω × ζ map ζ is the y axis).
    Zeta,
    /// Contact ratio ε_α ∈ (1, 2] of a rectangular stiffness.
    ContactRatio,
    /// Phase φ (rad) of a cosine or rectangular stiffness.
    Phase,
}

impl StackParameter {
    /// The key as written in case files and on the command line.
    pub fn key(self) -> &'static str {
        match self {
            StackParameter::Zeta => "zeta",
            StackParameter::ContactRatio => "contact_ratio",
            StackParameter::Phase => "phase",
        }
    }
    /// Parse a key (`zeta`, `contact_ratio`, `phase`).
    pub fn parse(s: &str) -> Option<Self> {
        match s.trim() {
            "zeta" => Some(StackParameter::Zeta),
            "contact_ratio" => Some(StackParameter::ContactRatio),
            "phase" => Some(StackParameter::Phase),
            _ => None,
        }
    }
}

/// `[map] stack = { parameter = "zeta", values = [0.01, 0.05] }`: one map per value.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MapStack {
    /// The swept parameter.
    pub parameter: StackParameter,
    /// Its values, one map each (non-empty, finite, in the parameter's range).
    pub values: Vec<f64>,
}

impl MapStack {
    /// Parse `PARAM=v1,v2,...` (the `--stack` flag); validated separately.
    pub fn parse(s: &str) -> Result<MapStack, String> {
        let (p, v) = s
            .split_once('=')
            .ok_or_else(|| format!("`{s}`: expected PARAM=v1,v2,... (e.g. zeta=0.01,0.05)"))?;
        let parameter = StackParameter::parse(p).ok_or_else(|| {
            format!("`{p}`: unknown stack parameter; expected zeta, contact_ratio or phase")
        })?;
        let values = v
            .split(',')
            .filter(|t| !t.trim().is_empty())
            .map(|t| {
                t.trim()
                    .parse::<f64>()
                    .map_err(|_| format!("`{t}` is not a number"))
            })
            .collect::<Result<Vec<f64>, String>>()?;
        let stack = MapStack { parameter, values };
        stack.validate("--stack").map_err(|e| e.to_string())?;
        Ok(stack)
    }

    /// Validate the values (non-empty, finite, ζ ≥ 0, contact ratio in (1, 2]); `field` is
    /// the key in messages (`map.stack` or `--stack`).
    pub fn validate(&self, field: &str) -> Result<(), ModelError> {
        if self.values.is_empty() {
            return Err(ModelError::OutOfRange {
                field: format!("{field}.values"),
                value: "[]".into(),
                allowed: "a non-empty list".into(),
            });
        }
        for (i, &v) in self.values.iter().enumerate() {
            let f = format!("{field}.values[{i}]");
            check::finite(&f, v)?;
            if self.values[..i].contains(&v) {
                return Err(ModelError::range(f, v, "distinct from the earlier values"));
            }
            match self.parameter {
                StackParameter::Zeta => {
                    check::non_negative(&f, v)?;
                    if v > crate::MAX_ZETA {
                        return Err(ModelError::range(
                            f,
                            v,
                            format!("in [0, {}] (MAX_ZETA)", crate::MAX_ZETA),
                        ));
                    }
                }
                StackParameter::ContactRatio => {
                    check::in_left_open(&f, v, 1.0, 2.0)?;
                }
                StackParameter::Phase => {}
            }
        }
        Ok(())
    }

    /// Check that the parameter applies to `stiffness` (contact ratio: rectangular; phase:
    /// cosine or rectangular); the error names `{field}.parameter`.
    pub fn validate_for(
        &self,
        field: &str,
        stiffness: &crate::MeshStiffness,
    ) -> Result<(), ModelError> {
        use crate::MeshStiffness as K;
        let ok = match self.parameter {
            StackParameter::Zeta => true,
            StackParameter::ContactRatio => matches!(stiffness, K::Rectangular { .. }),
            StackParameter::Phase => {
                matches!(stiffness, K::Cosine { .. } | K::Rectangular { .. })
            }
        };
        if ok {
            return Ok(());
        }
        let kind = match stiffness {
            K::Cosine { .. } => "cosine",
            K::Fourier { .. } => "fourier",
            K::Rectangular { .. } => "rectangular",
            K::Tabulated(_) => "tabulated",
        };
        Err(ModelError::OutOfRange {
            field: format!("{field}.parameter"),
            value: format!("\"{}\" with a {kind} stiffness", self.parameter.key()),
            allowed: match self.parameter {
                StackParameter::ContactRatio => "used with a rectangular stiffness".into(),
                _ => "used with a cosine or rectangular stiffness".into(),
            },
        })
    }
}

impl MapStudy {
    /// Validate.
    pub fn validate(&self) -> Result<(), ModelError> {
        if let Some(a) = &self.omega {
            a.validate("map.omega")?;
            check::positive("map.omega.min", a.min)?;
        }
        if let Some(a) = &self.rpm {
            a.validate("map.rpm")?;
            check::positive("map.rpm.min", a.min)?;
        }
        if self.omega.is_some() && self.rpm.is_some() {
            return Err(ModelError::Conflict {
                field: "map speed axis".into(),
                first: "map.omega".into(),
                second: "map.rpm".into(),
            });
        }
        if let Some(a) = &self.kappa {
            a.validate("map.kappa")?;
            if a.min < 0.0 || a.max > 1.0 {
                return Err(ModelError::OutOfRange {
                    field: "map.kappa".into(),
                    value: format!("{}:{}:{}", a.min, a.max, a.n),
                    allowed: "within [0, 1]".into(),
                });
            }
        }
        if let Some(a) = &self.zeta {
            a.validate("map.zeta")?;
            check::non_negative("map.zeta.min", a.min)?;
        }
        if self.kappa.is_some() && self.zeta.is_some() {
            return Err(ModelError::Conflict {
                field: "map second axis".into(),
                first: "map.kappa".into(),
                second: "map.zeta".into(),
            });
        }
        if let Some(s) = &self.stack {
            s.validate("map.stack")?;
        }
        Ok(())
    }
}

/// `[frc]`: periodic response and frequency-response curve.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FrcStudy {
    /// Lower end of the Ω range.
    pub omega_min: Option<f64>,
    /// Upper end of the Ω range.
    pub omega_max: Option<f64>,
    /// Lower end of the range as a pinion speed (rpm; needs `[gear]`), instead of `omega_min`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rpm_min: Option<f64>,
    /// Upper end of the range as a pinion speed (rpm; needs `[gear]`), instead of `omega_max`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rpm_max: Option<f64>,
    /// Number of harmonics H (default: automatic from the residual tolerance).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub harmonics: Option<usize>,
}

impl FrcStudy {
    /// Validate.
    pub fn validate(&self) -> Result<(), ModelError> {
        if let Some(w) = self.omega_min {
            check::positive("frc.omega_min", w)?;
        }
        if let Some(w) = self.omega_max {
            check::positive("frc.omega_max", w)?;
        }
        if let (Some(a), Some(b)) = (self.omega_min, self.omega_max)
            && a >= b
        {
            return Err(ModelError::range(
                "frc.omega_max",
                b,
                format!("> frc.omega_min = {a}"),
            ));
        }
        if let Some(r) = self.rpm_min {
            check::positive("frc.rpm_min", r)?;
        }
        if let Some(r) = self.rpm_max {
            check::positive("frc.rpm_max", r)?;
        }
        if let (Some(a), Some(b)) = (self.rpm_min, self.rpm_max)
            && a >= b
        {
            return Err(ModelError::range(
                "frc.rpm_max",
                b,
                format!("> frc.rpm_min = {a}"),
            ));
        }
        for (w, r, name) in [
            (self.omega_min, self.rpm_min, "min"),
            (self.omega_max, self.rpm_max, "max"),
        ] {
            if w.is_some() && r.is_some() {
                return Err(ModelError::Conflict {
                    field: format!("frc range {name}"),
                    first: format!("frc.omega_{name}"),
                    second: format!("frc.rpm_{name}"),
                });
            }
        }
        if self.harmonics == Some(0) {
            return Err(ModelError::range("frc.harmonics", 0.0, "≥ 1"));
        }
        Ok(())
    }
}

/// `[sweep]`: time-domain frequency sweeps and bifurcation diagrams.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepStudy {
    /// Ω axis of the sweep.
    pub omega: Option<Axis>,
    /// Pinion-speed axis of the sweep in rpm (needs `[gear]`), instead of `omega`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub rpm: Option<Axis>,
    /// Transient periods discarded per point (default 200).
    pub transient_periods: Option<usize>,
    /// Recorded periods per point (default 64).
    pub record_periods: Option<usize>,
}

impl SweepStudy {
    /// Validate.
    pub fn validate(&self) -> Result<(), ModelError> {
        if let Some(a) = &self.omega {
            a.validate("sweep.omega")?;
            check::positive("sweep.omega.min", a.min)?;
        }
        if let Some(a) = &self.rpm {
            a.validate("sweep.rpm")?;
            check::positive("sweep.rpm.min", a.min)?;
        }
        if self.omega.is_some() && self.rpm.is_some() {
            return Err(ModelError::Conflict {
                field: "sweep speed axis".into(),
                first: "sweep.omega".into(),
                second: "sweep.rpm".into(),
            });
        }
        if self.record_periods == Some(0) {
            return Err(ModelError::range("sweep.record_periods", 0.0, "≥ 1"));
        }
        Ok(())
    }
}

/// `[margin]`: parametric-resonance margin check.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MarginStudy {
    /// Operating pinion speed range [min, max] (rpm); needs `[gear]`.
    pub rpm_range: Option<[f64; 2]>,
    /// Operating Ω range [min, max] (alternative to `rpm_range`).
    pub omega_range: Option<[f64; 2]>,
    /// Required minimum stability margin 1 − ρ over the range (default 0.05).
    pub min_margin: Option<f64>,
    /// Required relative distance in Ω to the nearest tongue (default 0.1 = 10 %).
    pub min_omega_distance: Option<f64>,
    /// Required headroom in κ before a tongue opens (default 0.1).
    pub min_kappa_headroom: Option<f64>,
    /// [drive] cases: safety factor on the required pre-load (default 1.2, ≥ 1): the check
    /// passes when the case's pre-load exceeds factor × required at every speed of the range.
    pub preload_factor: Option<f64>,
    /// [drive] cases: number of speeds of the pre-load check over `rpm_range` (default 200).
    pub preload_points: Option<usize>,
}

impl MarginStudy {
    /// Validate.
    pub fn validate(&self) -> Result<(), ModelError> {
        for (name, r) in [
            ("margin.rpm_range", self.rpm_range),
            ("margin.omega_range", self.omega_range),
        ] {
            if let Some([a, b]) = r {
                check::positive(&format!("{name}[0]"), a)?;
                check::positive(&format!("{name}[1]"), b)?;
                if a > b {
                    return Err(ModelError::range(
                        format!("{name}[1]"),
                        b,
                        format!("≥ {name}[0] = {a}"),
                    ));
                }
            }
        }
        if self.rpm_range.is_some() && self.omega_range.is_some() {
            return Err(ModelError::Conflict {
                field: "operating range".into(),
                first: "margin.rpm_range".into(),
                second: "margin.omega_range".into(),
            });
        }
        if let Some(m) = self.min_margin {
            check::in_open("margin.min_margin", m, 0.0, 1.0)?;
        }
        if let Some(m) = self.min_omega_distance {
            check::non_negative("margin.min_omega_distance", m)?;
        }
        if let Some(m) = self.min_kappa_headroom {
            check::non_negative("margin.min_kappa_headroom", m)?;
        }
        if let Some(f) = self.preload_factor
            && !(f.is_finite() && f >= 1.0)
        {
            return Err(ModelError::range(
                "margin.preload_factor",
                f,
                "finite and ≥ 1",
            ));
        }
        if let Some(n) = self.preload_points
            && !(2..=100_000).contains(&n)
        {
            return Err(ModelError::range(
                "margin.preload_points",
                n as f64,
                "an integer in [2, 100000]",
            ));
        }
        Ok(())
    }
}

/// `[report]`: design report.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReportStudy {
    /// Damping ratios of the parametric study (default [0.02, 0.05, 0.10, 0.15]).
    pub zeta_values: Option<Vec<f64>>,
    /// Stiffness variations of the parametric study (default [0, 0.05, 0.2, 0.4]).
    pub kappa_values: Option<Vec<f64>>,
    /// Backlash half-width b̄ of the conventional pair compared with the drive.
    pub backlash: Option<f64>,
}

impl ReportStudy {
    /// Validate.
    pub fn validate(&self) -> Result<(), ModelError> {
        for (i, z) in self.zeta_values.iter().flatten().enumerate() {
            check::non_negative(&format!("report.zeta_values[{i}]"), *z)?;
        }
        for (i, k) in self.kappa_values.iter().flatten().enumerate() {
            check::non_negative(&format!("report.kappa_values[{i}]"), *k)?;
            if *k >= 1.0 {
                return Err(ModelError::range(
                    format!("report.kappa_values[{i}]"),
                    *k,
                    "in [0, 1)",
                ));
            }
        }
        if let Some(b) = self.backlash {
            check::positive("report.backlash", b)?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    #[test]
    fn axis_parse_and_validate() {
        let a = Axis::parse("0.2:4:200").unwrap();
        assert_eq!(a.value(0), 0.2);
        assert_eq!(a.value(199), 4.0);
        assert!(Axis::parse("1:2").is_err());
        assert!(
            Axis {
                min: 2.0,
                max: 1.0,
                n: 5
            }
            .validate("map.omega")
            .unwrap_err()
            .to_string()
            .contains("map.omega")
        );
        assert!(
            Axis {
                min: 0.0,
                max: 1.0,
                n: 0
            }
            .validate("m")
            .is_err()
        );
        assert!(
            Axis {
                min: f64::NAN,
                max: 1.0,
                n: 3
            }
            .validate("m")
            .is_err()
        );
    }

    #[test]
    fn axis_values_must_be_distinct_in_f64() {
        // 10 points over 0.2 … 0.2 + 1e-16 (≈ 4 ulp): repeated values, refused by the parser
        // (string and table forms) and by `validate`; every accepted axis has strictly
        // increasing values (checked over the values themselves, the independent test).
        let e = Axis::parse("0.2:0.2000000000000001:10").unwrap_err();
        assert!(e.contains("distinct"), "{e}");
        let t: Result<Axis, _> = toml::from_str::<std::collections::BTreeMap<String, Axis>>(
            "a = { min = 0.2, max = 0.2000000000000001, n = 10 }",
        )
        .map(|m| m["a"]);
        assert!(t.unwrap_err().to_string().contains("distinct"));
        for s in ["0.2:0.2000001:10", "0.2:4:1000000", "1e-3:1e-3:1", "-1:1:3"] {
            let a = Axis::parse(s).unwrap();
            a.validate("m").unwrap();
            let v = a.values();
            assert!(v.windows(2).all(|w| w[1] > w[0]), "{s}");
        }
        // At the resolution limit: a step just above 8 ε·scale is accepted and distinct,
        // one just below refused.
        let scale = 1.0;
        for (k, ok) in [(9.0, true), (7.0, false)] {
            let a = Axis {
                min: scale,
                max: scale + 10.0 * k * f64::EPSILON * scale,
                n: 11,
            };
            assert_eq!(a.check_distinct().is_ok(), ok, "k = {k}");
            if ok {
                assert!(a.values().windows(2).all(|w| w[1] > w[0]));
            }
        }
    }
}

/// `[reverse]`: a reversal of a [drive] case (`strutt reverse`). The load torque goes from
/// T_L to −T_L over `load_ramp` and the motor from +`speed_rpm` to −`speed_rpm` (pinion) over
/// `speed_ramp` (trapezoidal speed profile through zero), both starting at `start`.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReverseStudy {
    /// Pinion speed before the reversal (rpm, > 0; default [drive] pinion_speed_rpm).
    pub speed_rpm: Option<f64>,
    /// Start of the reversal (s, > 0; default 0.5).
    pub start: Option<f64>,
    /// Duration of the speed ramp +n → −n (s, > 0; default 0.2).
    pub speed_ramp: Option<f64>,
    /// Duration t_r of the load ramp T_L → −T_L (s, > 0; default 0.2).
    pub load_ramp: Option<f64>,
    /// Simulated time (s; default 2.0), > start + both ramps.
    pub duration: Option<f64>,
}

impl ReverseStudy {
    /// Validate (every key named `reverse.<key>`).
    pub fn validate(&self) -> Result<(), ModelError> {
        for (name, v) in [
            ("reverse.speed_rpm", self.speed_rpm),
            ("reverse.start", self.start),
            ("reverse.speed_ramp", self.speed_ramp),
            ("reverse.load_ramp", self.load_ramp),
            ("reverse.duration", self.duration),
        ] {
            if let Some(v) = v {
                check::positive(name, v)?;
            }
        }
        let start = self.start.unwrap_or(0.5);
        let end = start
            + self
                .speed_ramp
                .unwrap_or(0.2)
                .max(self.load_ramp.unwrap_or(0.2));
        let d = self.duration.unwrap_or(2.0);
        if d <= end {
            return Err(ModelError::range(
                "reverse.duration",
                d,
                format!("> start + longest ramp = {end} s"),
            ));
        }
        Ok(())
    }
}
