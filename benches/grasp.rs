//! Posing and the grasp space in-process: the SMPL hand (tests/data)
//! midpoint-subdivided twice (127,858 vertices), bound to its rig and factorised once, then posed
//! into each preset (one ARAP solve, 10 iterations at most, warm-started), and
//! the flexible grasping space of the WebXR and SMPL hands (bind, rest MVEEs,
//! sweep of every preset, hull).
//!
//!     cargo bench --bench grasp
use criterion::{criterion_group, criterion_main, Criterion};
use morphwatt::grasp::pose::{PoseSettings, Poser};
use morphwatt::grasp::rig::Rig;
use morphwatt::grasp::space::{GraspSpace, SpaceSettings};
use morphwatt::mesh::{generate, LoadOptions, Mesh};
use std::path::Path;
use std::time::Duration;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

fn load(rel: &str) -> Mesh {
    Mesh::load(root().join(rel), LoadOptions { weld: true }).unwrap_or_else(|e| panic!("{e}"))
}

fn rig(name: &str) -> Rig {
    Rig::load(&root().join("data/rigs").join(name)).unwrap()
}

fn bench(c: &mut Criterion) {
    let smpl = load("tests/data/hand_smpl_closed.obj");
    let big = generate::subdivide(&generate::subdivide(&smpl));
    let r = rig("hand_smpl.rig.json");
    let mut g = c.benchmark_group("pose");
    g.sample_size(10).measurement_time(Duration::from_secs(20));
    g.bench_function("bind_and_factorise_smpl_128k", |b| {
        b.iter(|| Poser::new(&big, r.clone(), &PoseSettings::default()).unwrap())
    });
    let mut poser = Poser::new(&big, r.clone(), &PoseSettings::default()).unwrap();
    for preset in ["power", "claw", "tripod"] {
        let q = r.preset(preset).unwrap();
        g.bench_function(format!("{preset}_smpl_128k"), |b| {
            b.iter(|| poser.pose(&q).unwrap())
        });
    }
    g.finish();

    let mut g = c.benchmark_group("grasp_space");
    g.sample_size(10).measurement_time(Duration::from_secs(10));
    let xr = load("tests/data/hand_webxr_right.obj");
    let xr_rig = rig("hand_webxr_right.rig.json");
    g.bench_function("webxr_all_presets", |b| {
        b.iter(|| GraspSpace::of_rig(&xr, &xr_rig, None, 4, &SpaceSettings::default()).unwrap())
    });
    g.bench_function("smpl_all_presets", |b| {
        b.iter(|| GraspSpace::of_rig(&smpl, &r, None, 4, &SpaceSettings::default()).unwrap())
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
