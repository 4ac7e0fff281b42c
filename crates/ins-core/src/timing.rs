//! Sample time: device counters, nominal periods, gaps and duplicates.
//!
//! The engine integrates with `dt = t[k] − t[k−1]` from the timestamps. A step
//! that is not positive (a duplicated or out-of-order sample) integrates nothing
//! and is counted; a step longer than `gap_periods` nominal periods is a gap:
//! counted, and integrated as a single nominal period so that one lost second
//! of data does not become one second of free fall. The nominal period is
//! learned from the data (a running estimate over the accepted steps).
//!
//! A clock that jumps back by more than [`RESTART_BACKWARD_PERIODS`] nominal
//! periods, or forward by more than [`RESTART_FORWARD_S`], is a device
//! restart (the board's `millis()` starts again from zero while the port
//! stays open) or a corrupt timestamp, not a reordered line nor a gap: the
//! clock is re-anchored there, the step is integrated as one nominal period,
//! and it is counted ([`TimingStats::clock_restarts`]). The engine then works
//! on the re-anchored time ([`Timing::step`] returns it), which goes on from
//! the time before the restart, so that outputs keep a monotonic time.
//! Smaller backward steps stay duplicates, longer forward steps below the
//! limit stay gaps (docs/reliability.md, "Input faults").

/// Unwraps the Arduino's 32-bit `millis()` counter (it wraps after 49.7 days)
/// into a monotonic 64-bit count of milliseconds.
#[derive(Debug, Clone, Copy, Default)]
pub struct MillisUnwrap {
    last: Option<u32>,
    high: u64,
}

impl MillisUnwrap {
    /// New unwrapper.
    pub fn new() -> Self {
        Self::default()
    }

    /// Feed one counter value, get the unwrapped milliseconds. A backwards jump
    /// of more than half the counter range is taken as a wrap; a small backwards
    /// step (a reordered or repeated line) is returned as is, for the timing
    /// stage to count.
    pub fn push(&mut self, millis: u32) -> u64 {
        if let Some(last) = self.last {
            if millis < last && last - millis > u32::MAX / 2 {
                self.high += 1u64 << 32;
            } else if millis > last && millis - last > u32::MAX / 2 {
                // a late line from before a wrap we already took
                return (self.high - (1u64 << 32).min(self.high)) + u64::from(millis);
            }
        }
        self.last = Some(millis);
        self.high + u64::from(millis)
    }
}

/// A backward step longer than this many nominal periods is a clock restart
/// rather than a reordered or repeated line (jitter of a few periods).
pub const RESTART_BACKWARD_PERIODS: f64 = 5.0;

/// A forward step longer than this, seconds, is a clock restart (a corrupt
/// timestamp, a counter that jumped) rather than a gap in the data: a gap
/// starts a fresh start-up calibration, a restart keeps integrating. An hour
/// with the port open and no sample is taken as a clock fault.
pub const RESTART_FORWARD_S: f64 = 3600.0;

/// What happened to one time step.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StepKind {
    /// The first sample: nothing to integrate.
    First,
    /// A normal step.
    Normal,
    /// The timestamp did not advance (duplicate or out of order): dt = 0.
    Duplicate,
    /// A gap longer than the configured number of nominal periods.
    Gap,
    /// The clock jumped back (beyond jitter) or far forward: re-anchored,
    /// integrated as one nominal period.
    Restart,
}

/// Counters of the timing stage.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TimingStats {
    /// Samples seen.
    pub samples: u64,
    /// Steps whose timestamp did not advance.
    pub duplicates: u64,
    /// Gaps detected.
    pub gaps: u64,
    /// Longest gap, seconds.
    pub longest_gap_s: f64,
    /// Clock restarts (backward or far-forward jumps), re-anchored.
    pub clock_restarts: u64,
}

/// One timestamp turned into an integration step ([`Timing::step`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Step {
    /// Time to integrate, seconds.
    pub dt: f64,
    /// What happened.
    pub kind: StepKind,
    /// Elapsed time on the input clock (for the gap length), seconds; 0 for
    /// the first sample, a duplicate and a restart.
    pub raw_dt: f64,
    /// The sample's time on the re-anchored clock: the input time until the
    /// first restart, then continued from the time before each restart.
    pub time_s: f64,
}

/// Turns timestamps into integration steps.
#[derive(Debug, Clone)]
pub struct Timing {
    /// Last accepted input time.
    last_t: Option<f64>,
    /// Re-anchored time of the last accepted sample.
    last_time_s: f64,
    /// Re-anchored time minus input time (0 until a restart).
    offset_s: f64,
    nominal_dt: Option<f64>,
    gap_periods: f64,
    stats: TimingStats,
}

impl Timing {
    /// New timing stage; `gap_periods` as in [`crate::config::StrapdownConfig`].
    pub fn new(gap_periods: f64) -> Self {
        Timing {
            last_t: None,
            last_time_s: 0.0,
            offset_s: 0.0,
            nominal_dt: None,
            gap_periods,
            stats: TimingStats::default(),
        }
    }

    /// Current estimate of the sample period, seconds.
    pub fn nominal_dt(&self) -> Option<f64> {
        self.nominal_dt
    }

    /// Estimated sample rate, Hz.
    pub fn rate_hz(&self) -> Option<f64> {
        self.nominal_dt.map(|dt| 1.0 / dt)
    }

    /// Counters so far.
    pub fn stats(&self) -> TimingStats {
        self.stats
    }

    /// Forget the previous timestamp (after a reconnect); keeps the rate estimate.
    pub fn restart(&mut self) {
        self.last_t = None;
    }

