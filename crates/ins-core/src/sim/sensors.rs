//! Sensor error model of the LSM6DS0 (accelerometer, gyroscope) and the LIS3MDL
//! (magnetometer), and the physics of what they measure at the thesis' site.
//! Every number is listed with its source in `docs/simulator.md`.
//!
//! Measurement of one axis triad, in the sensor's physical unit:
//!
//! ```text
//! y = M · x + b₀ + b_GM(t) + w,   M = (I + diag(s)) · (I + N)
//! ```
//!
//! `x` the true quantity in body axes, `s` the scale-factor errors, `N` a small
//! non-orthogonality (axis misalignment; for the magnetometer also soft iron),
//! `b₀` the turn-on bias (hard iron for the magnetometer), `b_GM` a first-order
//! Gauss–Markov bias instability and `w` white noise of `density · √bandwidth`.
//! The realisation (`s`, `N`, `b₀`) is drawn once per seed.

use super::rng::Rng;
use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

/// Site of the thesis' measurements (Table 4.1): Kohoutovice, Brno.
pub const SITE_LATITUDE_DEG: f64 = 49.196_221_4;
/// Elevation of the site, m (Table 4.1: 360.0 m GPS).
pub const SITE_ELEVATION_M: f64 = 360.0;
/// WMM2015 at the site, 2015-04-16 (Table 4.1): north component, nT.
pub const FIELD_NORTH_NT: f64 = 20_288.7;
/// East component, nT.
pub const FIELD_EAST_NT: f64 = 1_455.4;
/// Down component, nT.
pub const FIELD_DOWN_NT: f64 = 44_466.1;
/// Total field, nT.
pub const FIELD_TOTAL_NT: f64 = 48_897.7;
/// Declination, degrees east.
pub const DECLINATION_DEG: f64 = 4.1030;
/// Inclination, degrees down.
pub const INCLINATION_DEG: f64 = 65.4184;
/// Earth rotation rate, rad/s (thesis 4.4.2: 7.292115090e-5 rad/s).
pub const EARTH_RATE_RAD_S: f64 = 7.292_115_09e-5;

/// The Earth's field at the site in ENU, µT.
pub fn field_enu_ut() -> Vector3<f64> {
    Vector3::new(FIELD_EAST_NT, FIELD_NORTH_NT, -FIELD_DOWN_NT) * 1e-3
}

/// The Earth's rotation in ENU at the site, rad/s.
pub fn earth_rate_enu() -> Vector3<f64> {
    let lat = SITE_LATITUDE_DEG.to_radians();
    Vector3::new(0.0, lat.cos(), lat.sin()) * EARTH_RATE_RAD_S
}

/// Normal gravity (WGS 84 Somigliana formula) with the free-air correction
/// −3.086 µm/s² per metre, m/s². At the site: ≈ 9.8088 m/s² (1.00022 g).
pub fn normal_gravity(latitude_deg: f64, height_m: f64) -> f64 {
    let s2 = latitude_deg.to_radians().sin().powi(2);
    let g0 = 9.780_325_335_9 * (1.0 + 0.001_931_852_652_41 * s2) / (1.0 - 0.006_694_379_990_13 * s2).sqrt();
    g0 - 3.086e-6 * height_m
}

/// Error levels of one sensor triad, in its physical unit (g, deg/s or µT).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensorSpec {
    /// White-noise density, unit/√Hz.
    pub noise_density: f64,
    /// Noise-equivalent bandwidth of the sensor's output, Hz.
    pub bandwidth_hz: f64,
    /// 1σ of the turn-on bias per axis (hard iron for the magnetometer), unit.
    pub bias_sigma: f64,
    /// Steady-state 1σ of the Gauss–Markov bias instability, unit.
    pub instability_sigma: f64,
    /// Correlation time of the bias instability, s.
    pub instability_tau_s: f64,
    /// 1σ of the scale-factor error per axis, relative.
    pub scale_sigma: f64,
    /// 1σ of each off-diagonal element of the non-orthogonality matrix, rad.
    pub misalignment_sigma: f64,
}

