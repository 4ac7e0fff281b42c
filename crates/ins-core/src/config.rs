//! The one typed configuration of the engine, loadable from TOML.
//!
//! `ins-cli config --default` prints [`Config::default`] as TOML; every field can
//! be overridden in a file given with `--config`. Unknown fields are rejected with
//! their name so that a typo never silently falls back to a default.
//!
//! ## Profiles: one default for the thesis device and foot-mounted sensors
//! The thesis' SillyStatus thresholds (0.01 g, 2 °/s, 4 samples) were chosen for a
//! hand-held unit at 86 Hz. A foot-mounted IMU never gets that quiet during a
//! stance: on `xio_long_walk.csv` they find no still sample for 45 s at a stretch,
//! while 0.05 g / 20 °/s find every stance. The detector therefore carries two
//! threshold sets, [`DetectorConfig::handheld`] and [`DetectorConfig::foot`], and
//! with `profile = "auto"` (the default) it starts on the hand-held set and
//! switches, once and for the rest of the run, to the foot set the first time the
//! motion shows foot dynamics: an angular rate above
//! [`DetectorConfig::auto_foot_gyro_dps`] or a specific force above
//! [`DetectorConfig::auto_foot_acc_g`]. A hand held unit rarely turns that fast
//! while walking; a foot swings past it at every step. The decision is causal and
//! works the same live and in replay. The first, gentle strides of many pyshoe
//! walks stay below 250 °/s for 1–3 s; a lower rate does not tell a foot from a
//! hand (the simulated hands of the thesis' cases turn at up to 168 °/s), so the
//! stances missed before the switch are recovered by replaying them once it
//! comes (`auto_replay_s`; docs/navigation.md, "When `auto` switches to the
//! foot limits").

use crate::units::{AxisMap, Units};
use serde::{Deserialize, Serialize};

/// Error loading a configuration.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// The TOML text did not parse or named an unknown field.
    #[error("configuration: {0}")]
    Toml(#[from] toml::de::Error),
    /// A value is out of its valid range.
    #[error("configuration field `{field}`: {reason}")]
    Invalid {
        /// Dotted path of the field.
        field: String,
        /// What is wrong with it.
        reason: String,
    },
    /// A key that was a setting once ([`RETIRED_KEYS`]): what became of it.
    #[error("configuration key `{key}` is no longer a setting: {what}")]
    Retired {
        /// The dotted key.
        key: String,
        /// What became of it.
        what: String,
    },
    /// A dotted key given to [`Config::set`] or [`Config::reset`] cannot be used.
    #[error("configuration key `{key}`: {reason}")]
    Key {
        /// The key as given.
        key: String,
        /// What is wrong with it or its value.
        reason: String,
    },
}

/// Processing mode: the rows of the thesis' Table 7.1, plus `zupt`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Mode {
    /// "Use only gyro": attitude from the calibrated gyroscope only, no state consequence.
    Uog,
    /// SillyStatus: when still, attitude recalculated from the accelerometer only.
    Sillystatus,
    /// ANN: when still, acceleration set to (0,0,1) g and velocity to zero.
    Ann,
    /// ANN&SillyStatus: ANN still → zero velocity; attitude from the accelerometer
    /// only when both the ANN and SillyStatus say still.
    AnnSillystatus,
    /// SillyStatus detector with both consequences (attitude from the accelerometer
    /// and zero velocity when still): the thesis' ANN&SillyStatus consequences with
    /// the detector that needs no model.
    Zupt,
    /// Error-state Kalman filter (`crate::kalman`) with zero-velocity,
    /// zero-angular-rate and magnetometer-heading updates whenever the detector
    /// chosen in `[eskf] detector` says still.
    #[default]
    Eskf,
}

impl Mode {
    /// All modes, in Table 7.1 order.
    pub const ALL: [Mode; 6] =
        [Mode::Uog, Mode::Sillystatus, Mode::Ann, Mode::AnnSillystatus, Mode::Zupt, Mode::Eskf];

    /// The command-line name.
    pub fn name(self) -> &'static str {
        match self {
            Mode::Uog => "uog",
            Mode::Sillystatus => "sillystatus",
            Mode::Ann => "ann",
            Mode::AnnSillystatus => "ann-sillystatus",
            Mode::Zupt => "zupt",
            Mode::Eskf => "eskf",
        }
    }

    /// Whether the mode itself needs a network model (for `eskf` it depends on
    /// the detector: see [`Config::needs_model`]).
    pub fn needs_model(self) -> bool {
        matches!(self, Mode::Ann | Mode::AnnSillystatus)
    }
}

impl std::str::FromStr for Mode {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Mode::ALL.into_iter().find(|m| m.name() == s).ok_or_else(|| {
            format!("unknown mode {s:?}; expected one of uog, sillystatus, ann, ann-sillystatus, zupt, eskf")
        })
    }
}

/// Navigation frame of the outputs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum NavFrame {
    /// East-North-Up (the thesis' choice).
    #[default]
    Enu,
    /// North-East-Down.
    Ned,
}

/// Body-axis alignment applied to all three sensors after unit conversion.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct AlignmentConfig {
    /// Signed axis permutation, Fusion style (`PXPYPZ` identity, `PXNYNZ` for a z-down sensor).
    pub body: AxisMap,
}

/// Where the local field strength used by the magnetometer gate comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum FieldSource {
    /// Measured as the mean field magnitude during the start-up calibration
    /// (the thesis measured its reference "as an average value from long-term measurement").
    #[default]
    Startup,
    /// [`CalibrationConfig::local_field_ut`] as configured.
    Configured,
}

/// Which start-up windows set the gyro bias (`calibration.startup_gyro_bias`).
///
/// A start-up window that motion cut short (or that timed out) ends because
/// the unit started to move, and its last part is the slow beginning of that
/// motion, not bias; and even a full window of a foot "standing" holds slow
/// sway of a few tenths of a degree per second, which a good gyroscope's bias
/// is far below (docs/navigation.md, "Start-up gyro bias"). Where the window's
/// mean is not taken, the bias starts at zero — the sensor's own calibration —
/// for the filter's bias state (zero-angular-rate updates) and the soft
/// recalibration to refine.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum StartupBias {
    /// Every window, also one cut short by motion or timed out (the thesis,
    /// and the default before 2026-12-14).
    AnyWindow,
    /// Only a window that lasted its full length (the default).
    #[default]
    FullWindow,
    /// None: the bias starts at zero.
    Zero,
}

