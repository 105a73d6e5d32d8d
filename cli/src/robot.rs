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
    #[command(flatten)]
    pub net: NetArgs,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let model = args.links.load(&args.model)?;
    let cfg = RobotConfig {
        arm: RobotArm::new(&args.name, &args.arm)?,
        limits: command_limits(&model),
        sim_rate_hz: args.sim_rate,
        state_rate_hz: args.state_rate,
        collision: if args.guard.no_guard { None } else { command_collision_in(&model, args.guard.scene()?.as_ref()) },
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
