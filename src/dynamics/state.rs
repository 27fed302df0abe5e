//! The state of all blocks, as flat arrays indexed by block (structure of arrays).

use crate::geometry::BlockShape;
use nalgebra::{Matrix3, UnitQuaternion, Vector3};

/// All dynamic blocks. Block j has shape `shapes[shape[j]]`.
///
/// Rotation is carried by the orientation quaternion (body → world) and the **world-frame
/// angular momentum** L: with L as the state variable, a torque-free body keeps L exactly.
#[derive(Clone, Debug, Default)]
pub struct Bodies {
    pub shape: Vec<u32>,
    /// Centroid position (m).
    pub position: Vec<Vector3<f64>>,
    /// Orientation of the principal frame, body → world.
    pub orientation: Vec<UnitQuaternion<f64>>,
    /// Rotation matrix of `orientation`, refreshed after every drift.
    pub rotation: Vec<Matrix3<f64>>,
    /// Centroid velocity (m/s).
    pub velocity: Vec<Vector3<f64>>,
    /// Angular momentum about the centroid, world frame (kg m²/s).
    pub angular_momentum: Vec<Vector3<f64>>,
    /// Total contact force on the block (N), from the last force evaluation.
    pub contact_force: Vec<Vector3<f64>>,
    /// Total contact torque about the centroid (N m), from the last force evaluation.
    pub contact_torque: Vec<Vector3<f64>>,
    /// Mass (kg), copied from the shape for the hot loop.
    pub mass: Vec<f64>,
    /// Principal moments of inertia (kg m²), copied from the shape.
    pub inertia: Vec<Vector3<f64>>,
}

impl Bodies {
    pub fn len(&self) -> usize {
        self.position.len()
    }
    pub fn is_empty(&self) -> bool {
        self.position.is_empty()
    }

    /// Adds a block with the given centroid pose and velocities; `angular_velocity` is in
    /// the world frame (rad/s).
    pub fn push(
        &mut self,
        shape_index: u32,
        shape: &BlockShape,
        position: Vector3<f64>,
        orientation: UnitQuaternion<f64>,
        velocity: Vector3<f64>,
        angular_velocity: Vector3<f64>,
    ) {
        let r = orientation.to_rotation_matrix().into_inner();
        let l = r * Vector3::from_iterator((0..3).map(|i| shape.inertia[i] * (r.transpose() * angular_velocity)[i]));
        self.shape.push(shape_index);
        self.position.push(position);
        self.orientation.push(orientation);
        self.rotation.push(r);
        self.velocity.push(velocity);
        self.angular_momentum.push(l);
        self.contact_force.push(Vector3::zeros());
        self.contact_torque.push(Vector3::zeros());
        self.mass.push(shape.mass);
        self.inertia.push(shape.inertia);
    }

    /// Angular velocity of block j, world frame: ω = R I⁻¹ Rᵀ L (rad/s).
    #[inline]
    pub fn angular_velocity(&self, j: usize) -> Vector3<f64> {
        let r = &self.rotation[j];
        let lb = r.transpose() * self.angular_momentum[j];
        let i = &self.inertia[j];
        r * Vector3::new(lb.x / i.x, lb.y / i.y, lb.z / i.z)
    }

    /// Kinetic energy of block j: ½ m v² + ½ Σ L_b,i² / I_i (J).
    pub fn kinetic_energy(&self, j: usize) -> f64 {
        let lb = self.rotation[j].transpose() * self.angular_momentum[j];
        let i = &self.inertia[j];
        0.5 * self.mass[j] * self.velocity[j].norm_squared()
            + 0.5 * (lb.x * lb.x / i.x + lb.y * lb.y / i.y + lb.z * lb.z / i.z)
    }
}