/// Calibration (sections 4.4 and 7.2.2).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CalibrationConfig {
    /// Length of the "hard" start-up calibration while still, seconds (thesis: 2 s).
    pub startup_s: f64,
    /// Motion (angular rate above `startup_gyro_limit_dps`) before this much quiet
    /// time restarts the start-up window; after it, the window is accepted as is, s.
    pub startup_min_s: f64,
    /// The start-up window is interrupted when the angular rate exceeds this, deg/s.
    #[serde(skip)]
    pub startup_gyro_limit_dps: f64,
    /// Give up waiting for a quiet start-up window after this long, seconds, and
    /// calibrate on the last window anyway.
    #[serde(skip)]
    pub startup_timeout_s: f64,
    /// Which start-up windows set the gyro bias to their mean rate
    /// ([`StartupBias`]).
    pub startup_gyro_bias: StartupBias,
    /// Accelerometer per-axis minimum seen while turning the unit (4.4.14–15), g.
    pub acc_min: Option<[f64; 3]>,
    /// Accelerometer per-axis maximum, g.
    pub acc_max: Option<[f64; 3]>,
    /// Magnetometer per-axis minimum, µT.
    pub mag_min: Option<[f64; 3]>,
    /// Magnetometer per-axis maximum, µT.
    pub mag_max: Option<[f64; 3]>,
    /// Accelerometer offset of a full correction `matrix · (raw − offset)`, g
    /// (from a calibration file, docs/calibration.md); replaces `acc_min/acc_max`.
    pub acc_offset: Option<[f64; 3]>,
    /// Accelerometer correction matrix (rows), with `acc_offset`.
    pub acc_matrix: Option<[[f64; 3]; 3]>,
    /// Magnetometer hard-iron offset, µT, with `mag_matrix`; replaces `mag_min/mag_max`.
    pub mag_offset: Option<[f64; 3]>,
    /// Magnetometer soft-iron correction matrix (rows), scaled to the local field.
    pub mag_matrix: Option<[[f64; 3]; 3]>,
    /// Calibration file (`calibration.toml`, docs/calibration.md) that the
    /// command line loads into the fields above; `--calibration` overrides it.
    pub file: Option<String>,
    /// Local total field, µT (Tomanova, Brno, B.3: 489.151 mG).
    pub local_field_ut: f64,
    /// Where the field strength of the gate comes from.
    pub local_field_source: FieldSource,
    /// Magnetic declination, degrees, east positive (B.3: 4.21°).
    pub declination_deg: f64,
    /// Relative tolerance of the field-strength gate (6.1: ±8 %).
    pub field_gate: f64,
    /// "Soft" recalibration when still: re-estimate the gyro bias and normalise the acceleration.
    pub soft: bool,
    /// Minimum still duration before the gyro bias is re-estimated, seconds.
    #[serde(skip)]
    pub soft_min_still_s: f64,
    /// A re-estimated gyro bias farther than this from the start-up bias is
    /// rejected as motion, deg/s.
    #[serde(skip)]
    pub soft_max_bias_change_dps: f64,
}

impl Default for CalibrationConfig {
    fn default() -> Self {
        CalibrationConfig {
            // The thesis' 2 s (the `eskf` mode uses `eskf.startup_s`). A start
            // that moves within 0.1 s restarts the window; one that moves later
            // is accepted: pyshoe trials start walking after 0.27–4 s, several
            // before 0.5 s, and a restarted window froze the output while the
            // foot walked (pyshoe median ARMSE-2D 0.58 → 0.24 m, x-io loops
            // unchanged; docs/navigation.md).
            startup_s: 2.0,
            startup_min_s: 0.1,
            startup_gyro_limit_dps: 10.0,
            startup_timeout_s: 10.0,
            startup_gyro_bias: StartupBias::FullWindow,
            acc_min: None,
            acc_max: None,
            mag_min: None,
            mag_max: None,
            acc_offset: None,
            acc_matrix: None,
            mag_offset: None,
            mag_matrix: None,
            file: None,
            local_field_ut: 48.9151,
            local_field_source: FieldSource::Startup,
            declination_deg: 4.21,
            field_gate: 0.08,
            soft: true,
            soft_min_still_s: 1.0,
            soft_max_bias_change_dps: 1.0,
        }
    }
}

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

/// Scalar linear Kalman filter constants (A = H = 1).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct KalmanConstants {
    /// Initial estimate covariance P₀.
    pub p0: f64,
    /// Process noise covariance Q.
    pub q: f64,
    /// Observation noise covariance R.
    pub r: f64,
}

/// Network detector settings (6.4.1, 7.2.3).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AnnConfig {
    /// Model file (`.npz`), required by the `ann` and `ann-sillystatus` modes.
    pub model: Option<String>,
    /// "NN status boundary": filtered output below it means still (thesis: −0.99).
    pub boundary: f64,
    /// "KF for NN" constants (thesis experiments: P = 1, Q = 0.5, R = 2).
    pub kf: KalmanConstants,
}

impl Default for AnnConfig {
    fn default() -> Self {
        AnnConfig { model: None, boundary: -0.99, kf: KalmanConstants { p0: 1.0, q: 0.5, r: 2.0 } }
    }
}

/// Optional vector LKF (per axis, A = H = 1).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VectorKfConfig {
    /// Whether the filter runs.
    pub enabled: bool,
    /// Constants shared by the three axes: fixed at the thesis' P = 1,
    /// Q = 0.5, R = 2 (7.2.2).
    #[serde(skip, default = "thesis_kf")]
    pub kf: KalmanConstants,
}

/// The thesis' scalar Kalman constants (P = 1, Q = 0.5, R = 2; 7.2.2).
fn thesis_kf() -> KalmanConstants {
    KalmanConstants { p0: 1.0, q: 0.5, r: 2.0 }
}

/// Gyro low-pass with state-dependent alpha (6.4.5, formula 6.4.10).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GyroLowPassConfig {
    /// α while still ("almost one").
    pub alpha_still: f64,
    /// α while moving ("smaller alpha", little delay); 0 passes the sample through.
    #[serde(skip)]
    pub alpha_moving: f64,
}

/// Sensor-data filters of 6.4.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FilterConfig {
    /// Gyro low-pass.
    pub gyro_lowpass: GyroLowPassConfig,
    /// LKF on the ENU linear acceleration (6.4.2). Off by default: on foot-mounted
    /// data its lag smears each stride (measured, see docs/configuration.md).
    pub acc_kf: VectorKfConfig,
    /// LKF on the calibrated magnetometer (7.2.2), smoothing the heading.
    pub mag_kf: VectorKfConfig,
}

impl Default for FilterConfig {
    fn default() -> Self {
        FilterConfig {
            gyro_lowpass: GyroLowPassConfig { alpha_still: 0.9, alpha_moving: 0.0 },
            acc_kf: VectorKfConfig { enabled: false, kf: KalmanConstants { p0: 1.0, q: 0.5, r: 2.0 } },
            mag_kf: VectorKfConfig { enabled: true, kf: KalmanConstants { p0: 1.0, q: 0.5, r: 2.0 } },
        }
    }
}

/// When the magnetometer may set the heading.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum MagHeading {
    /// Only while still (the attitude is re-derived from the accelerometer then).
    #[default]
    Still,
    /// Also while moving, replacing the gyro heading (6.2, last paragraph).
    Always,
    /// Never: heading from the gyroscope only.
    Never,
}

/// Attitude settings (6.1, 6.2).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AttitudeConfig {
    /// Heading is left to the gyroscope when the body x axis is within this angle
    /// of vertical (6.3: heading undefined with x up or down), degrees.
    #[serde(skip)]
    pub singular_limit_deg: f64,
    /// When the magnetometer heading is used.
    pub mag_heading: MagHeading,
}

impl Default for AttitudeConfig {
    fn default() -> Self {
        AttitudeConfig { singular_limit_deg: 10.0, mag_heading: MagHeading::Still }
    }
}

/// Strapdown integration (7.1) and timing.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct StrapdownConfig {
    /// Gravity magnitude subtracted in the navigation frame, m/s².
    pub gravity_mps2: f64,
    /// A time step longer than this many nominal periods is a gap: it is counted
    /// and integrated as one nominal period.
    #[serde(skip)]
    pub gap_periods: f64,
    /// A gap longer than this, seconds, starts a fresh start-up calibration.
    #[serde(skip)]
    pub recalibrate_after_gap_s: f64,
    /// Speed bound of the foot mount, m/s: a foot in swing does not move
    /// faster; the filter's velocity is limited to it and every sample where
    /// the bound acts is counted. (The hand's bound is `pdr.max_speed_mps`.)
    #[serde(skip)]
    pub max_speed_foot_mps: f64,
}

impl Default for StrapdownConfig {
    fn default() -> Self {
        StrapdownConfig {
            gravity_mps2: crate::STANDARD_GRAVITY,
            gap_periods: 5.0,
            recalibrate_after_gap_s: 1.0,
            max_speed_foot_mps: 10.0,
        }
    }
}

