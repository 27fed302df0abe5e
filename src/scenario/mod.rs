//! Scenario files: a TOML description of a scene that reads like the experiment (physics,
//! numerics, pool, sheet, indenter, blocks, run), parsed with serde (unknown keys are
//! rejected) and validated with errors that name the file, the key, the value and what is
//! allowed. Every key carries its unit in its name; every default is the one documented in
//! `dynamics::params`.

use crate::dynamics::params::ContactRefresh;
use crate::dynamics::stability::damped_leapfrog_limit;
use crate::dynamics::{Numerics, Physics};
use crate::geometry::BlockShape;
use crate::scene::rubble::{layout, RubbleSpec};
use crate::scene::{Boundary, BoundaryKind, IndenterMotion, Rig};
use crate::settings::PunchSettings;
use crate::settings::{GenerationSettings, TargetPorosity};
use crate::world::{BlockInit, SetupError, World};
use nalgebra::{Point3, Quaternion, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use std::path::Path;

mod file;

use crate::contact::bond::BondLaw;
use crate::contact::bond_set::{Freezing, SHEAR_TO_NORMAL_STIFFNESS};

/// When `[bonds]` freezes the contacts.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FreezeAt {
    /// The scene at t = 0 (a scene of explicit blocks).
    Start,
    /// The rubble as the punch starts, after any re-settle.
    PunchStart,
}

/// The scenario built into the binary (`keelsim run` with no file).
pub const DEFAULT_SCENARIO: &str = include_str!("../../scenarios/default.toml");
/// The name the built-in scenario is reported under.
pub const DEFAULT_SCENARIO_NAME: &str = "<built-in scenarios/default.toml>";

/// A bad value in a scenario.
#[derive(Debug, thiserror::Error)]
#[error("{file}: {key} = {value}: {allowed}")]
pub struct ScenarioError {
    pub file: String,
    pub key: String,
    pub value: String,
    pub allowed: String,
}

pub use file::*;

/// Run length and output cadence resolved from a scenario.
#[derive(Clone, Debug, PartialEq)]
pub struct RunSettings {
    pub name: String,
    pub steps: u64,
    /// Steps between CSV records (≥ 1).
    pub output_every: u64,
    /// Steps between VTK snapshots (0: first and last only).
    pub vtk_every: u64,
}

/// The most blocks a scene may have. Measured on two cores (validation/performance.md): a
/// block takes about `BYTES_PER_BLOCK` of memory and `STEP_S_PER_BLOCK` of wall time per
/// step, so 200 000 blocks hold about 4 GB and step in about 1.2 s.
pub const MAX_BLOCKS: usize = 200_000;

/// The porosities `rubble.target_porosity` accepts (–): from 0.30, below the densest keels
/// measured in the field (0.31), to 0.55, above the loosest rubble formed here (0.51 at
/// μ = 0.3, validation/porosity.md). A target inside that the compaction does not reach stops
/// the run, naming the porosity of each state it tried.
pub const REACHABLE_POROSITY: (f64, f64) = (0.30, 0.55);
/// Memory per block of a running scene (bytes; 39 MB resident for the 2149-block detailed
/// case).
pub const BYTES_PER_BLOCK: f64 = 18e3;
/// Wall time per block and step on two cores (s; 12.6 ms for the 2066-block depth_2p5m
/// rubble).
pub const STEP_S_PER_BLOCK: f64 = 6.1e-6;
/// From how many blocks a scene's cost is printed before it starts.
pub const COST_NOTE_FROM_BLOCKS: usize = 10_000;

/// The note printed before a scene of `blocks` blocks at time step `dt` (s) starts.
pub fn cost_note(blocks: usize, dt: f64) -> String {
    let step = blocks as f64 * STEP_S_PER_BLOCK;
    format!(
        "{blocks} blocks: expect about {:.1} GB of memory and {:.2} s a step on two cores, {:.1} h of wall time per simulated second at Δt = {dt:e} s",
        blocks as f64 * BYTES_PER_BLOCK / 1e9,
        step,
        step / dt / 3600.0
    )
}

/// Two explicit blocks that overlap deeper than this at the start get a warning (m): a tenth
/// of the reference's 0.2 m thickness. Shallower overlaps are pushed apart without harm, as
/// in scenarios/raft_demo.toml, whose tilted lattice starts with overlaps of 1–2 cm.
pub const START_OVERLAP_TOLERANCE_M: f64 = 0.02;

/// The largest `numerics.contact_refresh_m` accepted (m): 1 mm. Every corner of the stability
/// scenes (`keelsim::extremes`) keeps its energy bound at 1 mm; at 10 mm the reference corner
/// gained 5 % more kinetic energy than its loads put in.
pub const MAX_CONTACT_REFRESH_M: f64 = 1e-3;

/// A warning about explicit box blocks that start where they cannot be at rest: two boxes
/// overlapping by more than `START_OVERLAP_TOLERANCE_M` (the penalty then throws them apart),
/// or a box reaching outside the pool's walls. Pairs are checked up to 2000 blocks.
fn placement_warning(file: &str, shapes: &[BlockShape], inits: &[BlockInit], pool: Option<f64>) -> Option<String> {
    // Block index, centre, axes (columns) and half extents of each box.
    type Placed = (usize, Vector3<f64>, nalgebra::Matrix3<f64>, Vector3<f64>);
    let boxes: Vec<Placed> = inits
        .iter()
        .enumerate()
        .filter_map(|(i, b)| match shapes[b.shape as usize].source {
            crate::geometry::ShapeSource::Cuboid { size } => Some((
                i,
                b.position,
                b.orientation.to_rotation_matrix().into_inner(),
                Vector3::from(size) / 2.0,
            )),
            _ => None,
        })
        .collect();
    let mut found = Vec::new();
    if boxes.len() <= 2000 {
        for (k, (i, c, r, h)) in boxes.iter().enumerate() {
            for (j, c2, r2, h2) in &boxes[k + 1..] {
                if (c - c2).norm() < h.norm() + h2.norm()
                    && crate::scene::rubble::boxes_overlap(c, r, h, c2, r2, h2, -START_OVERLAP_TOLERANCE_M)
                {
                    found.push(format!(
                        "blocks {i} and {j} overlap by more than {START_OVERLAP_TOLERANCE_M} m"
                    ));
                }
            }
        }
    }
    if let Some(side) = pool {
        for (i, c, r, h) in &boxes {
            let reach = crate::scene::rubble::box_extent(r, h);
            if c.x.abs() + reach.x > side / 2.0 || c.z.abs() + reach.z > side / 2.0 {
                found.push(format!(
                    "block {i} reaches outside the pool (walls at ±{} m)",
                    side / 2.0
                ));
            }
        }
    }
    if found.is_empty() {
        return None;
    }
    let more = if found.len() > 5 {
        format!(" and {} more", found.len() - 5)
    } else {
        String::new()
    };
    found.truncate(5);
    Some(format!(
        "{file}: {}{more}: such a start is far from rest, and the contact or wall force throws the blocks apart (an instability is likely); check the blocks' positions",
        found.join("; ")
    ))
}

