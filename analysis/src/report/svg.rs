//! Line and scatter plots as standalone SVG 1.1 text, and grids of such panels.
//!
//! ```
//! use flutter_analysis::report::svg::{Marker, Plot, Series};
//! let pts = vec![(1.0, 0.02), (2.0, 0.01), (3.0, -0.004)];
//! let svg = Plot::new("Mode 2 damping")
//!     .x_label("Dynamic pressure Q (kPa)")
//!     .y_label("Damping ratio ζ (-)")
//!     .series(Series::line("mode 2", pts).markers(Marker::Circle))
//!     .hline(0.0, "ζ = 0")
//!     .note("Damping ratio ζ: positive = stable.")
//!     .to_svg(640, 420);
//! assert!(svg.starts_with("<?xml"));
//! ```
//!
//! Robustness: non-finite points are skipped and break the line, empty series draw
//! nothing, a single point or a zero-range axis gets a padded range, and nothing panics.

use super::xml::{canvas, escape, px, svg_open, text_width};
use super::ReportError;
use std::fmt::Write as _;

/// Default series colours (the "tab10" cycle familiar from matplotlib).
pub const PALETTE: [&str; 10] = [
    "#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f",
    "#bcbd22", "#17becf",
];

const TICK_FONT: f64 = 11.0;
const LABEL_FONT: f64 = 12.0;
const TITLE_FONT: f64 = 13.0;
const LEGEND_FONT: f64 = 11.0;
const NOTE_FONT: f64 = 11.0;
const NOTE_LINE: f64 = 15.0;
const TICK_LEN: f64 = 4.0;
/// Paint of a white outline drawn under reference-line labels so they stay legible
/// over data (SVG 1.1 has no paint-order, so the text is drawn twice).
const HALO: &str =
    "fill=\"#ffffff\" stroke=\"#ffffff\" stroke-width=\"3\" stroke-linejoin=\"round\"";

/// Marker drawn at each data point.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Marker {
    /// No marker.
    #[default]
    None,
    /// Filled circle.
    Circle,
    /// Filled square.
    Square,
    /// Filled upward triangle.
    Triangle,
    /// Filled diamond.
    Diamond,
    /// Diagonal cross (x).
    Cross,
    /// Open circle (white fill).
    OpenCircle,
}

/// Stroke pattern of the line joining the points.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum LineStyle {
    /// Continuous line.
    #[default]
    Solid,
    /// Dashed line.
    Dashed,
    /// Dotted line.
    Dotted,
    /// Dash-dot line.
    DashDot,
    /// No line (markers only).
    None,
}

impl LineStyle {
    fn dasharray(self) -> Option<&'static str> {
        match self {
            LineStyle::Dashed => Some("6 3"),
            LineStyle::Dotted => Some("1.5 2.5"),
            LineStyle::DashDot => Some("7 3 1.5 3"),
            LineStyle::Solid | LineStyle::None => None,
        }
    }
}

/// One data series: points in data units, a name for the legend, and its style.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    name: String,
    points: Vec<(f64, f64)>,
    line: LineStyle,
    marker: Marker,
    color: Option<String>,
    width: f64,
}

impl Series {
    /// A solid line through `points` (x, y) in data units. An empty `name` keeps the
    /// series out of the legend.
    pub fn line(name: impl Into<String>, points: impl IntoIterator<Item = (f64, f64)>) -> Self {
        Series {
            name: name.into(),
            points: points.into_iter().collect(),
            line: LineStyle::Solid,
            marker: Marker::None,
            color: None,
            width: 1.5,
        }
    }

    /// Markers only (circles), no connecting line: for measured or wind-tunnel points.
    pub fn scatter(name: impl Into<String>, points: impl IntoIterator<Item = (f64, f64)>) -> Self {
        Series::line(name, points)
            .style(LineStyle::None)
            .markers(Marker::Circle)
    }

    /// Dashed line.
    pub fn dashed(self) -> Self {
        self.style(LineStyle::Dashed)
    }

    /// Dotted line.
    pub fn dotted(self) -> Self {
        self.style(LineStyle::Dotted)
    }

    /// Set the line style.
    pub fn style(mut self, line: LineStyle) -> Self {
        self.line = line;
        self
    }

    /// Draw a marker at each point.
    pub fn markers(mut self, marker: Marker) -> Self {
        self.marker = marker;
        self
    }

    /// Colour as any SVG colour string (e.g. "#d62728" or "black"); default: the
    /// palette cycle by series index.
    pub fn color(mut self, color: impl Into<String>) -> Self {
        self.color = Some(color.into());
        self
    }

    /// Line width in pixels (default 1.5). Non-finite or non-positive values are ignored.
    pub fn width(mut self, width_px: f64) -> Self {
        if width_px.is_finite() && width_px > 0.0 {
            self.width = width_px.min(20.0);
        }
        self
    }

    /// Series name shown in the legend.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The points (x, y) in data units.
    pub fn points(&self) -> &[(f64, f64)] {
        &self.points
    }
}

