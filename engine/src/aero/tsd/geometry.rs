//! Wing surface geometry in grid units: the rigid part of the tangency condition.
//!
//! Each wing cell (chordwise cell i between faces xi_lo and xi_hi, spanwise cell j)
//! gets the cell-averaged streamwise slope of the upper and lower surface,
//! dz/dx = [zeta(xi_hi) - zeta(xi_lo)] / [c (xi_hi - xi_lo)], where the section
//! ordinates scale with the local chord c. Cell averages stay finite at a round nose
//! (NACA sqrt(x) thickness) and make the mass flux through each cell exact. The
//! geometric angle of attack and the twist add -(alpha + twist) (radians) to both
//! surfaces (nose up positive, small-angle).

use flutter_proto::case::Section;

/// Upper and lower ordinates of a section, fractions of the local chord, at x/c.
pub fn ordinates(section: &Section, x: f64) -> (f64, f64) {
    let x = x.clamp(0.0, 1.0);
    match section {
        Section::ParabolicArc { thickness_ratio } => {
            let t = 2.0 * thickness_ratio * x * (1.0 - x);
            (t, -t)
        }
        Section::Naca4 {
            max_camber,
            camber_position,
            thickness_ratio,
            ..
        } => {
            let t = 5.0
                * thickness_ratio
                * (0.2969 * x.sqrt() - 0.1260 * x - 0.3516 * x * x + 0.2843 * x.powi(3)
                    - 0.1015 * x.powi(4));
            let (m, p) = (*max_camber, *camber_position);
            let zc = if m <= 0.0 || p <= 0.0 {
                0.0
            } else if x < p {
                m / (p * p) * (2.0 * p * x - x * x)
            } else {
                m / ((1.0 - p) * (1.0 - p)) * ((1.0 - 2.0 * p) + 2.0 * p * x - x * x)
            };
            (zc + t, zc - t)
        }
        Section::Table { half_thickness, .. } => {
            let t = interp(half_thickness, x);
            (t, -t)
        }
    }
}

fn interp(pts: &[(f64, f64)], x: f64) -> f64 {
    if pts.is_empty() {
        return 0.0;
    }
    if x <= pts[0].0 {
        return pts[0].1;
    }
    for w in pts.windows(2) {
        if x <= w[1].0 {
            let s = (x - w[0].0) / (w[1].0 - w[0].0);
            return w[0].1 + s * (w[1].1 - w[0].1);
        }
    }
    pts[pts.len() - 1].1
}

/// Cell-averaged slopes (upper, lower), dz/dx, of the section between chord fractions
/// `lo` and `hi` (the section alone, no incidence).
pub fn cell_slopes(section: &Section, lo: f64, hi: f64) -> (f64, f64) {
    let (u0, l0) = ordinates(section, lo);
    let (u1, l1) = ordinates(section, hi);
    ((u1 - u0) / (hi - lo), (l1 - l0) / (hi - lo))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn section_ordinates_and_slopes() {
        let s = Section::ParabolicArc {
            thickness_ratio: 0.1,
        };
        let (u, l) = ordinates(&s, 0.5);
        assert!((u - 0.05).abs() < 1e-15 && (l + 0.05).abs() < 1e-15);
        // Cell average of a quadratic's slope is its midpoint slope, exactly.
        let (su, sl) = cell_slopes(&s, 0.2, 0.3);
        assert!((su - 0.2 * (1.0 - 2.0 * 0.25)).abs() < 1e-12 && (sl + su).abs() < 1e-15);
        let n = Section::Naca4 {
            code: "2412".into(),
            max_camber: 0.02,
            camber_position: 0.4,
            thickness_ratio: 0.12,
        };
        // NACA 0012 half thickness at x = 0.3 is 0.060 (published table: 6.002 %).
        let n0 = Section::Naca4 {
            code: "0012".into(),
            max_camber: 0.0,
            camber_position: 0.0,
            thickness_ratio: 0.12,
        };
        assert!((ordinates(&n0, 0.3).0 - 0.06002).abs() < 2e-5);
        // Camber line peaks at p with value m.
        let (u, l) = ordinates(&n, 0.4);
        assert!((0.5 * (u + l) - 0.02).abs() < 1e-12);
        let t = Section::Table {
            file: "t".into(),
            half_thickness: vec![(0.0, 0.0), (0.5, 0.05), (1.0, 0.0)],
        };
        assert!((ordinates(&t, 0.25).0 - 0.025).abs() < 1e-15);
    }
}
