//! The punch-through experiment as one job: generate a rubble, punch it, analyse it. Every run
//! folder holds the scenario it ran (`scenario.toml`), its plan (`plan.json`), and, while a
//! phase is under way, `checkpoint.json`; `keelsim resume DIR` continues from there.
//!
//! Its phases: [`generation`] (and the re-settle before a punch), [`punch`](mod@punch) (by the native
//! engine, or by the rapier model of [`crosscheck`]), and what they share, [`phase`] (run
//! control, checkpoints), with the [`record`]s they keep below them all.

pub mod compaction;
pub mod crosscheck;
pub mod generation;
pub mod phase;
pub mod punch;
pub mod record;
pub mod run_folder;
pub mod setup;

use crate::checkpoint::{self, SavedState};
use crate::scenario::LoadError;
use crate::world::World;
use crosscheck::RapierScene;
use generation::generate;
use phase::{adopt_boundaries, adopt_numerics, Control, PhaseError, PhaseProgress};
use punch::{punch, PunchEngine};
pub use record::{ExperimentRecord, GenerationOutcome, Plan, PunchOutcome, StageSeconds};
use run_folder::RunFolder;
use setup::Setup;
use std::path::{Path, PathBuf};

/// Any failure of an experiment.
#[derive(Debug, thiserror::Error)]
pub enum ExperimentError {
    #[error(transparent)]
    Load(#[from] LoadError),
    #[error(transparent)]
    Phase(#[from] PhaseError),
    #[error("{0}")]
    Other(String),
}

fn other(e: impl std::fmt::Display) -> ExperimentError {
    ExperimentError::Other(e.to_string())
}

/// Runs `plan` for the scenario `text` (named `name` in messages) in `dir`.
pub fn start(
    text: &str,
    name: &str,
    plan: Plan,
    dir: &Path,
    ctl: &Control,
) -> Result<ExperimentRecord, ExperimentError> {
    let setup = Setup::resolve(text, name, &plan)?;
    std::fs::create_dir_all(dir).map_err(other)?;
    checkpoint::write_file_whole(&RunFolder::new(dir).scenario(), text).map_err(other)?;
    checkpoint::write_file_whole(
        &RunFolder::new(dir).plan(),
        serde_json::to_string_pretty(&plan).map_err(other)?,
    )
    .map_err(other)?;
    checkpoint::remove(&RunFolder::new(dir).checkpoint());
    let record = ExperimentRecord {
        scenario: name.into(),
        ..Default::default()
    };
    save_record(dir, &record)?;
    continue_plan(&setup, &plan, dir, ctl, None, record)
}

/// Continues the run in `dir` from its checkpoint (or from the last finished phase).
pub fn resume(dir: &Path, ctl: &Control) -> Result<ExperimentRecord, ExperimentError> {
    let text = std::fs::read_to_string(RunFolder::new(dir).scenario())
        .map_err(|e| other(format!("{}: not a keelsim run folder ({e})", dir.display())))?;
    let plan: Plan =
        serde_json::from_str(&std::fs::read_to_string(RunFolder::new(dir).plan()).map_err(other)?).map_err(other)?;
    let record_path = RunFolder::new(dir).record();
    let record: ExperimentRecord = match std::fs::read_to_string(&record_path) {
        Ok(t) => serde_json::from_str(&t).map_err(|e| {
            other(format!(
                "{}: not a keelsim run record ({e}); it is left as it is (move the folder away to run the scenario again)",
                record_path.display()
            ))
        })?,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => ExperimentRecord::default(),
        Err(e) => return Err(other(format!("{}: cannot read: {e}", record_path.display()))),
    };
    let finished = match plan {
        Plan::Generate => record.generation.is_some(),
        _ => record.punch.is_some(),
    };
    if finished {
        return Err(other(format!(
            "{}: the run is finished ({} records it); there is nothing to resume (`keelsim analyse {}` rewrites its report)",
            dir.display(),
            record_path.display(),
            dir.display()
        )));
    }
    let ckpt = RunFolder::new(dir).checkpoint();
    let settle_ckpt = RunFolder::new(dir).settle().checkpoint();
    remove_unfinished_writes(&[ckpt.clone(), settle_ckpt.clone()]);
    let saved = if checkpoint::exists(&ckpt) {
        Some(SavedState::load(&ckpt).map_err(other)?)
    } else {
        None
    };
    if let Some(s) = &saved {
        eprintln!(
            "keelsim: resuming {} from {} (t = {:.3} s, step {})",
            dir.display(),
            checkpoint::existing(&ckpt).display(),
            s.time,
            s.step
        );
    }
    let compacting = record.generation.is_none() && checkpoint::exists(&compaction::formed_rubble(dir));
    if saved.is_none() && !checkpoint::exists(&settle_ckpt) && !compacting {
        let phase = if matches!(plan, Plan::Generate | Plan::Full) && record.generation.is_none() {
            "generation"
        } else {
            "punch"
        };
        eprintln!(
            "keelsim: {} holds no checkpoint (the run stopped before its first one): the {phase} starts again from its beginning",
            dir.display()
        );
    }
    if compacting {
        eprintln!(
            "keelsim: resuming the compaction of {} to rubble.target_porosity: its finished steps are kept",
            dir.display()
        );
    }
    let name = RunFolder::new(dir).scenario().display().to_string();
    let setup = Setup::resolve(&text, &name, &plan)?;
    continue_plan(&setup, &plan, dir, ctl, saved, record)
}

/// Removes, saying so, the `.partial` files a kill while saving a state can leave beside it
/// (`checkpoint::write_whole`): the resume goes on from the last state that was completed.
fn remove_unfinished_writes(states: &[PathBuf]) {
    for state in states {
        for form in [state.clone(), checkpoint::compressed(state)] {
            let partial = checkpoint::partial(&form);
            if partial.exists() {
                eprintln!(
                    "keelsim: removing {}, a save that a kill interrupted; the run goes on from the last completed checkpoint",
                    partial.display()
                );
                let _ = std::fs::remove_file(&partial);
            }
        }
    }
}

/// The warning of a generation (or re-settle) that reached `max_duration` still moving.
fn warn_unsettled(what: &str, then: &str, g: &crate::settings::GenerationSettings, out: &GenerationOutcome) {
    if !out.settled {
        eprintln!(
            "keelsim: warning: {what} reached rubble.max_duration_s = {} s with rms speed {:.4} m/s above rubble.settle_speed_m_s = {} m/s; {then}",
            g.max_duration, out.final_rms_speed, g.settle_speed
        );
    }
}

/// The μ a saved rubble of μ `mu_saved` forms again at before the punch, if any:
/// `punch.settle_friction` when set and different from `mu_saved`; otherwise the punch μ when
/// that is below `mu_saved` and `punch.settle_at_lower_friction` is on (the default). A rubble
/// at rest at μ_g stays at rest at any μ ≥ μ_g (every contact's tangential force remains
/// inside the wider Coulomb cone), but not at μ < μ_g: punched as it is, it compacts under its
/// own buoyancy while the indenter moves (at full scale the keel bottom rose 0.3–0.6 m within
/// δ = 200 mm at μ = 0.1 on a rubble formed at μ = 0.3), and h_δ0 and η measured on the saved
/// state no longer describe the rubble that is punched.
pub fn settle_friction(settings: &crate::settings::PunchSettings, mu_saved: f64) -> Option<f64> {
    match (settings.settle_friction, settings.friction) {
        (Some(m), _) => (m != mu_saved).then_some(m),
        (None, Some(mu)) => (settings.settle_at_lower_friction && mu < mu_saved).then_some(mu),
        (None, None) => None,
    }
}

/// Re-settles the rubble `w` at the μ `settle_friction` names, if any: the rubble forms again
/// at that μ, with the scenario's `[rubble]` generation settings (water drag, settle speed,
/// durations, generation-only numerics), indenter held, in `<run>/settle/` (its own
/// `generation.csv`, checkpoints and `rubble.json`), and the punch starts from that rubble.
/// The world returned keeps the μ it re-settled at: the punch sets its own. Returns the
/// rubble to punch and whether it re-settled. Resumes a settle that was interrupted.
fn settle_at_punch_friction(
    setup: &Setup,
    settings: &crate::settings::PunchSettings,
    w: World,
    dir: &Path,
    ctl: &Control,
    record: &mut ExperimentRecord,
) -> Result<(World, bool), ExperimentError> {
    let mu_saved = w.numerics.friction;
    let Some(mu) = settle_friction(settings, mu_saved) else {
        return Ok((w, false));
    };
    let punch_mu = settings.friction.unwrap_or(mu_saved);
    let settle_dir = RunFolder::new(dir).settle().dir().to_path_buf();
    let done = RunFolder::new(dir).settle().rubble();
    if checkpoint::exists(&done) {
        // Re-settled before (an earlier leg of this run, or copied from another run by a
        // sweep): record it now, so that a punch interrupted from here resumes knowing it.
        let saved = SavedState::load(&done).map_err(other)?;
        if record.settle.is_none() {
            record.settle = Some(settle_outcome(&saved, &done).map_err(other)?);
            save_record(dir, record)?;
        }
        return Ok((saved.restore().map_err(other)?, true));
    }
    let (why, fix) = if settings.settle_friction.is_some() {
        ("punch.settle_friction", "remove punch.settle_friction")
    } else {
        (
            "punch.friction is below the saved μ",
            "set punch.settle_at_lower_friction = false",
        )
    };
    let name = &setup.name;
    let g = setup.generation.as_ref().ok_or_else(|| {
        other(format!(
            "{name}: the rubble saved with μ = {mu_saved} re-settles at μ = {mu} first ({why}), which needs the scenario's [rubble] settings (drag, settle speed, durations); add [rubble] or {fix}"
        ))
    })?;
    let ckpt = RunFolder::new(&settle_dir).checkpoint();
    let (mut world, progress) = if checkpoint::exists(&ckpt) {
        let saved = SavedState::load(&ckpt).map_err(other)?;
        let progress: Option<PhaseProgress> = serde_json::from_value(saved.phase.clone()).ok();
        (saved.restore().map_err(other)?, progress)
    } else {
        let mut fresh = w;
        fresh.numerics.friction = mu;
        if !ctl.progress {
            eprintln!(
                "keelsim: the rubble saved with μ = {mu_saved} re-settles at μ = {mu} before the punch at μ = {punch_mu} (in {})",
                settle_dir.display()
            );
        }
        (fresh, None)
    };
    let out = generate(&mut world, g, &settle_dir, ctl, progress.as_ref()).map_err(|e| e.resumed_from(dir))?;
    warn_unsettled(
        "the re-settle before the punch",
        "the punch starts from the rubble as it is",
        g,
        &out,
    );
    record.settle = Some(out);
    save_record(dir, record)?;
    Ok((world, true))
}

/// The re-settle's record kept in its rubble (`path`) as the saved state's phase.
fn settle_outcome(saved: &SavedState, path: &Path) -> Result<GenerationOutcome, String> {
    serde_json::from_value(saved.phase.clone())
        .map_err(|e| format!("{}: no re-settle record in its phase: {e}", path.display()))
}

fn save_record(dir: &Path, r: &ExperimentRecord) -> Result<(), ExperimentError> {
    RunFolder::new(dir).write_record(r).map_err(other)
}

/// Runs the phases of `plan` that `record` does not hold yet, from the checkpoint `saved`
/// where there is one: the generation, then (re-settle and) the punch.
fn continue_plan(
    setup: &Setup,
    plan: &Plan,
    dir: &Path,
    ctl: &Control,
    saved: Option<SavedState>,
    mut record: ExperimentRecord,
) -> Result<ExperimentRecord, ExperimentError> {
    let name = setup.name.as_str();
    if record.scenario.is_empty() {
        record.scenario = name.to_string();
    }
    let progress: Option<PhaseProgress> = saved
        .as_ref()
        .and_then(|s| serde_json::from_value(s.phase.clone()).ok());
    let in_phase = |p: &str| progress.as_ref().is_some_and(|x| x.phase == p);
    let rubble_path = RunFolder::new(dir).rubble();

    // Phase 1: generation.
    if let (Plan::Generate | Plan::Full, None, Some(g)) = (plan, &record.generation, &setup.generation) {
        // A compaction under way formed its rubble already (`compaction::keep_formed`).
        let formed = match g.target_porosity {
            Some(_) => compaction::formed(dir)?,
            None => None,
        };
        let (mut world, out) = match formed {
            Some(formed) => formed,
            None => {
                let (mut world, resume_progress) = if in_phase("generation") {
                    (saved.as_ref().unwrap().restore().map_err(other)?, progress.clone())
                } else {
                    let w = setup.build()?;
                    if matches!(plan, Plan::Full) {
                        setup.check_reach(&w)?;
                    }
                    (w, None)
                };
                for w in &world.warnings {
                    eprintln!("keelsim: {w}");
                }
                let out = generate(&mut world, g, dir, ctl, resume_progress.as_ref())?;
                warn_unsettled("generation", "the rubble is saved as it is", g, &out);
                (world, out)
            }
        };
        if let Some(target) = &g.target_porosity {
            let scene = setup.keel_scene.as_ref().ok_or_else(|| {
                other(format!(
                    "{name}: rubble.target_porosity needs a [pool] and an [indenter]"
                ))
            })?;
            compaction::keep_formed(dir)?;
            let (compacted, done) = compaction::compact(target, scene, g, dir, ctl)?;
            world = compacted;
            SavedState::capture(&world, "rubble", serde_json::to_value(&out).map_err(other)?)
                .save(&rubble_path)
                .map_err(other)?;
            crate::output::write_vtk_mesh(&dir.join("rubble.vtk"), &world, None, None).map_err(other)?;
            if !ctl.progress {
                eprintln!(
                    "keelsim: compacted to η = {:.3} (target {} ± {}) in {} step{}: the rubble is at rest at μ = {}",
                    done.porosity,
                    done.target_porosity,
                    done.tolerance,
                    done.steps.len(),
                    if done.steps.len() == 1 { "" } else { "s" },
                    done.friction
                );
            }
            record.compaction = Some(done);
        }
        record.generation = Some(out);
        record.rubble = Some(rubble_path.clone());
        record.keel = setup
            .keel_scene
            .as_ref()
            .map(|scene| crate::analysis::keel::keel_of(&world, scene));
        save_record(dir, &record)?;
    }
    if matches!(plan, Plan::Generate) {
        return Ok(record);
    }

    // Phase 2: the punch. Its μ is the setup's (`--friction`, else `punch.friction`), else
    // (below, once the rubble is read) the μ the rubble was saved with. Only the punch writes
    // it into the world; a re-settle before it runs at its own μ.
    let mut settings = setup.punch().clone();
    let source = match plan {
        Plan::Punch { rubble, .. } | Plan::Crosscheck { rubble, .. } => rubble.clone(),
        _ => rubble_path,
    };
    if record.punch.is_none() {
        // The saved rubble, with the scenario's boundary friction and indenter kinematics.
        let load = || -> Result<World, ExperimentError> {
            let mut w = SavedState::load(&source).map_err(other)?.restore().map_err(other)?;
            let wanted = setup.boundaries(w.numerics.polygon_sides)?;
            let changes = adopt_boundaries(&mut w, &wanted).map_err(|e| other(format!("{name}: {e}")))?;
            setup.check_reach(&w)?;
            if !changes.is_empty() {
                eprintln!(
                    "keelsim: the punch takes these from the scenario, not from the saved rubble {}: {}",
                    source.display(),
                    changes.join("; ")
                );
            }
            Ok(w)
        };
        // The rubble the punch starts from (the re-settled one, if it re-settled).
        let mut used = source.clone();
        if let Plan::Crosscheck { .. } = plan {
            let rapier = setup
                .rapier
                .expect("a cross-check's setup has [rapier] (Setup::resolve)");
            record.engine = Some("rapier".into());
            record.rapier = Some(rapier);
            // The same starting rubble as the native punch: re-settled (by the native engine) at
            // a μ below the rubble's.
            let w = load()?;
            settings.friction.get_or_insert(w.numerics.friction);
            let (w, settled) = settle_at_punch_friction(setup, &settings, w, dir, ctl, &mut record)?;
            if settled {
                used = RunFolder::new(dir).settle().rubble();
            }
            let mut scene = RapierScene::new(w, &rapier).map_err(other)?;
            // rapier's own settle runs at the punch μ.
            scene.set_friction(settings.friction.expect("resolved above"));
            scene.settle().map_err(|e| PhaseError::Unstable {
                source: e,
                dir: dir.to_path_buf(),
            })?;
            record.punch = Some(punch(&mut scene, &settings, dir, ctl, None)?);
        } else {
            let (mut world, resume_progress) = if in_phase("punch") {
                RunFolder::new(dir).recover_settle(&mut record).map_err(other)?;
                if record.settle.is_some() {
                    used = RunFolder::new(dir).settle().rubble();
                }
                (saved.as_ref().unwrap().restore().map_err(other)?, progress.clone())
            } else {
                let mut w = load()?;
                settings.friction.get_or_insert(w.numerics.friction);
                if adopt_numerics(&mut w, setup.numerics, settings.resettle).map_err(other)? {
                    let how = if settings.resettle > 0.0 {
                        format!("it re-settled for {} s with the scenario's", settings.resettle)
                    } else {
                        "the punch takes the scenario's at once (punch.resettle_s = 0)".to_string()
                    };
                    eprintln!(
                        "keelsim: the rubble was saved with other numerics; {how} (dt = {:e} s, s = {:e} N/m², c = {:e} N s/m³, v_ε = {:e} m/s, contact refresh ε = {:e} m)",
                        w.numerics.dt, w.numerics.penalty, w.numerics.damping, w.numerics.slip_epsilon, w.numerics.contact_refresh.tolerance
                    );
                }
                let (w, settled) = settle_at_punch_friction(setup, &settings, w, dir, ctl, &mut record)?;
                if settled {
                    used = RunFolder::new(dir).settle().rubble();
                }
                (w, None)
            };
            record.engine = Some("native".into());
            record.punch = Some(punch(&mut world, &settings, dir, ctl, resume_progress.as_ref())?);
        }
        record.rubble = Some(used);
        save_record(dir, &record)?;
    }
    Ok(record)
}
