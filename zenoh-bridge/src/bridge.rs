//! The bridge node: one pipeline per operator/robot pair, between glove frames in and joint commands out.
//!
//! For every [`Pair`] the bridge subscribes to the operator's glove, pose and calibration keys, runs a
//! [`Controller`] (the core pipeline) and publishes, on the robot's keys:
//! - `command`: one joint command per control period (latest-value semantics: Drop, RealTime, not express);
//! - `trajectory`: every row, in chunks (no loss: Block, Data, batched);
//! - `status`: on every state change and periodically (Block, InteractiveLow), also answered by a queryable;
//! - `config`: a queryable answering the pair's configuration as JSON;
//! - a liveliness token `teleglove/alive/bridge/<robot>/<arm>`.
//!
//! Timing (planning on arrival): control step k is due at `T_k = t0 + k·period` and may run anywhere in
//! `[T_k - period/2, T_k + period/2)`. A glove frame arriving inside the window of the next step runs that step at
//! once, in the subscriber callback that received it (decode, push, step, encode, put; no thread hop), so the
//! command leaves right after the frame it reflects. A frame arriving before the window opens (this window's step
//! already ran) waits for it to open. Without a frame, the bridge's clock thread runs the step at the end of its
//! window with what the pipeline has. `t0` is anchored on the first glove frame and then follows the frames'
//! arrival phase (a slow phase-locked loop, gain 1/8 of the phase error per frame), so a glove at the control rate
//! stays in the middle of each window even when its clock drifts from ours or one frame comes late. The step count
//! follows the wall clock, so the command rate is the control rate. When the bridge falls more than ten periods
//! behind (the machine stalled), it skips the missed steps instead of bursting them, and counts them
//! (`missed_periods` in the status).
//!
//! Threads: zenoh's receive threads run the frame-triggered steps and the poses (IK); one clock thread per bridge
//! runs the deadline steps, the watchdog and the periodic status of every pair; one outbox thread does the
//! blocking puts (trajectory chunks, status), so that neither a receive thread nor the clock ever waits on a
//! congested link. Joint commands are put with Drop at once. Each pair's state is one mutex, held for one step.
//!
//! Clutch and latched stop (`teleglove_core::pipeline::engage::Clutch`, inside the controller): an `Engage`
//! message on `teleglove/<operator>/<hand>/engage` engages or disengages the pair (disengaged, the arm holds and
//! the next engage re-anchors the mapping); a `StopRequest` on `teleglove/<robot>/<arm>/stop` latches the stop
//! (the arm stops as fast as its limits allow and stays stopped, every glove frame and pose refused and counted,
//! commands going on to hold it) until a `StopRequest` with `reset` on the same key. The status says which
//! (`engage`), and every change publishes one.
//!
//! Latency per stage (the status's `latency`, over the last [`crate::stats::LATENCY_WINDOW`] frames): for every
//! glove frame that reaches a command the bridge notes its `sent_ns`, its arrival (wall clock) and, by the
//! monotonic clock from there, when it was pushed (fused), when the first step reflecting it ran (planned) and
//! when that command was handed to zenoh; the robot's state adds when that command arrived there
//! (`JointState.glove_received_ns`). A `sent_ns` that is no plausible time on this clock (a replay's original
//! times, another machine's clock) is counted (`untrusted_sent`) and left out of every stage that starts from it.
//!
//! Lockstep (`BridgeConfig::lockstep`, `teleglove bridge --lockstep`): the steps follow the inputs' sensor time
//! instead of the wall clock, as `teleglove plan` does offline, so that a replay gives the same commands as `plan`
//! over the same recording, to the bit. The glove frame and the tracker pose of one sequence number wait for each
//! other; when both are there, every step whose row comes before the sample's time stamp runs (a sample stamped
//! `t` reflects in the first row at or after `t`, within 1 ns), then the frame and the pose are pushed. No step runs
//! without a sample (the rows after the last one wait for the next), so a command comes one input period after
//! the sample it first reflects; the latency stages say so.
//!
//! Watchdog: when no glove frame came for `stale_after`, the pair goes `Stale`, asks the controller for a smooth
//! stop, and says so in its status; the next frame resumes tracking. Bad payloads on any subscribed key are
//! counted (status `bad_messages`), logged at most once a second per key, and dropped.
//!
//! Closed loop (ROS 2, `ros2_options.joint_states`): the pair subscribes to the robot's measured
//! `sensor_msgs/msg/JointState` and commands nothing (glove frames refused and counted, the schedule unanchored)
//! until the first usable one, from which its controller starts at rest ([`Controller::start_at`]). Every command
//! is then judged against the newest measurement ([`crate::ros2::feedback::ClosedLoop`]); a divergence or a
//! silence beyond the bounds latches the arm's stop (the clutch's stop path) and the status turns `Fault` with
//! the reason until a reset re-arms the watchdog.

use std::{
    sync::{
        Arc, Mutex, OnceLock,
        atomic::{AtomicBool, AtomicU64, Ordering},
        mpsc::{Receiver, Sender},
    },
    thread::{JoinHandle, Thread},
    time::{Duration, Instant},
};

use flatbuffers::FlatBufferBuilder;
use teleglove_core::{
    frame::{GloveFrame, TrackerPose},
    limits::JointLimits,
    pipeline::{
        Rejected,
        engage::{ClutchInput, EngageState},
    },
};
use zenoh::{
    Session, Wait,
    qos::{CongestionControl, Priority},
};

use crate::{
    Error,
    keys::Pair,
    stats::{FrameStages, LatencyWindow, RateLimited, SeqFate, SeqTracker, StageSummary, StageTimer},
    wire::{
        self, Body, Calibration, Command, ControlState, Counters, Kind, LatencyReport, Message, StatusReport,
        Trajectory,
    },
};

/// One control period's output of a controller.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Row {
    /// Controller time, s.
    pub t: f64,
    /// rad.
    pub pos: Vec<f64>,
    /// rad/s.
    pub vel: Vec<f64>,
    /// rad/s².
    pub acc: Vec<f64>,
}

impl Row {
    /// Overwrites this row, reusing its vectors (no allocation once they have grown).
    pub fn set(&mut self, t: f64, pos: &[f64], vel: &[f64], acc: &[f64]) {
        self.t = t;
        for (dst, src) in [(&mut self.pos, pos), (&mut self.vel, vel), (&mut self.acc, acc)] {
            dst.clear();
            dst.extend_from_slice(src);
        }
    }
}

/// What the bridge runs for one pair: the core pipeline (see [`crate::controller::PipelineController`]).
pub trait Controller: Send {
    /// The joints, in command order.
    fn joint_names(&self) -> Vec<String>;
    /// The limits of every joint, in command order.
    fn limits(&self) -> Vec<JointLimits>;
    /// The control period, s.
    fn period_s(&self) -> f64;
    /// Feeds one glove frame; an error means the frame was refused.
    fn push_glove(&mut self, frame: &GloveFrame) -> Result<(), teleglove_core::pipeline::Rejected>;
    /// Feeds one tracker pose; an error means the pose was refused.
    fn push_pose(&mut self, pose: &TrackerPose) -> Result<(), teleglove_core::pipeline::Rejected>;
    /// Asks for a smooth stop (the glove went stale); new input resumes tracking.
    fn stop(&mut self);
    /// The operator's clutch or the arm's latched stop; returns the state after it.
    fn clutch(&mut self, input: ClutchInput) -> EngageState;
    /// The clutch's state.
    fn engage_state(&self) -> EngageState;
    /// Advances one control period and writes its output into `row` (whose vectors are reused).
    fn step(&mut self, row: &mut Row);
    /// How many of the joints (the first ones) are the arm's; the rest are the hand's.
    fn arm_joints(&self) -> usize {
        self.joint_names().len()
    }
    /// The controller's clock: the time of its last row, s (`None`: it has none; then lockstep cannot run).
    fn time_s(&self) -> Option<f64> {
        None
    }
    /// Writes the planned output `ahead` periods from now (1: the next step's, if no input comes) into `row`
    /// without stepping, and says whether it keeps the controller's collision margin; `None` when the controller
    /// cannot preview.
    fn preview(&mut self, _ahead: u64, _row: &mut Row) -> Option<bool> {
        None
    }
    /// Restarts the controller at rest at the robot's measured positions (rad, every joint in command order),
    /// before its first step: the closed loop's start ([`crate::ros2::feedback::ClosedLoop`]). An error says why it
    /// cannot (then the bridge commands nothing).
    fn start_at(&mut self, _measured: &[f64]) -> Result<(), String> {
        Err("this controller cannot start from a measured configuration".into())
    }
    /// The manipulability of the last row's arm configuration (dimensionless; see
    /// `teleglove_core::pipeline::Pipeline::manipulability`), carried in the status; `None`: not known.
    fn manipulability(&mut self) -> Option<f64> {
        None
    }
}

