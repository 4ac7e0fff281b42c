//! Engine tests on synthetic recordings whose truth is known by construction.

use super::*;
use crate::config::Profile;
use std::f64::consts::FRAC_PI_2;

/// Small deterministic noise source (xorshift), so tests need no rand crate.
struct Noise(u64);
impl Noise {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    }
    fn vec(&mut self, amp: f64) -> Vector3<f64> {
        Vector3::new(self.next(), self.next(), self.next()) * amp
    }
}

fn still_sample(t: f64, bias: Vector3<f64>, noise: &mut Noise, q: &UnitQuaternion<f64>) -> Sample {
    Sample {
        time_s: t,
        gyr_dps: bias + noise.vec(0.05),
        acc_g: q.inverse() * Vector3::z() + noise.vec(0.002),
        mag_ut: None,
        button: None,
    }
}

/// `seconds` of a unit still on the table at 86 Hz, tilted by the Euler
/// angles (0.1, −0.05, 0.7) rad, gyro bias `bias` (deg/s), noise seed `seed`.
fn still_recording(seconds: usize, bias: Vector3<f64>, seed: u64) -> Vec<Sample> {
    let q = UnitQuaternion::from_euler_angles(0.1, -0.05, 0.7);
    let mut noise = Noise(seed);
    (0..86 * seconds).map(|k| still_sample(k as f64 / 86.0, bias, &mut noise, &q)).collect()
}

fn cfg(mode: Mode) -> Config {
    Config { mode, ..Config::default() }
}

#[test]
fn still_recording_stays_at_origin_and_recovers_bias() {
    let bias = Vector3::new(0.4, -0.3, 0.25);
    let q = UnitQuaternion::from_euler_angles(0.1, -0.05, 0.7);
    let samples = still_recording(120, bias, 7);

    let mut e = Engine::new(cfg(Mode::Zupt)).unwrap();
    let out = run_all(&mut e, &samples);
    assert_eq!(out.len(), samples.len(), "one output per input");
    assert!(out.iter().enumerate().all(|(i, o)| o.index == i as u64));
    let last = out.last().unwrap();
    assert!(last.position_m.norm() < 1e-3, "still on the table drifted {:?}", last.position_m);
    assert!((e.gyro_bias() - bias).norm() < 0.01, "bias {:?}", e.gyro_bias());
    // tilt is right: gravity maps to up
    assert!(((last.attitude * (q.inverse() * Vector3::z())) - Vector3::z()).norm() < 0.01);
    assert!(e.stats().still_outputs as f64 > 0.9 * samples.len() as f64);

    // the same data without zero-velocity updates drifts: the test can fail
    let mut uog = Engine::new(cfg(Mode::Uog)).unwrap();
    let drift = run_all(&mut uog, &samples).last().unwrap().position_m.norm();
    assert!(drift > 10.0 * last.position_m.norm().max(1e-4), "UOG should drift, got {drift}");
}

/// Level unit: still 3 s, accelerate along body x at +3 m/s² for 0.5 s, −3 m/s²
/// for 0.5 s (0.75 m; a gentler push changes |a| by less than SillyStatus' 0.01 g), still 2 s, then turn left 90° in place over 1 s, still 3 s,
/// then the same push again (now along North).
fn push_and_turn(rate: f64) -> (Vec<Sample>, Vector3<f64>) {
    let mut noise = Noise(99);
    let g = crate::STANDARD_GRAVITY;
    let mut samples = vec![];
    let mut t = 0.0;
    let mut yaw: f64 = 0.0;
    let dt = 1.0 / rate;
    let mut push = |samples: &mut Vec<Sample>, t: &mut f64, yaw: f64, dur: f64, ax: f64, wz: f64| {
        let n = (dur * rate).round() as usize;
        for _ in 0..n {
            let q = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw);
            let _ = q;
            samples.push(Sample {
                time_s: *t,
                gyr_dps: Vector3::new(0.0, 0.0, wz) + noise.vec(0.05),
                acc_g: Vector3::new(ax / g, 0.0, 1.0) + noise.vec(0.001),
                mag_ut: None,
                button: None,
            });
            *t += dt;
        }
    };
    push(&mut samples, &mut t, yaw, 3.0, 0.0, 0.0);
    push(&mut samples, &mut t, yaw, 0.5, 3.0, 0.0);
    push(&mut samples, &mut t, yaw, 0.5, -3.0, 0.0);
    push(&mut samples, &mut t, yaw, 2.0, 0.0, 0.0);
    push(&mut samples, &mut t, yaw, 1.0, 0.0, 90.0);
    yaw += FRAC_PI_2;
    push(&mut samples, &mut t, yaw, 3.0, 0.0, 0.0);
    push(&mut samples, &mut t, yaw, 0.5, 3.0, 0.0);
    push(&mut samples, &mut t, yaw, 0.5, -3.0, 0.0);
    push(&mut samples, &mut t, yaw, 2.0, 0.0, 0.0);
    // initial yaw is 0 (body x = East) without a magnetometer
    (samples, Vector3::new(0.75, 0.75, 0.0))
}

#[test]
fn push_and_turn_lands_where_it_should() {
    for rate in [86.0, 400.0] {
        let (samples, truth) = push_and_turn(rate);
        let mut c = cfg(Mode::Zupt);
        c.detector.profile = Profile::Handheld;
        let mut e = Engine::new(c).unwrap();
        let out = run_all(&mut e, &samples);
        let last = out.last().unwrap();
        let err = (last.position_m - truth).norm();
        // discretisation: the pushes start and stop within one sample, worth v·dt ≈ 1.5 m/s / rate each
        let tol = 2.0 * 1.5 / rate;
        assert!(err < tol, "rate {rate}: final {:?} vs {truth:?} (err {err})", last.position_m);
        assert!(last.still);
        assert!((attitude::yaw_of(&last.attitude) - FRAC_PI_2).abs() < 0.02);
        assert!(out.iter().any(|o| !o.still), "motion must be detected");
    }
}

/// The hand-held push-and-turn in mode `zupt`, without look-ahead and with a
/// look-ahead of 6 by `rule`; also the delay of the latter engine.
fn push_and_turn_with_lookahead(rule: crate::config::LookaheadRule) -> (Vec<Output>, Vec<Output>, usize) {
    let (samples, _) = push_and_turn(100.0);
    let mut c = cfg(Mode::Zupt);
    c.detector.profile = Profile::Handheld;
    c.detector.lookahead = 0;
    let no_la = run_all(&mut Engine::new(c.clone()).unwrap(), &samples);
    c.detector.lookahead = 6;
    c.detector.lookahead_rule = rule;
    let la = run_all(&mut Engine::new(c.clone()).unwrap(), &samples);
    (no_la, la, Engine::new(c).unwrap().delay())
}

