//! The range checks of one configuration section.

use super::*;

/// The range checks of one configuration section: every error names the
/// dotted key (`section.field`). Each section's struct has a `validate` that
/// takes its [`Section`], beside its definition.
#[derive(Debug, Clone)]
pub struct Section {
    name: String,
}

impl Section {
    /// The section at dotted path `name` (`""` for the root).
    pub fn new(name: &str) -> Section {
        Section { name: name.to_string() }
    }

    /// A subsection.
    pub fn sub(&self, name: &str) -> Section {
        Section { name: self.key(name) }
    }

    fn key(&self, field: &str) -> String {
        if self.name.is_empty() { field.to_string() } else { format!("{}.{field}", self.name) }
    }

    /// An error for `field` unless `ok`.
    pub fn check(&self, ok: bool, field: &str, reason: &str) -> Result<(), ConfigError> {
        if ok {
            Ok(())
        } else {
            Err(ConfigError::Invalid { field: self.key(field), reason: reason.to_string() })
        }
    }

    /// Finite and > 0.
    pub fn positive(&self, v: f64, field: &str) -> Result<(), ConfigError> {
        self.check(v.is_finite() && v > 0.0, field, &format!("must be a finite number > 0, got {v}"))
    }

    /// Finite and ≥ 0 (0 is usually "off").
    pub fn non_negative(&self, v: f64, field: &str) -> Result<(), ConfigError> {
        self.check(v.is_finite() && v >= 0.0, field, &format!("must be a finite number >= 0, got {v}"))
    }

    /// Finite and in `[lo, hi]`.
    pub fn within(&self, v: f64, lo: f64, hi: f64, field: &str) -> Result<(), ConfigError> {
        self.check(
            v.is_finite() && (lo..=hi).contains(&v),
            field,
            &format!("must be in [{lo}, {hi}], got {v}"),
        )
    }

    /// Finite and in `(0, hi]`.
    pub fn positive_up_to(&self, v: f64, hi: f64, field: &str) -> Result<(), ConfigError> {
        self.check(v.is_finite() && v > 0.0 && v <= hi, field, &format!("must be in (0, {hi}], got {v}"))
    }

    /// A count in `[lo, hi]`.
    pub fn count(&self, v: u32, lo: u32, hi: u32, field: &str) -> Result<(), ConfigError> {
        self.check((lo..=hi).contains(&v), field, &format!("must be in [{lo}, {hi}], got {v}"))
    }

    /// Every component finite and within ±`max`.
    pub fn vector(&self, v: &[f64; 3], max: f64, field: &str) -> Result<(), ConfigError> {
        self.check(
            v.iter().all(|x| x.is_finite() && x.abs() <= max),
            field,
            &format!("every component must be finite and within ±{max}, got {v:?}"),
        )
    }
}

/// Longest window of a window detector, samples (25 s at 400 Hz): its buffer
/// is allocated at start.
pub const MAX_WINDOW_SAMPLES: u32 = 10_000;

/// Largest entry of a calibration matrix: a correction scales a sensor by
/// about 1 (the magnetometer's soft iron by a few).
pub const MAX_CALIBRATION_GAIN: f64 = 100.0;
