//! Forced harmonic motion: pitch, plunge or a mode shape, started from the state the
//! solver holds (normally the steady solution), and the first harmonic of the loads.
//!
//! Reduced frequency k = omega b_r / U with b_r = c_r / 2 the root semichord, so in
//! solver units (time c_r / U) omega = 2 k. The motion is A sin(omega t) from t = 0
//! (the start of forcing). The number of steps per cycle is rounded to an integer and
//! omega adjusted to match (the k actually used is reported). The first harmonic of a
//! load s(t) over the last cycles is s_hat = (2/N) sum s(t_m) exp(-i omega t_m), and the
//! result per unit amplitude is H = s_hat / (-i A), so that s ~ mean + Re(H A e^{i omega t})
//! for the motion A sin(omega t) = Re(-i A e^{i omega t}): |H| is the magnitude per unit
//! amplitude and arg H the phase lead of the load over the motion.

use super::solver::{Solver, SurfaceMotion};
use super::TsdError;

/// A forced motion shape.
#[derive(Debug, Clone, PartialEq)]
pub enum ForcedMotion {
    /// Rigid pitch, nose up positive, amplitude in radians, about the axis at
    /// `axis_xc` local chords aft of each station's leading edge.
    Pitch { axis_xc: f64 },
    /// Rigid plunge, up positive, amplitude in c_r.
    Plunge,
    /// A mode shape at the wing points: deflection (c_r per unit amplitude, up) and
    /// streamwise slope dw/dx per unit amplitude.
    Mode {
        deflection: Vec<f64>,
        slope: Vec<f64>,
    },
}

/// A forced-motion run.
#[derive(Debug, Clone, PartialEq)]
pub struct ForcedSpec {
    pub motion: ForcedMotion,
    /// Amplitude A (radians for pitch, c_r for plunge, mode units for a mode).
    pub amplitude: f64,
    /// Reduced frequency k = omega c_r / (2 U).
    pub reduced_frequency: f64,
    /// Cycles to run.
    pub cycles: usize,
    /// Last cycles used for the Fourier projection (at most `cycles`).
    pub fourier_cycles: usize,
}

/// A complex first-harmonic amplitude per unit motion amplitude.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Harmonic {
    pub re: f64,
    pub im: f64,
}

impl Harmonic {
    /// Magnitude.
    pub fn magnitude(&self) -> f64 {
        self.re.hypot(self.im)
    }
    /// Phase (lead over the motion), degrees.
    pub fn phase_deg(&self) -> f64 {
        self.im.atan2(self.re).to_degrees()
    }
}

/// Result of a forced-motion run.
#[derive(Debug, Clone, PartialEq)]
pub struct ForcedResult {
    /// Reduced frequency actually used (steps per cycle rounded).
    pub k_used: f64,
    /// Steps per cycle.
    pub steps_per_cycle: usize,
    /// First harmonic of C_L per unit amplitude.
    pub cl: Harmonic,
    /// First harmonic of C_M (root quarter chord, nose up) per unit amplitude.
    pub cm: Harmonic,
    /// Mean C_L over the projection cycles.
    pub cl_mean: f64,
    /// C_L after every step.
    pub cl_history: Vec<f64>,
    /// C_M after every step.
    pub cm_history: Vec<f64>,
    /// Motion displacement A sin(omega t) after every step (amplitude units).
    pub motion_history: Vec<f64>,
    /// Time step, c_r / U.
    pub dt: f64,
}

impl Solver {
    /// Runs a forced harmonic motion from the state held (see the module docs).
    pub fn forced(&mut self, spec: &ForcedSpec) -> Result<ForcedResult, TsdError> {
        let bad = |field: &'static str, v: String, r: &str| TsdError::Config {
            field,
            value: v,
            reason: r.to_string(),
        };
        if !(spec.reduced_frequency.is_finite() && spec.reduced_frequency > 0.0) {
            return Err(bad(
                "reduced_frequency",
                spec.reduced_frequency.to_string(),
                "must be positive",
            ));
        }
        if !spec.amplitude.is_finite() {
            return Err(bad(
                "amplitude",
                spec.amplitude.to_string(),
                "must be finite",
            ));
        }
        if spec.cycles == 0 || spec.fourier_cycles == 0 || spec.fourier_cycles > spec.cycles {
            return Err(bad(
                "fourier_cycles",
                format!("{}/{}", spec.fourier_cycles, spec.cycles),
                "need 1 <= fourier_cycles <= cycles",
            ));
        }
        let n = self.points.len();
        if let ForcedMotion::Mode { deflection, slope } = &spec.motion {
            if deflection.len() != n || slope.len() != n {
                return Err(TsdError::Input {
                    field: "motion.deflection/slope",
                    reason: format!("need {n} values each"),
                });
            }
        }
        let dt = self.cfg.dt;
        let omega0 = 2.0 * spec.reduced_frequency;
        let spc = (2.0 * std::f64::consts::PI / (omega0 * dt))
            .round()
            .max(8.0) as usize;
        let omega = 2.0 * std::f64::consts::PI / (spc as f64 * dt);
        let total = spc * spec.cycles;
        let first = total - spc * spec.fourier_cycles;
        let mut motion = SurfaceMotion::zeros(n);
        let axis: Vec<f64> = match &spec.motion {
            ForcedMotion::Pitch { axis_xc } => self
                .points
                .iter()
                .map(|p| p.x - p.chord * (p.xi - axis_xc))
                .collect(),
            _ => Vec::new(),
        };
        let mut hist = Vec::with_capacity(total);
        let mut hist_m = Vec::with_capacity(total);
        let mut hist_q = Vec::with_capacity(total);
        let (mut sr, mut si, mut mr, mut mi, mut mean) = (0.0, 0.0, 0.0, 0.0, 0.0);
        for s in 1..=total {
            let t = s as f64 * dt;
            let (q, qd) = (
                spec.amplitude * (omega * t).sin(),
                spec.amplitude * omega * (omega * t).cos(),
            );
            for p in 0..n {
                let (sl, vel) = match &spec.motion {
                    ForcedMotion::Pitch { .. } => (-q, -qd * (self.points[p].x - axis[p])),
                    ForcedMotion::Plunge => (0.0, qd),
                    ForcedMotion::Mode { deflection, slope } => (q * slope[p], qd * deflection[p]),
                };
                motion.slope_upper[p] = sl;
                motion.slope_lower[p] = sl;
                motion.velocity_upper[p] = vel;
                motion.velocity_lower[p] = vel;
            }
            self.set_surface(&motion)?;
            self.step()?;
            let (cl, cm) = self.lift_moment();
            hist.push(cl);
            hist_m.push(cm);
            hist_q.push(q);
            if s > first {
                let (c, sn) = ((omega * t).cos(), (omega * t).sin());
                sr += cl * c;
                si -= cl * sn;
                mr += cm * c;
                mi -= cm * sn;
                mean += cl;
            }
        }
        let m = (total - first) as f64;
        let to_h = |re: f64, im: f64| {
            // s_hat = (2/m)(re + i im); H = i s_hat / A.
            let (a, b) = (2.0 * re / m, 2.0 * im / m);
            Harmonic {
                re: -b / spec.amplitude,
                im: a / spec.amplitude,
            }
        };
        Ok(ForcedResult {
            k_used: omega / 2.0,
            steps_per_cycle: spc,
            cl: to_h(sr, si),
            cm: to_h(mr, mi),
            cl_mean: mean / m,
            cl_history: hist,
            cm_history: hist_m,
            motion_history: hist_q,
            dt,
        })
    }
}