/// Where the legend goes inside the axes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum LegendPos {
    /// The candidate position that covers the fewest data (like matplotlib's "best").
    #[default]
    Best,
    /// Upper right corner.
    UpperRight,
    /// Upper left corner.
    UpperLeft,
    /// Lower right corner.
    LowerRight,
    /// Lower left corner.
    LowerLeft,
    /// No legend.
    Hidden,
}

#[derive(Debug, Clone, PartialEq)]
struct RefLine {
    value: f64,
    label: String,
}

/// A 2-D line/scatter plot built fluently and rendered by [`Plot::to_svg`].
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Plot {
    title: String,
    x_label: String,
    y_label: String,
    series: Vec<Series>,
    x_range: Option<(f64, f64)>,
    y_range: Option<(f64, f64)>,
    hlines: Vec<RefLine>,
    vlines: Vec<RefLine>,
    notes: Vec<String>,
    legend: LegendPos,
}

impl Plot {
    /// New empty plot with a title (may be empty).
    pub fn new(title: impl Into<String>) -> Self {
        Plot {
            title: title.into(),
            ..Plot::default()
        }
    }

    /// Label of the horizontal axis, with its unit, e.g. "Dynamic pressure Q (kPa)".
    pub fn x_label(mut self, label: impl Into<String>) -> Self {
        self.x_label = label.into();
        self
    }

    /// Label of the vertical axis, with its unit.
    pub fn y_label(mut self, label: impl Into<String>) -> Self {
        self.y_label = label.into();
        self
    }

    /// Add a series.
    pub fn series(mut self, s: Series) -> Self {
        self.series.push(s);
        self
    }

    /// Fix the x range (data units). `lo > hi` gives a reversed axis. Non-finite or
    /// equal bounds are ignored and the range is chosen automatically.
    pub fn x_range(mut self, lo: f64, hi: f64) -> Self {
        self.x_range = valid_range(lo, hi);
        self
    }

    /// Fix the y range (data units); see [`Plot::x_range`].
    pub fn y_range(mut self, lo: f64, hi: f64) -> Self {
        self.y_range = valid_range(lo, hi);
        self
    }

    /// Horizontal reference line at `y` (e.g. zero damping) with a short label.
    pub fn hline(mut self, y: f64, label: impl Into<String>) -> Self {
        self.hlines.push(RefLine {
            value: y,
            label: label.into(),
        });
        self
    }

    /// Vertical reference line at `x` (e.g. the flutter dynamic pressure) with a label.
    pub fn vline(mut self, x: f64, label: impl Into<String>) -> Self {
        self.vlines.push(RefLine {
            value: x,
            label: label.into(),
        });
        self
    }

    /// A caption line under the plot, e.g. the damping sign convention. May be repeated.
    pub fn note(mut self, text: impl Into<String>) -> Self {
        self.notes.push(text.into());
        self
    }

    /// Legend placement (default [`LegendPos::Best`]).
    pub fn legend(mut self, pos: LegendPos) -> Self {
        self.legend = pos;
        self
    }

    /// The series added so far.
    pub fn series_list(&self) -> &[Series] {
        &self.series
    }

    /// Render as a standalone SVG document of `width` x `height` pixels (each clamped to
    /// 50..=20000).
    pub fn to_svg(&self, width: u32, height: u32) -> String {
        let (w, h) = canvas(width, height);
        let mut out = String::with_capacity(8192);
        svg_open(&mut out, w, h);
        self.render(&mut out, Rect::new(0.0, 0.0, w, h), "p0");
        out.push_str("</svg>\n");
        out
    }

