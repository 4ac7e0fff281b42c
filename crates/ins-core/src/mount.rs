//! Where the unit is carried: on a foot or in the hand (`mount`, docs/handheld.md).
//!
//! The mount decides how position is formed. On a foot, the strapdown filter
//! integrates and every stance stops it (zero-velocity updates). In the hand
//! no stance ever comes, so the position is the sum of the steps
//! ([`crate::pdr`]): a hand that does not step does not translate.
//!
//! `auto` decides causally, from the dynamics (docs/handheld.md):
//! - it starts *undecided*, and outputs the filter's position meanwhile: the
//!   filter is the foot's on every mount, so a foot recording is navigated
//!   as with `mount = "foot"` before and after its first swing;
//! - undecided, it takes the foot at the first sample with a foot's swing (the
//!   detector's `auto_foot_gyro_dps` / `auto_foot_acc_g`, hundreds of °/s or
//!   several g: the same switch that selects SillyStatus' foot thresholds), or
//!   at a foot's dead-still stances in a stride's rhythm ([`FootStance`]: the
//!   slowest walks, whose swings never reach those limits), and returns to
//!   the filter's own position;
//! - undecided (or open, below), in a walk of the steps begun without a
//!   foot's swing or rest,
//!   the steps give the position (from the output at the last still decision
//!   before it); once the walk ends, the filter's again, continuous;
//! - undecided or on the foot, it takes the hand, for good, when
//!   `auto_hand_steps` steps in a row pass without a foot's swing or a single
//!   dead-still rest between two motions ([`FootStance::ended`]) among them:
//!   a foot shows one or the other at every stride (the pyshoe and x-io walks:
//!   at most 9 steps in a row without), a walking hand neither (the
//!   simulator's hand stands dead still at the turn of Case V, two rests in a
//!   rhythm: for good, it is not taken for a foot there);
//! - undecided before any foot, a unit that has stood (no foot dynamics, no
//!   step candidate) for `auto_hand_after_s` does not translate: the output
//!   holds where it began to stand, at its last walk or swing, its last step
//!   candidate while the filter was aided ([`STEP_AIDED_S`]) or the start of
//!   its last real stop after a step's move ([`STOP_S`], [`STOP_STEP_M`]),
//!   and goes on from the filter's last still position when it moves again
//!   (docs/handheld.md, rule 5; a still hand's tremor or a
//!   table's noise moves the filter; a standing foot's zero-velocity updates
//!   keep it nearly where it is);
//! - on the foot, a unit that has stood for `auto_hand_after_s` stays the
//!   foot (the filter's position goes on) but is open to a walk of the steps,
//!   as undecided, until its next swing: a phone waved through its
//!   calibration figure-eights, then held still, as every `ipin_handheld`
//!   walk starts, walks on the steps from its first confirmed step.

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

/// The configured mount (`mount`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum Mount {
    /// Decide from the dynamics (see the module docs); the default.
    #[default]
    Auto,
    /// On a foot: strapdown with zero-velocity updates.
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
    /// `auto` before its first decision: the filter's position (a foot's
    /// navigation, which a foot default would give) until a foot or a hand
    /// shows itself.
    Undecided,
}

impl Carried {
    /// `"hand"`, `"foot"` or `"undecided"`.
    pub fn name(self) -> &'static str {
        match self {
            Carried::Hand => "hand",
            Carried::Foot => "foot",
            Carried::Undecided => "undecided",
        }
    }

    /// The position is the filter's (on the foot, or not decided yet).
    pub fn filter_position(self) -> bool {
        self != Carried::Hand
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
    /// A foot that stood: still the foot (the filter's position goes on), but
    /// open to a walk of the steps, as undecided, until its next swing.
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
    /// The last sample ended a stance (alone or in a row).
    ended: bool,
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
        FootStance {
            since_motion_s: f64::INFINITY,
            rested: false,
            since_stance_s: f64::INFINITY,
            in_row: 0,
            ended: false,
        }
    }
}

impl FootStance {
    /// The last sample ended one dead-still stance between two motions (in
    /// a rhythm or alone): a foot's evidence for `auto`'s step count.
    pub fn ended(&self) -> bool {
        self.ended
    }

