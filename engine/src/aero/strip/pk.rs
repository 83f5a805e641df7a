//! p-k flutter solution (Hassig 1971) on strip-theory aerodynamics.
//!
//! At fixed velocity U and dynamic pressure Q the roots p of
//! `[M p^2 + (G - Q b_ref/(U k) Qbar_I(k)) p + (K - Q Qbar_R(k))] q = 0`
//! are found as eigenvalues of the real 2n x 2n first-order matrix, and for each mode the
//! reduced frequency is iterated until `k = Im(p) b_ref / U` (Hassig's form: the
//! imaginary part of Qbar acts as aerodynamic damping, exact at zero damping, so the
//! flutter point is exact).
//!
//! Damping convention of every output: `damping_ratio` zeta = -Re(p)/|p|, **positive
//! stable**; `damping_g` = 2 Re(p)/Im(p) (the NASTRAN g = 2 gamma), positive unstable.

use super::eig::EigWorkspace;
use super::{check_positive, StripError, StripModel, StripOptions, C64};
use crate::structure::{ModalMatrices, ModalModel};
use flutter_proto::case::Planform;
use nalgebra::DMatrix;
use std::f64::consts::PI;

/// Options of the p-k solution.
#[derive(Debug, Clone, PartialEq)]
pub struct PkOptions {
    /// Strip-theory options (strips, reference axis, C(k) model, reference chord).
    pub strip: StripOptions,
    /// Convergence of the k iteration: |k_new - k| <= tol max(k, k_min).
    pub k_tolerance: f64,
    /// Most k iterations per root.
    pub max_iterations: usize,
    /// Floor of the reduced frequency (non-oscillatory roots), dimensionless.
    pub k_min: f64,
    /// Number of dynamic pressures of the flutter scan (including both ends), >= 2.
    pub scan_points: usize,
    /// Relative tolerance of the flutter dynamic pressure.
    pub q_rel_tolerance: f64,
}

impl Default for PkOptions {
    fn default() -> Self {
        Self {
            strip: StripOptions::default(),
            k_tolerance: 1e-11,
            max_iterations: 60,
            k_min: 1e-5,
            scan_points: 41,
            q_rel_tolerance: 1e-6,
        }
    }
}

/// One root of the p-k solution.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PkRoot {
    /// Index of the structural mode this root is tracked from.
    pub mode: usize,
    /// Root p = sigma + i omega, 1/s.
    pub p: C64,
    /// Frequency Im(p) / 2 pi, Hz.
    pub frequency_hz: f64,
    /// Damping ratio zeta = -Re(p)/|p|, positive stable.
    pub damping_ratio: f64,
    /// NASTRAN-style g = 2 Re(p)/Im(p), positive unstable.
    pub damping_g: f64,
    /// Reduced frequency k = Im(p) b_ref / U.
    pub reduced_frequency: f64,
    /// Whether the k iteration converged.
    pub converged: bool,
    /// k iterations used.
    pub iterations: usize,
}

/// All roots at one dynamic pressure.
#[derive(Debug, Clone, PartialEq)]
pub struct PkPoint {
    /// Dynamic pressure, Pa.
    pub q_pa: f64,
    /// Density 2 Q / U^2, kg/m^3.
    pub density_kg_m3: f64,
    /// One root per mode, in mode order.
    pub roots: Vec<PkRoot>,
}

/// Damping and frequency of every mode against dynamic pressure.
#[derive(Debug, Clone, PartialEq)]
pub struct PkSweep {
    /// Mach number.
    pub mach: f64,
    /// Velocity, m/s.
    pub velocity_m_s: f64,
    /// Reference semichord of k, m.
    pub b_ref_m: f64,
    /// The points, in the order of the dynamic pressures given.
    pub points: Vec<PkPoint>,
}

/// A flutter point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PkFlutterPoint {
    /// Flutter dynamic pressure, Pa.
    pub q_flutter_pa: f64,
    /// Flutter density 2 Q / U^2, kg/m^3.
    pub density_kg_m3: f64,
    /// Velocity, m/s.
    pub velocity_m_s: f64,
    /// Flutter frequency, Hz.
    pub frequency_hz: f64,
    /// Flutter reduced frequency omega b_ref / U (~0 means static divergence).
    pub reduced_frequency: f64,
    /// Index of the critical mode (the structural mode its root is tracked from).
    pub mode: usize,
    /// Scan interval that bracketed the crossing, Pa.
    pub bracket_q_pa: (f64, f64),
}

/// Outcome of a flutter search.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PkFlutterOutcome {
    /// A mode's damping crosses zero in the range.
    Flutter(PkFlutterPoint),
    /// Every mode stays stable over the range.
    NoFlutterInRange,
    /// A mode is already unstable at the lowest dynamic pressure.
    UnstableAtLowerBound {
        /// The mode.
        mode: usize,
        /// Its damping ratio there (negative).
        damping_ratio: f64,
    },
}

