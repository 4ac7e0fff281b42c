//! Unit conversion (LSB → physical units) and signed axis permutations.
//!
//! Defaults are the thesis' X-NUCLEO-IKS01A1 register settings (sections 4.3 and
//! 7.2.1, appendix C.2): LSM6DS0 accelerometer ±2 g → 0.061 mg/LSB, gyroscope
//! ±500 dps → 17.5 mdps/LSB, LIS3MDL magnetometer ±4 G → 1/6842 G/LSB, and the
//! magnetometer remap `mag.x = raw[1]`, `mag.y = -raw[0]`, `mag.z = raw[2]`.

use crate::types::{RawSample, Sample};
use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};
use std::fmt;
use std::str::FromStr;

/// Error parsing an [`AxisMap`].
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("invalid axis map {text:?}: {reason} (expected e.g. \"PXNYNZ\" or \"+x -y -z\")")]
pub struct AxisMapError {
    text: String,
    reason: &'static str,
}

/// A signed permutation of the three axes, written as in x-io's Fusion library
/// (`FusionAxesAlignmentPXNYNZ`): output axis *i* takes the signed input axis
/// named by the *i*-th pair. `PXNYNZ` turns a z-down sensor (such as the pyshoe
/// MicroStrain, at rest acc z ≈ −1 g) into a z-up body frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct AxisMap {
    /// For each output axis: (input axis index, sign).
    axes: [(usize, i8); 3],
}

impl AxisMap {
    /// Identity (`PXPYPZ`).
    pub const IDENTITY: AxisMap = AxisMap { axes: [(0, 1), (1, 1), (2, 1)] };
    /// The thesis' magnetometer remap (7.2.1): x ← +y, y ← −x, z ← +z.
    pub const THESIS_MAG: AxisMap = AxisMap { axes: [(1, 1), (0, -1), (2, 1)] };

    /// Apply to a vector.
    #[inline]
    pub fn apply(&self, v: &Vector3<f64>) -> Vector3<f64> {
        Vector3::new(
            f64::from(self.axes[0].1) * v[self.axes[0].0],
            f64::from(self.axes[1].1) * v[self.axes[1].0],
            f64::from(self.axes[2].1) * v[self.axes[2].0],
        )
    }

    /// Apply to raw integers, widening to f64.
    #[inline]
    pub fn apply_raw(&self, v: &[i16; 3]) -> Vector3<f64> {
        self.apply(&Vector3::new(f64::from(v[0]), f64::from(v[1]), f64::from(v[2])))
    }

    /// The permutation as a rotation (or reflection) matrix.
    pub fn matrix(&self) -> Matrix3<f64> {
        let mut m = Matrix3::zeros();
        for (row, &(col, sign)) in self.axes.iter().enumerate() {
            m[(row, col)] = f64::from(sign);
        }
        m
    }

    /// True when the map is a proper rotation (determinant +1). A reflection
    /// would turn a right-handed sensor frame into a left-handed one.
    pub fn is_rotation(&self) -> bool {
        self.matrix().determinant() > 0.0
    }
}

impl Default for AxisMap {
    fn default() -> Self {
        Self::IDENTITY
    }
}

impl fmt::Display for AxisMap {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for &(axis, sign) in &self.axes {
            let s = if sign > 0 { 'P' } else { 'N' };
            let a = ['X', 'Y', 'Z'][axis];
            write!(f, "{s}{a}")?;
        }
        Ok(())
    }
}

impl FromStr for AxisMap {
    type Err = AxisMapError;

    fn from_str(text: &str) -> Result<Self, Self::Err> {
        let err = |reason| AxisMapError { text: text.to_string(), reason };
        let cleaned: String = text.chars().filter(|c| !c.is_whitespace()).collect();
        let chars: Vec<char> = cleaned.to_ascii_uppercase().chars().collect();
        if chars.len() != 6 {
            return Err(err("needs three signed axes"));
        }
        let mut axes = [(0usize, 1i8); 3];
        let mut seen = [false; 3];
        for (i, pair) in chars.chunks(2).enumerate() {
            let sign = match pair[0] {
                'P' | '+' => 1,
                'N' | '-' => -1,
                _ => return Err(err("sign must be P, N, + or -")),
            };
            let axis = match pair[1] {
                'X' => 0,
                'Y' => 1,
                'Z' => 2,
                _ => return Err(err("axis must be X, Y or Z")),
            };
            if seen[axis] {
                return Err(err("each axis must appear once"));
            }
            seen[axis] = true;
            axes[i] = (axis, sign);
        }
        Ok(AxisMap { axes })
    }
}

impl Serialize for AxisMap {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_str(&self.to_string())
    }
}

