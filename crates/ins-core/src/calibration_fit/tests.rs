//! Tests on synthetic data with known offsets, scales, misalignment, hard and
//! soft iron, on the thesis' B.3 constants, and of the refusals.

use super::*;
use nalgebra::{Matrix3, UnitQuaternion, Vector3};

/// Small deterministic generator (xorshift64*), uniform and roughly normal.
struct Rng(u64);
impl Rng {
    fn uniform(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64
    }
    fn normal(&mut self) -> f64 {
        (0..12).map(|_| self.uniform()).sum::<f64>() - 6.0
    }
    fn rotation(&mut self) -> UnitQuaternion<f64> {
        let q = nalgebra::Quaternion::new(self.normal(), self.normal(), self.normal(), self.normal());
        UnitQuaternion::from_quaternion(q)
    }
}

/// Earth field at Brno (Table 4.1), µT, ENU.
fn field() -> Vector3<f64> {
    Vector3::new(1.4554, 20.2887, -44.4661)
}

fn soft_iron() -> Matrix3<f64> {
    Matrix3::new(1.10, 0.05, -0.03, 0.05, 0.92, 0.04, -0.03, 0.04, 1.03)
}

fn hard_iron() -> Vector3<f64> {
    Vector3::new(12.0, -7.5, 30.0)
}

#[test]
fn ellipsoid_fit_recovers_hard_and_soft_iron() {
    let mut rng = Rng(7);
    let s = soft_iron();
    let pts: Vec<Vector3<f64>> = (0..2000)
        .map(|_| {
            let q = rng.rotation();
            let noise = Vector3::new(rng.normal(), rng.normal(), rng.normal()) * 0.1;
            s * (q.inverse() * field()) + hard_iron() + noise
        })
        .collect();
    let f = field().norm();
    let fit = ellipsoid_fit(&pts, f, EllipsoidModel::Full, "mag").unwrap();
    // tolerance: hard iron within 0.1 µT, soft iron inverse within 0.5 %
    assert!((fit.correction.offset - hard_iron()).norm() < 0.1, "{}", fit.correction.offset);
    let inv = s.try_inverse().unwrap();
    assert!((fit.correction.matrix - inv).norm() < 0.005 * inv.norm(), "{}", fit.correction.matrix);
    assert!(fit.residual_rms < 0.15, "{}", fit.residual_rms);
    let before = magnitude_stats(pts.iter().copied()).unwrap();
    let after = magnitude_stats(pts.iter().map(|p| fit.correction.apply(p))).unwrap();
    assert!(after[1] < 0.05 * before[1], "{before:?} {after:?}");
    assert!((after[0] - f).abs() < 0.05);
    // min/max is worse with soft iron but still brings the field to the scale
    let (_, mm) = minmax_fit(&pts, f, "mag").unwrap();
    assert!(mm.residual_rms > 3.0 * fit.residual_rms);
    assert!(coverage(pts.iter().map(|p| fit.correction.apply(p))) > 0.99);
}

/// Still poses of a sensor with bias, per-axis scale and symmetric misalignment.
fn acc_truth() -> (Vector3<f64>, Matrix3<f64>) {
    let b = Vector3::new(0.021, -0.015, 0.034);
    let k = Matrix3::new(1.02, 0.006, -0.004, 0.006, 0.985, 0.008, -0.004, 0.008, 1.011);
    (b, k)
}

fn pose_samples(rng: &mut Rng, poses: usize, noise_g: f64) -> Vec<FitSample> {
    let (b, k) = acc_truth();
    let mut out = Vec::new();
    let mut t = 0.0;
    for p in 0..poses {
        // spread the poses: a golden-spiral set of gravity directions
        let z = 1.0 - 2.0 * (p as f64 + 0.5) / poses as f64;
        let phi = p as f64 * 2.399_963;
        let r = (1.0 - z * z).sqrt();
        let down = Vector3::new(r * phi.cos(), r * phi.sin(), z);
        for _ in 0..100 {
            let n = Vector3::new(rng.normal(), rng.normal(), rng.normal()) * noise_g;
            out.push(FitSample {
                t,
                gyr: Vector3::new(0.3, -0.2, 0.1)
                    + Vector3::new(rng.normal(), rng.normal(), rng.normal()) * 0.05,
                acc: k * down + b + n,
                mag: None,
            });
            t += 0.01;
        }
        // turning to the next pose
        for j in 0..50 {
            out.push(FitSample {
                t,
                gyr: Vector3::new(60.0, 20.0, 0.0),
                acc: Vector3::new(0.3 * f64::from(j).sin(), 0.5, 0.8)
                    + Vector3::new(rng.normal(), rng.normal(), rng.normal()) * 0.01,
                mag: None,
            });
            t += 0.01;
        }
    }
    out
}

