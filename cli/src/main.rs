//! `teleglove`: the one user-facing binary. Each subcommand lives in its own module.

use clap::{Parser, Subcommand};

mod emulate;
mod fingers;
mod fuse;
mod ik;
mod plan;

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
    }
}
