//! The scenario file's tables and keys as serde reads them: one struct per table, every key
//! optional unless the scene cannot do without it, unknown keys refused. What each key means,
//! its default and its allowed range are in `docs/scenario.md`; the parent module resolves
//! and checks them.

use serde::Deserialize;

#[derive(Debug, Deserialize, Clone)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// A name for the outputs.
    #[serde(default)]
    pub name: Option<String>,
    #[serde(default)]
    pub run: RunSpec,
    #[serde(default)]
    pub physics: PhysicsSpec,
    #[serde(default)]
    pub numerics: NumericsSpec,
    #[serde(default)]
    pub pool: Option<PoolSpec>,
    #[serde(default)]
    pub walls: Vec<WallSpec>,
    #[serde(default)]
    pub sheet: Option<SheetSpec>,
    #[serde(default)]
    pub indenter: Option<IndenterSpec>,
    #[serde(default)]
    pub blocks: Vec<BlockSpec>,
    #[serde(default)]
    pub block_lattice: Vec<LatticeSpec>,
    /// Generate a rubble (method §3) instead of, or in addition to, explicit blocks.
    #[serde(default)]
    pub rubble: Option<RubbleSection>,
    /// Punch the rubble with the indenter after generation.
    #[serde(default)]
    pub punch: Option<PunchSection>,
    /// Numerics of the rapier cross-check model (`keelsim punch --engine rapier`); ignored by the native engine.
    #[serde(default)]
    pub rapier: Option<RapierSection>,
    /// Freeze bonds between blocks in contact (method §2.7).
    #[serde(default)]
    pub bonds: Option<BondsSection>,
}

/// `[bonds]`: the contacts freeze into bonds at `freeze_at`. Defaults and ranges in
/// docs/scenario.md.
#[derive(Debug, Deserialize, Clone, Default)]
#[serde(deny_unknown_fields)]
pub struct BondsSection {
    /// "punch_start" (the default: the rubble as the punch finds it) or "start" (the scene
    /// at t = 0, for scenes of explicit blocks run with `keelsim run`).
    pub freeze_at: Option<String>,
    /// σ_t (Pa). Default: `cohesion_pa`.
    pub tensile_strength_pa: Option<f64>,
    /// c of τ_c = c + σ_n tan φ_b (Pa). Default 4000.
    pub cohesion_pa: Option<f64>,
    /// φ_b (degrees, [0, 90)). Default 25.
    pub friction_angle_deg: Option<f64>,
    /// k_n (N/m³). Default 1e9.
    pub normal_stiffness_n_m3: Option<f64>,
    /// k_s (N/m³). Default 0.4 k_n.
    pub shear_stiffness_n_m3: Option<f64>,
    /// A_b over the contact patch's area, (0, 1]. Default 0.33.
    pub area_ratio: Option<f64>,
    /// The patch covers the touching blocks' surfaces within this gap (m). Default 0.
    pub gap_m: Option<f64>,
    /// Share of contacts that bond, [0, 1]. Default 1.
    pub fraction: Option<f64>,
    /// Seed of which contacts bond. Default 1.
    pub seed: Option<u64>,
    /// G_f of linear softening (J/m²); absent: brittle.
    pub softening_energy_j_m2: Option<f64>,
    /// Bond the blocks touching the sheet's underside to it. Default false.
    pub to_sheet: Option<bool>,
}