    /// Draw the plot into the panel `frame` of an SVG being assembled; `uid` makes
    /// element ids unique within the document.
    fn render(&self, out: &mut String, frame: Rect, uid: &str) {
        let title_h = if self.title.is_empty() { 10.0 } else { 28.0 };
        let mut bottom = 6.0 + TICK_LEN + TICK_FONT + 6.0;
        if !self.x_label.is_empty() {
            bottom += LABEL_FONT + 8.0;
        }
        if !self.notes.is_empty() {
            bottom += 4.0 + NOTE_LINE * self.notes.len() as f64;
        }
        let ph = (frame.h - title_h - bottom).max(10.0);

        // Vertical axis first: its tick labels set the left margin.
        let (ydmin, ydmax) = self.data_bounds(false);
        let ytarget = ((ph / 45.0).floor() as usize).clamp(2, 10);
        let yaxis = Axis::build(self.y_range, ydmin, ydmax, ytarget);
        let ylabels: Vec<String> = yaxis.ticks.iter().map(|&t| yaxis.label(t)).collect();
        let ylab_w = ylabels
            .iter()
            .map(|s| text_width(s, TICK_FONT))
            .fold(0.0, f64::max);
        let mut left = 8.0 + ylab_w + TICK_LEN + 4.0;
        if !self.y_label.is_empty() {
            left += LABEL_FONT + 8.0;
        }
        let (xdmin, xdmax) = self.data_bounds(true);
        let pw0 = (frame.w - left - 16.0).max(10.0);
        let xtarget = ((pw0 / 85.0).floor() as usize).clamp(2, 10);
        let xaxis = Axis::build(self.x_range, xdmin, xdmax, xtarget);
        let xlabels: Vec<String> = xaxis.ticks.iter().map(|&t| xaxis.label(t)).collect();
        let last_half = xlabels
            .last()
            .map(|s| text_width(s, TICK_FONT) / 2.0 + 4.0)
            .unwrap_or(0.0);
        let right = last_half.max(16.0);
        let pw = (frame.w - left - right).max(10.0);
        let area = Rect::new(frame.x + left, frame.y + title_h, pw, ph);
        let map = Mapper {
            area,
            x: (xaxis.lo, xaxis.hi),
            y: (yaxis.lo, yaxis.hi),
        };

        let _ = writeln!(out, "<g id=\"{uid}\">");
        // Axes background and grid.
        let _ = writeln!(
            out,
            "<rect x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\" fill=\"#ffffff\"/>",
            px(area.x),
            px(area.y),
            px(area.w),
            px(area.h)
        );
        let _ = writeln!(out, "<g stroke=\"#dcdcdc\" stroke-width=\"0.6\">");
        for &t in &xaxis.ticks {
            let x = map.sx(t);
            let _ = writeln!(
                out,
                "<line x1=\"{x}\" y1=\"{}\" x2=\"{x}\" y2=\"{}\"/>",
                px(area.y),
                px(area.y + area.h),
                x = px(x)
            );
        }
        for &t in &yaxis.ticks {
            let y = map.sy(t);
            let _ = writeln!(
                out,
                "<line x1=\"{}\" y1=\"{y}\" x2=\"{}\" y2=\"{y}\"/>",
                px(area.x),
                px(area.x + area.w),
                y = px(y)
            );
        }
        out.push_str("</g>\n");

        // Data, clipped to the axes.
        let _ = writeln!(
            out,
            "<defs><clipPath id=\"{uid}-clip\"><rect x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\"/></clipPath></defs>",
            px(area.x),
            px(area.y),
            px(area.w),
            px(area.h)
        );
        let _ = writeln!(out, "<g clip-path=\"url(#{uid}-clip)\">");
        self.draw_ref_lines(out, &map);
        for (i, s) in self.series.iter().enumerate() {
            draw_series(out, s, &self.color_of(i), &map);
        }
        out.push_str("</g>\n");
        self.draw_ref_labels(out, &map);

        // Frame, ticks and tick labels.
        let _ = writeln!(
            out,
            "<rect x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\" fill=\"none\" stroke=\"#000000\" stroke-width=\"0.8\"/>",
            px(area.x),
            px(area.y),
            px(area.w),
            px(area.h)
        );
        let _ = writeln!(out, "<g stroke=\"#000000\" stroke-width=\"0.8\">");
        let yb = area.y + area.h;
        for &t in &xaxis.ticks {
            let x = px(map.sx(t));
            let _ = writeln!(
                out,
                "<line x1=\"{x}\" y1=\"{}\" x2=\"{x}\" y2=\"{}\"/>",
                px(yb),
                px(yb + TICK_LEN)
            );
        }
        for &t in &yaxis.ticks {
            let y = px(map.sy(t));
            let _ = writeln!(
                out,
                "<line x1=\"{}\" y1=\"{y}\" x2=\"{}\" y2=\"{y}\"/>",
                px(area.x - TICK_LEN),
                px(area.x)
            );
        }
        out.push_str("</g>\n");
        let _ = writeln!(out, "<g font-size=\"{}\" fill=\"#000000\">", px(TICK_FONT));
        for (&t, lab) in xaxis.ticks.iter().zip(&xlabels) {
            let _ = writeln!(
                out,
                "<text x=\"{}\" y=\"{}\" text-anchor=\"middle\">{}</text>",
                px(map.sx(t)),
                px(yb + TICK_LEN + 2.0 + TICK_FONT),
                escape(lab)
            );
        }
        for (&t, lab) in yaxis.ticks.iter().zip(&ylabels) {
            let _ = writeln!(
                out,
                "<text x=\"{}\" y=\"{}\" text-anchor=\"end\">{}</text>",
                px(area.x - TICK_LEN - 3.0),
                px(map.sy(t) + TICK_FONT * 0.35),
                escape(lab)
            );
        }
        out.push_str("</g>\n");

        // Axis labels and title.
        let mut y_cursor = yb + TICK_LEN + 2.0 + TICK_FONT;
        if !self.x_label.is_empty() {
            y_cursor += LABEL_FONT + 7.0;
            let _ = writeln!(
                out,
                "<text x=\"{}\" y=\"{}\" font-size=\"{}\" text-anchor=\"middle\">{}</text>",
                px(area.x + area.w / 2.0),
                px(y_cursor),
                px(LABEL_FONT),
                escape(&self.x_label)
            );
        }
        if !self.y_label.is_empty() {
            let lx = frame.x + 8.0 + LABEL_FONT * 0.8;
            let ly = area.y + area.h / 2.0;
            let _ = writeln!(
                out,
                "<text x=\"{x}\" y=\"{y}\" font-size=\"{}\" text-anchor=\"middle\" transform=\"rotate(-90 {x} {y})\">{}</text>",
                px(LABEL_FONT),
                escape(&self.y_label),
                x = px(lx),
                y = px(ly)
            );
        }
        if !self.title.is_empty() {
            let _ = writeln!(
                out,
                "<text x=\"{}\" y=\"{}\" font-size=\"{}\" text-anchor=\"middle\">{}</text>",
                px(area.x + area.w / 2.0),
                px(frame.y + 19.0),
                px(TITLE_FONT),
                escape(&self.title)
            );
        }
        if !self.notes.is_empty() {
            y_cursor += 4.0;
            let _ = writeln!(out, "<g font-size=\"{}\" fill=\"#333333\">", px(NOTE_FONT));
            for n in &self.notes {
                y_cursor += NOTE_LINE;
                let _ = writeln!(
                    out,
                    "<text x=\"{}\" y=\"{}\">{}</text>",
                    px(frame.x + 8.0),
                    px(y_cursor - 3.0),
                    escape(n)
                );
            }
            out.push_str("</g>\n");
        }
        self.draw_legend(out, &map);
        out.push_str("</g>\n");
    }

