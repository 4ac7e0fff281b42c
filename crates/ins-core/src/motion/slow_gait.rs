//! Stance confirmation in a slow gait (docs/navigation.md, "Very slow gaits").

/// Confirmation of stances in a slow gait (`eskf.slow_gait_speed_mps`,
/// `slow_gait_window_s`, `slow_gait_min_still_s`; docs/navigation.md,
/// "Very slow gaits: confirming a stance").
///
/// An IMU cannot tell a foot at rest from one that glides at constant
/// velocity: in a very slow swing (a step of ~4 s, the foot at 0.1–0.3 m/s)
/// SillyStatus' foot limits are met for a few samples at a time, and each of
/// those zero-velocity updates takes a real velocity away. Such a glide
/// cannot last (a swing accelerates and turns), a stance does. So in a slow
/// gait — the filter's speed has not exceeded `speed_mps` for `window_s`
/// seconds, more than a step of the slowest gait — a run of still decisions
/// counts only once it has lasted `min_still_s`; its first `min_still_s`
/// are treated as motion (the update at the confirmation still removes the
/// velocity error, which does not change during a real stance). In a normal
/// walk or a run every stride's swing passes `speed_mps`, so nothing
/// changes. The test is decided at the start of a still run, for the whole
/// run, and applies to a foot mounting only. O(1) per sample, causal.
///
/// With `sillystatus_only` the window detector's fallback (made for runs,
/// whose stances SillyStatus cannot see) does not count in a slow gait
/// either: a still decision there needs SillyStatus' own. In a very slow
/// swing SillyStatus is silent for longer than `detector.fallback_after_s`,
/// and the adaptive detector, whose bar stands at its walking level, then
/// calls parts of the swing still (turning at 20–50 °/s, the foot at
/// 0.2–0.4 m/s).
#[derive(Debug, Clone)]
pub struct SlowGaitGate {
    speed_mps: f64,
    window_s: f64,
    min_still_s: f64,
    sillystatus_only: bool,
    /// Seconds since the speed last exceeded `speed_mps`.
    since_fast_s: f64,
    /// Length of the current run of still decisions, seconds (0 while moving).
    run_s: f64,
    /// The current still run began in a slow gait and must be confirmed.
    confirm: bool,
}

impl SlowGaitGate {
    /// A gate with the slow-gait speed, its window, the confirmation time
    /// and whether only SillyStatus' stills count in a slow gait;
    /// `speed_mps` 0 = off.
    pub fn new(speed_mps: f64, window_s: f64, min_still_s: f64, sillystatus_only: bool) -> Self {
        SlowGaitGate {
            speed_mps,
            window_s,
            min_still_s,
            sillystatus_only,
            since_fast_s: f64::INFINITY,
            run_s: 0.0,
            confirm: false,
        }
    }

    /// Whether the gate can change a decision at all.
    pub fn enabled(&self) -> bool {
        self.speed_mps > 0.0 && (self.min_still_s > 0.0 || self.sillystatus_only)
    }

    /// Whether the gait is slow now: the speed has stayed at or below
    /// `speed_mps` for `window_s` seconds (from the start, until a first
    /// faster sample).
    pub fn slow(&self) -> bool {
        self.since_fast_s >= self.window_s
    }

    /// One sample `dt` seconds after the previous one: the detector's still
    /// decision, SillyStatus' (both after the look-ahead), whether the
    /// mounting is a foot's, and the filter's speed before this sample's
    /// updates, m/s. Returns the decision to apply.
    #[inline]
    pub fn admit(&mut self, still: bool, silly: bool, foot: bool, speed_mps: f64, dt: f64) -> bool {
        if !self.enabled() {
            return still;
        }
        if speed_mps > self.speed_mps {
            self.since_fast_s = 0.0;
        } else {
            self.since_fast_s += dt;
        }
        let still = still && (silly || !self.sillystatus_only || !(foot && self.slow()));
        if !still {
            self.run_s = 0.0;
            return false;
        }
        if self.run_s == 0.0 {
            self.confirm = foot && self.slow();
        }
        self.run_s += dt;
        // half a sample of slack: time stamps jitter by a few per cent
        !self.confirm || self.run_s + 0.5 * dt >= self.min_still_s
    }

    /// Forget the current still run and the gait (a restarted calibration).
    pub fn reset(&mut self) {
        self.since_fast_s = f64::INFINITY;
        self.run_s = 0.0;
        self.confirm = false;
    }
}
