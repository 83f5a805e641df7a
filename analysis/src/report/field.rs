//! Colour-map plot of a scalar field on a structured quadrilateral grid.
//!
//! The grid is given by node coordinates `x[i][j]`, `y[i][j]` and node values `v[i][j]`
//! (i along one grid direction, j along the other); the grid may be non-uniform and
//! sheared, e.g. the chordwise x spanwise TSD grid on a swept, tapered wing planform.
//! Each quadrilateral (i, j)-(i+1, j)-(i+1, j+1)-(i, j+1) is filled with the colour of
//! its bilinear value at the centre of each of its `subdivide` x `subdivide` sub-cells
//! (default 1: the mean of its four node values). Quads with a non-finite node
//! coordinate or value are left blank.
//!
//! The colour map is Moreland's "smooth cool-warm" diverging map (K. Moreland, "Diverging
//! Color Maps for Scientific Visualization", 2009): blue for low values, neutral grey at
//! the midpoint of the range, red for high values, lightness monotone on either side.
//! With the default symmetric range the neutral colour sits at zero, so for a Cp map
//! suction (Cp < 0) is blue and over-pressure red.

use super::svg::{Axis, Mapper, Rect};
use super::xml::{canvas, escape, px, svg_open, text_width};
use super::ReportError;
use std::fmt::Write as _;

/// Node array of a structured grid, indexed `[i][j]`.
pub type Grid = Vec<Vec<f64>>;

/// Moreland's cool-warm map sampled at 33 equally spaced points (sRGB, 0..255).
const COOLWARM: [[u8; 3]; 33] = [
    [59, 76, 192],
    [68, 90, 204],
    [77, 104, 215],
    [87, 117, 225],
    [98, 130, 234],
    [108, 142, 241],
    [119, 154, 247],
    [130, 165, 251],
    [141, 176, 254],
    [152, 185, 255],
    [163, 194, 255],
    [174, 201, 253],
    [184, 208, 249],
    [194, 213, 244],
    [204, 217, 238],
    [213, 219, 230],
    [221, 221, 221],
    [229, 216, 209],
    [236, 211, 197],
    [241, 204, 185],
    [245, 196, 173],
    [247, 187, 160],
    [247, 177, 148],
    [247, 166, 135],
    [244, 154, 123],
    [241, 141, 111],
    [236, 127, 99],
    [229, 112, 88],
    [222, 96, 77],
    [213, 80, 66],
    [203, 62, 56],
    [192, 40, 47],
    [180, 4, 38],
];

/// Colour of the diverging map at `t` in [0, 1] (clamped) as sRGB bytes; NaN gives a
/// light grey that is not on the map.
pub fn diverging_color(t: f64) -> [u8; 3] {
    if t.is_nan() {
        return [200, 200, 200];
    }
    let t = t.clamp(0.0, 1.0) * (COOLWARM.len() - 1) as f64;
    let i = (t.floor() as usize).min(COOLWARM.len() - 2);
    let f = t - i as f64;
    let (a, b) = (COOLWARM[i], COOLWARM[i + 1]);
    let mut c = [0u8; 3];
    for k in 0..3 {
        c[k] = (f64::from(a[k]) + f * (f64::from(b[k]) - f64::from(a[k])))
            .round()
            .clamp(0.0, 255.0) as u8;
    }
    c
}

fn hex(c: [u8; 3]) -> String {
    format!("#{:02x}{:02x}{:02x}", c[0], c[1], c[2])
}

/// How the value range of the colour map is chosen.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ValueRange {
    /// [-m, m] with m the largest finite |v|: the neutral colour marks zero.
    Symmetric,
    /// [min v, max v] of the finite values.
    Data,
    /// A given range (lo < hi); values outside get the end colours.
    Fixed(f64, f64),
}

/// Colour-map plot of a scalar field on a quadrilateral grid, with a colour bar.
#[derive(Debug, Clone, PartialEq)]
pub struct FieldPlot {
    title: String,
    x_label: String,
    y_label: String,
    bar_label: String,
    x: Vec<Vec<f64>>,
    y: Vec<Vec<f64>>,
    v: Vec<Vec<f64>>,
    range: ValueRange,
    mesh: bool,
    equal_aspect: bool,
    subdivide: usize,
    notes: Vec<String>,
}

