//! The rapier cross-check model: the forces read from the solver's impulses balance the
//! loads they carry. (The cross-check end to end is in `tests/sweep.rs`.)

mod common;

use common::at_rest;
use keelsim::dynamics::{Numerics, Physics};
use keelsim::experiment::crosscheck::RapierScene;
use keelsim::experiment::punch::PunchEngine;
use keelsim::geometry::BlockShape;
use keelsim::scene::{Boundary, IndenterMotion};
use keelsim::settings::RapierSettings;
use keelsim::world::World;
use nalgebra::Vector3;

/// A column of three 1 × 0.2 × 1 m blocks under a held indenter (bottom at y = 0, radius
/// 1.5 m) and one block under the sheet outside the hole, in an 8 m pool.
fn stacks() -> World {
    let n = Numerics::default();
    let shape = BlockShape::cuboid([1.0, 0.2, 1.0], 920.0).unwrap();
    let mut blocks: Vec<_> = (0..3)
        .map(|i| at_rest(0, Vector3::new(0.0, -0.1 - 0.2 * i as f64, 0.0)))
        .collect();
    blocks.push(at_rest(0, Vector3::new(2.8, -0.1, 0.0)));
    let mut boundaries = Boundary::pool_walls(8.0);
    boundaries.push(Boundary::sheet(0.0, 1.5, n.polygon_sides));
    boundaries.push(Boundary::indenter(0.0, 1.5, n.polygon_sides, IndenterMotion::fixed()));
    World::new(vec![shape], &blocks, boundaries, Physics::default(), n).unwrap()
}

/// At rest the solver's impulse per step on the indenter equals the buoyancy it holds down,
/// (ρ_w − ρ_i) V g for each of the three blocks (an earlier probe of
/// rapier closed this to 0.04 %); the sheet holds the fourth block. Tolerance 0.1 %: at rest the
/// impulses balance the applied loads exactly, and what is left after 3 s is the decay of
/// rapier's over-damped soft contacts (damping ratio 10), averaged over the last second.
#[test]
fn rapier_indenter_force_on_a_settled_stack_equals_the_load_it_carries() {
    let w = stacks();
    let b = w.buoyancy(0).y;
    let (k_sheet, k_ind) = (w.boundaries.len() - 2, w.boundaries.len() - 1);
    let settings = RapierSettings::default();
    let mut s = RapierScene::new(w, &settings).unwrap();
    let steps = (3.0 / settings.dt).round() as usize;
    let avg_from = (2.0 / settings.dt).round() as usize;
    let (mut f_ind, mut f_sheet, mut n) = (0.0, 0.0, 0.0);
    for i in 0..steps {
        s.advance().unwrap();
        if i >= avg_from {
            f_ind += s.boundary_force(k_ind).y;
            f_sheet += s.boundary_force(k_sheet).y;
            n += 1.0;
        }
    }
    let (f_ind, f_sheet) = (f_ind / n, f_sheet / n);
    println!(
        "stack: indenter F / 3B − 1 = {:.2e}, sheet F / B − 1 = {:.2e}",
        f_ind / (3.0 * b) - 1.0,
        f_sheet / b - 1.0
    );
    assert!(
        (f_ind / (3.0 * b) - 1.0).abs() < 1e-3,
        "indenter {f_ind} N, load {} N",
        3.0 * b
    );
    assert!((f_sheet / b - 1.0).abs() < 1e-3, "sheet {f_sheet} N, load {b} N");
    // Nothing pushes the walls.
    for k in 0..4 {
        assert!(
            s.boundary_force(k).norm() < 1e-6 * b,
            "wall {k}: {:?}",
            s.boundary_force(k)
        );
    }
}

/// One floating block held by each kind of boundary of the rapier model — the indenter (a
/// kinematic cylinder), the sheet without a hole, a wall used as a ceiling — settles with the
/// boundary force equal to its buoyancy, to 0.1 % (as above). This caught a convex-hull prism
/// indenter (64 sides) that rapier's polyhedron contact could not hold: the block sank into
/// it at F ≈ 0.15 B.
#[test]
fn each_rapier_boundary_holds_a_floating_block() {
    let n = Numerics::default();
    for b in [
        Boundary::indenter(0.0, 1.5, n.polygon_sides, IndenterMotion::fixed()),
        Boundary::sheet(0.0, 0.0, n.polygon_sides),
        Boundary::wall("ceiling", nalgebra::Point3::origin(), -Vector3::y()),
    ] {
        let name = b.name.clone();
        let shape = BlockShape::cuboid([1.0, 0.2, 1.0], 920.0).unwrap();
        let blocks = [at_rest(0, Vector3::new(0.0, -0.1, 0.0))];
        let w = World::new(vec![shape], &blocks, vec![b], Physics::default(), n).unwrap();
        let load = w.buoyancy(0).y;
        let mut s = RapierScene::new(w, &RapierSettings::default()).unwrap();
        let mut f = 0.0;
        for i in 0..1000 {
            s.advance().unwrap();
            if i >= 500 {
                f += s.boundary_force(0).y / 500.0;
            }
        }
        println!("{name}: F / B − 1 = {:.2e}", f / load - 1.0);
        assert!((f / load - 1.0).abs() < 1e-3, "{name}: {f} N against {load} N");
    }
}
