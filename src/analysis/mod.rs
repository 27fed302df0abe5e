//! Analysis of a punch-through run (method §4): the plateau force F_MAX, keel thickness h and
//! h_δ0, porosity, shear strength τ_δ0, buoyancy of a rubble cone F_α, the displacement field
//! v_r(r, y), the keel-bottom profile v_b(r), compaction and the failure angle α_t. Every
//! rule is a small pure function, documented with its parameters and tested on synthetic data.

pub mod keel;

use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// The plateau rule for F_MAX.
///
/// F(δ) is smoothed by a centred moving average over `window` (m of δ). With M the largest
/// smoothed value, the plateau begins at the first δ where the smoothed force reaches
/// `fraction` · M (the force has stopped rising) and runs to the end of the record; F_MAX is
/// the mean of the raw force over the plateau. A plateau shorter than `min_length` (m) means
/// the force was still rising at the end of the record: `reached` is then false.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PlateauRule {
    pub window: f64,
    pub fraction: f64,
    pub min_length: f64,
}

impl Default for PlateauRule {
    /// 25 mm window, 90 % of the smoothed maximum, at least 100 mm of plateau.
    fn default() -> Self {
        PlateauRule {
            window: 0.025,
            fraction: 0.9,
            min_length: 0.1,
        }
    }
}

/// Result of the plateau rule.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Plateau {
    /// F_MAX (N).
    pub f_max: f64,
    /// δ where the plateau starts and ends (m).
    pub start: f64,
    pub end: f64,
    /// Largest smoothed force (N).
    pub smoothed_peak: f64,
    /// Whether the plateau is at least `min_length` long.
    pub reached: bool,
}

/// Centred moving average of `f` over a δ window (m); `d` must be increasing.
pub fn moving_average(d: &[f64], f: &[f64], window: f64) -> Vec<f64> {
    let (mut lo, mut hi, mut sum) = (0usize, 0usize, 0.0);
    let mut out = Vec::with_capacity(f.len());
    for i in 0..f.len() {
        while hi < f.len() && d[hi] <= d[i] + window / 2.0 {
            sum += f[hi];
            hi += 1;
        }
        while d[lo] < d[i] - window / 2.0 {
            sum -= f[lo];
            lo += 1;
        }
        out.push(sum / (hi - lo) as f64);
    }
    out
}

/// F_MAX by the plateau rule (see [`PlateauRule`]). `None` for an empty record.
pub fn plateau(d: &[f64], f: &[f64], rule: &PlateauRule) -> Option<Plateau> {
    if d.is_empty() || d.len() != f.len() {
        return None;
    }
    let s = moving_average(d, f, rule.window);
    let peak = s.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    let i0 = s.iter().position(|&x| x >= rule.fraction * peak)?;
    let plateau = &f[i0..];
    let f_max = plateau.iter().sum::<f64>() / plateau.len() as f64;
    let (start, end) = (d[i0], d[d.len() - 1]);
    Some(Plateau {
        f_max,
        start,
        end,
        smoothed_peak: peak,
        reached: end - start >= rule.min_length,
    })
}

/// The first δ at which the force, smoothed as the plateau rule smooths it (`rule.window`),
/// reaches `level` (N): where F first reaches F_MAX. None if it never does.
pub fn delta_at_level(d: &[f64], f: &[f64], rule: &PlateauRule, level: f64) -> Option<f64> {
    if d.is_empty() || d.len() != f.len() {
        return None;
    }
    let s = moving_average(d, f, rule.window);
    s.iter().position(|&x| x >= level).map(|i| d[i])
}

/// The peak and residual of a record that rises to a peak and drops (a bonded rubble).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct PeakResidual {
    /// F_P: the largest force smoothed over the plateau rule's window (N), at δ_P (m).
    pub f_peak_n: f64,
    pub delta_peak_m: f64,
    /// F_R: the mean raw force over the last `RESIDUAL_SHARE` of the record (N).
    pub f_residual_n: f64,
    /// Azarnejad & Brown's strength (F_P − F_R)/(π d h_δ0) (Pa).
    pub tau_peak_residual_pa: f64,
}

/// The share of the record's δ range, at its end, over which F_R is averaged.
pub const RESIDUAL_SHARE: f64 = 0.2;

