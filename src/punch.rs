//! The punch-through experiment (method §3): generate a rubble under the level ice, then push
//! the indenter down through it and record F(δ). Each phase can be checkpointed, interrupted
//! (Ctrl-C) and resumed, and continues bitwise as an uninterrupted run would.

use crate::checkpoint::{self, SavedState};
use crate::dynamics::Numerics;
use crate::output::write_vtk_mesh;
use crate::progress::Progress;
use crate::scene::drag::WaterDrag;
use crate::scene::{Boundary, BoundaryKind};
use crate::world::{Instability, World};
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};
use std::fs::OpenOptions;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// How generation runs and when it ends.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GenerationSettings {
    /// Water drag coefficient while the rubble forms (0: none).
    pub drag_coefficient: f64,
    /// Root-mean-square block speed √(2 E_k / M) below which the rubble counts as settled (m/s).
    pub settle_speed: f64,
    /// Shortest generation (s).
    pub min_duration: f64,
    /// Longest generation (s).
    pub max_duration: f64,
    /// Optional generation-only numerics: while the blocks rise and settle, the penalty and
    /// time step may be softer and longer (a speed-up that does not touch the punch). Once
    /// settled, the scenario's own numerics are restored and the rubble re-settles for
    /// `resettle` seconds (drag on) before it is saved, so that its contacts carry the
    /// punch's penalty.
    pub penalty: Option<f64>,
    pub dt: Option<f64>,
    /// Re-settling time with the scenario's numerics after generation-only numerics (s).
    pub resettle: f64,
}

/// How the punch runs and what it records.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PunchSettings {
    /// Block friction during the punch (None: keep numerics.friction).
    pub friction: Option<f64>,
    /// Final indenter displacement (m).
    pub delta_max: f64,
    /// δ interval of the force record (m).
    pub record_interval: f64,
    /// δ interval of VTK snapshots (m).
    pub snapshot_interval: f64,
    /// δ at which displacement fields and keel-bottom profiles are taken (m).
    pub field_deltas: Vec<f64>,
    /// Cone angles α (deg) for F_α.
    pub cone_angles_deg: Vec<f64>,
    /// Re-settling time when the punch's numerics differ from the rubble's (s).
    pub resettle: f64,
    /// Far field held fixed: blocks whose centroid is farther than this from the indenter's
    /// axis when the punch starts do not move (m). None: every block moves.
    pub active_radius: Option<f64>,
    /// Re-settle a saved rubble at the punch μ when that is below the μ it was saved with
    /// (see `experiment::settle_at_punch_friction`).
    pub settle_at_lower_friction: bool,
    /// Re-settle a saved rubble at this μ before the punch, whatever the punch μ (None: the
    /// rule of `settle_at_lower_friction`; see `experiment::settle_friction`).
    #[serde(default)]
    pub settle_friction: Option<f64>,
}

/// The far-field mask of `punch.active_radius_m`: block j is fixed when its centroid's
/// horizontal distance from the indenter axis (the y axis), r_j = √(x_j² + z_j²), exceeds
/// `radius`.
pub fn far_field_mask(w: &World, radius: f64) -> Vec<bool> {
    w.bodies
        .position
        .iter()
        .map(|c| (c.x * c.x + c.z * c.z).sqrt() > radius)
        .collect()
}

/// Gives a saved rubble the punch scenario's numerics when they differ from those it was
/// saved with (all but μ, which the punch sets, and the polygon count, which is fixed in the
/// saved boundaries), then lets it re-settle for `seconds` with the indenter held, so that its
/// contacts carry the new penalty before the punch. Returns whether anything changed.
pub fn adopt_numerics(w: &mut World, wanted: Numerics, seconds: f64) -> Result<bool, String> {
    let wanted = Numerics {
        friction: w.numerics.friction,
        polygon_sides: w.numerics.polygon_sides,
        ..wanted
    };
    if wanted == w.numerics {
        return Ok(false);
    }
    w.set_numerics(wanted)
        .map_err(|e| format!("the punch's [numerics]: {e}"))?;
    for _ in 0..(seconds / w.numerics.dt).round() as u64 {
        w.step()
            .map_err(|e| format!("re-settling with the punch's numerics: {e}"))?;
    }
    Ok(true)
}

