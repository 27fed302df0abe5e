//! Deformation of the configurations punched farthest (the reference's Figs. 16–18): mean
//! keel-bottom profiles, compaction, failure angle and the δ at which F first reaches F_MAX.

use super::{mean_pm, percent, percent_ci, write_svg, Finished, Manifest, Run};
use crate::analysis::BottomProfile;
use crate::experiment::run_folder::RunFolder;
use crate::figure::{self, Series};
use crate::stats::mean_sd_ci;
use crate::sweep::table2_report::{self as t2, plural};
use std::fmt::Write as _;
use std::path::Path;

/// Runs whose travel ends within this of the farthest (m) count as punched as far: half the
/// default record interval.
const HALF_MM: f64 = 5e-4;

/// The threshold of the failure angle (method §4), for the text.
const V_T_MM: f64 = 100.0;

/// The mean profile of several keel-bottom profiles with equal bins: for each bin that at
/// least half of them have, (r, mean v_b, sd of v_b, profiles with the bin), by r.
fn mean_profile(profiles: &[BottomProfile]) -> Vec<(f64, f64, f64, usize)> {
    let mut rs: Vec<f64> = profiles.iter().flat_map(|p| p.r.iter().copied()).collect();
    rs.sort_by(f64::total_cmp);
    rs.dedup_by(|a, b| (*a - *b).abs() < 1e-9);
    rs.into_iter()
        .filter_map(|r| {
            let v: Vec<f64> = profiles
                .iter()
                .filter_map(|p| p.r.iter().position(|&x| (x - r).abs() < 1e-9).map(|k| p.v_b[k]))
                .collect();
            (2 * v.len() >= profiles.len()).then(|| {
                let (m, sd, _) = mean_sd_ci(&v);
                (r, m, sd, v.len())
            })
        })
        .collect()
}

/// The first r at which a profile (r, v, …) falls to `level` going out from the axis, by
/// linear interpolation, after it has been above it.
fn r_at_level(profile: &[(f64, f64, f64, usize)], level: f64) -> Option<f64> {
    let k0 = profile.iter().position(|p| p.1 > level)?;
    profile[k0..].windows(2).find(|w| w[1].1 <= level).map(|w| {
        let (a, b) = (w[0], w[1]);
        a.0 + (b.0 - a.0) * (a.1 - level) / (a.1 - b.1)
    })
}

/// The runs the deformation figures average: those punched as far as the farthest, at each μ
/// with at least two of them.
struct Deep<'a> {
    runs: Vec<&'a Run>,
    /// The μ with at least two such runs.
    mus: Vec<f64>,
    /// The δ (m) of the summaries at which every one of the runs saved its keel bottom.
    deltas: Vec<f64>,
    /// The farthest travel (m).
    farthest_m: f64,
}

impl<'a> Deep<'a> {
    /// `None` when no μ has two runs punched to the farthest travel.
    fn select(mus: &[f64], base: &[&'a Run]) -> Option<Self> {
        let farthest_m = base.iter().map(|r| r.reached_m).fold(0.0f64, f64::max);
        let runs: Vec<&Run> = base
            .iter()
            .filter(|r| r.reached_m >= farthest_m - HALF_MM)
            .copied()
            .collect();
        let mus: Vec<f64> = mus
            .iter()
            .copied()
            .filter(|&mu| runs.iter().filter(|r| r.mu() == mu).count() >= 2)
            .collect();
        if mus.is_empty() {
            return None;
        }
        let mut deltas: Vec<f64> = runs[0].common.summary.at_delta.iter().map(|a| a.delta_m).collect();
        deltas.retain(|&d| {
            runs.iter()
                .all(|r| RunFolder::new(&r.common.case.dir).keel_bottom_csv(d).exists())
        });
        Some(Deep {
            runs,
            mus,
            deltas,
            farthest_m,
        })
    }

    fn at_mu(&self, mu: f64) -> Vec<&'a Run> {
        self.runs.iter().filter(|r| r.mu() == mu).copied().collect()
    }
}