    fn color_of(&self, i: usize) -> String {
        self.series[i]
            .color
            .clone()
            .unwrap_or_else(|| PALETTE[i % PALETTE.len()].to_string())
    }

    /// Finite data bounds along x (`true`) or y, including reference lines.
    fn data_bounds(&self, along_x: bool) -> (f64, f64) {
        let mut lo = f64::INFINITY;
        let mut hi = f64::NEG_INFINITY;
        let mut take = |v: f64| {
            if v.is_finite() {
                lo = lo.min(v);
                hi = hi.max(v);
            }
        };
        for s in &self.series {
            for &(x, y) in &s.points {
                if x.is_finite() && y.is_finite() {
                    take(if along_x { x } else { y });
                }
            }
        }
        let refs = if along_x { &self.vlines } else { &self.hlines };
        for r in refs {
            take(r.value);
        }
        (lo, hi)
    }

    fn draw_ref_lines(&self, out: &mut String, map: &Mapper) {
        for r in self.hlines.iter().filter(|r| r.value.is_finite()) {
            let y = px(map.sy(r.value));
            let _ = writeln!(
                out,
                "<line x1=\"{}\" y1=\"{y}\" x2=\"{}\" y2=\"{y}\" stroke=\"#333333\" stroke-width=\"1\"/>",
                px(map.area.x),
                px(map.area.x + map.area.w)
            );
        }
        for r in self.vlines.iter().filter(|r| r.value.is_finite()) {
            let x = px(map.sx(r.value));
            let _ = writeln!(
                out,
                "<line x1=\"{x}\" y1=\"{}\" x2=\"{x}\" y2=\"{}\" stroke=\"#333333\" stroke-width=\"1\" stroke-dasharray=\"4 3\"/>",
                px(map.area.y),
                px(map.area.y + map.area.h)
            );
        }
    }

    fn draw_ref_labels(&self, out: &mut String, map: &Mapper) {
        let a = map.area;
        for r in &self.hlines {
            let y = map.sy(r.value);
            if r.label.is_empty() || !y.is_finite() || y < a.y || y > a.y + a.h {
                continue;
            }
            // Above the line unless that would leave the axes.
            let ty = if y - 4.0 - 10.0 < a.y {
                y + 12.0
            } else {
                y - 4.0
            };
            for paint in [HALO, "fill=\"#333333\""] {
                let _ = writeln!(
                    out,
                    "<text x=\"{}\" y=\"{}\" font-size=\"10\" {paint} text-anchor=\"end\">{}</text>",
                    px(a.x + a.w - 4.0),
                    px(ty),
                    escape(&r.label)
                );
            }
        }
        for r in &self.vlines {
            let x = map.sx(r.value);
            if r.label.is_empty() || !x.is_finite() || x < a.x || x > a.x + a.w {
                continue;
            }
            let (tx, ty) = (x - 4.0, a.y + 4.0);
            for paint in [HALO, "fill=\"#333333\""] {
                let _ = writeln!(
                    out,
                    "<text x=\"{x}\" y=\"{y}\" font-size=\"10\" {paint} text-anchor=\"end\" transform=\"rotate(-90 {x} {y})\">{}</text>",
                    escape(&r.label),
                    x = px(tx),
                    y = px(ty)
                );
            }
        }
    }