/// Result of [`pk_flutter`]: the outcome and the scan it was found from.
#[derive(Debug, Clone, PartialEq)]
pub struct PkFlutterResult {
    /// The outcome.
    pub outcome: PkFlutterOutcome,
    /// The scan table.
    pub scan: PkSweep,
}

/// What the p-k solution needs of an aerodynamic model: the modal structure and the
/// generalised aerodynamic forces per unit dynamic pressure `Qbar(k)` at any reduced
/// frequency (strip theory evaluates them directly, the doublet lattice interpolates a
/// table). Root tracking, k iteration and the flutter search are shared.
pub trait PkAero {
    /// Free-stream Mach number.
    fn mach(&self) -> f64;
    /// Reference semichord of k = omega b_ref / U, m.
    fn b_ref_m(&self) -> f64;
    /// The modal structure: M, K = omega^2 M, G = g omega M and the natural
    /// frequencies of each mode.
    fn matrices(&self) -> &ModalMatrices;
    /// `Qbar(k)` (n x n, `F = q_dyn Qbar q` for `q = q_hat e^(i omega t)`) into `out`,
    /// without allocating.
    fn qbar_into(&self, k: f64, out: &mut DMatrix<C64>);
    /// Number of modes.
    fn mode_count(&self) -> usize {
        self.matrices().mode_count()
    }
}

impl PkAero for StripModel {
    fn mach(&self) -> f64 {
        self.mach
    }
    fn b_ref_m(&self) -> f64 {
        self.b_ref_m
    }
    fn matrices(&self) -> &ModalMatrices {
        &self.matrices
    }
    fn qbar_into(&self, k: f64, out: &mut DMatrix<C64>) {
        StripModel::qbar_into(self, k, out)
    }
}

/// Reusable p-k solver for one aerodynamic model and velocity (owns its scratch memory).
#[derive(Debug, Clone)]
pub struct PkSolver<'a, A: PkAero + ?Sized = StripModel> {
    strip: &'a A,
    velocity: f64,
    opts: PkOptions,
    qbar: DMatrix<C64>,
    eig: EigWorkspace,
    /// The first-order matrix of the last [`PkSolver::eigenvalues`] call (column-major,
    /// kept because the eigenvalue solve destroys its copy): the eigenvectors are
    /// computed from it by inverse iteration.
    system: Vec<C64>,
}

/// Modal assurance criterion `|x^H y|^2 / (|x|^2 |y|^2)` of two complex vectors, in
/// [0, 1]; 0 if either is zero.
pub fn mac_complex(x: &[C64], y: &[C64]) -> f64 {
    let (mut dot, mut nx, mut ny) = (C64::new(0.0, 0.0), 0.0, 0.0);
    for (a, b) in x.iter().zip(y) {
        dot += a.conj() * b;
        nx += a.norm_sqr();
        ny += b.norm_sqr();
    }
    if nx == 0.0 || ny == 0.0 {
        0.0
    } else {
        (dot.norm_sqr() / (nx * ny)).clamp(0.0, 1.0)
    }
}

impl<'a, A: PkAero + ?Sized> PkSolver<'a, A> {
    /// Solver at velocity `velocity_m_s` (> 0).
    pub fn new(strip: &'a A, velocity_m_s: f64, opts: &PkOptions) -> Result<Self, StripError> {
        check_positive("velocity_m_s", velocity_m_s)?;
        check_positive("k_tolerance", opts.k_tolerance)?;
        check_positive("k_min", opts.k_min)?;
        if opts.max_iterations == 0 {
            return Err(StripError::Invalid {
                field: "max_iterations",
                value: 0.0,
            });
        }
        let n = strip.mode_count();
        Ok(Self {
            strip,
            velocity: velocity_m_s,
            opts: opts.clone(),
            qbar: DMatrix::zeros(n, n),
            eig: EigWorkspace::new(2 * n),
            system: vec![C64::new(0.0, 0.0); 4 * n * n],
        })
    }

    /// Natural roots i omega_j (the start of a sweep at Q = 0).
    pub fn natural_roots(&self) -> Vec<C64> {
        self.strip
            .matrices()
            .omega_rad_s
            .iter()
            .map(|&w| C64::new(0.0, w))
            .collect()
    }

