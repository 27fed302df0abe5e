//! The rapier cross-check (method §5): the same punch-through scene on rapier3d, a general-purpose
//! rigid-body engine with an impulse-based contact solver instead of the penalty potential.
//!
//! What is shared with the native run, and what is rapier's own:
//! - **Blocks**: the same convex shapes (a convex-hull collider of each block's vertices, in its
//!   principal frame), the same poses and velocities (from a saved rubble), and the native
//!   mass and principal inertia (given to rapier, not recomputed).
//! - **Loads**: rapier's gravity is off; each block gets the native net buoyancy
//!   (ρ_w − ρ_i) V g at its centre of mass, re-applied every step (rapier keeps forces).
//! - **Boundaries**, from the same `Boundary` list as the native run: walls are rapier
//!   half-spaces; the sheet is a slab with a prismatic hole, built as one convex piece per
//!   hole side (the wedge between the side and the pool edge); the indenter is a kinematic
//!   convex prism with the same polygon, moved to −δ(t) before every step with the same
//!   `IndenterMotion`. Boundary friction combines with block friction by `Min`, so the
//!   scene's frictionless boundaries stay frictionless whatever μ.
//! - **Friction**: μ between blocks, `Coulomb` model (one friction cone per contact point)
//!   unless the scenario picks rapier's `Simplified` one.
//! - **Forces**: the force of the blocks on a boundary is the sum over the contacts the solver
//!   actually used (`solver_contacts`) of normal × impulse / Δt; rapier's `total_impulse`
//!   helpers also add up stale impulses of dropped points and are not used.
//! - Sleeping and CCD are off. rapier runs serially here: its output does not depend on the
//!   thread count.
//!
//! The model keeps a native `World` as its description of the scene (time, boundaries,
//! indenter motion, block poses), so the punch, the records and the analysis are the native
//! run's own code (`punch::PunchEngine`).

use crate::adapter::{from_parry, from_parry_rotation, to_parry, to_parry_rotation};
use crate::contact::bond_set::BondCounts;
use crate::experiment::punch::PunchEngine;
use crate::scene::boundary::Plane;
use crate::scene::{Boundary, BoundaryKind};
use crate::settings::{FrictionModel, RapierSettings};
use crate::world::{Instability, World};
use nalgebra::{Unit, Vector3};
use rapier3d_f64::prelude::{
    CoefficientCombineRule, ColliderBuilder, ColliderHandle, MassProperties, PairContacts, PhysicsWorld,
    RigidBodyBuilder, RigidBodyHandle, SpringCoefficients,
};

/// Thickness of the sheet slab in the rapier model (m): blocks only touch its bottom.
const SHEET_THICKNESS: f64 = 1.0;
/// Height of the indenter prism above its bottom face (m), enough to reach above the sheet.
const INDENTER_HEIGHT_ABOVE_SHEET: f64 = 1.0;

/// The scene on rapier.
pub struct RapierScene {
    /// The scene as a native world: time, boundaries, indenter motion, block poses.
    mirror: World,
    physics: PhysicsWorld,
    settings: RapierSettings,
    blocks: Vec<RigidBodyHandle>,
    block_colliders: Vec<ColliderHandle>,
    /// The colliders of each boundary of `mirror.boundaries`.
    boundary_colliders: Vec<Vec<ColliderHandle>>,
    indenter: Option<(usize, RigidBodyHandle)>,
    /// Force of the blocks on each boundary over the last step (N).
    boundary_force: Vec<Vector3<f64>>,
    friction: f64,
}

/// Vertices (x, z) of the convex polygon bounded by vertical planes given in angular order:
/// vertex i is where plane i meets plane i + 1.
pub fn polygon_of_planes(planes: &[Plane]) -> Vec<(f64, f64)> {
    let n = planes.len();
    (0..n)
        .map(|i| {
            let (a, b) = (&planes[i], &planes[(i + 1) % n]);
            // a.n·x = a.o, b.n·x = b.o in the x–z plane.
            let det = a.normal.x * b.normal.z - a.normal.z * b.normal.x;
            let x = (a.offset * b.normal.z - a.normal.z * b.offset) / det;
            let z = (a.normal.x * b.offset - a.offset * b.normal.x) / det;
            (x, z)
        })
        .collect()
}

