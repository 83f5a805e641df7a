//! Pure numerics of the flutter service.
//!
//! Invariant: nothing in this crate knows of Zenoh, tokio, wall-clock time or files.
//! A run is a function of its inputs and sends its output through a sink trait.
//!
//! * [`structure`]: beam finite elements, tabulated modes and their surface spline,
//!   the modal time integrators.
//! * [`aero`]: aerodynamic models (strip theory, transonic small disturbance).
//! * [`aeroelastic`]: one coupled run, output through [`aeroelastic::Sink`].
//! * [`plan`]: a case and a flight condition to a run specification.
//! * [`atmosphere`]: the ISO 2533 standard atmosphere and the matched flight point.
//! * [`special`]: Bessel and Hankel functions.

pub mod aero;
pub mod aeroelastic;
pub mod atmosphere;
pub mod plan;
pub mod special;
pub mod structure;

#[cfg(test)]
mod envelope_tests;
