//! Strapdown integration (7.1): gravity removal in the navigation frame,
//! velocity and position integration, and the zero-velocity update.
//!
//! Decision on the thesis' formulas: (7.1.3) reads `s_k = s_{k−1} + v_k Δt +
//! ½ a Δt²` with the *already updated* `v_k`, which counts the acceleration twice.
//! We integrate position with the mean velocity of (7.1.1),
//! `s_k = s_{k−1} + ½ (v_{k−1} + v_k) Δt`, which is exact for constant
//! acceleration over the step.

use nalgebra::{UnitQuaternion, Vector3};

/// Linear acceleration in the navigation frame, m/s²: the body specific force
/// rotated by the attitude, minus 1 g on the vertical axis.
#[inline]
pub fn linear_acceleration(q: &UnitQuaternion<f64>, acc_g: &Vector3<f64>, gravity_mps2: f64) -> Vector3<f64> {
    let f_nav = q * acc_g;
    Vector3::new(f_nav.x, f_nav.y, f_nav.z - 1.0) * gravity_mps2
}

/// Velocity and position state.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Strapdown {
    /// Velocity, m/s.
    pub velocity: Vector3<f64>,
    /// Position, m.
    pub position: Vector3<f64>,
}

impl Strapdown {
    /// At rest at the origin.
    pub fn new() -> Self {
        Self::default()
    }

    /// Integrate one step of linear acceleration `a` (m/s²) over `dt`.
    #[inline]
    pub fn step(&mut self, a: &Vector3<f64>, dt: f64) {
        let v_new = self.velocity + a * dt;
        self.position += (self.velocity + v_new) * (0.5 * dt);
        self.velocity = v_new;
    }

    /// Zero-velocity update (7.1): acceleration and velocity set to zero, the
    /// position holds.
    #[inline]
    pub fn zero_velocity(&mut self) {
        self.velocity = Vector3::zeros();
    }

    /// Reset velocity and position to zero (the thesis' recalibration).
    pub fn reset(&mut self) {
        *self = Self::default();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn constant_acceleration_is_exact(ax in -5.0f64..5.0, ay in -5.0f64..5.0, dt in 0.001f64..0.05, n in 1usize..500) {
            let a = Vector3::new(ax, ay, 0.0);
            let mut s = Strapdown::new();
            for _ in 0..n {
                s.step(&a, dt);
            }
            let t = dt * n as f64;
            prop_assert!((s.velocity - a * t).norm() < 1e-9);
            prop_assert!((s.position - a * (0.5 * t * t)).norm() < 1e-9 * (1.0 + t * t));
        }

        #[test]
        fn gravity_is_removed_at_any_attitude(r in -3.0f64..3.0, p in -1.5f64..1.5, y in -3.0f64..3.0) {
            let q = UnitQuaternion::from_euler_angles(r, p, y);
            let acc_body = q.inverse() * Vector3::z();
            prop_assert!(linear_acceleration(&q, &acc_body, 9.80665).norm() < 1e-9);
        }
    }

    #[test]
    fn zero_velocity_update_holds_position() {
        let mut s = Strapdown::new();
        s.step(&Vector3::new(1.0, 0.0, 0.0), 1.0);
        let p = s.position;
        s.zero_velocity();
        assert_eq!(s.velocity, Vector3::zeros());
        s.step(&Vector3::zeros(), 1.0);
        assert_eq!(s.position, p);
    }
}
