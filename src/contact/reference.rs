//! The reference evaluation of the potential contact integrals: the kernel as it was
//! validated against an independent implementation of the method and ran the whole study
//! (validation/study.md). It works on 3D positions and barycentric λ, and splits the part of
//! a face inside an element by a tournament of the planes λ_n = λ_c. The property test
//! `tests/contact_reference.rs` holds the faster [`super::potential`] kernel to it on real
//! block pairs; nothing in a run uses it.

use super::pair::{cut_to_block, over_elements, polygon_bounds, FaceCandidate, FaceKernel};
use crate::geometry::clip::{integrate_fan, Polygon, PolygonIntegrals, PositionPolygon};
use crate::geometry::{BlockShape, Tetra};
use nalgebra::{Point3, Vector3};

/// The reference kernel, for [`super::pair::block_pair_with`].
#[derive(Clone, Copy, Debug, Default)]
pub struct Reference;

impl FaceKernel for Reference {
    type Scratch = ReferenceScratch;

    /// The part of face `tri` inside the target block's face planes, in 3D positions, then
    /// [`polygon_in_tetra`] on each candidate element whose box meets it.
    fn face_in_block(
        tri: &[Point3<f64>; 3],
        n: &Vector3<f64>,
        target: &BlockShape,
        c: &FaceCandidate,
        scratch: &mut ReferenceScratch,
        emit: &mut impl FnMut(usize, &PolygonIntegrals, &Vector3<f64>),
    ) -> u32 {
        let ReferenceScratch { faces, tetra } = scratch;
        let start = tri.map(|x| x.coords.into());
        let Some(poly) = cut_to_block(tri, target, c, faces, start, |(pn, po), _, v| {
            po - (pn.x * v[0] + pn.y * v[1] + pn.z * v[2])
        }) else {
            return 0;
        };
        let bounds = polygon_bounds(poly.verts[..poly.len].iter().map(|v| Point3::new(v[0], v[1], v[2])));
        let zero = Vector3::zeros();
        over_elements(target, c, bounds, &mut |et, ig| emit(et, ig, &zero), |tet| {
            polygon_in_tetra(poly, n, tet, tetra)
        })
    }
}

/// Polygons reused by the reference kernel: the face cut to the block, and those of
/// [`polygon_in_tetra`].
#[derive(Clone, Copy)]
pub struct ReferenceScratch {
    faces: [PositionPolygon; 2],
    tetra: TetraScratch,
}

impl Default for ReferenceScratch {
    fn default() -> Self {
        ReferenceScratch {
            faces: [PositionPolygon::empty(); 2],
            tetra: TetraScratch::default(),
        }
    }
}

/// Polygons reused by [`polygon_in_tetra`] (one set per thread), so that no polygon is
/// zeroed per call.
#[derive(Clone, Copy)]
pub struct TetraScratch {
    lam: LambdaPolygon,
    tmp: LambdaPolygon,
    levels: [LambdaPolygon; 6],
}

impl Default for TetraScratch {
    fn default() -> Self {
        TetraScratch {
            lam: LambdaPolygon::empty(),
            tmp: LambdaPolygon::empty(),
            levels: [LambdaPolygon::empty(); 6],
        }
    }
}

