//! Contour lines of a field sampled on a grid of cells, and the smoothing that makes them
//! follow its trend rather than the scatter of single cells.

/// The contour lines where the field `values[iy * nx + ix]`, sampled at cell centres
/// (ix + ½, iy + ½) in cell units, crosses `level`: marching squares over every 2 × 2 block
/// of centres with all four values finite, the crossing on each edge placed by linear
/// interpolation, a saddle resolved by the block's mean. Returns line segments in cell units.
pub fn contour_segments(nx: usize, ny: usize, values: &[f64], level: f64) -> Vec<[(f64, f64); 2]> {
    let mut out = Vec::new();
    for iy in 0..ny.saturating_sub(1) {
        for ix in 0..nx.saturating_sub(1) {
            // Corners counter-clockwise: (ix, iy), (ix+1, iy), (ix+1, iy+1), (ix, iy+1).
            let at = [(ix, iy), (ix + 1, iy), (ix + 1, iy + 1), (ix, iy + 1)];
            let v = at.map(|(x, y)| values[y * nx + x] - level);
            if v.iter().any(|d| !d.is_finite()) {
                continue;
            }
            let pt = |k: usize| (at[k].0 as f64 + 0.5, at[k].1 as f64 + 0.5);
            // The crossing on edge k (corner k to corner k + 1), if its ends lie on both sides.
            let cross = |k: usize| -> Option<(f64, f64)> {
                let (a, b) = (v[k], v[(k + 1) % 4]);
                if (a >= 0.0) == (b >= 0.0) {
                    return None;
                }
                let t = a / (a - b);
                let (pa, pb) = (pt(k), pt((k + 1) % 4));
                Some((pa.0 + t * (pb.0 - pa.0), pa.1 + t * (pb.1 - pa.1)))
            };
            let c: Vec<(usize, (f64, f64))> = (0..4).filter_map(|k| cross(k).map(|p| (k, p))).collect();
            match c.len() {
                2 => out.push([c[0].1, c[1].1]),
                4 => {
                    // A saddle: corners 0 and 2 on one side, 1 and 3 on the other. Where the
                    // mean lies on corner 0's side, the two lines cut off corners 1 and 3.
                    let mean = v.iter().sum::<f64>() / 4.0;
                    if (mean >= 0.0) == (v[0] >= 0.0) {
                        out.push([c[0].1, c[1].1]);
                        out.push([c[2].1, c[3].1]);
                    } else {
                        out.push([c[3].1, c[0].1]);
                        out.push([c[1].1, c[2].1]);
                    }
                }
                _ => {}
            }
        }
    }
    out
}

/// The mean of each finite cell and its finite neighbours (the 3 × 3 block around it);
/// blank (NaN) cells stay blank.
pub fn smoothed(nx: usize, ny: usize, values: &[f64]) -> Vec<f64> {
    let mut out = vec![f64::NAN; values.len()];
    for iy in 0..ny {
        for ix in 0..nx {
            if !values[iy * nx + ix].is_finite() {
                continue;
            }
            let (mut sum, mut n) = (0.0, 0);
            for y in iy.saturating_sub(1)..(iy + 2).min(ny) {
                for x in ix.saturating_sub(1)..(ix + 2).min(nx) {
                    let v = values[y * nx + x];
                    if v.is_finite() {
                        sum += v;
                        n += 1;
                    }
                }
            }
            out[iy * nx + ix] = sum / n as f64;
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_contour_of_a_linear_field_is_the_straight_line_of_its_level() {
        // v = x + 2y on a 6 × 5 grid of centres: the level 5 runs where x + 2y = 5 (cell
        // units, centres at index + ½), so every segment end satisfies it to rounding.
        let (nx, ny) = (6, 5);
        let v: Vec<f64> = (0..ny)
            .flat_map(|iy| (0..nx).map(move |ix| (ix as f64 + 0.5) + 2.0 * (iy as f64 + 0.5)))
            .collect();
        let segs = contour_segments(nx, ny, &v, 5.0);
        assert!(!segs.is_empty());
        for p in segs.iter().flatten() {
            assert!((p.0 + 2.0 * p.1 - 5.0).abs() < 1e-12, "{p:?}");
        }
        // The segments join into one line from x + 2y = 5 at the grid's left to its bottom:
        // its length is that of the chord between (0.5, 2.25) and (4, 0.5).
        let length: f64 = segs
            .iter()
            .map(|[a, b]| ((a.0 - b.0).powi(2) + (a.1 - b.1).powi(2)).sqrt())
            .sum();
        assert!(
            (length - (3.5f64.powi(2) + 1.75f64.powi(2)).sqrt()).abs() < 1e-12,
            "{length}"
        );
        // A blank cell stops the line there; a level outside the field draws nothing.
        let mut holed = v.clone();
        holed[nx + 1] = f64::NAN;
        assert!(contour_segments(nx, ny, &holed, 5.0).len() < segs.len());
        assert!(contour_segments(nx, ny, &v, 100.0).is_empty());
        // Smoothing keeps a linear field inside the grid and blanks what was blank.
        let s = smoothed(nx, ny, &holed);
        assert!(s[nx + 1].is_nan());
        assert!((s[2 * nx + 3] - v[2 * nx + 3]).abs() < 1e-12);
    }
}
