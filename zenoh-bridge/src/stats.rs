//! Small measurement helpers of the nodes: sequence-gap tracking, latency percentiles, per-stage timers,
//! rate-limited logging and real-time scheduling. The benchmark's instruments (stall probes, frame fates) live in
//! `teleglove-demo`.

use std::time::{Duration, Instant};

/// Sequence numbers further ahead of the newest than this are out of range, not a gap: 100 s of a 1 kHz stream.
pub const MAX_SEQ_GAP: u64 = 100_000;
/// Consecutive sequence numbers on a new base, out of range of the old one, that make the tracker follow them
/// (a sender restarted, or came back after a long silence).
pub const SEQ_RESYNC_AFTER: u64 = 8;

/// What one sequence number was, against the stream so far.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SeqFate {
    /// The next one, or one after a gap of `gap` missing numbers (at most [`MAX_SEQ_GAP`]).
    InOrder { gap: u64 },
    /// The newest number again.
    Duplicate,
    /// Older than the newest but within [`MAX_SEQ_GAP`] of it: late, or reordered.
    Reordered,
    /// Further than [`MAX_SEQ_GAP`] from the newest, either way: a forged or corrupted number, or a restarted
    /// sender. It does not move the stream; [`SEQ_RESYNC_AFTER`] consecutive ones on a new base do.
    OutOfRange,
    /// The last of [`SEQ_RESYNC_AFTER`] consecutive out-of-range numbers: the stream follows the new base.
    Resynchronised,
}

/// Counts one stream's sequence numbers as what they are. Sequence numbers are untrusted input: a repeat, a
/// jump backwards or a jump far ahead is counted as such and never as a gap, and cannot shift how the real
/// stream that follows is counted.
#[derive(Debug, Clone, Default)]
pub struct SeqTracker {
    last: Option<u64>,
    /// A run of consecutive out-of-range numbers: its newest number and its length.
    candidate: Option<(u64, u64)>,
    /// The first sequence number seen.
    pub first: Option<u64>,
    /// Messages seen.
    pub received: u64,
    /// Sequence numbers skipped (sum of the in-range gap sizes).
    pub missing: u64,
    /// Repeats of the newest number.
    pub duplicates: u64,
    /// Numbers older than the newest, within range.
    pub reordered: u64,
    /// Numbers out of range of the stream.
    pub out_of_range: u64,
    /// Times the stream followed a new base.
    pub resyncs: u64,
}

impl SeqTracker {
    /// Records `seq` and says what it was.
    pub fn classify(&mut self, seq: u64) -> SeqFate {
        self.received += 1;
        self.first.get_or_insert(seq);
        let Some(last) = self.last else {
            self.last = Some(seq);
            return SeqFate::InOrder { gap: 0 };
        };
        let fate = if seq > last && seq - last - 1 <= MAX_SEQ_GAP {
            SeqFate::InOrder { gap: seq - last - 1 }
        } else if seq == last {
            SeqFate::Duplicate
        } else if seq < last && last - seq <= MAX_SEQ_GAP {
            SeqFate::Reordered
        } else {
            let run = match self.candidate {
                Some((c, n)) if seq == c.wrapping_add(1) => n + 1,
                _ => 1,
            };
            if run >= SEQ_RESYNC_AFTER {
                SeqFate::Resynchronised
            } else {
                self.candidate = Some((seq, run));
                SeqFate::OutOfRange
            }
        };
        match fate {
            SeqFate::InOrder { gap } => {
                self.missing += gap;
                self.last = Some(seq);
                self.candidate = None;
            }
            SeqFate::Duplicate => {
                self.duplicates += 1;
            }
            SeqFate::Reordered => {
                self.reordered += 1;
            }
            SeqFate::OutOfRange => self.out_of_range += 1,
            SeqFate::Resynchronised => {
                self.resyncs += 1;
                self.last = Some(seq);
                self.candidate = None;
            }
        }
        fate
    }

    /// Records `seq`; returns the size of the gap before it (0 when none, and for anything not in order).
    pub fn observe(&mut self, seq: u64) -> u64 {
        match self.classify(seq) {
            SeqFate::InOrder { gap } => gap,
            _ => 0,
        }
    }

