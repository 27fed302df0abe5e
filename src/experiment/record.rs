//! The records the phases of an experiment keep and share: what a run is for ([`Plan`],
//! `plan.json`), what each phase did ([`GenerationOutcome`], [`PunchOutcome`]), the punch's
//! running sums that a checkpoint carries ([`PunchAccumulator`]), and the run's whole record
//! ([`ExperimentRecord`], `experiment.json`). They sit below the phases and the run folder, which read them, and
//! import nothing of the experiment but the compaction's record.

use crate::dynamics::Numerics;
use serde::{Deserialize, Serialize};
use std::path::PathBuf;

/// What a run folder is for.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum Plan {
    /// Generate a rubble and stop (`keelsim generate`).
    Generate,
    /// Punch a saved rubble (`keelsim punch`).
    Punch { rubble: PathBuf, friction: Option<f64> },
    /// Generate, then punch (`keelsim run` on a scenario with `[rubble]` and `[punch]`).
    Full,
    /// Punch a saved rubble with the rapier model (`keelsim punch --engine rapier`). Not resumable from a
    /// checkpoint: `keelsim resume` on it starts the punch over. Below the rubble's μ the rubble
    /// first re-settles with the native engine, as for a native punch, so that both engines
    /// start from the same rubble.
    Crosscheck { rubble: PathBuf, friction: Option<f64> },
}

/// What the phases did.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct ExperimentRecord {
    pub scenario: String,
    pub generation: Option<GenerationOutcome>,
    pub punch: Option<PunchOutcome>,
    pub rubble: Option<PathBuf>,
    /// The engine of the punch: "native", or "rapier" with its numerics.
    #[serde(default)]
    pub engine: Option<String>,
    #[serde(default)]
    pub rapier: Option<crate::settings::RapierSettings>,
    /// The generated rubble's keel (h, h_δ0, porosity), where the scenario has a pool and an
    /// indenter to measure it by.
    #[serde(default)]
    pub keel: Option<crate::analysis::keel::KeelGeometry>,
    /// The re-settle before the punch (`settle_friction`), when it ran: the
    /// punch's rubble is then `<run>/settle/rubble.json`.
    #[serde(default)]
    pub settle: Option<GenerationOutcome>,
    /// The compaction to `rubble.target_porosity`, when the scenario asks for one.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub compaction: Option<super::compaction::Compaction>,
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
    /// Block-pair steps whose contacts were held by the contact refresh (method §2.8) rather
    /// than evaluated exactly (absent without it).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub held_pair_steps: u64,
    /// Where the punch's wall time went, stage by stage of the native step (absent for the
    /// rapier model and in records written before it was kept).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stage_wall_s: Option<StageSeconds>,
    /// Worker threads of the leg of the punch that finished it (`--threads`; absent in
    /// records written before it was kept): the wall time is on that many cores.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub threads: Option<usize>,
}

/// Wall time spent in each stage of the native step (`World::timings`), in seconds.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct StageSeconds {
    pub integration: f64,
    pub geometry: f64,
    pub broad_phase: f64,
    pub block_contacts: f64,
    pub boundary_contacts: f64,
    pub bonds: f64,
}

impl StageSeconds {
    /// Adds the time each stage spent between the world's timings `before` and `now`.
    pub fn add_between(&mut self, before: &crate::world::StageTimings, now: &crate::world::StageTimings) {
        let d = |a: std::time::Duration, b: std::time::Duration| b.saturating_sub(a).as_secs_f64();
        self.integration += d(before.integration, now.integration);
        self.geometry += d(before.geometry, now.geometry);
        self.broad_phase += d(before.broad_phase, now.broad_phase);
        self.block_contacts += d(before.block_contacts, now.block_contacts);
        self.boundary_contacts += d(before.boundary_contacts, now.boundary_contacts);
        self.bonds += d(before.bonds, now.bonds);
    }

    /// The sum over the stages (s).
    pub fn total(&self) -> f64 {
        self.integration + self.geometry + self.broad_phase + self.block_contacts + self.boundary_contacts + self.bonds
    }
}

fn is_zero(n: &u64) -> bool {
    *n == 0
}

/// Running sums of the open force-record interval and the next δ thresholds.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct PunchAccumulator {
    pub sum_indenter: f64,
    pub sum_sheet: f64,
    pub sum_walls: f64,
    /// The compliant rig's force on the indenter (0 without a rig).
    #[serde(default)]
    pub sum_rig: f64,
    pub samples: u64,
    pub next_record: usize,
    pub next_snapshot: usize,
    pub next_field: usize,
    /// Face–element clippings done by the native contact kernel so far (its work, counted
    /// the same on any machine; 0 for the rapier model).
    #[serde(default)]
    pub element_pair_tests: u64,
    /// Block-pair steps held by the contact refresh so far.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub held_pair_steps: u64,
    /// Wall time of the native step's stages up to the checkpoint that carries it; None when
    /// the punch began (or was checkpointed) before it was kept, so that a record never
    /// covers part of a punch.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub stage_wall_s: Option<StageSeconds>,
    /// The VTK snapshots written so far and their simulated times.
    pub snapshots: Vec<(String, f64)>,
    /// Block centroids when the punch started: the reference of the snapshots' displacements.
    #[serde(default)]
    pub reference_centroids: Vec<[f64; 3]>,
    /// The fine keel-bottom record taken so far (`punch.bottom_profile_*`).
    #[serde(default, skip_serializing_if = "FineBottom::is_empty")]
    pub fine_bottom: FineBottom,
}

/// The keel-bottom profile v_b(r) every `punch.bottom_profile_interval_m` of δ up to
/// `punch.bottom_profile_until_m` (`bottom_fine.csv`), from the keel-bottom points of the
/// rubble as punched (method §4) alone.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct FineBottom {
    /// Each keel-bottom point: its index among the blocks' vertices (flattened block by
    /// block) and its position when the punch started (m).
    pub points: Vec<(usize, [f64; 3])>,
    /// The profiles taken so far, by δ (m).
    pub profiles: Vec<(f64, crate::analysis::BottomProfile)>,
}

impl FineBottom {
    fn is_empty(&self) -> bool {
        self.points.is_empty()
    }
}
