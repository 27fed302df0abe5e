//! `keelsim bench`: measured speed of the contact kernel and of whole steps on packed
//! rubbles. Medians over repeats, all measured in one process so ratios are comparable.

use crate::contact::{block_pair, BodyView, ContactLaw, FaceSet, PairScratch};
use crate::dynamics::{Numerics, Physics};
use crate::geometry::BlockShape;
use crate::scene::Boundary;
use crate::stats::median;
use crate::world::{BlockInit, World};
use nalgebra::{Matrix3, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use std::time::{Duration, Instant};

/// A packed rubble of `n` boxes in a brick bond under a sheet inside a square pool.
///
/// Blocks are 0.2 m thick with sides drawn from 1.1 ± 0.1 m (seeded), on a 1.1 m grid with
/// gaps between the blocks of a layer; every other layer is shifted by half a cell, so each
/// block touches four blocks below and four above through partial face contacts. Released at
/// rest, the buoyancy presses the layers together against the sheet, so the contacts stay
/// active. With `tilt_deg = 0` every block has eight face contacts (the worst case for the
/// kernel); random tilts of up to `tilt_deg` about each axis turn most of them into edge and
/// corner contacts, as in a real rubble (0.01° already lifts corners by 0.1 mm, far more than
/// the µm the buoyancy presses them in). Neighbour-list pairs within a layer are near misses
/// the kernel must reject.
pub fn packed_rubble(n: usize, seed: u64, tilt_deg: f64, numerics: Numerics) -> World {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let per_layer_side = ((n as f64 / 8.0).sqrt().ceil() as usize).max(2);
    let layers = n.div_ceil(per_layer_side * per_layer_side);
    let cell = 1.1;
    let pool = (per_layer_side as f64 + 0.5) * cell + 0.4;
    let mut shapes = Vec::new();
    let mut inits = Vec::new();
    let tilt = tilt_deg.to_radians();
    'outer: for iy in 0..layers {
        let shift = if iy % 2 == 1 { 0.5 * cell } else { 0.0 };
        for iz in 0..per_layer_side {
            for ix in 0..per_layer_side {
                if inits.len() == n {
                    break 'outer;
                }
                let size = [rng.random_range(1.0..1.09), 0.2, rng.random_range(1.0..1.09)];
                let mut angle = || if tilt > 0.0 { rng.random_range(-tilt..tilt) } else { 0.0 };
                let q = UnitQuaternion::from_euler_angles(angle(), angle(), angle());
                let pos = Vector3::new(
                    (ix as f64 + 0.5) * cell + shift - pool / 2.0 + 0.2,
                    -0.1 - iy as f64 * 0.2,
                    (iz as f64 + 0.5) * cell + shift - pool / 2.0 + 0.2,
                );
                inits.push(BlockInit {
                    shape: shapes.len() as u32,
                    position: pos,
                    orientation: q,
                    velocity: Vector3::zeros(),
                    angular_velocity: Vector3::zeros(),
                });
                shapes.push(BlockShape::cuboid(size, 920.0).unwrap());
            }
        }
    }
    let mut boundaries = Boundary::pool_walls(pool);
    boundaries.push(Boundary::sheet(0.0, 0.0, numerics.polygon_sides));
    World::new(shapes, &inits, boundaries, Physics::default(), numerics).expect("bench rubble is valid")
}

/// A block's pose: rotation and centroid (m).
pub type Pose = (Matrix3<f64>, Vector3<f64>);

