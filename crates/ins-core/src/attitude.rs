//! Quaternion attitude (6.1, 6.2). Convention: a quaternion `q` rotates
//! body-frame vectors into the ENU navigation frame, `v_enu = q * v_body`. At rest
//! the accelerometer measures the specific force `+1 g` along Up.
//!
//! - Still: the tilt comes from the accelerometer alone ([`tilt_from_accel`],
//!   formulas 6.1.1–6.1.4: the smallest rotation taking the measured direction to
//!   Up). That rotation carries a parasitic rotation about the vertical (6.1.7);
//!   [`remove_yaw`] removes it, and the heading is applied on top
//!   ([`with_yaw`]): from the derotated magnetometer when the field passes the
//!   strength gate, else the heading the gyroscope had.
//! - Moving: the gyroscope is integrated, `q ← q ⊗ exp(½ ω Δt)`
//!   ([`integrate_gyro`]); the thesis' first-order update of Figure 6.4 is
//!   replaced by the exact exponential map (same result to first order, no
//!   normalisation drift).
//! - Singular case (6.3): when the body x axis points within
//!   `singular_limit_deg` of vertical the heading is undefined; the tilt is then
//!   corrected by the smallest rotation of the current attitude ([`correct_tilt`])
//!   and the heading is left to the gyroscope.
//!
//! Heading formula (decision, replacing the thesis' 6.1.8, which mixes
//! quadrant cases and subtracts an east declination): with the level field
//! `m = q_flat * mag` the azimuth of the body x axis, clockwise from true north,
//! is `atan2(m_y, m_x) + declination` (east positive), and the ENU yaw of the
//! attitude is `π/2 − azimuth`.

use nalgebra::{Unit, UnitQuaternion, Vector3};
use std::f64::consts::FRAC_PI_2;

/// The smallest rotation taking the measured specific force to Up.
/// Upside down (acceleration pointing down) the rotation is half a turn about x.
pub fn tilt_from_accel(acc: &Vector3<f64>) -> UnitQuaternion<f64> {
    let up = Vector3::z();
    let n = acc.norm();
    if n.is_nan() || n <= 0.0 || !n.is_finite() {
        return UnitQuaternion::identity();
    }
    UnitQuaternion::rotation_between(acc, &up).unwrap_or_else(|| {
        // antiparallel: any half turn about a horizontal axis
        UnitQuaternion::from_axis_angle(&Vector3::x_axis(), std::f64::consts::PI)
    })
}

/// Yaw of `q` in the ZYX (yaw-pitch-roll) decomposition about the navigation
/// vertical: the direction of the body x axis projected on the horizontal plane,
/// counter-clockwise from East (formula 6.1.7, zrot).
#[inline]
pub fn yaw_of(q: &UnitQuaternion<f64>) -> f64 {
    let (w, x, y, z) = (q.w, q.i, q.j, q.k);
    (2.0 * (w * z + x * y)).atan2(1.0 - 2.0 * (y * y + z * z))
}

/// Remove the rotation about the vertical (6.1.7): the result has yaw 0.
#[inline]
pub fn remove_yaw(q: &UnitQuaternion<f64>) -> UnitQuaternion<f64> {
    // `from_axis_angle(z, −yaw_of(q)) * q` without the trigonometry (it runs
    // at every still sample with a heading): with (a, b) = (cos ψ, sin ψ)·r the
    // arguments of `yaw_of`'s atan2, the half angle's (cos ψ/2, sin ψ/2) is
    // the direction of (r + a, b), or of (|b|, sign(b)(r − a)) when a < 0,
    // where r + a cancels (the two are parallel: (r + a)(r − a) = b²).
    let (w, x, y, z) = (q.w, q.i, q.j, q.k);
    let a = 1.0 - 2.0 * (y * y + z * z);
    let b = 2.0 * (w * z + x * y);
    let r = (a * a + b * b).sqrt();
    let (c, s) = if a >= 0.0 { (r + a, b) } else { (b.abs(), (r - a).copysign(b)) };
    let n = (c * c + s * s).sqrt();
    if n.is_nan() || n <= 0.0 {
        return *q; // yaw undefined (atan2(0, 0) = 0) or not finite
    }
    let undo = UnitQuaternion::new_unchecked(nalgebra::Quaternion::new(c / n, 0.0, 0.0, -s / n));
    undo * q
}