/// `[rubble]`: how the keel is generated.
#[derive(Debug, Deserialize, Clone, Default)]
#[serde(deny_unknown_fields)]
pub struct RubbleSection {
    /// Seed of sizes, yaws and release velocities. Default 1.
    pub seed: Option<u64>,
    /// Number of blocks. Give this or `target_keel_depth_m`.
    pub blocks: Option<usize>,
    /// Keel depth to aim for (m): N = (1 − η) h a² / V̄ with η = `assumed_porosity`.
    pub target_keel_depth_m: Option<f64>,
    /// Porosity assumed to turn a target depth into a block count. Default 0.35.
    pub assumed_porosity: Option<f64>,
    /// Mean block side (m). Default 1.1.
    pub side_mean_m: Option<f64>,
    /// Half-width of the uniform side distribution (m). Default 0.4.
    pub side_half_range_m: Option<f64>,
    /// Block thickness (m). Default 0.2.
    pub thickness_m: Option<f64>,
    /// Fraction of elongated blocks (width halved). Default 0.
    pub elongated_fraction: Option<f64>,
    /// Fraction of small blocks (sides 0.3 … 0.7 m). Default 0.
    pub small_fraction: Option<f64>,
    /// All blocks thickness × side_mean × side_mean. Default false.
    pub uniform: Option<bool>,
    /// Largest random release speed per component (m/s). Default 0.2.
    pub release_speed_m_s: Option<f64>,
    /// Largest random release spin per component (rad/s). Default 0.5.
    pub release_spin_rad_s: Option<f64>,
    /// Smallest gap between blocks at release (m). Default 0.05.
    pub release_gap_m: Option<f64>,
    /// Volume fraction of ice in the release volume (–). Default 0.15.
    pub release_fraction: Option<f64>,
    /// Placement tries in a row that may fail before the release volume is deepened by one
    /// block thickness (1 … 1 000 000). Default 400. More tries pack the release closer to
    /// `release_fraction` (random placement jams below it), so the rubble forms sooner.
    pub release_tries: Option<u32>,
    /// Water drag coefficient C_d while the rubble forms (–). Default 1.0; 0 turns drag off.
    pub drag_coefficient: Option<f64>,
    /// Generation-only penalty (N/m²): a softer contact while the rubble forms allows a longer
    /// generation time step. Default: numerics.penalty_n_m2 (no change).
    pub penalty_n_m2: Option<f64>,
    /// Generation-only time step (s), checked against the critical estimate at the
    /// generation penalty. Default: numerics.dt_s.
    pub dt_s: Option<f64>,
    /// Generation-only contact refresh tolerance (m; 0: exact contacts while the rubble
    /// forms, whatever numerics.contact_refresh_m). Default: numerics.contact_refresh_m.
    pub contact_refresh_m: Option<f64>,
    /// With generation-only numerics: time the settled rubble re-settles with the scenario's
    /// numerics before it is saved (s). Default 0.5.
    pub resettle_s: Option<f64>,
    /// Generation ends when the blocks' root-mean-square speed √(2 E_k / M) falls below this
    /// (m/s), after `min_duration_s`. Default 0.005.
    pub settle_speed_m_s: Option<f64>,
    /// Shortest generation (s). Default 2.
    pub min_duration_s: Option<f64>,
    /// Longest generation (s): the run stops there with a warning if still moving. Default 60.
    pub max_duration_s: Option<f64>,
    /// Porosity η to compact the formed rubble to, by forming it again at lower μ (method
    /// §3). Default: none (the rubble as it forms).
    pub target_porosity: Option<f64>,
    /// How near the target η is near enough (–). Default 0.01.
    pub porosity_tolerance: Option<f64>,
}

