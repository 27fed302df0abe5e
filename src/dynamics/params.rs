//! Every number the numerics and the physics depend on, with its default.

use serde::{Deserialize, Serialize};

/// Physical constants of the scene (method §3 Table 1).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Physics {
    /// Gravitational acceleration g (m/s²). Default 9.81.
    pub gravity: f64,
    /// Water density ρ_w (kg/m³). Default 1010.
    pub water_density: f64,
    /// Ice density ρ_i (kg/m³), the default for blocks. Default 920.
    pub ice_density: f64,
}

impl Default for Physics {
    fn default() -> Self {
        Physics {
            gravity: 9.81,
            water_density: 1010.0,
            ice_density: 920.0,
        }
    }
}

/// Numerical parameters of the native solver (the analogue of rapier's
/// `IntegrationParameters`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Numerics {
    /// Time step Δt (s). Default 1e-4 (the reference used 1e-4 … 2e-4).
    pub dt: f64,
    /// Penalty term s (N/m²), both roles evaluated (see `contact`). Default 1e7.
    pub penalty: f64,
    /// Damping constant c (N s/m³). Default 6e4 (reference range 5e4 … 8e4).
    pub damping: f64,
    /// Block–block dynamic friction μ (–). Default 0.3.
    pub friction: f64,
    /// Friction regularisation speed v_ε (m/s). Default 1e-3: a block held by friction
    /// under a tangential load F_t < μN creeps at v_ε F_t / (μN).
    pub slip_epsilon: f64,
    /// Potential depth h_b of the analytic boundaries (m). Default 0.1, which gives a block
    /// face on a boundary the stiffness of two 0.2 m blocks face to face.
    pub boundary_potential_depth: f64,
    /// Sides of the polygons that stand for circles (indenter, sheet hole). Default 64.
    pub polygon_sides: usize,
    /// Safety margin of the neighbour list (m). Default 0.05.
    pub neighbour_margin: f64,
    /// Run even when Δt exceeds the critical estimate (with a warning). Default false.
    pub allow_dt_above_estimate: bool,
    /// A block faster than this (centroid speed plus |ω| × bounding radius, m/s) means the
    /// run has gone unstable. Default 20 m/s: buoyancy alone accelerates a block at
    /// (ρ_w − ρ_i)/ρ_i g ≈ 0.96 m/s², which gives ~6 m/s after a 20 m rise without drag.
    pub max_speed: f64,
    /// The contact refresh (method §2.8). Default: off, every pair evaluated exactly at
    /// every step.
    #[serde(default, skip_serializing_if = "ContactRefresh::is_exact")]
    pub contact_refresh: ContactRefresh,
}

/// The contact refresh (method §2.8): a block pair's potential contact forces are held and
/// updated to first order from its relative motion until some point of either block may
/// have moved by `tolerance` relative to the other, or for at most `max_steps` steps.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ContactRefresh {
    /// ε (m); 0 evaluates every pair exactly at every step (the default).
    pub tolerance: f64,
    /// The most consecutive steps a pair's contacts are held (≥ 1). Default 20.
    pub max_steps: u32,
}

impl Default for ContactRefresh {
    fn default() -> Self {
        ContactRefresh {
            tolerance: 0.0,
            max_steps: 20,
        }
    }
}

impl ContactRefresh {
    /// Whether every pair is evaluated exactly at every step.
    pub fn is_exact(&self) -> bool {
        !(self.tolerance > 0.0)
    }
}

impl Default for Numerics {
    fn default() -> Self {
        Numerics {
            dt: 1e-4,
            penalty: 1e7,
            damping: 6e4,
            friction: 0.3,
            slip_epsilon: 1e-3,
            boundary_potential_depth: 0.1,
            polygon_sides: 64,
            neighbour_margin: 0.05,
            allow_dt_above_estimate: false,
            max_speed: 20.0,
            contact_refresh: ContactRefresh::default(),
        }
    }
}
