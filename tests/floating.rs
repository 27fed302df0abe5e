//! Floating equilibrium under the level ice (method §2.5): a block, and a column of blocks,
//! come to rest with the sheet carrying exactly their buoyancy; and a column whose top is
//! held fixed (the far field of `punch.active_radius_m`).

mod common;
use common::*;
use keelsim::dynamics::Numerics;
use keelsim::geometry::BlockShape;
use keelsim::scene::Boundary;
use keelsim::world::World;
use nalgebra::Vector3;

#[test]
fn floating_block_equilibrium() {
    // 1.1 × 0.2 × 1.1 m block released touching the sheet. Contact against the sheet:
    // k = 4 s A / h_b = 4.84e8 N/m; with c Γ = 6e4 · 1.21 the damping ratio is ≈ 0.11, so
    // oscillations decay as exp(−ζ ω t) with ζω ≈ 160 1/s: gone to 1e-20 after 0.3 s.
    let numerics = Numerics {
        dt: 1e-4,
        ..Numerics::default()
    };
    let mut w = block_under_sheet([1.1, 0.2, 1.1], numerics, 0.0);
    advance(&mut w, 3000);
    let b = buoyancy_of(1.1 * 0.2 * 1.1);
    let sheet = w.boundary_force[0];
    // The sheet carries the buoyancy (≤ 0.1 %, the bound; the residual here is
    // round-off and the decayed transient).
    assert!(
        (sheet.y - b).abs() <= 1e-3 * b,
        "sheet force {} N vs buoyancy {b} N",
        sheet.y
    );
    assert!(sheet.x.abs() < 1e-6 * b && sheet.z.abs() < 1e-6 * b);
    // Penetration predicted by the boundary stiffness: d = B h_b / (4 s A) (exact for the
    // linear boundary potential over a flat face).
    let predicted = b * numerics.boundary_potential_depth / (4.0 * numerics.penalty * 1.1 * 1.1);
    let top = w.bodies.position[0].y + 0.1;
    assert!(
        (top - predicted).abs() <= 1e-3 * predicted,
        "penetration {top} m vs {predicted} m"
    );
    assert!(w.bodies.velocity[0].norm() < 1e-9);
}

/// Five 0.2 m blocks of different sizes stacked under the sheet, released 1 mm apart; returns
/// the world and their total buoyancy (N).
fn column_under_sheet() -> (World, f64) {
    let numerics = Numerics {
        dt: 1e-4,
        ..Numerics::default()
    };
    let sizes = [
        [1.1, 0.2, 1.1],
        [0.9, 0.2, 1.3],
        [1.4, 0.2, 0.7],
        [0.6, 0.2, 0.6],
        [1.2, 0.2, 1.0],
    ];
    let shapes: Vec<BlockShape> = sizes.iter().map(|s| BlockShape::cuboid(*s, 920.0).unwrap()).collect();
    let inits: Vec<_> = (0..sizes.len())
        .map(|i| at_rest(i as u32, Vector3::new(0.0, -0.1 - 0.201 * i as f64, 0.0)))
        .collect();
    let total: f64 = sizes.iter().map(|s| buoyancy_of(s[0] * s[1] * s[2])).sum();
    let w = World::new(
        shapes,
        &inits,
        vec![Boundary::sheet(0.0, 0.0, 64)],
        keelsim::dynamics::Physics::default(),
        numerics,
    )
    .unwrap();
    (w, total)
}

#[test]
fn column_of_blocks_at_rest_loads_the_sheet_with_their_buoyancy() {
    let (mut w, total) = column_under_sheet();
    advance(&mut w, 10_000);
    let sheet = w.boundary_force[0].y;
    assert!(
        (sheet - total).abs() <= 1e-3 * total,
        "sheet force {sheet} N vs N × buoyancy {total} N"
    );
    assert!(w.kinetic_energy() < 1e-9, "still moving: {} J", w.kinetic_energy());
}

