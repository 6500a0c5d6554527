//! The morph engine in-process, on the koala (50k vertices) with the peerbench
//! constraint set: build + factorise and one re-solve of the uniform Laplacian;
//! build + factorise, a 1-iteration solve (one global and one local step) and
//! a 10-iteration solve of ARAP. The koala is read from ../shared/data/meshes
//! when it is there (the figures in BENCHMARKS.md); on a clone without it, the
//! SMPL hand of tests/data midpoint-subdivided once (31,966 vertices) stands
//! in. Set MORPHWATT_BENCH_MORPH_MESH to use another mesh file.
//!
//!     cargo bench --bench morph
use criterion::{criterion_group, criterion_main, Criterion};
use morphwatt::mesh::{generate, LoadOptions, Mesh};
use morphwatt::morph::{Handles, MorphSettings, Morpher, WeightScheme};
use std::path::Path;
use std::time::Duration;

fn load(path: &Path) -> Mesh {
    Mesh::load(path, LoadOptions { weld: false })
        .unwrap_or_else(|e| panic!("{e} (set MORPHWATT_BENCH_MORPH_MESH)"))
}

fn mesh() -> Mesh {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let koala = root.join("../shared/data/meshes/koala_100k.obj");
    let (what, m) = if let Ok(p) = std::env::var("MORPHWATT_BENCH_MORPH_MESH") {
        (p.clone(), load(Path::new(&p)))
    } else if koala.is_file() {
        (koala.display().to_string(), load(&koala))
    } else {
        let hand = root.join("tests/data/hand_smpl_closed.obj");
        let m = generate::subdivide(&load(&hand));
        (format!("{} subdivided once", hand.display()), m)
    };
    eprintln!("morph bench input: {what} ({} vertices)", m.vertex_count());
    m
}

/// peerbench's deform_cgal constraints: the lowest 10% by z fixed, the top 10%
/// rotated 30 degrees about y through its centroid and moved 10% of the height.
fn handles(m: &Mesh) -> (Handles, Vec<[f64; 3]>) {
    let p = m.positions();
    let mut zs: Vec<f64> = p.iter().map(|q| q[2]).collect();
    zs.sort_by(f64::total_cmp);
    let n = zs.len();
    let (p10, p90, h) = (zs[n / 10], zs[n * 9 / 10], zs[n - 1] - zs[0]);
    let fixed: Vec<u32> = (0..n as u32).filter(|&i| p[i as usize][2] < p10).collect();
    let moved: Vec<u32> = (0..n as u32).filter(|&i| p[i as usize][2] > p90).collect();
    let mut c = [0.0; 3];
    for &i in &moved {
        for k in 0..3 {
            c[k] += p[i as usize][k] / moved.len() as f64;
        }
    }
    let (ca, sa) = (30f64.to_radians().cos(), 30f64.to_radians().sin());
    let targets = moved
        .iter()
        .map(|&i| {
            let q = p[i as usize];
            let (dx, dz) = (q[0] - c[0], q[2] - c[2]);
            [
                c[0] + ca * dx + sa * dz + 0.1 * h,
                q[1],
                c[2] - sa * dx + ca * dz,
            ]
        })
        .collect();
    (
        Handles {
            fixed,
            moved,
            roi: None,
        },
        targets,
    )
}

fn bench(c: &mut Criterion) {
    let m = mesh();
    let (h, t) = handles(&m);
    let mut g = c.benchmark_group("morph");
    g.sample_size(10).measurement_time(Duration::from_secs(10));
    let lap = MorphSettings::laplacian(WeightScheme::Uniform);
    g.bench_function("laplacian_build_factorise", |b| {
        b.iter(|| Morpher::new(&m, &h, &lap).unwrap())
    });
    let mut ml = Morpher::new(&m, &h, &lap).unwrap();
    g.bench_function("laplacian_resolve", |b| b.iter(|| ml.solve(&t).unwrap()));
    let arap = MorphSettings::arap(10);
    g.bench_function("arap_build_factorise", |b| {
        b.iter(|| Morpher::new(&m, &h, &arap).unwrap())
    });
    let mut m1 = Morpher::new(&m, &h, &MorphSettings::arap(1)).unwrap();
    g.bench_function("arap_1_iteration", |b| b.iter(|| m1.solve(&t).unwrap()));
    let mut m10 = Morpher::new(&m, &h, &arap).unwrap();
    g.bench_function("arap_10_iterations", |b| b.iter(|| m10.solve(&t).unwrap()));
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
