//! The report of a punch-through run folder: reads what the phases wrote (scenario, rubble,
//! force record, poses at the field δ), applies the rules of `analysis`, and writes
//! `summary.json`, the profile and field CSVs and the SVG pictures. `keelsim analyse DIR`
//! reruns it on a finished folder.

use crate::analysis::keel::{keel_of, KeelGeometry, KeelScene};
use crate::analysis::{self, PlateauRule};
use crate::checkpoint::SavedState;
use crate::experiment::punch::PoseSample;
use crate::experiment::run_folder::RunFolder;
use crate::figure::{self, Series};
use crate::scenario::Scenario;
use crate::world::World;
use serde::{Deserialize, Serialize};
use std::path::Path;

pub use crate::analysis::{BOTTOM_CELL, BOTTOM_DR, FAILURE_THRESHOLD};
/// Bins of the displacement field (m).
pub const FIELD_DR: f64 = 0.25;
pub const FIELD_DY: f64 = 0.2;
/// The contours drawn on a displacement field at δ: v_r = c δ for each c here.
pub const FIELD_CONTOURS: [f64; 5] = [0.1, 0.3, 0.5, 0.7, 0.9];

/// Results at one field δ.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct AtDelta {
    pub delta_m: f64,
    pub compaction: Option<f64>,
    pub failure_angle_deg: Option<f64>,
    pub failure_point_r_m: Option<f64>,
    pub failure_point_y_m: Option<f64>,
}

/// Every scalar result of a run (`summary.json`).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Summary {
    pub keelsim_version: String,
    pub scenario: String,
    /// The scenario file the run was made from, verbatim (every input and its comment).
    pub inputs: String,
    pub seed: Option<u64>,
    /// The engine of the punch: "native" or "rapier" (summaries written before the rapier
    /// cross-check existed are native).
    #[serde(default = "native")]
    pub engine: String,
    /// rapier's numerics, for a rapier punch.
    #[serde(default)]
    pub rapier: Option<crate::settings::RapierSettings>,
    pub blocks: usize,
    pub tetrahedra: usize,
    /// Time step of the punch (s): the native one, or rapier's.
    pub dt_s: f64,
    pub penalty_n_m2: f64,
    pub damping_n_s_m3: f64,
    /// Friction regularisation speed v_ε of the punch (m/s). Summaries written before it was
    /// recorded ran with the default: no scenario or manifest set another then.
    #[serde(default = "default_slip_epsilon")]
    pub slip_epsilon_m_s: f64,
    pub friction: f64,
    pub indenter_diameter_m: f64,
    pub indenter_speed_m_s: f64,
    /// Coulomb friction between the blocks and the level ice sheet during the punch (–).
    /// Summaries written before it was recorded had a frictionless sheet (0): no scenario
    /// set one then.
    #[serde(default)]
    pub sheet_friction: f64,
    pub delta0_m: f64,
    pub pool_side_m: f64,
    pub ice_volume_m3: f64,
    pub generation: Option<crate::experiment::GenerationOutcome>,
    pub punch: Option<crate::experiment::PunchOutcome>,
    /// The re-settle before the punch (`experiment::settle_friction`), if it ran; the keel
    /// quantities are then those of the re-settled rubble.
    #[serde(default)]
    pub settle: Option<crate::experiment::GenerationOutcome>,
    /// μ of the rubble punched as it was saved (the μ it formed with, or re-settled at) (–).
    /// None in summaries written before it was recorded.
    #[serde(default)]
    pub rubble_friction: Option<f64>,
    /// The run folder whose re-settled rubble this run's re-settle copied (a sweep does so
    /// when the re-settle would be the same, `sweep::reuse_settle`); `settle` is then that
    /// run's record, its wall time not spent again.
    #[serde(default)]
    pub settle_reused_from: Option<String>,
    pub plateau_rule: PlateauRule,
    pub f_max_n: Option<f64>,
    pub plateau_start_m: Option<f64>,
    pub plateau_end_m: Option<f64>,
    pub plateau_reached: Option<bool>,
    pub keel_cell_m: f64,
    pub h_m: f64,
    pub h_delta0_m: f64,
    pub porosity: f64,
    pub tau_delta0_pa: Option<f64>,
    /// (α in degrees, F_α in N).
    pub cone_buoyancy_n: Vec<(f64, f64)>,
    pub at_delta: Vec<AtDelta>,
    /// A bonded punch only (`bonds.csv`): its bonds and the record's peak and residual.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bonded: Option<BondedSummary>,
}

