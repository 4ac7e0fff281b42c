//! The motion detectors' settings: SillyStatus' profiles, the window
//! detectors, the hand-over and the look-ahead.

use super::*;
use serde::{Deserialize, Serialize};

/// One set of SillyStatus thresholds (6.3, 7.2.3).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SillyThresholds {
    /// `| |a| − 1 g |` must stay within this, g ("Acc limit").
    pub acc_limit_g: f64,
    /// `max |ω_i|` must stay within this, deg/s ("Gyro limit").
    pub gyro_limit_dps: f64,
    /// Consecutive samples inside both limits before the state becomes still ("Still limit").
    pub still_limit: u32,
}

/// Threshold profile selection.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Profile {
    /// Start hand-held, switch to foot on foot dynamics (see the module docs).
    #[default]
    Auto,
    /// Always the hand-held (thesis) thresholds.
    Handheld,
    /// Always the foot-mounted thresholds.
    Foot,
}

/// How the look-ahead (`detector.lookahead`, 6.3 step 2) turns the detector's
/// per-sample decisions into the delayed ones.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum LookaheadRule {
    /// The thesis: a sample is still only if the detector says still for it
    /// and the `lookahead` samples after it (a morphological erosion towards
    /// the future). Every stance loses its last `lookahead` samples, which
    /// takes a lagging detector's late "still" out at the start of motion.
    #[default]
    Erode,
    /// Morphological opening: a sample is still only if it lies in a run of
    /// at least `lookahead + 1` consecutive still decisions (decidable with a
    /// look-ahead of `lookahead` samples). Still runs shorter than that are
    /// dropped, longer ones are kept whole: for a detector without lag the
    /// stance keeps its last samples (a perfect detector behind a look-ahead
    /// of 16 scores F1 0.815 against pyshoe's `Still vicon` instead of 0.726,
    /// models/README.md).
    Open,
}

/// Which detector the `zupt` and `eskf` modes use (the thesis' modes keep
/// SillyStatus, as Table 7.1 defines them).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum DetectorKind {
    /// SillyStatus with the threshold profile (6.3).
    #[default]
    Sillystatus,
    /// SHOE / GLRT (Skog et al. 2010).
    Shoe,
    /// Angular rate energy.
    Ared,
    /// Acceleration moving variance.
    Amvd,
    /// Memory-based graph-theoretic detector: the window's accelerations all
    /// lie within a threshold of each other (a complete graph).
    Mbgtd,
    /// SHOE with a threshold adapted to the gait ([`AdaptiveConfig`]).
    Adaptive,
}

/// Settings of the classical window detectors ([`crate::motion::WindowDetector`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ClassicalConfig {
    /// Window, samples.
    pub window: u32,
    /// SHOE accelerometer noise, m/s².
    #[serde(skip)]
    pub shoe_sigma_a: f64,
    /// SHOE gyroscope noise, rad/s.
    #[serde(skip)]
    pub shoe_sigma_w: f64,
    /// SHOE threshold γ.
    pub shoe_gamma: f64,
    /// ARED threshold, (rad/s)².
    #[serde(skip)]
    pub ared_gamma: f64,
    /// AMVD threshold, (m/s²)².
    #[serde(skip)]
    pub amvd_gamma: f64,
    /// MBGTD threshold: largest distance between two accelerations of the window, m/s².
    #[serde(skip)]
    pub mbgtd_gamma: f64,
}

impl Default for ClassicalConfig {
    fn default() -> Self {
        // pyshoe's noise values (σ_a = 0.01 m/s², σ_ω = 0.1 °/s) and window 5;
        // γ at the middle of the range pyshoe tunes over
        ClassicalConfig {
            window: 5,
            shoe_sigma_a: 0.01,
            shoe_sigma_w: 0.1f64.to_radians(),
            shoe_gamma: 1e6,
            ared_gamma: 0.1,
            amvd_gamma: 0.05,
            mbgtd_gamma: 0.5,
        }
    }
}

