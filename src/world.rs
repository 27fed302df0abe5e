//! The simulation: blocks, boundaries and parameters, and the time step as one visible
//! sequence of stages (in the manner of Munjiza's Y code):
//!
//! 1. half kick with the forces of the last evaluation (v, L += ½ Δt F, T), and of a
//!    compliant indenter's rig, if there is one (`scene::Rig`: the indenter is then a body
//!    of its own on the rig's spring, integrated by the same scheme);
//! 2. drift (x += Δt v; free rotation of the orientation; the rigged indenter's δ += Δt δ̇),
//!    advance time;
//! 3. geometry: world vertices and bounding boxes of the blocks;
//! 4. broad phase: the neighbour list (rebuilt only when the margin is used up);
//! 5. contact: block pairs and block–boundary contacts, in parallel, reduced in a fixed
//!    order so the result does not depend on the thread count; plus buoyancy. Each listed
//!    pair clips only the faces its contact cache holds, and is searched in full again when
//!    its blocks have moved relative to each other by the skin (`contact_skin`). A fixed
//!    block's contacts with the static boundaries (walls, sheet) are kept from the last
//!    evaluation while nothing they depend on has changed (`StaticContacts`);
//!    Then the freeze bonds, if any were formed (method §2.7): each intact bond's force and
//!    moment from the relative motion of its blocks, beside the contact law (whose
//!    compression across the bond enters its shear strength); a bond that fails here
//!    transmits nothing from this evaluation on;
//! 6. half kick with the new forces (the blocks, and the rigged indenter);
//! 7. stability check (finite state, speeds below `Numerics::max_speed`).
//!
//! Damping and friction in stage 5 see the half-step velocities of stage 1.

use crate::broad_phase::NeighbourList;
use crate::contact::bond::BondPatch;
use crate::contact::bond_set::{Bond, BondCounts, BondEnd, BondSet, BondState, BondWrench, Freezing, Pose};
use crate::contact::refresh::{block_pair_refreshed, HeldPair};
use crate::contact::{
    block_boundary, block_pair, block_pair_cached, BodyView, BoundaryWrench, ContactLaw, FaceSet, PairCache,
    PairScratch, PairWrench,
};
use crate::dynamics::stability::{critical_time_step, CriticalStep};
use crate::dynamics::{integrator, Bodies, Numerics, Physics};
use crate::geometry::overlap::{overlap_vertices, planar_outline, PlacedBlock};
use crate::geometry::BlockShape;
use crate::scene::buoyancy::buoyancy;
use crate::scene::drag::WaterDrag;
use crate::scene::Boundary;
use crate::scene::BoundaryKind;
use nalgebra::{Point3, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};

/// When a step hands its contact evaluations to the thread pool. Below the thresholds it
/// evaluates them on the calling thread: handing a few hundred microseconds of work to the
/// pool saves little, and on a busy machine each hand-off waits for a worker to be scheduled
/// (the tests' 16-block scenes ran 20–40× slower with two other runs sharing the cores).
/// Results do not depend on the path taken: each pair is evaluated alone and the forces are
/// reduced in pair order either way (tests/determinism.rs checks both paths bitwise).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Parallelism {
    /// Fewest candidate block pairs evaluated in parallel.
    pub min_pairs: usize,
    /// Fewest blocks whose boundary contacts are evaluated in parallel: 1 µs of work per
    /// block in the packed-rubble bench, more under the indenter, so that the 206 blocks of
    /// the reduced punch spend a tenth of a step there, which on one thread held the step to
    /// 1.55 of 2 cores.
    pub min_blocks: usize,
}

impl Default for Parallelism {
    fn default() -> Self {
        Self {
            min_pairs: 256,
            min_blocks: 128,
        }
    }
}

impl Parallelism {
    /// Every evaluation goes through the pool, however small the scene.
    pub const ALWAYS: Self = Self {
        min_pairs: 0,
        min_blocks: 0,
    };
    /// Every evaluation stays on the calling thread.
    pub const NEVER: Self = Self {
        min_pairs: usize::MAX,
        min_blocks: usize::MAX,
    };
}

/// The default [`World::contact_skin`] (m): 2 mm, a few hundred steps of relative motion in a
/// settled rubble at Δt = 2e-4 s, while the faces it adds to each search stay few.
pub const DEFAULT_CONTACT_SKIN: f64 = 2e-3;

/// Initial state of one block.
#[derive(Clone, Debug)]
pub struct BlockInit {
    /// Index into the scene's shapes.
    pub shape: u32,
    /// Centroid position (m).
    pub position: Vector3<f64>,
    /// Orientation of the frame the shape was described in (body → world).
    pub orientation: UnitQuaternion<f64>,
    /// Centroid velocity (m/s).
    pub velocity: Vector3<f64>,
    /// Angular velocity, world frame (rad/s).
    pub angular_velocity: Vector3<f64>,
}

/// `x` > 0 rounded down to three significant digits (a time step that stays below `x`).
fn round_down(x: f64) -> f64 {
    let scale = 10f64.powi(2 - x.log10().floor() as i32);
    (x * scale).floor() / scale
}

/// Why a world could not be set up.
#[derive(Debug, thiserror::Error)]
pub enum SetupError {
    #[error("numerics.dt_s = {dt:e} s exceeds the critical time step estimate {:.4e} s (s = {penalty:e} N/m², c = {damping:e} N s/m³, set by block shape {}); use dt_s ≤ {:e} or set numerics.allow_dt_above_estimate = true to run anyway", .estimate.dt, .estimate.shape, round_down(.estimate.dt))]
    TimeStepTooLarge {
        dt: f64,
        penalty: f64,
        damping: f64,
        estimate: CriticalStep,
    },
    #[error("{0}")]
    Invalid(String),
}

/// A new scene that goes unstable within this many steps with Δt within the critical estimate
/// is taken to have started badly (deep overlaps, blocks outside the pool): its step is stable
/// for the contact stiffness, so the energy came from the initial positions.
pub const BAD_START_STEPS: u64 = 100;

