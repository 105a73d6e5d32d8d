//! The bridge node: one control loop per operator/robot pair, between glove frames in and joint commands out.
//!
//! For every [`Pair`] the bridge subscribes to the operator's glove, pose and calibration keys, runs a
//! [`Controller`] (the core pipeline) and publishes, on the robot's keys:
//! - `command`: one joint command per control period (latest-value semantics: Drop, RealTime, express);
//! - `trajectory`: every row, in chunks (no loss: Block, Data, batched);
//! - `status`: on every state change and periodically (Block, InteractiveLow), also answered by a queryable;
//! - `config`: a queryable answering the pair's configuration as JSON;
//! - a liveliness token `teleglove/alive/bridge/<robot>/<arm>`.
//!
//! Timing: control step k is due at `T_k = t0 + k·period` and may run anywhere in `[T_k - period/2, T_k + period/2)`.
//! A glove frame arriving inside the window runs the step at once (so the command leaves right after the frame it
//! reflects), otherwise the step runs at the end of the window with what the pipeline has. `t0` is anchored to the
//! first glove frame, so a glove running at the control rate lands in the middle of each window. The step count
//! therefore follows the wall clock exactly and the command rate is the control rate.
//!
//! Watchdog: when no glove frame came for `stale_after`, the pair goes `Stale`, asks the controller for a smooth
//! stop, and says so in its status; the next frame resumes tracking. Bad payloads on any subscribed key are
//! counted (status `bad_messages`), logged at most once a second per key, and dropped.

use std::{
    sync::{
        Arc, Mutex,
        atomic::{AtomicBool, Ordering},
        mpsc::{Receiver, RecvTimeoutError, SyncSender, TrySendError},
    },
    thread::JoinHandle,
    time::{Duration, Instant},
};

use teleglove_core::{
    frame::{GloveFrame, TrackerPose},
    limits::JointLimits,
};
use zenoh::{
    Session, Wait,
    qos::{CongestionControl, Priority},
};

