//! The figures of a run and of a sweep, as SVG drawn with the plotters crate: line plots of
//! series with markers and a legend ([`line_plot`], [`line_plot_log_y`]), maps of gridded
//! fields with contour lines ([`cell_map`]) and views of the rubble as coloured polygons
//! ([`coloured_polygons`]), both on the viridis colour map with a colour bar beside the plot.
//! Each figure is a function of its data alone, so a report rewrites its figures byte for byte.

mod contour;
mod map;
mod plot;

pub use contour::{contour_segments, smoothed};
pub use map::{cell_map, coloured_polygons, hull_2d};
pub use plot::{line_plot, line_plot_log_y, Series};

use plotters::coord::ranged1d::{Ranged, ValueFormatter};
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;

type Area<'a> = DrawingArea<SVGBackend<'a>, Shift>;
type Chart<'a, 'b, Y> = ChartContext<'a, SVGBackend<'b>, Cartesian2d<RangedCoordf64, Y>>;
type DrawResult = Result<(), DrawingAreaErrorKind<std::io::Error>>;

/// Size of a figure in pixels; a long legend widens it (`plot::width_for_legend`).
const W: u32 = 720;
const H: u32 = 480;
/// Width of the strip right of the plot that holds the legend or the colour bar.
const R: u32 = 150;
/// The plot's margins inside its part of the figure, and the room for tick labels.
const MARGIN: u32 = 12;
const X_LABEL_AREA: u32 = 45;
const Y_LABEL_AREA: u32 = 65;
const FONT: &str = "sans-serif";
/// Most ticks an axis gets (plotters picks round values up to this many).
const MAX_TICKS: usize = 8;

/// The sans-serif font at `px` pixels. plotters' SVG backend writes a font's size divided by
/// 1.24 (its points-to-pixels factor), so the size asked for is scaled up by as much.
fn font(px: f64) -> FontDesc<'static> {
    (FONT, px * 1.24).into_font()
}

/// Colours of the series in turn (the "tab10" palette a reader of matplotlib figures knows).
const PALETTE: [RGBColor; 8] = [
    RGBColor(0x1f, 0x77, 0xb4),
    RGBColor(0xd6, 0x27, 0x28),
    RGBColor(0x2c, 0xa0, 0x2c),
    RGBColor(0x94, 0x67, 0xbd),
    RGBColor(0xff, 0x7f, 0x0e),
    RGBColor(0x8c, 0x56, 0x4b),
    RGBColor(0xe3, 0x77, 0xc2),
    RGBColor(0x17, 0xbe, 0xcf),
];

fn palette(k: usize) -> RGBColor {
    PALETTE[k % PALETTE.len()]
}

/// A tick label: plain decimals, or mantissa and exponent from 1e5 up (5e7, 1.5e8), which a
/// reader takes in at a glance where 150000000 needs counting.
fn tick_label(v: f64) -> String {
    if v.abs() >= 1e5 {
        return format!("{v:e}");
    }
    let s = fixed(v, 6);
    s.trim_end_matches('0').trim_end_matches('.').into()
}

/// `x` with `decimals` decimals, a minus sign only where it is negative after rounding: a value
/// that rounds to zero prints as "0…", never "-0…" (tick labels and report figures alike).
pub fn fixed(x: f64, decimals: usize) -> String {
    let s = format!("{x:.decimals$}");
    match s.strip_prefix('-') {
        Some(digits) if digits.bytes().all(|b| b == b'0' || b == b'.') => digits.to_string(),
        _ => s,
    }
}

/// The smallest and largest finite value, widened to a unit span around a single value and
/// (0, 1) when there is none, so that every axis has a range to draw.
fn range(vals: impl Iterator<Item = f64>) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in vals.filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    if hi - lo < 1e-12 {
        return (lo - 0.5, hi + 0.5);
    }
    (lo, hi)
}

/// A chart's frame in `area`: the title and room for the ticks and axis labels.
fn frame<'a, 'b>(area: &'a Area<'b>, title: &str) -> ChartBuilder<'a, 'b, SVGBackend<'b>> {
    let mut builder = ChartBuilder::on(area);
    builder
        .caption(title, font(15.0))
        .margin(MARGIN)
        .x_label_area_size(X_LABEL_AREA)
        .y_label_area_size(Y_LABEL_AREA);
    builder
}

/// The axes of a chart: round ticks with short labels, and the axis labels.
fn axes<Y>(chart: &mut Chart<'_, '_, Y>, xlabel: &str, ylabel: &str) -> DrawResult
where
    Y: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc(xlabel)
        .y_desc(ylabel)
        .x_label_formatter(&|v| tick_label(*v))
        .y_label_formatter(&|v| tick_label(*v))
        .x_labels(MAX_TICKS)
        .y_labels(MAX_TICKS)
        .label_style(font(12.0))
        .axis_desc_style(font(12.0))
        .draw()
}

/// What went wrong drawing a figure (plotters' error, with the figure's title).
fn drawing_error(title: &str, e: impl std::fmt::Display) -> String {
    format!("drawing the figure \"{title}\": {e}")
}

/// The texts of an SVG written by plotters (each between its `<text …>` and `</text>` lines).
#[cfg(test)]
fn texts(svg: &str) -> Vec<&str> {
    svg.split("</text>")
        .filter_map(|chunk| chunk.rsplit_once("<text ").map(|(_, t)| t))
        .filter_map(|t| t.split_once('>').map(|(_, body)| body.trim()))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fixed_prints_a_minus_only_for_a_negative_rounded_value() {
        assert_eq!(fixed(-0.004, 2), "0.00");
        assert_eq!(fixed(-0.006, 2), "-0.01");
        assert_eq!(fixed(0.381, 3), "0.381");
        assert_eq!(fixed(-10.81, 2), "-10.81");
    }

    #[test]
    fn tick_labels_are_short() {
        assert_eq!(
            [5e7, 1.5e8, 0.25, 40.0, -0.0].map(tick_label),
            ["5e7", "1.5e8", "0.25", "40", "0"].map(String::from)
        );
        assert_eq!(range([f64::NAN].into_iter()), (0.0, 1.0));
        assert_eq!(range([2.0, 2.0].into_iter()), (1.5, 2.5));
    }
}
