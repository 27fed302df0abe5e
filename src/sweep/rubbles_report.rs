//! The rubble report (`report = "rubbles"`): generations only, no punch. Every rubble of the
//! manifest is generated (or its finished generation kept) and tabulated with its keel: h,
//! h_δ0, porosity, and the generation's steps and wall time. Rubbles are grouped by how they
//! formed (Δt and s while the rubble forms, the release's placement tries); each group gets
//! its mean and spread over seeds, and each later group its seed-by-seed change from the
//! earlier group it differs from least, so that a change of how rubbles form can be set
//! against the scatter between random rubbles. A `report = "porosity"` manifest runs the
//! same way and writes `porosity_report`'s report instead.

use super::{mean_pm, Manifest, RubbleEntry};
use crate::analysis::keel::KeelGeometry;
use crate::experiment::run_folder::RunFolder;
use crate::experiment::GenerationOutcome;
use crate::scenario::Scenario;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// One generated rubble.
#[derive(Clone, Debug)]
pub struct Generated {
    pub name: String,
    pub seed: Option<u64>,
    /// Time step and penalty while the rubble formed (s, N/m²).
    pub dt_s: f64,
    pub penalty_n_m2: f64,
    /// Placement tries of the release layout (`rubble.release_tries`).
    pub release_tries: u32,
    pub generation: GenerationOutcome,
    /// The compaction to `rubble.target_porosity`, if the rubble had one.
    pub compaction: Option<crate::experiment::compaction::Compaction>,
    pub keel: KeelGeometry,
    /// Every key of the scenario the rubble formed with, dotted (`rubble.release_speed_m_s`)
    /// with its value as TOML writes it, but `name`, `rubble.seed` and the tables that do not
    /// act on a generation (`[punch]`, `[rapier]`, `[bonds]`): rubbles with equal settings
    /// differ only in their random draws.
    pub settings: Vec<(String, String)>,
}

/// The keys of a TOML table, dotted, with their values as TOML writes them.
fn flatten(prefix: &str, t: &toml::Table, out: &mut Vec<(String, String)>) {
    for (k, v) in t {
        let key = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        match v {
            toml::Value::Table(sub) => flatten(&key, sub, out),
            other => out.push((key, other.to_string())),
        }
    }
}

/// The folder a rubble entry is generated in (for a given rubble, the folder it was saved in).
pub fn generate_dir(root: &Path, r: &RubbleEntry) -> PathBuf {
    match r
        .rubble
        .as_ref()
        .and_then(|p| root.join(p).parent().map(Path::to_path_buf))
    {
        Some(dir) => dir,
        None => root.join("runs").join(&r.name).join("generate"),
    }
}

/// Reads a finished generation folder; None if it has not finished.
pub(crate) fn read(dir: &Path, name: &str) -> Result<Option<Generated>, String> {
    let path = RunFolder::new(dir).record();
    if !crate::checkpoint::exists(&RunFolder::new(dir).rubble()) || !path.exists() {
        return Ok(None);
    }
    let rec: crate::experiment::ExperimentRecord =
        serde_json::from_str(&std::fs::read_to_string(&path).map_err(|e| e.to_string())?)
            .map_err(|e| format!("{}: {e}", path.display()))?;
    let Some(generation) = rec.generation else {
        return Ok(None);
    };
    let keel = match rec.keel {
        Some(k) => k,
        None => crate::report::analyse_rubble(dir)?,
    };
    let scen = RunFolder::new(dir).scenario();
    let text = std::fs::read_to_string(&scen).map_err(|e| format!("{}: {e}", scen.display()))?;
    let sc = Scenario::parse(&text, &scen.display().to_string()).map_err(|e| e.to_string())?;
    let table: toml::Table = toml::from_str(&text).map_err(|e| format!("{}: {e}", scen.display()))?;
    let mut settings = Vec::new();
    flatten("", &table, &mut settings);
    settings.retain(|(k, _)| {
        k != "name" && k != "rubble.seed" && !["punch.", "rapier.", "bonds."].iter().any(|p| k.starts_with(p))
    });
    let d = crate::dynamics::Numerics::default();
    let rubble = sc.rubble.as_ref();
    Ok(Some(Generated {
        name: name.to_string(),
        seed: rubble.and_then(|r| r.seed),
        dt_s: rubble.and_then(|r| r.dt_s).or(sc.numerics.dt_s).unwrap_or(d.dt),
        penalty_n_m2: rubble
            .and_then(|r| r.penalty_n_m2)
            .or(sc.numerics.penalty_n_m2)
            .unwrap_or(d.penalty),
        release_tries: rubble
            .and_then(|r| r.release_tries)
            .unwrap_or(crate::scene::rubble::DEFAULT_RELEASE_TRIES),
        generation,
        compaction: rec.compaction,
        keel,
        settings,
    }))
}