use crate::{
    Error,
    keys::Pair,
    stats::{RateLimited, SeqTracker},
    wire::{self, Body, Calibration, Command, ControlState, Counters, Kind, Message, StatusReport, Trajectory},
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

/// What the bridge runs for one pair: the core pipeline (see [`crate::bridge::pipeline_controller`]).
pub trait Controller: Send {
    /// The joints, in command order.
    fn joint_names(&self) -> Vec<String>;
    /// The limits of every joint, in command order.
    fn limits(&self) -> Vec<JointLimits>;
    /// The control period, s.
    fn period_s(&self) -> f64;
    /// Feeds one glove frame; an error means the frame was refused.
    fn push_glove(&mut self, frame: &GloveFrame) -> Result<(), String>;
    /// Feeds one tracker pose; an error means the pose was refused.
    fn push_pose(&mut self, pose: &TrackerPose) -> Result<(), String>;
    /// Asks for a smooth stop (the glove went stale); new input resumes tracking.
    fn stop(&mut self);
    /// Advances one control period.
    fn step(&mut self) -> Row;
}

/// Makes the controller of a pair.
pub type ControllerFactory = dyn Fn(&Pair) -> Result<Box<dyn Controller>, Error> + Send + Sync;

/// The bridge's settings.
#[derive(Debug, Clone)]
pub struct BridgeConfig {
    /// The operator/robot pairs, one control loop each.
    pub pairs: Vec<Pair>,
    /// A pair goes stale when no glove frame came for this long.
    pub stale_after: Duration,
    /// How often the status is published when nothing changes.
    pub status_period: Duration,
    /// Rows per trajectory chunk.
    pub trajectory_rows: usize,
    /// Capacity of each pair's input queue (frames waiting for the control loop).
    pub queue: usize,
    /// Also publish every joint command as ROS 2 messages (see [`crate::ros2`]).
    pub ros2: Option<crate::ros2::Ros2Profile>,
}

impl Default for BridgeConfig {
    fn default() -> BridgeConfig {
        BridgeConfig {
            pairs: Vec::new(),
            stale_after: Duration::from_millis(250),
            status_period: Duration::from_secs(1),
            trajectory_rows: 50,
            queue: 4096,
            ros2: None,
        }
    }
}

// A glove frame is moved once per sample; boxing it would cost an allocation for nothing.
#[allow(clippy::large_enum_variant)]
enum Input {
    Glove { frame: GloveFrame, sent_ns: u64 },
    Pose(TrackerPose),
}

/// State shared between a pair's subscriber callbacks, its control thread and its queryables.
#[derive(Debug, Default)]
struct Shared {
    counters: Counters,
    state: ControlState,
    message: String,
    calibration: Option<Calibration>,
    status_seq: u64,
    t: f64,
}

/// A running bridge. Dropping it without [`Bridge::stop`] leaves the threads to end with the session.
#[derive(Debug)]
pub struct Bridge {
    stop: Arc<AtomicBool>,
    pairs: Vec<RunningPair>,
}

#[derive(Debug)]
struct RunningPair {
    pair: Pair,
    shared: Arc<Mutex<Shared>>,
    thread: Option<JoinHandle<()>>,
}

impl Bridge {
    /// Declares everything for every pair and starts the control loops.
    pub fn start(session: &Session, cfg: BridgeConfig, factory: &ControllerFactory) -> Result<Bridge, Error> {
        if cfg.pairs.is_empty() {
            return Err(Error::Config("the bridge needs at least one operator/robot pair".into()));
        }
        let stop = Arc::new(AtomicBool::new(false));
        let mut pairs = Vec::new();
        for pair in &cfg.pairs {
            let controller = factory(pair)?;
            pairs.push(start_pair(session, &cfg, pair.clone(), controller, stop.clone())?);
        }
        Ok(Bridge { stop, pairs })
    }

    /// The counters of every pair.
    pub fn counters(&self) -> Vec<(Pair, Counters)> {
        self.pairs.iter().map(|p| (p.pair.clone(), lock(&p.shared).counters)).collect()
    }

    /// The current state of every pair.
    pub fn states(&self) -> Vec<(Pair, ControlState)> {
        self.pairs.iter().map(|p| (p.pair.clone(), lock(&p.shared).state)).collect()
    }

    /// Stops the control loops (publishing a last status) and waits for them.
    pub fn stop(mut self) -> Vec<(Pair, Counters)> {
        self.stop.store(true, Ordering::SeqCst);
        for p in &mut self.pairs {
            if let Some(t) = p.thread.take() {
                let _ = t.join();
            }
        }
        self.counters()
    }
}

fn lock(shared: &Mutex<Shared>) -> std::sync::MutexGuard<'_, Shared> {
    // A panicking control thread must not take the queryables down with it.
    shared.lock().unwrap_or_else(|e| e.into_inner())
}

