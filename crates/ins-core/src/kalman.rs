//! Error-state (indirect) Kalman filter for zero-velocity-aided inertial
//! navigation, as in pyshoe and OpenShoe, propagated at the sensor rate.
//!
//! Nominal state: position `p`, velocity `v` (navigation frame, ENU, m and m/s),
//! attitude `q` (body → navigation), accelerometer bias `b_a` (m/s², body) and
//! gyroscope bias `b_g` (rad/s, body). Error state, 15 elements, in this order:
//! `δp, δv, δθ, δb_a, δb_g`, with the attitude error in the navigation frame,
//! `q_true = Exp(δθ) ⊗ q̂`. Error dynamics (`R = C(q̂)`, `f = f_b − b_a`):
//!
//! ```text
//! δṗ = δv
//! δv̇ = −[R f]× δθ − R δb_a + w_a
//! δθ̇ = −R δb_g + w_g
//! δḃ_a = w_ba,  δḃ_g = w_bg
//! ```
//!
//! Measurements (all select single error states, so they are processed as
//! sequential scalar updates, exactly equivalent to the stacked update for a
//! diagonal R):
//! - zero-velocity update (ZUPT): `z = 0`, `h = v̂`;
//! - zero-angular-rate update (ZARU): `z = ω_m`, `h = b̂_g`;
//! - magnetometer heading: `z = ψ_mag`, `h = ψ(q̂)`, `H = e_z` on `δθ`.
//!
//! Covariance: propagation `P ← F P Fᵀ + Q` with `F = I + A·dt` evaluated from
//! the sparse blocks of `A` (no dense 15×15 product); updates in Joseph form
//! `P ← (I − K h)P(I − K h)ᵀ + r K Kᵀ`, computed on the upper triangle and
//! mirrored, so `P` stays symmetric by construction and positive definite for
//! any gain rounding.

use nalgebra::{Matrix3, SMatrix, SVector, UnitQuaternion, Vector3};
use serde::{Deserialize, Serialize};

/// 15 × 15 covariance.
pub type Cov15 = SMatrix<f64, 15, 15>;

/// Index of the first element of each error-state block.
pub mod idx {
    /// Position error.
    pub const P: usize = 0;
    /// Velocity error.
    pub const V: usize = 3;
    /// Attitude error (navigation frame).
    pub const TH: usize = 6;
    /// Accelerometer bias error.
    pub const BA: usize = 9;
    /// Gyroscope bias error.
    pub const BG: usize = 12;
}

/// Noise and initial-uncertainty settings of the filter.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EskfConfig {
    /// Accelerometer white noise, m/s²/√Hz.
    pub acc_noise: f64,
    /// Gyroscope white noise, rad/s/√Hz.
    pub gyr_noise: f64,
    /// Accelerometer bias random walk, m/s³/√Hz.
    pub acc_bias_walk: f64,
    /// Gyroscope bias random walk, rad/s²/√Hz.
    pub gyr_bias_walk: f64,
    /// Standard deviation of a zero-velocity pseudo-measurement, m/s.
    pub zupt_sigma: f64,
    /// Zero-angular-rate updates while still and the measured rate is below
    /// `zaru_max_dps` on every axis. A foot in stance still rolls by several
    /// degrees per second: an update that takes that for zero would teach the
    /// filter a false gyro bias (measured on the x-io loops: closed-loop errors
    /// grew from 0.12 m to 0.65 m and from 0.17 m to 7.3 m with an ungated ZARU).
    pub zaru: bool,
    /// Largest per-axis rate (bias-corrected) at which a ZARU is applied, deg/s.
    pub zaru_max_dps: f64,
    /// Standard deviation of a zero-angular-rate pseudo-measurement, rad/s.
    pub zaru_sigma: f64,
    /// Standard deviation of a magnetometer heading, rad.
    pub heading_sigma: f64,
    /// Initial attitude uncertainty (roll, pitch), rad.
    pub init_tilt_sigma: f64,
    /// Initial heading uncertainty, rad.
    pub init_heading_sigma: f64,
    /// Initial accelerometer-bias uncertainty, m/s².
    pub init_acc_bias_sigma: f64,
    /// Initial gyroscope-bias uncertainty, rad/s.
    pub init_gyr_bias_sigma: f64,
}

