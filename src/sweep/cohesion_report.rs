//! The cohesion study (`report = "cohesion"`): the same rubbles punched unbonded (variant
//! `base`) and frozen into bonds of several strengths (every other variant, with a `[bonds]`
//! override). For each case: the bonds formed and how they broke, the peak F_P at δ_P, the
//! residual F_R and F_MAX, the strength by both definitions, τ_δ0 = F_MAX/(π d h_δ0) and
//! (F_P − F_R)/(π d h_δ0), the plug's buoyancy, and the wall time; which bond strengths put
//! the strength in each measured field range; and pictures of F(δ) beside the plug's
//! buoyancy and of the bonds broken against δ. Every number is read from the run folders.

use super::{Finished, Manifest};
use crate::analysis::{self, PeakResidual};
use crate::figure::{self, Series};
use crate::scenario::Scenario;
use std::fmt::Write as _;
use std::path::Path;

/// Shear strengths of field punch tests (kPa), the ranges the bonded strengths are set
/// against: (source, lowest, highest).
pub const FIELD_RANGES_KPA: [(&str, f64, f64); 3] = [
    ("Leppäranta & Hakala 1992", 1.7, 4.0),
    ("Heinonen 2004", 1.3, 18.0),
    ("Croasdale et al. 2001", 6.0, 12.8),
];

/// The bonds of a case as its scenario states them: c and σ_t (Pa), and whether blocks
/// bond to the sheet.
#[derive(Clone, Copy)]
struct Bonding {
    cohesion: f64,
    tensile: f64,
    to_sheet: bool,
    /// Whether every other bond setting is at its `[bonds]` default (the study's ladder of
    /// strengths), not one of the variants that probe the patch or the stiffness.
    on_ladder: bool,
}

/// A case's strengths for the field ranges: its rubble, c (kPa), τ_δ0 and τ_PR (kPa).
struct Strength {
    rubble: String,
    variant: String,
    on_ladder: bool,
    cohesion_kpa: f64,
    tau_delta0_kpa: Option<f64>,
    tau_pr_kpa: Option<f64>,
}

/// The bonds of case `f` (None: unbonded).
fn bonding(f: &Finished) -> Option<Bonding> {
    let sc = Scenario::parse(&f.summary.inputs, "inputs").ok()?;
    let (rule, _) = sc.bonds("inputs").ok()??;
    let d = crate::contact::bond_set::Freezing::default();
    Some(Bonding {
        cohesion: rule.law.cohesion,
        tensile: rule.law.tensile_strength,
        to_sheet: rule.to_sheet,
        on_ladder: rule.gap == d.gap
            && rule.area_ratio == d.area_ratio
            && rule.fraction == d.fraction
            && rule.law.normal_stiffness == d.law.normal_stiffness
            && rule.law.shear_stiffness == d.law.shear_stiffness
            && rule.law.friction_angle == d.law.friction_angle
            && rule.law.softening_energy == d.law.softening_energy,
    })
}

/// One of a case's strengths (kPa).
type StrengthOf = fn(&Strength) -> Option<f64>;

/// How many bonds a row of `bonds.csv` holds broken in one mode.
type BrokenCount = fn(&crate::report::BondRow) -> f64;

/// The peak and residual of a case's force record (the base runs have none in their summary).
fn peak_of(f: &Finished) -> Result<Option<PeakResidual>, String> {
    let (d, force) = crate::report::read_force(&f.case.dir)?;
    let s = &f.summary;
    Ok(analysis::peak_residual(
        &d,
        &force,
        s.plateau_rule.window,
        s.indenter_diameter_m,
        s.h_delta0_m,
    ))
}

/// A case's name in the figures: its cohesion, or for an unbonded case other than `base`
/// (another rig, say) its variant's name.
fn label(f: &Finished, law: &Option<Bonding>) -> String {
    match law {
        Some(l) => format!("c = {} kPa", figure::fixed(l.cohesion / 1e3, 0)),
        None if f.case.variant == "base" => "unbonded".into(),
        None => format!("unbonded, {}", f.case.variant),
    }
}

