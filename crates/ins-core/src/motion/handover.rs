//! The hand-over between SillyStatus and a window detector, with the run
//! latch (docs/navigation.md, "Fallback for runs", "A run recogniser").

use crate::config::{DetectorConfig, SillyThresholds};

/// What [`Handover`] reads of one sample besides the two decisions.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HandoverCues {
    /// The window detector's statistic, in its units (NaN without one).
    pub statistic: f64,
    /// The mounting is a foot's (SillyStatus' `foot` profile, or `auto`
    /// after foot dynamics).
    pub foot: bool,
    /// Magnitude of the sample's specific force, g.
    pub acc_norm_g: f64,
    /// Magnitude of its angular rate, deg/s.
    pub gyr_norm_dps: f64,
    /// Seconds since the previous sample.
    pub dt: f64,
}

/// The hand-over between SillyStatus and a window detector
/// (`detector.fallback_after_s`, docs/navigation.md "Fallback for runs"):
/// SillyStatus decides; the window detector's "still" counts once SillyStatus
/// has found no still for `after_s` (a run), until SillyStatus' next still
/// hands back; only a SillyStatus still that has lasted `min_still_s`
/// restarts the clock (a few samples within its limits at a run stance's
/// quietest instant do not hand back).
///
/// And a gait recogniser, the run latch (off unless configured; the
/// engine's defaults turn it on): a heel strike of at least `impact_g` of
/// specific force, which walking does not reach
/// ([`Handover::with_run_latch`]), or a stance that SillyStatus did not see
/// ([`Handover::with_missed_stance`]), hands over at once and keeps the
/// window detector in charge for `hold_s`, whatever SillyStatus finds
/// meanwhile (docs/navigation.md, "A run recogniser"); an impact counts only
/// shortly after a swing's rate ([`Handover::with_impact_swing`]). While the
/// latch holds, the engine also counts the running stance
/// ([`Handover::run_stance`]).
///
/// A pure state machine, O(1) per sample.
#[derive(Debug, Clone)]
pub struct Handover {
    after_s: f64,
    min_still_s: f64,
    /// Seconds since the last SillyStatus still that counted.
    quiet_s: f64,
    /// Length of SillyStatus' current still, seconds (0 while moving).
    silly_run_s: f64,
    /// Run latch: the impact that recognises a run, g (0 = off).
    run_impact_g: f64,
    /// Run latch: how long it holds after the last such impact, seconds.
    run_hold_s: f64,
    /// Seconds since the last impact of at least `run_impact_g`.
    since_impact_s: f64,
    /// Missed-stance trigger: the window statistic above this is a swing.
    miss_swing: f64,
    /// Missed-stance trigger: below this, after a swing, a stance candidate (0 = off).
    miss_stance: f64,
    /// A swing has been seen since the foot profile (the trigger is armed).
    armed: bool,
    /// Inside a stance candidate.
    in_stance: bool,
    /// SillyStatus has found a still of `min_still_s` inside the candidate.
    stance_found: bool,
    /// Running stance limits (`detector.run_still_gyro_dps`, 0 = off, and the
    /// foot's `acc_limit_g`) and the consecutive samples they need.
    run_still: SillyThresholds,
    /// Consecutive samples within the running stance limits.
    run_still_count: u32,
    /// Seconds since the last impact during which the foot is taken to be in
    /// contact (`detector.run_contact_s`; the specific-force limit is waived).
    contact_left_s: f64,
    run_contact_s: f64,
    /// An impact counts only within `impact_swing_s` after a rate of at
    /// least `impact_swing_dps` (0 = any impact): a heel strike ends a swing.
    impact_swing_dps: f64,
    impact_swing_s: f64,
    /// Seconds since the last rate of `impact_swing_dps` or more.
    since_swing_s: f64,
    /// The last sample was an impact that counted.
    impact_now: bool,
}

