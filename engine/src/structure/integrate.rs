//! Modal time integrators for M_i q_i'' + G_i q_i' + K_i q_i = F_i, mode by mode
//! (diagonal M, G = g omega M, K = omega^2 M; damping ratio zeta = g / 2).
//!
//! * [`StateTransition`]: the exact state-transition predictor-corrector of the CAP-TSD
//!   lineage (methods.md section 2; CFL3D `ae_pred`/`ae_corr`). For x = (q, q') per mode
//!   x' = A x + B F with A = [[0, 1], [-omega^2, -2 zeta omega]], B = (0, 1/M);
//!   Phi = exp(A dt) and Theta B = (integral_0^dt exp(A s) ds) B are exact, so the step
//!   is exact for a force constant over it:
//!   predictor x* = Phi x_n + Theta B (3 F_n - F_{n-1}) / 2,
//!   corrector x_{n+1} = Phi x_n + Theta B (F_{n+1} + F_n) / 2.
//! * [`CentralDifference`]: the seed paper's Eq. 33-34, forces at step n.
//!
//! Both keep their state in caller-owned structs and do not allocate per step.

use super::{ModalModel, StructureError};

/// Exact free response of one damped mode (zeta = g / 2 < 1) from q(0) = `q0`,
/// q'(0) = `qdot0`: returns (q(t), q'(t)).
pub fn free_response(
    omega_rad_s: f64,
    damping_g: f64,
    q0: f64,
    qdot0: f64,
    t_s: f64,
) -> (f64, f64) {
    let p = transition(omega_rad_s, 0.5 * damping_g, t_s);
    (p[0] * q0 + p[1] * qdot0, p[2] * q0 + p[3] * qdot0)
}

/// exp(A t) for A = [[0, 1], [-w^2, -2 z w]], row-major [p11, p12, p21, p22], z < 1.
fn transition(w: f64, z: f64, t: f64) -> [f64; 4] {
    let wd = w * (1.0 - z * z).sqrt();
    let e = (-z * w * t).exp();
    let (s, c) = (wd * t).sin_cos();
    let s_wd = s / wd;
    [
        e * (c + z * w * s_wd),
        e * s_wd,
        -e * w * w * s_wd,
        e * (c - z * w * s_wd),
    ]
}

fn check_modes(omega: &[f64], g: &[f64], mass: &[f64], dt_s: f64) -> Result<(), StructureError> {
    if !dt_s.is_finite() || dt_s <= 0.0 {
        return Err(StructureError::invalid(
            "time_step_s",
            dt_s,
            "must be finite and positive",
        ));
    }
    if g.len() != omega.len() || mass.len() != omega.len() {
        return Err(StructureError::invalid(
            "modes",
            format!(
                "{} omegas, {} g, {} masses",
                omega.len(),
                g.len(),
                mass.len()
            ),
            "need one damping and one generalised mass per frequency",
        ));
    }
    for i in 0..omega.len() {
        if !omega[i].is_finite() || omega[i] <= 0.0 {
            return Err(StructureError::invalid(
                format!("omega_rad_s[{i}]"),
                omega[i],
                "must be finite and positive",
            ));
        }
        if !g[i].is_finite() || !(0.0..2.0).contains(&g[i]) {
            return Err(StructureError::invalid(
                format!("damping_g[{i}]"),
                g[i],
                "must be in [0, 2) (below critical damping)",
            ));
        }
        if !mass[i].is_finite() || mass[i] <= 0.0 {
            return Err(StructureError::invalid(
                format!("generalized_mass[{i}]"),
                mass[i],
                "must be finite and positive",
            ));
        }
    }
    Ok(())
}

fn check_len(field: &str, got: usize, want: usize) -> Result<(), StructureError> {
    if got != want {
        return Err(StructureError::invalid(
            field,
            format!("{got} values"),
            format!("need one per mode ({want})"),
        ));
    }
    Ok(())
}

/// Per-mode exact transition coefficients for a fixed time step.
#[derive(Debug, Clone)]
pub struct StateTransition {
    dt_s: f64,
    /// Phi(dt) per mode, row-major.
    phi: Vec<[f64; 4]>,
    /// Theta(dt) B per mode: response of (q, q') over one step to a unit constant force.
    gam: Vec<[f64; 2]>,
}

