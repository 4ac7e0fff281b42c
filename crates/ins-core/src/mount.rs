//! Where the unit is carried: on a foot or in the hand (`mount`, docs/handheld.md).
//!
//! The mount decides how position is formed. On a foot, the strapdown filter
//! integrates and every stance stops it (zero-velocity updates). In the hand
//! no stance ever comes, so the position is the sum of the steps
//! ([`crate::pdr`]): a hand that does not step does not translate.
//!
//! `auto` decides causally, from the dynamics:
//! - it starts in the hand;
//! - it takes the foot at the first sample with a foot's swing (the detector's
//!   `auto_foot_gyro_dps` / `auto_foot_acc_g`, hundreds of °/s or several g:
//!   the same switch that selects SillyStatus' foot thresholds, so a foot
//!   recording is navigated exactly as with `mount = "foot"` once it is seen),
//!   or at a foot's dead-still stances in a stride's rhythm ([`FootStance`]:
//!   the slowest walks, whose swings never reach those limits);
//! - it goes back to the hand, for good, when `auto_hand_steps` steps in a row
//!   pass without a single sample of a foot's dynamics between them: a foot
//!   swings past those limits at nearly every stride (the gentlest pyshoe
//!   walks: at most 10 steps in a row below them), a hand walking does not,
//!   but a phone waved through its calibration figure-eights can (all 24
//!   `ipin_handheld` walks start so). The position then continues from where
//!   the output was at the last sample of foot dynamics, plus the steps since;
//! - and, as long as no stride has been seen (a swing, a stance within 1.5 s
//!   of it — 50 ms with the rate below 20 °/s and the specific force within
//!   0.05 g of 1 g — and another swing within 2 s of that; a phone waved through its calibration figure-eights and then held
//!   still, as in every `ipin_handheld` walk, rarely shows one), it hands a unit that has stood (no foot dynamics,
//!   no step candidate) for `auto_hand_after_s` back to the hand until the
//!   next swing: a standing foot and a standing hand both stay where they
//!   are, and a phone held still after its calibration walks on in the hand
//!   from its first step.

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// The configured mount (`mount`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Mount {
    /// Decide from the dynamics (see the module docs).
    Auto,
    /// On a foot: strapdown with zero-velocity updates (the default: `auto`
    /// costs the foot recordings too much yet, docs/handheld.md).
    #[default]
    Foot,
    /// In the hand: pedestrian dead reckoning.
    Hand,
}

impl Mount {
    /// The configuration name.
    pub fn name(self) -> &'static str {
        match self {
            Mount::Auto => "auto",
            Mount::Foot => "foot",
            Mount::Hand => "hand",
        }
    }
}

/// The mount in use at a sample.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Carried {
    /// In the hand: position from the steps.
    #[default]
    Hand,
    /// On a foot: position from the strapdown filter.
    Foot,
}

impl Carried {
    /// `"hand"` or `"foot"`.
    pub fn name(self) -> &'static str {
        match self {
            Carried::Hand => "hand",
            Carried::Foot => "foot",
        }
    }
}

/// What [`MountDecider::push`] asks the engine to do.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Change {
    /// Keep the mount.
    Keep,
    /// Switch to the foot now.
    ToFoot,
    /// Switch back to the hand, for good, from the output at the last swing.
    ToHand,
    /// A foot that stood: to the hand, from where the output is, until the
    /// next swing.
    Stood,
}

/// A foot's rest between two swings: the stance that no hand shows.
///
/// A foot on the floor is dead still for part of every stride, even in the
/// slowest shuffle, whose swings stay far below a foot's usual hundreds of
/// °/s (the two slowest pyshoe walks never pass 250 °/s): within the thesis'
/// own hand-held still limits (`detector.handheld`: 0.01 g, 2 °/s), with
/// motion before it and motion again soon after it. A hand that walks is never
/// that still (none of the 24 `ipin_handheld` walks shows one such rest, in
/// their walking, stops or calibration waving), and a hand that stands
/// between steps stands longer than a stance lasts.
#[derive(Debug, Clone)]
pub struct FootStance {
    /// Time since the last motion sample, s (∞: none yet).
    since_motion_s: f64,
    /// The quiet gap since the last motion held a dead-still sample.
    rested: bool,
    /// Time since the last stance, s (∞: none yet).
    since_stance_s: f64,
    /// Stances in a row, each within `STANCE_RHYTHM_S` of the one before.
    in_row: u32,
}

/// Motion that bounds a stance: |ω| above this, deg/s, ...
const STANCE_MOTION_DPS: f64 = 40.0;
/// ... or the specific force this far from 1 g.
const STANCE_MOTION_G: f64 = 0.15;
/// Longest stance between two motions, s: a foot rests for well under a
/// second between swings in a walk (0.5–0.8 s in the slowest pyshoe walks);
/// the thesis' step-and-stop stands 1.2 s.
const STANCE_MAX_S: f64 = 1.0;
/// A foot's stances recur at every stride: the next within this many
/// seconds, s ...
const STANCE_RHYTHM_S: f64 = 3.0;
/// ... and this many in a row before they count (a hand shows a rest like a
/// stance now and then, alone: 0–3 in an `ipin_handheld` walk, never two
/// in a row).
const STANCES_IN_ROW: u32 = 2;

