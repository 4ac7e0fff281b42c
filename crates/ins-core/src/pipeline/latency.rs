//! A fixed-size latency histogram: no allocation when recording.

/// Sub-buckets per power of two (4 bits of mantissa: ≤ 6.25 % relative error).
const SUB: usize = 16;
/// Powers of two covered: 1 ns … 2⁴⁰ ns (18 min).
const OCTAVES: usize = 40;

/// Log-linear histogram of durations in nanoseconds (HdrHistogram's layout with
/// 4 bits of precision). Recording is one array increment; quantiles are
/// reported as the upper edge of their bucket, so they err high by at most
/// 1/16 of the value.
#[derive(Debug, Clone)]
pub struct LatencyHistogram {
    counts: Box<[u64; SUB * OCTAVES]>,
    n: u64,
    max_ns: u64,
    sum_ns: u128,
}

impl Default for LatencyHistogram {
    fn default() -> Self {
        LatencyHistogram { counts: Box::new([0; SUB * OCTAVES]), n: 0, max_ns: 0, sum_ns: 0 }
    }
}

fn bucket(ns: u64) -> usize {
    if ns < SUB as u64 {
        return ns as usize;
    }
    let octave = 63 - ns.leading_zeros() as usize; // ≥ 4
    let shift = octave - 4;
    let sub = ((ns >> shift) as usize) & (SUB - 1);
    ((octave - 3) * SUB + sub).min(SUB * OCTAVES - 1)
}

/// Upper edge (inclusive) of a bucket, ns.
fn upper_edge(b: usize) -> u64 {
    if b < SUB {
        return b as u64;
    }
    let octave = b / SUB + 3;
    let sub = (b % SUB) as u64;
    let shift = octave - 4;
    ((SUB as u64 + sub + 1) << shift) - 1
}

impl LatencyHistogram {
    /// Record one duration.
    pub fn record(&mut self, ns: u64) {
        self.counts[bucket(ns)] += 1;
        self.n += 1;
        self.max_ns = self.max_ns.max(ns);
        self.sum_ns += u128::from(ns);
    }

    /// Number of recorded values.
    pub fn count(&self) -> u64 {
        self.n
    }

    /// The `q`-quantile (0 ≤ q ≤ 1), ns; 0 when empty. Never above the maximum.
    pub fn quantile_ns(&self, q: f64) -> u64 {
        if self.n == 0 {
            return 0;
        }
        let rank = ((q.clamp(0.0, 1.0) * self.n as f64).ceil() as u64).max(1);
        let mut seen = 0u64;
        for (b, &c) in self.counts.iter().enumerate() {
            seen += c;
            if seen >= rank {
                return upper_edge(b).min(self.max_ns);
            }
        }
        self.max_ns
    }

    /// A summary of the distribution.
    pub fn summary(&self) -> LatencySummary {
        LatencySummary {
            count: self.n,
            median_us: self.quantile_ns(0.5) as f64 / 1e3,
            p99_us: self.quantile_ns(0.99) as f64 / 1e3,
            max_us: self.max_ns as f64 / 1e3,
            mean_us: if self.n > 0 { self.sum_ns as f64 / self.n as f64 / 1e3 } else { 0.0 },
        }
    }
}

/// Quantiles of a latency distribution, microseconds.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LatencySummary {
    /// Values recorded.
    pub count: u64,
    /// Median, µs.
    pub median_us: f64,
    /// 99th percentile, µs.
    pub p99_us: f64,
    /// Maximum, µs (exact).
    pub max_us: f64,
    /// Mean, µs (exact).
    pub mean_us: f64,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn buckets_are_monotonic_and_tight() {
        let mut last = 0;
        for ns in (0..100_000u64).chain([1 << 20, 1 << 30, u64::MAX / 2]) {
            let b = bucket(ns);
            assert!(b >= last, "{ns}");
            last = b;
            let edge = upper_edge(b);
            if b < SUB * OCTAVES - 1 {
                assert!(edge >= ns, "{ns} above its bucket edge {edge}");
                assert!((edge - ns) as f64 <= ns as f64 / 16.0 + 1.0, "{ns}: edge {edge}");
            }
        }
    }

    #[test]
    fn quantiles() {
        let mut h = LatencyHistogram::default();
        assert_eq!(h.quantile_ns(0.5), 0);
        for v in 1..=1000u64 {
            h.record(v * 1000);
        }
        let s = h.summary();
        assert_eq!(s.count, 1000);
        assert!((s.median_us - 500.0).abs() <= 500.0 / 16.0 + 1.0, "{s:?}");
        assert!((s.p99_us - 990.0).abs() <= 990.0 / 16.0 + 1.0, "{s:?}");
        assert_eq!(s.max_us, 1000.0);
        assert!((s.mean_us - 500.5).abs() < 1e-9);
    }
}
