//! The coupled transonic run (seed paper sections III-IV): the TSD flow solver and the
//! modal structure advanced together, step by step.
//!
//! Procedure, as the paper's: (1) the static rigid flow at the Mach number, computed
//! once and kept in a [`SteadyCache`]; (2) at the run's Q, the static aeroelastic state
//! (Eq. 32) by iteration on the flowfield; (3) the dynamic run from that state plus the
//! initial modal deflection and velocity.
//!
//! Coupling per step (CAP-TSD lineage): the structure predicts its state at n+1 with
//! the exact state-transition predictor from F_n and F_{n-1}; the surface condition
//! (Eq. 29-31) is slope = rigid + sum_i phi_i' q_i*, velocity = sum_i phi_i q_i* ' / U
//! (nondimensional in c_r, c_r/U); the flow takes its step; the generalised forces
//! F_{n+1} = Q Phi^T A dCp (Eq. 25) correct the structure.

use super::{Emitter, RunContext, RunEnd, RunError, Sink, SurfaceSnapshot};
use crate::aero::tsd::{
    GridSpec, Loads, Solver, SteadyProgress, SteadyReport, SurfaceMotion, TsdConfig, TsdError,
};
use crate::structure::integrate::{StateTransition, StateTransitionState};
use crate::structure::ModalModel;
use flutter_proto::{Case, RunSpec};
use std::collections::HashMap;
use std::ops::ControlFlow;
use std::sync::{Arc, Mutex};

/// Steady (static rigid) flowfields by [`SteadyKey`], shared by every run of a process.
#[derive(Debug, Default)]
pub struct SteadyCache {
    inner: Mutex<HashMap<SteadyKey, Arc<SteadyFlow>>>,
}

/// The key of a steady flow: the case's identity ([`Case::content_hash_u64`], the
/// `case_hash` of the bus) and the Mach number's exact bits. Hashing a case encodes all
/// of it, so a key is made once per run or request, never per lookup.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct SteadyKey {
    pub case_hash: u64,
    pub mach_bits: u64,
}

impl SteadyKey {
    /// The key of `case` at `mach` (hashes the case).
    pub fn new(case: &Case, mach: f64) -> SteadyKey {
        SteadyKey::of(case.content_hash_u64(), mach)
    }
    /// The key of the case whose identity is `case_hash`, at `mach`.
    pub fn of(case_hash: u64, mach: f64) -> SteadyKey {
        SteadyKey {
            case_hash,
            mach_bits: mach.to_bits(),
        }
    }
}

/// A converged static rigid flowfield.
#[derive(Debug, Clone, PartialEq)]
pub struct SteadyFlow {
    /// The solver state (`Solver::save_state`).
    pub state: Vec<u8>,
    /// Residual history and convergence of the steady solution.
    pub report: SteadyReport,
    /// Fingerprint of the mesh and planform the state belongs to
    /// (`Solver::grid_fingerprint`).
    pub grid_fingerprint: u64,
}

impl SteadyCache {
    /// The steady flow of `key` (`case` at a Mach number), computing it with `solver`
    /// if absent. Concurrent callers for the same key may both compute it; the first
    /// stored wins.
    pub fn get_or_compute(
        &self,
        key: SteadyKey,
        case: &Case,
        solver: &mut Solver,
    ) -> Result<Arc<SteadyFlow>, TsdError> {
        if let Some(f) = self.inner.lock().ok().and_then(|m| m.get(&key).cloned()) {
            return Ok(f);
        }
        let flow = Arc::new(solve_steady(case, solver, &mut |_| {})?);
        if let Ok(mut m) = self.inner.lock() {
            return Ok(m.entry(key).or_insert(flow).clone());
        }
        Ok(flow)
    }

    /// The cached flow of `key`, if any.
    pub fn get(&self, key: SteadyKey) -> Option<Arc<SteadyFlow>> {
        self.inner.lock().ok()?.get(&key).cloned()
    }

    /// Stores a flow computed elsewhere (e.g. fetched from the coordinator; check it
    /// first with [`check_steady_flow`]). An entry already present is kept.
    pub fn insert(&self, key: SteadyKey, flow: SteadyFlow) {
        if let Ok(mut m) = self.inner.lock() {
            m.entry(key).or_insert_with(|| Arc::new(flow));
        }
    }
}

/// The steady solve of a freshly built `solver` (the one path every steady flow takes,
/// so a flow computed by [`steady_flow`] equals the one a run computes, bit for bit).
fn solve_steady(
    case: &Case,
    solver: &mut Solver,
    observer: &mut dyn FnMut(&SteadyProgress),
) -> Result<SteadyFlow, TsdError> {
    let report = solver.steady_observed(
        case.tsd.steady_max_steps,
        case.tsd.steady_tolerance,
        0.0,
        observer,
    )?;
    Ok(SteadyFlow {
        state: solver.save_state(),
        report,
        grid_fingerprint: solver.grid_fingerprint(),
    })
}

/// The steady (static rigid) flow of `case` at the Mach number and time step of
/// `spec`, computed exactly as a run of `spec` computes it when its cache lacks it.
pub fn steady_flow(case: &Case, spec: &RunSpec, threads: usize) -> Result<SteadyFlow, RunError> {
    steady_flow_observed(case, spec, threads, &mut |_| {})
}

/// As [`steady_flow`], telling `observer` of every step of the solution.
pub fn steady_flow_observed(
    case: &Case,
    spec: &RunSpec,
    threads: usize,
    observer: &mut dyn FnMut(&SteadyProgress),
) -> Result<SteadyFlow, RunError> {
    let mut cfg = solver_config(case, spec, threads)?;
    cfg.subiterations = 1;
    let mut solver = Solver::new(cfg).map_err(|e| RunError::Aero(e.to_string()))?;
    solve_steady(case, &mut solver, observer).map_err(|e| steady_err(e, "the steady (rigid) flow"))
}

