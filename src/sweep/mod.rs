//! Ensembles of punch-through runs (`keelsim sweep MANIFEST`): rubbles × μ × engine × variant,
//! each rubble generated once and punched with every μ (as the reference did), finished cases
//! kept (a rerun only runs what is missing, and resumes what was interrupted), one results
//! table (`<name>_results.csv` beside the manifest) and, by the manifest's `report`, a report.
//! A re-settle before a punch that another case of the same rubble already ran identically is
//! copied rather than computed again (`reuse_settle`).
//!
//! A manifest (TOML, paths relative to it):
//! ```toml
//! name = "crosscheck"
//! report = "crosscheck"          # "crosscheck", "table2", "study" (the reference's whole
//!                                 # study), "tradeoff", "sensitivity" (changes against variant
//!                                 # "base"), "kernel" (the same cases by two kernels, against
//!                                 # variant "base"), "cohesion" (unbonded against bonded
//!                                 # variants), "rubbles" (generations only, no punch:
//!                                 # frictions may be empty), "porosity" (generations only:
//!                                 # what sets η, by the settings the rubbles differ in),
//!                                 # "porosity_strength" (τ_δ0 against the η the rubbles
//!                                 # were compacted to), or "none"
//! reference_variant = "dt_half"   # tradeoff only: the variant errors are measured against
//! quick_look_error = 0.10         # tradeoff only, optional: the picks' bounds on |τ_δ0 error|
//! paper_error = 0.03              #   (defaults 0.10 and 0.03)
//! frictions = [0.1, 0.3, 0.6]
//! engines = ["native", "rapier"]
//!
//! [[rubbles]]
//! name = "keel_1p2m"
//! scenario = "../scenarios/quick.toml"
//! rubble = "rubbles/keel_1p2m/rubble.json"  # optional: punch this saved rubble instead of generating
//! overrides = { rubble = { seed = 2 } }   # optional: scenario keys replaced for this rubble
//! existing_runs = { "0.3" = "runs/x" }    # optional: a native punch of this rubble already run
//! frictions = [0.1, 0.3, 0.6]             # optional: this rubble's μ (default: the manifest's)
//! reference_variant = "base"              # tradeoff only, optional: this rubble's own reference
//!
//! [[variants]]                            # optional; without any, one variant "base"
//! name = "dt_half"
//! engines = ["rapier"]                    # optional restrictions of the variant
//! frictions = [0.3]
//! rubbles = ["keel_1p2m"]
//! overrides = { rapier = { dt_s = 1.0e-3, substeps = 16 } }
//! control = true                          # tradeoff only, optional: a control (the
//!                                         # numerics' own scatter), tabled but never picked
//! ```
//! Run folders: `<manifest dir>/runs/<rubble>/generate` and
//! `<manifest dir>/runs/<rubble>/<engine>-<variant>-mu<μ>`; so the manifest's, the rubbles'
//! and the variants' names are identifiers (ASCII letters, digits, `_`, `-`, `.`; no `/`,
//! no `..`).
//!
//! On a cluster the work splits in two [`Stage`]s, generations then punches, each a list of
//! `--only` entries ([`list`]) that a job array runs one per task ([`slurm`]); the folders
//! are held by [`lock`]s that are safe across the nodes of a shared file system.

pub mod cohesion_report;
pub mod crosscheck_report;
pub mod kernel_report;
pub mod lock;
pub mod porosity_report;
pub mod porosity_strength_report;
pub mod rubbles_report;
pub mod sensitivity_report;
pub mod slurm;
pub mod study_report;
pub mod table2_report;
pub mod tradeoff_report;

use crate::checkpoint;
use crate::experiment::phase::Control;
use crate::experiment::run_folder::RunFolder;
use crate::experiment::{self, Plan};
use crate::figure::fixed;
use crate::report::Summary;
use lock::Lease;
pub use lock::CASE_LOCK;
use serde::Deserialize;
use std::path::{Path, PathBuf};

/// A manifest as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Manifest {
    pub name: String,
    /// One of `REPORTS`.
    #[serde(default = "default_report")]
    pub report: String,
    /// The most accurate variant, against which the tradeoff report measures errors.
    pub reference_variant: Option<String>,
    /// The tradeoff report's bounds on the |τ_δ0 error| of its picks (default
    /// `tradeoff_report::QUICK_LOOK_ERROR` and `PAPER_ERROR`).
    pub quick_look_error: Option<f64>,
    pub paper_error: Option<f64>,
    pub frictions: Vec<f64>,
    #[serde(default = "default_engines")]
    pub engines: Vec<String>,
    pub rubbles: Vec<RubbleEntry>,
    #[serde(default)]
    pub variants: Vec<Variant>,
}

/// The reports a manifest may ask for (`report`).
pub const REPORTS: &[&str] = &[
    "crosscheck",
    "table2",
    "study",
    "tradeoff",
    "sensitivity",
    "kernel",
    "cohesion",
    "rubbles",
    "porosity",
    "porosity_strength",
    "none",
];

/// `x` with its sign and `decimals` decimals; a value that rounds to zero prints as "+0…"
/// whichever its sign, so a report never shows "-0".
pub fn signed(x: f64, decimals: usize) -> String {
    let s = fixed(x, decimals);
    if s.starts_with('-') {
        s
    } else {
        format!("+{s}")
    }
}

/// A relative change as a signed percentage with one decimal ("–" if missing or not finite); a
/// change that rounds to zero prints as "+0.0 %" whichever its sign.
pub fn percent(e: Option<f64>) -> String {
    match e {
        Some(e) if e.is_finite() => signed(100.0 * e, 1) + " %",
        _ => "–".into(),
    }
}