/// Gives a saved rubble's boundaries the punch scenario's boundary friction and indenter
/// speed and acceleration: a saved state carries its boundaries from the run that saved it,
/// and without this a punch scenario's `sheet.friction` or `indenter.speed_m_s` would be
/// ignored. The geometry must stay the saved one (to `GEOMETRY_TOLERANCE_M`): a rubble formed
/// against other walls, another sheet or another indenter is not the scene the scenario
/// describes, so a difference is an error naming the boundary. Returns what changed (empty:
/// nothing), one line per change, for the log.
pub fn adopt_boundaries(w: &mut World, wanted: &[Boundary]) -> Result<Vec<String>, String> {
    let names = |bs: &[Boundary]| bs.iter().map(|b| b.name.clone()).collect::<Vec<_>>().join(", ");
    if w.boundaries.len() != wanted.len() {
        return Err(format!(
            "the scenario's boundaries ({}) are not those the rubble was saved with ({})",
            names(wanted),
            names(&w.boundaries)
        ));
    }
    let mut changes = Vec::new();
    for (saved, want) in w.boundaries.iter_mut().zip(wanted) {
        if saved.name != want.name || !saved.kind.same_geometry(&want.kind, GEOMETRY_TOLERANCE_M) {
            return Err(format!(
                "the scenario's boundary \"{}\" is not where (or what) the rubble's \"{}\" was when it was saved: a saved rubble keeps its pool, sheet and indenter geometry",
                want.name, saved.name
            ));
        }
        if saved.friction != want.friction {
            changes.push(format!(
                "{}: friction {} → {}",
                saved.name, saved.friction, want.friction
            ));
            saved.friction = want.friction;
        }
        if let (BoundaryKind::Indenter { motion: m, .. }, BoundaryKind::Indenter { motion: n, .. }) =
            (&mut saved.kind, &want.kind)
        {
            if m.speed != n.speed {
                changes.push(format!("indenter: speed {} → {} m/s", m.speed, n.speed));
                m.speed = n.speed;
            }
            if m.acceleration != n.acceleration {
                changes.push(format!(
                    "indenter: acceleration {} → {} m/s²",
                    m.acceleration, n.acceleration
                ));
                m.acceleration = n.acceleration;
            }
        }
    }
    Ok(changes)
}

/// How far (m) a scenario's boundary may lie from the saved rubble's and still be the same
/// (rounding of the same numbers through other code; 1 µm is far below any contact depth).
pub const GEOMETRY_TOLERANCE_M: f64 = 1e-6;

/// Run control shared by the phases.
#[derive(Clone)]
pub struct Control {
    /// Set by the Ctrl-C handler: the phase checkpoints and stops.
    pub interrupt: Arc<AtomicBool>,
    /// Wall time between checkpoints.
    pub checkpoint_every: Duration,
    /// A bar on a terminal, else progress lines (`progress::Progress`).
    pub progress: bool,
    /// Off a terminal, a progress line at least this often.
    pub progress_every: Duration,
}

impl Default for Control {
    fn default() -> Self {
        Control {
            interrupt: Arc::new(AtomicBool::new(false)),
            checkpoint_every: Duration::from_secs(300),
            progress: false,
            progress_every: Duration::from_secs(60),
        }
    }
}

/// Why a phase stopped before its end.
#[derive(Debug, thiserror::Error)]
pub enum PhaseError {
    #[error("{0}")]
    Io(String),
    #[error("{source} Records so far are in {}; {}", .dir.display(), last_checkpoint(.dir))]
    Unstable { source: Instability, dir: PathBuf },
    #[error("interrupted at t = {time:.3} s; the records so far are kept in {}. This model cannot be resumed: run the same command again to start over.", .dir.display())]
    Stopped { time: f64, dir: PathBuf },
    /// `checkpoint`: the state file; `dir`: the run folder that `keelsim resume` continues.
    #[error("interrupted at t = {time:.3} s; the state is saved in {}. Resume with: keelsim resume {}", .checkpoint.display(), .dir.display())]
    Interrupted {
        time: f64,
        checkpoint: PathBuf,
        dir: PathBuf,
    },
}

/// Where an unstable run's last checkpoint is, naming only a file that exists.
fn last_checkpoint(dir: &Path) -> String {
    let path = dir.join("checkpoint.json");
    if checkpoint::exists(&path) {
        format!(
            "its last checkpoint, from before the instability, is {}.",
            checkpoint::existing(&path).display()
        )
    } else {
        "no checkpoint was written before it.".into()
    }
}