/// The configurations punched farthest: mean keel-bottom profiles, compaction and failure
/// angle against δ, and where F first reaches F_MAX (the reference's Figs. 16–18).
pub(super) fn section(md: &mut String, root: &Path, m: &Manifest, mus: &[f64], base: &[&Run]) -> Result<(), String> {
    let Some(deep) = Deep::select(mus, base) else {
        return Ok(());
    };
    let configurations: std::collections::BTreeSet<&str> = deep.runs.iter().map(|r| r.rubble()).collect();
    let _ = writeln!(md, "## Deformation to δ = {:.0} mm\n", deep.farthest_m * 1e3);
    let _ = writeln!(
        md,
        "The {} configuration{} punched to δ = {:.0} mm ({}), at μ = {}: means over the runs \
         at each μ, with the spread between configurations (sd).\n",
        configurations.len(),
        plural(configurations.len()),
        deep.farthest_m * 1e3,
        configurations.iter().copied().collect::<Vec<_>>().join(", "),
        deep.mus.iter().map(|m| m.to_string()).collect::<Vec<_>>().join(" and ")
    );
    for &mu in &deep.mus {
        keel_bottom_figure(md, root, m, &deep, mu)?;
    }

    let notes = against_delta_figure(
        md,
        root,
        m,
        &deep,
        (
            "compaction",
            "Mean compaction under the indenter",
            "(v̄_b − δ) / h_δ0 [–]",
        ),
        &|a| a.compaction,
        3,
    )?;
    let _ = writeln!(
        md,
        "Compaction (v̄_b − δ)/h_δ0 under the indenter, mean ± sd (runs with a value / runs): {}. \
         Negative: the keel bottom under the indenter moves less than the indenter, the rubble \
         between them compacts.\n",
        notes.join("; ")
    );
    let notes = against_delta_figure(
        md,
        root,
        m,
        &deep,
        ("failure_angle", "Mean failure angle", "α_t [°]"),
        &|a| a.failure_angle_deg,
        1,
    )?;
    let _ = writeln!(
        md,
        "Failure angle α_t (°), where v_b first falls to {V_T_MM:.0} mm outside the indenter, \
         mean ± sd over the runs where it is defined (runs with a value / runs): {}.\n",
        notes.join("; ")
    );

    delta_at_f_max_table(md, &deep);
    let deep_finished: Vec<&Finished> = deep.runs.iter().map(|r| &r.common).collect();
    t2::mean_fields_section(
        md,
        root,
        m,
        &deep.mus,
        &format!("the configurations punched to {:.0} mm", deep.farthest_m * 1e3),
        &deep_finished,
    )
}