/// Writes the line plot of `series` (y from zero) to `<root>/<file>`.
fn write_plot(
    root: &Path,
    file: &str,
    title: &str,
    xlabel: &str,
    ylabel: &str,
    series: &[Series],
) -> Result<(), String> {
    let svg = figure::line_plot(title, xlabel, ylabel, series, true)?;
    std::fs::write(root.join(file), svg).map_err(|e| format!("{}: {e}", root.join(file).display()))
}

fn kpa(x: Option<f64>, decimals: usize) -> String {
    x.filter(|v| v.is_finite())
        .map_or("–".into(), |v| figure::fixed(v / 1e3, decimals))
}

/// τ_δ0 and τ_PR against the cohesion: a line per rubble through its ladder of strengths,
/// a marker per probing variant, and the lowest field strength (Heinonen's 1.3 kPa).
fn write_strength_figure(
    md: &mut String,
    root: &Path,
    name: &str,
    strengths: &[Strength],
    rubbles: &[&str],
) -> Result<(), String> {
    let mut series = Vec::new();
    for (k, r) in rubbles.iter().enumerate() {
        let of = |ladder: bool| {
            strengths
                .iter()
                .filter(move |s| s.rubble == *r && s.on_ladder == ladder)
        };
        let picks: [(&str, StrengthOf, bool); 2] =
            [("τ_δ0", |s| s.tau_delta0_kpa, false), ("τ_PR", |s| s.tau_pr_kpa, true)];
        for (what, pick, dashed) in picks {
            series.push(Series {
                name: format!("{what}, {r}"),
                points: of(true).filter_map(|s| Some((s.cohesion_kpa, pick(s)?))).collect(),
                dashed,
                markers: false,
                colour: Some(k),
                tags: Vec::new(),
            });
            for s in of(false) {
                if let Some(t) = pick(s) {
                    series.push(Series {
                        name: format!("{what}, {r}, {}", s.variant),
                        points: vec![(s.cohesion_kpa, t)],
                        dashed,
                        markers: true,
                        colour: Some(k),
                        tags: Vec::new(),
                    });
                }
            }
        }
    }
    let (_, lowest, _) = FIELD_RANGES_KPA
        .iter()
        .copied()
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .expect("field ranges");
    let c_max = strengths.iter().map(|s| s.cohesion_kpa).fold(0.0, f64::max);
    series.push(Series {
        name: format!("lowest field strength, {lowest} kPa"),
        points: vec![(0.0, lowest), (c_max, lowest)],
        dashed: true,
        markers: false,
        colour: None,
        tags: Vec::new(),
    });
    let file = format!("{name}_strength.svg");
    write_plot(
        root,
        &file,
        "Strength against bond cohesion",
        "c [kPa]",
        "τ [kPa]",
        &series,
    )?;
    let _ = writeln!(
        md,
        "\nτ_δ0 (solid) and τ_PR (dashed) against c, a line per rubble through the cases whose other bond \
         settings are the defaults, a marker per variant that changes them:\n\n![τ against c]({file})\n"
    );
    Ok(())
}