    /// Duplicates and reordered numbers together (not above the previous one).
    pub fn out_of_order(&self) -> u64 {
        self.duplicates + self.reordered
    }

    /// The newest sequence number of the stream.
    pub fn last(&self) -> Option<u64> {
        self.last
    }
}

/// A [`SeqTracker`]'s counts of what was not in order.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
pub struct SeqCounts {
    pub duplicates: u64,
    pub reordered: u64,
    pub out_of_range: u64,
    pub resyncs: u64,
}

impl SeqCounts {
    pub fn of(t: &SeqTracker) -> SeqCounts {
        SeqCounts { duplicates: t.duplicates, reordered: t.reordered, out_of_range: t.out_of_range, resyncs: t.resyncs }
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

/// Durations of one stage of work, in 1 µs bins up to 1 ms (and one bin above): count, mean, p50 and p99 to the
/// microsecond, at the cost of one array increment per sample.
#[derive(Debug, Clone)]
pub struct StageTimer {
    n: u64,
    sum_ns: u64,
    bins: Box<[u32; STAGE_BINS + 1]>,
}

const STAGE_BINS: usize = 1000;

impl Default for StageTimer {
    fn default() -> StageTimer {
        StageTimer { n: 0, sum_ns: 0, bins: Box::new([0; STAGE_BINS + 1]) }
    }
}

/// A stage's summary, µs (a percentile in the overflow bin reads 1000).
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct StageSummary {
    pub n: u64,
    pub mean_us: f64,
    pub p50_us: f64,
    pub p99_us: f64,
}

impl StageTimer {
    /// Adds one duration.
    pub fn add(&mut self, d: Duration) {
        let ns = d.as_nanos().min(u128::from(u64::MAX)) as u64;
        self.n += 1;
        self.sum_ns = self.sum_ns.saturating_add(ns);
        let bin = ((ns / 1000) as usize).min(STAGE_BINS);
        self.bins[bin] = self.bins[bin].saturating_add(1);
    }

    /// Count, mean and the p50 and p99 bins (their upper edges).
    pub fn summary(&self) -> StageSummary {
        if self.n == 0 {
            return StageSummary::default();
        }
        let at = |q: f64| {
            let rank = ((q * self.n as f64).ceil() as u64).max(1);
            let mut seen = 0u64;
            for (i, c) in self.bins.iter().enumerate() {
                seen += u64::from(*c);
                if seen >= rank {
                    return (i + 1).min(STAGE_BINS) as f64;
                }
            }
            STAGE_BINS as f64
        };
        StageSummary { n: self.n, mean_us: self.sum_ns as f64 / self.n as f64 / 1e3, p50_us: at(0.5), p99_us: at(0.99) }
    }
}

/// A `sent_ns` more than this before the frame's arrival is no plausible latency on one clock, ns: a replayed
/// recording's original publication time, or a clock that is not the bridge's. (The watchdog gives up on a glove
/// after 250 ms; a frame 1 s late is not a latency worth a percentile.)
pub const MAX_PLAUSIBLE_LATENCY_NS: u64 = 1_000_000_000;

/// When one glove frame reached each stage on its way through a bridge pair.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct FrameStages {
    /// The frame's sequence number (what the commands' `glove_seq` and the robot's report carry).
    pub seq: u64,
    /// The glove message's `sent_ns` (the glove's wall clock, ns since the Unix epoch).
    pub sent_ns: u64,
    /// The bridge's wall clock when the frame arrived, ns since the Unix epoch.
    pub received_ns: u64,
    /// From the arrival until the frame was pushed into the pipeline, until the step that first reflects it ran,
    /// and until that step's command was handed to zenoh, ns (monotonic clock, so in this order).
    pub fused_after_ns: u64,
    pub planned_after_ns: u64,
    pub put_after_ns: u64,
    /// The robot's wall clock when the first command reflecting the frame arrived, ns since the Unix epoch.
    pub robot_received_ns: Option<u64>,
}

impl FrameStages {
    /// Whether `sent_ns` is a plausible time on the bridge's clock: not after the arrival, and less than
    /// [`MAX_PLAUSIBLE_LATENCY_NS`] before it.
    pub fn trusted(&self) -> bool {
        self.sent_ns > 0
            && self.sent_ns <= self.received_ns
            && self.received_ns - self.sent_ns <= MAX_PLAUSIBLE_LATENCY_NS
    }