/// A friction coefficient μ as every input takes it (scenario keys, sweep manifests,
/// `--friction`): a finite number in [0, 2]; otherwise what is allowed.
pub fn check_friction(mu: f64) -> Result<f64, String> {
    if mu.is_finite() && (0.0..=2.0).contains(&mu) {
        Ok(mu)
    } else {
        Err("must be a finite number in [0, 2]".into())
    }
}

struct Ctx<'a> {
    file: &'a str,
}

impl Ctx<'_> {
    fn err(&self, key: &str, value: impl std::fmt::Display, allowed: &str) -> ScenarioError {
        ScenarioError {
            file: self.file.into(),
            key: key.into(),
            value: value.to_string(),
            allowed: allowed.into(),
        }
    }
    fn positive(&self, key: &str, v: f64) -> Result<f64, ScenarioError> {
        if v.is_finite() && v > 0.0 {
            Ok(v)
        } else {
            Err(self.err(key, v, "must be a finite number > 0"))
        }
    }
    fn non_negative(&self, key: &str, v: f64) -> Result<f64, ScenarioError> {
        if v.is_finite() && v >= 0.0 {
            Ok(v)
        } else {
            Err(self.err(key, v, "must be a finite number ≥ 0"))
        }
    }
    /// A contact refresh tolerance: in [0, `MAX_CONTACT_REFRESH_M`].
    fn refresh_tolerance(&self, key: &str, v: f64) -> Result<f64, ScenarioError> {
        if v.is_finite() && (0.0..=MAX_CONTACT_REFRESH_M).contains(&v) {
            Ok(v)
        } else {
            Err(self.err(
                key,
                v,
                &format!("must be a number in [0, {MAX_CONTACT_REFRESH_M}] m (0: every contact evaluated exactly at every step)"),
            ))
        }
    }
    fn finite3(&self, key: &str, v: [f64; 3]) -> Result<Vector3<f64>, ScenarioError> {
        if v.iter().all(|x| x.is_finite()) {
            Ok(Vector3::from(v))
        } else {
            Err(self.err(key, format!("{v:?}"), "every component must be finite"))
        }
    }
    fn friction(&self, key: &str, v: Option<f64>, default: f64) -> Result<f64, ScenarioError> {
        let v = v.unwrap_or(default);
        check_friction(v).map_err(|allowed| self.err(key, v, &allowed))
    }
}

/// Any failure while loading a scenario.
#[derive(Debug, thiserror::Error)]
pub enum LoadError {
    #[error("{0}: cannot read: {1}")]
    Read(String, std::io::Error),
    #[error("{0}: {1}")]
    Parse(String, String),
    #[error(transparent)]
    Value(#[from] ScenarioError),
    #[error("{0}: {1}")]
    Setup(String, SetupError),
}

impl Scenario {
    /// Parses TOML text; `file` names it in errors.
    pub fn parse(text: &str, file: &str) -> Result<Self, LoadError> {
        toml::from_str(text).map_err(|e| LoadError::Parse(file.into(), e.to_string()))
    }

    /// Reads and parses a scenario file.
    pub fn load(path: &Path) -> Result<Self, LoadError> {
        let f = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| LoadError::Read(f.clone(), e))?;
        Self::parse(&text, &f)
    }

    /// The built-in default scenario.
    pub fn default_scenario() -> Self {
        Self::parse(DEFAULT_SCENARIO, DEFAULT_SCENARIO_NAME).expect("the built-in scenario parses")
    }

    /// Resolved physics.
    pub fn physics(&self, file: &str) -> Result<Physics, ScenarioError> {
        let c = Ctx { file };
        let d = Physics::default();
        let p = &self.physics;
        let phys = Physics {
            gravity: c.positive("physics.gravity_m_s2", p.gravity_m_s2.unwrap_or(d.gravity))?,
            water_density: c.positive(
                "physics.water_density_kg_m3",
                p.water_density_kg_m3.unwrap_or(d.water_density),
            )?,
            ice_density: c.positive(
                "physics.ice_density_kg_m3",
                p.ice_density_kg_m3.unwrap_or(d.ice_density),
            )?,
        };
        if phys.ice_density > phys.water_density {
            return Err(c.err(
                "physics.ice_density_kg_m3",
                phys.ice_density,
                &format!(
                    "must not exceed physics.water_density_kg_m3 = {}: buoyancy is what presses the rubble against the sheet, and ice denser than water sinks away from it",
                    phys.water_density
                ),
            ));
        }
        Ok(phys)
    }

