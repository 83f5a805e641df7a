//! Time-domain linear aeroelastic model: modal structure + strip theory with the Wagner
//! function in R.T. Jones' two-lag form, `phi(s) = 1 - 0.165 e^(-0.0455 s) - 0.335 e^(-0.3 s)`
//! (s = U t / b_s, semichords of the strip travelled), as a first-order system x' = A x.
//!
//! State `x = (q (n), qdot (n), z (2 per strip))`. For strip s with downwash at the
//! three-quarter chord `Qw = h' + U alpha + b (1/2 - a) alpha'` (m/s; h down, alpha nose
//! up, as in the frequency domain) the lag states obey `z_l' = -beta_l z_l + Qw`,
//! `beta_l = b_l U / b_s`, and the circulatory lift per unit span is
//! `L_c = rho U b a0 [(1 - A1 - A2) Qw + A1 beta_1 z_1 + A2 beta_2 z_2]`, the inverse
//! Laplace transform of `rho U b a0 C_Jones(p b/U) Qw`; `a0` is the strip's circulatory
//! lift slope (2 pi / sqrt(1 - M^2), the same Prandtl-Glauert scaling as the frequency
//! domain, or a [`super::SectionCorrection`]). Its moment about the axis is
//! `L_c * cp_arm`. The non-circulatory terms are Theodorsen's
//! `pi rho b^2 (h'' + U alpha' - b a alpha'')` and
//! `pi rho b^2 (b a h'' - U b (1/2 - a) alpha' - b^2 (1/8 + a^2) alpha'')`.
//! The apparent-mass terms are moved to the left-hand side: `(M - M_app) q'' = ...`.
//! Structural damping G = diag(g omega M) (Eq. 27). The lift-deficiency option of the
//! strip options is ignored here: the time domain is always Jones' (its frequency
//! response is [`super::TheodorsenModel::Jones`]).

use super::eig::EigWorkspace;
use super::theodorsen::{JONES_A, JONES_B};
use super::{check_positive, StripError, StripModel, StripOptions, C64};
use crate::structure::ModalModel;
use flutter_proto::case::Planform;
use nalgebra::DMatrix;
use std::f64::consts::PI;

/// The continuous-time strip aeroelastic system at one flight condition.
#[derive(Debug, Clone)]
pub struct StripTimeModel {
    n: usize,
    lags: usize,
    /// Free-stream velocity, m/s.
    pub velocity_m_s: f64,
    /// Air density, kg/m^3.
    pub density_kg_m3: f64,
    /// Continuous state matrix.
    a: DMatrix<f64>,
    /// Output matrix: rows 0..n generalised forces (N), n total lift (N, up), n + 1
    /// moment about the root-chord quarter point (N m, nose up).
    y: DMatrix<f64>,
}

/// Discrete-time propagator x_{k+1} = exp(A dt) x_k of a [`StripTimeModel`].
#[derive(Debug, Clone)]
pub struct StripTimeStepper {
    n: usize,
    /// Time step, s.
    pub dt_s: f64,
    ad: DMatrix<f64>,
    y: DMatrix<f64>,
}

impl StripTimeModel {
    /// Builds the system for `model` on `planform` at Mach `mach`, velocity
    /// `velocity_m_s` (> 0) and density `density_kg_m3` (>= 0).
    pub fn new(
        model: &ModalModel,
        planform: &Planform,
        mach: f64,
        velocity_m_s: f64,
        density_kg_m3: f64,
        opts: &StripOptions,
    ) -> Result<Self, StripError> {
        let sm = StripModel::new(model, planform, mach, opts)?;
        Self::from_strip(&sm, velocity_m_s, density_kg_m3)
    }