/// Gait-adapted SHOE threshold (`kind = "adaptive"`,
/// [`crate::motion::WindowDetector`]). The SHOE statistic of a stance grows
/// with the gait: its per-trial optimum on the pyshoe VICON trials spans
/// 10⁴ (slow walking) to 2·10⁶ (running). The detector follows the quietest
/// part of the recent gait cycles, a running minimum `m` of the statistic
/// that drops at once to any lower value, holds for `hold_s` after the last
/// still sample and then rises by `rise_decades_per_s` decades per second,
/// never below `gamma_min / factor`; still when
/// `T < clamp(factor · m, gamma_min, gamma_max)`. Standing still and walking
/// keep the threshold at `gamma_min`; when a run's stances stop being found
/// `m` climbs from the walking level to the run's stance level within a
/// stride or two, and each stance of the run holds it there.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AdaptiveConfig {
    /// Accelerometer noise of the statistic, m/s² (the gyroscope's is
    /// `classical.shoe_sigma_w`). A quarter of pyshoe's 0.01 m/s²: weighting
    /// the specific force more, as SillyStatus' foot limits do (0.05 g against
    /// 20 °/s), kept the x-io loops at 0.07/0.08 m instead of 0.16/0.11 m.
    #[serde(skip)]
    pub sigma_a: f64,
    /// Lowest threshold (also the threshold after standing still).
    pub gamma_min: f64,
    /// Highest threshold.
    pub gamma_max: f64,
    /// Threshold as a multiple of the running minimum.
    pub factor: f64,
    /// How fast the running minimum rises, once `hold_s` has passed without
    /// a still sample, decades per second. With the hold, a fast rise only
    /// acts when stances are being missed (2: a run's stance level, 10–30×
    /// the walking one, is reached in about a second of missed stances).
    #[serde(skip)]
    pub rise_decades_per_s: f64,
    /// The running minimum holds (does not rise) until this long after the
    /// last still sample, seconds: the longest swing of a gait cycle. The bar
    /// at each heel strike is then set by the previous stance, not by how long
    /// the swing took; it rises only when the stances stop being found (the
    /// gait got faster). 0: it rises from every sample on.
    #[serde(skip)]
    pub hold_s: f64,
}

impl Default for AdaptiveConfig {
    fn default() -> Self {
        // measured on the pyshoe trials and the x-io loops (docs/navigation.md)
        AdaptiveConfig {
            sigma_a: 0.0025,
            gamma_min: 1e5,
            gamma_max: 3e6,
            factor: 3.0,
            rise_decades_per_s: 2.0,
            hold_s: 0.5,
        }
    }
}