    /// The cumulative stages from `sent_ns`, ns: received, fused, planned, command put, robot received (`None`
    /// when the robot did not report the frame, or reported a time before the bridge's put). Only meaningful for
    /// a [`trusted`](FrameStages::trusted) frame.
    fn cumulative(&self) -> [Option<u64>; 5] {
        let network = self.received_ns - self.sent_ns;
        let put = network + self.put_after_ns;
        [
            Some(network),
            Some(network + self.fused_after_ns),
            Some(network + self.planned_after_ns),
            Some(put),
            self.robot_received_ns.and_then(|r| r.checked_sub(self.sent_ns)).filter(|r| *r >= put),
        ]
    }
}

/// The latency per stage of a bridge pair's last frames: a ring of [`FrameStages`], joined with the robot's
/// reports, summarised as p50 and p99 per stage.
#[derive(Debug, Clone)]
pub struct LatencyWindow {
    frames: std::collections::VecDeque<FrameStages>,
    capacity: usize,
    untrusted: u64,
}

/// Frames a [`LatencyWindow`] keeps by default: 10 s of a 100 Hz glove, 1 s at 1 kHz.
pub const LATENCY_WINDOW: usize = 1000;

impl Default for LatencyWindow {
    fn default() -> LatencyWindow {
        LatencyWindow::new(LATENCY_WINDOW)
    }
}

impl LatencyWindow {
    /// A window of the last `capacity` frames.
    pub fn new(capacity: usize) -> LatencyWindow {
        LatencyWindow {
            frames: std::collections::VecDeque::with_capacity(capacity),
            capacity: capacity.max(1),
            untrusted: 0,
        }
    }

    /// Adds a frame that reached its command.
    pub fn frame(&mut self, f: FrameStages) {
        if !f.trusted() {
            self.untrusted += 1;
        }
        if self.frames.len() == self.capacity {
            self.frames.pop_front();
        }
        self.frames.push_back(f);
    }

    /// The robot received the first command reflecting glove frame `seq` at `received_ns` (its wall clock).
    /// Frames no longer in the window, or never in it, are ignored; a frame keeps its first report.
    pub fn robot_received(&mut self, seq: u64, received_ns: u64) {
        if let Some(f) = self.frames.iter_mut().rev().find(|f| f.seq == seq)
            && f.robot_received_ns.is_none()
        {
            f.robot_received_ns = Some(received_ns);
        }
    }

