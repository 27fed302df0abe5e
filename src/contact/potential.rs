//! The potential contact force kernel (method §2.2–2.3): a face triangle of one element is
//! clipped against the four sub-tetrahedra of another element (centroid + one face), on each
//! of which φ = 4 λ_k is linear, and φ is integrated exactly over the clipped polygons.

use crate::geometry::clip::{integrate_fan, Polygon, PolygonIntegrals};
use crate::geometry::Tetra;
use nalgebra::{Point3, Vector3};

/// A convex polygon of positions (a face triangle after cuts).
pub type PositionPolygon = Polygon<3, 16>;

/// ∫ φ_T dΓ, ∫ φ_T x dΓ and the area over the part of triangle `tri` inside element `target`
/// (all in the target's frame).
pub fn triangle_in_tetra(tri: &[Point3<f64>; 3], target: &Tetra) -> PolygonIntegrals {
    let normal = (tri[1] - tri[0]).cross(&(tri[2] - tri[0])).normalize();
    let poly = PositionPolygon::triangle(tri[0].coords.into(), tri[1].coords.into(), tri[2].coords.into());
    polygon_in_tetra(&poly, &normal, target, &mut TetraScratch::default())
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

/// As [`triangle_in_tetra`] for a convex planar polygon.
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

/// Sum over a contactor's face triangles clipped against one target element, in the target's
/// frame: `phi_n = Σ (∫φ) n`, `phi_x_cross_n = Σ (∫φ x) × n`, plus the scalar totals used
/// for the point of application and the damping area.
#[derive(Clone, Copy, Debug, Default)]
pub struct RoleSum {
    pub phi_n: Vector3<f64>,
    pub phi_x_cross_n: Vector3<f64>,
    pub phi: f64,
    pub phi_x: Vector3<f64>,
    pub area: f64,
}

impl RoleSum {
    #[inline]
    pub fn add_triangle(&mut self, ig: &PolygonIntegrals, normal: &Vector3<f64>) {
        if ig.area == 0.0 {
            return;
        }
        self.phi_n += normal * ig.phi;
        self.phi_x_cross_n += ig.phi_x.cross(normal);
        self.phi += ig.phi;
        self.phi_x += ig.phi_x;
        self.area += ig.area;
    }

    pub fn is_empty(&self) -> bool {
        self.area == 0.0
    }
}