/// Apply a yaw (about the navigation vertical) to a level-referenced attitude.
#[inline]
pub fn with_yaw(q_flat: &UnitQuaternion<f64>, yaw: f64) -> UnitQuaternion<f64> {
    UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw) * q_flat
}

/// The attitude with the tilt of `acc` and the yaw of `q_prev`.
pub fn attitude_from_accel_keep_yaw(acc: &Vector3<f64>, yaw: f64) -> UnitQuaternion<f64> {
    with_yaw(&remove_yaw(&tilt_from_accel(acc)), yaw)
}

/// True when the body x axis is within `limit_deg` of the vertical, where the
/// heading is undefined.
#[inline]
pub fn x_axis_vertical(q: &UnitQuaternion<f64>, limit_deg: f64) -> bool {
    x_axis_within(q, limit_deg.to_radians().cos())
}

/// [`x_axis_vertical`] with the limit given as its cosine
/// (`limit_deg.to_radians().cos()`, computed once by a per-sample caller).
#[inline]
pub fn x_axis_within(q: &UnitQuaternion<f64>, cos_limit: f64) -> bool {
    let x_nav = q * Vector3::x();
    x_nav.z.abs() >= cos_limit
}

/// Correct the tilt of `q` to match the measured specific force by the smallest
/// rotation in the navigation frame (heading kept as well as it is defined).
pub fn correct_tilt(q: &UnitQuaternion<f64>, acc: &Vector3<f64>) -> UnitQuaternion<f64> {
    let measured_up = q * acc;
    tilt_from_accel(&measured_up) * q
}

/// Yaw (ENU, counter-clockwise from East) of the body x axis from the
/// magnetometer, given a level-referenced attitude `q_flat` (yaw removed) and the
/// declination (east positive, radians). Returns `None` for a vertical field.
pub fn yaw_from_mag(q_flat: &UnitQuaternion<f64>, mag: &Vector3<f64>, declination_rad: f64) -> Option<f64> {
    let m = q_flat * mag;
    // the horizontal part against a billionth of the field, squared (no
    // `hypot`: a field in µT cannot overflow the squares)
    let h2 = m.x * m.x + m.y * m.y;
    let tiny = 1e-9 * m.norm().max(1e-300);
    if h2.is_nan() || h2 <= tiny * tiny {
        return None;
    }
    let azimuth = m.y.atan2(m.x) + declination_rad;
    Some(wrap_pi(FRAC_PI_2 - azimuth))
}

/// Azimuth (clockwise from north, radians in [0, 2π)) from an ENU yaw.
#[inline]
pub fn azimuth_from_yaw(yaw: f64) -> f64 {
    (FRAC_PI_2 - yaw).rem_euclid(std::f64::consts::TAU)
}

/// Wrap an angle to (−π, π].
#[inline]
pub fn wrap_pi(a: f64) -> f64 {
    use std::f64::consts::{PI, TAU};
    let s = a + PI;
    // `rem_euclid` is a floating-point remainder (a division's cost); an angle
    // already within one turn, which almost every one is, skips it with the
    // same bits (`s % TAU` is `s` exactly for 0 <= s < TAU)
    let r = if (0.0..TAU).contains(&s) { s } else { s.rem_euclid(TAU) };
    let w = r - PI;
    if w <= -PI { w + TAU } else { w }
}

/// Integrate body angular rate `omega_rad` (rad/s) over `dt` seconds.
#[inline]
pub fn integrate_gyro(q: &UnitQuaternion<f64>, omega_rad: &Vector3<f64>, dt: f64) -> UnitQuaternion<f64> {
    let angle = omega_rad * dt;
    let n = angle.norm();
    if n < 1e-15 {
        return *q;
    }
    q * UnitQuaternion::from_axis_angle(&Unit::new_unchecked(angle / n), n)
}

