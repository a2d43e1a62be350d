//! Structured errors of the crate. Mapped to Python exceptions once, in `py.rs`.

use thiserror::Error;

/// An input that is out of its allowed range. Raised before any work starts.
#[derive(Debug, Clone, PartialEq, Error)]
#[error("{name} = {value} is not allowed: {allowed}")]
pub struct InvalidParameter {
    /// The parameter's name as the API spells it (e.g. `mass`, `t_eval`).
    pub name: String,
    /// The offending value, formatted for a person.
    pub value: String,
    /// What is allowed, e.g. `a finite number > 0 [kg]`.
    pub allowed: String,
}

impl InvalidParameter {
    pub fn new(name: impl Into<String>, value: impl ToString, allowed: impl Into<String>) -> Self {
        Self {
            name: name.into(),
            value: value.to_string(),
            allowed: allowed.into(),
        }
    }
}

/// Checks that `value` is finite and strictly positive.
pub fn require_positive(name: &str, value: f64, unit: &str) -> Result<(), InvalidParameter> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(InvalidParameter::new(
            name,
            value,
            format!("a finite number > 0 [{unit}]"),
        ))
    }
}

/// Checks that `value` is finite and not negative.
pub fn require_non_negative(name: &str, value: f64, unit: &str) -> Result<(), InvalidParameter> {
    if value.is_finite() && value >= 0.0 {
        Ok(())
    } else {
        Err(InvalidParameter::new(
            name,
            value,
            format!("a finite number >= 0 [{unit}]"),
        ))
    }
}

/// Checks that `value` is finite.
pub fn require_finite(name: &str, value: f64, unit: &str) -> Result<(), InvalidParameter> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(InvalidParameter::new(
            name,
            value,
            format!("a finite number [{unit}]"),
        ))
    }
}