    fn draw_legend(&self, out: &mut String, map: &Mapper) {
        if self.legend == LegendPos::Hidden {
            return;
        }
        let entries: Vec<usize> = (0..self.series.len())
            .filter(|&i| !self.series[i].name.is_empty())
            .collect();
        if entries.is_empty() {
            return;
        }
        let row = LEGEND_FONT + 5.0;
        let text_w = entries
            .iter()
            .map(|&i| text_width(&self.series[i].name, LEGEND_FONT))
            .fold(0.0, f64::max);
        let bw = 8.0 + 26.0 + 6.0 + text_w + 8.0;
        let bh = 6.0 + row * entries.len() as f64 + 2.0;
        let a = map.area;
        let inset = 8.0;
        let corner = |pos: LegendPos| -> (f64, f64) {
            match pos {
                LegendPos::UpperLeft => (a.x + inset, a.y + inset),
                LegendPos::LowerRight => (a.x + a.w - inset - bw, a.y + a.h - inset - bh),
                LegendPos::LowerLeft => (a.x + inset, a.y + a.h - inset - bh),
                _ => (a.x + a.w - inset - bw, a.y + inset),
            }
        };
        let (bx, by) = match self.legend {
            LegendPos::Best => {
                let mut cands: Vec<(f64, f64)> = [
                    LegendPos::UpperRight,
                    LegendPos::UpperLeft,
                    LegendPos::LowerRight,
                    LegendPos::LowerLeft,
                ]
                .iter()
                .map(|&p| corner(p))
                .collect();
                // Middle of the top and bottom edges as further candidates.
                cands.push((a.x + (a.w - bw) / 2.0, a.y + inset));
                cands.push((a.x + (a.w - bw) / 2.0, a.y + a.h - inset - bh));
                let mut best = cands[0];
                let mut best_score = usize::MAX;
                for c in cands {
                    let score = self.legend_overlap(map, Rect::new(c.0, c.1, bw, bh));
                    if score < best_score {
                        best_score = score;
                        best = c;
                    }
                }
                best
            }
            p => corner(p),
        };
        let _ = writeln!(
            out,
            "<g font-size=\"{}\"><rect x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\" rx=\"2\" fill=\"#ffffff\" fill-opacity=\"0.9\" stroke=\"#bbbbbb\" stroke-width=\"0.8\"/>",
            px(LEGEND_FONT),
            px(bx),
            px(by),
            px(bw),
            px(bh)
        );
        for (k, &i) in entries.iter().enumerate() {
            let s = &self.series[i];
            let color = escape(&self.color_of(i));
            let cy = by + 4.0 + row * (k as f64 + 0.5);
            if s.line != LineStyle::None {
                let dash = s
                    .line
                    .dasharray()
                    .map(|d| format!(" stroke-dasharray=\"{d}\""))
                    .unwrap_or_default();
                let _ = writeln!(
                    out,
                    "<line x1=\"{}\" y1=\"{y}\" x2=\"{}\" y2=\"{y}\" stroke=\"{color}\" stroke-width=\"{}\"{dash}/>",
                    px(bx + 8.0),
                    px(bx + 34.0),
                    px(s.width),
                    y = px(cy)
                );
            }
            draw_marker(out, s.marker, bx + 21.0, cy, &color);
            let _ = writeln!(
                out,
                "<text x=\"{}\" y=\"{}\">{}</text>",
                px(bx + 40.0),
                px(cy + LEGEND_FONT * 0.35),
                escape(&s.name)
            );
        }
        out.push_str("</g>\n");
    }

    /// How much data a legend box at `r` would cover: points inside it plus samples
    /// along line segments inside it.
    fn legend_overlap(&self, map: &Mapper, r: Rect) -> usize {
        let r = Rect::new(r.x - 3.0, r.y - 3.0, r.w + 6.0, r.h + 6.0);
        let mut score = 0usize;
        for s in &self.series {
            let mut prev: Option<(f64, f64)> = None;
            for &(x, y) in &s.points {
                if !(x.is_finite() && y.is_finite()) {
                    prev = None;
                    continue;
                }
                let p = (map.sx(x), map.sy(y));
                if r.contains(p) {
                    score += 4;
                }
                if let (Some(q), true) = (prev, s.line != LineStyle::None) {
                    let len = ((p.0 - q.0).powi(2) + (p.1 - q.1).powi(2)).sqrt();
                    let n = ((len / 4.0).ceil() as usize).clamp(1, 200);
                    for k in 1..n {
                        let t = k as f64 / n as f64;
                        if r.contains((q.0 + t * (p.0 - q.0), q.1 + t * (p.1 - q.1))) {
                            score += 1;
                        }
                    }
                }
                prev = Some(p);
            }
        }
        score
    }
}

fn valid_range(lo: f64, hi: f64) -> Option<(f64, f64)> {
    (lo.is_finite() && hi.is_finite() && lo != hi).then_some((lo, hi))
}

/// Rectangle in pixels.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Rect {
    pub x: f64,
    pub y: f64,
    pub w: f64,
    pub h: f64,
}

