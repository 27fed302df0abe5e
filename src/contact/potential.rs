//! The potential contact force kernel (SPEC §2.2–2.3): a face triangle of one element is
//! clipped against the four sub-tetrahedra of another element (centroid + one face), on each
//! of which φ = 4 λ_k is linear, and φ is integrated exactly over the clipped polygons.

use crate::geometry::clip::{integrate_linear, Polygon, PolygonIntegrals, MAX_VERTS};
use crate::geometry::Tetra;
use nalgebra::{Point3, Vector3};

/// ∫ φ_T dΓ, ∫ φ_T x dΓ and the area over the part of triangle `tri` inside element `target`
/// (all in the target's frame).
///
/// The clipping works in the target's barycentric coordinates: T is {λ_m ≥ 0}, and its
/// sub-tetrahedron k is {λ_m − λ_k ≥ 0, m ≠ k} inside T. Clipping by these linear functions
/// is exact, and positions are recovered as x = Σ λ_m v_m.
pub fn triangle_in_tetra(tri: &[Point3<f64>; 3], target: &Tetra) -> PolygonIntegrals {
    let mut out = PolygonIntegrals::default();
    let l = [target.lambdas(&tri[0]), target.lambdas(&tri[1]), target.lambdas(&tri[2])];
    // Cheap rejection: the whole triangle lies on the outer side of one face.
    for m in 0..4 {
        if l[0][m] <= 0.0 && l[1][m] <= 0.0 && l[2][m] <= 0.0 {
            return out;
        }
    }
    let mut inside = Polygon::<4>::triangle(l[0], l[1], l[2]);
    for m in 0..4 {
        if l.iter().any(|v| v[m] < 0.0) {
            inside = inside.clip(|v| v[m]);
            if inside.is_empty() {
                return out;
            }
        }
    }
    let mut xs = [Point3::origin(); MAX_VERTS];
    let mut phis = [0.0; MAX_VERTS];
    for k in 0..4 {
        let mut region = inside;
        for m in (0..4).filter(|&m| m != k) {
            let (mut any_neg, mut all_nonpos) = (false, true);
            for v in &region.verts[..region.len] {
                let d = v[m] - v[k];
                any_neg |= d < 0.0;
                all_nonpos &= d <= 0.0;
            }
            if all_nonpos {
                region.len = 0;
                break;
            }
            if any_neg {
                region = region.clip(|v| v[m] - v[k]);
                if region.is_empty() {
                    break;
                }
            }
        }
        if region.is_empty() {
            continue;
        }
        for i in 0..region.len {
            let lam = &region.verts[i];
            let mut x = Vector3::zeros();
            for m in 0..4 {
                x += target.vertices[m].coords * lam[m];
            }
            xs[i] = Point3::from(x);
            phis[i] = 4.0 * lam[k];
        }
        out += integrate_linear(&xs[..region.len], &phis[..region.len]);
    }
    out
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
