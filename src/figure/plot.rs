//! Line plots: series drawn as lines (solid or dashed) or as markers with tags, a legend in
//! the strip right of the plot, y linear or logarithmic.

use super::{axes, drawing_error, font, frame, palette, range, Area, Chart, DrawResult, H, R, W};
use plotters::coord::ranged1d::{Ranged, ValueFormatter};
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

/// A named polyline; `dashed` for reference lines (for markers: hollow circles).
pub struct Series {
    pub name: String,
    pub points: Vec<(f64, f64)>,
    pub dashed: bool,
    /// Draw the points as markers instead of joining them.
    pub markers: bool,
    /// Palette index of its colour (None: the series' own index), so that related series
    /// (one quantity from two engines) can share a colour.
    pub colour: Option<usize>,
    /// Short texts written beside the markers, one per point in order (empty: none), so that
    /// the points of one series can be told apart.
    pub tags: Vec<String>,
}

/// A line plot of several series. Axis ranges cover all points (y from 0 when `y_from_zero`);
/// a plot with markers pads x too, and y below 0 where a marker would sit on the axis, so
/// that no marker is cut by the frame.
pub fn line_plot(
    title: &str,
    xlabel: &str,
    ylabel: &str,
    series: &[Series],
    y_from_zero: bool,
) -> Result<String, String> {
    plot(
        title,
        xlabel,
        ylabel,
        series,
        if y_from_zero { YAxis::FromZero } else { YAxis::Fit },
    )
}

/// As `line_plot`, with y on a logarithmic scale (for errors that span decades); points with
/// y ≤ 0 are left out.
pub fn line_plot_log_y(title: &str, xlabel: &str, ylabel: &str, series: &[Series]) -> Result<String, String> {
    plot(title, xlabel, ylabel, series, YAxis::Log)
}

#[derive(Clone, Copy, PartialEq)]
enum YAxis {
    Fit,
    FromZero,
    Log,
}

/// How a series is drawn, in the plot and in its legend entry.
#[derive(Clone, Copy)]
enum Glyph {
    /// A line, dashed or solid.
    Line { dashed: bool },
    /// Circle markers, hollow or filled.
    Marker { hollow: bool },
}

const MARKER_RADIUS: i32 = 4;
/// Dash and gap of a dashed line, in pixels.
const DASH: (u32, u32) = (6, 4);
/// Height of one legend entry, and the first entry's distance below the figure's top.
const LEGEND_ROW: i32 = 18;
const LEGEND_TOP: i32 = 50;
/// Width of a character of the legend's 12 px font, as the legend's layout reckons it.
const LEGEND_CHAR: u32 = 7;

/// The figure width that fits the longest legend name in the strip right of the plot; W
/// when every name fits in the standard strip.
fn width_for_legend<'a>(names: impl Iterator<Item = &'a str>) -> u32 {
    let longest = names.map(|n| n.chars().count()).max().unwrap_or(0) as u32;
    W.max(W - R + 35 + LEGEND_CHAR * longest + 10)
}