fn io(e: impl std::fmt::Display) -> PhaseError {
    PhaseError::Io(e.to_string())
}

/// Where a phase was when it was checkpointed, and the length of its CSV at that moment
/// (rows written after the checkpoint are dropped on resume).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct PhaseProgress {
    pub phase: String,
    pub started_at: f64,
    pub csv_bytes: u64,
    /// Punch only: force sums of the open record interval and the next thresholds.
    pub punch: Option<PunchAccumulator>,
    /// Generation only: the scenario's numerics, restored after generation-only numerics.
    #[serde(default)]
    pub punch_numerics: Option<Numerics>,
    /// Steps and wall time of the phase up to this checkpoint (so a resumed phase reports its
    /// totals; a leg cut off after its last checkpoint is not counted).
    #[serde(default)]
    pub steps_before: u64,
    #[serde(default)]
    pub wall_before_s: f64,
}

/// Root-mean-square block speed √(2 E_k / M) (m/s).
pub fn rms_speed(w: &World) -> f64 {
    let m: f64 = w.bodies.mass.iter().sum();
    if m > 0.0 {
        (2.0 * w.kinetic_energy() / m).sqrt()
    } else {
        0.0
    }
}

fn open_csv(path: &Path, header: &str, keep_bytes: Option<u64>) -> Result<std::fs::File, PhaseError> {
    match keep_bytes {
        Some(n) => {
            let f = OpenOptions::new()
                .read(true)
                .write(true)
                .open(path)
                .map_err(|e| io(format!("{}: {e}", path.display())))?;
            f.set_len(n).map_err(io)?;
            let mut f = OpenOptions::new().append(true).open(path).map_err(io)?;
            f.flush().map_err(io)?;
            Ok(f)
        }
        None => {
            let mut f = std::fs::File::create(path).map_err(|e| io(format!("{}: {e}", path.display())))?;
            writeln!(f, "{header}").map_err(io)?;
            Ok(f)
        }
    }
}

/// The periodic checkpoint of a phase, and the stop on Ctrl-C: flushes the CSV, saves the
/// state with the CSV's length, and returns `Interrupted` if the interrupt flag is set.
/// `progress` is only called when a checkpoint is written (it may clone phase data).
#[allow(clippy::too_many_arguments)]
fn checkpoint_or_stop(
    w: &World,
    dir: &Path,
    csv: &mut std::fs::File,
    csv_path: &Path,
    progress: impl FnOnce() -> PhaseProgress,
    ctl: &Control,
    last: &mut Instant,
    pb: &Progress,
) -> Result<(), PhaseError> {
    let stop = ctl.interrupt.load(Ordering::Relaxed);
    if !stop && last.elapsed() < ctl.checkpoint_every {
        return Ok(());
    }
    csv.flush().map_err(io)?;
    let mut progress = progress();
    progress.csv_bytes = std::fs::metadata(csv_path).map_err(io)?.len();
    let saved = checkpoint(w, dir, &progress)?;
    *last = Instant::now();
    if stop {
        pb.abandon();
        return Err(PhaseError::Interrupted {
            time: w.time,
            checkpoint: saved,
            dir: dir.to_path_buf(),
        });
    }
    Ok(())
}

/// Saves the phase's state as `dir/checkpoint.json` (or `.gz`) and returns the file written.
fn checkpoint(w: &World, dir: &Path, progress: &PhaseProgress) -> Result<PathBuf, PhaseError> {
    let value = serde_json::to_value(progress).map_err(io)?;
    SavedState::capture(w, "checkpoint", value)
        .save(&dir.join("checkpoint.json"))
        .map_err(PhaseError::Io)
}

/// The progress of phase `what` of run folder `dir` over `len` units named `unit`.
fn bar(ctl: &Control, len: u64, unit: &str, what: &str, dir: &Path) -> Progress {
    Progress::new(
        ctl.progress,
        ctl.progress_every,
        len,
        unit,
        &format!("{what} ({})", dir.display()),
    )
}

