//! Motion-state detectors: SillyStatus (6.3), the network detector wrapper
//! (scalar LKF + "NN status boundary", 6.4.1 and 7.2.3) and the look-ahead delay
//! of 6.3 step 2.

use crate::config::{DetectorConfig, KalmanConstants, LookaheadRule, Profile, SillyThresholds};
use crate::filters::{ScalarKalman, below_boundary};
use crate::types::Sample;
use nalgebra::Vector3;

/// One detector decision.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Detection {
    /// True when the detector judges the unit still.
    pub still: bool,
    /// Raw score (network output), when the detector has one.
    pub raw: Option<f64>,
    /// Filtered score, when the detector has one.
    pub filtered: Option<f64>,
}

/// A per-sample motion-state detector. Implementations are pure state machines:
/// `push` must not allocate or block.
pub trait MotionDetector: Send {
    /// Feed one calibrated body-frame sample (gyro bias removed).
    fn push(&mut self, sample: &Sample) -> Detection;
    /// Forget all history (after a recalibration or a gap).
    fn reset(&mut self);
}

/// A model producing a score per sample, −1 for still and +1 for moving as the
/// thesis' networks (5.2). The TDNN implements it.
pub trait ScoreModel: Send {
    /// Feed one calibrated sample, get the raw output.
    fn push(&mut self, sample: &Sample) -> f64;
    /// Forget the delay line.
    fn reset(&mut self);
}

/// The thesis' network state decision: raw output → scalar LKF → hard limit at
/// the boundary (still when the filtered output is below it).
pub struct NetworkDetector {
    model: Box<dyn ScoreModel>,
    kf: ScalarKalman,
    boundary: f64,
}

impl NetworkDetector {
    /// Wrap a score model.
    pub fn new(model: Box<dyn ScoreModel>, kf: KalmanConstants, boundary: f64) -> Self {
        NetworkDetector { model, kf: ScalarKalman::new(kf), boundary }
    }
}

impl MotionDetector for NetworkDetector {
    fn push(&mut self, sample: &Sample) -> Detection {
        let raw = self.model.push(sample);
        let filtered = self.kf.update(raw);
        Detection { still: below_boundary(filtered, self.boundary), raw: Some(raw), filtered: Some(filtered) }
    }

    fn reset(&mut self) {
        self.model.reset();
        self.kf.reset();
    }
}

/// SillyStatus (6.3, formulas 6.3.1–6.3.2): still when `| |a| − 1 g |` stays within
/// the acceleration limit and the largest absolute angular rate within the gyro
/// limit for `still_limit` consecutive samples.
///
/// The thesis writes δ_gyr = max(gyr_x, gyr_y, gyr_z); a fast negative rotation
/// would then pass as still, so the absolute values are compared (the physics).
/// With [`Profile::Auto`] the thresholds switch from the hand-held to the foot
/// set on foot dynamics (see [`crate::config`]).
#[derive(Debug, Clone)]
pub struct SillyStatus {
    cfg: DetectorConfig,
    active: SillyThresholds,
    switched_at: Option<u64>,
    count: u32,
    seen: u64,
}

impl SillyStatus {
    /// New detector from the configuration.
    pub fn new(cfg: &DetectorConfig) -> Self {
        let active = match cfg.profile {
            Profile::Foot => cfg.foot,
            Profile::Auto | Profile::Handheld => cfg.handheld,
        };
        SillyStatus { cfg: cfg.clone(), active, switched_at: None, count: 0, seen: 0 }
    }

    /// A detector on the foot limits whose previous sample was still: the
    /// replay of a moving period that began at the end of a still one
    /// (`engine::prewalk`).
    pub fn foot_after_still(cfg: &DetectorConfig) -> Self {
        let mut s = SillyStatus::new(&DetectorConfig { profile: Profile::Foot, ..cfg.clone() });
        s.count = s.active.still_limit;
        s
    }

    /// Thresholds in use now.
    pub fn thresholds(&self) -> SillyThresholds {
        self.active
    }

    /// Sample index at which `auto` switched to the foot profile, if it did.
    pub fn switched_to_foot_at(&self) -> Option<u64> {
        self.switched_at
    }

    /// Whether the foot thresholds are in use.
    pub fn is_foot(&self) -> bool {
        self.cfg.profile == Profile::Foot || self.switched_at.is_some()
    }

    /// Whether a single sample lies inside the limits.
    #[inline]
    pub fn within_limits(&self, gyr_dps: &Vector3<f64>, acc_g: &Vector3<f64>) -> bool {
        let d_acc = (acc_g.norm() - 1.0).abs();
        let d_gyr = gyr_dps.amax();
        d_acc <= self.active.acc_limit_g && d_gyr <= self.active.gyro_limit_dps
    }

    /// Feed one sample, get the decision.
    #[inline]
    pub fn push_vectors(&mut self, gyr_dps: &Vector3<f64>, acc_g: &Vector3<f64>) -> bool {
        self.seen += 1;
        if self.cfg.profile == Profile::Auto
            && self.switched_at.is_none()
            && (gyr_dps.norm() > self.cfg.auto_foot_gyro_dps || acc_g.norm() > self.cfg.auto_foot_acc_g)
        {
            self.switched_at = Some(self.seen - 1);
            self.active = self.cfg.foot;
        }
        if self.within_limits(gyr_dps, acc_g) {
            self.count = self.count.saturating_add(1);
        } else {
            self.count = 0;
        }
        self.count >= self.active.still_limit
    }
}

impl MotionDetector for SillyStatus {
    fn push(&mut self, sample: &Sample) -> Detection {
        Detection { still: self.push_vectors(&sample.gyr_dps, &sample.acc_g), raw: None, filtered: None }
    }

    fn reset(&mut self) {
        self.count = 0;
    }
}

/// What [`Handover`] reads of one sample besides the two decisions.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HandoverCues {
    /// The window detector's statistic, in its units (NaN without one).
    pub statistic: f64,
    /// The mounting is a foot's (SillyStatus' `foot` profile, or `auto`
    /// after foot dynamics).
    pub foot: bool,
    /// Magnitude of the sample's specific force, g.
    pub acc_norm_g: f64,
    /// Magnitude of its angular rate, deg/s.
    pub gyr_norm_dps: f64,
    /// Seconds since the previous sample.
    pub dt: f64,
}

/// The hand-over between SillyStatus and a window detector
/// (`detector.fallback_after_s`, docs/navigation.md "Fallback for runs"):
/// SillyStatus decides; the window detector's "still" counts once SillyStatus
/// has found no still for `after_s` (a run), until SillyStatus' next still
/// hands back; only a SillyStatus still that has lasted `min_still_s`
/// restarts the clock (a few samples within its limits at a run stance's
/// quietest instant do not hand back).
///
/// And a gait recogniser, the run latch (off unless configured; the
/// engine's defaults turn it on): a heel strike of at least `impact_g` of
/// specific force, which walking does not reach
/// ([`Handover::with_run_latch`]), or a stance that SillyStatus did not see
/// ([`Handover::with_missed_stance`]), hands over at once and keeps the
/// window detector in charge for `hold_s`, whatever SillyStatus finds
/// meanwhile (docs/navigation.md, "A run recogniser"); an impact counts only
/// shortly after a swing's rate ([`Handover::with_impact_swing`]). While the
/// latch holds, the engine also counts the running stance
/// ([`Handover::run_stance`]).
///
/// A pure state machine, O(1) per sample.
#[derive(Debug, Clone)]
pub struct Handover {
    after_s: f64,
    min_still_s: f64,
    /// Seconds since the last SillyStatus still that counted.
    quiet_s: f64,
    /// Length of SillyStatus' current still, seconds (0 while moving).
    silly_run_s: f64,
    /// Run latch: the impact that recognises a run, g (0 = off).
    run_impact_g: f64,
    /// Run latch: how long it holds after the last such impact, seconds.
    run_hold_s: f64,
    /// Seconds since the last impact of at least `run_impact_g`.
    since_impact_s: f64,
    /// Missed-stance trigger: the window statistic above this is a swing.
    miss_swing: f64,
    /// Missed-stance trigger: below this, after a swing, a stance candidate (0 = off).
    miss_stance: f64,
    /// A swing has been seen since the foot profile (the trigger is armed).
    armed: bool,
    /// Inside a stance candidate.
    in_stance: bool,
    /// SillyStatus has found a still of `min_still_s` inside the candidate.
    stance_found: bool,
    /// Running stance limits (`detector.run_still_gyro_dps`, 0 = off, and the
    /// foot's `acc_limit_g`) and the consecutive samples they need.
    run_still: SillyThresholds,
    /// Consecutive samples within the running stance limits.
    run_still_count: u32,
    /// Seconds since the last impact during which the foot is taken to be in
    /// contact (`detector.run_contact_s`; the specific-force limit is waived).
    contact_left_s: f64,
    run_contact_s: f64,
    /// An impact counts only within `impact_swing_s` after a rate of at
    /// least `impact_swing_dps` (0 = any impact): a heel strike ends a swing.
    impact_swing_dps: f64,
    impact_swing_s: f64,
    /// Seconds since the last rate of `impact_swing_dps` or more.
    since_swing_s: f64,
    /// The last sample was an impact that counted.
    impact_now: bool,
}

