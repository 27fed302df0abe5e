//! The Table 2 report (`report = "table2"`): the mean shear strength τ̄_δ0 for each μ over the
//! ensemble's rubbles, its spread and 95 % confidence interval, beside the reference's (method
//! §6), and the reference's kind of pictures: F_MAX against h_δ0 with the F_α curves, τ_δ0
//! against h_δ0 and against porosity. Every number is read from the sweep's run folders.

use super::{signed, Finished, Manifest};
use crate::experiment::run_folder::RunFolder;
use crate::figure::{self, Series};
use crate::stats::mean_sd_ci;
use std::fmt::Write as _;
use std::path::Path;

/// The reference's Table 2: (μ, τ̄_δ0 in Pa, runs behind the mean).
pub const REFERENCE: [(f64, f64, usize); 3] = [(0.1, 1170.0, 26), (0.3, 1440.0, 18), (0.6, 1670.0, 3)];

/// The reference's row at `mu`, if it has one.
pub(super) fn reference_at(mu: f64) -> Option<&'static (f64, f64, usize)> {
    REFERENCE.iter().find(|r| (r.0 - mu).abs() < 1e-9)
}

/// The difference of a mean τ̄_δ0 (Pa) at `mu` from the reference's, as "+x %" ("–" without
/// a reference or a mean).
pub(super) fn difference(mu: f64, mean: f64) -> String {
    match reference_at(mu) {
        Some(r) if mean.is_finite() => signed(100.0 * (mean / r.1 - 1.0), 0) + " %",
        _ => "–".into(),
    }
}

/// "s" unless `n` is one.
pub(super) fn plural(n: usize) -> &'static str {
    if n == 1 {
        ""
    } else {
        "s"
    }
}

pub(super) fn kpa(v: f64) -> String {
    if v.is_finite() {
        format!("{:.2}", v / 1e3)
    } else {
        "–".into()
    }
}

/// Whether the means rise with μ, over the μ that have finished runs (and which have none).
pub(super) fn rise_verdict(mus: &[f64], means: &[f64]) -> String {
    let have: Vec<(f64, f64)> = mus
        .iter()
        .zip(means)
        .filter(|(_, m)| m.is_finite())
        .map(|(&mu, &m)| (mu, m))
        .collect();
    if have.len() < 2 {
        return "not enough finished runs to tell".into();
    }
    let rises = have.windows(2).all(|w| w[1].1 > w[0].1);
    let list = |v: &[f64]| v.iter().map(|x| x.to_string()).collect::<Vec<_>>().join(", ");
    let verdict = if rises { "reproduced" } else { "not reproduced" };
    let missing: Vec<f64> = mus
        .iter()
        .zip(means)
        .filter(|(_, m)| !m.is_finite())
        .map(|(&mu, _)| mu)
        .collect();
    if missing.is_empty() {
        verdict.into()
    } else {
        format!(
            "{verdict} over μ = {} (μ = {} has no finished run yet)",
            list(&have.iter().map(|h| h.0).collect::<Vec<_>>()),
            list(&missing)
        )
    }
}

/// The variant that punches the saved rubble as it is at a μ below the one it formed with
/// (`punch.settle_at_lower_friction = false`): the reference's protocol, reported beside the
/// default (re-settled) one.
pub const AS_SAVED: &str = "as_saved";

/// The runs of one protocol that punches every μ on a rubble formed at `mu_low`, the
/// smallest μ of the ensemble: the base runs at `mu_low` that re-settled there, and the runs
/// of any other native variant whose rubble formed again at `mu_low` before a punch at a larger
/// μ (`punch.settle_friction`), the first of them for each rubble and μ. Empty when no run
/// of the second kind has finished.
fn formed_at_lowest(rows: &[Finished], mu_low: f64) -> Vec<&Finished> {
    let mut formed: Vec<&Finished> = Vec::new();
    for f in rows
        .iter()
        .filter(|f| f.case.engine == "native" && f.case.variant != "base" && f.case.variant != AS_SAVED)
        .filter(|f| f.case.friction > mu_low && f.summary.settle.is_some() && f.summary.rubble_friction == Some(mu_low))
    {
        if !formed
            .iter()
            .any(|g| g.case.rubble == f.case.rubble && g.case.friction == f.case.friction)
        {
            formed.push(f);
        }
    }
    if formed.is_empty() {
        return formed;
    }
    rows.iter()
        .filter(|f| f.case.engine == "native" && f.case.variant == "base" && f.case.friction == mu_low)
        .filter(|f| f.summary.settle.is_some() && f.summary.rubble_friction == Some(mu_low))
        .chain(formed)
        .collect()
}

