//! Pure analysis of flutter runs. No bus, no runtime, no clock, no files: functions of
//! samples.
//!
//! * [`identify`]: damping and frequency from modal time histories (matrix pencil, log
//!   decrement, split-record test, mode tracking).
//! * [`modes`]: aeroelastic modes tracked across a Mach number's runs; the flutter
//!   point's mode.
//! * [`search`]: the per-Mach search in dynamic pressure for neutral stability.
//! * [`evaluate`]: a finished run's record -> what the search needs.
//! * [`report`]: SVG plots, NASTRAN-F06-style flutter summary, CSV.

pub mod evaluate;
pub mod identify;
pub mod modes;
pub mod report;
pub mod search;
