//! The per-sample pipeline of the thesis' Tracker and the modes of Table 7.1.
//!
//! [`Engine::step`] takes one [`Sample`] and, once the look-ahead delay is
//! filled, returns the [`Output`] of the sample `lookahead` places earlier.
//! [`Engine::finish`] drains the delay line at the end of a stream, so a replay
//! gets exactly one output per accepted input sample, in order.
//!
//! Stage A (on arrival): body alignment, min/max calibration, timing, start-up
//! calibration, gyro bias removal, gyro low-pass, magnetometer LKF, detectors.
//! Stage B (after the look-ahead): attitude, soft recalibration, gravity
//! removal, ENU acceleration LKF, zero-velocity update, strapdown.
//!
//! | mode | still → | moving → |
//! |---|---|---|
//! | `uog` | nothing (gyro attitude) | gyro attitude |
//! | `sillystatus` | attitude from the accelerometer | gyro attitude |
//! | `ann` | acceleration (0,0,1) g, velocity 0 | gyro attitude |
//! | `ann-sillystatus` | velocity 0; attitude from the accelerometer if SillyStatus agrees | gyro attitude |
//! | `zupt` | attitude from the accelerometer, velocity 0 (SillyStatus) | gyro attitude |
//!
//! When the attitude is re-derived from the accelerometer, the tilt comes from
//! the mean specific force of the current still period (the start-up
//! calibration's averaging applied to every still period, which keeps sensor
//! noise out of the tilt), and the sample's specific force is taken to be
//! exactly gravity, as the thesis' per-sample derotation makes it.

use crate::attitude;
use crate::calibration::{Affine, Correction, MinMax, SoftCalibration, StartupCalibration};
use crate::config::DetectorKind;
use crate::config::{
    Config, EskfDetector, EskfGyroLowpass, FieldSource, MagHeading, Mode, Profile, StartupBias,
};
use crate::filters::{LowPass, VectorKalman};
use crate::kalman::Eskf;
use crate::motion::{
    Handover, HandoverCues, LookAhead, MotionDetector, NetworkDetector, SillyStatus, SlowGaitGate,
    WindowDetector,
};
use crate::mount::{Carried, Change, Cues, FootStance, Mount, MountDecider};
use crate::pdr::{Pdr, PdrStats};
use crate::smoother::{Smoother, SmootherStats};
use crate::strapdown::{Strapdown, linear_acceleration};
use crate::timing::{StepKind, Timing};
use crate::types::{Output, Sample};
use nalgebra::{UnitQuaternion, Vector2, Vector3};
use prewalk::Prewalk;

mod prewalk;

