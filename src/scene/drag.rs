//! Water drag, used only while a rubble is generated (blocks rising through the water).
//! The punch itself has no hydrodynamic forces (method §2.5); drag only speeds up the
//! dissipation of the blocks' energy during generation, which is physical there.

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// Quadratic drag of a block: F = −½ ρ_w C_d A |v| v at the centroid, and a rotational drag
/// T = −½ ρ_w C_d A R³ |ω| ω / 4 (the same law applied to a face of area A at arm R/2 … R,
/// lumped). A is the block's largest face area (an upper bound of its frontal area), R its
/// bounding radius.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct WaterDrag {
    /// Drag coefficient C_d (–). Default 1.0 (a flat plate moving face-on has ≈ 1.2).
    pub coefficient: f64,
    /// Water density ρ_w (kg/m³).
    pub water_density: f64,
}

impl WaterDrag {
    /// Drag force (N) and torque (N m) on a block of face area `area` and bounding radius
    /// `radius` moving at `v` and spinning at `omega` (world frame).
    #[inline]
    pub fn force_and_torque(
        &self,
        area: f64,
        radius: f64,
        v: &Vector3<f64>,
        omega: &Vector3<f64>,
    ) -> (Vector3<f64>, Vector3<f64>) {
        let k = 0.5 * self.water_density * self.coefficient * area;
        (-k * v.norm() * v, -0.25 * k * radius.powi(3) * omega.norm() * omega)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn terminal_speed_balances_buoyancy() {
        // A 1.1 × 1.1 × 0.2 m plate rising face-on: ½ ρ C_d A v² = (ρ_w − ρ_i) V g.
        let d = WaterDrag {
            coefficient: 1.0,
            water_density: 1010.0,
        };
        let (a, vol): (f64, f64) = (1.21, 0.242);
        let b = 90.0 * vol * 9.81;
        let v_t = (b / (0.5 * 1010.0 * a)).sqrt();
        let (f, _) = d.force_and_torque(a, 0.8, &Vector3::new(0.0, v_t, 0.0), &Vector3::zeros());
        assert!((f.y + b).abs() < 1e-9 * b);
    }
}