impl<'de> Deserialize<'de> for AxisMap {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        let text = String::deserialize(d)?;
        text.parse().map_err(serde::de::Error::custom)
    }
}

/// Sensor sensitivities and axis remaps for raw (LSB) input.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Units {
    /// Accelerometer sensitivity, g per LSB (LSM6DS0 at ±2 g: 0.061 mg/LSB).
    pub acc_g_per_lsb: f64,
    /// Gyroscope sensitivity, deg/s per LSB (LSM6DS0 at ±500 dps: 17.5 mdps/LSB).
    pub gyr_dps_per_lsb: f64,
    /// Magnetometer sensitivity, gauss per LSB (LIS3MDL at ±4 G: 1/6842 G/LSB).
    pub mag_gauss_per_lsb: f64,
    /// Remap of the magnetometer's axes onto the accelerometer/gyroscope axes (7.2.1).
    pub mag_axes: AxisMap,
    /// Nominal sample rate for Arduino lines without `millis`, Hz (thesis: about 86 Hz).
    pub default_rate_hz: f64,
}

impl Default for Units {
    fn default() -> Self {
        Units {
            acc_g_per_lsb: 0.061e-3,
            gyr_dps_per_lsb: 17.5e-3,
            mag_gauss_per_lsb: 1.0 / 6842.0,
            mag_axes: AxisMap::THESIS_MAG,
            default_rate_hz: 86.0,
        }
    }
}

/// Microtesla per gauss.
pub const UT_PER_GAUSS: f64 = 100.0;

/// Largest accelerometer value (any axis) the engine accepts, g: twice the
/// ±16 g full scale of the 9-axis MEMS parts such recordings come from
/// (MPU-9150, x-io NGIMU; the thesis' LSM6DS0 runs at ±2 g). The recordings of
/// `../shared/data` reach 8 g at a running heel strike. A sample beyond it is a
/// corrupt line, not a measurement, and is refused
/// ([`crate::engine::EngineStats::rejected_out_of_range`]).
pub const MAX_ACC_G: f64 = 32.0;

/// Largest angular rate (any axis) the engine accepts, deg/s: twice the
/// ±2000 °/s full scale of the same parts (the recordings reach 1150 °/s,
/// a phone swung in the hand).
pub const MAX_GYR_DPS: f64 = 4000.0;

/// Largest magnetic field (any axis) the engine accepts, µT: above the
/// largest MEMS magnetometer full scale (AK09916 ±4900 µT; the MPU-9150's
/// AK8975 ±1200 µT, the thesis' LIS3MDL ±400 µT at ±4 G). The Earth's field
/// is 25–65 µT.
pub const MAX_MAG_UT: f64 = 5000.0;

/// Whether every value of `s` lies within the physical range above (and is
/// finite). The time is not checked here: the timing stage re-anchors a clock
/// that jumps ([`crate::timing`]).
pub fn in_physical_range(s: &Sample) -> bool {
    let within = |v: &Vector3<f64>, max: f64| v.iter().all(|x| x.abs() <= max);
    within(&s.acc_g, MAX_ACC_G)
        && within(&s.gyr_dps, MAX_GYR_DPS)
        && s.mag_ut.as_ref().is_none_or(|m| within(m, MAX_MAG_UT))
}

impl Units {
    /// Range checks ([`crate::config::Section`]).
    pub fn validate(&self, s: &crate::config::Section) -> Result<(), crate::config::ConfigError> {
        s.positive(self.acc_g_per_lsb, "acc_g_per_lsb")?;
        s.positive(self.gyr_dps_per_lsb, "gyr_dps_per_lsb")?;
        s.positive(self.mag_gauss_per_lsb, "mag_gauss_per_lsb")?;
        s.positive_up_to(self.default_rate_hz, 100_000.0, "default_rate_hz")?;
        s.check(self.mag_axes.is_rotation(), "mag_axes", "must be a rotation")
    }

    /// Convert one raw line to physical units. `time_s` comes from the timing
    /// stage (device `millis`, host clock or the nominal rate).
    #[inline]
    pub fn to_sample(&self, raw: &RawSample, time_s: f64) -> Sample {
        let acc = AxisMap::IDENTITY.apply_raw(&raw.acc) * self.acc_g_per_lsb;
        let gyr = AxisMap::IDENTITY.apply_raw(&raw.gyr) * self.gyr_dps_per_lsb;
        let mag = self.mag_axes.apply_raw(&raw.mag) * (self.mag_gauss_per_lsb * UT_PER_GAUSS);
        Sample { time_s, gyr_dps: gyr, acc_g: acc, mag_ut: Some(mag), button: raw.button }
    }