    /// Resolved numerics.
    pub fn numerics(&self, file: &str) -> Result<Numerics, ScenarioError> {
        let c = Ctx { file };
        let d = Numerics::default();
        let n = &self.numerics;
        let sides = n.polygon_sides.unwrap_or(d.polygon_sides);
        if !(8..=1000).contains(&sides) {
            return Err(c.err("numerics.polygon_sides", sides, "must be an integer in [8, 1000]"));
        }
        let dr = d.contact_refresh;
        let tolerance = c.refresh_tolerance(
            "numerics.contact_refresh_m",
            n.contact_refresh_m.unwrap_or(dr.tolerance),
        )?;
        let max_steps = n.contact_refresh_max_steps.unwrap_or(dr.max_steps);
        if !(1..=1000).contains(&max_steps) {
            return Err(c.err(
                "numerics.contact_refresh_max_steps",
                max_steps,
                "must be an integer in [1, 1000]",
            ));
        }
        Ok(Numerics {
            dt: c.positive("numerics.dt_s", n.dt_s.unwrap_or(d.dt))?,
            penalty: c.positive("numerics.penalty_n_m2", n.penalty_n_m2.unwrap_or(d.penalty))?,
            damping: c.non_negative("numerics.damping_n_s_m3", n.damping_n_s_m3.unwrap_or(d.damping))?,
            friction: c.friction("numerics.friction", n.friction, d.friction)?,
            slip_epsilon: c.positive(
                "numerics.slip_epsilon_m_s",
                n.slip_epsilon_m_s.unwrap_or(d.slip_epsilon),
            )?,
            boundary_potential_depth: c.positive(
                "numerics.boundary_potential_depth_m",
                n.boundary_potential_depth_m.unwrap_or(d.boundary_potential_depth),
            )?,
            polygon_sides: sides,
            neighbour_margin: c.positive(
                "numerics.neighbour_margin_m",
                n.neighbour_margin_m.unwrap_or(d.neighbour_margin),
            )?,
            allow_dt_above_estimate: n.allow_dt_above_estimate.unwrap_or(d.allow_dt_above_estimate),
            max_speed: c.positive("numerics.max_speed_m_s", n.max_speed_m_s.unwrap_or(d.max_speed))?,
            contact_refresh: ContactRefresh { tolerance, max_steps },
        })
    }

    /// The boundaries of the scene: pool walls, extra walls, sheet, indenter.
    pub fn boundaries(&self, file: &str, numerics: &Numerics) -> Result<Vec<Boundary>, ScenarioError> {
        let c = Ctx { file };
        let mut out = Vec::new();
        if let Some(p) = &self.pool {
            let side = c.positive("pool.side_m", p.side_m)?;
            let mu = c.friction("pool.friction", p.friction, 0.0)?;
            for mut w in Boundary::pool_walls(side) {
                w.friction = mu;
                out.push(w);
            }
        }
        for (i, w) in self.walls.iter().enumerate() {
            let key = |k: &str| format!("walls[{i}].{k}");
            let p = c.finite3(&key("point_m"), w.point_m)?;
            let n = c.finite3(&key("normal"), w.normal)?;
            if !(n.norm() > 0.0) {
                return Err(c.err(&key("normal"), format!("{:?}", w.normal), "must be a non-zero vector"));
            }
            let mut b = Boundary::wall(w.name.as_deref().unwrap_or(&format!("wall_{i}")), Point3::from(p), n);
            b.friction = c.friction(&key("friction"), w.friction, 0.0)?;
            out.push(b);
        }
        let indenter_radius = match &self.indenter {
            Some(ind) => Some(c.positive("indenter.diameter_m", ind.diameter_m)? / 2.0),
            None => None,
        };
        if let (Some(r), Some(p)) = (indenter_radius, &self.pool) {
            if 2.0 * r >= p.side_m {
                return Err(c.err(
                    "indenter.diameter_m",
                    2.0 * r,
                    &format!("must be smaller than pool.side_m = {}", p.side_m),
                ));
            }
        }
        if let Some(s) = &self.sheet {
            let y = s.bottom_y_m.unwrap_or(0.0);
            if !y.is_finite() {
                return Err(c.err("sheet.bottom_y_m", y, "must be finite"));
            }
            let hole = c.non_negative(
                "sheet.hole_radius_m",
                s.hole_radius_m.or(indenter_radius).unwrap_or(0.0),
            )?;
            if let Some(r) = indenter_radius {
                if hole < r {
                    return Err(c.err(
                        "sheet.hole_radius_m",
                        hole,
                        &format!("must be ≥ the indenter radius {r} m (the indenter passes through it)"),
                    ));
                }
            }
            let mut b = Boundary::sheet(y, hole, numerics.polygon_sides);
            b.friction = c.friction("sheet.friction", s.friction, 0.0)?;
            out.push(b);
        }
        if let (Some(ind), Some(r)) = (&self.indenter, indenter_radius) {
            let y0 = ind.bottom_y_m;
            if !y0.is_finite() {
                return Err(c.err("indenter.bottom_y_m", y0, "must be finite"));
            }
            if let Some(s) = &self.sheet {
                let ys = s.bottom_y_m.unwrap_or(0.0);
                if y0 > ys {
                    return Err(c.err(
                        "indenter.bottom_y_m",
                        y0,
                        &format!(
                            "must be ≤ sheet.bottom_y_m = {ys} (δ0 ≥ 0: the indenter starts at or below the sheet)"
                        ),
                    ));
                }
            }
            // With a [rubble], the indenter is held at δ0 while the rubble forms; the punch
            // phase sets its start time.
            let start = c.non_negative("indenter.start_s", ind.start_s.unwrap_or(0.0))?;
            let motion = IndenterMotion {
                start_time: if self.rubble.is_some() { f64::MAX } else { start },
                speed: c.non_negative("indenter.speed_m_s", ind.speed_m_s.unwrap_or(0.0))?,
                acceleration: c.positive("indenter.acceleration_m_s2", ind.acceleration_m_s2.unwrap_or(0.025))?,
                max_displacement: c
                    .non_negative("indenter.max_displacement_m", ind.max_displacement_m.unwrap_or(0.7))?,
            };
            let mut b = Boundary::indenter(y0, r, numerics.polygon_sides, motion);
            b.friction = c.friction("indenter.friction", ind.friction, 0.0)?;
            if let BoundaryKind::Indenter { rig, .. } = &mut b.kind {
                *rig = self.rig(&c, ind, numerics.dt)?;
            }
            out.push(b);
        }
        Ok(out)
    }

