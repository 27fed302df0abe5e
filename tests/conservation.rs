//! Conservation laws of the explicit scheme: an undamped frictionless collision of two
//! blocks, and the free tumbling of an asymmetric plate (method §2.6).

mod common;
use common::*;
use keelsim::dynamics::Numerics;
use keelsim::geometry::BlockShape;
use keelsim::world::{BlockInit, World};
use nalgebra::{UnitQuaternion, Vector3};

#[test]
fn undamped_collision_conserves_momentum_and_energy() {
    let duration = 1.2; // contact starts after ~0.4 s and is over well before 1.2 s
    let mut energy_errors = Vec::new();
    for dt in [4e-4, 2e-4, 1e-4] {
        let mut w = collision(Numerics { dt, ..undamped() }, 1.0);
        let (p0, l0, e0) = (w.linear_momentum(), w.angular_momentum(), w.kinetic_energy());
        let mut touched = false;
        let steps = (duration / dt).round() as u64;
        for _ in 0..steps {
            w.step().unwrap();
            touched |= w.stats.active_element_pairs > 0;
        }
        assert!(touched, "the blocks must collide");
        assert_eq!(w.stats.active_element_pairs, 0, "the collision must be over");
        let (p1, l1, e1) = (w.linear_momentum(), w.angular_momentum(), w.kinetic_energy());
        // Forces are equal and opposite, torques consistent: momentum changes only by
        // round-off (~1e-16 per step on impulses of order |p|, a few thousand steps).
        assert!((p1 - p0).norm() <= 1e-11 * p0.norm(), "Δp = {:?}", p1 - p0);
        assert!(
            (l1 - l0).norm() <= 1e-11 * (l0.norm() + p0.norm()),
            "ΔL = {:?}",
            l1 - l0
        );
        // The momentum actually changed hands (a real collision).
        assert!((w.bodies.velocity[0] - Vector3::new(0.8, 0.0, 0.05)).norm() > 0.1);
        energy_errors.push(((e1 - e0) / e0).abs());
    }
    // Leapfrog: the energy error is O(Δt²) during contact; once the blocks separate the
    // scheme's modified energy coincides with the true one again, so the error left after
    // the collision falls at least as fast as Δt² (here it falls faster, about as Δt⁴).
    // Required: small (< 1e-6 relative at Δt = 4e-4 s) and a drop of ≥ 3.6 (= 4 less 10 %)
    // per halving of Δt.
    eprintln!("collision: relative energy error at dt = 4e-4, 2e-4, 1e-4 s: {energy_errors:?}");
    assert!(energy_errors[0] < 1e-6, "{energy_errors:?}");
    for k in 0..2 {
        let ratio = energy_errors[k] / energy_errors[k + 1];
        assert!(ratio >= 3.6, "energy errors {energy_errors:?}: ratio {ratio}");
    }
}

#[test]
fn tumbling_plate_keeps_angular_momentum_and_energy() {
    // A 1.1 × 0.2 × 0.6 m plate spun about its intermediate axis (x has the middle moment
    // here) with a small perturbation flips over periodically (Dzhanibekov effect). Torque
    // free: the splitting keeps L to round-off and the energy error bounded and O(Δt²).
    let shape = BlockShape::cuboid([0.6, 0.2, 1.1], 920.0).unwrap();
    let i = shape.inertia;
    assert!(i.x > i.z && i.x < i.y, "x must be the intermediate axis: {i:?}");
    let omega = Vector3::new(3.0, 0.0, 0.03);
    let mut errors = Vec::new();
    let mut flips = 0;
    for dt in [4e-4, 2e-4] {
        let init = BlockInit {
            shape: 0,
            position: Vector3::zeros(),
            orientation: UnitQuaternion::identity(),
            velocity: Vector3::zeros(),
            angular_velocity: omega,
        };
        let mut w = World::new(
            vec![shape.clone()],
            &[init],
            vec![],
            no_buoyancy(),
            Numerics {
                dt,
                ..Numerics::default()
            },
        )
        .unwrap();
        let (l0, e0) = (w.bodies.angular_momentum[0], w.kinetic_energy());
        let mut max_err: f64 = 0.0;
        let mut last_sign = 1.0;
        flips = 0;
        for _ in 0..(30.0 / dt) as u64 {
            w.step().unwrap();
            max_err = max_err.max(((w.kinetic_energy() - e0) / e0).abs());
            // The body x axis flips against L at each tumble.
            let ax = w.bodies.rotation[0].column(0).dot(&l0.normalize());
            if ax.signum() != last_sign {
                flips += 1;
                last_sign = ax.signum();
            }
        }
        let l = w.bodies.angular_momentum[0];
        assert!((l - l0).norm() <= 1e-14 * l0.norm(), "L drifted by {:?}", l - l0);
        errors.push(max_err);
    }
    assert!(
        flips >= 4,
        "the plate must tumble several times in 30 s, flipped {flips} times"
    );
    // Energy error bounded by (ω Δt)² ~ 1.5e-6 at Δt = 4e-4 s and shrinking as Δt².
    eprintln!("tumbling plate: max relative energy error at dt = 4e-4, 2e-4 s: {errors:?}, {flips} flips");
    assert!(errors[0] < 1.5e-6, "{errors:?}");
    let ratio = errors[0] / errors[1];
    assert!((3.0..5.0).contains(&ratio), "{errors:?}: ratio {ratio}");
}
