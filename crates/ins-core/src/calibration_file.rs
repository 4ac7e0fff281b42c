//! The calibration file `calibration.toml` (docs/calibration.md): what
//! `ins-cli calibrate` writes and the engine loads. Text in, text out; opening
//! files is the caller's business.

use crate::calibration::Affine;
use crate::calibration_fit::{Estimate, Fit};
use crate::config::Config;
use crate::units::AxisMap;
use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

/// Error reading or applying a calibration file.
#[derive(Debug, thiserror::Error)]
pub enum CalibrationFileError {
    /// Not TOML or not this layout.
    #[error("calibration file: {0}")]
    Toml(#[from] toml::de::Error),
    /// A newer layout than this build understands.
    #[error("calibration file version {0} is not supported (this build reads version 1)")]
    Version(u32),
    /// The file was made for another body alignment than the configuration's.
    #[error(
        "calibration file was estimated with alignment {file}, the configuration uses {config}; \
         calibrate again with --align {config}"
    )]
    Alignment {
        /// In the file.
        file: AxisMap,
        /// In the configuration.
        config: AxisMap,
    },
    /// The resulting configuration does not validate.
    #[error(transparent)]
    Config(#[from] crate::config::ConfigError),
    /// A value of the file is out of its range (named by its key in the
    /// file, e.g. `accelerometer.offset`).
    #[error("calibration file field `{field}`: {reason}")]
    Invalid {
        /// Dotted key in the file.
        field: String,
        /// What is wrong with it.
        reason: String,
    },
}

/// A full correction `matrix · (raw − offset)` and how it was found.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensorCalibration {
    /// `sphere`, `ellipsoid` or `minmax`.
    pub method: String,
    /// Offset subtracted first (g or µT).
    pub offset: [f64; 3],
    /// Correction matrix, rows.
    pub matrix: [[f64; 3]; 3],
    /// RMS of |corrected| − target over the fitted points (g or µT).
    #[serde(default)]
    pub residual_rms: Option<f64>,
    /// Share of the 26 direction bins visited.
    #[serde(default)]
    pub coverage: Option<f64>,
    /// Points (still poses or samples) fitted.
    #[serde(default)]
    pub points: Option<usize>,
}

impl SensorCalibration {
    /// A section from a fit, `method` naming how it was found.
    pub fn from_fit(method: &str, fit: &Fit, coverage: f64) -> SensorCalibration {
        let m = &fit.correction.matrix;
        SensorCalibration {
            method: method.into(),
            offset: fit.correction.offset.into(),
            matrix: [
                [m[(0, 0)], m[(0, 1)], m[(0, 2)]],
                [m[(1, 0)], m[(1, 1)], m[(1, 2)]],
                [m[(2, 0)], m[(2, 1)], m[(2, 2)]],
            ],
            residual_rms: Some(fit.residual_rms),
            coverage: Some(coverage),
            points: Some(fit.points),
        }
    }

    /// The correction `matrix · (raw − offset)`.
    pub fn affine(&self) -> Affine {
        let r = &self.matrix;
        Affine {
            offset: Vector3::from(self.offset),
            matrix: Matrix3::new(
                r[0][0], r[0][1], r[0][2], r[1][0], r[1][1], r[1][2], r[2][0], r[2][1], r[2][2],
            ),
        }
    }
}

/// Which estimate of each sensor goes into a file (default: the fits).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Methods {
    /// The accelerometer's min/max (the thesis) instead of the sphere fit.
    pub acc_minmax: bool,
    /// The magnetometer's min/max instead of the ellipsoid fit.
    pub mag_minmax: bool,
}

/// Magnetometer section: the correction and the field it scales to.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MagnetometerCalibration {
    /// The correction.
    #[serde(flatten)]
    pub correction: SensorCalibration,
    /// Field strength the output is scaled to, µT.
    pub field_ut: f64,
    /// Standard deviation of |B| over the recording before calibration, µT.
    #[serde(default)]
    pub field_std_before_ut: Option<f64>,
    /// The same after the correction, µT.
    #[serde(default)]
    pub field_std_after_ut: Option<f64>,
}

