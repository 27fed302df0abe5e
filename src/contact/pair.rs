//! Contact between two blocks: element pairs culled by their bounding boxes, both roles of
//! method §2.3 evaluated, and the contact law applied per element pair (method §2.4).

use super::law::{damping_and_friction, ContactLaw};
use super::potential::{Exact, KernelScratch, RoleSum};
use crate::geometry::clip::{Polygon, PolygonIntegrals, PositionPolygon};
use crate::geometry::tetra::FACE_VERTICES;
use crate::geometry::{BlockShape, Tetra};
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
    /// Whether every face of the pair was searched: [`block_pair`] once the blocks' boxes
    /// meet, [`block_pair_cached`] when its cache was stale.
    pub searched: bool,
    /// Whether the wrench comes from the pair's held contacts (the contact refresh) rather
    /// than an exact evaluation.
    pub held: bool,
}

/// Reused per-thread buffers: the vertices of each block in the other's frame, and the
/// per-element-pair sums of both roles (only the touched slots are visited and reset), and
/// the polygons the kernel cuts (never zeroed per call).
#[derive(Default)]
pub struct PairScratch {
    buffers: RoleBuffers,
    kernel: KernelScratch,
    /// The element contacts of an exact evaluation under the contact refresh.
    pub(crate) contacts: Vec<ElementContact>,
}

/// The buffers of [`PairScratch`] that do not depend on the kernel.
struct RoleBuffers {
    a_in_b: Vec<Point3<f64>>,
    b_in_a: Vec<Point3<f64>>,
    role1: Vec<RoleSum>,
    role2: Vec<RoleSum>,
    /// Σ n ⊗ ∫∇φ dΓ of each role's element pairs, filled only by a kernel with gradients.
    stiff1: Vec<Matrix3<f64>>,
    stiff2: Vec<Matrix3<f64>>,
    touched: Vec<u32>,
    faces_buf: [PositionPolygon; 2],
}

impl Default for RoleBuffers {
    fn default() -> Self {
        RoleBuffers {
            a_in_b: Vec::new(),
            b_in_a: Vec::new(),
            role1: Vec::new(),
            role2: Vec::new(),
            stiff1: Vec::new(),
            stiff2: Vec::new(),
            touched: Vec::new(),
            faces_buf: [PositionPolygon::empty(); 2],
        }
    }
}

#[inline]
pub(crate) fn overlaps(amin: &Point3<f64>, amax: &Point3<f64>, bmin: &Point3<f64>, bmax: &Point3<f64>) -> bool {
    amin.x <= bmax.x && bmin.x <= amax.x && amin.y <= bmax.y && bmin.y <= amax.y && amin.z <= bmax.z && bmin.z <= amax.z
}

#[inline]
pub(crate) fn polygon_bounds(pts: impl Iterator<Item = Point3<f64>>) -> (Point3<f64>, Point3<f64>) {
    let mut lo = Point3::new(f64::INFINITY, f64::INFINITY, f64::INFINITY);
    let mut hi = -lo;
    for p in pts {
        lo = lo.inf(&p);
        hi = hi.sup(&p);
    }
    (lo, hi)
}

/// The number of faces of `shape` that enter the integral.
fn face_count(shape: &BlockShape, faces: FaceSet) -> usize {
    match faces {
        FaceSet::Boundary => shape.boundary.len(),
        FaceSet::All => 4 * shape.tets.len(),
    }
}

/// Face `f` of `shape` in the integral: its element, its triangle with vertices taken from
/// `verts` (the shape's vertices in some frame) and its outward normal rotated by `rot` into
/// that frame.
#[inline]
fn face(
    shape: &BlockShape,
    faces: FaceSet,
    f: usize,
    verts: &[Point3<f64>],
    rot: &Matrix3<f64>,
) -> (usize, [Point3<f64>; 3], Vector3<f64>) {
    match faces {
        FaceSet::Boundary => {
            let b = &shape.boundary[f];
            (b.tet as usize, b.vertices.map(|i| verts[i as usize]), rot * b.normal)
        }
        FaceSet::All => {
            let (e, k) = (f / 4, f % 4);
            let idx = &shape.tet_vertices[e];
            let tri = FACE_VERTICES[k].map(|m| verts[idx[m] as usize]);
            let n = (tri[1] - tri[0]).cross(&(tri[2] - tri[0])).normalize();
            (e, tri, n)
        }
    }
}

