//! Tests of the SVG writers: well-formedness, escaping, non-finite data, ticks, layout.

use super::field::{diverging_color, FieldPlot, ValueRange};
use super::svg::{nice_ticks, Figure, LegendPos, Marker, Plot, Series};
use super::ReportError;

/// Minimal XML checker: tags balance, one root `svg`, attributes quoted, '&' only in
/// entities, no '<' in text. Returns the number of elements.
fn check_xml(doc: &str) -> Result<usize, String> {
    let mut stack: Vec<String> = Vec::new();
    let mut roots = 0;
    let mut elements = 0;
    let b = doc.as_bytes();
    let mut i = 0;
    let check_amp = |s: &str| -> Result<(), String> {
        let mut rest = s;
        while let Some(p) = rest.find('&') {
            let tail = &rest[p..];
            let ok = ["&amp;", "&lt;", "&gt;", "&quot;", "&apos;"]
                .iter()
                .any(|e| tail.starts_with(e));
            if !ok {
                return Err(format!("bare '&' in {:?}", &tail[..tail.len().min(20)]));
            }
            rest = &tail[1..];
        }
        Ok(())
    };
    while i < b.len() {
        if b[i] == b'<' {
            let end = doc[i..].find('>').ok_or("unterminated tag")? + i;
            let tag = &doc[i + 1..end];
            if tag.contains('<') {
                return Err(format!("'<' inside tag {tag:?}"));
            }
            if let Some(decl) = tag.strip_prefix('?') {
                if i != 0 || !decl.ends_with('?') {
                    return Err("misplaced XML declaration".into());
                }
            } else if let Some(name) = tag.strip_prefix('/') {
                let open = stack.pop().ok_or(format!("close </{name}> without open"))?;
                if open != name.trim() {
                    return Err(format!("</{name}> closes <{open}>"));
                }
            } else {
                let self_closing = tag.ends_with('/');
                let body = tag.trim_end_matches('/');
                let name: String = body.chars().take_while(|c| !c.is_whitespace()).collect();
                if name.is_empty() {
                    return Err("empty tag name".into());
                }
                // Attributes: name="value" pairs with double quotes.
                let mut attrs = body[name.len()..].trim();
                while !attrs.is_empty() {
                    let eq = attrs
                        .find("=\"")
                        .ok_or(format!("bad attribute in <{name} {attrs}"))?;
                    let an = attrs[..eq].trim();
                    if an.is_empty() || an.contains(char::is_whitespace) {
                        return Err(format!("bad attribute name {an:?}"));
                    }
                    let vend = attrs[eq + 2..].find('"').ok_or("unterminated attribute")? + eq + 2;
                    check_amp(&attrs[eq + 2..vend])?;
                    attrs = attrs[vend + 1..].trim_start();
                }
                elements += 1;
                if stack.is_empty() {
                    roots += 1;
                    if name != "svg" {
                        return Err(format!("root element is <{name}>"));
                    }
                }
                if !self_closing {
                    stack.push(name);
                }
            }
            i = end + 1;
        } else {
            let end = doc[i..].find('<').map(|p| p + i).unwrap_or(b.len());
            let text = &doc[i..end];
            if stack.is_empty() && !text.trim().is_empty() {
                return Err(format!("text outside root: {text:?}"));
            }
            check_amp(text)?;
            i = end;
        }
    }
    if !stack.is_empty() {
        return Err(format!("unclosed elements {stack:?}"));
    }
    if roots != 1 {
        return Err(format!("{roots} root elements"));
    }
    Ok(elements)
}

/// All numbers inside the `d` attributes of paths and the `points` of polygons.
fn path_numbers(doc: &str) -> Vec<String> {
    let mut out = Vec::new();
    for key in [" d=\"", " points=\""] {
        let mut rest = doc;
        while let Some(p) = rest.find(key) {
            let s = &rest[p + key.len()..];
            let e = s.find('"').unwrap();
            out.extend(
                s[..e]
                    .split([' ', ',', 'M', 'L'])
                    .filter(|t| !t.is_empty())
                    .map(str::to_string),
            );
            rest = &s[e..];
        }
    }
    out
}

