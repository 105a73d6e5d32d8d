//! Small measurement helpers: sequence-gap tracking, latency percentiles and rate-limited logging.

use std::time::{Duration, Instant};

/// Counts missing sequence numbers on one stream.
#[derive(Debug, Clone, Default)]
pub struct SeqTracker {
    last: Option<u64>,
    /// The first sequence number seen.
    pub first: Option<u64>,
    /// Messages seen.
    pub received: u64,
    /// Sequence numbers skipped (sum of the gap sizes).
    pub missing: u64,
    /// Messages whose sequence number was not above the previous one (duplicates, reordering, a restarted sender).
    pub out_of_order: u64,
}

impl SeqTracker {
    /// Records `seq`; returns the size of the gap before it (0 when none).
    pub fn observe(&mut self, seq: u64) -> u64 {
        self.received += 1;
        self.first.get_or_insert(seq);
        let gap = match self.last {
            Some(last) if seq > last => seq - last - 1,
            Some(_) => {
                self.out_of_order += 1;
                0
            }
            None => 0,
        };
        self.missing += gap;
        if self.last.is_none_or(|last| seq > last) {
            self.last = Some(seq);
        }
        gap
    }
    /// The newest sequence number seen.
    pub fn last(&self) -> Option<u64> {
        self.last
    }
}

/// Latency samples, ns.
#[derive(Debug, Clone, Default)]
pub struct Latencies {
    samples: Vec<u64>,
}

/// Percentiles of a set of samples, µs.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct Percentiles {
    pub n: usize,
    pub p50_us: f64,
    pub p90_us: f64,
    pub p99_us: f64,
    pub max_us: f64,
}

impl std::fmt::Display for Percentiles {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "p50 {:.0} µs, p90 {:.0} µs, p99 {:.0} µs, max {:.0} µs (n = {})",
            self.p50_us, self.p90_us, self.p99_us, self.max_us, self.n
        )
    }
}

impl Latencies {
    /// Adds one sample, ns.
    pub fn push(&mut self, ns: u64) {
        self.samples.push(ns);
    }
    /// Number of samples.
    pub fn len(&self) -> usize {
        self.samples.len()
    }
    /// Whether there is no sample.
    pub fn is_empty(&self) -> bool {
        self.samples.is_empty()
    }
    /// Adds every sample of `other`.
    pub fn extend(&mut self, other: &Latencies) {
        self.samples.extend_from_slice(&other.samples);
    }
    /// p50, p90, p99 and max (nearest rank).
    pub fn percentiles(&self) -> Percentiles {
        if self.samples.is_empty() {
            return Percentiles::default();
        }
        let mut s = self.samples.clone();
        s.sort_unstable();
        let at = |q: f64| {
            let idx = ((q * s.len() as f64).ceil() as usize).clamp(1, s.len()) - 1;
            s[idx] as f64 / 1e3
        };
        Percentiles { n: s.len(), p50_us: at(0.5), p90_us: at(0.9), p99_us: at(0.99), max_us: at(1.0) }
    }
}

/// Logs at most once per interval; counts what it held back and reports it with the next line.
#[derive(Debug)]
pub struct RateLimited {
    interval: Duration,
    last: Option<Instant>,
    suppressed: u64,
}

impl RateLimited {
    /// A limiter letting one line through per `interval`.
    pub fn new(interval: Duration) -> RateLimited {
        RateLimited { interval, last: None, suppressed: 0 }
    }
    /// Calls `log(suppressed_since_last_line)` when a line is due.
    pub fn log(&mut self, log: impl FnOnce(u64)) {
        let now = Instant::now();
        if self.last.is_none_or(|last| now.duration_since(last) >= self.interval) {
            log(self.suppressed);
            self.suppressed = 0;
            self.last = Some(now);
        } else {
            self.suppressed += 1;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seq_tracker_counts_gaps_and_reordering() {
        let mut t = SeqTracker::default();
        for (seq, gap) in [(0, 0), (1, 0), (4, 2), (3, 0), (5, 0), (9, 3)] {
            assert_eq!(t.observe(seq), gap, "seq {seq}");
        }
        assert_eq!((t.received, t.missing, t.out_of_order, t.last()), (6, 5, 1, Some(9)));
    }

    #[test]
    fn percentiles_use_nearest_rank() {
        let mut l = Latencies::default();
        for us in 1..=100 {
            l.push(us * 1000);
        }
        let p = l.percentiles();
        assert_eq!((p.n, p.p50_us, p.p90_us, p.p99_us, p.max_us), (100, 50.0, 90.0, 99.0, 100.0));
    }

    #[test]
    fn rate_limited_holds_back_and_reports() {
        let mut r = RateLimited::new(Duration::from_secs(3600));
        let mut lines = Vec::new();
        for _ in 0..5 {
            r.log(|n| lines.push(n));
        }
        assert_eq!(lines, vec![0]);
        assert_eq!(r.suppressed, 4);
    }
}