#[test]
fn lookahead_keeps_the_sample_before_motion_moving() {
    let (no_la, la, _) = push_and_turn_with_lookahead(crate::config::LookaheadRule::Erode);
    assert_eq!(no_la.len(), la.len());
    let first_moving = |o: &[Output]| o.iter().position(|x| !x.still && !x.calibrating).unwrap();
    assert_eq!(first_moving(&no_la) - first_moving(&la), 6);
}

#[test]
fn lookahead_rule_open_keeps_the_end_of_a_stance_still() {
    let (no_la, open, delay) = push_and_turn_with_lookahead(crate::config::LookaheadRule::Open);
    assert_eq!(delay, 6, "the same delay as the thesis' rule");
    assert_eq!(no_la.len(), open.len());
    let first_moving = |o: &[Output]| o.iter().position(|x| !x.still && !x.calibrating).unwrap();
    // the still period before the push is longer than 7 samples: opened, it stays whole
    assert_eq!(first_moving(&no_la), first_moving(&open));
    // and no sample is still that the detector called moving
    assert!(no_la.iter().zip(&open).all(|(a, b)| a.still || !b.still));
    // a fixed value since 2026-12-25: files cannot choose the rule
    let err = Config::from_toml("[detector]\nlookahead_rule = \"open\"\n").unwrap_err().to_string();
    assert!(err.contains("`detector.lookahead_rule` is no longer a setting"), "{err}");
}

#[test]
fn thesis_modes_differ_as_table_7_1_says() {
    let (samples, _) = push_and_turn(100.0);
    let base = |m| {
        let mut c = cfg(m);
        c.detector.profile = Profile::Handheld;
        run_all(&mut Engine::new(c).unwrap(), &samples)
    };
    // SillyStatus mode never resets the velocity: an integration error carries on
    let silly = base(Mode::Sillystatus);
    let zupt = base(Mode::Zupt);
    let uog = base(Mode::Uog);
    let speed_end = |o: &[Output]| o.last().unwrap().velocity_mps.norm();
    assert_eq!(speed_end(&zupt), 0.0);
    assert!(speed_end(&uog) > speed_end(&zupt));
    // in sillystatus mode a still sample's linear acceleration is exactly zero
    let still_acc = silly.iter().filter(|o| o.silly_still && !o.calibrating).map(|o| o.acc_nav_mps2.norm());
    assert!(still_acc.fold(0.0, f64::max) < 1e-9);
    assert!(matches!(Engine::new(cfg(Mode::Ann)), Err(EngineError::ModelRequired("ann"))));
    assert!(matches!(Engine::new(cfg(Mode::AnnSillystatus)), Err(EngineError::ModelRequired(_))));
}

#[test]
fn magnetometer_sets_initial_heading_with_declination() {
    // unit level, body x pointing to azimuth 40° (true); Brno field, declination 4.21° E
    let decl = 4.21f64.to_radians();
    let az = 40f64.to_radians();
    let yaw_true = FRAC_PI_2 - az;
    let q = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw_true)
        * UnitQuaternion::from_axis_angle(&Vector3::x_axis(), 0.1);
    let incl = 65.4184f64.to_radians();
    let f_enu = Vector3::new(incl.cos() * decl.sin(), incl.cos() * decl.cos(), -incl.sin()) * 48.9;
    let mut noise = Noise(3);
    let samples: Vec<Sample> = (0..500)
        .map(|k| {
            let mut s = still_sample(k as f64 / 100.0, Vector3::zeros(), &mut noise, &q);
            s.mag_ut = Some(q.inverse() * f_enu + noise.vec(0.2));
            s
        })
        .collect();
    let out = run_all(&mut Engine::new(Config::default()).unwrap(), &samples);
    let last = out.last().unwrap();
    assert!(last.mag_heading_used);
    let az_est = attitude::azimuth_from_yaw(attitude::yaw_of(&last.attitude));
    assert!((az_est - az).abs() < 0.02, "azimuth {} vs {}", az_est.to_degrees(), az.to_degrees());

    // a disturbed field fails the gate: heading stays at the gyro's
    let disturbed: Vec<Sample> =
        samples.iter().map(|s| Sample { mag_ut: s.mag_ut.map(|m| m * 1.3), ..*s }).collect();
    let mut e = Engine::new(Config::default()).unwrap();
    let mut c = e.config().clone();
    c.calibration.local_field_source = FieldSource::Configured;
    e = Engine::new(c).unwrap();
    let out = run_all(&mut e, &disturbed);
    assert!(!out.iter().any(|o| o.mag_heading_used));
    assert!(e.stats().mag_gate_rejections > 0);
}

#[test]
fn gaps_duplicates_and_nonfinite_samples_are_handled() {
    let q = UnitQuaternion::identity();
    let mut noise = Noise(5);
    let mut samples: Vec<Sample> =
        (0..400).map(|k| still_sample(k as f64 / 100.0, Vector3::zeros(), &mut noise, &q)).collect();
    samples[300].time_s = samples[299].time_s; // duplicate
    for s in samples.iter_mut().skip(350) {
        s.time_s += 5.0; // a 5 s gap
    }
    samples[10].acc_g.x = f64::NAN;
    let mut e = Engine::new(Config::default()).unwrap();
    let out = run_all(&mut e, &samples);
    assert_eq!(out.len(), 399);
    let st = e.stats();
    assert_eq!((st.duplicates, st.gaps, st.rejected_nonfinite), (1, 1, 1));
    assert_eq!(st.calibrations, 1, "the gap restarts calibration, which needs 2 s more data");
    assert!(out.last().unwrap().calibrating);
    let worst = out.iter().map(|o| o.position_m.norm()).fold(0.0, f64::max);
    assert!(worst < 1e-4, "still data moved {worst} m");
}