/// Checks that `flow` (e.g. received over the network or read from disk) restarts a
/// solver of `case` at `mach`: the stated grid fingerprint is this mesh's, and the
/// state restores (magic, version, checksum, dimensions, Mach number, finite values).
/// Builds one solver; never panics on bad bytes.
pub fn check_steady_flow(case: &Case, mach: f64, flow: &SteadyFlow) -> Result<(), RunError> {
    let mut solver =
        Solver::new(flow_config(case, mach)?).map_err(|e| RunError::Aero(e.to_string()))?;
    let fp = solver.grid_fingerprint();
    if flow.grid_fingerprint != fp {
        return Err(RunError::BadSpec {
            field: "steady.grid_fingerprint",
            value: format!("{:016x}", flow.grid_fingerprint),
            reason: format!("this case's mesh has fingerprint {fp:016x}"),
        });
    }
    solver
        .restore_state(&flow.state)
        .map_err(|e| RunError::BadSpec {
            field: "steady.state",
            value: format!("{} bytes", flow.state.len()),
            reason: e.to_string(),
        })
}

/// Subiterations of the flow solver per coupled step. Since the trailing-edge jump is
/// extrapolated to the new time level, a single pass is second order in time (the
/// solver's time-step study: error ratio 5.8 on halving dt). Measured on the
/// reconstructed seed wing at M 0.875, Q 8.68 kPa, paper mesh: damping ratio of the
/// critical mode +0.00061 with one pass against +0.00069 with three (a shift of the
/// flutter Q of about 0.1 %), at 0.6 times the wall time.
pub const DYNAMIC_SUBITERATIONS: usize = 1;

/// Static aeroelastic iteration (Eq. 32): most outer iterations, flow steps per
/// iteration, relative convergence of q.
const STATIC_MAX_ITER: usize = 40;
const STATIC_FLOW_STEPS: usize = 60;
const STATIC_TOL: f64 = 1e-4;

/// The flow configuration of a case at `mach`: mesh, geometry, gas (the solver's
/// default time step and one thread). Every TSD flow of a case starts here: the
/// coupled run ([`solver_config`]), the steady flow, and `flutter steady`/`forced`,
/// which then apply their command-line overrides.
pub fn flow_config(case: &Case, mach: f64) -> Result<TsdConfig, RunError> {
    let grid =
        GridSpec::by_name(case.tsd.grid.name()).map_err(|e| RunError::Aero(e.to_string()))?;
    let mut cfg = TsdConfig::new(
        mach,
        case.planform.clone(),
        case.section.clone(),
        case.flow.alpha_deg,
    );
    cfg.gamma = case.flow.gamma;
    cfg.cross_terms = case.tsd.cross_terms;
    cfg.grid = grid;
    Ok(cfg)
}

/// The solver configuration of a case at a run's Mach number and time step.
pub fn solver_config(case: &Case, spec: &RunSpec, threads: usize) -> Result<TsdConfig, RunError> {
    let mut cfg = flow_config(case, spec.mach)?;
    cfg.dt = spec.dt_s * spec.velocity_m_s / case.planform.root_chord_m;
    cfg.threads = threads.max(1);
    Ok(cfg)
}

fn tsd_err(e: TsdError, step: u64, dt_s: f64) -> RunError {
    match e {
        // The solver counts its steps from the start of the steady solution; the run's
        // step is the one that matters to the user, the solver's is kept for debugging.
        TsdError::Diverged {
            step: solver_step,
            i,
            j,
            k,
            what,
            value,
        } => RunError::Diverged {
            step,
            t_s: step as f64 * dt_s,
            reason: format!(
                "TSD flow diverged at node (i, j, k) = ({i}, {j}, {k}): {what} = {value:.4} \
                 (flow-solver step {solver_step}, counted from the start of the steady solution)"
            ),
        },
        other => RunError::Aero(other.to_string()),
    }
}

/// A divergence of the flow before the structure has moved (the steady rigid flow,
/// the first static iteration): a flow failure at run step 0 (issue 14).
fn steady_err(e: TsdError, phase: &str) -> RunError {
    match e {
        TsdError::Diverged {
            step,
            i,
            j,
            k,
            what,
            value,
        } => RunError::FlowFailed {
            step: 0,
            t_s: 0.0,
            node: [i as u32, j as u32, k as u32],
            cause: format!(
                "{phase} diverged before the structure moved: {what} = {value:.4} at node \
                 (i, j, k) = ({i}, {j}, {k}), flow-solver step {step}"
            ),
        },
        other => RunError::Aero(other.to_string()),
    }
}

/// Modal data sampled at the solver's wing points.
#[derive(Debug, Clone)]
pub struct WingModes {
    /// w[m * n + p]: deflection, m per unit q.
    w: Vec<f64>,
    /// s[m * n + p]: slope dw/dx.
    s: Vec<f64>,
    n_points: usize,
}

impl WingModes {
    /// Samples the modes of `model` at the wing points of `solver`.
    pub fn sample(solver: &Solver, model: &ModalModel) -> WingModes {
        let (w, s) = solver.sample_modes(model.shapes.as_ref());
        WingModes {
            w,
            s,
            n_points: solver.wing_points().len(),
        }
    }

    /// Elastic deflection sum_i phi_i q_i per wing point, m, into `out`.
    pub fn deflection(&self, q: &[f64], out: &mut Vec<f64>) {
        let n = self.n_points;
        out.clear();
        out.resize(n, 0.0);
        for (m, qm) in q.iter().enumerate() {
            for (o, w) in out.iter_mut().zip(&self.w[m * n..(m + 1) * n]) {
                *o += w * qm;
            }
        }
    }