fn attr_values(doc: &str, name: &str) -> Vec<f64> {
    let key = format!(" {name}=\"");
    let mut out = Vec::new();
    let mut rest = doc;
    while let Some(p) = rest.find(&key) {
        let s = &rest[p + key.len()..];
        let e = s.find('"').unwrap();
        if let Ok(v) = s[..e].parse() {
            out.push(v);
        }
        rest = &s[e..];
    }
    out
}

#[test]
fn checker_rejects_broken_xml() {
    // The checker itself must be able to fail.
    assert!(check_xml("<svg><g></svg>").is_err());
    assert!(check_xml("<svg><text>a & b</text></svg>").is_err());
    assert!(check_xml("<svg x=1/>").is_err());
    assert!(check_xml("<svg/><svg/>").is_err());
    assert_eq!(
        check_xml("<?xml version=\"1.0\"?>\n<svg a=\"&amp;\"><g/></svg>\n"),
        Ok(2)
    );
}

#[test]
fn plot_with_hostile_data_is_well_formed() {
    let pts = vec![
        (0.0, 0.0),
        (1.0, 1.0),
        (f64::NAN, 2.0),
        (3.0, f64::INFINITY),
        (4.0, 4.0),
        (5.0, 5.0),
        (6.0, f64::NEG_INFINITY),
        (7.0, 3.0), // isolated point between non-finite ones
    ];
    let svg = Plot::new("Damping <mode 1> & \"2\"")
        .x_label("Q (kPa) & 'x'")
        .y_label("ζ (-)")
        .series(Series::line("a<b", pts))
        .series(Series::line("empty", Vec::new()))
        .series(Series::scatter("single", vec![(2.0, 2.0)]).markers(Marker::Diamond))
        .series(Series::line("", vec![(1e300, 1.0), (-1e300, 2.0)]))
        .hline(0.0, "ζ = 0")
        .hline(f64::NAN, "bad")
        .vline(2.5, "Q_f")
        .note("Damping ratio ζ > 0 is stable; NASTRAN g = -2ζ.")
        .to_svg(640, 420);
    let n = check_xml(&svg).unwrap_or_else(|e| panic!("{e}\n{svg}"));
    println!("well-formed, {n} elements, {} bytes", svg.len());
    assert!(svg.contains("Damping &lt;mode 1&gt; &amp; &quot;2&quot;"));
    assert!(svg.contains("Q (kPa) &amp; &apos;x&apos;"));
    assert!(svg.contains(">a&lt;b</text>"));
    for bad in ["NaN", "nan", "inf", "Infinity"] {
        assert!(!svg.contains(bad), "{bad} in output");
    }
    for t in path_numbers(&svg) {
        let v: f64 = t.parse().unwrap_or_else(|_| panic!("bad coordinate {t:?}"));
        assert!(v.is_finite() && v.abs() <= 1e6, "{t}");
    }
    // First series: the NaN and the two infinities break it into (0,1) (4,5) and (7).
    let first = svg.split("<path d=\"").nth(1).unwrap();
    let d = &first[..first.find('"').unwrap()];
    assert_eq!(d.matches('M').count(), 2, "{d}");
    assert_eq!(d.matches('L').count(), 2, "{d}");
}

