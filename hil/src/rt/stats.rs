//! Latency histograms for the loop (nanoseconds, 3 significant digits,
//! 1 ns – 100 s). Recording never allocates: values beyond the range
//! saturate at the top.

use hdrhistogram::Histogram;
use serde::Serialize;

/// One latency distribution.
pub struct Latency {
    hist: Histogram<u64>,
}

/// Percentiles of a distribution [µs].
#[derive(Clone, Copy, Debug, Default, Serialize, PartialEq)]
pub struct Summary {
    /// Number of samples.
    pub count: u64,
    /// The mean (a rate follows from it, not from the median).
    pub mean_us: f64,
    pub p50_us: f64,
    pub p99_us: f64,
    pub p999_us: f64,
    pub max_us: f64,
}

impl Latency {
    /// An empty histogram covering 1 ns – 100 s.
    pub fn new() -> Latency {
        Latency {
            hist: Histogram::new_with_bounds(1, 100_000_000_000, 3)
                .expect("constant histogram bounds are valid"),
        }
    }

    /// Record one value [ns] (0 counts as 1 ns, above 100 s as 100 s).
    #[inline]
    pub fn record(&mut self, ns: u64) {
        self.hist.saturating_record(ns.max(1));
    }

    /// Add every sample of `other`.
    pub fn merge(&mut self, other: &Latency) {
        let _ = self.hist.add(&other.hist);
    }

    /// Mean, p50, p99, p99.9 and max [µs] (`Display` shows the mean last).
    pub fn summary(&self) -> Summary {
        if self.hist.is_empty() {
            return Summary::default();
        }
        let us = |ns: u64| ns as f64 / 1000.0;
        Summary {
            count: self.hist.len(),
            mean_us: self.hist.mean() / 1000.0,
            p50_us: us(self.hist.value_at_quantile(0.5)),
            p99_us: us(self.hist.value_at_quantile(0.99)),
            p999_us: us(self.hist.value_at_quantile(0.999)),
            max_us: us(self.hist.max()),
        }
    }
}

impl Default for Latency {
    fn default() -> Self {
        Latency::new()
    }
}

impl std::fmt::Display for Summary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "p50 {:9.2} µs  p99 {:9.2} µs  p99.9 {:9.2} µs  max {:10.2} µs  mean {:9.2} µs  (n = {})",
            self.p50_us, self.p99_us, self.p999_us, self.max_us, self.mean_us, self.count
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentiles_of_a_known_distribution() {
        let mut l = Latency::new();
        for ns in 1..=1000u64 {
            l.record(ns * 1000); // 1 µs .. 1000 µs, uniform
        }
        let s = l.summary();
        assert_eq!(s.count, 1000);
        assert!((s.p50_us - 500.0).abs() <= 1.0, "{s:?}");
        assert!((s.mean_us - 500.5).abs() <= 1.0, "{s:?}");
        assert!((s.p99_us - 990.0).abs() <= 1.0, "{s:?}");
        assert!((s.max_us - 1000.0).abs() <= 1.0, "{s:?}");
        l.record(u64::MAX); // saturates instead of failing
        assert!(l.summary().max_us >= 99e6);
    }
}