/// A contactor face the kernel clips, with the target's face planes that may cut it and the
/// target elements that may hold part of it: bit i of `planes` (`elements`) set means plane
/// (element) i is visited; indices from 64 on are always visited.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct FaceCandidate {
    pub face: u32,
    pub planes: u64,
    pub elements: u64,
}

impl FaceCandidate {
    /// A face with every plane and element visited (the full search).
    pub fn every(face: usize) -> Self {
        FaceCandidate {
            face: face as u32,
            planes: u64::MAX,
            elements: u64::MAX,
        }
    }
}

/// The indices below `count` that `mask` visits (bit i set, or i ≥ 64), in increasing
/// order: the set bits one by one, then every index from 64 on, so that a loop over them
/// does not test each index in turn.
#[inline]
pub(crate) fn visited(mask: u64, count: usize) -> impl Iterator<Item = usize> {
    let low = if count >= 64 {
        mask
    } else {
        mask & ((1u64 << count) - 1)
    };
    let bits = std::iter::successors((low != 0).then_some(low), |&m| {
        let rest = m & (m - 1);
        (rest != 0).then_some(rest)
    });
    bits.map(|m| m.trailing_zeros() as usize).chain(64..count.max(64))
}

/// Which of the target's planes and elements a contactor triangle `tri` (target frame) may
/// reach when each of its points moves by less than `skin` (m); `None` when it can reach
/// none. A point of the triangle that is inside the target after the move was, before it,
/// in Q = the triangle cut by the target's face planes each pushed out by the skin; so the
/// part clipped after the move lies within the skin of Q. Every test bounds a linear function
/// over a convex polygon by its vertices: the distance d = o − n·x to a face plane (|n| = 1,
/// so a move of ε changes d by at most ε) and the barycentric λ_m of an element
/// (|∇λ_m| = 1/h_m). A face with Q empty reaches nothing; a plane the triangle clears by more
/// than the skin on its inner side cuts nothing (the kernel tests planes on the triangle); an
/// element with λ_m < −skin/h_m at every vertex of Q for some m holds nothing.
fn face_candidate(
    tri: &[Point3<f64>; 3],
    target: &BlockShape,
    skin: f64,
    buf: &mut [PositionPolygon; 2],
) -> Option<(u64, u64)> {
    let (lo, hi) = polygon_bounds(tri.iter().cloned());
    for k in 0..3 {
        if lo[k] > target.aabb_max[k] + skin || hi[k] < target.aabb_min[k] - skin {
            return None;
        }
    }
    let (buf_a, buf_b) = buf.split_at_mut(1);
    let (mut q, mut tmp) = (&mut buf_a[0], &mut buf_b[0]);
    q.set_triangle(tri[0].coords.into(), tri[1].coords.into(), tri[2].coords.into());
    let mut planes = 0u64;
    for (p, (pn, po)) in target.face_planes.iter().enumerate() {
        let d = tri.map(|x| po - pn.dot(&x.coords));
        if d.iter().all(|&v| v < -skin) {
            return None;
        }
        if p < 64 && d.iter().any(|&v| v <= skin) {
            planes |= 1 << p;
        }
        if d.iter().any(|&v| v < -skin) {
            q.clip_into(tmp, |v| po + skin - (pn.x * v[0] + pn.y * v[1] + pn.z * v[2]));
            std::mem::swap(&mut q, &mut tmp);
            if q.is_empty() {
                return None;
            }
        }
    }
    let q = &q.verts[..q.len];
    let mut elements = 0u64;
    for (e, tet) in target.tets.iter().enumerate().take(64) {
        let clear = (0..4).any(|m| {
            let r = &tet.lambda_rows[m];
            q.iter()
                .all(|v| r[0] * v[0] + r[1] * v[1] + r[2] * v[2] + r[3] < -skin / tet.heights[m])
        });
        if !clear {
            elements |= 1 << e;
        }
    }
    if elements == 0 && target.tets.len() <= 64 {
        return None;
    }
    Some((planes, elements))
}