impl Default for FootStance {
    fn default() -> Self {
        FootStance { since_motion_s: f64::INFINITY, rested: false, since_stance_s: f64::INFINITY, in_row: 0 }
    }
}

impl FootStance {
    /// Feed one sample (bias-corrected rate, calibrated specific force) and
    /// whether it lies within the hand-held still limits. True at the first
    /// motion sample after a dead-still stance of at most `STANCE_MAX_S`, once
    /// `STANCES_IN_ROW` of them have followed each other in a foot's rhythm.
    pub fn push(&mut self, gyr_dps: &Vector3<f64>, acc_g: &Vector3<f64>, dead_still: bool, dt: f64) -> bool {
        let motion = gyr_dps.norm() > STANCE_MOTION_DPS || (acc_g.norm() - 1.0).abs() > STANCE_MOTION_G;
        self.since_stance_s += dt;
        if motion {
            let stance = self.rested && self.since_motion_s <= STANCE_MAX_S;
            self.since_motion_s = 0.0;
            self.rested = false;
            if !stance {
                return false;
            }
            self.in_row =
                if self.since_stance_s <= STANCE_RHYTHM_S { self.in_row.saturating_add(1) } else { 1 };
            self.since_stance_s = 0.0;
            self.in_row >= STANCES_IN_ROW
        } else {
            self.since_motion_s += dt;
            self.rested |= dead_still;
            false
        }
    }
}

/// The causal mount decision of `auto` (fixed for `foot` and `hand`).
#[derive(Debug, Clone)]
pub struct MountDecider {
    mount: Mount,
    carried: Carried,
    hand_steps: u32,
    hand_after_s: f64,
    quiet_s: f64,
    since_swing_s: f64,
    swung: bool,
    /// Time since a stance that followed a swing (∞: none pending).
    since_stance_s: f64,
    strides: u32,
    steps_without_swing: u32,
    decided_hand: bool,
    switches: u32,
}

impl MountDecider {
    /// A decider for the configured mount; `hand_steps` is
    /// `detector.auto_hand_steps` (0: `auto` never goes back to the hand).
    pub fn new(mount: Mount, hand_steps: u32, hand_after_s: f64) -> Self {
        MountDecider {
            mount,
            carried: if mount == Mount::Foot { Carried::Foot } else { Carried::Hand },
            hand_steps,
            hand_after_s,
            quiet_s: 0.0,
            since_swing_s: f64::INFINITY,
            swung: false,
            since_stance_s: f64::INFINITY,
            strides: 0,
            steps_without_swing: 0,
            decided_hand: false,
            switches: 0,
        }
    }

    /// The mount in use.
    pub fn carried(&self) -> Carried {
        self.carried
    }

    /// How often `auto` changed its mind.
    pub fn switches(&self) -> u32 {
        self.switches
    }

    /// Strides seen: swing, stance within 1.5 s, swing within 2 s.
    pub fn strides(&self) -> u32 {
        self.strides
    }