/// A run that went unstable: what was seen, and where.
#[derive(Debug, Clone, thiserror::Error)]
#[error("the run became unstable at t = {time:.6} s (step {step}): block {block} {what}. Records written up to this point are kept. {remedy}")]
pub struct Instability {
    pub time: f64,
    pub step: u64,
    pub block: usize,
    pub what: String,
    /// What to change (names the scenario keys).
    pub remedy: String,
}

/// Wall time spent in each stage since the world was made.
#[derive(Clone, Copy, Debug, Default)]
pub struct StageTimings {
    pub integration: Duration,
    pub geometry: Duration,
    pub broad_phase: Duration,
    pub block_contacts: Duration,
    pub boundary_contacts: Duration,
    pub bonds: Duration,
}

/// Counts from the last force evaluation.
#[derive(Clone, Copy, Debug, Default)]
pub struct StepStats {
    pub candidate_pairs: usize,
    /// Block pairs with at least one active element pair.
    pub active_block_pairs: usize,
    pub tested_element_pairs: u64,
    /// Block pairs searched in full (the others were clipped from their contact caches).
    pub pair_searches: u64,
    /// Block pairs whose contacts were held (the contact refresh); the others were evaluated
    /// exactly.
    pub held_block_pairs: u64,
    pub active_element_pairs: u64,
    pub active_boundary_elements: u64,
    /// Block–boundary contacts taken from the last evaluation (`World::keep_static_contacts`).
    pub kept_boundary_contacts: u64,
}

/// The simulation state and its parameters.
pub struct World {
    pub shapes: Vec<BlockShape>,
    pub bodies: Bodies,
    pub boundaries: Vec<Boundary>,
    pub physics: Physics,
    pub numerics: Numerics,
    /// Simulated time (s).
    pub time: f64,
    /// Steps taken.
    pub step_count: u64,
    /// Time and step at the last change of Δt: t = time_origin + (step − step_origin) Δt,
    /// so that time is a product, not a running sum, and does not drift.
    pub time_origin: f64,
    pub step_origin: u64,
    /// The critical time-step estimate for this world.
    pub critical_step: Option<CriticalStep>,
    /// Warnings raised while setting up (e.g. Δt above the estimate with the override).
    pub warnings: Vec<String>,
    /// Net force of the blocks on each boundary (N), last evaluation.
    pub boundary_force: Vec<Vector3<f64>>,
    /// Torque of the blocks on each boundary about its reference point (N m).
    pub boundary_torque: Vec<Vector3<f64>>,
    pub timings: StageTimings,
    pub stats: StepStats,
    /// Which faces the contact kernel clips (the solver always uses `Boundary`).
    pub faces: FaceSet,
    /// Water drag, on while a rubble is generated, off for the punch (method §2.5).
    pub drag: Option<WaterDrag>,
    /// When contact evaluations go through the thread pool (not part of the physics).
    pub parallelism: Parallelism,
    /// The skin (m) of each block pair's contact cache: a pair is searched in full only when
    /// its blocks have moved relative to each other by this much since its last search, and
    /// otherwise only the faces found near contact are clipped. Not part of the physics: the
    /// forces are bitwise the same for any skin and with `None` (every pair searched in full
    /// at every step).
    pub contact_skin: Option<f64>,
    /// Whether a fixed block's contacts with the static boundaries are kept from one
    /// evaluation to the next while nothing they depend on changes (`StaticContacts`). Not
    /// part of the physics: the forces are bitwise the same either way.
    pub keep_static_contacts: bool,
    /// The freeze bonds (method §2.7), once `freeze_bonds` has formed them; `None`: the
    /// contacts are unbonded and the step has no bond stage.
    pub bonds: Option<BondSet>,
    /// Blocks held fixed (see `fix_blocks`); empty: every block moves.
    fixed: Vec<bool>,
    buoyancy: Vec<Vector3<f64>>,
    face_area: Vec<f64>,
    neighbours: NeighbourList,
    /// One contact cache per neighbour-list pair, in the list's order.
    pair_caches: Vec<PairCache>,
    /// The pairs `pair_caches` were last aligned to.
    cached_pairs: Vec<(u32, u32)>,
    /// Angular velocity of each block at the last force evaluation (rad/s).
    omega: Vec<Vector3<f64>>,
    vertex_offset: Vec<usize>,
    world_vertices: Vec<Point3<f64>>,
    aabbs: Vec<(Point3<f64>, Point3<f64>)>,
    radius: Vec<f64>,
    pair_results: Vec<PairWrench>,
    /// Clipping scratch of the calling thread's path (kept so that no step allocates it).
    serial_scratch: PairScratch,
    boundary_results: Vec<BoundaryWrench>,
    static_contacts: StaticContacts,
    bond_results: Vec<Option<BondWrench>>,
    total_force: Vec<Vector3<f64>>,
    total_torque: Vec<Vector3<f64>>,
}

