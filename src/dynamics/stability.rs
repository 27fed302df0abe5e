//! The critical time step of the explicit scheme, estimated from the penalty s, the damping
//! c, the element heights and the block masses (method §2.6).
//!
//! Model: a long chain of equal blocks pressed face to face through their largest faces.
//! Two faces of area A whose elements have heights h_α, h_β have contact stiffness
//! k = 4 s A (1/h_α + 1/h_β) (method §2.3) and damping coefficient C = c Γ_o ≈ 2 c A (both
//! roles' polygons cover the contact area). The chain's highest mode has
//! ω² = 4 k / m and damping ratio ζ = 4 C / (2 m ω), and the leapfrog scheme with velocity
//! damping is stable for Δt ≤ (2/ω)(√(1 + ζ²) − ζ). Against an analytic boundary of
//! potential depth h_b only the boundary's role acts, k = 4 s A / h_b; the stiffer of the
//! two contacts is used, and the smallest step over all block shapes is taken.
//!
//! Freeze bonds (method §2.7) act in parallel with the contact: a bond of stiffness k_b per
//! unit area over at most `area_ratio` of a face adds k_b × area_ratio × A to k (k_b the
//! stiffer of its normal and shear stiffness); `bond_stiffness` is that k_b × area_ratio
//! (0 without bonds).
//!
//! The chain bound covers a block squeezed between two neighbours (ω² = 2k/m) and a block
//! on a wall; denser packings and edge contacts are what the stability tests probe.

use crate::geometry::BlockShape;

/// The estimate and what set it.
#[derive(Clone, Debug, PartialEq)]
pub struct CriticalStep {
    /// Critical time step (s).
    pub dt: f64,
    /// Highest angular frequency of the model (rad/s).
    pub omega: f64,
    /// Its damping ratio (–).
    pub zeta: f64,
    /// Index of the shape that set it.
    pub shape: usize,
}

/// Critical step Δt = (2/ω)(√(1+ζ²) − ζ) of a damped oscillator mode for the leapfrog scheme.
pub fn damped_leapfrog_limit(omega: f64, zeta: f64) -> f64 {
    2.0 / omega * ((1.0 + zeta * zeta).sqrt() - zeta)
}

/// The critical time step over all shapes (see the module docs).
pub fn critical_time_step(
    shapes: &[BlockShape],
    penalty: f64,
    damping: f64,
    boundary_potential_depth: f64,
    bond_stiffness: f64,
) -> Option<CriticalStep> {
    let mut best: Option<CriticalStep> = None;
    for (i, sh) in shapes.iter().enumerate() {
        let a = sh.max_face_area();
        let h = sh.min_boundary_height();
        let inv_h = (2.0 / h).max(1.0 / boundary_potential_depth);
        let k = 4.0 * penalty * a * inv_h + bond_stiffness * a;
        let c = 2.0 * damping * a;
        let omega = (4.0 * k / sh.mass).sqrt();
        let zeta = 4.0 * c / (2.0 * sh.mass * omega);
        let dt = damped_leapfrog_limit(omega, zeta);
        if best.as_ref().is_none_or(|b| dt < b.dt) {
            best = Some(CriticalStep {
                dt,
                omega,
                zeta,
                shape: i,
            });
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reference_block_at_the_reference_penalty_allows_the_reference_steps() {
        // 1.1 × 0.2 × 1.1 m ice block, s = 1e7, c = 6e4: the reference ran 1e-4 … 2e-4 s.
        let b = BlockShape::cuboid([1.1, 0.2, 1.1], 920.0).unwrap();
        let est = critical_time_step(std::slice::from_ref(&b), 1e7, 6e4, 0.1, 0.0).unwrap();
        assert!(est.dt > 2e-4 && est.dt < 1e-3, "estimate {est:?}");
        // ω² = 4 · 8 s / (ρ h t) does not depend on the face area: check the closed form.
        let omega = (32.0f64 * 1e7 / (920.0 * 0.2 * 0.2)).sqrt();
        assert!((est.omega - omega).abs() < 1e-9 * omega);
        // A bond as stiff per unit area as the contact's k/A halves ω² … doubles it.
        let k_per_area = 4.0 * 1e7 * 2.0 / 0.2;
        let bonded = critical_time_step(&[b], 1e7, 6e4, 0.1, k_per_area).unwrap();
        assert!((bonded.omega / est.omega - 2f64.sqrt()).abs() < 1e-12);
    }
}
