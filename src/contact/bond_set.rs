//! The freeze bonds of a world (method §2.7): one bond per bonded block pair, anchored in
//! both blocks at the patch's centroid with the patch's frame, and what each transmits at
//! the blocks' current poses. The law itself is [`super::bond`]; this is its kinematics.
//!
//! A bond formed at the patch centroid x₀ with patch frame P₀ = [n t₁ t₂] keeps x₀ and P₀ in
//! each block's body frame. At poses (c_A, R_A), (c_B, R_B) the anchors are p_A = c_A + R_A a_A
//! and p_B = c_B + R_B a_B, the patch frames P_A = R_A F_A and P_B = R_B F_B. The motion of B
//! against A is the displacement u = P_Aᵀ (p_B − p_A) and the rotation vector θ of P_Aᵀ P_B,
//! both in A's patch frame. The force F and moment M on B act at the anchors' midpoint m;
//! A receives −F and −M there, so momentum and angular momentum are exchanged exactly.

use super::bond::{BondLaw, BondMotion, BondPatch, BondResponse, FailureMode};
use nalgebra::{Point3, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

/// A bond's state: intact (possibly damaged by softening), or broken for good.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum BondState {
    Intact { damage: f64 },
    Broken { mode: FailureMode, time: f64 },
}

/// What a bond holds a block to.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum BondEnd {
    Block(u32),
    /// A fixed boundary (its index in the world's boundaries), whose frame is the world's.
    Boundary(u32),
}

/// One freeze bond between block `a` and `b` (a block of higher index, or a boundary).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Bond {
    pub a: u32,
    pub b: BondEnd,
    /// The patch centroid in A's and B's body frames (m); for a boundary, B's is the world point.
    pub anchor_a: [f64; 3],
    pub anchor_b: [f64; 3],
    /// The patch frame [n t₁ t₂] in A's and in B's body frame, as quaternions [w, x, y, z].
    pub frame_a: [f64; 4],
    pub frame_b: [f64; 4],
    pub patch: BondPatch,
    pub state: BondState,
}

/// A block's pose as the bond kinematics needs it.
#[derive(Clone, Copy, Debug)]
pub struct Pose {
    pub position: Vector3<f64>,
    pub orientation: UnitQuaternion<f64>,
}

impl Pose {
    /// The fixed frame of a boundary (the world's).
    pub const WORLD: Pose = Pose {
        position: Vector3::new(0.0, 0.0, 0.0),
        orientation: UnitQuaternion::new_unchecked(nalgebra::Quaternion::new(1.0, 0.0, 0.0, 0.0)),
    };
}

/// What one bond does at the current poses: the force on B (A gets −force), the torques on
/// A and B about their centroids (N, N m, world), and the law's response.
#[derive(Clone, Copy, Debug)]
pub struct BondWrench {
    pub force_b: Vector3<f64>,
    pub torque_a: Vector3<f64>,
    pub torque_b: Vector3<f64>,
    pub response: BondResponse,
}

fn quat(q: [f64; 4]) -> UnitQuaternion<f64> {
    UnitQuaternion::new_unchecked(nalgebra::Quaternion::new(q[0], q[1], q[2], q[3]))
}

fn quat_array(q: &UnitQuaternion<f64>) -> [f64; 4] {
    [q.w, q.i, q.j, q.k]
}

impl Bond {
    /// A bond formed now at world point `centroid` with world patch frame `frame` (columns
    /// n, t₁, t₂) between blocks at poses `pa` and `pb`.
    pub fn new(
        a: u32,
        b: BondEnd,
        (pa, pb): (&Pose, &Pose),
        centroid: &Point3<f64>,
        frame: &UnitQuaternion<f64>,
        patch: &BondPatch,
    ) -> Bond {
        let local = |p: &Pose| p.orientation.inverse_transform_vector(&(centroid.coords - p.position));
        let frame_in = |p: &Pose| p.orientation.inverse() * frame;
        Bond {
            a,
            b,
            anchor_a: local(pa).into(),
            anchor_b: local(pb).into(),
            frame_a: quat_array(&frame_in(pa)),
            frame_b: quat_array(&frame_in(pb)),
            patch: patch.clone(),
            state: BondState::Intact { damage: 0.0 },
        }
    }

    /// The motion of B against A since the bond formed, the anchors' midpoint, and A's
    /// patch frame, at poses `pa`, `pb` (see the module docs).
    pub fn motion(&self, pa: &Pose, pb: &Pose) -> (BondMotion, Point3<f64>, UnitQuaternion<f64>) {
        let p_a = pa.position + pa.orientation * Vector3::from(self.anchor_a);
        let p_b = pb.position + pb.orientation * Vector3::from(self.anchor_b);
        let frame_a = pa.orientation * quat(self.frame_a);
        let frame_b = pb.orientation * quat(self.frame_b);
        let rotation = (frame_a.inverse() * frame_b).scaled_axis();
        let displacement = frame_a.inverse_transform_vector(&(p_b - p_a));
        (
            BondMotion {
                displacement,
                rotation,
                contact_pressure: 0.0,
            },
            Point3::from(0.5 * (p_a + p_b)),
            frame_a,
        )
    }