/// Errors building an engine.
#[derive(Debug, thiserror::Error)]
pub enum EngineError {
    /// The mode needs a network model and none was given.
    #[error("mode `{0}` needs a network model: set `ann.model` in the configuration or pass --model")]
    ModelRequired(&'static str),
    /// The configuration is invalid.
    #[error(transparent)]
    Config(#[from] crate::config::ConfigError),
}

/// Counters of a run, for summaries and live readouts.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct EngineStats {
    /// Samples accepted by [`Engine::step`].
    pub samples_in: u64,
    /// Samples refused because a value was not finite.
    pub rejected_nonfinite: u64,
    /// Samples refused because a sensor value lay outside the physical range
    /// ([`crate::units::MAX_ACC_G`], [`crate::units::MAX_GYR_DPS`],
    /// [`crate::units::MAX_MAG_UT`]): a corrupt line, not a measurement.
    pub rejected_out_of_range: u64,
    /// Times the sample clock jumped back (beyond jitter) or far forward and
    /// was re-anchored ([`crate::timing`]): a device restart or a corrupt time.
    pub clock_restarts: u64,
    /// Outputs produced.
    pub outputs: u64,
    /// Outputs marked still.
    pub still_outputs: u64,
    /// Time steps that did not advance.
    pub duplicates: u64,
    /// Gaps in the timestamps.
    pub gaps: u64,
    /// Longest gap, seconds.
    pub longest_gap_s: f64,
    /// Start-up calibrations completed (1 + recalibrations after gaps or requests).
    pub calibrations: u64,
    /// Start-up windows restarted because the unit moved.
    pub startup_restarts: u64,
    /// Start-up calibrations accepted after the timeout without a quiet window.
    pub startup_timeouts: u64,
    /// Gyro bias re-estimates applied by the soft recalibration.
    pub soft_updates: u64,
    /// Gyro bias re-estimates rejected as motion.
    pub soft_rejected: u64,
    /// Still samples whose heading came from the magnetometer.
    pub mag_heading_updates: u64,
    /// Samples whose field failed the strength gate.
    pub mag_gate_rejections: u64,
    /// Samples in the singular attitude (x axis vertical).
    pub singular_samples: u64,
    /// Input index where the `auto` profile switched to the foot thresholds.
    pub foot_profile_since: Option<u64>,
    /// Moving periods run again as a foot's when `auto` switched
    /// (`detector.auto_replay_s`; 0 or 1).
    pub prewalk_replays: u64,
    /// Samples in them.
    pub prewalk_replayed_samples: u64,
    /// Current estimate of the sample rate, Hz.
    pub rate_hz: f64,
    /// The mount in use now.
    pub carried: Carried,
    /// Times `mount = "auto"` changed the mount.
    pub mount_switches: u32,
    /// Input index where the mount last changed, if it did.
    pub mount_since: Option<u64>,
    /// Outputs whose position a speed bound limited (the foot's filter
    /// velocity, `strapdown.max_speed_foot_mps`; the hand's step length,
    /// `pdr.max_speed_mps`).
    pub speed_bounded: u64,
    /// Samples where the filter's velocity was held to the foot's bound while
    /// the steps gave the position (its state only; not in the output).
    pub filter_speed_bounded: u64,
    /// The dead reckoning's counters (steps, dropped candidates, distance).
    pub pdr: PdrStats,
}

/// What waits in the look-ahead delay line.
#[derive(Debug, Clone, Copy)]
struct Pending {
    index: u64,
    time_s: f64,
    dt: f64,
    /// Gyro after alignment, before bias removal (for the soft calibration).
    gyr_uncorrected: Vector3<f64>,
    /// Gyro with bias removed and low-pass applied, deg/s.
    gyr: Vector3<f64>,
    /// Gyro with bias removed, before the low-pass, deg/s.
    gyr_unfiltered: Vector3<f64>,
    acc: Vector3<f64>,
    mag_filtered: Option<Vector3<f64>>,
    calibrating: bool,
    provisional: UnitQuaternion<f64>,
    init: Option<Init>,
    nn_raw: Option<f64>,
    nn_filtered: Option<f64>,
    /// Statistic of the window detector, when one runs.
    window_statistic: Option<f64>,
    /// The window detector's own decision, when one runs.
    window_still: Option<bool>,
    reset_position: bool,
    zero_velocity: bool,
    /// The mounting is a foot's (SillyStatus' `foot` profile, or `auto` after
    /// foot dynamics) at this sample.
    foot: bool,
    /// A still decision given from outside ([`Engine::step_with_still`]),
    /// which replaces the mode's detector (and its look-ahead) for this sample.
    external_still: Option<bool>,
    /// This sample shows a foot's dynamics (above `detector.auto_foot_*`, or
    /// the end of a foot's dead-still stance, [`FootStance`]).
    swing: bool,
    /// This sample ends a foot's dead-still stances in a rhythm ([`FootStance`]).
    foot_stance: bool,
    /// This sample ends one dead-still stance, alone or in a rhythm
    /// ([`FootStance::ended`]).
    foot_rest: bool,
    /// The run latch of the hand-over held at this sample (a running heel
    /// strike or a missed stance recognised a run; `detector.auto_replay_on_run`).
    run_latched: bool,
}

#[derive(Debug, Clone, Copy)]
struct Init {
    attitude: UnitQuaternion<f64>,
    field_ut: Option<f64>,
}

/// The engine: one per stream.
pub struct Engine {
    cfg: Config,
    acc_cal: Option<Correction>,
    mag_cal: Option<Correction>,
    timing: Timing,
    startup: StartupCalibration,
    startup_done: bool,
    soft: SoftCalibration,
    gyro_bias: Vector3<f64>,
    startup_bias: Vector3<f64>,
    gyro_lpf: LowPass,
    mag_kf: Option<VectorKalman>,
    acc_kf: Option<VectorKalman>,
    silly: SillyStatus,
    window: Option<WindowDetector>,
    network: Option<NetworkDetector>,
    lookahead: LookAhead<Pending>,
    last_detector_still: bool,
    /// `cos(attitude.singular_limit_deg)`, once per run rather than per sample.
    singular_cos: f64,
    /// SillyStatus and the window detector combined (`detector.fallback_after_s`).
    handover: Handover,
    /// Stance confirmation in a slow gait (`eskf.slow_gait_*`).
    slow_gait: SlowGaitGate,
    /// How long the current run of still decisions has lasted, s (for
    /// `eskf.still_tilt_first_s`).
    still_run_s: f64,
    /// The current moving period while `auto` is on the hand-held limits
    /// (`detector.auto_replay_s`); `None` when off or once replayed.
    prewalk: Option<Prewalk>,
    /// `auto` has just switched: replay before the next stage B.
    prewalk_due: bool,
    /// No stance followed the switch (`detector.auto_replay_run_s`): replay,
    /// without the contradiction test, before the next stage B.
    prewalk_force: bool,
    next_index: u64,
    want_recalibration: bool,
    want_position_reset: bool,
    // stage B
    q: UnitQuaternion<f64>,
    nav: Strapdown,
    local_field: Option<f64>,
    still_acc_sum: Vector3<f64>,
    still_n: u64,
    in_attitude_reset: bool,
    soft_still: bool,
    eskf: Option<Eskf>,
    /// The stride smoother (`[eskf.smoother] enabled`); `None` costs nothing.
    smoother: Option<Smoother>,
    detector_input: Sample,
    stats: EngineStats,
    /// Pedestrian dead reckoning (runs on every mount; gives the hand's position).
    pdr: Pdr,
    mount: MountDecider,
    foot_stance: FootStance,
    /// Output position = PDR position (z 0) + this, while in the hand.
    hand_offset: Vector3<f64>,
    /// Output position = navigation position + this, on the foot.
    foot_offset: Vector3<f64>,
    /// Output and PDR positions at the last sample of a foot's dynamics or
    /// rest, or, while `auto` is undecided, of a still decision (where
    /// `auto`'s hand takes over).
    at_last_swing: (Vector3<f64>, Vector2<f64>),
    last_position: Vector3<f64>,
    /// Output position at the last sample of a walk or a swing (a
    /// step candidate that starts no walk is a fidget, which does not
    /// translate).
    at_stand: Vector3<f64>,
    /// The filter's velocity was bounded in this stage B.
    bounded_now: bool,
    /// The dead reckoning's step count at the previous sample.
    pdr_steps_seen: u64,
    /// Output = PDR position + this while `auto` is undecided in a walk of
    /// the steps.
    walk_offset: Option<Vector3<f64>>,
    /// Time of the last swing or rest, s.
    last_evidence_s: f64,
}

impl Engine {
    /// Build an engine for a mode that needs no model.
    pub fn new(cfg: Config) -> Result<Engine, EngineError> {
        if cfg.needs_model() {
            return Err(EngineError::ModelRequired(cfg.mode.name()));
        }
        Self::build(cfg, None)
    }

    /// Build an engine with a network detector (any mode; the ANN modes need one).
    pub fn with_network(cfg: Config, network: NetworkDetector) -> Result<Engine, EngineError> {
        Self::build(cfg, Some(network))
    }