    /// Fills the eigen workspace with the Hassig matrix at (k, Q) and solves it.
    fn eigenvalues(&mut self, k: f64, q_pa: f64) -> Result<(), StripError> {
        let sm = self.strip;
        let n = sm.mode_count();
        sm.qbar_into(k, &mut self.qbar);
        let damp_fac = q_pa * sm.b_ref_m() / (self.velocity * k);
        let mm = sm.matrices();
        let (mass, stiffness, damping) = (&mm.mass, &mm.stiffness, &mm.damping);
        let nn = 2 * n;
        let a = self.eig.matrix_mut();
        a.fill(C64::new(0.0, 0.0));
        for i in 0..n {
            a[i + nn * (n + i)] = C64::new(1.0, 0.0);
            let minv = 1.0 / mass[i];
            for j in 0..n {
                let qb = self.qbar[(i, j)];
                let kij = if i == j { stiffness[i] } else { 0.0 } - q_pa * qb.re;
                let gij = if i == j { damping[i] } else { 0.0 } - damp_fac * qb.im;
                a[(n + i) + nn * j] = C64::new(-minv * kij, 0.0);
                a[(n + i) + nn * (n + j)] = C64::new(-minv * gij, 0.0);
            }
        }
        self.system.copy_from_slice(a);
        self.eig.solve().map_err(|_| StripError::Eigen(nn))?;
        Ok(())
    }

    /// The modal part (the n displacement components of the state `[q; q']`) of the
    /// eigenvector of the last first-order matrix for its eigenvalue `lambda`: two steps
    /// of inverse iteration with the shift `lambda (1 + 1e-10)` (zeros if the shifted
    /// matrix is singular to working precision).
    fn eigenvector(&self, lambda: C64) -> Vec<C64> {
        let nn = 2 * self.strip.mode_count();
        let mut m = DMatrix::from_column_slice(nn, nn, &self.system);
        let shift = lambda * (1.0 + 1e-10) + C64::new(1e-12, 1e-12);
        for i in 0..nn {
            m[(i, i)] -= shift;
        }
        let lu = m.lu();
        let mut x = nalgebra::DVector::from_element(nn, C64::new(1.0, 0.0));
        for _ in 0..2 {
            let Some(y) = lu.solve(&x) else {
                return vec![C64::new(0.0, 0.0); nn / 2];
            };
            let norm = y.norm();
            if !(norm.is_finite() && norm > 0.0) {
                return vec![C64::new(0.0, 0.0); nn / 2];
            }
            x = y / C64::new(norm, 0.0);
        }
        x.as_slice()[..nn / 2].to_vec()
    }

    /// The root of one mode at dynamic pressure `q_pa`, iterated from `start`.
    pub fn solve_root(&mut self, mode: usize, q_pa: f64, start: C64) -> Result<PkRoot, StripError> {
        self.solve_root_tracked(mode, q_pa, start, None)
            .map(|(r, _)| r)
    }

    /// [`PkSolver::solve_root`] with the branch chosen by eigenvector continuity: with
    /// `shape` (the branch's modal eigenvector at the previous point), the first
    /// iteration takes the eigenvalue whose eigenvector is most like it (MAC), weighed
    /// by its distance from `start` (`exp(-(|p - start| / (0.5 |start|))^2 / 2)`, so
    /// that of two equally similar vectors the nearer root is taken); later iterations,
    /// and every iteration without `shape`, take the root nearest the current estimate.
    /// Returns the root and its modal eigenvector (for the next point).
    pub fn solve_root_tracked(
        &mut self,
        mode: usize,
        q_pa: f64,
        start: C64,
        shape: Option<&[C64]>,
    ) -> Result<(PkRoot, Vec<C64>), StripError> {
        let b_over_u = self.strip.b_ref_m() / self.velocity;
        let kmin = self.opts.k_min;
        let mut target = start;
        let mut k = (start.im.abs() * b_over_u).max(kmin);
        let mut converged = false;
        let mut iterations = 0;
        let mut p = start;
        // Fixed point k = phi(k) = Im p(k) b / U, accelerated by the secant method on
        // r(k) = phi(k) - k once two iterates exist (falls back to the plain update).
        let mut prev: Option<(f64, f64)> = None;
        for it in 0..self.opts.max_iterations {
            iterations = it + 1;
            self.eigenvalues(k, q_pa)?;
            match shape.filter(|_| it == 0) {
                // The root in the upper half plane whose eigenvector continues `shape`.
                Some(shape) => {
                    let scale = (0.5 * target.norm()).max(f64::MIN_POSITIVE);
                    let mut best = f64::NEG_INFINITY;
                    let values: Vec<C64> = self.eig.values().to_vec();
                    for z in values {
                        if z.im < -1e-12 * z.norm() {
                            continue;
                        }
                        let d = (z - target).norm() / scale;
                        let score = mac_complex(shape, &self.eigenvector(z)) * (-0.5 * d * d).exp();
                        if score > best {
                            best = score;
                            p = z;
                        }
                    }
                }
                // Root in the upper half plane nearest the current estimate.
                None => {
                    let mut best = f64::INFINITY;
                    for &z in self.eig.values() {
                        if z.im < -1e-12 * z.norm() {
                            continue;
                        }
                        let d = (z - target).norm();
                        if d < best {
                            best = d;
                            p = z;
                        }
                    }
                }
            }
            target = p;
            let phi = (p.im * b_over_u).max(kmin);
            let r = phi - k;
            if r.abs() <= self.opts.k_tolerance * k.max(kmin) {
                converged = true;
                break;
            }
            let mut k_next = phi;
            if let Some((kp, rp)) = prev {
                let den = r - rp;
                if den != 0.0 {
                    let ks = k - r * (k - kp) / den;
                    // Accept the secant step only if it stays near the plain update.
                    if ks.is_finite() && ks > 0.0 && (ks - phi).abs() <= 2.0 * r.abs() {
                        k_next = ks;
                    }
                }
            }
            prev = Some((k, r));
            k = k_next.max(kmin);
        }
        let norm = p.norm();
        let vector = self.eigenvector(p);
        let root = PkRoot {
            mode,
            p,
            frequency_hz: p.im / (2.0 * PI),
            damping_ratio: if norm > 0.0 { -p.re / norm } else { 0.0 },
            damping_g: if p.im > 0.0 {
                2.0 * p.re / p.im
            } else {
                f64::INFINITY
            },
            reduced_frequency: p.im * b_over_u,
            converged,
            iterations,
        };
        Ok((root, vector))
    }