/// Mean and sample sd over runs of one quantity, "mean ± sd" with `digits` decimals (the mean
/// alone for one value, "–" for none); the mean goes through `figure::fixed`, so one that
/// rounds to zero never prints as "-0…".
pub fn mean_pm(v: &[f64], digits: usize) -> String {
    let (m, sd, _) = crate::stats::mean_sd_ci(v);
    match (m.is_finite(), sd.is_finite()) {
        (true, true) => format!("{} ± {sd:.digits$}", fixed(m, digits)),
        (true, false) => fixed(m, digits),
        _ => "–".into(),
    }
}

/// The half-width of the 95 % confidence interval of the mean of `v`, "± ci" with `digits`
/// decimals ("–" for fewer than two values).
pub fn ci_pm(v: &[f64], digits: usize) -> String {
    let (_, _, ci) = crate::stats::mean_sd_ci(v);
    if ci.is_finite() {
        format!("± {ci:.digits$}")
    } else {
        "–".into()
    }
}

/// Manifest, rubble and variant names become file and folder names beside the manifest
/// (`<name>.md`, `runs/<rubble>/<engine>-<variant>-mu<μ>`), so each is an identifier: ASCII
/// letters, digits, `_`, `-` and `.`, neither empty nor `.` or `..`, so that no name reaches
/// outside the manifest's folder.
fn check_identifier(file: &impl std::fmt::Display, key: &str, name: &str) -> Result<(), String> {
    let allowed = |c: char| c.is_ascii_alphanumeric() || matches!(c, '_' | '-' | '.');
    if name.is_empty() || name == "." || name == ".." || name.contains("..") || !name.chars().all(allowed) {
        return Err(format!(
            "{file}: {key} = {name:?}: allowed are ASCII letters, digits, '_', '-' and '.' (no '/', no \"..\"), since the name becomes a file or folder beside the manifest"
        ));
    }
    Ok(())
}

fn default_report() -> String {
    "none".into()
}
fn default_engines() -> Vec<String> {
    vec!["native".into()]
}

/// One rubble of the ensemble.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RubbleEntry {
    pub name: String,
    /// The scenario (with `[rubble]` and `[punch]`).
    pub scenario: PathBuf,
    /// A saved rubble to punch instead of generating one.
    pub rubble: Option<PathBuf>,
    /// Scenario keys replaced for this rubble (a TOML table merged into the scenario).
    #[serde(default)]
    pub overrides: Option<toml::Table>,
    /// Native punches of this rubble already run elsewhere, by μ (`{ "0.3" = "runs/x" }`):
    /// the base native case of that μ is that folder instead of a new one.
    #[serde(default)]
    pub existing_runs: std::collections::BTreeMap<String, PathBuf>,
    /// The μ of this rubble's cases (default: the manifest's `frictions`); a variant's own
    /// `frictions` take their place.
    #[serde(default)]
    pub frictions: Option<Vec<f64>>,
    /// Tradeoff report: the variant of this rubble its other variants are measured against
    /// (default: the manifest's `reference_variant`, of this rubble if it has one, else of
    /// the first rubble that has it).
    #[serde(default)]
    pub reference_variant: Option<String>,
}

/// One numerical variant of the punches.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Variant {
    pub name: String,
    pub engines: Option<Vec<String>>,
    pub frictions: Option<Vec<f64>>,
    pub rubbles: Option<Vec<String>>,
    #[serde(default)]
    pub overrides: Option<toml::Table>,
    /// Tradeoff report: a control, not a setting to choose (e.g. the reference's numerics
    /// changed by a rounding's worth, so that it re-settles as the tiers do): its errors are
    /// the scatter the tiers' errors are read against, and it is never picked.
    #[serde(default)]
    pub control: bool,
}

/// One punch of the ensemble.
#[derive(Debug, Clone)]
pub struct Case {
    pub rubble: String,
    pub engine: String,
    pub variant: String,
    pub friction: f64,
    pub dir: PathBuf,
}

/// A finished case and its summary.
#[derive(Debug, Clone)]
pub struct Finished {
    pub case: Case,
    pub summary: Summary,
}

fn merge(into: &mut toml::Table, from: &toml::Table) {
    for (k, v) in from {
        match (into.get_mut(k), v) {
            (Some(toml::Value::Table(a)), toml::Value::Table(b)) => merge(a, b),
            _ => {
                into.insert(k.clone(), v.clone());
            }
        }
    }
}

/// The scenario text with the override tables merged in (the text itself if there are none).
pub fn apply_overrides(text: &str, file: &str, overrides: &[&toml::Table]) -> Result<String, String> {
    if overrides.iter().all(|o| o.is_empty()) {
        return Ok(text.to_string());
    }
    let mut t: toml::Table = toml::from_str(text).map_err(|e| format!("{file}: {e}"))?;
    for o in overrides {
        merge(&mut t, o);
    }
    Ok(format!(
        "# {file} with the sweep's overrides {}\n{}",
        overrides
            .iter()
            .filter(|o| !o.is_empty())
            .map(|o| toml::to_string(o).unwrap_or_default().replace('\n', " "))
            .collect::<Vec<_>>()
            .join("; "),
        toml::to_string(&t).map_err(|e| e.to_string())?
    ))
}

fn mu_tag(mu: f64) -> String {
    format!("mu{:.2}", mu).replace('.', "p")
}

