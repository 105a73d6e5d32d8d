//! The demo: the glove emulator, the bridge, the simulated robot and the recorder in one process, on one
//! embedded peer session (loopback, no router), then a summary.
//!
//! The session is an ordinary peer: other processes can join a running demo with `-e` to its listening locator
//! (printed at the start), e.g. a second `teleglove record`.

use std::{
    collections::HashMap,
    path::{Path, PathBuf},
    sync::{Arc, Mutex},
    time::Duration,
};

use teleglove_core::{
    finger::EqualAngleFinger,
    frame::{N_FINGERS, N_PHALANGES, TrackerPose},
    pipeline::Pipeline,
};
use teleglove_glove_emulator::{EmulatorConfig, GloveKind, GroundTruth, Scenario};
use teleglove_zenoh_bridge::zenoh::{Session, Wait, qos::CongestionControl};

use teleglove_zenoh_bridge::{
    bridge::{Bridge, BridgeConfig},
    controller::PipelineSettings,
    glove::{GlovePublisher, PublishConfig},
    keys::{OperatorHand, Pair, RobotArm},
    record::{RecordSummary, Recorder, RecorderConfig},
    robot::{RobotConfig, SimulatedRobot, command_collision_in, command_limits},
    stats::{Latencies, Percentiles},
    wire::{self, Body, Calibration, Command, ControlState, Counters, Kind, LatencyReport, Side},
};

use crate::{
    Error,
    emulated::{FrameData, emulated_stream},
    instrument::{StallProbe, StallSummary},
    plot::{self, Series},
};

/// The demo's settings.
#[derive(Debug, Clone)]
pub struct DemoConfig {
    /// Length of the glove stream, s.
    pub seconds: f64,
    pub scenario: Scenario,
    /// The emulated glove.
    pub glove: GloveKind,
    /// What its frames carry.
    pub data: FrameData,
    /// Glove and tracker rate, Hz.
    pub rate_hz: f64,
    pub seed: u64,
    /// The pipeline (robot model, control rate, ...).
    pub pipeline: PipelineSettings,
    /// Where the recording and the plot go.
    pub out_dir: PathBuf,
    /// Real-time priority of the bridge's clock thread (see [`BridgeConfig::realtime_priority`]).
    pub realtime_priority: Option<u8>,
    /// Put the arm's latched stop this long after the glove stream starts, s (`None`: no stop).
    pub stop_at_s: Option<f64>,
}

impl Default for DemoConfig {
    fn default() -> DemoConfig {
        DemoConfig {
            seconds: 10.0,
            scenario: Scenario::ReachGrasp,
            glove: GloveKind::Inertial,
            data: FrameData::Sensors,
            rate_hz: 100.0,
            seed: 0,
            pipeline: PipelineSettings::default(),
            out_dir: PathBuf::from("out/demo"),
            realtime_priority: Some(teleglove_zenoh_bridge::bridge::DEFAULT_REALTIME_PRIORITY),
            stop_at_s: None,
        }
    }
}

/// Tracking error of the commands against the emulator's ground truth.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct TrackingError {
    /// Commands compared.
    pub n: usize,
    /// Fingertip polar angle φ of the robot fingers against the operator's, mean over fingers: p50 and max, deg.
    pub phi_p50_deg: f64,
    pub phi_max_deg: f64,
    /// Robot tool position against the calibrated target of the operator's true hand pose: p50 and max, mm.
    pub hand_p50_mm: f64,
    pub hand_max_mm: f64,
}

