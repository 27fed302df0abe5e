//! The contact refresh (method §2.8) against the exact evaluation: the linearisation it
//! holds is the derivative of the exact potential force, a hold reproduces the exact wrench
//! where it was taken, its normal force is exact to second order in the motion, an elastic
//! bounce keeps its energy as the tolerance goes to zero, and a tolerance of 0 is the exact
//! evaluation bitwise.

mod common;
use common::{collision, saved_world, undamped};
use keelsim::contact::potential::ExactWithGradient;
use keelsim::contact::refresh::held_wrench;
use keelsim::contact::{block_pair, block_pair_cached_with, BodyView, ElementContact, FaceSet, PairCache, PairScratch};
use keelsim::dynamics::params::ContactRefresh;
use keelsim::dynamics::Numerics;
use keelsim::world::World;
use nalgebra::{Matrix3, Vector3};

const SKIN: f64 = 2e-3;

/// The view of block `j` at rest, moved by `shift`.
fn at_rest<'a>(w: &'a World, j: u32, shift: Vector3<f64>) -> BodyView<'a> {
    let v = w.body_view(j as usize);
    BodyView {
        position: v.position + shift,
        velocity: Vector3::zeros(),
        omega: Vector3::zeros(),
        ..v
    }
}

/// The element contacts of an exact evaluation of `a`–`b`.
fn contacts(w: &World, a: &BodyView, b: &BodyView) -> Vec<ElementContact> {
    let law = w.contact_law();
    let mut out = Vec::new();
    let (mut cache, mut scratch) = (PairCache::default(), PairScratch::default());
    block_pair_cached_with::<ExactWithGradient>(&law, a, b, &mut cache, SKIN, &mut scratch, &mut |e| out.push(e));
    out
}

/// ∂f_φ/∂u summed over a pair's element pairs matches the central difference of the exact
/// force of blocks at rest (whose wrench is the potential force alone). The force is only
/// piecewise smooth (a vertex crossing an element face is a kink, where a difference over
/// ±ε is off by the change of slope), so ε is small: 1e-8 m, whose rounding error
/// (|f| 1e-16/ε against a stiffness of |f| per overlap depth, 0.1–1 mm) is ≈ 1e-9 relative
/// and whose truncation error (ε/depth)² is smaller still. At ε = 1e-7 m 0.9 % of the pairs
/// of this rubble differ by more than 1e-4 and none does at 1e-8: the kinks, not the
/// stiffness.
#[test]
fn the_held_stiffness_is_the_derivative_of_the_exact_potential_force() {
    let w = saved_world("validation/runs/depth_2p1m/generate/rubble.json");
    let law = w.contact_law();
    let mut scratch = PairScratch::default();
    let eps = 1e-8;
    let mut pairs = 0;
    let mut worst = Vec::new();
    for &(i, j) in w.neighbour_pairs() {
        let (a, b) = (at_rest(&w, i, Vector3::zeros()), at_rest(&w, j, Vector3::zeros()));
        let list = contacts(&w, &a, &b);
        if list.is_empty() {
            continue;
        }
        let k: Matrix3<f64> = list.iter().map(|e| e.stiffness).sum();
        let mut fd = Matrix3::zeros();
        for axis in 0..3 {
            let e = Vector3::ith(axis, eps);
            let plus = block_pair(&law, &at_rest(&w, i, e), &b, FaceSet::Boundary, &mut scratch).force;
            let minus = block_pair(&law, &at_rest(&w, i, -e), &b, FaceSet::Boundary, &mut scratch).force;
            fd.set_column(axis, &((plus - minus) / (2.0 * eps)));
        }
        let rel = (k - fd).norm() / k.norm();
        pairs += 1;
        worst.push(rel);
    }
    worst.sort_by(f64::total_cmp);
    let median = worst[worst.len() / 2];
    let largest = worst[worst.len() - 1];
    assert!(pairs > 1000, "{pairs} touching pairs");
    assert!(median < 1e-7, "median relative difference {median:e}");
    assert!(largest < 1e-4, "largest relative difference {largest:e}");
}