/// Where the ray from `c` through `p` leaves the square |x − c.x|, |z − c.z| ≤ `half`.
fn ray_to_square(c: (f64, f64), p: (f64, f64), half: f64) -> (f64, f64) {
    let (dx, dz) = (p.0 - c.0, p.1 - c.1);
    let t = half / dx.abs().max(dz.abs());
    (c.0 + t * dx, c.1 + t * dz)
}

/// The convex pieces (x, z outlines) of a square of half side `half` around `c` with the
/// convex polygon `hole` (counter-clockwise around `c`, inside the square) cut out: for each
/// hole side, the part of the square inside the wedge from `c` through that side and beyond
/// the side. Each piece is the intersection of a wedge (< 180°), the square and a half-plane,
/// hence convex; together they tile the square minus the hole.
pub fn square_minus_polygon(c: (f64, f64), half: f64, hole: &[(f64, f64)]) -> Vec<Vec<(f64, f64)>> {
    let angle = |p: (f64, f64)| (p.1 - c.1).atan2(p.0 - c.0);
    let corners = [(half, half), (-half, half), (-half, -half), (half, -half)].map(|(x, z)| (c.0 + x, c.1 + z));
    let n = hole.len();
    (0..n)
        .map(|i| {
            let (a, b) = (hole[i], hole[(i + 1) % n]);
            let (ta, mut tb) = (angle(a), angle(b));
            if tb < ta {
                tb += 2.0 * std::f64::consts::PI;
            }
            let mut piece = vec![a, b, ray_to_square(c, b, half), ray_to_square(c, a, half)];
            for &k in &corners {
                let mut tk = angle(k);
                if tk < ta {
                    tk += 2.0 * std::f64::consts::PI;
                }
                if tk > ta && tk < tb {
                    piece.push(k);
                }
            }
            piece
        })
        .collect()
}

/// A vertical prism over an x–z outline, from y0 to y1, as rapier points.
fn prism(outline: &[(f64, f64)], y0: f64, y1: f64) -> Vec<rapier3d_f64::math::Vector> {
    outline
        .iter()
        .flat_map(|&(x, z)| [Vector3::new(x, y0, z), Vector3::new(x, y1, z)])
        .map(|v| to_parry(&v))
        .collect()
}

fn hull_collider(points: &[rapier3d_f64::math::Vector], what: &str) -> Result<ColliderBuilder, String> {
    ColliderBuilder::convex_hull(points).ok_or_else(|| format!("rapier could not build the convex hull of {what}"))
}