impl Handover {
    /// The hand-over of a detector configuration: `fallback_after_s`,
    /// `fallback_min_still_s`, the run latch (`run_impact_g`, `run_hold_s`)
    /// and its missed-stance trigger (`run_swing_statistic`,
    /// `run_stance_statistic`).
    pub fn from_config(d: &DetectorConfig) -> Self {
        let mut h = Handover::new(d.fallback_after_s, d.fallback_min_still_s)
            .with_run_latch(d.run_impact_g, d.run_hold_s)
            .with_missed_stance(d.run_swing_statistic, d.run_stance_statistic);
        h.run_still = SillyThresholds {
            acc_limit_g: d.foot.acc_limit_g,
            gyro_limit_dps: d.run_still_gyro_dps,
            still_limit: d.foot.still_limit,
        };
        h.run_contact_s = d.run_contact_s;
        h.with_impact_swing(d.run_impact_swing_dps, d.run_impact_swing_s)
    }

    /// The same where an impact counts only within `swing_s` after an
    /// angular rate (magnitude) of at least `swing_dps`: a heel strike ends a
    /// swing, a knock of a slowly moving foot does not. `swing_dps` 0 = off.
    pub fn with_impact_swing(mut self, swing_dps: f64, swing_s: f64) -> Self {
        self.impact_swing_dps = swing_dps;
        self.impact_swing_s = swing_s;
        self
    }

    /// Hand over after `after_s` seconds without a SillyStatus still of at
    /// least `min_still_s`.
    pub fn new(after_s: f64, min_still_s: f64) -> Self {
        Handover {
            after_s,
            min_still_s,
            quiet_s: 0.0,
            silly_run_s: 0.0,
            run_impact_g: 0.0,
            run_hold_s: 0.0,
            since_impact_s: f64::INFINITY,
            miss_swing: f64::INFINITY,
            miss_stance: 0.0,
            armed: false,
            in_stance: false,
            stance_found: false,
            run_still: SillyThresholds { acc_limit_g: 0.0, gyro_limit_dps: 0.0, still_limit: 1 },
            run_still_count: 0,
            contact_left_s: 0.0,
            run_contact_s: 0.0,
            impact_swing_dps: 0.0,
            impact_swing_s: 0.0,
            since_swing_s: f64::INFINITY,
            impact_now: false,
        }
    }

    /// The same with the run latch: a sample whose specific force reaches
    /// `impact_g` (a running heel strike; a foot mounting only) hands over at
    /// once, and the window detector stays in charge until `hold_s` after the
    /// last such sample; SillyStatus' stills meanwhile neither hand back nor
    /// restart the clock (in a run they are blips at a stance's quietest
    /// instant). `impact_g` 0 = off.
    pub fn with_run_latch(mut self, impact_g: f64, hold_s: f64) -> Self {
        self.run_impact_g = impact_g;
        self.run_hold_s = hold_s;
        self
    }

    /// The same with the missed-stance trigger of the run latch: once the
    /// window statistic has passed `swing` (a swing), a dip below `stance`
    /// is a stance candidate; when the statistic passes `swing` again (the
    /// next swing) and SillyStatus found no still of `min_still_s` inside
    /// the candidate, the stance was one SillyStatus cannot see (a run's) and
    /// the run latch is set as by an impact. A foot mounting only; `stance`
    /// 0 = off.
    pub fn with_missed_stance(mut self, swing: f64, stance: f64) -> Self {
        self.miss_swing = swing;
        self.miss_stance = stance;
        self
    }

    /// Whether the run latch holds now (a running heel strike less than
    /// `hold_s` ago).
    pub fn running(&self) -> bool {
        self.since_impact_s < self.run_hold_s
    }

    /// Start the clock again (the `auto` profile switched to the foot limits:
    /// motion before the first step does not count).
    pub fn restart_clock(&mut self) {
        self.quiet_s = 0.0;
    }

    /// Seconds since the last SillyStatus still that counted.
    pub fn quiet_s(&self) -> f64 {
        self.quiet_s
    }

    /// Whether the window detector's "still" counts now (the clock has run out).
    pub fn handed_over(&self) -> bool {
        self.quiet_s >= self.after_s
    }

    /// One sample: SillyStatus' and the window detector's decisions and the
    /// sample's cues (the window detector's "still" counts only for a foot:
    /// in a hand SHOE calls fluent motion still; the statistic, the force and
    /// the rate serve the run latch). Returns the combined decision.
    #[inline]
    pub fn push(&mut self, silly: bool, window: bool, cues: &HandoverCues) -> bool {
        let HandoverCues { statistic, foot, acc_norm_g, gyr_norm_dps, dt } = *cues;
        self.since_swing_s =
            if gyr_norm_dps >= self.impact_swing_dps { 0.0 } else { self.since_swing_s + dt };
        let after_swing = self.impact_swing_dps <= 0.0 || self.since_swing_s <= self.impact_swing_s;
        self.impact_now = self.run_impact_g > 0.0 && foot && acc_norm_g >= self.run_impact_g && after_swing;
        self.since_impact_s = if self.impact_now { 0.0 } else { self.since_impact_s + dt };
        self.silly_run_s = if silly { self.silly_run_s + dt } else { 0.0 };
        let long_still = silly && self.silly_run_s >= self.min_still_s;
        if self.miss_stance > 0.0 && foot {
            if statistic > self.miss_swing {
                if self.in_stance && !self.stance_found {
                    // the swing after a stance SillyStatus did not see
                    self.since_impact_s = 0.0;
                }
                self.armed = true;
                self.in_stance = false;
                self.stance_found = false;
            } else if self.armed && statistic < self.miss_stance {
                self.in_stance = true;
            }
            self.stance_found |= self.in_stance && long_still;
        }
        let running = self.running();
        let counts = long_still && !running;
        self.quiet_s = if counts { 0.0 } else { self.quiet_s + dt };
        silly || (window && foot && (self.handed_over() || running))
    }

    /// The decision of SillyStatus (`silly`) with its fallback (`fallback`:
    /// the window detector's or the network's decision, `None` without one):
    /// with a hand-over time ([`Handover::push`], which the `cues` serve),
    /// else the fallback's alone;
    /// SillyStatus alone without a fallback.
    #[inline]
    pub fn decide(&mut self, silly: bool, fallback: Option<bool>, cues: &HandoverCues) -> bool {
        match fallback {
            Some(still) if self.after_s > 0.0 => self.push(silly, still, cues),
            Some(still) => still,
            None => silly,
        }
    }

    /// The running stance (`detector.run_still_gyro_dps`, `run_contact_s`;
    /// docs/navigation.md "The running stance"): whether the sample (largest
    /// absolute rate `gyr_amax_dps`; its specific force and time step from
    /// the `cues` given to [`Handover::push`]) completes
    /// `still_limit` consecutive samples within SillyStatus' foot limits
    /// with the rate limit widened to `run_still_gyro_dps` (a running foot
    /// rolls through its short stance faster than a walking one). For
    /// `run_contact_s` after an impact that counted (a heel strike: the foot
    /// is on the floor) the specific-force limit is waived until the first
    /// such run of samples ends: the loaded sole shakes the unit by 0.1 g
    /// and more while the foot stays in place. Call once per sample, after
    /// [`Handover::push`] (whose impact it uses); the caller counts it only
    /// while [`Handover::running`]. False when off.
    #[inline]
    pub fn run_stance(&mut self, gyr_amax_dps: f64, cues: &HandoverCues) -> bool {
        let HandoverCues { acc_norm_g, dt, .. } = *cues;
        let l = self.run_still;
        if l.gyro_limit_dps <= 0.0 {
            return false;
        }
        if self.impact_now {
            self.contact_left_s = self.run_contact_s;
        } else {
            self.contact_left_s -= dt;
        }
        let contact = self.contact_left_s > 0.0;
        let within =
            gyr_amax_dps <= l.gyro_limit_dps && (contact || (acc_norm_g - 1.0).abs() <= l.acc_limit_g);
        if !within && self.run_still_count >= l.still_limit {
            // the stance after the impact ended
            self.contact_left_s = 0.0;
        }
        self.run_still_count = if within { self.run_still_count.saturating_add(1) } else { 0 };
        self.run_still_count >= l.still_limit
    }