/// ∫ φ_T dΓ, ∫ φ_T x dΓ and the area over the part of the convex planar polygon `poly`
/// inside element `target` (all in the target's frame).
///
/// The clipping works in the target's barycentric coordinates: T is {λ_m ≥ 0}, and on its
/// sub-tetrahedron k (where λ_k is the smallest) φ = 4 λ_k. The part inside T is split by a
/// tournament of the planes λ_n = λ_c (current smallest c against the next candidate n),
/// three levels deep; a split is skipped when every vertex lies on one side, which is the
/// common case for a thin overlap near one face. All cuts are by linear functions of λ, so
/// they are exact; positions are recovered as x = Σ λ_m v_m.
/// `normal` is the polygon's unit normal (target frame).
pub fn polygon_in_tetra(
    poly: &PositionPolygon,
    normal: &Vector3<f64>,
    target: &Tetra,
    scratch: &mut TetraScratch,
) -> PolygonIntegrals {
    let TetraScratch { lam, tmp, levels } = scratch;
    // Ping-pong between the two buffers by swapping the references, not the polygons.
    let (mut lam, mut tmp) = (lam, tmp);
    lam.len = poly.len;
    for i in 0..poly.len {
        let v = &poly.verts[i];
        lam.verts[i] = target.lambdas(&Point3::new(v[0], v[1], v[2]));
    }
    for m in 0..4 {
        let (mut any_neg, mut all_nonpos) = (false, true);
        for v in &lam.verts[..lam.len] {
            any_neg |= v[m] < 0.0;
            all_nonpos &= v[m] <= 0.0;
        }
        if all_nonpos {
            return PolygonIntegrals::default(); // wholly outside face m
        }
        if any_neg {
            lam.clip_into(tmp, |v| v[m]);
            std::mem::swap(&mut lam, &mut tmp);
            if lam.is_empty() {
                return PolygonIntegrals::default();
            }
        }
    }
    let mut out = PolygonIntegrals::default();
    // Fast path: when every vertex has the same smallest λ_k, the whole (convex) polygon
    // lies in sub-tetrahedron k, whose region {λ_k ≤ λ_m ∀m} is convex.
    let argmin = |v: &[f64; 4]| {
        let mut k = 0;
        for m in 1..4 {
            if v[m] < v[k] {
                k = m;
            }
        }
        k
    };
    let k0 = argmin(&lam.verts[0]);
    if lam.verts[1..lam.len].iter().all(|v| argmin(v) == k0) {
        return integrate_lambda_polygon(lam, target, k0, normal);
    }
    // Start the tournament from the smallest λ at the polygon's vertex centroid (a point of
    // the polygon, so its sub-tetrahedron is really present): the other candidates then
    // only split off the slivers where they are smaller.
    let mut mean = [0.0; 4];
    for v in &lam.verts[..lam.len] {
        for m in 0..4 {
            mean[m] += v[m];
        }
    }
    let c = argmin(&mean);
    let mut order = [c, 0, 0, 0];
    for (slot, m) in order[1..].iter_mut().zip((0..4).filter(|&m| m != c)) {
        *slot = m;
    }
    tournament(lam, c, &order[1..], target, normal, levels, &mut out);
    out
}

/// Splits `poly` (inside T) by which of λ_c (the smallest so far) and λ_n (n = the first of
/// the remaining candidates `rest`) is smaller, and recurses on the other candidates; at the
/// end integrates φ = 4 λ_c.
fn tournament(
    poly: &LambdaPolygon,
    c: usize,
    rest: &[usize],
    target: &Tetra,
    normal: &Vector3<f64>,
    levels: &mut [LambdaPolygon],
    out: &mut PolygonIntegrals,
) {
    let Some((&n, rest)) = rest.split_first() else {
        *out += integrate_lambda_polygon(poly, target, c, normal);
        return;
    };
    let (mut any_neg, mut any_pos) = (false, false);
    for v in &poly.verts[..poly.len] {
        let d = v[n] - v[c];
        any_neg |= d < 0.0;
        any_pos |= d > 0.0;
    }
    match (any_pos, any_neg) {
        (_, false) => tournament(poly, c, rest, target, normal, levels, out),
        (false, true) => tournament(poly, n, rest, target, normal, levels, out),
        (true, true) => {
            // This level's two buffers hold the two halves; deeper levels use the rest.
            let (pair, deeper) = levels.split_at_mut(2);
            let (keep, win) = pair.split_at_mut(1);
            let (keep, win) = (&mut keep[0], &mut win[0]);
            poly.split_into(keep, win, |v| v[n] - v[c]);
            if !keep.is_empty() {
                tournament(keep, c, rest, target, normal, deeper, out);
            }
            if !win.is_empty() {
                tournament(win, n, rest, target, normal, deeper, out);
            }
        }
    }
}

/// A polygon in barycentric coordinates: a cut face (≤ 9 vertices) cut by the 4 element
/// faces and up to 3 tournament planes.
type LambdaPolygon = Polygon<4, 16>;

/// Integrals of φ = 4 λ_k over a polygon given in the target's barycentric coordinates;
/// positions are x = Σ λ_m v_m.
#[inline]
fn integrate_lambda_polygon(
    region: &LambdaPolygon,
    target: &Tetra,
    k: usize,
    normal: &Vector3<f64>,
) -> PolygonIntegrals {
    let v = &target.vertices;
    integrate_fan(
        region.verts[..region.len].iter().map(|lam| {
            let mut x = Vector3::zeros();
            for m in 0..4 {
                x += v[m].coords * lam[m];
            }
            (x, 4.0 * lam[k])
        }),
        normal,
    )
}