    /// The indenter's compliant rig (`indenter.rig_stiffness_n_m`, `mass_kg`,
    /// `rig_damping_ratio`), refused when its oscillation is too fast for the time step `dt`
    /// (the leapfrog limit (2/ω)(√(1+ζ²) − ζ) of method §2.6).
    fn rig(&self, c: &Ctx, ind: &IndenterSpec, dt: f64) -> Result<Option<Rig>, ScenarioError> {
        let Some(k) = ind.rig_stiffness_n_m else {
            for (key, v) in [
                ("indenter.mass_kg", ind.mass_kg),
                ("indenter.rig_damping_ratio", ind.rig_damping_ratio),
            ] {
                if let Some(v) = v {
                    return Err(c.err(
                        key,
                        v,
                        "applies only to a compliant rig: set indenter.rig_stiffness_n_m too",
                    ));
                }
            }
            return Ok(None);
        };
        let k = c.positive("indenter.rig_stiffness_n_m", k)?;
        let m = match ind.mass_kg {
            Some(m) => c.positive("indenter.mass_kg", m)?,
            None => {
                return Err(c.err(
                    "indenter.rig_stiffness_n_m",
                    k,
                    "needs the indenter's mass on the rig: set indenter.mass_kg (kg, > 0)",
                ))
            }
        };
        let zeta = c.non_negative("indenter.rig_damping_ratio", ind.rig_damping_ratio.unwrap_or(0.0))?;
        let rig = Rig::new(k, m, 2.0 * zeta * (k * m).sqrt());
        let (omega, zeta) = rig.omega_zeta();
        let limit = damped_leapfrog_limit(omega, zeta);
        if dt > limit {
            return Err(c.err(
                "indenter.rig_stiffness_n_m",
                k,
                &format!(
                    "puts the rig's oscillation (ω = {omega:.4e} rad/s with mass_kg = {m}) beyond the time step: numerics.dt_s = {dt:e} s exceeds its limit {limit:.4e} s; lower the stiffness or raise the mass"
                ),
            ));
        }
        Ok(Some(rig))
    }

    /// Block shapes and initial states.
    pub fn blocks(&self, file: &str, physics: &Physics) -> Result<(Vec<BlockShape>, Vec<BlockInit>), ScenarioError> {
        let c = Ctx { file };
        let mut shapes = Vec::new();
        let mut inits = Vec::new();
        for (i, b) in self.blocks.iter().enumerate() {
            let key = |k: &str| format!("blocks[{i}].{k}");
            let rho = c.positive(&key("density_kg_m3"), b.density_kg_m3.unwrap_or(physics.ice_density))?;
            let velocity = c.finite3(&key("velocity_m_s"), b.velocity_m_s.unwrap_or([0.0; 3]))?;
            let angular_velocity = c.finite3(
                &key("angular_velocity_rad_s"),
                b.angular_velocity_rad_s.unwrap_or([0.0; 3]),
            )?;
            let (shape, position, orientation) = match (&b.size_m, &b.vertices_m) {
                (Some(size), None) => {
                    for (k, s) in size.iter().enumerate() {
                        c.positive(&format!("blocks[{i}].size_m[{k}]"), *s)?;
                    }
                    let shape = BlockShape::cuboid(*size, rho)
                        .map_err(|e| c.err(&key("size_m"), format!("{size:?}"), &e.to_string()))?;
                    let pos = b.position_m.ok_or_else(|| {
                        c.err(
                            &key("position_m"),
                            "missing",
                            "a box block needs position_m = [x, y, z] (its centroid, m)",
                        )
                    })?;
                    let q = match (b.rotation_deg, b.quaternion) {
                        (Some(_), Some(_)) => {
                            return Err(c.err(
                                &key("quaternion"),
                                "given with rotation_deg",
                                "give one of rotation_deg and quaternion",
                            ))
                        }
                        (Some(r), None) => {
                            let r = c.finite3(&key("rotation_deg"), r)?;
                            UnitQuaternion::from_euler_angles(r.x.to_radians(), r.y.to_radians(), r.z.to_radians())
                        }
                        (None, Some(q)) => {
                            let qq = Quaternion::new(q[0], q[1], q[2], q[3]);
                            if !(qq.norm() > 0.0) || q.iter().any(|x| !x.is_finite()) {
                                return Err(c.err(
                                    &key("quaternion"),
                                    format!("{q:?}"),
                                    "must be a finite non-zero [w, x, y, z]",
                                ));
                            }
                            UnitQuaternion::from_quaternion(qq)
                        }
                        (None, None) => UnitQuaternion::identity(),
                    };
                    (shape, c.finite3(&key("position_m"), pos)?, q)
                }
                (None, Some(verts)) => {
                    if b.position_m.is_some() || b.rotation_deg.is_some() || b.quaternion.is_some() {
                        return Err(c.err(
                            &key("vertices_m"),
                            "given with a pose",
                            "a hull block is placed by its world vertices; drop position_m / rotation_deg / quaternion",
                        ));
                    }
                    let pts: Vec<Point3<f64>> = verts.iter().map(|v| Point3::new(v[0], v[1], v[2])).collect();
                    if pts.iter().any(|p| p.iter().any(|x| !x.is_finite())) {
                        return Err(c.err(&key("vertices_m"), "non-finite", "every coordinate must be finite"));
                    }
                    let shape = BlockShape::convex_hull(&pts, rho).map_err(|e| {
                        c.err(
                            &key("vertices_m"),
                            format!("{} points", pts.len()),
                            &format!("must enclose a volume ({e})"),
                        )
                    })?;
                    let pos = shape.description_centroid;
                    (shape, pos, UnitQuaternion::identity())
                }
                _ => {
                    return Err(c.err(
                        &format!("blocks[{i}]"),
                        "size_m and vertices_m",
                        "give exactly one of size_m (a box) and vertices_m (a convex hull)",
                    ))
                }
            };
            inits.push(BlockInit {
                shape: shapes.len() as u32,
                position,
                orientation,
                velocity,
                angular_velocity,
            });
            shapes.push(shape);
        }
        for (i, l) in self.block_lattice.iter().enumerate() {
            let key = |k: &str| format!("block_lattice[{i}].{k}");
            let rho = c.positive(&key("density_kg_m3"), l.density_kg_m3.unwrap_or(physics.ice_density))?;
            for k in 0..3 {
                c.positive(&format!("block_lattice[{i}].size_m[{k}]"), l.size_m[k])?;
                c.positive(&format!("block_lattice[{i}].spacing_m[{k}]"), l.spacing_m[k])?;
            }
            let tilt = c
                .non_negative(&key("tilt_deg"), l.tilt_deg.unwrap_or(0.0))?
                .to_radians();
            let origin = c.finite3(&key("origin_m"), l.origin_m)?;
            let count = l.count.iter().try_fold(1u64, |n, &k| n.checked_mul(k as u64));
            if count
                .and_then(|n| n.checked_add(inits.len() as u64))
                .is_none_or(|n| n > MAX_BLOCKS as u64)
            {
                return Err(c.err(
                    &key("count"),
                    format!("{:?}", l.count),
                    &format!("a scene holds at most {MAX_BLOCKS} blocks"),
                ));
            }
            let shape = BlockShape::cuboid(l.size_m, rho)
                .map_err(|e| c.err(&key("size_m"), format!("{:?}", l.size_m), &e.to_string()))?;
            let si = shapes.len() as u32;
            shapes.push(shape);
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(l.seed.unwrap_or(0));
            for iy in 0..l.count[1] {
                for iz in 0..l.count[2] {
                    for ix in 0..l.count[0] {
                        let p = origin
                            + Vector3::new(
                                ix as f64 * l.spacing_m[0],
                                iy as f64 * l.spacing_m[1],
                                iz as f64 * l.spacing_m[2],
                            );
                        let mut ang = [0.0; 3];
                        if tilt > 0.0 {
                            for a in &mut ang {
                                *a = rng.random_range(-tilt..=tilt);
                            }
                        }
                        let q = UnitQuaternion::from_euler_angles(ang[0], ang[1], ang[2]);
                        inits.push(BlockInit {
                            shape: si,
                            position: p,
                            orientation: q,
                            velocity: Vector3::zeros(),
                            angular_velocity: Vector3::zeros(),
                        });
                    }
                }
            }
        }
        Ok((shapes, inits))
    }

