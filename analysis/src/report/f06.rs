//! The `FLUTTER  SUMMARY` block of a NASTRAN F06 file, so that existing F06 readers and
//! engineers used to SOL 145 output can read our results.
//!
//! The layout reproduces MSC/NX Nastran's printout column for column (checked against
//! real MSC.Nastran 2005 F06 files):
//!
//! - [`SummaryLayout::PerRowDensityMach`] (MSC's PKNL layout, default): one block per
//!   root ("POINT = n"), every row carries its own density and Mach number. Row format
//!   `F9.4, 1P,E18.5, 7E14.5` (125 columns).
//! - [`SummaryLayout::FixedMachDensity`] (classic PK layout): Mach number and density
//!   ratio in the block header, rows `1X,5X,F8.4, 5X,1X,1P,E14.7, 5(3X,1X,E14.7)`
//!   (124 columns).
//!
//! # Damping sign convention
//!
//! The `DAMPING` column is NASTRAN's g, the structural damping that would have to be
//! added to make the root neutral: g = 2 Re(p) / Im(p). **Negative g is stable, positive
//! g is unstable**; flutter is where g crosses zero upwards. Our inputs carry the
//! critical-damping ratio ζ (positive = decaying) and are converted with the usual
//! small-damping relation g = -2 ζ. (For a root p = ω_n(-ζ ± i√(1-ζ²)) the exact value is
//! g = -2ζ/√(1-ζ²); the two differ by less than 0.5 % for |ζ| < 0.1 and agree at the
//! flutter crossing ζ = 0.) When no eigenvalue is supplied it is formed the NASTRAN way
//! from g and f: p = 2πf (g/2 + i), so the printed columns are mutually consistent.
//!
//! Units are SI throughout (NASTRAN prints whatever the model uses): density kg/m³,
//! velocity m/s, frequency Hz (the damped frequency Im(p)/2π), eigenvalue rad/s. KFREQ is
//! the reduced frequency k = ω b / V with b the reference semichord (NASTRAN's c̄/2).

use std::fmt::Write as _;

/// One row: one velocity (or density) point of one aeroelastic root.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FlutterRow {
    /// Reduced frequency k = ω b / V (b = reference semichord), dimensionless.
    pub reduced_frequency: f64,
    /// Free-stream density, kg/m³.
    pub density_kg_m3: f64,
    /// Free-stream Mach number.
    pub mach: f64,
    /// Free-stream velocity, m/s.
    pub velocity_m_s: f64,
    /// Critical-damping ratio ζ of the root; positive = decaying (stable).
    pub damping_ratio: f64,
    /// Damped frequency of the root, Hz.
    pub frequency_hz: f64,
    /// Complex eigenvalue p = (Re, Im) in rad/s, if known; otherwise formed from g and f.
    pub eigenvalue_rad_s: Option<(f64, f64)>,
}

impl FlutterRow {
    /// NASTRAN damping g = -2 ζ (negative = stable).
    pub fn nastran_g(&self) -> f64 {
        -2.0 * self.damping_ratio
    }

    /// The eigenvalue printed: the given one, or p = 2πf (g/2 + i).
    pub fn eigenvalue(&self) -> (f64, f64) {
        self.eigenvalue_rad_s.unwrap_or_else(|| {
            let w = 2.0 * std::f64::consts::PI * self.frequency_hz;
            (0.5 * w * self.nastran_g(), w)
        })
    }

    /// 1/k as NASTRAN prints it: 1.0E+25 for k = 0.
    pub fn inverse_k(&self) -> f64 {
        if self.reduced_frequency == 0.0 {
            1.0e25
        } else {
            1.0 / self.reduced_frequency
        }
    }
}

/// One aeroelastic root (NASTRAN "POINT"): its rows, usually by increasing velocity or
/// density.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct FlutterPoint {
    /// The rows of this root.
    pub rows: Vec<FlutterRow>,
}

/// XY/XZ symmetry flag of the aerodynamic model, as NASTRAN prints it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Symmetry {
    /// No symmetry plane (full model).
    #[default]
    Asymmetric,
    /// Symmetric about the plane.
    Symmetric,
    /// Antisymmetric about the plane.
    Antisymmetric,
}

impl Symmetry {
    fn text(self) -> &'static str {
        match self {
            Symmetry::Asymmetric => "ASYMMETRIC",
            Symmetry::Symmetric => "SYMMETRIC",
            Symmetry::Antisymmetric => "ANTISYMMETRIC",
        }
    }
}

