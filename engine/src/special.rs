//! Special functions: Bessel functions of the first and second kind of orders 0 and 1 of
//! real positive argument, and the Hankel functions of the second kind built from them.
//!
//! Three regions, each accurate to about 1e-15 absolute (and ~1e-13 relative away from
//! the zeros of the function):
//!
//! * `x <= 2`: the ascending power series (A&S 9.1.10, 9.1.13 and the Y1 series from
//!   differentiating the Y0 series);
//! * `2 < x <= 25`: Miller's backward recurrence for J_n normalised by
//!   J0 + 2 sum J_2k = 1, with the Neumann series for Y0 (A&S 9.1.88) and its derivative
//!   for Y1;
//! * `x > 25`: Hankel's asymptotic expansion (A&S 9.2.5-9.2.10), truncated at its
//!   smallest term, which is below e^(-2x) < 1e-21 here.
//!
//! For `x <= 0` the Y functions are undefined and return NaN; J0 and J1 are defined for
//! every real x (even and odd functions). NaN in gives NaN out. Nothing panics.

use nalgebra::Complex;
use std::f64::consts::{FRAC_1_SQRT_2, FRAC_2_PI, PI};

/// Euler-Mascheroni constant.
const EULER_GAMMA: f64 = 0.577_215_664_901_532_9;

/// The four Bessel functions of one argument.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BesselJY {
    /// J0(x).
    pub j0: f64,
    /// J1(x).
    pub j1: f64,
    /// Y0(x) (Weber's function, Neumann's N0).
    pub y0: f64,
    /// Y1(x).
    pub y1: f64,
}

/// J0, J1, Y0, Y1 of `x` together (Y's are NaN for `x <= 0`).
pub fn bessel_jy(x: f64) -> BesselJY {
    if x.is_nan() {
        return BesselJY {
            j0: f64::NAN,
            j1: f64::NAN,
            y0: f64::NAN,
            y1: f64::NAN,
        };
    }
    if x <= 0.0 {
        let ax = -x;
        let r = if ax == 0.0 {
            BesselJY {
                j0: 1.0,
                j1: 0.0,
                y0: f64::NAN,
                y1: f64::NAN,
            }
        } else {
            bessel_jy(ax)
        };
        return BesselJY {
            j0: r.j0,
            j1: -r.j1,
            y0: f64::NAN,
            y1: f64::NAN,
        };
    }
    if x <= 2.0 {
        series(x)
    } else if x <= 25.0 {
        miller(x)
    } else {
        asymptotic(x)
    }
}

/// Bessel function of the first kind of order 0.
pub fn bessel_j0(x: f64) -> f64 {
    bessel_jy(x).j0
}

/// Bessel function of the first kind of order 1.
pub fn bessel_j1(x: f64) -> f64 {
    bessel_jy(x).j1
}

/// Bessel function of the second kind of order 0 (NaN for `x <= 0`).
pub fn bessel_y0(x: f64) -> f64 {
    bessel_jy(x).y0
}

/// Bessel function of the second kind of order 1 (NaN for `x <= 0`).
pub fn bessel_y1(x: f64) -> f64 {
    bessel_jy(x).y1
}

/// Hankel functions of the second kind (H0^(2)(x), H1^(2)(x)) = (J0 - i Y0, J1 - i Y1).
pub fn hankel2_01(x: f64) -> (Complex<f64>, Complex<f64>) {
    let b = bessel_jy(x);
    (Complex::new(b.j0, -b.y0), Complex::new(b.j1, -b.y1))
}

/// Hankel function of the second kind of order `n` in {0, 1}; `None` for other orders.
pub fn hankel2(n: u32, x: f64) -> Option<Complex<f64>> {
    let (h0, h1) = hankel2_01(x);
    match n {
        0 => Some(h0),
        1 => Some(h1),
        _ => None,
    }
}