impl Manifest {
    /// Whether the manifest only generates rubbles (no punch): reports `rubbles` and
    /// `porosity`.
    pub fn generations_only(&self) -> bool {
        matches!(self.report.as_str(), "rubbles" | "porosity")
    }

    /// Reads and checks a manifest; errors name the file, the key and the value.
    pub fn load(path: &Path) -> Result<Self, String> {
        let text = std::fs::read_to_string(path).map_err(|e| format!("{}: cannot read: {e}", path.display()))?;
        let m: Manifest = toml::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))?;
        let f = path.display();
        if !REPORTS.contains(&m.report.as_str()) {
            let quoted: Vec<String> = REPORTS.iter().map(|r| format!("\"{r}\"")).collect();
            return Err(format!(
                "{f}: report = \"{}\": allowed are {}",
                m.report,
                quoted.join(", ")
            ));
        }
        for e in m
            .engines
            .iter()
            .chain(m.variants.iter().flat_map(|v| v.engines.iter().flatten()))
        {
            if e != "native" && e != "rapier" {
                return Err(format!("{f}: engine \"{e}\": allowed are \"native\" and \"rapier\""));
            }
        }
        for mu in m
            .frictions
            .iter()
            .chain(m.variants.iter().flat_map(|v| v.frictions.iter().flatten()))
            .chain(m.rubbles.iter().flat_map(|r| r.frictions.iter().flatten()))
        {
            if let Err(allowed) = crate::scenario::check_friction(*mu) {
                return Err(format!("{f}: friction {mu}: {allowed}"));
            }
        }
        for (key, v) in [("quick_look_error", m.quick_look_error), ("paper_error", m.paper_error)] {
            if let Some(x) = v.filter(|x| !(x.is_finite() && *x > 0.0 && *x < 1.0)) {
                return Err(format!("{f}: {key} = {x}: allowed is a fraction in (0, 1)"));
            }
        }
        if m.rubbles.is_empty() || (m.frictions.is_empty() && !m.generations_only()) {
            return Err(format!(
                "{f}: needs at least one [[rubbles]] entry and one value in frictions"
            ));
        }
        for r in &m.rubbles {
            for k in r.existing_runs.keys() {
                if k.parse::<f64>().is_err() {
                    return Err(format!(
                        "{f}: rubble {}: existing_runs key \"{k}\" is not a friction",
                        r.name
                    ));
                }
            }
        }
        check_identifier(&f, "name", &m.name)?;
        for r in &m.rubbles {
            check_identifier(&f, "[[rubbles]] name", &r.name)?;
        }
        for v in &m.variants {
            check_identifier(&f, "[[variants]] name", &v.name)?;
        }
        let mut names: Vec<&str> = m.rubbles.iter().map(|r| r.name.as_str()).collect();
        names.sort();
        if names.windows(2).any(|w| w[0] == w[1]) {
            return Err(format!("{f}: [[rubbles]] names must be distinct"));
        }
        let reference = m.reference_variant.as_deref().unwrap_or("base");
        let references: Vec<&str> = std::iter::once(reference)
            .chain(m.rubbles.iter().filter_map(|r| r.reference_variant.as_deref()))
            .collect();
        for v in m.variants.iter().filter(|v| v.control) {
            if m.report != "tradeoff" && m.report != "none" {
                return Err(format!(
                    "{f}: variant {}: control = true: allowed only with report = \"tradeoff\" or \"none\" (this is \"{}\")",
                    v.name, m.report
                ));
            }
            if references.contains(&v.name.as_str()) {
                return Err(format!(
                    "{f}: variant {}: control = true: the reference variant cannot be a control",
                    v.name
                ));
            }
        }
        for v in &m.variants {
            for r in v.rubbles.iter().flatten() {
                if !names.contains(&r.as_str()) {
                    return Err(format!("{f}: variant {}: rubbles: no rubble named \"{r}\"", v.name));
                }
            }
        }
        Ok(m)
    }

    fn variants(&self) -> Vec<Variant> {
        if self.variants.is_empty() {
            vec![Variant {
                name: "base".into(),
                engines: None,
                frictions: None,
                rubbles: None,
                overrides: None,
                control: false,
            }]
        } else {
            self.variants.clone()
        }
    }

    /// Every punch of the ensemble, in a fixed order (rubble, variant, engine, μ).
    pub fn cases(&self, root: &Path) -> Vec<Case> {
        let mut out = Vec::new();
        for r in &self.rubbles {
            for v in self.variants() {
                if v.rubbles.as_ref().is_some_and(|rs| !rs.contains(&r.name)) {
                    continue;
                }
                for e in v.engines.as_ref().unwrap_or(&self.engines) {
                    let frictions = v.frictions.as_ref().or(r.frictions.as_ref());
                    for &mu in frictions.unwrap_or(&self.frictions) {
                        let existing = r
                            .existing_runs
                            .iter()
                            .find(|(k, _)| k.parse::<f64>().ok() == Some(mu))
                            .filter(|_| e == "native" && v.name == "base")
                            .map(|(_, p)| root.join(p));
                        out.push(Case {
                            rubble: r.name.clone(),
                            engine: e.clone(),
                            variant: v.name.clone(),
                            friction: mu,
                            dir: existing.unwrap_or_else(|| {
                                root.join("runs")
                                    .join(&r.name)
                                    .join(format!("{e}-{}-{}", v.name, mu_tag(mu)))
                            }),
                        });
                    }
                }
            }
        }
        out
    }
}

/// Progress messages of a sweep go to stderr.
fn say(msg: &str) {
    eprintln!("keelsim sweep: {msg}");
}