/// How a contactor face is integrated against a target block: cut to the target's face
/// planes that the candidate visits, then clipped against each element it visits whose box
/// meets the cut face. [`super::potential::Exact`] is the kernel of every run;
/// [`super::reference::Reference`] the evaluation it is held to.
pub trait FaceKernel {
    /// Polygons reused from face to face.
    type Scratch: Default;
    /// Whether `emit` is given ∫ ∇φ dΓ of each polygon (otherwise zero).
    const GRADIENT: bool = false;

    /// Calls `emit(element, integrals, ∫ ∇φ dΓ)` for each target element holding part of
    /// face `tri` (target frame, outward unit normal `n`) and returns the face–element
    /// clippings done.
    fn face_in_block(
        tri: &[Point3<f64>; 3],
        n: &Vector3<f64>,
        target: &BlockShape,
        c: &FaceCandidate,
        scratch: &mut Self::Scratch,
        emit: &mut impl FnMut(usize, &PolygonIntegrals, &Vector3<f64>),
    ) -> u32;
}

/// The part of face `tri` (target frame) inside the target block's face planes that `c`
/// visits: `start`, the face in the kernel's own coordinates, clipped in `bufs` by each plane,
/// whose distance o − n·x at a polygon vertex `distance(plane, d, vertex)` gives (`d`: the
/// distances at the face's corners). `None` when nothing of the face is inside.
pub(crate) fn cut_to_block<'a, const N: usize>(
    tri: &[Point3<f64>; 3],
    target: &BlockShape,
    c: &FaceCandidate,
    bufs: &'a mut [Polygon<N, 16>; 2],
    start: [[f64; N]; 3],
    distance: impl Fn(&(Vector3<f64>, f64), &[f64; 3], &[f64; N]) -> f64,
) -> Option<&'a Polygon<N, 16>> {
    let (buf_a, buf_b) = bufs.split_at_mut(1);
    let (mut poly, mut tmp) = (&mut buf_a[0], &mut buf_b[0]);
    poly.set_triangle(start[0], start[1], start[2]);
    for p in visited(c.planes, target.face_planes.len()) {
        let plane = &target.face_planes[p];
        let (pn, po) = plane;
        let d = tri.map(|x| po - pn.dot(&x.coords));
        if d.iter().all(|&v| v <= 0.0) {
            return None;
        }
        if d.iter().any(|&v| v < 0.0) {
            poly.clip_into(tmp, |v| distance(plane, &d, v));
            std::mem::swap(&mut poly, &mut tmp);
            if poly.is_empty() {
                return None;
            }
        }
    }
    Some(poly)
}

/// Calls `clip` on each target element that `c` visits and whose box meets the box
/// `lo`–`hi` of the cut face, and `emit(element, integrals)` for each non-empty result;
/// returns the face–element clippings done.
pub(crate) fn over_elements(
    target: &BlockShape,
    c: &FaceCandidate,
    (lo, hi): (Point3<f64>, Point3<f64>),
    emit: &mut impl FnMut(usize, &PolygonIntegrals),
    mut clip: impl FnMut(&Tetra) -> PolygonIntegrals,
) -> u32 {
    let mut tested = 0;
    for et in visited(c.elements, target.tets.len()) {
        let tet = &target.tets[et];
        if !overlaps(&lo, &hi, &tet.aabb_min, &tet.aabb_max) {
            continue;
        }
        tested += 1;
        let ig = clip(tet);
        if ig.area != 0.0 {
            emit(et, &ig);
        }
    }
    tested
}