impl FieldPlot {
    /// Field with node coordinates `x[i][j]`, `y[i][j]` (data units, e.g. m) and node
    /// values `v[i][j]`. All three must have the same shape, at least 2 x 2.
    pub fn new(title: impl Into<String>, x: Grid, y: Grid, v: Grid) -> Result<Self, ReportError> {
        let ni = x.len();
        if ni < 2 {
            return Err(ReportError::TooSmall {
                what: "FieldPlot x rows".into(),
                min: 2,
                found: ni,
            });
        }
        let nj = x[0].len();
        if nj < 2 {
            return Err(ReportError::TooSmall {
                what: "FieldPlot x row 0".into(),
                min: 2,
                found: nj,
            });
        }
        for (name, a) in [("x", &x), ("y", &y), ("v", &v)] {
            if a.len() != ni {
                return Err(ReportError::ShapeMismatch {
                    what: format!("FieldPlot {name} rows"),
                    expected: ni,
                    found: a.len(),
                });
            }
            for (i, row) in a.iter().enumerate() {
                if row.len() != nj {
                    return Err(ReportError::ShapeMismatch {
                        what: format!("FieldPlot {name} row {i}"),
                        expected: nj,
                        found: row.len(),
                    });
                }
            }
        }
        Ok(FieldPlot {
            title: title.into(),
            x_label: String::new(),
            y_label: String::new(),
            bar_label: String::new(),
            x,
            y,
            v,
            range: ValueRange::Symmetric,
            mesh: false,
            equal_aspect: true,
            subdivide: 1,
            notes: Vec::new(),
        })
    }

    /// Horizontal axis label with unit.
    pub fn x_label(mut self, label: impl Into<String>) -> Self {
        self.x_label = label.into();
        self
    }

    /// Vertical axis label with unit.
    pub fn y_label(mut self, label: impl Into<String>) -> Self {
        self.y_label = label.into();
        self
    }

    /// Label of the colour bar, e.g. "Cp (upper surface)".
    pub fn colorbar_label(mut self, label: impl Into<String>) -> Self {
        self.bar_label = label.into();
        self
    }

    /// Colour range. `Fixed` with non-finite or `lo >= hi` bounds is rejected.
    pub fn value_range(mut self, range: ValueRange) -> Result<Self, ReportError> {
        if let ValueRange::Fixed(lo, hi) = range {
            if !(lo.is_finite() && hi.is_finite() && lo < hi) {
                return Err(ReportError::InvalidValue {
                    field: "FieldPlot value_range lo".into(),
                    value: lo,
                    reason: format!("need finite lo < hi, hi = {hi}"),
                });
            }
        }
        self.range = range;
        Ok(self)
    }

    /// Draw the grid lines over the colours (default off).
    pub fn mesh(mut self, on: bool) -> Self {
        self.mesh = on;
        self
    }

    /// Same scale on both axes (default on: a planform keeps its shape).
    pub fn equal_aspect(mut self, on: bool) -> Self {
        self.equal_aspect = on;
        self
    }

    /// Fill each quad as `n` x `n` bilinear sub-cells (1..=16; default 1).
    pub fn subdivide(mut self, n: usize) -> Self {
        self.subdivide = n.clamp(1, 16);
        self
    }

    /// A caption line under the plot.
    pub fn note(mut self, text: impl Into<String>) -> Self {
        self.notes.push(text.into());
        self
    }

