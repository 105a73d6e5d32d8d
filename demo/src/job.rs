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

use teleglove_core::robot_source::RobotSource;
use teleglove_core::{
    finger::EqualAngleFinger,
    frame::{N_FINGERS, N_PHALANGES, TrackerPose},
    pipeline::Pipeline,
};
use teleglove_glove_emulator::{EmulatorConfig, GloveKind, GroundTruth, Scenario, Side as EmuSide};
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
    /// One hand on one arm, or both hands on the two arms of a body (`pipeline.robot` names the body preset).
    pub hands: DemoHands,
}

/// Which hands the demo's operator uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum DemoHands {
    /// One glove (`alice/right`, the scenario as written) driving `paper/arm` (or the robot of `pipeline.robot`).
    #[default]
    One,
    /// Two gloves, `alice/left` and `alice/right` (the right playing its side of the scenario), driving the left
    /// and right arm of the body preset `pipeline.robot` (`ar601`: keys `ar601/left`, `ar601/right`).
    Both,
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
            hands: DemoHands::One,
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

/// What the demo measured on one arm (its glove, its bridge pair, its robot).
#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct ArmReport {
    /// `<operator>/<hand>=<robot>/<arm>`.
    pub pair: String,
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
    /// Glove frames the bridge did not receive, commands the robot did not receive.
    pub lost_glove_frames: u64,
    pub lost_commands: u64,
    /// The latched stop (`--stop-at`), when one was put.
    pub stop: Option<StopReport>,
}

/// What the demo measured. The top-level figures cover every arm (sums of counts, the worst of the errors and
/// distances, the first arm's latency stages); with two hands `arms` holds each arm's own and `between_arms` the
/// distance between the two.
#[derive(Debug, Clone, Default, serde::Serialize)]
pub struct DemoSummary {
    pub glove_frames_sent: u64,
    pub poses_sent: u64,
    pub bridge: Counters,
    pub commands_received: u64,
    /// From a glove frame's publication to the first command reflecting it, received on the robot's key (the
    /// first arm's; each arm's in `arms`).
    pub latency: Percentiles,
    /// The bridge's latency per stage (its status's `latency`): glove sent -> received -> fused -> planned ->
    /// command put -> robot received, each cumulative, p50 and p99 over the bridge's window (the first arm's).
    pub stages: LatencyReport,
    /// The tracking error (the largest of the arms').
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
    /// The latched stop (`--stop-at`), when one was put (the first arm's).
    pub stop: Option<StopReport>,
    /// Every arm's own figures.
    pub arms: Vec<ArmReport>,
    /// Two arms of one body: the distance between them (`None` with one arm).
    pub between_arms: Option<BetweenArms>,
}