/// F_P, δ_P and F_R of a record (see [`PeakResidual`]) with the smoothing window `window`
/// (m), and the strength (F_P − F_R)/(π d h_δ0). `None` for an empty record.
pub fn peak_residual(d: &[f64], f: &[f64], window: f64, indenter_diameter: f64, h_delta0: f64) -> Option<PeakResidual> {
    if d.is_empty() || d.len() != f.len() {
        return None;
    }
    let s = moving_average(d, f, window);
    let (i_peak, &f_peak) = s.iter().enumerate().max_by(|a, b| a.1.total_cmp(b.1))?;
    let from = d[d.len() - 1] - RESIDUAL_SHARE * (d[d.len() - 1] - d[0]);
    let tail: Vec<f64> = d.iter().zip(f).filter(|(x, _)| **x >= from).map(|(_, y)| *y).collect();
    let f_residual = tail.iter().sum::<f64>() / tail.len() as f64;
    Some(PeakResidual {
        f_peak_n: f_peak,
        delta_peak_m: d[i_peak],
        f_residual_n: f_residual,
        tau_peak_residual_pa: (f_peak - f_residual) / (PI * indenter_diameter * h_delta0),
    })
}

/// Shear strength on a cylindrical failure surface, τ_δ0 = F_MAX / (π d h_δ0) (Pa).
pub fn tau_delta0(f_max: f64, indenter_diameter: f64, h_delta0: f64) -> f64 {
    f_max / (PI * indenter_diameter * h_delta0)
}

/// Porosity η_r = (V_r − V_i) / V_r with V_r = h a² − π (d/2)² δ0, the rubble volume below
/// the sheet less the indenter's volume below the sheet (method §4).
pub fn porosity(h: f64, pool_side: f64, indenter_diameter: f64, delta0: f64, ice_volume: f64) -> f64 {
    let v_r = h * pool_side * pool_side - PI * (indenter_diameter / 2.0).powi(2) * delta0;
    (v_r - ice_volume) / v_r
}

/// Buoyancy of a truncated rubble cone under the indenter, F_α = (ρ_w − ρ_i)(1 − η) V_α g
/// with V_α = (π h / 3) [R² + R (R + h tan α) + (R + h tan α)²], R = d/2, h = h_δ0 (N).
pub fn cone_buoyancy(
    alpha_rad: f64,
    h_delta0: f64,
    indenter_diameter: f64,
    porosity: f64,
    water_density: f64,
    ice_density: f64,
    gravity: f64,
) -> f64 {
    let r = indenter_diameter / 2.0;
    let r2 = r + h_delta0 * alpha_rad.tan();
    let v = PI * h_delta0 / 3.0 * (r * r + r * r2 + r2 * r2);
    (water_density - ice_density) * (1.0 - porosity) * v * gravity
}

/// A convex block as its world face planes: inside is n·x ≤ o for every (n, o).
#[derive(Clone, Debug)]
pub struct ConvexBlock {
    pub planes: Vec<([f64; 3], f64)>,
    /// Horizontal bounds [x_min, x_max, z_min, z_max] (m).
    pub bounds: [f64; 4],
}

/// Lowest point of a convex block on the vertical line through (x, z), if the line meets it.
pub fn lowest_on_vertical(b: &ConvexBlock, x: f64, z: f64) -> Option<f64> {
    let (mut lo, mut hi) = (f64::NEG_INFINITY, f64::INFINITY);
    for (n, o) in &b.planes {
        let rhs = o - n[0] * x - n[2] * z;
        if n[1].abs() < 1e-12 {
            if rhs < 0.0 {
                return None;
            }
        } else if n[1] > 0.0 {
            hi = hi.min(rhs / n[1]);
        } else {
            lo = lo.max(rhs / n[1]);
        }
    }
    (lo <= hi && lo.is_finite()).then_some(lo)
}

/// Keel thickness from the lowest ice point of each column of a square grid over the pool.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct KeelThickness {
    /// h: mean thickness below the sheet over all columns of the pool, empty columns
    /// counting 0 (m).
    pub h: f64,
    /// h_δ0: mean thickness below the indenter's initial bottom over the columns whose centre
    /// lies under the indenter (m).
    pub h_delta0: f64,
    /// Grid cell size (m) and number of columns.
    pub cell: f64,
    pub columns: usize,
}