    /// [`Self::new`] on a prepared strip model.
    pub fn from_strip(
        sm: &StripModel,
        velocity_m_s: f64,
        density_kg_m3: f64,
    ) -> Result<Self, StripError> {
        check_positive("velocity_m_s", velocity_m_s)?;
        if !(density_kg_m3.is_finite() && density_kg_m3 >= 0.0) {
            return Err(StripError::Invalid {
                field: "density_kg_m3",
                value: density_kg_m3,
            });
        }
        let n = sm.mode_count();
        let ns = sm.strip_count();
        let lags = 2 * ns;
        let nx = 2 * n + lags;
        let u = velocity_m_s;
        let rho = density_kg_m3;
        // Rows over the extended variables (q, qdot, z) plus separate qddot rows.
        // Generalised forces: fx (n x nx) on x, fa (n x n) on qddot.
        let mut fx = DMatrix::<f64>::zeros(n, nx);
        let mut fa = DMatrix::<f64>::zeros(n, n);
        // Total lift and moment rows.
        let mut lx = vec![0.0; nx];
        let mut la = vec![0.0; n];
        let mut mx = vec![0.0; nx];
        let mut ma = vec![0.0; n];
        let mut a = DMatrix::<f64>::zeros(nx, nx);
        // Per-strip scratch rows: lift and moment per unit span on x and on qddot.
        let mut sl_x = vec![0.0; nx];
        let mut sl_a = vec![0.0; n];
        let mut sm_x = vec![0.0; nx];
        let mut sm_a = vec![0.0; n];
        let c0 = 1.0 - JONES_A[0] - JONES_A[1];
        for (s, st) in sm.strips.iter().enumerate() {
            let b = st.b_m;
            let aa = st.a;
            let nc = PI * rho * b * b;
            let circ = rho * u * b * st.lift_slope;
            sl_x.fill(0.0);
            sl_a.fill(0.0);
            sm_x.fill(0.0);
            sm_a.fill(0.0);
            for j in 0..n {
                let h = sm.h[j * ns + s];
                let al = sm.alpha[j * ns + s];
                // Qw coefficients on q_j and qdot_j.
                let qw_q = u * al;
                let qw_d = h + b * (0.5 - aa) * al;
                // Lag equations z_l' = -beta_l z_l + Qw.
                for l in 0..2 {
                    let r = 2 * n + 2 * s + l;
                    a[(r, j)] = qw_q;
                    a[(r, n + j)] = qw_d;
                }
                // Non-circulatory lift: h'' + U alpha' - b a alpha''.
                sl_a[j] += nc * (h - b * aa * al);
                sl_x[n + j] += nc * u * al;
                // Non-circulatory moment: b a h'' - U b (1/2 - a) alpha' - b^2 (1/8 + a^2) alpha''.
                sm_a[j] += nc * (b * aa * h - b * b * (0.125 + aa * aa) * al);
                sm_x[n + j] += -nc * u * b * (0.5 - aa) * al;
                // Circulatory direct part c0 Qw.
                sl_x[j] += circ * c0 * qw_q;
                sl_x[n + j] += circ * c0 * qw_d;
                sm_x[j] += circ * c0 * qw_q * st.cp_arm_m;
                sm_x[n + j] += circ * c0 * qw_d * st.cp_arm_m;
            }
            for l in 0..2 {
                let r = 2 * n + 2 * s + l;
                let beta = JONES_B[l] * u / b;
                a[(r, r)] = -beta;
                sl_x[r] += circ * JONES_A[l] * beta;
                sm_x[r] += circ * JONES_A[l] * beta * st.cp_arm_m;
            }
            // Generalised forces F_i += dy (-h_i L + alpha_i M).
            for i in 0..n {
                let wi = -sm.h[i * ns + s] * st.dy_m;
                let ai = sm.alpha[i * ns + s] * st.dy_m;
                for c in 0..nx {
                    fx[(i, c)] += wi * sl_x[c] + ai * sm_x[c];
                }
                for c in 0..n {
                    fa[(i, c)] += wi * sl_a[c] + ai * sm_a[c];
                }
            }
            let arm = sm.moment_ref_x_m - st.x_ref_m;
            for c in 0..nx {
                lx[c] += st.dy_m * sl_x[c];
                mx[c] += st.dy_m * (sm_x[c] + arm * sl_x[c]);
            }
            for c in 0..n {
                la[c] += st.dy_m * sl_a[c];
                ma[c] += st.dy_m * (sm_a[c] + arm * sl_a[c]);
            }
        }
        // (M - M_app) qddot = (F_x - [K G 0]) x.
        let mut meff = -fa.clone();
        let mut rhs = fx.clone();
        for i in 0..n {
            meff[(i, i)] += sm.matrices.mass[i];
            rhs[(i, i)] -= sm.matrices.stiffness[i];
            rhs[(i, n + i)] -= sm.matrices.damping[i];
        }
        let lu = meff.lu();
        let acc = lu.solve(&rhs).ok_or(StripError::Invalid {
            field: "effective mass M - M_app (singular)",
            value: rho,
        })?;
        for i in 0..n {
            a[(i, n + i)] = 1.0;
            for c in 0..nx {
                a[(n + i, c)] = acc[(i, c)];
            }
        }
        // Outputs with qddot = acc x.
        let mut y = DMatrix::<f64>::zeros(n + 2, nx);
        let fy = &fx + &fa * &acc;
        y.view_mut((0, 0), (n, nx)).copy_from(&fy);
        for c in 0..nx {
            let mut l = lx[c];
            let mut m = mx[c];
            for j in 0..n {
                l += la[j] * acc[(j, c)];
                m += ma[j] * acc[(j, c)];
            }
            y[(n, c)] = l;
            y[(n + 1, c)] = m;
        }
        Ok(Self {
            n,
            lags,
            velocity_m_s,
            density_kg_m3,
            a,
            y,
        })
    }