/// Makes the controller of a pair.
pub type ControllerFactory = dyn Fn(&Pair) -> Result<Box<dyn Controller>, Error> + Send + Sync;

/// The bridge's settings.
#[derive(Debug, Clone)]
pub struct BridgeConfig {
    /// The operator/robot pairs, one pipeline each.
    pub pairs: Vec<Pair>,
    /// A pair goes stale when no glove frame came for this long.
    pub stale_after: Duration,
    /// How often the status is published when nothing changes.
    pub status_period: Duration,
    /// Rows per trajectory chunk.
    pub trajectory_rows: usize,
    /// Real-time (SCHED_FIFO) priority of the clock thread, 1-99; `None` leaves it to the normal scheduler.
    /// Without the right (CAP_SYS_NICE or an rtprio limit) the bridge says so once and runs normally.
    pub realtime_priority: Option<u8>,
    /// Also publish every joint command as ROS 2 messages (see [`crate::ros2`]).
    pub ros2: Option<crate::ros2::Ros2Profile>,
    /// What the ROS 2 robot runs and the node the bridge appears as (with `ros2`).
    pub ros2_options: crate::ros2::Ros2Options,
    /// Step by the inputs' sensor time instead of the wall clock (see the module documentation): deterministic,
    /// for replays compared with `teleglove plan`.
    pub lockstep: bool,
}

impl Default for BridgeConfig {
    fn default() -> BridgeConfig {
        BridgeConfig {
            pairs: Vec::new(),
            stale_after: Duration::from_millis(250),
            status_period: Duration::from_secs(1),
            trajectory_rows: 50,
            realtime_priority: Some(DEFAULT_REALTIME_PRIORITY),
            ros2: None,
            ros2_options: crate::ros2::Ros2Options::default(),
            lockstep: false,
        }
    }
}

/// The clock thread's default real-time priority: above ordinary work, below the kernel's own threads (50) and
/// what audio or motor drivers usually take.
pub const DEFAULT_REALTIME_PRIORITY: u8 = 40;

/// The fraction of a frame's phase error (arrival against its step's due time) the schedule follows per frame.
const PHASE_GAIN: u32 = 8;
/// A bridge this many periods behind skips the missed steps.
const MAX_BEHIND_PERIODS: u32 = 10;
/// The clock thread re-checks the stop flag at least this often.
const MAX_SLEEP: Duration = Duration::from_millis(50);
/// The clock runs what is due within this much of its wake-up (the timer's own slack is about as much).
const CLOCK_SLACK: Duration = Duration::from_micros(20);

/// Where a pair's time goes, per glove frame and per control step (measured with the monotonic clock around each
/// stage; the bridge's own work, without the network on either side).
#[derive(Debug, Clone, Default)]
pub struct Timings {
    /// Verifying and decoding a glove frame's payload.
    pub decode: StageTimer,
    /// Feeding the frame to the controller (`Controller::push_glove`: the pipeline's work on a new frame).
    pub push: StageTimer,
    /// One control period (`Controller::step`).
    pub step: StageTimer,
    /// Encoding the joint command.
    pub encode: StageTimer,
    /// Handing the command to zenoh (`put`).
    pub put: StageTimer,
    /// From the frame's arrival in the callback until its command was handed to zenoh, for the frames that ran
    /// their step at once.
    pub frame_to_command: StageTimer,
}

/// [`Timings`] as µs summaries.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct TimingSummary {
    pub decode: StageSummary,
    pub push: StageSummary,
    pub step: StageSummary,
    pub encode: StageSummary,
    pub put: StageSummary,
    pub frame_to_command: StageSummary,
}

impl Timings {
    /// The summaries of every stage.
    pub fn summary(&self) -> TimingSummary {
        TimingSummary {
            decode: self.decode.summary(),
            push: self.push.summary(),
            step: self.step.summary(),
            encode: self.encode.summary(),
            put: self.put.summary(),
            frame_to_command: self.frame_to_command.summary(),
        }
    }
}

/// State shared between a pair's subscriber callbacks, the clock thread and the queryables.
#[derive(Debug, Default)]
struct Shared {
    state: ControlState,
    message: String,
    calibration: Option<Calibration>,
    engage: EngageState,
    status_seq: u64,
    t: f64,
    /// The newest command's manipulability and the smallest so far (see [`Controller::manipulability`]).
    manipulability: Option<f64>,
    min_manipulability: Option<f64>,
}

/// What the outbox thread puts (blocking): the index of the pair and the payload.
enum Outgoing {
    Trajectory(usize, Vec<u8>),
    Status(usize, Vec<u8>),
}

/// A running bridge. Dropping it stops it as [`Bridge::stop`] does.
#[derive(Debug)]
pub struct Bridge {
    stop: Arc<AtomicBool>,
    pairs: Vec<RunningPair>,
    clock: Option<JoinHandle<()>>,
    outbox: Option<JoinHandle<()>>,
}

#[derive(Debug)]
struct RunningPair {
    pair: Pair,
    core: Arc<Mutex<PairCore>>,
    declarations: Option<Declarations>,
}

/// What a pair declared on the session; undeclared (dropped) when the bridge stops.
#[derive(Debug)]
struct Declarations {
    _subscribers: Vec<zenoh::pubsub::Subscriber<()>>,
    _queryables: Vec<zenoh::query::Queryable<()>>,
    _token: zenoh::liveliness::LivelinessToken,
    /// The ROS 2 graph's token of the measured-joint-state subscription (rmw_zenoh), if any.
    _ros2_token: Option<zenoh::liveliness::LivelinessToken>,
}

impl Bridge {
    /// Declares everything for every pair and starts the clock and outbox threads.
    pub fn start(session: &Session, cfg: BridgeConfig, factory: &ControllerFactory) -> Result<Bridge, Error> {
        if cfg.pairs.is_empty() {
            return Err(Error::NoPairs);
        }
        let stop = Arc::new(AtomicBool::new(false));
        let clock_thread: Arc<OnceLock<Thread>> = Arc::default();
        let (outbox_tx, outbox_rx) = std::sync::mpsc::channel::<Outgoing>();
        let mut pairs = Vec::new();
        let mut blocking = Vec::new();
        let ros2_node = crate::ros2::graph::declare_node(session, cfg.ros2.as_ref(), &cfg.ros2_options.node)
            .map_err(|source| Error::Ros2 { pair: "(all)".into(), source })?;
        for (index, pair) in cfg.pairs.iter().enumerate() {
            let controller = factory(pair)?;
            let threads = PairThreads { outbox: outbox_tx.clone(), clock: clock_thread.clone() };
            let (running, publishers) =
                start_pair(session, &cfg, index, pair.clone(), controller, threads, ros2_node.as_ref())?;
            pairs.push(running);
            blocking.push(publishers);
        }
        drop(outbox_tx);
        let outbox = std::thread::Builder::new()
            .name("bridge outbox".into())
            .spawn(move || outbox_loop(outbox_rx, blocking))
            .map_err(|source| Error::Start { what: "outbox thread", source })?;
        let cores: Vec<_> = pairs.iter().map(|p| (p.core.clone(), lock(&p.core).clock.next_due.clone())).collect();
        let clock = {
            let stop = stop.clone();
            let priority = cfg.realtime_priority;
            std::thread::Builder::new()
                .name("bridge clock".into())
                .spawn(move || {
                    if let Some(p) = priority {
                        // On a loaded machine the normal scheduler may leave a runnable thread waiting for tens
                        // of milliseconds; a real-time thread runs as soon as it wakes (see `set_realtime`).
                        match crate::stats::set_realtime(p) {
                            Ok(()) => tracing::debug!(priority = p, "bridge clock thread runs under SCHED_FIFO"),
                            Err(e) => tracing::warn!(
                                priority = p,
                                "cannot give the bridge's clock thread real-time priority ({e}); it runs under the \
                                 normal scheduler, where a loaded machine may delay its steps"
                            ),
                        }
                    }
                    clock_loop(&cores, &stop);
                })
                .map_err(|source| Error::Start { what: "clock thread", source })?
        };
        let _ = clock_thread.set(clock.thread().clone());
        // The frames that came before the handle was set found no thread to wake: let the clock plan again.
        clock.thread().unpark();
        Ok(Bridge { stop, pairs, clock: Some(clock), outbox: Some(outbox) })
    }

