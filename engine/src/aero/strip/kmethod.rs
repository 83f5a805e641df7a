//! k-method (V-g) flutter solution at fixed density, the classical frequency-domain
//! cross-check of p-k.
//!
//! For each reduced frequency k the harmonic equation with artificial damping g,
//! `[-omega^2 M + (1 + i g) K_s - (rho/2)(omega b_ref/k)^2 Qbar(k)] q = 0`, is divided by
//! omega^2 and solved as the complex eigenproblem
//! `K_s^-1 (M + rho b_ref^2/(2 k^2) Qbar(k)) q = Z q`, `Z = (1 + i g)/omega^2`,
//! so that omega = 1/sqrt(Re Z), g = Im Z / Re Z, V = omega b_ref / k.
//! Structural damping enters as hysteretic `K_s = diag(K_i (1 + i g_i))` (equal to the
//! p-k model's viscous G = g omega M only at omega = omega_i). Flutter: the lowest
//! velocity where a branch's g crosses zero from negative (stable) to positive.
//! `g` here is the V-g "required damping", positive unstable.

use super::eig::EigWorkspace;
use super::pk::brent;
use super::{check_positive, StripError, StripModel, StripOptions, C64};
use crate::structure::ModalModel;
use flutter_proto::case::Planform;
use nalgebra::DMatrix;
use std::f64::consts::PI;

/// Options of the k-method.
#[derive(Debug, Clone, PartialEq)]
pub struct KOptions {
    /// Strip-theory options.
    pub strip: StripOptions,
    /// Highest reduced frequency of the scan (start).
    pub k_max: f64,
    /// Lowest reduced frequency of the scan (end).
    pub k_min: f64,
    /// Number of log-spaced reduced frequencies, >= 2.
    pub k_points: usize,
    /// Relative tolerance of the refined flutter reduced frequency.
    pub k_rel_tolerance: f64,
}

impl Default for KOptions {
    fn default() -> Self {
        Self {
            strip: StripOptions::default(),
            k_max: 4.0,
            k_min: 0.005,
            k_points: 160,
            k_rel_tolerance: 1e-9,
        }
    }
}

/// One branch at one reduced frequency.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VgRoot {
    /// Eigenvalue Z = (1 + i g)/omega^2, s^2.
    pub z: C64,
    /// Frequency, Hz (NaN if Re Z <= 0).
    pub frequency_hz: f64,
    /// Required damping g, positive unstable.
    pub g: f64,
    /// Velocity omega b_ref / k, m/s.
    pub velocity_m_s: f64,
}

/// All branches at one reduced frequency (branch j tracked by continuity from the j-th
/// lowest frequency at `k_max`).
#[derive(Debug, Clone, PartialEq)]
pub struct VgPoint {
    /// Reduced frequency omega b_ref / V.
    pub k: f64,
    /// One root per branch.
    pub roots: Vec<VgRoot>,
}

/// A k-method flutter point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct KFlutterPoint {
    /// Flutter velocity, m/s.
    pub velocity_m_s: f64,
    /// Flutter frequency, Hz.
    pub frequency_hz: f64,
    /// Flutter reduced frequency.
    pub reduced_frequency: f64,
    /// Branch index.
    pub branch: usize,
    /// Density of the solution, kg/m^3.
    pub density_kg_m3: f64,
    /// Flutter dynamic pressure, Pa.
    pub q_flutter_pa: f64,
}

/// Outcome of the k-method.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum KFlutterOutcome {
    /// A branch's g crosses zero.
    Flutter(KFlutterPoint),
    /// No crossing over the k range.
    NoFlutterInRange,
}

/// Result of [`k_method`]: the V-g table and the outcome.
#[derive(Debug, Clone, PartialEq)]
pub struct KMethodResult {
    /// The outcome.
    pub outcome: KFlutterOutcome,
    /// V-g table, k decreasing.
    pub table: Vec<VgPoint>,
}

struct KSolver<'a> {
    sm: &'a StripModel,
    rho: f64,
    qbar: DMatrix<C64>,
    eig: EigWorkspace,
}

