//! Validation of `[train]` into a [`GearTrain`], and the older case forms (`[drive]`, the
//! single mesh of `[gear]`) as gear trains. Every error names the key as written.

use super::input::{Flank, MeshInput, PatternEntry, TrainInput};
use super::kinematics::{Ratio, common_period};
use super::statics::{StaticsError, statics};
use super::{
    Body, GearTrain, MAX_BODIES, MAX_CYCLES_PER_PERIOD, MAX_MESHES, Preload, Spring, Torque,
    TrainMesh,
};
use crate::drive::DriveModel;
use crate::error::{ModelError, check};
use crate::physical::resolve_stiffness;
use crate::stiffness::MeshStiffness;

/// The name that stands for the imposed kinematic motion in `between`.
pub const GROUND: &str = "ground";
/// Accepted inertias (kg m²): from a watch gear to a ship's propeller shaft line; outside
/// this range the frequencies (and with them every solver's work) are not a drive's.
pub const INERTIA_RANGE: (f64, f64) = (1e-12, 1e9);
/// Accepted mean mesh and spring stiffnesses (N/m and N m/rad).
pub const STIFFNESS_RANGE: (f64, f64) = (1e-3, 1e15);
/// Most teeth on one member.
pub const MAX_TEETH: u32 = 100_000;
/// Largest accepted damping ratio (as the single mesh).
pub const MAX_DAMPING_RATIO: f64 = crate::params::MAX_ZETA;
/// Fixed-point iterations of the ISO 6336 stiffness at the static load.
const ISO_ITERATIONS: usize = 50;
/// Relative change of every ISO 6336 stiffness at which the iteration stops.
const ISO_TOLERANCE: f64 = 1e-13;

fn in_range(field: &str, v: f64, (lo, hi): (f64, f64), what: &str) -> Result<f64, ModelError> {
    if v.is_finite() && v >= lo && v <= hi {
        Ok(v)
    } else {
        Err(ModelError::range(
            field,
            v,
            format!(
                "in [{}, {}] {what}",
                crate::error::fmt_value(lo),
                crate::error::fmt_value(hi)
            ),
        ))
    }
}

fn unique<'a>(kind: &str, names: impl Iterator<Item = &'a str>) -> Result<(), ModelError> {
    let mut seen = std::collections::BTreeSet::new();
    for (i, n) in names.enumerate() {
        let field = format!("train.{kind}[{i}].name");
        if n.is_empty() || n.len() > 64 || n.chars().any(|c| c.is_control()) {
            return Err(ModelError::OutOfRange {
                field,
                value: format!("{n:?}"),
                allowed: "1–64 printable characters".into(),
            });
        }
        if n == GROUND {
            return Err(ModelError::OutOfRange {
                field,
                value: format!("{n:?}"),
                allowed: format!("any name but {GROUND:?} (it stands for the imposed motion)"),
            });
        }
        if !seen.insert(n) {
            return Err(ModelError::OutOfRange {
                field,
                value: format!("{n:?}"),
                allowed: format!("a name not used by another {kind}"),
            });
        }
    }
    Ok(())
}