/// Each run of `formed` beside the run of the same rubble and μ among `runs` that punched
/// that rubble as it was saved (no re-settle), where one finished: the same rubble and punch,
/// only the μ the rubble formed at differs.
fn paired_as_saved<'a>(formed: &[&'a Finished], runs: &[&'a Finished]) -> Vec<(&'a Finished, &'a Finished)> {
    formed
        .iter()
        .filter_map(|f| {
            let g = runs.iter().find(|g| {
                g.case.rubble == f.case.rubble && g.case.friction == f.case.friction && g.summary.settle.is_none()
            })?;
            Some((*g, *f))
        })
        .collect()
}

/// Rubble by rubble, the change of τ_δ0 (and of F_MAX and h_δ0 behind it) from punching the
/// rubble as it formed to punching it formed again at `mu_low`, and the mean change.
fn formation_pairs_table(md: &mut String, mu_low: f64, pairs: &[(&Finished, &Finished)]) {
    use super::percent;
    use crate::stats::{mean_and_range, relative_change};
    let _ = writeln!(
        md,
        "Rubble by rubble, against the same rubble punched at the same μ as it formed (its base \
         run, no re-settle): the change the formation μ makes to τ_δ0, and to F_MAX and h_δ0 \
         (τ_δ0 = F_MAX / (π d h_δ0)).\n"
    );
    let _ = writeln!(
        md,
        "| rubble | μ | formed at μ | τ_δ0 as formed (kPa) | τ_δ0 formed at μ {mu_low} (kPa) | τ_δ0 change | F_MAX change | h_δ0 change | η as formed → at μ {mu_low} |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|");
    let mut changes = Vec::new();
    let mut by_mu = Vec::new();
    for (saved, formed) in pairs {
        let (a, b) = (&saved.summary, &formed.summary);
        let tau = relative_change(b.tau_delta0_pa, a.tau_delta0_pa);
        let f_max = relative_change(b.f_max_n, a.f_max_n);
        changes.extend(tau.filter(|t| t.is_finite()));
        by_mu.push(PairChange {
            rubble: &formed.case.rubble,
            mu: formed.case.friction,
            tau,
            f_max,
        });
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {:.3} → {:.3} |",
            formed.case.rubble,
            formed.case.friction,
            a.rubble_friction.map_or("–".into(), |m| m.to_string()),
            a.tau_delta0_pa.map_or("–".into(), kpa),
            b.tau_delta0_pa.map_or("–".into(), kpa),
            percent(tau),
            percent(f_max),
            percent(relative_change(Some(b.h_delta0_m), Some(a.h_delta0_m))),
            a.porosity,
            b.porosity,
        );
    }
    if !changes.is_empty() {
        let rubbles: std::collections::BTreeSet<&str> = pairs.iter().map(|p| p.1.case.rubble.as_str()).collect();
        let (mean, lo, hi) = mean_and_range(&changes);
        let _ = writeln!(
            md,
            "\nMean change of τ_δ0 over {} pair{} on {} rubble{}: {} (from {} to {}).\n",
            changes.len(),
            plural(changes.len()),
            rubbles.len(),
            plural(rubbles.len()),
            percent(Some(mean)),
            percent(Some(lo)),
            percent(Some(hi)),
        );
    }
    change_with_mu_table(md, &by_mu);
}

/// One row of `formation_pairs_table`: the relative changes of τ_δ0 and F_MAX on `rubble`
/// punched at `mu` (formed at the smaller μ against as formed).
#[derive(Debug, Clone, PartialEq)]
struct PairChange<'a> {
    rubble: &'a str,
    mu: f64,
    tau: Option<f64>,
    f_max: Option<f64>,
}

/// How the change of `formation_pairs_table` moves with the punch μ: on each rubble with
/// pairs at two or more μ, the change at each larger μ less the change at the next smaller
/// one, in percentage points (of τ_δ0 and of F_MAX).
fn change_with_mu_table(md: &mut String, changes: &[PairChange]) {
    // Each rubble once, in the order it first appears (`dedup` would keep a rubble twice if
    // its pairs were not listed together).
    let mut rubbles: Vec<&str> = Vec::new();
    for c in changes {
        if !rubbles.contains(&c.rubble) {
            rubbles.push(c.rubble);
        }
    }
    let points = |a: Option<f64>, b: Option<f64>| match (a, b) {
        (Some(a), Some(b)) if (b - a).is_finite() => signed(100.0 * (b - a), 1),
        _ => "–".into(),
    };
    let mut rows = Vec::new();
    for rubble in rubbles {
        let mut of: Vec<_> = changes.iter().filter(|c| c.rubble == rubble).collect();
        of.sort_by(|a, b| a.mu.total_cmp(&b.mu));
        for w in of.windows(2) {
            rows.push(format!(
                "| {rubble} | {} → {} | {} | {} |",
                w[0].mu,
                w[1].mu,
                points(w[0].tau, w[1].tau),
                points(w[0].f_max, w[1].f_max)
            ));
        }
    }
    if rows.is_empty() {
        return;
    }
    let _ = writeln!(
        md,
        "On each rubble with pairs at two μ, how the change moves with the punch μ: the change at \
         the larger μ less that at the smaller, in percentage points.\n"
    );
    let _ = writeln!(md, "| rubble | μ | τ_δ0 change (points) | F_MAX change (points) |");
    let _ = writeln!(md, "|---|---|---|---|");
    for r in rows {
        let _ = writeln!(md, "{r}");
    }
    let _ = writeln!(md);
}

