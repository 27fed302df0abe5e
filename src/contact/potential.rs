//! The potential contact force kernel (method §2.2–2.3): a face triangle of one block is cut
//! to the part inside the other block, then clipped against each of that block's elements,
//! and φ = 4 min_k λ_k is integrated exactly over the clipped polygon.
//!
//! Everything happens in the face's own affine coordinates (u, v): x(u, v) = x0 + u e1 +
//! v e2 with e1 = x1 − x0 and e2 = x2 − x0, so the face is the triangle (0,0), (1,0), (0,1).
//! A field linear in x (a plane's distance, an element's λ_k) is linear in (u, v) and is
//! given by its values at the three corners; the cuts interpolate (u, v) and λ together, and
//! the integrals are taken in (u, v) and mapped back once per polygon: dΓ = J du dv with
//! J = |e1 × e2|, and ∫ f x dΓ = J (x0 ∫f + e1 ∫f u + e2 ∫f v). So no vertex is converted
//! back to a position and no fan triangle needs a normal.
//!
//! The minimum of the four λ is integrated as the smallest λ_c (chosen at the polygon's
//! vertex mean) over the whole polygon, plus, for each other k that is smaller than λ_c at
//! some vertex, ∫ (λ_k − λ_c) over the sliver where λ_k is the smallest: on the region where
//! λ_k is least, min λ = λ_c + (λ_k − λ_c), and these regions tile the polygon. In a rubble a
//! thin overlap lies near one element face, so the sliver is usually absent or one.

use super::pair::{cut_to_block, over_elements, polygon_bounds, FaceCandidate, FaceKernel};
use crate::geometry::clip::{Polygon, PolygonIntegrals};
use crate::geometry::{BlockShape, Tetra};
use nalgebra::{Point3, Vector3};
use std::cell::Cell;

/// A contactor face in the target's frame with its affine coordinates (u, v).
#[derive(Clone, Copy, Debug)]
pub struct FaceFrame {
    /// The corners x0, x1, x2 (target frame, m).
    pub corners: [Point3<f64>; 3],
    e1: Vector3<f64>,
    e2: Vector3<f64>,
    /// J = |e1 × e2| (m²): twice the face's area.
    jacobian: f64,
}

impl FaceFrame {
    pub fn new(tri: &[Point3<f64>; 3]) -> Self {
        let (e1, e2) = (tri[1] - tri[0], tri[2] - tri[0]);
        FaceFrame {
            corners: *tri,
            e1,
            e2,
            jacobian: e1.cross(&e2).norm(),
        }
    }

    /// The point at (u, v).
    #[inline]
    pub fn position(&self, u: f64, v: f64) -> Point3<f64> {
        self.corners[0] + self.e1 * u + self.e2 * v
    }

    /// Integrals over a region of the face given in (u, v) (units of du dv), as integrals
    /// over the face in the target frame, for the field `scale` × f.
    #[inline]
    fn integrals_in_target(&self, ig: &UvIntegrals, scale: f64) -> PolygonIntegrals {
        let j = self.jacobian;
        PolygonIntegrals {
            phi: scale * j * ig.f,
            phi_x: (self.corners[0].coords * ig.f + self.e1 * ig.fu + self.e2 * ig.fv) * (scale * j),
            area: j * ig.area,
        }
    }
}

/// The value at (u, v) of the linear function whose values at the face's corners are `at`.
#[inline]
pub fn linear_on_face(at: &[f64; 3], u: f64, v: f64) -> f64 {
    at[0] + u * (at[1] - at[0]) + v * (at[2] - at[0])
}

/// A polygon of a face in its (u, v) coordinates.
pub type FacePolygon = Polygon<2, 16>;

/// A polygon of a face inside one element: `[u, v, λ_0, λ_1, λ_2, λ_3]` at each vertex.
type ElementPolygon = Polygon<6, 16>;

/// Polygons reused from face to face (one set per thread), so that none is zeroed per call.
#[derive(Clone, Copy)]
pub struct KernelScratch {
    faces: [FacePolygon; 2],
    element: [ElementPolygon; 2],
    sliver: [ElementPolygon; 2],
}