/// `punch.active_radius_m`'s far field: the settled column with its top two blocks held
/// fixed. The fixed blocks do not move at all; the pair of two fixed blocks is no longer
/// evaluated; the free blocks below stay in the equilibrium they had (the fixed block above
/// them is a rigid support in the same place), and the sheet still carries the column's
/// buoyancy through the fixed top block, whose contact with it is evaluated as before.
/// A checkpoint keeps the mask: the restored world steps bitwise as the original.
#[test]
fn fixed_far_field_blocks_hold_still_and_support_the_free_ones() {
    let (mut w, total) = column_under_sheet();
    advance(&mut w, 10_000);
    let pairs_before = w.stats.active_block_pairs;
    let settled: Vec<_> = w.bodies.position.clone();
    w.fix_blocks(vec![true, true, false, false, false]).unwrap();
    assert!(
        w.fix_blocks(vec![true]).is_err(),
        "a mask of the wrong length is refused"
    );
    advance(&mut w, 2_000);
    for j in 0..2 {
        assert_eq!(w.bodies.position[j], settled[j], "fixed block {j} moved");
        assert_eq!(w.bodies.velocity[j], Vector3::zeros());
    }
    // The column had four touching block pairs; the fixed pair (0, 1) is skipped.
    assert_eq!((pairs_before, w.stats.active_block_pairs), (4, 3));
    for j in 2..5 {
        // Settled to ~1e-9 J before; a free block drifts by less than a micrometre.
        assert!(
            (w.bodies.position[j] - settled[j]).norm() < 1e-6,
            "free block {j} moved"
        );
    }
    let sheet = w.boundary_force[0].y;
    assert!(
        (sheet - total).abs() <= 1e-3 * total,
        "sheet force {sheet} N vs N × buoyancy {total} N"
    );
    assert!(w.kinetic_energy() < 1e-9, "still moving: {} J", w.kinetic_energy());

    let saved = keelsim::checkpoint::SavedState::capture(&w, "checkpoint", serde_json::Value::Null);
    let text = serde_json::to_string(&saved).unwrap();
    let mut back = serde_json::from_str::<keelsim::checkpoint::SavedState>(&text)
        .unwrap()
        .restore()
        .unwrap();
    assert_eq!(back.fixed_mask(), w.fixed_mask());
    advance(&mut w, 50);
    advance(&mut back, 50);
    assert_eq!(back.bodies.position, w.bodies.position);
    assert_eq!(back.bodies.velocity, w.bodies.velocity);
}

/// A fixed block's contact with the sheet is kept from one evaluation to the next
/// (`World::keep_static_contacts`): the column with its top fixed steps bitwise as when every
/// contact is evaluated afresh, the sheet's force included, and the kept contact is used.
#[test]
fn kept_static_contacts_of_fixed_blocks_change_no_bit() {
    let (mut w, _) = column_under_sheet();
    advance(&mut w, 2_000);
    w.fix_blocks(vec![true, true, false, false, false]).unwrap();
    let saved = keelsim::checkpoint::SavedState::capture(&w, "checkpoint", serde_json::Value::Null);
    let mut fresh = saved.restore().unwrap();
    fresh.keep_static_contacts = false;
    for _ in 0..200 {
        w.step().unwrap();
        fresh.step().unwrap();
        assert_eq!(w.boundary_force, fresh.boundary_force);
        assert_eq!(w.boundary_torque, fresh.boundary_torque);
    }
    assert_eq!(w.bodies.position, fresh.bodies.position);
    assert_eq!(w.bodies.velocity, fresh.bodies.velocity);
    assert_eq!(w.bodies.angular_momentum, fresh.bodies.angular_momentum);
    // Two fixed blocks, one static boundary: both kept at every step after the first.
    assert_eq!(
        (w.stats.kept_boundary_contacts, fresh.stats.kept_boundary_contacts),
        (2, 0)
    );
    // A new law evaluates them again.
    let softer = Numerics {
        penalty: 0.5 * w.numerics.penalty,
        ..w.numerics
    };
    w.set_numerics(softer).unwrap();
    w.step().unwrap();
    assert_eq!(w.stats.kept_boundary_contacts, 0);
}