impl Handover {
    /// The hand-over of a detector configuration: `fallback_after_s`,
    /// `fallback_min_still_s`, the run latch (`run_impact_g`, `run_hold_s`)
    /// and its missed-stance trigger (`run_swing_statistic`,
    /// `run_stance_statistic`).
    pub fn from_config(d: &DetectorConfig) -> Self {
        let mut h = Handover::new(d.fallback_after_s, d.fallback_min_still_s)
            .with_run_latch(d.run_impact_g, d.run_hold_s)
            .with_missed_stance(d.run_swing_statistic, d.run_stance_statistic);
        h.run_still = SillyThresholds {
            acc_limit_g: d.foot.acc_limit_g,
            gyro_limit_dps: d.run_still_gyro_dps,
            still_limit: d.foot.still_limit,
        };
        h.run_contact_s = d.run_contact_s;
        h.with_impact_swing(d.run_impact_swing_dps, d.run_impact_swing_s)
    }

    /// The same where an impact counts only within `swing_s` after an
    /// angular rate (magnitude) of at least `swing_dps`: a heel strike ends a
    /// swing, a knock of a slowly moving foot does not. `swing_dps` 0 = off.
    pub fn with_impact_swing(mut self, swing_dps: f64, swing_s: f64) -> Self {
        self.impact_swing_dps = swing_dps;
        self.impact_swing_s = swing_s;
        self
    }

    /// Hand over after `after_s` seconds without a SillyStatus still of at
    /// least `min_still_s`.
    pub fn new(after_s: f64, min_still_s: f64) -> Self {
        Handover {
            after_s,
            min_still_s,
            quiet_s: 0.0,
            silly_run_s: 0.0,
            run_impact_g: 0.0,
            run_hold_s: 0.0,
            since_impact_s: f64::INFINITY,
            miss_swing: f64::INFINITY,
            miss_stance: 0.0,
            armed: false,
            in_stance: false,
            stance_found: false,
            run_still: SillyThresholds { acc_limit_g: 0.0, gyro_limit_dps: 0.0, still_limit: 1 },
            run_still_count: 0,
            contact_left_s: 0.0,
            run_contact_s: 0.0,
            impact_swing_dps: 0.0,
            impact_swing_s: 0.0,
            since_swing_s: f64::INFINITY,
            impact_now: false,
        }
    }

    /// The same with the run latch: a sample whose specific force reaches
    /// `impact_g` (a running heel strike; a foot mounting only) hands over at
    /// once, and the window detector stays in charge until `hold_s` after the
    /// last such sample; SillyStatus' stills meanwhile neither hand back nor
    /// restart the clock (in a run they are blips at a stance's quietest
    /// instant). `impact_g` 0 = off.
    pub fn with_run_latch(mut self, impact_g: f64, hold_s: f64) -> Self {
        self.run_impact_g = impact_g;
        self.run_hold_s = hold_s;
        self
    }

    /// The same with the missed-stance trigger of the run latch: once the
    /// window statistic has passed `swing` (a swing), a dip below `stance`
    /// is a stance candidate; when the statistic passes `swing` again (the
    /// next swing) and SillyStatus found no still of `min_still_s` inside
    /// the candidate, the stance was one SillyStatus cannot see (a run's) and
    /// the run latch is set as by an impact. A foot mounting only; `stance`
    /// 0 = off.
    pub fn with_missed_stance(mut self, swing: f64, stance: f64) -> Self {
        self.miss_swing = swing;
        self.miss_stance = stance;
        self
    }

    /// Whether the run latch holds now (a running heel strike less than
    /// `hold_s` ago).
    pub fn running(&self) -> bool {
        self.since_impact_s < self.run_hold_s
    }

    /// Start the clock again (the `auto` profile switched to the foot limits:
    /// motion before the first step does not count).
    pub fn restart_clock(&mut self) {
        self.quiet_s = 0.0;
    }

    /// Seconds since the last SillyStatus still that counted.
    pub fn quiet_s(&self) -> f64 {
        self.quiet_s
    }

    /// Whether the window detector's "still" counts now (the clock has run out).
    pub fn handed_over(&self) -> bool {
        self.quiet_s >= self.after_s
    }