    /// Feed one (delayed) sample: whether a foot's dynamics have been seen so
    /// far (the detector's switch), whether this sample shows them, whether it
    /// is part of a stance (see the module docs), whether a step was taken, whether the
    /// steps stand (no walk, no candidate), and the sample period.
    pub fn push(
        &mut self,
        foot_seen: bool,
        swing: bool,
        still: bool,
        step: bool,
        standing: bool,
        dt: f64,
    ) -> Change {
        if self.mount != Mount::Auto {
            return Change::Keep;
        }
        self.since_stance_s += dt;
        if swing {
            if self.since_stance_s <= 2.0 {
                self.strides = self.strides.saturating_add(1);
            }
            self.since_stance_s = f64::INFINITY;
            self.since_swing_s = 0.0;
            self.swung = true;
        } else {
            self.since_swing_s += dt;
        }
        if still && self.swung {
            self.swung = false;
            if self.since_swing_s <= 1.5 {
                self.since_stance_s = 0.0;
            }
        }
        if swing {
            self.steps_without_swing = 0;
        } else if step {
            self.steps_without_swing = self.steps_without_swing.saturating_add(1);
        }
        self.quiet_s = if swing || !standing { 0.0 } else { self.quiet_s + dt };
        match self.carried {
            Carried::Hand if foot_seen && swing && !self.decided_hand => {
                self.carried = Carried::Foot;
                self.switches += 1;
                self.steps_without_swing = 0;
                Change::ToFoot
            }
            Carried::Foot if self.hand_steps > 0 && self.steps_without_swing >= self.hand_steps => {
                self.carried = Carried::Hand;
                self.decided_hand = true;
                self.switches += 1;
                Change::ToHand
            }
            Carried::Foot
                if self.strides == 0 && self.hand_after_s > 0.0 && self.quiet_s >= self.hand_after_s =>
            {
                self.carried = Carried::Hand;
                self.switches += 1;
                Change::Stood
            }
            _ => Change::Keep,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fixed_mounts_never_change() {
        let mut f = MountDecider::new(Mount::Foot, 8, 5.0);
        let mut h = MountDecider::new(Mount::Hand, 8, 5.0);
        for k in 0..100 {
            assert_eq!(f.push(k > 10, k > 10, false, k % 3 == 0, true, 0.5), Change::Keep);
            assert_eq!(h.push(k > 10, k > 10, false, k % 3 == 0, true, 0.5), Change::Keep);
        }
        assert_eq!(f.carried(), Carried::Foot);
        assert_eq!(h.carried(), Carried::Hand);
    }

    #[test]
    fn auto_takes_the_foot_at_its_swing_and_keeps_it_while_it_swings_now_and_then() {
        let mut d = MountDecider::new(Mount::Auto, 8, 5.0);
        assert_eq!(d.push(false, false, false, false, true, 0.01), Change::Keep);
        assert_eq!(d.carried(), Carried::Hand);
        assert_eq!(d.push(true, true, false, false, true, 0.01), Change::ToFoot);
        for k in 0..200 {
            // a step every other sample, a swing every seventh step
            assert_eq!(d.push(true, k % 14 == 1, false, k % 2 == 0, false, 0.01), Change::Keep);
        }
        assert_eq!(d.carried(), Carried::Foot);
    }

    #[test]
    fn auto_goes_back_to_the_hand_for_good_after_steps_without_a_swing() {
        let mut d = MountDecider::new(Mount::Auto, 8, 5.0);
        d.push(true, true, false, false, true, 0.01);
        let mut change = None;
        for k in 0..8 {
            let c = d.push(true, false, false, true, false, 0.01);
            if c != Change::Keep {
                change = Some((k, c));
            }
        }
        assert_eq!(change, Some((7, Change::ToHand)));
        // the foot's dynamics seen again do not undo it
        assert_eq!(d.push(true, true, false, false, true, 0.01), Change::Keep);
        assert_eq!(d.carried(), Carried::Hand);
        assert_eq!(d.switches(), 2);
    }

    #[test]
    fn a_phone_waved_then_held_still_has_not_strode() {
        let mut d = MountDecider::new(Mount::Auto, 20, 5.0);
        d.push(true, true, false, false, true, 0.01);
        for k in 0..1000 {
            // swings every 0.2 s for 4 s, then held still
            d.push(true, k < 400 && k % 20 == 0, k >= 420, false, true, 0.01);
        }
        assert_eq!(d.strides(), 0);
        assert_eq!(d.carried(), Carried::Hand, "handed back after 5 s held still");
    }

    #[test]
    fn a_foot_that_stands_is_handed_to_the_hand_until_it_swings_again() {
        let mut d = MountDecider::new(Mount::Auto, 20, 5.0);
        assert_eq!(d.push(true, true, false, false, true, 0.01), Change::ToFoot);
        let mut stood = None;
        for k in 0..600 {
            if d.push(true, false, false, false, true, 0.01) == Change::Stood {
                stood = Some(k);
            }
        }
        // 5 s of 10 ms samples (the sum of the periods reaches 5 s at the 500th or 501st)
        assert!(matches!(stood, Some(498..=500)), "{stood:?}");
        assert_eq!(d.carried(), Carried::Hand);
        assert_eq!(d.push(true, true, false, false, true, 0.01), Change::ToFoot);
    }

    #[test]
    fn a_foot_that_has_strode_is_not_handed_back_when_it_stands() {
        let mut d = MountDecider::new(Mount::Auto, 20, 5.0);
        assert_eq!(d.push(true, true, false, false, true, 0.01), Change::ToFoot);
        // the stance 0.3 s after the swing, the next swing 0.5 s later
        for k in 0..80 {
            d.push(true, k == 79, k == 29, false, true, 0.01);
        }
        assert_eq!(d.strides(), 1);
        for _ in 0..1000 {
            assert_eq!(d.push(true, false, true, false, true, 0.01), Change::Keep);
        }
        assert_eq!(d.carried(), Carried::Foot);
    }

    #[test]
    fn dead_still_rests_between_motions_in_a_rhythm_are_a_foot_s_stances() {
        let mut f = FootStance::default();
        let swing = Vector3::new(0.0, 80.0, 0.0);
        let rest = Vector3::zeros();
        let g = Vector3::new(0.0, 0.0, 1.0);
        assert!(!f.push(&swing, &g, false, 0.01));
        // 0.6 s at rest, then the next swing: from the second in a row on
        for k in 0..3 {
            for _ in 0..60 {
                assert!(!f.push(&rest, &g, true, 0.01));
            }
            assert_eq!(f.push(&swing, &g, false, 0.01), k >= 1);
        }
        // a hand's rest: not dead still (tremor), or longer than a stance
        for _ in 0..60 {
            assert!(!f.push(&Vector3::new(3.0, 0.0, 0.0), &g, false, 0.01));
        }
        assert!(!f.push(&swing, &g, false, 0.01));
        for _ in 0..150 {
            assert!(!f.push(&rest, &g, true, 0.01));
        }
        assert!(!f.push(&swing, &g, false, 0.01), "1.5 s is a stand, not a stance");
    }
}
