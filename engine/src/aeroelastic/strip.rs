//! The coupled strip-theory run: the linear aeroelastic system of the modes and the
//! Wagner (R.T. Jones two-lag) strip aerodynamics, advanced by its exact discrete
//! transition matrix exp(A dt), so the record carries no integrator error.

use super::{Emitter, RunEnd, RunError, Sink};
use crate::aero::strip::timedomain::StripTimeModel;
use crate::aero::strip::{StripOptions, TheodorsenModel};
use crate::structure::ModalModel;
use flutter_proto::{Case, RunSpec};
use std::ops::ControlFlow;

/// Strip options of the time-domain runs: Jones' approximation, whose frequency
/// response the p-k reference of a sweep uses too.
pub fn time_domain_options() -> StripOptions {
    StripOptions {
        theodorsen: TheodorsenModel::Jones,
        ..StripOptions::default()
    }
}

pub(crate) fn run(
    case: &Case,
    model: &ModalModel,
    spec: &RunSpec,
    sink: &mut dyn Sink,
) -> Result<RunEnd, RunError> {
    let aero = |e: crate::aero::strip::StripError| RunError::Aero(e.to_string());
    let sys = StripTimeModel::new(
        model,
        &case.planform,
        spec.mach,
        spec.velocity_m_s,
        spec.density_kg_m3(),
        &time_domain_options(),
    )
    .map_err(aero)?;
    let stepper = sys.discretize(spec.dt_s).map_err(aero)?;
    let mut x = sys
        .initial_state(&spec.initial_q, &spec.initial_qdot)
        .map_err(aero)?;
    let mut next = vec![0.0; x.len()];
    let mut force = vec![0.0; model.mode_count()];
    let mut emit = Emitter::new(sink, spec);
    let (l, m) = stepper.outputs(&x, &mut force).map_err(aero)?;
    if emit.emit(0, stepper.q(&x), stepper.qdot(&x), &force, l, m)? == ControlFlow::Break(()) {
        return Ok(RunEnd::Cancelled { step: 0 });
    }
    for n in 1..=spec.steps {
        stepper.step(&x, &mut next).map_err(aero)?;
        std::mem::swap(&mut x, &mut next);
        let (l, m) = stepper.outputs(&x, &mut force).map_err(aero)?;
        if emit.emit(n, stepper.q(&x), stepper.qdot(&x), &force, l, m)? == ControlFlow::Break(()) {
            return Ok(emit.ended(n));
        }
    }
    Ok(RunEnd::Completed { steps: spec.steps })
}