#[test]
fn out_of_range_samples_are_refused_and_clock_restarts_keep_integrating() {
    let q = UnitQuaternion::identity();
    let mut noise = Noise(6);
    let mut samples: Vec<Sample> =
        (0..600).map(|k| still_sample(k as f64 / 100.0, Vector3::zeros(), &mut noise, &q)).collect();
    samples[300].acc_g.x = 1e308; // finite, absurd
    samples[310].gyr_dps.z = -1e5;
    samples[320].acc_g.z = 1000.0; // a 1000 g row
    samples[330].mag_ut = Some(Vector3::new(0.0, 1e6, 0.0));
    // the device restarts at 4 s: its clock starts from zero again
    for (k, s) in samples.iter_mut().enumerate().skip(400) {
        s.time_s = (k - 400) as f64 / 100.0;
    }
    samples[500].time_s = 1e308; // one absurd time
    let mut e = Engine::new(Config::default()).unwrap();
    let out = run_all(&mut e, &samples);
    let st = e.stats();
    assert_eq!(st.rejected_out_of_range, 4);
    assert_eq!(st.rejected_nonfinite, 0);
    assert_eq!(out.len(), 596);
    assert_eq!(st.clock_restarts, 3, "the restart, and the absurd time's jump out and back");
    assert_eq!((st.duplicates, st.gaps, st.calibrations), (0, 0, 1));
    assert!(out.windows(2).all(|w| w[1].time_s > w[0].time_s), "the output time stays monotonic");
    let last = out.last().unwrap();
    assert!((last.time_s - 5.99).abs() < 0.02, "{}", last.time_s);
    assert!(!last.calibrating, "a restart does not restart the calibration");
    for o in &out {
        assert!(o.position_m.iter().chain(o.velocity_mps.iter()).all(|v| v.is_finite()));
    }
    let worst = out.iter().map(|o| o.position_m.norm()).fold(0.0, f64::max);
    assert!(worst < 1e-3, "still data moved {worst} m");
}

#[test]
fn recalibration_request_resets_position() {
    let (samples, _) = push_and_turn(100.0);
    let mut c = cfg(Mode::Zupt);
    c.detector.profile = Profile::Handheld;
    let mut e = Engine::new(c).unwrap();
    let mut last = None;
    for (k, s) in samples.iter().enumerate() {
        if k == 700 {
            e.request_recalibration();
        }
        if let Some(o) = e.step(s) {
            last = Some(o);
        }
    }
    while let Some(o) = e.finish() {
        last = Some(o);
    }
    let last = last.unwrap();
    assert_eq!(e.stats().calibrations, 2);
    // position was reset after the first push: only the second push (0.75 m) remains,
    // heading re-initialised to 0 (East) since there is no magnetometer, so it lands on East
    assert!((last.position_m - Vector3::new(0.75, 0.0, 0.0)).norm() < 0.02, "{:?}", last.position_m);
}

#[test]
fn full_calibration_correction_is_applied_to_acc_and_mag() {
    // a calibration file's offset + 3×3 matrix (cross-axis terms) replaces min/max
    let mut cfg = Config::default();
    let m = [[1.0, 0.1, 0.0], [0.1, 0.9, 0.0], [0.0, 0.0, 1.1]];
    cfg.calibration.acc_offset = Some([0.01, -0.02, 0.03]);
    cfg.calibration.acc_matrix = Some(m);
    cfg.calibration.mag_offset = Some([10.0, -5.0, 20.0]);
    cfg.calibration.mag_matrix = Some(m);
    let mut e = Engine::new(cfg).unwrap();
    let s = Sample {
        time_s: 0.0,
        gyr_dps: Vector3::zeros(),
        acc_g: Vector3::new(0.01, -0.02, 1.03),
        mag_ut: Some(Vector3::new(30.0, -5.0, 20.0)),
        button: None,
    };
    let _ = e.step(&s);
    let d = e.last_detector_input();
    assert!((d.acc_g - Vector3::new(0.0, 0.0, 1.1)).norm() < 1e-12, "{}", d.acc_g);
    let mag = d.mag_ut.unwrap();
    assert!((mag - Vector3::new(20.0, 2.0, 0.0)).norm() < 1e-12, "{mag}");
}

/// Of the outputs of [`strides`] between `from` and `to` (s), the share of
/// stance samples (the last 0.55 s of each stride) called still.
fn stance_still_share(out: &[Output], from: f64, to: f64) -> f64 {
    let stance: Vec<_> = out
        .iter()
        .filter(|o| o.time_s >= from && o.time_s < to && (o.time_s - 3.0).rem_euclid(1.0) >= 0.45)
        .collect();
    stance.iter().filter(|o| o.still).count() as f64 / stance.len() as f64
}

/// Level unit, still 3 s, then strides: 0.4 s of swing (a rotation about y of
/// up to 300 °/s and a half-g wobble of the specific force) and 0.6 s of stance.
fn strides(rate: f64, n: usize) -> Vec<Sample> {
    let mut noise = Noise(5);
    let dt = 1.0 / rate;
    let mut out = vec![];
    let mut t = 0.0;
    let mut phase = |out: &mut Vec<Sample>, t: &mut f64, dur: f64, swing: bool| {
        let m = (dur * rate).round() as usize;
        for k in 0..m {
            let s = (std::f64::consts::PI * k as f64 / m as f64).sin();
            let (w, a) = if swing { (300.0 * s, 0.5 * s) } else { (0.0, 0.0) };
            out.push(Sample {
                time_s: *t,
                gyr_dps: Vector3::new(0.0, w, 0.0) + noise.vec(0.05),
                acc_g: Vector3::new(a, 0.0, 1.0 + a) + noise.vec(0.002),
                mag_ut: None,
                button: None,
            });
            *t += dt;
        }
    };
    phase(&mut out, &mut t, 3.0, false);
    for _ in 0..n {
        phase(&mut out, &mut t, 0.4, true);
        phase(&mut out, &mut t, 0.6, false);
    }
    out
}

