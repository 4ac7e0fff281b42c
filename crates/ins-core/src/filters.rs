//! Filters of section 6.4: linear Kalman filters (scalar and per-axis vector),
//! the simple low-pass (6.4.10), moving average, hard and soft thresholding.
//!
//! All filters allocate only at construction.

use crate::config::KalmanConstants;
use nalgebra::Vector3;

/// Scalar linear Kalman filter with A = H = 1 (6.4.6–6.4.9): a random-walk state
/// observed directly. Used on the network output (6.4.1).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ScalarKalman {
    x: f64,
    p: f64,
    q: f64,
    r: f64,
    p0: f64,
    initialised: bool,
}

impl ScalarKalman {
    /// New filter; the state is initialised from the first measurement.
    pub fn new(k: KalmanConstants) -> Self {
        ScalarKalman { x: 0.0, p: k.p0, q: k.q, r: k.r, p0: k.p0, initialised: false }
    }

    /// Predict (x⁻ = x, P⁻ = P + Q), then correct with measurement `z`; returns x.
    #[inline]
    pub fn update(&mut self, z: f64) -> f64 {
        if !self.initialised {
            self.x = z;
            self.initialised = true;
            return z;
        }
        let p_prior = self.p + self.q;
        let k = p_prior / (p_prior + self.r);
        self.x += k * (z - self.x);
        self.p = (1.0 - k) * p_prior;
        self.x
    }

    /// Current estimate.
    pub fn value(&self) -> f64 {
        self.x
    }

    /// Current estimate covariance.
    pub fn covariance(&self) -> f64 {
        self.p
    }

    /// Forget the state.
    pub fn reset(&mut self) {
        self.initialised = false;
        self.p = self.p0;
    }
}

/// Three independent [`ScalarKalman`] filters, one per axis (6.4.2: ENU
/// acceleration and magnetometer data).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VectorKalman {
    axes: [ScalarKalman; 3],
}

impl VectorKalman {
    /// New filter with the same constants on every axis.
    pub fn new(k: KalmanConstants) -> Self {
        VectorKalman { axes: [ScalarKalman::new(k); 3] }
    }

    /// Filter one vector.
    #[inline]
    pub fn update(&mut self, z: &Vector3<f64>) -> Vector3<f64> {
        Vector3::new(self.axes[0].update(z[0]), self.axes[1].update(z[1]), self.axes[2].update(z[2]))
    }

    /// Forget the state.
    pub fn reset(&mut self) {
        for a in &mut self.axes {
            a.reset();
        }
    }
}

/// Simple low-pass of (6.4.10): `y = α·y_prev + (1 − α)·x`, with α chosen per
/// call so that the gyro filter can use one α when still and another when moving.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LowPass {
    y: Option<Vector3<f64>>,
}

impl LowPass {
    /// New filter (passes the first sample through).
    pub fn new() -> Self {
        Self::default()
    }

    /// Filter one sample with smoothing factor `alpha` in [0, 1).
    #[inline]
    pub fn update(&mut self, x: &Vector3<f64>, alpha: f64) -> Vector3<f64> {
        let y = match self.y {
            Some(prev) => prev * alpha + x * (1.0 - alpha),
            None => *x,
        };
        self.y = Some(y);
        y
    }

    /// Forget the state.
    pub fn reset(&mut self) {
        self.y = None;
    }
}

/// Moving average over the last `k` vectors (6.4.4), ring buffer allocated once.
#[derive(Debug, Clone, PartialEq)]
pub struct MovingAverage {
    buf: Vec<Vector3<f64>>,
    sum: Vector3<f64>,
    next: usize,
    len: usize,
}

impl MovingAverage {
    /// Window of `k` samples (at least 1).
    pub fn new(k: usize) -> Self {
        let k = k.max(1);
        MovingAverage { buf: vec![Vector3::zeros(); k], sum: Vector3::zeros(), next: 0, len: 0 }
    }

    /// Add a sample, return the mean of the window.
    #[inline]
    pub fn update(&mut self, x: &Vector3<f64>) -> Vector3<f64> {
        if self.len == self.buf.len() {
            self.sum -= self.buf[self.next];
        } else {
            self.len += 1;
        }
        self.buf[self.next] = *x;
        self.sum += x;
        self.next = (self.next + 1) % self.buf.len();
        self.sum / self.len as f64
    }