    /// Inverse of [`Units::to_sample`] with rounding and saturation to i16: the
    /// firmware's view of a physical sample (used by the simulator and tests).
    pub fn to_raw(&self, s: &Sample, millis: Option<u32>) -> RawSample {
        fn q(v: f64, lsb: f64) -> i16 {
            let x = (v / lsb).round();
            x.clamp(f64::from(i16::MIN), f64::from(i16::MAX)) as i16
        }
        let mag_g = s.mag_ut.unwrap_or_else(Vector3::zeros) / UT_PER_GAUSS;
        // invert the signed permutation: raw = M^T * body
        let raw_mag = self.mag_axes.matrix().transpose() * mag_g;
        RawSample {
            mag: [
                q(raw_mag[0], self.mag_gauss_per_lsb),
                q(raw_mag[1], self.mag_gauss_per_lsb),
                q(raw_mag[2], self.mag_gauss_per_lsb),
            ],
            gyr: [
                q(s.gyr_dps[0], self.gyr_dps_per_lsb),
                q(s.gyr_dps[1], self.gyr_dps_per_lsb),
                q(s.gyr_dps[2], self.gyr_dps_per_lsb),
            ],
            acc: [
                q(s.acc_g[0], self.acc_g_per_lsb),
                q(s.acc_g[1], self.acc_g_per_lsb),
                q(s.acc_g[2], self.acc_g_per_lsb),
            ],
            millis,
            button: s.button,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn parses_fusion_names_and_signs() {
        let m: AxisMap = "PXNYNZ".parse().unwrap();
        assert_eq!(m.apply(&Vector3::new(1.0, 2.0, 3.0)), Vector3::new(1.0, -2.0, -3.0));
        let m2: AxisMap = "+x -y -z".parse().unwrap();
        assert_eq!(m, m2);
        assert_eq!(m.to_string(), "PXNYNZ");
        assert!(m.is_rotation());
        assert!(!"PXPYNZ".parse::<AxisMap>().unwrap().is_rotation());
        assert!("PXPX PZ".parse::<AxisMap>().is_err());
        assert!("PXPY".parse::<AxisMap>().is_err());
        assert!("QXPYPZ".parse::<AxisMap>().is_err());
    }

    #[test]
    fn thesis_magnetometer_remap() {
        // 7.2.1: mag.x = raw[1], mag.y = -raw[0], mag.z = raw[2]
        let u = Units::default();
        let raw = RawSample { mag: [6842, -3421, 684], ..Default::default() };
        let s = u.to_sample(&raw, 0.0);
        let mag = s.mag_ut.unwrap();
        assert!((mag[0] - (-50.0)).abs() < 1e-9);
        assert!((mag[1] - (-100.0)).abs() < 1e-9);
        assert!((mag[2] - 684.0 / 6842.0 * 100.0).abs() < 1e-9);
    }

    #[test]
    fn thesis_sensitivities() {
        let u = Units::default();
        let raw = RawSample { acc: [16393, 0, -16393], gyr: [0, 1000, 0], ..Default::default() };
        let s = u.to_sample(&raw, 0.0);
        assert!((s.acc_g[0] - 1.0).abs() < 1e-4);
        assert!((s.acc_g[2] + 1.0).abs() < 1e-4);
        assert!((s.gyr_dps[1] - 17.5).abs() < 1e-12);
    }

    proptest! {
        #[test]
        fn raw_roundtrip(ax in -32768i16..=32767, ay in -32768i16..=32767, mz in -32768i16..=32767,
                         mx in -32768i16..=32767, g in -32768i16..=32767) {
            let u = Units::default();
            let raw = RawSample { mag: [mx, ay, mz], gyr: [g, ax, ay], acc: [ax, ay, g], millis: Some(5), button: Some(true) };
            let s = u.to_sample(&raw, 0.0);
            prop_assert_eq!(u.to_raw(&s, Some(5)), raw);
        }

        #[test]
        fn axis_map_matrix_agrees(perm in 0usize..6, signs in 0u8..8) {
            let perms = [[0,1,2],[0,2,1],[1,0,2],[1,2,0],[2,0,1],[2,1,0]];
            let p = perms[perm];
            let name: String = (0..3).map(|i| {
                let s = if signs & (1 << i) != 0 { 'N' } else { 'P' };
                format!("{s}{}", ['X','Y','Z'][p[i]])
            }).collect();
            let m: AxisMap = name.parse().unwrap();
            let v = Vector3::new(0.3, -1.7, 2.9);
            prop_assert!((m.apply(&v) - m.matrix() * v).norm() < 1e-12);
            prop_assert_eq!(m.to_string().parse::<AxisMap>().unwrap(), m);
        }
    }
}
