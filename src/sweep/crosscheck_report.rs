//! The cross-check report (`report = "crosscheck"`): native against rapier on the same
//! rubbles — F_MAX and τ_δ0 side by side in every protocol (a variant run by both engines),
//! their ratio with its 95 % confidence interval, the trends with μ and keel depth and the
//! rank order of the rubbles, the Table 2 means from each engine, the failure (keel bottom and
//! α_t at the last δ), the overlaid F(δ) curves, rapier's convergence in Δt and substeps (the
//! variants run by one engine), and the cost of each engine. Every number is read from the run
//! folders of the sweep; the text around them is fixed.

use super::{percent, punch_simulated_s, signed, Finished, Manifest};
use crate::experiment::run_folder::RunFolder;
use crate::figure::{self, Series};
use crate::stats::{mean_sd_ci, relative_change};
use std::fmt::Write as _;
use std::path::Path;

fn kn(v: Option<f64>) -> String {
    v.map_or("–".into(), |x| format!("{:.2}", x / 1e3))
}

fn read_force(dir: &Path) -> Vec<(f64, f64)> {
    let Ok(mut r) = csv::Reader::from_path(RunFolder::new(dir).force_csv()) else {
        return Vec::new();
    };
    r.records()
        .filter_map(|rec| {
            let rec = rec.ok()?;
            Some((rec[0].parse::<f64>().ok()? * 1e3, rec[2].parse::<f64>().ok()? / 1e3))
        })
        .collect()
}

/// Mean of a force curve over windows of `n` records (for a readable overlay).
fn smooth(p: &[(f64, f64)], n: usize) -> Vec<(f64, f64)> {
    p.chunks(n)
        .map(|c| {
            let k = c.len() as f64;
            (
                c.iter().map(|x| x.0).sum::<f64>() / k,
                c.iter().map(|x| x.1).sum::<f64>() / k,
            )
        })
        .collect()
}

/// "rises", "falls" or "mixed" for a sequence ordered by its abscissa.
fn trend(v: &[f64]) -> &'static str {
    if v.len() < 2 {
        "–"
    } else if v.windows(2).all(|w| w[1] > w[0]) {
        "rises"
    } else if v.windows(2).all(|w| w[1] < w[0]) {
        "falls"
    } else {
        "mixed"
    }
}

/// A ratio's statistics as "mean ± sd [lo … hi]" (the 95 % confidence interval of the mean).
fn ratio_stats(v: &[f64]) -> String {
    let (m, sd, ci) = mean_sd_ci(v);
    if v.is_empty() {
        "–".into()
    } else if ci.is_finite() {
        format!("{m:.3} ± {sd:.3} [{:.3} … {:.3}]", m - ci, m + ci)
    } else {
        format!("{m:.3}")
    }
}

/// The keel bottom's downward displacement (r in m, v_b in mm) at δ = `delta_m` of a run (its
/// `keel_bottom_<mm>mm.csv`).
fn read_keel_bottom(dir: &Path, delta_m: f64) -> Vec<(f64, f64)> {
    std::fs::read_to_string(RunFolder::new(dir).keel_bottom_csv(delta_m))
        .ok()
        .and_then(|t| crate::analysis::BottomProfile::from_csv(&t))
        .map_or(Vec::new(), |p| {
            p.r.into_iter().zip(p.v_b.iter().map(|v| v * 1e3)).collect()
        })
}

/// One rubble, protocol (a variant both engines ran) and μ, punched by both engines.
struct Pair<'a> {
    rubble: &'a str,
    protocol: &'a str,
    mu: f64,
    native: &'a Finished,
    rapier: &'a Finished,
}

impl Pair<'_> {
    fn f_ratio(&self) -> Option<f64> {
        Some(self.rapier.summary.f_max_n? / self.native.summary.f_max_n?)
    }
    fn tau_ratio(&self) -> Option<f64> {
        Some(self.rapier.summary.tau_delta0_pa? / self.native.summary.tau_delta0_pa?)
    }
}