/// The mean keel-bottom profile v̄_b(r) of the deep runs at `mu` (Fig. 16), at up to four δ
/// evenly from the largest down, with the spread between configurations at the largest.
fn keel_bottom_figure(md: &mut String, root: &Path, m: &Manifest, deep: &Deep, mu: f64) -> Result<(), String> {
    let step = deep.deltas.len().div_ceil(4).max(1);
    let shown: Vec<f64> = deep.deltas.iter().rev().step_by(step).rev().copied().collect();
    let radius = deep.runs[0].common.summary.indenter_diameter_m / 2.0;
    let of = deep.at_mu(mu);
    let mut series = Vec::new();
    let mut notes = Vec::new();
    for (k, &d) in shown.iter().enumerate() {
        let profiles: Vec<BottomProfile> = of
            .iter()
            .filter_map(|r| {
                let p = RunFolder::new(&r.common.case.dir).keel_bottom_csv(d);
                BottomProfile::from_csv(&std::fs::read_to_string(p).ok()?)
            })
            .collect();
        let mean = mean_profile(&profiles);
        let under: Vec<f64> = profiles.iter().filter_map(|p| under_indenter_mm(p, radius)).collect();
        let falls = match r_at_level(&mean, V_T_MM / 1e3) {
            Some(r) => format!("r = {r:.2} m"),
            None if mean.iter().all(|p| p.1 <= V_T_MM / 1e3) => format!("nowhere above {V_T_MM:.0} mm"),
            None => "beyond the profile".into(),
        };
        notes.push(format!("δ = {:.0} mm: {} mm, {falls}", d * 1e3, mean_pm(&under, 0)));
        series.push(Series {
            name: format!("δ = {:.0} mm", d * 1e3),
            points: mean.iter().map(|p| (p.0, p.1 * 1e3)).collect(),
            dashed: false,
            markers: false,
            colour: Some(k),
            tags: Vec::new(),
        });
        if k + 1 == shown.len() {
            for (sign, name) in [(-1.0, "− sd"), (1.0, "+ sd")] {
                series.push(Series {
                    name: format!("δ = {:.0} mm, mean {name}", d * 1e3),
                    points: mean
                        .iter()
                        .filter(|p| p.2.is_finite())
                        .map(|p| (p.0, (p.1 + sign * p.2) * 1e3))
                        .collect(),
                    dashed: true,
                    markers: false,
                    colour: Some(k),
                    tags: Vec::new(),
                });
            }
        }
    }
    series.push(Series {
        name: "indenter edge".into(),
        points: vec![(radius, 0.0), (radius, deep.farthest_m * 1e3)],
        dashed: true,
        markers: false,
        colour: Some(shown.len()),
        tags: Vec::new(),
    });
    write_svg(
        root,
        m,
        md,
        &format!("keel_bottom_{}", crate::sweep::mu_tag(mu)),
        figure::line_plot(
            &format!("Mean keel-bottom displacement, μ = {mu}, {} runs", of.len()),
            "r [m]",
            "v̄_b [mm]",
            &series,
            true,
        ),
    )?;
    let _ = writeln!(
        md,
        "μ = {mu}, v̄_b under the indenter (mean ± sd over configurations) and where the mean profile \
         falls to {V_T_MM:.0} mm: {}.\n",
        notes.join("; ")
    );
    Ok(())
}

/// A configuration's mean v_b (mm) over its profile's bins under the indenter (r < `radius`).
fn under_indenter_mm(p: &BottomProfile, radius: f64) -> Option<f64> {
    let v: Vec<f64> =
        p.r.iter()
            .zip(&p.v_b)
            .filter(|(r, _)| **r < radius)
            .map(|(_, v)| v * 1e3)
            .collect();
    (!v.is_empty()).then(|| v.iter().sum::<f64>() / v.len() as f64)
}

/// One quantity of the summaries' `at_delta` records against δ (Figs. 17, 18): its mean and
/// mean ± sd over the deep runs of each μ, drawn as figure `tag` (title, y label).
/// Returns the text per μ: "δ: mean ± sd (runs with a value / runs)".
fn against_delta_figure(
    md: &mut String,
    root: &Path,
    m: &Manifest,
    deep: &Deep,
    (tag, title, y_label): (&str, &str, &str),
    pick: &dyn Fn(&crate::report::AtDelta) -> Option<f64>,
    digits: usize,
) -> Result<Vec<String>, String> {
    let at = |r: &Run, d: f64| {
        r.common
            .summary
            .at_delta
            .iter()
            .find(|a| (a.delta_m - d).abs() < 1e-9)
            .and_then(pick)
    };
    let mut series = Vec::new();
    let mut notes = Vec::new();
    for (i, &mu) in deep.mus.iter().enumerate() {
        let of = deep.at_mu(mu);
        let mut mean = Vec::new();
        let (mut lo, mut hi) = (Vec::new(), Vec::new());
        let mut text = Vec::new();
        for &d in &deep.deltas {
            let v: Vec<f64> = of.iter().filter_map(|r| at(r, d)).collect();
            let (mv, sd, _) = mean_sd_ci(&v);
            if !mv.is_finite() {
                continue;
            }
            mean.push((d * 1e3, mv));
            if sd.is_finite() {
                lo.push((d * 1e3, mv - sd));
                hi.push((d * 1e3, mv + sd));
            }
            text.push(format!(
                "{:.0} mm: {} ({}/{})",
                d * 1e3,
                mean_pm(&v, digits),
                v.len(),
                of.len()
            ));
        }
        if text.is_empty() {
            text.push("none defined".into());
        }
        notes.push(format!("μ = {mu}: {}", text.join(", ")));
        series.push(Series {
            name: format!("μ = {mu}, mean"),
            points: mean,
            dashed: false,
            markers: false,
            colour: Some(i),
            tags: Vec::new(),
        });
        for (band, name) in [(lo, "− sd"), (hi, "+ sd")] {
            series.push(Series {
                name: format!("μ = {mu}, mean {name}"),
                points: band,
                dashed: true,
                markers: false,
                colour: Some(i),
                tags: Vec::new(),
            });
        }
    }
    write_svg(
        root,
        m,
        md,
        tag,
        figure::line_plot(title, "δ [mm]", y_label, &series, true),
    )?;
    Ok(notes)
}

