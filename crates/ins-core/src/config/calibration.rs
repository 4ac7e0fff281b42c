//! The body alignment and the calibration's settings (sections 4.4, 7.2.2).

use super::*;
use serde::{Deserialize, Serialize};

/// Body-axis alignment applied to all three sensors after unit conversion.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct AlignmentConfig {
    /// Signed axis permutation, Fusion style (`PXPYPZ` identity, `PXNYNZ` for a z-down sensor).
    pub body: AxisMap,
}

/// Where the local field strength used by the magnetometer gate comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum FieldSource {
    /// Measured as the mean field magnitude during the start-up calibration
    /// (the thesis measured its reference "as an average value from long-term measurement").
    #[default]
    Startup,
    /// [`CalibrationConfig::local_field_ut`] as configured.
    Configured,
}

/// Which start-up windows set the gyro bias (`calibration.startup_gyro_bias`).
///
/// A start-up window that motion cut short (or that timed out) ends because
/// the unit started to move, and its last part is the slow beginning of that
/// motion, not bias; and even a full window of a foot "standing" holds slow
/// sway of a few tenths of a degree per second, which a good gyroscope's bias
/// is far below (docs/navigation.md, "Start-up gyro bias"). Where the window's
/// mean is not taken, the bias starts at zero — the sensor's own calibration —
/// for the filter's bias state (zero-angular-rate updates) and the soft
/// recalibration to refine.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum StartupBias {
    /// Every window, also one cut short by motion or timed out (the thesis,
    /// and the default before 2026-12-14).
    AnyWindow,
    /// Only a window that lasted its full length (the default).
    #[default]
    FullWindow,
    /// None: the bias starts at zero.
    Zero,
}

/// Calibration (sections 4.4 and 7.2.2).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CalibrationConfig {
    /// Length of the "hard" start-up calibration while still, seconds (thesis: 2 s).
    pub startup_s: f64,
    /// Motion (angular rate above `startup_gyro_limit_dps`) before this much quiet
    /// time restarts the start-up window; after it, the window is accepted as is, s.
    pub startup_min_s: f64,
    /// The start-up window is interrupted when the angular rate exceeds this, deg/s.
    #[serde(skip)]
    pub startup_gyro_limit_dps: f64,
    /// Give up waiting for a quiet start-up window after this long, seconds, and
    /// calibrate on the last window anyway.
    #[serde(skip)]
    pub startup_timeout_s: f64,
    /// Which start-up windows set the gyro bias to their mean rate
    /// ([`StartupBias`]).
    pub startup_gyro_bias: StartupBias,
    /// Accelerometer per-axis minimum seen while turning the unit (4.4.14–15), g.
    pub acc_min: Option<[f64; 3]>,
    /// Accelerometer per-axis maximum, g.
    pub acc_max: Option<[f64; 3]>,
    /// Magnetometer per-axis minimum, µT.
    pub mag_min: Option<[f64; 3]>,
    /// Magnetometer per-axis maximum, µT.
    pub mag_max: Option<[f64; 3]>,
    /// Accelerometer offset of a full correction `matrix · (raw − offset)`, g
    /// (from a calibration file, docs/calibration.md); replaces `acc_min/acc_max`.
    pub acc_offset: Option<[f64; 3]>,
    /// Accelerometer correction matrix (rows), with `acc_offset`.
    pub acc_matrix: Option<[[f64; 3]; 3]>,
    /// Magnetometer hard-iron offset, µT, with `mag_matrix`; replaces `mag_min/mag_max`.
    pub mag_offset: Option<[f64; 3]>,
    /// Magnetometer soft-iron correction matrix (rows), scaled to the local field.
    pub mag_matrix: Option<[[f64; 3]; 3]>,
    /// Calibration file (`calibration.toml`, docs/calibration.md) that the
    /// command line loads into the fields above; `--calibration` overrides it.
    pub file: Option<String>,
    /// Local total field, µT (Tomanova, Brno, B.3: 489.151 mG).
    pub local_field_ut: f64,
    /// Where the field strength of the gate comes from.
    pub local_field_source: FieldSource,
    /// Magnetic declination, degrees, east positive (B.3: 4.21°).
    pub declination_deg: f64,
    /// Relative tolerance of the field-strength gate (6.1: ±8 %).
    pub field_gate: f64,
    /// "Soft" recalibration when still: re-estimate the gyro bias and normalise the acceleration.
    pub soft: bool,
    /// Minimum still duration before the gyro bias is re-estimated, seconds.
    #[serde(skip)]
    pub soft_min_still_s: f64,
    /// A re-estimated gyro bias farther than this from the start-up bias is
    /// rejected as motion, deg/s.
    #[serde(skip)]
    pub soft_max_bias_change_dps: f64,
}

