//! The classical still decision, composed once: SillyStatus, then the
//! hand-over to the window detector (or the network) when SillyStatus stays
//! silent, then a running foot's stance under the run latch. The engine runs
//! it on every sample; the pre-walk replay runs a fresh one from the foot's
//! thresholds over the samples it takes back (docs/navigation.md).

use nalgebra::Vector3;

use super::{Handover, HandoverCues, MotionDetector, SillyStatus};
use crate::config::DetectorConfig;

/// What [`StillChain::push`] needs of one sample.
#[derive(Debug, Clone, Copy)]
pub struct ChainInput<'a> {
    /// Angular rate, bias removed, °/s.
    pub gyr_dps: &'a Vector3<f64>,
    /// Specific force, g.
    pub acc_g: &'a Vector3<f64>,
    /// The fallback's decision (the window detector's, or the network's with
    /// `eskf.detector = "ann-fallback"`); `None` without one.
    pub fallback: Option<bool>,
    /// The window detector's statistic (NaN without one).
    pub statistic: f64,
    /// Sample period, s.
    pub dt: f64,
}

/// One sample's decisions.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ChainDecision {
    /// SillyStatus alone.
    pub silly: bool,
    /// The chain's decision: SillyStatus or its fallback, or a running
    /// foot's stance while the run latch holds.
    pub still: bool,
    /// A running foot's stance on the wider limits (whether or not the latch holds).
    pub run_stance: bool,
    /// SillyStatus switched to the foot's thresholds at this sample.
    pub became_foot: bool,
}

/// SillyStatus with its fallback and run latch.
#[derive(Debug, Clone)]
pub struct StillChain {
    silly: SillyStatus,
    handover: Handover,
}

impl StillChain {
    /// The engine's chain: SillyStatus on its configured profile.
    pub fn new(d: &DetectorConfig) -> Self {
        StillChain { silly: SillyStatus::new(d), handover: Handover::from_config(d) }
    }

    /// A chain on the foot's thresholds from the start, as after a still
    /// period (the pre-walk replay).
    pub fn foot(d: &DetectorConfig) -> Self {
        StillChain { silly: SillyStatus::foot_after_still(d), handover: Handover::from_config(d) }
    }

    /// SillyStatus is on the foot's thresholds.
    pub fn is_foot(&self) -> bool {
        self.silly.is_foot()
    }

    /// The run latch holds (an impact of a run within its hold time).
    pub fn running(&self) -> bool {
        self.handover.running()
    }

    /// Sample index at which SillyStatus switched to the foot's thresholds.
    pub fn switched_to_foot_at(&self) -> Option<u64> {
        self.silly.switched_to_foot_at()
    }

    /// Forget the history (a recalibration).
    pub fn reset(&mut self) {
        self.silly.reset();
        self.handover.reset();
    }

    /// Feed one sample.
    pub fn push(&mut self, x: &ChainInput<'_>) -> ChainDecision {
        let was_foot = self.silly.is_foot();
        let silly = self.silly.push_vectors(x.gyr_dps, x.acc_g);
        let became_foot = !was_foot && self.silly.is_foot();
        if became_foot {
            // the fallback's clock starts with the foot dynamics: motion before
            // the first step (weight shift, heel lift) does not count
            self.handover.restart_clock();
        }
        // The window detector's "still" counts only for a foot mounting (the
        // `foot` profile, or `auto` once it has seen foot dynamics): SHOE is a
        // stance detector, and in a hand it calls fluent motion still (case V:
        // 2.9 % of moving samples instead of 0.2 %).
        let cues = HandoverCues {
            statistic: x.statistic,
            foot: self.silly.is_foot(),
            acc_norm_g: x.acc_g.norm(),
            gyr_norm_dps: x.gyr_dps.norm(),
            dt: x.dt,
        };
        let handed = self.handover.decide(silly, x.fallback, &cues);
        // a running foot's stance (the run latch holds): wider limits
        let run_stance = self.handover.run_stance(x.gyr_dps.amax(), &cues);
        let still = handed || (run_stance && self.handover.running() && self.silly.is_foot());
        ChainDecision { silly, still, run_stance, became_foot }
    }
}
