//! Sample and output types shared by every stage and every front end.

use nalgebra::{UnitQuaternion, Vector3};

/// One line of the thesis' Arduino firmware (section 4.2, appendix D), still in
/// sensor LSB: `magx magy magz gyrx gyry gyrz accx accy accz [millis [button]]`.
///
/// The magnetometer is kept in the sensor's own axes; [`crate::units::Units`]
/// applies the remap of section 7.2.1.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct RawSample {
    /// Raw magnetometer (LIS3MDL axes).
    pub mag: [i16; 3],
    /// Raw gyroscope (LSM6DS0 axes).
    pub gyr: [i16; 3],
    /// Raw accelerometer (LSM6DS0 axes).
    pub acc: [i16; 3],
    /// Arduino `millis()` when the line was sent (32-bit, wraps after 49.7 days).
    pub millis: Option<u32>,
    /// Button state (pressed = `true`); the thesis' labelling method.
    pub button: Option<bool>,
}

/// One IMU sample in physical units, sensor axes already aligned to the body frame
/// by the front end or by [`crate::units`].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Sample {
    /// Time in seconds (any origin; only differences are used).
    pub time_s: f64,
    /// Angular rate, degrees per second.
    pub gyr_dps: Vector3<f64>,
    /// Specific force, in units of standard gravity (g).
    pub acc_g: Vector3<f64>,
    /// Magnetic field, microtesla, when the sensor has a magnetometer.
    pub mag_ut: Option<Vector3<f64>>,
    /// Button / label column when the recording has one.
    pub button: Option<bool>,
}

/// Everything the engine knows after one sample: the row of `ins-cli replay --out`
/// and the quantities of the thesis' Table 7.2. `Default` is sample 0 at the
/// origin, at rest, level and moving, with nothing measured.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Output {
    /// Index of the input sample this output belongs to (0-based).
    pub index: u64,
    /// Time of that sample, seconds.
    pub time_s: f64,
    /// Position in the navigation frame, metres.
    pub position_m: Vector3<f64>,
    /// Velocity in the navigation frame, m/s.
    pub velocity_mps: Vector3<f64>,
    /// Linear acceleration in the navigation frame (gravity removed), m/s², before the KF.
    pub acc_nav_mps2: Vector3<f64>,
    /// Linear acceleration actually integrated (after KF and zero-velocity update), m/s².
    pub acc_nav_filtered_mps2: Vector3<f64>,
    /// Attitude: rotates body-frame vectors into the navigation frame.
    pub attitude: UnitQuaternion<f64>,
    /// Calibrated angular rate, deg/s (body frame).
    pub gyr_dps: Vector3<f64>,
    /// Calibrated specific force, g (body frame).
    pub acc_g: Vector3<f64>,
    /// Calibrated magnetic field, µT (body frame), if any.
    pub mag_ut: Option<Vector3<f64>>,
    /// Final motion state used by the navigation (true = still).
    pub still: bool,
    /// SillyStatus decision for this sample.
    pub silly_still: bool,
    /// Raw network output, if a network detector runs.
    pub nn_raw: Option<f64>,
    /// Network output after the scalar LKF, if a network detector runs.
    pub nn_filtered: Option<f64>,
    /// Heading used for this sample came from the magnetometer.
    pub mag_heading_used: bool,
    /// True while the start-up calibration is still collecting samples.
    pub calibrating: bool,
    /// The mount that formed this position ([`crate::mount`]).
    pub carried: crate::mount::Carried,
    /// The step taken into the position at this sample (hand mount), if any.
    pub step: Option<crate::pdr::StepEvent>,
    /// A speed bound acted at this sample (the foot's filter velocity, or the
    /// length of the hand's step).
    pub speed_bounded: bool,
}

impl Output {
    /// Euler angles (roll, pitch, yaw) in degrees, ZYX convention about the
    /// navigation axes (yaw about Up/Down).
    pub fn euler_deg(&self) -> Vector3<f64> {
        let (r, p, y) = self.attitude.euler_angles();
        Vector3::new(r.to_degrees(), p.to_degrees(), y.to_degrees())
    }
}
