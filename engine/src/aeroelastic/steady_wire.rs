//! The steady flowfield between the engine's [`SteadyFlow`] and the wire's
//! [`SteadyFlowData`] (the state bytes travel unchanged, so a flow restored from the
//! wire restarts a run exactly as the computing worker's own copy would).

use crate::aero::tsd::SteadyReport;
use crate::aeroelastic::tsd::SteadyFlow;
use flutter_proto::wire::SteadyFlowData;

/// The wire form of `flow`, the steady flow of the case with content hash
/// `case_hash` at Mach number `mach`.
pub fn to_wire(case_hash: u64, mach: f64, flow: &SteadyFlow) -> SteadyFlowData {
    SteadyFlowData {
        case_hash,
        mach,
        grid_fingerprint: flow.grid_fingerprint,
        state: flow.state.clone(),
        residuals: flow.report.residuals.clone(),
        converged: flow.report.converged,
        steps: flow.report.steps as u64,
    }
}

/// The engine form of a received flow (check it with
/// [`crate::aeroelastic::tsd::check_steady_flow`] before use).
pub fn from_wire(d: &SteadyFlowData) -> SteadyFlow {
    SteadyFlow {
        state: d.state.clone(),
        report: SteadyReport {
            residuals: d.residuals.clone(),
            converged: d.converged,
            steps: d.steps as usize,
        },
        grid_fingerprint: d.grid_fingerprint,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wire_form_round_trips_exactly() {
        let f = SteadyFlow {
            state: vec![1, 2, 3, 250],
            report: SteadyReport {
                residuals: vec![0.5, 1e-300, 3.0],
                converged: false,
                steps: 3,
            },
            grid_fingerprint: 0xdead_beef_0000_0001,
        };
        let w = to_wire(7, 0.85, &f);
        assert_eq!((w.case_hash, w.mach, w.steps), (7, 0.85, 3));
        assert_eq!(from_wire(&w), f);
    }
}
