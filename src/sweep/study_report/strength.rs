//! Strength against keel depth and porosity (the reference's Figs. 8, 9, 11).

use super::{write_svg, Finished, Manifest, Run};
use crate::analysis;
use crate::figure::{self, fixed, Series};
use crate::stats::{linear_fit, multiple_fit, LinearFit, MultipleFit};
use crate::sweep::signed;
use crate::sweep::table2_report as t2;
use std::fmt::Write as _;
use std::path::Path;

/// "τ = a + b x, R² = r (n runs)" for a fit in kPa.
fn fit_text(fit: Option<LinearFit>, unit_x: &str) -> String {
    match fit {
        Some(f) => format!(
            "{} {} {unit_x} (R² = {:.2}, {} runs)",
            fixed(f.intercept, 2),
            signed(f.slope, 2),
            f.r2,
            f.n
        ),
        None => "– (fewer than two runs)".into(),
    }
}

/// One marker series per μ for `pick`, mixed rubbles filled and homogeneous ones hollow.
fn by_mu_series(runs: &[&Run], mus: &[f64], pick: &dyn Fn(&Run) -> Option<(f64, f64)>) -> Vec<Series> {
    let mut out = Vec::new();
    for homogeneous in [false, true] {
        for (i, &mu) in mus.iter().enumerate() {
            let points: Vec<(f64, f64)> = runs
                .iter()
                .filter(|r| r.mu() == mu && r.homogeneous() == homogeneous)
                .filter_map(|r| pick(r))
                .collect();
            if points.is_empty() {
                continue;
            }
            out.push(Series {
                name: format!("μ = {mu}{}", if homogeneous { ", homogeneous" } else { "" }),
                points,
                dashed: homogeneous,
                markers: true,
                colour: Some(i),
                tags: Vec::new(),
            });
        }
    }
    out
}

/// The fitted line over the span of its points, in colour `colour`.
pub(crate) fn fit_line(name: String, fit: &LinearFit, colour: usize) -> Series {
    Series {
        name,
        points: [fit.x_min, fit.x_max]
            .iter()
            .map(|&x| (x, fit.intercept + fit.slope * x))
            .collect(),
        dashed: false,
        markers: false,
        colour: Some(colour),
        tags: Vec::new(),
    }
}

/// τ_δ0 against η: markers per μ and their least-squares lines.
pub(crate) fn tau_porosity_plot(series: &[Series]) -> Result<String, String> {
    figure::line_plot(
        "Shear strength against porosity, least-squares lines",
        "η [–]",
        "τ_δ0 [kPa]",
        series,
        true,
    )
}

