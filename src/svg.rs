//! Minimal SVG figures: line plots with axes and legends, cell maps and coloured polygons (a
//! view of the rubble) with a perceptually uniform colour map and a colour bar.
//! Hand-written so the pictures need no plotting stack; every figure is a function of data.

use std::fmt::Write;

const W: f64 = 720.0;
const H: f64 = 480.0;
const L: f64 = 80.0; // left margin
const R: f64 = 150.0; // right margin (legend, colour bar)
const T: f64 = 40.0;
const B: f64 = 60.0;
const COLOURS: [&str; 8] = [
    "#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#e377c2", "#17becf",
];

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

fn nice_ticks(lo: f64, hi: f64) -> Vec<f64> {
    let span = (hi - lo).max(1e-12);
    let raw = span / 5.0;
    let mag = 10f64.powf(raw.log10().floor());
    let step = [1.0, 2.0, 5.0, 10.0]
        .iter()
        .map(|m| m * mag)
        .find(|s| span / s <= 6.0)
        .unwrap_or(10.0 * mag);
    let k0 = (lo / step - 1e-9).ceil() as i64;
    let mut out = Vec::new();
    let mut k = k0;
    while (k as f64) * step <= hi + 1e-9 * span {
        // Round to the step's decimal places so labels print cleanly.
        let units = ((k as f64) * step / mag).round();
        let t = if mag < 1.0 {
            units / (1.0 / mag).round()
        } else {
            units * mag
        };
        out.push(if t == 0.0 { 0.0 } else { t });
        k += 1;
    }
    out
}

fn esc(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;")
}

struct Frame {
    x: (f64, f64),
    y: (f64, f64),
    /// y on a logarithmic scale (the range then positive).
    y_log: bool,
}

impl Frame {
    fn px(&self, x: f64) -> f64 {
        L + (x - self.x.0) / (self.x.1 - self.x.0) * (W - L - R)
    }
    fn py(&self, y: f64) -> f64 {
        let t = if self.y_log {
            (y.log10() - self.y.0.log10()) / (self.y.1.log10() - self.y.0.log10())
        } else {
            (y - self.y.0) / (self.y.1 - self.y.0)
        };
        H - B - t * (H - T - B)
    }
    /// The y ticks: round values, or every power of ten (with 2 and 5 between when the
    /// range spans under two decades) on a log scale.
    fn y_ticks(&self) -> Vec<f64> {
        if !self.y_log {
            return nice_ticks(self.y.0, self.y.1);
        }
        let (k0, k1) = (self.y.0.log10().floor() as i32, self.y.1.log10().ceil() as i32);
        let steps: &[f64] = if k1 - k0 <= 2 { &[1.0, 2.0, 5.0] } else { &[1.0] };
        (k0..=k1)
            .flat_map(|k| steps.iter().map(move |m| m * 10f64.powi(k)))
            .map(|t| fmt(t).parse::<f64>().unwrap_or(t))
            .filter(|t| *t >= self.y.0 * (1.0 - 1e-9) && *t <= self.y.1 * (1.0 + 1e-9))
            .collect()
    }
}

