//! The contact cache: a block pair evaluated from the faces its last search found within the
//! skin gives bitwise the wrench of the full search, on the contacts of a committed
//! full-scale rubble moved about within and beyond the skin.

use keelsim::checkpoint::SavedState;
use keelsim::contact::{block_pair, block_pair_cached, BodyView, FaceSet, PairCache, PairScratch, PairWrench};
use keelsim::world::DEFAULT_CONTACT_SKIN;
use nalgebra::{Matrix3, Rotation3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn same(full: &PairWrench, cached: &PairWrench) -> bool {
    full.force == cached.force
        && full.torque_a == cached.torque_a
        && full.torque_b == cached.torque_b
        && full.active_element_pairs == cached.active_element_pairs
}

/// A random walk of B's pose relative to A: steps of up to `step_m` per axis and rotations
/// of up to `spin_rad`, so that the cache is reused for some steps and searched again after.
fn walk(rng: &mut ChaCha8Rng, b: &mut BodyView, step_m: f64, spin_rad: f64) {
    let mut r = || rng.random_range(-1.0..1.0);
    b.position += Vector3::new(r(), r(), r()) * step_m;
    let spin: Matrix3<f64> = Rotation3::from_scaled_axis(Vector3::new(r(), r(), r()) * spin_rad).into_inner();
    b.rotation = spin * b.rotation;
}

#[test]
fn the_cached_kernel_equals_the_full_search_bitwise_on_a_full_scale_rubble() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("validation/runs/depth_2p5m/generate/rubble.json");
    let world = SavedState::load(&path).unwrap().restore().unwrap();
    let law = keelsim::contact::ContactLaw {
        friction: 0.3,
        ..world.contact_law()
    };
    let mut rng = ChaCha8Rng::seed_from_u64(17);
    let mut scratch = PairScratch::default();
    let (mut touching, mut evaluations, mut searches) = (0u64, 0u64, 0u64);
    for &(i, j) in world.neighbour_pairs() {
        let a = world.body_view(i as usize);
        let mut b = world.body_view(j as usize);
        // Velocities of the settling rubble are tiny: give the pair a relative motion so that
        // the damping and friction terms of the law are exercised too.
        b.velocity += Vector3::new(0.01, -0.02, 0.005);
        let mut cache = PairCache::default();
        for _ in 0..8 {
            let full = block_pair(&law, &a, &b, FaceSet::Boundary, &mut scratch);
            let cached = block_pair_cached(&law, &a, &b, &mut cache, DEFAULT_CONTACT_SKIN, &mut scratch);
            searches += cached.searched as u64;
            assert!(
                same(&full, &cached),
                "pair ({i}, {j}): cached {cached:?} against full {full:?}"
            );
            evaluations += 1;
            touching += (full.active_element_pairs > 0) as u64;
            walk(&mut rng, &mut b, 8e-4, 8e-4);
        }
    }
    // Enough touching pairs to stand for the rubble (the issue asks for ≥ 10 000), and both
    // paths of the cache taken: each pair's first evaluation is a search, and steps of up to
    // 0.8 mm per axis leave a 2 mm skin every two to four steps, so at least a quarter of the
    // evaluations must reuse the cache.
    assert!(touching >= 10_000, "{touching} touching evaluations");
    let reused = evaluations - searches;
    assert!(
        searches > world.neighbour_pairs().len() as u64 && reused > evaluations / 4,
        "{searches} searches, {reused} reuses of {evaluations} evaluations"
    );
}

#[test]
fn the_cached_kernel_equals_the_full_search_for_any_skin_and_deep_overlaps() {
    // Two boxes pushed into each other far beyond any skin, tilted and turned: the cache is
    // searched again and again as the overlap deepens, and a skin larger than the blocks
    // (every face a candidate) and one of 1 µm (a search at nearly every step) agree too.
    let sa = keelsim::geometry::BlockShape::cuboid([1.1, 0.2, 0.9], 920.0).unwrap();
    let sb = keelsim::geometry::BlockShape::cuboid([0.6, 0.3, 1.3], 920.0).unwrap();
    let law = keelsim::contact::ContactLaw {
        penalty: 1e7,
        damping: 6e4,
        friction: 0.3,
        slip_epsilon: 1e-3,
    };
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let mut scratch = PairScratch::default();
    let mut touching = 0;
    for skin in [1e-6, 2e-3, 5.0] {
        for _ in 0..40 {
            let a = BodyView {
                shape: &sa,
                position: Vector3::zeros(),
                rotation: Rotation3::from_scaled_axis(Vector3::new(0.01, 0.3, -0.02)).into_inner(),
                velocity: Vector3::new(0.0, 0.01, 0.0),
                omega: Vector3::new(0.0, 0.0, 0.1),
            };
            let mut b = BodyView {
                shape: &sb,
                position: Vector3::new(rng.random_range(-0.4..0.4), 0.27, rng.random_range(-0.4..0.4)),
                rotation: Rotation3::from_scaled_axis(Vector3::new(
                    rng.random_range(-0.3..0.3),
                    rng.random_range(-3.0..3.0),
                    rng.random_range(-0.3..0.3),
                ))
                .into_inner(),
                velocity: Vector3::new(0.02, -0.05, 0.0),
                omega: Vector3::zeros(),
            };
            let mut cache = PairCache::default();
            for _ in 0..30 {
                let full = block_pair(&law, &a, &b, FaceSet::Boundary, &mut scratch);
                let cached = block_pair_cached(&law, &a, &b, &mut cache, skin, &mut scratch);
                assert!(
                    same(&full, &cached),
                    "skin {skin}: cached {cached:?} against full {full:?}"
                );
                touching += (full.active_element_pairs > 0) as usize;
                b.position.y -= 2e-3;
                walk(&mut rng, &mut b, 1e-3, 2e-3);
            }
        }
    }
    assert!(touching > 2000, "{touching} touching evaluations");
}
