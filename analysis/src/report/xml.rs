//! Small helpers shared by the SVG writers.

use std::fmt::Write as _;

/// Escape text for XML character data and attribute values. Characters that XML 1.0
/// forbids (C0 controls other than tab, newline and carriage return) become U+FFFD.
pub(crate) fn escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            '\t' | '\n' | '\r' => out.push(' '),
            c if (c as u32) < 0x20 || c == '\u{FFFE}' || c == '\u{FFFF}' => out.push('\u{FFFD}'),
            c => out.push(c),
        }
    }
    out
}

/// Largest pixel coordinate written; keeps far-away points finite and parseable while
/// the clip path hides them.
const PX_LIMIT: f64 = 1.0e6;

/// Format a pixel coordinate with two decimals, clamped to a finite range.
pub(crate) fn px(v: f64) -> String {
    let v = if v.is_nan() {
        0.0
    } else {
        v.clamp(-PX_LIMIT, PX_LIMIT)
    };
    let mut s = String::new();
    let _ = write!(s, "{v:.2}");
    // Trim trailing zeros for compactness ("12.50" -> "12.5", "3.00" -> "3").
    if s.contains('.') {
        while s.ends_with('0') {
            s.pop();
        }
        if s.ends_with('.') {
            s.pop();
        }
    }
    if s == "-0" {
        s = "0".to_string();
    }
    s
}

/// Rough width in pixels of `text` set in a sans-serif font of size `font_px`
/// (DejaVu Sans averages about 0.6 em per character for mixed text).
pub(crate) fn text_width(text: &str, font_px: f64) -> f64 {
    text.chars().count() as f64 * 0.6 * font_px
}

/// Font stack used everywhere.
pub(crate) const FONT: &str = "DejaVu Sans, Helvetica, Arial, sans-serif";

/// XML declaration and the opening `svg` element for a standalone SVG 1.1 document.
pub(crate) fn svg_open(out: &mut String, width: f64, height: f64) {
    let _ = write!(
        out,
        "<?xml version=\"1.0\" encoding=\"UTF-8\" standalone=\"no\"?>\n\
         <svg xmlns=\"http://www.w3.org/2000/svg\" version=\"1.1\" width=\"{w}\" height=\"{h}\" \
         viewBox=\"0 0 {w} {h}\" font-family=\"{FONT}\">\n\
         <rect x=\"0\" y=\"0\" width=\"{w}\" height=\"{h}\" fill=\"#ffffff\"/>\n",
        w = px(width),
        h = px(height),
    );
}

/// Sanitize a requested canvas size in pixels: clamp to 50 ..= 20000.
pub(crate) fn canvas(width: u32, height: u32) -> (f64, f64) {
    (
        f64::from(width.clamp(50, 20_000)),
        f64::from(height.clamp(50, 20_000)),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn escape_handles_markup_and_controls() {
        assert_eq!(
            escape("a<b & \"c\" 'd'>"),
            "a&lt;b &amp; &quot;c&quot; &apos;d&apos;&gt;"
        );
        assert_eq!(escape("x\u{1}y"), "x\u{FFFD}y");
        assert_eq!(escape("ζ = −2g"), "ζ = −2g");
    }

    #[test]
    fn px_is_finite_and_compact() {
        assert_eq!(px(12.5), "12.5");
        assert_eq!(px(3.0), "3");
        assert_eq!(px(-0.001), "0");
        assert_eq!(px(f64::NAN), "0");
        assert_eq!(px(f64::INFINITY), "1000000");
    }
}
