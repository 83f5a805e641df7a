//! Example figures (synthetic data) for looking at the output; used by the `gallery` test.

use super::field::{FieldPlot, Grid};
use super::svg::{Figure, Marker, Plot, Series};

/// (file stem, SVG text) of one example of each kind.
pub(crate) fn all() -> Vec<(&'static str, String)> {
    // Damping of three roots against dynamic pressure; mode 2 crosses zero.
    let q: Vec<f64> = (0..=12).map(|k| 2.0 + 0.5 * k as f64).collect();
    let z1: Vec<(f64, f64)> = q.iter().map(|&q| (q, 0.012 + 0.0015 * q)).collect();
    let z2: Vec<(f64, f64)> = q.iter().map(|&q| (q, 0.03 - 0.0008 * q * q)).collect();
    let z3: Vec<(f64, f64)> = q
        .iter()
        .map(|&q| (q, 0.02 + 0.003 * q - 0.0002 * q * q))
        .collect();
    let tunnel = vec![(4.0, 0.018), (5.5, 0.008), (6.5, -0.002)];
    let damping = Plot::new("AGARD 445.6 (weakened), M = 0.96: damping of the aeroelastic roots")
        .x_label("Dynamic pressure Q (kPa)")
        .y_label("Damping ratio ζ (-)")
        .series(Series::line("mode 1 (bending)", z1.clone()).markers(Marker::Circle))
        .series(Series::line("mode 2 (torsion)", z2.clone()).markers(Marker::Square))
        .series(
            Series::line("mode 3", z3)
                .dashed()
                .markers(Marker::Triangle),
        )
        .series(
            Series::scatter("wind tunnel", tunnel)
                .markers(Marker::OpenCircle)
                .color("#000000"),
        )
        .hline(0.0, "ζ = 0 (neutral)")
        .vline(6.12, "Q_f = 6.12 kPa")
        .note(super::DAMPING_CONVENTION_NOTE);

    // Three time histories stacked, as in the seed paper's Fig. 3.
    let t: Vec<f64> = (0..600).map(|k| k as f64 * 0.002).collect();
    let hist = |w: f64, s: f64, a: f64| -> Vec<(f64, f64)> {
        t.iter()
            .map(|&t| (t, a * (s * t).exp() * (w * t).sin()))
            .collect()
    };
    let p = |title: &str, s: Vec<(f64, f64)>, fit: Vec<(f64, f64)>| {
        Plot::new(title)
            .x_label("Time t (s)")
            .y_label("q (-)")
            .series(Series::line("XTRAN3S-type run", s))
            .series(
                Series::line("fitted damped sine", fit)
                    .dashed()
                    .color("#d62728"),
            )
    };
    let fig3 = Figure::grid(
        3,
        1,
        vec![
            p(
                "Q = 4.0 kPa (stable)",
                hist(60.0, -1.5, 1.0),
                hist(60.0, -1.5, 1.0),
            ),
            p(
                "Q = 6.1 kPa (near neutral)",
                hist(62.0, -0.02, 1.0),
                hist(62.0, 0.0, 1.0),
            ),
            p(
                "Q = 7.5 kPa (unstable)",
                hist(64.0, 0.9, 0.4),
                hist(64.0, 0.9, 0.4),
            ),
        ],
    )
    .expect("3 plots fit 3 x 1")
    .title("Generalized coordinate q1(t) at three dynamic pressures")
    .note("Dashed: matrix-pencil fit. Damping ratio ζ > 0 is stable.");

    // Damping and frequency per mode in a 2 x 2 grid.
    let f1: Vec<(f64, f64)> = q.iter().map(|&q| (q, 9.6 + 0.05 * q)).collect();
    let f2: Vec<(f64, f64)> = q.iter().map(|&q| (q, 38.2 - 0.9 * q)).collect();
    let mut z2_nan = z2.clone();
    z2_nan[5].1 = f64::NAN; // a failed identification shows as a gap
    let per_mode = Figure::grid(
        2,
        2,
        vec![
            Plot::new("Mode 1: damping")
                .x_label("Q (kPa)")
                .y_label("ζ (-)")
                .series(Series::line("", z1).markers(Marker::Circle))
                .hline(0.0, ""),
            Plot::new("Mode 1: frequency")
                .x_label("Q (kPa)")
                .y_label("f (Hz)")
                .series(Series::line("", f1).markers(Marker::Circle)),
            Plot::new("Mode 2: damping")
                .x_label("Q (kPa)")
                .y_label("ζ (-)")
                .series(
                    Series::line("", z2_nan)
                        .markers(Marker::Square)
                        .color("#ff7f0e"),
                )
                .hline(0.0, ""),
            Plot::new("Mode 2: frequency")
                .x_label("Q (kPa)")
                .y_label("f (Hz)")
                .series(
                    Series::line("", f2)
                        .markers(Marker::Square)
                        .color("#ff7f0e"),
                ),
        ],
    )
    .expect("4 plots fit 2 x 2")
    .title("Per-mode damping and frequency, M = 0.96")
    .note("Gap at Q = 4.5 kPa: identification failed (non-finite). ζ > 0 stable.");

    // Upper-surface Cp on a swept, tapered wing.
    let (x, y, v) = wing_cp(30, 16);
    let field = FieldPlot::new("Upper-surface Cp, M = 0.96, α = 0°", x, y, v)
        .expect("consistent grid")
        .x_label("x (m)")
        .y_label("y (m)")
        .colorbar_label("Cp (-)")
        .mesh(true)
        .note("Colour range symmetric about Cp = 0; blue = suction.");

    vec![
        ("damping", damping.to_svg(760, 480)),
        ("fig3_time_histories", fig3.to_svg(720, 820)),
        ("per_mode", per_mode.to_svg(900, 640)),
        ("wing_cp", field.to_svg(820, 560)),
    ]
}

/// Synthetic upper-surface Cp on an AGARD-445.6-like planform (root chord 0.559 m, tip
/// 0.368 m, semispan 0.762 m, quarter-chord sweep about 45 degrees).
pub(crate) fn wing_cp(ni: usize, nj: usize) -> (Grid, Grid, Grid) {
    let (root, tip, span) = (0.559, 0.368, 0.762);
    let le_sweep = 46.3f64.to_radians().tan();
    let mut x = vec![vec![0.0; nj]; ni];
    let mut y = vec![vec![0.0; nj]; ni];
    let mut v = vec![vec![0.0; nj]; ni];
    for i in 0..ni {
        let xi = 0.5 * (1.0 - (std::f64::consts::PI * i as f64 / (ni - 1) as f64).cos());
        for j in 0..nj {
            let eta = j as f64 / (nj - 1) as f64;
            let c = root + (tip - root) * eta;
            x[i][j] = le_sweep * span * eta + xi * c;
            y[i][j] = span * eta;
            let shock = 0.45 + 0.2 * eta;
            v[i][j] = -0.9 * (-(xi / 0.06)).exp() - 0.45 * (1.0 - 0.4 * eta)
                + 0.55 / (1.0 + (-(xi - shock) / 0.025).exp())
                + 0.25 * xi * xi;
        }
    }
    (x, y, v)
}