    fn build(mut cfg: Config, network: Option<NetworkDetector>) -> Result<Engine, EngineError> {
        cfg.validate()?;
        // the hand fixes the detector's thresholds too; a foot keeps the
        // configured profile (`auto` by default: its hand-held limits catch
        // the dead-still stances of the slowest walks, docs/navigation.md)
        if cfg.mount == Mount::Hand {
            cfg.detector.profile = Profile::Handheld;
        }
        let c = &cfg.calibration;
        // a full correction (calibration file) or the thesis' min/max
        let correction = |off: Option<[f64; 3]>, m: Option<[[f64; 3]; 3]>, lo, hi, target| match (off, m) {
            (Some(o), Some(m)) => Some(Correction::Affine(Affine {
                offset: Vector3::from(o),
                matrix: nalgebra::Matrix3::from_fn(|i, j| m[i][j]),
            })),
            _ => match (lo, hi) {
                (Some(lo), Some(hi)) => MinMax::new(lo, hi, target).map(Correction::MinMax),
                _ => None,
            },
        };
        let acc_cal = correction(c.acc_offset, c.acc_matrix, c.acc_min, c.acc_max, 1.0);
        let mag_cal = correction(c.mag_offset, c.mag_matrix, c.mag_min, c.mag_max, c.local_field_ut);
        let kf = |v: crate::config::VectorKfConfig| v.enabled.then(|| VectorKalman::new(v.kf));
        Ok(Engine {
            acc_cal,
            mag_cal,
            timing: Timing::new(cfg.strapdown.gap_periods),
            startup: StartupCalibration::new(
                startup_length(&cfg),
                c.startup_min_s,
                c.startup_gyro_limit_dps,
                c.startup_timeout_s,
            ),
            startup_done: false,
            soft: SoftCalibration::new(c.soft_min_still_s, c.soft_max_bias_change_dps),
            gyro_bias: Vector3::zeros(),
            startup_bias: Vector3::zeros(),
            gyro_lpf: LowPass::new(),
            mag_kf: kf(cfg.filters.mag_kf),
            acc_kf: kf(cfg.filters.acc_kf),
            silly: SillyStatus::new(&cfg.detector),
            window: (cfg.detector.kind != DetectorKind::Sillystatus).then(|| {
                WindowDetector::with_adaptive(
                    cfg.detector.kind,
                    &cfg.detector.classical,
                    &cfg.detector.adaptive,
                    cfg.strapdown.gravity_mps2,
                )
            }),
            network,
            lookahead: LookAhead::with_rule(cfg.detector.lookahead as usize, cfg.detector.lookahead_rule),
            last_detector_still: false,
            singular_cos: cfg.attitude.singular_limit_deg.to_radians().cos(),
            handover: Handover::from_config(&cfg.detector),
            slow_gait: SlowGaitGate::new(
                cfg.eskf.slow_gait_speed_mps,
                cfg.eskf.slow_gait_window_s,
                cfg.eskf.slow_gait_min_still_s,
                // only where a fallback hands over (not where the window
                // detector or the network decides alone)
                cfg.eskf.slow_gait_sillystatus_only
                    && cfg.detector.fallback_after_s > 0.0
                    && classical_decides(&cfg),
            ),
            still_run_s: 0.0,
            prewalk: (cfg.detector.auto_replay_s > 0.0
                && cfg.detector.profile == Profile::Auto
                && cfg.mode == Mode::Eskf
                && cfg.eskf.detector == EskfDetector::Sillystatus)
                .then(|| Prewalk::new(cfg.detector.auto_replay_s)),
            prewalk_due: false,
            prewalk_force: false,
            next_index: 0,
            want_recalibration: false,
            want_position_reset: false,
            q: UnitQuaternion::identity(),
            nav: Strapdown::new(),
            local_field: None,
            still_acc_sum: Vector3::zeros(),
            still_n: 0,
            in_attitude_reset: false,
            soft_still: false,
            eskf: None,
            smoother: cfg.eskf.smoother.enabled.then(|| Smoother::new(cfg.eskf.smoother)),
            detector_input: Sample::default(),
            stats: EngineStats::default(),
            pdr: Pdr::new(cfg.pdr),
            foot_stance: FootStance::default(),
            mount: MountDecider::new(cfg.mount, cfg.detector.auto_hand_steps, cfg.detector.auto_hand_after_s),
            hand_offset: Vector3::zeros(),
            foot_offset: Vector3::zeros(),
            at_last_swing: (Vector3::zeros(), Vector2::zeros()),
            last_position: Vector3::zeros(),
            at_stand: Vector3::zeros(),
            bounded_now: false,
            pdr_steps_seen: 0,
            walk_offset: None,
            last_evidence_s: f64::NEG_INFINITY,
            cfg,
        })
    }

    /// The configuration in use.
    pub fn config(&self) -> &Config {
        &self.cfg
    }

    /// Counters so far.
    pub fn stats(&self) -> EngineStats {
        let mut s = self.stats;
        let t = self.timing.stats();
        s.duplicates = t.duplicates;
        s.gaps = t.gaps;
        s.longest_gap_s = t.longest_gap_s;
        s.clock_restarts = t.clock_restarts;
        s.startup_restarts += self.startup.restarts();
        s.soft_updates = self.soft.updates();
        s.soft_rejected = self.soft.rejected();
        s.foot_profile_since = self.silly.switched_to_foot_at();
        s.rate_hz = self.timing.rate_hz().unwrap_or(0.0);
        s.carried = self.mount.carried();
        s.mount_switches = self.mount.switches();
        s.pdr = self.pdr.stats();
        s
    }

    /// The mount in use now.
    pub fn carried(&self) -> Carried {
        self.mount.carried()
    }

    /// What the detectors saw for the most recent sample passed to [`Engine::step`]:
    /// the aligned, calibrated sample with the current gyro bias removed. A
    /// trainer collects these so that a network learns from exactly the inputs it
    /// gets in operation.
    pub fn last_detector_input(&self) -> &Sample {
        &self.detector_input
    }

    /// The error-state filter of the `eskf` mode, once it runs (for its
    /// covariance and biases; read only).
    pub fn filter(&self) -> Option<&Eskf> {
        self.eskf.as_ref()
    }

    /// Current gyro bias estimate, deg/s.
    pub fn gyro_bias(&self) -> Vector3<f64> {
        self.gyro_bias
    }

    /// The look-ahead delay in samples.
    pub fn delay(&self) -> usize {
        self.lookahead.delay()
    }

    /// Ask for a new start-up ("hard") calibration from the next sample on: the
    /// unit must be held still for the calibration time. As in the thesis (7.2.2)
    /// position and velocity are reset and the attitude is recomputed.
    pub fn request_recalibration(&mut self) {
        self.want_recalibration = true;
        self.want_position_reset = true;
    }

    /// Reset position and velocity to zero at the next sample.
    pub fn reset_position(&mut self) {
        self.want_position_reset = true;
    }

    /// Tell the engine the stream was interrupted (device lost): the next sample
    /// starts a fresh start-up calibration and integrates no time across the gap.
    pub fn mark_gap(&mut self) {
        self.timing.restart();
        self.want_recalibration = true;
    }

    fn restart_calibration(&mut self) {
        let c = &self.cfg.calibration;
        self.stats.startup_restarts += self.startup.restarts();
        self.startup = StartupCalibration::new(
            startup_length(&self.cfg),
            c.startup_min_s,
            c.startup_gyro_limit_dps,
            c.startup_timeout_s,
        );
        self.startup_done = false;
        self.silly.reset();
        self.handover.reset();
        self.slow_gait.reset();
        self.still_run_s = 0.0;
        if let Some(w) = self.window.as_mut() {
            w.reset();
        }
        if let Some(n) = self.network.as_mut() {
            n.reset();
        }
        self.gyro_lpf.reset();
        self.pdr.reset_detector();
    }

    /// Process one sample. Returns the output of the sample `delay()` places
    /// earlier once the delay line is full; `None` before that, for a sample
    /// with a non-finite value (counted in [`EngineStats::rejected_nonfinite`])
    /// and for one outside the physical range of the sensors (counted in
    /// [`EngineStats::rejected_out_of_range`]).
    pub fn step(&mut self, sample: &Sample) -> Option<Output> {
        self.step_with_still(sample, None)
    }