/// How a rubble formed: Δt (s), penalty (N/m²) and release tries.
type Formation = (f64, f64, u32);

/// Generates what is missing (unless `run_missing` is false; with a non-empty `only`, just
/// those rubbles) and writes `<root>/<name>.md` and `<root>/<name>_results.csv`.
pub fn run(
    m: &Manifest,
    base: &Path,
    ctl: &crate::experiment::phase::Control,
    run_missing: bool,
    only: &[String],
    command_manifest: &str,
) -> Result<Vec<Generated>, String> {
    let mut done = Vec::new();
    for r in &m.rubbles {
        let dir = generate_dir(base, r);
        if run_missing && (only.is_empty() || only.contains(&r.name)) && read(&dir, &r.name)?.is_none() {
            super::rubble_of(r, base, base, ctl, super::Stage::All)?;
        }
        if let Some(g) = read(&dir, &r.name)? {
            done.push(g);
        }
        let _writing = super::results_lock(base, m)?;
        write_results(base, m, &done)?;
        match m.report.as_str() {
            "porosity" => super::porosity_report::write(base, m, &done, command_manifest),
            _ => write(base, m, &done, command_manifest),
        }?;
    }
    Ok(done)
}

/// `<root>/<name>_results.csv`: one row per generated rubble.
fn write_results(root: &Path, m: &Manifest, rows: &[Generated]) -> Result<(), String> {
    let csv_path = root.join(format!("{}_results.csv", m.name));
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record([
        "rubble",
        "seed",
        "generation_dt_s",
        "generation_penalty_n_m2",
        "release_tries",
        "blocks",
        "simulated_s",
        "steps",
        "wall_s",
        "settled",
        "final_rms_speed_m_s",
        "h_m",
        "h_delta0_m",
        "porosity",
    ])
    .map_err(|e| e.to_string())?;
    for g in rows {
        w.write_record([
            g.name.clone(),
            g.seed.map_or(String::new(), |s| s.to_string()),
            g.dt_s.to_string(),
            g.penalty_n_m2.to_string(),
            g.release_tries.to_string(),
            g.keel.blocks.to_string(),
            g.generation.simulated_time.to_string(),
            g.generation.steps.to_string(),
            g.generation.wall_time_s.to_string(),
            g.generation.settled.to_string(),
            g.generation.final_rms_speed.to_string(),
            g.keel.h_m.to_string(),
            g.keel.h_delta0_m.to_string(),
            g.keel.porosity.to_string(),
        ])
        .map_err(|e| e.to_string())?;
    }
    let bytes = w.into_inner().map_err(|e| format!("{}: {e}", csv_path.display()))?;
    crate::checkpoint::write_file_whole(&csv_path, bytes)
}