impl SensorSpec {
    /// A perfect sensor.
    pub const IDEAL: SensorSpec = SensorSpec {
        noise_density: 0.0,
        bandwidth_hz: 1.0,
        bias_sigma: 0.0,
        instability_sigma: 0.0,
        instability_tau_s: 1.0,
        scale_sigma: 0.0,
        misalignment_sigma: 0.0,
    };

    /// White-noise standard deviation of one output sample.
    pub fn white_sigma(&self) -> f64 {
        self.noise_density * self.bandwidth_hz.max(0.0).sqrt()
    }
}

/// Error levels of the whole unit.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SensorErrors {
    /// LSM6DS0 accelerometer, g.
    pub acc: SensorSpec,
    /// LSM6DS0 gyroscope, deg/s.
    pub gyr: SensorSpec,
    /// LIS3MDL magnetometer, µT.
    pub mag: SensorSpec,
    /// The gyroscope also senses the Earth's rotation (≈ 0.004 °/s, under one LSB).
    pub earth_rate: bool,
}

impl SensorErrors {
    /// No errors at all (quantisation and saturation remain).
    pub const IDEAL: SensorErrors = SensorErrors {
        acc: SensorSpec::IDEAL,
        gyr: SensorSpec::IDEAL,
        mag: SensorSpec::IDEAL,
        earth_rate: false,
    };

    /// The default: datasheet noise and instability, with the residual bias,
    /// scale and misalignment of a unit after the thesis' min/max calibration
    /// (4.4.3) — the data the thesis' Tracker worked on.
    pub fn calibrated() -> SensorErrors {
        SensorErrors {
            acc: SensorSpec {
                noise_density: 90e-6,
                bandwidth_hz: 119.0,
                bias_sigma: 1.5e-3,
                instability_sigma: 0.3e-3,
                instability_tau_s: 120.0,
                scale_sigma: 2e-3,
                misalignment_sigma: 1.7e-3,
            },
            gyr: SensorSpec {
                noise_density: 0.015,
                bandwidth_hz: 119.0,
                bias_sigma: 1.0,
                instability_sigma: 0.05,
                instability_tau_s: 60.0,
                scale_sigma: 5e-3,
                misalignment_sigma: 1.7e-3,
            },
            mag: SensorSpec {
                noise_density: 0.035,
                bandwidth_hz: 100.0,
                bias_sigma: 0.5,
                instability_sigma: 0.05,
                instability_tau_s: 300.0,
                scale_sigma: 5e-3,
                misalignment_sigma: 3e-3,
            },
            earth_rate: true,
        }
    }

    /// Datasheet-typical errors of an uncalibrated unit (LSM6DS0 zero-g offset
    /// ±40 mg, zero-rate level ±10 °/s, LIS3MDL zero-gauss offset ±1 G): what the
    /// raw board gives before any calibration. Needs `calibration.acc_min/max`
    /// and `mag_min/max` in the engine configuration to navigate.
    pub fn datasheet() -> SensorErrors {
        let c = SensorErrors::calibrated();
        SensorErrors {
            acc: SensorSpec { bias_sigma: 20e-3, scale_sigma: 1e-2, misalignment_sigma: 1e-2, ..c.acc },
            gyr: SensorSpec { bias_sigma: 5.0, scale_sigma: 1e-2, misalignment_sigma: 1e-2, ..c.gyr },
            mag: SensorSpec { bias_sigma: 50.0, scale_sigma: 3e-2, misalignment_sigma: 1e-2, ..c.mag },
            earth_rate: true,
        }
    }
}

impl Default for SensorErrors {
    fn default() -> Self {
        SensorErrors::calibrated()
    }
}

/// One drawn sensor triad: its fixed errors and the state of its bias instability.
#[derive(Debug, Clone, PartialEq)]
pub struct DrawnSensor {
    /// `M = (I + diag(s)) (I + N)`.
    pub matrix: Matrix3<f64>,
    /// Turn-on bias, unit.
    pub bias: Vector3<f64>,
    /// Current Gauss–Markov bias, unit.
    pub drift: Vector3<f64>,
    spec: SensorSpec,
}