    /// Feed a timestamp; returns the step to integrate, its kind, the raw
    /// elapsed time and the re-anchored time.
    pub fn step(&mut self, t: f64) -> Step {
        self.stats.samples += 1;
        let Some(last) = self.last_t else {
            self.last_t = Some(t);
            self.last_time_s = t + self.offset_s;
            return Step { dt: 0.0, kind: StepKind::First, raw_dt: 0.0, time_s: self.last_time_s };
        };
        let raw = t - last;
        let backward = self.nominal_dt.is_some_and(|nom| raw < -RESTART_BACKWARD_PERIODS * nom);
        let forward = raw > RESTART_FORWARD_S;
        if backward || forward {
            // re-anchor: this sample comes one nominal period after the last
            self.stats.clock_restarts += 1;
            let dt = self.nominal_dt.unwrap_or(0.0);
            self.last_t = Some(t);
            self.last_time_s += dt;
            // the next step's `t + offset` continues from here (for an absurd
            // `t` the offset is meaningless, and the next sample restarts again)
            self.offset_s = self.last_time_s - t;
            return Step { dt, kind: StepKind::Restart, raw_dt: 0.0, time_s: self.last_time_s };
        }
        if raw.is_nan() || raw <= 0.0 || !raw.is_finite() {
            self.stats.duplicates += 1;
            // keep the later of the two times so a reordered sample does not rewind the clock
            return Step { dt: 0.0, kind: StepKind::Duplicate, raw_dt: 0.0, time_s: t + self.offset_s };
        }
        self.last_t = Some(t);
        self.last_time_s = t + self.offset_s;
        let time_s = self.last_time_s;
        match self.nominal_dt {
            None => {
                self.nominal_dt = Some(raw);
                Step { dt: raw, kind: StepKind::Normal, raw_dt: raw, time_s }
            }
            Some(nom) if raw > self.gap_periods * nom => {
                self.stats.gaps += 1;
                self.stats.longest_gap_s = self.stats.longest_gap_s.max(raw);
                Step { dt: nom, kind: StepKind::Gap, raw_dt: raw, time_s }
            }
            Some(nom) => {
                // slow running mean of accepted steps (time constant ~ 64 samples);
                // a single odd first step is outvoted quickly because a short first
                // step shrinks the estimate and long later ones are not gaps yet
                let w = if self.stats.samples < 64 { 1.0 / self.stats.samples as f64 } else { 1.0 / 64.0 };
                self.nominal_dt = Some(nom + w * (raw - nom));
                Step { dt: raw, kind: StepKind::Normal, raw_dt: raw, time_s }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn millis_wraps() {
        let mut u = MillisUnwrap::new();
        assert_eq!(u.push(u32::MAX - 5), u64::from(u32::MAX - 5));
        assert_eq!(u.push(4), (1u64 << 32) + 4);
        assert_eq!(u.push(20), (1u64 << 32) + 20);
        // a small backwards step stays backwards (counted as duplicate later)
        assert_eq!(u.push(10), (1u64 << 32) + 10);
    }

    #[test]
    fn duplicates_and_gaps_are_counted() {
        let mut t = Timing::new(5.0);
        assert_eq!(t.step(0.0).kind, StepKind::First);
        for k in 1..100 {
            let Step { dt, kind, .. } = t.step(f64::from(k) * 0.01);
            assert_eq!(kind, StepKind::Normal);
            assert!((dt - 0.01).abs() < 1e-9);
        }
        assert_eq!(t.step(0.99).kind, StepKind::Duplicate);
        let Step { dt, kind, raw_dt: raw, .. } = t.step(2.0);
        assert_eq!(kind, StepKind::Gap);
        assert!((dt - 0.01).abs() < 1e-6);
        assert!((raw - 1.01).abs() < 1e-9);
        let s = t.stats();
        assert_eq!((s.duplicates, s.gaps), (1, 1));
        assert!((t.rate_hz().unwrap() - 100.0).abs() < 0.1);
    }

    #[test]
    fn clock_restarts_are_re_anchored() {
        let mut t = Timing::new(5.0);
        for k in 0..100 {
            t.step(10.0 + f64::from(k) * 0.01);
        }
        // small backward steps (jitter, a reordered line) stay duplicates
        assert_eq!(t.step(10.97).kind, StepKind::Duplicate);
        // the device restarts: millis from zero again
        let s = t.step(0.0);
        assert_eq!(s.kind, StepKind::Restart);
        assert!((s.dt - 0.01).abs() < 1e-6, "integrated as one nominal period: {s:?}");
        assert!((s.time_s - 11.0).abs() < 1e-6, "re-anchored after the last time: {s:?}");
        let s = t.step(0.01);
        assert_eq!(s.kind, StepKind::Normal);
        assert!((s.dt - 0.01).abs() < 1e-9);
        assert!((s.time_s - 11.01).abs() < 1e-6);
        // one absurd time: far forward, then back
        let s = t.step(1e308);
        assert_eq!(s.kind, StepKind::Restart);
        assert!((s.time_s - 11.02).abs() < 1e-6, "{s:?}");
        let s = t.step(0.02);
        assert_eq!(s.kind, StepKind::Restart);
        assert!((s.time_s - 11.03).abs() < 1e-6, "{s:?}");
        let s = t.step(0.03);
        assert_eq!(s.kind, StepKind::Normal);
        assert!((s.time_s - 11.04).abs() < 1e-6, "{s:?}");
        let st = t.stats();
        assert_eq!((st.clock_restarts, st.duplicates, st.gaps), (3, 1, 0));
        // a gap (forward, below the restart limit) is still a gap
        assert_eq!(t.step(5.0).kind, StepKind::Gap);
        // without a restart the time is the input's exactly
        let mut u = Timing::new(5.0);
        for k in 0..10 {
            let x = 0.1 + f64::from(k) * 0.0025;
            assert_eq!(u.step(x).time_s, x);
        }
    }
}
