//! Steady ("static rigid") solutions by time marching to convergence.

use super::solver::Solver;
use super::TsdError;

/// Steps at the configured time step before the pseudo-time cycles (the impulsive
/// start, whose largest residual is the reference of the tolerance).
const START_STEPS: usize = 10;
/// Pseudo time steps of one cycle, as multiples of the configured one: a geometric
/// sequence, as the relaxation parameters of approximate-factorisation relaxation
/// schemes are chosen, so that the short error waves are damped by the small steps
/// and the long ones (the far field's potential level) covered by the large steps.
/// Chosen among 9 sequences on the Goland-transonic steady flow at M 0.875, alpha 0
/// and 1 deg (paper mesh): 458 and 298 steps to the 1e-5 tolerance (1, 3, 10, 30,
/// 100 twice each: 714 and 307; 1, 10, 100: no convergence in 3000).
const PSEUDO_SEQUENCE: [f64; 7] = [1.0, 2.0, 5.0, 10.0, 20.0, 50.0, 100.0];
/// Steps per entry of the sequence.
const PSEUDO_REPEATS: usize = 1;
/// A cycle of a sequence cut to at most `SLOW_TOP` steps (its large steps having
/// failed) that reduces the checked residual by less than this factor ends the cycles;
/// the plain march continues. (Measured: the full sequence beats the plain march even
/// at 0.95 per cycle in 3-D; cut to 1 and 3 times dt on the 2-D flat plate at M 0.2 it
/// did not.)
const SLOW_CYCLE: f64 = 0.93;
const SLOW_TOP: usize = 3;

/// Result of a steady solution.
#[derive(Debug, Clone, PartialEq)]
pub struct SteadyReport {
    /// RMS of phi_t over the mesh after each step (c_r / U units; a pseudo step's
    /// with its own time step).
    pub residuals: Vec<f64>,
    /// True when the residual of a step at the configured time step fell below `tol`
    /// times the largest residual of the impulsive start (or of the plain march).
    pub converged: bool,
    /// Steps taken.
    pub steps: usize,
}

/// Where a steady solution stands after one of its steps, for a caller that shows
/// progress ([`Solver::steady_observed`]). Residuals are RMS of phi_t in c_r / U units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SteadyProgress {
    /// Steps taken so far, this one included (1, 2, ...: one more at every call).
    pub steps: usize,
    /// The most steps the solution may take.
    pub max_steps: usize,
    /// This step's residual (a pseudo step's with its own time step): the entry
    /// `steps - 1` of [`SteadyReport::residuals`].
    pub residual: f64,
    /// The residual of the latest step tested against the tolerance (a step at the
    /// configured time step), or `residual` before the first such step.
    pub tested_residual: f64,
    /// The reference of the tolerance so far: the largest residual of the steps at the
    /// configured time step (or the restart's reference, if larger).
    pub peak: f64,
    /// The tolerance, relative to `peak`: converged once `tested_residual <=
    /// tolerance * peak`.
    pub tolerance: f64,
}

/// The residual history of a steady solution as it grows, telling the observer of
/// every step.
struct Trace<'a> {
    residuals: Vec<f64>,
    max_steps: usize,
    tolerance: f64,
    tested: Option<f64>,
    observer: &'a mut dyn FnMut(&SteadyProgress),
}

impl Trace<'_> {
    fn len(&self) -> usize {
        self.residuals.len()
    }

    /// Records one step's residual; `tested`: a step at the configured time step,
    /// whose residual is the one tested against `tolerance * peak`.
    fn push(&mut self, residual: f64, tested: bool, peak: f64) {
        self.residuals.push(residual);
        if tested {
            self.tested = Some(residual);
        }
        (self.observer)(&SteadyProgress {
            steps: self.residuals.len(),
            max_steps: self.max_steps,
            residual,
            tested_residual: self.tested.unwrap_or(residual),
            peak,
            tolerance: self.tolerance,
        });
    }
}