/// Integrates every candidate contactor face whose box meets the target block's box with
/// kernel `K`, and adds the integrals to the element pair's slot `slot(contactor element,
/// target element)`; with a kernel that gives gradients, also n ⊗ ∫∇φ dΓ to `stiff`.
#[allow(clippy::too_many_arguments)]
fn role_integrals<K: FaceKernel>(
    contactor: &BlockShape,
    target: &BlockShape,
    faces: FaceSet,
    candidates: impl Iterator<Item = FaceCandidate>,
    verts: &[Point3<f64>],
    rot: &Matrix3<f64>,
    sums: &mut [RoleSum],
    stiff: &mut [Matrix3<f64>],
    touched: &mut Vec<u32>,
    slot: impl Fn(usize, usize) -> usize,
    other: &[RoleSum],
    kernel: &mut K::Scratch,
) -> u32 {
    let mut tested = 0;
    for c in candidates {
        let (e, tri, n) = face(contactor, faces, c.face as usize, verts, rot);
        let (lo, hi) = polygon_bounds(tri.iter().cloned());
        if !overlaps(&lo, &hi, &target.aabb_min, &target.aabb_max) {
            continue;
        }
        tested += K::face_in_block(&tri, &n, target, &c, kernel, &mut |et, ig, grad| {
            let sl = slot(e, et);
            if sums[sl].is_empty() && other[sl].is_empty() {
                touched.push(sl as u32);
            }
            sums[sl].add_triangle(ig, &n);
            if K::GRADIENT {
                stiff[sl] += n * grad.transpose();
            }
        });
    }
    tested
}

/// What a full search of a block pair found: the faces of each role that may touch while the
/// pose of each block relative to the other stays within `skin` of the pose searched at.
/// Evaluating the pair from it gives bitwise the same wrench as the full search, because the
/// faces, planes and elements it leaves out are those that provably add nothing, and the rest
/// are visited in the same order with the same arithmetic.
#[derive(Clone, Debug, Default)]
pub struct PairCache {
    /// Relative pose at the search: A-local → B-local rotation and translation, and the
    /// translation of B-local → A-local; `None` before the first search.
    pose: Option<(Matrix3<f64>, Vector3<f64>, Vector3<f64>)>,
    skin: f64,
    /// Role 1 (A's faces in B) and role 2 (B's faces in A).
    roles: [Vec<FaceCandidate>; 2],
    /// The pair's contacts held under the contact refresh (`None` without it).
    pub(crate) held: Option<super::refresh::HeldPair>,
}

impl PairCache {
    /// Whether every vertex of A seen from B, and of B seen from A, is within the skin of
    /// where it was at the search: |ΔR p + Δt| ≤ ‖ΔR‖_F |p| + |Δt|, with |p| at most the
    /// bounding radius. 1e-9 m of the skin is kept back for rounding.
    fn holds(&self, rab: &Matrix3<f64>, tab: &Vector3<f64>, tba: &Vector3<f64>, ra: f64, rb: f64) -> bool {
        let Some((r0, ta0, tb0)) = &self.pose else {
            return false;
        };
        let spin = (rab - r0).norm();
        let room = self.skin - 1e-9;
        spin * ra + (tab - ta0).norm() < room && spin * rb + (tba - tb0).norm() < room
    }
}

/// The contact force and torques between blocks A and B (method §2.3–2.4).
///
/// For each element pair (α of A, β of B) whose boxes overlap:
///   role 1 (A's faces in β, in B's frame):  f_A += −s Σ ∫_{∂α∩β} φ_β n_α dΓ
///   role 2 (B's faces in α, in A's frame):  f_A += +s Σ ∫_{∂β∩α} φ_α n_β dΓ
/// each polygon's force acting at its φ-weighted centroid. Damping and friction are then
/// applied at the pair's φ-weighted centroid x_c with Γ_o the clipped area of both roles.
/// Every face of both blocks is searched; [`block_pair_cached`] gives the same wrench while
/// visiting only the faces a search found near contact.
pub fn block_pair(
    law: &ContactLaw,
    a: &BodyView,
    b: &BodyView,
    faces: FaceSet,
    scratch: &mut PairScratch,
) -> PairWrench {
    let PairScratch { buffers, kernel, .. } = scratch;
    pair_with::<Exact>(law, a, b, faces, buffers, kernel)
}