/// Ascending series, used for 0 < x <= 2 (terms fall at least as (x/2)^2 / k^2).
fn series(x: f64) -> BesselJY {
    let t = 0.25 * x * x;
    let half = 0.5 * x;
    // J0 = sum (-t)^k / (k!)^2 ; Y0 series part = sum (-1)^(k+1) H_k t^k / (k!)^2.
    // J1 = (x/2) sum (-t)^k / (k! (k+1)!) ;
    // Y1 part = -(1/pi)(x/2) sum (-t)^k (psi(k+1) + psi(k+2)) / (k! (k+1)!),
    // psi(k+1) = -gamma + H_k.
    let mut j0 = 0.0;
    let mut j1 = 0.0;
    let mut s0 = 0.0;
    let mut s1 = 0.0;
    let mut term0 = 1.0; // (-t)^k / (k!)^2
    let mut term1 = 1.0; // (-t)^k / (k! (k+1)!)
    let mut hk = 0.0; // H_k
    for k in 0..60u32 {
        let kf = k as f64;
        if k > 0 {
            term0 *= -t / (kf * kf);
            term1 *= -t / (kf * (kf + 1.0));
            hk += 1.0 / kf;
        }
        j0 += term0;
        j1 += term1;
        s0 -= hk * term0;
        let psi_sum = 2.0 * (hk - EULER_GAMMA) + 1.0 / (kf + 1.0);
        s1 += psi_sum * term1;
        if term0.abs() < 1e-18 * j0.abs() && k > 2 {
            break;
        }
    }
    j1 *= half;
    let ln = (half).ln();
    let y0 = FRAC_2_PI * ((ln + EULER_GAMMA) * j0 + s0);
    let y1 = -FRAC_2_PI / x + FRAC_2_PI * ln * j1 - half * s1 / PI;
    BesselJY { j0, j1, y0, y1 }
}

/// Miller's backward recurrence with the Neumann series for Y0 and Y1, 2 < x <= 25.
fn miller(x: f64) -> BesselJY {
    // Start index, even, well above x so that J_m(x) is below 1e-20 of the peak.
    let m = 2 * (((x + 40.0) as usize) / 2 + 1);
    let two_over_x = 2.0 / x;
    // Unnormalised J_{k+1}, J_k.
    let mut jp1 = 0.0_f64;
    let mut jk = 1e-30_f64;
    // Accumulators (unnormalised): norm = J0 + 2 sum_{k>=1} J_2k,
    // s0 = sum_{k>=1} (-1)^k J_2k / k,
    // s1 = sum_{k>=1} (-1)^k (J_{2k-1} - J_{2k+1}) / k.
    let mut norm = 0.0;
    let mut s0 = 0.0;
    let mut s1 = 0.0;
    // Values of J_{2k+1} needed for s1: keep J at odd indices as they pass.
    let mut j_odd_above = 0.0; // J_{2k+1} for the current even index 2k
    let mut j1 = 0.0;
    let mut k = m;
    loop {
        // jk = J_k (unnormalised), jp1 = J_{k+1}.
        if k % 2 == 0 {
            if k > 0 {
                let half_k = (k / 2) as f64;
                let sign = if (k / 2) % 2 == 0 { 1.0 } else { -1.0 };
                norm += 2.0 * jk;
                s0 += sign * jk / half_k;
                // J_{2k-1} is not yet known; add -J_{2k+1} now and J_{2k-1} below.
                s1 -= sign * j_odd_above / half_k;
            } else {
                norm += jk;
            }
        } else {
            // Odd index k = 2j - 1 contributes +(-1)^j J_{2j-1} / j with j = (k + 1) / 2.
            let jj = k.div_ceil(2);
            let sign = if jj % 2 == 0 { 1.0 } else { -1.0 };
            s1 += sign * jk / jj as f64;
            j_odd_above = jk;
            if k == 1 {
                j1 = jk;
            }
        }
        if k == 0 {
            break;
        }
        let jm1 = (k as f64) * two_over_x * jk - jp1;
        jp1 = jk;
        jk = jm1;
        k -= 1;
        // Rescale to avoid overflow (only possible for much larger m / x ratios).
        if jk.abs() > 1e250 {
            let f = 1e-250;
            jk *= f;
            jp1 *= f;
            norm *= f;
            s0 *= f;
            s1 *= f;
            j_odd_above *= f;
            j1 *= f;
        }
    }
    let j0 = jk / norm;
    let j1 = j1 / norm;
    let s0 = s0 / norm;
    let s1 = s1 / norm;
    let lg = (0.5 * x).ln() + EULER_GAMMA;
    let y0 = FRAC_2_PI * (lg * j0 - 2.0 * s0);
    let y1 = FRAC_2_PI * (-j0 / x + lg * j1 + s1);
    BesselJY { j0, j1, y0, y1 }
}

