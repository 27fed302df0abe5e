//! Floating equilibrium under the level ice (SPEC §2.5): a block, and a column of blocks,
//! come to rest with the sheet carrying exactly their buoyancy.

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

#[test]
fn column_of_blocks_at_rest_loads_the_sheet_with_their_buoyancy() {
    // Five 0.2 m blocks of different sizes stacked under the sheet, released 1 mm apart.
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
    let mut w = World::new(
        shapes,
        &inits,
        vec![Boundary::sheet(0.0, 0.0, 64)],
        keelsim::dynamics::Physics::default(),
        numerics,
    )
    .unwrap();
    advance(&mut w, 10_000);
    let sheet = w.boundary_force[0].y;
    assert!(
        (sheet - total).abs() <= 1e-3 * total,
        "sheet force {sheet} N vs N × buoyancy {total} N"
    );
    assert!(w.kinetic_energy() < 1e-9, "still moving: {} J", w.kinetic_energy());
}