/// [`block_pair`] with the faces integrated by kernel `K` (the property test evaluates the
/// reference kernel so), its polygons in `kernel`.
pub fn block_pair_with<K: FaceKernel>(
    law: &ContactLaw,
    a: &BodyView,
    b: &BodyView,
    faces: FaceSet,
    scratch: &mut PairScratch,
    kernel: &mut K::Scratch,
) -> PairWrench {
    pair_with::<K>(law, a, b, faces, &mut scratch.buffers, kernel)
}

fn pair_with<K: FaceKernel>(
    law: &ContactLaw,
    a: &BodyView,
    b: &BodyView,
    faces: FaceSet,
    scratch: &mut RoleBuffers,
    kernel: &mut K::Scratch,
) -> PairWrench {
    let frames = Frames::new(a, b);
    frames.place_vertices(a.shape, b.shape, scratch);
    if !frames.boxes_meet(a.shape, b.shape, scratch, 0.0) {
        return PairWrench::default();
    }
    let every = |shape| (0..face_count(shape, faces)).map(FaceCandidate::every);
    let out = evaluate::<K>(
        law,
        a,
        b,
        &frames,
        faces,
        (every(a.shape), every(b.shape)),
        scratch,
        kernel,
        &mut |_| {},
    );
    PairWrench { searched: true, ..out }
}

/// As [`block_pair`] (boundary faces), searching the pair only when the blocks have moved
/// relative to each other by the skin (m) since `cache` was filled, and otherwise visiting
/// only the faces, planes and elements the last search found within the skin. The wrench is
/// bitwise the one of [`block_pair`] whatever the cache holds (`tests/contact_cache.rs`).
pub fn block_pair_cached(
    law: &ContactLaw,
    a: &BodyView,
    b: &BodyView,
    cache: &mut PairCache,
    skin: f64,
    scratch: &mut PairScratch,
) -> PairWrench {
    block_pair_cached_with::<Exact>(law, a, b, cache, skin, scratch, &mut |_| {})
}

/// [`block_pair_cached`] with the faces integrated by kernel `K`; a kernel with gradients
/// ([`super::potential::ExactWithGradient`]) also gives each contacting element pair's
/// [`ElementContact`] to `record`, with the wrench bitwise the same.
pub fn block_pair_cached_with<K: FaceKernel<Scratch = KernelScratch>>(
    law: &ContactLaw,
    a: &BodyView,
    b: &BodyView,
    cache: &mut PairCache,
    skin: f64,
    scratch: &mut PairScratch,
    record: &mut impl FnMut(ElementContact),
) -> PairWrench {
    let PairScratch {
        buffers: scratch,
        kernel,
        ..
    } = scratch;
    let frames = Frames::new(a, b);
    let (ra, rb) = (a.shape.bounding_radius, b.shape.bounding_radius);
    let searched = !(cache.skin == skin && cache.holds(&frames.rab, &frames.tab, &frames.tba, ra, rb));
    if searched {
        frames.place_vertices(a.shape, b.shape, scratch);
        search(a.shape, b.shape, &frames, cache, skin, scratch);
    } else if cache.roles.iter().all(|r| r.is_empty()) {
        return PairWrench::default();
    } else {
        frames.place_vertices(a.shape, b.shape, scratch);
    }
    let out = if frames.boxes_meet(a.shape, b.shape, scratch, 0.0) {
        let [role1, role2] = &cache.roles;
        let candidates = (role1.iter().copied(), role2.iter().copied());
        evaluate::<K>(
            law,
            a,
            b,
            &frames,
            FaceSet::Boundary,
            candidates,
            scratch,
            kernel,
            record,
        )
    } else {
        PairWrench::default()
    };
    PairWrench { searched, ..out }
}

