//! The statistics of the reports: means, sample standard deviations, Student-t confidence
//! intervals of a mean, ranges, relative changes, medians, least-squares lines and planes with
//! the confidence intervals of their coefficients. The t quantiles come from `statrs`.

/// Two-sided 95 % (upper 97.5 %) quantile of Student's t with `dof` degrees of freedom; NaN
/// for none.
pub fn t975(dof: usize) -> f64 {
    use statrs::distribution::{ContinuousCDF, StudentsT};
    if dof == 0 {
        return f64::NAN;
    }
    StudentsT::new(0.0, 1.0, dof as f64).map_or(f64::NAN, |t| t.inverse_cdf(0.975))
}

/// Mean, sample standard deviation and the half-width of the 95 % confidence interval of the
/// mean (t-distribution); NaN where the sample is too small.
pub fn mean_sd_ci(v: &[f64]) -> (f64, f64, f64) {
    let n = v.len();
    if n == 0 {
        return (f64::NAN, f64::NAN, f64::NAN);
    }
    let m = v.iter().sum::<f64>() / n as f64;
    if n < 2 {
        return (m, f64::NAN, f64::NAN);
    }
    let sd = (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt();
    (m, sd, t975(n - 1) * sd / (n as f64).sqrt())
}

/// Relative change a / b − 1 of two measured quantities, if both were measured.
pub fn relative_change(a: Option<f64>, b: Option<f64>) -> Option<f64> {
    Some(a? / b? - 1.0)
}

/// Mean, smallest and largest of `v` (NaN, +∞, −∞ when empty).
pub fn mean_and_range(v: &[f64]) -> (f64, f64, f64) {
    let (lo, hi) = v
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |a, &x| (a.0.min(x), a.1.max(x)));
    (v.iter().sum::<f64>() / v.len() as f64, lo, hi)
}

/// Median of `v` (sorted in place); NaN when empty.
pub fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n == 0 {
        return f64::NAN;
    }
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// A least-squares line y = intercept + slope · x and its coefficient of determination.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LinearFit {
    pub slope: f64,
    pub intercept: f64,
    /// R² = 1 − SS_res / SS_tot (1 for points on the line; NaN if every y is equal).
    pub r2: f64,
    pub n: usize,
    /// The smallest and largest x of the points: the span over which the data back the line.
    pub x_min: f64,
    pub x_max: f64,
}

/// The least-squares line through `points` (x, y); None for fewer than two points or when
/// every x is equal.
pub fn linear_fit(points: &[(f64, f64)]) -> Option<LinearFit> {
    let n = points.len();
    if n < 2 {
        return None;
    }
    let mx = points.iter().map(|p| p.0).sum::<f64>() / n as f64;
    let my = points.iter().map(|p| p.1).sum::<f64>() / n as f64;
    let sxx: f64 = points.iter().map(|p| (p.0 - mx).powi(2)).sum();
    let sxy: f64 = points.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    let syy: f64 = points.iter().map(|p| (p.1 - my).powi(2)).sum();
    if sxx <= 0.0 {
        return None;
    }
    let slope = sxy / sxx;
    let intercept = my - slope * mx;
    let ss_res: f64 = points.iter().map(|p| (p.1 - intercept - slope * p.0).powi(2)).sum();
    Some(LinearFit {
        slope,
        intercept,
        r2: if syy > 0.0 { 1.0 - ss_res / syy } else { f64::NAN },
        n,
        x_min: points.iter().map(|p| p.0).fold(f64::INFINITY, f64::min),
        x_max: points.iter().map(|p| p.0).fold(f64::NEG_INFINITY, f64::max),
    })
}

/// A least-squares fit y = b₀ + Σⱼ bⱼ xⱼ with the 95 % confidence half-width of each
/// coefficient (Student's t over n − p degrees of freedom, p the number of coefficients).
#[derive(Debug, Clone, PartialEq)]
pub struct MultipleFit {
    /// b₀, b₁, …: the intercept first, then one per regressor in the order given.
    pub coefficients: Vec<f64>,
    /// t₀.₉₇₅(n − p) · se(bⱼ), se² the diagonal of σ̂² (XᵀX)⁻¹ with σ̂² = SS_res / (n − p).
    pub ci: Vec<f64>,
    /// R² = 1 − SS_res / SS_tot (NaN if every y is equal).
    pub r2: f64,
    pub n: usize,
}

