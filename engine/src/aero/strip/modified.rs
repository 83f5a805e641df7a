//! Modified strip theory (seed paper Fig. 2): the per-strip [`SectionCorrection`]s
//! from section data of a nonlinear static rigid solution (lift slope and centre of
//! pressure per spanwise station), interpolated to the strip centres.

use super::SectionCorrection;

/// Section lift slope and centre of pressure at one spanwise wing station.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SectionSlope {
    /// Span station, m.
    pub y_m: f64,
    /// dc_n/dalpha, per radian.
    pub lift_slope_per_rad: f64,
    /// Centre of pressure of the lift increment, fraction of the local chord.
    pub centre_of_pressure_chord_fraction: f64,
}

/// Linear interpolation of the section data (`slopes`, ordered by `y_m`, not empty)
/// at the strip centres `ys`, m (held constant beyond the first and last station).
pub fn corrections_at(slopes: &[SectionSlope], ys: &[f64]) -> Vec<SectionCorrection> {
    ys.iter()
        .map(|&y| {
            let k = slopes.partition_point(|s| s.y_m < y);
            let (a, b) = if k == 0 {
                (slopes[0], slopes[0])
            } else if k >= slopes.len() {
                (slopes[slopes.len() - 1], slopes[slopes.len() - 1])
            } else {
                (slopes[k - 1], slopes[k])
            };
            let t = if b.y_m > a.y_m {
                (y - a.y_m) / (b.y_m - a.y_m)
            } else {
                0.0
            };
            SectionCorrection {
                lift_slope_per_rad: a.lift_slope_per_rad
                    + t * (b.lift_slope_per_rad - a.lift_slope_per_rad),
                centre_of_pressure_chord_fraction: a.centre_of_pressure_chord_fraction
                    + t * (b.centre_of_pressure_chord_fraction
                        - a.centre_of_pressure_chord_fraction),
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Interpolation of section data: exact at stations, linear between, held beyond.
    #[test]
    fn corrections_interpolate_linearly() {
        let s = |y: f64, a: f64, x: f64| SectionSlope {
            y_m: y,
            lift_slope_per_rad: a,
            centre_of_pressure_chord_fraction: x,
        };
        let slopes = [s(0.0, 6.0, 0.25), s(1.0, 5.0, 0.30), s(2.0, 3.0, 0.40)];
        let c = corrections_at(&slopes, &[-1.0, 0.0, 0.5, 1.5, 2.0, 3.0]);
        let want = [
            (6.0, 0.25),
            (6.0, 0.25),
            (5.5, 0.275),
            (4.0, 0.35),
            (3.0, 0.40),
            (3.0, 0.40),
        ];
        for (g, w) in c.iter().zip(want) {
            // Linear interpolation of exact binary fractions: rounding only.
            assert!((g.lift_slope_per_rad - w.0).abs() < 1e-12, "{g:?} vs {w:?}");
            assert!(
                (g.centre_of_pressure_chord_fraction - w.1).abs() < 1e-12,
                "{g:?} vs {w:?}"
            );
        }
    }
}