/// The kernel benchmark configurations: a lower 1.1 × 0.2 × 1.1 m box at the origin (no
/// rotation) and 64 poses (rotation, centroid) of an equal upper box per case:
///
/// - `face_on_face`: stacked, offset by a quarter of a side, 1 mm overlap, tilted by up to
///   0.05° (the densest contact a rubble has);
/// - `edge_on_face`: the upper box tilted by 15°, one edge 5 mm into the lower box;
/// - `corner_on_face`: tilted about two axes, one corner 5 mm in;
/// - `culled_early`: boxes whose bounding spheres overlap but whose boxes do not, rejected
///   before any clipping (most neighbour-list pairs of a rubble).
pub fn kernel_cases() -> (BlockShape, Vec<(&'static str, Vec<Pose>)>) {
    let sh = BlockShape::cuboid([1.1, 0.2, 1.1], 920.0).unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
    let small = 0.05f64.to_radians();
    let tilt15 = 15f64.to_radians();
    // Lowest point of the upper box relative to its centroid for a rotation r.
    fn lowest(r: &Matrix3<f64>) -> f64 {
        let mut y = f64::INFINITY;
        for i in 0..8 {
            let c = Vector3::new(
                if i & 1 != 0 { 0.55 } else { -0.55 },
                if i & 2 != 0 { 0.1 } else { -0.1 },
                if i & 4 != 0 { 0.55 } else { -0.55 },
            );
            y = y.min((r * c).y);
        }
        y
    }
    type DrawPose = Box<dyn Fn(&mut rand_chacha::ChaCha8Rng) -> Pose>;
    let cases: [(&'static str, DrawPose); 4] = [
        (
            "face_on_face",
            Box::new(move |rng| {
                let q = UnitQuaternion::from_euler_angles(
                    rng.random_range(-small..small),
                    rng.random_range(-small..small),
                    rng.random_range(-small..small),
                );
                (q.to_rotation_matrix().into_inner(), Vector3::new(0.275, 0.199, 0.275))
            }),
        ),
        (
            "edge_on_face",
            Box::new(move |rng| {
                let r = UnitQuaternion::from_euler_angles(
                    tilt15 + rng.random_range(-small..small),
                    rng.random_range(-small..small),
                    0.0,
                )
                .to_rotation_matrix()
                .into_inner();
                (r, Vector3::new(0.1, 0.1 - lowest(&r) - 0.005, 0.0))
            }),
        ),
        (
            "corner_on_face",
            Box::new(move |rng| {
                let r = UnitQuaternion::from_euler_angles(tilt15 + rng.random_range(-small..small), 0.0, tilt15)
                    .to_rotation_matrix()
                    .into_inner();
                (r, Vector3::new(0.0, 0.1 - lowest(&r) - 0.005, 0.0))
            }),
        ),
        (
            "culled_early",
            Box::new(|rng| {
                (
                    Matrix3::identity(),
                    Vector3::new(rng.random_range(-0.3..0.3), 0.3, rng.random_range(-0.3..0.3)),
                )
            }),
        ),
    ];
    let out = cases
        .iter()
        .map(|(name, make)| (*name, (0..64).map(|_| make(&mut rng)).collect()))
        .collect();
    (sh, out)
}

/// Throughput of the block-pair contact evaluation on [`kernel_cases`], as
/// (name, evaluations per second, active element pairs per evaluation), median of 7 windows.
pub fn kernel_throughput(samples: usize) -> Vec<(&'static str, f64, f64)> {
    let law = ContactLaw {
        penalty: 1e7,
        damping: 6e4,
        friction: 0.3,
        slip_epsilon: 1e-3,
    };
    let (sh, cases) = kernel_cases();
    let mut scratch = PairScratch::default();
    let a = BodyView {
        shape: &sh,
        position: Vector3::zeros(),
        rotation: Matrix3::identity(),
        velocity: Vector3::zeros(),
        omega: Vector3::zeros(),
    };
    let mut out = Vec::new();
    for (name, poses) in &cases {
        let mut rates = Vec::new();
        let mut active = 0;
        for _ in 0..7 {
            let t0 = Instant::now();
            let mut acc = 0.0;
            active = 0;
            for i in 0..samples {
                let (r, p) = poses[i % poses.len()];
                let b = BodyView {
                    rotation: r,
                    position: p,
                    ..a
                };
                let w = block_pair(&law, &a, &b, FaceSet::Boundary, &mut scratch);
                acc += w.force.y;
                active += w.active_element_pairs as u64;
            }
            std::hint::black_box(acc);
            rates.push(samples as f64 / t0.elapsed().as_secs_f64());
        }
        out.push((*name, median(&mut rates), active as f64 / samples as f64));
    }
    out
}

/// Step timing of a packed rubble.
#[derive(Clone, Debug)]
pub struct StepBench {
    pub blocks: usize,
    pub tilt_deg: f64,
    pub tetrahedra: usize,
    pub candidate_pairs: usize,
    pub active_block_pairs: usize,
    pub active_element_pairs: u64,
    /// Block pairs searched in full per step, over the timed steps (the rest were clipped
    /// from their contact caches).
    pub searches_per_step: f64,
    /// Face–element clippings per step, over the timed steps.
    pub clippings_per_step: f64,
    /// Block pairs whose contacts were held per step (the contact refresh), over the timed
    /// steps.
    pub held_per_step: f64,
    /// Median wall time of one step (s).
    pub median_step: f64,
    /// Fractions of the time in integration, geometry, broad phase, block contacts, boundary
    /// contacts, bonds.
    pub fractions: [f64; 6],
    /// Intact bonds at the end (0 without bonds).
    pub bonds: usize,
    /// Blocks held fixed (0 unless a far field is fixed).
    pub fixed: usize,
}

impl std::fmt::Display for StepBench {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let p = self.fractions.map(|x| 100.0 * x);
        write!(
            f,
            "{} blocks, {} tetrahedra, {} candidate pairs, {} touching block pairs, {} active element pairs, {:.1} pair searches and {:.0} clippings per step: median step {:.2} ms ({:.2} µs per touching pair); integration {:.1} %, geometry {:.1} %, broad phase {:.1} %, block contacts {:.1} %, boundary contacts {:.1} %",
            self.blocks, self.tetrahedra, self.candidate_pairs, self.active_block_pairs, self.active_element_pairs, self.searches_per_step, self.clippings_per_step, self.median_step * 1e3, self.median_step * 1e6 / self.active_block_pairs.max(1) as f64, p[0], p[1], p[2], p[3], p[4]
        )?;
        if self.bonds > 0 {
            write!(f, ", {} bonds {:.1} %", self.bonds, p[5])?;
        }
        if self.held_per_step > 0.0 {
            write!(f, "; {:.1} block pairs held per step", self.held_per_step)?;
        }
        if self.fixed > 0 {
            write!(f, "; {} blocks fixed", self.fixed)?;
        }
        Ok(())
    }
}

/// Times `steps` steps (after `warmup`) of a packed rubble of `n` blocks, `repeats` times.
/// The active element pairs are counted at the end, after `warmup` steps of settling.
pub fn step_timing(n: usize, tilt_deg: f64, warmup: u64, steps: u64, repeats: usize) -> Result<StepBench, String> {
    let w = packed_rubble(
        n,
        11,
        tilt_deg,
        Numerics {
            dt: 1e-4,
            ..Numerics::default()
        },
    );
    time_steps(w, tilt_deg, warmup, steps, repeats).map_err(|e| format!("packed rubble of {n} blocks: {e}"))
}

/// How a saved state is stepped by [`saved_state`]: the numerics a user can change
/// on it, each off by default (the state as saved, exact).
#[derive(Clone, Copy, Debug, Default)]
pub struct StateSetting<'a> {
    /// The contact skin (`None`: every pair searched in full at every step).
    pub contact_skin: Option<f64>,
    /// The contact refresh (method §2.8; a tolerance of 0: exact).
    pub refresh: crate::dynamics::params::ContactRefresh,
    /// The contacts frozen into bonds by this rule before the first step.
    pub bonds: Option<&'a crate::contact::bond_set::Freezing>,
    /// The far field held fixed beyond this distance from the indenter's axis (m), as
    /// `punch.active_radius_m` holds it when a punch starts.
    pub active_radius_m: Option<f64>,
}