    /// Forget the current stance (after a recalibration); the clock keeps running.
    pub fn reset(&mut self) {
        self.silly_run_s = 0.0;
    }
}

/// Confirmation of stances in a slow gait (`eskf.slow_gait_speed_mps`,
/// `slow_gait_window_s`, `slow_gait_min_still_s`; docs/navigation.md,
/// "Very slow gaits: confirming a stance").
///
/// An IMU cannot tell a foot at rest from one that glides at constant
/// velocity: in a very slow swing (a step of ~4 s, the foot at 0.1–0.3 m/s)
/// SillyStatus' foot limits are met for a few samples at a time, and each of
/// those zero-velocity updates takes a real velocity away. Such a glide
/// cannot last (a swing accelerates and turns), a stance does. So in a slow
/// gait — the filter's speed has not exceeded `speed_mps` for `window_s`
/// seconds, more than a step of the slowest gait — a run of still decisions
/// counts only once it has lasted `min_still_s`; its first `min_still_s`
/// are treated as motion (the update at the confirmation still removes the
/// velocity error, which does not change during a real stance). In a normal
/// walk or a run every stride's swing passes `speed_mps`, so nothing
/// changes. The test is decided at the start of a still run, for the whole
/// run, and applies to a foot mounting only. O(1) per sample, causal.
///
/// With `sillystatus_only` the window detector's fallback (made for runs,
/// whose stances SillyStatus cannot see) does not count in a slow gait
/// either: a still decision there needs SillyStatus' own. In a very slow
/// swing SillyStatus is silent for longer than `detector.fallback_after_s`,
/// and the adaptive detector, whose bar stands at its walking level, then
/// calls parts of the swing still (turning at 20–50 °/s, the foot at
/// 0.2–0.4 m/s).
#[derive(Debug, Clone)]
pub struct SlowGaitGate {
    speed_mps: f64,
    window_s: f64,
    min_still_s: f64,
    sillystatus_only: bool,
    /// Seconds since the speed last exceeded `speed_mps`.
    since_fast_s: f64,
    /// Length of the current run of still decisions, seconds (0 while moving).
    run_s: f64,
    /// The current still run began in a slow gait and must be confirmed.
    confirm: bool,
}

impl SlowGaitGate {
    /// A gate with the slow-gait speed, its window, the confirmation time
    /// and whether only SillyStatus' stills count in a slow gait;
    /// `speed_mps` 0 = off.
    pub fn new(speed_mps: f64, window_s: f64, min_still_s: f64, sillystatus_only: bool) -> Self {
        SlowGaitGate {
            speed_mps,
            window_s,
            min_still_s,
            sillystatus_only,
            since_fast_s: f64::INFINITY,
            run_s: 0.0,
            confirm: false,
        }
    }

    /// Whether the gate can change a decision at all.
    pub fn enabled(&self) -> bool {
        self.speed_mps > 0.0 && (self.min_still_s > 0.0 || self.sillystatus_only)
    }

    /// Whether the gait is slow now: the speed has stayed at or below
    /// `speed_mps` for `window_s` seconds (from the start, until a first
    /// faster sample).
    pub fn slow(&self) -> bool {
        self.since_fast_s >= self.window_s
    }

    /// One sample `dt` seconds after the previous one: the detector's still
    /// decision, SillyStatus' (both after the look-ahead), whether the
    /// mounting is a foot's, and the filter's speed before this sample's
    /// updates, m/s. Returns the decision to apply.
    #[inline]
    pub fn admit(&mut self, still: bool, silly: bool, foot: bool, speed_mps: f64, dt: f64) -> bool {
        if !self.enabled() {
            return still;
        }
        if speed_mps > self.speed_mps {
            self.since_fast_s = 0.0;
        } else {
            self.since_fast_s += dt;
        }
        let still = still && (silly || !self.sillystatus_only || !(foot && self.slow()));
        if !still {
            self.run_s = 0.0;
            return false;
        }
        if self.run_s == 0.0 {
            self.confirm = foot && self.slow();
        }
        self.run_s += dt;
        // half a sample of slack: time stamps jitter by a few per cent
        !self.confirm || self.run_s + 0.5 * dt >= self.min_still_s
    }

    /// Forget the current still run and the gait (a restarted calibration).
    pub fn reset(&mut self) {
        self.since_fast_s = f64::INFINITY;
        self.run_s = 0.0;
        self.confirm = false;
    }
}

/// An item in the look-ahead ring: the item, its two decisions, and per
/// decision the length of the still run ending at it.
type Waiting<T> = (T, [bool; 2], [u64; 2]);

/// The look-ahead delay of 6.3 step 2: items wait `n` samples and leave with
/// their decisions decided over the `n` decisions after them, by the
/// [`LookaheadRule`]:
///
/// - [`LookaheadRule::Erode`] (the thesis): an item leaves marked still only
///   if it and the `n` items after it were all judged still. Whenever the
///   state changes to moving, the samples just before the change are
///   therefore already processed as moving, which removes the detector's lag.
/// - [`LookaheadRule::Open`]: an item leaves marked still only if it lies in a
///   run of at least `n + 1` consecutive still decisions (the run may begin
///   before it), so short still runs are dropped and long ones kept whole.
///
/// At the end of a stream ([`LookAhead::finish`]) the future is unknown and
/// does not veto: an item is still if the rule holds over the items that
/// remain (for `open`: or its run lasts to the end of the stream).
///
/// Up to two decisions are carried per item (the mode's detector and SillyStatus),
/// each delayed the same way. The ring is allocated once.
#[derive(Debug, Clone)]
pub struct LookAhead<T: Copy> {
    n: usize,
    rule: LookaheadRule,
    /// Item, its decisions, and per decision the number of consecutive still
    /// decisions ending at it (0 when moving).
    ring: Vec<Option<Waiting<T>>>,
    head: usize,
    len: usize,
    /// Number of items pushed so far.
    pushed: u64,
    /// Index of the last item with a moving decision, per channel.
    last_moving: [Option<u64>; 2],
    /// Consecutive still decisions up to the newest item, per channel.
    run: [u64; 2],
}

impl<T: Copy> LookAhead<T> {
    /// Delay of `n` samples with the thesis' rule ([`LookaheadRule::Erode`]).
    pub fn new(n: usize) -> Self {
        Self::with_rule(n, LookaheadRule::Erode)
    }

    /// Delay of `n` samples with the given rule.
    pub fn with_rule(n: usize, rule: LookaheadRule) -> Self {
        LookAhead {
            n,
            rule,
            ring: vec![None; n + 1],
            head: 0,
            len: 0,
            pushed: 0,
            last_moving: [None, None],
            run: [0, 0],
        }
    }

    /// The delay in samples.
    pub fn delay(&self) -> usize {
        self.n
    }

    /// The rule in use.
    pub fn rule(&self) -> LookaheadRule {
        self.rule
    }

    /// Items waiting.
    pub fn len(&self) -> usize {
        self.len
    }

    /// True when nothing waits.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Push an item with its instantaneous decisions; returns the item leaving
    /// the delay line with its delayed decisions, once `n` items wait.
    #[inline]
    pub fn push(&mut self, item: T, still: [bool; 2]) -> Option<(T, [bool; 2])> {
        let idx = self.pushed;
        for ((run, last), &s) in self.run.iter_mut().zip(&mut self.last_moving).zip(&still) {
            if s {
                *run = run.saturating_add(1);
            } else {
                *run = 0;
                *last = Some(idx);
            }
        }
        let cap = self.ring.len();
        let slot = (self.head + self.len) % cap;
        self.ring[slot] = Some((item, still, self.run));
        self.len += 1;
        self.pushed += 1;
        if self.len > self.n { self.pop() } else { None }
    }

    /// Drain one waiting item at the end of a stream: the future is unknown, so
    /// the rule is applied over the items still waiting.
    pub fn finish(&mut self) -> Option<(T, [bool; 2])> {
        if self.len == 0 { None } else { self.pop() }
    }

    fn pop(&mut self) -> Option<(T, [bool; 2])> {
        let idx = self.pushed - self.len as u64;
        let delayed = match self.rule {
            LookaheadRule::Erode => [0, 1].map(|c| self.last_moving[c].is_none_or(|m| m < idx)),
            LookaheadRule::Open => self.open_decisions()?,
        };
        let (item, _, _) = self.ring[self.head].take()?;
        self.head = (self.head + 1) % self.ring.len();
        self.len -= 1;
        Some((item, delayed))
    }

