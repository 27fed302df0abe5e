//! Buoyancy: the only external load (method §2.5).

use nalgebra::Vector3;

/// Net buoyancy of a fully submerged block, F = (ρ_w − ρ_i) V g, upward (+y), applied at the
/// centroid (N). Gravity is included: this is buoyancy minus weight.
#[inline]
pub fn buoyancy(water_density: f64, ice_density: f64, volume: f64, gravity: f64) -> Vector3<f64> {
    Vector3::new(0.0, (water_density - ice_density) * volume * gravity, 0.0)
}
