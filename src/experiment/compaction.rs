//! A rubble of a chosen porosity (`rubble.target_porosity`, method §3). The rubble formed
//! at the scenario's μ is formed again at lower μ, step by step, until its porosity η is
//! within the tolerance of the target: a rubble at rest at μ stays at rest at any larger μ
//! but compacts under its own buoyancy at a smaller one, as granular samples are brought to a
//! chosen density by the friction they are packed with. Each step is a re-settle (the
//! generation's drag, settle rule and durations, indenter held) from the loosest state so far
//! that is still too loose: μ halves until a step is too dense, then bisects between the two.
//! The schedule is a pure function of the porosities measured so far ([`next_step`]), so an
//! interrupted compaction replays its finished steps from their folders
//! (`compaction/step_K/`) and resumes the step under way from its checkpoint.

use super::generation::generate;
use super::phase::{io, Control, PhaseError, PhaseProgress};
use super::record::GenerationOutcome;
use super::run_folder::RunFolder;
use crate::analysis::keel::{keel_of, KeelScene};
use crate::checkpoint::{self, SavedState};
use crate::settings::{GenerationSettings, TargetPorosity};
use crate::world::World;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Steps of a compaction at most; a target not met by then fails, naming the closest.
pub const MAX_STEPS: usize = 10;
/// Below this μ halving gives way to μ = 0, the densest this compaction reaches.
pub const SMALLEST_HALVED_FRICTION: f64 = 0.02;

/// One step: the μ the rubble formed again at and the porosity it came to.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct CompactionStep {
    pub friction: f64,
    pub porosity: f64,
    pub outcome: GenerationOutcome,
}

/// What a compaction did (`experiment.json`): the target, the rubble as formed, each step, and
/// the rubble kept (its μ is the one it is at rest at, which a punch below it would re-settle
/// at; see `experiment::settle_friction`).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Compaction {
    pub target_porosity: f64,
    pub tolerance: f64,
    pub formed_friction: f64,
    pub formed_porosity: f64,
    pub steps: Vec<CompactionStep>,
    pub porosity: f64,
    pub friction: f64,
}

/// What to do next, from the rubble as formed (μ, η) and the steps so far.
#[derive(Clone, Debug, PartialEq)]
pub enum Next {
    /// Keep state `k` (None: the rubble as formed; Some(i): step i's).
    Done(Option<usize>),
    /// Form again at `friction`, from state `from` (as for `Done`).
    Step { friction: f64, from: Option<usize> },
    /// The target is looser than the rubble as formed.
    TooLoose,
    /// Not reached: `closest` is the state nearest the target.
    NotReached { closest: Option<usize> },
}

/// The compaction's schedule: where the last state is within `tolerance` of `target`, keep
/// it; else re-settle from the too-loose state of least μ at half its μ (then μ = 0 below
/// [`SMALLEST_HALVED_FRICTION`]) until a step is too dense, and from then on at the middle of
/// the bracket; stop after [`MAX_STEPS`] steps.
pub fn next_step(target: &TargetPorosity, formed: (f64, f64), steps: &[(f64, f64)]) -> Next {
    let states: Vec<(Option<usize>, f64, f64)> = std::iter::once((None, formed.0, formed.1))
        .chain(steps.iter().enumerate().map(|(i, &(mu, eta))| (Some(i), mu, eta)))
        .collect();
    let (last, _, eta) = *states.last().expect("the formed state");
    if (eta - target.porosity).abs() <= target.tolerance {
        return Next::Done(last);
    }
    if formed.1 < target.porosity - target.tolerance {
        return Next::TooLoose;
    }
    let closest = || {
        states
            .iter()
            .min_by(|a, b| (a.2 - target.porosity).abs().total_cmp(&(b.2 - target.porosity).abs()))
            .map(|s| s.0)
            .expect("the formed state")
    };
    if steps.len() >= MAX_STEPS {
        return Next::NotReached { closest: closest() };
    }
    let loose = states
        .iter()
        .filter(|s| s.2 > target.porosity + target.tolerance)
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .expect("the formed state is too loose here");
    let dense = states
        .iter()
        .filter(|s| s.2 < target.porosity - target.tolerance)
        .max_by(|a, b| a.1.total_cmp(&b.1));
    let friction = match dense {
        Some(d) => 0.5 * (loose.1 + d.1),
        None if loose.1 == 0.0 => return Next::NotReached { closest: closest() },
        None if loose.1 <= SMALLEST_HALVED_FRICTION => 0.0,
        None => 0.5 * loose.1,
    };
    Next::Step {
        friction,
        from: loose.0,
    }
}

