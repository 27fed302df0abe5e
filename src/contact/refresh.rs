//! The contact refresh (method §2.8, opt-in): a block pair's potential contact forces held
//! between exact evaluations and updated to first order from the pair's relative motion.
//!
//! At an exact evaluation each contacting element pair leaves an [`ElementContact`]: its
//! potential force f_φ at the contact point x_c, the couple of the distributed force about
//! x_c, its clipped area Γ_o and the stiffness ∂f_φ/∂u. The pair then holds, per element
//! pair, in B's frame: the direction n = f_φ/|f_φ|, the magnitude |f_φ|, the normal stiffness
//! k = −n·(∂f_φ/∂u)·n ≥ 0 and the material points of A and of B at x_c. At a later step,
//! with u the displacement of A's point relative to B's point,
//!
//!   f_φ = (|f_φ| − k n·u) n,   dropped when not positive (the contact never pulls),
//!
//! acting at the midpoint of the two points, with the couple scaled by the same ratio; the
//! damping and the friction are the contact law's, from the current velocities at that
//! point. The pair is evaluated exactly again as soon as any point of either block may have
//! moved by the tolerance ε relative to the other since the exact evaluation (the bound of
//! [`super::PairCache`]), after `max_steps` held steps, and at every step while it has no
//! contact (so a pair that comes into contact is found at once). Contacts that form inside
//! a held pair (a face entering) are found at the next exact evaluation, by which time they
//! are at most ε deep: the same order as the error of the update itself.

use super::law::{damping_and_friction, ContactLaw};
use super::pair::{block_pair_cached_with, BodyView, ElementContact, Frames, PairCache, PairScratch, PairWrench};
use super::potential::ExactWithGradient;
use crate::dynamics::params::ContactRefresh;
use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

/// One element pair's contact as held between exact evaluations (B's frame).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct HeldContact {
    /// The contact point at the exact evaluation as a point of A (A's frame, from c_A, m).
    point_a: Vector3<f64>,
    /// The same point as a point of B (B's frame, from c_B, m).
    point_b: Vector3<f64>,
    /// Unit direction of the potential force on A (B's frame).
    normal: Vector3<f64>,
    /// |f_φ| at the exact evaluation (N).
    force: f64,
    /// Normal stiffness k (N/m).
    stiffness: f64,
    /// The couple on A about the contact point (B's frame, N m).
    couple: Vector3<f64>,
    /// Γ_o (m²).
    area: f64,
}

/// A block pair's contacts held since its last exact evaluation.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct HeldPair {
    /// Relative pose at the exact evaluation: A-local → B-local rotation and translation,
    /// and the translation of B-local → A-local.
    rab: Matrix3<f64>,
    tab: Vector3<f64>,
    tba: Vector3<f64>,
    /// Steps held since the exact evaluation.
    steps: u32,
    contacts: Vec<HeldContact>,
}

impl HeldPair {
    /// Whether the pair holds no contact (it is then evaluated exactly at every step).
    pub fn is_empty(&self) -> bool {
        self.contacts.is_empty()
    }

    /// Refills the hold from an exact evaluation's contacts (none: the pair holds nothing).
    fn fill(&mut self, a: &BodyView, b: &BodyView, contacts: &[ElementContact]) {
        self.steps = 0;
        self.contacts.clear();
        if contacts.is_empty() {
            return; // an empty hold is never used, so its pose is not needed
        }
        let f = Frames::new(a, b);
        (self.rab, self.tab, self.tba) = (f.rab, f.tab, f.tba);
        let d_ab = a.position - b.position;
        let (rat, rbt) = (a.rotation.transpose(), b.rotation.transpose());
        for e in contacts {
            let force = e.force.norm();
            if !(force > 0.0) {
                continue;
            }
            let n = e.force / force;
            self.contacts.push(HeldContact {
                point_a: rat * e.r_a,
                point_b: rbt * (e.r_a + d_ab),
                normal: rbt * n,
                force,
                stiffness: (-n.dot(&(e.stiffness * n))).max(0.0),
                couple: rbt * e.couple,
                area: e.area,
            });
        }
    }