/// Hankel's asymptotic expansion, x > 25. Returns (P, Q) for order nu (0 or 1).
fn hankel_pq(nu: f64, x: f64) -> (f64, f64) {
    let mu = 4.0 * nu * nu;
    let mut p = 1.0;
    let mut q = 0.0;
    let mut term = 1.0_f64;
    let mut prev = f64::INFINITY;
    for k in 1..200u32 {
        let kf = k as f64;
        let odd = 2.0 * kf - 1.0;
        term *= (mu - odd * odd) / (kf * 8.0 * x);
        let a = term.abs();
        if a > prev {
            break; // the asymptotic series starts to diverge: stop at the smallest term
        }
        prev = a;
        // term_k multiplies (-1)^(k/2) in P for even k, (-1)^((k-1)/2) in Q for odd k.
        let sign = if (k / 2) % 2 == 0 { 1.0 } else { -1.0 };
        if k % 2 == 0 {
            p += sign * term;
        } else {
            q += sign * term;
        }
        if a < 1e-18 {
            break;
        }
    }
    (p, q)
}

fn asymptotic(x: f64) -> BesselJY {
    let (s, c) = x.sin_cos();
    let amp = (FRAC_2_PI / x).sqrt();
    // chi0 = x - pi/4, chi1 = x - 3 pi/4, written with sin x, cos x (accurate reduction).
    let cos0 = (c + s) * FRAC_1_SQRT_2;
    let sin0 = (s - c) * FRAC_1_SQRT_2;
    let cos1 = (s - c) * FRAC_1_SQRT_2;
    let sin1 = -(s + c) * FRAC_1_SQRT_2;
    let (p0, q0) = hankel_pq(0.0, x);
    let (p1, q1) = hankel_pq(1.0, x);
    BesselJY {
        j0: amp * (p0 * cos0 - q0 * sin0),
        y0: amp * (p0 * sin0 + q0 * cos0),
        j1: amp * (p1 * cos1 - q1 * sin1),
        y1: amp * (p1 * sin1 + q1 * cos1),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Reference values from mpmath 1.3.0 at 30 significant digits (an independent
    /// arbitrary-precision implementation); they agree with the 10-15 digit entries of
    /// Abramowitz & Stegun Table 9.1 where those exist (x = 1, 5, 10, 15, 20).
    /// Columns: x, J0, J1, Y0, Y1. (Digits kept as printed by mpmath.)
    #[allow(clippy::excessive_precision)]
    const TABLE: &[[f64; 5]] = &[
        [
            0.001,
            0.999999750000015625,
            0.00049999993750000260417,
            -4.471416611375923269,
            -636.62216723113942807,
        ],
        [
            0.1,
            0.99750156206604003228,
            0.049937526036241997556,
            -1.5342386513503668441,
            -6.4589510947020269877,
        ],
        [
            1.0,
            0.76519768655796655145,
            0.44005058574493351596,
            0.088256964215676957983,
            -0.78121282130028871655,
        ],
        [
            2.5,
            -0.048383776468197996327,
            0.49709410246427403801,
            0.49807035961523188783,
            0.14591813796678579888,
        ],
        [
            5.0,
            -0.17759677131433830435,
            -0.32757913759146522204,
            -0.30851762524903378007,
            0.1478631433912268448,
        ],
        [
            8.0,
            0.17165080713755390609,
            0.23463634685391462438,
            0.22352148938756622053,
            -0.15806046173124749426,
        ],
        [
            10.0,
            -0.2459357644513483352,
            0.04347274616886143667,
            0.055671167283599391424,
            0.24901542420695388392,
        ],
        [
            15.0,
            -0.014224472826780773234,
            0.20510403861352276115,
            0.20546429603891826479,
            0.02107362803687351194,
        ],
        [
            20.0,
            0.16702466434058315473,
            0.066833124175850045579,
            0.062640596809383831162,
            -0.16551161436252129586,
        ],
        [
            24.9,
            0.083245968353015681694,
            -0.13485569953140874334,
            -0.13649918399676511316,
            -0.086002557595554441547,
        ],
        [
            25.1,
            0.10827567149994928907,
            -0.11463478413442272782,
            -0.11676770763803710441,
            -0.11062223322783082844,
        ],
        [
            30.0,
            -0.086367983581040211336,
            -0.11875106261662293652,
            -0.11729573168666402525,
            0.084425570661747234891,
        ],
        [
            50.0,
            0.055812327669251815005,
            -0.097511828125175137661,
            -0.098064995470077079029,
            -0.056795668562014767942,
        ],
        [
            100.0,
            0.019985850304223122424,
            -0.077145352014112158033,
            -0.077244313365083152254,
            -0.020372312002759793305,
        ],
        [
            1000.0,
            0.024786686152420174561,
            0.0047283119070895239176,
            0.0047159179776228133998,
            -0.024784331292351778915,
        ],
    ];

    #[test]
    fn bessel_matches_mpmath_table() {
        // Tolerance 1e-12 relative (the stated accuracy goal); none of the tabulated
        // points sits close enough to a zero for relative accuracy to be ill-posed.
        let mut worst: f64 = 0.0;
        for row in TABLE {
            let b = bessel_jy(row[0]);
            for (got, want) in [
                (b.j0, row[1]),
                (b.j1, row[2]),
                (b.y0, row[3]),
                (b.y1, row[4]),
            ] {
                let rel = ((got - want) / want).abs();
                worst = worst.max(rel);
                assert!(
                    rel < 1e-12,
                    "x = {}: got {got:e}, want {want:e}, rel {rel:e}",
                    row[0]
                );
            }
        }
        eprintln!("worst relative error against mpmath: {worst:e}");
    }

    #[test]
    fn wronskian_holds_everywhere() {
        // J1 Y0 - J0 Y1 = 2 / (pi x) (A&S 9.1.16), an identity independent of any one
        // algorithm; checked relative to 2/(pi x) to 1e-13 across all three regions.
        let mut worst: f64 = 0.0;
        let mut x = 1e-3;
        while x < 2000.0 {
            let b = bessel_jy(x);
            let w = b.j1 * b.y0 - b.j0 * b.y1;
            let want = 2.0 / (PI * x);
            let rel = ((w - want) / want).abs();
            worst = worst.max(rel);
            assert!(rel < 1e-13, "x = {x}: Wronskian rel error {rel:e}");
            x *= 1.013;
        }
        eprintln!("worst Wronskian error: {worst:e}");
    }

    #[test]
    fn regions_agree_at_their_boundaries() {
        // Each neighbouring pair of algorithms evaluated on both sides of a boundary:
        // the functions are smooth, so the jump across x = 2 and x = 25 must be at the
        // round-off level (compared with the Taylor step f' dx, dx = 1e-9: < 1e-13 abs).
        for xb in [2.0, 25.0] {
            let dx = 1e-9;
            let lo = bessel_jy(xb);
            let hi = bessel_jy(xb + dx);
            // f(xb + dx) - f(xb) ~ f'(xb) dx with |f'| < 1.
            assert!((lo.j0 - hi.j0).abs() < 1e-9 + 1e-13);
            assert!((lo.j1 - hi.j1).abs() < 1e-9 + 1e-13);
            assert!((lo.y0 - hi.y0).abs() < 1e-9 + 1e-13);
            assert!((lo.y1 - hi.y1).abs() < 1e-9 + 1e-13);
            // Direct cross-check: the series and Miller at 2, Miller and Hankel at 25.
            let (a, b) = if xb == 2.0 {
                (series(xb), miller(xb))
            } else {
                (miller(xb), asymptotic(xb))
            };
            for (u, v) in [(a.j0, b.j0), (a.j1, b.j1), (a.y0, b.y0), (a.y1, b.y1)] {
                assert!((u - v).abs() < 2e-15, "x = {xb}: {u} vs {v}");
            }
        }
    }

    #[test]
    fn symmetry_and_bad_input() {
        assert_eq!(bessel_j0(0.0), 1.0);
        assert_eq!(bessel_j1(0.0), 0.0);
        assert!(bessel_y0(0.0).is_nan() && bessel_y1(-1.0).is_nan());
        assert!(bessel_j0(f64::NAN).is_nan());
        assert_eq!(bessel_j0(-3.0), bessel_j0(3.0));
        assert_eq!(bessel_j1(-3.0), -bessel_j1(3.0));
        let (h0, h1) = hankel2_01(1.0);
        assert_eq!(h0, Complex::new(bessel_j0(1.0), -bessel_y0(1.0)));
        assert_eq!(h1, hankel2(1, 1.0).unwrap());
        assert!(hankel2(2, 1.0).is_none());
    }
}
