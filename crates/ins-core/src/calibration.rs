//! Sensor calibration and compensation (4.4, 7.2.2).
//!
//! - [`MinMax`]: the thesis' per-axis offset and scale from the minimum and
//!   maximum seen while the unit is turned through all orientations (4.4.14,
//!   4.4.15): `z_out = (z − (max+min)/2) / ((max−min)/2) · target`, with target
//!   1 g for the accelerometer and the local field for the magnetometer.
//! - [`StartupCalibration`]: the "hard" calibration at switch-on while still
//!   (default 2 s): gyro bias, mean acceleration (initial attitude), mean field
//!   (heading and local field strength).
//! - [`SoftCalibration`]: the "soft" recalibration whenever the unit is judged
//!   still: the gyro bias is re-estimated over the still period and applied when
//!   the state changes back to moving (4.4.3).

use nalgebra::{Matrix3, Vector3};

/// Per-axis offset and scale from extreme values (4.4.14–4.4.15).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MinMax {
    offset: Vector3<f64>,
    half_range: Vector3<f64>,
    target: f64,
}

impl MinMax {
    /// From the per-axis minimum and maximum and the magnitude the calibrated
    /// vector should have (1 for g, the local field in µT for the magnetometer).
    /// Returns `None` if any max does not exceed its min.
    pub fn new(min: [f64; 3], max: [f64; 3], target: f64) -> Option<Self> {
        let lo = Vector3::from(min);
        let hi = Vector3::from(max);
        if (0..3).any(|i| hi[i].is_nan() || lo[i].is_nan() || hi[i] <= lo[i]) {
            return None;
        }
        Some(MinMax { offset: (hi + lo) / 2.0, half_range: (hi - lo) / 2.0, target })
    }

    /// Apply offset and scale.
    #[inline]
    pub fn apply(&self, v: &Vector3<f64>) -> Vector3<f64> {
        (v - self.offset).component_div(&self.half_range) * self.target
    }

    /// The offset (mean of min and max).
    pub fn offset(&self) -> Vector3<f64> {
        self.offset
    }

    /// The scale divisor (half the range).
    pub fn half_range(&self) -> Vector3<f64> {
        self.half_range
    }

    /// The magnitude a calibrated vector has.
    pub fn target(&self) -> f64 {
        self.target
    }
}

/// A full linear correction: `corrected = matrix · (raw − offset)`. The offset
/// is the accelerometer bias or the magnetometer hard iron; the matrix holds the
/// per-axis scale on its diagonal and cross-axis misalignment or soft iron off
/// it (symmetric when it comes from an ellipsoid fit).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Affine {
    /// Subtracted first, raw units.
    pub offset: Vector3<f64>,
    /// Applied after the offset.
    pub matrix: Matrix3<f64>,
}

impl Affine {
    /// Apply the correction.
    #[inline]
    pub fn apply(&self, v: &Vector3<f64>) -> Vector3<f64> {
        self.matrix * (v - self.offset)
    }

    /// The same correction as a [`MinMax`] (a diagonal matrix).
    pub fn from_minmax(m: &MinMax) -> Self {
        Affine { offset: m.offset(), matrix: Matrix3::from_diagonal(&m.half_range().map(|h| m.target() / h)) }
    }
}

/// The correction the engine applies to one sensor.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Correction {
    /// Per-axis min/max (the thesis).
    MinMax(MinMax),
    /// Offset and 3×3 matrix (a calibration file).
    Affine(Affine),
}

impl Correction {
    /// Apply the correction.
    #[inline]
    pub fn apply(&self, v: &Vector3<f64>) -> Vector3<f64> {
        match self {
            Correction::MinMax(m) => m.apply(v),
            Correction::Affine(a) => a.apply(v),
        }
    }
}

/// Result of the start-up calibration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StartupResult {
    /// Mean angular rate over the window: the gyro bias, deg/s.
    pub gyro_bias_dps: Vector3<f64>,
    /// Mean specific force, g.
    pub acc_mean_g: Vector3<f64>,
    /// Mean field, µT, when a magnetometer is present.
    pub mag_mean_ut: Option<Vector3<f64>>,
    /// Mean field magnitude, µT.
    pub field_strength_ut: Option<f64>,
    /// Samples in the window.
    pub samples: u64,
    /// True when the window never got quiet and timed out.
    pub timed_out: bool,
    /// True when motion cut the window short after its minimum length.
    pub shortened: bool,
}