#[test]
fn degenerate_plots_do_not_panic() {
    let cases = vec![
        Plot::new(""),
        Plot::new("one point").series(Series::line("p", vec![(3.0, 7.0)])),
        Plot::new("flat").series(Series::line("f", vec![(0.0, 2.0), (1.0, 2.0)])),
        Plot::new("zero").series(Series::line("z", vec![(0.0, 0.0), (0.0, 0.0)])),
        Plot::new("all nan").series(Series::line("n", vec![(f64::NAN, f64::NAN)])),
        Plot::new("tiny").series(Series::line("t", vec![(0.0, 1e-300), (1.0, 2e-300)])),
        Plot::new("huge").series(Series::line("h", vec![(0.0, -1e308), (1.0, 1e308)])),
        Plot::new("fixed bad")
            .x_range(f64::NAN, 1.0)
            .y_range(2.0, 2.0),
        Plot::new("reversed")
            .series(Series::line("r", vec![(0.0, 0.0), (10.0, 1.0)]))
            .x_range(10.0, 0.0),
    ];
    for p in cases {
        for (w, h) in [(640, 420), (0, 0), (60, 55)] {
            let svg = p.to_svg(w, h);
            check_xml(&svg).unwrap_or_else(|e| panic!("{e}\n{svg}"));
            assert!(!svg.contains("NaN") && !svg.contains("inf"));
        }
    }
}

#[test]
fn ticks_are_nice() {
    let t = nice_ticks(0.0, 37.3, 5);
    println!("nice_ticks(0, 37.3, 5) = {t:?}");
    assert_eq!(t, vec![0.0, 10.0, 20.0, 30.0]);
    let t = nice_ticks(0.0, 37.3, 8);
    println!("nice_ticks(0, 37.3, 8) = {t:?}");
    assert_eq!(t, vec![0.0, 5.0, 10.0, 15.0, 20.0, 25.0, 30.0, 35.0]);
    let t = nice_ticks(-0.013, 0.021, 5);
    println!("nice_ticks(-0.013, 0.021, 5) = {t:?}");
    assert_eq!(t, vec![-0.01, 0.0, 0.01, 0.02]);
    // Decimal ticks come out as the nearest doubles to the decimals (0.3, not 0.30000000000000004).
    let t = nice_ticks(0.0, 1.0, 10);
    println!("nice_ticks(0, 1, 10) = {t:?}");
    assert_eq!(t[3], 0.3);
    assert_eq!(t.len(), 11);
    let t = nice_ticks(1.2e5, 1.9e5, 4);
    println!("nice_ticks(1.2e5, 1.9e5, 4) = {t:?}");
    assert_eq!(t, vec![1.2e5, 1.4e5, 1.6e5, 1.8e5]);
    assert_eq!(nice_ticks(37.3, 0.0, 5), vec![0.0, 10.0, 20.0, 30.0]);
    assert_eq!(nice_ticks(2.0, 2.0, 5), vec![2.0]);
    assert!(nice_ticks(f64::NAN, 1.0, 5).is_empty());
    // Every step is 1, 2 or 5 x 10^n and the count stays near the target.
    for &(lo, hi) in &[
        (0.0, 1.0),
        (-3.7, 12.9),
        (1e-6, 7e-6),
        (250.0, 4000.0),
        (-1e9, 1e9),
    ] {
        for target in 2..10 {
            let t = nice_ticks(lo, hi, target);
            assert!(
                t.len() >= 2 && t.len() <= target + 2,
                "{lo} {hi} {target}: {t:?}"
            );
            let step = t[1] - t[0];
            let m = step / 10f64.powf(step.log10().floor());
            assert!(
                [1.0, 2.0, 5.0, 10.0].iter().any(|n| (m - n).abs() < 1e-6),
                "step {step}"
            );
        }
    }
}

#[test]
fn tick_labels_are_clean() {
    let svg = Plot::new("")
        .series(Series::line("", vec![(0.0, 0.0), (1.0, 0.3)]))
        .to_svg(500, 400);
    assert!(svg.contains(">0.3</text>") || svg.contains(">0.30</text>"));
    assert!(!svg.contains("0000000"), "float noise in labels");
    let svg = Plot::new("")
        .series(Series::line("", vec![(0.0, 1.2e5), (1.0, 1.9e5)]))
        .to_svg(500, 400);
    assert!(svg.contains(">1.2e5</text>"), "{svg}");
}