impl World {
    /// Sets up a world and evaluates the forces of the initial state. Refuses a Δt above
    /// the critical estimate unless `numerics.allow_dt_above_estimate` is set.
    pub fn new(
        shapes: Vec<BlockShape>,
        blocks: &[BlockInit],
        boundaries: Vec<Boundary>,
        physics: Physics,
        numerics: Numerics,
    ) -> Result<Self, SetupError> {
        let mut bodies = Bodies::default();
        for (j, b) in blocks.iter().enumerate() {
            let sh = shapes.get(b.shape as usize).ok_or_else(|| {
                SetupError::Invalid(format!(
                    "block {j} names shape {} but there are {} shapes",
                    b.shape,
                    shapes.len()
                ))
            })?;
            bodies.push(
                b.shape,
                sh,
                b.position,
                b.orientation * sh.principal_rotation,
                b.velocity,
                b.angular_velocity,
            );
        }
        let critical_step = critical_time_step(
            &shapes,
            numerics.penalty,
            numerics.damping,
            numerics.boundary_potential_depth,
            0.0,
        );
        let mut warnings = Vec::new();
        if let Some(est) = &critical_step {
            if numerics.dt > est.dt && !blocks.is_empty() {
                if numerics.allow_dt_above_estimate {
                    warnings.push(format!("warning: dt_s = {:e} s is above the critical time step estimate {:.3e} s; the run may go unstable", numerics.dt, est.dt));
                } else {
                    return Err(SetupError::TimeStepTooLarge {
                        dt: numerics.dt,
                        penalty: numerics.penalty,
                        damping: numerics.damping,
                        estimate: est.clone(),
                    });
                }
            }
        }
        let buoy = bodies
            .shape
            .iter()
            .map(|&s| {
                buoyancy(
                    physics.water_density,
                    shapes[s as usize].density,
                    shapes[s as usize].volume,
                    physics.gravity,
                )
            })
            .collect();
        let mut vertex_offset = Vec::with_capacity(bodies.len() + 1);
        let mut off = 0;
        for &s in &bodies.shape {
            vertex_offset.push(off);
            off += shapes[s as usize].vertices.len();
        }
        vertex_offset.push(off);
        let radius = bodies
            .shape
            .iter()
            .map(|&s| shapes[s as usize].bounding_radius)
            .collect();
        let shape_face_area: Vec<f64> = shapes.iter().map(|s| s.max_face_area()).collect();
        let bodies_face_area = bodies.shape.iter().map(|&s| shape_face_area[s as usize]).collect();
        let n = bodies.len();
        let nb = boundaries.len();
        let mut w = World {
            shapes,
            bodies,
            boundaries,
            physics,
            numerics,
            time: 0.0,
            step_count: 0,
            time_origin: 0.0,
            step_origin: 0,
            critical_step,
            warnings,
            boundary_force: vec![Vector3::zeros(); nb],
            boundary_torque: vec![Vector3::zeros(); nb],
            timings: StageTimings::default(),
            stats: StepStats::default(),
            faces: FaceSet::Boundary,
            drag: None,
            parallelism: Parallelism::default(),
            contact_skin: Some(DEFAULT_CONTACT_SKIN),
            keep_static_contacts: true,
            bonds: None,
            fixed: Vec::new(),
            face_area: bodies_face_area,
            buoyancy: buoy,
            neighbours: NeighbourList::new(numerics.neighbour_margin),
            pair_caches: Vec::new(),
            cached_pairs: Vec::new(),
            omega: Vec::new(),
            vertex_offset,
            world_vertices: vec![Point3::origin(); off],
            aabbs: vec![(Point3::origin(), Point3::origin()); n],
            radius,
            pair_results: Vec::new(),
            serial_scratch: PairScratch::default(),
            boundary_results: vec![BoundaryWrench::default(); n * nb],
            static_contacts: StaticContacts::default(),
            bond_results: Vec::new(),
            total_force: vec![Vector3::zeros(); n],
            total_torque: vec![Vector3::zeros(); n],
        };
        w.update_geometry();
        w.neighbours
            .update(&w.bodies.position, &w.bodies.orientation, &w.radius, &w.aabbs);
        w.compute_forces();
        Ok(w)
    }

    /// Replaces the numerical parameters mid-run (e.g. generation-only numerics), with the
    /// same critical-step check as at set-up.
    pub fn set_numerics(&mut self, numerics: Numerics) -> Result<(), SetupError> {
        let est = self.critical_step_with(&numerics);
        if let Some(est) = &est {
            if numerics.dt > est.dt && !numerics.allow_dt_above_estimate {
                return Err(SetupError::TimeStepTooLarge {
                    dt: numerics.dt,
                    penalty: numerics.penalty,
                    damping: numerics.damping,
                    estimate: est.clone(),
                });
            }
        }
        // The time is counted in steps of the current dt from here on.
        self.time_origin = self.time;
        self.step_origin = self.step_count;
        self.critical_step = est;
        self.numerics = numerics;
        Ok(())
    }

    /// The critical time-step estimate of this world's shapes and bonds with `numerics`.
    pub fn critical_step_with(&self, numerics: &Numerics) -> Option<CriticalStep> {
        critical_time_step(
            &self.shapes,
            numerics.penalty,
            numerics.damping,
            numerics.boundary_potential_depth,
            self.bonds.as_ref().map_or(0.0, BondSet::stiffness_bound),
        )
    }

    /// Freezes the contacts of the current state into bonds (method §2.7): each block pair
    /// whose blocks overlap is drawn with probability `rule.fraction` (in the neighbour
    /// list's pair order, from `rule.seed`) and bonded over `rule.area_ratio` of the patch of
    /// its common volume (grown by `rule.gap`); with `rule.to_sheet`, so is each block pressing into the sheet's
    /// underside away from its hole. Leaves the forces of the state alone. Replaces any bonds
    /// there were. Refuses (and forms none) when the bond stiffness puts Δt above the
    /// critical estimate, unless `numerics.allow_dt_above_estimate` is set.
    pub fn freeze_bonds(&mut self, rule: &Freezing) -> Result<BondCounts, SetupError> {
        let mut rng = ChaCha8Rng::seed_from_u64(rule.seed);
        let mut bonds = Vec::new();
        for &(i, j) in self.neighbours.pairs() {
            let (i, j) = (i as usize, j as usize);
            let ((lo_a, hi_a), (lo_b, hi_b)) = (&self.aabbs[i], &self.aabbs[j]);
            if !crate::contact::pair::overlaps(lo_a, hi_a, lo_b, hi_b) {
                continue;
            }
            let (a, b) = (self.placed(i), self.placed(j));
            let mut points = overlap_vertices(&a, &b, 0.0);
            if points.is_empty() || rng.random::<f64>() >= rule.fraction {
                continue;
            }
            if rule.gap > 0.0 {
                points = overlap_vertices(&a, &b, rule.gap);
            }
            let normals: Vec<_> = a.planes.iter().chain(&b.planes).map(|(n, _)| *n).collect();
            let towards = self.bodies.position[j] - self.bodies.position[i];
            let poses = (&self.pose(i), &self.pose(j));
            bonds.extend(bond_over(
                &points,
                &normals,
                &towards,
                rule.area_ratio,
                i,
                BondEnd::Block(j as u32),
                poses,
            ));
        }
        if rule.to_sheet {
            for (k, bd) in self.boundaries.iter().enumerate() {
                let BoundaryKind::Sheet {
                    bottom_y, hole_radius, ..
                } = bd.kind
                else {
                    continue;
                };
                for j in 0..self.bodies.len() {
                    if self.aabbs[j].1.y <= bottom_y {
                        continue;
                    }
                    let corners = sheet_underside(&self.aabbs[j], bottom_y);
                    let (block, ice) = (self.placed(j), sheet_ice(&corners));
                    let mut points = overlap_vertices(&block, &ice, 0.0);
                    if points.is_empty() || rng.random::<f64>() >= rule.fraction {
                        continue;
                    }
                    if rule.gap > 0.0 {
                        points = overlap_vertices(&block, &ice, rule.gap);
                    }
                    if points.iter().all(|p| p.x.hypot(p.z) > hole_radius) {
                        let poses = (&self.pose(j), &Pose::WORLD);
                        bonds.extend(bond_over(
                            &points,
                            &[Vector3::y()],
                            &Vector3::y(),
                            rule.area_ratio,
                            j,
                            BondEnd::Boundary(k as u32),
                            poses,
                        ));
                    }
                }
            }
        }
        let set = BondSet {
            law: (&rule.law).into(),
            area_ratio: rule.area_ratio,
            formed_at_s: self.time,
            bonds,
        };
        let counts = set.counts();
        let previous = self.bonds.replace(set);
        let est = self.critical_step_with(&self.numerics);
        if let Some(est) = &est {
            if self.numerics.dt > est.dt && !self.numerics.allow_dt_above_estimate {
                self.bonds = previous;
                return Err(SetupError::Invalid(format!(
                    "numerics.dt_s = {:e} s exceeds the critical time step estimate {:.4e} s of the bonded rubble (bonds.normal_stiffness_n_m3 = {:e}, bonds.shear_stiffness_n_m3 = {:e}, bonds.area_ratio = {}); use dt_s ≤ {:e} or softer bonds",
                    self.numerics.dt, est.dt, rule.law.normal_stiffness, rule.law.shear_stiffness, rule.area_ratio, round_down(est.dt)
                )));
            }
        }
        self.critical_step = est;
        Ok(counts)
    }