impl Default for KernelScratch {
    fn default() -> Self {
        KernelScratch {
            faces: [FacePolygon::empty(); 2],
            element: [ElementPolygon::empty(); 2],
            sliver: [ElementPolygon::empty(); 2],
        }
    }
}

/// The exact kernel; with `GRAD` it also gives ∫ ∇φ dΓ of each polygon, with the integrals
/// bitwise the same, for the contact refresh's linearisation (method §2.8).
#[derive(Clone, Copy, Debug, Default)]
pub struct ExactKernel<const GRAD: bool>;

/// The kernel every run uses.
pub type Exact = ExactKernel<false>;

/// [`Exact`] with the gradients.
pub type ExactWithGradient = ExactKernel<true>;

impl<const GRAD: bool> FaceKernel for ExactKernel<GRAD> {
    type Scratch = KernelScratch;
    const GRADIENT: bool = GRAD;

    /// The part of face `tri` inside the target block's face planes that `c` visits, then
    /// [`polygon_in_tetra`] on each element `c` visits whose box meets that part.
    #[inline]
    fn face_in_block(
        tri: &[Point3<f64>; 3],
        _n: &Vector3<f64>,
        target: &BlockShape,
        c: &FaceCandidate,
        scratch: &mut KernelScratch,
        emit: &mut impl FnMut(usize, &PolygonIntegrals, &Vector3<f64>),
    ) -> u32 {
        face_in_block::<GRAD>(tri, target, c, scratch, emit)
    }
}

/// [`ExactKernel`]'s faces: the gradient is computed when `GRAD`, zero otherwise.
#[inline]
fn face_in_block<const GRAD: bool>(
    tri: &[Point3<f64>; 3],
    target: &BlockShape,
    c: &FaceCandidate,
    scratch: &mut KernelScratch,
    emit: &mut impl FnMut(usize, &PolygonIntegrals, &Vector3<f64>),
) -> u32 {
    let frame = FaceFrame::new(tri);
    let KernelScratch { faces, element, sliver } = scratch;
    let start = [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]];
    let Some(poly) = cut_to_block(tri, target, c, faces, start, |_, d, v| linear_on_face(d, v[0], v[1])) else {
        return 0;
    };
    let bounds = polygon_bounds(poly.verts[..poly.len].iter().map(|v| frame.position(v[0], v[1])));
    // The gradient of the last clipping, read by `emit` (set only when GRAD).
    let grad = Cell::new(Vector3::zeros());
    over_elements(target, c, bounds, &mut |et, ig| emit(et, ig, &grad.get()), |tet| {
        clip_in_tetra::<GRAD>(poly, &frame, tet, element, sliver, &grad)
    })
}

/// ∫ f, ∫ f u, ∫ f v and ∫ 1 over a region of the (u, v) plane (units of du dv).
#[derive(Clone, Copy, Debug, Default)]
struct UvIntegrals {
    f: f64,
    fu: f64,
    fv: f64,
    area: f64,
}

/// Exact integrals of the field `f` (linear on the polygon, given at its vertices) over a
/// convex polygon of the (u, v) plane whose vertices run counter-clockwise: fan triangles
/// from vertex 0, each of area a = ((p_1 − p_0) × (p_2 − p_0)) / 2, with ∫ f = a Σf_j / 3 and
/// ∫ f u = a/12 · [Σ f_j u_j + (Σ f_j)(Σ u_j)]; the constant factors are applied once.
#[inline]
fn integrate_uv(poly: &ElementPolygon, f: impl Fn(&[f64; 6]) -> f64, with_area: bool) -> UvIntegrals {
    let v = &poly.verts[..poly.len];
    let mut out = UvIntegrals::default();
    let Some((p0, rest)) = v.split_first() else { return out };
    let f0 = f(p0);
    let mut sums = [0.0; 4];
    for w in rest.windows(2) {
        let (p1, p2) = (&w[0], &w[1]);
        let (f1, f2) = (f(p1), f(p2));
        let a2 = (p1[0] - p0[0]) * (p2[1] - p0[1]) - (p2[0] - p0[0]) * (p1[1] - p0[1]);
        let fs = f0 + f1 + f2;
        sums[0] += a2 * fs;
        sums[1] += a2 * (f0 * p0[0] + f1 * p1[0] + f2 * p2[0] + fs * (p0[0] + p1[0] + p2[0]));
        sums[2] += a2 * (f0 * p0[1] + f1 * p1[1] + f2 * p2[1] + fs * (p0[1] + p1[1] + p2[1]));
        sums[3] += a2;
    }
    out.f = sums[0] / 6.0;
    out.fu = sums[1] / 24.0;
    out.fv = sums[2] / 24.0;
    if with_area {
        out.area = sums[3] / 2.0;
    }
    out
}