    /// p50 and p99 of every stage. The cumulative stages are taken over the same frames, so each percentile is at
    /// least the previous stage's: the trusted frames the robot reported when it reported any, else every
    /// trusted frame.
    pub fn summary(&self) -> crate::wire::LatencyReport {
        let trusted: Vec<[Option<u64>; 5]> =
            self.frames.iter().filter(|f| f.trusted()).map(FrameStages::cumulative).collect();
        let reported: Vec<&[Option<u64>; 5]> = trusted.iter().filter(|c| c[4].is_some()).collect();
        let set: Vec<&[Option<u64>; 5]> = if reported.is_empty() { trusted.iter().collect() } else { reported };
        let stage = |i: usize| stage_latency(set.iter().filter_map(|c| c[i]).collect());
        crate::wire::LatencyReport {
            window: self.frames.len() as u32,
            received: stage(0),
            fused: stage(1),
            planned: stage(2),
            command_put: stage(3),
            robot_received: stage(4),
            in_bridge: stage_latency(self.frames.iter().map(|f| f.put_after_ns).collect()),
            untrusted_sent: self.untrusted,
        }
    }
}

/// Nearest-rank p50 and p99 of `samples` (ns), µs.
fn stage_latency(mut samples: Vec<u64>) -> crate::wire::StageLatency {
    if samples.is_empty() {
        return crate::wire::StageLatency::default();
    }
    let n = samples.len();
    let mut at = |q: f64| {
        let idx = ((q * n as f64).ceil() as usize).clamp(1, n) - 1;
        *samples.select_nth_unstable(idx).1 as f64 / 1e3
    };
    let p99_us = at(0.99);
    let p50_us = at(0.5);
    crate::wire::StageLatency { n: n as u32, p50_us, p99_us }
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seq_tracker_counts_gaps_and_reordering() {
        let mut t = SeqTracker::default();
        for (seq, gap) in [(0, 0), (1, 0), (4, 2), (3, 0), (5, 0), (9, 3)] {
            assert_eq!(t.observe(seq), gap, "seq {seq}");
        }
        assert_eq!((t.received, t.missing, t.out_of_order(), t.last()), (6, 5, 1, Some(9)));
    }

    /// Forged and corrupted numbers are counted as what they are and do not shift the real stream: the demo once
    /// printed 129596829103923250 gaps after one forged command.
    #[test]
    fn seq_tracker_counts_untrusted_numbers_as_what_they_are() {
        let forged = 129_596_829_103_923_250;
        /// Sequence numbers in, missing, [duplicates, reordered, out of range, resyncs, received], newest.
        type Case<'a> = (&'a [u64], u64, [u64; 5], Option<u64>);
        let cases: &[Case<'_>] = &[
            (&[0, 1, 2, forged, 3, 4], 0, [0, 0, 1, 0, 6], Some(4)),
            (&[10, 11, 11, 9, 12], 0, [1, 1, 0, 0, 5], Some(12)),
            (&[500_000, 500_001, 3, 500_002], 0, [0, 0, 1, 0, 4], Some(500_002)),
            (&[5, 5 + MAX_SEQ_GAP + 1], MAX_SEQ_GAP, [0, 0, 0, 0, 2], Some(5 + MAX_SEQ_GAP + 1)),
            (&[5, 5 + MAX_SEQ_GAP + 2], 0, [0, 0, 1, 0, 2], Some(5)),
            (&[u64::MAX, 0, 1], 0, [0, 0, 2, 0, 3], Some(u64::MAX)),
        ];
        for (seqs, missing, [dup, reo, oor, resync, received], last) in cases {
            let mut t = SeqTracker::default();
            for &s in seqs.iter() {
                t.classify(s);
            }
            assert_eq!(
                (t.missing, t.duplicates, t.reordered, t.out_of_range, t.resyncs, t.received, t.last()),
                (*missing, *dup, *reo, *oor, *resync, *received, *last),
                "{seqs:?}"
            );
        }
        // A restarted sender: after SEQ_RESYNC_AFTER consecutive numbers from 0 the stream follows it.
        let mut t = SeqTracker::default();
        for s in 1_000_000..1_000_010 {
            t.observe(s);
        }
        let fates: Vec<SeqFate> = (0..SEQ_RESYNC_AFTER + 1).map(|s| t.classify(s)).collect();
        assert!(fates[..SEQ_RESYNC_AFTER as usize - 1].iter().all(|f| *f == SeqFate::OutOfRange), "{fates:?}");
        assert_eq!(fates[SEQ_RESYNC_AFTER as usize - 1], SeqFate::Resynchronised);
        assert_eq!(fates[SEQ_RESYNC_AFTER as usize], SeqFate::InOrder { gap: 0 });
        assert_eq!((t.resyncs, t.missing, t.last()), (1, 0, Some(SEQ_RESYNC_AFTER)));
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
    fn stage_timer_bins_by_microsecond() {
        let mut t = StageTimer::default();
        for us in 0..100u64 {
            t.add(Duration::from_nanos(us * 1000 + 500));
        }
        t.add(Duration::from_secs(1));
        let s = t.summary();
        assert_eq!((s.n, s.p50_us, s.p99_us), (101, 51.0, 100.0));
        assert!((s.mean_us - (5_000.0 + 1e6) / 101.0).abs() < 1e-6, "{s:?}");
        assert_eq!(StageTimer::default().summary(), StageSummary::default());
    }

    /// A frame that took `network`, then `push`, `step`, `put` and `to_robot` µs for each stage.
    fn frame(seq: u64, sent_ns: u64, us: [u64; 5]) -> FrameStages {
        let [network, push, step, put, to_robot] = us.map(|u| u * 1000);
        let received_ns = sent_ns + network;
        FrameStages {
            seq,
            sent_ns,
            received_ns,
            fused_after_ns: push,
            planned_after_ns: push + step,
            put_after_ns: push + step + put,
            robot_received_ns: Some(received_ns + push + step + put + to_robot),
        }
    }

    #[test]
    fn latency_stages_are_cumulative_and_ordered() {
        let t0 = 1_765_000_000_000_000_000;
        let mut w = LatencyWindow::new(100);
        // 100 frames, each stage's time varying with the frame (a seeded xorshift), the robot reporting all.
        let mut x: u64 = 0x2545_f491_4f6c_dd1d;
        let mut rnd = |lo: u64, hi: u64| {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            lo + x % (hi - lo)
        };
        let mut per_frame = Vec::new();
        for seq in 0..100 {
            let us = [rnd(50, 300), rnd(5, 80), rnd(10, 200), rnd(1, 30), rnd(40, 500)];
            let mut f = frame(seq, t0 + seq * 10_000_000, us);
            let robot = f.robot_received_ns.take().unwrap();
            w.frame(f);
            w.robot_received(seq, robot);
            per_frame.push(us);
        }
        let s = w.summary();
        assert_eq!((s.window, s.untrusted_sent), (100, 0));
        // Each stage against the nearest-rank percentiles of its own cumulative sums.
        let mut sums: Vec<Vec<u64>> = vec![Vec::new(); 5];
        for us in &per_frame {
            let mut acc = 0;
            for (k, u) in us.iter().enumerate() {
                acc += u;
                sums[k].push(acc);
            }
        }
        for (k, (name, stage)) in s.stages().iter().enumerate() {
            let mut v = sums[k].clone();
            v.sort_unstable();
            assert_eq!((stage.n, stage.p50_us, stage.p99_us), (100, v[49] as f64, v[98] as f64), "{name}");
        }
        for pair in s.stages().windows(2) {
            let ((a, x), (b, y)) = (pair[0], pair[1]);
            assert!(y.p50_us >= x.p50_us && y.p99_us >= x.p99_us, "{b} before {a}: {s:?}");
        }
    }

    #[test]
    fn implausible_sent_times_and_unreported_frames_are_said_so() {
        let t0 = 1_765_000_000_000_000_000;
        let mut w = LatencyWindow::new(10);
        // A replayed frame: sent an hour before it arrived; one from a clock ahead; one never sent.
        let mut replayed = frame(0, t0, [100, 10, 10, 10, 100]);
        replayed.received_ns += 3_600_000_000_000;
        let mut ahead = frame(1, t0, [100, 10, 10, 10, 100]);
        ahead.received_ns = t0 - 1;
        let unset = FrameStages { seq: 2, sent_ns: 0, ..frame(2, t0, [100, 10, 10, 10, 100]) };
        for f in [replayed, ahead, unset] {
            w.frame(f);
        }
        let s = w.summary();
        assert_eq!((s.window, s.untrusted_sent, s.received.n, s.robot_received.n, s.in_bridge.n), (3, 3, 0, 0, 3));
        assert_eq!(s.in_bridge.p50_us, 30.0, "the bridge's own part is still measured");
        // Without robot reports the stages cover every trusted frame and the robot's stage is empty.
        let mut w = LatencyWindow::new(4);
        for seq in 0..6 {
            let mut f = frame(seq, t0 + seq, [100 + seq, 10, 10, 10, 100]);
            f.robot_received_ns = None;
            w.frame(f);
        }
        w.robot_received(0, t0 + 1_000_000);
        let s = w.summary();
        assert_eq!((s.window, s.received.n, s.robot_received.n), (4, 4, 0), "the ring keeps the last 4");
        assert_eq!((s.received.p50_us, s.received.p99_us), (103.0, 105.0));
        // Once the robot reports a frame, every stage is over the reported frames.
        w.robot_received(5, t0 + 5 + 500_000);
        let s = w.summary();
        assert_eq!((s.received.n, s.robot_received.n, s.robot_received.p50_us), (1, 1, 500.0));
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