/// The δ at which F first reaches F_MAX per deep run and in the mean per μ, beside F_MAX over
/// the whole travel against F_MAX over the common travel.
fn delta_at_f_max_table(md: &mut String, deep: &Deep) {
    let _ = writeln!(
        md,
        "Where F first reaches F_MAX (its own, over the whole travel; the force smoothed as the \
         plateau rule smooths it), and F_MAX over the whole travel against F_MAX over the \
         common travel:\n"
    );
    let _ = writeln!(
        md,
        "| rubble | μ | δ at F_MAX (mm) | F_MAX whole travel (kN) | change from the common travel |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|");
    let own_change = |r: &Run| crate::stats::relative_change(r.f_max_own, r.common.summary.f_max_n);
    for r in &deep.runs {
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {} |",
            r.rubble(),
            r.mu(),
            r.delta_at_f_max_m.map_or("–".into(), |d| format!("{:.0}", d * 1e3)),
            r.f_max_own.map_or("–".into(), |f| format!("{:.1}", f / 1e3)),
            percent(own_change(r)),
        );
    }
    let _ = writeln!(md);
    for &mu in &deep.mus {
        let of = deep.at_mu(mu);
        let v: Vec<f64> = of.iter().filter_map(|r| r.delta_at_f_max_m).map(|d| d * 1e3).collect();
        let c: Vec<f64> = of.iter().filter_map(|r| own_change(r)).collect();
        let _ = writeln!(
            md,
            "μ = {mu}: F first reaches F_MAX at δ = {} mm (mean ± sd); F_MAX over the whole \
             travel against the common travel: {}.\n",
            mean_pm(&v, 0),
            percent_ci(&c)
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn profile(r: &[f64], v: &[f64]) -> BottomProfile {
        BottomProfile {
            r: r.to_vec(),
            v_b: v.to_vec(),
            y0: vec![0.0; r.len()],
            count: vec![1; r.len()],
        }
    }

    #[test]
    fn the_mean_profile_keeps_bins_that_half_the_runs_have() {
        let a = profile(&[0.125, 0.375, 0.625], &[0.3, 0.2, 0.1]);
        let b = profile(&[0.125, 0.375], &[0.5, 0.4]);
        let c = profile(&[0.125], &[0.4]);
        let m = mean_profile(&[a, b, c]);
        // 0.625 is in one of three profiles: dropped; 0.375 in two: kept.
        assert_eq!(m.len(), 2);
        assert!((m[0].1 - 0.4).abs() < 1e-12 && (m[0].2 - 0.1).abs() < 1e-12 && m[0].3 == 3);
        assert!((m[1].1 - 0.3).abs() < 1e-12 && m[1].3 == 2);
    }

    #[test]
    fn the_radius_where_a_profile_falls_to_a_level_is_interpolated() {
        let p = vec![
            (0.5, 0.05, 0.0, 1),
            (1.0, 0.3, 0.0, 1),
            (2.0, 0.2, 0.0, 1),
            (3.0, 0.0, 0.0, 1),
        ];
        // Above 0.1 from r = 1; falls from 0.2 at r = 2 to 0 at r = 3: 0.1 at r = 2.5.
        assert!((r_at_level(&p, 0.1).unwrap() - 2.5).abs() < 1e-12);
        assert_eq!(r_at_level(&p, 0.4), None);
    }
}
