//! The punch (method §3.2): the indenter is pushed down through the rubble by `delta_max`
//! and F(δ) is recorded, averaged over each record interval, with VTK snapshots and block
//! poses at the field δ; the same loop drives the native engine and the rapier model
//! (`PunchEngine`).

use super::phase::{bar, checkpoint_or_stop, io, open_csv, Control, PhaseError, PhaseProgress};
use super::record::{PunchAccumulator, PunchOutcome, StageSeconds};
use super::run_folder::RunFolder;
use crate::analysis;
use crate::checkpoint;
use crate::contact::bond_set::{BondCounts, Freezing};
use crate::output::{centroids, vtk_series_text, write_vtk_bonds, write_vtk_boundaries, write_vtk_mesh};
use crate::scene::BoundaryKind;
use crate::settings::PunchSettings;
use crate::world::{Instability, World};
use nalgebra::Vector3;
use serde::{Deserialize, Serialize};
use std::io::Write;
use std::path::Path;
use std::sync::atomic::Ordering;
use std::time::Instant;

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

/// The bonds' snapshot beside the blocks' snapshot `name` (`punch_100mm.vtk` →
/// `punch_100mm_bonds.vtk`), written when the rubble is bonded.
fn bonds_of(name: &str) -> String {
    format!("{}_bonds.vtk", name.trim_end_matches(".vtk"))
}

/// The boundaries' snapshot beside the blocks' snapshot `name` (`punch_100mm.vtk` →
/// `punch_100mm_boundaries.vtk`).
fn boundaries_of(name: &str) -> String {
    format!("{}_boundaries.vtk", name.trim_end_matches(".vtk"))
}

/// Block poses at some δ during the punch (for displacement fields).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct PoseSample {
    pub delta: f64,
    pub time: f64,
    /// World vertices of every block, flattened per block.
    pub vertices: Vec<Vec<[f64; 3]>>,
}

/// World vertices of every block.
pub fn block_vertices(w: &World) -> Vec<Vec<[f64; 3]>> {
    (0..w.bodies.len())
        .map(|j| w.block_vertices(j).iter().map(|p| [p.x, p.y, p.z]).collect())
        .collect()
}

/// The keel-bottom points of the rubble as it stands (method §4, columns of
/// [`analysis::BOTTOM_CELL`]): each one's index among the flattened block vertices and its
/// position.
fn keel_bottom_of(w: &World) -> Vec<(usize, [f64; 3])> {
    let p0: Vec<[f64; 3]> = block_vertices(w).into_iter().flatten().collect();
    analysis::keel_bottom_points(&p0, analysis::BOTTOM_CELL)
        .into_iter()
        .map(|i| (i, p0[i]))
        .collect()
}

/// The keel-bottom profile v_b(r) of `points` (from [`keel_bottom_of`]) in the blocks' poses
/// now, binned as the field δ's profiles are ([`analysis::BOTTOM_DR`]).
fn bottom_profile_now(w: &World, points: &[(usize, [f64; 3])]) -> analysis::BottomProfile {
    let p: Vec<[f64; 3]> = block_vertices(w).into_iter().flatten().collect();
    let p0: Vec<[f64; 3]> = points.iter().map(|(_, x)| *x).collect();
    let now: Vec<[f64; 3]> = points.iter().map(|(i, _)| p[*i]).collect();
    let all: Vec<usize> = (0..points.len()).collect();
    let r_max = p0.iter().map(|x| x[0].hypot(x[2])).fold(0.0, f64::max) + analysis::BOTTOM_DR;
    analysis::bottom_profile(&p0, &now, &all, analysis::BOTTOM_DR, r_max)
}

/// Header of `bottom_fine.csv`: a [`analysis::BottomProfile`] row per non-empty bin, by δ.
pub const BOTTOM_FINE_HEADER: &str = "delta_m,r_m,v_b_m,y_bottom_m,points";

/// `bottom_fine.csv`'s text for the profiles taken at each δ: each profile's own CSV rows
/// ([`analysis::BottomProfile::to_csv`]) behind its δ.
fn fine_bottom_csv(profiles: &[(f64, analysis::BottomProfile)]) -> String {
    let mut csv = format!("{BOTTOM_FINE_HEADER}\n");
    for (delta, prof) in profiles {
        for row in prof.to_csv().lines().skip(1) {
            csv.push_str(&format!("{delta},{row}\n"));
        }
    }
    csv
}