    /// All roots at `q_pa`, each started from `starts[mode]`.
    pub fn solve_all(&mut self, q_pa: f64, starts: &[C64]) -> Result<Vec<PkRoot>, StripError> {
        (0..starts.len())
            .map(|j| self.solve_root(j, q_pa, starts[j]))
            .collect()
    }

    fn point(&self, q_pa: f64, roots: Vec<PkRoot>) -> PkPoint {
        PkPoint {
            q_pa,
            density_kg_m3: 2.0 * q_pa / (self.velocity * self.velocity),
            roots,
        }
    }

    /// Every branch at `q_pa`, each started from `starts[mode]` and continued by
    /// eigenvector continuity from `shapes[mode]` (updated to the new eigenvectors).
    fn solve_all_tracked(
        &mut self,
        q_pa: f64,
        starts: &[C64],
        shapes: &mut [Vec<C64>],
    ) -> Result<Vec<PkRoot>, StripError> {
        (0..starts.len())
            .map(|j| {
                let (r, v) = self.solve_root_tracked(j, q_pa, starts[j], Some(&shapes[j]))?;
                shapes[j] = v;
                Ok(r)
            })
            .collect()
    }

    /// Roots at each dynamic pressure of `q_values`, each branch tracked by continuity
    /// of its eigenvector (MAC against the previous point's, weighed by the distance of
    /// the root from the previous one; [`PkSolver::solve_root_tracked`]), not by sorting
    /// frequencies, so branches that cross in frequency keep their identity. Each point
    /// starts from the previous one; the first is reached from Q = 0 in 4 steps; the
    /// branches start from the structural modes (unit vectors).
    pub fn sweep(&mut self, q_values: &[f64]) -> Result<Vec<PkPoint>, StripError> {
        let mut starts = self.natural_roots();
        let n = starts.len();
        let mut shapes: Vec<Vec<C64>> = (0..n)
            .map(|j| {
                (0..n)
                    .map(|i| C64::new(if i == j { 1.0 } else { 0.0 }, 0.0))
                    .collect()
            })
            .collect();
        let mut points = Vec::with_capacity(q_values.len());
        for (idx, &q) in q_values.iter().enumerate() {
            if !(q.is_finite() && q >= 0.0) {
                return Err(StripError::Invalid {
                    field: "q_values",
                    value: q,
                });
            }
            if idx == 0 && q > 0.0 {
                for s in 1..4 {
                    let qs = q * s as f64 / 4.0;
                    let r = self.solve_all_tracked(qs, &starts, &mut shapes)?;
                    starts = r.iter().map(|r| r.p).collect();
                }
            }
            let roots = self.solve_all_tracked(q, &starts, &mut shapes)?;
            starts = roots.iter().map(|r| r.p).collect();
            points.push(self.point(q, roots));
        }
        Ok(points)
    }
}

/// p-k roots of every mode at each dynamic pressure in `q_values` (Pa, >= 0) at Mach
/// `mach` and velocity `velocity_m_s`.
pub fn pk_sweep(
    model: &ModalModel,
    planform: &Planform,
    mach: f64,
    velocity_m_s: f64,
    q_values: &[f64],
    opts: &PkOptions,
) -> Result<PkSweep, StripError> {
    let sm = StripModel::new(model, planform, mach, &opts.strip)?;
    pk_sweep_model(&sm, velocity_m_s, q_values, opts)
}

