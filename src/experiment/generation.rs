//! Rubble generation (method §3): the released blocks float up under the level ice with
//! water drag until the rubble has settled (or the longest generation has passed), optionally
//! with generation-only numerics that are replaced by the scenario's before the rubble is
//! saved. The same phase re-settles a saved rubble at a lower μ before a punch.

use super::phase::{bar, checkpoint_or_stop, io, open_csv, Control, PhaseError, PhaseProgress};
use super::record::GenerationOutcome;
use super::run_folder::RunFolder;
use crate::checkpoint::{self, SavedState};
use crate::dynamics::params::ContactRefresh;
use crate::dynamics::Numerics;
use crate::output::write_vtk_mesh;
use crate::scene::drag::WaterDrag;
use crate::scene::BoundaryKind;
use crate::settings::GenerationSettings;
use crate::world::World;
use std::io::Write;
use std::path::Path;
use std::time::Instant;

/// Root-mean-square block speed √(2 E_k / M) (m/s).
pub fn rms_speed(w: &World) -> f64 {
    let m: f64 = w.bodies.mass.iter().sum();
    if m > 0.0 {
        (2.0 * w.kinetic_energy() / m).sqrt()
    } else {
        0.0
    }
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
    if resume.is_none() && (g.penalty.is_some() || g.dt.is_some() || g.contact_refresh.is_some()) {
        let n = Numerics {
            penalty: g.penalty.unwrap_or(w.numerics.penalty),
            dt: g.dt.unwrap_or(w.numerics.dt),
            contact_refresh: ContactRefresh {
                tolerance: g.contact_refresh.unwrap_or(w.numerics.contact_refresh.tolerance),
                ..w.numerics.contact_refresh
            },
            ..w.numerics
        };
        w.set_numerics(n).map_err(|e| {
            PhaseError::Io(format!(
                "generation numerics (rubble.penalty_n_m2 / rubble.dt_s / rubble.contact_refresh_m): {e}"
            ))
        })?;
    }
    if g.drag_coefficient > 0.0 {
        w.drag = Some(WaterDrag {
            coefficient: g.drag_coefficient,
            water_density: w.physics.water_density,
        });
    }
    let csv_path = RunFolder::new(dir).generation_csv();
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
                bonds_csv_bytes: None,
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
    // The scenario's numerics but the generation's contact refresh: the re-settle is part
    // of the forming.
    let settle_numerics = Numerics {
        contact_refresh: w.numerics.contact_refresh,
        ..punch_numerics
    };
    if w.numerics != settle_numerics {
        // Let the contacts take the scenario's penalty and time step (drag on).
        w.set_numerics(settle_numerics)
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
    if w.numerics != punch_numerics {
        // The refresh changes how contacts are evaluated, not their penalty: nothing to
        // re-settle.
        w.set_numerics(punch_numerics)
            .map_err(|e| PhaseError::Io(e.to_string()))?;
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
        .save(&RunFolder::new(dir).rubble())
        .map_err(PhaseError::Io)?;
    write_vtk_mesh(&dir.join("rubble.vtk"), w, None, None).map_err(io)?;
    checkpoint::remove(&RunFolder::new(dir).checkpoint());
    Ok(outcome)
}