    /// The counters of every pair.
    pub fn counters(&self) -> Vec<(Pair, Counters)> {
        self.pairs.iter().map(|p| (p.pair.clone(), lock(&p.core).tally.counters)).collect()
    }

    /// Where every pair's time went so far.
    pub fn timings(&self) -> Vec<(Pair, TimingSummary)> {
        self.pairs.iter().map(|p| (p.pair.clone(), lock(&p.core).tally.timings.summary())).collect()
    }

    /// The latency per stage of every pair, over its window (as its status carries it).
    pub fn latencies(&self) -> Vec<(Pair, LatencyReport)> {
        self.pairs.iter().map(|p| (p.pair.clone(), lock(&p.core).tally.latency.summary())).collect()
    }

    /// The current state of every pair.
    pub fn states(&self) -> Vec<(Pair, ControlState)> {
        self.pairs.iter().map(|p| (p.pair.clone(), lock(&p.core).shared.state)).collect()
    }

    /// Stops every pair (flushing its trajectory and publishing a last status) and waits for the threads.
    pub fn stop(mut self) -> Vec<(Pair, Counters)> {
        self.shutdown();
        self.counters()
    }

    fn shutdown(&mut self) {
        // No new input first, then no new deadline steps, then the last words of every pair.
        for p in &mut self.pairs {
            drop(p.declarations.take());
        }
        self.stop.store(true, Ordering::SeqCst);
        if let Some(t) = self.clock.take() {
            t.thread().unpark();
            let _ = t.join();
        }
        for p in &self.pairs {
            lock(&p.core).finish();
        }
        if let Some(t) = self.outbox.take() {
            let _ = t.join();
        }
    }
}

impl Drop for Bridge {
    fn drop(&mut self) {
        self.shutdown();
    }
}

fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    // A panic in one callback must not take the pair's other callbacks and queryables down with it.
    m.lock().unwrap_or_else(|e| e.into_inner())
}

/// What a pair hands its work to: the outbox thread, and the clock thread to wake.
struct PairThreads {
    outbox: Sender<Outgoing>,
    clock: Arc<OnceLock<Thread>>,
}

