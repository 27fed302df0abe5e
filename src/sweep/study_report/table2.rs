//! Table 2 of the study: τ̄_δ0 per μ against the reference, and the rise with μ as paired
//! differences.

use super::{percent, percent_ci, Finished, Run};
use crate::stats::mean_sd_ci;
use crate::sweep::table2_report::{self as t2, kpa, plural};
use std::fmt::Write as _;

/// Whether a mean with 95 % confidence half-width `ci` agrees with a reference value: the
/// reference inside the interval, or on which side the interval lies.
fn agreement(mean: f64, ci: f64, reference: f64) -> &'static str {
    if !(mean.is_finite() && ci.is_finite()) {
        "too few runs to tell"
    } else if (mean - reference).abs() <= ci {
        "agrees (the reference lies inside the 95 % CI)"
    } else if mean > reference {
        "differs (the 95 % CI lies above the reference)"
    } else {
        "differs (the 95 % CI lies below the reference)"
    }
}

/// Table 2 on every rubble and on the mixed ones, and the rise with μ as paired differences.
/// Returns the lines of "At a glance": each mean and each rise against the reference's.
pub(super) fn section(md: &mut String, mus: &[f64], base: &[&Run]) -> Vec<String> {
    let mut glance = Vec::new();
    let _ = writeln!(md, "## Table 2\n");
    let all: Vec<&Finished> = base.iter().map(|r| &r.common).collect();
    let _ = writeln!(md, "Every rubble:\n");
    let means = t2::means_table(md, mus, &all);
    for &mu in mus {
        let v: Vec<f64> = base.iter().filter(|r| r.mu() == mu).filter_map(|r| r.tau()).collect();
        let (mean, _, ci) = mean_sd_ci(&v);
        if let Some(r) = t2::reference_at(mu) {
            glance.push(format!(
                "τ̄_δ0 at μ = {mu}: {} kPa ({} run{}, 95 % CI {} … {}) against the reference's {}: {}.",
                kpa(mean),
                v.len(),
                plural(v.len()),
                kpa(mean - ci),
                kpa(mean + ci),
                kpa(r.1),
                agreement(mean, ci, r.1)
            ));
        }
    }
    // The same over parts of the ensemble, where it has more than one kind of rubble.
    type Keep<'a> = &'a dyn Fn(&Run) -> bool;
    let parts: [(&str, Keep); 3] = [
        ("Mixed rubbles only", &|r| !r.homogeneous()),
        ("Rubbles re-settled at a smaller μ before the punch only", &|r| {
            r.common.summary.settle.is_some()
        }),
        ("Rubbles punched as they formed only", &|r| {
            r.common.summary.settle.is_none()
        }),
    ];
    for (title, keep) in parts {
        let part: Vec<&Finished> = base.iter().filter(|r| keep(r)).map(|r| &r.common).collect();
        if !part.is_empty() && part.len() < all.len() {
            let _ = writeln!(md, "{title}:\n");
            t2::means_table(md, mus, &part);
        }
    }
    let _ = writeln!(
        md,
        "The rise of τ_δ0 from one μ to the next, paired: on each rubble punched at both, \
         τ_δ0(larger μ) / τ_δ0(smaller μ) − 1, averaged over the rubbles; beside it the rise of \
         the means, and the reference's.\n"
    );
    let _ = writeln!(md, "| μ | paired rise | rise of the means | reference |");
    let _ = writeln!(md, "|---|---|---|---|");
    for (w, n) in mus.windows(2).zip(means.windows(2)) {
        let rises: Vec<f64> = base
            .iter()
            .filter(|r| r.mu() == w[0])
            .filter_map(|a| {
                let b = base.iter().find(|b| b.rubble() == a.rubble() && b.mu() == w[1])?;
                Some(b.tau()? / a.tau()? - 1.0)
            })
            .collect();
        let reference = match (t2::reference_at(w[0]), t2::reference_at(w[1])) {
            (Some(a), Some(b)) => {
                let rise = b.1 / a.1 - 1.0;
                let (mean, _, ci) = mean_sd_ci(&rises);
                glance.push(format!(
                    "Rise of τ_δ0 from μ = {} to {} (paired): {} against the reference's {}: {}.",
                    w[0],
                    w[1],
                    percent_ci(&rises),
                    percent(Some(rise)),
                    agreement(mean, ci, rise)
                ));
                percent(Some(rise))
            }
            _ => "–".into(),
        };
        let _ = writeln!(
            md,
            "| {} → {} | {} | {} | {reference} |",
            w[0],
            w[1],
            percent_ci(&rises),
            percent(Some(n[1].1 / n[0].1 - 1.0)),
        );
    }
    let _ = writeln!(md);
    glance
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_mean_agrees_with_a_reference_inside_its_interval() {
        assert!(agreement(1.11, 0.07, 1.17).starts_with("agrees"));
        assert!(agreement(1.30, 0.07, 1.17).ends_with("above the reference)"));
        assert!(agreement(1.00, 0.07, 1.17).ends_with("below the reference)"));
        assert_eq!(agreement(1.1, f64::NAN, 1.17), "too few runs to tell");
    }
}