/// Which detector drives the updates of the `eskf` mode.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum EskfDetector {
    /// SillyStatus (with the threshold profile of `[detector]`).
    #[default]
    Sillystatus,
    /// The network (needs `ann.model`).
    Ann,
    /// Both must say still.
    AnnSillystatus,
    /// The default's hand-over (`detector.fallback_after_s`, docs/navigation.md
    /// "Fallback for runs") with the network in the place of the window
    /// detector: SillyStatus decides, the network's "still" counts once
    /// SillyStatus has found no still for `fallback_after_s` with the foot
    /// profile in use, until SillyStatus' next still. With `fallback_after_s`
    /// 0 the network alone. The
    /// window detector (`detector.kind`) still weights the zero-velocity
    /// updates (`eskf.zupt_statistic_ref`). For models trained on pyshoe's
    /// tuned SHOE labels (models/README.md, `shoe.npz`).
    AnnFallback,
}

/// Where the `eskf` mode uses the low-passed gyro (`eskf.gyro_lowpass`;
/// the low-pass is `filters.gyro_lowpass`).
///
/// A first-order low-pass has unit gain at zero frequency: it does not make
/// the integrated angle of a still period less noisy, it delays it. What it
/// withholds is handed back only slowly, and when the detector says moving
/// (`alpha_moving` 0 passes the sample through) the withheld part,
/// `α/(1 − α) · dt` times the change of the filtered rate over the still
/// period, is never integrated: at a heel strike or toe-off called still the
/// foot turns at tens of degrees per second, and that rotation goes missing.
/// Where the low-pass does help is the zero-angular-rate update: its gate
/// (`zaru_max_dps`) passes the smoothed rate of a still unit far more often,
/// and the update measures the bias with less noise.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum EskfGyroLowpass {
    /// The low-passed rate everywhere: propagation, ZARU and its gate (before).
    All,
    /// The low-passed rate only for the ZARU and its gate; the propagation
    /// integrates the rate as measured (bias removed).
    Zaru,
    /// The low-passed rate in the propagation only where SillyStatus says
    /// still too (its limits bound the rate at the edges of its still periods,
    /// and so the rotation the low-pass withholds); where a window detector
    /// (the fallback) or given labels alone say still, the propagation
    /// integrates the rate as measured. ZARU and its gate as `all`. The default.
    #[default]
    Sillystatus,
}

/// The `eskf` mode: filter noise settings and its detector.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EskfModeConfig {
    /// Detector whose still decision triggers the updates.
    pub detector: EskfDetector,
    /// Filter settings.
    pub filter: crate::kalman::EskfConfig,
    /// Zero-velocity updates weighted by the window detector's statistic: with
    /// a value `T₀ > 0`, a still sample with statistic `T` is updated with
    /// `σ = zupt_sigma · max(1, √(T / T₀))`, so the quiet middle of a stance
    /// pins the velocity and its noisier edges (a running foot rolls through)
    /// pull less. 0 keeps `zupt_sigma` for every still sample. The value is
    /// in the units of the configured detector's statistic; the default, 3·10³,
    /// is for the default `adaptive` detector (a standing foot ~2.5·10², a
    /// walking stance's quiet middle 1.5–5·10⁴: σ 0.02–0.04 m/s there). With
    /// the default SillyStatus-first detector the window statistic still runs
    /// on every sample and weights SillyStatus' stills too.
    pub zupt_statistic_ref: f64,
    /// Where the low-passed gyro is used (see [`EskfGyroLowpass`]).
    #[serde(skip)]
    pub gyro_lowpass: EskfGyroLowpass,
    /// Length of the start-up ("hard") calibration in this mode, seconds,
    /// replacing `calibration.startup_s`. Shorter than the thesis' 2 s: the
    /// filter's zero-velocity updates over the rest of the initial stillness
    /// settle tilt and biases before the first step, where a 2 s window left
    /// it a fraction of a second (x-io loops 0.035/0.151 m → 0.032/0.116 m,
    /// pyshoe median ARMSE-2D 0.24 → 0.18 m; docs/navigation.md). The
    /// thesis' modes keep their 2 s: they have no filter to settle, and their
    /// still-on-the-table drift grew from below 0.01 m to 0.03 m with 1 s.
    pub startup_s: f64,
    /// The optional stride smoother (a second, smoothed trajectory).
    pub smoother: crate::smoother::SmootherConfig,
    /// Stance confirmation in a slow gait ([`crate::motion::SlowGaitGate`]):
    /// the gait is slow while the filter's speed has not exceeded this for
    /// `slow_gait_window_s`, m/s (default 1 m/s: every swing of a normal
    /// walk or run passes it, a very slow step of ~4 s does not); 0 = off.
    /// A foot mounting only (docs/navigation.md, "Very slow gaits").
    #[serde(skip)]
    pub slow_gait_speed_mps: f64,
    /// With `slow_gait_speed_mps`: how long the speed must stay below it, s
    /// (default 5 s, more than one step of the slowest gait).
    #[serde(skip)]
    pub slow_gait_window_s: f64,
    /// With `slow_gait_speed_mps`: in a slow gait a run of still decisions
    /// gets its zero-velocity (and zero-rate) updates only once it has
    /// lasted this long, s; shorter runs (a foot gliding through a slow
    /// swing) count as motion. Default 0.03 s; 0 = off.
    #[serde(skip)]
    pub slow_gait_min_still_s: f64,
    /// With `slow_gait_speed_mps`: in a slow gait only SillyStatus' stills
    /// count, not those of its fallback for runs (the window detector, or
    /// the network with `eskf.detector = "ann-fallback"`). Applies only
    /// where there is such a hand-over (`detector.fallback_after_s` > 0),
    /// not where the window detector or the network decides alone.
    /// Default true.
    #[serde(skip)]
    pub slow_gait_sillystatus_only: bool,
    /// A still decision that SillyStatus did not make (the window detector's,
    /// or the running stance's) is dropped where the specific force, rotated
    /// by the filter's attitude, lies more than this far from the vertical,
    /// degrees: a foot at rest feels gravity alone, and a slow swing whose
    /// rate and specific-force magnitude pass for a stance still accelerates
    /// sideways (docs/navigation.md, "A stance feels gravity"). A foot
    /// mounting only, eskf mode only. 0 = off.
    #[serde(skip)]
    pub still_tilt_max_deg: f64,
    /// With `still_tilt_max_deg`: the test applies only in the first this
    /// many seconds of a run of still decisions, s (default 0.05 s, ten
    /// samples at 200 Hz): a swing passes through a quiet instant in a few
    /// samples, a stance lasts; a longer run gets its updates whatever the
    /// filter's tilt says, so a wrong tilt cannot lock out its correction.
    #[serde(skip)]
    pub still_tilt_first_s: f64,
}

impl Default for EskfModeConfig {
    fn default() -> Self {
        EskfModeConfig {
            detector: EskfDetector::default(),
            filter: crate::kalman::EskfConfig::default(),
            zupt_statistic_ref: 3e3,
            gyro_lowpass: EskfGyroLowpass::Sillystatus,
            startup_s: 1.0,
            smoother: crate::smoother::SmootherConfig::default(),
            slow_gait_speed_mps: 1.0,
            slow_gait_window_s: 5.0,
            slow_gait_min_still_s: 0.03,
            slow_gait_sillystatus_only: true,
            still_tilt_max_deg: 35.0,
            still_tilt_first_s: 0.05,
        }
    }
}

/// The whole configuration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields, default)]
pub struct Config {
    /// Processing mode (Table 7.1).
    pub mode: Mode,
    /// Where the unit is carried: `auto` (decide from the dynamics), `foot`
    /// (strapdown with zero-velocity updates), `hand` (pedestrian dead
    /// reckoning); see [`crate::mount`] and docs/handheld.md.
    pub mount: crate::mount::Mount,
    /// Output navigation frame.
    pub frame: NavFrame,
    /// Raw-input unit constants.
    pub units: Units,
    /// Body-axis alignment.
    pub alignment: AlignmentConfig,
    /// Calibration.
    pub calibration: CalibrationConfig,
    /// Motion detector.
    pub detector: DetectorConfig,
    /// Network detector.
    pub ann: AnnConfig,
    /// Filters.
    pub filters: FilterConfig,
    /// Attitude.
    pub attitude: AttitudeConfig,
    /// Strapdown.
    pub strapdown: StrapdownConfig,
    /// Error-state Kalman filter of the `eskf` mode.
    pub eskf: EskfModeConfig,
    /// Pedestrian dead reckoning of the hand mount.
    pub pdr: crate::pdr::PdrConfig,
}