fn start_pair(
    session: &Session,
    cfg: &BridgeConfig,
    index: usize,
    pair: Pair,
    controller: Box<dyn Controller>,
    threads: PairThreads,
    ros2_node: Option<&Arc<crate::ros2::Ros2Node>>,
) -> Result<(RunningPair, [zenoh::pubsub::Publisher<'static>; 2]), Error> {
    let PairThreads { outbox, clock } = threads;
    let node = format!("bridge/{pair}");

    // Joint commands: only the newest matters to a position-controlled robot, and a late command is worse than
    // none, so they may be dropped under congestion rather than block the control loop; RealTime keeps them
    // ahead of everything else. Not express: on an idle link zenoh sends them at once all the same, but an
    // express message takes a batch of its own and the queue holds two, so a TX thread stalled for a moment
    // (this VM does that) dropped every command after the second; batched, about a hundred wait in one batch.
    let command = session
        .declare_publisher(pair.robot.command())
        .congestion_control(CongestionControl::Drop)
        .priority(Priority::RealTime)
        .express(false)
        .wait()?;
    // Trajectory chunks are the record of what was commanded: they must not be lost, so they block (bounded by
    // zenoh's wait_before_close, on the outbox thread) and travel at a lower priority, batched.
    let trajectory = session
        .declare_publisher(pair.robot.trajectory())
        .congestion_control(CongestionControl::Block)
        .priority(Priority::Data)
        .wait()?;
    // Status changes (stale, fault) must arrive, and they are rare: Block, above bulk data.
    let status = session
        .declare_publisher(pair.robot.status())
        .congestion_control(CongestionControl::Block)
        .priority(Priority::InteractiveLow)
        .wait()?;

    let config_json = {
        let names = controller.joint_names();
        let limits = controller.limits();
        serde_json::json!({
            "pair": pair.to_string(),
            "control_rate_hz": 1.0 / controller.period_s(),
            "stale_after_s": cfg.stale_after.as_secs_f64(),
            "trajectory_rows": cfg.trajectory_rows,
            "joints": names.iter().zip(&limits).map(|(n, l)| serde_json::json!({
                "name": n, "min_rad": l.min, "max_rad": l.max, "max_vel_rad_s": l.max_vel,
            })).collect::<Vec<_>>(),
        })
    };
    let ros2 = match &cfg.ros2 {
        Some(profile) => Some(crate::ros2::PairSink::new(
            session,
            profile,
            &cfg.ros2_options,
            &pair,
            cfg.pairs.len() > 1,
            &*controller,
            ros2_node,
        )?),
        None => None,
    };
    let mut core = PairCore::new(node.clone(), controller, cfg, index, command, outbox);
    core.out.ros2 = ros2;
    let core = Arc::new(Mutex::new(core));

    let mut subscribers = Vec::new();
    for (key, kind) in [
        (pair.operator.glove(), Kind::Glove),
        (pair.operator.pose(), Kind::Pose),
        (pair.operator.calibration(), Kind::Calibration),
        (pair.operator.engage(), Kind::Engage),
        (pair.robot.stop(), Kind::Stop),
        // The robot's state reports when the commands reached it (the last latency stage).
        (pair.robot.state(), Kind::State),
    ] {
        let core = core.clone();
        let clock = clock.clone();
        let mut log = RateLimited::new(Duration::from_secs(1));
        let key_name = key.clone();
        let sub = session
            .declare_subscriber(key)
            .callback_mut(move |sample| {
                let arrived = Instant::now();
                let arrived_ns = wire::now_ns();
                let payload = sample.payload().to_bytes();
                let decoded = wire::decode_kind(&payload, kind);
                let decode_time = arrived.elapsed();
                match decoded {
                    Ok(Message { sent_ns, body: Body::Glove { frame, .. } }) => {
                        let wake = {
                            let mut c = lock(&core);
                            c.tally.timings.decode.add(decode_time);
                            c.on_glove(&frame, sent_ns, (arrived, arrived_ns))
                        };
                        if wake && let Some(t) = clock.get() {
                            t.unpark();
                        }
                    }
                    Ok(Message { body: Body::Pose(p), .. }) => lock(&core).on_pose(&p),
                    Ok(Message { body: Body::State(state), .. }) => {
                        let latency = &mut lock(&core).tally.latency;
                        for (seq, ns) in state.glove_received {
                            latency.robot_received(seq, ns);
                        }
                    }
                    Ok(Message { body: Body::Calibration(c), .. }) => lock(&core).shared.calibration = Some(c),
                    Ok(Message { body: Body::Engage(e), .. }) => {
                        let who = format!("{key_name} (seq {})", e.seq);
                        lock(&core).on_clutch(ClutchInput::Engage(e.engaged), &who, arrived);
                    }
                    Ok(Message { body: Body::Stop(r), .. }) => {
                        let input = if r.reset { ClutchInput::Reset } else { ClutchInput::Stop };
                        let who = if r.by.is_empty() { key_name.clone() } else { r.by.clone() };
                        lock(&core).on_clutch(input, &who, arrived);
                    }
                    Ok(_) => {}
                    Err(e) => {
                        lock(&core).tally.counters.bad_messages += 1;
                        log.log(|held| {
                            tracing::warn!(key = %key_name, len = payload.len(), held_back = held, "dropped a bad message: {e}")
                        });
                    }
                }
            })
            .wait()?;
        subscribers.push(sub);
    }

    let status_queryable = {
        let core = core.clone();
        let node = node.clone();
        session
            .declare_queryable(pair.robot.status())
            .callback(move |query| {
                let payload = {
                    let c = lock(&core);
                    status_payload(&node, &c.shared, c.tally.counters, c.tally.latency.summary())
                };
                if let Err(e) = query.reply(query.key_expr().clone(), payload).wait() {
                    tracing::debug!("status query reply failed: {e}");
                }
            })
            .wait()?
    };
    let config_queryable = {
        let core = core.clone();
        session
            .declare_queryable(pair.robot.config())
            .callback(move |query| {
                let mut cfg = config_json.clone();
                if let Some(c) = &lock(&core).shared.calibration {
                    cfg["calibration"] =
                        serde_json::json!({ "seq": c.seq, "hand_length_m": c.hand_length, "bend": c.bend });
                }
                if let Err(e) = query.reply(query.key_expr().clone(), cfg.to_string()).wait() {
                    tracing::debug!("config query reply failed: {e}");
                }
            })
            .wait()?
    };
    let ros2_token = match (&cfg.ros2, &cfg.ros2_options.joint_states) {
        (Some(profile), Some(topic)) => {
            let (subscriber, token) = subscribe_joint_states(session, cfg, profile, topic, &pair, &core, ros2_node)?;
            subscribers.push(subscriber);
            token
        }
        _ => None,
    };
    let token = session.liveliness().declare_token(pair.robot.bridge_alive()).wait()?;
    let waiting = match &lock(&core).feedback {
        Some(fb) => format!("waiting for the robot's joint states on {}", fb.topic()),
        None => "waiting for the glove".into(),
    };
    lock(&core).publish_status(ControlState::Waiting, waiting, Instant::now());
    let declarations = Declarations {
        _subscribers: subscribers,
        _queryables: vec![status_queryable, config_queryable],
        _token: token,
        _ros2_token: ros2_token,
    };
    Ok((RunningPair { pair, core, declarations: Some(declarations) }, [trajectory, status]))
}

/// The closed loop of `pair` on the robot's measured `sensor_msgs/msg/JointState` on `topic` (under `/<robot>/<arm>`
/// when the bridge has several pairs, as its outputs are): the subscriber, and with rmw_zenoh the subscription's
/// `MS` token in the ROS 2 graph. Until the first usable message the pair commands nothing.
fn subscribe_joint_states(
    session: &Session,
    cfg: &BridgeConfig,
    profile: &crate::ros2::Ros2Profile,
    topic: &str,
    pair: &Pair,
    core: &Arc<Mutex<PairCore>>,
    ros2_node: Option<&Arc<crate::ros2::Ros2Node>>,
) -> Result<(zenoh::pubsub::Subscriber<()>, Option<zenoh::liveliness::LivelinessToken>), Error> {
    use crate::ros2::{RosType, graph};
    let err = |source: crate::ros2::Ros2SinkError| Error::Ros2 { pair: pair.to_string(), source };
    let topic = if cfg.pairs.len() > 1 {
        let ns = crate::ros2::namespace_of(&[&pair.robot.robot, &pair.robot.arm]);
        format!("{ns}/{}", topic.trim_start_matches('/'))
    } else {
        topic.to_owned()
    };
    let key = crate::ros2::subscription_key(profile, &topic, RosType::JointState).map_err(|e| err(e.into()))?;
    {
        let mut c = lock(core);
        let names = c.controller.joint_names();
        c.feedback = Some(crate::ros2::feedback::ClosedLoop::new(&topic, names, cfg.ros2_options.watchdog));
        c.withheld = Some(format!("waiting for the robot's joint states on {topic}"));
    }
    let token = match ros2_node {
        Some(node) if profile.needs_attachment() => {
            let entity = node
                .declare_entity(
                    session,
                    graph::EntityKind::Subscription,
                    &topic,
                    RosType::JointState,
                    graph::Qos::SUBSCRIPTION,
                )
                .map_err(err)?;
            tracing::debug!(key = entity.key, "ROS 2 graph: subscription declared");
            Some(entity.token)
        }
        _ => None,
    };
    tracing::info!(%pair, key, "closed loop on the robot's joint states");
    let core = core.clone();
    let mut log = RateLimited::new(Duration::from_secs(1));
    let subscriber = session
        .declare_subscriber(key.clone())
        .callback_mut(move |sample| {
            let arrived = Instant::now();
            let payload = sample.payload().to_bytes();
            let result = crate::ros2::JointState::from_cdr(&payload)
                .map_err(|e| e.to_string())
                .and_then(|msg| lock(&core).on_joint_state(&msg, arrived));
            if let Err(e) = result {
                lock(&core).tally.counters.bad_messages += 1;
                log.log(|held| tracing::warn!(key = %key, held_back = held, "unusable joint state: {e}"));
            }
        })
        .wait()?;
    Ok((subscriber, token))
}

fn status_payload(node: &str, s: &Shared, counters: Counters, latency: LatencyReport) -> Vec<u8> {
    wire::encode(&Message {
        sent_ns: wire::now_ns(),
        body: Body::Status(StatusReport {
            seq: s.status_seq,
            t: s.t,
            node: node.to_owned(),
            state: s.state,
            message: s.message.clone(),
            counters,
            engage: s.engage,
            latency,
            manipulability: s.manipulability,
            min_manipulability: s.min_manipulability,
        }),
    })
}

/// The deadline steps, the watchdog and the periodic status of every pair, each at its time.
///
/// Each pair publishes when it next needs the clock ([`PairCore::next_due`], kept up to date under its lock), so
/// a wake-up only locks the pairs that are due: with frames at the control rate the frames run every step and
/// the clock finds nothing to do, without taking any pair's lock.
fn clock_loop(cores: &[(Arc<Mutex<PairCore>>, Arc<NextDue>)], stop: &AtomicBool) {
    while !stop.load(Ordering::Acquire) {
        let now = Instant::now();
        let mut next = now + MAX_SLEEP;
        for (core, due) in cores {
            let mut at = due.get();
            if at <= now + CLOCK_SLACK {
                let mut c = lock(core);
                at = c.tick(Instant::now());
            }
            next = next.min(at);
        }
        let now = Instant::now();
        if next > now {
            // A callback unparks this thread when a pair needs it earlier than planned.
            std::thread::park_timeout(next - now);
        }
    }
}

/// When a pair next needs the clock thread, readable without its lock.
#[derive(Debug)]
struct NextDue {
    epoch: Instant,
    /// ns after `epoch`.
    ns: AtomicU64,
}

impl NextDue {
    fn new(epoch: Instant) -> NextDue {
        NextDue { epoch, ns: AtomicU64::new(0) }
    }
    fn get(&self) -> Instant {
        self.epoch + Duration::from_nanos(self.ns.load(Ordering::Acquire))
    }
    fn set(&self, at: Instant) {
        let ns = at.saturating_duration_since(self.epoch).as_nanos().min(u128::from(u64::MAX)) as u64;
        self.ns.store(ns, Ordering::Release);
    }
}

/// The blocking puts, in order, until every pair has finished.
fn outbox_loop(rx: Receiver<Outgoing>, publishers: Vec<[zenoh::pubsub::Publisher<'static>; 2]>) {
    while let Ok(item) = rx.recv() {
        let (index, what, payload) = match item {
            Outgoing::Trajectory(i, p) => (i, 0, p),
            Outgoing::Status(i, p) => (i, 1, p),
        };
        let publisher = &publishers[index][what];
        if let Err(e) = publisher.put(payload).wait() {
            tracing::warn!(key = %publisher.key_expr(), "put failed: {e}");
        }
    }
}

/// What a pair's schedule says is due.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Due {
    /// Run the next control step now.
    Step,
    /// The bridge fell more than ten periods behind: `missed` steps are skipped and the schedule starts again.
    Skip { missed: u64, behind: Duration },
}

/// When a pair's control steps run (see the module documentation). Pure: every method takes the time, so the
/// tests drive it with made-up clocks.
#[derive(Debug, Clone)]
struct Schedule {
    period: Duration,
    period_ns: u64,
    /// Step `k` is due at `t0 + k·period`.
    t0: Instant,
    k: u64,
    anchored: bool,
    /// When the frame that the next step is the first to reflect arrived (a frame pushed, not yet stepped).
    pending: Option<Instant>,
    /// Lockstep: the frames anchor the schedule, but no step is ever due by the clock.
    manual: bool,
}

impl Schedule {
    fn new(period: Duration, now: Instant) -> Schedule {
        let period = period.max(Duration::from_nanos(2));
        Schedule {
            period,
            period_ns: period.as_nanos() as u64,
            t0: now,
            k: 0,
            anchored: false,
            pending: None,
            manual: false,
        }
    }

    fn anchored(&self) -> bool {
        self.anchored
    }

    /// The next step's due time and its window `[start, end)`.
    fn window(&self) -> (Instant, Instant, Instant) {
        let due = self.t0 + Duration::from_nanos(self.period_ns.saturating_mul(self.k));
        let half = self.period / 2;
        (due, due.checked_sub(half).unwrap_or(due), due + half)
    }

    /// A glove frame was pushed at `now`: the first one anchors the schedule (its window is centred on it).
    fn frame(&mut self, now: Instant) {
        if !self.anchored {
            self.anchored = true;
            self.t0 = now;
            self.k = 0;
        }
        self.pending = Some(now);
    }

    /// What is due at `now`; call until `None`. A step is due when its window has closed, or when a pushed
    /// frame waits and its window is open.
    fn poll(&mut self, now: Instant) -> Option<Due> {
        if !self.anchored || self.manual {
            return None;
        }
        let (due, start, end) = self.window();
        if now > end + self.period * MAX_BEHIND_PERIODS {
            let behind = now - end;
            let missed = (behind.as_nanos() / u128::from(self.period_ns)) as u64 + 1;
            // Start again centred on now; the pending frame (if any) runs the first step.
            self.t0 = now;
            self.k = 0;
            return Some(Due::Skip { missed, behind });
        }
        if !(now >= end || (self.pending.is_some() && now >= start)) {
            return None;
        }
        if let Some(arrival) = self.pending.take() {
            // The phase-locked loop: follow a fraction of the frame's phase error (bounded by one period).
            if arrival >= due {
                self.t0 += (arrival - due).min(self.period) / PHASE_GAIN;
            } else {
                let early = (due - arrival).min(self.period) / PHASE_GAIN;
                self.t0 = self.t0.checked_sub(early).unwrap_or(self.t0);
            }
        }
        self.k += 1;
        Some(Due::Step)
    }

    /// When [`Schedule::poll`] next has something to do (without a new frame).
    fn next_wake(&self) -> Option<Instant> {
        (self.anchored && !self.manual).then(|| {
            let (_, start, end) = self.window();
            if self.pending.is_some() { start } else { end }
        })
    }
}

/// One pair: its controller and its status, with when it runs ([`PairClock`]), what it sends ([`PairOutputs`])
/// and what it counts ([`PairCounters`]).
struct PairCore {
    node: String,
    controller: Box<dyn Controller>,
    n_joints: usize,
    /// Reused for every control period's output.
    row: Row,
    /// The watchdog's state (the status may say `Fault` on top of it).
    watched: ControlState,
    finished: bool,
    shared: Shared,
    clock: PairClock,
    out: PairOutputs,
    tally: PairCounters,
    /// The closed loop on the robot's measured ROS 2 joint states, when on (see [`PairCore::on_joint_state`]).
    feedback: Option<crate::ros2::feedback::ClosedLoop>,
    /// Why no command may go out yet (the closed loop waits for its first measurement, or could not start
    /// from it): glove frames are refused and the schedule stays unanchored.
    withheld: Option<String>,
    /// The closed loop's watchdog tripped: why (the status says so until a reset re-arms it).
    loop_fault: Option<String>,
    /// The closed loop's clock origin.
    epoch: Instant,
    /// Lockstep: the frame and the pose waiting for each other (`None`: the wall-clock schedule).
    lockstep: Option<Lockstep>,
}

/// Lockstep's one sample in the making: a glove frame (with its `sent_ns` and arrival) and a tracker pose.
#[derive(Debug, Default)]
struct Lockstep {
    glove: Option<(GloveFrame, u64, (Instant, u64))>,
    pose: Option<TrackerPose>,
}

/// Lockstep runs at most this many steps for one sample (a forged time stamp far ahead must not stall the pair).
const MAX_LOCKSTEP_STEPS: u32 = 10_000;

/// When a pair runs: its step schedule, its watchdog and status deadlines.
struct PairClock {
    schedule: Schedule,
    period: Duration,
    stale_after: Duration,
    status_period: Duration,
    last_glove: Instant,
    last_status: Instant,
    /// When the clock thread must next run this pair (see [`PairCore::plan`]).
    next_due: Arc<NextDue>,
    /// While a frame's own step may run: when the frame arrived.
    frame_arrived: Option<Instant>,
}

/// What a pair sends: the joint command (put at once), the trajectory chunks and the status (through the outbox),
/// and the ROS 2 messages; with the buffers reused for them.
struct PairOutputs {
    index: usize,
    command: zenoh::pubsub::Publisher<'static>,
    /// The ROS 2 output profile, when on.
    ros2: Option<crate::ros2::PairSink>,
    outbox: Option<Sender<Outgoing>>,
    /// Reused for every command.
    fbb: FlatBufferBuilder<'static>,
    cmd: Command,
    trajectory_rows: usize,
    chunk: Trajectory,
    chunk_seq: u64,
}

/// What a pair counts: the status counters, the glove's sequence numbers and the time of every stage.
struct PairCounters {
    counters: Counters,
    glove_seq: SeqTracker,
    /// Sequence number and `sent_ns` of the newest glove frame pushed.
    latest_glove: (u64, u64),
    timings: Timings,
    /// The newest pushed frame no step has reflected yet: its stages so far, and its arrival.
    pending_stages: Option<(FrameStages, Instant)>,
    /// The latency per stage of the last frames.
    latency: LatencyWindow,
    overrun_log: RateLimited,
}

impl std::fmt::Debug for PairCore {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("PairCore")
            .field("node", &self.node)
            .field("schedule", &self.clock.schedule)
            .field("shared", &self.shared)
            .field("counters", &self.tally.counters)
            .finish()
    }
}