/// The "hard" start-up calibration: averages while the unit is still. When the
/// angular rate exceeds the limit, a window that already lasted `min_s` is
/// accepted as it is (a recording that starts with one quiet second and then
/// walks keeps that second); a shorter one restarts. After the timeout the
/// window is accepted whatever it holds.
#[derive(Debug, Clone)]
pub struct StartupCalibration {
    duration_s: f64,
    min_s: f64,
    gyro_limit_dps: f64,
    timeout_s: f64,
    first_t: Option<f64>,
    window_t: Option<f64>,
    gyr: Vector3<f64>,
    acc: Vector3<f64>,
    mag: Vector3<f64>,
    field: f64,
    n: u64,
    n_mag: u64,
    restarts: u64,
    last_t: f64,
}

impl StartupCalibration {
    /// New calibration window: `duration_s` wanted, `min_s` accepted when motion
    /// interrupts it.
    pub fn new(duration_s: f64, min_s: f64, gyro_limit_dps: f64, timeout_s: f64) -> Self {
        StartupCalibration {
            duration_s,
            min_s: min_s.min(duration_s),
            gyro_limit_dps,
            timeout_s,
            first_t: None,
            window_t: None,
            gyr: Vector3::zeros(),
            acc: Vector3::zeros(),
            mag: Vector3::zeros(),
            field: 0.0,
            n: 0,
            n_mag: 0,
            restarts: 0,
            last_t: 0.0,
        }
    }

    /// Times the window restarted because of motion.
    pub fn restarts(&self) -> u64 {
        self.restarts
    }

    /// Current mean acceleration (for a provisional attitude while calibrating).
    pub fn acc_mean(&self) -> Option<Vector3<f64>> {
        (self.n > 0).then(|| self.acc / self.n as f64)
    }

    fn clear_window(&mut self) {
        self.gyr = Vector3::zeros();
        self.acc = Vector3::zeros();
        self.mag = Vector3::zeros();
        self.field = 0.0;
        self.n = 0;
        self.n_mag = 0;
        self.window_t = None;
    }

    /// Feed one sample (uncorrected gyro); returns the result when the window is complete.
    pub fn push(
        &mut self,
        t: f64,
        gyr_dps: &Vector3<f64>,
        acc_g: &Vector3<f64>,
        mag_ut: Option<&Vector3<f64>>,
    ) -> Option<StartupResult> {
        let first = *self.first_t.get_or_insert(t);
        let timed_out = t - first >= self.timeout_s;
        if gyr_dps.amax() > self.gyro_limit_dps && !timed_out {
            let long_enough = self.window_t.is_some_and(|w| self.n > 1 && self.last_t - w >= self.min_s);
            if long_enough {
                return Some(self.result(false, true));
            }
            if self.n > 0 {
                self.restarts += 1;
            }
            self.clear_window();
            return None;
        }
        self.last_t = t;
        let start = *self.window_t.get_or_insert(t);
        self.gyr += gyr_dps;
        self.acc += acc_g;
        self.n += 1;
        if let Some(m) = mag_ut {
            self.mag += m;
            self.field += m.norm();
            self.n_mag += 1;
        }
        let complete = t - start >= self.duration_s || (timed_out && self.n > 0);
        if !complete {
            return None;
        }
        Some(self.result(timed_out && t - start < self.duration_s, false))
    }

    fn result(&self, timed_out: bool, shortened: bool) -> StartupResult {
        let n = self.n as f64;
        let nm = self.n_mag as f64;
        StartupResult {
            gyro_bias_dps: self.gyr / n,
            acc_mean_g: self.acc / n,
            mag_mean_ut: (self.n_mag > 0).then(|| self.mag / nm),
            field_strength_ut: (self.n_mag > 0).then(|| self.field / nm),
            samples: self.n,
            timed_out,
            shortened,
        }
    }
}