#[test]
fn window_detectors_drive_the_filter() {
    use crate::config::DetectorKind;
    let samples = strides(200.0, 5);
    let moving_truth = |o: &Output| {
        // swing samples: 0.4 s after each 1 s period start, from 3 s on
        o.time_s >= 3.0 && (o.time_s - 3.0).rem_euclid(1.0) < 0.4
    };
    // each statistic in its own units, about a quarter of its stance level
    for (kind, t_ref) in [
        (DetectorKind::Shoe, 1.0),
        (DetectorKind::Ared, 1e-7),
        (DetectorKind::Amvd, 1e-4),
        (DetectorKind::Mbgtd, 0.01),
        (DetectorKind::Adaptive, 10.0),
    ] {
        let mut c = cfg(Mode::Eskf);
        c.detector.kind = kind;
        c.detector.fallback_after_s = 0.0; // the window detector alone
        c.eskf.zupt_statistic_ref = 0.0; // fixed σ first
        let out = run_all(&mut Engine::new(c.clone()).unwrap(), &samples);
        assert_eq!(out.len(), samples.len());
        let stance_still = out.iter().filter(|o| !o.calibrating && !moving_truth(o) && o.still).count();
        let stance = out.iter().filter(|o| !o.calibrating && !moving_truth(o)).count();
        let swing_still = out.iter().filter(|o| moving_truth(o) && o.still).count();
        let swing = out.iter().filter(|o| moving_truth(o)).count();
        assert!(
            stance_still as f64 > 0.8 * stance as f64,
            "{kind:?}: {stance_still} of {stance} stance samples still"
        );
        assert!(
            (swing_still as f64) < 0.5 * swing as f64,
            "{kind:?}: {swing_still} of {swing} swing samples still"
        );
        assert!(out.iter().all(|o| o.position_m.iter().all(|v| v.is_finite())));
        // the statistic-weighted ZUPT changes the updates, and stays finite
        c.eskf.zupt_statistic_ref = t_ref;
        let weighted = run_all(&mut Engine::new(c).unwrap(), &samples);
        assert!(weighted.iter().all(|o| o.position_m.iter().all(|v| v.is_finite())));
        let (a, b) = (out.last().unwrap().velocity_mps, weighted.last().unwrap().velocity_mps);
        assert!(a.norm() < 0.05 && b.norm() < 0.05, "{kind:?}: end velocity {a:?} / {b:?}");
        assert!(
            out.iter().zip(&weighted).any(|(x, y)| (x.position_m - y.position_m).norm() > 1e-9),
            "{kind:?}: zupt_statistic_ref had no effect"
        );
    }
}

#[test]
fn adaptive_detector_takes_over_only_after_sillystatus_has_been_silent() {
    use crate::config::{DetectorKind, Profile};
    // A "run": foot limits SillyStatus cannot meet, so after the first swing
    // (3 s) it never says still again; the adaptive detector finds every stance.
    let samples = strides(200.0, 10);
    let stance_still = |c: &Config, from: f64, to: f64| {
        stance_still_share(&run_all(&mut Engine::new(c.clone()).unwrap(), &samples), from, to)
    };
    let mut c = cfg(Mode::Eskf);
    c.detector.foot.acc_limit_g = 1e-9;
    assert_eq!((c.detector.kind, c.detector.fallback_after_s), (DetectorKind::Adaptive, 1.25));
    // silent since the swing at 3 s, foot limits from ~3.1 s: the fallback
    // counts from ~4.4 s on
    let before = stance_still(&c, 3.0, 4.3);
    let after = stance_still(&c, 5.0, 13.0);
    assert!(before < 0.05, "fallback before 1.25 s of silence: {before}");
    assert!(after > 0.8, "fallback found {after} of the stances");
    // the clock starts at the switch to the foot limits: 2 s of silence on
    // the hand-held limits before the first step do not count
    let mut quiet_before = c.clone();
    quiet_before.detector.handheld.acc_limit_g = 1e-9;
    let early = stance_still(&quiet_before, 3.0, 4.3);
    assert!(early < 0.05, "silence before the first step counted: {early}");
    assert!(stance_still(&quiet_before, 5.0, 13.0) > 0.8);
    // a foot profile silent on its limits since the start-up has no switch to
    // restart the clock: its first stance falls back at once (the check above
    // can fail)
    let mut foot_from_start = quiet_before.clone();
    foot_from_start.detector.profile = Profile::Foot;
    foot_from_start.detector.foot.acc_limit_g = 1e-9;
    let at_once = stance_still(&foot_from_start, 3.0, 4.3);
    assert!(at_once > 0.5, "a foot profile silent since 1 s falls back at once: {at_once}");
    // SillyStatus alone finds none of them
    let mut alone = c.clone();
    alone.detector.kind = DetectorKind::Sillystatus;
    let none = stance_still(&alone, 6.0, 13.0);
    assert!(none < 0.05, "SillyStatus alone: {none}");
    // and a hand-held unit never falls back (SHOE is a stance detector)
    let mut hand = c.clone();
    hand.detector.profile = Profile::Handheld;
    hand.detector.handheld = hand.detector.foot;
    let hand_share = stance_still(&hand, 6.0, 13.0);
    assert!(hand_share < 0.05, "hand-held fallback: {hand_share}");
}

/// A stand-in for a trained network: −1 (still) below 50 °/s, +1 above.
struct GyroScore;

impl crate::motion::ScoreModel for GyroScore {
    fn push(&mut self, sample: &Sample) -> f64 {
        if sample.gyr_dps.norm() < 50.0 { -1.0 } else { 1.0 }
    }

    fn reset(&mut self) {}
}

fn gyro_network() -> crate::motion::NetworkDetector {
    // an LKF that passes the raw score through
    let kf = crate::config::KalmanConstants { p0: 1.0, q: 1e9, r: 1e-9 };
    crate::motion::NetworkDetector::new(Box::new(GyroScore), kf, 0.0)
}

#[test]
fn ann_fallback_hands_over_to_the_network_as_to_a_window_detector() {
    use crate::config::{EskfDetector, Profile};
    // the run of `adaptive_detector_takes_over_only_after_sillystatus_has_been_silent`:
    // SillyStatus' foot limits are never met after the first swing (3 s)
    let samples = strides(200.0, 10);
    let stance_still = |c: &Config, from: f64, to: f64| {
        stance_still_share(
            &run_all(&mut Engine::with_network(c.clone(), gyro_network()).unwrap(), &samples),
            from,
            to,
        )
    };
    let mut c = cfg(Mode::Eskf);
    c.eskf.detector = EskfDetector::AnnFallback;
    assert!(c.needs_model());
    assert!(matches!(Engine::new(c.clone()), Err(EngineError::ModelRequired(_))));
    c.detector.foot.acc_limit_g = 1e-9;
    // the network counts only after 1.25 s without a SillyStatus still
    let before = stance_still(&c, 3.0, 4.3);
    let after = stance_still(&c, 5.0, 13.0);
    assert!(before < 0.05, "network before 1.25 s of silence: {before}");
    assert!(after > 0.8, "network found {after} of the stances");
    // a shorter clock hands over sooner
    let mut soon = c.clone();
    soon.detector.fallback_after_s = 0.3;
    assert!(stance_still(&soon, 3.5, 4.3) > 0.8);
    // no clock: the network alone, like `eskf.detector = "ann"`
    let mut alone = c.clone();
    alone.detector.fallback_after_s = 0.0;
    let mut ann = c.clone();
    ann.eskf.detector = EskfDetector::Ann;
    let still = |c: &Config| -> Vec<bool> {
        run_all(&mut Engine::with_network(c.clone(), gyro_network()).unwrap(), &samples)
            .iter()
            .map(|o| o.still)
            .collect()
    };
    assert_eq!(still(&alone), still(&ann));
    // and a hand-held unit never falls back
    let mut hand = c.clone();
    hand.detector.profile = Profile::Handheld;
    hand.detector.handheld = hand.detector.foot;
    let hand_share = stance_still(&hand, 6.0, 13.0);
    assert!(hand_share < 0.05, "hand-held fallback: {hand_share}");
}