/// Which NASTRAN table layout to print.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SummaryLayout {
    /// MSC's PKNL layout: density and Mach in every row.
    PerRowDensityMach,
    /// Classic PK layout: one Mach number and density ratio (ρ/ρ_ref) per block, given
    /// here; the rows' own density and Mach are not printed.
    FixedMachDensity {
        /// Mach number printed in the block header.
        mach: f64,
        /// Density ratio ρ/ρ_ref printed in the block header.
        density_ratio: f64,
    },
}

/// Everything needed to print a flutter summary.
#[derive(Debug, Clone, PartialEq)]
pub struct FlutterSummary {
    /// Job title printed on the first line (free text).
    pub title: String,
    /// Configuration name (the case name); whitespace is printed as '_' in the
    /// `CONFIGURATION =` field so that F06 readers splitting on blanks keep it whole.
    pub configuration: String,
    /// XY-symmetry flag.
    pub xy_symmetry: Symmetry,
    /// XZ-symmetry flag.
    pub xz_symmetry: Symmetry,
    /// Method label, at most 4 characters in NASTRAN ("PK", "PKNL").
    pub method: String,
    /// Table layout.
    pub layout: SummaryLayout,
    /// The roots, printed as POINT = 1, 2, ...
    pub points: Vec<FlutterPoint>,
    /// NASTRAN subcase number: when given, every POINT block starts on a page whose
    /// header carries `SUBCASE n` from column 110, as real F06 pages do, so that F06
    /// readers (pyNastran's `make_flutter_response`) keep the summaries of a file that
    /// holds several (one per Mach number and method) apart.
    pub subcase: Option<usize>,
}

impl FlutterSummary {
    /// Summary in the per-row density/Mach layout with method "PKNL", no symmetry.
    pub fn new(title: impl Into<String>, configuration: impl Into<String>) -> Self {
        FlutterSummary {
            title: title.into(),
            configuration: configuration.into(),
            xy_symmetry: Symmetry::Asymmetric,
            xz_symmetry: Symmetry::Asymmetric,
            method: "PKNL".into(),
            layout: SummaryLayout::PerRowDensityMach,
            points: Vec::new(),
            subcase: None,
        }
    }

    /// Print the summary as F06 text (lines end with '\n', first column is the
    /// FORTRAN carriage-control character as in a real F06).
    pub fn to_f06(&self) -> String {
        let mut out = String::new();
        let title = one_line(&self.title);
        let config = one_line(&self.configuration);
        let _ = writeln!(out, "1    {title}");
        let _ = writeln!(out, "     CONFIGURATION NAME: {config}");
        let _ = writeln!(
            out,
            "     DAMPING = G = -2 * ZETA (ZETA = CRITICAL DAMPING RATIO): NEGATIVE = STABLE, POSITIVE = UNSTABLE."
        );
        let _ = writeln!(
            out,
            "     UNITS: DENSITY KG/M**3, VELOCITY M/S, FREQUENCY HZ, COMPLEX EIGENVALUE RAD/S; KFREQ = OMEGA*B/V, B = REF. SEMICHORD."
        );
        let token: String = config
            .chars()
            .map(|c| if c.is_whitespace() { '_' } else { c })
            .collect();
        let token = if token.is_empty() {
            "UNNAMED".to_string()
        } else {
            token
        };
        let method: String = one_line(&self.method).chars().take(4).collect();
        for (n, point) in self.points.iter().enumerate() {
            if let Some(sc) = self.subcase {
                // Page header: title in columns 2-105, SUBCASE from column 110.
                let head: String = format!("1    {title}").chars().take(105).collect();
                let _ = writeln!(out, "{head:<109}SUBCASE {sc}");
            }
            out.push_str(
                "0                                                       FLUTTER  SUMMARY\n",
            );
            let _ = writeln!(
                out,
                "                         CONFIGURATION = {:<8}     XY-SYMMETRY = {:<10}     XZ-SYMMETRY = {}",
                token,
                self.xy_symmetry.text(),
                self.xz_symmetry.text()
            );
            match self.layout {
                SummaryLayout::PerRowDensityMach => {
                    let _ = writeln!(
                        out,
                        "       POINT = {}     METHOD = {method}",
                        fort_i(n + 1, 4)
                    );
                    out.push_str("\n\n");
                    out.push_str(PKNL_HEADER);
                    out.push('\n');
                    for r in &point.rows {
                        out.push_str(&pknl_row(r));
                        out.push('\n');
                    }
                    // A blank line ends the block (readers stop a block's rows there).
                    out.push('\n');
                }
                SummaryLayout::FixedMachDensity {
                    mach,
                    density_ratio,
                } => {
                    let _ = writeln!(
                        out,
                        "       POINT = {}     MACH NUMBER = {}     DENSITY RATIO = {}     METHOD = {method}",
                        fort_i(n + 1, 4),
                        fort_f(mach, 7, 4),
                        fort_e(density_ratio, 11, 4)
                    );
                    out.push_str("\n\n");
                    out.push_str(PK_HEADER);
                    out.push('\n');
                    for r in &point.rows {
                        out.push_str(&pk_row(r));
                        out.push('\n');
                    }
                    out.push('\n');
                }
            }
        }
        out
    }
}