/// Caller-owned state of a [`StateTransition`] run.
#[derive(Debug, Clone)]
pub struct StateTransitionState {
    /// Generalised displacement at step n.
    pub q: Vec<f64>,
    /// Generalised velocity at step n, per second.
    pub qdot: Vec<f64>,
    /// Predicted generalised displacement at step n + 1 (valid after `predict`).
    pub q_pred: Vec<f64>,
    /// Predicted generalised velocity at step n + 1, per second.
    pub qdot_pred: Vec<f64>,
    /// Generalised force F_n given to the last `predict`.
    f_n: Vec<f64>,
    /// F_{n-1}; equal to F_0 before the first completed step.
    f_nm1: Vec<f64>,
    has_history: bool,
    predicted: bool,
    /// Completed steps n.
    pub step: u64,
}

impl StateTransition {
    /// Coefficients for the modes of `model` and time step `dt_s` (s).
    pub fn new(model: &ModalModel, dt_s: f64) -> Result<Self, StructureError> {
        Self::from_modes(
            &model.omega_rad_s,
            &model.damping_g,
            &model.generalized_mass,
            dt_s,
        )
    }

    /// Coefficients from per-mode natural frequency (rad/s), structural damping g and
    /// generalised mass.
    pub fn from_modes(
        omega_rad_s: &[f64],
        damping_g: &[f64],
        mass: &[f64],
        dt_s: f64,
    ) -> Result<Self, StructureError> {
        check_modes(omega_rad_s, damping_g, mass, dt_s)?;
        let mut phi = Vec::with_capacity(omega_rad_s.len());
        let mut gam = Vec::with_capacity(omega_rad_s.len());
        for i in 0..omega_rad_s.len() {
            let w = omega_rad_s[i];
            let z = 0.5 * damping_g[i];
            let p = transition(w, z, dt_s);
            // Theta B = A^-1 (Phi - I) B = ((1 - p22 - 2 z w p12) / (M w^2), p12 / M);
            // 1 - p22 - 2 z w p12 = 1 - p11, written without cancellation for small dt:
            // 1 - p11 = 1 - e (c + z w s/wd).
            let g0 = one_minus_p11(w, z, dt_s) / (mass[i] * w * w);
            let g1 = p[1] / mass[i];
            phi.push(p);
            gam.push([g0, g1]);
        }
        Ok(StateTransition { dt_s, phi, gam })
    }

    /// Time step, s.
    pub fn dt_s(&self) -> f64 {
        self.dt_s
    }

    /// Number of modes.
    pub fn mode_count(&self) -> usize {
        self.phi.len()
    }

    /// A state at step 0 with q = `q0`, q' = `qdot0` (the only allocation of a run).
    pub fn new_state(
        &self,
        q0: &[f64],
        qdot0: &[f64],
    ) -> Result<StateTransitionState, StructureError> {
        let n = self.phi.len();
        check_len("initial_q", q0.len(), n)?;
        check_len("initial_qdot", qdot0.len(), n)?;
        Ok(StateTransitionState {
            q: q0.to_vec(),
            qdot: qdot0.to_vec(),
            q_pred: q0.to_vec(),
            qdot_pred: qdot0.to_vec(),
            f_n: vec![0.0; n],
            f_nm1: vec![0.0; n],
            has_history: false,
            predicted: false,
            step: 0,
        })
    }

    /// Predictor: given the generalised force F_n at the current state, writes
    /// x* = Phi x_n + Theta B (3 F_n - F_{n-1}) / 2 to `st.q_pred`, `st.qdot_pred`
    /// (on the first step F_{-1} = F_0). The flow is then advanced to the predicted
    /// state and its force handed to [`StateTransition::correct`].
    pub fn predict(
        &self,
        st: &mut StateTransitionState,
        force_n: &[f64],
    ) -> Result<(), StructureError> {
        check_len("force_n", force_n.len(), self.phi.len())?;
        check_len("state.q", st.q.len(), self.phi.len())?;
        if !st.has_history {
            st.f_nm1.copy_from_slice(force_n);
        }
        st.f_n.copy_from_slice(force_n);
        for i in 0..self.phi.len() {
            let f = 0.5 * (3.0 * st.f_n[i] - st.f_nm1[i]);
            let (q, v) = self.apply(i, st.q[i], st.qdot[i], f);
            st.q_pred[i] = q;
            st.qdot_pred[i] = v;
        }
        st.predicted = true;
        Ok(())
    }

