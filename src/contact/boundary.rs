//! Contact between a block and an analytic boundary (walls, sheet, indenter): the block's
//! boundary triangles are clipped against the boundary solid, the boundary potential
//! φ_b = 4 d / h_b is integrated exactly, and the contact law is applied per element of the
//! block (method §2.5; the potential is documented in `scene::boundary`).

use super::law::{damping_and_friction, ContactLaw};
use super::pair::BodyView;
use super::potential::RoleSum;
use crate::geometry::clip::{integrate_linear, Polygon, PolygonIntegrals, MAX_VERTS};
#[cfg(test)]
use crate::scene::boundary::prism_sides;
use crate::scene::boundary::{Boundary, BoundaryKind, Plane};
use nalgebra::{Point3, Vector3};

/// Most planes a boundary solid may have (indenter: sides + bottom).
pub const MAX_PLANES: usize = 1024;

fn integrate_positions(
    poly: &Polygon<3>,
    normal: &Vector3<f64>,
    field: impl Fn(&Point3<f64>) -> f64,
) -> PolygonIntegrals {
    let mut xs = [Point3::origin(); MAX_VERTS];
    let mut phis = [0.0; MAX_VERTS];
    for i in 0..poly.len {
        xs[i] = Point3::from(poly.verts[i]);
        phis[i] = field(&xs[i]);
    }
    integrate_linear(&xs[..poly.len], &phis[..poly.len], normal)
}

fn triangle_normal(tri: &[Point3<f64>; 3]) -> Vector3<f64> {
    (tri[1] - tri[0]).cross(&(tri[2] - tri[0])).normalize()
}

#[inline]
fn plane_value(p: &Plane, v: &[f64; 3]) -> f64 {
    p.offset - (p.normal.x * v[0] + p.normal.y * v[1] + p.normal.z * v[2])
}

/// ∫ (4 d_min / h) over the part of `tri` inside the convex solid ∩_g {d_g ≥ 0}, where
/// d_min = min_g d_g is the depth below the nearest plane. The triangle is split into the
/// regions where each plane is the nearest ({d_f ≤ d_g ∀g}), on each of which the field is
/// linear. Planes that cannot be the nearest anywhere on the triangle are pruned: with
/// U = min_g max_vertices d_g an upper bound of d_min on the triangle, plane f can be the
/// nearest only if min_vertices d_f ≤ U.
/// The planes are `first` followed by `rest` (so a moving face needs no new list); `depths`
/// is scratch for the planes' smallest vertex depths, reused across the triangles of a block
/// (grown, never zeroed, per triangle).
pub fn triangle_in_solid(
    tri: &[Point3<f64>; 3],
    first: &Plane,
    rest: &[Plane],
    potential_depth: f64,
    depths: &mut Vec<f64>,
) -> PolygonIntegrals {
    let mut out = PolygonIntegrals::default();
    let g_count = (rest.len() + 1).min(MAX_PLANES);
    let plane = |g: usize| if g == 0 { first } else { &rest[g - 1] };
    if depths.len() < g_count {
        depths.resize(g_count, 0.0);
    }
    let dmin = &mut depths[..g_count];
    let mut u = f64::INFINITY;
    for g in 0..g_count {
        let p = plane(g);
        let d = [p.depth(&tri[0]), p.depth(&tri[1]), p.depth(&tri[2])];
        let hi = d[0].max(d[1]).max(d[2]);
        if hi <= 0.0 {
            return out; // the whole triangle is outside this face
        }
        dmin[g] = d[0].min(d[1]).min(d[2]);
        u = u.min(hi);
    }
    let base = Polygon::<3>::triangle(tri[0].coords.into(), tri[1].coords.into(), tri[2].coords.into());
    let scale = 4.0 / potential_depth;
    let normal = triangle_normal(tri);
    for f in 0..g_count {
        if dmin[f] > u {
            continue;
        }
        let pf = plane(f);
        let mut region = if dmin[f] < 0.0 {
            base.clip(|v| plane_value(pf, v))
        } else {
            base
        };
        for g in 0..g_count {
            if g == f || dmin[g] > u || region.is_empty() {
                continue;
            }
            let pg = plane(g);
            region = region.clip(|v| plane_value(pg, v) - plane_value(pf, v));
        }
        if !region.is_empty() {
            out += integrate_positions(&region, &normal, |x| scale * pf.depth(x));
        }
    }
    out
}

