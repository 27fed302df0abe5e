//! Analytic boundaries (method §2.5): the indenter carries what it holds down, the sheet's
//! hole lets it through, walls are frictionless and elastic without damping, and the
//! cheap "may touch" filter never hides a contact.

mod common;
use common::*;
use keelsim::contact::{block_boundary, BodyView, ContactLaw};
use keelsim::dynamics::{Numerics, Physics};
use keelsim::geometry::BlockShape;
use keelsim::scene::{Boundary, IndenterMotion};
use keelsim::world::{BlockInit, World};
use nalgebra::{Point3, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};

#[test]
fn indenter_carries_the_buoyancy_of_the_stack_under_it() {
    // Three 0.6 m blocks under a 2 m indenter held at δ0 = 30 mm in the sheet's hole.
    let numerics = Numerics {
        dt: 1e-4,
        ..Numerics::default()
    };
    let shape = BlockShape::cuboid([0.6, 0.2, 0.6], 920.0).unwrap();
    let inits: Vec<_> = (0..3)
        .map(|i| at_rest(0, Vector3::new(0.1, -0.131 - 0.201 * i as f64, -0.05)))
        .collect();
    let boundaries = vec![
        Boundary::sheet(0.0, 1.0, 64),
        Boundary::indenter(-0.03, 1.0, 64, IndenterMotion::fixed()),
    ];
    let mut w = World::new(vec![shape], &inits, boundaries, Physics::default(), numerics).unwrap();
    advance(&mut w, 10_000);
    let load = 3.0 * buoyancy_of(0.6 * 0.2 * 0.6);
    let (sheet, ind) = (w.boundary_force[0], w.boundary_force[1]);
    assert_eq!(sheet, Vector3::zeros(), "blocks under the hole never touch the sheet");
    assert!(
        (ind.y - load).abs() <= 1e-3 * load,
        "indenter force {} N vs load {load} N",
        ind.y
    );
}

#[test]
fn frictionless_undamped_wall_returns_the_block_at_its_speed() {
    // c = 0, μ = 0: the wall potential is linear in depth, so a face hitting the wall
    // square-on rebounds elastically; leapfrog keeps that to O((ω Δt)²) ~ 1e-3.
    let numerics = Numerics {
        dt: 1e-4,
        damping: 0.0,
        friction: 0.0,
        ..Numerics::default()
    };
    let shape = BlockShape::cuboid([1.0, 0.2, 1.0], 920.0).unwrap();
    let init = BlockInit {
        shape: 0,
        position: Vector3::new(-0.45, 0.0, 0.0),
        orientation: UnitQuaternion::identity(),
        velocity: Vector3::new(0.5, 0.0, 0.0),
        angular_velocity: Vector3::zeros(),
    };
    let wall = Boundary::wall("wall", Point3::new(0.1, 0.0, 0.0), -Vector3::x());
    let mut w = World::new(vec![shape], &[init], vec![wall], no_buoyancy(), numerics).unwrap();
    advance(&mut w, 5000);
    let v = w.bodies.velocity[0];
    assert!((v.x + 0.5).abs() < 1e-3 * 0.5, "rebound velocity {v:?}");
    assert!(
        v.y.abs() < 1e-9 && v.z.abs() < 1e-9,
        "a frictionless square impact stays normal: {v:?}"
    );
}

#[test]
fn may_touch_never_hides_a_contact() {
    // Random blocks near each kind of boundary: whenever the full contact computation finds
    // a force, the cheap box filter must have said "may touch".
    let law = ContactLaw {
        penalty: 1e7,
        damping: 6e4,
        friction: 0.0,
        slip_epsilon: 1e-3,
    };
    let boundaries = vec![
        Boundary::wall("w", Point3::new(2.0, 0.0, 0.0), -Vector3::x()),
        Boundary::wall("tilted", Point3::new(0.0, 0.0, -2.0), Vector3::new(0.3, 0.2, 1.0)),
        Boundary::sheet(0.0, 1.0, 64),
        Boundary::indenter(
            -0.03,
            1.0,
            64,
            IndenterMotion {
                start_time: 0.0,
                speed: 0.05,
                acceleration: 0.025,
                max_displacement: 0.7,
            },
        ),
    ];
    let shape = BlockShape::cuboid([0.8, 0.2, 0.5], 920.0).unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(9);
    let mut touching = 0;
    for _ in 0..4000 {
        let q = UnitQuaternion::from_euler_angles(
            rng.random_range(-3.0..3.0),
            rng.random_range(-3.0..3.0),
            rng.random_range(-3.0..3.0),
        );
        let c = Vector3::new(
            rng.random_range(-2.5..2.5),
            rng.random_range(-0.6..0.3),
            rng.random_range(-2.5..2.5),
        );
        let r = q.to_rotation_matrix().into_inner();
        let verts: Vec<Point3<f64>> = shape.vertices.iter().map(|p| Point3::from(r * p.coords + c)).collect();
        let (mut lo, mut hi) = (verts[0], verts[0]);
        for p in &verts {
            lo = lo.inf(p);
            hi = hi.sup(p);
        }
        let view = BodyView {
            shape: &shape,
            position: c,
            rotation: r,
            velocity: Vector3::zeros(),
            omega: Vector3::zeros(),
        };
        for b in &boundaries {
            let t = 1.7;
            let wr = block_boundary(&law, &view, &verts, b, t, 0.1);
            if wr.active_elements > 0 {
                touching += 1;
                assert!(b.may_touch(&lo, &hi, t), "{} hid a contact", b.name);
            }
        }
    }
    assert!(touching > 200, "the sample must contain many contacts, got {touching}");
}