#[test]
fn sphere_fit_over_still_poses_recovers_offset_scale_and_misalignment() {
    let mut rng = Rng(11);
    let samples = pose_samples(&mut rng, 24, 0.002);
    let est = estimate(&samples, &EstimateOptions::default());
    let acc = est.acc.unwrap();
    assert_eq!(acc.poses, 24);
    assert_eq!(acc.model, EllipsoidModel::Full);
    let fit = acc.sphere.unwrap();
    let (b, k) = acc_truth();
    // tolerance: offset within 1 mg, correction matrix within 0.2 % of K⁻¹
    assert!((fit.correction.offset - b).norm() < 1e-3, "{}", fit.correction.offset);
    let kinv = k.try_inverse().unwrap();
    assert!((fit.correction.matrix - kinv).amax() < 2e-3, "{}", fit.correction.matrix);
    assert!(fit.residual_rms < 1e-3);
    assert!(fit.residual_rms < acc.minmax_fit.residual_rms);
    // gyro bias from the still periods
    let g = est.gyro.unwrap();
    assert!((g.bias_dps - Vector3::new(0.3, -0.2, 0.1)).norm() < 0.01, "{}", g.bias_dps);
    assert!((g.std_dps - Vector3::repeat(0.05)).amax() < 0.01, "{}", g.std_dps);
    assert!(est.mag.is_none());
}

#[test]
fn six_poses_give_offset_and_scale_only() {
    let mut rng = Rng(3);
    let (b, _) = acc_truth();
    let scale = Vector3::new(1.02, 0.985, 1.011);
    let mut samples = Vec::new();
    let mut t = 0.0;
    for axis in 0..3 {
        for sign in [-1.0, 1.0] {
            let mut down = Vector3::zeros();
            down[axis] = sign;
            for _ in 0..80 {
                let n = Vector3::new(rng.normal(), rng.normal(), rng.normal()) * 0.001;
                samples.push(FitSample {
                    t,
                    gyr: Vector3::zeros(),
                    acc: scale.component_mul(&down) + b + n,
                    mag: None,
                });
                t += 0.01;
            }
            samples.push(FitSample { t, gyr: Vector3::repeat(90.0), acc: Vector3::zeros(), mag: None });
            t += 0.01;
        }
    }
    let acc = estimate(&samples, &EstimateOptions::default()).acc.unwrap();
    assert_eq!((acc.poses, acc.model), (6, EllipsoidModel::AxisAligned));
    let fit = acc.sphere.unwrap();
    assert!((fit.correction.offset - b).norm() < 1e-3);
    let want = Matrix3::from_diagonal(&scale.map(|s| 1.0 / s));
    assert!((fit.correction.matrix - want).amax() < 2e-3, "{}", fit.correction.matrix);
    // with six axis poses the thesis' min/max is the same calibration
    assert!((acc.minmax.offset() - b).norm() < 1e-3);
}

#[test]
fn thesis_b3_constants_reproduce_its_scaling() {
    // B.3 (Tomanova): magMin/magMax in G, MagLocal = 489.151 mG; the unit turned
    // through the six axis poses reads exactly these extremes.
    let lo = Vector3::new(-65.0, -64.0, 22.0);
    let hi = Vector3::new(32.5, 32.0, 115.0);
    let mut pts = Vec::new();
    for axis in 0..3 {
        for ext in [lo, hi] {
            let mut p = (lo + hi) / 2.0;
            p[axis] = ext[axis];
            pts.push(p);
        }
    }
    let (mm, fit) = minmax_fit(&pts, 48.9151, "mag").unwrap();
    assert!((mm.offset() - Vector3::new(-16.25, -16.0, 68.5)).norm() < 1e-9);
    assert!(fit.residual_max < 1e-9, "every pose scales to MagLocal");
    assert!((fit.correction.apply(&hi) - Vector3::repeat(48.9151)).norm() < 1e-9);
    // 7.2.1 accelerometer constants: an axis at its max reads 1 g
    let amin = Vector3::new(-1.0055485, -0.9946478, -0.9949894);
    let amax = Vector3::new(1.0008940, 1.0017908, 1.0239429);
    let (acc, _) = minmax_fit(&[amin, amax], 1.0, "acc").unwrap();
    let a = Affine::from_minmax(&acc);
    assert!((a.apply(&amax) - Vector3::repeat(1.0)).norm() < 1e-12);
    assert!((a.apply(&amin) + Vector3::repeat(1.0)).norm() < 1e-12);
}