    /// One sample: SillyStatus' and the window detector's decisions and the
    /// sample's cues (the window detector's "still" counts only for a foot:
    /// in a hand SHOE calls fluent motion still; the statistic, the force and
    /// the rate serve the run latch). Returns the combined decision.
    #[inline]
    pub fn push(&mut self, silly: bool, window: bool, cues: &HandoverCues) -> bool {
        let HandoverCues { statistic, foot, acc_norm_g, gyr_norm_dps, dt } = *cues;
        self.since_swing_s =
            if gyr_norm_dps >= self.impact_swing_dps { 0.0 } else { self.since_swing_s + dt };
        let after_swing = self.impact_swing_dps <= 0.0 || self.since_swing_s <= self.impact_swing_s;
        self.impact_now = self.run_impact_g > 0.0 && foot && acc_norm_g >= self.run_impact_g && after_swing;
        self.since_impact_s = if self.impact_now { 0.0 } else { self.since_impact_s + dt };
        self.silly_run_s = if silly { self.silly_run_s + dt } else { 0.0 };
        let long_still = silly && self.silly_run_s >= self.min_still_s;
        if self.miss_stance > 0.0 && foot {
            if statistic > self.miss_swing {
                if self.in_stance && !self.stance_found {
                    // the swing after a stance SillyStatus did not see
                    self.since_impact_s = 0.0;
                }
                self.armed = true;
                self.in_stance = false;
                self.stance_found = false;
            } else if self.armed && statistic < self.miss_stance {
                self.in_stance = true;
            }
            self.stance_found |= self.in_stance && long_still;
        }
        let running = self.running();
        let counts = long_still && !running;
        self.quiet_s = if counts { 0.0 } else { self.quiet_s + dt };
        silly || (window && foot && (self.handed_over() || running))
    }

    /// The decision of SillyStatus (`silly`) with its fallback (`fallback`:
    /// the window detector's or the network's decision, `None` without one):
    /// with a hand-over time ([`Handover::push`], which the `cues` serve),
    /// else the fallback's alone;
    /// SillyStatus alone without a fallback.
    #[inline]
    pub fn decide(&mut self, silly: bool, fallback: Option<bool>, cues: &HandoverCues) -> bool {
        match fallback {
            Some(still) if self.after_s > 0.0 => self.push(silly, still, cues),
            Some(still) => still,
            None => silly,
        }
    }

    /// The running stance (`detector.run_still_gyro_dps`, `run_contact_s`;
    /// docs/navigation.md "The running stance"): whether the sample (largest
    /// absolute rate `gyr_amax_dps`; its specific force and time step from
    /// the `cues` given to [`Handover::push`]) completes
    /// `still_limit` consecutive samples within SillyStatus' foot limits
    /// with the rate limit widened to `run_still_gyro_dps` (a running foot
    /// rolls through its short stance faster than a walking one). For
    /// `run_contact_s` after an impact that counted (a heel strike: the foot
    /// is on the floor) the specific-force limit is waived until the first
    /// such run of samples ends: the loaded sole shakes the unit by 0.1 g
    /// and more while the foot stays in place. Call once per sample, after
    /// [`Handover::push`] (whose impact it uses); the caller counts it only
    /// while [`Handover::running`]. False when off.
    #[inline]
    pub fn run_stance(&mut self, gyr_amax_dps: f64, cues: &HandoverCues) -> bool {
        let HandoverCues { acc_norm_g, dt, .. } = *cues;
        let l = self.run_still;
        if l.gyro_limit_dps <= 0.0 {
            return false;
        }
        if self.impact_now {
            self.contact_left_s = self.run_contact_s;
        } else {
            self.contact_left_s -= dt;
        }
        let contact = self.contact_left_s > 0.0;
        let within =
            gyr_amax_dps <= l.gyro_limit_dps && (contact || (acc_norm_g - 1.0).abs() <= l.acc_limit_g);
        if !within && self.run_still_count >= l.still_limit {
            // the stance after the impact ended
            self.contact_left_s = 0.0;
        }
        self.run_still_count = if within { self.run_still_count.saturating_add(1) } else { 0 };
        self.run_still_count >= l.still_limit
    }

    /// Forget the current stance (after a recalibration); the clock keeps running.
    pub fn reset(&mut self) {
        self.silly_run_s = 0.0;
    }
}
