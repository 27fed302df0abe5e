//! What the phases of an experiment (generation, re-settle, punch) share: the run control
//! (interrupt flag, checkpoint interval, progress), why a phase stops, the checkpoint of a
//! phase with the length of its CSV record, the CSV files that a resumed phase truncates to
//! that length, and the adoption of a scenario's numerics and boundaries by a saved rubble.
//! Each phase can be checkpointed, interrupted (a signal) and resumed, and continues bitwise
//! as an uninterrupted run would.

use super::record::PunchAccumulator;
use super::run_folder::RunFolder;
use crate::checkpoint::{self, SavedState};
use crate::dynamics::Numerics;
use crate::progress::Progress;
use crate::scene::{Boundary, BoundaryKind};
use crate::world::{Instability, World};
use serde::{Deserialize, Serialize};
use std::fs::OpenOptions;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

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

/// Gives a saved rubble's boundaries the punch scenario's boundary friction, indenter speed
/// and acceleration, and indenter rig: a saved state carries its boundaries from the run that saved it,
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
        if let (BoundaryKind::Indenter { motion: m, rig: r, .. }, BoundaryKind::Indenter { motion: n, rig: q, .. }) =
            (&mut saved.kind, &want.kind)
        {
            if r != q {
                let describe = |r: &Option<crate::scene::Rig>| {
                    r.map_or("rigid".to_string(), |r| {
                        format!(
                            "rig k = {} N/m, m = {} kg, c = {} N s/m",
                            r.stiffness, r.mass, r.damping
                        )
                    })
                };
                changes.push(format!("indenter: {} → {}", describe(r), describe(q)));
                *r = *q;
            }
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

impl PhaseError {
    /// The error of a phase run in a sub-folder of run folder `dir` (a re-settle, a
    /// compaction step): an interruption is resumed from `dir`, so it names that.
    pub fn resumed_from(self, dir: &Path) -> PhaseError {
        match self {
            PhaseError::Interrupted { time, checkpoint, .. } => PhaseError::Interrupted {
                time,
                checkpoint,
                dir: dir.to_path_buf(),
            },
            e => e,
        }
    }
}

/// Where an unstable run's last checkpoint is, naming only a file that exists.
fn last_checkpoint(dir: &Path) -> String {
    let path = RunFolder::new(dir).checkpoint();
    if checkpoint::exists(&path) {
        format!(
            "its last checkpoint, from before the instability, is {}.",
            checkpoint::existing(&path).display()
        )
    } else {
        "no checkpoint was written before it.".into()
    }
}

pub(super) fn io(e: impl std::fmt::Display) -> PhaseError {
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
    /// Punch of a bonded rubble only: the length of its `bonds.csv` at the checkpoint.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bonds_csv_bytes: Option<u64>,
}

pub(super) fn open_csv(path: &Path, header: &str, keep_bytes: Option<u64>) -> Result<std::fs::File, PhaseError> {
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
pub(super) fn checkpoint_or_stop(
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
pub(super) fn checkpoint(w: &World, dir: &Path, progress: &PhaseProgress) -> Result<PathBuf, PhaseError> {
    let value = serde_json::to_value(progress).map_err(io)?;
    SavedState::capture(w, "checkpoint", value)
        .save(&RunFolder::new(dir).checkpoint())
        .map_err(PhaseError::Io)
}

/// The progress of phase `what` of run folder `dir` over `len` units named `unit`.
pub(super) fn bar(ctl: &Control, len: u64, unit: &str, what: &str, dir: &Path) -> Progress {
    Progress::new(
        ctl.progress,
        ctl.progress_every,
        len,
        unit,
        &format!("{what} ({})", dir.display()),
    )
}
