//! `teleglove`: the one user-facing binary. Each subcommand lives in its own module.

use clap::{Parser, Subcommand};

mod bridge;
mod calibrate;
mod demo;
mod emulate;
mod fingers;
mod fuse;
mod guard_args;
mod ik;
mod net;
mod plan;
mod record;
mod replay;
mod robot;
mod robot_spec;
mod stop;
mod view;

/// Copy an operator's hands onto a robot: data gloves and a VR tracker in, safe joint trajectories out.
#[derive(Debug, Parser)]
#[command(name = "teleglove", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Robot finger angles for given fingertip polar angles (the paper's formulas 2-3).
    Fingers(fingers::Args),
    /// Orientation fusion (VQF) of one IMU recording: gyr/acc/mag CSV in, quaternion CSV out.
    Fuse(fuse::Args),
    /// Write an emulated glove recording (sensors and ground truth) as CSV files.
    Emulate(emulate::Args),
    /// Arm inverse kinematics for a CSV of target poses (x,y,z,qw,qx,qy,qz) into a CSV of joint values.
    Ik(ik::Args),
    /// Run the copy-control pipeline over a glove recording: the robot's joint trajectory as CSV (and a plot).
    Plan(plan::Args),
    /// The whole job in one process on an embedded Zenoh peer (loopback): emulated glove, bridge, simulated
    /// robot and recorder, then a summary.
    Demo(demo::Args),
    /// The copy-control pipeline as a Zenoh node: glove frames in, joint commands out, per operator/robot pair.
    Bridge(bridge::Args),
    /// A simulated robot following joint commands over Zenoh, counting any command that breaks its limits.
    Robot(robot::Args),
    /// Record everything under teleglove/** into an MCAP file (FlatBuffers schema embedded); Ctrl-C finalises it.
    Record(record::Args),
    /// The live Foxglove view: the robots' arm and finger frames and joint states on a Foxglove WebSocket server.
    View(view::Args),
    /// Fit one operator's calibration from a calibration recording into a versioned file (for bridge and plan
    /// --calibration).
    Calibrate(calibrate::Args),
    /// Put a recording's operator inputs (glove frames, poses, calibrations, engage) back on their keys, with the
    /// original timing (or scaled by --speed).
    Replay(replay::Args),
    /// The latched stop of one robot arm (`--reset` releases it), confirmed by its bridge.
    Stop(stop::Args),
    /// A plain Zenoh router (for gloves and robots on different sites); Ctrl-C stops it.
    Router(net::RouterArgs),
}

fn main() -> anyhow::Result<()> {
    tracing_subscriber::fmt()
        .with_env_filter(tracing_subscriber::EnvFilter::try_from_default_env().unwrap_or_else(|_| "info".into()))
        .with_writer(std::io::stderr)
        .init();
    let cli = Cli::parse();
    match cli.command {
        Command::Fingers(args) => fingers::run(args),
        Command::Fuse(args) => fuse::run(args),
        Command::Emulate(args) => emulate::run(args),
        Command::Ik(args) => ik::run(args),
        Command::Plan(args) => plan::run(args),
        Command::Demo(args) => demo::run(args),
        Command::Bridge(args) => bridge::run(args),
        Command::Robot(args) => robot::run(args),
        Command::Record(args) => record::run(args),
        Command::Router(args) => net::router(args),
        Command::View(args) => view::run(args),
        Command::Stop(args) => stop::run(args),
        Command::Replay(args) => replay::run(args),
        Command::Calibrate(args) => calibrate::run(args),
    }
}
