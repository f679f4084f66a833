//! The one case loader: every case form becomes a gear train.
//!
//! - `[train]`: bodies, meshes, springs, torques and pre-load as written;
//! - `[drive]`: the dual-pinion drive (pinion_a, pinion_b, bull; meshes A and B; worm stages
//!   as grounded springs; the pre-load as the worm pre-twists);
//! - `[gear]` (physical single mesh): two free bodies, one mesh, the pinion torque and the
//!   gear torque that balances it.

use serde::{Deserialize, Serialize};
use std::path::Path;
use strutt_model::case::{CaseFile, check_name, read_capped, safe_name};
use strutt_model::error::ModelError;
use strutt_model::train::statics::{TrainStatics, statics};
use strutt_model::train::{Body, Flank, GearTrain, Ratio, Torque, TrainMesh};

use crate::StudyError;

/// The case form a train came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum CaseForm {
    /// `[train]`.
    Train,
    /// `[drive]` (the dual-pinion drive).
    Drive,
    /// `[gear]` (one physical mesh).
    SingleMesh,
}

/// A validated case as a gear train.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TrainCase {
    /// Case name (validated: it names the output directory).
    pub name: String,
    /// Description.
    pub description: String,
    /// Where the train came from.
    pub form: CaseForm,
    /// The train.
    pub train: GearTrain,
    /// Statics at the case's pre-load.
    pub statics: TrainStatics,
    /// Operating speed range of the input body (rpm), from `[margin] rpm_range`.
    pub rpm_range: Option<[f64; 2]>,
    /// The file as written.
    #[serde(skip)]
    pub file: CaseFile,
}

fn statics_failed(e: strutt_model::train::statics::StaticsError) -> StudyError {
    StudyError::Input(ModelError::OutOfRange {
        field: "train.torque".into(),
        value: format!("{e:?}"),
        allowed: "loads the train can hold at rest".into(),
    })
}

impl TrainCase {
    /// Read, parse and validate a case file of any form (`.json` as JSON, else TOML).
    pub fn load(path: &Path) -> Result<TrainCase, StudyError> {
        let text = read_capped(path)?;
        let is_json = path
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("json"));
        let file = if is_json {
            CaseFile::from_json(&text)
        } else {
            CaseFile::from_toml(&text)
        }
        .map_err(|message| ModelError::Parse {
            path: path.display().to_string(),
            message,
        })?;
        let stem = path
            .file_stem()
            .map(|s| safe_name(&s.to_string_lossy()))
            .unwrap_or_else(|| "case".into());
        TrainCase::from_file(file, &stem)
    }

    /// Validate a parsed case file; `default_name` is used when it has no `name`.
    pub fn from_file(file: CaseFile, default_name: &str) -> Result<TrainCase, StudyError> {
        let name = file
            .name
            .clone()
            .unwrap_or_else(|| default_name.to_string());
        check_name(&name)?;
        let forms = [
            ("[train]", file.train.is_some()),
            ("[drive]", file.drive.is_some()),
            ("[gear]", file.gear.is_some()),
        ];
        let given: Vec<&str> = forms.iter().filter(|f| f.1).map(|f| f.0).collect();
        if given.len() > 1 {
            return Err(ModelError::Conflict {
                field: "the gear train".into(),
                first: given[0].into(),
                second: given[1].into(),
            }
            .into());
        }
        let (form, train) = if let Some(t) = &file.train {
            (
                CaseForm::Train,
                crate::design::designed_train(t, None)?.train,
            )
        } else if let Some(d) = &file.drive {
            let model = d.build()?;
            model.statics()?;
            (CaseForm::Drive, GearTrain::from_drive(&model))
        } else if let Some(g) = &file.gear {
            let single = strutt_model::case::Case::from_file(file.clone(), &name)?;
            (CaseForm::SingleMesh, single_mesh_train(g, &single)?)
        } else {
            return Err(ModelError::Missing {
                field: "train".into(),
                hint: "a gear-train analysis needs a [train], [drive] or [gear] table".into(),
            }
            .into());
        };
        let rpm_range = match &file.margin {
            Some(m) => {
                m.validate()?;
                m.rpm_range
            }
            None => None,
        };
        // The case's own speed, checked where it was written.
        if let Some(r) = train.speed_rpm {
            let key = match form {
                CaseForm::Train => "train.speed_rpm",
                CaseForm::Drive => "drive.pinion_speed_rpm",
                CaseForm::SingleMesh => "gear.pinion_speed_rpm",
            };
            crate::speed::check_rpm(&train, key, r)?;
        }
        let statics = statics(&train, train.preload_magnitude()).map_err(statics_failed)?;
        Ok(TrainCase {
            name,
            description: file.description.clone().unwrap_or_default(),
            form,
            train,
            statics,
            rpm_range,
            file,
        })
    }
}