/// Takes case folder `dir` (a punch, or a rubble's generation) for this process: its lock
/// [`CASE_LOCK`], or `Ok(Err(message))` naming the sweep that holds it.
fn take_case(dir: &Path) -> Result<Result<Lease, String>, String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    Lease::take(&dir.join(CASE_LOCK), say)
}

/// What a re-settle before the punch depends on besides the saved rubble and the settle μ:
/// the scenario without its `[punch]` table (and without `name`), and `punch.resettle_s`
/// (the re-settle with other numerics, which comes first).
fn settle_inputs(text: &str) -> Option<(toml::Table, Option<toml::Value>)> {
    let mut t: toml::Table = toml::from_str(text).ok()?;
    let resettle = t.get("punch").and_then(|p| p.get("resettle_s")).cloned();
    t.remove("punch");
    t.remove("name");
    Some((t, resettle))
}

/// Before case `c` (scenario `text`, saved rubble `source`) starts: if its rubble re-settles
/// before the punch (`experiment::settle_friction`) exactly as another case of the same
/// rubble already did (the same settle μ, and their scenarios equal apart from `[punch]`
/// other than `resettle_s`), copies that case's re-settled rubble (and its `generation.csv`)
/// into `c`'s `settle/` folder, where the experiment takes it instead of computing it again:
/// the re-settle is deterministic, so it would come out bit for bit the same (`tests/sweep.rs`
/// checks this). A formed-at-μ = 0.1 punch at μ = 0.3 so reuses the μ = 0.1 punch's re-settle.
/// Returns the donor case's folder.
fn reuse_settle(c: &Case, text: &str, source: &Path, cases: &[Case]) -> Result<Option<PathBuf>, String> {
    let settle = RunFolder::new(&c.dir).settle();
    if checkpoint::exists(&settle.rubble()) || checkpoint::exists(&settle.checkpoint()) {
        return Ok(None);
    }
    let name = RunFolder::new(&c.dir).scenario().display().to_string();
    let plan = experiment::Plan::Punch {
        rubble: source.to_path_buf(),
        friction: Some(c.friction),
    };
    let Ok(setup) = experiment::setup::Setup::resolve(text, &name, &plan) else {
        return Ok(None);
    };
    let mu_saved = checkpoint::SavedState::load(source)?.numerics.friction;
    let Some(mu) = experiment::settle_friction(setup.punch(), mu_saved) else {
        return Ok(None);
    };
    let Some(mine) = settle_inputs(text) else {
        return Ok(None);
    };
    for d in cases.iter().filter(|d| d.rubble == c.rubble && d.dir != c.dir) {
        let theirs_folder = RunFolder::new(&d.dir);
        let donor = theirs_folder.settle().rubble();
        if !checkpoint::exists(&donor) {
            continue;
        }
        let Ok(theirs) = std::fs::read_to_string(theirs_folder.scenario()) else {
            continue;
        };
        if settle_inputs(&theirs).as_ref() != Some(&mine) {
            continue;
        }
        // `load` takes the state's name and reads whichever form holds it (a full-scale
        // rubble is kept compressed, `rubble.json.gz`); the copy is of that file.
        if checkpoint::SavedState::load(&donor)?.numerics.friction != mu {
            continue;
        }
        let io = |e: std::io::Error| format!("{}: {e}", settle.dir().display());
        std::fs::create_dir_all(settle.dir()).map_err(io)?;
        let copy = |from: &Path| -> Result<(), String> {
            let to = settle.dir().join(from.file_name().expect("a file"));
            std::fs::copy(from, &to)
                .map(|_| ())
                .map_err(|e| format!("{} → {}: {e}", from.display(), to.display()))
        };
        let log = theirs_folder.settle().generation_csv();
        if log.exists() {
            copy(&log)?;
        }
        // The rubble last: its presence is what the experiment looks for.
        copy(&checkpoint::existing(&donor))?;
        std::fs::write(settle.reused_from(), format!("{}\n", d.dir.display())).map_err(io)?;
        return Ok(Some(d.dir.clone()));
    }
    Ok(None)
}

/// The saved rubble of entry `r`: the given one, or one generated (once) in its run folder
/// (with `stage` [`Stage::Punch`], one that the generate stage must have made).
fn rubble_of(
    r: &RubbleEntry,
    base: &Path,
    root: &Path,
    ctl: &Control,
    stage: Stage,
) -> Result<(PathBuf, String), String> {
    let scen = base.join(&r.scenario);
    let raw = std::fs::read_to_string(&scen).map_err(|e| format!("{}: cannot read: {e}", scen.display()))?;
    let empty = toml::Table::new();
    let text = apply_overrides(
        &raw,
        &scen.display().to_string(),
        &[r.overrides.as_ref().unwrap_or(&empty)],
    )?;
    if let Some(p) = &r.rubble {
        return Ok((base.join(p), text));
    }
    let dir = root.join("runs").join(&r.name).join("generate");
    let path = RunFolder::new(&dir).rubble();
    if checkpoint::exists(&path) {
        return Ok((path, text));
    }
    if stage == Stage::Punch {
        return Err(format!(
            "{}: the rubble is not generated yet ({} is missing): run the generate stage first (keelsim sweep MANIFEST --stage generate --only {})",
            r.name,
            path.display(),
            r.name
        ));
    }
    let _lock = take_case(&dir)?.map_err(|held| {
        format!(
            "{}: the generation in {}: {held}; run this sweep again when it has finished",
            r.name,
            dir.display()
        )
    })?;
    // Another sweep may have finished it between the look above and the lock.
    if checkpoint::exists(&path) {
        return Ok((path, text));
    }
    let rec = if checkpoint::exists(&RunFolder::new(&dir).checkpoint()) {
        say(&format!("{}: resuming the generation in {}", r.name, dir.display()));
        experiment::resume(&dir, ctl)
    } else {
        say(&format!("{}: generating the rubble in {}", r.name, dir.display()));
        experiment::start(&text, &scen.display().to_string(), Plan::Generate, &dir, ctl)
    }
    .map_err(|e| e.to_string())?;
    if let Some(g) = rec.generation {
        say(&format!(
            "{}: generated in {:.0} s wall ({:.1} s simulated, settled: {})",
            r.name, g.wall_time_s, g.simulated_time, g.settled
        ));
    }
    Ok((path, text))
}