#[test]
fn refuses_too_few_poses() {
    let mut rng = Rng(5);
    let samples = pose_samples(&mut rng, 4, 0.001);
    let err = estimate(&samples, &EstimateOptions::default()).acc.unwrap_err();
    assert_eq!(err, FitError::TooFew { what: "accelerometer still poses", got: 4, need: 6 });
    assert!(err.to_string().contains("4 usable, at least 6 needed"));
    assert!(matches!(
        ellipsoid_fit(&[Vector3::x(); 5], 1.0, EllipsoidModel::Full, "m"),
        Err(FitError::TooFew { need: 9, .. })
    ));
}

#[test]
fn refuses_motion_during_still_poses() {
    let mut rng = Rng(9);
    // a "still" pose that is shaken translationally: acceleration spread of 0.1 g
    let samples = pose_samples(&mut rng, 10, 0.1);
    let err = estimate(&samples, &EstimateOptions::default()).acc.unwrap_err();
    assert!(matches!(err, FitError::MotionInPoses { moving: 10, total: 10, .. }), "{err}");
}

#[test]
fn refuses_saturated_samples() {
    let mut rng = Rng(13);
    let mut samples = pose_samples(&mut rng, 12, 0.001);
    for s in samples.iter_mut().step_by(50) {
        s.acc.x = 2.0; // clipped at the ±2 g range
    }
    let err = estimate(&samples, &EstimateOptions::default()).acc.unwrap_err();
    assert!(matches!(err, FitError::Saturated { sensor: "accelerometer", axis: 0, .. }), "{err}");
}

#[test]
fn refuses_a_magnetometer_turned_about_one_axis_only() {
    // rotating only about the vertical gives a circle: no ellipsoid
    let mut rng = Rng(17);
    let pts: Vec<Vector3<f64>> = (0..500)
        .map(|k| {
            let q = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), f64::from(k) * 0.05);
            q.inverse() * field()
                + hard_iron()
                + Vector3::new(rng.normal(), rng.normal(), rng.normal()) * 0.05
        })
        .collect();
    let err = ellipsoid_fit(&pts, 48.9, EllipsoidModel::Full, "magnetometer ellipsoid").unwrap_err();
    assert!(matches!(err, FitError::Degenerate { .. }), "{err}");
}

#[test]
fn refuses_a_magnetometer_that_was_not_turned() {
    // a board lying still: some sphere fits any noise cluster (its centre
    // anywhere, the directions about it spread); the estimate must refuse
    let mut rng = Rng(23);
    let samples: Vec<FitSample> = (0..500)
        .map(|k| FitSample {
            t: f64::from(k) * 0.01,
            gyr: Vector3::new(rng.normal(), rng.normal(), rng.normal()) * 0.1,
            acc: Vector3::z() + Vector3::new(rng.normal(), rng.normal(), rng.normal()) * 1e-3,
            mag: Some(field() + hard_iron() + Vector3::new(rng.normal(), rng.normal(), rng.normal()) * 0.3),
        })
        .collect();
    let est = estimate(&samples, &EstimateOptions::default());
    let err = est.mag.unwrap().unwrap_err();
    assert!(err.to_string().contains("barely changed"), "{err}");
}

#[test]
fn coverage_counts_direction_bins() {
    assert_eq!(bins().len(), 26);
    assert_eq!(coverage([Vector3::x(), -Vector3::x(), Vector3::new(1.0, 1.0, 1.0)]), 3.0 / 26.0);
    assert_eq!(coverage(bins()), 1.0);
    assert_eq!(coverage([Vector3::zeros()]), 0.0);
}

#[test]
fn a_recording_that_never_turns_over_gets_fewer_parameters() {
    // only tilts up to 60° (like fusion_sensor_data.csv): the coverage limits the
    // model, and the hard iron is still recovered
    let mut rng = Rng(21);
    let samples: Vec<FitSample> = (0..3000)
        .map(|k| {
            let tilt = UnitQuaternion::from_axis_angle(&Vector3::x_axis(), (rng.uniform() - 0.5) * 2.0);
            let yaw =
                UnitQuaternion::from_axis_angle(&Vector3::z_axis(), rng.uniform() * std::f64::consts::TAU);
            let q = yaw * tilt;
            let noise = Vector3::new(rng.normal(), rng.normal(), rng.normal()) * 0.1;
            FitSample {
                t: f64::from(k) * 0.01,
                gyr: Vector3::repeat(50.0),
                acc: q.inverse() * Vector3::z(),
                mag: Some(q.inverse() * field() + hard_iron() + noise),
            }
        })
        .collect();
    let opt = EstimateOptions { local_field_ut: field().norm(), ..EstimateOptions::default() };
    let mag = estimate(&samples, &opt).mag.unwrap().unwrap();
    assert!(mag.coverage < opt.full_mag_coverage, "{}", mag.coverage);
    assert_ne!(mag.model, EllipsoidModel::Full);
    assert!(
        (mag.ellipsoid.correction.offset - hard_iron()).norm() < 0.5,
        "{}",
        mag.ellipsoid.correction.offset
    );
    assert!(mag.ellipsoid_field[1] < 0.2 && mag.ellipsoid_field[1] < mag.raw_field[1]);
}