/// Motion-state detector settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DetectorConfig {
    /// Which threshold set is used.
    pub profile: Profile,
    /// The thesis' hand-held values: 0.01 g, 2 °/s, 4 samples.
    pub handheld: SillyThresholds,
    /// Foot-mounted values.
    pub foot: SillyThresholds,
    /// `auto` switches to `foot` once |ω| exceeds this, deg/s.
    #[serde(skip)]
    pub auto_foot_gyro_dps: f64,
    /// `auto` switches to `foot` once |a| exceeds this, g.
    #[serde(skip)]
    pub auto_foot_acc_g: f64,
    /// `mount = "auto"` takes the hand, for good, after this many steps in a
    /// row without a foot's swing (above `auto_foot_gyro_dps` /
    /// `auto_foot_acc_g`) or dead-still rest among them (a foot shows one at
    /// every stride); 0 = never. See [`crate::mount`].
    #[serde(skip)]
    pub auto_hand_steps: u32,
    /// `mount = "auto"` holds a unit that has stood this long (no foot
    /// dynamics, no step candidate), s, where it is while undecided before any
    /// foot, and makes a foot that stood so undecided again; 0 = never. See
    /// [`crate::mount`].
    #[serde(skip)]
    pub auto_hand_after_s: f64,
    /// Look-ahead delay of 6.3 step 2, samples: a sample counts as still only if
    /// the detector also says still for this many following samples, so the
    /// filter and network lag never lets the accelerometer set the attitude of a
    /// unit that already moves. Outputs are delayed by as many samples.
    pub lookahead: u32,
    /// How the look-ahead decides ([`LookaheadRule`]; default the thesis'
    /// `erode`).
    #[serde(skip)]
    pub lookahead_rule: LookaheadRule,
    /// Detector of the `zupt` and `eskf` modes.
    pub kind: DetectorKind,
    /// Settings of the classical detectors.
    pub classical: ClassicalConfig,
    /// Settings of the gait-adapted threshold (`kind = "adaptive"`).
    pub adaptive: AdaptiveConfig,
    /// With a window detector: SillyStatus decides, and the window detector's
    /// "still" counts only once SillyStatus has found no still sample for this
    /// long, seconds (a run: the foot is never as quiet as SillyStatus' limits
    /// during its short stances); SillyStatus' next still (of at least
    /// `fallback_min_still_s`) hands back. 0 = off
    /// (the window detector alone). The clock starts
    /// again when the `auto` profile switches to the foot limits, so motion
    /// before the first step does not count (docs/navigation.md).
    pub fallback_after_s: f64,
    /// With `fallback_after_s`: a SillyStatus still restarts the fallback's
    /// clock (and so hands back) only once it has lasted this long, seconds.
    /// In a run SillyStatus' foot limits are met now and then for a few
    /// samples at the quietest instant of a stance (a 15–25 ms "still"),
    /// which is no sign that the walk is back; a walking stance gives it a
    /// longer still in every stride. 0 = any still sample; default 0.02 s
    /// (docs/navigation.md, "Hand-over: short stills and the stance's end").
    #[serde(skip)]
    pub fallback_min_still_s: f64,
    /// With `fallback_after_s`: the run recogniser. A sample whose specific
    /// force reaches this many g (a running heel strike) hands over to the
    /// window detector at once, with the foot profile in use, and keeps it in
    /// charge for `run_hold_s` after the last such sample (SillyStatus'
    /// stills meanwhile neither hand back nor restart the clock). Default
    /// 7 g: no walking stride of the pyshoe and x-io recordings reaches it
    /// (their largest, 6.5 g, on the long x-io loop at 400 Hz), while the
    /// pyshoe runs reach it 5–25 times per trial, in ten of eleven within
    /// 2.7 s of the first step (a few slow-trial knocks do too, at low
    /// angular rates). 0 = off (docs/navigation.md, "A run recogniser: the
    /// heel strike's impact").
    #[serde(skip)]
    pub run_impact_g: f64,
    /// With `run_impact_g`: how long the run latch holds after the last
    /// impact, seconds (a few running strides, so that weaker strides of the
    /// same run keep it).
    #[serde(skip)]
    pub run_hold_s: f64,
    /// With `fallback_after_s`: the run latch's second trigger, a stance
    /// SillyStatus did not see. Once the window detector's statistic has
    /// passed `run_swing_statistic` (a swing), a dip below
    /// `run_stance_statistic` is a stance candidate; if the statistic passes
    /// the swing level again and SillyStatus found no still of
    /// `fallback_min_still_s` inside the candidate, the latch is set as by an
    /// impact (foot profile only). Both in the units of the window detector's
    /// statistic (the default adaptive kind: SHOE with `adaptive.sigma_a`;
    /// a walking stance's quiet middle 10⁴–10⁵, a run's 3·10⁵–10⁶, a swing
    /// 10⁷–10⁸). `run_stance_statistic` 0 = off (docs/navigation.md, "A run
    /// recogniser").
    #[serde(skip)]
    pub run_stance_statistic: f64,
    /// With `run_stance_statistic`: the swing level of the missed-stance
    /// trigger (see there).
    #[serde(skip)]
    pub run_swing_statistic: f64,
    /// While the run latch holds: a sample is still also after
    /// `foot.still_limit` consecutive samples whose largest absolute rate is
    /// within this (deg/s) and whose specific force is within
    /// `foot.acc_limit_g` of 1 g: a running stance, whose foot rolls faster
    /// than a walking one's. Default 50 °/s; 0 = off (docs/navigation.md,
    /// "The running stance").
    #[serde(skip)]
    pub run_still_gyro_dps: f64,
    /// For this long after an impact that sets the run latch the foot is in
    /// contact with the floor: the running stance needs no specific-force
    /// limit until its first run of still samples ends (the sole is loaded
    /// by two to three body weights). Default 0.3 s; 0 = off.
    #[serde(skip)]
    pub run_contact_s: f64,
    /// In the replay of a pre-walk that the run latch ended
    /// (`auto_replay_on_run`), the running stance (`run_still_gyro_dps`)
    /// needs the specific force only within this of 1 g instead of
    /// `foot.acc_limit_g`, g: the replayed samples are known to be a running
    /// foot's, whose loaded sole shakes the unit by 0.1–0.2 g at a stance,
    /// after heel strikes too weak for the latch's contact rule. Default
    /// 0.3 g; 0 = the foot's limit (docs/navigation.md, "The running stance
    /// in the replay").
    #[serde(skip)]
    pub run_replay_acc_g: f64,
    /// An impact of `run_impact_g` counts only within `run_impact_swing_s`
    /// after an angular rate (magnitude) of at least this, deg/s: a heel
    /// strike ends a swing, a knock of a slowly moving foot does not.
    /// Default 250 °/s (`auto_foot_gyro_dps`); 0 = any impact.
    #[serde(skip)]
    pub run_impact_swing_dps: f64,
    /// See `run_impact_swing_dps`, seconds. Default 0.4 s (a running swing
    /// lasts 0.4–0.5 s, its fastest part comes just before the heel strike).
    #[serde(skip)]
    pub run_impact_swing_s: f64,
    /// With the `auto` profile in the `eskf` mode (SillyStatus and its window
    /// fallback deciding): when `auto` switches to the foot limits, the filter
    /// goes back to its state at the end of the last still period and runs the
    /// samples since once more, decided as a foot's (SillyStatus' foot limits,
    /// the window detector counting, the look-ahead), provided that still
    /// period ended at most this many seconds before. Motion before the first
    /// step (a shuffle, a weight shift) was judged on the hand-held limits and
    /// integrated; once the first step shows the unit is on a foot, its
    /// stances are taken back. Outputs already given stay as they were (the
    /// output stays causal); a hand-held unit never switches and is never
    /// replayed. Default 10 s; 0 = off (docs/navigation.md, "Replaying the
    /// pre-walk").
    #[serde(skip)]
    pub auto_replay_s: f64,
    /// With `auto_replay_s`: the replay happens only if the hand-held run
    /// had the unit moving faster than a foot on the floor can, at most of
    /// the samples that the foot decisions call still: faster than this
    /// distance (the farthest point of the sole from the IMU, m) times the
    /// angular rate, plus `eskf.filter.zupt_sigma`. 0 = whenever the foot
    /// decisions find a still sample. Default 0.3 m (docs/navigation.md,
    /// "Replaying the pre-walk").
    #[serde(skip)]
    pub auto_replay_lever_m: f64,
    /// With `auto_replay_s`: where the test above keeps the hand-held run,
    /// wait for the first SillyStatus still after the switch; if none comes
    /// within this many seconds (a run: its stances are not found, so
    /// nothing checks the state the run started from), replay the period
    /// and the samples since the switch after all. Default 1.25 s, the
    /// fallback's `fallback_after_s`; 0 = off (docs/navigation.md).
    #[serde(skip)]
    pub auto_replay_run_s: f64,
    /// With `auto_replay_run_s`: stop waiting for the first stance as soon as
    /// the hand-over's run latch recognises a run (`run_impact_g`,
    /// `run_stance_statistic`) and replay at once, instead of at the end of
    /// `auto_replay_run_s`: a run gives no SillyStatus stance that would check
    /// the state it started from, and the latch knows it is a run sooner.
    /// Default true (docs/navigation.md, "Replaying the pre-walk").
    #[serde(skip)]
    pub auto_replay_on_run: bool,
    /// In a replay of a run (`auto_replay_run_s` ran out, or
    /// `auto_replay_on_run`), the window detector's "still" counts from the
    /// start of the replayed period, as after the hand-over: the period is
    /// known to be a running foot's. Default true (docs/navigation.md).
    #[serde(skip)]
    pub auto_replay_run_window: bool,
}