    /// [`Engine::step`] with the still decision of the mode's detector given
    /// from outside: `Some(still)` replaces the detector (SillyStatus, the
    /// window detector, the network; the look-ahead delay is not applied to
    /// it) for this sample, so the filter runs on a reference labelling — the
    /// zero-velocity labels of a motion-capture truth, say — and its errors
    /// separate from the detector's (`ins-cli eval --still-from COLUMN`). The
    /// detectors still run (their state and the SillyStatus channel of the
    /// output are unchanged); the start-up calibration is the engine's own.
    /// `None` is [`Engine::step`].
    pub fn step_with_still(&mut self, sample: &Sample, still: Option<bool>) -> Option<Output> {
        let finite = sample.time_s.is_finite()
            && sample.gyr_dps.iter().all(|v| v.is_finite())
            && sample.acc_g.iter().all(|v| v.is_finite())
            && sample.mag_ut.is_none_or(|m| m.iter().all(|v| v.is_finite()));
        if !finite {
            self.stats.rejected_nonfinite += 1;
            return None;
        }
        if !crate::units::in_physical_range(sample) {
            self.stats.rejected_out_of_range += 1;
            return None;
        }
        let mut pending = self.stage_a(sample);
        if let Some(s) = still {
            pending.0.external_still = Some(s);
            self.last_detector_still = s;
        }
        let still = [self.last_detector_still, pending.1];
        let (item, delayed) = self.lookahead.push(pending.0, still)?;
        Some(self.stage_b(&item, delayed))
    }

    /// Drain the delay line at the end of a stream; call until it returns `None`.
    /// The smoother (if on) then emits what it still holds.
    pub fn finish(&mut self) -> Option<Output> {
        match self.lookahead.finish() {
            Some((item, delayed)) => Some(self.stage_b(&item, delayed)),
            None => {
                if let Some(s) = self.smoother.as_mut() {
                    s.finish();
                }
                None
            }
        }
    }

    /// Whether a smoothed trajectory is produced (`[eskf.smoother] enabled`).
    pub fn smoothing(&self) -> bool {
        self.smoother.is_some()
    }

    /// The next output of the smoothed trajectory, oldest first: one per
    /// output of [`Engine::step`] and [`Engine::finish`], in the same order,
    /// with position, velocity and attitude smoothed over each finished stride
    /// (see [`crate::smoother`]). Drain it after every step: it holds what has
    /// been emitted and not taken.
    pub fn pop_smoothed(&mut self) -> Option<Output> {
        self.smoother.as_mut()?.pop()
    }

    /// Counters of the smoother, if it runs.
    pub fn smoother_stats(&self) -> Option<SmootherStats> {
        self.smoother.as_ref().map(Smoother::stats)
    }

    /// Stage A; returns the pending item and the SillyStatus decision.
    fn stage_a(&mut self, s: &Sample) -> (Pending, bool) {
        self.stats.samples_in += 1;
        let index = self.next_index;
        self.next_index += 1;
        let body = self.cfg.alignment.body;
        let gyr_aligned = body.apply(&s.gyr_dps);
        let mut acc = body.apply(&s.acc_g);
        if let Some(c) = &self.acc_cal {
            acc = c.apply(&acc);
        }
        let mag = s.mag_ut.map(|m| {
            let m = body.apply(&m);
            match &self.mag_cal {
                Some(c) => c.apply(&m),
                None => m,
            }
        });

        let step = self.timing.step(s.time_s);
        let (dt, kind, raw_dt) = (step.dt, step.kind, step.raw_dt);
        // the re-anchored time: the input's until a clock restart
        let time_s = step.time_s;
        let mut zero_velocity = false;
        if kind == StepKind::Gap && raw_dt > self.cfg.strapdown.recalibrate_after_gap_s {
            self.want_recalibration = true;
            zero_velocity = true;
        }
        let reset_position = std::mem::take(&mut self.want_position_reset);
        if std::mem::take(&mut self.want_recalibration) {
            self.restart_calibration();
            zero_velocity = true;
        }

        let mut init = None;
        let mut calibrating = !self.startup_done;
        let mut provisional = self.q;
        if calibrating {
            if let Some(r) = self.startup.push(time_s, &gyr_aligned, &acc, mag.as_ref()) {
                self.startup_done = true;
                self.stats.calibrations += 1;
                if r.timed_out {
                    self.stats.startup_timeouts += 1;
                }
                let full = !(r.shortened || r.timed_out);
                let bias = match self.cfg.calibration.startup_gyro_bias {
                    StartupBias::AnyWindow => r.gyro_bias_dps,
                    StartupBias::FullWindow if full => r.gyro_bias_dps,
                    StartupBias::FullWindow | StartupBias::Zero => Vector3::zeros(),
                };
                self.gyro_bias = bias;
                self.startup_bias = bias;
                let field = match self.cfg.calibration.local_field_source {
                    FieldSource::Startup => r.field_strength_ut,
                    FieldSource::Configured => Some(self.cfg.calibration.local_field_ut),
                };
                let flat = attitude::remove_yaw(&attitude::tilt_from_accel(&r.acc_mean_g));
                let decl = self.cfg.calibration.declination_deg.to_radians();
                let yaw = r
                    .mag_mean_ut
                    .filter(|m| {
                        field.is_some_and(|f| {
                            attitude::field_passes_gate(m, f, self.cfg.calibration.field_gate)
                        })
                    })
                    .filter(|_| !attitude::x_axis_within(&flat, self.singular_cos))
                    .and_then(|m| attitude::yaw_from_mag(&flat, &m, decl))
                    .unwrap_or(0.0);
                let q0 = attitude::with_yaw(&flat, yaw);
                init = Some(Init { attitude: q0, field_ut: field });
                provisional = q0;
                calibrating = true; // this last window sample still reports as calibrating
            } else if let Some(m) = self.startup.acc_mean() {
                provisional = attitude::remove_yaw(&attitude::tilt_from_accel(&m));
            }
        }

        let gyr_corrected = gyr_aligned - self.gyro_bias;
        let alpha = if self.last_detector_still {
            self.cfg.filters.gyro_lowpass.alpha_still
        } else {
            self.cfg.filters.gyro_lowpass.alpha_moving
        };
        let gyr = self.gyro_lpf.update(&gyr_corrected, alpha);
        let mag_filtered = match (mag, self.mag_kf.as_mut()) {
            (Some(m), Some(kf)) => Some(kf.update(&m)),
            (m, _) => m,
        };

        let detector_input =
            Sample { time_s, gyr_dps: gyr_corrected, acc_g: acc, mag_ut: mag, button: s.button };
        self.detector_input = detector_input;
        let h = &self.cfg.detector.handheld;
        let dead_still =
            (acc.norm() - 1.0).abs() <= h.acc_limit_g && gyr_corrected.norm() <= h.gyro_limit_dps;
        let foot_stance = self.foot_stance.push(&gyr_corrected, &acc, dead_still, dt);
        let was_foot = self.silly.is_foot();
        let silly = self.silly.push_vectors(&gyr_corrected, &acc);
        if !was_foot && self.silly.is_foot() {
            // the fallback's clock starts with the foot dynamics: motion before
            // the first step (weight shift, heel lift) does not count
            self.handover.restart_clock();
            // the motion since the last still was a foot's: replay it as one
            self.prewalk_due = self.prewalk.is_some();
        }
        let (nn_raw, nn_filtered, nn_still) = match self.network.as_mut() {
            Some(n) => {
                let d = n.push(&detector_input);
                (d.raw, d.filtered, d.still)
            }
            None => (None, None, silly),
        };
        let (window_still, window_statistic) = match self.window.as_mut() {
            Some(w) => {
                let still = w.push_vectors(&gyr_corrected, &acc, dt);
                (Some(still), Some(w.last_statistic()))
            }
            None => (None, None),
        };
        // SillyStatus' fallback for runs: the window detector, or the network
        // with `eskf.detector = "ann-fallback"`
        let fallback = if self.cfg.mode == Mode::Eskf && self.cfg.eskf.detector == EskfDetector::AnnFallback {
            Some(nn_still)
        } else {
            window_still
        };
        // The window detector's "still" counts only for a foot mounting (the
        // `foot` profile, or `auto` once it has seen foot dynamics): SHOE is a
        // stance detector, and in a hand it calls fluent motion still (case V:
        // 2.9 % of moving samples instead of 0.2 %).
        let cues = HandoverCues {
            statistic: window_statistic.unwrap_or(f64::NAN),
            foot: self.silly.is_foot(),
            acc_norm_g: acc.norm(),
            gyr_norm_dps: gyr_corrected.norm(),
            dt,
        };
        let classical = self.handover.decide(silly, fallback, &cues);
        // a running foot's stance (the run latch holds): wider limits
        let run_stance = self.handover.run_stance(gyr_corrected.amax(), &cues);
        let classical = classical || (run_stance && self.handover.running() && self.silly.is_foot());
        self.last_detector_still = match self.cfg.mode {
            Mode::Ann | Mode::AnnSillystatus => nn_still,
            Mode::Uog | Mode::Sillystatus => silly,
            Mode::Zupt => classical,
            Mode::Eskf => match self.cfg.eskf.detector {
                EskfDetector::Sillystatus | EskfDetector::AnnFallback => classical,
                EskfDetector::Ann => nn_still,
                EskfDetector::AnnSillystatus => nn_still && classical,
            },
        };

        let pending = Pending {
            index,
            time_s,
            dt,
            gyr_uncorrected: gyr_aligned,
            gyr,
            gyr_unfiltered: gyr_corrected,
            acc,
            mag_filtered,
            calibrating,
            provisional,
            init,
            nn_raw,
            nn_filtered,
            window_statistic,
            window_still,
            reset_position,
            zero_velocity,
            foot: self.silly.is_foot(),
            swing: gyr_corrected.norm() > self.cfg.detector.auto_foot_gyro_dps
                || acc.norm() > self.cfg.detector.auto_foot_acc_g
                || foot_stance,
            foot_stance,
            foot_rest: self.foot_stance.ended(),
            external_still: None,
            run_latched: self.handover.running(),
        };
        (pending, silly)
    }