/// The folder of the rubble as formed, and of step `k`.
fn formed_dir(dir: &Path) -> PathBuf {
    dir.join("compaction").join("formed")
}
fn step_dir(dir: &Path, k: usize) -> PathBuf {
    dir.join("compaction").join(format!("step_{k}"))
}

/// The rubble as formed that a compaction in `dir` keeps (it exists once one has started).
pub fn formed_rubble(dir: &Path) -> PathBuf {
    RunFolder::new(formed_dir(dir)).rubble()
}

/// Keeps a copy of the rubble the generation saved in `dir` as the compaction's formed state
/// (where a resumed compaction starts from), unless it is there already.
pub fn keep_formed(dir: &Path) -> Result<(), PhaseError> {
    let formed = formed_rubble(dir);
    if checkpoint::exists(&formed) {
        return Ok(());
    }
    std::fs::create_dir_all(formed_dir(dir)).map_err(io)?;
    SavedState::load(&RunFolder::new(dir).rubble())
        .and_then(|s| s.save(&formed))
        .map_err(PhaseError::Io)?;
    Ok(())
}

/// The rubble as formed, if a compaction in `dir` kept it: the world and its generation.
pub fn formed(dir: &Path) -> Result<Option<(World, GenerationOutcome)>, PhaseError> {
    let path = formed_rubble(dir);
    if !checkpoint::exists(&path) {
        return Ok(None);
    }
    let saved = SavedState::load(&path).map_err(PhaseError::Io)?;
    let outcome = serde_json::from_value(saved.phase.clone()).map_err(io)?;
    Ok(Some((saved.restore().map_err(PhaseError::Io)?, outcome)))
}