/// Fills `cache` with the faces of both roles that may touch within the skin of the current
/// relative pose (the vertices already placed in `scratch`).
fn search(
    sa: &BlockShape,
    sb: &BlockShape,
    frames: &Frames,
    cache: &mut PairCache,
    skin: f64,
    scratch: &mut RoleBuffers,
) {
    cache.pose = Some((frames.rab, frames.tab, frames.tba));
    cache.skin = skin;
    for r in cache.roles.iter_mut() {
        r.clear();
    }
    if !frames.boxes_meet(sa, sb, scratch, skin) {
        return;
    }
    let roles = [(sa, sb, &scratch.a_in_b), (sb, sa, &scratch.b_in_a)];
    for (out, (contactor, target, verts)) in cache.roles.iter_mut().zip(roles) {
        for (f, bt) in contactor.boundary.iter().enumerate() {
            let tri = bt.vertices.map(|i| verts[i as usize]);
            if let Some((planes, elements)) = face_candidate(&tri, target, skin, &mut scratch.faces_buf) {
                out.push(FaceCandidate {
                    face: f as u32,
                    planes,
                    elements,
                });
            }
        }
    }
}

/// The relative frames of a block pair: x_B = rab x_A + tab and x_A = rba x_B + tba.
pub(crate) struct Frames {
    pub(crate) rab: Matrix3<f64>,
    pub(crate) tab: Vector3<f64>,
    rba: Matrix3<f64>,
    pub(crate) tba: Vector3<f64>,
}

impl Frames {
    pub(crate) fn new(a: &BodyView, b: &BodyView) -> Self {
        // Frames: x_world = R x_local + c.
        let rab = b.rotation.transpose() * a.rotation; // A-local → B-local
        let tab = b.rotation.transpose() * (a.position - b.position);
        let rba = rab.transpose();
        let tba = a.rotation.transpose() * (b.position - a.position);
        Frames { rab, tab, rba, tba }
    }

    /// Each block's vertices in the other's frame, into `scratch`.
    fn place_vertices(&self, sa: &BlockShape, sb: &BlockShape, scratch: &mut RoleBuffers) {
        scratch.a_in_b.clear();
        scratch
            .a_in_b
            .extend(sa.vertices.iter().map(|p| Point3::from(self.rab * p.coords + self.tab)));
        scratch.b_in_a.clear();
        scratch
            .b_in_a
            .extend(sb.vertices.iter().map(|p| Point3::from(self.rba * p.coords + self.tba)));
    }

    /// Whether A's box in B's frame meets B's box and B's box in A's frame meets A's, each
    /// box grown by `grow` (m).
    fn boxes_meet(&self, sa: &BlockShape, sb: &BlockShape, scratch: &RoleBuffers, grow: f64) -> bool {
        let g = Vector3::repeat(grow);
        let (a_lo, a_hi) = polygon_bounds(scratch.a_in_b.iter().cloned()); // A's box in B's frame
        let (b_lo, b_hi) = polygon_bounds(scratch.b_in_a.iter().cloned()); // B's box in A's frame
        overlaps(&(a_lo - g), &(a_hi + g), &sb.aabb_min, &sb.aabb_max)
            && overlaps(&(b_lo - g), &(b_hi + g), &sa.aabb_min, &sa.aabb_max)
    }
}

/// One element pair's potential contact at an exact evaluation (world frame): what the
/// contact refresh (method §2.8) holds between evaluations.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ElementContact {
    /// The potential force f_φ on A (N).
    pub force: Vector3<f64>,
    /// The contact point x_c − c_A (m).
    pub r_a: Vector3<f64>,
    /// The potential torque on A about c_A less r_a × f_φ (N m): the couple of the
    /// distributed potential force about x_c (−couple acts on B).
    pub couple: Vector3<f64>,
    /// The clipped area Γ_o of both roles (m²).
    pub area: f64,
    /// ∂f_φ/∂u (N/m): how f_φ changes when A is moved by u relative to B.
    pub stiffness: Matrix3<f64>,
}