    /// Stage B: navigation of a delayed sample with its look-ahead decisions
    /// `[mode detector, SillyStatus]`.
    fn stage_b(&mut self, p: &Pending, delayed: [bool; 2]) -> Output {
        let [detector_still, silly_still] = delayed;
        let detector_still = p.external_still.unwrap_or(detector_still);
        if std::mem::take(&mut self.prewalk_due) {
            self.replay_prewalk(false);
        }
        if std::mem::take(&mut self.prewalk_force) {
            self.replay_prewalk(true);
        }
        if let Some(s) = self.smoother.as_mut()
            && (p.reset_position || p.zero_velocity || p.init.is_some())
        {
            s.break_chain();
        }
        self.bounded_now = false;
        let mut out = self.stage_b_causal(p, detector_still, silly_still);
        self.compose_mount(p, &mut out);
        if let Some(s) = self.smoother.as_mut() {
            match self.eskf.as_ref().and_then(|f| Some((f, f.step_log()?))) {
                Some((f, log)) if self.cfg.mode == Mode::Eskf && !out.calibrating => {
                    s.push(&out, &f.packed_covariance(), log)
                }
                _ => s.pass(&out),
            }
        }
        out
    }

    fn stage_b_causal(&mut self, p: &Pending, detector_still: bool, silly_still: bool) -> Output {
        if p.reset_position {
            self.pdr.reset_position();
            self.hand_offset = Vector3::zeros();
            self.foot_offset = Vector3::zeros();
            self.at_last_swing = (Vector3::zeros(), Vector2::zeros());
            self.at_stand = Vector3::zeros();
            self.walk_offset = None;
            self.nav.reset();
            if let Some(f) = self.eskf.as_mut() {
                f.reset_position();
            }
        }
        if p.zero_velocity {
            self.nav.zero_velocity();
            if let Some(f) = self.eskf.as_mut() {
                f.v = Vector3::zeros();
            }
        }
        if let Some(init) = p.init {
            if self.cfg.mode == Mode::Eskf {
                match self.eskf.as_mut() {
                    Some(f) => f.reset_attitude(init.attitude),
                    None => {
                        let mut f =
                            Eskf::new(self.cfg.eskf.filter, init.attitude, self.cfg.strapdown.gravity_mps2);
                        f.record_steps(self.smoother.is_some());
                        self.eskf = Some(f);
                    }
                }
            }
            self.q = init.attitude;
            self.local_field = init.field_ut;
            self.nav.zero_velocity();
            self.in_attitude_reset = false;
            self.soft_still = false;
            if let Some(kf) = self.acc_kf.as_mut() {
                kf.reset();
            }
        }
        if p.calibrating {
            self.stats.outputs += 1;
            self.stats.still_outputs += 1;
            return Output {
                index: p.index,
                time_s: p.time_s,
                position_m: self.nav.position,
                velocity_mps: self.nav.velocity,
                acc_nav_mps2: Vector3::zeros(),
                acc_nav_filtered_mps2: Vector3::zeros(),
                attitude: if p.init.is_some() { self.q } else { p.provisional },
                gyr_dps: p.gyr,
                acc_g: p.acc,
                mag_ut: p.mag_filtered,
                still: true,
                silly_still,
                nn_raw: p.nn_raw,
                nn_filtered: p.nn_filtered,
                mag_heading_used: false,
                calibrating: true,
                carried: self.mount.carried(),
                step: None,
                speed_bounded: false,
            };
        }

        if self.cfg.mode == Mode::Eskf {
            return self.stage_b_eskf(p, detector_still, silly_still, p.external_still.is_none());
        }
        let mode = self.cfg.mode;
        let (attitude_reset, zero_velocity) = match mode {
            Mode::Uog => (false, false),
            Mode::Sillystatus => (silly_still, false),
            Mode::Ann => (false, detector_still),
            Mode::AnnSillystatus => (detector_still && silly_still, detector_still),
            Mode::Zupt => (detector_still, detector_still),
            Mode::Eskf => (false, false),
        };
        let state_still = match mode {
            Mode::Uog | Mode::Sillystatus => silly_still,
            Mode::Zupt | Mode::Ann | Mode::AnnSillystatus | Mode::Eskf => detector_still,
        };

        // soft recalibration of the gyro bias over SillyStatus still periods
        // (the eskf mode estimates the bias in the filter instead)
        if self.cfg.calibration.soft {
            if silly_still {
                self.soft.push_still(&p.gyr_uncorrected, p.dt);
                self.soft_still = true;
            } else if self.soft_still {
                self.soft_still = false;
                if let Some(b) = self.soft.end_still(&self.startup_bias) {
                    self.gyro_bias = b;
                }
            }
        }

        let singular = attitude::x_axis_within(&self.q, self.singular_cos);
        if singular {
            self.stats.singular_samples += 1;
        }
        let decl = self.cfg.calibration.declination_deg.to_radians();
        let gated_mag = self.gated_mag(p);
        let mut mag_heading_used = false;
        let acc_for_nav;
        if attitude_reset {
            if !self.in_attitude_reset {
                self.in_attitude_reset = true;
                self.still_acc_sum = Vector3::zeros();
                self.still_n = 0;
            }
            self.still_acc_sum += p.acc;
            self.still_n += 1;
            let mean = self.still_acc_sum / self.still_n as f64;
            if singular {
                self.q = attitude::correct_tilt(&self.q, &mean);
            } else {
                let flat = attitude::remove_yaw(&attitude::tilt_from_accel(&mean));
                let mag_yaw = if self.cfg.attitude.mag_heading == MagHeading::Never {
                    None
                } else {
                    gated_mag.and_then(|m| attitude::yaw_from_mag(&flat, &m, decl))
                };
                let yaw = match mag_yaw {
                    Some(y) => {
                        mag_heading_used = true;
                        self.stats.mag_heading_updates += 1;
                        y
                    }
                    None => attitude::yaw_of(&self.q),
                };
                self.q = attitude::with_yaw(&flat, yaw);
            }
            // the still sample's specific force is taken as exactly gravity
            acc_for_nav = self.q.inverse() * Vector3::z();
        } else {
            self.in_attitude_reset = false;
            let omega = p.gyr.map(f64::to_radians);
            self.q = attitude::integrate_gyro(&self.q, &omega, p.dt);
            if self.cfg.attitude.mag_heading == MagHeading::Always && !singular {
                let flat = attitude::remove_yaw(&self.q);
                if let Some(y) = gated_mag.and_then(|m| attitude::yaw_from_mag(&flat, &m, decl)) {
                    self.q = attitude::with_yaw(&flat, y);
                    mag_heading_used = true;
                }
            }
            acc_for_nav = p.acc;
        }

        let a_nav = linear_acceleration(&self.q, &acc_for_nav, self.cfg.strapdown.gravity_mps2);
        let mut a_used = match self.acc_kf.as_mut() {
            Some(kf) => kf.update(&a_nav),
            None => a_nav,
        };
        if zero_velocity {
            a_used = Vector3::zeros();
            self.nav.zero_velocity();
        } else {
            self.nav.step(&a_used, p.dt);
        }

        self.stats.outputs += 1;
        if state_still {
            self.stats.still_outputs += 1;
        }
        Output {
            index: p.index,
            time_s: p.time_s,
            position_m: self.nav.position,
            velocity_mps: self.nav.velocity,
            acc_nav_mps2: a_nav,
            acc_nav_filtered_mps2: a_used,
            attitude: self.q,
            gyr_dps: p.gyr,
            acc_g: p.acc,
            mag_ut: p.mag_filtered,
            still: state_still,
            silly_still,
            nn_raw: p.nn_raw,
            nn_filtered: p.nn_filtered,
            mag_heading_used,
            calibrating: false,
            carried: self.mount.carried(),
            step: None,
            speed_bounded: false,
        }
    }
}

impl Engine {
    /// The mount's position: on the foot the navigation's, in the hand the sum
    /// of the steps (docs/handheld.md). The steps are counted on every mount,
    /// so `auto` can hand over either way with a continuous position.
    fn compose_mount(&mut self, p: &Pending, out: &mut Output) {
        // the thesis' modes of Table 7.1 stay the thesis' strapdown (the
        // chapter-8 reproductions show their drift); the mount acts in `eskf`
        if self.cfg.mode != Mode::Eskf {
            return;
        }
        let step = if out.calibrating {
            None
        } else {
            let mag_yaw = if self.cfg.pdr.mag_tau_s > 0.0 {
                let decl = self.cfg.calibration.declination_deg.to_radians();
                match (p.mag_filtered, self.local_field) {
                    (Some(m), Some(f))
                        if attitude::field_passes_gate(&m, f, self.cfg.calibration.field_gate) =>
                    {
                        attitude::yaw_from_mag(&attitude::remove_yaw(&out.attitude), &m, decl)
                    }
                    _ => None,
                }
            } else {
                None
            };
            self.pdr.push(&crate::pdr::PdrInput {
                time_s: p.time_s,
                dt: p.dt,
                acc_g: &p.acc,
                gyr_dps: &p.gyr_unfiltered,
                mag_yaw,
                attitude: &out.attitude,
            })
        };
        let pdr_3 = |pdr: &Pdr| {
            let q = pdr.position();
            Vector3::new(q.x, q.y, 0.0)
        };
        let steps_before = self.pdr_steps_seen;
        self.pdr_steps_seen = self.pdr.stats().steps;
        let cues = Cues {
            foot_seen: p.foot || p.foot_stance,
            swing: p.swing,
            rest: p.foot_rest,
            steps: (self.pdr_steps_seen - steps_before) as u32,
            standing: self.pdr.standing(),
            dt: p.dt,
        };
        let switches = self.mount.switches();
        match self.mount.push(&cues) {
            Change::Keep => {}
            Change::ToFoot => {
                // the filter's own position: it is the foot's navigation (it
                // integrated all along, and the pre-walk replay recovers the
                // stances before the switch)
                self.foot_offset = Vector3::zeros();
                self.walk_offset = None;
                if self.mount.switches() != switches {
                    self.stats.mount_since = Some(p.index);
                }
            }
            Change::ToHand => {
                // undecided in a walk, continuous; else from the output at the
                // last swing or rest (or, undecided, the last still decision),
                // plus the steps since
                self.hand_offset = match self.walk_offset.take() {
                    Some(o) => o,
                    None => {
                        let (out_at, pdr_at) = self.at_last_swing;
                        out_at - Vector3::new(pdr_at.x, pdr_at.y, 0.0)
                    }
                };
                self.stats.mount_since = Some(p.index);
            }
            Change::Stood => {
                // still the foot, open to a walk of the steps
            }
        }
        if self.mount.open() {
            // undecided (or open) in a walk of the steps: the steps give the position
            // (a foot's first swing comes before a walk is confirmed)
            if self.pdr.walking() {
                // a walk begun without a foot's swing or rest
                if self.walk_offset.is_none() && self.last_evidence_s < self.pdr.walk_start_s() {
                    // from the output at the last still decision (or swing, or
                    // rest) before it, plus the steps since
                    let (out_at, pdr_at) = self.at_last_swing;
                    self.walk_offset = Some(out_at - Vector3::new(pdr_at.x, pdr_at.y, 0.0));
                }
            } else if self.walk_offset.take().is_some() {
                self.foot_offset = self.last_position - out.position_m;
            }
        }
        let bounded_step = step.is_some_and(|s| s.bounded);
        if self.mount.holds() {
            // a unit that stands does not translate: held where it began to stand
            self.foot_offset = self.at_stand - out.position_m;
        }
        let hand_offset = match (self.mount.carried(), self.walk_offset) {
            (Carried::Hand, _) => Some(self.hand_offset),
            (Carried::Undecided | Carried::Foot, Some(o)) => Some(o),
            _ => None,
        };
        match hand_offset {
            None => {
                out.position_m += self.foot_offset;
                out.speed_bounded = self.bounded_now;
            }
            Some(o) => {
                out.position_m = pdr_3(&self.pdr) + o;
                let v = self.pdr.velocity();
                out.velocity_mps = Vector3::new(v.x, v.y, 0.0);
                out.speed_bounded = bounded_step;
                if self.bounded_now {
                    self.stats.filter_speed_bounded += 1;
                }
            }
        }
        if out.speed_bounded {
            self.stats.speed_bounded += 1;
        }
        if self.pdr.walking() || p.swing {
            self.at_stand = out.position_m;
        }
        if p.swing || p.foot_rest {
            self.last_evidence_s = p.time_s;
        }
        if p.swing || p.foot_rest || (self.mount.open() && out.still) {
            self.at_last_swing = (out.position_m, self.pdr.position());
        }
        out.carried = self.mount.carried();
        out.step = step;
        self.last_position = out.position_m;
    }