impl Config {
    /// Parse TOML text (fields not given keep their defaults, in nested
    /// tables too: `[detector.foot]` with only `still_limit` keeps the foot
    /// profile's limits) and validate.
    pub fn from_toml(text: &str) -> Result<Config, ConfigError> {
        check_retired("", &toml::from_str(text)?)?;
        let cfg: Config = match toml::from_str(text) {
            Ok(cfg) => cfg,
            // a nested table that leaves fields out (`[detector.handheld]`,
            // `[filters.gyro_lowpass]`, `[ann.kf]`): merge the file onto the
            // defaults, so that each field left out keeps the default of
            // its own place; other errors keep the parser's line and column
            Err(e) if e.message().starts_with("missing field") => {
                let user: toml::Table = toml::from_str(text)?;
                let mut root = toml::Value::try_from(Config::default())
                    .map_err(|e| ConfigError::Key { key: String::new(), reason: e.to_string() })?;
                merge_toml(&mut root, toml::Value::Table(user));
                root.try_into()?
            }
            Err(e) => return Err(e.into()),
        };
        cfg.validate()?;
        Ok(cfg)
    }

    /// Whether this configuration needs a network model.
    pub fn needs_model(&self) -> bool {
        self.mode.needs_model()
            || (self.mode == Mode::Eskf
                && matches!(
                    self.eskf.detector,
                    EskfDetector::Ann | EskfDetector::AnnSillystatus | EskfDetector::AnnFallback
                ))
    }

    /// Render as TOML.
    pub fn to_toml(&self) -> String {
        // Serialising plain data structs cannot fail.
        toml::to_string_pretty(self).unwrap_or_default()
    }

    /// The value at a dotted key (`"mode"`, `"detector.foot.acc_limit_g"`; `""`
    /// for the whole configuration) as TOML. `None` when the key names no field,
    /// or an optional field that is unset (TOML has no null).
    pub fn get(&self, key: &str) -> Option<toml::Value> {
        let mut v = toml::Value::try_from(self).ok()?;
        for part in key.split('.').filter(|p| !p.is_empty()) {
            v = v.as_table_mut()?.remove(part)?;
        }
        Some(v)
    }

    /// Set the field at a dotted key. A table merges into the section it names
    /// (fields it leaves out keep their values). The result is validated; on an
    /// error `self` is unchanged and the error names the key or field.
    ///
    /// ```
    /// let mut cfg = ins_core::Config::default();
    /// cfg.set("detector.profile", "foot".into()).unwrap();
    /// cfg.set("calibration", toml::toml! { startup_s = 3 }.into()).unwrap();
    /// assert_eq!(cfg.calibration.startup_s, 3.0);
    /// assert!(cfg.set("detector.acc_limt", 0.1.into()).unwrap_err().to_string().contains("acc_limt"));
    /// ```
    pub fn set(&mut self, key: &str, value: toml::Value) -> Result<(), ConfigError> {
        self.edit(key, Some(value))
    }

    /// Put the field (or section) at a dotted key back to its default; optional
    /// fields become unset.
    pub fn reset(&mut self, key: &str) -> Result<(), ConfigError> {
        self.edit(key, None)
    }

    fn edit(&mut self, key: &str, value: Option<toml::Value>) -> Result<(), ConfigError> {
        let merge = merge_toml;
        let err = |reason: String| ConfigError::Key { key: key.to_string(), reason };
        let parts: Vec<&str> = key.split('.').collect();
        if parts.iter().any(|p| p.is_empty()) {
            return Err(err("empty key part".into()));
        }
        if let Some(v) = &value {
            let prefix = parts[..parts.len() - 1].join(".");
            let mut t = toml::Table::new();
            t.insert(parts[parts.len() - 1].to_string(), v.clone());
            check_retired(&prefix, &t)?;
        }
        let mut root = toml::Value::try_from(&*self).map_err(|e| err(e.to_string()))?;
        let (last, parents) = parts.split_last().ok_or_else(|| err("empty key".into()))?;
        let mut table = &mut root;
        for (i, p) in parents.iter().enumerate() {
            let t = table
                .as_table_mut()
                .ok_or_else(|| err(format!("`{}` is not a section", parts[..i].join("."))))?;
            table = t.entry(p.to_string()).or_insert_with(|| toml::Value::Table(toml::Table::new()));
        }
        let t =
            table.as_table_mut().ok_or_else(|| err(format!("`{}` is not a section", parents.join("."))))?;
        match value {
            Some(v) => match t.get_mut(*last) {
                Some(slot) => merge(slot, v),
                None => {
                    t.insert(last.to_string(), v);
                }
            },
            None => {
                t.remove(*last);
            }
        }
        let cfg: Config = root.try_into().map_err(|e: toml::de::Error| err(e.message().to_string()))?;
        cfg.validate()?;
        *self = cfg;
        Ok(())
    }

    /// Check every numeric key against its documented range
    /// (docs/configuration.md, "Valid ranges"); the error names the key. Each
    /// section checks its own fields ([`Section`]), and the whole checks the
    /// rules that span sections.
    pub fn validate(&self) -> Result<(), ConfigError> {
        self.units.validate(&Section::new("units"))?;
        self.alignment.validate(&Section::new("alignment"))?;
        self.calibration.validate(&Section::new("calibration"))?;
        self.detector.validate(&Section::new("detector"))?;
        self.ann.validate(&Section::new("ann"))?;
        self.filters.validate(&Section::new("filters"))?;
        self.attitude.validate(&Section::new("attitude"))?;
        self.strapdown.validate(&Section::new("strapdown"))?;
        self.eskf.validate(&Section::new("eskf"))?;
        self.pdr.validate(&Section::new("pdr"))?;
        Section::new("eskf").check(
            self.eskf.startup_s <= self.calibration.startup_timeout_s,
            "startup_s",
            "must be in [0, calibration.startup_timeout_s]",
        )
    }
}

/// Keys that were settings once, and what became of each: a file (or a
/// [`Config::set`]) that still names one gets [`ConfigError::Retired`]
/// saying so, instead of an unknown-field error. The rules behind the
/// removed ones were opt-in experiments that were never adopted; their
/// measured figures are in docs/notes/.
pub const RETIRED_KEYS: &[(&str, &str)] = &[
    (
        "detector.or_sillystatus",
        "removed with its rule (opt-in, never adopted; docs/notes/2026-12-25-rules.md)",
    ),
    (
        "detector.fallback_extend_stance",
        "removed with its rule (opt-in, never adopted: x-io 0.028 / 0.115 -> 0.041 / 0.184 m; docs/notes/2026-12-25-rules.md)",
    ),
    ("detector.stance_min_ratio", STANCE_MIN),
    ("detector.stance_min_cap_dps", STANCE_MIN),
    ("detector.stance_min_swing_dps", STANCE_MIN),
    ("detector.stance_min_samples", STANCE_MIN),
    ("detector.stance_min_acc_g", STANCE_MIN),
    (
        "eskf.filter.zupt_roll_lever_m",
        "removed with the rolling-stance ZUPT (opt-in, never adopted; docs/notes/2026-12-25-rules.md)",
    ),
    (
        "eskf.filter.heading_bias_turn_deg",
        "removed with the turn rule of the heading error (opt-in, never adopted; docs/notes/2026-12-25-rules.md)",
    ),
    (
        "calibration.startup_tilt",
        "removed: the start-up tilt is the window's mean specific force (the `end` tilt was opt-in, never adopted; docs/notes/2026-12-25-rules.md)",
    ),
    (
        "detector.auto_replay_min_still_s",
        "removed with its rule: any SillyStatus still after the switch ends the pre-walk replay's wait (the rule gained 0.0003 m on one pyshoe trial; docs/notes/2026-12-25-rules.md)",
    ),
];