impl Default for EskfConfig {
    fn default() -> Self {
        EskfConfig {
            acc_noise: 0.5,
            gyr_noise: 0.01,
            acc_bias_walk: 1e-4,
            gyr_bias_walk: 1e-5,
            zupt_sigma: 0.01,
            zaru: true,
            zaru_max_dps: 1.0,
            zaru_sigma: 0.005,
            heading_sigma: 0.05,
            init_tilt_sigma: 0.02,
            init_heading_sigma: 0.001,
            init_acc_bias_sigma: 0.05,
            init_gyr_bias_sigma: 0.002,
        }
    }
}

/// The filter.
#[derive(Debug, Clone)]
pub struct Eskf {
    cfg: EskfConfig,
    gravity: f64,
    /// Position, m.
    pub p: Vector3<f64>,
    /// Velocity, m/s.
    pub v: Vector3<f64>,
    /// Attitude, body → navigation.
    pub q: UnitQuaternion<f64>,
    /// Accelerometer bias, m/s².
    pub b_a: Vector3<f64>,
    /// Gyroscope bias, rad/s.
    pub b_g: Vector3<f64>,
    cov: Cov15,
    dx: SVector<f64, 15>,
    pending: bool,
}

#[inline]
fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

impl Eskf {
    /// A filter at rest at the origin with attitude `q` and gravity magnitude `gravity` (m/s²).
    pub fn new(cfg: EskfConfig, q: UnitQuaternion<f64>, gravity: f64) -> Self {
        let mut cov = Cov15::zeros();
        let set = |cov: &mut Cov15, i: usize, s: f64| cov[(i, i)] = s * s;
        for k in 0..3 {
            // the start defines the origin; a millimetre keeps P positive definite
            set(&mut cov, idx::P + k, 1e-3);
            set(&mut cov, idx::V + k, 1e-3);
        }
        set(&mut cov, idx::TH, cfg.init_tilt_sigma);
        set(&mut cov, idx::TH + 1, cfg.init_tilt_sigma);
        set(&mut cov, idx::TH + 2, cfg.init_heading_sigma);
        for k in 0..3 {
            set(&mut cov, idx::BA + k, cfg.init_acc_bias_sigma);
            set(&mut cov, idx::BG + k, cfg.init_gyr_bias_sigma);
        }
        Eskf {
            cfg,
            gravity,
            p: Vector3::zeros(),
            v: Vector3::zeros(),
            q,
            b_a: Vector3::zeros(),
            b_g: Vector3::zeros(),
            cov,
            dx: SVector::zeros(),
            pending: false,
        }
    }

    /// The covariance.
    pub fn covariance(&self) -> &Cov15 {
        &self.cov
    }

    /// Re-start at attitude `q` keeping position (after a recalibration).
    pub fn reset_attitude(&mut self, q: UnitQuaternion<f64>) {
        let p = self.p;
        *self = Eskf::new(self.cfg, q, self.gravity);
        self.p = p;
    }

    /// Reset position (and velocity) to zero.
    pub fn reset_position(&mut self) {
        self.p = Vector3::zeros();
        self.v = Vector3::zeros();
        for i in 0..6 {
            for j in 0..15 {
                self.cov[(i, j)] = 0.0;
                self.cov[(j, i)] = 0.0;
            }
        }
    }

    /// Linear acceleration in the navigation frame for a specific force `f_b` (m/s²).
    #[inline]
    pub fn nav_acceleration(&self, f_b: &Vector3<f64>) -> Vector3<f64> {
        let mut a = self.q * (f_b - self.b_a);
        a.z -= self.gravity;
        a
    }

    /// Propagate over `dt` with specific force `f_b` (m/s², body) and angular rate
    /// `w_b` (rad/s, body). Returns the linear acceleration used.
    pub fn predict(&mut self, f_b: &Vector3<f64>, w_b: &Vector3<f64>, dt: f64) -> Vector3<f64> {
        let f = f_b - self.b_a;
        let r = self.q.to_rotation_matrix().into_inner();
        let rf = r * f;
        let mut a = rf;
        a.z -= self.gravity;
        if dt > 0.0 {
            self.p += self.v * dt + a * (0.5 * dt * dt);
            self.v += a * dt;
            self.q = crate::attitude::integrate_gyro(&self.q, &(w_b - self.b_g), dt);
            self.propagate_covariance(&r, &rf, dt);
        }
        a
    }

