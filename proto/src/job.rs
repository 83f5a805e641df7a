//! What one flutter-point run is asked to do, independent of how it is transported.

use serde::{Deserialize, Serialize};

/// Aerodynamic model of a run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum AeroModel {
    /// Theodorsen strip theory in the time domain (Wagner function, R.T. Jones' two-lag
    /// approximation), Prandtl-Glauert corrected.
    Strip,
    /// The 3-D unsteady transonic small-disturbance solver.
    Tsd,
}

impl AeroModel {
    /// The name used on the command line and in files.
    pub fn name(self) -> &'static str {
        match self {
            AeroModel::Strip => "strip",
            AeroModel::Tsd => "tsd",
        }
    }

    /// The Mach numbers this model is valid for.
    pub fn mach_range(self) -> crate::limits::MachRange {
        match self {
            AeroModel::Strip => crate::limits::MachRange::STRIP,
            AeroModel::Tsd => crate::limits::MachRange::TSD,
        }
    }
}

impl std::str::FromStr for AeroModel {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "strip" => Ok(AeroModel::Strip),
            "tsd" => Ok(AeroModel::Tsd),
            other => Err(format!(
                "unknown aerodynamic model {other:?}: use \"strip\" or \"tsd\""
            )),
        }
    }
}

/// One coupled time integration at one flight condition: the flutter-point job.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunSpec {
    /// Free-stream Mach number.
    pub mach: f64,
    /// Free-stream dynamic pressure, Pa.
    pub q_pa: f64,
    /// Free-stream velocity, m/s (the density follows as rho = 2 Q / V^2).
    pub velocity_m_s: f64,
    /// Aerodynamic model.
    pub aero: AeroModel,
    /// Initial generalised displacement of each mode (length = number of modes).
    pub initial_q: Vec<f64>,
    /// Initial generalised velocity of each mode, per second.
    pub initial_qdot: Vec<f64>,
    /// Number of time steps.
    pub steps: u64,
    /// Time step, s.
    pub dt_s: f64,
    /// One sample is emitted every `sample_stride` steps (step 0 always).
    pub sample_stride: u32,
    /// End the run early once its damping is known well enough (`None`: all `steps`).
    pub early_stop: Option<EarlyStop>,
}

/// When a run may end before its last step: the damping ratio of the least-damped mode
/// is identified on the record so far at fixed step counts (every `check_every_steps`
/// from `min_steps` on), and the run ends at the first check where that damping ratio's
/// uncertainty (the larger of its refit spread and its change since the previous check)
/// is at most `zeta_tolerance` (or 5 % of |zeta|, if larger) and its sign is certain
/// (|zeta| at least three times the uncertainty), or, for a run near neutral (|zeta| at
/// most `zeta_tolerance`), once the uncertainty is at most half of `zeta_tolerance`.
/// The rule is a function of the run's own samples only, so where the run happens
/// cannot change where it ends.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct EarlyStop {
    /// Steps between checks (a multiple of `sample_stride`).
    pub check_every_steps: u64,
    /// No check before this step.
    pub min_steps: u64,
    /// Largest uncertainty of the damping ratio (fraction of critical) the search can
    /// use: about its slope against Q times the Q tolerance.
    pub zeta_tolerance: f64,
}

impl RunSpec {
    /// Free-stream density, kg/m^3.
    pub fn density_kg_m3(&self) -> f64 {
        2.0 * self.q_pa / (self.velocity_m_s * self.velocity_m_s)
    }
}