/// Keys that became fixed values on 2026-12-25 (issue 18: the default's
/// thresholds that a user has no reason to set; each is documented with its
/// value and the figure that set it in docs/configuration.md, "Fixed
/// values"): the fields stay in the structs (with `#[serde(skip)]`), so the
/// engine and its Rust tests read them as before, but a file cannot set them.
pub const FIXED_KEYS: &[(&str, &str)] = &[
    ("calibration.startup_gyro_limit_dps", "10.0"),
    ("calibration.startup_timeout_s", "10.0"),
    ("calibration.soft_min_still_s", "1.0"),
    ("calibration.soft_max_bias_change_dps", "1.0"),
    ("detector.fallback_min_still_s", "0.02"),
    ("detector.run_impact_g", "7.0"),
    ("detector.run_hold_s", "2.0"),
    ("detector.run_stance_statistic", "1e6"),
    ("detector.run_swing_statistic", "3e7"),
    ("detector.run_still_gyro_dps", "50.0"),
    ("detector.run_contact_s", "0.3"),
    ("detector.run_replay_acc_g", "0.3"),
    ("detector.run_impact_swing_dps", "250.0"),
    ("detector.run_impact_swing_s", "0.4"),
    ("detector.auto_replay_s", "10.0"),
    ("detector.auto_replay_lever_m", "0.3"),
    ("detector.auto_replay_run_s", "1.25"),
    ("detector.auto_replay_on_run", "true"),
    ("detector.auto_replay_run_window", "true"),
    ("detector.classical.shoe_sigma_a", "0.01"),
    ("detector.classical.shoe_sigma_w", "0.1 deg/s in rad/s"),
    ("detector.classical.ared_gamma", "0.1"),
    ("detector.classical.amvd_gamma", "0.05"),
    ("detector.classical.mbgtd_gamma", "0.5"),
    ("detector.adaptive.sigma_a", "0.0025"),
    ("detector.adaptive.rise_decades_per_s", "2.0"),
    ("detector.adaptive.hold_s", "0.5"),
    ("filters.acc_kf.kf.p0", "1.0"),
    ("filters.acc_kf.kf.q", "0.5"),
    ("filters.acc_kf.kf.r", "2.0"),
    ("filters.mag_kf.kf.p0", "1.0"),
    ("filters.mag_kf.kf.q", "0.5"),
    ("filters.mag_kf.kf.r", "2.0"),
    ("attitude.singular_limit_deg", "10.0"),
    ("strapdown.gap_periods", "5.0"),
    ("strapdown.recalibrate_after_gap_s", "1.0"),
    ("strapdown.max_speed_foot_mps", "10.0"),
    ("eskf.gyro_lowpass", "sillystatus"),
    ("eskf.slow_gait_speed_mps", "1.0"),
    ("eskf.slow_gait_window_s", "5.0"),
    ("eskf.slow_gait_min_still_s", "0.03"),
    ("eskf.slow_gait_sillystatus_only", "true"),
    ("eskf.still_tilt_max_deg", "35.0"),
    ("eskf.still_tilt_first_s", "0.05"),
    ("eskf.filter.zaru_max_dps", "1.0"),
    ("eskf.filter.zaru_yaw_quiet_s", "1.5"),
    ("eskf.filter.zaru_yaw_quiet_dps", "30.0"),
    ("eskf.filter.heading_bias_sigma", "0.05"),
    ("eskf.filter.heading_bias_tau_s", "60.0"),
    ("eskf.filter.init_tilt_sigma", "0.02"),
    ("eskf.filter.init_heading_sigma", "0.001"),
    ("eskf.filter.force_attitude", "updated"),
    ("eskf.filter.stance_height.sigma_m", "0.01"),
    ("eskf.smoother.still_samples", "1"),
    ("eskf.smoother.max_samples", "4096"),
    ("detector.lookahead_rule", "erode"),
    ("filters.gyro_lowpass.alpha_moving", "0.0"),
    ("detector.auto_foot_gyro_dps", "250.0"),
    ("detector.auto_foot_acc_g", "2.5"),
    ("detector.auto_hand_steps", "20"),
    ("detector.auto_hand_after_s", "5.0"),
    ("pdr.lowpass_hz", "3.0"),
    ("pdr.mean_tau_s", "1.0"),
    ("pdr.peak_min_g", "0.07"),
    ("pdr.min_interval_s", "0.3"),
    ("pdr.max_interval_s", "1.0"),
    ("pdr.confirm_steps", "4"),
    ("pdr.max_speed_mps", "2.5"),
    ("pdr.vertical_tau_s", "0.5"),
    ("pdr.bias_tau_s", "10.0"),
    ("pdr.bias_gate_dps", "10.0"),
];

const STANCE_MIN: &str =
    "removed with the stance-minimum rule (opt-in, never adopted; docs/notes/2026-12-25-rules.md)";

/// The first retired or fixed key ([`RETIRED_KEYS`], [`FIXED_KEYS`]) that
/// `table` (the section at dotted path `prefix`) names.
fn check_retired(prefix: &str, table: &toml::Table) -> Result<(), ConfigError> {
    let fixed = FIXED_KEYS
        .iter()
        .map(|(k, v)| (*k, format!("it is fixed at {v} (docs/configuration.md, \"Fixed values\")")));
    let retired = RETIRED_KEYS.iter().map(|(k, w)| (*k, w.to_string()));
    for (key, what) in retired.chain(fixed) {
        let rest = if prefix.is_empty() {
            Some(key)
        } else {
            key.strip_prefix(prefix).and_then(|r| r.strip_prefix('.'))
        };
        let Some(rest) = rest else { continue };
        let mut t = table;
        let mut parts = rest.split('.').peekable();
        while let Some(part) = parts.next() {
            match t.get(part) {
                Some(toml::Value::Table(sub)) if parts.peek().is_some() => t = sub,
                Some(_) if parts.peek().is_none() => {
                    return Err(ConfigError::Retired { key: key.to_string(), what });
                }
                _ => break,
            }
        }
    }
    Ok(())
}

/// Merge `value` into `into`: tables field by field (fields `value` leaves
/// out keep theirs), anything else replaced.
fn merge_toml(into: &mut toml::Value, value: toml::Value) {
    match (into, value) {
        (toml::Value::Table(t), toml::Value::Table(v)) => {
            for (k, x) in v {
                match t.get_mut(&k) {
                    Some(slot) => merge_toml(slot, x),
                    None => {
                        t.insert(k, x);
                    }
                }
            }
        }
        (slot, v) => *slot = v,
    }
}

/// The range checks of one configuration section: every error names the
/// dotted key (`section.field`). Each section's struct has a `validate` that
/// takes its [`Section`], beside its definition.
#[derive(Debug, Clone)]
pub struct Section {
    name: String,
}

impl Section {
    /// The section at dotted path `name` (`""` for the root).
    pub fn new(name: &str) -> Section {
        Section { name: name.to_string() }
    }

    /// A subsection.
    pub fn sub(&self, name: &str) -> Section {
        Section { name: self.key(name) }
    }

    fn key(&self, field: &str) -> String {
        if self.name.is_empty() { field.to_string() } else { format!("{}.{field}", self.name) }
    }

    /// An error for `field` unless `ok`.
    pub fn check(&self, ok: bool, field: &str, reason: &str) -> Result<(), ConfigError> {
        if ok {
            Ok(())
        } else {
            Err(ConfigError::Invalid { field: self.key(field), reason: reason.to_string() })
        }
    }

    /// Finite and > 0.
    pub fn positive(&self, v: f64, field: &str) -> Result<(), ConfigError> {
        self.check(v.is_finite() && v > 0.0, field, &format!("must be a finite number > 0, got {v}"))
    }

