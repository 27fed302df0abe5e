//! Contact between two blocks: element pairs culled by their bounding boxes, both roles of
//! SPEC §2.3 evaluated, and the contact law applied per element pair (SPEC §2.4).

use super::law::{damping_and_friction, ContactLaw};
use super::potential::{triangle_in_tetra, RoleSum};
use crate::geometry::tetra::FACE_VERTICES;
use crate::geometry::BlockShape;
use nalgebra::{Matrix3, Point3, Vector3};

/// Where a block is and how it moves, as the contact kernel needs it (world frame).
#[derive(Clone, Copy, Debug)]
pub struct BodyView<'a> {
    pub shape: &'a BlockShape,
    /// Centroid position (m).
    pub position: Vector3<f64>,
    /// Rotation matrix body → world.
    pub rotation: Matrix3<f64>,
    /// Centroid velocity (m/s).
    pub velocity: Vector3<f64>,
    /// Angular velocity (rad/s, world).
    pub omega: Vector3<f64>,
}

impl BodyView<'_> {
    #[inline]
    pub fn velocity_at(&self, r_from_centroid: &Vector3<f64>) -> Vector3<f64> {
        self.velocity + self.omega.cross(r_from_centroid)
    }
}

/// Which element faces enter the surface integrals. `Boundary` (the solver's choice) clips
/// only faces on a block's boundary; `All` clips every face of every element, which is the
/// textbook sum. Their potential forces are equal because internal faces cancel in pairs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FaceSet {
    Boundary,
    All,
}

/// Net contact action of one block pair (world frame).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PairWrench {
    /// Force on A (N); B receives −force.
    pub force: Vector3<f64>,
    /// Torque on A about its centroid (N m).
    pub torque_a: Vector3<f64>,
    /// Torque on B about its centroid (N m).
    pub torque_b: Vector3<f64>,
    /// Element pairs that exerted a force.
    pub active_element_pairs: u32,
    /// Element pairs whose bounding boxes overlapped (clipped).
    pub tested_element_pairs: u32,
}

/// Reused per-thread buffers: the vertices of each block in the other's frame.
#[derive(Default)]
pub struct PairScratch {
    a_in_b: Vec<Point3<f64>>,
    b_in_a: Vec<Point3<f64>>,
}

#[inline]
fn overlaps(amin: &Point3<f64>, amax: &Point3<f64>, bmin: &Point3<f64>, bmax: &Point3<f64>) -> bool {
    amin.x <= bmax.x && bmin.x <= amax.x && amin.y <= bmax.y && bmin.y <= amax.y && amin.z <= bmax.z && bmin.z <= amax.z
}

#[inline]
fn bounds(pts: impl Iterator<Item = Point3<f64>>) -> (Point3<f64>, Point3<f64>) {
    let mut lo = Point3::new(f64::INFINITY, f64::INFINITY, f64::INFINITY);
    let mut hi = -lo;
    for p in pts {
        lo = lo.inf(&p);
        hi = hi.sup(&p);
    }
    (lo, hi)
}

/// Faces of contactor element `e` that enter the integral, as (vertices, outward normal) in
/// the frame the vertex array `verts` is expressed in (`rot` maps the contactor's local
/// normals to that frame).
fn for_each_face(shape: &BlockShape, e: usize, faces: FaceSet, verts: &[Point3<f64>], rot: &Matrix3<f64>, mut f: impl FnMut(&[Point3<f64>; 3], &Vector3<f64>)) {
    match faces {
        FaceSet::Boundary => {
            let (s, t) = shape.tet_boundary[e];
            for b in &shape.boundary[s as usize..t as usize] {
                let tri = b.vertices.map(|i| verts[i as usize]);
                f(&tri, &(rot * b.normal));
            }
        }
        FaceSet::All => {
            let idx = shape.tet_vertices[e];
            for fv in FACE_VERTICES {
                let tri = fv.map(|k| verts[idx[k] as usize]);
                let n = (tri[1] - tri[0]).cross(&(tri[2] - tri[0])).normalize();
                f(&tri, &n);
            }
        }
    }
}