    /// Writes the surface condition of modal state (q, qdot) into `motion`.
    fn surface(&self, q: &[f64], qdot: &[f64], velocity_m_s: f64, motion: &mut SurfaceMotion) {
        let n = self.n_points;
        for p in 0..n {
            let (mut slope, mut vel) = (0.0, 0.0);
            for (m, (qm, vm)) in q.iter().zip(qdot).enumerate() {
                slope += self.s[m * n + p] * qm;
                vel += self.w[m * n + p] * vm;
            }
            let vel = vel / velocity_m_s;
            motion.slope_upper[p] = slope;
            motion.slope_lower[p] = slope;
            motion.velocity_upper[p] = vel;
            motion.velocity_lower[p] = vel;
        }
    }
}

/// Where the static aeroelastic iteration stands after one outer iteration, for a
/// caller that shows progress ([`static_aeroelastic_observed`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StaticProgress {
    /// Outer iterations done, this one included (1, 2, ...).
    pub iteration: usize,
    /// The most outer iterations.
    pub max_iterations: usize,
    /// Largest change of a generalised coordinate in this iteration (units of q).
    pub change: f64,
    /// The change below which it has converged (the relative tolerance times the
    /// largest |q|), units of q.
    pub target: f64,
}

/// The static aeroelastic state at dynamic pressure `q_pa` (Eq. 32), by fixed-point
/// iteration K q = Q F(q) on the flowfield held in `solver`. Returns q and the
/// iterations used; the solver is left in the converged static state.
pub fn static_aeroelastic(
    solver: &mut Solver,
    model: &ModalModel,
    modes: &WingModes,
    q_pa: f64,
    velocity_m_s: f64,
) -> Result<StaticState, RunError> {
    static_aeroelastic_observed(solver, model, modes, q_pa, velocity_m_s, &mut |_| {})
}

/// As [`static_aeroelastic`], telling `observer` of every outer iteration (it only
/// watches).
pub fn static_aeroelastic_observed(
    solver: &mut Solver,
    model: &ModalModel,
    modes: &WingModes,
    q_pa: f64,
    velocity_m_s: f64,
    observer: &mut dyn FnMut(&StaticProgress),
) -> Result<StaticState, RunError> {
    let nm = model.mode_count();
    let mut q = vec![0.0; nm];
    let zeros = vec![0.0; nm];
    let mut force = vec![0.0; nm];
    let mut motion = SurfaceMotion::zeros(modes.n_points);
    let mut history = Vec::new();
    let mut q_history = Vec::new();
    for it in 0..STATIC_MAX_ITER {
        modes.surface(&q, &zeros, velocity_m_s, &mut motion);
        solver
            .set_surface(&motion)
            .map_err(|e| RunError::Aero(e.to_string()))?;
        for _ in 0..STATIC_FLOW_STEPS {
            // In the first iteration the wing is still rigid (q = 0): a divergence then
            // is the flow's own. Later the static deflection may be what broke it (a
            // static divergence at this Q): an unstable run, as before.
            solver.step().map_err(|e| {
                if it == 0 {
                    steady_err(
                        e,
                        "the flow of the rigid wing at the start of the static iteration",
                    )
                } else {
                    tsd_err(e, 0, 0.0)
                }
            })?;
        }
        solver
            .generalized_forces(&modes.w, &mut force)
            .map_err(|e| RunError::Aero(e.to_string()))?;
        let mut change: f64 = 0.0;
        let mut size: f64 = 0.0;
        for m in 0..nm {
            let k = model.stiffness(m);
            let target = q_pa * force[m] / k;
            // Under-relaxed update: the aerodynamic stiffness softens the problem
            // near divergence, where a plain fixed point would oscillate.
            let next = q[m] + 0.7 * (target - q[m]);
            change = change.max((next - q[m]).abs());
            size = size.max(next.abs());
            q[m] = next;
        }
        history.push(change);
        q_history.push(q.clone());
        let target = STATIC_TOL * size.max(1e-6);
        observer(&StaticProgress {
            iteration: it + 1,
            max_iterations: STATIC_MAX_ITER,
            change,
            target,
        });
        if change <= target {
            return Ok(StaticState {
                q,
                iterations: it + 1,
                converged: true,
                change_history: history,
                q_history,
            });
        }
    }
    Ok(StaticState {
        q,
        iterations: STATIC_MAX_ITER,
        converged: false,
        change_history: history,
        q_history,
    })
}

/// Result of the static aeroelastic iteration.
#[derive(Debug, Clone, PartialEq)]
pub struct StaticState {
    /// Static generalised displacements.
    pub q: Vec<f64>,
    /// Outer iterations used.
    pub iterations: usize,
    /// Whether the largest change fell below the relative tolerance.
    pub converged: bool,
    /// Largest change of q per iteration.
    pub change_history: Vec<f64>,
    /// q after each iteration.
    pub q_history: Vec<Vec<f64>>,
}

/// A solver at the run's conditions, restarted from the cached steady flow.
pub fn prepared_solver(
    case: &Case,
    spec: &RunSpec,
    ctx: &RunContext,
    subiterations: usize,
) -> Result<Solver, RunError> {
    let mut cfg = solver_config(case, spec, ctx.threads)?;
    cfg.subiterations = 1;
    let mut solver = Solver::new(cfg.clone()).map_err(|e| RunError::Aero(e.to_string()))?;
    // The steady flow is a property of the Mach number and the mesh, not of the time
    // step; it is cached under the Mach number and restored into this solver.
    let flow = ctx
        .steady
        .get_or_compute(SteadyKey::new(case, spec.mach), case, &mut solver)
        .map_err(|e| steady_err(e, "the steady (rigid) flow"))?;
    let mut cfg_dyn = cfg;
    cfg_dyn.subiterations = subiterations;
    let mut solver = Solver::new(cfg_dyn).map_err(|e| RunError::Aero(e.to_string()))?;
    solver
        .restore_state(&flow.state)
        .map_err(|e| RunError::Aero(format!("restarting from the steady flow: {e}")))?;
    Ok(solver)
}

