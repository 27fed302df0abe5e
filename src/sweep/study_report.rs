//! The study report (`report = "study"`): the reference's whole study at full scale, from one
//! ensemble of rubbles punched at several μ (a paired design: the same rubbles at every μ).
//!
//! - **Table 2**: τ̄_δ0 per μ with its spread and 95 % confidence interval against the
//!   reference, and the rise of τ_δ0 from one μ to the next as paired differences.
//! - **Strength against keel depth and porosity** (the reference's Figs. 8, 9, 11): F_MAX and
//!   τ_δ0 against h_δ0 with the cone buoyancy F_α, τ_δ0 against η with a least-squares line
//!   and R² per μ, for all rubbles and the mixed ones alone; homogeneous rubbles (all blocks
//!   equal, `rubble.uniform`) are drawn as hollow markers.
//! - **Deformation** (Figs. 16–18): over the configurations punched farthest, the mean
//!   keel-bottom profile v̄_b(r) at several δ, the mean compaction (v̄_b − δ)/h_δ0 and the
//!   failure angle α_t against δ, with their spread; the δ at which F first reaches F_MAX.
//! - **Penalty study**: rubbles punched with another penalty s (variants that set
//!   `numerics.penalty_n_m2`) beside their base runs: τ_δ0 at each s and its change from one s to the
//!   next, against the spread of τ_δ0 between configurations at one s.
//!
//! Runs of different travel are compared on the travel all of them reached: F_MAX (and
//! τ_δ0) are taken by the run's own plateau rule over δ ≤ that common travel, from its force
//! record. Every number is read from the sweep's run folders.

use super::table2_report::{self as t2, kpa, plural};
use super::{percent, Finished, Manifest};
use crate::analysis::{self, BottomProfile};
use crate::experiment::run_folder::RunFolder;
use crate::figure::{self, Series};
use crate::scene::rubble::RubbleSpec;
use crate::stats::{linear_fit, mean_and_range, mean_sd_ci, multiple_fit, LinearFit};
use std::fmt::Write as _;
use std::path::Path;

/// The threshold of the failure angle (method §4), for the text.
const V_T_MM: f64 = 100.0;

/// Runs whose travel ends within this of the farthest (m) count as punched as far: half the
/// default record interval.
const HALF_MM: f64 = 5e-4;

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

/// Mean and sample sd over runs of one quantity, "mean ± sd" with `digits` decimals.
fn mean_pm(v: &[f64], digits: usize) -> String {
    let (m, sd, _) = mean_sd_ci(v);
    match (m.is_finite(), sd.is_finite()) {
        (true, true) => format!("{m:.digits$} ± {sd:.digits$}"),
        (true, false) => format!("{m:.digits$}"),
        _ => "–".into(),
    }
}