/// `[punch]`: the punch after generation.
#[derive(Debug, Deserialize, Clone, Default)]
#[serde(deny_unknown_fields)]
pub struct PunchSection {
    /// Block friction during the punch (overrides numerics.friction).
    pub friction: Option<f64>,
    /// Indenter displacement to reach (m). Default 0.7.
    pub delta_max_m: Option<f64>,
    /// δ interval of the force record (m); each row is the mean over its interval. Default 0.001.
    pub record_interval_m: Option<f64>,
    /// δ interval of VTK snapshots (m). Default 0.1.
    pub snapshot_interval_m: Option<f64>,
    /// δ at which displacement fields and keel-bottom profiles are written (m).
    /// Default [0.1, 0.3, 0.5, 0.7].
    pub field_deltas_m: Option<Vec<f64>>,
    /// δ interval of the fine keel-bottom record `bottom_fine.csv` (m). Default 0.01.
    pub bottom_profile_interval_m: Option<f64>,
    /// δ up to which the fine keel-bottom record is taken (m); 0 turns it off. Default
    /// 0.25, or delta_max_m if smaller.
    pub bottom_profile_until_m: Option<f64>,
    /// Failure angles α (degrees) for the buoyancy of a rubble cone F_α. Default [0, 15, 30].
    pub cone_angles_deg: Option<Vec<f64>>,
    /// When a saved rubble is punched with `[numerics]` that differ from those it was saved
    /// with (Δt, s, c, …: a speed–accuracy study), the rubble first re-settles with the new
    /// numerics for this long, indenter held (s). Default 0.5.
    pub resettle_s: Option<f64>,
    /// Far field held fixed during the punch (m): blocks whose centroid is farther than this
    /// from the indenter axis when the punch starts do not move, and their contacts with each
    /// other are not evaluated. Must exceed the indenter radius. Default: none (every block
    /// moves). `validation/tradeoff.md` measures what it does to τ_δ0 and to the cost.
    pub active_radius_m: Option<f64>,
    /// When the punch μ is below the μ the saved rubble was formed with, let the rubble form
    /// again at the punch μ (water drag, `[rubble]` settle rule, indenter held) before the
    /// punch, and measure h_δ0 and η on that rubble. A rubble at rest at μ_g is at rest at any
    /// larger μ but compacts under its buoyancy at a smaller one. Default true.
    pub settle_at_lower_friction: Option<bool>,
    /// Let the saved rubble form again at this μ before the punch (as for
    /// `settle_at_lower_friction`), then punch it at `punch.friction`: a rubble formed at
    /// another μ than the one it was saved with, for instance to ask how a rubble formed at
    /// μ = 0.1 takes a punch at μ = 0.3 (the reference does not say at which μ its rubbles
    /// formed). Nothing re-settles when it equals the saved rubble's μ. Default: none
    /// (`settle_at_lower_friction` decides); the two cannot both be set.
    pub settle_friction: Option<f64>,
}

/// `[rapier]`: numerics of the rapier cross-check (`keelsim punch --engine rapier`). The defaults come
/// from the convergence check in `validation/crosscheck.md`.
#[derive(Debug, Deserialize, Clone, Default)]
#[serde(deny_unknown_fields)]
pub struct RapierSection {
    /// Time step (s). Default `crosscheck::RapierSettings::default().dt`.
    pub dt_s: Option<f64>,
    /// Solver substeps per step (rapier's `num_solver_iterations`).
    pub substeps: Option<usize>,
    /// Contact softness: natural frequency (Hz) and damping ratio of rapier's soft contact
    /// constraint (how far contacts sink in under load).
    pub contact_natural_frequency_hz: Option<f64>,
    pub contact_damping_ratio: Option<f64>,
    /// "coulomb" (one friction cone per contact point) or "simplified" (rapier's default,
    /// one per group of 4 points plus a twist constraint).
    pub friction_model: Option<String>,
    /// Reuse contacts of pairs that moved less than rapier's recycle distance (a speed-up
    /// that leaves contact points stale by up to 0.05 m).
    pub contact_recycling: Option<bool>,
    /// Settling of the saved rubble on rapier's contacts before the punch (s).
    pub settle_s: Option<f64>,
}

/// How long to run and what to write.
#[derive(Debug, Deserialize, Clone, Default)]
#[serde(deny_unknown_fields)]
pub struct RunSpec {
    /// Simulated duration (s). Exactly one of `duration_s` and `steps` may be given; with
    /// neither, 1 s is run.
    pub duration_s: Option<f64>,
    /// Number of steps (0 allowed: writes the initial state only).
    pub steps: Option<u64>,
    /// Interval between CSV records (s). Default: 100 records over the run.
    pub output_interval_s: Option<f64>,
    /// Interval between VTK snapshots (s). Default (or 0): the first and last state only.
    pub vtk_interval_s: Option<f64>,
}

#[derive(Debug, Deserialize, Clone, Default)]
#[serde(deny_unknown_fields)]
pub struct PhysicsSpec {
    pub gravity_m_s2: Option<f64>,
    pub water_density_kg_m3: Option<f64>,
    pub ice_density_kg_m3: Option<f64>,
}

#[derive(Debug, Deserialize, Clone, Default)]
#[serde(deny_unknown_fields)]
pub struct NumericsSpec {
    pub dt_s: Option<f64>,
    pub penalty_n_m2: Option<f64>,
    pub damping_n_s_m3: Option<f64>,
    pub friction: Option<f64>,
    pub slip_epsilon_m_s: Option<f64>,
    pub boundary_potential_depth_m: Option<f64>,
    pub polygon_sides: Option<usize>,
    pub neighbour_margin_m: Option<f64>,
    pub allow_dt_above_estimate: Option<bool>,
    pub max_speed_m_s: Option<f64>,
    pub contact_refresh_m: Option<f64>,
    pub contact_refresh_max_steps: Option<u32>,
}