/// Writes `<root>/<name>.md` and its pictures.
pub fn write(root: &Path, m: &Manifest, rows: &[Finished], command_manifest: &str) -> Result<(), String> {
    let variants = m.variants();
    // Protocols: the variants both engines run; the others are numerical variants of one engine.
    let is_protocol = |name: &str| {
        variants.iter().find(|v| v.name == name).is_some_and(|v| {
            let engines = v.engines.as_ref().unwrap_or(&m.engines);
            engines.iter().any(|e| e == "native") && engines.iter().any(|e| e == "rapier")
        })
    };
    let find_in = |variant: &str, rubble: &str, engine: &str, mu: f64| {
        rows.iter().find(|f| {
            f.case.variant == variant && f.case.rubble == rubble && f.case.engine == engine && f.case.friction == mu
        })
    };
    let find = |rubble: &str, engine: &str, mu: f64| find_in("base", rubble, engine, mu);
    let mut mus = m.frictions.clone();
    mus.sort_by(f64::total_cmp);
    let mut pairs = Vec::new();
    for r in &m.rubbles {
        for v in variants.iter().filter(|v| is_protocol(&v.name)) {
            for &mu in &mus {
                if let (Some(native), Some(rapier)) = (
                    find_in(&v.name, &r.name, "native", mu),
                    find_in(&v.name, &r.name, "rapier", mu),
                ) {
                    pairs.push(Pair {
                        rubble: &r.name,
                        protocol: &v.name,
                        mu,
                        native,
                        rapier,
                    });
                }
            }
        }
    }
    let protocols: Vec<&str> = variants
        .iter()
        .map(|v| v.name.as_str())
        .filter(|v| pairs.iter().any(|p| p.protocol == *v))
        .collect();

    let mut md = String::new();
    let _ = writeln!(md, "# Cross-check: native FEM–DEM against rapier3d\n");
    let _ = writeln!(
        md,
        "Generated by `keelsim sweep {command_manifest}` from the run folders under `{}`; the raw \
         table is `{}_results.csv`. A rerun keeps finished cases (delete a case's folder to run it \
         again). The rapier model is described in `src/experiment/crosscheck.rs`: the same blocks, poses, \
         masses and inertias, the same buoyancy at the centroid, the same walls, sheet and \
         indenter (frictionless) and indenter kinematics; block friction μ with rapier's Coulomb \
         model; F from the impulses the solver applied to the indenter, averaged over each 1 mm \
         of δ like the native record, and the same analysis code. A rapier punch of a rubble that \
         re-settles first starts from the rubble the native engine re-settled.\n",
        root.join("runs").display(),
        m.name
    );
    let cases = m.cases(root);
    if rows.len() < cases.len() {
        let missing: Vec<String> = cases
            .iter()
            .filter(|c| !rows.iter().any(|f| f.case.dir == c.dir))
            .map(super::Case::selection)
            .collect();
        let _ = writeln!(
            md,
            "**{} of the manifest's {} cases are finished**; the tables below cover those. Not yet \
             run: {}.\n",
            rows.len(),
            cases.len(),
            missing.join(", ")
        );
    }

    // Side by side.
    let _ = writeln!(md, "## F_MAX and τ_δ0 from both engines\n");
    let _ = writeln!(
        md,
        "| rubble | protocol | blocks | h_δ0 (m) | porosity | μ | F_MAX native (kN) | F_MAX rapier (kN) | rapier / native | τ_δ0 native (kPa) | τ_δ0 rapier (kPa) | rapier / native |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|---|---|---|");
    let ratio = |v: Option<f64>| v.map_or("–".into(), |x| format!("{x:.2}"));
    for p in &pairs {
        let (n, x) = (&p.native.summary, &p.rapier.summary);
        let _ = writeln!(
            md,
            "| {} | {} | {} | {:.2} | {:.3} | {} | {} | {} | {} | {} | {} | {} |",
            p.rubble,
            p.protocol,
            n.blocks,
            n.h_delta0_m,
            n.porosity,
            p.mu,
            kn(n.f_max_n),
            kn(x.f_max_n),
            ratio(p.f_ratio()),
            kn(n.tau_delta0_pa),
            kn(x.tau_delta0_pa),
            ratio(p.tau_ratio()),
        );
    }
    if !pairs.is_empty() {
        let _ = writeln!(md, "\n## The ratio rapier / native\n");
        let _ = writeln!(
            md,
            "Mean ± sample sd [95 % confidence interval of the mean, Student's t with n − 1 \
             degrees of freedom] of the ratio over the pairs of each group.\n"
        );
        let _ = writeln!(
            md,
            "| pairs of | n | F_MAX rapier / native | τ_δ0 rapier / native |\n|---|---|---|---|"
        );
        let mut group = |label: String, keep: &dyn Fn(&Pair) -> bool| {
            let chosen: Vec<&Pair> = pairs.iter().filter(|p| keep(p)).collect();
            if chosen.is_empty() {
                return;
            }
            let f: Vec<f64> = chosen.iter().filter_map(|p| p.f_ratio()).collect();
            let t: Vec<f64> = chosen.iter().filter_map(|p| p.tau_ratio()).collect();
            let _ = writeln!(
                md,
                "| {label} | {} | {} | {} |",
                chosen.len(),
                ratio_stats(&f),
                ratio_stats(&t)
            );
        };
        group("all".into(), &|_| true);
        for &mu in &mus {
            group(format!("μ = {mu}"), &|p| p.mu == mu);
        }
        if protocols.len() > 1 {
            for pr in &protocols {
                group(format!("protocol {pr}"), &|p| p.protocol == *pr);
            }
        }
        let _ = writeln!(md);
    }

    // Trends.
    let _ = writeln!(md, "## Trends\n");
    let _ = writeln!(
        md,
        "F_MAX as μ rises ({:?}), for each rubble, protocol base:\n",
        m.frictions
    );
    let _ = writeln!(md, "| rubble | native | rapier |\n|---|---|---|");
    for r in &m.rubbles {
        let t = |e: &str| {
            let v: Option<Vec<f64>> = mus
                .iter()
                .map(|&mu| find(&r.name, e, mu).and_then(|f| f.summary.f_max_n))
                .collect();
            v.map_or("–", |v| trend(&v))
        };
        let _ = writeln!(md, "| {} | {} | {} |", r.name, t("native"), t("rapier"));
    }
    let _ = writeln!(
        md,
        "\nF_MAX as the keel deepens (the rubbles both engines punched at that μ, ordered by the \
         native run's h_δ0), and the rubbles ranked by F_MAX by each engine, for each μ, \
         protocol base:\n"
    );
    let _ = writeln!(
        md,
        "| μ | order by h_δ0 | native | rapier | ranked by F_MAX, native | ranked by F_MAX, rapier | same rank order |\n|---|---|---|---|---|---|---|"
    );
    for &mu in &mus {
        // The rubbles both engines punched at this μ, ordered by the native run's h_δ0 (that
        // of the rubble as punched: re-settled at this μ where it re-settled).
        let mut order: Vec<(f64, &str, f64, f64)> = m
            .rubbles
            .iter()
            .filter_map(|r| {
                let (n, x) = (find(&r.name, "native", mu)?, find(&r.name, "rapier", mu)?);
                Some((
                    n.summary.h_delta0_m,
                    r.name.as_str(),
                    n.summary.f_max_n?,
                    x.summary.f_max_n?,
                ))
            })
            .collect();
        order.sort_by(|a, b| a.0.total_cmp(&b.0));
        let left_out: Vec<&str> = m
            .rubbles
            .iter()
            .map(|r| r.name.as_str())
            .filter(|r| !order.iter().any(|o| o.1 == *r))
            .collect();
        // F_MAX of each rubble in `order`, by the native engine or by rapier.
        let forces = |native: bool| -> Vec<f64> { order.iter().map(|o| if native { o.2 } else { o.3 }).collect() };
        let t = |native: bool| if order.len() < 2 { "–" } else { trend(&forces(native)) };
        let ranked = |native: bool| -> Vec<&str> {
            let f = forces(native);
            let mut k: Vec<usize> = (0..f.len()).collect();
            k.sort_by(|&a, &b| f[a].total_cmp(&f[b]));
            k.iter().map(|&i| order[i].1).collect()
        };
        let (rn, rr) = (ranked(true), ranked(false));
        let same = if order.len() < 2 {
            "–"
        } else if rn == rr {
            "yes"
        } else {
            "no"
        };
        let show = |r: &[&str]| if r.is_empty() { "–".into() } else { r.join(" < ") };
        let mut names: Vec<String> = order.iter().map(|(h, r, ..)| format!("{r} ({h:.2} m)")).collect();
        if names.is_empty() {
            names.push("–".into());
        }
        let left = if left_out.is_empty() {
            String::new()
        } else {
            format!(" (not yet run by both: {})", left_out.join(", "))
        };
        let _ = writeln!(
            md,
            "| {} | {}{left} | {} | {} | {} | {} | {} |",
            mu,
            names.join(" < "),
            t(true),
            t(false),
            show(&rn),
            show(&rr),
            same
        );
    }

    // Table 2 from both engines.
    if m.rubbles.len() > 1 && !pairs.is_empty() {
        let _ = writeln!(md, "\n## Table 2 means from both engines\n");
        let _ = writeln!(
            md,
            "Mean τ_δ0 over the rubbles punched by both engines, by protocol and μ: mean ± sample \
             sd [95 % confidence interval of the mean, Student's t with n − 1 degrees of freedom].\n"
        );
        let _ = writeln!(
            md,
            "| protocol | μ | rubbles | τ_δ0 native (kPa) | τ_δ0 rapier (kPa) | ratio of the means |\n|---|---|---|---|---|---|"
        );
        let kpa_stats = |v: &[f64]| {
            let (mean, sd, ci) = mean_sd_ci(v);
            if ci.is_finite() {
                format!(
                    "{:.3} ± {:.3} [{:.3} … {:.3}]",
                    mean / 1e3,
                    sd / 1e3,
                    (mean - ci) / 1e3,
                    (mean + ci) / 1e3
                )
            } else {
                format!("{:.3}", mean / 1e3)
            }
        };
        for pr in &protocols {
            for &mu in &mus {
                let both: Vec<(f64, f64)> = pairs
                    .iter()
                    .filter(|p| p.protocol == *pr && p.mu == mu)
                    .filter_map(|p| Some((p.native.summary.tau_delta0_pa?, p.rapier.summary.tau_delta0_pa?)))
                    .collect();
                if both.is_empty() {
                    continue;
                }
                let n: Vec<f64> = both.iter().map(|b| b.0).collect();
                let x: Vec<f64> = both.iter().map(|b| b.1).collect();
                let (mn, mx) = (mean_sd_ci(&n).0, mean_sd_ci(&x).0);
                let _ = writeln!(
                    md,
                    "| {pr} | {mu} | {} | {} | {} | {:.3} |",
                    both.len(),
                    kpa_stats(&n),
                    kpa_stats(&x),
                    mx / mn
                );
            }
        }
    }

    // Failure.
    if !pairs.is_empty() {
        let _ = writeln!(md, "\n## Failure at the last δ\n");
        let _ = writeln!(
            md,
            "α_t: the failure angle the analysis finds at the last recorded δ (\"–\": the keel bottom \
             shows no crossing there); the pictures set the keel-bottom displacement v_b(r) of both \
             engines at that δ side by side (protocol base, each μ).\n"
        );
        let _ = writeln!(
            md,
            "| rubble | protocol | μ | δ (mm) | α_t native (°) | α_t rapier (°) |\n|---|---|---|---|---|---|"
        );
        let last = |f: &Finished| f.summary.at_delta.last().map(|a| (a.delta_m, a.failure_angle_deg));
        let deg = |v: Option<f64>| v.map_or("–".into(), |x| format!("{x:.1}"));
        for p in &pairs {
            let (Some((d, an)), Some((_, ar))) = (last(p.native), last(p.rapier)) else {
                continue;
            };
            let _ = writeln!(
                md,
                "| {} | {} | {} | {:.0} | {} | {} |",
                p.rubble,
                p.protocol,
                p.mu,
                d * 1e3,
                deg(an),
                deg(ar)
            );
        }
        let _ = writeln!(md);
        for r in &m.rubbles {
            let mut series = Vec::new();
            let mut at = None;
            for (k, p) in pairs
                .iter()
                .filter(|p| p.rubble == r.name && p.protocol == "base")
                .enumerate()
            {
                let Some((d, _)) = last(p.native) else { continue };
                at = Some(d);
                for (e, f) in [("native", p.native), ("rapier", p.rapier)] {
                    series.push(Series {
                        name: format!("{e}, μ = {}", p.mu),
                        points: read_keel_bottom(&f.case.dir, d),
                        dashed: e == "rapier",
                        markers: false,
                        colour: Some(k),
                        tags: Vec::new(),
                    });
                }
            }
            let Some(d) = at.filter(|_| series.iter().any(|s| !s.points.is_empty())) else {
                continue;
            };
            let file = format!("{}_keel_bottom_{}.svg", m.name, r.name);
            std::fs::write(
                root.join(&file),
                figure::line_plot(
                    &format!("Keel-bottom displacement at δ = {:.0} mm, rubble {}", d * 1e3, r.name),
                    "r [m]",
                    "v_b [mm]",
                    &series,
                    true,
                )?,
            )
            .map_err(|e| e.to_string())?;
            let _ = writeln!(md, "![keel bottom of {}]({file})\n", r.name);
        }
    }

    // Pictures.
    let _ = writeln!(md, "\n## F(δ), both engines\n");
    let _ = writeln!(
        md,
        "Solid: native; dashed: rapier; one colour per μ. Each curve is the force record averaged over 5 mm windows \
         (the analysis uses the 1 mm record).\n"
    );
    for r in &m.rubbles {
        let mut series = Vec::new();
        for (k, &mu) in mus.iter().enumerate() {
            for e in ["native", "rapier"] {
                if let Some(f) = find(&r.name, e, mu) {
                    series.push(Series {
                        name: format!("{e}, μ = {mu}"),
                        points: smooth(&read_force(&f.case.dir), 5),
                        dashed: e == "rapier",
                        markers: false,
                        colour: Some(k),
                        tags: Vec::new(),
                    });
                }
            }
        }
        if series.is_empty() {
            continue;
        }
        let file = format!("{}_force_{}.svg", m.name, r.name);
        std::fs::write(
            root.join(&file),
            figure::line_plot(
                &format!("Indenter force, rubble {}", r.name),
                "δ [mm]",
                "F [kN]",
                &series,
                true,
            )?,
        )
        .map_err(|e| e.to_string())?;
        let _ = writeln!(md, "![F(δ) of {}]({file})\n", r.name);
    }

    // Convergence of rapier.
    let others: Vec<&Finished> = rows.iter().filter(|f| !is_protocol(&f.case.variant)).collect();
    if !others.is_empty() {
        let _ = writeln!(md, "## Convergence of the numerics\n");
        let _ = writeln!(
            md,
            "Each variant against the base case of the same rubble, engine and μ (base rapier \
             numerics: the `RapierSettings` defaults unless the scenario's `[rapier]` says otherwise).\n"
        );
        let _ = writeln!(
            md,
            "| rubble | engine | μ | variant | Δt (s) | substeps | F_MAX (kN) | base F_MAX (kN) | change | τ_δ0 (kPa) | wall s / simulated s |"
        );
        let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|---|---|");
        for f in &others {
            let b = find(&f.case.rubble, &f.case.engine, f.case.friction);
            let change = percent(relative_change(f.summary.f_max_n, b.and_then(|b| b.summary.f_max_n)));
            let sim = punch_simulated_s(&f.summary);
            let _ = writeln!(
                md,
                "| {} | {} | {} | {} | {:e} | {} | {} | {} | {} | {} | {:.2} |",
                f.case.rubble,
                f.case.engine,
                f.case.friction,
                f.case.variant,
                f.summary.dt_s,
                f.summary.rapier.map_or("–".into(), |r| r.substeps.to_string()),
                kn(f.summary.f_max_n),
                kn(b.and_then(|b| b.summary.f_max_n)),
                change,
                kn(f.summary.tau_delta0_pa),
                f.summary.punch.as_ref().map_or(f64::NAN, |p| p.wall_time_s) / sim
            );
        }
        let _ = writeln!(md);
    }

    // Cost.
    let _ = writeln!(md, "## Cost\n");
    let _ = writeln!(
        md,
        "Wall time of the punch per simulated second, base variant, on this machine (2 cores; \
         the native engine uses both through rayon, rapier runs serially), as the runs listed \
         above recorded it: runs made at different times, by different versions of keelsim and \
         often beside other work, so compare engines by the back-to-back measurement of \
         `validation/performance.md` instead.\n"
    );
    let _ = writeln!(
        md,
        "| rubble | blocks | native (s/s) | rapier (s/s) | native / rapier |\n|---|---|---|---|---|"
    );
    for r in &m.rubbles {
        let per = |e: &str| {
            let v: Vec<f64> = rows
                .iter()
                .filter(|f| f.case.variant == "base")
                .filter(|f| f.case.rubble == r.name && f.case.engine == e)
                .filter_map(|f| {
                    let sim = punch_simulated_s(&f.summary);
                    f.summary.punch.as_ref().map(|p| p.wall_time_s / sim)
                })
                .collect();
            if v.is_empty() {
                None
            } else {
                Some(v.iter().sum::<f64>() / v.len() as f64)
            }
        };
        let blocks = rows
            .iter()
            .find(|f| f.case.rubble == r.name)
            .map_or(0, |f| f.summary.blocks);
        let (a, b) = (per("native"), per("rapier"));
        let f2 = |v: Option<f64>| v.map_or("–".into(), |x| format!("{x:.1}"));
        let ratio = match (a, b) {
            (Some(a), Some(b)) => format!("{:.1}", a / b),
            _ => "–".into(),
        };
        let _ = writeln!(md, "| {} | {} | {} | {} | {} |", r.name, blocks, f2(a), f2(b), ratio);
    }
    quick_look_section(&mut md, &pairs, &mus);
    crate::checkpoint::write_file_whole(&root.join(format!("{}.md", m.name)), md)
}

