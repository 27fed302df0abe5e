//! Geometry of the discrete elements: tetrahedra, their barycentric potential data, and the
//! rigid convex blocks built from them (method §2.1–2.2).
//!
//! Everything here is in a block's *local* frame: origin at the block's centroid, axes along
//! its principal axes of inertia. Poses live in `dynamics`.

pub mod block;
pub mod clip;
pub mod overlap;
pub mod tetra;

pub use block::{BlockShape, BoundaryTriangle, ShapeSource};
pub use tetra::Tetra;
