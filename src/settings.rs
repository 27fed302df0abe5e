//! The settings of the experiment's phases as a scenario resolves them (`scenario`): how the
//! rubble generation runs and ends, how the punch runs and what it records, and the numerics
//! of the rapier model. They sit below both the scenario file and the phases, which take them.

use serde::{Deserialize, Serialize};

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
    /// Generation-only contact refresh tolerance ε (m; 0: every contact exact while the rubble
    /// forms, its re-settle included). The refresh changes how contacts are evaluated, not
    /// their penalty, so the scenario's refresh is switched on after it without a re-settle:
    /// the rubble is bit for bit the one the scenario without the refresh forms.
    #[serde(default)]
    pub contact_refresh: Option<f64>,
    /// Re-settling time with the scenario's numerics after generation-only numerics (s).
    pub resettle: f64,
    /// Compact the formed rubble to this porosity (`experiment::compaction`); None: keep it
    /// as it formed.
    #[serde(default)]
    pub target_porosity: Option<TargetPorosity>,
}

/// A porosity η to compact a formed rubble to, and how near is near enough (both –).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct TargetPorosity {
    pub porosity: f64,
    pub tolerance: f64,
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
    /// The keel-bottom profile is also taken every `bottom_profile_interval` of δ (m) up to
    /// `bottom_profile_until` (m; 0: not taken), from the keel-bottom points alone
    /// (`bottom_fine.csv`): where the failure starts, finer than the field δ.
    #[serde(default)]
    pub bottom_profile_interval: f64,
    #[serde(default)]
    pub bottom_profile_until: f64,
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
    /// Freeze the contacts into bonds when the punch starts (`[bonds]` with
    /// `freeze_at = "punch_start"`); None: unbonded.
    #[serde(skip)]
    pub bonds: Option<crate::contact::bond_set::Freezing>,
}

/// rapier's friction model (its `FrictionModel`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum FrictionModel {
    /// One Coulomb friction constraint per contact point.
    Coulomb,
    /// One friction constraint per group of 4 contacts plus a twist constraint (faster, less
    /// accurate; rapier's default).
    Simplified,
}

/// rapier's numerics (`[rapier]` in a scenario).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct RapierSettings {
    /// Time step Δt (s).
    pub dt: f64,
    /// Solver substeps per step (`num_solver_iterations`).
    pub substeps: usize,
    /// Natural frequency (Hz) and damping ratio of the soft contact constraint.
    pub contact_natural_frequency: f64,
    pub contact_damping_ratio: f64,
    pub friction_model: FrictionModel,
    /// rapier's contact recycling (reuse contacts of pairs that barely moved).
    pub contact_recycling: bool,
    /// Time the saved rubble settles on rapier's own contacts, indenter held, before the
    /// punch starts (s): the native rubble's small penalty overlaps are pushed apart by
    /// rapier's position correction, and this lets that transient die out first.
    pub settle: f64,
}

impl Default for RapierSettings {
    /// Chosen by the convergence check of `validation/crosscheck.md`.
    fn default() -> Self {
        RapierSettings {
            dt: 2.0e-3,
            substeps: 8,
            contact_natural_frequency: 30.0,
            contact_damping_ratio: 10.0,
            friction_model: FrictionModel::Coulomb,
            contact_recycling: false,
            settle: 1.0,
        }
    }
}