impl Solver {
    /// Marches with the surface held fixed to a steady solution, at most `max_steps`
    /// steps: converged when the RMS of phi_t of a step at the configured time step
    /// has fallen below `tol` times its largest value in the run (or is exactly zero).
    ///
    /// Acceleration (pseudo-time-step sequencing on the same discretisation; a steady
    /// solution of the scheme does not depend on its time step): after
    /// `START_STEPS` steps at the configured step (the impulsive start, the reference
    /// of the tolerance), cycles of `PSEUDO_REPEATS` steps at each time step of
    /// `PSEUDO_SEQUENCE` (1 to 100 times the configured one), each cycle followed by a
    /// check step at the configured time step from a steady past (phi^{n-1} = phi^n),
    /// whose phi_t is the one tested. Why the plain march stalls: its residual falls
    /// fast to about 1e-4 of its peak, then by a factor e only every 1000-1400 steps
    /// (M 0.875, dt 0.1, paper mesh). After 2000 steps the change per step is a smooth
    /// drift of the level of the potential, nearly uniform across each xi plane (RMS
    /// equal to the mean), largest on the inflow plane (39 % of the squared residual
    /// there alone) and falling downstream: the far field's potential level, which
    /// the upstream condition relaxes only at the rate |1 - 1/M| / (2 r) of its
    /// cylindrical-spreading term (r about 16 c_r: a time constant of about
    /// 220 c_r / U, 2200 steps), while the upstream-running acoustic wave crosses the
    /// 15 c_r ahead of the wing at |1 - 1/M| = 0.14. Neither round-off nor the
    /// shock: a physical time scale of the far-field condition, which large pseudo
    /// steps cover in few steps.
    /// A cycle that diverges or whose checked residual grew (strong shocks at large
    /// steps) is undone and the largest step dropped from the sequence; with none
    /// left, the plain march continues; if that diverges, from the state after the
    /// impulsive start, as
    /// the march without acceleration would (the steps already taken still count). A
    /// cut sequence whose cycles gain little hands over to the plain march from the
    /// checked state. The residual history holds every step taken, the pseudo steps'
    /// phi_t with their own time step. On return the solver's time step is the
    /// configured one again.
    pub fn steady(&mut self, max_steps: usize, tol: f64) -> Result<SteadyReport, TsdError> {
        self.steady_with_reference(max_steps, tol, 0.0)
    }

    /// As [`Solver::steady`], converged when the RMS of phi_t is below `tol` times the
    /// larger of `reference` and the largest residual of this run's steps at the
    /// configured time step: a restarted solution passes the peak residual of the run
    /// it continues.
    pub fn steady_with_reference(
        &mut self,
        max_steps: usize,
        tol: f64,
        reference: f64,
    ) -> Result<SteadyReport, TsdError> {
        self.steady_observed(max_steps, tol, reference, &mut |_| {})
    }

    /// As [`Solver::steady_with_reference`], telling `observer` of every step (its
    /// step counts rise by one at each call; the last call's residual is the last of
    /// the returned history). The observer only watches: the solution is the same
    /// whatever it does.
    pub fn steady_observed(
        &mut self,
        max_steps: usize,
        tol: f64,
        reference: f64,
        observer: &mut dyn FnMut(&SteadyProgress),
    ) -> Result<SteadyReport, TsdError> {
        if !(reference.is_finite() && reference >= 0.0) {
            return Err(TsdError::Config {
                field: "reference",
                value: reference.to_string(),
                reason: "must be finite and non-negative".into(),
            });
        }
        if !(tol.is_finite() && tol > 0.0 && tol < 1.0) {
            return Err(TsdError::Config {
                field: "steady_tolerance",
                value: tol.to_string(),
                reason: "must lie in (0, 1)".into(),
            });
        }
        let base = self.cfg.dt;
        let mut trace = Trace {
            residuals: Vec::with_capacity(max_steps),
            max_steps,
            tolerance: tol,
            tested: None,
            observer,
        };
        let out = self.steady_march(tol, reference, &mut trace);
        self.set_march_dt(base);
        out
    }