impl RapierScene {
    /// Builds the rapier model of the scene `w` (blocks at their poses and velocities, the
    /// same boundaries) with block friction `w.numerics.friction`.
    pub fn new(w: World, settings: &RapierSettings) -> Result<Self, String> {
        if w.boundaries
            .iter()
            .any(|b| matches!(b.kind, BoundaryKind::Indenter { rig: Some(_), .. }))
        {
            return Err(
                "the rapier model drives the indenter rigidly: cross-check a scenario without indenter.rig_stiffness_n_m"
                    .into(),
            );
        }
        let mut physics = PhysicsWorld::new();
        physics.gravity = to_parry(&Vector3::zeros());
        let ip = &mut physics.integration_parameters;
        ip.dt = settings.dt;
        ip.num_solver_iterations = settings.substeps;
        ip.contact_softness = SpringCoefficients {
            natural_frequency: settings.contact_natural_frequency,
            damping_ratio: settings.contact_damping_ratio,
        };
        ip.friction_model = match settings.friction_model {
            FrictionModel::Coulomb => rapier3d_f64::dynamics::FrictionModel::Coulomb,
            FrictionModel::Simplified => rapier3d_f64::dynamics::FrictionModel::Simplified,
        };
        ip.contact_recycling = settings.contact_recycling;
        ip.max_ccd_substeps = 0;

        let mu = w.numerics.friction;
        let mut blocks = Vec::with_capacity(w.bodies.len());
        let mut block_colliders = Vec::with_capacity(w.bodies.len());
        for j in 0..w.bodies.len() {
            let b = &w.bodies;
            let sh = &w.shapes[b.shape[j] as usize];
            let pose =
                rapier3d_f64::math::Pose::from_parts(to_parry(&b.position[j]), to_parry_rotation(&b.orientation[j]));
            let body = RigidBodyBuilder::dynamic()
                .pose(pose)
                .linvel(to_parry(&b.velocity[j]))
                .angvel(to_parry(&b.angular_velocity(j)))
                .additional_mass_properties(MassProperties::new(
                    to_parry(&Vector3::zeros()),
                    sh.mass,
                    to_parry(&sh.inertia),
                ))
                .can_sleep(false)
                .ccd_enabled(false);
            let h = physics.bodies.insert(body);
            let pts: Vec<_> = sh.vertices.iter().map(|p| to_parry(&p.coords)).collect();
            let collider = hull_collider(&pts, &format!("block {j}"))?
                .density(0.0)
                .friction(mu)
                .friction_combine_rule(CoefficientCombineRule::Average)
                .restitution(0.0);
            let c = physics.colliders.insert_with_parent(collider, h, &mut physics.bodies);
            blocks.push(h);
            block_colliders.push(c);
        }

        // Pool half side for the sheet's outline: the farthest vertical wall, or the blocks' extent.
        let mut half = w
            .boundaries
            .iter()
            .filter_map(|b| match &b.kind {
                BoundaryKind::HalfSpace { plane } if plane.normal.y.abs() < 1e-9 => Some(plane.offset.abs()),
                _ => None,
            })
            .fold(0.0, f64::max);
        if half == 0.0 {
            half = (0..w.bodies.len())
                .flat_map(|j| w.block_vertices(j).iter().map(|p| p.x.abs().max(p.z.abs())))
                .fold(1.0, f64::max);
        }
        let sheet_top = w
            .boundaries
            .iter()
            .find_map(|b| match &b.kind {
                BoundaryKind::Sheet { bottom_y, .. } => Some(bottom_y + SHEET_THICKNESS),
                _ => None,
            })
            .unwrap_or(0.0);

        let mut boundary_colliders = Vec::with_capacity(w.boundaries.len());
        let mut indenter = None;
        for (k, b) in w.boundaries.iter().enumerate() {
            let (body, shapes) = boundary_shapes(b, half, sheet_top)?;
            let h = physics.bodies.insert(body);
            let mut cs = Vec::new();
            for s in shapes {
                let s = s
                    .friction(b.friction)
                    .friction_combine_rule(CoefficientCombineRule::Min)
                    .restitution(0.0);
                cs.push(physics.colliders.insert_with_parent(s, h, &mut physics.bodies));
            }
            if matches!(b.kind, BoundaryKind::Indenter { .. }) {
                indenter = Some((k, h));
            }
            boundary_colliders.push(cs);
        }
        let n_boundaries = w.boundaries.len();
        // The mirror's clock counts rapier's steps from here: t = time_origin + (step − step_origin) Δt.
        let mut w = w;
        w.time_origin = w.time;
        w.step_origin = w.step_count;
        let mut scene = RapierScene {
            mirror: w,
            physics,
            settings: *settings,
            blocks,
            block_colliders,
            boundary_colliders,
            indenter,
            boundary_force: vec![Vector3::zeros(); n_boundaries],
            friction: mu,
        };
        scene.set_friction(mu);
        Ok(scene)
    }

    /// Lets the rubble settle on rapier's contacts for `settings.settle` seconds with the
    /// boundaries held (before the punch moves the indenter).
    pub fn settle(&mut self) -> Result<(), Instability> {
        let steps = (self.settings.settle / self.settings.dt).round() as u64;
        for _ in 0..steps {
            self.advance()?;
        }
        Ok(())
    }