/// The table of means: one row per μ over `runs`, beside the reference, and whether the means
/// rise with μ. Returns (runs, mean τ_δ0 in Pa) for each μ, NaN where none finished.
pub(super) fn means_table(md: &mut String, mus: &[f64], runs: &[&Finished]) -> Vec<(usize, f64)> {
    let _ = writeln!(
        md,
        "| μ | runs | τ̄_δ0 (kPa) | sd (kPa) | 95 % CI (kPa) | reference τ̄_δ0 (kPa) | reference runs | difference |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|");
    let mut rows = Vec::new();
    for &mu in mus {
        let v: Vec<f64> = runs
            .iter()
            .filter(|f| f.case.friction == mu)
            .filter_map(|f| f.summary.tau_delta0_pa)
            .collect();
        let (mean, sd, ci) = mean_sd_ci(&v);
        rows.push((v.len(), mean));
        let reference = reference_at(mu);
        let diff = difference(mu, mean);
        let ci = if ci.is_finite() {
            format!("{} … {}", kpa(mean - ci), kpa(mean + ci))
        } else {
            "–".into()
        };
        let _ = writeln!(
            md,
            "| {mu} | {} | {} | {} | {ci} | {} | {} | {diff} |",
            v.len(),
            kpa(mean),
            kpa(sd),
            reference.map_or("–".into(), |r| kpa(r.1)),
            reference.map_or("–".into(), |r| r.2.to_string()),
        );
    }
    let means: Vec<f64> = rows.iter().map(|r| r.1).collect();
    let _ = writeln!(md, "\nRise of τ̄_δ0 with μ: {}.\n", rise_verdict(mus, &means));
    rows
}

/// The goal of method §6 for one protocol: the μ whose mean τ̄_δ0 is within 10 % of the
/// reference's, and the μ with no finished run.
fn goal_verdict(mus: &[f64], means: &[(usize, f64)]) -> String {
    let within = |mu: f64, mean: f64| reference_at(mu).is_some_and(|r| (mean / r.1 - 1.0).abs() <= 0.10);
    let list = |pick: &dyn Fn(f64, f64) -> bool| -> Vec<String> {
        mus.iter()
            .zip(means)
            .filter(|(&mu, &(_, mean))| pick(mu, mean))
            .map(|(mu, _)| mu.to_string())
            .collect()
    };
    let met = list(&|mu, mean| mean.is_finite() && within(mu, mean));
    let missed = list(&|mu, mean| mean.is_finite() && !within(mu, mean));
    let none = list(&|_, mean| !mean.is_finite());
    let mut parts = Vec::new();
    match (met.is_empty(), missed.is_empty()) {
        (_, true) if !met.is_empty() => parts.push(format!("met at every μ with runs ({})", met.join(", "))),
        (true, _) if !missed.is_empty() => parts.push(format!("missed at μ {}", missed.join(", "))),
        (false, false) => parts.push(format!(
            "met at μ {}; missed at μ {}",
            met.join(", "),
            missed.join(", ")
        )),
        _ => {}
    }
    if !none.is_empty() {
        parts.push(format!("no run yet at μ {}", none.join(", ")));
    }
    parts.join("; ")
}

/// The protocols side by side: for each μ the mean τ̄_δ0, its difference from the reference
/// and the runs behind it; whether the goal (each mean within 10 %) is met and the rise with μ
/// reproduced.
fn glance(mus: &[f64], protocols: &[(&str, Vec<(usize, f64)>)]) -> String {
    let mut md = String::from("## At a glance\n\n| protocol |");
    for mu in mus {
        let _ = write!(md, " μ = {mu} |");
    }
    md.push_str(" each mean within 10 % | rise with μ |\n|---|");
    md.push_str(&"---|".repeat(mus.len() + 2));
    md.push('\n');
    for (name, rows) in protocols {
        let _ = write!(md, "| {name} |");
        for (&mu, &(n, mean)) in mus.iter().zip(rows) {
            if mean.is_finite() {
                let _ = write!(
                    md,
                    " {} kPa, {} ({n} run{}) |",
                    kpa(mean),
                    difference(mu, mean),
                    plural(n)
                );
            } else {
                md.push_str(" – |");
            }
        }
        let means: Vec<f64> = rows.iter().map(|r| r.1).collect();
        let _ = writeln!(md, " {} | {} |", goal_verdict(mus, rows), rise_verdict(mus, &means));
    }
    md.push('\n');
    md
}