/// One `--only` entry: `RUBBLE`, `RUBBLE/VARIANT`, `RUBBLE/VARIANT/MU` or
/// `RUBBLE/VARIANT/MU/ENGINE` (one case: the form `--list` prints). A long ensemble runs in
/// pieces by rubble; a finer selection lets two processes (or the tasks of a cluster's job
/// array) share one rubble's cases (each case is one folder, so two sweeps must not pick the
/// same one).
#[derive(Debug, Clone, PartialEq)]
pub struct Selection {
    pub rubble: String,
    pub variant: Option<String>,
    pub friction: Option<f64>,
    pub engine: Option<String>,
}

/// What part of an ensemble a sweep runs (`--stage`): on a cluster the rubbles are generated
/// by one job array and punched by another that waits for it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Stage {
    /// The generations the cases need, then the punches.
    All,
    /// Only the generations of the rubbles the selected cases need.
    Generate,
    /// Only punches: their rubbles must have been generated (an error names any missing).
    Punch,
}

impl Case {
    /// The `--only` entry that selects this case alone: `RUBBLE/VARIANT/MU/ENGINE`.
    pub fn selection(&self) -> String {
        format!("{}/{}/{}/{}", self.rubble, self.variant, self.friction, self.engine)
    }
}

/// The work of `stage` in a stable order, one `--only` entry per line (`keelsim sweep
/// MANIFEST --list`), so that task N of a job array runs line N: for [`Stage::Generate`]
/// the rubbles to generate (`RUBBLE`: those of the manifest's cases, or every rubble of a
/// generations-only manifest, without a saved `rubble`); otherwise every case
/// (`RUBBLE/VARIANT/MU/ENGINE`). A non-empty `only` keeps what its entries select (an
/// entry that selects nothing is refused, as in [`run_stage`]). The list does not depend on
/// what is finished.
pub fn list(manifest_path: &Path, stage: Stage, only: &[String]) -> Result<Vec<String>, String> {
    let m = Manifest::load(manifest_path)?;
    let root = manifest_path.parent().unwrap_or(Path::new("."));
    let cases = m.cases(root);
    let only = only
        .iter()
        .map(|o| Selection::parse(o, &m, &cases, manifest_path))
        .collect::<Result<Vec<_>, _>>()?;
    let selected = |c: &Case| only.is_empty() || only.iter().any(|s| s.selects(c));
    Ok(match stage {
        Stage::Generate => m
            .rubbles
            .iter()
            .filter(|r| r.rubble.is_none())
            .filter(|r| {
                if m.generations_only() {
                    only.is_empty() || only.iter().any(|s| s.rubble == r.name)
                } else {
                    cases.iter().any(|c| c.rubble == r.name && selected(c))
                }
            })
            .map(|r| r.name.clone())
            .collect(),
        Stage::All | Stage::Punch if m.generations_only() => Vec::new(),
        Stage::All | Stage::Punch => cases.iter().filter(|c| selected(c)).map(Case::selection).collect(),
    })
}

impl Selection {
    /// Parses `text` against the manifest's cases; an entry that names no case is an error
    /// that lists what it could name.
    pub fn parse(text: &str, m: &Manifest, cases: &[Case], manifest: &Path) -> Result<Self, String> {
        let at = || format!("{}: --only {text}", manifest.display());
        let mut parts = text.split('/');
        let rubble = parts.next().unwrap_or_default().to_string();
        if !m.rubbles.iter().any(|r| r.name == rubble) {
            let names: Vec<_> = m.rubbles.iter().map(|r| r.name.as_str()).collect();
            return Err(format!(
                "{}: no such rubble; the manifest lists {}",
                at(),
                names.join(", ")
            ));
        }
        let variant = parts.next().map(str::to_string);
        let friction = match parts.next() {
            None => None,
            Some(mu) => Some(mu.parse::<f64>().map_err(|_| {
                format!(
                    "{}: \"{mu}\" is not a friction (write RUBBLE/VARIANT/MU, MU like 0.3)",
                    at()
                )
            })?),
        };
        let engine = parts.next().map(str::to_string);
        if let Some(e) = engine.as_ref().filter(|e| *e != "native" && *e != "rapier") {
            return Err(format!(
                "{}: engine \"{e}\": allowed are \"native\" and \"rapier\"",
                at()
            ));
        }
        if parts.next().is_some() {
            return Err(format!(
                "{}: allowed are RUBBLE, RUBBLE/VARIANT, RUBBLE/VARIANT/MU and RUBBLE/VARIANT/MU/ENGINE",
                at()
            ));
        }
        if m.generations_only() && variant.is_some() {
            return Err(format!(
                "{}: a generations-only manifest has no cases: write RUBBLE",
                at()
            ));
        }
        let s = Selection {
            rubble,
            variant,
            friction,
            engine,
        };
        if !m.generations_only() && !cases.iter().any(|c| s.selects(c)) {
            let of_rubble: Vec<String> = cases
                .iter()
                .filter(|c| c.rubble == s.rubble)
                .map(Case::selection)
                .collect();
            return Err(format!(
                "{}: selects no case; rubble {}'s cases are {}",
                at(),
                s.rubble,
                of_rubble.join(", ")
            ));
        }
        Ok(s)
    }