/// The range and the sum of each λ over a polygon's vertices.
struct LambdaStats {
    lo: [f64; 4],
    hi: [f64; 4],
    sum: [f64; 4],
}

impl LambdaStats {
    fn empty() -> Self {
        LambdaStats {
            lo: [f64::INFINITY; 4],
            hi: [f64::NEG_INFINITY; 4],
            sum: [0.0; 4],
        }
    }

    /// Takes in vertex `v` (selects rather than `f64::min`/`max`, whose NaN rule costs more).
    #[inline]
    fn add(&mut self, v: &[f64; 6]) {
        for m in 0..4 {
            let x = v[2 + m];
            self.lo[m] = if x < self.lo[m] { x } else { self.lo[m] };
            self.hi[m] = if x > self.hi[m] { x } else { self.hi[m] };
            self.sum[m] += x;
        }
    }
}

/// [`LambdaStats`] of `poly` in one pass.
#[inline]
fn lambda_stats(poly: &ElementPolygon) -> LambdaStats {
    let mut st = LambdaStats::empty();
    for v in &poly.verts[..poly.len] {
        st.add(v);
    }
    st
}

/// The two indices of 0..4 other than `c` and `k` (c ≠ k), without a loop that tests each.
#[inline]
fn others(c: usize, k: usize) -> [usize; 2] {
    // Bit i of `rest` set for the two indices left; the lowest, then the highest.
    let rest = 0b1111 & !(1u32 << c) & !(1u32 << k);
    [rest.trailing_zeros() as usize, 31 - rest.leading_zeros() as usize]
}

/// The smallest value of `f` over the vertices of `poly` (a select rather than `f64::min`,
/// whose NaN rule costs more).
#[inline]
fn min_over(poly: &ElementPolygon, f: impl Fn(&[f64; 6]) -> f64) -> f64 {
    let mut lo = f64::INFINITY;
    for v in &poly.verts[..poly.len] {
        let x = f(v);
        lo = if x < lo { x } else { lo };
    }
    lo
}

/// ∫ φ_T dΓ, ∫ φ_T x dΓ and the area over the part of the face polygon `poly` (in the
/// coordinates of `face`) inside element `target` (all in the target's frame).
///
/// The polygon's vertices take the target's barycentric λ, linear in (u, v) from their
/// values at the face's corners; T is {λ_m ≥ 0}, each cut exact because it is linear in the
/// carried coordinates. `element` and `sliver` are reused buffers.
pub fn polygon_in_tetra(
    poly: &FacePolygon,
    face: &FaceFrame,
    target: &Tetra,
    element: &mut [ElementPolygon; 2],
    sliver: &mut [ElementPolygon; 2],
) -> PolygonIntegrals {
    clip_in_tetra::<false>(poly, face, target, element, sliver, &Cell::new(Vector3::zeros()))
}