    /// `auto` has switched to the foot limits (`detector.auto_replay_s`): go
    /// back to the filter at the start of the current moving period and run
    /// its samples again with a foot's decisions ([`prewalk`]). Their outputs
    /// were given already and stay; the counters count them once.
    fn replay_prewalk(&mut self, force: bool) {
        let Some(mut pw) = self.prewalk.take() else { return };
        let Some((filter, items, speed)) = pw.take() else { return };
        let d = &self.cfg.detector;
        let run = force && d.auto_replay_run_window;
        let decisions = prewalk::foot_decisions(&items, d, &self.cfg.filters.gyro_lowpass, run);
        let floor = self.cfg.eskf.filter.zupt_sigma;
        if !force && !prewalk::contradicts_foot(&items, &speed, &decisions, d.auto_replay_lever_m, floor) {
            if d.auto_replay_run_s > 0.0 {
                // a walk's first stance will check the state; a run's will not come
                pw.wait_for_stance(filter, items, speed);
                self.prewalk = Some(pw);
            }
            return;
        }
        self.eskf = Some(filter);
        let stats = self.stats;
        for (p, r) in items.iter().zip(&decisions) {
            let p = Pending { gyr: r.gyr, ..*p };
            self.stage_b_eskf(&p, r.still, r.silly_still, false);
        }
        self.stats = stats;
        self.stats.prewalk_replays += 1;
        self.stats.prewalk_replayed_samples += items.len() as u64;
        if let Some(s) = self.smoother.as_mut() {
            // the state jumped: the smoother must not smooth across it
            s.break_chain();
        }
    }