fn start_pair(
    session: &Session,
    cfg: &BridgeConfig,
    pair: Pair,
    controller: Box<dyn Controller>,
    stop: Arc<AtomicBool>,
) -> Result<RunningPair, Error> {
    let shared = Arc::new(Mutex::new(Shared { message: "waiting for the glove".into(), ..Shared::default() }));
    let (tx, rx) = std::sync::mpsc::sync_channel::<Input>(cfg.queue);
    let node = format!("bridge/{pair}");

    // Joint commands: only the newest matters to a position-controlled robot, and a late command is worse than
    // none, so they may be dropped under congestion rather than block the control loop; RealTime and express
    // (no batching) keep them ahead of everything else and off the batching timer.
    let command = session
        .declare_publisher(pair.robot.command())
        .congestion_control(CongestionControl::Drop)
        .priority(Priority::RealTime)
        .express(true)
        .wait()?;
    // Trajectory chunks are the record of what was commanded: they must not be lost, so they block (bounded by
    // zenoh's wait_before_close) and travel at a lower priority, batched.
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

    let mut subscribers = Vec::new();
    for (key, kind) in [
        (pair.operator.glove(), Kind::Glove),
        (pair.operator.pose(), Kind::Pose),
        (pair.operator.calibration(), Kind::Calibration),
    ] {
        let tx: SyncSender<Input> = tx.clone();
        let shared = shared.clone();
        let mut log = RateLimited::new(Duration::from_secs(1));
        let key_name = key.clone();
        let sub = session
            .declare_subscriber(key)
            .callback_mut(move |sample| {
                let payload = sample.payload().to_bytes();
                let input = match wire::decode_kind(&payload, kind) {
                    Ok(Message { sent_ns, body: Body::Glove { frame, .. } }) => Some(Input::Glove { frame, sent_ns }),
                    Ok(Message { body: Body::Pose(p), .. }) => Some(Input::Pose(p)),
                    Ok(Message { body: Body::Calibration(c), .. }) => {
                        lock(&shared).calibration = Some(c);
                        None
                    }
                    Ok(_) => None,
                    Err(e) => {
                        lock(&shared).counters.bad_messages += 1;
                        log.log(|held| {
                            tracing::warn!(key = %key_name, len = payload.len(), held_back = held, "dropped a bad message: {e}")
                        });
                        None
                    }
                };
                if let Some(input) = input
                    && let Err(TrySendError::Full(_)) = tx.try_send(input)
                {
                    lock(&shared).counters.rejected += 1;
                    log.log(|held| tracing::warn!(key = %key_name, held_back = held, "control loop queue full: frame dropped"));
                }
            })
            .wait()?;
        subscribers.push(sub);
    }

    let status_queryable = {
        let shared = shared.clone();
        let node = node.clone();
        session
            .declare_queryable(pair.robot.status())
            .callback(move |query| {
                let payload = status_payload(&node, &lock(&shared));
                if let Err(e) = query.reply(query.key_expr().clone(), payload).wait() {
                    tracing::debug!("status query reply failed: {e}");
                }
            })
            .wait()?
    };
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
    let config_queryable = {
        let shared = shared.clone();
        session
            .declare_queryable(pair.robot.config())
            .callback(move |query| {
                let mut cfg = config_json.clone();
                if let Some(c) = &lock(&shared).calibration {
                    cfg["calibration"] =
                        serde_json::json!({ "seq": c.seq, "hand_length_m": c.hand_length, "bend": c.bend });
                }
                if let Err(e) = query.reply(query.key_expr().clone(), cfg.to_string()).wait() {
                    tracing::debug!("config query reply failed: {e}");
                }
            })
            .wait()?
    };
    let token = session.liveliness().declare_token(pair.robot.bridge_alive()).wait()?;
    let ros2 = match &cfg.ros2 {
        Some(profile) => Some(crate::ros2::PairSink::new(
            session,
            profile,
            &pair,
            cfg.pairs.len() > 1,
            controller.joint_names(),
            controller.period_s(),
        )?),
        None => None,
    };

    let loop_state = ControlLoop {
        node,
        controller,
        rx,
        shared: shared.clone(),
        command,
        trajectory,
        status,
        ros2,
        cfg: cfg.clone(),
        stop,
        chunk: Trajectory::default(),
        chunk_seq: 0,
        command_seq: 0,
        glove_seq: SeqTracker::default(),
        latest_glove: (0, 0),
    };
    let thread = std::thread::Builder::new()
        .name(format!("bridge {pair}"))
        .spawn(move || {
            // The declarations live as long as the loop: undeclared when it ends.
            let _keep = (subscribers, status_queryable, config_queryable, token);
            loop_state.run();
        })
        .map_err(|e| Error::Config(format!("cannot start the control thread: {e}")))?;
    Ok(RunningPair { pair, shared, thread: Some(thread) })
}

