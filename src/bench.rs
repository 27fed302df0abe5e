//! `keelsim bench`: measured speed of the contact kernel and of whole steps on packed
//! rubbles. Medians over repeats, all measured in one process so ratios are comparable.

use crate::contact::{block_pair, BodyView, ContactLaw, FaceSet, PairScratch};
use crate::dynamics::{Numerics, Physics};
use crate::geometry::BlockShape;
use crate::scene::Boundary;
use crate::world::{BlockInit, World};
use nalgebra::{Matrix3, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use std::time::{Duration, Instant};

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// A packed rubble of `n` boxes of 1.101 × 0.2 × 1.101 m in layers under a sheet inside a
/// square pool: each block overlaps its six lattice neighbours by about 1 mm and is tilted
/// by up to 0.1° at random, so every block has several active, slightly skewed contacts.
pub fn packed_rubble(n: usize, seed: u64, numerics: Numerics) -> World {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let per_layer_side = ((n as f64 / 8.0).sqrt().ceil() as usize).max(2);
    let layers = n.div_ceil(per_layer_side * per_layer_side);
    let cell = 1.1;
    let pool = per_layer_side as f64 * cell + 0.4;
    let mut shapes = Vec::new();
    let mut inits = Vec::new();
    'outer: for iy in 0..layers {
        for iz in 0..per_layer_side {
            for ix in 0..per_layer_side {
                if inits.len() == n {
                    break 'outer;
                }
                let shape = BlockShape::cuboid([cell + 0.001, 0.2, cell + 0.001], 920.0).unwrap();
                let tilt = 0.1f64.to_radians();
                let q = UnitQuaternion::from_euler_angles(
                    rng.random_range(-tilt..tilt),
                    rng.random_range(-tilt..tilt),
                    rng.random_range(-tilt..tilt),
                );
                let pos = Vector3::new(
                    (ix as f64 + 0.5) * cell - pool / 2.0 + 0.2,
                    -0.0995 - iy as f64 * 0.199,
                    (iz as f64 + 0.5) * cell - pool / 2.0 + 0.2,
                );
                inits.push(BlockInit {
                    shape: shapes.len() as u32,
                    position: pos,
                    orientation: q,
                    velocity: Vector3::zeros(),
                    angular_velocity: Vector3::zeros(),
                });
                shapes.push(shape);
            }
        }
    }
    let mut boundaries = Boundary::pool_walls(pool);
    boundaries.push(Boundary::sheet(0.0, 0.0, numerics.polygon_sides));
    World::new(shapes, &inits, boundaries, Physics::default(), numerics).expect("bench rubble is valid")
}

/// Kernel throughput: block-pair evaluations per second for (a) two boxes pressed face to
/// face with a small random tilt (touching) and (b) two boxes whose bounding spheres are
/// close but whose boxes do not overlap after transformation (culled early).
pub fn kernel_throughput(samples: usize) -> (f64, f64) {
    let law = ContactLaw {
        penalty: 1e7,
        damping: 6e4,
        friction: 0.3,
        slip_epsilon: 1e-3,
    };
    let sh = BlockShape::cuboid([1.1, 0.2, 1.1], 920.0).unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
    let mut scratch = PairScratch::default();
    let mut run = |gap: f64| -> f64 {
        let views: Vec<(Matrix3<f64>, Vector3<f64>)> = (0..64)
            .map(|_| {
                let t = 2f64.to_radians();
                let q = UnitQuaternion::from_euler_angles(
                    rng.random_range(-t..t),
                    rng.random_range(-t..t),
                    rng.random_range(-t..t),
                );
                (
                    q.to_rotation_matrix().into_inner(),
                    Vector3::new(rng.random_range(-0.3..0.3), 0.2 + gap, rng.random_range(-0.3..0.3)),
                )
            })
            .collect();
        let a = BodyView {
            shape: &sh,
            position: Vector3::zeros(),
            rotation: Matrix3::identity(),
            velocity: Vector3::zeros(),
            omega: Vector3::zeros(),
        };
        let mut rates = Vec::new();
        for _ in 0..7 {
            let t0 = Instant::now();
            let mut acc = 0.0;
            for i in 0..samples {
                let (r, p) = views[i % views.len()];
                let b = BodyView {
                    rotation: r,
                    position: p,
                    ..a
                };
                acc += block_pair(&law, &a, &b, FaceSet::Boundary, &mut scratch).force.y;
            }
            std::hint::black_box(acc);
            rates.push(samples as f64 / t0.elapsed().as_secs_f64());
        }
        median(&mut rates)
    };
    (run(-0.004), run(0.2))
}

/// Step timing of a packed rubble.
#[derive(Clone, Debug)]
pub struct StepBench {
    pub blocks: usize,
    pub tetrahedra: usize,
    pub candidate_pairs: usize,
    pub active_element_pairs: u64,
    /// Median wall time of one step (s).
    pub median_step: f64,
    /// Fractions of the time in integration, geometry, broad phase, block contacts, boundary contacts.
    pub fractions: [f64; 5],
}

/// Times `steps` steps (after `warmup`) of a packed rubble of `n` blocks, `repeats` times.
pub fn step_timing(n: usize, warmup: u64, steps: u64, repeats: usize) -> StepBench {
    let mut w = packed_rubble(
        n,
        11,
        Numerics {
            dt: 1e-4,
            ..Numerics::default()
        },
    );
    for _ in 0..warmup {
        w.step().expect("bench rubble stays stable");
    }
    let mut per_step = Vec::new();
    let before = w.timings;
    for _ in 0..repeats {
        let t0 = Instant::now();
        for _ in 0..steps {
            w.step().expect("bench rubble stays stable");
        }
        per_step.push(t0.elapsed().as_secs_f64() / steps as f64);
    }
    let d = |a: Duration, b: Duration| (a - b).as_secs_f64();
    let t = &w.timings;
    let parts = [
        d(t.integration, before.integration),
        d(t.geometry, before.geometry),
        d(t.broad_phase, before.broad_phase),
        d(t.block_contacts, before.block_contacts),
        d(t.boundary_contacts, before.boundary_contacts),
    ];
    let total: f64 = parts.iter().sum();
    StepBench {
        blocks: w.bodies.len(),
        tetrahedra: w.bodies.shape.iter().map(|&s| w.shapes[s as usize].tets.len()).sum(),
        candidate_pairs: w.stats.candidate_pairs,
        active_element_pairs: w.stats.active_element_pairs,
        median_step: median(&mut per_step),
        fractions: parts.map(|p| p / total),
    }
}