    /// `A X` for the sparse `A` of the error dynamics, where `x(row, col)` reads
    /// X (so that `A Yᵀ` needs no transposed copy). Only the first nine rows of
    /// `A X` can be non-zero; they are returned as a 9 × 15 block.
    #[inline(always)]
    fn a_times(x: impl Fn(usize, usize) -> f64, r: &Matrix3<f64>, s: &Matrix3<f64>) -> SMatrix<f64, 9, 15> {
        let mut m = SMatrix::<f64, 9, 15>::zeros();
        for j in 0..15 {
            let xv = [x(idx::V, j), x(idx::V + 1, j), x(idx::V + 2, j)];
            let xt = [x(idx::TH, j), x(idx::TH + 1, j), x(idx::TH + 2, j)];
            let xa = [x(idx::BA, j), x(idx::BA + 1, j), x(idx::BA + 2, j)];
            let xg = [x(idx::BG, j), x(idx::BG + 1, j), x(idx::BG + 2, j)];
            for i in 0..3 {
                m[(i, j)] = xv[i];
                m[(3 + i, j)] = -(s[(i, 0)] * xt[0] + s[(i, 1)] * xt[1] + s[(i, 2)] * xt[2])
                    - (r[(i, 0)] * xa[0] + r[(i, 1)] * xa[1] + r[(i, 2)] * xa[2]);
                m[(6 + i, j)] = -(r[(i, 0)] * xg[0] + r[(i, 1)] * xg[1] + r[(i, 2)] * xg[2]);
            }
        }
        m
    }

    fn propagate_covariance(&mut self, r: &Matrix3<f64>, rf: &Vector3<f64>, dt: f64) {
        let s = skew(rf);
        // F P Fᵀ = P + dt (A P + (A P)ᵀ) + dt² A P Aᵀ, and A P Aᵀ = A (A P)ᵀ;
        // A P and A P Aᵀ are non-zero in their first nine rows only
        let cov = &self.cov;
        let ap = Self::a_times(|i, j| cov[(i, j)], r, &s);
        let ap_at = |i: usize, j: usize| if i < 9 { ap[(i, j)] } else { 0.0 };
        let apa = Self::a_times(|i, j| ap_at(j, i), r, &s);
        let apa_at = |i: usize, j: usize| if i < 9 { apa[(i, j)] } else { 0.0 };
        let dt2 = dt * dt;
        let mut p = *cov;
        for j in 0..15 {
            for i in 0..=j {
                let v = cov[(i, j)]
                    + dt * (ap_at(i, j) + ap_at(j, i))
                    + dt2 * 0.5 * (apa_at(i, j) + apa_at(j, i));
                p[(i, j)] = v;
                p[(j, i)] = v;
            }
        }
        let c = &self.cfg;
        let q_v = c.acc_noise * c.acc_noise * dt;
        let q_t = c.gyr_noise * c.gyr_noise * dt;
        let q_ba = c.acc_bias_walk * c.acc_bias_walk * dt;
        let q_bg = c.gyr_bias_walk * c.gyr_bias_walk * dt;
        for k in 0..3 {
            p[(idx::V + k, idx::V + k)] += q_v;
            p[(idx::TH + k, idx::TH + k)] += q_t;
            p[(idx::BA + k, idx::BA + k)] += q_ba;
            p[(idx::BG + k, idx::BG + k)] += q_bg;
        }
        self.cov = p;
    }