impl KSolver<'_> {
    fn solve(&mut self, k: f64) -> Result<&[C64], StripError> {
        let sm = self.sm;
        let n = sm.mode_count();
        sm.qbar_into(k, &mut self.qbar);
        let fac = self.rho * sm.b_ref_m * sm.b_ref_m / (2.0 * k * k);
        let a = self.eig.matrix_mut();
        for j in 0..n {
            for i in 0..n {
                let mm = &sm.matrices;
                let m = if i == j { mm.mass[i] } else { 0.0 };
                let g = if mm.omega_rad_s[i] > 0.0 {
                    mm.damping[i] / (mm.omega_rad_s[i] * mm.mass[i])
                } else {
                    0.0
                };
                let ks = C64::new(mm.stiffness[i], mm.stiffness[i] * g);
                a[i + n * j] = (fac * self.qbar[(i, j)] + m) / ks;
            }
        }
        self.eig.solve().map_err(|_| StripError::Eigen(n))
    }

    fn root(&self, k: f64, z: C64) -> VgRoot {
        let w = if z.re > 0.0 {
            1.0 / z.re.sqrt()
        } else {
            f64::NAN
        };
        VgRoot {
            z,
            frequency_hz: w / (2.0 * PI),
            g: z.im / z.re,
            velocity_m_s: w * self.sm.b_ref_m / k,
        }
    }
}

/// The k-method at Mach `mach` and density `density_kg_m3` (> 0).
pub fn k_method(
    model: &ModalModel,
    planform: &Planform,
    mach: f64,
    density_kg_m3: f64,
    opts: &KOptions,
) -> Result<KMethodResult, StripError> {
    let sm = StripModel::new(model, planform, mach, &opts.strip)?;
    k_method_strip(&sm, density_kg_m3, opts)
}

/// [`k_method`] on a prepared strip model.
pub fn k_method_strip(
    sm: &StripModel,
    density_kg_m3: f64,
    opts: &KOptions,
) -> Result<KMethodResult, StripError> {
    check_positive("density_kg_m3", density_kg_m3)?;
    check_positive("k_max", opts.k_max)?;
    check_positive("k_min", opts.k_min)?;
    check_positive("k_rel_tolerance", opts.k_rel_tolerance)?;
    if opts.k_min >= opts.k_max || opts.k_points < 2 {
        return Err(StripError::Invalid {
            field: "k_min (must be below k_max, with k_points >= 2)",
            value: opts.k_min,
        });
    }
    let n = sm.mode_count();
    let mut solver = KSolver {
        sm,
        rho: density_kg_m3,
        qbar: DMatrix::zeros(n, n),
        eig: EigWorkspace::new(n),
    };
    let ratio = (opts.k_min / opts.k_max).ln();
    let mut table: Vec<VgPoint> = Vec::with_capacity(opts.k_points);
    let mut prev: Vec<C64> = Vec::new();
    let mut used = vec![false; n];
    let mut order = vec![0usize; n];
    for step in 0..opts.k_points {
        let k = opts.k_max * (ratio * step as f64 / (opts.k_points - 1) as f64).exp();
        let vals = solver.solve(k)?.to_vec();
        let z: Vec<C64> = if prev.is_empty() {
            // Branches by frequency: largest Re Z = lowest frequency first.
            let mut v = vals;
            v.sort_by(|a, b| b.re.partial_cmp(&a.re).unwrap_or(std::cmp::Ordering::Equal));
            v
        } else {
            match_branches(&prev, &vals, &mut used, &mut order);
            (0..n).map(|j| vals[order[j]]).collect()
        };
        table.push(VgPoint {
            k,
            roots: z.iter().map(|&z| solver.root(k, z)).collect(),
        });
        prev = z;
    }
    // Crossings g: < 0 -> >= 0 as k decreases; keep the lowest velocity.
    let mut best: Option<KFlutterPoint> = None;
    for w in 0..table.len() - 1 {
        for j in 0..n {
            let (a, b) = (table[w].roots[j], table[w + 1].roots[j]);
            if !(a.g < 0.0 && b.g >= 0.0 && a.velocity_m_s.is_finite()) {
                continue;
            }
            let (ka, kb) = (table[w].k, table[w + 1].k);
            let (za, zb) = (a.z, b.z);
            let guess = |k: f64| za + (zb - za) * ((k - ka) / (kb - ka));
            let mut err = None;
            let pick = |k: f64, solver: &mut KSolver<'_>| -> Result<C64, StripError> {
                let g0 = guess(k);
                let vals = solver.solve(k)?;
                Ok(*vals
                    .iter()
                    .min_by(|x, y| (**x - g0).norm().total_cmp(&(**y - g0).norm()))
                    .unwrap())
            };
            let mut f = |k: f64| match pick(k, &mut solver) {
                Ok(z) => z.im / z.re,
                Err(e) => {
                    err = Some(e);
                    f64::NAN
                }
            };
            let kf = brent(&mut f, ka, kb, a.g, b.g, opts.k_rel_tolerance * kb, 200);
            if let Some(e) = err {
                return Err(e);
            }
            let z = pick(kf, &mut solver)?;
            let r = solver.root(kf, z);
            let cand = KFlutterPoint {
                velocity_m_s: r.velocity_m_s,
                frequency_hz: r.frequency_hz,
                reduced_frequency: kf,
                branch: j,
                density_kg_m3,
                q_flutter_pa: 0.5 * density_kg_m3 * r.velocity_m_s * r.velocity_m_s,
            };
            if best.is_none_or(|b| cand.velocity_m_s < b.velocity_m_s) {
                best = Some(cand);
            }
        }
    }
    Ok(KMethodResult {
        outcome: match best {
            Some(b) => KFlutterOutcome::Flutter(b),
            None => KFlutterOutcome::NoFlutterInRange,
        },
        table,
    })
}

