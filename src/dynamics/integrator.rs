//! Explicit time stepping of rigid bodies: kick–drift–kick leapfrog (velocity Verlet) for
//! translation and angular momentum, and a symmetric splitting of the free rotation for
//! the orientation (method §2.6).
//!
//! The free rotation of a rigid body, H = Σ L_i² / (2 I_i) in principal axes, is split into
//! three exactly solvable rotations about the principal axes, composed symmetrically
//! x(Δt/2) y(Δt/2) z(Δt) y(Δt/2) x(Δt/2) (Dullweber, Leimkuhler & McLachlan 1997). Each
//! sub-flow keeps the world angular momentum, so a torque-free body keeps L to round-off;
//! the scheme is symplectic and time-reversible, so its energy error stays bounded and
//! O(Δt²). The gyroscopic terms (ω × I ω) are carried exactly by the sub-flows.

use super::state::Bodies;
use nalgebra::{Matrix3, Unit, UnitQuaternion, Vector3};
use rayon::prelude::*;

/// v += F/m h and L += T h for every block (one half kick with h = Δt/2).
pub fn kick(bodies: &mut Bodies, force: &[Vector3<f64>], torque: &[Vector3<f64>], h: f64) {
    for j in 0..bodies.len() {
        bodies.velocity[j] += force[j] * (h / bodies.mass[j]);
        bodies.angular_momentum[j] += torque[j] * h;
    }
}

/// x += v Δt, and the free-rotation splitting over Δt for every block; on the thread pool
/// when `parallel` (each block alone, so the result is the same).
pub fn drift(bodies: &mut Bodies, dt: f64, parallel: bool) {
    let Bodies {
        position,
        orientation,
        rotation,
        velocity,
        angular_momentum,
        inertia,
        ..
    } = bodies;
    if parallel {
        let motion = velocity
            .par_iter()
            .zip(angular_momentum.par_iter().zip(inertia.par_iter()));
        let pose = position
            .par_iter_mut()
            .zip(orientation.par_iter_mut().zip(rotation.par_iter_mut()));
        pose.zip(motion)
            .for_each(|((x, (q, r)), (v, (l, i)))| drift_block(x, q, r, v, l, i, dt));
    } else {
        let motion = velocity.iter().zip(angular_momentum.iter().zip(inertia.iter()));
        let pose = position.iter_mut().zip(orientation.iter_mut().zip(rotation.iter_mut()));
        pose.zip(motion)
            .for_each(|((x, (q, r)), (v, (l, i)))| drift_block(x, q, r, v, l, i, dt));
    }
}

/// One block's drift: position x, orientation q and its matrix r, from velocity v, world
/// angular momentum l and principal moments i.
#[inline]
fn drift_block(
    x: &mut Vector3<f64>,
    q: &mut UnitQuaternion<f64>,
    r: &mut Matrix3<f64>,
    v: &Vector3<f64>,
    l: &Vector3<f64>,
    i: &Vector3<f64>,
    dt: f64,
) {
    *x += v * dt;
    *q = free_rotation(q, l, i, dt);
    *r = q.to_rotation_matrix().into_inner();
}

/// Orientation after a torque-free rotation of duration `dt` with world angular momentum
/// `l` and principal moments `inertia` (symmetric principal-axis splitting).
pub fn free_rotation(
    q: &UnitQuaternion<f64>,
    l: &Vector3<f64>,
    inertia: &Vector3<f64>,
    dt: f64,
) -> UnitQuaternion<f64> {
    let mut q = *q;
    let mut lb = q.inverse_transform_vector(l);
    for (axis, frac) in [(0, 0.5), (1, 0.5), (2, 1.0), (1, 0.5), (0, 0.5)] {
        let angle = lb[axis] / inertia[axis] * dt * frac;
        if angle == 0.0 {
            continue;
        }
        let e = Unit::new_unchecked(Vector3::ith(axis, 1.0));
        let r = UnitQuaternion::from_axis_angle(&e, angle);
        q *= r;
        lb = r.inverse_transform_vector(&lb);
    }
    q.renormalize();
    q
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn symmetric_top_precesses_at_the_analytic_rate() {
        // Axisymmetric body (I1 = I2 = a, I3 = c): ω_body precesses about e3 at
        // Ω = (c − a)/a · ω3, exactly reproduced by the split since x and y flows commute
        // with the z flow only up to the split error: check to O(Δt²) after one period.
        let (a, c) = (2.0, 3.0);
        let inertia = Vector3::new(a, a, c);
        let w0 = Vector3::new(0.3, 0.0, 2.0);
        let l_body = Vector3::new(a * w0.x, a * w0.y, c * w0.z);
        let mut q = UnitQuaternion::identity();
        let l_world = l_body;
        let omega_p = (c - a) / a * w0.z;
        let period = 2.0 * std::f64::consts::PI / omega_p;
        let n = 4000;
        let dt = period / n as f64;
        for _ in 0..n {
            q = free_rotation(&q, &l_world, &inertia, dt);
        }
        let lb = q.inverse_transform_vector(&l_world);
        // After one precession period the body-frame L is back where it started.
        let err = (lb - l_body).norm() / l_body.norm();
        // Split error per period ~ (ω Δt)²: ω ≈ 3 rad/s, Δt ≈ 2.6e-3 s → ~1e-4 relative at most.
        assert!(err < 1e-4, "relative body-frame L error {err}");
    }
}