impl Default for DetectorConfig {
    fn default() -> Self {
        DetectorConfig {
            profile: Profile::Auto,
            handheld: SillyThresholds { acc_limit_g: 0.01, gyro_limit_dps: 2.0, still_limit: 4 },
            foot: SillyThresholds { acc_limit_g: 0.05, gyro_limit_dps: 20.0, still_limit: 4 },
            auto_foot_gyro_dps: 250.0,
            auto_foot_acc_g: 2.5,
            auto_hand_steps: 20,
            auto_hand_after_s: 5.0,
            lookahead: 4,
            lookahead_rule: LookaheadRule::Erode,
            kind: DetectorKind::Adaptive,
            classical: ClassicalConfig::default(),
            adaptive: AdaptiveConfig::default(),
            fallback_after_s: 1.25,
            fallback_min_still_s: 0.02,
            run_impact_g: 7.0,
            run_hold_s: 2.0,
            run_stance_statistic: 1e6,
            run_swing_statistic: 3e7,
            run_still_gyro_dps: 50.0,
            run_contact_s: 0.3,
            run_replay_acc_g: 0.3,
            run_impact_swing_dps: 250.0,
            run_impact_swing_s: 0.4,
            auto_replay_s: 10.0,
            auto_replay_lever_m: 0.3,
            auto_replay_run_s: 1.25,
            auto_replay_on_run: true,
            auto_replay_run_window: true,
        }
    }
}

