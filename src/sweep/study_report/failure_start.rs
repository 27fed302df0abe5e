//! The start of the failure, finely: the signed failure angle α_t(δ) every 10 mm of δ from the
//! runs' fine keel-bottom records (`bottom_fine.csv`, `punch.bottom_profile_*`), mean per μ
//! with the number of runs defining it at each δ. The field δ (every 100 mm) first define α_t
//! at 200 mm; the reference reports α_t < 0 just after δ passes v_t = 100 mm and a steep rise
//! below 150 mm.

use super::{mean_pm, write_svg, Finished, Manifest};
use crate::analysis::{self, FAILURE_THRESHOLD};
use crate::experiment::punch::read_fine_bottom;
use crate::experiment::run_folder::RunFolder;
use crate::figure::{self, Series};
use crate::stats::mean_sd_ci;
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

/// A run's signed α_t (°) at each δ of its fine record (δ in whole mm), `None` where the rule
/// finds no crossing; `None` for a run without a readable record.
fn alpha_by_delta(r: &Finished) -> Option<BTreeMap<i64, Option<f64>>> {
    let text = std::fs::read_to_string(RunFolder::new(&r.case.dir).bottom_fine_csv()).ok()?;
    let d = r.summary.indenter_diameter_m;
    let profiles = read_fine_bottom(&text)?;
    Some(
        profiles
            .iter()
            .map(|(delta, p)| {
                let alpha = analysis::failure_angle_signed(p, d, FAILURE_THRESHOLD).map(|f| f.0.to_degrees());
                ((delta * 1e3).round() as i64, alpha)
            })
            .collect(),
    )
}

/// The section, over the runs given (native, at the study's numerics) that have a fine
/// keel-bottom record (none: nothing is written).
pub(super) fn section(md: &mut String, root: &Path, m: &Manifest, runs: &[&Finished]) -> Result<(), String> {
    // One run per rubble and μ: a base run's record, else another variant's (the same rubble
    // punched again only to take the record).
    let mut one: BTreeMap<(&str, u64), &Finished> = BTreeMap::new();
    for &r in runs {
        if RunFolder::new(&r.case.dir).bottom_fine_csv().exists() {
            let e = one
                .entry((r.case.rubble.as_str(), r.case.friction.to_bits()))
                .or_insert(r);
            if r.case.variant == "base" {
                *e = r;
            }
        }
    }
    let recorded: Vec<(&Finished, BTreeMap<i64, Option<f64>>)> = one
        .into_values()
        .filter_map(|r| alpha_by_delta(r).map(|a| (r, a)))
        .collect();
    if recorded.is_empty() {
        return Ok(());
    }
    let mut mus: Vec<f64> = recorded.iter().map(|(r, _)| r.case.friction).collect();
    mus.sort_by(f64::total_cmp);
    mus.dedup();
    let deltas: std::collections::BTreeSet<i64> = recorded.iter().flat_map(|(_, a)| a.keys().copied()).collect();
    let variants: std::collections::BTreeSet<&str> = recorded.iter().map(|(r, _)| r.case.variant.as_str()).collect();
    let _ = writeln!(md, "## The start of the failure\n");
    let _ = writeln!(
        md,
        "The failure angle α_t every {} mm of δ from the fine keel-bottom records \
         (`bottom_fine.csv`) of {} run{} (variant{} {}), by the rule of method §4 without its \
         last condition: negative where v_b first falls to {:.0} mm inside the indenter's radius, \
         the deformation still around the axis. Mean ± sd over the runs where it is defined \
         (runs defining it / runs at that μ).\n",
        deltas.iter().nth(1).zip(deltas.first()).map_or(10, |(b, a)| b - a),
        recorded.len(),
        if recorded.len() == 1 { "" } else { "s" },
        if variants.len() == 1 { "" } else { "s" },
        variants.iter().copied().collect::<Vec<_>>().join(", "),
        FAILURE_THRESHOLD * 1e3
    );
    let header: Vec<String> = mus.iter().map(|mu| format!("α_t at μ = {mu} (°)")).collect();
    let _ = writeln!(md, "| δ (mm) | {} |", header.join(" | "));
    let _ = writeln!(md, "|---:|{}", "---:|".repeat(mus.len()));
    let mut series: Vec<Vec<(f64, f64)>> = vec![Vec::new(); 3 * mus.len()];
    let mut first: Vec<Option<(i64, usize, usize)>> = vec![None; mus.len()];
    for &d in &deltas {
        let mut cells = Vec::new();
        let mut any = false;
        for (i, &mu) in mus.iter().enumerate() {
            let at_mu: Vec<&BTreeMap<i64, Option<f64>>> = recorded
                .iter()
                .filter(|(r, _)| r.case.friction == mu)
                .map(|(_, a)| a)
                .collect();
            let v: Vec<f64> = at_mu.iter().filter_map(|a| a.get(&d).copied().flatten()).collect();
            let n = at_mu.iter().filter(|a| a.contains_key(&d)).count();
            if v.is_empty() {
                cells.push(format!("– (0/{n})"));
                continue;
            }
            any = true;
            if first[i].is_none() {
                first[i] = Some((d, v.iter().filter(|a| **a < 0.0).count(), v.len()));
            }
            cells.push(format!("{} ({}/{n})", mean_pm(&v, 1), v.len()));
            let (mean, sd, _) = mean_sd_ci(&v);
            series[3 * i].push((d as f64, mean));
            if sd.is_finite() {
                series[3 * i + 1].push((d as f64, mean - sd));
                series[3 * i + 2].push((d as f64, mean + sd));
            }
        }
        if any {
            let _ = writeln!(md, "| {d} | {} |", cells.join(" | "));
        }
    }
    let until = deltas.last().copied().unwrap_or(0);
    let starts: Vec<String> = mus
        .iter()
        .zip(&first)
        .map(|(mu, f)| match f {
            Some((d, neg, n)) => format!("μ = {mu}: {d} mm (negative there in {neg} of {n})"),
            None => format!("μ = {mu}: not within {until} mm"),
        })
        .collect();
    let _ = writeln!(md, "\nThe first δ with α_t defined: {}.\n", starts.join("; "));
    let lines: Vec<Series> = mus
        .iter()
        .enumerate()
        .flat_map(|(i, mu)| {
            ["mean", "mean − sd", "mean + sd"]
                .into_iter()
                .enumerate()
                .map(move |(j, name)| (i, j, mu, name))
        })
        .map(|(i, j, mu, name)| Series {
            name: format!("μ = {mu}, {name}"),
            points: series[3 * i + j].clone(),
            dashed: j > 0,
            markers: false,
            colour: Some(i),
            tags: Vec::new(),
        })
        .collect();
    write_svg(
        root,
        m,
        md,
        "failure_start",
        figure::line_plot(
            "Failure angle at the start of the punch",
            "δ [mm]",
            "α_t [°]",
            &lines,
            true,
        ),
    )
}