/// [`polygon_in_tetra`] and, when `GRAD`, ∫ ∇φ_T dΓ over the same part into `gradient`
/// (target frame; untouched otherwise). φ = 4 λ_k on the region where λ_k is the smallest, so the integral is
/// 4 Σ_k A_k ∇λ_k over those regions; with the polygon's area A under λ_c and the slivers'
/// areas A_k it is 4 (A ∇λ_c + Σ A_k (∇λ_k − ∇λ_c)).
#[inline]
fn clip_in_tetra<const GRAD: bool>(
    poly: &FacePolygon,
    face: &FaceFrame,
    target: &Tetra,
    element: &mut [ElementPolygon; 2],
    sliver: &mut [ElementPolygon; 2],
    gradient: &Cell<Vector3<f64>>,
) -> PolygonIntegrals {
    // Written out rather than by `map`, whose closure the optimiser may leave uninlined.
    let [x0, x1, x2] = &face.corners;
    let corner = [target.lambdas(x0), target.lambdas(x1), target.lambdas(x2)];
    let (buf_a, buf_b) = element.split_at_mut(1);
    let (mut lam, mut tmp) = (&mut buf_a[0], &mut buf_b[0]);
    lam.len = poly.len;
    // T is {λ_m ≥ 0}. The pass that sets the vertices' λ also gives every λ's range (and
    // their sums, for the vertex mean below); they are taken again only after a cut.
    let mut stats = LambdaStats::empty();
    for (out, p) in lam.verts.iter_mut().zip(&poly.verts[..poly.len]) {
        let (u, v) = (p[0], p[1]);
        *out = [u, v, 0.0, 0.0, 0.0, 0.0];
        for m in 0..4 {
            out[2 + m] = linear_on_face(&[corner[0][m], corner[1][m], corner[2][m]], u, v);
        }
        stats.add(out);
    }
    for m in 0..4 {
        if stats.hi[m] <= 0.0 {
            return Default::default(); // wholly outside face m
        }
        if stats.lo[m] < 0.0 {
            lam.clip_into(tmp, |v| v[2 + m]);
            std::mem::swap(&mut lam, &mut tmp);
            if lam.is_empty() {
                return Default::default();
            }
            stats = lambda_stats(lam);
        }
    }
    // λ_c: the smallest at the vertex mean, a point of the polygon.
    let mean = stats.sum;
    let mut c = 0;
    for m in 1..4 {
        c = if mean[m] < mean[c] { m } else { c };
    }
    let mut ig = integrate_uv(lam, |v| v[2 + c], true);
    let grad_row = |m: usize| {
        let r = &target.lambda_rows[m];
        Vector3::new(r[0], r[1], r[2])
    };
    let mut grad = if GRAD { grad_row(c) * ig.area } else { Vector3::zeros() };
    // min over the vertices of λ_k − λ_c, for every k at once.
    let mut below = [f64::INFINITY; 4];
    for v in &lam.verts[..lam.len] {
        for k in 0..4 {
            let d = v[2 + k] - v[2 + c];
            below[k] = if d < below[k] { d } else { below[k] };
        }
    }
    for k in (0..4).filter(|&k| k != c) {
        if below[k] >= 0.0 {
            continue;
        }
        // The sliver where λ_k is the smallest: λ_k ≤ λ_c and λ_k ≤ λ_m for the others.
        let (buf_a, buf_b) = sliver.split_at_mut(1);
        let (mut s, mut t) = (&mut buf_a[0], &mut buf_b[0]);
        lam.clip_into(s, |v| v[2 + c] - v[2 + k]);
        for m in others(c, k) {
            if s.is_empty() {
                break;
            }
            if min_over(s, |v| v[2 + m] - v[2 + k]) < 0.0 {
                s.clip_into(t, |v| v[2 + m] - v[2 + k]);
                std::mem::swap(&mut s, &mut t);
            }
        }
        if s.is_empty() {
            continue;
        }
        let d = integrate_uv(s, |v| v[2 + k] - v[2 + c], GRAD);
        if GRAD {
            grad += (grad_row(k) - grad_row(c)) * d.area;
        }
        ig.f += d.f;
        ig.fu += d.fu;
        ig.fv += d.fv;
    }
    if GRAD {
        gradient.set(grad * (4.0 * face.jacobian));
    }
    face.integrals_in_target(&ig, 4.0)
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
