//! The penalty study: rubbles punched with another penalty s beside their base runs.

use super::{percent, percent_ci, Run};
use crate::stats::mean_sd_ci;
use crate::sweep::table2_report::{kpa, plural};
use std::fmt::Write as _;

/// The penalty study: τ_δ0 of each configuration at each s, and its change from one s to the
/// next against the spread between configurations at one s.
/// Returns the line of "At a glance": the changes with s against the spread at one s.
pub(super) fn section(md: &mut String, runs: &[Run]) -> Vec<String> {
    let studied: Vec<&Run> = runs.iter().filter(|r| r.common.case.variant != "base").collect();
    if studied.is_empty() {
        return Vec::new();
    }
    let mut glance = Vec::new();
    // The configurations and μ with a penalty run, and each with its base run.
    let mut keys: Vec<(&str, f64)> = Vec::new();
    for r in &studied {
        if !keys.contains(&(r.rubble(), r.mu())) {
            keys.push((r.rubble(), r.mu()));
        }
    }
    let mut penalties: Vec<f64> = runs
        .iter()
        .filter(|r| keys.contains(&(r.rubble(), r.mu())))
        .map(|r| r.common.summary.penalty_n_m2)
        .collect();
    penalties.sort_by(f64::total_cmp);
    penalties.dedup();
    let at = |key: (&str, f64), s: f64| {
        runs.iter()
            .find(|r| (r.rubble(), r.mu()) == key && r.common.summary.penalty_n_m2 == s)
    };
    let _ = writeln!(md, "## Penalty study\n");
    let _ = writeln!(
        md,
        "The same configurations punched with penalty s = {} N/m² (its base runs are the \
         s = {} ones), each at its Δt, after re-settling with its numerics \
         (`punch.resettle_s`). τ_δ0 in kPa over the common travel, h_δ0 in m.\n",
        penalties
            .iter()
            .map(|s| format!("{s:.0e}"))
            .collect::<Vec<_>>()
            .join(", "),
        runs.iter()
            .find(|r| r.common.case.variant == "base" && keys.contains(&(r.rubble(), r.mu())))
            .map_or("–".into(), |r| format!("{:.0e}", r.common.summary.penalty_n_m2)),
    );
    let _ = write!(md, "| rubble | μ |");
    for s in &penalties {
        let _ = write!(md, " s = {s:.0e}: Δt (s), h_δ0, τ_δ0 |");
    }
    for w in penalties.windows(2) {
        let _ = write!(md, " τ_δ0 {:.0e} → {:.0e} |", w[0], w[1]);
    }
    let _ = writeln!(md);
    let _ = writeln!(md, "|---|---|{}", "---|".repeat(2 * penalties.len() - 1));
    let mut changes: Vec<Vec<f64>> = vec![Vec::new(); penalties.len().saturating_sub(1)];
    for &key in &keys {
        let _ = write!(md, "| {} | {} |", key.0, key.1);
        for &s in &penalties {
            match at(key, s) {
                Some(r) => {
                    let _ = write!(
                        md,
                        " {:.0e}, {:.2}, {} |",
                        r.common.summary.dt_s,
                        r.common.summary.h_delta0_m,
                        r.tau().map_or("–".into(), kpa)
                    );
                }
                None => md.push_str(" – |"),
            }
        }
        for (k, w) in penalties.windows(2).enumerate() {
            let c = crate::stats::relative_change(at(key, w[1]).and_then(Run::tau), at(key, w[0]).and_then(Run::tau));
            changes[k].extend(c);
            let _ = write!(md, " {} |", percent(c));
        }
        let _ = writeln!(md);
    }
    let _ = writeln!(md);
    for (k, w) in penalties.windows(2).enumerate() {
        let line = format!(
            "τ_δ0 from s = {:.0e} to {:.0e}: {}.",
            w[0],
            w[1],
            percent_ci(&changes[k])
        );
        let _ = writeln!(md, "- {line}");
        glance.push(line);
    }
    for &s in &penalties {
        let v: Vec<f64> = keys.iter().filter_map(|&key| at(key, s).and_then(Run::tau)).collect();
        let (mean, sd, _) = mean_sd_ci(&v);
        let line = format!(
            "Between configurations at s = {s:.0e}: τ̄_δ0 = {} kPa, sd {} kPa ({} of the mean, {} run{}).",
            kpa(mean),
            kpa(sd),
            if sd.is_finite() {
                format!("{:.1} %", 100.0 * sd / mean)
            } else {
                "–".into()
            },
            v.len(),
            plural(v.len())
        );
        let _ = writeln!(md, "- {line}");
        glance.push(line);
    }
    let _ = writeln!(md);
    glance
}
