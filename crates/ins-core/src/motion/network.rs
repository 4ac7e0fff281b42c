//! The thesis' network detector: a score model's raw output through the
//! scalar LKF and the "NN status boundary" (6.4.1, 7.2.3).

use super::{Detection, MotionDetector, ScoreModel};
use crate::config::KalmanConstants;
use crate::filters::{ScalarKalman, below_boundary};
use crate::types::Sample;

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