/// A coupled TSD run advanced one step at a time: the solver restarted from the
/// steady flow, the static aeroelastic state (Eq. 32), then the dynamic run from that
/// state plus the specification's initial deflection and velocity.
pub struct CoupledRun {
    solver: Solver,
    modes: WingModes,
    integ: StateTransition,
    state: StateTransitionState,
    motion: SurfaceMotion,
    /// Generalised forces F_n, N (per unit q).
    force: Vec<f64>,
    gf: Vec<f64>,
    q_dyn: f64,
    velocity_m_s: f64,
    dt_s: f64,
    c_r: f64,
    s_ref: f64,
    /// Half-wing lift and moment at the current step, N and N m.
    lift_n: f64,
    moment_n_m: f64,
    statics: StaticState,
    /// Per mode (generalised mass, natural circular frequency): the weights of the
    /// modal energy that tells a growing motion from a breaking flow.
    energy_weights: Vec<(f64, f64)>,
    /// Modal energy of the initial disturbance (about the static state).
    energy0: f64,
    /// The flow solver's divergence, when a step failed in the flow.
    flow_divergence: Option<TsdError>,
}

/// A run whose flow diverged while the modal amplitude (energy norm about the static
/// state) stayed below this multiple of the initial disturbance is a flow failure: a
/// small-disturbance flow that was bounded at the initial amplitude does not break
/// because the motion is unchanged; the flow broke by itself.
pub const FLOW_FAILURE_AMPLITUDE_RATIO: f64 = 3.0;

impl std::fmt::Debug for CoupledRun {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("CoupledRun")
            .field("step", &self.state.step)
            .field("q", &self.state.q)
            .field("q_pa", &self.q_dyn)
            .finish_non_exhaustive()
    }
}

impl CoupledRun {
    /// Prepares the run of `spec`: steady flow (cached in `ctx`), static aeroelastic
    /// state, initial condition imposed. The forces of step 0 are those of the
    /// static state (the flow has not yet seen the initial deflection: the impulsive
    /// start of the seed paper).
    pub fn new(
        case: &Case,
        model: &ModalModel,
        spec: &RunSpec,
        ctx: &RunContext,
    ) -> Result<CoupledRun, RunError> {
        let mut solver = prepared_solver(case, spec, ctx, DYNAMIC_SUBITERATIONS)?;
        let modes = WingModes::sample(&solver, model);
        let v = spec.velocity_m_s;
        let nm = model.mode_count();
        let statics = static_aeroelastic(&mut solver, model, &modes, spec.q_pa, v)?;
        let integ = StateTransition::new(model, spec.dt_s)
            .map_err(|e| RunError::Structure(e.to_string()))?;
        let q0: Vec<f64> = statics
            .q
            .iter()
            .zip(&spec.initial_q)
            .map(|(a, b)| a + b)
            .collect();
        let state = integ
            .new_state(&q0, &spec.initial_qdot)
            .map_err(|e| RunError::Structure(e.to_string()))?;
        let mut run = CoupledRun {
            s_ref: solver.reference_area(),
            solver,
            motion: SurfaceMotion::zeros(modes.n_points),
            modes,
            integ,
            state,
            force: vec![0.0; nm],
            gf: vec![0.0; nm],
            q_dyn: spec.q_pa,
            velocity_m_s: v,
            dt_s: spec.dt_s,
            c_r: case.planform.root_chord_m,
            lift_n: 0.0,
            moment_n_m: 0.0,
            statics,
            energy_weights: model
                .generalized_mass
                .iter()
                .zip(&model.omega_rad_s)
                .map(|(m, w)| (*m, *w))
                .collect(),
            energy0: 0.0,
            flow_divergence: None,
        };
        run.energy0 = run.modal_energy(&spec.initial_q, &spec.initial_qdot, false);
        run.modes
            .surface(&run.state.q, &run.state.qdot, v, &mut run.motion);
        run.solver
            .set_surface(&run.motion)
            .map_err(|e| RunError::Aero(e.to_string()))?;
        run.update_forces();
        Ok(run)
    }

    /// Generalised forces, lift and moment from the flow's current level, in one
    /// pass over the wing points (each Cp evaluated once). No allocation.
    fn update_forces(&mut self) {
        let n = self.modes.n_points;
        self.gf.iter_mut().for_each(|g| *g = 0.0);
        let (mut l, mut m) = (0.0, 0.0);
        for (p, w) in self.solver.wing_points().iter().enumerate() {
            let (cu, cl) = self.solver.surface_cp(p);
            let d = cl - cu;
            l += d * w.area;
            m -= d * (w.x - 0.25) * w.area;
            let da = d * w.area_m2;
            for (k, g) in self.gf.iter_mut().enumerate() {
                *g += self.modes.w[k * n + p] * da;
            }
        }
        for (f, g) in self.force.iter_mut().zip(&self.gf) {
            *f = self.q_dyn * g;
        }
        // C_L S q and C_M S c_r q with S = s_ref c_r^2 (the loads' definitions).
        let area_m2 = self.s_ref * self.c_r * self.c_r;
        self.lift_n = l / self.s_ref * self.q_dyn * area_m2;
        self.moment_n_m = m / self.s_ref * self.q_dyn * area_m2 * self.c_r;
    }

    /// One coupled step: structural predictor, surface condition, flow step, forces,
    /// structural corrector.
    pub fn step(&mut self) -> Result<(), RunError> {
        self.step_inner(true)
    }

    /// The coupling work of one step without the flow step (predictor, surface
    /// condition, forces, corrector): to measure the coupling's cost. Leaves the flow
    /// and the structure out of step; for measurements only.
    pub fn coupling_only_step(&mut self) -> Result<(), RunError> {
        self.step_inner(false)
    }

