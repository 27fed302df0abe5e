//! Convex polygon clipping (Sutherland–Hodgman) and exact integrals of linear fields over
//! the clipped polygons. These are the inner kernels of the contact force (method §2.3).
//!
//! Polygons are small fixed-size arrays: a triangle clipped by at most 9 planes has at most
//! 12 vertices, so no allocation happens in the hot loop.

use nalgebra::{Point3, Vector3};

/// Most vertices a clipped polygon can have here. A triangle cut by k planes has at most
/// 3 + k vertices: a tetrahedron's sub-tetrahedron is 4 planes (7 vertices at most); the
/// analytic boundaries cut with a few more, and a cut that would overflow is caught by a
/// debug assertion and refused by `push` (the boundary code keeps its cuts below this).
pub const MAX_VERTS: usize = 24;

/// A convex polygon of 3D positions (a face triangle after cuts).
pub type PositionPolygon = Polygon<3, 16>;

/// A convex polygon whose vertices carry `N` coordinates (positions, or barycentric λ),
/// with room for `CAP` vertices.
#[derive(Clone, Copy, Debug)]
pub struct Polygon<const N: usize, const CAP: usize = MAX_VERTS> {
    pub verts: [[f64; N]; CAP],
    pub len: usize,
}

impl<const N: usize, const CAP: usize> Polygon<N, CAP> {
    pub fn empty() -> Self {
        Polygon {
            verts: [[0.0; N]; CAP],
            len: 0,
        }
    }

    pub fn triangle(a: [f64; N], b: [f64; N], c: [f64; N]) -> Self {
        let mut p = Self::empty();
        p.set_triangle(a, b, c);
        p
    }

    #[inline]
    pub fn set_triangle(&mut self, a: [f64; N], b: [f64; N], c: [f64; N]) {
        self.verts[0] = a;
        self.verts[1] = b;
        self.verts[2] = c;
        self.len = 3;
    }

    pub fn is_empty(&self) -> bool {
        self.len < 3
    }

    /// Keeps the part where the linear function `f` is ≥ 0. `f` is evaluated at the vertices
    /// and interpolated along the cut edges, which is exact for any function linear in the
    /// vertex coordinates.
    #[inline]
    pub fn clip(&self, f: impl Fn(&[f64; N]) -> f64) -> Self {
        let mut out = Self::empty();
        self.clip_into(&mut out, f);
        out
    }

    /// As [`Self::clip`], writing into `out` (no copy of the polygon is made). Each edge
    /// (previous → current vertex) is visited once and `f` is evaluated once per vertex.
    ///
    /// Branch-free: the crossing point and the current vertex are written at the output's end
    /// on every edge, and the length advances by whether each is kept, so the loop does not
    /// wait on the sign tests (which vertices a cut keeps is data the branch predictor cannot
    /// learn). A crossing computed on an edge that does not cross is overwritten. Writes past
    /// the capacity land on the last slot and the length stops at `CAP` (a debug assertion
    /// catches it first); the output is the same as keeping vertices one by one.
    #[inline]
    pub fn clip_into(&self, out: &mut Self, f: impl Fn(&[f64; N]) -> f64) {
        out.len = 0;
        if self.len == 0 {
            return;
        }
        let mut len = 0usize;
        let mut prev = &self.verts[self.len - 1];
        let mut fp = f(prev);
        for cur in &self.verts[..self.len] {
            let fc = f(cur);
            let (keep_prev, keep_cur) = (fp >= 0.0, fc >= 0.0);
            out.verts[len.min(CAP - 1)] = crossing(prev, cur, fp, fc);
            len += (keep_prev != keep_cur) as usize;
            out.verts[len.min(CAP - 1)] = *cur;
            len += keep_cur as usize;
            prev = cur;
            fp = fc;
        }
        debug_assert!(len <= CAP, "clipped polygon overflows its {CAP} vertices");
        out.len = len.min(CAP);
    }

    /// Splits the polygon by the linear function `f` into the part where f ≥ 0 (`pos`) and
    /// the part where f ≤ 0 (`neg`) in one pass; each half is exactly what [`Self::clip_into`]
    /// gives with f and −f.
    #[inline]
    pub fn split_into(&self, pos: &mut Self, neg: &mut Self, f: impl Fn(&[f64; N]) -> f64) {
        pos.len = 0;
        neg.len = 0;
        if self.len == 0 {
            return;
        }
        let mut prev = &self.verts[self.len - 1];
        let mut fp = f(prev);
        for cur in &self.verts[..self.len] {
            let fc = f(cur);
            let (pos_prev, pos_cur) = (fp >= 0.0, fc >= 0.0);
            let (neg_prev, neg_cur) = (-fp >= 0.0, -fc >= 0.0);
            if pos_prev != pos_cur || neg_prev != neg_cur {
                let p = crossing(prev, cur, fp, fc);
                if pos_prev != pos_cur {
                    pos.push(p);
                }
                if neg_prev != neg_cur {
                    neg.push(p);
                }
            }
            if pos_cur {
                pos.push(*cur);
            }
            if neg_cur {
                neg.push(*cur);
            }
            prev = cur;
            fp = fc;
        }
    }

