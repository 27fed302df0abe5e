//! Contact between two blocks: element pairs culled by their bounding boxes, both roles of
//! SPEC §2.3 evaluated, and the contact law applied per element pair (SPEC §2.4).

use super::law::{damping_and_friction, ContactLaw};
use super::potential::{polygon_in_tetra, PositionPolygon, RoleSum, TetraScratch};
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
    /// Face–element clippings done (their bounding boxes overlapped).
    pub tested_element_pairs: u32,
}

/// Reused per-thread buffers: the vertices of each block in the other's frame, and the
/// per-element-pair sums of both roles (only the touched slots are visited and reset), and
/// the polygons the kernel cuts (never zeroed per call).
pub struct PairScratch {
    a_in_b: Vec<Point3<f64>>,
    b_in_a: Vec<Point3<f64>>,
    role1: Vec<RoleSum>,
    role2: Vec<RoleSum>,
    touched: Vec<u32>,
    polygons: TetraScratch,
    faces_buf: [PositionPolygon; 2],
}

impl Default for PairScratch {
    fn default() -> Self {
        PairScratch {
            a_in_b: Vec::new(),
            b_in_a: Vec::new(),
            role1: Vec::new(),
            role2: Vec::new(),
            touched: Vec::new(),
            polygons: TetraScratch::default(),
            faces_buf: [PositionPolygon::empty(); 2],
        }
    }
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

/// Calls `f(element, triangle, outward normal)` for every face of `shape` that enters the
/// integral, with vertices taken from `verts` (the shape's vertices in some frame) and
/// normals rotated by `rot` into that frame.
fn for_each_face(
    shape: &BlockShape,
    faces: FaceSet,
    verts: &[Point3<f64>],
    rot: &Matrix3<f64>,
    mut f: impl FnMut(usize, &[Point3<f64>; 3], &Vector3<f64>),
) {
    match faces {
        FaceSet::Boundary => {
            for b in &shape.boundary {
                let tri = b.vertices.map(|i| verts[i as usize]);
                f(b.tet as usize, &tri, &(rot * b.normal));
            }
        }
        FaceSet::All => {
            for (e, idx) in shape.tet_vertices.iter().enumerate() {
                for fv in FACE_VERTICES {
                    let tri = fv.map(|k| verts[idx[k] as usize]);
                    let n = (tri[1] - tri[0]).cross(&(tri[2] - tri[0])).normalize();
                    f(e, &tri, &n);
                }
            }
        }
    }
}

/// Clips every contactor face whose box meets the target block's box against every target
/// element whose box it meets, and adds the integrals to the element pair's slot
/// `slot(contactor element, target element)`.
#[allow(clippy::too_many_arguments)]
fn role_integrals(
    contactor: &BlockShape,
    target: &BlockShape,
    faces: FaceSet,
    verts: &[Point3<f64>],
    rot: &Matrix3<f64>,
    sums: &mut [RoleSum],
    touched: &mut Vec<u32>,
    slot: impl Fn(usize, usize) -> usize,
    other: &[RoleSum],
    polygons: &mut TetraScratch,
    faces_buf: &mut [PositionPolygon; 2],
) -> u32 {
    let mut tested = 0;
    for_each_face(contactor, faces, verts, rot, |e, tri, n| {
        let (lo, hi) = bounds(tri.iter().cloned());
        if !overlaps(&lo, &hi, &target.aabb_min, &target.aabb_max) {
            return;
        }
        // The part of the face inside the target block (its face planes), then its box.
        let (buf_a, buf_b) = faces_buf.split_at_mut(1);
        let (mut poly, mut tmp) = (&mut buf_a[0], &mut buf_b[0]);
        poly.set_triangle(tri[0].coords.into(), tri[1].coords.into(), tri[2].coords.into());
        for (pn, po) in &target.face_planes {
            let d = tri.map(|x| po - pn.dot(&x.coords));
            if d.iter().all(|&v| v <= 0.0) {
                return;
            }
            if d.iter().any(|&v| v < 0.0) {
                poly.clip_into(tmp, |v| po - (pn.x * v[0] + pn.y * v[1] + pn.z * v[2]));
                std::mem::swap(&mut poly, &mut tmp);
                if poly.is_empty() {
                    return;
                }
            }
        }
        let (lo, hi) = bounds(poly.verts[..poly.len].iter().map(|v| Point3::new(v[0], v[1], v[2])));
        for (et, tet) in target.tets.iter().enumerate() {
            if !overlaps(&lo, &hi, &tet.aabb_min, &tet.aabb_max) {
                continue;
            }
            tested += 1;
            let ig = polygon_in_tetra(poly, n, tet, polygons);
            if ig.area == 0.0 {
                continue;
            }
            let sl = slot(e, et);
            if sums[sl].is_empty() && other[sl].is_empty() {
                touched.push(sl as u32);
            }
            sums[sl].add_triangle(&ig, n);
        }
    });
    tested
}

/// The contact force and torques between blocks A and B (SPEC §2.3–2.4).
///
/// For each element pair (α of A, β of B) whose boxes overlap:
///   role 1 (A's faces in β, in B's frame):  f_A += −s Σ ∫_{∂α∩β} φ_β n_α dΓ
///   role 2 (B's faces in α, in A's frame):  f_A += +s Σ ∫_{∂β∩α} φ_α n_β dΓ
/// each polygon's force acting at its φ-weighted centroid. Damping and friction are then
/// applied at the pair's φ-weighted centroid x_c with Γ_o the clipped area of both roles.
pub fn block_pair(
    law: &ContactLaw,
    a: &BodyView,
    b: &BodyView,
    faces: FaceSet,
    scratch: &mut PairScratch,
) -> PairWrench {
    let (sa, sb) = (a.shape, b.shape);
    // Frames: x_world = R x_local + c.
    let rab = b.rotation.transpose() * a.rotation; // A-local → B-local
    let tab = b.rotation.transpose() * (a.position - b.position);
    let rba = rab.transpose();
    let tba = a.rotation.transpose() * (b.position - a.position);
    scratch.a_in_b.clear();
    scratch
        .a_in_b
        .extend(sa.vertices.iter().map(|p| Point3::from(rab * p.coords + tab)));
    scratch.b_in_a.clear();
    scratch
        .b_in_a
        .extend(sb.vertices.iter().map(|p| Point3::from(rba * p.coords + tba)));
    let (a_lo, a_hi) = bounds(scratch.a_in_b.iter().cloned()); // A's box in B's frame
    let (b_lo, b_hi) = bounds(scratch.b_in_a.iter().cloned()); // B's box in A's frame
    if !overlaps(&a_lo, &a_hi, &sb.aabb_min, &sb.aabb_max) || !overlaps(&b_lo, &b_hi, &sa.aabb_min, &sa.aabb_max) {
        return PairWrench::default();
    }

    let d_ab = a.position - b.position;
    let (na, nb) = (sa.tets.len(), sb.tets.len());
    let PairScratch {
        a_in_b,
        b_in_a,
        role1,
        role2,
        touched,
        polygons,
        faces_buf,
    } = scratch;
    if role1.len() < na * nb {
        role1.resize(na * nb, RoleSum::default());
        role2.resize(na * nb, RoleSum::default());
    }
    touched.clear();
    // Role 1: A's faces in B's elements (B's frame). Role 2: B's faces in A's elements (A's frame).
    let mut out = PairWrench::default();
    out.tested_element_pairs += role_integrals(
        sa,
        sb,
        faces,
        a_in_b,
        &rab,
        role1,
        touched,
        |ea, eb| ea * nb + eb,
        role2,
        polygons,
        faces_buf,
    );
    out.tested_element_pairs += role_integrals(
        sb,
        sa,
        faces,
        b_in_a,
        &rba,
        role2,
        touched,
        |eb, ea| ea * nb + eb,
        role1,
        polygons,
        faces_buf,
    );
    let s = law.penalty;
    for &sl in touched.iter() {
        let (r1, r2) = (
            std::mem::take(&mut role1[sl as usize]),
            std::mem::take(&mut role2[sl as usize]),
        );
        // World-frame potential forces and moments (moments about each target's centroid).
        let f1 = b.rotation * r1.phi_n * (-s); // on A
        let m1 = b.rotation * r1.phi_x_cross_n * (-s); // about c_B
        let f2 = a.rotation * r2.phi_n * (-s); // on B
        let m2 = a.rotation * r2.phi_x_cross_n * (-s); // about c_A
        let f_phi = f1 - f2;
        let weight = r1.phi + r2.phi;
        if !(weight > 0.0) {
            continue;
        }
        // x_c − c_A, from role 1 (relative to c_B) and role 2 (relative to c_A).
        let r_a = (b.rotation * r1.phi_x - d_ab * r1.phi + a.rotation * r2.phi_x) / weight;
        let r_b = r_a + d_ab;
        let v_rel = a.velocity_at(&r_a) - b.velocity_at(&r_b);
        let area = r1.area + r2.area;
        let Some(extra) = damping_and_friction(law, &f_phi, area, &v_rel) else {
            continue;
        };
        out.active_element_pairs += 1;
        out.force += f_phi + extra;
        out.torque_a += m1 - d_ab.cross(&f1) - m2 + r_a.cross(&extra);
        out.torque_b += -m1 + m2 + d_ab.cross(&f2) - r_b.cross(&extra);
    }
    out
}
