//! The contact law on one contacting element pair (method §2.4): viscous damping on the
//! clipped area, no tension, regularised dynamic Coulomb friction.

use nalgebra::Vector3;

/// Constants of the contact law.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactLaw {
    /// Penalty term s (N/m²).
    pub penalty: f64,
    /// Damping constant c (N s/m³).
    pub damping: f64,
    /// Dynamic Coulomb friction coefficient μ (–).
    pub friction: f64,
    /// Friction regularisation speed v_ε (m/s): below it the friction force grows linearly
    /// with the slip speed instead of jumping to μN.
    pub slip_epsilon: f64,
}

/// The force the law adds to the potential force `f_phi` on body A:
///
///   n = f_φ/|f_φ|,  v_n = v_r·n,  N = |f_φ| − c Γ_o v_n,
///   f_extra = −c Γ_o v_n n − μ N v_t / max(|v_t|, v_ε),   v_t = v_r − v_n n,
///
/// so that the total on A is N n + f_μ. Returns `None` when N ≤ 0: the pair then exerts no
/// force at all (the reference's rule "zero if |f_φ| − |f_v| < 0", implemented as its stated
/// intent: the contact never pulls). `v_rel` = v_A(x_c) − v_B(x_c), `area` = Γ_o (m²).
#[inline]
pub fn damping_and_friction(
    law: &ContactLaw,
    f_phi: &Vector3<f64>,
    area: f64,
    v_rel: &Vector3<f64>,
) -> Option<Vector3<f64>> {
    let f = f_phi.norm();
    if !(f > 0.0) {
        return None;
    }
    let n = f_phi / f;
    let v_n = v_rel.dot(&n);
    let damp = law.damping * area * v_n;
    let normal = f - damp;
    if normal <= 0.0 {
        return None;
    }
    let mut extra = -damp * n;
    if law.friction > 0.0 {
        let v_t = v_rel - v_n * n;
        let speed = v_t.norm();
        extra -= v_t * (law.friction * normal / speed.max(law.slip_epsilon));
    }
    Some(extra)
}

#[cfg(test)]
mod tests {
    use super::*;

    const LAW: ContactLaw = ContactLaw {
        penalty: 1e7,
        damping: 6e4,
        friction: 0.3,
        slip_epsilon: 1e-3,
    };

    #[test]
    fn separating_fast_enough_gives_no_tension() {
        let f = Vector3::new(0.0, 100.0, 0.0);
        // c Γ v_n = 6e4 · 0.01 · 0.2 = 120 N > 100 N: the pair would pull, so it is dropped.
        assert!(damping_and_friction(&LAW, &f, 0.01, &Vector3::new(0.0, 0.2, 0.0)).is_none());
        let e = damping_and_friction(&LAW, &f, 0.01, &Vector3::new(0.0, 0.1, 0.0)).unwrap();
        assert!(((f + e).y - 40.0).abs() < 1e-12);
    }

    #[test]
    fn friction_opposes_slip_with_mu_times_normal() {
        let f = Vector3::new(0.0, 100.0, 0.0);
        let e = damping_and_friction(&LAW, &f, 0.0, &Vector3::new(0.5, 0.0, 0.0)).unwrap();
        assert!((e.x + 30.0).abs() < 1e-12 && e.y.abs() < 1e-12);
        // Below v_ε the force is proportional to the slip speed.
        let e = damping_and_friction(&LAW, &f, 0.0, &Vector3::new(0.0, 0.0, 0.5e-3)).unwrap();
        assert!((e.z + 15.0).abs() < 1e-12);
    }
}