impl Rect {
    pub(crate) fn new(x: f64, y: f64, w: f64, h: f64) -> Self {
        Rect { x, y, w, h }
    }
    fn contains(&self, p: (f64, f64)) -> bool {
        p.0 >= self.x && p.0 <= self.x + self.w && p.1 >= self.y && p.1 <= self.y + self.h
    }
}

/// Data-to-pixel mapping of one set of axes.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Mapper {
    pub area: Rect,
    pub x: (f64, f64),
    pub y: (f64, f64),
}

impl Mapper {
    pub(crate) fn sx(&self, v: f64) -> f64 {
        self.area.x + (v - self.x.0) / (self.x.1 - self.x.0) * self.area.w
    }
    pub(crate) fn sy(&self, v: f64) -> f64 {
        self.area.y + self.area.h - (v - self.y.0) / (self.y.1 - self.y.0) * self.area.h
    }
}

fn draw_series(out: &mut String, s: &Series, color: &str, map: &Mapper) {
    let color = escape(color);
    // Polyline pieces between non-finite points.
    let mut pieces: Vec<Vec<(f64, f64)>> = Vec::new();
    let mut cur: Vec<(f64, f64)> = Vec::new();
    for &(x, y) in &s.points {
        if x.is_finite() && y.is_finite() {
            cur.push((map.sx(x), map.sy(y)));
        } else if !cur.is_empty() {
            pieces.push(std::mem::take(&mut cur));
        }
    }
    if !cur.is_empty() {
        pieces.push(cur);
    }
    if s.line != LineStyle::None {
        let dash = s
            .line
            .dasharray()
            .map(|d| format!(" stroke-dasharray=\"{d}\""))
            .unwrap_or_default();
        let mut d = String::new();
        for piece in pieces.iter().filter(|p| p.len() >= 2) {
            for (k, &(x, y)) in piece.iter().enumerate() {
                let _ = write!(d, "{}{} {} ", if k == 0 { "M" } else { "L" }, px(x), px(y));
            }
        }
        if !d.is_empty() {
            let _ = writeln!(
                out,
                "<path d=\"{}\" fill=\"none\" stroke=\"{color}\" stroke-width=\"{}\" stroke-linejoin=\"round\" stroke-linecap=\"round\"{dash}/>",
                d.trim_end(),
                px(s.width)
            );
        }
        // An isolated point on a line without markers would be invisible: dot it.
        if s.marker == Marker::None {
            for piece in pieces.iter().filter(|p| p.len() == 1) {
                let (x, y) = piece[0];
                let _ = writeln!(
                    out,
                    "<circle cx=\"{}\" cy=\"{}\" r=\"{}\" fill=\"{color}\"/>",
                    px(x),
                    px(y),
                    px(s.width.max(1.0) * 1.2)
                );
            }
        }
    }
    let a = map.area;
    for piece in &pieces {
        for &(x, y) in piece {
            // Skip markers far outside the axes (the clip would hide them anyway).
            if x < a.x - 10.0 || x > a.x + a.w + 10.0 || y < a.y - 10.0 || y > a.y + a.h + 10.0 {
                continue;
            }
            draw_marker(out, s.marker, x, y, &color);
        }
    }
}

/// Draw one marker centred at (x, y) px. `color` must already be escaped.
fn draw_marker(out: &mut String, m: Marker, x: f64, y: f64, color: &str) {
    let r = 3.2;
    let _ = match m {
        Marker::None => Ok(()),
        Marker::Circle => writeln!(
            out,
            "<circle cx=\"{}\" cy=\"{}\" r=\"{}\" fill=\"{color}\" stroke=\"{color}\" stroke-width=\"0.5\"/>",
            px(x),
            px(y),
            px(r)
        ),
        Marker::OpenCircle => writeln!(
            out,
            "<circle cx=\"{}\" cy=\"{}\" r=\"{}\" fill=\"#ffffff\" stroke=\"{color}\" stroke-width=\"1.2\"/>",
            px(x),
            px(y),
            px(r)
        ),
        Marker::Square => writeln!(
            out,
            "<rect x=\"{}\" y=\"{}\" width=\"{s}\" height=\"{s}\" fill=\"{color}\"/>",
            px(x - r * 0.9),
            px(y - r * 0.9),
            s = px(1.8 * r)
        ),
        Marker::Triangle => writeln!(
            out,
            "<polygon points=\"{},{} {},{} {},{}\" fill=\"{color}\"/>",
            px(x),
            px(y - 1.2 * r),
            px(x - 1.1 * r),
            px(y + 0.8 * r),
            px(x + 1.1 * r),
            px(y + 0.8 * r)
        ),
        Marker::Diamond => writeln!(
            out,
            "<polygon points=\"{},{} {},{} {},{} {},{}\" fill=\"{color}\"/>",
            px(x),
            px(y - 1.3 * r),
            px(x + r),
            px(y),
            px(x),
            px(y + 1.3 * r),
            px(x - r),
            px(y)
        ),
        Marker::Cross => writeln!(
            out,
            "<path d=\"M{} {} L{} {} M{} {} L{} {}\" stroke=\"{color}\" stroke-width=\"1.4\"/>",
            px(x - r),
            px(y - r),
            px(x + r),
            px(y + r),
            px(x - r),
            px(y + r),
            px(x + r),
            px(y - r)
        ),
    };
}