fn plot(title: &str, xlabel: &str, ylabel: &str, series: &[Series], y_axis: YAxis) -> Result<String, String> {
    let shown = |p: &&(f64, f64)| p.0.is_finite() && p.1.is_finite() && (y_axis != YAxis::Log || p.1 > 0.0);
    // How each series is drawn, decided once: markers, or a single shown point, else a line.
    let glyphs: Vec<Glyph> = series
        .iter()
        .map(|s| {
            if s.markers || s.points.iter().filter(shown).count() == 1 {
                Glyph::Marker { hollow: s.dashed }
            } else {
                Glyph::Line { dashed: s.dashed }
            }
        })
        .collect();
    let (mut x0, mut x1) = range(series.iter().flat_map(|s| s.points.iter().filter(shown).map(|p| p.0)));
    if glyphs.iter().any(|g| matches!(g, Glyph::Marker { .. })) {
        let pad = 0.04 * (x1 - x0);
        (x0, x1) = (x0 - pad, x1 + pad);
    }
    let (y0, y1) = range(series.iter().flat_map(|s| s.points.iter().filter(shown).map(|p| p.1)));
    let (y0, y1) = match y_axis {
        YAxis::Log if y0 > 0.0 => {
            // A tenth of the log span beyond the points at either end.
            let pad = 10f64.powf(0.05 * (y1 / y0).log10().max(0.2));
            (y0 / pad, y1 * pad)
        }
        YAxis::Log => (0.1, 1.0),
        YAxis::FromZero => {
            let (y0, y1) = (y0.min(0.0), y1.max(0.0));
            let pad = 0.05 * (y1 - y0);
            // A line may start on the axis; a marker within the pad of it would be cut by it.
            let marker_on_axis = series.iter().zip(&glyphs).any(|(s, g)| {
                matches!(g, Glyph::Marker { .. }) && s.points.iter().filter(shown).any(|p| p.1 - y0 < pad)
            });
            (y0 - if y0 == 0.0 && !marker_on_axis { 0.0 } else { pad }, y1 + pad)
        }
        YAxis::Fit => {
            let pad = 0.05 * (y1 - y0);
            (y0 - pad, y1 + pad)
        }
    };
    let width = width_for_legend(series.iter().map(|s| s.name.as_str()));
    let mut out = String::new();
    {
        let root = SVGBackend::with_string(&mut out, (width, H)).into_drawing_area();
        let e = |e| drawing_error(title, e);
        root.fill(&WHITE).map_err(e)?;
        let (area, legend) = root.split_horizontally(W - R);
        let mut builder = frame(&area, title);
        let centre = if y_axis == YAxis::Log {
            ((x0 + x1) / 2.0, (y0 * y1).sqrt())
        } else {
            ((x0 + x1) / 2.0, (y0 + y1) / 2.0)
        };
        let labels = (xlabel, ylabel);
        let drawn = if y_axis == YAxis::Log {
            let chart = builder.build_cartesian_2d(x0..x1, (y0..y1).log_scale());
            chart.and_then(|mut c| draw_series(&mut c, series, &glyphs, &shown, labels, centre))
        } else {
            let chart = builder.build_cartesian_2d(x0..x1, y0..y1);
            chart.and_then(|mut c| draw_series(&mut c, series, &glyphs, &shown, labels, centre))
        };
        drawn.map_err(e)?;
        for (i, (s, glyph)) in series.iter().zip(&glyphs).enumerate() {
            legend_entry(&legend, i, palette(s.colour.unwrap_or(i)), *glyph, &s.name).map_err(e)?;
        }
        root.present().map_err(e)?;
    }
    Ok(out)
}

/// The axes and every shown point of the series into `chart`, with "no data" at `centre` if
/// there is none.
fn draw_series<Y>(
    chart: &mut Chart<'_, '_, Y>,
    series: &[Series],
    glyphs: &[Glyph],
    shown: &dyn Fn(&&(f64, f64)) -> bool,
    (xlabel, ylabel): (&str, &str),
    centre: (f64, f64),
) -> DrawResult
where
    Y: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    axes(chart, xlabel, ylabel)?;
    if !series.iter().any(|s| s.points.iter().any(|p| shown(&p))) {
        chart.draw_series(std::iter::once(Text::new(
            "no data",
            centre,
            font(14.0)
                .color(&RGBColor(0x66, 0x66, 0x66))
                .pos(Pos::new(HPos::Center, VPos::Center)),
        )))?;
    }
    for (i, (s, glyph)) in series.iter().zip(glyphs).enumerate() {
        let c = palette(s.colour.unwrap_or(i));
        let points = s.points.iter().filter(shown).copied();
        match *glyph {
            Glyph::Line { dashed: false } => {
                chart.draw_series(LineSeries::new(points, c.stroke_width(2)))?;
            }
            Glyph::Line { dashed: true } => {
                chart.draw_series(DashedLineSeries::new(points, DASH.0, DASH.1, c.stroke_width(2)))?;
            }
            Glyph::Marker { hollow } => {
                let style = if hollow { c.stroke_width(2) } else { c.filled() };
                let tag_font = font(10.0).color(&c);
                chart.draw_series(s.points.iter().enumerate().filter(|(_, p)| shown(p)).map(|(k, p)| {
                    let tag = s.tags.get(k).cloned().unwrap_or_default();
                    EmptyElement::at(*p)
                        + Circle::new((0, 0), MARKER_RADIUS, style)
                        + Text::new(tag, (6, -14), tag_font.clone())
                }))?;
            }
        }
    }
    Ok(())
}

