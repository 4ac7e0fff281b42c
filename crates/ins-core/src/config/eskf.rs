//! The `eskf` mode: its detector, its filter and its gates.

use super::*;
use serde::{Deserialize, Serialize};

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
