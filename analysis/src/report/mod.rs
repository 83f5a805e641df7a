//! Report output for aeroelasticians: plots as standalone SVG 1.1 text, NASTRAN-F06-style
//! flutter summaries and CSV tables.
//!
//! Every function here is pure: data in, `String` out. Nothing writes files; the caller
//! decides where the text goes.
//!
//! - [`svg`]: line/scatter plots ([`svg::Plot`]), multi-panel figures ([`svg::Figure`]),
//!   and the tick generator [`svg::nice_ticks`].
//! - [`field`]: colour-map plot of a scalar on a structured quadrilateral grid
//!   ([`field::FieldPlot`]), e.g. the upper-surface Cp of a swept wing.
//! - [`f06`]: the `FLUTTER  SUMMARY` block of a NASTRAN F06 file.
//! - [`csv`]: a small CSV writer with units in the header and round-trip `f64` cells.

/// Caption stating the damping sign convention, for `Plot::note` under damping plots.
pub const DAMPING_CONVENTION_NOTE: &str =
    "Damping ratio ζ > 0: decaying (stable), ζ < 0: growing. NASTRAN g = -2ζ (g > 0 unstable).";

pub mod csv;
pub mod f06;
pub mod field;
pub mod svg;
mod xml;

/// Errors raised while assembling a report. Each names the offending field and value.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ReportError {
    /// A grid figure was given more panels than it has cells.
    #[error("Figure::grid: {plots} plots do not fit in {rows} x {cols} panels")]
    GridTooSmall {
        /// Rows requested.
        rows: usize,
        /// Columns requested.
        cols: usize,
        /// Number of plots given.
        plots: usize,
    },
    /// Two arrays that must have the same shape do not.
    #[error("{what}: shape mismatch, expected {expected} but found {found}")]
    ShapeMismatch {
        /// Which array and index (e.g. "FieldPlot y row 3").
        what: String,
        /// Expected length.
        expected: usize,
        /// Length found.
        found: usize,
    },
    /// An array is too small to be used (e.g. a field grid needs 2 x 2 nodes).
    #[error("{what}: need at least {min} entries, found {found}")]
    TooSmall {
        /// Which array.
        what: String,
        /// Minimum length.
        min: usize,
        /// Length found.
        found: usize,
    },
    /// A numeric parameter is outside its valid range.
    #[error("{field} = {value} is invalid: {reason}")]
    InvalidValue {
        /// Name of the parameter.
        field: String,
        /// Its value.
        value: f64,
        /// Why it is rejected.
        reason: String,
    },
}

#[cfg(test)]
mod gallery;
#[cfg(test)]
mod tests;