    /// Finite and ≥ 0 (0 is usually "off").
    pub fn non_negative(&self, v: f64, field: &str) -> Result<(), ConfigError> {
        self.check(v.is_finite() && v >= 0.0, field, &format!("must be a finite number >= 0, got {v}"))
    }

    /// Finite and in `[lo, hi]`.
    pub fn within(&self, v: f64, lo: f64, hi: f64, field: &str) -> Result<(), ConfigError> {
        self.check(
            v.is_finite() && (lo..=hi).contains(&v),
            field,
            &format!("must be in [{lo}, {hi}], got {v}"),
        )
    }

    /// Finite and in `(0, hi]`.
    pub fn positive_up_to(&self, v: f64, hi: f64, field: &str) -> Result<(), ConfigError> {
        self.check(v.is_finite() && v > 0.0 && v <= hi, field, &format!("must be in (0, {hi}], got {v}"))
    }

    /// A count in `[lo, hi]`.
    pub fn count(&self, v: u32, lo: u32, hi: u32, field: &str) -> Result<(), ConfigError> {
        self.check((lo..=hi).contains(&v), field, &format!("must be in [{lo}, {hi}], got {v}"))
    }

    /// Every component finite and within ±`max`.
    pub fn vector(&self, v: &[f64; 3], max: f64, field: &str) -> Result<(), ConfigError> {
        self.check(
            v.iter().all(|x| x.is_finite() && x.abs() <= max),
            field,
            &format!("every component must be finite and within ±{max}, got {v:?}"),
        )
    }
}

/// Longest window of a window detector, samples (25 s at 400 Hz): its buffer
/// is allocated at start.
pub const MAX_WINDOW_SAMPLES: u32 = 10_000;

/// Largest entry of a calibration matrix: a correction scales a sensor by
/// about 1 (the magnetometer's soft iron by a few).
pub const MAX_CALIBRATION_GAIN: f64 = 100.0;

impl AlignmentConfig {
    /// Range checks ([`Section`]).
    pub fn validate(&self, s: &Section) -> Result<(), ConfigError> {
        s.check(
            self.body.is_rotation(),
            "body",
            "must be a rotation (a reflection makes the frame left-handed)",
        )
    }
}

