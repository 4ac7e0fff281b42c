//! SillyStatus, the thesis' still detector (6.3), with its threshold profiles.

use super::{Detection, MotionDetector};
use crate::config::{DetectorConfig, Profile, SillyThresholds};
use crate::types::Sample;
use nalgebra::Vector3;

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