#[test]
fn smoother_leaves_the_causal_output_alone_and_follows_it_row_for_row() {
    let (samples, _) = push_and_turn(100.0);
    let mut c = cfg(Mode::Eskf);
    c.detector.profile = Profile::Handheld;
    let causal = run_all(&mut Engine::new(c.clone()).unwrap(), &samples);
    c.eskf.smoother.enabled = true;
    let mut e = Engine::new(c).unwrap();
    assert!(e.smoothing());
    let (out, smoothed) = run_all_smoothed(&mut e, &samples);
    assert_eq!(out, causal, "the smoother must not change the causal output");
    assert_eq!(smoothed.len(), out.len());
    assert!(smoothed.iter().zip(&out).all(|(s, o)| s.index == o.index && s.still == o.still));
    let stats = e.smoother_stats().unwrap();
    assert!(stats.strides >= 3, "{stats:?}");
    assert!(smoothed.iter().zip(&out).any(|(s, o)| (s.position_m - o.position_m).norm() > 1e-6));
    // still and calibrating samples pass through; the end is where the filter ends
    assert!(smoothed.iter().zip(&out).filter(|(_, o)| o.calibrating).all(|(s, o)| s == o));
    assert_eq!(smoothed.last(), out.last());

    // without the filter there is nothing to smooth: the two streams agree
    let mut z = cfg(Mode::Zupt);
    z.eskf.smoother.enabled = true;
    let (out, smoothed) = run_all_smoothed(&mut Engine::new(z).unwrap(), &samples);
    assert_eq!(out, smoothed);
}

/// Still 0.6 s with a gyro bias, then a turn about z at 30 °/s: the start-up
/// window (1 s in the `eskf` mode) is cut short by the turn.
fn short_start(bias: Vector3<f64>) -> Vec<Sample> {
    let mut noise = Noise(3);
    let q = UnitQuaternion::identity();
    (0..300)
        .map(|k| {
            let t = k as f64 / 100.0;
            let mut s = still_sample(t, bias, &mut noise, &q);
            if t >= 0.6 {
                s.gyr_dps.z += 30.0;
            }
            s
        })
        .collect()
}

#[test]
fn startup_gyro_bias_comes_only_from_the_windows_chosen() {
    use crate::config::StartupBias;
    let bias = Vector3::new(0.3, -0.2, 0.5);
    let run = |which: StartupBias, samples: &[Sample]| {
        let mut c = cfg(Mode::Eskf);
        c.calibration.startup_gyro_bias = which;
        let mut e = Engine::new(c).unwrap();
        run_all(&mut e, samples);
        e.gyro_bias()
    };
    // cut short by motion: only `any-window` takes its mean
    let short = short_start(bias);
    assert!((run(StartupBias::AnyWindow, &short) - bias).norm() < 0.05);
    assert_eq!(run(StartupBias::FullWindow, &short), Vector3::zeros());
    assert_eq!(run(StartupBias::Zero, &short), Vector3::zeros());
    // a full window: `full-window` takes it too, `zero` never
    let mut noise = Noise(5);
    let still: Vec<Sample> = (0..300)
        .map(|k| still_sample(k as f64 / 100.0, bias, &mut noise, &UnitQuaternion::identity()))
        .collect();
    assert!((run(StartupBias::FullWindow, &still) - bias).norm() < 0.05);
    assert!((run(StartupBias::AnyWindow, &still) - bias).norm() < 0.05);
    assert_eq!(run(StartupBias::Zero, &still), Vector3::zeros());
}

#[test]
fn external_still_labels_replace_the_detector() {
    // strides: the labels say "moving" throughout, so the filter gets no
    // zero-velocity update and drifts; with the detector's own decisions it
    // does not, and labels equal to the detector's decisions reproduce its run
    let samples = strides(100.0, 6);
    let c = cfg(Mode::Eskf);
    let mut e = Engine::new(c.clone()).unwrap();
    let own = run_all(&mut e, &samples);
    let labels: Vec<Option<bool>> = own.iter().map(|o| Some(o.still)).collect();
    let mut e = Engine::new(c.clone()).unwrap();
    let same = run_all_with_still(&mut e, samples.iter().zip(labels.iter().copied()));
    assert_eq!(own.len(), same.len());
    for (a, b) in own.iter().zip(&same) {
        assert_eq!(a.still, b.still);
    }
    let end = |o: &[Output]| o.last().unwrap().position_m;
    // the look-ahead is not applied to given labels, so the runs differ a little
    assert!((end(&own) - end(&same)).norm() < 0.05, "{:?} vs {:?}", end(&own), end(&same));
    let mut e = Engine::new(c).unwrap();
    let moving = run_all_with_still(&mut e, samples.iter().map(|s| (s, Some(false))));
    assert!(moving.iter().filter(|o| !o.calibrating).all(|o| !o.still));
    assert!(
        (end(&moving) - end(&own)).norm() > 10.0 * (end(&own) - end(&same)).norm().max(1e-3),
        "no updates should drift: {:?} vs {:?}",
        end(&moving),
        end(&own)
    );
}