    /// The pair's relative rotation and translation (A-local → B-local) when the hold may
    /// stand in for an exact evaluation at the current poses: it has contacts, fewer than
    /// `max_steps` steps held, and every point of A seen from B (and of B seen from A)
    /// within the tolerance of where it was, by |ΔR p + Δt| ≤ ‖ΔR‖_F |p| + |Δt| with |p|
    /// at most the bounding radius.
    fn holds(&self, a: &BodyView, b: &BodyView, refresh: &ContactRefresh) -> Option<(Matrix3<f64>, Vector3<f64>)> {
        if self.contacts.is_empty() || self.steps >= refresh.max_steps {
            return None;
        }
        let f = Frames::new(a, b);
        let spin = (f.rab - self.rab).norm();
        let (ra, rb) = (a.shape.bounding_radius, b.shape.bounding_radius);
        let within = spin * ra + (f.tab - self.tab).norm() < refresh.tolerance
            && spin * rb + (f.tba - self.tba).norm() < refresh.tolerance;
        within.then_some((f.rab, f.tab))
    }

    /// The wrench of the held contacts at the current poses and velocities, with `rab`,
    /// `tab` the pair's relative pose. Everything is summed in B's frame (the law is
    /// independent of the frame) and turned into the world's once.
    fn wrench(
        &self,
        law: &ContactLaw,
        a: &BodyView,
        b: &BodyView,
        (rab, tab): (Matrix3<f64>, Vector3<f64>),
    ) -> PairWrench {
        let rbt = b.rotation.transpose();
        // c_A − c_B, the centroid velocities' difference and the spins, in B's frame.
        let d_ab = tab;
        let dv = rbt * (a.velocity - b.velocity);
        let (wa, wb) = (rbt * a.omega, rbt * b.omega);
        let (mut force, mut torque_a, mut torque_b) = (Vector3::zeros(), Vector3::zeros(), Vector3::zeros());
        let mut active = 0;
        for c in &self.contacts {
            // A's point now and its displacement from B's point.
            let moved = rab * c.point_a + tab;
            let u = moved - c.point_b;
            let magnitude = c.force - c.stiffness * c.normal.dot(&u);
            if !(magnitude > 0.0) {
                continue;
            }
            let r_b = (moved + c.point_b) * 0.5;
            let r_a = r_b - d_ab;
            let f_phi = c.normal * magnitude;
            let couple = c.couple * (magnitude / c.force);
            let v_rel = dv + wa.cross(&r_a) - wb.cross(&r_b);
            let Some(extra) = damping_and_friction(law, &f_phi, c.area, &v_rel) else {
                continue;
            };
            let f = f_phi + extra;
            active += 1;
            force += f;
            torque_a += r_a.cross(&f) + couple;
            torque_b += -r_b.cross(&f) - couple;
        }
        PairWrench {
            force: b.rotation * force,
            torque_a: b.rotation * torque_a,
            torque_b: b.rotation * torque_b,
            active_element_pairs: active,
            held: true,
            ..PairWrench::default()
        }
    }
}

/// The wrench of block pair A–B under the contact refresh: from the pair's hold while it
/// holds (see [`HeldPair::holds`]), otherwise the exact evaluation of
/// [`super::block_pair_cached`], which refills the hold.
pub fn block_pair_refreshed(
    law: &ContactLaw,
    a: &BodyView,
    b: &BodyView,
    cache: &mut PairCache,
    skin: f64,
    refresh: &ContactRefresh,
    scratch: &mut PairScratch,
) -> PairWrench {
    if let Some(held) = cache.held.as_mut() {
        if let Some(pose) = held.holds(a, b, refresh) {
            held.steps += 1;
            return held.wrench(law, a, b, pose);
        }
    }
    let mut contacts = std::mem::take(&mut scratch.contacts);
    contacts.clear();
    let out = block_pair_cached_with::<ExactWithGradient>(law, a, b, cache, skin, scratch, &mut |e| contacts.push(e));
    cache.held.get_or_insert_with(HeldPair::default).fill(a, b, &contacts);
    scratch.contacts = contacts;
    out
}

/// The held wrench of a hold just filled from `contacts` (tests: at the pose of the exact
/// evaluation it is the exact wrench).
pub fn held_wrench(
    law: &ContactLaw,
    a0: &BodyView,
    b0: &BodyView,
    contacts: &[ElementContact],
    a: &BodyView,
    b: &BodyView,
) -> PairWrench {
    let mut held = HeldPair::default();
    held.fill(a0, b0, contacts);
    let f = Frames::new(a, b);
    held.wrench(law, a, b, (f.rab, f.tab))
}