    /// Run length and output cadence for time step `dt`.
    pub fn run_settings(&self, file: &str, dt: f64) -> Result<RunSettings, ScenarioError> {
        let c = Ctx { file };
        let r = &self.run;
        let steps = match (r.duration_s, r.steps) {
            (Some(_), Some(_)) => {
                return Err(c.err(
                    "run.steps",
                    "given with run.duration_s",
                    "give one of run.duration_s and run.steps",
                ))
            }
            (Some(d), None) => (c.non_negative("run.duration_s", d)? / dt).round() as u64,
            (None, Some(s)) => s,
            (None, None) => (1.0 / dt).round() as u64,
        };
        let output_every = match r.output_interval_s {
            Some(i) => ((c.positive("run.output_interval_s", i)? / dt).round() as u64).max(1),
            None => (steps / 100).max(1),
        };
        let vtk_every = match r.vtk_interval_s {
            Some(i) => (c.non_negative("run.vtk_interval_s", i)? / dt).round() as u64,
            None => 0,
        };
        Ok(RunSettings {
            name: self.name.clone().unwrap_or_else(|| "keelsim".into()),
            steps,
            output_every,
            vtk_every,
        })
    }

    /// The rubble to generate and how generation ends, if the scenario has `[rubble]`.
    pub fn generation(
        &self,
        file: &str,
        physics: &Physics,
    ) -> Result<Option<(RubbleSpec, GenerationSettings)>, ScenarioError> {
        let c = Ctx { file };
        let Some(r) = &self.rubble else { return Ok(None) };
        let pool = self.pool.as_ref().ok_or_else(|| {
            c.err(
                "pool",
                "missing",
                "a [rubble] needs a [pool] (side_m) to be generated in",
            )
        })?;
        if self.sheet.is_none() {
            return Err(c.err("sheet", "missing", "a [rubble] floats up under a [sheet]"));
        }
        if !self.blocks.is_empty() || !self.block_lattice.is_empty() {
            return Err(c.err(
                "blocks",
                "given with [rubble]",
                "a generated rubble cannot be combined with explicit blocks",
            ));
        }
        let fraction = |key: &str, v: Option<f64>| -> Result<f64, ScenarioError> {
            let v = v.unwrap_or(0.0);
            if (0.0..=1.0).contains(&v) {
                Ok(v)
            } else {
                Err(c.err(key, v, "must be in [0, 1]"))
            }
        };
        let mut spec = RubbleSpec {
            seed: r.seed.unwrap_or(1),
            blocks: 0,
            side_mean: c.positive("rubble.side_mean_m", r.side_mean_m.unwrap_or(1.1))?,
            side_half_range: c.non_negative("rubble.side_half_range_m", r.side_half_range_m.unwrap_or(0.4))?,
            thickness: c.positive("rubble.thickness_m", r.thickness_m.unwrap_or(0.2))?,
            elongated_fraction: fraction("rubble.elongated_fraction", r.elongated_fraction)?,
            small_fraction: fraction("rubble.small_fraction", r.small_fraction)?,
            uniform: r.uniform.unwrap_or(false),
            release_speed: c.non_negative("rubble.release_speed_m_s", r.release_speed_m_s.unwrap_or(0.2))?,
            release_spin: c.non_negative("rubble.release_spin_rad_s", r.release_spin_rad_s.unwrap_or(0.5))?,
            release_gap: c.non_negative("rubble.release_gap_m", r.release_gap_m.unwrap_or(0.05))?,
            release_fraction: {
                let f = r.release_fraction.unwrap_or(0.15);
                if !(f > 0.0 && f <= 0.3) {
                    return Err(c.err(
                        "rubble.release_fraction",
                        f,
                        "must be in (0, 0.3] (random placement cannot pack denser)",
                    ));
                }
                f
            },
            release_tries: match r.release_tries.unwrap_or(crate::scene::rubble::DEFAULT_RELEASE_TRIES) {
                n @ 1..=1_000_000 => n,
                n => return Err(c.err("rubble.release_tries", n, "must be a whole number in 1 … 1 000 000")),
            },
            density: physics.ice_density,
        };
        if spec.elongated_fraction + spec.small_fraction > 1.0 {
            return Err(c.err(
                "rubble.small_fraction",
                spec.small_fraction,
                "elongated_fraction + small_fraction must not exceed 1",
            ));
        }
        if spec.side_half_range >= spec.side_mean {
            return Err(c.err(
                "rubble.side_half_range_m",
                spec.side_half_range,
                &format!(
                    "must be smaller than side_mean_m = {} (sides must stay > 0)",
                    spec.side_mean
                ),
            ));
        }
        let eta = r.assumed_porosity.unwrap_or(0.35);
        if !(0.0..1.0).contains(&eta) {
            return Err(c.err("rubble.assumed_porosity", eta, "must be in [0, 1)"));
        }
        let delta0 = self.sheet.as_ref().and_then(|s| s.bottom_y_m).unwrap_or(0.0)
            - self.indenter.as_ref().map_or(0.0, |i| i.bottom_y_m);
        spec.blocks = match (r.blocks, r.target_keel_depth_m) {
            (Some(_), Some(_)) => {
                return Err(c.err(
                    "rubble.blocks",
                    "given with target_keel_depth_m",
                    "give one of blocks and target_keel_depth_m",
                ))
            }
            (Some(n), None) if n > 0 => n,
            (Some(n), None) => return Err(c.err("rubble.blocks", n, "must be ≥ 1")),
            (None, Some(h)) => {
                let h = c.positive("rubble.target_keel_depth_m", h)?;
                if delta0 >= h {
                    return Err(c.err(
                        "indenter.bottom_y_m",
                        -delta0,
                        &format!("δ0 = {delta0} m must be smaller than the keel depth {h} m"),
                    ));
                }
                spec.blocks_for_depth(h, pool.side_m, eta)
            }
            (None, None) => return Err(c.err("rubble", "no size", "give rubble.blocks or rubble.target_keel_depth_m")),
        };
        if spec.blocks > MAX_BLOCKS {
            let key = if r.blocks.is_some() {
                "rubble.blocks"
            } else {
                "rubble.target_keel_depth_m"
            };
            let value = match r.target_keel_depth_m {
                Some(h) if r.blocks.is_none() && spec.blocks == usize::MAX => format!("{h} (too many blocks to count)"),
                Some(h) if r.blocks.is_none() => format!("{h} (about {} blocks)", spec.blocks),
                _ => spec.blocks.to_string(),
            };
            return Err(c.err(
                key,
                value,
                &format!(
                    "a scene holds at most {MAX_BLOCKS} blocks ({})",
                    cost_note(MAX_BLOCKS, 2e-4)
                ),
            ));
        }
        let g = GenerationSettings {
            drag_coefficient: c.non_negative("rubble.drag_coefficient", r.drag_coefficient.unwrap_or(1.0))?,
            settle_speed: c.positive("rubble.settle_speed_m_s", r.settle_speed_m_s.unwrap_or(0.005))?,
            min_duration: c.non_negative("rubble.min_duration_s", r.min_duration_s.unwrap_or(2.0))?,
            max_duration: c.positive("rubble.max_duration_s", r.max_duration_s.unwrap_or(60.0))?,
            penalty: match r.penalty_n_m2 {
                Some(v) => Some(c.positive("rubble.penalty_n_m2", v)?),
                None => None,
            },
            dt: match r.dt_s {
                Some(v) => Some(c.positive("rubble.dt_s", v)?),
                None => None,
            },
            contact_refresh: match r.contact_refresh_m {
                Some(v) => Some(c.refresh_tolerance("rubble.contact_refresh_m", v)?),
                None => None,
            },
            resettle: c.non_negative("rubble.resettle_s", r.resettle_s.unwrap_or(0.5))?,
            target_porosity: match (r.target_porosity, r.porosity_tolerance) {
                (None, None) => None,
                (None, Some(t)) => {
                    return Err(c.err(
                        "rubble.porosity_tolerance",
                        t,
                        "is the tolerance of rubble.target_porosity, which is not set",
                    ))
                }
                (Some(eta), tol) => {
                    let (lo, hi) = REACHABLE_POROSITY;
                    if !(eta.is_finite() && (lo..=hi).contains(&eta)) {
                        return Err(c.err(
                            "rubble.target_porosity",
                            eta,
                            &format!("must be in [{lo}, {hi}], from below the densest field keels to above the loosest rubble formed at μ = 0.3"),
                        ));
                    }
                    let tolerance = tol.unwrap_or(0.01);
                    if !(tolerance.is_finite() && tolerance > 0.0 && tolerance <= 0.05) {
                        return Err(c.err("rubble.porosity_tolerance", tolerance, "must be in (0, 0.05]"));
                    }
                    if self.pool.is_none() || self.indenter.is_none() {
                        return Err(c.err(
                            "rubble.target_porosity",
                            eta,
                            "needs a [pool] and an [indenter] to measure the keel's porosity by (method §4)",
                        ));
                    }
                    Some(TargetPorosity {
                        porosity: eta,
                        tolerance,
                    })
                }
            },
        };
        Ok(Some((spec, g)))
    }