/// ∫ (4 d / h) of one plane's depth d over the part of `tri` with d ≥ 0 and inside every
/// `clip` plane (used for the sheet's hole).
fn triangle_in_halfspace_clipped(
    tri: &[Point3<f64>; 3],
    plane: &Plane,
    clip: &[Plane],
    potential_depth: f64,
) -> PolygonIntegrals {
    let d = [plane.depth(&tri[0]), plane.depth(&tri[1]), plane.depth(&tri[2])];
    if d.iter().all(|&x| x <= 0.0) {
        return PolygonIntegrals::default();
    }
    let mut poly = Polygon::<3>::triangle(tri[0].coords.into(), tri[1].coords.into(), tri[2].coords.into());
    if d.iter().any(|&x| x < 0.0) {
        poly = poly.clip(|v| plane_value(plane, v));
    }
    for c in clip {
        if poly.is_empty() {
            return PolygonIntegrals::default();
        }
        let mut any_out = false;
        let mut all_out = true;
        for v in &poly.verts[..poly.len] {
            let x = plane_value(c, v);
            any_out |= x < 0.0;
            all_out &= x <= 0.0;
        }
        if all_out {
            return PolygonIntegrals::default();
        }
        if any_out {
            poly = poly.clip(|v| plane_value(c, v));
        }
    }
    if poly.is_empty() {
        return PolygonIntegrals::default();
    }
    let scale = 4.0 / potential_depth;
    let normal = triangle_normal(tri);
    integrate_positions(&poly, &normal, |x| scale * plane.depth(x))
}

/// Whether triangle `tri` may reach into the sheet's hole of radius `radius` around the y
/// axis: its box's nearest point to the axis lies within 1.1 `radius`, which bounds the
/// circumradius of the hole's polygon (≥ 8 sides, as `Boundary::may_touch` uses). A triangle
/// that cannot has nothing inside the hole, so skipping the clipping changes no result.
#[inline]
fn may_reach_hole(tri: &[Point3<f64>; 3], radius: f64) -> bool {
    let nearest = |k: usize| {
        let (lo, hi) = (
            tri[0][k].min(tri[1][k]).min(tri[2][k]),
            tri[0][k].max(tri[1][k]).max(tri[2][k]),
        );
        lo.max(0.0) + (-hi).max(0.0)
    };
    let (dx, dz) = (nearest(0), nearest(2));
    let r = 1.1 * radius;
    dx * dx + dz * dz <= r * r
}

/// Potential integrals of one world-frame block triangle against a boundary at time t.
pub fn triangle_in_boundary(
    tri: &[Point3<f64>; 3],
    boundary: &Boundary,
    t: f64,
    potential_depth: f64,
    depths: &mut Vec<f64>,
) -> PolygonIntegrals {
    match &boundary.kind {
        BoundaryKind::HalfSpace { plane } => triangle_in_solid(tri, plane, &[], potential_depth, depths),
        BoundaryKind::Sheet {
            bottom_y,
            hole,
            hole_radius,
        } => {
            let plane = Plane {
                normal: -Vector3::y(),
                offset: -bottom_y,
            };
            let mut ig = triangle_in_halfspace_clipped(tri, &plane, &[], potential_depth);
            if !hole.is_empty() && ig.area > 0.0 && may_reach_hole(tri, *hole_radius) {
                let inside_hole = triangle_in_halfspace_clipped(tri, &plane, hole, potential_depth);
                ig.phi -= inside_hole.phi;
                ig.phi_x -= inside_hole.phi_x;
                ig.area -= inside_hole.area;
            }
            ig
        }
        BoundaryKind::Indenter { sides, radius, .. } => {
            let bottom = boundary.indenter_bottom(t).unwrap();
            let face = Plane {
                normal: -Vector3::y(),
                offset: -bottom,
            };
            // A triangle well inside the prism, nearer to the bottom than to every side, sees
            // the bottom face alone: each side's depth is then above the bottom's largest,
            // so `triangle_in_solid` would prune every side, and the result is the same.
            let sides = if clear_of_sides(tri, &face, *radius) {
                &[]
            } else {
                sides.as_slice()
            };
            triangle_in_solid(tri, &face, sides, potential_depth, depths)
        }
    }
}

/// Whether every side of the indenter (radius `radius`, ≥ 8 sides) lies deeper below every
/// point of `tri` than the bottom `face` at its deepest vertex: a side's depth at a point at
/// distance ρ from the axis is at least r_in − ρ, with the polygon's inradius
/// r_in = r √(π / (n tan(π/n))) ≥ 0.97 r for n ≥ 8.
#[inline]
fn clear_of_sides(tri: &[Point3<f64>; 3], face: &Plane, radius: f64) -> bool {
    let rho = tri.iter().map(|p| p.x * p.x + p.z * p.z).fold(0.0, f64::max).sqrt();
    let deepest = tri.iter().map(|p| face.depth(p)).fold(f64::NEG_INFINITY, f64::max);
    0.97 * radius - rho > deepest
}

/// Net contact action of a boundary on one block (world frame).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BoundaryWrench {
    /// Force on the block (N); the boundary receives −force.
    pub force: Vector3<f64>,
    /// Torque on the block about its centroid (N m).
    pub torque: Vector3<f64>,
    /// Torque on the boundary about its reference point (N m).
    pub torque_on_boundary: Vector3<f64>,
    pub active_elements: u32,
}