    /// Feed one sample (bias-corrected rate, calibrated specific force) and
    /// whether it lies within the hand-held still limits. True at the first
    /// motion sample after a dead-still stance of at most `STANCE_MAX_S`, once
    /// `STANCES_IN_ROW` of them have followed each other in a foot's rhythm.
    pub fn push(&mut self, gyr_dps: &Vector3<f64>, acc_g: &Vector3<f64>, dead_still: bool, dt: f64) -> bool {
        let motion = gyr_dps.norm() > STANCE_MOTION_DPS || (acc_g.norm() - 1.0).abs() > STANCE_MOTION_G;
        self.since_stance_s += dt;
        self.ended = false;
        if motion {
            let stance = self.rested && self.since_motion_s <= STANCE_MAX_S;
            self.ended = stance;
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

/// A stop (still decisions at most [`STOP_GAP_S`] apart) that lasts this long
/// is a real stop of the unit, s
/// (where a unit that stands began to stand): longer than the detector's
/// still decisions inside a hand's walk, shorter than the stops of the
/// thesis' step and stop (1.2 s) and of a foot's stances at rest.
pub const STOP_S: f64 = 0.5;

/// Still decisions at most this far apart belong to one stop, s: a trembling
/// hand's decisions flicker within a stop; a step takes a second.
pub const STOP_GAP_S: f64 = 0.3;

/// Between two real stops the filter moved by a step if it moved this far, m:
/// a quarter of the thesis' 0.8 m step, more than a trembling hand's filter
/// drifts between its stops (centimetres on the simulator's still hand).
pub const STOP_STEP_M: f64 = 0.2;

/// A step candidate moves the hold's anchor with the output only while the
/// filter had a still decision at most this long before, s. Without still
/// decisions the filter is unaided and its drift grows with the square of
/// the time: from a tilt of a few tenths of a degree (the specific force then
/// leaks 0.03–0.09 m/s² of gravity) it passes [`STOP_STEP_M`] after about
/// 2–4 s, while the thesis' steps come with a stop every 1–2.4 s. A hand
/// trembling hard enough to make step candidates rarely makes still decisions.
pub const STEP_AIDED_S: f64 = 3.0;

/// What [`MountDecider::push`] needs of one (delayed) sample.
#[derive(Debug, Clone, Copy, Default)]
pub struct Cues {
    /// A foot's dynamics have been seen so far (the detector's switch, or a
    /// foot's stances in a rhythm).
    pub foot_seen: bool,
    /// This sample shows a foot's dynamics: above `detector.auto_foot_*`, or
    /// the end of a foot's stances in a rhythm ([`FootStance`]).
    pub swing: bool,
    /// This sample ends one dead-still stance between two motions
    /// ([`FootStance::ended`]): with `swing`, what a foot shows at every stride.
    pub rest: bool,
    /// Steps the dead reckoning took at this sample (a walk's confirmation
    /// takes several at once).
    pub steps: u32,
    /// The steps stand (no walk, no candidate).
    pub standing: bool,
    /// Sample period, s.
    pub dt: f64,
}

/// The causal mount decision of `auto` (fixed for `foot` and `hand`).
#[derive(Debug, Clone)]
pub struct MountDecider {
    mount: Mount,
    carried: Carried,
    hand_steps: u32,
    hand_after_s: f64,
    /// How long the steps have stood without a foot's swing, s.
    quiet_s: f64,
    /// Steps since the last swing or rest (a foot's evidence).
    steps_without_foot: u32,
    /// The foot was taken once.
    footed: bool,
    /// On the foot, it has stood for `hand_after_s` since its last swing:
    /// open to a walk of the steps, as undecided.
    stood: bool,
    switches: u32,
}

impl MountDecider {
    /// A decider for the configured mount; `hand_steps` is
    /// `detector.auto_hand_steps` (0: `auto` never goes to the hand by steps).
    pub fn new(mount: Mount, hand_steps: u32, hand_after_s: f64) -> Self {
        MountDecider {
            mount,
            carried: match mount {
                Mount::Foot => Carried::Foot,
                Mount::Hand => Carried::Hand,
                Mount::Auto => Carried::Undecided,
            },
            hand_steps,
            hand_after_s,
            quiet_s: 0.0,
            steps_without_foot: 0,
            footed: false,
            stood: false,
            switches: 0,
        }
    }

    /// The mount in use.
    pub fn carried(&self) -> Carried {
        self.carried
    }

    /// How often `auto` changed its mind (its first decision included).
    pub fn switches(&self) -> u32 {
        self.switches
    }

    /// Undecided before any foot, the unit has stood (no foot dynamics, no
    /// step candidate) for `auto_hand_after_s`: it does not translate, the output holds
    /// where it was when it began to stand (a still hand's tremor or a
    /// table's noise moves the filter, a standing foot's zero-velocity
    /// updates keep it where it is).
    pub fn holds(&self) -> bool {
        self.carried == Carried::Undecided
            && !self.footed
            && self.hand_after_s > 0.0
            && self.quiet_s >= self.hand_after_s
    }

    /// Undecided, or on a foot that has stood since its last swing: a walk of
    /// the steps begun without a foot's swing or rest walks on the steps.
    pub fn open(&self) -> bool {
        self.carried == Carried::Undecided || (self.carried == Carried::Foot && self.stood)
    }

    /// Whether the hand was taken for good.
    pub fn decided_hand(&self) -> bool {
        self.carried == Carried::Hand
    }

    /// Feed one (delayed) sample.
    pub fn push(&mut self, c: &Cues) -> Change {
        if self.mount != Mount::Auto {
            return Change::Keep;
        }
        if c.swing || c.rest {
            self.steps_without_foot = 0;
        } else {
            self.steps_without_foot = self.steps_without_foot.saturating_add(c.steps);
        }
        self.quiet_s = if c.swing || !c.standing { 0.0 } else { self.quiet_s + c.dt };
        let by_steps = self.hand_steps > 0 && self.steps_without_foot >= self.hand_steps;
        let was = self.carried;
        let change = match self.carried {
            Carried::Undecided if c.foot_seen && c.swing => {
                self.carried = Carried::Foot;
                self.footed = true;
                self.steps_without_foot = 0;
                Change::ToFoot
            }
            Carried::Foot if self.stood && c.swing => {
                self.stood = false;
                Change::ToFoot
            }
            Carried::Undecided | Carried::Foot if by_steps => {
                self.carried = Carried::Hand;
                self.stood = false;
                Change::ToHand
            }
            Carried::Foot if !self.stood && self.hand_after_s > 0.0 && self.quiet_s >= self.hand_after_s => {
                self.stood = true;
                Change::Stood
            }
            _ => Change::Keep,
        };
        if self.carried != was {
            self.switches += 1;
        }
        change
    }
}

/// Where a unit that stands began to stand, for `auto`'s hold
/// (docs/handheld.md, rule 5), from the output, the filter's position and
/// its still decisions.
///
/// - A stop is a run of still decisions at most [`STOP_GAP_S`] apart; it is
///   real once it has lasted [`STOP_S`].
/// - A real stop after the filter moved [`STOP_STEP_M`] since the last one is
///   a stop after a step: the anchor is the output at its start, and follows
///   the output through it while no hold acts (the filter's zero-velocity
///   updates go on correcting it).
/// - A walk or a swing anchors at the output of that sample, and so does a
///   pending step candidate while the filter had a still decision within
///   [`STEP_AIDED_S`].
#[derive(Debug, Clone)]
pub struct StandAnchor {
    at: Vector3<f64>,
    /// The current (or last) stop: first and latest still decision, s.
    t0: f64,
    prev_t: f64,
    /// Output and filter position at the stop's start.
    start: (Vector3<f64>, Vector3<f64>),
    real: bool,
    after_step: bool,
    /// The filter's position at the start of the last real stop.
    last_stop: Vector3<f64>,
    /// Time of the last stop after a step, s.
    step_stop_s: f64,
    /// The filter's position at the latest still decision.
    still_filter: Vector3<f64>,
}

/// What [`StandAnchor::push`] needs of one sample.
#[derive(Debug, Clone, Copy)]
pub struct StandInput {
    /// Time, s.
    pub time_s: f64,
    /// The filter's still decision.
    pub still: bool,
    /// The output's position (the mount's), m.
    pub output: Vector3<f64>,
    /// The filter's position, m.
    pub filter: Vector3<f64>,
    /// A walk of the steps or a foot's swing at this sample.
    pub moving: bool,
    /// A step candidate of the dead reckoning is pending (a step that did not
    /// become a walk) or a walk is under way.
    pub stepping: bool,
    /// The hold acts at this sample (the anchor stays).
    pub holding: bool,
}

impl Default for StandAnchor {
    fn default() -> Self {
        StandAnchor {
            at: Vector3::zeros(),
            t0: f64::NEG_INFINITY,
            prev_t: f64::NEG_INFINITY,
            start: (Vector3::zeros(), Vector3::zeros()),
            real: false,
            after_step: false,
            last_stop: Vector3::zeros(),
            step_stop_s: f64::NEG_INFINITY,
            still_filter: Vector3::zeros(),
        }
    }
}

impl StandAnchor {
    /// The output where the unit began to stand, m.
    pub fn anchor(&self) -> Vector3<f64> {
        self.at
    }

    /// A stop after a step came less than `s` before `time_s`: the unit is
    /// walking, whether or not its steps are seen.
    pub fn stepped_within(&self, time_s: f64, s: f64) -> bool {
        time_s - self.step_stop_s < s
    }

    /// The filter's position at its latest still decision, if that was at
    /// most `s` before `time_s` (where a step that begins now began).
    pub fn still_within(&self, time_s: f64, s: f64) -> Option<Vector3<f64>> {
        (time_s - self.prev_t <= s).then_some(self.still_filter)
    }

    /// Feed one sample (after the output is formed).
    pub fn push(&mut self, x: &StandInput) {
        // a step seen by the accelerometer moves the anchor with the output
        // where the filter is aided (a still decision within STEP_AIDED_S):
        // a trembling hand's filter without still decisions drifts by metres
        if x.moving || (x.stepping && x.time_s - self.prev_t <= STEP_AIDED_S) {
            self.at = x.output;
        }
        if !x.still {
            return;
        }
        if x.time_s - self.prev_t > STOP_GAP_S {
            self.t0 = x.time_s;
            self.start = (x.output, x.filter);
            self.real = false;
        }
        self.prev_t = x.time_s;
        self.still_filter = x.filter;
        if !self.real && x.time_s - self.t0 >= STOP_S {
            self.real = true;
            // a trembling hand's filter drifts by centimetres between its stops
            self.after_step = (self.start.1 - self.last_stop).norm() >= STOP_STEP_M;
            if self.after_step {
                self.step_stop_s = x.time_s;
                if !x.holding {
                    self.at = self.start.0;
                }
            }
            self.last_stop = self.start.1;
        } else if self.real && self.after_step && !x.holding {
            self.at = x.output;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Cues of a sample: foot seen, swing, rest, (unused), steps, standing (10 ms).
    fn cue(foot_seen: bool, swing: bool, rest: bool, _still: bool, steps: u32, standing: bool) -> Cues {
        Cues { foot_seen, swing, rest, steps, standing, dt: 0.01 }
    }

    #[test]
    fn fixed_mounts_never_change() {
        let mut f = MountDecider::new(Mount::Foot, 8, 5.0);
        let mut h = MountDecider::new(Mount::Hand, 8, 5.0);
        for k in 0..1000 {
            let c = cue(k > 10, k > 10, false, false, (k % 3 == 0) as u32, k > 500);
            assert_eq!(f.push(&c), Change::Keep);
            assert_eq!(h.push(&c), Change::Keep);
        }
        assert_eq!(f.carried(), Carried::Foot);
        assert_eq!(h.carried(), Carried::Hand);
    }

    #[test]
    fn auto_starts_undecided_on_the_filter_and_takes_the_foot_at_its_swing() {
        let mut d = MountDecider::new(Mount::Auto, 8, 5.0);
        assert_eq!(d.carried(), Carried::Undecided);
        assert!(d.carried().filter_position());
        assert_eq!(d.push(&cue(false, false, false, true, 0, true)), Change::Keep);
        assert_eq!(d.push(&cue(true, true, false, false, 0, false)), Change::ToFoot);
        for k in 0..200 {
            // a step every other sample, a swing every seventh step
            assert_eq!(
                d.push(&cue(true, k % 14 == 1, false, false, (k % 2 == 0) as u32, false)),
                Change::Keep
            );
        }
        assert_eq!(d.carried(), Carried::Foot);
        assert_eq!(d.switches(), 1);
    }

    #[test]
    fn a_walk_without_a_foot_s_swing_or_rest_is_a_hand_for_good() {
        let mut d = MountDecider::new(Mount::Auto, 8, 5.0);
        // a walk's confirmation takes four steps at once, then one at a time
        assert_eq!(d.push(&cue(false, false, false, false, 4, false)), Change::Keep);
        let mut change = None;
        for k in 0..4 {
            let c = d.push(&cue(false, false, false, false, 1, false));
            if c != Change::Keep {
                change = Some((k, c));
            }
        }
        assert_eq!(change, Some((3, Change::ToHand)));
        assert!(d.decided_hand());
        // a foot's dynamics seen later do not undo it
        assert_eq!(d.push(&cue(true, true, false, false, 0, false)), Change::Keep);
        assert_eq!(d.carried(), Carried::Hand);
    }

    #[test]
    fn a_foot_s_rests_keep_its_steps_from_counting_for_the_hand() {
        let mut d = MountDecider::new(Mount::Auto, 8, 5.0);
        d.push(&cue(true, true, false, false, 0, false));
        for k in 0..100 {
            // two steps between rests, never a swing
            assert_eq!(
                d.push(&cue(true, false, k % 3 == 0, false, (k % 3 != 0) as u32, false)),
                Change::Keep
            );
        }
        assert_eq!(d.carried(), Carried::Foot);
        let mut change = None;
        for k in 0..8 {
            let c = d.push(&cue(true, false, false, false, 1, false));
            if c != Change::Keep {
                change = Some((k, c));
            }
        }
        assert_eq!(change, Some((7, Change::ToHand)));
    }

    #[test]
    fn a_unit_that_stands_undecided_holds_until_it_moves() {
        let mut d = MountDecider::new(Mount::Auto, 20, 5.0);
        let mut held = None;
        for k in 0..600 {
            assert_eq!(d.push(&cue(false, false, false, k % 2 == 0, 0, true)), Change::Keep);
            if d.holds() && held.is_none() {
                held = Some(k);
            }
        }
        // 5 s of 10 ms samples (the sum of the periods reaches 5 s at the 500th or 501st)
        assert!(matches!(held, Some(498..=500)), "{held:?}");
        assert_eq!(d.carried(), Carried::Undecided);
        // a step candidate: it moves, the filter's position again
        d.push(&cue(false, false, false, false, 0, false));
        assert!(!d.holds());
    }

    #[test]
    fn a_foot_that_stands_is_open_to_a_walk_of_the_steps_until_it_swings() {
        let mut d = MountDecider::new(Mount::Auto, 20, 5.0);
        assert_eq!(d.push(&cue(true, true, false, false, 0, true)), Change::ToFoot);
        // strides: a swing every 0.8 s
        for k in 0..80 {
            d.push(&cue(true, k % 80 == 79, false, false, 0, true));
        }
        let mut stood = None;
        for k in 0..600 {
            if d.push(&cue(true, false, false, true, 0, true)) == Change::Stood {
                stood = Some(k);
            }
        }
        assert!(matches!(stood, Some(498..=500)), "{stood:?}");
        assert_eq!(d.carried(), Carried::Foot);
        assert!(d.open());
        assert!(!d.holds(), "a foot once taken is not held: its filter stands");
        assert_eq!(d.push(&cue(true, true, false, false, 0, true)), Change::ToFoot);
        assert!(!d.open());
        assert_eq!(d.switches(), 1);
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
            assert!(f.ended(), "each rest ends a stance");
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

    /// 100 Hz: `moving_s` of motion (the filter moves by `step`), then
    /// `still_s` of still decisions, every `every`-th sample of them still.
    fn stand_run(
        a: &mut StandAnchor,
        t: &mut f64,
        filter: &mut Vector3<f64>,
        step: Vector3<f64>,
        moving_s: f64,
        still_s: f64,
        every: usize,
    ) {
        let n = (moving_s / 0.01).round() as usize;
        for _ in 0..n {
            *t += 0.01;
            *filter += step / n as f64;
            a.push(&StandInput {
                time_s: *t,
                still: false,
                output: *filter,
                filter: *filter,
                moving: false,
                stepping: false,
                holding: false,
            });
        }
        for k in 0..(still_s / 0.01).round() as usize {
            *t += 0.01;
            let still = k % every == 0;
            a.push(&StandInput {
                time_s: *t,
                still,
                output: *filter,
                filter: *filter,
                moving: false,
                stepping: false,
                holding: false,
            });
        }
    }

    #[test]
    fn a_stop_after_a_step_anchors_even_when_its_still_decisions_flicker() {
        let mut a = StandAnchor::default();
        let (mut t, mut f) = (0.0, Vector3::zeros());
        // a stop of 1.2 s whose decisions come every 0.2 s, after a 0.8 m step
        stand_run(&mut a, &mut t, &mut f, Vector3::new(0.8, 0.0, 0.0), 1.0, 1.2, 20);
        let first = a.anchor();
        assert!((first - Vector3::new(0.8, 0.0, 0.0)).norm() < 1e-9, "{first}");
        assert!(a.stepped_within(t, 5.0));
        assert!(!a.stepped_within(t + 5.0, 5.0));
        assert_eq!(a.still_within(t, 1.0), Some(f));
        // decisions 0.4 s apart are no stop: the next step's stop does not anchor
        stand_run(&mut a, &mut t, &mut f, Vector3::new(0.8, 0.0, 0.0), 1.0, 1.2, 40);
        assert_eq!(a.anchor(), first);
    }

    #[test]
    fn a_trembling_filter_between_its_stops_is_no_step() {
        let mut a = StandAnchor::default();
        let (mut t, mut f) = (0.0, Vector3::zeros());
        for _ in 0..20 {
            stand_run(&mut a, &mut t, &mut f, Vector3::new(0.05, 0.0, 0.0), 0.5, 1.0, 1);
        }
        // 1 m of drift in 20 stops of 5 cm: the anchor stays at the start
        assert_eq!(a.anchor(), Vector3::zeros());
        assert!(!a.stepped_within(t, 5.0));
        // a walk anchors where it is
        a.push(&StandInput {
            time_s: t + 0.01,
            still: false,
            output: f,
            filter: f,
            moving: true,
            stepping: false,
            holding: false,
        });
        assert_eq!(a.anchor(), f);
    }

    #[test]
    fn a_step_moves_the_anchor_with_the_output_while_the_filter_is_aided() {
        let input = |time_s: f64, still: bool, x: f64, stepping: bool| StandInput {
            time_s,
            still,
            output: Vector3::new(x, 0.0, 0.0),
            filter: Vector3::new(x, 0.0, 0.0),
            moving: false,
            stepping,
            holding: false,
        };
        let mut a = StandAnchor::default();
        a.push(&input(0.0, true, 0.0, false));
        // a step candidate 1 s after the last still decision, the output 0.5 m on
        a.push(&input(1.0, false, 0.5, true));
        assert_eq!(a.anchor(), Vector3::new(0.5, 0.0, 0.0));
        // without a candidate the anchor stays
        a.push(&input(1.5, false, 0.9, false));
        assert_eq!(a.anchor(), Vector3::new(0.5, 0.0, 0.0));
        // a candidate 5 s after the last still decision: the unaided filter's
        // drift, not a step
        a.push(&input(5.0, false, 3.0, true));
        assert_eq!(a.anchor(), Vector3::new(0.5, 0.0, 0.0));
    }
}