/// [`pk_sweep`] on a prepared aerodynamic model.
pub fn pk_sweep_model<A: PkAero + ?Sized>(
    sm: &A,
    velocity_m_s: f64,
    q_values: &[f64],
    opts: &PkOptions,
) -> Result<PkSweep, StripError> {
    let mut solver = PkSolver::new(sm, velocity_m_s, opts)?;
    let points = solver.sweep(q_values)?;
    Ok(PkSweep {
        mach: sm.mach(),
        velocity_m_s,
        b_ref_m: sm.b_ref_m(),
        points,
    })
}

/// Lowest dynamic pressure in `[q_min_pa, q_max_pa]` (0 < q_min < q_max) at which a
/// mode's damping ratio crosses zero, from a scan of `opts.scan_points` equally spaced
/// dynamic pressures refined by Brent's method to `opts.q_rel_tolerance`.
pub fn pk_flutter(
    model: &ModalModel,
    planform: &Planform,
    mach: f64,
    velocity_m_s: f64,
    q_min_pa: f64,
    q_max_pa: f64,
    opts: &PkOptions,
) -> Result<PkFlutterResult, StripError> {
    let sm = StripModel::new(model, planform, mach, &opts.strip)?;
    pk_flutter_model(&sm, velocity_m_s, q_min_pa, q_max_pa, opts)
}

/// [`pk_flutter`] on a prepared aerodynamic model.
pub fn pk_flutter_model<A: PkAero + ?Sized>(
    sm: &A,
    velocity_m_s: f64,
    q_min_pa: f64,
    q_max_pa: f64,
    opts: &PkOptions,
) -> Result<PkFlutterResult, StripError> {
    check_positive("q_min_pa", q_min_pa)?;
    check_positive("q_max_pa", q_max_pa)?;
    if q_max_pa <= q_min_pa {
        return Err(StripError::Invalid {
            field: "q_max_pa (must exceed q_min_pa)",
            value: q_max_pa,
        });
    }
    if opts.scan_points < 2 {
        return Err(StripError::Invalid {
            field: "scan_points",
            value: opts.scan_points as f64,
        });
    }
    check_positive("q_rel_tolerance", opts.q_rel_tolerance)?;
    let ns = opts.scan_points;
    let qs: Vec<f64> = (0..ns)
        .map(|i| q_min_pa + (q_max_pa - q_min_pa) * i as f64 / (ns - 1) as f64)
        .collect();
    let mut solver = PkSolver::new(sm, velocity_m_s, opts)?;
    let points = solver.sweep(&qs)?;
    let scan = PkSweep {
        mach: sm.mach(),
        velocity_m_s,
        b_ref_m: sm.b_ref_m(),
        points,
    };
    let first = &scan.points[0];
    if let Some(r) = first.roots.iter().find(|r| r.damping_ratio <= 0.0) {
        return Ok(PkFlutterResult {
            outcome: PkFlutterOutcome::UnstableAtLowerBound {
                mode: r.mode,
                damping_ratio: r.damping_ratio,
            },
            scan,
        });
    }
    for w in 0..ns - 1 {
        let (lo, hi) = (&scan.points[w], &scan.points[w + 1]);
        let mut best: Option<PkFlutterPoint> = None;
        for j in 0..lo.roots.len() {
            let (zl, zh) = (lo.roots[j].damping_ratio, hi.roots[j].damping_ratio);
            if !(zl > 0.0 && zh <= 0.0) {
                continue;
            }
            let (pl, ph) = (lo.roots[j].p, hi.roots[j].p);
            let (ql, qh) = (lo.q_pa, hi.q_pa);
            let start = |q: f64| pl + (ph - pl) * ((q - ql) / (qh - ql));
            let mut err = None;
            let mut f = |q: f64| match solver.solve_root(j, q, start(q)) {
                Ok(r) => r.damping_ratio,
                Err(e) => {
                    err = Some(e);
                    f64::NAN
                }
            };
            let qf = brent(
                &mut f,
                ql,
                qh,
                zl,
                zh,
                opts.q_rel_tolerance * 0.25 * ql,
                200,
            );
            if let Some(e) = err {
                return Err(e);
            }
            let r = solver.solve_root(j, qf, start(qf))?;
            let cand = PkFlutterPoint {
                q_flutter_pa: qf,
                density_kg_m3: 2.0 * qf / (velocity_m_s * velocity_m_s),
                velocity_m_s,
                frequency_hz: r.frequency_hz,
                reduced_frequency: r.reduced_frequency,
                mode: j,
                bracket_q_pa: (ql, qh),
            };
            if best.is_none_or(|b| cand.q_flutter_pa < b.q_flutter_pa) {
                best = Some(cand);
            }
        }
        if let Some(b) = best {
            return Ok(PkFlutterResult {
                outcome: PkFlutterOutcome::Flutter(b),
                scan,
            });
        }
    }
    Ok(PkFlutterResult {
        outcome: PkFlutterOutcome::NoFlutterInRange,
        scan,
    })
}