/// Writes `<root>/<name>.md` and its pictures.
pub fn write(root: &Path, m: &Manifest, rows: &[Finished], command_manifest: &str) -> Result<(), String> {
    let native = |variant: &str| -> Vec<&Finished> {
        rows.iter()
            .filter(|f| f.case.variant == variant && f.case.engine == "native")
            .collect()
    };
    let base = native("base");
    let as_saved = native(AS_SAVED);
    let mut mus = m.frictions.clone();
    mus.sort_by(f64::total_cmp);
    let rubbles_with_runs = m
        .rubbles
        .iter()
        .filter(|r| base.iter().any(|f| f.case.rubble == r.name))
        .count();
    let mut md = String::new();
    let _ = writeln!(md, "# Mean shear strength against the reference's Table 2\n");
    let _ = writeln!(
        md,
        "Generated by `keelsim sweep {command_manifest}` from the run folders listed in \
         `{}_results.csv`. τ_δ0 = F_MAX / (π d h_δ0) per run (method §4); the mean over the \
         rubbles with its sample standard deviation and the 95 % confidence interval of the \
         mean (Student's t, n − 1 degrees of freedom). {} finished runs (variant base) on {} of the manifest's {} \
         rubbles, and {} of variant `{AS_SAVED}`.\n",
        m.name,
        base.len(),
        rubbles_with_runs,
        m.rubbles.len(),
        as_saved.len()
    );
    let glance_at = md.len();
    let _ = writeln!(md, "## keelsim's default protocol: re-settled below the formation μ\n");
    let mut protocols = vec![(
        "keelsim's default (re-settled below the formation μ)",
        means_table(&mut md, &mus, &base),
    )];
    let resettled: Vec<String> = base
        .iter()
        .filter_map(|f| {
            let s = f.summary.settle.as_ref()?;
            Some(format!(
                "{} at μ {} ({:.1} s)",
                f.case.rubble, f.case.friction, s.simulated_time
            ))
        })
        .collect();
    if !resettled.is_empty() {
        let _ = writeln!(
            md,
            "Runs at a μ below the one their rubble formed with let the rubble form again at the \
             punch μ first (`punch.settle_at_lower_friction`, default on: a rubble at rest at \
             μ_g compacts under its buoyancy at a smaller μ), and their h_δ0 and η are those of \
             the re-settled rubble: {}.\n",
            resettled.join(", ")
        );
    }
    if !as_saved.is_empty() {
        // The reference punched each saved rubble with every μ as it was: the as-saved runs
        // below μ_g, and the base runs that did not re-settle (μ ≥ μ_g, the same computation).
        let protocol: Vec<&Finished> = base
            .iter()
            .chain(&as_saved)
            .filter(|f| f.summary.settle.is_none())
            .copied()
            .collect();
        let _ = writeln!(md, "## The reference's protocol: every μ on the rubble as saved\n");
        let _ = writeln!(
            md,
            "The reference punched each generated rubble with every μ as it was. Here the runs of \
             variant `{AS_SAVED}` (`punch.settle_at_lower_friction = false`: the saved state \
             punched at a μ below the one it formed with; h_δ0 and η are those of the saved \
             rubble) stand in for the re-settled ones, beside the runs that needed no re-settle.\n"
        );
        protocols.push((
            "the reference's (every μ on the rubble as saved)",
            means_table(&mut md, &mus, &protocol),
        ));
    }
    let mu_low = mus.first().copied().unwrap_or(f64::NAN);
    let formed = formed_at_lowest(rows, mu_low);
    // Its runs above the smallest μ (the base runs at the smallest μ are in the default table).
    let formed_above: Vec<&Finished> = formed.iter().filter(|f| f.case.variant != "base").copied().collect();
    if !formed.is_empty() {
        let variants: std::collections::BTreeSet<&str> = formed_above.iter().map(|f| f.case.variant.as_str()).collect();
        let _ = writeln!(md, "## Every μ on the rubble formed at μ = {mu_low}\n");
        let _ = writeln!(
            md,
            "A rubble at rest at μ_g stays at rest at any larger μ, not at a smaller one, so one \
             saved rubble punched at every μ (the reference's protocol) is at rest at every μ \
             only if it formed at the smallest. Here each rubble forms again at μ = {mu_low} \
             (the re-settle of its base run at μ = {mu_low}) and is punched at every μ from that \
             state: the base runs at μ = {mu_low} and, at larger μ, the runs of variant {} \
             (`punch.settle_friction = {mu_low}`); h_δ0 and η are those of the re-settled \
             rubble.\n",
            variants.iter().map(|v| format!("`{v}`")).collect::<Vec<_>>().join(", ")
        );
        protocols.push((
            "every μ on the rubble formed at the smallest μ",
            means_table(&mut md, &mus, &formed),
        ));
        let pairs = paired_as_saved(&formed_above, &base);
        if !pairs.is_empty() {
            formation_pairs_table(&mut md, mu_low, &pairs);
        }
    }

    md.insert_str(glance_at, &glance(&mus, &protocols));

    // Pictures.
    // One marker series per μ, and the as-saved runs and the runs on the rubble formed at the
    // smallest μ (if any) of that μ in dashed series of its colour.
    let by_mu = |f: &dyn Fn(&Finished) -> Option<(f64, f64)>| -> Vec<Series> {
        let series = |runs: &[&Finished], mu: f64, i: usize, label: &str| Series {
            name: format!("μ = {mu}{label}"),
            points: runs
                .iter()
                .filter(|r| r.case.friction == mu)
                .filter_map(|r| f(r))
                .collect(),
            dashed: !label.is_empty(),
            markers: true,
            colour: Some(i),
            tags: Vec::new(),
        };
        let mut out: Vec<Series> = mus
            .iter()
            .enumerate()
            .map(|(i, &mu)| series(&base, mu, i, ""))
            .collect();
        let formed_label = format!(", formed at μ = {mu_low}");
        for (runs, label) in [(&as_saved, ", as saved"), (&formed_above, formed_label.as_str())] {
            out.extend(
                mus.iter()
                    .enumerate()
                    .map(|(i, &mu)| series(runs, mu, i, label))
                    .filter(|s| !s.points.is_empty()),
            );
        }
        out
    };
    let mut fmax = by_mu(&|r| r.summary.f_max_n.map(|f| (r.summary.h_delta0_m, f / 1e3)));
    let mut fmax_title = "F_MAX against keel thickness".to_string();
    // F_α in colours after those of the μ, so that no curve takes a μ's colour.
    if let Some((eta, curves)) = cone_buoyancy_curves(&base, mus.len()) {
        fmax_title = format!("F_MAX against keel thickness; F_α at the mean porosity {eta:.2}");
        fmax.extend(curves);
    }
    let pictures = [
        (
            "fmax_h",
            figure::line_plot(&fmax_title, "h_δ0 [m]", "F [kN]", &fmax, true),
        ),
        (
            "tau_h",
            figure::line_plot(
                "Shear strength against keel thickness",
                "h_δ0 [m]",
                "τ_δ0 [kPa]",
                &by_mu(&|r| r.summary.tau_delta0_pa.map(|t| (r.summary.h_delta0_m, t / 1e3))),
                true,
            ),
        ),
        (
            "tau_porosity",
            figure::line_plot(
                "Shear strength against porosity",
                "η [–]",
                "τ_δ0 [kPa]",
                &by_mu(&|r| r.summary.tau_delta0_pa.map(|t| (r.summary.porosity, t / 1e3))),
                true,
            ),
        ),
    ];
    let _ = writeln!(md, "## Pictures\n");
    for (tag, svg) in pictures {
        let file = format!("{}_{tag}.svg", m.name);
        std::fs::write(root.join(&file), svg?).map_err(|e| e.to_string())?;
        let _ = writeln!(md, "![{tag}]({file})\n");
    }

    let (protocol, runs) = if formed.is_empty() {
        ("keelsim's default protocol".to_string(), &base)
    } else {
        (format!("the rubbles formed at μ = {mu_low}"), &formed)
    };
    mean_fields_section(&mut md, root, m, &mus, &protocol, runs)?;

    // The runs.
    let _ = writeln!(md, "## The runs\n");
    let _ = writeln!(
        md,
        "| rubble | μ | rubble punched | blocks | h_δ0 (m) | porosity | F_MAX (kN) | plateau reached | τ_δ0 (kPa) |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|");
    let mut all: Vec<&Finished> = base.iter().chain(&as_saved).copied().collect();
    all.extend(&formed_above);
    let order = |f: &Finished| m.rubbles.iter().position(|r| r.name == f.case.rubble);
    all.sort_by(|a, b| {
        (order(a), a.case.friction, a.case.variant != "base")
            .partial_cmp(&(order(b), b.case.friction, b.case.variant != "base"))
            .unwrap_or(std::cmp::Ordering::Equal)
    });
    for r in &all {
        let s = &r.summary;
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {:.2} | {:.3} | {} | {} | {} |",
            r.case.rubble,
            r.case.friction,
            match (&s.settle, s.rubble_friction) {
                (Some(_), Some(m)) => format!("re-settled at μ {m}"),
                (Some(_), None) => "re-settled".into(),
                (None, Some(m)) => format!("as saved (μ {m})"),
                (None, None) => "as saved".into(),
            },
            s.blocks,
            s.h_delta0_m,
            s.porosity,
            s.f_max_n.map_or("–".into(), |f| format!("{:.1}", f / 1e3)),
            s.plateau_reached.map_or("–".into(), |b| b.to_string()),
            s.tau_delta0_pa.map_or("–".into(), kpa),
        );
    }
    compute_section(&mut md, root, m, &all);
    crate::checkpoint::write_file_whole(&root.join(format!("{}.md", m.name)), md)
}