    /// Force of the blocks on each collider in `colliders` over the last step (N), from the
    /// impulses the solver applied.
    fn force_on(&self, colliders: &[ColliderHandle]) -> Vector3<f64> {
        let dt = self.settings.dt;
        let mut f = Vector3::zeros();
        for &c in colliders {
            for pair in self.physics.narrow_phase.contact_pairs_with(c) {
                let PairContacts::Rigid(rc) = &pair.contacts else {
                    continue;
                };
                // The manifold normal points from collider1 to collider2; normal × impulse acts
                // on collider2.
                let sign = if pair.collider2 == c { 1.0 } else { -1.0 };
                for m in rc.solver_manifolds() {
                    let n = from_parry(m.data.normal);
                    for sc in &m.data.solver_contacts {
                        let idx = sc.contact_indices()[0] as usize;
                        f += n * (sign * m.points[idx].data.impulse / dt);
                    }
                }
            }
        }
        f
    }

    fn check_stability(&self) -> Result<(), Instability> {
        let max_speed = self.mirror.numerics.max_speed;
        for (j, &h) in self.blocks.iter().enumerate() {
            let rb = &self.physics.bodies[h];
            let v = from_parry(rb.linvel());
            let w = from_parry(rb.angvel());
            let speed = v.norm() + w.norm() * self.mirror.shapes[self.mirror.bodies.shape[j] as usize].bounding_radius;
            let finite = speed.is_finite() && from_parry(rb.translation()).iter().all(|x| x.is_finite());
            if !finite || speed > max_speed {
                return Err(Instability {
                    time: self.mirror.time,
                    step: self.mirror.step_count,
                    block: j,
                    what: if finite {
                        format!("moves at {speed:.3} m/s, above numerics.max_speed_m_s = {max_speed} m/s")
                    } else {
                        "has a non-finite position or velocity (NaN)".into()
                    },
                    remedy: "Lower rapier.dt_s or raise rapier.substeps.".into(),
                });
            }
        }
        Ok(())
    }
}

/// The rapier body and collider shapes of one boundary.
fn boundary_shapes(
    b: &Boundary,
    half: f64,
    sheet_top: f64,
) -> Result<(RigidBodyBuilder, Vec<ColliderBuilder>), String> {
    Ok(match &b.kind {
        BoundaryKind::HalfSpace { plane } => {
            // rapier's half-space is the side opposite its outward normal, through its origin.
            let body = RigidBodyBuilder::fixed().translation(to_parry(&(plane.normal * plane.offset)));
            (
                body,
                vec![ColliderBuilder::halfspace(Unit::new_unchecked(to_parry(&plane.normal)))],
            )
        }
        BoundaryKind::Sheet { bottom_y, hole, .. } => {
            let (y0, y1) = (*bottom_y, bottom_y + SHEET_THICKNESS);
            let pieces = if hole.is_empty() {
                vec![vec![(half, half), (-half, half), (-half, -half), (half, -half)]]
            } else {
                let poly = polygon_of_planes(hole);
                let n = poly.len() as f64;
                let c = (
                    poly.iter().map(|p| p.0).sum::<f64>() / n,
                    poly.iter().map(|p| p.1).sum::<f64>() / n,
                );
                square_minus_polygon(c, half, &poly)
            };
            let shapes = pieces
                .iter()
                .enumerate()
                .map(|(i, p)| hull_collider(&prism(p, y0, y1), &format!("sheet piece {i}")))
                .collect::<Result<_, _>>()?;
            (RigidBodyBuilder::fixed(), shapes)
        }
        BoundaryKind::Indenter { bottom_y0, radius, .. } => {
            // A cylinder of the same radius (the native 64-gon has the circle's area).
            let top = sheet_top.max(*bottom_y0) + INDENTER_HEIGHT_ABOVE_SHEET;
            let half_height = 0.5 * (top - bottom_y0);
            (
                RigidBodyBuilder::kinematic_position_based().can_sleep(false),
                vec![ColliderBuilder::cylinder(half_height, *radius)
                    .translation(to_parry(&Vector3::new(0.0, bottom_y0 + half_height, 0.0)))
                    .density(0.0)],
            )
        }
    })
}

impl PunchEngine for RapierScene {
    fn scene(&self) -> &World {
        &self.mirror
    }
    fn scene_mut(&mut self) -> &mut World {
        &mut self.mirror
    }

