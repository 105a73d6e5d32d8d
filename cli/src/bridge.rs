//! `teleglove bridge`: the copy-control pipeline as a Zenoh node, one pipeline per operator/robot pair.

use std::time::Duration;

use teleglove_core::pipeline::engage::{AnchorMode, ClutchConfig, FistGesture};
use teleglove_zenoh_bridge::{
    bridge::{Bridge, BridgeConfig},
    controller::PipelineSettings,
    keys::Pair,
    session::wait_for_signal,
};

use crate::net::NetArgs;

/// Arguments of `teleglove bridge`.
#[derive(Debug, Clone, clap::Args)]
pub struct Args {
    /// An operator hand driving a robot arm, as <operator>/<hand>=<robot>/<arm> (repeatable).
    #[arg(long = "pair", default_value = "alice/right=paper/arm")]
    pub pairs: Vec<Pair>,
    /// The robot of every pair: a preset (paper, iiwa14, panda), a robot file (`*.toml`), a URDF (`*.urdf`, with
    /// `--base-link` and `--tip-link`), or a body preset (ar601), whose arm each pair's `<arm>` names. Default:
    /// each pair's `<robot>/<arm>` when that is a preset (`ar601/left`), else its `<robot>` when that is one
    /// (`iiwa14/arm`), else paper. Pairs on the arms of one body share one collision world: each arm's guard keeps
    /// its margin from the other arms' newest commands.
    #[arg(long)]
    pub model: Option<String>,
    #[command(flatten)]
    pub links: crate::robot_spec::UrdfLinks,
    /// Control rate, Hz (one joint command per period).
    #[arg(long, default_value_t = 1000.0)]
    pub rate: f64,
    /// Expected glove and tracker rate, Hz.
    #[arg(long, default_value_t = 100.0)]
    pub input_rate: f64,
    /// A pair whose glove sends nothing for this long stops the robot smoothly, ms.
    #[arg(long, default_value_t = 250.0)]
    pub stale_ms: f64,
    /// The operators' hand length, m.
    #[arg(long, default_value_t = 0.19)]
    pub hand_length: f64,
    /// Also publish every joint command as ROS 2 JointState and JointTrajectory (CDR): rmw-zenoh (a ROS 2 robot
    /// on rmw_zenoh, domain 0, Jazzy) or ros2dds (a DDS robot behind zenoh-bridge-ros2dds).
    #[arg(long)]
    pub ros2: Option<teleglove_zenoh_bridge::ros2::Ros2Profile>,
    /// What the ROS 2 robot's ros2_control runs for the arm and the hand: `trajectory`
    /// (joint_trajectory_controller: a JointTrajectory horizon of the planned motion per controller, on
    /// `/arm_controller/joint_trajectory` and `/hand_controller/joint_trajectory`) or `forward`
    /// (forward_command_controller: Float64MultiArray positions every control period on
    /// `/forward_position_controller/commands` and `/hand_forward_position_controller/commands`). See `configs/ros2/`.
    #[arg(long, default_value = "trajectory")]
    pub ros2_controller: teleglove_zenoh_bridge::ros2::Ros2Controller,
    /// The names of the robot's arm and hand controllers in its ros2_control configuration, `ARM,HAND` (e.g.
    /// `joint_trajectory_controller,gripper_controller`): the topics become `/<name>/joint_trajectory` (or
    /// `/<name>/commands` for `forward`). Default: the names of `configs/ros2/`.
    #[arg(long, value_name = "ARM,HAND", value_parser = controller_names)]
    pub ros2_controller_names: Option<ControllerNames>,
    /// JointTrajectory messages per second (trajectory controllers), Hz; each holds the next 50 ms every 5 ms.
    #[arg(long, default_value_t = 100.0)]
    pub ros2_rate: f64,
    /// The ROS 2 node name the bridge appears as in the graph (`ros2 node list`; rmw-zenoh profile).
    #[arg(long, default_value = "teleglove_bridge")]
    pub ros2_node: String,
    /// The ROS 2 namespace of that node, `/` or absolute (e.g. `/cell1`).
    #[arg(long, default_value = "/")]
    pub ros2_namespace: String,
    /// Close the loop on the robot's measured `sensor_msgs/msg/JointState` (default topic `/joint_states`; under
    /// `/<robot>/<arm>` with several pairs): the bridge commands nothing until the first one, starts its pipeline
    /// from it (where the arm stands), and latches the arm's stop when the measurement and the command part
    /// (`--ros2-max-divergence`) or the measurements stop (`--ros2-max-silence-ms`). The message must name every
    /// joint the bridge commands (`teleglove/<robot>/<arm>/config` lists them).
    #[arg(long, num_args = 0..=1, default_missing_value = "/joint_states")]
    pub ros2_joint_states: Option<String>,
    /// The closed loop's divergence bound: the largest |commanded − measured| of any joint, rad.
    #[arg(long, default_value_t = teleglove_zenoh_bridge::ros2::feedback::Watchdog::default().max_divergence_rad)]
    pub ros2_max_divergence: f64,
    /// The closed loop's silence bound: the longest time without a measured joint state, ms.
    #[arg(long, default_value_t = teleglove_zenoh_bridge::ros2::feedback::Watchdog::default().max_silence_s * 1e3)]
    pub ros2_max_silence_ms: f64,
    /// Real-time (SCHED_FIFO) priority of the bridge's clock thread, 1-99; 0 leaves it to the normal scheduler.
    /// Without the right to it the bridge warns once and runs normally.
    #[arg(long, default_value_t = teleglove_zenoh_bridge::bridge::DEFAULT_REALTIME_PRIORITY)]
    pub rt_priority: u8,
    /// Step by the inputs' sensor time stamps, not the wall clock (as `teleglove plan` does): a replay then gives
    /// the commands `plan --glove` gives over the same recording. Each command comes one input period after the
    /// frame it first reflects.
    #[arg(long)]
    pub lockstep: bool,
    /// Stop after this many seconds (default: run until Ctrl-C).
    #[arg(long)]
    pub seconds: Option<f64>,
    #[command(flatten)]
    pub guard: crate::guard_args::GuardArgs,
    /// What a re-engage re-anchors: position (the offset between the hand and the tool) or pose (the
    /// orientation too).
    #[arg(long, default_value = "position", value_parser = ["position", "pose"])]
    pub anchor: String,
    /// Toggle the clutch with a fist held this long, s (for gloves without a button); off by default.
    #[arg(long)]
    pub fist_gesture: Option<f64>,
    /// A saved operator calibration (`teleglove calibrate`) for every pair: its mapping, hand length and bend
    /// polynomials (default: the nominal mapping).
    #[arg(long)]
    pub calibration: Option<std::path::PathBuf>,
    #[command(flatten)]
    pub net: NetArgs,
}