/// F_α (kN) against h_δ0 over the h_δ0 range of `runs` (widened by a fifth), at their mean
/// porosity, for each cone angle α of the first run, with its d and the default densities:
/// dashed lines in palette colours from `colour0`. Returns the mean porosity and the curves;
/// None without runs.
pub(super) fn cone_buoyancy_curves(runs: &[&Finished], colour0: usize) -> Option<(f64, Vec<Series>)> {
    let s = &runs.first()?.summary;
    let eta = runs.iter().map(|r| r.summary.porosity).sum::<f64>() / runs.len() as f64;
    let (h0, h1) = runs.iter().fold((f64::INFINITY, 0.0f64), |a, r| {
        (a.0.min(r.summary.h_delta0_m), a.1.max(r.summary.h_delta0_m))
    });
    let (h0, h1) = (0.8 * h0, 1.2 * h1);
    let phys = crate::dynamics::Physics::default();
    let curves = s
        .cone_buoyancy_n
        .iter()
        .enumerate()
        .map(|(k, &(alpha, _))| Series {
            name: format!("F_α, α = {alpha}°"),
            points: (0..=20)
                .map(|i| {
                    let h = h0 + (h1 - h0) * i as f64 / 20.0;
                    let f = crate::analysis::cone_buoyancy(
                        alpha.to_radians(),
                        h,
                        s.indenter_diameter_m,
                        eta,
                        phys.water_density,
                        phys.ice_density,
                        phys.gravity,
                    );
                    (h, f / 1e3)
                })
                .collect(),
            dashed: true,
            markers: false,
            colour: Some(colour0 + k),
            tags: Vec::new(),
        })
        .collect();
    Some((eta, curves))
}