/// A square pool of side `side_m` centred on the y axis: four frictionless walls.
#[derive(Debug, Deserialize, Clone)]
#[serde(deny_unknown_fields)]
pub struct PoolSpec {
    pub side_m: f64,
    #[serde(default)]
    pub friction: Option<f64>,
}

/// A fixed plane; the solid lies on the side opposite `normal` (which points into the pool).
#[derive(Debug, Deserialize, Clone)]
#[serde(deny_unknown_fields)]
pub struct WallSpec {
    pub name: Option<String>,
    pub point_m: [f64; 3],
    pub normal: [f64; 3],
    #[serde(default)]
    pub friction: Option<f64>,
}

/// The level ice sheet: bottom at `bottom_y_m` (default 0), a hole of `hole_radius_m` around
/// the y axis (default: the indenter's radius, or none without indenter).
#[derive(Debug, Deserialize, Clone, Default)]
#[serde(deny_unknown_fields)]
pub struct SheetSpec {
    pub bottom_y_m: Option<f64>,
    pub hole_radius_m: Option<f64>,
    pub friction: Option<f64>,
}

/// The indenter: a vertical cylinder around the y axis, bottom at `bottom_y_m` (= −δ0).
#[derive(Debug, Deserialize, Clone)]
#[serde(deny_unknown_fields)]
pub struct IndenterSpec {
    pub diameter_m: f64,
    pub bottom_y_m: f64,
    /// Target speed (m/s); 0 holds it in place. Default 0.
    pub speed_m_s: Option<f64>,
    /// Acceleration to the target speed (m/s²). Default 0.025.
    pub acceleration_m_s2: Option<f64>,
    /// When the punch starts (s). Default 0.
    pub start_s: Option<f64>,
    /// Displacement at which it stops (m). Default 0.7.
    pub max_displacement_m: Option<f64>,
    pub friction: Option<f64>,
    /// Stiffness of a compliant loading rig (N/m): the indenter is driven through a spring
    /// from the prescribed motion. Default: none (the indenter follows the motion exactly).
    pub rig_stiffness_n_m: Option<f64>,
    /// The indenter's mass on the rig (kg); required with `rig_stiffness_n_m`.
    pub mass_kg: Option<f64>,
    /// The rig's damping ratio ζ = c/(2√(k m)) (–). Default 0.
    pub rig_damping_ratio: Option<f64>,
}

/// One block: a box (`size_m`) placed with its centroid at `position_m`, or a convex hull of
/// `vertices_m` given in world coordinates at t = 0.
#[derive(Debug, Deserialize, Clone, Default)]
#[serde(deny_unknown_fields)]
pub struct BlockSpec {
    pub size_m: Option<[f64; 3]>,
    pub vertices_m: Option<Vec<[f64; 3]>>,
    pub position_m: Option<[f64; 3]>,
    /// Rotation as roll (about x), pitch (about y), yaw (about z) in degrees, composed
    /// R = R_z(yaw) R_y(pitch) R_x(roll).
    pub rotation_deg: Option<[f64; 3]>,
    /// Rotation as a unit quaternion [w, x, y, z] (normalised on reading).
    pub quaternion: Option<[f64; 4]>,
    pub velocity_m_s: Option<[f64; 3]>,
    pub angular_velocity_rad_s: Option<[f64; 3]>,
    pub density_kg_m3: Option<f64>,
}

/// A regular lattice of equal boxes, optionally tilted at random (seeded).
#[derive(Debug, Deserialize, Clone)]
#[serde(deny_unknown_fields)]
pub struct LatticeSpec {
    pub size_m: [f64; 3],
    /// Centroid of the first block (m).
    pub origin_m: [f64; 3],
    pub count: [usize; 3],
    /// Centroid spacing along x, y, z (m).
    pub spacing_m: [f64; 3],
    /// Largest random tilt about each axis (degrees). Default 0.
    pub tilt_deg: Option<f64>,
    /// Seed of the tilts. Default 0.
    pub seed: Option<u64>,
    pub density_kg_m3: Option<f64>,
}