    /// Whether this entry selects case `c`.
    pub fn selects(&self, c: &Case) -> bool {
        c.rubble == self.rubble
            && self.variant.as_ref().is_none_or(|v| *v == c.variant)
            && self.friction.is_none_or(|mu| mu == c.friction)
            && self.engine.as_ref().is_none_or(|e| *e == c.engine)
    }
}

/// Runs (or completes) the ensemble of `manifest_path`; returns every finished case in the
/// manifest's order. The rubbles the missing cases need are generated first, one after the
/// other (a generation uses every core); then the punches run `jobs` at a time (a native
/// punch uses every core through rayon, a rapier punch one, so two jobs pair a rapier case
/// with a native one). Each case is deterministic, so the results do not depend on `jobs`.
/// The results table and the report are rewritten after every finished case. With
/// `run_missing = false` nothing is run: the table and report of what is finished are written.
/// A non-empty `only` restricts what is run to the cases those entries select (`Selection`:
/// a rubble, one of its variants, or one case; to run a long ensemble in pieces); the table
/// and report still cover every finished case.
pub fn run(
    manifest_path: &Path,
    ctl: &Control,
    run_missing: bool,
    jobs: usize,
    only: &[String],
) -> Result<Vec<Finished>, String> {
    run_stage(manifest_path, ctl, run_missing, jobs, only, Stage::All)
}

