//! Coloured figures: a field on a grid of cells with its contour lines, and the rubble as
//! filled polygons, both on the viridis colour map with a colour bar beside the plot.

use super::{
    axes, contour_segments, drawing_error, font, frame, palette, range, smoothed, tick_label, Area, DrawResult, Series,
    H, MAX_TICKS, R, W,
};
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

/// Grey of values at or below zero in a colour map.
const ZERO_GREY: RGBColor = RGBColor(0xd9, 0xd9, 0xd9);
/// Outline of a block, and the 1 m grid behind the blocks.
const OUTLINE: RGBColor = RGBColor(0x22, 0x22, 0x22);
const GRID: RGBColor = RGBColor(0xe6, 0xe6, 0xe6);

/// The viridis colour of `v` on the map from `lo` to `hi`.
fn viridis(v: f64, lo: f64, hi: f64) -> RGBColor {
    ViridisRGB.get_color_normalized(v.clamp(lo, hi), lo, hi.max(lo + 1e-12))
}

/// A cell map: `values[iy * nx + ix]` on cells [ix dx, (ix+1) dx) × [y_top − (iy+1) dy,
/// y_top − iy dy), NaN cells left blank, coloured on the viridis map over (0, vmax] with zero
/// and below in grey, and the contour lines of `contours` (value, label) drawn over it in
/// white, labelled at depths that step down from line to line. The lines follow the field
/// smoothed by [`smoothed`], so that they show its trend rather than the scatter of single
/// cells.
#[allow(clippy::too_many_arguments)]
pub fn cell_map(
    title: &str,
    xlabel: &str,
    ylabel: &str,
    nx: usize,
    ny: usize,
    dx: f64,
    dy: f64,
    y_top: f64,
    values: &[f64],
    vmin: f64,
    vmax: f64,
    unit: &str,
    contours: &[(f64, String)],
) -> Result<String, String> {
    // The map spans (0, vmax]; zero and below in grey, apart from it.
    let lo = vmin.max(0.0);
    let colour = |v: f64| if v <= 0.0 { ZERO_GREY } else { viridis(v, lo, vmax) };
    let mut out = String::new();
    {
        let e = |e| drawing_error(title, e);
        let root = SVGBackend::with_string(&mut out, (W, H)).into_drawing_area();
        root.fill(&WHITE).map_err(e)?;
        let (area, bar) = root.split_horizontally(W - R);
        let mut chart = frame(&area, title)
            .build_cartesian_2d(0.0..nx as f64 * dx, y_top - ny as f64 * dy..y_top)
            .map_err(e)?;
        axes(&mut chart, xlabel, ylabel).map_err(e)?;
        let cells = (0..ny).flat_map(|iy| (0..nx).map(move |ix| (ix, iy)));
        chart
            .draw_series(cells.filter_map(|(ix, iy)| {
                let v = values[iy * nx + ix];
                v.is_finite().then(|| {
                    let (x, y) = (ix as f64 * dx, y_top - iy as f64 * dy);
                    Rectangle::new([(x, y), (x + dx, y - dy)], colour(v).filled())
                })
            }))
            .map_err(e)?;
        // Cell units to the map's coordinates: x = (cell x) dx, y = y_top − (cell y) dy.
        let at = |(cx, cy): (f64, f64)| (cx * dx, y_top - cy * dy);
        let trend = smoothed(nx, ny, values);
        let label_font = font(11.0).style(FontStyle::Bold).color(&WHITE);
        for (k, (level, label)) in contours.iter().enumerate() {
            let segments = contour_segments(nx, ny, &trend, *level);
            chart
                .draw_series(
                    segments
                        .iter()
                        .map(|[a, b]| PathElement::new(vec![at(*a), at(*b)], WHITE.stroke_width(1))),
                )
                .map_err(e)?;
            // Each line's label at its own depth (the k-th two and a half cells lower than the
            // (k−1)-th), so that labels of neighbouring lines do not cover each other.
            let row = 1.0 + 2.5 * k as f64;
            if let Some(&p) = segments.iter().flat_map(|s| s.iter()).min_by(|p, q| {
                (p.1 - row)
                    .abs()
                    .total_cmp(&(q.1 - row).abs())
                    .then(p.0.total_cmp(&q.0))
            }) {
                chart
                    .draw_series(std::iter::once(
                        EmptyElement::at(at(p)) + Text::new(label.clone(), (3, 2), label_font.clone()),
                    ))
                    .map_err(e)?;
            }
        }
        let plot_y = chart.plotting_area().get_pixel_range().1;
        colour_bar(&bar, plot_y, (lo, vmax), unit, &colour, vmin <= 0.0).map_err(e)?;
        root.present().map_err(e)?;
    }
    Ok(out)
}