/// Brent's root finder on [a, b] with f(a) = fa, f(b) = fb of opposite signs (or one
/// zero); stops when the bracket is below `xtol` (absolute). Returns the best estimate.
pub(crate) fn brent(
    f: &mut dyn FnMut(f64) -> f64,
    a: f64,
    b: f64,
    fa: f64,
    fb: f64,
    xtol: f64,
    max_iter: usize,
) -> f64 {
    let (mut a, mut b, mut fa, mut fb) = (a, b, fa, fb);
    if fa == 0.0 {
        return a;
    }
    if fb == 0.0 {
        return b;
    }
    let mut c = a;
    let mut fc = fa;
    let mut d = b - a;
    let mut e = d;
    for _ in 0..max_iter {
        if fb.signum() == fc.signum() {
            c = a;
            fc = fa;
            d = b - a;
            e = d;
        }
        if fc.abs() < fb.abs() {
            a = b;
            b = c;
            c = a;
            fa = fb;
            fb = fc;
            fc = fa;
        }
        let tol = 2.0 * f64::EPSILON * b.abs() + 0.5 * xtol;
        let m = 0.5 * (c - b);
        if m.abs() <= tol || fb == 0.0 {
            return b;
        }
        if e.abs() >= tol && fa.abs() > fb.abs() {
            let s = fb / fa;
            let (mut p, mut q);
            if a == c {
                p = 2.0 * m * s;
                q = 1.0 - s;
            } else {
                let qq = fa / fc;
                let r = fb / fc;
                p = s * (2.0 * m * qq * (qq - r) - (b - a) * (r - 1.0));
                q = (qq - 1.0) * (r - 1.0) * (s - 1.0);
            }
            if p > 0.0 {
                q = -q;
            } else {
                p = -p;
            }
            if 2.0 * p < (3.0 * m * q - (tol * q).abs()).min((e * q).abs()) {
                e = d;
                d = p / q;
            } else {
                d = m;
                e = m;
            }
        } else {
            d = m;
            e = m;
        }
        a = b;
        fa = fb;
        b += if d.abs() > tol { d } else { tol * m.signum() };
        fb = f(b);
        if fb.is_nan() {
            return b;
        }
    }
    b
}

#[cfg(test)]
mod tests {
    use super::super::testmodels::*;
    use super::super::TheodorsenModel;
    use super::*;

    /// Two modes (10 and 12 rad/s, unit masses) whose aerodynamic stiffness moves them
    /// towards each other and past: K_eff = [[100 + 0.01 Q, -e Q], [-e Q, 144 - 0.01 Q]]
    /// (e = 5e-4; crossing near Q = 2200 Pa), light aerodynamic damping (Qbar_I = d k,
    /// d = -0.002 and -0.001, b = 1 m, U = 100 m/s).
    struct CrossingModes {
        m: ModalMatrices,
    }
    const E: f64 = 5e-4;
    impl PkAero for CrossingModes {
        fn mach(&self) -> f64 {
            0.0
        }
        fn b_ref_m(&self) -> f64 {
            1.0
        }
        fn matrices(&self) -> &ModalMatrices {
            &self.m
        }
        fn qbar_into(&self, k: f64, out: &mut DMatrix<C64>) {
            out[(0, 0)] = C64::new(-0.01, -0.002 * k);
            out[(1, 1)] = C64::new(0.01, -0.001 * k);
            out[(0, 1)] = C64::new(E, 0.0);
            out[(1, 0)] = C64::new(E, 0.0);
        }
    }