/// Blocks `i` and `j` of `w` moving (so that damping and friction act).
fn moving<'a>(w: &'a World, i: u32, j: u32) -> (BodyView<'a>, BodyView<'a>) {
    let (a, b) = (w.body_view(i as usize), w.body_view(j as usize));
    (
        BodyView {
            velocity: Vector3::new(0.01, -0.02, 0.004),
            omega: Vector3::new(0.02, 0.0, -0.01),
            ..a
        },
        BodyView {
            velocity: Vector3::new(-0.003, 0.005, 0.0),
            omega: Vector3::new(0.0, 0.03, 0.0),
            ..b
        },
    )
}

/// Where it was taken, a hold gives the exact wrench (damping and friction included) within
/// the kernel's own rounding, the bound tests/contact_reference.rs holds evaluations to:
/// 1e-9 relative to |F| on the force and 1e-8 relative to |F| r on the torques. (The
/// rounding of the round trip through the pair's frames, ~1e-16 m, times the normal
/// stiffness of a contact only a few µm deep is ≈ 1e-10 of its force.)
#[test]
fn a_hold_gives_the_exact_wrench_where_it_was_taken() {
    let w = saved_world("validation/runs/depth_2p1m/generate/rubble.json");
    let law = w.contact_law();
    let mut scratch = PairScratch::default();
    let (mut pairs, mut worst_f, mut worst_t) = (0, 0.0f64, 0.0f64);
    for &(i, j) in w.neighbour_pairs() {
        let (a, b) = moving(&w, i, j);
        let list = contacts(&w, &a, &b);
        let exact = block_pair(&law, &a, &b, FaceSet::Boundary, &mut scratch);
        let held = held_wrench(&law, &a, &b, &list, &a, &b);
        assert_eq!(held.active_element_pairs, exact.active_element_pairs, "pair ({i}, {j})");
        let scale = exact.force.norm();
        if scale == 0.0 {
            continue;
        }
        pairs += 1;
        let arm = scale * a.shape.bounding_radius.max(b.shape.bounding_radius);
        worst_f = worst_f.max((held.force - exact.force).norm() / scale);
        for (h, e) in [(held.torque_a, exact.torque_a), (held.torque_b, exact.torque_b)] {
            worst_t = worst_t.max((h - e).norm() / arm);
        }
    }
    eprintln!("{pairs} pairs: force {worst_f:e}, torque {worst_t:e}");
    assert!(pairs > 1000, "{pairs} touching pairs");
    assert!(
        worst_f <= 1e-9 && worst_t <= 1e-8,
        "force {worst_f:e}, torque {worst_t:e}"
    );
}

/// Along its own direction n, a held contact's force is exact to second order in the
/// motion: on the pairs of one element contact, pushed deeper by δ along n, the error
/// |n·F_exact − (|f_φ| + k δ)| falls by 4 when δ halves (δ = 10 % and 5 % of the depth
/// |f_φ|/k). Where the force is linear in the depth (parallel faces) the error is rounding
/// and the pair is left out; a kink within the step (a vertex crossing an element face)
/// breaks the order, so a tenth of the pairs may fall outside 3–5.
#[test]
fn a_held_normal_force_is_exact_to_second_order() {
    let w = saved_world("validation/runs/depth_2p1m/generate/rubble.json");
    let law = w.contact_law();
    let mut scratch = PairScratch::default();
    let mut ratios = Vec::new();
    for &(i, j) in w.neighbour_pairs() {
        let (a, b) = (at_rest(&w, i, Vector3::zeros()), at_rest(&w, j, Vector3::zeros()));
        let list = contacts(&w, &a, &b);
        let [e] = list.as_slice() else { continue };
        let f = e.force.norm();
        let n = e.force / f;
        let k = -n.dot(&(e.stiffness * n));
        if !(k > 0.0) {
            continue;
        }
        let depth = f / k;
        let mut err = |delta: f64| {
            let exact = block_pair(&law, &at_rest(&w, i, -delta * n), &b, FaceSet::Boundary, &mut scratch).force;
            (n.dot(&exact) - (f + k * delta)).abs()
        };
        let (coarse, fine) = (err(0.1 * depth), err(0.05 * depth));
        if coarse < 1e-9 * f {
            continue;
        }
        ratios.push(coarse / fine);
    }
    ratios.sort_by(f64::total_cmp);
    let inside = ratios.iter().filter(|r| (3.0..=5.0).contains(*r)).count();
    eprintln!(
        "{} pairs: median ratio {:.3}, {inside} in 3–5, 5th {:.3}, 95th {:.3}",
        ratios.len(),
        ratios[ratios.len() / 2],
        ratios[ratios.len() / 20],
        ratios[ratios.len() * 19 / 20]
    );
    assert!(ratios.len() > 300, "{} pairs", ratios.len());
    let median = ratios[ratios.len() / 2];
    assert!((3.5..=4.5).contains(&median), "median ratio {median}");
    assert!(
        inside * 10 >= ratios.len() * 9,
        "{inside} of {} pairs in 3–5",
        ratios.len()
    );
}