impl SillyThresholds {
    /// Range checks ([`Section`]).
    pub fn validate(&self, s: &Section) -> Result<(), ConfigError> {
        s.positive_up_to(self.acc_limit_g, crate::units::MAX_ACC_G, "acc_limit_g")?;
        s.positive_up_to(self.gyro_limit_dps, crate::units::MAX_GYR_DPS, "gyro_limit_dps")?;
        s.count(self.still_limit, 1, MAX_WINDOW_SAMPLES, "still_limit")
    }
}

impl ClassicalConfig {
    /// Range checks ([`Section`]): the window is bounded by
    /// [`MAX_WINDOW_SAMPLES`].
    pub fn validate(&self, s: &Section) -> Result<(), ConfigError> {
        s.count(self.window, 1, MAX_WINDOW_SAMPLES, "window")?;
        s.positive(self.shoe_sigma_a, "shoe_sigma_a")?;
        s.positive(self.shoe_sigma_w, "shoe_sigma_w")?;
        s.positive(self.shoe_gamma, "shoe_gamma")?;
        s.positive(self.ared_gamma, "ared_gamma")?;
        s.positive(self.amvd_gamma, "amvd_gamma")?;
        s.positive(self.mbgtd_gamma, "mbgtd_gamma")
    }
}

impl AdaptiveConfig {
    /// Range checks ([`Section`]).
    pub fn validate(&self, s: &Section) -> Result<(), ConfigError> {
        s.positive(self.sigma_a, "sigma_a")?;
        s.positive(self.gamma_min, "gamma_min")?;
        s.positive(self.gamma_max, "gamma_max")?;
        s.check(self.gamma_max >= self.gamma_min, "gamma_min/gamma_max", "gamma_max must be >= gamma_min")?;
        s.positive(self.factor, "factor")?;
        s.non_negative(self.rise_decades_per_s, "rise_decades_per_s")?;
        s.within(self.hold_s, 0.0, 600.0, "hold_s")
    }
}