/// Column header of the per-row density/Mach (PKNL) layout, exactly as MSC prints it.
pub const PKNL_HEADER: &str = "    KFREQ          1./KFREQ       DENSITY     MACH NO.      VELOCITY       DAMPING     FREQUENCY      COMPLEX   EIGENVALUE";

/// Column header of the classic PK layout, exactly as MSC prints it.
pub const PK_HEADER: &str = "       KFREQ            1./KFREQ         VELOCITY            DAMPING         FREQUENCY            COMPLEX   EIGENVALUE";

/// One row in the PKNL layout: `F9.4, 1P,E18.5, 7E14.5`.
pub fn pknl_row(r: &FlutterRow) -> String {
    let (re, im) = r.eigenvalue();
    let mut s = fort_f(r.reduced_frequency, 9, 4);
    s.push_str(&fort_e(r.inverse_k(), 18, 5));
    for v in [
        r.density_kg_m3,
        r.mach,
        r.velocity_m_s,
        r.nastran_g(),
        r.frequency_hz,
        re,
        im,
    ] {
        s.push_str(&fort_e(v, 14, 5));
    }
    s
}

/// One row in the classic PK layout: `1X,5X,F8.4, 5X,1X,1P,E14.7, 5(3X,1X,E14.7)`.
pub fn pk_row(r: &FlutterRow) -> String {
    let (re, im) = r.eigenvalue();
    let mut s = String::from("      ");
    s.push_str(&fort_f(r.reduced_frequency, 8, 4));
    s.push_str(&fort_e(r.inverse_k(), 20, 7));
    for v in [r.velocity_m_s, r.nastran_g(), r.frequency_hz, re, im] {
        s.push_str(&fort_e(v, 18, 7));
    }
    s
}

/// One line of free text: control characters blanked, and the word SUBCASE (which
/// F06 readers take as a page header's subcase field) written as SUB-CASE.
fn one_line(s: &str) -> String {
    s.chars()
        .map(|c| if c.is_control() { ' ' } else { c })
        .collect::<String>()
        .trim()
        .replace("SUBCASE", "SUB-CASE")
}

/// Right-justify `s` in `width` columns; FORTRAN fills a field that overflows with '*'.
fn fit(s: String, width: usize) -> String {
    let n = s.chars().count();
    if n > width {
        "*".repeat(width)
    } else {
        format!("{}{s}", " ".repeat(width - n))
    }
}

/// FORTRAN `Iw`.
fn fort_i(v: usize, width: usize) -> String {
    fit(v.to_string(), width)
}

/// FORTRAN `Fw.d` (no leading-zero suppression, as NASTRAN prints "0.0561").
pub fn fort_f(v: f64, width: usize, decimals: usize) -> String {
    if !v.is_finite() {
        return fit(nonfinite(v), width);
    }
    let mut s = format!("{v:.decimals$}");
    if s.starts_with('-') && s[1..].chars().all(|c| c == '0' || c == '.') {
        s.remove(0); // no "-0.0000"
    }
    fit(s, width)
}

/// FORTRAN `1P,Ew.d`: one digit before the point, `d` after, exponent "E+dd", or "+ddd"
/// without the E when |exponent| >= 100.
pub fn fort_e(v: f64, width: usize, decimals: usize) -> String {
    if !v.is_finite() {
        return fit(nonfinite(v), width);
    }
    // Rust rounds the mantissa correctly, carrying into the exponent (9.999996 -> 1.00000e1).
    let s = format!("{:.decimals$e}", if v == 0.0 { 0.0 } else { v });
    let (mant, exp) = s.split_once('e').unwrap_or((s.as_str(), "0"));
    let exp: i32 = exp.parse().unwrap_or(0);
    let sign = if exp < 0 { '-' } else { '+' };
    let e = if exp.abs() >= 100 {
        format!("{sign}{:03}", exp.abs())
    } else {
        format!("E{sign}{:02}", exp.abs())
    };
    fit(format!("{mant}{e}"), width)
}