/// The saved state at `path` (a generated rubble or a checkpoint) set up to be timed with the
/// numerics of `setting`, water drag off and the indenter as saved. Everything that can refuse
/// the state or the setting is checked here, before any timing.
pub fn saved_state(path: &std::path::Path, setting: &StateSetting) -> Result<World, String> {
    let mut w = crate::checkpoint::SavedState::load(path)?.restore()?;
    w.drag = None;
    w.contact_skin = setting.contact_skin;
    w.numerics.contact_refresh = setting.refresh;
    if let Some(rule) = setting.bonds {
        w.freeze_bonds(rule).map_err(|e| format!("{}: {e}", path.display()))?;
    }
    if let Some(radius) = setting.active_radius_m {
        match w.boundaries.iter().find_map(|b| b.indenter_radius()) {
            Some(r) if radius > r => {}
            Some(r) => {
                return Err(format!(
                    "{}: a far field fixed beyond {radius} m would hold blocks under the indenter of radius {r} m: give a distance above it",
                    path.display()
                ))
            }
            None => return Err(format!("{}: the state has no indenter, so no far field to fix", path.display())),
        }
        let mask = crate::experiment::punch::far_field_mask(&w, radius);
        w.fix_blocks(mask).map_err(|e| format!("{}: {e}", path.display()))?;
    }
    Ok(w)
}

