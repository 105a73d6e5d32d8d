//! zenoh's usual options, shared by every networked subcommand, and `teleglove router`.

use std::path::PathBuf;

use teleglove_glove_emulator::Side;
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

/// Which hands an emulated operator plays (`teleglove emulate --hand NAME [--side left|right]` or `--hands both`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Hands {
    /// One hand, the one of `--hand`/`--side`.
    One,
    /// Both hands: `<operator>/left` (the scenario as written) and `<operator>/right` (its mirror image).
    Both,
}

impl std::str::FromStr for Hands {
    type Err = String;
    fn from_str(s: &str) -> Result<Hands, String> {
        match s {
            "one" => Ok(Hands::One),
            "both" => Ok(Hands::Both),
            _ => Err(format!("unknown hands {s:?} (one, both)")),
        }
    }
}

/// The options of `teleglove emulate --publish`.
#[derive(Debug, Clone, clap::Args)]
pub struct PublishArgs {
    /// With --publish: the operator's name in the key space.
    #[arg(long, default_value = "alice")]
    pub operator: String,
    /// The hand's name in the key space (`teleglove/<operator>/<hand>/...`; default `right`, the bridge's default
    /// pair). Given as `left` or `right`, it also chooses the hand that plays the scenario (the scenarios are
    /// written for the left hand; the right plays their mirror image), unless `--side` says otherwise. Not given,
    /// the left hand plays (the one-arm presets are left arms) on the default key.
    #[arg(long = "hand")]
    pub hand_name: Option<String>,
    /// Which hand plays the scenario: left (as written) or right (mirrored). Default: the `--hand` name when it is
    /// left or right, else left.
    #[arg(long, value_parser = ["left", "right"])]
    pub side: Option<String>,
    /// `both`: the operator's two hands at once, `<operator>/left` and `<operator>/right`, each playing its side
    /// (with --publish two gloves on their keys; with --out the directories `left/` and `right/`). `one`: the hand
    /// of `--hand`.
    #[arg(long, default_value = "one", conflicts_with_all = ["hand_name", "side"])]
    pub hands: Hands,
    /// With --publish: what the frames carry: sensors (the glove's own readings), or fingertips or joints (an
    /// ideal fingertip- or joint-measuring glove fed from the emulator's ground truth).
    #[arg(long, default_value = "sensors")]
    pub data: teleglove_demo::emulated::FrameData,
    #[command(flatten)]
    pub net: NetArgs,
}

impl PublishArgs {
    /// Every hand to play: its name in the key space and the side that plays it.
    pub fn hands(&self) -> Vec<(String, Side)> {
        match self.hands {
            Hands::Both => vec![("left".into(), Side::Left), ("right".into(), Side::Right)],
            Hands::One => {
                let side = match self.side.as_deref().or(self.hand_name.as_deref()) {
                    Some("right") => Side::Right,
                    _ => Side::Left,
                };
                vec![(self.hand_name.clone().unwrap_or_else(|| "right".into()), side)]
            }
        }
    }
}

/// The emulator's side as the wire's (the hand a glove frame says it comes from).
pub fn wire_side(side: Side) -> teleglove_zenoh_bridge::wire::Side {
    match side {
        Side::Left => teleglove_zenoh_bridge::wire::Side::Left,
        Side::Right => teleglove_zenoh_bridge::wire::Side::Right,
    }
}

/// `teleglove emulate --publish`: streams the emulator over Zenoh at its real rate, one glove per entry of
/// `configs` (hand name, its emulator), all at once; prints one JSON summary per glove.
pub fn publish(
    configs: Vec<(String, teleglove_glove_emulator::EmulatorConfig)>,
    hand_length: f64,
    args: &PublishArgs,
) -> anyhow::Result<()> {
    use std::sync::{
        Arc,
        atomic::{AtomicBool, Ordering},
    };
    use teleglove_zenoh_bridge::{
        glove::{GlovePublisher, PublishConfig},
        keys::OperatorHand,
        wire::Calibration,
    };
    let session = args.net.open()?;
    let mut gloves = Vec::new();
    for (hand, config) in configs {
        let source = OperatorHand::new(&args.operator, &hand)?;
        let side = wire_side(config.side);
        let (samples, _truth) = teleglove_demo::emulated::emulated_stream(config, args.data)?;
        let publisher = GlovePublisher::new(
            &session,
            PublishConfig {
                source: source.clone(),
                side,
                calibration: Some(Calibration { seq: 0, hand_length, bend: Vec::new() }),
                real_time: true,
            },
        )?;
        gloves.push((source, samples, publisher));
    }
    // Give the declarations a moment to reach the bridge before the first frame.
    std::thread::sleep(std::time::Duration::from_millis(300));
    let stop = Arc::new(AtomicBool::new(false));
    {
        let stop = stop.clone();
        std::thread::spawn(move || {
            if teleglove_zenoh_bridge::session::wait_for_signal(None).unwrap_or(false) {
                stop.store(true, Ordering::SeqCst);
            }
        });
    }
    // One thread per glove, started together: the hands move at once, as the operator's do.
    let results: Vec<anyhow::Result<serde_json::Value>> = std::thread::scope(|scope| {
        let handles: Vec<_> = gloves
            .iter()
            .map(|(source, samples, publisher)| {
                let stop = &stop;
                scope.spawn(move || -> anyhow::Result<serde_json::Value> {
                    tracing::info!(glove = %source.glove(), "publishing {} samples", samples.len());
                    let summary = publisher.run(samples.iter().cloned(), || !stop.load(Ordering::Relaxed))?;
                    Ok(serde_json::json!({
                        "node": "emulate",
                        "source": source.to_string(),
                        "frames": summary.frames,
                        "poses": summary.poses,
                        "seconds": summary.seconds,
                        "max_late_ms": summary.max_late_s * 1e3,
                    }))
                })
            })
            .collect();
        handles
            .into_iter()
            .map(|h| h.join().unwrap_or_else(|_| Err(anyhow::anyhow!("a glove thread panicked"))))
            .collect()
    });
    for r in results {
        println!("{}", r?);
    }
    drop(gloves);
    session.close().wait().map_err(|e| anyhow::anyhow!("closing the session: {e}"))?;
    Ok(())
}