/// A "nice" step for an approximate spacing `raw`: the smallest of 1, 2, 5 x 10^n that
/// is at least `raw`. Returns 1 for non-positive or non-finite input.
pub fn nice_step(raw: f64) -> f64 {
    if !(raw.is_finite() && raw > 0.0) {
        return 1.0;
    }
    let e = raw.log10().floor();
    let base = 10f64.powf(e);
    let f = raw / base;
    let m = if f <= 1.0 + 1e-9 {
        1.0
    } else if f <= 2.0 + 1e-9 {
        2.0
    } else if f <= 5.0 + 1e-9 {
        5.0
    } else {
        10.0
    };
    m * base
}

/// Tick positions inside [`lo`, `hi`] (either order) at a 1-2-5 x 10^n step chosen so
/// that there are at most about `target + 1` ticks. Empty for non-finite input; a single
/// tick when `lo == hi`.
///
/// `nice_ticks(0.0, 37.3, 5)` gives `[0, 10, 20, 30]`.
pub fn nice_ticks(lo: f64, hi: f64, target: usize) -> Vec<f64> {
    if !(lo.is_finite() && hi.is_finite()) {
        return Vec::new();
    }
    let (lo, hi) = if lo <= hi { (lo, hi) } else { (hi, lo) };
    if lo == hi {
        return vec![lo];
    }
    let step = nice_step((hi - lo) / target.max(1) as f64);
    ticks_at_least_two(lo, hi, step).0
}

/// The next smaller 1-2-5 step (10 -> 5 -> 2 -> 1 -> 0.5 ...).
fn smaller_step(step: f64) -> f64 {
    let e = step.log10().floor();
    let m = (step / 10f64.powf(e)).round();
    if m >= 5.0 {
        2.0 * 10f64.powf(e)
    } else if m >= 2.0 {
        10f64.powf(e)
    } else {
        5.0 * 10f64.powf(e - 1.0)
    }
}

/// Ticks at `step`, refined (at most three times) until at least two fall in range.
fn ticks_at_least_two(lo: f64, hi: f64, mut step: f64) -> (Vec<f64>, f64) {
    let mut t = ticks_with_step(lo, hi, step);
    for _ in 0..3 {
        if t.len() >= 2 {
            break;
        }
        step = smaller_step(step);
        t = ticks_with_step(lo, hi, step);
    }
    (t, step)
}

/// Multiples of `step` inside [lo, hi] (lo <= hi), computed without accumulated error.
fn ticks_with_step(lo: f64, hi: f64, step: f64) -> Vec<f64> {
    if !(step.is_finite() && step > 0.0) {
        return Vec::new();
    }
    let k0 = (lo / step - 1e-9).ceil();
    let k1 = (hi / step + 1e-9).floor();
    if !(k0.is_finite() && k1.is_finite()) || k1 < k0 || k1 - k0 > 1000.0 {
        return Vec::new();
    }
    // step = m * 10^e with m in {1, 2, 5}: for e < 0 divide by the exact power of ten so
    // that 0.1 * 3 prints as 0.3.
    let e = step.log10().floor();
    let m = (step / 10f64.powf(e)).round();
    let mut out = Vec::new();
    let mut k = k0;
    while k <= k1 {
        let t = if e < 0.0 {
            k * m / 10f64.powf(-e)
        } else {
            k * step
        };
        out.push(if t == 0.0 { 0.0 } else { t });
        k += 1.0;
    }
    out
}

/// One axis: range, ticks and the step that labels are formatted with.
#[derive(Debug, Clone)]
pub(crate) struct Axis {
    pub lo: f64,
    pub hi: f64,
    pub ticks: Vec<f64>,
    step: f64,
}