/// Filled convex polygons drawn in the order given (farthest first, for a view in depth),
/// each coloured by its value on the viridis map from `vmin` to `vmax` with a colour bar
/// labelled `unit`, over a grid of 1 unit of both axes (1 m in a view of the rubble), and the
/// lines of `marks` (unlabelled, in their series colours) on top.
#[allow(clippy::too_many_arguments)]
pub fn coloured_polygons(
    title: &str,
    xlabel: &str,
    ylabel: &str,
    polys: &[(Vec<(f64, f64)>, f64)],
    (vmin, vmax): (f64, f64),
    unit: &str,
    marks: &[Series],
) -> Result<String, String> {
    let all = || {
        polys
            .iter()
            .flat_map(|p| p.0.iter())
            .chain(marks.iter().flat_map(|s| s.points.iter()))
    };
    let (x0, x1) = range(all().map(|p| p.0));
    let (y0, y1) = range(all().map(|p| p.1));
    let colour = |v: f64| viridis(v, vmin, vmax);
    let mut out = String::new();
    {
        let e = |e| drawing_error(title, e);
        let root = SVGBackend::with_string(&mut out, (W, H)).into_drawing_area();
        root.fill(&WHITE).map_err(e)?;
        let (area, bar) = root.split_horizontally(W - R);
        let mut chart = frame(&area, title).build_cartesian_2d(x0..x1, y0..y1).map_err(e)?;
        axes(&mut chart, xlabel, ylabel).map_err(e)?;
        let grid_x = (x0.ceil() as i64..=x1.floor() as i64).map(|k| vec![(k as f64, y0), (k as f64, y1)]);
        let grid_y = (y0.ceil() as i64..=y1.floor() as i64).map(|k| vec![(x0, k as f64), (x1, k as f64)]);
        chart
            .draw_series(grid_x.chain(grid_y).map(|l| PathElement::new(l, GRID.stroke_width(1))))
            .map_err(e)?;
        for (p, v) in polys {
            let mut closed = p.clone();
            closed.extend(p.first().copied());
            chart
                .draw_series([
                    Polygon::new(p.clone(), colour(*v).filled()).into_dyn(),
                    PathElement::new(closed, OUTLINE.mix(0.5).stroke_width(1)).into_dyn(),
                ])
                .map_err(e)?;
        }
        for (i, s) in marks.iter().enumerate() {
            let c = palette(s.colour.unwrap_or(i + 1));
            chart
                .draw_series(std::iter::once(PathElement::new(s.points.clone(), c.stroke_width(2))))
                .map_err(e)?;
        }
        let plot_y = chart.plotting_area().get_pixel_range().1;
        colour_bar(&bar, plot_y, (vmin, vmax), unit, &colour, false).map_err(e)?;
        root.present().map_err(e)?;
    }
    Ok(out)
}

/// Bins of the colour bar.
const BAR_BINS: usize = 40;