impl Default for CalibrationConfig {
    fn default() -> Self {
        CalibrationConfig {
            // The thesis' 2 s (the `eskf` mode uses `eskf.startup_s`). A start
            // that moves within 0.1 s restarts the window; one that moves later
            // is accepted: pyshoe trials start walking after 0.27–4 s, several
            // before 0.5 s, and a restarted window froze the output while the
            // foot walked (pyshoe median ARMSE-2D 0.58 → 0.24 m, x-io loops
            // unchanged; docs/navigation.md).
            startup_s: 2.0,
            startup_min_s: 0.1,
            startup_gyro_limit_dps: 10.0,
            startup_timeout_s: 10.0,
            startup_gyro_bias: StartupBias::FullWindow,
            acc_min: None,
            acc_max: None,
            mag_min: None,
            mag_max: None,
            acc_offset: None,
            acc_matrix: None,
            mag_offset: None,
            mag_matrix: None,
            file: None,
            local_field_ut: 48.9151,
            local_field_source: FieldSource::Startup,
            declination_deg: 4.21,
            field_gate: 0.08,
            soft: true,
            soft_min_still_s: 1.0,
            soft_max_bias_change_dps: 1.0,
        }
    }
}

impl AlignmentConfig {
    /// Range checks ([`Section`]).
    pub fn validate(&self, s: &Section) -> Result<(), ConfigError> {
        s.check(
            self.body.is_rotation(),
            "body",
            "must be a rotation (a reflection makes the frame left-handed)",
        )
    }
}

impl CalibrationConfig {
    /// Range checks ([`Section`]). Offsets lie within the physical range of
    /// the sensor ([`crate::units::MAX_ACC_G`], [`crate::units::MAX_MAG_UT`]),
    /// matrix entries within ±[`MAX_CALIBRATION_GAIN`].
    pub fn validate(&self, s: &Section) -> Result<(), ConfigError> {
        use crate::units::{MAX_ACC_G, MAX_MAG_UT};
        s.within(self.startup_s, 0.0, 600.0, "startup_s")?;
        s.check(
            self.startup_min_s.is_finite()
                && self.startup_min_s >= 0.0
                && self.startup_min_s <= self.startup_s,
            "startup_min_s",
            "must be in [0, startup_s]",
        )?;
        s.positive(self.startup_gyro_limit_dps, "startup_gyro_limit_dps")?;
        s.check(
            self.startup_timeout_s.is_finite()
                && self.startup_timeout_s >= self.startup_s
                && self.startup_timeout_s <= 3600.0,
            "startup_timeout_s",
            "must be >= startup_s and at most 3600",
        )?;
        s.positive_up_to(self.local_field_ut, MAX_MAG_UT, "local_field_ut")?;
        s.check(
            self.declination_deg.is_finite() && self.declination_deg.abs() <= 180.0,
            "declination_deg",
            "must be within ±180",
        )?;
        s.check(
            self.field_gate.is_finite() && self.field_gate > 0.0 && self.field_gate < 1.0,
            "field_gate",
            "must be in (0, 1)",
        )?;
        s.within(self.soft_min_still_s, 0.0, 3600.0, "soft_min_still_s")?;
        s.positive(self.soft_max_bias_change_dps, "soft_max_bias_change_dps")?;
        let minmax = |min: Option<[f64; 3]>, max: Option<[f64; 3]>, range: f64, field: &str| match (min, max)
        {
            (None, None) => Ok(()),
            (Some(lo), Some(hi)) => {
                let (fmin, fmax) = field.split_once('/').unwrap_or((field, field));
                s.vector(&lo, range, fmin)?;
                s.vector(&hi, range, fmax)?;
                s.check(lo.iter().zip(hi.iter()).all(|(a, b)| b > a), field, "every max must exceed its min")
            }
            _ => s.check(false, field, "min and max must be given together"),
        };
        minmax(self.acc_min, self.acc_max, MAX_ACC_G, "acc_min/acc_max")?;
        minmax(self.mag_min, self.mag_max, MAX_MAG_UT, "mag_min/mag_max")?;
        let affine =
            |off: Option<[f64; 3]>, m: Option<[[f64; 3]; 3]>, mm: bool, range: f64, field: &str| match (
                off, m,
            ) {
                (None, None) => Ok(()),
                (Some(o), Some(m)) => {
                    let (foff, fmat) = field.split_once('/').unwrap_or((field, field));
                    s.vector(&o, range, foff)?;
                    for row in &m {
                        s.vector(row, MAX_CALIBRATION_GAIN, fmat)?;
                    }
                    let det = nalgebra::Matrix3::from_fn(|i, j| m[i][j]).determinant();
                    s.check(det.abs() > 1e-12, field, "must be finite with an invertible matrix")?;
                    s.check(!mm, field, "give either the offset/matrix or min/max, not both")
                }
                _ => s.check(false, field, "offset and matrix must be given together"),
            };
        affine(self.acc_offset, self.acc_matrix, self.acc_min.is_some(), MAX_ACC_G, "acc_offset/acc_matrix")?;
        affine(self.mag_offset, self.mag_matrix, self.mag_min.is_some(), MAX_MAG_UT, "mag_offset/mag_matrix")
    }
}