/// Both roles' integrals over the given candidate faces, then the contact law per element
/// pair (the vertices already placed in `scratch`); with a kernel that gives gradients,
/// `record` receives each element pair's [`ElementContact`].
#[allow(clippy::too_many_arguments)]
fn evaluate<K: FaceKernel>(
    law: &ContactLaw,
    a: &BodyView,
    b: &BodyView,
    frames: &Frames,
    faces: FaceSet,
    (cand_a, cand_b): (impl Iterator<Item = FaceCandidate>, impl Iterator<Item = FaceCandidate>),
    scratch: &mut RoleBuffers,
    kernel: &mut K::Scratch,
    record: &mut impl FnMut(ElementContact),
) -> PairWrench {
    let (sa, sb) = (a.shape, b.shape);
    let d_ab = a.position - b.position;
    let (na, nb) = (sa.tets.len(), sb.tets.len());
    let RoleBuffers {
        a_in_b,
        b_in_a,
        role1,
        role2,
        stiff1,
        stiff2,
        touched,
        ..
    } = scratch;
    if role1.len() < na * nb {
        role1.resize(na * nb, RoleSum::default());
        role2.resize(na * nb, RoleSum::default());
    }
    if K::GRADIENT && stiff1.len() < na * nb {
        stiff1.resize(na * nb, Matrix3::zeros());
        stiff2.resize(na * nb, Matrix3::zeros());
    }
    touched.clear();
    // Role 1: A's faces in B's elements (B's frame). Role 2: B's faces in A's elements (A's frame).
    let mut out = PairWrench::default();
    out.tested_element_pairs += role_integrals::<K>(
        sa,
        sb,
        faces,
        cand_a,
        a_in_b,
        &frames.rab,
        role1,
        stiff1,
        touched,
        |ea, eb| ea * nb + eb,
        role2,
        kernel,
    );
    out.tested_element_pairs += role_integrals::<K>(
        sb,
        sa,
        faces,
        cand_b,
        b_in_a,
        &frames.rba,
        role2,
        stiff2,
        touched,
        |eb, ea| ea * nb + eb,
        role1,
        kernel,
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
        let stiffness = if K::GRADIENT {
            // Moving A by u moves A's faces by u in β and B's faces by −u in α; φ vanishes on
            // every element face, so only the integrand changes: ∂f_1/∂u = −s Σ n_α ⊗ ∫∇φ_β
            // and ∂(−f_2)/∂u = −s Σ n_β ⊗ ∫∇φ_α.
            let (k1, k2) = (
                std::mem::take(&mut stiff1[sl as usize]),
                std::mem::take(&mut stiff2[sl as usize]),
            );
            (b.rotation * k1 * b.rotation.transpose() + a.rotation * k2 * a.rotation.transpose()) * (-s)
        } else {
            Matrix3::zeros()
        };
        if !(weight > 0.0) {
            continue;
        }
        // x_c − c_A, from role 1 (relative to c_B) and role 2 (relative to c_A).
        let r_a = (b.rotation * r1.phi_x - d_ab * r1.phi + a.rotation * r2.phi_x) / weight;
        let r_b = r_a + d_ab;
        let area = r1.area + r2.area;
        if K::GRADIENT {
            record(ElementContact {
                force: f_phi,
                r_a,
                couple: m1 - d_ab.cross(&f1) - m2 - r_a.cross(&f_phi),
                area,
                stiffness,
            });
        }
        let v_rel = a.velocity_at(&r_a) - b.velocity_at(&r_b);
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

#[cfg(test)]
mod visited_tests {
    use super::visited;

    fn visits(mask: u64, i: usize) -> bool {
        i >= 64 || (mask >> i) & 1 != 0
    }

    #[test]
    fn visited_lists_exactly_the_indices_visits_accepts() {
        for (mask, count) in [
            (0u64, 10),
            (u64::MAX, 70),
            (0b1011_0010, 8),
            (0b1011_0010, 5),
            (1 << 63, 64),
            (5, 100),
        ] {
            let want: Vec<usize> = (0..count).filter(|&i| visits(mask, i)).collect();
            assert_eq!(
                visited(mask, count).collect::<Vec<_>>(),
                want,
                "mask {mask:b}, count {count}"
            );
        }
    }
}
