//! How every command names its robot: a preset, a robot file (`*.toml`) or a URDF (`*.urdf` with `--base-link` and
//! `--tip-link`), by the one rule of `teleglove_core::robot_source`.

use anyhow::Context;
use teleglove_core::{robot::Robot, robot_source::RobotSource};

/// The links that bound the arm in a URDF robot (flattened into every command that takes a robot).
#[derive(Debug, Clone, Default, clap::Args)]
pub struct UrdfLinks {
    /// With a URDF robot: the arm's base link.
    #[arg(long)]
    pub base_link: Option<String>,
    /// With a URDF robot: the arm's last link (the flange or tool).
    #[arg(long)]
    pub tip_link: Option<String>,
}

impl UrdfLinks {
    /// Where the robot named `spec` comes from.
    pub fn source(&self, spec: &str) -> anyhow::Result<RobotSource> {
        Ok(RobotSource::parse(spec, self.base_link.as_deref(), self.tip_link.as_deref())?)
    }

    /// The robot named `spec`, files read from disk.
    pub fn load(&self, spec: &str) -> anyhow::Result<Robot> {
        load(&self.source(spec)?).with_context(|| format!("robot {spec:?}"))
    }
}

/// Builds a robot from its source, reading files from disk.
pub fn load(source: &RobotSource) -> anyhow::Result<Robot> {
    Ok(source.load(&|p| std::fs::read_to_string(p))?)
}