    /// Number of modes.
    pub fn mode_count(&self) -> usize {
        self.n
    }

    /// State dimension 2 n + 2 strips.
    pub fn state_dim(&self) -> usize {
        2 * self.n + self.lags
    }

    /// The continuous state matrix A of x' = A x.
    pub fn continuous_matrix(&self) -> &DMatrix<f64> {
        &self.a
    }

    /// Output matrix (n + 2 rows: generalised forces N, lift N up, moment N m nose up
    /// about the root-chord quarter point).
    pub fn output_matrix(&self) -> &DMatrix<f64> {
        &self.y
    }

    /// Eigenvalues of A, 1/s (unordered).
    pub fn eigenvalues(&self) -> Result<Vec<C64>, StripError> {
        let nx = self.state_dim();
        let mut ws = EigWorkspace::new(nx);
        for (d, s) in ws.matrix_mut().iter_mut().zip(self.a.iter()) {
            *d = C64::new(*s, 0.0);
        }
        ws.solve()
            .map(|v| v.to_vec())
            .map_err(|_| StripError::Eigen(nx))
    }

    /// Initial state with generalised displacements `q0`, velocities `qdot0` and the
    /// aerodynamic lags at rest (a Wagner start).
    pub fn initial_state(&self, q0: &[f64], qdot0: &[f64]) -> Result<Vec<f64>, StripError> {
        if q0.len() != self.n || qdot0.len() != self.n {
            return Err(StripError::ModeCount {
                field: "initial state",
                got: q0.len().min(qdot0.len()),
                expected: self.n,
            });
        }
        let mut x = vec![0.0; self.state_dim()];
        x[..self.n].copy_from_slice(q0);
        x[self.n..2 * self.n].copy_from_slice(qdot0);
        Ok(x)
    }

    /// Discretisation with the exact matrix exponential exp(A dt), dt > 0 in s.
    pub fn discretize(&self, dt_s: f64) -> Result<StripTimeStepper, StripError> {
        check_positive("dt_s", dt_s)?;
        let ad = (&self.a * dt_s).exp();
        if ad.iter().any(|v| !v.is_finite()) {
            return Err(StripError::Invalid {
                field: "dt_s (matrix exponential not finite)",
                value: dt_s,
            });
        }
        Ok(StripTimeStepper {
            n: self.n,
            dt_s,
            ad,
            y: self.y.clone(),
        })
    }
}