#[test]
fn gyro_lowpass_zaru_and_sillystatus_keep_a_turn_that_starts_while_still() {
    // level unit at 100 Hz: 2 s still, a 30° turn about z at 30 °/s whose first
    // 0.3 s are labelled still (a heel strike called still), then 2 s still.
    // The low-pass withholds part of the turn while the label says still and
    // drops it when the label says moving; with the low-passed rate only for
    // the ZARU the propagation integrates the whole turn.
    let rate = 100.0;
    let turn_s = 1.0;
    let samples: Vec<(Sample, bool)> = (0..(5.0 * rate) as usize)
        .map(|k| {
            let t = k as f64 / rate;
            let turning = t >= 2.0 && t < 2.0 + turn_s;
            let still = t < 2.3 || t >= 2.0 + turn_s;
            let gz = if turning { 30.0 } else { 0.0 };
            let s = Sample {
                time_s: t,
                gyr_dps: Vector3::new(0.0, 0.0, gz),
                acc_g: Vector3::z(),
                mag_ut: None,
                button: None,
            };
            (s, still)
        })
        .collect();
    let turned = |lp: EskfGyroLowpass| {
        let mut c = cfg(Mode::Eskf);
        c.eskf.gyro_lowpass = lp;
        let mut e = Engine::new(c).unwrap();
        let out = run_all_with_still(&mut e, samples.iter().map(|(s, l)| (s, Some(*l))));
        let yaw = |o: &Output| attitude::yaw_of(&o.attitude).to_degrees();
        let first = out.iter().find(|o| !o.calibrating).unwrap();
        yaw(out.last().unwrap()) - yaw(first)
    };
    let zaru = turned(EskfGyroLowpass::Zaru);
    let all = turned(EskfGyroLowpass::All);
    // SillyStatus calls 30 °/s moving: the labelled-still turn is integrated raw
    let silly = turned(EskfGyroLowpass::Sillystatus);
    assert!((zaru - 30.0).abs() < 0.05, "zaru: turned {zaru}°");
    assert!((silly - 30.0).abs() < 0.05, "sillystatus: turned {silly}°");
    // α 0.9: the withheld 0.9/0.1 samples of 30 °/s, 2.7°, go missing
    assert!((all - 30.0).abs() > 1.0, "all: turned {all}°");
}

#[test]
fn gyro_lowpass_sillystatus_keeps_the_low_pass_where_sillystatus_is_still() {
    // a noisy unit on the table: SillyStatus says still throughout, so
    // `sillystatus` propagates the low-passed rate as `all` does, bit for bit;
    // `zaru` propagates the raw rate and differs
    let bias = Vector3::new(0.2, -0.1, 0.15);
    let samples = still_recording(10, bias, 11);
    let run = |lp: EskfGyroLowpass| {
        let mut c = cfg(Mode::Eskf);
        c.eskf.gyro_lowpass = lp;
        let mut e = Engine::new(c).unwrap();
        run_all(&mut e, &samples).last().unwrap().attitude
    };
    let all = run(EskfGyroLowpass::All);
    assert_eq!(run(EskfGyroLowpass::Sillystatus), all);
    assert_ne!(run(EskfGyroLowpass::Zaru), all);
}

/// A level foot at 200 Hz: still 2 s, then turning in place about the vertical
/// at 10–15 °/s for 2 s (on SillyStatus' foot limits, off its hand-held ones)
/// with an accelerometer error of `acc_err_g` along x standing for the tilt
/// error of a real pre-walk, then a first "step" (a ±200 °/s flick about y for
/// 0.05 s: the `auto` profile's foot cue), then 2 s turning about the vertical
/// at `after_dps` (0: still; 40: outside the foot limits, as a run's stances
/// are to them). The unit never leaves its place. Returns the samples and
/// the index of the flick.
fn prewalk_recording(acc_err_g: f64, after_dps: f64) -> (Vec<Sample>, usize) {
    let mut noise = Noise(5);
    let rate = 200.0;
    let mut out = vec![];
    let mut flick = 0;
    for k in 0..(6.0 * rate) as usize {
        let t = k as f64 / rate;
        let (w, acc_err) = if t < 2.0 {
            (Vector3::zeros(), Vector3::zeros())
        } else if t < 4.0 {
            let wz = 12.5 + 2.5 * (std::f64::consts::TAU * 1.5 * t).sin();
            (Vector3::new(0.0, 0.0, wz), Vector3::new(acc_err_g, 0.0, 0.0))
        } else if t < 4.05 {
            if flick == 0 {
                flick = k;
            }
            (Vector3::new(0.0, if t < 4.025 { 200.0 } else { -200.0 }, 0.0), Vector3::zeros())
        } else {
            (Vector3::new(0.0, 0.0, after_dps), Vector3::zeros())
        };
        out.push(Sample {
            time_s: t,
            gyr_dps: w + noise.vec(0.05),
            acc_g: Vector3::z() + acc_err + noise.vec(0.002),
            mag_ut: None,
            button: None,
        });
    }
    (out, flick)
}

/// The defaults with the `auto` profile's rate cue below the flick of
/// [`prewalk_recording`] (200 °/s against the default 250).
fn prewalk_config() -> Config {
    let mut c = Config::default();
    c.detector.auto_foot_gyro_dps = 150.0;
    c
}

#[test]
fn the_prewalk_is_replayed_as_a_foot_once_auto_switches() {
    let (samples, flick) = prewalk_recording(0.02, 0.0);
    let mut off = prewalk_config();
    off.detector.auto_replay_s = 0.0;
    let mut on = off.clone();
    on.detector.auto_replay_s = 10.0;
    on.detector.auto_replay_run_s = 0.0;
    let mut e_off = Engine::new(off).unwrap();
    let out_off = run_all(&mut e_off, &samples);
    let mut e_on = Engine::new(on).unwrap();
    let out_on = run_all(&mut e_on, &samples);
    assert_eq!(e_on.stats().foot_profile_since, Some(flick as u64), "the flick switches `auto`");
    assert_eq!(e_on.stats().prewalk_replays, 1);
    // the turn in place (2 s at 200 Hz, less its first look-ahead samples) was run again
    let n = e_on.stats().prewalk_replayed_samples;
    assert!((380..=400).contains(&n), "{n} samples replayed");
    assert_eq!(e_off.stats().prewalk_replays, 0);
    // outputs given before the switch stay as they were (the output is causal)
    let delay = e_on.delay();
    for (a, b) in out_off.iter().zip(&out_on).take(flick - delay) {
        assert_eq!((a.position_m, a.velocity_mps, a.still), (b.position_m, b.velocity_mps, b.still));
    }
    // without the replay the 0.02 g integrate over the 2 s of turning, and the
    // first step starts from there; with it, from the place the foot stood
    let from_step =
        |out: &[Output]| out[flick..].iter().map(|o| o.position_m.xy().norm()).fold(0.0, f64::max);
    let (p_off, p_on) = (from_step(&out_off), from_step(&out_on));
    assert!(p_off > 0.2, "the hand-held run drifts: {p_off} m");
    assert!(p_on < 0.03, "the replayed run stays near its place: {p_on} m (hand-held {p_off} m)");
    // the counters count every output once
    assert_eq!(e_on.stats().outputs, samples.len() as u64);
    assert_eq!(e_on.stats().still_outputs, e_off.stats().still_outputs);
}