/// One row of `generation.csv` (time, rms speed, kinetic energy, sheet and indenter forces);
/// returns the rms speed.
fn generation_row(
    csv: &mut std::fs::File,
    w: &World,
    sheet: Option<usize>,
    indenter: Option<usize>,
) -> Result<f64, PhaseError> {
    let v = rms_speed(w);
    let fy = |k: Option<usize>| k.map_or(0.0, |k| w.boundary_force[k].y);
    writeln!(
        csv,
        "{},{},{},{},{}",
        w.time,
        v,
        w.kinetic_energy(),
        fy(sheet),
        fy(indenter)
    )
    .map_err(io)?;
    Ok(v)
}

/// Outcome of a generation.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct GenerationOutcome {
    pub simulated_time: f64,
    pub steps: u64,
    pub wall_time_s: f64,
    pub settled: bool,
    pub final_rms_speed: f64,
}

/// Lets the blocks float up under the sheet (with water drag) until the rubble has settled:
/// rms speed below `settle_speed` after `min_duration`, or `max_duration` reached (then
/// `settled` is false). Writes `generation.csv` every 0.05 s of simulated time, checkpoints
/// to `checkpoint.json`, and at the end saves the rubble as `rubble.json` (drag off) and
/// `rubble.vtk`.
pub fn generate(
    w: &mut World,
    g: &GenerationSettings,
    dir: &Path,
    ctl: &Control,
    resume: Option<&PhaseProgress>,
) -> Result<GenerationOutcome, PhaseError> {
    std::fs::create_dir_all(dir).map_err(io)?;
    let wall = Instant::now();
    let started_at = resume.map_or(w.time, |p| p.started_at);
    let (steps_before, wall_before) = resume.map_or((0, 0.0), |p| (p.steps_before, p.wall_before_s));
    let step0 = w.step_count;
    let punch_numerics = match resume.and_then(|p| p.punch_numerics) {
        Some(n) => n,
        None => w.numerics,
    };
    if resume.is_none() && (g.penalty.is_some() || g.dt.is_some()) {
        let n = Numerics {
            penalty: g.penalty.unwrap_or(w.numerics.penalty),
            dt: g.dt.unwrap_or(w.numerics.dt),
            ..w.numerics
        };
        w.set_numerics(n)
            .map_err(|e| PhaseError::Io(format!("generation numerics (rubble.penalty_n_m2 / rubble.dt_s): {e}")))?;
    }
    if g.drag_coefficient > 0.0 {
        w.drag = Some(WaterDrag {
            coefficient: g.drag_coefficient,
            water_density: w.physics.water_density,
        });
    }
    let csv_path = dir.join("generation.csv");
    let mut csv = open_csv(
        &csv_path,
        "time_s,rms_speed_m_s,kinetic_energy_j,sheet_force_n,indenter_force_n",
        resume.map(|p| p.csv_bytes),
    )?;
    let sheet = w
        .boundaries
        .iter()
        .position(|b| matches!(b.kind, BoundaryKind::Sheet { .. }));
    let indenter = w
        .boundaries
        .iter()
        .position(|b| matches!(b.kind, BoundaryKind::Indenter { .. }));
    let every = ((0.05 / w.numerics.dt).round() as u64).max(1);
    // Generation ends when the rubble has settled; the bar runs to the latest end
    // (max_duration), so its ETA is an upper bound.
    let pb = bar(
        ctl,
        (g.max_duration * 10.0).round() as u64,
        "ds (at most)",
        "generation",
        dir,
    );
    let mut last_ckpt = Instant::now();
    let mut settled = false;
    loop {
        if w.step_count.is_multiple_of(every) {
            // Checkpoint first, so that a resumed run rewrites this check's row itself.
            let progress = || PhaseProgress {
                phase: "generation".into(),
                started_at,
                csv_bytes: 0,
                punch: None,
                punch_numerics: Some(punch_numerics),
                steps_before: steps_before + w.step_count - step0,
                wall_before_s: wall_before + wall.elapsed().as_secs_f64(),
            };
            checkpoint_or_stop(w, dir, &mut csv, &csv_path, progress, ctl, &mut last_ckpt, &pb)?;
            let v = generation_row(&mut csv, w, sheet, indenter)?;
            let elapsed = w.time - started_at;
            pb.set_message(format!("rms speed {:.4} m/s (settled below {} m/s)", v, g.settle_speed));
            pb.set_position((elapsed * 10.0) as u64);
            if elapsed >= g.min_duration && v < g.settle_speed {
                settled = true;
                break;
            }
            if elapsed >= g.max_duration {
                break;
            }
        }
        if let Err(e) = w.step() {
            csv.flush().map_err(io)?;
            pb.abandon();
            return Err(PhaseError::Unstable {
                source: e,
                dir: dir.to_path_buf(),
            });
        }
    }
    pb.finish();
    if w.numerics != punch_numerics {
        // Back to the scenario's numerics, and let the contacts take its penalty (drag on).
        w.set_numerics(punch_numerics)
            .map_err(|e| PhaseError::Io(e.to_string()))?;
        let steps = (g.resettle / w.numerics.dt).round() as u64;
        let every = ((0.05 / w.numerics.dt).round() as u64).max(1);
        for k in 0..steps {
            if let Err(e) = w.step() {
                csv.flush().map_err(io)?;
                return Err(PhaseError::Unstable {
                    source: e,
                    dir: dir.to_path_buf(),
                });
            }
            if (k + 1) % every == 0 {
                generation_row(&mut csv, w, sheet, indenter)?;
            }
        }
    }
    csv.flush().map_err(io)?;
    w.drag = None;
    let outcome = GenerationOutcome {
        simulated_time: w.time - started_at,
        steps: steps_before + w.step_count - step0,
        wall_time_s: wall_before + wall.elapsed().as_secs_f64(),
        settled,
        final_rms_speed: rms_speed(w),
    };
    let value = serde_json::to_value(&outcome).map_err(io)?;
    SavedState::capture(w, "rubble", value)
        .save(&dir.join("rubble.json"))
        .map_err(PhaseError::Io)?;
    write_vtk_mesh(&dir.join("rubble.vtk"), w).map_err(io)?;
    checkpoint::remove(&dir.join("checkpoint.json"));
    Ok(outcome)
}