/// The profiles of a `bottom_fine.csv` text, by δ (m); None if a row is not in its form.
pub fn read_fine_bottom(text: &str) -> Option<Vec<(f64, analysis::BottomProfile)>> {
    let mut rows: Vec<(f64, String)> = Vec::new();
    for line in text.lines().skip(1) {
        let (delta, row) = line.split_once(',')?;
        let delta: f64 = delta.parse().ok()?;
        if rows.last().is_none_or(|(d, _)| *d != delta) {
            rows.push((delta, String::from("header\n")));
        }
        let csv = &mut rows.last_mut()?.1;
        csv.push_str(row);
        csv.push('\n');
    }
    rows.into_iter()
        .map(|(delta, csv)| Some((delta, analysis::BottomProfile::from_csv(&csv)?)))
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
    /// Freezes the contacts into bonds (see `World::freeze_bonds`).
    fn freeze_bonds(&mut self, rule: &Freezing) -> Result<BondCounts, String>;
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
    fn freeze_bonds(&mut self, rule: &Freezing) -> Result<BondCounts, String> {
        World::freeze_bonds(self, rule).map_err(|e| format!("freezing the bonds at the punch's start: {e}"))
    }
}

/// The net buoyancy (N, upward) of the plug: the blocks that have moved down by more than
/// half of δ since the punch started (`reference` their centroids then), the load that
/// rubble pushed down as one body carries whatever holds it.
pub fn plug_buoyancy(w: &World, reference: &[[f64; 3]], delta: f64) -> f64 {
    (0..w.bodies.len())
        .filter(|&j| {
            reference
                .get(j)
                .is_some_and(|r| r[1] - w.bodies.position[j].y > 0.5 * delta)
        })
        .map(|j| w.buoyancy(j).y)
        .fold(0.0, |sum, b| sum + b)
}

/// How long a rigged indenter is held before its drive starts (s), to take the rig's
/// preload F_0 as the mean indenter force: an instant's force would start the indenter out
/// of balance by the contacts' chatter.
pub const RIG_PRELOAD_WINDOW_S: f64 = 0.1;

/// With a compliant rig, holds the indenter for [`RIG_PRELOAD_WINDOW_S`] and returns the mean
/// upward force on it (N), the rig's preload; `None` (and no step) without a rig.
fn hold_for_rig_preload<E: PunchEngine>(e: &mut E, k: usize, dir: &Path) -> Result<Option<f64>, PhaseError> {
    let w = e.scene_mut();
    let BoundaryKind::Indenter {
        motion, rig: Some(_), ..
    } = &mut w.boundaries[k].kind
    else {
        return Ok(None);
    };
    motion.start_time = f64::MAX;
    let steps = (RIG_PRELOAD_WINDOW_S / w.numerics.dt).ceil().max(1.0) as usize;
    let mut sum = 0.0;
    for _ in 0..steps {
        e.advance().map_err(|source| PhaseError::Unstable {
            source,
            dir: dir.to_path_buf(),
        })?;
        sum += e.boundary_force(k).y;
    }
    Ok(Some(sum / steps as f64))
}