/// The keel-bottom rule: columns of side `cell` over the square pool of side `pool` centred on
/// the axis; in each, the lowest ice point on the column's centre line. h and h_δ0 as in
/// [`KeelThickness`]; `sheet_y` is the sheet bottom, `delta0` the indenter's initial depth.
pub fn keel_thickness(
    blocks: &[ConvexBlock],
    pool: f64,
    cell: f64,
    sheet_y: f64,
    indenter_diameter: f64,
    delta0: f64,
) -> KeelThickness {
    let n = (pool / cell).round().max(1.0) as usize;
    let cell = pool / n as f64;
    let mut lowest = vec![f64::INFINITY; n * n];
    let idx = |v: f64| (((v + pool / 2.0) / cell).floor().max(0.0) as usize).min(n - 1);
    for b in blocks {
        let (i0, i1, k0, k1) = (idx(b.bounds[0]), idx(b.bounds[1]), idx(b.bounds[2]), idx(b.bounds[3]));
        for i in i0..=i1 {
            for k in k0..=k1 {
                let (x, z) = (
                    -pool / 2.0 + (i as f64 + 0.5) * cell,
                    -pool / 2.0 + (k as f64 + 0.5) * cell,
                );
                if let Some(y) = lowest_on_vertical(b, x, z) {
                    let l = &mut lowest[i * n + k];
                    *l = l.min(y);
                }
            }
        }
    }
    let r = indenter_diameter / 2.0;
    let (mut sum, mut sum_ind, mut n_ind) = (0.0, 0.0, 0usize);
    for i in 0..n {
        for k in 0..n {
            let y = lowest[i * n + k];
            let thick = if y.is_finite() { (sheet_y - y).max(0.0) } else { 0.0 };
            sum += thick;
            let (x, z) = (
                -pool / 2.0 + (i as f64 + 0.5) * cell,
                -pool / 2.0 + (k as f64 + 0.5) * cell,
            );
            if x.hypot(z) < r {
                sum_ind += if y.is_finite() {
                    (sheet_y - delta0 - y).max(0.0)
                } else {
                    0.0
                };
                n_ind += 1;
            }
        }
    }
    KeelThickness {
        h: sum / (n * n) as f64,
        h_delta0: if n_ind > 0 { sum_ind / n_ind as f64 } else { 0.0 },
        cell,
        columns: n * n,
    }
}

/// Displacement field v_r(r, y): the downward displacement of material surface points
/// (block vertices), binned on their initial position (r = distance from the axis, y) and
/// averaged — which is the average over the angle around the axis.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Field {
    pub dr: f64,
    pub dy: f64,
    pub y_top: f64,
    pub nr: usize,
    pub ny: usize,
    /// Mean downward displacement per bin (m), NaN where empty; index [iy * nr + ir].
    pub mean: Vec<f64>,
    pub count: Vec<u32>,
}

/// Bins the downward displacement −(y − y0) of points with initial positions `p0` and current
/// positions `p` on an (r, y) grid: r from 0 with bins `dr`, y from `y_top` down with bins `dy`.
pub fn displacement_field(
    p0: &[[f64; 3]],
    p: &[[f64; 3]],
    dr: f64,
    dy: f64,
    r_max: f64,
    y_top: f64,
    y_bottom: f64,
) -> Field {
    let nr = (r_max / dr).ceil().max(1.0) as usize;
    let ny = ((y_top - y_bottom) / dy).ceil().max(1.0) as usize;
    let mut sum = vec![0.0; nr * ny];
    let mut count = vec![0u32; nr * ny];
    for (a, b) in p0.iter().zip(p) {
        let r = a[0].hypot(a[2]);
        let (ir, iy) = ((r / dr).floor() as usize, ((y_top - a[1]) / dy).floor());
        if ir >= nr || iy < 0.0 || iy as usize >= ny {
            continue;
        }
        let k = iy as usize * nr + ir;
        sum[k] += -(b[1] - a[1]);
        count[k] += 1;
    }
    let mean = sum
        .iter()
        .zip(&count)
        .map(|(s, &c)| if c > 0 { s / c as f64 } else { f64::NAN })
        .collect();
    Field {
        dr,
        dy,
        y_top,
        nr,
        ny,
        mean,
        count,
    }
}