/// The physical single mesh as a two-body train: pinion and gear turn freely, the pinion
/// torque T₁ = F_m r_p drives and the gear torque −F_m r_g balances it; ζ, the stiffness
/// shape, the STE E_n = η_n l_c and the dead zone |x| ≤ b̄ (the clearance 2 b̄ l_c of the
/// one-sided contact law) come from the validated case (`[model]` or `[gear]`). Without a
/// length scale (no torque and no `length_scale`) the train carries no load and no STE.
pub fn single_mesh_train(
    g: &strutt_model::physical::GearData,
    case: &strutt_model::case::Case,
) -> Result<GearTrain, StudyError> {
    let c = case.conversion.clone().unwrap_or_else(|| g.conversion());
    let p = &case.params;
    let (r_p, r_g) = (c.r1, c.r2);
    let bodies = vec![
        Body {
            name: "pinion".into(),
            inertia: g.pinion_inertia,
            speed_ratio: Ratio::ONE,
        },
        Body {
            name: "gear".into(),
            inertia: g.gear_inertia,
            speed_ratio: Ratio::new(g.pinion_teeth as u128, g.gear_teeth as u128)
                .ok_or_else(|| ModelError::range("gear.gear_teeth", g.gear_teeth as f64, "≥ 1"))?,
        },
    ];
    let me = c.equivalent_mass;
    let zeta = p.zeta;
    let lc = c.length_scale;
    let force = lc.map_or(0.0, |l| p.fbar * c.mesh_stiffness * l);
    let t1 = force * r_p;
    let ste = match lc {
        Some(l) => p
            .ste
            .iter()
            .map(|h| strutt_model::Harmonic {
                amplitude: h.amplitude * l,
                ..*h
            })
            .collect(),
        None => vec![],
    };
    let speed_rpm = case.speed_given.then(|| c.rpm_from_omega(p.omega));
    let mesh = TrainMesh {
        name: "pinion-gear".into(),
        pinion: 0,
        gear: 1,
        pinion_teeth: g.pinion_teeth,
        gear_teeth: g.gear_teeth,
        r_p,
        r_g,
        pressure_angle_deg: Some(g.pressure_angle_deg),
        module_mm: Some(g.module_mm),
        flank: Flank::Right,
        stiffness_mean: c.mesh_stiffness,
        shape: p.stiffness.clone(),
        damping_ratio: zeta,
        damping: 2.0 * zeta * (c.mesh_stiffness * me).sqrt(),
        ste,
        clearance: 2.0 * p.backlash * lc.unwrap_or(0.0),
        phase: 0.0,
        cycles_per_rev: Ratio::new(g.pinion_teeth as u128, 1).expect("teeth ≥ 1"),
        cycles_per_period: 1,
        iso6336: g.iso6336,
    };
    Ok(GearTrain {
        bodies,
        meshes: vec![mesh],
        springs: vec![],
        torques: vec![
            Torque {
                name: "drive".into(),
                body: 0,
                torque: t1,
            },
            Torque {
                name: "load".into(),
                body: 1,
                torque: -t1 * r_g / r_p,
            },
        ],
        preload: None,
        input: 0,
        speed_rpm,
        period_revs: Ratio::new(1, g.pinion_teeth as u128).expect("teeth ≥ 1"),
    })
}