    /// The `open` rule's decisions for the oldest waiting item. Kept out of
    /// line: the thesis' `erode` rule, the default, is on every sample's path
    /// (inlined, this scan made `pipeline_step` 5 % slower).
    #[inline(never)]
    fn open_decisions(&self) -> Option<[bool; 2]> {
        let (_, still, run_back) = self.ring[self.head].as_ref()?;
        let cap = self.ring.len();
        Some([0, 1].map(|c| {
            if !still[c] {
                return false;
            }
            // consecutive still decisions from this item on, among those waiting
            let ahead = (0..self.len)
                .take_while(|&k| self.ring[(self.head + k) % cap].as_ref().is_some_and(|e| e.1[c]))
                .count() as u64;
            // the run is `run_back + ahead - 1` long; it must reach `n + 1`
            ahead == self.len as u64 || run_back[c] + ahead > self.n as u64 + 1
        }))
    }

    /// Drop everything waiting (after a reset).
    pub fn clear(&mut self) {
        for s in &mut self.ring {
            *s = None;
        }
        self.head = 0;
        self.len = 0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn v(x: f64, y: f64, z: f64) -> Vector3<f64> {
        Vector3::new(x, y, z)
    }

    #[test]
    fn slow_gait_gate_confirms_stances_only_in_a_slow_gait() {
        let dt = 0.005;
        // off: every decision passes
        let mut off = SlowGaitGate::new(0.0, 2.0, 0.05, true);
        assert!(off.admit(true, true, true, 0.0, dt));
        let mut g = SlowGaitGate::new(0.8, 2.0, 0.05, false);
        // from the start the gait counts as slow: a still run is confirmed
        // after 0.05 s (10 samples), its first 9 samples count as motion
        let run: Vec<bool> = (0..20).map(|_| g.admit(true, true, true, 0.0, dt)).collect();
        assert_eq!(run.iter().filter(|s| !**s).count(), 9, "{run:?}");
        assert!(run[9..].iter().all(|s| *s));
        // a 5-sample blip in a slow swing is dropped whole
        assert!(!g.admit(false, false, true, 0.2, dt));
        assert!((0..5).all(|_| !g.admit(true, true, true, 0.2, dt)));
        assert!(!g.admit(false, false, true, 0.2, dt));
        // a normal swing (1.5 m/s) makes the gait fast: the next stance
        // counts from its first sample
        for _ in 0..100 {
            g.admit(false, false, true, 1.5, dt);
        }
        assert!(!g.slow());
        assert!(g.admit(true, true, true, 0.0, dt));
        // the decision holds for the whole run, even once the window passes
        for _ in 0..600 {
            assert!(g.admit(true, true, true, 0.0, dt));
        }
        assert!(g.slow());
        // 3 s below the speed: slow again; a hand (not a foot) is never gated
        assert!(!g.admit(false, false, true, 0.3, dt));
        assert!(g.admit(true, true, false, 0.0, dt));
        assert!(!g.admit(false, false, false, 0.3, dt));
        assert!(!g.admit(true, true, true, 0.0, dt));
        g.reset();
        assert!(g.slow());
    }

    #[test]
    fn slow_gait_gate_takes_only_sillystatus_stills_in_a_slow_gait() {
        let dt = 0.005;
        let mut g = SlowGaitGate::new(1.0, 2.0, 0.0, true);
        // slow gait (from the start): the window detector's still alone is motion
        assert!(!g.admit(true, false, true, 0.2, dt));
        assert!(g.admit(true, true, true, 0.2, dt));
        // a hand is not gated
        assert!(g.admit(true, false, false, 0.2, dt));
        // after a fast swing the fallback's stills count again (a run)
        assert!(!g.admit(false, false, true, 3.0, dt));
        assert!(g.admit(true, false, true, 0.0, dt));
        // without the option (and no confirmation time) the gate is off
        let mut h = SlowGaitGate::new(1.0, 2.0, 0.0, false);
        assert!(!h.enabled());
        assert!(h.admit(true, false, true, 0.2, dt));
    }

    #[test]
    fn sillystatus_needs_still_limit_consecutive_samples() {
        let cfg = DetectorConfig { profile: Profile::Handheld, ..Default::default() };
        let mut s = SillyStatus::new(&cfg);
        let g = v(0.0, 0.0, 1.0);
        let decisions: Vec<bool> = (0..6).map(|_| s.push_vectors(&v(0.5, -0.5, 0.1), &g)).collect();
        assert_eq!(decisions, [false, false, false, true, true, true]);
        // one sample out of range resets the count
        assert!(!s.push_vectors(&v(0.0, -2.5, 0.0), &g), "negative rate beyond the limit is motion");
        assert!(!s.push_vectors(&v(0.0, 0.0, 0.0), &v(0.0, 0.0, 1.02)));
        for _ in 0..3 {
            assert!(!s.push_vectors(&v(0.0, 0.0, 0.0), &g));
        }
        assert!(s.push_vectors(&v(0.0, 0.0, 0.0), &g));
    }

    #[test]
    fn auto_profile_switches_on_foot_dynamics_once() {
        let mut s = SillyStatus::new(&DetectorConfig::default());
        assert!(!s.is_foot());
        let g = v(0.0, 0.0, 1.0);
        for _ in 0..10 {
            s.push_vectors(&v(5.0, 0.0, 0.0), &g);
        }
        assert!(!s.is_foot());
        s.push_vectors(&v(300.0, 0.0, 0.0), &g);
        assert_eq!(s.switched_to_foot_at(), Some(10));
        assert_eq!(s.thresholds().gyro_limit_dps, 20.0);
        let d: Vec<bool> = (0..4).map(|_| s.push_vectors(&v(5.0, 0.0, 0.0), &v(0.0, 0.0, 1.03))).collect();
        assert_eq!(d, [false, false, false, true]);
    }

    /// The hand-over's cues of one sample.
    fn cues(statistic: f64, foot: bool, acc_norm_g: f64, gyr_norm_dps: f64, dt: f64) -> HandoverCues {
        HandoverCues { statistic, foot, acc_norm_g, gyr_norm_dps, dt }
    }

    /// Feed `(silly, window)` pairs at 100 Hz to a foot-mounted hand-over.
    fn handover_run(h: &mut Handover, seq: &[(bool, bool)]) -> Vec<bool> {
        seq.iter().map(|&(s, w)| h.push(s, w, &cues(0.0, true, 1.0, 0.0, 0.01))).collect()
    }

    #[test]
    fn handover_counts_the_window_detector_after_the_silence() {
        let mut h = Handover::new(0.05, 0.0);
        // SillyStatus still: still; then 5 samples of silence (0.05 s) with the
        // window detector still: it counts from the 5th on
        let d =
            handover_run(&mut h, &[(true, true), (false, true), (false, true), (false, true), (false, true)]);
        assert_eq!(d, [true, false, false, false, false]);
        assert!(!h.handed_over());
        assert_eq!(
            handover_run(&mut h, &[(false, true), (false, false), (false, true)]),
            [true, false, true]
        );
        // any SillyStatus still hands back
        assert_eq!(handover_run(&mut h, &[(true, true), (false, true)]), [true, false]);
        // never for a hand
        let mut hand = Handover::new(0.0, 0.0);
        assert!(!hand.push(false, true, &cues(0.0, false, 1.0, 0.0, 0.01)));
        assert!(hand.push(false, true, &cues(0.0, true, 1.0, 0.0, 0.01)));
        h.restart_clock();
        assert_eq!(h.quiet_s(), 0.0);
    }

    #[test]
    fn handover_ignores_short_sillystatus_stills() {
        // stills shorter than 0.03 s (3 samples at 100 Hz) do not restart the clock
        let mut h = Handover::new(0.05, 0.03);
        let silent = [(false, false); 5];
        handover_run(&mut h, &silent);
        assert!(h.handed_over());
        // a 2-sample still: still itself, but the fallback stays in charge
        assert_eq!(handover_run(&mut h, &[(true, false), (true, false), (false, true)]), [true, true, true]);
        assert!(h.handed_over());
        // a 3-sample still counts: the window detector waits again
        assert_eq!(
            handover_run(&mut h, &[(true, false), (true, false), (true, false), (false, true)]),
            [true, true, true, false]
        );
        assert!(!h.handed_over());
        // with 0 every still sample counts
        let mut any = Handover::new(0.05, 0.0);
        handover_run(&mut any, &silent);
        assert_eq!(handover_run(&mut any, &[(true, false), (false, true)]), [true, false]);
    }

    #[test]
    fn handover_run_latch_hands_over_at_a_running_impact() {
        // clock far away (10 s); the latch holds 0.05 s (5 samples at 100 Hz)
        let mut h = Handover::new(10.0, 0.0).with_run_latch(7.0, 0.05);
        let push = |h: &mut Handover, silly: bool, window: bool, acc_g: f64| {
            h.push(silly, window, &cues(0.0, true, acc_g, 0.0, 0.01))
        };
        // walking heel strikes below the limit: the window detector waits
        assert!(!push(&mut h, false, true, 6.9));
        assert!(!h.running());
        // a running impact: the window detector's still counts at once, for 0.05 s
        assert!(!push(&mut h, false, false, 7.5));
        assert!(h.running());
        let d: Vec<bool> = (0..6).map(|_| push(&mut h, false, true, 1.1)).collect();
        assert_eq!(d, [true, true, true, true, false, false]);
        assert!(!h.running());
        // SillyStatus' stills inside the latch keep the clock running
        push(&mut h, false, false, 8.0);
        let before = h.quiet_s();
        assert!(push(&mut h, true, false, 1.0));
        assert!(h.quiet_s() > before);
        // outside it they restart the clock as before
        for _ in 0..6 {
            push(&mut h, false, false, 1.0);
        }
        assert!(push(&mut h, true, false, 1.0));
        assert_eq!(h.quiet_s(), 0.0);
        // not in a hand, and off with impact_g 0
        let mut hand = Handover::new(10.0, 0.0).with_run_latch(7.0, 1.0);
        hand.push(false, false, &cues(0.0, false, 9.0, 0.0, 0.01));
        assert!(!hand.running());
        assert!(!hand.push(false, true, &cues(0.0, true, 1.0, 0.0, 0.01)));
        let mut off = Handover::new(10.0, 0.0);
        off.push(false, false, &cues(0.0, true, 12.0, 0.0, 0.01));
        assert!(!off.running());
        assert!(!off.push(false, true, &cues(0.0, true, 1.0, 0.0, 0.01)));
    }

    #[test]
    fn handover_counts_only_impacts_that_end_a_swing() {
        // an impact counts within 0.05 s after a rate of 250 deg/s
        let mut h = Handover::new(10.0, 0.0).with_run_latch(7.0, 1.0).with_impact_swing(250.0, 0.05);
        // a knock of a slowly turning foot (100 deg/s): no run
        h.push(false, false, &cues(0.0, true, 1.0, 100.0, 0.01));
        h.push(false, false, &cues(0.0, true, 8.0, 120.0, 0.01));
        assert!(!h.running());
        // a swing at 400 deg/s, then the heel strike 0.03 s later: a run
        h.push(false, false, &cues(0.0, true, 1.0, 400.0, 0.01));
        for _ in 0..2 {
            h.push(false, false, &cues(0.0, true, 1.5, 150.0, 0.01));
        }
        h.push(false, false, &cues(0.0, true, 8.0, 200.0, 0.01));
        assert!(h.running());
        // too long after the swing (0.1 s): none
        let mut late = Handover::new(10.0, 0.0).with_run_latch(7.0, 1.0).with_impact_swing(250.0, 0.05);
        late.push(false, false, &cues(0.0, true, 1.0, 400.0, 0.01));
        for _ in 0..10 {
            late.push(false, false, &cues(0.0, true, 1.5, 100.0, 0.01));
        }
        late.push(false, false, &cues(0.0, true, 8.0, 100.0, 0.01));
        assert!(!late.running());
        // swing_dps 0: any impact, as before
        let mut any = Handover::new(10.0, 0.0).with_run_latch(7.0, 1.0);
        any.push(false, false, &cues(0.0, true, 8.0, 0.0, 0.01));
        assert!(any.running());
    }

    #[test]
    fn the_running_stance_widens_the_rate_limit_and_waives_the_force_after_a_heel_strike() {
        let d = DetectorConfig {
            run_still_gyro_dps: 50.0,
            run_contact_s: 0.1,
            run_impact_swing_dps: 0.0,
            ..DetectorConfig::default()
        };
        let n = d.foot.still_limit as usize;
        let mut h = Handover::from_config(&d);
        // step: (rate deg/s, |a| g); push first (it sees the impact), then the stance
        let step = |h: &mut Handover, w: f64, a: f64| {
            let c = cues(f64::NAN, true, a, w, 0.01);
            h.push(false, false, &c);
            h.run_stance(w, &c)
        };
        // 40 deg/s within 0.05 g: a running stance after `still_limit` samples
        let s: Vec<bool> = (0..n + 1).map(|_| step(&mut h, 40.0, 1.02)).collect();
        assert!(s[..n - 1].iter().all(|&x| !x) && s[n - 1] && s[n], "{s:?}");
        // 60 deg/s or 0.1 g off: not
        assert!(!(0..n + 1).any(|_| step(&mut h, 60.0, 1.0)));
        assert!(!(0..n + 1).any(|_| step(&mut h, 10.0, 1.1)));
        // right after a heel strike (7 g) the foot is on the floor: 0.1 g is allowed ...
        step(&mut h, 300.0, 8.0);
        let s: Vec<bool> = (0..n + 1).map(|_| step(&mut h, 10.0, 1.1)).collect();
        assert!(s[n - 1] && s[n], "{s:?}");
        // ... until that stance ends: the next one needs the force limit again
        step(&mut h, 300.0, 1.5);
        assert!(!(0..n + 1).any(|_| step(&mut h, 10.0, 1.1)));
        // and only for `run_contact_s` (0.1 s) after the strike
        step(&mut h, 300.0, 8.0);
        for _ in 0..12 {
            step(&mut h, 300.0, 1.5);
        }
        assert!(!(0..n + 1).any(|_| step(&mut h, 10.0, 1.1)));
        // off with run_still_gyro_dps 0
        let mut off = Handover::from_config(&DetectorConfig { run_still_gyro_dps: 0.0, ..d });
        assert!(!(0..n + 1).any(|_| off.run_stance(0.0, &cues(f64::NAN, true, 1.0, 0.0, 0.01))));
    }

    #[test]
    fn handover_missed_stance_sets_the_run_latch() {
        // swing above 100, stance candidates below 10; latch 0.05 s
        let mut h = Handover::new(10.0, 0.0).with_run_latch(0.0, 0.05).with_missed_stance(100.0, 10.0);
        let push = |h: &mut Handover, silly: bool, window: bool, t: f64| {
            h.push(silly, window, &cues(t, true, 1.0, 0.0, 0.01))
        };
        // a dip before any swing (standing, the pre-walk) is no candidate
        push(&mut h, false, true, 5.0);
        push(&mut h, false, false, 500.0);
        assert!(!h.running());
        // a walking stance: SillyStatus finds it, the next swing sets nothing
        push(&mut h, false, true, 5.0);
        assert!(push(&mut h, true, true, 1.0));
        push(&mut h, false, false, 50.0);
        push(&mut h, false, false, 500.0);
        assert!(!h.running());
        // a running stance: the window detector sees it, SillyStatus does not;
        // it does not count yet (the clock is far) but the next swing latches
        assert!(!push(&mut h, false, true, 5.0));
        assert!(!push(&mut h, false, true, 8.0));
        assert!(!h.running());
        push(&mut h, false, false, 500.0);
        assert!(h.running());
        // the next stance is the window detector's
        assert!(push(&mut h, false, true, 5.0));
        // a shallow dip (never below the stance level) is no candidate
        let mut g = Handover::new(10.0, 0.0).with_run_latch(0.0, 0.05).with_missed_stance(100.0, 10.0);
        for t in [500.0, 50.0, 20.0, 500.0] {
            g.push(false, false, &cues(t, true, 1.0, 0.0, 0.01));
        }
        assert!(!g.running());
        // not in a hand, and off with stance 0
        for (foot, stance) in [(false, 10.0), (true, 0.0)] {
            let mut o = Handover::new(10.0, 0.0).with_run_latch(0.0, 0.05).with_missed_stance(100.0, stance);
            for t in [500.0, 5.0, 500.0] {
                o.push(false, false, &cues(t, foot, 1.0, 0.0, 0.01));
            }
            assert!(!o.running(), "foot {foot}, stance {stance}");
        }
    }

    #[test]
    fn lookahead_marks_samples_before_motion_as_moving() {
        let mut la = LookAhead::new(2);
        let states = [true, true, true, true, false, true, true, true];
        let mut out = vec![];
        for (i, &s) in states.iter().enumerate() {
            if let Some((item, d)) = la.push(i, [s, true]) {
                out.push((item, d[0]));
            }
        }
        while let Some((item, d)) = la.finish() {
            out.push((item, d[0]));
        }
        let items: Vec<usize> = out.iter().map(|x| x.0).collect();
        assert_eq!(items, (0..8).collect::<Vec<_>>());
        let still: Vec<bool> = out.iter().map(|x| x.1).collect();
        // items 2 and 3 see the motion at 4 within their look-ahead of 2
        assert_eq!(still, [true, true, false, false, false, true, true, true]);
    }

    /// Run `states` through a look-ahead of `n` with `rule`, draining at the end.
    fn delayed(n: usize, rule: LookaheadRule, states: &[bool]) -> Vec<bool> {
        let mut la = LookAhead::with_rule(n, rule);
        let mut out = vec![];
        for (i, &s) in states.iter().enumerate() {
            if let Some((item, d)) = la.push(i, [s, !s]) {
                assert_eq!(item, out.len(), "items leave in order");
                out.push(d);
            }
        }
        while let Some((item, d)) = la.finish() {
            assert_eq!(item, out.len());
            out.push(d);
        }
        assert_eq!(out.len(), states.len());
        out.iter().map(|d| d[0]).collect()
    }

    /// The morphological opening with a run of `n + 1`, written out plainly:
    /// still where some window of `n + 1` samples containing the sample is
    /// all still (windows may run past the end: the unknown future does not veto).
    fn opening_reference(n: usize, states: &[bool]) -> Vec<bool> {
        let len = states.len();
        (0..len)
            .map(|t| {
                (t.saturating_sub(n)..=t).any(|start| (start..(start + n + 1).min(len)).all(|k| states[k]))
            })
            .collect()
    }

    #[test]
    fn lookahead_open_keeps_long_stances_whole_and_drops_short_runs() {
        let (t, f) = (true, false);
        // runs of still: 5 (kept whole), 2 (dropped), 3 (= n + 1, kept), 1 (dropped)
        let states = [t, t, t, t, t, f, t, t, f, f, t, t, t, f, t, f, f];
        let open = delayed(2, LookaheadRule::Open, &states);
        assert_eq!(open, [t, t, t, t, t, f, f, f, f, f, t, t, t, f, f, f, f]);
        // the thesis' rule erodes every run instead
        let erode = delayed(2, LookaheadRule::Erode, &states);
        assert_eq!(erode, [t, t, t, f, f, f, f, f, f, f, t, f, f, f, f, f, f]);
        // at n = 0 both are transparent
        assert_eq!(delayed(0, LookaheadRule::Open, &states), states);
    }

    #[test]
    fn lookahead_open_equals_the_opening_on_random_decisions() {
        let mut x = 0x2545_f491_4f6c_dd1du64;
        for n in [1, 3, 4, 8, 16] {
            let states: Vec<bool> = (0..400)
                .map(|_| {
                    x ^= x << 13;
                    x ^= x >> 7;
                    x ^= x << 17;
                    x % 7 < 5
                })
                .collect();
            let got = delayed(n, LookaheadRule::Open, &states);
            assert_eq!(got, opening_reference(n, &states), "n = {n}");
            // opening never adds still and never removes more than erosion does
            let erode = delayed(n, LookaheadRule::Erode, &states);
            for k in 0..states.len() {
                assert!(!got[k] || states[k], "n = {n}, sample {k}");
                assert!(got[k] || !erode[k], "n = {n}, sample {k}");
            }
        }
    }

    #[test]
    fn lookahead_open_decides_each_channel_on_its_own() {
        let mut la = LookAhead::with_rule(1, LookaheadRule::Open);
        let input = [[true, false], [true, true], [false, true], [true, false]];
        let mut out: Vec<[bool; 2]> = input.iter().filter_map(|&s| la.push((), s)).map(|x| x.1).collect();
        out.extend(std::iter::from_fn(|| la.finish()).map(|x| x.1));
        assert_eq!(out, [[true, false], [true, true], [false, true], [true, false]]);
        assert_eq!(la.rule(), LookaheadRule::Open);
    }

    #[test]
    fn lookahead_zero_is_transparent() {
        let mut la = LookAhead::new(0);
        assert_eq!(la.push(7, [false, true]), Some((7, [false, true])));
        assert_eq!(la.push(8, [true, true]), Some((8, [true, true])));
        assert_eq!(la.finish(), None);
    }

    struct Const(f64);
    impl ScoreModel for Const {
        fn push(&mut self, _: &Sample) -> f64 {
            self.0
        }
        fn reset(&mut self) {}
    }

    #[test]
    fn network_detector_filters_and_applies_boundary() {
        let mut d =
            NetworkDetector::new(Box::new(Const(-1.0)), KalmanConstants { p0: 1.0, q: 0.5, r: 2.0 }, -0.99);
        let det = d.push(&Sample::default());
        assert_eq!(det.raw, Some(-1.0));
        assert!(det.still);
        let mut d =
            NetworkDetector::new(Box::new(Const(-0.9)), KalmanConstants { p0: 1.0, q: 0.5, r: 2.0 }, -0.99);
        assert!(!d.push(&Sample::default()).still);
    }
}

/// The classical zero-velocity detectors of the foot-mounted literature, as in
/// pyshoe (Wagstaff et al. 2020) and OpenShoe (Skog et al. 2010), over a sliding
/// window of `W` samples (accelerometer in m/s², gyroscope in rad/s):
///
/// - SHOE (stance hypothesis optimal detection, the GLRT):
///   `T = 1/W Σ [ ‖a_k − g·ā/‖ā‖‖² / σ_a² + ‖ω_k‖² / σ_ω² ]`
/// - ARED (angular rate energy): `T = 1/W Σ ‖ω_k‖²`
/// - AMVD (acceleration moving variance): `T = 1/W Σ ‖a_k − ā‖²`
/// - MBGTD (memory-based graph-theoretic detector, after Ramanandan, Chen and
///   Farrell 2012 as pyshoe compares it): the window's accelerations are the
///   nodes of a graph with an edge wherever two lie within γ of each other;
///   still when the graph is complete, i.e. `T = max_{i,j} ‖a_i − a_j‖ < γ`.
///   (Written from the published description; pyshoe's code was not at hand.)
/// - adaptive: the SHOE statistic against a threshold that follows the gait
///   (see [`crate::config::AdaptiveConfig`]).
///
/// Still when `T < γ`. The sums are kept incrementally (`Σ‖a‖²`, `Σa`, `Σ‖ω‖²`),
/// so a step costs O(1) whatever the window (MBGTD: O(W²), W = 5 by default);
/// the window ring is allocated once.
#[derive(Debug, Clone)]
pub struct WindowDetector {
    kind: crate::config::DetectorKind,
    cfg: crate::config::ClassicalConfig,
    adaptive: crate::config::AdaptiveConfig,
    /// Running minimum of the statistic (adaptive kind).
    floor: f64,
    /// Adaptive kind: seconds since the last still decision.
    since_still_s: f64,
    /// Adaptive kind: the last two steps `dt` and their rise factors (the
    /// power is computed again only for a new step: once at a fixed rate, and
    /// twice for millisecond stamps that alternate between two steps; see
    /// `push_vectors` for what counts as the same step).
    rise: [(f64, f64); 2],
    /// `1/σ_a²` and `1/σ_ω²` of the SHOE statistic, (m/s²)⁻² and (rad/s)⁻².
    inv_sigma2: (f64, f64),
    /// [`Self::statistic`] after the last [`Self::push_vectors`].
    last_statistic: f64,
    gravity: f64,
    acc: Vec<Vector3<f64>>,
    w2: Vec<f64>,
    next: usize,
    len: usize,
    /// `1 / len`.
    inv_len: f64,
    sum_a: Vector3<f64>,
    sum_a2: f64,
    sum_w2: f64,
    last_t: f64,
}

impl WindowDetector {
    /// New detector of `kind` (not `Sillystatus`) with gravity magnitude `gravity` (m/s²).
    pub fn new(
        kind: crate::config::DetectorKind,
        cfg: &crate::config::ClassicalConfig,
        gravity: f64,
    ) -> Self {
        Self::with_adaptive(kind, cfg, &crate::config::AdaptiveConfig::default(), gravity)
    }