fn write(root: &Path, m: &Manifest, rows: &[Generated], command_manifest: &str) -> Result<(), String> {
    let mut md = String::new();
    let _ = writeln!(md, "# Generated rubbles\n");
    let _ = writeln!(
        md,
        "Generated by `keelsim sweep {command_manifest}` (generations only, no punch); raw \
         numbers in `{}_results.csv`. Keel by the method §4 rules (`keelsim::analysis`): h the \
         mean keel thickness, h_δ0 the mean thickness under the indenter, η the porosity. \
         Wall time on this shared 2-core machine.\n",
        m.name
    );
    let _ = writeln!(
        md,
        "| rubble | seed | Δt while forming (s) | s while forming (N/m²) | release tries | blocks | simulated (s) | steps | wall (min) | h (m) | h_δ0 (m) | η |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|---|---|---|");
    for g in rows {
        let _ = writeln!(
            md,
            "| {} | {} | {:e} | {:e} | {} | {} | {:.1} | {} | {:.1} | {:.3} | {:.3} | {:.3} |",
            g.name,
            g.seed.map_or("–".into(), |s| s.to_string()),
            g.dt_s,
            g.penalty_n_m2,
            g.release_tries,
            g.keel.blocks,
            g.generation.simulated_time,
            g.generation.steps,
            g.generation.wall_time_s / 60.0,
            g.keel.h_m,
            g.keel.h_delta0_m,
            g.keel.porosity
        );
    }

    // Groups by how the rubble formed, in order of first appearance.
    let mut groups: Vec<(Formation, Vec<&Generated>)> = Vec::new();
    for g in rows {
        let key = (g.dt_s, g.penalty_n_m2, g.release_tries);
        match groups.iter_mut().find(|(k, _)| *k == key) {
            Some((_, v)) => v.push(g),
            None => groups.push((key, vec![g])),
        }
    }
    let _ = writeln!(md, "\n## By generation numerics and release\n");
    let _ = writeln!(
        md,
        "Mean ± sample standard deviation over the seeds of each group; the cost is the \
         generation's steps (machine-independent) and wall time.\n"
    );
    let _ = writeln!(
        md,
        "| Δt (s) | s (N/m²) | release tries | rubbles | h (m) | h_δ0 (m) | η | steps | wall (min) |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|");
    for ((dt, s, tries), v) in &groups {
        let col = |f: &dyn Fn(&Generated) -> f64| v.iter().map(|g| f(g)).collect::<Vec<_>>();
        let _ = writeln!(
            md,
            "| {dt:e} | {s:e} | {tries} | {} | {} | {} | {} | {} | {} |",
            v.len(),
            mean_pm(&col(&|g| g.keel.h_m), 3),
            mean_pm(&col(&|g| g.keel.h_delta0_m), 3),
            mean_pm(&col(&|g| g.keel.porosity), 3),
            mean_pm(&col(&|g| g.generation.steps as f64), 0),
            mean_pm(&col(&|g| g.generation.wall_time_s / 60.0), 1),
        );
    }
    // Each later group against the earlier one it differs from in the fewest settings (the
    // first of those), so that one change is measured at a time where the manifest has it.
    let differences =
        |a: &Formation, b: &Formation| usize::from(a.0 != b.0) + usize::from(a.1 != b.1) + usize::from(a.2 != b.2);
    for (i, (key, v)) in groups.iter().enumerate().skip(1) {
        // groups[..i] is never empty here (i ≥ 1).
        let Some((base, first)) = groups[..i].iter().min_by_key(|(k, _)| differences(k, key)) else {
            continue;
        };
        let ((dt, s, tries), (dt0, s0, tries0)) = (key, base);
        let pairs: Vec<(&Generated, &Generated)> = v
            .iter()
            .filter_map(|g| {
                let seed = g.seed?;
                first.iter().find(|f| f.seed == Some(seed)).map(|f| (*f, *g))
            })
            .collect();
        if pairs.is_empty() {
            continue;
        }
        let percent_change = |f: &dyn Fn(&Generated) -> f64| {
            pairs
                .iter()
                .map(|(a, b)| 100.0 * (f(b) / f(a) - 1.0))
                .collect::<Vec<_>>()
        };
        let diff = |f: &dyn Fn(&Generated) -> f64| pairs.iter().map(|(a, b)| f(b) - f(a)).collect::<Vec<_>>();
        let _ = writeln!(
            md,
            "\nΔt = {dt:e} s, s = {s:e} N/m², {tries} release tries against Δt = {dt0:e} s, \
             s = {s0:e} N/m², {tries0} tries, seed by seed ({} {}; mean ± sd of the change): h {} %, h_δ0 {} %, η {} (absolute), \
             steps {} %.",
            pairs.len(),
            if pairs.len() == 1 { "seed" } else { "seeds" },
            mean_pm(&percent_change(&|g| g.keel.h_m), 1),
            mean_pm(&percent_change(&|g| g.keel.h_delta0_m), 1),
            mean_pm(&diff(&|g| g.keel.porosity), 3),
            mean_pm(&percent_change(&|g| g.generation.steps as f64), 0),
        );
    }
    crate::checkpoint::write_file_whole(&root.join(format!("{}.md", m.name)), md)
}