#[test]
fn legend_avoids_data() {
    // Data crowd the upper right; the legend must not sit there.
    let pts: Vec<(f64, f64)> = (0..50)
        .map(|i| (5.0 + 0.1 * i as f64, 9.0 + 0.02 * i as f64))
        .collect();
    let svg = Plot::new("legend")
        .series(Series::scatter("cluster", pts))
        .series(Series::line("frame", vec![(0.0, 0.0), (10.0, 10.0)]).dashed())
        .x_range(0.0, 10.0)
        .y_range(0.0, 10.0)
        .to_svg(600, 400);
    let i = svg.find("fill-opacity=\"0.9\"").expect("legend box");
    let tag_start = svg[..i].rfind("<rect").unwrap();
    let tag = &svg[tag_start..i];
    let x: f64 = attr_values(tag, "x")[0];
    let y: f64 = attr_values(tag, "y")[0];
    println!("legend box at ({x}, {y}) px");
    assert!(!(x > 300.0 && y < 150.0), "legend over the data cluster");
    let hidden = Plot::new("")
        .series(Series::line("a", vec![(0.0, 0.0), (1.0, 1.0)]))
        .legend(LegendPos::Hidden)
        .to_svg(300, 200);
    assert!(!hidden.contains("fill-opacity=\"0.9\""));
}

#[test]
fn figure_grid_checks_size_and_ids() {
    let mk = |i: usize| {
        Plot::new(format!("q{i}(t)"))
            .x_label("Time t (s)")
            .series(Series::line(
                format!("q{i}"),
                (0..200).map(|k| {
                    let t = k as f64 * 0.01;
                    (t, (-0.3 * t).exp() * (20.0 * t / i as f64).sin())
                }),
            ))
    };
    assert_eq!(
        Figure::grid(1, 2, vec![mk(1), mk(2), mk(3)]),
        Err(ReportError::GridTooSmall {
            rows: 1,
            cols: 2,
            plots: 3
        })
    );
    assert!(Figure::grid(0, 2, vec![]).is_err());
    let fig = Figure::grid(3, 1, vec![mk(1), mk(2), mk(3)])
        .unwrap()
        .title("Fig. 3");
    let svg = fig.to_svg(700, 800);
    check_xml(&svg).unwrap();
    for k in 0..3 {
        assert_eq!(svg.matches(&format!("id=\"p{k}-clip\"")).count(), 1);
    }
}

/// CIE L* of an sRGB colour.
fn lightness(c: [u8; 3]) -> f64 {
    let lin = |v: u8| {
        let v = f64::from(v) / 255.0;
        if v <= 0.04045 {
            v / 12.92
        } else {
            ((v + 0.055) / 1.055).powf(2.4)
        }
    };
    let y = 0.2126 * lin(c[0]) + 0.7152 * lin(c[1]) + 0.0722 * lin(c[2]);
    if y > 216.0 / 24389.0 {
        116.0 * y.cbrt() - 16.0
    } else {
        y * 24389.0 / 27.0
    }
}

#[test]
fn colour_map_is_perceptually_ordered() {
    // Lightness rises monotonically to the neutral centre and falls after it, and the
    // two ends are about equally light (a balanced diverging map). Sampled at 65 points
    // (twice the table resolution); tolerance 0.3 L* units for the 8-bit rounding.
    let n = 64;
    let l: Vec<f64> = (0..=n)
        .map(|k| lightness(diverging_color(k as f64 / n as f64)))
        .collect();
    println!("L*: ends {:.1} / {:.1}, centre {:.1}", l[0], l[n], l[n / 2]);
    for k in 0..n / 2 {
        assert!(
            l[k + 1] > l[k] - 0.3,
            "not rising at {k}: {} -> {}",
            l[k],
            l[k + 1]
        );
    }
    for k in n / 2..n {
        assert!(
            l[k + 1] < l[k] + 0.3,
            "not falling at {k}: {} -> {}",
            l[k],
            l[k + 1]
        );
    }
    assert!(l[n / 2] > l[0] + 30.0 && l[n / 2] > l[n] + 30.0);
    assert!((l[0] - l[n]).abs() < 8.0);
    // Blue at the low end, red at the high end, grey in the middle.
    let (lo, mid, hi) = (
        diverging_color(0.0),
        diverging_color(0.5),
        diverging_color(1.0),
    );
    assert!(lo[2] > lo[0] && hi[0] > hi[2]);
    assert!(mid[0] == mid[1] && mid[1] == mid[2]);
}

