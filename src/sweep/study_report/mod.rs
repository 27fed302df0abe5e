//! The study report (`report = "study"`): the reference's whole study at full scale, from one
//! ensemble of rubbles punched at several μ (a paired design: the same rubbles at every μ).
//!
//! - **The rubbles**: how each formed, its keel, the porosity range over them, and a
//!   least-squares plane of η on keel depth and release speed.
//! - **Table 2**: τ̄_δ0 per μ with its spread and 95 % confidence interval against the
//!   reference, and the rise of τ_δ0 from one μ to the next as paired differences.
//! - **Strength against keel depth and porosity** (the reference's Figs. 8, 9, 11): F_MAX and
//!   τ_δ0 against h_δ0 with the cone buoyancy F_α, τ_δ0 against η with a least-squares line
//!   and R² per μ, for all rubbles and the mixed ones alone; homogeneous rubbles (all blocks
//!   equal, `rubble.uniform`) are drawn as hollow markers.
//! - **Deformation** (Figs. 16–18): over the configurations punched farthest, the mean
//!   keel-bottom profile v̄_b(r) at several δ, the mean compaction (v̄_b − δ)/h_δ0 and the
//!   failure angle α_t against δ, with their spread; the δ at which F first reaches F_MAX.
//! - **The start of the failure**: the signed α_t every 10 mm of δ from the runs that kept a
//!   fine keel-bottom record, mean per μ with the runs defining it.
//! - **Penalty study**: rubbles punched with another penalty s (variants that set
//!   `numerics.penalty_n_m2`) beside their base runs: τ_δ0 at each s and its change from one s to the
//!   next, against the spread of τ_δ0 between configurations at one s.
//!
//! Runs of different travel are compared on the travel all of them reached: F_MAX (and
//! τ_δ0) are taken by the run's own plateau rule over δ ≤ that common travel, from its force
//! record. Every number is read from the sweep's run folders.
//!
//! One file per section, in the order above (`rubbles`, `table2`, `strength`, `deformation`,
//! `failure_start`, `penalty`); the runs table, the readers of the run folders and the text helpers shared by
//! the sections live here.

mod deformation;
mod failure_start;
mod penalty;
mod rubbles;
pub(crate) mod strength;
mod table2;

use super::{mean_pm, percent, Finished, Manifest};
use crate::analysis;
use crate::scene::rubble::RubbleSpec;
use crate::stats::mean_sd_ci;
use crate::sweep::table2_report::{self as t2, kpa, plural};
use std::fmt::Write as _;
use std::path::Path;

/// One finished native run as the study reads it.
struct Run {
    /// The run with F_MAX, its plateau and τ_δ0 taken over the common travel.
    common: Finished,
    /// F_MAX over the run's whole travel (N).
    f_max_own: Option<f64>,
    /// The largest δ of its force record (m).
    reached_m: f64,
    /// The first δ at which the smoothed force reaches the run's own F_MAX (m).
    delta_at_f_max_m: Option<f64>,
    /// Its rubble's generation settings (seed, block shapes, release velocities), when the
    /// run's scenario has a `[rubble]`.
    spec: Option<RubbleSpec>,
}

impl Run {
    fn homogeneous(&self) -> bool {
        self.spec.as_ref().is_some_and(|s| s.uniform)
    }
    fn rubble(&self) -> &str {
        &self.common.case.rubble
    }
    fn mu(&self) -> f64 {
        self.common.case.friction
    }
    fn tau(&self) -> Option<f64> {
        self.common.summary.tau_delta0_pa
    }
}

/// Whether manifest variant `variant` sets its own penalty (`numerics.penalty_n_m2` in its
/// overrides): its runs make the penalty study, beside the base runs of the same rubbles.
fn sets_penalty(m: &Manifest, variant: &str) -> bool {
    m.variants.iter().any(|v| {
        v.name == variant
            && v.name != "base"
            && v.overrides
                .as_ref()
                .and_then(|o| o.get("numerics"))
                .and_then(|n| n.get("penalty_n_m2"))
                .is_some()
    })
}

/// The generation settings of the scenario a run was made from.
fn spec_of(s: &crate::report::Summary) -> Option<RubbleSpec> {
    let sc = crate::scenario::Scenario::parse(&s.inputs, &s.scenario).ok()?;
    let physics = sc.physics(&s.scenario).ok()?;
    Some(sc.generation(&s.scenario, &physics).ok()??.0)
}

