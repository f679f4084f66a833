//! The batch engine of gear-train maps and the command-line overrides, against the one-shot
//! computation they must reproduce bit for bit.
use std::path::{Path, PathBuf};
use strutt_study::batch::{Block, merge, rows_resumable, shard_rows};
use strutt_study::map::{MapJob, MapParameter, assemble, map_rows, map_study};
use strutt_study::{Overrides, StudyError, TrainCase};
use strutt_train::floquet::FloquetOptions;

fn case(name: &str) -> TrainCase {
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../reports/cases")
        .join(name);
    TrainCase::load(&p).unwrap()
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("strutt-study-batch-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// A (speed × γ) map of the dual-pinion drive through its primary tongue at κ = 0.3.
fn job() -> MapJob {
    let c = case("dual_pinion.toml")
        .with_overrides(&Overrides {
            kappa: Some(0.3),
            ..Default::default()
        })
        .unwrap();
    let rpm: Vec<f64> = (0..24).map(|i| 600.0 + 4.0 * i as f64).collect();
    let values: Vec<f64> = (0..7).map(|i| i as f64 / 7.0).collect();
    MapJob::new(
        &c,
        "dual_pinion.toml",
        &rpm,
        MapParameter::MeshPhase { mesh: "B".into() },
        &values,
        &FloquetOptions::default(),
        true,
    )
    .unwrap()
}

#[test]
fn shards_through_their_bytes_merge_to_the_one_shot_map() {
    let job = job();
    let one = assemble(&job, map_rows(&job, 0..job.values.len()).unwrap());
    assert!(!one.boundaries.is_empty(), "the window crosses the tongue");
    for n in [1, 2, 3, 7] {
        let dir = tmp(&format!("shards{n}"));
        let mut blocks = vec![];
        for k in 1..=n {
            let r = shard_rows(job.values.len(), k, n).unwrap();
            let rows = map_rows(&job, r.clone()).unwrap();
            let p = dir.join(format!("{k}.shard"));
            strutt_study::batch::write_atomic(&p, &Block::new(&job, r, rows).to_bytes()).unwrap();
            blocks.push((p.clone(), Block::read(&p).unwrap()));
        }
        let (j, rows) = merge(blocks).unwrap();
        assert_eq!(j, job);
        // Bit for bit: the same map, compared as its JSON bytes.
        assert_eq!(
            serde_json::to_vec(&assemble(&j, rows)).unwrap(),
            serde_json::to_vec(&one).unwrap(),
            "{n} shards"
        );
    }
    assert!(shard_rows(7, 1, 8).is_err(), "more shards than rows");
    assert!(shard_rows(7, 0, 3).is_err());
}

#[test]
fn merge_refuses_gaps_overlaps_foreign_studies_and_edited_blocks() {
    let job = job();
    let dir = tmp("refuse");
    let write = |name: &str, j: &MapJob, r: std::ops::Range<usize>| {
        let p = dir.join(name);
        let rows = map_rows(j, r.clone()).unwrap();
        strutt_study::batch::write_atomic(&p, &Block::new(j, r, rows).to_bytes()).unwrap();
        p
    };
    let a = write("a", &job, 0..3);
    let b = write("b", &job, 3..7);
    let c = write("c", &job, 2..7);
    let read = |p: &PathBuf| (p.clone(), Block::read(p).unwrap());
    let msg = |r: Result<_, StudyError>| r.err().map(|e| e.to_string()).unwrap_or_default();
    assert!(msg(merge(vec![read(&a)])).contains("in no shard"));
    assert!(msg(merge(vec![read(&a), read(&c)])).contains("overlap"));
    assert!(merge(vec![read(&a), read(&b)]).is_ok());
    // Another study: the same axes on another case state (a stiffer worm stage).
    let mut other = job.clone();
    other.train.springs[0].stiffness *= 1.01;
    assert_ne!(other.fingerprint(), job.fingerprint());
    let f = write("f", &other, 3..7);
    assert!(msg(merge(vec![read(&a), read(&f)])).contains("another study"));
    // An edited row is caught by the checksum.
    let text = std::fs::read_to_string(&b).unwrap();
    let edited = text.replacen("\"spectral_radius\":0.", "\"spectral_radius\":1.", 1);
    assert_ne!(text, edited);
    std::fs::write(&b, edited).unwrap();
    assert!(
        Block::read(&b)
            .unwrap_err()
            .to_string()
            .contains("checksum")
    );
}

#[test]
fn a_resumed_map_reuses_its_good_chunks_and_recomputes_the_rest() {
    let job = job();
    let one = map_rows(&job, 0..job.values.len()).unwrap();
    let dir = tmp("resume");
    let (rows, st) = rows_resumable(&job, 0..job.values.len(), Some(&dir)).unwrap();
    assert_eq!(rows, one);
    assert_eq!((st.reused_chunks, st.computed_chunks), (0, 7));
    let mut chunks: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .flatten()
        .map(|e| e.path())
        .collect();
    chunks.sort();
    std::fs::remove_file(&chunks[1]).unwrap();
    let bytes = std::fs::read(&chunks[4]).unwrap();
    std::fs::write(&chunks[4], &bytes[..bytes.len() / 2]).unwrap();
    let (rows, st) = rows_resumable(&job, 0..job.values.len(), Some(&dir)).unwrap();
    assert_eq!(rows, one);
    assert_eq!((st.reused_chunks, st.computed_chunks), (5, 2));
    // Chunks of another study are not reused.
    let mut other = job.clone();
    other.options.tolerance = 1e-9;
    let (_, st) = rows_resumable(&other, 0..other.values.len(), Some(&dir)).unwrap();
    assert_eq!(st.reused_chunks, 0);
}

#[test]
fn the_map_study_is_the_assembled_job() {
    let job = job();
    let c = case("dual_pinion.toml")
        .with_overrides(&Overrides {
            kappa: Some(0.3),
            ..Default::default()
        })
        .unwrap();
    let m = map_study(
        &c,
        &job.rpm,
        job.parameter.clone(),
        &job.values,
        &job.options,
    )
    .unwrap();
    assert_eq!(m, assemble(&job, map_rows(&job, 0..7).unwrap()));
    // Mirror rows: on the symmetric drive row 1 − γ is copied from row γ. Against a direct
    // computation of every row (the same job as a [train]-form study, where no mirror is
    // assumed): ρ(γ) = ρ(1 − γ) to 1e-11 relative (a similarity and a shift of the period's
    // start; both sides are 1e-10 evaluations), the source rows bit for bit.
    let mut direct = job.clone();
    direct.form = strutt_study::CaseForm::Train;
    let d = assemble(&direct, map_rows(&direct, 0..7).unwrap());
    assert_eq!(m.spectral_radius[..4], d.spectral_radius[..4]);
    let mut mirrored = 0;
    for i in 4..7 {
        for (a, b) in m.spectral_radius[i].iter().zip(&d.spectral_radius[i]) {
            assert!((a / b - 1.0).abs() < 1e-11, "{a} {b}");
            mirrored += usize::from(a != b);
        }
    }
    assert!(
        mirrored > 0,
        "rows 4..7 come from their mirrors, not recomputed"
    );
    assert_eq!(m.boundaries.len(), d.boundaries.len());
    // Boundaries enter the 128 Hz bull-gear mode's primary tongue (mode 0, order 1).
    for b in &m.boundaries {
        let t = b.tongue.as_ref().expect("labelled");
        assert_eq!(t.modes, vec![0], "{b:?}");
        assert_eq!(t.order, 1);
    }
}

#[test]
fn overrides_are_checked_and_named() {
    let rect = case("robot_joint.toml");
    let e = rect
        .clone()
        .with_overrides(&Overrides {
            kappa: Some(0.2),
            ..Default::default()
        })
        .unwrap_err()
        .to_string();
    assert!(e.contains("--kappa") && e.contains("--variation"), "{e}");
    let e = case("dual_pinion.toml")
        .with_overrides(&Overrides {
            kappa: Some(1.5),
            ..Default::default()
        })
        .unwrap_err()
        .to_string();
    assert!(e.contains("--kappa") && e.contains("[0, 1]"), "{e}");
    let e = case("azimuth_4pinion.toml")
        .with_overrides(&Overrides {
            mesh_phase: Some(0.25),
            ..Default::default()
        })
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("--mesh"),
        "four meshes: which one must be named: {e}"
    );
    let d = case("dual_pinion.toml")
        .with_overrides(&Overrides {
            mesh_phase: Some(0.25),
            ..Default::default()
        })
        .unwrap();
    assert_eq!(d.train.meshes[1].phase, 0.25, "mesh B of a two-mesh drive");
    // --omega: Ω of mesh A ↔ input rpm through ω_ref (round trip to 1e-15).
    let r = d
        .rpm_of_omega(d.train.scales().omega_from_rpm(641.0), "--omega")
        .unwrap();
    assert!((r / 641.0 - 1.0).abs() < 1e-15, "{r}");
}