impl Field {
    /// A field as the analysis writes it (`field_XXXmm.csv`: r_m, y_m, v_r_m, points per
    /// non-empty bin), on bins `dr` × `dy` from `y_top` down.
    pub fn from_csv(text: &str, dr: f64, dy: f64, y_top: f64) -> Result<Field, String> {
        let mut bins = Vec::new();
        for (i, line) in text.lines().enumerate().skip(1) {
            let v: Vec<f64> = line
                .split(',')
                .map(|x| x.parse::<f64>())
                .collect::<Result<_, _>>()
                .map_err(|e| format!("line {}: {e}", i + 1))?;
            let [r, y, v_r, n] = v[..] else {
                return Err(format!("line {}: {} columns, not 4", i + 1, v.len()));
            };
            bins.push((
                (r / dr).floor() as usize,
                ((y_top - y) / dy).floor() as usize,
                v_r,
                n as u32,
            ));
        }
        let nr = bins.iter().map(|b| b.0 + 1).max().unwrap_or(0);
        let ny = bins.iter().map(|b| b.1 + 1).max().unwrap_or(0);
        let mut f = Field {
            dr,
            dy,
            y_top,
            nr,
            ny,
            mean: vec![f64::NAN; nr * ny],
            count: vec![0; nr * ny],
        };
        for (ir, iy, v_r, n) in bins {
            f.mean[iy * nr + ir] = v_r;
            f.count[iy * nr + ir] = n;
        }
        Ok(f)
    }
}

/// The mean of several runs' fields, each divided by its δ: per bin the mean of v_r/δ over
/// the runs that have points there, kept where at least half of the runs do (so that the
/// edge of the mean field is not one rubble's edge); `count` is the number of runs averaged.
/// The fields must share their bins (dr, dy, y_top).
pub fn mean_normalised_field(fields: &[(Field, f64)]) -> Result<Field, String> {
    let Some((first, _)) = fields.first() else {
        return Err("no fields to average".into());
    };
    if let Some((f, _)) = fields
        .iter()
        .find(|(f, _)| (f.dr, f.dy, f.y_top) != (first.dr, first.dy, first.y_top))
    {
        return Err(format!(
            "fields on different bins: dr, dy, y_top = {}, {}, {} and {}, {}, {}",
            first.dr, first.dy, first.y_top, f.dr, f.dy, f.y_top
        ));
    }
    let nr = fields.iter().map(|(f, _)| f.nr).max().unwrap_or(0);
    let ny = fields.iter().map(|(f, _)| f.ny).max().unwrap_or(0);
    let mut sum = vec![0.0; nr * ny];
    let mut count = vec![0u32; nr * ny];
    for (f, delta) in fields {
        for iy in 0..f.ny {
            for ir in 0..f.nr {
                let v = f.mean[iy * f.nr + ir];
                if v.is_finite() {
                    sum[iy * nr + ir] += v / delta;
                    count[iy * nr + ir] += 1;
                }
            }
        }
    }
    let enough = fields.len().div_ceil(2) as u32;
    let mean = sum
        .iter()
        .zip(&count)
        .map(|(s, &c)| if c >= enough { s / c as f64 } else { f64::NAN })
        .collect();
    Ok(Field {
        dr: first.dr,
        dy: first.dy,
        y_top: first.y_top,
        nr,
        ny,
        mean,
        count,
    })
}

/// Threshold of the failure-angle rule (m): v_b falls to 100 mm (method §4).
pub const FAILURE_THRESHOLD: f64 = 0.1;
/// Columns that define keel-bottom points, and the radial bins of v_b (m).
pub const BOTTOM_CELL: f64 = 0.5;
pub const BOTTOM_DR: f64 = 0.25;

/// The keel-bottom points: in each square column (side `cell`) of the initial configuration,
/// the lowest block vertex. Returns their indices into `p0`.
pub fn keel_bottom_points(p0: &[[f64; 3]], cell: f64) -> Vec<usize> {
    let mut best: std::collections::BTreeMap<(i64, i64), usize> = std::collections::BTreeMap::new();
    for (i, a) in p0.iter().enumerate() {
        let key = ((a[0] / cell).floor() as i64, (a[2] / cell).floor() as i64);
        let e = best.entry(key).or_insert(i);
        if a[1] < p0[*e][1] {
            *e = i;
        }
    }
    best.into_values().collect()
}

/// Keel-bottom profile v_b(r): mean downward displacement and mean initial depth of the
/// keel-bottom points, binned by initial r (bins `dr`).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct BottomProfile {
    pub r: Vec<f64>,
    pub v_b: Vec<f64>,
    pub y0: Vec<f64>,
    pub count: Vec<u32>,
}

impl BottomProfile {
    /// Header of the CSV form (`keel_bottom_XXXmm.csv`): one row per non-empty bin.
    const CSV_HEADER: &'static str = "r_m,v_b_m,y_bottom_m,points";

    /// The profile as the analysis writes it: r (m), v_b (m), mean initial y (m), points.
    pub fn to_csv(&self) -> String {
        let mut csv = format!("{}\n", Self::CSV_HEADER);
        for k in 0..self.r.len() {
            csv.push_str(&format!(
                "{},{},{},{}\n",
                self.r[k], self.v_b[k], self.y0[k], self.count[k]
            ));
        }
        csv
    }