/// The clutch these flags describe.
fn clutch(args: &Args) -> anyhow::Result<ClutchConfig> {
    let anchor = if args.anchor == "pose" { AnchorMode::Pose } else { AnchorMode::Position };
    let gesture = match args.fist_gesture {
        Some(s) if !(s.is_finite() && s > 0.0) => anyhow::bail!("--fist-gesture must be a positive time, s: {s}"),
        Some(hold_s) => Some(FistGesture { hold_s, ..FistGesture::default() }),
        None => None,
    };
    Ok(ClutchConfig { anchor, gesture })
}

pub fn run(args: Args) -> anyhow::Result<()> {
    if args.ros2_joint_states.is_some() && args.ros2.is_none() {
        anyhow::bail!("--ros2-joint-states needs --ros2 rmw-zenoh or --ros2 ros2dds");
    }
    for (flag, v) in
        [("--ros2-max-divergence", args.ros2_max_divergence), ("--ros2-max-silence-ms", args.ros2_max_silence_ms)]
    {
        if !(v.is_finite() && v > 0.0) {
            anyhow::bail!("{flag} must be positive: {v}");
        }
    }
    let model = args.model.as_deref().map(|m| model_source(&args.links, m)).transpose()?;
    let robots: Vec<_> = args.pairs.iter().map(|p| p.robot.source_with(model.as_ref())).collect();
    let calibration = match &args.calibration {
        Some(path) => {
            let loaded = teleglove_zenoh_bridge::load_robot(&robots[0])?;
            let saved = crate::calibrate::load(path, &loaded)?;
            tracing::info!(operator = %saved.operator, "calibration from {}", path.display());
            Some(saved)
        }
        None => None,
    };
    let settings = PipelineSettings {
        robot: robots[0].clone(),
        hand_length_m: args.hand_length,
        control_rate_hz: args.rate,
        input_rate_hz: args.input_rate,
        stale_after_s: args.stale_ms / 1e3,
        guard: !args.guard.no_guard,
        scene: args.guard.scene()?,
        clutch: clutch(&args)?,
        calibration,
    };
    let cfg = BridgeConfig {
        pairs: args.pairs.clone(),
        stale_after: Duration::from_secs_f64(args.stale_ms / 1e3),
        realtime_priority: (args.rt_priority > 0).then_some(args.rt_priority),
        lockstep: args.lockstep,
        ros2: args.ros2.clone(),
        ros2_options: teleglove_zenoh_bridge::ros2::Ros2Options {
            controller: args.ros2_controller,
            controller_names: args.ros2_controller_names.clone().map(|n| n.0),
            horizon: teleglove_zenoh_bridge::ros2::Horizon {
                rate_hz: args.ros2_rate,
                ..teleglove_zenoh_bridge::ros2::Horizon::default()
            },
            node: teleglove_zenoh_bridge::ros2::graph::NodeName {
                name: args.ros2_node.clone(),
                namespace: args.ros2_namespace.clone(),
            },
            joint_states: args.ros2_joint_states.clone(),
            watchdog: teleglove_zenoh_bridge::ros2::feedback::Watchdog {
                max_divergence_rad: args.ros2_max_divergence,
                max_silence_s: args.ros2_max_silence_ms / 1e3,
            },
        },
        ..BridgeConfig::default()
    };
    let session = args.net.open()?;
    let per_pair: Vec<_> = args
        .pairs
        .iter()
        .zip(&robots)
        .map(|(p, robot)| (p.clone(), PipelineSettings { robot: robot.clone(), ..settings.clone() }))
        .collect();
    let factory = teleglove_zenoh_bridge::world::pair_factory(per_pair);
    let bridge = Bridge::start(&session, cfg, &factory)?;
    for (p, robot) in args.pairs.iter().zip(&robots) {
        tracing::info!(pair = %p, "bridging {} -> {} ({robot:?})", p.operator.glove(), p.robot.command());
    }
    wait_for_signal(args.seconds.map(Duration::from_secs_f64))?;
    let timings = bridge.timings();
    let latencies = bridge.latencies();
    let counters = bridge.stop();
    let pairs: Vec<_> = counters
        .iter()
        .zip(&timings)
        .zip(&latencies)
        .map(|(((p, c), (_, t)), (_, l))| {
            serde_json::json!({ "pair": p.to_string(), "counters": c, "timings_us": t, "latency": l })
        })
        .collect();
    println!("{}", serde_json::json!({ "node": "bridge", "pairs": pairs }));
    use teleglove_zenoh_bridge::zenoh::Wait;
    session.close().wait().map_err(|e| anyhow::anyhow!("closing the session: {e}"))?;
    Ok(())
}

/// The robot of `--model`: a robot (preset, file, URDF) or a body preset (`ar601`), whose arms the pairs name.
pub fn model_source(
    links: &crate::robot_spec::UrdfLinks,
    model: &str,
) -> anyhow::Result<teleglove_core::robot_source::RobotSource> {
    if teleglove_core::robot::BODY_PRESETS.iter().any(|(n, _)| *n == model) {
        return Ok(teleglove_core::robot_source::RobotSource::Preset(model.into()));
    }
    links.source(model)
}

/// The arm's and the hand's ros2_control controller names (`--ros2-controller-names ARM,HAND`).
#[derive(Debug, Clone)]
pub struct ControllerNames(pub [String; 2]);

fn controller_names(s: &str) -> Result<ControllerNames, String> {
    match s.split(',').map(str::trim).collect::<Vec<_>>()[..] {
        [arm, hand] if !arm.is_empty() && !hand.is_empty() => Ok(ControllerNames([arm.to_owned(), hand.to_owned()])),
        _ => Err(format!("{s:?}: expected two controller names, ARM,HAND")),
    }
}