impl PairClock {
    fn new(period: Duration, cfg: &BridgeConfig, now: Instant) -> PairClock {
        PairClock {
            schedule: Schedule::new(period, now),
            period,
            stale_after: cfg.stale_after,
            status_period: cfg.status_period,
            last_glove: now,
            last_status: now,
            next_due: Arc::new(NextDue::new(now)),
            frame_arrived: None,
        }
    }

    /// When the clock thread must next run this pair, given the watchdog's state; also published in `next_due`.
    fn plan(&self, watched: ControlState) -> Instant {
        let mut next = self.last_status + self.status_period;
        if let Some(at) = self.schedule.next_wake() {
            next = next.min(at);
            if watched == ControlState::Tracking {
                next = next.min(self.last_glove + self.stale_after + Duration::from_micros(1));
            }
        }
        self.next_due.set(next);
        next
    }

    /// The watchdog's verdict at `now`: waiting, tracking or stale.
    fn watchdog(&self, now: Instant) -> ControlState {
        if !self.schedule.anchored() {
            ControlState::Waiting
        } else if now.duration_since(self.last_glove) > self.stale_after {
            ControlState::Stale
        } else {
            ControlState::Tracking
        }
    }
}

impl PairOutputs {
    fn new(
        cfg: &BridgeConfig,
        index: usize,
        command: zenoh::pubsub::Publisher<'static>,
        outbox: Sender<Outgoing>,
    ) -> PairOutputs {
        PairOutputs {
            index,
            command,
            ros2: None,
            outbox: Some(outbox),
            fbb: FlatBufferBuilder::with_capacity(1024),
            cmd: Command::default(),
            trajectory_rows: cfg.trajectory_rows.max(1),
            chunk: Trajectory::default(),
            chunk_seq: 0,
        }
    }

    /// Encodes `row` as command `seq` and puts it, timing the encoding and the put; returns when it was handed to
    /// zenoh (the put began: a subscriber on this session may receive it before the put returns).
    fn put_command(
        &mut self,
        node: &str,
        row: &Row,
        seq: u64,
        state: ControlState,
        latest_glove: (u64, u64),
        timings: &mut Timings,
    ) -> Instant {
        let cmd = &mut self.cmd;
        cmd.seq = seq;
        cmd.t = row.t;
        for (dst, src) in
            [(&mut cmd.positions, &row.pos), (&mut cmd.velocities, &row.vel), (&mut cmd.accelerations, &row.acc)]
        {
            dst.clear();
            dst.extend_from_slice(src);
        }
        cmd.state = state;
        cmd.glove_seq = latest_glove.0;
        cmd.glove_sent_ns = latest_glove.1;
        let encoding = Instant::now();
        let msg = Message { sent_ns: wire::now_ns(), body: Body::Command(std::mem::take(cmd)) };
        wire::encode_into(&mut self.fbb, &msg);
        if let Body::Command(c) = msg.body {
            self.cmd = c;
        }
        let payload = self.fbb.finished_data().to_vec();
        let putting = Instant::now();
        timings.encode.add(putting - encoding);
        // The source info names this publisher (its entity global id), so that the robot counts commands from
        // any other source apart (`robot::RobotStats::second_source`).
        let source = zenoh::sample::SourceInfo::new(self.command.id(), seq as u32);
        if let Err(e) = self.command.put(payload).source_info(source).wait() {
            tracing::warn!(node = %node, "command put failed: {e}");
        }
        timings.put.add(putting.elapsed());
        putting
    }