/// What a bonded punch adds to its summary.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct BondedSummary {
    /// The bonds at the punch's start, and broken by tension and by shear at its end.
    pub bonds_formed: usize,
    pub broken_tension: usize,
    pub broken_shear: usize,
    /// The plug's net buoyancy at the end of the record (N; see `experiment::punch::plug_buoyancy`).
    pub plug_buoyancy_end_n: f64,
    pub peak: Option<analysis::PeakResidual>,
}

/// One row of a bonded punch's `bonds.csv`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BondRow {
    pub delta_m: f64,
    pub intact: f64,
    pub broken_tension: f64,
    pub broken_shear: f64,
    pub plug_buoyancy_n: f64,
}

/// The bonds' record of the run folder `dir` (empty without `bonds.csv`: an unbonded punch).
pub fn read_bond_record(dir: &Path) -> Result<Vec<BondRow>, String> {
    let path = RunFolder::new(dir).bonds_csv();
    if !path.exists() {
        return Ok(Vec::new());
    }
    let mut rdr = csv::Reader::from_path(&path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut rows = Vec::new();
    for rec in rdr.records() {
        let rec = rec.map_err(|e| format!("{}: {e}", path.display()))?;
        let n = |k: usize| {
            rec[k]
                .parse::<f64>()
                .map_err(|e| format!("{}: column {k}: {e}", path.display()))
        };
        rows.push(BondRow {
            delta_m: n(0)?,
            intact: n(2)?,
            broken_tension: n(4)?,
            broken_shear: n(5)?,
            plug_buoyancy_n: n(6)?,
        });
    }
    Ok(rows)
}

/// What a bonded punch's record says at its end (None for an unbonded punch): the bonds
/// formed (the first row's intact and broken), broken by tension and by shear, and the
/// plug's buoyancy, in the last row.
fn bonded_summary(dir: &Path, peak: Option<analysis::PeakResidual>) -> Result<Option<BondedSummary>, String> {
    let rows = read_bond_record(dir)?;
    let (Some(first), Some(last)) = (rows.first(), rows.last()) else {
        return Ok(None);
    };
    Ok(Some(BondedSummary {
        bonds_formed: (first.intact + first.broken_tension + first.broken_shear) as usize,
        broken_tension: last.broken_tension as usize,
        broken_shear: last.broken_shear as usize,
        plug_buoyancy_end_n: last.plug_buoyancy_n,
        peak,
    }))
}

fn default_slip_epsilon() -> f64 {
    crate::dynamics::Numerics::default().slip_epsilon
}

fn native() -> String {
    "native".into()
}

fn err(e: impl std::fmt::Display) -> String {
    e.to_string()
}

/// The force record of run folder `dir`: δ (m) and the indenter force F (N), row by row.
pub fn read_force(dir: &Path) -> Result<(Vec<f64>, Vec<f64>), String> {
    let path = RunFolder::new(dir).force_csv();
    let mut rdr = csv::Reader::from_path(&path).map_err(|e| format!("{}: {e}", path.display()))?;
    let (mut d, mut f) = (Vec::new(), Vec::new());
    for rec in rdr.records() {
        let rec = rec.map_err(err)?;
        d.push(rec[0].parse::<f64>().map_err(err)?);
        f.push(rec[2].parse::<f64>().map_err(err)?);
    }
    Ok((d, f))
}

/// A compliant rig's record from `force.csv`: the indenter's own displacement (m) and the
/// rig's force (N) at each row; empty when the indenter was driven rigidly.
pub fn read_rig_record(dir: &Path) -> Result<Vec<(f64, f64)>, String> {
    let path = RunFolder::new(dir).force_csv();
    let mut rdr = csv::Reader::from_path(&path).map_err(|e| format!("{}: {e}", path.display()))?;
    let headers = rdr.headers().map_err(err)?.clone();
    let col = |name: &str| headers.iter().position(|h| h == name);
    let (Some(own), Some(rig)) = (col("indenter_delta_m"), col("rig_force_n")) else {
        return Ok(Vec::new());
    };
    let mut out = Vec::new();
    for rec in rdr.records() {
        let rec = rec.map_err(err)?;
        out.push((
            rec[own].parse::<f64>().map_err(err)?,
            rec[rig].parse::<f64>().map_err(err)?,
        ));
    }
    Ok(out)
}

fn flat(v: &[Vec<[f64; 3]>]) -> Vec<[f64; 3]> {
    v.iter().flatten().cloned().collect()
}

/// The keel of the rubble generated in `dir` (a `keelsim generate` folder): computed from its
/// `rubble.json`, kept in its `experiment.json` and returned.
pub fn analyse_rubble(dir: &Path) -> Result<KeelGeometry, String> {
    let run = RunFolder::new(dir);
    let (text, name) = run.read_scenario()?;
    let sc = Scenario::parse(&text, &name).map_err(err)?;
    let mut record = run.read_record()?;
    let rubble = SavedState::load(&run.rubble())?.restore()?;
    let keel = keel_of(&rubble, &sc.keel_scene(&name)?);
    record.keel = Some(keel);
    run.write_record(&record)?;
    Ok(keel)
}

/// The mean of v_r/δ at δ = `delta_m` over the analysed run folders `dirs`
/// (`analysis::mean_normalised_field` of their `field_XXXmm.csv`).
pub fn mean_field(dirs: &[&Path], delta_m: f64) -> Result<analysis::Field, String> {
    let mut fields = Vec::new();
    for dir in dirs {
        let run = RunFolder::new(dir);
        let (text, name) = run.read_scenario()?;
        let sheet_y = Scenario::parse(&text, &name).map_err(err)?.keel_scene(&name)?.sheet_y_m;
        let path = run.field_csv(delta_m);
        let csv = std::fs::read_to_string(&path).map_err(|e| format!("{}: {e}", path.display()))?;
        let field = analysis::Field::from_csv(&csv, FIELD_DR, FIELD_DY, sheet_y)
            .map_err(|e| format!("{}: {e}", path.display()))?;
        fields.push((field, delta_m));
    }
    analysis::mean_normalised_field(&fields)
}

/// The map of a mean field of v_r/δ (`mean_field`) with its contours.
pub fn mean_field_map(title: &str, f: &analysis::Field) -> Result<String, String> {
    displacement_map(title, f, 1.0, "v_r/δ [–]", &FIELD_CONTOURS.map(|c| (c, format!("{c}"))))
}

/// A displacement field on its (r, y) bins with its contour lines, coloured from 0 (or the
/// field's smallest value, if negative) to the largest of `floor_max` and the field's largest.
fn displacement_map(
    title: &str,
    f: &analysis::Field,
    floor_max: f64,
    unit: &str,
    contours: &[(f64, String)],
) -> Result<String, String> {
    let vmax = f
        .mean
        .iter()
        .cloned()
        .filter(|v| v.is_finite())
        .fold(floor_max, f64::max);
    let vmin = f.mean.iter().cloned().filter(|v| v.is_finite()).fold(0.0, f64::min);
    figure::cell_map(
        title,
        "r [m] (initial)",
        "y [m] (initial)",
        f.nr,
        f.ny,
        f.dr,
        f.dy,
        f.y_top,
        &f.mean,
        vmin,
        vmax,
        unit,
        contours,
    )
}

/// Keel-bottom profiles by δ (m).
type Profiles = Vec<(f64, analysis::BottomProfile)>;

/// The map of the displacement field v_r(r, y) at δ = `fd`, with the lines of v_r/δ.
fn field_map(fd: f64, field: &analysis::Field) -> Result<String, String> {
    displacement_map(
        &format!(
            "Downward displacement v_r(r, y) at δ = {} mm, lines of v_r/δ",
            (fd * 1000.0).round()
        ),
        field,
        fd,
        "v_r [m]",
        &FIELD_CONTOURS.map(|c| (c * fd, format!("{c}δ"))),
    )
}

/// A row of `failure_angle.csv`: δ, α_t, the crossing point and the compaction (blank where
/// the rule found none).
fn failure_angle_row(a: &AtDelta) -> String {
    let opt = |v: Option<f64>| v.map_or(String::new(), |x| x.to_string());
    format!(
        "{},{},{},{},{}\n",
        a.delta_m,
        opt(a.failure_angle_deg),
        opt(a.failure_point_r_m),
        opt(a.failure_point_y_m),
        opt(a.compaction)
    )
}

/// At each field δ whose poses the punch saved: the displacement field v_r(r, y)
/// (`field_XXXmm.csv` and `.svg`), the keel-bottom profile v_b(r) (`keel_bottom_XXXmm.csv`),
/// the failure angle α_t and the compaction (`failure_angle.csv`), all against the rubble's
/// vertices `p0` as punched (`start`, block by block), and the cut-away view
/// (`cutaway_XXXmm.svg`). At a δ whose poses are missing (a folder stored without them),
/// the values of the `earlier` analysis are kept. Returns the values at each δ and the
/// profiles.
fn fields_at_deltas(
    run: &RunFolder,
    earlier: &[AtDelta],
    start: &[Vec<[f64; 3]>],
    p0: &[[f64; 3]],
    field_deltas: &[f64],
    scene: &KeelScene,
    h_delta0: f64,
) -> Result<(Vec<AtDelta>, Profiles), String> {
    let (pool, sheet_y, d) = (scene.pool_side_m, scene.sheet_y_m, scene.indenter_diameter_m);
    let bottom = analysis::keel_bottom_points(p0, BOTTOM_CELL);
    let r_max = pool / 2.0 * std::f64::consts::SQRT_2;
    let y_bottom = p0.iter().map(|p| p[1]).fold(0.0, f64::min);
    let mut at_delta = Vec::new();
    let mut profiles = Vec::new();
    let mut fa_csv = String::from("delta_m,failure_angle_deg,r_t_m,y_t_m,compaction\n");
    for &fd in field_deltas {
        let tag = format!("{:03}mm", (fd * 1000.0).round() as u64);
        let Ok(t) = std::fs::read_to_string(run.poses(fd)) else {
            // Without the poses nothing at this δ can be computed again: keep what an earlier
            // analysis found (its summary.json entry and keel-bottom CSV), so that rewriting
            // the report of a folder stored without its poses loses nothing.
            let kept = earlier.iter().find(|a| a.delta_m == fd);
            eprintln!(
                "keelsim: warning: {} is missing: {} at δ = {} mm",
                run.poses(fd).display(),
                if kept.is_some() {
                    "α_t and the compaction are kept from the earlier summary.json, v_b and v_r redrawn from their CSVs where present"
                } else {
                    "the fields, keel bottom and failure angle are left out"
                },
                (fd * 1000.0).round()
            );
            if let Ok(csv) = std::fs::read_to_string(run.field_csv(fd)) {
                let field = analysis::Field::from_csv(&csv, FIELD_DR, FIELD_DY, sheet_y)
                    .map_err(|e| format!("{}: {e}", run.field_csv(fd).display()))?;
                std::fs::write(run.dir().join(format!("field_{tag}.svg")), field_map(fd, &field)?).map_err(err)?;
            }
            if let Some(a) = kept {
                fa_csv.push_str(&failure_angle_row(a));
                at_delta.push(a.clone());
                let csv = std::fs::read_to_string(run.keel_bottom_csv(fd)).ok();
                if let Some(prof) = csv.as_deref().and_then(analysis::BottomProfile::from_csv) {
                    profiles.push((fd, prof));
                }
            }
            continue;
        };
        let sample: PoseSample = serde_json::from_str(&t).map_err(err)?;
        std::fs::write(
            run.dir().join(format!("cutaway_{tag}.svg")),
            cut_away(start, &sample.vertices, scene, fd, "Rubble")?,
        )
        .map_err(err)?;
        let p = flat(&sample.vertices);
        let field = analysis::displacement_field(p0, &p, FIELD_DR, FIELD_DY, r_max.min(pool / 2.0), sheet_y, y_bottom);
        let mut csv = String::from("r_m,y_m,v_r_m,points\n");
        for iy in 0..field.ny {
            for ir in 0..field.nr {
                let k = iy * field.nr + ir;
                if field.count[k] > 0 {
                    csv.push_str(&format!(
                        "{},{},{},{}\n",
                        (ir as f64 + 0.5) * field.dr,
                        sheet_y - (iy as f64 + 0.5) * field.dy,
                        field.mean[k],
                        field.count[k]
                    ));
                }
            }
        }
        std::fs::write(run.field_csv(fd), csv).map_err(err)?;
        let map = field_map(fd, &field)?;
        std::fs::write(run.dir().join(format!("field_{tag}.svg")), map).map_err(err)?;
        let prof = analysis::bottom_profile(p0, &p, &bottom, BOTTOM_DR, r_max);
        std::fs::write(run.keel_bottom_csv(fd), prof.to_csv()).map_err(err)?;
        let fa = analysis::failure_angle(&prof, d, FAILURE_THRESHOLD);
        let comp = analysis::compaction(p0, &p, &bottom, d, sample.delta, h_delta0);
        let a = AtDelta {
            delta_m: fd,
            compaction: comp,
            failure_angle_deg: fa.map(|f| f.0.to_degrees()),
            failure_point_r_m: fa.map(|f| f.1),
            failure_point_y_m: fa.map(|f| f.2),
        };
        fa_csv.push_str(&failure_angle_row(&a));
        at_delta.push(a);
        profiles.push((fd, prof));
    }
    std::fs::write(run.dir().join("failure_angle.csv"), fa_csv).map_err(err)?;

    Ok((at_delta, profiles))
}

/// The run's pictures: F(δ) with F_MAX (`force.svg`), the keel-bottom profiles
/// (`keel_bottom.svg`), α_t(δ) (`failure_angle.svg`) and the rubble as punched, projected on
/// x–y (`side_view.svg`).
#[allow(clippy::too_many_arguments)]
fn write_figures(
    dir: &Path,
    rubble: &World,
    scene: &KeelScene,
    (deltas, forces): (&[f64], &[f64]),
    plat: Option<analysis::Plateau>,
    (engine, friction): (&str, f64),
    profiles: &[(f64, analysis::BottomProfile)],
    at_delta: &[AtDelta],
) -> Result<(), String> {
    let mut series = vec![Series {
        name: "F(δ)".into(),
        points: deltas
            .iter()
            .zip(forces)
            .map(|(a, b)| (a * 1000.0, b / 1000.0))
            .collect(),
        dashed: false,
        markers: false,
        colour: None,
        tags: Vec::new(),
    }];
    if let Some(p) = plat {
        series.push(Series {
            name: if p.reached {
                format!("F_MAX = {:.1} kN", p.f_max / 1000.0)
            } else {
                format!("F_MAX = {:.1} kN (plateau not reached)", p.f_max / 1000.0)
            },
            points: vec![(p.start * 1000.0, p.f_max / 1000.0), (p.end * 1000.0, p.f_max / 1000.0)],
            dashed: true,
            markers: false,
            colour: None,
            tags: Vec::new(),
        });
    }
    let rig = read_rig_record(dir)?;
    if !rig.is_empty() {
        series[0].name = "F(δ), δ of the drive".into();
        series.push(Series {
            name: "rig force against the indenter's own δ".into(),
            points: rig.iter().map(|(d, f)| (d * 1000.0, f / 1000.0)).collect(),
            dashed: false,
            markers: false,
            colour: None,
            tags: Vec::new(),
        });
    }
    let title = format!("Indenter force ({engine} engine), μ = {friction}");
    std::fs::write(
        dir.join("force.svg"),
        figure::line_plot(&title, "δ [mm]", "F [kN]", &series, true)?,
    )
    .map_err(err)?;
    let vb: Vec<Series> = profiles
        .iter()
        .map(|(fd, p)| Series {
            name: format!("δ = {} mm", (fd * 1000.0).round()),
            points: p.r.iter().zip(&p.v_b).map(|(r, v)| (*r, v * 1000.0)).collect(),
            dashed: false,
            markers: false,
            colour: None,
            tags: Vec::new(),
        })
        .collect();
    std::fs::write(
        dir.join("keel_bottom.svg"),
        figure::line_plot("Keel-bottom displacement v_b(r)", "r [m]", "v_b [mm]", &vb, true)?,
    )
    .map_err(err)?;
    let fa_pts: Vec<(f64, f64)> = at_delta
        .iter()
        .filter_map(|a| a.failure_angle_deg.map(|x| (a.delta_m * 1000.0, x)))
        .collect();
    std::fs::write(
        dir.join("failure_angle.svg"),
        figure::line_plot(
            "Failure angle α_t(δ) (v_t = 100 mm)",
            "δ [mm]",
            "α_t [°]",
            &[Series {
                name: if fa_pts.is_empty() {
                    "α_t: v_b crosses v_t nowhere".into()
                } else {
                    "α_t".into()
                },
                points: fa_pts,
                dashed: false,
                markers: true,
                colour: None,
                tags: Vec::new(),
            }],
            true,
        )?,
    )
    .map_err(err)?;
    let at_start = crate::experiment::punch::block_vertices(rubble);
    std::fs::write(
        dir.join("side_view.svg"),
        cut_away(&at_start, &at_start, scene, 0.0, "Rubble as punched")?,
    )
    .map_err(err)?;
    Ok(())
}

/// The rubble cut at z = 0 and seen along −z: the blocks whose centroid was behind the cut
/// (z < 0) in the rubble as punched (`start`), drawn where they are (`now`) from the farthest
/// to the nearest, each coloured by the height y₀ of its centroid as punched (as the reference
/// study shows its snapshots), with the sheet and the indenter at δ = `delta`.
fn cut_away(
    start: &[Vec<[f64; 3]>],
    now: &[Vec<[f64; 3]>],
    scene: &KeelScene,
    delta: f64,
    what: &str,
) -> Result<String, String> {
    let centroid = |v: &[[f64; 3]]| {
        let n = v.len() as f64;
        v.iter()
            .fold([0.0; 3], |c, p| [c[0] + p[0] / n, c[1] + p[1] / n, c[2] + p[2] / n])
    };
    let mut behind: Vec<(f64, f64, usize)> = start
        .iter()
        .enumerate()
        .map(|(j, v)| (centroid(&now[j])[2], centroid(v), j))
        .filter(|(_, c0, _)| c0[2] < 0.0)
        .map(|(z, c0, j)| (z, c0[1], j))
        .collect();
    behind.sort_by(|a, b| a.0.total_cmp(&b.0));
    let polys: Vec<(Vec<(f64, f64)>, f64)> = behind
        .iter()
        .map(|&(_, y0, j)| (figure::hull_2d(now[j].iter().map(|p| (p[0], p[1])).collect()), y0))
        .collect();
    let (lo, hi) = polys
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| (a.min(p.1), b.max(p.1)));
    let (pool, sheet_y, d, delta0) = (
        scene.pool_side_m,
        scene.sheet_y_m,
        scene.indenter_diameter_m,
        scene.delta0(),
    );
    let r = d / 2.0;
    let bottom = -delta0 - delta;
    let line = |points: Vec<(f64, f64)>, colour: usize| Series {
        name: String::new(),
        points,
        dashed: false,
        markers: false,
        colour: Some(colour),
        tags: Vec::new(),
    };
    let marks = [
        line(vec![(-pool / 2.0, sheet_y), (-r, sheet_y)], 1),
        line(vec![(r, sheet_y), (pool / 2.0, sheet_y)], 1),
        line(
            vec![(-r, sheet_y + 0.3), (-r, bottom), (r, bottom), (r, sheet_y + 0.3)],
            2,
        ),
    ];
    figure::coloured_polygons(
        &format!(
            "{what} at δ = {:.0} mm: blocks behind z = 0, seen along −z",
            delta * 1e3
        ),
        "x [m]",
        "y [m]",
        &polys,
        (lo, hi.max(lo + 1e-9)),
        "y₀ [m]",
        &marks,
    )
}