#[test]
fn field_plot_is_well_formed_and_validates() {
    // Sheared, tapered grid of a swept wing (chordwise i, spanwise j).
    let (x, y, v) = super::gallery::wing_cp(12, 8);
    let fp = FieldPlot::new("Cp", x.clone(), y.clone(), v.clone()).unwrap();
    let svg = fp.to_svg(700, 500);
    check_xml(&svg).unwrap();
    // 11 x 7 quads, one polygon each.
    assert_eq!(svg.matches("<polygon").count(), 77);
    let (lo, hi) = fp.resolved_range();
    assert_eq!(lo, -hi);
    // A non-finite value blanks exactly its four quads.
    let mut v2 = v.clone();
    v2[5][3] = f64::NAN;
    let svg = FieldPlot::new("", x.clone(), y.clone(), v2)
        .unwrap()
        .subdivide(2)
        .to_svg(700, 500);
    check_xml(&svg).unwrap();
    assert_eq!(svg.matches("<polygon").count(), (77 - 4) * 4);
    assert!(!svg.contains("NaN"));
    // Shape errors name the array and row.
    let mut ybad = y.clone();
    ybad[4].pop();
    assert_eq!(
        FieldPlot::new("", x.clone(), ybad, v.clone()).unwrap_err(),
        ReportError::ShapeMismatch {
            what: "FieldPlot y row 4".into(),
            expected: 8,
            found: 7
        }
    );
    assert!(FieldPlot::new(
        "",
        vec![vec![0.0; 3]],
        vec![vec![0.0; 3]],
        vec![vec![0.0; 3]]
    )
    .is_err());
    assert!(FieldPlot::new("", x.clone(), y.clone(), v.clone())
        .unwrap()
        .value_range(ValueRange::Fixed(1.0, 1.0))
        .is_err());
    // A constant field still renders.
    let flat = vec![vec![0.0; 8]; 12];
    let svg = FieldPlot::new("", x, y, flat).unwrap().to_svg(400, 300);
    check_xml(&svg).unwrap();
}

#[test]
fn field_plot_keeps_equal_aspect() {
    // A 2 x 1 rectangle must be drawn twice as wide as tall.
    let x = vec![vec![0.0, 0.0], vec![2.0, 2.0]];
    let y = vec![vec![0.0, 1.0], vec![0.0, 1.0]];
    let v = vec![vec![0.0, 1.0], vec![-1.0, 0.5]];
    let svg = FieldPlot::new("", x, y, v).unwrap().to_svg(800, 400);
    let p = svg.split("<polygon points=\"").nth(1).unwrap();
    let pts: Vec<f64> = p[..p.find('"').unwrap()]
        .split([' ', ','])
        .map(|t| t.parse().unwrap())
        .collect();
    let w = pts[2] - pts[0];
    let h = pts[5] - pts[3];
    println!("rectangle drawn {w:.1} x {:.1} px", -h);
    // Tolerance: 1 % (pixel rounding to 0.01 px on a ~200 px shape).
    assert!(((w / -h) - 2.0).abs() < 0.02, "{w} {h}");
}

/// Example output for visual inspection: `FLUTTER_REPORT_GALLERY=/tmp cargo test ... gallery`.
#[test]
fn gallery() {
    let Ok(dir) = std::env::var("FLUTTER_REPORT_GALLERY") else {
        return;
    };
    for (name, svg) in super::gallery::all() {
        std::fs::write(format!("{dir}/{name}.svg"), svg).unwrap();
    }
}
