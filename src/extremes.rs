//! Stability at the extremes of the parameter ranges of method §3: one short scene per corner
//! (s, c, μ, block size and shape, indenter speed), the energy bound that a stable run must
//! keep, and the measured largest stable Δt against the critical estimate. Used by the tests
//! (`tests/stability.rs`) and by `keelsim stability`, which writes `validation/stability.md`.
//!
//! The scene: a three-layer lattice of equal blocks (small seeded tilts, 50 mm gaps) released
//! just below the sheet of a 6 m pool, the indenter (1.5 m, bottom 50 mm below the sheet)
//! driven down from t = 0. **Energy bound**: contacts, friction and damping can only store or
//! dissipate energy, so the blocks' kinetic energy may never exceed what the loads put in,
//! E_k(t) ≤ E_k(0) + W_b(t) + W_i(t), with W_b = Σ_j B_j (y_j(t) − y_j(0)) the work of
//! buoyancy and W_i = ∫ F_i · v_i dt the work of the indenter. An unstable run gains energy
//! without bound and breaks it; a stable one stays below, up to the integration error, for
//! which `ENERGY_SLACK` is allowed.

use crate::dynamics::params::ContactRefresh;
use crate::dynamics::{Numerics, Physics};
use crate::geometry::BlockShape;
use crate::scene::{Boundary, BoundaryKind, IndenterMotion};
use crate::world::{BlockInit, SetupError, World};
use nalgebra::{UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use serde::Serialize;

/// Allowed excess of E_k over the energy put in, as a fraction of that energy (plus 1 mJ):
/// the leapfrog's energy error at a stable step is far smaller (the undamped collision test
/// measures 6e-8 relative at 4e-4 s), while an unstable mode grows by orders of magnitude.
pub const ENERGY_SLACK: f64 = 0.05;

/// One corner of the parameter ranges.
#[derive(Clone, Debug, Serialize)]
pub struct Corner {
    pub name: &'static str,
    /// Penalty s (N/m²).
    pub penalty: f64,
    /// Damping c (N s/m³).
    pub damping: f64,
    pub friction: f64,
    /// Block size (m): length, thickness, width.
    pub block: [f64; 3],
    /// Indenter speed (m/s), reached at 25 mm/s².
    pub indenter_speed: f64,
    /// Simulated time (s).
    pub duration: f64,
}

/// The reference values, from which each corner changes one thing.
const REF: Corner = Corner {
    name: "reference",
    penalty: 1e7,
    damping: 6e4,
    friction: 0.3,
    block: [1.1, 0.2, 1.1],
    indenter_speed: 0.025,
    duration: 1.0,
};

/// The corners of method §3's ranges: s = 1e5 and 1e8, c = 0 (below the range: no damping at
/// all) and 8e4, μ = 0.05 and 0.6, the smallest (0.3 m) and the most elongated (1.5 × 0.3 m)
/// blocks, and the fastest indenter (50 mm/s, run long enough to reach it), plus the
/// reference (s = 1e7, c = 6e4, μ = 0.3, 1.1 × 0.2 × 1.1 m blocks, 25 mm/s).
pub fn corners() -> Vec<Corner> {
    vec![
        REF,
        Corner {
            name: "penalty 1e5",
            penalty: 1e5,
            ..REF
        },
        Corner {
            name: "penalty 1e8",
            penalty: 1e8,
            ..REF
        },
        Corner {
            name: "damping 0",
            damping: 0.0,
            ..REF
        },
        Corner {
            name: "damping 8e4",
            damping: 8e4,
            ..REF
        },
        Corner {
            name: "friction 0.05",
            friction: 0.05,
            ..REF
        },
        Corner {
            name: "friction 0.6",
            friction: 0.6,
            ..REF
        },
        Corner {
            name: "smallest blocks",
            block: [0.3, 0.2, 0.3],
            ..REF
        },
        Corner {
            name: "elongated blocks",
            block: [1.5, 0.2, 0.3],
            ..REF
        },
        Corner {
            name: "fastest indenter",
            indenter_speed: 0.05,
            duration: 2.5,
            ..REF
        },
    ]
}

/// The corner's scene at time step `dt` (refused above the estimate unless `allow_above`).
pub fn scene(c: &Corner, dt: f64, allow_above: bool) -> Result<World, SetupError> {
    scene_with(c, dt, allow_above, ContactRefresh::default())
}

/// [`scene`] with its contacts under the contact refresh `refresh` (method §2.8).
pub fn scene_with(c: &Corner, dt: f64, allow_above: bool, refresh: ContactRefresh) -> Result<World, SetupError> {
    let numerics = Numerics {
        dt,
        penalty: c.penalty,
        damping: c.damping,
        friction: c.friction,
        allow_dt_above_estimate: allow_above,
        contact_refresh: refresh,
        ..Numerics::default()
    };
    let shape = BlockShape::cuboid(c.block, 920.0).map_err(|e| SetupError::Invalid(e.to_string()))?;
    let gap = 0.05;
    let span = 5.2;
    let (nx, nz) = (
        ((span / (c.block[0] + gap)).floor() as usize).max(1),
        ((span / (c.block[2] + gap)).floor() as usize).max(1),
    );
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
    let mut blocks = Vec::new();
    for layer in 0..3 {
        for ix in 0..nx {
            for iz in 0..nz {
                let x = (ix as f64 - (nx as f64 - 1.0) / 2.0) * (c.block[0] + gap);
                let z = (iz as f64 - (nz as f64 - 1.0) / 2.0) * (c.block[2] + gap);
                let y = -0.1 - c.block[1] / 2.0 - layer as f64 * (c.block[1] + gap);
                let tilt = |r: &mut rand_chacha::ChaCha8Rng| r.random_range(-0.02..0.02);
                blocks.push(BlockInit {
                    shape: 0,
                    position: Vector3::new(x, y, z),
                    orientation: UnitQuaternion::from_euler_angles(tilt(&mut rng), tilt(&mut rng), tilt(&mut rng)),
                    velocity: Vector3::zeros(),
                    angular_velocity: Vector3::zeros(),
                });
            }
        }
    }
    let mut boundaries = Boundary::pool_walls(6.0);
    boundaries.push(Boundary::sheet(0.0, 0.75, numerics.polygon_sides));
    boundaries.push(Boundary::indenter(
        -0.05,
        0.75,
        numerics.polygon_sides,
        IndenterMotion {
            start_time: 0.0,
            speed: c.indenter_speed,
            acceleration: 0.025,
            max_displacement: 1.0,
        },
    ));
    World::new(vec![shape], &blocks, boundaries, Physics::default(), numerics)
}

/// How a corner run went.
#[derive(Clone, Debug, Serialize)]
pub struct Outcome {
    pub dt: f64,
    /// Whether it kept the energy bound and stayed finite to the end.
    pub stable: bool,
    /// Largest E_k / (E_k(0) + W_b + W_i) seen (–).
    pub worst_energy_ratio: f64,
    /// Largest kinetic energy (J).
    pub max_kinetic_energy: f64,
    /// Why it stopped early, if it did.
    pub failure: Option<String>,
}

/// Runs the corner's scene at `dt` (the estimate is not enforced) for its duration, checking
/// the energy bound every step.
pub fn run(c: &Corner, dt: f64) -> Result<Outcome, SetupError> {
    run_with(c, dt, ContactRefresh::default())
}

/// [`run`] with the contact refresh `refresh`.
pub fn run_with(c: &Corner, dt: f64, refresh: ContactRefresh) -> Result<Outcome, SetupError> {
    let mut w = scene_with(c, dt, true, refresh)?;
    let k = w
        .boundaries
        .iter()
        .position(|b| matches!(b.kind, BoundaryKind::Indenter { .. }))
        .expect("the scene has an indenter");
    let y0: Vec<f64> = w.bodies.position.iter().map(|p| p.y).collect();
    let b: Vec<f64> = (0..w.bodies.len()).map(|j| w.buoyancy(j).y).collect();
    let e0 = w.kinetic_energy();
    let mut w_ind = 0.0;
    let (mut worst, mut max_ke) = (0.0f64, e0);
    let steps = (c.duration / dt).round() as u64;
    for _ in 0..steps {
        let speed = match &w.boundaries[k].kind {
            BoundaryKind::Indenter { motion, .. } => motion.displacement_and_speed(w.time).1,
            _ => 0.0,
        };
        if let Err(e) = w.step() {
            return Ok(Outcome {
                dt,
                stable: false,
                worst_energy_ratio: worst,
                max_kinetic_energy: max_ke,
                failure: Some(e.what),
            });
        }
        // Work on the blocks: the indenter moves down at `speed` and the blocks push it up
        // with boundary_force, so it does F_y · speed · Δt on them (midpoint of the step).
        let speed_after = match &w.boundaries[k].kind {
            BoundaryKind::Indenter { motion, .. } => motion.displacement_and_speed(w.time).1,
            _ => 0.0,
        };
        w_ind += w.boundary_force[k].y * 0.5 * (speed + speed_after) * dt;
        let w_b: f64 = (0..w.bodies.len())
            .map(|j| b[j] * (w.bodies.position[j].y - y0[j]))
            .sum();
        let ek = w.kinetic_energy();
        let input = (e0 + w_b + w_ind).max(0.0);
        max_ke = max_ke.max(ek);
        worst = worst.max(ek / input.max(1e-3));
        if ek > (1.0 + ENERGY_SLACK) * input + 1e-3 {
            return Ok(Outcome {
                dt,
                stable: false,
                worst_energy_ratio: worst,
                max_kinetic_energy: max_ke,
                failure: Some(format!(
                    "kinetic energy {ek:.3e} J above the {input:.3e} J put in at t = {:.4} s",
                    w.time
                )),
            });
        }
    }
    Ok(Outcome {
        dt,
        stable: true,
        worst_energy_ratio: worst,
        max_kinetic_energy: max_ke,
        failure: None,
    })
}

/// The critical estimate of a corner's scene (s).
pub fn estimate(c: &Corner) -> f64 {
    scene(c, 1e-12, false)
        .ok()
        .and_then(|w| w.critical_step.map(|s| s.dt))
        .unwrap_or(f64::NAN)
}

/// Multiples of the estimate tried when measuring the limit.
pub const FACTORS: [f64; 9] = [1.0, 1.25, 1.5, 2.0, 2.5, 3.0, 4.0, 6.0, 8.0];

/// One corner's line of the stability report.
#[derive(Clone, Debug, Serialize)]
pub struct Limit {
    pub corner: Corner,
    pub blocks: usize,
    /// Critical estimate (s).
    pub estimate: f64,
    /// Whether Δt = 1.01 × estimate is refused without `allow_dt_above_estimate`.
    pub refused_above: bool,
    /// The runs at each factor tried, up to the first unstable one.
    pub runs: Vec<(f64, Outcome)>,
}

impl Limit {
    /// Largest stable multiple of the estimate among those tried (0 if none).
    pub fn stable_factor(&self) -> f64 {
        self.runs.iter().filter(|r| r.1.stable).map(|r| r.0).fold(0.0, f64::max)
    }
}

/// Measures a corner: its estimate, the refusal above it, and the runs at `FACTORS` × the
/// estimate until the first one that breaks the energy bound.
pub fn measure(c: &Corner) -> Result<Limit, SetupError> {
    let est = estimate(c);
    let blocks = scene(c, est, false)?.bodies.len();
    let refused_above = matches!(scene(c, 1.01 * est, false), Err(SetupError::TimeStepTooLarge { .. }));
    let mut runs = Vec::new();
    for f in FACTORS {
        let o = run(c, f * est)?;
        let stable = o.stable;
        runs.push((f, o));
        if !stable {
            break;
        }
    }
    Ok(Limit {
        corner: c.clone(),
        blocks,
        estimate: est,
        refused_above,
        runs,
    })
}

/// `stability.md`: per corner the estimate, the refusal, the largest stable multiple tried and
/// what broke the next one; and `stability.csv` with every run.
pub fn write_report(dir: &std::path::Path, limits: &[Limit], command: &str) -> Result<(), String> {
    use std::fmt::Write as _;
    let mut md = String::new();
    let _ = writeln!(md, "# Stability at the extremes of the parameter ranges\n");
    let _ = writeln!(
        md,
        "Generated by `{command}` (the scenes and the energy bound are documented in \
         `keelsim::extremes`; every run is in `stability.csv`). Each corner changes one \
         parameter of the reference (s = 1e7 N/m², c = 6e4 N s/m³, μ = 0.3, 1.1 × 0.2 × 1.1 m \
         blocks, indenter at 25 mm/s) to an end of its range in method §3: a three-layer lattice \
         of blocks released under the sheet of a 6 m pool while the 1.5 m indenter moves down. \
         A run is stable if it stays finite and its kinetic energy never exceeds the energy \
         the loads put in (buoyancy and indenter work) by more than {:.0} %. Δt is tried at \
         {:?} × the critical estimate, up to the first unstable run.\n",
        ENERGY_SLACK * 100.0,
        FACTORS
    );
    let _ = writeln!(
        md,
        "| corner | blocks | estimate Δt (s) | 1.01 × estimate refused | largest stable Δt tried | / estimate | next multiple |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|---|");
    let mut csv =
        String::from("corner,blocks,estimate_s,factor,dt_s,stable,worst_energy_ratio,max_kinetic_energy_j,failure\n");
    for l in limits {
        let f = l.stable_factor();
        let next = l
            .runs
            .iter()
            .find(|r| !r.1.stable)
            .map_or("stable at every multiple tried".to_string(), |r| {
                format!("{} ×: {}", r.0, r.1.failure.clone().unwrap_or_default())
            });
        let _ = writeln!(
            md,
            "| {} | {} | {:.3e} | {} | {:.3e} | {} | {} |",
            l.corner.name,
            l.blocks,
            l.estimate,
            if l.refused_above { "yes" } else { "**no**" },
            f * l.estimate,
            f,
            next
        );
        for (fac, o) in &l.runs {
            let _ = writeln!(
                csv,
                "{},{},{},{},{},{},{},{},\"{}\"",
                l.corner.name,
                l.blocks,
                l.estimate,
                fac,
                o.dt,
                o.stable,
                o.worst_energy_ratio,
                o.max_kinetic_energy,
                o.failure.clone().unwrap_or_default().replace('"', "'")
            );
        }
    }
    let _ = writeln!(
        md,
        "\nA ratio above 1 means the estimate is conservative for that corner by that much (at \
         least: only the listed multiples were tried); below 1 would mean the estimate lets \
         through a step that is unstable, which the tests in `tests/stability.rs` forbid."
    );
    std::fs::write(dir.join("stability.md"), md).map_err(|e| e.to_string())?;
    std::fs::write(dir.join("stability.csv"), csv).map_err(|e| e.to_string())
}