/// What the demo measured.
#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct DemoSummary {
    pub glove_frames_sent: u64,
    pub poses_sent: u64,
    pub bridge: Counters,
    pub commands_received: u64,
    /// From a glove frame's publication to the first command reflecting it, received on the robot's key.
    pub latency: Percentiles,
    /// The bridge's latency per stage (its status's `latency`): glove sent -> received -> fused -> planned ->
    /// command put -> robot received, each cumulative, p50 and p99 over the bridge's window.
    pub stages: LatencyReport,
    pub tracking: TrackingError,
    pub limit_violations: u64,
    /// Commands the robot rejected by its own checks (and did not follow), with the first reason.
    pub commands_rejected: u64,
    pub first_rejection: Option<String>,
    /// Commands the robot received from a publisher other than its bridge's, or naming none (counted apart, see
    /// `teleglove_zenoh_bridge::robot`), and the first one's source.
    pub commands_second_source: u64,
    pub first_second_source: Option<String>,
    /// The smallest manipulability of the commands' arm configurations (dimensionless, see
    /// `teleglove_core::pipeline::Pipeline::manipulability`; `None` without a command).
    pub min_manipulability: Option<f64>,
    /// The monitor of the simulated robot's executed motion: breaches of the limits or of the collision margin
    /// (by the robot's own model), the first one, and the smallest collision distance of the executed motion and
    /// of the accepted commands, m (`None` without a guard).
    pub executed_breaches: u64,
    pub first_breach: Option<String>,
    pub executed_min_distance_m: Option<f64>,
    pub command_min_distance_m: Option<f64>,
    /// Glove frames the bridge did not receive, commands the robot did not receive, recorded gaps.
    pub lost_glove_frames: u64,
    pub lost_commands: u64,
    pub recorder_missing: u64,
    pub recording: RecordSummary,
    pub plot: PathBuf,
    pub locators: Vec<String>,
    /// How late the machine woke a 1 kHz probe thread during the run (same priority as the bridge's clock).
    pub machine: StallSummary,
    /// The latched stop (`--stop-at`), when one was put.
    pub stop: Option<StopReport>,
}

/// What the latched stop did, from the commands the robot's key carried.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct StopReport {
    /// Controller time of the first command after the stop was put, s.
    pub t_s: f64,
    /// From that command until every joint was at rest, ms (`None`: not at rest by the end).
    pub to_rest_ms: Option<f64>,
    /// Commands after the rest, all holding it.
    pub held_commands: u64,
    /// The largest joint motion after the rest, rad (0: held).
    pub moved_after_rest_rad: f64,
}

impl StopReport {
    /// The report of a stop put at wall clock `stop_ns` (ns since the epoch), from the commands received.
    fn of(received: &[(u64, Command)], stop_ns: u64) -> Option<StopReport> {
        let after: Vec<&Command> = received.iter().filter(|(ns, _)| *ns >= stop_ns).map(|(_, c)| c).collect();
        let first = after.first()?;
        let rest = after.iter().position(|c| c.velocities.iter().all(|v| *v == 0.0));
        let held = rest.map_or(&[][..], |i| &after[i..]);
        let moved = held
            .iter()
            .flat_map(|c| c.positions.iter().zip(&held[0].positions).map(|(a, b)| (a - b).abs()))
            .fold(0.0, f64::max);
        Some(StopReport {
            t_s: first.t,
            to_rest_ms: rest.map(|i| (after[i].t - first.t) * 1e3),
            held_commands: held.len() as u64,
            moved_after_rest_rad: moved,
        })
    }
}

