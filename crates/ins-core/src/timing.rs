//! Sample time: device counters, nominal periods, gaps and duplicates.
//!
//! The engine integrates with `dt = t[k] − t[k−1]` from the timestamps. A step
//! that is not positive (a duplicated or out-of-order sample) integrates nothing
//! and is counted; a step longer than `gap_periods` nominal periods is a gap:
//! counted, and integrated as a single nominal period so that one lost second
//! of data does not become one second of free fall. The nominal period is
//! learned from the data (a running estimate over the accepted steps).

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
}

/// Turns timestamps into integration steps.
#[derive(Debug, Clone)]
pub struct Timing {
    last_t: Option<f64>,
    nominal_dt: Option<f64>,
    gap_periods: f64,
    stats: TimingStats,
}

impl Timing {
    /// New timing stage; `gap_periods` as in [`crate::config::StrapdownConfig`].
    pub fn new(gap_periods: f64) -> Self {
        Timing { last_t: None, nominal_dt: None, gap_periods, stats: TimingStats::default() }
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

    /// Feed a timestamp; returns the step to integrate and its kind.
    /// Also returns the raw elapsed time (for gap length).
    pub fn step(&mut self, t: f64) -> (f64, StepKind, f64) {
        self.stats.samples += 1;
        let Some(last) = self.last_t else {
            self.last_t = Some(t);
            return (0.0, StepKind::First, 0.0);
        };
        let raw = t - last;
        if raw.is_nan() || raw <= 0.0 || !raw.is_finite() {
            self.stats.duplicates += 1;
            // keep the later of the two times so a reordered sample does not rewind the clock
            return (0.0, StepKind::Duplicate, 0.0);
        }
        self.last_t = Some(t);
        match self.nominal_dt {
            None => {
                self.nominal_dt = Some(raw);
                (raw, StepKind::Normal, raw)
            }
            Some(nom) if raw > self.gap_periods * nom => {
                self.stats.gaps += 1;
                self.stats.longest_gap_s = self.stats.longest_gap_s.max(raw);
                (nom, StepKind::Gap, raw)
            }
            Some(nom) => {
                // slow running mean of accepted steps (time constant ~ 64 samples);
                // a single odd first step is outvoted quickly because a short first
                // step shrinks the estimate and long later ones are not gaps yet
                let w = if self.stats.samples < 64 { 1.0 / self.stats.samples as f64 } else { 1.0 / 64.0 };
                self.nominal_dt = Some(nom + w * (raw - nom));
                (raw, StepKind::Normal, raw)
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
        assert_eq!(t.step(0.0).1, StepKind::First);
        for k in 1..100 {
            let (dt, kind, _) = t.step(f64::from(k) * 0.01);
            assert_eq!(kind, StepKind::Normal);
            assert!((dt - 0.01).abs() < 1e-9);
        }
        assert_eq!(t.step(0.99).1, StepKind::Duplicate);
        let (dt, kind, raw) = t.step(2.0);
        assert_eq!(kind, StepKind::Gap);
        assert!((dt - 0.01).abs() < 1e-6);
        assert!((raw - 1.01).abs() < 1e-9);
        let s = t.stats();
        assert_eq!((s.duplicates, s.gaps), (1, 1));
        assert!((t.rate_hz().unwrap() - 100.0).abs() < 0.1);
    }
}