    /// Corrector: with the force F_{n+1} at the predicted state, sets
    /// x_{n+1} = Phi x_n + Theta B (F_{n+1} + F_n) / 2 as the new current state
    /// (`st.q`, `st.qdot`) and advances the step count. Errors if `predict` was not
    /// called for this step.
    pub fn correct(
        &self,
        st: &mut StateTransitionState,
        force_np1: &[f64],
    ) -> Result<(), StructureError> {
        check_len("force_np1", force_np1.len(), self.phi.len())?;
        if !st.predicted {
            return Err(StructureError::invalid(
                "state",
                format!("step {}", st.step),
                "correct() called without predict() for this step",
            ));
        }
        for i in 0..self.phi.len() {
            let f = 0.5 * (force_np1[i] + st.f_n[i]);
            let (q, v) = self.apply(i, st.q[i], st.qdot[i], f);
            st.q[i] = q;
            st.qdot[i] = v;
        }
        std::mem::swap(&mut st.f_nm1, &mut st.f_n);
        st.has_history = true;
        st.predicted = false;
        st.step += 1;
        Ok(())
    }

    #[inline]
    fn apply(&self, i: usize, q: f64, v: f64, f: f64) -> (f64, f64) {
        let p = &self.phi[i];
        let g = &self.gam[i];
        (
            p[0] * q + p[1] * v + g[0] * f,
            p[2] * q + p[3] * v + g[1] * f,
        )
    }
}

/// 1 - e^{-z w t} (cos wd t + (z w / wd) sin wd t), accurate for small w t.
fn one_minus_p11(w: f64, z: f64, t: f64) -> f64 {
    let wd = w * (1.0 - z * z).sqrt();
    let a = -z * w * t;
    let (s, c) = (wd * t).sin_cos();
    // 1 - e c = -(e - 1) c + (1 - c) = -expm1(a) c + 2 sin^2(wd t / 2).
    let half = (0.5 * wd * t).sin();
    -a.exp_m1() * c + 2.0 * half * half - a.exp() * z * w * s / wd
}

/// The seed paper's Eq. 34 central-difference integrator (forces at step n):
/// (M/dt^2 + G/(2 dt)) q_{n+1} = F_n + (2M/dt^2 - K) q_n + (G/(2 dt) - M/dt^2) q_{n-1}.
/// Stable for omega dt < 2.
#[derive(Debug, Clone)]
pub struct CentralDifference {
    dt_s: f64,
    /// 1 / (M/dt^2 + G/(2 dt)).
    inv_lhs: Vec<f64>,
    /// 2 M / dt^2 - K.
    c_n: Vec<f64>,
    /// G/(2 dt) - M/dt^2.
    c_nm1: Vec<f64>,
    /// Per-mode (M, G, K) for the starting step.
    mgk: Vec<[f64; 3]>,
}

/// Caller-owned state of a [`CentralDifference`] run.
#[derive(Debug, Clone)]
pub struct CentralDifferenceState {
    /// Generalised displacement at step n.
    pub q: Vec<f64>,
    /// Generalised displacement at step n - 1.
    pub q_prev: Vec<f64>,
    /// Generalised velocity at step n, per second: the second-order backward
    /// difference (3 q_n - 4 q_{n-1} + q_{n-2}) / (2 dt) after a step, the initial
    /// value at step 0.
    pub qdot: Vec<f64>,
    /// Completed steps n.
    pub step: u64,
}

impl CentralDifference {
    /// Coefficients for the modes of `model` and time step `dt_s` (s).
    pub fn new(model: &ModalModel, dt_s: f64) -> Result<Self, StructureError> {
        Self::from_modes(
            &model.omega_rad_s,
            &model.damping_g,
            &model.generalized_mass,
            dt_s,
        )
    }

