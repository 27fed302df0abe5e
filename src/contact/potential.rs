//! The potential contact force kernel (SPEC §2.2–2.3): a face triangle of one element is
//! clipped against the four sub-tetrahedra of another element (centroid + one face), on each
//! of which φ = 4 λ_k is linear, and φ is integrated exactly over the clipped polygons.

use crate::geometry::clip::{integrate_linear, Polygon, PolygonIntegrals};
use crate::geometry::Tetra;
use nalgebra::{Point3, Vector3};

/// A convex polygon of positions (a face triangle after cuts).
pub type PositionPolygon = Polygon<3, 16>;

/// ∫ φ_T dΓ, ∫ φ_T x dΓ and the area over the part of triangle `tri` inside element `target`
/// (all in the target's frame).
pub fn triangle_in_tetra(tri: &[Point3<f64>; 3], target: &Tetra) -> PolygonIntegrals {
    polygon_in_tetra(
        &PositionPolygon::triangle(tri[0].coords.into(), tri[1].coords.into(), tri[2].coords.into()),
        target,
    )
}

/// As [`triangle_in_tetra`] for a convex planar polygon.
///
/// The clipping works in the target's barycentric coordinates: T is {λ_m ≥ 0}, and on its
/// sub-tetrahedron k (where λ_k is the smallest) φ = 4 λ_k. The part inside T is split by a
/// tournament of the planes λ_n = λ_c (current smallest c against the next candidate n),
/// three levels deep; a split is skipped when every vertex lies on one side, which is the
/// common case for a thin overlap near one face. All cuts are by linear functions of λ, so
/// they are exact; positions are recovered as x = Σ λ_m v_m.
pub fn polygon_in_tetra(poly: &PositionPolygon, target: &Tetra) -> PolygonIntegrals {
    let mut lam = LambdaPolygon::empty();
    lam.len = poly.len;
    for i in 0..poly.len {
        let v = &poly.verts[i];
        lam.verts[i] = target.lambdas(&Point3::new(v[0], v[1], v[2]));
    }
    let mut tmp = LambdaPolygon::empty();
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
            lam.clip_into(&mut tmp, |v| v[m]);
            std::mem::swap(&mut lam, &mut tmp);
            if lam.is_empty() {
                return PolygonIntegrals::default();
            }
        }
    }
    let mut out = PolygonIntegrals::default();
    tournament(&lam, 0, 1, target, &mut out);
    out
}

/// Splits `poly` (inside T) by which of λ_c (the smallest so far) and λ_n is smaller, and
/// recurses to the next candidate; at the end integrates φ = 4 λ_c.
fn tournament(poly: &LambdaPolygon, c: usize, n: usize, target: &Tetra, out: &mut PolygonIntegrals) {
    if n == 4 {
        *out += integrate_lambda_polygon(poly, target, c);
        return;
    }
    let (mut any_neg, mut any_pos) = (false, false);
    for v in &poly.verts[..poly.len] {
        let d = v[n] - v[c];
        any_neg |= d < 0.0;
        any_pos |= d > 0.0;
    }
    match (any_pos, any_neg) {
        (_, false) => tournament(poly, c, n + 1, target, out),
        (false, true) => tournament(poly, n, n + 1, target, out),
        (true, true) => {
            let mut part = LambdaPolygon::empty();
            poly.clip_into(&mut part, |v| v[n] - v[c]);
            if !part.is_empty() {
                tournament(&part, c, n + 1, target, out);
            }
            poly.clip_into(&mut part, |v| v[c] - v[n]);
            if !part.is_empty() {
                tournament(&part, n, n + 1, target, out);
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
fn integrate_lambda_polygon(region: &LambdaPolygon, target: &Tetra, k: usize) -> PolygonIntegrals {
    let mut xs = [Point3::origin(); 16];
    let mut phis = [0.0; 16];
    for i in 0..region.len {
        let lam = &region.verts[i];
        let mut x = Vector3::zeros();
        for m in 0..4 {
            x += target.vertices[m].coords * lam[m];
        }
        xs[i] = Point3::from(x);
        phis[i] = 4.0 * lam[k];
    }
    integrate_linear(&xs[..region.len], &phis[..region.len])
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