/// [`run`] of one [`Stage`]: `Generate` makes the rubbles the selected missing cases need and
/// stops (no table, no report); `Punch` runs the cases on rubbles generated before.
pub fn run_stage(
    manifest_path: &Path,
    ctl: &Control,
    run_missing: bool,
    jobs: usize,
    only: &[String],
    stage: Stage,
) -> Result<Vec<Finished>, String> {
    let m = Manifest::load(manifest_path)?;
    let base = manifest_path.parent().unwrap_or(Path::new(".")).to_path_buf();
    let root = base.clone();
    let command = manifest_path.display().to_string();
    let cases = m.cases(&root);
    let only = only
        .iter()
        .map(|o| Selection::parse(o, &m, &cases, manifest_path))
        .collect::<Result<Vec<_>, _>>()?;
    if m.generations_only() && stage == Stage::Punch {
        say(&format!("{}: a generations-only manifest has no punches", m.name));
        return Ok(Vec::new());
    }
    if m.generations_only() {
        let rubbles: Vec<String> = only.iter().map(|s| s.rubble.clone()).collect();
        let done = rubbles_report::run(&m, &base, ctl, run_missing, &rubbles, &command)?;
        say(&format!(
            "{}: {} of {} rubbles generated",
            m.name,
            done.len(),
            m.rubbles.len()
        ));
        return Ok(Vec::new());
    }
    say(&format!("{}: {} cases", m.name, cases.len()));
    let variants = m.variants();
    let read_summary = |c: &Case| -> Result<Summary, String> {
        let done = RunFolder::new(&c.dir).summary();
        serde_json::from_str(&std::fs::read_to_string(&done).map_err(|e| e.to_string())?)
            .map_err(|e| format!("{}: {e}", done.display()))
    };
    let rubble_entry = |c: &Case| {
        m.rubbles
            .iter()
            .find(|r| r.name == c.rubble)
            .expect("case of a listed rubble")
    };

    let finished_on_disk = || -> Result<Vec<Finished>, String> {
        cases
            .iter()
            .filter(|c| RunFolder::new(&c.dir).summary().exists())
            .map(|c| {
                Ok(Finished {
                    case: c.clone(),
                    summary: read_summary(c)?,
                })
            })
            .collect()
    };
    // The table and the report are written from what the run folders hold, read under the
    // results lock: another sweep may finish cases of the same manifest meanwhile, and the
    // last writer must list them all.
    let write_all = || -> Result<Vec<Finished>, String> {
        let _writing = results_lock(&root, &m)?;
        let finished = finished_on_disk()?;
        let finished = &finished[..];
        write_results(&root.join(format!("{}_results.csv", m.name)), finished)?;
        match m.report.as_str() {
            "crosscheck" => crosscheck_report::write(&root, &m, finished, &command),
            "table2" => table2_report::write(&root, &m, finished, &command),
            "study" => study_report::write(&root, &m, finished, &command),
            "tradeoff" => tradeoff_report::write(&root, &m, finished, &command),
            "sensitivity" => sensitivity_report::write(&root, &m, finished, &command),
            "kernel" => kernel_report::write(&root, &m, finished, &command),
            "cohesion" => cohesion_report::write(&root, &m, finished, &command),
            "porosity_strength" => porosity_strength_report::write(&root, &m, finished, &command),
            _ => Ok(()),
        }?;
        Ok(finished.to_vec())
    };
    let missing: Vec<usize> = (0..cases.len())
        .filter(|&i| {
            let c = &cases[i];
            run_missing
                && !RunFolder::new(&c.dir).summary().exists()
                && (only.is_empty() || only.iter().any(|s| s.selects(c)))
        })
        .collect();
    // 1. The rubbles, one after the other.
    let mut rubbles: std::collections::BTreeMap<String, (PathBuf, String)> = Default::default();
    for &i in &missing {
        let r = rubble_entry(&cases[i]);
        if !rubbles.contains_key(&r.name) {
            rubbles.insert(r.name.clone(), rubble_of(r, &base, &root, ctl, stage)?);
        }
    }
    if stage == Stage::Generate {
        say(&format!("{}: {} rubbles ready", m.name, rubbles.len()));
        return Ok(Vec::new());
    }
    // 2. The punches, `jobs` at a time. A case that fails (an unstable variant, say) is
    // reported, the others go on, and the sweep fails at the end naming it.
    let failed: std::sync::Mutex<Vec<String>> = std::sync::Mutex::new(Vec::new());
    let run_case = |i: usize| -> Result<(), String> {
        let c = &cases[i];
        let r = rubble_entry(c);
        let (rubble, text) = &rubbles[&r.name];
        let v = variants
            .iter()
            .find(|v| v.name == c.variant)
            .expect("case of a listed variant");
        let empty = toml::Table::new();
        let text = apply_overrides(
            text,
            &format!("{} ({})", r.scenario.display(), r.name),
            &[v.overrides.as_ref().unwrap_or(&empty)],
        )?;
        let plan = match c.engine.as_str() {
            "rapier" => Plan::Crosscheck {
                rubble: rubble.clone(),
                friction: Some(c.friction),
            },
            _ => Plan::Punch {
                rubble: rubble.clone(),
                friction: Some(c.friction),
            },
        };
        let _lock = match take_case(&c.dir)? {
            Ok(lock) => lock,
            Err(held) => {
                say(&format!("case {}: skipped: {held}", c.dir.display()));
                return Ok(());
            }
        };
        // Another sweep may have finished it since this one looked.
        if RunFolder::new(&c.dir).summary().exists() {
            return Ok(());
        }
        say(&format!(
            "case {}/{}: {} {} {} μ = {} → {}",
            i + 1,
            cases.len(),
            c.rubble,
            c.engine,
            c.variant,
            c.friction,
            c.dir.display()
        ));
        let resumable = checkpoint::exists(&RunFolder::new(&c.dir).checkpoint()) && c.engine == "native";
        let outcome = if resumable {
            experiment::resume(&c.dir, ctl)
        } else {
            if let Some(donor) = reuse_settle(c, &text, rubble, &cases)? {
                say(&format!(
                    "case {}: the rubble re-settles as in {} (same saved rubble, settle μ and scenario apart from [punch]); its re-settled rubble is copied from there",
                    c.dir.display(),
                    donor.display()
                ));
            }
            let name = format!("{} ({})", r.scenario.display(), c.variant);
            experiment::start(&text, &name, plan, &c.dir, ctl)
        };
        match outcome {
            // An interruption stops the sweep (its state is saved); any other failure of a
            // case (an unstable variant, say) is reported and the others go on.
            Err(
                e @ experiment::ExperimentError::Phase(
                    crate::experiment::phase::PhaseError::Interrupted { .. }
                    | crate::experiment::phase::PhaseError::Stopped { .. },
                ),
            ) => Err(format!(
                "case {}: {e} (or run the same sweep again: it resumes this case and goes on with the rest)",
                c.dir.display()
            )),
            Err(e) => {
                say(&format!(
                    "case {} failed, going on with the others: {e}",
                    c.dir.display()
                ));
                failed.lock().unwrap().push(c.dir.display().to_string());
                Ok(())
            }
            Ok(_) => crate::report::analyse(&c.dir)
                .map(|_| ())
                .map_err(|e| format!("{}: {e}", c.dir.display())),
        }
    };
    let next = std::sync::atomic::AtomicUsize::new(0);
    let failure: std::sync::Mutex<Option<String>> = std::sync::Mutex::new(None);
    std::thread::scope(|scope| {
        for _ in 0..jobs.clamp(1, missing.len().max(1)) {
            scope.spawn(|| loop {
                let k = next.fetch_add(1, std::sync::atomic::Ordering::SeqCst);
                if k >= missing.len() || failure.lock().unwrap().is_some() {
                    break;
                }
                let i = missing[k];
                let result = run_case(i).and_then(|()| write_all().map(drop));
                if let Err(e) = result {
                    failure.lock().unwrap().get_or_insert(e);
                    // Stop the other jobs at their next checkpoint.
                    ctl.interrupt.store(true, std::sync::atomic::Ordering::SeqCst);
                    break;
                }
            });
        }
    });
    if let Some(e) = failure.into_inner().unwrap() {
        return Err(e);
    }
    let finished = write_all()?;
    let failed = failed.into_inner().unwrap();
    if !failed.is_empty() {
        return Err(format!(
            "{} of the {} cases run failed (their messages are above; the results table and the report cover the {} finished cases): {}",
            failed.len(),
            missing.len(),
            finished.len(),
            failed.join(", ")
        ));
    }
    Ok(finished)
}

/// The lock under which the results table and the report of manifest `m` are written, by
/// one process at a time (`<name>.lock` beside the manifest); waits while another holds it.
pub fn results_lock(root: &Path, m: &Manifest) -> Result<Lease, String> {
    Lease::wait(&root.join(format!("{}.lock", m.name)), say)
}

/// Simulated duration of a punch (s).
pub fn punch_simulated_s(s: &Summary) -> f64 {
    s.punch.as_ref().map_or(0.0, |p| p.steps as f64 * s.dt_s)
}