fn matvec(m: &DMatrix<f64>, x: &[f64], out: &mut [f64]) {
    out.fill(0.0);
    let nr = m.nrows();
    for (c, &xc) in x.iter().enumerate() {
        if xc == 0.0 {
            continue;
        }
        let col = &m.as_slice()[c * nr..(c + 1) * nr];
        for (o, v) in out.iter_mut().zip(col) {
            *o += v * xc;
        }
    }
}

impl StripTimeStepper {
    /// State dimension.
    pub fn state_dim(&self) -> usize {
        self.ad.nrows()
    }

    /// Number of modes.
    pub fn mode_count(&self) -> usize {
        self.n
    }

    /// One step: x_next = exp(A dt) x. Both slices of length [`Self::state_dim`].
    pub fn step(&self, x: &[f64], x_next: &mut [f64]) -> Result<(), StripError> {
        let nx = self.state_dim();
        if x.len() != nx || x_next.len() != nx {
            return Err(StripError::ModeCount {
                field: "state vector",
                got: x.len().min(x_next.len()),
                expected: nx,
            });
        }
        matvec(&self.ad, x, x_next);
        Ok(())
    }

    /// Generalised displacements of a state.
    pub fn q<'x>(&self, x: &'x [f64]) -> &'x [f64] {
        &x[..self.n.min(x.len())]
    }

    /// Generalised velocities of a state.
    pub fn qdot<'x>(&self, x: &'x [f64]) -> &'x [f64] {
        &x[self.n.min(x.len())..(2 * self.n).min(x.len())]
    }

    /// Outputs of a state: generalised aerodynamic forces (N) into `force` (length n),
    /// returns (total lift of the half wing N positive up, moment about the root-chord
    /// quarter point N m nose up). No allocation.
    pub fn outputs(&self, x: &[f64], force: &mut [f64]) -> Result<(f64, f64), StripError> {
        let nx = self.state_dim();
        if x.len() != nx || force.len() != self.n {
            return Err(StripError::ModeCount {
                field: "state vector / force buffer",
                got: x.len(),
                expected: nx,
            });
        }
        let nr = self.y.nrows();
        force.fill(0.0);
        let mut lift = 0.0;
        let mut moment = 0.0;
        for (c, &xc) in x.iter().enumerate() {
            let col = &self.y.as_slice()[c * nr..(c + 1) * nr];
            for i in 0..self.n {
                force[i] += col[i] * xc;
            }
            lift += col[self.n] * xc;
            moment += col[self.n + 1] * xc;
        }
        Ok((lift, moment))
    }
}

#[cfg(test)]
mod tests {
    use super::super::pk::{brent, pk_flutter, PkFlutterOutcome, PkOptions};
    use super::super::testmodels::*;
    use super::super::TheodorsenModel;
    use super::*;

    fn max_re(m: &StripTimeModel) -> f64 {
        m.eigenvalues()
            .unwrap()
            .iter()
            .map(|z| z.re)
            .fold(f64::NEG_INFINITY, f64::max)
    }

    #[test]
    fn vacuum_eigenvalues_are_natural_frequencies() {
        // rho = 0: the modes decouple from the lags; eigenvalues -zeta w +- i w sqrt(1-zeta^2)
        // with zeta = g/2, and the lags at -b_l U / b. Tolerance 1e-9 relative.
        let (model, planform) = cantilever_model_g(0.2, 0.02);
        let opts = StripOptions {
            strips: 10,
            ..StripOptions::default()
        };
        let tm = StripTimeModel::new(&model, &planform, 0.5, 100.0, 0.0, &opts).unwrap();
        let ev = tm.eigenvalues().unwrap();
        for &w in &model.omega_rad_s {
            let z = 0.01;
            let want = C64::new(-z * w, w * (1.0f64 - z * z).sqrt());
            let best = ev
                .iter()
                .map(|e| (e - want).norm())
                .fold(f64::INFINITY, f64::min);
            assert!(best < 1e-9 * w, "w = {w}: {best:e}");
        }
        let beta = JONES_B[0] * 100.0 / 0.2;
        assert!(ev
            .iter()
            .any(|e| (e - C64::new(-beta, 0.0)).norm() < 1e-9 * beta));
    }

