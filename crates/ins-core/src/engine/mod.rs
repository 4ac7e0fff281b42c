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
    ChainInput, LookAhead, MotionDetector, NetworkDetector, SlowGaitGate, StillChain, WindowDetector,
};
use crate::mount::{Carried, Change, Cues, FootStance, Mount, MountDecider, StandAnchor};
use crate::pdr::{Pdr, PdrStats};
use crate::smoother::{Smoother, SmootherStats};
use crate::strapdown::{Strapdown, linear_acceleration};
use crate::timing::{StepKind, Timing};
use crate::types::{Output, Sample};
use nalgebra::{UnitQuaternion, Vector2, Vector3};
use prewalk::Prewalk;

mod nav;
mod prewalk;
mod run;
mod stages;

pub use run::{run_all, run_all_smoothed, run_all_smoothed_with_still, run_all_with_still};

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
    /// The classical chain's fallback decision at this sample (the window
    /// detector's, or the network's with `eskf.detector = "ann-fallback"`).
    fallback_still: Option<bool>,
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
    /// SillyStatus with its fallback and run latch: the classical still decision.
    chain: StillChain,
    window: Option<WindowDetector>,
    network: Option<NetworkDetector>,
    lookahead: LookAhead<Pending>,
    last_detector_still: bool,
    /// `cos(attitude.singular_limit_deg)`, once per run rather than per sample.
    singular_cos: f64,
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
    /// Where a unit that stands began to stand (`auto`'s hold).
    stand: StandAnchor,
    /// The filter's velocity was bounded in this stage B.
    bounded_now: bool,
    /// The dead reckoning's step count at the previous sample.
    pdr_steps_seen: u64,
    /// Output = PDR position + this while `auto` is undecided in a walk of
    /// the steps.
    walk_offset: Option<Vector3<f64>>,
    /// Time of the last swing or rest, s.
    last_evidence_s: f64,
    /// `auto` held the output at the previous sample.
    held: bool,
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
            chain: StillChain::new(&cfg.detector),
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
            stand: StandAnchor::default(),
            bounded_now: false,
            pdr_steps_seen: 0,
            walk_offset: None,
            held: false,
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
        s.foot_profile_since = self.chain.switched_to_foot_at();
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
        self.chain.reset();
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

#[cfg(test)]
mod tests;