/// `results.csv`: one row per finished case.
pub fn write_results(path: &Path, rows: &[Finished]) -> Result<(), String> {
    // Built in memory and written whole: another sweep may read the table at any moment.
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record([
        "rubble",
        "engine",
        "variant",
        "friction",
        "blocks",
        "dt_s",
        "f_max_n",
        "plateau_reached",
        "h_m",
        "h_delta0_m",
        "porosity",
        "tau_delta0_pa",
        "punch_steps",
        "punch_simulated_s",
        "punch_wall_s",
        "wall_s_per_simulated_s",
        "fixed_blocks",
        "element_pair_tests",
    ])
    .map_err(|e| e.to_string())?;
    let opt = |v: Option<f64>| v.map_or(String::new(), |x| x.to_string());
    for f in rows {
        let s = &f.summary;
        let (steps, wall) = s.punch.as_ref().map_or((0, 0.0), |p| (p.steps, p.wall_time_s));
        let sim = punch_simulated_s(s);
        w.write_record([
            f.case.rubble.clone(),
            f.case.engine.clone(),
            f.case.variant.clone(),
            f.case.friction.to_string(),
            s.blocks.to_string(),
            s.dt_s.to_string(),
            opt(s.f_max_n),
            s.plateau_reached.map_or(String::new(), |b| b.to_string()),
            s.h_m.to_string(),
            s.h_delta0_m.to_string(),
            s.porosity.to_string(),
            opt(s.tau_delta0_pa),
            steps.to_string(),
            sim.to_string(),
            wall.to_string(),
            if sim > 0.0 {
                (wall / sim).to_string()
            } else {
                String::new()
            },
            s.punch.as_ref().map_or(0, |p| p.fixed_blocks).to_string(),
            s.punch.as_ref().map_or(0, |p| p.element_pair_tests).to_string(),
        ])
        .map_err(|e| e.to_string())?;
    }
    let bytes = w.into_inner().map_err(|e| format!("{}: {e}", path.display()))?;
    crate::checkpoint::write_file_whole(path, bytes)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn signed_keeps_the_sign_and_never_prints_negative_zero() {
        assert_eq!(signed(-0.4, 0), "+0");
        assert_eq!(signed(-0.6, 0), "-1");
        assert_eq!(signed(-0.00004, 4), "+0.0000");
        assert_eq!(signed(0.01234, 4), "+0.0123");
        assert_eq!(signed(-12.5, 1), "-12.5");
    }

    #[test]
    fn percent_is_signed_with_one_decimal_and_no_negative_zero() {
        assert_eq!(percent(Some(0.0123)), "+1.2 %");
        assert_eq!(percent(Some(-0.0456)), "-4.6 %");
        assert_eq!(percent(Some(-0.0003)), "+0.0 %");
        assert_eq!(percent(Some(0.0)), "+0.0 %");
        assert_eq!(percent(None), "–");
        assert_eq!(percent(Some(f64::NAN)), "–");
    }

    #[test]
    fn overrides_replace_nested_keys_and_keep_the_rest() {
        let text = "name = \"a\"\n[rubble]\nseed = 1\nblocks = 10\n[punch]\nfriction = 0.3\n";
        let o: toml::Table = toml::from_str("rubble = { seed = 2 }\nrapier = { substeps = 16 }").unwrap();
        let t: toml::Table = toml::from_str(&apply_overrides(text, "a.toml", &[&o]).unwrap()).unwrap();
        assert_eq!(t["rubble"]["seed"].as_integer(), Some(2));
        assert_eq!(t["rubble"]["blocks"].as_integer(), Some(10));
        assert_eq!(t["punch"]["friction"].as_float(), Some(0.3));
        assert_eq!(t["rapier"]["substeps"].as_integer(), Some(16));
        assert_eq!(apply_overrides(text, "a.toml", &[&toml::Table::new()]).unwrap(), text);
    }

    #[test]
    fn a_bad_manifest_is_refused_naming_the_file_and_the_value() {
        let dir = std::env::temp_dir().join(format!("keelsim_manifest_{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let p = dir.join("m.toml");
        let base = "name = \"m\"\nfrictions = [0.3]\n[[rubbles]]\nname = \"r\"\nscenario = \"s.toml\"\n";
        for (extra, want) in [
            ("engines = [\"bullet\"]\n", "engine \"bullet\""),
            ("report = \"table9\"\n", "report = \"table9\""),
        ] {
            std::fs::write(&p, format!("{extra}{base}")).unwrap();
            let e = Manifest::load(&p).unwrap_err();
            assert!(e.contains("m.toml") && e.contains(want), "{e}");
        }
        std::fs::write(&p, base.replace("[0.3]", "[3.0]")).unwrap();
        assert!(Manifest::load(&p).unwrap_err().contains("friction 3"));
        std::fs::write(&p, format!("{base}[[variants]]\nname = \"v\"\nrubbles = [\"nope\"]\n")).unwrap();
        assert!(Manifest::load(&p).unwrap_err().contains("no rubble named \"nope\""));
        // A control is for the tradeoff report, and is not its reference.
        for (report, variant, want) in [
            ("table2", "v", "variant v: control = true: allowed only with"),
            ("tradeoff", "base", "the reference variant cannot be a control"),
        ] {
            let text = format!("report = \"{report}\"\n{base}[[variants]]\nname = \"{variant}\"\ncontrol = true\n");
            std::fs::write(&p, text).unwrap();
            let e = Manifest::load(&p).unwrap_err();
            assert!(e.contains(want), "{e}");
        }
        let _ = std::fs::remove_dir_all(&dir);
    }
}
