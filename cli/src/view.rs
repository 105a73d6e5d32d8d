//! `teleglove view`: the live Foxglove view of the robots the bridge commands.

use std::time::Duration;

use teleglove_zenoh_bridge::{
    keys::RobotArm,
    session::wait_for_signal,
    view::{View, ViewConfig},
};

use crate::net::NetArgs;

/// Arguments of `teleglove view`.
#[derive(Debug, Clone, clap::Args)]
pub struct Args {
    /// A robot arm to show, as <robot>/<arm> (repeatable).
    #[arg(long = "arm", default_value = "paper/arm")]
    pub arms: Vec<RobotArm>,
    /// The robot: a preset (paper, iiwa14, panda), a robot file (`*.toml`), a URDF (`*.urdf`, with
    /// `--base-link` and `--tip-link`) or a body preset (ar601, whose arm each `--arm` names). Default: each arm's
    /// key when it names a preset (`ar601/left`, `iiwa14/arm`), else paper (as the bridge).
    #[arg(long)]
    pub model: Option<String>,
    #[command(flatten)]
    pub links: crate::robot_spec::UrdfLinks,
    /// The obstacles drawn on `/<robot>/<arm>/collision`: a scene file (the one the bridge's `--scene` guards
    /// against). Default: the robot preset's scene.
    #[arg(long)]
    pub scene: Option<std::path::PathBuf>,
    /// The address the Foxglove WebSocket server listens on.
    #[arg(long, default_value = "127.0.0.1")]
    pub host: String,
    /// The Foxglove WebSocket port (Foxglove: Open connection, ws://<host>:<port>).
    #[arg(long, default_value_t = 8765)]
    pub port: u16,
    /// Largest rate of frames and joint states per arm, Hz (by controller time).
    #[arg(long, default_value_t = 50.0)]
    pub rate: f64,
    /// Stop after this many seconds (default: run until Ctrl-C).
    #[arg(long)]
    pub seconds: Option<f64>,
    #[command(flatten)]
    pub net: NetArgs,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let model = args.model.as_deref().map(|m| crate::bridge::model_source(&args.links, m)).transpose()?;
    let session = args.net.open()?;
    let cfg = ViewConfig {
        arms: args.arms.iter().map(|a| (a.clone(), a.source_with(model.as_ref()))).collect(),
        scene: crate::guard_args::read_scene(args.scene.as_deref())?,
        host: args.host.clone(),
        port: args.port,
        rate_hz: args.rate,
    };
    let view = View::start(&session, cfg)?;
    tracing::info!("Foxglove live view: open ws://{}:{} in Foxglove", args.host, view.port());
    wait_for_signal(args.seconds.map(Duration::from_secs_f64))?;
    let shown = view.stop();
    println!("{}", serde_json::json!({ "node": "view", "port": args.port, "shown": shown }));
    use teleglove_zenoh_bridge::zenoh::Wait;
    session.close().wait().map_err(|e| anyhow::anyhow!("closing the session: {e}"))?;
    Ok(())
}
