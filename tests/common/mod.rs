//! Small scene builders shared by the physics tests.
#![allow(dead_code)]

use keelsim::dynamics::{Numerics, Physics};
use keelsim::geometry::BlockShape;
use keelsim::scene::Boundary;
use keelsim::world::{BlockInit, World};
use nalgebra::{UnitQuaternion, Vector3};

/// Physics with water as dense as ice: no net buoyancy (free-flight tests).
pub fn no_buoyancy() -> Physics {
    Physics {
        water_density: 920.0,
        ..Physics::default()
    }
}

pub fn at_rest(shape: u32, position: Vector3<f64>) -> BlockInit {
    BlockInit {
        shape,
        position,
        orientation: UnitQuaternion::identity(),
        velocity: Vector3::zeros(),
        angular_velocity: Vector3::zeros(),
    }
}

/// One box under a flat sheet (no hole) with its top face at y = 0 (just touching).
pub fn block_under_sheet(size: [f64; 3], numerics: Numerics, sheet_friction: f64) -> World {
    let shape = BlockShape::cuboid(size, 920.0).unwrap();
    let mut sheet = Boundary::sheet(0.0, 0.0, numerics.polygon_sides);
    sheet.friction = sheet_friction;
    World::new(
        vec![shape],
        &[at_rest(0, Vector3::new(0.0, -size[1] / 2.0, 0.0))],
        vec![sheet],
        Physics::default(),
        numerics,
    )
    .unwrap()
}

/// Runs `steps` steps, panicking with the instability message if one occurs.
pub fn advance(w: &mut World, steps: u64) {
    for _ in 0..steps {
        w.step().unwrap_or_else(|e| panic!("{e}"));
    }
}

/// Net buoyancy of the ice block of volume `v` (N).
pub fn buoyancy_of(v: f64) -> f64 {
    let p = Physics::default();
    (p.water_density - p.ice_density) * v * p.gravity
}

/// 24 blocks of 0.6 ± 0.2 m in a 4 m pool under a 1 m indenter; punched 40 mm.
pub const TINY: &str = include_str!("../data/tiny.toml");

/// 16 blocks in a 3 m pool under a 0.8 m indenter; punched 30 mm.
pub const TINY_SWEEP: &str = include_str!("../data/tiny_sweep.toml");

/// c = 0, μ = 0, the other numerics at their defaults.
pub fn undamped() -> Numerics {
    Numerics {
        damping: 0.0,
        friction: 0.0,
        ..Numerics::default()
    }
}

/// Two boxes meeting obliquely, edge first, both spinning, at `speed` times the speeds of
/// the conservation test; no buoyancy. At `speed` 1 contact starts after ~0.4 s and is over
/// well before 1.2 s (both times scale as 1/`speed`).
pub fn collision(numerics: Numerics, speed: f64) -> World {
    let shapes = vec![
        BlockShape::cuboid([1.1, 0.2, 0.8], 920.0).unwrap(),
        BlockShape::cuboid([0.6, 0.2, 1.3], 920.0).unwrap(),
    ];
    let a = BlockInit {
        shape: 0,
        position: Vector3::new(-0.9, 0.05, 0.1),
        orientation: UnitQuaternion::from_euler_angles(0.3, 0.1, 0.2),
        velocity: Vector3::new(0.8, 0.0, 0.05) * speed,
        angular_velocity: Vector3::new(0.0, 0.5, 0.3) * speed,
    };
    let b = BlockInit {
        shape: 1,
        position: Vector3::new(0.3, -0.05, -0.1),
        orientation: UnitQuaternion::from_euler_angles(-0.2, 0.6, 0.0),
        velocity: Vector3::new(-0.3, 0.02, 0.0) * speed,
        angular_velocity: Vector3::new(0.4, 0.0, -0.2) * speed,
    };
    World::new(shapes, &[a, b], vec![], no_buoyancy(), numerics).unwrap()
}

/// The world of a committed saved state (path from the repository's root), its neighbour
/// list built.
pub fn saved_world(path: &str) -> World {
    let root = env!("CARGO_MANIFEST_DIR");
    let mut w = keelsim::checkpoint::SavedState::load(&std::path::Path::new(root).join(path))
        .unwrap()
        .restore()
        .unwrap();
    w.refresh_geometry();
    w
}