impl DemoSummary {
    /// The summary of the arms' reports.
    fn of(
        arms: Vec<ArmReport>,
        between_arms: Option<BetweenArms>,
        recording: RecordSummary,
        plot: PathBuf,
        locators: Vec<String>,
        machine: StallSummary,
    ) -> DemoSummary {
        let sum = |f: &dyn Fn(&ArmReport) -> u64| arms.iter().map(f).sum::<u64>();
        let min_of = |f: &dyn Fn(&ArmReport) -> Option<f64>| arms.iter().filter_map(f).reduce(f64::min);
        let first = arms.first().cloned().unwrap_or_default();
        let mut bridge = Counters::default();
        for a in &arms {
            let b = &a.bridge;
            bridge.glove_frames += b.glove_frames;
            bridge.poses += b.poses;
            bridge.commands += b.commands;
            bridge.glove_gaps += b.glove_gaps;
            bridge.bad_messages += b.bad_messages;
            bridge.stale_events += b.stale_events;
            bridge.rejected += b.rejected;
            bridge.missed_periods = bridge.missed_periods.max(b.missed_periods);
        }
        let tracking = arms.iter().map(|a| a.tracking).fold(TrackingError::default(), |w, t| TrackingError {
            n: w.n + t.n,
            phi_p50_deg: w.phi_p50_deg.max(t.phi_p50_deg),
            phi_max_deg: w.phi_max_deg.max(t.phi_max_deg),
            hand_p50_mm: w.hand_p50_mm.max(t.hand_p50_mm),
            hand_max_mm: w.hand_max_mm.max(t.hand_max_mm),
        });
        DemoSummary {
            glove_frames_sent: sum(&|a| a.glove_frames_sent),
            poses_sent: sum(&|a| a.poses_sent),
            bridge,
            commands_received: sum(&|a| a.commands_received),
            latency: first.latency,
            stages: first.stages,
            tracking,
            limit_violations: sum(&|a| a.limit_violations),
            commands_rejected: sum(&|a| a.commands_rejected),
            first_rejection: arms.iter().find_map(|a| a.first_rejection.clone()),
            commands_second_source: sum(&|a| a.commands_second_source),
            first_second_source: arms.iter().find_map(|a| a.first_second_source.clone()),
            min_manipulability: min_of(&|a| a.min_manipulability),
            executed_breaches: sum(&|a| a.executed_breaches),
            first_breach: arms.iter().find_map(|a| a.first_breach.clone()),
            executed_min_distance_m: min_of(&|a| a.executed_min_distance_m),
            command_min_distance_m: min_of(&|a| a.command_min_distance_m),
            lost_glove_frames: sum(&|a| a.lost_glove_frames),
            lost_commands: sum(&|a| a.lost_commands),
            recorder_missing: recording.missing,
            recording,
            plot,
            locators,
            machine,
            stop: first.stop,
            arms,
            between_arms,
        }
    }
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

/// Writes one arm's lines of the summary, each line starting with `indent`.
fn write_arm(
    f: &mut std::fmt::Formatter<'_>,
    indent: &str,
    r: &ArmReport,
    recorder_missing: Option<u64>,
) -> std::fmt::Result {
    let b = &r.bridge;
    writeln!(
        f,
        "{indent}glove frames: {} sent, {} received by the bridge ({} rejected), {} tracker poses sent",
        r.glove_frames_sent, b.glove_frames, b.rejected, r.poses_sent
    )?;
    writeln!(
        f,
        "{indent}joint commands: {} published, {} received by the robot; {} control periods without a command (bridge behind)",
        b.commands, r.commands_received, b.missed_periods
    )?;
    writeln!(f, "{indent}glove-to-command latency: {}", r.latency)?;
    let l = &r.stages;
    writeln!(f, "{indent}latency per stage, cumulative from glove sent (bridge window: {} frames):", l.window)?;
    for (name, stage) in l.stages() {
        writeln!(f, "{indent}  {:<15} {stage}", name.replace('_', " "))?;
    }
    writeln!(f, "{indent}  {:<15} {} (arrival to command put, every frame)", "in the bridge", l.in_bridge)?;
    if l.untrusted_sent > 0 {
        writeln!(f, "{indent}  {} frames with an implausible sent time left out of the stages", l.untrusted_sent)?;
    }
    let t = &r.tracking;
    writeln!(
        f,
        "{indent}tracking error vs ground truth ({} commands): finger phi p50 {:.2} deg, max {:.2} deg; hand position p50 {:.1} mm, max {:.1} mm",
        t.n, t.phi_p50_deg, t.phi_max_deg, t.hand_p50_mm, t.hand_max_mm
    )?;
    writeln!(f, "{indent}limit violations at the robot: {}", r.limit_violations)?;
    match &r.first_rejection {
        Some(why) => writeln!(f, "{indent}commands rejected by the robot: {} (first: {why})", r.commands_rejected)?,
        None => writeln!(f, "{indent}commands rejected by the robot: {}", r.commands_rejected)?,
    }
    if let Some(m) = r.min_manipulability {
        writeln!(f, "{indent}smallest manipulability of the commands: {m:.3e} (0 at a singular arm configuration)")?;
    }
    match &r.first_second_source {
        Some(who) => writeln!(f, "{indent}commands from a second source: {} (first: {who})", r.commands_second_source)?,
        None => writeln!(f, "{indent}commands from a second source: {}", r.commands_second_source)?,
    }
    let mm = |d: Option<f64>| d.map_or("no collision model".to_string(), |d| format!("{:.1} mm", d * 1e3));
    writeln!(
        f,
        "{indent}executed motion: {} breaches of the limits or the collision margin{}; smallest collision distance {} \
         (commands {})",
        r.executed_breaches,
        r.first_breach.as_ref().map_or(String::new(), |why| format!(" (first: {why})")),
        mm(r.executed_min_distance_m),
        mm(r.command_min_distance_m)
    )?;
    if let Some(s) = &r.stop {
        let rest = s.to_rest_ms.map_or("not at rest by the end".to_owned(), |ms| format!("at rest after {ms:.0} ms"));
        writeln!(
            f,
            "{indent}latched stop at t = {:.3} s: {rest}, then held for {} commands (moved {:.1e} rad)",
            s.t_s, s.held_commands, s.moved_after_rest_rad
        )?;
    }
    match recorder_missing {
        Some(gaps) => writeln!(
            f,
            "{indent}messages lost: {} glove frames, {} commands, {gaps} gaps in the recording; {} bad messages",
            r.lost_glove_frames, r.lost_commands, b.bad_messages
        ),
        None => writeln!(
            f,
            "{indent}messages lost: {} glove frames, {} commands; {} bad messages",
            r.lost_glove_frames, r.lost_commands, b.bad_messages
        ),
    }
}

impl std::fmt::Display for DemoSummary {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        writeln!(f, "teleglove demo summary (session listened on {})", self.locators.join(", "))?;
        let machine = |f: &mut std::fmt::Formatter<'_>| writeln!(f, "  machine: {}", self.machine);
        match &self.arms[..] {
            [one] => {
                write_arm(f, "  ", one, Some(self.recorder_missing))?;
                machine(f)?;
            }
            arms => {
                for a in arms {
                    writeln!(f, "  arm {}:", a.pair)?;
                    write_arm(f, "    ", a, None)?;
                }
                if let Some(d) = &self.between_arms {
                    writeln!(
                        f,
                        "  between the arms ({} instants, each arm's command against the other's newest): smallest \
                         distance {:.1} mm, {} under the margin ({:.0} mm)",
                        d.n,
                        d.min_distance_m * 1e3,
                        d.under_margin,
                        d.margin_m * 1e3
                    )?;
                }
                machine(f)?;
                writeln!(
                    f,
                    "  messages lost, all arms: {} glove frames, {} commands, {} gaps in the recording; {} bad messages",
                    self.lost_glove_frames, self.lost_commands, self.recorder_missing, self.bridge.bad_messages
                )?;
            }
        }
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

/// One arm of the demo: the operator's hand driving it, and everything measured on its keys.
struct DemoArm {
    pair: Pair,
    /// The emulated hand's side (the glove's `side` on the wire too).
    side: EmuSide,
    settings: PipelineSettings,
    reference: Pipeline,
    samples: Vec<teleglove_zenoh_bridge::glove::GloveSample>,
    truth: HashMap<u64, GroundTruth>,
}

/// The arms of the demo: one (the operator's right-hand key on `paper/arm`, the scenario as written) or, with
/// [`DemoHands::Both`], the left and right hand on the body's left and right arm.
fn demo_arms(cfg: &DemoConfig) -> Result<Vec<DemoArm>, Error> {
    let hands: Vec<(OperatorHand, EmuSide, RobotArm, PipelineSettings)> = match cfg.hands {
        DemoHands::One => vec![(
            OperatorHand::new("alice", "right")?,
            EmuSide::Left,
            RobotArm::new("paper", "arm")?,
            cfg.pipeline.clone(),
        )],
        DemoHands::Both => {
            let body = body_name(&cfg.pipeline.robot)?;
            [EmuSide::Left, EmuSide::Right]
                .into_iter()
                .map(|side| {
                    let settings = PipelineSettings {
                        robot: RobotSource::Preset(format!("{body}/{}", side.name())),
                        ..cfg.pipeline.clone()
                    };
                    Ok((OperatorHand::new("alice", side.name())?, side, RobotArm::new(&body, side.name())?, settings))
                })
                .collect::<Result<_, Error>>()?
        }
    };
    // The pipelines as the bridge starts them (the references of the tracking error): two arms of one body in one
    // shared world, with one shared calibration.
    let references: Vec<Pipeline> = match cfg.hands {
        DemoHands::One => vec![Pipeline::new(cfg.pipeline.config()?)?],
        DemoHands::Both => {
            let body = teleglove_zenoh_bridge::world::body_arm(&hands[0].3.robot)
                .map(|(b, _, _)| b)
                .ok_or_else(|| Error::Config(format!("{:?} is no arm of a body preset", hands[0].3.robot)))?;
            let bi = teleglove_zenoh_bridge::world::shared_pipelines(&body, [&hands[0].3, &hands[1].3])?;
            vec![bi.arm(0).clone(), bi.arm(1).clone()]
        }
    };
    hands
        .into_iter()
        .zip(references)
        .map(|((operator, side, robot, settings), reference)| {
            let emu_cfg = EmulatorConfig {
                seconds: cfg.seconds,
                rate_hz: cfg.rate_hz,
                side,
                ..EmulatorConfig::new(cfg.scenario, cfg.glove, cfg.seed)
            };
            let (samples, truth) = emulated_stream(emu_cfg, cfg.data)?;
            Ok(DemoArm { pair: Pair { operator, robot }, side, settings, reference, samples, truth })
        })
        .collect()
}

/// The body preset a two-handed demo runs on (`--model ar601`): its arms are `<body>/left` and `<body>/right`.
fn body_name(robot: &RobotSource) -> Result<String, Error> {
    match robot {
        RobotSource::Preset(name) => Ok(name.clone()),
        other => Err(Error::Config(format!("two hands need a body preset with a left and a right arm, not {other:?}"))),
    }
}

/// Runs the demo on `session` and returns its summary.
pub fn run(session: &Session, cfg: &DemoConfig) -> Result<DemoSummary, Error> {
    let locators: Vec<String> = session.info().locators().wait().iter().map(|l| l.to_string()).collect();
    tracing::info!("demo session listening on {} (other nodes may join with -e)", locators.join(", "));
    let arms = demo_arms(cfg)?;

    std::fs::create_dir_all(&cfg.out_dir).map_err(|source| Error::Io { path: cfg.out_dir.clone(), source })?;
    let recording = cfg.out_dir.join("session.mcap");
    let recorder = Recorder::start(session, recorder_config(&recording, cfg))?;
    let robots = arms
        .iter()
        .map(|arm| {
            let model = &arm.reference.config().robot;
            SimulatedRobot::start(
                session,
                RobotConfig {
                    arm: arm.pair.robot.clone(),
                    limits: command_limits(model),
                    sim_rate_hz: 1000.0,
                    state_rate_hz: 100.0,
                    collision: if cfg.pipeline.guard {
                        command_collision_in(model, cfg.pipeline.scene.as_ref())
                    } else {
                        None
                    },
                    start: None,
                    ros2: None,
                },
            )
        })
        .collect::<Result<Vec<_>, _>>()?;
    let bridge_cfg = BridgeConfig {
        pairs: arms.iter().map(|a| a.pair.clone()).collect(),
        stale_after: Duration::from_secs_f64(cfg.pipeline.stale_after_s),
        realtime_priority: cfg.realtime_priority,
        ..BridgeConfig::default()
    };
    let factory = teleglove_zenoh_bridge::world::pair_factory(
        arms.iter().map(|a| (a.pair.clone(), a.settings.clone())).collect(),
    );
    let bridge = Bridge::start(session, bridge_cfg, &factory)?;

    // What each robot's key carries, as received: for latency, tracking error and the distance between the arms.
    let received: Vec<Arc<Mutex<Received>>> = arms.iter().map(|_| Arc::default()).collect();
    let mut subscribers = Vec::new();
    for (arm, received) in arms.iter().zip(&received) {
        let received = received.clone();
        subscribers.push(
            session
                .declare_subscriber(arm.pair.robot.command())
                .callback(move |sample| {
                    let now = wire::now_ns();
                    if let Ok(wire::Message { body: Body::Command(c), .. }) =
                        wire::decode_kind(&sample.payload().to_bytes(), Kind::Command)
                    {
                        received.lock().unwrap_or_else(|e| e.into_inner()).push((now, c));
                    }
                })
                .wait()?,
        );
    }
    // Give the declarations a moment to propagate before the first frame.
    std::thread::sleep(Duration::from_millis(300));

    let publishers = arms
        .iter()
        .map(|arm| {
            GlovePublisher::new(
                session,
                PublishConfig {
                    source: arm.pair.operator.clone(),
                    side: match arm.side {
                        EmuSide::Left => Side::Left,
                        EmuSide::Right => Side::Right,
                    },
                    calibration: Some(Calibration {
                        seq: 0,
                        hand_length: cfg.pipeline.hand_length_m,
                        bend: Vec::new(),
                    }),
                    real_time: true,
                },
            )
        })
        .collect::<Result<Vec<_>, _>>()?;
    tracing::info!(
        "demo: {} s of {} with {} {} glove(s) sending {:?} at {} Hz, control at {} Hz",
        cfg.seconds,
        cfg.scenario,
        arms.len(),
        cfg.glove,
        cfg.data,
        cfg.rate_hz,
        cfg.pipeline.control_rate_hz
    );
    let probe = StallProbe::start(cfg.realtime_priority);
    let stop_timer =
        cfg.stop_at_s.map(|at| stop_after(session.clone(), arms.iter().map(|a| a.pair.robot.clone()).collect(), at));
    // Every glove on its own thread, started together: the operator's hands move at once.
    let sent = std::thread::scope(|scope| {
        let handles: Vec<_> = publishers
            .iter()
            .zip(&arms)
            .map(|(p, arm)| scope.spawn(move || p.run(arm.samples.iter().cloned(), || true)))
            .collect();
        handles
            .into_iter()
            .map(|h| h.join().unwrap_or_else(|_| Err(teleglove_zenoh_bridge::Error::NoPairs)))
            .collect::<Result<Vec<_>, _>>()
    })?;
    let machine = probe.stop();
    let stop_ns = stop_timer.and_then(|h| h.join().ok()).flatten();
    // Let the last commands and trajectory chunks through.
    std::thread::sleep(Duration::from_millis(300));
    let stages: Vec<LatencyReport> = bridge.latencies().into_iter().map(|(_, l)| l).collect();
    let counters: Vec<Counters> = bridge.stop().into_iter().map(|(_, c)| c).collect();
    std::thread::sleep(Duration::from_millis(100));
    let robot_stats: Vec<_> = robots.into_iter().map(|r| r.stop()).collect();
    drop(subscribers);
    drop(publishers);
    let recording_summary = recorder.stop()?;

    let received: Vec<Vec<(u64, Command)>> =
        received.iter().map(|r| std::mem::take(&mut *r.lock().unwrap_or_else(|e| e.into_inner()))).collect();
    let mut reports = Vec::new();
    for (i, arm) in arms.iter().enumerate() {
        let (rx, stats, c, sent) =
            (&received[i], &robot_stats[i], counters.get(i).copied().unwrap_or_default(), &sent[i]);
        let mut latency = Latencies::default();
        let mut last_glove = None;
        for (recv_ns, c) in rx {
            if c.state == ControlState::Tracking && last_glove != Some(c.glove_seq) && c.glove_sent_ns > 0 {
                latency.push(recv_ns.saturating_sub(c.glove_sent_ns));
            }
            last_glove = Some(c.glove_seq);
        }
        reports.push(ArmReport {
            pair: arm.pair.to_string(),
            glove_frames_sent: sent.frames,
            poses_sent: sent.poses,
            bridge: c,
            commands_received: stats.commands,
            latency: latency.percentiles(),
            stages: stages.get(i).copied().unwrap_or_default(),
            tracking: tracking_error(&arm.reference, rx, &arm.truth),
            limit_violations: stats.limit_violations,
            commands_rejected: stats.rejected,
            first_rejection: stats.first_rejection.clone(),
            commands_second_source: stats.second_source,
            first_second_source: stats.first_second_source.clone(),
            min_manipulability: {
                let reference = &arm.reference;
                let (chain, n_arm) = (&reference.config().robot.arm, reference.n_arm_joints());
                let reach = teleglove_core::pipeline::robot_arm_length(&reference.config().robot);
                rx.iter()
                    .filter(|(_, c)| c.positions.len() >= n_arm)
                    .map(|(_, c)| chain.manipulability(&c.positions[..n_arm], reach))
                    .reduce(f64::min)
            },
            executed_breaches: stats.executed_breaches,
            first_breach: stats.first_breach.clone(),
            executed_min_distance_m: stats.executed_min_distance_m,
            command_min_distance_m: stats.min_distance_m,
            lost_glove_frames: sent.frames.saturating_sub(c.glove_frames) + c.glove_gaps,
            lost_commands: c.commands.saturating_sub(stats.commands),
            stop: stop_ns.and_then(|ns| StopReport::of(rx, ns)),
        });
    }
    let between = (arms.len() == 2).then(|| {
        let margin = arms[0].reference.config().safety.as_ref().map_or(0.0, |s| s.safety_margin_m);
        between_arms(&arms[0].reference, &arms[1].reference, &received[0], &received[1], margin)
    });
    let plot = cfg.out_dir.join("demo.svg");
    let panels: Vec<_> = arms
        .iter()
        .zip(&received)
        .zip(&reports)
        .map(|((arm, rx), report)| (arm, rx.as_slice(), report.stop.map(|s| s.t_s)))
        .collect();
    write_plot(&plot, &panels, between.as_ref())?;
    Ok(DemoSummary::of(reports, between.flatten(), recording_summary, plot, locators, machine))
}

/// The distance between two arms of one body over a run, from the commands each robot received: at every
/// command, against the other arm's newest command received before it (what the two robots stand at).
#[derive(Debug, Clone, PartialEq, Default, serde::Serialize)]
pub struct BetweenArms {
    /// Command instants compared.
    pub n: usize,
    /// The smallest distance between the two arms' links and hands, m.
    pub min_distance_m: f64,
    /// Instants closer than the guard's margin.
    pub under_margin: u64,
    /// The margin, m.
    pub margin_m: f64,
    /// The distance over time (controller time of the command, s; m).
    #[serde(skip)]
    pub series: Vec<(f64, f64)>,
}

/// The arms' distance at every received command (see [`BetweenArms`]); `None` when an arm has no collision model.
fn between_arms(
    a: &Pipeline,
    b: &Pipeline,
    rx_a: &[(u64, Command)],
    rx_b: &[(u64, Command)],
    margin_m: f64,
) -> Option<BetweenArms> {
    let scene = teleglove_core::collision::Scene::default();
    let model = |p: &Pipeline| p.config().robot.collision_model(&scene).ok();
    let (ma, mb) = (model(a)?, model(b)?);
    let (na, nb) = (a.n_arm_joints(), b.n_arm_joints());
    let mut events: Vec<(u64, usize, &Command)> =
        rx_a.iter().map(|(ns, c)| (*ns, 0, c)).chain(rx_b.iter().map(|(ns, c)| (*ns, 1, c))).collect();
    events.sort_by_key(|e| (e.0, e.1));
    let mut newest: [Option<&Command>; 2] = [None, None];
    let mut out = BetweenArms { min_distance_m: f64::INFINITY, margin_m, ..BetweenArms::default() };
    for (_, arm, c) in events {
        newest[arm] = Some(c);
        let (Some(ca), Some(cb)) = (newest[0], newest[1]) else { continue };
        let (Some(qa), Some(qb)) = (ca.positions.get(..na), cb.positions.get(..nb)) else { continue };
        let Some(d) = arms_distance(&ma, qa, &mb, qb) else { continue };
        out.n += 1;
        out.min_distance_m = out.min_distance_m.min(d);
        out.under_margin += u64::from(d < margin_m);
        out.series.push((c.t, d));
    }
    Some(out)
}

/// The smallest distance between the moving shapes (links and hand) of two arms, each at its configuration
/// (rad), m: every capsule of one against every capsule of the other, in closed form.
pub fn arms_distance(
    a: &teleglove_core::collision::CollisionModel,
    qa: &[f64],
    b: &teleglove_core::collision::CollisionModel,
    qb: &[f64],
) -> Option<f64> {
    use teleglove_core::collision::{WorldGeom, distance};
    let capsules = |m: &teleglove_core::collision::CollisionModel, q: &[f64]| -> Option<Vec<distance::Capsule>> {
        Some(
            m.world_shapes(q)?
                .into_iter()
                .filter(|s| s.moving)
                .filter_map(|s| match s.geom {
                    WorldGeom::Capsule(c) => Some(c),
                    _ => None,
                })
                .collect(),
        )
    };
    let (ca, cb) = (capsules(a, qa)?, capsules(b, qb)?);
    let d =
        ca.iter().flat_map(|x| cb.iter().map(move |y| distance::capsule_capsule(x, y))).fold(f64::INFINITY, f64::min);
    Some(d)
}

/// The recorder of the demo: its Foxglove channels draw the demo's robot (a preset or a robot file) and the
/// scene its guard checks.
fn recorder_config(recording: &Path, cfg: &DemoConfig) -> RecorderConfig {
    let view_model = match &cfg.pipeline.robot {
        RobotSource::Preset(name) => Some(name.clone()),
        RobotSource::File(path) => Some(path.display().to_string()),
        // A URDF's links are not in the recorder's model name: raw channels only.
        RobotSource::Urdf { .. } => None,
    };
    RecorderConfig {
        view_model,
        view_scene: cfg.pipeline.scene.clone().filter(|_| cfg.pipeline.guard),
        ..RecorderConfig::new(recording)
    }
}

/// Puts every arm's latched stop after `at_s` seconds, on a thread; returns when it was put (wall clock, ns).
fn stop_after(session: Session, arms: Vec<RobotArm>, at_s: f64) -> std::thread::JoinHandle<Option<u64>> {
    std::thread::spawn(move || {
        std::thread::sleep(Duration::from_secs_f64(at_s.max(0.0)));
        let ns = wire::now_ns();
        let body = Body::Stop(wire::StopRequest { seq: 0, reset: false, by: "demo --stop-at".into() });
        let payload = wire::encode(&wire::Message { sent_ns: ns, body });
        let mut put = true;
        for arm in &arms {
            if let Err(e) = session.put(arm.stop(), payload.clone()).congestion_control(CongestionControl::Block).wait()
            {
                tracing::warn!("demo: cannot put the latched stop of {arm}: {e}");
                put = false;
            }
        }
        put.then_some(ns)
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

/// The commands one robot received: (wall clock at reception, ns since the epoch; the command).
type Received = Vec<(u64, Command)>;

/// One arm in the plot: the arm, its received commands and when its latched stop came (controller time, s).
type PlotArm<'a> = (&'a DemoArm, &'a [(u64, Command)], Option<f64>);

/// Writes an SVG plot: per arm, its arm joints commanded over time and the index finger's φ (robot against
/// truth); with two arms, their distance against the margin.
fn write_plot(path: &Path, arms: &[PlotArm<'_>], between: Option<&Option<BetweenArms>>) -> Result<(), Error> {
    let mut panels: Vec<(String, Vec<Series>)> = Vec::new();
    let named = |title: &str, arm: &DemoArm| {
        if arms.len() > 1 { format!("{}: {title}", arm.pair.robot) } else { title.to_owned() }
    };
    for (demo_arm, received, stop_t) in arms {
        let reference = &demo_arm.reference;
        let truth = &demo_arm.truth;
        let n_arm = reference.n_arm_joints();
        let names = reference.joint_names();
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
                arm.push(("latched stop".into(), vec![(*t, lo), (*t, hi)]));
            }
        }
        panels.push((named("arm joint commands (rad)", demo_arm), arm));
        let mut robot = Vec::new();
        let mut human = Vec::new();
        for (_, c) in received.iter() {
            if let (Some(phi), Some(tr)) = (robot_phi(reference, c), truth.get(&c.glove_seq)) {
                robot.push((c.t, phi[1]));
                human.push((c.t, tr.phi[1]));
            }
        }
        panels.push((
            named("index finger phi (rad)", demo_arm),
            vec![("robot".into(), robot), ("operator (truth)".into(), human)],
        ));
    }
    if let Some(Some(d)) = between {
        let t: Vec<f64> = d.series.iter().map(|p| p.0).collect();
        let (t0, t1) =
            (t.iter().copied().fold(f64::INFINITY, f64::min), t.iter().copied().fold(f64::NEG_INFINITY, f64::max));
        let mut lines = vec![("between the arms".to_owned(), d.series.iter().map(|(t, v)| (*t, v * 1e3)).collect())];
        if t0.is_finite() && t1.is_finite() {
            lines.push(("margin".to_owned(), vec![(t0, d.margin_m * 1e3), (t1, d.margin_m * 1e3)]));
        }
        panels.push(("distance between the arms (mm)".into(), lines));
    }
    plot::write_svg(path, &panels)
}
