//! The contact kernel against the reference evaluation (`keelsim::contact::reference`, the
//! kernel that ran the whole study): the same integrals evaluated in another order, so they
//! may differ only by rounding. The bound is the kernel's own rounding: a rigid shift of both
//! blocks of a pair (which changes no physics) moves the reference's own wrench by up to
//! 6.4e-10 relative on the force and 4.9e-9 on a torque on the pairs of the depth_2p5m
//! rubble, so a new evaluation is held to 1e-9 on the force and 1e-8 on the torques, relative
//! to the pair's force |F| and torque scale |F| r (r the larger bounding radius).

mod common;
use common::saved_world;
use keelsim::contact::reference::{Reference, ReferenceScratch};
use keelsim::contact::{block_pair, block_pair_with, FaceSet, PairScratch, PairWrench};
use nalgebra::Vector3;

/// The largest relative differences (force, torques) of the kernel against the reference
/// over every candidate pair of the saved state at `path`, and the number of touching pairs.
fn compare_state(path: &str) -> (f64, f64, usize) {
    let w = saved_world(path);
    let law = w.contact_law();
    let (mut scratch, mut reference) = (PairScratch::default(), ReferenceScratch::default());
    let (mut worst_f, mut worst_t, mut touching) = (0.0f64, 0.0f64, 0);
    for &(i, j) in w.neighbour_pairs() {
        let (a, b) = (w.body_view(i as usize), w.body_view(j as usize));
        let new = block_pair(&law, &a, &b, FaceSet::Boundary, &mut scratch);
        let old: PairWrench =
            block_pair_with::<Reference>(&law, &a, &b, FaceSet::Boundary, &mut scratch, &mut reference);
        assert_eq!(
            new.tested_element_pairs, old.tested_element_pairs,
            "pair ({i}, {j}): both clip the same face–element pairs"
        );
        let f = old.force.norm();
        if f == 0.0 {
            assert_eq!(
                new.force,
                Vector3::zeros(),
                "pair ({i}, {j}): no force in the reference"
            );
            continue;
        }
        touching += 1;
        let arm = a.shape.bounding_radius.max(b.shape.bounding_radius);
        worst_f = worst_f.max((new.force - old.force).norm() / f);
        for (tn, to) in [(new.torque_a, old.torque_a), (new.torque_b, old.torque_b)] {
            worst_t = worst_t.max((tn - to).norm() / (f * arm));
        }
    }
    (worst_f, worst_t, touching)
}

#[test]
fn the_kernel_equals_the_reference_within_its_rounding_on_real_block_pairs() {
    let mut total = 0;
    for state in [
        "validation/runs/depth_2p5m/generate/rubble.json",
        "validation/runs/depth_2p1m/generate/rubble.json",
        "validation/runs/homogeneous_2p0m/generate/rubble.json",
    ] {
        let (f, t, n) = compare_state(state);
        eprintln!("{state}: {n} touching pairs, force {f:.2e}, torque {t:.2e}");
        assert!(f <= 1e-9, "{state}: force differs by {f:e} relative");
        assert!(t <= 1e-8, "{state}: torque differs by {t:e} relative");
        total += n;
    }
    assert!(total >= 10_000, "only {total} touching block pairs compared");
}