/// End to end on the simulator: the `tumble` scenario with datasheet-sized
/// errors (offsets, scales, misalignment, hard and soft iron drawn per seed);
/// the estimate must undo what was drawn. The accelerometer sphere fit only
/// determines `W = R·M⁻¹` up to a rotation `R`, so the invariant `WᵀW` is
/// compared with `M⁻ᵀM⁻¹`; the same for the magnetometer, scaled to the field.
#[test]
fn recovers_the_simulated_sensor_errors_of_the_tumble_scenario() {
    use crate::sim::{Scenario, SensorErrors, SimConfig, Simulator};
    for seed in [1, 2] {
        let sim = Simulator::new(
            SimConfig::new(Scenario::Tumble).with_seed(seed).with_errors(SensorErrors::datasheet()),
        )
        .unwrap();
        let [acc, gyr, mag] = sim.sensors().map(Clone::clone);
        let g = sim.gravity_g();
        let units = sim.config().units;
        let samples: Vec<FitSample> = sim
            .map(|s| {
                let p = units.to_sample(&s.raw, f64::from(s.raw.millis.unwrap_or(0)) * 1e-3);
                FitSample::aligned(&p, &crate::units::AxisMap::IDENTITY)
            })
            .collect();
        let opt = EstimateOptions {
            local_field_ut: crate::sim::sensors::FIELD_TOTAL_NT * 1e-3,
            ..Default::default()
        };
        let est = estimate(&samples, &opt);
        let p = progress(&est, &samples, &opt);
        assert!(p.ready, "seed {seed}: {p:?}");
        assert!(p.gravity_missing.is_empty(), "seed {seed}: {:?}", p.gravity_missing);

        let a = est.acc.as_ref().unwrap();
        assert_eq!(a.model, EllipsoidModel::Full);
        assert!(a.poses >= 24, "seed {seed}: {} poses", a.poses);
        let s = a.sphere.unwrap();
        // drawn offset (turn-on bias plus the current drift) within 2 mg
        let off_err = (s.correction.offset - (acc.bias + acc.drift)).norm();
        assert!(
            off_err < 2e-3,
            "seed {seed}: acc offset off by {off_err} g ({} vs {})",
            s.correction.offset,
            acc.bias
        );
        // fitted to 1 g, the truth is local gravity g: W ≈ R·M⁻¹·g
        let m_inv = acc.matrix.try_inverse().unwrap() * g;
        let w = s.correction.matrix;
        let gram = (w.transpose() * w - m_inv.transpose() * m_inv).amax();
        assert!(gram < 2e-3, "seed {seed}: acc WᵀW off by {gram}");
        assert!(s.residual_rms < 2e-3, "seed {seed}: residual {} g", s.residual_rms);

        let m = est.mag.as_ref().unwrap().as_ref().unwrap();
        assert_eq!(m.model, EllipsoidModel::Full, "seed {seed}: coverage {}", m.coverage);
        let hard = (m.ellipsoid.correction.offset - (mag.bias + mag.drift)).norm();
        assert!(hard < 0.5, "seed {seed}: hard iron off by {hard} µT");
        let m_inv = mag.matrix.try_inverse().unwrap();
        let w = m.ellipsoid.correction.matrix;
        let gram = (w.transpose() * w - m_inv.transpose() * m_inv).amax();
        assert!(gram < 5e-3, "seed {seed}: soft iron WᵀW off by {gram}");
        assert!(m.ellipsoid_field[1] < 0.3 * m.raw_field[1], "seed {seed}: |B| std {:?}", m.ellipsoid_field);

        // gyroscope bias from the still poses, against the drawn turn-on bias
        // plus the drift at the end: the Gauss–Markov drift (σ, τ = 60 s)
        // wanders during the 110 s, so the run's mean differs from its end by
        // up to about 3σ
        let tol = 3.0 * SensorErrors::datasheet().gyr.instability_sigma + 0.02;
        let gb = est.gyro.unwrap().bias_dps - (gyr.bias + gyr.drift);
        assert!(gb.amax() < tol, "seed {seed}: gyro bias off by {gb} (allowed {tol} deg/s)");
    }
}