/// The "soft" recalibration: accumulates the gyro over a still period; when the
/// period ends and was long enough, its mean becomes the new bias, unless it is
/// implausibly far from the start-up bias (then the "still" was slow motion).
#[derive(Debug, Clone)]
pub struct SoftCalibration {
    min_still_s: f64,
    max_change_dps: f64,
    sum: Vector3<f64>,
    n: u64,
    duration_s: f64,
    updates: u64,
    rejected: u64,
}

impl SoftCalibration {
    /// New accumulator.
    pub fn new(min_still_s: f64, max_change_dps: f64) -> Self {
        SoftCalibration {
            min_still_s,
            max_change_dps,
            sum: Vector3::zeros(),
            n: 0,
            duration_s: 0.0,
            updates: 0,
            rejected: 0,
        }
    }

    /// Bias updates applied so far.
    pub fn updates(&self) -> u64 {
        self.updates
    }

    /// Candidate biases rejected as motion.
    pub fn rejected(&self) -> u64 {
        self.rejected
    }

    /// Feed one still sample (uncorrected gyro) and its time step.
    #[inline]
    pub fn push_still(&mut self, gyr_dps: &Vector3<f64>, dt: f64) {
        self.sum += gyr_dps;
        self.n += 1;
        self.duration_s += dt;
    }