fn body_of(bodies: &[Body], field: &str, name: &str) -> Result<usize, ModelError> {
    bodies
        .iter()
        .position(|b| b.name == name)
        .ok_or_else(|| ModelError::OutOfRange {
            field: field.into(),
            value: format!("{name:?}"),
            allowed: format!(
                "the name of a [[train.body]] ({})",
                bodies
                    .iter()
                    .map(|b| b.name.as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        })
}

/// One mesh without kinematics (cycles filled in later).
fn build_mesh(
    i: usize,
    m: &MeshInput,
    bodies: &[Body],
    line_load: Option<f64>,
) -> Result<TrainMesh, ModelError> {
    let f = format!("train.mesh[{i}]");
    if m.design.is_some() {
        return Err(ModelError::Missing {
            field: format!("{f}.design"),
            hint: "a mesh with a tooth design is built by the case loader with the slice model \
                   (TrainInput::build_designed), not by TrainInput::build"
                .into(),
        });
    }
    let pinion = body_of(bodies, &format!("{f}.pinion"), &m.pinion)?;
    let gear = body_of(bodies, &format!("{f}.gear"), &m.gear)?;
    if pinion == gear {
        return Err(ModelError::OutOfRange {
            field: format!("{f}.gear"),
            value: format!("{:?}", m.gear),
            allowed: "a body other than the pinion's".into(),
        });
    }
    for (k, z) in [
        ("pinion_teeth", m.pinion_teeth),
        ("gear_teeth", m.gear_teeth),
    ] {
        if z == 0 || z > MAX_TEETH {
            return Err(ModelError::range(
                format!("{f}.{k}"),
                f64::from(z),
                format!("an integer in [1, {MAX_TEETH}]"),
            ));
        }
    }
    let (r_p, r_g, alpha, module) = match (
        m.module_mm,
        m.pinion_base_radius_mm,
        m.gear_base_radius_mm,
    ) {
        (Some(mm), None, None) => {
            in_range(&format!("{f}.module_mm"), mm, (1e-3, 1e3), "mm")?;
            let a = m.pressure_angle_deg.unwrap_or(20.0);
            check::in_open(&format!("{f}.pressure_angle_deg"), a, 0.0, 60.0)?;
            let c = a.to_radians().cos();
            (
                0.5e-3 * mm * m.pinion_teeth as f64 * c,
                0.5e-3 * mm * m.gear_teeth as f64 * c,
                Some(a),
                Some(mm),
            )
        }
        (None, Some(rp), Some(rg)) => {
            in_range(&format!("{f}.pinion_base_radius_mm"), rp, (1e-3, 1e5), "mm")?;
            in_range(&format!("{f}.gear_base_radius_mm"), rg, (1e-3, 1e5), "mm")?;
            if m.pressure_angle_deg.is_some() {
                return Err(ModelError::Conflict {
                    field: "pressure angle".into(),
                    first: format!("{f}.pressure_angle_deg"),
                    second: format!("{f}.pinion_base_radius_mm (base radii already hold it)"),
                });
            }
            (rp * 1e-3, rg * 1e-3, None, None)
        }
        (Some(_), _, _) => {
            return Err(ModelError::Conflict {
                field: "mesh radii".into(),
                first: format!("{f}.module_mm"),
                second: format!("{f}.pinion_base_radius_mm / gear_base_radius_mm"),
            });
        }
        _ => {
            return Err(ModelError::Missing {
                field: format!("{f}.module_mm"),
                hint: format!(
                    "give {f}.module_mm (with pressure_angle_deg), or both {f}.pinion_base_radius_mm and {f}.gear_base_radius_mm"
                ),
            });
        }
    };
    let iso = match &m.iso6336 {
        Some(input) => {
            input.validate(&format!("{f}.iso6336"))?;
            let (Some(mm), Some(a)) = (module, alpha) else {
                return Err(ModelError::Missing {
                    field: format!("{f}.module_mm"),
                    hint: "the ISO 6336 stiffness needs the module and the pressure angle".into(),
                });
            };
            let eps = match &m.stiffness {
                Some(crate::physical::StiffnessInput::Rectangular { contact_ratio, .. }) => {
                    *contact_ratio
                }
                _ => None,
            };
            Some(input.stiffness(
                [m.pinion_teeth, m.gear_teeth],
                mm,
                a,
                eps,
                line_load.map(|w| w / input.face_width_mm),
            ))
        }
        None => None,
    };
    let (shape, k_mean) =
        resolve_stiffness(&f, m.stiffness.as_ref(), m.mesh_stiffness, iso.as_ref())?;
    in_range(
        &format!("{f}.mesh_stiffness"),
        k_mean,
        STIFFNESS_RANGE,
        "N/m",
    )?;
    let shape = shape.unwrap_or_else(MeshStiffness::constant);
    shape.validate(&format!("{f}.stiffness"))?;
    let zeta = m.damping_ratio.ok_or_else(|| ModelError::Missing {
        field: format!("{f}.damping_ratio"),
        hint: "give the mesh damping ratio ζ_m (typically 0.02–0.1)".into(),
    })?;
    in_range(
        &format!("{f}.damping_ratio"),
        zeta,
        (0.0, MAX_DAMPING_RATIO),
        "",
    )?;
    for (k, h) in m.ste.iter().enumerate() {
        h.validate(&format!("{f}.ste[{k}]"))?;
    }
    let clearance = match (m.backlash, m.backlash_total) {
        (Some(_), Some(_)) => {
            return Err(ModelError::Conflict {
                field: "backlash".into(),
                first: format!("{f}.backlash"),
                second: format!("{f}.backlash_total"),
            });
        }
        (Some(b), None) => 2.0 * check::non_negative(&format!("{f}.backlash"), b)?,
        (None, Some(t)) => {
            check::non_negative(&format!("{f}.backlash_total.value"), t.value)?;
            2.0 * t.half_width(alpha.unwrap_or(0.0))
        }
        (None, None) => 0.0,
    };
    let phase = match (m.phase, m.placement_deg) {
        (Some(_), Some(_)) => {
            return Err(ModelError::Conflict {
                field: "mesh phase".into(),
                first: format!("{f}.phase"),
                second: format!("{f}.placement_deg"),
            });
        }
        (Some(g), None) => crate::drive::check_phase(&format!("{f}.phase"), g)?,
        (None, Some(a)) => {
            check::finite(&format!("{f}.placement_deg"), a)?;
            let off = match m.flank_offset {
                Some(o) => crate::drive::check_phase(&format!("{f}.flank_offset"), o)?,
                None => 0.0,
            };
            (m.gear_teeth as f64 * a / 360.0 + off).rem_euclid(1.0)
        }
        (None, None) => {
            if m.flank_offset.is_some() {
                return Err(ModelError::Missing {
                    field: format!("{f}.placement_deg"),
                    hint: "flank_offset is added to the phase from placement_deg".into(),
                });
            }
            0.0
        }
    };
    let mut mesh = TrainMesh {
        name: m.name.clone(),
        pinion,
        gear,
        pinion_teeth: m.pinion_teeth,
        gear_teeth: m.gear_teeth,
        r_p,
        r_g,
        pressure_angle_deg: alpha,
        module_mm: module,
        flank: m.flank.unwrap_or(Flank::Right),
        stiffness_mean: k_mean,
        shape,
        damping_ratio: zeta,
        damping: 0.0,
        ste: m.ste.clone(),
        clearance,
        phase,
        cycles_per_rev: Ratio::ONE,
        cycles_per_period: 1,
        iso6336: iso,
    };
    mesh.damping = 2.0 * zeta * (k_mean * mesh.equivalent_mass(bodies)).sqrt();
    Ok(mesh)
}

/// Speed ratios of every body by propagation from the input over meshes and shafts.
fn kinematics(
    bodies: &mut [Body],
    input: usize,
    meshes: &[TrainMesh],
    shafts: &[(usize, usize, String)],
) -> Result<(), ModelError> {
    let n = bodies.len();
    let mut ratio: Vec<Option<Ratio>> = vec![None; n];
    ratio[input] = Some(Ratio::ONE);
    let overflow = |field: String| ModelError::OutOfRange {
        field,
        value: "the tooth ratios".into(),
        allowed: "speed ratios whose numerator and denominator fit in 64 bits".into(),
    };
    loop {
        let mut changed = false;
        for (i, m) in meshes.iter().enumerate() {
            let f = format!("train.mesh[{i}]");
            let links = [
                (m.pinion, m.gear, m.pinion_teeth as u64, m.gear_teeth as u64),
                (m.gear, m.pinion, m.gear_teeth as u64, m.pinion_teeth as u64),
            ];
            for (from, to, z_from, z_to) in links {
                if let Some(r) = ratio[from] {
                    let r_to = r.scale(z_from, z_to).ok_or_else(|| overflow(f.clone()))?;
                    match ratio[to] {
                        None => {
                            ratio[to] = Some(r_to);
                            changed = true;
                        }
                        Some(old) if old != r_to => {
                            return Err(ModelError::OutOfRange {
                                field: format!("{f}.gear_teeth"),
                                value: format!("{}/{}", m.pinion_teeth, m.gear_teeth),
                                allowed: format!(
                                    "tooth counts that agree with the other meshes: body {:?} would turn at {}/{} and at {}/{} of the input speed",
                                    bodies[to].name, old.num, old.den, r_to.num, r_to.den
                                ),
                            });
                        }
                        _ => {}
                    }
                }
            }
        }
        for (a, b, f) in shafts {
            for (x, y) in [(*a, *b), (*b, *a)] {
                if let Some(r) = ratio[x] {
                    match ratio[y] {
                        None => {
                            ratio[y] = Some(r);
                            changed = true;
                        }
                        Some(old) if old != r => {
                            return Err(ModelError::OutOfRange {
                                field: f.clone(),
                                value: format!("[{:?}, {:?}]", bodies[*a].name, bodies[*b].name),
                                allowed: "two bodies on one shaft (the same speed); these turn at different speeds through the meshes".into(),
                            });
                        }
                        _ => {}
                    }
                }
            }
        }
        if !changed {
            break;
        }
    }
    for (i, r) in ratio.iter().enumerate() {
        match r {
            Some(r) => bodies[i].speed_ratio = *r,
            None => {
                return Err(ModelError::OutOfRange {
                    field: format!("train.body[{i}]"),
                    value: format!("{:?}", bodies[i].name),
                    allowed: "a body joined to the input body by meshes or shafts (its speed follows from them)".into(),
                });
            }
        }
    }
    Ok(())
}

/// Fill in the cycles per revolution and per common period of every mesh.
fn periods(train: &mut GearTrain) -> Result<(), ModelError> {
    let c: Vec<Ratio> = train
        .meshes
        .iter()
        .map(|m| {
            train.bodies[m.pinion]
                .speed_ratio
                .scale(m.pinion_teeth as u64, 1)
        })
        .collect::<Option<Vec<_>>>()
        .ok_or_else(|| ModelError::OutOfRange {
            field: "train.mesh".into(),
            value: "the tooth ratios".into(),
            allowed: "mesh frequencies whose ratios fit in 64 bits".into(),
        })?;
    let (period, counts) = common_period(&c).ok_or_else(|| ModelError::OutOfRange {
        field: "train.mesh".into(),
        value: "the tooth ratios".into(),
        allowed: "a common period of all meshes whose ratio fits in 64 bits".into(),
    })?;
    for (m, (ci, k)) in train.meshes.iter_mut().zip(c.iter().zip(&counts)) {
        m.cycles_per_rev = *ci;
        m.cycles_per_period = *k;
    }
    if let Some((i, m)) = train
        .meshes
        .iter()
        .enumerate()
        .find(|(_, m)| m.cycles_per_period > MAX_CYCLES_PER_PERIOD)
    {
        let list: Vec<String> = train
            .meshes
            .iter()
            .map(|m| format!("{} {} cycles", m.name, m.cycles_per_period))
            .collect();
        return Err(ModelError::OutOfRange {
            field: format!("train.mesh[{i}].gear_teeth"),
            value: format!(
                "{}: the train repeats only every {}/{} input revolutions ({})",
                m.gear_teeth,
                period.num,
                period.den,
                list.join(", ")
            ),
            allowed: format!(
                "tooth counts whose common period holds at most {MAX_CYCLES_PER_PERIOD} cycles of any mesh (a hunting-tooth period this long is beyond the exact solvers' work bound)"
            ),
        });
    }
    train.period_revs = period;
    Ok(())
}

fn statics_error(e: StaticsError) -> ModelError {
    match e {
        StaticsError::Unbalanced { net } => ModelError::OutOfRange {
            field: "train.torque".into(),
            value: format!(
                "a net torque of {} N m (reduced to the input body)",
                crate::view::sig4(net)
            ),
            allowed: "torques that balance when no body is grounded (else the train accelerates): balance the load with drive torques, or ground a body with a [[train.spring]] to \"ground\"".into(),
        },
        StaticsError::Unsupported { bodies } => ModelError::OutOfRange {
            field: "train.spring".into(),
            value: format!("bodies {} held by nothing", bodies.join(", ")),
            allowed: "a train in which every body is held by a mesh or a spring (at most one free rotation of the whole train)".into(),
        },
        StaticsError::NoEquilibrium => ModelError::OutOfRange {
            field: "train.torque".into(),
            value: "the external torques".into(),
            allowed: "loads the train can hold at rest (no contact state of the meshes gives an equilibrium)".into(),
        },
    }
}

impl TrainInput {
    /// Validate and build the train.
    pub fn build(&self) -> Result<GearTrain, ModelError> {
        if self.bodies.is_empty() || self.bodies.len() > MAX_BODIES {
            return Err(ModelError::range(
                "train.body",
                self.bodies.len() as f64,
                format!("1 to {MAX_BODIES} [[train.body]] tables"),
            ));
        }
        if self.meshes.is_empty() || self.meshes.len() > MAX_MESHES {
            return Err(ModelError::range(
                "train.mesh",
                self.meshes.len() as f64,
                format!("1 to {MAX_MESHES} [[train.mesh]] tables"),
            ));
        }
        unique("body", self.bodies.iter().map(|b| b.name.as_str()))?;
        unique("mesh", self.meshes.iter().map(|b| b.name.as_str()))?;
        unique("spring", self.springs.iter().map(|b| b.name.as_str()))?;
        unique("torque", self.torques.iter().map(|b| b.name.as_str()))?;
        let mut bodies = Vec::with_capacity(self.bodies.len());
        for (i, b) in self.bodies.iter().enumerate() {
            in_range(
                &format!("train.body[{i}].inertia"),
                b.inertia,
                INERTIA_RANGE,
                "kg m²",
            )?;
            bodies.push(Body {
                name: b.name.clone(),
                inertia: b.inertia,
                speed_ratio: Ratio::ONE,
            });
        }
        let mut meshes = Vec::with_capacity(self.meshes.len());
        for (i, m) in self.meshes.iter().enumerate() {
            meshes.push(build_mesh(i, m, &bodies, None)?);
        }
        let input = match &self.input {
            Some(name) => body_of(&bodies, "train.input", name)?,
            None => meshes[0].pinion,
        };
        let speed_rpm = match self.speed_rpm {
            Some(n) => Some(in_range("train.speed_rpm", n, (1e-6, 1e7), "rpm")?),
            None => None,
        };
        let mut springs = Vec::with_capacity(self.springs.len());
        let mut shafts = Vec::new();
        for (i, s) in self.springs.iter().enumerate() {
            let f = format!("train.spring[{i}]");
            let [x, y] = &s.between;
            let (a, b) = match (x.as_str() == GROUND, y.as_str() == GROUND) {
                (true, true) => {
                    return Err(ModelError::OutOfRange {
                        field: format!("{f}.between"),
                        value: format!("[{x:?}, {y:?}]"),
                        allowed: "at least one body".into(),
                    });
                }
                (false, true) => (body_of(&bodies, &format!("{f}.between[0]"), x)?, None),
                (true, false) => (body_of(&bodies, &format!("{f}.between[1]"), y)?, None),
                (false, false) => {
                    let a = body_of(&bodies, &format!("{f}.between[0]"), x)?;
                    let b = body_of(&bodies, &format!("{f}.between[1]"), y)?;
                    if a == b {
                        return Err(ModelError::OutOfRange {
                            field: format!("{f}.between"),
                            value: format!("[{x:?}, {y:?}]"),
                            allowed: "two different bodies, or a body and \"ground\"".into(),
                        });
                    }
                    shafts.push((a, b, format!("{f}.between")));
                    (a, Some(b))
                }
            };
            let k = in_range(
                &format!("{f}.stiffness"),
                s.stiffness,
                STIFFNESS_RANGE,
                "N m/rad",
            )?;
            let i_red = match b {
                None => bodies[a].inertia,
                Some(b) => {
                    let (ia, ib) = (bodies[a].inertia, bodies[b].inertia);
                    ia * ib / (ia + ib)
                }
            };
            let (c, ratio) = match (s.damping_ratio, s.damping) {
                (Some(_), Some(_)) => {
                    return Err(ModelError::Conflict {
                        field: "spring damping".into(),
                        first: format!("{f}.damping_ratio"),
                        second: format!("{f}.damping"),
                    });
                }
                (Some(z), None) => {
                    in_range(
                        &format!("{f}.damping_ratio"),
                        z,
                        (0.0, MAX_DAMPING_RATIO),
                        "",
                    )?;
                    (2.0 * z * (k * i_red).sqrt(), Some(z))
                }
                (None, Some(c)) => (check::non_negative(&format!("{f}.damping"), c)?, None),
                (None, None) => {
                    return Err(ModelError::Missing {
                        field: format!("{f}.damping_ratio"),
                        hint: "give damping_ratio (typically 0.01–0.05) or damping (N m s/rad)"
                            .into(),
                    });
                }
            };
            springs.push(Spring {
                name: s.name.clone(),
                a,
                b,
                stiffness: k,
                damping: c,
                damping_ratio: ratio,
            });
        }
        kinematics(&mut bodies, input, &meshes, &shafts)?;
        let mut torques = Vec::with_capacity(self.torques.len());
        for (i, t) in self.torques.iter().enumerate() {
            let f = format!("train.torque[{i}]");
            torques.push(Torque {
                name: t.name.clone(),
                body: body_of(&bodies, &format!("{f}.body"), &t.body)?,
                torque: torque_in_range(&format!("{f}.torque"), t.torque)?,
            });
        }
        let preload = match &self.preload {
            None => None,
            Some(p) => {
                let magnitude = check::non_negative("train.preload.torque", p.torque)?;
                if p.pattern.is_empty() {
                    return Err(ModelError::Missing {
                        field: "train.preload.pattern".into(),
                        hint: "give the torques per unit pre-load, e.g. [{ body = \"pinion_a\", torque = 1 }, { body = \"pinion_b\", torque = -1 }]".into(),
                    });
                }
                let mut pattern = vec![0.0; bodies.len()];
                for (k, e) in p.pattern.iter().enumerate() {
                    add_entry(&mut pattern, k, e, &bodies, &springs)?;
                }
                let reference = match &p.reference {
                    None => None,
                    Some(name) => Some(
                        self.meshes
                            .iter()
                            .position(|m| &m.name == name)
                            .ok_or_else(|| ModelError::OutOfRange {
                                field: "train.preload.reference".into(),
                                value: format!("{name:?}"),
                                allowed: "the name of a [[train.mesh]]".into(),
                            })?,
                    ),
                };
                Some(Preload {
                    magnitude,
                    pattern,
                    reference,
                })
            }
        };
        let mut train = GearTrain {
            bodies,
            meshes,
            springs,
            torques,
            preload,
            input,
            speed_rpm,
            period_revs: Ratio::ONE,
        };
        periods(&mut train)?;
        normalise_preload(&mut train)?;
        // ISO 6336 stiffness at each mesh's own static load (the line-load factor): fixed
        // point of k_m → statics → F_m → k_m.
        if self.meshes.iter().any(|m| m.iso6336.is_some()) {
            for _ in 0..ISO_ITERATIONS {
                let st = statics(&train, train.preload_magnitude()).map_err(statics_error)?;
                let mut change: f64 = 0.0;
                for (i, m) in self.meshes.iter().enumerate() {
                    if m.iso6336.is_none() {
                        continue;
                    }
                    let old = &train.meshes[i];
                    // Tangential force at the reference circle, F_t = F_n cos α.
                    let ft = st.force[i].abs()
                        * old.pressure_angle_deg.unwrap_or(20.0).to_radians().cos();
                    let mut new = build_mesh(i, m, &train.bodies, Some(ft))?;
                    new.cycles_per_rev = old.cycles_per_rev;
                    new.cycles_per_period = old.cycles_per_period;
                    change = change.max((new.stiffness_mean / old.stiffness_mean - 1.0).abs());
                    train.meshes[i] = new;
                }
                normalise_preload(&mut train)?;
                if change <= ISO_TOLERANCE {
                    break;
                }
            }
        }
        statics(&train, train.preload_magnitude()).map_err(statics_error)?;
        Ok(train)
    }
}

fn add_entry(
    pattern: &mut [f64],
    k: usize,
    e: &PatternEntry,
    bodies: &[Body],
    springs: &[Spring],
) -> Result<(), ModelError> {
    let f = format!("train.preload.pattern[{k}]");
    let t = torque_in_range(&format!("{f}.torque"), e.torque)?;
    match (&e.body, &e.spring) {
        (Some(b), None) => {
            pattern[body_of(bodies, &format!("{f}.body"), b)?] += t;
        }
        (None, Some(s)) => {
            let sp =
                springs
                    .iter()
                    .find(|x| &x.name == s)
                    .ok_or_else(|| ModelError::OutOfRange {
                        field: format!("{f}.spring"),
                        value: format!("{s:?}"),
                        allowed: "the name of a [[train.spring]]".into(),
                    })?;
            // A pre-twist δ of the spring: k(d·q − δ) → generalised torque +kδ d.
            pattern[sp.a] += t;
            if let Some(b) = sp.b {
                pattern[b] -= t;
            }
        }
        _ => {
            return Err(ModelError::OutOfRange {
                field: f,
                value: "both or neither of body and spring".into(),
                allowed: "exactly one of body (a torque on it) or spring (its pre-twist)".into(),
            });
        }
    }
    Ok(())
}

/// With a reference mesh, scale the pattern so that the magnitude P is that mesh's no-load
/// pinion torque r_p F_ref (every mesh closed, external torques off).
fn normalise_preload(train: &mut GearTrain) -> Result<(), ModelError> {
    let Some(p) = &train.preload else {
        return Ok(());
    };
    let Some(r) = p.reference else {
        return Ok(());
    };
    let mut bare = train.clone();
    bare.torques.clear();
    let st = statics(&bare, 1.0).map_err(statics_error)?;
    let f = st.release[r].preload_force;
    if f.is_finite() && f > 0.0 {
        let s = 1.0 / (train.meshes[r].r_p * f);
        if let Some(p) = &mut train.preload {
            p.pattern.iter_mut().for_each(|v| *v *= s);
        }
        Ok(())
    } else {
        Err(ModelError::OutOfRange {
            field: "train.preload.pattern".into(),
            value: format!("a pattern that puts {} N on mesh {:?}", crate::view::sig4(f), train.meshes[r].name),
            allowed: "a pattern that presses the reference mesh's working flank (positive force with no load)".into(),
        })
    }
}

impl GearTrain {
    /// The whole drive of `[drive]` as a gear train: bodies pinion_a, pinion_b, bull; mesh A
    /// (right flank), mesh B (left flank, phase γ); worm stages as grounded springs; the load
    /// as a torque on the bull gear; the pre-load as the worm pre-twists k_w δ_c (the same
    /// generalised torques as [`DriveModel::forcing`]), magnitude T_pre.
    pub fn from_drive(d: &DriveModel) -> GearTrain {
        let names = ["pinion_a", "pinion_b", "bull"];
        let mut bodies: Vec<Body> = (0..3)
            .map(|i| Body {
                name: names[i].into(),
                inertia: d.inertia[i],
                speed_ratio: Ratio::ONE,
            })
            .collect();
        let bull_ratio = Ratio::new(d.pinion_teeth as u128, d.gear_teeth as u128)
            .expect("validated tooth counts");
        bodies[2].speed_ratio = bull_ratio;
        let mut meshes = Vec::new();
        let mut delta = [0.0; 2];
        let fpre = d.preload_torque / d.r_p;
        for (c, mesh) in d.meshes.iter().enumerate() {
            let Some(m) = mesh else { continue };
            delta[c] = fpre * (1.0 / m.stiffness_mean + d.r_p * d.r_p / d.worm_stiffness) / d.r_p;
            meshes.push(TrainMesh {
                name: ["A", "B"][c].into(),
                pinion: c,
                gear: 2,
                pinion_teeth: d.pinion_teeth,
                gear_teeth: d.gear_teeth,
                r_p: d.r_p,
                r_g: d.r_g,
                pressure_angle_deg: None,
                module_mm: None,
                flank: [Flank::Right, Flank::Left][c],
                stiffness_mean: m.stiffness_mean,
                shape: m.shape.clone(),
                damping_ratio: m.damping_ratio,
                damping: m.damping,
                ste: m.ste.clone(),
                clearance: m.backlash,
                phase: d.phase_of(c),
                cycles_per_rev: Ratio::new(d.pinion_teeth as u128, 1).expect("teeth ≥ 1"),
                cycles_per_period: 1,
                iso6336: None,
            });
        }
        let springs = (0..2)
            .map(|c| Spring {
                name: ["worm_a", "worm_b"][c].into(),
                a: c,
                b: None,
                stiffness: d.worm_stiffness,
                damping: d.worm_damping[c],
                damping_ratio: Some(d.worm_damping_ratio),
            })
            .collect();
        let kw = d.worm_stiffness;
        let pattern = if d.preload_torque > 0.0 {
            vec![
                kw * delta[0] / d.preload_torque,
                -kw * delta[1] / d.preload_torque,
                0.0,
            ]
        } else {
            vec![0.0; 3]
        };
        GearTrain {
            bodies,
            meshes,
            springs,
            torques: vec![Torque {
                name: "load".into(),
                body: 2,
                torque: -d.load_torque,
            }],
            preload: Some(Preload {
                magnitude: d.preload_torque,
                pattern,
                reference: None,
            }),
            input: 0,
            speed_rpm: d.pinion_speed_rpm,
            period_revs: Ratio::new(1, d.pinion_teeth as u128).expect("teeth ≥ 1"),
        }
    }
}

/// Largest external torque magnitude accepted (N m): far beyond any gear drive, low enough
/// that forces, deflections and energies stay far inside the floating-point range.
pub const MAX_TORQUE: f64 = 1e9;

fn torque_in_range(field: &str, t: f64) -> Result<f64, ModelError> {
    if t.is_finite() && t.abs() <= MAX_TORQUE {
        Ok(t)
    } else {
        Err(ModelError::range(
            field,
            t,
            format!("finite, |T| ≤ {MAX_TORQUE:e} N m"),
        ))
    }
}