    /// A profile read back from [`BottomProfile::to_csv`]'s form; None if a row is not in it.
    pub fn from_csv(text: &str) -> Option<BottomProfile> {
        let mut prof = BottomProfile {
            r: vec![],
            v_b: vec![],
            y0: vec![],
            count: vec![],
        };
        for line in text.lines().skip(1) {
            let f: Vec<&str> = line.split(',').collect();
            let [r, v_b, y0, count] = f[..] else { return None };
            prof.r.push(r.parse().ok()?);
            prof.v_b.push(v_b.parse().ok()?);
            prof.y0.push(y0.parse().ok()?);
            prof.count.push(count.parse().ok()?);
        }
        Some(prof)
    }
}

pub fn bottom_profile(p0: &[[f64; 3]], p: &[[f64; 3]], bottom: &[usize], dr: f64, r_max: f64) -> BottomProfile {
    let n = (r_max / dr).ceil().max(1.0) as usize;
    let (mut v, mut y, mut c) = (vec![0.0; n], vec![0.0; n], vec![0u32; n]);
    for &i in bottom {
        let r = p0[i][0].hypot(p0[i][2]);
        let k = (r / dr).floor() as usize;
        if k < n {
            v[k] += -(p[i][1] - p0[i][1]);
            y[k] += p0[i][1];
            c[k] += 1;
        }
    }
    let mut out = BottomProfile {
        r: vec![],
        v_b: vec![],
        y0: vec![],
        count: vec![],
    };
    for k in 0..n {
        if c[k] > 0 {
            out.r.push((k as f64 + 0.5) * dr);
            out.v_b.push(v[k] / c[k] as f64);
            out.y0.push(y[k] / c[k] as f64);
            out.count.push(c[k]);
        }
    }
    out
}

/// Compaction under the indenter, (v̄_b − δ) / h_δ0, with v̄_b the mean v_b of the keel-bottom
/// points whose initial r is below d/2.
pub fn compaction(
    p0: &[[f64; 3]],
    p: &[[f64; 3]],
    bottom: &[usize],
    indenter_diameter: f64,
    delta: f64,
    h_delta0: f64,
) -> Option<f64> {
    let under: Vec<f64> = bottom
        .iter()
        .filter(|&&i| p0[i][0].hypot(p0[i][2]) < indenter_diameter / 2.0)
        .map(|&i| -(p[i][1] - p0[i][1]))
        .collect();
    if under.is_empty() || h_delta0 <= 0.0 {
        return None;
    }
    let vb = under.iter().sum::<f64>() / under.len() as f64;
    Some((vb - delta) / h_delta0)
}

/// Failure angle α_t = arctan((r_t − d/2) / |y_t|) (rad), where (r_t, y_t) is the keel-bottom
/// point at which v_b first falls to the threshold `v_t` going out from the axis (linear
/// interpolation between profile bins). `None` when v_b never reaches v_t, or never falls below it,
/// or first falls to it inside the indenter's radius (r_t < d/2: the rubble under the indenter
/// compacted so that its bottom moved less than v_t, and the formula would put the failure
/// surface under the indenter, with a negative angle).
pub fn failure_angle(profile: &BottomProfile, indenter_diameter: f64, v_t: f64) -> Option<(f64, f64, f64)> {
    failure_angle_signed(profile, indenter_diameter, v_t).filter(|f| f.1 >= indenter_diameter / 2.0)
}