    fn steady_march(
        &mut self,
        tol: f64,
        reference: f64,
        residuals: &mut Trace<'_>,
    ) -> Result<SteadyReport, TsdError> {
        let base = self.cfg.dt;
        let max_steps = residuals.max_steps;
        let mut peak: f64 = reference;
        let report = |residuals: &mut Trace<'_>, converged: bool| {
            let residuals = std::mem::take(&mut residuals.residuals);
            SteadyReport {
                steps: residuals.len(),
                residuals,
                converged,
            }
        };
        // The impulsive start at the configured step: its residuals are the
        // reference of the tolerance, as in a plain time-accurate march.
        while residuals.len() < max_steps.min(START_STEPS) {
            let info = self.step()?;
            peak = peak.max(info.residual);
            residuals.push(info.residual, true, peak);
            if info.residual == 0.0 || info.residual <= tol * peak {
                return Ok(report(residuals, true));
            }
        }
        // Pseudo-time cycles, each followed by a check step at the configured time
        // step from a steady past.
        let start = self.save_state();
        let mut top = PSEUDO_SEQUENCE.len();
        let mut checkpoint = self.phi.clone();
        let mut last_check = peak;
        while top > 1 && residuals.len() < max_steps {
            let cycle = self.pseudo_cycle(&PSEUDO_SEQUENCE[..top], base, peak, residuals);
            let checked = cycle.and_then(|()| {
                self.set_march_dt(base);
                self.steady_past();
                self.step()
            });
            match checked {
                Ok(info) if info.residual <= last_check => {
                    residuals.push(info.residual, true, peak);
                    if info.residual == 0.0 || info.residual <= tol * peak {
                        return Ok(report(residuals, true));
                    }
                    checkpoint.copy_from_slice(&self.phi);
                    let slow = top <= SLOW_TOP && info.residual > SLOW_CYCLE * last_check;
                    last_check = info.residual;
                    if slow {
                        // Short sequences no longer pay: the plain march (whose
                        // three-level scheme keeps its momentum, which each check's
                        // steady past discards) continues from this checked state.
                        break;
                    }
                }
                // Diverged, or the checked residual grew over the cycle: back to the
                // last checked field without the largest step.
                other => {
                    if let Ok(info) = other {
                        residuals.push(info.residual, true, peak);
                    }
                    top -= 1;
                    self.set_march_dt(base);
                    self.phi.copy_from_slice(&checkpoint);
                    self.steady_past();
                }
            }
        }
        // The plain time-accurate march. If it diverges from a state the large steps
        // left (a strong shock can pass the check and still diverge later at the
        // configured step), once more from the state after the impulsive start, as
        // the march without acceleration would run (the steps taken still count).
        self.set_march_dt(base);
        let mut restarted = false;
        while residuals.len() < max_steps {
            let info = match self.step() {
                Ok(info) => info,
                Err(_) if !restarted => {
                    restarted = true;
                    self.restore_state(&start)?;
                    continue;
                }
                Err(e) => return Err(e),
            };
            peak = peak.max(info.residual);
            residuals.push(info.residual, true, peak);
            if info.residual == 0.0 || info.residual <= tol * peak {
                return Ok(report(residuals, true));
            }
        }
        Ok(report(residuals, false))
    }

    /// One cycle of the pseudo-time sequence `factors` (multiples of the configured
    /// step `base`, each for `PSEUDO_REPEATS` steps), leaving room for the check step
    /// within the most steps. The residuals of the pseudo steps (phi_t with the pseudo
    /// time step) go into `residuals`; `peak` is the tolerance's reference.
    fn pseudo_cycle(
        &mut self,
        factors: &[f64],
        base: f64,
        peak: f64,
        residuals: &mut Trace<'_>,
    ) -> Result<(), TsdError> {
        for &f in factors {
            for _ in 0..PSEUDO_REPEATS {
                if residuals.len() + 1 >= residuals.max_steps {
                    return Ok(());
                }
                self.set_march_dt(base * f);
                let info = self.step()?;
                residuals.push(info.residual, false, peak);
            }
        }
        Ok(())
    }
}