/// Running sums of the open force-record interval and the next δ thresholds.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct PunchAccumulator {
    pub sum_indenter: f64,
    pub sum_sheet: f64,
    pub sum_walls: f64,
    pub samples: u64,
    pub next_record: usize,
    pub next_snapshot: usize,
    pub next_field: usize,
    /// Face–element clippings done by the native contact kernel so far (its work, counted
    /// the same on any machine; 0 for the rapier model).
    #[serde(default)]
    pub element_pair_tests: u64,
    pub snapshots: Vec<(String, f64)>,
}

/// Block poses at some δ during the punch (for displacement fields).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct PoseSample {
    pub delta: f64,
    pub time: f64,
    /// World vertices of every block, flattened per block.
    pub vertices: Vec<Vec<[f64; 3]>>,
}

/// Outcome of a punch.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct PunchOutcome {
    pub start_time: f64,
    pub steps: u64,
    pub wall_time_s: f64,
    pub friction: f64,
    /// The native numerics of the punch (absent in records written before it was kept).
    #[serde(default)]
    pub numerics: Option<Numerics>,
    /// `punch.active_radius_m` and the number of blocks it held fixed.
    #[serde(default)]
    pub active_radius_m: Option<f64>,
    #[serde(default)]
    pub fixed_blocks: usize,
    /// Face–element clippings of the native contact kernel over the punch: the work of the
    /// punch independent of the machine and its load (0 for rapier and for records written
    /// before it was counted).
    #[serde(default)]
    pub element_pair_tests: u64,
}

/// World vertices of every block.
pub fn block_vertices(w: &World) -> Vec<Vec<[f64; 3]>> {
    (0..w.bodies.len())
        .map(|j| w.block_vertices(j).iter().map(|p| [p.x, p.y, p.z]).collect())
        .collect()
}

/// What the punch needs of a model of the scene: the native engine (`World`), or the rapier
/// cross-check (`crosscheck::RapierScene`), which keeps a `World` as its description of the
/// scene (boundaries, indenter motion, block poses) and moves the blocks itself.
pub trait PunchEngine {
    /// The scene as a native world: time, step count, boundaries, block poses.
    fn scene(&self) -> &World;
    fn scene_mut(&mut self) -> &mut World;
    /// One time step.
    fn advance(&mut self) -> Result<(), Instability>;
    /// Force of the blocks on boundary k over the last step (N).
    fn boundary_force(&self, k: usize) -> Vector3<f64>;
    /// Block–block friction μ of the punch.
    fn set_friction(&mut self, mu: f64);
    fn friction(&self) -> f64;
    /// Whether `checkpoint` can save a state that `keelsim resume` continues.
    fn resumable(&self) -> bool;
    /// Holds the blocks with `mask[j]` fixed for the rest of the run (see
    /// `World::fix_blocks`).
    fn fix_blocks(&mut self, mask: Vec<bool>) -> Result<(), String>;
}

