//! `teleglove record`: everything under teleglove/** into an MCAP file, finalised on Ctrl-C.

use std::{path::PathBuf, time::Duration};

use teleglove_zenoh_bridge::{
    record::{Recorder, RecorderConfig},
    session::wait_for_signal,
};

use crate::net::NetArgs;

/// Arguments of `teleglove record`.
#[derive(Debug, Clone, clap::Args)]
pub struct Args {
    /// The MCAP file to write.
    #[arg(long, default_value = "session.mcap")]
    pub out: PathBuf,
    /// What to record.
    #[arg(long, default_value = teleglove_zenoh_bridge::keys::ALL)]
    pub key_expr: String,
    /// The recorder's name (its liveliness token is teleglove/alive/recorder/<name>).
    #[arg(long, default_value = "recorder")]
    pub name: String,
    /// The robot model (preset: paper, iiwa14, panda) of the Foxglove channels written beside the raw ones
    /// (`/tf` frame transforms, `/<robot>/<arm>/joint_states`), or `none`.
    #[arg(long, default_value = "paper")]
    pub view_model: String,
    /// The obstacles drawn on those channels' `/<robot>/<arm>/collision`: a scene file (as `--scene` of the
    /// bridge). Default: the preset's scene.
    #[arg(long)]
    pub view_scene: Option<PathBuf>,
    /// Stop after this many seconds (default: run until Ctrl-C).
    #[arg(long)]
    pub seconds: Option<f64>,
    #[command(flatten)]
    pub net: NetArgs,
}

pub fn run(args: Args) -> anyhow::Result<()> {
    let session = args.net.open()?;
    let cfg = RecorderConfig {
        out: args.out.clone(),
        key_expr: args.key_expr.clone(),
        name: args.name.clone(),
        view_model: (args.view_model != "none").then(|| args.view_model.clone()),
        view_scene: crate::guard_args::read_scene(args.view_scene.as_deref())?,
    };
    let recorder = Recorder::start(&session, cfg)?;
    tracing::info!(out = %args.out.display(), key_expr = %args.key_expr, "recording; Ctrl-C to finish");
    wait_for_signal(args.seconds.map(Duration::from_secs_f64))?;
    let summary = recorder.stop()?;
    tracing::info!(
        "recorded {} messages on {} keys into {} ({} missing by sequence number, {} invalid payloads dropped)",
        summary.messages,
        summary.keys.len(),
        summary.path.display(),
        summary.missing,
        summary.invalid
    );
    println!("{}", serde_json::to_string(&summary)?);
    use teleglove_zenoh_bridge::zenoh::Wait;
    session.close().wait().map_err(|e| anyhow::anyhow!("closing the session: {e}"))?;
    Ok(())
}
