//! The field checks shared by [`crate::case::Case::check`] and the bus messages'
//! `validate()`: each refuses one value, naming the field (a dotted path) and the value.

use std::fmt::Display;

/// A refused value of a case or a message: which field, which value, why.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("field `{field}` = {value}: {reason}")]
pub struct ValidationError {
    /// Dotted path of the field, e.g. `job.spec.steps`.
    pub field: String,
    /// The offending value, as text (truncated if long).
    pub value: String,
    pub reason: String,
}

impl ValidationError {
    /// The same error with `prefix.` before the field's path.
    pub fn within(mut self, prefix: &str) -> ValidationError {
        self.field = format!("{prefix}.{}", self.field);
        self
    }
}

pub(crate) type VResult = Result<(), ValidationError>;

pub(crate) fn bad(
    field: impl Into<String>,
    value: impl Display,
    reason: impl Into<String>,
) -> ValidationError {
    let mut value = value.to_string();
    if value.len() > 200 {
        let mut cut = 200;
        while !value.is_char_boundary(cut) {
            cut -= 1;
        }
        value.truncate(cut);
        value.push('…');
    }
    ValidationError {
        field: field.into(),
        value,
        reason: reason.into(),
    }
}

pub(crate) fn finite(field: &str, x: f64) -> VResult {
    if x.is_finite() {
        Ok(())
    } else {
        Err(bad(field, x, "must be a finite number"))
    }
}

/// ` (what)`, or nothing for an empty `what`.
fn said(what: &str) -> String {
    if what.is_empty() {
        String::new()
    } else {
        format!(" ({what})")
    }
}

/// A finite number above 0; `what` says what it is.
pub(crate) fn positive(field: &str, x: f64, what: &str) -> VResult {
    finite(field, x)?;
    if x > 0.0 {
        Ok(())
    } else {
        Err(bad(field, x, format!("must be positive{}", said(what))))
    }
}

/// A finite number in [lo, hi]; `what` says what it is.
pub(crate) fn range(field: &str, x: f64, lo: f64, hi: f64, what: &str) -> VResult {
    finite(field, x)?;
    if x >= lo && x <= hi {
        Ok(())
    } else {
        Err(bad(
            field,
            x,
            format!("must lie in [{lo}, {hi}]{}", said(what)),
        ))
    }
}

/// A whole number in lo..=hi.
pub(crate) fn count(field: &str, n: usize, lo: usize, hi: usize) -> VResult {
    if n < lo || n > hi {
        Err(bad(
            field,
            n,
            format!("must be a whole number from {lo} to {hi}"),
        ))
    } else {
        Ok(())
    }
}

/// Free text of at most [`crate::limits::MAX_TEXT`] bytes.
pub(crate) fn text(field: &str, s: &str) -> VResult {
    let max = crate::limits::MAX_TEXT;
    if s.len() > max {
        Err(bad(
            field,
            format!("{} bytes", s.len()),
            format!("longer than {max} bytes"),
        ))
    } else {
        Ok(())
    }
}

/// A list of at most `max` entries.
pub(crate) fn list<T>(field: &str, v: &[T], max: usize) -> VResult {
    if v.len() > max {
        Err(bad(
            field,
            format!("{} entries", v.len()),
            format!("more than {max}"),
        ))
    } else {
        Ok(())
    }
}
