//! Latency statistics: an hdrhistogram per measured quantity, recorded without allocation in
//! the loop, summarized once at the end.

use hdrhistogram::Histogram;
use serde::{Deserialize, Serialize};

/// Largest recordable value: 10 s in ns (larger values are clamped to it).
const HIGHEST_NS: u64 = 10_000_000_000;

/// The ratio of consecutive bucket bounds of [`LatencySummary::histogram`]: a quarter octave,
/// fine enough for a latency plot (`testbench latency`), 4 buckets per doubling.
const BUCKET_RATIO: f64 = 1.189_207_115_002_721;

/// One quantity's histogram (ns, 3 significant digits).
#[derive(Debug, Clone)]
pub struct LatencyRecorder {
    hist: Histogram<u64>,
}

impl Default for LatencyRecorder {
    fn default() -> Self {
        Self::new()
    }
}

/// A histogram bucket: values in `(previous le_ns, le_ns]`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Bucket {
    /// Upper bound of the bucket, ns.
    pub le_ns: u64,
    /// Values in the bucket.
    pub count: u64,
}

/// Summary of one quantity, ns.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LatencySummary {
    /// Values recorded.
    pub count: u64,
    /// Smallest, ns.
    pub min_ns: u64,
    /// Mean, ns.
    pub mean_ns: f64,
    /// Median, ns.
    pub p50_ns: u64,
    /// 99th percentile, ns.
    pub p99_ns: u64,
    /// 99.9th percentile, ns.
    pub p999_ns: u64,
    /// Largest, ns.
    pub max_ns: u64,
    /// Histogram in buckets of a quarter octave from 1 us (each bound 2^(1/4) = 1.19 times the
    /// one before, hdrhistogram's 3 digits); empty buckets above the largest value are left out.
    pub histogram: Vec<Bucket>,
}

impl LatencySummary {
    /// `min / mean / p50 / p99 / p99.9 / max` in microseconds, one line.
    pub fn line_us(&self) -> String {
        if self.count == 0 {
            return "no values".into();
        }
        format!(
            "min {:.1}  mean {:.1}  p50 {:.1}  p99 {:.1}  p99.9 {:.1}  max {:.1} us  (n = {})",
            self.min_ns as f64 / 1e3,
            self.mean_ns / 1e3,
            self.p50_ns as f64 / 1e3,
            self.p99_ns as f64 / 1e3,
            self.p999_ns as f64 / 1e3,
            self.max_ns as f64 / 1e3,
            self.count
        )
    }
}

impl LatencyRecorder {
    /// An empty recorder for 1 ns .. 10 s.
    pub fn new() -> Self {
        // The bounds are constants that hdrhistogram accepts (low >= 1, high >= 2 low,
        // sigfig <= 5), so this cannot fail.
        let hist = match Histogram::new_with_bounds(1, HIGHEST_NS, 3) {
            Ok(h) => h,
            Err(_) => unreachable!("constant histogram bounds are valid"),
        };
        Self { hist }
    }

    /// Records a value, ns (0 is recorded as 1 ns, values above 10 s as 10 s). No allocation.
    #[inline]
    pub fn record(&mut self, ns: u64) {
        self.hist.saturating_record(ns.clamp(1, HIGHEST_NS));
    }

    /// Records `n` values of `ns` at once (clamped as [`Self::record`]); `n = 0` records
    /// nothing (hdrhistogram would still move its min and max). No allocation.
    #[inline]
    pub fn record_n(&mut self, ns: u64, n: u64) {
        if n > 0 {
            self.hist.saturating_record_n(ns.clamp(1, HIGHEST_NS), n);
        }
    }

    /// Values recorded.
    pub fn count(&self) -> u64 {
        self.hist.len()
    }

    /// The `q` quantile so far (0 if empty), ns.
    pub fn quantile_ns(&self, q: f64) -> u64 {
        if self.hist.is_empty() {
            0
        } else {
            self.hist.value_at_quantile(q)
        }
    }

    /// Forgets every value.
    pub fn reset(&mut self) {
        self.hist.reset();
    }

    /// The summary.
    pub fn summary(&self) -> LatencySummary {
        let h = &self.hist;
        if h.is_empty() {
            return LatencySummary {
                count: 0,
                min_ns: 0,
                mean_ns: 0.0,
                p50_ns: 0,
                p99_ns: 0,
                p999_ns: 0,
                max_ns: 0,
                histogram: Vec::new(),
            };
        }
        let mut histogram = Vec::new();
        for v in h.iter_log(1000, BUCKET_RATIO) {
            histogram.push(Bucket {
                le_ns: v.value_iterated_to(),
                count: v.count_since_last_iteration(),
            });
        }
        LatencySummary {
            count: h.len(),
            min_ns: h.min(),
            mean_ns: h.mean(),
            p50_ns: h.value_at_quantile(0.5),
            p99_ns: h.value_at_quantile(0.99),
            p999_ns: h.value_at_quantile(0.999),
            max_ns: h.max(),
            histogram,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn record_n_is_n_records_and_zero_is_none() {
        let (mut one_by_one, mut at_once) = (LatencyRecorder::new(), LatencyRecorder::new());
        for _ in 0..3 {
            one_by_one.record(40_000);
        }
        at_once.record_n(40_000, 3);
        at_once.record_n(5, 0);
        let (a, b) = (one_by_one.summary(), at_once.summary());
        assert_eq!((b.count, b.min_ns, b.max_ns), (a.count, a.min_ns, a.max_ns));
        assert_eq!(b.count, 3);
    }

    #[test]
    fn percentiles_and_buckets_account_for_every_value() {
        let mut r = LatencyRecorder::new();
        for v in 1..=10_000u64 {
            r.record(v * 1000); // 1 us .. 10 ms
        }
        let s = r.summary();
        assert_eq!(s.count, 10_000);
        assert_eq!(s.min_ns, 1000);
        assert!((s.p50_ns as f64 - 5e6).abs() < 5e6 * 1e-3, "{}", s.p50_ns);
        assert!((s.p99_ns as f64 - 9.9e6).abs() < 9.9e6 * 1e-3, "{}", s.p99_ns);
        assert!((s.mean_ns - 5.0005e6).abs() < 5e6 * 1e-3);
        assert_eq!(s.histogram.iter().map(|b| b.count).sum::<u64>(), 10_000);
        assert!(s.histogram.windows(2).all(|w| w[1].le_ns > w[0].le_ns));
    }
}
