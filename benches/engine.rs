//! Criterion benchmarks of the contact kernel on the configurations of
//! `keelsim::bench::kernel_cases` (`cargo bench`). `keelsim bench` reports the same cases
//! plus whole steps of packed rubbles.

use criterion::{criterion_group, criterion_main, Criterion};
use keelsim::contact::{block_pair, BodyView, ContactLaw, FaceSet, PairScratch};
use nalgebra::{Matrix3, Vector3};

fn kernel(c: &mut Criterion) {
    let law = ContactLaw {
        penalty: 1e7,
        damping: 6e4,
        friction: 0.3,
        slip_epsilon: 1e-3,
    };
    let (shape, cases) = keelsim::bench::kernel_cases();
    let a = BodyView {
        shape: &shape,
        position: Vector3::zeros(),
        rotation: Matrix3::identity(),
        velocity: Vector3::zeros(),
        omega: Vector3::zeros(),
    };
    let mut scratch = PairScratch::default();
    let mut group = c.benchmark_group("block_pair");
    for (name, poses) in &cases {
        let mut i = 0;
        group.bench_function(*name, |bench| {
            bench.iter(|| {
                let (r, p) = poses[i % poses.len()];
                i += 1;
                block_pair(
                    &law,
                    &a,
                    &BodyView {
                        rotation: r,
                        position: p,
                        ..a
                    },
                    FaceSet::Boundary,
                    &mut scratch,
                )
                .force
            })
        });
    }
    group.finish();
}

criterion_group!(benches, kernel);
criterion_main!(benches);