/// Analyses the run folder `dir` and writes the report files into it, in stages: the record
/// (repaired if it lacks a re-settle) and the rubble as punched; its keel (h, h_δ0, η); the
/// force record (F_MAX by the plateau rule, τ_δ0, the cone buoyancies F_α); the fields and
/// profiles at each field δ (`fields_at_deltas`); the pictures (`write_figures`); and
/// `summary.json`, every scalar result with the inputs that produced it.
pub fn analyse(dir: &Path) -> Result<Summary, String> {
    let run = RunFolder::new(dir);
    let (text, name) = run.read_scenario()?;
    let sc = Scenario::parse(&text, &name).map_err(err)?;
    let mut record = run.read_record()?;
    if run.recover_settle(&mut record)? {
        run.write_record(&record)?;
        eprintln!(
            "keelsim: {}: experiment.json lacked the re-settle the punch started from; recovered from settle/rubble.json and saved",
            dir.display()
        );
    }
    let rubble_path = run.locate(&record.rubble.clone().ok_or("the run has no rubble")?);
    let rubble = SavedState::load(&rubble_path)?.restore()?;
    let ind = sc.indenter.as_ref().ok_or("the scenario has no [indenter]")?;
    let scene = sc.keel_scene(&name)?;
    let (pool, d, delta0) = (scene.pool_side_m, scene.indenter_diameter_m, scene.delta0());
    let punch = sc
        .punch_settings(&name)
        .map_err(err)?
        .ok_or("the scenario has no [punch]")?;
    let phys = rubble.physics;

    // Keel geometry of the rubble as punched.
    let keel = keel_of(&rubble, &scene);
    let (eta, ice) = (keel.porosity, keel.ice_volume_m3);

    // The force record.
    let (deltas, forces) = read_force(dir)?;
    let rule = PlateauRule::default();
    let plat = analysis::plateau(&deltas, &forces, &rule);
    let tau = plat.map(|p| analysis::tau_delta0(p.f_max, d, keel.h_delta0_m));
    let cones: Vec<(f64, f64)> = punch
        .cone_angles_deg
        .iter()
        .map(|&a| {
            (
                a,
                analysis::cone_buoyancy(
                    a.to_radians(),
                    keel.h_delta0_m,
                    d,
                    eta,
                    phys.water_density,
                    phys.ice_density,
                    phys.gravity,
                ),
            )
        })
        .collect();

    // Fields and profiles at the chosen δ, then the pictures.
    let start = crate::experiment::punch::block_vertices(&rubble);
    let p0 = flat(&start);
    let earlier: Vec<AtDelta> = std::fs::read_to_string(run.summary())
        .ok()
        .and_then(|t| serde_json::from_str::<Summary>(&t).ok())
        .map_or(Vec::new(), |s| s.at_delta);
    let (at_delta, profiles) = fields_at_deltas(
        &run,
        &earlier,
        &start,
        &p0,
        &punch.field_deltas,
        &scene,
        keel.h_delta0_m,
    )?;
    let engine = record.engine.as_deref().unwrap_or("native");
    let friction = record.punch.as_ref().map_or(f64::NAN, |p| p.friction);
    write_figures(
        dir,
        &rubble,
        &scene,
        (&deltas, &forces),
        plat,
        (engine, friction),
        &profiles,
        &at_delta,
    )?;

    let punch_numerics = record
        .punch
        .as_ref()
        .and_then(|p| p.numerics)
        .unwrap_or(rubble.numerics);
    let summary = Summary {
        keelsim_version: env!("CARGO_PKG_VERSION").into(),
        scenario: sc.name.clone().unwrap_or_default(),
        inputs: text.clone(),
        seed: sc.rubble.as_ref().and_then(|r| r.seed),
        blocks: rubble.bodies.len(),
        tetrahedra: rubble
            .bodies
            .shape
            .iter()
            .map(|&s| rubble.shapes[s as usize].tets.len())
            .sum(),
        engine: record.engine.clone().unwrap_or_else(|| "native".into()),
        rapier: record.rapier,
        dt_s: record.rapier.map_or(punch_numerics.dt, |r| r.dt),
        penalty_n_m2: punch_numerics.penalty,
        damping_n_s_m3: punch_numerics.damping,
        slip_epsilon_m_s: punch_numerics.slip_epsilon,
        friction: record.punch.as_ref().map_or(rubble.numerics.friction, |p| p.friction),
        indenter_diameter_m: d,
        indenter_speed_m_s: ind.speed_m_s.unwrap_or(0.0),
        sheet_friction: sc.sheet.as_ref().and_then(|s| s.friction).unwrap_or(0.0),
        delta0_m: delta0,
        pool_side_m: pool,
        ice_volume_m3: ice,
        generation: record.generation.clone(),
        punch: record.punch.clone(),
        settle: record.settle.clone(),
        rubble_friction: Some(rubble.numerics.friction),
        settle_reused_from: std::fs::read_to_string(run.settle().reused_from())
            .ok()
            .map(|t| t.trim().to_string()),
        plateau_rule: rule,
        f_max_n: plat.map(|p| p.f_max),
        plateau_start_m: plat.map(|p| p.start),
        plateau_end_m: plat.map(|p| p.end),
        plateau_reached: plat.map(|p| p.reached),
        keel_cell_m: keel.keel_cell_m,
        h_m: keel.h_m,
        h_delta0_m: keel.h_delta0_m,
        porosity: eta,
        tau_delta0_pa: tau,
        cone_buoyancy_n: cones,
        at_delta,
        bonded: bonded_summary(
            dir,
            analysis::peak_residual(&deltas, &forces, rule.window, d, keel.h_delta0_m),
        )?,
    };
    // Written whole: a sweep in another process reads every summary.json it finds.
    let text = serde_json::to_string_pretty(&summary).map_err(err)?;
    crate::checkpoint::write_whole(&run.summary(), |part| std::fs::write(part, &text))?;
    Ok(summary)
}