impl Axis {
    /// Build from an explicit range, or from data bounds (expanded to whole steps).
    pub(crate) fn build(fixed: Option<(f64, f64)>, dmin: f64, dmax: f64, target: usize) -> Axis {
        if let Some((lo, hi)) = fixed {
            let (a, b) = if lo <= hi { (lo, hi) } else { (hi, lo) };
            let (ticks, step) = ticks_at_least_two(a, b, nice_step((b - a) / target.max(1) as f64));
            return Axis {
                lo,
                hi,
                ticks,
                step,
            };
        }
        let (mut a, mut b) = if dmin.is_finite() && dmax.is_finite() && dmin <= dmax {
            (dmin.clamp(-1e300, 1e300), dmax.clamp(-1e300, 1e300))
        } else {
            (0.0, 1.0)
        };
        let scale = a.abs().max(b.abs());
        if b - a <= 1e-12 * scale || b == a {
            let pad = if scale == 0.0 { 1.0 } else { 0.1 * scale };
            a -= pad;
            b += pad;
        }
        // Expand to whole steps; if that wastes much of the axis (more than half as
        // much again as the data span), take the next finer step when the tick count
        // stays reasonable.
        let expand = |step: f64| ((a / step).floor() * step, (b / step).ceil() * step);
        let mut step = nice_step((b - a) / target.max(1) as f64);
        let (mut lo, mut hi) = expand(step);
        if (hi - lo) > 1.5 * (b - a) {
            let s1 = smaller_step(step);
            let (l1, h1) = expand(s1);
            if (((h1 - l1) / s1).round() as usize) < 2 * target.max(2) {
                (step, lo, hi) = (s1, l1, h1);
            }
        }
        let (lo, hi) = if lo < hi { (lo, hi) } else { (a, b) };
        Axis {
            lo,
            hi,
            ticks: ticks_with_step(lo, hi, step),
            step,
        }
    }

    /// Tick label for `v`, with as many decimals as the step needs.
    pub(crate) fn label(&self, v: f64) -> String {
        format_tick(v, self.step, self.lo.abs().max(self.hi.abs()))
    }
}

/// Format a tick value given the tick step and the largest magnitude on the axis.
pub(crate) fn format_tick(v: f64, step: f64, max_abs: f64) -> String {
    if v == 0.0 || v.abs() < step * 1e-6 {
        return "0".to_string();
    }
    let ee = max_abs.log10().floor();
    let es = step.log10().floor();
    if ee >= 5.0 || ee <= -4.0 {
        // Scientific: enough mantissa digits to tell ticks apart.
        let digits = (v.abs().log10().floor() - es).clamp(0.0, 12.0) as usize;
        return format!("{v:.digits$e}");
    }
    let decimals = (-es).clamp(0.0, 12.0) as usize;
    format!("{v:.decimals$}")
}

/// Several plots arranged in a grid of panels, e.g. three time histories stacked, or
/// damping and frequency side by side for each mode.
#[derive(Debug, Clone, PartialEq)]
pub struct Figure {
    title: String,
    rows: usize,
    cols: usize,
    panels: Vec<Plot>,
    notes: Vec<String>,
}

impl Figure {
    /// A `rows` x `cols` grid filled row by row with `plots` (fewer plots leave empty
    /// cells). Errors when a dimension is zero or the plots do not fit.
    pub fn grid(rows: usize, cols: usize, plots: Vec<Plot>) -> Result<Self, ReportError> {
        if rows == 0 || cols == 0 || plots.len() > rows.saturating_mul(cols) {
            return Err(ReportError::GridTooSmall {
                rows,
                cols,
                plots: plots.len(),
            });
        }
        Ok(Figure {
            title: String::new(),
            rows,
            cols,
            panels: plots,
            notes: Vec::new(),
        })
    }

    /// Overall title above the panels.
    pub fn title(mut self, title: impl Into<String>) -> Self {
        self.title = title.into();
        self
    }

    /// A caption line under the whole figure. May be repeated.
    pub fn note(mut self, text: impl Into<String>) -> Self {
        self.notes.push(text.into());
        self
    }

    /// Render as a standalone SVG document of `width` x `height` pixels.
    pub fn to_svg(&self, width: u32, height: u32) -> String {
        let (w, h) = canvas(width, height);
        let mut out = String::with_capacity(16384 * self.panels.len().max(1));
        svg_open(&mut out, w, h);
        let top = if self.title.is_empty() { 0.0 } else { 30.0 };
        let bottom = if self.notes.is_empty() {
            0.0
        } else {
            6.0 + NOTE_LINE * self.notes.len() as f64
        };
        if !self.title.is_empty() {
            let _ = writeln!(
                out,
                "<text x=\"{}\" y=\"21\" font-size=\"{}\" text-anchor=\"middle\">{}</text>",
                px(w / 2.0),
                px(TITLE_FONT + 1.0),
                escape(&self.title)
            );
        }
        let cw = w / self.cols as f64;
        let ch = ((h - top - bottom) / self.rows as f64).max(10.0);
        for (k, p) in self.panels.iter().enumerate() {
            let (r, c) = (k / self.cols, k % self.cols);
            let frame = Rect::new(c as f64 * cw, top + r as f64 * ch, cw, ch);
            p.render(&mut out, frame, &format!("p{k}"));
        }
        if !self.notes.is_empty() {
            let _ = writeln!(out, "<g font-size=\"{}\" fill=\"#333333\">", px(NOTE_FONT));
            for (i, n) in self.notes.iter().enumerate() {
                let _ = writeln!(
                    out,
                    "<text x=\"8\" y=\"{}\">{}</text>",
                    px(h - bottom + 3.0 + NOTE_LINE * (i as f64 + 1.0) - 3.0),
                    escape(n)
                );
            }
            out.push_str("</g>\n");
        }
        out.push_str("</svg>\n");
        out
    }
}