    /// The punch settings, if the scenario has `[punch]`.
    pub fn punch_settings(&self, file: &str) -> Result<Option<PunchSettings>, ScenarioError> {
        let c = Ctx { file };
        let Some(p) = &self.punch else { return Ok(None) };
        if self.indenter.is_none() {
            return Err(c.err("punch", "without [indenter]", "a punch needs an [indenter]"));
        }
        let friction = match p.friction {
            Some(m) => Some(c.friction("punch.friction", Some(m), 0.0)?),
            None => None,
        };
        let delta_max = c.positive("punch.delta_max_m", p.delta_max_m.unwrap_or(0.7))?;
        let speed = self.indenter.as_ref().and_then(|i| i.speed_m_s).unwrap_or(0.0);
        if speed == 0.0 {
            return Err(c.err(
                "indenter.speed_m_s",
                speed,
                &format!(
                    "must be > 0 with [punch]: an indenter held still never reaches punch.delta_max_m = {delta_max}"
                ),
            ));
        }
        let field_deltas = p.field_deltas_m.clone().unwrap_or_else(|| vec![0.1, 0.3, 0.5, 0.7]);
        for (i, d) in field_deltas.iter().enumerate() {
            if !(d.is_finite() && *d > 0.0 && *d <= delta_max) {
                return Err(c.err(
                    &format!("punch.field_deltas_m[{i}]"),
                    d,
                    &format!("must be in (0, delta_max_m = {delta_max}]"),
                ));
            }
        }
        let mut field_deltas = field_deltas;
        field_deltas.sort_by(f64::total_cmp);
        let bottom_profile_interval = c.positive(
            "punch.bottom_profile_interval_m",
            p.bottom_profile_interval_m.unwrap_or(0.01),
        )?;
        let bottom_profile_until = match p.bottom_profile_until_m {
            None => delta_max.min(0.25),
            Some(u) if u.is_finite() && (0.0..=delta_max).contains(&u) => u,
            Some(u) => {
                return Err(c.err(
                    "punch.bottom_profile_until_m",
                    u,
                    &format!("must be in [0, delta_max_m = {delta_max}] (0: no fine keel-bottom record)"),
                ))
            }
        };
        let cone_angles_deg = p.cone_angles_deg.clone().unwrap_or_else(|| vec![0.0, 15.0, 30.0]);
        for (i, a) in cone_angles_deg.iter().enumerate() {
            if !(a.is_finite() && (0.0..90.0).contains(a)) {
                return Err(c.err(&format!("punch.cone_angles_deg[{i}]"), a, "must be in [0, 90)"));
            }
        }
        let bonds = self
            .bonds(file)?
            .filter(|(_, at)| *at == FreezeAt::PunchStart)
            .map(|(rule, _)| rule);
        Ok(Some(PunchSettings {
            bonds,
            friction,
            delta_max,
            record_interval: c.positive("punch.record_interval_m", p.record_interval_m.unwrap_or(0.001))?,
            snapshot_interval: c.non_negative("punch.snapshot_interval_m", p.snapshot_interval_m.unwrap_or(0.1))?,
            field_deltas,
            bottom_profile_interval,
            bottom_profile_until,
            cone_angles_deg,
            resettle: c.non_negative("punch.resettle_s", p.resettle_s.unwrap_or(0.5))?,
            active_radius: match p.active_radius_m {
                None => None,
                Some(r) => {
                    let radius = self.indenter.as_ref().map_or(0.0, |i| i.diameter_m / 2.0);
                    if !(r.is_finite() && r > radius) {
                        return Err(c.err(
                            "punch.active_radius_m",
                            r,
                            &format!("must be a length (m) above the indenter radius {radius} m"),
                        ));
                    }
                    Some(r)
                }
            },
            settle_at_lower_friction: p.settle_at_lower_friction.unwrap_or(true),
            settle_friction: match (p.settle_friction, p.settle_at_lower_friction) {
                (None, _) => None,
                (Some(m), None) => Some(c.friction("punch.settle_friction", Some(m), 0.0)?),
                (Some(m), Some(_)) => {
                    return Err(c.err(
                        "punch.settle_friction",
                        m,
                        "cannot be set together with punch.settle_at_lower_friction: settle_friction names the μ the rubble forms again at, settle_at_lower_friction the default rule; keep one",
                    ))
                }
            },
        }))
    }