    /// Appends `row` to the trajectory chunk, sending the chunk when it is full.
    fn append_row(&mut self, row: &Row, period: Duration) {
        let n = row.pos.len();
        if self.chunk.positions.is_empty() {
            self.chunk.t0 = row.t;
            self.chunk.dt = period.as_secs_f64();
            self.chunk.n_joints = n as u32;
        }
        self.chunk.positions.extend_from_slice(&row.pos);
        self.chunk.velocities.extend_from_slice(&row.vel);
        self.chunk.accelerations.extend_from_slice(&row.acc);
        if self.chunk.positions.len() >= n * self.trajectory_rows {
            self.flush_chunk();
        }
    }

    fn flush_chunk(&mut self) {
        if self.chunk.positions.is_empty() {
            return;
        }
        let mut chunk = std::mem::take(&mut self.chunk);
        chunk.seq = self.chunk_seq;
        self.chunk_seq += 1;
        let payload = wire::encode(&Message { sent_ns: wire::now_ns(), body: Body::Trajectory(chunk) });
        if let Some(outbox) = &self.outbox {
            let _ = outbox.send(Outgoing::Trajectory(self.index, payload));
        }
    }

    fn send_status(&self, payload: Vec<u8>) {
        if let Some(outbox) = &self.outbox {
            let _ = outbox.send(Outgoing::Status(self.index, payload));
        }
    }
}

impl PairCounters {
    fn new() -> PairCounters {
        PairCounters {
            counters: Counters::default(),
            glove_seq: SeqTracker::default(),
            latest_glove: (0, 0),
            timings: Timings::default(),
            pending_stages: None,
            latency: LatencyWindow::default(),
            overrun_log: RateLimited::new(Duration::from_secs(1)),
        }
    }
}

impl PairCore {
    fn new(
        node: String,
        controller: Box<dyn Controller>,
        cfg: &BridgeConfig,
        index: usize,
        command: zenoh::pubsub::Publisher<'static>,
        outbox: Sender<Outgoing>,
    ) -> PairCore {
        let period = Duration::from_secs_f64(controller.period_s());
        let mut clock = PairClock::new(period, cfg, Instant::now());
        clock.schedule.manual = cfg.lockstep;
        PairCore {
            n_joints: controller.joint_names().len(),
            node,
            controller,
            row: Row::default(),
            watched: ControlState::Waiting,
            finished: false,
            shared: Shared { message: "waiting for the glove".into(), ..Shared::default() },
            clock,
            out: PairOutputs::new(cfg, index, command, outbox),
            tally: PairCounters::new(),
            feedback: None,
            withheld: None,
            loop_fault: None,
            epoch: Instant::now(),
            lockstep: cfg.lockstep.then(Lockstep::default),
        }
    }

    /// Seconds since the pair was made (the closed loop's clock).
    fn secs(&self, now: Instant) -> f64 {
        now.saturating_duration_since(self.epoch).as_secs_f64()
    }

    /// The robot's measured joint state arrived at `now`. The first usable one starts the pipeline from where
    /// the arm stands and lets commands go out; later ones feed the watchdog.
    fn on_joint_state(&mut self, msg: &crate::ros2::JointState, now: Instant) -> Result<(), String> {
        if self.finished {
            return Ok(());
        }
        let now_s = self.secs(now);
        let Some(fb) = &mut self.feedback else { return Ok(()) };
        let topic = fb.topic().to_owned();
        let start = fb.on_state(msg, now_s).map_err(|e| e.to_string())?;
        let Some(start) = start else { return Ok(()) };
        let message = match self.controller.start_at(&start) {
            Ok(()) => {
                self.withheld = None;
                tracing::info!(node = %self.node, topic, "the robot's joint states came: starting from where the arm stands");
                format!("starting from the robot's joint states on {topic}; waiting for the glove")
            }
            Err(e) => {
                let why = format!("cannot start from the robot's joint states on {topic}: {e}; no command sent");
                tracing::error!(node = %self.node, "{why}");
                self.withheld = Some(why.clone());
                self.loop_fault = Some(why.clone());
                why
            }
        };
        self.publish_status(self.watched, message, now);
        Ok(())
    }

    /// The closed loop's watchdog on the row about to be commanded: a broken loop latches the arm's stop (the
    /// clutch's stop path: the arm stops as fast as its limits allow and holds) and says why.
    fn judge_loop(&mut self) {
        let now = Instant::now();
        let now_s = self.secs(now);
        let Some(fb) = &mut self.feedback else { return };
        let Some(verdict) = fb.check(&self.row.pos, now_s) else { return };
        let why = fb.describe(&verdict, &self.controller.joint_names());
        tracing::error!(node = %self.node, "{why}");
        self.controller.clutch(ClutchInput::Stop);
        self.shared.engage = self.controller.engage_state();
        self.loop_fault = Some(why.clone());
        self.publish_status(ControlState::Fault, why, now);
    }

    /// A glove frame arrived at `now`. Returns whether the clock thread must plan again (the frame waits for its
    /// window to open, or it anchored the schedule).
    fn on_glove(&mut self, frame: &GloveFrame, sent_ns: u64, arrival: (Instant, u64)) -> bool {
        let (now, received_ns) = arrival;
        if self.finished {
            return false;
        }
        // Steps whose window closed before this frame came do not reflect it.
        self.catch_up(now);
        self.tally.counters.glove_frames += 1;
        if self.withheld.is_some() {
            // The closed loop has not started: no step may run, so nothing anchors the schedule either.
            self.tally.counters.rejected += 1;
            return false;
        }
        let gap = match self.tally.glove_seq.classify(frame.seq) {
            SeqFate::InOrder { gap } => gap,
            SeqFate::Resynchronised => 0,
            fate => {
                // A repeat, a late frame or a number out of range: stale or forged, never pushed (the fusion
                // integrates every sample it is given), and counted apart from the gaps.
                self.tally.counters.rejected += 1;
                tracing::debug!(node = %self.node, seq = frame.seq, "glove frame refused: sequence number {fate:?}");
                return false;
            }
        };
        self.tally.counters.glove_gaps += gap;
        if let Some(ls) = &mut self.lockstep {
            ls.glove = Some((frame.clone(), sent_ns, arrival));
            self.clock.last_glove = now;
            self.lockstep_run();
            self.watchdog(now);
            return false;
        }
        let pushing = Instant::now();
        let pushed = self.controller.push_glove(frame);
        self.tally.timings.push.add(pushing.elapsed());
        match pushed {
            Ok(()) => {
                let fused_after_ns = now.elapsed().as_nanos() as u64;
                let stages = FrameStages { seq: frame.seq, sent_ns, received_ns, fused_after_ns, ..Default::default() };
                // A frame superseded before any step reflects it has no command of its own.
                self.tally.pending_stages = Some((stages, now));
            }
            // Under the latched stop the glove is alive and its frames still pace the steps (which hold the
            // arm), but the pipeline refuses them.
            Err(Rejected::Stopped) => self.tally.counters.rejected += 1,
            Err(e) => {
                self.tally.counters.rejected += 1;
                tracing::debug!(node = %self.node, seq = frame.seq, "glove frame refused: {e}");
                return false;
            }
        }
        self.sync_engage("glove gesture", now);
        self.tally.latest_glove = (frame.seq, sent_ns);
        self.clock.last_glove = now;
        let anchoring = !self.clock.schedule.anchored();
        self.clock.schedule.frame(now);
        self.watchdog(now);
        self.clock.frame_arrived = Some(now);
        self.catch_up(now);
        self.clock.frame_arrived = None;
        // The clock may sleep until the old plan: wake it when this pair now needs it earlier (the first frame
        // starts the deadlines, an early frame waits for its window to open).
        let before = self.clock.next_due.get();
        anchoring || self.plan() < before
    }