    /// One rapier step: buoyancy on every block, the indenter to −δ(t + Δt), the solver; then
    /// the mirror's time, poses and the boundary forces.
    fn advance(&mut self) -> Result<(), Instability> {
        let dt = self.settings.dt;
        for (j, &h) in self.blocks.iter().enumerate() {
            let rb = &mut self.physics.bodies[h];
            rb.reset_forces(false);
            rb.add_force(to_parry(&self.mirror.buoyancy(j)), false);
        }
        let m = &mut self.mirror;
        let t_next = m.time_origin + (m.step_count + 1 - m.step_origin) as f64 * dt;
        if let Some((k, h)) = self.indenter {
            if let BoundaryKind::Indenter { motion, .. } = &m.boundaries[k].kind {
                let delta = motion.displacement_and_speed(t_next).0;
                self.physics.bodies[h].set_next_kinematic_translation(to_parry(&Vector3::new(0.0, -delta, 0.0)));
            }
        }
        self.physics.step();
        m.time = t_next;
        m.step_count += 1;
        let bodies = &self.physics.bodies;
        m.place_blocks(self.blocks.iter().map(|&h| {
            let rb = &bodies[h];
            (from_parry(rb.translation()), from_parry_rotation(*rb.rotation()))
        }));
        for k in 0..self.boundary_colliders.len() {
            self.boundary_force[k] = self.force_on(&self.boundary_colliders[k]);
        }
        self.check_stability()
    }

    /// Fixed blocks become rapier fixed bodies (rapier, too, skips contacts between two of
    /// them); the mirror keeps the mask for the records.
    fn fix_blocks(&mut self, mask: Vec<bool>) -> Result<(), String> {
        for (j, &h) in self.blocks.iter().enumerate() {
            if mask.get(j).copied().unwrap_or(false) {
                self.physics.bodies[h].set_body_type(rapier3d_f64::prelude::RigidBodyType::Fixed, true);
            }
        }
        self.mirror.fix_blocks(mask)
    }

    fn boundary_force(&self, k: usize) -> Vector3<f64> {
        self.boundary_force[k]
    }

    fn set_friction(&mut self, mu: f64) {
        self.friction = mu;
        self.mirror.numerics.friction = mu;
        for &c in &self.block_colliders {
            self.physics.colliders[c].set_friction(mu);
        }
    }

    fn friction(&self) -> f64 {
        self.friction
    }

    fn resumable(&self) -> bool {
        false
    }

    fn freeze_bonds(&mut self, _rule: &crate::contact::bond_set::Freezing) -> Result<BondCounts, String> {
        Err("the rapier model has no freeze bonds: cross-check a scenario without [bonds]".into())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::boundary::prism_sides;

    /// The pieces of a square minus a regular polygon tile it: their areas add up to the
    /// square's minus the polygon's, to round-off.
    #[test]
    fn sheet_pieces_tile_the_square_minus_the_hole() {
        let shoelace = |p: &[(f64, f64)]| {
            // Area of the convex hull of the points (they are a convex set, unordered).
            let c = (
                p.iter().map(|q| q.0).sum::<f64>() / p.len() as f64,
                p.iter().map(|q| q.1).sum::<f64>() / p.len() as f64,
            );
            let mut q = p.to_vec();
            q.sort_by(|a, b| (a.1 - c.1).atan2(a.0 - c.0).total_cmp(&(b.1 - c.1).atan2(b.0 - c.0)));
            let n = q.len();
            0.5 * (0..n)
                .map(|i| q[i].0 * q[(i + 1) % n].1 - q[(i + 1) % n].0 * q[i].1)
                .sum::<f64>()
        };
        for sides in [4, 7, 64] {
            let hole = polygon_of_planes(&prism_sides(0.3, -0.2, 1.0, sides));
            let area_hole = shoelace(&hole);
            assert!((area_hole - std::f64::consts::PI).abs() < 1e-9, "hole area {area_hole}");
            let pieces = square_minus_polygon((0.3, -0.2), 4.0, &hole);
            let total: f64 = pieces.iter().map(|p| shoelace(p)).sum();
            assert!((total - (64.0 - area_hole)).abs() < 1e-9, "{sides} sides: {total}");
        }
    }
}