    /// The freeze bonds of `[bonds]` and when they form, if the scenario has `[bonds]`.
    pub fn bonds(&self, file: &str) -> Result<Option<(Freezing, FreezeAt)>, ScenarioError> {
        let c = Ctx { file };
        let Some(b) = &self.bonds else { return Ok(None) };
        let freeze_at = match b.freeze_at.as_deref() {
            None | Some("punch_start") => FreezeAt::PunchStart,
            Some("start") => FreezeAt::Start,
            Some(other) => {
                return Err(c.err(
                    "bonds.freeze_at",
                    format!("\"{other}\""),
                    "\"punch_start\" (the rubble as the punch starts) or \"start\" (the scene at t = 0)",
                ))
            }
        };
        if freeze_at == FreezeAt::PunchStart && self.punch.is_none() {
            return Err(c.err(
                "bonds.freeze_at",
                "\"punch_start\"",
                "needs a [punch] to start; for a scene run with `keelsim run`, set freeze_at = \"start\"",
            ));
        }
        let d = Freezing::default();
        let cohesion = c.non_negative("bonds.cohesion_pa", b.cohesion_pa.unwrap_or(d.law.cohesion))?;
        let normal = c.positive(
            "bonds.normal_stiffness_n_m3",
            b.normal_stiffness_n_m3.unwrap_or(d.law.normal_stiffness),
        )?;
        let angle = b.friction_angle_deg.unwrap_or(d.law.friction_angle.to_degrees());
        if !(angle.is_finite() && (0.0..90.0).contains(&angle)) {
            return Err(c.err("bonds.friction_angle_deg", angle, "must be in [0, 90) degrees"));
        }
        let area_ratio = b.area_ratio.unwrap_or(d.area_ratio);
        if !(area_ratio.is_finite() && area_ratio > 0.0 && area_ratio <= 1.0) {
            return Err(c.err(
                "bonds.area_ratio",
                area_ratio,
                "must be in (0, 1]: a share of the contact's area",
            ));
        }
        let gap = c.non_negative("bonds.gap_m", b.gap_m.unwrap_or(d.gap))?;
        let fraction = b.fraction.unwrap_or(d.fraction);
        if !(fraction.is_finite() && (0.0..=1.0).contains(&fraction)) {
            return Err(c.err(
                "bonds.fraction",
                fraction,
                "must be in [0, 1]: the share of contacts that bond",
            ));
        }
        let law = BondLaw {
            normal_stiffness: normal,
            shear_stiffness: c.positive(
                "bonds.shear_stiffness_n_m3",
                b.shear_stiffness_n_m3.unwrap_or(SHEAR_TO_NORMAL_STIFFNESS * normal),
            )?,
            tensile_strength: c.non_negative("bonds.tensile_strength_pa", b.tensile_strength_pa.unwrap_or(cohesion))?,
            cohesion,
            friction_angle: angle.to_radians(),
            softening_energy: match b.softening_energy_j_m2 {
                None => None,
                Some(g) => Some(c.positive("bonds.softening_energy_j_m2", g)?),
            },
        };
        Ok(Some((
            Freezing {
                law,
                area_ratio,
                gap,
                fraction,
                seed: b.seed.unwrap_or(d.seed),
                to_sheet: b.to_sheet.unwrap_or(d.to_sheet),
            },
            freeze_at,
        )))
    }

