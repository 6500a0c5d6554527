//! Load + weld + validate + measure, the Foundation issue's speed goal.
//! Set MORPHWATT_BENCH_MESH to a mesh file (e.g. the 1.6M-face koala STL that
//! `tests/bench` writes); without it, a generated 1.6M-face torus written to a
//! temporary binary STL is used.
use criterion::{criterion_group, criterion_main, Criterion};
use morphwatt::mesh::{generate, Format, LoadOptions, Mesh};
use std::time::Duration;

fn input() -> std::path::PathBuf {
    if let Ok(p) = std::env::var("MORPHWATT_BENCH_MESH") {
        return p.into();
    }
    let p = std::env::temp_dir().join("morphwatt_bench_torus_1600k.stl");
    if !p.exists() {
        generate::torus(60.0, 20.0, 1000, 800)
            .save(&p, Some(Format::Stl))
            .expect("write bench mesh");
    }
    p
}

fn bench(c: &mut Criterion) {
    let path = input();
    let mut g = c.benchmark_group("foundation");
    g.sample_size(10).measurement_time(Duration::from_secs(20));
    g.bench_function("load", |b| {
        b.iter(|| Mesh::load(&path, LoadOptions::default()).unwrap())
    });
    let m = Mesh::load(&path, LoadOptions::default()).unwrap();
    g.bench_function("validate", |b| {
        b.iter(|| morphwatt::mesh::validate::validate(m.positions(), m.faces()))
    });
    g.bench_function("measure_no_obb", |b| {
        b.iter(|| {
            (
                morphwatt::mesh::measure::area(m.positions(), m.faces()),
                morphwatt::mesh::measure::signed_volume(m.positions(), m.faces()),
            )
        })
    });
    g.bench_function("obb", |b| {
        b.iter(|| morphwatt::mesh::obb::obb(m.positions()))
    });
    g.bench_function("load_validate_measure", |b| {
        b.iter(|| {
            let m = Mesh::load(&path, LoadOptions::default()).unwrap();
            let v = m.validation().watertight;
            (v, m.measures())
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