/// The bonds' record header (`bonds.csv`).
const BONDS_HEADER: &str = "delta_m,time_s,intact,damaged,broken_tension,broken_shear,plug_buoyancy_n";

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
    let mut start_time = resume.map_or(w.time, |r| r.started_at);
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
        if let Some(rule) = &p.bonds {
            let counts = e.freeze_bonds(rule).map_err(PhaseError::Io)?;
            if !ctl.progress {
                eprintln!(
                    "keelsim: {} bonds frozen at the punch's start ({} to the sheet)",
                    counts.intact,
                    e.scene().bonds.as_ref().map_or(0, |s| s
                        .bonds
                        .iter()
                        .filter(|b| matches!(b.b, crate::contact::bond_set::BondEnd::Boundary(_)))
                        .count())
                );
            }
        }
        if let Some(r) = p.active_radius {
            let mask = far_field_mask(e.scene(), r);
            e.fix_blocks(mask).map_err(PhaseError::Io)?;
        }
        if let Some(preload) = hold_for_rig_preload(e, k, dir)? {
            start_time = e.scene().time;
            if let BoundaryKind::Indenter {
                motion, rig: Some(rig), ..
            } = &mut e.scene_mut().boundaries[k].kind
            {
                motion.start_time = start_time;
                rig.preload = Some(preload);
            }
        }
    }
    let delta_at = |w: &World, t: f64| match &w.boundaries[k].kind {
        BoundaryKind::Indenter { motion, .. } => motion.displacement_and_speed(t).0,
        _ => unreachable!(),
    };
    let delta_of = |w: &World| delta_at(w, w.time);
    // With a compliant rig, δ is the drive's and the indenter's own displacement and the
    // rig's force are recorded beside it.
    let rig_of = |w: &World| match &w.boundaries[k].kind {
        BoundaryKind::Indenter {
            motion, rig: Some(r), ..
        } => Some((r.delta, r.force(motion.displacement_and_speed(w.time)))),
        _ => None,
    };
    let rigged = rig_of(e.scene()).is_some();
    let csv_path = RunFolder::new(dir).force_csv();
    let mut csv = open_csv(
        &csv_path,
        if rigged {
            "delta_m,time_s,indenter_force_n,sheet_force_n,wall_force_n,samples,indenter_delta_m,rig_force_n"
        } else {
            "delta_m,time_s,indenter_force_n,sheet_force_n,wall_force_n,samples"
        },
        resume.map(|r| r.csv_bytes),
    )?;
    let bonds_path = RunFolder::new(dir).bonds_csv();
    let mut bonds_csv = match e.scene().bonds {
        Some(_) => Some(open_csv(
            &bonds_path,
            BONDS_HEADER,
            resume.and_then(|r| r.bonds_csv_bytes),
        )?),
        None => None,
    };
    let mut acc = resume
        .and_then(|r| r.punch.clone())
        .unwrap_or_else(|| PunchAccumulator {
            stage_wall_s: Some(StageSeconds::default()),
            ..Default::default()
        });
    // The stages' wall time: what the legs before this one recorded, plus what the world's
    // own running timings add from here (taken at each checkpoint and at the end).
    let (stages_before, timings_start) = (acc.stage_wall_s, e.scene().timings);
    let stages_now = |w: &World| {
        stages_before.map(|mut s| {
            s.add_between(&timings_start, &w.timings);
            s
        })
    };
    let n_records = (p.delta_max / p.record_interval).round() as usize;
    let pb = bar(ctl, (p.delta_max * 1000.0).round() as u64, "mm", "punch", dir);
    let mut last_ckpt = Instant::now();
    let step0 = e.scene().step_count;
    if resume.is_none() {
        let w = e.scene();
        acc.reference_centroids = centroids(w);
        write_vtk_mesh(
            &dir.join("punch_000mm.vtk"),
            w,
            Some(&acc.reference_centroids),
            Some(0.0),
        )
        .map_err(io)?;
        write_vtk_boundaries(&dir.join(boundaries_of("punch_000mm.vtk")), w).map_err(io)?;
        write_vtk_bonds(&dir.join(bonds_of("punch_000mm.vtk")), w, |t| delta_at(w, t)).map_err(io)?;
        acc.snapshots.push(("punch_000mm.vtk".into(), w.time));
        acc.next_snapshot = 1;
        if p.bottom_profile_until > 0.0 {
            acc.fine_bottom.points = keel_bottom_of(w);
        }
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
        acc.held_pair_steps += e.scene().stats.held_block_pairs;
        let w = e.scene();
        let rig = rig_of(w);
        acc.sum_rig += rig.map_or(0.0, |r| r.1);
        let delta = delta_of(w);
        let threshold = (acc.next_record + 1) as f64 * p.record_interval;
        if delta >= threshold - 1e-12 {
            let n = acc.samples as f64;
            write!(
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
            match rig {
                Some((own, _)) => writeln!(csv, ",{own},{}", acc.sum_rig / n),
                None => writeln!(csv),
            }
            .map_err(io)?;
            if let (Some(f), Some(set)) = (&mut bonds_csv, &w.bonds) {
                let c = set.counts();
                writeln!(
                    f,
                    "{},{},{},{},{},{},{}",
                    threshold,
                    w.time,
                    c.intact,
                    c.damaged,
                    c.broken_tension,
                    c.broken_shear,
                    plug_buoyancy(w, &acc.reference_centroids, rig.map_or(delta, |r| r.0))
                )
                .map_err(io)?;
            }
            acc.sum_indenter = 0.0;
            acc.sum_sheet = 0.0;
            acc.sum_walls = 0.0;
            acc.sum_rig = 0.0;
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
            let reference = Some(&acc.reference_centroids[..]).filter(|r| !r.is_empty());
            write_vtk_mesh(&dir.join(&name), w, reference, Some(delta)).map_err(io)?;
            write_vtk_boundaries(&dir.join(boundaries_of(&name)), w).map_err(io)?;
            write_vtk_bonds(&dir.join(bonds_of(&name)), w, |t| delta_at(w, t)).map_err(io)?;
            acc.snapshots.push((name, w.time));
            acc.next_snapshot += 1;
        }
        while acc.next_field < p.field_deltas.len() && delta >= p.field_deltas[acc.next_field] - 1e-12 {
            let sample = PoseSample {
                delta: p.field_deltas[acc.next_field],
                time: w.time,
                vertices: block_vertices(w),
            };
            let path = RunFolder::new(dir).poses(sample.delta);
            checkpoint::write_file_whole(&path, serde_json::to_string(&sample).map_err(io)?).map_err(io)?;
            acc.next_field += 1;
        }
        let fb = &mut acc.fine_bottom;
        while !fb.points.is_empty() {
            let next = (fb.profiles.len() + 1) as f64 * p.bottom_profile_interval;
            if next > p.bottom_profile_until + 1e-12 || delta < next - 1e-12 {
                break;
            }
            fb.profiles.push((next, bottom_profile_now(w, &fb.points)));
        }
        let progress = || PhaseProgress {
            phase: "punch".into(),
            started_at: start_time,
            csv_bytes: 0,
            punch: Some(PunchAccumulator {
                stage_wall_s: stages_now(w),
                ..acc.clone()
            }),
            punch_numerics: None,
            steps_before: steps_before + w.step_count - step0,
            wall_before_s: wall_before + wall.elapsed().as_secs_f64(),
            // The file is written unbuffered: its length is what it holds.
            bonds_csv_bytes: bonds_csv
                .as_ref()
                .and_then(|_| std::fs::metadata(&bonds_path).ok())
                .map(|m| m.len()),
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
    let boundaries: Vec<(String, f64)> = acc.snapshots.iter().map(|(n, t)| (boundaries_of(n), *t)).collect();
    let bonds: Vec<(String, f64)> = acc.snapshots.iter().map(|(n, t)| (bonds_of(n), *t)).collect();
    let mut series = vec![
        (RunFolder::new(dir).vtk_series(), &acc.snapshots),
        (dir.join("punch_boundaries.vtk.series"), &boundaries),
    ];
    if w.bonds.is_some() {
        series.push((dir.join("punch_bonds.vtk.series"), &bonds));
    }
    for (path, files) in series {
        std::fs::write(&path, vtk_series_text(files)).map_err(|e| io(format!("{}: {e}", path.display())))?;
    }
    if !acc.fine_bottom.points.is_empty() {
        let path = RunFolder::new(dir).bottom_fine_csv();
        std::fs::write(&path, fine_bottom_csv(&acc.fine_bottom.profiles))
            .map_err(|e| io(format!("{}: {e}", path.display())))?;
    }
    checkpoint::remove(&RunFolder::new(dir).checkpoint());
    Ok(PunchOutcome {
        start_time,
        steps: steps_before + w.step_count - step0,
        wall_time_s: wall_before + wall.elapsed().as_secs_f64(),
        friction: e.friction(),
        numerics: Some(w.numerics),
        active_radius_m: p.active_radius,
        fixed_blocks: w.fixed_blocks(),
        element_pair_tests: acc.element_pair_tests,
        held_pair_steps: acc.held_pair_steps,
        // The rapier model's scene is not stepped by the native engine: no stage took time.
        stage_wall_s: stages_now(w).filter(|s| s.total() > 0.0),
        threads: Some(rayon::current_num_threads()),
    })
}