/// The i-th legend entry in the strip right of the plot: a sample of the series' glyph in
/// its colour, and the name.
fn legend_entry(area: &Area<'_>, i: usize, c: RGBColor, glyph: Glyph, name: &str) -> DrawResult {
    let y = LEGEND_TOP + LEGEND_ROW * i as i32;
    match glyph {
        Glyph::Line { dashed: false } => area.draw(&PathElement::new(vec![(10, y), (30, y)], c.stroke_width(2)))?,
        Glyph::Line { dashed: true } => {
            for x in [10, 20] {
                area.draw(&PathElement::new(
                    vec![(x, y), (x + DASH.0 as i32, y)],
                    c.stroke_width(2),
                ))?;
            }
        }
        Glyph::Marker { hollow } => {
            let style = if hollow { c.stroke_width(2) } else { c.filled() };
            area.draw(&Circle::new((20, y), MARKER_RADIUS, style))?;
        }
    }
    area.draw(&Text::new(
        name.to_string(),
        (35, y),
        font(12.0).color(&BLACK).pos(Pos::new(HPos::Left, VPos::Center)),
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn series(name: &str, points: Vec<(f64, f64)>, dashed: bool, markers: bool) -> Series {
        Series {
            name: name.into(),
            points,
            dashed,
            markers,
            colour: None,
            tags: Vec::new(),
        }
    }

    #[test]
    fn a_plot_is_well_formed_svg_with_its_names_escaped() {
        let s = line_plot(
            "F",
            "δ [m]",
            "F [kN]",
            &[series("a<b", vec![(0.0, 1.0), (1.0, 2.0)], false, false)],
            true,
        )
        .unwrap();
        assert!(s.starts_with("<svg") && s.trim_end().ends_with("</svg>"), "{s}");
        let texts = super::super::texts(&s);
        assert!(texts.contains(&"a&lt;b") && texts.contains(&"δ [m]"), "{texts:?}");
        assert!(s.contains(r##"stroke="#1F77B4" stroke-width="2" points=""##), "{s}");
    }

    /// A marker series shows its marker in the legend and widens the figure for a long name;
    /// a line plot with short names keeps the standard size.
    #[test]
    fn a_marker_series_has_a_marker_legend_and_room() {
        let long = "μ = 0.3, formed at μ = 0.1";
        let s = line_plot(
            "τ",
            "h [m]",
            "τ [kPa]",
            &[series(long, vec![(1.0, 1.0), (2.0, 3.0)], true, true)],
            true,
        )
        .unwrap();
        // Two hollow markers in the plot and one in the legend, no line.
        assert_eq!(s.matches(r##"fill="none" stroke="#1F77B4""##).count(), 3, "{s}");
        assert!(
            !s.contains(r##"<polyline fill="none" opacity="1" stroke="#1F77B4""##),
            "{s}"
        );
        let width = W - R + 35 + LEGEND_CHAR * long.chars().count() as u32 + 10;
        assert!(s.contains(&format!(r#"width="{width}""#)) && width > W, "{s}");
        let lines = line_plot(
            "F",
            "δ",
            "F",
            &[series("a", vec![(1.0, 1.0), (2.0, 3.0)], false, false)],
            true,
        )
        .unwrap();
        assert!(
            lines.contains(&format!(r#"width="{W}""#))
                && lines.contains(r##"stroke="#1F77B4" stroke-width="2" points=""##)
        );
    }

    /// A marker at y = 0 of a plot from zero stays above the x axis, whole.
    #[test]
    fn a_marker_at_zero_is_not_cut_by_the_axis() {
        let s = line_plot(
            "α",
            "δ",
            "α",
            &[series("α", vec![(1.0, 0.0), (2.0, 3.0)], false, true)],
            true,
        )
        .unwrap();
        let lowest = s
            .split("<circle cx=\"")
            .skip(1)
            .filter_map(|c| c.split("cy=\"").nth(1)?.split('"').next()?.parse::<i32>().ok())
            .max()
            .unwrap();
        let axis = (super::super::H - super::super::MARGIN - super::super::X_LABEL_AREA) as i32;
        assert!(lowest + MARKER_RADIUS < axis, "marker at {lowest}, axis at {axis}: {s}");
    }

    /// On a log scale the y ticks are powers of ten, a point at y ≤ 0 is left out (with its
    /// tag), and each shown marker carries its tag; a plot with nothing to show says so.
    #[test]
    fn a_log_plot_has_decade_ticks_and_tagged_markers() {
        let mut knob = series("knob", vec![(1.0, 0.5), (2.0, 50.0), (3.0, 0.0)], false, true);
        knob.tags = vec!["low".into(), "high".into(), "zero".into()];
        let s = line_plot_log_y("e", "cost", "error [%]", &[knob]).unwrap();
        let texts = super::super::texts(&s);
        for tick in ["1", "10"] {
            assert!(texts.contains(&tick), "no tick {tick}: {texts:?}");
        }
        assert!(
            texts.contains(&"low") && texts.contains(&"high") && !texts.contains(&"zero"),
            "{texts:?}"
        );
        // Two markers in the plot, one in the legend.
        assert_eq!(s.matches("<circle").count(), 3, "{s}");
        let empty = line_plot(
            "e",
            "x",
            "y",
            &[series("none", vec![(1.0, f64::NAN)], false, false)],
            true,
        )
        .unwrap();
        assert!(super::super::texts(&empty).contains(&"no data"), "{empty}");
    }
}