impl DrawnSensor {
    /// Draw the fixed errors of a triad.
    pub fn draw(spec: &SensorSpec, rng: &mut Rng) -> DrawnSensor {
        let mut v = |sigma: f64| Vector3::new(rng.gauss(sigma), rng.gauss(sigma), rng.gauss(sigma));
        let scale = v(spec.scale_sigma);
        let bias = v(spec.bias_sigma);
        let upper = v(spec.misalignment_sigma);
        let lower = v(spec.misalignment_sigma);
        let n = Matrix3::new(0.0, upper.x, upper.y, lower.x, 0.0, upper.z, lower.y, lower.z, 0.0);
        let matrix = Matrix3::from_diagonal(&(Vector3::repeat(1.0) + scale)) * (Matrix3::identity() + n);
        let drift = v(spec.instability_sigma);
        DrawnSensor { matrix, bias, drift, spec: *spec }
    }

    /// Advance the bias instability by `dt` seconds (exact discretisation of
    /// the first-order Gauss–Markov process).
    pub fn advance(&mut self, dt: f64, rng: &mut Rng) {
        if dt <= 0.0 || self.spec.instability_sigma == 0.0 {
            return;
        }
        let phi = (-dt / self.spec.instability_tau_s.max(1e-9)).exp();
        let q = self.spec.instability_sigma * (1.0 - phi * phi).sqrt();
        for k in 0..3 {
            self.drift[k] = phi * self.drift[k] + rng.gauss(q);
        }
    }

    /// Measure the true quantity `x` (body axes), with fresh white noise.
    pub fn measure(&self, x: &Vector3<f64>, rng: &mut Rng) -> Vector3<f64> {
        let s = self.spec.white_sigma();
        let w = Vector3::new(rng.gauss(s), rng.gauss(s), rng.gauss(s));
        self.matrix * x + self.bias + self.drift + w
    }

    /// The deterministic part for a true input: `M x + b₀ + b_GM` (no noise).
    pub fn expected(&self, x: &Vector3<f64>) -> Vector3<f64> {
        self.matrix * x + self.bias + self.drift
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn site_field_matches_table_4_1() {
        let f = field_enu_ut();
        assert!((f.norm() * 1e3 - FIELD_TOTAL_NT).abs() < 1.0, "{}", f.norm());
        let incl = (-f.z).atan2(f.xy().norm()).to_degrees();
        assert!((incl - INCLINATION_DEG).abs() < 1e-3, "{incl}");
        let decl = f.x.atan2(f.y).to_degrees();
        assert!((decl - DECLINATION_DEG).abs() < 1e-3, "{decl}");
        assert!((f.xy().norm() * 1e3 - 20_340.9).abs() < 0.5);
    }

    #[test]
    fn gravity_at_the_site() {
        let g = normal_gravity(SITE_LATITUDE_DEG, SITE_ELEVATION_M);
        assert!((g - 9.8088).abs() < 5e-4, "{g}");
        assert!((normal_gravity(0.0, 0.0) - 9.780_325_3).abs() < 1e-6);
        assert!((normal_gravity(90.0, 0.0) - 9.832_184_9).abs() < 1e-5);
    }

    #[test]
    fn gauss_markov_keeps_its_variance() {
        let spec = SensorSpec { instability_sigma: 0.1, instability_tau_s: 5.0, ..SensorSpec::IDEAL };
        let mut rng = Rng::new(3, 0);
        let mut s = DrawnSensor::draw(&spec, &mut rng);
        let (mut sum2, n) = (0.0, 200_000);
        for _ in 0..n {
            s.advance(0.0116, &mut rng);
            sum2 += s.drift.x * s.drift.x;
        }
        let sd = (sum2 / f64::from(n)).sqrt();
        assert!((sd - 0.1).abs() < 0.02, "{sd}");
    }
}