/// The force record of finished run `f`: δ (m) and F (N).
fn read_run(f: &Finished) -> Result<(Vec<f64>, Vec<f64>), String> {
    crate::report::read_force(&f.case.dir).map_err(|e| format!("{}: {e}", f.case.dir.display()))
}

/// `f` with F_MAX, its plateau and τ_δ0 taken by its plateau rule over the force record up to
/// δ = `window_m` (`d`, `force`: the whole record). A run that ends there keeps its own values.
fn over_window(f: &Finished, d: &[f64], force: &[f64], window_m: f64) -> Finished {
    let k = d.iter().take_while(|&&x| x <= window_m + 1e-9).count();
    let mut out = f.clone();
    let s = &mut out.summary;
    let p = analysis::plateau(&d[..k], &force[..k], &s.plateau_rule);
    s.f_max_n = p.map(|p| p.f_max);
    s.plateau_start_m = p.map(|p| p.start);
    s.plateau_end_m = p.map(|p| p.end);
    s.plateau_reached = p.map(|p| p.reached);
    s.tau_delta0_pa = p.map(|p| analysis::tau_delta0(p.f_max, s.indenter_diameter_m, s.h_delta0_m));
    out
}

/// A signed percentage with its 95 % confidence interval and the number of values behind it.
fn percent_ci(v: &[f64]) -> String {
    let (m, sd, ci) = mean_sd_ci(v);
    if !m.is_finite() {
        return "–".into();
    }
    if !ci.is_finite() {
        return format!("{} (1 value)", percent(Some(m)));
    }
    format!(
        "{} (sd {:.1} points, 95 % CI {} … {}, {} values)",
        percent(Some(m)),
        100.0 * sd,
        percent(Some(m - ci)),
        percent(Some(m + ci)),
        v.len()
    )
}

pub(crate) fn write_svg(
    root: &Path,
    m: &Manifest,
    md: &mut String,
    tag: &str,
    svg: Result<String, String>,
) -> Result<(), String> {
    let file = format!("{}_{tag}.svg", m.name);
    std::fs::write(root.join(&file), svg?).map_err(|e| format!("{}: {e}", root.join(&file).display()))?;
    let _ = writeln!(md, "![{tag}]({file})\n");
    Ok(())
}

/// Writes `<root>/<name>.md` and its pictures.
pub fn write(root: &Path, m: &Manifest, rows: &[Finished], command_manifest: &str) -> Result<(), String> {
    let native: Vec<&Finished> = rows.iter().filter(|f| f.case.engine == "native").collect();
    let is_penalty = |f: &Finished| sets_penalty(m, &f.case.variant);
    let records: Vec<(&Finished, Vec<f64>, Vec<f64>)> = native
        .iter()
        .filter(|f| f.case.variant == "base" || is_penalty(f))
        .map(|f| read_run(f).map(|(d, force)| (*f, d, force)))
        .collect::<Result<_, _>>()?;
    let window_m = records
        .iter()
        .filter_map(|r| r.1.last().copied())
        .fold(f64::INFINITY, f64::min);
    let runs: Vec<Run> = records
        .iter()
        .map(|(f, d, force)| Run {
            common: over_window(f, d, force, window_m),
            f_max_own: f.summary.f_max_n,
            reached_m: d.last().copied().unwrap_or(0.0),
            delta_at_f_max_m: f
                .summary
                .f_max_n
                .and_then(|level| analysis::delta_at_level(d, force, &f.summary.plateau_rule, level)),
            spec: spec_of(&f.summary),
        })
        .collect();
    let base: Vec<&Run> = runs.iter().filter(|r| r.common.case.variant == "base").collect();
    let mut mus: Vec<f64> = base.iter().map(|r| r.mu()).collect();
    mus.sort_by(f64::total_cmp);
    mus.dedup();

    let mut md = String::new();
    let _ = writeln!(md, "# The reference's whole study\n");
    let rubbles_run: std::collections::BTreeSet<&str> = base.iter().map(|r| r.rubble()).collect();
    let _ = writeln!(
        md,
        "Generated by `keelsim sweep {command_manifest}` from the run folders listed in \
         `{}_results.csv`: {} run{} on {} of the manifest's {} rubbles (variant base), and {} \
         run{} of the penalty study. τ_δ0 = F_MAX / (π d h_δ0) per run (method §4). Every run \
         is compared on the travel all of them reached, δ ≤ {:.0} mm: F_MAX is the run's \
         plateau rule applied to its force record up to there (a run that ends there keeps \
         its own F_MAX). Means come with their sample standard deviation (sd) and the 95 % \
         confidence interval of the mean (Student's t, n − 1 degrees of freedom); the \
         coefficients of a least-squares fit with theirs (Student's t, n − p for p \
         coefficients).\n",
        m.name,
        base.len(),
        plural(base.len()),
        rubbles_run.len(),
        m.rubbles.len(),
        runs.len() - base.len(),
        plural(runs.len() - base.len()),
        window_m * 1e3
    );
    let glance_at = md.len();
    rubbles::section(&mut md, m, &base);
    let mut glance = table2::section(&mut md, &mus, &base);
    strength::section(&mut md, root, m, &mus, &base)?;
    deformation::section(&mut md, root, m, &mus, &base)?;
    let unpenalised: Vec<&Finished> = native.iter().copied().filter(|f| !is_penalty(f)).collect();
    failure_start::section(&mut md, root, m, &unpenalised)?;
    glance.extend(penalty::section(&mut md, &runs));
    if !glance.is_empty() {
        let list: String = glance.iter().map(|l| format!("- {l}\n")).collect();
        md.insert_str(glance_at, &format!("## At a glance\n\n{list}\n"));
    }
    runs_section(&mut md, m, &runs, window_m);
    let all: Vec<&Finished> = records.iter().map(|r| r.0).collect();
    t2::compute_section(&mut md, root, m, &all);
    crate::checkpoint::write_file_whole(&root.join(format!("{}.md", m.name)), md)
}