fn status_payload(node: &str, s: &Shared) -> Vec<u8> {
    wire::encode(&Message {
        sent_ns: wire::now_ns(),
        body: Body::Status(StatusReport {
            seq: s.status_seq,
            t: s.t,
            node: node.to_owned(),
            state: s.state,
            message: s.message.clone(),
            counters: s.counters,
        }),
    })
}

struct ControlLoop {
    node: String,
    controller: Box<dyn Controller>,
    rx: Receiver<Input>,
    shared: Arc<Mutex<Shared>>,
    command: zenoh::pubsub::Publisher<'static>,
    trajectory: zenoh::pubsub::Publisher<'static>,
    status: zenoh::pubsub::Publisher<'static>,
    ros2: Option<crate::ros2::PairSink>,
    cfg: BridgeConfig,
    stop: Arc<AtomicBool>,
    chunk: Trajectory,
    chunk_seq: u64,
    command_seq: u64,
    glove_seq: SeqTracker,
    /// Sequence number and `sent_ns` of the newest glove frame pushed.
    latest_glove: (u64, u64),
}

impl ControlLoop {
    fn run(mut self) {
        let period = Duration::from_secs_f64(self.controller.period_s());
        let half = period / 2;
        let mut t0 = Instant::now();
        let mut k: u32 = 0;
        let mut anchored = false;
        let mut pending = false;
        let mut last_glove = Instant::now();
        let mut last_status = Instant::now();
        let mut state = ControlState::Waiting;
        let mut overrun_log = RateLimited::new(Duration::from_secs(1));
        self.publish_status(ControlState::Waiting, "waiting for the glove".into());
        while !self.stop.load(Ordering::Relaxed) {
            let due = t0 + period * k;
            let (start, end) = (due.checked_sub(half).unwrap_or(due), due + half);
            let now = Instant::now();
            if now > end + period * 10 {
                // The loop fell far behind (the machine stalled): skip the missed steps instead of bursting them.
                let late_ms = (now - end).as_secs_f64() * 1e3;
                overrun_log
                    .log(|held| tracing::warn!(node = %self.node, late_ms, held_back = held, "control loop overrun"));
                t0 = now;
                k = 0;
                continue;
            }
            let step_now = if now >= start && pending {
                true
            } else {
                let wait_until = if now < start { start } else { end };
                match self.rx.recv_timeout(wait_until.saturating_duration_since(now)) {
                    Ok(Input::Glove { frame, sent_ns }) => {
                        let gap = self.glove_seq.observe(frame.seq);
                        let result = self.controller.push_glove(&frame);
                        let mut s = lock(&self.shared);
                        s.counters.glove_frames += 1;
                        s.counters.glove_gaps += gap;
                        match result {
                            Ok(()) => {
                                self.latest_glove = (frame.seq, sent_ns);
                                last_glove = Instant::now();
                                pending = true;
                                if !anchored {
                                    // Anchor the schedule on the first frame: its window is centred on it.
                                    anchored = true;
                                    t0 = last_glove;
                                    k = 0;
                                }
                            }
                            Err(e) => {
                                s.counters.rejected += 1;
                                drop(s);
                                tracing::debug!(node = %self.node, seq = frame.seq, "glove frame refused: {e}");
                            }
                        }
                        Instant::now() >= start && pending
                    }
                    Ok(Input::Pose(pose)) => {
                        let result = self.controller.push_pose(&pose);
                        let mut s = lock(&self.shared);
                        s.counters.poses += 1;
                        if let Err(e) = result {
                            s.counters.rejected += 1;
                            drop(s);
                            tracing::debug!(node = %self.node, seq = pose.seq, "pose refused: {e}");
                        }
                        false
                    }
                    Err(RecvTimeoutError::Timeout) => Instant::now() >= end,
                    Err(RecvTimeoutError::Disconnected) => break,
                }
            };
            // The watchdog.
            let new_state = if !anchored {
                ControlState::Waiting
            } else if last_glove.elapsed() > self.cfg.stale_after {
                ControlState::Stale
            } else {
                ControlState::Tracking
            };
            if new_state != state {
                let message = match new_state {
                    ControlState::Stale => {
                        self.controller.stop();
                        lock(&self.shared).counters.stale_events += 1;
                        tracing::warn!(node = %self.node, "glove stale for {:?}: smooth stop", self.cfg.stale_after);
                        format!("no glove frame for {} ms: smooth stop", self.cfg.stale_after.as_millis())
                    }
                    ControlState::Tracking => {
                        tracing::info!(node = %self.node, "tracking the operator");
                        "tracking".to_owned()
                    }
                    other => format!("{other:?}"),
                };
                state = new_state;
                self.publish_status(state, message);
                last_status = Instant::now();
            }
            if step_now {
                if anchored {
                    self.step(state);
                }
                pending = false;
                k += 1;
            }
            if last_status.elapsed() >= self.cfg.status_period {
                let message = lock(&self.shared).message.clone();
                self.publish_status(state, message);
                last_status = Instant::now();
            }
        }
        self.flush_chunk();
        let message = lock(&self.shared).message.clone();
        self.publish_status(state, format!("{message} (bridge stopped)"));
    }