fn nonfinite(v: f64) -> String {
    if v.is_nan() {
        "NaN".into()
    } else if v > 0.0 {
        "Inf".into()
    } else {
        "-Inf".into()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Column end positions of the whitespace-separated fields of a line.
    fn field_ends(line: &str) -> Vec<usize> {
        let b = line.as_bytes();
        (0..b.len())
            .filter(|&i| b[i] != b' ' && (i + 1 == b.len() || b[i + 1] == b' '))
            .map(|i| i + 1)
            .collect()
    }

    #[test]
    fn fortran_e_edit_descriptor() {
        assert_eq!(fort_e(17.8145, 18, 5), "       1.78145E+01");
        assert_eq!(fort_e(-4.33904, 14, 5), "  -4.33904E+00");
        assert_eq!(fort_e(0.0, 14, 5), "   0.00000E+00");
        assert_eq!(fort_e(-0.0, 14, 5), "   0.00000E+00");
        assert_eq!(fort_e(1.0e25, 14, 5), "   1.00000E+25");
        // Rounding carries into the exponent.
        assert_eq!(fort_e(9.999996, 14, 5), "   1.00000E+01");
        // Three-digit exponents drop the E, as FORTRAN does.
        assert_eq!(fort_e(1.5e-120, 14, 5), "   1.50000-120");
        assert_eq!(fort_e(f64::NAN, 14, 5), "           NaN");
        assert_eq!(fort_e(f64::NEG_INFINITY, 14, 5), "          -Inf");
        assert_eq!(fort_f(0.0561, 9, 4), "   0.0561");
        assert_eq!(fort_f(-0.00001, 9, 4), "   0.0000");
        assert_eq!(fort_f(12345.6, 8, 4), "********");
    }

    /// A row of the MSC.Nastran 2005 PKNL flutter summary of pyNastran's model
    /// `0012_flutter.f06` (POINT = 2, first row), rebuilt from its printed values:
    /// the output must match the real F06 line character for character.
    #[test]
    fn pknl_row_matches_real_msc_output() {
        let row = FlutterRow {
            reduced_frequency: 1.0 / 4.61383,
            density_kg_m3: 1.79037e-2,
            mach: 0.5,
            velocity_m_s: 152.383,
            damping_ratio: 5.20488e-3 / 2.0,
            frequency_hz: 10.5129,
            eigenvalue_rad_s: Some((-1.71903e-1, 66.0547)),
        };
        let expected = "   0.2167       4.61383E+00   1.79037E-02   5.00000E-01   1.52383E+02  -5.20488E-03   1.05129E+01  -1.71903E-01   6.60547E+01";
        let got = pknl_row(&row);
        println!("{got}");
        assert_eq!(got, expected);
        // Header and data columns end where MSC's do.
        assert_eq!(field_ends(&got), vec![9, 27, 41, 55, 69, 83, 97, 111, 125]);
    }

    /// Same for the classic PK layout, from pyNastran's `bah_plane.f06` (BAH wing,
    /// POINT = 6, first row).
    #[test]
    fn pk_row_matches_real_msc_output() {
        let row = FlutterRow {
            reduced_frequency: 1.0 / 0.26717001,
            density_kg_m3: 1.225,
            mach: 0.2,
            velocity_m_s: 30.0,
            damping_ratio: 4.5715794e-3 / 2.0,
            frequency_hz: 8.9355984,
            eigenvalue_rad_s: Some((-1.2833343e-1, 56.144024)),
        };
        let expected = "        3.7429       2.6717001E-01     3.0000000E+01    -4.5715794E-03     8.9355984E+00    -1.2833343E-01     5.6144024E+01";
        assert_eq!(pk_row(&row), expected);
    }

    /// With no eigenvalue given, p = 2 pi f (g/2 + i) must reproduce NASTRAN's own
    /// eigenvalue columns. Reference: the real rows above (and POINT = 1 of
    /// 0012_flutter.f06: g = -4.33904, f = 2.87786 Hz -> p = -39.2295 + 18.0821i).
    /// Tolerance: half a unit in the 6th printed digit, plus the g/f rounding (1e-5 rel).
    #[test]
    fn derived_eigenvalue_matches_nastran() {
        for (g, f, re, im) in [
            (-4.33904, 2.87786, -39.2295, 18.0821),
            (-5.20488e-3, 10.5129, -1.71903e-1, 66.0547),
            (-4.5715794e-3, 8.9355984, -1.2833343e-1, 56.144024),
            (1.44985e-1, 6.10296, 2.77981, 38.3460),
        ] {
            let row = FlutterRow {
                reduced_frequency: 0.1,
                density_kg_m3: 1.0,
                mach: 0.5,
                velocity_m_s: 100.0,
                damping_ratio: -g / 2.0,
                frequency_hz: f,
                eigenvalue_rad_s: None,
            };
            let (pr, pi) = row.eigenvalue();
            println!("g={g} f={f}: p = {pr:.6} + {pi:.6}i (NASTRAN {re} + {im}i)");
            assert!(((pr - re) / re).abs() < 2e-5, "{pr} vs {re}");
            assert!(((pi - im) / im).abs() < 2e-5, "{pi} vs {im}");
        }
    }

    #[test]
    fn summary_blocks_line_up() {
        let mut s = FlutterSummary::new("AGARD 445.6 weakened, M = 0.96", "agard 445.6");
        let mut rows = Vec::new();
        for k in 0..5 {
            let v = 250.0 + 10.0 * k as f64;
            rows.push(FlutterRow {
                reduced_frequency: if k == 0 { 0.0 } else { 0.05 * k as f64 },
                density_kg_m3: 0.06 + 0.01 * k as f64,
                mach: 0.96,
                velocity_m_s: v,
                damping_ratio: 0.02 - 0.006 * k as f64,
                frequency_hz: 14.0 - 0.3 * k as f64,
                eigenvalue_rad_s: if k == 3 { Some((f64::NAN, 1.0)) } else { None },
            });
        }
        s.points.push(FlutterPoint { rows: rows.clone() });
        s.points.push(FlutterPoint { rows });
        let txt = s.to_f06();
        println!("{txt}");
        assert_eq!(txt.matches("FLUTTER  SUMMARY").count(), 2);
        assert!(txt.contains("       POINT =    2     METHOD = PKNL\n"));
        assert!(txt.contains(
            "CONFIGURATION = agard_445.6     XY-SYMMETRY = ASYMMETRIC     XZ-SYMMETRY = ASYMMETRIC"
        ));
        assert!(txt.contains("NEGATIVE = STABLE"));
        let data: Vec<&str> = txt
            .lines()
            .filter(|l| l.starts_with("   0.") || l.starts_with("   ***"))
            .collect();
        assert_eq!(data.len(), 10);
        for l in &data {
            assert_eq!(l.len(), 125, "{l}");
            assert_eq!(
                field_ends(l),
                vec![9, 27, 41, 55, 69, 83, 97, 111, 125],
                "{l}"
            );
        }
        // k = 0 prints 1./KFREQ = 1.0E+25, as NASTRAN does.
        assert!(data[0].starts_with("   0.0000       1.00000E+25"));
        // zeta = 0.02 -> g = -0.04 (stable, negative).
        assert_eq!(&data[0][69..83], "  -4.00000E-02");
        // zeta = -0.004 -> g = +0.008 (unstable, positive).
        assert_eq!(&data[4][69..83], "   8.00000E-03");

        let pk = FlutterSummary {
            layout: SummaryLayout::FixedMachDensity {
                mach: 0.2,
                density_ratio: 1.0,
            },
            method: "PK".into(),
            ..s
        };
        let paged = FlutterSummary {
            subcase: Some(3),
            title: "M 0.5 DLM P-K, SUBCASE in a title".into(),
            ..pk.clone()
        };
        let txt = paged.to_f06();
        // One page header per POINT, SUBCASE from column 110 (index 109) as pyNastran
        // expects, the word in free text renamed, a blank line closing each block.
        let heads: Vec<&str> = txt.lines().filter(|l| l.contains("SUBCASE")).collect();
        assert_eq!(heads.len(), 2, "{txt}");
        for h in heads {
            assert_eq!(h.find("SUBCASE"), Some(109), "{h}");
            assert!(h.ends_with("SUBCASE 3") && h.contains("SUB-CASE in a title"));
        }
        assert_eq!(txt.matches("\n\n1    ").count(), 1, "{txt}");
        let txt = pk.to_f06();
        assert!(txt.contains(
            "       POINT =    1     MACH NUMBER =  0.2000     DENSITY RATIO =  1.0000E+00     METHOD = PK\n"
        ));
        for l in txt.lines().filter(|l| l.starts_with("        0.")) {
            assert_eq!(l.len(), 124, "{l}");
        }
    }
}