    /// New detector with the settings of the adaptive threshold (used by `kind = Adaptive`).
    pub fn with_adaptive(
        kind: crate::config::DetectorKind,
        cfg: &crate::config::ClassicalConfig,
        adaptive: &crate::config::AdaptiveConfig,
        gravity: f64,
    ) -> Self {
        let w = cfg.window.max(1) as usize;
        let sigma_a =
            if kind == crate::config::DetectorKind::Adaptive { adaptive.sigma_a } else { cfg.shoe_sigma_a };
        WindowDetector {
            kind,
            cfg: *cfg,
            adaptive: *adaptive,
            floor: f64::INFINITY,
            since_still_s: 0.0,
            rise: [(f64::NAN, 1.0); 2],
            inv_sigma2: (1.0 / (sigma_a * sigma_a), 1.0 / (cfg.shoe_sigma_w * cfg.shoe_sigma_w)),
            last_statistic: f64::INFINITY,
            gravity,
            acc: vec![Vector3::zeros(); w],
            w2: vec![0.0; w],
            next: 0,
            len: 0,
            inv_len: f64::INFINITY,
            sum_a: Vector3::zeros(),
            sum_a2: 0.0,
            sum_w2: 0.0,
            last_t: 0.0,
        }
    }

    /// The test statistic of the current window.
    // Inlined into `push_vectors`, so that the sums just updated stay in
    // registers: reading them back from memory stalled on store forwarding.
    #[inline(always)]
    pub fn statistic(&self) -> f64 {
        use crate::config::DetectorKind;
        if self.len == 0 {
            return f64::INFINITY;
        }
        let inv_n = self.inv_len;
        // Written for the per-sample cost (no division, one square root):
        // Σ‖a − ā‖² = Σ‖a‖² − ‖Σa‖²/n and Σ‖a − g â‖² = Σ‖a‖² − 2 g ‖Σa‖ + n g²
        // (â = Σa/‖Σa‖), 1/n and the noise weights as precomputed reciprocals.
        match self.kind {
            DetectorKind::Ared => self.sum_w2 * inv_n,
            DetectorKind::Amvd => (self.sum_a2 - self.sum_a.norm_squared() * inv_n).max(0.0) * inv_n,
            DetectorKind::Mbgtd => self.largest_distance(),
            DetectorKind::Shoe | DetectorKind::Sillystatus | DetectorKind::Adaptive => {
                let g = self.gravity;
                let n = self.len as f64;
                let acc_term = (self.sum_a2 - 2.0 * g * self.sum_a.norm() + n * g * g).max(0.0);
                let (inv_a, inv_w) = self.inv_sigma2;
                (acc_term * inv_a + self.sum_w2 * inv_w) * inv_n
            }
        }
    }