/// Gyroscope bias measured while still (informative: the engine re-estimates
/// it at start-up and when still).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GyroscopeCalibration {
    /// Mean rate while still, deg/s.
    pub bias_dps: [f64; 3],
    /// Its per-axis standard deviation, deg/s.
    pub std_dps: [f64; 3],
}

/// Where and when: the local field from the World Magnetic Model.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SiteCalibration {
    /// Geodetic latitude, degrees north.
    pub latitude_deg: f64,
    /// Longitude, degrees east.
    pub longitude_deg: f64,
    /// Height above the WGS-84 ellipsoid, m.
    #[serde(default)]
    pub height_m: f64,
    /// Date, `YYYY-MM-DD`.
    pub date: String,
    /// Model used (e.g. `WMM-2025`).
    pub model: String,
    /// Declination, degrees, east positive.
    pub declination_deg: f64,
    /// Inclination, degrees, down positive.
    pub inclination_deg: f64,
    /// Total field, µT.
    pub field_ut: f64,
}

/// `calibration.toml`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CalibrationFile {
    /// Layout version (1).
    pub version: u32,
    /// Body alignment applied before the estimate; the parameters are in that frame.
    #[serde(default)]
    pub alignment: AxisMap,
    /// The recording it was estimated from.
    #[serde(default)]
    pub source: Option<String>,
    /// Accelerometer, g.
    #[serde(default)]
    pub accelerometer: Option<SensorCalibration>,
    /// Magnetometer, µT.
    #[serde(default)]
    pub magnetometer: Option<MagnetometerCalibration>,
    /// Gyroscope.
    #[serde(default)]
    pub gyroscope: Option<GyroscopeCalibration>,
    /// Site and World Magnetic Model field.
    #[serde(default)]
    pub site: Option<SiteCalibration>,
}

impl CalibrationFile {
    /// Parse the text of a calibration file.
    pub fn from_toml(text: &str) -> Result<Self, CalibrationFileError> {
        let f: CalibrationFile = toml::from_str(text)?;
        if f.version != 1 {
            return Err(CalibrationFileError::Version(f.version));
        }
        f.validate().map_err(|e| match e {
            crate::config::ConfigError::Invalid { field, reason } => {
                CalibrationFileError::Invalid { field, reason }
            }
            other => CalibrationFileError::Config(other),
        })?;
        Ok(f)
    }

    /// Range checks: offsets within the sensor's physical range
    /// ([`crate::units::MAX_ACC_G`], [`crate::units::MAX_MAG_UT`]), matrix
    /// entries within ±[`crate::config::MAX_CALIBRATION_GAIN`], the field
    /// positive; every value finite.
    pub fn validate(&self) -> Result<(), crate::config::ConfigError> {
        use crate::config::{MAX_CALIBRATION_GAIN, Section};
        use crate::units::{MAX_ACC_G, MAX_MAG_UT};
        let sensor =
            |c: &SensorCalibration, s: &Section, range: f64| -> Result<(), crate::config::ConfigError> {
                s.vector(&c.offset, range, "offset")?;
                for row in &c.matrix {
                    s.vector(row, MAX_CALIBRATION_GAIN, "matrix")?;
                }
                Ok(())
            };
        if let Some(a) = &self.accelerometer {
            sensor(a, &Section::new("accelerometer"), MAX_ACC_G)?;
        }
        if let Some(m) = &self.magnetometer {
            let s = Section::new("magnetometer");
            sensor(&m.correction, &s, MAX_MAG_UT)?;
            s.positive_up_to(m.field_ut, MAX_MAG_UT, "field_ut")?;
        }
        if let Some(site) = &self.site {
            let s = Section::new("site");
            s.within(site.declination_deg, -180.0, 180.0, "declination_deg")?;
        }
        Ok(())
    }

