//! The learn family in-process: a data set's labels are the physics
//! model's estimate of the pose it kept, the network can learn (it fits a
//! tiny set), one seed trains the same weights, a saved model predicts the
//! same, and bad model files and inputs are refused by what is wrong.

use morphwatt::demo::bundled;
use morphwatt::energy::material;
use morphwatt::energy::model::{self, PrintSettings};
use morphwatt::energy::printer;
use morphwatt::learn::dataset::{self, Job, Source};
use morphwatt::learn::family::{FamilySpec, Ranges};
use morphwatt::learn::layers::{Frame, SCALAR_COUNT};
use morphwatt::learn::model::{Batch, Model, Shape};
use morphwatt::learn::store::Dataset;
use morphwatt::learn::train::{self, TrainSettings};
use morphwatt::{LoadOptions, Mesh};
use std::path::{Path, PathBuf};

/// A fresh scratch directory under the target dir.
fn scratch(name: &str) -> PathBuf {
    let d = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(format!("learn-{name}"));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The bundled hand at 1/6.7 of its size (a 32 mm hand, about 100 layers
/// a pose): `poses` samples by `seed` written to `dir/name`.
fn small_set(
    dir: &Path,
    name: &str,
    poses: usize,
    seed: u64,
    keep: bool,
) -> (Dataset, PrintSettings) {
    let (mesh, rig) = bundled::hand().unwrap();
    let s = 150.0;
    let mesh = mesh.scaled(s).unwrap();
    let rig = rig.scaled(s);
    let mat = material::resolve("tpu").unwrap();
    let prn = printer::resolve("mk3s").unwrap();
    let base = PrintSettings::for_material(&mat);
    let job = Job {
        family: FamilySpec::new(poses, seed),
        ranges: Ranges::around(&base),
        frame: Frame::for_rest(&mesh).unwrap(),
        shard: None,
        keep_meshes: keep,
    };
    let src = Source {
        mesh: &mesh,
        rig: &rig,
        mesh_name: "hand",
        scale: s,
        material: &mat,
        printer: &prn,
        base: &base,
    };
    let out = dir.join(name);
    dataset::build(&src, &job, &out, &|_, _| {}).unwrap();
    (Dataset::open(&out).unwrap(), base)
}

#[test]
fn the_labels_are_the_physics_estimate_of_the_kept_pose() {
    let dir = scratch("labels");
    let (d, base) = small_set(&dir, "set", 3, 5, true);
    let mat = material::resolve("tpu").unwrap();
    let prn = printer::resolve("mk3s").unwrap();
    for (k, rec) in d.manifest.samples.iter().enumerate() {
        let stl = d.dir.join(&rec.files.mesh.as_ref().unwrap().name);
        // As `morphwatt energy` reads it: welded, in mm.
        let m = Mesh::load(&stl, LoadOptions { weld: true }).unwrap();
        let settings = rec.sample.settings.apply(&base);
        let e = model::estimate(&m, &mat, &prn, &settings).unwrap();
        let a = d.sample(k).unwrap();
        assert_eq!(a.layers, e.layers.len());
        for (l, row) in e.layers.iter().zip(a.labels.chunks(2)) {
            assert_eq!(row[0], l.energy.total_j(), "sample {k} at z = {}", l.z);
            assert_eq!(row[1], l.time_s);
        }
        assert_eq!(rec.total_j, e.energy.total_j());
        // The heat-up is the whole less the layers, and the printer model's.
        let (hs, hj) = model::heat_up(&mat, &prn, &settings).unwrap();
        assert!(
            (rec.heat_up_j - hj).abs() <= 1e-9 * hj,
            "{} {hj}",
            rec.heat_up_j
        );
        assert_eq!(hs, e.heat_up_s);
    }
}

#[test]
fn the_network_fits_a_tiny_set_and_one_seed_trains_the_same_weights() {
    let dir = scratch("fit");
    let (d, _) = small_set(&dir, "set", 2, 9, false);
    let settings = TrainSettings {
        epochs: 150,
        validation: 0.0,
        patience: 1000,
        batch: 32,
        learning_rate: 3e-3,
        ..TrainSettings::default()
    };
    let (_, report) =
        train::train(std::slice::from_ref(&d), &settings, &mut |_, _, _, _| {}).unwrap();
    let first = report.train_mse[0];
    let last = *report.train_mse.last().unwrap();
    // The labels are standardised: 1 is the variance; near zero is learnt.
    assert!(last < 0.01 && last < first / 20.0, "{first} -> {last}");

    let short = TrainSettings {
        epochs: 3,
        validation: 0.0,
        ..TrainSettings::default()
    };
    let (a, _) = train::train(std::slice::from_ref(&d), &short, &mut |_, _, _, _| {}).unwrap();
    let (b, _) = train::train(std::slice::from_ref(&d), &short, &mut |_, _, _, _| {}).unwrap();
    assert_eq!(a.to_bytes().unwrap(), b.to_bytes().unwrap());
    let other = TrainSettings { seed: 2, ..short };
    let (c, _) = train::train(std::slice::from_ref(&d), &other, &mut |_, _, _, _| {}).unwrap();
    assert_ne!(a.to_bytes().unwrap(), c.to_bytes().unwrap());

    // Saved and loaded, the same predictions, bit for bit.
    let path = dir.join("m.safetensors");
    a.save(&path).unwrap();
    let back = Model::load(&path).unwrap();
    let x = d.sample(0).unwrap();
    let batch = Batch {
        resolution: d.manifest.frame.resolution,
        masks: &x.masks,
        scalars: &x.scalars,
    };
    assert_eq!(a.predict(&batch).unwrap(), back.predict(&batch).unwrap());
    assert_eq!(back.meta, a.meta);
}

#[test]
fn bad_models_and_inputs_are_refused_by_what_is_wrong() {
    let dir = scratch("bad");
    let (d, _) = small_set(&dir, "set", 2, 3, false);
    let s = TrainSettings {
        epochs: 1,
        validation: 0.0,
        shape: Shape {
            c1: 4,
            c2: 4,
            hidden: 8,
        },
        ..TrainSettings::default()
    };
    let (m, _) = train::train(std::slice::from_ref(&d), &s, &mut |_, _, _, _| {}).unwrap();
    let bytes = m.to_bytes().unwrap();
    let err = |b: &[u8]| {
        Model::from_bytes(b, "m.safetensors")
            .err()
            .unwrap()
            .to_string()
    };
    // Missing, truncated, not a model.
    let e = Model::load(&dir.join("none.safetensors"))
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("none.safetensors"), "{e}");
    let e = err(&bytes[..bytes.len() - 7]);
    assert!(e.contains("m.safetensors: "), "{e}");
    let e = err(b"not a model");
    assert!(e.contains("not a safetensors"), "{e}");
    // Another architecture version, written with its metadata edited.
    let edit = |from: &str, to: &str| -> Vec<u8> {
        let n = u64::from_le_bytes(bytes[..8].try_into().unwrap()) as usize;
        let header = std::str::from_utf8(&bytes[8..8 + n])
            .unwrap()
            .replace(from, to);
        assert_ne!(header.len(), 0);
        let mut out = (header.len() as u64).to_le_bytes().to_vec();
        out.extend(header.as_bytes());
        out.extend(&bytes[8 + n..]);
        out
    };
    let e = err(&edit(
        r#"\"architecture_version\":1"#,
        r#"\"architecture_version\":7"#,
    ));
    assert!(e.contains("version 7"), "{e}");
    let e = err(&edit(r#"\"resolution\":32"#, r#"\"resolution\":30"#));
    assert!(e.contains("resolution 30"), "{e}");
    // Masks of another resolution, wrong lengths, NaN scalars.
    let x = d.sample(0).unwrap();
    let e = m
        .predict(&Batch {
            resolution: 64,
            masks: &x.masks,
            scalars: &x.scalars,
        })
        .unwrap_err()
        .to_string();
    assert!(e.contains("64 x 64") && e.contains("32 x 32"), "{e}");
    let e = m
        .predict(&Batch {
            resolution: 32,
            masks: &x.masks[1..],
            scalars: &x.scalars,
        })
        .unwrap_err()
        .to_string();
    assert!(e.contains("whole layers"), "{e}");
    let mut nan = x.scalars.clone();
    nan[SCALAR_COUNT + 4] = f32::NAN;
    let e = m
        .predict(&Batch {
            resolution: 32,
            masks: &x.masks,
            scalars: &nan,
        })
        .unwrap_err()
        .to_string();
    assert!(e.contains("area_mm2") && e.contains("layer 1"), "{e}");
    // A corrupted array is named when training reads it.
    let f = d.dir.join(&d.manifest.samples[1].files.scalars.name);
    let mut b = std::fs::read(&f).unwrap();
    let last = b.len() - 1;
    b[last] ^= 1;
    std::fs::write(&f, b).unwrap();
    let e = train::train(&[d], &s, &mut |_, _, _, _| {})
        .err()
        .unwrap()
        .to_string();
    assert!(
        e.contains("sample-000001.scalars.npy") && e.contains("corrupted"),
        "{e}"
    );
}