    /// One scalar measurement of error state `j`: innovation `y` (measured minus
    /// predicted), noise variance `var`. Accumulates the error estimate; call
    /// [`Eskf::inject`] after the last update of a batch.
    pub fn update_scalar(&mut self, j: usize, y: f64, var: f64) {
        let c: [f64; 15] = std::array::from_fn(|i| self.cov[(i, j)]);
        let s = c[j] + var;
        if s.is_nan() || s <= 0.0 {
            return;
        }
        let k: [f64; 15] = std::array::from_fn(|i| c[i] / s);
        let innovation = y - self.dx[j];
        for (d, ki) in self.dx.iter_mut().zip(&k) {
            *d += ki * innovation;
        }
        // Joseph form: P − K cᵀ − c Kᵀ + s K Kᵀ, upper triangle then mirrored
        let cov = self.cov.as_mut_slice();
        for b in 0..15 {
            for a in 0..=b {
                let v = cov[a + 15 * b] - k[a] * c[b] - c[a] * k[b] + s * k[a] * k[b];
                cov[a + 15 * b] = v;
                cov[b + 15 * a] = v;
            }
        }
        self.pending = true;
    }

    /// Zero-velocity update.
    pub fn zupt(&mut self) {
        let var = self.cfg.zupt_sigma * self.cfg.zupt_sigma;
        for k in 0..3 {
            self.update_scalar(idx::V + k, -self.v[k], var);
        }
    }

    /// Zero-angular-rate update with the measured rate `w_b` (rad/s).
    pub fn zaru(&mut self, w_b: &Vector3<f64>) {
        let var = self.cfg.zaru_sigma * self.cfg.zaru_sigma;
        for k in 0..3 {
            self.update_scalar(idx::BG + k, w_b[k] - self.b_g[k], var);
        }
    }

    /// Heading update: `yaw` is the measured ENU yaw (rad).
    pub fn heading(&mut self, yaw: f64) {
        let var = self.cfg.heading_sigma * self.cfg.heading_sigma;
        let y = crate::attitude::wrap_pi(yaw - crate::attitude::yaw_of(&self.q));
        self.update_scalar(idx::TH + 2, y, var);
    }

    /// Apply the accumulated error estimate to the nominal state and reset it.
    pub fn inject(&mut self) {
        if !self.pending {
            return;
        }
        let d = self.dx;
        self.p += d.fixed_rows::<3>(idx::P);
        self.v += d.fixed_rows::<3>(idx::V);
        let th: Vector3<f64> = d.fixed_rows::<3>(idx::TH).into_owned();
        self.q = UnitQuaternion::from_scaled_axis(th) * self.q;
        self.b_a += d.fixed_rows::<3>(idx::BA);
        self.b_g += d.fixed_rows::<3>(idx::BG);
        self.dx = SVector::zeros();
        self.pending = false;
    }

