//! zenoh's usual options, shared by every networked subcommand, and `teleglove router`.

use std::path::PathBuf;

use teleglove_zenoh_bridge::{
    SessionOptions,
    zenoh::{self, Wait},
};

/// How the node joins the Zenoh network (the same flags as zenoh's own examples).
#[derive(Debug, Clone, clap::Args)]
pub struct NetArgs {
    /// Zenoh mode: peer, client or router.
    #[arg(short = 'm', long, value_parser = ["peer", "client", "router"])]
    pub mode: Option<String>,
    /// Endpoint to connect to, e.g. tcp/127.0.0.1:7447 (repeatable).
    #[arg(short = 'e', long = "connect")]
    pub connect: Vec<String>,
    /// Endpoint to listen on, e.g. tcp/127.0.0.1:7447 (repeatable).
    #[arg(short = 'l', long = "listen")]
    pub listen: Vec<String>,
    /// A zenoh configuration file (JSON5); the flags above override it. Examples: configs/.
    #[arg(short = 'c', long = "config")]
    pub config: Option<PathBuf>,
    /// Do not discover peers by multicast (only the -e endpoints and gossip).
    #[arg(long)]
    pub no_multicast_scouting: bool,
}

impl NetArgs {
    /// The session options these flags describe.
    pub fn options(&self) -> SessionOptions {
        SessionOptions {
            mode: self.mode.clone(),
            connect: self.connect.clone(),
            listen: self.listen.clone(),
            config: self.config.clone(),
            no_multicast_scouting: self.no_multicast_scouting,
        }
    }

    /// Opens the session and logs where it listens.
    pub fn open(&self) -> anyhow::Result<zenoh::Session> {
        let session = self.options().open()?;
        log_session(&session);
        Ok(session)
    }
}

/// Logs the session's id and listening locators (so other processes know where to connect).
pub fn log_session(session: &zenoh::Session) {
    let info = session.info();
    let locators: Vec<String> = info.locators().wait().iter().map(|l| l.to_string()).collect();
    tracing::info!(zid = %info.zid().wait(), "zenoh session open, listening on {}", locators.join(", "));
}

/// Arguments of `teleglove router`.
#[derive(Debug, Clone, clap::Args)]
pub struct RouterArgs {
    #[command(flatten)]
    pub net: NetArgs,
}

/// Runs a plain Zenoh router (what `zenohd` does, without plugins) until Ctrl-C.
pub fn router(args: RouterArgs) -> anyhow::Result<()> {
    let mut net = args.net;
    net.mode.get_or_insert_with(|| "router".into());
    let session = net.open()?;
    teleglove_zenoh_bridge::session::wait_for_signal(None)?;
    session.close().wait().map_err(|e| anyhow::anyhow!("closing the session: {e}"))?;
    Ok(())
}

/// The options of `teleglove emulate --publish`.
#[derive(Debug, Clone, clap::Args)]
pub struct PublishArgs {
    /// With --publish: the operator's name in the key space.
    #[arg(long, default_value = "alice")]
    pub operator: String,
    /// With --publish: the hand's name in the key space.
    #[arg(long = "hand", default_value = "right")]
    pub hand_name: String,
    /// With --publish: what the frames carry: sensors (the glove's own readings), or fingertips or joints (an
    /// ideal fingertip- or joint-measuring glove fed from the emulator's ground truth).
    #[arg(long, default_value = "sensors")]
    pub data: teleglove_demo::emulated::FrameData,
    #[command(flatten)]
    pub net: NetArgs,
}

/// `teleglove emulate --publish`: streams the emulator over Zenoh at its real rate; prints a JSON summary.
pub fn publish(
    config: teleglove_glove_emulator::EmulatorConfig,
    hand_length: f64,
    args: &PublishArgs,
) -> anyhow::Result<()> {
    use teleglove_zenoh_bridge::{
        glove::{GlovePublisher, PublishConfig},
        keys::OperatorHand,
        wire::{Calibration, Side},
    };
    let source = OperatorHand::new(&args.operator, &args.hand_name)?;
    let (samples, _truth) = teleglove_demo::emulated::emulated_stream(config, args.data)?;
    let session = args.net.open()?;
    let publisher = GlovePublisher::new(
        &session,
        PublishConfig {
            source: source.clone(),
            side: Side::Left,
            calibration: Some(Calibration { seq: 0, hand_length, bend: Vec::new() }),
            real_time: true,
        },
    )?;
    // Give the declarations a moment to reach the bridge before the first frame.
    std::thread::sleep(std::time::Duration::from_millis(300));
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    {
        let stop = stop.clone();
        std::thread::spawn(move || {
            if teleglove_zenoh_bridge::session::wait_for_signal(None).unwrap_or(false) {
                stop.store(true, std::sync::atomic::Ordering::SeqCst);
            }
        });
    }
    tracing::info!(glove = %source.glove(), "publishing {} samples", samples.len());
    let summary = publisher.run(samples, || !stop.load(std::sync::atomic::Ordering::Relaxed))?;
    println!(
        "{}",
        serde_json::json!({
            "node": "emulate",
            "source": source.to_string(),
            "frames": summary.frames,
            "poses": summary.poses,
            "seconds": summary.seconds,
            "max_late_ms": summary.max_late_s * 1e3,
        })
    );
    drop(publisher);
    session.close().wait().map_err(|e| anyhow::anyhow!("closing the session: {e}"))?;
    Ok(())
}