/// The least-squares fit of `y` on the regressors `x` (one row of regressors per value of
/// `y`); None without a degree of freedom left (n ≤ p), when the rows differ in length, or
/// when the regressors are collinear.
pub fn multiple_fit(x: &[Vec<f64>], y: &[f64]) -> Option<MultipleFit> {
    let n = y.len();
    let k = x.first()?.len();
    let p = k + 1;
    if x.len() != n || n <= p || x.iter().any(|row| row.len() != k) {
        return None;
    }
    let design = nalgebra::DMatrix::from_fn(n, p, |i, j| if j == 0 { 1.0 } else { x[i][j - 1] });
    let y = nalgebra::DVector::from_column_slice(y);
    let normal_inv = (design.transpose() * &design).try_inverse()?;
    let b = &normal_inv * design.transpose() * &y;
    let residual = &y - &design * &b;
    let sigma2 = residual.norm_squared() / (n - p) as f64;
    let t = t975(n - p);
    let mean = y.mean();
    let ss_tot: f64 = y.iter().map(|v| (v - mean).powi(2)).sum();
    Some(MultipleFit {
        coefficients: b.iter().copied().collect(),
        ci: (0..p).map(|j| t * (sigma2 * normal_inv[(j, j)]).sqrt()).collect(),
        r2: if ss_tot > 0.0 {
            1.0 - residual.norm_squared() / ss_tot
        } else {
            f64::NAN
        },
        n,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn confidence_interval_of_a_known_sample() {
        // 1, 2, 3, 4, 5: mean 3, sd √2.5, half-width t(4) sd/√5 = 2.7764451 · 0.7071.
        let (m, sd, ci) = mean_sd_ci(&[1.0, 2.0, 3.0, 4.0, 5.0]);
        assert_eq!(m, 3.0);
        assert!((sd - 2.5f64.sqrt()).abs() < 1e-12);
        assert!((ci - 2.7764451 * (2.5f64 / 5.0).sqrt()).abs() < 1e-7);
        let (m, sd, ci) = mean_sd_ci(&[4.0]);
        assert!(m == 4.0 && sd.is_nan() && ci.is_nan());
    }

    #[test]
    fn t_quantiles_match_the_tables_and_tend_to_the_normal() {
        // Closed forms at 1 and 2 degrees of freedom: tan(π (p − ½)) and
        // (2p − 1)/√(2 p (1 − p)) at p = 0.975.
        let p = 0.975f64;
        assert!((t975(1) - (std::f64::consts::PI * (p - 0.5)).tan()).abs() < 1e-9);
        assert!((t975(2) - (2.0 * p - 1.0) / (2.0 * p * (1.0 - p)).sqrt()).abs() < 1e-9);
        // Published values (to their 3 decimals), also beyond the 30 degrees of freedom where
        // tables usually stop, and the normal's 1.95996 approached as 1/ν.
        for (dof, t) in [(10, 2.228), (30, 2.042), (40, 2.021), (60, 2.000), (120, 1.980)] {
            assert!((t975(dof) - t).abs() < 5e-4, "t({dof}) = {}", t975(dof));
        }
        assert!((t975(10_000) - 1.959_964).abs() < 3e-4);
        assert!(t975(0).is_nan());
    }

    #[test]
    fn range_change_and_median_of_small_samples() {
        assert_eq!(mean_and_range(&[2.0, 4.0, 9.0]), (5.0, 2.0, 9.0));
        assert_eq!(relative_change(Some(3.0), Some(2.0)), Some(0.5));
        assert_eq!(relative_change(None, Some(2.0)), None);
        assert_eq!(median(&mut [3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(&mut [4.0, 1.0, 2.0, 3.0]), 2.5);
        assert!(median(&mut []).is_nan());
    }

    #[test]
    fn least_squares_line_of_known_points() {
        // On the line y = 2 − 3x: exact, R² = 1.
        let on: Vec<(f64, f64)> = (0..5).map(|i| (i as f64, 2.0 - 3.0 * i as f64)).collect();
        let f = linear_fit(&on).unwrap();
        assert!((f.slope + 3.0).abs() < 1e-12 && (f.intercept - 2.0).abs() < 1e-12 && (f.r2 - 1.0).abs() < 1e-12);
        // (0,0), (1,1), (2,1), (3,2): slope 0.6, intercept 0.1, SS_res 0.2 of SS_tot 2.0.
        let f = linear_fit(&[(0.0, 0.0), (1.0, 1.0), (2.0, 1.0), (3.0, 2.0)]).unwrap();
        assert!((f.slope - 0.6).abs() < 1e-12 && (f.intercept - 0.1).abs() < 1e-12);
        assert!((f.r2 - 0.9).abs() < 1e-12 && f.n == 4);
        assert!(linear_fit(&[(1.0, 0.0), (1.0, 2.0)]).is_none());
        assert!(linear_fit(&[(1.0, 0.0)]).is_none());
    }

    #[test]
    fn least_squares_plane_meets_the_line_and_its_standard_errors() {
        // One regressor: the line above, se(slope)² = σ̂² / Sxx = (0.2 / 2) / 5 and
        // se(intercept)² = σ̂² (1/n + x̄² / Sxx) = 0.1 (1/4 + 2.25 / 5), t(2) = 4.3027.
        let x: Vec<Vec<f64>> = (0..4).map(|i| vec![i as f64]).collect();
        let f = multiple_fit(&x, &[0.0, 1.0, 1.0, 2.0]).unwrap();
        assert!((f.coefficients[0] - 0.1).abs() < 1e-12 && (f.coefficients[1] - 0.6).abs() < 1e-12);
        let t2 = t975(2);
        assert!((f.ci[1] - t2 * 0.02f64.sqrt()).abs() < 1e-12);
        assert!((f.ci[0] - t2 * (0.1 * (0.25 + 0.45f64)).sqrt()).abs() < 1e-12);
        // R² = 1 − SS_res / SS_tot = 1 − 0.2 / 2, as the line's own.
        let line = linear_fit(&[(0.0, 0.0), (1.0, 1.0), (2.0, 1.0), (3.0, 2.0)]).unwrap();
        assert!((f.r2 - 0.9).abs() < 1e-12 && (f.r2 - line.r2).abs() < 1e-12);
        // On the plane y = 1 + 2 a − 3 b: exact coefficients, zero intervals.
        let x: Vec<Vec<f64>> = [(0.0, 0.0), (1.0, 0.0), (0.0, 1.0), (1.0, 1.0), (2.0, 1.0)]
            .iter()
            .map(|&(a, b)| vec![a, b])
            .collect();
        let y: Vec<f64> = x.iter().map(|r| 1.0 + 2.0 * r[0] - 3.0 * r[1]).collect();
        let f = multiple_fit(&x, &y).unwrap();
        for (b, want) in f.coefficients.iter().zip([1.0, 2.0, -3.0]) {
            assert!((b - want).abs() < 1e-12, "{b} against {want}");
        }
        // The residuals are rounding (~1e-16), so σ̂ and every interval are of that order
        // times t(2) = 4.303 and se factors of order 1: 1e-12 leaves four decades.
        assert!(f.ci.iter().all(|c| c.abs() < 1e-12), "{:?}", f.ci);
        // Collinear regressors, or no degree of freedom left: no fit.
        let collinear: Vec<Vec<f64>> = (0..5).map(|i| vec![i as f64, 2.0 * i as f64]).collect();
        assert!(multiple_fit(&collinear, &[0.0, 1.0, 0.0, 1.0, 0.0]).is_none());
        assert!(multiple_fit(&x[..3], &y[..3]).is_none());
    }
}