/// Compacts the rubble formed in `dir` (kept by [`keep_formed`]) to `target`; returns the
/// rubble kept and the record. A target the schedule cannot meet fails, naming the porosity
/// each state reached.
pub fn compact(
    target: &TargetPorosity,
    scene: &KeelScene,
    g: &GenerationSettings,
    dir: &Path,
    ctl: &Control,
) -> Result<(World, Compaction), PhaseError> {
    let (formed_world, _) = formed(dir)?.ok_or_else(|| io("the compaction's formed rubble is missing"))?;
    let formed = (formed_world.numerics.friction, keel_of(&formed_world, scene).porosity);
    let state = |from: Option<usize>| -> Result<World, PhaseError> {
        let path = match from {
            None => RunFolder::new(formed_dir(dir)).rubble(),
            Some(k) => RunFolder::new(step_dir(dir, k)).rubble(),
        };
        SavedState::load(&path)
            .and_then(|s| s.restore())
            .map_err(PhaseError::Io)
    };
    let mut steps: Vec<CompactionStep> = Vec::new();
    loop {
        let measured: Vec<(f64, f64)> = steps.iter().map(|s| (s.friction, s.porosity)).collect();
        match next_step(target, formed, &measured) {
            Next::Done(k) => {
                let w = state(k)?;
                let eta = k.map_or(formed.1, |i| steps[i].porosity);
                let record = Compaction {
                    target_porosity: target.porosity,
                    tolerance: target.tolerance,
                    formed_friction: formed.0,
                    formed_porosity: formed.1,
                    porosity: eta,
                    friction: w.numerics.friction,
                    steps,
                };
                return Ok((w, record));
            }
            Next::TooLoose => {
                return Err(io(format!(
                    "rubble.target_porosity = {}: the rubble formed at μ = {} has η = {:.3}, already denser than the target less its tolerance {}; a looser rubble forms at a larger numerics.friction (the μ while it forms)",
                    target.porosity, formed.0, formed.1, target.tolerance
                )))
            }
            Next::NotReached { closest } => {
                let tried: Vec<String> = std::iter::once(format!("formed at μ = {}: {:.3}", formed.0, formed.1))
                    .chain(steps.iter().map(|s| format!("μ = {}: {:.3}", s.friction, s.porosity)))
                    .collect();
                let kept = closest.map_or_else(
                    || RunFolder::new(formed_dir(dir)).rubble(),
                    |k| RunFolder::new(step_dir(dir, k)).rubble(),
                );
                return Err(io(format!(
                    "rubble.target_porosity = {} ± {} not reached by forming the rubble again at lower μ ({}); the closest rubble is {}",
                    target.porosity,
                    target.tolerance,
                    tried.join(", "),
                    kept.display()
                )));
            }
            Next::Step { friction, from } => {
                let k = steps.len();
                let sdir = step_dir(dir, k);
                let done = RunFolder::new(&sdir).rubble();
                let ckpt = RunFolder::new(&sdir).checkpoint();
                let (w, outcome) = if checkpoint::exists(&done) {
                    let saved = SavedState::load(&done).map_err(PhaseError::Io)?;
                    let outcome = serde_json::from_value(saved.phase.clone()).map_err(io)?;
                    (saved.restore().map_err(PhaseError::Io)?, outcome)
                } else {
                    let (mut w, progress) = if checkpoint::exists(&ckpt) {
                        let saved = SavedState::load(&ckpt).map_err(PhaseError::Io)?;
                        let progress: Option<PhaseProgress> = serde_json::from_value(saved.phase.clone()).ok();
                        (saved.restore().map_err(PhaseError::Io)?, progress)
                    } else {
                        let mut w = state(from)?;
                        w.numerics.friction = friction;
                        (w, None)
                    };
                    if !ctl.progress {
                        eprintln!(
                            "keelsim: compaction step {k}: the rubble forms again at μ = {friction} (in {})",
                            sdir.display()
                        );
                    }
                    let outcome =
                        generate(&mut w, g, &sdir, ctl, progress.as_ref()).map_err(|e| e.resumed_from(dir))?;
                    (w, outcome)
                };
                steps.push(CompactionStep {
                    friction: w.numerics.friction,
                    porosity: keel_of(&w, scene).porosity,
                    outcome,
                });
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const T: TargetPorosity = TargetPorosity {
        porosity: 0.40,
        tolerance: 0.01,
    };

    #[test]
    fn the_schedule_halves_the_friction_then_bisects_and_keeps_the_first_hit() {
        // Formed at μ = 0.3 with η = 0.50: half the μ from the formed rubble.
        assert_eq!(
            next_step(&T, (0.3, 0.50), &[]),
            Next::Step {
                friction: 0.15,
                from: None
            }
        );
        // Still loose at 0.15: half again, from step 0.
        assert_eq!(
            next_step(&T, (0.3, 0.50), &[(0.15, 0.45)]),
            Next::Step {
                friction: 0.075,
                from: Some(0)
            }
        );
        // Too dense at 0.075: the middle of 0.075 … 0.15, from step 0 (the loosest too-loose
        // state of least μ).
        assert_eq!(
            next_step(&T, (0.3, 0.50), &[(0.15, 0.45), (0.075, 0.37)]),
            Next::Step {
                friction: 0.5 * (0.15 + 0.075),
                from: Some(0)
            }
        );
        // Within the tolerance: kept.
        assert_eq!(
            next_step(&T, (0.3, 0.50), &[(0.15, 0.45), (0.075, 0.37), (0.1125, 0.405)]),
            Next::Done(Some(2))
        );
        // As formed within it: nothing to do.
        assert_eq!(next_step(&T, (0.3, 0.395), &[]), Next::Done(None));
    }

    #[test]
    fn the_schedule_ends_at_zero_friction_and_refuses_a_target_looser_than_formed() {
        assert_eq!(next_step(&T, (0.3, 0.35), &[]), Next::TooLoose);
        // Below the smallest halved μ comes μ = 0; still too loose there, the closest is kept.
        let steps = [(0.15, 0.47), (0.075, 0.45), (0.0375, 0.44), (0.01875, 0.43)];
        assert_eq!(
            next_step(&T, (0.3, 0.50), &steps),
            Next::Step {
                friction: 0.0,
                from: Some(3)
            }
        );
        let mut at_zero = steps.to_vec();
        at_zero.push((0.0, 0.425));
        assert_eq!(
            next_step(&T, (0.3, 0.50), &at_zero),
            Next::NotReached { closest: Some(4) }
        );
        // Bisecting for ever is cut at MAX_STEPS steps.
        let mut many = vec![(0.15, 0.45), (0.075, 0.37)];
        while many.len() < MAX_STEPS {
            many.push((0.1, if many.len() % 2 == 0 { 0.42 } else { 0.38 }));
        }
        assert!(matches!(next_step(&T, (0.3, 0.50), &many), Next::NotReached { .. }));
    }
}