    /// Samples currently in the window.
    pub fn len(&self) -> usize {
        self.len
    }

    /// True before the first sample.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Forget the window.
    pub fn reset(&mut self) {
        self.sum = Vector3::zeros();
        self.next = 0;
        self.len = 0;
    }
}

/// Hard thresholding: values whose magnitude is below `t` become zero.
#[inline]
pub fn hard_threshold(x: f64, t: f64) -> f64 {
    if x.abs() < t { 0.0 } else { x }
}

/// Soft thresholding (shrinkage): the magnitude is reduced by `t`, never
/// crossing zero. The thesis' "the pre-set threshold value is subtracted from
/// every sample" read as the standard signed shrinkage, so negative samples are
/// shifted towards zero too.
#[inline]
pub fn soft_threshold(x: f64, t: f64) -> f64 {
    x.signum() * (x.abs() - t).max(0.0)
}

/// Hard limit with a decision boundary: the thesis' "NN status boundary"
/// (7.2.3). Returns true (still) when `x` is below `boundary`.
#[inline]
pub fn below_boundary(x: f64, boundary: f64) -> bool {
    x < boundary
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    const K: KalmanConstants = KalmanConstants { p0: 1.0, q: 0.5, r: 2.0 };

    #[test]
    fn scalar_kalman_converges_to_constant_and_matches_steady_state_gain() {
        let mut f = ScalarKalman::new(K);
        f.update(1.0);
        for _ in 0..200 {
            f.update(-1.0);
        }
        assert!((f.value() + 1.0).abs() < 1e-9);
        // steady state: P⁻ = P + Q, P = P⁻R/(P⁻+R)  → P⁻² − Q P⁻ − Q R = 0
        let pp = (K.q + (K.q * K.q + 4.0 * K.q * K.r).sqrt()) / 2.0;
        let p_post = pp * K.r / (pp + K.r);
        assert!((f.covariance() - p_post).abs() < 1e-9);
    }

    #[test]
    fn scalar_kalman_smooths_a_step_with_lag() {
        let mut f = ScalarKalman::new(K);
        f.update(-1.0);
        let y1 = f.update(1.0);
        assert!(y1 > -1.0 && y1 < 1.0, "one step after a jump the estimate is in between: {y1}");
    }

    #[test]
    fn moving_average_window() {
        let mut m = MovingAverage::new(3);
        let v = |x: f64| Vector3::new(x, 0.0, 0.0);
        assert_eq!(m.update(&v(3.0))[0], 3.0);
        assert_eq!(m.update(&v(6.0))[0], 4.5);
        assert_eq!(m.update(&v(9.0))[0], 6.0);
        assert_eq!(m.update(&v(12.0))[0], 9.0);
        assert_eq!(m.len(), 3);
    }

    #[test]
    fn low_pass_alpha_zero_is_identity_and_alpha_weights_history() {
        let mut f = LowPass::new();
        let a = Vector3::new(1.0, 2.0, 3.0);
        let b = Vector3::new(3.0, 2.0, 1.0);
        f.update(&a, 0.9);
        assert_eq!(f.update(&b, 0.0), b);
        let y = f.update(&a, 0.75);
        assert!((y - (b * 0.75 + a * 0.25)).norm() < 1e-12);
    }

    #[test]
    fn thresholds() {
        assert_eq!(hard_threshold(0.5, 1.0), 0.0);
        assert_eq!(hard_threshold(-1.5, 1.0), -1.5);
        assert_eq!(soft_threshold(1.5, 1.0), 0.5);
        assert_eq!(soft_threshold(-1.5, 1.0), -0.5);
        assert_eq!(soft_threshold(0.2, 1.0), 0.0);
        assert!(below_boundary(-0.995, -0.99));
        assert!(!below_boundary(-0.5, -0.99));
    }

    proptest! {
        #[test]
        fn kalman_estimate_stays_within_measurement_hull(zs in proptest::collection::vec(-5.0f64..5.0, 1..100)) {
            let mut f = ScalarKalman::new(K);
            let (lo, hi) = zs.iter().fold((f64::MAX, f64::MIN), |(a, b), &z| (a.min(z), b.max(z)));
            for z in &zs {
                let x = f.update(*z);
                prop_assert!(x >= lo - 1e-12 && x <= hi + 1e-12);
            }
        }
    }
}