/// Magnetometer heading gate (6.1): the field magnitude must be within the
/// relative tolerance of the local field.
#[inline]
pub fn field_passes_gate(mag: &Vector3<f64>, local_field: f64, tolerance: f64) -> bool {
    ((mag.norm() - local_field) / local_field).abs() <= tolerance
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use proptest::prelude::*;

    fn arb_quat() -> impl Strategy<Value = UnitQuaternion<f64>> {
        (-3.1f64..3.1, -1.5f64..1.5, -3.1f64..3.1)
            .prop_map(|(r, p, y)| UnitQuaternion::from_euler_angles(r, p, y))
    }

    /// The wrap before its in-range shortcut: the same bits for every angle.
    fn wrap_pi_by_remainder(a: f64) -> f64 {
        let w = (a + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI;
        if w <= -std::f64::consts::PI { w + std::f64::consts::TAU } else { w }
    }

    #[test]
    fn wrap_pi_edges_keep_their_bits() {
        use std::f64::consts::{PI, TAU};
        for a in [
            0.0,
            -0.0,
            PI,
            -PI,
            TAU,
            -TAU,
            PI - 1e-16,
            -PI + 1e-16,
            1e-300,
            -1e-300,
            3.0 * PI,
            -3.0 * PI,
            1e6,
            -1e6,
            f64::MAX,
            f64::NAN,
            f64::INFINITY,
            f64::MIN_POSITIVE,
            f64::EPSILON,
            PI.next_up(),
            (-PI).next_down(),
            (TAU - PI).next_down(),
        ] {
            assert_eq!(wrap_pi(a).to_bits(), wrap_pi_by_remainder(a).to_bits(), "{a:e}");
        }
    }

    proptest! {
        #[test]
        fn wrap_pi_is_the_remainder_bit_for_bit(a in -20.0f64..20.0, tiny in -1e-12f64..1e-12) {
            prop_assert_eq!(wrap_pi(a).to_bits(), wrap_pi_by_remainder(a).to_bits());
            prop_assert_eq!(wrap_pi(tiny).to_bits(), wrap_pi_by_remainder(tiny).to_bits());
            let w = wrap_pi(a);
            prop_assert!(w > -std::f64::consts::PI && w <= std::f64::consts::PI);
        }

        #[test]
        fn tilt_takes_gravity_to_up(q in arb_quat(), scale in 0.5f64..2.0) {
            // a unit at attitude q measures the Up specific force rotated into the body
            let acc_body = q.inverse() * Vector3::z() * scale;
            let t = tilt_from_accel(&acc_body);
            prop_assert!(((t * acc_body).normalize() - Vector3::z()).norm() < 1e-9);
        }

        #[test]
        fn derotation_recovers_attitude_up_to_yaw(q in arb_quat()) {
            let acc_body = q.inverse() * Vector3::z();
            let est = attitude_from_accel_keep_yaw(&acc_body, yaw_of(&q));
            prop_assume!(!x_axis_vertical(&q, 5.0));
            prop_assert!(est.angle_to(&q) < 1e-7, "angle {}", est.angle_to(&q));
        }

        #[test]
        fn remove_yaw_equals_the_rotation_by_minus_the_yaw(q in arb_quat(), flip in any::<bool>()) {
            // also about ψ = ±π, where the first half-angle form cancels
            let q = if flip { UnitQuaternion::from_axis_angle(&Vector3::z_axis(), std::f64::consts::PI) * q } else { q };
            let want = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), -yaw_of(&q)) * q;
            let got = remove_yaw(&q);
            prop_assert!(got.angle_to(&want) < 1e-12, "{got} vs {want}");
            prop_assert!((got.norm() - 1.0).abs() < 1e-14);
        }

        #[test]
        fn remove_yaw_leaves_zero_yaw_and_same_tilt(q in arb_quat()) {
            prop_assume!(!x_axis_vertical(&q, 5.0));
            let f = remove_yaw(&q);
            prop_assert!(yaw_of(&f).abs() < 1e-9);
            // tilt (where Up points in the body) is unchanged
            let up_q = q.inverse() * Vector3::z();
            let up_f = f.inverse() * Vector3::z();
            prop_assert!((up_q - up_f).norm() < 1e-9);
        }

        #[test]
        fn mag_heading_recovers_yaw(q in arb_quat(), decl in -0.3f64..0.3) {
            prop_assume!(!x_axis_vertical(&q, 5.0));
            // Earth field in ENU at Brno: inclination 65.4°, magnetic north rotated east by decl
            let incl = 65.4184f64.to_radians();
            let az = decl;
            let f_enu = Vector3::new(incl.cos() * az.sin(), incl.cos() * az.cos(), -incl.sin()) * 48.9;
            let mag_body = q.inverse() * f_enu;
            let flat = remove_yaw(&q);
            let yaw = yaw_from_mag(&flat, &mag_body, decl).unwrap();
            prop_assert!(wrap_pi(yaw - yaw_of(&q)).abs() < 1e-9, "{} vs {}", yaw, yaw_of(&q));
        }

        #[test]
        fn gyro_integration_composes(q in arb_quat(), wx in -5.0f64..5.0, wy in -5.0f64..5.0, wz in -5.0f64..5.0) {
            let w = Vector3::new(wx, wy, wz);
            let once = integrate_gyro(&q, &w, 0.2);
            let twice = integrate_gyro(&integrate_gyro(&q, &w, 0.1), &w, 0.1);
            prop_assert!(once.angle_to(&twice) < 1e-12);
            prop_assert!((once.norm() - 1.0).abs() < 1e-12);
        }

        #[test]
        fn correct_tilt_is_exact_for_gravity(q in arb_quat(), e in arb_quat()) {
            let acc_body = q.inverse() * Vector3::z();
            let c = correct_tilt(&e, &acc_body);
            prop_assert!(((c * acc_body) - Vector3::z()).norm() < 1e-9);
        }
    }

    #[test]
    fn yaw_rotation_about_body_z_when_level() {
        // level unit turning left (positive z rate) increases ENU yaw
        let q = integrate_gyro(&UnitQuaternion::identity(), &Vector3::new(0.0, 0.0, FRAC_PI_2), 1.0);
        assert_relative_eq!(yaw_of(&q), FRAC_PI_2, epsilon = 1e-12);
        assert_relative_eq!(azimuth_from_yaw(yaw_of(&q)), 0.0, epsilon = 1e-12);
        assert_relative_eq!(azimuth_from_yaw(0.0), FRAC_PI_2, epsilon = 1e-12);
    }

    #[test]
    fn upside_down_and_degenerate_inputs() {
        let t = tilt_from_accel(&Vector3::new(0.0, 0.0, -1.0));
        assert!(((t * Vector3::new(0.0, 0.0, -1.0)) - Vector3::z()).norm() < 1e-12);
        assert_eq!(tilt_from_accel(&Vector3::zeros()), UnitQuaternion::identity());
        assert_eq!(tilt_from_accel(&Vector3::new(f64::NAN, 0.0, 1.0)), UnitQuaternion::identity());
    }

    #[test]
    fn field_gate_is_relative() {
        let m = Vector3::new(0.0, 20.3, -44.5);
        assert!(field_passes_gate(&m, 48.9, 0.08));
        assert!(!field_passes_gate(&(m * 1.1), 48.9, 0.08));
    }

    #[test]
    fn x_axis_pointing_up_is_singular() {
        let q = UnitQuaternion::from_axis_angle(&Vector3::y_axis(), -FRAC_PI_2);
        assert!(((q * Vector3::x()) - Vector3::z()).norm() < 1e-12);
        assert!(x_axis_vertical(&q, 10.0));
        assert!(!x_axis_vertical(&UnitQuaternion::identity(), 10.0));
    }
}