/// Every run of the study with its common-travel and whole-travel F_MAX.
fn runs_section(md: &mut String, m: &Manifest, runs: &[Run], window_m: f64) {
    let _ = writeln!(md, "## The runs\n");
    let _ = writeln!(
        md,
        "| rubble | variant | μ | s (N/m²) | Δt (s) | travel (mm) | blocks | h_δ0 (m) | η | F_MAX to {:.0} mm (kN) | plateau reached | τ_δ0 (kPa) | F_MAX whole travel (kN) |",
        window_m * 1e3
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    let order = |r: &Run| m.rubbles.iter().position(|x| x.name == r.rubble());
    let mut sorted: Vec<&Run> = runs.iter().collect();
    sorted.sort_by(|a, b| {
        (
            order(a),
            a.common.case.variant != "base",
            a.mu(),
            a.common.summary.penalty_n_m2,
        )
            .partial_cmp(&(
                order(b),
                b.common.case.variant != "base",
                b.mu(),
                b.common.summary.penalty_n_m2,
            ))
            .unwrap_or(std::cmp::Ordering::Equal)
    });
    for r in sorted {
        let s = &r.common.summary;
        let _ = writeln!(
            md,
            "| {} | {} | {} | {:.0e} | {:.0e} | {:.0} | {} | {:.2} | {:.3} | {} | {} | {} | {} |",
            r.rubble(),
            r.common.case.variant,
            r.mu(),
            s.penalty_n_m2,
            s.dt_s,
            r.reached_m * 1e3,
            s.blocks,
            s.h_delta0_m,
            s.porosity,
            s.f_max_n.map_or("–".into(), |f| format!("{:.3}", f / 1e3)),
            s.plateau_reached.map_or("–".into(), |b| b.to_string()),
            s.tau_delta0_pa.map_or("–".into(), kpa),
            r.f_max_own.map_or("–".into(), |f| format!("{:.3}", f / 1e3)),
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_penalty_study_is_the_variants_that_set_the_penalty() {
        let m: Manifest = toml::from_str(
            r#"
            name = "s"
            frictions = [0.3]
            rubbles = [{ name = "a", scenario = "a.toml" }]
            [[variants]]
            name = "base"
            [[variants]]
            name = "stiff"
            overrides = { numerics = { penalty_n_m2 = 1.0e8, dt_s = 1.0e-4 } }
            [[variants]]
            name = "short"
            overrides = { numerics = { dt_s = 1.0e-4 } }
            "#,
        )
        .unwrap();
        assert!(sets_penalty(&m, "stiff"));
        assert!(!sets_penalty(&m, "short") && !sets_penalty(&m, "base") && !sets_penalty(&m, "other"));
    }
}