    /// The file as TOML text.
    pub fn to_toml(&self) -> String {
        let body = toml::to_string(self).unwrap_or_default();
        format!("# ins calibration (docs/calibration.md): corrected = matrix · (raw − offset)\n{body}")
    }

    /// The file for what an [`Estimate`] found (sensors it refused are left
    /// out; the site is the caller's). `field_ut` is the field the
    /// magnetometer was scaled to.
    pub fn from_estimate(
        est: &Estimate,
        field_ut: f64,
        alignment: AxisMap,
        source: Option<String>,
        methods: Methods,
    ) -> CalibrationFile {
        let accelerometer = est.acc.as_ref().ok().map(|a| match (&a.sphere, methods.acc_minmax) {
            (Some(s), false) => SensorCalibration::from_fit("sphere", s, a.coverage),
            _ => SensorCalibration::from_fit("minmax", &a.minmax_fit, a.coverage),
        });
        let magnetometer = match &est.mag {
            Some(Ok(m)) => {
                let (fit, stats, method) = if methods.mag_minmax {
                    (&m.minmax_fit, &m.minmax_field, "minmax")
                } else {
                    (&m.ellipsoid, &m.ellipsoid_field, "ellipsoid")
                };
                Some(MagnetometerCalibration {
                    correction: SensorCalibration::from_fit(method, fit, m.coverage),
                    field_ut,
                    field_std_before_ut: Some(m.raw_field[1]),
                    field_std_after_ut: Some(stats[1]),
                })
            }
            _ => None,
        };
        let gyroscope =
            est.gyro.map(|g| GyroscopeCalibration { bias_dps: g.bias_dps.into(), std_dps: g.std_dps.into() });
        CalibrationFile { version: 1, alignment, source, accelerometer, magnetometer, gyroscope, site: None }
    }

    /// Neither the accelerometer nor the magnetometer was calibrated.
    pub fn is_empty(&self) -> bool {
        self.accelerometer.is_none() && self.magnetometer.is_none()
    }