    /// Q steps 0, 1000, 3400 Pa: the branches swap frequencies between the last two
    /// (10.49/11.58 rad/s -> 11.58/10.49), so the root nearest the previous one is the
    /// other branch's. Tracked by eigenvector, branch 0 (structural mode 1) must be the
    /// upper root at 3400 Pa: the square roots of the eigenvalues of the undamped K_eff
    /// (closed form for a symmetric 2 x 2), within 0.5 % (the aerodynamic damping, zeta
    /// < 0.005, moves them by less), and the nearest-root rule is shown to swap them.
    #[test]
    fn branches_crossing_in_frequency_keep_their_identity() {
        let aero = CrossingModes {
            m: ModalMatrices {
                mass: vec![1.0, 1.0],
                stiffness: vec![100.0, 144.0],
                damping: vec![0.0, 0.0],
                omega_rad_s: vec![10.0, 12.0],
            },
        };
        let mut solver = PkSolver::new(&aero, 100.0, &PkOptions::default()).unwrap();
        let pts = solver.sweep(&[0.0, 1000.0, 3400.0]).unwrap();
        let undamped = |q: f64| {
            let (a, d, b) = (100.0 + 0.01 * q, 144.0 - 0.01 * q, -E * q);
            let mid = 0.5 * (a + d);
            let r = (0.25 * (a - d) * (a - d) + b * b).sqrt();
            ((mid - r).sqrt(), (mid + r).sqrt())
        };
        let (lo, hi) = undamped(1000.0);
        let w = |p: &PkPoint, j: usize| p.roots[j].p.im;
        assert!((w(&pts[1], 0) / lo - 1.0).abs() < 5e-3, "{:?}", pts[1]);
        assert!((w(&pts[1], 1) / hi - 1.0).abs() < 5e-3, "{:?}", pts[1]);
        let (lo, hi) = undamped(3400.0);
        assert!((w(&pts[2], 0) / hi - 1.0).abs() < 5e-3, "{:?}", pts[2]);
        assert!((w(&pts[2], 1) / lo - 1.0).abs() < 5e-3, "{:?}", pts[2]);
        for r in &pts[2].roots {
            assert!(
                r.converged && r.damping_ratio > 0.0 && r.damping_ratio < 0.005,
                "{r:?}"
            );
        }
        // The nearest-root rule from the same start takes the other branch.
        let near = solver.solve_root(0, 3400.0, pts[1].roots[0].p).unwrap();
        assert!((near.p.im / lo - 1.0).abs() < 5e-3, "{near:?}");
    }

    #[test]
    fn brent_finds_roots() {
        // cos(x) = x at 0.739085133215160641655 (Dottie number); tol 1e-12.
        let mut f = |x: f64| x.cos() - x;
        let r = brent(&mut f, 0.0, 1.0, 1.0, 1.0f64.cos() - 1.0, 1e-13, 100);
        assert!((r - 0.739_085_133_215_160_6).abs() < 1e-12);
    }