    /// The sample's filtered field if it passes the strength gate (counted otherwise).
    fn gated_mag(&mut self, p: &Pending) -> Option<Vector3<f64>> {
        let m = p.mag_filtered?;
        let f = self.local_field?;
        let ok = attitude::field_passes_gate(&m, f, self.cfg.calibration.field_gate);
        if !ok {
            self.stats.mag_gate_rejections += 1;
        }
        ok.then_some(m)
    }

    /// Stage B of the `eskf` mode: propagate, and when still apply the zero-velocity,
    /// zero-angular-rate and heading updates. `gate`: the decision passes the
    /// slow-gait confirmation (not for a replayed pre-walk, whose decisions
    /// are a foot's by construction, nor for a decision given from outside).
    fn stage_b_eskf(&mut self, p: &Pending, still: bool, silly_still: bool, gate: bool) -> Output {
        let g = self.cfg.strapdown.gravity_mps2;
        let gated = self.gated_mag(p);
        let decl = self.cfg.calibration.declination_deg.to_radians();
        let singular_cos = self.singular_cos;
        let mag_heading = self.cfg.attitude.mag_heading;
        let zaru = self.cfg.eskf.filter.zaru && p.gyr.amax() < self.cfg.eskf.filter.zaru_max_dps;
        let (t_ref, zupt_sigma) = (self.cfg.eskf.zupt_statistic_ref, self.cfg.eskf.filter.zupt_sigma);
        let gyro_lowpass = self.cfg.eskf.gyro_lowpass;
        let (tilt_max_deg, tilt_first_s) =
            (self.cfg.eskf.still_tilt_max_deg, self.cfg.eskf.still_tilt_first_s);
        let q0 = self.q;
        let record = self.smoother.is_some();
        let f = self.eskf.get_or_insert_with(|| {
            let mut f = Eskf::new(self.cfg.eskf.filter, q0, g);
            f.record_steps(record);
            f
        });
        let mut next = prewalk::Next::Go;
        if let Some(pw) = self.prewalk.as_mut() {
            next = pw.record(p, still, silly_still, f, &self.cfg.detector);
        }
        let w_b = p.gyr.map(f64::to_radians);
        let w_prop = match gyro_lowpass {
            EskfGyroLowpass::All => w_b,
            EskfGyroLowpass::Sillystatus if silly_still => w_b,
            EskfGyroLowpass::Zaru | EskfGyroLowpass::Sillystatus => p.gyr_unfiltered.map(f64::to_radians),
        };
        let a = f.predict(&(p.acc * g), &w_prop, p.dt);
        let still =
            if gate { self.slow_gait.admit(still, silly_still, p.foot, f.v.norm(), p.dt) } else { still };
        // a stance feels gravity alone: in the first `still_tilt_first_s` of a
        // still run, a still that SillyStatus did not make is dropped where
        // the specific force leans from the vertical (a longer run is a
        // stance whatever the filter's tilt says, so a wrong tilt cannot lock
        // out the updates that would correct it)
        let still = if gate {
            self.still_run_s = if still { self.still_run_s + p.dt } else { 0.0 };
            still
                && !(p.foot
                    && !silly_still
                    && tilt_max_deg > 0.0
                    && self.still_run_s <= tilt_first_s
                    && a.x.hypot(a.y) > tilt_max_deg.to_radians().tan() * (a.z + g))
        } else {
            still
        };
        let singular = attitude::x_axis_within(&f.q, singular_cos);
        let use_mag = match mag_heading {
            MagHeading::Never => false,
            MagHeading::Still => still,
            MagHeading::Always => true,
        };
        let mut mag_heading_used = false;
        if use_mag
            && !singular
            && let Some(yaw) =
                gated.and_then(|m| attitude::yaw_from_mag(&attitude::remove_yaw(&f.q), &m, decl))
        {
            f.heading(yaw);
            mag_heading_used = true;
        }
        if still {
            let sigma = match p.window_statistic.filter(|t| t_ref > 0.0 && t.is_finite()) {
                Some(t) => zupt_sigma * (t / t_ref).sqrt().max(1.0),
                None => zupt_sigma,
            };
            f.zupt_with_sigma(sigma);
            if zaru {
                f.zaru(&w_b);
            }
        }
        f.stance_height(still);
        f.inject();
        // the filter is the foot's navigation on every mount (in the hand the
        // steps give the position and `auto` may still hand it to the foot,
        // exactly as `mount = "foot"` would have it): the foot's bound
        let vmax = self.cfg.strapdown.max_speed_foot_mps;
        let speed = f.v.norm();
        if speed > vmax {
            f.v *= vmax / speed;
            self.bounded_now = true;
        }
        match next {
            prewalk::Next::Go => {}
            prewalk::Next::Replay => self.prewalk_force = true,
            prewalk::Next::Drop => self.prewalk = None,
        }
        let (pos, vel, q) = (f.p, f.v, f.q);
        self.q = q;
        if singular {
            self.stats.singular_samples += 1;
        }
        if mag_heading_used {
            self.stats.mag_heading_updates += 1;
        }
        self.stats.outputs += 1;
        if still {
            self.stats.still_outputs += 1;
        }
        Output {
            index: p.index,
            time_s: p.time_s,
            position_m: pos,
            velocity_mps: vel,
            acc_nav_mps2: a,
            acc_nav_filtered_mps2: if still { Vector3::zeros() } else { a },
            attitude: q,
            gyr_dps: p.gyr,
            acc_g: p.acc,
            mag_ut: p.mag_filtered,
            still,
            silly_still,
            nn_raw: p.nn_raw,
            nn_filtered: p.nn_filtered,
            mag_heading_used,
            calibrating: false,
            carried: self.mount.carried(),
            step: None,
            speed_bounded: false,
        }
    }
}

/// Length of the start-up calibration window: `eskf.startup_s` in the `eskf`
/// mode, `calibration.startup_s` (the thesis' 2 s) otherwise.
fn startup_length(cfg: &Config) -> f64 {
    if cfg.mode == Mode::Eskf { cfg.eskf.startup_s } else { cfg.calibration.startup_s }
}

/// Whether the mode's still decision is SillyStatus with its fallback (the
/// `classical` decision of `stage_a`): the `zupt` mode, and `eskf` with the
/// `sillystatus` or `ann-fallback` detector. The rules that refine that
/// decision (`eskf.slow_gait_*`) act only there.
fn classical_decides(cfg: &Config) -> bool {
    cfg.mode == Mode::Zupt
        || (cfg.mode == Mode::Eskf
            && matches!(cfg.eskf.detector, EskfDetector::Sillystatus | EskfDetector::AnnFallback))
}

/// Run a whole recording through an engine with the smoother on
/// (`[eskf.smoother] enabled`), collecting the causal and the smoothed outputs
/// (the same samples, in the same order).
pub fn run_all_smoothed<'a>(
    engine: &mut Engine,
    samples: impl IntoIterator<Item = &'a Sample>,
) -> (Vec<Output>, Vec<Output>) {
    run_all_smoothed_with_still(engine, samples.into_iter().map(|s| (s, None)))
}

