//! The thesis' sensor filters (the LKFs, the gyro low-pass), the network
//! detector, the attitude and the strapdown settings.

use super::*;
use serde::{Deserialize, Serialize};

/// Scalar linear Kalman filter constants (A = H = 1).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct KalmanConstants {
    /// Initial estimate covariance P₀.
    pub p0: f64,
    /// Process noise covariance Q.
    pub q: f64,
    /// Observation noise covariance R.
    pub r: f64,
}

/// Network detector settings (6.4.1, 7.2.3).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AnnConfig {
    /// Model file (`.npz`), required by the `ann` and `ann-sillystatus` modes.
    pub model: Option<String>,
    /// "NN status boundary": filtered output below it means still (thesis: −0.99).
    pub boundary: f64,
    /// "KF for NN" constants (thesis experiments: P = 1, Q = 0.5, R = 2).
    pub kf: KalmanConstants,
}

impl Default for AnnConfig {
    fn default() -> Self {
        AnnConfig { model: None, boundary: -0.99, kf: KalmanConstants { p0: 1.0, q: 0.5, r: 2.0 } }
    }
}

/// Optional vector LKF (per axis, A = H = 1).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VectorKfConfig {
    /// Whether the filter runs.
    pub enabled: bool,
    /// Constants shared by the three axes: fixed at the thesis' P = 1,
    /// Q = 0.5, R = 2 (7.2.2).
    #[serde(skip, default = "thesis_kf")]
    pub kf: KalmanConstants,
}

/// The thesis' scalar Kalman constants (P = 1, Q = 0.5, R = 2; 7.2.2).
fn thesis_kf() -> KalmanConstants {
    KalmanConstants { p0: 1.0, q: 0.5, r: 2.0 }
}

/// Gyro low-pass with state-dependent alpha (6.4.5, formula 6.4.10).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GyroLowPassConfig {
    /// α while still ("almost one").
    pub alpha_still: f64,
    /// α while moving ("smaller alpha", little delay); 0 passes the sample through.
    #[serde(skip)]
    pub alpha_moving: f64,
}

/// Sensor-data filters of 6.4.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FilterConfig {
    /// Gyro low-pass.
    pub gyro_lowpass: GyroLowPassConfig,
    /// LKF on the ENU linear acceleration (6.4.2). Off by default: on foot-mounted
    /// data its lag smears each stride (measured, see docs/configuration.md).
    pub acc_kf: VectorKfConfig,
    /// LKF on the calibrated magnetometer (7.2.2), smoothing the heading.
    pub mag_kf: VectorKfConfig,
}

impl Default for FilterConfig {
    fn default() -> Self {
        FilterConfig {
            gyro_lowpass: GyroLowPassConfig { alpha_still: 0.9, alpha_moving: 0.0 },
            acc_kf: VectorKfConfig { enabled: false, kf: KalmanConstants { p0: 1.0, q: 0.5, r: 2.0 } },
            mag_kf: VectorKfConfig { enabled: true, kf: KalmanConstants { p0: 1.0, q: 0.5, r: 2.0 } },
        }
    }
}

/// When the magnetometer may set the heading.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum MagHeading {
    /// Only while still (the attitude is re-derived from the accelerometer then).
    #[default]
    Still,
    /// Also while moving, replacing the gyro heading (6.2, last paragraph).
    Always,
    /// Never: heading from the gyroscope only.
    Never,
}

/// Attitude settings (6.1, 6.2).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AttitudeConfig {
    /// Heading is left to the gyroscope when the body x axis is within this angle
    /// of vertical (6.3: heading undefined with x up or down), degrees.
    #[serde(skip)]
    pub singular_limit_deg: f64,
    /// When the magnetometer heading is used.
    pub mag_heading: MagHeading,
}

impl Default for AttitudeConfig {
    fn default() -> Self {
        AttitudeConfig { singular_limit_deg: 10.0, mag_heading: MagHeading::Still }
    }
}

/// Strapdown integration (7.1) and timing.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct StrapdownConfig {
    /// Gravity magnitude subtracted in the navigation frame, m/s².
    pub gravity_mps2: f64,
    /// A time step longer than this many nominal periods is a gap: it is counted
    /// and integrated as one nominal period.
    #[serde(skip)]
    pub gap_periods: f64,
    /// A gap longer than this, seconds, starts a fresh start-up calibration.
    #[serde(skip)]
    pub recalibrate_after_gap_s: f64,
    /// Speed bound of the foot mount, m/s: a foot in swing does not move
    /// faster; the filter's velocity is limited to it and every sample where
    /// the bound acts is counted. (The hand's bound is `pdr.max_speed_mps`.)
    #[serde(skip)]
    pub max_speed_foot_mps: f64,
}

impl Default for StrapdownConfig {
    fn default() -> Self {
        StrapdownConfig {
            gravity_mps2: crate::STANDARD_GRAVITY,
            gap_periods: 5.0,
            recalibrate_after_gap_s: 1.0,
            max_speed_foot_mps: 10.0,
        }
    }
}

impl KalmanConstants {
    /// Range checks ([`Section`]).
    pub fn validate(&self, s: &Section) -> Result<(), ConfigError> {
        s.non_negative(self.p0, "p0")?;
        s.positive(self.q, "q")?;
        s.positive(self.r, "r")
    }
}

impl AnnConfig {
    /// Range checks ([`Section`]).
    pub fn validate(&self, s: &Section) -> Result<(), ConfigError> {
        s.check(self.boundary.is_finite(), "boundary", "must be finite")?;
        self.kf.validate(&s.sub("kf"))
    }
}

impl FilterConfig {
    /// Range checks ([`Section`]).
    pub fn validate(&self, s: &Section) -> Result<(), ConfigError> {
        let a = &self.gyro_lowpass;
        let g = s.sub("gyro_lowpass");
        g.check((0.0..1.0).contains(&a.alpha_still), "alpha_still", "must be in [0, 1)")?;
        g.check((0.0..1.0).contains(&a.alpha_moving), "alpha_moving", "must be in [0, 1)")?;
        self.acc_kf.kf.validate(&s.sub("acc_kf.kf"))?;
        self.mag_kf.kf.validate(&s.sub("mag_kf.kf"))
    }
}

impl AttitudeConfig {
    /// Range checks ([`Section`]).
    pub fn validate(&self, s: &Section) -> Result<(), ConfigError> {
        s.check(
            self.singular_limit_deg.is_finite() && (0.0..90.0).contains(&self.singular_limit_deg),
            "singular_limit_deg",
            "must be in [0, 90)",
        )
    }
}

impl StrapdownConfig {
    /// Range checks ([`Section`]).
    pub fn validate(&self, s: &Section) -> Result<(), ConfigError> {
        s.positive_up_to(self.gravity_mps2, 100.0, "gravity_mps2")?;
        s.check(
            self.gap_periods.is_finite() && self.gap_periods > 1.0 && self.gap_periods <= 1e6,
            "gap_periods",
            "must exceed 1 (and be at most 1e6)",
        )?;
        s.positive(self.recalibrate_after_gap_s, "recalibrate_after_gap_s")?;
        s.positive_up_to(self.max_speed_foot_mps, 1000.0, "max_speed_foot_mps")
    }
}
