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
