//! Coulomb friction (method §2.4): a block pressed against a frictional ceiling by its
//! buoyancy slides to rest over the analytic distance, and the regularisation's effect on a
//! block at rest is the predicted creep.

mod common;
use common::*;
use keelsim::dynamics::{Numerics, Physics};
use keelsim::geometry::BlockShape;
use keelsim::scene::Boundary;
use keelsim::world::{BlockInit, World};
use nalgebra::{Point3, UnitQuaternion, Vector3};

/// Net upward acceleration of a free ice block, g (ρ_w − ρ_i) / ρ_i (m/s²).
fn g_net() -> f64 {
    let p = Physics::default();
    p.gravity * (p.water_density - p.ice_density) / p.ice_density
}

#[test]
fn block_slides_to_rest_under_the_sheet() {
    // Stopping distance of uniform deceleration μ g_net: v0² / (2 μ g_net). Sources of
    // deviation: the friction regularisation (extra creep ~ v_ε² / (μ g_net) < 1e-5 m),
    // the tilt the friction torque gives the block (changes where N acts, not its sum), and
    // the first settling of the contact; together well below the 2 % bound.
    for mu in [0.1, 0.3, 0.6] {
        let numerics = Numerics {
            dt: 2e-4,
            friction: mu,
            ..Numerics::default()
        };
        let mut w = block_under_sheet([1.1, 0.2, 1.1], numerics, mu);
        advance(&mut w, 500); // settle against the sheet (0.1 s)
        let v0 = 0.5;
        w.bodies.velocity[0].x = v0;
        let x0 = w.bodies.position[0].x;
        let t_stop = v0 / (mu * g_net());
        advance(&mut w, (1.3 * t_stop / numerics.dt) as u64);
        let distance = w.bodies.position[0].x - x0;
        let predicted = v0 * v0 / (2.0 * mu * g_net());
        assert!(
            w.bodies.velocity[0].x.abs() < 1e-4,
            "μ = {mu}: still sliding at {} m/s",
            w.bodies.velocity[0].x
        );
        assert!(
            (distance - predicted).abs() <= 0.02 * predicted,
            "μ = {mu}: slid {distance} m, predicted {predicted} m"
        );
    }
}

/// The sheet's friction is its own (`sheet.friction`), not the blocks' μ: under a frictionless
/// sheet a block of μ = 0.6 keeps its sliding speed, and under a sheet of μ = 0.2 it stops
/// over the distance of μ = 0.2. (Boundaries taking the block μ fail both.)
#[test]
fn the_sheet_takes_its_own_friction_not_the_blocks() {
    let numerics = Numerics {
        dt: 2e-4,
        friction: 0.6,
        ..Numerics::default()
    };
    let v0 = 0.5;
    let slide = |sheet_mu: f64, duration: f64| {
        let mut w = block_under_sheet([1.1, 0.2, 1.1], numerics, sheet_mu);
        advance(&mut w, 500);
        w.bodies.velocity[0].x = v0;
        let x0 = w.bodies.position[0].x;
        advance(&mut w, (duration / numerics.dt) as u64);
        (w.bodies.position[0].x - x0, w.bodies.velocity[0].x)
    };
    // Frictionless: nothing acts along the sheet (normal damping is along the normal), so the
    // speed is kept to rounding and the small tilt of the settling; 0.1 % bounds both.
    let (_, v) = slide(0.0, 0.5);
    assert!(
        (v - v0).abs() < 1e-3 * v0,
        "a frictionless sheet slowed the block to {v} m/s"
    );
    // μ = 0.2: the stopping distance of the test above, to the same 2 %.
    let mu = 0.2;
    let t_stop = v0 / (mu * g_net());
    let (distance, v) = slide(mu, 1.3 * t_stop);
    let predicted = v0 * v0 / (2.0 * mu * g_net());
    assert!(v.abs() < 1e-4, "still sliding at {v} m/s");
    assert!(
        (distance - predicted).abs() <= 0.02 * predicted,
        "slid {distance} m, predicted {predicted} m for the sheet's μ = {mu}"
    );
}

#[test]
fn regularised_friction_lets_a_held_block_creep_at_the_predicted_speed() {
    // A ceiling inclined at θ with tan θ = 0.2 < μ = 0.6 holds the block by friction in
    // exact Coulomb friction. With the regularisation f = μ N v / v_ε below v_ε the block
    // instead creeps at the speed where friction balances the along-slope buoyancy:
    // v = v_ε tan θ / μ. That is the price of the regularisation; it is checked to 2 %.
    let theta = 0.2f64.atan();
    let mu = 0.6;
    let eps = 1e-3;
    let numerics = Numerics {
        dt: 2e-4,
        friction: mu,
        slip_epsilon: eps,
        ..Numerics::default()
    };
    // Ceiling through the origin, normal into the water tilted by θ about z.
    let normal = Vector3::new(theta.sin(), -theta.cos(), 0.0);
    let mut ceiling = Boundary::wall("ceiling", Point3::origin(), normal);
    ceiling.friction = mu;
    let shape = BlockShape::cuboid([1.1, 0.2, 1.1], 920.0).unwrap();
    let q = UnitQuaternion::from_euler_angles(0.0, 0.0, theta);
    let init = BlockInit {
        shape: 0,
        position: normal * 0.1,
        orientation: q,
        velocity: Vector3::zeros(),
        angular_velocity: Vector3::zeros(),
    };
    let mut w = World::new(vec![shape], &[init], vec![ceiling], Physics::default(), numerics).unwrap();
    advance(&mut w, 5000); // 1 s: settle and reach the steady creep (time constant v_ε/(μ g cosθ) ~ ms)
    let x0 = w.bodies.position[0];
    advance(&mut w, 5000);
    let along = Vector3::new(theta.cos(), theta.sin(), 0.0); // up the slope
    let speed = (w.bodies.position[0] - x0).dot(&along) / 1.0;
    let predicted = eps * theta.tan() / mu;
    assert!(
        (speed - predicted).abs() <= 0.02 * predicted,
        "creep {speed} m/s vs {predicted} m/s"
    );
}