    /// Load the file into a configuration: the accelerometer and magnetometer
    /// corrections replace any min/max; the magnetometer's field becomes
    /// `local_field_ut`, and the site's declination `declination_deg`. The
    /// configuration is validated afterwards.
    pub fn apply_to(&self, cfg: &mut Config) -> Result<(), CalibrationFileError> {
        if self.alignment != cfg.alignment.body {
            return Err(CalibrationFileError::Alignment { file: self.alignment, config: cfg.alignment.body });
        }
        let c = &mut cfg.calibration;
        if let Some(a) = &self.accelerometer {
            c.acc_offset = Some(a.offset);
            c.acc_matrix = Some(a.matrix);
            c.acc_min = None;
            c.acc_max = None;
        }
        if let Some(m) = &self.magnetometer {
            c.mag_offset = Some(m.correction.offset);
            c.mag_matrix = Some(m.correction.matrix);
            c.mag_min = None;
            c.mag_max = None;
            c.local_field_ut = m.field_ut;
        }
        if let Some(s) = &self.site {
            c.declination_deg = s.declination_deg;
        }
        cfg.validate()?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> CalibrationFile {
        CalibrationFile {
            version: 1,
            alignment: AxisMap::default(),
            source: Some("rec.csv".into()),
            accelerometer: Some(SensorCalibration {
                method: "sphere".into(),
                offset: [0.01, -0.02, 0.03],
                matrix: [[1.0, 0.01, 0.0], [0.01, 0.99, 0.0], [0.0, 0.0, 1.02]],
                residual_rms: Some(0.001),
                coverage: Some(0.3),
                points: Some(14),
            }),
            magnetometer: Some(MagnetometerCalibration {
                correction: SensorCalibration {
                    method: "ellipsoid".into(),
                    offset: [10.0, -5.0, 20.0],
                    matrix: [[1.1, 0.0, 0.0], [0.0, 0.9, 0.0], [0.0, 0.0, 1.0]],
                    residual_rms: Some(0.4),
                    coverage: Some(0.9),
                    points: Some(1000),
                },
                field_ut: 48.9,
                field_std_before_ut: Some(3.0),
                field_std_after_ut: Some(0.4),
            }),
            gyroscope: Some(GyroscopeCalibration { bias_dps: [0.1, 0.2, 0.3], std_dps: [0.05; 3] }),
            site: Some(SiteCalibration {
                latitude_deg: 49.2,
                longitude_deg: 16.5,
                height_m: 360.0,
                date: "2015-04-16".into(),
                model: "WMM-2015".into(),
                declination_deg: 4.02,
                inclination_deg: 65.41,
                field_ut: 48.88,
            }),
        }
    }

    #[test]
    fn round_trips_and_loads_into_the_config() {
        let f = sample();
        let text = f.to_toml();
        let back = CalibrationFile::from_toml(&text).unwrap();
        assert_eq!(back, f);
        let mut cfg = Config::default();
        cfg.calibration.mag_min = Some([-1.0; 3]);
        cfg.calibration.mag_max = Some([1.0; 3]);
        back.apply_to(&mut cfg).unwrap();
        assert_eq!(cfg.calibration.mag_offset, Some([10.0, -5.0, 20.0]));
        assert_eq!(cfg.calibration.mag_min, None);
        assert_eq!(cfg.calibration.local_field_ut, 48.9);
        assert_eq!(cfg.calibration.declination_deg, 4.02);
        assert!(crate::Engine::new(cfg).is_ok());
    }

    #[test]
    fn refuses_other_versions_alignments_and_bad_matrices() {
        let mut f = sample();
        f.version = 2;
        assert!(matches!(CalibrationFile::from_toml(&f.to_toml()), Err(CalibrationFileError::Version(2))));
        let f = sample();
        let mut cfg = Config::default();
        cfg.alignment.body = "PXNYNZ".parse().unwrap();
        let err = f.apply_to(&mut cfg).unwrap_err().to_string();
        assert!(err.contains("--align PXNYNZ"), "{err}");
        let mut f = sample();
        if let Some(a) = f.accelerometer.as_mut() {
            a.matrix = [[0.0; 3]; 3];
        }
        assert!(matches!(f.apply_to(&mut Config::default()), Err(CalibrationFileError::Config(_))));
        assert!(CalibrationFile::from_toml("version = 1\nbogus = 3\n").is_err());
    }

    #[test]
    fn absurd_values_are_refused_naming_the_field() {
        let mut f = sample();
        if let Some(a) = f.accelerometer.as_mut() {
            a.offset[1] = 1e308;
        }
        let err = CalibrationFile::from_toml(&f.to_toml()).unwrap_err().to_string();
        assert!(err.contains("`accelerometer.offset`"), "{err}");
        let mut f = sample();
        if let Some(m) = f.magnetometer.as_mut() {
            m.correction.offset[0] = -1e308;
        }
        let err = CalibrationFile::from_toml(&f.to_toml()).unwrap_err().to_string();
        assert!(err.contains("`magnetometer.offset`"), "{err}");
        let mut f = sample();
        if let Some(a) = f.accelerometer.as_mut() {
            a.matrix[1][1] = 1e308;
        }
        let err = CalibrationFile::from_toml(&f.to_toml()).unwrap_err().to_string();
        assert!(err.contains("`accelerometer.matrix`"), "{err}");
        let mut f = sample();
        if let Some(m) = f.magnetometer.as_mut() {
            m.field_ut = 1e308;
        }
        let err = CalibrationFile::from_toml(&f.to_toml()).unwrap_err().to_string();
        assert!(err.contains("`magnetometer.field_ut`"), "{err}");
    }
}