impl std::fmt::Display for DemoSummary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let b = &self.bridge;
        writeln!(f, "teleglove demo summary (session listened on {})", self.locators.join(", "))?;
        writeln!(
            f,
            "  glove frames: {} sent, {} received by the bridge ({} rejected), {} tracker poses sent",
            self.glove_frames_sent, b.glove_frames, b.rejected, self.poses_sent
        )?;
        writeln!(
            f,
            "  joint commands: {} published, {} received by the robot; {} control periods without a command (bridge behind)",
            b.commands, self.commands_received, b.missed_periods
        )?;
        writeln!(f, "  glove-to-command latency: {}", self.latency)?;
        let l = &self.stages;
        writeln!(f, "  latency per stage, cumulative from glove sent (bridge window: {} frames):", l.window)?;
        for (name, stage) in l.stages() {
            writeln!(f, "    {:<15} {stage}", name.replace('_', " "))?;
        }
        writeln!(f, "    {:<15} {} (arrival to command put, every frame)", "in the bridge", l.in_bridge)?;
        if l.untrusted_sent > 0 {
            writeln!(f, "    {} frames with an implausible sent time left out of the stages", l.untrusted_sent)?;
        }
        let t = &self.tracking;
        writeln!(
            f,
            "  tracking error vs ground truth ({} commands): finger phi p50 {:.2} deg, max {:.2} deg; hand position p50 {:.1} mm, max {:.1} mm",
            t.n, t.phi_p50_deg, t.phi_max_deg, t.hand_p50_mm, t.hand_max_mm
        )?;
        writeln!(f, "  limit violations at the robot: {}", self.limit_violations)?;
        match &self.first_rejection {
            Some(why) => writeln!(f, "  commands rejected by the robot: {} (first: {why})", self.commands_rejected)?,
            None => writeln!(f, "  commands rejected by the robot: {}", self.commands_rejected)?,
        }
        if let Some(m) = self.min_manipulability {
            writeln!(f, "  smallest manipulability of the commands: {m:.3e} (0 at a singular arm configuration)")?;
        }
        match &self.first_second_source {
            Some(who) => {
                writeln!(f, "  commands from a second source: {} (first: {who})", self.commands_second_source)?
            }
            None => writeln!(f, "  commands from a second source: {}", self.commands_second_source)?,
        }
        let mm = |d: Option<f64>| d.map_or("no collision model".to_string(), |d| format!("{:.1} mm", d * 1e3));
        writeln!(
            f,
            "  executed motion: {} breaches of the limits or the collision margin{}; smallest collision distance {} \
             (commands {})",
            self.executed_breaches,
            self.first_breach.as_ref().map_or(String::new(), |why| format!(" (first: {why})")),
            mm(self.executed_min_distance_m),
            mm(self.command_min_distance_m)
        )?;
        writeln!(f, "  machine: {}", self.machine)?;
        if let Some(s) = &self.stop {
            let rest =
                s.to_rest_ms.map_or("not at rest by the end".to_owned(), |ms| format!("at rest after {ms:.0} ms"));
            writeln!(
                f,
                "  latched stop at t = {:.3} s: {rest}, then held for {} commands (moved {:.1e} rad)",
                s.t_s, s.held_commands, s.moved_after_rest_rad
            )?;
        }
        writeln!(
            f,
            "  messages lost: {} glove frames, {} commands, {} gaps in the recording; {} bad messages",
            self.lost_glove_frames, self.lost_commands, self.recorder_missing, b.bad_messages
        )?;
        writeln!(
            f,
            "  recording: {} ({} messages on {} keys)",
            self.recording.path.display(),
            self.recording.messages,
            self.recording.keys.len()
        )?;
        write!(f, "  plot: {}", self.plot.display())
    }
}