    #[inline]
    fn push(&mut self, p: [f64; N]) {
        debug_assert!(self.len < CAP, "clipped polygon overflows its {CAP} vertices");
        if self.len < CAP {
            self.verts[self.len] = p;
            self.len += 1;
        }
    }
}

/// Integrals of a linear field φ over a planar convex polygon:
/// `phi = ∫ φ dΓ` (m² times the unit of φ), `phi_x = ∫ φ x dΓ` (m³ times the unit of φ), `area = ∫ dΓ` (m²).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PolygonIntegrals {
    pub phi: f64,
    pub phi_x: Vector3<f64>,
    pub area: f64,
}

impl std::ops::AddAssign for PolygonIntegrals {
    fn add_assign(&mut self, o: Self) {
        self.phi += o.phi;
        self.phi_x += o.phi_x;
        self.area += o.area;
    }
}

/// Exact integrals of a field that is linear on the polygon, given its vertex positions
/// `x_i`, values `φ_i` and the unit normal of its plane (the vertices run counter-clockwise
/// about it or clockwise; the area is taken as a magnitude). Fan triangulation from vertex 0;
/// on each triangle of area a = |n · (x_1 − x_0) × (x_2 − x_0)| / 2:
///   ∫ φ = a (φ_0 + φ_1 + φ_2) / 3,
///   ∫ φ x = a/12 · [Σ φ_j x_j + (Σ φ_j)(Σ x_j)]   (exact for a product of two linear fields).
pub fn integrate_linear(xs: &[Point3<f64>], phis: &[f64], normal: &Vector3<f64>) -> PolygonIntegrals {
    integrate_fan(xs.iter().zip(phis).map(|(x, f)| (x.coords, *f)), normal)
}

/// As [`integrate_linear`], with the vertices (position, value) given one by one, so that
/// callers that compute them on the fly need no array.
#[inline]
pub fn integrate_fan(mut verts: impl Iterator<Item = (Vector3<f64>, f64)>, normal: &Vector3<f64>) -> PolygonIntegrals {
    let mut out = PolygonIntegrals::default();
    let Some((x0, f0)) = verts.next() else { return out };
    let Some((mut x1, mut f1)) = verts.next() else {
        return out;
    };
    for (x2, f2) in verts {
        let a = 0.5 * (x1 - x0).cross(&(x2 - x0)).dot(normal);
        let fsum = f0 + f1 + f2;
        out.area += a;
        out.phi += a * fsum / 3.0;
        out.phi_x += (x0 * f0 + x1 * f1 + x2 * f2 + (x0 + x1 + x2) * fsum) * (a / 12.0);
        (x1, f1) = (x2, f2);
    }
    // A convex polygon's fan triangles all share one orientation: fix the sign once.
    if out.area < 0.0 {
        out.area = -out.area;
        out.phi = -out.phi;
        out.phi_x = -out.phi_x;
    }
    out
}

/// Where the edge a → b crosses f = 0, given f(a) = fa and f(b) = fb of opposite signs:
/// a + t (b − a) with t = fa / (fa − fb).
#[inline]
fn crossing<const N: usize>(a: &[f64; N], b: &[f64; N], fa: f64, fb: f64) -> [f64; N] {
    let t = fa / (fa - fb);
    let mut p = [0.0; N];
    for k in 0..N {
        p[k] = a[k] + t * (b[k] - a[k]);
    }
    p
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clip_keeps_half_of_a_square_cut_on_its_diagonal_plane() {
        let tri = Polygon::<3>::triangle([0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]);
        let half = tri.clip(|v| 0.5 - v[0]);
        let xs: Vec<Point3<f64>> = (0..half.len).map(|i| Point3::from(half.verts[i])).collect();
        let ones = vec![1.0; xs.len()];
        // Area of {x ≤ 0.5} in the unit right triangle: 1/2 − (1/2)(1/2)²... = 0.375.
        let ig = integrate_linear(&xs, &ones, &Vector3::z());
        assert!((ig.area - 0.375).abs() < 1e-15);
    }

    #[test]
    fn linear_integral_matches_the_triangle_moments() {
        // φ = x on the unit right triangle: ∫ x = 1/6, ∫ x·x = 1/12, ∫ x·y = 1/24.
        let xs = [
            Point3::new(0.0, 0.0, 0.0),
            Point3::new(1.0, 0.0, 0.0),
            Point3::new(0.0, 1.0, 0.0),
        ];
        let ig = integrate_linear(&xs, &[0.0, 1.0, 0.0], &-Vector3::z());
        assert!((ig.phi - 1.0 / 6.0).abs() < 1e-15);
        assert!((ig.phi_x.x - 1.0 / 12.0).abs() < 1e-15);
        assert!((ig.phi_x.y - 1.0 / 24.0).abs() < 1e-15);
    }
}