    fn step_inner(&mut self, flow: bool) -> Result<(), RunError> {
        let n = self.state.step + 1;
        self.integ
            .predict(&mut self.state, &self.force)
            .map_err(|e| RunError::Structure(e.to_string()))?;
        self.modes.surface(
            &self.state.q_pred,
            &self.state.qdot_pred,
            self.velocity_m_s,
            &mut self.motion,
        );
        self.solver
            .set_surface(&self.motion)
            .map_err(|e| tsd_err(e, n, self.dt_s))?;
        if flow {
            if let Err(e) = self.solver.step() {
                if matches!(e, TsdError::Diverged { .. }) {
                    self.flow_divergence = Some(e.clone());
                }
                return Err(tsd_err(e, n, self.dt_s));
            }
        }
        self.update_forces();
        self.integ
            .correct(&mut self.state, &self.force)
            .map_err(|e| RunError::Structure(e.to_string()))
    }

    /// Modal energy sum_i m_i (qdot_i^2 + omega_i^2 dq_i^2) of (q, qdot), with dq
    /// taken about the static state when `about_static` (else q is the displacement).
    fn modal_energy(&self, q: &[f64], qdot: &[f64], about_static: bool) -> f64 {
        self.energy_weights
            .iter()
            .enumerate()
            .map(|(i, (m, w))| {
                let dq = q[i] - if about_static { self.statics.q[i] } else { 0.0 };
                m * (qdot[i] * qdot[i] + w * w * dq * dq)
            })
            .sum()
    }

    /// Amplitude of the motion now over that of the initial disturbance, in the modal
    /// energy norm about the static state (1 at the start; above 1: the motion grew).
    pub fn amplitude_ratio(&self) -> f64 {
        let e = self.modal_energy(&self.state.q, &self.state.qdot, true);
        if self.energy0 > 0.0 {
            (e / self.energy0).sqrt()
        } else {
            f64::INFINITY
        }
    }

    /// The flow solver's divergence, if the last step failed in the flow.
    pub fn flow_divergence(&self) -> Option<&TsdError> {
        self.flow_divergence.as_ref()
    }

    /// Completed dynamic steps.
    pub fn step_index(&self) -> u64 {
        self.state.step
    }
    /// Generalised displacements now.
    pub fn q(&self) -> &[f64] {
        &self.state.q
    }
    /// Generalised velocities now, 1/s.
    pub fn qdot(&self) -> &[f64] {
        &self.state.qdot
    }
    /// Generalised forces now, N (per unit q).
    pub fn force(&self) -> &[f64] {
        &self.force
    }
    /// Half-wing lift (N) and moment about the root quarter chord (N m, nose up).
    pub fn lift_moment(&self) -> (f64, f64) {
        (self.lift_n, self.moment_n_m)
    }
    /// The static aeroelastic state the run started from.
    pub fn static_state(&self) -> &StaticState {
        &self.statics
    }
    /// The flow solver (read only).
    pub fn solver(&self) -> &Solver {
        &self.solver
    }
    /// The flow solver, e.g. to time a bare flow step. Stepping it directly
    /// desynchronises flow and structure; for measurements only.
    pub fn solver_mut(&mut self) -> &mut Solver {
        &mut self.solver
    }

    /// Surface pressures into `loads` and the elastic deflection (m) per wing point
    /// into `deflection_m` (both reused).
    pub fn surface_into(&self, loads: &mut Loads, deflection_m: &mut Vec<f64>) {
        self.solver.loads_into(loads);
        self.modes.deflection(&self.state.q, deflection_m);
    }
}

/// The flow of `spec` with the structure held at its static aeroelastic state: the
/// same restart and static iteration as the run, then `steps` flow steps with the
/// surface fixed. Returns the flow's divergence if it diverges, with the step counted
/// from the end of the static iteration (as a run counts its steps).
pub fn flow_with_structure_held(
    case: &Case,
    model: &ModalModel,
    spec: &RunSpec,
    ctx: &RunContext,
    steps: u64,
) -> Result<Option<(u64, TsdError)>, RunError> {
    let mut solver = prepared_solver(case, spec, ctx, DYNAMIC_SUBITERATIONS)?;
    let modes = WingModes::sample(&solver, model);
    static_aeroelastic(&mut solver, model, &modes, spec.q_pa, spec.velocity_m_s)?;
    for n in 1..=steps {
        match solver.step() {
            Ok(_) => {}
            Err(e @ TsdError::Diverged { .. }) => return Ok(Some((n, e))),
            Err(e) => return Err(RunError::Aero(e.to_string())),
        }
    }
    Ok(None)
}

/// Decides what a run whose flow diverged at run step `step` was (issue 14): a flow
/// failure when the modal amplitude had stayed small
/// ([`FLOW_FAILURE_AMPLITUDE_RATIO`]) or when the flow diverges as well with the
/// structure held at its static state; otherwise the motion grew and broke the flow,
/// and the run is an aeroelastic divergence (unstable), as before.
fn classify_flow_divergence(
    case: &Case,
    model: &ModalModel,
    spec: &RunSpec,
    ctx: &RunContext,
    run: &CoupledRun,
    flow: &TsdError,
    step: u64,
) -> RunError {
    let err = tsd_err(flow.clone(), step, spec.dt_s);
    let TsdError::Diverged {
        step: solver_step,
        i,
        j,
        k,
        what,
        value,
    } = flow
    else {
        return err;
    };
    let node = [*i as u32, *j as u32, *k as u32];
    let t_s = step as f64 * spec.dt_s;
    let ratio = run.amplitude_ratio();
    let broke = format!(
        "{what} = {value:.4} at node (i, j, k) = ({i}, {j}, {k}) (flow-solver step \
         {solver_step}, counted from the start of the steady solution)"
    );
    if ratio <= FLOW_FAILURE_AMPLITUDE_RATIO {
        return RunError::FlowFailed {
            step,
            t_s,
            node,
            cause: format!(
                "the flow diverged, {broke}, while the modal amplitude was {ratio:.2} times the \
                 initial disturbance (the motion had not grown)"
            ),
        };
    }
    // The motion grew: did it break the flow, or would the flow have broken anyway?
    // A little past the step it failed at.
    let horizon = step + step / 10 + 20;
    match flow_with_structure_held(case, model, spec, ctx, horizon) {
        Ok(Some((n, TsdError::Diverged { i, j, k, .. }))) => RunError::FlowFailed {
            step,
            t_s,
            node,
            cause: format!(
                "the flow diverged, {broke}, with the motion at {ratio:.2} times the initial \
                 disturbance, and it diverges with the structure held at its static state as \
                 well (at step {n}, node ({i}, {j}, {k}))"
            ),
        },
        Ok(_) => match err {
            RunError::Diverged { step, t_s, reason } => RunError::Diverged {
                step,
                t_s,
                reason: format!(
                    "{reason}; the motion grew to {ratio:.1} times the initial disturbance, and \
                     with the structure held static the flow stays bounded for {horizon} steps \
                     (an aeroelastic divergence)"
                ),
            },
            other => other,
        },
        Err(_) => err,
    }
}