    /// The pool, sheet and indenter that a keel is measured against (`analysis::keel`); an
    /// error names the missing table.
    pub fn keel_scene(&self, name: &str) -> Result<crate::analysis::keel::KeelScene, String> {
        let ind = self
            .indenter
            .as_ref()
            .ok_or_else(|| format!("{name}: the scenario has no [indenter]"))?;
        let pool = self
            .pool
            .as_ref()
            .ok_or_else(|| format!("{name}: the scenario has no [pool]"))?;
        Ok(crate::analysis::keel::KeelScene {
            pool_side_m: pool.side_m,
            sheet_y_m: self.sheet.as_ref().and_then(|s| s.bottom_y_m).unwrap_or(0.0),
            indenter_diameter_m: ind.diameter_m,
            indenter_bottom_y_m: ind.bottom_y_m,
        })
    }

    /// The rapier cross-check's numerics (`[rapier]`, every key optional).
    pub fn rapier_settings(&self, file: &str) -> Result<crate::settings::RapierSettings, ScenarioError> {
        let c = Ctx { file };
        let d = crate::settings::RapierSettings::default();
        let Some(r) = &self.rapier else { return Ok(d) };
        let substeps = r.substeps.unwrap_or(d.substeps);
        if !(1..=1000).contains(&substeps) {
            return Err(c.err("rapier.substeps", substeps, "must be an integer in [1, 1000]"));
        }
        let friction_model = match r.friction_model.as_deref() {
            None => d.friction_model,
            Some("coulomb") => crate::settings::FrictionModel::Coulomb,
            Some("simplified") => crate::settings::FrictionModel::Simplified,
            Some(other) => {
                return Err(c.err(
                    "rapier.friction_model",
                    format!("\"{other}\""),
                    "\"coulomb\" or \"simplified\"",
                ))
            }
        };
        Ok(crate::settings::RapierSettings {
            dt: c.positive("rapier.dt_s", r.dt_s.unwrap_or(d.dt))?,
            substeps,
            contact_natural_frequency: c.positive(
                "rapier.contact_natural_frequency_hz",
                r.contact_natural_frequency_hz.unwrap_or(d.contact_natural_frequency),
            )?,
            contact_damping_ratio: c.positive(
                "rapier.contact_damping_ratio",
                r.contact_damping_ratio.unwrap_or(d.contact_damping_ratio),
            )?,
            friction_model,
            contact_recycling: r.contact_recycling.unwrap_or(d.contact_recycling),
            settle: c.non_negative("rapier.settle_s", r.settle_s.unwrap_or(d.settle))?,
        })
    }

    /// Builds the world and the run settings; `file` names the scenario in errors.
    pub fn build(&self, file: &str) -> Result<(World, RunSettings), LoadError> {
        let physics = self.physics(file)?;
        let numerics = self.numerics(file)?;
        // Every section present is checked, whatever this run uses of it.
        self.punch_settings(file)?;
        self.rapier_settings(file)?;
        let bonds = self.bonds(file)?;
        let boundaries = self.boundaries(file, &numerics)?;
        let mut setup_note = None;
        let (shapes, inits) = match self.generation(file, &physics)? {
            Some((spec, _)) => {
                let pool = self.pool.as_ref().map_or(0.0, |p| p.side_m);
                let top = self
                    .indenter
                    .as_ref()
                    .map_or(self.sheet.as_ref().and_then(|s| s.bottom_y_m).unwrap_or(0.0), |i| {
                        i.bottom_y_m
                    });
                let l = layout(&spec, pool, top).map_err(|e| ScenarioError {
                    file: file.into(),
                    key: "rubble".into(),
                    value: format!("{} blocks", spec.blocks),
                    allowed: e,
                })?;
                if l.ice_fraction < 0.9 * spec.release_fraction {
                    setup_note = Some(format!(
                        "{file}: the release is {:.2} m deep with an ice fraction of {:.3}: placing the randomly oriented blocks jams below rubble.release_fraction = {}, so the volume deepens after rubble.release_tries = {} failed tries in a row",
                        l.release_depth, l.ice_fraction, spec.release_fraction, spec.release_tries
                    ));
                }
                (l.shapes, l.blocks)
            }
            None => {
                let (shapes, inits) = self.blocks(file, &physics)?;
                let pool = self.pool.as_ref().map(|p| p.side_m);
                setup_note = placement_warning(file, &shapes, &inits, pool);
                (shapes, inits)
            }
        };
        if inits.is_empty() {
            return Err(ScenarioError {
                file: file.into(),
                key: "blocks".into(),
                value: "none".into(),
                allowed: "the scene has no blocks: give a [rubble] to generate, [[blocks]] or [[block_lattice]]".into(),
            }
            .into());
        }
        let settings = self.run_settings(file, numerics.dt)?;
        let mut world =
            World::new(shapes, &inits, boundaries, physics, numerics).map_err(|e| LoadError::Setup(file.into(), e))?;
        world.warnings.extend(setup_note);
        if let Some((rule, FreezeAt::Start)) = &bonds {
            world.freeze_bonds(rule).map_err(|e| LoadError::Setup(file.into(), e))?;
        }
        if inits.len() >= COST_NOTE_FROM_BLOCKS {
            world
                .warnings
                .push(format!("{file}: {}", cost_note(inits.len(), numerics.dt)));
        }
        Ok((world, settings))
    }
}