impl DetectorConfig {
    /// Range checks ([`Section`]).
    pub fn validate(&self, s: &Section) -> Result<(), ConfigError> {
        self.handheld.validate(&s.sub("handheld"))?;
        self.foot.validate(&s.sub("foot"))?;
        self.classical.validate(&s.sub("classical"))?;
        self.adaptive.validate(&s.sub("adaptive"))?;
        s.positive(self.auto_foot_gyro_dps, "auto_foot_gyro_dps")?;
        s.positive(self.auto_foot_acc_g, "auto_foot_acc_g")?;
        s.check(
            self.auto_hand_after_s.is_finite() && (0.0..=3600.0).contains(&self.auto_hand_after_s),
            "auto_hand_after_s",
            "must be zero (off) or a number of seconds up to 3600",
        )?;
        s.check(self.lookahead <= 1024, "lookahead", "must be at most 1024 samples")?;
        s.check(
            self.fallback_after_s.is_finite() && self.fallback_after_s >= 0.0,
            "fallback_after_s",
            "must be zero (off) or a positive number of seconds",
        )?;
        s.check(
            self.fallback_min_still_s.is_finite() && self.fallback_min_still_s >= 0.0,
            "fallback_min_still_s",
            "must be zero (any still sample) or a positive number of seconds",
        )?;
        s.check(
            self.run_impact_g.is_finite() && self.run_impact_g >= 0.0,
            "run_impact_g",
            "must be zero (off) or a positive specific force in g",
        )?;
        s.check(
            self.run_hold_s.is_finite() && self.run_hold_s >= 0.0,
            "run_hold_s",
            "must be zero or a positive number of seconds",
        )?;
        s.check(
            self.run_stance_statistic.is_finite() && self.run_stance_statistic >= 0.0,
            "run_stance_statistic",
            "must be zero (off) or a positive statistic",
        )?;
        s.check(
            self.run_stance_statistic == 0.0
                || (self.run_swing_statistic.is_finite()
                    && self.run_swing_statistic > self.run_stance_statistic),
            "run_swing_statistic",
            "must lie above run_stance_statistic",
        )?;
        let non_negative = |v: f64| v.is_finite() && v >= 0.0;
        s.check(
            non_negative(self.run_still_gyro_dps),
            "run_still_gyro_dps",
            "must be zero (off) or a positive rate in deg/s",
        )?;
        s.check(
            non_negative(self.run_contact_s),
            "run_contact_s",
            "must be zero (off) or a positive number of seconds",
        )?;
        s.check(
            non_negative(self.run_replay_acc_g),
            "run_replay_acc_g",
            "must be zero (the foot's limit) or a positive specific force in g",
        )?;
        s.check(
            non_negative(self.run_impact_swing_dps),
            "run_impact_swing_dps",
            "must be zero (any impact) or a positive rate in deg/s",
        )?;
        s.check(
            non_negative(self.run_impact_swing_s),
            "run_impact_swing_s",
            "must be zero or a positive number of seconds",
        )?;
        s.check(
            self.auto_replay_s.is_finite() && self.auto_replay_s >= 0.0 && self.auto_replay_s <= 600.0,
            "auto_replay_s",
            "must be zero (off) or a number of seconds up to 600",
        )?;
        s.check(
            self.auto_replay_lever_m.is_finite() && (0.0..=2.0).contains(&self.auto_replay_lever_m),
            "auto_replay_lever_m",
            "must be in [0, 2] m (0 = replay whenever there are stances to take back)",
        )?;
        s.check(
            self.auto_replay_run_s.is_finite() && (0.0..=60.0).contains(&self.auto_replay_run_s),
            "auto_replay_run_s",
            "must be zero (off) or a number of seconds up to 60",
        )
    }
}