#[test]
fn the_prewalk_replay_waits_for_a_contradiction_and_leaves_a_hand_alone() {
    // a lever long enough to explain the hand-held run's speed: no replay
    let (samples, _) = prewalk_recording(0.02, 0.0);
    let mut off = prewalk_config();
    off.detector.auto_replay_s = 0.0;
    let mut lenient = off.clone();
    lenient.detector.auto_replay_s = 10.0;
    lenient.detector.auto_replay_lever_m = 2.0;
    // the still after the flick is the first stance: the run replay waits for it and drops
    lenient.detector.auto_replay_run_s = 1.25;
    let mut e = Engine::new(lenient).unwrap();
    let a = run_all(&mut e, &samples);
    let b = run_all(&mut Engine::new(off.clone()).unwrap(), &samples);
    assert_eq!(e.stats().prewalk_replays, 0);
    assert!(a.iter().zip(&b).all(|(x, y)| x.position_m == y.position_m && x.still == y.still));
    // a hand-held push and turn never switches `auto`: the same outputs
    let (samples, _) = push_and_turn(200.0);
    let mut on = off.clone();
    on.detector.auto_replay_s = 10.0;
    let mut e = Engine::new(on).unwrap();
    let a = run_all(&mut e, &samples);
    let b = run_all(&mut Engine::new(off).unwrap(), &samples);
    assert_eq!(e.stats().foot_profile_since, None);
    assert_eq!(e.stats().prewalk_replays, 0);
    assert!(a.iter().zip(&b).all(|(x, y)| x.position_m == y.position_m && x.velocity_mps == y.velocity_mps));
}

#[test]
fn the_prewalk_is_replayed_when_no_stance_follows_the_switch() {
    // a small error (within what a foot can do) and no stance after the flick for 2 s
    let (samples, flick) = prewalk_recording(0.005, 40.0);
    let mut c = prewalk_config();
    c.detector.auto_replay_s = 10.0;
    c.detector.auto_replay_run_s = 0.0;
    let mut e = Engine::new(c.clone()).unwrap();
    let kept = run_all(&mut e, &samples);
    assert_eq!(e.stats().prewalk_replays, 0, "the hand-held run is no contradiction here");
    c.detector.auto_replay_run_s = 1.25;
    let mut e = Engine::new(c).unwrap();
    let run = run_all(&mut e, &samples);
    assert_eq!(e.stats().prewalk_replays, 1);
    // the turn in place before the flick, the flick and 1.25 s after it
    let n = e.stats().prewalk_replayed_samples as usize;
    assert!((630..=660).contains(&n), "{n} samples replayed");
    // the same outputs until 1.25 s after the flick, then from the replayed state
    let switch = flick + 250;
    let same = |a: &Output, b: &Output| a.position_m == b.position_m && a.velocity_mps == b.velocity_mps;
    assert!(kept.iter().zip(&run).take(switch - e.delay() - 1).all(|(a, b)| same(a, b)));
    assert!(!same(&kept[switch + 10], &run[switch + 10]));
    // the 0.005 g of the turn before the flick integrated for 3.25 s, or not
    let p = |out: &[Output]| out[switch + 10].position_m.xy().norm();
    assert!(p(&run) < 0.3 * p(&kept), "replayed {} m against {} m", p(&run), p(&kept));
}

/// Level foot at 200 Hz: still 3 s, then a very slow step along x: +0.6 m/s²
/// for 0.5 s while turning about the vertical at 30 °/s (past SillyStatus'
/// 20 °/s foot limit; the push itself changes |a| by far less than its
/// 0.05 g), a glide at 0.3 m/s without rotation or specific force beyond
/// gravity for `glide_s`, −0.6 m/s² for 0.5 s turning back, still 2 s.
/// Returns the samples and the step's length (along x).
fn slow_step(glide_s: f64) -> (Vec<Sample>, f64) {
    let mut noise = Noise(11);
    let rate = 200.0;
    let g = crate::STANDARD_GRAVITY;
    let mut out = vec![];
    let mut t = 0.0;
    let mut yaw: f64 = 0.0;
    let mut phase = |out: &mut Vec<Sample>, t: &mut f64, dur: f64, ax: f64, wz: f64| {
        for _ in 0..(dur * rate).round() as usize {
            yaw += wz.to_radians() / rate;
            // the navigation-frame push along x seen in the yawed body frame
            let (s, c) = yaw.sin_cos();
            out.push(Sample {
                time_s: *t,
                gyr_dps: Vector3::new(0.0, 0.0, wz) + noise.vec(0.05),
                acc_g: Vector3::new(c * ax / g, -s * ax / g, 1.0) + noise.vec(0.001),
                mag_ut: None,
                button: None,
            });
            *t += 1.0 / rate;
        }
    };
    phase(&mut out, &mut t, 3.0, 0.0, 0.0);
    phase(&mut out, &mut t, 0.5, 0.6, 30.0);
    phase(&mut out, &mut t, glide_s, 0.0, 0.0);
    phase(&mut out, &mut t, 0.5, -0.6, -30.0);
    phase(&mut out, &mut t, 2.0, 0.0, 0.0);
    (out, 2.0 * 0.5 * 0.6 * 0.25 + 0.3 * glide_s)
}