    /// MBGTD's statistic: the largest distance between two accelerations of the window.
    #[inline(never)]
    fn largest_distance(&self) -> f64 {
        let mut d2 = 0.0f64;
        for i in 0..self.len {
            for j in 0..i {
                d2 = d2.max((self.acc[i] - self.acc[j]).norm_squared());
            }
        }
        d2.sqrt()
    }

    /// The statistic as of the last sample fed (what [`Self::statistic`] returns
    /// then, without computing it again).
    pub fn last_statistic(&self) -> f64 {
        self.last_statistic
    }

    /// The threshold the current statistic is compared with.
    pub fn threshold(&self) -> f64 {
        use crate::config::DetectorKind;
        match self.kind {
            DetectorKind::Ared => self.cfg.ared_gamma,
            DetectorKind::Amvd => self.cfg.amvd_gamma,
            DetectorKind::Mbgtd => self.cfg.mbgtd_gamma,
            DetectorKind::Shoe | DetectorKind::Sillystatus => self.cfg.shoe_gamma,
            DetectorKind::Adaptive => {
                let a = &self.adaptive;
                // before the first full window the floor is unknown: the lowest bar
                if self.floor.is_finite() {
                    (a.factor * self.floor).clamp(a.gamma_min, a.gamma_max)
                } else {
                    a.gamma_min
                }
            }
        }
    }