/// One coupled TSD run.
pub(crate) fn run(
    case: &Case,
    model: &ModalModel,
    spec: &RunSpec,
    ctx: &RunContext,
    sink: &mut dyn Sink,
) -> Result<RunEnd, RunError> {
    let mut run = CoupledRun::new(case, model, spec, ctx)?;
    let mut emit = Emitter::new(sink, spec);
    let stride = emit.surface_stride();
    let mut loads = Loads::default();
    let mut defl = Vec::new();
    for n in 0..=spec.steps {
        if n > 0 {
            if let Err(e) = run.step() {
                return Err(match run.flow_divergence() {
                    Some(flow) => classify_flow_divergence(case, model, spec, ctx, &run, flow, n),
                    None => e,
                });
            }
        }
        let (l, m) = run.lift_moment();
        if emit.emit(n, run.q(), run.qdot(), run.force(), l, m)? == ControlFlow::Break(()) {
            return Ok(emit.ended(n));
        }
        if let Some(k) = stride {
            if n % k == 0 {
                run.surface_into(&mut loads, &mut defl);
                let snap = SurfaceSnapshot {
                    step: n,
                    t_s: n as f64 * spec.dt_s,
                    q: run.q(),
                    points: run.solver().wing_points(),
                    chordwise: run.solver().grid().nx_wing(),
                    cp_upper: &loads.cp_upper,
                    cp_lower: &loads.cp_lower,
                    dcp: &loads.dcp,
                    deflection_m: &defl,
                    sonic_cp: run.solver().sonic_cp(),
                };
                if emit.surface(&snap) == ControlFlow::Break(()) {
                    return Ok(RunEnd::Cancelled { step: n });
                }
            }
        }
    }
    Ok(RunEnd::Completed { steps: spec.steps })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::aeroelastic::Sample;
    use crate::plan::run_spec;
    use crate::structure::integrate::free_response;
    use flutter_proto::AeroModel;

    /// A Goland-like beam wing (AR 2 x 2) on the coarse mesh, at `alpha_deg`.
    fn case(alpha_deg: f64) -> Case {
        let text = format!(
            r#"
name = "tsd-coupling-test"
[planform]
root_chord_m = 1.8288
tip_chord_m = 1.8288
semispan_m = 3.6576
leading_edge_sweep_deg = 0.0
[section]
kind = "parabolic-arc"
thickness_ratio = 0.04
[structure]
kind = "beam"
elastic_axis_chord_fraction = 0.33
center_of_gravity_chord_fraction = 0.43
mass_per_length_kg_m = 35.71
inertia_about_elastic_axis_kg_m = 8.64
bending_stiffness_n_m2 = 9.77e6
torsion_stiffness_n_m2 = 0.987e6
elements = 8
modes = 2
structural_damping_g = 0.0
[flow]
gamma = 1.4
alpha_deg = {alpha_deg}
speed_of_sound_m_s = 340.29
[sweep]
machs = [0.5]
q_min_pa = 100.0
q_max_pa = 40000.0
[run]
initial_q = [0.0254]
cycles = 1.0
[tsd]
grid = "coarse"
cross_terms = false
time_step = 0.2
steady_max_steps = 600
steady_tolerance = 1e-3
"#
        );
        Case::from_toml_str(&text, "test.toml", std::path::Path::new(".")).expect("test case")
    }

    /// At a vanishing dynamic pressure the coupled run is the free structure: q1(t)
    /// follows the exact free response cos(omega_1 t) of the modal model. Tolerance:
    /// the aerodynamic force at Q = 1e-6 Pa is ~1e-11 of the elastic force, and the
    /// state-transition integrator is exact for a constant force, so the only error
    /// is rounding: 1e-9 of the amplitude.
    #[test]
    fn vanishing_q_recovers_free_vibration() {
        let c = case(0.0);
        let model = crate::structure::modal_model(&c).unwrap();
        let mut spec = run_spec(&c, &model, 0.5, 1e-6, AeroModel::Tsd).unwrap();
        spec.steps = 60;
        let mut run = CoupledRun::new(&c, &model, &spec, &RunContext::default()).unwrap();
        let w = model.omega_rad_s[0];
        let mut worst: f64 = 0.0;
        for n in 1..=spec.steps {
            run.step().unwrap();
            let (q, _) = free_response(w, 0.0, 0.0254, 0.0, n as f64 * spec.dt_s);
            worst = worst.max((run.q()[0] - q).abs());
            assert!(run.q()[1].abs() < 1e-12, "mode 2 excited: {}", run.q()[1]);
        }
        assert!(
            worst < 1e-9 * 0.0254,
            "deviation {worst:e} m from the free response"
        );
    }

    /// The static aeroelastic state at alpha = 2 deg satisfies Eq. 32, K q = Q F(q),
    /// on the flow it leaves in the solver: relative residual below 2e-3 (the
    /// iteration stops at a 1e-4 relative change, and each flow solve is 60 steps of a
    /// pseudo-time march, not a converged steady state, so the force lags a little).
    /// At alpha = 0 on the symmetric section, q = 0 exactly.
    #[test]
    fn static_aeroelastic_satisfies_eq32() {
        let c = case(2.0);
        let model = crate::structure::modal_model(&c).unwrap();
        let spec = run_spec(&c, &model, 0.5, 3000.0, AeroModel::Tsd).unwrap();
        let ctx = RunContext::default();
        let mut solver = prepared_solver(&c, &spec, &ctx, 1).unwrap();
        let modes = WingModes::sample(&solver, &model);
        let st =
            static_aeroelastic(&mut solver, &model, &modes, spec.q_pa, spec.velocity_m_s).unwrap();
        assert!(st.converged, "{st:?}");
        assert!(st.q[0] > 0.0, "lift must bend the wing up: {:?}", st.q);
        let mut f = vec![0.0; 2];
        solver.generalized_forces(&modes.w, &mut f).unwrap();
        for m in 0..2 {
            let kq = model.stiffness(m) * st.q[m];
            let qf = spec.q_pa * f[m];
            let scale = (model.stiffness(0) * st.q[0]).abs();
            assert!(
                (kq - qf).abs() < 2e-3 * scale,
                "mode {m}: K q = {kq}, Q F = {qf}"
            );
        }
        let c0 = case(0.0);
        let mut s0 = prepared_solver(&c0, &spec, &ctx, 1).unwrap();
        let st0 =
            static_aeroelastic(&mut s0, &model, &modes, spec.q_pa, spec.velocity_m_s).unwrap();
        assert!(st0.q.iter().all(|q| q.abs() < 1e-12), "{:?}", st0.q);
    }

    /// The observers of `flutter static`'s two phases see every step of the steady
    /// flow and every outer iteration of Eq. 32, in order, with the values the results
    /// return (the last steady residual is the report's last, each iteration's change
    /// the history's), and only watch: the observed steady flow is the run's own to
    /// the last bit, and the observed static state equals the unobserved one.
    #[test]
    fn observers_of_the_steady_flow_and_the_static_iteration() {
        let c = case(2.0);
        let model = crate::structure::modal_model(&c).unwrap();
        let spec = run_spec(&c, &model, 0.5, 3000.0, AeroModel::Tsd).unwrap();
        let mut steps = Vec::new();
        let mut last = f64::NAN;
        let flow =
            steady_flow_observed(&c, &spec, 1, &mut |p: &crate::aero::tsd::SteadyProgress| {
                steps.push(p.steps);
                last = p.residual;
            })
            .unwrap();
        assert_eq!(flow, steady_flow(&c, &spec, 1).unwrap());
        assert_eq!(steps, (1..=flow.report.steps).collect::<Vec<_>>());
        assert_eq!(
            last.to_bits(),
            flow.report.residuals.last().unwrap().to_bits()
        );

        let ctx = RunContext::default();
        ctx.steady.insert(SteadyKey::new(&c, spec.mach), flow);
        let mut solver = prepared_solver(&c, &spec, &ctx, 1).unwrap();
        let modes = WingModes::sample(&solver, &model);
        let mut seen: Vec<StaticProgress> = Vec::new();
        let st = static_aeroelastic_observed(
            &mut solver,
            &model,
            &modes,
            spec.q_pa,
            spec.velocity_m_s,
            &mut |p: &StaticProgress| seen.push(*p),
        )
        .unwrap();
        let mut plain_solver = prepared_solver(&c, &spec, &ctx, 1).unwrap();
        let plain = static_aeroelastic(
            &mut plain_solver,
            &model,
            &modes,
            spec.q_pa,
            spec.velocity_m_s,
        )
        .unwrap();
        assert_eq!(st, plain, "an observer changed the static state");
        assert!(st.converged);
        let iterations: Vec<usize> = seen.iter().map(|p| p.iteration).collect();
        assert_eq!(iterations, (1..=st.iterations).collect::<Vec<_>>());
        let changes: Vec<f64> = seen.iter().map(|p| p.change).collect();
        assert_eq!(changes, st.change_history);
        let end = seen.last().unwrap();
        assert!(end.change <= end.target && end.max_iterations == STATIC_MAX_ITER);
        assert!(seen[..seen.len() - 1].iter().all(|p| p.change > p.target));
    }

    /// The steady flow computed by [`steady_flow`] is the one a run computes for its
    /// cache, to the last bit; a run restarted from an inserted copy of it gives the
    /// same samples, to the last bit, as a run that computed it itself (this is what
    /// lets the coordinator hand one worker's flow to the others).
    #[test]
    fn steady_flow_is_the_runs_own_and_restarts_it_exactly() {
        let c = case(1.0);
        let model = crate::structure::modal_model(&c).unwrap();
        let mut spec = run_spec(&c, &model, 0.5, 2000.0, AeroModel::Tsd).unwrap();
        spec.steps = 10;
        let flow = steady_flow(&c, &spec, 1).unwrap();
        assert!(flow.report.converged, "{:?}", flow.report.steps);
        let own = RunContext::default();
        let mut a: Vec<Vec<f64>> = Vec::new();
        let mut sink_a = |s: &Sample<'_>| {
            a.push(s.q.iter().chain(s.force).copied().collect());
            ControlFlow::Continue(())
        };
        run(&c, &model, &spec, &own, &mut sink_a).unwrap();
        assert_eq!(*own.steady.get(SteadyKey::new(&c, 0.5)).unwrap(), flow);
        check_steady_flow(&c, 0.5, &flow).unwrap();
        let given = RunContext::default();
        given.steady.insert(SteadyKey::new(&c, 0.5), flow.clone());
        let mut b: Vec<Vec<f64>> = Vec::new();
        let mut sink_b = |s: &Sample<'_>| {
            b.push(s.q.iter().chain(s.force).copied().collect());
            ControlFlow::Continue(())
        };
        run(&c, &model, &spec, &given, &mut sink_b).unwrap();
        let bits =
            |v: &Vec<Vec<f64>>| -> Vec<u64> { v.iter().flatten().map(|x| x.to_bits()).collect() };
        assert_eq!(bits(&a), bits(&b));
    }

    /// A flow of another mesh, another Mach number, or with corrupt or truncated
    /// bytes is refused with an error naming the field, never a panic.
    #[test]
    fn foreign_or_corrupt_steady_flows_are_refused() {
        let c = case(0.0);
        let model = crate::structure::modal_model(&c).unwrap();
        let spec = run_spec(&c, &model, 0.5, 2000.0, AeroModel::Tsd).unwrap();
        let flow = steady_flow(&c, &spec, 1).unwrap();
        let mut other = c.clone();
        other.planform.semispan_m *= 1.5;
        let e = check_steady_flow(&other, 0.5, &flow)
            .unwrap_err()
            .to_string();
        assert!(e.contains("steady.grid_fingerprint"), "{e}");
        let e = check_steady_flow(&c, 0.6, &flow).unwrap_err().to_string();
        assert!(e.contains("steady.state") && e.contains("Mach"), "{e}");
        let mut bad = flow.clone();
        let mid = bad.state.len() / 2;
        bad.state[mid] ^= 0x40;
        let e = check_steady_flow(&c, 0.5, &bad).unwrap_err().to_string();
        assert!(e.contains("steady.state") && e.contains("checksum"), "{e}");
        for cut in [0, 7, 20, flow.state.len() - 1] {
            let mut t = flow.clone();
            t.state.truncate(cut);
            let e = check_steady_flow(&c, 0.5, &t).unwrap_err().to_string();
            assert!(e.contains("steady.state"), "cut {cut}: {e}");
        }
    }

    /// Snapshots come every `stride` steps from step 0; their deflection is
    /// sum phi_i q_i at the wing points (to rounding, 1e-12 m) and dCp = Cp_lower -
    /// Cp_upper; the samples equal those of a plain closure sink to the last bit (the
    /// trait's default methods keep closures working and snapshots change nothing).
    #[test]
    fn surface_snapshots() {
        struct Snap {
            step: u64,
            q: Vec<f64>,
            points: Vec<crate::aero::tsd::WingPoint>,
            chordwise: usize,
            defl: Vec<f64>,
            dcp_err: f64,
        }
        #[derive(Default)]
        struct S {
            samples: Vec<Vec<f64>>,
            snaps: Vec<Snap>,
        }
        impl Sink for S {
            fn sample(&mut self, s: &Sample<'_>) -> ControlFlow<()> {
                self.samples.push(s.q.to_vec());
                ControlFlow::Continue(())
            }
            fn surface_stride(&self) -> Option<u64> {
                Some(5)
            }
            fn surface(&mut self, s: &SurfaceSnapshot<'_>) -> ControlFlow<()> {
                let dcp_err = s
                    .dcp
                    .iter()
                    .zip(s.cp_upper.iter().zip(s.cp_lower))
                    .map(|(d, (u, l))| (d - (l - u)).abs())
                    .fold(0.0, f64::max);
                self.snaps.push(Snap {
                    step: s.step,
                    q: s.q.to_vec(),
                    points: s.points.to_vec(),
                    chordwise: s.chordwise,
                    defl: s.deflection_m.to_vec(),
                    dcp_err,
                });
                ControlFlow::Continue(())
            }
        }
        let c = case(0.0);
        let model = crate::structure::modal_model(&c).unwrap();
        let mut spec = run_spec(&c, &model, 0.5, 2000.0, AeroModel::Tsd).unwrap();
        spec.steps = 12;
        let ctx = RunContext::default();
        let mut with = S::default();
        run(&c, &model, &spec, &ctx, &mut with).unwrap();
        let mut plain: Vec<Vec<f64>> = Vec::new();
        let mut closure = |s: &Sample<'_>| {
            plain.push(s.q.to_vec());
            ControlFlow::Continue(())
        };
        run(&c, &model, &spec, &ctx, &mut closure).unwrap();
        assert_eq!(with.samples, plain);
        let steps: Vec<u64> = with.snaps.iter().map(|s| s.step).collect();
        assert_eq!(steps, vec![0, 5, 10]);
        for sn in &with.snaps {
            assert!(sn.dcp_err == 0.0, "dCp differs by {}", sn.dcp_err);
            // A chordwise row is the points of one span station, each row from the
            // leading edge (xi rising), the rows from the root (eta rising).
            let nx = sn.chordwise;
            assert!(
                nx > 1 && sn.points.len() % nx == 0,
                "{nx} of {}",
                sn.points.len()
            );
            for row in sn.points.chunks(nx) {
                assert!(row.iter().all(|p| p.eta == row[0].eta));
                assert!(row.windows(2).all(|w| w[1].xi > w[0].xi));
            }
            assert!(sn
                .points
                .chunks(nx)
                .collect::<Vec<_>>()
                .windows(2)
                .all(|w| w[1][0].eta > w[0][0].eta));
            for (p, pt) in sn.points.iter().enumerate() {
                let w: f64 = (0..model.mode_count())
                    .map(|m| model.shapes.eval(m, pt.x_m, pt.y_m).w * sn.q[m])
                    .sum();
                assert!(
                    (w - sn.defl[p]).abs() < 1e-12,
                    "point {p}: {w} vs {}",
                    sn.defl[p]
                );
            }
        }
    }
}