/// The failure angle's rule without its last condition: where v_b first falls to `v_t` inside
/// the indenter's radius, the angle is negative. At the very start of a punch that is where
/// the deformation is, around the axis (the reference reports α_t < 0 there).
pub fn failure_angle_signed(profile: &BottomProfile, indenter_diameter: f64, v_t: f64) -> Option<(f64, f64, f64)> {
    let k0 = profile.v_b.iter().position(|&v| v > v_t)?;
    (k0 + 1..profile.r.len()).find(|&k| profile.v_b[k] <= v_t).map(|k| {
        let (v1, v2) = (profile.v_b[k - 1], profile.v_b[k]);
        let t = (v1 - v_t) / (v1 - v2);
        let r_t = profile.r[k - 1] + t * (profile.r[k] - profile.r[k - 1]);
        let y_t = profile.y0[k - 1] + t * (profile.y0[k] - profile.y0[k - 1]);
        (((r_t - indenter_diameter / 2.0) / y_t.abs()).atan(), r_t, y_t)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn noise(i: usize) -> f64 {
        // Deterministic pseudo-noise in [−1, 1].
        let x = ((i as f64 * 12.9898).sin() * 43758.5453).fract();
        2.0 * x.abs() - 1.0
    }

    #[test]
    fn the_mean_field_is_the_mean_of_v_r_over_delta_where_half_the_runs_have_points() {
        // Three runs whose displacement grows with δ as v_r = δ (1 − r/2) near the axis: the
        // mean of v_r/δ is 1 − r/2 in every bin the three share; a bin that only the first
        // run reaches is left blank, one that two of three reach is kept.
        let field = |delta: f64, extra: usize| {
            let p0: Vec<[f64; 3]> = (0..4 + extra).map(|i| [0.25 + 0.5 * i as f64, -0.1, 0.0]).collect();
            let p: Vec<[f64; 3]> = p0
                .iter()
                .map(|a| [a[0], a[1] - delta * (1.0 - a[0] / 2.0), a[2]])
                .collect();
            (displacement_field(&p0, &p, 0.5, 0.2, 3.0, 0.0, -1.0), delta)
        };
        let runs = [field(0.1, 2), field(0.3, 1), field(0.5, 0)];
        let mean = mean_normalised_field(&runs).unwrap();
        for ir in 0..4 {
            let r = 0.25 + 0.5 * ir as f64;
            assert!(
                (mean.mean[ir] - (1.0 - r / 2.0)).abs() < 1e-12,
                "bin {ir}: {}",
                mean.mean[ir]
            );
            assert_eq!(mean.count[ir], 3);
        }
        assert_eq!(mean.count[4], 2);
        assert!(mean.mean[4].is_finite(), "two of three runs reach bin 4");
        assert!(mean.mean[5].is_nan(), "one of three runs reaches bin 5");
        // Read back from the analysis's CSV form, a field is the same.
        let (f, _) = &runs[0];
        let mut csv = String::from("r_m,y_m,v_r_m,points\n");
        for ir in 0..f.nr {
            if f.count[ir] > 0 {
                csv.push_str(&format!(
                    "{},{},{},{}\n",
                    (ir as f64 + 0.5) * 0.5,
                    -0.1,
                    f.mean[ir],
                    f.count[ir]
                ));
            }
        }
        let back = Field::from_csv(&csv, 0.5, 0.2, 0.0).unwrap();
        assert_eq!(back.mean[..back.nr], f.mean[..back.nr]);
        assert!(mean_normalised_field(&[(back, 0.1), (field(0.1, 0).0, 0.1)]).is_ok());
        let other_bins = displacement_field(&[[0.1, -0.1, 0.0]], &[[0.1, -0.2, 0.0]], 0.25, 0.2, 1.0, 0.0, -1.0);
        assert!(mean_normalised_field(&[runs[0].clone(), (other_bins, 0.1)]).is_err());
    }

    #[test]
    fn plateau_of_a_saturating_curve_is_its_level() {
        // F = F0 (1 − e^(−δ/λ)) with λ = 30 mm, ±10 % noise, recorded every mm to 700 mm.
        let d: Vec<f64> = (1..=700).map(|i| i as f64 * 1e-3).collect();
        let f: Vec<f64> = d
            .iter()
            .enumerate()
            .map(|(i, &x)| 1e5 * (1.0 - (-x / 0.03).exp()) + 1e4 * noise(i))
            .collect();
        let p = plateau(&d, &f, &PlateauRule::default()).unwrap();
        assert!(p.reached);
        // The plateau starts where the curve is within 10 % (δ ≈ λ ln 10 ≈ 69 mm, less the
        // noise's help) and the mean over it is within 1 % of F0 (the early part of the
        // plateau is 2–10 % low over ~10 % of its length).
        assert!((0.04..0.09).contains(&p.start), "{p:?}");
        assert!((p.f_max - 1e5).abs() < 0.01 * 1e5, "{p:?}");
    }

    #[test]
    fn a_saturating_curve_first_reaches_its_plateau_level_where_it_crosses_it() {
        // F = F0 (1 − e^(−δ/λ)), λ = 30 mm: F_MAX lies below F0, so the curve crosses it once;
        // the smoothing (25 mm) moves the crossing by less than the record interval here.
        let (f0, lambda) = (1e5, 0.03);
        let d: Vec<f64> = (1..=500).map(|i| i as f64 * 1e-3).collect();
        let f: Vec<f64> = d.iter().map(|x| f0 * (1.0 - (-x / lambda).exp())).collect();
        let rule = PlateauRule::default();
        let p = plateau(&d, &f, &rule).unwrap();
        let at = delta_at_level(&d, &f, &rule, p.f_max).unwrap();
        let exact = -lambda * (1.0 - p.f_max / f0).ln();
        assert!((at - exact).abs() <= 2e-3, "{at} against {exact}");
        assert_eq!(delta_at_level(&d, &f, &rule, 2.0 * f0), None);
    }

    #[test]
    fn a_force_still_rising_has_no_plateau() {
        let d: Vec<f64> = (1..=500).map(|i| i as f64 * 1e-3).collect();
        let f: Vec<f64> = d.iter().map(|&x| 1e5 * x).collect();
        let p = plateau(&d, &f, &PlateauRule::default()).unwrap();
        assert!(!p.reached, "{p:?}");
    }

    #[test]
    fn shear_strength_porosity_and_cone_buoyancy_by_hand() {
        // 10 kN on a 4.7 m indenter over 2 m: τ = 10 000 / (π · 4.7 · 2) = 338.6 Pa.
        assert!((tau_delta0(1e4, 4.7, 2.0) - 338.627).abs() < 1e-3);
    }

    #[test]
    fn a_record_that_peaks_and_drops_gives_its_peak_and_residual() {
        // A triangle up to 300 kN at δ = 50 mm, down to 100 kN at 150 mm, flat to 700 mm.
        let d: Vec<f64> = (1..=700).map(|i| i as f64 * 1e-3).collect();
        let f: Vec<f64> = d
            .iter()
            .map(|&x| {
                if x <= 0.05 {
                    6e6 * x
                } else if x <= 0.15 {
                    3e5 - 2e6 * (x - 0.05)
                } else {
                    1e5
                }
            })
            .collect();
        let p = peak_residual(&d, &f, 0.005, 4.7, 2.0).unwrap();
        assert!((p.delta_peak_m - 0.05).abs() < 1.5e-3, "{p:?}");
        // Averaging over a window w centred on the apex lowers it by the slopes' mean × w/4:
        // (6e6 + 2e6)/2 N/m × 1.25 mm = 5 kN.
        assert!(p.f_peak_n <= 3e5 && 3e5 - p.f_peak_n <= 5e3 + 1e-6, "{p:?}");
        assert!((p.f_residual_n - 1e5).abs() < 1e-6, "{p:?}");
        assert!((p.tau_peak_residual_pa - (p.f_peak_n - 1e5) / (PI * 4.7 * 2.0)).abs() < 1e-9);
        // 2 m keel in a 20 m pool, δ0 = 0.1 m, 500 m³ of ice: V_r = 800 − π 2.35² 0.1.
        let vr = 800.0 - PI * 2.35f64.powi(2) * 0.1;
        assert!((porosity(2.0, 20.0, 4.7, 0.1, 500.0) - (vr - 500.0) / vr).abs() < 1e-15);
        // α = 0: a cylinder of radius R and height h.
        let f0 = cone_buoyancy(0.0, 2.0, 4.7, 0.35, 1010.0, 920.0, 9.81);
        assert!((f0 - 90.0 * 0.65 * PI * 2.35 * 2.35 * 2.0 * 9.81).abs() < 1e-9 * f0);
        // Wider cones carry more.
        assert!(cone_buoyancy(0.5, 2.0, 4.7, 0.35, 1010.0, 920.0, 9.81) > f0);
    }

    fn slab(x0: f64, x1: f64, z0: f64, z1: f64, y0: f64, y1: f64) -> ConvexBlock {
        ConvexBlock {
            planes: vec![
                ([1.0, 0.0, 0.0], x1),
                ([-1.0, 0.0, 0.0], -x0),
                ([0.0, 0.0, 1.0], z1),
                ([0.0, 0.0, -1.0], -z0),
                ([0.0, 1.0, 0.0], y1),
                ([0.0, -1.0, 0.0], -y0),
            ],
            bounds: [x0, x1, z0, z1],
        }
    }

    #[test]
    fn keel_thickness_of_a_flat_keel_and_a_deeper_plug() {
        // A 10 m pool: a uniform 1 m slab below the sheet, plus a block to 2 m under the axis.
        let blocks = vec![
            slab(-5.0, 5.0, -5.0, 5.0, -1.0, 0.0),
            slab(-0.5, 0.5, -0.5, 0.5, -2.0, -1.0),
        ];
        let k = keel_thickness(&blocks, 10.0, 0.1, 0.0, 1.0, 0.1);
        // h = 1 + 1 m² · 1 m / 100 m² = 1.01 m (exactly on this grid).
        assert!((k.h - 1.01).abs() < 1e-12, "{k:?}");
        // Under the 1 m indenter (r < 0.5, inside the deeper block): 2 − 0.1 = 1.9 m.
        assert!((k.h_delta0 - 1.9).abs() < 1e-12, "{k:?}");
        // A tilted face: lowest point on a vertical through a 45° plane.
        let wedge = ConvexBlock {
            planes: vec![
                ([0.0, -1.0 / 2f64.sqrt(), 1.0 / 2f64.sqrt()], 0.0),
                ([0.0, 1.0, 0.0], 0.0),
            ],
            bounds: [-1.0, 1.0, -1.0, 1.0],
        };
        assert!((lowest_on_vertical(&wedge, 0.0, -0.3).unwrap() + 0.3).abs() < 1e-12);
    }

    #[test]
    fn field_profile_compaction_and_failure_angle_of_a_sheared_plug() {
        // Keel-bottom points at y = −2 every 0.1 m out to r = 5; a plug of radius 1 pushed down
        // 0.3 m, its displacement falling linearly to 0 between r = 1 and r = 2.5.
        let mut p0 = Vec::new();
        let mut p = Vec::new();
        for i in 0..50 {
            let r = 0.05 + i as f64 * 0.1;
            let v = if r < 1.0 { 0.3 } else { (0.3 * (2.5 - r) / 1.5).max(0.0) };
            p0.push([r, -2.0, 0.0]);
            p.push([r, -2.0 - v, 0.0]);
        }
        let bottom = keel_bottom_points(&p0, 0.1);
        assert_eq!(bottom.len(), 50);
        let prof = bottom_profile(&p0, &p, &bottom, 0.1, 5.0);
        // v_b falls to 0.1 m at r = 2.5 − 1.5/3 = 2.0 m: α_t = atan((2.0 − 1.0)/2).
        let (alpha, r_t, y_t) = failure_angle(&prof, 2.0, 0.1).unwrap();
        assert!((r_t - 2.0).abs() < 1e-9 && (y_t + 2.0).abs() < 1e-12, "{r_t} {y_t}");
        assert!((alpha - 0.5f64.atan()).abs() < 1e-9);
        // Under the indenter (r < 1) the bottom moved with it: no compaction at δ = 0.3.
        assert!(compaction(&p0, &p, &bottom, 2.0, 0.3, 1.9).unwrap().abs() < 1e-12);
        // A compacted plug whose bottom moved 0.15 m at the axis but only 0.05 m by r = 0.6
        // crosses v_t under the indenter: no failure angle (the formula would give a negative
        // one), and none if it never falls below v_t either.
        let plug = |v_of: &dyn Fn(f64) -> f64| {
            let q: Vec<[f64; 3]> = p0.iter().map(|a| [a[0], a[1] - v_of(a[0]), a[2]]).collect();
            bottom_profile(&p0, &q, &bottom, 0.1, 5.0)
        };
        let compacted = plug(&|r| (0.15 - r / 6.0).max(0.0));
        assert_eq!(failure_angle(&compacted, 2.0, 0.1), None);
        // The signed rule gives it: v_b = 0.15 − r/6 falls to 0.1 at r_t = 0.3 (between the
        // bins at 0.25 and 0.35, linear there), α_t = atan((0.3 − 1)/2) < 0.
        let (alpha, r_t, _) = failure_angle_signed(&compacted, 2.0, 0.1).unwrap();
        assert!((r_t - 0.3).abs() < 1e-9, "{r_t}");
        assert!((alpha - (-0.35f64).atan()).abs() < 1e-9, "{alpha}");
        assert_eq!(failure_angle_signed(&plug(&|_| 0.3), 2.0, 0.1), None);
        assert_eq!(failure_angle(&plug(&|_| 0.3), 2.0, 0.1), None);
        // The field bins hold the same displacements.
        let f = displacement_field(&p0, &p, 0.5, 0.5, 5.0, 0.0, -3.0);
        let k = 4 * f.nr; // y bin [−2, −2.5), r bin [0, 0.5)
        assert!(
            (f.mean[k] - 0.3).abs() < 1e-12 && f.count[k] == 5,
            "{:?}",
            &f.mean[k..k + 3]
        );
    }
}