impl CalibrationConfig {
    /// Range checks ([`Section`]). Offsets lie within the physical range of
    /// the sensor ([`crate::units::MAX_ACC_G`], [`crate::units::MAX_MAG_UT`]),
    /// matrix entries within ±[`MAX_CALIBRATION_GAIN`].
    pub fn validate(&self, s: &Section) -> Result<(), ConfigError> {
        use crate::units::{MAX_ACC_G, MAX_MAG_UT};
        s.within(self.startup_s, 0.0, 600.0, "startup_s")?;
        s.check(
            self.startup_min_s.is_finite()
                && self.startup_min_s >= 0.0
                && self.startup_min_s <= self.startup_s,
            "startup_min_s",
            "must be in [0, startup_s]",
        )?;
        s.positive(self.startup_gyro_limit_dps, "startup_gyro_limit_dps")?;
        s.check(
            self.startup_timeout_s.is_finite()
                && self.startup_timeout_s >= self.startup_s
                && self.startup_timeout_s <= 3600.0,
            "startup_timeout_s",
            "must be >= startup_s and at most 3600",
        )?;
        s.positive_up_to(self.local_field_ut, MAX_MAG_UT, "local_field_ut")?;
        s.check(
            self.declination_deg.is_finite() && self.declination_deg.abs() <= 180.0,
            "declination_deg",
            "must be within ±180",
        )?;
        s.check(
            self.field_gate.is_finite() && self.field_gate > 0.0 && self.field_gate < 1.0,
            "field_gate",
            "must be in (0, 1)",
        )?;
        s.within(self.soft_min_still_s, 0.0, 3600.0, "soft_min_still_s")?;
        s.positive(self.soft_max_bias_change_dps, "soft_max_bias_change_dps")?;
        let minmax = |min: Option<[f64; 3]>, max: Option<[f64; 3]>, range: f64, field: &str| match (min, max)
        {
            (None, None) => Ok(()),
            (Some(lo), Some(hi)) => {
                let (fmin, fmax) = field.split_once('/').unwrap_or((field, field));
                s.vector(&lo, range, fmin)?;
                s.vector(&hi, range, fmax)?;
                s.check(lo.iter().zip(hi.iter()).all(|(a, b)| b > a), field, "every max must exceed its min")
            }
            _ => s.check(false, field, "min and max must be given together"),
        };
        minmax(self.acc_min, self.acc_max, MAX_ACC_G, "acc_min/acc_max")?;
        minmax(self.mag_min, self.mag_max, MAX_MAG_UT, "mag_min/mag_max")?;
        let affine =
            |off: Option<[f64; 3]>, m: Option<[[f64; 3]; 3]>, mm: bool, range: f64, field: &str| match (
                off, m,
            ) {
                (None, None) => Ok(()),
                (Some(o), Some(m)) => {
                    let (foff, fmat) = field.split_once('/').unwrap_or((field, field));
                    s.vector(&o, range, foff)?;
                    for row in &m {
                        s.vector(row, MAX_CALIBRATION_GAIN, fmat)?;
                    }
                    let det = nalgebra::Matrix3::from_fn(|i, j| m[i][j]).determinant();
                    s.check(det.abs() > 1e-12, field, "must be finite with an invertible matrix")?;
                    s.check(!mm, field, "give either the offset/matrix or min/max, not both")
                }
                _ => s.check(false, field, "offset and matrix must be given together"),
            };
        affine(self.acc_offset, self.acc_matrix, self.acc_min.is_some(), MAX_ACC_G, "acc_offset/acc_matrix")?;
        affine(self.mag_offset, self.mag_matrix, self.mag_min.is_some(), MAX_MAG_UT, "mag_offset/mag_matrix")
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

impl KalmanConstants {
    /// Range checks ([`Section`]).
    pub fn validate(&self, s: &Section) -> Result<(), ConfigError> {
        s.non_negative(self.p0, "p0")?;
        s.positive(self.q, "q")?;
        s.positive(self.r, "r")
    }
}

impl AnnConfig {
    /// Range checks ([`Section`]).
    pub fn validate(&self, s: &Section) -> Result<(), ConfigError> {
        s.check(self.boundary.is_finite(), "boundary", "must be finite")?;
        self.kf.validate(&s.sub("kf"))
    }
}

impl FilterConfig {
    /// Range checks ([`Section`]).
    pub fn validate(&self, s: &Section) -> Result<(), ConfigError> {
        let a = &self.gyro_lowpass;
        let g = s.sub("gyro_lowpass");
        g.check((0.0..1.0).contains(&a.alpha_still), "alpha_still", "must be in [0, 1)")?;
        g.check((0.0..1.0).contains(&a.alpha_moving), "alpha_moving", "must be in [0, 1)")?;
        self.acc_kf.kf.validate(&s.sub("acc_kf.kf"))?;
        self.mag_kf.kf.validate(&s.sub("mag_kf.kf"))
    }
}

impl AttitudeConfig {
    /// Range checks ([`Section`]).
    pub fn validate(&self, s: &Section) -> Result<(), ConfigError> {
        s.check(
            self.singular_limit_deg.is_finite() && (0.0..90.0).contains(&self.singular_limit_deg),
            "singular_limit_deg",
            "must be in [0, 90)",
        )
    }
}

impl StrapdownConfig {
    /// Range checks ([`Section`]).
    pub fn validate(&self, s: &Section) -> Result<(), ConfigError> {
        s.positive_up_to(self.gravity_mps2, 100.0, "gravity_mps2")?;
        s.check(
            self.gap_periods.is_finite() && self.gap_periods > 1.0 && self.gap_periods <= 1e6,
            "gap_periods",
            "must exceed 1 (and be at most 1e6)",
        )?;
        s.positive(self.recalibrate_after_gap_s, "recalibrate_after_gap_s")?;
        s.positive_up_to(self.max_speed_foot_mps, 1000.0, "max_speed_foot_mps")
    }
}

impl EskfModeConfig {
    /// Range checks ([`Section`]); `startup_s` against the calibration's
    /// timeout is checked by [`Config::validate`].
    pub fn validate(&self, s: &Section) -> Result<(), ConfigError> {
        self.filter.validate(&s.sub("filter"))?;
        self.smoother.validate(&s.sub("smoother"))?;
        s.within(self.startup_s, 0.0, 600.0, "startup_s")?;
        s.non_negative(self.zupt_statistic_ref, "zupt_statistic_ref")?;
        s.non_negative(self.slow_gait_speed_mps, "slow_gait_speed_mps")?;
        s.non_negative(self.slow_gait_window_s, "slow_gait_window_s")?;
        s.non_negative(self.slow_gait_min_still_s, "slow_gait_min_still_s")?;
        s.non_negative(self.still_tilt_first_s, "still_tilt_first_s")?;
        s.check(
            self.still_tilt_max_deg.is_finite()
                && self.still_tilt_max_deg >= 0.0
                && self.still_tilt_max_deg < 90.0,
            "still_tilt_max_deg",
            "must be >= 0 and below 90 (0 = off)",
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_roundtrips_through_toml() {
        let cfg = Config::default();
        let text = cfg.to_toml();
        let back = Config::from_toml(&text).unwrap();
        assert_eq!(cfg, back);
        assert!(text.contains("acc_limit_g = 0.01"));
    }

    #[test]
    fn partial_file_keeps_defaults() {
        let cfg = Config::from_toml("mode = \"uog\"\n[detector]\nprofile = \"foot\"\n").unwrap();
        assert_eq!(cfg.mode, Mode::Uog);
        assert_eq!(cfg.detector.profile, Profile::Foot);
        assert_eq!(cfg.detector.handheld.gyro_limit_dps, 2.0);
    }

    #[test]
    fn unknown_field_is_named() {
        let err = Config::from_toml("[detector]\nacc_limt = 0.1\n").unwrap_err().to_string();
        assert!(err.contains("acc_limt"), "{err}");
    }

    #[test]
    fn invalid_values_are_named() {
        let err = Config::from_toml("[calibration]\nfield_gate = 2.0\n").unwrap_err().to_string();
        assert!(err.contains("calibration.field_gate"), "{err}");
        let err = Config::from_toml("[alignment]\nbody = \"PXPYNZ\"\n").unwrap_err().to_string();
        assert!(err.contains("alignment.body"), "{err}");
        let err = Config::from_toml("[calibration]\nacc_min = [-1.0, -1.0, -1.0]\n").unwrap_err().to_string();
        assert!(err.contains("acc_min"), "{err}");
        let err = Config::from_toml("[calibration]\nmag_offset = [1.0, 2.0, 3.0]\n").unwrap_err().to_string();
        assert!(err.contains("mag_offset/mag_matrix"), "{err}");
        let singular = "[calibration]\nacc_offset = [0.0, 0.0, 0.0]\nacc_matrix = [[1.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]]\n";
        assert!(Config::from_toml(singular).unwrap_err().to_string().contains("invertible"));
        let ok = "[calibration]\nmag_offset = [1.0, 2.0, 3.0]\nmag_matrix = [[1.0, 0.1, 0.0], [0.1, 1.0, 0.0], [0.0, 0.0, 1.0]]\n";
        assert!(Config::from_toml(ok).unwrap().calibration.mag_matrix.is_some());
        let err = Config::from_toml("[alignment]\nbody = \"PXPX\"\n").unwrap_err().to_string();
        assert!(err.contains("PXPX"), "{err}");
        let err = Config::from_toml("[detector]\nfallback_min_still_s = -0.01\n").unwrap_err().to_string();
        assert!(err.contains("detector.fallback_min_still_s"), "{err}");
        let err = Config::from_toml("[detector]\nrun_swing_statistic = 1e5\n").unwrap_err().to_string();
        assert!(err.contains("detector.run_swing_statistic"), "{err}");
        for key in [
            "run_impact_g",
            "run_hold_s",
            "run_stance_statistic",
            "run_still_gyro_dps",
            "run_contact_s",
            "run_replay_acc_g",
            "run_impact_swing_dps",
            "run_impact_swing_s",
        ] {
            let err = Config::from_toml(&format!("[detector]\n{key} = -1.0\n")).unwrap_err().to_string();
            assert!(err.contains(&format!("detector.{key}")), "{err}");
        }
    }

    #[test]
    fn get_set_reset_by_dotted_key() {
        let mut cfg = Config::default();
        assert_eq!(cfg.get("mode"), Some(toml::Value::from("eskf")));
        assert_eq!(cfg.get("detector.foot.still_limit"), Some(toml::Value::from(4)));
        assert_eq!(cfg.get("calibration.acc_min"), None);
        assert_eq!(cfg.get("bogus"), None);
        assert!(cfg.get("").is_some_and(|v| v.is_table()));
        cfg.set("mode", "uog".into()).unwrap();
        cfg.set("calibration.acc_min", toml::Value::try_from([-1.0, -1.0, -1.0]).unwrap()).unwrap_err();
        assert_eq!(cfg.calibration.acc_min, None, "an invalid set leaves the configuration unchanged");
        let mut t = toml::Table::new();
        t.insert("acc_min".into(), toml::Value::try_from([-1.0, -1.0, -1.0]).unwrap());
        t.insert("acc_max".into(), toml::Value::try_from([1.0, 1.0, 1.0]).unwrap());
        cfg.set("calibration", t.into()).unwrap();
        assert_eq!(cfg.calibration.acc_max, Some([1.0; 3]));
        assert_eq!(cfg.calibration.startup_s, 2.0, "a table merges");
        cfg.set("detector.foot.acc_limit_g", 1.into()).unwrap();
        assert_eq!(cfg.detector.foot.acc_limit_g, 1.0);
        let e = cfg.set("detector.lookahead", "x".into()).unwrap_err().to_string();
        assert!(e.starts_with("configuration key `detector.lookahead`"), "{e}");
        let e = cfg.set("detector.foot.bogus", 1.into()).unwrap_err().to_string();
        assert!(e.contains("bogus"), "{e}");
        let e = cfg.set("mode.x", 1.into()).unwrap_err().to_string();
        assert!(e.contains("`mode` is not a section"), "{e}");
        let e = cfg.set("detector.lookahead", 5000.into()).unwrap_err().to_string();
        assert!(e.contains("detector.lookahead"), "{e}");
        cfg.reset("calibration.acc_min").unwrap_err();
        cfg.reset("calibration").unwrap();
        assert_eq!(cfg.calibration, CalibrationConfig::default());
        cfg.reset("mode").unwrap();
        assert_eq!(cfg.mode, Mode::Eskf);
        assert!(cfg.set("", 1.into()).is_err());
    }

    #[test]
    fn retired_keys_say_what_became_of_them() {
        let err = Config::from_toml("[detector]\nstance_min_ratio = 1.25\n").unwrap_err().to_string();
        assert!(err.contains("`detector.stance_min_ratio` is no longer a setting"), "{err}");
        let err = Config::from_toml("[eskf.filter]\nzupt_roll_lever_m = 0.1\n").unwrap_err().to_string();
        assert!(err.contains("eskf.filter.zupt_roll_lever_m"), "{err}");
        let err = Config::from_toml("[eskf]\nfilter = { heading_bias_turn_deg = 1.0 }\n").unwrap_err();
        assert!(matches!(err, ConfigError::Retired { .. }), "{err}");
        let mut cfg = Config::default();
        let err = cfg.set("calibration.startup_tilt", "end".into()).unwrap_err().to_string();
        assert!(err.contains("`calibration.startup_tilt` is no longer a setting"), "{err}");
        let mut t = toml::Table::new();
        t.insert("or_sillystatus".into(), true.into());
        let err = cfg.set("detector", t.into()).unwrap_err().to_string();
        assert!(err.contains("detector.or_sillystatus"), "{err}");
        // a key of the same name elsewhere is not retired
        assert!(cfg.set("detector.lookahead", 4.into()).is_ok());
        assert!(Config::from_toml("[detector]\nlookahead = 4\n").is_ok());
        let err = Config::from_toml("[detector]\nrun_impact_g = 0.0\n").unwrap_err().to_string();
        assert!(err.contains("`detector.run_impact_g` is no longer a setting: it is fixed at 7.0"), "{err}");
        let err = Config::from_toml("[filters.mag_kf.kf]\nq = 1.0\n").unwrap_err().to_string();
        assert!(err.contains("filters.mag_kf.kf.q"), "{err}");
        // every retired or fixed key really is gone
        for (key, _) in RETIRED_KEYS.iter().chain(FIXED_KEYS) {
            assert!(Config::default().get(key).is_none(), "{key} is still a key");
        }
    }

    #[test]
    fn mode_names_roundtrip() {
        for m in Mode::ALL {
            assert_eq!(m.name().parse::<Mode>().unwrap(), m);
        }
        assert!("bogus".parse::<Mode>().is_err());
    }

    #[test]
    fn smoother_settings_are_checked_and_off_by_default() {
        let c = Config::default();
        assert!(!c.eskf.smoother.enabled);
        let ok = Config::from_toml("[eskf.smoother]\nenabled = true\n").unwrap();
        assert!(ok.eskf.smoother.enabled);
        // the fixed values are still checked where Rust code sets them
        let mut bad = Config::default();
        bad.eskf.smoother.still_samples = 0;
        assert!(bad.validate().unwrap_err().to_string().contains("eskf.smoother.still_samples"));
        bad.eskf.smoother.still_samples = 1;
        bad.eskf.smoother.max_samples = 1;
        assert!(bad.validate().unwrap_err().to_string().contains("eskf.smoother.max_samples"));
    }

    #[test]
    fn fixed_values_keep_their_range_checks() {
        let mut c = Config::default();
        c.eskf.filter.heading_bias_tau_s = 0.0;
        assert!(c.validate().unwrap_err().to_string().contains("eskf.filter.heading_bias_tau_s"));
        let mut c = Config::default();
        c.eskf.filter.heading_bias_sigma = -0.1;
        assert!(c.validate().unwrap_err().to_string().contains("eskf.filter.heading_bias_sigma"));
        let mut c = Config::default();
        c.eskf.filter.heading_sigma = 0.0;
        c.eskf.filter.heading_bias_sigma = 0.0;
        assert!(c.validate().unwrap_err().to_string().contains("eskf.filter.heading_sigma"));
        let mut c = Config::default();
        c.eskf.slow_gait_window_s = -1.0;
        assert!(c.validate().unwrap_err().to_string().contains("eskf.slow_gait_window_s"));
        let err = Config::from_toml("[eskf.filter]\nheading_sigma = nan\n").unwrap_err().to_string();
        assert!(err.contains("eskf.filter.heading_sigma"), "{err}");
    }

    #[test]
    fn every_section_checks_its_ranges() {
        for (toml, field) in [
            ("[detector.classical]\nwindow = 1000000000\n", "detector.classical.window"),
            ("[detector.classical]\nwindow = 0\n", "detector.classical.window"),
            ("[detector.handheld]\nstill_limit = 4000000000\n", "detector.handheld.still_limit"),
            ("[detector.foot]\nacc_limit_g = 0.0\n", "detector.foot.acc_limit_g"),
            ("[detector.adaptive]\nfactor = 0.0\n", "detector.adaptive.factor"),
            ("[eskf.filter]\nacc_noise = nan\n", "eskf.filter.acc_noise"),
            ("[eskf.filter]\nacc_noise = 0.0\n", "eskf.filter.acc_noise"),
            ("[eskf.filter]\ngyr_noise = -1.0\n", "eskf.filter.gyr_noise"),
            ("[eskf.filter]\nzupt_sigma = inf\n", "eskf.filter.zupt_sigma"),
            ("[eskf.filter]\nzupt_sigma = 0.0\n", "eskf.filter.zupt_sigma"),
            ("[eskf.filter]\nzaru_sigma = -0.1\n", "eskf.filter.zaru_sigma"),
            ("[eskf.filter]\nacc_bias_walk = nan\n", "eskf.filter.acc_bias_walk"),
            ("[eskf.filter]\ninit_gyr_bias_sigma = inf\n", "eskf.filter.init_gyr_bias_sigma"),
            ("[eskf]\nstartup_s = nan\n", "eskf.startup_s"),
            ("[ann.kf]\np0 = 1.0\nq = 0.0\nr = 2.0\n", "ann.kf.q"),
            ("[filters.gyro_lowpass]\nalpha_still = 1.0\n", "filters.gyro_lowpass.alpha_still"),
            ("[units]\ndefault_rate_hz = 1e12\n", "units.default_rate_hz"),
            ("[units]\nacc_g_per_lsb = 0.0\n", "units.acc_g_per_lsb"),
            ("[strapdown]\ngravity_mps2 = 1e308\n", "strapdown.gravity_mps2"),
            ("[calibration]\nstartup_s = 1e9\n", "calibration.startup_s"),
            ("[calibration]\nlocal_field_ut = 1e308\n", "calibration.local_field_ut"),
            (
                "[calibration]\nacc_offset = [1e308, 0.0, 0.0]\nacc_matrix = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]\n",
                "calibration.acc_offset",
            ),
            (
                "[calibration]\nmag_offset = [0.0, 0.0, 0.0]\nmag_matrix = [[1e308, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]\n",
                "calibration.mag_matrix",
            ),
            (
                "[calibration]\nacc_min = [-1e308, -1.0, -1.0]\nacc_max = [1.0, 1.0, 1.0]\n",
                "calibration.acc_min",
            ),
        ] {
            let err = Config::from_toml(toml).expect_err(toml).to_string();
            assert!(err.contains(&format!("`{field}`")), "{toml}: {err}");
        }
    }

    #[test]
    fn partial_nested_tables_keep_the_defaults_of_their_place() {
        let cfg = Config::from_toml("[detector.handheld]\nstill_limit = 8\n").unwrap();
        let d = DetectorConfig::default();
        assert_eq!(cfg.detector.handheld, SillyThresholds { still_limit: 8, ..d.handheld });
        let cfg = Config::from_toml("[detector.foot]\ngyro_limit_dps = 30.0\n").unwrap();
        assert_eq!(cfg.detector.foot, SillyThresholds { gyro_limit_dps: 30.0, ..d.foot });
        assert_eq!(cfg.detector.handheld, d.handheld);
        let cfg =
            Config::from_toml("[filters.gyro_lowpass]\nalpha_still = 0.5\n[ann.kf]\nr = 3.0\n").unwrap();
        assert_eq!(cfg.filters.gyro_lowpass.alpha_still, 0.5);
        assert_eq!(cfg.filters.gyro_lowpass.alpha_moving, 0.0);
        assert_eq!(cfg.ann.kf, KalmanConstants { r: 3.0, ..AnnConfig::default().kf });
        let cfg = Config::from_toml("[filters.acc_kf]\nenabled = true\n").unwrap();
        assert!(cfg.filters.acc_kf.enabled);
        assert_eq!(cfg.filters.acc_kf.kf, FilterConfig::default().acc_kf.kf);
        // unknown fields are still named, in partial tables too
        let err = Config::from_toml("[detector.handheld]\nstill_limt = 8\n").unwrap_err().to_string();
        assert!(err.contains("still_limt"), "{err}");
        let err = Config::from_toml("[detector.handheld]\nstill_limit = 0\n").unwrap_err().to_string();
        assert!(err.contains("detector.handheld.still_limit"), "{err}");
    }
}
