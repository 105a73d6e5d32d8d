//! Instruments of the demo and the capacity benchmark (`cli/examples/bench.rs`): a probe of how late the machine
//! wakes a real-time thread (a small `cyclictest`), the stall windows it implies, and what became of each glove
//! frame under latest-sample semantics. Measurement of the machine, not of the nodes: the nodes' own counters are
//! `teleglove_zenoh_bridge::stats`.

use std::{
    sync::{
        Arc,
        atomic::{AtomicBool, Ordering},
    },
    thread::JoinHandle,
    time::{Duration, Instant},
};

use teleglove_zenoh_bridge::{
    stats::{Latencies, set_realtime},
    wire,
};

/// A probe wake-up later than this is a stall: the machine did not run a runnable real-time thread.
pub const STALL_THRESHOLD: Duration = Duration::from_millis(1);

/// One stall a probe saw, as wall-clock times (ns since the Unix epoch, the clock of `wire::now_ns`, so that
/// time stamps taken in other processes can be compared with it): the thread was due at `from_ns` and ran at
/// `to_ns`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub struct Stall {
    pub from_ns: u64,
    pub to_ns: u64,
}

/// How late periodic real-time threads were woken: what the machine allows any control loop.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct StallSummary {
    /// Periods slept, all probe threads.
    pub wakes: u64,
    /// Probe threads (one per CPU).
    pub threads: usize,
    /// Whether the probe threads ran under SCHED_FIFO.
    pub realtime: bool,
    /// Wake-ups later than 1 ms, and later than 10 ms.
    pub late_1ms: u64,
    pub late_10ms: u64,
    /// The latest wake-up, ms.
    pub max_late_ms: f64,
    /// The time the hypervisor ran something else on this VM's CPUs meanwhile (`steal` in /proc/stat, every
    /// CPU summed), ms; `None` where the kernel does not say.
    pub steal_ms: Option<f64>,
}

impl std::fmt::Display for StallSummary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "{} 1 kHz {} probe thread(s) woke more than 1 ms late {} times and more than 10 ms late {} times in {} periods (max {:.1} ms)",
            self.threads,
            if self.realtime { "real-time" } else { "normal-priority" },
            self.late_1ms,
            self.late_10ms,
            self.wakes,
            self.max_late_ms
        )?;
        if let Some(steal) = self.steal_ms {
            write!(f, "; CPU time stolen by the hypervisor {steal:.0} ms")?;
        }
        Ok(())
    }
}

/// The `steal` time of all CPUs so far (/proc/stat, in USER_HZ ticks of 10 ms), ms.
pub fn steal_ms() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/stat").ok()?;
    let cpu = stat.lines().find(|l| l.starts_with("cpu "))?;
    let ticks: u64 = cpu.split_whitespace().nth(8)?.parse().ok()?;
    Some(ticks as f64 * 10.0)
}

/// Threads that sleep to absolute 1 ms deadlines and record how late they wake (a small `cyclictest`), so that
/// a figure measured on a shared machine comes with what the machine itself allowed, and with the moments it
/// stalled ([`Stall`]).
///
/// There is one probe thread per CPU. They are not pinned; they share their deadlines, so they wake together
/// and the kernel's real-time balancing puts them on different CPUs: a CPU that is not run (the hypervisor
/// holds it) shows as a late wake-up of the probe that last ran there.
#[derive(Debug)]
pub struct StallProbe {
    stop: Arc<AtomicBool>,
    threads: Vec<JoinHandle<(StallSummary, Vec<Stall>)>>,
    steal_start: Option<f64>,
}

impl StallProbe {
    /// Starts the probe, under SCHED_FIFO at `priority` when given and allowed.
    pub fn start(priority: Option<u8>) -> StallProbe {
        let stop = Arc::new(AtomicBool::new(false));
        let n = std::thread::available_parallelism().map_or(1, |n| n.get());
        let epoch = Instant::now();
        let threads = (0..n)
            .filter_map(|i| {
                let flag = stop.clone();
                std::thread::Builder::new()
                    .name(format!("stall probe {i}"))
                    .spawn(move || probe(priority, epoch, &flag))
                    .ok()
            })
            .collect();
        StallProbe { stop, threads, steal_start: steal_ms() }
    }

    /// Stops the probe and returns what it saw.
    pub fn stop(self) -> StallSummary {
        self.stop_with_stalls().0
    }

    /// Stops the probe and returns what it saw and every stall, in time order.
    pub fn stop_with_stalls(mut self) -> (StallSummary, Vec<Stall>) {
        self.stop.store(true, Ordering::Relaxed);
        let mut total = StallSummary::default();
        let mut stalls = Vec::new();
        for t in self.threads.drain(..) {
            let Ok((s, mut st)) = t.join() else { continue };
            total.wakes += s.wakes;
            total.threads += 1;
            total.realtime = s.realtime || total.realtime;
            total.late_1ms += s.late_1ms;
            total.late_10ms += s.late_10ms;
            total.max_late_ms = total.max_late_ms.max(s.max_late_ms);
            stalls.append(&mut st);
        }
        total.steal_ms = self.steal_start.zip(steal_ms()).map(|(a, b)| (b - a).max(0.0));
        stalls.sort_by_key(|s| s.from_ns);
        (total, stalls)
    }
}