    #[test]
    fn stepper_reproduces_free_vibration() {
        // rho = 0, g = 0: q_j(t) = cos(omega_j t) exactly; 1000 steps of dt = 1 ms,
        // tolerance 1e-9 (exponential accurate to round-off, ~1e-12 per step).
        let (model, planform) = cantilever_model(0.2);
        let opts = StripOptions {
            strips: 8,
            ..StripOptions::default()
        };
        let tm = StripTimeModel::new(&model, &planform, 0.3, 100.0, 0.0, &opts).unwrap();
        let st = tm.discretize(1e-3).unwrap();
        let n = tm.mode_count();
        let mut x = tm.initial_state(&vec![1.0; n], &vec![0.0; n]).unwrap();
        let mut xn = x.clone();
        for _ in 0..1000 {
            st.step(&x, &mut xn).unwrap();
            std::mem::swap(&mut x, &mut xn);
        }
        for j in 0..n {
            let want = (model.omega_rad_s[j] * 1.0).cos();
            assert!((st.q(&x)[j] - want).abs() < 1e-9, "mode {j}");
        }
        let mut f = vec![0.0; n];
        assert_eq!(st.outputs(&x, &mut f).unwrap(), (0.0, 0.0));
        assert!(st.step(&x[1..], &mut xn).is_err());
    }

    #[test]
    fn steady_outputs_match_strip_theory() {
        // Typical section (unit span) held at a unit pitch coordinate with the lags in
        // their steady state (z_l = Qw / beta_l): the lift must be the steady strip lift
        // q_dyn 2 pi/sqrt(1-M^2) c alpha, and the generalised forces q_dyn Re Qbar_Jones(0).
        // Tolerance 1e-9 relative (algebra only; Qbar at k = 1e-9).
        let ts = TypicalSection::hodges_pierce();
        let (model, planform) = ts.modal_model();
        let opts = StripOptions {
            strips: 3,
            theodorsen: TheodorsenModel::Jones,
            ..StripOptions::default()
        };
        let (u, rho, mach) = (80.0, 1.1, 0.4);
        let sm = StripModel::new(&model, &planform, mach, &opts).unwrap();
        let tm = StripTimeModel::from_strip(&sm, u, rho).unwrap();
        let st = tm.discretize(1e-3).unwrap();
        let qd = 0.5 * rho * u * u;
        let qbar = sm.qbar(1e-9);
        let n = 2;
        let ns = sm.strip_count();
        for j in 0..n {
            let mut q0 = vec![0.0; n];
            q0[j] = 1.0;
            let mut x = tm.initial_state(&q0, &[0.0, 0.0]).unwrap();
            for (s, stp) in sm.strips.iter().enumerate() {
                let qw = u * sm.alpha[j * ns + s];
                for l in 0..2 {
                    x[2 * n + 2 * s + l] = qw / (JONES_B[l] * u / stp.b_m);
                }
            }
            // Also zero acceleration: check A x has zero lag derivatives.
            let mut f = vec![0.0; n];
            let (lift, _) = st.outputs(&x, &mut f).unwrap();
            // Remove the apparent-mass contribution of the (nonzero) static acceleration:
            // compare at the force level including M_app qddot => use the state derivative.
            let xdot = tm.continuous_matrix() * nalgebra::DVector::from_column_slice(&x);
            for s in 0..2 * ns {
                assert!(xdot[2 * n + s].abs() < 1e-12 * u);
            }
            let alpha = sm.alpha[j * ns];
            let pg = 1.0 / (1.0f64 - mach * mach).sqrt();
            // Apparent-mass lift from the acceleration of the held state.
            let mut acc_lift = 0.0;
            for (s, stp) in sm.strips.iter().enumerate() {
                let b = stp.b_m;
                for jj in 0..n {
                    let h = sm.h[jj * ns + s];
                    let al = sm.alpha[jj * ns + s];
                    acc_lift += stp.dy_m * PI * rho * b * b * (h - b * stp.a * al) * xdot[n + jj];
                }
            }
            let want_lift = qd * 2.0 * PI * pg * 2.0 * ts.b * alpha + acc_lift;
            assert!(
                ((lift - want_lift) / want_lift).abs() < 1e-9,
                "mode {j}: {lift} vs {want_lift}"
            );
            // Generalised forces: q_dyn Qbar(0) e_j + M_app qddot.
            let fa: Vec<f64> = (0..n)
                .map(|i| {
                    let mut v = qd * qbar[(i, j)].re;
                    for (s, stp) in sm.strips.iter().enumerate() {
                        let b = stp.b_m;
                        let (hi, ai) = (sm.h[i * ns + s], sm.alpha[i * ns + s]);
                        for jj in 0..n {
                            let h = sm.h[jj * ns + s];
                            let al = sm.alpha[jj * ns + s];
                            let l = PI * rho * b * b * (h - b * stp.a * al);
                            let m = PI
                                * rho
                                * b
                                * b
                                * (b * stp.a * h - b * b * (0.125 + stp.a * stp.a) * al);
                            v += stp.dy_m * (-hi * l + ai * m) * xdot[n + jj];
                        }
                    }
                    v
                })
                .collect();
            for i in 0..n {
                assert!(
                    (f[i] - fa[i]).abs() < 1e-9 * fa[i].abs().max(1.0),
                    "F{i}: {} vs {}",
                    f[i],
                    fa[i]
                );
            }
        }
    }