/// A colour bar in the strip `bar` right of the plot, level with the plot's pixel rows
/// `plot_y`: from `lo` (bottom) to `hi` (top) with round ticks on its right and the unit
/// above it; with `zero_grey`, the grey of values at or below zero beneath it.
fn colour_bar(
    bar: &Area<'_>,
    plot_y: std::ops::Range<i32>,
    (lo, hi): (f64, f64),
    unit: &str,
    colour: &dyn Fn(f64) -> RGBColor,
    zero_grey: bool,
) -> DrawResult {
    let hi = hi.max(lo + 1e-12);
    let mut chart = ChartBuilder::on(bar)
        .margin_top(plot_y.start.max(0) as u32)
        .margin_bottom((H as i32 - plot_y.end).max(0) as u32)
        .margin_left(20)
        .margin_right(R - 20 - 20 - 60)
        .right_y_label_area_size(60)
        .build_cartesian_2d(0.0..1.0, lo..hi)?;
    chart
        .configure_mesh()
        .disable_mesh()
        .disable_x_axis()
        .y_label_formatter(&|v| tick_label(*v))
        .x_labels(MAX_TICKS)
        .y_labels(MAX_TICKS)
        .label_style(font(12.0))
        .draw()?;
    let step = (hi - lo) / BAR_BINS as f64;
    chart.draw_series((0..BAR_BINS).map(|k| {
        let v = lo + step * k as f64;
        Rectangle::new([(0.0, v), (1.0, v + step)], colour(v + step / 2.0).filled())
    }))?;
    let left = Pos::new(HPos::Left, VPos::Center);
    bar.draw(&Text::new(
        unit.to_string(),
        (10, plot_y.start - 14),
        font(12.0).color(&BLACK).pos(left),
    ))?;
    if zero_grey {
        let y = plot_y.end + 10;
        bar.draw(&Rectangle::new([(20, y), (40, y + 12)], ZERO_GREY.filled()))?;
        bar.draw(&Text::new("≤ 0", (47, y + 6), font(12.0).color(&BLACK).pos(left)))?;
    }
    Ok(())
}

/// 2D convex hull (monotone chain), counter-clockwise: the outline of a block seen along an
/// axis.
pub fn hull_2d(mut pts: Vec<(f64, f64)>) -> Vec<(f64, f64)> {
    pts.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
    pts.dedup();
    if pts.len() < 3 {
        return pts;
    }
    let cross = |o: (f64, f64), a: (f64, f64), b: (f64, f64)| (a.0 - o.0) * (b.1 - o.1) - (a.1 - o.1) * (b.0 - o.0);
    let mut lower: Vec<(f64, f64)> = Vec::new();
    for &p in &pts {
        while lower.len() >= 2 && cross(lower[lower.len() - 2], lower[lower.len() - 1], p) <= 0.0 {
            lower.pop();
        }
        lower.push(p);
    }
    let mut upper: Vec<(f64, f64)> = Vec::new();
    for &p in pts.iter().rev() {
        while upper.len() >= 2 && cross(upper[upper.len() - 2], upper[upper.len() - 1], p) <= 0.0 {
            upper.pop();
        }
        upper.push(p);
    }
    lower.pop();
    upper.pop();
    lower.extend(upper);
    lower
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hull_of_a_square_with_an_inner_point() {
        let h = hull_2d(vec![(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0), (0.5, 0.5)]);
        assert_eq!(h.len(), 4);
    }

    /// Every finite cell is one filled rectangle, a blank cell none; a value at or below zero
    /// is grey and noted under the colour bar; a contour level inside the field is drawn and
    /// labelled.
    #[test]
    fn a_cell_map_fills_its_finite_cells_and_labels_its_contours() {
        let (nx, ny) = (4, 3);
        let mut v: Vec<f64> = (0..nx * ny).map(|k| (k % nx) as f64 * 0.25).collect();
        v[5] = f64::NAN;
        let s = cell_map(
            "m",
            "r [m]",
            "y [m]",
            nx,
            ny,
            0.5,
            0.5,
            0.0,
            &v,
            0.0,
            0.75,
            "v [m]",
            &[(0.4, "0.4".into())],
        )
        .unwrap();
        let grey = format!(r##"fill="#{:02X}{:02X}{:02X}""##, ZERO_GREY.0, ZERO_GREY.1, ZERO_GREY.2);
        let texts = super::super::texts(&s);
        // The three zero cells (column 0) and the patch of the note.
        assert_eq!(s.matches(&grey).count(), 3 + 1, "{s}");
        assert!(
            texts.contains(&"0.4") && texts.contains(&"≤ 0") && texts.contains(&"v [m]"),
            "{texts:?}"
        );
        // Eleven finite cells, each a rectangle of the map's colours.
        assert_eq!(s.matches("<rect").count(), 1 + 11 + BAR_BINS + 1, "{s}");
    }
}