    /// The colour range actually used: (lo, hi), lo < hi.
    pub fn resolved_range(&self) -> (f64, f64) {
        let finite = self.v.iter().flatten().copied().filter(|v| v.is_finite());
        let (mut lo, mut hi) = finite.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
            (a.min(v), b.max(v))
        });
        match self.range {
            ValueRange::Fixed(a, b) => return (a, b),
            ValueRange::Symmetric => {
                let m = lo.abs().max(hi.abs());
                (lo, hi) = (-m, m);
            }
            ValueRange::Data => {}
        }
        if !(lo.is_finite() && hi.is_finite()) {
            return (-1.0, 1.0);
        }
        if hi - lo <= 1e-300 {
            let pad = if lo == 0.0 { 1.0 } else { 0.1 * lo.abs() };
            return (lo - pad, hi + pad);
        }
        (lo, hi)
    }

    /// Render as a standalone SVG document of `width` x `height` pixels.
    pub fn to_svg(&self, width: u32, height: u32) -> String {
        let (w, h) = canvas(width, height);
        let mut out = String::with_capacity(64 * 1024);
        svg_open(&mut out, w, h);
        let (vlo, vhi) = self.resolved_range();
        let title_h = if self.title.is_empty() { 10.0 } else { 28.0 };
        let mut bottom = 6.0 + 4.0 + 11.0 + 6.0;
        if !self.x_label.is_empty() {
            bottom += 20.0;
        }
        if !self.notes.is_empty() {
            bottom += 4.0 + 15.0 * self.notes.len() as f64;
        }
        // Colour bar at the right: bar, tick labels, rotated label.
        let bar_ticks = Axis::build(Some((vlo, vhi)), vlo, vhi, 6);
        let bar_lab_w = bar_ticks
            .ticks
            .iter()
            .map(|&t| text_width(&bar_ticks.label(t), 11.0))
            .fold(0.0, f64::max);
        let right = 18.0
            + 14.0
            + 4.0
            + 4.0
            + bar_lab_w
            + if self.bar_label.is_empty() { 8.0 } else { 26.0 };

        let bounds = |a: &Vec<Vec<f64>>| {
            a.iter()
                .flatten()
                .copied()
                .filter(|v| v.is_finite())
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
                    (lo.min(v), hi.max(v))
                })
        };
        let (x0, x1) = bounds(&self.x);
        let (y0, y1) = bounds(&self.y);
        let ph = (h - title_h - bottom).max(10.0);
        let mut yaxis = Axis::build(None, y0, y1, ((ph / 45.0) as usize).clamp(2, 10));
        let ylab_w = yaxis
            .ticks
            .iter()
            .map(|&t| text_width(&yaxis.label(t), 11.0))
            .fold(0.0, f64::max);
        let mut left = 8.0 + ylab_w + 8.0;
        if !self.y_label.is_empty() {
            left += 20.0;
        }
        let pw = (w - left - right).max(10.0);
        let mut xaxis = Axis::build(None, x0, x1, ((pw / 85.0) as usize).clamp(2, 10));
        if self.equal_aspect {
            // Widen whichever range has room so one data unit is the same in x and y.
            let (xr, yr) = (xaxis.hi - xaxis.lo, yaxis.hi - yaxis.lo);
            if xr > 0.0 && yr > 0.0 {
                if pw / xr > ph / yr {
                    let nx = yr * pw / ph;
                    let c = 0.5 * (xaxis.lo + xaxis.hi);
                    xaxis = Axis::build(
                        Some((c - nx / 2.0, c + nx / 2.0)),
                        0.0,
                        0.0,
                        ((pw / 85.0) as usize).clamp(2, 10),
                    );
                } else {
                    let ny = xr * ph / pw;
                    let c = 0.5 * (yaxis.lo + yaxis.hi);
                    yaxis = Axis::build(
                        Some((c - ny / 2.0, c + ny / 2.0)),
                        0.0,
                        0.0,
                        ((ph / 45.0) as usize).clamp(2, 10),
                    );
                }
            }
        }
        let area = Rect::new(left, title_h, pw, ph);
        let map = Mapper {
            area,
            x: (xaxis.lo, xaxis.hi),
            y: (yaxis.lo, yaxis.hi),
        };
        let _ = writeln!(
            out,
            "<defs><clipPath id=\"f0-clip\"><rect x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\"/></clipPath></defs>",
            px(area.x),
            px(area.y),
            px(area.w),
            px(area.h)
        );
        let _ = writeln!(out, "<g clip-path=\"url(#f0-clip)\">");
        self.draw_cells(&mut out, &map, vlo, vhi);
        if self.mesh {
            self.draw_mesh(&mut out, &map);
        }
        out.push_str("</g>\n");

        // Frame, ticks, labels.
        let _ = writeln!(
            out,
            "<rect x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\" fill=\"none\" stroke=\"#000000\" stroke-width=\"0.8\"/>",
            px(area.x),
            px(area.y),
            px(area.w),
            px(area.h)
        );
        let yb = area.y + area.h;
        let _ = writeln!(out, "<g stroke=\"#000000\" stroke-width=\"0.8\">");
        for &t in &xaxis.ticks {
            let x = px(map.sx(t));
            let _ = writeln!(
                out,
                "<line x1=\"{x}\" y1=\"{}\" x2=\"{x}\" y2=\"{}\"/>",
                px(yb),
                px(yb + 4.0)
            );
        }
        for &t in &yaxis.ticks {
            let y = px(map.sy(t));
            let _ = writeln!(
                out,
                "<line x1=\"{}\" y1=\"{y}\" x2=\"{}\" y2=\"{y}\"/>",
                px(area.x - 4.0),
                px(area.x)
            );
        }
        out.push_str("</g>\n<g font-size=\"11\">\n");
        for &t in &xaxis.ticks {
            let _ = writeln!(
                out,
                "<text x=\"{}\" y=\"{}\" text-anchor=\"middle\">{}</text>",
                px(map.sx(t)),
                px(yb + 17.0),
                escape(&xaxis.label(t))
            );
        }
        for &t in &yaxis.ticks {
            let _ = writeln!(
                out,
                "<text x=\"{}\" y=\"{}\" text-anchor=\"end\">{}</text>",
                px(area.x - 7.0),
                px(map.sy(t) + 3.9),
                escape(&yaxis.label(t))
            );
        }
        out.push_str("</g>\n");
        let mut y_cursor = yb + 17.0;
        if !self.x_label.is_empty() {
            y_cursor += 19.0;
            let _ = writeln!(
                out,
                "<text x=\"{}\" y=\"{}\" font-size=\"12\" text-anchor=\"middle\">{}</text>",
                px(area.x + area.w / 2.0),
                px(y_cursor),
                escape(&self.x_label)
            );
        }
        if !self.y_label.is_empty() {
            let (lx, ly) = (8.0 + 10.0, area.y + area.h / 2.0);
            let _ = writeln!(
                out,
                "<text x=\"{x}\" y=\"{y}\" font-size=\"12\" text-anchor=\"middle\" transform=\"rotate(-90 {x} {y})\">{}</text>",
                escape(&self.y_label),
                x = px(lx),
                y = px(ly)
            );
        }
        if !self.title.is_empty() {
            let _ = writeln!(
                out,
                "<text x=\"{}\" y=\"19\" font-size=\"13\" text-anchor=\"middle\">{}</text>",
                px(area.x + area.w / 2.0),
                escape(&self.title)
            );
        }
        if !self.notes.is_empty() {
            y_cursor += 4.0;
            out.push_str("<g font-size=\"11\" fill=\"#333333\">\n");
            for n in &self.notes {
                y_cursor += 15.0;
                let _ = writeln!(
                    out,
                    "<text x=\"8\" y=\"{}\">{}</text>",
                    px(y_cursor - 3.0),
                    escape(n)
                );
            }
            out.push_str("</g>\n");
        }
        self.draw_colorbar(&mut out, area, &bar_ticks, vlo, vhi);
        out.push_str("</svg>\n");
        out
    }

    fn draw_cells(&self, out: &mut String, map: &Mapper, vlo: f64, vhi: f64) {
        let n = self.subdivide;
        let (ni, nj) = (self.x.len(), self.x[0].len());
        let inv = 1.0 / n as f64;
        for i in 0..ni - 1 {
            for j in 0..nj - 1 {
                let corners = [(i, j), (i + 1, j), (i + 1, j + 1), (i, j + 1)];
                let ok = corners.iter().all(|&(a, b)| {
                    self.x[a][b].is_finite() && self.y[a][b].is_finite() && self.v[a][b].is_finite()
                });
                if !ok {
                    continue;
                }
                // Bilinear interpolation of coordinates and value over the quad.
                let bil = |f: &Vec<Vec<f64>>, s: f64, t: f64| {
                    (1.0 - s) * (1.0 - t) * f[i][j]
                        + s * (1.0 - t) * f[i + 1][j]
                        + s * t * f[i + 1][j + 1]
                        + (1.0 - s) * t * f[i][j + 1]
                };
                for a in 0..n {
                    for b in 0..n {
                        let (s0, s1) = (a as f64 * inv, (a + 1) as f64 * inv);
                        let (t0, t1) = (b as f64 * inv, (b + 1) as f64 * inv);
                        let val = bil(&self.v, 0.5 * (s0 + s1), 0.5 * (t0 + t1));
                        let color = hex(diverging_color((val - vlo) / (vhi - vlo)));
                        let mut pts = String::new();
                        for (s, t) in [(s0, t0), (s1, t0), (s1, t1), (s0, t1)] {
                            let _ = write!(
                                pts,
                                "{},{} ",
                                px(map.sx(bil(&self.x, s, t))),
                                px(map.sy(bil(&self.y, s, t)))
                            );
                        }
                        // The thin same-colour stroke hides antialiasing seams.
                        let _ = writeln!(
                            out,
                            "<polygon points=\"{}\" fill=\"{color}\" stroke=\"{color}\" stroke-width=\"0.4\"/>",
                            pts.trim_end()
                        );
                    }
                }
            }
        }
    }

    fn draw_mesh(&self, out: &mut String, map: &Mapper) {
        let (ni, nj) = (self.x.len(), self.x[0].len());
        let mut d = String::new();
        let mut line = |pts: &mut dyn Iterator<Item = (f64, f64)>| {
            let mut pen = false;
            for (x, y) in pts {
                if x.is_finite() && y.is_finite() {
                    let _ = write!(
                        d,
                        "{}{} {} ",
                        if pen { "L" } else { "M" },
                        px(map.sx(x)),
                        px(map.sy(y))
                    );
                    pen = true;
                } else {
                    pen = false;
                }
            }
        };
        for i in 0..ni {
            line(&mut (0..nj).map(|j| (self.x[i][j], self.y[i][j])));
        }
        for j in 0..nj {
            line(&mut (0..ni).map(|i| (self.x[i][j], self.y[i][j])));
        }
        let _ = writeln!(
            out,
            "<path d=\"{}\" fill=\"none\" stroke=\"#000000\" stroke-opacity=\"0.3\" stroke-width=\"0.4\"/>",
            d.trim_end()
        );
    }

    fn draw_colorbar(&self, out: &mut String, area: Rect, ticks: &Axis, vlo: f64, vhi: f64) {
        let bx = area.x + area.w + 18.0;
        let (by, bh, bw) = (area.y + area.h * 0.05, area.h * 0.9, 14.0);
        // One stop per colour-map sample: the gradient reproduces the map exactly.
        out.push_str("<defs><linearGradient id=\"f0-bar\" x1=\"0\" y1=\"1\" x2=\"0\" y2=\"0\">\n");
        for (k, c) in COOLWARM.iter().enumerate() {
            let _ = writeln!(
                out,
                "<stop offset=\"{}\" stop-color=\"{}\"/>",
                px(k as f64 / (COOLWARM.len() - 1) as f64),
                hex(*c)
            );
        }
        out.push_str("</linearGradient></defs>\n");
        let _ = writeln!(
            out,
            "<rect x=\"{}\" y=\"{}\" width=\"{}\" height=\"{}\" fill=\"url(#f0-bar)\" stroke=\"#000000\" stroke-width=\"0.8\"/>",
            px(bx),
            px(by),
            px(bw),
            px(bh)
        );
        let sy = |v: f64| by + bh - (v - vlo) / (vhi - vlo) * bh;
        out.push_str("<g font-size=\"11\">\n");
        for &t in &ticks.ticks {
            let y = sy(t);
            let _ = writeln!(
                out,
                "<line x1=\"{}\" y1=\"{y}\" x2=\"{}\" y2=\"{y}\" stroke=\"#000000\" stroke-width=\"0.8\"/>",
                px(bx + bw),
                px(bx + bw + 4.0),
                y = px(y)
            );
            let _ = writeln!(
                out,
                "<text x=\"{}\" y=\"{}\">{}</text>",
                px(bx + bw + 7.0),
                px(y + 3.9),
                escape(&ticks.label(t))
            );
        }
        out.push_str("</g>\n");
        if !self.bar_label.is_empty() {
            let lab_w = ticks
                .ticks
                .iter()
                .map(|&t| text_width(&ticks.label(t), 11.0))
                .fold(0.0, f64::max);
            let (lx, ly) = (bx + bw + 7.0 + lab_w + 14.0, by + bh / 2.0);
            let _ = writeln!(
                out,
                "<text x=\"{x}\" y=\"{y}\" font-size=\"12\" text-anchor=\"middle\" transform=\"rotate(-90 {x} {y})\">{}</text>",
                escape(&self.bar_label),
                x = px(lx),
                y = px(ly)
            );
        }
    }
}