impl PunchEngine for World {
    fn scene(&self) -> &World {
        self
    }
    fn scene_mut(&mut self) -> &mut World {
        self
    }
    fn advance(&mut self) -> Result<(), Instability> {
        self.step()
    }
    fn boundary_force(&self, k: usize) -> Vector3<f64> {
        self.boundary_force[k]
    }
    fn set_friction(&mut self, mu: f64) {
        self.numerics.friction = mu;
    }
    fn friction(&self) -> f64 {
        self.numerics.friction
    }
    fn resumable(&self) -> bool {
        true
    }
    fn fix_blocks(&mut self, mask: Vec<bool>) -> Result<(), String> {
        World::fix_blocks(self, mask)
    }
}

/// Pushes the indenter from its current position by `delta_max` with the scenario's speed
/// and acceleration, starting now. Writes `force.csv` (one row per `record_interval` of δ:
/// the mean forces over that interval), `poses_delta_XXXmm.json` at the field δ, VTK
/// snapshots, and checkpoints (if the engine can).
pub fn punch<E: PunchEngine>(
    e: &mut E,
    p: &PunchSettings,
    dir: &Path,
    ctl: &Control,
    resume: Option<&PhaseProgress>,
) -> Result<PunchOutcome, PhaseError> {
    std::fs::create_dir_all(dir).map_err(io)?;
    let wall = Instant::now();
    let w = e.scene();
    let k = w
        .boundaries
        .iter()
        .position(|b| matches!(b.kind, BoundaryKind::Indenter { .. }))
        .ok_or_else(|| PhaseError::Io("the scenario has no [indenter] to punch with".into()))?;
    let sheet = w
        .boundaries
        .iter()
        .position(|b| matches!(b.kind, BoundaryKind::Sheet { .. }));
    let walls: Vec<usize> = w
        .boundaries
        .iter()
        .enumerate()
        .filter(|(_, b)| matches!(b.kind, BoundaryKind::HalfSpace { .. }))
        .map(|(i, _)| i)
        .collect();
    let start_time = resume.map_or(w.time, |r| r.started_at);
    let (steps_before, wall_before) = resume.map_or((0, 0.0), |p| (p.steps_before, p.wall_before_s));
    if resume.is_none() {
        if let Some(mu) = p.friction {
            e.set_friction(mu);
        }
        let w = e.scene_mut();
        w.drag = None;
        if let BoundaryKind::Indenter { motion, .. } = &mut w.boundaries[k].kind {
            motion.start_time = start_time;
            motion.max_displacement = p.delta_max;
        }
        if let Some(r) = p.active_radius {
            let mask = far_field_mask(e.scene(), r);
            e.fix_blocks(mask).map_err(PhaseError::Io)?;
        }
    }
    let delta_of = |w: &World| match &w.boundaries[k].kind {
        BoundaryKind::Indenter { motion, .. } => motion.displacement_and_speed(w.time).0,
        _ => unreachable!(),
    };
    let csv_path = dir.join("force.csv");
    let mut csv = open_csv(
        &csv_path,
        "delta_m,time_s,indenter_force_n,sheet_force_n,wall_force_n,samples",
        resume.map(|r| r.csv_bytes),
    )?;
    let mut acc = resume.and_then(|r| r.punch.clone()).unwrap_or_default();
    let n_records = (p.delta_max / p.record_interval).round() as usize;
    let pb = bar(ctl, (p.delta_max * 1000.0).round() as u64, "mm", "punch", dir);
    let mut last_ckpt = Instant::now();
    let step0 = e.scene().step_count;
    if resume.is_none() {
        write_vtk_mesh(&dir.join("punch_000mm.vtk"), e.scene()).map_err(io)?;
        acc.snapshots.push(("punch_000mm.vtk".into(), 0.0));
        acc.next_snapshot = 1;
    }
    while acc.next_record < n_records {
        if let Err(err) = e.advance() {
            csv.flush().map_err(io)?;
            pb.abandon();
            return Err(PhaseError::Unstable {
                source: err,
                dir: dir.to_path_buf(),
            });
        }
        let f_indenter = e.boundary_force(k);
        acc.sum_indenter += f_indenter.y;
        acc.sum_sheet += sheet.map_or(0.0, |s| e.boundary_force(s).y);
        acc.sum_walls += walls.iter().map(|&i| e.boundary_force(i).norm()).sum::<f64>();
        acc.samples += 1;
        acc.element_pair_tests += e.scene().stats.tested_element_pairs;
        let w = e.scene();
        let delta = delta_of(w);
        let threshold = (acc.next_record + 1) as f64 * p.record_interval;
        if delta >= threshold - 1e-12 {
            let n = acc.samples as f64;
            writeln!(
                csv,
                "{},{},{},{},{},{}",
                threshold,
                w.time,
                acc.sum_indenter / n,
                acc.sum_sheet / n,
                acc.sum_walls / n,
                acc.samples
            )
            .map_err(io)?;
            acc.sum_indenter = 0.0;
            acc.sum_sheet = 0.0;
            acc.sum_walls = 0.0;
            acc.samples = 0;
            acc.next_record += 1;
            pb.set_position((threshold * 1000.0).round() as u64);
            pb.set_message(format!("F = {:.1} kN", f_indenter.y / 1e3));
        }
        if p.snapshot_interval > 0.0 && delta >= acc.next_snapshot as f64 * p.snapshot_interval - 1e-12 {
            let name = format!(
                "punch_{:03}mm.vtk",
                (acc.next_snapshot as f64 * p.snapshot_interval * 1000.0).round() as u64
            );
            write_vtk_mesh(&dir.join(&name), w).map_err(io)?;
            acc.snapshots.push((name, delta));
            acc.next_snapshot += 1;
        }
        while acc.next_field < p.field_deltas.len() && delta >= p.field_deltas[acc.next_field] - 1e-12 {
            let sample = PoseSample {
                delta: p.field_deltas[acc.next_field],
                time: w.time,
                vertices: block_vertices(w),
            };
            let path = dir.join(format!(
                "poses_delta_{:03}mm.json",
                (sample.delta * 1000.0).round() as u64
            ));
            checkpoint::write_file_whole(&path, serde_json::to_string(&sample).map_err(io)?).map_err(io)?;
            acc.next_field += 1;
        }
        let progress = || PhaseProgress {
            phase: "punch".into(),
            started_at: start_time,
            csv_bytes: 0,
            punch: Some(acc.clone()),
            punch_numerics: None,
            steps_before: steps_before + w.step_count - step0,
            wall_before_s: wall_before + wall.elapsed().as_secs_f64(),
        };
        if e.resumable() {
            checkpoint_or_stop(w, dir, &mut csv, &csv_path, progress, ctl, &mut last_ckpt, &pb)?;
        } else if ctl.interrupt.load(Ordering::Relaxed) {
            csv.flush().map_err(io)?;
            pb.abandon();
            return Err(PhaseError::Stopped {
                time: w.time,
                dir: dir.to_path_buf(),
            });
        }
    }
    pb.finish();
    csv.flush().map_err(io)?;
    let w = e.scene();
    let series: Vec<String> = acc
        .snapshots
        .iter()
        .map(|(n, d)| format!("    {{ \"name\": \"{n}\", \"time\": {d} }}"))
        .collect();
    std::fs::write(
        dir.join("punch.vtk.series"),
        format!(
            "{{\n  \"file-series-version\": \"1.0\",\n  \"files\": [\n{}\n  ]\n}}\n",
            series.join(",\n")
        ),
    )
    .map_err(io)?;
    checkpoint::remove(&dir.join("checkpoint.json"));
    Ok(PunchOutcome {
        start_time,
        steps: steps_before + w.step_count - step0,
        wall_time_s: wall_before + wall.elapsed().as_secs_f64(),
        friction: e.friction(),
        numerics: Some(w.numerics),
        active_radius_m: p.active_radius,
        fixed_blocks: w.fixed_mask().iter().filter(|&&f| f).count(),
        element_pair_tests: acc.element_pair_tests,
    })
}