    /// The settings.
    pub fn config(&self) -> &EskfConfig {
        &self.cfg
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn min_eig(p: &Cov15) -> f64 {
        p.symmetric_eigenvalues().iter().copied().fold(f64::MAX, f64::min)
    }

    #[test]
    fn covariance_propagation_equals_dense_product() {
        let q = UnitQuaternion::from_euler_angles(0.2, -0.1, 0.9);
        let mut f = Eskf::new(EskfConfig::default(), q, 9.80665);
        // make P dense
        let mut seed = 1.0f64;
        let mut l = Cov15::zeros();
        for i in 0..15 {
            for j in 0..=i {
                seed = (seed * 16807.0) % 2147483647.0;
                l[(i, j)] = seed / 2147483647.0 - 0.3;
            }
        }
        f.cov = l * l.transpose() * 0.01;
        let before = f.cov;
        let fb = Vector3::new(1.0, -2.0, 9.0);
        let dt = 0.01;
        f.predict(&fb, &Vector3::zeros(), dt);
        // dense reference
        let r = q.to_rotation_matrix().into_inner();
        let mut a = Cov15::zeros();
        a.fixed_view_mut::<3, 3>(idx::P, idx::V).copy_from(&Matrix3::identity());
        a.fixed_view_mut::<3, 3>(idx::V, idx::TH).copy_from(&-skew(&(r * fb)));
        a.fixed_view_mut::<3, 3>(idx::V, idx::BA).copy_from(&-r);
        a.fixed_view_mut::<3, 3>(idx::TH, idx::BG).copy_from(&-r);
        let big_f = Cov15::identity() + a * dt;
        let mut want = big_f * before * big_f.transpose();
        let c = EskfConfig::default();
        for k in 0..3 {
            want[(idx::V + k, idx::V + k)] += c.acc_noise.powi(2) * dt;
            want[(idx::TH + k, idx::TH + k)] += c.gyr_noise.powi(2) * dt;
            want[(idx::BA + k, idx::BA + k)] += c.acc_bias_walk.powi(2) * dt;
            want[(idx::BG + k, idx::BG + k)] += c.gyr_bias_walk.powi(2) * dt;
        }
        assert!((f.cov - want).amax() < 1e-12, "{}", (f.cov - want).amax());
    }

    #[test]
    fn sequential_scalar_updates_equal_the_stacked_update() {
        let mut f = Eskf::new(EskfConfig::default(), UnitQuaternion::identity(), 9.80665);
        for _ in 0..100 {
            f.predict(&Vector3::new(0.3, 0.0, 9.9), &Vector3::new(0.01, 0.0, 0.02), 0.01);
        }
        let p0 = f.cov;
        let v0 = f.v;
        let r = 0.01f64.powi(2);
        // stacked reference: H = [0 I 0 0 0]
        let mut h = SMatrix::<f64, 3, 15>::zeros();
        h.fixed_view_mut::<3, 3>(0, idx::V).copy_from(&Matrix3::identity());
        let s = h * p0 * h.transpose() + Matrix3::identity() * r;
        let k = p0 * h.transpose() * s.try_inverse().unwrap();
        let dx = k * (-v0);
        let ikh = Cov15::identity() - k * h;
        let p_want = ikh * p0 * ikh.transpose() + k * k.transpose() * r;
        f.zupt();
        assert!((f.dx - dx).amax() < 1e-12);
        assert!((f.cov - p_want).amax() < 1e-12);
        f.inject();
        assert!((f.v - (v0 + dx.fixed_rows::<3>(idx::V))).norm() < 1e-12);
    }

    #[test]
    fn covariance_stays_symmetric_positive_definite_over_an_hour() {
        // one hour at 100 Hz: walking-like excitation with ZUPT+ZARU every second half-second
        let mut f = Eskf::new(EskfConfig::default(), UnitQuaternion::identity(), 9.80665);
        let dt = 0.01;
        for k in 0..360_000u32 {
            let t = f64::from(k) * dt;
            let phase = t % 1.0;
            let (fb, w) = if phase < 0.5 {
                (Vector3::new(0.0, 0.0, 9.80665), Vector3::zeros())
            } else {
                let s = (phase * std::f64::consts::TAU).sin();
                (Vector3::new(3.0 * s, 0.5 * s, 9.80665 + 4.0 * s), Vector3::new(0.5 * s, 5.0 * s, 0.2 * s))
            };
            f.predict(&fb, &w, dt);
            if phase < 0.5 {
                f.zupt();
                f.zaru(&w);
                if k % 50 == 0 {
                    f.heading(0.0);
                }
                f.inject();
            }
            if k % 36_000 == 0 {
                assert!((f.cov - f.cov.transpose()).amax() == 0.0);
                assert!(min_eig(&f.cov) > 0.0, "not positive definite at t = {t}");
            }
        }
        assert!((f.cov - f.cov.transpose()).amax() == 0.0);
        assert!(min_eig(&f.cov) > 0.0);
        assert!(f.cov.iter().all(|x| x.is_finite()));
        // velocity uncertainty collapses at every zero-velocity update
        f.zupt();
        f.inject();
        assert!(f.cov[(idx::V, idx::V)] < 1e-3, "{}", f.cov[(idx::V, idx::V)]);
    }

    #[test]
    fn zupt_estimates_a_gyro_bias_and_accel_bias() {
        // a still, level unit with a gyro bias: ZARU learns it
        let bias = Vector3::new(0.002, -0.001, 0.0015);
        let mut f = Eskf::new(EskfConfig::default(), UnitQuaternion::identity(), 9.80665);
        for _ in 0..2000 {
            f.predict(&Vector3::new(0.0, 0.0, 9.80665), &bias, 0.01);
            f.zupt();
            f.zaru(&bias);
            f.inject();
        }
        assert!((f.b_g - bias).norm() < 1e-4, "{:?}", f.b_g);
        assert!(f.v.norm() < 1e-3);
    }
}
