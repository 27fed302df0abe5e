//! The scene around the rubble: analytic boundaries (pool walls, level ice sheet with its
//! hole, indenter) with their kinematics, and buoyancy (method §2.5, §3).

pub mod boundary;
pub mod buoyancy;
pub mod drag;
pub mod rubble;

pub use boundary::{Boundary, BoundaryKind, IndenterMotion, Rig};