/// The references' findings, as numbers per bonded case beside its rubble's unbonded run:
/// the gain in τ_δ0, the drop after the peak, the plug's share of the residual load, and how
/// the bonds failed.
fn write_findings(md: &mut String, sorted: &[(&Finished, Option<Bonding>)]) -> Result<(), String> {
    let _ = writeln!(md, "## The references' findings, case by case\n");
    let _ = writeln!(
        md,
        "Field and laboratory records peak early and drop to a residual load; the 2D FEM–DEM reference found \
         the buoyancy of the plug pushed down easily taken for that residual; rubble beams failed progressively \
         in shear when weakly bonded and in bending when strongly bonded. Per bonded case: the gain of τ_δ0 over \
         the unbonded run of its rubble and μ, the drop (F_P − F_R)/F_P, the plug's net buoyancy as a share of \
         F_R, the share of its bonds broken by the end, and the share of those broken in tension (a bending or \
         plug failure opens bonds; a shear failure slides them).\n"
    );
    let _ = writeln!(
        md,
        "| rubble | variant | c (kPa) | τ_δ0 gain (%) | drop after the peak (%) | plug buoyancy / F_R (%) | bonds broken (%) | of them in tension (%) |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|");
    let pct = |x: Option<f64>| {
        x.filter(|v| v.is_finite())
            .map_or("–".into(), |v| figure::fixed(100.0 * v, 1))
    };
    for (f, law) in sorted {
        let (Some(law), Some(b)) = (law, f.summary.bonded.as_ref()) else {
            continue;
        };
        let base = sorted.iter().find(|(g, _)| {
            g.case.variant == "base" && g.case.rubble == f.case.rubble && g.case.friction == f.case.friction
        });
        let gain = base.and_then(|(g, _)| Some(f.summary.tau_delta0_pa? / g.summary.tau_delta0_pa? - 1.0));
        let drop = b.peak.map(|p| (p.f_peak_n - p.f_residual_n) / p.f_peak_n);
        let plug = b.peak.map(|p| b.plug_buoyancy_end_n / p.f_residual_n);
        let broken = b.broken_tension + b.broken_shear;
        let share = |n: usize, of: usize| (of > 0).then(|| n as f64 / of as f64);
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {} | {} | {} | {} |",
            f.case.rubble,
            f.case.variant,
            figure::fixed(law.cohesion / 1e3, 0),
            pct(gain),
            pct(drop),
            pct(plug),
            pct(share(broken, b.bonds_formed)),
            pct(share(b.broken_tension, broken)),
        );
    }
    let _ = writeln!(md);
    Ok(())
}

/// The failure pattern of each case at its deepest field δ: the failure angle α_t, the
/// compaction, and the displacement field v_r/δ of its run folder, so the unbonded and the
/// bonded fields of one rubble sit in one row.
fn write_failure_pattern(md: &mut String, root: &Path, sorted: &[(&Finished, Option<Bonding>)]) {
    let _ = writeln!(md, "## Failure pattern\n");
    let _ = writeln!(
        md,
        "At the deepest field δ of each case: the failure angle α_t and the compaction of the keel's bottom \
         (docs/method.md §4), and the field v_r/δ of its run folder.\n"
    );
    let _ = writeln!(md, "| rubble | variant | δ (mm) | α_t (°) | compaction | field v_r/δ |");
    let _ = writeln!(md, "|---|---|---|---|---|---|");
    for (f, _) in sorted {
        let Some(a) = f.summary.at_delta.last() else {
            continue;
        };
        let mm = (a.delta_m * 1e3).round();
        let field = f.case.dir.join(format!("field_{mm:.0}mm.svg"));
        let link = field
            .strip_prefix(root)
            .ok()
            .filter(|_| field.exists())
            .map_or("–".into(), |rel| format!("[field_{mm:.0}mm.svg]({})", rel.display()));
        let _ = writeln!(
            md,
            "| {} | {} | {mm:.0} | {} | {} | {link} |",
            f.case.rubble,
            f.case.variant,
            a.failure_angle_deg.map_or("–".into(), |x| figure::fixed(x, 1)),
            a.compaction.map_or("–".into(), |x| figure::fixed(x, 2)),
        );
    }
}