#[test]
fn a_glide_in_a_slow_step_is_no_stance() {
    let (samples, length) = slow_step(0.04);
    let glide = |o: &&Output| o.time_s > 3.5 && o.time_s < 3.54;
    let run = |c: Config| {
        let mut e = Engine::new(c).unwrap();
        run_all(&mut e, &samples)
    };
    // the foot's filter (`auto` would hold this synthetic unit, which never
    // swings, while it stands)
    let mut c = Config { mount: crate::mount::Mount::Foot, ..Config::default() };
    c.detector.profile = Profile::Foot;
    let mut off = c.clone();
    off.eskf.slow_gait_speed_mps = 0.0;
    let (on, off) = (run(c), run(off));
    // without the gate SillyStatus' blip in the glide stops the foot: the
    // step loses the glide's 0.3 m/s and ends about at the start
    assert!(off.iter().filter(glide).any(|o| o.still), "no blip: the test cannot fail");
    let end = |out: &[Output]| out.last().unwrap().position_m.x;
    assert!((end(&off) - length).abs() > 0.1, "ungated {} against {length}", end(&off));
    // with it the blip is motion and the step keeps its length
    assert!(on.iter().filter(glide).all(|o| !o.still));
    assert!((end(&on) - length).abs() < 0.02, "gated {} against {length}", end(&on));
    // the stances before and after are still kept (confirmed after 0.03 s)
    assert!(on.iter().filter(|o| o.time_s > 5.2).all(|o| o.still));
}

#[test]
fn the_slow_gait_gate_leaves_a_normal_walk_alone() {
    // 300 °/s swings: every stride passes the slow-gait speed
    let samples = strides(200.0, 8);
    // the foot's filter (`auto` would hold this synthetic unit, which never
    // swings, while it stands)
    let mut c = Config { mount: crate::mount::Mount::Foot, ..Config::default() };
    c.detector.profile = Profile::Foot;
    let mut off = c.clone();
    off.eskf.slow_gait_speed_mps = 0.0;
    let on = run_all(&mut Engine::new(c).unwrap(), &samples);
    let off = run_all(&mut Engine::new(off).unwrap(), &samples);
    // the standing start (a slow gait by definition) loses the first 0.03 s
    // of its first still run only; from the first swing on, nothing changes
    let after = |o: &&Output| o.time_s > 3.0;
    assert!(on.iter().filter(after).zip(off.iter().filter(after)).all(|(a, b)| a.still == b.still));
    let d = (on.last().unwrap().position_m - off.last().unwrap().position_m).norm();
    assert!(d < 0.01, "{d}");
}

/// 3 s standing at 200 Hz, then a swing (0.2 s of yaw at 300 °/s), then
/// `push_s` of a push whose specific force, 1 g in size, leans 50° from the
/// vertical while the foot yaws at 25 °/s (quiet enough for the window
/// detector, too fast for SillyStatus' foot limits), then another 0.2 s swing
/// and 1 s of standing. Returns the samples and the push's start and end.
fn tilted_push(push_s: f64) -> (Vec<Sample>, f64, f64) {
    let mut noise = Noise(5);
    let rate = 200.0;
    let lean = 50f64.to_radians();
    let (mut out, mut t, mut yaw) = (vec![], 0.0, 0.0f64);
    let mut phase = |out: &mut Vec<Sample>, t: &mut f64, dur: f64, f_nav: Vector3<f64>, wz: f64| {
        for _ in 0..(dur * rate).round() as usize {
            yaw += wz.to_radians() / rate;
            let body = UnitQuaternion::from_euler_angles(0.0, 0.0, yaw).inverse() * f_nav;
            out.push(Sample {
                time_s: *t,
                gyr_dps: Vector3::new(0.0, 0.0, wz) + noise.vec(0.05),
                acc_g: body + noise.vec(0.001),
                mag_ut: None,
                button: None,
            });
            *t += 1.0 / rate;
        }
    };
    phase(&mut out, &mut t, 3.0, Vector3::z(), 0.0);
    phase(&mut out, &mut t, 0.2, Vector3::z(), 300.0);
    let start = t;
    phase(&mut out, &mut t, push_s, Vector3::new(lean.sin(), 0.0, lean.cos()), 25.0);
    let end = t;
    phase(&mut out, &mut t, 0.2, Vector3::z(), 300.0);
    phase(&mut out, &mut t, 1.0, Vector3::z(), 0.0);
    (out, start, end)
}

fn tilted_push_runs(push_s: f64) -> (Vec<Output>, Vec<Output>, f64, f64) {
    let (samples, start, end) = tilted_push(push_s);
    let mut c = Config::default();
    c.detector.profile = Profile::Foot;
    c.detector.fallback_after_s = 0.0; // the window detector decides alone
    c.eskf.slow_gait_speed_mps = 0.0;
    c.eskf.still_tilt_max_deg = 35.0;
    c.eskf.still_tilt_first_s = 0.05;
    let mut off = c.clone();
    off.eskf.still_tilt_max_deg = 0.0;
    let on = run_all(&mut Engine::new(c).unwrap(), &samples);
    let off = run_all(&mut Engine::new(off).unwrap(), &samples);
    (on, off, start, end)
}

#[test]
fn a_still_whose_specific_force_leans_is_no_stance() {
    let (on, off, start, end) = tilted_push_runs(0.06);
    let push = |o: &&Output| o.time_s >= start && o.time_s < end;
    // the window detector calls the quiet push still (SillyStatus does not):
    // the test cannot fail without the rule
    assert!(off.iter().filter(push).any(|o| o.still && !o.silly_still), "no still in the push");
    // with the rule the push is motion, and the speed it gave is kept
    assert!(on.iter().filter(push).all(|o| !o.still));
    let speed = |out: &[Output]| {
        let o = out.iter().rfind(push).unwrap();
        o.velocity_mps.x.hypot(o.velocity_mps.y)
    };
    let want = 0.06 * 50f64.to_radians().sin() * crate::STANDARD_GRAVITY;
    assert!((speed(&on) - want).abs() < 0.1, "with the rule {} against {want}", speed(&on));
    assert!(speed(&off) < want - 0.2, "without it {}", speed(&off));
    // standing before and after is still either way
    assert!(on.iter().filter(|o| o.time_s > 1.5 && o.time_s < 2.9).all(|o| o.still));
    assert!(on.iter().filter(|o| o.time_s > end + 0.5).all(|o| o.still));
}

#[test]
fn a_long_still_run_gets_its_updates_whatever_the_tilt() {
    // 0.3 s of still decisions: only their first 0.05 s are tested, so a
    // wrong tilt cannot lock out the updates that would correct it
    let (on, off, start, end) = tilted_push_runs(0.3);
    let push = |o: &&Output| o.time_s >= start && o.time_s < end;
    let n = |out: &[Output]| out.iter().filter(push).filter(|o| o.still).count();
    assert!(n(&off) > 20, "{}", n(&off));
    assert!(n(&on) > 0 && n(&on) + 10 >= n(&off), "{} of {}", n(&on), n(&off));
}