/// The δ (m) of the mean fields: the largest of these at which every run has a field.
const MEAN_FIELD_DELTAS: [f64; 7] = [0.7, 0.6, 0.5, 0.4, 0.3, 0.2, 0.1];

/// Per μ, the mean of v_r/δ over `runs` (those of `protocol`) at the largest δ all of them
/// have a field at (`report::mean_field`), as a map with its contours.
pub(super) fn mean_fields_section(
    md: &mut String,
    root: &Path,
    m: &Manifest,
    mus: &[f64],
    protocol: &str,
    runs: &[&Finished],
) -> Result<(), String> {
    let mut wrote = false;
    for &mu in mus {
        let dirs: Vec<&Path> = runs
            .iter()
            .filter(|r| r.case.friction == mu)
            .map(|r| r.case.dir.as_path())
            .collect();
        if dirs.len() < 2 {
            continue;
        }
        let Some(delta) = MEAN_FIELD_DELTAS
            .into_iter()
            .find(|&d| dirs.iter().all(|dir| RunFolder::new(dir).field_csv(d).exists()))
        else {
            continue;
        };
        if !wrote {
            let _ = writeln!(md, "## Mean displacement fields\n");
            let _ = writeln!(
                md,
                "The downward displacement of the block vertices v_r, binned on their initial \
                 position (r from the axis, y) and divided by δ, averaged over the runs of \
                 {protocol} at each μ (a bin is kept where at least half of the runs have \
                 vertices); the white lines are v_r/δ = {} of the field smoothed over 3 × 3 \
                 bins. 1 at the indenter: the rubble moves with it; 0: at rest.\n",
                crate::report::FIELD_CONTOURS.map(|c| c.to_string()).join(", ")
            );
            wrote = true;
        }
        let field = crate::report::mean_field(&dirs, delta)?;
        let tag = format!("mean_field_{}", super::mu_tag(mu));
        let file = format!("{}_{tag}.svg", m.name);
        let title = format!(
            "Mean v_r/δ at δ = {} mm, μ = {mu}, {} runs",
            (delta * 1e3).round(),
            dirs.len()
        );
        std::fs::write(root.join(&file), crate::report::mean_field_map(&title, &field)?).map_err(|e| e.to_string())?;
        let _ = writeln!(md, "![{tag}]({file})\n");
    }
    Ok(())
}