    /// The still period ended: returns the new bias if it qualifies.
    pub fn end_still(&mut self, reference_bias: &Vector3<f64>) -> Option<Vector3<f64>> {
        let out = if self.n > 0 && self.duration_s >= self.min_still_s {
            let mean = self.sum / self.n as f64;
            if (mean - reference_bias).amax() <= self.max_change_dps {
                self.updates += 1;
                Some(mean)
            } else {
                self.rejected += 1;
                None
            }
        } else {
            None
        };
        self.sum = Vector3::zeros();
        self.n = 0;
        self.duration_s = 0.0;
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn thesis_appendix_b3_magnetometer_constants_scale_to_local_field() {
        // B.3 (Tomanova): magMin = (-0.650, -0.640, 0.220) G, magMax = (0.325, 0.320, 1.150) G,
        // MagLocal = 489.151 mG. An axis at its max reads +MagLocal, at its min −MagLocal.
        let to_ut = |g: [f64; 3]| g.map(|x| x * 100.0);
        let mm = MinMax::new(to_ut([-0.650, -0.640, 0.220]), to_ut([0.325, 0.320, 1.150]), 48.9151).unwrap();
        let at_max = mm.apply(&Vector3::new(32.5, 32.0, 115.0));
        assert!((at_max - Vector3::repeat(48.9151)).norm() < 1e-9);
        let at_min = mm.apply(&Vector3::new(-65.0, -64.0, 22.0));
        assert!((at_min + Vector3::repeat(48.9151)).norm() < 1e-9);
        assert!((mm.offset() - Vector3::new(-16.25, -16.0, 68.5)).norm() < 1e-9);
        // the same scaling as an Affine
        let a = Affine::from_minmax(&mm);
        let v = Vector3::new(10.0, -20.0, 90.0);
        assert!((a.apply(&v) - mm.apply(&v)).norm() < 1e-9);
        assert!((Correction::Affine(a).apply(&v) - Correction::MinMax(mm).apply(&v)).norm() < 1e-9);
    }

    #[test]
    fn thesis_accelerometer_constants() {
        // 7.2.1: accMin = (-1.0055485, -0.9946478, -0.9949894), accMax = (1.0008940, 1.0017908, 1.0239429)
        let mm = MinMax::new([-1.0055485, -0.9946478, -0.9949894], [1.0008940, 1.0017908, 1.0239429], 1.0)
            .unwrap();
        let z_down = mm.apply(&Vector3::new((1.0008940 - 1.0055485) / 2.0, 0.0036, 1.0239429));
        assert!((z_down[2] - 1.0).abs() < 1e-12);
        assert!(MinMax::new([1.0; 3], [1.0; 3], 1.0).is_none());
    }

    proptest! {
        #[test]
        fn minmax_recovers_known_bias_and_scale(
            bx in -0.2f64..0.2, by in -0.2f64..0.2, bz in -0.2f64..0.2,
            sx in 0.8f64..1.2, sy in 0.8f64..1.2, sz in 0.8f64..1.2,
            ux in -1.0f64..1.0, uy in -1.0f64..1.0, uz in -1.0f64..1.0,
        ) {
            // a sensor with bias b and scale s reads b + s*true; turning it through
            // all orientations under 1 g gives min = b − s, max = b + s per axis
            let b = Vector3::new(bx, by, bz);
            let s = Vector3::new(sx, sy, sz);
            let mm = MinMax::new((b - s).into(), (b + s).into(), 1.0).unwrap();
            let truth = Vector3::new(ux, uy, uz);
            let measured = b + s.component_mul(&truth);
            prop_assert!((mm.apply(&measured) - truth).norm() < 1e-9);
            prop_assert!((mm.offset() - b).norm() < 1e-12);
        }
    }

    #[test]
    fn startup_recovers_gyro_bias_and_restarts_on_motion() {
        let mut c = StartupCalibration::new(2.0, 1.0, 10.0, 10.0);
        let bias = Vector3::new(0.3, -0.2, 0.1);
        let g = Vector3::new(0.0, 0.0, 1.0);
        let mut t = 0.0;
        // 0.5 s of still, then a jolt, then still: the jolt restarts the window
        for _ in 0..50 {
            assert!(c.push(t, &bias, &g, None).is_none());
            t += 0.01;
        }
        assert!(c.push(t, &Vector3::new(50.0, 0.0, 0.0), &g, None).is_none());
        t += 0.01;
        let mut result = None;
        for k in 0..300 {
            let noise = if k % 2 == 0 { 0.05 } else { -0.05 };
            if let Some(r) = c.push(t, &(bias + Vector3::repeat(noise)), &g, None) {
                result = Some(r);
                break;
            }
            t += 0.01;
        }
        let r = result.expect("calibration completes");
        assert_eq!(c.restarts(), 1);
        assert!((r.gyro_bias_dps - bias).norm() < 1e-3, "{:?}", r.gyro_bias_dps);
        assert!(r.samples >= 200);
        assert!(!r.timed_out);
    }

    #[test]
    fn startup_keeps_a_long_enough_window_cut_by_motion() {
        let mut c = StartupCalibration::new(2.0, 1.0, 10.0, 10.0);
        let bias = Vector3::new(0.3, -0.2, 0.1);
        for k in 0..120 {
            assert!(c.push(f64::from(k) * 0.01, &bias, &Vector3::z(), None).is_none());
        }
        let r = c.push(1.2, &Vector3::new(200.0, 0.0, 0.0), &Vector3::z(), None).expect("1.19 s is enough");
        assert!(r.shortened);
        assert_eq!(r.samples, 120);
        assert!((r.gyro_bias_dps - bias).norm() < 1e-12);
    }

    #[test]
    fn startup_times_out_on_endless_motion() {
        let mut c = StartupCalibration::new(2.0, 1.0, 10.0, 3.0);
        let mut done = None;
        for k in 0..1000 {
            let t = f64::from(k) * 0.01;
            if let Some(r) = c.push(t, &Vector3::new(90.0, 0.0, 0.0), &Vector3::z(), None) {
                done = Some((t, r));
                break;
            }
        }
        let (t, r) = done.expect("times out");
        assert!((t - 3.0).abs() < 0.011);
        assert!(r.timed_out);
    }

    #[test]
    fn soft_calibration_needs_a_long_still_and_a_plausible_bias() {
        let mut s = SoftCalibration::new(1.0, 1.0);
        let b0 = Vector3::zeros();
        for _ in 0..50 {
            s.push_still(&Vector3::new(0.2, 0.0, 0.0), 0.01);
        }
        assert_eq!(s.end_still(&b0), None, "0.5 s is too short");
        for _ in 0..150 {
            s.push_still(&Vector3::new(0.2, 0.0, 0.0), 0.01);
        }
        let b = s.end_still(&b0).unwrap();
        assert!((b - Vector3::new(0.2, 0.0, 0.0)).norm() < 1e-12);
        for _ in 0..150 {
            s.push_still(&Vector3::new(5.0, 0.0, 0.0), 0.01);
        }
        assert_eq!(s.end_still(&b0), None, "5 dps is motion, not bias");
        assert_eq!((s.updates(), s.rejected()), (1, 1));
    }
}