    fn step(&mut self, state: ControlState) {
        let row = self.controller.step();
        let n = self.controller.joint_names().len();
        let sane = row.pos.len() == n
            && row.vel.len() == n
            && row.acc.len() == n
            && row.pos.iter().chain(&row.vel).chain(&row.acc).all(|v| v.is_finite())
            && row.t.is_finite();
        if !sane {
            // Never let a malformed or non-finite row reach the robot: hold it back and report a fault.
            let mut s = lock(&self.shared);
            s.counters.rejected += 1;
            s.state = ControlState::Fault;
            s.message = "the controller produced a non-finite or malformed row; command withheld".into();
            return;
        }
        let cmd = Command {
            seq: self.command_seq,
            t: row.t,
            positions: row.pos.clone(),
            velocities: row.vel.clone(),
            accelerations: row.acc.clone(),
            state,
            glove_seq: self.latest_glove.0,
            glove_sent_ns: self.latest_glove.1,
        };
        self.command_seq += 1;
        let payload = wire::encode(&Message { sent_ns: wire::now_ns(), body: Body::Command(cmd) });
        if let Err(e) = self.command.put(payload).wait() {
            tracing::warn!(node = %self.node, "command put failed: {e}");
        }
        if let Some(ros2) = &mut self.ros2 {
            ros2.publish(&row.pos, &row.vel, &row.acc);
        }
        {
            let mut s = lock(&self.shared);
            s.counters.commands += 1;
            s.t = row.t;
        }
        if self.chunk.positions.is_empty() {
            self.chunk.t0 = row.t;
            self.chunk.dt = self.controller.period_s();
            self.chunk.n_joints = n as u32;
        }
        self.chunk.positions.extend_from_slice(&row.pos);
        self.chunk.velocities.extend_from_slice(&row.vel);
        self.chunk.accelerations.extend_from_slice(&row.acc);
        if self.chunk.positions.len() >= n * self.cfg.trajectory_rows.max(1) {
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
        if let Err(e) = self.trajectory.put(payload).wait() {
            tracing::warn!(node = %self.node, "trajectory put failed: {e}");
        }
    }

    fn publish_status(&mut self, state: ControlState, message: String) {
        let payload = {
            let mut s = lock(&self.shared);
            if s.state != ControlState::Fault || state != ControlState::Tracking {
                s.state = state;
                s.message = message;
            }
            s.status_seq += 1;
            status_payload(&self.node, &s)
        };
        if let Err(e) = self.status.put(payload).wait() {
            tracing::warn!(node = %self.node, "status put failed: {e}");
        }
    }
}