    /// Feed one calibrated sample (deg/s, g) that follows the previous one by
    /// `dt` seconds; returns the decision.
    pub fn push_vectors(&mut self, gyr_dps: &Vector3<f64>, acc_g: &Vector3<f64>, dt: f64) -> bool {
        let a = acc_g * self.gravity;
        const RAD_PER_DEG_SQ: f64 = (std::f64::consts::PI / 180.0) * (std::f64::consts::PI / 180.0);
        let w2 = gyr_dps.norm_squared() * RAD_PER_DEG_SQ;
        if self.len == self.acc.len() {
            let old = self.acc[self.next];
            self.sum_a -= old;
            self.sum_a2 -= old.norm_squared();
            self.sum_w2 -= self.w2[self.next];
        } else {
            self.len += 1;
            self.inv_len = 1.0 / self.len as f64;
        }
        self.acc[self.next] = a;
        self.w2[self.next] = w2;
        self.sum_a += a;
        self.sum_a2 += a.norm_squared();
        self.sum_w2 += w2;
        self.next += 1;
        if self.next == self.acc.len() {
            self.next = 0;
        }
        // running sums drift by rounding: rebuild them once per window
        if self.next == 0 {
            self.sum_a = self.acc.iter().sum();
            self.sum_a2 = self.acc.iter().map(|v| v.norm_squared()).sum();
            self.sum_w2 = self.w2.iter().sum();
        }
        let t = self.statistic();
        self.last_statistic = t;
        if self.len < self.acc.len() {
            return false;
        }
        if self.kind == crate::config::DetectorKind::Adaptive {
            // the running minimum drops to any lower value at once and rises
            // geometrically otherwise (after the hold); compare with the
            // threshold from before this sample so that a sample never lowers
            // its own bar
            let a = self.adaptive;
            let dt = dt.max(0.0);
            let still = t < self.threshold();
            // the floor holds through a swing (`hold_s` after the last still
            // sample), then rises; it never sinks below the level whose bar is
            // `gamma_min`, so a rise after standing starts from the walking bar
            self.since_still_s = if still { 0.0 } else { self.since_still_s + dt };
            let rise = if self.since_still_s >= a.hold_s {
                // a step within a millionth of a cached one reuses its factor
                // (relative error ln 10 · rate · 1e-6 · dt, 1e-8 at 400 Hz): the
                // differences of floating-point stamps differ in the last bits
                let near = |c: f64| (dt - c).abs() <= 1e-6 * c;
                if !near(self.rise[0].0) {
                    if near(self.rise[1].0) {
                        self.rise.swap(0, 1);
                    } else {
                        self.rise[1] = self.rise[0];
                        self.rise[0] = (dt, 10f64.powf(a.rise_decades_per_s * dt));
                    }
                }
                self.rise[0].1
            } else {
                1.0
            };
            let lowest = if a.factor > 0.0 { a.gamma_min / a.factor } else { 0.0 };
            self.floor = t.min(self.floor * rise).max(lowest);
            return still;
        }
        t < self.threshold()
    }
}

impl MotionDetector for WindowDetector {
    fn push(&mut self, sample: &Sample) -> Detection {
        let dt = sample.time_s - self.last_t;
        self.last_t = sample.time_s;
        Detection {
            still: self.push_vectors(&sample.gyr_dps, &sample.acc_g, dt),
            raw: Some(self.last_statistic),
            filtered: None,
        }
    }

    fn reset(&mut self) {
        self.next = 0;
        self.len = 0;
        self.inv_len = f64::INFINITY;
        self.sum_a = Vector3::zeros();
        self.sum_a2 = 0.0;
        self.sum_w2 = 0.0;
        self.floor = f64::INFINITY;
        self.since_still_s = 0.0;
        self.last_statistic = f64::INFINITY;
    }
}

#[cfg(test)]
mod window_tests {
    use super::*;
    use crate::config::{ClassicalConfig, DetectorKind};

    fn brute(kind: DetectorKind, cfg: &ClassicalConfig, acc: &[Vector3<f64>], gyr: &[Vector3<f64>]) -> f64 {
        let g = 9.80665;
        let a: Vec<Vector3<f64>> = acc.iter().map(|v| v * g).collect();
        let n = a.len() as f64;
        let mean: Vector3<f64> = a.iter().sum::<Vector3<f64>>() / n;
        let w2: Vec<f64> = gyr.iter().map(|w| w.map(f64::to_radians).norm_squared()).collect();
        match kind {
            DetectorKind::Ared => w2.iter().sum::<f64>() / n,
            DetectorKind::Amvd => a.iter().map(|v| (v - mean).norm_squared()).sum::<f64>() / n,
            _ => {
                let up = mean / mean.norm() * g;
                a.iter()
                    .zip(&w2)
                    .map(|(v, w)| {
                        (v - up).norm_squared() / cfg.shoe_sigma_a.powi(2) + w / cfg.shoe_sigma_w.powi(2)
                    })
                    .sum::<f64>()
                    / n
            }
        }
    }