/// Writes `<root>/<name>.md` and its pictures.
pub fn write(root: &Path, m: &Manifest, rows: &[Finished], command_manifest: &str) -> Result<(), String> {
    let mut md = String::new();
    let _ = writeln!(md, "# Freeze-bonded rubble at full scale\n");
    let _ = writeln!(
        md,
        "Generated by `keelsim sweep {command_manifest}` from the run folders listed in `{}_results.csv`. \
         Each rubble is punched unbonded (`base`) and with its contacts frozen into bonds when the punch \
         starts (docs/method.md §2.7), at the cohesion c and tensile strength σ_t of each variant; an unbonded \
         variant other than `base` changes another setting, which the manifest states. F_P is the \
         largest force of the record smoothed over the plateau rule's window, at δ_P; F_R the mean force over \
         the last {:.0} % of the record; F_MAX the plateau rule's; τ_δ0 = F_MAX/(π d h_δ0) and \
         τ_PR = (F_P − F_R)/(π d h_δ0). Bonds broken and the plug's net buoyancy (the blocks that have moved \
         down by more than δ/2) are at the end of the record. The wall time is the punch's own, on two cores with builds and tests beside some of them (an upper bound), \
         given for the cases this study ran (the `base` runs are other studies' and were timed there).\n",
        m.name,
        100.0 * analysis::RESIDUAL_SHARE
    );
    let _ = writeln!(
        md,
        "| rubble | μ | variant | c (kPa) | σ_t (kPa) | bonds | broken: tension | broken: shear | F_P (kN) | δ_P (mm) | F_R (kN) | F_MAX (kN) | τ_δ0 (kPa) | τ_PR (kPa) | plug buoyancy (kN) | wall time (min) |"
    );
    let _ = writeln!(md, "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    let mut sorted: Vec<(&Finished, Option<Bonding>)> = rows.iter().map(|f| (f, bonding(f))).collect();
    let c_of = |b: &Option<Bonding>| b.map_or(0.0, |b| b.cohesion);
    sorted.sort_by(|a, b| {
        (a.0.case.rubble.as_str(), a.0.case.friction, c_of(&a.1))
            .partial_cmp(&(b.0.case.rubble.as_str(), b.0.case.friction, c_of(&b.1)))
            .unwrap_or(std::cmp::Ordering::Equal)
    });
    let mut strengths: Vec<Strength> = Vec::new();
    for (f, law) in &sorted {
        let s = &f.summary;
        let peak = match s.bonded.as_ref() {
            Some(b) => b.peak,
            None => peak_of(f)?,
        };
        let b = s.bonded.as_ref();
        let count = |x: Option<usize>| x.map_or("–".into(), |v| v.to_string());
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            f.case.rubble,
            f.case.friction,
            f.case.variant,
            law.map_or("0".into(), |l| figure::fixed(l.cohesion / 1e3, 0)),
            law.map_or("–".into(), |l| figure::fixed(l.tensile / 1e3, 0)),
            count(b.map(|b| b.bonds_formed)),
            count(b.map(|b| b.broken_tension)),
            count(b.map(|b| b.broken_shear)),
            kpa(peak.map(|p| p.f_peak_n), 1),
            peak.map_or("–".into(), |p| figure::fixed(p.delta_peak_m * 1e3, 0)),
            kpa(peak.map(|p| p.f_residual_n), 1),
            kpa(s.f_max_n, 1),
            kpa(s.tau_delta0_pa, 3),
            kpa(peak.map(|p| p.tau_peak_residual_pa), 3),
            kpa(b.map(|b| b.plug_buoyancy_end_n), 1),
            s.punch
                .as_ref()
                .filter(|_| f.case.variant != "base")
                .map_or("–".into(), |p| figure::fixed(p.wall_time_s / 60.0, 1)),
        );
        // The field ranges compare bond strengths: of the unbonded cases, only `base`.
        if law.is_some() || f.case.variant == "base" {
            strengths.push(Strength {
                rubble: f.case.rubble.clone(),
                variant: f.case.variant.clone(),
                on_ladder: law.is_none_or(|l| l.on_ladder),
                cohesion_kpa: c_of(law) / 1e3,
                tau_delta0_kpa: s.tau_delta0_pa.map(|t| t / 1e3),
                tau_pr_kpa: peak.map(|p| p.tau_peak_residual_pa / 1e3),
            });
        }
    }
    let to_sheet = sorted.iter().filter_map(|(_, l)| *l).any(|l| l.to_sheet);
    let _ = writeln!(
        md,
        "\nBonded cases {} the blocks pressing into the sheet's underside to it.\n",
        if to_sheet { "bond" } else { "do not bond" }
    );

    write_findings(&mut md, &sorted)?;

    // The field ranges.
    let _ = writeln!(md, "## Which bond strength gives the field's strengths\n");
    let _ = writeln!(
        md,
        "For each field range of punch-test shear strengths, the cohesions c (kPa) whose strength falls in it, \
         by each definition (with the variant's name where its other bond settings are not the defaults).\n"
    );
    let _ = writeln!(
        md,
        "| field range | rubble | c with τ_δ0 in range | c with τ_PR in range |"
    );
    let _ = writeln!(md, "|---|---|---|---|");
    let mut rubbles: Vec<&str> = strengths.iter().map(|s| s.rubble.as_str()).collect();
    rubbles.dedup();
    for (source, lo, hi) in FIELD_RANGES_KPA {
        for r in &rubbles {
            let within = |pick: StrengthOf| {
                let cs: Vec<String> = strengths
                    .iter()
                    .filter(|s| s.rubble == *r && pick(s).is_some_and(|t| (lo..=hi).contains(&t)))
                    .map(|s| match s.on_ladder {
                        true => figure::fixed(s.cohesion_kpa, 0),
                        false => format!("{} ({})", figure::fixed(s.cohesion_kpa, 0), s.variant),
                    })
                    .collect();
                if cs.is_empty() {
                    "none".to_string()
                } else {
                    cs.join(", ")
                }
            };
            let _ = writeln!(
                md,
                "| {source}: {lo}–{hi} kPa | {r} | {} | {} |",
                within(|s| s.tau_delta0_kpa),
                within(|s| s.tau_pr_kpa)
            );
        }
    }

    write_strength_figure(&mut md, root, &m.name, &strengths, &rubbles)?;

    // Pictures, one pair per rubble.
    let _ = writeln!(md, "\n## F(δ) and the plug's buoyancy; bonds broken against δ\n");
    let _ = writeln!(
        md,
        "Solid: F(δ) averaged over 5 mm windows; dashed: the plug's net buoyancy, one colour per variant. \
         Below: the bonds broken in tension (solid) and in shear (dashed).\n"
    );
    for r in &rubbles {
        let mut force = Vec::new();
        let mut broken = Vec::new();
        for (k, (f, law)) in sorted.iter().filter(|(f, _)| f.case.rubble == *r).enumerate() {
            let name = format!("{} μ = {}", label(f, law), f.case.friction);
            let (d, fv) = crate::report::read_force(&f.case.dir)?;
            let smooth = analysis::moving_average(&d, &fv, 0.005);
            force.push(Series {
                name: name.clone(),
                points: d
                    .iter()
                    .zip(&smooth)
                    .step_by(5)
                    .map(|(x, y)| (x * 1e3, y / 1e3))
                    .collect(),
                dashed: false,
                markers: false,
                colour: Some(k),
                tags: Vec::new(),
            });
            let rec = crate::report::read_bond_record(&f.case.dir)?;
            if rec.is_empty() {
                continue;
            }
            force.push(Series {
                name: format!("plug, {name}"),
                points: rec
                    .iter()
                    .step_by(5)
                    .map(|r| (r.delta_m * 1e3, r.plug_buoyancy_n / 1e3))
                    .collect(),
                dashed: true,
                markers: false,
                colour: Some(k),
                tags: Vec::new(),
            });
            let modes: [(&str, BrokenCount, bool); 2] = [
                ("tension", |r| r.broken_tension, false),
                ("shear", |r| r.broken_shear, true),
            ];
            for (mode, count, dashed) in modes {
                broken.push(Series {
                    name: format!("{mode}, {name}"),
                    points: rec.iter().step_by(5).map(|r| (r.delta_m * 1e3, count(r))).collect(),
                    dashed,
                    markers: false,
                    colour: Some(k),
                    tags: Vec::new(),
                });
            }
        }
        let file = format!("{}_force_{r}.svg", m.name);
        write_plot(root, &file, &format!("F(δ), rubble {r}"), "δ [mm]", "F [kN]", &force)?;
        let _ = writeln!(md, "![F(δ) of {r}]({file})\n");
        if !broken.is_empty() {
            let file = format!("{}_broken_{r}.svg", m.name);
            write_plot(
                root,
                &file,
                &format!("Bonds broken, rubble {r}"),
                "δ [mm]",
                "bonds",
                &broken,
            )?;
            let _ = writeln!(md, "![bonds broken in {r}]({file})\n");
        }
    }
    write_failure_pattern(&mut md, root, &sorted);
    crate::checkpoint::write_file_whole(&root.join(format!("{}.md", m.name)), md)
}