/// How far a result may move by its numerics (relative): the bound of the time-step and
/// tradeoff studies, beside which rapier's bias is judged.
const NUMERICS_TOLERANCE: f64 = 0.03;

/// rapier as the quick-look tier of the speed–accuracy trade: its bias against the native
/// engine (the F_MAX ratio over the pairs, per μ, with the CI), where its cost is measured,
/// and when to take it.
fn quick_look_section(md: &mut String, pairs: &[Pair], mus: &[f64]) {
    let f: Vec<f64> = pairs.iter().filter_map(|p| p.f_ratio()).collect();
    if f.is_empty() {
        return;
    }
    let (mean, _, ci) = mean_sd_ci(&f);
    let per_mu: Vec<String> = mus
        .iter()
        .filter_map(|&mu| {
            let v: Vec<f64> = pairs
                .iter()
                .filter(|p| p.mu == mu)
                .filter_map(|p| p.f_ratio())
                .collect();
            (!v.is_empty()).then(|| format!("{} at μ = {mu}", percent(Some(mean_sd_ci(&v).0 - 1.0))))
        })
        .collect();
    let _ = writeln!(md, "\n## rapier as a quick look\n");
    let _ = writeln!(
        md,
        "Over the {} pairs rapier's F_MAX (and τ_δ0, on the same h_δ0) is {} % off the \
         native one [95 % CI of the mean over the pairs, Student's t, {} … {} %]: {}. Its cost against the native engine's, \
         both run back to back on one full-scale rubble by `benches/engines.sh`, is in \
         `validation/performance.md` (the cost table above mixes runs made by different \
         versions of keelsim on a machine shared with other work). Take it for a first look at a rubble or a \
         parameter trend (its trends and rank orders are compared above) and divide its F_MAX by \
         the mean ratio for an estimate; take the native engine for values that enter Table 2, \
         where the bias is {} the {:.0} % a result may move by its numerics.\n",
        f.len(),
        signed(100.0 * (mean - 1.0), 1),
        signed(100.0 * (mean - ci - 1.0), 1),
        signed(100.0 * (mean + ci - 1.0), 1),
        per_mu.join(", "),
        if (mean - 1.0).abs() > NUMERICS_TOLERANCE {
            "larger than"
        } else {
            "within"
        },
        100.0 * NUMERICS_TOLERANCE
    );
}