    #[test]
    fn incremental_statistics_equal_the_definitions() {
        let cfg = ClassicalConfig { window: 5, ..ClassicalConfig::default() };
        let acc: Vec<Vector3<f64>> = (0..23)
            .map(|k| Vector3::new(0.01 * f64::from(k).sin(), 0.02, 1.0 + 0.03 * f64::from(k).cos()))
            .collect();
        let gyr: Vec<Vector3<f64>> = (0..23).map(|k| Vector3::new(f64::from(k), -2.0, 0.5)).collect();
        for kind in [DetectorKind::Shoe, DetectorKind::Ared, DetectorKind::Amvd] {
            let mut d = WindowDetector::new(kind, &cfg, 9.80665);
            for k in 0..23 {
                d.push_vectors(&gyr[k], &acc[k], 0.01);
                if k >= 4 {
                    let want = brute(kind, &cfg, &acc[k - 4..=k], &gyr[k - 4..=k]);
                    assert!(
                        (d.statistic() - want).abs() <= 1e-9 * want.max(1.0),
                        "{kind:?} at {k}: {} vs {want}",
                        d.statistic()
                    );
                }
            }
        }
    }

    #[test]
    fn mbgtd_is_the_largest_distance_within_the_window() {
        let cfg = ClassicalConfig { window: 3, mbgtd_gamma: 0.3, ..ClassicalConfig::default() };
        let g = 9.80665;
        let mut d = WindowDetector::new(DetectorKind::Mbgtd, &cfg, g);
        let w = Vector3::zeros();
        let acc = [1.0, 1.01, 1.0, 1.03, 1.0, 1.0, 1.0];
        let still: Vec<bool> =
            acc.iter().map(|&z| d.push_vectors(&w, &Vector3::new(0.0, 0.0, z), 0.01)).collect();
        // 0.03 g = 0.29 m/s² passes, until the window holds only 1.0 g again
        assert!(d.statistic().abs() < 1e-12);
        assert_eq!(still, [false, false, true, true, true, true, true]);
        let mut d = WindowDetector::new(
            DetectorKind::Mbgtd,
            &ClassicalConfig { window: 3, mbgtd_gamma: 0.2, ..cfg },
            g,
        );
        let still: Vec<bool> =
            acc.iter().map(|&z| d.push_vectors(&w, &Vector3::new(0.0, 0.0, z), 0.01)).collect();
        assert_eq!(still, [false, false, true, false, false, false, true]);
        let want = 0.03 * g;
        let mut d = WindowDetector::new(DetectorKind::Mbgtd, &cfg, g);
        for z in [1.0, 1.03, 1.0] {
            d.push_vectors(&w, &Vector3::new(0.0, 0.0, z), 0.01);
        }
        assert!((d.statistic() - want).abs() < 1e-9, "{} vs {want}", d.statistic());
    }

    /// SHOE statistic of a window of constant samples (ω in rad/s, specific force exactly g).
    fn shoe_of(w: f64, cfg: &ClassicalConfig) -> f64 {
        w * w / (cfg.shoe_sigma_w * cfg.shoe_sigma_w)
    }

    /// An adaptive detector over single samples: bar 1e3..1e6, factor 10, the
    /// floor rising one decade per second after `hold_s`.
    fn adaptive_one_sample(hold_s: f64) -> (ClassicalConfig, WindowDetector) {
        let cfg = ClassicalConfig { window: 1, ..ClassicalConfig::default() };
        let ad = crate::config::AdaptiveConfig {
            sigma_a: 0.01,
            gamma_min: 1e3,
            gamma_max: 1e6,
            factor: 10.0,
            rise_decades_per_s: 1.0,
            hold_s,
        };
        (cfg, WindowDetector::with_adaptive(DetectorKind::Adaptive, &cfg, &ad, 9.80665))
    }

    #[test]
    fn adaptive_threshold_follows_the_quietest_recent_stance() {
        let (cfg, mut d) = adaptive_one_sample(0.0);
        let up = Vector3::new(0.0, 0.0, 1.0);
        let push = |d: &mut WindowDetector, w_rad: f64, dt: f64| {
            d.push_vectors(&Vector3::new(w_rad.to_degrees(), 0.0, 0.0), &up, dt)
        };
        // before any sample the bar is the lowest one
        assert_eq!(d.threshold(), 1e3);
        // a quiet stance: statistic 100, threshold clamps to gamma_min
        let w_quiet = (100.0f64).sqrt() * cfg.shoe_sigma_w;
        assert!((shoe_of(w_quiet, &cfg) - 100.0).abs() < 1e-6);
        assert!(push(&mut d, w_quiet, 0.01));
        assert!((d.threshold() - 1e3).abs() < 1e-6);
        // a running stance at statistic 2e4: above the bar at first ...
        let w_run = (2e4f64).sqrt() * cfg.shoe_sigma_w;
        assert!(!push(&mut d, w_run, 0.01));
        // ... the floor rises one decade per second: after 2 s (1 decade from
        // 100 is 1e3, the 2nd decade 1e4) the bar is 10 · min(2e4, 1e4) = 1e5
        for _ in 0..199 {
            push(&mut d, w_run, 0.01);
        }
        assert!(push(&mut d, w_run, 0.01), "threshold {}", d.threshold());
        // 0.3 s later the floor reaches the stance level and holds there: 10 · 2e4
        for _ in 0..50 {
            assert!(push(&mut d, w_run, 0.01));
        }
        assert!((d.threshold() - 2e5).abs() < 1e-6 * 2e5, "{}", d.threshold());
        // a swing far above never lowers the bar, and the ceiling holds
        assert!(!push(&mut d, 100.0, 0.01));
        for _ in 0..1000 {
            push(&mut d, 100.0, 0.01);
        }
        assert_eq!(d.threshold(), 1e6);
        // a quiet sample drops the floor at once, for the next sample
        assert!(push(&mut d, w_quiet, 0.01));
        assert!((d.threshold() - 1e3).abs() < 1e-6);
        d.reset();
        assert_eq!(d.threshold(), 1e3);
    }

    #[test]
    fn adaptive_floor_holds_through_a_swing_and_starts_rising_from_the_walking_bar() {
        let (cfg, mut d) = adaptive_one_sample(0.5);
        let up = Vector3::new(0.0, 0.0, 1.0);
        let push = |d: &mut WindowDetector, t: f64| {
            let w = t.sqrt() * cfg.shoe_sigma_w;
            d.push_vectors(&Vector3::new(w.to_degrees(), 0.0, 0.0), &up, 0.01)
        };
        // standing at statistic 1: the floor stops at gamma_min / factor = 100
        for _ in 0..100 {
            assert!(push(&mut d, 1.0));
        }
        assert!((d.threshold() - 1e3).abs() < 1e-6, "{}", d.threshold());
        // a swing: for 0.5 s after the last still sample the bar stays
        for _ in 0..45 {
            assert!(!push(&mut d, 1e7));
        }
        assert!((d.threshold() - 1e3).abs() < 1e-6, "{}", d.threshold());
        // then it rises one decade per second, from the walking level 100
        // (to within the one sample at which the hold ends)
        for _ in 0..105 {
            assert!(!push(&mut d, 1e7));
        }
        assert!((d.threshold() / 1e4 - 1.0).abs() < 0.05, "{}", d.threshold());
        // a stance sample below the bar is still and brings the floor down to it
        assert!(push(&mut d, 500.0));
        assert!((d.threshold() - 5e3).abs() < 1e-6 * 5e3, "{}", d.threshold());
        // and after it the bar holds again through the next swing
        for _ in 0..40 {
            assert!(!push(&mut d, 1e7));
        }
        assert!((d.threshold() - 5e3).abs() < 1e-6 * 5e3, "{}", d.threshold());
    }

    #[test]
    fn shoe_separates_stance_from_swing() {
        let cfg = ClassicalConfig::default();
        let mut d = WindowDetector::new(DetectorKind::Shoe, &cfg, 9.80665);
        let mut still = 0;
        for _ in 0..20 {
            if d.push_vectors(&Vector3::new(0.1, -0.1, 0.05), &Vector3::new(0.0, 0.001, 1.0), 0.01) {
                still += 1;
            }
        }
        assert!(still >= 10);
        let moving = (0..20)
            .filter(|_| d.push_vectors(&Vector3::new(200.0, 30.0, 5.0), &Vector3::new(1.5, 0.2, 2.0), 0.01))
            .count();
        assert_eq!(moving, 0);
    }
}