/// The axes, ticks, labels and title of a figure `width` wide (≥ W: a long legend widens the
/// right margin, the plot area stays the same).
fn axes(o: &mut String, f: &Frame, width: f64, title: &str, xlabel: &str, ylabel: &str) {
    let _ = writeln!(
        o,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{width}" height="{H}" font-family="sans-serif" font-size="12"><rect width="100%" height="100%" fill="white"/>"#
    );
    let _ = writeln!(
        o,
        r#"<text x="{}" y="22" text-anchor="middle" font-size="15">{}</text>"#,
        (L + W - R) / 2.0,
        esc(title)
    );
    let _ = writeln!(
        o,
        r#"<rect x="{L}" y="{T}" width="{}" height="{}" fill="none" stroke="black"/>"#,
        W - L - R,
        H - T - B
    );
    for t in nice_ticks(f.x.0, f.x.1) {
        let x = f.px(t);
        let _ = writeln!(
            o,
            r#"<line x1="{x}" y1="{}" x2="{x}" y2="{}" stroke="black"/><text x="{x}" y="{}" text-anchor="middle">{}</text>"#,
            H - B,
            H - B + 5.0,
            H - B + 18.0,
            fmt(t)
        );
    }
    for t in f.y_ticks() {
        let y = f.py(t);
        let _ = writeln!(
            o,
            r#"<line x1="{}" y1="{y}" x2="{L}" y2="{y}" stroke="black"/><text x="{}" y="{}" text-anchor="end">{}</text>"#,
            L - 5.0,
            L - 8.0,
            y + 4.0,
            fmt(t)
        );
    }
    let _ = writeln!(
        o,
        r#"<text x="{}" y="{}" text-anchor="middle">{}</text>"#,
        (L + W - R) / 2.0,
        H - 15.0,
        esc(xlabel)
    );
    let _ = writeln!(
        o,
        r#"<text transform="translate(18,{}) rotate(-90)" text-anchor="middle">{}</text>"#,
        (T + H - B) / 2.0,
        esc(ylabel)
    );
}

/// How a series is drawn, in the plot and in its legend entry.
#[derive(Clone, Copy)]
enum Glyph {
    /// A line, dashed or solid.
    Line { dashed: bool },
    /// Circle markers, hollow or filled.
    Marker { hollow: bool },
}

const DASH: &str = r#" stroke-dasharray="6,4""#;