/// Contact of block `b` (world vertices `verts`) with `boundary` at time t: per element of
/// the block, f_φ = −s Σ_faces ∫ φ_b n dΓ, each polygon's force at its φ-weighted centroid,
/// then damping and friction (the boundary's μ) at the element's φ-weighted centroid.
pub fn block_boundary(
    law: &ContactLaw,
    b: &BodyView,
    verts: &[Point3<f64>],
    boundary: &Boundary,
    t: f64,
    potential_depth: f64,
) -> BoundaryWrench {
    let mut out = BoundaryWrench::default();
    let shape = b.shape;
    let law = ContactLaw {
        friction: boundary.friction,
        ..*law
    };
    let v_wall = boundary.velocity(t);
    let c = b.position;
    let p_ref = boundary.reference_point(t).coords;
    let mut depths = Vec::new();
    for e in 0..shape.tets.len() {
        let (s0, s1) = shape.tet_boundary[e];
        let mut sum = RoleSum::default();
        for bt in &shape.boundary[s0 as usize..s1 as usize] {
            let tri = bt.vertices.map(|i| verts[i as usize]);
            let ig = triangle_in_boundary(&tri, boundary, t, potential_depth, &mut depths);
            if ig.area > 0.0 {
                // Moments about the block centroid: shift x by −c.
                let shifted = PolygonIntegrals {
                    phi_x: ig.phi_x - c * ig.phi,
                    ..ig
                };
                sum.add_triangle(&shifted, &(b.rotation * bt.normal));
            }
        }
        if sum.is_empty() || !(sum.phi > 0.0) {
            continue;
        }
        let f_phi = sum.phi_n * (-law.penalty);
        let m_phi = sum.phi_x_cross_n * (-law.penalty);
        let r = sum.phi_x / sum.phi;
        let v_rel = b.velocity_at(&r) - v_wall;
        let Some(extra) = damping_and_friction(&law, &f_phi, sum.area, &v_rel) else {
            continue;
        };
        let f = f_phi + extra;
        let torque = m_phi + r.cross(&extra);
        out.active_elements += 1;
        out.force += f;
        out.torque += torque;
        // On the boundary: −f at the same points; about p_ref = −(torque + (c − p_ref) × f).
        out.torque_on_boundary -= torque + (c - p_ref).cross(&f);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    /// A random triangle of edges up to 1 m with a corner within `spread` of `centre`.
    fn triangle(rng: &mut rand_chacha::ChaCha8Rng, centre: Point3<f64>, spread: f64) -> [Point3<f64>; 3] {
        let mut jitter = |s: f64| {
            Vector3::new(
                rng.random_range(-s..s),
                rng.random_range(-s..s),
                rng.random_range(-s..s),
            )
        };
        let p0 = centre + jitter(spread);
        [p0, p0 + jitter(0.5), p0 + jitter(0.5)]
    }

    /// The early outs of the sheet's hole and the indenter's sides leave every integral
    /// bitwise as the full clipping gives it, on triangles strewn around the hole's rim and
    /// under and beside the indenter (a 4.7 m indenter with 64 sides, as at full scale).
    #[test]
    fn the_hole_and_side_early_outs_change_no_integral() {
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let (radius, depth) = (2.35, 0.1);
        let sheet = Boundary::sheet(0.0, radius, 64);
        let BoundaryKind::Sheet { hole, .. } = &sheet.kind else {
            unreachable!()
        };
        let face = Plane {
            normal: -Vector3::y(),
            offset: 0.0,
        };
        let sides = prism_sides(0.0, 0.0, radius, 64);
        let mut depths = Vec::new();
        let (mut skipped_hole, mut skipped_sides) = (0, 0);
        for k in 0..20_000 {
            let angle = rng.random_range(0.0..std::f64::consts::TAU);
            let r = rng.random_range(0.0..2.0 * radius);
            let at = Point3::new(r * angle.cos(), -0.05, r * angle.sin());
            let tri = triangle(&mut rng, at, 0.3);
            // The sheet: the hole's part subtracted only when the triangle may reach it.
            let gated = triangle_in_boundary(&tri, &sheet, 0.0, depth, &mut depths);
            let mut full = triangle_in_halfspace_clipped(&tri, &face, &[], depth);
            if full.area > 0.0 {
                let inside = triangle_in_halfspace_clipped(&tri, &face, hole, depth);
                full.phi -= inside.phi;
                full.phi_x -= inside.phi_x;
                full.area -= inside.area;
                skipped_hole += !may_reach_hole(&tri, radius) as u32;
            }
            assert_eq!(gated, full, "sheet, triangle {k}: {tri:?}");
            // The indenter (bottom at y = 0 here): the sides left out only when clear of them.
            let with = triangle_in_solid(&tri, &face, &sides, depth, &mut depths);
            let clear = clear_of_sides(&tri, &face, radius);
            let without = if clear {
                triangle_in_solid(&tri, &face, &[], depth, &mut depths)
            } else {
                with
            };
            skipped_sides += clear as u32;
            assert_eq!(with, without, "indenter, triangle {k}: {tri:?}");
        }
        assert!(
            skipped_hole > 1000 && skipped_sides > 1000,
            "{skipped_hole} {skipped_sides}"
        );
    }
}
