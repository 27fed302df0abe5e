//! One tetrahedral finite element: volume, barycentric (volume) coordinates and the
//! potential φ_T = 4 · min_k λ_k of method §2.2.

use nalgebra::{Matrix3, Point3, Vector3};

/// A tetrahedron's barycentric map and bounding box, in its block's local frame.
///
/// Vertex k is opposite face k. `lambda_rows[k] = (g_k, b_k)` gives
/// λ_k(P) = g_k · P + b_k, so that λ_k = 1 at vertex k and 0 on face k.
#[derive(Clone, Debug)]
pub struct Tetra {
    /// Vertex positions (local frame, m).
    pub vertices: [Point3<f64>; 4],
    /// Rows of the affine barycentric map: `[g_x, g_y, g_z, b]` for each λ_k.
    pub lambda_rows: [[f64; 4]; 4],
    /// Height of vertex k above face k (m): λ_k rises at 1/h_k, φ at 4/h_k.
    pub heights: [f64; 4],
    /// Volume (m³), positive.
    pub volume: f64,
    /// Local-frame bounding box.
    pub aabb_min: Point3<f64>,
    pub aabb_max: Point3<f64>,
}

/// The local vertex indices of face k (the face opposite vertex k), in an order whose
/// right-hand normal points *out of* a positively oriented tetrahedron.
pub const FACE_VERTICES: [[usize; 3]; 4] = [[1, 2, 3], [0, 3, 2], [0, 1, 3], [0, 2, 1]];

/// Signed volume: det[b−a, c−a, d−a] / 6 (positive for a right-handed vertex order).
#[inline]
pub fn signed_volume(a: &Point3<f64>, b: &Point3<f64>, c: &Point3<f64>, d: &Point3<f64>) -> f64 {
    (b - a).cross(&(c - a)).dot(&(d - a)) / 6.0
}

impl Tetra {
    /// Builds the element from four vertices; they are reordered to a positive orientation.
    /// Returns `None` for a degenerate (flat) tetrahedron.
    pub fn new(mut v: [Point3<f64>; 4]) -> Option<Self> {
        let mut vol = signed_volume(&v[0], &v[1], &v[2], &v[3]);
        if vol < 0.0 {
            v.swap(2, 3);
            vol = -vol;
        }
        let scale = (v[1] - v[0]).norm().max((v[2] - v[0]).norm()).max((v[3] - v[0]).norm());
        if !(vol > 1e-12 * scale.powi(3)) {
            return None;
        }
        // λ = M⁻¹ (P − v0) for λ_1..λ_3, with M = [v1−v0, v2−v0, v3−v0]; λ_0 = 1 − Σ.
        let m = Matrix3::from_columns(&[v[1] - v[0], v[2] - v[0], v[3] - v[0]]);
        let minv = m.try_inverse()?;
        let mut rows = [[0.0; 4]; 4];
        for k in 1..4 {
            let g = minv.row(k - 1).transpose();
            rows[k] = [g.x, g.y, g.z, -g.dot(&v[0].coords)];
        }
        for j in 0..4 {
            rows[0][j] = if j == 3 { 1.0 } else { 0.0 } - rows[1][j] - rows[2][j] - rows[3][j];
        }
        let mut heights = [0.0; 4];
        for (k, h) in heights.iter_mut().enumerate() {
            let g = Vector3::new(rows[k][0], rows[k][1], rows[k][2]);
            *h = 1.0 / g.norm();
        }
        let mut aabb_min = v[0];
        let mut aabb_max = v[0];
        for p in &v[1..] {
            aabb_min = aabb_min.inf(p);
            aabb_max = aabb_max.sup(p);
        }
        Some(Tetra {
            vertices: v,
            lambda_rows: rows,
            heights,
            volume: vol,
            aabb_min,
            aabb_max,
        })
    }

    /// Barycentric coordinates λ_0..λ_3 of a point (local frame).
    #[inline]
    pub fn lambdas(&self, p: &Point3<f64>) -> [f64; 4] {
        let mut l = [0.0; 4];
        for (k, r) in self.lambda_rows.iter().enumerate() {
            l[k] = r[0] * p.x + r[1] * p.y + r[2] * p.z + r[3];
        }
        l
    }

    /// The element potential φ_T(P) = 4 · min_k λ_k(P) inside T, 0 outside (method §2.2).
    pub fn potential(&self, p: &Point3<f64>) -> f64 {
        let l = self.lambdas(p);
        let m = l.iter().cloned().fold(f64::INFINITY, f64::min);
        if m > 0.0 {
            4.0 * m
        } else {
            0.0
        }
    }

    /// Centroid (m).
    pub fn centroid(&self) -> Point3<f64> {
        Point3::from(
            (self.vertices[0].coords + self.vertices[1].coords + self.vertices[2].coords + self.vertices[3].coords)
                / 4.0,
        )
    }

    /// ∫_T x xᵀ dV about the frame origin (m⁵): V/20 · (Σ vᵢvᵢᵀ + (Σ vᵢ)(Σ vᵢ)ᵀ),
    /// the exact second moment of a linear simplex.
    pub fn second_moment(&self) -> Matrix3<f64> {
        let mut sum = Vector3::zeros();
        let mut outer = Matrix3::zeros();
        for v in &self.vertices {
            sum += v.coords;
            outer += v.coords * v.coords.transpose();
        }
        (outer + sum * sum.transpose()) * (self.volume / 20.0)
    }
}