/// Runs the demo on `session` and returns its summary.
pub fn run(session: &Session, cfg: &DemoConfig) -> Result<DemoSummary, Error> {
    let locators: Vec<String> = session.info().locators().wait().iter().map(|l| l.to_string()).collect();
    tracing::info!("demo session listening on {} (other nodes may join with -e)", locators.join(", "));
    let pair = Pair { operator: OperatorHand::new("alice", "right")?, robot: RobotArm::new("paper", "arm")? };
    let emu_cfg = EmulatorConfig {
        seconds: cfg.seconds,
        rate_hz: cfg.rate_hz,
        ..EmulatorConfig::new(cfg.scenario, cfg.glove, cfg.seed)
    };
    let (samples, truth) = emulated_stream(emu_cfg, cfg.data)?;
    let pipeline_cfg = cfg.pipeline.config()?;
    let reference = Pipeline::new(pipeline_cfg.clone())?;
    let robot_model = pipeline_cfg.robot.clone();

    std::fs::create_dir_all(&cfg.out_dir).map_err(|source| Error::Io { path: cfg.out_dir.clone(), source })?;
    let recording = cfg.out_dir.join("session.mcap");
    let recorder = Recorder::start(session, RecorderConfig::new(&recording))?;
    let robot = SimulatedRobot::start(
        session,
        RobotConfig {
            arm: pair.robot.clone(),
            limits: command_limits(&robot_model),
            sim_rate_hz: 1000.0,
            state_rate_hz: 100.0,
            collision: if cfg.pipeline.guard {
                command_collision_in(&robot_model, cfg.pipeline.scene.as_ref())
            } else {
                None
            },
            start: None,
            ros2: None,
        },
    )?;
    let bridge_cfg = BridgeConfig {
        pairs: vec![pair.clone()],
        stale_after: Duration::from_secs_f64(cfg.pipeline.stale_after_s),
        realtime_priority: cfg.realtime_priority,
        ..BridgeConfig::default()
    };
    let factory = cfg.pipeline.clone().factory();
    let bridge = Bridge::start(session, bridge_cfg, &factory)?;

    // What the robot's key carries, as received: for latency and tracking error.
    let received: Arc<Mutex<Vec<(u64, Command)>>> = Arc::default();
    let commands = {
        let received = received.clone();
        session
            .declare_subscriber(pair.robot.command())
            .callback(move |sample| {
                let now = wire::now_ns();
                if let Ok(wire::Message { body: Body::Command(c), .. }) =
                    wire::decode_kind(&sample.payload().to_bytes(), Kind::Command)
                {
                    received.lock().unwrap_or_else(|e| e.into_inner()).push((now, c));
                }
            })
            .wait()?
    };
    // Give the declarations a moment to propagate before the first frame.
    std::thread::sleep(Duration::from_millis(300));

    let publisher = GlovePublisher::new(
        session,
        PublishConfig {
            source: pair.operator.clone(),
            side: Side::Left,
            calibration: Some(Calibration { seq: 0, hand_length: cfg.pipeline.hand_length_m, bend: Vec::new() }),
            real_time: true,
        },
    )?;
    tracing::info!(
        "demo: {} s of {} with the {} glove sending {:?} at {} Hz, control at {} Hz",
        cfg.seconds,
        cfg.scenario,
        cfg.glove,
        cfg.data,
        cfg.rate_hz,
        cfg.pipeline.control_rate_hz
    );
    let probe = StallProbe::start(cfg.realtime_priority);
    let stop_timer = cfg.stop_at_s.map(|at| stop_after(session.clone(), pair.robot.clone(), at));
    let sent = publisher.run(samples, || true)?;
    let machine = probe.stop();
    let stop_ns = stop_timer.and_then(|h| h.join().ok()).flatten();
    // Let the last commands and trajectory chunks through.
    std::thread::sleep(Duration::from_millis(300));
    let stages = bridge.latencies().into_iter().map(|(_, l)| l).next().unwrap_or_default();
    let counters = bridge.stop().into_iter().map(|(_, c)| c).next().unwrap_or_default();
    std::thread::sleep(Duration::from_millis(100));
    let robot_stats = robot.stop();
    drop(commands);
    drop(publisher);
    let recording_summary = recorder.stop()?;

    let received = std::mem::take(&mut *received.lock().unwrap_or_else(|e| e.into_inner()));
    let mut latency = Latencies::default();
    let mut last_glove = None;
    for (recv_ns, c) in &received {
        if c.state == ControlState::Tracking && last_glove != Some(c.glove_seq) && c.glove_sent_ns > 0 {
            latency.push(recv_ns.saturating_sub(c.glove_sent_ns));
        }
        last_glove = Some(c.glove_seq);
    }
    let tracking = tracking_error(&reference, &received, &truth);
    let plot = cfg.out_dir.join("demo.svg");
    let stop = stop_ns.and_then(|ns| StopReport::of(&received, ns));
    write_plot(&plot, &reference, &received, &truth, stop.map(|s| s.t_s))?;
    Ok(DemoSummary {
        glove_frames_sent: sent.frames,
        poses_sent: sent.poses,
        bridge: counters,
        commands_received: robot_stats.commands,
        latency: latency.percentiles(),
        stages,
        tracking,
        limit_violations: robot_stats.limit_violations,
        commands_rejected: robot_stats.rejected,
        first_rejection: robot_stats.first_rejection.clone(),
        commands_second_source: robot_stats.second_source,
        min_manipulability: {
            let (chain, n_arm) = (&reference.config().robot.arm, reference.n_arm_joints());
            let reach = teleglove_core::pipeline::robot_arm_length(&reference.config().robot);
            received
                .iter()
                .filter(|(_, c)| c.positions.len() >= n_arm)
                .map(|(_, c)| chain.manipulability(&c.positions[..n_arm], reach))
                .reduce(f64::min)
        },
        first_second_source: robot_stats.first_second_source.clone(),
        executed_breaches: robot_stats.executed_breaches,
        first_breach: robot_stats.first_breach.clone(),
        executed_min_distance_m: robot_stats.executed_min_distance_m,
        command_min_distance_m: robot_stats.min_distance_m,
        lost_glove_frames: sent.frames.saturating_sub(counters.glove_frames) + counters.glove_gaps,
        lost_commands: counters.commands.saturating_sub(robot_stats.commands),
        recorder_missing: recording_summary.missing,
        recording: recording_summary,
        plot,
        locators,
        machine,
        stop,
    })
}

/// Puts the arm's latched stop after `at_s` seconds, on a thread; returns when it was put (wall clock, ns).
fn stop_after(session: Session, arm: RobotArm, at_s: f64) -> std::thread::JoinHandle<Option<u64>> {
    std::thread::spawn(move || {
        std::thread::sleep(Duration::from_secs_f64(at_s.max(0.0)));
        let ns = wire::now_ns();
        let body = Body::Stop(wire::StopRequest { seq: 0, reset: false, by: "demo --stop-at".into() });
        let payload = wire::encode(&wire::Message { sent_ns: ns, body });
        match session.put(arm.stop(), payload).congestion_control(CongestionControl::Block).wait() {
            Ok(()) => Some(ns),
            Err(e) => {
                tracing::warn!("demo: cannot put the latched stop: {e}");
                None
            }
        }
    })
}