    /// Block j as the overlap geometry takes it: world vertices, boundary triangles, planes.
    fn placed(&self, j: usize) -> PlacedBlock<'_> {
        let sh = &self.shapes[self.bodies.shape[j] as usize];
        let (r, c) = (&self.bodies.rotation[j], &self.bodies.position[j]);
        PlacedBlock {
            vertices: self.block_vertices(j),
            triangles: sh.boundary.iter().map(|t| t.vertices).collect(),
            planes: sh
                .face_planes
                .iter()
                .map(|(n, o)| {
                    let n = r * n;
                    (n, o + n.dot(c))
                })
                .collect(),
        }
    }

    fn pose(&self, j: usize) -> Pose {
        Pose {
            position: self.bodies.position[j],
            orientation: self.bodies.orientation[j],
        }
    }

    /// Holds the blocks with `mask[j]` fixed: a far field the scene does not need to move
    /// (`punch.active_radius_m`). A fixed block keeps its pose, has no velocity, and no net
    /// load acts on it; the contacts of two fixed blocks are not evaluated (they would move
    /// nothing), while a fixed block's contacts with moving blocks and boundaries are, so the
    /// moving blocks feel it as a rigid support. An empty mask frees every block.
    pub fn fix_blocks(&mut self, mask: Vec<bool>) -> Result<(), String> {
        if !mask.is_empty() && mask.len() != self.bodies.len() {
            return Err(format!(
                "a mask of {} blocks for a world of {}",
                mask.len(),
                self.bodies.len()
            ));
        }
        self.fixed = mask;
        for j in 0..self.bodies.len() {
            if self.is_fixed(j) {
                self.bodies.velocity[j] = Vector3::zeros();
                self.bodies.angular_momentum[j] = Vector3::zeros();
                self.total_force[j] = Vector3::zeros();
                self.total_torque[j] = Vector3::zeros();
            }
        }
        Ok(())
    }

    /// Whether block j is held fixed.
    #[inline]
    pub fn is_fixed(&self, j: usize) -> bool {
        self.fixed.get(j).copied().unwrap_or(false)
    }

    /// The fixed-block mask (empty: every block moves).
    pub fn fixed_mask(&self) -> &[bool] {
        &self.fixed
    }

    /// How many blocks are held fixed.
    pub fn fixed_blocks(&self) -> usize {
        self.fixed.iter().filter(|&&f| f).count()
    }

    /// The contact law of block–block contacts.
    pub fn contact_law(&self) -> ContactLaw {
        ContactLaw {
            penalty: self.numerics.penalty,
            damping: self.numerics.damping,
            friction: self.numerics.friction,
            slip_epsilon: self.numerics.slip_epsilon,
        }
    }

    /// One time step (see the module docs for the stages).
    pub fn step(&mut self) -> Result<(), Instability> {
        let dt = self.numerics.dt;
        let t0 = Instant::now();
        integrator::kick(&mut self.bodies, &self.total_force, &self.total_torque, 0.5 * dt);
        self.kick_rigs(0.5 * dt);
        let parallel = self.bodies.len() >= self.parallelism.min_blocks;
        integrator::drift(&mut self.bodies, dt, parallel);
        self.drift_rigs(dt);
        self.time = self.time_origin + (self.step_count + 1 - self.step_origin) as f64 * dt;
        self.step_count += 1;
        let t1 = Instant::now();
        self.timings.integration += t1 - t0;
        self.update_geometry();
        let t2 = Instant::now();
        self.timings.geometry += t2 - t1;
        self.neighbours.update(
            &self.bodies.position,
            &self.bodies.orientation,
            &self.radius,
            &self.aabbs,
        );
        self.timings.broad_phase += t2.elapsed();
        self.compute_forces();
        let t3 = Instant::now();
        integrator::kick(&mut self.bodies, &self.total_force, &self.total_torque, 0.5 * dt);
        self.kick_rigs(0.5 * dt);
        self.timings.integration += t3.elapsed();
        self.check_stability()
    }

    /// Stages 1 and 6, the rig: δ̇ += h δ̈ for each rigged indenter whose drive has started,
    /// with the rubble's force of the last evaluation. A rig without a preload F_0 (one the
    /// punch did not set) takes the indenter force of the first kick.
    fn kick_rigs(&mut self, h: f64) {
        let t = self.time;
        for (b, f) in self.boundaries.iter_mut().zip(&self.boundary_force) {
            if let BoundaryKind::Indenter {
                motion, rig: Some(rig), ..
            } = &mut b.kind
            {
                if t >= motion.start_time {
                    let up = f.y;
                    rig.preload.get_or_insert(up);
                    rig.speed += h * rig.acceleration(motion.displacement_and_speed(t), up);
                }
            }
        }
    }

    /// Stage 2, the rig: δ += Δt δ̇ of each rigged indenter.
    fn drift_rigs(&mut self, dt: f64) {
        for b in &mut self.boundaries {
            if let BoundaryKind::Indenter { rig: Some(rig), .. } = &mut b.kind {
                rig.delta += dt * rig.speed;
            }
        }
    }

    /// Stage 3: world vertices and boxes of every block (sequential: a few matrix–vector
    /// products per block, small beside the contact stage).
    fn update_geometry(&mut self) {
        let (shapes, bodies) = (&self.shapes, &self.bodies);
        for j in 0..bodies.len() {
            let sh = &shapes[bodies.shape[j] as usize];
            let (r, c) = (&bodies.rotation[j], &bodies.position[j]);
            let verts = &mut self.world_vertices[self.vertex_offset[j]..self.vertex_offset[j + 1]];
            let mut lo = Point3::new(f64::INFINITY, f64::INFINITY, f64::INFINITY);
            let mut hi = -lo;
            for (w, p) in verts.iter_mut().zip(&sh.vertices) {
                *w = Point3::from(r * p.coords + c);
                lo = lo.inf(w);
                hi = hi.sup(w);
            }
            self.aabbs[j] = (lo, hi);
        }
    }

    fn view(&self, j: usize) -> BodyView<'_> {
        self.view_spinning(j, self.bodies.angular_velocity(j))
    }

    fn view_spinning(&self, j: usize, omega: Vector3<f64>) -> BodyView<'_> {
        let b = &self.bodies;
        BodyView {
            shape: &self.shapes[b.shape[j] as usize],
            position: b.position[j],
            rotation: b.rotation[j],
            velocity: b.velocity[j],
            omega,
        }
    }

    /// Stage 5: all contact forces and buoyancy.
    fn compute_forces(&mut self) {
        let t0 = Instant::now();
        let law = self.contact_law();
        let faces = self.faces;
        let mut results = std::mem::take(&mut self.pair_results);
        let mut scratch = std::mem::take(&mut self.serial_scratch);
        let mut caches = std::mem::take(&mut self.pair_caches);
        align_caches(&mut caches, &mut self.cached_pairs, self.neighbours.pairs());
        let skin = self.contact_skin.filter(|_| faces == FaceSet::Boundary);
        // The contact refresh holds contacts in the pairs' caches, so it needs them.
        let refresh = Some(self.numerics.contact_refresh).filter(|r| !r.is_exact() && skin.is_some());
        // ω of each block once, not once per pair it is in.
        let mut omega = std::mem::take(&mut self.omega);
        omega.clear();
        omega.extend((0..self.bodies.len()).map(|j| self.bodies.angular_velocity(j)));
        {
            let this = &*self;
            let pair = |scratch: &mut PairScratch, (&(i, j), cache): (&(u32, u32), &mut PairCache)| {
                let (i, j) = (i as usize, j as usize);
                if this.is_fixed(i) && this.is_fixed(j) {
                    return PairWrench::default();
                }
                let (a, b) = (this.view_spinning(i, omega[i]), this.view_spinning(j, omega[j]));
                match (skin, &refresh) {
                    (Some(skin), Some(refresh)) => block_pair_refreshed(&law, &a, &b, cache, skin, refresh, scratch),
                    (Some(skin), None) => block_pair_cached(&law, &a, &b, cache, skin, scratch),
                    (None, _) => block_pair(&law, &a, &b, faces, scratch),
                }
            };
            let pairs = this.neighbours.pairs();
            if pairs.len() < this.parallelism.min_pairs {
                results.clear();
                results.extend(pairs.iter().zip(caches.iter_mut()).map(|p| pair(&mut scratch, p)));
            } else {
                pairs
                    .par_iter()
                    .zip(caches.par_iter_mut())
                    .map_init(PairScratch::default, pair)
                    .collect_into_vec(&mut results);
            }
        }
        self.pair_caches = caches;
        self.pair_results = results;
        self.serial_scratch = scratch;
        let t1 = Instant::now();
        self.timings.block_contacts += t1 - t0;
        let nb = self.boundaries.len();
        let mut kept_boundary_contacts = 0;
        if nb > 0 {
            let mut results = std::mem::take(&mut self.boundary_results);
            let mut kept = std::mem::take(&mut self.static_contacts);
            kept.align(&self.boundaries, &self.numerics, self.bodies.len());
            let this = &*self;
            let statics = this.boundaries.iter().filter(|b| b.is_static()).count();
            let reused = AtomicUsize::new(0);
            let block = |(j, (out, key)): (usize, (&mut [BoundaryWrench], &mut Option<StateBits>))| {
                let now = (this.keep_static_contacts && this.is_fixed(j)).then(|| StateBits::of(&this.bodies, j));
                let reuse = now.is_some() && *key == now;
                *key = now;
                if reuse {
                    reused.fetch_add(statics, Ordering::Relaxed);
                }
                let (lo, hi) = &this.aabbs[j];
                let verts = &this.world_vertices[this.vertex_offset[j]..this.vertex_offset[j + 1]];
                for (k, bd) in this.boundaries.iter().enumerate() {
                    if reuse && bd.is_static() {
                        continue;
                    }
                    out[k] = if bd.may_touch(lo, hi, this.time) {
                        block_boundary(
                            &law,
                            &this.view_spinning(j, omega[j]),
                            verts,
                            bd,
                            this.time,
                            this.numerics.boundary_potential_depth,
                        )
                    } else {
                        BoundaryWrench::default()
                    };
                }
            };
            if this.bodies.len() < this.parallelism.min_blocks {
                results
                    .chunks_mut(nb)
                    .zip(kept.state.iter_mut())
                    .enumerate()
                    .for_each(block);
            } else {
                results
                    .par_chunks_mut(nb)
                    .zip(kept.state.par_iter_mut())
                    .enumerate()
                    .for_each(block);
            }
            self.boundary_results = results;
            self.static_contacts = kept;
            kept_boundary_contacts = reused.into_inner() as u64;
        }
        self.timings.boundary_contacts += t1.elapsed();
        if self.bonds.is_some() {
            let t2 = Instant::now();
            self.bond_wrenches();
            self.timings.bonds += t2.elapsed();
        }

        // Deterministic reduction, in pair and block order.
        let b = &mut self.bodies;
        for f in b.contact_force.iter_mut().chain(b.contact_torque.iter_mut()) {
            *f = Vector3::zeros();
        }
        let mut stats = StepStats {
            candidate_pairs: self.pair_results.len(),
            kept_boundary_contacts,
            ..Default::default()
        };
        for (w, &(i, j)) in self.pair_results.iter().zip(self.neighbours.pairs()) {
            stats.tested_element_pairs += w.tested_element_pairs as u64;
            stats.pair_searches += w.searched as u64;
            stats.held_block_pairs += w.held as u64;
            if w.active_element_pairs == 0 {
                continue;
            }
            stats.active_element_pairs += w.active_element_pairs as u64;
            stats.active_block_pairs += 1;
            b.contact_force[i as usize] += w.force;
            b.contact_force[j as usize] -= w.force;
            b.contact_torque[i as usize] += w.torque_a;
            b.contact_torque[j as usize] += w.torque_b;
        }
        for f in self.boundary_force.iter_mut().chain(self.boundary_torque.iter_mut()) {
            *f = Vector3::zeros();
        }
        if nb > 0 {
            for (j, ws) in self.boundary_results.chunks(nb).enumerate() {
                for (k, w) in ws.iter().enumerate() {
                    if w.active_elements == 0 {
                        continue;
                    }
                    stats.active_boundary_elements += w.active_elements as u64;
                    b.contact_force[j] += w.force;
                    b.contact_torque[j] += w.torque;
                    self.boundary_force[k] -= w.force;
                    self.boundary_torque[k] += w.torque_on_boundary;
                }
            }
        }
        if let Some(set) = &mut self.bonds {
            for (bond, w) in set.bonds.iter_mut().zip(&self.bond_results) {
                let Some(w) = w else { continue };
                let a = bond.a as usize;
                b.contact_force[a] -= w.force_b;
                b.contact_torque[a] += w.torque_a;
                match bond.b {
                    BondEnd::Block(j) => {
                        b.contact_force[j as usize] += w.force_b;
                        b.contact_torque[j as usize] += w.torque_b;
                    }
                    BondEnd::Boundary(k) => {
                        let k = k as usize;
                        let p_ref = self.boundaries[k].reference_point(self.time).coords;
                        self.boundary_force[k] += w.force_b;
                        self.boundary_torque[k] += w.torque_b - p_ref.cross(&w.force_b);
                    }
                }
                bond.state = match w.response.broken {
                    Some(mode) => BondState::Broken { mode, time: self.time },
                    None => BondState::Intact {
                        damage: w.response.damage,
                    },
                };
            }
        }
        for j in 0..b.len() {
            self.total_force[j] = b.contact_force[j] + self.buoyancy[j];
            self.total_torque[j] = b.contact_torque[j];
        }
        if let Some(drag) = &self.drag {
            for j in 0..b.len() {
                let (f, t) = drag.force_and_torque(self.face_area[j], self.radius[j], &b.velocity[j], &omega[j]);
                self.total_force[j] += f;
                self.total_torque[j] += t;
            }
        }
        for (j, _) in self.fixed.iter().enumerate().filter(|(_, &f)| f) {
            self.total_force[j] = Vector3::zeros();
            self.total_torque[j] = Vector3::zeros();
        }
        self.omega = omega;
        self.stats = stats;
    }

    /// Stage 5, bonds: the wrench of every intact bond at the current poses, with the force
    /// of its blocks' contact from this evaluation (block pairs, then boundaries), in
    /// parallel above `parallelism.min_pairs` bonds (each bond alone; reduced in bond order).
    /// A bond between two fixed bodies (blocks held by `fix_blocks`, or a boundary) is skipped.
    fn bond_wrenches(&mut self) {
        let mut results = std::mem::take(&mut self.bond_results);
        let this = &*self;
        let set = this.bonds.as_ref().expect("called with bonds");
        let law = set.law.law();
        let pairs = this.neighbours.pairs();
        let nb = this.boundaries.len();
        let eval = |bond: &Bond| {
            let a = bond.a as usize;
            let (pb, b_fixed, contact) = match bond.b {
                BondEnd::Block(j) => (
                    this.pose(j as usize),
                    this.is_fixed(j as usize),
                    pairs
                        .binary_search(&(bond.a, j))
                        .map_or(Vector3::zeros(), |k| this.pair_results[k].force),
                ),
                BondEnd::Boundary(k) => (Pose::WORLD, true, this.boundary_results[a * nb + k as usize].force),
            };
            if b_fixed && this.is_fixed(a) {
                return None;
            }
            bond.wrench(&law, &this.pose(a), &pb, &contact)
        };
        if set.bonds.len() < this.parallelism.min_pairs {
            results.clear();
            results.extend(set.bonds.iter().map(eval));
        } else {
            set.bonds.par_iter().map(eval).collect_into_vec(&mut results);
        }
        self.bond_results = results;
    }

    /// Stage 7: stop on a non-finite state or a block faster than `max_speed`.
    fn check_stability(&self) -> Result<(), Instability> {
        let b = &self.bodies;
        for j in 0..b.len() {
            let v = b.velocity[j].norm();
            let w = b.angular_velocity(j).norm();
            let speed = v + w * self.radius[j];
            let finite = b.position[j]
                .iter()
                .chain(b.velocity[j].iter())
                .chain(b.angular_momentum[j].iter())
                .all(|x| x.is_finite())
                && b.orientation[j].coords.iter().all(|x| x.is_finite());
            if !finite || !(speed <= self.numerics.max_speed) {
                let what = if finite {
                    format!(
                        "moves at {speed:.3} m/s, above numerics.max_speed_m_s = {} m/s",
                        self.numerics.max_speed
                    )
                } else {
                    "has a non-finite position or velocity (NaN)".to_string()
                };
                let estimate = self.critical_step.as_ref().map_or(f64::NAN, |c| c.dt);
                let remedy = if self.step_count <= BAD_START_STEPS && self.numerics.dt <= estimate {
                    format!(
                        "It happened within the first {BAD_START_STEPS} steps of a new scene, so its start is the likely cause rather than Δt: blocks that overlap deeply, or start outside the pool or inside a boundary. Check the initial positions; with a sound start, lower numerics.dt_s (critical estimate {estimate:.3e} s)."
                    )
                } else {
                    format!(
                        "Lower numerics.dt_s (critical estimate {estimate:.3e} s), or raise numerics.damping_n_s_m3."
                    )
                };
                return Err(Instability {
                    time: self.time,
                    step: self.step_count,
                    block: j,
                    what,
                    remedy,
                });
            }
        }
        Ok(())
    }

    /// Buoyancy force on block j (N).
    pub fn buoyancy(&self, j: usize) -> Vector3<f64> {
        self.buoyancy[j]
    }

    /// Total kinetic energy of the blocks (J).
    pub fn kinetic_energy(&self) -> f64 {
        (0..self.bodies.len()).map(|j| self.bodies.kinetic_energy(j)).sum()
    }

    /// Total linear momentum (kg m/s).
    pub fn linear_momentum(&self) -> Vector3<f64> {
        (0..self.bodies.len())
            .map(|j| self.bodies.velocity[j] * self.bodies.mass[j])
            .sum()
    }

    /// Total angular momentum about the world origin (kg m²/s).
    pub fn angular_momentum(&self) -> Vector3<f64> {
        let b = &self.bodies;
        (0..b.len())
            .map(|j| b.angular_momentum[j] + b.position[j].cross(&(b.velocity[j] * b.mass[j])))
            .sum()
    }

    /// World vertices of block j (m), as of the last geometry update.
    pub fn block_vertices(&self, j: usize) -> &[Point3<f64>] {
        &self.world_vertices[self.vertex_offset[j]..self.vertex_offset[j + 1]]
    }

    /// The neighbour list's candidate pairs (i < j), sorted.
    pub fn neighbour_pairs(&self) -> &[(u32, u32)] {
        self.neighbours.pairs()
    }

    /// Kinematic view of block j for the contact kernel.
    pub fn body_view(&self, j: usize) -> BodyView<'_> {
        self.view(j)
    }

    /// Number of neighbour-list rebuilds so far.
    pub fn neighbour_rebuilds(&self) -> u64 {
        self.neighbours.rebuilds
    }

    /// Recomputes the world vertices, boxes and the neighbour list from the current poses
    /// (after a state was restored), without touching the forces.
    pub fn refresh_geometry(&mut self) {
        self.update_geometry();
        self.neighbours = NeighbourList::new(self.numerics.neighbour_margin);
        self.neighbours.update(
            &self.bodies.position,
            &self.bodies.orientation,
            &self.radius,
            &self.aabbs,
        );
    }

    /// Places every block at the given pose (centroid, principal-frame orientation) and
    /// recomputes the world vertices, leaving velocities, forces and the neighbour list alone:
    /// for a model that moves the blocks itself (the rapier cross-check) and uses this world
    /// to describe them.
    pub fn place_blocks(&mut self, poses: impl Iterator<Item = (Vector3<f64>, UnitQuaternion<f64>)>) {
        for (j, (c, q)) in poses.enumerate() {
            self.bodies.position[j] = c;
            self.bodies.rotation[j] = *q.to_rotation_matrix().matrix();
            self.bodies.orientation[j] = q;
        }
        self.update_geometry();
    }

    /// Re-evaluates the forces of the current state (after the state was edited by hand).
    pub fn refresh(&mut self) {
        self.refresh_geometry();
        self.compute_forces();
    }

    /// The forces and torques the next half kick will use (buoyancy and drag included).
    pub fn pending_forces(&self) -> (&[Vector3<f64>], &[Vector3<f64>]) {
        (&self.total_force, &self.total_torque)
    }

    /// Restores the forces of a saved state, so that the next step continues bitwise as
    /// the uninterrupted run would (the saved forces were evaluated with half-step
    /// velocities, which a fresh evaluation from the saved state could not reproduce).
    pub fn restore_pending_forces(
        &mut self,
        force: Vec<Vector3<f64>>,
        torque: Vec<Vector3<f64>>,
    ) -> Result<(), String> {
        if force.len() != self.bodies.len() || torque.len() != self.bodies.len() {
            return Err(format!(
                "saved state has forces for {} blocks, the world has {}",
                force.len(),
                self.bodies.len()
            ));
        }
        self.total_force = force;
        self.total_torque = torque;
        Ok(())
    }

    /// The contacts each block pair holds under the contact refresh (method §2.8), by pair;
    /// empty without it.
    pub fn held_contacts(&self) -> Vec<((u32, u32), HeldPair)> {
        let caches = self.cached_pairs.iter().zip(&self.pair_caches);
        caches
            .filter_map(|(&p, c)| c.held.as_ref().filter(|h| !h.is_empty()).map(|h| (p, h.clone())))
            .collect()
    }

    /// Restores the held contacts of a saved state (see `held_contacts`), so that the next
    /// step continues bitwise; every other pair is evaluated exactly at its next step.
    pub fn restore_held_contacts(&mut self, held: &[((u32, u32), HeldPair)]) -> Result<(), String> {
        align_caches(&mut self.pair_caches, &mut self.cached_pairs, self.neighbours.pairs());
        for c in &mut self.pair_caches {
            c.held = None;
        }
        for ((i, j), h) in held {
            let k = self.cached_pairs.binary_search(&(*i, *j)).map_err(|_| {
                format!("the saved state holds contacts of blocks {i} and {j}, which are not neighbours in it")
            })?;
            self.pair_caches[k].held = Some(h.clone());
        }
        Ok(())
    }

    /// Index of the boundary named `name`.
    pub fn boundary_index(&self, name: &str) -> Option<usize> {
        self.boundaries.iter().position(|b| b.name == name)
    }
}