/// The relative energy error and the largest momentum and angular-momentum changes of the
/// undamped oblique collision of tests/conservation.rs, ten times slower (relative speeds
/// ≈ 0.1 m/s, 10 µm a step), at Δt = 1e-4 s with the refresh tolerance `tolerance`, and the
/// share of the steps in contact that were held.
fn collide(tolerance: f64) -> (f64, f64, f64, f64) {
    let refresh = ContactRefresh {
        tolerance,
        ..ContactRefresh::default()
    };
    let mut w = collision(
        Numerics {
            dt: 1e-4,
            contact_refresh: refresh,
            ..undamped()
        },
        0.1,
    );
    let (p0, l0, e0) = (w.linear_momentum(), w.angular_momentum(), w.kinetic_energy());
    let (mut touching, mut held) = (0u64, 0u64);
    for _ in 0..120_000 {
        w.step().unwrap();
        touching += (w.stats.active_element_pairs > 0) as u64;
        held += w.stats.held_block_pairs;
    }
    assert!(touching > 100, "the blocks must collide");
    assert_eq!(w.stats.active_element_pairs, 0, "the collision must be over");
    let (p1, l1, e1) = (w.linear_momentum(), w.angular_momentum(), w.kinetic_energy());
    (
        (e1 - e0) / e0,
        (p1 - p0).norm() / p0.norm(),
        (l1 - l0).norm() / (l0.norm() + p0.norm()),
        held as f64 / touching as f64,
    )
}

/// Held contacts keep momentum and angular momentum to round-off (each acts on A and,
/// opposite, on B at one point, with opposite couples), feed no energy into an elastic
/// collision (the energy they lose is their error) and converge: the error falls at least
/// by 1.5 per halving of the tolerance (first order: the update leaves out how the force
/// turns). The largest tolerance holds most of the steps in contact, so holds are tested.
#[test]
fn an_elastic_collision_keeps_its_energy_as_the_tolerance_falls() {
    let exact = collide(0.0);
    let mut errors = Vec::new();
    for tol in [8e-4, 4e-4, 2e-4, 1e-4, 5e-5] {
        let (energy, momentum, angular, held) = collide(tol);
        eprintln!(
            "tolerance {tol:e} m: energy {energy:e} (exact {:e}), held {held:.3}",
            exact.0
        );
        assert!(momentum <= 1e-11 && angular <= 1e-11, "Δp {momentum:e}, ΔL {angular:e}");
        assert!(
            energy <= exact.0.abs() + 1e-12,
            "tolerance {tol:e}: energy gained {energy:e}"
        );
        if errors.is_empty() {
            assert!(held > 0.9, "share held {held}");
        }
        errors.push((energy - exact.0).abs());
    }
    for k in 0..errors.len() - 1 {
        assert!(errors[k] >= 1.5 * errors[k + 1], "errors {errors:?}");
    }
}

/// A tolerance of 0 is the exact evaluation: the collision runs bitwise as without the key.
#[test]
fn a_tolerance_of_zero_is_the_exact_evaluation_bitwise() {
    let run = |refresh: ContactRefresh| {
        let mut w = collision(
            Numerics {
                dt: 1e-4,
                contact_refresh: refresh,
                ..undamped()
            },
            1.0,
        );
        for _ in 0..8000 {
            w.step().unwrap();
            assert_eq!(w.stats.held_block_pairs, 0);
        }
        (
            w.bodies.position.clone(),
            w.bodies.velocity.clone(),
            w.bodies.angular_momentum.clone(),
        )
    };
    let zero = ContactRefresh {
        tolerance: 0.0,
        max_steps: 7,
    };
    assert!(run(ContactRefresh::default()) == run(zero));
}
