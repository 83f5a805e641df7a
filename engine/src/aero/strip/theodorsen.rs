//! Theodorsen's lift-deficiency function C(k) and R.T. Jones' two-lag approximation.

use crate::special::hankel2_01;
use nalgebra::Complex;

/// Complex number of f64.
pub type C64 = Complex<f64>;

/// Coefficients of R.T. Jones' approximation of the Wagner function,
/// phi(s) = 1 - A1 e^(-b1 s) - A2 e^(-b2 s), s in semichords travelled.
pub const JONES_A: [f64; 2] = [0.165, 0.335];
/// Lag rates of Jones' approximation, per semichord travelled.
pub const JONES_B: [f64; 2] = [0.0455, 0.3];

/// Which lift-deficiency function the strip theory uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum TheodorsenModel {
    /// Exact C(k) = H1^(2)(k) / (H1^(2)(k) + i H0^(2)(k)).
    #[default]
    Exact,
    /// R.T. Jones: C ~ 1 - 0.165/(1 - 0.0455 i/k) - 0.335/(1 - 0.3 i/k), the frequency
    /// response of the two-lag Wagner approximation used by the time-domain model.
    Jones,
}

/// Exact Theodorsen function of reduced frequency `k = omega b / U` (> 0). Returns
/// C(0) = 1 for `k == 0` (the limit) and NaN for negative or NaN `k`.
pub fn theodorsen_exact(k: f64) -> C64 {
    if k == 0.0 {
        return C64::new(1.0, 0.0);
    }
    if k.is_nan() || k < 0.0 {
        return C64::new(f64::NAN, f64::NAN);
    }
    let (h0, h1) = hankel2_01(k);
    h1 / (h1 + C64::i() * h0)
}

/// Jones' approximation written in the nondimensional Laplace variable s_bar = p b / U:
/// C(s_bar) = 1 - A1 s_bar/(s_bar + b1) - A2 s_bar/(s_bar + b2). On the imaginary axis
/// (s_bar = i k) this is the classical 1 - 0.165/(1 - 0.0455 i/k) - 0.335/(1 - 0.3 i/k).
pub fn theodorsen_jones_laplace(s_bar: C64) -> C64 {
    let mut c = C64::new(1.0, 0.0);
    for l in 0..2 {
        c -= JONES_A[l] * s_bar / (s_bar + JONES_B[l]);
    }
    c
}

/// Jones' approximation at reduced frequency `k` (>= 0).
pub fn theodorsen_jones(k: f64) -> C64 {
    theodorsen_jones_laplace(C64::new(0.0, k))
}

impl TheodorsenModel {
    /// C(k) of this model.
    pub fn eval(self, k: f64) -> C64 {
        match self {
            TheodorsenModel::Exact => theodorsen_exact(k),
            TheodorsenModel::Jones => theodorsen_jones(k),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exact_matches_published_values_and_limits() {
        // Bisplinghoff, Ashley & Halfman (1955), Table 5-1 / Fung (1955) tabulate
        // F, G of C = F + iG to 4 decimals: k = 0.1: 0.8319, -0.1723; k = 0.5: 0.5979,
        // -0.1507; k = 1.0: 0.5394, -0.1003. Tolerance 6e-5 = the table's half-unit of
        // the last digit plus margin.
        for (k, f, g) in [
            (0.1, 0.8319, -0.1723),
            (0.5, 0.5979, -0.1507),
            (1.0, 0.5394, -0.1003),
        ] {
            let c = theodorsen_exact(k);
            assert!(
                (c.re - f).abs() < 6e-5 && (c.im - g).abs() < 6e-5,
                "k={k}: {c}"
            );
        }
        // Higher precision values from mpmath 1.3.0 (30 digits) for the same formula,
        // a check of the Hankel evaluation to 1e-12.
        for (k, f, g) in [
            (0.01, 0.982421502833096, -0.04565209274931733),
            (0.1, 0.8319241049652762, -0.172302228734195),
            (2.0, 0.5129548124291316, -0.05769128342167991),
            (10.0, 0.500617885388891, -0.01244662155391188),
        ] {
            let c = theodorsen_exact(k);
            assert!(
                (c.re - f).abs() < 1e-12 && (c.im - g).abs() < 1e-12,
                "k={k}: {c}"
            );
        }
        // Limits: C(0) = 1 (quasi-steady), C(inf) = 1/2 with C - 1/2 ~ -i/(8k) as k -> inf
        // (from the Hankel asymptotics); at k = 1e-6, 1 - C = O(k ln k) ~ 2e-5.
        assert!((theodorsen_exact(1e-6) - C64::new(1.0, 0.0)).norm() < 3e-5);
        let big = theodorsen_exact(1e4);
        assert!((big - C64::new(0.5, -1.0 / 8e4)).norm() < 1e-8, "{big}");
        assert_eq!(theodorsen_exact(0.0), C64::new(1.0, 0.0));
        assert!(theodorsen_exact(-1.0).re.is_nan());
    }

    #[test]
    fn jones_within_its_known_accuracy() {
        // R.T. Jones' fit is known to be within about 1.5 % (absolute, |C| <= 1) of C(k)
        // over all k; the measured maximum deviation is 0.0145 near k = 0.41. Checked on
        // a log grid 1e-3 .. 1e2 with tolerance 0.016; and it has the exact limits.
        let mut worst: f64 = 0.0;
        let mut k = 1e-3;
        while k < 1e2 {
            let e = (theodorsen_jones(k) - theodorsen_exact(k)).norm();
            worst = worst.max(e);
            k *= 1.05;
        }
        assert!(worst < 0.016 && worst > 0.01, "worst {worst}");
        assert!((theodorsen_jones(0.0) - C64::new(1.0, 0.0)).norm() < 1e-15);
        assert!((theodorsen_jones(1e9) - C64::new(0.5, 0.0)).norm() < 1e-9);
        // The classical form 1 - 0.165/(1 - 0.0455 i/k) - 0.335/(1 - 0.3 i/k).
        let k = 0.3;
        let i = C64::i();
        let classical = C64::new(1.0, 0.0)
            - 0.165 / (C64::new(1.0, 0.0) - 0.0455 * i / k)
            - 0.335 / (C64::new(1.0, 0.0) - 0.3 * i / k);
        assert!((classical - theodorsen_jones(k)).norm() < 1e-15);
    }
}