    /// Coefficients from per-mode natural frequency (rad/s), structural damping g and
    /// generalised mass. Refuses omega dt >= 2 (unstable).
    pub fn from_modes(
        omega_rad_s: &[f64],
        damping_g: &[f64],
        mass: &[f64],
        dt_s: f64,
    ) -> Result<Self, StructureError> {
        check_modes(omega_rad_s, damping_g, mass, dt_s)?;
        let n = omega_rad_s.len();
        let mut inv_lhs = Vec::with_capacity(n);
        let mut c_n = Vec::with_capacity(n);
        let mut c_nm1 = Vec::with_capacity(n);
        let mut mgk = Vec::with_capacity(n);
        for i in 0..n {
            let w = omega_rad_s[i];
            if w * dt_s >= 2.0 {
                return Err(StructureError::invalid(
                    "time_step_s",
                    dt_s,
                    format!("central differences are unstable for omega dt >= 2 (mode {} has omega dt = {:.3})", i + 1, w * dt_s),
                ));
            }
            let m = mass[i];
            let g = damping_g[i] * w * m;
            let k = w * w * m;
            let a = m / (dt_s * dt_s);
            let b = g / (2.0 * dt_s);
            inv_lhs.push(1.0 / (a + b));
            c_n.push(2.0 * a - k);
            c_nm1.push(b - a);
            mgk.push([m, g, k]);
        }
        Ok(CentralDifference {
            dt_s,
            inv_lhs,
            c_n,
            c_nm1,
            mgk,
        })
    }

    /// Time step, s.
    pub fn dt_s(&self) -> f64 {
        self.dt_s
    }

    /// A state at step 0 from q(0) = `q0`, q'(0) = `qdot0` and the force `force0` at
    /// t = 0; q_{-1} comes from the Taylor series q0 - dt q0' + dt^2/2 q0''.
    pub fn new_state(
        &self,
        q0: &[f64],
        qdot0: &[f64],
        force0: &[f64],
    ) -> Result<CentralDifferenceState, StructureError> {
        let n = self.mgk.len();
        check_len("initial_q", q0.len(), n)?;
        check_len("initial_qdot", qdot0.len(), n)?;
        check_len("force0", force0.len(), n)?;
        let dt = self.dt_s;
        let q_prev = (0..n)
            .map(|i| {
                let [m, g, k] = self.mgk[i];
                let acc = (force0[i] - g * qdot0[i] - k * q0[i]) / m;
                q0[i] - dt * qdot0[i] + 0.5 * dt * dt * acc
            })
            .collect();
        Ok(CentralDifferenceState {
            q: q0.to_vec(),
            q_prev,
            qdot: qdot0.to_vec(),
            step: 0,
        })
    }