    /// The bond's wrench at poses `pa`, `pb` under `law`, with `contact_force_a` the force
    /// of the blocks' contact on A (N, world), whose compression across the patch enters the
    /// shear strength (see `bond`). None for a broken bond.
    pub fn wrench(&self, law: &BondLaw, pa: &Pose, pb: &Pose, contact_force_a: &Vector3<f64>) -> Option<BondWrench> {
        let BondState::Intact { damage } = self.state else {
            return None;
        };
        let (mut m, mid, frame) = self.motion(pa, pb);
        // A is pushed away from B (along −n) when the contact presses.
        let normal = frame * Vector3::x();
        m.contact_pressure = (-contact_force_a.dot(&normal)).max(0.0) / self.patch.area;
        let response = law.respond(&self.patch, &m, damage);
        let force_b = frame * response.force;
        let moment_b = frame * response.moment;
        Some(BondWrench {
            force_b,
            torque_a: (mid.coords - pa.position).cross(&-force_b) - moment_b,
            torque_b: (mid.coords - pb.position).cross(&force_b) + moment_b,
            response,
        })
    }

    pub fn is_intact(&self) -> bool {
        matches!(self.state, BondState::Intact { .. })
    }
}

/// How the contacts of a world freeze into bonds (the scenario's `[bonds]`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Freezing {
    pub law: BondLaw,
    /// A_b over the contact patch's area (–), in (0, 1].
    pub area_ratio: f64,
    /// The patch of a touching pair covers their surfaces within this gap of each other (m;
    /// 0: only where they overlap).
    pub gap: f64,
    /// The share of contacts that bond (–), in [0, 1]; which ones is drawn from `seed`.
    pub fraction: f64,
    pub seed: u64,
    /// Bond the blocks touching the sheet's underside to it, too.
    pub to_sheet: bool,
}

/// k_s / k_n by default: G/E = 1/(2(1 + ν)) of ice (ν ≈ 0.3: 0.38), rounded.
pub const SHEAR_TO_NORMAL_STIFFNESS: f64 = 0.4;

impl Default for Freezing {
    /// The defaults of `[bonds]` (docs/scenario.md says where each comes from):
    /// c = σ_t = 4 kPa and φ_b = 25°, the Mohr–Coulomb fit to brittle freeze-bond failures of
    /// saline model ice in direct shear (σ_t has no measurement of its own); k_n = 1e9 N/m³,
    /// about the stiffness per unit area of the default penalty contact between 0.2 m blocks
    /// (4 s (2/h), s = 1e7 N/m², h ≈ 0.1 m), so that bonding keeps the rubble's stiffness in
    /// compression of the same order and Δt within the critical estimate; k_s = 0.4 k_n;
    /// area ratio 0.33, as freeze bonds found in ridges are about a third of a block's length;
    /// every contact bonds (seed 1); brittle; not to the sheet.
    fn default() -> Self {
        Freezing {
            law: BondLaw {
                normal_stiffness: 1e9,
                shear_stiffness: SHEAR_TO_NORMAL_STIFFNESS * 1e9,
                tensile_strength: 4e3,
                cohesion: 4e3,
                friction_angle: 25f64.to_radians(),
                softening_energy: None,
            },
            area_ratio: 0.33,
            gap: 0.0,
            fraction: 1.0,
            seed: 1,
            to_sheet: false,
        }
    }
}

/// The bonds of a world and the law they follow.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BondSet {
    pub law: SavedLaw,
    /// The `area_ratio` they were made with (bounds a bond's stiffness for the critical step).
    pub area_ratio: f64,
    /// When they formed (s).
    pub formed_at_s: f64,
    pub bonds: Vec<Bond>,
}

/// [`BondLaw`] as saved.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SavedLaw {
    pub normal_stiffness_n_m3: f64,
    pub shear_stiffness_n_m3: f64,
    pub tensile_strength_pa: f64,
    pub cohesion_pa: f64,
    pub friction_angle_rad: f64,
    pub softening_energy_j_m2: Option<f64>,
}

impl From<&BondLaw> for SavedLaw {
    fn from(l: &BondLaw) -> Self {
        SavedLaw {
            normal_stiffness_n_m3: l.normal_stiffness,
            shear_stiffness_n_m3: l.shear_stiffness,
            tensile_strength_pa: l.tensile_strength,
            cohesion_pa: l.cohesion,
            friction_angle_rad: l.friction_angle,
            softening_energy_j_m2: l.softening_energy,
        }
    }
}

impl SavedLaw {
    pub fn law(&self) -> BondLaw {
        BondLaw {
            normal_stiffness: self.normal_stiffness_n_m3,
            shear_stiffness: self.shear_stiffness_n_m3,
            tensile_strength: self.tensile_strength_pa,
            cohesion: self.cohesion_pa,
            friction_angle: self.friction_angle_rad,
            softening_energy: self.softening_energy_j_m2,
        }
    }
}

/// Counts of a bond set by state.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct BondCounts {
    pub intact: usize,
    /// Intact with some damage (softening under way).
    pub damaged: usize,
    pub broken_tension: usize,
    pub broken_shear: usize,
}

impl BondSet {
    /// The stiffness per unit face area a bond can add to a contact (N/m³; see
    /// `dynamics::stability`).
    pub fn stiffness_bound(&self) -> f64 {
        self.law.normal_stiffness_n_m3.max(self.law.shear_stiffness_n_m3) * self.area_ratio
    }

    pub fn counts(&self) -> BondCounts {
        let mut c = BondCounts::default();
        for b in &self.bonds {
            match b.state {
                BondState::Intact { damage } => {
                    c.intact += 1;
                    c.damaged += (damage > 0.0) as usize;
                }
                BondState::Broken {
                    mode: FailureMode::Tension,
                    ..
                } => c.broken_tension += 1,
                BondState::Broken {
                    mode: FailureMode::Shear,
                    ..
                } => c.broken_shear += 1,
            }
        }
        c
    }
}