/// "τ = a + b x, R² = r (n runs)" for a fit in kPa.
fn fit_text(fit: Option<LinearFit>, unit_x: &str) -> String {
    match fit {
        Some(f) => format!(
            "{:.2} {:+.2} {unit_x} (R² = {:.2}, {} runs)",
            f.intercept, f.slope, f.r2, f.n
        ),
        None => "– (fewer than two runs)".into(),
    }
}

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
fn fit_line(name: String, fit: &LinearFit, colour: usize) -> Series {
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

fn write_svg(root: &Path, m: &Manifest, md: &mut String, tag: &str, svg: Result<String, String>) -> Result<(), String> {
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
         confidence interval of the mean (Student's t).\n",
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
    rubbles_section(&mut md, m, &base);
    let mut glance = table2_section(&mut md, &mus, &base);
    strength_section(&mut md, root, m, &mus, &base)?;
    deformation_section(&mut md, root, m, &mus, &base)?;
    glance.extend(penalty_section(&mut md, &runs));
    if !glance.is_empty() {
        let list: String = glance.iter().map(|l| format!("- {l}\n")).collect();
        md.insert_str(glance_at, &format!("## At a glance\n\n{list}\n"));
    }
    runs_section(&mut md, m, &runs, window_m);
    let all: Vec<&Finished> = records.iter().map(|r| r.0).collect();
    t2::compute_section(&mut md, root, m, &all);
    crate::checkpoint::write_file_whole(&root.join(format!("{}.md", m.name)), md)
}

/// What the porosity paragraphs group and fit a rubble by.
struct Keel {
    porosity: f64,
    h_m: f64,
    homogeneous: bool,
    resettled: bool,
    release_speed: Option<f64>,
}

/// The rubbles: how each formed and its keel, and the porosity they span.
fn rubbles_section(md: &mut String, m: &Manifest, base: &[&Run]) {
    let _ = writeln!(md, "## The rubbles\n");
    let _ = writeln!(
        md,
        "Each rubble's keel as its lowest-μ run punched it. \"re-settled\": formed at a larger μ \
         and formed again at the punch μ before it (`punch.settle_friction` or \
         `settle_at_lower_friction`); \"as formed\": punched as the generation saved it. Release \
         speed and spin: the largest random component of each block's velocity at release.\n"
    );
    let _ = writeln!(
        md,
        "| rubble | blocks | blocks are | formed | seed | release speed (m/s) | release spin (rad/s) | h (m) | h_δ0 (m) | η | μ run |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|---|---|");
    let mut keels: Vec<Keel> = Vec::new();
    for r in &m.rubbles {
        let mut of: Vec<&&Run> = base.iter().filter(|x| x.rubble() == r.name).collect();
        of.sort_by(|a, b| a.mu().total_cmp(&b.mu()));
        let Some(first) = of.first() else { continue };
        let s = &first.common.summary;
        let formed = match (&s.settle, s.rubble_friction) {
            (Some(_), Some(mu)) => format!("re-settled at μ {}", first.mu().min(mu)),
            (Some(_), None) => "re-settled".into(),
            (None, Some(mu)) => format!("as formed at μ {mu}"),
            (None, None) => "as formed".into(),
        };
        let spec = first.spec.as_ref();
        let opt = |v: Option<String>| v.unwrap_or_else(|| "–".into());
        let _ = writeln!(
            md,
            "| {} | {} | {} | {formed} | {} | {} | {} | {:.2} | {:.2} | {:.3} | {} |",
            r.name,
            s.blocks,
            if first.homogeneous() { "equal" } else { "mixed" },
            opt(spec.map(|g| g.seed.to_string())),
            opt(spec.map(|g| g.release_speed.to_string())),
            opt(spec.map(|g| g.release_spin.to_string())),
            s.h_m,
            s.h_delta0_m,
            s.porosity,
            of.iter().map(|x| x.mu().to_string()).collect::<Vec<_>>().join(", "),
        );
        keels.push(Keel {
            porosity: s.porosity,
            h_m: s.h_m,
            homogeneous: first.homogeneous(),
            resettled: s.settle.is_some(),
            release_speed: spec.map(|g| g.release_speed),
        });
    }
    if keels.is_empty() {
        let _ = writeln!(md, "\nNo run has finished yet.\n");
        return;
    }
    let eta: Vec<f64> = keels.iter().map(|k| k.porosity).collect();
    let (_, lo, hi) = mean_and_range(&eta);
    let group = |pick: &dyn Fn(&Keel) -> bool| -> String {
        let v: Vec<f64> = keels.iter().filter(|k| pick(k)).map(|k| k.porosity).collect();
        if v.is_empty() {
            "–".into()
        } else {
            format!("{} ({} rubble{})", mean_pm(&v, 3), v.len(), plural(v.len()))
        }
    };
    let _ = writeln!(
        md,
        "\nPorosity over the {} rubbles: {lo:.3} … {hi:.3}, mean {}. Mixed blocks {}, equal \
         blocks {}; re-settled {}, as formed {}.",
        keels.len(),
        mean_pm(&eta, 3),
        group(&|k| !k.homogeneous),
        group(&|k| k.homogeneous),
        group(&|k| k.resettled),
        group(&|k| !k.resettled),
    );
    let mut speeds: Vec<f64> = keels.iter().filter_map(|k| k.release_speed).collect();
    speeds.sort_by(f64::total_cmp);
    speeds.dedup();
    if speeds.len() > 1 {
        let by_speed: Vec<String> = speeds
            .iter()
            .map(|&v| {
                format!(
                    "{v} m/s: {}",
                    group(&|k| !k.homogeneous && !k.resettled && k.release_speed == Some(v))
                )
            })
            .collect();
        let _ = writeln!(
            md,
            "By release speed, mixed rubbles as formed: {}.",
            by_speed.join("; ")
        );
    }
    porosity_fit(md, &keels);
    let _ = writeln!(md);
}

/// What sets the porosity of the mixed rubbles punched as formed, where only the seed, the
/// keel depth and the release velocity change: the least-squares plane η = a + b h + c v
/// (h the keel depth, v the release speed; the spin rises with it), each coefficient with its
/// 95 % CI, and the change of η each brings over the span the rubbles cover.
fn porosity_fit(md: &mut String, keels: &[Keel]) {
    let set: Vec<(&Keel, f64)> = keels
        .iter()
        .filter(|k| !k.homogeneous && !k.resettled)
        .filter_map(|k| Some((k, k.release_speed?)))
        .collect();
    let x: Vec<Vec<f64>> = set.iter().map(|(k, v)| vec![k.h_m, *v]).collect();
    let eta: Vec<f64> = set.iter().map(|(k, _)| k.porosity).collect();
    let Some(fit) = multiple_fit(&x, &eta) else { return };
    let span = |j: usize| {
        let (_, lo, hi) = mean_and_range(&x.iter().map(|r| r[j]).collect::<Vec<_>>());
        (lo, hi)
    };
    let effect = |j: usize, unit: &str, digits: usize| {
        let (b, ci) = (fit.coefficients[j + 1], fit.ci[j + 1]);
        let (lo, hi) = span(j);
        format!(
            "{b:+.4} per {unit} (95 % CI {:+.4} … {:+.4}), {:+.3} over {lo:.digits$} … {hi:.digits$} {unit}",
            b - ci,
            b + ci,
            b * (hi - lo),
        )
    };
    let measurable = |j: usize| fit.coefficients[j + 1].abs() > fit.ci[j + 1];
    let verdict = match (measurable(0), measurable(1)) {
        (true, false) => "the keel depth sets the porosity here; the effect of the release velocity is not resolved against the scatter between seeds",
        (false, true) => "the release velocity sets the porosity here; the effect of the keel depth is not resolved against the scatter between seeds",
        (true, true) => "both the keel depth and the release velocity set the porosity here",
        (false, false) => "neither effect is resolved against the scatter between seeds",
    };
    let _ = writeln!(
        md,
        "Least-squares plane over the {} mixed rubbles punched as formed, η = {:.3} + b h + c v \
         (h the keel depth, v the release speed, its spin rising with it): b = {}; c = {}. \
         A coefficient whose CI excludes zero is an effect: {verdict}.",
        fit.n,
        fit.coefficients[0],
        effect(0, "m", 2),
        effect(1, "m/s", 1),
    );
}

/// Table 2 on every rubble and on the mixed ones, and the rise with μ as paired differences.
/// Returns the lines of "At a glance": each mean and each rise against the reference's.
fn table2_section(md: &mut String, mus: &[f64], base: &[&Run]) -> Vec<String> {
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

/// F_MAX and τ_δ0 against h_δ0 and τ_δ0 against η (the reference's Figs. 8, 9, 11).
fn strength_section(md: &mut String, root: &Path, m: &Manifest, mus: &[f64], base: &[&Run]) -> Result<(), String> {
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
    write_svg(
        root,
        m,
        md,
        "tau_porosity",
        figure::line_plot(
            "Shear strength against porosity, least-squares lines",
            "η [–]",
            "τ_δ0 [kPa]",
            &series,
            true,
        ),
    )?;
    let _ = writeln!(
        md,
        "Least-squares lines of τ_δ0 (kPa) against η (drawn): every rubble, {}; mixed rubbles \
         only, {}.\n",
        fits_text(&all_fits, "τ_δ0", "η"),
        fits_text(&mixed_fits, "τ_δ0", "η")
    );
    Ok(())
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
fn deformation_section(md: &mut String, root: &Path, m: &Manifest, mus: &[f64], base: &[&Run]) -> Result<(), String> {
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
        &format!("keel_bottom_{}", super::mu_tag(mu)),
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

/// The penalty study: τ_δ0 of each configuration at each s, and its change from one s to the
/// next against the spread between configurations at one s.
/// Returns the line of "At a glance": the changes with s against the spread at one s.
fn penalty_section(md: &mut String, runs: &[Run]) -> Vec<String> {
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

    #[test]
    fn the_porosity_plane_names_the_effect_its_interval_shows() {
        // η = 0.30 + 0.04 h with a ±0.002 wobble the release speed does not follow: the depth
        // is an effect, the speed is not; homogeneous and re-settled rubbles stay out.
        let keel = |h_m: f64, v: f64, wobble: f64| Keel {
            porosity: 0.30 + 0.04 * h_m + wobble,
            h_m,
            homogeneous: false,
            resettled: false,
            release_speed: Some(v),
        };
        let mut keels = vec![
            keel(1.5, 0.1, 0.002),
            keel(2.0, 0.2, -0.002),
            keel(2.5, 0.3, 0.002),
            keel(3.0, 0.1, -0.002),
            keel(3.5, 0.2, 0.002),
            keel(4.0, 0.3, -0.002),
        ];
        keels.push(Keel {
            homogeneous: true,
            ..keel(2.0, 0.2, 0.1)
        });
        keels.push(Keel {
            resettled: true,
            ..keel(2.0, 0.2, 0.1)
        });
        let mut md = String::new();
        porosity_fit(&mut md, &keels);
        assert!(md.contains("over the 6 mixed rubbles"), "{md}");
        assert!(
            md.contains("the keel depth sets the porosity here; the effect of the release velocity is not"),
            "{md}"
        );
        assert!(md.contains("over 1.50 … 4.00 m"), "{md}");
        // Too few rubbles for a degree of freedom: no paragraph.
        let mut md = String::new();
        porosity_fit(&mut md, &keels[..3]);
        assert!(md.is_empty());
    }

    #[test]
    fn a_mean_agrees_with_a_reference_inside_its_interval() {
        assert!(agreement(1.11, 0.07, 1.17).starts_with("agrees"));
        assert!(agreement(1.30, 0.07, 1.17).ends_with("above the reference)"));
        assert!(agreement(1.00, 0.07, 1.17).ends_with("below the reference)"));
        assert_eq!(agreement(1.1, f64::NAN, 1.17), "too few runs to tell");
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