/// The bits of what a block's contact with a static boundary depends on: its pose, velocity
/// and angular momentum.
#[derive(Clone, Copy, PartialEq, Eq)]
struct StateBits([u64; 13]);

impl StateBits {
    fn of(b: &Bodies, j: usize) -> StateBits {
        let (x, q, v, l) = (
            b.position[j],
            b.orientation[j].coords,
            b.velocity[j],
            b.angular_momentum[j],
        );
        let all = x.iter().chain(q.iter()).chain(v.iter()).chain(l.iter());
        let mut bits = [0u64; 13];
        for (o, f) in bits.iter_mut().zip(all) {
            *o = f.to_bits();
        }
        StateBits(bits)
    }
}

/// The contacts of fixed blocks (`World::fix_blocks`) with the static boundaries (walls and
/// sheet), kept from one evaluation to the next: neither side moves, so evaluating them
/// again would give the same bits. A block's kept contacts are used while its state bits, the
/// static boundaries and the numerics are those they were evaluated with; anything else
/// evaluates them afresh. Not part of the physics, only of its cost: a far field held fixed
/// otherwise spends a tenth of the step on contacts that cannot change.
#[derive(Default)]
struct StaticContacts {
    /// The static boundaries and numerics the kept contacts were evaluated with.
    boundaries: Vec<Boundary>,
    numerics: Option<Numerics>,
    /// Per block, the state its kept contacts were evaluated at (`None`: none kept).
    state: Vec<Option<StateBits>>,
}