/// F_MAX and τ_δ0 against h_δ0 and τ_δ0 against η (the reference's Figs. 8, 9, 11).
pub(super) fn section(md: &mut String, root: &Path, m: &Manifest, mus: &[f64], base: &[&Run]) -> Result<(), String> {
    if base.is_empty() {
        return Ok(());
    }
    let _ = writeln!(md, "## Strength against keel depth and porosity\n");
    let _ = writeln!(
        md,
        "Filled markers: rubbles of mixed blocks; hollow: equal blocks (homogeneous). F_MAX and \
         τ_δ0 over δ ≤ the common travel.\n"
    );
    let kn = |r: &Run| r.common.summary.f_max_n.map(|f| (r.common.summary.h_delta0_m, f / 1e3));
    let mut fmax = by_mu_series(base, mus, &kn);
    let finished: Vec<&Finished> = base.iter().map(|r| &r.common).collect();
    let mut title = "F_MAX against keel thickness".to_string();
    let mut cone_text = String::new();
    if let Some((eta, curves)) = t2::cone_buoyancy_curves(&finished, mus.len()) {
        title = format!("F_MAX against keel thickness; F_α at the mean porosity {eta:.2}");
        let h: Vec<f64> = base.iter().map(|r| r.common.summary.h_delta0_m).collect();
        let h_mean = h.iter().sum::<f64>() / h.len() as f64;
        let s = &base[0].common.summary;
        let phys = crate::dynamics::Physics::default();
        let at: Vec<String> = s
            .cone_buoyancy_n
            .iter()
            .map(|&(alpha, _)| {
                let f = analysis::cone_buoyancy(
                    alpha.to_radians(),
                    h_mean,
                    s.indenter_diameter_m,
                    eta,
                    phys.water_density,
                    phys.ice_density,
                    phys.gravity,
                );
                format!("{:.0} kN at α = {alpha}°", f / 1e3)
            })
            .collect();
        cone_text = format!(
            " At the mean h_δ0 of {h_mean:.2} m and the mean porosity {eta:.3}, the buoyancy of \
             the rubble cone is {}.",
            at.join(", ")
        );
        fmax.extend(curves);
    }
    write_svg(
        root,
        m,
        md,
        "fmax_h",
        figure::line_plot(&title, "h_δ0 [m]", "F [kN]", &fmax, true),
    )?;
    let per_mu = |pick: &dyn Fn(&Run) -> Option<(f64, f64)>, mixed_only: bool| -> Vec<(f64, Option<LinearFit>)> {
        mus.iter()
            .map(|&mu| {
                let pts: Vec<(f64, f64)> = base
                    .iter()
                    .filter(|r| r.mu() == mu && !(mixed_only && r.homogeneous()))
                    .filter_map(|r| pick(r))
                    .collect();
                (mu, linear_fit(&pts))
            })
            .collect()
    };
    let fits_text = |fits: &[(f64, Option<LinearFit>)], unit: &str, x: &str| -> String {
        fits.iter()
            .map(|(mu, f)| format!("μ = {mu}: {} = {}", unit, fit_text(*f, x)))
            .collect::<Vec<_>>()
            .join("; ")
    };
    let f_fits = per_mu(&kn, false);
    let _ = writeln!(
        md,
        "Least-squares lines of F_MAX (kN) against h_δ0 (m): {}.{cone_text}\n",
        fits_text(&f_fits, "F_MAX", "h_δ0")
    );

    let tau_h = |r: &Run| r.tau().map(|t| (r.common.summary.h_delta0_m, t / 1e3));
    let tau_eta = |r: &Run| r.tau().map(|t| (r.common.summary.porosity, t / 1e3));
    write_svg(
        root,
        m,
        md,
        "tau_h",
        figure::line_plot(
            "Shear strength against keel thickness",
            "h_δ0 [m]",
            "τ_δ0 [kPa]",
            &by_mu_series(base, mus, &tau_h),
            true,
        ),
    )?;
    let _ = writeln!(
        md,
        "Least-squares lines of τ_δ0 (kPa) against h_δ0 (m): {}. A slope near zero against \
         the spread means τ_δ0 does not depend on the keel depth, as the cylindrical failure \
         surface of τ_δ0 = F_MAX / (π d h_δ0) assumes.\n",
        fits_text(&per_mu(&tau_h, false), "τ_δ0", "h_δ0")
    );

    let all_fits = per_mu(&tau_eta, false);
    let mixed_fits = per_mu(&tau_eta, true);
    let mut series = by_mu_series(base, mus, &tau_eta);
    for (i, (mu, fit)) in all_fits.iter().enumerate() {
        if let Some(fit) = fit {
            series.push(fit_line(format!("fit, μ = {mu}"), fit, i));
        }
    }
    write_svg(root, m, md, "tau_porosity", tau_porosity_plot(&series))?;
    let _ = writeln!(
        md,
        "Least-squares lines of τ_δ0 (kPa) against η (drawn): every rubble, {}; mixed rubbles \
         only, {}.\n",
        fits_text(&all_fits, "τ_δ0", "η"),
        fits_text(&mixed_fits, "τ_δ0", "η")
    );
    let _ = writeln!(md, "{}\n", porosity_and_depth(base, mus));
    Ok(())
}

