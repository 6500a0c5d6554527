//! The network's forward pass (issue 16's goal: 20,000 masks a second on 2
//! cores): the default `lcm-resnet` on 32 x 32 masks, batches of 1024
//! layers of random masks and scalars, through `Model::predict` (the
//! normalisation and the conversion from u8 included).
//!
//!     RAYON_NUM_THREADS=2 cargo bench --bench learn
use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use morphwatt::learn::layers::{Frame, SCALAR_COUNT};
use morphwatt::learn::model::{Batch, Meta, Model, Shape};
use std::time::Duration;

fn forward(c: &mut Criterion) {
    let frame = Frame {
        resolution: 32,
        side_mm: 235.0,
    };
    let model = Model::new(Meta::untrained(frame, Shape::default()), 1).unwrap();
    let n = 1024;
    let mut state = 0x2545_F491_4F6C_DD1Du64;
    let mut next = || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        state
    };
    let masks: Vec<u8> = (0..n * 1024).map(|_| (next() & 0xff) as u8).collect();
    let scalars: Vec<f32> = (0..n * SCALAR_COUNT)
        .map(|_| (next() >> 40) as f32 / (1u64 << 24) as f32)
        .collect();
    let mut g = c.benchmark_group("learn");
    g.throughput(Throughput::Elements(n as u64));
    g.measurement_time(Duration::from_secs(8));
    g.bench_function("forward_1024_masks_32x32", |b| {
        b.iter(|| {
            model
                .predict(&Batch {
                    resolution: 32,
                    masks: &masks,
                    scalars: &scalars,
                })
                .unwrap()
        })
    });
    g.finish();
}

criterion_group!(benches, forward);
criterion_main!(benches);
