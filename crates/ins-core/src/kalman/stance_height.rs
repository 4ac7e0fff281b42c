//! The vertical channel of a walker: the foot (or the hand that stops with
//! the walker) returns to the same floor at every stance.
//!
//! Zero-velocity updates bound the velocity but not the height: a small
//! vertical error of each swing (a tilt error of a few tenths of a degree
//! turns part of a 20 m/s² swing into the vertical) adds up stride after
//! stride, and the height walks away while the horizontal track closes
//! (x-io short walk before this rule: 0.028 m 2D, 0.274 m 3D).
//!
//! The rule, one pseudo-measurement with two parameters: each still run (a
//! stance) is compared with the floor, the height at the end of the previous
//! stance. When the height has changed by at most `gate_m` since then, the
//! stance is on the same floor, and every still sample of it observes the
//! height equal to the floor's, `z = h_floor`, with standard deviation
//! `sigma_m` (a scalar update of the position's vertical error, like the
//! ZUPT's rows of the velocity). When it has changed by more, the walker has
//! climbed (or descended) a step: the stance is not constrained. Either way,
//! the height at the end of the stance is the next stance's floor. A step of
//! a stair rises 0.15–0.19 m, and a foot climbs two of them per stride, so a
//! gate below a riser lets every real step through, while the drift of one
//! stride on a level floor is millimetres (measured: docs/navigation.md,
//! "The vertical channel").
//!
//! What it does not see: a ramp or a slope whose rise per stance is below
//! the gate is taken for a level floor (its climb is lost), and a step up
//! that ends within the gate of the previous stance (a 5 cm door sill) is
//! flattened.

use serde::{Deserialize, Serialize};

/// `[eskf.filter.stance_height]`: the stance-height pseudo-measurement.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct StanceHeightConfig {
    /// Constrain the height of level stances (see the module).
    pub enabled: bool,
    /// Largest height change since the previous stance that counts as the
    /// same floor, m. Below a stair's riser (0.15–0.19 m).
    pub gate_m: f64,
    /// Standard deviation of the height observation of each still sample
    /// of a level stance, m.
    #[serde(skip)]
    pub sigma_m: f64,
}

impl Default for StanceHeightConfig {
    fn default() -> Self {
        StanceHeightConfig { enabled: true, gate_m: 0.12, sigma_m: 0.01 }
    }
}

/// Where the walker is in its stances.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub(crate) struct Floor {
    /// Height of the floor: the end of the previous stance, m.
    pub(crate) level: Option<f64>,
    /// In a still run.
    pub(crate) in_stance: bool,
    /// The current stance is on the floor (constrained).
    pub(crate) on_floor: bool,
    /// Height at the latest still sample of the current stance, m.
    pub(crate) last_z: f64,
}

impl Floor {
    /// One sample: `still` (the filter's decision) at the height `z` (the
    /// corrected height of this sample so far). Returns the floor's height
    /// when the sample should observe it.
    pub(crate) fn step(&mut self, cfg: &StanceHeightConfig, still: bool, z: f64) -> Option<f64> {
        if !still {
            if self.in_stance {
                self.in_stance = false;
                self.level = Some(self.last_z);
            }
            return None;
        }
        if !self.in_stance {
            self.in_stance = true;
            self.on_floor = self.level.is_some_and(|h| (z - h).abs() <= cfg.gate_m);
        }
        self.last_z = z;
        if self.on_floor { self.level } else { None }
    }

    /// The height after this sample's update (the latest still sample's).
    pub(crate) fn set_last(&mut self, z: f64) {
        if self.in_stance {
            self.last_z = z;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn level_stances_observe_the_floor_and_a_step_up_becomes_the_new_floor() {
        let cfg = StanceHeightConfig::default();
        let mut f = Floor::default();
        // first stance: no floor yet
        assert_eq!(f.step(&cfg, true, 0.0), None);
        assert_eq!(f.step(&cfg, true, 0.001), None);
        assert_eq!(f.step(&cfg, false, 0.05), None);
        assert_eq!(f.level, Some(0.001));
        // drifted 2 cm: the same floor, observed at each still sample
        assert_eq!(f.step(&cfg, true, 0.021), Some(0.001));
        assert_eq!(f.step(&cfg, true, 0.015), Some(0.001));
        f.set_last(0.002);
        assert_eq!(f.step(&cfg, false, 0.1), None);
        assert_eq!(f.level, Some(0.002));
        // a riser higher: not constrained, and the next floor
        assert_eq!(f.step(&cfg, true, 0.172), None);
        assert_eq!(f.step(&cfg, false, 0.2), None);
        assert_eq!(f.level, Some(0.172));
        assert_eq!(f.step(&cfg, true, 0.18), Some(0.172));
    }
}