impl Drop for StallProbe {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
    }
}

/// One probe thread: 1 ms deadlines from `epoch` until `stop`.
fn probe(priority: Option<u8>, epoch: Instant, stop: &AtomicBool) -> (StallSummary, Vec<Stall>) {
    let period = Duration::from_millis(1);
    let mut s =
        StallSummary { threads: 1, realtime: priority.is_some_and(|p| set_realtime(p).is_ok()), ..Default::default() };
    let mut stalls = Vec::new();
    let mut due = epoch;
    while !stop.load(Ordering::Relaxed) {
        due += period;
        std::thread::sleep(due.saturating_duration_since(Instant::now()));
        let now = Instant::now();
        let late = now.saturating_duration_since(due);
        s.wakes += 1;
        s.late_10ms += u64::from(late > period * 10);
        s.max_late_ms = s.max_late_ms.max(late.as_secs_f64() * 1e3);
        if late > STALL_THRESHOLD {
            s.late_1ms += 1;
            let to_ns = wire::now_ns();
            stalls.push(Stall { from_ns: to_ns.saturating_sub(late.as_nanos() as u64), to_ns });
            // Start again from the next whole period rather than counting every period of one stall.
            let behind = now.duration_since(epoch).as_nanos() / period.as_nanos();
            due = epoch + period * behind as u32;
        }
    }
    (s, stalls)
}

/// The stretches of time in which a stall may have delayed something: each stall from 1 ms before it until as
/// long after its end as it lasted (at least 2 ms), the time a backlog built up during a stall needs to drain
/// at twice the offered rate. Used to tell lateness the machine caused from what the measured code did.
#[derive(Debug, Clone, Default)]
pub struct StallWindows {
    /// Merged, sorted `[from, to]` in ns since the Unix epoch.
    windows: Vec<(u64, u64)>,
}

impl StallWindows {
    /// The windows of `stalls` (any order).
    pub fn new(stalls: &[Stall]) -> StallWindows {
        let mut w: Vec<(u64, u64)> = stalls
            .iter()
            .map(|s| {
                let len = s.to_ns.saturating_sub(s.from_ns).max(2_000_000);
                (s.from_ns.saturating_sub(1_000_000), s.to_ns.saturating_add(len))
            })
            .collect();
        w.sort_unstable();
        let mut windows: Vec<(u64, u64)> = Vec::with_capacity(w.len());
        for (a, b) in w {
            match windows.last_mut() {
                Some(last) if a <= last.1 => last.1 = last.1.max(b),
                _ => windows.push((a, b)),
            }
        }
        StallWindows { windows }
    }

    /// Whether `[from_ns, to_ns]` overlaps a window.
    pub fn overlaps(&self, from_ns: u64, to_ns: u64) -> bool {
        // The first window ending at or after `from_ns`.
        let i = self.windows.partition_point(|w| w.1 < from_ns);
        self.windows.get(i).is_some_and(|w| w.0 <= to_ns)
    }

    /// The fraction of `[from_ns, to_ns]` the windows cover, in [0, 1].
    pub fn covered(&self, from_ns: u64, to_ns: u64) -> f64 {
        if to_ns <= from_ns {
            return 0.0;
        }
        let inside: u64 = self.windows.iter().map(|&(a, b)| b.min(to_ns).saturating_sub(a.max(from_ns))).sum();
        inside as f64 / (to_ns - from_ns) as f64
    }

    /// Number of (merged) windows.
    pub fn len(&self) -> usize {
        self.windows.len()
    }

    /// Whether there is no window.
    pub fn is_empty(&self) -> bool {
        self.windows.is_empty()
    }
}

/// What became of a glove's frames at its robot, under latest-sample semantics (the capacity benchmark's verdict).
#[derive(Debug, Clone, Default)]
pub struct FrameFates {
    /// Frames that neither a command of their own nor one reflecting a newer frame of the glove followed: their
    /// data never reached the robot.
    pub lost: u64,
    /// Frames no command reflected because a newer frame went into the pipeline before the next control step,
    /// sent in (or up to 2 ms before) a stall window.
    pub superseded_in_stalls: u64,
    /// The same, sent outside stall windows.
    pub superseded_outside: u64,
    /// From each frame's sending until the first command reflecting it or a newer frame arrived, for the frames
    /// from `first_measured` on whose wait does not overlap a stall window, ns.
    pub freshness: Latencies,
}