/// The contact force and torques between blocks A and B (SPEC §2.3–2.4).
///
/// For each element pair (α of A, β of B) whose boxes overlap:
///   role 1 (A's faces in β, in B's frame):  f_A += −s Σ ∫_{∂α∩β} φ_β n_α dΓ
///   role 2 (B's faces in α, in A's frame):  f_A += +s Σ ∫_{∂β∩α} φ_α n_β dΓ
/// each polygon's force acting at its φ-weighted centroid. Damping and friction are then
/// applied at the pair's φ-weighted centroid x_c with Γ_o the clipped area of both roles.
pub fn block_pair(law: &ContactLaw, a: &BodyView, b: &BodyView, faces: FaceSet, scratch: &mut PairScratch) -> PairWrench {
    let (sa, sb) = (a.shape, b.shape);
    // Frames: x_world = R x_local + c.
    let rab = b.rotation.transpose() * a.rotation; // A-local → B-local
    let tab = b.rotation.transpose() * (a.position - b.position);
    let rba = rab.transpose();
    let tba = a.rotation.transpose() * (b.position - a.position);
    scratch.a_in_b.clear();
    scratch.a_in_b.extend(sa.vertices.iter().map(|p| Point3::from(rab * p.coords + tab)));
    scratch.b_in_a.clear();
    scratch.b_in_a.extend(sb.vertices.iter().map(|p| Point3::from(rba * p.coords + tba)));
    let (a_lo, a_hi) = bounds(scratch.a_in_b.iter().cloned()); // A's box in B's frame
    let (b_lo, b_hi) = bounds(scratch.b_in_a.iter().cloned()); // B's box in A's frame
    if !overlaps(&a_lo, &a_hi, &sb.aabb_min, &sb.aabb_max) || !overlaps(&b_lo, &b_hi, &sa.aabb_min, &sa.aabb_max) {
        return PairWrench::default();
    }

    let d_ab = a.position - b.position;
    let mut out = PairWrench::default();
    for (ea, tet_a) in sa.tets.iter().enumerate() {
        let ia = sa.tet_vertices[ea];
        let (alo, ahi) = bounds(ia.iter().map(|&i| scratch.a_in_b[i as usize]));
        if !overlaps(&alo, &ahi, &sb.aabb_min, &sb.aabb_max) {
            continue;
        }
        for (eb, tet_b) in sb.tets.iter().enumerate() {
            if !overlaps(&alo, &ahi, &tet_b.aabb_min, &tet_b.aabb_max) {
                continue;
            }
            out.tested_element_pairs += 1;
            let mut role1 = RoleSum::default(); // B's frame, forces on A
            for_each_face(sa, ea, faces, &scratch.a_in_b, &rab, |tri, n| role1.add_triangle(&triangle_in_tetra(tri, tet_b), n));
            let mut role2 = RoleSum::default(); // A's frame, forces on B
            for_each_face(sb, eb, faces, &scratch.b_in_a, &rba, |tri, n| role2.add_triangle(&triangle_in_tetra(tri, tet_a), n));
            if role1.is_empty() && role2.is_empty() {
                continue;
            }
            let s = law.penalty;
            // World-frame potential forces and moments (moments about each target's centroid).
            let f1 = b.rotation * role1.phi_n * (-s); // on A
            let m1 = b.rotation * role1.phi_x_cross_n * (-s); // about c_B
            let f2 = a.rotation * role2.phi_n * (-s); // on B
            let m2 = a.rotation * role2.phi_x_cross_n * (-s); // about c_A
            let f_phi = f1 - f2;
            let weight = role1.phi + role2.phi;
            if !(weight > 0.0) {
                continue;
            }
            // x_c − c_A, from role 1 (relative to c_B) and role 2 (relative to c_A).
            let r_a = (b.rotation * role1.phi_x - d_ab * role1.phi + a.rotation * role2.phi_x) / weight;
            let r_b = r_a + d_ab;
            let v_rel = a.velocity_at(&r_a) - b.velocity_at(&r_b);
            let area = role1.area + role2.area;
            let Some(extra) = damping_and_friction(law, &f_phi, area, &v_rel) else { continue };
            out.active_element_pairs += 1;
            out.force += f_phi + extra;
            out.torque_a += m1 - d_ab.cross(&f1) - m2 + r_a.cross(&extra);
            out.torque_b += -m1 + m2 + d_ab.cross(&f2) - r_b.cross(&extra);
        }
    }
    out
}