/// Times `steps` steps (after `warmup`) of `w`, a state set up by [`saved_state`] from `path`
/// (named in a failure), `repeats` times.
pub fn saved_state_timing(
    path: &std::path::Path,
    w: World,
    warmup: u64,
    steps: u64,
    repeats: usize,
) -> Result<StepBench, String> {
    time_steps(w, f64::NAN, warmup, steps, repeats).map_err(|e| format!("{}: {e}", path.display()))
}

/// `steps` steps `repeats` times after `warmup`; fails if the world turns unstable.
fn time_steps(mut w: World, tilt_deg: f64, warmup: u64, steps: u64, repeats: usize) -> Result<StepBench, String> {
    let unstable = |k: u64, e: crate::world::Instability| format!("unstable at step {k} of the bench: {e}");
    for k in 0..warmup {
        w.step().map_err(|e| unstable(k, e))?;
    }
    let mut per_step = Vec::new();
    let before = w.timings;
    let (mut searches, mut clippings, mut held) = (0, 0, 0);
    for _ in 0..repeats {
        let t0 = Instant::now();
        for _ in 0..steps {
            w.step().map_err(|e| unstable(w.step_count, e))?;
            searches += w.stats.pair_searches;
            clippings += w.stats.tested_element_pairs;
            held += w.stats.held_block_pairs;
        }
        per_step.push(t0.elapsed().as_secs_f64() / steps as f64);
    }
    let d = |a: Duration, b: Duration| (a - b).as_secs_f64();
    let t = &w.timings;
    let parts = [
        d(t.integration, before.integration),
        d(t.geometry, before.geometry),
        d(t.broad_phase, before.broad_phase),
        d(t.block_contacts, before.block_contacts),
        d(t.boundary_contacts, before.boundary_contacts),
        d(t.bonds, before.bonds),
    ];
    let total: f64 = parts.iter().sum();
    Ok(StepBench {
        blocks: w.bodies.len(),
        tilt_deg,
        tetrahedra: w.bodies.shape.iter().map(|&s| w.shapes[s as usize].tets.len()).sum(),
        candidate_pairs: w.stats.candidate_pairs,
        active_block_pairs: w.stats.active_block_pairs,
        active_element_pairs: w.stats.active_element_pairs,
        searches_per_step: searches as f64 / (steps as f64 * repeats as f64),
        clippings_per_step: clippings as f64 / (steps as f64 * repeats as f64),
        held_per_step: held as f64 / (steps as f64 * repeats as f64),
        median_step: median(&mut per_step),
        fractions: parts.map(|p| p / total),
        bonds: w.bonds.as_ref().map_or(0, |b| b.counts().intact),
        fixed: w.fixed_blocks(),
    })
}