impl StaticContacts {
    /// Forgets every kept contact unless the static boundaries and the numerics are the
    /// ones they were evaluated with, and sizes the table to `n` blocks.
    fn align(&mut self, boundaries: &[Boundary], numerics: &Numerics, n: usize) {
        let statics = || boundaries.iter().filter(|b| b.is_static());
        let same = self.numerics.as_ref() == Some(numerics)
            && self.boundaries.len() == statics().count()
            && self.boundaries.iter().zip(statics()).all(|(a, b)| a == b);
        if !same || self.state.len() != n {
            self.boundaries = statics().cloned().collect();
            self.numerics = Some(*numerics);
            self.state.clear();
            self.state.resize(n, None);
        }
    }
}

/// The bond over a common volume with vertices `points` between block `a` and `b` at poses
/// `poses`: its patch (`area_ratio` of the volume's outline across the thinnest of `normals`,
/// see `geometry::overlap`) with normal along `towards`. `None` for a patch without area or bending stiffness.
fn bond_over(
    points: &[Point3<f64>],
    normals: &[Vector3<f64>],
    towards: &Vector3<f64>,
    area_ratio: f64,
    a: usize,
    b: BondEnd,
    poses: (&Pose, &Pose),
) -> Option<Bond> {
    let outline = planar_outline(points, normals, towards)?;
    let (patch, centroid, angle): (BondPatch, _, _) = BondPatch::of_polygon(&outline.outline, area_ratio)?;
    let [i1, i2] = patch.second_moments;
    if !(patch.area > 0.0 && i1 > 0.0 && i2 > 0.0 && patch.radius.is_finite()) {
        return None;
    }
    // The patch frame [n t₁ t₂]: t₁, t₂ the outline's principal axes (e₁, e₂ turned by angle).
    let (e1, e2, n) = (outline.axes.column(0), outline.axes.column(1), outline.normal());
    let (s, c) = angle.sin_cos();
    let t1 = e1 * c + e2 * s;
    let t2 = e2 * c - e1 * s;
    let frame = UnitQuaternion::from_rotation_matrix(&nalgebra::Rotation3::from_matrix_unchecked(
        nalgebra::Matrix3::from_columns(&[n, t1, t2]),
    ));
    Some(Bond::new(a as u32, b, poses, &outline.point(centroid), &frame, &patch))
}