fn truth_pose(t: &GroundTruth) -> TrackerPose {
    TrackerPose { seq: t.seq, t: t.t, position: t.hand_position, orientation: t.hand_orientation }
}

/// φ of each robot finger for a command, rad.
fn robot_phi(reference: &Pipeline, c: &Command) -> Option<[f64; N_FINGERS]> {
    let n_arm = reference.n_arm_joints();
    let hand = &reference.config().robot.hand.model;
    let mut phi = [0.0; N_FINGERS];
    for (i, p) in phi.iter_mut().enumerate() {
        let theta = *c.positions.get(n_arm + i * N_PHALANGES)?;
        *p = EqualAngleFinger::new(&hand.fingers[i].lengths).ok()?.phi(theta);
    }
    Some(phi)
}

fn tracking_error(
    reference: &Pipeline,
    received: &[(u64, Command)],
    truth: &HashMap<u64, GroundTruth>,
) -> TrackingError {
    let chain = &reference.config().robot.arm;
    let n_arm = reference.n_arm_joints();
    let mut phi_err = Latencies::default();
    let mut hand_err = Latencies::default();
    for (_, c) in received.iter().filter(|(_, c)| c.state == ControlState::Tracking) {
        let Some(tr) = truth.get(&c.glove_seq) else { continue };
        if let Some(phi) = robot_phi(reference, c) {
            let mean = phi.iter().zip(&tr.phi).map(|(a, b)| (a - b).abs()).sum::<f64>() / N_FINGERS as f64;
            // Stored in the latency container as integer nano-degrees for its percentiles.
            phi_err.push((mean.to_degrees() * 1e6) as u64);
        }
        if let Some(target) = reference.target_pose(&truth_pose(tr)) {
            let tool = chain.fk(&c.positions[..n_arm]);
            let d = (tool.translation.vector - target.translation.vector).norm();
            hand_err.push((d * 1e3 * 1e6) as u64);
        }
    }
    // The containers hold value·1e6 and report in "µs" (value·1e3); scale back.
    let (p, h) = (phi_err.percentiles(), hand_err.percentiles());
    TrackingError {
        n: p.n.max(h.n),
        phi_p50_deg: p.p50_us / 1e3,
        phi_max_deg: p.max_us / 1e3,
        hand_p50_mm: h.p50_us / 1e3,
        hand_max_mm: h.max_us / 1e3,
    }
}

/// Writes an SVG plot: the arm joints commanded over time, and the index finger's φ (robot against truth).
fn write_plot(
    path: &Path,
    reference: &Pipeline,
    received: &[(u64, Command)],
    truth: &HashMap<u64, GroundTruth>,
    stop_t: Option<f64>,
) -> Result<(), Error> {
    let n_arm = reference.n_arm_joints();
    let names = reference.joint_names();
    let mut panels: Vec<(String, Vec<Series>)> = Vec::new();
    let mut arm: Vec<Series> = (0..n_arm)
        .map(|j| {
            let pts = received.iter().filter_map(|(_, c)| c.positions.get(j).map(|q| (c.t, *q))).collect();
            (names.get(j).cloned().unwrap_or_default(), pts)
        })
        .collect();
    if let Some(t) = stop_t {
        // The latched stop as a vertical line across the joints' range.
        let values = arm.iter().flat_map(|(_, pts)| pts.iter().map(|p| p.1));
        let (lo, hi) = values.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| (lo.min(v), hi.max(v)));
        if lo.is_finite() && hi.is_finite() {
            arm.push(("latched stop".into(), vec![(t, lo), (t, hi)]));
        }
    }
    panels.push(("arm joint commands (rad)".into(), arm));
    let mut robot = Vec::new();
    let mut human = Vec::new();
    for (_, c) in received {
        if let (Some(phi), Some(tr)) = (robot_phi(reference, c), truth.get(&c.glove_seq)) {
            robot.push((c.t, phi[1]));
            human.push((c.t, tr.phi[1]));
        }
    }
    panels.push(("index finger phi (rad)".into(), vec![("robot".into(), robot), ("operator (truth)".into(), human)]));
    plot::write_svg(path, &panels)
}