    #[test]
    fn eigenvalue_crossing_matches_pk_with_jones() {
        // The continuous system's least-damped eigenvalue crosses the imaginary axis at
        // the p-k (Jones C(k)) flutter Q: same neutral equation, so they must agree to the
        // solver tolerances; requirement 0.5 %, 6 modes, 16 strips.
        let (model, planform) = cantilever_model(0.2);
        let (mach, u) = (0.5, 150.0);
        let strip = StripOptions {
            strips: 16,
            theodorsen: TheodorsenModel::Jones,
            ..StripOptions::default()
        };
        let pk = pk_flutter(
            &model,
            &planform,
            mach,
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
        let sm = StripModel::new(&model, &planform, mach, &strip).unwrap();
        let g = |q: f64| {
            let tm = StripTimeModel::from_strip(&sm, u, 2.0 * q / (u * u)).unwrap();
            max_re(&tm)
        };
        let (lo, hi) = f.bracket_q_pa;
        let (glo, ghi) = (g(lo), g(hi));
        assert!(glo < 0.0 && ghi > 0.0, "{glo} {ghi}");
        let mut gg = g;
        let qf = brent(&mut gg, lo, hi, glo, ghi, 1e-7 * lo, 100);
        let rel = qf / f.q_flutter_pa - 1.0;
        // Frequency of the critical eigenvalue.
        let tm = StripTimeModel::from_strip(&sm, u, 2.0 * qf / (u * u)).unwrap();
        let ev = tm.eigenvalues().unwrap();
        let crit = ev
            .iter()
            .filter(|z| z.im > 0.0)
            .max_by(|a, b| a.re.partial_cmp(&b.re).unwrap())
            .unwrap();
        let df = crit.im / (2.0 * PI) / f.frequency_hz - 1.0;
        eprintln!(
            "time domain Q_f {qf:.4} vs p-k {:.4} (rel {rel:.2e}), df {df:.2e}",
            f.q_flutter_pa
        );
        assert!(rel.abs() < 5e-3 && df.abs() < 5e-3);
    }
}