    /// One step of Eq. 34 with the force F_n at the current step.
    pub fn step(
        &self,
        st: &mut CentralDifferenceState,
        force_n: &[f64],
    ) -> Result<(), StructureError> {
        check_len("force_n", force_n.len(), self.mgk.len())?;
        check_len("state.q", st.q.len(), self.mgk.len())?;
        for i in 0..self.mgk.len() {
            let qn = st.q[i];
            let qm = st.q_prev[i];
            let qp = self.inv_lhs[i] * (force_n[i] + self.c_n[i] * qn + self.c_nm1[i] * qm);
            st.qdot[i] = (3.0 * qp - 4.0 * qn + qm) / (2.0 * self.dt_s);
            st.q_prev[i] = qn;
            st.q[i] = qp;
        }
        st.step += 1;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    /// Frequency of a sampled undamped oscillation from the exact three-term
    /// recurrence q_{n+1} + q_{n-1} = 2 cos(w dt) q_n (least squares over the record).
    fn recurrence_frequency(q: &[f64], dt: f64) -> f64 {
        let (mut num, mut den) = (0.0, 0.0);
        for n in 1..q.len() - 1 {
            num += (q[n + 1] + q[n - 1]) * q[n];
            den += 2.0 * q[n] * q[n];
        }
        (num / den).acos() / dt
    }

    /// Classical RK4 of M q'' + G q' + K q = F(t), `sub` substeps over [t0, t0 + dt].
    fn rk4(
        m: f64,
        g: f64,
        k: f64,
        f: &dyn Fn(f64) -> f64,
        x: (f64, f64),
        t0: f64,
        dt: f64,
        sub: usize,
    ) -> (f64, f64) {
        let rhs = |t: f64, q: f64, v: f64| (v, (f(t) - g * v - k * q) / m);
        let h = dt / sub as f64;
        let (mut q, mut v) = x;
        for s in 0..sub {
            let t = t0 + s as f64 * h;
            let k1 = rhs(t, q, v);
            let k2 = rhs(t + 0.5 * h, q + 0.5 * h * k1.0, v + 0.5 * h * k1.1);
            let k3 = rhs(t + 0.5 * h, q + 0.5 * h * k2.0, v + 0.5 * h * k2.1);
            let k4 = rhs(t + h, q + h * k3.0, v + h * k3.1);
            q += h / 6.0 * (k1.0 + 2.0 * k2.0 + 2.0 * k3.0 + k4.0);
            v += h / 6.0 * (k1.1 + 2.0 * k2.1 + 2.0 * k3.1 + k4.1);
        }
        (q, v)
    }

    #[test]
    fn state_transition_conserves_energy_and_frequency_exactly() {
        // F = 0, g = 0, a coarse dt = T/20, 10^4 steps (500 periods). Energy drift
        // below 1e-11 relative and q_n = q0 cos(w t_n) to 1e-10 of the amplitude
        // (round-off accumulation of ~10^4 eps); recurrence frequency to 1e-12.
        let (w, m) = (2.0 * PI * 10.0, 2.0);
        let dt = 2.0 * PI / w / 20.0;
        let st = StateTransition::from_modes(&[w], &[0.0], &[m], dt).unwrap();
        let mut s = st.new_state(&[0.3], &[0.0]).unwrap();
        let e0 = 0.5 * m * w * w * 0.09;
        let zero = [0.0];
        let mut qs = vec![0.3];
        let (mut de, mut dq) = (0.0f64, 0.0f64);
        for n in 1..=10_000 {
            st.predict(&mut s, &zero).unwrap();
            st.correct(&mut s, &zero).unwrap();
            let e = 0.5 * m * (s.qdot[0].powi(2) + w * w * s.q[0].powi(2));
            de = de.max((e / e0 - 1.0).abs());
            dq = dq.max((s.q[0] - 0.3 * (w * n as f64 * dt).cos()).abs() / 0.3);
            qs.push(s.q[0]);
        }
        let wn = recurrence_frequency(&qs, dt);
        eprintln!(
            "state transition: energy drift {de:.2e}, phase error {dq:.2e}, frequency error {:.2e}",
            wn / w - 1.0
        );
        assert!(de < 1e-11, "energy drift {de}");
        assert!(dq < 1e-10, "trajectory error {dq}");
        assert!((wn / w - 1.0).abs() < 1e-12);
        assert_eq!(s.step, 10_000);
    }

    #[test]
    fn central_difference_frequency_error_is_second_order() {
        // Eq. 34 at F = 0, g = 0 is exactly q_n = A cos(w~ t_n + p) with
        // w~ = (2/dt) asin(w dt / 2): w~/w - 1 = (w dt)^2/24 + O(dt^4). Bound: the
        // measured error lies in (0, 1.02 (w dt)^2/24] and halving dt divides it by
        // 4 (3.9..4.1); the measured value matches asin formula to 1e-9.
        let (w, m) = (2.0 * PI * 7.0, 1.3);
        let mut errs = Vec::new();
        for spp in [32.0, 64.0] {
            let dt = 2.0 * PI / w / spp;
            let cd = CentralDifference::from_modes(&[w], &[0.0], &[m], dt).unwrap();
            let mut s = cd.new_state(&[0.1], &[0.0], &[0.0]).unwrap();
            let mut qs = vec![0.1];
            for _ in 0..10_000 {
                cd.step(&mut s, &[0.0]).unwrap();
                qs.push(s.q[0]);
            }
            let wn = recurrence_frequency(&qs, dt);
            let e = wn / w - 1.0;
            let theory = 2.0 / dt * (0.5 * w * dt).asin() / w - 1.0;
            let bound = (w * dt).powi(2) / 24.0;
            eprintln!("central differences, {spp} steps/period: frequency error {e:.4e} (theory {theory:.4e}, bound {bound:.4e})");
            assert!((e - theory).abs() < 1e-9);
            assert!(e > 0.0 && e <= 1.02 * bound);
            errs.push(e);
        }
        let r = errs[0] / errs[1];
        assert!((3.9..4.1).contains(&r), "ratio {r}");
    }

    #[test]
    fn constant_force_response_is_exact() {
        // Undamped: q = F/K + (q0 - F/K) cos wt + (qdot0/w) sin wt. With F constant
        // the predictor and corrector forces equal F and the step is exact: 1e-11
        // relative over 2000 steps.
        let (w, m, f) = (2.0 * PI * 3.0, 0.8, 5.0);
        let k = w * w * m;
        let dt = 0.004;
        let st = StateTransition::from_modes(&[w], &[0.0], &[m], dt).unwrap();
        let (q0, v0) = (0.01, 0.2);
        let mut s = st.new_state(&[q0], &[v0]).unwrap();
        let scale = (f / k).abs() + (q0 - f / k).abs() + v0 / w;
        for n in 1..=2000 {
            st.predict(&mut s, &[f]).unwrap();
            st.correct(&mut s, &[f]).unwrap();
            let t = n as f64 * dt;
            let q = f / k + (q0 - f / k) * (w * t).cos() + v0 / w * (w * t).sin();
            let v = -(q0 - f / k) * w * (w * t).sin() + v0 * (w * t).cos();
            assert!(
                (s.q[0] - q).abs() < 1e-11 * scale,
                "step {n}: q {} vs {q}",
                s.q[0]
            );
            assert!((s.qdot[0] - v).abs() < 1e-11 * scale * w, "step {n}: qdot");
        }
        // Damped, against RK4 with 2000 substeps per step (RK4 error ~(w h)^4 ~ 1e-14):
        // 1e-10 of the response scale.
        let (g, f2) = (0.1, 3.0);
        let k2 = w * w * m;
        let dt = 2.0 * PI / w / 16.0;
        let st = StateTransition::from_modes(&[w], &[g], &[m], dt).unwrap();
        let mut s = st.new_state(&[0.02], &[-0.1]).unwrap();
        let mut x = (0.02, -0.1);
        let scale = f2 / k2 + 0.02 + 0.1 / w;
        for n in 0..200 {
            st.predict(&mut s, &[f2]).unwrap();
            st.correct(&mut s, &[f2]).unwrap();
            x = rk4(m, g * w * m, k2, &|_| f2, x, n as f64 * dt, dt, 2000);
            assert!(
                (s.q[0] - x.0).abs() < 1e-10 * scale,
                "step {n}: {} vs {}",
                s.q[0],
                x.0
            );
            // Exact free response about the static deflection, same answer.
            let (qf, _) = free_response(w, g, 0.02 - f2 / k2, -0.1, (n + 1) as f64 * dt);
            assert!((s.q[0] - (f2 / k2 + qf)).abs() < 1e-10 * scale);
        }
    }

    #[test]
    fn predictor_corrector_is_second_order_for_varying_force() {
        // F(t) = F0 sin(W t), damped mode, 3 periods; the force at the predicted step
        // is the one handed to `correct`, as in the coupled loop. Error at the end
        // against RK4 (2000 substeps): O(dt^2), halving dt divides it by 3.5..4.5.
        let (w, m, g) = (2.0 * PI * 4.0, 1.0, 0.04);
        let k = w * w * m;
        let ww = 0.7 * w;
        let force = |t: f64| 10.0 * (ww * t).sin();
        let t_end = 3.0 * 2.0 * PI / w;
        let mut errs = Vec::new();
        for spp in [20usize, 40] {
            let steps = 3 * spp;
            let dt = t_end / steps as f64;
            let st = StateTransition::from_modes(&[w], &[g], &[m], dt).unwrap();
            let mut s = st.new_state(&[0.0], &[0.0]).unwrap();
            let mut x = (0.0, 0.0);
            let mut e = 0.0f64;
            for n in 0..steps {
                let t = n as f64 * dt;
                st.predict(&mut s, &[force(t)]).unwrap();
                st.correct(&mut s, &[force(t + dt)]).unwrap();
                x = rk4(m, g * w * m, k, &force, x, t, dt, 2000);
                e = e.max((s.q[0] - x.0).abs());
            }
            errs.push(e / (10.0 / k));
        }
        let r = errs[0] / errs[1];
        eprintln!(
            "predictor-corrector with F(t): errors {:.3e}, {:.3e} of F0/K, ratio {r:.2}",
            errs[0], errs[1]
        );
        assert!((3.5..4.5).contains(&r), "ratio {r}");
        assert!(errs[1] < 1e-2);
    }

    #[test]
    fn central_difference_damped_decay_converges_to_exact() {
        // Damped free decay (g = 0.06) over 4 periods against the exact response:
        // O(dt^2), halving dt divides the max error by 3.5..4.5, below 2 % of q0 at
        // 64 steps per period.
        let (w, m, g) = (2.0 * PI * 2.0, 3.0, 0.06);
        let mut errs = Vec::new();
        for spp in [32usize, 64] {
            let dt = 2.0 * PI / w / spp as f64;
            let cd = CentralDifference::from_modes(&[w], &[g], &[m], dt).unwrap();
            let mut s = cd.new_state(&[0.05], &[0.0], &[0.0]).unwrap();
            let mut e = 0.0f64;
            for n in 1..=4 * spp {
                cd.step(&mut s, &[0.0]).unwrap();
                let (q, _) = free_response(w, g, 0.05, 0.0, n as f64 * dt);
                e = e.max((s.q[0] - q).abs() / 0.05);
            }
            errs.push(e);
        }
        let r = errs[0] / errs[1];
        eprintln!(
            "central differences, damped decay: errors {:.3e}, {:.3e}, ratio {r:.2}",
            errs[0], errs[1]
        );
        assert!((3.5..4.5).contains(&r));
        assert!(errs[1] < 2e-2);
    }

    #[test]
    fn bad_inputs_are_errors() {
        assert!(StateTransition::from_modes(&[1.0], &[0.0], &[1.0], 0.0).is_err());
        assert!(StateTransition::from_modes(&[1.0], &[0.0], &[-1.0], 0.1).is_err());
        assert!(StateTransition::from_modes(&[1.0, 2.0], &[0.0], &[1.0], 0.1).is_err());
        let e = CentralDifference::from_modes(&[100.0], &[0.0], &[1.0], 0.03).unwrap_err();
        assert!(e.to_string().contains("time_step_s"), "{e}");
        let st = StateTransition::from_modes(&[1.0], &[0.0], &[1.0], 0.1).unwrap();
        let mut s = st.new_state(&[1.0], &[0.0]).unwrap();
        assert!(st.correct(&mut s, &[0.0]).is_err());
        assert!(st.predict(&mut s, &[0.0, 1.0]).is_err());
        assert!(st.new_state(&[1.0, 2.0], &[0.0]).is_err());
    }

    #[test]
    fn goland_modal_model_drives_the_integrators() {
        // modal_model for the beam case, with g = 0.02: G_i = g w_i M_i (Eq. 27),
        // and one free-decay period of mode 1 with the state-transition integrator
        // matches the exact damped response to 1e-12.
        let text = crate::structure::beam::tests::GOLAND
            .replace("structural_damping_g = 0.0", "structural_damping_g = 0.02");
        let case =
            flutter_proto::case::Case::from_toml_str(&text, "goland", std::path::Path::new("."))
                .unwrap();
        let model = crate::structure::modal_model(&case).unwrap();
        assert_eq!(model.mode_count(), 6);
        for i in 0..6 {
            let want = 0.02 * model.omega_rad_s[i] * model.generalized_mass[i];
            assert!((model.damping(i) - want).abs() < 1e-12 * want);
            assert!(
                (model.stiffness(i) - model.omega_rad_s[i].powi(2) * model.generalized_mass[i])
                    .abs()
                    < 1e-9 * model.stiffness(i)
            );
        }
        let dt = 2.0 * PI / model.omega_rad_s[5] / 32.0;
        let st = StateTransition::new(&model, dt).unwrap();
        let mut q0 = vec![0.0; 6];
        q0[0] = 0.0254;
        let mut s = st.new_state(&q0, &[0.0; 6]).unwrap();
        let n = (2.0 * PI / model.omega_rad_s[0] / dt).round() as usize;
        for _ in 0..n {
            st.predict(&mut s, &[0.0; 6]).unwrap();
            st.correct(&mut s, &[0.0; 6]).unwrap();
        }
        let (q, _) = free_response(model.omega_rad_s[0], 0.02, 0.0254, 0.0, n as f64 * dt);
        assert!((s.q[0] - q).abs() < 1e-12 * 0.0254);
        assert!(s.q[1..].iter().all(|&x| x == 0.0));
        assert!(CentralDifference::new(&model, dt).is_ok());
        // The model's shapes: +1 m at the elastic-axis tip for mode 1 (x_ea = 0.33 c).
        let w_tip = model.shapes.eval(0, 0.33 * 1.8288, 6.096).w;
        assert!((w_tip - 1.0).abs() < 1e-12);
    }
}