/// Steps of a phase against the steps its simulated time needs: a record resumed before wall
/// time was carried across the legs of a run kept only its last leg's steps and wall time.
/// Returns the fraction recorded (1 for a whole record).
fn recorded_fraction(steps: u64, simulated_s: f64, dt_s: f64) -> f64 {
    if simulated_s <= 0.0 || dt_s <= 0.0 {
        return 1.0;
    }
    (steps as f64 * dt_s / simulated_s).min(1.0)
}

/// Simulated duration of a finished punch (s), from the last row of its force record.
fn punch_duration_s(dir: &Path, start_time: f64) -> Option<f64> {
    let text = std::fs::read_to_string(RunFolder::new(dir).force_csv()).ok()?;
    let last = text.lines().last()?;
    let t: f64 = last.split(',').nth(1)?.parse().ok()?;
    Some(t - start_time)
}

/// The generation record of rubble entry `r`: from its generation folder, or for a given rubble
/// from the run folder the rubble was saved in.
fn generation_of(root: &Path, r: &super::RubbleEntry) -> Option<crate::experiment::GenerationOutcome> {
    RunFolder::new(super::rubbles_report::generate_dir(root, r))
        .read_record()
        .ok()?
        .generation
}

/// The time step rubble entry `r` was generated with: the generation-only `rubble.dt_s` of
/// the scenario in its generation folder, else that scenario's `numerics.dt_s`.
fn generation_dt(root: &Path, r: &super::RubbleEntry) -> Option<f64> {
    let (text, name) = RunFolder::new(super::rubbles_report::generate_dir(root, r))
        .read_scenario()
        .ok()?;
    let sc = crate::scenario::Scenario::parse(&text, &name).ok()?;
    let physics = sc.physics(&name).ok()?;
    let numerics = sc.numerics(&name).ok()?;
    let (_, g) = sc.generation(&name, &physics).ok()??;
    Some(g.dt.unwrap_or(numerics.dt))
}