/// A marker at pixel (x, y) in colour `c`.
fn marker(o: &mut String, x: f64, y: f64, c: &str, hollow: bool) {
    if hollow {
        let _ = writeln!(
            o,
            r#"<circle cx="{x:.2}" cy="{y:.2}" r="3.5" fill="none" stroke="{c}" stroke-width="1.5"/>"#
        );
    } else {
        let _ = writeln!(o, r#"<circle cx="{x:.2}" cy="{y:.2}" r="3.5" fill="{c}"/>"#);
    }
}

/// The i-th legend entry in the right margin: a sample of the series' glyph in colour `c`
/// and the name.
fn legend_entry(o: &mut String, i: usize, c: &str, glyph: Glyph, name: &str) {
    let ly = T + 15.0 + 18.0 * i as f64;
    match glyph {
        Glyph::Line { dashed } => {
            let _ = write!(
                o,
                r#"<line x1="{}" y1="{ly}" x2="{}" y2="{ly}" stroke="{c}" stroke-width="2"{}/>"#,
                W - R + 10.0,
                W - R + 30.0,
                if dashed { DASH } else { "" }
            );
        }
        Glyph::Marker { hollow } => marker(o, W - R + 20.0, ly, c, hollow),
    }
    let _ = writeln!(o, r#"<text x="{}" y="{}">{}</text>"#, W - R + 35.0, ly + 4.0, esc(name));
}

/// The figure width that fits the longest legend name (about 7 px a character at font size
/// 12) in the right margin; W when every name fits in the standard margin.
fn width_for_legend<'a>(names: impl Iterator<Item = &'a str>) -> f64 {
    let longest = names.map(|n| n.chars().count()).max().unwrap_or(0) as f64;
    W.max(W - R + 35.0 + 7.0 * longest + 10.0)
}

/// A tick label: plain decimals, or mantissa and exponent from 1e5 up (5e7, 1.5e8), which a
/// reader takes in at a glance where 150000000 needs counting.
fn fmt(v: f64) -> String {
    if v.abs() >= 1e5 {
        return format!("{v:e}");
    }
    let s = format!("{v:.6}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" {
        "0".into()
    } else {
        s.into()
    }
}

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

/// A line plot of several series. Axis ranges cover all points (y from 0 when `y_from_zero`);
/// a plot with markers pads x too, so that no marker sits on the frame.
pub fn line_plot(title: &str, xlabel: &str, ylabel: &str, series: &[Series], y_from_zero: bool) -> String {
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
pub fn line_plot_log_y(title: &str, xlabel: &str, ylabel: &str, series: &[Series]) -> String {
    plot(title, xlabel, ylabel, series, YAxis::Log)
}

#[derive(Clone, Copy, PartialEq)]
enum YAxis {
    Fit,
    FromZero,
    Log,
}

fn plot(title: &str, xlabel: &str, ylabel: &str, series: &[Series], y_axis: YAxis) -> String {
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
    let y = match y_axis {
        YAxis::Log if y0 > 0.0 => {
            // A tenth of the log span beyond the points at either end.
            let pad = 10f64.powf(0.05 * (y1 / y0).log10().max(0.2));
            (y0 / pad, y1 * pad)
        }
        YAxis::Log => (0.1, 1.0),
        YAxis::FromZero => {
            let (y0, y1) = (y0.min(0.0), y1.max(0.0));
            let pad = 0.05 * (y1 - y0);
            (y0 - if y0 == 0.0 { 0.0 } else { pad }, y1 + pad)
        }
        YAxis::Fit => {
            let pad = 0.05 * (y1 - y0);
            (y0 - pad, y1 + pad)
        }
    };
    let f = Frame {
        x: (x0, x1),
        y,
        y_log: y_axis == YAxis::Log,
    };
    let mut o = String::new();
    let width = width_for_legend(series.iter().map(|s| s.name.as_str()));
    axes(&mut o, &f, width, title, xlabel, ylabel);
    if !series.iter().any(|s| s.points.iter().any(|p| shown(&p))) {
        let _ = writeln!(
            o,
            r##"<text x="{:.2}" y="{:.2}" font-size="14" text-anchor="middle" fill="#666">no data</text>"##,
            f.px((f.x.0 + f.x.1) / 2.0),
            f.py((f.y.0 + f.y.1) / 2.0)
        );
    }
    for (i, s) in series.iter().enumerate() {
        let c = COLOURS[s.colour.unwrap_or(i) % COLOURS.len()];
        match glyphs[i] {
            Glyph::Marker { hollow } => {
                for (k, p) in s.points.iter().enumerate().filter(|(_, p)| shown(p)) {
                    let (x, y) = (f.px(p.0), f.py(p.1));
                    marker(&mut o, x, y, c, hollow);
                    if let Some(tag) = s.tags.get(k) {
                        let _ = writeln!(
                            o,
                            r#"<text x="{:.2}" y="{:.2}" font-size="10" fill="{c}">{}</text>"#,
                            x + 5.0,
                            y - 4.0,
                            esc(tag)
                        );
                    }
                }
            }
            Glyph::Line { dashed } => {
                let pts: Vec<String> = s
                    .points
                    .iter()
                    .filter(shown)
                    .map(|p| format!("{:.2},{:.2}", f.px(p.0), f.py(p.1)))
                    .collect();
                let _ = writeln!(
                    o,
                    r#"<polyline points="{}" fill="none" stroke="{c}" stroke-width="1.5"{}/>"#,
                    pts.join(" "),
                    if dashed { DASH } else { "" }
                );
            }
        }
        legend_entry(&mut o, i, c, glyphs[i], &s.name);
    }
    o.push_str("</svg>\n");
    o
}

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

/// A cell map: `values[iy * nx + ix]` on cells [ix dx, (ix+1) dx) × [y_top − (iy+1) dy,
/// y_top − iy dy), NaN cells left blank, coloured on the viridis map over (0, vmax] with zero
/// and below in grey, and the contour lines of `contours` (value, label) drawn over it in
/// white, labelled at depths that step down from line to line. The lines follow the field smoothed by
/// [`smoothed`], so that they show its trend rather than the scatter of single cells.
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
) -> String {
    let f = Frame {
        x: (0.0, nx as f64 * dx),
        y: (y_top - ny as f64 * dy, y_top),
        y_log: false,
    };
    let mut o = String::new();
    axes(&mut o, &f, W, title, xlabel, ylabel);
    // The map spans (0, vmax]; zero and below in grey, apart from it.
    let lo = vmin.max(0.0);
    let colour = |v: f64| {
        if v <= 0.0 {
            ZERO_GREY.to_string()
        } else {
            viridis((v - lo) / (vmax - lo).max(1e-12))
        }
    };
    for iy in 0..ny {
        for ix in 0..nx {
            let v = values[iy * nx + ix];
            if !v.is_finite() {
                continue;
            }
            let (xa, xb) = (f.px(ix as f64 * dx), f.px((ix + 1) as f64 * dx));
            let (ya, yb) = (f.py(y_top - iy as f64 * dy), f.py(y_top - (iy + 1) as f64 * dy));
            let _ = writeln!(
                o,
                r#"<rect x="{xa:.2}" y="{ya:.2}" width="{:.2}" height="{:.2}" fill="{}"/>"#,
                xb - xa + 0.3,
                yb - ya + 0.3,
                colour(v)
            );
        }
    }
    // Cell units to pixels: x = (cell x) dx, y = y_top − (cell y) dy.
    let to_px = |(cx, cy): (f64, f64)| (f.px(cx * dx), f.py(y_top - cy * dy));
    let trend = smoothed(nx, ny, values);
    for (k, (level, label)) in contours.iter().enumerate() {
        let segments = contour_segments(nx, ny, &trend, *level);
        for [a, b] in &segments {
            let ((xa, ya), (xb, yb)) = (to_px(*a), to_px(*b));
            let _ = writeln!(
                o,
                r#"<line x1="{xa:.2}" y1="{ya:.2}" x2="{xb:.2}" y2="{yb:.2}" stroke="white" stroke-width="1.2"/>"#
            );
        }
        // Each line's label at its own depth (the k-th two and a half cells lower than the
        // (k−1)-th), so that labels of neighbouring lines do not cover each other.
        let row = 1.0 + 2.5 * k as f64;
        if let Some(&(lx, ly)) = segments.iter().flat_map(|s| s.iter()).min_by(|p, q| {
            (p.1 - row)
                .abs()
                .total_cmp(&(q.1 - row).abs())
                .then(p.0.total_cmp(&q.0))
        }) {
            let (x, y) = to_px((lx, ly));
            let _ = writeln!(
                o,
                r#"<text x="{:.2}" y="{:.2}" font-size="11" font-weight="bold" fill="white">{}</text>"#,
                x + 2.0,
                y + 12.0,
                esc(label)
            );
        }
    }
    colour_bar(&mut o, lo, vmax, unit, &colour);
    if vmin <= 0.0 {
        let _ = writeln!(
            o,
            r#"<rect x="{}" y="{}" width="20" height="12" fill="{ZERO_GREY}"/><text x="{}" y="{}">≤ 0</text>"#,
            W - R + 20.0,
            H - B + 14.0,
            W - R + 47.0,
            H - B + 24.0
        );
    }
    o.push_str("</svg>\n");
    o
}

/// Grey of values at or below zero in a colour map.
const ZERO_GREY: &str = "#d9d9d9";

/// A perceptually uniform colour of `t` in [0, 1] (viridis, by linear interpolation between
/// nine of its colours): dark blue through green to yellow.
pub fn viridis(t: f64) -> String {
    const STOPS: [(f64, f64, f64); 9] = [
        (68.0, 1.0, 84.0),
        (71.0, 44.0, 122.0),
        (59.0, 81.0, 139.0),
        (44.0, 113.0, 142.0),
        (33.0, 144.0, 141.0),
        (39.0, 173.0, 129.0),
        (92.0, 200.0, 99.0),
        (170.0, 220.0, 50.0),
        (253.0, 231.0, 37.0),
    ];
    let x = t.clamp(0.0, 1.0) * (STOPS.len() - 1) as f64;
    let k = (x.floor() as usize).min(STOPS.len() - 2);
    let u = x - k as f64;
    let (a, b) = (STOPS[k], STOPS[k + 1]);
    format!(
        "rgb({:.0},{:.0},{:.0})",
        a.0 + u * (b.0 - a.0),
        a.1 + u * (b.1 - a.1),
        a.2 + u * (b.2 - a.2)
    )
}

/// A colour bar inside the right margin, from `vmin` (bottom) to `vmax` (top), with round
/// ticks and the unit above it.
fn colour_bar(o: &mut String, vmin: f64, vmax: f64, unit: &str, colour: &dyn Fn(f64) -> String) {
    let (top, bottom) = (T + 20.0, H - B);
    let bins = 40;
    let h = (bottom - top) / bins as f64;
    for k in 0..bins {
        let v = vmin + (vmax - vmin) * (k as f64 + 0.5) / bins as f64;
        let _ = writeln!(
            o,
            r#"<rect x="{}" y="{:.2}" width="20" height="{:.2}" fill="{}"/>"#,
            W - R + 20.0,
            bottom - (k + 1) as f64 * h,
            h + 0.5,
            colour(v)
        );
    }
    for v in nice_ticks(vmin, vmax) {
        if v < vmin || v > vmax {
            continue;
        }
        let y = bottom - (bottom - top) * (v - vmin) / (vmax - vmin).max(1e-12);
        let _ = writeln!(
            o,
            r#"<line x1="{}" y1="{y:.2}" x2="{}" y2="{y:.2}" stroke="black"/><text x="{}" y="{:.2}">{}</text>"#,
            W - R + 40.0,
            W - R + 44.0,
            W - R + 47.0,
            y + 4.0,
            fmt(v)
        );
    }
    let _ = writeln!(o, r#"<text x="{}" y="{}">{}</text>"#, W - R + 10.0, T + 10.0, esc(unit));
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
) -> String {
    let all = || {
        polys
            .iter()
            .flat_map(|p| p.0.iter())
            .chain(marks.iter().flat_map(|s| s.points.iter()))
    };
    let (x0, x1) = range(all().map(|p| p.0));
    let (y0, y1) = range(all().map(|p| p.1));
    let f = Frame {
        x: (x0, x1),
        y: (y0, y1),
        y_log: false,
    };
    let mut o = String::new();
    axes(&mut o, &f, W, title, xlabel, ylabel);
    let colour = |v: f64| viridis((v - vmin) / (vmax - vmin).max(1e-12));
    for k in (x0.ceil() as i64)..=(x1.floor() as i64) {
        let x = f.px(k as f64);
        let _ = writeln!(
            o,
            r##"<line x1="{x:.1}" y1="{T}" x2="{x:.1}" y2="{}" stroke="#eee"/>"##,
            H - B
        );
    }
    for k in (y0.ceil() as i64)..=(y1.floor() as i64) {
        let y = f.py(k as f64);
        let _ = writeln!(
            o,
            r##"<line x1="{L}" y1="{y:.1}" x2="{}" y2="{y:.1}" stroke="#eee"/>"##,
            W - R
        );
    }
    for (p, v) in polys {
        let pts: Vec<String> = p.iter().map(|q| format!("{:.1},{:.1}", f.px(q.0), f.py(q.1))).collect();
        let _ = writeln!(
            o,
            r##"<polygon points="{}" fill="{}" stroke="#222" stroke-width="0.4"/>"##,
            pts.join(" "),
            colour(*v)
        );
    }
    for (i, s) in marks.iter().enumerate() {
        let c = COLOURS[s.colour.unwrap_or(i + 1) % COLOURS.len()];
        let pts: Vec<String> = s
            .points
            .iter()
            .map(|q| format!("{:.1},{:.1}", f.px(q.0), f.py(q.1)))
            .collect();
        let _ = writeln!(
            o,
            r#"<polyline points="{}" fill="none" stroke="{c}" stroke-width="2"/>"#,
            pts.join(" ")
        );
    }
    colour_bar(&mut o, vmin, vmax, unit, &colour);
    o.push_str("</svg>\n");
    o
}

/// 2D convex hull (monotone chain), counter-clockwise.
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

    #[test]
    fn ticks_are_round_and_cover_the_range() {
        assert_eq!(nice_ticks(0.0, 0.7), vec![0.0, 0.2, 0.4, 0.6]);
        assert_eq!(nice_ticks(0.0, 0.5), vec![0.0, 0.1, 0.2, 0.3, 0.4, 0.5]);
        assert_eq!(
            [5e7, 1.5e8, 0.25, 40.0, -0.0].map(fmt),
            ["5e7", "1.5e8", "0.25", "40", "0"].map(String::from)
        );
        let t = nice_ticks(-2.3, 41.0);
        assert!(t[0] >= -2.3 && *t.last().unwrap() <= 41.0 && t.len() >= 4);
    }

    #[test]
    fn hull_of_a_square_with_an_inner_point() {
        let h = hull_2d(vec![(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0), (0.5, 0.5)]);
        assert_eq!(h.len(), 4);
    }

    #[test]
    fn a_plot_is_well_formed_svg() {
        let s = line_plot(
            "F",
            "δ [m]",
            "F [kN]",
            &[Series {
                name: "a<b".into(),
                points: vec![(0.0, 1.0), (1.0, 2.0)],
                dashed: false,
                markers: false,
                colour: None,
                tags: Vec::new(),
            }],
            true,
        );
        assert!(s.starts_with("<svg") && s.trim_end().ends_with("</svg>") && s.contains("a&lt;b"));
    }

    /// A marker series shows its marker in the legend, keeps its markers off the frame and
    /// widens the figure for a long name; a line plot with short names keeps the standard size.
    #[test]
    fn a_marker_series_has_a_marker_legend_and_room() {
        let series = |name: &str, markers: bool| Series {
            name: name.into(),
            points: vec![(1.0, 1.0), (2.0, 3.0)],
            dashed: true,
            markers,
            colour: None,
            tags: Vec::new(),
        };
        let long = "μ = 0.3, formed at μ = 0.1";
        let s = line_plot("τ", "h [m]", "τ [kPa]", &[series(long, true)], true);
        // Two hollow markers in the plot and one in the legend, no line.
        assert_eq!(s.matches(r##"fill="none" stroke="#1f77b4""##).count(), 3, "{s}");
        assert!(!s.contains("<polyline") && !s.contains(r##"stroke="#1f77b4" stroke-width="2""##));
        let width = W - R + 35.0 + 7.0 * long.chars().count() as f64 + 10.0;
        assert!(s.contains(&format!(r#"width="{width}""#)) && width > W);
        // x padded by 4 % of the span: the first marker 4 % of the plot width inside the frame.
        let x_first = L + 0.04 / 1.08 * (W - L - R);
        assert!(s.contains(&format!(r#"cx="{x_first:.2}""#)), "{s}");
        let lines = line_plot("F", "δ", "F", &[series("a", false)], true);
        assert!(lines.contains(&format!(r#"width="{W}""#)) && lines.contains("<polyline"));
        assert!(
            lines.contains(&format!(r#"points="{L:.2},"#)),
            "a line plot is not padded: {lines}"
        );
    }

    /// On a log scale the y ticks are powers of ten, a point at y ≤ 0 is left out (with its
    /// tag), and each shown marker carries its tag.
    #[test]
    fn a_log_plot_has_decade_ticks_and_tagged_markers() {
        let s = line_plot_log_y(
            "e",
            "cost",
            "error [%]",
            &[Series {
                name: "knob".into(),
                points: vec![(1.0, 0.5), (2.0, 50.0), (3.0, 0.0)],
                dashed: false,
                markers: true,
                colour: None,
                tags: vec!["low".into(), "high".into(), "zero".into()],
            }],
        );
        for tick in [">1<", ">10<"] {
            assert!(s.contains(tick), "no tick {tick}: {s}");
        }
        assert!(
            s.contains(">low<") && s.contains(">high<") && !s.contains(">zero<"),
            "{s}"
        );
        // Two markers in the plot, one in the legend.
        assert_eq!(s.matches("<circle").count(), 3, "{s}");
        // Equal ratios are equal distances: 0.5 → 50 spans two decades, centred in the frame.
        let f = Frame {
            x: (0.0, 1.0),
            y: (0.5 / 10f64.powf(0.1), 50.0 * 10f64.powf(0.1)),
            y_log: true,
        };
        assert!((f.py(5.0) - (f.py(0.5) + f.py(50.0)) / 2.0).abs() < 1e-9);
    }
}