/// "b (95 % CI lo … hi)" for coefficient `j` of a fit.
fn coefficient(fit: &MultipleFit, j: usize) -> String {
    let (b, ci) = (fit.coefficients[j], fit.ci[j]);
    format!(
        "{} (95 % CI {} … {})",
        signed(b, 2),
        signed(b - ci, 2),
        signed(b + ci, 2)
    )
}

/// The fits of τ_δ0 (kPa) on η alone and on η and h_δ0 over `runs` (η, h_δ0 in m, τ_δ0 in
/// kPa), as one clause for μ = `mu`: the slope on η with its 95 % CI and R² for each.
pub(crate) fn porosity_and_depth_clause(mu: f64, runs: &[(f64, f64, f64)]) -> String {
    let tau: Vec<f64> = runs.iter().map(|r| r.2).collect();
    let alone = multiple_fit(&runs.iter().map(|r| vec![r.0]).collect::<Vec<_>>(), &tau);
    let both = multiple_fit(&runs.iter().map(|r| vec![r.0, r.1]).collect::<Vec<_>>(), &tau);
    match (alone, both) {
        (Some(a), Some(b)) => format!(
            "μ = {mu} ({} runs): on η alone b = {} kPa (R² = {:.2}); with h_δ0, b = {} kPa and c = {} kPa/m (R² = {:.2})",
            a.n,
            coefficient(&a, 1),
            a.r2,
            coefficient(&b, 1),
            coefficient(&b, 2),
            b.r2
        ),
        _ => format!("μ = {mu}: too few runs ({}) for the fit with two regressors", runs.len()),
    }
}

/// The slope of τ_δ0 on η with its confidence interval, alone and beside h_δ0 as a second
/// regressor (deeper rubbles came out more porous, and τ_δ0 rises with h_δ0, so the line on η
/// alone mixes the two), per μ over every rubble.
fn porosity_and_depth(base: &[&Run], mus: &[f64]) -> String {
    let per_mu: Vec<String> = mus
        .iter()
        .map(|&mu| {
            let runs: Vec<(f64, f64, f64)> = base
                .iter()
                .filter(|r| r.mu() == mu)
                .filter_map(|r| Some((r.common.summary.porosity, r.common.summary.h_delta0_m, r.tau()? / 1e3)))
                .collect();
            porosity_and_depth_clause(mu, &runs)
        })
        .collect();
    format!(
        "τ_δ0 (kPa) on η with the keel's depth beside it, τ_δ0 = a + b η + c h_δ0, every rubble, \
         least squares with 95 % CIs (Student's t, n − p degrees of freedom for p coefficients); \
         a coefficient whose CI excludes zero is resolved against the scatter: {}.",
        per_mu.join("; ")
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_fit_with_depth_recovers_an_exact_plane() {
        // τ = 0.5 + 2 η + 0.3 h on five rubbles whose η and h are not collinear: with depth
        // beside η the fit is exact (CI of zero width, R² = 1); on η alone it is not.
        let runs: Vec<(f64, f64, f64)> = [(0.40, 2.0), (0.45, 2.6), (0.50, 2.2), (0.42, 2.9), (0.48, 2.4)]
            .iter()
            .map(|&(eta, h)| (eta, h, 0.5 + 2.0 * eta + 0.3 * h))
            .collect();
        let text = porosity_and_depth_clause(0.3, &runs);
        assert!(text.starts_with("μ = 0.3 (5 runs): on η alone"), "{text}");
        assert!(
            text.contains("with h_δ0, b = +2.00 (95 % CI +2.00 … +2.00) kPa and c = +0.30 (95 % CI +0.30 … +0.30) kPa/m (R² = 1.00)"),
            "{text}"
        );
        let few = porosity_and_depth_clause(0.1, &runs[..3]);
        assert!(few.contains("too few runs (3)"), "{few}");
    }
}