    fn on_pose(&mut self, pose: &TrackerPose) {
        if self.finished {
            return;
        }
        if let Some(ls) = &mut self.lockstep {
            self.tally.counters.poses += 1;
            ls.pose = Some(*pose);
            self.lockstep_run();
            return;
        }
        let result = self.controller.push_pose(pose);
        self.tally.counters.poses += 1;
        if let Err(e) = result {
            self.tally.counters.rejected += 1;
            tracing::debug!(node = %self.node, seq = pose.seq, "pose refused: {e}");
        }
    }

    /// Lockstep: when the frame and the pose of one sequence number are both there, the steps before their time
    /// stamp, then the pushes (see the module documentation).
    fn lockstep_run(&mut self) {
        let Some(ls) = &mut self.lockstep else { return };
        let (Some((frame, ..)), Some(pose)) = (&ls.glove, &ls.pose) else { return };
        if frame.seq != pose.seq {
            // The older one has no partner (lost, or refused): it waits no longer.
            if frame.seq < pose.seq {
                ls.glove = None;
            } else {
                ls.pose = None;
            }
            return;
        }
        let (Some((frame, sent_ns, (arrived, received_ns))), Some(pose)) = (ls.glove.take(), ls.pose.take()) else {
            return;
        };
        let period = self.controller.period_s();
        let mut steps = 0;
        // `teleglove plan`'s rule: before the step to the row at `time + period`, every sample stamped up to it
        // (within 1 ns) is pushed.
        while let Some(t) = self.controller.time_s()
            && t + period + 1e-9 < frame.t
            && steps < MAX_LOCKSTEP_STEPS
        {
            self.step();
            steps += 1;
        }
        let pushing = Instant::now();
        let pushed = self.controller.push_glove(&frame);
        self.tally.timings.push.add(pushing.elapsed());
        match pushed {
            Ok(()) => {
                let fused_after_ns = arrived.elapsed().as_nanos() as u64;
                let stages = FrameStages { seq: frame.seq, sent_ns, received_ns, fused_after_ns, ..Default::default() };
                self.tally.pending_stages = Some((stages, arrived));
            }
            Err(e) => {
                self.tally.counters.rejected += 1;
                tracing::debug!(node = %self.node, seq = frame.seq, "glove frame refused: {e}");
            }
        }
        if let Err(e) = self.controller.push_pose(&pose) {
            self.tally.counters.rejected += 1;
            tracing::debug!(node = %self.node, seq = pose.seq, "pose refused: {e}");
        }
        self.sync_engage("glove gesture", arrived);
        self.tally.latest_glove = (frame.seq, sent_ns);
        // Anchors the (manual) schedule: the watchdog then says tracking.
        self.clock.schedule.frame(arrived);
    }

    /// A clutch input (engage flag, stop, reset) from `who`, at `now`.
    fn on_clutch(&mut self, input: ClutchInput, who: &str, now: Instant) {
        if self.finished {
            return;
        }
        self.controller.clutch(input);
        if input == ClutchInput::Reset
            && self.controller.engage_state() != EngageState::Stopped
            && self.withheld.is_none()
            && let Some(fb) = &mut self.feedback
            && fb.rearm()
        {
            // The watchdog watches again: a loop still broken trips again at the next step.
            self.loop_fault = None;
            self.shared.state = self.watched;
            tracing::info!(node = %self.node, "ROS 2 watchdog re-armed by {who}");
        }
        self.sync_engage(who, now);
    }

    /// Publishes a status when the clutch's state changed (by `who`'s input).
    fn sync_engage(&mut self, who: &str, now: Instant) {
        let state = self.controller.engage_state();
        if state == self.shared.engage {
            return;
        }
        self.shared.engage = state;
        let message = match state {
            EngageState::Engaged => format!("engaged by {who}: tracking from where the arm stands"),
            EngageState::Disengaged => format!("disengaged by {who}: the arm holds"),
            EngageState::Stopped => format!("latched stop by {who}: input refused until a reset"),
        };
        match state {
            EngageState::Stopped => tracing::warn!(node = %self.node, "{message}"),
            _ => tracing::info!(node = %self.node, "{message}"),
        }
        // The message changes on its own: the control state stays what the watchdog says.
        self.shared.message = message.clone();
        self.publish_status(self.watched, message, now);
    }

    /// Runs what is due at `now` and returns when it next needs to run.
    fn tick(&mut self, now: Instant) -> Instant {
        if self.finished {
            return now + MAX_SLEEP;
        }
        self.catch_up(now);
        self.watchdog(now);
        if now.duration_since(self.clock.last_status) >= self.clock.status_period {
            let message = self.shared.message.clone();
            self.publish_status(self.watched, message, now);
        }
        self.plan()
    }

    /// When the clock thread must next run this pair; also published in `next_due`.
    fn plan(&self) -> Instant {
        self.clock.plan(self.watched)
    }

    /// Runs what the schedule says is due at `now`.
    fn catch_up(&mut self, now: Instant) {
        while let Some(due) = self.clock.schedule.poll(now) {
            match due {
                Due::Step => self.step(),
                Due::Skip { missed, behind } => {
                    self.tally.counters.missed_periods += missed;
                    let late_ms = behind.as_secs_f64() * 1e3;
                    let node = &self.node;
                    self.tally.overrun_log.log(|held| {
                        tracing::warn!(node = %node, late_ms, missed, held_back = held, "bridge fell behind: steps skipped")
                    });
                }
            }
        }
    }

    /// The watchdog: waiting, tracking or stale.
    fn watchdog(&mut self, now: Instant) {
        let state = self.clock.watchdog(now);
        if state == self.watched {
            return;
        }
        self.watched = state;
        let message = match state {
            ControlState::Stale => {
                self.controller.stop();
                self.tally.counters.stale_events += 1;
                tracing::warn!(node = %self.node, "glove stale for {:?}: smooth stop", self.clock.stale_after);
                format!("no glove frame for {} ms: smooth stop", self.clock.stale_after.as_millis())
            }
            ControlState::Tracking => {
                tracing::info!(node = %self.node, "tracking the operator");
                "tracking".to_owned()
            }
            other => format!("{other:?}"),
        };
        self.publish_status(state, message, now);
    }

    fn step(&mut self) {
        let stepping = Instant::now();
        self.controller.step(&mut self.row);
        self.tally.timings.step.add(stepping.elapsed());
        let mut stages = self.tally.pending_stages.take();
        if let Some((s, arrived)) = &mut stages {
            s.planned_after_ns = arrived.elapsed().as_nanos() as u64;
        }
        if !row_is_sane(&self.row, self.n_joints) {
            // Never let a malformed or non-finite row reach the robot: hold it back and report a fault.
            self.tally.counters.rejected += 1;
            self.shared.state = ControlState::Fault;
            self.shared.message = "the controller produced a non-finite or malformed row; command withheld".into();
            return;
        }
        self.judge_loop();
        let tally = &mut self.tally;
        let handed = self.out.put_command(
            &self.node,
            &self.row,
            tally.counters.commands,
            self.watched,
            tally.latest_glove,
            &mut tally.timings,
        );
        if let Some((mut s, arrived)) = stages {
            s.put_after_ns = handed.saturating_duration_since(arrived).as_nanos() as u64;
            tally.latency.frame(s);
        }
        if let Some(ros2) = &mut self.out.ros2 {
            let controller = &mut self.controller;
            ros2.publish(&self.row, &mut |ahead, row| controller.preview(ahead, row));
        }
        if let Some(arrived) = self.clock.frame_arrived.take() {
            tally.timings.frame_to_command.add(arrived.elapsed());
        }
        tally.counters.commands += 1;
        self.shared.t = self.row.t;
        if let Some(m) = self.controller.manipulability() {
            self.shared.manipulability = Some(m);
            self.shared.min_manipulability = Some(self.shared.min_manipulability.map_or(m, |s| s.min(m)));
        }
        self.out.append_row(&self.row, self.clock.period);
    }

    fn publish_status(&mut self, state: ControlState, message: String, now: Instant) {
        let s = &mut self.shared;
        if let Some(why) = &self.loop_fault {
            // A broken closed loop stays the status's word until a reset re-arms the watchdog.
            s.state = ControlState::Fault;
            s.message = why.clone();
        } else if s.state != ControlState::Fault || state != ControlState::Tracking {
            s.state = state;
            s.message = message;
        }
        s.status_seq += 1;
        let payload = status_payload(&self.node, s, self.tally.counters, self.tally.latency.summary());
        self.clock.last_status = now;
        self.out.send_status(payload);
    }

