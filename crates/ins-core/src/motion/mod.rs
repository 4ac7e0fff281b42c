//! Motion-state detectors: SillyStatus (6.3), the network detector wrapper
//! (scalar LKF + "NN status boundary", 6.4.1 and 7.2.3) and the look-ahead delay
//! of 6.3 step 2.

use crate::types::Sample;

mod chain;
mod handover;
mod lookahead;
mod network;
mod sillystatus;
mod slow_gait;
mod window;

pub use chain::{ChainDecision, ChainInput, StillChain};
pub use handover::{Handover, HandoverCues};
pub use lookahead::LookAhead;
pub use network::NetworkDetector;
pub use sillystatus::SillyStatus;
pub use slow_gait::SlowGaitGate;
pub use window::WindowDetector;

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

#[cfg(test)]
mod tests;