impl FrameFates {
    /// `sent_ns[k]`: when frame `k` of a glove was sent; `reflected_ns[k]`: when the first command reflecting
    /// frame `k` arrived at the robot (0 or missing: none did). Commands are taken to arrive in the order they
    /// were sent (one publisher on one link), so the first command reflecting frame `k` or a newer one is the
    /// first reflecting the oldest reflected frame from `k` on.
    pub fn of(sent_ns: &[u64], reflected_ns: &[u64], windows: &StallWindows, first_measured: usize) -> FrameFates {
        let mut out = FrameFates::default();
        // Backwards, so that `next_ns` is the arrival of the first command reflecting this frame or a newer one.
        let mut next_ns = 0;
        for (k, &sent) in sent_ns.iter().enumerate().rev() {
            let own = reflected_ns.get(k).copied().unwrap_or(0);
            if own > 0 {
                next_ns = own;
            }
            if next_ns == 0 {
                out.lost += 1;
                continue;
            }
            if own == 0 {
                if windows.overlaps(sent, sent.saturating_add(2_000_000)) {
                    out.superseded_in_stalls += 1;
                } else {
                    out.superseded_outside += 1;
                }
            }
            if k >= first_measured && !windows.overlaps(sent, next_ns) {
                out.freshness.push(next_ns.saturating_sub(sent));
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stall_windows_cover_each_stall_and_its_drain() {
        let ms = 1_000_000;
        // A 5 ms stall at 100 ms, a 0.5 ms one at 200 ms (drain at least 2 ms), and one overlapping the first.
        let stalls = [
            Stall { from_ns: 100 * ms, to_ns: 105 * ms },
            Stall { from_ns: 200 * ms, to_ns: 200 * ms + ms / 2 },
            Stall { from_ns: 104 * ms, to_ns: 106 * ms },
        ];
        let w = StallWindows::new(&stalls);
        assert_eq!(w.len(), 2);
        assert!(w.overlaps(99 * ms, 99 * ms), "1 ms before the stall");
        assert!(!w.overlaps(98 * ms, 98 * ms + ms / 2));
        assert!(w.overlaps(110 * ms, 110 * ms), "draining as long as the stall lasted");
        assert!(!w.overlaps(111 * ms, 150 * ms));
        assert!(w.overlaps(150 * ms, 199 * ms + 1), "an interval reaching into a window");
        assert!(w.overlaps(202 * ms, 202 * ms) && !w.overlaps(203 * ms, 300 * ms));
        // [99, 110] and [199, 202.5] ms of [0, 1000] ms.
        assert!((w.covered(0, 1000 * ms) - 0.0145).abs() < 1e-9, "{}", w.covered(0, 1000 * ms));
        assert!(StallWindows::new(&[]).is_empty() && !StallWindows::new(&[]).overlaps(0, u64::MAX));
    }

    #[test]
    fn frame_fates_tell_superseded_from_lost() {
        let ms = 1_000_000;
        // Ten frames a millisecond apart; commands arrive 0.2 ms after the frame they reflect. Frame 3 is
        // superseded by frame 4, frame 6 (sent inside a stall window) by frame 7, and frames 8 and 9 are never
        // followed by a command.
        let sent: Vec<u64> = (0..10).map(|k| 100 * ms + k * ms).collect();
        let mut reflected: Vec<u64> = sent.iter().map(|s| s + ms / 5).collect();
        for k in [3, 6, 8, 9] {
            reflected[k] = 0;
        }
        reflected.truncate(9);
        let windows = StallWindows::new(&[Stall { from_ns: 107 * ms, to_ns: 107 * ms + ms / 2 }]);
        let f = FrameFates::of(&sent, &reflected, &windows, 1);
        assert_eq!((f.lost, f.superseded_outside, f.superseded_in_stalls), (2, 1, 1));
        // Measured from frame 1 on, outside the window [106, 109.5] ms: frames 1, 2, 4, 5 (0.2 ms) and 3 (1.2 ms).
        let p = f.freshness.percentiles();
        assert_eq!((p.n, p.p50_us, p.max_us), (5, 200.0, 1200.0));
        // Nothing sent, nothing lost; nothing reflected, everything lost.
        assert_eq!(FrameFates::of(&[], &[], &windows, 0).lost, 0);
        assert_eq!(FrameFates::of(&sent, &[], &StallWindows::default(), 0).lost, 10);
    }

    #[test]
    fn the_probe_counts_its_periods() {
        let probe = StallProbe::start(None);
        std::thread::sleep(Duration::from_millis(30));
        let (s, stalls) = probe.stop_with_stalls();
        assert!(s.threads >= 1 && s.wakes >= 10, "{s:?}");
        assert_eq!(s.late_1ms as usize, stalls.len());
        assert!(stalls.iter().all(|st| st.to_ns > st.from_ns));
    }
}