    /// The last trajectory chunk and the last status; nothing runs after this.
    fn finish(&mut self) {
        if self.finished {
            return;
        }
        self.out.flush_chunk();
        let message = format!("{} (bridge stopped)", self.shared.message);
        self.publish_status(self.watched, message, Instant::now());
        self.finished = true;
        self.out.outbox = None;
    }
}

/// Whether a controller's row may reach the robot: `n` joints in every vector and every value finite.
fn row_is_sane(row: &Row, n: usize) -> bool {
    row.pos.len() == n
        && row.vel.len() == n
        && row.acc.len() == n
        && row.pos.iter().chain(&row.vel).chain(&row.acc).all(|v| v.is_finite())
        && row.t.is_finite()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// One step of a simulated run: when it ran (µs) and the index of the frame it was the first to reflect.
    #[derive(Debug, Clone, Copy, PartialEq)]
    struct Ran {
        at_us: f64,
        frame: Option<usize>,
    }

    /// Drives a schedule with frames arriving at `frames` (µs) and a clock that wakes exactly when asked (or at
    /// the times in `clock_stalls`, (from µs, to µs): no wake-up and no frame in between), until `until_us`.
    fn simulate(period_us: f64, frames: &[f64], stalls: &[(f64, f64)], until_us: f64) -> (Vec<Ran>, u64) {
        let base = Instant::now();
        let at = |us: f64| base + Duration::from_nanos((us * 1e3).round() as u64);
        let us = |t: Instant| t.duration_since(base).as_nanos() as f64 / 1e3;
        let mut s = Schedule::new(Duration::from_nanos((period_us * 1e3) as u64), base);
        let mut ran = Vec::new();
        let mut missed = 0;
        let mut poll = |s: &mut Schedule, now: f64, frame: Option<usize>, ran: &mut Vec<Ran>| {
            let mut frame = frame;
            while let Some(d) = s.poll(at(now)) {
                match d {
                    Due::Step => ran.push(Ran { at_us: now, frame: frame.take() }),
                    Due::Skip { missed: m, .. } => missed += m,
                }
            }
        };
        let mut i = 0;
        loop {
            let wake = s.next_wake().map(us).unwrap_or(f64::INFINITY);
            let frame_at = frames.get(i).copied().unwrap_or(f64::INFINITY);
            let mut now = wake.min(frame_at);
            // A stall holds both the clock and the frames until it ends.
            for &(from, to) in stalls {
                if now >= from && now < to {
                    now = to;
                }
            }
            if now > until_us {
                break;
            }
            if frame_at <= now {
                // Steps overdue before the frame do not reflect it; the frame may then run the next one.
                poll(&mut s, now, None, &mut ran);
                s.frame(at(now));
                poll(&mut s, now, Some(i), &mut ran);
                i += 1;
            } else {
                poll(&mut s, now, None, &mut ran);
            }
        }
        (ran, missed)
    }

    /// For every frame, how long after its arrival the first step reflecting it ran, µs (`None`: superseded).
    fn latencies(frames: &[f64], ran: &[Ran]) -> Vec<Option<f64>> {
        let mut out = vec![None; frames.len()];
        for r in ran {
            if let Some(i) = r.frame {
                out[i] = Some(r.at_us - frames[i]);
            }
        }
        // A frame still pending when a later step runs is reflected by that step.
        out
    }

    #[test]
    fn frames_at_the_control_rate_run_every_step_on_arrival() {
        let frames: Vec<f64> = (0..2000).map(|j| 1000.0 * j as f64).collect();
        let (ran, missed) = simulate(1000.0, &frames, &[], 1_999_000.0 + 100.0);
        assert_eq!(missed, 0);
        assert_eq!(ran.len(), frames.len(), "one step per frame, no deadline step");
        assert!(latencies(&frames, &ran).iter().all(|l| *l == Some(0.0)));
    }

    #[test]
    fn the_schedule_follows_a_drifting_glove_clock() {
        // 500 ppm fast and 500 ppm slow gloves: 10 s at 1 kHz drift by 5 ms, five periods.
        for glove_period in [999.5, 1000.5] {
            let frames: Vec<f64> = (0..10_000).map(|j| glove_period * j as f64).collect();
            let end = *frames.last().unwrap();
            let (ran, missed) = simulate(1000.0, &frames, &[], end);
            assert_eq!(missed, 0);
            let lat = latencies(&frames, &ran);
            let late = lat.iter().skip(20).filter(|l| **l != Some(0.0)).count();
            assert_eq!(late, 0, "glove period {glove_period} µs: frames waited");
            // Step count follows the glove's clock: one step per frame.
            assert_eq!(ran.len(), frames.len(), "glove period {glove_period} µs");
        }
    }

    #[test]
    fn without_frames_steps_run_at_the_end_of_each_window() {
        let (ran, _) = simulate(1000.0, &[0.0], &[], 10_600.0);
        let times: Vec<f64> = ran.iter().map(|r| r.at_us).collect();
        let expected: Vec<f64> = std::iter::once(0.0).chain((1..=10).map(|k| 1000.0 * k as f64 + 500.0)).collect();
        assert_eq!(times, expected);
        assert_eq!(ran[0].frame, Some(0));
    }

    #[test]
    fn a_late_frame_costs_a_few_frames_then_arrival_planning_resumes() {
        let mut frames: Vec<f64> = (0..400).map(|j| 1000.0 * j as f64).collect();
        frames[100] += 700.0;
        let (ran, missed) = simulate(1000.0, &frames, &[], 399_000.0 + 100.0);
        assert_eq!(missed, 0);
        let lat = latencies(&frames, &ran);
        let waited: Vec<usize> = (0..frames.len()).filter(|&j| lat[j] != Some(0.0)).collect();
        assert!(waited.iter().all(|&j| (100..130).contains(&j)), "frames that waited: {waited:?}");
        assert!(lat.iter().flatten().all(|l| *l < 1000.0), "no frame waits a whole period: {lat:?}");
        // The step count follows the wall clock: one step per period over the run.
        assert!((ran.len() as i64 - frames.len() as i64).abs() <= 1, "{} steps for {} frames", ran.len(), frames.len());
    }

    #[test]
    fn slow_gloves_get_one_step_per_period_and_a_step_on_each_frame() {
        // 100 Hz glove, 1 kHz control, for 1 s.
        let frames: Vec<f64> = (0..100).map(|j| 10_000.0 * j as f64).collect();
        let (ran, _) = simulate(1000.0, &frames, &[], 999_999.0);
        assert!((ran.len() as i64 - 1000).abs() <= 1, "{} steps", ran.len());
        assert!(latencies(&frames, &ran).iter().all(|l| *l == Some(0.0)));
        for w in ran.windows(2) {
            let gap = w[1].at_us - w[0].at_us;
            assert!((500.0..=1500.0).contains(&gap), "steps {w:?}");
        }
    }

    #[test]
    fn a_stall_longer_than_ten_periods_skips_and_counts_the_missed_steps() {
        let frames: Vec<f64> = (0..300).map(|j| 1000.0 * j as f64).collect();
        let (ran, missed) = simulate(1000.0, &frames, &[(100_200.0, 150_200.0)], 299_000.0 + 100.0);
        // About 50 periods of the stall are skipped, not burst.
        assert!((49..=51).contains(&missed), "missed {missed}");
        let burst = ran.iter().filter(|r| r.at_us == 150_200.0).count();
        assert!(burst <= 2, "{burst} steps at the end of the stall");
        // Arrival planning resumes after the stall.
        let lat = latencies(&frames, &ran);
        assert!(lat[200..].iter().all(|l| *l == Some(0.0)), "{:?}", &lat[150..200]);
    }

    #[test]
    fn a_short_stall_is_caught_up() {
        let frames: Vec<f64> = (0..100).map(|j| 1000.0 * j as f64).collect();
        let (ran, missed) = simulate(1000.0, &frames, &[(20_200.0, 25_200.0)], 99_000.0 + 100.0);
        assert_eq!(missed, 0);
        assert!((ran.len() as i64 - 100).abs() <= 1, "{} steps", ran.len());
    }
}