/// [`run_all_smoothed`] with a still decision per sample given from outside
/// (see [`Engine::step_with_still`]; `None` leaves the sample to the detector).
pub fn run_all_smoothed_with_still<'a>(
    engine: &mut Engine,
    samples: impl IntoIterator<Item = (&'a Sample, Option<bool>)>,
) -> (Vec<Output>, Vec<Output>) {
    let mut out = Vec::new();
    let mut smoothed = Vec::new();
    for (s, still) in samples {
        if let Some(o) = engine.step_with_still(s, still) {
            out.push(o);
        }
        smoothed.extend(std::iter::from_fn(|| engine.pop_smoothed()));
    }
    while let Some(o) = engine.finish() {
        out.push(o);
        smoothed.extend(std::iter::from_fn(|| engine.pop_smoothed()));
    }
    smoothed.extend(std::iter::from_fn(|| engine.pop_smoothed()));
    (out, smoothed)
}

/// Run a whole recording through a fresh engine, collecting every output.
pub fn run_all<'a>(engine: &mut Engine, samples: impl IntoIterator<Item = &'a Sample>) -> Vec<Output> {
    run_all_with_still(engine, samples.into_iter().map(|s| (s, None)))
}

/// [`run_all`] with a still decision per sample given from outside (see
/// [`Engine::step_with_still`]; `None` leaves the sample to the detector).
pub fn run_all_with_still<'a>(
    engine: &mut Engine,
    samples: impl IntoIterator<Item = (&'a Sample, Option<bool>)>,
) -> Vec<Output> {
    let mut out = Vec::new();
    for (s, still) in samples {
        if let Some(o) = engine.step_with_still(s, still) {
            out.push(o);
        }
    }
    while let Some(o) = engine.finish() {
        out.push(o);
    }
    out
}

#[cfg(test)]
mod tests;