/// Greedy nearest matching of new eigenvalues to previous branches (relative distance).
fn match_branches(prev: &[C64], vals: &[C64], used: &mut [bool], order: &mut [usize]) {
    let n = prev.len();
    used.fill(false);
    let mut assigned = vec![false; n];
    for _ in 0..n {
        let mut best = (f64::INFINITY, 0, 0);
        for (j, p) in prev.iter().enumerate() {
            if assigned[j] {
                continue;
            }
            for (i, v) in vals.iter().enumerate() {
                if used[i] {
                    continue;
                }
                let d = (v - p).norm() / p.norm().max(1e-300);
                if d < best.0 {
                    best = (d, j, i);
                }
            }
        }
        assigned[best.1] = true;
        used[best.2] = true;
        order[best.1] = best.2;
    }
}

#[cfg(test)]
mod tests {
    use super::super::pk::{pk_flutter, PkFlutterOutcome, PkOptions};
    use super::super::testmodels::*;
    use super::super::TheodorsenModel;
    use super::*;

    #[test]
    fn k_method_reproduces_pk_flutter_point() {
        // At the p-k flutter density (fixed U), the k-method's V_f must be U and the
        // flutter frequency the same: both solve the same neutral equation. Tolerance
        // 0.5 % (the stated requirement; the measured agreement is ~1e-6).
        let (model, planform) = cantilever_model(0.2);
        let u = 150.0;
        for th in [TheodorsenModel::Exact, TheodorsenModel::Jones] {
            let strip = StripOptions {
                theodorsen: th,
                ..StripOptions::default()
            };
            let pk = pk_flutter(
                &model,
                &planform,
                0.5,
                u,
                200.0,
                40_000.0,
                &PkOptions {
                    strip: strip.clone(),
                    ..PkOptions::default()
                },
            )
            .unwrap();
            let PkFlutterOutcome::Flutter(f) = pk.outcome else {
                panic!("{:?}", pk.outcome)
            };
            let km = k_method(
                &model,
                &planform,
                0.5,
                f.density_kg_m3,
                &KOptions {
                    strip,
                    ..KOptions::default()
                },
            )
            .unwrap();
            let KFlutterOutcome::Flutter(kf) = km.outcome else {
                panic!("{:?}", km.outcome)
            };
            let dv = kf.velocity_m_s / u - 1.0;
            let df = kf.frequency_hz / f.frequency_hz - 1.0;
            eprintln!(
                "{th:?}: p-k Q_f {:.3} Pa f {:.5} Hz k {:.5}; k-method V {:.5} m/s f {:.5} Hz (dV {dv:.2e}, df {df:.2e})",
                f.q_flutter_pa, f.frequency_hz, f.reduced_frequency, kf.velocity_m_s, kf.frequency_hz
            );
            assert!(dv.abs() < 5e-3 && df.abs() < 5e-3);
        }
    }

    #[test]
    fn hodges_pierce_by_k_method() {
        // The same published case as the p-k test (Hodges & Pierce 2011, sec. 5.5:
        // U_F/(b omega_theta) ~ 2.17 at mu = 20); tolerance 1 % (3-figure value).
        let ts = TypicalSection::hodges_pierce();
        let (model, planform) = ts.modal_model();
        let opts = KOptions {
            strip: StripOptions {
                strips: 1,
                ..StripOptions::default()
            },
            ..KOptions::default()
        };
        let km = k_method(&model, &planform, 0.0, ts.density(), &opts).unwrap();
        let KFlutterOutcome::Flutter(kf) = km.outcome else {
            panic!()
        };
        let uf = kf.velocity_m_s / (ts.b * ts.omega_theta);
        eprintln!("H&P by k-method: U_F/(b w_theta) = {uf:.5}");
        assert!((uf / 2.17 - 1.0).abs() < 0.01);
        // And the 25-digit flutter-determinant value 2.183915 (see the p-k test), 1e-5.
        assert!((uf / 2.183_915 - 1.0).abs() < 1e-5, "U_F = {uf}");
    }
}