/// A square of the sheet's underside (at `bottom_y`) reaching past the box `aabb` of a block.
fn sheet_underside(aabb: &(Point3<f64>, Point3<f64>), bottom_y: f64) -> [Point3<f64>; 4] {
    let (lo, hi) = (aabb.0 - Vector3::repeat(1.0), aabb.1 + Vector3::repeat(1.0));
    [
        Point3::new(lo.x, bottom_y, lo.z),
        Point3::new(hi.x, bottom_y, lo.z),
        Point3::new(hi.x, bottom_y, hi.z),
        Point3::new(lo.x, bottom_y, hi.z),
    ]
}

/// The sheet's ice (y ≥ bottom_y) over the square `underside`, for the overlap geometry.
fn sheet_ice(underside: &[Point3<f64>; 4]) -> PlacedBlock<'_> {
    PlacedBlock {
        vertices: underside,
        triangles: vec![[0, 1, 2], [0, 2, 3]],
        planes: vec![(-Vector3::y(), -underside[0].y)],
    }
}

/// Keeps one contact cache per neighbour-list pair: after a rebuild of the list, a pair still
/// listed keeps its cache and a new pair starts with an empty one (both lists are sorted).
fn align_caches(caches: &mut Vec<PairCache>, cached_pairs: &mut Vec<(u32, u32)>, pairs: &[(u32, u32)]) {
    if cached_pairs.as_slice() == pairs {
        return;
    }
    let mut old = std::mem::take(caches).into_iter().zip(cached_pairs.iter()).peekable();
    for p in pairs {
        while old.next_if(|(_, q)| *q < p).is_some() {}
        caches.push(match old.next_if(|(_, q)| *q == p) {
            Some((c, _)) => c,
            None => PairCache::default(),
        });
    }
    drop(old);
    cached_pairs.clear();
    cached_pairs.extend_from_slice(pairs);
}

#[cfg(test)]
mod tests {
    use super::round_down;

    #[test]
    fn the_suggested_time_step_stays_below_the_estimate() {
        assert_eq!(round_down(4.4161984870956636e-4), 4.41e-4);
        for x in [4.4199e-4, 9.999e-5, 2.0e-4, 1.23456] {
            assert!(round_down(x) <= x && round_down(x) > 0.99 * x, "{x}");
        }
    }
}