/// "## Compute": the wall time of each rubble's generation and punches, and in all; records
/// that kept only their last leg are marked as lower bounds, with the steps they cover.
pub(super) fn compute_section(md: &mut String, root: &Path, m: &Manifest, finished: &[&Finished]) {
    let _ = writeln!(md, "\n## Compute\n");
    let _ = writeln!(
        md,
        "Wall time on the machine that ran them (2 cores, shared with other work). \"≥\" marks a \
         record that kept only the last leg of a run resumed over several sessions (written \
         before the wall time was carried across legs): it is a lower bound, and the share of \
         the steps it covers is given.\n"
    );
    let _ = writeln!(
        md,
        "| rubble | blocks | generation (min) | punches | punch wall (min) |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|");
    let mut total = 0.0;
    let mut any_partial = false;
    let mut fmt = |wall_s: f64, frac: f64| {
        total += wall_s;
        if frac < 0.98 {
            any_partial = true;
            format!("≥ {:.0} ({:.0} % of the steps)", wall_s / 60.0, 100.0 * frac)
        } else {
            format!("{:.0}", wall_s / 60.0)
        }
    };
    for r in &m.rubbles {
        let runs: Vec<&&Finished> = finished.iter().filter(|f| f.case.rubble == r.name).collect();
        let Some(first) = runs.first() else { continue };
        // A generation with its own Δt (`rubble.dt_s`) takes fewer steps than the punch's
        // Δt would; its re-settle with the punch numerics (a fraction of a second) is left
        // out of the count, so that a whole record is never taken for a partial one.
        let dt = generation_dt(root, r).unwrap_or(first.summary.dt_s);
        let gen = generation_of(root, r)
            .map(|g| fmt(g.wall_time_s, recorded_fraction(g.steps, g.simulated_time, dt)))
            .unwrap_or_else(|| "–".into());
        let punches: Vec<String> = runs
            .iter()
            .filter_map(|f| {
                let p = f.summary.punch.as_ref()?;
                let sim = punch_duration_s(&f.case.dir, p.start_time).unwrap_or(0.0);
                let punch = fmt(p.wall_time_s, recorded_fraction(p.steps, sim, f.summary.dt_s));
                Some(match (&f.summary.settle, f.summary.settle_reused_from.as_deref()) {
                    (Some(_), Some(donor)) => format!(
                        "μ {} {}: {punch} (punch; the re-settle copied from {})",
                        f.case.friction,
                        f.case.variant,
                        Path::new(donor).file_name().map_or("–".into(), |n| n.to_string_lossy())
                    ),
                    (Some(s), None) => format!(
                        "μ {}: {} + {punch} (re-settle + punch)",
                        f.case.friction,
                        fmt(s.wall_time_s, 1.0)
                    ),
                    (None, _) if f.case.variant == AS_SAVED => format!("μ {} as saved: {punch}", f.case.friction),
                    (None, _) if f.case.variant == "base" => format!("μ {}: {punch}", f.case.friction),
                    (None, _) => format!("μ {} {}: {punch}", f.case.friction, f.case.variant),
                })
            })
            .collect();
        let _ = writeln!(
            md,
            "| {} | {} | {gen} | {} | {} |",
            r.name,
            first.summary.blocks,
            runs.len(),
            punches.join("; ")
        );
    }
    let _ = writeln!(
        md,
        "\nIn all {}{:.1} h of wall time for the finished runs above.",
        if any_partial { "≥ " } else { "" },
        total / 3600.0
    );
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_rise_with_mu_is_judged_over_the_mu_that_have_runs() {
        let mus = [0.1, 0.3, 0.6];
        assert_eq!(rise_verdict(&mus, &[1.0, 1.2, 1.4]), "reproduced");
        assert_eq!(rise_verdict(&mus, &[1.0, 1.2, 1.1]), "not reproduced");
        assert_eq!(
            rise_verdict(&mus, &[1.0, 1.2, f64::NAN]),
            "reproduced over μ = 0.1, 0.3 (μ = 0.6 has no finished run yet)"
        );
        assert_eq!(
            rise_verdict(&mus, &[1.0, f64::NAN, f64::NAN]),
            "not enough finished runs to tell"
        );
    }

    #[test]
    fn the_goal_is_judged_at_each_mu_against_ten_percent() {
        let mus = [0.1, 0.3, 0.6];
        // 1.17, 1.44, 1.67 kPa: −7 %, −18 %, +9.6 %.
        assert_eq!(
            goal_verdict(&mus, &[(4, 1090.0), (4, 1180.0), (4, 1830.0)]),
            "met at μ 0.1, 0.6; missed at μ 0.3"
        );
        assert_eq!(
            goal_verdict(&mus, &[(4, 1090.0), (1, 1330.0), (0, f64::NAN)]),
            "met at every μ with runs (0.1, 0.3); no run yet at μ 0.6"
        );
        assert_eq!(
            goal_verdict(&mus, &[(4, 900.0), (4, 1100.0), (4, 1300.0)]),
            "missed at μ 0.1, 0.3, 0.6"
        );
    }

    #[test]
    fn the_change_with_mu_is_told_on_rubbles_with_two_mu_only() {
        let c = |rubble, mu, tau: f64, f_max: f64| PairChange {
            rubble,
            mu,
            tau: Some(tau),
            f_max: Some(f_max),
        };
        let mut md = String::new();
        // Listed out of μ order on "a"; "b" has one μ and no row.
        change_with_mu_table(
            &mut md,
            &[
                c("a", 0.6, 0.22, 0.039),
                c("a", 0.3, 0.248, 0.063),
                c("b", 0.3, 0.2, 0.03),
            ],
        );
        assert!(md.contains("| a | 0.3 → 0.6 | -2.8 | -2.4 |"), "{md}");
        assert!(!md.contains("| b |"), "{md}");
        let mut none = String::new();
        change_with_mu_table(&mut none, &[c("b", 0.3, 0.2, 0.03)]);
        assert!(none.is_empty());
    }

    #[test]
    fn a_generation_is_counted_at_its_own_time_step() {
        let root = std::env::temp_dir().join(format!("keelsim_gen_dt_{}", std::process::id()));
        let dir = root.join("runs/r/generate");
        std::fs::create_dir_all(&dir).unwrap();
        let tiny = include_str!("../../tests/data/tiny_sweep.toml");
        let entry: super::super::RubbleEntry = toml::from_str("name = \"r\"\nscenario = \"tiny.toml\"").unwrap();
        std::fs::write(dir.join("scenario.toml"), tiny).unwrap();
        assert_eq!(generation_dt(&root, &entry), Some(2e-4));
        let own = tiny.replace("[rubble]\n", "[rubble]\ndt_s = 4e-4\n");
        std::fs::write(dir.join("scenario.toml"), own).unwrap();
        assert_eq!(generation_dt(&root, &entry), Some(4e-4));
        // 17.05 s at 4e-4 s and a 0.5 s re-settle at 2e-4 s: a whole record.
        assert_eq!(recorded_fraction(42_625 + 2_500, 17.55, 4e-4), 1.0);
        let _ = std::fs::remove_dir_all(&root);
    }

    #[test]
    fn a_record_of_the_last_leg_only_is_told_apart() {
        // 11 s of punch at Δt = 2e-4 s is 55 000 steps.
        assert_eq!(recorded_fraction(55_000, 11.0, 2e-4), 1.0);
        assert!((recorded_fraction(17_600, 11.0, 2e-4) - 0.32).abs() < 1e-12);
        assert_eq!(recorded_fraction(10, 0.0, 2e-4), 1.0);
    }
}