    /// Flutter speed of the typical section at fixed density by bisection on U using the
    /// p-k roots (the published problem is at fixed mass ratio).
    fn typical_section_flutter(ts: &TypicalSection, model: TheodorsenModel) -> (f64, f64) {
        let (mm, planform) = ts.modal_model();
        let opts = PkOptions {
            strip: StripOptions {
                strips: 1,
                theodorsen: model,
                ..StripOptions::default()
            },
            ..PkOptions::default()
        };
        let sm = StripModel::new(&mm, &planform, 0.0, &opts.strip).unwrap();
        let rho = ts.density();
        let min_zeta = |u: f64| -> (f64, f64) {
            let q = 0.5 * rho * u * u;
            let mut s = PkSolver::new(&sm, u, &opts).unwrap();
            // Continuation in Q at fixed U from vacuum.
            let pts = s.sweep(&[q]).unwrap();
            let r = pts[0]
                .roots
                .iter()
                .min_by(|a, b| a.damping_ratio.partial_cmp(&b.damping_ratio).unwrap())
                .copied()
                .unwrap();
            (r.damping_ratio, r.frequency_hz * 2.0 * PI)
        };
        let scale = ts.b * ts.omega_theta;
        let (mut lo, mut hi) = (0.5 * scale, 4.0 * scale);
        assert!(min_zeta(lo).0 > 0.0 && min_zeta(hi).0 < 0.0);
        for _ in 0..60 {
            let mid = 0.5 * (lo + hi);
            if min_zeta(mid).0 > 0.0 {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        let (_, w) = min_zeta(hi);
        (hi / scale, w / ts.omega_theta)
    }

    #[test]
    fn hodges_pierce_typical_section() {
        // Hodges & Pierce, Introduction to Structural Dynamics and Aeroelasticity
        // (2nd ed., 2011), section 5.5, p-k with Theodorsen's C(k) for a = -1/5,
        // e = -1/10, mu = 20, r^2 = 6/25, sigma = 2/5: U_F / (b omega_theta) ~ 2.17
        // (quoted to 3 figures). Tolerance 1 %: the published value is read to three
        // figures and the book's strip is 2-D incompressible, exactly our 1-strip model.
        let ts = TypicalSection::hodges_pierce();
        let (uf, wf) = typical_section_flutter(&ts, TheodorsenModel::Exact);
        eprintln!("H&P typical section: U_F/(b w_theta) = {uf:.5}, w_F/w_theta = {wf:.5}");
        assert!((uf / 2.17 - 1.0).abs() < 0.01, "U_F = {uf}");
        // Independent reference to more digits: the classical flutter determinant in the
        // Smilg-Wasserman coefficients (methods.md section 5), solved in mpmath at 25
        // digits as a quadratic in X = (omega_theta/omega)^2 (1 + i g) with g = 0:
        // U_F/(b omega_theta) = 2.183915, omega_F/omega_theta = 0.648984. Tolerance 1e-5
        // relative (bisection to 2^-60 and p-k k-tolerance 1e-11).
        assert!((uf / 2.183_915 - 1.0).abs() < 1e-5, "U_F = {uf}");
        assert!((wf / 0.648_984 - 1.0).abs() < 1e-5, "w_F = {wf}");
        // The flutter frequency must lie between the uncoupled plunge and pitch
        // frequencies (coalescence flutter).
        assert!(wf > ts.sigma && wf < 1.0, "w_F = {wf}");
    }

    #[test]
    fn vacuum_roots_are_natural_frequencies() {
        // At Q -> 0 the p-k roots are i omega_j exactly (g = 0): tolerance 1e-9 relative.
        let (model, planform) = cantilever_model(0.2);
        let sw = pk_sweep(
            &model,
            &planform,
            0.5,
            120.0,
            &[1e-12],
            &PkOptions::default(),
        )
        .unwrap();
        for (j, r) in sw.points[0].roots.iter().enumerate() {
            assert!((r.p.im / model.omega_rad_s[j] - 1.0).abs() < 1e-9);
            assert!(r.damping_ratio.abs() < 1e-9 && r.converged);
        }
    }

    #[test]
    fn structural_damping_shows_in_vacuum() {
        // With G = g omega M (Eq. 27) the vacuum damping ratio is g/2; tolerance 1e-9.
        let (model, planform) = cantilever_model_g(0.2, 0.03);
        let sw = pk_sweep(
            &model,
            &planform,
            0.0,
            120.0,
            &[1e-12],
            &PkOptions::default(),
        )
        .unwrap();
        for r in &sw.points[0].roots {
            assert!(
                (r.damping_ratio - 0.015).abs() < 1e-9,
                "{}",
                r.damping_ratio
            );
        }
    }

    #[test]
    fn cantilever_flutter_and_no_flutter() {
        let (model, planform) = cantilever_model(0.2);
        let opts = PkOptions::default();
        let t0 = std::time::Instant::now();
        let res = pk_flutter(&model, &planform, 0.5, 150.0, 200.0, 40_000.0, &opts).unwrap();
        let dt = t0.elapsed();
        eprintln!("pk_flutter 6 modes, 40 strips: {:?}", dt);
        let PkFlutterOutcome::Flutter(f) = res.outcome else {
            panic!("expected flutter, got {:?}", res.outcome)
        };
        eprintln!("{f:?}");
        // The zero-damping point: re-solving at Q_f (1 +- 1e-4) must bracket zero
        // damping of the critical mode (Q_f converged to 1e-6 relative).
        let sm = StripModel::new(&model, &planform, 0.5, &opts.strip).unwrap();
        let pts = pk_sweep_model(
            &sm,
            150.0,
            &[f.q_flutter_pa * (1.0 - 1e-4), f.q_flutter_pa * (1.0 + 1e-4)],
            &opts,
        )
        .unwrap();
        assert!(pts.points[0].roots[f.mode].damping_ratio > 0.0);
        assert!(pts.points[1].roots[f.mode].damping_ratio < 0.0);
        // Same search with a range that ends below Q_f: no flutter, typed.
        let none = pk_flutter(
            &model,
            &planform,
            0.5,
            150.0,
            200.0,
            0.9 * f.q_flutter_pa,
            &opts,
        )
        .unwrap();
        assert_eq!(none.outcome, PkFlutterOutcome::NoFlutterInRange);
        // Above Q_f at the lower bound: unstable at the lower bound.
        let above = pk_flutter(
            &model,
            &planform,
            0.5,
            150.0,
            1.02 * f.q_flutter_pa,
            1.1 * f.q_flutter_pa,
            &opts,
        )
        .unwrap();
        assert!(matches!(
            above.outcome,
            PkFlutterOutcome::UnstableAtLowerBound { .. }
        ));
        // Prandtl-Glauert raises the circulatory loads: flutter Q at Mach 0.8 is lower.
        let m8 = pk_flutter(&model, &planform, 0.8, 150.0, 200.0, 40_000.0, &opts).unwrap();
        let PkFlutterOutcome::Flutter(f8) = m8.outcome else {
            panic!()
        };
        assert!(f8.q_flutter_pa < f.q_flutter_pa);
    }
}
