//! Small measurement helpers: sequence-gap tracking, latency percentiles, rate-limited logging, real-time
//! scheduling and a probe of how late the machine wakes a real-time thread.

use std::{
    sync::{
        Arc,
        atomic::{AtomicBool, Ordering},
    },
    thread::JoinHandle,
    time::{Duration, Instant},
};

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

/// Puts the calling thread under SCHED_FIFO at `priority` (1-99), or says why not.
///
/// On a loaded machine the normal scheduler may leave a runnable thread waiting for tens of milliseconds (the
/// first bridge's control thread spent 1.6 s of 8 s waiting for a CPU under a load average of 14 on 2 cores); a
/// real-time thread runs as soon as it wakes, unless the kernel or the hypervisor holds the CPU. The kernel's
/// real-time throttling (95 % of each second by default) bounds what it may take.
pub fn set_realtime(priority: u8) -> Result<(), String> {
    use thread_priority::{
        RealtimeThreadSchedulePolicy, ThreadPriority, ThreadPriorityValue, ThreadSchedulePolicy,
        set_thread_priority_and_policy, thread_native_id,
    };
    let value = ThreadPriorityValue::try_from(priority.clamp(1, 99)).map_err(|e| e.to_string())?;
    set_thread_priority_and_policy(
        thread_native_id(),
        ThreadPriority::Crossplatform(value),
        ThreadSchedulePolicy::Realtime(RealtimeThreadSchedulePolicy::Fifo),
    )
    .map_err(|e| format!("{e:?}"))
}

/// How late a periodic real-time thread was woken: what the machine allows any control loop.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct StallSummary {
    /// Periods slept.
    pub wakes: u64,
    /// Whether the probe thread ran under SCHED_FIFO.
    pub realtime: bool,
    /// Wake-ups later than 1 ms, and later than 10 ms.
    pub late_1ms: u64,
    pub late_10ms: u64,
    /// The latest wake-up, ms.
    pub max_late_ms: f64,
}

impl std::fmt::Display for StallSummary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "a 1 kHz {} probe thread woke more than 1 ms late {} times and more than 10 ms late {} times in {} periods (max {:.1} ms)",
            if self.realtime { "real-time" } else { "normal-priority" },
            self.late_1ms,
            self.late_10ms,
            self.wakes,
            self.max_late_ms
        )
    }
}

/// A thread that sleeps to absolute 1 ms deadlines and records how late it wakes (a small `cyclictest`), so that
/// a figure measured on a shared machine comes with what the machine itself allowed.
#[derive(Debug)]
pub struct StallProbe {
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<StallSummary>>,
}

impl StallProbe {
    /// Starts the probe, under SCHED_FIFO at `priority` when given and allowed.
    pub fn start(priority: Option<u8>) -> StallProbe {
        let stop = Arc::new(AtomicBool::new(false));
        let flag = stop.clone();
        let thread = std::thread::Builder::new()
            .name("stall probe".into())
            .spawn(move || {
                let period = Duration::from_millis(1);
                let mut s =
                    StallSummary { realtime: priority.is_some_and(|p| set_realtime(p).is_ok()), ..Default::default() };
                let mut due = Instant::now();
                while !flag.load(Ordering::Relaxed) {
                    due += period;
                    std::thread::sleep(due.saturating_duration_since(Instant::now()));
                    let late = Instant::now().saturating_duration_since(due);
                    s.wakes += 1;
                    s.late_1ms += u64::from(late > period);
                    s.late_10ms += u64::from(late > period * 10);
                    s.max_late_ms = s.max_late_ms.max(late.as_secs_f64() * 1e3);
                    if late > period {
                        // Start again from now rather than counting every period of one stall.
                        due = Instant::now();
                    }
                }
                s
            })
            .ok();
        StallProbe { stop, thread }
    }

    /// Stops the probe and returns what it saw.
    pub fn stop(mut self) -> StallSummary {
        self.stop.store(true, Ordering::Relaxed);
        self.thread.take().and_then(|t| t.join().ok()).unwrap_or_default()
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
