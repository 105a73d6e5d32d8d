//! `teleglove robot`: a simulated robot following the bridge's joint commands over Zenoh.

use std::time::Duration;

use teleglove_zenoh_bridge::{
    keys::RobotArm,
    robot::{RobotConfig, SimulatedRobot, command_collision_in, command_limits},
    session::wait_for_signal,
};

use crate::net::NetArgs;

/// Arguments of `teleglove robot`.
#[derive(Debug, Clone, clap::Args)]
pub struct Args {
    /// The robot's name in the key space (teleglove/<name>/<arm>/...).
    #[arg(long, default_value = "paper")]
    pub name: String,
    /// The arm's name in the key space.
    #[arg(long, default_value = "arm")]
    pub arm: String,
    /// The robot: a preset (paper, iiwa14, panda), a robot file (`*.toml`) or a URDF (`*.urdf`, with
    /// `--base-link` and `--tip-link`).
    #[arg(long, default_value = "paper")]
    pub model: String,
    #[command(flatten)]
    pub links: crate::robot_spec::UrdfLinks,
    /// Simulation rate, Hz.
    #[arg(long, default_value_t = 1000.0)]
    pub sim_rate: f64,
    /// Joint-state publication rate, Hz.
    #[arg(long, default_value_t = 100.0)]
    pub state_rate: f64,
    /// Stop after this many seconds (default: run until Ctrl-C).
    #[arg(long)]
    pub seconds: Option<f64>,
    /// The robot also rejects every command closer than the collision margin, by its own copy of its collision
    /// model and scene (`--no-guard`: it checks limits and steps only).
    #[command(flatten)]
    pub guard: crate::guard_args::GuardArgs,
    /// Also publish the joint state as ROS 2 `sensor_msgs/msg/JointState` on `--ros2-joint-states` at the state
    /// rate, as a ros2_control joint_state_broadcaster does: rmw-zenoh (domain 0, Jazzy; the robot appears as node
    /// `teleglove_robot`) or ros2dds. A bridge with `--ros2-joint-states` closes its loop on it.
    #[arg(long)]
    pub ros2: Option<teleglove_zenoh_bridge::ros2::Ros2Profile>,
    /// The ROS 2 topic of the joint state (with `--ros2`).
    #[arg(long, default_value = "/joint_states")]
    pub ros2_joint_states: String,
    /// Where the arm stands before its first command, rad: the arm's joints (comma-separated, in order), then
    /// optionally every finger joint; missing finger joints are 0. Default: where the first command puts it.
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
    pub start: Option<Vec<f64>>,
    #[command(flatten)]
    pub net: NetArgs,
}

/// The joints of a command for `model`, in command order: the arm's, then `<finger>_<joint>` of every finger, as
/// the bridge's pipeline names them.
fn joint_names(model: &teleglove_core::robot::Robot) -> Vec<String> {
    use teleglove_core::{
        frame::FINGER_NAMES,
        pipeline::{FINGER_JOINTS, THUMB_JOINTS},
    };
    let mut names: Vec<String> = model.arm.joint_names().iter().map(|s| s.to_string()).collect();
    for (i, finger) in FINGER_NAMES.iter().enumerate() {
        let joints = if i == 0 { THUMB_JOINTS } else { FINGER_JOINTS };
        names.extend(joints.iter().map(|j| format!("{finger}_{j}")));
    }
    names
}

/// The start posture of `--start`, checked against the limits: every joint given or 0, inside its range.
fn start_posture(
    start: &[f64],
    limits: &[teleglove_core::limits::JointLimits],
    n_arm: usize,
) -> anyhow::Result<Vec<f64>> {
    if start.len() != n_arm && start.len() != limits.len() {
        anyhow::bail!(
            "--start has {} values: give the arm's {n_arm} joints, or all {} joints",
            start.len(),
            limits.len()
        );
    }
    let mut q = start.to_vec();
    q.resize(limits.len(), 0.0);
    for (j, (v, l)) in q.iter().zip(limits).enumerate() {
        if !(v.is_finite() && l.contains(*v)) {
            anyhow::bail!("--start: joint {j} at {v} rad is outside [{}, {}]", l.min, l.max);
        }
    }
    Ok(q)
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let model = args.links.load(&args.model)?;
    let limits = command_limits(&model);
    let start = match &args.start {
        Some(q) => Some(start_posture(q, &limits, model.arm.limits().len())?),
        None => None,
    };
    let ros2 = args.ros2.clone().map(|profile| {
        let mut opts = teleglove_zenoh_bridge::ros2::robot::StateOptions::new(profile, joint_names(&model));
        opts.topic.clone_from(&args.ros2_joint_states);
        opts
    });
    let cfg = RobotConfig {
        arm: RobotArm::new(&args.name, &args.arm)?,
        limits,
        sim_rate_hz: args.sim_rate,
        state_rate_hz: args.state_rate,
        collision: if args.guard.no_guard { None } else { command_collision_in(&model, args.guard.scene()?.as_ref()) },
        start,
        ros2,
    };
    let session = args.net.open()?;
    let arm = cfg.arm.clone();
    let robot = SimulatedRobot::start(&session, cfg)?;
    tracing::info!(%arm, model = %args.model, "simulated robot running");
    wait_for_signal(args.seconds.map(Duration::from_secs_f64))?;
    let stats = robot.stop();
    let summary = serde_json::json!({
        "node": "robot",
        "arm": arm.to_string(),
        "commands": stats.commands,
        "limit_violations": stats.limit_violations,
        "bad_messages": stats.bad_messages,
        "missing_commands": stats.missing_commands,
        "first_violation": stats.first_violation,
        "rejected": stats.rejected,
        "first_rejection": stats.first_rejection,
        "commander": stats.commander,
        "second_source": stats.second_source,
        "first_second_source": stats.first_second_source,
        "sequence": {
            "duplicates": stats.sequence.duplicates,
            "reordered": stats.sequence.reordered,
            "out_of_range": stats.sequence.out_of_range,
            "resyncs": stats.sequence.resyncs,
        },
    });
    println!("{summary}");
    use teleglove_zenoh_bridge::zenoh::Wait;
    session.close().wait().map_err(|e| anyhow::anyhow!("closing the session: {e}"))?;
    Ok(())
}
